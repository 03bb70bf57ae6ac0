"""The YADE adapter against the native engine, its safety (no servers), its errors, its reference inputs.

Every test needs YADE importable from /usr/bin/python3 (Debian ``yade``): marked ``yade``; where CI
is, they run and never skip (a missing YADE fails them with the install command).

Agreement. On identical discrete scenes (symplectic Euler = YADE's leapfrog, the same dt, the same
end-of-contact convention ``tensile="cutoff"``), YADE and the native engine compute the same
numbers up to round-off. Measured (YADE 2023.02a, this adapter): taut-string and hanging-chain
periods identical to the last printed digit (relative difference 0 to 1e-15, N = 13..25);
rigid-impact (tensile = cutoff) V+ within 7e-14 |V-| and omega+ within 7e-12 rad/s over
beta = 0..85 deg. The one convention that differs, contact at exactly zero overlap, is pinned by
``test_zero_overlap_is_a_contact_in_yade``. The bounds below are therefore round-off bounds (1e-9),
far inside the acceptance (periods 1e-4 relative, velocities 1e-3 |V-|).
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
from fiberdem.engines import get_engine, yade
from fiberdem.errors import ParameterError
from fiberdem.scene import ContactLaw, Scene

pytestmark = pytest.mark.yade

#: Round-off bound of the engine agreement (measured <= 1e-14; see the module docstring).
ROUNDOFF = 1e-9


@pytest.fixture(autouse=True)
def _results(tmp_path, monkeypatch):
    """Run folders under the test's temporary folder; YADE must be there (fail, never skip)."""
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    assert yade.available(), f"YADE is not installed: `{yade.INSTALL}` (the yade tests never skip)"


def _both(benchmark, **params):
    a = run_case(benchmark, engine="native", **params)
    b = run_case(benchmark, engine="yade", **params)
    return a, b


# -- (a) agreement on identical discrete scenes ----------------------------------------------------------
@pytest.mark.parametrize("benchmark,params", [
    ("taut-string", {"n_particles": 13}),
    ("taut-string", {"n_particles": 13, "amplitude": 0.1}),
    ("hanging-chain", {"n_particles": 13, "mode": 2, "cycles": 4}),
])
def test_periods_agree_with_native(benchmark, params):
    a, b = _both(benchmark, **params)
    assert b["engine_version"].startswith("YADE ")
    assert a["steps"] == b["steps"] and a["dt"] == b["dt"]
    rel = abs(b["measured"]["period"] - a["measured"]["period"]) / a["measured"]["period"]
    assert rel <= ROUNDOFF, (f"{benchmark} {params}: YADE period {b['measured']['period']!r} vs native "
                             f"{a['measured']['period']!r} (relative {rel:.2e}; acceptance 1e-4)")


@pytest.mark.parametrize("angle", [0.0, 40.0, 80.0])
def test_rigid_impact_agrees_with_native(angle):
    a, b = _both("rigid-impact", angle_deg=angle, tensile="cutoff")
    v0 = abs(a["params"]["velocity"])
    L = (a["params"]["n_particles"] - 1) * a["params"]["diameter"]
    dv = abs(b["measured"]["velocity_after"] - a["measured"]["velocity_after"]) / v0
    dw = abs(b["measured"]["angular_velocity_after"] - a["measured"]["angular_velocity_after"]) * (L / 2) / v0
    assert dv <= ROUNDOFF and dw <= ROUNDOFF, (
        f"beta = {angle}: YADE V+ {b['measured']['velocity_after']!r}, w+ {b['measured']['angular_velocity_after']!r}"
        f" vs native {a['measured']['velocity_after']!r}, {a['measured']['angular_velocity_after']!r} "
        f"(|dV|/|V-| = {dv:.2e}, |dw| L/2/|V-| = {dw:.2e}; acceptance 1e-3)")


