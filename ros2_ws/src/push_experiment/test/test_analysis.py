"""Statistics of the study checked against hand-computed cases."""

import json

import numpy as np
import pandas as pd
from push_experiment import analysis, report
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
    # boundary_shear on all heaps: 0.30, 0.25, 0.00 -> mean 11/60; deviations 7/60,
    # 4/60, -11/60: variance (49 + 16 + 121) / 3600 / 2 = 31/1200, sem sqrt(31) / 60.
    assert row['mean'] == pytest.approx(11 / 60, abs=1e-12)
    assert row['sem'] == pytest.approx(np.sqrt(31) / 60, abs=1e-12)
    assert row['sem'] == pytest.approx(sps.sem([0.30, 0.25, 0.0]), abs=1e-12)
    assert row['n'] == 3
    imp = summary[(summary.policy == 'boundary_shear') & (summary.metric == 'overall_gain')
                  & (summary.subset == 'improvable')].iloc[0]
    # improvable heaps 0 and 1: 0.30, 0.25 -> mean 0.275, sem = |0.05| / 2
    assert imp['mean'] == pytest.approx(0.275, abs=1e-12)
    assert imp['sem'] == pytest.approx(0.025, abs=1e-12)
    assert imp['n'] == 2
    assert set(summary.metric) == set(analysis.METRICS)
    # 2 subsets x 3 policies x 4 metrics, each once.
    assert len(summary) == 2 * 3 * 4
    assert not summary.duplicated(['policy', 'metric', 'subset']).any()


def test_sem_of_one_value_is_nan():
    assert np.isnan(analysis.sem([0.3]))
    assert analysis.sem([1.0, 3.0]) == pytest.approx(1.0)


def test_rm_anova_gives_the_answer_worked_out_on_paper():
    # TABLE by hand: grand mean 0.75 / 9 = 1/12; policy means 1/60, 11/60, 1/20; heap
    # means 0.2, 0.1, -0.05. SS_policy = 3 * (1/15^2 + 1/10^2 + 1/30^2) = 7/150,
    # SS_heap = 3 * ((7/60)^2 + (1/60)^2 + (8/60)^2) = 0.095, SS_total = 0.155, so
    # SS_error = 0.155 - 7/150 - 0.095 = 1/75 and F = (7/150 / 2) / (1/75 / 4) = 7.
    # With 2 numerator degrees of freedom the F tail is closed-form:
    # P(F > f) = (1 + 2 f / d)^(-d / 2) = (1 + 14 / 4)^(-2) = 4 / 81.
    out = analysis.rm_anova(table_frame(), 'overall_gain')
    assert out['F'] == pytest.approx(7.0, rel=1e-9)
    assert out['p'] == pytest.approx(4 / 81, rel=1e-9)
    assert (out['df_num'], out['df_den']) == (2.0, 4.0)
    assert out['n_heaps'] == 3 and out['n_policies'] == 3


def test_rm_anova_uses_complete_heaps_only_and_flags_no_variance():
    df = table_frame()
    df = pd.concat([df, pd.DataFrame([{**{m: 0.5 for m in analysis.METRICS},
                                       'heap_id': 9, 'policy': 'quasi_random'}])])
    assert analysis.rm_anova(df, 'overall_gain')['n_heaps'] == 3
    const = analysis.rm_anova(table_frame(np.ones((3, 3))), 'overall_gain')
    assert const['F'] is None and const['p'] is None and 'undefined' in const['note']
    assert (const['df_num'], const['df_den']) == (2.0, 4.0)
    # Additive without noise (heap effect + policy effect, nothing else): F is x / 0.
    additive = np.add.outer([0.0, 0.1, 0.3], [0.2, 0.25, 0.5])
    exact = analysis.rm_anova(table_frame(additive), 'overall_gain')
    assert exact['F'] is None and 'no residual variance' in exact['note']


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
    stats = report.write_analysis(table_frame(), str(tmp_path))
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
    # Differences 0.20, 0.25, 0.05: mean 1/6, variance 13/1200, so
    # t = (1/6) / sqrt(13/3600) = 10 / sqrt(13). Student's t with 2 degrees of freedom
    # has the closed-form tail P(T > t) = (1 - t / sqrt(t^2 + 2)) / 2, and
    # t / sqrt(t^2 + 2) = 10 / sqrt(126).
    assert out['n'] == 3
    assert out['mean_difference'] == pytest.approx(1 / 6, abs=1e-12)
    assert out['sem'] == pytest.approx(np.sqrt(13 / 3600), abs=1e-12)
    assert out['t'] == pytest.approx(10 / np.sqrt(13), rel=1e-9)
    assert out['p_ttest'] == pytest.approx(1 - 10 / np.sqrt(126), rel=1e-9)
    assert out['p_ttest_greater'] == pytest.approx((1 - 10 / np.sqrt(126)) / 2, rel=1e-9)
    # Wilcoxon, n = 3 all positive: of the 2^3 equally likely sign patterns only all-plus
    # and all-minus are as extreme, exact two-sided p = 2 / 8.
    assert out['p_wilcoxon'] == pytest.approx(0.25)
    only = analysis.paired_comparison(df, 'boundary_shear', 'quasi_random', heaps=[0, 1])
    assert only['n'] == 2 and only['mean_difference'] == pytest.approx(0.225)
    with pytest.raises(ValueError, match='expected policy'):
        analysis.paired_comparison(df, 'finger_clearance', 'quasi_random')
