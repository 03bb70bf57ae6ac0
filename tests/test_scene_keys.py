"""The scene's keys, declared once (:data:`fiberdem.scene.SCENE`): ``Scene.to_dict``, ``Scene.from_dict``
and the scene-file schema are derived from that one declaration.

References: the digests in ``tests/data/scene_dicts_499bd3f.json`` are of the plain data and the scene
files the code wrote at commit 499bd3f, when the keys were written three times (the schema, ``to_dict``,
``from_dict``): every example must still give the same text, byte for byte. The round trip
``from_dict(to_dict(s))`` must give back identical arrays for every example and every benchmark's default
scene in every engine's defaults (exact: ``to_dict`` writes every float with its full ``repr``).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from fiberdem import scenefile
from fiberdem.benchmarks import benchmark_names, get_benchmark
from fiberdem.errors import SceneError
from fiberdem.scene import SCENE, Scene

ROOT = Path(__file__).resolve().parent.parent
BEFORE = json.loads((ROOT / "tests" / "data" / "scene_dicts_499bd3f.json").read_text())["examples"]
EXAMPLES = sorted(p.stem for p in (ROOT / "examples").glob("*.toml"))


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _assert_same_scene(a: Scene, b: Scene):
    assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())
    for name in ("position", "velocity", "angular_velocity", "radius", "mass", "inertia", "fixed", "angle", "pinned"):
        x, y = getattr(a.spheres, name), getattr(b.spheres, name)
        assert x.dtype == y.dtype, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    for name in ("i", "j", "stiffness", "rest_length", "damping"):
        np.testing.assert_array_equal(getattr(a.bonds, name), getattr(b.bonds, name), err_msg=name)


@pytest.mark.parametrize("example", sorted(BEFORE))
def test_examples_write_the_same_text_as_before(example):
    sf = scenefile.load(ROOT / "examples" / f"{example}.toml")
    data = scenefile.scene_file_data(sf.scene, {"dt": 1e-5, "steps": 3}, sf.title)
    got = {"to_dict": _digest(json.dumps(sf.scene.to_dict())), "json": _digest(json.dumps(data, indent=1) + "\n"),
           "toml": _digest(scenefile.dumps_toml(data))}
    assert got == BEFORE[example]


@pytest.mark.parametrize("example", EXAMPLES)
def test_examples_round_trip(example, tmp_path):
    sf = scenefile.load(ROOT / "examples" / f"{example}.toml")
    _assert_same_scene(sf.scene, Scene.from_dict(sf.scene.to_dict()))
    for suffix in (".json", ".toml"):
        path = scenefile.write(tmp_path / f"{example}.scene{suffix}", sf.scene, {"dt": 1e-5, "steps": 3}, sf.title)
        _assert_same_scene(sf.scene, scenefile.load(path).scene)


@pytest.mark.parametrize("engine", ["native", "liggghts", "lammps", "yade"])
def test_benchmark_scenes_round_trip(engine):
    for name in benchmark_names():
        bench = get_benchmark(name)
        scene = bench.build(bench.resolve({}, engine=engine))
        _assert_same_scene(scene, Scene.from_dict(scene.to_dict()))


def test_the_schema_holds_the_scene_keys():
    """Each table of the scene's data is the scene file's explicit table of that name (one declaration)."""
    sections = {prefix.split("[")[0].rstrip("."): keys for _, prefix, keys in scenefile.SCHEMA}
    top = {key.name: key for key in scenefile.TOP}
    for key in SCENE:
        assert top[key.name].kind == key.kind
        if key.fields and key.name != "contact":
            assert sections[key.name] is key.fields
    law = {k.name for k in dict((k.name, k) for k in SCENE)["contact"].fields}
    assert law <= {k.name for k in scenefile.CONTACT}


def test_from_dict_names_a_missing_key():
    data = Scene().to_dict()
    data["spheres"] = [{"position": [0.0, 0.0], "radius": 1.0}]
    with pytest.raises(SceneError, match=r"`spheres\[0\]\.mass`"):
        Scene.from_dict(data)
