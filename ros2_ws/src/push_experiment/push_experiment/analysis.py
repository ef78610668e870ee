"""Statistics of the simulation study (Danielczuk et al., CASE 2018, Sec. VI).

Input is the rollout table (one row per heap x policy, see ``rollout.ROLLOUT_COLUMNS``).

- **Improvable heaps**: heaps on which at least one policy achieved a strictly positive
  overall grasp quality gain (the paper's 481 of 1,000).
- **Summary**: mean and standard error of the mean (sample standard deviation with
  ddof = 1 over sqrt(n); NaN when n < 2) per policy x metric, on all heaps and on the
  improvable ones.
- **Repeated-measures ANOVA** per metric: one within-subject factor (policy), the heap as
  subject (statsmodels ``AnovaRM``). Only heaps that have a row for every policy enter
  (AnovaRM needs a balanced design); their number is reported.
- **Robust regression** per metric with heap fixed effects (statsmodels ``RLM``'s
  estimator, Huber's T norm, Huber's proposal 2 scale; the default MAD scale is 0 on
  zero-inflated gains), computed by within-heap demeaning (:func:`huber_fixed_effects`):
  ``metric ~ C(policy, Treatment('quasi_random')) + C(heap_id)``.
  The policy coefficients are each policy's mean difference from the baseline controlling
  for the heap; their p-values are the two-sided normal-approximation (z) p-values that
  ``RLMResults.pvalues`` reports (RLM has no exact small-sample t distribution).
- **Initial quality split** (the paper's physical experiment, Sec. VII): mean overall gain
  per policy on heaps whose initial Q_o* is below 0.25 and below 0.5.

``push_experiment.report`` writes them (``summary.csv``, ``stats.json``) and draws the
figures.
"""

import math
import warnings

import numpy as np
import pandas as pd

METRICS = ('separation_gain', 'parallel_jaw_gain', 'suction_gain', 'overall_gain')
BASELINE = 'quasi_random'
PAPER_POLICIES = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
                  'cluster_diffusion')
SUMMARY_COLUMNS = ('policy', 'metric', 'subset', 'mean', 'sem', 'n')
#: The heap-bootstrap interval columns ``summary.csv`` adds (:func:`summary_intervals`).
CI_COLUMNS = ('ci95_low', 'ci95_high')
QUALITY_THRESHOLDS = (0.25, 0.5)
INITIAL_QUALITY_COLUMN = 'q_overall_before'


def check_rollouts(rollouts: pd.DataFrame) -> pd.DataFrame:
    """Validate a rollout table and return it with ``heap_id`` as int and metrics as float.

    Raises
    ------
    ValueError
        Missing columns, an empty table, non-finite metric values, or a heap with two
        rows for the same policy.
    """
    if not isinstance(rollouts, pd.DataFrame):
        raise ValueError(f'expected a pandas DataFrame, got {type(rollouts).__name__}')
    missing = [c for c in ('heap_id', 'policy') + METRICS if c not in rollouts.columns]
    if missing:
        raise ValueError(f'expected rollout columns heap_id, policy and {METRICS}, '
                         f'missing {missing}')
    if len(rollouts) == 0:
        raise ValueError('expected at least one rollout row, got an empty table')
    df = rollouts.copy()
    df['heap_id'] = df['heap_id'].astype(np.int64)
    df['policy'] = df['policy'].astype(str)
    for metric in METRICS:
        df[metric] = df[metric].astype(np.float64)
        if not np.all(np.isfinite(df[metric].to_numpy())):
            raise ValueError(f'expected finite values of {metric}, got NaN or inf')
    if df.duplicated(['heap_id', 'policy']).any():
        raise ValueError('expected one row per (heap_id, policy), got duplicates')
    return df


def policy_order(policies) -> list[str]:
    """The paper's five policies in its order, then any others alphabetically."""
    present = set(policies)
    return [p for p in PAPER_POLICIES if p in present] + sorted(present - set(PAPER_POLICIES))


