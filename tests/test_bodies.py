"""Several bodies in one simulation (`meshfree.bodies`) and the contact between them
(`meshfree.contacts.BodyContact`): bodies are combined field by field, their reference pairs
stay within a body, the Hertz contact conserves momentum exactly and keeps bodies apart."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.bodies import Body, body_ranges, combine_bodies
from meshfree.contacts import BodyContact, Hertz
from meshfree.formulations import VariationalSolid
from meshfree.setups import box_lattice

SPACING = 0.5e-3


def _material():
    return mf.materials.JohnsonCook.low_strength_4340_steel()


def _block(lower, upper, speed, dim=2, material=None):
    material = material or _material()
    points, volumes, _ = box_lattice(lower, upper, SPACING)
    velocity = np.zeros_like(points)
    velocity[:, -1] = speed
    return {"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
            "smoothing_length": 1.5 * SPACING, **material.internal_fields}


def _two_blocks(speed=100.0, dim=2, gap=SPACING, contact=True, formulation=None):
    """Two blocks one above the other, their faces ``gap`` apart, moving toward each other."""
    material = _material()
    width = [3e-3] * (dim - 1)
    upper = _block([0.0] * (dim - 1) + [0.5 * gap], width + [0.5 * gap + 3e-3], -speed, dim, material)
    lower = _block([0.0] * (dim - 1) + [-0.5 * gap - 3e-3], width + [-0.5 * gap], speed, dim, material)
    bodies = [Body(name="upper", material=material, initial=upper), Body(name="lower", material=material, initial=lower)]
    boundaries = [BodyContact(normal=Hertz(modulus=115e9))] if contact else []
    return mf.Simulation(bodies=bodies, geometry=mf.geometry.Planar(dimension=dim),
                         basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
                         formulation=formulation or VariationalSolid(reference_update=None), boundaries=boundaries)


def test_bodies_are_combined_body_after_body_with_their_index():
    simulation = _two_blocks()
    state = simulation.state
    ranges = body_ranges(state.body)
    assert len(ranges) == 2 and ranges[0][0] == 0 and ranges[1][1] == state.particle_count
    upper = slice(*ranges[0])
    assert np.all(state.position[upper, 1] > 0.0) and np.all(state.velocity[upper, 1] == -100.0)


def test_the_reference_pairs_of_a_particle_are_of_its_own_body():
    """Two blocks one spacing apart are within each other's supports (h = 1.5 spacings), yet
    no pair joins them: each is at rest in its own basis (F = I), and neither feels the other
    but through the contact."""
    work = _two_blocks().workspace
    owner = np.repeat(np.arange(work.real_count), np.diff(work.row_bounds[:, [0, -1]], axis=1)[:, 0].astype(np.int64))
    assert np.array_equal(work.body[owner], work.body[work.neighbour])
    apart = _two_blocks(contact=False)
    apart.run(4e-6, progress=False)
    # Without a contact the blocks pass into each other: bodies meet only through contacts.
    state = apart.state
    assert state.position[state.body == 0, 1].min() < state.position[state.body == 1, 1].max()


def test_bodies_of_unlike_fields_are_refused_by_name():
    material = _material()
    initial = _block([0.0, 0.0], [1e-3, 1e-3], 0.0)
    gas = mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=5.0 / 3.0))
    with pytest.raises(ValueError, match="sets \\['deviatoric_stress', 'flow_work', 'plastic_strain', 'plastic_work', "
                                         "'temperature'\\], which its material IdealGas does not carry"):
        combine_bodies([Body(name="a", material=material, initial=initial), Body(name="b", material=gas, initial=initial)])
    unset = {key: value for key, value in initial.items() if key != "temperature"}
    with pytest.raises(ValueError, match="body 'b' does not set \\['temperature'\\], internal fields of its material"):
        combine_bodies([Body(name="a", material=material, initial=initial), Body(name="b", material=material, initial=unset)])
    fewer = {key: value for key, value in initial.items() if key != "velocity"}
    with pytest.raises(ValueError, match="they differ in \\['velocity'\\]"):
        combine_bodies([Body(name="a", material=material, initial=initial), Body(name="b", material=material, initial=fewer)])
    with pytest.raises(ValueError, match="names must differ"):
        combine_bodies([Body(name="a", material=material, initial=initial)] * 2)


def test_each_body_is_updated_by_its_own_material():
    """Two blocks of two yield stresses squeezed alike by one velocity field, one step (whose length both bodies set alike): each
    takes the stress of its own material, as it does alone (to 1e-9: each material sees views
    of its own particles; the second block's offset position changes the round-off of its
    differences). A body updated by the other's material differs by its yield stress."""
    soft = mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=0.3e9)
    hard = mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=1.5e9)
    first = _block([0.0, 0.0], [2e-3, 2e-3], 0.0, material=soft)
    second = _block([0.0, 3e-3], [2e-3, 5e-3], 0.0, material=hard)
    for initial in (first, second):  # the same squeeze of each: U_Y = -2e5/s (Y - Y_bottom)
        height = initial["position"][:, 1] - initial["position"][:, 1].min()
        initial["velocity"] = np.column_stack([np.zeros_like(height), -2e5 * height])
    geometry = mf.geometry.Planar(dimension=2)
    basis = mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian())
    both = mf.Simulation(bodies=[Body(name="soft", material=soft, initial=first),
                                 Body(name="hard", material=hard, initial=second)],
                         geometry=geometry, basis=basis, formulation=VariationalSolid(reference_update=None))
    assert isinstance(both.material, mf.bodies.BodyMaterials)
    both.run(1.0, max_steps=1, progress=False)
    alone = []
    for material, initial in ((soft, first), (hard, second)):
        simulation = mf.Simulation(initial=initial, geometry=geometry, basis=basis, material=material,
                                   formulation=VariationalSolid(reference_update=None))
        simulation.run(1.0, max_steps=1, progress=False)
        assert simulation.state.time == pytest.approx(both.state.time, rel=1e-12)  # the same steps
        alone.append(simulation.state)
    count = alone[0].particle_count
    np.testing.assert_allclose(both.state.plastic_strain[:count], alone[0].plastic_strain, rtol=1e-9)
    np.testing.assert_allclose(both.state.deviatoric_stress[count:], alone[1].deviatoric_stress, rtol=1e-9,
                               atol=1e-9 * np.abs(alone[1].deviatoric_stress).max())
    assert alone[0].plastic_strain.max() > alone[1].plastic_strain.max()



