"""meshfree: meshless particle methods for continuum mechanics.

The reference implementation of the Modified Smoothed Particle Hydrodynamics (MSPH) method of
Batra & Zhang (2008), with the CSPM and SPH bases beside it.

>>> import meshfree as mf
>>> builder = mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian())
"""

from importlib.metadata import PackageNotFoundError, version

from . import (
    accounts,
    balance,
    basis,
    boundaries,
    callbacks,
    checkpoints,
    contacts,
    dissipation,
    eos,
    failure,
    formulations,
    geometry,
    integrators,
    kernels,
    material_files,
    materials,
    neighbors,
    output,
    particles,
    plugins,
    scenes,
    setups,
    smoothers,
    strength,
    tangential,
    timestepping,
    verification,
)
from .simulation import ConfigurationError, Simulation, SimulationUnstable

try:
    __version__ = version("meshfree")
except PackageNotFoundError:  # Running from a source tree that is not installed.
    __version__ = "0.0.0+unknown"

__all__ = [
    "accounts",
    "balance",
    "basis",
    "boundaries",
    "callbacks",
    "checkpoints",
    "contacts",
    "dissipation",
    "eos",
    "failure",
    "formulations",
    "geometry",
    "integrators",
    "kernels",
    "material_files",
    "materials",
    "neighbors",
    "output",
    "particles",
    "plugins",
    "scenes",
    "setups",
    "smoothers",
    "strength",
    "tangential",
    "timestepping",
    "verification",
    "Simulation",
    "ConfigurationError",
    "SimulationUnstable",
    "__version__",
]
