"""Tangential laws (`meshfree.tangential`): one contract and one set of friction loops for
both contacts. Checks: a user's law that is no `Coulomb` runs in the rigid anvil's loop and
in the penalty plane's, by hand; a law's speed is held to [0, the speed before]; a law that
computes Coulomb's speed another way gives Coulomb's rod to the bit; the scene file's
``tangential`` table builds the anvil that ``friction`` does; a law without a kernel, or two
spellings of one anvil's friction, are refused by name. Cannot detect: an error in how a
contact measures its normal impulse that is common to both laws compared (the rigid
anvil's impulse is checked by hand in `tests/test_boundaries.py`)."""

from __future__ import annotations

import attrs
import numpy as np
import pytest
from attrs import frozen

import meshfree as mf
from meshfree.boundaries import RigidAnvil
from meshfree.contacts import Contact, Plane
from meshfree.problems import taylor
from meshfree.scenes import build_scene
from meshfree.tangential import Coulomb, TangentialLaw


@frozen(kw_only=True)
class ViscousDrag(TangentialLaw):
    """A user's law: the speed divided by 1 + k J (no stick, no Coulomb limit)."""

    k: float = 0.5

    @staticmethod
    def slip_kernel(tangential_speed, normal_impulse, parameters):
        return tangential_speed / (1.0 + parameters[0] * normal_impulse)

    @property
    def kernel_parameters(self):
        return (self.k,)


@frozen(kw_only=True)
class ScaledCoulomb(TangentialLaw):
    """Coulomb's law with its coefficient given as a product: mu = a b."""

    a: float = 0.5
    b: float = 0.6

    @staticmethod
    def slip_kernel(tangential_speed, normal_impulse, parameters):
        return max(tangential_speed - parameters[0] * parameters[1] * normal_impulse, 0.0)

    @property
    def kernel_parameters(self):
        return (self.a, self.b)


@frozen(kw_only=True)
class Fixed(TangentialLaw):
    """Returns the same speed whatever the particle's: outside [0, speed] for some."""

    speed: float

    @staticmethod
    def slip_kernel(tangential_speed, normal_impulse, parameters):
        return parameters[0]

    @property
    def kernel_parameters(self):
        return (self.speed,)


def _state():
    """Four particles on the plane y = 0: 0 and 1 slide under the reaction 2000 m/s^2, 2 lands
    at 2 m/s with 1 m/s across, 3 is off it (as `tests/test_boundaries.py`'s)."""
    state = mf.particles.ParticleState.allocate(
        {"position", "velocity", "acceleration", "mass", "in_contact", "smoothing_length", "deviatoric_stress",
         "pressure", "contact_reaction", "friction_heat", "contact_stiffness", "sound_speed"}, particle_count=4, dim=2)
    state.fill({"position": [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 1.0]],
                "velocity": [[10.0, 0.0], [0.1, 0.0], [1.0, -2.0], [5.0, -1.0]],
                "mass": [1.0, 2.0, 3.0, 4.0], "smoothing_length": 0.1, "pressure": 1.0, "sound_speed": 1.0})
    return state


def test_a_users_law_runs_in_the_rigid_anvils_loop_by_hand():
    """k = 0.5, a kick of 1e-3 s: the normal impulses are 2, 2 and 2 m/s (particle 2's is its
    landing), so each speed halves: 10 -> 5 (heat 37.5 J/kg), 0.1 -> 0.05 (0.00375), 1 -> 0.5
    (0.375); particle 3 is off the anvil."""
    anvil = RigidAnvil(axis=1, position=0.0, mirror=True, tangential=ViscousDrag(k=0.5))
    state = _state()
    anvil.initialise(state, None)
    anvil.add_acceleration(state, np.array([[0.0, -2000.0], [0.0, -2000.0], [0.0, 0.0], [0.0, -7.0]]))
    step_heat, impulse = np.zeros(4), np.zeros(2)
    heat = anvil.apply_friction(state, 1e-3, step_heat, impulse)
    np.testing.assert_allclose(state.velocity[:, 0], [5.0, 0.05, 0.5, 5.0], rtol=1e-12)
    np.testing.assert_allclose(step_heat, [37.5, 0.00375, 0.375, 0.0], rtol=1e-12)
    assert heat == pytest.approx(37.5 + 2.0 * 0.00375 + 3.0 * 0.375, rel=1e-12)
    np.testing.assert_allclose(impulse, [-5.0 - 0.1 - 1.5, 0.0], rtol=1e-12)


