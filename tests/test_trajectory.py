"""Trajectories OVITO and ParaView open (fiberdem.trajectory) and their drawing (fiberdem draw).

The dump is checked twice: line by line against the LAMMPS dump documentation
(https://docs.lammps.org/dump.html: ``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX
BOUNDS`` with one ``lo hi`` line per axis, ``ITEM: ATOMS`` and its columns, one line per atom), and by
LAMMPS itself (``read_data`` of the data file, ``read_dump`` of a frame, what it then holds written
back by its own ``dump custom`` and ``dump local``). The values must come back exactly: they are
written with 17 significant digits, which a double survives.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fiberdem import scenefile, trajectory
from fiberdem.engines import get_engine

ROOT = Path(__file__).resolve().parent.parent

SCENE = """
title = "six fibers"
gravity = [0.0, -9.81]
[[walls]]
point = [0.0, 0.0]
normal = [0.0, 1.0]
[[walls]]
point = [0.0, 0.0]
normal = [1.0, 0.0]
[[walls]]
point = [0.06, 0.0]
normal = [-1.0, 0.0]
[[spheres]]
position = [0.03, 0.005]
radius = 0.003
mass = 1e-4
[[generate]]
kind = "flexible"
n_fibers = 4
n_particles = 5
diameter = 0.004
particle_mass = 1e-4
axial_rigidity = 50.0
box_min = [0.0, 0.01]
box_max = [0.06, 0.08]
seed = 2
[[generate]]
kind = "rigid"
n_fibers = 2
n_particles = 3
diameter = 0.004
particle_mass = 1e-4
box_min = [0.0, 0.01]
box_max = [0.06, 0.08]
[contact]
stiffness = 2e3
restitution = 0.5
[run]
steps = 400
record_every = 100
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The six fibers run in native, and the three files beside its trajectory."""
    folder = tmp_path_factory.mktemp("traj")
    path = folder / "six.toml"
    path.write_text(SCENE)
    sf = scenefile.load(path)
    plan = sf.plan()
    result = get_engine("native").run(sf.scene, dt=plan["dt"], steps=plan["steps"], record_every=plan["record_every"])
    paths = trajectory.write_viewable(sf.scene, result, folder / "six.csv", sf.title)
    return sf, result, paths


def test_the_dump_follows_the_lammps_dump_format_line_by_line(run):
    sf, result, paths = run
    sc = sf.scene
    n = sc.n_spheres
    lines = paths[".dump"].read_text().splitlines()
    per_frame = 2 + 2 + 2 + 4 + 1 + n  # TIME, TIMESTEP, NUMBER OF ATOMS, BOX BOUNDS (+3), ATOMS (+n)
    assert len(lines) == per_frame * len(result.t)
    mol, kind = trajectory.fiber_ids(sc), trajectory.sphere_types(sc)
    for k, t in enumerate(result.t):
        f = lines[k * per_frame:(k + 1) * per_frame]
        assert f[0] == "ITEM: TIME" and float(f[1]) == t
        assert f[2] == "ITEM: TIMESTEP" and int(f[3]) == round(t / result.dt)
        assert f[4] == "ITEM: NUMBER OF ATOMS" and int(f[5]) == n
        assert f[6] == "ITEM: BOX BOUNDS ff ff pp"  # fixed x and y, periodic z: a 2D box
        box = np.array([[float(v) for v in f[7 + a].split()] for a in range(3)])
        assert (box[:, 0] < box[:, 1]).all()
        assert f[10] == "ITEM: ATOMS id mol type x y z radius vx vy vz omegaz"
        rows = np.array([[float(v) for v in line.split()] for line in f[11:]])
        assert rows.shape == (n, 11)
        np.testing.assert_array_equal(rows[:, 0], np.arange(1, n + 1))
        np.testing.assert_array_equal(rows[:, 1], mol)
        np.testing.assert_array_equal(rows[:, 2], kind)
        np.testing.assert_array_equal(rows[:, 3:5], result.x[k])  # exact: 17 digits
        np.testing.assert_array_equal(rows[:, 6], sc.spheres.radius)
        np.testing.assert_array_equal(rows[:, 7:9], result.v[k])
        np.testing.assert_array_equal(rows[:, 10], result.w[k])
        np.testing.assert_array_equal(rows[:, [5, 9]], 0.0)
        # every sphere inside the box, as OVITO and LAMMPS (ff: fixed boundaries) need
        assert (rows[:, 3] - rows[:, 6] >= box[0, 0]).all() and (rows[:, 3] + rows[:, 6] <= box[0, 1]).all()
        assert (rows[:, 4] - rows[:, 6] >= box[1, 0]).all() and (rows[:, 4] + rows[:, 6] <= box[1, 1]).all()
    # the fiber ids: 0 the lone sphere, 1..4 the flexible fibers, 5..6 the rigid ones
    assert mol[0] == 0 and sorted(set(mol.tolist())) == list(range(7))
    assert kind.tolist().count(1) == 1 and kind.tolist().count(3) == 6


def test_the_data_file_holds_the_topology(run):
    sf, _, paths = run
    text = paths[".data"].read_text().splitlines()
    assert "six fibers" in text[0] and "commit" in text[0]  # provenance
    i = text.index("Bonds")
    bonds = np.array([[int(v) for v in line.split()] for line in text[i + 2:]])
    expect = trajectory.chain_bonds(sf.scene)
    np.testing.assert_array_equal(bonds[:, 1:], np.column_stack([expect[:, 0], expect[:, 1:] + 1]))
    assert (bonds[:, 1] == 1).sum() == sf.scene.bonds.n == 16 and (bonds[:, 1] == 2).sum() == 4


def test_the_scene_beside_the_trajectory_is_the_scene(run):
    sf, _, paths = run
    again = scenefile.load(paths[".scene.json"])
    assert again.scene.to_dict() == sf.scene.to_dict()


def test_the_vtk_series_follows_the_legacy_vtk_format_line_by_line(run):
    """The legacy format (VTK User's Guide, "Simple Legacy Formats"): a version line, a title line, ASCII,
    DATASET POLYDATA, POINTS n double and n triples, VERTICES and LINES (count, size, then per cell
    its point count and indices), POINT_DATA n with SCALARS name type 1 + LOOKUP_TABLE default + n
    values, and VECTORS name type + n triples."""
    sf, result, paths = run
    sc = sf.scene
    n = sc.n_spheres
    files = sorted(paths["-vtk"].glob("six_*.vtk"))
    assert [p.name for p in files] == [f"six_{k:05d}.vtk" for k in range(len(result.t))]
    bonds = trajectory.chain_bonds(sc)[:, 1:]
    for k, path in enumerate(files):
        lines = path.read_text().splitlines()
        assert lines[0] == "# vtk DataFile Version 3.0" and len(lines[1]) < 256
        assert lines[2] == "ASCII" and lines[3] == "DATASET POLYDATA" and lines[4] == f"POINTS {n} double"
        pts = np.array([[float(v) for v in line.split()] for line in lines[5:5 + n]])
        np.testing.assert_array_equal(pts[:, :2], result.x[k])
        i = 5 + n
        assert lines[i] == f"VERTICES {n} {2 * n}"
        assert lines[i + 1:i + 1 + n] == [f"1 {q}" for q in range(n)]
        i += 1 + n
        assert lines[i] == f"LINES {len(bonds)} {3 * len(bonds)}"
        cells = np.array([[int(v) for v in line.split()] for line in lines[i + 1:i + 1 + len(bonds)]])
        np.testing.assert_array_equal(cells, np.column_stack([np.full(len(bonds), 2), bonds]))
        i += 1 + len(bonds)
        assert lines[i] == f"POINT_DATA {n}"
        i += 1
        for name, kind, expect in (("radius", "double", sc.spheres.radius), ("fiber", "int", trajectory.fiber_ids(sc)),
                                   ("type", "int", trajectory.sphere_types(sc))):
            assert lines[i] == f"SCALARS {name} {kind} 1" and lines[i + 1] == "LOOKUP_TABLE default"
            np.testing.assert_array_equal([float(v) for v in lines[i + 2:i + 2 + n]], expect)
            i += 2 + n
        assert lines[i] == "VECTORS velocity double"
        vel = np.array([[float(v) for v in line.split()] for line in lines[i + 1:i + 1 + n]])
        np.testing.assert_array_equal(vel[:, :2], result.v[k])
        assert len(lines) == i + 1 + n


def _lmp():
    from fiberdem.engines import lammps

    return lammps.executable(), lammps.child_env()


@pytest.mark.lammps
def test_lammps_reads_the_data_file_and_a_frame_of_the_dump_back(run, tmp_path):
    sf, result, paths = run
    sc = sf.scene
    exe, env = _lmp()
    k = len(result.t) - 1
    step = int(round(result.t[k] / result.dt))
    deck = f"""units si
dimension 2
boundary f f p
atom_style hybrid sphere bond
read_data {paths['.data']}
bond_style zero
bond_coeff *
pair_style zero 0.01
pair_coeff * *
read_dump {paths['.dump']} {step} x y vx vy box yes
compute bl all property/local btype batom1 batom2
dump a all custom 1 atoms.txt id mol type x y radius vx vy mass
dump_modify a format float %.17g sort id
dump b all local 1 bonds.txt c_bl[*]
run 0
"""
    (tmp_path / "in.check").write_text(deck)
    proc = subprocess.run([exe, "-in", "in.check", "-log", "none", "-screen", "none", "-nocite"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = (tmp_path / "atoms.txt").read_text().splitlines()
    assert lines[-len(sc.spheres.radius) - 1].startswith("ITEM: ATOMS id mol type x y radius vx vy mass")
    got = np.array([[float(v) for v in line.split()] for line in lines[-sc.n_spheres:]])
    np.testing.assert_array_equal(got[:, 1], trajectory.fiber_ids(sc))
    np.testing.assert_array_equal(got[:, 2], trajectory.sphere_types(sc))
    np.testing.assert_array_equal(got[:, 3:5], result.x[k])
    np.testing.assert_array_equal(got[:, 5], sc.spheres.radius)
    np.testing.assert_array_equal(got[:, 6:8], result.v[k])
    # LAMMPS' mass 4/3 pi r^3 density (from the file's diameter and density): the scene's to round-off
    np.testing.assert_allclose(got[:, 8], sc.spheres.mass, rtol=4e-16 * 8)
    blines = (tmp_path / "bonds.txt").read_text().splitlines()
    i = blines.index(next(line for line in blines if line.startswith("ITEM: ENTRIES")))
    read = {tuple(int(v) for v in line.split()) for line in blines[i + 1:]}
    expect = {(int(t), int(a) + 1, int(b) + 1) for t, a, b in trajectory.chain_bonds(sc)}
    assert {(t, min(a, b), max(a, b)) for t, a, b in read} == expect


# -- fiberdem simulate writes them, fiberdem draw draws them ---------------------------------------------------
def _cli(*argv, cwd=ROOT):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "fiberdem.cli", *map(str, argv)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sim")
    (folder / "six.toml").write_text(SCENE)
    proc = _cli("simulate", folder / "six.toml", "--out", folder / "six.csv")
    assert proc.returncode == 0, proc.stderr
    return folder


def test_simulate_writes_the_dump_the_data_file_and_the_scene_beside_the_trajectory(simulated):
    for suffix in trajectory.SUFFIXES:
        assert (simulated / f"six{suffix}").exists()
    assert len(list((simulated / "six-vtk").glob("six_*.vtk"))) == 5
    d = trajectory.read_dump(simulated / "six.dump")
    assert d["x"].shape == (5, 27)  # steps 400, a record every 100: 5 records of 1 + 4 x 5 + 2 x 3 spheres
    info = json.loads((simulated / "six.json").read_text())
    assert info["records"] == 5


def test_draw_makes_snapshots_and_an_animation_of_every_frame(simulated):
    from PIL import Image

    out = simulated / "pictures"
    proc = _cli("draw", simulated / "six.csv", "--out", out, "--snapshots", "2", "--frames", "5")
    assert proc.returncode == 0, proc.stderr
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) == 2
    with Image.open(pngs[0]) as im:
        assert im.size[0] > 300 and im.size[1] > 300
    with Image.open(out / "six.gif") as gif:
        assert gif.n_frames == 5
    assert "animation frame 5/5" in proc.stderr
    # the dump draws the same first snapshot as the table
    again = simulated / "again"
    proc = _cli("draw", simulated / "six.dump", "--out", again, "--snapshots", "2", "--animation", "none")
    assert proc.returncode == 0, proc.stderr
    assert [p.name for p in sorted(again.glob("*.png"))] == [p.name for p in pngs]
    assert not list(again.glob("*.gif"))


@pytest.mark.parametrize("argv, name", [
    (["draw", "{d}/nothing.csv"], "TRAJECTORY"),
    (["draw", "{d}/six.csv", "--out", "{d}/six.csv"], "--out"),  # the output is the input
    (["draw", "{d}/six.toml"], "TRAJECTORY"),  # not a trajectory
    (["draw", "{d}/six.csv", "--scene", "{d}/none.toml"], "--scene"),
    (["draw", "{d}/six.csv", "--frames", "1"], "--frames"),
    (["draw", "{d}/six.csv", "--animation", "avi"], "--animation"),
    (["draw", "{d}/orphan.csv"], "--scene"),  # no scene beside it
])
def test_bad_draw_input_is_one_line_naming_it(simulated, argv, name, capsys):
    from fiberdem.cli import main

    (simulated / "orphan.csv").write_text((simulated / "six.csv").read_text())
    code = main([a.format(d=simulated) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and f"`{name}`" in lines[0], err
    assert not (simulated / "six-draw").exists()  # nothing drawn


def test_the_drum_s_tick_turns_by_the_integral_of_its_ramp():
    from fiberdem.draw import drum_angle
    from fiberdem.scene import Drum

    d = Drum(np.zeros(2), 0.1, angular_velocity=4.0, ramp_time=0.5)
    # omega(t) = omega t / T on the ramp: its integral omega t^2 / (2 T), then omega (t - T / 2)
    assert drum_angle(d, 0.25) == pytest.approx(4.0 * 0.25**2 / 1.0, rel=1e-15)
    assert drum_angle(d, 0.5) == pytest.approx(1.0, rel=1e-15)
    assert drum_angle(d, 1.5) == pytest.approx(4.0 * 1.25, rel=1e-15)
    assert drum_angle(Drum(np.zeros(2), 0.1, angular_velocity=-2.0), 3.0) == -6.0


def test_a_drum_scene_is_drawn_with_its_polygon_and_a_turning_tick(tmp_path):
    from fiberdem.draw import Drawing
    from fiberdem.generate import add_fibers
    from fiberdem.scene import Scene

    s = Scene()
    s.add_drum([0.0, 0.0], 0.1, angular_velocity=2.0, facets=12)
    add_fibers(s, 5, 4, 0.01, 1e-3, kind="rigid", seed=1)
    x = s.spheres.position[None]
    fig = Drawing(s, x, "drum")
    drawn = fig.show(x[0], np.pi / 4)  # the tick at -pi/2 + omega t = 0: along +x
    tick = np.asarray(fig.tick.get_data())
    np.testing.assert_allclose(tick[1], 0.0, atol=1e-15)
    np.testing.assert_allclose(tick[0], [0.09, 0.105], rtol=1e-12)
    np.testing.assert_array_equal(fig.spheres.get_offsets(), x[0])
    assert len(drawn) == 4 and fig.ax.patches[0].get_xy().shape == (13, 2)  # the closed 12-gon
    fig.fig.savefig(tmp_path / "drum.png")
    assert (tmp_path / "drum.png").stat().st_size > 1000
