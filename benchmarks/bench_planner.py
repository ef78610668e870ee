"""Benchmark: /plan_push through a running graph, and cloud -> push end to end.

Starts the installed ``planner_node`` and ``segmentation_node`` in a private
ROS_DOMAIN_ID (localhost discovery) and measures, from a separate rclpy client:

1. the ``/plan_push`` round trip (request with the scene in it -> response) for
   seeded random heaps of 2, 10 and 30 boxes, every policy, ``--repeats`` calls per
   (size, policy), heaps cycled; p50/p99 in milliseconds, and the planner's own
   core time (from the response message) beside it;
2. end to end, from publishing an ~800k-point PhoXi-sized cloud (1032 x 772,
   organised, synthetic render of 10 objects with noise and invalid pixels) on
   ``/camera/points`` to receiving the push planned on it: the client waits for
   the ``/perception/objects`` of that stamp, then calls ``/plan_push`` with an
   empty scene (= the latest scene) until the push carries that stamp;
3. for reference, the CPU time of ``plan_push`` in this process on the same heaps
   (the machine is shared: wall-clock figures move with the load average, which is
   printed too).

Transport: a 25 MB cloud sent best-effort (the segmentation node subscribes with
sensor-data QoS) is lost by Fast DDS's default shared-memory port queue (64 slots of
64 KB fragments) on this machine. The benchmark therefore gives the processes it
starts (and its client) a Fast DDS profile with a 128 MB segment and a 4096-slot port
queue: the profile push_perception ships, ``config/fastdds_large_clouds.xml``, used
from the install tree unless FASTRTPS_DEFAULT_PROFILES_FILE is set already; a cell
streaming PhoXi frames needs the same setting.

Usage: ``python benchmarks/bench_planner.py [--repeats 40] [--clouds 12] [--no-cloud]``.
The last line printed is one JSON object, including ``plan_push_p50_ms_10_objects``
and ``cloud_to_push_p50_ms``. Every node started here is stopped on exit.
"""

import argparse
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
INSTALL = ROOT / 'ros2_ws' / 'install'
sys.path.insert(0, str(ROOT / 'scripts'))

from graph_launch import private_domain_id  # noqa: E402, I100

POLICIES = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
            'cluster_diffusion')
SIZES = (2, 10, 30)
HEAPS_PER_SIZE = 5
CLOUD_SHAPE = (1032, 772)          # PhoXi full frame: 796,704 points
CLOUD_OBJECTS = 10
# The large-cloud Fast DDS profile push_perception ships (and installs).
FAST_DDS_PROFILE = (INSTALL / 'push_perception' / 'share' / 'push_perception' / 'config'
                    / 'fastdds_large_clouds.xml')


def percentile_ms(samples, q):
    return round(float(np.percentile(np.asarray(samples) * 1e3, q)), 3)


