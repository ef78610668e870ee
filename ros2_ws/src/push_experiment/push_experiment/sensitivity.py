"""Sensitivity of the study's conclusions to the quality model: the same states re-scored.

A finished study folder holds every heap before the pushes (``heaps.jsonl.gz``) and
after each executed push (``after_states.jsonl.gz``; :mod:`push_experiment.states`).
This module restores those states exactly and evaluates their ground-truth grasp
quality again under other quality-model settings, without planning or pushing again:
the pushes, and so the heaps after them, are the study's; only the measurement
changes. Every setting evaluates before and after with the heap's own key
(``Scenario.quality_key``, common random numbers as in the study), so a gain measures
the push under that setting's model.

Settings (default): object translation noise 1, 2.5, 5 and 10 mm, each with 32 and
128 perturbation samples, the other noise fields at the study's values
(``StudyConfig.quality_uncertainty``, empty = grasp_quality's defaults)::

    python -m push_experiment.sensitivity --study docs/results/study_s2018 \\
        --workers 2 --out docs/results/sensitivity

Outputs in ``--out``: ``rows.csv`` (heap x setting x policy: Q_o* before and after,
the overall gain, and the per-setting noise-floor re-evaluation), ``summary.json``
(:func:`summarize_settings`) and ``config.json`` (command, settings, source).
"""

import argparse
from dataclasses import astuple, replace
import json
import multiprocessing
import os
import sys
import time

import numpy as np
import pandas as pd

from push_experiment import analysis
from push_experiment.config import StudyConfig

TRANSLATIONS = (0.001, 0.0025, 0.005, 0.01)
SAMPLES = (32, 128)
ROW_COLUMNS = ('setting', 'heap_id', 'policy', 'executed', 'q_overall_before',
               'q_overall_after', 'overall_gain', 'q_overall_noise')
#: Name of the entry computed from the study's own rollouts.csv (no re-evaluation).
STUDY_SETTING = 'study'


def setting_name(translation: float, samples: int) -> str:
    """e.g. ``object_translation_2.5mm_samples_32``."""
    return f'object_translation_{translation * 1e3:g}mm_samples_{int(samples)}'


def setting_config(study: StudyConfig, translation: float, samples: int) -> StudyConfig:
    """The study's settings with object translation noise ``translation`` (m) and
    ``samples`` perturbation samples, every other noise field as in the study."""
    from grasp_quality.grippers import Uncertainty
    base = Uncertainty(*study.quality_uncertainty) if study.quality_uncertainty \
        else Uncertainty()
    noise = replace(base, object_translation=float(translation))
    return replace(study, quality_uncertainty=astuple(noise), quality_samples=int(samples))


def settings_grid(study: StudyConfig, translations=TRANSLATIONS, samples=SAMPLES) -> dict:
    """{name: StudyConfig} of every translation x samples setting."""
    return {setting_name(t, s): setting_config(study, t, s)
            for t in translations for s in samples}


def rescore_heap(line: dict, after: dict, policies: list, settings: dict, cell) -> list:
    """Re-evaluate one heap's saved states under every setting.

    Parameters
    ----------
    line : dict
        The heap's line of ``heaps.jsonl.gz`` (``scenario`` not None).
    after : dict
        {policy: compact after state or None} of ``after_states.jsonl.gz``.
    policies : list of str
    settings : {name: StudyConfig}
    cell : push_sim.sim_cell.SimCell

    Returns
    -------
    list of dict
        One row per setting and policy (:data:`ROW_COLUMNS`); a policy whose push did
        not execute keeps the heap as it was: after = before, gain 0.
    """
    from push_experiment.dataset import Scenario
    from push_experiment.quality import evaluate_state_quality
    from push_experiment.states import expand_after, noise_floor_keys
    scenario = Scenario.from_dict(line['scenario'])
    missing = [p for p in policies if p not in after]
    if missing:
        raise ValueError(f'expected an after state of {", ".join(missing)} on heap '
                         f'{scenario.heap_id}, the after-states file has {sorted(after)}')
    key = scenario.quality_key
    rows = []
    for name, cfg in settings.items():
        cell.restore(scenario.state)
        before = evaluate_state_quality(cell, cfg, key).overall
        noise = evaluate_state_quality(cell, cfg, noise_floor_keys(scenario)[0]).overall
        cache = {}
        for policy in policies:
            compact = after[policy]
            if compact is None:
                q_after = before
            else:
                tag = json.dumps(compact, sort_keys=True)
                if tag not in cache:     # two policies that left the same heap
                    cell.restore(expand_after(scenario.state, compact))
                    cache[tag] = evaluate_state_quality(cell, cfg, key).overall
                q_after = cache[tag]
            rows.append({'setting': name, 'heap_id': int(scenario.heap_id), 'policy': policy,
                         'executed': compact is not None, 'q_overall_before': float(before),
                         'q_overall_after': float(q_after),
                         'overall_gain': float(q_after) - float(before),
                         'q_overall_noise': float(noise)})
    return rows


