"""Write the hard heaps `make demo` runs the cell cycle on (scripts/demo_heaps/*.json).

A hard heap is drawn as the study's Algorithm 1 draws it: objects dropped into the bin,
then grasped (robust quality on ground truth, success drawn with probability Q) until
the best grasp quality falls below the threshold or grasps fail three times in a row;
the heap left then is saved (push_experiment.dataset.generate_scenario). Objects are
random_urdfs 000..799 and the project's generated shapes only.

    python scripts/make_demo_heaps.py [--heaps 3] [--seed 7] [--min-objects 3] [--out DIR]

Deterministic: the same seed writes the same files.
"""

import argparse
import json
import pathlib


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=3)
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--min-objects', type=int, default=3,
                        help='keep only heaps with at least this many objects')
    parser.add_argument('--out', default=str(pathlib.Path(__file__).parent / 'demo_heaps'))
    args = parser.parse_args(argv)
    from push_experiment.config import StudyConfig
    from push_experiment.dataset import generate_scenario
    from push_experiment.rollout import StudyWorld
    from push_experiment.runner import heap_tasks
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = StudyConfig()
    written, index = 0, 0
    world = StudyWorld(config)
    try:
        while written < args.heaps:
            task = heap_tasks(1, args.seed, first=index)[0]
            index += 1
            scenario, _ = generate_scenario(task.heap_id, task.seed, config, world.cell)
            if scenario is None or len(scenario.state.objects) < args.min_objects:
                continue
            path = out / f'heap_{written}.json'
            path.write_text(json.dumps({
                'source': f'make_demo_heaps.py --seed {args.seed}, heap {task.heap_id}',
                'q_overall': scenario.quality.overall,
                'stop_reason': scenario.stop_reason,
                'state': scenario.state.to_dict()}, indent=1) + '\n')
            print(f'{path}: {len(scenario.state.objects)} objects, Q_o* '
                  f'{scenario.quality.overall:.3f} ({scenario.stop_reason})')
            written += 1
    finally:
        world.close()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
