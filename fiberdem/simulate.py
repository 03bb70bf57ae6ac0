"""``fiberdem simulate``: run a scene file in one engine and write its trajectory and a summary.

The scene file itself (its schema, checks and expansion into a :class:`~fiberdem.scene.Scene`) is
:mod:`fiberdem.scenefile`; the run goes through :mod:`fiberdem.run`. The trajectory is a tidy table
(``t, sphere, x, y, vx, vy, w``: one row per record and sphere) as CSV, NPZ or Parquet; the summary
beside it (``.json``) holds the engine and its version, the integrator and how it was chosen, dt,
steps, the energy at the start and the end, the wall and loop time and the fiberdem commit.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import __version__, trajectory
from .engines import get_engine
from .engines.base import UnsupportedSceneError
from .errors import ParameterError, shown
from .paths import check_output, results
from .provenance import git_commit
from .run import check, make_plan, parse_options, recorded_energy, run
from .scene import Scene
from .scenefile import TRAJECTORY_FORMATS, SceneFile, SceneFileError, load
from .study.runner import jsonable


def run_file(sf: SceneFile, engine, integrator: str | None = None, keep_run=None, steps: dict | None = None,
             options: dict | None = None) -> tuple:
    """Run a loaded scene file in ``engine`` (a name or an Engine): ``(result, plan)``, the plan a
    :class:`fiberdem.run.Plan` whose ``integrator_note`` says how the integrator was chosen: the
    file's, else ``integrator``, else the engine's own (an unset one the engine lacks is replaced by
    its own). ``steps``: the dt, steps and record interval (default the file's, :meth:`SceneFile.plan`);
    ``options``: the engine's own (LAMMPS' ``ranks``, ...). Everything is checked before the run, each
    check once (:func:`fiberdem.run.check`); what the engine cannot represent is a
    :class:`SceneFileError` naming the file."""
    eng = get_engine(engine)
    timing = dict(steps or sf.plan())
    wanted = sf.run.get("integrator") or integrator
    chosen, note = eng.choose_integrator(wanted, strict=False)
    if sf.run.get("integrator") and chosen != sf.run["integrator"]:
        raise SceneFileError(sf.path, "run.integrator", sf.run["integrator"],
                             " or ".join(repr(i) for i in eng.supported_integrators) + f" for {eng.name}",
                             "leave run.integrator unset to use the engine's own, or use another engine")
    plan = replace(make_plan(sf.scene, eng, dt=timing["dt"], steps=timing["steps"],
                             record_every=timing["record_every"], integrator=chosen, options=options),
                   integrator_note=note)
    given = {f"run.{k}": v for k, v in sf.run.items() if k in ("duration", "steps", "dt", "dt_fraction", "record_every")}
    try:
        check(sf.scene, eng, plan, given, validated=True)  # scenefile.load validated the scene
    except UnsupportedSceneError as exc:
        raise SceneFileError(sf.path, None, text=str(exc)) from None
    return run(sf.scene, eng, plan, keep_run=keep_run, progress=True, checked=True), plan


def trajectory_table(result):
    """The tidy table ``t, sphere, x, y, vx, vy, w`` of a run (one row per record and sphere)."""
    import pandas as pd  # here: the CSV and npz outputs do without pandas (its import costs start-up)

    return pd.DataFrame(trajectory_columns(result))


def check_out(out) -> Path:
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in TRAJECTORY_FORMATS:
        raise ParameterError("--out", str(out), "a file name ending in " + ", ".join(TRAJECTORY_FORMATS))
    if suffix == ".parquet":
        import importlib.util

        if not any(importlib.util.find_spec(m) for m in ("pyarrow", "fastparquet")):
            raise ParameterError("--out", str(out), "a .csv or .npz file (Parquet needs pyarrow: pip install "
                                 "pyarrow)")
    return out


def check_outputs(out, sf: SceneFile, engine: str) -> tuple[Path, Path]:
    """(trajectory, summary) paths of ``fiberdem simulate``, checked before the run: the trajectory
    (``--out``, or :func:`default_out`) and the summary beside it (its ``.json``) are neither the
    scene file, nor an existing folder, nor under a file, and can be written
    (:func:`fiberdem.paths.check_output`)."""
    path = check_out(out) if out else default_out(sf, engine)
    name = "--out" if out else "the default trajectory file"
    traj = check_output(path, name, inputs=[sf.path])
    info = check_output(path.with_suffix(".json"), f"{name} (its summary .json)", inputs=[sf.path])
    return traj, info


def trajectory_columns(result) -> dict:
    """The columns of :func:`trajectory_table` as arrays (name -> (records * spheres,) array)."""
    n_rec, n = result.x.shape[:2]
    return {"t": np.repeat(result.t, n), "sphere": np.tile(np.arange(n), n_rec),
            "x": result.x[:, :, 0].ravel(), "y": result.x[:, :, 1].ravel(),
            "vx": result.v[:, :, 0].ravel(), "vy": result.v[:, :, 1].ravel(), "w": result.w.ravel()}


def _write_csv(columns: dict, out: Path) -> bool:
    """Write ``columns`` as the CSV that pandas' ``to_csv(index=False, float_format="%.17g")`` writes
    (the same bytes: a header line, then per row each float as ``%.17g`` and each integer in decimal,
    joined by commas, lines ending in ``\n``), without pandas' per-value formatting. Returns False,
    writing nothing, for a column pandas would write differently (a NaN is an empty field there)."""
    kinds = [c.dtype.kind for c in columns.values()]
    floats = [c for c in columns.values() if c.dtype.kind == "f"]
    if any(k not in "fi" for k in kinds) or not all(np.isfinite(c).all() for c in floats):
        return False
    row = ",".join("%.17g" if k == "f" else "%d" for k in kinds) + "\n"
    rows = zip(*(c.tolist() for c in columns.values()))
    with open(out, "w", newline="") as f:
        f.write(",".join(columns) + "\n")
        f.writelines(row % r for r in rows)
    return True


def write_trajectory(result, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    suffix = out.suffix.lower()
    if suffix == ".csv":
        if not _write_csv(trajectory_columns(result), out):
            trajectory_table(result).to_csv(out, index=False, float_format="%.17g")
    elif suffix == ".npz":
        np.savez(out, **trajectory_columns(result))
    else:
        trajectory_table(result).to_parquet(out, index=False)
    return out


def summary(sf: SceneFile, result, plan, sets=(), trajectory=None) -> dict:
    """The summary of a run: engine and version, integrator, dt, steps, energy at the start and the
    end, wall and loop time, the fiberdem commit."""
    sc = sf.scene
    angle = getattr(result, "angle", None)
    if sc.bending.beams.n and angle is None:  # the start's orientations are the scene's; the end's unrecorded
        start = sc.energy(result.x[:1], result.v[:1], result.w[:1], sc.spheres.angle[None])
        energy = [start[0], None]
    else:
        energy = sc.energy(result.x[[0, -1]], result.v[[0, -1]], result.w[[0, -1]],
                           None if angle is None else angle[[0, -1]])
    return {
        "scene": str(sf.path), "title": sf.title, "overrides": list(sets or ()),
        "engine": result.engine, "engine_version": result.engine_version, "integrator": result.integrator,
        "integrator_note": plan.integrator_note, "dt": result.dt, "steps": result.steps,
        "record_every": plan.record_every, "options": dict(plan.options),
        "records": int(len(result.t)), "duration": float(result.steps * result.dt),
        "n_spheres": sf.scene.n_spheres, "energy_start": float(energy[0]),
        "energy_end": None if energy[-1] is None else float(energy[-1]),
        "wall_s": result.wall_s, "loop_s": result.loop_s, "us_per_step": result.us_per_step,
        "fiberdem_version": __version__, "git_commit": git_commit(),
        "trajectory": None if trajectory is None else str(trajectory), "run_dir": result.run_dir,
    }


def default_out(sf: SceneFile, engine: str) -> Path:
    return results() / "simulate" / f"{sf.path.stem}-{engine}.csv"


def cmd_simulate(args) -> int:
    sf = load(args.scene, args.set)
    out, info_path = check_outputs(args.out, sf, args.engine)
    viewable = trajectory.check_beside(out, inputs=[sf.path])  # OVITO/ParaView files: docs/many-fibers.md
    options = parse_options(args.option, [args.engine])
    result, plan = run_file(sf, args.engine, keep_run=True if args.keep_run else None, options=options)
    write_trajectory(result, out)
    trajectory.write_viewable(sf.scene, result, out, sf.title)
    info = summary(sf, result, plan, args.set, out)
    info_path.write_text(json.dumps(jsonable(info), indent=1) + "\n")
    if args.json:
        print(json.dumps(jsonable(info)))
    else:
        print(f"{shown(sf.title)} in {result.engine} ({result.engine_version}), {plan.integrator_note}, dt = {result.dt:.4g} s, "
              f"{result.steps} steps, {sf.scene.n_spheres} spheres, {result.wall_s:.2f} s (loop {result.loop_s:.2f} s)")
        end = "not recorded (the beam spheres' orientations are not in the records)" \
            if info["energy_end"] is None else f"{info['energy_end']:.6g} J"
        print(f"  energy {info['energy_start']:.6g} J -> {end}")
        print(f"  trajectory {shown(out)} ({len(result.t)} records), summary {shown(info_path)}")
        print(f"  for OVITO: {shown(viewable['.data'])} with {shown(viewable['.dump'])}; "
              f"scene {shown(viewable['.scene.json'])}")
    return 0


def add_cli(sub) -> None:
    p = sub.add_parser("simulate", help="run a scene file (examples/*.toml) in one engine; write its trajectory")
    p.add_argument("scene", help="a scene file, .toml or .json")
    p.add_argument("--engine", default="native")
    p.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                   help="override a key of the file, e.g. contact.friction=0.3 or fibers[0].n_particles=25")
    p.add_argument("--out", default=None, help="trajectory file: .csv, .npz or .parquet (default "
                   "results/simulate/<scene>-<engine>.csv); the summary goes beside it as .json")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--keep-run", action="store_true", help="keep an external engine's run folder")
    p.add_argument("--option", action="append", metavar="NAME=VALUE",
                   help="an option of the engine, e.g. ranks=2 for lammps (`fiberdem list` names them)")
    p.set_defaults(func=cmd_simulate)


__all__ = ["add_cli", "check_outputs", "cmd_simulate", "run_file", "summary", "trajectory_columns", "trajectory_table",
           "write_trajectory"]
