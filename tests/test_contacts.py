"""Contacts (`meshfree.contacts`): a penalty plane of any orientation, with Coulomb friction.
Checks: the axis-aligned plane is `PenaltyAnvil` to the bit; a rotated plane and body give the
rotated answer; friction brakes a sliding block, its heat closes the energy account, and its
impulse is the momentum the block lost along the plane; a contact that a formulation or a
geometry cannot take is refused, naming it. Cannot detect: an error common to the penalty
law of both contacts (the spring constant's scaling is `PenaltyAnvil`'s, checked there)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import meshfree as mf
from meshfree.contacts import Contact, Coulomb, Penalty, Plane
from meshfree.formulations import VariationalSolid
from meshfree.setups import box_lattice


def _block(boundary, *, angle=0.0, velocity=(0.0, -50.0), steps=120, ratio=1.5):
    """A 2 x 2 mm elastic steel block just above the plane y = 0 (rotated by ``angle`` about
    the origin with its velocity and the plane), h = ``ratio`` spacings, run for ``steps``
    steps."""
    points, volumes, spacings = box_lattice([-1e-3, 0.0], [1e-3, 2e-3], 0.25e-3)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    material = mf.materials.JohnsonCook.low_strength_4340_steel(yield_stress=1e12)
    initial = {"position": points @ rotation.T, "velocity": np.tile(rotation @ np.asarray(velocity), (len(points), 1)),
               "mass": 7830.0 * volumes, "density": 7830.0, "smoothing_length": ratio * spacings[0],
               **material.internal_fields}
    simulation = mf.Simulation(
        initial=initial, geometry=mf.geometry.Planar(dimension=2),
        basis=mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian()), material=material,
        formulation=VariationalSolid(hourglass=mf.dissipation.HourglassViscosity(coefficient=0.1),
                                     bulk_viscosity=mf.dissipation.BulkViscosity()),
        boundaries=[boundary], time_step=mf.timestepping.CourantTimeStep(number=0.2))
    # Fixed steps, so that a rotated run takes exactly the steps of the other.
    simulation.run(1.0, max_steps=steps, progress=False)
    return simulation, rotation


def _plane(angle):
    return Plane(normal=(-np.sin(angle), np.cos(angle)), point=(0.0, 0.0))


def test_the_axis_aligned_plane_is_the_penalty_anvil_to_the_bit():
    contact, _ = _block(Contact(surface=_plane(0.0), normal=Penalty(stiffness=4.0)))
    anvil, _ = _block(mf.boundaries.PenaltyAnvil(axis=1, position=0.0, stiffness=4.0))
    assert contact.state.velocity[:, 1].mean() > -45.0  # it has struck: the plane has slowed it
    for name in ("position", "velocity", "density", "deviatoric_stress"):
        np.testing.assert_array_equal(contact.state.arrays[name], anvil.state.arrays[name], err_msg=name)
    assert contact.energy_account()["contact"] == anvil.energy_account()["contact"]


@settings(max_examples=4, deadline=None)
@given(angle=st.floats(0.1, 1.2))
def test_a_rotated_plane_gives_the_rotated_answer(angle):
    """Body, velocity and plane rotated together: positions and velocities are the rotated
    ones of the axis-aligned run, to round-off, and the energy account is the same. h = 1.4
    spacings puts no lattice pair at the edge of the revised Gauss kernel's support (2 h),
    where its derivative jumps: at h = 1.5 the pairs 3 spacings apart sit on the edge, and the
    rotated coordinates' last bits decide whether they count (measured: 6e-5 of the block's
    size after 80 steps, with or without a contact; an exact quarter turn gives 7e-16)."""
    straight, _ = _block(Contact(surface=_plane(0.0)), steps=80, ratio=1.4)
    turned, rotation = _block(Contact(surface=_plane(angle)), angle=angle, steps=80, ratio=1.4)
    assert straight.energy_account()["contact"] > 0.0 or straight.state.velocity[:, 1].mean() > -45.0
    scale = np.abs(straight.state.position).max()
    assert np.abs(turned.state.position - straight.state.position @ rotation.T).max() < 1e-11 * scale
    speed = np.abs(straight.state.velocity).max()
    assert np.abs(turned.state.velocity - straight.state.velocity @ rotation.T).max() < 1e-8 * speed
    for name, value in straight.energy_account().items():
        assert turned.energy_account()[name] == pytest.approx(value, rel=1e-8, abs=1e-12), name


@pytest.mark.parametrize("boundary", [Contact(surface=_plane(0.4)), mf.boundaries.PenaltyAnvil(axis=1, position=0.0)],
                         ids=["tilted plane", "penalty anvil"])
def test_the_net_force_a_contact_reports_is_the_force_it_applied(boundary):
    """``add_acceleration`` returns the net force of its springs, which the workspace keeps
    as ``boundary_force`` (what `AnvilImpulse` reads): it is sum m_i times the acceleration
    the contact added, component by component, both at the last step and on a fresh array.
    Cannot detect: a spring law wrong in both (checked against the rotated answer above)."""
    angle = 0.4 if isinstance(boundary, Contact) else 0.0
    simulation, _ = _block(boundary, angle=angle, steps=60)
    state = simulation.state
    added = np.zeros_like(state.velocity)
    force = boundary.add_acceleration(state, added)
    applied = state.mass @ added
    assert np.abs(applied).max() > 0.0  # the block is on the plane
    np.testing.assert_allclose(force, applied, rtol=1e-12, atol=1e-12 * np.abs(applied).max())
    np.testing.assert_allclose(simulation.workspace.boundary_force, applied, rtol=1e-12,
                               atol=1e-12 * np.abs(applied).max())


def _momentum_along_the_plane(simulation) -> float:
    return float(np.dot(simulation.state.mass, simulation.state.velocity[:, 0]))


def test_friction_brakes_a_sliding_block_and_its_heat_closes_the_account():
    """A block striking the plane obliquely (40 m/s along it, 50 m/s into it): with
    friction it leaves slower along the plane than without, by the impulse the contact
    reports, and the heat it makes is booked, so the energy account still closes."""
    smooth, _ = _block(Contact(surface=_plane(0.0)), velocity=(40.0, -50.0), steps=200)
    rough, _ = _block(Contact(surface=_plane(0.0), tangential=Coulomb(coefficient=0.3)), velocity=(40.0, -50.0),
                      steps=200)
    along_smooth, along_rough = _momentum_along_the_plane(smooth), _momentum_along_the_plane(rough)
    assert along_smooth == pytest.approx(40.0 * smooth.state.mass.sum(), rel=1e-12)  # nothing changes it there
    assert along_rough < 0.99 * along_smooth
    heat = rough.energy_account()["friction_heat"]
    assert heat > 1e-3 * rough.initial_totals["energy"]
    assert abs(rough.energy_account()["error"]) < 5e-3
    assert rough.workspace.constraint_impulse[0] == pytest.approx(along_rough - along_smooth, rel=1e-6)


def test_a_contact_that_cannot_be_applied_is_refused_by_name():
    tilted = Contact(surface=Plane(normal=(0.3, 1.0), point=(0.0, 0.0)))
    from meshfree.problems import taylor

    simulation = taylor.build(radial_particles=5)
    with pytest.raises(mf.ConfigurationError, match=r"boundary 1 \(Contact\): its normal .* has a component along "
                                                    r"the radial axis"):
        mf.Simulation(initial=dict(simulation.initial), geometry=simulation.geometry, basis=simulation.basis,
                      material=simulation.material, formulation=simulation.formulation,
                      boundaries=[simulation.boundaries[0], tilted])
    rough = Contact(surface=_plane(0.0), tangential=Coulomb(coefficient=0.3))
    (problem,) = mf.formulations.UpdatedLagrangian().hook_problems([rough])
    assert "boundary 0 (Contact) needs apply_friction" in problem
    with pytest.raises(ValueError, match="non-zero vector"):
        Plane(normal=(0.0, 0.0), point=(0.0, 0.0))