def improvable_heaps(rollouts: pd.DataFrame) -> np.ndarray:
    """Heap ids on which some policy achieved a strictly positive overall gain.

    Returns
    -------
    (k,) int64, sorted
    """
    df = check_rollouts(rollouts)
    best = df.groupby('heap_id')['overall_gain'].max()
    return np.sort(best.index[best.to_numpy() > 0].to_numpy(dtype=np.int64))


def sem(values) -> float:
    """Standard error of the mean: std (ddof = 1) / sqrt(n); NaN when n < 2."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.size < 2:
        return math.nan
    return float(np.std(arr, ddof=1) / np.sqrt(arr.size))


def summarize(rollouts: pd.DataFrame) -> pd.DataFrame:
    """Mean, SEM and n per policy x metric on all heaps and on the improvable heaps.

    Returns
    -------
    DataFrame with columns :data:`SUMMARY_COLUMNS`; ``subset`` is 'all' or 'improvable'.
    The improvable subset has no rows when no heap is improvable.
    """
    df = check_rollouts(rollouts)
    subsets = {'all': df, 'improvable': df[df['heap_id'].isin(improvable_heaps(df))]}
    rows = []
    for subset, part in subsets.items():
        for policy in policy_order(part['policy']):
            values = part[part['policy'] == policy]
            for metric in METRICS:
                v = values[metric].to_numpy()
                rows.append({'policy': policy, 'metric': metric, 'subset': subset,
                             'mean': float(np.mean(v)), 'sem': sem(v), 'n': int(v.size)})
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


def complete_heaps(rollouts: pd.DataFrame) -> pd.DataFrame:
    """Rows of the heaps that have a row for every policy present in the table."""
    df = check_rollouts(rollouts)
    n_policies = df['policy'].nunique()
    counts = df.groupby('heap_id')['policy'].nunique()
    keep = counts.index[counts.to_numpy() == n_policies]
    return df[df['heap_id'].isin(keep)]


def _finite_or_none(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def rm_anova(rollouts: pd.DataFrame, metric: str) -> dict:
    """One-way repeated-measures ANOVA of ``metric`` over policies, heap as subject.

    Returns
    -------
    dict
        ``F``, ``df_num``, ``df_den``, ``p`` (None when undefined: fewer than two heaps
        or policies, or no residual variance), ``n_heaps``, ``n_policies`` and ``note``.
    """
    if metric not in METRICS:
        raise ValueError(f'expected metric in {METRICS}, got {metric!r}')
    from statsmodels.stats.anova import AnovaRM
    df = complete_heaps(rollouts)
    n_heaps, n_pol = int(df['heap_id'].nunique()), int(df['policy'].nunique())
    out = {'F': None, 'df_num': None, 'df_den': None, 'p': None, 'n_heaps': n_heaps,
           'n_policies': n_pol, 'note': 'complete heaps only (every policy present)'}
    if n_heaps < 2 or n_pol < 2:
        out['note'] = 'undefined: needs at least two complete heaps and two policies'
        return out
    # No residual variance (every heap x policy cell = heap effect + policy effect) leaves
    # F undefined; AnovaRM's least squares then give 0/0, 0/1e-31 or 1/1e-31 depending on
    # rounding, so it is decided here, on the residuals themselves.
    x = df.pivot_table(index='heap_id', columns='policy', values=metric).to_numpy(float)
    resid = x - x.mean(axis=1, keepdims=True) - x.mean(axis=0, keepdims=True) + x.mean()
    if not np.any(np.abs(resid) > 1e-12 * max(1.0, float(np.abs(x).max()))):
        out.update(df_num=float(n_pol - 1), df_den=float((n_pol - 1) * (n_heaps - 1)),
                   note='undefined: no residual variance')
        return out
    with warnings.catch_warnings(), np.errstate(all='ignore'):
        warnings.simplefilter('ignore')
        table = AnovaRM(df, depvar=metric, subject='heap_id', within=['policy']).fit()
    row = table.anova_table.iloc[0]
    out.update(F=_finite_or_none(row['F Value']), df_num=float(row['Num DF']),
               df_den=float(row['Den DF']), p=_finite_or_none(row['Pr > F']))
    if out['F'] is None:
        out['note'] = 'undefined: no residual variance'
    return out


#: Huber's T tuning constant and Huber's proposal 2 settings (statsmodels' defaults).
HUBER_T, HUBER_SCALE_D, HUBER_SCALE_TOL, HUBER_SCALE_MAXITER = 1.345, 2.5, 1e-8, 30
#: IRLS stopping rule of statsmodels' RLM.fit (conv='dev').
IRLS_TOL, IRLS_MAXITER = 1e-8, 50


def _mad(x: np.ndarray) -> float:
    from scipy.stats import norm
    return float(np.median(np.abs(x - np.median(x))) / norm.ppf(0.75))


def _huber_scale(resid: np.ndarray, df_resid: float) -> float:
    """Huber's proposal 2 scale (statsmodels ``HuberScale()(df_resid, nobs, resid)``)."""
    from scipy.stats import norm
    d, n = HUBER_SCALE_D, len(resid)
    h = df_resid / n * (d ** 2 + (1 - d ** 2) * norm.cdf(d) - 0.5
                        - d / math.sqrt(2 * math.pi) * math.exp(-0.5 * d ** 2))
    history = [np.inf, _mad(resid)]
    while abs(history[-2] - history[-1]) > HUBER_SCALE_TOL and len(history) - 1 < \
            HUBER_SCALE_MAXITER:
        s = history[-1]
        with np.errstate(divide='ignore', invalid='ignore'):
            inside = np.abs(resid / s) < d
            chi = np.where(inside, (resid / s) ** 2 / 2, d ** 2 / 2)
        history.append(math.sqrt(np.sum(chi) / (n * h) * s ** 2))
    return float(history[-1])


