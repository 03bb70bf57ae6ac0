"""Benchmarks: parameters -> Scene -> run in an engine -> observable vs references.

A benchmark is one module of this package: ``fiberdem/benchmarks/<name>.py`` defining a
:class:`Benchmark` subclass (its ``name``, ``params``, :meth:`~Benchmark.build`,
:meth:`~Benchmark.plan`, :meth:`~Benchmark.measure`, :meth:`~Benchmark.references`, and optionally
the paper's :meth:`~Benchmark.claims` and its ``bench_case``). Modules are discovered
(:func:`benchmark_names`); nothing else lists them. A benchmark takes an engine *by name* and never
imports one. :func:`run_case` is the one entry point:

>>> from fiberdem.benchmarks import run_case
>>> case = run_case("taut-string", engine="native", n_particles=13)   # doctest: +SKIP
>>> case["measured"]["period"], case["rel_error"]["period"]            # doctest: +SKIP

Each case result (a plain dict, JSON-ready) holds ``benchmark``, ``engine``, ``engine_version``,
``params`` (every resolved parameter), ``measured``, ``reference`` (the paper's reference) and
``rel_error``, ``reference_discrete`` and ``rel_error_discrete`` (the exact solution of the
discrete model at the case's own amplitude, overlap and contact law, so that the time step's error
is seen on its own), ``reference_linear`` and ``rel_error_linear`` (its limit in closed form: the
linear beaded string or chain, Eq. 14-15), ``error_budget`` (``{quantity: {time_step,
discretisation, model, measurement, interaction, total}}``, relative and signed, or None for a benchmark without
one; see :mod:`fiberdem.benchmarks._budget`), ``reference_cpu_s`` (the CPU seconds of the
references, 0 for a cached exact solve), ``dt``, ``steps``, ``wall_s``, ``loop_s``, ``integrator``,
``fiberdem_version``, ``git_commit`` and ``run_dir``; and ``statistics``, for a benchmark whose observables
are time averages (a chaotic scene: :mod:`fiberdem.statistics`), each one's estimate (mean, standard
error, statistical inefficiency, samples), else None.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..engines import get_engine
from ..errors import ParameterError, UnknownNameError
from ..paths import REFERENCE_INPUTS
from ..provenance import git_commit
from ..run import (  # noqa: F401 - the cost budget, importable from here as before
    ALLOW_LARGE_ENV, BYTES_PER_RECORD, MAX_MEMORY_ENV, MAX_STEPS, MAX_STEPS_ENV, check_cost, estimate_cost,
    make_plan, memory_budget, steps_for)
from ..run import run as run_plan


@dataclass(frozen=True)
class Param:
    """One benchmark parameter: name, default, unit, meaning and allowed values.

    ``kind`` is ``int``, ``float`` or ``str``; ``low``/``high`` bound numbers (``low_open`` /
    ``high_open`` make a bound exclusive); ``choices`` lists the allowed strings. A default of
    ``None`` means "engine's or benchmark's own choice" (documented in ``doc``).
    """

    name: str
    default: object
    unit: str
    doc: str
    kind: type = float
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    optional: bool = False

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        what = "an integer" if self.kind is int else "a number"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        s = what + (" " + " and ".join(parts) if parts else "")
        return s + (" (or unset)" if self.optional else "")

    def convert(self, value):
        """Parse and check ``value`` (a string from the command line or a Python value). Nothing is
        reinterpreted: an integer parameter takes an integer (``13``, ``"13"``; not ``13.7``,
        ``"13.0"`` or ``"1e3"``), a number takes a number or its decimal text (not a boolean, not
        ``"1_0"``), and every number must be finite and within :meth:`allowed`."""
        if value is None or (self.optional and isinstance(value, str) and value.lower() in ("", "none", "auto")):
            if self.optional or self.default is None:
                return None
            raise ParameterError(self.name, value, self.allowed())
        if isinstance(value, (bool, np.bool_)):
            raise ParameterError(self.name, value, self.allowed(), "a boolean is not a value of this parameter")
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ParameterError(self.name, value, self.allowed())
            return value
        v = None
        if self.kind is int:
            if isinstance(value, (int, np.integer)):
                v = int(value)
            elif isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
                v = int(value)
            elif isinstance(value, str) and _INT_TEXT.fullmatch(value.strip()):
                v = int(value.strip())
        elif isinstance(value, (int, float, np.integer, np.floating)):
            v = float(value)
        elif isinstance(value, str) and _FLOAT_TEXT.fullmatch(value.strip()):
            v = float(value.strip())
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            raise ParameterError(self.name, value, self.allowed())
        if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
            raise ParameterError(self.name, v, self.allowed())
        if self.high is not None and (v > self.high or (self.high_open and v == self.high)):
            raise ParameterError(self.name, v, self.allowed())
        return v


#: an integer as text (digits, an optional sign) and a number as decimal text (no ``_``, no ``inf``)
_INT_TEXT = re.compile(r"[+-]?[0-9]+")
_FLOAT_TEXT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")


#: Parameters every benchmark takes (the run controls).
COMMON = (
    Param("integrator", None, "", "symplectic-euler or velocity-verlet; unset: the engine's own "
          "(native and YADE: symplectic-euler, LIGGGHTS: velocity-verlet)", str,
          choices=("symplectic-euler", "velocity-verlet"), optional=True),
    Param("dt", None, "s", "time step; unset: dt_fraction times the scene's smallest period",
          float, low=0.0, low_open=True, optional=True),
    Param("dt_fraction", 0.1, "", "time step as a fraction of the smallest period (paper: 1/10; "
          "stable up to 1/pi, the scene's check before any run); used when dt is unset", float, low=0.0,
          low_open=True),
)

# the cost budget of a run (check_cost, estimate_cost, memory_budget, MAX_STEPS, ...) is the run's:
# :mod:`fiberdem.run`; its names stay importable from here


class Benchmark:
    """Base class: a benchmark defines ``name``, ``title``, ``params`` and the three steps
    :meth:`build`, :meth:`plan`, :meth:`measure`, plus :meth:`references`."""

    name: str = ""
    title: str = ""
    params: tuple = ()
    #: listing order (``fiberdem list``, tables, reports): the paper's benchmarks first
    order: int = 100
    #: ``make bench``: overrides of the scene whose stepping loop is timed (None: the benchmark is not
    #: benched); its default case is also timed as a whole ``fiberdem run``
    bench_case: dict | None = {}
    #: ``make bench``: a series of ``n_particles`` for the loop timing (empty: the bench case's own)
    bench_sizes: tuple = ()
    #: the overrides of the case written to ``reference_inputs/`` (:func:`reference_cases`; empty: the
    #: default case), for a benchmark whose default run is too long to run by hand in a test
    reference_overrides: dict = {}
    #: the observables are time averages of a chaotic run, each with its statistical error
    #: (:class:`fiberdem.statistics.Estimate` from :meth:`measure`), judged over ensembles of cases
    #: instead of against a reference per case (the tables add the estimates' columns)
    statistical: bool = False

    #: the benchmark's own default of ``dt_fraction`` (None: the paper's 1/10 of COMMON), for contacts
    #: that need finer steps
    DT_FRACTION: float | None = None

    def all_params(self):
        if self.DT_FRACTION is None:
            return tuple(self.params) + COMMON
        own = self.DT_FRACTION
        return tuple(self.params) + tuple(
            Param("dt_fraction", own, q.unit, q.doc.replace("paper: 1/10", f"here {own:g}"), q.kind, low=q.low,
                  low_open=q.low_open) if q.name == "dt_fraction" else q for q in COMMON)

    def resolve(self, overrides: dict, engine=None) -> dict:
        """Every parameter resolved: defaults, then ``overrides`` (parsed and range-checked). With
        an ``engine`` (module or name), the parameters left to the engine (``integrator``, and
        ``tensile``, ``lever_arm`` and ``history`` where a benchmark has them) take that engine's own choice, and the engine's own
        options (``Engine.options``, such as LAMMPS' ``ranks``) are accepted and kept."""
        known = {p.name: p for p in self.all_params()}
        if isinstance(engine, str):
            engine = get_engine(engine)
        options = dict(getattr(engine, "options", None) or {}) if engine is not None else {}
        for name in overrides:
            if name not in known and name not in options:
                raise UnknownNameError(f"parameter of {self.name}", name, {**known, **options})
        if overrides.get("dt") not in (None, "", "none", "auto") and "dt_fraction" in overrides:
            raise ParameterError("dt_fraction", overrides["dt_fraction"], f"unset when dt is given (dt = "
                                 f"{overrides['dt']})", "give dt or dt_fraction, not both")
        out = {}
        for name, p in known.items():
            out[name] = p.convert(overrides[name]) if name in overrides else p.default
        if engine is not None:
            out.update(engine.check_options({k: v for k, v in overrides.items() if k in options and k not in known}))
            if out.get("integrator") is None:
                out["integrator"] = engine.choose_integrator(None)[0]
            if "tensile" in out and out["tensile"] is None:
                out["tensile"] = getattr(engine, "default_tensile", "tail")
            caps = getattr(engine, "capabilities", None)
            for name in ("lever_arm", "history"):
                if name in out and out[name] is None and caps is not None:
                    out[name] = getattr(caps, name)[0]
            if caps is not None:
                self.engine_defaults(out, caps)
        self.check(out)
        return out

    def engine_defaults(self, p: dict, capabilities) -> None:
        """Fill, in place, the parameters of ``p`` left unset that take an engine's own choice from its
        ``capabilities`` (:class:`fiberdem.engines.base.Capabilities`) beyond the common ones."""

    def check(self, p: dict) -> None:
        """Cross-parameter checks (after each parameter's own range)."""

    def check_reference(self, scene, p: dict, given: dict | None = None, allow_large: bool | None = None) -> None:
        """The cost of the references, checked before the run (a benchmark whose exact reference is
        a long solve refuses it here, in one line, as the run's own cost is refused); default: none."""

    def build(self, p: dict):
        raise NotImplementedError

    def plan(self, scene, p: dict) -> dict:
        """The run: ``{"dt": ..., "steps": ..., "record_every": ...}``."""
        raise NotImplementedError

    def measure(self, result, scene, p: dict) -> dict:
        raise NotImplementedError

    def references(self, p: dict) -> tuple[dict, dict]:
        """``(reference, reference_discrete)``, dicts with the keys of :meth:`measure`."""
        raise NotImplementedError

    def rel_error(self, measured: dict, reference: dict, p: dict) -> dict:
        return {k: (measured[k] - reference[k]) / abs(reference[k]) for k in measured}

    def motion_scale(self, quantity: str, p: dict, reference: float) -> tuple[float, str]:
        """``(scale, what)``: the scale of the motion that the observable ``quantity`` measures, in its
        unit, and what that scale is (a phrase that follows a number: "of |V-|"). Two engines'
        values of one case are compared on it (the study's agreement table: the difference over the
        scale). Default: the magnitude of the ``reference`` value, the scale of :meth:`rel_error`; a
        benchmark whose reference can be far smaller than the motion (a creep of nanometres of a body
        that travels a metre) names a scale of the motion instead."""
        return abs(reference), f"of the reference {quantity}"

    def claims(self, df):
        """The paper's claims checked on a sweep table of this benchmark: a DataFrame with the
        columns of :data:`fiberdem.benchmarks._claims.COLUMNS`, one row per claim and variant, or
        None when the benchmark makes no claim (helpers in :mod:`fiberdem.benchmarks._claims`)."""
        return None


#: The tangential contact's conventions as benchmark parameters (unset: the engine's own; the native
#: engine's is Eq. 5's lever arm r and a history that turns with the normal).
CONVENTIONS = (
    Param("lever_arm", None, "", "where the tangential contact acts on a sphere (contact.lever_arm): radius "
          "(Eq. 5), radius-velocity (LAMMPS), half-overlap (LIGGGHTS), contact-point (YADE); unset: the engine's "
          "own", str, choices=("radius", "radius-velocity", "half-overlap", "contact-point"), optional=True),
    Param("history", None, "", "how a sphere-sphere history follows its turning normal (contact.history): "
          "rotate (LAMMPS), project (LIGGGHTS), first-order (YADE); unset: the engine's own", str,
          choices=("rotate", "project", "first-order"), optional=True),
)


def _benchmark_classes(module):
    """The :class:`Benchmark` subclasses a module defines (not those it imports), with a name."""
    import inspect

    return [obj for _, obj in inspect.getmembers(module, inspect.isclass)
            if issubclass(obj, Benchmark) and obj is not Benchmark and obj.__module__ == module.__name__
            and obj.name]


@functools.lru_cache(maxsize=1)
def _registry() -> dict:
    """Every benchmark of this package, discovered: each module ``fiberdem/benchmarks/<name>.py``
    (not ``_``-prefixed) that defines a :class:`Benchmark` subclass with a ``name``. Ordered by
    ``order``, then name. Two benchmarks of one name are a packaging error."""
    import importlib
    import pkgutil

    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for cls in _benchmark_classes(module):
            if cls.name in found:
                raise RuntimeError(f"two benchmarks are called {cls.name!r}: {found[cls.name].__module__} "
                                   f"and {module.__name__}")
            found[cls.name] = cls
    ordered = sorted(found.values(), key=lambda cls: (cls.order, cls.name))
    return {cls.name: _alone.get(cls.name) or cls() for cls in ordered}


#: Benchmarks found alone (:func:`_find_alone`) before the registry was built: the registry keeps them.
_alone: dict = {}


def _find_alone(name: str) -> Benchmark | None:
    """The benchmark ``name`` from the module named after it (``stiff-string``: ``stiff_string.py``), without
    importing every other module (a command that runs one benchmark then starts without the others'
    imports: scipy.stats, pandas); None where that module does not define it (the registry then looks
    in every module)."""
    import importlib
    import importlib.util

    if name in _alone:
        return _alone[name]
    module_name = f"{__name__}.{name.replace('-', '_')}"
    if not re.fullmatch(r"[a-z][a-z0-9-]*", name) or importlib.util.find_spec(module_name) is None:
        return None
    classes = [cls for cls in _benchmark_classes(importlib.import_module(module_name)) if cls.name == name]
    if len(classes) != 1:
        return None
    _alone[name] = classes[0]()
    return _alone[name]


def benchmark_names() -> tuple[str, ...]:
    """The names of every discovered benchmark, in listing order."""
    return tuple(_registry())


def __getattr__(name):
    # ``BENCHMARKS``: the discovered names, computed on first use (the modules import this package)
    if name == "BENCHMARKS":
        return benchmark_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def get_benchmark(name: str) -> Benchmark:
    if _registry.cache_info().currsize == 0:  # not yet discovered: the benchmark's own module first
        found = _find_alone(name)
        if found is not None:
            return found
    reg = _registry()
    if name not in reg:
        raise UnknownNameError("benchmark", name, reg)
    return reg[name]


def run_case(benchmark: str, engine: str = "native", run_dir=None, check_stability: bool = True,
             keep_run: bool | None = None, allow_large: bool | None = None, **overrides) -> dict:
    """Build, run and measure one case of ``benchmark`` in ``engine``; see the module docstring.
    Its cost is checked before the run (:func:`check_cost`; ``allow_large`` lifts the budgets)."""
    bench = get_benchmark(benchmark)
    eng = get_engine(engine)
    p = bench.resolve(overrides, engine=eng)
    scene = bench.build(p)
    steps = bench.plan(scene, p)
    bench.check_reference(scene, p, given=overrides, allow_large=allow_large)
    options = {k: p[k] for k in eng.options if k in p}
    plan = make_plan(scene, eng, dt=steps["dt"], steps=steps["steps"], record_every=steps["record_every"],
                     integrator=p["integrator"], check_stability=check_stability, options=options)
    result = run_plan(scene, eng, plan, run_dir=run_dir, keep_run=keep_run, given=overrides,
                      allow_large=allow_large)
    measured, stats = _estimates(bench.measure(result, scene, p))
    import time

    c0 = time.process_time()
    reference, discrete = bench.references(p)
    linear = bench.reference_linear(p) if hasattr(bench, "reference_linear") else discrete
    budget = bench.error_budget(measured, p) if hasattr(bench, "error_budget") else None
    reference_cpu_s = time.process_time() - c0
    params = dict(p)
    params["integrator"] = result.integrator
    return {
        "benchmark": bench.name,
        "engine": engine,
        "engine_version": result.engine_version,
        "integrator": result.integrator,
        "params": params,
        "measured": measured,
        "reference": reference,
        "rel_error": bench.rel_error(measured, reference, p),
        "reference_discrete": discrete,
        "rel_error_discrete": bench.rel_error(measured, discrete, p),
        "reference_linear": linear,
        "rel_error_linear": bench.rel_error(measured, linear, p),
        "error_budget": budget,
        "reference_cpu_s": reference_cpu_s,
        "dt": result.dt,
        "steps": result.steps,
        "wall_s": result.wall_s,
        "loop_s": result.loop_s,
        "us_per_step": result.us_per_step,
        "statistics": stats,
        "fiberdem_version": __version__,
        "git_commit": git_commit(),
        "run_dir": result.run_dir,
    }


def _estimates(measured: dict) -> tuple[dict, dict | None]:
    """``(measured, statistics)``: a benchmark's observables as numbers, and for those it measured as
    a time average (:class:`fiberdem.statistics.Estimate`: the mean, its standard error, the series'
    statistical inefficiency, the samples used) their estimates as plain dicts (None: no such
    observable)."""
    values, stats = {}, {}
    for q, value in measured.items():
        if hasattr(value, "error") and hasattr(value, "mean"):
            values[q] = float(value.mean)
            stats[q] = {k: (float(v) if isinstance(v, (float, np.floating)) else v)
                        for k, v in dataclasses.asdict(value).items()}
        else:
            values[q] = value
    return values, (stats or None)


def reference_cases(engine: str) -> list:
    """The cases of ``reference_inputs/<engine>/``: ``(folder, benchmark, overrides)`` for each
    benchmark's default case (folder: the benchmark's name; ``Benchmark.reference_overrides`` applied) and, for a benchmark with several
    bending formulations, each other formulation (folder ``<benchmark>-<formulation>``), those
    ``engine`` can represent (its ``unsupported(scene)`` is empty)."""
    eng = get_engine(engine)
    unsupported = getattr(eng, "unsupported", None)
    out = []
    for name in benchmark_names():
        bench = get_benchmark(name)
        param = {q.name: q for q in bench.params}.get("bending_model")
        base = dict(bench.reference_overrides)
        variants = [(name, base)]
        if param is not None:
            variants += [(f"{name}-{m}", {**base, "bending_model": m}) for m in param.choices if m != param.default]
        for folder, over in variants:
            scene = bench.build(bench.resolve(over, engine=eng))
            if unsupported is None or not unsupported(scene):
                out.append((folder, name, over))
    return out


def write_reference_inputs(engine: str, root=None) -> list:
    """Write each case of :func:`reference_cases`, as ``engine`` would run it, into
    ``root/<folder>/`` (default ``reference_inputs/<engine>/``) with the engine's ``write_inputs``;
    return the folders. ``make reference-inputs`` calls this for every engine that writes input
    files."""
    from pathlib import Path

    eng = get_engine(engine)
    root = Path(root) if root is not None else REFERENCE_INPUTS / engine
    folders = []
    for folder, name, over in reference_cases(engine):
        bench = get_benchmark(name)
        p = bench.resolve(over, engine=eng)
        scene = bench.build(p)
        plan = bench.plan(scene, p)
        eng.write_inputs(scene, root / folder, plan["dt"], plan["steps"], plan["record_every"])
        folders.append(root / folder)
    return folders


__all__ = ["BENCHMARKS", "Benchmark", "COMMON", "Param", "benchmark_names", "check_cost", "estimate_cost",
           "get_benchmark", "reference_cases", "run_case",
           "write_reference_inputs"]
