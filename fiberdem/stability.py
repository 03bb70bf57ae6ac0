"""Numerical stability at the extremes: the largest stable dt, a stability map and the table of
extremes, per engine variant.

**Engine variants** (:func:`variants`): every engine of :mod:`fiberdem.engines` with each
integrator it declares (``supported_integrators``); the engine's ``default_integrator`` is labelled
with the engine's name, another integrator ``<engine>-<initials>`` (``native-vv``: the native
engine's velocity Verlet), the labels of the tradeoff sweeps. A new engine is measured with no edit.

**What runs is data**: one file per benchmark, ``fiberdem/sweeps/stability/<benchmark>.toml``
(:func:`load`), a new benchmark declaring its own extremes there::

    benchmark = "taut-string"
    [[extremes]]                        # one table per extreme
    id = "string-N3"                    # unique over all files
    what = "string N = 3 (one free particle)"
    params = { n_particles = 3, amplitude = 1e-4 }   # the benchmark case
    ref = "discrete-dt"                 # a kind of reference (below)
    quick = true                        # in the QUICK=1 subset (default false)
    skip = { yade = "why" }             # variants or engines that skip it for cost (optional)
    steps = 10000000                    # ref = "energy": the run's steps (steps_by_engine: per engine)
    [stable]                            # largest stable dt: one bisection per grid point
    params = { n_particles = 25 }
    quick = false                       # not in QUICK=1 (default: in it, with [stable.quick.grid])
    bisect = { lo = 0.8, hi = 1.2, iterations = 12, steps = 5000 }   # the defaults
    [stable.grid]                       # lists of benchmark parameters (default: one point)
    [stable.quick.grid]                 # QUICK=1: these lists replace the ones of [stable.grid]
    [stable.variants.yade]              # per variant: the values of the grid it runs
    grid = { axial_stiffness = [200.0] }          # (and quick.grid, its QUICK=1 lists),
    bisect = { iterations = 5 }                   # its own bisection settings,
    skip = "why"                                  # or none at all
    [map]                               # stability map: one run per grid point; the same keys as
    steps = 5000                        # [stable], the grid axis `fraction` being dt / stable_dt

A variant without a table of its own runs the whole grid with the default settings.

**Largest stable dt** (:func:`stable_fraction`): bisection on ``f = dt / dt_pred`` with
``dt_pred = scene.stable_dt()`` (omega_max dt = 2 for the linearised chain), each trial a run of
``steps`` steps started with ``check_stability=False``. A trial is *unstable* when the engine stops
it (:class:`~fiberdem.errors.InstabilityError`, or :class:`~fiberdem.errors.EngineError` from an
external engine that loses its atoms), when a recorded state is non-finite, or when the mechanical
energy of the records (:meth:`fiberdem.scene.Scene.energy`, engine-independent) grows by more than
:data:`GROWTH` times its initial scale. Beyond the limit by a fraction delta the highest mode grows
by about exp(2 sqrt(2 delta)) per step, so ``steps`` = 5000 resolves delta down to about 1e-5.

**Extremes**: each a benchmark case at an extreme of one parameter, an expected kind of reference
and a tolerance whose origin is written beside it (:data:`TOLERANCE`). Outcomes
(:func:`run_extreme`):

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
- ``eq14-15``: the benchmark's own reference, the worst of its quantities (the rigid impact:
  Eq. 14-15 with the effective damping mass, exact restitution).
- ``converged``: the native engine (symplectic Euler) on the same case at a ten times smaller dt
  (where no closed form holds: the string at A = 0.3 L, where Eq. 17 itself is off by +9 %; the
  dt error of the period is second order there, so dt/10 is 100 times closer).
- ``energy``: the undamped string over 1e7 steps; the secular energy drift (the linear trend of the
  recorded energy over the run, relative to the initial energy) must stay below 1e-6.
- ``coulomb``: the exact relations of Coulomb's law a frictional benchmark states
  (``Benchmark.coulomb(case)``: the incline's acceleration against g (sin a - mu cos a), 0 or
  5/7 g sin a; the sliding impact's dv_t = mu dv_n and omega = 5 dv_t / (2 r) in gross sliding).
- ``error``: a clear error is the expected outcome.

A benchmark may also test a trial of the bisection or the map for a runaway that stays bounded
(``Benchmark.runaway(result, scene, p)``, a reason or ""; with it every step is recorded): the
incline's tangential spring beyond its limit chatters at Coulomb's limit, the energy bounded by the
slip, so there a trial is also unstable when the contact point slips more than ten times the
spring-block's creep.

Every item (a bisection, a map point, an extreme in one variant) runs through the study runner
(:func:`fiberdem.study.runner.run_specs`): one JSON file per item under
``<study root>/raw/stability/<benchmark>/<variant>/``, written atomically, never edited; an item
with a file of status ``ok`` is not run again. The tables ``tables/stability.csv`` (extremes),
``tables/stable_dt.csv`` and ``tables/stability_map.csv`` and the figure
``figures/stability_map.png`` are derived from those files. Command line::

    fiberdem stability [--quick] [--engines native,liggghts,yade] [--benchmarks incline] [--jobs 1]
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
import tomllib
import traceback
import warnings

import numpy as np

from . import paths
from .benchmarks import benchmark_names, get_benchmark, run_case
from .engines import ENGINES, get_engine
from .engines.base import KEEP_RUNS_ENV
from .errors import (
    EngineError, FiberdemError, InstabilityError, OutputError, ParameterError, UnknownNameError, engine_list)
from .run import make_plan, run
from .study.runner import engine_status, missing_line, read_record, run_specs
from .study.style import style
from .study.sweeps import grid_points, resolve

#: the sweep-data folder of this study, under fiberdem/sweeps/
SWEEP_DIR = "stability"

#: energy growth (times the initial energy scale) that counts as unstable; the native engine's own
#: threshold (fiberdem.engines.native.ENERGY_GROWTH)
GROWTH = 10.0

#: the bisection's settings where a stability file gives none
BISECT = {"lo": 0.8, "hi": 1.2, "iterations": 12, "steps": 5000}
#: steps of a map point where a stability file gives none
MAP_STEPS = 5000

OUTCOMES = ("correct", "clear error", "engine error", "wrong", "crash", "not run")


# --- engine variants ---------------------------------------------------------------------------------


def _engine(name):
    return get_engine(name)


def variant_label(engine: str, integrator: str, default: str) -> str:
    """``engine`` for its default integrator, else ``<engine>-<initials of the integrator>``
    (``velocity-verlet`` -> ``vv``)."""
    if integrator == default:
        return engine
    return f"{engine}-{''.join(w[0] for w in integrator.split('-') if w)}"


def variants(engines=None) -> dict:
    """``{label: (engine, integrator)}``: every engine (of ``engines``, default all) with each
    integrator it declares, in :data:`fiberdem.engines.ENGINES` order, the default integrator first.
    An engine whose module does not import is left out (the runner says why)."""
    out = {}
    for name in ENGINES:
        if engines is not None and name not in engines:
            continue
        try:
            eng = _engine(name)
        except ImportError:
            continue
        default = eng.default_integrator
        for integ in sorted(eng.supported_integrators, key=lambda i: i != default):
            out[variant_label(name, integ, default)] = (name, integ)
    return out


# --- physics helpers ---------------------------------------------------------------------------------


def leapfrog_period(period: float, dt: float) -> float:
    """Period (s) of a linear mode of exact ``period`` (s) as symplectic Euler and velocity Verlet
    integrate it with step ``dt`` (s): ``pi dt / asin(pi dt / period)`` (shorter than ``period`` by
    about (w dt)^2 / 24); ``nan`` beyond the stability limit w dt = 2."""
    s = math.pi * dt / period
    return math.pi * dt / math.asin(s) if s <= 1.0 else math.nan


def bounded(scene, result, growth: float = GROWTH) -> tuple[bool, str]:
    """Whether a run stayed finite with its energy (:meth:`~fiberdem.scene.Scene.energy` of the
    records) within ``growth`` times its scale. A beam scene whose engine reports no orientations
    is judged by its kinetic energy (translation and spin), which a stable run started from the
    mode's velocity keeps below the initial energy."""
    for name in ("x", "v"):
        a = np.asarray(getattr(result, name), float)
        if not np.all(np.isfinite(a)):
            return False, f"non-finite {name} in the records"
    with np.errstate(over="ignore", invalid="ignore"):  # a run beyond the limit may overflow: inf says it
        if scene.bending.beams.n and result.angle is None:
            sp = scene.spheres
            turns = ~sp.fixed | sp.pinned
            e = 0.5 * ((sp.mass[None, ~sp.fixed, None] * np.asarray(result.v)[:, ~sp.fixed] ** 2).sum((1, 2))
                       + (sp.inertia[None, turns] * np.asarray(result.w)[:, turns] ** 2).sum(1))
        else:
            e = scene.energy(result.x, result.v, result.w, result.angle)
    if not np.all(np.isfinite(e)):
        return False, "non-finite energy"
    scale = max(abs(e[0]), 1e-300)
    if scene.gravity is not None:
        sp = scene.spheres
        scale += float(sp.mass.sum()) * float(np.linalg.norm(scene.gravity)) * float(np.ptp(sp.position, axis=0).max())
    if e.max() - e[0] > growth * scale:
        return False, f"energy grew by {(e.max() - e[0]) / scale:.3g} times its scale"
    return True, ""


