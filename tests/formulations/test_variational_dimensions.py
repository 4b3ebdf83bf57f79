"""The variational solid in 1, 2 and 3 planar dimensions (the loops of
`meshfree.formulations._solid_loops`): its force is the transpose of its stress power and
conserves momentum in every dimension, its principal stretches are F's singular values, and
a quarter of a body with two planes of symmetry moves as the whole body does. (The
axisymmetric loops are tested in `test_variational.py`.)"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.dissipation import HourglassViscosity
from meshfree.formulations import VariationalSolid
from meshfree.formulations.variational import solid_loops
from meshfree.setups import box_lattice

SPACING = 0.5e-3
#: Boxes of about 100-400 particles per dimension.
BOXES = {1: [6e-3], 2: [4e-3, 5e-3], 3: [2e-3, 2.5e-3, 3e-3]}


def _elastic():
    return mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=1e12)


def _simulation(points, volumes, velocity, *, material=None, boundaries=(), hourglass=None, basis="msph",
                reference_update=None):
    material = material or _elastic()
    initial = {"position": points, "velocity": velocity, "mass": 7830.0 * volumes, "density": 7830.0,
               "smoothing_length": 1.5 * SPACING, **material.internal_fields}
    return mf.Simulation(
        initial=initial, geometry=mf.geometry.Planar(dimension=points.shape[1]),
        basis=mf.plugins.lookup("basis", basis)(kernel=mf.kernels.RevisedGaussian()), material=material,
        formulation=VariationalSolid(hourglass=hourglass, reference_update=reference_update),
        boundaries=list(boundaries),
    )


def _box(dim, seed, hourglass=None, basis="msph"):
    points, volumes, _ = box_lattice(np.zeros(dim), BOXES[dim], SPACING)
    velocity = np.random.default_rng(seed).standard_normal(points.shape)
    return _simulation(points, volumes, velocity, hourglass=hourglass, basis=basis)


def _random_stress(state, rng, dim):
    stress = rng.standard_normal((state.particle_count, 3, 3)) * 1e8
    stress = 0.5 * (stress + np.swapaxes(stress, 1, 2))
    trace = np.trace(stress, axis1=1, axis2=2) / 3.0
    state.deviatoric_stress[...] = stress - trace[:, None, None] * np.eye(3)
    state.pressure[...] = rng.standard_normal(state.particle_count) * 1e8


def _acceleration(simulation):
    out = np.empty_like(simulation.state.velocity)
    simulation.workspace.acceleration(simulation.state, out)
    return out


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([1, 2, 3]), basis=st.sampled_from(["msph", "cspm"]))
def test_the_force_is_the_transpose_of_the_stress_power_in_every_dimension(seed, dim, basis):
    """For a deformed state, random velocities and random stresses, sum_k m_k a_k . v_k equals
    minus the stress power sum_i V0_i J_i sigma_i : L_i (to round-off), in 1, 2 and 3
    dimensions. A sign or index error in one term of the gather gives a relative mismatch of
    order 1."""
    simulation = _box(dim, seed, basis=basis)
    work, state = simulation.workspace, simulation.state
    rng = np.random.default_rng(seed + 1)
    state.position[...] += 0.05 * SPACING * rng.standard_normal(state.position.shape)
    state.velocity[...] = rng.standard_normal(state.velocity.shape)
    work.prepare(state)
    _random_stress(state, rng, dim)
    force_power = float((state.mass[:, None] * _acceleration(simulation) * state.velocity).sum())
    sigma = state.deviatoric_stress - state.pressure[:, None, None] * np.eye(3)
    stress_power = float((work.reference_volume * work.volume_ratio
                          * np.einsum("nab,nab->n", sigma, work.velocity_gradient)).sum())
    assert force_power == pytest.approx(-stress_power, rel=1e-9)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([1, 2, 3]))
def test_internal_and_hourglass_forces_conserve_momentum_in_every_dimension(seed, dim):
    """With random stresses and the hourglass viscosity on, the internal forces sum to zero
    along every coordinate (sum_k G_ik = 0)."""
    simulation = _box(dim, seed, hourglass=HourglassViscosity(coefficient=1.0))
    work, state = simulation.workspace, simulation.state
    rng = np.random.default_rng(seed)
    work.prepare(state)
    _random_stress(state, rng, dim)
    pressure = state.pressure.copy()
    work.update_material(state, 1e-9)  # the hourglass errors of this velocity field
    state.pressure[...] = pressure
    force = state.mass[:, None] * _acceleration(simulation)
    assert np.all(np.abs(force.sum(axis=0)) < 1e-12 * np.abs(force).sum())


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), dim=st.sampled_from([1, 2, 3]))
def test_the_hourglass_viscosity_dissipates_what_it_reports_and_ignores_linear_motion(seed, dim):
    simulation = _box(dim, seed, hourglass=HourglassViscosity(coefficient=1.0))
    work, state = simulation.workspace, simulation.state
    work.prepare(state)
    work.update_material(state, 1e-9)
    state.deviatoric_stress[...] = 0.0
    state.pressure[...] = 0.0
    work.viscous_pressure[...] = 0.0
    power = float((state.mass[:, None] * _acceleration(simulation) * state.velocity).sum())
    dissipated = float(work.hourglass_power.sum())
    assert dissipated > 0.0
    assert power == pytest.approx(-dissipated, rel=1e-9)
    gradient = np.random.default_rng(seed).standard_normal((dim, dim))
    state.velocity[...] = state.position @ gradient.T
    work.prepare(state)
    work.update_material(state, 1e-9)
    assert float(work.hourglass_power.sum()) < 1e-20 * dissipated + 1e-24


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_the_force_record_holds_its_fields_where_record_offsets_says(dim):
    """After a step's force, with the hourglass viscosity on, the record's ``scale`` column is
    each particle's c = V0 mu, its ``scaled_rate`` block c Fdot and its ``scaled_error`` c
    (Fdot X - v): the layout the loops write is the named one (the template computes its
    offsets inside each loop rather than from `record_offsets`)."""
    from meshfree.formulations._solid_loops import record_offsets, record_width

    simulation = _box(dim, 7, hourglass=HourglassViscosity(coefficient=1.0))
    simulation.run(1.0, max_steps=2, progress=False)
    work, state = simulation.workspace, simulation.state
    _acceleration(simulation)
    record, at = work.owner_record, record_offsets(dim)
    assert record.shape[1] == record_width(dim)
    c = work.hourglass_scale
    assert np.all(c > 0.0)
    np.testing.assert_array_equal(record[:, at["scale"]], c)
    rate = record[:, at["scaled_rate"]:at["scaled_rate"] + dim * dim].reshape(-1, dim, dim)
    np.testing.assert_allclose(rate, c[:, None, None] * work.deformation_rate, rtol=1e-14, atol=0.0)
    error = record[:, at["scaled_error"]:at["scaled_error"] + dim]
    expected = c[:, None] * (np.einsum("nab,nb->na", work.deformation_rate, work.reference_position)
                             - state.velocity)
    np.testing.assert_allclose(error, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


@settings(max_examples=100, deadline=None)
@given(entries=st.lists(st.floats(-2.0, 2.0), min_size=9, max_size=9),
       geometry=st.sampled_from([(2, False), (2, True), (3, False)]))
def test_principal_stretches_are_the_extreme_singular_values_of_f(entries, geometry):
    """In 2-D (planar and axisymmetric loops) and 3-D, against numpy's SVD, for F = I + a
    random matrix, det F away from 0."""
    dim, axisymmetric = geometry
    F = np.eye(dim) + np.reshape(entries[:dim * dim], (dim, dim))
    if abs(np.linalg.det(F)) < 1e-3:
        return
    smallest, largest = solid_loops(dim, axisymmetric).principal_stretches(F.ravel(), 0)
    singular = np.linalg.svd(F, compute_uv=False)
    # The trigonometric solution loses half the digits at a repeated eigenvalue (arccos near
    # +-1): 1e-9 measured, ample for the time step and the update threshold it sets.
    assert smallest == pytest.approx(singular.min(), rel=1e-6, abs=1e-9)
    assert largest == pytest.approx(singular.max(), rel=1e-7)


def _offset_block(half_width, height, spacing):
    """A lattice of particles at (i + 1/2) spacing from X = 0 and Y = 0 (none on those planes,
    so the mirror images of its quarter X, Y > 0 are exactly the rest), Z from 0 (the face on
    the anvil)."""
    across = np.arange(-half_width + 0.5 * spacing, half_width, spacing)
    up = np.arange(0.0, height + 0.5 * spacing, spacing)
    points = np.stack(np.meshgrid(across, across, up, indexing="ij"), axis=-1).reshape(-1, 3)
    low, high = mf.geometry.tributary_widths(points[:, 2], spacing, 0.0, height)
    return points, spacing**2 * (high - low)


def test_a_quarter_with_two_planes_of_symmetry_moves_as_the_whole_body():
    """A plastic 3-D block strikes a mirrored rigid anvil at 200 m/s. The quarter X, Y > 0
    with `SymmetryPlane` boundaries at X = 0 and Y = 0 (three mirror planes, eight parts of
    pairs) against the whole block on the anvil alone (one plane): after 0.6 us the quarter's
    particles are where the whole block's are to 1e-9 of the displacement (the sums are ordered
    differently, so not to the bit). A wrong sign of an image's velocity or shift moves them
    by a fraction of a spacing."""
    material = mf.materials.JohnsonCook.low_strength_4340_steel()
    points, volumes = _offset_block(1.5e-3, 3e-3, SPACING)
    velocity = np.zeros_like(points)
    velocity[:, 2] = -200.0
    velocity[:, 0] = 20.0 * np.abs(points[:, 1]) / 1.5e-3 * np.sign(points[:, 0])  # even in Y, odd in X: mirror-symmetric
    anvil = mf.boundaries.RigidAnvil(axis=2, position=0.0, mirror=True)
    whole = _simulation(points, volumes, velocity, material=material, boundaries=[anvil],
                        hourglass=HourglassViscosity(), reference_update=0.8)
    quarter_of = (points[:, 0] > 0.0) & (points[:, 1] > 0.0)
    planes = [mf.boundaries.SymmetryPlane(axis=0), mf.boundaries.SymmetryPlane(axis=1)]
    quarter = _simulation(points[quarter_of], volumes[quarter_of], velocity[quarter_of], material=material,
                          boundaries=[*planes, anvil], hourglass=HourglassViscosity(), reference_update=0.8)
    assert quarter.workspace.row_bounds.shape[1] == 9  # eight parts
    whole.run(0.6e-6, progress=False)
    quarter.run(0.6e-6, progress=False)
    assert quarter.state.step == whole.state.step
    displacement = np.abs(whole.state.position[quarter_of] - points[quarter_of]).max()
    assert displacement > 0.1 * SPACING
    difference = np.abs(quarter.state.position - whole.state.position[quarter_of]).max()
    assert difference < 1e-9 * displacement
    plastic = whole.state.plastic_strain[quarter_of]
    assert plastic.max() > 0.0
    assert np.abs(quarter.state.plastic_strain - plastic).max() < 1e-7 * plastic.max()


def test_a_symmetry_plane_holds_the_particles_on_it_and_refuses_axisymmetric_geometry():
    points, volumes, _ = box_lattice([0.0, 0.0, 0.0], BOXES[3], SPACING)
    velocity = np.random.default_rng(0).standard_normal(points.shape)
    simulation = _simulation(points, volumes, velocity, boundaries=[mf.boundaries.SymmetryPlane(axis=0)])
    simulation.run(1.0, max_steps=3, progress=False)
    on_plane = points[:, 0] == 0.0
    assert np.all(simulation.state.velocity[on_plane, 0] == 0.0)
    assert np.all(simulation.state.position[on_plane, 0] == 0.0)
    assert np.any(simulation.state.velocity[on_plane, 1] != 0.0)
    message = mf.boundaries.SymmetryPlane(axis=0).check_geometry(mf.geometry.Axisymmetric())
    assert "symmetry_axis" in message
    assert "axis 2" in mf.boundaries.SymmetryPlane(axis=2).check_geometry(mf.geometry.Planar(dimension=2))


@pytest.mark.parametrize("dim, axisymmetric, expected", [(4, False, "1, 2 and 3 dimensions, got 4"),
                                                        (3, True, "2 coordinates .R, Z., got 3")])
def test_the_loops_refuse_a_geometry_they_do_not_have(dim, axisymmetric, expected):
    with pytest.raises(ValueError, match=expected):
        solid_loops(dim, axisymmetric)
