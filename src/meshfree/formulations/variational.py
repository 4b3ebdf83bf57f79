"""Formulations of solid dynamics: how the basis, the kinematics and the internal forces fit
together in one step.

`VariationalSolid` is a Lagrangian, variationally consistent discretisation (Bonet & Lok
1999, Comput. Methods Appl. Mech. Engrg. 180:97; for SPH with a corrected gradient in the
total-Lagrangian form, Bonet & Kulasegaram 2000 and Ganzenmueller 2015, Comput. Methods Appl.
Mech. Engrg. 286:87). The basis is built on a reference configuration ``X`` (at time 0, and
again at every reference update, below), with mirror images across the symmetry axis and a
rigid anvil (`meshfree.formulations.reference`). With the gradient shape functions ``G_ik``
of that basis, at every step:

    F_i     = sum_k (x_k - x_i) (x) G_ik          deformation gradient since the reference
    Fdot_i  = sum_k (v_k - v_i) (x) G_ik          its rate;  L_i = Fdot_i F_i^-1
    F_tt    = R / R_0  (dR/dR_0 on the axis)      hoop stretch; J = det F_in-plane * F_tt
    rho_i   = rho_0,i / J_i                        mass balance from the reference density

The material turns ``L`` into the Cauchy stress ``sigma``; the first Piola-Kirchhoff stress is
``P = J sigma F^-T``. The internal power of the discrete body is

    W = sum_i V0_i P_i : Fdot_i,

a linear form in the particle velocities, and the internal force is its negative gradient,

    f_k = -dW/dv_k = -sum_i V0_i P_i G_ik   (- V0_k P_tt,k / R0_k along R, the hoop term),

the transpose of the gradient operator. The power of the internal forces therefore equals,
particle by particle, the stress power that feeds the material, and kinetic + stored +
dissipated energy is constant up to the time-integration error, whatever the (non-symmetric)
corrected gradient. Linear momentum along Z is conserved exactly, since sum_k G_ik = 0 (the
mirror images of an anvil carry its reaction). Free surfaces are natural boundaries of this
weak form (zero traction, no detection needed).

**Reference updates.** The stable time step follows the shortest distance a support has been
squeezed to, ``h_ref`` times the smallest principal stretch of F; as an impact face flattens it
falls without bound (Vidal, Bonet & Huerta 2007 state that total-Lagrangian SPH needs updates
of the reference configuration under severe distortion). When the principal stretch of F
farthest from 1 passes ``reference_update`` (0.8: a stretch below 0.8 or above 1.25), the
current configuration becomes the reference (`SolidWorkspace.update_reference`): positions,
volumes, densities, the basis with its mirrors and its pairs, F = I, and a smoothing length
``h_0`` times the largest principal stretch of the total deformation, so that the new round
support covers the particles that the deformation has moved apart. The material's state
(stress, plastic strain, temperature) is not the reference's and is kept. Changes of the
contact with a mirrored anvil update the reference too. docs/taylor.md gives the measurements
behind these choices.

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
  gradient of ``D = 1/2 sum_i V0_i mu_i sum_j w_ij |e_ij|^2 / (|X_ij|^2 + h_i^2 / 100)`` with
  respect to the velocities; it removes ``2 D`` exactly, which is put back as heat.
- `BulkViscosity`: a viscous pressure on volumetric compression, part of sigma, so that its
  work is in the stress power; it is deposited as heat.

**Dimensions and bodies.** The formulation is the same in planar geometry of 1, 2 or 3
dimensions (the in-plane block is then D x D and there is no hoop term) and in axisymmetric
geometry. Its loops are written once, as the template `meshfree.formulations._solid_loops`,
specialised per dimension and geometry (`solid_loops`). Up to three mirror planes (the axis,
planes of symmetry, an anvil; one normal to each axis) give the reference its images. With
several bodies (the field ``body``, `meshfree.bodies`) the pairs join particles of one body
only, so bodies meet only through a contact between them.

The step runs in four compiled loops over the particles, each parallel and on buffers kept
in the `SolidWorkspace` (no array of the particle count is allocated per step):

1. ``kinematics``: F, F^-1, Fdot, J, L, the density and smoothing length, div U and the
   hourglass sums, in one pass over each particle's reference pairs;
2. the material's own update (`meshfree.materials`), compiled for the built-in ones;
3. ``_dissipation``: the bulk viscous pressure, the hourglass factor and the heat they
   release; ``weighted_stress``: the weighted Piola stress ``V0 P`` per particle;
4. ``gather_forces``: the internal force over the transposed pairs (no write conflicts),
   with the hourglass errors of each pair recomputed rather than stored.
"""

from __future__ import annotations

import numba
import numpy as np
from attrs import define, field, frozen, validators

from ..boundaries import RigidAnvil
from ..dissipation import BulkViscosity, HourglassViscosity, bulk_viscous_pressure
from ..geometry import Geometry
from ..integrators import kinetic_energy
from ..materials import Kinematics, Material
from ..specialise import specialised
from ._solid_loops import record_width
from .base import Formulation, Workspace
from .reference import MAX_PLANES, part_tables, reference_pairs

