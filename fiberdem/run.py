"""One home for a run: the plan made once, its checks made once, and the call of the engine.

Every front end (``fiberdem run`` through :func:`fiberdem.benchmarks.run_case`, ``simulate``,
``compare``, the study's runner, ``stability``, ``bench`` and the warm-up) runs a scene the same way:

>>> from fiberdem import run                                                      # doctest: +SKIP
>>> plan = run.make_plan(scene, "lammps", dt=1e-5, steps=1000, options={"ranks": 2})  # doctest: +SKIP
>>> result = run.run(scene, "lammps", plan)                                       # doctest: +SKIP

:class:`Plan` is frozen: the time step, the steps, the record interval, the integrator (chosen for
the engine by :meth:`~fiberdem.engines.base.Engine.choose_integrator`, the one place where a default
integrator is chosen), the time limit and the engine's own options (LAMMPS' ``ranks``, ...), each
checked when the plan is made. :func:`run` then checks what concerns the scene once (its validation,
the engine's :meth:`~fiberdem.engines.base.Engine.unsupported`, the stable time step, the cost budget)
and calls the engine's :meth:`~fiberdem.engines.base.Engine.run_checked`, which checks nothing again.

The cost budget of one run (:func:`check_cost`) lives here too: at most :data:`MAX_STEPS` steps and
:func:`memory_budget` bytes of records, both before anything is allocated.
"""

from __future__ import annotations

import math
import os
import re
import sys
import threading
import time
from dataclasses import dataclass, field

from .engines import get_engine
from .engines.base import Engine, RunResult
from .errors import ParameterError

#: The budget of one run, checked by :func:`check_cost` before anything is allocated: at most this
#: many steps (a native chain of 25 spheres steps about 2e7 times a second: 1e9 steps is about a
#: minute there and hours in an external engine), raised with ``$FIBERDEM_MAX_STEPS``.
MAX_STEPS = 10**9
#: Bytes a run holds per sphere and record: position and velocity (2 floats each) and the angular
#: velocity, 8 bytes each, four times over (the engine's records, the result, and an external
#: engine's dump as text and parsed). The budget is half the machine's RAM (``$FIBERDEM_MAX_MEMORY``,
#: bytes).
BYTES_PER_RECORD = 5 * 8 * 4
MAX_STEPS_ENV = "FIBERDEM_MAX_STEPS"
MAX_MEMORY_ENV = "FIBERDEM_MAX_MEMORY"
#: ``1``: lift both budgets (also ``fiberdem run --allow-large`` and ``run_case(allow_large=True)``)
ALLOW_LARGE_ENV = "FIBERDEM_ALLOW_LARGE"
#: a run that lasts longer than this (s) prints a line on stderr, then every PROGRESS_EVERY_S seconds
PROGRESS_AFTER_S = 3.0
PROGRESS_EVERY_S = 10.0

_NUMBER_TEXT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")


def steps_for(duration: float, dt: float) -> int:
    """The steps of a run of ``duration`` seconds at ``dt``: the duration rounded up to a whole step
    (a duration within 1e-9 of a step count is that count), at least one."""
    return max(1, int(math.ceil(duration / dt - 1e-9)))


@dataclass(frozen=True)
class Plan:
    """A run's settings, checked when made (:func:`make_plan`) and never changed after.

    Attributes
    ----------
    dt : float, s
    steps : int >= 0
    record_every : int >= 0, steps between records (0: the first and the last state)
    integrator : the integrator's name, chosen for the engine
    integrator_note : how it was chosen (the engine's own, the one asked for, or the engine's own
        in place of one it lacks)
    time_limit : float or None, s; None: the engine's own estimate (:meth:`Engine.time_limit`)
    check_stability : whether ``dt`` is refused beyond the scene's stable time step
    options : the engine's own options (``Engine.options``), converted
    """

    dt: float
    steps: int
    record_every: int
    integrator: str
    integrator_note: str = ""
    time_limit: float | None = None
    check_stability: bool = True
    options: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return self.steps * self.dt

    def as_dict(self) -> dict:
        """The plan as the plain dict results record (``dt``, ``steps``, ``record_every``, ``integrator``)."""
        return {"dt": self.dt, "steps": self.steps, "record_every": self.record_every,
                "integrator": self.integrator}


def _engine(engine) -> Engine:
    return engine if isinstance(engine, Engine) else get_engine(engine)


