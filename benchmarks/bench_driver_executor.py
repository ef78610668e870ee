"""Benchmark of driver_node's executor: following 125 Hz /joint_states (real DDS, in process).

A node shaped like the real-mode driver's monitor (a JointState subscription and a
50 Hz timer in one MutuallyExclusiveCallbackGroup, as ``RealDriverNode``) is spun for
``--seconds`` by :class:`push_ros.executor.SteadyMultiThreadedExecutor` and, as
the baseline in the same process, by rclpy's ``MultiThreadedExecutor`` (4 threads
each); a publisher thread sends 14-joint JointStates at 125 Hz. Printed per executor:
messages handled per second (of 125), the longest gap between two handled messages
(what ``joint_state_timeout`` 0.2 s judges) and the process CPU time per second; then
the ratios. The last line is one JSON object.

    python benchmarks/bench_driver_executor.py [--seconds S]
"""

import argparse
import json
import pathlib
import sys
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'scripts'))

from graph_launch import private_domain_id  # noqa: E402, I100

RATE = 125.0
JOINTS = [f'rob{side}_joint_{n}' for side in 'lr' for n in range(1, 8)]


def run(executor_class, seconds: float, domain: int) -> dict:
    import rclpy
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from sensor_msgs.msg import JointState
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    executor = executor_class(num_threads=4, context=context)
    try:
        sub_node = rclpy.create_node('bench_monitor', context=context)
        pub_node = rclpy.create_node('bench_broadcaster', context=context)
        received = []
        group = MutuallyExclusiveCallbackGroup()
        sub_node.create_subscription(JointState, '/joint_states',
                                     lambda m: received.append(time.monotonic()), 10,
                                     callback_group=group)
        sub_node.create_timer(0.02, lambda: None, callback_group=group)
        pub = pub_node.create_publisher(JointState, '/joint_states', 10)
        executor.add_node(sub_node)
        threading.Thread(target=executor.spin, daemon=True).start()
        stop = threading.Event()

        def publish():
            period, t_next = 1.0 / RATE, time.monotonic()
            while not stop.is_set():
                pub.publish(JointState(name=JOINTS, position=[0.0] * 14, velocity=[0.0] * 14))
                t_next += period
                time.sleep(max(0.0, t_next - time.monotonic()))

        threading.Thread(target=publish, daemon=True).start()
        deadline = time.monotonic() + 30.0  # discovery
        while not received and time.monotonic() < deadline:
            time.sleep(0.05)
        n0, cpu0, t0 = len(received), time.process_time(), time.monotonic()
        time.sleep(seconds)
        t1, cpu1 = time.monotonic(), time.process_time()
        stop.set()
        window = [t for t in received[n0:] if t <= t1]
        gaps = [b - a for a, b in zip(window, window[1:])]
        return {'msgs_per_s': (len(window)) / (t1 - t0),
                'max_gap_s': max(gaps) if gaps else float('inf'),
                'cpu_per_s': (cpu1 - cpu0) / (t1 - t0)}
    finally:
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=8.0)
    args = parser.parse_args()
    from rclpy.executors import MultiThreadedExecutor
    from push_ros.executor import SteadyMultiThreadedExecutor
    domain = private_domain_id()
    steady = run(SteadyMultiThreadedExecutor, args.seconds, domain)
    stock = run(MultiThreadedExecutor, args.seconds, domain)
    for name, r in (('SteadyMultiThreadedExecutor', steady), ('MultiThreadedExecutor', stock)):
        print(f"{name:28s} {r['msgs_per_s']:6.1f} msgs/s of {RATE:.0f}, longest gap "
              f"{r['max_gap_s'] * 1e3:6.1f} ms, CPU {r['cpu_per_s'] * 100:5.1f} %")
    ratios = {'msgs_ratio': steady['msgs_per_s'] / max(stock['msgs_per_s'], 1e-9),
              'cpu_ratio': steady['cpu_per_s'] / max(stock['cpu_per_s'], 1e-9)}
    print(f"steady/stock: messages x{ratios['msgs_ratio']:.2f}, CPU x{ratios['cpu_ratio']:.2f}")
    print(json.dumps({'steady': steady, 'stock': stock, **ratios}))


if __name__ == '__main__':
    main()
