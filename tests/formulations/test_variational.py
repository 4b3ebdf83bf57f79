"""The variational solid formulation: its force is the transpose of its stress power, it
conserves momentum, its hourglass viscosity only dissipates, and the energy of an elastic
body is conserved to second order in the time step."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from attrs import frozen

import meshfree as mf
from meshfree.dissipation import HourglassViscosity
from meshfree.formulations import VariationalSolid
from meshfree.setups import box_lattice, rod_lattice


RATIO = 1.5


def _elastic():
    return mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=1e12)


def _scene(geometry="axisymmetric", hourglass=None, bulk=False, seed=0, speed=1.0, basis="msph", cfl=0.2, ratio=None):
    material = _elastic()
    if geometry == "axisymmetric":
        points, volumes, spacings = rod_lattice(2e-3, 6e-3, 7)
        boundaries = [mf.boundaries.SymmetryAxis(mirror=True)]
        geometry_object = mf.geometry.Axisymmetric()
    else:
        points, volumes, spacings = box_lattice([0.0, 0.0], [4e-3, 6e-3], 0.5e-3)
        boundaries = []
        geometry_object = mf.geometry.Planar(dimension=2)
    rng = np.random.default_rng(seed)
    velocity = speed * rng.standard_normal(points.shape)
    if geometry == "axisymmetric":
        velocity[points[:, 0] == 0.0, 0] = 0.0
    initial = {"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
               "smoothing_length": (RATIO if ratio is None else ratio) * spacings[0], **material.internal_fields}
    builder = mf.plugins.lookup("basis", basis)(kernel=mf.kernels.RevisedGaussian())
    return mf.Simulation(
        initial=initial, geometry=geometry_object, basis=builder, material=material,
        formulation=VariationalSolid(hourglass=hourglass, bulk_viscosity=mf.dissipation.BulkViscosity() if bulk else None),
        boundaries=boundaries, time_step=mf.timestepping.CourantTimeStep(number=cfl),
    )


def _acceleration(simulation):
    out = np.empty_like(simulation.state.velocity)
    simulation.workspace.acceleration(simulation.state, out)
    return out


def _internal_power(simulation):
    """sum_i V0_i P_i : Fdot_i, from the formulation's own kinematics (the stress power)."""
    work = simulation.workspace
    state = simulation.state
    full = work.velocity_gradient
    J = work.volume_ratio
    sigma = state.deviatoric_stress - state.pressure[:, None, None] * np.eye(3)
    volume = work.reference_volume * J
    return float((volume * np.einsum("nab,nab->n", sigma, full)).sum())


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), geometry=st.sampled_from(["axisymmetric", "planar"]),
       basis=st.sampled_from(["msph", "cspm"]))
