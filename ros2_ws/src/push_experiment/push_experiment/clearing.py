"""Closed-loop heap clearing with the composite policy of Section III; picks per action.

The paper's objective is mean picks per hour; it never measured it. Here a heap is
cleared in simulation by the composite policy

    push   if Psi_p(x) > Psi_g(x),   else grasp,

with Psi_g(x) = Q_o*(x), the ground-truth best grasp quality (grasp_quality's number),
and Psi_p(x) the expected best grasp quality after one push of the chosen policy,
estimated from a finished study: the mean ``q_overall_after`` of that policy's
rollouts whose ``q_overall_before`` lies in the same quality bin as Q_o*(x)
(:func:`push_value_table`). With ``--psi predicted`` Psi_p is instead the plan's own
prediction for this heap: ``sim_lookahead`` scores its push by the mean Q_o* a forward
model predicts after it, and the push is made when that beats the same estimator's
Q_o* of the heap as it is (both with the planner's cheaper grasp evaluation, so the
comparison is like with like). A grasp succeeds with probability Q_o* (seeded draw, as in
Algorithm 1) and removes its object; a push is planned on the ground-truth state and
executed on the simulated YuMi. With no push policy (``policy=None``) the loop only
grasps: the baseline "without pushing". A heap ends when it is empty, after
``max_failures`` failed grasps in a row, or after ``max_actions`` actions; picks per
action = successful grasps / actions (grasps + pushes).

    python -m push_experiment.clearing --study DIR --heaps N --seed S \
        --policies boundary_shear free_space --out clearing.json
"""

import argparse
import json
import sys

import numpy as np
import pandas as pd

from push_experiment.config import StudyConfig
from push_experiment.dataset import attempt_seed, remove_object
from push_experiment.quality import evaluate_state_quality

QUALITY_BINS = (0.0, 0.25, 0.5, 0.75, 1.0 + 1e-9)


def push_value_table(rollouts: pd.DataFrame, bins=QUALITY_BINS) -> dict:
    """Psi_p per policy and initial-quality bin: mean Q_o* after a push.

    Returns
    -------
    dict
        {policy: [mean q_overall_after of rows with q_overall_before in bin b, or None
        when the bin is empty] for b in the bins}.
    """
    idx = np.digitize(rollouts['q_overall_before'].to_numpy(float), bins[1:-1])
    out = {}
    for policy in sorted(set(rollouts['policy'])):
        mask = rollouts['policy'].to_numpy() == policy
        after = rollouts['q_overall_after'].to_numpy(float)
        out[policy] = [float(after[mask & (idx == b)].mean()) if np.any(mask & (idx == b))
                       else None for b in range(len(bins) - 1)]
    return out


def push_value(table: dict, policy: str, q_overall: float, bins=QUALITY_BINS) -> float:
    """Psi_p of ``policy`` at quality ``q_overall`` (-inf when never measured)."""
    value = table[policy][int(np.digitize([q_overall], bins[1:-1])[0])]
    return -np.inf if value is None else float(value)


#: Psi_p sources: a study's per-bin means, or the plan's own predicted Q_o*.
PSI_SOURCES = ('table', 'predicted')
#: Policies whose PushPlan.score is a predicted post-push Q_o*.
PREDICTIVE_POLICIES = ('sim_lookahead',)


def predicted_push_value(scene, push) -> tuple[float, float]:
    """(Psi_p, Psi_g) under sim_lookahead's estimator: its score, and Q_o* unmoved."""
    from push_lookahead.policies import simulated_quality
    still = np.tile(np.eye(4), (len(scene.objects), 1, 1))
    return float(push.score), simulated_quality(scene, still)


