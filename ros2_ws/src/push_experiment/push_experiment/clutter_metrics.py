"""Clutter-removal metrics (VGN, Breyer et al. 2020; VPG, Zeng et al. 2018) over rounds.

Pure functions over per-round records (dicts with at least ``round_id``, ``mode``,
``objects``, ``picks``, ``grasps``, ``pushes``, ``actions``, ``cell_seconds``; see
``clutter_removal.ROUND_COLUMNS``), no simulation. The make demo's per-heap records
go through the same functions.

Per mode, totals over its rounds:

- ``grasp_success_rate`` = picks / grasps executed;
- ``declutter_rate`` = objects picked / objects in the bins at the start (an ejected
  object is not picked);
- ``completion_rate`` = fraction of rounds in which every object was picked;
- ``action_efficiency`` = picks / actions (grasps and pushes, refused ones included);
- ``picks_per_hour`` = picks / cell time in hours (motion times of the YuMi model and
  the measured planning times);
- ``grasps``, ``pushes``: totals.

``paired[mode]``: mode minus ``grasp_only`` on the same rounds for the five rates, the
full-sample difference and the 95 % percentile interval of a seeded bootstrap over
rounds (the same resampled rounds for both modes of a pair).

``push_calibration[mode]`` (value modes, whose push score is the predicted Q_o* after the
push): the executed pushes' predicted pick chance against whether the next action
picked (:func:`push_outcomes`), as grasp quality is calibrated against executed grasps
(``grasp_quality.calibration.calibration_summary``: ECE, Brier, AUC, reliability bins).
"""

import numpy as np
from push_experiment.cycle_summary import (bootstrap_indices, BOOTSTRAP_SEED,
                                           paired_records, RESAMPLES)

REFERENCE = 'grasp_only'
RATES = ('grasp_success_rate', 'declutter_rate', 'completion_rate', 'action_efficiency',
         'picks_per_hour')
#: Per-round columns the rates are made of (``cleared``: 1 when every object was picked).
COLUMNS = ('objects', 'picks', 'grasps', 'pushes', 'actions', 'cleared', 'cell_seconds')


def round_arrays(rows: list) -> dict:
    """``{column: (n,) float64}`` of :data:`COLUMNS` over ``rows``; ``cleared`` is derived
    (picks >= objects), the others are read (KeyError when one is missing)."""
    out = {k: np.array([float(r[k]) for r in rows], dtype=np.float64)
           for k in COLUMNS if k != 'cleared'}
    out['cleared'] = (out['picks'] >= out['objects']).astype(np.float64)
    return out


def _div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return np.divide(num, den, out=np.zeros_like(num, dtype=np.float64), where=den > 0)


def rates(a: dict, index: np.ndarray | None = None) -> dict:
    """The five rates of per-round arrays ``a`` (:func:`round_arrays`).

    With ``index`` ((resamples, n) round indices), arrays of one value per resample.
    """
    take = (lambda v: v) if index is None else (lambda v: v[index])
    s = {k: take(v).sum(axis=-1) for k, v in a.items()}
    n = a['objects'].size if index is None else index.shape[-1]
    return {'grasp_success_rate': _div(s['picks'], s['grasps']),
            'declutter_rate': _div(s['picks'], s['objects']),
            'completion_rate': s['cleared'] / max(n, 1),
            'action_efficiency': _div(s['picks'], s['actions']),
            'picks_per_hour': _div(3600.0 * s['picks'], s['cell_seconds'])}


def mode_metrics(rows: list) -> dict:
    """The summary entry of one mode's rounds: the five rates, ``grasps``, ``pushes``."""
    if not rows:
        return {**{k: float('nan') for k in RATES}, 'grasps': 0, 'pushes': 0}
    a = round_arrays(rows)
    return {**{k: float(v) for k, v in rates(a).items()},
            'grasps': int(a['grasps'].sum()), 'pushes': int(a['pushes'].sum())}


def paired_rates(mode_rows: list, reference_rows: list, index: np.ndarray) -> dict:
    """Mode minus reference of the five rates: ``{rate: {mean, ci95}}``."""
    a, b = round_arrays(mode_rows), round_arrays(reference_rows)
    full = {k: float(rates(a)[k] - rates(b)[k]) for k in RATES}
    ra, rb = rates(a, index), rates(b, index)
    out = {}
    for k in RATES:
        lo, hi = np.percentile(ra[k] - rb[k], [2.5, 97.5])
        out[k] = {'mean': full[k], 'ci95': [float(lo), float(hi)]}
    return out


def scene_summary(records: list, modes: list, reference: str = REFERENCE,
                  resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> dict:
    """``{"rounds", "modes", "paired"}`` of one scene's records (paired rounds only)."""
    modes = list(modes)
    if reference not in modes:
        raise ValueError(f'expected the reference mode {reference!r} among {modes}')
    ids, rows = paired_records(records, modes, 'round_id')
    out = {'rounds': len(ids), 'modes': {m: mode_metrics(rows[m]) for m in modes},
           'paired': {}}
    if ids:
        index = bootstrap_indices(len(ids), resamples, seed)
        out['paired'] = {m: paired_rates(rows[m], rows[reference], index)
                         for m in modes if m != reference}
    return out


def push_outcomes(steps: list) -> list:
    """(predicted, picked next) of every executed push of one round's steps.

    ``steps``: dicts with ``action`` ('grasp' or 'push'), ``success`` (picked; executed)
    and, for a push, ``predicted`` (its score clipped to [0, 1]). A push's outcome is 1
    when the step right after it is a grasp that picked, 0 when it is another push or
    the round ended.
    """
    out = []
    for i, step in enumerate(steps):
        if step['action'] != 'push' or not step['success']:
            continue
        following = steps[i + 1] if i + 1 < len(steps) else None
        picked = following is not None and following['action'] == 'grasp' \
            and bool(following['success'])
        out.append((float(step['predicted']), int(picked)))
    return out


def push_calibration(pushes: list, modes: list) -> dict:
    """``{mode: calibration_summary}`` of the value modes' executed pushes (rows with
    ``mode``, ``predicted``, ``picked_next``); modes without a push are left out."""
    from grasp_quality.calibration import calibration_summary
    out = {}
    for mode in modes:
        mine = [p for p in pushes if p['mode'] == mode]
        if mode.startswith('value:') and mine:
            out[mode] = calibration_summary([float(p['predicted']) for p in mine],
                                            [int(p['picked_next']) for p in mine])
    return out


def summarize(records: list, modes: list, scenes: list, resamples: int = RESAMPLES,
              seed: int = BOOTSTRAP_SEED, pushes: list | None = None) -> dict:
    """The committed summary: ``{"scenes": {name: scene_summary}}`` in ``scenes`` order;
    with ``pushes`` (rows of executed pushes) each scene also has ``push_calibration``."""
    out = {'scenes': {s: scene_summary([r for r in records if r.get('scene') == s],
                                       modes, resamples=resamples, seed=seed)
                      for s in scenes}}
    if pushes is not None:
        for name, scene in out['scenes'].items():
            scene['push_calibration'] = push_calibration(
                [p for p in pushes if p.get('scene') == name], modes)
    return out
