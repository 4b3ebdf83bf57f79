"""Contacts: a body against a rigid surface, as components composed of a surface, a normal
law and an optional tangential law.

``Contact(surface=Plane(normal=..., point=...), normal=Penalty(...), tangential=Coulomb(...))``
is a `meshfree.boundaries.Boundary` that declares the hooks it needs, so that a formulation
that would not apply it refuses it by name (`meshfree.formulations.Formulation.hook_problems`):

- the normal law adds its force through ``add_acceleration`` and stores a potential energy
  (the ``contact`` line of the energy account);
- the tangential law (`meshfree.tangential`: `Coulomb`, or any law with a ``slip_kernel``,
  the law of `meshfree.boundaries.RigidAnvil` too) acts on the velocity after each kick
  (``apply_friction``) and returns the heat it made, which the formulation deposits in the material
  (`meshfree.materials.Material.deposit_heat`) and books (the ``friction_heat`` line).

The plane may have any orientation in a planar geometry; in an axisymmetric one a plane is
normal to the axis of symmetry (any other "plane" of (R, Z) would be a cone), and `Contact`
says so before the first step.

``BodyContact(normal=Hertz(modulus=...))`` is the contact between bodies (`meshfree.bodies`):
a repulsion between every two particles of different bodies closer than the sum of their
contact radii, along the line of their centres, as LAMMPS SMD's pair style ``smd/hertz``
(Ganzenmueller 2015, Comput. Methods Appl. Mech. Engrg. 286:87) treats them: equal and
opposite, so that it conserves linear and angular momentum exactly, with a potential energy
(the ``body contact`` line of the energy account). On the part of the body that one process
of a parallel run holds, it acts as `BodyContactOnPart` (`meshfree.parallel`).
"""

from __future__ import annotations

from typing import ClassVar

import numba
import numpy as np
from attrs import field, frozen, validators

from .boundaries import Boundary
from .tangential import Coulomb, TangentialLaw

__all__ = ["Plane", "Penalty", "Coulomb", "Contact", "Hertz", "BodyContact", "BodyContactOnPart"]


def _unit(value) -> tuple[float, ...]:
    vector = np.asarray(value, dtype=float).reshape(-1)
    length = float(np.linalg.norm(vector))
    if not (vector.size in (1, 2, 3) and np.all(np.isfinite(vector)) and length > 0.0):
        raise ValueError(f"a plane's normal must be a non-zero vector of 1-3 finite components, got {value!r}")
    return tuple(float(component) for component in vector / length)


def _point(value) -> tuple[float, ...]:
    vector = np.asarray(value, dtype=float).reshape(-1)
    if not (vector.size in (1, 2, 3) and np.all(np.isfinite(vector))):
        raise ValueError(f"a plane's point must be 1-3 finite coordinates, got {value!r}")
    return tuple(float(component) for component in vector)


@frozen(kw_only=True)
class Plane:
    """The plane through ``point`` with outward unit ``normal`` (normalised here): the body
    lies on the side the normal points to, and ``gap = (x - point) . normal`` is negative
    where a particle has passed through it."""

    normal: tuple = field(converter=_unit)
    point: tuple = field(converter=_point)

    def __attrs_post_init__(self):
        if len(self.normal) != len(self.point):
            raise ValueError(f"the plane's normal {self.normal} and point {self.point} have different dimensions")

    @property
    def dim(self) -> int:
        return len(self.normal)

    def gap(self, position) -> np.ndarray:
        return (np.asarray(position) - np.asarray(self.point)) @ np.asarray(self.normal)


@frozen(kw_only=True)
class Penalty:
    """A penalty spring per particle along the normal (e.g. Belytschko, Liu & Moran, Nonlinear
    Finite Elements, 2000, section 10.3): ``f_i = k_i max(-gap_i, 0)`` with ``k_i = stiffness
    m_i (c_i / h_i)**2`` fixed at time 0, so that its energy ``k_i gap_i**2 / 2`` is a
    potential (as `meshfree.boundaries.PenaltyAnvil`, whose scaling and stability it shares)."""

    stiffness: float = field(default=4.0, converter=float, validator=[validators.gt(0.0), validators.le(25.0)])