def test_internal_force_is_the_negative_gradient_of_the_stress_power(seed, geometry, basis):
    """For a random deformed state and random stresses, the power of the internal forces,
    sum_k m_k a_k . v_k, equals minus the stress power sum_i V0 J sigma : L (to round-off):
    the force is the transpose of the kinematics, with either basis the formulation takes."""
    simulation = _scene(geometry, seed=seed, basis=basis)
    state = simulation.state
    rng = np.random.default_rng(seed + 1)
    state.position[...] += 2e-5 * rng.standard_normal(state.position.shape) * (state.position[:, :1] > 0)
    state.velocity[...] = rng.standard_normal(state.velocity.shape)
    state.velocity[simulation.workspace.on_axis, 0] = 0.0
    simulation.workspace.prepare(state)
    stress = rng.standard_normal((state.particle_count, 3, 3)) * 1e8
    stress[:, :2, 2] = stress[:, 2, :2] = 0.0
    stress = 0.5 * (stress + np.swapaxes(stress, 1, 2))
    trace = np.trace(stress, axis1=1, axis2=2) / 3.0
    state.deviatoric_stress[...] = stress - trace[:, None, None] * np.eye(3)
    state.pressure[...] = rng.standard_normal(state.particle_count) * 1e8
    acceleration = _acceleration(simulation)
    force_power = float((state.mass[:, None] * acceleration * state.velocity).sum())
    stress_power = _internal_power(simulation)
    assert force_power == pytest.approx(-stress_power, rel=1e-9, abs=1e-9 * abs(stress_power))


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), geometry=st.sampled_from(["axisymmetric", "planar"]))
def test_internal_forces_conserve_momentum(seed, geometry):
    """The internal forces sum to zero along Z (and along x in planar geometry)."""
    simulation = _scene(geometry, seed=seed, hourglass=HourglassViscosity(coefficient=1.0))
    state = simulation.state
    rng = np.random.default_rng(seed)
    state.deviatoric_stress[:, :2, :2] = rng.standard_normal((state.particle_count, 2, 2)) * 1e8
    state.deviatoric_stress[:, 0, 1] = state.deviatoric_stress[:, 1, 0]
    simulation.workspace.update_material(state, 1e-9)  # the hourglass errors of this velocity field
    force = state.mass[:, None] * _acceleration(simulation)
    scale = float(np.abs(force).sum())
    assert abs(force[:, 1].sum()) < 1e-12 * scale
    if geometry == "planar":
        assert abs(force[:, 0].sum()) < 1e-12 * scale


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), geometry=st.sampled_from(["axisymmetric", "planar"]))
def test_hourglass_viscosity_only_dissipates_and_ignores_linear_motion(seed, geometry):
    """The hourglass force removes exactly the power it reports (2 D >= 0), and none for a
    velocity field linear in the coordinates."""
    simulation = _scene(geometry, seed=seed, hourglass=HourglassViscosity(coefficient=1.0))
    state = simulation.state
    work = simulation.workspace
    state.deviatoric_stress[...] = 0.0
    state.pressure[...] = 0.0
    rng = np.random.default_rng(seed)
    simulation.workspace.prepare(state)
    simulation.workspace.update_material(state, 1e-9)
    state.deviatoric_stress[...] = 0.0
    state.pressure[...] = 0.0
    work.viscous_pressure[...] = 0.0
    acceleration = _acceleration(simulation)
    power = float((state.mass[:, None] * acceleration * state.velocity).sum())
    dissipated = float(work.hourglass_power.sum())
    assert dissipated > 0.0
    assert power == pytest.approx(-dissipated, rel=1e-9)
    # A linear field (on an axisymmetric body U_R is odd and U_Z even in R: U_R = a R, U_Z = b Z).
    gradient = rng.standard_normal((2, 2))
    if geometry == "axisymmetric":
        gradient[0, 1] = gradient[1, 0] = 0.0
    state.velocity[...] = state.position @ gradient.T
    simulation.workspace.prepare(state)
    simulation.workspace.update_material(state, 1e-9)
    assert float(work.hourglass_power.sum()) < 1e-20 * dissipated + 1e-24


def _energy_error(cfl):
    simulation = _scene("axisymmetric", seed=3, speed=1.0, cfl=cfl)
    simulation.run(2e-6, progress=False)
    return abs(simulation.energy_account()["error"])


def test_elastic_energy_error_is_second_order_in_the_time_step():
    """A random velocity field in an elastic rod, no dissipation: kinetic + elastic energy is
    conserved up to the central-difference error, which falls as dt**2 (measured order about
    2; asserted above 1.7)."""
    coarse, fine = _energy_error(0.2), _energy_error(0.1)
    order = np.log2(coarse / fine)
    assert coarse < 1e-2
    assert order > 1.7


def test_configuration_rejects_unsupported_geometry():
    material = _elastic()
    points = np.linspace(0.0, 1e-3, 10)[:, None]
    initial = {"position": points, "velocity": np.zeros((10, 1)), "mass": 1.0, "density": 7830.0,
               "smoothing_length": 1.5e-4, **material.internal_fields}
    with pytest.raises(mf.ConfigurationError, match="axisymmetric geometry, not SphericalRadial in 1-D"):
        mf.Simulation(initial=initial, geometry=mf.geometry.SphericalRadial(),
                      basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()), material=material,
                      formulation=VariationalSolid())


