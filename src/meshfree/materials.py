"""Materials: the constitutive response of a body.

A `Material` owns an `EOS` and updates, after the balance laws have advanced density (and
energy where it is carried), the fields it writes: at least ``pressure`` and
``sound_speed``. Solids add a deviatoric stress and internal variables. A user adds a
material by subclassing `Material` (see ``docs/add-a-material.md``); a plugin registers it
in the ``meshfree.materials`` entry-point group.

Examples
--------
>>> import meshfree as mf
>>> gas = mf.materials.IdealGas(eos=mf.eos.IdealGasEOS(gamma=5 / 3))
>>> sorted(gas.reads), sorted(gas.writes)
(['density', 'specific_energy'], ['pressure', 'sound_speed'])
"""

from __future__ import annotations

import abc

from attrs import field, frozen, validators

from .eos import EOS, IdealGasEOS
from .particles import ParticleState

__all__ = ["Material", "Kinematics", "IdealGas"]


@frozen(kw_only=True)
class Kinematics:
    """What the balance laws computed this step and hand to the material: the velocity
    gradient ``L[i, a, b] = dU_a/dx_b`` and the divergence of U with its curvature terms."""

    velocity_gradient: object
    divergence: object
    on_axis: object


@frozen(kw_only=True)
class Material(abc.ABC):
    """Constitutive model of a body.

    1. ``eos`` gives the pressure and the sound speed.
    2. ``reads`` and ``writes`` name the particle fields it uses; the defaults are the EOS's
       inputs and ``pressure, sound_speed``. A subclass with internal variables extends them
       (registering new fields with `meshfree.particles.register_field`).
    3. ``update(state, kinematics, dt)`` sets the written fields at the end of a step.
    4. ``initialise(state)`` sets them at time 0 (by default: ``update`` with dt = 0).
    """

    eos: EOS = field(validator=validators.instance_of(EOS))

    @property
    def name(self) -> str:
        return type(self).__name__

    @property
    def reads(self) -> frozenset[str]:
        return self.eos.reads

    @property
    def writes(self) -> frozenset[str]:
        return frozenset({"pressure", "sound_speed"})

    def initialise(self, state: ParticleState) -> None:
        self.update(state, None, 0.0)

    @abc.abstractmethod
    def update(self, state: ParticleState, kinematics: Kinematics | None, dt: float) -> None:
        """Set every field in ``writes`` from the current state."""


def _energy(state, eos):
    return state.specific_energy if "specific_energy" in eos.reads else None


@frozen(kw_only=True)
class IdealGas(Material):
    """An inviscid ideal gas: pressure and sound speed from its EOS, no deviatoric stress
    (Batra & Zhang 2008, eqs. 4.1-4.4)."""

    eos: EOS = field(factory=lambda: IdealGasEOS(gamma=5.0 / 3.0), validator=validators.instance_of(EOS))

    def update(self, state, kinematics, dt):
        energy = _energy(state, self.eos)
        state.pressure[...] = self.eos.pressure(state.density, energy)
        state.sound_speed[...] = self.eos.sound_speed(state.density, energy)
