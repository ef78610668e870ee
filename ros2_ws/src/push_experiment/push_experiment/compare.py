"""Compare a policy with a reference on the same heaps of several study folders.

Studies run with the same ``--seed`` and dataset settings hold the same heaps whatever
their ``--policies`` (a heap depends only on the seed, its index and Algorithm 1's
settings), so a new policy can be run later on the heaps of a finished study and
compared heap by heap::

    push_experiment --heaps 40 --seed 2018 --policies finger_clearance --out B ...
    python -m push_experiment.compare --studies A B \\
        --policy finger_clearance --reference boundary_shear --out compare.json

Improvable heaps are those on which one of ``--improvable-policies`` (default the
paper's five) achieved a positive overall gain, so adding a policy does not change the
subset it is judged on.
"""

import argparse
import json
import sys

import pandas as pd

from push_experiment import analysis


def merge_studies(folders: list) -> pd.DataFrame:
    """Rollouts of several studies; raises ValueError if a heap differs between them."""
    frames = [pd.read_csv(f'{folder}/rollouts.csv') for folder in folders]
    keys = [f.groupby('heap_id')[['seed', 'n_objects']].first() for f in frames]
    for folder, key in zip(folders[1:], keys[1:]):
        common = keys[0].index.intersection(key.index)
        if not keys[0].loc[common].equals(key.loc[common]):
            raise ValueError(f'expected the heaps of {folder} to be those of {folders[0]} '
                             '(same seed and n_objects per heap_id), got different heaps')
    merged = pd.concat(frames, ignore_index=True)
    return merged.drop_duplicates(['heap_id', 'policy'], keep='first')


def main(argv=None) -> int:
    """Command line; prints and writes the comparison JSON."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--studies', nargs='+', required=True)
    p.add_argument('--policy', required=True)
    p.add_argument('--reference', default='boundary_shear')
    p.add_argument('--improvable-policies', nargs='+', default=list(analysis.PAPER_POLICIES))
    p.add_argument('--out', required=True)
    args = p.parse_args(argv)
    try:
        merged = merge_studies(args.studies)
        judges = merged[merged['policy'].isin(args.improvable_policies)]
        improvable = analysis.improvable_heaps(judges)
        out = {'command': ' '.join(['python -m push_experiment.compare']
                                   + (argv if argv is not None else sys.argv[1:])),
               'improvable_policies': list(args.improvable_policies),
               'n_heaps': int(merged['heap_id'].nunique()),
               'n_improvable': int(len(improvable)), 'comparisons': {}}
        for subset, heaps in (('all', None), ('improvable', improvable)):
            out['comparisons'][subset] = {
                metric: analysis.paired_comparison(merged, args.policy, args.reference,
                                                   metric, heaps)
                for metric in analysis.METRICS}
        sub = merged[merged['heap_id'].isin(improvable)]
        out['improvable_means'] = sub.groupby('policy')[list(analysis.METRICS)].mean(
        ).round(4).to_dict(orient='index')
    except ValueError as err:
        print(f'compare: error: {err}', file=sys.stderr)
        return 2
    with open(args.out, 'w') as f:
        json.dump(out, f, indent=2)
    print(json.dumps(out['comparisons']['improvable']['overall_gain'], indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