class Graph:
    """Node processes in a private domain, and one rclpy client node."""

    def __init__(self, log_dir):
        self.domain_id = private_domain_id()
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
        self.log_dir = pathlib.Path(log_dir)
        if 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ:
            if not FAST_DDS_PROFILE.is_file():
                raise FileNotFoundError(f'expected the installed Fast DDS profile '
                                        f'{FAST_DDS_PROFILE}; build the workspace first')
            self.env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(FAST_DDS_PROFILE)
        self.processes = []
        self.context = None
        self.node = None
        self.executor = None

    def start(self, pkg, exe, params):
        args = [str(INSTALL / pkg / 'lib' / pkg / exe), '--ros-args']
        for name, value in params.items():
            text = '[' + ','.join(str(v) for v in value) + ']' if isinstance(
                value, (list, tuple)) else str(value)
            args += ['-p', f'{name}:={text}']
        log = open(self.log_dir / f'{exe}.log', 'w')
        self.processes.append(subprocess.Popen(args, env=self.env, stdout=log,
                                               stderr=subprocess.STDOUT,
                                               start_new_session=True))

    def client(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        # This process's participant must use the same transport profile.
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = self.env['FASTRTPS_DEFAULT_PROFILES_FILE']
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node('bench_planner_client', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self.node

    def spin_until(self, predicate, timeout):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            # spin_once returns as soon as a callback ran; the timeout only bounds an
            # idle wait, so a long one costs no latency and no CPU the nodes need.
            self.executor.spin_once(timeout_sec=min(0.05, max(deadline - time.monotonic(), 0)))
        return True

    def stop(self):
        import rclpy
        if self.node is not None:
            self.executor.remove_node(self.node)
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
        for proc in self.processes:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in self.processes:
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5.0)


def heap_requests(size, seed):
    """PlanPush requests (scene inside) for ``HEAPS_PER_SIZE`` seeded heaps."""
    from push_interfaces.srv import PlanPush
    from push_planner.conversions import scene_msg_from_scene
    from push_planner.synthetic import random_box_scene
    rng = np.random.default_rng(seed + size)
    scenes = [random_box_scene(size, rng, max_tries=50000) for _ in range(HEAPS_PER_SIZE)]
    return [PlanPush.Request(scene=scene_msg_from_scene(s)) for s in scenes]


def call(graph, client, request, timeout=10.0):
    future = client.call_async(request)
    if not graph.spin_until(future.done, timeout):
        raise TimeoutError('/plan_push did not answer')
    return future.result()


def bench_round_trip(graph, repeats, seed):
    """Round-trip times per (size, policy), successes, and core planning times."""
    from push_interfaces.srv import PlanPush
    client = graph.node.create_client(PlanPush, '/plan_push')
    if not graph.spin_until(client.service_is_ready, 30.0):
        raise RuntimeError('planner_node did not come up')
    results = {}
    for size in SIZES:
        requests = heap_requests(size, seed)
        for request in requests:                       # warm-up: imports, caches, DDS
            request.policy = 'max_clearance'
            call(graph, client, request)
        for policy in POLICIES:
            times, core, ok = [], [], 0
            for k in range(repeats):
                request = requests[k % len(requests)]
                request.policy = policy
                start = time.perf_counter()
                response = call(graph, client, request)
                times.append(time.perf_counter() - start)
                ok += response.success
                found = re.search(r'planned in ([0-9.]+) ms', response.message)
                if found:
                    core.append(float(found.group(1)) * 1e-3)
            results[(size, policy)] = (times, core, ok)
    graph.node.destroy_client(client)
    return results


def bench_in_process(repeats, seed):
    """CPU time of ``plan_push`` in this process per size (insensitive to other load)."""
    from push_planner.conversions import scene_from_msg
    from push_planner.policies import plan_push
    from push_planner.scene import BinGeometry, PlannerConfig
    config, figures = PlannerConfig(), {}
    for size in SIZES:
        scenes = [scene_from_msg(r.scene, BinGeometry()) for r in heap_requests(size, seed)]
        times = []
        for policy in POLICIES:
            for k in range(repeats):
                start = time.process_time()
                plan_push(scenes[k % len(scenes)], policy, config, np.random.default_rng(k))
                times.append(time.process_time() - start)
        figures[f'planner_inprocess_cpu_p50_ms_{size}_objects'] = percentile_ms(times, 50)
    return figures


def cloud_message(seed):
    """A synthetic ~800k-point organised cloud in the sensor frame, PhoXi layout."""
    from push_perception import conversions, record_synthetic as rs
    width, height = CLOUD_SHAPE
    camera = rs.Camera(width=width, height=height, f=427.0 * width / 256)
    rng = np.random.default_rng(seed)
    shapes = rs.random_scene(rng, CLOUD_OBJECTS - 4, 2, gap=0.01)
    depth, hit = rs.render(shapes, camera)
    xyz, valid = rs.noisy_frame(depth, camera, rng)
    return conversions.cloud_msg_from_raw(rs.pack_frame(xyz, hit, valid, 'phoxi'),
                                          rs.FRAME_ID)


def bench_cloud_to_push(graph, clouds, seed):
    """Publish clouds; time until the push planned on each arrives."""
    from push_interfaces.msg import SegmentedScene
    from push_interfaces.srv import PlanPush
    from sensor_msgs.msg import PointCloud2
    msg = cloud_message(seed)
    publisher = graph.node.create_publisher(PointCloud2, '/camera/points', 1)
    seen = {}
    graph.node.create_subscription(
        SegmentedScene, '/perception/objects',
        lambda m: seen.setdefault((m.header.stamp.sec, m.header.stamp.nanosec),
                                  (time.perf_counter(), len(m.objects))), 10)
    client = graph.node.create_client(PlanPush, '/plan_push')
    if not graph.spin_until(lambda: client.service_is_ready()
                            and publisher.get_subscription_count() > 0, 30.0):
        raise RuntimeError('segmentation_node/planner_node did not come up')
    totals, scene_times, publish_times, objects, dropped = [], [], [], [], 0
    for k in range(clouds + 2):                         # two warm-up clouds
        stamp = (1000 + k, 0)
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        start = time.perf_counter()
        publisher.publish(msg)
        published = time.perf_counter()  # rclpy: message to C, CDR, into shared memory
        if not graph.spin_until(lambda: stamp in seen, 5.0):
            dropped += 1                                # best-effort: a big cloud lost
            continue
        # max_clearance: the policy that finds a push in nearly every heap; a failure
        # ends the wait too (failures carry no stamp to match).
        request = PlanPush.Request(policy='max_clearance')
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            response = call(graph, client, request)
            got = (response.push.header.stamp.sec, response.push.header.stamp.nanosec)
            if got == stamp or not response.success:
                break
        end = time.perf_counter()
        if k >= 2:
            totals.append(end - start)
            scene_times.append(seen[stamp][0] - start)
            publish_times.append(published - start)
            objects.append(seen[stamp][1])
    return totals, scene_times, publish_times, objects, dropped


def _round_trip_figures(graph, figures, repeats, seed):
    """/plan_push round trips per size and policy into ``figures``, printed per size."""
    results = bench_round_trip(graph, repeats, seed)
    for size in SIZES:
        pooled = sum((results[(size, p)][0] for p in POLICIES), [])
        core = sum((results[(size, p)][1] for p in POLICIES), [])
        figures[f'plan_push_p50_ms_{size}_objects'] = percentile_ms(pooled, 50)
        figures[f'plan_push_p99_ms_{size}_objects'] = percentile_ms(pooled, 99)
        figures[f'planner_core_p50_ms_{size}_objects'] = percentile_ms(core, 50)
        for policy in POLICIES:
            times, _, ok = results[(size, policy)]
            figures[f'{policy}_p50_ms_{size}_objects'] = percentile_ms(times, 50)
            figures[f'{policy}_success_{size}_objects'] = f'{ok}/{len(times)}'
        print(f'{size:2d} objects: /plan_push p50 '
              f'{figures[f"plan_push_p50_ms_{size}_objects"]:.2f} ms, p99 '
              f'{figures[f"plan_push_p99_ms_{size}_objects"]:.2f} ms (core p50 '
              f'{figures[f"planner_core_p50_ms_{size}_objects"]:.2f} ms); '
              + ', '.join(f'{p} {figures[f"{p}_p50_ms_{size}_objects"]:.1f}'
                          for p in POLICIES), flush=True)


def _cloud_figures(graph, figures, clouds, seed):
    """Cloud -> scene -> push timings into ``figures``, printed."""
    totals, scene_times, publish_times, objects, dropped = bench_cloud_to_push(
        graph, clouds, seed)
    figures['cloud_points'] = CLOUD_SHAPE[0] * CLOUD_SHAPE[1]
    figures['cloud_clouds_timed'] = len(totals)
    figures['cloud_clouds_dropped'] = dropped
    figures['cloud_objects_segmented'] = int(np.median(objects)) if objects else 0
    figures['cloud_publish_call_p50_ms'] = percentile_ms(publish_times, 50)
    figures['cloud_to_scene_p50_ms'] = percentile_ms(scene_times, 50)
    figures['cloud_to_push_p50_ms'] = percentile_ms(totals, 50)
    figures['cloud_to_push_p99_ms'] = percentile_ms(totals, 99)
    print(f'cloud ({figures["cloud_points"]} points) -> push: p50 '
          f'{figures["cloud_to_push_p50_ms"]:.1f} ms (publish call '
          f'{figures["cloud_publish_call_p50_ms"]:.1f} ms, to scene '
          f'{figures["cloud_to_scene_p50_ms"]:.1f} ms), {len(totals)} timed, '
          f'{dropped} dropped', flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=40,
                        help='calls per (size, policy)')
    parser.add_argument('--clouds', type=int, default=12, help='end-to-end clouds')
    parser.add_argument('--no-cloud', action='store_true', help='skip the cloud stage')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    figures = {'repeats': args.repeats, 'cpus': os.cpu_count()}
    with tempfile.TemporaryDirectory() as log_dir:
        graph = Graph(log_dir)
        try:
            graph.start('push_planner', 'planner_node', {'seed': args.seed})
            if not args.no_cloud:
                graph.start('push_perception', 'segmentation_node', {
                    'sensor_to_bin': [0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0],
                    'bin_size': [0.40, 0.30, 0.10], 'publish_markers': 'false',
                    'sensor_frame': 'phoxi_camera'})  # record_synthetic's FRAME_ID
            graph.client()
            _round_trip_figures(graph, figures, args.repeats, args.seed)
            if not args.no_cloud:
                _cloud_figures(graph, figures, args.clouds, args.seed)
            else:
                figures['cloud_to_push_p50_ms'] = None
        finally:
            graph.stop()
    figures.update(bench_in_process(args.repeats, args.seed))
    figures['load_average_1min'] = round(os.getloadavg()[0], 2)
    print('in-process plan_push CPU p50: ' + ', '.join(
        f'{size} objects {figures[f"planner_inprocess_cpu_p50_ms_{size}_objects"]:.2f} ms'
        for size in SIZES) + f' (load average {figures["load_average_1min"]})', flush=True)
    print(json.dumps(figures))
    return 0


if __name__ == '__main__':
    sys.exit(main())
