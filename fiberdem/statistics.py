"""Statistics of a chaotic run: time averages over the steady state with their errors, ensembles of
runs and the comparison of two estimates.

A chaotic scene (many fibers colliding) cannot be compared record by record after its divergence
time, but its averages can. The model is pymbar's ``timeseries`` module:

- :func:`statistical_inefficiency`: g = 1 + 2 sum_t (1 - t/N) C(t), the number of samples per
  independent sample (Chodera, Swope, Pitera, Seok and Dill, J. Chem. Theory Comput. 3, 26 (2007),
  Eq. 16-17; pymbar ``timeseries.statistical_inefficiency``). This is the error used.
- :func:`block_average`: the error of the mean by blocking (Flyvbjerg and Petersen, J. Chem. Phys. 91,
  461 (1989)), the block size chosen by the criterion of Lee, Needs and Drummond, Phys. Rev. E 83,
  066706 (2011). It is a second, independent estimate; tests check that both agree.
- :func:`detect_equilibration`: the start t0 that maximises the effective number of samples
  (N - t0) / g(t0) (Chodera, J. Chem. Theory Comput. 12, 1799 (2016); pymbar
  ``timeseries.detect_equilibration``).
- :func:`estimate`: the mean of one series after its start-up transient, as an :class:`Estimate`.
- :func:`ensemble`: the mean over independent runs (one value per run).
- :func:`compare`: the difference of two estimates over its error, as a :class:`Verdict`.

At a 95 % level one in twenty comparisons of two truly equal means is called inconsistent: a caller
that makes several comparisons says how many it made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError


def _t_ppf(p: float, df: float) -> float:
    """Student's t quantile (scipy.stats.t.ppf), scipy.stats imported here: it costs a second of every
    command line's start-up that imports this module and never judges."""
    from scipy import stats

    return stats.t.ppf(p, df)


def _norm_ppf(p: float) -> float:
    """The normal quantile (scipy.stats.norm.ppf), scipy.stats imported here as in :func:`_t_ppf`."""
    from scipy import stats

    return stats.norm.ppf(p)


#: Lags below which a negative autocorrelation does not end the sum (pymbar's ``mintime``).
MINTIME = 3

#: Fewest samples of a series whose mean and error are estimated.
MIN_SAMPLES = 4

#: Fewest samples left after a detected start (the tail must still carry an error).
MIN_TAIL = 10

#: Candidate starts tried by :func:`detect_equilibration` (evenly spaced, a step of 1 % of the series over
#: its first half; pymbar's ``nskip``): each costs one FFT of the tail, 0.45 ms for 1000 samples.
CANDIDATES = 50

#: The latest start :func:`detect_equilibration` tries, as a fraction of the series (pymbar tries every
#: start): g estimated on a short tail is biased low, so a late start can win on a spuriously small g.
#: Measured: a 1 s gas of fibers recorded every 2 ms, the kinetic energy's start went to 0.93 s with
#: g = 1.2 over its last 33 records, where the whole stationary part has g = 12 to 36.
LATEST_START = 0.5


def _series(series, name: str, minimum: int = MIN_SAMPLES) -> np.ndarray:
    x = np.asarray(series, dtype=float)
    if x.ndim != 1:
        raise ParameterError(f"{name} (shape)", x.shape, "a one-dimensional series (one value per record)")
    if len(x) < minimum:
        raise ParameterError(f"{name} (its length)", len(x), f"a series of at least {minimum} samples",
                             "record more often or run longer")
    if not np.isfinite(x).all():
        k = int(np.nonzero(~np.isfinite(x))[0][0])
        raise ParameterError(f"{name}[{k}]", float(x[k]), "finite values")
    return x


def autocorrelation(series) -> np.ndarray:
    """C(t), t = 0 .. N-1: the normalised autocorrelation function of ``series`` (N,), C(t) =
    sum_i dx_i dx_(i+t) / (N - t) / sigma^2 with dx = x - mean(x) and sigma^2 = mean(dx^2) (Chodera et
    al. 2007, Eq. 18), computed by FFT. A constant series gives C = 0 beyond t = 0."""
    x = np.asarray(series, dtype=float)
    n = len(x)
    dx = x - x.mean()
    var = float(np.mean(dx * dx))
    out = np.zeros(n)
    if n == 0:
        return out
    out[0] = 1.0
    if var <= 0.0 or n == 1:
        return out
    f = np.fft.rfft(dx, n=2 * n)
    acf = np.fft.irfft(f * np.conj(f), n=2 * n)[:n]
    out[1:] = acf[1:] / (n - np.arange(1, n)) / var
    return out


