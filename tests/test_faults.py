"""Fault injection: an external engine that hangs, crashes, prints garbage or writes a truncated dump
(shims named ``liggghts`` first on PATH), Ctrl-C once and twice and SIGKILL during a study, and two
runners on one results folder. Each fault must end in bounded time with one line naming what went
wrong, lose nothing that had finished, leave no process behind and compute no case twice.

Orphans are found by a marker in the environment (``FIBERDEM_FAULT_MARK``) that every process of a
test inherits: after the command has ended, no living process may carry it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

#: the command line with the sweep folder of $FIBERDEM_TEST_SWEEPS (spawned workers re-import it)
CLI = """
import os, sys
from pathlib import Path
from fiberdem import paths
if os.environ.get("FIBERDEM_TEST_SWEEPS"):
    paths.SWEEPS = Path(os.environ["FIBERDEM_TEST_SWEEPS"])
if __name__ == "__main__":
    from fiberdem.cli import main
    sys.exit(main())
"""

#: a sweep: 4 fast native cases, then (with the liggghts variant) 2 cases of the shim engine
SWEEP = """
benchmark = "taut-string"
title = "faults"
engines = []
[params]
cycles = 3
[grid]
n_particles = [5, 6, 7, 8]
[variants.native]
"""
ENGINE_VARIANT = """
[variants.liggghts]
grid = { n_particles = [5, 6] }
"""

#: the shim's behaviours (``$SHIM_MODE``); ``-h`` (the version probe) answers at once
SHIM = r"""#!/bin/sh
if [ "$1" = "-h" ]; then
  [ "$SHIM_MODE" = "hang-probe" ] && { sleep 600 & wait; }
  echo "LIGGGHTS-PUBLIC 3.8.0 (fault shim)"; exit 0
fi
case "$SHIM_MODE" in
  hang) sleep 600 & sleep 600 & wait ;;
  crash) echo "ERROR: Lost atoms: original 5 current 4 (fault shim)" > screen.fiberdem; exit 1 ;;
  signal) kill -SEGV $$ ;;
  garbage) head -c 3000 /dev/urandom; exit 3 ;;
  truncated)
    echo "Loop time of 0.01 on 1 procs for 10 steps with 5 atoms" > log.fiberdem
    printf 'ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n5\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id x y vx vy omegaz\n1 0 0 0 0 0\n2 0.25 0 0 0 0\n' > dump.fiberdem
    exit 0 ;;
  loop-e) echo "Loop time of e on 1 procs for 10 steps with 5 atoms" > log.fiberdem; exit 0 ;;
  loop-inf) echo "Loop time of 1e999 on 1 procs for 10 steps with 5 atoms" > log.fiberdem; exit 0 ;;
esac
"""


def _marked(mark: str) -> list[int]:
    """Living processes whose environment holds ``FIBERDEM_FAULT_MARK=<mark>``."""
    found = []
    needle = f"FIBERDEM_FAULT_MARK={mark}".encode()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as fh:
                env = fh.read()
            with open(f"/proc/{entry}/stat") as fh:
                state = fh.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if needle in env.split(b"\0") and state != "Z":
            found.append(int(entry))
    return found


def _no_orphans(mark: str, within: float = 3.0) -> None:
    t0 = time.monotonic()
    while _marked(mark) and time.monotonic() - t0 < within:
        time.sleep(0.1)
    left = _marked(mark)
    for pid in left:  # do not leave them to the next test
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f"processes left behind: {left}"


@pytest.fixture
def world(tmp_path, request):
    """A results root, a sweep folder, the shim first on PATH, and the environment of a command."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    shim = bin_dir / "liggghts"
    shim.write_text(SHIM)
    shim.chmod(0o755)
    (tmp_path / "cli.py").write_text(CLI)
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    (sweeps / "faults.toml").write_text(SWEEP)
    (sweeps / "faults-engine.toml").write_text(SWEEP + ENGINE_VARIANT)
    mark = f"{request.node.name}-{os.getpid()}-{time.monotonic_ns()}"
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
           "FIBERDEM_RESULTS": str(tmp_path / "results"), "FIBERDEM_TEST_SWEEPS": str(sweeps),
           "FIBERDEM_FAULT_MARK": mark, "FIBERDEM_TIME_LIMIT": "2"}
    env.pop("FIBERDEM_ALLOW_LARGE", None)
    yield {"root": tmp_path, "env": env, "mark": mark, "cli": tmp_path / "cli.py",
           "raw": tmp_path / "results" / "raw"}
    _no_orphans(mark, within=0.5)