def _within(values: np.ndarray, groups: np.ndarray, weights: np.ndarray, n_groups: int):
    """Weighted group means of ``values`` (n,) or (n, k), broadcast back to rows."""
    total = np.bincount(groups, weights, n_groups)
    if values.ndim == 1:
        return (np.bincount(groups, weights * values, n_groups) / total)[groups]
    cols = [np.bincount(groups, weights * values[:, j], n_groups) / total
            for j in range(values.shape[1])]
    return np.column_stack(cols)[groups] if cols else values[:, :0]


def huber_fixed_effects(y, treatment, groups) -> dict:
    """Huber-T IRLS of ``y ~ treatment dummies + group fixed effects``, like statsmodels.

    The same estimator as ``smf.rlm('y ~ C(treatment) + C(group)', M=HuberT()).fit(
    scale_est=HuberScale())`` (IRLS from OLS, deviance convergence, H1 covariance),
    computed without the (n, groups) dummy matrix: every weighted least-squares step
    removes the fixed effects by weighted within-group demeaning (Frisch-Waugh-Lovell),
    and the treatment block of (X'X)^-1 is the inverse of the unweighted within design's
    cross product. A 1,000-heap, 6-policy study takes well under a second instead of
    minutes of dense pseudo-inverses.

    Parameters
    ----------
    y : (n,) float
    treatment : (n, k) float
        Treatment dummy columns (baseline omitted).
    groups : (n,) int
        Group index 0 .. G-1 of each row.

    Returns
    -------
    dict
        ``params``, ``bse``, ``z``, ``p`` ((k,) arrays), ``scale``, ``iterations``.
    """
    from scipy.stats import norm
    y = np.asarray(y, dtype=np.float64)
    x = np.asarray(treatment, dtype=np.float64).reshape(len(y), -1)
    groups = np.asarray(groups, dtype=np.int64)
    n, k = x.shape
    n_groups = int(groups.max()) + 1
    p = k + n_groups                      # intercept + (G - 1) group dummies + k treatments
    df_resid = n - p

    def wls(weights):
        yt = y - _within(y, groups, weights, n_groups)
        xt = x - _within(x, groups, weights, n_groups)
        root = np.sqrt(weights)
        beta = np.linalg.lstsq(xt * root[:, None], yt * root, rcond=None)[0]
        alpha = _within(y - x @ beta, groups, weights, n_groups)
        return beta, y - x @ beta - alpha

    def rho(z):
        a = np.abs(z)
        return np.where(a <= HUBER_T, 0.5 * z ** 2, HUBER_T * a - 0.5 * HUBER_T ** 2)

    beta, resid = wls(np.ones(n))
    scale = _huber_scale(resid, df_resid)
    deviance = [np.inf, float(np.sum(rho(resid / scale)))] if scale > 0 else [np.inf, 0.0]
    iterations = 1
    while scale > 0:
        z = resid / scale
        weights = np.where(np.abs(z) <= HUBER_T, 1.0,
                           HUBER_T / np.maximum(np.abs(z), 1e-300))
        beta, resid = wls(weights)
        scale = _huber_scale(resid, df_resid)
        deviance.append(float(np.sum(rho(resid / scale))) if scale > 0 else 0.0)
        iterations += 1
        if not (abs(deviance[iterations] - deviance[iterations - 1]) > IRLS_TOL
                and iterations < IRLS_MAXITER):
            break
    out = {'params': beta, 'scale': float(scale), 'iterations': iterations}
    if not scale > 0:
        nan = np.full(k, np.nan)
        return {**out, 'bse': nan, 'z': nan, 'p': nan}
    z = resid / scale
    psi = np.clip(z, -HUBER_T, HUBER_T)
    psi_deriv = (np.abs(z) <= HUBER_T).astype(np.float64)
    m = psi_deriv.mean()
    kappa = 1 + p / n * psi_deriv.var() / m ** 2           # df_model + 1 = p
    xt = x - _within(x, groups, np.ones(n), n_groups)
    normalized = np.linalg.pinv(xt.T @ xt)
    cov = kappa ** 2 * (np.sum(psi ** 2) * scale ** 2 / df_resid) / m ** 2 * normalized
    bse = np.sqrt(np.diag(cov))
    zval = beta / bse
    return {**out, 'bse': bse, 'z': zval, 'p': 2 * norm.sf(np.abs(zval))}