__all__ = ["VariationalSolid", "SolidWorkspace", "ReferenceNotAtRest", "REFERENCE_TOLERANCE", "solid_loops"]

#: Largest deviation of F from the identity (largest entry of ``abs(F - I)``) accepted in the
#: reference configuration (round-off of a consistent basis is 1e-12; SPH's at a free surface
#: is of order 0.1-1).
REFERENCE_TOLERANCE = 1e-6

#: At a reference update, the length a signal may cross in a step is shortened where a
#: particle's operator (``h operator_stiffness``) is stiffer than the stiffest of the
#: initial lattice, in proportion (measured: letting it reach twice that, which the initial
#: lattice alone would bear up to a Courant number of 0.4, made an 800 m/s rod gain energy),
#: and the particle is detached where it is more than this many times as stiff
#: (`reference.reference_pairs`).
DETACHING_STIFFNESS = 2.0

#: Steps a change of contact with a mirrored anvil may wait for the images to be rebuilt
#: (docs/taylor.md, "The anvil"): a lift-off wave over a few steps is one update instead of
#: one a particle.
CONTACT_BATCH_STEPS = 10


class ReferenceNotAtRest(ValueError):
    """The basis does not give F = I on the reference positions: the body would not be at
    rest in its reference configuration."""


def _stretch_threshold(instance, attribute, value):
    if value is not None and not (isinstance(value, float) and 0.0 < value < 1.0):
        raise ValueError(f"{type(instance).__name__}.reference_update is the principal stretch (a ratio in (0, 1)) "
                         f"beyond which the reference is updated, or None for never; got {value!r}")


def _optional_float(value):
    if value is False:  # a scene file's way to write None
        return None
    if value is None or isinstance(value, bool):
        return value
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


@frozen(kw_only=True)
class VariationalSolid(Formulation):
    """The Lagrangian, variationally consistent solid formulation (module docstring).

    Parameters
    ----------
    hourglass : the hourglass viscosity (None: off).
    bulk_viscosity : the volumetric viscous pressure (None: off).
    reference_update : the principal stretch of F since the reference, as a ratio in (0, 1)
        (a stretch s > 1 counts as 1 / s), beyond which the current configuration becomes the
        reference; None (or False, as a scene file writes it): never (the reference is then
        updated only where a mirrored anvil's contact changes). Default 0.8 (docs/taylor.md,
        "Reference updates"); a gas body is not updated (docs/gas-piston.md).
    """

    hourglass: HourglassViscosity | None = field(
        factory=HourglassViscosity, validator=validators.optional(validators.instance_of(HourglassViscosity))
    )
    bulk_viscosity: BulkViscosity | None = field(
        factory=BulkViscosity, validator=validators.optional(validators.instance_of(BulkViscosity))
    )
    reference_update: float | None = field(default=0.8, converter=_optional_float, validator=_stretch_threshold)

    @property
    def reads(self) -> frozenset[str]:
        return frozenset({"position", "velocity", "mass", "density", "smoothing_length", "pressure", "sound_speed"})

    @property
    def writes(self) -> frozenset[str]:
        return frozenset({"acceleration", "density", "smoothing_length", "hourglass_heat", "viscous_heat"})

    @property
    def evolves(self) -> frozenset[str]:
        return frozenset({"position", "velocity"})

    #: Fields this formulation sets itself at time 0 (no initial value needed).
    provides = frozenset({"hourglass_heat", "viscous_heat"})
    #: Used where the state carries them: the body of each particle, whose reference pairs
    #: join particles of one body only (`meshfree.bodies`), and the deviatoric stress (a gas
    #: has none, and its stress is the pressure alone: `meshfree.materials.LagrangianGas`).
    accepts = frozenset({"body", "deviatoric_stress"})
    #: `SolidWorkspace` calls these; not ``adjust_stress``: the force is the transpose of the
    #: stress power, whose surfaces are traction free with no condition (module docstring).
    calls_hooks = frozenset({"initialise", "constrain_velocity", "add_acceleration", "after_step", "energy_terms",
                             "mirror_plane", "apply_friction"})

    def hook_hint(self, boundary):
        if "adjust_stress" in boundary.needs_hooks and not boundary.needs_hooks - {"adjust_stress"}:
            return (f"; {self.name}'s free surfaces are traction free without a boundary (the force is the "
                    f"transpose of the stress power): remove it")
        if "adjust_stress" in boundary.needs_hooks:
            return "; give it mirror=True (the contact held by mirror images) where it offers that"
        return ""

    def check(self, *, material, boundaries, smoother, geometry):
        problems = []
        if smoother is not None:
            problems.append(f"{type(smoother).__name__} (smoother): {self.name} is stabilised by its hourglass and bulk "
                            f"viscosities, whose heat it counts; it takes no smoother")
        planar = geometry.radial_axis is None and geometry.dim in (1, 2, 3)
        axisymmetric = geometry.radial_axis == 0 and geometry.curved_directions == 1 and geometry.dim == 2
        if not (planar or axisymmetric):
            problems.append(f"{self.name} is written for planar geometry in 1, 2 or 3 dimensions and for "
                            f"axisymmetric geometry, not {geometry.name} in {geometry.dim}-D")
        anvils = [boundary for boundary in boundaries if isinstance(boundary, RigidAnvil)]
        if len(anvils) > 1:
            problems.append(f"{self.name} takes one mirrored anvil, got {len(anvils)}")
        mirrors = [boundary for boundary in boundaries if "mirror_plane" in boundary.needs_hooks
                   or getattr(boundary, "mirror", False)]
        axes = [getattr(boundary, "axis", geometry.radial_axis) for boundary in mirrors]
        if len(mirrors) > MAX_PLANES or len(set(axes)) < len(axes):
            problems.append(f"{self.name} mirrors across at most {MAX_PLANES} planes, one normal to each axis; got "
                            f"{', '.join(f'{boundary!r}' for boundary in mirrors)}")
        for boundary in anvils:
            if geometry.radial_axis is not None and boundary.axis == geometry.radial_axis:
                problems.append(f"{boundary!r}: an anvil normal to the radial axis of {geometry.name} geometry")
        if "specific_energy" in material.reads and "specific_energy" not in material.evolves:
            problems.append(f"{material.name} (material) reads 'specific_energy', which {self.name} does not advance "
                            f"(it leaves the energy balance to the material): the energy would stay at its initial "
                            f"value; use a material that advances it (lagrangian_gas for a gas)")
        return problems

    def workspace(self, state, *, geometry, basis, material, boundaries, smoother) -> "SolidWorkspace":
        """The reference configuration: the basis on the initial positions (with mirror
        images across the axis and the anvil where the boundaries ask for them), the
        transposed pair lists of the force gather, and the buffers reused at every step."""
        return SolidWorkspace.build(self, state, geometry, basis, material, boundaries)


