"""Shared core of the push-policy workspace (no rclpy, no message types).

- :mod:`push_core.constants`: the default bin, sensor pose and frame names.
- :mod:`push_core.frames`: poses ``[x, y, z, qx, qy, qz, qw]``, rigid transforms
  ``a_T_b`` (maps points of frame b into frame a) and their conversions.
- :mod:`push_core.validation`: ``check_*`` validators; none modifies its input.
- :mod:`push_core.params`: frozen-dataclass node parameters (declare, apply changes).
"""
