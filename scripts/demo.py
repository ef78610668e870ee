"""make demo: the cell cycle on hard heaps, through the simulated cell's node graph.

Starts, as separate processes in a private ROS domain, the nodes a cell runs, each with
its installed YAML config: ``driver_node`` (mode sim: the pybullet world, the YuMi
stand-in, its simulated PhoXi cloud fusing 3 scans (``scan_multiplier``), ``/execute_push``
and ``/execute_grasp``),
``segmentation_node``, ``grasp_quality_node``, ``planner_node`` and ``cell_cycle_node``.
For each hard heap of ``scripts/demo_heaps`` (drawn as the study's Algorithm 1 draws
them: heaps left when grasping failed; see make_demo_heaps.py) it loads the heap into the
driver (``heap_file`` + ``/load_heap``), starts the cycle (``/cell_cycle/start``) and
prints one line per action from ``/cell_cycle/status`` (grasp or push, Q_o* or the
policy, why, the outcome), then per heap and over all heaps picks, pushes, failures and
the clutter-removal metrics (``push_experiment.clutter_metrics``, as the clutter-removal
study computes them: grasp success, declutter, completion, action efficiency, picks per
hour of the graph's wall time). Before/after top-down images and summary.json go to the
output folder.

    python scripts/demo.py [--decision threshold|value] [--policy NAME] [--heaps N]

``--replay`` instead replays the committed recordings (tests/data) through
``cloud_replay_node`` -> ``segmentation_node`` and prints the objects of every frame.
"""

import argparse
import json
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from graph_launch import Graph, ROOT  # noqa: E402, I100

HEAPS = ROOT / 'scripts' / 'demo_heaps'
# The cell's defaults (segmentation.yaml, the sim camera): for the images only.
SENSOR_TO_BIN = [0.0, 0.0, 0.80, 1.0, 0.0, 0.0, 0.0]
BIN_SIZE = [0.40, 0.30, 0.10]
SHARE = ROOT / 'ros2_ws' / 'install'
#: Scans fused into each simulated cloud (driver_node's scan_multiplier, the PhoXi's
#: CapturingSettings.ScanMultiplier): 3 lowers the frame-to-frame noise of Q_o*
#: (docs/results/quality_noise/summary.json).
SCAN_MULTIPLIER = 3


def config_file(pkg, name):
    path = SHARE / pkg / 'share' / pkg / 'config' / name
    if not path.exists():
        raise FileNotFoundError(f'expected {path}; run make setup')
    return str(path)


