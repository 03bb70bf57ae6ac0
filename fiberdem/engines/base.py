"""The engine contract: what an engine declares, how a scene it cannot run is refused, and the one
template run of an external engine (check -> write inputs -> execute -> read); the result every
engine returns, whichever engine made it.

An engine is an :class:`Engine` instance named ``ENGINE`` in its own module of
``fiberdem/engines/`` (the registry in :mod:`fiberdem.engines` finds it there). It declares

- ``name``, ``install`` (the exact command that installs it), ``style`` (colour, marker and label of
  its points in every figure);
- :class:`Capabilities`: integrators, end-of-contact conventions, bonds, bond dashpots, friction,
  wall kinds, bonds together with contacts, rigid fibers, member inertia kinds, bending; from them
  :meth:`Engine.unsupported` names the first feature of a scene the engine lacks, as one line, and
  :meth:`Engine.run` refuses that scene before anything is written;
- ``available()`` and ``version()`` (the version probe of an external engine runs under
  :data:`VERSION_TIME_LIMIT`).

An external engine (:class:`ExternalEngine`) implements :meth:`~ExternalEngine.write_inputs`,
:meth:`~ExternalEngine.command` and :meth:`~ExternalEngine.read`; the base class runs them in that
order in a run folder. The command always runs under a time limit (:meth:`Engine.time_limit`: from
the step count and the scene size, or the ``time_limit`` argument, or ``$FIBERDEM_TIME_LIMIT``) under
a guard (:mod:`fiberdem.engines._guard`) that leads a process group of its own, and the whole group
is killed when the limit passes or the run ends, and by the guard when the process that started the
run dies, by SIGKILL too (nothing the engine started outlives it or fiberdem). After a successful
read the run folder is deleted unless
it is kept (``keep_run=True``, ``$FIBERDEM_KEEP_RUNS=1``, or a ``run_dir`` given by the caller); a
failed run keeps it and the error names it.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import EngineError, EngineNotFoundError, InstabilityError, OutputError, ParameterError, SceneError
from ..paths import new_run_dir
from ..physics import LEVER_ARMS as _ARMS
from ..scene import DRUM_KINDS, FRICTION_LIMITS, HISTORY_TURNS, LEVER_ARMS, MEMBER_INERTIA, check_dt

#: Integrator names. ``symplectic-euler`` is the paper's "Euler's method" (semi-implicit: v then x
#: with the new v; YADE's leapfrog is the same scheme); ``velocity-verlet`` is LIGGGHTS' and LAMMPS'.
INTEGRATORS = ("symplectic-euler", "velocity-verlet")

#: End-of-contact conventions of :class:`fiberdem.scene.ContactLaw` (``tensile``).
TENSILE = ("tail", "cutoff")

#: Wall kinds an engine can declare: ``"any"`` (any unit normal) or ``"axis-aligned"`` (+-x, +-y).
WALL_KINDS = ("any", "axis-aligned")

#: Environment variables of the contract.
TIME_LIMIT_ENV = "FIBERDEM_TIME_LIMIT"
KEEP_RUNS_ENV = "FIBERDEM_KEEP_RUNS"

#: Time limit (s) of a version probe.
VERSION_TIME_LIMIT = 30.0

#: The default time limit of a run: ``START_S + SAFETY * steps * (step_s + n * sphere_step_s)`` with
#: the engine's own ``cost`` estimate (s per step, s per sphere and step). Measured: the benchmarks'
#: default cases take 0.04-1.15 times the estimate in their stepping and at most 3.2 s to start (YADE),
#: so a hung engine on a job of an estimated second is stopped after 15 s, a sound one never.
START_S = 10.0
SAFETY = 5.0


def check_integrator(integrator: str, supported=INTEGRATORS) -> str:
    if integrator not in supported:
        raise ParameterError("integrator", integrator, " or ".join(repr(s) for s in supported))
    return integrator


@dataclass
class RunResult:
    """A recorded run: the state of every sphere at the recorded times.

    Attributes
    ----------
    engine, engine_version : str
    integrator : str, one of :data:`INTEGRATORS`
    dt : float, s; steps : int, steps taken
    t : (n_rec,) float, s
    x : (n_rec, n, 2) float, m, sphere centres (members of rigid fibers included)
    v : (n_rec, n, 2) float, m/s
    w : (n_rec, n) float, rad/s, angular velocities about +z
    wall_s : float, whole run in seconds (set-up, start-up and compilation included)
    loop_s : float, the stepping loop alone (s)
    counters : dict, engine-specific counts (contact searches, ...)
    run_dir : str or None, the kept run folder of an external engine (None: the engine writes no
        files, or the folder was deleted after a successful read; see :meth:`Engine.run`)
    angle : (n_rec, n) float or None, rad, the spheres' orientations at the records (the state of
        beam bonds; None where the engine does not report them)
    """

    engine: str
    engine_version: str
    integrator: str
    dt: float
    steps: int
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    wall_s: float = 0.0
    loop_s: float = 0.0
    counters: dict = field(default_factory=dict)
    run_dir: str | None = None
    angle: np.ndarray | None = None

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.loop_s / max(self.steps, 1)


def check_run(scene, integrator, steps, record_every, supported=INTEGRATORS, validate: bool = True) -> str:
    """The checks every run makes before it starts (:meth:`Engine.prepare`): a valid scene, a
    supported ``integrator`` (already chosen: :meth:`Engine.choose_integrator`), ``steps`` and
    ``record_every`` integers >= 0 (``validate`` False: the scene was validated by the caller). Returns
    the integrator's name."""
    if validate:
        scene.validate()
    integrator = check_integrator(integrator, supported)
    if not (isinstance(steps, (int, np.integer)) and steps >= 0):
        raise SceneError("steps", steps, "an integer >= 0")
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 0):
        raise SceneError("record_every", record_every, "an integer >= 0")
    return integrator


