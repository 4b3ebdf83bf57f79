"""The contract every simulation component shares: a name and the particle fields it reads
and writes, from which `Simulation` allocates and checks the state."""

from __future__ import annotations

import abc

from attrs import frozen

__all__ = ["Component", "boolean"]


def boolean(instance, attribute, value) -> None:
    """An attrs validator: the parameter is True or False (not 1, "yes" or None)."""
    if not isinstance(value, bool):
        raise TypeError(f"{type(instance).__name__}.{attribute.name} must be True or False, got {value!r}")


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