def test_configuration_refuses_a_smoother():
    material = _elastic()
    points, volumes, spacings = rod_lattice(2e-3, 6e-3, 5)
    initial = {"position": points, "velocity": np.zeros_like(points), "mass": 7830.0 * volumes, "density": 7830.0,
               "smoothing_length": RATIO * spacings[0], **material.internal_fields}
    with pytest.raises(mf.ConfigurationError) as error:
        mf.Simulation(initial=initial, geometry=mf.geometry.Axisymmetric(), basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()),
                      material=material, formulation=VariationalSolid(),
                      smoother=mf.smoothers.ConservativeSmoothing(coefficient=0.3))
    assert "ConservativeSmoothing (smoother): VariationalSolid is stabilised by its hourglass" in str(error.value)


def test_a_run_gives_the_same_numbers_on_one_thread_and_on_two():
    """No loop of the step adds into shared memory or reduces floats in a thread-dependent
    order, so the state after 200 steps is bitwise the same with one thread and with two."""
    import numba

    from meshfree.problems import taylor

    threads = min(2, numba.config.NUMBA_NUM_THREADS)
    if threads < 2:
        pytest.skip("needs two numba threads")
    states = []
    previous = numba.get_num_threads()
    try:
        for count in (1, threads):
            numba.set_num_threads(count)
            simulation = taylor.build(radial_particles=6)
            simulation.run(1.0, max_steps=200, progress=False)
            states.append(simulation.state.storage.copy())
    finally:
        numba.set_num_threads(previous)
    np.testing.assert_array_equal(states[0], states[1])


@pytest.mark.parametrize("geometry", ["axisymmetric", "planar"])
def test_a_basis_that_does_not_reproduce_linear_fields_is_refused(geometry):
    # SPH's kernel sums are cut off at the surfaces, so F(X) != I on the reference positions.
    from meshfree.formulations import ReferenceNotAtRest

    with pytest.raises(ReferenceNotAtRest, match=r"SPH cannot drive VariationalSolid: .*not the identity"):
        _scene(geometry, basis="sph")
    for basis in ("msph", "cspm"):
        simulation = _scene(geometry, basis=basis)
        identity = np.broadcast_to(np.eye(2), simulation.workspace.deformation_gradient.shape)
        assert np.abs(simulation.workspace.deformation_gradient - identity).max() < 1e-10


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), geometry=st.sampled_from(["axisymmetric", "planar"]),
       steps=st.integers(1, 30))
def test_deformation_gradient_advanced_by_its_rate_is_the_sum_over_the_positions(seed, geometry, steps):
    """F advanced as F + dt Fdot (`SolidWorkspace.prepare`) over random drifts is the F summed
    over the drifted positions to round-off, and so are J and the smoothing length."""
    simulation = _scene(geometry, seed=seed, speed=50.0)
    state, work = simulation.state, simulation.workspace
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        state.velocity[...] = 50.0 * rng.standard_normal(state.velocity.shape)
        state.velocity[work.on_axis, 0] = 0.0
        dt = 1e-8 * rng.uniform(0.5, 1.5)
        state.position[...] += dt * state.velocity
        work.prepare(state, dt)
    advanced = work.deformation_gradient.copy()
    volume_ratio, smoothing_length = work.volume_ratio.copy(), state.smoothing_length.copy()
    work.prepare(state)  # summed over the positions
    assert np.abs(work.deformation_gradient - np.eye(2)).max() > 1e-4  # the body did deform
    assert np.allclose(advanced, work.deformation_gradient, rtol=0.0, atol=1e-12)
    assert np.allclose(volume_ratio, work.volume_ratio, rtol=1e-12)
    assert np.allclose(smoothing_length, state.smoothing_length, rtol=1e-12)


