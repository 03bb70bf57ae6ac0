"""The exact references of the discrete models, cached, and the error budget built from them.

A case's error against the paper's reference splits into (all relative and signed, in the scale
of the benchmark's own ``rel_error``):

- ``time_step``: the measured value against the exact solution of the discrete model at the case's
  own amplitude, overlap and contact law (:mod:`fiberdem.references`), extracted by the same
  measurement (the same record times, the same zero-crossing fit): what the time step alone does;
- ``discretisation``: the discrete model against the continuum (or rigid body) in the limit the
  paper's reference describes (the linear beaded string or hanging chain against the continuous
  string; zero for the rigid impact, whose reference uses the model's own inertia and span);
- ``model``: what the paper's reference leaves out (the Duffing reduction at finite amplitude, the
  hanging chain's finite amplitude, the rigid impact's finite contact duration and overlap);
- ``measurement``: what reading the observable at the engine's record times does (the periods'
  zero crossings interpolated between records, about 80 a period), the exact solution read that way
  against its own exact crossings (zero for the rigid impact, read after the contact, in free
  flight); it is part of ``rel_error_discrete`` and cancels in ``time_step``;
- ``interaction``: ``total - (time_step + discretisation + model + measurement)``, the product terms
  of the parts that multiply (``discretisation x model`` for the strings; zero for the rigid impact);
- ``total``: the case's ``rel_error``.

The exact chain solves are cached by everything that defines them (the model's arrays, the
projection, the duration, the sampling, the tolerance and :data:`VERSION`) in memory and on disk,
under ``<results>/cache/references/`` (:func:`fiberdem.paths.reference_cache`): one solve per
physical case, whatever the time step or the engine, and none on a second study run.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile

import numpy as np

from .. import interrupt
from ..errors import ParameterError
from ..paths import reference_cache
from ..run import ALLOW_LARGE_ENV
from ._signal import period_from_zero_crossings

#: bump when the reference solve or its sampling changes (invalidates the disk cache)
VERSION = 1
#: samples of the exact signal per period of its mode (quintic Hermite: relative error ~1e-12)
SAMPLES_PER_PERIOD = 100
#: the exact signal covers this many periods beyond the run's ``cycles`` (dt < T_min/pi << period)
EXTRA_CYCLES = 0.5

_MEMORY: dict = {}
_MEMORY_MAX = 64


def record_times(plan: dict) -> np.ndarray:
    """The times (s) of an engine's records for a run ``plan`` (``dt``, ``steps``,
    ``record_every``): every ``record_every`` steps from t = 0, as the native engine records."""
    every = int(plan["record_every"])
    return np.arange(int(plan["steps"]) // every + 1) * every * float(plan["dt"])


def _key(arrays: dict, scalars: dict) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({**scalars, "version": VERSION}, sort_keys=True).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()[:24]


def _cache_dir():
    return reference_cache()


def _load(key):
    from ..references import Signal

    if key in _MEMORY:
        return _MEMORY[key], True
    path = _cache_dir() / f"{key}.npz"
    if path.is_file():
        try:
            with np.load(path) as z:
                sig = Signal(float(z["t0"]), float(z["h"]), z["q"].copy(), z["qdot"].copy(), z["qddot"].copy(),
                             int(z["nfev"]), float(z["cpu_s"]))
            _remember(key, sig)
            return sig, True
        except Exception:  # noqa: BLE001 - an unreadable cache file is recomputed
            pass
    return None, False


def _remember(key, sig):
    if len(_MEMORY) >= _MEMORY_MAX:
        _MEMORY.pop(next(iter(_MEMORY)))
    _MEMORY[key] = sig


def _store(key, sig):
    _remember(key, sig)
    folder = _cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, t0=sig.t0, h=sig.h, q=sig.q, qdot=sig.qdot, qddot=sig.qddot, nfev=sig.nfev,
                     cpu_s=sig.cpu_s)
        os.replace(tmp, folder / f"{key}.npz")
    except OSError:  # a read-only results folder: the memory cache still holds it
        pass


def exact_periods(scene, plan: dict | None, projection, axis: int, period: float, cycles: float, amplitude: float):
    """The exact chain's period read as an engine's run is read (``plan``'s record times and the
    zero-crossing fit of :func:`~fiberdem.benchmarks._signal.period_from_zero_crossings`), and from
    its own exact crossings over the same run: ``(period_read, period_exact, cpu_s)`` (s, s, s).
    Remembered per signal and plan in this process. Without a plan (a case whose run cannot be
    planned, e.g. an unstable dt) both are the exact crossings' period over ``cycles`` periods."""
    sig, cpu, key = _chain_signal(scene, projection, axis, period, cycles, amplitude)
    if plan is None:
        exact = exact_period(sig, cycles * period)
        return exact, exact, cpu
    memo = (key, int(plan["steps"]), int(plan["record_every"]), float(plan["dt"]))
    if memo not in _READ:
        t = record_times(plan)
        if len(_READ) >= _MEMORY_MAX:
            _READ.pop(next(iter(_READ)))
        _READ[memo] = (period_from_zero_crossings(t, sig(t)), exact_period(sig, t[-1]))
    return (*_READ[memo], cpu)


