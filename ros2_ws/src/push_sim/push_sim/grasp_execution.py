"""Executing a grasp in the simulated cell: parallel jaws or the suction cup, in pybullet.

::

    outcome = execute_grasp(cell, 'parallel_jaw', position, quat_xyzw, width, object_id)
    outcome.success, outcome.message

A grasp is given as ``grasp_quality`` returns it (``grasp_quality.conversions.
grasp_msg_from_result``): ``position`` is the jaw centre (suction: the contact point),
the orientation's columns are x = jaw axis and z = approach (pointing from the gripper
into the bin), bin frame (the pybullet world of :class:`~push_sim.sim_cell.
SimCell`).

The gripper is a free-floating body, not the YuMi arm: a calibration needs thousands of
grasps at well under a second each (the real arm's plan, ``yumi_motion.grasp_motion``,
tilts the tool along the approach as this gripper does). The free gripper is driven by a
stiff fixed constraint (the arm's position control) and has the geometry
``grasp_quality`` checks grasps with (``grasp_quality.grippers.ParallelJawGripper``:
fingers 8 x 20 x 40 mm at the full 50 mm opening, pads centred on the jaw centre, 70 x
40 x 50 mm palm behind them; ``SuctionGripper``: a 15 mm cup 15 mm long on a 20 x 20 x
60 mm shaft), so what the quality model calls a collision is one here too; collisions of
the arm's links above the gripper are not modelled. Its pose never depends on the arm's
joint state.

Parallel jaw (Dex-Net 2.0 style top-down grasp):

1. approach: the gripper, open, comes down the approach line from above the bin; the
   part of the line that is free (no body within ``clearance``, checked by pybullet's
   closest points) is skipped, the last ``free_run`` metres and beyond are simulated,
   as a guarded move that stops when the gripper feels more than ``contact_force``
   (fingers landing on a wall or on another object stop it there);
2. close: both fingers close with position control limited to the grip force (20 N);
3. lift: 0.10 m straight up with a minimum-jerk profile;
4. hold: 1 s. Success: the object rose at least ``min_rise_fraction`` of the lift and
   still touches both fingers.

Suction: approach along the contact normal (guarded, stops on contact), seal test
(:mod:`push_sim.suction_seal`: ring of the cup cast onto the object), attach
with a fixed constraint at the lip, lift and hold; at every step the wrench the
constraint carries (gravity, inertia, the heap's contacts) is tested against the
seal's limit surface with the quality model's constants, and the seal breaks (the
constraint is removed) when it is exceeded for ``break_steps`` steps in a row.
Success: the seal held and the object rose with the cup.

A picked object leaves the bin (removed from the world and from ``cell.bodies``);
then (``settle=True``) the heap settles. With a ``place`` point (driver_node's
``place_pose``: an output area outside the bin) the grasp goes on with the phases
``place``, ``release`` and ``return`` (:mod:`push_sim.grasp_place`): the held object is
carried in physics to the place point, released over the output tray
(:class:`~push_sim.output_area.OutputArea`, ``cell.output_area``) and the grasp succeeds
when it rests there (the outcome records ``placed_at``); an object that falls off the
gripper on the way fails the grasp (``failure='dropped'``). The carry runs in the
output area's own world: the bin's world is stepped exactly as without a place point
(the same calls, the same bits), so the heap, the ground truth and the camera hold only
what is in the bin, and nothing in the output area touches the bin's objects.
Everything is deterministic: the same heap state and grasp give the same outcome.
"""

import numpy as np
from numpy.typing import ArrayLike
from push_sim import heap
from push_sim.grasp_gripper import CupRun, JawRun
from push_sim.grasp_place import place_held, planned_time
from push_sim.grasp_run import Canceled
# The settings, the request and the results are part of this module's interface
# (re-exported).
from push_sim.grasp_types import (FAILURE_KINDS, GraspExecParams,  # noqa: F401
                                  GraspOutcome)
from push_sim.objects import ObjectSpec
import pybullet
from scipy.spatial.transform import Rotation
from yumi_motion.grasp_request import (check_grasp, GRASP_KINDS,  # noqa: F401
                                       GraspRequest)


