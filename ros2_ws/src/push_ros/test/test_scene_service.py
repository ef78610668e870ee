"""scene_for_request: the request's scene, else a fresh, non-empty latest one."""

from builtin_interfaces.msg import Time
from push_interfaces.msg import ObjectCluster, SegmentedScene
from push_ros.scene_service import scene_for_request
import pytest

S = 1_000_000_000


def _scene(stamp_s, n_objects=1):
    scene = SegmentedScene(objects=[ObjectCluster(id=i) for i in range(n_objects)])
    scene.header.stamp = Time(sec=stamp_s)
    return scene


def test_the_requests_own_scene_is_used_as_sent_whatever_its_stamp():
    own = _scene(0)
    assert scene_for_request(own, _scene(100), 2.0, 100 * S) is own


def test_a_fresh_latest_scene_is_used_a_stale_one_refused_with_its_age():
    latest = _scene(100)
    assert scene_for_request(SegmentedScene(), latest, 2.0, 101 * S) is latest
    with pytest.raises(ValueError, match=r'3.000 s old'):
        scene_for_request(SegmentedScene(), latest, 2.0, 103 * S)


def test_no_scene_and_an_empty_latest_scene_are_refused():
    with pytest.raises(ValueError, match='no /perception/objects yet'):
        scene_for_request(SegmentedScene(), None, 2.0, S)
    with pytest.raises(ValueError, match='the latest /perception/objects is empty'):
        scene_for_request(SegmentedScene(), _scene(1, n_objects=0), 2.0, S)