@frozen(kw_only=True)
class _MovesParticles(mf.boundaries.Boundary):
    """A boundary that says it writes positions (it moves none here)."""

    reads = frozenset({"position"})
    writes = frozenset({"position"})


def test_a_boundary_that_moves_particles_makes_the_workspace_sum_over_the_positions():
    """Where a boundary writes positions (other than a mirrored anvil's re-contacts, each of
    which rebuilds the reference), dt Fdot would miss the move: F is then summed over the
    positions at every step."""
    plain = _scene("planar", seed=1)
    assert not plain.workspace.positions_moved_by_boundaries
    names = ("position", "velocity", "mass", "density", "smoothing_length", *_elastic().internal_fields)
    simulation = mf.Simulation(
        initial={name: plain.state.arrays[name] for name in names}, geometry=plain.geometry, basis=plain.basis,
        material=plain.material, formulation=plain.formulation,
        boundaries=[_MovesParticles()], time_step=plain.time_step,
    )
    state, work = simulation.state, simulation.workspace
    assert work.positions_moved_by_boundaries
    state.position[:, 1] *= 1.01  # a move that no velocity made
    work.prepare(state, 1e-8)
    assert work.deformation_gradient[:, 1, 1] == pytest.approx(1.01, rel=1e-9)


@pytest.mark.parametrize("geometry", ["axisymmetric", "planar"])
def test_positions_moved_by_hand_between_two_runs_enter_the_deformation_gradient(geometry):
    """F is advanced by dt Fdot inside a run; a move made by hand between two runs made no
    velocity, so the next run sums F over the moved positions before its first step."""
    simulation = _scene(geometry, seed=2, speed=50.0)
    simulation.run(0.05e-6, progress=False)
    state, work = simulation.state, simulation.workspace
    before = work.deformation_gradient.copy()
    work.begin_run(state)  # nothing moved: F is left as it was, to the bit
    assert np.array_equal(work.deformation_gradient, before)
    assert np.abs(before - np.eye(2)).max() > 1e-6  # the body has deformed
    state.position[...] *= 1.001  # a uniform stretch by hand: F becomes 1.001 F
    work.begin_run(state)
    assert np.allclose(work.deformation_gradient, 1.001 * before, rtol=0.0, atol=1e-12)

    # Simulation.run does it: one more step after the move is the step taken after summing F
    # by hand (`prepare` with dt=None, the documented way).
    reference = _scene(geometry, seed=2, speed=50.0)
    reference.run(0.05e-6, progress=False)
    reference.state.position[...] *= 1.001
    reference.workspace.prepare(reference.state)
    moved = _scene(geometry, seed=2, speed=50.0)
    moved.run(0.05e-6, progress=False)
    moved.state.position[...] *= 1.001
    for run in (reference, moved):
        run.run(1.0, progress=False, max_steps=1)
    for name in ("position", "velocity", "deviatoric_stress", "density"):
        assert np.array_equal(moved.state.arrays[name], reference.state.arrays[name]), name


# ---------------------------------------------------------------------- reference updates
def _stressed(simulation, seed=0):
    """Random in-plane deviatoric stresses on a scene's state."""
    state = simulation.state
    rng = np.random.default_rng(seed)
    block = rng.standard_normal((state.particle_count, 2, 2)) * 1e8
    state.deviatoric_stress[:, :2, :2] = 0.5 * (block + np.swapaxes(block, 1, 2))
    state.deviatoric_stress[:, 2, 2] = -state.deviatoric_stress[:, 0, 0] - state.deviatoric_stress[:, 1, 1]