def recorded_steps(steps: int, record_every: int) -> np.ndarray:
    """The steps a run records: 0, ``record_every``, 2 ``record_every``, ... <= ``steps``; with
    ``record_every`` = 0 the first and the last (``[0, steps]``, also for ``steps`` = 0)."""
    if record_every > 0:
        return np.arange(0, steps + 1, record_every, dtype=np.int64)
    return np.array([0, steps], dtype=np.int64)


# -- capabilities -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Capabilities:
    """What an engine can represent. ``why`` maps a feature (a field name) to the engine's reason
    for lacking it, quoted by :meth:`Engine.unsupported`.

    Attributes
    ----------
    integrators : names from :data:`INTEGRATORS`
    tensile : end-of-contact conventions from :data:`TENSILE`
    bonds : linear springs between spheres (flexible fibers)
    bond_damping : a dashpot along a bond (``bonds.damping`` > 0)
    friction : tangential contact forces (``contact.friction`` > 0 and ``tangential_stiffness`` > 0)
    friction_limit : the Coulomb limits of :data:`fiberdem.scene.FRICTION_LIMITS` the engine's
        tangential law applies under ``tensile = "tail"`` (``absolute``: mu |F_n|, ``compressive``:
        mu max(F_n, 0)); under ``"cutoff"`` F_n >= 0 and every engine represents both
    lever_arm : the lever-arm conventions of :data:`fiberdem.scene.LEVER_ARMS` the engine's tangential
        contact follows (the first is its own); a scene's convention is accepted where it gives the
        same lever arms on the contacts the scene has (between spheres, at walls)
    history : the ways of :data:`fiberdem.scene.HISTORY_TURNS` a sphere-sphere history follows a
        turning normal in the engine (the first is its own); read only with sphere-sphere friction
    drum : the kinds of rotating drum (:data:`fiberdem.scene.DRUM_KINDS`, ``Drum.kind``) the engine builds:
        the exact circle, or a polygon of facets with one of the two surface velocities
    drum_ramp : a drum that reaches its angular velocity through a ramp (``drum.ramp_time`` > 0);
        False: a constant angular velocity from the start only
    free_inertia : what the inertia of a free sphere may be in a frictional scene (the only scene
        where it acts): ``("any",)`` or member kinds of :data:`fiberdem.scene.MEMBER_INERTIA`
    walls : one of :data:`WALL_KINDS`, or ``"none"``
    bonds_with_contacts : bonds and a contact law in one scene
    rigid_fibers : rigid fibers (one rigid body each)
    member_inertia : member inertia kinds of a rigid fiber (``RigidFiber.member``)
    bending : bending stiffness of flexible fibers (:attr:`fiberdem.scene.Scene.bending`): False,
        or the formulations of :data:`fiberdem.scene.BENDING_MODELS` the engine has
    point_loads : constant forces on spheres (``Scene.point_loads``, e.g. a tip load)
    drag : the viscous settling drag ``Scene.drag`` (a force -gamma m v on every moving sphere)
    """

    integrators: tuple = INTEGRATORS
    tensile: tuple = TENSILE
    bonds: bool = True
    bond_damping: bool = True
    friction: bool = True
    friction_limit: tuple = FRICTION_LIMITS
    lever_arm: tuple = LEVER_ARMS
    history: tuple = HISTORY_TURNS
    drum: tuple = DRUM_KINDS
    drum_ramp: bool = True
    free_inertia: tuple = ("any",)
    walls: str = "any"
    bonds_with_contacts: bool = True
    rigid_fibers: bool = True
    member_inertia: tuple = tuple(MEMBER_INERTIA)
    bending: bool | tuple = False
    point_loads: bool = False
    drag: bool = False
    why: dict = field(default_factory=dict, compare=False)

    def as_dict(self) -> dict:
        """The declared features as plain data (for tables and ``fiberdem list``)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items() if k != "why"}


def _tangential_contacts(scene) -> tuple[bool, bool, bool]:
    """Whether a frictional scene can have tangential contacts between spheres (two spheres not of one
    rigid fiber, with ``contact.sphere_sphere``), at walls and at the drum."""
    body = scene.body_of()
    pairs = bool(scene.contact.sphere_sphere and scene.n_spheres > 1
                 and not (len(scene.rigid_fibers) == 1 and np.all(body >= 0)))
    return pairs, bool(scene.walls), getattr(scene, "drum", None) is not None


def _same_arms(a: str, b: str, pairs: bool, walls: bool, drum: bool = False) -> bool:
    """Whether the lever-arm conventions ``a`` and ``b`` give the same lever arms on a scene's
    tangential contacts (between spheres: ``pairs``; at walls: ``walls``; at the drum: ``drum``)."""
    ca, cb = _ARMS[a], _ARMS[b]
    return ((not pairs or ca[:2] == cb[:2]) and (not walls or ca[2:4] == cb[2:4])
            and (not drum or ca[4:6] == cb[4:6]))


def _axis_aligned(normal) -> bool:
    nx, ny = (float(c) for c in normal)
    return (abs(nx) == 1.0 and ny == 0.0) or (abs(ny) == 1.0 and nx == 0.0)


def _inertia_kind(mass, radius, inertia) -> str | None:
    """The member kind whose 'c m r^2' the inertia is (to 1e-12 relative), else None."""
    for kind, c in MEMBER_INERTIA.items():
        if math.isclose(float(inertia), c * float(mass) * float(radius) ** 2, rel_tol=1e-12, abs_tol=0.0):
            return kind
    return None


def beam_start_miss(scene, tolerance: float, engine_words: str):
    """For an engine whose beam bonds take the run's start as stress-free: None when the start of
    ``scene`` is its beam bonds' rest state (every orientation 0, every beam bond at its rest
    direction within ``tolerance`` rad), else the miss tuple of :meth:`Engine._missing` naming the
    first sphere or bond that is not (``engine_words``: who takes the start as stress-free)."""
    bm, sp = scene.bending.beams, scene.spheres
    if not bm.n:
        return None
    if np.any(sp.angle != 0):
        i = int(np.flatnonzero(sp.angle != 0)[0])
        return ("bending", f"spheres.angle[{i}]", float(sp.angle[i]),
                f"0: {engine_words} take the run's start as stress-free")
    d = sp.position[bm.j] - sp.position[bm.i]
    off = np.abs(np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - bm.rest_direction))))
    if np.any(off > tolerance):
        q = int(np.argmax(off))
        return ("bending", f"beams[{q}] direction - rest_direction", float(off[q]),
                f"<= {tolerance:g} rad: {engine_words} take the run's start as stress-free")
    return None


def _has_bending(scene) -> bool:
    """Whether the scene holds bending stiffness (a field a later scene may have)."""
    bending = getattr(scene, "bending", None)
    if bending is None:
        return False
    n = getattr(bending, "n", None)
    return bool(n) if n is not None else bool(len(bending))


def _fmt(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    return repr(value)


def _or(items) -> str:
    items = [repr(i) for i in items]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


# -- the engine ---------------------------------------------------------------------------------------
class UnsupportedSceneError(ParameterError):
    """A scene holds a feature the engine cannot represent (raised before anything is written).
    ``feature`` is the capability's name; the message is :meth:`Engine.unsupported`'s line."""

    def __init__(self, engine: str, feature: str, name: str, value, line: str):
        self.engine, self.feature = engine, feature
        self.name, self.value, self.allowed = name, value, line
        Exception.__init__(self, line)


class Engine:
    """An engine that runs a :class:`~fiberdem.scene.Scene`; see the module docstring.

    Subclasses set the class attributes and implement :meth:`available`, :meth:`version` and
    :meth:`run` (an :class:`ExternalEngine` implements write, command and read instead of run).
    """

    #: the engine's name (its module's name): ``--engine NAME``, sweep variants ``NAME[-suffix]``
    name: str = ""
    #: the exact command that installs it (quoted when it is missing)
    install: str = ""
    capabilities: Capabilities = Capabilities()
    #: the integrator and the end-of-contact convention applied when a benchmark leaves them open
    default_integrator: str = "velocity-verlet"
    default_tensile: str = "tail"
    #: colour, marker and label of this engine's points in every figure
    style: dict = {"color": "C7", "marker": "s", "label": ""}
    #: engine options beyond the contract's arguments: name -> (converter, allowed range in words)
    options: dict = {}
    #: rough cost (s per step, s per sphere and step) from which :meth:`time_limit` derives
    cost: tuple = (1e-5, 1e-5)
    #: whether the engine runs another program (and so has a run folder)
    external: bool = False

    # -- names callers used when engines were modules
    @property
    def NAME(self) -> str:  # noqa: N802 - the attribute callers have always used
        return self.name

    @property
    def supported_integrators(self) -> tuple:
        return tuple(self.capabilities.integrators)

    def __repr__(self) -> str:
        return f"<engine {self.name}>"

    # -- presence ----------------------------------------------------------------------------------
    def available(self) -> bool:
        return True

    def version(self) -> str:
        raise NotImplementedError

    def not_found(self) -> EngineNotFoundError:
        return EngineNotFoundError(f"{self.name} is not installed; install it with: {self.install}")

    def require(self) -> None:
        """:class:`EngineNotFoundError` (one line with :attr:`install`) unless :meth:`available`."""
        if not self.available():
            raise self.not_found()

    # -- what it can run --------------------------------------------------------------------------
    def _missing(self, scene, integrator=None):
        """(feature, parameter, value, allowed) of the first feature of ``scene`` (and
        ``integrator``) this engine lacks, else None."""
        cap = self.capabilities
        if integrator is not None and integrator not in cap.integrators:
            return "integrators", "integrator", integrator, _or(cap.integrators)
        sp, b, c = scene.spheres, scene.bonds, scene.contact
        if scene.rigid_fibers and not cap.rigid_fibers:
            return "rigid_fibers", "rigid_fibers", len(scene.rigid_fibers), "no rigid fibers"
        for k, fib in enumerate(scene.rigid_fibers):
            if fib.member not in cap.member_inertia:
                return "member_inertia", f"rigid_fibers[{k}].member", fib.member, _or(cap.member_inertia)
        if b.n and not cap.bonds:
            return "bonds", "bonds", int(b.n), "no bonds"
        if b.n and np.any(b.damping != 0) and not cap.bond_damping:
            return "bond_damping", "bonds.damping", float(np.max(b.damping)), "0 (bonds without a dashpot)"
        contacts = scene.needs_contacts
        if b.n and contacts and not cap.bonds_with_contacts:
            return "bonds_with_contacts", "contact", "a contact law in a scene with bonds", "bonds or contacts, not both"
        if contacts and c.tensile not in cap.tensile:
            return "tensile", "tensile", c.tensile, _or(cap.tensile)
        if contacts and not c.frictionless:
            if not cap.friction:
                return "friction", "contact.friction", float(c.friction), "0 (frictionless contacts)"
            if c.tensile == "tail" and c.friction_limit not in cap.friction_limit:
                return ("friction_limit", "contact.friction_limit", c.friction_limit,
                        _or(cap.friction_limit) + " under tensile = 'tail' (any under 'cutoff')")
            pairs, at_walls, at_drum = _tangential_contacts(scene)
            if not any(_same_arms(c.lever_arm, own, pairs, at_walls, at_drum) for own in cap.lever_arm):
                return "lever_arm", "contact.lever_arm", c.lever_arm, _or(cap.lever_arm)
            if pairs and c.history not in cap.history:
                return "history", "contact.history", c.history, _or(cap.history)
            if "any" not in cap.free_inertia:
                free = (scene.body_of() < 0) & ~sp.fixed
                for i in np.nonzero(free)[0]:
                    if _inertia_kind(sp.mass[i], sp.radius[i], sp.inertia[i]) not in cap.free_inertia:
                        kinds = " or ".join(f"{MEMBER_INERTIA[k]:g} m r^2" for k in cap.free_inertia)
                        return ("free_inertia", f"spheres.inertia[{i}]", float(sp.inertia[i]),
                                f"{kinds} for a free sphere of a frictional scene")
        drum = getattr(scene, "drum", None)
        if drum is not None and drum.kind not in cap.drum:
            return ("drum", "drum", f"a drum of radius {drum.radius:g} m ({drum.kind})",
                    _or(cap.drum) if cap.drum else "no drum (walls only)")
        if drum is not None and drum.ramp_time > 0 and not cap.drum_ramp:
            return ("drum_ramp", "drum.ramp_time", float(drum.ramp_time),
                    "0 (a constant angular velocity from the start)")
        for k, w in enumerate(scene.walls):
            if cap.walls == "none":
                return "walls", "walls", len(scene.walls), "no walls"
            if cap.walls == "axis-aligned" and not _axis_aligned(w.normal):
                return "walls", f"walls[{k}].normal", [float(x) for x in w.normal], "a normal along +-x or +-y"
        if _has_bending(scene) and not cap.bending:
            return "bending", "bending", "bending stiffness", "flexible fibers without bending stiffness"
        point_loads = getattr(scene, "point_loads", None)
        if point_loads is not None and point_loads.n and not cap.point_loads:
            return "point_loads", "point_loads", int(point_loads.n), "no point loads"
        if getattr(scene, "drag", 0.0) and not cap.drag:
            return "drag", "drag", float(scene.drag), "0 (no drag)"
        if _has_bending(scene) and isinstance(cap.bending, tuple):
            for model in getattr(scene.bending, "models", ()):
                if model not in cap.bending:
                    return "bending", "bending_model", model, _or(cap.bending)
        return None

    def unsupported(self, scene, integrator: str | None = None) -> str | None:
        """The first feature of ``scene`` (and ``integrator``, if given) this engine cannot
        represent, as one line (parameter, value, what the engine supports, why, what to do), or
        None when it can run the scene."""
        miss = self._missing(scene, integrator)
        if miss is None:
            return None
        feature, name, value, allowed = miss
        why = self.capabilities.why.get(feature)
        line = f"`{name}` = {_fmt(value)} is not supported by {self.name}: expected {allowed}"
        if why:
            line += f" ({why})"
        return line + "; use an engine that has it (`fiberdem list`), e.g. the native engine"

    def refuse_unsupported(self, scene, integrator: str | None = None) -> None:
        """:class:`UnsupportedSceneError` with :meth:`unsupported`'s line, if there is one."""
        miss = self._missing(scene, integrator)
        if miss is not None:
            raise UnsupportedSceneError(self.name, miss[0], miss[1], miss[2], self.unsupported(scene, integrator))

    # -- run arguments ----------------------------------------------------------------------------
    def check_options(self, options: dict) -> dict:
        """``options`` converted by :attr:`options`; :class:`ParameterError` for an unknown one."""
        out = {}
        for key, value in options.items():
            if key not in self.options:
                allowed = ", ".join(sorted(self.options)) or "none"
                raise ParameterError(key, value, f"an option of the {self.name} engine ({allowed})")
            convert, allowed = self.options[key]
            try:
                out[key] = convert(value)
            except (TypeError, ValueError):
                raise ParameterError(key, value, allowed) from None
        return out

    def time_limit(self, scene, steps: int, time_limit: float | None = None) -> float:
        """The time limit (s) of one run: ``time_limit`` if given, else ``$FIBERDEM_TIME_LIMIT``,
        else ``START_S + SAFETY * steps * (step_s + n * sphere_step_s)`` with :attr:`cost`."""
        name, value = "time_limit", time_limit
        if value is None and os.environ.get(TIME_LIMIT_ENV, "").strip():
            name, value = TIME_LIMIT_ENV, os.environ[TIME_LIMIT_ENV].strip()
        if value is not None:
            try:
                limit = float(value)
            except (TypeError, ValueError):
                limit = math.nan
            if not (limit > 0 and math.isfinite(limit)):
                raise ParameterError(name, value, "a positive number of seconds")
            return limit
        step_s, sphere_step_s = self.cost
        return START_S + SAFETY * max(int(steps), 1) * (step_s + scene.n_spheres * sphere_step_s)

    # -- a run: the checks once, then the engine -----------------------------------------------------
    def choose_integrator(self, wanted: str | None = None, strict: bool = True) -> tuple[str, str]:
        """``(integrator, note)`` of a run asked for ``wanted``: ``wanted`` itself when given and
        ``strict`` (refused at :meth:`prepare` when the engine lacks it); unset, the engine's own
        (:attr:`default_integrator`); with ``strict`` False, one the engine lacks is replaced by its
        own (the note says so). The one place where a run's default integrator is chosen."""
        if wanted is None:
            return self.default_integrator, f"{self.default_integrator} (the {self.name} engine's own; " \
                "run.integrator unset)"
        if strict or wanted in self.supported_integrators:
            return wanted, wanted
        return self.default_integrator, f"{self.default_integrator} ({self.name} has no {wanted})"

    def prepare(self, scene, *, dt, steps, integrator: str | None = None, record_every: int = 1,
                check_stability: bool = True, options: dict | None = None,
                validated: bool = False) -> tuple[str, float, dict]:
        """The checks of a run, made once and before anything is written or started: the scene
        (:meth:`~fiberdem.scene.Scene.validate`), the integrator (unset: the engine's own), ``steps`` and
        ``record_every``, ``dt`` (refused beyond ``scene.stable_dt()`` unless ``check_stability`` is
        False), :meth:`unsupported` and the engine ``options``; ``validated``: the caller validated this
        scene (a loaded scene file), so it is not validated again. Returns ``(integrator, dt, options)``."""
        integrator = check_run(scene, self.choose_integrator(integrator)[0], steps, record_every,
                               self.supported_integrators, validate=not validated)
        dt = check_dt(dt, scene.stable_dt() if check_stability else math.inf)
        self.refuse_unsupported(scene)
        return integrator, dt, self.check_options(options or {})

    def run(self, scene, *, dt: float, steps: int, integrator: str | None = None, record_every: int = 1,
            run_dir=None, check_stability: bool = True, keep_run: bool | None = None,
            time_limit: float | None = None, **options) -> RunResult:
        """Run ``scene`` for ``steps`` steps of ``dt`` seconds: :meth:`prepare`, then
        :meth:`run_checked`. Front ends go through :func:`fiberdem.run.run`, which plans the run
        once; this is the engine's own entry for a caller that holds the arguments."""
        integrator, dt, options = self.prepare(scene, dt=dt, steps=steps, integrator=integrator,
                                               record_every=record_every, check_stability=check_stability,
                                               options=options)
        return self.run_checked(scene, dt=dt, steps=int(steps), integrator=integrator,
                                record_every=int(record_every), run_dir=run_dir, keep_run=keep_run,
                                time_limit=time_limit, **options)

    def run_checked(self, scene, *, dt: float, steps: int, integrator: str, record_every: int, run_dir=None,
                    keep_run: bool | None = None, time_limit: float | None = None, **options) -> RunResult:
        """The run itself, its arguments already checked by :meth:`prepare`."""
        raise NotImplementedError

    def write_inputs(self, scene, folder, dt: float, steps: int, record_every: int, **options) -> dict:
        raise NotImplementedError(f"the {self.name} engine writes no input files")


