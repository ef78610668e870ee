"""The pre-registered held-out lookahead run against its regeneration by ``make study``.

``docs/results/lookahead_heldout/`` is the registered single run (PLAN.md, run once at
``4fb75e9``); ``make study`` at a later commit reruns the same command, and that
regeneration is committed beside it (``regenerated_<commit>/``) rather than over it. This
compares the two heap by heap: the same initial scenarios, the same ``sim_lookahead``
choice, the same four gains per input, and the registered test's result in each.

    python scripts/heldout_regeneration.py --registered docs/results/lookahead_heldout \\
        --regenerated docs/results/lookahead_heldout/regenerated_254e17e [--out FILE]

Prints the comparison as JSON (and writes it to FILE). It reads only committed files, so
its figures are those of the two folders; no ``make study`` stage runs it.
"""

import argparse
import json
import pathlib

import numpy as np
from push_experiment.lookahead_heldout import ARMS, read_rows


def rows_by_key(folder: pathlib.Path) -> dict:
    """rows.csv of one run (``lookahead_heldout.read_rows``) keyed by (heap_id, input)."""
    return {(r['heap_id'], r['input']): r for r in read_rows(str(folder / 'rows.csv'))}


def scenarios(folder: pathlib.Path) -> tuple:
    """Each heap's Algorithm-1 scenario (its initial state) from ``heaps/``, and the heaps
    that got none (every attempt discarded)."""
    out, failed = {}, []
    for path in sorted((folder / 'heaps').glob('heap_*.json')):
        with open(path) as f:
            data = json.load(f)
        out[int(data['heap_id'])] = json.dumps(data.get('scenario'), sort_keys=True)
        if not data.get('ok'):
            failed.append(int(data['heap_id']))
    return out, failed


def compare(registered: pathlib.Path, regenerated: pathlib.Path) -> dict:
    """Heap-by-heap agreement and both runs' registered test, per input."""
    old, new = rows_by_key(registered), rows_by_key(regenerated)
    (old_s, old_failed), (new_s, new_failed) = scenarios(registered), scenarios(regenerated)
    heaps = sorted(set(old_s) & set(new_s))
    with open(registered / 'summary.json') as f:
        old_summary = json.load(f)
    with open(regenerated / 'summary.json') as f:
        new_summary = json.load(f)
    result = {
        'registered': str(registered), 'regenerated': str(regenerated),
        'heaps_in_both': len(heaps),
        'same_initial_scenario': int(sum(old_s[h] == new_s[h] for h in heaps)),
        'failed_heaps': {'registered': old_failed, 'regenerated': new_failed},
        'hypothesis_supported_on_both_inputs': {
            'registered': old_summary['hypothesis_supported_on_both_inputs'],
            'regenerated': new_summary['hypothesis_supported_on_both_inputs']},
        'inputs': {}}
    for name in old_summary['inputs']:
        keys = sorted(k for k in set(old) & set(new) if k[1] == name)
        gains = {arm: np.array([[old[k][f'gain_{arm}'], new[k][f'gain_{arm}']] for k in keys])
                 for arm in ARMS}
        same_choice = sum(old[k]['sim_lookahead_index'] == new[k]['sim_lookahead_index']
                          for k in keys)
        same_gains = np.all(np.stack([g[:, 0] == g[:, 1] for g in gains.values()]), axis=0)
        test = {run: s['inputs'][name]['sim_lookahead_minus_boundary_shear']
                for run, s in (('registered', old_summary), ('regenerated', new_summary))}
        result['inputs'][name] = {
            'n_paired': len(keys),
            'same_sim_lookahead_choice': int(same_choice),
            'same_four_gains': int(same_gains.sum()),
            'mean_gain': {arm: {'registered': float(g[:, 0].mean()),
                                'regenerated': float(g[:, 1].mean())}
                          for arm, g in gains.items()},
            'sim_lookahead_minus_boundary_shear': {
                run: {'mean': t['mean'], 'ci95': t['ci95'], 'p_one_sided': t['p_one_sided'],
                      'significant': t['significant']} for run, t in test.items()},
        }
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--registered', required=True, type=pathlib.Path)
    parser.add_argument('--regenerated', required=True, type=pathlib.Path)
    parser.add_argument('--out', type=pathlib.Path)
    args = parser.parse_args()
    result = compare(args.registered, args.regenerated)
    text = json.dumps(result, indent=1)
    print(text)
    if args.out:
        args.out.write_text(text + '\n')


if __name__ == '__main__':
    main()
