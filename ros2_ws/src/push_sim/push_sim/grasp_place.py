"""The carry of a picked object to the place point, its release and the gripper's
return: the phases ``place``, ``release`` and ``return`` of
:func:`push_sim.grasp_execution.execute_grasp` with a place point.

When the hold succeeded, the bin's world is left exactly as without a place point (the
gripper and the object are taken out of it, the heap settles) and the grasp goes on in
the :class:`~push_sim.output_area.OutputArea`'s own world, which holds the bin's walls
and the table but not the heap: the gripper and the object are rebuilt there as they
were at the end of the hold (poses, velocities, finger joints, the seal), and

1. ``place``: the tool point (the jaws' fingertips, half a finger below the jaw centre;
   the cup's lip) goes straight up to the layout's ``approach_height`` or the carry
   height (:func:`~yumi_motion.grasp_motion.carry_floor`), whichever is higher (if the
   hold ended lower), in a straight line to
   :data:`~yumi_motion.grasp_motion.PLACE_CLEARANCE` above the place point (or the carry
   height), and down to it: the heights of the real arm's place path.
   Each segment has a minimum-jerk profile at ``carry_speed`` on average. The hold test
   of the lift runs at every step (jaws: both fingers touch the object; cup: the seal's
   wrench limit);
2. ``release``: the jaws open (or the seal is let go) and the gripper waits
   ``release_time``;
3. ``return``: the gripper rises ``PLACE_CLEARANCE`` and leaves the world; the tray's
   objects settle. The grasp succeeded when the object rests inside the tray.

An object that falls off the gripper on the way (or a cancel: the gripper lets go) is a
failure (``'dropped'``): it falls in the output world; while its centre is over the
bin's interior it is moved back into the bin's world, with its pose and velocity, and
falls onto the heap there; else it rests in the tray or on the table (then it is gone
from both).
"""

import numpy as np
from numpy.typing import NDArray
from push_sim import heap
from push_sim.grasp_run import Canceled, GraspRun, Held, segment_time
from push_sim.grasp_types import GraspExecParams, GraspOutcome
from push_sim.output_area import OutputArea
import pybullet
from yumi_motion.cell_layout import CellLayout
from yumi_motion.grasp_motion import carry_floor, PLACE_CLEARANCE


def tool_offset(run: GraspRun) -> NDArray:
    """Vector from the gripper body's origin to its tool point (bin frame)."""
    down = run.grasp.rotation[:, 2]
    if run.grasp.kind == 'parallel_jaw':
        return 0.5 * run.params.jaw.finger_length * down
    return np.zeros(3)


def carry_waypoints(base: NDArray, place: NDArray, offset: NDArray, layout: CellLayout,
                    grasp_tool_z: float) -> list:
    """The gripper body's targets of the ``place`` phase from ``base``: up, over, down.

    ``grasp_tool_z`` is the tool point's height above the floor at the grasp (it sets
    the carry height, as on the real arm).
    """
    floor = carry_floor(layout, grasp_tool_z)
    tool = base + offset
    rise = base + [0.0, 0.0, max(0.0, max(layout.approach_height, floor) - float(tool[2]))]
    above = place + [0.0, 0.0, max(PLACE_CLEARANCE, floor - float(place[2]))] - offset
    return [rise, above, place - offset]


def grasp_tool_z(run: GraspRun) -> float:
    """Height above the floor of the grasp's tool point as planned, m."""
    return float((run.grasp.position + tool_offset(run))[2])


def planned_time(run: GraspRun, place: NDArray, layout: CellLayout) -> float:
    """Expected simulated seconds of place, release and return (for progress)."""
    p = run.params
    base = run.grasp.position + [0.0, 0.0, p.lift_height]
    points = [base] + carry_waypoints(base, place, tool_offset(run), layout,
                                      grasp_tool_z(run))
    carry = sum(segment_time(a, b, p.carry_speed) for a, b in zip(points, points[1:]))
    opening = p.close_time if run.grasp.kind == 'parallel_jaw' else 0.0
    return carry + opening + p.release_time + segment_time(
        np.zeros(3), [0.0, 0.0, PLACE_CLEARANCE], p.carry_speed)


