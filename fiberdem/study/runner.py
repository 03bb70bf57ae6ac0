"""The sweep runner: cases -> an executor -> one JSON file per finished case.

- **Unit of work: the case file** ``results/raw/<sweep>/<variant>/<case-id>.json``, written
  atomically (a temporary file in the same folder, then :func:`os.replace`) by the process that
  collects results, so a file is either complete or absent, whatever interrupts the run.
- **Resume**: a case whose file exists with status ``ok`` or ``failed`` is not run again; ``error``
  (a bug, not a physical failure) is retried, and so is ``failed`` with ``retry_failed``.
- **Claims**: a case is claimed (a locked ``.<case-id>.claim`` file beside its case file) just before
  it starts and released once its file is written, so several runners on one results folder share
  the cases and none is computed twice; a dead runner's claim is stale (the kernel dropped its lock)
  and is taken over.
- **Ctrl-C**: once, the finished cases are kept, the running ones stopped (workers and their
  engines' process groups) and the runner exits within a few seconds; twice, at once. Workers die
  with their runner, even when it is killed with SIGKILL.
- **Failures are data**: a :class:`~fiberdem.errors.FiberdemError` (unstable dt, engine failure,
  unreadable output) or a non-finite measurement becomes a record with ``status = "failed"`` and
  the one-line message; any other exception (a bug) becomes ``status = "error"`` with its traceback,
  the other cases still run, and the runner reports the count and exits non-zero.
- **Any unit of work**: :func:`run_specs` runs specs (plain dicts with ``sweep``, ``variant`` and
  ``case_id``, which name the file) through any module-level function that returns a record;
  :func:`run_sweep` is it for a sweep's cases and :func:`run_one`, the stability study for its
  bisections, map points and extremes.
- **CPU time**: a case of a sweep with ``cpu_time = true`` also records ``cpu_s``, the CPU seconds
  of this process and its children (an external engine's process counts) during the case, after a
  short untimed run of the native kernels the case uses (loading compiled kernels is not its cost),
  less the CPU seconds of the exact reference's solve (``reference_cpu_s``).
- **Executors** map :func:`run_one` over case specs (plain dicts): :class:`SerialExecutor`
  (``jobs = 1``), :class:`LocalExecutor` (a process pool of ``jobs`` workers, the default) and
  :class:`DaskExecutor` (a ``dask.distributed`` scheduler address; optional dependency). Workers
  only compute; they never write, so a remote cluster needs no shared file system.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from .. import __version__, paths
from ..benchmarks import get_benchmark, run_case
from ..engines import ENGINES, get_engine
from ..engines.base import _descendants
from ..errors import FiberdemError, ParameterError
from ..provenance import git_commit
from ..run import make_plan, run
from .sweeps import Case, load, resolve

#: case-file statuses: ``ok`` measured; ``failed`` the physics or an engine failed (message says
#: why; kept); ``error`` a bug (traceback; retried on the next run)
STATUSES = ("ok", "failed", "error")

class _Install(dict):
    """engine name -> its exact install command, as the engine declares it (``Engine.install``)."""

    def __missing__(self, engine):
        try:
            return get_engine(engine).install
        except Exception:  # noqa: BLE001 - an unknown or unimportable engine has no command
            return ""

    def get(self, engine, default=""):
        return self[engine] or default


#: How to get an engine: its declared install command (``make engines`` runs the apt ones as root).
INSTALL = _Install()


def jsonable(obj):
    """Non-finite floats -> None (JSON has no NaN), numpy scalars/arrays -> Python numbers/lists."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def engine_status(engine: str) -> dict:
    """``{"engine", "available", "version", "reason", "install"}`` for one engine (never raises)."""
    out = {"engine": engine, "available": False, "version": "", "reason": "", "install": ""}
    try:
        mod = get_engine(engine)
    except ImportError as exc:
        out["reason"] = f"its adapter {ENGINES[engine]} is not installed ({exc})"
        return out
    out["install"] = mod.install
    try:
        ok = bool(mod.available())
    except Exception as exc:  # noqa: BLE001 - an adapter's probe must not stop the study
        out["reason"] = f"{engine}.available() raised {type(exc).__name__}: {exc}"
        return out
    if not ok:
        out["reason"] = f"the {engine} executable or module was not found"
        return out
    out["available"] = True
    try:
        out["version"] = str(mod.version())
    except Exception as exc:  # noqa: BLE001
        out["version"] = f"unknown ({type(exc).__name__}: {exc})"
    return out