def clear_heap(cell, heap_seed: int, policy: str | None, table: dict, config: StudyConfig,
               max_actions: int = 40, max_failures: int = 3, max_pushes_in_row: int = 2,
               psi: str = 'table', push_factor: float = 1.0) -> dict:
    """Clear one freshly dropped heap with the composite policy; returns the tallies.

    At most ``max_pushes_in_row`` pushes follow each other before a grasp is forced
    (a push that changes nothing would otherwise repeat forever). ``psi`` chooses
    Psi_p (:data:`PSI_SOURCES`); 'predicted' needs a policy of
    :data:`PREDICTIVE_POLICIES`. The push is made when Psi_p > ``push_factor`` * Psi_g:
    1 is the paper's rule; 2 asks the push to pay for the action it costs (a grasp now
    picks with probability Psi_g in one action, push-then-grasp with Psi_p in two).
    """
    if not push_factor > 0:
        raise ValueError(f'expected push_factor > 0, got {push_factor}')
    if psi not in PSI_SOURCES:
        raise ValueError(f'expected psi in {PSI_SOURCES}, got {psi!r}')
    if psi == 'predicted' and policy is not None and policy not in PREDICTIVE_POLICIES:
        raise ValueError(f'expected a policy of {PREDICTIVE_POLICIES} with psi=predicted, '
                         f'got {policy!r}')
    from push_experiment.rollout import plan, scene_from_ground_truth
    seed = attempt_seed(heap_seed, 0)
    rng = np.random.default_rng(seed)
    lo, hi = config.n_objects_range
    n_objects = int(rng.integers(lo, hi + 1))
    cell.load_heap(int(rng.integers(0, 2**31 - 1)), n_objects)
    start_objects = len(cell.bodies)
    grasp_rng = np.random.default_rng([seed, 11])
    push_rng = np.random.default_rng([seed, 12])
    picks = pushes = grasps = failures = in_row = 0
    while cell.bodies and grasps + pushes < max_actions:
        quality = evaluate_state_quality(cell, config, [seed, 13, grasps + pushes])
        wanted = policy is not None and in_row < max_pushes_in_row and (
            psi == 'predicted'
            or push_value(table, policy, quality.overall) > push_factor * quality.overall)
        if wanted:
            try:
                scene = scene_from_ground_truth(cell.ground_truth(with_touches=False),
                                                cell.config.bin.size)
                push, _, _ = plan(scene, policy, config, push_rng)
            except ValueError:
                push = None
            if push is not None and psi == 'predicted':
                psi_p, psi_g = predicted_push_value(scene, push)
                push = push if psi_p > push_factor * psi_g else None
            if push is not None and cell.execute_push(push.start, push.end).success:
                pushes, in_row = pushes + 1, in_row + 1
                continue
        grasps, in_row = grasps + 1, 0
        if quality.best_object >= 0 and grasp_rng.random() < quality.overall:
            remove_object(cell, quality.best_object)
            picks, failures = picks + 1, 0
        else:
            failures += 1
            if failures >= max_failures:
                break
    actions = grasps + pushes
    name = policy if policy is None or psi == 'table' else f'{policy} (predicted Psi_p)'
    if policy is not None and push_factor != 1.0:
        name = f'{name} (push if Psi_p > {push_factor:g} Psi_g)'
    return {'heap_seed': int(heap_seed), 'policy': name or 'grasp_only',
            'n_objects': start_objects, 'picks': picks, 'grasps': grasps, 'pushes': pushes,
            'actions': actions, 'left': len(cell.bodies),
            'picks_per_action': picks / actions if actions else 0.0}


def summarize_clearing(records: list) -> dict:
    """Per policy: total picks / total actions, mean per heap with SEM, objects left."""
    from push_experiment.analysis import sem
    df = pd.DataFrame(records)
    out = {}
    for policy, part in df.groupby('policy', sort=False):
        out[policy] = {'heaps': int(len(part)), 'picks': int(part['picks'].sum()),
                       'actions': int(part['actions'].sum()),
                       'pushes': int(part['pushes'].sum()),
                       'picks_per_action': float(part['picks'].sum() / part['actions'].sum()),
                       'mean_picks_per_action': float(part['picks_per_action'].mean()),
                       'sem_picks_per_action': sem(part['picks_per_action']),
                       'cleared_fraction': float((part['left'] == 0).mean())}
    return out


def main(argv=None) -> int:
    """Command line: clear seeded heaps with and without each policy."""
    from push_experiment.rollout import StudyWorld
    from push_experiment.runner import heap_tasks
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--study', required=True, help='a push_experiment output folder')
    p.add_argument('--heaps', type=int, required=True)
    p.add_argument('--seed', type=int, required=True)
    p.add_argument('--policies', nargs='+', required=True)
    p.add_argument('--psi', choices=PSI_SOURCES, default='table',
                   help="Psi_p: the study's per-bin mean ('table') or the plan's own "
                        "prediction ('predicted', sim_lookahead)")
    p.add_argument('--push-factor', type=float, default=1.0,
                   help='push when Psi_p > F * Psi_g (1: the paper; 2: a push must pay for '
                        'the action it costs)')
    p.add_argument('--out', required=True, help='JSON file of the results')
    args = p.parse_args(argv)
    rollouts = pd.read_csv(f'{args.study}/rollouts.csv')
    table = push_value_table(rollouts)
    if args.psi == 'predicted':
        missing = [q for q in args.policies if q not in PREDICTIVE_POLICIES]
        where = f'among {PREDICTIVE_POLICIES} (--psi predicted)'
    else:
        missing = [q for q in args.policies if q not in table]
        where = f'in {args.study}'
    if missing:
        print(f'clearing: error: policies {missing} are not {where}', file=sys.stderr)
        return 2
    with open(f'{args.study}/config.json') as f:
        config = StudyConfig.from_dict(json.load(f)['config'])
    world = StudyWorld(config)
    records = []
    try:
        for task in heap_tasks(args.heaps, args.seed):
            for policy in [None] + list(args.policies):
                records.append(clear_heap(world.cell, task.seed, policy, table, config,
                                          psi=args.psi if policy else 'table',
                                          push_factor=args.push_factor))
                print(json.dumps(records[-1]), file=sys.stderr)
    finally:
        world.close()
    result = {'command': ' '.join(['python -m push_experiment.clearing']
                                  + (argv if argv is not None else sys.argv[1:])),
              'psi': args.psi, 'push_factor': args.push_factor,
              'push_value_table': table, 'bins': list(QUALITY_BINS),
              'summary': summarize_clearing(records), 'heaps': records}
    with open(args.out, 'w') as f:
        json.dump(result, f, indent=2)
    print(json.dumps(result['summary'], indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
