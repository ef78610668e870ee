"""The capture rule: only frames acquired after the motion, triggered or free-running."""

from push_cell.capture import capture_request, earliest_frame_ns, service_type
import pytest


def test_earliest_frame_after_the_motion():
    assert earliest_frame_ns(10_000, 0.0) == 10_000
    # Free-running: the scanner's acquisition time after the end.
    assert earliest_frame_ns(10_000, 0.5) == 500_010_000
    # Triggered: not before the trigger call, whichever is later.
    assert earliest_frame_ns(10_000, 0.0, 20_000) == 20_000
    assert earliest_frame_ns(10_000, 1.0, 20_000) == 1_000_010_000


def test_capture_type_is_imported_by_name():
    from std_srvs.srv import Trigger
    assert service_type('std_srvs/srv/Trigger') is Trigger
    assert isinstance(capture_request(Trigger), Trigger.Request)
    with pytest.raises(ValueError, match="expected capture_type as 'package/srv/Name'"):
        service_type('std_srvs/Trigger')
    with pytest.raises(ValueError, match='no_such_msgs/srv/Trigger cannot be imported'):
        service_type('no_such_msgs/srv/Trigger')


def test_phoxi_trigger_frame_request_does_not_wait():
    srv = pytest.importorskip('phoxi_camera_msgs.srv', reason='test-only interfaces')
    request = capture_request(service_type('phoxi_camera_msgs/srv/TriggerFrame'))
    assert isinstance(request, srv.TriggerFrame.Request) and request.wait_grabbing_end is False