def test_zero_overlap_is_a_contact_in_yade():
    """The one convention in which the engines differ: a sphere at *exactly* zero overlap with a wall.
    YADE counts it as a contact (Ig2_Wall_Sphere_ScGeom keeps |dist| <= r, Law2_ScGeom_ViscElPhys_Basic
    acts while delta >= 0), so its dashpot pushes at step 0; the native law (Eq. 2) needs delta > 0.
    One ulp of overlap makes both engines apply it, and they agree to round-off again. (The
    rigid-impact benchmark starts a gap of half the allowed overlap above the plate for this reason;
    before, at beta = 70, 75, 85 deg the rounded start height was exactly r and the engines differed
    by 8.1e-3 |V-|.)"""
    def scene(y0):
        s = Scene(contact=ContactLaw(stiffness=1e5, damping=2.0, tensile="cutoff", sphere_sphere=False))
        s.add_sphere((0.0, y0), 0.01, 0.01, velocity=(0.0, -1.0))
        s.add_wall((0.0, 0.0), (0.0, 1.0))
        return s

    r, m, cn = 0.01, 0.01, 2.0
    dt = 0.1 * scene(r).smallest_period()
    touching = np.nextafter(r, 0.0)  # one ulp of overlap
    v = {}
    for name, y0 in (("yade", r), ("native", r), ("yade-touching", touching), ("native-touching", touching)):
        res = get_engine(name.split("-")[0]).run(scene(y0), dt=dt, steps=1, record_every=1)
        v[name] = res.v[1, 0, 1]
    kick = dt * cn * 1.0 / m  # the step-0 dashpot impulse per mass, m/s
    assert v["native"] == -1.0, v
    assert v["yade"] == pytest.approx(-1.0 + kick, rel=1e-12), v
    assert v["native-touching"] == pytest.approx(v["yade"], rel=1e-12), v
    assert v["yade-touching"] == pytest.approx(v["yade"], rel=1e-12), v


def test_spinning_disk_clump_agrees_with_native():
    """A free rigid fiber of disk members, translating and spinning (no contacts): the clump's inertia
    (disk members) and its initial angular momentum are the scene's. YADE's quaternion update of
    aspherical bodies turns by the angle to O((w dt)^3 / 12) per step, here 3e-10 rad after 400
    steps: member positions agree to that times the half length."""
    scene = Scene()
    fib = scene.add_rigid_fiber((0.0, 0.0), 0.3, 5, 0.0106, 0.0886, velocity=(0.5, -0.2),
                                angular_velocity=40.0, member="disk")
    dt, steps = 2e-5, 400
    a = get_engine("native").run(scene, dt=dt, steps=steps, record_every=100)
    b = yade.run(scene, dt=dt, steps=steps, record_every=100)
    np.testing.assert_allclose(b.counters["clump_inertia_z"], [fib.inertia(scene.spheres)], rtol=1e-12)
    half = 2 * 0.0106
    angle_error = steps * (40.0 * dt) ** 3 / 12
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=10 * angle_error * half + 1e-15)
    np.testing.assert_allclose(b.w, a.w, rtol=1e-12)
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=10 * angle_error * half * 40.0 + 1e-13)
    np.testing.assert_array_equal(b.t, a.t)


def test_point_loads_and_drag_agree_with_native():
    """Permanent forces (two loads on one sphere: their sum) and the drag PyRunner (-gamma m v,
    -gamma I w of the stored velocities, from the first step) on a chain with a tip load and a
    spinning free sphere: the native symplectic Euler to rounding (measured 2e-19 m, w equal)."""
    scene = Scene(drag=3.0)
    pos = np.column_stack([np.linspace(0.0, 0.04, 5), np.zeros(5)])
    scene.add_flexible_fiber(pos, 0.005, 0.002, 500.0, 0.0099, fixed=np.arange(5) == 0)
    scene.add_point_load(4, (0.01, -0.02))
    scene.add_point_load(4, (0.0, 0.005))
    spin = scene.add_sphere((0.0, 0.1), 0.01, 0.003, velocity=(0.2, -0.1))
    scene.spheres.angular_velocity[spin] = 40.0
    nat = get_engine("native").run(scene, dt=1e-5, steps=2000, record_every=500, integrator="symplectic-euler")
    res = yade.run(scene, dt=1e-5, steps=2000, record_every=500)
    np.testing.assert_allclose(res.x, nat.x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.v, nat.v, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.w[:, spin], nat.w[:, spin], rtol=1e-12, atol=0)
    assert np.abs(res.w[:, :spin]).max() < 1e-15  # the chain turns only by rounding of its bond torques


# -- (b) no listening socket --------------------------------------------------------------------------
def _listening_inodes() -> set[str]:
    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) > 9 and f[3] == "0A":  # state LISTEN
                inodes.add(f[9])
    return inodes


def _descendants(pid: int) -> set[int]:
    children = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _socket_inodes(pid: int) -> set[str]:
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


