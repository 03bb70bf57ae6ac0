"""``fiberdem bench`` (``make bench``): the native engine against every external engine, side by side.

Three measurements, all on one thread (``OMP_NUM_THREADS=1``; the native engine's option ``threads`` = 1)
but the native pile's second row (``threads`` = :data:`PILE_THREADS`, its speed-up over one thread):

- **loop**: the stepping loop alone, in microseconds per step, for every scene of :func:`scenes` in
  every engine: LIGGGHTS' own "Loop time", YADE's time around ``O.run(n, True)``, the native
  engine's ``loop_s`` with its kernels already compiled. Runs record nothing but the first and the
  last state (``record_every=0``) in every engine. Each timing is repeated ``repeats`` times and the
  median reported; the engines run alternately (one repetition of each engine, in a rotating order,
  then the next), so that a drift of the machine cancels in the ratios. The native engine runs with
  both integrators: native/LIGGGHTS compares velocity Verlet with LIGGGHTS' velocity Verlet,
  native/YADE compares symplectic Euler with YADE's leapfrog (the same scheme).
- **contact path**: the loop on :func:`pile` (flexible fibers in a box, friction, walls: the
  contact search and the pair forces of many bodies) at 1e3, 1e4 and 1e5 beads, velocity Verlet in
  the native engine, LAMMPS (one rank) and LIGGGHTS, the same steps in every engine; microseconds per
  step, ns per particle-step and per contact (the native engine's count of contacts per step).
- **case**: the whole ``fiberdem run <benchmark>`` of the three default cases in a fresh process
  (Python start-up, imports, scene, run, measurement), for the native engine with its on-disk
  numba cache warm and with an empty cache (``NUMBA_CACHE_DIR`` pointing to a new folder: every
  kernel compiled), and for LIGGGHTS and YADE.
- **memory**: for the native engine against N (taut string, fresh process each): the bytes of the
  arrays the run holds, the peak of the allocations made while building and running the scene
  (tracemalloc; numpy's arrays included) and the growth of the resident memory.

``--scene LABEL[:N]`` keeps only some loop scenes (``make bench BENCH_ARGS="--scene fiber-pile --no-cases"``).

Targets: native per step <= 1/3 of LIGGGHTS and <= 1/30 of YADE on every scene, <= 1/3 of LAMMPS
on the pile; <= 3 ns
per particle-step at N >= 1000 and linear in N up to 1e5; a whole native case no longer than
LIGGGHTS'. The figures are written to ``results/bench.csv`` and ``results/bench_memory.csv``.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

from . import __version__, paths
from .benchmarks import benchmark_names, get_benchmark
from .engines import ENGINES, get_engine
from .errors import ParameterError
from .physics import damping_coefficient
from .provenance import git_commit
from .run import make_plan, run
from .scene import ContactLaw, Scene

#: Targets: native per step against LIGGGHTS and YADE, and ns per particle-step at N >= 1000.
TARGET_LIGGGHTS = 1 / 3
TARGET_YADE = 1 / 30
#: Target of the contact path (the fiber pile): native per step against LAMMPS on one rank.
TARGET_LAMMPS = 1 / 3
TARGET_NS = 3.0

#: Seconds each loop timing aims at, per engine (step counts follow from a rough cost model).
TARGET_S = {"native": 0.25, "liggghts": 0.4, "yade": 0.6}
#: Engines not run above this many spheres, and why: building 1e5 bodies in YADE's Python and
#: stepping them at about 0.2 us per sphere-step would take minutes per repetition.
MAX_N = {"yade": 10_000}
MAX_N_WHY = {"yade": "about 0.2 us per sphere-step and minutes of set-up per repetition"}


@dataclass
class Spec:
    """One scene of the bench: a benchmark's default case at ``n`` spheres (``None``: the benchmark's
    default), optionally with contact detection switched on."""

    label: str
    benchmark: str
    n: int | None = None
    contacts: bool = False
    overrides: dict = field(default_factory=dict)
    #: the contact-path scene (:func:`pile`) instead of a benchmark's case
    pile: bool = False


def scenes() -> tuple:
    """The loop scenes: each benchmark's bench case (:attr:`~fiberdem.benchmarks.Benchmark.bench_case`,
    at each of its ``bench_sizes`` when it declares a size series; a benchmark with several bending
    formulations, its ``bending_model`` choices, in each of them, labelled ``<benchmark> (<model>)``
    beyond the default one), then the string with the contact search switched on."""
    out = []
    for name in benchmark_names():
        b = get_benchmark(name)
        if b.bench_case is None:
            continue
        over = {k: v for k, v in b.bench_case.items() if k != "n_particles"}
        sizes = b.bench_sizes or (b.bench_case.get("n_particles"),)
        param = {q.name: q for q in b.params}.get("bending_model")
        default = param.default if param is not None else None
        for model in (param.choices if param is not None and "bending_model" not in over else (default,)):
            extra = {} if model == default else {"bending_model": model}
            out.extend(Spec(name if model == default else f"{name} ({model})", name, n, overrides={**over, **extra})
                       for n in sizes)
    out.append(Spec("string+contacts", "taut-string", 49, contacts=True))
    out.extend(Spec("fiber-pile", "", n, contacts=True, pile=True) for n in PILE_SIZES)
    return tuple(out)


# -- the contact path: a pile of flexible fibers in a box ----------------------------------------------
#: Sizes (beads) of the pile scene, and its fibers' beads; every engine steps a pile for
#: PILE_STEP_BEADS / N steps (4000 steps at N = 1000), the same steps in every engine.
PILE_SIZES = (1000, 10_000, 100_000)
PILE_BEADS = 25
PILE_STEP_BEADS = 4_000_000
#: Threads of the native engine's second pile row (its speed-up over one thread is in the table).
PILE_THREADS = 2


def pile(n_beads: int, beads: int = PILE_BEADS, radius: float = 5e-4, density: float = 1000.0,
         stiffness: float = 100.0, restitution: float = 0.5, friction: float = 0.3, spacing: float = 1.1):
    """(scene, dt): ``n_beads // beads`` flexible fibers of ``beads`` beads (radius ``radius`` m, mass of a
    sphere of ``density`` kg/m^3; bonds of ``stiffness`` N/m, at rest at the beads' spacing
    a = ``spacing`` d, d the diameter, no bending) lying horizontally in rows in a box of three walls
    (floor y = 0, sides x = 0 and x = W), under gravity 9.81 m/s^2, with the damped linear spring
    contact law of Eq. 2-8 (k_n = ``stiffness``, the dashpot of Eq. 6 for restitution
    ``restitution`` at half the bead's mass, k_s = 2/7 k_n, mu_s = ``friction``). Bonded neighbours
    do not touch (a > d: LIGGGHTS keeps touching bonded beads out of its contacts only for a few
    hundred spheres). The rows are stacked so that each bead rests on the two below it (every other
    row shifted by a/2, row spacing sqrt(d^2 - a^2/4), the lowest row on the floor, a gap of d
    between fibers in a row), the number of fibers per row chosen so that the bed is about as high
    as it is wide: the beads touch from the first step and the bed settles under gravity, so that
    every engine steps the same contact workload (about two contacts per bead) from the same start.
    dt: 1/20 of the scene's smallest period. Built with the scene's own builders."""
    import numpy as np

    d = 2.0 * radius
    mass = density * 4.0 / 3.0 * math.pi * radius**3
    n_fibers = max(1, n_beads // beads)
    a = spacing * d
    length = beads * a
    dy = math.sqrt(d * d - 0.25 * a * a)
    cols = max(1, round(math.sqrt(n_fibers * dy / (length + d))))
    rows = -(-n_fibers // cols)
    width = cols * (length + d) + 1.5 * d
    scene = Scene()
    scene.gravity = np.array([0.0, -9.81])
    scene.contact = ContactLaw(stiffness=stiffness, damping=damping_coefficient(stiffness, restitution, 0.5 * mass),
                               tangential_stiffness=2.0 / 7.0 * stiffness, friction=friction)
    k = 0
    for row in range(rows):
        for c in range(cols):
            if k == n_fibers:
                break
            x0 = d + c * (length + d) + radius + (0.5 * a if row % 2 else 0.0)
            pos = np.stack([x0 + a * np.arange(beads), np.full(beads, radius + row * dy)], 1)
            scene.add_flexible_fiber(pos, radius, mass, stiffness, a)
            k += 1
    scene.add_wall((0.0, 0.0), (0.0, 1.0))
    scene.add_wall((0.0, 0.0), (1.0, 0.0))
    scene.add_wall((width, 0.0), (-1.0, 0.0))
    return scene, scene.resolve_dt(dt_fraction=0.05)


def for_engine(scene, engine):
    """``scene`` with its contact law's conventions (lever arm, history turn, friction limit) set to the
    first ones ``engine`` has where it lacks the scene's (a convention moves a few multiplications,
    not the cost of a step), so that one scene is timed in every engine."""
    import copy
    import dataclasses

    caps = getattr(engine, "capabilities", None)
    c = scene.contact
    if caps is None or c is None:
        return scene
    change = {k: getattr(caps, k)[0] for k in ("lever_arm", "history", "friction_limit")
              if getattr(c, k) not in getattr(caps, k)}
    if not change:
        return scene
    out = copy.copy(scene)
    out.contact = dataclasses.replace(c, **change)
    return out


def engine_runs(engines=None) -> tuple:
    """(engine, integrator) pairs timed on every scene: every integrator of every engine."""
    out = []
    for name in ENGINES:
        if engines is not None and name not in engines:
            continue
        try:
            integrators = tuple(get_engine(name).supported_integrators)
        except ImportError:
            integrators = ()
        out.extend((name, integ) for integ in integrators)
    return tuple(out)


def bench_cases() -> tuple:
    """The default cases timed as whole ``fiberdem run`` processes: every benchmark with a bench case."""
    return tuple(n for n in benchmark_names() if get_benchmark(n).bench_case is not None)


def build(spec: Spec):
    """(scene, dt) of ``spec``: the benchmark's scene and step. The contacts variant adds a
    frictionless contact law between spheres (stiffness of the bonds, no damping, no tensile
    force) to the string: bonded neighbours are excluded and nothing else comes near, so the
    contact search runs every step and never finds anything."""
    if spec.pile:
        return pile(spec.n)
    b = get_benchmark(spec.benchmark)
    over = dict(spec.overrides)
    if spec.n is not None:
        over["n_particles"] = spec.n
    p = b.resolve(over)
    scene = b.build(p)
    dt = b.plan(scene, p)["dt"]
    if spec.contacts:
        scene.contact = ContactLaw(stiffness=float(scene.bonds.stiffness.max()), tensile="cutoff",
                                   sphere_sphere=True)
    return scene, dt


def _estimate_us(engine: str, n: int, contacts: bool, rigid: bool) -> float:
    """A rough cost per step (us) to choose step counts; the bench measures the real one."""
    if engine == "native":
        return 0.15 + 0.006 * n + (0.05 * n if contacts else 0.0) + (0.1 if rigid else 0.0)
    if engine == "yade":
        return 3.0 + 0.2 * n
    return 0.4 + 0.02 * n + (0.03 * n if contacts else 0.0)  # a compiled engine such as LIGGGHTS


def _steps(engine: str, n: int, contacts: bool, rigid: bool, scale: float) -> int:
    est = _estimate_us(engine, n, contacts, rigid)
    return int(max(20, min(5_000_000, scale * TARGET_S.get(engine, 0.4) * 1e6 / est)))


def machine() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu_model": cpu, "cores": os.cpu_count() or 0, "threads": 1,
            "python": platform.python_version(), "platform": platform.platform()}


def _engine(name):
    """(module or None, version or the reason it is not available)."""
    try:
        eng = get_engine(name)
    except ImportError as exc:
        return None, f"engine not available (adapter: {exc})"
    try:
        if not eng.available():
            return None, "engine not available (not installed)"
        return eng, eng.version()
    except Exception as exc:  # noqa: BLE001 - a broken install is reported as a row, not a crash
        return None, f"engine not available ({exc})"


def _median(xs):
    return statistics.median(xs) if xs else math.nan


# -- loop timings ---------------------------------------------------------------------------------
def select(specs, only=None) -> tuple:
    """The specs whose label is one of ``only`` (``"fiber-pile"``; ``"fiber-pile:10000"`` for one size);
    all of them when ``only`` is empty. An unknown name is a :class:`~fiberdem.errors.ParameterError`."""
    if not only:
        return tuple(specs)
    keys = {s.label for s in specs} | {f"{s.label}:{s.n}" for s in specs}
    for name in only:
        if name not in keys:
            raise ParameterError("--scene", name, "one of " + ", ".join(sorted({s.label for s in specs})) +
                                 " (LABEL:N for one size)")
    return tuple(s for s in specs if s.label in only or f"{s.label}:{s.n}" in only)


def time_loops(specs=None, repeats: int = 3, scale: float = 1.0, engines=None, log=print) -> list[dict]:
    """The loop rows: one per (scene, engine, integrator); see the module docstring."""
    specs = scenes() if specs is None else specs
    runs_of = engine_runs(engines)
    mods = {name: _engine(name) for name in sorted({e for e, _ in runs_of})}
    rows = []
    for spec in specs:
        t0 = time.perf_counter()
        scene, dt = build(spec)
        n = scene.n_spheres
        rigid = bool(scene.rigid_fibers)
        runs = []
        for eng_name, integ in runs_of:
            mod, version = mods[eng_name]
            if spec.pile and integ != "velocity-verlet":
                continue  # the pile: LAMMPS' and LIGGGHTS' integrator, in every engine
            row = {"timing": "loop", "scene": spec.label, "n_particles": n, "engine": eng_name,
                   "integrator": integ, "engine_version": version if mod else "", "dt": dt,
                   "steps": 0, "repeats": 0, "note": "", "engine_threads": 1}
            row["_scene"] = for_engine(scene, mod) if (mod is not None and spec.pile) else scene
            why = getattr(mod, "unsupported", None) and mod.unsupported(row["_scene"], integ)
            if mod is None:
                row["note"] = version
            elif why:  # an engine that cannot represent the scene says so before anything is written
                row["note"] = f"not representable: {why}"
            elif n > MAX_N.get(eng_name, math.inf):
                row["note"] = f"skipped: N > {MAX_N[eng_name]} in {eng_name} ({MAX_N_WHY[eng_name]})"
            else:
                # the pile: the same steps in every engine (its cost per step follows the bed's contacts)
                row["steps"] = (max(20, int(scale * PILE_STEP_BEADS / n)) if spec.pile
                                else _steps(eng_name, n, spec.contacts, rigid, scale))
                runs.append((row, mod))
            rows.append(row)
            if eng_name == "native" and spec.pile and row["steps"]:
                # the native engine's pair loop in PILE_THREADS threads beside its one thread
                from .engines.native import MAX_THREADS

                more = dict(row, engine_threads=PILE_THREADS)
                if PILE_THREADS > MAX_THREADS:
                    more.update(steps=0, note=f"skipped: {PILE_THREADS} threads need NUMBA_NUM_THREADS >= "
                                              f"{PILE_THREADS} (it is {MAX_THREADS} in this process)")
                else:
                    runs.append((more, mod))
                rows.append(more)
        # native: compile (and check) once before timing
        for row, mod in runs:
            if row["engine"] == "native":
                run(row["_scene"], mod, make_plan(row["_scene"], mod, dt=dt, steps=10, record_every=0,
                                                  integrator=row["integrator"], options=_options(row)))
        loops = {id(r): [] for r, _ in runs}
        walls = {id(r): [] for r, _ in runs}
        with tempfile.TemporaryDirectory(prefix="fiberdem-bench-") as tmp:
            for rep in range(repeats):
                k = rep % max(len(runs), 1)
                for j, (row, mod) in enumerate(runs[k:] + runs[:k]):  # rotating order
                    if row["note"]:
                        continue
                    try:
                        plan = make_plan(row["_scene"], mod, dt=dt, steps=row["steps"], record_every=0,
                                         integrator=row["integrator"], check_stability=False,
                                         options=_options(row))
                        res = run(row["_scene"], mod, plan, run_dir=os.path.join(tmp, f"{row['engine']}-{rep}-{j}"))
                    except Exception as exc:  # noqa: BLE001 - an engine failing is a row, not a crash
                        row["note"] = f"failed: {type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
                        continue
                    loops[id(row)].append(res.loop_s / row["steps"])
                    walls[id(row)].append(res.wall_s)
                    if "contact_evaluations" in res.counters:
                        row["contacts_per_step"] = res.counters["contact_evaluations"] / max(res.counters.get(
                            "contact_searches", row["steps"]), 1)
                        row["neighbor_builds"] = res.counters.get("neighbor_builds", 0)
        for row, _ in runs:
            ls = loops[id(row)]
            row["repeats"] = len(ls)
            row["us_per_step"] = 1e6 * _median(ls)
            row["us_per_step_min"] = 1e6 * min(ls) if ls else math.nan
            row["us_per_step_max"] = 1e6 * max(ls) if ls else math.nan
            row["ns_per_particle_step"] = 1e3 * row["us_per_step"] / n
            row["loop_s"] = _median(ls) * row["steps"] if ls else math.nan
            row["run_s"] = _median(walls[id(row)])
        mine = [r for r in rows if r["scene"] == spec.label and r["n_particles"] == n]
        for r in mine:
            r.pop("_scene", None)
        # ns per contact: every engine's time per step over the native engine's count of the contacts
        # evaluated per step (sphere-sphere and sphere-wall) on the same scene
        per_step = next((r["contacts_per_step"] for r in mine if r.get("contacts_per_step")), math.nan)
        for r in mine:
            r["ns_per_contact"] = 1e3 * r.get("us_per_step", math.nan) / per_step if spec.contacts else math.nan
        _ratios(mine)
        one = [r for r in mine if r["engine"] == "native" and r["engine_threads"] == 1 and r.get("repeats")]
        for r in mine:
            if r["engine"] == "native" and r["engine_threads"] > 1 and r.get("repeats") and one:
                r["speedup_threads"] = one[0]["us_per_step"] / r["us_per_step"]
        log(f"  {spec.label} N={n}: {time.perf_counter() - t0:.1f} s")
    return rows


def _options(row) -> dict:
    """The engine options of a loop row: the native engine's threads beyond one."""
    return {"threads": row["engine_threads"]} if row.get("engine_threads", 1) > 1 else {}


