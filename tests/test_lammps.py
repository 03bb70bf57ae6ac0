"""The LAMMPS engine against the native engine, on one rank and two, its errors, its inputs.

Every test needs the lammps and mpich wheels (``make setup`` installs them into .venv) and carries
the ``lammps`` marker; none skips: without them they fail with the pip command.

Measured (LAMMPS 22 Jul 2025 - Update 4 vs the native engine, velocity Verlet, same dt):
- taut-string and hanging-chain periods on every case of their sweeps (35 and 32 cases): relative
  differences at most 9.0e-16 and 2.4e-15: the same velocity Verlet on the same harmonic springs;
- rigid impact: V+ differs by 6.4e-8 |V-| at beta = 40 deg (0 at beta = 0), shrinking as dt^2
  (1.4e-8 at dt/2, 3.2e-9 at dt/4): LAMMPS' Richardson-iterated quaternion update against the
  native exact rotation by W dt; LAMMPS and LIGGGHTS (the same fix rigid) agree to 2e-14 |V-|;
- two MPI ranks give the same dump as one rank, bit for bit, for a 1000-sphere string and the
  rigid impact.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from fiberdem.benchmarks import get_benchmark, reference_cases, run_case
from fiberdem.engines import get_engine, lammps
from fiberdem.errors import EngineError, InstabilityError, ParameterError
from fiberdem.scene import ContactLaw, Scene
from fiberdem.study.sweeps import load

pytestmark = pytest.mark.lammps


#: reference_inputs/lammps/: folder -> (folder, benchmark, overrides) of the cases LAMMPS can represent
_CASES = {case[0]: case for case in reference_cases("lammps")}


def _representable():
    """The reference-input folders: each benchmark's default case and its other bending
    formulations, where LAMMPS can represent them (the others have no reference inputs)."""
    return list(_CASES)

#: the acceptance bound on periods (measured: <= 2.4e-15, see the module docstring)
PERIOD_RTOL = 1e-12
#: rigid impact, times |V-|: the measured quaternion residue 6.4e-8 with a margin
VELOCITY_ATOL = 1e-7


@pytest.fixture(autouse=True)
def _results_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))


def test_lammps_is_installed():
    assert lammps.available(), f"LAMMPS is missing: install it with `{lammps.INSTALL}`"
    assert lammps.version().startswith("LAMMPS 22 Jul 2025")
    eng = get_engine("lammps")
    assert eng is lammps.ENGINE and eng.style["label"] == "LAMMPS" and "ranks" in eng.options


# -- agreement with the native engine ------------------------------------------------------------
def _cases(sweep, quick):
    return [c.overrides for c in load(sweep).cases(quick=quick, variants=["liggghts"])]


@pytest.mark.parametrize("sweep", ["taut-string", "hanging-chain"])
def test_periods_equal_native_on_every_sweep_case(sweep):
    """Every string and chain case of the sweeps (the full grids): same dt, same steps, periods
    within 1e-12 relative."""
    worst = 0.0
    for ov in _cases(sweep, quick=False):
        ov = {k: v for k, v in ov.items() if k != "integrator"}
        nat = run_case(sweep, engine="native", integrator="velocity-verlet", **ov)
        lmp = run_case(sweep, engine="lammps", **ov)
        assert lmp["dt"] == nat["dt"] and lmp["steps"] == nat["steps"] and lmp["run_dir"] is None
        np.testing.assert_allclose(lmp["measured"]["period"], nat["measured"]["period"], rtol=PERIOD_RTOL,
                                   err_msg=str(ov))
        worst = max(worst, abs(lmp["measured"]["period"] / nat["measured"]["period"] - 1))
    print(f"{sweep}: largest relative period difference {worst:.2e}")


@pytest.mark.parametrize("angle", [0.0, 40.0, 80.0])
def test_post_impact_velocity_agrees_with_native(angle):
    nat = run_case("rigid-impact", engine="native", integrator="velocity-verlet", angle_deg=angle)
    lmp = run_case("rigid-impact", engine="lammps", angle_deg=angle)
    v_minus = abs(nat["params"]["velocity"])
    diff = abs(lmp["measured"]["velocity_after"] - nat["measured"]["velocity_after"])
    assert diff <= VELOCITY_ATOL * v_minus, (lmp["measured"], nat["measured"])
    if angle == 0.0:  # no rotation: no quaternion, the same arithmetic
        assert diff <= 1e-13 * v_minus


def test_rigid_impact_residue_is_second_order_in_dt():
    """The residue is the rotation update (LAMMPS' quaternion vs the exact W dt): it falls as dt^2
    (measured 6.4e-8, 1.4e-8, 3.2e-9 |V-| at dt_fraction 0.1, 0.05, 0.025), so it is not a modelling
    difference."""
    diffs = []
    for frac in (0.1, 0.05, 0.025):
        nat = run_case("rigid-impact", engine="native", integrator="velocity-verlet", angle_deg=40.0,
                       dt_fraction=frac)
        lmp = run_case("rigid-impact", engine="lammps", angle_deg=40.0, dt_fraction=frac)
        diffs.append(abs(lmp["measured"]["velocity_after"] - nat["measured"]["velocity_after"]))
    assert diffs[0] / diffs[1] > 3.5 and diffs[1] / diffs[2] > 3.5, diffs


def test_rigid_fiber_mass_inertia_and_spin():
    """A spinning, drifting rigid fiber with disk members (1/2 m r^2) and no contact: the body's
    inertia from the infile; the same trajectory as native to the quaternion residue."""
    scene = Scene()
    scene.add_rigid_fiber(center=(0.0, 0.0), angle=0.3, n_particles=4, diameter=0.02, particle_mass=0.01,
                          velocity=(0.5, -0.2), angular_velocity=7.0, member="disk")
    rows = lammps.rigid_bodies(scene)
    assert rows[0][7] == scene.rigid_fibers[0].inertia(scene.spheres)
    assert rows[0][16] == rows[0][7] * 7.0  # angular momentum I W
    nat = get_engine("native").run(scene, dt=1e-4, steps=500, record_every=100, integrator="velocity-verlet")
    lmp = lammps.run(scene, dt=1e-4, steps=500, record_every=100)
    np.testing.assert_allclose(lmp.x, nat.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(lmp.w[:, 0], 7.0, rtol=1e-12)


@pytest.mark.parametrize("tensile", ["tail", "cutoff"])
def test_sphere_sphere_contact_and_wall_agree_with_native(tensile):
    """pair granular hooke with an absolute dashpot between two free spheres (oblique,
    frictionless) and a sphere on a wall; ``cutoff`` is ``limit_damping``."""
    scene = Scene(contact=ContactLaw(stiffness=1e5, damping=3.0, tensile=tensile))
    scene.add_sphere((0.0, 0.0), 0.01, 0.01, velocity=(1.0, 0.0))
    scene.add_sphere((0.0200001, 0.003), 0.01, 0.02, velocity=(-0.5, 0.0))
    wall = Scene(contact=ContactLaw(stiffness=1e5, damping=3.0, tensile=tensile))
    wall.add_sphere((0.0, 0.0102), 0.01, 0.01, velocity=(0.3, -1.0))
    wall.add_wall((0.0, 0.0), (0.0, 1.0))
    for s in (scene, wall):
        rn = get_engine("native").run(s, dt=2e-5, steps=400, integrator="velocity-verlet")
        rl = lammps.run(s, dt=2e-5, steps=400)
        np.testing.assert_allclose(rl.x, rn.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rl.v, rn.v, rtol=0, atol=1e-9)


def test_point_load_and_drag_agree_with_native():
    """fix addforce (point loads) and fix viscous, viscous/sphere with gamma m and gamma I (the
    drag) on a chain with a tip load and a spinning free sphere: the native velocity-Verlet
    trajectory to the rounding of the force sums (measured 0 / < 1e-15 m)."""
    scene = Scene(drag=3.0)
    pos = np.column_stack([np.linspace(0.0, 0.04, 5), np.zeros(5)])
    scene.add_flexible_fiber(pos, 0.005, 0.002, 500.0, 0.0099, fixed=np.arange(5) == 0)
    scene.add_point_load(4, (0.01, -0.02))
    spin = scene.add_sphere((0.0, 0.1), 0.01, 0.003, velocity=(0.2, -0.1))
    scene.spheres.angular_velocity[spin] = 40.0
    deck = lammps.deck_text(lammps.build_deck(scene, 1e-5, 10, 1))
    assert "addforce 0.01 -0.02 0" in deck and "viscous/sphere" in deck
    nat = get_engine("native").run(scene, dt=1e-5, steps=2000, record_every=500, integrator="velocity-verlet")
    lmp = lammps.run(scene, dt=1e-5, steps=2000, record_every=500)
    np.testing.assert_allclose(lmp.x, nat.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(lmp.v, nat.v, rtol=0, atol=1e-11)
    np.testing.assert_allclose(lmp.w, nat.w, rtol=1e-12, atol=0)
    assert lmp.w[-1, spin] < 40.0 * math.exp(-3.0 * 0.02) * (1 + 1e-6)  # the spin decays as exp(-gamma t)


def test_cantilever_static_agrees_with_native_to_the_cosine_term():
    """cantilever-static (angle formulation): LAMMPS' angle_style cosine, E = k_b (1 - cos theta),
    is the scene's 1/2 k_b theta^2 less k_b theta^4/24, so the tip deflections differ by a term
    quadratic in the load. Measured: 1.33e-4 relative at the default P L^2/EI = 1 and 1.80e-6 at
    0.1 (the ratio 74: quadratic, with the elastica's own curvature); the native engine is within
    2e-11 of the discrete reference."""
    diffs = []
    for tip in (1e-3, 1e-4):
        nat = run_case("cantilever-static", engine="native", integrator="velocity-verlet", tip_load=tip)
        lmp = run_case("cantilever-static", engine="lammps", tip_load=tip)
        a, b = lmp["measured"]["tip_deflection"], nat["measured"]["tip_deflection"]
        diffs.append(abs(a / b - 1))
    assert diffs[0] < 2e-4 and diffs[1] < 3e-6, diffs
    assert diffs[0] / diffs[1] > 50, diffs


def _bent_touching_fibers(angle_law: str) -> dict:
    """The LAMMPS row of ``fiberdem compare examples/touching-fibers.toml --conventions engine`` with
    angle bending EI = 1e-3 N m^2 in both fibers, at the engine option ``angle_law``."""
    from fiberdem import compare, scenefile

    root = Path(__file__).resolve().parent.parent
    sf = scenefile.load(root / "examples" / "touching-fibers.toml",
                        ["fibers[0].bending_stiffness=1e-3", "fibers[1].bending_stiffness=1e-3"])
    rows = compare.compare(sf, engines=["lammps"], tolerance=1e-9, conventions="engine",
                           options={"angle_law": angle_law})
    return rows[1]


def test_bent_touching_fibers_agree_with_native_at_the_exact_angle_law():
    """Two touching-bead fibers with angle bending falling on each other (contacts, friction, a wall),
    LAMMPS against native velocity Verlet at LAMMPS' conventions. ``angle_law = exact`` (angle_style
    lepton: the scene's 1/2 k_b theta^2, LAMMPS' clamp of 1/sin theta_L at 0.001 undone) is the native
    force to rounding: measured 1.1e-11 L over the run (the scene does not diverge), held at the
    comparison's tolerance 1e-9 L. The default ``cosine``, k_b (1 - cos theta), is the scene's energy
    less k_b theta^4/24, a relative moment theta^2/6 (2.7e-4 at the 0.04 rad these fibers bend):
    measured 2.4e-4 L, held above 1e-5 L, so the quartic term is what the exact law removes."""
    exact = _bent_touching_fibers("exact")
    assert exact["status"] == "ok" and not exact["chaotic"], exact["reason"]
    assert exact["options"] == {"angle_law": "exact"}  # the row says which law it ran
    assert exact["max_position_difference_rel"] <= 1e-9
    cosine = _bent_touching_fibers("cosine")
    assert cosine["max_position_difference_rel"] > 1e-5


def test_exact_angle_law_deck():
    """``angle_law = exact``: ``angle_style lepton`` and one ``t 0 E`` coefficient per stiffness, E the
    energy of :meth:`Lammps.angle_expression` (no spaces: one field of the data file); the default
    stays ``cosine`` with K = k_b; any other law is refused in one line naming the option."""
    b = get_benchmark("cantilever-modes")
    scene = b.build(b.resolve({"n_particles": 6}))
    kb = float(scene.bending.angles.stiffness[0])
    deck = dict((c, a) for c, a in lammps.build_deck(scene, 1e-4, 10, 1, angle_law="exact") if c != "#")
    assert deck["angle_style"] == "lepton"
    expr = lammps.Lammps.angle_expression(kb)
    assert " " not in expr and f"0.5*{kb!r}*" in expr
    assert f"Angle Coeffs\n\n1 0 {expr}\n" in lammps.data_text(scene, "exact")
    assert dict(lammps.build_deck(scene, 1e-4, 10, 1))["angle_style"] == "cosine"
    with pytest.raises(ParameterError, match="angle_law"):
        get_engine("lammps").check_options({"angle_law": "harmonic"})


def test_exact_angle_law_raises_the_time_limit(monkeypatch):
    """Under ``angle_law`` exact the estimated time limit grows by SAFETY x steps x angle types x
    ``exact_angle_step_s`` (Lepton's measured 1.05 to 1.35 ms per step and type, held at 1.5 ms); the
    default law and a limit given by the caller are left as they are."""
    from fiberdem.engines import base

    seen = []
    monkeypatch.setattr(base.ExternalEngine, "run_checked", lambda self, scene, **kw: seen.append(kw["time_limit"]))
    monkeypatch.delenv(base.TIME_LIMIT_ENV, raising=False)
    eng = get_engine("lammps")
    b = get_benchmark("cantilever-modes")
    scene = b.build(b.resolve({"n_particles": 6}))
    run = dict(dt=1e-4, steps=1000, integrator="velocity-verlet", record_every=10)
    eng.run_checked(scene, angle_law="exact", **run)
    eng.run_checked(scene, **run)
    eng.run_checked(scene, angle_law="exact", time_limit=5.0, **run)
    assert seen[0] == pytest.approx(eng.time_limit(scene, 1000) + base.SAFETY * 1000 * 1.5e-3, rel=1e-12)
    assert seen[1] is None and seen[2] == 5.0


# -- MPI ------------------------------------------------------------------------------------------
def test_two_ranks_equal_one_rank():
    """A 1000-sphere string (bonds across the two ranks' boundary) and the rigid impact (contacts):
    measured bit for bit; held to 1e-12 m and 1e-9 m/s."""
    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 1000, "amplitude": 0.01})
    scene = b.build(p)
    dt = scene.resolve_dt(dt_fraction=0.1)
    one = lammps.run(scene, dt=dt, steps=400, record_every=200)
    two = lammps.run(scene, dt=dt, steps=400, record_every=200, ranks=2)
    assert two.counters["ranks"] == 2
    np.testing.assert_allclose(two.x, one.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(two.v, one.v, rtol=0, atol=1e-9)
    r1 = run_case("rigid-impact", engine="lammps", angle_deg=40.0)
    r2 = run_case("rigid-impact", engine="lammps", angle_deg=40.0, ranks=2)
    assert r2["params"]["ranks"] == 2
    for k in r1["measured"]:
        assert r2["measured"][k] == pytest.approx(r1["measured"][k], rel=1e-12, abs=1e-12)


def _listening_tcp() -> dict[str, str]:
    """inode -> local address (hex ip:port) of every listening TCP socket."""
    out = {}
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) > 9 and f[3] == "0A":
                out[f[9]] = f[1]
    return out


def _sockets(pid: int) -> set[str]:
    out = set()
    try:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                out.add(target[8:-1])
    except OSError:
        pass
    return out


def _descendants(pid: int) -> set[int]:
    from fiberdem.engines.base import _descendants as desc

    return set(desc(pid))


LOOPBACK = ("0100007F", "00000000000000000000000001000000")


def test_two_ranks_listen_on_loopback_only():
    """While two ranks run, every listening socket of the children is bound to 127.0.0.1 (MPICH's
    tcp transport on lo; the gforker launcher opens no port)."""
    seen, bad = set(), {}
    done = threading.Event()

    def poll():
        while not done.is_set():
            listening = _listening_tcp()
            for pid in _descendants(os.getpid()):
                seen.add(pid)
                for inode in _sockets(pid) & set(listening):
                    if listening[inode].split(":")[0] not in LOOPBACK:
                        bad[inode] = listening[inode]
            time.sleep(0.01)

    t = threading.Thread(target=poll)
    t.start()
    try:
        b = get_benchmark("taut-string")
        scene = b.build(b.resolve({"n_particles": 1000, "amplitude": 0.01}))
        lammps.run(scene, dt=scene.resolve_dt(dt_fraction=0.1), steps=4000, record_every=0, ranks=2)
    finally:
        done.set()
        t.join()
    assert len(seen) >= 3, "the poller did not see the launcher and its two ranks"
    assert not bad, f"listening sockets beyond the loopback interface: {bad}"


def test_time_limit_kills_every_rank(tmp_path):
    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 2000, "amplitude": 0.01})
    scene = b.build(p)
    folder = tmp_path / "hung"
    with pytest.raises(EngineError) as info:
        lammps.run(scene, dt=scene.resolve_dt(dt_fraction=0.1), steps=10**8, record_every=0, ranks=2,
                   run_dir=folder, time_limit=3.0)
    assert "time limit of 3 s" in str(info.value) and str(folder) in str(info.value)
    time.sleep(0.5)
    left = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if os.readlink(d / "cwd") == str(folder) and "Z" not in (d / "stat").read_text().split(")")[1][:3]:
                    left.append(int(d.name))
            except OSError:
                continue
    assert not left, f"processes left running in {folder}: {left}"


# -- the scene as LAMMPS holds it -------------------------------------------------------------------
def test_masses_are_bit_exact_and_checked(monkeypatch):
    b = get_benchmark("taut-string")
    scene = b.build(b.resolve({"n_particles": 13}))
    res = lammps.run(scene, dt=1e-5, steps=10, keep_run=True)
    _, mass = lammps.read_dump(Path(res.run_dir) / lammps.MASSES, scene.n_spheres, ("id", "mass"))
    np.testing.assert_array_equal(mass[0, :, 1], scene.spheres.mass)
    real = lammps.build_deck

    def wrong_mass(*args, **kw):
        return [(c, a.replace("mass 0.", "mass 1.") if c == "set" else a) for c, a in real(*args, **kw)]

    monkeypatch.setattr(lammps.Lammps, "build_deck", staticmethod(wrong_mass))
    with pytest.raises(EngineError, match="has mass"):
        lammps.run(scene, dt=1e-5, steps=10)


def _commands(deck) -> str:
    """The deck's commands as text, without its comments."""
    return lammps.deck_text([c for c in deck if c[0] != "#"])


def test_deck_holds_only_what_the_scene_needs():
    b = get_benchmark("taut-string")
    text = _commands(lammps.build_deck(b.build(b.resolve({})), 1e-4, 10, 1))
    assert "pair_style none" in text and "bond_style harmonic" in text and "dimension 2" in text
    for absent in ("granular", "wall/gran", "gravity", "rigid", "processors * * 1"):
        assert absent not in text, absent
    b = get_benchmark("rigid-impact")
    text = _commands(lammps.build_deck(b.build(b.resolve({})), 1e-5, 10, 1, ranks=2))
    assert "pair_style none" in text and "wall/gran granular hooke" in text and "limit_damping" not in text
    assert "fix bodies rigid rigid molecule infile rigid.fiberdem" in text and "processors * * 1" in text
    assert text.index("fix bodies rigid") < text.index("enforce2d")
    text = _commands(lammps.build_deck(b.build(b.resolve({"tensile": "cutoff"})), 1e-5, 10, 1))
    assert "limit_damping" in text


def test_bond_coefficient_is_half_the_spring_constant():
    scene = Scene()
    scene.add_flexible_fiber([[0, 0], [0.1, 0], [0.2, 0]], radius=0.025, mass=0.01, stiffness=400.0,
                             rest_length=0.1, fixed=[True, False, True])
    assert "Bond Coeffs\n\n1 200.0 0.1\n" in lammps.data_text(scene)


# -- errors ---------------------------------------------------------------------------------------------
def _small():
    b = get_benchmark("taut-string")
    return b.build(b.resolve({"n_particles": 5}))


def test_refused_scenes_and_options(tmp_path):
    s = Scene()  # bond dashpots with the beam formulation (bpm/rotational's dampers are another law)
    s.add_flexible_fiber([(0.0, 0.0), (0.01, 0.0), (0.02, 0.0)], 0.004, 0.002, 1e4, 0.01, damping=0.1,
                         bending_stiffness=1e-4, bending_model="beam")
    with pytest.raises(ParameterError, match="with the beam formulation"):
        lammps.run(s, dt=1e-6, steps=10, run_dir=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(ParameterError, match="ranks"):
        lammps.run(_small(), dt=1e-5, steps=10, ranks=0)
    with pytest.raises(ParameterError, match="integrator"):
        lammps.run(_small(), dt=1e-5, steps=10, integrator="symplectic-euler")


def test_stable_dt_is_two_over_omega_max():
    """Velocity Verlet is stable up to omega_max dt = 2 (the scene's stable_dt): the taut string
    stays bounded at 0.99 of it and grows without bound at 1.02 (measured: a non-finite state)."""
    b = get_benchmark("taut-string")
    scene = b.build(b.resolve({"n_particles": 13, "amplitude": 0.001}))
    limit = scene.stable_dt()
    steps = 20000
    ok = lammps.run(scene, dt=0.99 * limit, steps=steps, record_every=steps)
    assert np.ptp(ok.x[:, :, 1]) < 1.0
    with pytest.raises((InstabilityError, EngineError)):
        res = lammps.run(scene, dt=1.02 * limit, steps=steps, record_every=steps, check_stability=False)
        assert np.abs(res.x).max() < 1e3, "bounded beyond the stability limit"


# -- reference inputs -------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", _representable())
def test_reference_inputs_run_by_hand(name, tmp_path):
    from fiberdem.paths import REFERENCE_INPUTS

    folder = tmp_path / name
    shutil.copytree(REFERENCE_INPUTS / "lammps" / name, folder)
    proc = subprocess.run([lammps.executable(), "-in", lammps.DECK], cwd=folder, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=300, env=lammps.child_env())
    assert proc.returncode == 0 and "ERROR" not in proc.stdout, proc.stdout[-2000:]
    _, bench, overrides = _CASES[name]
    b = get_benchmark(bench)
    p = b.resolve(overrides, engine="lammps")
    scene = b.build(p)
    plan = b.plan(scene, p)
    steps, _ = lammps.read_dump(folder / lammps.DUMP, scene.n_spheres)
    every = plan["record_every"] or plan["steps"]  # 0: the first and the last state
    assert steps[-1] == plan["steps"] - plan["steps"] % every
    assert math.isfinite(float(_.max()))