_READ: dict = {}


#: DOP853 right-hand sides per radian of the chain's fastest mode over the solve, an upper bound of
#: what :func:`fiberdem.references.chain_signal` spends at rtol 1e-12: measured on the hanging chain
#: of N = 25 over one period, 22 at L = 1 m, 25 at 0.1 m, 29 at 1e-2 m, 33 at 1e-3 m (about 4 more a
#: decade as the axial modes stiffen against the mode followed)
EVALUATIONS_PER_RADIAN = 40.0
#: the budget of one exact chain solve, in right-hand sides times free particles (the cost of one
#: right-hand side grows with them): one to two minutes here (N = 25 at L = 1e-3 m, 6.0e6 x 24 =
#: 1.4e8 over a period, took 16 s on the loaded machine; the hanging chain of N = 97 over 10 periods,
#: 4.7e6 x 96 = 4.5e8, 15 s on a quiet one). The study's largest solves: the stability study's
#: hanging chain of N = 193 over 3 periods, estimated at 1.22e9; the sweep's N = 97 in mode 1, 9.2e8
MAX_CHAIN_SOLVE_WORK = 2e9


def chain_solve_work(scene, period: float, cycles: float) -> float:
    """The estimated work of the exact chain solve of :func:`_chain_signal` (right-hand sides times
    free particles): :data:`EVALUATIONS_PER_RADIAN` x omega_max x t_end x free particles, omega_max
    = 2 sqrt(max k_b / min m_p) (Gershgorin's bound on the chain's highest angular frequency, rad/s),
    t_end = (``cycles`` + :data:`EXTRA_CYCLES`) ``period`` (s). Counts only, nothing solved."""
    sp, bo = scene.spheres, scene.bonds
    free = ~np.asarray(sp.fixed, bool)
    if not bo.n or not free.any():
        return 0.0
    omega_max = 2.0 * np.sqrt(float(np.max(bo.stiffness)) / float(np.min(np.asarray(sp.mass)[free])))
    t_end = (cycles + EXTRA_CYCLES) * period
    return float(EVALUATIONS_PER_RADIAN * omega_max * t_end * int(free.sum()))


def check_chain_solve(scene, period: float, cycles: float, given: dict | None = None,
                      allow_large: bool | None = None) -> float:
    """:func:`chain_solve_work`, refused before the run (:class:`~fiberdem.errors.ParameterError`,
    one line naming the estimate, the budget and the parameters ``given``) beyond
    :data:`MAX_CHAIN_SOLVE_WORK`, unless ``allow_large`` (default ``$FIBERDEM_ALLOW_LARGE`` = 1), as
    :func:`fiberdem.run.check_cost` does for the run."""
    work = chain_solve_work(scene, period, cycles)
    if allow_large is None:
        allow_large = os.environ.get(ALLOW_LARGE_ENV, "").strip().lower() in ("1", "yes", "true", "on")
    if allow_large or work <= MAX_CHAIN_SOLVE_WORK:
        return work
    given = ", ".join(f"{k} = {v}" for k, v in (given or {}).items()) or "the defaults"
    raise ParameterError("reference solve", float(f"{work:.3g}"),
                         f"at most {MAX_CHAIN_SOLVE_WORK:.3g} right-hand sides x free particles (one to two minutes)",
                         f"this case ({given}) follows axial modes {omega_max_ratio(scene, period):.3g} times "
                         f"faster than its mode: a shorter run, a softer or longer chain, or opt in with "
                         f"--allow-large (${ALLOW_LARGE_ENV}=1)")