def _ratios(rows) -> None:
    """``ratio_native_<engine>`` on each external engine's rows: the native engine's time per step
    over the engine's, with the same integrator (native/LIGGGHTS: velocity Verlet; native/YADE:
    symplectic Euler, YADE's leapfrog)."""
    def us(engine, integ):
        for r in rows:
            if (r["engine"] == engine and r["integrator"] == integ and r.get("repeats")
                    and r.get("engine_threads", 1) == 1):
                return r["us_per_step"]
        return math.nan

    externals = sorted({r["engine"] for r in rows} - {"native"})
    for r in rows:
        for e in externals:
            r.setdefault(f"ratio_native_{e}", math.nan)
        if r["engine"] != "native":
            r[f"ratio_native_{r['engine']}"] = us("native", r["integrator"]) / us(r["engine"], r["integrator"])


# -- whole cases ----------------------------------------------------------------------------------
def _run_case_process(benchmark: str, engine: str, env: dict, run_dir: str) -> dict:
    cmd = [sys.executable, "-m", "fiberdem.cli", "run", benchmark, "--engine", engine, "--json",
           "--run-dir", run_dir]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError((proc.stderr.strip().splitlines() or ["no output"])[-1])
    case = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"process_s": wall, "run_s": case["wall_s"], "loop_s": case["loop_s"], "steps": case["steps"],
            "engine_version": case["engine_version"], "integrator": case["integrator"],
            "n_particles": case["params"].get("n_particles")}


