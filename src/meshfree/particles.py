"""Per-particle state: named arrays, holding only the fields a scene needs.

Every field has a spelled-out name and a kind that fixes its shape per particle: a
``scalar`` is ``(n,)``, a ``vector`` is ``(n, dim)``, a ``tensor`` is ``(n, 3, 3)`` (the
physical tensor; in axisymmetric geometry the axes are R, Z, theta). Components declare the fields they read
and write; `Simulation` allocates exactly their union (`ParticleState.allocate`). A
component that needs a field of its own registers its kind with `register_field`.

Examples
--------
>>> import numpy as np
>>> from meshfree.particles import ParticleState
>>> state = ParticleState.allocate({"position", "density"}, particle_count=3, dim=2)
>>> state.position.shape, state.density.shape
((3, 2), (3,))
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
from attrs import define

__all__ = ["FIELD_KINDS", "register_field", "field_shape", "ParticleState"]

#: name -> kind ("scalar", "vector", or an int k for k components per particle)
FIELD_KINDS: dict[str, str | int] = {
    "position": "vector",  # x [m]; (R, Z) in axisymmetric geometry
    "velocity": "vector",  # U [m/s], at half steps under the central-difference integrator
    "acceleration": "vector",  # dU/dt [m/s^2]
    "mass": "scalar",  # m [kg]; a ring (or shell) mass in axisymmetric and radial geometries
    "density": "scalar",  # rho [kg/m^3]
    "pressure": "scalar",  # P [Pa]
    "sound_speed": "scalar",  # c [m/s]
    "specific_energy": "scalar",  # e [J/kg]
    "smoothing_length": "scalar",  # h [m]
    "deviatoric_stress": "tensor",  # S [Pa], (n, 3, 3), traceless
    "plastic_strain": "scalar",  # effective plastic strain [-]
    "temperature": "scalar",  # T [K]
    "plastic_work": "scalar",  # plastic work per unit mass [J/kg]
    "flow_work": "scalar",  # plastic work by the flow stress, sum sigma_Y d eps_p / rho [J/kg]
    "in_contact": "scalar",  # 1 where a particle touches a rigid anvil, else 0
    "contact_reaction": "scalar",  # the normal reaction of a rigid anvil, per unit mass [m/s^2]
    "friction_heat": "scalar",  # heat made by friction at an anvil, per unit mass [J/kg]
    "contact_stiffness": "scalar",  # penalty spring of a contact [N/m]
    "hourglass_heat": "scalar",  # heat deposited by the hourglass viscosity, per unit mass [J/kg]
    "viscous_heat": "scalar",  # heat deposited by the bulk viscosity, per unit mass [J/kg]
    "deposited_heat": "scalar",  # heat a material keeps in its specific energy (LagrangianGas) [J/kg]
    "damage": "scalar",  # damage of a material with a failure criterion, failed at 1 [-]
    "failure_energy": "scalar",  # energy released by the particle's failure, per unit mass [J/kg]
    "contact_radius": "scalar",  # radius of a particle's sphere in a contact between bodies [m]
    "body": "scalar",  # the index (0, 1, ...) of the body the particle belongs to (`meshfree.bodies`)
}


def register_field(name: str, kind: str | int) -> None:
    """Declare a new per-particle field (for a component that brings its own)."""
    if not (kind in ("scalar", "vector", "tensor") or (isinstance(kind, int) and kind > 0)):
        raise ValueError(f"field kind must be 'scalar', 'vector', 'tensor' or a positive int, got {kind!r}")
    known = FIELD_KINDS.get(name)
    if known is not None and known != kind:
        raise ValueError(f"field {name!r} is already registered as {known!r}, not {kind!r}")
    FIELD_KINDS[name] = kind


def field_shape(name: str, particle_count: int, dim: int) -> tuple[int, ...]:
    kind = FIELD_KINDS.get(name)
    if kind is None:
        raise KeyError(f"unknown field {name!r}; known fields: {', '.join(sorted(FIELD_KINDS))}")
    if kind == "scalar":
        return (particle_count,)
    if kind == "vector":
        return (particle_count, dim)
    if kind == "tensor":
        return (particle_count, 3, 3)
    return (particle_count, int(kind))


@define(kw_only=True, slots=False)
class ParticleState:
    """The arrays of one particle set at one time. Fields are attributes: ``state.density``
    (kept in the instance's ``__dict__``, so that reading one in a step costs a dictionary
    lookup; a field whose name is taken by the class is reached through ``arrays``)."""

    arrays: dict[str, np.ndarray]
    dim: int
    time: float = 0.0
    step: int = 0
    #: The length of the last step taken (None before the first), which the central
    #: difference's next kick and its synchronised velocity need.
    last_dt: float | None = None
    #: One contiguous block that every field is a view of (when allocated here), so that a
    #: copy of the state or a check of every value is one pass over one array.
    storage: np.ndarray | None = None

    @classmethod
    def allocate(cls, names: Iterable[str], *, particle_count: int, dim: int) -> "ParticleState":
        """Zero-filled arrays for exactly ``names``, views of one block (``storage``)."""
        shapes = {name: field_shape(name, particle_count, dim) for name in sorted(set(names))}
        return cls._on_storage(np.zeros(sum(int(np.prod(shape)) for shape in shapes.values())), shapes, dim)

    @classmethod
    def _on_storage(cls, storage, shapes, dim, **clock) -> "ParticleState":
        arrays, start = {}, 0
        for name, shape in shapes.items():
            size = int(np.prod(shape))
            arrays[name] = storage[start:start + size].reshape(shape)
            start += size
        return cls(arrays=arrays, dim=dim, storage=storage, **clock)

    def __attrs_post_init__(self):
        reserved = set(dir(type(self))) | {"arrays", "dim", "time", "step", "last_dt", "storage"}
        self.__dict__.update({name: values for name, values in self.arrays.items() if name not in reserved})

    @property
    def particle_count(self) -> int:
        return next(iter(self.arrays.values())).shape[0]

    @property
    def names(self) -> frozenset[str]:
        return frozenset(self.arrays)

    def __getattr__(self, name):
        # Only called when normal lookup fails, i.e. for field names.
        try:
            arrays = object.__getattribute__(self, "arrays")
        except AttributeError:
            raise AttributeError(name) from None
        try:
            return arrays[name]
        except KeyError:
            raise AttributeError(
                f"this scene carries no field {name!r}; it has: {', '.join(sorted(arrays))}"
            ) from None

    def __contains__(self, name: str) -> bool:
        return name in self.arrays

    def fill(self, values: Mapping[str, object]) -> None:
        """Copy initial values in, checking every shape."""
        for name, value in values.items():
            if name not in self.arrays:
                raise KeyError(f"no field {name!r} in this scene; it has: {', '.join(sorted(self.arrays))}")
            target = self.arrays[name]
            array = np.asarray(value, dtype=np.float64)
            try:
                target[...] = np.broadcast_to(array, target.shape)
            except ValueError:
                raise ValueError(f"initial {name} has shape {array.shape}; expected {target.shape} or broadcastable") from None

    def copy(self) -> "ParticleState":
        if self.storage is not None:
            shapes = {name: values.shape for name, values in self.arrays.items()}
            return ParticleState._on_storage(self.storage.copy(), shapes, self.dim, time=self.time, step=self.step,
                                             last_dt=self.last_dt)
        return ParticleState(arrays={k: v.copy() for k, v in self.arrays.items()}, dim=self.dim, time=self.time,
                             step=self.step, last_dt=self.last_dt)

    def copy_to(self, other: "ParticleState") -> None:
        """Overwrite ``other`` (a `copy` of this state) with this state, in place."""
        if self.storage is not None and other.storage is not None and other.storage.shape == self.storage.shape:
            np.copyto(other.storage, self.storage)
        else:
            for name, values in self.arrays.items():
                np.copyto(other.arrays[name], values)
        other.time, other.step, other.last_dt = self.time, self.step, self.last_dt

    def save(self, path) -> Path:
        """Write every field, the time, the step and the last step's length (NaN before the
        first) to a ``.npz`` file."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        last = np.nan if self.last_dt is None else self.last_dt
        np.savez(path, time=self.time, step=self.step, last_dt=last, dim=self.dim, **self.arrays)
        return path

    @classmethod
    def load(cls, path) -> "ParticleState":
        with np.load(path) as data:
            meta = {"time", "step", "last_dt", "dim"}
            arrays = {k: data[k].copy() for k in data.files if k not in meta}
            last = float(data["last_dt"]) if "last_dt" in data.files and np.isfinite(data["last_dt"]) else None
            return cls(arrays=arrays, dim=int(data["dim"]), time=float(data["time"]), step=int(data["step"]),
                       last_dt=last)
