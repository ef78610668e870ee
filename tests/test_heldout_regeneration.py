"""scripts/heldout_regeneration.py: the registered held-out run against its regeneration."""

import csv
import json

from heldout_regeneration import compare

COLUMNS = ('heap_id', 'input', 'gain_sim_lookahead', 'gain_boundary_shear',
           'gain_random_candidate', 'gain_oracle', 'sim_lookahead_index')


def write_run(folder, rows, scenarios, failed, p_cloud):
    (folder / 'heaps').mkdir(parents=True)
    with open(folder / 'rows.csv', 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(dict(zip(COLUMNS, r)) for r in rows)
    for heap, scenario in scenarios.items():
        data = {'heap_id': heap, 'ok': heap not in failed, 'scenario': scenario}
        (folder / 'heaps' / f'heap_{heap:06d}.json').write_text(json.dumps(data))
    test = {'mean': 0.1, 'ci95': [-0.1, 0.3], 'p_one_sided': p_cloud,
            'significant': p_cloud < 0.05}
    summary = {'inputs': {'cloud': {'sim_lookahead_minus_boundary_shear': test}},
               'hypothesis_supported_on_both_inputs': False}
    (folder / 'summary.json').write_text(json.dumps(summary))


def test_counts_what_agrees_heap_by_heap(tmp_path):
    old, new = tmp_path / 'registered', tmp_path / 'regenerated'
    write_run(old, [(0, 'cloud', 0.5, 0.25, 0.0, 0.5, 3), (1, 'cloud', 0.0, 0.0, 0.0, 0.25, 1)],
              {0: {'state': 'a'}, 1: {'state': 'b'}, 2: None}, {2}, 0.14)
    # Heap 1 ends differently (the same choice, another boundary-shear gain); heap 0 agrees.
    write_run(new, [(0, 'cloud', 0.5, 0.25, 0.0, 0.5, 3), (1, 'cloud', 0.0, 0.125, 0.0, 0.25, 1)],
              {0: {'state': 'a'}, 1: {'state': 'b'}, 2: None}, {2}, 0.2)
    result = compare(old, new)
    assert result['heaps_in_both'] == 3 and result['same_initial_scenario'] == 3
    assert result['failed_heaps'] == {'registered': [2], 'regenerated': [2]}
    cloud = result['inputs']['cloud']
    assert cloud['n_paired'] == 2
    assert cloud['same_sim_lookahead_choice'] == 2 and cloud['same_four_gains'] == 1
    assert cloud['mean_gain']['boundary_shear'] == {'registered': 0.125, 'regenerated': 0.1875}
    assert cloud['sim_lookahead_minus_boundary_shear']['regenerated']['p_one_sided'] == 0.2


def test_another_initial_scenario_is_counted(tmp_path):
    old, new = tmp_path / 'registered', tmp_path / 'regenerated'
    write_run(old, [(0, 'cloud', 0.5, 0.25, 0.0, 0.5, 3)], {0: {'state': 'a'}}, set(), 0.1)
    write_run(new, [(0, 'cloud', 0.5, 0.25, 0.0, 0.5, 2)], {0: {'state': 'c'}}, set(), 0.1)
    result = compare(old, new)
    assert result['same_initial_scenario'] == 0
    assert result['inputs']['cloud']['same_sim_lookahead_choice'] == 0