def robust_regression(rollouts: pd.DataFrame, metric: str, baseline: str = BASELINE) -> dict:
    """Huber robust regression of ``metric`` on policy with heap fixed effects.

    The model is statsmodels' ``rlm(metric ~ C(policy, Treatment(baseline)) +
    C(heap_id), M=HuberT()).fit(scale_est=HuberScale())``, computed by
    :func:`huber_fixed_effects` (same estimates, standard errors and z p-values; a
    test checks it against statsmodels).

    Returns
    -------
    dict
        ``coefficients``: {policy: {coef, se, z, p}} for every non-baseline policy (the
        difference from ``baseline``; p two-sided from the normal approximation), plus
        ``baseline``, ``n_rows``, ``n_heaps``, ``norm`` and ``note``. Coefficients are
        empty with a note when the model is undefined.

    Raises
    ------
    ValueError
        Unknown metric, or ``baseline`` not among the policies.
    """
    if metric not in METRICS:
        raise ValueError(f'expected metric in {METRICS}, got {metric!r}')
    df = check_rollouts(rollouts)
    if baseline not in set(df['policy']):
        raise ValueError(f'expected the baseline policy {baseline!r} in the rollouts, '
                         f'got {sorted(set(df["policy"]))}')
    n_heaps = int(df['heap_id'].nunique())
    out = {'baseline': baseline, 'n_rows': int(len(df)), 'n_heaps': n_heaps,
           'norm': 'HuberT', 'scale_est': 'HuberScale (proposal 2)', 'coefficients': {},
           'note': 'p-values: two-sided normal approximation (z) of RLMResults'}
    if df['policy'].nunique() < 2 or len(df) <= df['policy'].nunique() + n_heaps - 1:
        out['note'] = 'undefined: not more rows than parameters'
        return out
    others = sorted(set(df['policy']) - {baseline})
    treatment = np.column_stack([(df['policy'] == name).to_numpy(float) for name in others])
    groups = pd.factorize(df['heap_id'], sort=True)[0]
    with np.errstate(all='ignore'):
        try:
            fit = huber_fixed_effects(df[metric].to_numpy(float), treatment, groups)
        except (ValueError, np.linalg.LinAlgError) as err:
            out['note'] = f'undefined: robust fit failed ({err})'
            return out
    for j, policy in enumerate(others):
        out['coefficients'][policy] = {
            'coef': _finite_or_none(fit['params'][j]), 'se': _finite_or_none(fit['bse'][j]),
            'z': _finite_or_none(fit['z'][j]), 'p': _finite_or_none(fit['p'][j])}
    out['scale'] = _finite_or_none(fit['scale'])
    if not np.isfinite(fit['scale']) or fit['scale'] == 0.0:
        out['note'] = 'degenerate: zero residual scale, standard errors undefined'
    return out


