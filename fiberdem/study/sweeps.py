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


#: At most this many values on one axis and cases in one grid (counted before anything is built).
MAX_AXIS = 100_000
MAX_GRID = 100_000
_RANGE_KEYS = ("start", "stop", "step", "num", "scale")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def axis_length(name: str, spec) -> int:
    """How many values the axis ``spec`` expands to, counted without building them;
    :class:`ParameterError` (naming ``name``, the key path) for a malformed axis."""
    if isinstance(spec, list):
        if not spec:
            raise ParameterError(name, spec, "a non-empty list of values")
        return len(spec)
    if not isinstance(spec, dict):
        raise ParameterError(name, spec, "a list of values or a range {start, stop, step} / {start, stop, num}")
    extra = sorted(set(spec) - set(_RANGE_KEYS))
    if extra:
        raise UnknownNameError(f"key of the range {name}", extra[0], _RANGE_KEYS)
    for key in ("start", "stop"):
        if key not in spec:
            raise ParameterError(f"{name}.{key}", None, "a number (a range needs start and stop)")
        if not _is_number(spec[key]):
            raise ParameterError(f"{name}.{key}", spec[key], "a finite number")
    if ("step" in spec) == ("num" in spec):
        raise ParameterError(name, spec, "a range with either step or num (not both, not neither)")
    start, stop = spec["start"], spec["stop"]
    if "step" in spec:
        step = spec["step"]
        if not _is_number(step) or step <= 0:
            raise ParameterError(f"{name}.step", step, "a number > 0")
        if stop < start:
            raise ParameterError(f"{name}.stop", stop, f"stop >= start = {start}")
        if "scale" in spec:
            raise ParameterError(f"{name}.scale", spec["scale"], "unset with step (scale goes with num)")
        n = math.floor((stop - start) / step + 1e-9) + 1
    else:
        num = spec["num"]
        if not (isinstance(num, int) and not isinstance(num, bool)) or num < 2:
            raise ParameterError(f"{name}.num", num, "an integer >= 2")
        scale = spec.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise ParameterError(f"{name}.scale", scale, "'linear' or 'log'")
        if scale == "log" and (start <= 0 or stop <= 0):
            raise ParameterError(name, spec, "start > 0 and stop > 0 on a log scale")
        n = num
    if n > MAX_AXIS:
        raise ParameterError(name, spec, f"a range of at most {MAX_AXIS} values (this one has {n:.4g})",
                             "use a larger step or a smaller num")
    return int(n)


def expand_axis(name: str, spec) -> list:
    """A grid axis: a list, or a range ``{start, stop, step}`` (stop included) or
    ``{start, stop, num, scale = "linear" | "log"}``; its length is counted (:func:`axis_length`)
    before it is built."""
    n = axis_length(name, spec)
    if isinstance(spec, list):
        return list(spec)
    start, stop = spec["start"], spec["stop"]
    if "step" in spec:
        step = spec["step"]
        vals = [start + k * step for k in range(n)]
        return [int(v) if all(isinstance(x, int) for x in (start, step)) else round(v, 12) for v in vals]
    num = n
    if spec.get("scale", "linear") == "log":
        a, b = math.log10(start), math.log10(stop)
        return [float(f"{10 ** (a + (b - a) * k / (num - 1)):.12g}") for k in range(num)]
    return [float(f"{start + (stop - start) * k / (num - 1):.12g}") for k in range(num)]


def grid_size(grid: dict, where: str = "grid") -> int:
    """How many points the Cartesian product of ``grid`` has, counted without building it;
    :class:`ParameterError` beyond :data:`MAX_GRID` (``where``: the table's key path)."""
    total = 1
    for k, v in grid.items():
        total *= axis_length(f"{where}.{k}", v)
    if total > MAX_GRID:
        raise ParameterError(where, f"{total} points", f"a grid of at most {MAX_GRID} points",
                             "use fewer values per axis")
    return total


def grid_points(grid: dict, where: str = "grid") -> list[dict]:
    """The Cartesian product of the axes of ``grid`` (the last fastest), counted before it is built
    (:func:`grid_size`); ``where`` is the table's key path for the messages."""
    grid_size(grid, where)
    axes = [(k, expand_axis(f"{where}.{k}", v)) for k, v in grid.items()]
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
                except UnknownNameError as exc:
                    raise _in_file(exc, f"sweep {paths.sweep_file(self.name)}, variant {label}") from None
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


def _table(where: str, value, keys=None) -> dict:
    """``value`` if it is a TOML table (whose keys are among ``keys``, if given), else the one-line
    error naming the key path ``where``."""
    if not isinstance(value, dict):
        raise ParameterError(where, value, "a table (" + ("keys " + ", ".join(keys) if keys else "name = value")
                             + ")")
    if keys is not None:
        extra = sorted(set(value) - set(keys))
        if extra:
            raise UnknownNameError(f"key of [{where}]", extra[0], keys)
    return value


def _check_value(bench, where: str, key: str, value) -> None:
    """A value of a benchmark parameter as the file gives it: a string for a string parameter, a
    number (not a boolean, not a string) for a numeric one; the range is the benchmark's
    (:meth:`~fiberdem.benchmarks.Benchmark.resolve`, when the cases are expanded)."""
    param = {q.name: q for q in bench.all_params()}.get(key)
    if param is None:
        return  # an engine option or an unknown name: resolve() names it
    if param.kind is str:
        ok = isinstance(value, str)
    else:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok:
        raise ParameterError(where, value, param.allowed() + (" (a string)" if param.kind is str else
                                                              " (a number, not a string or a boolean)"))


