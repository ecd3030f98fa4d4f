"""Effect sizes, their confidence intervals and power, at full precision.

- Standardised mean differences, named by what they divide by (Lakens 2013; Cumming
  2012): one-sample ``d`` = (mean − μ0) / SD; paired ``d_z`` = mean difference / SD of
  the differences (the effect the paired t-test tests: t = d_z √n); paired ``d_av`` =
  mean difference / √((SD_a² + SD_b²) / 2), the average SD of the two conditions
  (Cumming 2012; what ``pingouin.compute_effsize(paired=True)`` returns, comparable with
  a between-participant d); between-participant ``d_s`` = difference / pooled SD.
- The confidence interval of ``d``, ``d_z`` and ``d_s``: exact, by inverting the
  noncentral t distribution of the observed t (Steiger & Fouladi 1997; Cumming &
  Finch 2001), with ``scipy.stats.nct``. ``d_av`` has no exact interval and gets
  none.
- Power of the two-sided t-test at ``alpha`` for an effect of a given size, and the
  number of participants for 80 % power (``statsmodels.stats.power``). The *achieved*
  power of an effect as large as the one observed is a function of its p-value: it says
  nothing the p-value does not, and a reviewer asking for it usually wants the N for
  80 % power of an effect of interest, which ``n_for_power`` gives for any d.
"""

from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np
from scipy import optimize
from scipy import stats as sps

__all__ = ["d_confidence_interval", "n_for_power", "t_power"]

_KINDS = ("one-sample", "paired", "two-sample")


def _ncp_bound(t: float, df: float, p: float) -> float:
    """The noncentrality λ with P(T ≤ t | df, λ) = p (decreasing in λ)."""

    def f(lam: float) -> float:
        return float(sps.nct.cdf(t, df, lam)) - p

    lo, hi = t - 1.0, t + 1.0
    step = 1.0 + abs(t)
    while f(lo) < 0:
        lo -= step
        step *= 2
    step = 1.0 + abs(t)
    while f(hi) > 0:
        hi += step
        step *= 2
    return float(optimize.brentq(f, lo, hi, xtol=1e-12, rtol=1e-12, maxiter=500))


def d_confidence_interval(
    t: float, df: float, scale: float, confidence: float = 0.95
) -> Tuple[float, float]:
    """The exact confidence interval of a standardised mean difference from its t.

    Parameters
    ----------
    t : float
        The observed t statistic.
    df : float
        Its degrees of freedom (n − 1; n1 + n2 − 2 for two samples).
    scale : float
        d = t · scale: 1/√n for a one-sample d or a paired d_z, √(1/n1 + 1/n2) for a
        two-sample d_s.
    confidence : float
        The level, e.g. 0.95.

    Returns
    -------
    (float, float)
        λ_low · scale and λ_high · scale, where λ are the noncentralities whose
        noncentral t puts the observed t at the upper and lower (1 − confidence)/2
        quantile. NaN for a non-finite t.
    """
    if not (np.isfinite(t) and np.isfinite(df) and df > 0 and np.isfinite(scale)):
        return float("nan"), float("nan")
    tail = (1.0 - confidence) / 2.0
    lo = _ncp_bound(float(t), float(df), 1.0 - tail)
    hi = _ncp_bound(float(t), float(df), tail)
    return lo * scale, hi * scale


def _power_class(kind: str):
    from statsmodels.stats.power import TTestIndPower, TTestPower

    if kind not in _KINDS:
        raise ValueError(f"kind must be one of {', '.join(_KINDS)}; got {kind!r}")
    return TTestIndPower() if kind == "two-sample" else TTestPower()


def t_power(
    d: float, n: float, *, alpha: float = 0.05, kind: str = "one-sample", n2: Optional[float] = None
) -> float:
    """Power of a two-sided t-test at ``alpha`` for a standardised effect ``d``.

    Parameters
    ----------
    d : float
        The effect (d, d_z for a paired test, d_s for two samples); its sign is ignored.
    n : float
        Participants (pairs for a paired test; the first group for two samples).
    alpha : float
        The test's level (uncorrected; pass α/m for a Bonferroni family of m tests).
    kind : {"one-sample", "paired", "two-sample"}
    n2 : float, optional
        The second group's size (two samples; default ``n``).

    Returns
    -------
    float
        ``statsmodels.stats.power.TTestPower().power`` (one sample, paired) or
        ``TTestIndPower().power``; NaN when d or n is not usable.
    """
    if not (np.isfinite(d) and np.isfinite(n) and n >= 2):
        return float("nan")
    power = _power_class(kind)
    if kind == "two-sample":
        m = float(n if n2 is None else n2)
        value = float(power.power(effect_size=abs(d), nobs1=n, alpha=alpha, ratio=m / n))
        df, lam = n + m - 2.0, abs(d) * np.sqrt(n * m / (n + m))
    else:
        value = float(power.power(effect_size=abs(d), nobs=n, alpha=alpha))
        df, lam = n - 1.0, abs(d) * np.sqrt(n)
    if np.isfinite(value):
        return value
    # scipy's noncentral t returns NaN far in its lower tail (a large effect): there the
    # far tail P(T' < −t_crit) is below P(T' < t_crit), itself tiny; take it as 0.
    crit = float(sps.t.ppf(1.0 - alpha / 2.0, df))
    upper = float(sps.nct.sf(crit, df, lam))
    lower = float(sps.nct.cdf(-crit, df, lam))
    if not np.isfinite(lower) and float(sps.nct.cdf(crit, df, lam)) < 1e-6:
        lower = 0.0
    return upper + lower


def n_for_power(
    d: float, *, power: float = 0.8, alpha: float = 0.05, kind: str = "one-sample", ratio: float = 1.0
) -> float:
    """Participants needed for ``power`` (default 80 %) of a two-sided t-test.

    Parameters
    ----------
    d : float
        The effect to detect (d, d_z, d_s); its sign is ignored.
    power : float
        The power wanted.
    alpha : float
        The test's level.
    kind : {"one-sample", "paired", "two-sample"}
        For two samples the result is the size of the first group; the second is
        ``ratio`` times it.
    ratio : float
        Second group / first group (two samples).

    Returns
    -------
    float
        The smallest whole number of participants (pairs; first-group participants)
        whose power reaches ``power``, from ``solve_power`` of statsmodels; NaN for
        d = 0 or a d too small to reach it below a million participants.
    """
    if not (np.isfinite(d) and abs(d) > 1e-9):
        return float("nan")
    solver = _power_class(kind)
    try:
        if kind == "two-sample":
            n = solver.solve_power(effect_size=abs(d), nobs1=None, alpha=alpha, power=power, ratio=ratio)
        else:
            n = solver.solve_power(effect_size=abs(d), nobs=None, alpha=alpha, power=power)
    except (ValueError, RuntimeError, ArithmeticError):
        return float("nan")
    n = float(np.asarray(n).ravel()[0])
    if not np.isfinite(n) or n > 1e6:
        return float("nan")
    return float(max(2, math.ceil(n - 1e-9)))