def time_cases(cases=None, repeats: int = 3, engines=None, log=print) -> list[dict]:
    """The case rows: whole ``fiberdem run`` processes, engines interleaved."""
    cases = bench_cases() if cases is None else cases
    variants = [("native", "warm cache"), ("native", "empty cache"), *((e, "") for e in ENGINES if e != "native")]
    if engines is not None:
        variants = [v for v in variants if v[0] in engines]
    mods = {name: _engine(name) for name in {v[0] for v in variants}}
    rows = []
    with tempfile.TemporaryDirectory(prefix="fiberdem-bench-cases-") as tmp:
        base = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
        base.pop("NUMBA_CACHE_DIR", None)
        # make sure the on-disk cache is warm for the "warm cache" variant
        for bench in cases:
            try:
                _run_case_process(bench, "native", base, os.path.join(tmp, "warmup"))
            except RuntimeError:
                pass
        for bench in cases:
            t0 = time.perf_counter()
            group = []
            for eng_name, variant in variants:
                mod, version = mods[eng_name]
                row = {"timing": "case", "scene": bench, "engine": eng_name, "variant": variant,
                       "engine_version": version if mod else "", "note": "" if mod else version,
                       "repeats": 0}
                group.append(row)
            samples = {id(r): [] for r in group}
            for rep in range(repeats):
                k = rep % len(group)
                for j, row in enumerate(group[k:] + group[:k]):
                    if row["note"]:
                        continue
                    env = dict(base)
                    if row["variant"] == "empty cache":
                        env["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(dir=tmp, prefix="numba-")
                    try:
                        samples[id(row)].append(_run_case_process(
                            bench, row["engine"], env, os.path.join(tmp, f"{bench}-{row['engine']}-{rep}-{j}")))
                    except RuntimeError as exc:
                        row["note"] = f"failed: {str(exc)[:160]}"
            for row in group:
                s = samples[id(row)]
                row["repeats"] = len(s)
                if s:
                    row["whole_s"] = _median([x["process_s"] for x in s])
                    row["run_s"] = _median([x["run_s"] for x in s])
                    row["loop_s"] = _median([x["loop_s"] for x in s])
                    row["steps"] = s[0]["steps"]
                    row["n_particles"] = s[0]["n_particles"]
                    row["integrator"] = s[0]["integrator"]
                    row["us_per_step"] = 1e6 * row["loop_s"] / max(row["steps"], 1)
            lig = [r for r in group if r["engine"] == "liggghts" and r["repeats"]]
            for row in group:
                row["ratio_native_liggghts"] = (row.get("whole_s", math.nan) / lig[0]["whole_s"]
                                                if lig and row["engine"] == "native" else math.nan)
            rows.extend(group)
            log(f"  case {bench}: {time.perf_counter() - t0:.1f} s")
    return rows


# -- memory ---------------------------------------------------------------------------------------
def _rss_bytes() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return -1


def _memory_probe(n: int) -> None:
    """Print (JSON) for the string at n: the bytes of the arrays the native run holds, the peak of
    numpy/Python allocations while the scene is built and run (tracemalloc), and the growth of the
    resident memory over that (the kernels are compiled, on a 13-sphere string, before)."""
    import tracemalloc

    import numpy as np

    from .engines import native

    small, dt = build(Spec("taut-string", "taut-string", 13))
    run(small, native.ENGINE, make_plan(small, native.ENGINE, dt=dt, steps=10, record_every=0))
    rss0 = _rss_bytes()
    tracemalloc.start()
    scene, dt = build(Spec("taut-string", "taut-string", n))
    state = native._State(scene)
    arrays = sum(a.nbytes for a in vars(state).values() if isinstance(a, np.ndarray))
    arrays += 2 * 5 * n * 8 + 2 * 8 * scene.bonds.n  # out_x, out_v, out_w (2 records) and F buffer
    run(scene, native.ENGINE, make_plan(scene, native.ENGINE, dt=dt, steps=10, record_every=0, check_stability=False))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(json.dumps({"n_particles": n, "array_bytes": int(arrays), "alloc_peak_bytes": int(peak),
                      "rss_growth_bytes": int(_rss_bytes() - rss0)}))


def measure_memory(sizes=(13, 1000, 10_000, 100_000)) -> list[dict]:
    rows = []
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    for n in sizes:
        proc = subprocess.run([sys.executable, "-c", f"from fiberdem.bench import _memory_probe; _memory_probe({n})"],
                              env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            rows.append({"n_particles": n, "note": (proc.stderr.strip().splitlines() or ["failed"])[-1]})
            continue
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    for r in rows:
        r["array_bytes_per_particle"] = r.get("array_bytes", math.nan) / r["n_particles"]
        r["alloc_peak_bytes_per_particle"] = r.get("alloc_peak_bytes", math.nan) / r["n_particles"]
    return rows


# -- report ---------------------------------------------------------------------------------------
def _f(x, fmt):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def loop_table(rows) -> str:
    head = (f"{'scene':<16} {'N':>7} {'engine':<9} {'integrator':<17} {'steps':>8} {'us/step':>10} "
            f"{'ns/p-step':>9} {'ns/cont':>8} {'run s':>7} {'nat/LIG':>8} {'nat/LMP':>8} {'nat/YADE':>8}  note")
    lines = [head, "-" * len(head)]
    for r in rows:
        note = r["note"]
        if r["engine"] == "liggghts" and math.isfinite(r.get("ratio_native_liggghts", math.nan)):
            note = ("target met" if r["ratio_native_liggghts"] <= TARGET_LIGGGHTS else "target MISSED") + \
                   (f"; {note}" if note else "")
        if r["engine"] == "lammps" and math.isfinite(r.get("ratio_native_lammps", math.nan)):
            note = ("target met" if r["ratio_native_lammps"] <= TARGET_LAMMPS else "target MISSED") + \
                   (f"; {note}" if note else "")
        if r["engine"] == "yade" and math.isfinite(r.get("ratio_native_yade", math.nan)):
            note = ("target met" if r["ratio_native_yade"] <= TARGET_YADE else "target MISSED") + \
                   (f"; {note}" if note else "")
        if r.get("engine_threads", 1) > 1 and math.isfinite(r.get("speedup_threads", math.nan)):
            note = (f"{r['engine_threads']} threads: {r['speedup_threads']:.2f}x one thread"
                    + (f"; {note}" if note else ""))
        engine = r["engine"] if r.get("engine_threads", 1) == 1 else f"{r['engine']}x{r['engine_threads']}"
        lines.append(
            f"{r['scene']:<16} {r['n_particles']:>7} {engine:<9} {r['integrator']:<17} "
            f"{r['steps'] or '-':>8} {_f(r.get('us_per_step'), '.4g'):>10} "
            f"{_f(r.get('ns_per_particle_step'), '.3g'):>9} {_f(r.get('ns_per_contact'), '.3g'):>8} "
            f"{_f(r.get('run_s'), '.3g'):>7} {_f(r.get('ratio_native_liggghts'), '.3f'):>8} "
            f"{_f(r.get('ratio_native_lammps'), '.3f'):>8} {_f(r.get('ratio_native_yade'), '.4f'):>8}  {note}")
    return "\n".join(lines)


def case_table(rows) -> str:
    head = (f"{'case':<14} {'engine':<9} {'variant':<12} {'whole s':>8} {'run s':>7} {'loop s':>8} "
            f"{'nat/LIG':>8}  note")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['scene']:<14} {r['engine']:<9} {r['variant']:<12} {_f(r.get('whole_s'), '.3f'):>8} "
                     f"{_f(r.get('run_s'), '.3f'):>7} {_f(r.get('loop_s'), '.4f'):>8} "
                     f"{_f(r.get('ratio_native_liggghts'), '.2f'):>8}  {r['note']}")
    return "\n".join(lines)


