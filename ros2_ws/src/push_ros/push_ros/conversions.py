"""Message conversions several packages share: stamps and /diagnostics.

Package-specific conversions stay in each package's own ``conversions.py``; what every
node needs is here once.
"""

import os
from typing import Optional
import uuid

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from push_core.health import HealthReport
from std_msgs.msg import Header

#: This process's start id: every node's /diagnostics status carries it as ``session``,
#: so a client tells a restarted node (a new id) from one that was only slow to answer.
SESSION = f'{os.getpid()}-{uuid.uuid4().hex[:8]}'


def stamp_ns_from_msg(stamp: Time) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def diagnostic_array_from_report(report: HealthReport, name: str, hardware_id: str,
                                 stamp: Optional[Time] = None) -> DiagnosticArray:
    """A DiagnosticArray of one status (the ROS /diagnostics convention).

    The one conversion of a :class:`push_core.health.HealthReport` (push_core is
    message-free). The values end with ``session``: :data:`SESSION`, this process's
    start id.
    """
    values = [KeyValue(key=k, value=v) for k, v in report.values]
    values.append(KeyValue(key='session', value=SESSION))
    status = DiagnosticStatus(level=bytes([report.level]), name=name,
                              message=report.message, hardware_id=hardware_id, values=values)
    return DiagnosticArray(header=Header(stamp=Time() if stamp is None else stamp),
                           status=[status])