def missing_line(status: dict) -> str:
    """The one line that says an engine is missing, why, and how to install it."""
    hint = f"; install: {status['install']}" if status.get("install") else ""
    return f"{status['engine']}: not run, {status['reason']}{hint}"


def _references(benchmark: str, overrides: dict, engine: str):
    """(resolved params, reference, reference_discrete) without running, or Nones."""
    try:
        bench = get_benchmark(benchmark)
        p = resolve(bench, overrides, engine)
        ref, disc = bench.references(p)
        return p, ref, disc
    except Exception:  # noqa: BLE001 - best effort, for a failure record
        return None, None, None


def _cpu_seconds() -> float:
    import resource

    s = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


_WARM: set = set()


def _warm_up(spec: dict) -> None:
    """Load the compiled kernels a native case uses, once per process and (benchmark, integrator):
    ten untimed steps of the case's own scene. A case that cannot be built is left to the timed run,
    which records why."""
    try:
        bench = get_benchmark(spec["benchmark"])
        p = resolve(bench, spec["overrides"], spec["engine"])
        key = (spec["benchmark"], p.get("integrator"))
        if key in _WARM:
            return
        scene = bench.build(p)
        eng = get_engine(spec["engine"])
        steps = bench.plan(scene, p)
        run(scene, eng, make_plan(scene, eng, dt=steps["dt"], steps=10, integrator=p["integrator"]))
        _WARM.add(key)
    except Exception:  # noqa: BLE001 - the timed run reports the failure
        return


def run_one(spec: dict) -> dict:
    """Run one case spec (:meth:`Case.spec`) and return its record; never raises a
    :class:`FiberdemError` or a bug's exception (both become records). With ``spec["cpu_time"]``
    the record also holds ``cpu_s`` (see the module docstring)."""
    if not spec.get("cpu_time"):
        return _run_case(spec)
    if spec["engine"] == "native":
        _warm_up(spec)
    c0 = _cpu_seconds()
    rec = _run_case(spec)
    # the exact reference's solve (cached after the first case of its model) is not the run's cost
    rec["cpu_s"] = _cpu_seconds() - c0 - (rec.get("reference_cpu_s") or 0.0)
    return rec


def _run_case(spec: dict) -> dict:
    t0 = time.perf_counter()
    base = {k: spec[k] for k in ("sweep", "variant", "case_id", "point", "overrides")}
    try:
        case = run_case(spec["benchmark"], engine=spec["engine"], **spec["overrides"])
        bad = [f"{k} = {v!r}" for part in ("measured", "rel_error") for k, v in case[part].items()
               if not (isinstance(v, (int, float)) and math.isfinite(v))]
        if bad:
            raise FiberdemError(f"the run gave a non-finite result: {', '.join(bad)}")
        return jsonable({**base, **case, "status": "ok", "message": ""})
    except (FiberdemError, Exception) as exc:  # noqa: BLE001
        p, ref, disc = _references(spec["benchmark"], spec["overrides"], spec["engine"])
        try:
            version = str(get_engine(spec["engine"]).version())
        except Exception:  # noqa: BLE001
            version = ""
        bug = not isinstance(exc, FiberdemError)
        rec = {**base, "benchmark": spec["benchmark"], "engine": spec["engine"], "engine_version": version,
               "integrator": (p or {}).get("integrator") or "", "params": p or spec["overrides"],
               "measured": None, "reference": ref, "reference_discrete": disc,
               "status": "error" if bug else "failed",
               "message": (f"{type(exc).__name__}: {exc}" if bug else str(exc)).splitlines()[0] if str(exc)
               else type(exc).__name__,
               "error_type": type(exc).__name__, "wall_s": time.perf_counter() - t0,
               "fiberdem_version": __version__, "git_commit": git_commit()}
        if bug:
            rec["traceback"] = traceback.format_exc()
        return jsonable(rec)