def keep_run_dir(keep_run: bool | None, run_dir) -> bool:
    """Whether a successful run keeps its folder: ``keep_run`` if given, else yes when
    ``$FIBERDEM_KEEP_RUNS`` is 1/yes/true or the caller named the folder (``run_dir``)."""
    if keep_run is not None:
        return bool(keep_run)
    if os.environ.get(KEEP_RUNS_ENV, "").strip().lower() in ("1", "yes", "true", "on"):
        return True
    return run_dir is not None


# -- a child process under a time limit ---------------------------------------------------------------
class TimeLimitExceeded(Exception):
    """The child outlived its time limit; its process group was killed."""

    def __init__(self, limit: float):
        self.limit = limit
        super().__init__(f"ran longer than its time limit of {limit:g} s")


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _descendants(pid: int) -> list[int]:
    """Every living descendant of ``pid`` (from /proc), so that a launcher's children that moved to a
    process group of their own are found too."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), ()):
            out.append(c)
            todo.append(c)
    return out


def _kill_tree(pid: int) -> None:
    """Kill the process group led by ``pid`` and every descendant of ``pid`` (SIGKILL)."""
    rest = _descendants(pid)
    _kill_group(pid)
    for p in rest:
        try:
            os.kill(p, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


#: the guard script every external command runs under (see :func:`run_limited`)
GUARD = Path(__file__).with_name("_guard.py")


def run_limited(argv, *, cwd=None, env=None, time_limit: float, stdout=subprocess.PIPE,
                stderr=subprocess.PIPE) -> subprocess.CompletedProcess:
    """Run ``argv`` under its guard (:mod:`fiberdem.engines._guard`) as the leader of a new process
    group (``start_new_session``) and wait at most ``time_limit`` seconds.

    The guard holds the read end of a pipe whose write end only this process holds: when this process
    dies, however (SIGKILL included), the guard sees the pipe's end and kills the command, its
    process group and every descendant (an MPI launcher's ranks in sessions of their own too), and
    the command itself gets SIGKILL when its guard dies (``PR_SET_PDEATHSIG``). Past the limit, or if
    this process is interrupted (Ctrl-C, SIGTERM), the whole process group and every descendant are
    killed here (``os.killpg``, SIGKILL) and :class:`TimeLimitExceeded` raised (the interruption
    re-raised); after a normal exit any process the command left behind is killed too. The exit
    status is the command's (a negative one for a signal). Output goes to ``stdout``/``stderr``
    (pipes by default: returned as bytes)."""
    watch, keep = os.pipe()
    try:
        proc = subprocess.Popen([sys.executable, "-S", "-I", str(GUARD), str(watch), *map(str, argv)], cwd=cwd,
                                env=env, stdin=subprocess.DEVNULL, stdout=stdout, stderr=stderr,
                                start_new_session=True, pass_fds=(watch,))
    except BaseException:
        os.close(keep)
        raise
    finally:
        os.close(watch)
    pgid = proc.pid  # start_new_session: the guard leads a new process group
    try:
        try:
            out, err = proc.communicate(timeout=time_limit)
        except subprocess.TimeoutExpired:
            _kill_tree(pgid)
            proc.communicate()
            raise TimeLimitExceeded(time_limit) from None
        except BaseException:
            _kill_tree(pgid)
            proc.wait()
            raise
    finally:
        os.close(keep)
    _kill_group(pgid)  # stray children (a helper of an MPI launcher, ...)
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


# -- reading an engine's output in bounded memory ------------------------------------------------------
#: The most of an engine's standard output or error read whole (bytes; beyond: its first and last half)
OUTPUT_READ_BYTES = 1 << 20

#: Lines of a log are read in pieces of at most this many bytes (a log without line breaks too)
LINE_BYTES = 1 << 16

#: A text dump may be at most this many bytes per number it must hold (a number and its separator are
#: at most 25 characters; a larger file is not the dump of this run)
DUMP_BYTES_PER_NUMBER = 32


def read_bounded(path, limit: int = OUTPUT_READ_BYTES) -> str:
    """The text of ``path`` ('' when missing), at most ``limit`` bytes of it: a larger file as its
    first and last ``limit / 2`` bytes around a line saying how much was left out."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError:
        return ""
    with open(path, "rb") as f:
        if size <= limit:
            return f.read().decode(errors="replace")
        head = f.read(limit // 2)
        f.seek(size - limit // 2)
        tail = f.read()
    return (head.decode(errors="replace") + f"\n[... {size - len(head) - len(tail)} bytes left out ...]\n"
            + tail.decode(errors="replace"))


def log_lines(path):
    """The lines of ``path`` one by one, streaming (a line longer than :data:`LINE_BYTES` comes in
    pieces), as text; nothing when it is missing."""
    try:
        f = open(path, "rb")
    except OSError:
        return
    with f:
        while True:
            line = f.readline(LINE_BYTES)
            if not line:
                return
            yield line.decode(errors="replace")


def first_error_line(paths, prefix: str = "ERROR") -> str | None:
    """The first line starting with ``prefix`` of the files ``paths`` (in order), read streaming."""
    for p in paths:
        for line in log_lines(p):
            if line.lstrip().startswith(prefix):
                return line.strip()
    return None


def loop_seconds(path, engine: str) -> float:
    """The last ``Loop time of S on`` of an engine's log (its run after any ``run 0``), read
    streaming; :class:`OutputError` when there is none or S is not a finite time >= 0."""
    import re

    last = None
    for line in log_lines(path):
        if "Loop time of" in line:
            m = re.search(r"Loop time of (\S*) on", line)
            if m:
                last = m.group(1)
    if last is None:
        raise OutputError(f"the {engine} log has no 'Loop time' line: the run did not finish")
    try:
        value = float(last)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise OutputError(f"the {engine} log's 'Loop time of {last[:40]!r} on' is not a time in seconds")
    return value


def check_dump_size(path, records: int, n: int, columns: int, engine: str) -> None:
    """:class:`OutputError` when the text dump ``path`` is larger than ``records`` records of ``n``
    atoms and ``columns`` numbers can be (:data:`DUMP_BYTES_PER_NUMBER`): it is then not read."""
    try:
        size = Path(path).stat().st_size
    except OSError:
        return
    most = DUMP_BYTES_PER_NUMBER * max(records, 1) * (n * columns + 32) + 4096
    if size > most:
        raise OutputError(f"the {engine} dump {path} holds {size} bytes, more than its {records} records of {n} "
                          f"atoms can ({most}): not this run's dump, not read")


def check_finite_records(engine: str, dt: float, stable: float, steps, x, v, w) -> None:
    """A non-finite value in the recorded states: in the first record (the start fiberdem wrote, which
    is finite) :class:`OutputError`, a fault of the engine's output; later,
    :class:`InstabilityError` at that record's step, with ``stable`` the step to advise."""
    finite = np.isfinite(x).all(axis=(1, 2)) & np.isfinite(v).all(axis=(1, 2)) & np.isfinite(w).all(axis=1)
    if finite.all():
        return
    k = int(np.argmin(finite))
    if k == 0:
        raise OutputError(f"the {engine} output holds a non-finite value in its first record (step 0, the start "
                          "fiberdem wrote, which is finite): the engine's output is wrong, not the physics")
    raise InstabilityError(float(dt), stable, int(steps[min(k, len(steps) - 1)]), f"non-finite state in {engine}")


class ExternalEngine(Engine):
    """An engine that is another program: :meth:`run` is the template check -> write inputs ->
    execute (time limit, process group) -> read; see the module docstring.

    Subclasses implement :meth:`write_inputs`, :meth:`command` and :meth:`read`, and may refine
    :meth:`child_env`, :meth:`error_line` and :meth:`label`.
    """

    external = True
    #: files of the run folder the command's standard output and error go to (None: with stdout)
    stdout_file: str = "stdout.fiberdem"
    stderr_file: str | None = "stderr.fiberdem"

    # -- the steps the subclass provides ------------------------------------------------------------
    def write_inputs(self, scene, folder, dt: float, steps: int, record_every: int, **options) -> dict:
        raise NotImplementedError

    def command(self, folder: Path, **options) -> list:
        """The argv that runs the written inputs (in ``folder``)."""
        raise NotImplementedError

    def read(self, folder: Path, scene, *, dt: float, steps: int, record_every: int, integrator: str,
             version: str, **options) -> RunResult:
        """The run's output as a :class:`RunResult` (raises OutputError on a truncated run)."""
        raise NotImplementedError

    def child_env(self, **options) -> dict:
        env = dict(os.environ)
        env["OMP_NUM_THREADS"] = "1"
        return env

    def error_line(self, folder: Path, stdout: str, stderr: str) -> str | None:
        """The engine's own error line in its output, or None."""
        for text in (stdout, stderr):
            for line in (text or "").splitlines():
                if line.lstrip().startswith("ERROR"):
                    return line.strip()
        return None

    def label(self, scene) -> str:
        if scene.rigid_fibers:
            return "rigid"
        if scene.bonds.n:
            return "chain"
        return "case"

    # -- the template ---------------------------------------------------------------------------------
    def new_run_dir(self, scene) -> Path:
        return new_run_dir(self.name, self.label(scene))

    def failure_quote(self, returncode: int, stdout: str, stderr: str) -> str:
        """What :class:`EngineError` quotes for a non-zero exit without an error line."""
        how = f"exit status {returncode}" if returncode > 0 else f"killed by signal {-returncode}"
        tail = [ln.strip() for ln in (stderr or stdout).splitlines() if ln.strip()][-3:] or ["no output"]
        return f"{how}: {' | '.join(tail)}"

    def execute(self, folder: Path, time_limit: float, **options) -> subprocess.CompletedProcess:
        """Run :meth:`command` in ``folder`` under ``time_limit`` seconds, its output into
        :attr:`stdout_file` and :attr:`stderr_file` (None: into the first); :class:`EngineError`
        (folder kept) when it outlives the limit, exits non-zero or prints an error line."""
        folder = Path(folder)
        argv = self.command(folder, **options)
        with open(folder / self.stdout_file, "wb") as out:
            err = open(folder / self.stderr_file, "wb") if self.stderr_file else None
            try:
                proc = run_limited(argv, cwd=folder, env=self.child_env(**options), time_limit=time_limit,
                                   stdout=out, stderr=err if err is not None else subprocess.STDOUT)
            except TimeLimitExceeded:
                raise EngineError(self.name, f"killed (with its process group) after its time limit of "
                                  f"{time_limit:g} s; raise it with time_limit= or ${TIME_LIMIT_ENV}",
                                  str(folder)) from None
            finally:
                if err is not None:
                    err.close()
        stdout = read_bounded(folder / self.stdout_file)
        stderr = read_bounded(folder / self.stderr_file) if self.stderr_file else ""
        quote = self.error_line(folder, stdout, stderr)
        if quote is None and proc.returncode != 0:
            quote = self.failure_quote(proc.returncode, stdout, stderr)
        if quote is not None:
            raise EngineError(self.name, quote, str(folder))
        return proc

    def run_checked(self, scene, *, dt: float, steps: int, integrator: str, record_every: int, run_dir=None,
                    keep_run: bool | None = None, time_limit: float | None = None, **options) -> RunResult:
        """Run ``scene`` (checked by :meth:`prepare`) for ``steps`` steps of ``dt`` seconds: the state
        of every sphere, in scene order, at :func:`recorded_steps` (``record_every`` = 0: the first
        and the last state).

        The engine's presence first (:class:`EngineNotFoundError`). Then the inputs go to ``run_dir``
        (default a new folder under ``results/runs/<engine>/``), the command runs under
        :meth:`time_limit` (``time_limit`` s if given) and the output is read. The folder is deleted
        after a successful read (``RunResult.run_dir`` is then None) unless :func:`keep_run_dir`;
        :class:`EngineError` and :class:`~fiberdem.errors.OutputError` keep it and name it. A
        non-finite state (:class:`InstabilityError`) is a result of the physics, read completely: its
        folder is treated as a success's.
        """
        t_start = time.perf_counter()
        limit = self.time_limit(scene, int(steps), time_limit)
        self.require()
        eng_version = self.version()
        folder = Path(run_dir) if run_dir is not None else self.new_run_dir(scene)
        keep = keep_run_dir(keep_run, run_dir)
        self.write_inputs(scene, folder, dt, int(steps), int(record_every), checked=True, **options)
        self.execute(folder, limit, **options)
        try:
            result = self.read(folder, scene, dt=dt, steps=int(steps), record_every=int(record_every),
                               integrator=integrator, version=eng_version, **options)
        except InstabilityError:
            if not keep:
                shutil.rmtree(folder, ignore_errors=True)
            raise
        except OutputError as exc:
            if str(folder) not in str(exc):
                exc = OutputError(f"{exc} (run folder kept: {folder})")
            exc.run_dir = str(folder)
            raise exc from None
        result.wall_s = time.perf_counter() - t_start
        if keep:
            result.run_dir = str(folder)
        else:
            shutil.rmtree(folder, ignore_errors=True)
            result.run_dir = None
        return result


def probe(argv, *, cwd=None, env=None, time_limit: float = VERSION_TIME_LIMIT) -> subprocess.CompletedProcess:
    """Run a short probe such as ``exe -h`` under ``time_limit`` seconds, its process group killed
    at the end; the result's ``stdout``/``stderr`` are text. :class:`EngineError` past the limit."""
    try:
        proc = run_limited(argv, cwd=cwd, env=env, time_limit=time_limit)
    except TimeLimitExceeded:
        raise EngineError(Path(str(argv[0])).name, f"the probe `{' '.join(map(str, argv))}` was killed "
                          f"after its time limit of {time_limit:g} s") from None
    return subprocess.CompletedProcess(argv, proc.returncode, proc.stdout.decode(errors="replace"),
                                       proc.stderr.decode(errors="replace"))


__all__ = ["INTEGRATORS", "TENSILE", "WALL_KINDS", "Capabilities", "Engine", "ExternalEngine", "RunResult",
           "UnsupportedSceneError", "check_integrator", "check_run", "keep_run_dir", "probe", "recorded_steps",
           "run_limited"]
