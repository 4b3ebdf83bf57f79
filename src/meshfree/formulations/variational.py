"""Formulations of solid dynamics: how the basis, the kinematics and the internal forces fit
together in one step.

`VariationalSolid` is a total-Lagrangian, variationally consistent discretisation (Bonet &
Lok 1999, Comput. Methods Appl. Mech. Engrg. 180:97; for SPH with a corrected gradient in the
total-Lagrangian form, Bonet & Kulasegaram 2000 and Ganzenmueller 2015, Comput. Methods Appl.
Mech. Engrg. 286:87). The basis is built once on the reference positions ``X``, with mirror
particles across the symmetry axis. With the gradient shape functions ``G_ik`` of that basis,
at every step:

    F_i     = sum_k (x_k - x_i) (x) G_ik          deformation gradient (in-plane block)
    Fdot_i  = sum_k (v_k - v_i) (x) G_ik          its rate;  L_i = Fdot_i F_i^-1
    F_tt    = R / R_0  (dR/dR_0 on the axis)      hoop stretch; J = det F_in-plane * F_tt
    rho_i   = rho_0,i / J_i                        mass balance in the reference configuration

The material turns ``L`` into the Cauchy stress ``sigma``; the first Piola-Kirchhoff stress is
``P = J sigma F^-T``. The internal power of the discrete body is

    W = sum_i V0_i P_i : Fdot_i,

a linear form in the particle velocities, and the internal force is its negative gradient,

    f_k = -dW/dv_k = -sum_i V0_i P_i G_ik   (- V0_k P_tt,k / R0_k along R, the hoop term),

the transpose of the gradient operator. The power of the internal forces therefore equals,
particle by particle, the stress power that feeds the material, and kinetic + stored +
dissipated energy is constant up to the time-integration error, whatever the (non-symmetric)
corrected gradient. Linear momentum along Z is conserved exactly, since sum_k G_ik = 0.
Free surfaces are natural boundaries of this weak form (zero traction, no detection needed).

The basis must reproduce linear fields (MSPH, CSPM): then ``F(X) = I`` and the body is at
rest in its reference configuration. A basis that does not (SPH, whose kernel sums are cut off
at the surfaces) gives ``F(X) != I``; the unstressed body would start with spurious elastic
energy (for SPH on the elastic bar of docs/performance.md, 1.4e8 times its kinetic energy) and
fly apart. `SolidWorkspace.build` refuses it (`ReferenceNotAtRest`), naming the particle.

Stabilisation, both deposited as heat and reported as their own lines of the energy account
(`meshfree.dissipation`):

- `HourglassViscosity`: a Rayleigh dissipation function on the part of the velocity field that
  the linear map ``Fdot_i`` does not explain, ``e_ij = Fdot_i X_ij - v_ij`` (the hourglass
  error of Ganzenmueller 2015, here in rate form as in the viscous hourglass control of
  Flanagan & Belytschko 1981, Int. J. Numer. Meth. Engng 17:679). Its force is the negative
  gradient of ``D = 1/2 sum_i V0_i mu_i sum_j w_ij |e_ij|^2 / |X_ij|^2`` with respect to the
  velocities; it removes ``2 D`` exactly, which is put back as heat.
- `BulkViscosity`: a viscous pressure on volumetric compression, part of sigma, so that its
  work is in the stress power; it is deposited as heat.

The step runs in four compiled loops over the particles, each parallel and on buffers kept
in the `SolidWorkspace` (no array of the particle count is allocated per step):

1. ``_kinematics``: F, F^-1, Fdot, J, L, the density and smoothing length, div U and the
   hourglass sums, in one pass over each particle's reference pairs;
2. the material's own update (`meshfree.materials`), compiled for the built-in ones;
3. ``_dissipation``: the bulk viscous pressure, the hourglass factor and the heat they
   release; ``_weighted_stress``: the weighted Piola stress ``V0 P`` per particle;
4. ``_gather_forces``: the internal force over the transposed pairs (no write conflicts),
   with the hourglass errors of each pair recomputed rather than stored.
"""

from __future__ import annotations

import numba
import numpy as np
from attrs import define, field, frozen, validators

from ..derivatives import mirrored_cloud
from ..dissipation import BulkViscosity, HourglassViscosity, bulk_viscous_pressure
from ..geometry import Geometry
from ..materials import Kinematics, Material
from .base import Formulation, Workspace

__all__ = ["VariationalSolid", "SolidWorkspace", "ReferenceNotAtRest", "REFERENCE_TOLERANCE"]

#: Largest deviation of F from the identity (largest entry of ``abs(F - I)``) accepted in the
#: reference configuration (round-off of a consistent basis is 1e-12; SPH's at a free surface
#: is of order 0.1-1).
REFERENCE_TOLERANCE = 1e-6


