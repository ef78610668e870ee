"""Load benchmark (not a test): many concurrent clients of /plan_push and /evaluate_grasps.

Starts the installed ``planner_node`` and ``grasp_quality_node`` in a private
ROS_DOMAIN_ID (localhost discovery, default Fast DDS settings), then, as separate
client processes (each its own rclpy context and DDS participant):

1. ``--plan-clients`` (8) x ``--plan-calls`` (1,000) ``/plan_push`` requests carrying
   a seeded 10-box heap, the five policies in turn;
2. ``--grasp-clients`` (4) x ``--grasp-calls`` (200) ``/evaluate_grasps`` requests
   carrying a 3-box observed scene, 100 grasps per object.

Every client calls the way the project's clients do (tests/graph_utils.py): it waits
``--timeout`` seconds for an answer, then drops the pending request and sends it again
(the calls are idempotent), at most ``--retries`` times. Per phase it prints: calls
answered, calls that needed a retry, calls lost (no answer after every retry), the
round-trip p50 and p99 of answered calls (ms, from the first send), the answers that
were refusals, and the node's resident memory (VmRSS) before the phase and after it.

``--worst-case`` instead times one request at the nodes' default limits, in this
process (the nodes' own ``respond``, no middleware): ``/evaluate_grasps`` with
``max_objects`` = 50 boxes packed in a grid and 50 in one spot, at
``max_grasps_per_object`` = 1000 and at the default 100, and 50 objects carrying
``max_points`` = 1,000,000 points together; ``/plan_push`` with 50 packed boxes, 50
in one spot and a 30-box heap, every policy, and at the parameters' bounds
(``n_directions`` 64, resolutions 1 mm). Wall and CPU seconds per request (the machine
is shared).

Usage: ``python benchmarks/bench_service_load.py [--plan-calls 1000] [--grasp-calls 200]
[--worst-case]``. The last line printed is one JSON object. Every process started here
is stopped on exit.
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'scripts'))

from graph_launch import Graph  # noqa: E402, I100

POLICIES = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
            'cluster_diffusion')


def rss_kib(pid):
    """Resident set size of a process, KiB (from /proc)."""
    for line in pathlib.Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    return -1


def make_requests(kind, index):
    """The requests one client sends, cycled."""
    if kind == 'plan':
        from push_interfaces.srv import PlanPush
        from push_planner.conversions import scene_msg_from_scene
        from push_planner.synthetic import random_box_scene
        scene = scene_msg_from_scene(random_box_scene(10, np.random.default_rng(index)))
        return [PlanPush.Request(policy=p, scene=scene) for p in POLICIES]
    from grasp_quality import conversions, synthetic
    from push_interfaces.srv import EvaluateGrasps
    objects = [synthetic.box_object(0.03, (x, 0.02 * index - 0.03, 0.015))
               for x in (-0.08, 0.0, 0.08)]
    observed, _ = synthetic.observe_mesh_scene(objects)
    scene = conversions.scene_msg_from_observed(observed, 'bin')
    return [EvaluateGrasps.Request(scene=scene, grasps_per_object=100)]


def run_client(args):
    """One client process: ``args.calls`` calls, results as JSON on stdout."""
    import rclpy
    from push_interfaces.srv import EvaluateGrasps, PlanPush
    srv_type, name = ((PlanPush, '/plan_push') if args.client == 'plan'
                      else (EvaluateGrasps, '/evaluate_grasps'))
    requests = make_requests(args.client, args.index)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'load_{args.client}_{args.index}', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(srv_type, name)

    def spin_until(done, timeout):
        deadline = time.monotonic() + timeout
        while not done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        return done()

    out = {'answered': 0, 'retried': 0, 'lost': 0, 'refused': 0, 'timeouts': 0,
           'latencies': []}
    if not spin_until(client.service_is_ready, 60.0):
        out['error'] = f'{name} not available'
        print(json.dumps(out))
        return
    for k in range(args.calls):
        request = requests[k % len(requests)]
        start = time.perf_counter()
        for attempt in range(args.retries + 1):
            future = client.call_async(request)
            if spin_until(future.done, args.timeout) and future.result() is not None:
                out['answered'] += 1
                out['retried'] += attempt > 0
                out['refused'] += not future.result().success
                out['latencies'].append(time.perf_counter() - start)
                break
            out['timeouts'] += 1
            client.remove_pending_request(future)
        else:
            out['lost'] += 1
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    print(json.dumps(out))


def run_phase(graph, kind, clients, calls, args, node_pid):
    """Start ``clients`` client processes at once and gather their figures."""
    rss_before = rss_kib(node_pid)
    start = time.monotonic()
    procs = [subprocess.Popen(
        [sys.executable, __file__, '--client', kind, '--index', str(i), '--calls', str(calls),
         '--timeout', str(args.timeout), '--retries', str(args.retries)],
        env=graph.env, stdout=subprocess.PIPE, text=True) for i in range(clients)]
    results = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    seconds = time.monotonic() - start
    latencies = np.concatenate([r['latencies'] for r in results] or [[]]) * 1e3
    summary = {key: int(sum(r[key] for r in results))
               for key in ('answered', 'retried', 'lost', 'refused', 'timeouts')}
    summary.update(
        clients=clients, calls=clients * calls, seconds=round(seconds, 1),
        p50_ms=round(float(np.percentile(latencies, 50)), 2) if len(latencies) else None,
        p99_ms=round(float(np.percentile(latencies, 99)), 2) if len(latencies) else None,
        max_ms=round(float(latencies.max()), 1) if len(latencies) else None,
        rss_before_mib=round(rss_before / 1024, 1),
        rss_after_mib=round(rss_kib(node_pid) / 1024, 1),
        errors=[r['error'] for r in results if 'error' in r])
    return summary


def wait_ready(graph):
    """Block until both services answer once (discovery, first-call warm-up)."""
    for kind in ('plan', 'grasp'):
        proc = subprocess.run(
            [sys.executable, __file__, '--client', kind, '--index', '0', '--calls', '3',
             '--timeout', '60', '--retries', '0'], env=graph.env, capture_output=True,
            text=True, timeout=300)
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        if result['answered'] != 3:
            raise RuntimeError(f'{kind} warm-up failed: {result}')


def _timed(call):
    wall, cpu = time.perf_counter(), time.process_time()
    answer = call()
    return answer, time.perf_counter() - wall, time.process_time() - cpu


def grasp_scene(layout, n=50, points_per_object=None):
    """``n`` 3 cm boxes as observed clusters: 'packed' (a 10 x 5 grid, 3.2 cm pitch) or
    'spot' (n copies of one box at the bin centre, the issue's "300 objects in one
    spot"); optionally ``points_per_object`` top points each (a 2-D grid)."""
    from grasp_quality import conversions, synthetic
    from grasp_quality.scene import ObservedObject
    centres = [(-0.144 + 0.032 * (k % 10), -0.064 + 0.032 * (k // 10)) for k in range(n)]
    if layout == 'spot':
        centres = [(0.0, 0.0)]
    if points_per_object is None:
        observed, _ = synthetic.observe_mesh_scene(
            [synthetic.box_object(0.03, (x, y, 0.015)) for x, y in centres])
    else:
        side = int(np.sqrt(points_per_object))
        g = np.linspace(-0.0149, 0.0149, side)
        top = np.column_stack([np.repeat(g, side), np.tile(g, side), np.full(side ** 2, 0.03)])
        square = np.array([[-0.015, -0.015], [0.015, -0.015], [0.015, 0.015], [-0.015, 0.015]])
        observed = [ObservedObject(top + [x, y, 0.0], 0, square + [x, y], 0.03)
                    for x, y in centres]
    if layout == 'spot':          # n copies of one observed box, all in the same place
        observed = observed * n
    observed = [ObservedObject(o.points, k, o.footprint, o.height)
                for k, o in enumerate(observed)]
    return conversions.scene_msg_from_observed(observed, 'bin')


def worst_case():
    """Time one request at the limits (see the module docstring)."""
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from grasp_quality.grasp_quality_node import respond as evaluate
    from push_interfaces.srv import EvaluateGrasps, PlanPush
    from push_planner.conversions import scene_msg_from_scene
    from push_planner.planner_node import params_from_values, PlannerNodeParams
    from push_planner.planner_node import respond as plan
    from push_planner.scene import Scene
    from push_planner.synthetic import box_object, random_box_scene
    rows = {}
    params = GraspQualityNodeParams()
    for name, scene, count in (
            ('grasp 50 packed x 1000 grasps', grasp_scene('packed'), 1000),
            ('grasp 50 in one spot x 1000 grasps', grasp_scene('spot'), 1000),
            ('grasp 50 packed x 100 grasps', grasp_scene('packed'), 100),
            ('grasp 50 x 20000 points x 100 grasps',
             grasp_scene('packed', points_per_object=20_000), 100),
            ('grasp 50 x 20000 points x 1000 grasps',
             grasp_scene('packed', points_per_object=20_000), 1000)):
        request = EvaluateGrasps.Request(scene=scene, grasps_per_object=count)
        answer, wall, cpu = _timed(lambda: evaluate(request, None, params))
        rows[name] = {'wall_s': round(wall, 2), 'cpu_s': round(cpu, 2),
                      'success': answer.success, 'message': answer.message[:90]}
        print(name, rows[name], flush=True)
    packed = Scene(tuple(box_object(k, (-0.144 + 0.032 * (k % 10), -0.064 + 0.032 * (k // 10)),
                                    (0.015, 0.015), 0.03) for k in range(50)))
    spot = scene_msg_from_scene(packed)
    for cluster in spot.objects:
        dx, dy = cluster.centroid.x, cluster.centroid.y
        cluster.centroid.x = cluster.centroid.y = 0.0
        for p in cluster.footprint.points:
            p.x -= dx
            p.y -= dy
    spread = scene_msg_from_scene(random_box_scene(30, np.random.default_rng(1)))
    for layout, msg in (('50 packed', scene_msg_from_scene(packed)), ('50 in one spot', spot),
                        ('30 spread', spread)):
        for policy in POLICIES:
            request = PlanPush.Request(policy=policy, scene=msg)
            answer, wall, cpu = _timed(lambda: plan(request, None, PlannerNodeParams(),
                                                    np.random.default_rng(0)))
            name = f'plan {layout} {policy}'
            rows[name] = {'wall_s': round(wall, 3), 'cpu_s': round(cpu, 3),
                          'success': answer.success, 'message': answer.message[:90]}
            print(name, rows[name], flush=True)
    # The parameters' own bounds: the most directions and the finest pixels accepted.
    finest = params_from_values({'n_directions': 64, 'resolution': 0.001,
                                 'free_space_resolution': 0.001}, PlannerNodeParams())
    for policy in ('max_clearance', 'free_space', 'cluster_diffusion'):
        request = PlanPush.Request(policy=policy, scene=scene_msg_from_scene(packed))
        answer, wall, cpu = _timed(lambda: plan(request, None, finest,
                                                np.random.default_rng(0)))
        name = f'plan 50 packed {policy}, n_directions 64, resolutions 0.001'
        rows[name] = {'wall_s': round(wall, 3), 'cpu_s': round(cpu, 3),
                      'success': answer.success, 'message': answer.message[:90]}
        print(name, rows[name], flush=True)
    rows['load_average'] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(rows))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--plan-clients', type=int, default=8)
    parser.add_argument('--plan-calls', type=int, default=1000)
    parser.add_argument('--grasp-clients', type=int, default=4)
    parser.add_argument('--grasp-calls', type=int, default=200)
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds a client waits for one answer before it re-sends')
    parser.add_argument('--retries', type=int, default=3)
    parser.add_argument('--worst-case', action='store_true',
                        help='time one request at the limits instead (in-process)')
    parser.add_argument('--client', choices=('plan', 'grasp'), help=argparse.SUPPRESS)
    parser.add_argument('--index', type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument('--calls', type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.client:
        run_client(args)
        return
    if args.worst_case:
        worst_case()
        return
    with tempfile.TemporaryDirectory() as logs, Graph(logs, large_clouds=False) as graph:
        planner = graph.start('push_planner', 'planner_node')
        grasps = graph.start('grasp_quality', 'grasp_quality_node')
        wait_ready(graph)
        results = {}
        for kind, client, clients, calls, pid in (
                ('plan_push', 'plan', args.plan_clients, args.plan_calls, planner.pid),
                ('evaluate_grasps', 'grasp', args.grasp_clients, args.grasp_calls,
                 grasps.pid)):
            results[kind] = run_phase(graph, client, clients, calls, args, pid)
            graph.check_alive()
            r = results[kind]
            print(f'/{kind}: {r["clients"]} clients x {calls} calls in {r["seconds"]} s: '
                  f'answered {r["answered"]}, retried {r["retried"]}, lost {r["lost"]} '
                  f'(timeouts {r["timeouts"]}, refused {r["refused"]}); p50 {r["p50_ms"]} '
                  f'ms, p99 {r["p99_ms"]} ms, max {r["max_ms"]} ms; node RSS '
                  f'{r["rss_before_mib"]} -> {r["rss_after_mib"]} MiB', flush=True)
        results['load_average'] = [round(x, 2) for x in os.getloadavg()]
        print(json.dumps(results))


if __name__ == '__main__':
    main()
