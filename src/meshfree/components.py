"""The contract every simulation component shares: a name and the particle fields it reads
and writes, from which `Simulation` allocates and checks the state."""

from __future__ import annotations

import abc

from attrs import frozen

__all__ = ["Component"]


@frozen(kw_only=True)
class Component(abc.ABC):
    """A simulation component that declares its particle fields."""

    @property
    def name(self) -> str:
        return type(self).__name__

    @property
    @abc.abstractmethod
    def reads(self) -> frozenset[str]:
        """Fields the component reads."""

    @property
    @abc.abstractmethod
    def writes(self) -> frozenset[str]:
        """Fields the component changes."""
