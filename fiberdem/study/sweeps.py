"""Sweeps as data: one TOML file per sweep in ``fiberdem/sweeps/``.

A sweep file holds::

    benchmark = "taut-string"          # a name of fiberdem.benchmarks.BENCHMARKS
    title = "..."
    cpu_time = true                    # each record also holds cpu_s (optional; runner.run_one)
    engines = ["native", "liggghts"]   # engines that run it with their own defaults (optional; default:
                                       # every engine of fiberdem/engines/), besides its [variants]
    [params]                           # overrides shared by every case (optional)
    [grid]                             # the cases: Cartesian product, the last list varying fastest
    amplitude = [0.001, 0.01]
    n_particles = [13, 25]
    [quick.grid]                       # QUICK=1: these lists replace the ones of [grid]
    n_particles = [13]
    [variants.native]                  # engine variants: label <engine> or <engine>-<suffix>
    [variants.native-vv]
    params = { integrator = "velocity-verlet" }   # the variant's own overrides
    [variants.yade.grid]               # the values of [grid] this variant runs (default: all)
    n_particles = [13, 25]
    [variants.yade.quick.grid]         # QUICK=1: these lists replace the ones of its [grid]
    n_particles = [13]
    [figure]                           # the generic error figure (optional)
    x = "n_particles"                  # its axis (default: the grid axis with the most values)
    [analytic.grid]                    # references on a fine grid (no run), lists or ranges:
    angle_deg = { start = 0.0, stop = 89.5, step = 0.5 }          # stop included
    amplitude = { start = 0.001, stop = 0.1, num = 41, scale = "log" }

Each case is checked by the benchmark (:meth:`~fiberdem.benchmarks.Benchmark.resolve`) when the
sweep is expanded, so a bad sweep file fails before any run, naming the parameter. A case's id is
its grid values plus a hash of every parameter as the run will use it (resolved for its engine):
change a default, a shared parameter or a variant's override and the case gets a new id (and a new
run); the id never depends on timing.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from itertools import product

from .. import paths
from ..benchmarks import get_benchmark
from ..engines import ENGINES
from ..errors import ParameterError, UnknownNameError

_TOP_KEYS = {"benchmark", "title", "params", "grid", "quick", "variants", "analytic", "figure", "cpu_time",
             "engines"}
_VARIANT_KEYS = ("params", "note", "grid", "quick")


@dataclass(frozen=True)
class Variant:
    """One engine configuration of a sweep: ``label`` (``<engine>`` or ``<engine>-<suffix>``),
    the ``engine`` name, the variant's own parameter ``overrides`` and its restriction of the grid
    (``grid``, and ``quick_grid`` replacing its lists in QUICK mode): the values of the sweep's
    grid this variant runs, per key (an expensive engine runs a subset)."""

    label: str
    engine: str
    overrides: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    quick_grid: dict = field(default_factory=dict)

    def runs(self, point: dict, quick: bool = False) -> bool:
        """Whether the grid ``point`` is within this variant's restriction."""
        limits = {**self.grid, **(self.quick_grid if quick else {})}
        return all(point[k] in vals for k, vals in limits.items() if k in point)


@dataclass(frozen=True)
class Case:
    """One run of a sweep: JSON-ready (it is what an executor ships to a worker)."""

    sweep: str
    variant: str
    engine: str
    benchmark: str
    case_id: str
    overrides: dict  # what the sweep sets (shared params, grid point, variant overrides)
    point: dict  # the grid point alone
    cpu_time: bool = False  # the sweep's cpu_time: the record also holds cpu_s

    def spec(self) -> dict:
        out = {"sweep": self.sweep, "variant": self.variant, "engine": self.engine,
               "benchmark": self.benchmark, "case_id": self.case_id, "overrides": dict(self.overrides),
               "point": dict(self.point)}
        if self.cpu_time:
            out["cpu_time"] = True
        return out


