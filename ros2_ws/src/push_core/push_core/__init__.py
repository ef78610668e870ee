"""Shared core of the push-policy workspace (no rclpy, no message types).

- :mod:`push_core.constants`: the default bin, sensor pose and frame names.
- :mod:`push_core.frames`: poses ``[x, y, z, qx, qy, qz, qw]``, rigid transforms
  ``a_T_b`` (maps points of frame b into frame a) and their conversions.
- :mod:`push_core.validation`: ``check_*`` validators; none modifies its input.
- :mod:`push_core.params`: frozen-dataclass node parameters (declare, apply changes,
  check ranges).
- :mod:`push_core.scene_check`: the one validation of a segmented scene every node
  runs before computing on it, and the freshness rule of a latest scene.
- :mod:`push_core.health`: what a node reports on /diagnostics (levels, input rate
  and age, last processing time, last refusal).
"""