def test_a_users_law_runs_in_the_penalty_planes_loop_by_hand():
    """The plane y = 0 tilted by nothing, k = 0.5: particles 0-2 are in contact with the
    penalty reaction 2000 m/s^2 put in by hand, so J = kick * 2000 = 2 m/s and each
    tangential speed halves; with no acceleration the centred velocity is the velocity, so the
    heat is the kinetic energy removed, (U**2 - U'**2) / 2."""
    contact = Contact(surface=Plane(normal=(0.0, 1.0), point=(0.0, 0.0)), tangential=ViscousDrag(k=0.5))
    state = _state()
    state.in_contact[...] = [1.0, 1.0, 1.0, 0.0]
    state.contact_reaction[...] = [2000.0, 2000.0, 2000.0, 0.0]
    step_heat, impulse = np.zeros(4), np.zeros(2)
    heat = contact.apply_friction(state, 1e-3, step_heat, impulse)
    np.testing.assert_allclose(state.velocity[:, 0], [5.0, 0.05, 0.5, 5.0], rtol=1e-12)
    np.testing.assert_allclose(state.velocity[:, 1], [0.0, 0.0, -2.0, -1.0], rtol=1e-12)  # the normal is untouched
    np.testing.assert_allclose(step_heat, [37.5, 0.00375, 0.375, 0.0], rtol=1e-12)
    assert heat == pytest.approx(37.5 + 2.0 * 0.00375 + 3.0 * 0.375, rel=1e-12)


@pytest.mark.parametrize("speed, expected", [(100.0, [10.0, 0.1, 1.0]), (-1.0, [0.0, 0.0, 0.0])],
                         ids=["faster: held to the speed before", "negative: sticks"])
def test_a_laws_speed_is_held_between_zero_and_the_speed_before(speed, expected):
    """Friction only removes kinetic energy: a law asking for more speed changes nothing and
    makes no heat; one asking for a negative speed stops the particle."""
    anvil = RigidAnvil(axis=1, position=0.0, mirror=True, tangential=Fixed(speed=speed))
    state = _state()
    anvil.initialise(state, None)
    anvil.add_acceleration(state, np.array([[0.0, -2000.0], [0.0, -2000.0], [0.0, 0.0], [0.0, -7.0]]))
    step_heat = np.zeros(4)
    anvil.apply_friction(state, 1e-3, step_heat, np.zeros(2))
    np.testing.assert_array_equal(state.velocity[:3, 0], expected)
    assert np.all(step_heat >= 0.0)


def test_coulomb_written_another_way_gives_coulombs_rod_to_the_bit():
    """Test 7's rod (5 radial particles, 12 us) on the anvil with ``friction=0.3`` and with a
    user's law computing mu = 0.5 x 0.6 (exactly 0.3 in binary): the same positions,
    velocities and friction heat, bit for bit, so the user's law ran the loop that Coulomb
    does, with nothing of Coulomb's own."""
    runs = []
    for anvil in (dict(friction=0.3), dict(tangential=ScaledCoulomb(a=0.5, b=0.6))):
        simulation = taylor.build(radial_particles=5)
        scene = mf.Simulation(initial=dict(simulation.initial), geometry=simulation.geometry, basis=simulation.basis,
                              material=simulation.material, formulation=simulation.formulation,
                              boundaries=[simulation.boundaries[0], RigidAnvil(axis=1, position=0.0, mirror=True, **anvil)],
                              time_step=simulation.time_step)
        scene.run(12e-6, progress=False)
        runs.append(scene)
    coulomb, scaled = runs
    assert coulomb.energy_account()["friction_heat"] > 0.0
    for name in ("position", "velocity", "friction_heat", "temperature"):
        np.testing.assert_array_equal(scaled.state.arrays[name], coulomb.state.arrays[name], err_msg=name)


def test_the_scene_files_tangential_table_builds_the_anvil_friction_does():
    document = taylor.preset_scene()
    document["body"].update(upper=[3.8e-3, 38e-3], particles=4, velocity=[0.0, -181.0],
                            material=mf.materials.JohnsonCook.low_strength_4340_steel())
    del document["boundaries"][1]["friction"]
    document["boundaries"][1]["tangential"] = {"kind": "coulomb", "coefficient": 0.3}
    built = build_scene(document, name="tangential.toml").simulation
    anvil = built.boundaries[1]
    assert anvil.friction_law == RigidAnvil(axis=1, position=0.0, mirror=True, friction=0.3).friction_law
    assert anvil.friction_law == Coulomb(coefficient=0.3)
    assert anvil.needs_hooks == RigidAnvil(axis=1, position=0.0, mirror=True, friction=0.3).needs_hooks
    # The shorthand evolves like any parameter: friction 0 makes a friction anvil smooth.
    assert attrs.evolve(RigidAnvil(mirror=True, friction=0.3), friction=0.0).friction_law is None


def test_a_law_without_a_kernel_and_two_spellings_of_one_friction_are_refused():
    @frozen(kw_only=True)
    class NoKernel(TangentialLaw):
        @property
        def kernel_parameters(self):
            return ()

    with pytest.raises(TypeError, match=r"NoKernel gives no slip_kernel\(tangential_speed, normal_impulse, parameters\)"):
        NoKernel()
    with pytest.raises(ValueError, match=r"RigidAnvil takes friction=0.2 .* or tangential=Coulomb\(coefficient=0.3\), "
                                         r"not both"):
        RigidAnvil(mirror=True, friction=0.2, tangential=Coulomb(coefficient=0.3))
    with pytest.raises(ValueError, match=r"RigidAnvil\(tangential=ViscousDrag\) needs mirror=True"):
        RigidAnvil(tangential=ViscousDrag())