def memory_table(rows) -> str:
    head = (f"{'N':>7} {'run arrays B':>13} {'B/sphere':>9} {'alloc peak B':>13} {'B/sphere':>9} "
            f"{'RSS growth MB':>13}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['n_particles']:>7} {r.get('array_bytes', '-'):>13} "
                     f"{_f(r.get('array_bytes_per_particle'), '.0f'):>9} {r.get('alloc_peak_bytes', '-'):>13} "
                     f"{_f(r.get('alloc_peak_bytes_per_particle'), '.0f'):>9} "
                     f"{_f(r.get('rss_growth_bytes', math.nan) / 2**20, '.1f'):>13}")
    return "\n".join(lines)


def linearity(rows) -> str:
    """Native ns per particle-step from N = 1000 to the largest N (ratio to N = 1000), on the string
    and on the fiber pile."""
    out = []
    for scene, integ in (("taut-string", "symplectic-euler"), ("taut-string", "velocity-verlet"),
                         ("fiber-pile", "velocity-verlet")):
        pts = {r["n_particles"]: r["ns_per_particle_step"] for r in rows
               if r["scene"] == scene and r["engine"] == "native" and r["integrator"] == integ
               and r.get("repeats") and r.get("engine_threads", 1) == 1}
        if 1000 in pts:
            big = sorted(k for k in pts if k >= 1000)
            out.append(f"native {scene} {integ}: ns per particle-step " + ", ".join(
                f"N={k}: {pts[k]:.2f}" for k in big) + f" (N={big[-1]} / N=1000: {pts[big[-1]] / pts[1000]:.2f})")
    return "\n".join(out)