def test_no_listening_socket_during_a_run():
    """Poll, while the YADE child runs, the listening TCP sockets (/proc/net/tcp, tcp6) and the
    sockets the child holds: none of the child's is listening (the `yade` launcher would open ports
    9000+ and 21000+). Sockets of other processes are reported, not asserted."""
    before = _listening_inodes()
    seen_child, owned_listening, new_anywhere = set(), set(), set()
    done = threading.Event()

    def poll():
        while not done.is_set():
            listening = _listening_inodes()
            new_anywhere.update(listening - before)
            for pid in _descendants(os.getpid()):
                seen_child.add(pid)
                owned_listening.update(_socket_inodes(pid) & listening)
            time.sleep(0.01)

    t = threading.Thread(target=poll)
    t.start()
    try:
        case = run_case("hanging-chain", engine="yade", n_particles=13, cycles=20)
    finally:
        done.set()
        t.join()
    assert case["measured"]["period"] > 0
    assert seen_child, "the poller never saw the YADE child process"
    assert not owned_listening, f"the YADE run opened listening sockets (inodes {sorted(owned_listening)})"
    print(f"listening sockets that appeared elsewhere during the run: {len(new_anywhere)}")


# -- (c) two cases at once --------------------------------------------------------------------------------
def test_two_cases_run_at_once():
    results, errors = {}, []

    def go(key, benchmark, params):
        try:
            results[key] = run_case(benchmark, engine="yade", keep_run=True, **params)
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(repr(exc))

    jobs = [("taut", "taut-string", {"n_particles": 13}), ("chain", "hanging-chain", {"n_particles": 13})]
    threads = [threading.Thread(target=go, args=j) for j in jobs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert results["taut"]["run_dir"] != results["chain"]["run_dir"]  # kept: two folders
    for key, benchmark, params in jobs:
        native = run_case(benchmark, engine="native", **params)
        assert results[key]["measured"]["period"] == pytest.approx(native["measured"]["period"], rel=ROUNDOFF)


# -- (d) failures ---------------------------------------------------------------------------------------
def _small_scene():
    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 5, "cycles": 2})
    scene = b.build(p)
    return scene, b.plan(scene, p)


def test_unrepresentable_scenes_are_refused_before_a_run(tmp_path):
    scene, plan = _small_scene()
    scene.bonds.damping[:] = 0.1
    with pytest.raises(ParameterError, match="bonds.damping"):
        yade.run(scene, dt=plan["dt"], steps=10, run_dir=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    s = Scene(contact=ContactLaw(stiffness=1e5, tensile="cutoff"))
    s.add_sphere((0.0, 0.02), 0.01, 0.01)
    s.add_wall((0.0, 0.0), (1.0, 1.0))
    with pytest.raises(ParameterError, match="walls"):
        yade.build_script(s, 1e-5, 10, 1)
    # YADE's viscoelastic law clips tension: a scene asking for the tensile tail is refused
    s = Scene(contact=ContactLaw(stiffness=1e5, tensile="tail"))
    s.add_sphere((0.0, 0.02), 0.01, 0.01)
    s.add_wall((0.0, 0.0), (0.0, 1.0))
    with pytest.raises(ParameterError, match="`tensile` = 'tail'"):
        yade.run(s, dt=1e-5, steps=10, run_dir=tmp_path / "y")
    assert not (tmp_path / "y").exists()


# -- (e) reference inputs -------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["rigid-impact", "taut-string", "hanging-chain", "cantilever-modes-beam"])
def test_reference_scripts_run_by_hand(name, tmp_path):
    """Copy the reference script, run it as a user would, and measure its result like the benchmark."""
    ref = Path(yade.__file__).resolve().parents[2] / "reference_inputs" / "yade" / name / "script.py"
    shutil.copy(ref, tmp_path / "script.py")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run([yade.PYTHON, "script.py"], cwd=tmp_path, capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    _, bench, overrides = {case[0]: case for case in reference_cases("yade")}[name]
    b = get_benchmark(bench)
    p = b.resolve(overrides, engine="yade")
    scene = b.build(p)
    plan = b.plan(scene, p)
    data = yade.read_result(tmp_path, scene.n_spheres, plan["steps"], plan["record_every"])
    from fiberdem.engines.base import RunResult

    res = RunResult("yade", "", "symplectic-euler", plan["dt"], plan["steps"], data["steps"] * plan["dt"],
                    data["x"], data["v"], data["w"])
    measured = b.measure(res, scene, p)
    native = b.measure(get_engine("native").run(scene, **plan), scene, p)
    for key in measured:  # YADE's own defaults (rigid-impact: tensile=cutoff) in both engines
        scale = abs(p["velocity"]) if name == "rigid-impact" else abs(native[key])
        assert abs(measured[key] - native[key]) <= ROUNDOFF * max(scale, 1.0), (key, measured, native)
    assert math.isfinite(float(data["loop_s"]))
