"""Heap-bootstrap intervals, Holm's correction and the noise floor, on known answers."""

import math

import numpy as np
import pandas as pd
from push_experiment import analysis, report
import pytest


def test_holm_on_hand_made_p_values():
    # sorted 0.01 0.02 0.03 0.04 (m = 4): 0.04, 0.06, 0.06 (monotone), 0.06
    adjusted = analysis.holm([0.03, 0.01, 0.04, 0.02])
    np.testing.assert_allclose(adjusted, [0.06, 0.04, 0.06, 0.06])
    # capped at 1 and monotone: 0.5 * 3 = 1.5 -> 1, then 1
    np.testing.assert_allclose(analysis.holm([0.5, 0.6, 0.001]), [1.0, 1.0, 0.003])
    # a missing test is not counted in m
    out = analysis.holm([0.01, None, 0.04])
    np.testing.assert_allclose(out[[0, 2]], [0.02, 0.04])
    assert math.isnan(out[1])
    # Holm at 0.05 on (0.01, 0.02, 0.04): 0.01*3 = 0.03, 0.02*2 = 0.04, 0.04*1 = 0.04,
    # all three rejected (Bonferroni, 0.04*3 = 0.12, would keep the last)
    assert (analysis.holm([0.01, 0.02, 0.04]) < 0.05).all()
    # ... and none of (0.02, 0.03, 0.04): 0.06 is already above 0.05
    assert not (analysis.holm([0.02, 0.03, 0.04]) < 0.05).any()
    with pytest.raises(ValueError, match='p-values in'):
        analysis.holm([0.5, 1.5])


def test_bootstrap_interval_of_a_constant_is_a_point():
    ci = analysis.bootstrap_ci(np.full((37, 2), 0.25), n_resamples=500)
    np.testing.assert_array_equal(ci, [[0.25, 0.25], [0.25, 0.25]])


def test_bootstrap_is_seeded_and_paired():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 1))
    values = np.hstack([x, x + 1.0])
    a = analysis.bootstrap_means(values, 300, seed=4)
    b = analysis.bootstrap_means(values, 300, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, analysis.bootstrap_means(values, 300, seed=5))
    # same resampled heaps for every column: the shift is exact in every resample
    np.testing.assert_allclose(a[:, 1] - a[:, 0], 1.0)
    # resample means of a two-point sample {0, 1} with n = 2: only 0, 0.5, 1
    two = analysis.bootstrap_means(np.array([[0.0], [1.0]]), 2000, seed=0)
    assert set(np.unique(two)) == {0.0, 0.5, 1.0}
    assert abs(np.mean(two == 0.5) - 0.5) < 0.05


def test_bootstrap_leaves_missing_entries_out():
    values = np.array([[1.0, np.nan], [3.0, 2.0], [5.0, 2.0]])
    boot = analysis.bootstrap_means(values, 200, seed=0)
    assert np.nanmax(boot[:, 1]) == 2.0 and np.nanmin(boot[:, 1]) == 2.0


def test_percentile_interval_covers_the_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(2018)
    trials, n = 300, 40
    samples = rng.normal(0.3, 1.0, size=(trials, n))
    covered = 0
    for t in range(trials):
        lo, hi = analysis.bootstrap_ci(samples[t][:, None], n_resamples=1000, seed=t)[0]
        covered += lo <= 0.3 <= hi
    # percentile intervals run slightly short at n = 40 (about 0.93); 300 trials have a
    # binomial sd of 1.3 percentage points
    assert 0.89 <= covered / trials <= 0.98


def _table() -> pd.DataFrame:
    # 4 heaps, 3 policies; b is a + 0.1 on every heap, c equals a; heap 3 nobody helps
    a = [0.1, 0.2, 0.0, 0.0]
    rows = []
    for policy, values in (('quasi_random', a), ('boundary_shear', [v + 0.1 for v in a[:3]]
                                                 + [0.0]), ('free_space', a)):
        for heap, v in enumerate(values):
            rows.append({'heap_id': heap, 'policy': policy, 'separation_gain': 0.0,
                         'parallel_jaw_gain': v, 'suction_gain': 0.0, 'overall_gain': v,
                         'q_overall_before': [0.1, 0.3, 0.4, 0.2][heap]})
    return pd.DataFrame(rows)