@frozen(kw_only=True)
class Contact(Boundary):
    """A body against a rigid ``surface`` (module docstring): the ``normal`` law's force, and
    the ``tangential`` law's friction where one is given. ``in_contact`` is 1 where a
    particle has passed through the surface."""

    particle_local: ClassVar[bool] = True

    surface: Plane = field(validator=validators.instance_of(Plane))
    normal: Penalty = field(factory=Penalty, validator=validators.instance_of(Penalty))
    tangential: TangentialLaw | None = field(default=None,
                                             validator=validators.optional(validators.instance_of(TangentialLaw)))

    @property
    def provides(self):
        fields = {"in_contact", "contact_stiffness"}
        if self.tangential is not None:
            fields |= {"contact_reaction", "friction_heat"}
        return frozenset(fields)

    @property
    def reads(self):
        return frozenset({"position", "velocity", "mass", "sound_speed", "smoothing_length"}) | self.provides

    @property
    def writes(self):
        return frozenset({"velocity"}) | self.provides

    @property
    def needs_hooks(self):
        hooks = {"initialise", "add_acceleration", "after_step", "energy_terms"}
        return frozenset(hooks | ({"apply_friction"} if self.tangential is not None else set()))

    def check_geometry(self, geometry) -> str | None:
        """Why this contact does not fit ``geometry`` (None: it does)."""
        if self.surface.dim != geometry.dim:
            return f"its plane is {self.surface.dim}-D but {geometry.name} geometry is {geometry.dim}-D"
        if geometry.radial_axis is not None and abs(self.surface.normal[geometry.radial_axis]) > 0.0:
            return (f"its normal {self.surface.normal} has a component along the radial axis of {geometry.name} "
                    f"geometry, where a plane must be normal to the axis of symmetry")
        return None

    def initialise(self, state, on_axis):
        state.contact_stiffness[...] = (self.normal.stiffness * state.mass
                                        * (state.sound_speed / state.smoothing_length) ** 2)
        for name in self.provides - {"in_contact", "contact_stiffness"}:
            state.arrays[name][...] = 0.0
        self.after_step(state, on_axis)

    def add_acceleration(self, state, acceleration):
        reaction = state.contact_reaction if self.tangential is not None else _NO_REACTION
        normal = np.asarray(self.surface.normal)
        return normal * _add_plane_penalty(state.position, state.contact_stiffness, state.mass, normal,
                                           np.asarray(self.surface.point), acceleration, reaction)

    def apply_friction(self, state, kick, step_heat, impulse):
        """The tangential law over a kick of length ``kick`` [s]; ``step_heat`` (J/kg per
        particle) receives its heat, ``impulse`` the momentum it changed. Returns the heat [J]."""
        law = self.tangential
        return law.loops().plane_friction(state.velocity, state.acceleration, state.mass, state.in_contact,
                                          state.contact_reaction, np.asarray(self.surface.normal),
                                          law.kernel_parameters, float(kick), False, True, state.friction_heat,
                                          step_heat, impulse)

    def after_step(self, state, on_axis):
        state.in_contact[...] = self.surface.gap(state.position) < 0.0

    def energy_terms(self, state):
        penetration = np.maximum(-self.surface.gap(state.position), 0.0)
        terms = {"contact": float((0.5 * state.contact_stiffness * penetration**2).sum())}
        if self.tangential is not None:
            terms["friction_heat"] = float(np.dot(state.mass, state.friction_heat))
        return terms


@frozen(kw_only=True)
class Hertz:
    """The Hertz law of two elastic spheres of radii r_i, r_j pressed together by an overlap
    ``delta = r_i + r_j - |x_i - x_j| > 0`` (Johnson 1985, Contact Mechanics, eqs. 4.22-4.23):

        f = 4/3 E* sqrt(R*) delta^(3/2),    U = 8/15 E* sqrt(R*) delta^(5/2),    R* = r_i r_j / (r_i + r_j)

    with ``modulus`` the contact modulus E* [Pa] (for two bodies of one material E / (2 (1 -
    nu^2)): about 115 GPa for steel). In d < 3 dimensions a particle's mass and force are per
    unit depth (2-D) or area (1-D), and both laws are divided by R*^(3 - d): a penalty of the
    same form and the same stiffness per unit of contact area (not the line contact of
    cylinders)."""

    modulus: float = field(converter=float, validator=[validators.gt(0.0)])


