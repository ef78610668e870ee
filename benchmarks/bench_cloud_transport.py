"""Benchmark: a full PhoXi frame from another process, publish -> callback -> SegmentedScene.

The publisher is the PhoXi stand-in (tests/standins/phoxi_standin.py) in its own process
with a plain environment (no Fast DDS profile: the real driver does not load ours),
reliable ``SystemDefaultsQoS`` as the driver, organised frames with (0, 0, 0) invalid
points, stamped at publish time. Latency = receive time - header stamp (one clock).

1. Transport matrix (what decided segmentation_node's QoS): a subscriber process with
   reliable or best-effort QoS, with or without our large-cloud profile, optionally
   with ``--load`` busy processes competing for the 2 cores; frames received out of
   frames published after the first arrival, median and p95 publish-to-callback.
2. Shipped settings: the subscriber made exactly as segmentation_node makes it
   (:data:`push_perception.segmentation_node.CLOUD_QOS`, raw, and
   :func:`~push_perception.segmentation_node.apply_transport_defaults`), then the
   installed ``segmentation_node`` started plainly: publish-to-SegmentedScene latency.

Usage: ``python benchmarks/bench_cloud_transport.py [--frames 30] [--rate 2]
[--matrix] [--load 2] [--fields combined] [--width 1032 --height 772]``.
The last line printed is one JSON object with the figures (with ``--matrix``,
``delivered_ratio_shipped_vs_best_effort``: frames delivered with the shipped settings
over frames delivered to the old best-effort subscription, same run).
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
STANDIN = ROOT / 'tests' / 'standins' / 'phoxi_standin.py'
sys.path.insert(0, str(ROOT / 'scripts'))

from graph_launch import executable, private_domain_id  # noqa: E402, I100


def percentile(values, q):
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


def plain_env(domain_id):
    env = dict(os.environ)
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        env.pop(name, None)
    env.update({'ROS_DOMAIN_ID': str(domain_id), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'PYTHONUNBUFFERED': '1'})
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    return env


def subscriber(reliability, profile, count, timeout, topic):
    """Child process: receive ``count`` clouds, print one JSON line of stamps and latencies."""
    from push_perception import segmentation_node as sn
    if profile == 'shipped':
        sn.apply_transport_defaults()
    elif profile == 'on':
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(sn.large_clouds_profile())
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from push_perception.cloud import raw_cloud_from_cdr
    from sensor_msgs.msg import PointCloud2
    rclpy.init()
    node = rclpy.create_node('bench_cloud_subscriber')
    if reliability == 'shipped':
        qos = sn.CLOUD_QOS
    else:
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE
                         if reliability == 'reliable' else ReliabilityPolicy.BEST_EFFORT)
    got = []

    def on_cloud(data):
        now = node.get_clock().now().nanoseconds
        _, head = raw_cloud_from_cdr(data)
        stamp = head.sec * 10**9 + head.nanosec
        got.append((stamp, (now - stamp) * 1e-6))

    node.create_subscription(PointCloud2, topic, on_cloud, qos, raw=True)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and len(got) < count:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({'stamps': [g[0] for g in got], 'latency_ms': [g[1] for g in got]}))
    node.destroy_node()
    rclpy.try_shutdown()


class Standin:
    """The PhoXi stand-in process and the stamps it published."""

    def __init__(self, env, args, log_dir):
        self.log = open(log_dir / f'standin-{env["ROS_DOMAIN_ID"]}.log', 'w+')
        cmd = [sys.executable, str(STANDIN), '--width', str(args.width), '--height',
               str(args.height), '--rate', str(args.rate), '--fields', args.fields,
               '--topic', '/camera/points']
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def lines(self):
        self.log.flush()
        self.log.seek(0)
        return [line.split() for line in self.log if line.startswith('published ')]

    def stamps(self):
        return [int(words[2]) for words in self.lines()]

    def publish_ms(self):
        return [float(words[3]) for words in self.lines()]

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=10)
        self.log.close()


def publisher_env(env, args):
    """The stand-in's environment: plain, or with our profile (--publisher-profile)."""
    if not args.publisher_profile:
        return env
    share = executable('push_perception', 'segmentation_node').parents[2] / 'share'
    return dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(
        share / 'push_perception' / 'config' / 'fastdds_large_clouds.xml'))


