"""Formulations: how the basis, the balance laws and the boundaries make one step, and the
per-step state they keep (`Workspace`).

- `UpdatedLagrangian` and `TotalLagrangian` (`meshfree.formulations.collocation`): the
  paper's collocation of the balance laws at the particles; for a one-dimensional gas the
  total-Lagrangian step runs compiled (`meshfree.formulations.gas`).
- `VariationalSolid` (`meshfree.formulations.variational`): the total-Lagrangian,
  variationally consistent solid, whose internal forces are the transpose of its gradient
  operator and which conserves energy to the time-integration error.
"""

from .base import Formulation, Workspace
from .collocation import CollocationWorkspace, TotalLagrangian, UpdatedLagrangian
from .gas import GasWorkspace
from .variational import ReferenceNotAtRest, SolidWorkspace, VariationalSolid

__all__ = ["Formulation", "Workspace", "UpdatedLagrangian", "TotalLagrangian", "VariationalSolid",
           "CollocationWorkspace", "GasWorkspace", "SolidWorkspace", "ReferenceNotAtRest"]
