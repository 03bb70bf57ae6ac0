"""Scenes at rest: nothing moves, the start energy is round-off, and the native engine's instability
check must not take the growth of round-off for an instability (its energy scale has a floor from
the scene's stiffnesses and sizes, :meth:`fiberdem.engines.native._State.rest_energy_scale`)."""

from __future__ import annotations

import pytest

from fiberdem import scenefile
from fiberdem.engines import native

#: scene files at rest: a flexible fiber of 13 beads (EA = 2000 N, one end fixed, no gravity, no
#: prestress: it stopped at step 12 as "unstable"), the same fiber turned, a beam fiber, an
#: angle-spring fiber beside a sphere with contacts, a rigid fiber above a wall
AT_REST = {
    "flexible fiber": """
[[fibers]]
kind = "flexible"
start = [0.0, 0.0]
end = [1.0, 0.0]
n_particles = 13
linear_density = 0.01
axial_rigidity = 2000.0
fixed = "start"
""",
    "turned flexible fiber": """
[[fibers]]
kind = "flexible"
start = [0.3, 0.7]
end = [1.1, -0.2]
n_particles = 13
linear_density = 0.01
axial_rigidity = 2000.0
fixed = "start"
""",
    "beam fiber": """
[[fibers]]
kind = "flexible"
start = [0.3, 0.7]
end = [1.1, -0.2]
n_particles = 13
linear_density = 0.01
axial_rigidity = 2000.0
bending_stiffness = 1.0e-3
bending_model = "beam"
fixed = "start"
""",
    "angle-spring fiber with contacts": """
[[fibers]]
kind = "flexible"
start = [0.3, 0.7]
end = [1.1, -0.2]
n_particles = 13
radius = 0.02
linear_density = 0.01
axial_rigidity = 2000.0
bending_stiffness = 1.0e-3
fixed = "start"
[[spheres]]
position = [0.0, 0.0]
radius = 0.02
mass = 0.01
[contact]
stiffness = 1.0e4
""",
    "rigid fiber": """
[[fibers]]
kind = "rigid"
center = [0.3, 0.7]
angle_deg = 30.0
n_particles = 5
diameter = 0.01
particle_mass = 0.001
[[walls]]
point = [0.0, 0.0]
normal = [0.0, 1.0]
[contact]
stiffness = 1.0e4
restitution = 0.5
""",
}


@pytest.mark.parametrize("name", sorted(AT_REST))
@pytest.mark.parametrize("integrator", ["symplectic-euler", "velocity-verlet"])
def test_a_scene_at_rest_runs_and_stays_at_rest(name, integrator, tmp_path):
    path = tmp_path / "rest.toml"
    path.write_text(AT_REST[name] + "[run]\nsteps = 2000\nrecord_every = 100\n")
    sf = scenefile.load(path)
    plan = sf.plan()
    result = native.run(sf.scene, dt=plan["dt"], steps=plan["steps"], integrator=integrator,
                        record_every=plan["record_every"])  # was an InstabilityError at step 12
    state = native._State(sf.scene)
    floor = state.rest_energy_scale()
    assert floor > 0  # every scene here has a spring or a contact law to strain
    energy = sf.scene.energy(result.x, result.v, result.w, result.angle)
    # what grows is round-off, at least 1e6 below the floor (each spring strained by 1e-6 of its length)
    assert abs(energy).max() < 1e-6 * floor
    size = scenefile.length_scale(sf.scene)
    assert abs(result.x - sf.scene.spheres.position).max() < 1e-9 * size  # nothing moved beyond round-off
