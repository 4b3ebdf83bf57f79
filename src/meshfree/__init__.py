"""meshfree: meshless particle methods for continuum mechanics.

The reference implementation of the Modified Smoothed Particle Hydrodynamics (MSPH) method of
Batra & Zhang (2008), with the CSPM and SPH bases beside it.

>>> import meshfree as mf
>>> builder = mf.basis.MSPH(kernel=mf.kernels.RevisedGaussian())
"""

from importlib.metadata import PackageNotFoundError, version

from . import basis, kernels, neighbors, plugins, verification

try:
    __version__ = version("meshfree")
except PackageNotFoundError:  # Running from a source tree that is not installed.
    __version__ = "0.0.0+unknown"

__all__ = ["basis", "kernels", "neighbors", "plugins", "verification", "__version__"]