def build(benchmark: str, params: dict, engine: str | None = None):
    """(resolved params, scene) of a benchmark case; with ``engine``, resolved for it (its own
    choices filled in, such as the end of a contact it has: YADE's cutoff)."""
    bench = get_benchmark(benchmark)
    p = bench.resolve(params) if engine is None else resolve(bench, params, engine)
    return p, bench.build(p)


def trial(engine: str, integrator: str, scene, dt: float, steps: int, runaway=None) -> tuple[bool, str]:
    """One run of ``steps`` steps of ``dt`` started without the dt check: (stable, reason).
    ``runaway``: the benchmark's own test of a run that stays bounded but has left its contact law's
    regime (``Benchmark.runaway(result, scene, p)``, a reason or ""); with it every step is recorded."""
    eng = _engine(engine)
    every = 1 if runaway is not None else max(1, steps // 200)
    try:
        r = run(scene, eng, make_plan(scene, eng, dt=dt, steps=steps, record_every=every, integrator=integrator,
                                      check_stability=False))
    except InstabilityError as exc:
        return False, f"InstabilityError at step {exc.step}: {exc.reason}"
    except (EngineError, OutputError) as exc:
        _drop_run_dir(exc)
        return False, f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"
    ok, why = bounded(scene, r)
    if ok and runaway is not None:
        why = runaway(r)
        ok = not why
    return ok, why


def _drop_run_dir(exc) -> None:
    """Remove the run folder a failed trial kept (``exc.run_dir``): a trial beyond the stable dt fails
    by design, its reason is the table's, and its folder would fill ``results/`` (17 MB of the full
    study's 44 MB); ``$FIBERDEM_KEEP_RUNS=1`` keeps them."""
    import os
    import shutil

    run_dir = getattr(exc, "run_dir", None)
    if run_dir and os.environ.get(KEEP_RUNS_ENV, "").strip().lower() not in ("1", "yes", "true", "on"):
        shutil.rmtree(run_dir, ignore_errors=True)


def _runaway(benchmark: str, p: dict, scene):
    """The benchmark's ``runaway`` test bound to this case, or None when it has none."""
    test = getattr(get_benchmark(benchmark), "runaway", None)
    return None if test is None else (lambda result: test(result, scene, p))


def _variant(variant: str) -> tuple[str, str]:
    table = variants()
    if variant not in table:
        raise UnknownNameError("engine variant", variant, table)
    return table[variant]


def stable_fraction(benchmark: str, params: dict, variant: str, lo: float = BISECT["lo"],
                    hi: float = BISECT["hi"], iterations: int = BISECT["iterations"],
                    steps: int = BISECT["steps"]) -> dict:
    """Bisection for the largest stable dt as a fraction of ``scene.stable_dt()``: see the module
    docstring. Returns a JSON-ready dict (``fraction`` is the midpoint of the final bracket,
    ``resolution`` its half-width; ``lo_stable`` / ``hi_unstable`` False when the bracket failed)."""
    engine, integrator = _variant(variant)
    p, scene = build(benchmark, params, engine)
    dt_pred = scene.stable_dt()
    t0 = time.perf_counter()
    test = _runaway(benchmark, p, scene)
    ok_lo, why_lo = trial(engine, integrator, scene, lo * dt_pred, steps, test)
    ok_hi, why_hi = trial(engine, integrator, scene, hi * dt_pred, steps, test)
    a, b = lo, hi
    if ok_lo and not ok_hi:
        for _ in range(iterations):
            mid = 0.5 * (a + b)
            ok, _why = trial(engine, integrator, scene, mid * dt_pred, steps, test)
            a, b = (mid, b) if ok else (a, mid)
    return {"benchmark": benchmark, "variant": variant, "engine": engine, "integrator": integrator,
            "params": params, "dt_pred": dt_pred, "omega_max": scene.max_frequency(),
            "fraction": 0.5 * (a + b) if ok_lo and not ok_hi else None, "resolution": 0.5 * (b - a),
            "lo_stable": ok_lo, "hi_unstable": not ok_hi, "why_lo": why_lo, "why_hi": why_hi,
            "steps_per_trial": steps, "iterations": iterations, "wall_s": time.perf_counter() - t0}


def stiffness_ratio(benchmark: str, params: dict):
    """EA/T0 of a case that sets ``axial_stiffness`` and whose benchmark has a ``tension`` (the
    taut string's stiffness ratio, the map's axis); ``""`` otherwise."""
    if "axial_stiffness" not in params:
        return ""

    p = get_benchmark(benchmark).resolve(params)
    return p["axial_stiffness"] / p["tension"] if p.get("tension") else ""


def map_point(benchmark: str, params: dict, variant: str, fraction: float, steps: int = MAP_STEPS) -> dict:
    """One run at ``dt = fraction * scene.stable_dt()``: stable or not (and why)."""
    engine, integrator = _variant(variant)
    p, scene = build(benchmark, params, engine)
    ok, why = trial(engine, integrator, scene, fraction * scene.stable_dt(), steps, _runaway(benchmark, p, scene))
    return {"benchmark": benchmark, "variant": variant, "engine": engine, "integrator": integrator,
            "params": params, "ratio": stiffness_ratio(benchmark, params), "fraction": fraction,
            "stable": ok, "why": why, "steps": steps}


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
#: the acceptance bound of the conservation tests on the secular energy drift of the undamped string
TOL_DRIFT = 1e-6
#: Coulomb's law's exact relations (a benchmark's ``coulomb(case)``): the incline's rolling sphere
#: within 1e-4 of 5/7 g sin a (its undamped tangential spring rings: 1.75e-5 measured at T_min/10;
#: sliding and sticking are round-off), the sliding impact's dv_t within 1e-4 of mu dv_n (measured
#: 1e-15 at T_min/100) and omega = 5 dv_t / (2 r) (2e-15)
TOL_COULOMB = 1e-4

#: the tolerance of each kind of reference ("error": a clear error is expected, no tolerance)
TOLERANCE = {"discrete-dt": TOL_DISCRETE, "eq14-15": TOL_IMPACT, "converged": TOL_CONVERGED,
             "energy": TOL_DRIFT, "coulomb": TOL_COULOMB, "error": None}

_FILE_KEYS = {"benchmark", "extremes", "stable", "map"}
_EXTREME_KEYS = {"id", "what", "params", "ref", "quick", "skip", "steps", "steps_by_engine"}
_BLOCK_KEYS = {"params", "grid", "quick", "variants", "bisect", "steps"}
_BLOCK_VARIANT_KEYS = {"grid", "quick", "bisect", "skip"}


def stability_names() -> list[str]:
    """The benchmarks with a stability file, in the benchmarks' listing order."""
    present = {p.stem for p in (paths.SWEEPS / SWEEP_DIR).glob("*.toml")}
    listed = [b for b in benchmark_names() if b in present]
    return listed + sorted(present - set(listed))


def _check_keys(where: str, table: dict, allowed) -> None:
    unknown = set(table) - set(allowed)
    if unknown:
        raise UnknownNameError(f"key of {where}", sorted(unknown)[0], sorted(allowed))


def _block(path, name: str, data: dict) -> dict | None:
    """A [stable] or [map] table, checked: ``{"params", "grid", "quick_grid", "in_quick", "variants",
    "bisect", "steps"}``."""
    if name not in data:
        return None
    body = data[name]
    _check_keys(f"[{name}] in {path}", body, _BLOCK_KEYS)
    grid = dict(body.get("grid", {}))
    quick = body.get("quick", {})
    in_quick = quick is not False
    quick_grid = dict(quick.get("grid", {})) if isinstance(quick, dict) else {}
    out_vars = {}
    for label, vb in body.get("variants", {}).items():
        _check_keys(f"[{name}.variants.{label}] in {path}", vb, _BLOCK_VARIANT_KEYS)
        out_vars[label] = {"grid": dict(vb.get("grid", {})), "quick_grid": dict(vb.get("quick", {}).get("grid", {})),
                           "bisect": dict(vb.get("bisect", {})), "skip": vb.get("skip", "")}
    for where, keys in [(f"{name}.quick.grid", quick_grid)] + [
            (f"{name}.variants.{k}.{g}", v[g2]) for k, v in out_vars.items() for g, g2 in
            (("grid", "grid"), ("quick.grid", "quick_grid"))]:
        for key in keys:
            if key not in grid:
                raise ParameterError(f"{where}.{key}", keys[key], f"a key of [{name}.grid] ({', '.join(grid)})",
                                     f"in {path}")
    for label, v in [("", {"bisect": body.get("bisect", {})})] + list(out_vars.items()):
        _check_keys(f"bisect of [{name}{'.variants.' + label if label else ''}] in {path}", v["bisect"], BISECT)
    return {"params": dict(body.get("params", {})), "grid": grid, "quick_grid": quick_grid, "in_quick": in_quick,
            "variants": out_vars, "bisect": {**BISECT, **body.get("bisect", {})},
            "steps": int(body.get("steps", MAP_STEPS))}


def load(benchmark: str) -> dict:
    """The stability file ``fiberdem/sweeps/stability/<benchmark>.toml``, checked:
    ``{"benchmark", "extremes": [...], "stable": block or None, "map": block or None}``."""
    path = paths.sweep_file(f"{SWEEP_DIR}/{benchmark}")
    if not path.exists():
        raise UnknownNameError("stability file", benchmark, stability_names())
    with open(path, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError("stability file", str(path), "valid TOML", str(exc)) from None
        except RecursionError:
            raise ParameterError("stability file", str(path), "valid TOML",
                                 "nested too deeply to read (beyond Python's recursion limit)") from None
        except ValueError:  # an integer of more than 4300 digits
            raise ParameterError("stability file", str(path), "valid TOML",
                                 "an integer of more than 4300 digits") from None
    _check_keys(f"stability file {path}", data, _FILE_KEYS)
    if data.get("benchmark") != benchmark:
        raise ParameterError("benchmark", data.get("benchmark"), f"{benchmark!r} (the file's name)", f"in {path}")
    get_benchmark(benchmark)
    extremes = []
    for e in data.get("extremes", []):
        _check_keys(f"an [[extremes]] table in {path}", e, _EXTREME_KEYS)
        for key in ("id", "what", "ref"):
            if key not in e:
                raise ParameterError(f"extremes.{key}", None, "a value", f"in {path} ({e.get('id', e)})")
        if e["ref"] not in TOLERANCE:
            raise UnknownNameError(f"reference of extreme {e['id']} in {path}", e["ref"], TOLERANCE)
        if e["ref"] == "energy" and "steps" not in e:
            raise ParameterError(f"extremes.steps of {e['id']}", None, "an integer (ref = 'energy')", f"in {path}")
        extremes.append({**e, "benchmark": benchmark, "params": dict(e.get("params", {}))})
    return {"benchmark": benchmark, "extremes": extremes, "stable": _block(path, "stable", data),
            "map": _block(path, "map", data)}


def extremes() -> list[dict]:
    """Every extreme of every stability file, in file order; ids are unique."""
    out, seen = [], {}
    for b in stability_names():
        for e in load(b)["extremes"]:
            if e["id"] in seen:
                raise ParameterError("extremes.id", e["id"], "an id no other extreme has",
                                     f"in {paths.sweep_file(f'{SWEEP_DIR}/{b}')} and {seen[e['id']]}")
            seen[e["id"]] = b
            out.append(e)
    return out


def block_points(block: dict, variant: str, quick: bool = False) -> list[dict]:
    """The grid points of a [stable] or [map] block that ``variant`` runs (none: skipped, or not in
    QUICK mode)."""
    if quick and not block["in_quick"]:
        return []
    var = block["variants"].get(variant, {"grid": {}, "quick_grid": {}, "skip": ""})
    if var["skip"]:
        return []
    grid = {**block["grid"], **(block["quick_grid"] if quick else {})}
    limits = {**var["grid"], **(var["quick_grid"] if quick else {})}
    return [pt for pt in grid_points(grid) if all(pt[k] in vals for k, vals in limits.items())]


def bisect_settings(block: dict, variant: str) -> dict:
    return {**block["bisect"], **block["variants"].get(variant, {}).get("bisect", {})}


def _rel(measured, reference, scale=None):
    return (measured - reference) / abs(scale if scale is not None else reference)


def _first_line(exc) -> str:
    s = str(exc).splitlines()
    return s[0][:400] if s else type(exc).__name__


def _converged_reference(spec) -> float:
    p = get_benchmark(spec["benchmark"]).resolve(spec["params"])
    c = run_case(spec["benchmark"], engine="native", integrator="symplectic-euler",
                 **{**spec["params"], "dt_fraction": p["dt_fraction"] / 10})
    # (the reference of the dt/10 run is computed once per process)
    return c["measured"]["period"]


def _long_run(spec, engine, integrator, steps):
    p, scene = build(spec["benchmark"], spec["params"])
    dt = scene.resolve_dt(dt_fraction=p["dt_fraction"])
    eng = _engine(engine)
    r = run(scene, eng, make_plan(scene, eng, dt=dt, steps=steps, record_every=steps // 1000, integrator=integrator))
    e = scene.energy(r.x, r.v, r.w, r.angle)
    t = np.asarray(r.t, float)
    trend = float(np.polyfit(t, e, 1)[0] * t[-1] / e[0]) if np.all(np.isfinite(e)) else math.nan
    osc = float(np.ptp(e) / e[0]) if np.all(np.isfinite(e)) else math.nan
    return {"dt": dt, "steps": int(r.steps), "loop_s": r.loop_s, "wall_s": r.wall_s, "measured": trend,
            "reference": 0.0, "error": trend, "energy_oscillation": osc, "us_per_step": r.us_per_step}


def run_extreme(spec: dict, variant: str) -> dict:
    """Run one extreme in one engine variant and classify its outcome (never raises)."""
    engine, integrator = _variant(variant)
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
            row["tolerance"] = TOLERANCE["energy"]
            row["note"] = (f"secular energy drift over {steps:.0e} steps (linear trend / E0); the bounded "
                           f"oscillation is {out['energy_oscillation']:.2g} of E0; {out['us_per_step']:.3g} us/step")
            ok = math.isfinite(out["error"]) and abs(out["error"]) <= TOLERANCE["energy"]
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
        tol = TOLERANCE["discrete-dt"]
        row["note"] = "exact discrete period with the leapfrog's dt shift, pi dt / asin(pi dt / T)"
        row.update(measured=case["measured"]["period"], reference=ref)
    elif spec["ref"] == "converged":
        ref = _converged_reference(spec)
        err = _rel(case["measured"]["period"], ref)
        tol = TOLERANCE["converged"]
        row["note"] = (f"native symplectic Euler at dt/10; Eq. 17 (Duffing) is off by "
                       f"{100 * case['rel_error']['period']:+.2g} % here: the Kirchhoff reduction, not the engine")
        row.update(measured=case["measured"]["period"], reference=ref)
    elif spec["ref"] == "eq14-15":
        errs = case["rel_error"]
        q = max(errs, key=lambda k: abs(errs[k]))
        err = errs[q]
        tol = TOLERANCE["eq14-15"]
        row["note"] = f"Eq. 14-15; worst of V+ (rel. to |V-|) and omega+: {q}"
        if case["params"].get("tensile") == "cutoff" or (case["params"].get("tensile") is None
                                                          and getattr(_engine(engine), "default_tensile", "") == "cutoff"):
            row["note"] += ("; contact law tensile = cutoff (the engine's): Eq. 6's restitution is exact only "
                            "with the tensile tail of Eq. 2, so this is the law's difference, not a step error")
        row.update(measured=case["measured"][q], reference=case["reference"][q])
    elif spec["ref"] == "coulomb":
        rel = get_benchmark(spec["benchmark"]).coulomb(case)
        q = max(rel, key=lambda k: abs(rel[k][2]))
        measured, ref, err = rel[q]
        tol = TOLERANCE["coulomb"]
        row["note"] = f"Coulomb's law (Eq. 8), the worst of its exact relations here ({', '.join(rel)}): {q}"
        row.update(measured=measured, reference=ref)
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



# --- items, raw files and tables ---------------------------------------------------------------------


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _item(kind: str, benchmark: str, variant: str, key: str, **body) -> dict:
    """A runner spec: ``sweep`` and ``variant`` name the folder, ``case_id`` the file (readable
    key plus a hash of everything the item's result depends on)."""
    engine, integrator = _variant(variant)
    spec = {"kind": kind, "benchmark": benchmark, "variant": variant, "engine": engine, "integrator": integrator,
            **body}
    tag = hashlib.sha1(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:8]
    return {"sweep": f"{SWEEP_DIR}/{benchmark}", "case_id": f"{kind}-{key}__{tag}", **spec}


def items(variant_labels, quick: bool = False, benchmarks=None) -> list[dict]:
    """Every unit of work of these variants (of the ``benchmarks`` named, default all), as runner specs
    (kind: extreme, stable, map)."""
    out = []
    for b in stability_names():
        if benchmarks is not None and b not in benchmarks:
            continue
        data = load(b)
        for v in variant_labels:
            for e in data["extremes"]:
                if not quick or e.get("quick", False):
                    out.append(_item("extreme", b, v, e["id"], extreme=e))
            if data["stable"] is not None:
                for pt in block_points(data["stable"], v, quick):
                    key = "__".join(f"{k}-{_fmt(x)}" for k, x in pt.items()) or "default"
                    out.append(_item("stable", b, v, key, point=pt, params={**data["stable"]["params"], **pt},
                                     bisect=bisect_settings(data["stable"], v)))
            if data["map"] is not None:
                for pt in block_points(data["map"], v, quick):
                    pt = dict(pt)
                    fraction = pt.pop("fraction")
                    key = "__".join(f"{k}-{_fmt(x)}" for k, x in pt.items()) + f"__f-{fraction:g}"
                    out.append(_item("map", b, v, key, point=pt, params={**data["map"]["params"], **pt},
                                     fraction=fraction, steps=data["map"]["steps"]))
    return out


def run_item(item: dict) -> dict:
    """Compute one item (never raises for a physical or engine failure; a bug is recorded with
    status ``error`` and run again next time)."""
    t0 = time.perf_counter()
    try:
        if item["kind"] == "extreme":
            rec = run_extreme(item["extreme"], item["variant"])
        elif item["kind"] == "stable":
            bis = item["bisect"]
            rec = stable_fraction(item["benchmark"], item["params"], item["variant"], lo=bis["lo"], hi=bis["hi"],
                                  iterations=bis["iterations"], steps=bis["steps"])
        else:
            rec = map_point(item["benchmark"], item["params"], item["variant"], item["fraction"], item["steps"])
        rec["status"] = "ok"
        rec.setdefault("message", "")
    except Exception as exc:  # noqa: BLE001
        rec = {"status": "error", "message": f"{type(exc).__name__}: {_first_line(exc)}",
               "traceback": traceback.format_exc()}
    rec.update(item=item, elapsed_s=time.perf_counter() - t0)
    return rec


def _file(item: dict, quick: bool):
    return paths.case_file(item["sweep"], item["variant"], item["case_id"], quick)


def run_all(variant_labels, quick: bool = False, jobs: int = 1, executor: str = "local", scheduler=None,
            stream=None, benchmarks=None) -> dict:
    """Run every item without a file of status ``ok`` (``jobs`` worker processes, or a dask
    scheduler); returns the runner's counts."""
    stream = stream or sys.stderr
    all_items = items(variant_labels, quick, benchmarks)
    todo = [it for it in all_items if (read_record(_file(it, quick)) or {}).get("status") != "ok"]
    print(f"[stability{' quick' if quick else ''}] {len(todo)} of {len(all_items)} items to run "
          f"({', '.join(variant_labels)})", file=stream, flush=True)
    return run_specs(todo, run_item, label="stability", title=f"stability{' quick' if quick else ''}",
                     total=len(all_items), quick=quick, jobs=jobs, executor=executor, scheduler=scheduler,
                     stream=stream)


def records(variant_labels, quick: bool = False) -> list[dict]:
    """The records of these variants' items that have a file."""
    out = []
    for it in items(variant_labels, quick):
        rec = read_record(_file(it, quick))
        if rec is not None:
            out.append(rec)
    return out


EXTREME_COLUMNS = ["id", "what", "benchmark", "variant", "engine", "integrator", "outcome", "ref", "measured",
                   "reference", "error", "tolerance", "rel_error_paper", "dt", "steps", "loop_s", "message",
                   "note", "params"]
STABLE_COLUMNS = ["benchmark", "axial_stiffness_ratio", "point", "variant", "engine", "integrator", "fraction",
                  "resolution", "agrees_within_5pct", "dt_pred", "omega_max", "steps_per_trial", "iterations",
                  "lo_stable", "hi_unstable", "note"]
MAP_COLUMNS = ["variant", "engine", "integrator", "ratio", "fraction", "stable", "why", "steps", "benchmark"]


def tables(variant_labels, quick: bool = False) -> dict:
    """Write tables/stability.csv, stable_dt.csv, stability_map.csv from the item files of these
    variants; return the DataFrames."""
    import pandas as pd

    ok = [r for r in records(variant_labels, quick) if r.get("status") == "ok"]
    order = {v: k for k, v in enumerate(variants())}
    ext_order = {e["id"]: k for k, e in enumerate(extremes())}
    ext = sorted((r for r in ok if r["item"]["kind"] == "extreme"),
                 key=lambda r: (ext_order[r["id"]], order[r["variant"]]))
    stab = []
    for r in sorted((r for r in ok if r["item"]["kind"] == "stable"),
                    key=lambda r: (r["benchmark"], r["params"].get("axial_stiffness", 0), order[r["variant"]])):
        f = r["fraction"]
        note = "" if f is not None else (f"bracket failed: lo stable {r['lo_stable']} ({r['why_lo']}), "
                                          f"hi unstable {r['hi_unstable']} ({r['why_hi']})")
        stab.append({**r, "axial_stiffness_ratio": stiffness_ratio(r["benchmark"], r["item"]["point"]),
                     "point": r["item"]["point"],
                     "agrees_within_5pct": "" if f is None else bool(abs(f - 1) <= 0.05), "note": note})
    mp = sorted((r for r in ok if r["item"]["kind"] == "map"),
                key=lambda r: (order[r["variant"]], r["benchmark"], r["ratio"], r["fraction"]))
    out = {}
    for name, rows, cols in (("stability", ext, EXTREME_COLUMNS), ("stable_dt", stab, STABLE_COLUMNS),
                             ("stability_map", mp, MAP_COLUMNS)):
        df = pd.DataFrame([{c: _cell(r.get(c)) for c in cols} for r in rows], columns=cols)
        path = paths.table(name, quick)
        path.parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(path, index=False)
        out[name] = df
    return out


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return v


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

    table = variants()
    color = {v: style(v, engine)["color"] for v, (engine, _) in table.items()}
    # the variants side by side at each stiffness ratio (a few per cent apart on the log axis)
    offset = {v: 0.94 + 0.06 * k for k, v in enumerate(table)}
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



def available_variants(requested=None, stream=None) -> list[str]:
    """The variants whose engine (among the ``requested`` engine names) is available; prints one
    line per missing engine, saying how to install it."""
    stream = stream or sys.stderr
    table = variants(requested)
    for name in ENGINES:
        if (requested is None or name in requested) and name not in {e for e, _ in table.values()}:
            print(f"[stability] {name}: not run, its adapter does not import", file=stream)
    status = {}
    out = []
    for v, (engine, _) in table.items():
        if engine not in status:
            status[engine] = engine_status(engine)
            if not status[engine]["available"]:
                print(f"[stability] {missing_line(status[engine])}", file=stream)
        if status[engine]["available"]:
            out.append(v)
    return out


def main(args) -> int:
    engines = engine_list(args.engines)
    labels = available_variants(engines)
    benchmarks = None
    if args.benchmarks is not None:
        names = stability_names()
        benchmarks = [b.strip() for b in args.benchmarks.split(",") if b.strip()]
        for b in benchmarks:
            if b not in names:
                raise UnknownNameError("benchmark with a stability file", b, names)
        if not benchmarks:
            raise ParameterError("--benchmarks", args.benchmarks, f"comma-separated names of {', '.join(names)}")
    summary = run_all(labels, args.quick, args.jobs, args.executor, args.scheduler, benchmarks=benchmarks)
    tables(labels, args.quick)
    figure(args.quick)
    print(f"[stability] tables and figure written under {paths.study_root(args.quick)}", file=sys.stderr)
    return 1 if summary["errors"] else 0


def add_cli(subparsers) -> None:
    """``fiberdem stability``: run what is missing, then write the tables and the figure."""
    p = subparsers.add_parser("stability", help="largest stable dt, stability map and extremes, per engine variant "
                              "(tables/stability*.csv, stable_dt.csv, figures/stability_map.png)")
    p.add_argument("--quick", action="store_true", help="the QUICK=1 subset, under results/quick/")
    p.add_argument("--engines", default=None, help="comma-separated engine names (default: every engine)")
    p.add_argument("--benchmarks", default=None, help="comma-separated benchmarks to run (default: every one with a "
                   "stability file); the tables are made from every item that has its file")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--executor", default="local", choices=("local", "dask"))
    p.add_argument("--scheduler", default=None, help="a dask scheduler address (with --executor dask)")
    p.set_defaults(func=main)