@frozen(kw_only=True)
class BodyContact(Boundary):
    """Contact between the particles of different bodies (module docstring): each particle is
    a sphere of radius ``radius_ratio`` times its spacing ``(m / rho)**(1/d)`` at time 0
    (``contact_radius``), so that two lattices of one spacing set face to face one spacing
    apart just touch; the ``normal`` law's force acts where two spheres of different bodies
    overlap. Frictionless. Planar geometry (a ring of an axisymmetric body is not a sphere)."""

    normal: Hertz = field(validator=validators.instance_of(Hertz))
    radius_ratio: float = field(default=0.5, converter=float, validator=[validators.gt(0.0), validators.le(1.0)])

    provides = frozenset({"contact_radius"})

    @property
    def reads(self):
        return frozenset({"position", "mass", "density", "body", "contact_radius"})

    @property
    def writes(self):
        return frozenset({"contact_radius"})

    @property
    def needs_hooks(self):
        return frozenset({"initialise", "add_acceleration", "energy_terms"})

    def check_geometry(self, geometry) -> str | None:
        if geometry.radial_axis is not None:
            return f"it is a contact of spheres, for planar geometry; {geometry.name} particles are rings or shells"
        return None

    def initialise(self, state, on_axis):
        body = np.asarray(state.body)
        wrong = np.flatnonzero(~((body >= 0.0) & (body == np.floor(body))))
        if wrong.size:
            raise ValueError(f"BodyContact needs the body indices 0, 1, 2, ... that combine_bodies gives; particle "
                             f"{int(wrong[0])} has body {float(body[wrong[0]])!r}")
        state.contact_radius[...] = self.radius_ratio * (state.mass / state.density) ** (1.0 / state.dim)

    def _pairs(self, state):
        """The pairs closer than the largest contact diameter, searched among the particles
        within that reach of another body's bounding box (`_near_other_bodies`: only they can
        touch another body), as rows of every particle, empty for the others."""
        from .neighbors import NeighborList

        reach = _contact_reach(float(state.contact_radius.max()))
        candidates = _near_boxes(state.position, state.body, *_body_boxes(state.position, state.body), reach)
        offsets = np.zeros(state.particle_count + 1, dtype=np.int64)
        if candidates.size == 0:
            return NeighborList(offsets=offsets, indices=np.empty(0, dtype=np.int64))
        local = _candidate_pairs(state.position[candidates], reach)
        counts = np.zeros(state.particle_count, dtype=np.int64)
        counts[candidates] = local.counts
        np.cumsum(counts, out=offsets[1:])
        return NeighborList(offsets=offsets, indices=candidates[local.indices])

    def on_part(self, communicator, particles):
        """`BodyContact` on one process's own particles (`BodyContactOnPart`)."""
        return BodyContactOnPart(normal=self.normal, radius_ratio=self.radius_ratio, communicator=communicator,
                                 particles=np.asarray(particles, dtype=np.int64))

    def add_acceleration(self, state, acceleration):
        pairs = self._pairs(state)
        _hertz(state.position, state.body, state.contact_radius, state.mass, pairs.offsets, pairs.indices,
               self.normal.modulus, acceleration)

    def energy_terms(self, state):
        pairs = self._pairs(state)
        return {"body contact": _hertz(state.position, state.body, state.contact_radius, state.mass, pairs.offsets,
                                       pairs.indices, self.normal.modulus, _NO_ACCELERATION)}