def _task(args: tuple) -> list:
    line, after, policies, settings, study = args
    from push_experiment.runner import _process_world
    settings = {k: StudyConfig.from_dict(v) for k, v in settings.items()}
    world = _process_world(StudyConfig.from_dict(study))
    return rescore_heap(line, after, policies, settings, world.cell)


def rescore_study(study_dir: str, settings: dict, workers: int = 1, heaps=None,
                  progress: bool = True) -> tuple:
    """Re-score every successful heap of ``study_dir`` under ``settings``.

    Returns
    -------
    rows : DataFrame of :data:`ROW_COLUMNS`, sorted by (setting, heap_id, policy)
    study : StudyConfig
        The study's settings (from its heaps file).
    """
    from push_experiment.runner import Progress
    from push_experiment.states import (AFTER_STATES_FILE, HEAPS_FILE, read_after_states,
                                        read_heaps_file)
    header, lines = read_heaps_file(os.path.join(study_dir, HEAPS_FILE))
    after_header, afters = read_after_states(os.path.join(study_dir, AFTER_STATES_FILE))
    study = StudyConfig.from_dict(header['config'])
    policies = list(after_header['policies'])
    ids = sorted(h for h, line in lines.items() if line.get('scenario') is not None
                 and h in afters)
    if heaps is not None:
        ids = ids[:int(heaps)]
    if not ids:
        raise ValueError(f'expected heaps with saved scenarios and after states in '
                         f'{study_dir}, got none')
    cfgs = {k: v.to_dict() for k, v in settings.items()}
    jobs = [(lines[h], afters[h], policies, cfgs, study.to_dict()) for h in ids]
    bar = Progress(len(jobs)) if progress else None
    rows = []
    if workers <= 1 or len(jobs) <= 1:
        results = map(_task, jobs)
        pool = None
    else:
        pool = multiprocessing.get_context('spawn').Pool(min(int(workers), len(jobs)))
        results = pool.imap_unordered(_task, jobs)
    try:
        for heap_rows in results:
            rows.extend(heap_rows)
            if bar is not None:
                bar.update()
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    df = pd.DataFrame(rows, columns=list(ROW_COLUMNS))
    order = {name: i for i, name in enumerate(settings)}
    df['_o'] = df['setting'].map(order)
    df = df.sort_values(['_o', 'heap_id', 'policy']).drop(columns='_o')
    return df.reset_index(drop=True), study


def study_rows(rollouts: pd.DataFrame, noise: dict | None = None) -> pd.DataFrame:
    """The study's own measurement as rows of the :data:`STUDY_SETTING` setting.

    ``noise`` {heap_id: the heaps file's ``noise_floor`` list}: its second value (the
    first independent re-evaluation) fills ``q_overall_noise``.
    """
    df = rollouts
    noise = noise or {}
    return pd.DataFrame({'setting': STUDY_SETTING, 'heap_id': df['heap_id'].astype(int),
                         'policy': df['policy'].astype(str),
                         'executed': df['executed'].astype(bool),
                         'q_overall_before': df['q_overall_before'].astype(float),
                         'q_overall_after': df['q_overall_after'].astype(float),
                         'overall_gain': df['overall_gain'].astype(float),
                         'q_overall_noise': [
                             noise[h][1] if len(noise.get(h) or []) >= 2 else np.nan
                             for h in df['heap_id'].astype(int)]},
                        columns=list(ROW_COLUMNS))


