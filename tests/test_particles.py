"""Particle state: only declared fields, spelled-out names, round trips to disk."""

from __future__ import annotations

import numpy as np
import pytest

from meshfree.particles import ParticleState, register_field


def test_allocates_exactly_the_named_fields_with_their_shapes():
    state = ParticleState.allocate({"position", "velocity", "density"}, particle_count=4, dim=2)
    assert state.names == {"position", "velocity", "density"}
    assert state.position.shape == (4, 2) and state.density.shape == (4,)
    with pytest.raises(AttributeError, match="this scene carries no field 'pressure'"):
        state.pressure


def test_fill_checks_shapes_and_names():
    state = ParticleState.allocate({"density"}, particle_count=3, dim=1)
    state.fill({"density": 2.0})
    assert state.density.tolist() == [2.0, 2.0, 2.0]
    with pytest.raises(ValueError, match=r"initial density has shape \(2,\); expected \(3,\)"):
        state.fill({"density": [1.0, 2.0]})
    with pytest.raises(KeyError, match="no field 'mass'"):
        state.fill({"mass": 1.0})


def test_save_and_load_round_trip(tmp_path):
    state = ParticleState.allocate({"position", "density"}, particle_count=3, dim=2)
    state.position[:] = np.arange(6.0).reshape(3, 2)
    state.time, state.step = 0.25, 7
    loaded = ParticleState.load(state.save(tmp_path / "s.npz"))
    assert loaded.time == 0.25 and loaded.step == 7 and loaded.dim == 2
    np.testing.assert_array_equal(loaded.position, state.position)


def test_registering_a_field_with_another_kind_is_refused():
    register_field("plastic_work_test", "scalar")
    with pytest.raises(ValueError, match="already registered as 'scalar', not 'vector'"):
        register_field("plastic_work_test", "vector")
    with pytest.raises(ValueError, match="field kind must be"):
        register_field("bad_kind_test", "matrix")


def test_fields_share_one_block_and_copies_are_independent():
    state = ParticleState.allocate({"position", "velocity", "density", "deviatoric_stress"}, particle_count=4, dim=2)
    assert state.storage.size == 4 * (2 + 2 + 1 + 9)
    state.density[...] = 3.0
    assert np.count_nonzero(state.storage == 3.0) == 4  # the fields are views of the block
    copy = state.copy()
    state.velocity[...] = 1.0
    assert np.all(copy.velocity == 0.0)
    state.time, state.step = 0.5, 7
    state.copy_to(copy)
    np.testing.assert_array_equal(copy.velocity, 1.0)
    assert (copy.time, copy.step) == (0.5, 7)