def omega_max_ratio(scene, period: float) -> float:
    """omega_max (:func:`chain_solve_work`) over the mode's angular frequency 2 pi / ``period``."""
    sp, bo = scene.spheres, scene.bonds
    free = ~np.asarray(sp.fixed, bool)
    omega_max = 2.0 * np.sqrt(float(np.max(bo.stiffness)) / float(np.min(np.asarray(sp.mass)[free])))
    return omega_max * period / (2 * np.pi)


def chain_signal(scene, projection, axis: int, period: float, cycles: float, amplitude: float):
    """See :func:`_chain_signal`; returns ``(signal, cpu_s)``."""
    return _chain_signal(scene, projection, axis, period, cycles, amplitude)[:2]


def _chain_signal(scene, projection, axis: int, period: float, cycles: float, amplitude: float):
    """The exact signal ``projection . x[:, axis]`` of the scene's bonded chain over ``cycles +``
    :data:`EXTRA_CYCLES` periods ``period`` (s), sampled :data:`SAMPLES_PER_PERIOD` times a period
    (:func:`fiberdem.references.chain_signal`), from the cache when it holds it. Returns
    ``(signal, cpu_s, key)``, the CPU seconds spent here (0 on a cache hit) and the cache key."""
    from .. import references

    sp, bo = scene.spheres, scene.bonds
    gravity = np.zeros(2) if scene.gravity is None else np.asarray(scene.gravity, float)
    t_end = (cycles + EXTRA_CYCLES) * period
    sample_dt = period / SAMPLES_PER_PERIOD
    arrays = {"position": sp.position, "velocity": sp.velocity, "mass": sp.mass, "fixed": sp.fixed,
              "i": bo.i, "j": bo.j, "k": bo.stiffness, "l0": bo.rest_length, "c": bo.damping,
              "projection": np.asarray(projection, float), "gravity": gravity}
    scalars = {"axis": int(axis), "t_end": float(t_end), "sample_dt": float(sample_dt),
               "amplitude": float(amplitude), "rtol": references.RTOL}
    if np.any(bo.damping != 0):
        raise ValueError("the exact chain reference has no bond dashpots; this scene has some")
    key = _key(arrays, scalars)
    sig, hit = _load(key)
    if hit:
        return sig, 0.0, key
    with interrupt.compiled_call():  # SIGTERM stops the process during the compiled solve too
        sig = references.chain_signal(sp.position, sp.mass, sp.fixed, bo.i, bo.j, bo.stiffness, bo.rest_length,
                                      projection=projection, axis=axis, t_end=t_end, sample_dt=sample_dt,
                                      gravity=gravity, velocity=sp.velocity, amplitude=amplitude)
    _store(key, sig)
    return sig, sig.cpu_s, key


def exact_period(signal, t_max: float) -> float:
    """The period (s) of an exact signal from its own zero crossings up to ``t_max`` (the roots of
    its interpolant, no sampling): twice the slope of a least-squares line through the crossing
    times against their index, the fit of :func:`~fiberdem.benchmarks._signal.period_from_zero_crossings`."""
    tc = signal.zeros(t_max)
    return float(2.0 * np.polyfit(np.arange(len(tc)), tc, 1)[0])


def budget(total: dict, time_step: dict, discretisation: dict, model: dict, measurement: dict | None = None) -> dict:
    """``{quantity: {time_step, discretisation, model, measurement, interaction, total}}`` from the
    parts (dicts over the quantities; ``measurement`` 0 where not given);
    ``interaction = total - (time_step + discretisation + model + measurement)``."""
    out = {}
    for q in total:
        parts = {"time_step": float(time_step[q]), "discretisation": float(discretisation[q]),
                 "model": float(model[q]), "measurement": float((measurement or {}).get(q, 0.0))}
        parts["interaction"] = float(total[q]) - sum(parts.values())
        parts["total"] = float(total[q])
        out[q] = parts
    return out