def engine_of(label: str) -> str:
    """The engine a variant label names: ``native-vv`` -> ``native``."""
    engine = label.split("-", 1)[0]
    if engine not in ENGINES:
        raise UnknownNameError("engine of variant", label, ENGINES)
    return engine


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def case_id(point: dict, benchmark: str, engine: str, resolved: dict) -> str:
    """``<key>-<value>__...__<hash8>``: readable grid values plus a hash of every resolved
    parameter (so a changed default or override is a different case)."""
    blob = json.dumps({"benchmark": benchmark, "engine": engine, "params": resolved}, sort_keys=True)
    digest = hashlib.sha1(blob.encode()).hexdigest()[:8]
    readable = "__".join(f"{k}-{_fmt(v)}" for k, v in point.items())
    return f"{readable}__{digest}" if readable else digest


def expand_axis(name: str, spec) -> list:
    """A grid axis: a list, or a range ``{start, stop, step}`` (stop included) or
    ``{start, stop, num, scale = "linear" | "log"}``."""
    if isinstance(spec, list):
        if not spec:
            raise ParameterError(name, spec, "a non-empty list of values")
        return list(spec)
    if not isinstance(spec, dict) or not {"start", "stop"} <= set(spec):
        raise ParameterError(name, spec, "a list or a range {start, stop, step} / {start, stop, num}")
    start, stop = spec["start"], spec["stop"]
    if "step" in spec:
        step = spec["step"]
        if step <= 0 or stop < start:
            raise ParameterError(name, spec, "step > 0 and stop >= start")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        vals = [start + k * step for k in range(n)]
        return [int(v) if all(isinstance(x, int) for x in (start, step)) else round(v, 12) for v in vals]
    num = int(spec.get("num", 0))
    if num < 2:
        raise ParameterError(f"{name}.num", spec.get("num"), "an integer >= 2")
    if spec.get("scale", "linear") == "log":
        if start <= 0 or stop <= 0:
            raise ParameterError(name, spec, "start > 0 and stop > 0 on a log scale")
        a, b = math.log10(start), math.log10(stop)
        return [float(f"{10 ** (a + (b - a) * k / (num - 1)):.12g}") for k in range(num)]
    return [float(f"{start + (stop - start) * k / (num - 1):.12g}") for k in range(num)]


def grid_points(grid: dict) -> list[dict]:
    axes = [(k, expand_axis(k, v)) for k, v in grid.items()]
    return [dict(zip([k for k, _ in axes], vals)) for vals in product(*[v for _, v in axes])]


@dataclass
class Sweep:
    """A sweep file, parsed: see the module docstring."""

    name: str
    benchmark: str
    title: str
    params: dict
    grid: dict
    quick_grid: dict
    variants: dict  # label -> Variant, in file order
    analytic_grid: dict
    figure: dict = field(default_factory=dict)  # [figure]: x = the grid key of the generic figure
    cpu_time: bool = False  # records also hold cpu_s (CPU seconds of the case)

    def cases(self, quick: bool = False, variants=None) -> list[Case]:
        """Every case, in a fixed order: variants in file order, then the grid (last axis fastest).
        Each is resolved by the benchmark here, so a bad value fails before any run."""
        bench = get_benchmark(self.benchmark)
        grid = dict(self.grid)
        if quick:
            grid.update(self.quick_grid)
        out = []
        for label, var in self.variants.items():
            if variants is not None and label not in variants:
                continue
            for point in grid_points(grid):
                if not var.runs(point, quick):
                    continue
                overrides = {**self.params, **point, **var.overrides}
                try:
                    resolved = resolve(bench, overrides, var.engine)
                except ParameterError as exc:
                    raise ParameterError(exc.name, exc.value, exc.allowed,
                                         f"in sweep {paths.sweep_file(self.name)}, variant {label}") from None
                out.append(Case(self.name, label, var.engine, self.benchmark,
                                case_id(point, self.benchmark, var.engine, resolved), overrides, point,
                                self.cpu_time))
        return out

    def analytic_points(self) -> list[dict]:
        """Parameter sets of the fine-grid reference table (shared params + analytic grid)."""
        return [{**self.params, **pt} for pt in grid_points(self.analytic_grid)] if self.analytic_grid else []