def test_the_materials_of_a_part_held_in_runs_of_each_body_update_it_as_the_whole():
    """The part of the body one process of a parallel run holds has each body's particles in
    several runs (its own, then its halo): `BodyMaterials` hands each run to its body's
    material, and the update is the whole's, bit for bit. A body index past the materials is
    refused by name."""
    from meshfree.materials import Kinematics
    from meshfree.particles import ParticleState

    soft = mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=0.3e9)
    hard = mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=1.5e9)
    first = _block([0.0, 0.0], [2e-3, 2e-3], 0.0, material=soft)
    second = _block([0.0, 3e-3], [2e-3, 5e-3], 0.0, material=hard)
    both = mf.Simulation(bodies=[Body(name="soft", material=soft, initial=first),
                                 Body(name="hard", material=hard, initial=second)],
                         geometry=mf.geometry.Planar(dimension=2), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
                         formulation=VariationalSolid(reference_update=None))
    n = both.state.particle_count
    rng = np.random.default_rng(3)
    gradient = np.zeros((n, 3, 3))
    gradient[:, :2, :2] = rng.normal(0.0, 2e5, (n, 2, 2))
    divergence = np.trace(gradient, axis1=1, axis2=2).copy()

    def updated(order):
        state = ParticleState(arrays={name: np.array(values[order]) for name, values in both.state.arrays.items()},
                              dim=2)
        kinematics = Kinematics(velocity_gradient=gradient[order][:, :2, :2], full_velocity_gradient=gradient[order],
                                divergence=divergence[order], on_axis=np.zeros(n, dtype=bool))
        both.material.update(state, kinematics, 1e-7)
        return state

    whole = updated(np.arange(n))
    count = int((both.state.body == 0).sum())
    order = np.concatenate([np.arange(count, count + 5), np.arange(count), np.arange(count + 5, n)])  # 1, 0, 1
    runs = updated(order)
    assert whole.plastic_strain.max() > 0.0
    for name in ("deviatoric_stress", "pressure", "plastic_strain", "temperature"):
        assert np.array_equal(runs.arrays[name], whole.arrays[name][order]), name
    stray = ParticleState(arrays={name: np.array(values) for name, values in whole.arrays.items()}, dim=2)
    stray.body[:] = 2.0
    with pytest.raises(ValueError, match="BodyMaterials of 2 bodies .* was given particles of body 2"):
        both.material.update(stray, Kinematics(velocity_gradient=gradient[:, :2, :2], full_velocity_gradient=gradient,
                                               divergence=divergence, on_axis=np.zeros(n, dtype=bool)), 2e-8)

