"""Message conversions several packages share: stamps and /diagnostics.

Package-specific conversions stay in each package's own ``conversions.py``; what every
node needs is here once.
"""

from typing import Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from push_core.health import HealthReport
from std_msgs.msg import Header


def stamp_ns_from_msg(stamp: Time) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def diagnostic_array_from_report(report: HealthReport, name: str, hardware_id: str,
                                 stamp: Optional[Time] = None) -> DiagnosticArray:
    """A DiagnosticArray of one status (the ROS /diagnostics convention).

    The one conversion of a :class:`push_core.health.HealthReport` (push_core is
    message-free).
    """
    status = DiagnosticStatus(level=bytes([report.level]), name=name,
                              message=report.message, hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=v) for k, v in report.values])
    return DiagnosticArray(header=Header(stamp=Time() if stamp is None else stamp),
                           status=[status])