@pytest.mark.parametrize("geometry, motion", [("planar", "rotation"), ("planar", "stretch"), ("axisymmetric", "stretch")])
def test_an_update_leaves_a_rotated_or_uniformly_stretched_body_as_it_was(geometry, motion):
    """A body moved rigidly or stretched uniformly from its reference: making the current
    configuration the reference leaves its stress, its energy, its density and smoothing
    length and the force on every particle as they were, to round-off (the basis of the
    moved cloud is the moved basis). h = 1.6 spacings, so that no pair sits on the edge of a
    support, where round-off would decide whether it is a pair."""
    simulation = _scene(geometry, bulk=True, seed=4, ratio=1.6)
    state, work = simulation.state, simulation.workspace
    if motion == "rotation":
        angle = 0.7
        rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        state.position[...] = state.position @ rotation.T
    else:
        state.position[...] *= 1.2
    _stressed(simulation)
    work.prepare(state)
    simulation.material.update(state, None, 0.0)
    before = {name: state.arrays[name].copy() for name in ("deviatoric_stress", "pressure", "density", "smoothing_length")}
    energy = simulation.energy_account()
    force = _acceleration(simulation)
    state.acceleration[...] = force
    work.update_reference(state)
    for name, values in before.items():
        np.testing.assert_allclose(state.arrays[name], values, rtol=1e-12, atol=0.0, err_msg=name)
    np.testing.assert_array_equal(work.deformation_gradient, np.broadcast_to(np.eye(2), work.deformation_gradient.shape))
    after = simulation.energy_account()
    for name in ("kinetic", "elastic", "total"):
        assert after[name] == pytest.approx(energy[name], rel=1e-12), name
    scale = np.abs(force).max()
    np.testing.assert_allclose(state.acceleration, force, rtol=0.0, atol=1e-11 * scale)
    total, hoop = work.total_deformation()
    expected = rotation if motion == "rotation" else 1.2 * np.eye(2)
    np.testing.assert_allclose(total, np.broadcast_to(expected, total.shape), atol=1e-12)


def _rod(**options):
    from meshfree.problems import taylor

    return taylor.build(radial_particles=5, **options)


