"""The study's committed states: the heaps (Algorithm 1's output) and every push's result.

Two compact files in the results folder, gzip-compressed JSON lines (``mtime`` 0, so
the same content gives the same bytes), written by ``push_experiment`` from the
per-heap results:

- ``heaps.jsonl.gz``: a header line (``kind``, ``version``, ``master_seed``, the
  ``StudyConfig``, its Algorithm-1 settings ``dataset`` and its resolved quality
  settings ``quality``), then one line per heap sorted by heap id: ``task``, ``ok``,
  ``reason``, ``scenario`` (``Scenario.to_dict()``: the restorable heap state, camera
  pose, Q before and its key, Algorithm 1's log; None for a discarded heap),
  ``attempts`` and ``noise_floor`` (Q_o* of the unchanged heap re-evaluated with
  :data:`NOISE_FLOOR_REPEATS` independent keys, see :func:`noise_floor_qualities`).
  ``push_experiment --heaps-file`` re-runs the rollouts from it without simulating the
  drops again.
- ``after_states.jsonl.gz``: a header line, then per heap ``heap_id``, ``seed`` and
  ``after``: {policy: :func:`compact_after` of the heap after its executed push, or
  None when nothing moved}. ``push_experiment.sensitivity`` re-scores these.

Poses are stored as Python's shortest round-trip float text, so a restored state is
bit-for-bit the state that was measured.
"""

from dataclasses import asdict, replace
import gzip
import io
import json
import os
import zlib

from push_experiment.config import StudyConfig

HEAPS_FILE = 'heaps.jsonl.gz'
AFTER_STATES_FILE = 'after_states.jsonl.gz'
VERSION = 1
#: Independent re-evaluations of every unchanged heap for the noise floor.
NOISE_FLOOR_REPEATS = 2
#: Key word of the noise-floor evaluations (never used by any other evaluation).
NOISE_FLOOR_KEY = zlib.crc32(b'noise_floor')
#: The StudyConfig fields that decide which heap Algorithm 1 saves.
DATASET_FIELDS = ('n_objects_range', 'quality_threshold', 'max_grasp_failures', 'max_grasps',
                  'min_objects', 'max_attempts', 'camera_jitter', 'grasps_per_object',
                  'quality_samples', 'excluded_kinds', 'quality_uncertainty')


def dataset_settings(config: StudyConfig) -> dict:
    """The Algorithm-1 settings of ``config`` (JSON-ready)."""
    data = config.to_dict()
    return {name: data[name] for name in DATASET_FIELDS}


def quality_settings(config: StudyConfig) -> dict:
    """Everything the ground-truth quality depends on, resolved (grasp_quality's
    ``QualityParams`` of the study, with its defaults filled in), JSON-ready."""
    from push_experiment.quality import quality_params
    return json.loads(json.dumps(asdict(quality_params(config)), default=str))


def noise_floor_keys(scenario) -> list:
    """The keys of the noise-floor re-evaluations of ``scenario``'s unchanged heap."""
    return [[int(scenario.seed), NOISE_FLOOR_KEY, r] for r in range(NOISE_FLOOR_REPEATS)]


def noise_floor_qualities(cell, scenario, config: StudyConfig) -> list:
    """Q_o* of the saved heap, unchanged, evaluated with independent keys.

    The first value is the study's own (``scenario.quality``, key
    ``scenario.quality_key``); the others use :func:`noise_floor_keys`. Leaves the
    cell holding the restored heap.
    """
    from push_experiment.quality import evaluate_state_quality
    cell.restore(scenario.state)
    return [float(scenario.quality.overall)] + [
        float(evaluate_state_quality(cell, config, key).overall)
        for key in noise_floor_keys(scenario)]


def compact_after(before, after) -> dict:
    """The heap after a push, relative to the heap before it (``HeapState`` both).

    Returns
    -------
    dict
        ``ids``: the objects still in the bin (escaped ones were removed), sorted;
        ``moved``: {str(id): pose} of those whose pose differs from ``before``.
    """
    old = {o.id: [float(v) for v in o.pose] for o in before.objects}
    moved = {}
    for o in after.objects:
        pose = [float(v) for v in o.pose]
        if old.get(o.id) != pose:
            moved[str(o.id)] = pose
    return {'ids': sorted(int(o.id) for o in after.objects), 'moved': moved}


def expand_after(before, compact: dict):
    """Inverse of :func:`compact_after`: the ``HeapState`` after the push.

    Raises
    ------
    ValueError
        If ``compact`` names an object the heap before did not hold.
    """
    from push_sim.heap import HeapObject
    known = {o.id: o for o in before.objects}
    unknown = [i for i in compact['ids'] if i not in known]
    if unknown:
        raise ValueError(f'expected after-state objects among {sorted(known)}, got {unknown}')
    objects = []
    for i in compact['ids']:
        obj = known[int(i)]
        pose = compact['moved'].get(str(i))
        objects.append(obj if pose is None else HeapObject(obj.id, obj.spec, tuple(pose)))
    return replace(before, objects=objects)