def summarize_setting(rows: pd.DataFrame, alpha: float = analysis.HOLM_ALPHA) -> dict:
    """One setting's entry of ``summary.json``.

    Improvable heaps are those where some policy's overall gain under this setting is
    strictly positive (the study's rule). Per policy the mean overall gain on them,
    its SEM and n; the ranking (mean, descending; ties in the paper's order); every
    pair's mean difference and paired t-test, Holm-corrected over the pairs of this
    setting; the noise floor (sd of Q_o* of the unchanged heap over the two keys).
    """
    df = rows.copy()
    best = df.groupby('heap_id')['overall_gain'].max()
    improvable = np.sort(best.index[best.to_numpy() > 0].to_numpy(dtype=np.int64))
    part = df[df['heap_id'].isin(improvable)]
    policies = analysis.policy_order(df['policy'])
    per_policy = {}
    for p in policies:
        v = part.loc[part['policy'] == p, 'overall_gain'].to_numpy(float)
        per_policy[p] = {'mean': float(v.mean()) if v.size else None,
                         'sem': analysis._finite_or_none(analysis.sem(v)), 'n': int(v.size)}
    ranking = sorted(policies, key=lambda p: (
        np.inf if per_policy[p]['mean'] is None else -per_policy[p]['mean'],
        policies.index(p)))
    out = {'n_heaps': int(df['heap_id'].nunique()), 'n_improvable': int(improvable.size),
           'policies': per_policy, 'ranking': ranking, 'pairwise': []}
    if improvable.size >= 1:
        roll = part.assign(separation_gain=0.0, parallel_jaw_gain=0.0, suction_gain=0.0)
        pw = analysis.pairwise_comparisons(roll, 'overall_gain', None, n_resamples=1000,
                                           alpha=alpha)
        out['pairwise'] = [{k: r[k] for k in ('policy', 'reference', 'mean_difference',
                                              'p', 'p_holm', 'reject_holm')}
                           for r in pw['pairs']]
    noise = df.dropna(subset=['q_overall_noise']).groupby('heap_id')[
        ['q_overall_before', 'q_overall_noise']].first()
    if len(noise):
        out['noise_floor'] = analysis.noise_floor(
            {h: [r.q_overall_before, r.q_overall_noise] for h, r in noise.iterrows()})
    return out


def conclusions(entries: dict) -> dict:
    """Which pairwise ranking conclusions hold under every setting of ``entries``.

    Returns
    -------
    dict
        ``order_holds_everywhere``: "A > B" where A's mean exceeds B's in every
        setting; ``significant_everywhere``: those of them that Holm's procedure rejects
        (A != B) in every setting; ``reversed``: pairs whose order differs between
        settings; ``top`` {setting: first of the ranking}; ``settings`` compared.
    """
    names = list(entries)
    first = entries[names[0]]
    policies = list(first['policies'])
    holds, significant, reversed_ = [], [], []
    for i, a in enumerate(policies):
        for b in policies[i + 1:]:
            signs, rejected = set(), []
            for name in names:
                e = entries[name]
                ma, mb = e['policies'][a]['mean'], e['policies'][b]['mean']
                signs.add(None if ma is None or mb is None else int(np.sign(ma - mb)))
                pair = next((r for r in e['pairwise'] if {r['policy'], r['reference']}
                             == {a, b}), None)
                rejected.append(bool(pair and pair['reject_holm']))
            if len(signs) == 1 and signs <= {1, -1}:
                hi, lo = (a, b) if signs == {1} else (b, a)
                holds.append(f'{hi} > {lo}')
                if all(rejected):
                    significant.append(f'{hi} > {lo}')
            elif {1, -1} <= signs or (0 in signs and len(signs) > 1):
                reversed_.append(f'{a} vs {b}')
    return {'settings': names, 'order_holds_everywhere': holds,
            'significant_everywhere': significant, 'reversed': reversed_,
            'top': {name: entries[name]['ranking'][0] for name in names}}