def test_an_update_keeps_the_material_state_and_the_deformation_so_far():
    """Across an update the stress, plastic strain, plastic work, temperature and density are
    the same arrays to the bit (the material's state is not the reference's), F restarts
    from I, and the deformation from time 0 is carried over (F since the reference times the
    deformation before it)."""
    simulation = _rod(reference_update=None)
    simulation.run(8e-6, progress=False)
    state, work = simulation.state, simulation.workspace
    kept = ("deviatoric_stress", "plastic_strain", "plastic_work", "temperature", "density", "velocity", "position")
    before = {name: state.arrays[name].copy() for name in kept}
    total, hoop = work.total_deformation()
    assert np.abs(total - np.eye(2)).max() > 0.3  # the face has deformed
    work.update_reference(state)
    for name in kept:
        np.testing.assert_array_equal(state.arrays[name], before[name], err_msg=name)
    np.testing.assert_array_equal(work.reference_position, state.position)
    now, hoop_now = work.total_deformation()
    np.testing.assert_allclose(now, total, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(hoop_now, hoop, rtol=1e-9)


def test_momentum_is_exact_across_reference_updates():
    """A rod on a penalty anvil (whose force is its springs'), its reference updated every few
    steps: the axial momentum changes by the anvil's impulse to round-off, so every new basis
    still sums to zero over each row and the force of each update enters the next kick."""
    from meshfree.problems.taylor.analysis import AnvilImpulse

    simulation = _rod(reference_update=0.97)
    penalty = mf.Simulation(
        initial=dict(simulation.initial), geometry=simulation.geometry, basis=simulation.basis,
        material=simulation.material, formulation=simulation.formulation,
        boundaries=[mf.boundaries.SymmetryAxis(mirror=True), mf.boundaries.PenaltyAnvil(axis=1, position=0.0)],
        time_step=simulation.time_step)
    impulse = AnvilImpulse(penalty)
    penalty.run(6e-6, progress=False, callbacks=[impulse])
    assert len(penalty.workspace.reference_updates) > 10
    report = impulse.report(penalty)
    assert abs(report["relative_mismatch"]) < 1e-12
    assert report["anvil_impulse_kg_m_s"] > 0.1 * abs(report["initial_kg_m_s"])


def test_updates_keep_every_stretch_since_the_reference_within_the_threshold():
    """After every step the principal stretches of F since the reference lie within the
    threshold (an update has made the configuration the reference where they did not); and
    the rod ends as the rod without updates does, to within its discretisation (0.3 % in
    length and 0.5 % in the radius of the deformed end at 5 radial particles; measured
    0.001 % and 0.14 % on the default anvil, with friction)."""
    threshold = 0.8
    simulation = _rod(reference_update=threshold)
    smallest = []
    simulation.run(30e-6, progress=False, callbacks=[lambda s: smallest.append(s.workspace.least_stretch)])
    assert len(simulation.workspace.reference_updates) > 0
    assert min(smallest) >= threshold
    plain = _rod(reference_update=None)
    plain.run(30e-6, progress=False)
    lengths = [np.ptp(run.state.position[:, 1]) for run in (simulation, plain)]
    ends = [run.state.position[:, 0].max() for run in (simulation, plain)]
    assert lengths[0] == pytest.approx(lengths[1], rel=3e-3)
    assert ends[0] == pytest.approx(ends[1], rel=5e-3)
    assert simulation.state.step < plain.state.step


@pytest.mark.parametrize("at", [2.1e-6, 10e-6])
def test_a_restart_across_reference_updates_ends_bitwise_as_the_uninterrupted_run(tmp_path, at):
    """The checkpoint keeps the reference configuration, the deformation before it, the
    contact its images were built with, a change of contact still waiting for its rebuild
    (at 2.1 us on this rod, the face lifting off) and the accounts: a restart after updates
    continues exactly as the run left alone."""
    from meshfree import checkpoints
    from meshfree.problems import taylor

    simulation = taylor.build(radial_particles=6)
    simulation.run(at, progress=False)
    work = simulation.workspace
    assert len(work.reference_updates) > 0
    if at == 2.1e-6:
        assert work.contact_pending_since is not None
    path = simulation.checkpoint(tmp_path)
    simulation.run(15e-6, progress=False)
    restored = taylor.build(radial_particles=6)
    restored.restore(checkpoints.read(path))
    restored.run(15e-6, progress=False)
    np.testing.assert_array_equal(restored.state.storage, simulation.state.storage)
    assert restored.workspace.reference_updates == simulation.workspace.reference_updates
    assert restored.energy_account() == simulation.energy_account()


def test_a_mirrored_anvil_is_the_plane_of_symmetry_of_a_collision():
    """A block striking a rigid, smooth anvil held by mirror images moves, while in contact, as
    the upper half of the block striking its mirror image (the particles two rows and more
    above the face agree within 5 % of a spacing after 1 us, against a displacement of 0.4
    spacings; a wrong sign of an image's velocity gives several spacings)."""
    material = mf.materials.JohnsonCook.low_strength_4340_steel()
    spacing = 0.5e-3
    points, volumes, _ = box_lattice([0.0, 0.0], [6e-3, 12e-3], spacing)
    velocity = np.zeros_like(points)
    velocity[:, 1] = -200.0

    def scene(points, volumes, velocity, boundaries):
        initial = {"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
                   "smoothing_length": 1.5 * spacing, **material.internal_fields}
        return mf.Simulation(initial=initial, geometry=mf.geometry.Planar(dimension=2),
                             basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()), material=material,
                             formulation=VariationalSolid(reference_update=None), boundaries=boundaries)

    anvil = scene(points, volumes, velocity, [mf.boundaries.RigidAnvil(axis=1, position=0.0, mirror=True)])
    above = points[:, 1] > 0.0
    doubled_points = np.vstack([points, points[above] * [1.0, -1.0]])
    doubled_velocity = np.vstack([velocity, -velocity[above]])
    doubled_velocity[np.flatnonzero(~above), 1] = 0.0
    doubled_volumes = np.concatenate([volumes, volumes[above]])
    doubled_volumes[np.flatnonzero(~above)] *= 2.0  # the face row is whole in the doubled block
    doubled = scene(doubled_points, doubled_volumes, doubled_velocity, [])
    anvil.run(1e-6, progress=False)
    doubled.run(1e-6, progress=False)
    assert anvil.workspace.reference_updates == []  # still all in contact
    rows = points[:, 1] > 1.5 * spacing
    difference = np.abs(anvil.state.position[rows] - doubled.state.position[: len(points)][rows]).max()
    moved = np.abs(anvil.state.position[rows] - points[rows]).max()
    assert difference < 0.05 * spacing
    assert moved > 0.3 * spacing


