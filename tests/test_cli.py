"""The command line as a user meets it: JSON output and one-line errors with a non-zero exit."""

import json
import subprocess
import sys

import pytest

FIBERDEM = [sys.executable, "-m", "fiberdem.cli"]


def run(*args):
    return subprocess.run(FIBERDEM + list(args), capture_output=True, text=True, timeout=120)


def test_list_names_benchmarks_parameters_and_engines():
    out = run("list")
    assert out.returncode == 0
    for word in ("rigid-impact", "taut-string", "hanging-chain", "n_particles", "damping_mass",
                 "axial_stiffness", "length_convention", "native", "liggghts", "yade", "[m/s]"):
        assert word in out.stdout


def test_run_json():
    out = run("run", "taut-string", "--set", "n_particles=13", "--json")
    assert out.returncode == 0, out.stderr
    case = json.loads(out.stdout)
    for key in ("benchmark", "engine", "params", "measured", "reference", "rel_error", "dt", "steps", "wall_s"):
        assert key in case
    assert case["params"]["n_particles"] == 13 and case["engine"] == "native"
    assert abs(case["rel_error"]["period"]) < 0.02


def test_run_rigid_impact_json_keys():
    out = run("run", "rigid-impact", "--set", "angle_deg=30", "--json")
    case = json.loads(out.stdout)
    assert set(case["measured"]) == {"velocity_after", "angular_velocity_after"}


@pytest.mark.parametrize("args, name", [
    (["run", "taut-string", "--set", "n_particles=1"], "n_particles"),
    (["run", "rigid-impact", "--set", "particle_mass=-0.1"], "particle_mass"),
    (["run", "taut-string", "--set", "length=0"], "length"),
    (["run", "hanging-chain", "--set", "axial_stiffness=-5"], "axial_stiffness"),
    (["run", "taut-string", "--set", "dt=-1e-5"], "dt"),
    (["run", "rigid-impact", "--set", "restitution=1.5"], "restitution"),
    (["run", "rigid-impact", "--set", "restitution=0"], "restitution"),
    (["run", "taut-string", "--set", "amplitude=0.9"], "amplitude"),
    (["run", "taut-string", "--set", "dt=0.01"], "dt"),
    (["run", "taut-string", "--set", "n_particles=abc"], "n_particles"),
    (["run", "taut-string", "--set", "foo=1"], "foo"),
    (["run", "taut-strin"], "taut-strin"),
    (["run", "taut-string", "--engine", "lampps"], "lampps"),
])
def test_bad_input_one_line_no_traceback(args, name):
    out = run(*args)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr and f"`{name}`" in lines[0]


def test_exit_statuses_are_documented_in_the_help_and_the_bad_input_page():
    from pathlib import Path

    from fiberdem import errors

    out = run("--help")
    page = (Path(__file__).resolve().parent.parent / "docs" / "bad-input.md").read_text()
    # every status an error class exits with is listed, with the class named beside it
    for cls in (errors.ParameterError, errors.InstabilityError, errors.EngineNotFoundError, errors.EngineError,
                errors.OutputError):
        line = next(ln for ln in out.stdout.splitlines() if ln.strip().startswith(str(cls.exit_code) + " "))
        assert cls.__name__ in line, line
    assert "143" in out.stdout and "130" in out.stdout
    assert errors.exit_codes_text() in page  # docs/bad-input.md's list is the help's


def test_a_title_and_a_file_name_are_printed_quoted(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    from fiberdem.cli import main

    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    scene = Path(__file__).resolve().parent.parent / "examples" / "two-spheres.toml"
    out = tmp_path / "a\x1b[2Jb.csv"
    rc = main(["simulate", str(scene), "--set", 'title="red \\u001b[31m title\\nsecond line"', "--set",
               "run.duration=0.01", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and out.exists()
    # nothing but text reaches the terminal: the escape sequences and the line break come quoted
    assert "\x1b" not in text and all(line.isprintable() for line in text.splitlines())
    assert "'red \\x1b[31m title\\nsecond line'" in text and "a\\x1b[2Jb.csv" in text