def _check_params(bench, where: str, table) -> dict:
    for key, value in _table(where, table).items():
        _check_value(bench, f"{where}.{key}", key, value)
    return dict(table)


def _check_grid(bench, where: str, table) -> dict:
    for key, spec in _table(where, table).items():
        axis_length(f"{where}.{key}", spec)
        if isinstance(spec, list):
            seen = []
            for i, v in enumerate(spec):
                _check_value(bench, f"{where}.{key}[{i}]", key, v)
                if v in seen:
                    raise ParameterError(f"{where}.{key}[{i}]", v, "a value not already in the list "
                                         "(a repeated value would be one case computed twice)")
                seen.append(v)
    return dict(table)


def _in_file(exc: Exception, path) -> Exception:
    """``exc`` with ``in <path>`` added to its message (once)."""
    msg = str(exc)
    if str(path) not in msg:
        exc.args = (f"{msg}; in {path}" if isinstance(exc, ParameterError) else f"{msg} (in {path})",)
    return exc


def load(name: str) -> Sweep:
    """The sweep ``fiberdem/sweeps/<name>.toml``, checked key by key: every error is one line naming
    the file, the key path, the value and what is allowed."""
    path = paths.sweep_file(name)
    if not path.exists():
        raise UnknownNameError("sweep", name, sweep_names())
    with open(path, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError("sweep file", str(path), "valid TOML", str(exc)) from None
        except RecursionError:
            raise ParameterError("sweep file", str(path), "valid TOML",
                                 "nested too deeply to read (beyond Python's recursion limit)") from None
        except ValueError:  # an integer of more than 4300 digits
            raise ParameterError("sweep file", str(path), "valid TOML",
                                 "an integer of more than 4300 digits") from None
    try:
        return _load(name, data, path)
    except (ParameterError, UnknownNameError) as exc:
        raise _in_file(exc, path) from None


def _load(name: str, data: dict, path) -> Sweep:
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise UnknownNameError("key of the sweep file", sorted(unknown)[0], _TOP_KEYS)
    if "benchmark" not in data:
        raise ParameterError("benchmark", None, "a benchmark name", "set it in the file")
    if not isinstance(data["benchmark"], str):
        raise ParameterError("benchmark", data["benchmark"], "a benchmark name (a string)")
    bench = get_benchmark(data["benchmark"])
    for key, kind in (("title", str), ("cpu_time", bool)):
        if key in data and not isinstance(data[key], kind):
            raise ParameterError(key, data[key], "a string" if kind is str else "true or false")
    params = _check_params(bench, "params", data.get("params", {}))
    grid = _check_grid(bench, "grid", data.get("grid", {}))
    grid_size(grid, "grid")
    both = sorted(set(params) & set(grid))
    if both:
        raise ParameterError(f"params.{both[0]}", params[both[0]], "a parameter set in [params] or in [grid], "
                             "not both")
    quick_grid = _check_grid(bench, "quick.grid", _table("quick", data.get("quick", {}), ("grid",)).get("grid", {}))
    for key in quick_grid:
        if key not in grid:
            raise ParameterError(f"quick.grid.{key}", quick_grid[key], f"a key of [grid] ({', '.join(grid)})")
    variants = {}
    for label, body in _table("variants", data.get("variants", {})).items():
        body = _table(f"variants.{label}", body, _VARIANT_KEYS)
        if "note" in body and not isinstance(body["note"], str):
            raise ParameterError(f"variants.{label}.note", body["note"], "a string")
        overrides = _check_params(bench, f"variants.{label}.params", body.get("params", {}))
        for key in overrides:
            if key in grid:
                raise ParameterError(f"variants.{label}.params.{key}", overrides[key],
                                     "a parameter that is not a [grid] axis (restrict the axis with "
                                     f"[variants.{label}.grid] instead)")
        limits = _check_grid(bench, f"variants.{label}.grid", body.get("grid", {}))
        quick_limits = _check_grid(bench, f"variants.{label}.quick.grid",
                                   _table(f"variants.{label}.quick", body.get("quick", {}), ("grid",)).get("grid", {}))
        for where, keys in ((f"variants.{label}.grid", limits), (f"variants.{label}.quick.grid", quick_limits)):
            for key in keys:
                if key not in grid:
                    raise ParameterError(f"{where}.{key}", keys[key], f"a key of [grid] ({', '.join(grid)})")
        variants[label] = Variant(label, engine_of(label), overrides, limits, quick_limits)
    # every engine runs the sweep: those without a variant table of their own get a plain one (their
    # own defaults), unless `engines` lists which do
    auto = data.get("engines", list(ENGINES))
    if not isinstance(auto, list) or not all(isinstance(e, str) for e in auto):
        raise ParameterError("engines", auto, "a list of engine names (default: every engine)")
    for engine in auto:
        if engine not in ENGINES:
            raise UnknownNameError("engine in `engines`", engine, ENGINES)
        if not any(v.engine == engine for v in variants.values()):
            variants[engine] = Variant(engine, engine)
    if not variants:
        raise ParameterError("variants", None, "at least one [variants.<engine>] table")
    analytic = _check_grid(bench, "analytic.grid",
                           _table("analytic", data.get("analytic", {}), ("grid",)).get("grid", {}))
    grid_size(analytic, "analytic.grid")
    _table("figure", data.get("figure", {}), ("x",))
    return Sweep(name, data["benchmark"], data.get("title", name), params, grid, quick_grid, variants, analytic,
                 _figure(data, grid, path), bool(data.get("cpu_time", False)))