def place_held(cell, run: GraspRun, held: Held, spec, area: OutputArea,
               place: NDArray, lifted: GraspOutcome) -> GraspOutcome:
    """Carry, release and return (see the module docstring); the grasp's outcome.

    ``cell`` is the SimCell whose heap the object was picked from (already taken out
    of it), ``lifted`` the successful outcome of the hold.
    """
    p: GraspExecParams = run.params
    obj_id = run.object_id
    body = heap.spawn_object(area.client, spec, held.object_pose, cell.friction,
                             cell.config.objects, cell.config.cache_dir)
    run.transfer(area.client, held, body)
    targets = carry_waypoints(np.asarray(held.position), place, tool_offset(run),
                              cell.config.layout, grasp_tool_z(run))
    why = ''
    try:
        run._report('place', True)
        for end in targets:
            why = run.move_line(end, p.carry_speed, 'place')
            if why:
                break
        if not why:
            run.check = None
            run._report('release', True)
            run.release()
            run.wait((p.close_time if run.grasp.kind == 'parallel_jaw' else 0.0)
                     + p.release_time, 'release')
            run._report('return', True)
            run.move_line(targets[-1] + [0.0, 0.0, PLACE_CLEARANCE], p.carry_speed, 'return')
            run.planned = run.t          # the motion is over: progress 1
            run._report('return', True)
    except Canceled:
        run.cleanup()
        where, t = _fall(cell, area, body, obj_id, spec)
        return _dropped(lifted, f'canceled during {run.phase}; the object fell '
                        f'{WHERE[where]}', run.phase, True, where, run.t + t)
    run.cleanup()
    if why:
        where, t = _fall(cell, area, body, obj_id, spec)
        return _dropped(lifted, f'grasp failed during the place: {why}; the object fell '
                        f'{WHERE[where]}', 'place', False, where, run.t + t)
    t = heap.settle(area.client, list(area.bodies.values()) + [body], cell.config.heap,
                    cell.config.bin.time_step)
    pose = heap.body_pose(area.client, body)
    if not area.contains(pose):
        pybullet.removeBody(body, physicsClientId=area.client)
        return _dropped(lifted, f'released at the place point, the object came to rest '
                        f'outside the output area at {np.round(pose[:3], 3).tolist()} m',
                        'return', False, 'outside', run.t + t)
    area.bodies[obj_id] = body
    lifted.phase, lifted.placed_at = 'return', tuple(float(v) for v in place)
    lifted.message += (f'; placed at {np.round(place, 4).tolist()} m (bin frame), '
                       'released, at rest in the output area, gripper returned')
    lifted.duration = run.t + t
    return lifted


#: Where a dropped object came to rest (:attr:`GraspOutcome.dropped_to`) -> the words.
WHERE = {'bin': 'into the bin', 'output': 'into the output area',
         'outside': 'outside the bin and the output area'}


def _dropped(lifted: GraspOutcome, message: str, phase: str, canceled: bool, where: str,
             duration: float) -> GraspOutcome:
    return GraspOutcome(False, message, phase, rise=lifted.rise,
                        contact_stop=lifted.contact_stop, sealed=lifted.sealed,
                        duration=duration, object_id=lifted.object_id, canceled=canceled,
                        failure='canceled' if canceled else 'dropped', dropped_to=where)


def _fall(cell, area: OutputArea, body: int, obj_id: int, spec) -> tuple[str, float]:
    """Let a dropped object fall; where it ended (a key of :data:`WHERE`) and the
    simulated seconds."""
    hp, dt = cell.config.heap, cell.config.bin.time_step
    length, width = cell.config.bin.size[:2]
    quiet_steps = max(1, int(round(hp.quiet_time / dt)))
    steps = quiet = 0
    while True:
        pose = heap.body_pose(area.client, body)
        if abs(pose[0]) <= 0.5 * length and abs(pose[1]) <= 0.5 * width:
            velocity = pybullet.getBaseVelocity(body, physicsClientId=area.client)
            pybullet.removeBody(body, physicsClientId=area.client)
            back = heap.spawn_object(cell.client, spec, pose, cell.friction,
                                     cell.config.objects, cell.config.cache_dir)
            pybullet.resetBaseVelocity(back, *velocity, physicsClientId=cell.client)
            cell.add_body(obj_id, back, spec)
            return 'bin', steps * dt
        if steps * dt >= hp.max_time or quiet >= quiet_steps:
            break
        pybullet.stepSimulation(physicsClientId=area.client)
        steps += 1
        quiet = quiet + 1 if not heap.moving(area.client, [body], hp) else 0
    if area.contains(pose):
        area.bodies[obj_id] = body
        return 'output', steps * dt
    pybullet.removeBody(body, physicsClientId=area.client)
    return 'outside', steps * dt
