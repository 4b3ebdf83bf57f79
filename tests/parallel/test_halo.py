"""A part of the body (`meshfree.parallel.halo`, `meshfree.parallel.solid`): its rows are the
whole body's, in their order, its halo is deep enough for them, and its exchange plan sends
each halo particle from its owner. These run in one process, on every part of a partition."""

from __future__ import annotations

import attrs
import numpy as np
import pytest

from meshfree.boundaries import Boundary
from meshfree.formulations.variational import SolidWorkspace
from meshfree.parallel import DistributedRun, SingleProcess, admission_problems, recursive_bisection
from meshfree.parallel import halo as halo_module
from meshfree.parallel.halo import HaloExchange, all_halos, pair_graph
from meshfree.parallel.solid import PAIR_FIELDS, PARTICLE_FIELDS, HaloTooThin, local_state, local_workspace
from meshfree.problems import taylor
from meshfree.simulation import ConfigurationError


@pytest.fixture(scope="module")
def rod():
    """Test 7 at 5 radial particles after 150 steps: the face in contact with the anvil, so
    that rows hold images across the axis and the anvil, and one reference update made."""
    simulation = taylor.build(radial_particles=5)
    simulation.run(6e-6, progress=False)
    assert simulation.workspace.reference_updates, "the fixture should have updated its reference"
    return simulation


def _parts(simulation, parts):
    whole = simulation.workspace
    owner = recursive_bisection(whole.reference_position, parts)
    return owner, all_halos(pair_graph(whole.row_bounds, whole.neighbour), owner, parts)


def _cut(simulation, halo):
    whole = simulation.workspace
    return local_workspace(whole, halo, SingleProcess(), removed_energy={},
                           constraint_impulse=np.zeros_like(whole.constraint_impulse))


def _row(bounds, neighbour, weights, particle):
    b = bounds[particle].astype(np.int64)
    return np.diff(b), neighbour[b[0]:b[-1]].astype(np.int64), weights[:, b[0]:b[-1]]


@pytest.mark.parametrize("parts", [2, 3, 4])
def test_the_rows_of_a_part_are_the_whole_bodys_in_their_order(rod, parts):
    whole = rod.workspace
    _, halos = _parts(rod, parts)
    for halo in halos:
        part = _cut(rod, halo)
        ids = halo.particles
        for local in range(ids.size):
            counts, neighbours, weights = _row(part.row_bounds, part.neighbour, part.pair_weights, local)
            if local < halo.full_rows:  # layers 0 and 1: the whole's row, bit for bit
                whole_counts, whole_neighbours, whole_weights = _row(whole.row_bounds, whole.neighbour,
                                                                     whole.pair_weights, ids[local])
                np.testing.assert_array_equal(counts, whole_counts)
                np.testing.assert_array_equal(ids[neighbours], whole_neighbours)
                np.testing.assert_array_equal(weights, whole_weights)
            else:  # layer 2 has no rows
                assert neighbours.size == 0
            counts, owners, weights = _row(part.transpose_bounds, part.transpose_owner, part.transpose_weights, local)
            if local < halo.owned_count:  # its own particles: the whole's transposed row
                whole_counts, whole_owners, whole_weights = _row(whole.transpose_bounds, whole.transpose_owner,
                                                                 whole.transpose_weights, ids[local])
                np.testing.assert_array_equal(counts, whole_counts)
                np.testing.assert_array_equal(ids[owners], whole_owners)
                np.testing.assert_array_equal(weights, whole_weights)
            else:
                assert owners.size == 0


@pytest.mark.parametrize("parts", [2, 4])
def test_the_parts_own_every_particle_once_and_each_halo_particle_comes_from_its_owner(rod, parts):
    owner, halos = _parts(rod, parts)
    owned = np.concatenate([halo.particles[:halo.owned_count] for halo in halos])
    np.testing.assert_array_equal(np.sort(owned), np.arange(owner.size))
    for rank, halo in enumerate(halos):
        received = np.concatenate([halo.particles[rows] for rows in halo.receive.values()] or [np.empty(0, int)])
        np.testing.assert_array_equal(np.sort(received), np.sort(halo.particles[halo.owned_count:]))
        for source, rows in halo.receive.items():
            assert (owner[halo.particles[rows]] == source).all()
            # What the source sends this part, in this part's order.
            sent = halos[source].particles[halos[source].send[rank]]
            np.testing.assert_array_equal(sent, halo.particles[rows])


