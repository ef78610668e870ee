"""cell_cycle_node ends "bin clear" only when a second capture agrees, and says how long
it waited on rejected frames (the node object in a private rclpy context; its scene and
rejection callbacks fed with messages built here, no graph)."""

import os
import threading
import time

from builtin_interfaces.msg import Time
from push_interfaces.msg import FrameRejection, ObjectCluster, SegmentedScene
import pytest
from std_msgs.msg import Header


@pytest.fixture
def cycle():
    import rclpy
    from rclpy.parameter import Parameter
    from push_cell.cell_cycle_node import CellCycleNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=1 + (os.getpid() * 7 + 60) % 100)
    node = CellCycleNode(context=context, parameter_overrides=[
        Parameter('capture_service', value=''), Parameter('scene_timeout', value=2.0)])
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def scene(sec, n_objects):
    return SegmentedScene(header=Header(stamp=Time(sec=sec)),
                          objects=[ObjectCluster(id=k) for k in range(n_objects)])


def later(call, delay=0.2):
    thread = threading.Thread(target=lambda: (time.sleep(delay), call()), daemon=True)
    thread.start()
    return thread


def test_an_empty_scene_confirmed_by_the_next_capture_is_bin_clear(cycle):
    first = scene(100, 0)
    later(lambda: cycle._on_scene(scene(101, 0)))
    second, reason = cycle._confirm_empty(first)
    assert reason == ('bin clear: seen empty in two captures (clouds stamped 100.000 s and '
                      '101.000 s)')
    assert cycle.empty_contradicted == 0


def test_an_empty_scene_contradicted_by_the_next_capture_is_not_bin_clear(cycle):
    later(lambda: cycle._on_scene(scene(201, 4)))
    second, reason = cycle._confirm_empty(scene(200, 0))
    assert reason is None and len(second.objects) == 4
    assert cycle.empty_contradicted == 1
    assert any('was not confirmed: the next capture (201.000 s) shows 4 objects' in m
               for m in cycle.degraded.messages(time.monotonic()))


def test_waiting_in_vain_names_the_last_rejected_frame(cycle):
    from push_cell.step import StepError
    rejection = FrameRejection(cause='incoherent', message='neighbouring pixels ...')
    rejection.header.stamp = Time(sec=301)
    later(lambda: cycle._on_rejected(rejection))
    with pytest.raises(StepError, match=r'no scene captured after the last motion within 2 s; '
                                        r'1 frames rejected this run, the last: the cloud '
                                        r'stamped 301.000 s was rejected \(incoherent\): '
                                        r'neighbouring pixels'):
        cycle._fresh_scene(300 * 10**9)
    # An older frame's rejection is not the cycle's: not counted.
    old = FrameRejection(cause='units')
    old.header.stamp = Time(sec=10)
    cycle._frames_after_ns = 300 * 10**9
    cycle._on_rejected(old)
    assert cycle.frames_rejected == 1