def quality_split(rollouts: pd.DataFrame, thresholds=QUALITY_THRESHOLDS) -> dict:
    """Mean, SEM and n of the overall gain per policy on heaps with initial Q_o* < t.

    Returns
    -------
    dict
        {'Q_o<t': {policy: {mean, sem, n}}} for each threshold t; empty when the table
        has no :data:`INITIAL_QUALITY_COLUMN`.
    """
    df = check_rollouts(rollouts)
    if INITIAL_QUALITY_COLUMN not in df.columns:
        return {}
    out = {}
    for t in thresholds:
        part = df[df[INITIAL_QUALITY_COLUMN].astype(np.float64) < float(t)]
        out[f'Q_o<{t:g}'] = {
            p: {'mean': _finite_or_none(np.mean(v)) if len(v) else None,
                'sem': _finite_or_none(sem(v)), 'n': int(len(v))}
            for p in policy_order(part['policy'])
            for v in [part.loc[part['policy'] == p, 'overall_gain'].to_numpy()]}
    return out


def paired_comparison(rollouts: pd.DataFrame, policy: str, reference: str,
                      metric: str = 'overall_gain', heaps=None) -> dict:
    """``policy`` minus ``reference`` on the heaps where both ran (paired by heap).

    Parameters
    ----------
    rollouts : DataFrame
    policy, reference : str
    metric : str
    heaps : array of int, optional
        Restrict to these heap ids (e.g. the improvable ones).

    Returns
    -------
    dict
        ``n``, ``mean_difference``, ``sem``, paired t-test ``t`` and two-sided
        ``p_ttest``, Wilcoxon signed-rank two-sided ``p_wilcoxon`` (None when every
        difference is 0), and the one-sided ``p_ttest_greater`` (policy > reference).
    """
    from scipy import stats as sps
    if metric not in METRICS:
        raise ValueError(f'expected metric in {METRICS}, got {metric!r}')
    df = check_rollouts(rollouts)
    if heaps is not None:
        df = df[df['heap_id'].isin(np.asarray(heaps))]
    wide = df.pivot(index='heap_id', columns='policy', values=metric)
    for name in (policy, reference):
        if name not in wide.columns:
            raise ValueError(f'expected policy {name!r} in the rollouts, got '
                             f'{sorted(wide.columns)}')
    diff = (wide[policy] - wide[reference]).dropna().to_numpy()
    out = {'policy': policy, 'reference': reference, 'metric': metric, 'n': int(diff.size),
           'mean_difference': _finite_or_none(diff.mean()) if diff.size else None,
           'sem': _finite_or_none(sem(diff)), 't': None, 'p_ttest': None,
           'p_ttest_greater': None, 'p_wilcoxon': None}
    if diff.size >= 2 and np.std(diff) > 0:
        res = sps.ttest_1samp(diff, 0.0)
        out.update(t=_finite_or_none(res.statistic), p_ttest=_finite_or_none(res.pvalue),
                   p_ttest_greater=_finite_or_none(
                       sps.ttest_1samp(diff, 0.0, alternative='greater').pvalue))
    if np.any(diff != 0):
        out['p_wilcoxon'] = _finite_or_none(sps.wilcoxon(diff).pvalue)
    return out