def statistical_inefficiency(series, mintime: int = MINTIME, name: str = "series", full: bool = False):
    """g >= 1 of ``series`` (N,): g = 1 + 2 sum_(t=1)^(T) (1 - t/N) C(t) (Chodera et al. 2007, Eq. 16-17),
    with C from :func:`autocorrelation` and the sum ended at the first lag t > ``mintime`` where C(t)
    <= 0 (pymbar's rule; that lag is not summed). The standard error of the mean is then sigma
    sqrt(g / N). A constant series has g = 1 (and a zero error). ``full``: return ``(g, T)`` with T the
    last lag summed (the window of the Madras-Sokal variance of g, var(g) ~ 2 (2T + 1) g^2 / N)."""
    x = _series(series, name, 2)
    n = len(x)
    c = autocorrelation(x)
    t = np.arange(1, n)
    stop = np.nonzero((c[1:] <= 0.0) & (t > mintime))[0]
    last = int(stop[0]) if len(stop) else n - 1  # lags 1 .. last summed
    g = 1.0 + 2.0 * float(np.sum((1.0 - t[:last] / n) * c[1:last + 1]))
    g = max(g, 1.0)
    return (g, last) if full else g


def block_average(series, name: str = "series") -> tuple[float, int]:
    """(error, block size): the standard error of the mean of ``series`` (N,) by blocking (Flyvbjerg
    and Petersen 1989): blocks of B = 1, 2, 4, ... samples, sigma_B^2 = var(block means) / (n_B - 1).
    The block size kept is the smallest with B^3 > 2 N (sigma_B / sigma_1)^4 (Lee, Needs and Drummond
    2011, Eq. 14), or the largest tried (at least 4 blocks) when none meets it."""
    x = _series(series, name, 8)
    n = len(x)
    rows = []
    b = 1
    while n // b >= 4:
        m = n // b
        means = x[:m * b].reshape(m, b).mean(1)
        rows.append((b, float(np.var(means, ddof=1) / m)))
        b *= 2
    s1 = rows[0][1]
    if s1 <= 0.0:
        return 0.0, 1
    for b, s in rows:
        if b ** 3 > 2.0 * n * (s / s1) ** 2:
            return math.sqrt(s), b
    return math.sqrt(rows[-1][1]), rows[-1][0]


def detect_equilibration(series, candidates: int = CANDIDATES, latest: float = LATEST_START,
                         name: str = "series") -> tuple[int, float, float]:
    """(t0, g, n_effective): the start t0 of ``series`` (N,) that maximises the effective number of
    samples (N - t0) / g(t0) of what follows it (Chodera 2016, Eq. 7; pymbar
    ``timeseries.detect_equilibration``), with g of ``series[t0:]`` and that maximum. t0 is tried at
    ``candidates`` evenly spaced starts from 0 to ``latest`` N (:data:`LATEST_START`), each leaving
    at least :data:`MIN_TAIL` samples (every start for a short series)."""
    x = _series(series, name, MIN_TAIL)
    n = len(x)
    last = max(0, min(n - MIN_TAIL, int(latest * n)))
    starts = np.unique(np.linspace(0, last, min(candidates, last + 1)).astype(int))
    best = (0, 1.0, -1.0)
    for t0 in starts:
        g = statistical_inefficiency(x[t0:], name=name)
        neff = (n - t0) / g
        if neff > best[2]:
            best = (int(t0), g, neff)
    return best


@dataclass(frozen=True)
class Estimate:
    """A mean with its 1-sigma standard error.

    ``mean`` and ``error`` in the observable's unit; ``inefficiency`` g (samples per independent
    sample; 1 for independent runs); ``n`` samples used; ``n_effective`` = n / g; ``start`` the index
    of the first sample used (the start-up transient before it cut)."""

    mean: float
    error: float
    inefficiency: float
    n: int
    n_effective: float
    start: int

    def half_width(self, level: float = 0.95) -> float:
        """The half width of the ``level`` confidence interval: t_((1+level)/2, n_effective - 1) times
        the error (Student's t; infinite with one effective sample or fewer)."""
        _level(level)
        df = self.n_effective - 1.0
        if self.error == 0.0:
            return 0.0
        if df <= 0.0:
            return math.inf
        return float(_t_ppf(0.5 + level / 2.0, df)) * self.error

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        """(low, high): the ``level`` confidence interval of the mean (:meth:`half_width`)."""
        h = self.half_width(level)
        return (self.mean - h, self.mean + h)

    def to_dict(self) -> dict:
        return {"mean": self.mean, "error": self.error, "inefficiency": self.inefficiency, "n": self.n,
                "n_effective": self.n_effective, "start": self.start}


