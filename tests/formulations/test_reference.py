"""The reference configuration of the variational solid: the mirror images of the symmetry
axis and of an anvil, which owners use them, the operator stiffness, and the detachment of
particles whose support cannot carry a basis."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import meshfree as mf
from meshfree.basis import IllConditionedMomentMatrix
from meshfree.boundaries import MirrorPlane
from meshfree.formulations.reference import BlockPairs, part_tables, reference_pairs
from meshfree.setups import box_lattice

from ..parallel.threads import together

BASIS = mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian())
PLANAR = mf.geometry.Planar(dimension=2)


def _block(spacing=0.5e-3, upper=(4e-3, 4e-3), ratio=1.6):
    points, volumes, _ = box_lattice([0.0, 0.0], list(upper), spacing)
    return points, volumes, np.full(len(points), ratio * spacing)


def test_part_tables_give_each_image_its_reflection():
    axis = MirrorPlane(axis=0, position=0.0, on_plane=np.zeros(3, bool))
    anvil = MirrorPlane(axis=1, position=2.0, on_plane=np.zeros(3, bool), covered=np.ones(3, bool))
    sign, shift = part_tables([axis, anvil], 2)
    x = np.array([0.3, 2.5])
    images = sign * x + shift
    np.testing.assert_array_equal(images, [[0.3, 2.5], [-0.3, 2.5], [0.3, 1.5], [-0.3, 1.5]])


def _rows(pairs, particle):
    bounds = pairs["row_bounds"][particle].astype(np.int64)
    return [pairs["neighbour"][bounds[p]:bounds[p + 1]] for p in range(4)]


def test_images_across_a_covered_plane_are_used_only_over_its_contact():
    """A block resting on an anvil at y = 0: over the particles in contact the owners near the
    plane see the images of their neighbours below it; over a stretch of the bottom row that
    has left the anvil they see none, and the plane is a free surface there."""
    points, volumes, h = _block()
    bottom = points[:, 1] == 0.0
    contact = bottom & (points[:, 0] < 2.1e-3)
    anvil = MirrorPlane(axis=1, position=0.0, on_plane=bottom, covered=contact)
    pairs = reference_pairs(points, volumes, h, PLANAR, BASIS, [anvil])
    over_contact = int(np.flatnonzero((points[:, 1] == 0.5e-3) & np.isclose(points[:, 0], 1.0e-3))[0])
    over_free = int(np.flatnonzero((points[:, 1] == 0.5e-3) & np.isclose(points[:, 0], 3.5e-3))[0])
    assert _rows(pairs, over_contact)[1].size > 0
    assert _rows(pairs, over_free)[1].size == 0
    # The images are those of particles above the plane; the particles on it are their own.
    images = _rows(pairs, over_contact)[1]
    assert np.all(points[images, 1] > 0.0)


def test_the_basis_with_images_reproduces_linear_fields_and_conserves_momentum():
    """With the images of an anvil and of a symmetry axis, every row's gradient still
    reproduces a linear displacement (through the images' reflected positions) and sums to
    zero, so the internal forces conserve momentum among themselves."""
    points, volumes, h = _block()
    on_axis = points[:, 0] == 0.0
    bottom = points[:, 1] == 0.0
    planes = [MirrorPlane(axis=0, position=0.0, on_plane=on_axis),
              MirrorPlane(axis=1, position=0.0, on_plane=bottom, covered=bottom)]
    pairs = reference_pairs(points, volumes, h, PLANAR, BASIS, planes)
    sign, shift = part_tables(planes, 2)
    gradient = np.array([[0.3, -0.7], [1.1, 0.2]])
    n = len(points)
    for i in range(n):
        F = np.zeros((2, 2))
        total = np.zeros(2)
        for part, neighbours in enumerate(_rows(pairs, i)):
            start = int(pairs["row_bounds"][i, part])
            G = pairs["pair_weights"][:2, start:start + neighbours.size].T
            # An odd field (zero on both planes) is its own image's reflection: x' = S x + t.
            image = points[neighbours] * sign[part] + shift[part]
            F += ((image - points[i]) @ gradient.T).T @ G
            total += G.sum(axis=0)
        np.testing.assert_allclose(F, gradient, atol=1e-9)
        np.testing.assert_allclose(total, 0.0, atol=1e-9 / h[i])


def test_a_particle_whose_support_cannot_carry_the_basis_is_detached_only_when_asked():
    """A particle left alone far from the block has no neighbours: the basis cannot be built
    at it. Without ``detach`` that is an error; with it the particle is detached (no pairs,
    no one's neighbour) and every other particle keeps its basis."""
    points, volumes, h = _block()
    points = np.vstack([points, [[20e-3, 20e-3]]])
    volumes = np.append(volumes, volumes[0])
    h = np.append(h, h[0])
    with pytest.raises(IllConditionedMomentMatrix):
        reference_pairs(points, volumes, h, PLANAR, BASIS, [])
    pairs = reference_pairs(points, volumes, h, PLANAR, BASIS, [], detach=True)
    lonely = len(points) - 1
    assert not pairs["attached"][lonely] and pairs["attached"][:lonely].all()
    assert pairs["row_bounds"][lonely, 0] == pairs["row_bounds"][lonely, 4]
    assert lonely not in set(pairs["neighbour"].tolist())


def test_the_operator_stiffness_scales_as_one_over_h():
    """Stretching a cloud by 2 with its smoothing lengths halves every gradient weight, and
    so the operator stiffness (the norms of the gradient's rows and columns); a stiffness
    limit then detaches exactly the particles above it."""
    points, volumes, h = _block()
    once = reference_pairs(points, volumes, h, PLANAR, BASIS, [])
    twice = reference_pairs(2.0 * points, 4.0 * volumes, 2.0 * h, PLANAR, BASIS, [])
    np.testing.assert_allclose(twice["operator_stiffness"], 0.5 * once["operator_stiffness"], rtol=1e-9)
    scaled = h * once["operator_stiffness"]
    limit = 0.99 * float(scaled.max())
    limited = reference_pairs(points, volumes, h, PLANAR, BASIS, [], detach=True, largest_stiffness=limit)
    stiffest = scaled > limit
    assert stiffest.any() and not np.any(limited["attached"] & stiffest)
    assert limited["attached"].sum() >= len(points) - 3 * stiffest.sum()


@pytest.mark.parametrize("size", [1, 2, 3, 5])
def test_processes_that_share_the_rows_build_one_process_s_structure_bit_for_bit(size):
    """Each process builds one block of rows and gets their transposed rows from every block:
    with an anvil's images, a symmetry axis and two particles that cannot carry the basis (one
    in the first block, one in the last, so that the detachment is agreed by every process),
    every particle's array on every process and the blocks joined are the arrays a single
    process builds, each process's block is that block of them (`BlockPairs.of_whole`), and
    without ``detach`` every process raises the error naming both particles."""
    points, volumes, h = _block()
    bottom, axis_row = points[:, 1] == 0.0, points[:, 0] == 0.0
    points = np.vstack([[[-30e-3, 30e-3]], points, [[20e-3, 20e-3]]])
    volumes, h = np.concatenate([volumes[:1], volumes, volumes[:1]]), np.concatenate([h[:1], h, h[:1]])
    on_plane = np.concatenate([[False], bottom, [False]])
    planes = [MirrorPlane(axis=0, position=0.0, on_plane=np.concatenate([[False], axis_row, [False]])),
              MirrorPlane(axis=1, position=0.0, on_plane=on_plane, covered=on_plane)]
    alone = reference_pairs(points, volumes, h, PLANAR, BASIS, planes, detach=True)

    def build(communicator):
        pairs = reference_pairs(points, volumes, h, PLANAR, BASIS, planes, detach=True, communicator=communicator)
        return pairs, (pairs["pair_block"].joined(communicator) if size > 1 else {})

    whole = {name: value for name, value in alone.items() if value is not None}
    for result in together(size, build):
        assert not isinstance(result, Exception), result
        pairs, joined = result
        assert pairs.keys() == alone.keys()
        block = pairs["pair_block"]
        if size > 1:
            pairs = {**{name: value for name, value in pairs.items() if value is not None}, **joined}
            expected = BlockPairs.of_whole(SimpleNamespace(**alone), block.first, block.stop)
            for name in ("row_bounds", "neighbour", "pair_weights", "transpose_bounds", "transpose_owner",
                         "transpose_weights"):
                assert np.array_equal(getattr(block, name), getattr(expected, name)), name
        else:
            assert block is None
        for name, value in whole.items():
            assert pairs[name].dtype == value.dtype and np.array_equal(pairs[name], value), name
    assert list(np.flatnonzero(~alone["attached"])) == [0, len(points) - 1]
    raised = together(size, lambda c: reference_pairs(points, volumes, h, PLANAR, BASIS, planes, communicator=c))
    for error in raised:
        assert isinstance(error, IllConditionedMomentMatrix) and list(error.particles) == [0, len(points) - 1]