def test_a_formulation_that_would_join_bodies_is_refused():
    with pytest.raises(mf.ConfigurationError, match="does not keep bodies apart"):
        _two_blocks(formulation=mf.formulations.UpdatedLagrangian())


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([1, 2, 3]))
def test_the_hertz_contact_conserves_momentum_exactly(seed, dim):
    """Random positions of two interpenetrating clouds: the contact forces sum to zero (to
    round-off of their magnitude) along every axis, and their moment about the origin too."""
    rng = np.random.default_rng(seed)
    n = 60
    position = rng.uniform(0.0, 2e-3, (n, dim))
    body = (np.arange(n) >= n // 2).astype(float)
    radius = np.full(n, 0.3e-3)
    mass = rng.uniform(1e-6, 2e-6, n)
    state = mf.particles.ParticleState.allocate({"position", "mass", "density", "body", "contact_radius"},
                                               particle_count=n, dim=dim)
    state.fill({"position": position, "mass": mass, "density": 7830.0, "body": body, "contact_radius": radius})
    acceleration = np.zeros((n, dim))
    BodyContact(normal=Hertz(modulus=115e9)).add_acceleration(state, acceleration)
    force = mass[:, None] * acceleration
    scale = np.abs(force).sum()
    assert scale > 0.0
    assert np.all(np.abs(force.sum(axis=0)) < 1e-12 * scale)
    if dim == 3:
        moment = np.cross(position, force).sum(axis=0)
        assert np.all(np.abs(moment) < 1e-12 * scale * 2e-3)


def _bodies_cloud(rng, dim, bodies, per_body, gap):
    """(body, position, radius, mass): ``bodies`` random clouds of ``per_body`` particles in
    a 1 mm box each, each shifted by 1 mm + ``gap`` along the first axis from the last."""
    body = np.repeat(np.arange(bodies), per_body).astype(float)
    position = rng.uniform(0.0, 1e-3, (body.size, dim))
    position[:, 0] += body * (1e-3 + gap)
    return body, position, rng.uniform(0.1e-3, 0.3e-3, body.size), rng.uniform(1e-6, 2e-6, body.size)

@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([1, 2, 3]), bodies=st.integers(1, 3),
       gap=st.floats(-0.5e-3, 1.5e-3))
def test_the_contact_searched_near_other_bodies_finds_every_pair_a_whole_search_does(seed, dim, bodies, gap):
    """Clouds of 1-3 bodies, each shifted by ``gap`` along the first axis from the last (apart,
    just touching or interpenetrating): the contact, which searches only the particles near
    another body's box, gives the accelerations and energy of the Hertz law over a search of
    every particle, to round-off of the force (the pairs are summed in another order)."""
    from meshfree.contacts import _hertz
    from meshfree.neighbors import find_neighbors

    rng = np.random.default_rng(seed)
    body, position, radius, mass = _bodies_cloud(rng, dim, bodies, 30, gap)
    n = body.size
    state = mf.particles.ParticleState.allocate({"position", "mass", "density", "body", "contact_radius"},
                                               particle_count=n, dim=dim)
    state.fill({"position": position, "mass": mass, "density": 7830.0, "body": body, "contact_radius": radius})
    contact = BodyContact(normal=Hertz(modulus=115e9))
    acceleration = np.zeros((n, dim))
    contact.add_acceleration(state, acceleration)
    whole = find_neighbors(position, 2.0 * radius.max() * (1.0 + 1e-12))
    expected = np.zeros((n, dim))
    energy = _hertz(position, body, radius, mass, whole.offsets, whole.indices, 115e9, expected)
    scale = max(float(np.abs(mass[:, None] * expected).max()), 1e-300)
    assert np.abs(mass[:, None] * (acceleration - expected)).max() <= 1e-12 * scale
    assert contact.energy_terms(state)["body contact"] == pytest.approx(energy, rel=1e-12, abs=1e-300)
    assert (np.count_nonzero(expected) > 0) == (energy > 0.0)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([1, 2, 3]), bodies=st.integers(2, 3),
       processes=st.integers(1, 4), gap=st.floats(-0.5e-3, 0.5e-3))