class ReferenceNotAtRest(ValueError):
    """The basis does not give F = I on the reference positions: the body would not be at
    rest in its reference configuration."""


@frozen(kw_only=True)
class VariationalSolid(Formulation):
    """The total-Lagrangian, variationally consistent solid formulation (module docstring).

    Parameters
    ----------
    hourglass : the hourglass viscosity (None: off).
    bulk_viscosity : the volumetric viscous pressure (None: off).
    """

    hourglass: HourglassViscosity | None = field(
        factory=HourglassViscosity, validator=validators.optional(validators.instance_of(HourglassViscosity))
    )
    bulk_viscosity: BulkViscosity | None = field(
        factory=BulkViscosity, validator=validators.optional(validators.instance_of(BulkViscosity))
    )

    @property
    def reads(self) -> frozenset[str]:
        return frozenset({"position", "velocity", "mass", "density", "smoothing_length", "pressure",
                          "deviatoric_stress", "sound_speed"})

    @property
    def writes(self) -> frozenset[str]:
        return frozenset({"acceleration", "density", "smoothing_length", "hourglass_heat", "viscous_heat"})

    @property
    def evolves(self) -> frozenset[str]:
        return frozenset({"position", "velocity"})

    #: Fields this formulation sets itself at time 0 (no initial value needed).
    provides = frozenset({"hourglass_heat", "viscous_heat"})

    def check(self, *, material, boundaries, smoother, geometry):
        problems = []
        if smoother is not None:
            problems.append(f"{type(smoother).__name__} (smoother): {self.name} is stabilised by its hourglass and bulk "
                            f"viscosities, whose heat it counts; it takes no smoother")
        planar = geometry.radial_axis is None and geometry.dim == 2
        axisymmetric = geometry.radial_axis == 0 and geometry.curved_directions == 1 and geometry.dim == 2
        if not (planar or axisymmetric):
            problems.append(f"{self.name} is written for 2-D planar and axisymmetric geometry, not "
                            f"{geometry.name} in {geometry.dim}-D")
        return problems

    def workspace(self, state, *, geometry, basis, material, boundaries, smoother) -> "SolidWorkspace":
        """The reference configuration: the basis on the initial positions (with mirror
        particles across the axis where the symmetry boundary asks for them), the transposed
        pair lists of the force gather, and the buffers reused at every step."""
        return SolidWorkspace.build(self, state, geometry, basis, material, boundaries)


