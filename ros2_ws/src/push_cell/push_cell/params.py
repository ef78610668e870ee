"""Parameters of cell_cycle_node as one frozen, validated dataclass (rclpy-free)."""

import array
from dataclasses import dataclass, fields, replace
import math

from grasp_quality.calibration import check_calibration_map, IDENTITY_MAP
import numpy as np

from push_cell.decision import DECISION_MODES, PREDICTIVE_POLICIES, PUSH_CALIBRATION

#: Grasp quality -> chance that a grasp on an object that already missed on an earlier
#: scene picks: identity. The map fitted on 147 such grasps (they picked 0.58 against a
#: mean quality of 0.71; docs/results/retry_memory/fit/calibration.json) was held out on
#: the same 360 rounds with and without it and picked one object fewer (1,469 against
#: 1,470, docs/results/retry_memory/README.md), so by its plan it is not the default.
RETRY_CALIBRATION = IDENTITY_MAP


@dataclass(frozen=True)
class CycleParams:
    """cell_cycle_node's parameters (seconds, counts; see the package README).

    Attributes
    ----------
    decision : str
        'threshold' (Algorithm 1), 'value' (Section III's Psi_p > Psi_g) or
        'grasp_only' (never push: the baseline).
    quality_threshold : float
        Threshold mode: grasp when Q_o* is above it.
    policy : str
        /plan_push policy; value mode needs one of ``PREDICTIVE_POLICIES``.
    max_actions, max_consecutive_failures : int
        Stop after that many actions, or that many failed actions in a row (an
        executed push that moved nothing counts towards the run, not the failures);
        2 in a row is the stop rule of issue 26 (VGN's clutter removal).
    grasps_per_object : int
        /evaluate_grasps request field (0 = the node's default).
    capture_service : str
        Called after each motion, before waiting for a scene ('' = none: a
        free-running camera). The sim driver serves /capture; the PhoXi driver
        ``/phoxi_camera/trigger_frame``.
    capture_type : str
        Its service type, 'package/srv/Name' (std_srvs/srv/Trigger, or the PhoXi's
        phoxi_camera_msgs/srv/TriggerFrame, imported when the node starts).
    frame_acquisition_time : float
        Seconds: a scene is used only if its cloud is stamped at least this long after
        the motion ended (and after the capture call): a free-running camera stamps a
        frame after acquiring it (:mod:`push_cell.capture`).
    scene_timeout : float
        Longest wait for a scene captured after the last motion ended.
    capture_retry : float
        Call the capture service again after this long without such a scene (a lost
        cloud); 0 = never.
    service_timeout, motion_timeout : float
        Longest wait for a service answer, for an action result.
    retries : int
        Extra attempts of an idempotent service call whose answer did not arrive.
    moved_tolerance : float
        Metres a centroid must move for a push to count as having moved something.
    max_pushes_between_picks : int
        Executed pushes after which the cycle stops pushing until the next pick (it
        grasps the best grasp there is, or ends with nothing to do): a heap that no
        push makes graspable is not pushed for ever.
    pusher_size : tuple of 3 float, metres
        The closed jaws as the planner models them (planner_node's ``pusher_size``:
        depth along the push, width across, height up from the tips).
    min_contact_points : int
        A planned push is sent only when the pusher, swept from its start to its end,
        meets at least this many of its target's observed points
        (:func:`push_cell.cycle.push_contact_points`); otherwise the cycle grasps the
        best grasp there is (a push that would touch nothing is counted in
        ``pushes_without_contact``). 0 = no check.
    node_timeout : float
        Seconds without a ``/diagnostics`` status from a node the cycle calls after which
        it counts as lost (they publish at about 1 Hz, so a dead node is noticed within
        2 s, checked every 0.25 s; see :mod:`push_cell.watch`).
    node_wait : float
        Seconds the cycle holds for a lost node to come back (WARN on /diagnostics)
        before it stops with ERROR.
    push_calibration_predicted, push_calibration_picked : tuple of float
        Value mode: the knots (x: predicted Q_o* after a push, y: chance the next
        action picks) of the monotone map that turns the planner's prediction into
        ``Psi_p`` (:data:`push_cell.decision.PUSH_CALIBRATION`; x strictly increasing,
        y non-decreasing, all in [0, 1]). ``(0, 1), (0, 1)``: the raw prediction.
    miss_radius : float
        Metres: an object whose grasp missed is followed from scene to scene as the
        nearest object (on the floor plane) within this of where it was
        (:class:`push_cell.step.MissedGrasps`).
    retry_calibration_predicted, retry_calibration_picked : tuple of float
        The knots (x: a grasp's quality, y: chance it picks) of the monotone map that
        rates grasps on an object that missed on an earlier scene
        (:data:`RETRY_CALIBRATION`); ``(0, 1), (0, 1)``: their quality as it is.
    autostart : bool
        Start the cycle as soon as the node is up.
    """

    decision: str = 'threshold'
    quality_threshold: float = 0.5
    policy: str = 'boundary_shear'
    max_actions: int = 50
    max_consecutive_failures: int = 2
    grasps_per_object: int = 0
    capture_service: str = '/capture'
    capture_type: str = 'std_srvs/srv/Trigger'
    frame_acquisition_time: float = 0.0
    scene_timeout: float = 30.0
    capture_retry: float = 5.0
    service_timeout: float = 30.0
    motion_timeout: float = 120.0
    retries: int = 2
    moved_tolerance: float = 0.005
    max_pushes_between_picks: int = 3
    pusher_size: tuple = (0.02, 0.02, 0.05)
    min_contact_points: int = 3
    node_timeout: float = 1.75
    node_wait: float = 60.0
    push_calibration_predicted: tuple = PUSH_CALIBRATION[0]
    push_calibration_picked: tuple = PUSH_CALIBRATION[1]
    miss_radius: float = 0.04
    retry_calibration_predicted: tuple = RETRY_CALIBRATION[0]
    retry_calibration_picked: tuple = RETRY_CALIBRATION[1]
    autostart: bool = False

    @property
    def push_calibration(self) -> tuple:
        """(knots_x, knots_y) of value mode's map of the predicted Q_o* after a push."""
        return (tuple(self.push_calibration_predicted), tuple(self.push_calibration_picked))

    @property
    def retry_calibration(self) -> tuple:
        """(knots_x, knots_y) of the map rating grasps on an object that missed before."""
        return (tuple(self.retry_calibration_predicted), tuple(self.retry_calibration_picked))


