"""The policy registry: every installed policy, found by its Python entry point.

A policy is a callable ``policy(context, rng) -> PushPlan | PlanFailure``
(``push_planner.candidates``) declared by the package that holds it as an entry point
of group ``push_planner.policies`` in its setup.py, the entry point's name being the
policy's name::

    entry_points={'push_planner.policies': [
        'my_policy = my_package.my_module:my_policy',
    ]}

push_planner declares the five of Section V, the same five as the text states them
(``<policy>_paper``) and ``finger_clearance``; push_lookahead
declares ``sim_lookahead`` and ``quality_lookahead``. Nothing registers by being
imported: what ``plan_push`` and planner_node accept is what is installed (colcon
puts each package's egg-info, which lists its entry points, on the Python path),
whatever was imported before. Entry points are listed once per process and a policy's
module is imported on its first use, so a plugin that fails to import fails only the
requests naming it, with a :class:`PolicyLoadError` that names it.

A policy may carry a ``prepare`` attribute, ``prepare(config: PlannerConfig) -> str``:
one-off set-up that would otherwise fall on its first plan (``sim_lookahead``: start
its helper processes). planner_node runs it for its ``policy`` parameter at start and
when that parameter changes (:func:`prepare_policy`), in the background.
"""

import functools
from importlib import metadata
from typing import Callable

#: The entry-point group of push policies.
GROUP = 'push_planner.policies'


class PolicyLoadError(RuntimeError):
    """An installed policy whose entry point cannot be loaded (names policy and target)."""


@functools.lru_cache(maxsize=None)
def _entry_points() -> dict:
    """{name: [EntryPoint, ...]} of GROUP, listed once per process."""
    table: dict = {}
    for entry in metadata.entry_points(group=GROUP):
        same = [e for e in table.get(entry.name, []) if e.value == entry.value]
        if not same:
            table.setdefault(entry.name, []).append(entry)
    return table


def installed_policies() -> list[str]:
    """Names of every installed policy, sorted."""
    return sorted(_entry_points())


def check_policy_name(policy: str) -> str:
    """Return ``policy`` if it names an installed policy, else raise ValueError.

    The message lists the installed policies (or says that none is, which means the
    workspace is not built or not sourced).
    """
    installed = installed_policies()
    if not isinstance(policy, str) or policy not in installed:
        if not installed:
            raise ValueError(f'expected an installed policy, got {policy!r}: no entry point '
                             f'of group {GROUP!r} is installed (is push_planner built and '
                             f'its install sourced?)')
        raise ValueError(f'expected policy one of {installed}, got {policy!r}')
    return policy


@functools.lru_cache(maxsize=None)
def load_policy(policy: str) -> Callable:
    """The callable of installed policy ``policy`` (imported on first use, cached).

    Raises
    ------
    ValueError
        ``policy`` is not installed (the message lists what is).
    PolicyLoadError
        Its entry point fails to import, is not callable, or two distributions
        declare the name with different targets.
    """
    check_policy_name(policy)
    entries = _entry_points()[policy]
    if len(entries) > 1:
        targets = ', '.join(f'{e.value} ({_distribution(e)})' for e in entries)
        raise PolicyLoadError(f'policy {policy!r} is declared by more than one entry point '
                              f'of group {GROUP!r}: {targets}')
    entry = entries[0]
    try:
        function = entry.load()
    except Exception as err:  # noqa: B902 - any import failure of a plugin names it
        raise PolicyLoadError(f'policy {policy!r} ({entry.value}, from '
                              f'{_distribution(entry)}) failed to load: {err!r}') from err
    if not callable(function):
        raise PolicyLoadError(f'policy {policy!r} ({entry.value}) is not callable, got '
                              f'{type(function).__name__}')
    return function


def prepare_policy(policy: str, config) -> str:
    """Run installed policy ``policy``'s one-off set-up (its ``prepare`` attribute) with
    ``config`` (PlannerConfig); returns what it did, '' for a policy without set-up.

    Raises
    ------
    ValueError, PolicyLoadError
        As :func:`load_policy`; and whatever the set-up raises.
    """
    prepare = getattr(load_policy(policy), 'prepare', None)
    return '' if prepare is None else str(prepare(config))


def refresh() -> None:
    """Forget the listed entry points and loaded policies (after installing a plugin)."""
    _entry_points.cache_clear()
    load_policy.cache_clear()


def _distribution(entry: metadata.EntryPoint) -> str:
    """Name of the distribution declaring ``entry`` ('?' when unknown)."""
    dist = getattr(entry, 'dist', None)
    return dist.metadata['Name'] if dist is not None else '?'