def test_summary_intervals_and_pairwise_family():
    df = _table()
    summary = analysis.summary_intervals(df, n_resamples=400)
    assert list(summary.columns) == list(analysis.SUMMARY_COLUMNS + analysis.CI_COLUMNS)
    row = summary[(summary['subset'] == 'improvable') & (summary['policy'] == 'boundary_shear')
                  & (summary['metric'] == 'overall_gain')].iloc[0]
    assert row['n'] == 3 and row['mean'] == pytest.approx(0.2)
    assert 0.1 <= row['ci95_low'] <= row['mean'] <= row['ci95_high'] <= 0.3 + 1e-12
    constant = summary[summary['metric'] == 'separation_gain']
    assert (constant['ci95_low'] == 0).all() and (constant['ci95_high'] == 0).all()
    pw = analysis.pairwise_comparisons(df, 'overall_gain', [0, 1, 2], n_resamples=400)
    assert pw['family'].startswith('all 3 pairs of the 3 policies')
    pairs = {(r['policy'], r['reference']): r for r in pw['pairs']}
    qb = pairs[('quasi_random', 'boundary_shear')]
    # a constant difference: a point interval; no variance, no test
    assert qb['mean_difference'] == pytest.approx(-0.1)
    assert qb['ci95'] == [pytest.approx(-0.1), pytest.approx(-0.1)]
    assert qb['p'] is None and qb['p_holm'] is None and not qb['reject_holm']
    assert pairs[('quasi_random', 'free_space')]['mean_difference'] == 0.0


def test_analyse_adds_holm_to_the_regression_family():
    rng = np.random.default_rng(0)
    rows = []
    for heap in range(30):
        base = rng.normal()
        for policy, shift in (('quasi_random', 0.0), ('boundary_shear', 0.5),
                              ('free_space', 0.05)):
            v = base + shift + rng.normal(scale=0.2)
            rows.append({'heap_id': heap, 'policy': policy, 'separation_gain': v,
                         'parallel_jaw_gain': v, 'suction_gain': v, 'overall_gain': v})
    stats = analysis.analyse(pd.DataFrame(rows))
    coefs = stats['regression']['all']['overall_gain']['coefficients']
    ps = [coefs[p]['p'] for p in sorted(coefs)]
    np.testing.assert_allclose([coefs[p]['p_holm'] for p in sorted(coefs)],
                               analysis.holm(ps))
    assert coefs['boundary_shear']['p_holm'] < 1e-6


def test_noise_floor_known_answers():
    nf = analysis.noise_floor({0: [0.5, 0.5, 0.5], 1: [0.25, 0.5, 0.75], 2: [0.1, 0.1]})
    # variances 0, 0.0625, 0 -> pooled sqrt(0.0625 / 3)
    assert nf['n_heaps'] == 3 and nf['repeats'] == [2, 3]
    assert nf['pooled_sd'] == pytest.approx(math.sqrt(0.0625 / 3))
    assert nf['mean_sd'] == pytest.approx(0.25 / 3) and nf['max_sd'] == pytest.approx(0.25)
    assert nf['fraction_changed'] == pytest.approx(1 / 3)
    assert nf['sd_of_difference'] == pytest.approx(math.sqrt(2 * 0.0625 / 3))
    assert analysis.noise_floor({0: [0.5, 0.5]}, heaps=[1])['n_heaps'] == 0


def test_write_analysis_writes_intervals_noise_floor_and_report(tmp_path):
    stats = report.write_analysis(_table(), str(tmp_path), noise_floor={
        0: [0.1, 0.1, 0.1], 1: [0.3, 0.35, 0.3]}, n_resamples=200)
    summary = pd.read_csv(tmp_path / 'summary.csv')
    assert {'ci95_low', 'ci95_high'} <= set(summary.columns)
    assert summary[['ci95_low', 'ci95_high']].notna().all().all()
    assert stats['reviewer']['noise_floor']['all']['n_heaps'] == 2
    assert stats['reviewer']['bootstrap']['resamples'] == 200
    text = (tmp_path / 'report.md').read_text()
    assert 'Holm' in text and 'Noise floor' in text and '| boundary_shear |' in text