@define(kw_only=True, eq=False)
class SolidWorkspace(Workspace):
    """What `VariationalSolid` keeps between steps: the reference configuration, its basis
    and pair structure (`meshfree.formulations.reference`), and the per-step arrays
    (overwritten in place every step)."""

    formulation: VariationalSolid
    geometry: Geometry
    material: Material
    boundaries: tuple
    basis: object
    real_count: int
    on_axis: np.ndarray
    reference_position: np.ndarray
    reference_volume: np.ndarray  # V0 = m / rho at the reference (ring volumes)
    reference_density: np.ndarray
    reference_smoothing_length: np.ndarray
    #: The smoothing lengths at time 0 (a reference update scales them by the total stretch).
    initial_smoothing_length: np.ndarray
    # The pair lists are unsigned (uint64 bounds, uint32 indices) so that the compiled loops
    # index without the negative-index test (a fifth of a pair's time on one thread).
    #: The particles with pairs. A particle detached at a reference update (its support could
    #: not carry a basis, `reference.reference_pairs`) has none, is no one's neighbour, keeps
    #: its kinematics (F, J, density) and stress, takes no internal force and flies on.
    attached: np.ndarray
    #: Per particle, the norm of its row and column of the gradient [1/m]
    #: (`reference._operator_stiffness`), and the length a signal may cross in a step at the
    #: reference (`stable_length`): h_ref, or less where the operator is stiffer than the
    #: stiffest particle of the initial lattice (``stiffness_scale``, the largest
    #: ``h operator_stiffness`` at time 0).
    operator_stiffness: np.ndarray
    stable_length_reference: np.ndarray
    stiffness_scale: float
    row_bounds: np.ndarray  # (n, 5) uint64: the four parts of each row (`reference`)
    neighbour: np.ndarray  # (pairs,) uint32: the real particle k of each pair (an image's source)
    # (2 d + 1, pairs), one row per quantity, so that each streams contiguously: G_ik of the
    # reference basis (one row per coordinate), w_ik, and w_ik X_ik (one row per coordinate)
    # (w_ik = kernel weight / (|X_ik|^2 + h^2 / 100), normalised).
    pair_weights: np.ndarray
    hourglass_reference_moment: np.ndarray  # (n, d, d): sum_k w_ik X_ik (x) X_ik
    hourglass_reference_sum: np.ndarray  # (n, d): sum_k w_ik X_ik
    # The same pairs ordered by neighbour (the transpose), for the force gather.
    transpose_bounds: np.ndarray  # (n, 5) uint64
    transpose_owner: np.ndarray  # uint32: the owner i of each pair
    transpose_weights: np.ndarray  # (d + 1, pairs): G_ik and w_ik of each transposed pair
    # The image of a source in part p is sign[p] x + shift[p] (velocity sign[p] v).
    part_sign: np.ndarray
    part_shift: np.ndarray
    # Per-step results (buffers).
    deformation_gradient: np.ndarray
    inverse_deformation: np.ndarray
    deformation_rate: np.ndarray  # Fdot (in-plane block)
    hoop_stretch: np.ndarray
    volume_ratio: np.ndarray
    velocity_gradient: np.ndarray  # (n, 3, 3) physical L
    divergence: np.ndarray
    #: The length a signal may cross in a step (the time step, `CourantTimeStep`): the stable
    #: length at the reference times the smallest principal stretch of F.
    stable_length: np.ndarray
    hourglass_moment: np.ndarray  # (n, d, d): sum_k w_ik e_ik (x) X_ik
    hourglass_sum: np.ndarray  # (n, d): sum_k w_ik e_ik
    hourglass_power: np.ndarray  # sum_k w_ik |e_ik|^2, then times V0 mu
    hourglass_scale: np.ndarray  # c_i = V0_i mu_i (zero until the first step's dissipation)
    #: (n, 2 D^2 + D + 1), per particle: V0 P (+ hourglass), c Fdot, c (Fdot X - v), c, from
    #: the offsets `meshfree.formulations._solid_loops.record_offsets`.
    owner_record: np.ndarray
    hoop_force: np.ndarray
    viscous_pressure: np.ndarray
    heat: np.ndarray  # specific heat released in the step [J/kg]
    folded: np.ndarray
    #: The deformation from the initial configuration to the current reference (in-plane
    #: block and hoop stretch): the total is F times it (`total_deformation`).
    previous_deformation: np.ndarray
    previous_hoop_stretch: np.ndarray
    #: The contact marks (``in_contact``) the anvil's images were built with, or None when no
    #: boundary mirrors a contact: a change of contact updates the reference.
    mirrored_contact: np.ndarray | None = None
    #: Whether a boundary writes positions other than by a contact change (which updates the
    #: reference): then F is summed over the positions every step instead of advanced by
    #: dt Fdot (`prepare`).
    positions_moved_by_boundaries: bool = False
    #: The positions F was last made consistent with outside a run (at time 0, at the end of
    #: a run, after a restore): `begin_run` sums F again where the positions differ.
    position_between_runs: np.ndarray | None = None
    folded_count: int = 0
    #: The principal stretch of F (since the reference) farthest from 1, over the particles,
    #: as a ratio <= 1 (a stretch s > 1 counts as 1 / s).
    least_stretch: float = 1.0
    #: The drift of the step under way (`prepare`), for the kinetic energy of an update.
    step_dt: float = 0.0
    #: (step, time [s], energy jump [J]) of every reference update, and the jumps' sum.
    reference_updates: list = field(factory=list)
    reference_energy_jump: float = 0.0
    #: Kinetic energy [J] removed by the contact conditions of a mirrored anvil, and the
    #: impulse [kg m/s] of those conditions (the momentum their velocity resets changed).
    removed_energy: dict = field(factory=dict)
    constraint_impulse: np.ndarray | None = None
    #: Buffers of the anvil's friction (`RigidAnvil.apply_friction`), made at its first use.
    friction_step_heat: np.ndarray | None = None
    friction_impulse: np.ndarray | None = None
    #: The step at which a change of contact with the anvil began to wait for its rebuild,
    #: or None.
    contact_pending_since: int | None = None
    kinematics: Kinematics | None = None
    #: The loops of a step, specialised for the geometry (`solid_loops`).
    loops: object = None
    #: The zero deviatoric stress of a state that carries none (`_deviatoric_stress`).
    no_deviatoric_stress: np.ndarray | None = None
    #: The body index of each particle (`meshfree.bodies`), or None for one body: the pairs
    #: join particles of one body only.
    body: np.ndarray | None = None
    #: The processes that build the reference's pairs together at an update, each holding
    #: the whole body (`reference_pairs`'s ``communicator``; set by `meshfree.parallel` for
    #: its updates), or None: this process alone.
    update_communicator: object = None
    #: This process's block of the pairs (`meshfree.formulations.reference.BlockPairs`) where
    #: they were built together (then ``neighbour``, ``pair_weights``, ``transpose_owner`` and
    #: ``transpose_weights`` are None, and the bounds are the whole body's), else None.
    pair_block: object = None

    @classmethod
    def build(cls, formulation, state, geometry, basis, material, boundaries):
        n, dim = state.position.shape
        on_axis = geometry.on_axis(state.position, state.smoothing_length)
        for boundary in boundaries:
            boundary.initialise(state, on_axis)
        planes = _mirror_planes(boundaries, state, geometry, on_axis)
        smoothing_length = state.smoothing_length.copy()
        body = np.array(state.body) if "body" in state else None
        pairs = reference_pairs(state.position, state.mass / state.density, smoothing_length, geometry, basis, planes,
                                body=body)
        sign, shift = part_tables(planes, dim)
        stiffness_scale = float(np.max(smoothing_length * pairs["operator_stiffness"]))
        mirrored_contact = (np.array(state.in_contact)
                            if any(plane.covered is not None for plane in planes) else None)
        workspace = cls(
            formulation=formulation, geometry=geometry, material=material, boundaries=tuple(boundaries),
            basis=basis, real_count=n, on_axis=on_axis,
            reference_position=state.position.copy(), reference_volume=state.mass / state.density,
            reference_density=state.density.copy(), reference_smoothing_length=smoothing_length,
            initial_smoothing_length=smoothing_length.copy(), **pairs, part_sign=sign, part_shift=shift,
            stiffness_scale=stiffness_scale, stable_length_reference=smoothing_length.copy(), stable_length=np.zeros(n),
            deformation_gradient=np.zeros((n, dim, dim)), inverse_deformation=np.zeros((n, dim, dim)),
            deformation_rate=np.zeros((n, dim, dim)), hoop_stretch=np.ones(n), volume_ratio=np.ones(n),
            velocity_gradient=np.zeros((n, 3, 3)), divergence=np.zeros(n),
            hourglass_moment=np.zeros((n, dim, dim)), hourglass_sum=np.zeros((n, dim)), hourglass_power=np.zeros(n),
            hourglass_scale=np.zeros(n), owner_record=np.zeros((n, record_width(dim))), hoop_force=np.zeros(n),
            viscous_pressure=np.zeros(n), heat=np.zeros(n), folded=np.zeros(n, dtype=np.bool_),
            previous_deformation=np.broadcast_to(np.eye(dim), (n, dim, dim)).copy(), previous_hoop_stretch=np.ones(n),
            mirrored_contact=mirrored_contact, constraint_impulse=np.zeros(dim), body=body,
            positions_moved_by_boundaries=any("position" in boundary.writes and not _mirrors_contact(boundary)
                                              for boundary in boundaries),
        )
        workspace.loops = solid_loops(dim, workspace.axisymmetric)
        full = workspace.velocity_gradient
        workspace.kinematics = Kinematics(velocity_gradient=full[:, :dim, :dim], full_velocity_gradient=full,
                                          divergence=workspace.divergence, on_axis=on_axis)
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
    def constrain_velocity(self, state, kick=0.0) -> None:
        state, on_axis = self.boundary_view(state)
        for boundary in self.boundaries:
            if "apply_friction" in boundary.needs_hooks:
                self._friction(state, boundary, kick)
            removed = boundary.constrain_velocity(state, on_axis)
            if getattr(boundary, "removes_kinetic_energy", False):
                self._account_removal("the anvil's contact condition", boundary.axis, removed)

    def _friction(self, state, anvil, kick) -> None:
        """A contact's friction over this kick (`RigidAnvil.apply_friction`,
        `meshfree.contacts.Contact.apply_friction`), its heat deposited in the particles in
        contact and its impulse in `constraint_impulse`."""
        if self.friction_step_heat is None or self.friction_step_heat.size != state.particle_count:
            self.friction_step_heat = np.zeros(state.particle_count)
            self.friction_impulse = np.zeros(self.constraint_impulse.size)
        if anvil.apply_friction(state, kick, self.friction_step_heat, self.friction_impulse):
            self.material.deposit_heat(state, self.friction_step_heat)
            self.constraint_impulse += self.friction_impulse

    def _account_removal(self, name, axis, removed) -> None:
        """The kinetic energy [J] a contact condition removed (a line of the energy account)
        and the momentum it changed along ``axis`` (its impulse, `constraint_impulse`)."""
        energy, momentum = removed
        if energy:
            self.removed_energy[name] = self.removed_energy.get(name, 0.0) + energy
            self.constraint_impulse[axis] -= momentum

    def prepare(self, state, dt=None) -> None:
        """F, Fdot, L, J at the current positions and velocities; density rho_0 / J and the
        smoothing length h_ref times the smallest principal stretch (the closest a neighbour
        can now be, which sets the stable time step); the raw hourglass errors.

        ``dt`` is the drift since the last call (the positions moved by dt U): F then advances
        as ``F + dt Fdot``, which is the sum over the new positions, ``sum_k x_ik (x) G_ik``
        with ``x_ik`` moved by ``dt v_ik``, to round-off (the sum is linear in the positions),
        and the pair loop reads the velocities alone. With ``dt=None`` (time 0, positions set
        by hand), or where a boundary writes positions, F is summed over the positions.
        Positions moved by hand between two runs are found by `begin_run`."""
        self.step_dt = 0.0 if dt is None else float(dt)
        if dt is None or self.positions_moved_by_boundaries:
            self.loops.deformation_gradient(state.position, self.row_bounds, self.neighbour, self.pair_weights,
                                            self.part_sign, self.part_shift, self.deformation_gradient)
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

    def _on_axis_bytes(self) -> np.ndarray:
        """The on-axis flags as the loops read them: a ``uint8`` view (the module docstring of
        `meshfree.formulations._solid_loops` says why)."""
        return self.on_axis.view(np.uint8)

    def _deviatoric_stress(self, state) -> np.ndarray:
        """The state's deviatoric stress, or where it carries none (a gas) zeros: one (3, 3)
        block seen by every particle (a view of stride 0, no array of the particle count)."""
        if "deviatoric_stress" in state:
            return state.deviatoric_stress
        if self.no_deviatoric_stress is None or self.no_deviatoric_stress.shape[0] != state.particle_count:
            self.no_deviatoric_stress = np.broadcast_to(np.zeros((1, 3, 3)), (state.particle_count, 3, 3))
        return self.no_deviatoric_stress

    def _kinematics(self, state, dt) -> None:
        self.folded_count, self.least_stretch = self.loops.kinematics(
            state.velocity, state.position, dt, self.row_bounds, self.neighbour, self.pair_weights, self.part_sign,
            self.hourglass_reference_moment, self.hourglass_reference_sum, self.formulation.hourglass is not None,
            self.reference_position, self._on_axis_bytes(), self.reference_smoothing_length,
            self.stable_length_reference, self.reference_density, self.deformation_gradient, self.inverse_deformation,
            self.deformation_rate, self.hoop_stretch, self.volume_ratio, self.velocity_gradient, self.divergence,
            state.smoothing_length, self.stable_length, state.density, self.hourglass_moment, self.hourglass_sum,
            self.hourglass_power, self.folded,
        )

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
        self.loops.weighted_stress(
            self._deviatoric_stress(state), state.pressure, self.viscous_pressure, self.inverse_deformation,
            self.hoop_stretch, self.volume_ratio, self.reference_volume, self.reference_position,
            self._on_axis_bytes(), self.hourglass_moment, self.hourglass_scale, hourglass, self.deformation_rate,
            state.velocity, self.row_bounds, self.owner_record, self.hoop_force,
        )
        self.loops.gather_forces(
            state.velocity, self.reference_position, self.transpose_bounds, self.transpose_owner,
            self.transpose_weights, self.part_sign, self.part_shift, self.owner_record, self.hoop_force,
            self.hourglass_sum, self.hourglass_scale, hourglass, state.mass, self._on_axis_bytes(), out,
        )
        self.add_boundary_accelerations(state, out)

    def after_step(self, state) -> None:
        """The boundaries' end-of-step changes (an anvil's releases and re-contacts, whose
        kinetic energy is accounted), then a reference update where the deformation since the
        reference has passed ``reference_update`` or the anvil's contact has changed."""
        if self.axisymmetric and not self.attached.all():
            # A detached ring that reaches the axis passes through it: it comes out on the other
            # side, which is itself at -R with -U_R.
            _through_the_axis(state.position, state.velocity, self.attached)
        removing = self.mirrored_contact is not None
        view, on_axis = self.boundary_view(state)
        for boundary in self.boundaries:
            removed = boundary.after_step(view, on_axis)
            if getattr(boundary, "removes_kinetic_energy", False):
                self._account_removal("the anvil's re-contacts", boundary.axis, removed)
        threshold = self.formulation.reference_update
        distorted = threshold is not None and self.least_of_all(self.least_stretch) < threshold
        contact_changed = False
        if removing:
            # A change of contact waits up to CONTACT_BATCH_STEPS steps for the images, so that
            # a face that lifts off or lands over a few steps is rebuilt once rather than once
            # a particle (meanwhile a released particle keeps its images, and a landed one is
            # held on the plane without them).
            if self.contact_pending_since is None and self.any_of_all(
                    _contact_changed(view.in_contact, self.mirrored_contact[:view.particle_count])):
                self.contact_pending_since = state.step
            contact_changed = (self.contact_pending_since is not None
                               and state.step - self.contact_pending_since >= CONTACT_BATCH_STEPS)
        eroded = False
        if self.folded_count and "damage" in state:
            # Failed material whose neighbourhood folds is eroded: detached, it flies on as a
            # fragment. (Failed material is not eroded otherwise: it carries its compressive
            # pressure, and removing it under pressure would hand its neighbours the force of a
            # stress that no longer has a body, measured to make more energy than the impact.)
            eroded = _erode_folded(self.folded, state.damage, self.attached)
        eroded = self.any_of_all(eroded)
        if ((distorted or contact_changed or eroded)
                and not self.any_of_all(_any_unfailed_fold(self.folded, self.attached))
                and not self.any_of_all(not _physical(state.position, state.density, state.smoothing_length))):
            self.update_reference(state)  # (a state gone non-physical is the health check's to report)

    def least_of_all(self, value: float) -> float:
        """The least of ``value`` over every process that holds a part of the body: here the
        value itself (one process holds it all; `meshfree.parallel` reduces it)."""
        return value

    def any_of_all(self, flag) -> bool:
        """Whether ``flag`` holds on any process that holds a part of the body (`least_of_all`)."""
        return bool(flag)

    def update_reference(self, state) -> None:
        """Make the current configuration the reference (module docstring): positions, ring
        volumes ``m / rho``, densities and smoothing lengths become the reference ones, the
        basis and its pairs (with the mirror images of the current contact) are built on
        them, and F restarts from the identity; the deformation up to now is kept in
        ``previous_deformation`` (`total_deformation`). The stress, the plastic strain, the
        temperature and every other field of the state are left as they are: they are the
        material's, not the reference's. The force at the end of the step is taken again on
        the new basis, so that the next step's kick is the gradient of the new stress power;
        the change this makes to the kinetic energy (synchronised with the positions, as the
        central-difference scheme does) is the update's energy jump, counted in
        ``reference_energy_jump`` and left in the energy account's error."""
        half_step = 0.5 * self.step_dt
        self.take_reference(state)
        before = kinetic_energy(state, half_step)
        self.restart_on_reference(state)
        self.record_update(state, kinetic_energy(state, half_step) - before)

    def take_reference(self, state) -> None:
        """The first half of `update_reference`: the reference arrays and their pairs (with
        ``update_communicator``, the pairs in blocks, `pair_block`), F the identity."""
        dim = self.deformation_gradient.shape[1]
        self.loops.compose(self.deformation_gradient, self.hoop_stretch, self.previous_deformation,
                           self.previous_hoop_stretch)
        self.reference_smoothing_length[...] = self.initial_smoothing_length * _largest_stretch(self.previous_deformation)
        self.reference_position[...] = state.position
        self.reference_volume[...] = state.mass / state.density
        self.reference_density[...] = state.density
        self._build_pairs(state)
        self.deformation_gradient[...] = np.eye(dim)

    def restart_on_reference(self, state) -> None:
        """The second half of `update_reference`, on a new reference (F the identity): the
        kinematics and the force on it."""
        self._kinematics(state, 0.0)
        hourglass = self.formulation.hourglass
        if hourglass is not None:
            _hourglass_scale(self.reference_volume, hourglass.coefficient, state.density, state.sound_speed,
                             state.smoothing_length, self.hourglass_scale)
        self.acceleration(state, state.acceleration)

    def record_update(self, state, jump: float) -> None:
        """Count an update and its energy ``jump`` [J] (`update_reference`)."""
        self.reference_energy_jump += jump
        self.reference_updates.append((int(state.step), float(state.time), float(jump)))

    def _build_pairs(self, state) -> None:
        """The basis and pair structure on the reference arrays, with the images of the
        current contact."""
        planes = _mirror_planes(self.boundaries, state, self.geometry, self.on_axis)
        pairs = reference_pairs(self.reference_position, self.reference_volume, self.reference_smoothing_length,
                                self.geometry, self.basis, planes, attached=self.attached, detach=True,
                                largest_stiffness=DETACHING_STIFFNESS * self.stiffness_scale, body=self.body,
                                communicator=self.update_communicator)
        for name, value in pairs.items():
            setattr(self, name, value)
        with np.errstate(divide="ignore"):
            self.stable_length_reference[...] = np.minimum(self.reference_smoothing_length,
                                                           self.stiffness_scale / self.operator_stiffness)
        self.part_sign, self.part_shift = part_tables(planes, self.reference_position.shape[1])
        if self.mirrored_contact is not None:
            self.mirrored_contact[...] = state.in_contact
        self.contact_pending_since = None

    def total_deformation(self) -> tuple[np.ndarray, np.ndarray]:
        """(F, F_tt) from the initial configuration: the in-plane block and the hoop
        stretch, F since the last reference times the deformation before it."""
        total = np.einsum("nij,njk->nik", self.deformation_gradient, self.previous_deformation)
        return total, self.hoop_stretch * self.previous_hoop_stretch

    def problem(self, state):
        if self.folded_count and _any_unfailed_fold(self.folded, self.attached):
            particle = int(np.flatnonzero(self.folded & self.attached)[0])
            return particle, "deformation gradient", "det F <= 0: the particles around it have changed order"
        return None

    def energy_terms(self, state):
        terms = {name: float(np.dot(state.mass, state.arrays[name])) for name in ("hourglass_heat", "viscous_heat")}
        terms.update({f"removed by {name}": value for name, value in self.removed_energy.items()})
        return terms

    # ------------------------------------------------------------------ checkpoints
    def memory(self) -> dict:
        """`Workspace.memory`, F (advanced from step to step, `prepare`), the reference
        configuration (which updates change), the deformation before it, the contact its
        images were built with, and the accounts of the updates and of the anvil."""
        memory = {
            **super().memory(), "deformation_gradient": np.array(self.deformation_gradient),
            "reference_position": np.array(self.reference_position), "reference_volume": np.array(self.reference_volume),
            "reference_density": np.array(self.reference_density),
            "reference_smoothing_length": np.array(self.reference_smoothing_length),
            "previous_deformation": np.array(self.previous_deformation),
            "previous_hoop_stretch": np.array(self.previous_hoop_stretch),
            "reference_updates": [list(update) for update in self.reference_updates],
            "reference_energy_jump": self.reference_energy_jump, "removed_energy": dict(self.removed_energy),
            "constraint_impulse": np.array(self.constraint_impulse),
            "contact_pending_since": -1 if self.contact_pending_since is None else int(self.contact_pending_since),
            "attached": np.array(self.attached),
        }
        if self.mirrored_contact is not None:
            memory["mirrored_contact"] = np.array(self.mirrored_contact)
        return memory

    def restore_memory(self, state, memory) -> None:
        for name in ("reference_position", "reference_volume", "reference_density", "reference_smoothing_length",
                     "previous_deformation", "previous_hoop_stretch"):
            getattr(self, name)[...] = memory[name]
        self.reference_updates = [(int(step), float(time), float(jump)) for step, time, jump in memory["reference_updates"]]
        self.reference_energy_jump = float(memory["reference_energy_jump"])
        self.removed_energy = {name: float(value) for name, value in memory["removed_energy"].items()}
        self.constraint_impulse[...] = memory["constraint_impulse"]
        self.attached[...] = memory["attached"]
        if self.reference_updates:
            # The pairs as the last update built them: on the reference positions, with the
            # images of the contact it saw.
            now = {"position": np.array(state.position)}
            state.position[...] = self.reference_position
            if self.mirrored_contact is not None:
                now["in_contact"] = np.array(state.in_contact)
                state.in_contact[...] = memory["mirrored_contact"]
            self._build_pairs(state)
            for name, values in now.items():
                state.arrays[name][...] = values
        pending = int(memory["contact_pending_since"])
        self.contact_pending_since = None if pending < 0 else pending
        self.deformation_gradient[...] = memory["deformation_gradient"]
        self.position_between_runs[...] = state.position
        self._kinematics(state, 0.0)
        self.divergence[...] = memory["divergence"]
        self.on_axis[...] = memory["on_axis"]


