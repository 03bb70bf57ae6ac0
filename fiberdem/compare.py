"""``fiberdem compare``: one scene file in every engine that can represent it, against the native run
with the same integrator.

For each engine: the integrator is the file's (``run.integrator``; unset: symplectic-euler) wherever
the engine has it, else the engine's own, and the reference is a native run with that same
integrator, dt, steps and records. A row gives the largest position difference from the reference
over every record and sphere (m, and relative to the scene's length scale: the diagonal of the box
around the spheres at the start), the largest velocity difference (m/s, and relative to the largest
speed of the reference run), the energy drift (the change of :meth:`Scene.energy` from the first to
the last record, relative to the largest kinetic energy of the run; dashpots and friction make it
negative) and the wall time. Status: ``ok``, ``deviates`` (a position difference beyond the tolerance
times the length scale),
``unsupported`` (the engine's one line naming the missing feature) or ``failed`` (the engine's error,
or not installed).

**Chaotic scenes.** Round-off differences grow in a scene with many collisions, so two correct
engines part company after a while. The reference is run a second time with every body moved by
:data:`PERTURBATION` times the length scale (a few ulp): the first record at which the two native
runs differ by more than the tolerance is the scene's *divergence time*; where it falls inside the
run the scene is called chaotic, and the engines are judged up to that time (the whole run is
reported as well).

**After the divergence** (chaotic scenes only) the records are compared by statistics
(:func:`after_divergence`): each of :data:`fiberdem.observables.SERIES` over the records from the
divergence time on, its start-up transient cut (:func:`fiberdem.statistics.detect_equilibration`),
is averaged in time with its error from the series' correlation, and each engine's average is compared
with native's (:func:`fiberdem.statistics.compare`): the difference, its error, z and the verdict at
:data:`LEVEL`. The native row compares the perturbed native run with native: the control, what two
runs that differ only by round-off give. These verdicts do not change the exit code; the number of
comparisons made is stated beside them.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from . import observables, scenefile, statistics
from .engines import ENGINES, get_engine
from .errors import FiberdemError, ParameterError, engine_list, shown
from .run import make_plan, options_for, parse_options, recorded_energy
from .run import run as run_plan
from .scene import Scene
from .study.runner import jsonable

#: Default tolerance: position difference relative to the length scale.
TOLERANCE = 1e-6

#: Displacement of every body of the perturbed reference run, relative to the length scale.
PERTURBATION = 1e-15

#: The integrator compared when the scene file leaves it unset (the paper's, and the native default).
DEFAULT_INTEGRATOR = "symplectic-euler"

STATUSES = ("ok", "deviates", "unsupported", "failed")

#: The confidence level of the verdicts after the divergence time.
LEVEL = 0.95


def kinetic_energy(scene, result) -> np.ndarray:
    """(n_rec,) J: translational and rotational kinetic energy of the moving spheres."""
    sp = scene.spheres
    free = ~sp.fixed
    return 0.5 * ((sp.mass[None, free, None] * result.v[:, free, :] ** 2).sum((1, 2))
                  + (sp.inertia[None, free] * result.w[:, free] ** 2).sum(1))


def perturbed(scene, eps: float):
    """A copy of ``scene`` with each rigid fiber and each moving single sphere shifted by ``eps`` (m)
    in a direction of its own (fixed spheres stay)."""
    out = Scene.from_dict(scene.to_dict())
    body = out.body_of()
    nb = len(out.rigid_fibers)
    k = np.where(body >= 0, body, nb + np.arange(out.n_spheres)).astype(float)
    shift = eps * np.stack([np.cos(1.0 + k), np.sin(1.0 + k)], 1)
    shift[out.spheres.fixed] = 0.0
    out.spheres.position = out.spheres.position + shift
    return out


def differences(ref, res) -> dict:
    """Largest differences of ``res`` from ``ref`` (same records): position (m, norm per sphere),
    velocity (m/s), angular velocity (rad/s), with the record times of the position's largest and the
    per-record position difference (``dx_t``)."""
    if ref.x.shape != res.x.shape or not np.allclose(ref.t, res.t, rtol=1e-12, atol=0):
        raise ValueError(f"records differ: {ref.x.shape} at t {ref.t[:3]}... vs {res.x.shape} at t {res.t[:3]}...")
    dx_t = np.linalg.norm(res.x - ref.x, axis=2).max(1)
    dv_t = np.linalg.norm(res.v - ref.v, axis=2).max(1)
    dw_t = np.abs(res.w - ref.w).max(1) if ref.w.size else np.zeros(len(ref.t))
    k = int(np.argmax(dx_t))
    return {"dx_t": dx_t, "dv_t": dv_t, "dw_t": dw_t, "max_dx": float(dx_t.max()), "max_dv": float(dv_t.max()),
            "max_dw": float(dw_t.max()), "t_max_dx": float(ref.t[k])}


def with_convention(scene, lever_arm: str, history: str):
    """A copy of ``scene`` whose contact law has the tangential conventions ``lever_arm`` and
    ``history`` (:class:`fiberdem.scene.ContactLaw`)."""
    out = Scene.from_dict(scene.to_dict())
    out.contact.lever_arm, out.contact.history = lever_arm, history
    return out


def compare(sf, engines=None, tolerance: float = TOLERANCE, log=None, conventions: str = "scene",
            options: dict | None = None) -> list[dict]:
    """Rows (dicts) of the comparison of the loaded scene file ``sf`` in ``engines`` (names; None:
    every engine); see the module docstring. The native reference runs always.

    ``conventions``: ``"scene"`` runs every engine on the scene as it is (an engine that cannot follow
    its tangential conventions, ``contact.lever_arm`` and ``contact.history``, refuses it);
    ``"engine"`` runs each engine at its own conventions and compares it with a native run at the same
    ones (the row's ``convention`` names them). ``options``: engine options (``Engine.options``), each
    engine taking those it has (:func:`fiberdem.run.options_for`)."""
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ParameterError("--tolerance", tolerance, "a number > 0 (relative to the length scale)")
    names = list(ENGINES) if engines is None else list(engines)
    for name in names:
        if name not in ENGINES:
            get_engine(name)  # UnknownNameError with the closest name
    if conventions not in CONVENTIONS:
        raise ParameterError("--conventions", conventions, " or ".join(map(repr, CONVENTIONS)))
    names = ["native"] + [n for n in names if n != "native"]
    scene = sf.scene
    plan = sf.plan()
    wanted = sf.run.get("integrator") or DEFAULT_INTEGRATOR
    length = scenefile.length_scale(scene)
    native = get_engine("native")
    refs, horizons, twins = {}, {}, {}

    def say(text):
        if log is not None:
            log(text)

    def reference(integrator, scn=scene):
        key = (integrator, _convention(scn))
        if key not in refs:
            say(f"native reference, {integrator}" + (f", {_convention_words(scn)}" if scn is not scene else ""))
            res = refs[key] = _run(native, scn, plan, integrator, options)
            twin = twins[key] = _run(native, perturbed(scn, PERTURBATION * length), plan, integrator, options)
            sep = np.linalg.norm(twin.x - res.x, axis=2).max(1)
            over = np.nonzero(sep > tolerance * length)[0]
            horizons[key] = (float(res.t[over[0]]) if len(over) else None, float(sep.max()))
        return refs[key], horizons[key]

    rows = []
    for name in names:
        row = {"engine": name, "engine_version": None, "status": None, "integrator": None, "integrator_note": "",
               "max_position_difference": None, "max_position_difference_rel": None,
               "max_velocity_difference": None, "max_velocity_difference_rel": None,
               "max_angular_velocity_difference": None, "time_of_max_position_difference": None,
               "length_scale": length, "velocity_scale": None, "tolerance": tolerance,
               "chaotic": None, "divergence_time": None, "max_position_difference_before_divergence": None,
               "max_position_difference_before_divergence_rel": None,
               "energy_start": None, "energy_end": None, "energy_drift": None, "wall_s": None, "loop_s": None,
               "dt": plan["dt"], "steps": plan["steps"], "record_every": plan["record_every"], "available": None,
               "reason": "", "convention": _convention_words(scene)}
        rows.append(row)
        try:
            eng = get_engine(name)
        except ImportError as exc:
            row.update(status="failed", reason=f"adapter not importable: {exc}")
            continue
        integrator = eng.choose_integrator(wanted, strict=False)[0]
        row["integrator"] = integrator
        row["options"] = options_for(eng, options)  # the engine options it ran with (LAMMPS' angle_law, ...)
        if integrator != wanted:
            row["integrator_note"] = f"{name} has no {wanted}: compared with native {integrator}"
        scn = scene
        line = eng.unsupported(scene, integrator)
        if line and conventions == "engine" and scene.contact is not None:
            # the engine's own conventions, where the scene's are what it refuses
            caps = eng.capabilities
            own = with_convention(scene, caps.lever_arm[0], caps.history[0])
            own_line = eng.unsupported(own, integrator)
            if own_line != line:
                scn, line = own, own_line
                row["convention"] = _convention_words(own)
        if line:
            row.update(status="unsupported", reason=line)
            continue
        row["available"] = bool(eng.available())
        if not row["available"]:
            row.update(status="failed", reason=str(eng.not_found()))
            continue
        try:
            ref, (t_div, _sep) = reference(integrator, scn)
            if name == "native":
                res = ref
            else:
                say(f"{name}, {integrator}")
                res = _run(eng, scn, plan, integrator, options)
        except FiberdemError as exc:
            if name == "native":
                raise
            row.update(status="failed", reason=str(exc))
            continue
        d = differences(ref, res)
        speed = float(np.linalg.norm(ref.v, axis=2).max()) if ref.v.size else 0.0
        energy = recorded_energy(scene, res)  # None: beam orientations not recorded
        ke = float(kinetic_energy(scene, res).max())
        window = ref.t < t_div if t_div is not None else np.ones(len(ref.t), bool)
        dx_win = float(d["dx_t"][window].max()) if window.any() else 0.0
        dv_win = float(d["dv_t"][window].max()) if window.any() else 0.0
        row.update(
            engine_version=res.engine_version, max_position_difference=d["max_dx"],
            max_position_difference_rel=d["max_dx"] / length, max_velocity_difference=d["max_dv"],
            max_velocity_difference_rel=d["max_dv"] / speed if speed > 0 else None,
            max_angular_velocity_difference=d["max_dw"], time_of_max_position_difference=d["t_max_dx"],
            velocity_scale=speed, chaotic=t_div is not None, divergence_time=t_div,
            max_position_difference_before_divergence=dx_win,
            max_position_difference_before_divergence_rel=dx_win / length,
            energy_start=None if energy is None else float(energy[0]),
            energy_end=None if energy is None else float(energy[-1]),
            energy_drift=float(energy[-1] - energy[0]) / ke if energy is not None and ke > 0 else None,
            wall_s=res.wall_s, loop_s=res.loop_s)
        if t_div is not None:
            other = twins[(integrator, _convention(scn))] if name == "native" else res
            row["statistics"] = after_divergence(scene, ref, other, t_div)
        too_far = dx_win > tolerance * length
        if name == "native":
            row["status"] = "ok"
            row["reason"] = "the reference" + (
                f"; chaotic: a native run moved by {PERTURBATION:g} L parts from it by more than the tolerance at "
                f"t = {t_div:.4g} s" if t_div is not None else "")
        elif too_far:
            row["status"] = "deviates"
            row["reason"] = (f"position {dx_win / length:.2g} L (velocity {_g(dv_win / speed if speed else None)} of "
                             f"the largest speed) from native {integrator} exceeds the tolerance {tolerance:g}"
                             + (f" before the divergence time {t_div:.4g} s" if t_div is not None else ""))
        else:
            row["status"] = "ok"
            row["reason"] = (f"within {tolerance:g} up to the divergence time {t_div:.4g} s (chaotic scene); "
                             f"over the whole run {d['max_dx'] / length:.2g} L" if t_div is not None else "")
    made = sum(len(r["statistics"]["observables"]) for r in rows if r.get("statistics"))
    control = rows[0].get("statistics") or {"observables": {}}
    for r in rows:
        if r.get("statistics"):
            r["statistics"]["comparisons"] = made
            for q, o in r["statistics"]["observables"].items():
                c = control["observables"].get(q)
                o["control_consistent"] = None if c is None else c["consistent"]
    return rows


def after_divergence(scene, ref, res, t_div: float, level: float = LEVEL) -> dict:
    """The statistical comparison of ``res`` with the native ``ref`` over their records from ``t_div``
    (s) on: for each series of :func:`fiberdem.observables.series`, both time averages
    (:func:`fiberdem.statistics.estimate`, the transient cut in each run), and the
    :func:`fiberdem.statistics.compare` of ``res`` against ``ref`` at ``level``. Returns ``{"from_time",
    "level", "observables": {name: {"unit", "mean", "error", "inefficiency", "n", "n_effective",
    "start_time", "native": {the same six of ``ref``}, "difference", "difference_error", "z", "df",
    "consistent"}}, "note"}`` (``start_time``: the first record averaged, s; :func:`compare` adds
    ``comparisons``, the number made over every row, and per observable ``control_consistent``, the
    native control's verdict). With fewer than
    :data:`fiberdem.statistics.MIN_SAMPLES` records after ``t_div`` no observable is compared and
    ``note`` says why."""
    window = np.asarray(ref.t) >= t_div
    t = np.asarray(ref.t)[window]
    out = {"from_time": float(t_div), "level": level, "observables": {}, "note": ""}
    if window.sum() < statistics.MIN_SAMPLES:
        out["note"] = (f"{int(window.sum())} records after the divergence time, too few for a time average "
                       f"(at least {statistics.MIN_SAMPLES}): record more often or run longer")
        return out
    mine, theirs = observables.series(scene, res), observables.series(scene, ref)
    for q, unit in observables.SERIES.items():
        if q not in mine:
            continue
        a = statistics.estimate(mine[q][window], name=q)
        b = statistics.estimate(theirs[q][window], name=q)
        v = statistics.compare(a, b, level)
        out["observables"][q] = {"unit": unit, **_estimate(a, t), "native": _estimate(b, t),
                                 "difference": v.difference, "difference_error": v.error, "z": v.z, "df": v.df,
                                 "consistent": v.consistent}
    return out


def _estimate(e, t) -> dict:
    return {"mean": e.mean, "error": e.error, "inefficiency": e.inefficiency, "n": e.n,
            "n_effective": e.n_effective, "start_time": float(t[e.start])}


#: ``compare(conventions=...)``: the scene's tangential conventions for every engine, or each engine's own
CONVENTIONS = ("scene", "engine")


def _convention(scene) -> tuple:
    c = scene.contact
    return (None, None) if c is None else (c.lever_arm, c.history)


def _convention_words(scene) -> str:
    c = scene.contact
    return "" if c is None else f"lever_arm = {c.lever_arm!r}, history = {c.history!r}"


def _run(eng, scene, steps, integrator, options=None):
    """One run of the comparison: ``steps`` (the file's dt, steps and records) with ``integrator`` and
    the engine's own ``options``."""
    plan = make_plan(scene, eng, dt=steps["dt"], steps=steps["steps"], record_every=steps["record_every"],
                     integrator=integrator, options=options_for(eng, options))
    return run_plan(scene, eng, plan, progress=True)


def _g(v, fmt=".2e"):
    return "-" if v is None else format(v, fmt)


def format_table(sf, rows) -> str:
    """The comparison as text: one row per engine, then the reasons."""
    length = rows[0]["length_scale"] if rows else 0.0
    head = (f"{shown(sf.title)} ({shown(sf.path)}): {sf.scene.n_spheres} spheres, dt = {rows[0]['dt']:.4g} s, "
            f"{rows[0]['steps']} steps, length scale L = {length:.4g} m, tolerance {rows[0]['tolerance']:g}")
    cols = ("engine", "status", "integrator", "max |dx| m", "|dx|/L", "max |dv| m/s", "|dv|/v_max",
            "energy drift", "wall s")
    table = [cols]
    for r in rows:
        table.append((r["engine"], r["status"], r["integrator"] or "-", _g(r["max_position_difference"]),
                      _g(r["max_position_difference_rel"]), _g(r["max_velocity_difference"]),
                      _g(r["max_velocity_difference_rel"]), _g(r["energy_drift"], "+.2e"), _g(r["wall_s"], ".2f")))
    widths = [max(len(str(row[k])) for row in table) for k in range(len(cols))]
    lines = [head] + ["  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip() for row in table]
    for r in rows:
        notes = [n for n in (r["integrator_note"], r["reason"]) if n]
        if r["engine"] != "native" and r["convention"] != (rows[0]["convention"] if rows else ""):
            notes.insert(0, f"at its own convention ({r['convention']}), native too")
        if r["chaotic"] and r["engine"] != "native" and r["status"] != "unsupported":
            notes.append(f"before the divergence time: {_g(r['max_position_difference_before_divergence_rel'])} L")
        if notes:
            lines.append(f"  {r['engine']}: " + "; ".join(notes))
    lines += statistics_table(rows)
    return "\n".join(lines)


def statistics_table(rows) -> list:
    """The lines of the statistical comparison after the divergence time (none for a scene that does
    not diverge): one line per observable and engine, the native row's being its control."""
    stat = [r for r in rows if r.get("statistics")]
    if not stat:
        return []
    first = stat[0]["statistics"]
    level, made = first["level"], first.get("comparisons", 0)
    times = " and ".join(f"{t:.4g} s" for t in dict.fromkeys(r["statistics"]["from_time"] for r in stat))
    out = [f"after the divergence time ({times}): each engine's time average over its records "
           f"from then on (start-up transient cut), mean and 1-sigma error from the series' correlation; z = "
           f"(engine - native) / the difference's error, consistent at {100 * level:g} % when |z| <= t (about 2); "
           f"{made} comparisons, of which about 1 in {round(1 / (1 - level))} is inconsistent by chance alone; "
           f"native's row is its run moved by {PERTURBATION:g} L"]
    cols = ("observable", "engine", "mean", "error", "g", "n_eff", "from s", "difference", "error", "z", "verdict")
    table = [cols]
    def est(e):
        return (_g(e["mean"], ".4e"), _g(e["error"]), _g(e["inefficiency"], ".1f"), _g(e["n_effective"], ".0f"),
                _g(e["start_time"], ".4g"))

    for q in observables.SERIES:
        shown_native = set()
        for r in stat:
            o = r["statistics"]["observables"].get(q)
            if o is None:
                continue
            name = f"{q} ({o['unit']})"
            ref = (o["native"]["mean"], o["native"]["start_time"])
            if ref not in shown_native:  # native itself (one line per reference run)
                shown_native.add(ref)
                label = "native" if r["engine"] == "native" else f"native ({r['engine']}'s reference)"
                table.append((name, label, *est(o["native"]), "", "", "", ""))
            table.append((name, r["engine"] + (" (moved)" if r["engine"] == "native" else ""), *est(o),
                          _g(o["difference"], "+.2e"), _g(o["difference_error"]), _g(o["z"], "+.2f"),
                          "consistent" if o["consistent"] else "inconsistent"))
    widths = [max(len(str(row[k])) for row in table) for k in range(len(cols))]
    out += ["  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip() for row in table]
    out += [f"  {r['engine']}: {r['statistics']['note']}" for r in stat if r["statistics"]["note"]]
    control = next((r for r in stat if r["engine"] == "native"), None)
    if control is not None:
        bad = [q for q, o in control["statistics"]["observables"].items() if not o["consistent"]]
        if bad:
            out.append(f"  the control is inconsistent on {', '.join(bad)}: there one run's time average does not "
                       "estimate the scene's mean (a state that settles or drifts, or a window short against its "
                       "correlation), so no engine is judged on it by this table; an ensemble of runs is")
    return out


def exit_code(rows, named: bool = True) -> int:
    """1 when an engine deviates or failed (an engine that is not installed only when the engines
    were ``named``); else 0."""
    bad = any(r["status"] == "deviates" or (r["status"] == "failed" and (named or r["available"] is not False))
              for r in rows)
    return 1 if bad else 0


def cmd_compare(args) -> int:
    if args.tolerance is not None and not (math.isfinite(args.tolerance) and args.tolerance > 0):
        raise ParameterError("--tolerance", args.tolerance, "a number > 0 (relative to the length scale)")
    engines = engine_list(args.engines)
    for e in engines or ():
        get_engine(e)
    options = parse_options(args.option, engines or ENGINES)
    sf = scenefile.load(args.scene, args.set)
    t0 = time.perf_counter()
    rows = compare(sf, engines, args.tolerance or TOLERANCE,
                   log=None if args.json else (lambda s: print(f"fiberdem compare: {s}", file=sys.stderr)),
                   conventions=args.conventions, options=options)
    if args.json:
        print(json.dumps(jsonable(rows)))
    else:
        print(format_table(sf, rows))
        print(f"({time.perf_counter() - t0:.1f} s)")
    return exit_code(rows, named=engines is not None)


def add_cli(sub) -> None:
    p = sub.add_parser("compare", help="run a scene file in every engine that can represent it and compare "
                       "each with the native run (same integrator); a chaotic scene up to its divergence time, "
                       "and after it by the statistics of its observables")
    p.add_argument("scene", help="a scene file, .toml or .json")
    p.add_argument("--engines", default=None, help="comma-separated engines (default: every engine)")
    p.add_argument("--tolerance", type=float, default=None,
                   help=f"largest allowed position difference relative to the length scale (default "
                   f"{TOLERANCE:g}); exit 1 beyond it")
    p.add_argument("--set", action="append", metavar="KEY.PATH=VALUE", help="override a key of the file")
    p.add_argument("--conventions", choices=CONVENTIONS, default="scene",
                   help="the tangential contact's conventions (contact.lever_arm, contact.history): the scene's "
                   "for every engine (one that cannot follow them refuses), or each engine's own, with native "
                   "run at the same (default: scene)")
    p.add_argument("--option", action="append", metavar="NAME=VALUE",
                   help="an engine option, e.g. ranks=2 (LAMMPS' MPI ranks): each engine takes the options it has")
    p.add_argument("--json", action="store_true", help="print a JSON list, one object per engine")
    p.set_defaults(func=cmd_compare)