class Client:
    """The demo's rclpy side: subscriptions, service and action calls, all with timeouts."""

    def __init__(self, domain_id):
        import rclpy
        from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
        from push_interfaces.msg import CycleStatus, SegmentedScene
        from sensor_msgs.msg import PointCloud2
        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('push_demo', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.scenes = []
        self.clouds = []
        self.node.create_subscription(SegmentedScene, '/perception/objects',
                                      self.scenes.append, 10)
        self.node.create_subscription(PointCloud2, '/camera/points', self.clouds.append,
                                      qos_profile_sensor_data)
        self.statuses = []
        self.node.create_subscription(
            CycleStatus, '/cell_cycle/status', self.statuses.append,
            QoSProfile(depth=50, durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def spin_until(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.05)
        if not predicate():
            raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')

    def call(self, srv_type, name, request, timeout=60.0, retries=2, ready_timeout=60.0):
        """Call a service (up to ``ready_timeout`` s for it to appear, ``timeout`` s for
        each answer); a lost answer is retried ``retries`` times (the demo's calls are
        idempotent: the same request gives the same effect), then reported."""
        client = self.node.create_client(srv_type, name)
        try:
            for attempt in range(retries + 1):
                self.spin_until(client.service_is_ready, ready_timeout, f'service {name}')
                future = client.call_async(request)
                try:
                    self.spin_until(future.done, timeout, f'the answer of {name}')
                except TimeoutError:
                    client.remove_pending_request(future)
                if future.done() and future.exception() is None \
                        and future.result() is not None:
                    return future.result()
                print(f'[demo] {name}: no answer to request {attempt + 1} of {retries + 1} '
                      f'within {timeout:.0f} s', flush=True)
            raise TimeoutError(f'{name} did not answer {retries + 1} requests '
                               f'({timeout:.0f} s each)')
        finally:
            self.node.destroy_client(client)

    def set_params(self, node_name, **values):
        """Set integer or string parameters of ``node_name`` (all accepted, or raise)."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        request = SetParameters.Request()
        for name, value in values.items():
            if isinstance(value, str):
                pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
            else:
                pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                    integer_value=int(value))
            request.parameters.append(Parameter(name=name, value=pv))
        # Answered at once; a first answer lost while discovery completes is retried
        # after 10 s, not 60.
        result = self.call(SetParameters, f'/{node_name}/set_parameters', request,
                           timeout=10.0)
        bad = [r.reason for r in result.results if not r.successful]
        if bad:
            raise RuntimeError(f'{node_name} refused parameters: {bad}')

    def new_cloud(self, after_count, capture=False, timeout=60.0):
        """The first cloud after ``after_count``; re-captures while none arrives.

        Clouds travel best effort (sensor-data QoS), as from the real camera, so a
        frame can be dropped; the sim driver's /capture publishes the same view again.
        """
        from std_srvs.srv import Trigger
        deadline = time.monotonic() + timeout
        if capture:
            self.call(Trigger, '/capture', Trigger.Request())
        while len(self.clouds) <= after_count and time.monotonic() < deadline:
            try:
                self.spin_until(lambda: len(self.clouds) > after_count, 3.0, 'a cloud')
            except TimeoutError:
                self.call(Trigger, '/capture', Trigger.Request())
        if len(self.clouds) <= after_count:
            raise TimeoutError(f'no new /camera/points cloud within {timeout:.0f} s')
        return self.clouds[-1]

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def bin_points(cloud, sensor_to_bin):
    """Valid points of a PointCloud2 in the bin frame, (n, 3) float64."""
    from push_perception.conversions import points_from_cloud_msg
    from push_core.frames import matrix_from_pose, transform_points
    return transform_points(matrix_from_pose(sensor_to_bin), points_from_cloud_msg(cloud))


def save_figure(path, before, after, push, bin_size, title):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    half = np.asarray(bin_size[:2]) / 2.0
    for ax, points, label in ((axes[0], before, 'before'), (axes[1], after, 'after')):
        keep = points[:, 2] > 0.004
        ax.scatter(points[keep, 0], points[keep, 1], c=points[keep, 2], s=0.5,
                   cmap='viridis', vmin=0.0, vmax=0.08)
        ax.add_patch(plt.Rectangle(-half, *(2 * half), fill=False, color='k'))
        ax.set_xlim(-half[0] - 0.01, half[0] + 0.01)
        ax.set_ylim(-half[1] - 0.01, half[1] + 0.01)
        ax.set_aspect('equal')
        ax.set_title(label)
    if push is not None:
        start = np.array([push.start.x, push.start.y])
        end = np.array([push.end.x, push.end.y])
        axes[0].annotate('', xy=end, xytext=start,
                         arrowprops=dict(arrowstyle='->', color='red', lw=2))
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_sim(args):
    out = pathlib.Path(args.out).resolve()
    from yumi_driver_sim.cell_config import reach_params
    out.mkdir(parents=True, exist_ok=True)
    heaps = sorted(HEAPS.glob('heap_*.json'), key=lambda p: int(p.stem.split('_')[1]))
    heaps = heaps[:args.heaps] if args.heaps else heaps
    if not heaps:
        raise FileNotFoundError(f'no heap_*.json in {HEAPS}; run scripts/make_demo_heaps.py')
    policy = args.policy or ('sim_lookahead' if args.decision == 'value' else 'boundary_shear')
    with Graph(out / 'logs') as graph:
        graph.start('yumi_driver_sim', 'driver_node', params={
            'mode': 'sim', 'heap_file': str(heaps[0]), 'publish_rate': 0.0,
            'width': args.width, 'height': args.height, 'scan_multiplier': SCAN_MULTIPLIER},
            ros_args=['--params-file', config_file('yumi_driver_sim', 'cell.yaml')])
        graph.start('push_perception', 'segmentation_node',
                    ros_args=['--params-file', config_file('push_perception',
                                                           'segmentation.yaml')])
        # The driver's workspace rule from its cell.yaml, as the launch files pass it.
        graph.start('grasp_quality', 'grasp_quality_node',
                    params=reach_params(config_file('yumi_driver_sim', 'cell.yaml')),
                    ros_args=['--params-file', config_file('grasp_quality',
                                                           'grasp_quality.yaml')])
        graph.start('push_planner', 'planner_node', params={'seed': args.seed},
                    ros_args=['--params-file', config_file('push_planner', 'planner.yaml')])
        graph.start('push_cell', 'cell_cycle_node', params={
            'decision': args.decision, 'policy': policy, 'max_actions': args.max_actions,
            'capture_retry': 1.0},
            ros_args=['--params-file', config_file('push_cell', 'cell_cycle.yaml')])
        graph.use_in_this_process()
        client = Client(graph.domain_id)
        rows = []
        try:
            print(f'[demo] graph up in ROS_DOMAIN_ID={graph.domain_id}; {len(heaps)} hard '
                  f'heap(s) from {HEAPS.name}/, decision {args.decision}, policy {policy}',
                  flush=True)
            for index, path in enumerate(heaps):
                graph.check_alive()
                rows.append(run_heap(client, index, path, policy, out, args.cycle_timeout))
        finally:
            client.close()
    totals = totals_of(rows)
    (out / 'summary.json').write_text(json.dumps(
        {'decision': args.decision, 'policy': policy, 'max_actions': args.max_actions,
         'totals': totals, 'heaps': rows}, indent=2) + '\n')
    print(totals_line(totals), flush=True)
    print(f'[demo] images and summary.json in {out}', flush=True)


def outcome(before, after) -> str:
    """What the last action did, from two consecutive CycleStatus messages."""
    if after.picks > before.picks:
        return 'picked'
    if after.grasp_failures > before.grasp_failures:
        return 'missed'
    if after.pushes > before.pushes:
        moved = after.pushes_without_motion == before.pushes_without_motion
        return 'executed' if moved else 'executed, moved nothing'
    return 'refused or failed'


def action_line(heap, status, previous, policy) -> str:
    what = status.last_decision
    detail = f'Q_o* {status.last_quality:.3f}'
    if what == 'push':
        detail = f'{policy}, {detail}'
    return (f'[demo] heap {heap} action {status.actions}: {what} ({detail}; '
            f'{status.last_reason}): {outcome(previous, status)}')


def run_heap(client, index, path, policy, out, timeout):
    """Load one hard heap, run the cycle on it until it stops; a summary row."""
    from push_interfaces.msg import CycleStatus
    from std_srvs.srv import Trigger
    heap = json.loads(path.read_text())
    n_objects = len(heap['state']['objects'])
    client.set_params('driver_node', heap_file=str(path))
    n_clouds = len(client.clouds)
    loaded = client.call(Trigger, '/load_heap', Trigger.Request(), timeout=120.0)
    if not loaded.success:
        raise RuntimeError(f'/load_heap failed: {loaded.message}')
    cloud_before = client.new_cloud(n_clouds)
    print(f'[demo] heap {index} ({path.name}, {heap["source"]}): {n_objects} objects, '
          f'Q_o* {heap["q_overall"]:.3f} on ground truth when Algorithm 1 stopped', flush=True)
    n_status = len(client.statuses)
    started = client.call(Trigger, '/cell_cycle/start', Trigger.Request(), retries=0)
    if not started.success:
        raise RuntimeError(f'/cell_cycle/start refused: {started.message}')
    t0 = time.monotonic()
    previous = status = CycleStatus()
    while status.state != 'stopped':
        left = t0 + timeout - time.monotonic()
        client.spin_until(lambda: len(client.statuses) > n_status, max(left, 0.1),
                          'the cycle status')
        status = client.statuses[n_status]
        n_status += 1
        if status.actions > previous.actions:
            print(action_line(index, status, previous, policy), flush=True)
            previous = status
    cloud_after = client.new_cloud(len(client.clouds), capture=True)
    image = out / f'heap_{index:02d}.png'
    save_figure(image, bin_points(cloud_before, SENSOR_TO_BIN),
                bin_points(cloud_after, SENSOR_TO_BIN), None, BIN_SIZE,
                f'heap {index}: {n_objects} objects, {status.picks} picked in '
                f'{status.actions} actions ({status.last_reason})')
    row = {'heap': index, 'file': path.name, 'objects': n_objects,
           'q_overall_ground_truth': heap['q_overall'], 'actions': status.actions,
           'picks': status.picks, 'grasp_failures': status.grasp_failures,
           'pushes': status.pushes, 'failures': status.failures,
           'pushes_without_motion': status.pushes_without_motion,
           'pushes_without_contact': status.pushes_without_contact,
           'stop': status.last_reason, 'image': image.name,
           'seconds': round(time.monotonic() - t0, 1)}
    # No timing in the per-heap lines: two runs print the same ones (summary.json has it;
    # the totals' picks per hour is the one timed number printed).
    print(f'[demo] heap {index}: {row["picks"]}/{n_objects} objects picked in '
          f'{row["actions"]} actions ({row["pushes"]} pushes, {row["failures"]} failures); '
          f'{status.last_reason}', flush=True)
    return row


def clutter_rows(rows) -> list:
    """The demo's heap rows as clutter-removal rounds (push_experiment.clutter_metrics):
    grasps are picks and missed grasps; the cell time is the heap's wall time through
    the graph (the sim driver's motions and the nodes' planning), not the YuMi motion
    model the study uses."""
    return [{'objects': r['objects'], 'picks': r['picks'],
             'grasps': r['picks'] + r['grasp_failures'], 'pushes': r['pushes'],
             'actions': r['actions'], 'cell_seconds': r['seconds']} for r in rows]


def totals_of(rows) -> dict:
    from push_experiment.clutter_metrics import mode_metrics
    keys = ('objects', 'actions', 'picks', 'grasp_failures', 'pushes', 'failures',
            'pushes_without_motion', 'pushes_without_contact')
    totals = {k: sum(r[k] for r in rows) for k in keys}
    totals['heaps'] = len(rows)
    totals['heaps_cleared'] = sum(r['picks'] >= r['objects'] for r in rows)
    totals['clutter_removal'] = {k: round(v, 4) for k, v in
                                 mode_metrics(clutter_rows(rows)).items()}
    return totals


def totals_line(t) -> str:
    c = t['clutter_removal']
    return (f'[demo] {t["heaps"]} heaps: {t["picks"]} picks of {t["objects"]} objects, '
            f'{t["pushes"]} pushes, {t["failures"]} failures, {t["actions"]} actions\n'
            f'[demo] clutter removal: grasp success {c["grasp_success_rate"]:.3f} '
            f'({t["picks"]} of {c["grasps"]} grasps), declutter {c["declutter_rate"]:.3f}, '
            f'completion {c["completion_rate"]:.3f} ({t["heaps_cleared"]} of {t["heaps"]} '
            f'heaps cleared), action efficiency {c["action_efficiency"]:.3f} picks per '
            f'action, {c["picks_per_hour"]:.0f} picks per hour of wall time through the '
            f'graph')


def run_replay(args):
    out = pathlib.Path(args.out).resolve()
    recordings = sorted(p for p in (ROOT / 'tests' / 'data').glob('*.json')
                        if (p.parent / p.stem).is_dir())
    for truth_path in recordings:
        truth = json.loads(truth_path.read_text())
        frames = {f['stamp_ns']: f for f in truth['frames']}
        with Graph(out / 'logs' / truth_path.stem) as graph:
            graph.use_in_this_process()
            client = Client(graph.domain_id)
            try:
                graph.start('push_perception', 'segmentation_node', params={
                    'sensor_to_bin': truth['sensor_to_bin'], 'bin_size': truth['bin_size'],
                    'sensor_frame': truth['frame_id']})
                # Clouds travel best effort (sensor-data QoS), so a megabyte frame can be
                # dropped: loop the recording until every frame's scene has been seen.
                graph.start('push_perception', 'cloud_replay_node', params={
                    'bag': str(truth_path.parent / truth_path.stem), 'rate': 5.0,
                    'loop': True})
                client.spin_until(lambda: set(frames) <= set(stamps(client.scenes)), 60.0,
                                  f'the {len(frames)} frames of {truth_path.stem}')
            finally:
                client.close()
        seen = dict(zip(stamps(client.scenes), client.scenes))
        for i, (stamp, frame) in enumerate(sorted(frames.items())):
            scene = seen[stamp]
            objects = ', '.join(
                f'#{o.id} ({o.centroid.x:+.3f}, {o.centroid.y:+.3f}, {o.centroid.z:.3f}) '
                f'{o.num_points} pts' for o in scene.objects)
            print(f'[demo] {truth_path.stem} frame {i}: {len(scene.objects)} objects '
                  f'(ground truth {len(frame["objects"])}): {objects}', flush=True)


def stamps(scenes):
    return [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in scenes]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--heaps', type=int, default=0,
                        help='run the first N hard heaps (0: all of scripts/demo_heaps)')
    parser.add_argument('--decision', default='threshold', choices=('threshold', 'value'),
                        help="the cycle's decision mode (value: Psi_p > Psi_g, Section III)")
    parser.add_argument('--policy', default='',
                        help='push policy (default boundary_shear; sim_lookahead with '
                             '--decision value)')
    parser.add_argument('--max-actions', type=int, default=10, help='actions per heap')
    parser.add_argument('--seed', type=int, default=0, help="the planner's seed")
    parser.add_argument('--cycle-timeout', type=float, default=600.0,
                        help='longest wait for one heap, s')
    parser.add_argument('--width', type=int, default=640, help='camera width, pixels')
    parser.add_argument('--height', type=int, default=480, help='camera height, pixels')
    parser.add_argument('--out', default='demo_out', help='output folder')
    parser.add_argument('--replay', action='store_true',
                        help='replay tests/data recordings through segmentation instead')
    args = parser.parse_args()
    if args.replay:
        run_replay(args)
    else:
        run_sim(args)


if __name__ == '__main__':
    main()