def _start(world, *argv, mode="", **kw):
    env = {**world["env"], "SHIM_MODE": mode}
    return subprocess.Popen([sys.executable, str(world["cli"]), *argv], env=env, cwd=world["root"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


def _run(world, *argv, mode="", timeout=60):
    t0 = time.monotonic()
    proc = _start(world, *argv, mode=mode)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err, time.monotonic() - t0


def _one_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _cases(world, variant="native", sweep="faults"):
    folder = world["raw"] / sweep / variant
    return sorted(folder.glob("*.json")) if folder.exists() else []


def _wait_for(pred, timeout, step=0.05):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(step)
    return False


# --- one engine run ---------------------------------------------------------------------------------

RUN = ("run", "taut-string", "--engine", "liggghts", "--set", "n_particles=5", "--set", "cycles=2")


def test_a_hanging_engine_is_killed_at_its_time_limit(world):
    rc, _, err, took = _run(world, *RUN, mode="hang")
    line = _one_line(err)
    assert rc == 5 and took < 20, (rc, took)
    assert "time limit of 2 s" in line and "run folder kept" in line
    _no_orphans(world["mark"])


def test_a_hanging_version_probe_is_killed_at_its_limit(world, monkeypatch):
    from fiberdem.engines.base import probe
    from fiberdem.errors import EngineError

    monkeypatch.setenv("FIBERDEM_FAULT_MARK", world["mark"])
    monkeypatch.setenv("SHIM_MODE", "hang-probe")
    t0 = time.monotonic()
    with pytest.raises(EngineError, match="time limit of 1 s"):
        probe([str(world["root"] / "bin" / "liggghts"), "-h"], time_limit=1.0)
    assert time.monotonic() - t0 < 5
    _no_orphans(world["mark"])


@pytest.mark.parametrize("mode, code, words", [
    ("crash", 5, "ERROR: Lost atoms"),
    ("signal", 5, "killed by signal 11"),
    ("garbage", 5, "characters of binary output"),
    ("truncated", 6, "is truncated: 2 of 5 atom lines"),
    ("loop-e", 6, "'Loop time of 'e' on' is not a time"),  # was a ValueError traceback
    ("loop-inf", 6, "'Loop time of '1e999' on' is not a time"),  # was a loop time of null
])
def test_a_failing_engine_is_one_line(world, mode, code, words):
    rc, out, err, took = _run(world, *RUN, mode=mode)
    line = _one_line(err)
    assert rc == code and words in line and took < 20, (rc, line)
    assert line.isprintable() and out == ""
    _no_orphans(world["mark"])


# --- a study ----------------------------------------------------------------------------------------


def test_ctrl_c_once_keeps_the_finished_cases_and_stops_within_5_s(world):
    # the native cases finish; the two shim cases hang (time limit 600 s here) when Ctrl-C comes
    world["env"]["FIBERDEM_TIME_LIMIT"] = "600"
    proc = _start(world, "study", "run", "faults-engine", "--jobs", "2", mode="hang")
    assert _wait_for(lambda: len(_cases(world, sweep="faults-engine")) == 4
                     and len(list((world["raw"] / "faults-engine" / "liggghts").glob(".*.claim"))) >= 1, 90)
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal does: the whole process group
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    took = time.monotonic() - t0
    assert proc.returncode == 130 and took < 5, (proc.returncode, took, err)
    assert "Traceback" not in err and "interrupted" in err
    assert len(_cases(world, sweep="faults-engine")) == 4  # every finished case kept
    assert not _cases(world, "liggghts", sweep="faults-engine")  # nothing half-written
    assert not list((world["raw"] / "faults-engine").rglob(".*.claim"))  # claims released
    _no_orphans(world["mark"])
    # the rest of the study: exactly the missing cases, and nothing when all is done
    rc, _, err, _ = _run(world, "study", "run", "faults-engine", "--engine", "native")
    assert rc == 0 and "nothing to do" in err


def test_ctrl_c_twice_stops_at_once(world):
    world["env"]["FIBERDEM_TIME_LIMIT"] = "600"
    proc = _start(world, "study", "run", "faults-engine", "--jobs", "2", "--engine", "liggghts", mode="hang")
    assert _wait_for(lambda: len(list((world["raw"] / "faults-engine" / "liggghts").glob(".*.claim"))) == 2, 90)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and time.monotonic() - t0 < 2, (proc.returncode, err)
    assert "Traceback" not in err
    _no_orphans(world["mark"])


def test_sigkill_loses_nothing_finished_and_resume_runs_the_rest(world):
    proc = _start(world, "study", "run", "faults", "--jobs", "2")
    assert _wait_for(lambda: len(_cases(world)) >= 1, 90)
    os.kill(proc.pid, signal.SIGKILL)  # the runner alone: its workers must follow it
    proc.communicate(timeout=30)
    _no_orphans(world["mark"])
    kept = _cases(world)
    for f in kept:  # complete or absent
        assert json.loads(f.read_text())["status"] == "ok"
    rc, _, err, _ = _run(world, "study", "run", "faults")
    assert rc == 0
    assert len(_cases(world)) == 4
    if len(kept) < 4:
        assert f"running {4 - len(kept)} of 4 cases" in err
    assert [f.read_text() for f in kept] == [f.read_text() for f in kept if f.exists()]


def test_two_runners_share_the_cases(world):
    sweep = (world["root"] / "sweeps" / "faults.toml")
    sweep.write_text(SWEEP.replace("cycles = 3", "cycles = 20").replace("[5, 6, 7, 8]", "[5, 6, 7, 8, 9, 10, 11, 12]"))
    a = _start(world, "study", "run", "faults")
    b = _start(world, "study", "run", "faults", "--jobs", "2")
    outs = [p.communicate(timeout=120) for p in (a, b)]
    assert a.returncode == 0 and b.returncode == 0, outs
    ran = []
    for _, err in outs:
        here = [ln for ln in err.splitlines() if "cases run here" in ln]
        if here:
            ran.append(int(here[0].split("] ")[1].split()[0]))
        elif "running 8 of 8" in err:
            ran.append(8)  # it ran alone
        else:
            ran.append(0)
    assert sum(ran) == 8, (ran, outs)  # no case computed twice
    assert len(_cases(world)) == 8
    _no_orphans(world["mark"])


def test_a_dead_runners_claim_is_taken_over_and_a_living_ones_is_left(world, monkeypatch):
    import fcntl

    from fiberdem import paths
    from fiberdem.study import runner, sweeps

    monkeypatch.setenv("FIBERDEM_RESULTS", world["env"]["FIBERDEM_RESULTS"])
    monkeypatch.setattr(paths, "SWEEPS", world["root"] / "sweeps")
    cases = sweeps.load("faults").cases()
    stale = runner.claim_file(paths.case_file("faults", "native", cases[0].case_id))
    stale.parent.mkdir(parents=True)
    stale.write_text("pid 999999999 since 0\n")  # a claim nobody holds: its runner died
    held = runner.claim_file(paths.case_file("faults", "native", cases[1].case_id))
    fd = os.open(held, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # a living runner's claim
    try:
        s = runner.run_sweep("faults", stream=open(os.devnull, "w"))
    finally:
        os.close(fd)
    assert (s["ran"], s["elsewhere"]) == (3, 1)
    assert {f.stem for f in _cases(world)} == {c.case_id for c in cases} - {cases[1].case_id}
    assert runner.run_sweep("faults", stream=open(os.devnull, "w"))["ran"] == 1


# --- killing fiberdem while a real engine runs --------------------------------------------------------

#: a tiny scene every external engine runs, long enough (2e6 steps) to be killed in the middle
LONG_SCENE = """title = "a long plucked string"
[[fibers]]
kind = "flexible"
start = [0.0, 0.0]
end = [1.0, 0.0]
n_particles = 5
linear_density = 0.01
axial_rigidity = 200.0
prestress = 10.0
fixed = "both"
pluck_position = 0.5
pluck_amplitude = 0.05
[run]
steps = 2000000
record_every = 0
"""

#: per engine: the extra arguments of `fiberdem run` and how many marked processes a started engine
#: has (fiberdem, the guard, the engine; LAMMPS on 2 ranks: mpiexec and both ranks)
KILLED_ENGINES = {"liggghts": ((), 3), "yade": ((), 3), "lammps": (("--set", "ranks=2"), 5)}


def _engine_or_skip(name):
    from fiberdem.engines import get_engine

    if not get_engine(name).available():
        pytest.skip(f"{name} is not installed")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "kill-TERM"])
@pytest.mark.parametrize("command", ["simulate", "run"])
@pytest.mark.parametrize("engine", sorted(KILLED_ENGINES))
def test_killing_fiberdem_kills_its_engine(world, engine, command, sig):
    _engine_or_skip(engine)
    extra, started = KILLED_ENGINES[engine]
    world["env"]["FIBERDEM_TIME_LIMIT"] = "600"  # only the signal may end the run here
    if command == "simulate":  # no engine options here: LAMMPS on 1 rank
        extra, started = (), 3
        scene = world["root"] / "long.toml"
        scene.write_text(LONG_SCENE)
        argv = ["simulate", str(scene), "--engine", engine]
    else:
        argv = ["run", "taut-string", "--engine", engine, "--set", "n_particles=5", "--set", "cycles=10000", *extra]
    # the real engine, not the shim: the shim's folder leaves PATH
    world["env"]["PATH"] = os.pathsep.join(p for p in world["env"]["PATH"].split(os.pathsep)
                                           if p != str(world["root"] / "bin"))
    proc = _start(world, *argv)
    # the engine has started once its processes exist (nothing else of the command forks)
    assert _wait_for(lambda: len(_marked(world["mark"])) >= started, 90), _marked(world["mark"])
    time.sleep(0.5)  # well inside the run: 2e6 steps take minutes
    os.kill(proc.pid, sig)  # fiberdem alone, as `kill` does: its engine must follow it
    _, err = proc.communicate(timeout=30)
    if sig == signal.SIGTERM:  # a clean stop: one line, the exit status of SIGTERM
        assert proc.returncode == 143 and "terminated" in _one_line(err), (proc.returncode, err)
    else:
        assert proc.returncode == -signal.SIGKILL
    _no_orphans(world["mark"], within=1.0)  # nothing of the run is left 1 s later


# --- reading an engine's output -----------------------------------------------------------------------


def _liggghts_folder(folder, scene, x0_first):
    """A finished LIGGGHTS run of ``scene`` (0 steps: one record) written by hand, its first x value
    ``x0_first``."""
    from fiberdem.engines import liggghts

    n = scene.n_spheres
    head = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
    rows = [f"{i + 1} {x0_first if i == 0 else repr(float(p[0]))} {float(p[1])!r} 0 0 0"
            for i, p in enumerate(scene.spheres.position)]
    (folder / liggghts.DUMP).write_text(head.format(n=n) + "ITEM: ATOMS " + " ".join(liggghts.DUMP_COLUMNS) + "\n"
                                        + "\n".join(rows) + "\n")
    masses = [f"{i + 1} {float(m)!r}" for i, m in enumerate(scene.spheres.mass)]
    (folder / liggghts.MASSES).write_text(head.format(n=n) + "ITEM: ATOMS id mass\n" + "\n".join(masses) + "\n")
    (folder / liggghts.LOG).write_text("Loop time of 0.01 on 1 procs for 0 steps with 5 atoms\n")


def test_a_non_finite_start_in_a_dump_is_an_output_fault_not_an_instability(tmp_path):
    from fiberdem.benchmarks import get_benchmark
    from fiberdem.engines import liggghts
    from fiberdem.errors import InstabilityError, OutputError

    bench = get_benchmark("taut-string")
    scene = bench.build(bench.resolve({"n_particles": 5}))
    _liggghts_folder(tmp_path, scene, "nan")
    # step 0 is the start fiberdem wrote, finite: a NaN there is the engine's output fault (exit 6)
    with pytest.raises(OutputError, match="first record") as info:
        liggghts.read(tmp_path, scene, dt=1e-4, steps=0, record_every=0, integrator="velocity-verlet", version="")
    assert not isinstance(info.value, InstabilityError)
    _liggghts_folder(tmp_path, scene, repr(float(scene.spheres.position[0, 0])))  # the same, finite: read
    result = liggghts.read(tmp_path, scene, dt=1e-4, steps=0, record_every=0, integrator="velocity-verlet",
                           version="")
    assert result.loop_s == 0.01 and (result.x[0] == scene.spheres.position).all()


def test_logs_are_read_in_bounded_pieces(tmp_path):
    from fiberdem.engines import base
    from fiberdem.errors import OutputError

    log = tmp_path / "log"
    log.write_bytes(b"x" * (3 * base.LINE_BYTES) + b"\nLoop time of 2.5 on 1 procs\n" + b"y" * 100)
    pieces = list(base.log_lines(log))
    assert max(len(p) for p in pieces) <= base.LINE_BYTES  # a line without a break is read in pieces
    assert base.loop_seconds(log, "LIGGGHTS") == 2.5
    log.write_bytes(b"z" * (3 * base.LINE_BYTES))
    with pytest.raises(OutputError, match="no 'Loop time' line"):
        base.loop_seconds(log, "LIGGGHTS")
    out = tmp_path / "stdout"
    out.write_bytes(b"a" * (4 * base.OUTPUT_READ_BYTES))
    text = base.read_bounded(out)
    assert len(text) < 1.1 * base.OUTPUT_READ_BYTES and "bytes left out" in text  # its first and last half


def test_a_dump_larger_than_its_records_is_not_read(tmp_path):
    from fiberdem.engines import base
    from fiberdem.errors import OutputError

    dump = tmp_path / "dump"
    dump.write_bytes(b"1 2 3 4 5 6\n" * 100000)  # 1.2 MB for one record of 5 atoms
    with pytest.raises(OutputError, match="more than its 1 records of 5 atoms"):
        base.check_dump_size(dump, 1, 5, 6, "LIGGGHTS")
    base.check_dump_size(dump, 10000, 5, 6, "LIGGGHTS")  # 10000 records may be that large


# --- SIGTERM during a long compiled call ----------------------------------------------------------------

#: a native run whose stepping kernel lasts minutes (3.7e7 steps of 100 spheres; its exact reference,
#: which would take longer still, is let through by --allow-large): the kernel holds the main thread.
#: It is inside the kernel 8 s after its start on the loaded 2-core machine: without the C handler of
#: fiberdem.interrupt it was still running 5.8 s after a SIGTERM sent then (5 s: still before it)
LONG_NATIVE = ("run", "hanging-chain", "--set", "length=0.0001", "--set", "n_particles=100", "--allow-large")


def test_sigterm_stops_a_native_run_inside_its_kernel_within_2_s(world):
    rc, _, err, _ = _run(world, "run", "hanging-chain", "--set", "n_particles=5", "--set", "cycles=2")
    assert rc == 0, err  # the chain kernel compiled (on a fresh numba cache) and cached before the timing
    proc = _start(world, *LONG_NATIVE)
    time.sleep(10.0)  # imports (3 s), the scene and its stable step, the cached kernel: inside the kernel
    assert proc.poll() is None, proc.communicate()
    t0 = time.monotonic()
    os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    took = time.monotonic() - t0
    assert took < 2.0, (took, err)
    assert proc.returncode == 143 and "terminated (SIGTERM)" in _one_line(err), (proc.returncode, err)
