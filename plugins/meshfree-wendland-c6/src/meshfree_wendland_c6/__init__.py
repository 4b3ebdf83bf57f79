"""Wendland C6 kernel for meshfree (Wendland 1995; Dehnen & Aly 2012, table 1).

``w(q) = (1 - q/2)**8 (4 q**3 + 25/4 q**2 + 4 q + 1)`` for ``q < 2``: the function
psi_{3,3} of Wendland with support radius 2h, positive definite up to three dimensions.
Normalisations with support 2h: 39/(14 pi) in 2-D and 1365/(512 pi) in 3-D (Dehnen & Aly's
78/(7 pi H**2) and 1365/(64 pi H**3) with H = 2h); 1-D from meshfree's quadrature.
"""

import math

from attrs import frozen
from meshfree.kernels import Kernel

__all__ = ["WendlandC6"]


@frozen
class WendlandC6(Kernel):
    """Wendland C6, support 2h."""

    support = 2.0
    closed_form_normalisation = {2: 39.0 / (14.0 * math.pi), 3: 1365.0 / (512.0 * math.pi)}

    @staticmethod
    def shape(q):
        if q >= 2.0:
            return 0.0
        return (1.0 - 0.5 * q) ** 8 * (4.0 * q**3 + 6.25 * q**2 + 4.0 * q + 1.0)

    @staticmethod
    def shape_dq(q):
        if q >= 2.0:
            return 0.0
        return -(11.0 / 2.0) * q * (1.0 - 0.5 * q) ** 7 * (4.0 * q**2 + 3.5 * q + 1.0)

    @staticmethod
    def shape_dq2(q):
        if q >= 2.0:
            return 0.0
        return (11.0 / 2.0) * (1.0 - 0.5 * q) ** 6 * (20.0 * q**3 + 3.75 * q**2 - 3.0 * q - 1.0)
