"""The cross-validation study: sweeps (data) -> runner -> case files -> tables -> figures -> reports.

The pieces, one module each (the Makefile's study section chains them as file targets):

- :mod:`~fiberdem.study.sweeps`: the sweep files ``fiberdem/sweeps/<sweep>.toml`` -> cases.
- :mod:`~fiberdem.study.runner`: cases -> an executor (serial, local process pool, dask) -> one JSON
  file per case, written atomically; resume, failures as data, progress.
- :mod:`~fiberdem.study.tables`: case files -> tidy CSV tables; analytic curves; engine agreement.
- :mod:`~fiberdem.study.figures`: tables -> the paper's figures.
- :mod:`~fiberdem.study.claims`: the paper's claims checked on the tables, per engine.
- :mod:`~fiberdem.study.reports`: ``studies/<name>.py`` notebooks -> executed HTML reports.
- :mod:`~fiberdem.study.present`: numbers, tables, verdicts and findings as the reports show them.
- :mod:`~fiberdem.study.index`: the study on one page, ``reports/index.html``.

Every path comes from :mod:`fiberdem.paths` (``results/`` or ``results/quick/`` for QUICK=1).
Command line: ``fiberdem study list | probe | run | tables | figures | report | index | paths``.
"""

from __future__ import annotations

import sys

from .. import paths
from ..engines import ENGINES
from .runner import engine_status, missing_line, run_sweep
from .sweeps import load, sweep_names


def _quick(p):
    p.add_argument("--quick", action="store_true", help="the QUICK=1 subset (results under results/quick/)")


def cmd_list(args) -> int:
    for name in sweep_names():
        sw = load(name)
        n_full = len(sw.cases(variants=[next(iter(sw.variants))]))
        n_quick = len(sw.cases(quick=True, variants=[next(iter(sw.variants))]))
        print(f"{name}: {sw.title}")
        print(f"  benchmark {sw.benchmark}; {n_full} cases per variant ({n_quick} with --quick)")
        for label, v in sw.variants.items():
            extra = ", ".join(f"{k} = {val!r}" for k, val in v.overrides.items())
            print(f"  variant {label:<16} engine {v.engine}{'; ' + extra if extra else ''}")
    return 0


def cmd_probe(args) -> int:
    """Print one line per missing engine; with --write rewrite each status file only if it changed."""
    import json

    for engine in args.engines or list(ENGINES):
        st = engine_status(engine)
        if not st["available"]:
            print(missing_line(st), file=sys.stderr)
        if args.write:
            path = paths.engine_status(engine, args.quick)
            text = json.dumps(st, sort_keys=True) + "\n"
            if not path.exists() or path.read_text() != text:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
        elif st["available"]:
            print(f"{engine}: available, {st['version']}")
    return 0


def cmd_run(args) -> int:
    errors = 0
    for sweep in args.sweep:
        s = run_sweep(sweep, variants=args.variant, engines=args.engine, quick=args.quick, jobs=args.jobs,
                      executor=args.executor, scheduler=args.scheduler, retry_failed=args.retry_failed)
        errors += s["errors"]
    if errors:
        print(f"fiberdem: error: {errors} cases raised an unexpected exception (a bug: see 'traceback' in "
              "their case files); they are retried on the next run", file=sys.stderr)
        return 1
    return 0


def cmd_tables(args) -> int:
    from .tables import build, table_names  # here: pandas, which the runner and the other commands do without

    for name in args.names or table_names():
        df = build(name, args.quick)
        print(f"{paths.table(name, args.quick)}: {len(df)} rows")
    return 0


def cmd_figures(args) -> int:
    from .figures import Tables, draw, figure_names

    if args.list:
        print("\n".join(figure_names()))
        return 0
    t = Tables(args.quick)
    for name in args.names or figure_names():
        print(draw(name, args.quick, t))
    return 0


def cmd_report(args) -> int:
    from .reports import render, report_names  # here, as cmd_tables' tables

    for name in args.names or report_names():
        print(render(name, args.quick))
    return 0


def cmd_index(args) -> int:
    from .index import build

    print(build(args.quick))
    return 0


def cmd_paths(args) -> int:
    q = args.quick
    for key, val in (("study", paths.study_root(q)), ("raw", paths.study_root(q) / "raw"),
                     ("tables", paths.tables(q)), ("figures", paths.figures(q)), ("reports", paths.reports(q))):
        print(f"{key}={val}")
    return 0


def add_cli(sub) -> None:
    """Add ``fiberdem study ...`` to the command line (called by :func:`fiberdem.cli.main`)."""
    p = sub.add_parser("study", help="the cross-validation study: sweeps, tables, figures, reports")
    ss = p.add_subparsers(dest="study_command", required=True)

    q = ss.add_parser("list", help="the sweeps, their variants and case counts")
    q.set_defaults(func=cmd_list)

    q = ss.add_parser("probe", help="which engines are available (one line per missing engine)")
    q.add_argument("engines", nargs="*")
    q.add_argument("--write", action="store_true", help="rewrite the engine status files if changed")
    _quick(q)
    q.set_defaults(func=cmd_probe)

    q = ss.add_parser("run", help="run the cases of sweeps not yet done (resumes; failures recorded)")
    q.add_argument("sweep", nargs="+")
    q.add_argument("--variant", action="append", help="only this variant (repeatable)")
    q.add_argument("--engine", action="append", help="only the variants of this engine (repeatable)")
    q.add_argument("--jobs", "-j", type=int, default=1, help="local worker processes (default 1)")
    q.add_argument("--executor", choices=("local", "dask"), default="local")
    q.add_argument("--scheduler", help="dask scheduler address (with --executor dask)")
    q.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    _quick(q)
    q.set_defaults(func=cmd_run)

    q = ss.add_parser("tables", help="build the tidy CSV tables from the case files")
    q.add_argument("names", nargs="*", help="tables (default all): <sweep>, analytic-<sweep>, agreement, engines")
    _quick(q)
    q.set_defaults(func=cmd_tables)

    q = ss.add_parser("figures", help="draw the figures from the tables (default: every figure)")
    q.add_argument("names", nargs="*")
    q.add_argument("--list", action="store_true", help="print the names of every figure and stop")
    _quick(q)
    q.set_defaults(func=cmd_figures)

    q = ss.add_parser("report", help="execute studies/<name>.py (or the benchmark template) into "
                      "reports/<name>.html")
    q.add_argument("names", nargs="*")
    _quick(q)
    q.set_defaults(func=cmd_report)

    q = ss.add_parser("index", help="write reports/index.html: the study on one page, linking every report, "
                      "figure and table")
    _quick(q)
    q.set_defaults(func=cmd_index)

    q = ss.add_parser("paths", help="where the study writes (the Makefile uses the same layout)")
    _quick(q)
    q.set_defaults(func=cmd_paths)
