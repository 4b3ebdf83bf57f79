"""Tangential laws of contacts: what a contact does to the velocity along its surface.

A `TangentialLaw` is a frozen value object that gives its law as a compiled scalar kernel,
as a flow stress or an artificial viscosity does (`meshfree.specialise`):

    @staticmethod
    slip_kernel(tangential_speed, normal_impulse, parameters) -> speed after the kick

with ``kernel_parameters``, the floats it reads. ``normal_impulse`` is the normal impulse of
the kick per unit mass [m/s], as the contact measures it (`meshfree.boundaries.RigidAnvil`,
`meshfree.contacts.Contact`). The contact keeps the direction of the particle's tangential
velocity and sets its magnitude to the speed returned, held to [0, ``tangential_speed``]: a
tangential law only removes kinetic energy, and the contact books what it removes as heat of
that particle. The loop that applies a law is written once (`meshfree._friction_loops`) and
compiled for each law's kernel; both contacts, and any law a plugin adds, run it.
"""

from __future__ import annotations

import abc

from attrs import field, frozen, validators

from .specialise import specialised

__all__ = ["TangentialLaw", "Coulomb"]


@frozen(kw_only=True)
class TangentialLaw(abc.ABC):
    """The contract of the module docstring: a ``slip_kernel`` and its ``kernel_parameters``."""

    slip_kernel = None

    def __attrs_post_init__(self):
        if type(self).slip_kernel is None:
            raise TypeError(f"{type(self).__name__} gives no slip_kernel(tangential_speed, normal_impulse, parameters), "
                            f"which a tangential law must (meshfree.tangential)")

    @property
    @abc.abstractmethod
    def kernel_parameters(self) -> tuple[float, ...]:
        """The floats ``slip_kernel`` reads."""

    @property
    def name(self) -> str:
        return type(self).__name__

    def loops(self):
        """The friction loop compiled with this law's kernel (`meshfree._friction_loops`)."""
        return specialised("meshfree._friction_loops", (("slip", type(self).slip_kernel),))


@frozen(kw_only=True)
class Coulomb(TangentialLaw):
    """Coulomb friction with stick and slip at the level of a kick's impulses (Moreau 1988,
    "Unilateral contact and dry friction in finite freedom dynamics", CISM Courses 302; the
    scheme of contact dynamics): over a kick the tangential speed falls by at most
    ``coefficient`` times the normal impulse per unit mass J::

        |U_t'| = max(|U_t| - mu J, 0)

    so that a particle sticks (U_t' = 0) where ``|U_t| <= mu J`` and slips otherwise."""

    coefficient: float = field(converter=float, validator=[validators.ge(0.0), validators.le(10.0)])

    @staticmethod
    def slip_kernel(tangential_speed, normal_impulse, parameters):
        return max(tangential_speed - parameters[0] * normal_impulse, 0.0)

    @property
    def kernel_parameters(self):
        return (self.coefficient,)
