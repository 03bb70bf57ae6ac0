"""fiberdem: fiber models in DEM, checked against exact references, in every engine.

Commands: ``fiberdem list | run | simulate | compare | study | tradeoff | stability | bench |
reference-inputs | warmup``.

User mistakes (a bad parameter, an unknown name, an unstable dt, a missing or failing engine) print
one line on stderr and exit non-zero; a traceback means a bug.
"""

from __future__ import annotations

import argparse
import json
import sys

from . import compare, interrupt, paths, simulate, stability, tradeoff, warmup
from .benchmarks import COMMON, benchmark_names, get_benchmark, run_case, write_reference_inputs
from .draw import add_cli as add_draw_cli
from .engines import ENGINES, get_engine
from .errors import FiberdemError, ParameterError, Terminated, exit_codes_text, one_line
from .paths import check_output
from .study.runner import jsonable


def _parse_sets(items):
    out = {}
    for item in items or ():
        if "=" not in item or any(ch in item for ch in "\n\r"):
            raise ParameterError("--set", item, "NAME=VALUE on one line")
        k, v = item.split("=", 1)
        k = k.strip()
        if k in out:
            raise ParameterError(k, v.strip(), f"one --set {k}=VALUE (it was already set to {out[k]!r})",
                                 "give each parameter once")
        out[k] = v.strip()
    return out


def cmd_list(args) -> int:
    for name in benchmark_names():
        b = get_benchmark(name)
        print(f"{name}: {b.title}")
        for p in b.params:
            unit = f" [{p.unit}]" if p.unit else ""
            print(f"  {p.name:<18} = {p.default!s:<10}{unit:<9} {p.doc}")
        print()
    print("common to all benchmarks:")
    for p in COMMON:
        unit = f" [{p.unit}]" if p.unit else ""
        print(f"  {p.name:<18} = {p.default!s:<10}{unit:<9} {p.doc}")
    print()
    print("engines:")
    for name in ENGINES:
        try:
            eng = get_engine(name)
            state = "available" if eng.available() else "not installed"
            options = "; ".join(f"{k}: {allowed}" for k, (_, allowed) in eng.options.items())
        except ImportError:
            state, options = "adapter not installed", ""
        print(f"  {name:<10} {state}" + (f"  options: {options}" if options else ""))
    print("  (an engine's options: `fiberdem run ... --set NAME=VALUE`, `fiberdem simulate|compare ... --option "
          "NAME=VALUE`)")
    return 0


def cmd_run(args) -> int:
    run_dir = None if args.run_dir is None else check_output(args.run_dir, "--run-dir", folder=True)
    case = run_case(args.benchmark, engine=args.engine, run_dir=run_dir,
                    keep_run=True if args.keep_run else None, allow_large=True if args.allow_large else None,
                    **_parse_sets(args.set))
    if args.json:
        print(json.dumps(jsonable(case)))
    else:
        print(f"{case['benchmark']} in {case['engine']} ({case['engine_version']}), "
              f"{case['integrator']}, dt = {case['dt']:.4g} s, {case['steps']} steps, "
              f"{case['wall_s']:.2f} s")
        for k, v in case["measured"].items():
            if not all(isinstance((case[d] or {}).get(k), (int, float)) for d in ("reference", "rel_error",
                                                                               "rel_error_discrete")):
                print(f"  {k:<24} {v:+.8g}")  # a statistical benchmark's time average: no reference per case
                continue
            print(f"  {k:<24} {v:+.8g}   reference {case['reference'][k]:+.8g}   "
                  f"rel. error {case['rel_error'][k]:+.3e}   vs discrete model {case['rel_error_discrete'][k]:+.3e}")
    return 0


def cmd_reference_inputs(args) -> int:
    for engine in args.engine or list(ENGINES):
        if not get_engine(engine).external:
            continue  # an engine without input files (the native engine)
        for path in write_reference_inputs(engine):
            print(path)
    return 0


class _Parser(argparse.ArgumentParser):
    """A command-line mistake is one line too (argparse's usage block is left to ``-h``)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} -h)\n")


def main(argv=None) -> int:

    parser = _Parser(prog="fiberdem", description=__doc__.splitlines()[0], epilog=exit_codes_text(),
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p_list = sub.add_parser("list", help="benchmarks, their parameters (defaults, units) and engines")
    p_list.set_defaults(func=cmd_list)
    p_run = sub.add_parser("run", help="run one case of a benchmark")
    p_run.add_argument("benchmark")
    p_run.add_argument("--engine", default="native")
    p_run.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter")
    p_run.add_argument("--json", action="store_true", help="print one JSON object")
    p_run.add_argument("--run-dir", default=None, help="folder for an external engine's run (kept)")
    p_run.add_argument("--keep-run", action="store_true",
                       help="keep an external engine's run folder after a successful run (also FIBERDEM_KEEP_RUNS=1)")
    p_run.add_argument("--allow-large", action="store_true",
                       help="run a case beyond the step and memory budgets (also FIBERDEM_ALLOW_LARGE=1)")
    p_run.set_defaults(func=cmd_run)
    p_ref = sub.add_parser("reference-inputs", help="write reference_inputs/<engine>/<benchmark>/: every "
                           "benchmark's default case as each engine's input files")
    p_ref.add_argument("--engine", action="append", help="only this engine (repeatable; default every engine "
                       "that writes input files)")
    p_ref.set_defaults(func=cmd_reference_inputs)
    try:
        from . import study as _study  # noqa: F401
    except ImportError:
        _study = None
    if _study is not None and hasattr(_study, "add_cli"):
        _study.add_cli(sub)
    try:
        from . import bench as _bench  # noqa: F401
    except ImportError:
        _bench = None
    if _bench is not None and hasattr(_bench, "add_cli"):
        _bench.add_cli(sub)
    simulate.add_cli(sub)
    compare.add_cli(sub)
    tradeoff.add_cli(sub)
    stability.add_cli(sub)
    warmup.add_cli(sub)
    add_draw_cli(sub)
    args = parser.parse_args(argv)
    restore = _stop_on_sigterm()
    try:
        import os

        if os.environ.get(paths.RESULTS_ENV):  # refused up front, whether or not this run writes there
            paths.results()
        return args.func(args)
    except FiberdemError as exc:
        print(f"fiberdem: error: {one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)  # exiting: a further Ctrl-C changes nothing
        if isinstance(exc, Terminated):
            print("fiberdem: terminated (SIGTERM): stopped, with every engine process it had started",
                  file=sys.stderr)
            return exc.exit_code
        print("fiberdem: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `fiberdem list | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        restore()


def _stop_on_sigterm():
    """SIGTERM raises :class:`~fiberdem.errors.Terminated` in the main thread (a clean stop, as
    Ctrl-C: an engine's processes are killed on the way out) while a command runs; returns the
    function that puts the previous handler back. Nothing changes where SIGTERM is not at its
    default (a study worker has its own) or off the main thread."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return lambda: None

    def on_sigterm(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: the clean-up is not interrupted
        raise Terminated()

    signal.signal(signal.SIGTERM, on_sigterm)
    interrupt.arm()  # and during a long compiled call, which holds the main thread (fiberdem.interrupt)

    def restore():
        interrupt.disarm()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    return restore


if __name__ == "__main__":
    sys.exit(main())
