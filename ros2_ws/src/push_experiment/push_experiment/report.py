"""The study's outputs: ``summary.csv``, ``stats.json`` and the paper's Figs. 2 and 3.

The statistics are :mod:`push_experiment.analysis`'s; this module writes them and draws
the two bar charts of the summary (headless matplotlib).
"""

import json
import os

import numpy as np
import pandas as pd
from push_experiment.analysis import (analyse, BASELINE, BOOTSTRAP_RESAMPLES, METRICS,
                                      policy_order, reviewer_statistics, summary_intervals)


def _bar_panel(ax, summary: pd.DataFrame, groups, series, group_col: str, series_col: str,
               title: str) -> None:
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(groups))
    for i, s in enumerate(series):
        part = summary[summary[series_col] == s].set_index(group_col)
        means = [float(part.loc[g, 'mean']) if g in part.index else np.nan for g in groups]
        errs = [float(part.loc[g, 'sem']) if g in part.index else np.nan for g in groups]
        ax.bar(x + (i - (len(series) - 1) / 2) * width, means, width, yerr=np.nan_to_num(errs),
               capsize=2, label=s)
    ax.axhline(0.0, color='k', lw=0.6)
    ax.set_xticks(x)
    ax.set_xticklabels(groups, rotation=20, fontsize=8)
    ax.set_title(title, fontsize=9)


def plot_fig2(summary: pd.DataFrame, path: str) -> None:
    """Fig. 2: mean and SEM of the four metrics per policy (all and improvable heaps)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, subset in zip(axes, ('all', 'improvable')):
        part = summary[summary['subset'] == subset]
        n = int(part['n'].max()) if len(part) else 0
        _bar_panel(ax, part, list(METRICS), policy_order(part['policy']), 'metric', 'policy',
                   f'{subset} heaps (n = {n})')
    axes[0].set_ylabel('mean gain (error bars: SEM)')
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
            break
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fig3(summary: pd.DataFrame, path: str) -> None:
    """Fig. 3: parallel-jaw and suction quality gain per policy (improvable heaps)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    part = summary[(summary['subset'] == 'improvable')
                   & summary['metric'].isin(['parallel_jaw_gain', 'suction_gain'])]
    if len(part) == 0:
        part = summary[(summary['subset'] == 'all')
                       & summary['metric'].isin(['parallel_jaw_gain', 'suction_gain'])]
    fig, ax = plt.subplots(figsize=(7, 4))
    subset = part['subset'].iloc[0] if len(part) else 'all'
    _bar_panel(ax, part, policy_order(part['policy']), ['parallel_jaw_gain', 'suction_gain'],
               'policy', 'metric', f'grasp quality gain per gripper ({subset} heaps)')
    ax.set_ylabel('mean gain (error bars: SEM)')
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _fmt(x, digits: int = 3) -> str:
    return '-' if x is None or not np.isfinite(float(x)) else f'{float(x):+.{digits}f}'


def _p(x) -> str:
    return '-' if x is None else (f'{x:.2g}' if x >= 1e-4 else '< 1e-4')


def markdown_report(summary: pd.DataFrame, stats: dict) -> str:
    """``report.md``: the table with heap-bootstrap intervals, the Holm-corrected pairwise
    comparisons of the overall gain and the noise floor."""
    rev = stats['reviewer']
    boot = rev['bootstrap']
    lines = [f'# Study summary ({stats["n_heaps"]} heaps, {stats["n_improvable"]} improvable)',
             '', f'Mean [95 % heap-bootstrap interval: {boot["resamples"]} resamples, seed '
             f'{boot["seed"]}, percentile] per policy and metric.', '']
    for subset in ('improvable', 'all'):
        part = summary[summary['subset'] == subset]
        if part.empty:
            continue
        lines += [f'## {subset} heaps (n = {int(part["n"].max())})', '',
                  '| policy | ' + ' | '.join(METRICS) + ' |',
                  '|---|' + '---|' * len(METRICS)]
        for policy in policy_order(part['policy']):
            cells = []
            for metric in METRICS:
                r = part[(part['policy'] == policy) & (part['metric'] == metric)].iloc[0]
                cells.append(f'{_fmt(r["mean"])} [{_fmt(r["ci95_low"])}, '
                             f'{_fmt(r["ci95_high"])}]')
            lines.append(f'| {policy} | ' + ' | '.join(cells) + ' |')
        lines.append('')
    for subset, pw in rev['pairwise'].items():
        if not pw['pairs']:
            continue
        lines += [f'## Pairwise overall gain, {subset} heaps (n = {pw["n_heaps"]})', '',
                  f'Family: {pw["family"]}; {pw["correction"]} {pw["alpha"]}.', '',
                  '| policy - reference | mean difference [95 % CI] | p | Holm p | '
                  'rejected |', '|---|---|---|---|---|']
        for r in pw['pairs']:
            lines.append(f'| {r["policy"]} - {r["reference"]} | {_fmt(r["mean_difference"])} '
                         f'[{_fmt(r["ci95"][0])}, {_fmt(r["ci95"][1])}] | {_p(r["p"])} | '
                         f'{_p(r["p_holm"])} | {"yes" if r["reject_holm"] else "no"} |')
        lines.append('')
    nf = rev.get('noise_floor') or {}
    if nf:
        lines += ['## Noise floor', '', nf['what'] + '.', '',
                  '| heaps | n | repeats | pooled sd of Q_o* | mean sd | max sd | '
                  'fraction changed |', '|---|---|---|---|---|---|---|']
        for subset in ('all', 'improvable'):
            e = nf[subset]
            if e['n_heaps']:
                lines.append(f'| {subset} | {e["n_heaps"]} | {e["repeats"]} | '
                             f'{e["pooled_sd"]:.4f} | {e["mean_sd"]:.4f} | {e["max_sd"]:.4f} | '
                             f'{e["fraction_changed"]:.3f} |')
        lines.append('')
    return '\n'.join(lines)


def write_analysis(rollouts: pd.DataFrame, out_dir: str, baseline: str = BASELINE,
                   noise_floor: dict | None = None,
                   n_resamples: int = BOOTSTRAP_RESAMPLES) -> dict:
    """Write ``summary.csv``, ``stats.json``, ``report.md``, ``fig2_metrics.png`` and
    ``fig3_grippers.png``.

    Parameters
    ----------
    noise_floor : {heap_id: list of float}, optional
        Independent Q_o* evaluations of each unchanged heap (the study's per-heap
        ``noise_floor``); without it the noise floor entries are empty.
    n_resamples : int
        Heap-bootstrap resamples of the intervals.

    Returns
    -------
    dict
        The statistics written to ``stats.json`` (``reviewer``: intervals, Holm-corrected
        comparisons, noise floor; ``analysis.reviewer_statistics``).
    """
    os.makedirs(out_dir, exist_ok=True)
    summary = summary_intervals(rollouts, n_resamples)
    summary.to_csv(os.path.join(out_dir, 'summary.csv'), index=False)
    stats = analyse(rollouts, baseline)
    stats['reviewer'] = reviewer_statistics(rollouts, noise_floor, n_resamples)
    with open(os.path.join(out_dir, 'stats.json'), 'w') as f:
        json.dump(stats, f, indent=2, allow_nan=False)
    with open(os.path.join(out_dir, 'report.md'), 'w') as f:
        f.write(markdown_report(summary, stats))
    plot_fig2(summary, os.path.join(out_dir, 'fig2_metrics.png'))
    plot_fig3(summary, os.path.join(out_dir, 'fig3_grippers.png'))
    return stats
