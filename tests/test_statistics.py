"""fiberdem.statistics against processes whose statistics are known exactly.

The AR(1) process x_t = phi x_(t-1) + e_t (e_t unit normal, started stationary) has C(t) = phi^t,
hence the statistical inefficiency g = 1 + 2 sum phi^t = (1 + phi) / (1 - phi) exactly, the variance
1 / (1 - phi^2) and, over N samples, the exact variance of the mean
(1 / (1 - phi^2)) (1 + 2 sum_(t=1)^(N-1) (1 - t/N) phi^t) / N. Bounds on a fraction over M seeded trials
are the binomial's central 99.9 % interval (scipy.stats.binom), so a correct estimator fails one in a
thousand runs of a test; seeds are fixed, so a run is reproducible.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.signal import lfilter

from fiberdem import statistics as st
from fiberdem.errors import ParameterError


def ar1(phi: float, n: int, seed: int, mean: float = 0.0) -> np.ndarray:
    """(n,) samples of the stationary AR(1) process with unit innovations around ``mean``."""
    e = np.random.default_rng(seed).standard_normal(n)
    e[0] /= math.sqrt(1.0 - phi * phi)  # the first sample drawn from the stationary law
    return lfilter([1.0], [1.0, -phi], e) + mean


def g_exact(phi: float) -> float:
    return (1.0 + phi) / (1.0 - phi)


def mean_error_exact(phi: float, n: int) -> float:
    """The exact standard deviation of the mean of n samples of the AR(1) process."""
    t = np.arange(1, n)
    return math.sqrt((1.0 + 2.0 * np.sum((1.0 - t / n) * phi ** t)) / (1.0 - phi * phi) / n)


def binomial_bounds(p: float, m: int, level: float = 0.999) -> tuple[float, float]:
    lo, hi = stats.binom.interval(level, m, p)
    return lo / m, hi / m


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.9])
def test_inefficiency_of_ar1_is_exact_within_its_known_error(phi):
    # Madras and Sokal, J. Stat. Phys. 50, 109 (1988), Eq. 2.17 (tau_int = g / 2): the estimator summed
    # over a window of T lags has var(g) ~ 2 (2T + 1) g^2 / N; the window also drops the tail
    # 2 sum_(t>T) phi^t = 2 phi^(T+1) / (1 - phi) (bias). Bound: 4 sigma plus that bias.
    n = 2 ** 16
    g, window = st.statistical_inefficiency(ar1(phi, n, seed=11), full=True)
    sigma = g_exact(phi) * math.sqrt(2.0 * (2 * window + 1) / n)
    bias = 2.0 * phi ** (window + 1) / (1.0 - phi)
    assert abs(g - g_exact(phi)) <= 4.0 * sigma + bias, (g, g_exact(phi), sigma, bias)


@pytest.mark.parametrize("phi", [0.5, 0.9])
def test_block_average_agrees_with_the_exact_error_and_with_the_inefficiency(phi):
    # Flyvbjerg and Petersen 1989, Eq. 28: sigma_B^2 estimated over n_B blocks has the relative standard
    # deviation sqrt(2 / (n_B - 1)); and the block must be long against the correlation: a residual
    # bias of at most g / B in relative terms (Flyvbjerg-Petersen Eq. 26 for an exponential C).
    n = 2 ** 16
    x = ar1(phi, n, seed=12)
    err, block = st.block_average(x)
    rel = math.sqrt(2.0 / (n // block - 1)) + g_exact(phi) / block
    exact = mean_error_exact(phi, n)
    assert abs(err ** 2 / exact ** 2 - 1.0) <= 4.0 * rel, (err, exact, block)
    # the error used (from g) and the blocking error agree within the blocking error's uncertainty
    e = st.estimate(x, discard=0)
    assert abs(e.error ** 2 / err ** 2 - 1.0) <= 4.0 * rel, (e.error, err, block)


def test_exponential_start_is_cut_near_its_known_decay():
    # x_t = a exp(-t / tau) + AR(1) with a = 10 sigma: the transient is one noise sigma at t = tau ln(10)
    # = 2.3 tau. Over 20 seeds: every cut removes the transient, i.e. what it leaves in the mean,
    # a sum_(t>=t0) e^(-t / tau) / (N - t0), is below the estimate's error, and the cut is after tau; the
    # median cut lies between 2 tau (transient 1.35 sigma) and 4 tau (0.18 sigma); no cut discards more
    # than a quarter of the run (the maximum of (N - t0) / g is noisy: measured over 100 seeds, cuts
    # from 2 tau to 10 tau, median 2.8 tau).
    phi, n, tau = 0.5, 2000, 50.0
    sigma = math.sqrt(1.0 / (1.0 - phi * phi))
    a = 10.0 * sigma
    t = np.arange(n)
    starts = []
    for seed in range(20):
        x = ar1(phi, n, seed=100 + seed) + a * np.exp(-t / tau)
        e = st.estimate(x)
        starts.append(e.start)
        assert tau <= e.start <= n / 4, (seed, e.start)
        left = a * np.exp(-t[e.start:] / tau).sum() / (n - e.start)
        assert left <= e.error, (seed, e.start, left, e.error)
        assert e.n == n - e.start and e.n_effective == pytest.approx(e.n / e.inefficiency)
    assert 2.0 * tau <= np.median(starts) <= 4.0 * tau, starts


def test_intervals_of_correlated_series_cover_the_true_mean_at_their_level():
    # 1000 AR(1) series of N = 1000 (phi = 0.5, g = 3, about 330 effective samples): the fraction of 95 %
    # intervals containing the true mean must lie in the binomial 99.9 % bounds of 0.95 at M = 1000,
    # [0.927, 0.971]. The intervals with the transient detection on, over 200 of them: [0.90, 0.99].
    m, n, mu = 1000, 1000, 2.5
    hits = 0
    for k in range(m):
        lo, hi = st.estimate(ar1(0.5, n, seed=1000 + k, mean=mu), discard=0).interval(0.95)
        hits += lo <= mu <= hi
    low, high = binomial_bounds(0.95, m)
    assert low <= hits / m <= high, (hits / m, low, high)
    m = 200
    hits = 0
    for k in range(m):
        lo, hi = st.estimate(ar1(0.5, n, seed=5000 + k, mean=mu)).interval(0.95)
        hits += lo <= mu <= hi
    low, high = binomial_bounds(0.95, m)
    assert low <= hits / m <= high, (hits / m, low, high)


def test_ensemble_interval_is_students_t_over_members():
    # Five independent normal members: the t interval at 4 degrees of freedom covers the true mean in
    # exactly 95 % of ensembles (Student 1908); M = 2000 ensembles, binomial 99.9 % bounds of 0.95.
    rng = np.random.default_rng(7)
    m, hits = 2000, 0
    for _ in range(m):
        values = rng.normal(3.0, 2.0, 5)
        e = st.ensemble(values)
        assert e.inefficiency == 1.0 and e.n == 5 and e.n_effective == 5.0
        assert e.error == pytest.approx(np.std(values, ddof=1) / math.sqrt(5), rel=1e-12)
        lo, hi = e.interval(0.95)
        hits += lo <= 3.0 <= hi
    low, high = binomial_bounds(0.95, m)
    assert low <= hits / m <= high, (hits / m, low, high)


def test_compare_same_process_is_consistent_at_its_rate_and_detects_a_shift():
    # Pairs of AR(1) series (phi = 0.5, N = 1000) of the same mean: consistent in 95 % of 400 pairs
    # (binomial 99.9 % bounds). Shifted by delta = 4 exact errors of the difference, sqrt(2) x the exact
    # error of one mean: detected with probability P(|Z + 4| > 1.96) = 0.979 (normal; the t at about
    # 600 degrees of freedom changes it by < 1e-3), within the binomial bounds at 400 pairs.
    m, n, phi = 400, 1000, 0.5
    shift = 4.0 * math.sqrt(2.0) * mean_error_exact(phi, n)
    same = shifted = 0
    for k in range(m):
        a = st.estimate(ar1(phi, n, seed=2 * k), discard=0)
        b = st.estimate(ar1(phi, n, seed=2 * k + 1), discard=0)
        c = st.estimate(ar1(phi, n, seed=2 * k + 1, mean=shift), discard=0)
        v = st.compare(a, b)
        assert v.difference == a.mean - b.mean and v.error == pytest.approx(math.hypot(a.error, b.error))
        assert v.z == pytest.approx(v.difference / v.error)
        same += v.consistent
        shifted += not st.compare(a, c).consistent
    low, high = binomial_bounds(0.95, m)
    assert low <= same / m <= high, (same / m, low, high)
    power = stats.norm.cdf(4.0 - 1.96) + stats.norm.cdf(-4.0 - 1.96)
    low, high = binomial_bounds(power, m)
    assert low <= shifted / m <= high, (shifted / m, power, low, high)


def test_constant_series_has_zero_error_and_compares_exactly():
    e = st.estimate(np.full(50, 2.0))
    assert (e.mean, e.error, e.inefficiency) == (2.0, 0.0, 1.0)
    assert e.interval() == (2.0, 2.0)
    assert st.compare(e, e).consistent
    assert not st.compare(e, st.estimate(np.full(50, 3.0))).consistent


@pytest.mark.parametrize("call, words", [
    (lambda: st.estimate([1.0, 2.0, 3.0], name="kinetic energy"), "`kinetic energy (its length)` = 3"),
    (lambda: st.ensemble([1.0], name="bed angle"), "`bed angle (its length)` = 1"),
    (lambda: st.estimate(np.arange(20.0), discard=18, name="height"), "`height (its length after discarding 18)` = 2"),
    (lambda: st.estimate(np.arange(20.0), discard="all"), "`discard` = 'all'"),
    (lambda: st.estimate([1.0, np.nan, 2.0, 3.0, 4.0], name="contacts"), "`contacts[1]` = nan"),
    (lambda: st.estimate(np.arange(20.0)).interval(1.5), "`level` = 1.5"),
])
def test_bad_series_are_refused_in_one_line(call, words):
    with pytest.raises(ParameterError) as info:
        call()
    msg = str(info.value)
    assert words in msg and "\n" not in msg, msg
