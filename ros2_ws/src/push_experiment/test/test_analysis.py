"""Statistics of the study checked against hand-computed cases."""

import json

import numpy as np
import pandas as pd
from push_experiment import analysis
import pytest
from scipy import stats as sps

POLICIES = ('quasi_random', 'boundary_shear', 'free_space')
# Overall gain, rows heaps 0..2, columns POLICIES. Heap 2 is not improvable (all <= 0).
TABLE = np.array([[0.10, 0.30, 0.20],
                  [0.00, 0.25, 0.05],
                  [-0.05, 0.00, -0.10]])


def table_frame(values=TABLE, metric='overall_gain', q_before=(0.1, 0.3, 0.6)) -> pd.DataFrame:
    rows = []
    for h in range(values.shape[0]):
        for j, p in enumerate(POLICIES):
            row = {m: 0.0 for m in analysis.METRICS}
            row.update(heap_id=h, policy=p, q_overall_before=q_before[h])
            row[metric] = values[h, j]
            rows.append(row)
    return pd.DataFrame(rows)


def test_improvable_heaps_need_a_strictly_positive_overall_gain():
    assert analysis.improvable_heaps(table_frame()).tolist() == [0, 1]
    zero = table_frame(np.zeros((3, 3)))
    assert analysis.improvable_heaps(zero).tolist() == []


def test_summary_mean_and_sem_by_hand():
    summary = analysis.summarize(table_frame())
    assert list(summary.columns) == list(analysis.SUMMARY_COLUMNS)
    row = summary[(summary.policy == 'boundary_shear') & (summary.metric == 'overall_gain')
                  & (summary.subset == 'all')].iloc[0]
    # boundary_shear on all heaps: 0.30, 0.25, 0.00 -> mean 0.55 / 3
    mean = 0.55 / 3
    var = ((0.30 - mean) ** 2 + (0.25 - mean) ** 2 + (0.0 - mean) ** 2) / 2
    assert row['mean'] == pytest.approx(mean, abs=1e-12)
    assert row['sem'] == pytest.approx(np.sqrt(var / 3), abs=1e-12)
    assert row['n'] == 3
    imp = summary[(summary.policy == 'boundary_shear') & (summary.metric == 'overall_gain')
                  & (summary.subset == 'improvable')].iloc[0]
    # improvable heaps 0 and 1: 0.30, 0.25 -> mean 0.275, sem = |0.05| / 2
    assert imp['mean'] == pytest.approx(0.275, abs=1e-12)
    assert imp['sem'] == pytest.approx(0.025, abs=1e-12)
    assert imp['n'] == 2
    assert set(summary.metric) == set(analysis.METRICS)
    assert len(summary) == 2 * 3 * 4


def test_sem_of_one_value_is_nan():
    assert np.isnan(analysis.sem([0.3]))
    assert analysis.sem([1.0, 3.0]) == pytest.approx(1.0)


def test_rm_anova_matches_hand_sums_of_squares():
    y = TABLE
    n, k = y.shape
    grand = y.mean()
    ss_policy = n * np.sum((y.mean(axis=0) - grand) ** 2)
    ss_heap = k * np.sum((y.mean(axis=1) - grand) ** 2)
    ss_total = np.sum((y - grand) ** 2)
    ss_error = ss_total - ss_policy - ss_heap
    f_hand = (ss_policy / (k - 1)) / (ss_error / ((k - 1) * (n - 1)))
    p_hand = sps.f.sf(f_hand, k - 1, (k - 1) * (n - 1))
    out = analysis.rm_anova(table_frame(), 'overall_gain')
    assert out['F'] == pytest.approx(f_hand, rel=1e-9)
    assert out['p'] == pytest.approx(p_hand, rel=1e-9)
    assert (out['df_num'], out['df_den']) == (2.0, 4.0)
    assert out['n_heaps'] == 3 and out['n_policies'] == 3
    # The same sums by hand on paper: policy means 0.05/3, 0.55/3, 0.15/3, grand 0.25/3.
    assert ss_policy == pytest.approx(3 * ((-0.2 / 3) ** 2 + (0.3 / 3) ** 2 + (0.1 / 3) ** 2))


def test_rm_anova_uses_complete_heaps_only_and_flags_no_variance():
    df = table_frame()
    df = pd.concat([df, pd.DataFrame([{**{m: 0.5 for m in analysis.METRICS},
                                       'heap_id': 9, 'policy': 'quasi_random'}])])
    assert analysis.rm_anova(df, 'overall_gain')['n_heaps'] == 3
    const = analysis.rm_anova(table_frame(np.ones((3, 3))), 'overall_gain')
    assert const['F'] is None and 'undefined' in const['note']


def test_robust_regression_recovers_additive_policy_effects():
    rng = np.random.default_rng(4)
    n_heaps = 40
    heap_effect = rng.normal(0, 0.2, n_heaps)
    effects = {'quasi_random': 0.0, 'boundary_shear': 0.1, 'free_space': -0.05}
    rows = []
    for h in range(n_heaps):
        for p in POLICIES:
            row = {m: 0.0 for m in analysis.METRICS}
            row.update(heap_id=h, policy=p,
                       overall_gain=heap_effect[h] + effects[p] + rng.normal(0, 0.01))
            rows.append(row)
    # One gross outlier that would bias least squares; Huber down-weights it.
    rows[1]['overall_gain'] += 5.0
    out = analysis.robust_regression(pd.DataFrame(rows), 'overall_gain')
    coefs = out['coefficients']
    assert set(coefs) == {'boundary_shear', 'free_space'}
    assert coefs['boundary_shear']['coef'] == pytest.approx(0.1, abs=0.01)
    assert coefs['free_space']['coef'] == pytest.approx(-0.05, abs=0.01)
    assert coefs['boundary_shear']['p'] < 1e-6
    z = coefs['boundary_shear']['coef'] / coefs['boundary_shear']['se']
    assert coefs['boundary_shear']['p'] == pytest.approx(2 * sps.norm.sf(abs(z)), rel=1e-6)


