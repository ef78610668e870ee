"""Benchmark of the simulated cell: heap settling, one push, one depth frame.

Median over a few seeded repetitions of: a 10-object heap dropped and settled
(``SimCell.load_heap``), one push through the heap centre planned, executed by the
YuMi stand-in and settled (``SimCell.execute_push``), and one 640 x 480 depth frame
rendered (pybullet TinyRenderer), noised and converted to an organised cloud
(``SimCell.render``) and to a PointCloud2 message. The last line is one JSON object.

    python benchmarks/bench_sim.py [--repeats N]
"""

import argparse
import json
import statistics
import time

from push_sim.camera import CameraParams
from push_sim.sim_cell import SimCell, SimConfig


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return (time.perf_counter() - start) * 1000.0, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args()
    settle, push, render, msg_ms, sim_settle = [], [], [], [], []
    with SimCell(SimConfig(camera=CameraParams(width=640, height=480))) as cell:
        cell.load_heap(100, 10)   # warm the mesh cache outside the timings
        for seed in range(1, args.repeats + 1):
            ms, state = timed(lambda: cell.load_heap(seed, 10))
            settle.append(ms)
            sim_settle.append(state.settle_time)
            ms, points = timed(cell.render_cloud)
            render.append(ms)
            try:
                from yumi_driver_sim.conversions import cloud_msg_from_organised
                ms, _ = timed(lambda: cloud_msg_from_organised(points, 'phoxi_camera'))
                msg_ms.append(ms)
            except ImportError:
                pass
            ms, result = timed(lambda: cell.execute_push([-0.12, 0.0, 0.015],
                                                         [0.0, 0.0, 0.015]))
            if result.success:
                push.append(ms)
            print(f'seed {seed}: settle {settle[-1]:.0f} ms ({state.settle_time:.2f} s sim, '
                  f'{len(state.objects)} objects), render {render[-1]:.0f} ms, push '
                  f'{ms:.0f} ms ({result.message}, {result.duration:.2f} s sim)')
    figures = {
        'heap_settle_ms': round(statistics.median(settle), 1),
        'heap_settle_sim_s': round(statistics.median(sim_settle), 2),
        'push_execute_ms': round(statistics.median(push), 1) if push else None,
        'render_ms_640x480': round(statistics.median(render), 1),
        'cloud_msg_ms_640x480': round(statistics.median(msg_ms), 2) if msg_ms else None,
        'n_objects': 10, 'repeats': args.repeats,
    }
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