@define(kw_only=True, eq=False)
class SolidWorkspace(Workspace):
    """What `VariationalSolid` keeps between steps: the reference basis and its pair
    structure, and the per-step arrays (overwritten in place every step)."""

    formulation: VariationalSolid
    geometry: Geometry
    material: Material
    boundaries: tuple
    real_count: int
    on_axis: np.ndarray
    reference_position: np.ndarray
    reference_volume: np.ndarray  # V0 = m / rho_0 (ring volumes)
    reference_density: np.ndarray
    reference_smoothing_length: np.ndarray
    # The pair lists are unsigned (uint64 offsets, uint32 indices) so that the compiled loops
    # index without the negative-index test (a fifth of a pair's time on one thread).
    offsets: np.ndarray  # (n + 1,) uint64
    mirror_start: np.ndarray  # (n,) uint64: where the mirror-image pairs of each row begin
    neighbour: np.ndarray  # (pairs,) uint32: the real particle k of each pair (a mirror's source)
    # (5, pairs), one row per quantity, so that each streams contiguously: G_ik of the
    # reference basis (R and Z components), w_ik, and w_ik X_ik (R and Z) (w_ik = kernel
    # weight / |X_ik|^2, normalised).
    pair_weights: np.ndarray
    hourglass_reference_moment: np.ndarray  # (n, d, d): sum_k w_ik X_ik (x) X_ik
    hourglass_reference_sum: np.ndarray  # (n, d): sum_k w_ik X_ik
    # The same pairs ordered by neighbour (the transpose), for the force gather.
    transpose_offsets: np.ndarray  # uint64
    transpose_mirror_start: np.ndarray  # uint64
    transpose_owner: np.ndarray  # uint32: the owner i of each pair
    transpose_weights: np.ndarray  # (3, pairs): G_ik (R, Z) and w_ik of each transposed pair
    # Per-step results (buffers).
    deformation_gradient: np.ndarray
    inverse_deformation: np.ndarray
    deformation_rate: np.ndarray  # Fdot (in-plane block)
    hoop_stretch: np.ndarray
    volume_ratio: np.ndarray
    velocity_gradient: np.ndarray  # (n, 3, 3) physical L
    divergence: np.ndarray
    hourglass_moment: np.ndarray  # (n, d, d): sum_k w_ik e_ik (x) X_ik
    hourglass_sum: np.ndarray  # (n, d): sum_k w_ik e_ik
    hourglass_power: np.ndarray  # sum_k w_ik |e_ik|^2, then times V0 mu
    hourglass_scale: np.ndarray  # c_i = V0_i mu_i (zero until the first step's dissipation)
    owner_record: np.ndarray  # (n, 11): V0 P (+ hourglass), c Fdot, c (Fdot X - v), c per particle
    hoop_force: np.ndarray
    viscous_pressure: np.ndarray
    heat: np.ndarray  # specific heat released in the step [J/kg]
    folded: np.ndarray
    #: Whether a boundary writes positions: then F is summed over the positions every step
    #: instead of advanced by dt Fdot (`prepare`).
    positions_moved_by_boundaries: bool = False
    #: The positions F was last made consistent with outside a run (at time 0, at the end of
    #: a run, after a restore): `begin_run` sums F again where the positions differ.
    position_between_runs: np.ndarray | None = None
    folded_count: int = 0
    kinematics: Kinematics | None = None

    @classmethod
    def build(cls, formulation, state, geometry, basis, material, boundaries):
        n, dim = state.position.shape
        mirror = any(getattr(boundary, "mirror", False) for boundary in boundaries)
        on_axis = geometry.on_axis(state.position, state.smoothing_length)
        spacing = geometry.particle_spacing(state.position, state.mass / state.density)
        radial_axis = geometry.radial_axis if (mirror and geometry.radial_axis is not None) else None
        cloud = mirrored_cloud(
            state.position, spacing**dim, state.smoothing_length, radial_axis=radial_axis,
            reach=basis.kernel.support * float(state.smoothing_length.max()), on_axis=on_axis,
        )
        operators = basis.operators(cloud.points, cloud.volumes, cloud.smoothing_length,
                                    derivatives=("gradient",), support_only=cloud.sources.size)
        neighbors = operators.neighbors
        offsets = np.ascontiguousarray(neighbors.offsets[: n + 1])
        pairs = int(offsets[-1])
        indices = neighbors.indices[:pairs]
        is_mirror = indices >= n
        real = indices.astype(np.int64)
        real[is_mirror] = cloud.sources[indices[is_mirror] - n]
        owners = np.repeat(np.arange(n), np.diff(offsets))
        separation = cloud.points[indices] - cloud.points[owners]
        distance2 = (separation**2).sum(axis=1)
        kernel_weight = operators.pair_w[:pairs] * cloud.volumes[indices]
        norm = np.bincount(owners, weights=kernel_weight, minlength=n)
        with np.errstate(divide="ignore", invalid="ignore"):
            hourglass_weights = np.where(distance2 > 0.0, kernel_weight / norm[owners] / distance2, 0.0)
        gradient_weights = np.ascontiguousarray(operators.weights[:, :pairs].T)
        weighted_separation = hourglass_weights[:, None] * separation
        reference_moment = np.zeros((n, dim, dim))
        np.add.at(reference_moment, owners, weighted_separation[:, :, None] * separation[:, None, :])
        reference_sum = np.zeros((n, dim))
        np.add.at(reference_sum, owners, weighted_separation)
        # Within each row the direct neighbours come first and the mirror images after them
        # (from ``mirror_start``), so the loops know a pair's kind without reading a flag.
        row_order = np.lexsort((is_mirror, owners))
        real, owners, is_mirror = real[row_order], owners[row_order], is_mirror[row_order]
        gradient_weights = np.ascontiguousarray(gradient_weights[row_order])
        hourglass_weights = hourglass_weights[row_order]
        weighted_separation = weighted_separation[row_order]
        mirror_start = offsets[:-1] + np.bincount(owners[~is_mirror], minlength=n)
        order = np.lexsort((owners, is_mirror, real))
        transpose_offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(real, minlength=n), out=transpose_offsets[1:])
        transpose_mirror_start = transpose_offsets[:-1] + np.bincount(real[~is_mirror], minlength=n)
        workspace = cls(
            formulation=formulation, geometry=geometry, material=material, boundaries=tuple(boundaries),
            real_count=n, on_axis=on_axis,
            reference_position=state.position.copy(), reference_volume=state.mass / state.density,
            reference_density=state.density.copy(), reference_smoothing_length=state.smoothing_length.copy(),
            offsets=offsets.astype(np.uint64), mirror_start=mirror_start.astype(np.uint64),
            neighbour=real.astype(np.uint32),
            pair_weights=np.ascontiguousarray(np.vstack([gradient_weights.T, hourglass_weights, weighted_separation.T])),
            hourglass_reference_moment=reference_moment, hourglass_reference_sum=reference_sum,
            transpose_offsets=transpose_offsets.astype(np.uint64),
            transpose_mirror_start=transpose_mirror_start.astype(np.uint64),
            transpose_owner=owners[order].astype(np.uint32),
            transpose_weights=np.ascontiguousarray(np.vstack([gradient_weights.T, hourglass_weights])[:, order]),
            deformation_gradient=np.zeros((n, dim, dim)), inverse_deformation=np.zeros((n, dim, dim)),
            deformation_rate=np.zeros((n, dim, dim)), hoop_stretch=np.ones(n), volume_ratio=np.ones(n),
            velocity_gradient=np.zeros((n, 3, 3)), divergence=np.zeros(n),
            hourglass_moment=np.zeros((n, dim, dim)), hourglass_sum=np.zeros((n, dim)), hourglass_power=np.zeros(n),
            hourglass_scale=np.zeros(n), owner_record=np.zeros((n, 11)), hoop_force=np.zeros(n),
            viscous_pressure=np.zeros(n), heat=np.zeros(n), folded=np.zeros(n, dtype=np.bool_),
            positions_moved_by_boundaries=any("position" in boundary.writes for boundary in boundaries),
        )
        full = workspace.velocity_gradient
        workspace.kinematics = Kinematics(velocity_gradient=full[:, :dim, :dim], full_velocity_gradient=full,
                                          divergence=workspace.divergence, on_axis=on_axis)
        for boundary in workspace.boundaries:
            boundary.initialise(state, on_axis)
        workspace.prepare(state)
        workspace.position_between_runs = state.position.copy()
        deviation = np.abs(workspace.deformation_gradient - np.eye(dim)).max(axis=(1, 2))
        worst = int(np.argmax(deviation))
        if not deviation[worst] <= REFERENCE_TOLERANCE:
            raise ReferenceNotAtRest(
                f"{basis.name} cannot drive {formulation.name}: on the reference positions its gradient gives the "
                f"deformation gradient F = {np.round(workspace.deformation_gradient[worst], 4).tolist()} at particle "
                f"{worst} (at {np.round(state.position[worst], 6).tolist()}), not the identity (|F - I| = "
                f"{deviation[worst]:.3g} > {REFERENCE_TOLERANCE:g}), so the unstressed body is not at rest; use a "
                f"basis that reproduces linear fields (msph, cspm)")
        return workspace

    @property
    def axisymmetric(self) -> bool:
        return self.geometry.radial_axis is not None

    # ------------------------------------------------------------------ the system interface
    def constrain_velocity(self, state) -> None:
        for boundary in self.boundaries:
            boundary.constrain_velocity(state, self.on_axis)

    def prepare(self, state, dt=None) -> None:
        """F, Fdot, L, J at the current positions and velocities; density rho_0 / J and the
        smoothing length h_0 times the smallest principal stretch (the closest a neighbour can
        now be, which sets the stable time step); the raw hourglass errors.

        ``dt`` is the drift since the last call (the positions moved by dt U): F then advances
        as ``F + dt Fdot``, which is the sum over the new positions, ``sum_k x_ik (x) G_ik``
        with ``x_ik`` moved by ``dt v_ik``, to round-off (the sum is linear in the positions),
        and the pair loop reads the velocities alone. With ``dt=None`` (time 0, positions set
        by hand), or where a boundary writes positions, F is summed over the positions.
        Positions moved by hand between two runs are found by `begin_run`."""
        if dt is None or self.positions_moved_by_boundaries:
            _deformation_gradient(state.position, self.offsets, self.mirror_start, self.neighbour, self.pair_weights,
                                  self.deformation_gradient)
            dt = 0.0
        self._kinematics(state, float(dt))

    def begin_run(self, state) -> None:
        """Where the positions are not those of the end of the last run (or of time 0, or of
        a restore), they were moved by hand, and no velocity made the move: F is summed over
        them afresh (`prepare` with ``dt=None``)."""
        if not np.array_equal(state.position, self.position_between_runs):
            self.prepare(state)

    def end_run(self, state) -> None:
        self.position_between_runs[...] = state.position

    def _kinematics(self, state, dt) -> None:
        self.folded_count = _kinematics(
            state.velocity, state.position, dt, self.offsets, self.mirror_start, self.neighbour, self.pair_weights,
            self.hourglass_reference_moment, self.hourglass_reference_sum,
            self.formulation.hourglass is not None, self.reference_position, self.on_axis,
            self.axisymmetric, self.reference_smoothing_length, self.reference_density,
            self.deformation_gradient, self.inverse_deformation, self.deformation_rate, self.hoop_stretch,
            self.volume_ratio, self.velocity_gradient, self.divergence, state.smoothing_length, state.density,
            self.hourglass_moment, self.hourglass_sum, self.hourglass_power, self.folded,
        )

    def memory(self) -> dict:
        """`Workspace.memory` and F, which is advanced from step to step (`prepare`)."""
        return {**super().memory(), "deformation_gradient": np.array(self.deformation_gradient)}

    def restore_memory(self, state, memory) -> None:
        self.deformation_gradient[...] = memory["deformation_gradient"]
        self.position_between_runs[...] = state.position
        self._kinematics(state, 0.0)
        self.divergence[...] = memory["divergence"]
        self.on_axis[...] = memory["on_axis"]

    def update_material(self, state, dt) -> None:
        """The material's update, then the viscous pressure and the hourglass forces of this
        step's velocity; their heat (specific, J/kg) goes to the material and is accumulated
        in ``viscous_heat`` and ``hourglass_heat``."""
        self.material.update(state, self.kinematics, dt)
        bulk, hourglass = self.formulation.bulk_viscosity, self.formulation.hourglass
        _dissipation(
            state.density, state.sound_speed, state.smoothing_length, self.divergence, state.mass,
            self.reference_volume, float(dt), bulk is not None, bulk.linear if bulk else 0.0,
            bulk.quadratic if bulk else 0.0, hourglass is not None, hourglass.coefficient if hourglass else 0.0,
            self.hourglass_power, self.hourglass_scale, self.viscous_pressure,
            state.viscous_heat, state.hourglass_heat, self.heat,
        )
        self.material.deposit_heat(state, self.heat)

    def acceleration(self, state, out) -> None:
        """Internal force over mass (module docstring) into ``out``, U_R = 0 on the axis, then
        the boundaries' forces."""
        hourglass = self.formulation.hourglass is not None
        _weighted_stress(
            state.deviatoric_stress, state.pressure, self.viscous_pressure, self.inverse_deformation,
            self.hoop_stretch, self.volume_ratio, self.reference_volume, self.reference_position, self.on_axis,
            self.axisymmetric, self.hourglass_moment, self.hourglass_scale, hourglass, self.deformation_rate,
            state.velocity, self.owner_record, self.hoop_force,
        )
        _gather_forces(
            state.velocity, self.reference_position, self.transpose_offsets, self.transpose_mirror_start,
            self.transpose_owner, self.transpose_weights, self.owner_record,
            self.hoop_force, self.hourglass_sum, self.hourglass_scale, hourglass,
            state.mass, self.on_axis, self.axisymmetric, out,
        )
        for boundary in self.boundaries:
            boundary.add_acceleration(state, out)

    def after_step(self, state) -> None:
        for boundary in self.boundaries:
            boundary.after_step(state, self.on_axis)

    def problem(self, state):
        if self.folded_count:
            particle = int(np.flatnonzero(self.folded)[0])
            return particle, "deformation gradient", "det F <= 0: the particles around it have changed order"
        return None

    def energy_terms(self, state):
        return {name: float(np.dot(state.mass, state.arrays[name])) for name in ("hourglass_heat", "viscous_heat")}


