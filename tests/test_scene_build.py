"""The scene's builders append in amortised linear time (scene._Appendable) and build exactly what the
concatenating builders built: every array of every example scene, of every benchmark's default scene and
of generated scenes (flexible with both bending formulations, rigid, point loads) identical in values,
dtype and shape to the reference, which appends each builder call's rows with ``np.concatenate``
(the builders' code before they grew buffers)."""

from __future__ import annotations

import copy
import dataclasses
import pickle
from pathlib import Path

import numpy as np
import pytest

from fiberdem import generate, scene as scene_mod, scenefile
from fiberdem.benchmarks import benchmark_names, get_benchmark
from fiberdem.scene import Scene

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.toml"))


def _concatenate(self, **rows) -> None:
    """The reference: each field replaced by ``np.concatenate([field, rows])``."""
    for name, new in rows.items():
        setattr(self, name, np.concatenate([getattr(self, name), np.asarray(new)]))


def _arrays(scene: Scene) -> dict:
    out = {}
    parts = {"spheres": scene.spheres, "bonds": scene.bonds, "point_loads": scene.point_loads,
             "angles": scene.bending.angles, "beams": scene.bending.beams}
    parts.update({f"rigid{n}": f for n, f in enumerate(scene.rigid_fibers)})
    parts.update({f"flexible{n}": f for n, f in enumerate(scene.flexible_fibers)})
    for part, obj in parts.items():
        for f in dataclasses.fields(obj):
            out[f"{part}.{f.name}"] = getattr(obj, f.name)
    return out


def _generated(kind: str, model: str) -> Scene:
    s = Scene()
    s.add_sphere((0.5, 0.5), 0.01, 1e-3)
    generate.add_fibers(s, 30, 5, 0.004, 1e-4, kind=kind, n_particles_max=9, stiffness=100.0,
                        bending_stiffness=1e-6 if kind == "flexible" else 0.0, bending_model=model, seed=3,
                        box=((0.0, 0.0), (0.2, 0.2)))
    s.add_point_load(3, (0.0, -1.0))
    s.add_point_load(5, (1.0, 0.0))
    return s


BUILDS = ([(f"example {p.name}", lambda p=p: scenefile.load(p).scene) for p in EXAMPLES]
          + [(f"benchmark {n}", lambda n=n: get_benchmark(n).build(get_benchmark(n).resolve({})))
             for n in benchmark_names()]
          + [(f"generated {k} {m}", lambda k=k, m=m: _generated(k, m))
             for k, m in (("flexible", "angle"), ("flexible", "beam"), ("rigid", "angle"))])


@pytest.mark.parametrize("build", [b for _, b in BUILDS], ids=[i for i, _ in BUILDS])
def test_built_arrays_identical_to_concatenation(build, monkeypatch):
    grown = _arrays(build())
    with monkeypatch.context() as m:
        m.setattr(scene_mod._Appendable, "_extend", _concatenate)
        reference = _arrays(build())
    assert grown.keys() == reference.keys()
    for key, ref in reference.items():
        got = grown[key]
        if isinstance(ref, np.ndarray):
            assert (got.dtype, got.shape) == (ref.dtype, ref.shape), key
            assert got.tobytes() == ref.tobytes(), key
            assert got.flags.c_contiguous, key
        else:
            assert got == ref, key


def test_copies_and_pickles_append_on_their_own():
    """A copy (shallow or deep) or an unpickled scene shares no buffer with the original: appending to it
    leaves the original's arrays as they were, and the pickle holds the arrays' n rows, not the buffers."""
    s = Scene()
    for i in range(5):
        s.add_flexible_fiber([[0.01 * i, 0.0], [0.01 * i, 0.002]], 1e-3, 1e-4, 10.0, 0.002)
    before = _arrays(s)
    for other in (copy.copy(s.spheres), copy.deepcopy(s.spheres), pickle.loads(pickle.dumps(s.spheres))):
        other.append([[1.0, 1.0]], (0.0, 0.0), 1e-3, 1e-4, 4e-11, False)
        assert other.n == s.spheres.n + 1
    s2 = pickle.loads(pickle.dumps(s))
    s2.add_sphere((2.0, 2.0), 1e-3, 1e-4)
    for key, ref in before.items():
        np.testing.assert_array_equal(_arrays(s)[key], ref, err_msg=key)
    assert "_buffers" not in pickle.loads(pickle.dumps(s.spheres)).__dict__


def test_a_field_assigned_anew_is_taken_over():
    s = Scene()
    s.add_sphere((0.0, 0.0), 1e-3, 1e-4)
    s.spheres.radius = np.array([2e-3])
    s.add_sphere((1.0, 0.0), 1e-3, 1e-4)
    np.testing.assert_array_equal(s.spheres.radius, [2e-3, 1e-3])