def _write_jsonl_gz(path: str, lines: list) -> str:
    buf = io.BytesIO()
    with gzip.GzipFile(filename='', mode='wb', fileobj=buf, mtime=0) as f:
        for line in lines:
            f.write((json.dumps(line, allow_nan=False) + '\n').encode())
    tmp = f'{path}.{os.getpid()}.tmp'
    with open(tmp, 'wb') as f:
        f.write(buf.getvalue())
    os.replace(tmp, path)
    return path


def _read_jsonl_gz(path: str) -> list:
    with gzip.open(path, 'rt') as f:
        return [json.loads(line) for line in f if line.strip()]


def write_heaps_file(out_dir: str, results: list, config: StudyConfig, master_seed: int) -> str:
    """Write ``heaps.jsonl.gz`` of the per-heap ``results`` (sorted by heap id)."""
    header = {'kind': 'push_experiment heaps', 'version': VERSION,
              'master_seed': int(master_seed), 'config': config.to_dict(),
              'dataset': dataset_settings(config), 'quality': quality_settings(config)}
    lines = [{'task': r['task'], 'ok': bool(r.get('ok')), 'reason': r.get('reason', ''),
              'scenario': r.get('scenario'), 'attempts': r.get('attempts', []),
              'noise_floor': r.get('noise_floor', [])}
             for r in sorted(results, key=lambda r: r['task']['heap_id'])]
    return _write_jsonl_gz(os.path.join(out_dir, HEAPS_FILE), [header] + lines)


def write_after_states(out_dir: str, results: list, config: StudyConfig) -> str:
    """Write ``after_states.jsonl.gz`` of the per-heap ``results``."""
    header = {'kind': 'push_experiment after states', 'version': VERSION,
              'policies': list(config.policies), 'quality': quality_settings(config)}
    # A heap computed before after states were saved (an older per-heap file read by
    # --analyse-only or --resume) has none: it is left out rather than written as
    # 'nothing moved'.
    lines = [{'heap_id': r['task']['heap_id'], 'seed': r['task']['seed'],
              'after': r['after_states']}
             for r in sorted(results, key=lambda r: r['task']['heap_id'])
             if r.get('ok') and 'after_states' in r]
    return _write_jsonl_gz(os.path.join(out_dir, AFTER_STATES_FILE), [header] + lines)


def read_heaps_file(path: str) -> tuple:
    """(header, {heap_id: line}) of a heaps file.

    Raises
    ------
    ValueError
        Not a heaps file, or an unreadable one.
    """
    try:
        lines = _read_jsonl_gz(path)
    except (OSError, ValueError, EOFError) as err:
        raise ValueError(f'expected a readable heaps file (gzip JSON lines), got {path}: '
                         f'{err}') from err
    if not lines or lines[0].get('kind') != 'push_experiment heaps':
        raise ValueError(f'expected a push_experiment heaps file, got {path}')
    return lines[0], {int(line['task']['heap_id']): line for line in lines[1:]}


def read_after_states(path: str) -> tuple:
    """(header, {heap_id: {policy: compact or None}}) of an after-states file."""
    lines = _read_jsonl_gz(path)
    if not lines or lines[0].get('kind') != 'push_experiment after states':
        raise ValueError(f'expected a push_experiment after-states file, got {path}')
    return lines[0], {int(line['heap_id']): line['after'] for line in lines[1:]}


def check_heaps_file(header: dict, stored: dict, tasks: list, config: StudyConfig,
                     path: str) -> None:
    """Refuse a heaps file whose heaps are not ``tasks`` of ``config``'s Algorithm 1.

    Raises
    ------
    ValueError
        Different Algorithm-1 settings (apart from the quality model: that one is
        re-scored), or a task missing from the file or with another seed.
    """
    theirs = {k: v for k, v in header['dataset'].items() if k in DATASET_FIELDS}
    ours = dataset_settings(config)
    for name in ('grasps_per_object', 'quality_samples', 'quality_uncertainty'):
        theirs.pop(name, None)
        ours.pop(name)
    if theirs != ours:
        diff = sorted(k for k in ours if theirs.get(k) != ours[k])
        raise ValueError(f'expected the heaps of {path} to come from the same Algorithm 1 '
                         f'settings, got different {diff}')
    for task in tasks:
        line = stored.get(task.heap_id)
        if line is None:
            raise ValueError(f'expected heap {task.heap_id} in {path}, it holds heaps '
                             f'{min(stored, default=None)}..{max(stored, default=None)}')
        if int(line['task']['seed']) != task.seed:
            raise ValueError(f'expected heap {task.heap_id} of {path} to have seed '
                             f'{task.seed} (master seed mismatch?), got {line["task"]["seed"]}')


def scenario_of(stored: dict, config: StudyConfig, cell) -> tuple:
    """The saved scenario of a heaps-file line, re-scored when the quality model differs.

    Returns
    -------
    scenario : Scenario or None
    attempts : list of dict
    """
    from push_experiment.dataset import Scenario
    from push_experiment.quality import evaluate_state_quality
    if stored.get('scenario') is None:
        return None, list(stored.get('attempts', []))
    scenario = Scenario.from_dict(stored['scenario'])
    if stored.get('quality') is not None and stored['quality'] != quality_settings(config):
        cell.restore(scenario.state)
        scenario.quality = evaluate_state_quality(cell, config, scenario.quality_key)
    return scenario, list(stored.get('attempts', []))