# ---------------------------------------------------------------------- compiled loops
@numba.njit(cache=True, inline="always")
def _row_part(offsets, mirror_start, row, part):
    """(start, stop, sign) of a row's direct pairs (part 0, sign 1) or of its mirror-image
    pairs (part 1, sign -1 on the R components)."""
    if part == 0:
        return offsets[row], mirror_start[row], 1.0
    return mirror_start[row], offsets[row + 1], -1.0


@numba.njit(cache=True, parallel=True, fastmath={"contract"})
def _deformation_gradient(position, offsets, mirror_start, neighbour, pair_weights, F_out):
    """F_i = sum_k (x_k - x_i) (x) G_ik over the pairs, the mirror images (from
    ``mirror_start`` on) at (-R, Z)."""
    G0, G1 = pair_weights[0], pair_weights[1]
    for i in numba.prange(position.shape[0]):
        f00 = f01 = f10 = f11 = 0.0
        xi0, xi1 = position[i, 0], position[i, 1]
        for part in range(2):
            start, stop, s = _row_part(offsets, mirror_start, i, part)
            for p in range(start, stop):
                k = neighbour[p]
                dx0 = s * position[k, 0] - xi0
                dx1 = position[k, 1] - xi1
                g0, g1 = G0[p], G1[p]
                f00 += dx0 * g0
                f01 += dx0 * g1
                f10 += dx1 * g0
                f11 += dx1 * g1
        F_out[i, 0, 0], F_out[i, 0, 1], F_out[i, 1, 0], F_out[i, 1, 1] = f00, f01, f10, f11


