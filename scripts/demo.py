"""make demo: the simulated cell graph on seeded heaps.

Starts, as separate processes in a private ROS domain, the same nodes the cell runs:
``driver_node`` (mode sim: the pybullet world and its simulated PhoXi cloud),
``segmentation_node``, ``grasp_quality_node`` and ``planner_node``. For each heap it
loads the heap by seed, waits for the segmented scene of the new cloud, asks
``/evaluate_grasps`` for Q_o* before, ``/plan_push`` for a push (the policies in turn),
executes it through the ``/execute_push`` action, and evaluates the scene of the cloud
taken after the push. Before/after top-down images with the push arrow (like the
paper's Figs. 4 and 5) go to the output folder.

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

POLICIES = ['boundary_shear', 'free_space', 'max_clearance', 'cluster_diffusion',
            'quasi_random']
SHARE = ROOT / 'ros2_ws' / 'install'


def config_file(pkg, name):
    path = SHARE / pkg / 'share' / pkg / 'config' / name
    if not path.exists():
        raise FileNotFoundError(f'expected {path}; run make setup')
    return str(path)


class Client:
    """The demo's rclpy side: subscriptions, service and action calls, all with timeouts."""

    def __init__(self, domain_id):
        import rclpy
        from rclpy.qos import qos_profile_sensor_data
        from push_interfaces.msg import SegmentedScene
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

    def spin_until(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.05)
        if not predicate():
            raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')

    def call(self, srv_type, name, request, timeout=60.0, retries=2):
        """Call a service; a lost answer is retried ``retries`` times (the demo's calls
        are idempotent: the same request gives the same effect), then reported."""
        client = self.node.create_client(srv_type, name)
        try:
            for attempt in range(retries + 1):
                self.spin_until(client.service_is_ready, timeout, f'service {name}')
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
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        request = SetParameters.Request()
        for name, value in values.items():
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value))
            request.parameters.append(Parameter(name=name, value=pv))
        result = self.call(SetParameters, f'/{node_name}/set_parameters', request)
        bad = [r.reason for r in result.results if not r.successful]
        if bad:
            raise RuntimeError(f'{node_name} refused parameters: {bad}')

    def execute_push(self, push, timeout=120.0):
        from rclpy.action import ActionClient
        from push_interfaces.action import ExecutePush
        client = ActionClient(self.node, ExecutePush, '/execute_push')
        try:
            self.spin_until(client.server_is_ready, timeout, 'action /execute_push')
            goal = ExecutePush.Goal(push=push)
            sent = client.send_goal_async(goal)
            self.spin_until(sent.done, timeout, 'goal acceptance')
            handle = sent.result()
            if not handle.accepted:
                return False, 'goal rejected'
            done = handle.get_result_async()
            self.spin_until(done.done, timeout, 'push result')
            result = done.result().result
            return result.success, result.message
        finally:
            client.destroy()

    def next_scene(self, after_count, timeout=60.0):
        """The first scene after ``after_count``; re-captures if a cloud was lost.

        Clouds travel best effort (sensor-data QoS), as from the real camera, so a
        frame can be dropped; the sim driver's /capture publishes the current view again.
        """
        from std_srvs.srv import Trigger
        deadline = time.monotonic() + timeout
        while len(self.scenes) <= after_count and time.monotonic() < deadline:
            try:
                self.spin_until(lambda: len(self.scenes) > after_count, 5.0, 'a scene')
            except TimeoutError:
                self.call(Trigger, '/capture', Trigger.Request())
        if len(self.scenes) <= after_count:
            raise TimeoutError(f'no new /perception/objects scene within {timeout:.0f} s')
        return self.scenes[-1]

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
    from push_interfaces.srv import EvaluateGrasps, PlanPush
    from std_srvs.srv import Trigger
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    sensor_to_bin = [0.0, 0.0, 0.80, 1.0, 0.0, 0.0, 0.0]
    bin_size = [0.40, 0.30, 0.10]
    with Graph(out / 'logs') as graph:
        graph.start('yumi_driver_sim', 'driver_node', params={
            'mode': 'sim', 'n_objects': args.objects, 'heap_seed': args.seed,
            'publish_rate': 0.0, 'width': args.width, 'height': args.height},
            ros_args=['--params-file', config_file('yumi_driver_sim', 'cell.yaml')])
        graph.start('push_perception', 'segmentation_node',
                    ros_args=['--params-file', config_file('push_perception',
                                                           'segmentation.yaml')])
        graph.start('grasp_quality', 'grasp_quality_node')
        graph.start('push_planner', 'planner_node', params={'seed': args.seed},
                    ros_args=['--params-file', config_file('push_planner', 'planner.yaml')])
        graph.use_in_this_process()
        client = Client(graph.domain_id)
        rows = []
        try:
            print(f'[demo] graph up in ROS_DOMAIN_ID={graph.domain_id}; '
                  f'{args.heaps} heap(s) of {args.objects} objects, seeds from {args.seed}')
            for k in range(args.heaps):
                graph.check_alive()
                rows.append(run_heap(client, k, args, sensor_to_bin, bin_size, out,
                                     Trigger, EvaluateGrasps, PlanPush))
        finally:
            client.close()
    summary = out / 'summary.json'
    summary.write_text(json.dumps(rows, indent=2))
    gains = [r['q_after'] - r['q_before'] for r in rows if r['executed']]
    print(f'[demo] {len(gains)}/{len(rows)} pushes executed; mean Q_o* gain '
          f'{np.mean(gains) if gains else float("nan"):+.3f}')
    print(f'[demo] images and summary.json in {out}')