def _any_unfailed_fold(folded, attached) -> bool:
    """Whether a particle with pairs has det F <= 0 (a failed one is eroded instead)."""
    return bool(np.any(folded & attached))


def _mirrors_contact(boundary) -> bool:
    """Whether ``boundary`` is an anvil in contact by mirror images (its position writes are
    re-contacts, each of which updates the reference)."""
    return isinstance(boundary, RigidAnvil) and boundary.mirror


def _mirror_planes(boundaries, state, geometry, on_axis) -> list:
    """The mirror planes the boundaries ask for: the symmetry axis first, then an anvil."""
    planes = [plane for boundary in boundaries
              if (plane := boundary.mirror_plane(state, geometry, on_axis)) is not None]
    planes.sort(key=lambda plane: plane.covered is not None)
    return planes


def _largest_stretch(F) -> np.ndarray:
    """The largest singular value of each D x D block of F (closed form in 2-D)."""
    if F.shape[1] != 2:
        return np.linalg.svd(F, compute_uv=False).max(axis=1)
    a2 = F[:, 0, 0] ** 2 + F[:, 1, 0] ** 2
    b2 = F[:, 0, 1] ** 2 + F[:, 1, 1] ** 2
    c2 = F[:, 0, 0] * F[:, 0, 1] + F[:, 1, 0] * F[:, 1, 1]
    return np.sqrt(0.5 * (a2 + b2) + np.sqrt(0.25 * (a2 - b2) ** 2 + c2 * c2))