@numba.njit(cache=True, parallel=True, fastmath={"contract"})
def _kinematics(velocity, position, dt, offsets, mirror_start, neighbour, pair_weights, reference_moment,
                reference_sum, hourglass, reference_position, on_axis, axisymmetric, h0, rho0, F, Finv_out, Fdot_out,
                hoop_out, J_out, L_out, divergence_out, h_out, density_out, moment_out, sum_out, power_out, folded):
    """Per particle, in 2-D: Fdot, F advanced to ``F + dt Fdot`` (in place), F^-1, the hoop
    stretch, J, the physical velocity gradient L = Fdot F^-1 (with L_tt = Fdot_tt / F_tt),
    div U, rho_0 / J, h_0 times the smallest principal stretch and, with ``hourglass``, the
    sums over the pairs of w e (x) X, w e and w |e|^2 of the errors e_ik = Fdot_i X_ik - v_ik.
    They are expanded as Fdot M - A, Fdot S - B and Fdot:(Fdot M) - 2 Fdot:A + C with the
    reference sums M = sum w X (x) X, S = sum w X and the sums A = sum w v (x) X,
    B = sum w v, C = sum w |v|^2 taken in the same pass as Fdot. The pairs of a row from
    ``mirror_start`` on are mirror images, (R, Z) -> (-R, Z): the row is walked in its two
    parts, each with its sign. A particle with det F <= 0 is flagged in ``folded`` (its F is
    kept; the rest is computed with F = I, Fdot = 0, so that nothing downstream divides by
    zero before the run stops). Returns how many particles are folded."""
    n = velocity.shape[0]
    G0, G1, W, WX0, WX1 = pair_weights[0], pair_weights[1], pair_weights[2], pair_weights[3], pair_weights[4]
    count = 0
    for i in numba.prange(n):
        d00 = d01 = d10 = d11 = 0.0
        a00 = a01 = a10 = a11 = 0.0
        b0 = b1 = 0.0
        c_sum = 0.0
        vi0, vi1 = velocity[i, 0], velocity[i, 1]
        for part in range(2):
            start, stop, s = _row_part(offsets, mirror_start, i, part)
            for p in range(start, stop):
                k = neighbour[p]
                dv0 = s * velocity[k, 0] - vi0
                dv1 = velocity[k, 1] - vi1
                g0, g1 = G0[p], G1[p]
                d00 += dv0 * g0
                d01 += dv0 * g1
                d10 += dv1 * g0
                d11 += dv1 * g1
                if hourglass:
                    w, wx0, wx1 = W[p], WX0[p], WX1[p]
                    a00 += dv0 * wx0
                    a01 += dv0 * wx1
                    a10 += dv1 * wx0
                    a11 += dv1 * wx1
                    b0 += w * dv0
                    b1 += w * dv1
                    c_sum += w * (dv0 * dv0 + dv1 * dv1)
        f00 = F[i, 0, 0] + dt * d00
        f01 = F[i, 0, 1] + dt * d01
        f10 = F[i, 1, 0] + dt * d10
        f11 = F[i, 1, 1] + dt * d11
        F[i, 0, 0], F[i, 0, 1], F[i, 1, 0], F[i, 1, 1] = f00, f01, f10, f11
        det = f00 * f11 - f01 * f10
        folded[i] = False
        if not det > 0.0:
            folded[i] = True
            count += 1
            f00, f01, f10, f11 = 1.0, 0.0, 0.0, 1.0
            d00 = d01 = d10 = d11 = 0.0
            det = 1.0
        inv = 1.0 / det
        g00, g01, g10, g11 = f11 * inv, -f01 * inv, -f10 * inv, f00 * inv
        hoop = 1.0
        hoop_rate = 0.0
        if axisymmetric:
            if on_axis[i]:
                hoop = f00
                hoop_rate = d00
            else:
                hoop = position[i, 0] / reference_position[i, 0]
                hoop_rate = vi0 / reference_position[i, 0]
        Finv_out[i, 0, 0], Finv_out[i, 0, 1], Finv_out[i, 1, 0], Finv_out[i, 1, 1] = g00, g01, g10, g11
        Fdot_out[i, 0, 0], Fdot_out[i, 0, 1], Fdot_out[i, 1, 0], Fdot_out[i, 1, 1] = d00, d01, d10, d11
        hoop_out[i] = hoop
        J = det * hoop
        J_out[i] = J
        density_out[i] = rho0[i] / J
        L00 = d00 * g00 + d01 * g10
        L11 = d10 * g01 + d11 * g11
        L22 = hoop_rate / hoop if axisymmetric else 0.0
        L_out[i, 0, 0] = L00
        L_out[i, 0, 1] = d00 * g01 + d01 * g11
        L_out[i, 1, 0] = d10 * g00 + d11 * g10
        L_out[i, 1, 1] = L11
        L_out[i, 0, 2] = L_out[i, 1, 2] = L_out[i, 2, 0] = L_out[i, 2, 1] = 0.0
        L_out[i, 2, 2] = L22
        divergence_out[i] = L00 + L11 + L22
        # Smallest principal stretch: the smallest singular value of F.
        a2 = f00 * f00 + f10 * f10
        b2 = f01 * f01 + f11 * f11
        c2 = f00 * f01 + f10 * f11
        root = np.sqrt(0.25 * (a2 - b2) ** 2 + c2 * c2)
        h_out[i] = h0[i] * np.sqrt(max(0.5 * (a2 + b2) - root, 0.0))
        if hourglass:
            M00, M01 = reference_moment[i, 0, 0], reference_moment[i, 0, 1]
            M10, M11 = reference_moment[i, 1, 0], reference_moment[i, 1, 1]
            dm00 = d00 * M00 + d01 * M10
            dm01 = d00 * M01 + d01 * M11
            dm10 = d10 * M00 + d11 * M10
            dm11 = d10 * M01 + d11 * M11
            moment_out[i, 0, 0] = dm00 - a00
            moment_out[i, 0, 1] = dm01 - a01
            moment_out[i, 1, 0] = dm10 - a10
            moment_out[i, 1, 1] = dm11 - a11
            sum_out[i, 0] = d00 * reference_sum[i, 0] + d01 * reference_sum[i, 1] - b0
            sum_out[i, 1] = d10 * reference_sum[i, 0] + d11 * reference_sum[i, 1] - b1
            power_out[i] = (d00 * dm00 + d01 * dm01 + d10 * dm10 + d11 * dm11
                            - 2.0 * (d00 * a00 + d01 * a01 + d10 * a10 + d11 * a11) + c_sum)
    return count