def evaluate(client, EvaluateGrasps, scene):
    response = client.call(EvaluateGrasps, '/evaluate_grasps',
                           EvaluateGrasps.Request(scene=scene))
    if not response.success:
        raise RuntimeError(f'/evaluate_grasps failed: {response.message}')
    return response


def run_heap(client, k, args, sensor_to_bin, bin_size, out, Trigger, EvaluateGrasps,
             PlanPush):
    seed = args.seed + k
    policy = POLICIES[k % len(POLICIES)] if args.policy == 'all' else args.policy
    t0 = time.monotonic()
    client.set_params('driver_node', heap_seed=seed)
    n_scenes, n_clouds = len(client.scenes), len(client.clouds)
    loaded = client.call(Trigger, '/load_heap', Trigger.Request(), timeout=120.0)
    if not loaded.success:
        raise RuntimeError(f'/load_heap failed: {loaded.message}')
    scene = client.next_scene(n_scenes)
    client.spin_until(lambda: len(client.clouds) > n_clouds, 30.0, 'the heap cloud')
    cloud_before = client.clouds[-1]
    before = evaluate(client, EvaluateGrasps, scene)
    plan = client.call(PlanPush, '/plan_push', PlanPush.Request(policy=policy, scene=scene))
    row = {'heap': k, 'seed': seed, 'policy': policy, 'objects_seen': len(scene.objects),
           'q_before': before.overall_quality, 'qj_before': before.parallel_jaw_quality,
           'qs_before': before.suction_quality, 'executed': False}
    push = plan.push if plan.success else None
    if plan.success:
        n_scenes, n_clouds = len(client.scenes), len(client.clouds)
        ok, message = client.execute_push(plan.push)
        row['executed'] = ok
        row['push_message'] = message
        if ok:
            scene_after = client.next_scene(n_scenes)
            client.spin_until(lambda: len(client.clouds) > n_clouds, 30.0, 'the new cloud')
        else:
            scene_after = scene
    else:
        row['push_message'] = plan.message
        scene_after = scene
    after = evaluate(client, EvaluateGrasps, scene_after) if row['executed'] else before
    row.update(q_after=after.overall_quality, qj_after=after.parallel_jaw_quality,
               qs_after=after.suction_quality)
    image = out / f'heap_{k:02d}_{policy}.png'
    save_figure(image, bin_points(cloud_before, sensor_to_bin),
                bin_points(client.clouds[-1], sensor_to_bin), push, bin_size,
                f'heap {k} (seed {seed}), {policy}: Q_o* {row["q_before"]:.2f} -> '
                f'{row["q_after"]:.2f}')
    row['image'] = str(image)
    describe(row, push, time.monotonic() - t0, args.heaps)
    return row


def describe(row, push, seconds, total):
    if push is not None:
        what = (f'push ({push.start.x:+.3f}, {push.start.y:+.3f}) -> '
                f'({push.end.x:+.3f}, {push.end.y:+.3f}) on object {push.object_id}')
    else:
        what = 'no push'
    status = 'executed' if row['executed'] else f'not executed: {row["push_message"]}'
    print(f'[demo] heap {row["heap"] + 1}/{total} seed {row["seed"]} '
          f'({row["objects_seen"]} objects seen) {row["policy"]}: {what}, {status}; '
          f'Q_o* {row["q_before"]:.3f} -> {row["q_after"]:.3f} '
          f'(Q_j* {row["qj_before"]:.3f} -> {row["qj_after"]:.3f}, '
          f'Q_s* {row["qs_before"]:.3f} -> {row["qs_after"]:.3f}) [{seconds:.1f} s]',
          flush=True)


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
    parser.add_argument('--heaps', type=int, default=5, help='number of seeded heaps')
    parser.add_argument('--seed', type=int, default=1, help='seed of the first heap')
    parser.add_argument('--objects', type=int, default=8, help='objects per heap')
    parser.add_argument('--policy', default='all',
                        help="a policy name, or 'all' to take the five in turn")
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
