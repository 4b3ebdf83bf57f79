"""Boundary conditions, as components a user composes.

A `Boundary` may constrain velocities after each kick (essential conditions) and adjust
the state at the end of a step. It declares the fields it reads and writes like every other
component.
"""

from __future__ import annotations

from typing import ClassVar

import numba
import numpy as np
from attrs import field, frozen, validators

from .components import Component, boolean
from .tangential import Coulomb, TangentialLaw

__all__ = ["BOUNDARY_HOOKS", "Boundary", "acts_on_parts", "MirrorPlane", "SymmetryAxis", "SymmetryPlane", "TractionFree", "RigidAnvil", "PenaltyAnvil", "UniaxialStrain",
           "surface_normals"]


@frozen(kw_only=True)
class MirrorPlane:
    """A plane ``x_axis = position`` across which a boundary asks a formulation for mirror
    images of the particles near it (`meshfree.formulations.reference`). ``on_plane``: the
    particles on it, their own images. ``covered``: None (every particle's support is
    mirrored), or the particles in contact with it, whose region alone is mirrored."""

    axis: int
    position: float
    on_plane: np.ndarray
    covered: np.ndarray | None = None


#: The hooks through which a formulation applies a boundary (`Boundary`); each formulation
#: declares those it calls (`meshfree.formulations.Formulation.calls_hooks`).
BOUNDARY_HOOKS = ("initialise", "constrain_velocity", "adjust_stress", "add_acceleration", "after_step",
                  "energy_terms", "mirror_plane", "apply_friction")


@frozen(kw_only=True)
class Boundary(Component):
    """1. ``reads``/``writes``: the fields used. 2. ``constrain_velocity(state, on_axis)``:
    essential conditions on the velocity, after each kick. 3. ``adjust_stress(state, stress,
    derivatives, on_axis)``: natural conditions on the copy of the stress used for its
    divergence. 4. ``after_step(state, on_axis)``: anything at the end of a step (contact,
    release). 5. ``add_acceleration(state, acceleration)``: a boundary force, over mass, added
    to the internal one. 6. ``energy_terms(state)``: energy the boundary stores [J], by name.
    7. ``mirror_plane(state, geometry, on_axis)``: the `MirrorPlane` whose images a
    formulation that mirrors should build, or None (default)."""

    #: Fields the boundary sets itself at time 0 (no initial value needed).
    provides: ClassVar[frozenset[str]] = frozenset()
    #: Whether each call reads and writes each particle's own fields alone (no particle's
    #: condition depends on another's), so that the boundary may act on a part of the body
    #: held by one process of a parallel run (`meshfree.parallel`). Default False: a boundary
    #: must say so.
    particle_local: ClassVar[bool] = False

    @property
    def needs_hooks(self) -> frozenset[str]:
        """The hooks a formulation must call for this boundary's condition to hold (default:
        those of `BOUNDARY_HOOKS` its class overrides). A formulation that does not call one
        of them refuses the boundary (`meshfree.formulations.Formulation.hook_problems`)."""
        return frozenset(name for name in BOUNDARY_HOOKS
                         if getattr(type(self), name, None) is not getattr(Boundary, name, None))

    def initialise(self, state, on_axis) -> None:
        """Set the fields in ``provides`` at time 0 (default: none)."""

    def constrain_velocity(self, state, on_axis) -> None:
        """Essential velocity conditions (default: none)."""

    def after_step(self, state, on_axis) -> None:
        """End-of-step adjustments (default: none)."""

    def adjust_stress(self, state, stress, derivatives, on_axis) -> None:
        """Change the copy of the (n, 3, 3) Cauchy stress whose divergence drives the
        momentum balance (default: none)."""

    def add_acceleration(self, state, acceleration) -> np.ndarray | None:
        """Add a boundary force over mass to ``acceleration``, and return the net force [N,
        one component per coordinate] it applied to the body, or None where it has none of its
        own (default: none; a contact between bodies, whose forces are equal and opposite; a
        mirrored anvil, whose reaction the images carry inside the internal force)."""

    def energy_terms(self, state) -> dict[str, float]:
        """Energy stored by the boundary [J] (default: none)."""
        return {}

    def mirror_plane(self, state, geometry, on_axis) -> MirrorPlane | None:
        """The plane across which a formulation should mirror the particles (default: none)."""
        return None

    def check_geometry(self, geometry) -> str | None:
        """Why this boundary does not fit ``geometry``, for `Simulation`'s check before the first
        step (default: it fits)."""
        return None

    def on_part(self, communicator, particles) -> "Boundary | None":
        """This boundary as it acts on the part of the body that one process of a parallel run
        holds (`meshfree.parallel`): on that process's own particles, whose indices in the
        whole body are ``particles`` (ascending), the other parts being held by the other
        processes of ``communicator``; or None where it cannot. Default: itself where it is
        `particle_local`, else None. A boundary that couples particles (the contact between
        bodies) overrides it with one that gathers what it reads from the other processes."""
        return self if self.particle_local else None


