"""Smoothers applied at the end of every step."""

from __future__ import annotations

import abc

import numpy as np
from attrs import field, frozen

from .components import Component, boolean
from .particles import FIELD_KINDS


__all__ = ["Smoother", "ConservativeSmoothing"]


@frozen(kw_only=True)
class Smoother(Component):
    """Relaxes fields at the end of a step; ``apply(state, derivatives)`` changes the fields
    in ``writes`` in place, with the step's `meshfree.derivatives.Derivatives`."""

    #: ``(a, conserve_energy)`` where this smoother is the Shepard relaxation of the velocity
    #: alone, ``U += a (<U> - U)`` with `ConservativeSmoothing`'s energy deposit, which
    #: compiled steps may write out (`meshfree.formulations.gas`); None: it is not.
    velocity_relaxation = None

    @abc.abstractmethod
    def apply(self, state, derivatives) -> None: ...


def _coefficient_range(instance, attribute, value):
    if not 0.0 < value <= 0.5:
        raise ValueError(f"conservative smoothing coefficient a_cs must be in (0, 0.5], got {value!r}")


@frozen(kw_only=True)
class ConservativeSmoothing(Smoother):
    """Conservative smoothing (Batra & Zhang 2008, eq. 3.23):

        g(f_i) = f_i + a_cs (sum_j f_j W_ij V_j / sum_j W_ij V_j - f_i),   0 < a_cs <= 0.5

    applied to density and velocity after each step (paper: a_cs = 0.3 for single runs, 0.2
    for Table 1). A Shepard relaxation: it keeps constant fields, is not pairwise
    antisymmetric, and so conserves mass and momentum only approximately.

    ``conserve_energy=True`` deposits the specific kinetic energy that the velocity smoothing
    removes from a particle, ``(|U_old|**2 - |U_new|**2) / 2``, into its specific internal
    energy, so that the smoothing conserves total energy particle by particle, as in the
    conservative smoothing of Guenther, Hicks & Swegle (1994), the paper's refs. [18-21].
    The paper states eq. 3.23 only; without this deposit a cold gas (P = 0) is never heated
    (eq. 4.3 gives de/dt = 0 where P = 0) and the Noh shock cannot form. Off by default, so
    that eq. 3.23 is applied as printed.
    """

    coefficient: float = field(converter=float, validator=_coefficient_range)  # a_cs [-]
    fields: tuple[str, ...] = field(default=("density", "velocity"), converter=tuple)
    conserve_energy: bool = field(default=False, validator=boolean)

    @fields.validator
    def _non_empty(self, attribute, value):
        if not value:
            raise ValueError("ConservativeSmoothing needs at least one field to smooth")
        for name in value:
            if FIELD_KINDS.get(name) not in ("scalar", "vector"):
                raise ValueError(f"ConservativeSmoothing smooths scalar and vector fields; {name!r} is "
                                 f"{'not a registered field' if name not in FIELD_KINDS else 'a ' + str(FIELD_KINDS[name])}")

    @conserve_energy.validator
    def _needs_velocity(self, attribute, value):
        if value and "velocity" not in self.fields:
            raise ValueError("conserve_energy=True deposits the kinetic energy removed from the velocity; "
                             f"smoothed fields {self.fields} do not include 'velocity'")

    @property
    def reads(self):
        energy = {"specific_energy"} if self.conserve_energy else set()
        return frozenset({"position", "mass", "density", "smoothing_length", *self.fields, *energy})

    @property
    def writes(self):
        energy = {"specific_energy"} if self.conserve_energy else set()
        return frozenset({*self.fields, *energy})

    @property
    def velocity_relaxation(self):
        return (self.coefficient, self.conserve_energy) if self.fields == ("velocity",) else None

    def apply(self, state, derivatives):
        if self.conserve_energy:
            kinetic_before = 0.5 * (state.velocity**2).sum(axis=1)
        for name in self.fields:
            values = state.arrays[name]
            average = derivatives.shepard_average(values, vector=name == "velocity")
            values += self.coefficient * (average - values)
        if self.conserve_energy:
            released = kinetic_before - 0.5 * (state.velocity**2).sum(axis=1)
            # Smoothing speeds some particles up; heating only where kinetic energy was lost,
            # scaled so that the total heat equals the total loss, keeps e from going
            # negative (a negative pressure pulls particles together) and conserves energy.
            gained = np.maximum(released, 0.0)
            total_gained = float((state.mass * gained).sum())
            total_released = float((state.mass * released).sum())
            if total_gained > 0.0 and total_released > 0.0:
                state.specific_energy[...] += gained * (total_released / total_gained)