def resolve(bench, overrides: dict, engine: str) -> dict:
    """Every parameter as the run in ``engine`` will use it (the engine's own choices, such as its
    integrator, filled in); without the engine's adapter, the engine-neutral resolution."""
    try:
        return bench.resolve(overrides, engine=engine)
    except ImportError:
        return bench.resolve(overrides)


def _figure(data: dict, grid: dict, path) -> dict:
    fig = dict(data.get("figure", {}))
    unknown = set(fig) - {"x"}
    if unknown:
        raise UnknownNameError(f"key of [figure] in {path}", sorted(unknown)[0], ("x",))
    if "x" in fig and fig["x"] not in grid:
        raise ParameterError("figure.x", fig["x"], f"a key of [grid] ({', '.join(grid)})", f"in {path}")
    return fig


def sweep_names() -> list[str]:
    return sorted(p.stem for p in paths.SWEEPS.glob("*.toml"))


def load(name: str) -> Sweep:
    """The sweep ``fiberdem/sweeps/<name>.toml``, checked."""
    path = paths.sweep_file(name)
    if not path.exists():
        raise UnknownNameError("sweep", name, sweep_names())
    with open(path, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError("sweep file", str(path), "valid TOML", str(exc)) from None
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise UnknownNameError(f"key of sweep file {path}", sorted(unknown)[0], _TOP_KEYS)
    if "benchmark" not in data:
        raise ParameterError("benchmark", None, "a benchmark name", f"set it in {path}")
    get_benchmark(data["benchmark"])
    grid = data.get("grid", {})
    quick_grid = data.get("quick", {}).get("grid", {})
    for key in quick_grid:
        if key not in grid:
            raise ParameterError(f"quick.grid.{key}", quick_grid[key], f"a key of [grid] ({', '.join(grid)})",
                                 f"in {path}")
    variants = {}
    for label, body in data.get("variants", {}).items():
        extra = set(body) - set(_VARIANT_KEYS)
        if extra:
            raise UnknownNameError(f"key of variant {label} in {path}", sorted(extra)[0], _VARIANT_KEYS)
        limits = body.get("grid", {})
        quick_limits = body.get("quick", {}).get("grid", {})
        for where, keys in ((f"variants.{label}.grid", limits), (f"variants.{label}.quick.grid", quick_limits)):
            for key in keys:
                if key not in grid:
                    raise ParameterError(f"{where}.{key}", keys[key], f"a key of [grid] ({', '.join(grid)})",
                                         f"in {path}")
        variants[label] = Variant(label, engine_of(label), dict(body.get("params", {})), dict(limits),
                                  dict(quick_limits))
    # every engine runs the sweep: those without a variant table of their own get a plain one (their
    # own defaults), unless `engines` lists which do
    auto = data.get("engines", list(ENGINES))
    if not isinstance(auto, list) or not all(isinstance(e, str) for e in auto):
        raise ParameterError("engines", auto, "a list of engine names (default: every engine)", f"in {path}")
    for engine in auto:
        if engine not in ENGINES:
            raise UnknownNameError(f"engine in `engines` of {path}", engine, ENGINES)
        if not any(v.engine == engine for v in variants.values()):
            variants[engine] = Variant(engine, engine)
    if not variants:
        raise ParameterError("variants", None, "at least one [variants.<engine>] table", f"in {path}")
    return Sweep(name, data["benchmark"], data.get("title", name), dict(data.get("params", {})), grid,
                 quick_grid, variants, data.get("analytic", {}).get("grid", {}), _figure(data, grid, path),
                 bool(data.get("cpu_time", False)))