@frozen(kw_only=True)
class BodyContactOnPart(BodyContact):
    """`BodyContact` as it acts on the part of the body one process of a parallel run holds
    (`Boundary.on_part`): ``state`` is that process's own particles, ``particles`` their
    indices in the whole body. A contact couples particles that may be held by different
    processes, so each evaluation gathers, from every process, the particles that can touch
    another body (`_near_boxes`, on the bodies' bounding boxes reduced over the processes),
    in the order of the whole body, and searches and sums the pairs on them as one process
    would on the whole body: the same candidates in the same order, so the same pairs, and
    each own particle's force summed in the same order, bit for bit. Each process then keeps
    the forces on its own particles, and the energy of the pairs whose first particle
    (`_hertz`'s i) is its own, so that the processes' energies add up to the whole's.

    Each evaluation costs two gathers: the bounding boxes, and the candidates' positions, radii,
    masses and bodies (the particles near the interface, not the bodies)."""

    communicator: object = field(eq=False, repr=False)
    particles: np.ndarray = field(eq=False, repr=lambda a: f"array(shape={a.shape})")

    def _near_cloud(self, state):
        """(own, position, body, radius, mass, pairs): the whole body's particles that can
        touch another body, gathered from every process in the whole body's order, with their
        pairs (`_candidate_pairs`) and, for each, its index among ``state``'s particles or -1
        where another process owns it. None where there are none."""
        communicator, dim = self.communicator, state.dim
        reported = communicator.allgather((float(state.contact_radius.max(initial=0.0)),
                                           *_body_boxes(state.position, state.body)))
        reach = _contact_reach(max(radius for radius, _, _ in reported))
        count = max(lower.shape[0] for _, lower, _ in reported)
        lower, upper = np.full((count, dim), np.inf), np.full((count, dim), -np.inf)
        for _, process_lower, process_upper in reported:  # (the least and greatest: exact, in any order)
            rows = process_lower.shape[0]
            np.minimum(lower[:rows], process_lower, out=lower[:rows])
            np.maximum(upper[:rows], process_upper, out=upper[:rows])
        near = _near_boxes(state.position, state.body, lower, upper, reach)
        rows = np.column_stack([self.particles[near].astype(np.float64), state.position[near],
                                state.contact_radius[near], state.mass[near], state.body[near]])
        cloud = communicator.gather_rows(rows.reshape(-1, dim + 4))
        if cloud.shape[0] == 0:
            return None
        cloud = cloud[np.argsort(cloud[:, 0], kind="stable")]
        own = np.full(cloud.shape[0], -1, dtype=np.int64)
        whole_index = cloud[:, 0].astype(np.int64)
        mine = np.isin(whole_index, self.particles[near])
        own[mine] = np.searchsorted(self.particles, whole_index[mine])
        position, radius, mass, body = (np.ascontiguousarray(column) for column in
                                        (cloud[:, 1:dim + 1], cloud[:, dim + 1], cloud[:, dim + 2], cloud[:, dim + 3]))
        return own, position, body, radius, mass, _candidate_pairs(position, reach)

    def add_acceleration(self, state, acceleration):
        near = self._near_cloud(state)
        if near is None:
            return None
        own, position, body, radius, mass, pairs = near
        mine = own >= 0
        # Each own particle's force starts from its acceleration so far and takes the pairs'
        # terms in the whole body's order; the other processes' particles' rows are discarded.
        buffer = np.zeros((own.size, acceleration.shape[1]))
        buffer[mine] = acceleration[own[mine]]
        _hertz(position, body, radius, mass, pairs.offsets, pairs.indices, self.normal.modulus, buffer)
        acceleration[own[mine]] = buffer[mine]
        return None

    def energy_terms(self, state):
        near = self._near_cloud(state)
        if near is None:
            return {"body contact": 0.0}
        own, position, body, radius, mass, pairs = near
        # The rows of its own particles alone: each pair counted by the process of its first.
        counts = np.diff(pairs.offsets)
        kept = np.repeat(own >= 0, counts)
        counts[own < 0] = 0
        offsets = np.concatenate([[0], np.cumsum(counts)])
        return {"body contact": _hertz(position, body, radius, mass, offsets, pairs.indices[kept],
                                       self.normal.modulus, _NO_ACCELERATION)}


def _contact_reach(largest_radius: float) -> float:
    """The search radius of the contact: the largest contact diameter (and a hair more, so
    that two spheres exactly touching are a pair)."""
    return 2.0 * largest_radius * (1.0 + 1e-12)


def _candidate_pairs(position, reach):
    """The neighbour lists, within ``reach``, of the particles that can touch another body."""
    from .neighbors import find_neighbors

    return find_neighbors(position, reach)


