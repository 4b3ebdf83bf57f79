"""Several bodies in one simulation.

A `Body` is a named set of particles with its own initial fields and its material. A
`Simulation` given ``bodies=[...]`` holds them all in one particle state, body after body,
with the field ``body`` (0, 1, ... in the order given) on each particle. A formulation that
keeps bodies apart (``Formulation.separates_bodies``: the variational solid, whose reference
pairs join particles of one body only) lets them meet only through a contact between bodies
(`meshfree.contacts.BodyContact`).

Bodies of different materials share the particle state through `BodyMaterials`, which hands
each body's particles (contiguous views of the state's arrays) to that body's material. The
state carries the internal fields of every body's material: a body sets those of its own
material (and no other's), and a field of another body's material is zero on its particles,
where nothing reads or advances it. So a gas body (`meshfree.materials.LagrangianGas`, its
specific energy) shares a scene with a solid body (its deviatoric stress, plastic strain,
temperature, ...): the gas particles carry a zero deviatoric stress, which the variational
solid's force reads as a stress of pressure alone, and the solid's a zero specific energy,
which its energy account does not count (each material reports its own body's terms).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from attrs import field, frozen, validators

from .materials import Kinematics, Material
from .particles import FIELD_KINDS, ParticleState, field_shape

__all__ = ["Body", "BodyMaterials", "combine_bodies", "body_ranges"]


def _name(instance, attribute, value):
    if not (isinstance(value, str) and value):
        raise ValueError(f"Body.name must be a non-empty string, got {value!r}")


@frozen(kw_only=True)
class Body:
    """``name``, ``material`` and ``initial``: the body's initial fields, as `Simulation`'s
    ``initial`` (name -> array or scalar; ``position`` sets the particle count)."""

    name: str = field(validator=_name)
    material: Material = field(validator=validators.instance_of(Material))
    initial: Mapping = field(eq=False)

    @property
    def particle_count(self) -> int:
        position = np.asarray(self.initial.get("position", np.empty((0, 0))))
        return int(position.shape[0]) if position.ndim == 2 else 0


def combine_bodies(bodies) -> tuple[dict, Material]:
    """The initial fields of all ``bodies``, body after body, with ``body`` (the index of each
    particle's body), and their material: the one they share, or their `BodyMaterials`. A
    field of another body's material's internal fields is zero on a body's particles (module
    docstring). Raises ValueError naming what does not fit: a field other than the materials'
    internal fields given for some bodies only, a body that omits an internal field of its
    material or sets one of another's, an empty body."""
    bodies = tuple(bodies)
    if not bodies or not all(isinstance(body, Body) for body in bodies):
        raise ValueError(f"bodies must be a non-empty sequence of meshfree.bodies.Body, got {bodies!r}")
    names = [body.name for body in bodies]
    if len(set(names)) < len(names):
        raise ValueError(f"body names must differ, got {names}")
    for body in bodies:
        if body.particle_count == 0:
            raise ValueError(f"body {body.name!r} has no particles (its initial 'position' must be (n, d), n >= 1)")
    first = bodies[0].material
    if all(body.material == first for body in bodies):
        material = first
    else:
        material = BodyMaterials(materials=tuple(body.material for body in bodies))
    internal = set().union(*(body.material.internal_fields for body in bodies))
    shared = set(bodies[0].initial) - internal
    for body in bodies:
        own = set(body.material.internal_fields)
        if set(body.initial) - internal != shared:
            differ = sorted((set(body.initial) - internal) ^ shared)
            raise ValueError(f"body {body.name!r} sets the fields {sorted(set(body.initial) - internal)}, body "
                             f"{bodies[0].name!r} {sorted(shared)} (besides their materials' internal fields): every "
                             f"body sets the same ones (they differ in {differ})")
        missing, foreign = sorted(own - set(body.initial)), sorted((set(body.initial) & internal) - own)
        if missing:
            raise ValueError(f"body {body.name!r} does not set {missing}, internal fields of its material "
                             f"{body.material.name} (their initial values are its internal_fields)")
        if foreign:
            raise ValueError(f"body {body.name!r} sets {foreign}, which its material {body.material.name} does not "
                             f"carry (they are another body's material's internal fields); remove them")
    fields = shared | internal
    if "body" in fields:
        raise ValueError("a body's initial fields do not set 'body': it is the index of the body, set for each")
    dim = np.asarray(bodies[0].initial["position"]).shape[1]
    initial = {}
    for name in sorted(fields):
        if name not in FIELD_KINDS:
            raise ValueError(f"{name!r} is not a registered field (meshfree.particles.register_field)")
        parts = []
        for body in bodies:
            shape = field_shape(name, body.particle_count, dim)
            if name not in body.initial:  # another material's internal field: zero here (module docstring)
                parts.append(np.zeros(shape))
                continue
            try:
                parts.append(np.broadcast_to(np.asarray(body.initial[name], dtype=float), shape))
            except ValueError:
                raise ValueError(f"body {body.name!r}: {name!r} has shape {np.shape(body.initial[name])}, which "
                                 f"does not fit its {body.particle_count} particles {shape}") from None
        initial[name] = np.concatenate(parts)
    initial["body"] = np.concatenate([np.full(body.particle_count, float(index)) for index, body in enumerate(bodies)])
    return initial, material