def test_the_solid_refuses_a_rigid_anvil_without_mirror_images():
    """RigidAnvil's shear-free condition is a stress adjustment that the variational solid
    never calls; without mirror images it would be dropped in silence."""
    simulation = _rod()
    with pytest.raises(mf.ConfigurationError, match=r"boundary 1 \(RigidAnvil\) needs adjust_stress, which "
                                                   r"VariationalSolid does not call.*give it mirror=True"):
        mf.Simulation(initial=dict(simulation.initial), geometry=simulation.geometry, basis=simulation.basis,
                      material=simulation.material, formulation=simulation.formulation,
                      boundaries=[mf.boundaries.SymmetryAxis(mirror=True), mf.boundaries.RigidAnvil()])


def test_the_solid_refuses_a_traction_free_boundary_it_would_not_apply():
    """TractionFree acts through adjust_stress alone, which the variational solid does not
    call (its surfaces are traction free by construction): the scene is refused, naming it."""
    simulation = _rod()
    with pytest.raises(mf.ConfigurationError, match=r"boundary 2 \(TractionFree\) needs adjust_stress.*remove it"):
        mf.Simulation(initial=dict(simulation.initial), geometry=simulation.geometry, basis=simulation.basis,
                      material=simulation.material, formulation=simulation.formulation,
                      boundaries=[*simulation.boundaries, mf.boundaries.TractionFree()])


@frozen(kw_only=True)
class _ZeroStressBoundary(mf.boundaries.Boundary):
    """A user's boundary with a hook of its own class: what it overrides is what it needs."""

    reads = writes = frozenset()

    def adjust_stress(self, state, stress, derivatives, on_axis):
        stress[...] = 0.0


def test_every_formulation_declares_the_hooks_it_calls_and_refuses_the_others():
    """The refusal follows the declaration: a boundary needing only hooks a formulation calls
    passes, one needing a hook it does not call is named with that hook."""
    from meshfree.boundaries import BOUNDARY_HOOKS

    solid, collocation = VariationalSolid(), mf.formulations.UpdatedLagrangian()
    for formulation in (solid, collocation):
        assert formulation.calls_hooks <= set(BOUNDARY_HOOKS)
    user = _ZeroStressBoundary()
    assert user.needs_hooks == {"adjust_stress"}
    assert collocation.hook_problems([user]) == []
    (problem,) = solid.hook_problems([user])
    assert "boundary 0 (_ZeroStressBoundary) needs adjust_stress" in problem
    mirrored = mf.boundaries.RigidAnvil(mirror=True, friction=0.3)
    assert solid.hook_problems([mirrored]) == []
    assert "mirror_plane" in collocation.hook_problems([mirrored])[0]


@pytest.mark.parametrize("value", [0.0, 1.0, 1.5, -0.2, "often"])
def test_the_update_threshold_is_a_stretch_ratio(value):
    with pytest.raises(ValueError, match=r"reference_update is the principal stretch \(a ratio in \(0, 1\)\)"):
        VariationalSolid(reference_update=value)