@numba.njit(cache=True, parallel=True)
def _dissipation(density, sound_speed, smoothing_length, divergence, mass, V0, dt, bulk, linear, quadratic,
                 hourglass, coefficient, hourglass_power, hourglass_scale, viscous_pressure, viscous_heat,
                 hourglass_heat, heat):
    """The bulk viscous pressure q (`meshfree.dissipation.BulkViscosity`) and its heat
    ``-q div U / rho dt``; the hourglass factor c_i = V0_i mu_i, mu_i = coefficient rho_i
    c_i h_i (`HourglassViscosity`), and its heat ``c_i sum_k w_ik |e_ik|^2 dt / m_i``; the
    step's total specific heat into ``heat``."""
    for i in numba.prange(density.size):
        total = 0.0
        if bulk:
            q = bulk_viscous_pressure(density[i], sound_speed[i], smoothing_length[i], divergence[i], linear, quadratic)
            viscous_pressure[i] = q
            released = -q * divergence[i] / density[i] * dt
            viscous_heat[i] += released
            total += released
        if hourglass:
            scale = V0[i] * coefficient * density[i] * sound_speed[i] * smoothing_length[i]
            hourglass_scale[i] = scale
            hourglass_power[i] *= scale
            released = hourglass_power[i] * dt / mass[i]
            hourglass_heat[i] += released
            total += released
        heat[i] = total