def make_plan(scene, engine, *, dt: float, steps: int | None = None, duration: float | None = None,
              record_every: int = 1, integrator: str | None = None, strict_integrator: bool = True,
              time_limit: float | None = None, check_stability: bool = True, options: dict | None = None) -> Plan:
    """The :class:`Plan` of a run of ``scene`` in ``engine`` (a name or an Engine): ``steps``, or
    ``duration`` rounded up to whole steps (:func:`steps_for`); the integrator by
    :meth:`Engine.choose_integrator` (``strict_integrator`` False: one the engine lacks is replaced by
    its own, with a note); ``options`` checked by :meth:`Engine.check_options`; ``time_limit`` > 0."""
    eng = _engine(engine)
    if steps is None:
        if duration is None:
            raise ParameterError("steps", None, "an integer >= 0, or a duration")
        steps = steps_for(duration, dt)
    chosen, note = eng.choose_integrator(integrator, strict=strict_integrator)
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit)
                                       and time_limit > 0):
        raise ParameterError("time_limit", time_limit, "a positive number of seconds")
    return Plan(dt=dt, steps=steps, record_every=record_every, integrator=chosen, integrator_note=note,
                time_limit=time_limit, check_stability=check_stability,
                options=eng.check_options(dict(options or {})))


def parse_options(items, engines) -> dict:
    """``--option NAME=VALUE`` items as ``{name: text}``: each name an option (``Engine.options``) of
    at least one of ``engines`` (names or Engines), each given once. The engine converts the value."""
    engines = [_engine(e) for e in engines]
    known = {name: e for e in engines for name in e.options}
    out = {}
    for item in items or ():
        if "=" not in item or any(ch in item for ch in "\n\r"):
            raise ParameterError("--option", item, "NAME=VALUE on one line")
        name, value = (part.strip() for part in item.split("=", 1))
        if name not in known:
            names = ", ".join(f"{n} ({known[n].name})" for n in sorted(known)) or "none"
            raise ParameterError(f"--option {name}", value, f"an option of {', '.join(e.name for e in engines)}: "
                                 f"{names}")
        if name in out:
            raise ParameterError(f"--option {name}", value, f"one --option {name}=VALUE (it was already set to "
                                 f"{out[name]!r})", "give each option once")
        out[name] = value
    return out


def options_for(engine, options: dict | None) -> dict:
    """The ``options`` that ``engine`` has (``Engine.options``): in a comparison of several engines each
    takes its own."""
    eng = _engine(engine)
    return {k: v for k, v in (options or {}).items() if k in eng.options}


# -- the cost budget --------------------------------------------------------------------------------
def _env_budget(env: str, default: float) -> float:
    text = os.environ.get(env, "").strip()
    if not text:
        return float(default)
    if not _NUMBER_TEXT.fullmatch(text) or not float(text) > 0:
        raise ParameterError(env, text, "a positive number")
    return float(text)


def memory_budget() -> float:
    """Half of this machine's physical memory (bytes), or ``$FIBERDEM_MAX_MEMORY``."""
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        ram = 8 * 2**30
    return _env_budget(MAX_MEMORY_ENV, ram / 2)


def _size(nbytes: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes / 2**10:.3g} KiB"


def estimate_cost(scene, plan) -> dict:
    """``{"steps", "records", "bytes"}`` of a run of ``scene`` by ``plan`` (a :class:`Plan` or a dict
    with ``steps`` and ``record_every``; see :data:`BYTES_PER_RECORD`)."""
    if isinstance(plan, Plan):
        plan = plan.as_dict()
    steps, every = int(plan["steps"]), int(plan["record_every"])
    records = steps // every + 1 if every > 0 else 2
    return {"steps": steps, "records": records, "bytes": float(records) * scene.n_spheres * BYTES_PER_RECORD}


def check_cost(scene, plan, given: dict | None = None, allow_large: bool | None = None) -> dict:
    """:func:`estimate_cost`, refused (:class:`ParameterError`, one line naming the estimate, the
    budget and the parameters ``given``) beyond :data:`MAX_STEPS` steps or :func:`memory_budget` bytes,
    unless ``allow_large`` (default ``$FIBERDEM_ALLOW_LARGE`` = 1)."""
    cost = estimate_cost(scene, plan)
    if allow_large is None:
        allow_large = os.environ.get(ALLOW_LARGE_ENV, "").strip().lower() in ("1", "yes", "true", "on")
    if allow_large:
        return cost
    dt = plan.dt if isinstance(plan, Plan) else plan["dt"]
    given = ", ".join(f"{k} = {v}" for k, v in (given or {}).items()) or "the defaults"
    opt_in = f"or opt in with --allow-large (${ALLOW_LARGE_ENV}=1)"
    max_steps = _env_budget(MAX_STEPS_ENV, MAX_STEPS)
    if cost["steps"] > max_steps:
        raise ParameterError("steps", float(f"{cost['steps']:.4g}"), f"at most {max_steps:.3g} steps per case (${MAX_STEPS_ENV})",
                             f"this case ({given}) needs {cost['steps']:.3g} steps of dt = {dt:.3g} s: "
                             f"shorten the run or raise dt, {opt_in}")
    budget = memory_budget()
    if cost["bytes"] > budget:
        raise ParameterError("memory", _size(cost["bytes"]), f"at most {_size(budget)} (half this machine's RAM; "
                             f"${MAX_MEMORY_ENV})", f"this case ({given}) records {cost['records']:.3g} states of "
                             f"{scene.n_spheres} spheres: fewer spheres or a shorter run, {opt_in}")
    return cost