def test_an_exchange_gives_the_halo_its_owners_fields(rod):
    """The halo's fields are scrambled, then exchanged (each part's buffers passed to the other
    by a stand-in for MPI): every field of every halo particle is its owner's again."""
    _, halos = _parts(rod, 2)
    states = [local_state(rod.state, halo) for halo in halos]
    exchanges = [HaloExchange(halo, state) for halo, state in zip(halos, states)]
    for halo, state in zip(halos, states):
        for values in state.arrays.values():
            values[halo.owned_count:] = -7.0

    class Loopback:
        def __init__(self, rank):
            self.rank = rank

        def exchange(self, sends, receives):
            for source, buffer in receives.items():
                buffer[...] = exchanges[source].send[self.rank]

    for rank, exchange in enumerate(exchanges):  # both pack first, as MPI's sends are posted first
        for q, rows in exchange.halo.send.items():
            halo_module._copy_rows(exchange.storage, exchange.starts, exchange.widths, rows, exchange.send[q], True)
    for rank, exchange in enumerate(exchanges):
        Loopback(rank).exchange({}, exchange.receive)
        for q, rows in exchange.halo.receive.items():
            halo_module._copy_rows(exchange.storage, exchange.starts, exchange.widths, rows, exchange.receive[q],
                                    False)
    for halo, state in zip(halos, states):
        for name, values in state.arrays.items():
            np.testing.assert_array_equal(values, rod.state.arrays[name][halo.particles], err_msg=name)
    assert exchanges[0].values_per_step == exchanges[0].send[1].size > 0


def test_a_halo_one_layer_deep_is_refused(rod, monkeypatch):
    """The rows of layer 1 reach layer 2: with one layer, a part cannot hold them."""
    monkeypatch.setattr(halo_module, "LAYERS", 1)
    _, halos = _parts(rod, 2)
    with pytest.raises(HaloTooThin, match="the halo is thinner than the pairs"):
        _cut(rod, halos[0])


def test_every_per_particle_field_of_the_workspace_is_cut_and_gathered(rod):
    """A field of `SolidWorkspace` with one entry per particle that `PARTICLE_FIELDS` does not
    list would be left out of a part and of the gather: this fails when one is added."""
    whole = rod.workspace
    per_particle = {item.name for item in attrs.fields(SolidWorkspace)
                    if isinstance(getattr(whole, item.name), np.ndarray)
                    and getattr(whole, item.name).shape[:1] == (whole.real_count,)}
    assert per_particle - set(PAIR_FIELDS) - {"friction_step_heat"} <= set(PARTICLE_FIELDS)


class Watching(Boundary):
    """A user's boundary that does not say whether it acts on each particle alone."""

    @property
    def reads(self):
        return frozenset({"position"})

    @property
    def writes(self):
        return frozenset()


def test_what_cannot_run_over_processes_is_named():
    problems = admission_problems(taylor.build(radial_particles=4, formulation="updated"))
    assert problems and "a parallel run takes the variational solid" in problems[0]
    rod = taylor.build(radial_particles=4)
    watched = attrs.evolve(rod, boundaries=(*rod.boundaries, attrs.frozen(Watching)()))
    problems = admission_problems(watched)
    assert problems == [f"boundary {len(rod.boundaries)} (Watching) does not declare particle_local (that it acts "
                        f"on each particle by its own fields alone) nor give its own on_part, so it cannot act on a "
                        f"part of the body"]
    assert admission_problems(rod) == []


class Declining(Watching):
    """A user's boundary that gives its own on_part, and declines a part."""

    def on_part(self, communicator, particles):
        return None


def test_a_boundary_whose_on_part_declines_is_refused_before_the_first_step():
    rod = taylor.build(radial_particles=4)
    declining = attrs.evolve(rod, boundaries=(*rod.boundaries, attrs.frozen(Declining)()))
    assert admission_problems(declining) == []
    with pytest.raises(ConfigurationError, match=rf"boundary {len(rod.boundaries)} \(Declining\): its on_part gave "
                                                 r"None, so it cannot act on a part of the body"):
        DistributedRun(declining, SingleProcess())


def test_a_particle_joined_to_more_than_127_held_particles_joins_the_halo():
    """A support grown by a reference update can hold hundreds of particles in 3-D: the count of
    held neighbours must not wrap (it did in 8 bits: 200 wraps to -56)."""
    import scipy.sparse

    spokes = 200
    rows = np.concatenate([np.zeros(spokes, dtype=np.int64), np.arange(1, spokes + 1)])
    columns = np.concatenate([np.arange(1, spokes + 1), np.zeros(spokes, dtype=np.int64)])
    graph = scipy.sparse.csr_matrix((np.ones(2 * spokes, dtype=np.int8), (rows, columns)),
                                    shape=(spokes + 1, spokes + 1))
    owner = np.ones(spokes + 1, dtype=np.int64)
    owner[0] = 0  # the hub is process 0's; its 200 spokes are process 1's
    halo = halo_module._layers(graph, owner, 1)
    assert 0 in halo[0][halo[1]:halo[2]]  # the hub is in process 1's layer 1
