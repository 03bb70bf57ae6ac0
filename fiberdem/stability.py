"""Numerical stability at the extremes (issue 6): the largest stable dt, a stability map and the
table of extremes, per engine variant.

Engine variants (:data:`VARIANTS`): ``native`` (symplectic Euler), ``native-vv`` (velocity Verlet),
``liggghts`` (velocity Verlet, its only integrator) and ``yade`` (symplectic Euler, its leapfrog).

**Largest stable dt** (:func:`stable_fraction`): bisection on ``f = dt / dt_pred`` with
``dt_pred = scene.stable_dt()`` (omega_max dt = 2 for the linearised chain), each trial a run of
``steps`` steps started with ``check_stability=False``. A trial is *unstable* when the engine stops
it (:class:`~fiberdem.errors.InstabilityError`, or :class:`~fiberdem.errors.EngineError` from an
external engine that loses its atoms), when a recorded state is non-finite, or when the mechanical
energy computed here from the records (:func:`energy`, engine-independent) grows by more than
:data:`GROWTH` times its initial scale. Beyond the limit by a fraction delta the highest mode grows
by about exp(2 sqrt(2 delta)) per step, so ``steps`` = 5000 resolves delta down to about 1e-5.

**Extremes** (:data:`EXTREMES`): each a benchmark case at an extreme of one parameter, an expected
kind of reference and a tolerance whose origin is written beside it. Outcomes (:func:`classify`):

- ``correct``: a finite result within the tolerance of the reference;
- ``clear error``: refused with a :class:`~fiberdem.errors.ParameterError` naming the parameter
  (before the run, or after it when the benchmark sees its reference does not apply) or stopped
  with an :class:`~fiberdem.errors.InstabilityError` (the dt used and a stable one);
- ``engine error``: an external engine failed (:class:`~fiberdem.errors.EngineError` or
  :class:`~fiberdem.errors.OutputError`, the engine's own message quoted);
- ``wrong``: a finite result outside the tolerance, or a non-finite one (NaN) without an error;
- ``crash``: any other exception (a bug);
- ``not run``: skipped for cost in this engine (the reason is in ``note``).

References of the extremes, all exact for the discrete model:

- ``discrete-dt``: the exact linear period of the discrete model (beaded string, or hanging chain)
  *as the leapfrog map sees it*: both integrators advance a linear mode of angular frequency w with
  ``x_{n+1} - 2 x_n + x_{n-1} = -(w dt)^2 x_n``, whose period is ``pi dt / asin(w dt / 2)``
  (:func:`leapfrog_period`); the amplitude is kept small enough for the nonlinear shift to be
  below 1e-6 (Duffing: (3/8) (b/a) A^2).
- ``eq14-15``: Eq. 14-15 (rigid impact, effective damping mass: exact restitution).
- ``converged``: the native engine (symplectic Euler) on the same case at a ten times smaller dt
  (where no closed form holds: the string at A = 0.3 L, where Eq. 17 itself is off by +9 %; the
  dt error of the period is second order there, so dt/10 is 100 times closer).
- ``energy``: the undamped string over 1e7 steps; the secular energy drift (the linear trend of the
  recorded energy over the run, relative to the initial energy) must stay below 1e-6.
- ``error``: a clear error is the expected outcome.

Raw results are JSON files under ``<study root>/raw/stability/`` (one per item, never edited; an item
with a file is not run again); the tables ``tables/stability.csv`` (extremes),
``tables/stable_dt.csv`` and ``tables/stability_map.csv`` and the figure
``figures/stability_map.png`` are derived from them. Command line::

    python -m fiberdem.stability [--quick] [--engines native,liggghts,yade] [--jobs 1]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
import traceback
import warnings

import numpy as np

from . import paths
from .errors import EngineError, FiberdemError, InstabilityError, OutputError, ParameterError

#: engine variants: label -> (engine, integrator)
VARIANTS = {
    "native": ("native", "symplectic-euler"),
    "native-vv": ("native", "velocity-verlet"),
    "liggghts": ("liggghts", "velocity-verlet"),
    "yade": ("yade", "symplectic-euler"),
}

#: energy growth (times the initial energy scale) that counts as unstable; the native engine's own
#: threshold (fiberdem.engines.native.ENERGY_GROWTH)
GROWTH = 10.0

OUTCOMES = ("correct", "clear error", "engine error", "wrong", "crash", "not run")


# --- physics helpers ---------------------------------------------------------------------------------


def leapfrog_period(period: float, dt: float) -> float:
    """Period (s) of a linear mode of exact ``period`` (s) as symplectic Euler and velocity Verlet
    integrate it with step ``dt`` (s): ``pi dt / asin(pi dt / period)`` (shorter than ``period`` by
    about (w dt)^2 / 24); ``nan`` beyond the stability limit w dt = 2."""
    s = math.pi * dt / period
    return math.pi * dt / math.asin(s) if s <= 1.0 else math.nan


def energy(scene, result) -> np.ndarray:
    """(n_rec,) J: kinetic + bond spring + gravity energy of every record of a run of a scene of
    free spheres and bonds (the strings; engine-independent, from the recorded x and v)."""
    sp, b = scene.spheres, scene.bonds
    free = ~sp.fixed
    x, v = np.asarray(result.x, float), np.asarray(result.v, float)
    e = 0.5 * (sp.mass[None, free, None] * v[:, free, :] ** 2).sum((1, 2))
    if b.n:
        length = np.linalg.norm(x[:, b.j, :] - x[:, b.i, :], axis=2)
        e = e + 0.5 * (b.stiffness[None, :] * (length - b.rest_length[None, :]) ** 2).sum(1)
    if scene.gravity is not None:
        e = e - (sp.mass[None, free] * (x[:, free, :] @ np.asarray(scene.gravity, float))).sum(1)
    return e


def bounded(scene, result, growth: float = GROWTH) -> tuple[bool, str]:
    """Whether a run stayed finite with its energy within ``growth`` times its scale."""
    for name in ("x", "v"):
        a = np.asarray(getattr(result, name), float)
        if not np.all(np.isfinite(a)):
            return False, f"non-finite {name} in the records"
    e = energy(scene, result)
    if not np.all(np.isfinite(e)):
        return False, "non-finite energy"
    scale = max(abs(e[0]), 1e-300)
    if scene.gravity is not None:
        sp = scene.spheres
        scale += float(sp.mass.sum()) * float(np.linalg.norm(scene.gravity)) * float(np.ptp(sp.position, axis=0).max())
    if e.max() - e[0] > growth * scale:
        return False, f"energy grew by {(e.max() - e[0]) / scale:.3g} times its scale"
    return True, ""


def _engine(name):
    from .engines import get_engine

    return get_engine(name)


def engine_available(engine: str) -> tuple[bool, str]:
    try:
        mod = _engine(engine)
        return (True, "") if mod.available() else (False, f"{engine} is not installed")
    except ImportError as exc:
        return False, f"the {engine} adapter is not importable ({exc})"


def build(benchmark: str, params: dict):
    """(resolved params, scene) of a benchmark case."""
    from .benchmarks import get_benchmark

    bench = get_benchmark(benchmark)
    p = bench.resolve(params)
    return p, bench.build(p)


def trial(engine: str, integrator: str, scene, dt: float, steps: int) -> tuple[bool, str]:
    """One run of ``steps`` steps of ``dt`` started without the dt check: (stable, reason)."""
    eng = _engine(engine)
    try:
        r = eng.run(scene, dt=dt, steps=steps, integrator=integrator, record_every=max(1, steps // 200),
                    check_stability=False)
    except InstabilityError as exc:
        return False, f"InstabilityError at step {exc.step}: {exc.reason}"
    except (EngineError, OutputError) as exc:
        return False, f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"
    return bounded(scene, r)


def stable_fraction(benchmark: str, params: dict, variant: str, lo: float = 0.8, hi: float = 1.2,
                    iterations: int = 12, steps: int = 5000) -> dict:
    """Bisection for the largest stable dt as a fraction of ``scene.stable_dt()``: see the module
    docstring. Returns a JSON-ready dict (``fraction`` is the midpoint of the final bracket,
    ``resolution`` its half-width; ``lo_stable`` / ``hi_unstable`` False when the bracket failed)."""
    engine, integrator = VARIANTS[variant]
    p, scene = build(benchmark, params)
    dt_pred = scene.stable_dt()
    t0 = time.perf_counter()
    ok_lo, why_lo = trial(engine, integrator, scene, lo * dt_pred, steps)
    ok_hi, why_hi = trial(engine, integrator, scene, hi * dt_pred, steps)
    a, b = lo, hi
    if ok_lo and not ok_hi:
        for _ in range(iterations):
            mid = 0.5 * (a + b)
            ok, _why = trial(engine, integrator, scene, mid * dt_pred, steps)
            a, b = (mid, b) if ok else (a, mid)
    return {"benchmark": benchmark, "variant": variant, "engine": engine, "integrator": integrator,
            "params": params, "dt_pred": dt_pred, "omega_max": scene.max_frequency(),
            "fraction": 0.5 * (a + b) if ok_lo and not ok_hi else None, "resolution": 0.5 * (b - a),
            "lo_stable": ok_lo, "hi_unstable": not ok_hi, "why_lo": why_lo, "why_hi": why_hi,
            "steps_per_trial": steps, "iterations": iterations, "wall_s": time.perf_counter() - t0}


# --- the extremes ------------------------------------------------------------------------------------

#: tolerance of the "discrete-dt" reference: measured worst |error| 9.0e-7 over the native rows
#: (string N = 3..1000, EA/T0 = 1..1e6, A = 1e-5 L; chain N = 3, 193; both integrators), which is
#: the predicted nonlinear shift of the EA/T0 = 1e6 row; the others are below 3e-7
TOL_DISCRETE = 1e-5
#: Eq. 14-15 at dt = T_min/1000, 0.01 % overlap, effective damping mass: measured worst 3.6e-4
#: (e = 0.01 at beta = 30 deg: a heavily damped contact has a larger overlap floor, 2e-3 at 0.1 %
#: overlap, converging as overlap and dt shrink; the other rows are below 7.1e-5); NOTES.md: under 0.1 % at 0.1 % overlap for e = 0.9
TOL_IMPACT = 1e-3
#: the string at A = 0.3 L, dt = T_min/100, against the native run at T_min/1000: measured 3.8e-7
#: (symplectic Euler) and 1.1e-7 (velocity Verlet); the dt error is second order (T_min/10: -3.8e-5,
#: T_min/20: -9.3e-6, T_min/5: -2.1e-4)
TOL_CONVERGED = 1e-5
#: issue 2's acceptance bound on the secular energy drift of the undamped string
TOL_DRIFT = 1e-6

_IMPACT = {"damping_mass": "effective", "max_overlap": 1e-4, "dt_fraction": 1e-3}

#: the extremes: id, benchmark, params, reference kind, tolerance, and engines that skip it for cost
EXTREMES = [
    # string: N from 2 to 1000
    {"id": "string-N2", "what": "string N = 2 (no free particle)", "benchmark": "taut-string",
     "params": {"n_particles": 2}, "ref": "error"},
    {"id": "string-N3", "what": "string N = 3 (one free particle)", "benchmark": "taut-string",
     "params": {"n_particles": 3, "amplitude": 1e-4}, "ref": "discrete-dt"},
    {"id": "string-N1000", "what": "string N = 1000", "benchmark": "taut-string",
     "params": {"n_particles": 1000, "amplitude": 1e-4, "cycles": 3}, "ref": "discrete-dt",
     "skip": {"yade": "about 1e5 steps of 1000 spheres (minutes in YADE)"}},
    # string: EA/T0 from 1 to 1e6 (T0 = 10 N)
    {"id": "string-EA1", "what": "string EA/T0 = 1", "benchmark": "taut-string",
     "params": {"axial_stiffness": 10.0, "amplitude": 1e-4}, "ref": "discrete-dt"},
    {"id": "string-EA1e6", "what": "string EA/T0 = 1e6", "benchmark": "taut-string",
     "params": {"axial_stiffness": 1e7, "amplitude": 1e-6, "cycles": 5}, "ref": "discrete-dt"},
    # string: amplitude from 1e-5 L to 0.3 L
    {"id": "string-A1e-5", "what": "string A = 1e-5 L", "benchmark": "taut-string",
     "params": {"amplitude": 1e-5}, "ref": "discrete-dt"},
    {"id": "string-A0.3", "what": "string A = 0.3 L", "benchmark": "taut-string",
     "params": {"amplitude": 0.3, "dt_fraction": 0.01}, "ref": "converged"},
    # hanging chain: N from 2 to 193
    {"id": "chain-N2", "what": "hanging chain N = 2", "benchmark": "hanging-chain",
     "params": {"n_particles": 2}, "ref": "error"},
    {"id": "chain-N3", "what": "hanging chain N = 3", "benchmark": "hanging-chain",
     "params": {"n_particles": 3}, "ref": "discrete-dt"},
    {"id": "chain-N193", "what": "hanging chain N = 193", "benchmark": "hanging-chain",
     "params": {"n_particles": 193, "cycles": 3}, "ref": "discrete-dt",
     "skip": {"yade": "about 2e5 steps of 193 spheres (minutes in YADE)"}},
    # rigid impact: restitution 0.01 to 1, beta = 0 and near 90 deg
    {"id": "impact-e0.01", "what": "rigid impact e = 0.01, beta = 30 deg", "benchmark": "rigid-impact",
     "params": {**_IMPACT, "restitution": 0.01, "angle_deg": 30.0}, "ref": "eq14-15"},
    {"id": "impact-e1", "what": "rigid impact e = 1.0, beta = 30 deg", "benchmark": "rigid-impact",
     "params": {**_IMPACT, "restitution": 1.0, "angle_deg": 30.0}, "ref": "eq14-15"},
    {"id": "impact-beta0", "what": "rigid impact beta = 0", "benchmark": "rigid-impact",
     "params": {**_IMPACT, "angle_deg": 0.0}, "ref": "eq14-15"},
    {"id": "impact-beta89.5", "what": "rigid impact beta = 89.5 deg", "benchmark": "rigid-impact",
     "params": {**_IMPACT, "angle_deg": 89.5}, "ref": "eq14-15"},
    {"id": "impact-beta89.9", "what": "rigid impact beta = 89.9 deg, 1 % overlap (two spheres touch at once)",
     "benchmark": "rigid-impact", "params": {**_IMPACT, "max_overlap": 0.01, "angle_deg": 89.9},
     "ref": "error"},
    {"id": "impact-beta89.9-small-overlap", "what": "rigid impact beta = 89.9 deg, 0.01 % overlap",
     "benchmark": "rigid-impact", "params": {**_IMPACT, "angle_deg": 89.9},
     "ref": "eq14-15"},
    # 1e7 steps of the undamped string
    {"id": "string-1e7-steps", "what": "undamped string, 1e7 steps (energy drift)", "benchmark": "taut-string",
     "params": {"n_particles": 13, "amplitude": 0.03, "dt_fraction": 0.1}, "ref": "energy", "steps": 10**7,
     "steps_by_engine": {"yade": 10**6}},
]

QUICK_EXTREMES = ("string-N2", "string-N3", "string-A1e-5", "chain-N3", "impact-beta0", "impact-beta89.9")


def _rel(measured, reference, scale=None):
    return (measured - reference) / abs(scale if scale is not None else reference)


def _first_line(exc) -> str:
    s = str(exc).splitlines()
    return s[0][:400] if s else type(exc).__name__


def _converged_reference(spec) -> float:
    from .benchmarks import get_benchmark, run_case

    p = get_benchmark(spec["benchmark"]).resolve(spec["params"])
    c = run_case(spec["benchmark"], engine="native", integrator="symplectic-euler",
                 **{**spec["params"], "dt_fraction": p["dt_fraction"] / 10})
    # (the reference of the dt/10 run is computed once per process)
    return c["measured"]["period"]


def _long_run(spec, engine, integrator, steps):
    p, scene = build(spec["benchmark"], spec["params"])
    dt = scene.resolve_dt(dt_fraction=p["dt_fraction"])
    r = _engine(engine).run(scene, dt=dt, steps=steps, integrator=integrator, record_every=steps // 1000)
    e = energy(scene, r)
    t = np.asarray(r.t, float)
    trend = float(np.polyfit(t, e, 1)[0] * t[-1] / e[0]) if np.all(np.isfinite(e)) else math.nan
    osc = float(np.ptp(e) / e[0]) if np.all(np.isfinite(e)) else math.nan
    return {"dt": dt, "steps": int(r.steps), "loop_s": r.loop_s, "wall_s": r.wall_s, "measured": trend,
            "reference": 0.0, "error": trend, "energy_oscillation": osc, "us_per_step": r.us_per_step}


def run_extreme(spec: dict, variant: str) -> dict:
    """Run one extreme in one engine variant and classify its outcome (never raises)."""
    from .benchmarks import run_case

    engine, integrator = VARIANTS[variant]
    row = {"id": spec["id"], "what": spec["what"], "benchmark": spec["benchmark"], "variant": variant,
           "engine": engine, "integrator": integrator, "params": spec["params"], "ref": spec["ref"],
           "outcome": "", "measured": None, "reference": None, "error": None, "tolerance": None,
           "rel_error_paper": None, "dt": None, "steps": None, "loop_s": None, "message": "", "note": ""}
    if variant in spec.get("skip", {}) or engine in spec.get("skip", {}):
        row.update(outcome="not run", note=f"skipped for cost: {spec['skip'].get(variant) or spec['skip'][engine]}")
        return row
    t0 = time.perf_counter()
    try:
        if spec["ref"] == "energy":
            steps = spec.get("steps_by_engine", {}).get(engine, spec["steps"])
            out = _long_run(spec, engine, integrator, steps)
            row.update({k: out[k] for k in ("dt", "steps", "loop_s", "measured", "reference", "error")})
            row["tolerance"] = TOL_DRIFT
            row["note"] = (f"secular energy drift over {steps:.0e} steps (linear trend / E0); the bounded "
                           f"oscillation is {out['energy_oscillation']:.2g} of E0; {out['us_per_step']:.3g} us/step")
            ok = math.isfinite(out["error"]) and abs(out["error"]) <= TOL_DRIFT
            row["outcome"] = "correct" if ok else "wrong"
            return row
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            case = run_case(spec["benchmark"], engine=engine, integrator=integrator, **spec["params"])
        warned = "; ".join(sorted({str(w.message).splitlines()[0] for w in caught}))
    except ParameterError as exc:
        row.update(outcome="clear error", message=_first_line(exc))
        return _expect(row, spec)
    except InstabilityError as exc:
        row.update(outcome="clear error", message=_first_line(exc))
        return _expect(row, spec)
    except (EngineError, OutputError) as exc:
        row.update(outcome="engine error", message=_first_line(exc))
        return _expect(row, spec)
    except FiberdemError as exc:
        row.update(outcome="clear error", message=_first_line(exc))
        return _expect(row, spec)
    except Exception as exc:  # noqa: BLE001 - a bug: recorded as a crash, with its traceback
        row.update(outcome="crash", message=f"{type(exc).__name__}: {_first_line(exc)}",
                   note=traceback.format_exc()[-600:])
        return row
    finally:
        row["wall_s"] = time.perf_counter() - t0
    row.update(dt=case["dt"], steps=case["steps"], loop_s=case["loop_s"])
    q = next(iter(case["measured"]))
    row["rel_error_paper"] = case["rel_error"][q]
    values = list(case["measured"].values()) + list(case["rel_error"].values())
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        row.update(outcome="wrong", message=f"non-finite result without an error: {case['measured']}")
        return row
    if spec["ref"] == "discrete-dt":
        ref = leapfrog_period(case["reference_discrete"]["period"], case["dt"])
        err = _rel(case["measured"]["period"], ref)
        tol = TOL_DISCRETE
        row["note"] = "exact discrete period with the leapfrog's dt shift, pi dt / asin(pi dt / T)"
        row.update(measured=case["measured"]["period"], reference=ref)
    elif spec["ref"] == "converged":
        ref = _converged_reference(spec)
        err = _rel(case["measured"]["period"], ref)
        tol = TOL_CONVERGED
        row["note"] = (f"native symplectic Euler at dt/10; Eq. 17 (Duffing) is off by "
                       f"{100 * case['rel_error']['period']:+.2g} % here: the Kirchhoff reduction, not the engine")
        row.update(measured=case["measured"]["period"], reference=ref)
    elif spec["ref"] == "eq14-15":
        errs = case["rel_error"]
        q = max(errs, key=lambda k: abs(errs[k]))
        err = errs[q]
        tol = TOL_IMPACT
        row["note"] = f"Eq. 14-15; worst of V+ (rel. to |V-|) and omega+: {q}"
        if case["params"].get("tensile") == "cutoff" or (case["params"].get("tensile") is None
                                                          and getattr(_engine(engine), "default_tensile", "") == "cutoff"):
            row["note"] += ("; contact law tensile = cutoff (the engine's): Eq. 6's restitution is exact only "
                            "with the tensile tail of Eq. 2, so this is the law's difference, not a step error")
        row.update(measured=case["measured"][q], reference=case["reference"][q])
    else:  # "error" expected but the case ran
        row.update(outcome="wrong", message=f"ran without the expected error: {case['measured']}")
        return row
    row.update(error=err, tolerance=tol, outcome="correct" if abs(err) <= tol else "wrong")
    if warned:
        row["note"] = f"{row['note']}; the engine warned: {warned}"
    return row


def _expect(row, spec):
    """An error where a result was expected is still a clear error, but say so."""
    if spec["ref"] != "error" and row["outcome"] == "clear error":
        row["note"] = "a result was expected here (" + spec["ref"] + " reference)"
    return row


# --- the stability map -------------------------------------------------------------------------------

MAP_FRACTIONS = (0.5, 0.9, 0.98, 1.02, 1.1, 1.5)
MAP_RATIOS = (1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6)
#: EA/T0 of the bisection per variant (the map's boundary); external engines get fewer
BISECT_RATIOS = {"native": MAP_RATIOS, "native-vv": MAP_RATIOS, "liggghts": (1.0, 20.0, 1e3, 1e6),
                 "yade": (20.0,)}
STRING = {"n_particles": 25, "amplitude": 0.01}
CHAIN = {"n_particles": 25}


def map_point(variant: str, ratio: float, fraction: float, steps: int = 5000) -> dict:
    engine, integrator = VARIANTS[variant]
    params = {**STRING, "axial_stiffness": 10.0 * ratio}
    p, scene = build("taut-string", params)
    ok, why = trial(engine, integrator, scene, fraction * scene.stable_dt(), steps)
    return {"variant": variant, "engine": engine, "integrator": integrator, "ratio": ratio,
            "fraction": fraction, "stable": ok, "why": why, "steps": steps}


# --- items, raw files and tables ---------------------------------------------------------------------


def items(variants, quick: bool = False) -> list[dict]:
    """Every unit of work: ``{"kind", "key", ...}`` (kind: extreme, stable, map)."""
    out = []
    ext = [e for e in EXTREMES if not quick or e["id"] in QUICK_EXTREMES]
    for v in variants:
        for e in ext:
            out.append({"kind": "extreme", "variant": v, "key": e["id"]})
        ratios = BISECT_RATIOS[v] if not quick else (20.0,)
        for r in ratios:
            out.append({"kind": "stable", "variant": v, "key": f"taut-string-EA{r:g}", "benchmark": "taut-string",
                        "params": {**STRING, "axial_stiffness": 10.0 * r}})
        if not quick:
            out.append({"kind": "stable", "variant": v, "key": "hanging-chain", "benchmark": "hanging-chain",
                        "params": dict(CHAIN)})
        if v in ("native", "native-vv") and not quick:
            for r in MAP_RATIOS:
                for f in MAP_FRACTIONS:
                    out.append({"kind": "map", "variant": v, "key": f"EA{r:g}-f{f:g}", "ratio": r, "fraction": f})
        elif v in ("liggghts", "yade") and not quick:
            for r in ((1.0, 1e6) if v == "liggghts" else ()):
                for f in (0.98, 1.02):
                    out.append({"kind": "map", "variant": v, "key": f"EA{r:g}-f{f:g}", "ratio": r, "fraction": f})
    return out


def _item_file(item, quick):
    tag = hashlib.sha1(json.dumps(item, sort_keys=True).encode()).hexdigest()[:8]
    return paths.study_root(quick) / "raw" / "stability" / item["variant"] / item["kind"] / f"{item['key']}__{tag}.json"


def run_item(item: dict) -> dict:
    """Compute one item (never raises for a physical or engine failure; a bug is recorded)."""
    t0 = time.perf_counter()
    try:
        if item["kind"] == "extreme":
            spec = next(e for e in EXTREMES if e["id"] == item["key"])
            rec = run_extreme(spec, item["variant"])
        elif item["kind"] == "stable":
            yade = VARIANTS[item["variant"]][0] == "yade"
            rec = stable_fraction(item["benchmark"], item["params"], item["variant"],
                                  lo=0.9 if yade else 0.8, hi=1.1 if yade else 1.2,
                                  iterations=5 if yade else 12, steps=2000 if yade else 5000)
        else:
            rec = map_point(item["variant"], item["ratio"], item["fraction"])
        rec["status"] = "ok"
    except Exception as exc:  # noqa: BLE001
        rec = {"status": "error", "message": f"{type(exc).__name__}: {_first_line(exc)}",
               "traceback": traceback.format_exc()}
    rec.update(item=item, elapsed_s=time.perf_counter() - t0)
    return rec


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def run_all(variants, quick: bool = False, jobs: int = 1, stream=None) -> list[dict]:
    """Run every item without a file yet (``jobs`` worker processes); return every record."""
    from .study.runner import make_executor, read_record, write_atomic

    stream = stream or sys.stderr
    todo, records = [], []
    all_items = items(variants, quick)
    for it in all_items:
        rec = read_record(_item_file(it, quick))
        if rec is not None and rec.get("status") == "ok":
            records.append(rec)
        else:
            todo.append(it)
    print(f"[stability{' quick' if quick else ''}] {len(todo)} of {len(all_items)} items to run "
          f"({', '.join(variants)})", file=stream, flush=True)
    if todo:
        ex = make_executor("local", min(jobs, len(todo)))
        t0 = time.perf_counter()
        try:
            for k, (it, rec) in enumerate(ex.map_unordered(run_item, todo), 1):
                rec = _jsonable(rec)
                write_atomic(_item_file(it, quick), rec)
                records.append(rec)
                if rec["status"] != "ok":
                    print(f"[stability] {it['variant']} {it['kind']} {it['key']}: {rec['message']}", file=stream)
                if k % 20 == 0 or k == len(todo):
                    print(f"[stability] {k}/{len(todo)} done, {time.perf_counter() - t0:.0f} s", file=stream,
                          flush=True)
        finally:
            ex.close()
    return records


EXTREME_COLUMNS = ["id", "what", "benchmark", "variant", "engine", "integrator", "outcome", "ref", "measured",
                   "reference", "error", "tolerance", "rel_error_paper", "dt", "steps", "loop_s", "message",
                   "note", "params"]
STABLE_COLUMNS = ["benchmark", "axial_stiffness_ratio", "variant", "engine", "integrator", "fraction",
                  "resolution", "agrees_within_5pct", "dt_pred", "omega_max", "steps_per_trial", "iterations",
                  "lo_stable", "hi_unstable", "note"]
MAP_COLUMNS = ["variant", "engine", "integrator", "ratio", "fraction", "stable", "why", "steps"]


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return v


def tables(records: list[dict], variants, quick: bool = False) -> dict:
    """Write tables/stability.csv, stable_dt.csv, stability_map.csv; return the DataFrames."""
    import pandas as pd

    ok = [r for r in records if r.get("status") == "ok"]
    order = {v: k for k, v in enumerate(VARIANTS)}
    ext_order = {e["id"]: k for k, e in enumerate(EXTREMES)}
    ext = sorted((r for r in ok if r["item"]["kind"] == "extreme" and r["variant"] in variants),
                 key=lambda r: (ext_order[r["id"]], order[r["variant"]]))
    stab = []
    for r in sorted((r for r in ok if r["item"]["kind"] == "stable" and r["variant"] in variants),
                    key=lambda r: (r["benchmark"], r["params"].get("axial_stiffness", 0), order[r["variant"]])):
        f = r["fraction"]
        ratio = r["params"]["axial_stiffness"] / 10.0 if r["benchmark"] == "taut-string" else ""
        note = "" if f is not None else (f"bracket failed: lo stable {r['lo_stable']} ({r['why_lo']}), "
                                          f"hi unstable {r['hi_unstable']} ({r['why_hi']})")
        stab.append({**r, "axial_stiffness_ratio": ratio,
                     "agrees_within_5pct": "" if f is None else bool(abs(f - 1) <= 0.05), "note": note})
    mp = sorted((r for r in ok if r["item"]["kind"] == "map" and r["variant"] in variants),
                key=lambda r: (order[r["variant"]], r["ratio"], r["fraction"]))
    out = {}
    for name, rows, cols in (("stability", ext, EXTREME_COLUMNS), ("stable_dt", stab, STABLE_COLUMNS),
                             ("stability_map", mp, MAP_COLUMNS)):
        df = pd.DataFrame([{c: _cell(r.get(c)) for c in cols} for r in rows], columns=cols)
        path = paths.table(name, quick)
        path.parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(path, index=False)
        out[name] = df
    return out


def figure(quick: bool = False):
    """figures/stability_map.png: stable (o) and unstable (x) runs over dt / dt_pred x EA/T0, with the
    bisected largest stable fraction per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    mp = pd.read_csv(paths.table("stability_map", quick))
    st = pd.read_csv(paths.table("stable_dt", quick))
    st = st[st["benchmark"] == "taut-string"]
    color = {"native": "C0", "native-vv": "C1", "liggghts": "C3", "yade": "C2"}
    offset = {"native": 0.94, "native-vv": 1.0, "liggghts": 1.06, "yade": 1.12}
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for v, g in mp.groupby("variant"):
        s = g[g["stable"].astype(str) == "True"]
        u = g[g["stable"].astype(str) != "True"]
        ax.scatter(s["ratio"] * offset.get(v, 1), s["fraction"], marker="o", facecolor="none",
                   edgecolor=color.get(v, "k"), s=30)
        ax.scatter(u["ratio"] * offset.get(v, 1), u["fraction"], marker="x", color=color.get(v, "k"), s=30)
    for v, g in st.groupby("variant"):
        g = g.dropna(subset=["fraction"]).sort_values("axial_stiffness_ratio")
        ax.plot(g["axial_stiffness_ratio"].astype(float) * offset.get(v, 1), g["fraction"], "-", marker="_",
                ms=12, color=color.get(v, "k"), label=f"{v}: largest stable dt (bisection)")
    ax.axhline(1.0, color="0.3", ls="--", lw=1, label="predicted limit, omega_max dt = 2")
    ax.set_xscale("log")
    ax.set_xlabel("stiffness ratio EA / T0 (taut string, N = 25, A = 0.01 L)")
    ax.set_ylabel("dt / predicted limit 2/omega_max")
    ax.set_title("Stability map: o stable, x unstable (5000 steps each)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    path = paths.figure("stability_map", quick)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def available_variants(requested=None) -> tuple[list[str], dict]:
    """The variants whose engine is available (among ``requested`` engine names), and why not."""
    missing, out = {}, []
    for v, (engine, _) in VARIANTS.items():
        if requested is not None and engine not in requested:
            continue
        ok, why = engine_available(engine)
        if ok:
            out.append(v)
        else:
            missing[engine] = why
    return out, missing


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fiberdem.stability", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the QUICK=1 subset")
    ap.add_argument("--engines", default="native,liggghts,yade", help="comma-separated engine names")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    variants, missing = available_variants(args.engines.split(","))
    for engine, why in missing.items():
        print(f"[stability] {engine}: not run, {why}", file=sys.stderr)
    records = run_all(variants, args.quick, args.jobs)
    errors = [r for r in records if r.get("status") != "ok"]
    tables(records, variants, args.quick)
    figure(args.quick)
    print(f"[stability] tables and figure written under {paths.study_root(args.quick)}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
