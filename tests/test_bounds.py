"""Every documented bound of every benchmark runs, or is refused in one line.

For each benchmark and each numeric parameter with a ``low`` or ``high`` (``fiberdem list`` states
them), the default case with that one parameter at its bound is run by the command line: it must end
within its time (exit 0), or be refused before the run in one line (exit 2: an open bound, a
cross-parameter check, the cost budget of the run or of its exact reference), never with a
traceback, another exit status or a hang. Slow (about 5 s a case, some 200 cases): ``make test-bounds``
runs it (marker ``bounds``); ``make test`` and CI leave it out.

Left out: ``fabric-drum``'s bounds that only make the run long (``n_fibers``, ``n_particles``,
``revolutions``, ``settle_revolutions``, ``drum_radius``, ``fiber_length``: hours of a
many-fiber drum, not a question of the range); its other bounds are run.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from fiberdem.benchmarks import benchmark_names, get_benchmark

#: a bound's case ends within this (s): the default cases take 2-10 s through the command line here,
#: the longest admitted bound (the cost budgets' one to two minutes) less
TIME_LIMIT_S = 120
#: fabric-drum's bounds that only lengthen the run (see the module docstring)
LONG_ONLY = {("fabric-drum", n) for n in ("n_fibers", "n_particles", "revolutions", "settle_revolutions",
                                           "drum_radius", "fiber_length")}


def _bounds():
    out = []
    for name in benchmark_names():
        for p in get_benchmark(name).all_params():
            if p.kind not in (int, float) or p.choices or (name, p.name) in LONG_ONLY:
                continue
            for side, value, is_open in (("low", p.low, p.low_open), ("high", p.high, p.high_open)):
                if value is not None:
                    text = str(int(value)) if p.kind is int else repr(float(value))
                    out.append((name, p.name, side, text, is_open))
    return out


BOUNDS = _bounds()


@pytest.mark.slow
@pytest.mark.bounds
@pytest.mark.parametrize("benchmark, name, side, value, is_open", BOUNDS,
                         ids=[f"{b}-{n}={v}" for b, n, _, v, _ in BOUNDS])
def test_a_documented_bound_runs_or_is_refused_in_one_line(benchmark, name, side, value, is_open, tmp_path):
    exe = Path(sys.executable).with_name("fiberdem")
    env = {**os.environ, "FIBERDEM_RESULTS": str(tmp_path)}
    env.pop("FIBERDEM_ALLOW_LARGE", None)
    try:
        out = subprocess.run([str(exe), "run", benchmark, "--set", f"{name}={value}"], capture_output=True,
                             text=True, env=env, timeout=TIME_LIMIT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"`fiberdem run {benchmark} --set {name}={value}` ran longer than {TIME_LIMIT_S} s")
    assert "Traceback" not in out.stderr, out.stderr
    if is_open:  # an open bound is outside the range: refused, naming the parameter
        assert out.returncode == 2 and f"`{name}`" in out.stderr, (out.returncode, out.stderr)
    assert out.returncode in (0, 2), (out.returncode, out.stderr)
    if out.returncode == 2:
        lines = [ln for ln in out.stderr.strip().splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("fiberdem: error:"), out.stderr
