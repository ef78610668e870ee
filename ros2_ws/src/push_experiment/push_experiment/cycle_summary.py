"""The cell-cycle study's summary: per mode totals and paired heap-bootstrap differences.

Pure functions over per-heap records (dicts with ``heap_id``, ``mode``, ``objects_start``,
``picks``, ``actions``; see ``cell_cycle_study.RECORD_COLUMNS``), no simulation:

- ``picks_per_action`` of a mode = total picks / total actions over the heaps (pushes
  are actions);
- ``cleared_fraction`` = mean over heaps of picks / objects in the heap at the start;
- ``mean_actions`` = mean actions per heap;
- ``paired[mode]`` = mode minus the reference (``grasp_only``) on the same heaps: the
  difference of the full sample and the 95 % percentile interval of ``resamples``
  bootstrap resamples of the heaps (with replacement, the same resampled heaps for both
  modes of a pair; seeded).
"""

import numpy as np

REFERENCE = 'grasp_only'
RESAMPLES = 10_000
BOOTSTRAP_SEED = 12


def paired_records(records: list, modes: list, key: str) -> tuple[list, dict]:
    """(ids in ``key`` that every mode finished, ``{mode: its records in that order}``).

    An id counts only when every mode has a record of it without ``error``.
    """
    by_mode = {m: {} for m in modes}
    for r in records:
        if r['mode'] in by_mode and not r.get('error'):
            by_mode[r['mode']][int(r[key])] = r
    ids = sorted(set.intersection(*(set(v) for v in by_mode.values()))) if modes else []
    return ids, {m: [by_mode[m][i] for i in ids] for m in modes}


def paired_arrays(records: list, modes: list) -> tuple[list, dict]:
    """Heap ids that every mode finished (:func:`paired_records`), and per mode
    (picks, actions, objects) arrays."""
    heaps, rows = paired_records(records, modes, 'heap_id')
    arrays = {m: tuple(np.array([float(r[k]) for r in rows[m]], dtype=np.float64)
                       for k in ('picks', 'actions', 'objects_start'))
              for m in modes}
    return heaps, arrays


def _ratio(picks: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Sum of picks / sum of actions along the last axis (0 where there was no action)."""
    p, a = picks.sum(axis=-1), actions.sum(axis=-1)
    return np.divide(p, a, out=np.zeros_like(p, dtype=np.float64), where=a > 0)


def _cleared(picks: np.ndarray, objects: np.ndarray) -> np.ndarray:
    """Mean over the last axis of picks / objects at the start."""
    return np.divide(picks, objects, out=np.zeros_like(picks), where=objects > 0).mean(axis=-1)


def mode_summary(picks: np.ndarray, actions: np.ndarray, objects: np.ndarray) -> dict:
    """``picks_per_action``, ``cleared_fraction``, ``mean_actions`` of one mode."""
    if picks.size == 0:
        return {'picks_per_action': float('nan'), 'cleared_fraction': float('nan'),
                'mean_actions': float('nan')}
    return {'picks_per_action': float(_ratio(picks, actions)),
            'cleared_fraction': float(_cleared(picks, objects)),
            'mean_actions': float(actions.mean())}


def bootstrap_indices(n: int, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED
                      ) -> np.ndarray:
    """(resamples, n) heap indices drawn with replacement, seeded."""
    if n < 1:
        raise ValueError(f'expected at least one heap to resample, got {n}')
    return np.random.default_rng(seed).integers(0, n, size=(int(resamples), int(n)))


def paired_difference(mode: tuple, reference: tuple, index: np.ndarray) -> dict:
    """Mode minus reference of both metrics: ``{metric: {mean, ci95}}``.

    ``mode`` and ``reference`` are (picks, actions, objects) arrays over the same heaps;
    ``index`` the bootstrap resamples (:func:`bootstrap_indices`).
    """
    (p, a, o), (rp, ra, ro) = mode, reference
    out = {}
    for name, full, boot in (
            ('picks_per_action', _ratio(p, a) - _ratio(rp, ra),
             _ratio(p[index], a[index]) - _ratio(rp[index], ra[index])),
            ('cleared_fraction', _cleared(p, o) - _cleared(rp, ro),
             _cleared(p[index], o[index]) - _cleared(rp[index], ro[index]))):
        lo, hi = np.percentile(boot, [2.5, 97.5])
        out[name] = {'mean': float(full), 'ci95': [float(lo), float(hi)]}
    return out


def summarize(records: list, modes: list, reference: str = REFERENCE,
              resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> dict:
    """The committed summary: ``{"heaps": N, "modes": {...}, "paired": {...}}``.

    ``paired`` has every mode but ``reference`` (needs ``reference`` in ``modes``).
    """
    modes = list(modes)
    if reference not in modes:
        raise ValueError(f'expected the reference mode {reference!r} among {modes}')
    heaps, arrays = paired_arrays(records, modes)
    summary = {'heaps': len(heaps), 'modes': {m: mode_summary(*arrays[m]) for m in modes},
               'paired': {}}
    if heaps:
        index = bootstrap_indices(len(heaps), resamples, seed)
        summary['paired'] = {m: paired_difference(arrays[m], arrays[reference], index)
                             for m in modes if m != reference}
    return summary