def test_the_contact_between_bodies_on_parts_gives_the_whole_s_forces_bit_for_bit(seed, dim, bodies, processes, gap):
    """Clouds of 2-3 bodies, each shifted by ``gap`` from the last (apart, touching or
    interpenetrating), their particles dealt to 1-4 processes at random (`BodyContact.on_part`,
    threads as the processes): each process's own particles get the accelerations that the
    contact on the whole cloud gives them, bit for bit, added to the acceleration they had;
    the processes' energies add up to the whole's, to round-off. It cannot detect a fault of a
    real MPI run's communicator (tests/parallel/test_run.py runs the scenes so)."""
    from .parallel.threads import together

    rng = np.random.default_rng(seed)
    body, position, radius, mass = _bodies_cloud(rng, dim, bodies, 25, gap)
    n = body.size
    before = rng.normal(0.0, 1e3, (n, dim))  # the internal force's part, which the contact adds to
    fields = {"position", "mass", "density", "body", "contact_radius"}

    def state_of(particles):
        state = mf.particles.ParticleState.allocate(fields, particle_count=particles.size, dim=dim)
        state.fill({"position": position[particles], "mass": mass[particles], "density": 7830.0,
                    "body": body[particles], "contact_radius": radius[particles]})
        return state

    contact = BodyContact(normal=Hertz(modulus=115e9))
    whole = state_of(np.arange(n))
    expected = before.copy()
    contact.add_acceleration(whole, expected)
    owner = rng.integers(0, processes, n)

    def part(communicator):
        particles = np.flatnonzero(owner == communicator.rank)
        on_part, state = contact.on_part(communicator, particles), state_of(particles)
        acceleration = before[particles].copy()
        on_part.add_acceleration(state, acceleration)
        return particles, acceleration, on_part.energy_terms(state)["body contact"]

    results = together(processes, part)
    assert not [result for result in results if isinstance(result, Exception)], results
    got = np.full_like(expected, np.nan)
    for particles, acceleration, _ in results:
        got[particles] = acceleration
    assert np.array_equal(got, expected)
    energy = contact.energy_terms(whole)["body contact"]
    assert sum(result[2] for result in results) == pytest.approx(energy, rel=1e-12, abs=1e-300)
    assert (energy > 0.0) == (not np.array_equal(expected, before))

def test_the_hertz_force_is_the_gradient_of_its_potential():
    """Two particles of different bodies: the force equals minus the derivative of the
    energy term with respect to their distance (central difference, 1e-6 relative)."""
    contact = BodyContact(normal=Hertz(modulus=115e9))
    def state_at(distance):
        state = mf.particles.ParticleState.allocate({"position", "mass", "density", "body", "contact_radius"},
                                                   particle_count=2, dim=3)
        state.fill({"position": np.array([[0.0, 0.0, 0.0], [0.0, 0.0, distance]]), "mass": 1.0, "density": 7830.0,
                    "body": np.array([0.0, 1.0]), "contact_radius": 0.25e-3})
        return state
    distance, step = 0.4e-3, 1e-9
    state = state_at(distance)
    acceleration = np.zeros((2, 3))
    contact.add_acceleration(state, acceleration)
    derivative = (contact.energy_terms(state_at(distance + step))["body contact"]
                  - contact.energy_terms(state_at(distance - step))["body contact"]) / (2 * step)
    assert acceleration[1, 2] == pytest.approx(-derivative, rel=1e-6)
    assert acceleration[1, 2] > 0.0 and acceleration[0, 2] == -acceleration[1, 2]


@pytest.mark.parametrize("speed", [50.0, 200.0])
def test_two_blocks_meeting_head_on_do_not_interpenetrate_and_keep_their_momentum(speed):
    """Two 2-D blocks meet at +-``speed``: through the impact no particle of one passes the
    other's face layer, momentum stays zero to round-off, and the energy account (with the
    contact's stored energy) closes within 1 %. (The mirror symmetry of the two blocks is not
    kept to round-off: differences of the sums' order grow through the yield at the face's
    corners, to 0.6 % of a spacing at 200 m/s in 4 us.)"""
    simulation = _two_blocks(speed=speed)
    state = simulation.state
    upper = state.body == 0
    deepest, stored = [], []
    for _ in range(16):
        simulation.run(state.time + 0.25e-6, progress=False)
        deepest.append(state.position[upper, 1].min() - state.position[~upper, 1].max())
        stored.append(simulation.energy_account()["body contact"])
    assert max(stored) > 0.0  # they have met
    assert min(deepest) > 0.0  # the faces never cross
    momentum = (state.mass[:, None] * state.velocity).sum(axis=0)
    assert np.all(np.abs(momentum) < 1e-12 * (state.mass * np.abs(state.velocity[:, 1])).sum())
    assert abs(simulation.energy_account()["error"]) < 0.01


def test_every_body_is_in_one_vtk_series_named(tmp_path):
    """The series of a two-body scene holds every particle, with the body index and one array
    per body named after it."""
    import meshio

    from meshfree.output import VTKSeries

    simulation = _two_blocks()
    series = VTKSeries(tmp_path, every=1e-6)
    simulation.run(0.2e-6, progress=False, callbacks=[series])
    series.close(simulation)
    mesh = meshio.read(sorted(tmp_path.glob("*.vtu"))[-1])
    assert mesh.points.shape[0] == simulation.state.particle_count
    upper = mesh.point_data["body: upper"]
    assert upper.sum() == (simulation.state.body == 0).sum()
    np.testing.assert_array_equal(upper + mesh.point_data["body: lower"], 1.0)
    np.testing.assert_array_equal(mesh.point_data["body"], simulation.state.body)


