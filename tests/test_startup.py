"""A small run's start-up: the command line imports neither pandas nor scipy.stats (together about a
second of every command's start-up, measured in docs/speed.md), and ``fiberdem simulate``'s CSV
trajectory, written without pandas, is byte for byte what pandas' ``to_csv(index=False,
float_format="%.17g")`` writes (the reference)."""

from __future__ import annotations

import subprocess
import sys
import types

import numpy as np

from fiberdem import simulate


def test_the_command_line_imports_neither_pandas_nor_scipy_stats():
    code = ("import sys, fiberdem.cli; print(sorted(m for m in ('pandas', 'scipy.stats', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def _result(rng, n_rec=6, n=5):
    x = rng.normal(size=(n_rec, n, 2)) * 10.0 ** rng.integers(-300, 300, size=(n_rec, n, 2))
    x[0, :, 0] = [-0.0, 2.0, 1e20, 5e-324, 0.1]
    x[1, :, 1] = [1e16, 123456789012345678.0, -1.5, 1 / 3, 0.0]
    return types.SimpleNamespace(t=np.linspace(0.0, 0.25, n_rec), x=x, v=rng.normal(size=(n_rec, n, 2)),
                                 w=rng.normal(size=(n_rec, n)))


def test_csv_trajectory_is_the_bytes_pandas_writes(tmp_path):
    res = _result(np.random.default_rng(5))
    for case in ("finite", "nan"):
        if case == "nan":
            res.v[2, 3, 1] = np.nan  # pandas writes an empty field: the writer leaves it to pandas
        mine, ref = tmp_path / f"{case}.csv", tmp_path / f"{case}-pandas.csv"
        simulate.write_trajectory(res, mine)
        simulate.trajectory_table(res).to_csv(ref, index=False, float_format="%.17g")
        assert mine.read_bytes() == ref.read_bytes(), case


def test_npz_trajectory_holds_the_table_columns(tmp_path):
    res = _result(np.random.default_rng(6))
    simulate.write_trajectory(res, tmp_path / "r.npz")
    table = simulate.trajectory_table(res)
    with np.load(tmp_path / "r.npz") as z:
        assert list(z.files) == list(table.columns)
        for c in table.columns:
            ref = table[c].to_numpy()
            assert z[c].dtype == ref.dtype and z[c].tobytes() == ref.tobytes(), c


def test_one_benchmark_starts_without_the_others():
    """``fiberdem run taut-string`` finds its benchmark in its own module: neither pandas nor scipy.stats
    (which other benchmarks import) is imported, and the registry built later holds the same object."""
    code = ("import sys; from fiberdem.benchmarks import get_benchmark, benchmark_names, _registry; "
            "b = get_benchmark('taut-string'); heavy = sorted(m for m in ('pandas', 'scipy.stats') if m in sys.modules); "
            "benchmark_names(); print(heavy, _registry()['taut-string'] is b)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] True"


def test_dump_atoms_are_the_text_np_savetxt_writes(tmp_path):
    """The dump's atom lines (written without np.savetxt, which formats row by row) are, frame by frame,
    np.savetxt's text of the same rows (the reference)."""
    import io

    from fiberdem import trajectory
    from fiberdem.scene import Scene

    s = Scene()
    s.add_flexible_fiber([[0.0, 0.0], [0.002, 0.0], [0.004, 0.0]], 1e-3, 1e-4, 10.0, 0.002)
    s.add_sphere((0.01, 0.01), 1.5e-3, 2e-4)
    s.add_sphere((0.02, 0.01), 1.5e-3, 2e-4)
    res = _result(np.random.default_rng(7), n_rec=3, n=5)
    res.dt = 0.125
    path = trajectory.write_dump(tmp_path / "r.dump", s, res)
    frames = path.read_text().split("ITEM: TIME\n")[1:]
    assert len(frames) == 3
    head = np.stack([np.arange(1, 6), trajectory.fiber_ids(s), trajectory.sphere_types(s)], 1)
    for k, frame in enumerate(frames):
        rows = np.column_stack([head, res.x[k, :, 0], res.x[k, :, 1], s.spheres.radius, res.v[k, :, 0],
                                res.v[k, :, 1], res.w[k]])
        ref = io.StringIO()
        np.savetxt(ref, rows, fmt="%d %d %d %.17g %.17g 0 %.17g %.17g %.17g 0 %.17g")
        assert frame.split("\n", 10)[-1] == ref.getvalue(), k