# -- progress ---------------------------------------------------------------------------------------
class Progress:
    """A line on stderr for a run that lasts longer than :data:`PROGRESS_AFTER_S` seconds, every
    :data:`PROGRESS_EVERY_S` seconds after that (the engines report no fraction done: it says the
    elapsed time and what is running)."""

    def __init__(self, what: str, stream=None, after=PROGRESS_AFTER_S, every=PROGRESS_EVERY_S):
        self.what, self.stream, self.after, self.every = what, stream or sys.stderr, after, every
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self.printed = 0

    def _loop(self):
        t0 = time.perf_counter()
        wait = self.after
        while not self._stop.wait(wait):
            print(f"fiberdem: {self.what}: running for {time.perf_counter() - t0:.0f} s", file=self.stream,
                  flush=True)
            self.printed += 1
            wait = self.every

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        return False


# -- the run ----------------------------------------------------------------------------------------
def check(scene, engine, plan: Plan, given: dict | None = None, allow_large: bool | None = None,
          validated: bool = False) -> Engine:
    """Every check of a run, once, before anything is written or started: the cost budget
    (:func:`check_cost`), then the engine's :meth:`~Engine.prepare` (the scene's validation, the
    integrator, ``dt`` against the stable time step, :meth:`~Engine.unsupported`, the options) and
    its presence (``validated``: the caller validated the scene, a loaded scene file). Returns the engine."""
    eng = _engine(engine)
    check_cost(scene, plan, given, allow_large)
    eng.prepare(scene, dt=plan.dt, steps=plan.steps, integrator=plan.integrator, record_every=plan.record_every,
                check_stability=plan.check_stability, options=plan.options, validated=validated)
    eng.require()
    return eng


def recorded_energy(scene, result):
    """(n_rec,) J: :meth:`Scene.energy` of every record of ``result``; None for a scene with beam bonds
    whose result holds no orientations (``result.angle``, (n_rec, n) rad): their energy needs them."""
    angle = getattr(result, "angle", None)
    if scene.bending.beams.n and angle is None:
        return None
    return scene.energy(result.x, result.v, result.w, angle)


def run(scene, engine, plan: Plan, *, run_dir=None, keep_run: bool | None = None, given: dict | None = None,
        allow_large: bool | None = None, progress: str | bool | None = None, checked: bool = False) -> RunResult:
    """Run ``scene`` in ``engine`` (a name or an Engine) by ``plan``: :func:`check` (unless
    ``checked``: the caller ran it on this scene and plan), then the engine's
    :meth:`~Engine.run_checked`. ``run_dir`` and ``keep_run``: an external engine's run folder
    (:func:`fiberdem.engines.base.keep_run_dir`); ``given``: the parameters the cost budget's error
    names; ``progress``: a :class:`Progress` line on stderr for a long run (True: what runs, in words)."""
    eng = _engine(engine) if checked else check(scene, engine, plan, given, allow_large)
    call = dict(dt=float(plan.dt), steps=int(plan.steps), integrator=plan.integrator, record_every=int(plan.record_every),
                run_dir=run_dir, keep_run=keep_run, time_limit=plan.time_limit, **plan.options)
    if not progress:
        return eng.run_checked(scene, **call)
    what = progress if isinstance(progress, str) else (
        f"{eng.name}, {plan.steps} steps of {plan.dt:.4g} s, {scene.n_spheres} spheres")
    with Progress(what):
        return eng.run_checked(scene, **call)


__all__ = ["ALLOW_LARGE_ENV", "BYTES_PER_RECORD", "MAX_MEMORY_ENV", "MAX_STEPS", "MAX_STEPS_ENV", "Plan",
           "Progress", "check", "check_cost", "estimate_cost", "make_plan", "memory_budget", "options_for", "parse_options", "recorded_energy", "run",
           "steps_for"]