def analyse(rollouts: pd.DataFrame, baseline: str = BASELINE) -> dict:
    """Everything of ``stats.json``: counts, ANOVA and regression per metric, splits.

    ANOVA and regression are computed on all heaps and on the improvable heaps.
    """
    df = check_rollouts(rollouts)
    improvable = improvable_heaps(df)
    subsets = {'all': df, 'improvable': df[df['heap_id'].isin(improvable)]}
    stats = {'n_heaps': int(df['heap_id'].nunique()), 'n_improvable': int(improvable.size),
             'improvable_heap_ids': improvable.tolist(),
             'policies': policy_order(df['policy']), 'baseline': baseline,
             'anova': {}, 'regression': {}}
    for subset, part in subsets.items():
        stats['anova'][subset], stats['regression'][subset] = {}, {}
        for metric in METRICS:
            if len(part) == 0:
                continue
            stats['anova'][subset][metric] = rm_anova(part, metric)
            if baseline in set(part['policy']):
                reg = robust_regression(part, metric, baseline)
                # Holm over the coefficients of this model: the family is every policy
                # against the baseline on this subset and metric.
                coefs = reg['coefficients']
                for name, p_holm in zip(coefs, holm([c['p'] for c in coefs.values()])):
                    coefs[name]['p_holm'] = _finite_or_none(p_holm)
                reg['holm_family'] = ('the coefficients of this model (each policy against '
                                      f'{baseline!r}), two-sided z p-values')
                stats['regression'][subset][metric] = reg
    stats['initial_quality_split'] = quality_split(df)
    return stats


# ---------------------------------------------------------------- reviewer statistics
#: Heap-bootstrap settings: resamples, seed and level of every interval of the summary.
BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CI_LEVEL = 10_000, 2018, 0.95
#: Family-wise error rate of the Holm-corrected policy comparisons.
HOLM_ALPHA = 0.05
_BOOTSTRAP_CHUNK = 500