def run_subscriber(args, reliability, profile, log_dir):
    domain = private_domain_id()
    env = plain_env(domain)
    pub = Standin(publisher_env(env, args), args, log_dir)
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in
            range(args.load)]
    try:
        out = subprocess.run([sys.executable, __file__, '--subscriber', reliability, profile,
                              '--frames', str(args.frames)], env=env, capture_output=True,
                             text=True, timeout=args.timeout + 30)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
        published = pub.stamps()
        pub.stop()
    if out.returncode != 0 or not out.stdout.strip():
        raise RuntimeError(f'subscriber process failed ({out.returncode}): {out.stderr[-2000:]}')
    res = json.loads(out.stdout.strip().splitlines()[-1])
    got = res['stamps']
    if got:
        window = [s for s in published if got[0] <= s <= got[-1]]
        loss = 1.0 - len(set(got) & set(window)) / max(1, len(window))
    else:
        loss = 1.0
    lat = res['latency_ms']
    return {'received': len(got), 'published_in_window': len(window) if got else 0,
            'lost_fraction': round(loss, 3),
            'median_ms': round(statistics.median(lat), 1) if lat else None,
            'p95_ms': round(percentile(lat, 95), 1) if lat else None}


def run_node(args, log_dir):
    """The installed segmentation_node, started plainly: publish-to-scene latency."""
    import rclpy
    from push_interfaces.msg import SegmentedScene
    domain = private_domain_id()
    env = plain_env(domain)
    share = executable('push_perception', 'segmentation_node').parents[2] / 'share'
    config = share / 'push_perception' / 'config' / 'segmentation.yaml'
    log = open(log_dir / 'segmentation_node.log', 'w')
    node_proc = subprocess.Popen([str(executable('push_perception', 'segmentation_node')),
                                  '--ros-args', '--params-file', str(config)], env=env,
                                 stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    pub = Standin(publisher_env(env, args), args, log_dir)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('bench_scene_subscriber', context=context)
    lat, objects = [], []

    def on_scene(msg):
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        lat.append((node.get_clock().now().nanoseconds - stamp) * 1e-6)
        objects.append(len(msg.objects))

    node.create_subscription(SegmentedScene, '/perception/objects', on_scene, 10)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + args.timeout
    try:
        while time.monotonic() < deadline and len(lat) < args.frames:
            executor.spin_once(timeout_sec=0.1)
    finally:
        published = pub.stamps()
        publish_ms = pub.publish_ms()
        pub.stop()
        node_proc.terminate()
        node_proc.wait(timeout=10)
        log.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return {'scenes': len(lat), 'published': len(published),
            'objects_per_scene': sorted(set(objects)),
            'publisher_publish_call_median_ms': round(statistics.median(publish_ms), 1)
            if publish_ms else None,
            'median_ms': round(statistics.median(lat), 1) if lat else None,
            'p95_ms': round(percentile(lat, 95), 1) if lat else None}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--subscriber', nargs=2, metavar=('QOS', 'PROFILE'),
                        help=argparse.SUPPRESS)
    parser.add_argument('--frames', type=int, default=30)
    parser.add_argument('--rate', type=float, default=2.0)
    parser.add_argument('--width', type=int, default=1032)
    parser.add_argument('--height', type=int, default=772)
    parser.add_argument('--fields', choices=['xyz', 'combined'], default='combined')
    parser.add_argument('--load', type=int, default=0, help='busy processes during runs')
    parser.add_argument('--matrix', action='store_true',
                        help='also reliable/best-effort x profile on/off')
    parser.add_argument('--timeout', type=float, default=120.0)
    parser.add_argument('--publisher-profile', action='store_true',
                        help='give the stand-in our profile too (the real driver has none)')
    args = parser.parse_args()
    if args.subscriber:
        subscriber(*args.subscriber, args.frames, args.timeout, '/camera/points')
        return
    import tempfile
    figures = {'width': args.width, 'height': args.height, 'fields': args.fields,
               'rate_hz': args.rate, 'load_processes': args.load,
               'publisher_profile': args.publisher_profile}
    with tempfile.TemporaryDirectory() as tmp:
        log_dir = pathlib.Path(tmp)
        configs = [('shipped', 'shipped')]
        if args.matrix:
            configs += [(r, p) for r in ('reliable', 'best_effort') for p in ('off', 'on')]
        for reliability, profile in configs:
            res = run_subscriber(args, reliability, profile, log_dir)
            print(f'callback  qos={reliability:<11} profile={profile:<7} {res}', flush=True)
            figures[f'callback_{reliability}_profile_{profile}'] = res
        if args.matrix:  # the baseline: the node's old best-effort subscription, no profile
            old = 1 - figures['callback_best_effort_profile_off']['lost_fraction']
            new = 1 - figures['callback_shipped_profile_shipped']['lost_fraction']
            figures['delivered_ratio_shipped_vs_best_effort'] = round(new / max(old, 1e-3), 1)
            print(f'delivered: shipped {new:.2f} vs old best effort {old:.2f} of frames',
                  flush=True)
        res = run_node(args, log_dir)
        print(f'scene     segmentation_node (installed config, plain env) {res}', flush=True)
        figures['publish_to_scene'] = res
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
