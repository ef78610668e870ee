"""segment_cloud on seeded rendered frames against committed labels (golden data).

The speed work on the pipeline must not change its output. These frames are rendered
by :mod:`push_perception.record_synthetic` with the sensor model (noise, NaN and
(0, 0, 0) pixels) at 640 x 480 and at the PhoXi's 1032 x 772: touching box pairs,
overlapping clumps of boxes and cylinders (which the ``edges`` method splits and
merges) and separated objects. For both methods the test checks every kept pixel's
label, and per object its centroid, height and footprint, against
``data/segmentation_golden.npz``.

Regenerate the file only for a deliberate change of the output (or of the renderer):
``python ros2_ws/src/push_perception/test/test_segmentation_golden.py``, and say why in
the commit.
"""

import functools
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from push_perception import cloud, record_synthetic as rs
from push_perception.pipeline import label_cloud, METHODS, segment_cloud, SegmentationConfig
import pytest

GOLDEN = Path(__file__).parent / 'data' / 'segmentation_golden.npz'
#: name: (seed, width, height, separated objects, touching pairs, clumps)
FRAMES = {'pairs_640': (251, 640, 480, 3, 3, 1), 'clumps_640': (252, 640, 480, 1, 2, 3),
          'clumps_1032': (253, 1032, 772, 1, 1, 3)}


def _clump(rng, centre):
    """Four to six boxes and cylinders overlapping around ``centre``: a pile's touches."""
    return [rs.random_shape(rng, tuple(float(c) for c in centre + rng.normal(0, 0.015, 2)))
            for _ in range(int(rng.integers(4, 7)))]


@functools.lru_cache(maxsize=None)
def render_frame(name):
    """The named frame: (h, w, 3) float32 sensor points, NaN and (0, 0, 0) invalid."""
    seed, width, height, separated, pairs, clumps = FRAMES[name]
    rng = np.random.default_rng(seed)
    shapes = rs.random_scene(rng, separated, pairs, gap=0.04)
    centres = [(-0.1, -0.06), (0.1, 0.06), (0.1, -0.07)][:clumps]
    for centre in centres:  # a few clumps, each vectorised in the renderer
        shapes += _clump(rng, np.asarray(centre))
    cam = rs.Camera(width=width, height=height, f=427.0 * width / 256)
    depth, _ = rs.render(shapes, cam)
    xyz, _ = rs.noisy_frame(depth, cam, rng)
    xyz.flags.writeable = False  # shared by the tests through the cache
    return xyz


def outputs(xyz, method):
    """Per-pixel label (-2 not kept by the crop, -1 dropped) and per-object arrays."""
    config = SegmentationConfig(segmentation_method=method)
    _, labels, index = label_cloud(xyz, config)
    image = np.full(xyz.shape[0] * xyz.shape[1], -2, dtype=np.int16)
    image[index] = labels
    objects = segment_cloud(xyz, config)
    return {'labels': image.reshape(xyz.shape[:2]),
            'centroids': np.array([o.centroid for o in objects]).reshape(-1, 3),
            'heights': np.array([o.height for o in objects]),
            'sizes': np.array([o.points.shape[0] for o in objects]),
            'footprint_sizes': np.array([o.footprint.shape[0] for o in objects]),
            'footprints': np.concatenate([o.footprint for o in objects]).reshape(-1, 2)}


def _golden():
    with np.load(GOLDEN) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize('name', sorted(FRAMES))
def test_labels_and_objects_equal_the_golden_data(name):
    xyz = render_frame(name)
    golden = _golden()
    for method in METHODS:
        got = outputs(xyz, method)
        key = f'{name}/{method}'
        assert_array_equal(got['labels'], golden[f'{key}/labels'], err_msg=key)
        assert_array_equal(got['sizes'], golden[f'{key}/sizes'], err_msg=key)
        assert_allclose(got['centroids'], golden[f'{key}/centroids'], rtol=0, atol=1e-9)
        assert_allclose(got['heights'], golden[f'{key}/heights'], rtol=0, atol=1e-9)
        # A footprint is the same polygon whichever vertex it starts at.
        ends = np.cumsum(golden[f'{key}/footprint_sizes'])[:-1]
        want = np.split(golden[f'{key}/footprints'], ends)
        have = np.split(got['footprints'], np.cumsum(got['footprint_sizes'])[:-1])
        assert [{tuple(v) for v in f} for f in have] == [{tuple(v) for v in f} for f in want]


def test_golden_frames_are_what_they_claim():
    """The frames exercise the split: edges finds more objects than Euclidean on each."""
    golden = _golden()
    for name in FRAMES:
        sizes = {m: golden[f'{name}/{m}/sizes'] for m in METHODS}
        assert len(sizes['edges']) > len(sizes['euclidean']) >= 3, name
        labels = golden[f'{name}/edges/labels']
        assert (labels >= 0).sum() > 20_000, name


def test_golden_input_round_trips_through_a_pointcloud2_layout():
    """The columns a PointCloud2 gives (strided, PhoXi layout) segment alike."""
    xyz = render_frame('pairs_640')
    valid = np.isfinite(xyz).all(axis=-1) & (xyz != 0).any(axis=-1)
    raw = rs.pack_frame(xyz, np.zeros(xyz.shape[:2], int), valid, 'phoxi')
    columns = cloud.xyz_columns(raw)
    labels = outputs(xyz, 'edges')['labels']
    config = SegmentationConfig()
    _, lab, index = label_cloud(columns, config)
    image = np.full(labels.size, -2, dtype=np.int16)
    image[index] = lab
    assert_array_equal(image.reshape(labels.shape), labels)


def main():
    data = {}
    for name in FRAMES:
        xyz = render_frame(name)
        for method in METHODS:
            for k, v in outputs(xyz, method).items():
                data[f'{name}/{method}/{k}'] = v
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, **data)
    print(f'wrote {GOLDEN} ({GOLDEN.stat().st_size} bytes)')


if __name__ == '__main__':
    main()