def _gas_block(lower, upper, gas):
    points, volumes, _ = box_lattice(lower, upper, SPACING)
    return {"position": points, "velocity": np.zeros_like(points), "mass": 1.2 * volumes, "density": 1.2,
            "smoothing_length": 1.5 * SPACING, **gas.internal_fields, "specific_energy": 2e5}


def test_a_gas_body_shares_a_scene_with_a_solid_body():
    """A LagrangianGas body beside a Johnson-Cook body: the state carries both materials'
    internal fields, each zero on the other body's particles, and each body is updated by its
    own material (the gas's energy, the solid's stress). The solid's fields were once refused
    beside a gas's; a union that dropped a field, or filled it with another value, fails."""
    solid, gas = _material(), mf.materials.LagrangianGas(eos=mf.eos.IdealGasEOS(gamma=1.4))
    bodies = [Body(name="plate", material=solid, initial=_block([0.0, 0.0], [2e-3, 2e-3], 0.0)),
              Body(name="air", material=gas, initial=_gas_block([0.0, 2.5e-3], [2e-3, 4.5e-3], gas))]
    simulation = mf.Simulation(bodies=bodies, geometry=mf.geometry.Planar(dimension=2),
                               basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
                               formulation=VariationalSolid(reference_update=None),
                               boundaries=[BodyContact(normal=Hertz(modulus=1e7))])
    state = simulation.state
    plate, air = (slice(*bounds) for bounds in body_ranges(state.body))
    assert np.all(state.specific_energy[plate] == 0.0) and np.all(state.specific_energy[air] == 2e5)
    assert np.all(state.temperature[air] == 0.0) and np.all(state.temperature[plate] == solid.room_temperature)
    assert np.all(state.deviatoric_stress[air] == 0.0)
    np.testing.assert_allclose(state.pressure[air], 0.4 * 1.2 * 2e5, rtol=1e-14)
    simulation.run(1.0, max_steps=20, progress=False)
    # The gas's free surfaces expand: its energy falls, and its stress stays a pressure.
    assert np.all(state.deviatoric_stress[air] == 0.0) and state.specific_energy[air].min() < 2e5
    assert np.all(state.specific_energy[plate] == 0.0)


def test_a_gas_whose_energy_no_component_advances_is_refused_and_so_is_one_advanced_twice():
    """IdealGas under the variational solid (which leaves the energy to the material) would keep
    its initial energy; LagrangianGas under TotalLagrangian (which advances it) would have it
    advanced twice. Both are refused before the first step, naming the field."""
    gas = _gas_block([0.0], [2e-3], mf.materials.LagrangianGas())
    common = dict(geometry=mf.geometry.Planar(dimension=1), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()))
    ideal = {key: value for key, value in gas.items() if key != "deposited_heat"}
    with pytest.raises(mf.simulation.ConfigurationError, match="IdealGas \\(material\\) reads 'specific_energy', which "
                                                               "VariationalSolid does not advance"):
        mf.Simulation(initial=ideal, material=mf.materials.IdealGas(), formulation=VariationalSolid(), **common)
    with pytest.raises(mf.simulation.ConfigurationError, match="LagrangianGas \\(material\\) and TotalLagrangian "
                                                               "\\(formulation\\) both advance 'specific_energy'"):
        mf.Simulation(initial=gas, material=mf.materials.LagrangianGas(),
                      formulation=mf.formulations.TotalLagrangian(), **common)


@pytest.mark.parametrize("label", [-1.0, 0.5, np.nan])
def test_the_contact_between_bodies_refuses_body_indices_that_are_not_0_1_2(label):
    """The contact's bounding boxes are kept by body index: a state whose ``body`` holds
    anything but 0, 1, 2, ... is refused before the first step, naming the particle and its
    value."""
    state = mf.particles.ParticleState.allocate({"position", "mass", "density", "body", "contact_radius"},
                                               particle_count=3, dim=2)
    state.fill({"position": np.zeros((3, 2)), "mass": 1e-6, "density": 7830.0, "body": np.array([0.0, 1.0, label])})
    with pytest.raises(ValueError, match=f"particle 2 has body {label!r}"):
        BodyContact(normal=Hertz(modulus=115e9)).initialise(state, np.zeros(3, dtype=bool))
