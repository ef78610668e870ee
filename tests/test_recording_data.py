"""The committed pybullet recording (tests/data/sim_heap_seed1) matches docs/CONVENTIONS.md.

It lives in the repository's tests/data (the perception and planner tests replay it),
so it is checked here rather than from inside yumi_driver_sim's package tests.
"""

import json

from conftest import DATA


def test_committed_recording_format():
    doc = json.loads((DATA / 'sim_heap_seed1.json').read_text())
    assert set(doc) == {'bin_size', 'sensor_to_bin', 'frame_id', 'frames', 'source', 'seed'}
    assert doc['source'] == 'pybullet' and doc['seed'] == 1
    assert doc['bin_size'] == [0.4, 0.3, 0.1]
    assert doc['sensor_to_bin'] == [0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0]
    assert doc['frame_id'] == 'phoxi_camera'
    bag = DATA / 'sim_heap_seed1'
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))
    assert sum(f.stat().st_size for f in bag.iterdir()) < 5e6
    for frame in doc['frames']:
        assert isinstance(frame['stamp_ns'], int) and frame['objects']
        for obj in frame['objects']:
            assert set(obj) == {'id', 'centroid', 'height', 'touches'}
            assert abs(obj['centroid'][0]) < 0.2 and abs(obj['centroid'][1]) < 0.15
            assert 0 < obj['centroid'][2] <= obj['height'] + 1e-6
