"""Many-fiber scenes from a seed (fiberdem.generate and the scene file's [[generate]] tables).

The facts checked are geometric and exact: the same seed gives identical arrays; no two spheres of
different fibers overlap (|x_i - x_j| > r_i + r_j, every pair); every sphere lies inside the box
(x - r > lo, x + r < hi) or the drum (|x - c| + r < R; Drum.overlaps < 0 for its polygon) and clear of
every wall; each fiber is the builders' straight chain (neighbours `spacing` apart, Eq. 9).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fiberdem import scenefile
from fiberdem.generate import GenerateError, add_fibers
from fiberdem.scene import Scene

ROOT = Path(__file__).resolve().parent.parent


def _box_scene():
    s = Scene()
    s.add_wall([0.0, 0.0], [0.0, 1.0])
    s.add_wall([0.0, 0.0], [1.0, 0.0])
    s.add_wall([0.1, 0.0], [-1.0, 0.0])
    return s


def _fiber_groups(scene):
    groups = [f.particles for f in scene.flexible_fibers] + [f.members for f in scene.rigid_fibers]
    owner = -np.ones(scene.n_spheres, np.int64)
    for g, idx in enumerate(groups):
        owner[idx] = g
    return groups, owner


def _assert_no_overlap_between_fibers(scene):
    x, r = scene.spheres.position, scene.spheres.radius
    _, owner = _fiber_groups(scene)
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    other = owner[:, None] != owner[None, :]
    gap = (d - r[:, None] - r[None, :])[other]
    assert gap.min() > 0, f"closest spheres of different fibers overlap by {-gap.min():.3g} m"


@pytest.mark.parametrize("kind", ["flexible", "rigid"])
def test_the_same_seed_gives_the_same_scene_and_another_seed_another(kind):
    kw = dict(kind=kind, box=[[0.0, 0.0], [0.1, 0.2]], n_particles_max=12,
              **({"stiffness": 1e3} if kind == "flexible" else {}))
    a, b, c = _box_scene(), _box_scene(), _box_scene()
    add_fibers(a, 25, 6, 0.004, 1e-4, seed=7, **kw)
    add_fibers(b, 25, 6, 0.004, 1e-4, seed=7, **kw)
    add_fibers(c, 25, 6, 0.004, 1e-4, seed=8, **kw)
    assert a.to_dict() == b.to_dict()  # every number exact
    assert a.n_spheres != c.n_spheres or not np.array_equal(a.spheres.position, c.spheres.position)


@pytest.mark.parametrize("spacing", [None, 0.003])
@pytest.mark.parametrize("model", ["angle", "beam"])
def test_fibers_in_a_box_do_not_overlap_and_stay_inside_it_and_clear_of_walls(spacing, model):
    s = _box_scene()
    lo, hi = np.array([0.0, 0.02]), np.array([0.1, 0.2])
    p = add_fibers(s, 25, 8, 0.004, 1e-4, spacing=spacing, n_particles_max=16, seed=3, box=[lo, hi],
                   stiffness=1e3, bending_stiffness=1e-5, bending_model=model)
    x, r = s.spheres.position, s.spheres.radius
    assert len(p.fibers) == 25 and s.n_spheres == p.n_particles.sum()
    assert ((x - r[:, None] > lo) & (x + r[:, None] < hi)).all()
    for w in s.walls:
        assert ((x - w.point) @ w.normal > r).all()
    _assert_no_overlap_between_fibers(s)
    a = 0.004 if spacing is None else spacing
    for f in s.flexible_fibers:  # a straight chain of the spacing (Eq. 9): the builder's bonds at rest
        np.testing.assert_allclose(np.linalg.norm(np.diff(x[f.particles], axis=0), axis=1), a, rtol=1e-12)
        np.testing.assert_allclose(s.bonds.rest_length[f.bonds], a, rtol=0)
        assert f.bending_model == model
    assert s.bending.angles.n == (p.n_particles - 2).sum() if model == "angle" else s.bending.beams.n == (
        p.n_particles - 1).sum()
    assert set(p.n_particles.tolist()) <= set(range(8, 17)) and len(set(p.n_particles.tolist())) > 1
    s.validate()


@pytest.mark.parametrize("facets", [0, 12])
def test_rigid_fibers_in_the_drum_stay_inside_it_and_clear_of_the_scene_s_spheres(facets):
    s = Scene()
    s.add_drum([0.01, -0.02], 0.1, facets=facets)
    s.add_sphere([0.01, -0.02], 0.02, 1e-3)  # an obstacle in the middle
    add_fibers(s, 30, 5, 0.004, 1e-4, kind="rigid", seed=11)
    x, r = s.spheres.position, s.spheres.radius
    assert (s.drum.overlaps(x, r) < 0).all()
    if facets == 0:
        assert (np.linalg.norm(x - s.drum.center, axis=1) + r < s.drum.radius).all()
    _assert_no_overlap_between_fibers(s)  # the obstacle is a group of its own (owner -1)
    for f in s.rigid_fibers:  # Eq. 9: touching members along (sin angle, cos angle)
        np.testing.assert_allclose(np.linalg.norm(np.diff(x[f.members], axis=0), axis=1), 0.004, rtol=1e-12)


def test_a_fixed_angle_gives_parallel_fibers():
    s = _box_scene()
    add_fibers(s, 10, 5, 0.004, 1e-4, angle=math.pi / 2, seed=1, box=[[0, 0], [0.1, 0.1]], stiffness=1e3)
    for f in s.flexible_fibers:
        np.testing.assert_allclose(np.diff(s.spheres.position[f.particles][:, 1]), 0.0, atol=1e-15)


@pytest.mark.parametrize("kw, name", [
    (dict(n_fibers=0), "n_fibers"),
    (dict(n_particles=1), "n_particles"),  # a flexible fiber has two spheres at least
    (dict(spacing=0.005), "spacing"),  # beyond the diameter: neighbours apart
    (dict(kind="rigid", spacing=0.003), "spacing"),
    (dict(box=[[0.1, 0.0], [0.0, 0.1]]), "box"),
    (dict(box=None), "box"),  # no box and no drum
    (dict(n_fibers=500), "n_fibers"),  # more area than the box
    (dict(n_particles=40), "n_particles"),  # longer than the box's diagonal
    (dict(n_fibers=120, max_attempts=50), "n_fibers"),  # jammed: no place found
])
def test_bad_values_name_the_parameter(kw, name):
    args = dict(n_fibers=20, n_particles=8, diameter=0.004, particle_mass=1e-4, stiffness=1e3, seed=0,
                box=[[0.0, 0.0], [0.1, 0.1]])
    args.update(kw)
    with pytest.raises(GenerateError) as err:
        add_fibers(Scene(), **args)
    assert err.value.name == name and "\n" not in str(err.value)


PILE = """
gravity = [0.0, -9.81]
[[walls]]
point = [0.0, 0.0]
normal = [0.0, 1.0]
[[spheres]]
position = [0.05, 0.05]
radius = 0.01
mass = 0.001
[[generate]]
kind = "flexible"
n_fibers = 12
n_particles = 6
diameter = 0.004
particle_mass = 1e-4
axial_rigidity = 100.0
box_min = [0.0, 0.0]
box_max = [0.1, 0.1]
seed = 5
[[generate]]
kind = "rigid"
n_fibers = 6
n_particles = 4
diameter = 0.004
particle_mass = 1e-4
box_min = [0.0, 0.0]
box_max = [0.1, 0.1]
[contact]
stiffness = 1e4
[run]
steps = 10
"""


def test_a_scene_file_s_generate_tables_build_the_api_s_scene(tmp_path):
    path = tmp_path / "pile.toml"
    path.write_text(PILE)
    sf = scenefile.load(path)
    s = Scene()
    s.add_wall([0.0, 0.0], [0.0, 1.0])
    s.add_sphere([0.05, 0.05], 0.01, 0.001)
    k, l0 = 100.0 / 0.004, 0.004  # EA / a, a (Eq. 18 at no tension)
    add_fibers(s, 12, 6, 0.004, 1e-4, stiffness=k, rest_length=l0, box=[[0, 0], [0.1, 0.1]], seed=5)
    add_fibers(s, 6, 4, 0.004, 1e-4, kind="rigid", box=[[0, 0], [0.1, 0.1]], seed=0)
    np.testing.assert_array_equal(sf.scene.spheres.position, s.spheres.position)
    np.testing.assert_array_equal(sf.scene.bonds.i, s.bonds.i)
    assert len(sf.scene.flexible_fibers) == 12 and len(sf.scene.rigid_fibers) == 6
    assert sf.origins[1] == "generate[0] fiber 0 sphere 0" and sf.origins[-1] == "generate[1] fiber 5 sphere 3"
    _assert_no_overlap_between_fibers(sf.scene)


@pytest.mark.parametrize("old, new, key", [
    ("n_fibers = 12", "n_fibers = 0", "generate[0].n_fibers"),
    ("n_fibers = 12", "n_fibers = 900", "generate[0].n_fibers"),
    ("box_max = [0.1, 0.1]\nseed = 5", "seed = 5", "generate[0].box_max"),
    ("axial_rigidity = 100.0", "axial_rigidity = 100.0\nmember = 'disk'", "generate[0].member"),
    ("kind = \"rigid\"\nn_fibers = 6", "kind = \"rigid\"\nn_fibers = 6\nspacing = 0.002", "generate[1].spacing"),
    ("seed = 5", "seed = -1", "generate[0].seed"),
])
def test_bad_generate_tables_are_one_line_naming_the_key_path(tmp_path, old, new, key):
    path = tmp_path / "pile.toml"
    assert old in PILE
    path.write_text(PILE.replace(old, new, 1))
    proc = subprocess.run([sys.executable, "-m", "fiberdem.cli", "simulate", str(path), "--out",
                           str(tmp_path / "t.csv")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"`{key}`" in lines[0] and "Traceback" not in proc.stderr, proc.stderr


def test_the_example_pile_has_its_fibers_apart_inside_its_walls():
    sf = scenefile.load(ROOT / "examples" / "fiber-pile.toml")
    assert 20 <= len(sf.scene.flexible_fibers) <= 60
    _assert_no_overlap_between_fibers(sf.scene)


@pytest.mark.parametrize("where", ["box", "drum"])
def test_binned_placement_is_the_scan_of_every_group(where, monkeypatch):
    """The placed groups binned into cells (generate._Placed) accept and refuse exactly the draws that
    testing every placed group accepts and refuses: the same scene, bit for bit, from the same seed
    (the reference meets every group, as the placement did before it binned them)."""
    from fiberdem import generate as gen

    def build():
        s = Scene()
        if where == "drum":
            s.add_drum((0.0, 0.0), 0.1)
            box = None
        else:
            s.add_sphere((0.05, 0.05), 0.01, 1e-3)  # a group of the scene's own
            box = ((0.0, 0.0), (0.3, 0.3))
        gen.add_fibers(s, 150 if box else 40, 4, 0.004, 1e-4, n_particles_max=12, stiffness=100.0, seed=7, box=box)
        return s

    binned = build()
    monkeypatch.setattr(gen._Placed, "near", lambda self, lo, hi, reach: range(len(self.x)))
    scanned = build()
    for name in ("position", "radius", "mass"):
        a, b = getattr(binned.spheres, name), getattr(scanned.spheres, name)
        assert a.tobytes() == b.tobytes() and a.shape == b.shape, name