def _level(level):
    if not (isinstance(level, (int, float)) and 0.0 < level < 1.0):
        raise ParameterError("level", level, "a confidence level between 0 and 1 (exclusive), e.g. 0.95")


def estimate(series, discard="detect", name: str = "series") -> Estimate:
    """The time average of ``series`` (N,) after its start-up transient, with its standard error
    sigma sqrt(g / n) (sigma^2 the sample variance, ddof = 1; g :func:`statistical_inefficiency` of
    the samples used). ``discard``: ``"detect"`` (:func:`detect_equilibration`) or the number of
    leading samples to drop. ``name`` names the observable in an error."""
    x = _series(series, name)
    if isinstance(discard, str):
        if discard != "detect":
            raise ParameterError("discard", discard, "'detect' or a number of samples >= 0")
        start = detect_equilibration(x, name=name)[0] if len(x) >= MIN_TAIL else 0
    elif isinstance(discard, (int, np.integer)) and not isinstance(discard, bool) and 0 <= discard:
        start = int(discard)
        if len(x) - start < MIN_SAMPLES:
            raise ParameterError(f"{name} (its length after discarding {start})", len(x) - start,
                                 f"a series of at least {MIN_SAMPLES} samples", "discard fewer or run longer")
    else:
        raise ParameterError("discard", discard, "'detect' or a number of samples >= 0")
    y = x[start:]
    n = len(y)
    g = statistical_inefficiency(y, name=name)
    error = math.sqrt(float(np.var(y, ddof=1)) * g / n)
    return Estimate(float(y.mean()), error, g, n, n / g, start)


def ensemble(values, name: str = "ensemble") -> Estimate:
    """The mean over independent runs, one value per member (M,): error std(ddof = 1) / sqrt(M), g = 1,
    n_effective = M (members are independent: their interval is Student's t at M - 1)."""
    x = _series(values, name, 2)
    m = len(x)
    return Estimate(float(x.mean()), float(np.std(x, ddof=1)) / math.sqrt(m), 1.0, m, float(m), 0)


@dataclass(frozen=True)
class Verdict:
    """The comparison of two estimates a and b: ``difference`` a - b, its ``error`` sqrt(ea^2 + eb^2),
    ``z`` = difference / error, ``df`` the Welch-Satterthwaite degrees of freedom, ``critical`` the
    Student's t at (1 + level) / 2 and ``df``, ``consistent``: |difference| <= critical x error."""

    difference: float
    error: float
    z: float
    df: float
    level: float
    critical: float
    consistent: bool

    def to_dict(self) -> dict:
        return {"difference": self.difference, "error": self.error, "z": self.z, "df": self.df,
                "level": self.level, "critical": self.critical, "consistent": self.consistent}


def compare(a: Estimate, b: Estimate, level: float = 0.95) -> Verdict:
    """Are the means of ``a`` and ``b`` consistent at ``level``? The difference a - b over its error
    sqrt(ea^2 + eb^2) (independent estimates), against Student's t with the Welch-Satterthwaite degrees
    of freedom df = (ea^2 + eb^2)^2 / (ea^4 / (na - 1) + eb^4 / (nb - 1)) (Welch, Biometrika 34, 28
    (1947); n the effective samples; an estimate of one effective sample or fewer, with a non-zero
    error, makes the critical value infinite: consistent, nothing is judged). At 95 % one in twenty
    true nulls is called inconsistent: the caller states how many comparisons it made."""
    _level(level)
    d = a.mean - b.mean
    va, vb = a.error ** 2, b.error ** 2
    err = math.sqrt(va + vb)
    if err == 0.0:
        z = 0.0 if d == 0.0 else math.copysign(math.inf, d)
        return Verdict(d, 0.0, z, math.inf, level, float(_norm_ppf(0.5 + level / 2.0)), d == 0.0)
    terms = [v * v / (e.n_effective - 1.0) for v, e in ((va, a), (vb, b)) if v > 0.0]
    if any(e.n_effective <= 1.0 for v, e in ((va, a), (vb, b)) if v > 0.0):
        df = 0.0
    else:
        df = (va + vb) ** 2 / sum(terms)
    crit = float(_t_ppf(0.5 + level / 2.0, df)) if df > 0.0 else math.inf
    z = d / err
    return Verdict(d, err, z, df, level, crit, bool(abs(z) <= crit))