def summarize_settings(rows: pd.DataFrame, settings_meta: dict) -> dict:
    """``summary.json``: per setting :func:`summarize_setting`, then :func:`conclusions`."""
    entries = {}
    for name in settings_meta:
        part = rows[rows['setting'] == name]
        if len(part):
            entries[name] = {**settings_meta[name], **summarize_setting(part)}
    return {'settings': entries, 'conclusions': conclusions(entries)}


def main(argv=None) -> int:
    """Command line."""
    from push_experiment.cli import source_version
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--study', required=True, help='a finished study folder')
    p.add_argument('--out', required=True)
    p.add_argument('--translations', type=float, nargs='+', default=list(TRANSLATIONS),
                   help='object translation noise sd, metres')
    p.add_argument('--samples', type=int, nargs='+', default=list(SAMPLES),
                   help='perturbation samples')
    p.add_argument('--workers', type=int, default=1)
    p.add_argument('--heaps', type=int, default=None, help='only the first N heaps')
    p.add_argument('--no-progress', action='store_true')
    args = p.parse_args(argv)
    source = source_version()
    start = time.perf_counter()
    try:
        from push_experiment.states import HEAPS_FILE, read_heaps_file
        header, lines = read_heaps_file(os.path.join(args.study, HEAPS_FILE))
        study = StudyConfig.from_dict(header['config'])
        settings = settings_grid(study, args.translations, args.samples)
        rows, study = rescore_study(args.study, settings, args.workers, args.heaps,
                                    not args.no_progress)
    except (ValueError, OSError) as err:
        print(f'sensitivity: error: {err}', file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - start
    meta = {name: {'object_translation': cfg.quality_uncertainty[2],
                   'quality_samples': cfg.quality_samples,
                   'quality_uncertainty': list(cfg.quality_uncertainty)}
            for name, cfg in settings.items()}
    rollouts = pd.read_csv(os.path.join(args.study, 'rollouts.csv'))
    rollouts = rollouts[rollouts['heap_id'].isin(rows['heap_id'].unique())]
    meta = {STUDY_SETTING: {'object_translation': None, 'quality_samples':
                            study.quality_samples,
                            'quality_uncertainty': list(study.quality_uncertainty),
                            'note': 'the study as measured (rollouts.csv), not re-scored'},
            **meta}
    noise = {h: line.get('noise_floor') for h, line in lines.items()}
    all_rows = pd.concat([study_rows(rollouts, noise), rows], ignore_index=True)
    summary = summarize_settings(all_rows, meta)
    os.makedirs(args.out, exist_ok=True)
    rows.to_csv(os.path.join(args.out, 'rows.csv'), index=False)
    summary = {'command': ' '.join(['python -m push_experiment.sensitivity']
                                   + (argv if argv is not None else sys.argv[1:])),
               'study': args.study, 'seconds': round(elapsed, 1), **summary}
    with open(os.path.join(args.out, 'summary.json'), 'w') as f:
        json.dump(summary, f, indent=1, allow_nan=False)
    with open(os.path.join(args.out, 'config.json'), 'w') as f:
        json.dump({'command': summary['command'], 'study': args.study,
                   'study_config': study.to_dict(), 'settings': meta, 'source': source},
                  f, indent=2)
    c = summary['conclusions']
    print(f'{rows["heap_id"].nunique()} heaps x {len(settings)} settings in {elapsed:.0f} s; '
          f'order holds everywhere: {c["order_holds_everywhere"]}; significant everywhere: '
          f'{c["significant_everywhere"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
