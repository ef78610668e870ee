"""The study's outputs: ``summary.csv``, ``stats.json`` and the paper's Figs. 2 and 3.

The statistics are :mod:`push_experiment.analysis`'s; this module writes them and draws
the two bar charts of the summary (headless matplotlib).
"""

import json
import os

import numpy as np
import pandas as pd
from push_experiment.analysis import (analyse, BASELINE, METRICS, policy_order,
                                      summarize)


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


def write_analysis(rollouts: pd.DataFrame, out_dir: str, baseline: str = BASELINE) -> dict:
    """Write ``summary.csv``, ``stats.json``, ``fig2_metrics.png`` and ``fig3_grippers.png``.

    Returns
    -------
    dict
        The statistics written to ``stats.json``.
    """
    os.makedirs(out_dir, exist_ok=True)
    summary = summarize(rollouts)
    summary.to_csv(os.path.join(out_dir, 'summary.csv'), index=False)
    stats = analyse(rollouts, baseline)
    with open(os.path.join(out_dir, 'stats.json'), 'w') as f:
        json.dump(stats, f, indent=2, allow_nan=False)
    plot_fig2(summary, os.path.join(out_dir, 'fig2_metrics.png'))
    plot_fig3(summary, os.path.join(out_dir, 'fig3_grippers.png'))
    return stats