def acts_on_parts(boundary) -> bool:
    """Whether ``boundary`` can act on a part of the body (`Boundary.on_part`): it is
    `particle_local`, or its class gives its own ``on_part``."""
    return bool(getattr(boundary, "particle_local", False)) or (
        getattr(type(boundary), "on_part", Boundary.on_part) is not Boundary.on_part)


@frozen(kw_only=True)
class SymmetryAxis(Boundary):
    """The symmetry axis (or centre) of a radial or axisymmetric geometry: U_R = 0 on it
    (Batra & Zhang 2008, after eq. 3.4), so its particles stay on the axis.

    With ``mirror=True`` the particles within one support of the axis are mirrored to
    ``-R`` for every derivative (scalars even, U_R odd), so that supports at the axis are
    full and symmetric (an option the paper does not use; docs/noh.md says why the Noh scene
    needs it). Off by
    default.
    """

    particle_local: ClassVar[bool] = True

    mirror: bool = field(default=False, validator=boolean)

    @property
    def needs_hooks(self):
        """The mirror images across the axis are built by every formulation from ``mirror``
        itself (the collocation formulations' mirrored cloud, the variational solid through
        ``mirror_plane``), so only the velocity condition's hooks are needed."""
        return frozenset({"constrain_velocity", "after_step"})

    @property
    def reads(self):
        return frozenset({"position", "velocity"})

    @property
    def writes(self):
        return frozenset({"velocity"})

    def constrain_velocity(self, state, on_axis):
        _zero_where(state.velocity, on_axis, 0)

    def after_step(self, state, on_axis):
        self.constrain_velocity(state, on_axis)

    def mirror_plane(self, state, geometry, on_axis):
        if not self.mirror or geometry.radial_axis is None:
            return None
        return MirrorPlane(axis=geometry.radial_axis, position=0.0, on_plane=on_axis)


