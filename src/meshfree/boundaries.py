"""Boundary conditions, as components a user composes.

A `Boundary` may constrain velocities after each kick (essential conditions) and adjust
the state at the end of a step. It declares the fields it reads and writes like every other
component.
"""

from __future__ import annotations

import numpy as np
from attrs import frozen

from .components import Component

__all__ = ["Boundary", "SymmetryAxis"]


@frozen(kw_only=True)
class Boundary(Component):
    """1. ``reads``/``writes``: the fields used. 2. ``constrain_velocity(state, on_axis)``:
    essential conditions on the velocity, after each kick. 3. ``after_step(state, on_axis)``:
    anything at the end of a step (contact, release)."""

    def constrain_velocity(self, state, on_axis) -> None:
        """Essential velocity conditions (default: none)."""

    def after_step(self, state, on_axis) -> None:
        """End-of-step adjustments (default: none)."""


@frozen(kw_only=True)
class SymmetryAxis(Boundary):
    """The symmetry axis (or centre) of a radial or axisymmetric geometry: U_R = 0 on it
    (Batra & Zhang 2008, after eq. 3.4), so its particles stay on the axis.

    With ``mirror=True`` the particles within one support of the axis are mirrored to
    ``-R`` for every derivative (scalars even, U_R odd), so that supports at the axis are
    full and symmetric (implementer-notes 3.11, an option the paper does not use). Off by
    default.
    """

    mirror: bool = False

    @property
    def reads(self):
        return frozenset({"position", "velocity"})

    @property
    def writes(self):
        return frozenset({"velocity"})

    def constrain_velocity(self, state, on_axis):
        if np.any(on_axis):
            state.velocity[on_axis, 0] = 0.0

    def after_step(self, state, on_axis):
        self.constrain_velocity(state, on_axis)
