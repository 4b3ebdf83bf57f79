"""A part of the body (`meshfree.parallel.halo`, `meshfree.parallel.solid`): its rows are the
whole body's, in their order, its halo is deep enough for them, and its exchange plan sends
each halo particle from its owner. These run in one process, on every part of a partition."""

from __future__ import annotations

import attrs
import numpy as np
import pytest
import scipy.sparse
from hypothesis import given, settings
from hypothesis import strategies as st

from meshfree.boundaries import Boundary
from meshfree.formulations.variational import SolidWorkspace
from meshfree.parallel import DistributedRun, SingleProcess, admission_problems, recursive_bisection
from meshfree.parallel import halo as halo_module
from meshfree.formulations.reference import BlockPairs, row_block
from meshfree.parallel.halo import HaloExchange, PairJoins, all_halos, build_halo
from meshfree.parallel.solid import PAIR_FIELDS, PARTICLE_FIELDS, HaloTooThin, local_state, local_workspace
from meshfree.problems import taylor
from meshfree.simulation import ConfigurationError

from .threads import together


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
    return owner, all_halos(PairJoins.of(whole), owner, parts)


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


@pytest.mark.parametrize("processes", [2, 3])
def test_a_part_cut_from_the_blocks_of_the_pairs_is_the_part_cut_from_the_whole_body(rod, processes):
    """Each process (a thread here) holding one block of the pairs (`BlockPairs`), as a run
    does after an update: the halo found through every block (`build_halo`) and the part's rows
    asked of the blocks that hold them (`local_workspace` with ``pairs``) are the halo and the
    rows that one process finds and cuts from the whole body's pairs (`all_halos`, and
    `local_workspace` without ``pairs``, checked against the whole's rows above). The parts are
    slabs of the rod and the blocks runs of the particle order, so that many rows of a part
    come from other processes' blocks (more than a quarter of the particles' count in all). It cannot see a fault that the one-process cut shares."""
    whole = rod.workspace
    owner, halos = _parts(rod, processes)

    def cut(communicator):
        block = BlockPairs.of_whole(whole, *row_block(whole.real_count, communicator))
        halo = build_halo(block, owner, communicator)
        return block, halo, local_workspace(whole, halo, communicator, removed_energy={}, pairs=block,
                                            constraint_impulse=np.zeros_like(whole.constraint_impulse))

    elsewhere = 0
    for rank, result in enumerate(together(processes, cut)):
        assert not isinstance(result, Exception), result
        block, halo, part = result
        expected = halos[rank]
        for name in ("particles", "owned_count", "full_rows"):
            assert np.array_equal(getattr(halo, name), getattr(expected, name)), name
        for plan in ("send", "receive"):
            got, wanted = getattr(halo, plan), getattr(expected, plan)
            assert got.keys() == wanted.keys() and all(np.array_equal(got[q], wanted[q]) for q in wanted), plan
        one_process = _cut(rod, expected)
        for name in PAIR_FIELDS:
            assert np.array_equal(getattr(part, name), getattr(one_process, name)), name
        rows = halo.particles[:halo.full_rows]
        elsewhere += int(np.count_nonzero((rows < block.first) | (rows >= block.stop)))
    assert elsewhere > whole.real_count // 4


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


class _SparseJoins:
    """The joins of a symmetric 0/1 sparse matrix: the oracle for `PairJoins`, built another way
    (rows and columns of every pair, then the matrix and its transpose added)."""

    def __init__(self, graph):
        self.graph = graph

    @classmethod
    def of_rows(cls, row_bounds, neighbour):
        n = row_bounds.shape[0]
        lengths = (row_bounds[:, -1] - row_bounds[:, 0]).astype(np.int64)
        rows = np.repeat(np.arange(n), lengths)
        columns = np.concatenate([neighbour[b[0]:b[-1]] for b in row_bounds.astype(np.int64)]).astype(np.int64)
        graph = scipy.sparse.csr_matrix((np.ones(rows.size, dtype=np.int8), (rows, columns)), shape=(n, n))
        return cls(((graph + graph.T) > 0).astype(np.int8).tocsr())

    def joined(self, held):
        return (self.graph @ held.astype(np.int32)) > 0


@settings(max_examples=25, deadline=None)
@given(fraction=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1))
def test_the_joins_of_the_pairs_are_the_particles_a_pair_joins_either_way(rod, fraction, seed):
    """`PairJoins` walks the held particles' rows and transposed rows; the oracle adds the pairs'
    matrix to its transpose. On the fixture's rod (rows with images across the axis and the
    anvil) and random held sets, the two mark the same particles. It cannot detect a fault in
    the transposed pairs themselves, which test_the_rows_of_a_part_are_the_whole_bodys_in_their_order
    checks row by row."""
    whole = rod.workspace
    held = np.random.default_rng(seed).random(whole.real_count) < fraction
    oracle = _SparseJoins.of_rows(whole.row_bounds, whole.neighbour)
    np.testing.assert_array_equal(PairJoins.of(whole).joined(held), oracle.joined(held))


def test_each_particle_alone_is_joined_to_its_row_and_to_the_rows_that_hold_it(rod):
    """Held one at a time, every particle of the rod: the fixture's pairs are not symmetric (74
    of its 4 318 entries, where supports grew at the update), so a walk of the rows alone, or of
    the transposed rows alone, marks other particles than the oracle."""
    whole = rod.workspace
    joins, oracle = PairJoins.of(whole), _SparseJoins.of_rows(whole.row_bounds, whole.neighbour)
    held = np.zeros(whole.real_count, dtype=bool)
    for particle in range(whole.real_count):
        held[particle] = True
        np.testing.assert_array_equal(joins.joined(held), oracle.joined(held), err_msg=f"particle {particle}")
        held[particle] = False


def test_a_particle_joined_to_more_than_127_held_particles_joins_the_halo():
    """A support grown by a reference update can hold hundreds of particles in 3-D. A hub whose
    row holds 200 spokes, and which no spoke's row holds, is found from the spokes' transposed
    rows alone; and the oracle's count of held neighbours does not wrap (it did in 8 bits: 200
    wraps to -56)."""
    spokes = 200
    hub_row = np.arange(1, spokes + 1, dtype=np.uint32)  # the hub (0) sees every spoke; no spoke sees it
    row_bounds = np.concatenate([[[0, spokes]], np.full((spokes, 2), spokes)]).astype(np.uint64)
    transpose_bounds = np.stack([np.r_[0, 0:spokes], np.r_[0, 1:spokes + 1]], axis=1).astype(np.uint64)
    joins = PairJoins(row_bounds, hub_row, transpose_bounds, np.zeros(spokes, dtype=np.uint32))
    owner = np.ones(spokes + 1, dtype=np.int64)
    owner[0] = 0  # the hub is process 0's; its 200 spokes are process 1's
    halo = halo_module._layers(joins, owner, 1)
    assert 0 in halo[0][halo[1]:halo[2]]  # the hub is in process 1's layer 1
    oracle = _SparseJoins.of_rows(row_bounds, hub_row)
    assert 0 in halo_module._layers(oracle, owner, 1)[0][halo[1]:halo[2]]
