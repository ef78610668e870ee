"""``push_experiment``: the simulation study of Danielczuk et al. (CASE 2018) in one command.

::

    push_experiment --heaps N --seed S --workers W --out DIR [--input state|cloud]
                    [--policies P ...] [--ray ADDRESS] [--resume]

Extras: ``--n-objects LO HI``, ``--quality-threshold Q``, ``--grasps-per-object K``,
``--quality-samples K``, ``--push-length M``, ``--no-images``, ``--no-progress``,
``--analyse-only`` (recompute the table, statistics and figures from DIR/heaps),
``--heaps-file FILE`` (the saved heaps of a study's ``heaps.jsonl.gz`` instead of
Algorithm 1).
See the README, section push_experiment, for the outputs and their columns.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import time

import pandas as pd

from push_experiment.config import INPUTS, PAPER_POLICIES, registered_policies, StudyConfig

ROLLOUTS_CSV = 'rollouts.csv'


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog='push_experiment',
        description='Generate pushing scenarios (Algorithm 1), run every push policy on '
                    'each, and write rollouts.csv, summary.csv, stats.json and figures.')
    p.add_argument('--heaps', type=int, required=True, help='number of heaps (scenarios)')
    p.add_argument('--seed', type=int, required=True, help='master seed')
    p.add_argument('--workers', type=int, default=1, help='local worker processes')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--input', choices=INPUTS, default='state',
                   help="plan on ground-truth 'state' or the segmented depth 'cloud'")
    p.add_argument('--policies', nargs='+', default=list(PAPER_POLICIES),
                   help="policies of push_planner's registry (default: the five)")
    p.add_argument('--ray', metavar='ADDRESS', default=None,
                   help='run tasks on a Ray cluster (local starts one here, auto joins the '
                        'running one, or host:port)')
    p.add_argument('--resume', action='store_true',
                   help='skip heaps already finished in DIR/heaps')
    p.add_argument('--first', type=int, default=0, help='index of the first heap')
    p.add_argument('--n-objects', type=int, nargs=2, metavar=('LO', 'HI'),
                   default=list(StudyConfig.n_objects_range))
    p.add_argument('--quality-threshold', type=float, default=StudyConfig.quality_threshold)
    p.add_argument('--grasps-per-object', type=int, default=StudyConfig.grasps_per_object)
    p.add_argument('--quality-samples', type=int, default=StudyConfig.quality_samples)
    p.add_argument('--push-length', type=float, default=StudyConfig.push_length)
    p.add_argument('--no-images', action='store_true', help='skip the Figs. 4/5 images')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--analyse-only', action='store_true',
                   help='only rebuild outputs from DIR/heaps (no simulation)')
    p.add_argument('--heaps-file', metavar='FILE', default=None,
                   help='run the rollouts on the saved heaps of FILE (heaps.jsonl.gz of a '
                        'study) instead of simulating Algorithm 1 again')
    return p


def config_from_args(args: argparse.Namespace) -> StudyConfig:
    """The study settings of the command line (policies checked against the registry)."""
    known = registered_policies()
    unknown = [p for p in args.policies if p not in known]
    if unknown:
        raise ValueError(f'expected policies among {known}, got unknown {unknown}')
    return StudyConfig(policies=tuple(args.policies), input=args.input,
                       n_objects_range=tuple(args.n_objects),
                       quality_threshold=args.quality_threshold,
                       grasps_per_object=args.grasps_per_object,
                       quality_samples=args.quality_samples, push_length=args.push_length)


#: Outputs, not source: changes below it do not make a checkout dirty (``make study``
#: rewrites them as it goes, every stage still runs the same code).
RESULTS_PATHSPEC = ':(exclude,top)docs/results'


def source_version() -> dict:
    """Git commit of the package's checkout and whether its source had local changes.

    ``dirty`` is true when a tracked file outside ``docs/results`` differs from the
    commit (the results folders are what a study writes).
    """
    here = os.path.dirname(os.path.realpath(__file__))
    try:
        commit = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=here, capture_output=True,
                                text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no',
                                '--', ':(top)', RESULTS_PATHSPEC],
                               cwd=here, capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return {'commit': '', 'dirty': None}
    return {'commit': commit, 'dirty': bool(dirty.strip())}


def write_rollouts(rows: list, path: str) -> pd.DataFrame:
    """Write the rollout rows (with the documented header even when empty)."""
    from push_experiment.rollout import ROLLOUT_COLUMNS
    df = pd.DataFrame(rows, columns=list(ROLLOUT_COLUMNS))
    df.to_csv(path, index=False, quoting=csv.QUOTE_MINIMAL)
    return df


def run(args: argparse.Namespace, stdout=sys.stdout) -> int:
    """Run the study of ``args``; returns the exit status."""
    from push_experiment import runner
    config = config_from_args(args)
    if args.heaps < 1:
        raise ValueError(f'expected --heaps >= 1, got {args.heaps}')
    os.makedirs(args.out, exist_ok=True)
    tasks = runner.heap_tasks(args.heaps, args.seed, args.first)
    stored = None
    if args.heaps_file and not args.analyse_only:
        stored = load_heaps_file(args.heaps_file, tasks, config)
    if not args.analyse_only:
        # The study's provenance: --analyse-only keeps the record of the run that made the
        # heaps. The git status is read before config.json (maybe tracked) is rewritten.
        source = source_version()
        with open(os.path.join(args.out, 'config.json'), 'w') as f:
            json.dump({'command': ' '.join(['push_experiment'] + sys.argv[1:]),
                       'heaps': args.heaps, 'seed': args.seed, 'first': args.first,
                       'config': config.to_dict(), 'config_digest': config.digest(),
                       'heaps_file': args.heaps_file, 'source': source}, f, indent=2)
    start = time.perf_counter()
    if args.analyse_only:
        results = [runner.read_heap_result(args.out, t, config.digest()) for t in tasks]
        results = [r for r in results if r is not None]
    else:
        results = runner.run_tasks(tasks, config, args.out, workers=args.workers,
                                   ray_address=args.ray, resume=args.resume,
                                   progress=not args.no_progress, saved=stored)
    elapsed = time.perf_counter() - start
    rows = runner.rows_from_results(results)
    df = write_rollouts(rows, os.path.join(args.out, ROLLOUTS_CSV))
    from push_experiment import states
    states.write_heaps_file(args.out, results, config, args.seed)
    states.write_after_states(args.out, results, config)
    failed = [r['task']['heap_id'] for r in results if not r.get('ok')]
    errors = [r for r in results if r.get('reason', '').startswith('error')]
    print(f'{len(results)} heaps in {elapsed:.1f} s, {len(failed)} without a scenario '
          f'{failed[:20]}; {len(df)} rollouts -> {args.out}/{ROLLOUTS_CSV}', file=stdout)
    for r in errors[:5]:
        print(f'heap {r["task"]["heap_id"]}: {r["reason"]} (traceback in '
              f'{runner.heap_path(args.out, r["task"]["heap_id"])})', file=stdout)
    if df.empty:
        print('no rollouts: nothing to analyse', file=stdout)
        return 1
    write_outputs(df, results, args, stdout)
    return 0


def write_outputs(df: pd.DataFrame, results: list, args, stdout) -> None:
    """summary.csv, stats.json, Figs. 2 and 3 and (unless disabled) Figs. 4 and 5."""
    from push_experiment import analysis, report
    stats = report.write_analysis(df, args.out, noise_floor=noise_floor_of(results))
    summary = analysis.summarize(df)
    table = summary[summary['subset'] == 'improvable'].pivot(
        index='policy', columns='metric', values='mean')
    print(f'improvable heaps: {stats["n_improvable"]} of {stats["n_heaps"]}', file=stdout)
    if not table.empty:
        print(table.reindex(analysis.policy_order(table.index)).round(3).to_string(),
              file=stdout)
    for metric, res in stats['anova']['all'].items():
        print(f'RM-ANOVA {metric}: F = {res["F"]}, p = {res["p"]}', file=stdout)
    if not args.no_images:
        from push_experiment.dataset import Scenario
        from push_experiment.figures import write_push_images
        from push_experiment.rollout import StudyWorld
        scenarios = {r['task']['heap_id']: Scenario.from_dict(r['scenario'])
                     for r in results if r.get('ok')}
        world = StudyWorld(config_from_args(args))
        try:
            paths = write_push_images(args.out, df, scenarios, world)
        finally:
            world.close()
        print(f'{len(paths)} before/after images in {args.out}/images', file=stdout)


def load_heaps_file(path: str, tasks: list, config: StudyConfig) -> dict:
    """{heap_id: line} of ``path`` for ``tasks`` (checked against ``config``)."""
    from push_experiment import states
    header, stored = states.read_heaps_file(path)
    states.check_heaps_file(header, stored, tasks, config, path)
    return {t.heap_id: {**stored[t.heap_id], 'quality': header['quality']} for t in tasks}


def noise_floor_of(results: list) -> dict:
    """{heap_id: Q_o* re-evaluations of the unchanged heap} of the successful heaps."""
    return {int(r['task']['heap_id']): list(r['noise_floor']) for r in results
            if r.get('ok') and len(r.get('noise_floor') or []) >= 2}


def main(argv=None) -> int:
    """Console entry point."""
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (ValueError, RuntimeError) as err:
        print(f'push_experiment: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('push_experiment: interrupted (finished heaps are kept; rerun with --resume)',
              file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
