"""The committed recordings (tests/data) match docs/CONVENTIONS.md and segment right.

They live in the repository's tests/data (the whole-graph tests replay them), so they
are checked here rather than from inside a package's tests, which use data their
package holds or generates; the one segmentation check runs on both, the committed
recordings and push_perception's generated ones (the ``recordings`` fixture).
"""

import json

from conftest import DATA
import numpy as np
import pytest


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


@pytest.mark.parametrize('source, least', [('committed', 9), ('generated', 6)])
def test_every_recording_separates_objects_within_5mm(source, least, request):
    """One cluster per separated object, in ours and the simulator's recordings (same
    format): the committed ones the whole-graph tests replay, and those push_perception's
    recorder writes today (its own tests use them)."""
    from push_perception.bag import read_messages, typestore
    from push_perception.cloud import xyz_columns
    from push_perception.pipeline import segment_cloud, SegmentationConfig
    data = DATA if source == 'committed' else request.getfixturevalue('recordings')
    names = sorted(p.stem for p in data.glob('*.json') if (data / p.stem).is_dir())
    assert {'separated_3', 'touching_pair', 'clutter_6'} <= set(names)
    store = typestore()
    checked = 0
    for name in names:
        truth = json.loads((data / f'{name}.json').read_text())
        cfg = SegmentationConfig(sensor_to_bin=truth['sensor_to_bin'],
                                 bin_size=truth['bin_size'])
        msgs = read_messages(data / name, '/camera/points')
        for msg, frame in zip(msgs, truth['frames']):
            assert msg.timestamp_ns == frame['stamp_ns']
            cloud_msg = store.deserialize_cdr(msg.data, msg.msgtype)
            got = np.array([o.centroid for o in segment_cloud(xyz_columns(cloud_msg), cfg)])
            assert len(got) <= len(frame['objects'])
            for obj in frame['objects']:
                if obj['touches']:
                    continue
                dist = np.linalg.norm(got - obj['centroid'], axis=1)
                assert (dist < 0.02).sum() == 1 and dist.min() < 0.005, (name, obj['id'])
                checked += 1
    assert checked >= least