PARAM_NAMES = tuple(f.name for f in fields(CycleParams))


#: Bounds check_params adds: the request field's range, a sane number of extra service
#: attempts, and the shortest capture retry (shorter ones call the camera on every pass
#: of the scene wait, flooding it until scene_timeout).
MAX_UINT32 = 2**32 - 1
MAX_RETRIES = 10
MIN_CAPTURE_RETRY = 0.5


def check_params(params: CycleParams) -> CycleParams:
    """Return ``params`` if every value is in range; raise ValueError naming the first not."""
    if params.decision not in DECISION_MODES:
        raise ValueError(f'expected decision in {DECISION_MODES}, got {params.decision!r}')
    if params.decision == 'value' and params.policy not in PREDICTIVE_POLICIES:
        raise ValueError(f'decision value needs a policy that predicts Q_o* '
                         f'{PREDICTIVE_POLICIES}, got {params.policy!r}')
    if not params.policy:
        raise ValueError('expected a non-empty policy')
    if not 0.0 <= params.quality_threshold <= 1.0:
        raise ValueError(f'expected quality_threshold in [0, 1], '
                         f'got {params.quality_threshold}')
    for name in ('max_actions', 'max_consecutive_failures', 'max_pushes_between_picks'):
        if int(getattr(params, name)) < 1:
            raise ValueError(f'expected {name} >= 1, got {getattr(params, name)}')
    for name in ('grasps_per_object', 'retries', 'min_contact_points'):
        if int(getattr(params, name)) < 0:
            raise ValueError(f'expected {name} >= 0, got {getattr(params, name)}')
    if int(params.grasps_per_object) > MAX_UINT32:   # EvaluateGrasps' uint32 field
        raise ValueError(f'expected grasps_per_object <= {MAX_UINT32}, got '
                         f'{params.grasps_per_object}')
    if int(params.retries) > MAX_RETRIES:
        raise ValueError(f'expected retries <= {MAX_RETRIES}, got {params.retries}')
    for name in ('scene_timeout', 'service_timeout', 'motion_timeout', 'moved_tolerance',
                 'node_timeout', 'node_wait', 'miss_radius'):
        value = float(getattr(params, name))
        if not math.isfinite(value) or value <= 0.0:
            raise ValueError(f'expected {name} > 0, got {getattr(params, name)}')
    size = tuple(params.pusher_size)
    if len(size) != 3 or not all(math.isfinite(float(v)) and float(v) > 0.0 for v in size):
        raise ValueError(f'expected pusher_size [depth, width, height], each > 0, got '
                         f'{list(size)}')
    if not math.isfinite(params.frame_acquisition_time) or not \
            0.0 <= params.frame_acquisition_time <= 60.0:
        raise ValueError(f'expected frame_acquisition_time in [0, 60] s, got '
                         f'{params.frame_acquisition_time}')
    if not math.isfinite(params.capture_retry) or not (
            params.capture_retry == 0.0 or params.capture_retry >= MIN_CAPTURE_RETRY):
        raise ValueError(f'expected capture_retry 0 (never) or >= {MIN_CAPTURE_RETRY} s, got '
                         f'{params.capture_retry}')
    try:
        check_calibration_map(*params.push_calibration)
    except ValueError as err:
        raise ValueError(f'expected push_calibration_predicted / _picked as a monotone '
                         f'map: {err}') from None
    try:
        check_calibration_map(*params.retry_calibration)
    except ValueError as err:
        raise ValueError(f'expected retry_calibration_predicted / _picked as a monotone '
                         f'map: {err}') from None
    return params


def params_from_values(values: dict, base: CycleParams = CycleParams()) -> CycleParams:
    """``base`` with the known entries of ``values``, validated as a whole (arrays, as
    rclpy gives them, become tuples)."""
    known = {k: tuple(v) if isinstance(v, (list, array.array, np.ndarray)) else v
             for k, v in values.items() if k in PARAM_NAMES}
    return check_params(replace(base, **known))