def body_ranges(body: np.ndarray) -> list[tuple[int, int]]:
    """The (start, stop) of each body's particles in a state whose bodies lie one after the
    other (as `combine_bodies` puts them)."""
    body = np.asarray(body)
    edges = np.flatnonzero(np.diff(body)) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [body.size]])
    return list(zip(starts.tolist(), stops.tolist()))


def _sub_state(state, start, stop) -> ParticleState:
    """The particles ``start:stop`` of ``state``: views of its arrays (writes go through)."""
    return ParticleState(arrays={name: values[start:stop] for name, values in state.arrays.items()}, dim=state.dim,
                         time=state.time, step=state.step, last_dt=state.last_dt)


@frozen(kw_only=True)
class BodyMaterials(Material):
    """The materials of several bodies, body ``k``'s particles (``body == k``, contiguous, as
    `combine_bodies` lays them out, or in several runs, `_parts`) handed to ``materials[k]``
    (module docstring). ``eos`` is the first body's, for a reader that asks for one; each
    material applies its own."""

    materials: tuple = field(converter=tuple)
    eos: object = field(init=False)

    @eos.default
    def _first_eos(self):
        return self.materials[0].eos

    def __attrs_post_init__(self):
        if not self.materials or not all(isinstance(material, Material) for material in self.materials):
            raise ValueError(f"BodyMaterials takes one meshfree Material per body, got {self.materials!r}")

    @property
    def name(self) -> str:
        return " | ".join(material.name for material in self.materials)

    @property
    def reads(self):
        return frozenset().union(*(material.reads for material in self.materials))

    @property
    def writes(self):
        return frozenset().union(*(material.writes for material in self.materials))

    @property
    def evolves(self):
        return frozenset().union(*(material.evolves for material in self.materials))

    @property
    def internal_fields(self):
        """Every body's material's internal fields (the first one's initial value where two
        carry a field)."""
        fields = {}
        for material in self.materials:
            for name, value in material.internal_fields.items():
                fields.setdefault(name, value)
        return fields

    def _parts(self, state):
        """(material, start, stop) of each run of one body's particles in ``state``: one run a
        body as `combine_bodies` lays them out; several, or none of a body, in the part of the
        body that one process of a parallel run holds (its own particles, then its halo). A
        material's update is made particle by particle, so it is the same made run by run."""
        ranges = body_ranges(state.body) if state.particle_count else []
        labels = [int(state.body[start]) for start, _ in ranges]
        wrong = [label for label in labels if not 0 <= label < len(self.materials)]
        if wrong:
            raise ValueError(f"BodyMaterials of {len(self.materials)} bodies (body 0 to {len(self.materials) - 1}) "
                             f"was given particles of body {wrong[0]}")
        return [(self.materials[label], start, stop) for label, (start, stop) in zip(labels, ranges)]

    def initialise(self, state):
        for material, start, stop in self._parts(state):
            material.initialise(_sub_state(state, start, stop))

    def update(self, state, kinematics, dt):
        for index, (material, start, stop) in enumerate(self._parts(state)):
            material.update(_sub_state(state, start, stop), _sub_kinematics(kinematics, index, start, stop), dt)

    def deposit_heat(self, state, specific_heat):
        for material, start, stop in self._parts(state):
            material.deposit_heat(_sub_state(state, start, stop), specific_heat[start:stop])

    def energy_terms(self, state):
        terms: dict[str, float] = {}
        for material, start, stop in self._parts(state):
            for name, value in material.energy_terms(_sub_state(state, start, stop)).items():
                terms[name] = terms.get(name, 0.0) + value
        return terms


def _sub_kinematics(kinematics, index, start, stop):
    """Body ``index``'s part of ``kinematics`` (views), kept in its scratch so that each body's
    material reuses its own work arrays from step to step."""
    if kinematics is None:
        return None
    key = ("body", index, start, stop)
    part = kinematics.scratch.get(key)
    if part is None:
        part = kinematics.scratch[key] = Kinematics(
            velocity_gradient=kinematics.velocity_gradient[start:stop],
            full_velocity_gradient=kinematics.full_velocity_gradient[start:stop],
            divergence=kinematics.divergence[start:stop], on_axis=kinematics.on_axis[start:stop])
    return part
