"""Particle lattices of common bodies, with their tributary volumes.

A lattice puts particles on every surface, so the outermost particle centres are the
surfaces, and gives each particle the volume of the cell between the midpoints to its
neighbours (`meshfree.geometry`), so that the masses ``rho_0 V`` sum to the body's mass
exactly.
"""

from __future__ import annotations

import numpy as np

from .geometry import Axisymmetric, Planar

__all__ = ["rod_lattice", "box_lattice", "jitter"]


def rod_lattice(radius, length, radial_particles):
    """The (R, Z) lattice of a solid cylinder ``0 <= R <= radius``, ``0 <= Z <= length``
    (Batra & Zhang 2008, section 4.2): equal spacing ``D = radius / (radial_particles - 1)``
    along R and as close to it as fits along Z (20 x 191 for the paper's test 7). Returns
    points, ring volumes and the spacings (D_R, D_Z)."""
    if not (isinstance(radial_particles, (int, np.integer)) and radial_particles >= 3):
        raise ValueError(f"radial_particles must be an integer of at least 3, got {radial_particles!r}")
    if not (radius > 0.0 and length > 0.0):
        raise ValueError(f"rod radius and length must be positive, got radius={radius!r} m, length={length!r} m")
    spacing = radius / (radial_particles - 1)
    axial_particles = int(round(length / spacing)) + 1
    r = np.linspace(0.0, radius, radial_particles)
    z = np.linspace(0.0, length, axial_particles)
    points = np.stack(np.meshgrid(r, z, indexing="ij"), axis=-1).reshape(-1, 2)
    spacings = (r[1] - r[0], z[1] - z[0])
    volumes = Axisymmetric().lattice_volumes(points, spacings, [0.0, 0.0], [radius, length])
    return points, volumes, spacings


def box_lattice(lower, upper, spacing):
    """A planar lattice filling the box ``[lower, upper]`` (1-3 dimensions) with spacing as
    close to ``spacing`` as fits each edge. Returns points, cell volumes and the spacings."""
    lower, upper = np.atleast_1d(np.asarray(lower, float)), np.atleast_1d(np.asarray(upper, float))
    if lower.shape != upper.shape or not np.all(upper > lower) or not spacing > 0.0:
        raise ValueError(f"box needs lower < upper and a positive spacing; got {lower}, {upper}, {spacing!r}")
    axes = [np.linspace(lo, hi, int(round((hi - lo) / spacing)) + 1) for lo, hi in zip(lower, upper)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, lower.size)
    spacings = tuple(a[1] - a[0] for a in axes)
    volumes = Planar(dimension=lower.size).lattice_volumes(points, spacings, lower, upper)
    return points, volumes, spacings


def jitter(points, spacings, fraction, *, lower, upper, seed=0):
    """The lattice ``points`` moved by independent uniform random offsets of at most
    ``fraction`` spacings along each axis (``spacings`` per axis), for disordered clouds.

    A particle on a face of the box ``[lower, upper]`` keeps its coordinate normal to that
    face, so surfaces, the symmetry axis and the contact face stay where the lattice put them
    and the body keeps its extent. Volumes are not changed: the masses stay those of the
    lattice cells. ``fraction`` must be in [0, 0.5), below which two particles cannot meet.
    """
    if not (isinstance(fraction, (int, float)) and 0.0 <= fraction < 0.5):
        raise ValueError(f"jitter must be a fraction of the spacing in [0, 0.5), got {fraction!r}")
    points = np.array(points, dtype=float)
    if fraction == 0.0:
        return points
    spacings = np.broadcast_to(np.asarray(spacings, dtype=float), (points.shape[1],))
    lower = np.broadcast_to(np.asarray(lower, dtype=float), (points.shape[1],))
    upper = np.broadcast_to(np.asarray(upper, dtype=float), (points.shape[1],))
    offsets = np.random.default_rng(seed).uniform(-fraction, fraction, points.shape) * spacings
    tolerance = 1e-9 * spacings
    on_face = (np.abs(points - lower) <= tolerance) | (np.abs(points - upper) <= tolerance)
    offsets[on_face] = 0.0
    return points + offsets
