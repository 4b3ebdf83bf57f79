"""Component discovery through entry points, for built-ins and plugins alike.

Each kind of component has one entry-point group (``meshfree.kernels``, ``meshfree.basis``,
``meshfree.materials``, ``meshfree.eos``, ``meshfree.geometries``, ``meshfree.boundaries``, ``meshfree.smoothers``,
``meshfree.viscosities``, ``meshfree.formulations``, ``meshfree.failures``, ``meshfree.time_steps``,
``meshfree.integrators``, ``meshfree.flow_stresses``, ``meshfree.tangential_laws``) and one base class (`GROUPS`). Every
name a user types (a command-line choice, a material file's ``kind``) is resolved here. meshfree registers its own components through the same groups, so
the plugin path runs every time. A plugin that fails to load, is registered twice or is not
a concrete subclass of the base gives a `RuntimeWarning` and is skipped: one broken plugin
never breaks the package.

Examples
--------
>>> from meshfree.plugins import lookup
>>> lookup("kernel", "revised_gaussian").__name__
'RevisedGaussian'
"""

from __future__ import annotations

import functools
import importlib
import inspect
import warnings
from importlib.metadata import entry_points

from attrs import frozen

__all__ = ["GROUPS", "Registration", "available", "registrations", "lookup", "refresh"]

#: kind -> (entry-point group, "module:BaseClass")
GROUPS: dict[str, tuple[str, str]] = {
    "kernel": ("meshfree.kernels", "meshfree.kernels:Kernel"),
    "basis": ("meshfree.basis", "meshfree.basis:BasisBuilder"),
    "material": ("meshfree.materials", "meshfree.materials:Material"),
    "eos": ("meshfree.eos", "meshfree.eos:EOS"),
    "geometry": ("meshfree.geometries", "meshfree.geometry:Geometry"),
    "boundary": ("meshfree.boundaries", "meshfree.boundaries:Boundary"),
    "smoother": ("meshfree.smoothers", "meshfree.smoothers:Smoother"),
    "viscosity": ("meshfree.viscosities", "meshfree.dissipation:ArtificialViscosity"),
    "formulation": ("meshfree.formulations", "meshfree.formulations:Formulation"),
    "failure": ("meshfree.failures", "meshfree.failure:Failure"),
    "time_step": ("meshfree.time_steps", "meshfree.timestepping:CourantTimeStep"),
    "integrator": ("meshfree.integrators", "meshfree.integrators:Integrator"),
    "tangential_law": ("meshfree.tangential_laws", "meshfree.tangential:TangentialLaw"),
    "flow_stress": ("meshfree.flow_stresses", "meshfree.strength:FlowStress"),
}


@frozen
class Registration:
    """One registered component: its name, class and the distribution that provides it."""

    kind: str
    name: str
    component: type
    distribution: str


def _base_class(kind: str) -> type:
    module_name, class_name = GROUPS[kind][1].split(":")
    return getattr(importlib.import_module(module_name), class_name)


def _check_kind(kind: str) -> None:
    if kind not in GROUPS:
        raise ValueError(f"unknown component kind {kind!r}; expected one of {sorted(GROUPS)}")


@functools.cache
def registrations(kind: str) -> dict[str, Registration]:
    """Every loadable component of one kind, by name (cached; see `refresh`)."""
    _check_kind(kind)
    group = GROUPS[kind][0]
    base = _base_class(kind)
    found: dict[str, Registration] = {}
    for entry in entry_points(group=group):
        distribution = entry.dist.name if entry.dist is not None else "unknown"
        if entry.name in found:
            warnings.warn(
                f"{kind} {entry.name!r} is registered twice ({found[entry.name].distribution} and "
                f"{distribution}); keeping the first",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        try:
            component = entry.load()
        except Exception as error:  # One broken plugin must not break meshfree.
            warnings.warn(
                f"{kind} {entry.name!r} from {distribution} failed to load: {error!r}", RuntimeWarning, stacklevel=2
            )
            continue
        if not (isinstance(component, type) and issubclass(component, base)) or inspect.isabstract(component):
            warnings.warn(
                f"{kind} {entry.name!r} from {distribution} is not a concrete {base.__name__}: {component!r}",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        found[entry.name] = Registration(kind, entry.name, component, distribution)
    return found


def available(kind: str) -> dict[str, type]:
    """Registered classes of one kind, by name."""
    return {name: entry.component for name, entry in registrations(kind).items()}


def lookup(kind: str, name: str) -> type:
    """The class registered as ``name``; an unknown name lists what is installed."""
    found = available(kind)
    if name not in found:
        raise ValueError(f"no {kind} named {name!r}; installed: {', '.join(sorted(found)) or 'none'}")
    return found[name]


def refresh() -> None:
    """Forget cached discoveries (after installing a plugin in a running session)."""
    registrations.cache_clear()