def execute_grasp(cell, kind: str, position: ArrayLike, orientation: ArrayLike,
                  width: float, object_id: int | None,
                  params: GraspExecParams | None = None,
                  feedback=None, settle: bool = True,
                  rng: np.random.Generator | None = None,
                  should_cancel=None, place: ArrayLike | None = None) -> GraspOutcome:
    """Execute one grasp on the cell's heap; see the module docstring.

    Parameters
    ----------
    cell : push_sim.sim_cell.SimCell
        With a loaded or restored heap. The picked object is removed from it.
    kind, position, orientation, width, object_id
        See :func:`check_grasp`.
    params : GraspExecParams, optional
    feedback : callable(progress, phase), optional
        Called at every phase change and about every 50 ms of simulated time with
        progress in [0, 1] over the grasp's motion and the phase name.
    settle : bool
        Let the heap settle after the grasp (leave False when the heap is restored next).
    rng : numpy.random.Generator, optional
        Draws the execution error when ``params`` has position or rotation noise
        (required then, so that the same seed gives the same outcome).
    should_cancel : callable() -> bool, optional
        Polled every step; when true the gripper lets go (the jaws open, the seal is
        released), leaves, and the outcome has ``canceled=True``.
    place : (3,) float, optional
        Place point, bin frame: the picked object is carried there and released into
        the output area (``cell.output_area(place)``; see the module docstring).

    Returns
    -------
    GraspOutcome

    Raises
    ------
    ValueError
        A bad grasp (see :func:`check_grasp`), no heap loaded, a place point with no
        output tray beside the bin, or a heap object the output area cannot rebuild;
        nothing moved.
    """
    params = params or GraspExecParams()
    area = None
    if place is not None:
        place = np.asarray(place, dtype=np.float64)
        if place.shape != (3,) or not np.all(np.isfinite(place)):
            raise ValueError(f'expected a finite place point (3,), got {place.tolist()}')
        rebuilt = [i for i, spec in cell.specs.items() if not isinstance(spec, ObjectSpec)]
        if rebuilt:
            raise ValueError(f'expected heap objects described by an ObjectSpec with a '
                             f'place point (the output area rebuilds the carried object), '
                             f'got objects {rebuilt}')
    if not cell.has_heap:
        raise ValueError('expected a loaded heap, got none (call load_heap first)')
    grasp = check_grasp(kind, position, orientation, width, object_id, cell.bodies.keys(),
                        params.jaw)
    if place is not None:
        area = cell.output_area(place)
    grasp = _perturbed(grasp, params, rng)
    run = (JawRun if grasp.kind == 'parallel_jaw' else CupRun)(cell, grasp, params, feedback,
                                                               should_cancel)
    if area is not None:
        run.planned += planned_time(run, place, cell.config.layout)
    held = None
    try:
        outcome = run.execute()
        if outcome.success and area is not None:
            held = run.snapshot()    # reads only: the bin's world steps on as without
    except Canceled:
        outcome = GraspOutcome(False, f'canceled during {run.phase}', run.phase,
                               run._rise(), canceled=True, failure='canceled')
    finally:
        run.cleanup()
    outcome.duration = run.t
    outcome.object_id = run.object_id
    spec = None
    if outcome.success:
        pybullet.removeBody(cell.bodies.pop(run.object_id), physicsClientId=cell.client)
        spec = cell.specs.pop(run.object_id)
    if settle and cell.bodies:
        outcome.duration += heap.settle(cell.client, list(cell.bodies.values()),
                                        cell.config.heap, cell.config.bin.time_step)
    if held is not None:
        settled = outcome.duration - run.t
        try:
            outcome = place_held(cell, run, held, spec, area, place, outcome)
        finally:
            run.cleanup()
        outcome.duration += settled
        if outcome.dropped_to == 'bin' and settle:
            outcome.duration += heap.settle(cell.client, list(cell.bodies.values()),
                                            cell.config.heap, cell.config.bin.time_step)
    return outcome


def _perturbed(grasp: GraspRequest, params: GraspExecParams,
               rng: np.random.Generator | None) -> GraspRequest:
    """The grasp moved by the execution error of ``params`` (unchanged without noise)."""
    if params.position_noise == 0.0 and params.rotation_noise == 0.0:
        return grasp
    if rng is None:
        raise ValueError('expected an rng with execution noise (position_noise or '
                         'rotation_noise > 0), got None')
    shift = rng.normal(scale=params.position_noise, size=3)
    turn = Rotation.from_rotvec(rng.normal(scale=params.rotation_noise, size=3))
    return GraspRequest(grasp.kind, grasp.position + shift,
                        turn.as_matrix() @ grasp.rotation, grasp.width, grasp.object_id)