def bootstrap_means(values, n_resamples: int = BOOTSTRAP_RESAMPLES,
                    seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """Means of heap-bootstrap resamples of the rows (heaps) of ``values``.

    Every resample draws n heaps with replacement (the same draws for every column, so
    columns stay paired by heap); NaN entries (a policy missing on a heap) are left out
    of that column's mean.

    Parameters
    ----------
    values : (n, k) float
        One row per heap, one column per quantity (e.g. policy x metric).
    n_resamples : int
    seed : int
        Seed of ``numpy.random.default_rng``; same seed, same resamples.

    Returns
    -------
    (n_resamples, k) float
    """
    v = np.asarray(values, dtype=np.float64)
    v = v.reshape(len(v), -1)
    n = len(v)
    if n < 1 or int(n_resamples) < 1:
        raise ValueError(f'expected at least one heap and one resample, got {n} heaps and '
                         f'{n_resamples} resamples')
    mask = np.isfinite(v)
    filled = np.where(mask, v, 0.0)
    rng = np.random.default_rng(seed)
    out = np.empty((int(n_resamples), v.shape[1]))
    for lo in range(0, int(n_resamples), _BOOTSTRAP_CHUNK):
        b = min(_BOOTSTRAP_CHUNK, int(n_resamples) - lo)
        idx = rng.integers(0, n, size=(b, n))
        counts = np.bincount((np.arange(b)[:, None] * n + idx).ravel(),
                             minlength=b * n).reshape(b, n).astype(np.float64)
        with np.errstate(invalid='ignore', divide='ignore'):
            out[lo:lo + b] = (counts @ filled) / (counts @ mask)
    return out


def percentile_ci(samples: np.ndarray, level: float = CI_LEVEL) -> np.ndarray:
    """(k, 2) percentile interval of each column of bootstrap ``samples`` (n_b, k)."""
    tail = (1.0 - float(level)) / 2.0 * 100.0
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return np.nanpercentile(samples, [tail, 100.0 - tail], axis=0).T


def bootstrap_ci(values, n_resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                 level: float = CI_LEVEL) -> np.ndarray:
    """(k, 2) heap-bootstrap percentile interval of the mean of each column of ``values``."""
    return percentile_ci(bootstrap_means(values, n_resamples, seed), level)


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error control).

    Sorted ascending, p_(i) becomes max over j <= i of min(1, (m - j + 1) p_(j));
    rejecting where the adjusted p is below alpha is Holm's procedure at level alpha.
    None or NaN entries are not tests: they stay NaN and do not count in m.
    """
    p = np.array([np.nan if v is None else float(v) for v in pvalues], dtype=np.float64)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size == 0:
        return out
    if np.any((p[ok] < 0) | (p[ok] > 1)):
        raise ValueError(f'expected p-values in [0, 1], got {p[ok].tolist()}')
    order = ok[np.argsort(p[ok], kind='stable')]
    m = order.size
    adjusted = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adjusted)
    return out


def wide_table(rollouts: pd.DataFrame, metric: str, heaps=None) -> pd.DataFrame:
    """heap_id x policy table of ``metric`` (policies in :func:`policy_order`)."""
    df = check_rollouts(rollouts)
    if heaps is not None:
        df = df[df['heap_id'].isin(np.asarray(heaps))]
    wide = df.pivot(index='heap_id', columns='policy', values=metric)
    return wide[policy_order(wide.columns)]


def summary_intervals(rollouts: pd.DataFrame, n_resamples: int = BOOTSTRAP_RESAMPLES,
                      seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """:func:`summarize` with the heap-bootstrap 95 % interval of every mean.

    Columns :data:`SUMMARY_COLUMNS` + ``ci95_low``, ``ci95_high``. One set of resamples
    per subset (seed ``seed``), shared by all policies and metrics, so intervals of
    one table come from the same resampled heaps.
    """
    df = check_rollouts(rollouts)
    summary = summarize(df)
    summary['ci95_low'], summary['ci95_high'] = np.nan, np.nan
    subsets = {'all': None, 'improvable': improvable_heaps(df)}
    for subset, heaps in subsets.items():
        if heaps is not None and len(heaps) == 0:
            continue
        tables = {m: wide_table(df, m, heaps) for m in METRICS}
        columns = [(p, m) for m in METRICS for p in tables[m].columns]
        block = np.column_stack([tables[m][p].to_numpy(float) for p, m in columns])
        ci = bootstrap_ci(block, n_resamples, seed)
        for (policy, metric), (lo, hi) in zip(columns, ci):
            sel = ((summary['subset'] == subset) & (summary['policy'] == policy)
                   & (summary['metric'] == metric))
            summary.loc[sel, ['ci95_low', 'ci95_high']] = [lo, hi]
    return summary


def pairwise_comparisons(rollouts: pd.DataFrame, metric: str = 'overall_gain', heaps=None,
                         n_resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                         alpha: float = HOLM_ALPHA) -> dict:
    """Every pair of policies, paired by heap, Holm-corrected as one family.

    The family is all k (k - 1) / 2 two-sided paired t-tests of ``metric`` between the
    policies of the table on ``heaps`` (default all); each pair has its mean difference
    (first minus second, in :func:`policy_order`), the heap-bootstrap 95 % interval of
    it (one set of resamples for the family), the raw and Holm-adjusted p-values and
    whether Holm's procedure at ``alpha`` rejects equality.
    """
    from scipy import stats as sps
    wide = wide_table(rollouts, metric, heaps).dropna()
    policies = list(wide.columns)
    pairs = [(a, b) for i, a in enumerate(policies) for b in policies[i + 1:]]
    out = {'metric': metric, 'n_heaps': int(len(wide)), 'alpha': alpha,
           'family': f'all {len(pairs)} pairs of the {len(policies)} policies, two-sided '
                     f'paired t-tests of {metric} by heap',
           'correction': 'Holm (step-down), family-wise error rate alpha', 'pairs': []}
    if not pairs or len(wide) < 2:
        return out
    diffs = np.column_stack([(wide[a] - wide[b]).to_numpy() for a, b in pairs])
    ci = bootstrap_ci(diffs, n_resamples, seed)
    raw = []
    for j in range(len(pairs)):
        d = diffs[:, j]
        # a constant difference (to rounding) has no test
        raw.append(float(sps.ttest_1samp(d, 0.0).pvalue) if np.ptp(d) > 1e-12 else None)
    adjusted = holm(raw)
    for j, (a, b) in enumerate(pairs):
        p_holm = _finite_or_none(adjusted[j])
        out['pairs'].append({
            'policy': a, 'reference': b, 'mean_difference': float(diffs[:, j].mean()),
            'ci95': [_finite_or_none(ci[j, 0]), _finite_or_none(ci[j, 1])],
            'p': raw[j], 'p_holm': p_holm,
            'reject_holm': bool(p_holm is not None and p_holm < alpha)})
    return out


def noise_floor(qualities: dict, heaps=None) -> dict:
    """sd of Q_o* of the same unchanged heap evaluated with independent samples.

    Parameters
    ----------
    qualities : {heap_id: list of float}
        Per heap, two or more Q_o* of the unchanged heap with independent keys
        (``states.noise_floor_qualities``).
    heaps : array of int, optional
        Restrict to these heaps (e.g. the improvable ones).

    Returns
    -------
    dict
        ``n_heaps``, ``repeats`` (evaluations per heap), ``pooled_sd`` (square root of
        the mean within-heap variance, ddof 1), ``mean_sd`` and ``max_sd`` of the
        per-heap sds, ``fraction_changed`` (heaps whose evaluations differ) and
        ``sd_of_difference`` (pooled sd times sqrt 2: the sd of the gain a push that
        changed nothing would show without common random numbers).
    """
    keep = None if heaps is None else set(int(h) for h in np.asarray(heaps))
    rows = [np.asarray(v, dtype=np.float64) for h, v in sorted(qualities.items())
            if (keep is None or int(h) in keep) and len(v) >= 2]
    out = {'n_heaps': len(rows), 'repeats': sorted({len(r) for r in rows}),
           'pooled_sd': None, 'mean_sd': None, 'max_sd': None, 'fraction_changed': None,
           'sd_of_difference': None}
    if not rows:
        return out
    var = np.array([np.var(r, ddof=1) for r in rows])
    sd = np.sqrt(var)
    pooled = float(np.sqrt(var.mean()))
    out.update(pooled_sd=pooled, mean_sd=float(sd.mean()), max_sd=float(sd.max()),
               fraction_changed=float(np.mean(sd > 0)),
               sd_of_difference=pooled * math.sqrt(2.0))
    return out


def reviewer_statistics(rollouts: pd.DataFrame, noise: dict | None = None,
                        n_resamples: int = BOOTSTRAP_RESAMPLES,
                        seed: int = BOOTSTRAP_SEED) -> dict:
    """The intervals, Holm-corrected comparisons and noise floor of ``stats.json``.

    Returns
    -------
    dict
        ``bootstrap`` (settings), ``pairwise`` {subset: :func:`pairwise_comparisons` of
        the overall gain}, ``initial_quality_split_ci`` {split: {policy: [lo, hi]}}
        and ``noise_floor`` {subset: :func:`noise_floor`} (empty without ``noise``).
    """
    df = check_rollouts(rollouts)
    improvable = improvable_heaps(df)
    subsets = {'all': None, 'improvable': improvable}
    out = {'bootstrap': {'resamples': int(n_resamples), 'seed': int(seed), 'level': CI_LEVEL,
                         'unit': 'heap (every policy of a resample on the same heaps)',
                         'interval': 'percentile'},
           'pairwise': {}, 'initial_quality_split_ci': {}, 'noise_floor': {}}
    for subset, heaps in subsets.items():
        if heaps is not None and len(heaps) == 0:
            continue
        out['pairwise'][subset] = pairwise_comparisons(df, 'overall_gain', heaps,
                                                       n_resamples, seed)
    if INITIAL_QUALITY_COLUMN in df.columns:
        for t in QUALITY_THRESHOLDS:
            heaps = df.loc[df[INITIAL_QUALITY_COLUMN].astype(float) < t, 'heap_id'].unique()
            if len(heaps) == 0:
                continue
            wide = wide_table(df, 'overall_gain', heaps)
            ci = bootstrap_ci(wide.to_numpy(float), n_resamples, seed)
            out['initial_quality_split_ci'][f'Q_o<{t:g}'] = {
                p: [_finite_or_none(lo), _finite_or_none(hi)]
                for p, (lo, hi) in zip(wide.columns, ci)}
    if noise:
        out['noise_floor'] = {'all': noise_floor(noise),
                              'improvable': noise_floor(noise, improvable)}
        out['noise_floor']['what'] = (
            'sd of Q_o* of the same unchanged heap evaluated with independent quality '
            'samples (states.noise_floor_qualities: the study evaluation and '
            'independent re-evaluations)')
    return out