def write_atomic(path: Path, record: dict) -> None:
    """Write ``record`` as JSON to ``path``: a temporary file in the same folder, flushed and
    fsynced, then :func:`os.replace` (atomic on POSIX): readers see the old file or the new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(record, fh, indent=1, sort_keys=True, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def read_record(path: Path) -> dict | None:
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, json.JSONDecodeError):
        return None


def is_done(path: Path, retry_failed: bool = False) -> bool:
    rec = read_record(path)
    if rec is None:
        return False
    return rec.get("status") == "ok" or (rec.get("status") == "failed" and not retry_failed)


# --- executors -------------------------------------------------------------------------------------
#
# An executor runs one spec at a time through ``submit`` (a future), ``wait`` (the futures done
# within a timeout), ``stop`` (abandon the running specs: gently, or at once) and ``close``; its
# ``capacity`` is how many specs run at once, so that the runner claims a case only when a worker is
# free for it (concurrent runners then share the cases).


def _done_future(fn, spec):
    from concurrent.futures import Future

    fut = Future()
    fut.set_result(fn(spec))
    return fut


class SerialExecutor:
    """Runs the specs one after the other in this process (a Ctrl-C interrupts the running case:
    an external engine's process group is killed by the engine contract)."""

    name = "serial"
    capacity = 1

    def submit(self, fn, spec):
        return _done_future(fn, spec)

    def wait(self, futures, timeout):
        return set(futures)

    def map_unordered(self, fn, specs):
        for spec in specs:
            yield spec, fn(spec)

    def stop(self, now: bool = False):
        pass

    def close(self, wait: bool = True):
        pass


def _die_with_parent() -> None:
    """Linux: this process gets SIGKILL when its parent dies (a runner killed with SIGKILL leaves
    no worker behind)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        pass


_BUSY = False


def _worker_stop(signum, frame):
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: the clean-up that follows is not interrupted
    if not _BUSY:
        os._exit(0)  # an idle worker just leaves
    raise KeyboardInterrupt


def _call(fn, spec):
    """``fn(spec)`` in a pool worker, marked busy (a stop then abandons the case, see :func:`_worker_stop`)."""
    global _BUSY
    _BUSY = True
    try:
        return fn(spec)
    finally:
        _BUSY = False


def _worker_init() -> None:
    """A pool worker: SIGINT ignored (a Ctrl-C reaches the runner, which stops its workers with one
    SIGTERM each: the running case is abandoned, an external engine's process group killed), and
    killed with its runner."""
    import signal

    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_stop)


def _kill_tree(pid: int, sig) -> None:
    for q in [pid] + (_descendants(pid) if sig != 15 else []):
        try:
            os.kill(q, sig)
        except (ProcessLookupError, PermissionError):
            pass


class LocalExecutor:
    """A local process pool of ``jobs`` workers (spawned processes: each imports fiberdem afresh)."""

    name = "local"

    def __init__(self, jobs: int):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.capacity = jobs
        self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_worker_init)

    def submit(self, fn, spec):
        # a worker started here inherits SIGINT ignored from its first instruction (a Ctrl-C while it
        # boots would otherwise kill it with a traceback): the runner stops it (stop)
        import signal
        import threading

        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            return self.pool.submit(_call, fn, spec)
        finally:
            if main:
                signal.signal(signal.SIGINT, old)

    def wait(self, futures, timeout):
        from concurrent.futures import FIRST_COMPLETED, wait

        return wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)[0]

    def map_unordered(self, fn, specs):
        from concurrent.futures import as_completed

        futures = {self.pool.submit(fn, s): s for s in specs}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()

    def _pids(self):
        return [p.pid for p in list((getattr(self.pool, "_processes", None) or {}).values()) if p.pid]

    def stop(self, now: bool = False):
        """Abandon the running specs: each worker gets one SIGTERM (it abandons its case and kills
        its engine's process group), or with ``now`` SIGKILL, with everything it started."""
        import signal

        for pid in self._pids():
            _kill_tree(pid, signal.SIGKILL if now else signal.SIGTERM)

    def close(self, wait: bool = True):
        self.pool.shutdown(wait=wait, cancel_futures=True)


class DaskExecutor:
    """The cases sent to a ``dask.distributed`` scheduler at ``address`` (``tcp://host:port``).
    The workers need fiberdem (and the engines) installed; they return records, this process writes."""

    name = "dask"
    capacity = 1 << 30  # every case at once: the scheduler queues them

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError:
            raise ParameterError("--executor", "dask", "local (dask.distributed is not installed)",
                                 "pip install 'fiberdem[dask]' or use --executor local") from None
        if not address:
            raise ParameterError("--scheduler", address, "a scheduler address such as tcp://127.0.0.1:8786")
        self.client = Client(address, timeout=30)
        self.futures = []

    def submit(self, fn, spec):
        fut = self.client.submit(fn, spec, pure=False,
                                 key=f"fiberdem-{spec['sweep']}-{spec['variant']}-{spec['case_id']}")
        self.futures.append(fut)
        return fut

    def wait(self, futures, timeout):
        from distributed import wait

        try:
            return set(wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED").done)
        except TimeoutError:
            return set()

    def map_unordered(self, fn, specs):
        from distributed import as_completed

        futures = {}
        for s in specs:
            fut = self.client.submit(fn, s, pure=False, key=f"fiberdem-{s['sweep']}-{s['variant']}-{s['case_id']}")
            futures[fut.key] = (fut, s)
        for fut in as_completed([f for f, _ in futures.values()]):
            yield futures[fut.key][1], fut.result()

    def stop(self, now: bool = False):
        self.client.cancel(self.futures, force=True)

    def close(self, wait: bool = True):
        self.client.close()


def make_executor(kind: str = "local", jobs: int = 1, scheduler: str | None = None):
    if kind == "dask":
        return DaskExecutor(scheduler)
    if kind != "local":
        raise ParameterError("--executor", kind, "local or dask")
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ParameterError("--jobs", jobs, "an integer >= 1")
    return SerialExecutor() if jobs == 1 else LocalExecutor(jobs)


# --- claims ----------------------------------------------------------------------------------------


def claim_file(case_path: Path) -> Path:
    """The claim of a case: ``.<case-id>.claim`` beside its case file."""
    case_path = Path(case_path)
    return case_path.with_name(f".{case_path.stem}.claim")


def claim(case_path: Path) -> int | None:
    """Claim the case of ``case_path`` for this process: its claim file, created if need be and
    locked (``flock``, exclusive). Returns the open descriptor (the claim lasts while it is open:
    :func:`release`), or None when a living runner holds it. The kernel drops the lock of a runner
    that dies however it dies, so a dead runner's claim is stale and simply taken over."""
    import fcntl

    lock = claim_file(case_path)
    lock.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(100):
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"pid {os.getpid()} since {time.time():.3f}\n".encode())
            return fd
        os.close(fd)  # its owner released and removed it meanwhile: claim the new one
    return None


def release(case_path: Path, fd: int) -> None:
    """End a claim (after the case file is written, or when the case is abandoned)."""
    try:
        os.unlink(claim_file(case_path))
    except FileNotFoundError:
        pass
    os.close(fd)


def _stat(path: Path):
    try:
        st = os.stat(path)
        return (st.st_ino, st.st_mtime_ns, st.st_size)
    except FileNotFoundError:
        return None


# --- progress --------------------------------------------------------------------------------------


class Progress:
    """Prints ``[label] done/total cases (...) elapsed, estimate`` at most every ``every`` s."""

    def __init__(self, label: str, total: int, skipped: int, stream=None, every: float = 5.0):
        self.label, self.total, self.skipped = label, total, skipped
        self.new = self.failed = self.errors = 0
        self.stream = stream or sys.stderr
        self.every = every
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.t_first = self.t0

    def line(self) -> str:
        now = time.perf_counter()
        el = now - self.t0
        done = self.skipped + self.new
        todo = self.total - done
        # the rate after the first result (the first one also pays for the workers' start-up)
        est = (f", about {(now - self.t_first) / (self.new - 1) * todo:.0f} s left"
               if self.new > 1 and todo and now > self.t_first else "")
        fails = f", {self.failed} failed" if self.failed else ""
        errs = f", {self.errors} errors (bugs)" if self.errors else ""
        return (f"[{self.label}] {done}/{self.total} cases ({self.skipped} already done{fails}{errs}), "
                f"elapsed {el:.1f} s{est}")

    def update(self, status: str) -> None:
        self.new += 1
        if self.new == 1:
            self.t_first = time.perf_counter()
        self.failed += status == "failed"
        self.errors += status == "error"
        now = time.perf_counter()
        if now - self.last >= self.every or self.skipped + self.new == self.total:
            self.last = now
            print(self.line(), file=self.stream, flush=True)


# --- the runner ------------------------------------------------------------------------------------


#: After the first Ctrl-C: how long the running cases may take to stop (s) before their workers are
#: killed; a second Ctrl-C kills them at once.
STOP_GRACE_S = 3.0


def run_specs(specs: list, fn=run_one, *, label: str, title: str | None = None, total: int | None = None,
              quick: bool = False, jobs: int = 1, executor: str = "local", scheduler: str | None = None,
              stream=None) -> dict:
    """Run ``fn`` (a module-level function: workers import it) over the ``specs`` that are to run,
    writing each record to ``paths.case_file(spec["sweep"], spec["variant"], spec["case_id"])``
    atomically, as the records arrive. ``total`` counts the done cases too (for the progress line;
    default: ``len(specs)``). Returns ``{"ran", "skipped", "failed", "errors", "elsewhere"}``.

    Each case is claimed (:func:`claim`) just before it starts, so runners sharing a results folder
    share its cases: a case claimed by another living runner, or finished by one since this run
    began, is left to it (``elsewhere``). Ctrl-C: the cases that finished are kept, the running ones
    are stopped (their workers and engines within :data:`STOP_GRACE_S`), and
    :class:`KeyboardInterrupt` is raised; a second Ctrl-C kills them at once."""
    import collections
    import signal
    import threading

    stream = stream or sys.stderr
    total = len(specs) if total is None else total
    summary = {"ran": 0, "skipped": total - len(specs), "failed": 0, "errors": 0, "elsewhere": 0}
    if not total:
        return summary
    prog = Progress(title or label, total, summary["skipped"], stream)
    if not specs:
        print(prog.line() + ": nothing to do", file=stream, flush=True)
        return summary
    ex = make_executor(executor, min(jobs, len(specs)) if executor == "local" else jobs, scheduler)
    print(f"[{label}] running {len(specs)} of {total} cases with the {ex.name} executor"
          + (f" ({jobs} workers)" if ex.name == "local" else ""), file=stream, flush=True)

    def case_path(spec):
        return paths.case_file(spec["sweep"], spec["variant"], spec["case_id"], quick)

    first = {id(spec): _stat(case_path(spec)) for spec in specs}  # the case files as this run found them
    pending = collections.deque(specs)
    busy = []  # claimed by another runner when we came to them
    running = {}  # future -> (spec, path, claim fd)
    interrupts = []  # times of Ctrl-C presses

    def finished_elsewhere(spec, path) -> bool:
        rec = read_record(path)
        if rec is None or rec.get("status") not in ("ok", "failed"):
            return False
        return rec.get("status") == "ok" or _stat(path) != first[id(spec)]

    def start(spec) -> bool:
        path = case_path(spec)
        if finished_elsewhere(spec, path):
            summary["elsewhere"] += 1
            return False
        fd = claim(path)
        if fd is None:
            busy.append(spec)
            return False
        if finished_elsewhere(spec, path):  # finished while we were claiming it
            release(path, fd)
            summary["elsewhere"] += 1
            return False
        try:
            fut = ex.submit(fn, spec)
        except BaseException:
            release(path, fd)
            raise
        running[fut] = (spec, path, fd)
        return True

    def collect(fut):
        spec, path, fd = running.pop(fut)
        try:
            rec = fut.result()
        except BaseException:  # noqa: BLE001 - a stopped worker's case: abandoned, not recorded
            release(path, fd)
            if interrupts:
                return
            raise
        rec = jsonable(rec)
        write_atomic(path, rec)
        release(path, fd)
        summary["ran"] += 1
        summary["failed"] += rec["status"] == "failed"
        summary["errors"] += rec["status"] == "error"
        if rec["status"] != "ok":
            print(f"[{spec['sweep']}/{spec['variant']}] {spec['case_id']}: {rec['status']}: {rec['message']}",
                  file=stream, flush=True)
        prog.update(rec["status"])

    def on_sigint(signum, frame):
        interrupts.append(time.monotonic())
        if len(interrupts) == 1:
            print(f"[{label}] interrupted: stopping the running cases (the finished ones are kept); "
                  "Ctrl-C again to stop at once", file=stream, flush=True)
            ex.stop(now=False)
        else:
            ex.stop(now=True)
            raise KeyboardInterrupt

    handler = threading.current_thread() is threading.main_thread() and ex.name != "serial"
    old = signal.signal(signal.SIGINT, on_sigint) if handler else None
    try:
        while pending or running or busy:
            while pending and len(running) < ex.capacity and not interrupts:
                start(pending.popleft())
            if not running and not pending:
                # only cases claimed by other runners are left: take over any whose runner has died
                again, busy[:] = list(busy), []
                for spec in again:
                    if interrupts or not start(spec):
                        continue
                if not running:
                    break
            if interrupts and time.monotonic() - interrupts[0] > STOP_GRACE_S:
                ex.stop(now=True)
            for fut in ex.wait(set(running), timeout=0.2):
                collect(fut)
            if interrupts and not running:
                break
        summary["elsewhere"] += len(busy)
        if summary["elsewhere"]:
            print(f"[{label}] {summary['ran']} cases run here, {summary['elsewhere']} by another runner on "
                  "this results folder", file=stream, flush=True)
        if interrupts:
            raise KeyboardInterrupt
    except BaseException:
        for _fut, (_spec, path, fd) in list(running.items()):
            release(path, fd)
        running.clear()
        ex.stop(now=True)
        raise
    finally:
        if handler:
            signal.signal(signal.SIGINT, old)
        ex.close(wait=not interrupts)
    return summary


def run_sweep(sweep: str, *, variants=None, engines=None, quick: bool = False, jobs: int = 1,
              executor: str = "local", scheduler: str | None = None, retry_failed: bool = False,
              stream=None) -> dict:
    """Run every case of ``sweep`` not yet done, in each variant whose engine is available.

    ``variants`` / ``engines`` restrict to those labels / engine names. Returns
    ``{"ran", "skipped", "failed", "errors", "missing": {engine: one-line reason}}``; writes the stamp
    :func:`fiberdem.paths.sweep_stamp` of each engine whose variants are all complete (every case
    has a file with status ok or failed) or which is missing.
    """
    stream = stream or sys.stderr
    sw = load(sweep)
    labels = [v for v in sw.variants if (variants is None or v in variants)
              and (engines is None or sw.variants[v].engine in engines)]
    if not labels:
        raise ParameterError("--variant/--engine", variants or engines, f"variants of {sweep}: {', '.join(sw.variants)}")
    summary = {"ran": 0, "skipped": 0, "failed": 0, "errors": 0, "missing": {}}
    status_cache: dict[str, dict] = {}
    todo: list[Case] = []
    per_label: dict[str, list[Case]] = {}
    for label in labels:
        engine = sw.variants[label].engine
        if engine not in status_cache:
            status_cache[engine] = engine_status(engine)
        st = status_cache[engine]
        cases = sw.cases(quick=quick, variants=[label])
        if not st["available"]:
            summary["missing"][engine] = missing_line(st)
            print(f"[{sweep}/{label}] {len(cases)} cases {missing_line(st)}", file=stream, flush=True)
            stamp = paths.sweep_stamp(sweep, engine, quick)
            stamp.parent.mkdir(parents=True, exist_ok=True)
            stamp.write_text(f"missing: {missing_line(st)}\n")
            continue
        per_label[label] = cases
        todo += [c for c in cases if not is_done(paths.case_file(sweep, label, c.case_id, quick), retry_failed)]
    summary.update(run_specs([c.spec() for c in todo], label=sweep, title=f"{sweep}{' quick' if quick else ''}: "
                             f"{', '.join(per_label)}", total=sum(len(c) for c in per_label.values()),
                             quick=quick, jobs=jobs, executor=executor, scheduler=scheduler, stream=stream))
    if not per_label:
        return summary
    # the stamp of an engine: every case of every variant of that engine has its file
    for engine in {sw.variants[label].engine for label in per_label}:
        cases = [c for c in sw.cases(quick=quick) if c.engine == engine]
        if all(is_done(paths.case_file(sweep, c.variant, c.case_id, quick)) for c in cases):
            paths.sweep_stamp(sweep, engine, quick).write_text(f"{len(cases)} cases\n")
    return summary