@numba.njit(cache=True)
def _hertz(position, body, radius, mass, offsets, indices, modulus, acceleration):
    """The Hertz law (`Hertz`) over every overlapping pair of particles of different bodies,
    each pair once (i < j): f / m added to both along the line of centres where
    ``acceleration`` has rows (none: the energy alone). Returns the potential energy [J]."""
    dim = position.shape[1]
    forces = acceleration.shape[0] == mass.size
    total = 0.0
    for i in range(mass.size):
        for p in range(offsets[i], offsets[i + 1]):
            j = indices[p]
            if j <= i or body[j] == body[i]:
                continue
            distance2 = 0.0
            for a in range(dim):
                d = position[i, a] - position[j, a]
                distance2 += d * d
            reach = radius[i] + radius[j]
            if distance2 >= reach * reach or distance2 == 0.0:
                continue
            distance = np.sqrt(distance2)
            overlap = reach - distance
            effective = radius[i] * radius[j] / reach
            scale = modulus * np.sqrt(effective) * np.sqrt(overlap) / effective ** (3 - dim)
            total += 8.0 / 15.0 * scale * overlap * overlap
            if forces:
                force = 4.0 / 3.0 * scale * overlap
                for a in range(dim):
                    direction = (position[i, a] - position[j, a]) / distance
                    acceleration[i, a] += force * direction / mass[i]
                    acceleration[j, a] -= force * direction / mass[j]
    return total


def _near_other_bodies(position, body, reach) -> np.ndarray:
    """The particles (ascending) inside another body's bounding box widened by ``reach`` on
    every side. A particle within ``reach`` of a particle of another body is one of them, and
    so is its partner, since each lies within ``reach`` of the other's box; the others cannot
    touch another body. O(particles x bodies)."""
    return _near_boxes(position, body, *_body_boxes(position, body), reach)


def _body_boxes(position, body) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper), each (bodies, d): row b the bounding box of body b's particles in
    ``position`` (body indices 0, 1, ..., `BodyContact.initialise` checks them). A body without
    particles here has the empty box (lower +inf, upper -inf), so that the boxes of the parts
    of a body held by several processes combine by their least and greatest
    (`BodyContactOnPart`)."""
    count = int(body.max()) + 1 if body.size else 0
    lower = np.full((count, position.shape[1]), np.inf)
    upper = np.full((count, position.shape[1]), -np.inf)
    _widen_boxes(position, body, lower, upper)
    return lower, upper


@numba.njit(cache=True)
def _widen_boxes(position, body, lower, upper):
    """Each body's box in ``lower``, ``upper`` widened to hold its particles (`_body_boxes`)."""
    for i in range(position.shape[0]):
        b = np.int64(body[i])
        for a in range(position.shape[1]):
            x = position[i, a]
            if x < lower[b, a]:
                lower[b, a] = x
            if x > upper[b, a]:
                upper[b, a] = x


def _near_boxes(position, body, lower, upper, reach) -> np.ndarray:
    """The particles (ascending) inside the box of another body than their own (``lower``,
    ``upper``: `_body_boxes`, of the whole body, here or combined over the processes),
    widened by ``reach`` on every side (`_near_other_bodies`)."""
    near = np.zeros(body.size, dtype=np.bool_)
    _inside_other_boxes(position, body, lower, upper, reach, near)
    return np.flatnonzero(near)


@numba.njit(cache=True)
def _inside_other_boxes(position, body, lower, upper, reach, near):
    """near[i]: whether particle i lies in another body's box widened by ``reach``."""
    for i in range(position.shape[0]):
        own = np.int64(body[i])
        for b in range(lower.shape[0]):
            if b == own:
                continue
            inside = True
            for a in range(position.shape[1]):
                x = position[i, a]
                if not (x >= lower[b, a] - reach and x <= upper[b, a] + reach):
                    inside = False
                    break
            if inside:
                near[i] = True
                break


_NO_ACCELERATION = np.empty((0, 1))
_NO_REACTION = np.empty(0)


@numba.njit(cache=True)
def _add_plane_penalty(position, stiffness, mass, normal, point, acceleration, reaction):
    """a_i += k_i max(-gap_i, 0) n / m_i (`Penalty`); the normal acceleration into ``reaction``
    where it is kept (friction needs it). Returns the springs' total force along n [N]."""
    keep = reaction.size == mass.size
    dim = normal.size
    total = 0.0
    for i in range(mass.size):
        gap = 0.0
        for a in range(dim):
            gap += (position[i, a] - point[a]) * normal[a]
        push = stiffness[i] * (-gap) / mass[i] if gap < 0.0 else 0.0
        if keep:
            reaction[i] = push
        if push != 0.0:
            total += push * mass[i]
            for a in range(dim):
                acceleration[i, a] += push * normal[a]
    return total