@numba.njit(cache=True, parallel=True)
def _weighted_stress(deviatoric, pressure, viscous_pressure, Finv, hoop, J, V0, X0, on_axis, axisymmetric,
                     hourglass_moment, hourglass_scale, hourglass, Fdot, velocity, record, hoop_force):
    """Per particle, the record the force gather reads: V0 P (first Piola-Kirchhoff,
    P = J sigma F^-T, sigma with the pressure P + q) plus the hourglass term
    c_i sum_k w_ik e_ik (x) X_ik; c_i Fdot_i; c_i (Fdot_i X_i - v_i); c_i. The hoop Piola
    stress goes to ``hoop_force`` (off the axis) or into the RR entry (on the axis, where the
    hoop rate is dU_R/dR)."""
    n = Finv.shape[0]
    for i in numba.prange(n):
        total_pressure = pressure[i] + viscous_pressure[i]
        s00 = deviatoric[i, 0, 0] - total_pressure
        s01 = deviatoric[i, 0, 1]
        s10 = deviatoric[i, 1, 0]
        s11 = deviatoric[i, 1, 1] - total_pressure
        scale = V0[i] * J[i]
        g00, g01, g10, g11 = Finv[i, 0, 0], Finv[i, 0, 1], Finv[i, 1, 0], Finv[i, 1, 1]
        # P_aA = J sigma_ab (F^-1)_Ab
        p00 = scale * (s00 * g00 + s01 * g01)
        p01 = scale * (s00 * g10 + s01 * g11)
        p10 = scale * (s10 * g00 + s11 * g01)
        p11 = scale * (s10 * g10 + s11 * g11)
        c = hourglass_scale[i] if hourglass else 0.0
        if hourglass:
            p00 += c * hourglass_moment[i, 0, 0]
            p01 += c * hourglass_moment[i, 0, 1]
            p10 += c * hourglass_moment[i, 1, 0]
            p11 += c * hourglass_moment[i, 1, 1]
        hoop_force[i] = 0.0
        if axisymmetric:
            piola_hoop = J[i] * (deviatoric[i, 2, 2] - total_pressure) / hoop[i]
            if on_axis[i]:
                p00 += V0[i] * piola_hoop
            else:
                hoop_force[i] = V0[i] * piola_hoop / X0[i, 0]
        record[i, 0], record[i, 1], record[i, 2], record[i, 3] = p00, p01, p10, p11
        D00, D01, D10, D11 = Fdot[i, 0, 0], Fdot[i, 0, 1], Fdot[i, 1, 0], Fdot[i, 1, 1]
        record[i, 4], record[i, 5], record[i, 6], record[i, 7] = c * D00, c * D01, c * D10, c * D11
        record[i, 8] = c * (D00 * X0[i, 0] + D01 * X0[i, 1] - velocity[i, 0])
        record[i, 9] = c * (D10 * X0[i, 0] + D11 * X0[i, 1] - velocity[i, 1])
        record[i, 10] = c