def test_robust_regression_equals_statsmodels_rlm_with_heap_dummies():
    # The within-heap computation must give statsmodels' numbers on zero-inflated gains
    # (half the rows exactly 0, as pushes that change no grasp), unsorted heap ids.
    import statsmodels.api as sm
    import statsmodels.formula.api as smf
    import warnings
    rng = np.random.default_rng(3)
    rows = []
    for h in rng.permutation(60):
        base = rng.normal(0, 0.1)
        for j, p in enumerate(POLICIES):
            gain = 0.0 if rng.random() < 0.5 else base + 0.05 * j + rng.normal(0, 0.15)
            rows.append({**{m: 0.0 for m in analysis.METRICS}, 'heap_id': int(h) * 7,
                         'policy': p, 'overall_gain': gain})
    df = pd.DataFrame(rows)
    ours = analysis.robust_regression(df, 'overall_gain')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        fit = smf.rlm("overall_gain ~ C(policy, Treatment('quasi_random')) + C(heap_id)",
                      data=df, M=sm.robust.norms.HuberT()).fit(
                          scale_est=sm.robust.scale.HuberScale())
    assert ours['scale'] == pytest.approx(fit.scale, rel=1e-8)
    for p in POLICIES[1:]:
        name = f"C(policy, Treatment('quasi_random'))[T.{p}]"
        got = ours['coefficients'][p]
        assert got['coef'] == pytest.approx(fit.params[name], rel=1e-7, abs=1e-10)
        assert got['se'] == pytest.approx(fit.bse[name], rel=1e-7)
        assert got['p'] == pytest.approx(fit.pvalues[name], rel=1e-6)


def test_robust_regression_needs_the_baseline():
    df = table_frame()
    with pytest.raises(ValueError, match='baseline policy'):
        analysis.robust_regression(df[df.policy != 'quasi_random'], 'overall_gain')
    with pytest.raises(ValueError, match='metric'):
        analysis.robust_regression(df, 'speed')


def test_quality_split_by_initial_quality():
    split = analysis.quality_split(table_frame())
    # heap 0 (Q_o* 0.1) is below 0.25; heaps 0 and 1 (0.3) are below 0.5
    assert split['Q_o<0.25']['boundary_shear'] == {'mean': pytest.approx(0.30), 'sem': None,
                                                   'n': 1}
    assert split['Q_o<0.5']['free_space']['mean'] == pytest.approx(0.125)
    assert split['Q_o<0.5']['free_space']['n'] == 2


def test_check_rollouts_errors():
    with pytest.raises(ValueError, match='missing'):
        analysis.check_rollouts(pd.DataFrame({'heap_id': [0], 'policy': ['a']}))
    with pytest.raises(ValueError, match='empty'):
        analysis.check_rollouts(table_frame().iloc[:0])
    bad = table_frame()
    bad.loc[0, 'suction_gain'] = np.nan
    with pytest.raises(ValueError, match='finite'):
        analysis.check_rollouts(bad)
    with pytest.raises(ValueError, match='duplicates'):
        analysis.check_rollouts(pd.concat([table_frame(), table_frame().iloc[:1]]))


def test_write_analysis_outputs(tmp_path):
    stats = analysis.write_analysis(table_frame(), str(tmp_path))
    for name in ('summary.csv', 'stats.json', 'fig2_metrics.png', 'fig3_grippers.png'):
        assert (tmp_path / name).stat().st_size > 0
    on_disk = json.loads((tmp_path / 'stats.json').read_text())
    assert on_disk['n_improvable'] == 2 == stats['n_improvable']
    assert on_disk['anova']['all']['overall_gain']['F'] == pytest.approx(
        stats['anova']['all']['overall_gain']['F'])
    assert set(on_disk['regression']['improvable']) == set(analysis.METRICS)
    assert (tmp_path / 'fig2_metrics.png').read_bytes()[:4] == b'\x89PNG'


def test_paired_comparison_by_hand():
    df = table_frame()
    out = analysis.paired_comparison(df, 'boundary_shear', 'quasi_random')
    diff = TABLE[:, 1] - TABLE[:, 0]                 # 0.20, 0.25, 0.05
    t_hand = diff.mean() / (diff.std(ddof=1) / np.sqrt(3))
    assert out['n'] == 3
    assert out['mean_difference'] == pytest.approx(0.5 / 3)
    assert out['t'] == pytest.approx(t_hand, rel=1e-9)
    assert out['p_ttest'] == pytest.approx(2 * sps.t.sf(t_hand, 2), rel=1e-9)
    assert out['p_ttest_greater'] == pytest.approx(sps.t.sf(t_hand, 2), rel=1e-9)
    # Wilcoxon, n = 3 all positive: exact two-sided p = 2 / 2**3
    assert out['p_wilcoxon'] == pytest.approx(0.25)
    only = analysis.paired_comparison(df, 'boundary_shear', 'quasi_random', heaps=[0, 1])
    assert only['n'] == 2 and only['mean_difference'] == pytest.approx(0.225)
    with pytest.raises(ValueError, match='expected policy'):
        analysis.paired_comparison(df, 'finger_clearance', 'quasi_random')