# ---------------------------------------------------------------------- compiled loops
def solid_loops(dim: int, axisymmetric: bool = False):
    """The step's loops in ``dim`` dimensions, planar or (2-D) axisymmetric: the template
    `meshfree.formulations._solid_loops` specialised for that geometry (`meshfree.specialise`)."""
    if dim not in (1, 2, 3):
        raise ValueError(f"the variational solid's loops exist in 1, 2 and 3 dimensions, got {dim!r}")
    if axisymmetric and dim != 2:
        raise ValueError(f"axisymmetric geometry has 2 coordinates (R, Z), got {dim!r}")
    return specialised("meshfree.formulations._solid_loops",
                       (("DIMENSION", int(dim)), ("AXISYMMETRIC", bool(axisymmetric))))


@numba.njit(cache=True)
def _contact_changed(in_contact, mirrored):
    """Whether the contact differs from the one the images were built with."""
    for i in range(in_contact.size):
        if in_contact[i] != mirrored[i]:
            return True
    return False


@numba.njit(cache=True)
def _physical(position, density, smoothing_length):
    """Whether the positions are finite and the densities and smoothing lengths positive and
    finite (a reference can be built on them)."""
    for i in range(density.size):
        for a in range(position.shape[1]):
            if not np.isfinite(position[i, a]):
                return False
        if not (density[i] > 0.0 and np.isfinite(density[i]) and smoothing_length[i] > 0.0
                and np.isfinite(smoothing_length[i])):
            return False
    return True


@numba.njit(cache=True)
def _erode_folded(folded, damage, attached):
    """Detach the folded particles that have failed (damage >= 1); whether any was."""
    any_eroded = False
    for i in range(folded.size):
        if folded[i] and damage[i] >= 1.0 and attached[i]:
            attached[i] = False
            any_eroded = True
    return any_eroded


@numba.njit(cache=True)
def _through_the_axis(position, velocity, attached):
    for i in range(attached.size):
        if not attached[i] and position[i, 0] < 0.0:
            position[i, 0] = -position[i, 0]
            velocity[i, 0] = -velocity[i, 0]




@numba.njit(cache=True, parallel=True)
def _hourglass_scale(V0, coefficient, density, sound_speed, smoothing_length, out):
    """c_i = V0_i mu_i, mu_i = coefficient rho_i c_i h_i (`HourglassViscosity`)."""
    for i in numba.prange(out.size):
        out[i] = V0[i] * coefficient * density[i] * sound_speed[i] * smoothing_length[i]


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
