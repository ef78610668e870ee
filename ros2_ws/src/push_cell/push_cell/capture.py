"""Which frame may the cycle use after a motion? The capture rule (no rclpy).

A frame may be used only if it was acquired after the last motion ended. Two cameras:

- **triggered** (the PhoXi's default ``trigger_mode: Software``; the sim's ``/capture``):
  the cycle calls ``capture_service`` after the motion, so a frame stamped at or after
  that call was acquired after it (the PhoXi stamps frames after acquisition, which
  started at the trigger at the earliest);
- **free-running** (``capture_service`` ''; the PhoXi's ``Freerun``): frames are
  stamped after acquisition, so a frame whose acquisition started while the arm still
  moved can carry a stamp after the motion's end. Only a frame stamped at least
  ``frame_acquisition_time`` (the scanner's longest acquisition, seconds) after the end
  is used.
"""

import importlib


def earliest_frame_ns(motion_end_ns: int, frame_acquisition_time: float,
                      first_trigger_ns: int | None = None) -> int:
    """The earliest cloud stamp (ns, node clock) the cycle uses after a motion.

    ``motion_end_ns + frame_acquisition_time``, and not before the first capture call
    made after the motion (``first_trigger_ns``) when there is one.
    """
    earliest = int(motion_end_ns) + int(round(float(frame_acquisition_time) * 1e9))
    if first_trigger_ns is not None:
        earliest = max(earliest, int(first_trigger_ns))
    return earliest


def service_type(name: str):
    """The service class named ``pkg/srv/Name`` (imported now, e.g. the PhoXi driver's
    ``phoxi_camera_msgs/srv/TriggerFrame``, present on the cell only).

    Raises
    ------
    ValueError
        A malformed name, or a package or service that cannot be imported.
    """
    parts = str(name).split('/')
    if len(parts) != 3 or parts[1] != 'srv' or not all(parts):
        raise ValueError(f"expected capture_type as 'package/srv/Name', got {name!r}")
    try:
        return getattr(importlib.import_module(f'{parts[0]}.srv'), parts[2])
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'capture_type {name} cannot be imported here ({exc})') from None


def capture_request(srv_type):
    """A request of ``srv_type``: std_srvs/Trigger's empty one, or the PhoXi's
    TriggerFrame with ``wait_grabbing_end`` false (the frame arrives on the topic)."""
    request = srv_type.Request()
    if hasattr(request, 'wait_grabbing_end'):
        request.wait_grabbing_end = False
    return request