def surface_normals(state, derivatives, geometry, threshold: float = 0.25):
    """Outward unit normals of the free-surface particles and the mask of those particles.

    The colour gradient ``c_i = -sum_j V_j grad_i W_ij`` (the SPH gradient of the constant 1) vanishes
    inside a full support and points out of the body near its surface. A particle is on the
    surface where ``h |c_i|`` exceeds ``threshold`` (0.54 on a flat surface of the paper's
    lattice, 0.37 one spacing inside, 0.10 two spacings inside) and no neighbour lies more
    than three quarters of a spacing beyond it along ``c_i`` (which excludes the rows just
    inside, whose surface neighbours lie a whole spacing beyond).
    ``V_j`` are planar-equivalent volumes ``D_j**d`` (a ring volume divided by its
    perimeter), so that the ring weights do not tilt the normals outward. Mirror particles at
    a symmetry axis take part, so the axis is not taken for a surface.
    """
    cloud = derivatives.cloud
    operators = derivatives.operators
    neighbors = operators.neighbors
    spacing = geometry.particle_spacing(state.position, state.mass / state.density)
    colour, beyond = _colour_gradient(
        cloud.points, neighbors.offsets, neighbors.indices, operators.pair_q, operators.pair_dw,
        cloud.smoothing_length, cloud.scalars(spacing**geometry.dim),
        derivatives.builder.kernel.normalisation(geometry.dim), cloud.real_count,
    )
    magnitude = np.linalg.norm(colour, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = np.where(magnitude[:, None] > 0.0, colour / magnitude[:, None], 0.0)
    surface = (magnitude * state.smoothing_length > threshold) & (beyond < 0.75 * spacing)
    normals = np.where(surface[:, None], direction, 0.0)
    return normals, surface


@frozen(kw_only=True)
class TractionFree(Boundary):
    """Traction-free surfaces (Batra & Zhang 2008, section 3).

    Surface particles and their outward normals n are found at every step from the current
    positions (`surface_normals`); on the copy of the stress used for its divergence, the
    in-plane block becomes ``P sigma P`` with ``P = I - n n``, which zeroes the normal and
    the shear traction (in 2-D: ``sigma <- (t.sigma.t) t t``); sigma_theta_theta is kept.
    Particles in contact with an anvil are left to it.
    """

    threshold: float = field(default=0.25, converter=float, validator=[validators.gt(0.0), validators.lt(1.0)])

    @property
    def reads(self):
        return frozenset({"position", "mass", "density", "smoothing_length"})

    @property
    def writes(self):
        return frozenset()

    def adjust_stress(self, state, stress, derivatives, on_axis):
        geometry = derivatives.geometry
        normals, surface = surface_normals(state, derivatives, geometry, self.threshold)
        if "in_contact" in state:
            surface &= state.in_contact < 0.5
        if not surface.any():
            return
        dim = geometry.dim
        projector = np.eye(dim) - normals[surface, :, None] * normals[surface, None, :]
        block = stress[surface, :dim, :dim]
        stress[surface, :dim, :dim] = projector @ block @ projector


def _plane_axis(instance, attribute, value):
    if not (isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 2):
        raise ValueError(f"{type(instance).__name__}.axis is the index of the coordinate normal to the plane, "
                         f"0, 1 or 2; got {value!r}")


def _finite(instance, attribute, value):
    if not np.isfinite(value):
        raise ValueError(f"{type(instance).__name__}.{attribute.name} must be a finite coordinate [m], got {value!r}")


@frozen(kw_only=True)
class SymmetryPlane(Boundary):
    """A plane of mirror symmetry ``x_axis = position`` of a planar body, e.g. the planes
    X = 0 and Y = 0 of a quarter of a rod in 3-D: the particles within one support of it are
    mirrored across it (`meshfree.formulations.reference`; scalars even, the velocity along
    ``axis`` odd), so that the modelled part moves as the whole body would, and the velocity
    along ``axis`` of the particles on the plane is zero. The particles on it are those
    within 1e-6 h of it; a lattice that puts them there gives them the half cells of the
    plane (`meshfree.geometry.tributary_widths`), so that the masses and energies are those of
    the modelled part. No image is made for a particle on the plane (it is its own)."""

    particle_local: ClassVar[bool] = True

    axis: int = field(validator=_plane_axis)
    position: float = field(default=0.0, converter=float, validator=_finite)

    @property
    def needs_hooks(self):
        return frozenset({"initialise", "constrain_velocity", "after_step", "mirror_plane"})

    @property
    def reads(self):
        return frozenset({"position", "velocity", "smoothing_length"})

    @property
    def writes(self):
        return frozenset({"velocity"})

    def check_geometry(self, geometry) -> str | None:
        if geometry.radial_axis is not None:
            return (f"{self!r} is a plane of planar geometry; {geometry.name} geometry has its symmetry axis "
                    f"(symmetry_axis) instead")
        if self.axis >= geometry.dim:
            return f"{self!r}: axis {self.axis} is not a coordinate of {geometry.dim}-D {geometry.name} geometry"
        return None

    def _on_plane(self, state) -> np.ndarray:
        return np.abs(state.position[:, self.axis] - self.position) < 1e-6 * state.smoothing_length

    def initialise(self, state, on_axis) -> None:
        """Nothing to set: the velocity condition is applied from the first kick."""

    def constrain_velocity(self, state, on_axis):
        _zero_where(state.velocity, self._on_plane(state), self.axis)

    def after_step(self, state, on_axis):
        self.constrain_velocity(state, on_axis)

    def mirror_plane(self, state, geometry, on_axis):
        return MirrorPlane(axis=self.axis, position=self.position, on_plane=self._on_plane(state))


@frozen(kw_only=True)
class RigidAnvil(Boundary):
    """A rigid, immovable plane ``x_axis = position`` below the body (Batra & Zhang 2008,
    section 3), smooth unless it has a ``tangential`` law or a ``friction`` coefficient (below).

    Particles on it are in contact: their velocity along ``axis`` is zero, and (without
    friction) the shear stress on the plane vanishes. A contact particle whose normal stress turns
    tensile is released and becomes traction free; a particle that reaches the plane again
    while moving toward it is put back on it at rest along ``axis`` and is in contact again.
    ``in_contact`` (1 or 0 per particle) records the state.

    With ``mirror=True`` (the variational solid, `meshfree.formulations.VariationalSolid`)
    the plane is held as a plane of symmetry over the region in contact: the particles near
    it are mirrored across it (`meshfree.formulations.reference`), exactly as a rod striking
    its mirror image (a frictionless rigid anvil and the symmetric rod-on-rod test are the
    same problem while in contact), and the formulation rebuilds the images where the contact
    changes. The particles near the face then have full supports, so the reaction is not left
    to the surface layer alone (docs/taylor.md, "The anvil"). A particle in contact gets no
    acceleration along ``axis``; it is released when the anvil would have to pull it, that is
    when both its acceleration points away from the plane and its normal stress is tensile
    (either test alone, measured, releases particles that the next step puts back: at the rim
    of the contact the stress can be tensile while the neighbours push the particle down, and
    on the axis the reaction of a step can point away while the stress is compressive).

    With a ``tangential`` law (mirrored anvils only; `meshfree.tangential`, the law of
    `meshfree.contacts.Contact` too) the plane is not smooth; ``friction`` = mu > 0 is short for
    ``tangential=Coulomb(coefficient=mu)``, Coulomb friction with stick and slip at the level of
    the impulses of a step (Moreau 1988). The normal impulse per unit mass of particle i over a
    kick of length ``kick`` is

        J_i = kick * a_i + max(-U_i,axis, 0)

    with ``a_i`` the reaction the plane gave it (the acceleration along ``axis`` that holding
    it removed, ``contact_reaction``) and the second term the approach velocity the contact
    condition stops. The law sets the tangential speed from J_i (Coulomb: it sticks, U_t = 0,
    where ``|U_t| <= mu J_i`` and slips with speed ``|U_t| - mu J_i`` otherwise). The kinetic
    energy this removes, ``(|U_t|**2 - |U_t'|**2) / 2`` per unit mass, is heat of the particles
    in contact (``friction_heat``, J/kg; its own line of the energy account), raising their
    temperature (`Material.deposit_heat`).
    """

    particle_local: ClassVar[bool] = True

    axis: int = field(default=1, validator=_plane_axis)
    position: float = field(default=0.0, converter=float, validator=_finite)
    mirror: bool = field(default=False, validator=boolean)
    friction: float = field(default=0.0, converter=float, validator=[_finite, validators.ge(0.0)])
    tangential: TangentialLaw | None = field(default=None,
                                             validator=validators.optional(validators.instance_of(TangentialLaw)))
    #: Its ``constrain_velocity`` and ``after_step`` return the kinetic energy and momentum
    #: they removed, which a formulation may account.
    removes_kinetic_energy: ClassVar[bool] = True

    def __attrs_post_init__(self):
        if self.friction > 0.0 and self.tangential is not None:
            raise ValueError(f"RigidAnvil takes friction={self.friction:g} (short for tangential=Coulomb("
                             f"coefficient={self.friction:g})) or tangential={self.tangential!r}, not both")
        if self.friction_law is not None and not self.mirror:
            given = f"friction={self.friction:g}" if self.friction > 0.0 else f"tangential={self.tangential.name}"
            raise ValueError(f"RigidAnvil({given}) needs mirror=True: friction acts on the "
                             f"reaction of a mirrored contact (the variational solid's anvil)")

    @property
    def friction_law(self) -> TangentialLaw | None:
        """The law that acts along the plane: ``tangential``, or ``Coulomb(coefficient=friction)``
        where ``friction`` > 0, or None (smooth). The two spellings are kept as given, so that
        ``attrs.evolve(anvil, friction=0.0)`` makes a smooth anvil of one with ``friction``."""
        if self.tangential is not None:
            return self.tangential
        return Coulomb(coefficient=self.friction) if self.friction > 0.0 else None

    @property
    def needs_hooks(self):
        """Without mirror images the face's shear stress is zeroed on the stress copy
        (``adjust_stress``); with them the contact is held through the images and the reaction
        (``mirror_plane``, ``add_acceleration``), and friction acts on that reaction."""
        hooks = {"initialise", "constrain_velocity", "after_step"}
        if self.mirror:
            hooks |= {"mirror_plane", "add_acceleration"}
        else:
            hooks.add("adjust_stress")
        if self.friction_law is not None:
            hooks |= {"apply_friction", "energy_terms"}
        return frozenset(hooks)

    @property
    def provides(self):
        return frozenset({"in_contact", "contact_reaction", "friction_heat"} if self.friction_law is not None
                         else {"in_contact"})

    @property
    def reads(self):
        return frozenset({"position", "velocity", "mass", "in_contact", "smoothing_length", "deviatoric_stress",
                          "pressure"}) | (self.provides - {"in_contact"})

    @property
    def writes(self):
        return frozenset({"position", "velocity"}) | self.provides

    def initialise(self, state, on_axis):
        state.in_contact[...] = state.position[:, self.axis] <= self.position + 1e-9 * state.smoothing_length
        for name in self.provides - {"in_contact"}:
            state.arrays[name][...] = 0.0

    def constrain_velocity(self, state, on_axis):
        """No velocity along ``axis`` in contact. Returns the kinetic energy [J] and the
        momentum [kg m/s, along ``axis``] this removed."""
        return _hold_on_plane(state.velocity, state.mass, state.in_contact, self.axis)

    def apply_friction(self, state, kick, step_heat, impulse):
        """The tangential law over a kick of length ``kick`` [s] (class docstring), before the
        contact condition removes the approach velocity. ``step_heat`` (per particle, J/kg)
        receives this kick's friction heat, which is added to ``friction_heat``; ``impulse``
        (per component) receives the momentum it changed. Returns the heat [J]."""
        law, normal = self.friction_law, np.zeros(state.dim)
        normal[self.axis] = 1.0
        # The heat is booked from the half-step velocity here (not centred): no acceleration read.
        return law.loops().plane_friction(state.velocity, _NO_ACCELERATION, state.mass, state.in_contact,
                                          state.contact_reaction, normal, law.kernel_parameters, float(kick), True,
                                          False, state.friction_heat, step_heat, impulse)

    def add_acceleration(self, state, acceleration):
        if self.mirror:
            reaction = state.contact_reaction if self.friction_law is not None else _NO_REACTION
            _hold_or_release(acceleration, state.in_contact, state.deviatoric_stress, state.pressure, self.axis,
                             reaction)

    def mirror_plane(self, state, geometry, on_axis):
        if not self.mirror:
            return None
        contact = state.in_contact > 0.5
        # A particle at the plane is its own image, in contact or just released from it.
        on_plane = contact | (state.position[:, self.axis] <= self.position)
        return MirrorPlane(axis=self.axis, position=self.position, on_plane=on_plane, covered=contact)

    def adjust_stress(self, state, stress, derivatives, on_axis):
        contact = state.in_contact > 0.5
        for other in range(derivatives.geometry.dim):
            if other != self.axis:
                stress[contact, self.axis, other] = 0.0
                stress[contact, other, self.axis] = 0.0

    def energy_terms(self, state):
        if self.friction_law is not None:
            return {"friction_heat": float(np.dot(state.mass, state.friction_heat))}
        return {}

    def after_step(self, state, on_axis):
        if not self.mirror:  # with mirror images the release is decided on the reaction (add_acceleration)
            normal_stress = state.deviatoric_stress[:, self.axis, self.axis] - state.pressure
            contact = state.in_contact > 0.5
            state.in_contact[contact & (normal_stress > 0.0)] = 0.0
        return _recontact(state.position, state.velocity, state.mass, state.in_contact, self.axis, self.position)


@frozen(kw_only=True)
class PenaltyAnvil(Boundary):
    """A rigid, smooth, immovable plane ``x_axis = position`` below the body, as a penalty
    contact (e.g. Belytschko, Liu & Moran, Nonlinear Finite Elements, 2000, section 10.3):

        f_i = k_i max(position - x_i, 0)   along ``axis``,   k_i = stiffness m_i (c_i / h_i)**2

    with ``c`` and ``h`` at time 0, so that each spring is fixed and its energy
    ``k_i g_i**2 / 2`` (g the penetration) is a potential, counted in the energy account; the
    contact loses no energy, releases where the body pulls away and re-contacts where it comes
    back, with no test on the stress. There is no friction. A contact spring's period is
    ``2 pi h / (c sqrt(stiffness))``: with the default stiffness 4 and a Courant number of
    0.2 a step resolves it with 16 steps, and the penetration under a stress sigma is about
    ``2 sigma / (stiffness rho c**2)`` smoothing lengths squared over a spacing (about 1 % of
    a spacing for steel at 3 GPa). ``in_contact`` records where the penetration is positive.
    """

    particle_local: ClassVar[bool] = True

    axis: int = field(default=1, validator=_plane_axis)
    position: float = field(default=0.0, converter=float, validator=_finite)
    stiffness: float = field(default=4.0, converter=float, validator=[validators.gt(0.0), validators.le(25.0)])
    provides = frozenset({"in_contact", "contact_stiffness"})

    @property
    def reads(self):
        return frozenset({"position", "mass", "sound_speed", "smoothing_length", "contact_stiffness"})

    @property
    def writes(self):
        return frozenset({"in_contact", "contact_stiffness"})

    def initialise(self, state, on_axis):
        state.contact_stiffness[...] = self.stiffness * state.mass * (state.sound_speed / state.smoothing_length) ** 2
        self._mark(state)

    def _penetration(self, state):
        return np.maximum(self.position - state.position[:, self.axis], 0.0)

    def _mark(self, state):
        _mark_below(state.position, self.axis, self.position, state.in_contact)

    def add_acceleration(self, state, acceleration):
        force = np.zeros(state.dim)
        force[self.axis] = _add_penalty_force(state.position, state.contact_stiffness, state.mass, self.axis,
                                              self.position, acceleration)
        return force

    def after_step(self, state, on_axis):
        self._mark(state)

    def energy_terms(self, state):
        return {"contact": float((0.5 * state.contact_stiffness * self._penetration(state) ** 2).sum())}


@frozen(kw_only=True)
class UniaxialStrain(Boundary):
    """No motion along ``axis`` anywhere: every particle's velocity component along ``axis``
    is held at zero, after each kick and at the end of each step.

    A strip so held deforms in uniaxial strain, as a slab in a plane wave does, which makes
    its longitudinal waves one-dimensional: d'Alembert's solution with the speed
    sqrt((K + 4 mu / 3) / rho) is then exact (the elastic-bar problem,
    `meshfree.problems.elastic_bar`). The holding force does no work.
    """

    axis: int = field(default=0, validator=_plane_axis)

    @property
    def reads(self):
        return frozenset({"velocity"})

    @property
    def writes(self):
        return frozenset({"velocity"})

    def constrain_velocity(self, state, on_axis):
        state.velocity[:, self.axis] = 0.0

    def after_step(self, state, on_axis):
        state.velocity[:, self.axis] = 0.0


@numba.njit(cache=True, parallel=True)
def _colour_gradient(points, offsets, indices, pair_q, pair_dw, smoothing_length, weights, sigma, real_count):
    """c_i = -sum_j weights_j grad_i W_ij over the stored pairs, and, per particle, how far its
    farthest neighbour lies beyond it along c_i (see `meshfree.boundaries.surface_normals`)."""
    dim = points.shape[1]
    colour = np.zeros((real_count, dim))
    beyond = np.full(real_count, -np.inf)
    for i in numba.prange(real_count):
        h = smoothing_length[i]
        scale = sigma / h ** (dim + 1)
        for p in range(offsets[i], offsets[i + 1]):
            q = pair_q[p]
            if q <= 0.0:
                continue
            j = indices[p]
            factor = -weights[j] * scale * pair_dw[p] / (q * h)
            for a in range(dim):
                colour[i, a] += factor * (points[i, a] - points[j, a])
        norm = 0.0
        for a in range(dim):
            norm += colour[i, a] * colour[i, a]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            projection = 0.0
            for a in range(dim):
                projection += (points[j, a] - points[i, a]) * colour[i, a] / norm
            beyond[i] = max(beyond[i], projection)
    return colour, beyond


@numba.njit(cache=True, parallel=True)
def _add_penalty_force(position, stiffness, mass, axis, plane, acceleration):
    """a_axis += k g / m with the penetration g = max(plane - x_axis, 0) (`PenaltyAnvil`);
    returns the springs' total force along ``axis`` [N]."""
    total = 0.0
    for i in numba.prange(mass.size):
        gap = plane - position[i, axis]
        if gap > 0.0:
            acceleration[i, axis] += stiffness[i] * gap / mass[i]
            total += stiffness[i] * gap
    return total


@numba.njit(cache=True)
def _hold_on_plane(velocity, mass, in_contact, axis):
    """No velocity along ``axis`` for the particles in contact (`RigidAnvil`); the kinetic
    energy and the momentum along ``axis`` this removed."""
    energy = momentum = 0.0
    for i in range(in_contact.size):
        if in_contact[i] > 0.5 and velocity[i, axis] != 0.0:
            u = velocity[i, axis]
            energy += 0.5 * mass[i] * u * u
            momentum += mass[i] * u
            velocity[i, axis] = 0.0
    return energy, momentum


@numba.njit(cache=True)
def _recontact(position, velocity, mass, in_contact, axis, plane):
    """A particle at or below the plane and moving toward it is put on it, at rest along
    ``axis``, in contact (`RigidAnvil`); the kinetic energy and the momentum along ``axis``
    this removed."""
    energy = momentum = 0.0
    for i in range(in_contact.size):
        if position[i, axis] <= plane and velocity[i, axis] < 0.0:
            u = velocity[i, axis]
            energy += 0.5 * mass[i] * u * u
            momentum += mass[i] * u
            position[i, axis] = plane
            velocity[i, axis] = 0.0
            in_contact[i] = 1.0
    return energy, momentum


_NO_ACCELERATION = np.empty((0, 0))
_NO_REACTION = np.zeros(0)


@numba.njit(cache=True)
def _hold_or_release(acceleration, in_contact, deviatoric_stress, pressure, axis, reaction):
    """Particles in contact: no acceleration along ``axis``, unless it points away from the
    plane (toward higher ``axis``) and the normal stress is tensile: then released
    (``in_contact = 0``). Where ``reaction`` has entries, it receives the acceleration the
    plane gave each particle (the one removed), zero off the contact."""
    record = reaction.size > 0
    for i in range(in_contact.size):
        if record:
            reaction[i] = 0.0
        if in_contact[i] > 0.5:
            if acceleration[i, axis] > 0.0 and deviatoric_stress[i, axis, axis] - pressure[i] > 0.0:
                in_contact[i] = 0.0
            else:
                if record:
                    reaction[i] = -acceleration[i, axis]
                acceleration[i, axis] = 0.0


@numba.njit(cache=True)
def _zero_where(values, mask, component):
    for i in range(mask.size):
        if mask[i]:
            values[i, component] = 0.0


@numba.njit(cache=True)
def _mark_below(position, axis, plane, marks):
    for i in range(marks.size):
        marks[i] = 1.0 if position[i, axis] <= plane else 0.0