def write_csv(rows, path) -> None:
    import pandas as pd

    df = pd.DataFrame(rows)
    for col in ("n_particles", "steps", "repeats"):
        if col in df:
            df[col] = df[col].astype("Int64")
    df.to_csv(path, index=False)


def main(repeats: int = 3, scale: float = 1.0, engines=None, skip_cases: bool = False,
         skip_memory: bool = False, out=None, only=None) -> int:
    for name in engines or ():
        get_engine(name)  # an unknown engine is a clear error before anything runs
    # one thread per engine (the Makefile sets it too); the native engine runs one thread unless a row
    # asks for more (its option threads, up to NUMBA_NUM_THREADS: left as numba sets it)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    info = machine()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"fiberdem bench: {info['cpu_model']}, {info['cores']} cores, one thread per engine; "
          f"load average at start {load:.2f}; fiberdem {__version__} {git_commit()}", flush=True)
    log = lambda msg: print(msg, flush=True)  # noqa: E731
    rows = time_loops(select(scenes(), only), repeats=repeats, scale=scale, engines=engines, log=log)
    if not skip_cases:
        rows += time_cases(repeats=repeats, engines=engines, log=log)
    mem = [] if skip_memory else measure_memory()
    stamp = {"fiberdem_version": __version__, "fiberdem_commit": git_commit(), **info,
             "load_average_start": load, "load_average_end": os.getloadavg()[0]}
    for r in rows + mem:
        r.update(stamp)
    res = paths.results() if out is None else out
    os.makedirs(res, exist_ok=True)
    write_csv(rows, os.path.join(res, "bench.csv"))
    if mem:
        write_csv(mem, os.path.join(res, "bench_memory.csv"))
    print()
    print("Stepping loop (median of the repetitions; ratios: native with the same integrator):")
    print(loop_table([r for r in rows if r["timing"] == "loop"]))
    print(linearity([r for r in rows if r["timing"] == "loop"]))
    if not skip_cases:
        print()
        print("Whole case, `fiberdem run <case> --engine E` in a fresh process (median):")
        print(case_table([r for r in rows if r["timing"] == "case"]))
    if mem:
        print()
        print("Native memory against N (taut string):")
        print(memory_table(mem))
    print(f"\nwrote {os.path.join(res, 'bench.csv')}; {time.perf_counter() - t0:.0f} s; "
          f"load average at end {stamp['load_average_end']:.2f}")
    return 0


def add_cli(subparsers) -> None:
    p = subparsers.add_parser("bench", help="the native engine against every external engine: time per step "
                              "and per case")
    p.add_argument("--repeats", type=int, default=3, help="repetitions of each timing (median)")
    p.add_argument("--scale", type=float, default=1.0, help="multiply every step count")
    p.add_argument("--engine", action="append", help="only these engines (repeatable; default all)")
    p.add_argument("--no-cases", action="store_true", help="skip the whole-case timings")
    p.add_argument("--no-memory", action="store_true", help="skip the memory probe")
    p.add_argument("--out", default=None, help="folder for bench.csv (default results/)")
    p.add_argument("--scene", action="append", metavar="LABEL[:N]",
                   help="only these loop scenes (repeatable; e.g. fiber-pile or fiber-pile:10000; default all)")
    p.set_defaults(func=lambda a: main(repeats=a.repeats, scale=a.scale, engines=a.engine,
                                       skip_cases=a.no_cases, skip_memory=a.no_memory, out=a.out,
                                       only=a.scene))