@numba.njit(cache=True, parallel=True, fastmath={"contract"})
def _gather_forces(velocity, reference_position, transpose_offsets, transpose_mirror_start, transpose_owner,
                   transpose_weights, record, hoop_force, hourglass_sum, hourglass_scale, hourglass, mass, on_axis,
                   axisymmetric, out):
    """a_k = f_k / m_k with f_k = -sum_i (V0 P)_i G_ik - hoop + the hourglass terms
    w_ik c_i e_ik of each owner i - c_k sum_j w_kj e_kj, gathered over the transposed pairs
    (no write conflicts between threads). With the owner's record (`_weighted_stress`),
    c_i e_ik = c_i Fdot_i X_k - c_i v_k - c_i (Fdot_i X_i - v_i), with the R components of
    X_k, v_k and of the force negated (s = -1) where the owner sees k through its mirror
    image (the pairs from ``transpose_mirror_start`` on). The terms in X_k and v_k are
    constant over k's pairs, so the loop sums only the owners' factors:

        f_R = -sum s (V0 P G)_R + X_R sum w c Fdot_RR + X_Z sum s w c Fdot_RZ - v_R sum w c
              - sum s w c (Fdot X - v)_R
        f_Z = -sum (V0 P G)_Z + X_R sum s w c Fdot_ZR + X_Z sum w c Fdot_ZZ - v_Z sum w c
              - sum w c (Fdot X - v)_Z
    """
    n = mass.size
    G0, G1, W = transpose_weights[0], transpose_weights[1], transpose_weights[2]
    for k in numba.prange(n):
        stress0 = stress1 = 0.0
        rr = rz = zr = zz = 0.0  # sums of w c Fdot, with the signs above
        scale = 0.0  # sum of w c
        own0 = own1 = 0.0  # sums of w c (Fdot X - v), with the signs above
        for part in range(2):
            start, stop, s = _row_part(transpose_offsets, transpose_mirror_start, k, part)
            for t in range(start, stop):
                i = transpose_owner[t]
                g0, g1 = G0[t], G1[t]
                stress0 += s * (record[i, 0] * g0 + record[i, 1] * g1)
                stress1 += record[i, 2] * g0 + record[i, 3] * g1
                if hourglass:
                    w = W[t]
                    sw = s * w
                    rr += w * record[i, 4]
                    rz += sw * record[i, 5]
                    zr += sw * record[i, 6]
                    zz += w * record[i, 7]
                    scale += w * record[i, 10]
                    own0 += sw * record[i, 8]
                    own1 += w * record[i, 9]
        f0 = -stress0
        f1 = -stress1
        if hourglass:
            X0, X1 = reference_position[k, 0], reference_position[k, 1]
            f0 += X0 * rr + X1 * rz - velocity[k, 0] * scale - own0
            f1 += X0 * zr + X1 * zz - velocity[k, 1] * scale - own1
            f0 -= hourglass_scale[k] * hourglass_sum[k, 0]
            f1 -= hourglass_scale[k] * hourglass_sum[k, 1]
        if axisymmetric:
            f0 -= hoop_force[k]
            if on_axis[k]:
                f0 = 0.0
        out[k, 0] = f0 / mass[k]
        out[k, 1] = f1 / mass[k]
