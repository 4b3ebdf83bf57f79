"""The cylindrical Noh scene (Noh 1987; Batra & Zhang 2008, section 4.1): an ideal gas
(gamma = 5/3) at rest density 1, zero energy and pressure, moving toward the axis at unit
speed, and the components that run it."""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np

from ... import plugins
from ...dissipation import ArtificialHeatConduction, ArtificialViscosity, CompressionViscosity
from ...scenes import build_scene
from ...simulation import Simulation

__all__ = ["GAMMA", "LAGRANGIAN", "DEFAULT_VISCOSITY", "build", "preset_scene"]

GAMMA = 5.0 / 3.0
POST_SHOCK = {"density": 16.0, "pressure": 16.0 / 3.0, "radial_velocity": 0.0, "specific_energy": 0.5}
#: ``lagrangian=``: the registered name (``[formulation] kind``) of the collocation
#: formulation each value chooses.
LAGRANGIAN = {"total": "total_lagrangian", "updated": "updated_lagrangian"}
#: The error window of the Spheral Noh test at t = 0.6, which excludes the wall-heated core.
ERROR_WINDOW = (0.05, 0.35)


DEFAULT_VISCOSITY = CompressionViscosity(alpha=1.0, beta=2.0)


def build(
    *,
    particles: int = 800,
    basis: str = "msph",
    a_cs: float = 0.3,
    kernel=None,
    smoothing_ratio: float = 1.5,
    lagrangian: str = "total",
    artificial_viscosity: ArtificialViscosity | None = DEFAULT_VISCOSITY,
    mirror: bool = True,
    heat_conduction: ArtificialHeatConduction | None = None,
    courant_number: float = 0.2,
    compression_number: float | None = None,
    jitter: float = 0.0,
    seed: int = 0,
    failure_directory=".",
) -> Simulation:
    """The Noh scene of the paper (section 4.1): ``particles`` uniformly spaced on
    0 <= R <= 1 (one on the axis), ring masses of the tributary annuli (exact total mass pi),
    revised Gauss kernel (``kernel``: a registered name or a `Kernel`), h = 1.5 spacings, the
    chosen basis (a registered name), conservative smoothing with
    coefficient ``a_cs`` that deposits the kinetic energy it removes as heat, C_cfl =
    ``courant_number`` (0.2, eq. 3.22).

    Defaults that the paper does not state (docs/noh.md says why each is needed):
    ``lagrangian="total"`` (the basis on the initial positions, density from the motion),
    mirror particles at the axis, and ``CompressionViscosity(alpha=1, beta=2)``; pass
    ``artificial_viscosity=None`` for the paper's printed configuration, in which nothing
    heats the cold gas on the axis. In the total-Lagrangian form the smoothing acts on the
    velocity only, since the density follows from the positions; in the updated form it acts
    on density and velocity, as in eq. 3.23. ``heat_conduction`` (off by default, as in the
    paper) is the remedy for wall heating the paper names.

    ``jitter`` moves every particle but the one on the axis and the outer one by a uniform
    random offset of at most that fraction of the spacing (`meshfree.setups.jitter`, with
    ``seed``), keeping the lattice's ring masses: a disordered cloud.

    The scene is the preset's file shipped with the package (`preset_scene`) with these
    keywords filled in, built by `meshfree.scenes.build_scene` (the code of `meshfree run`).
    """
    if particles < 10:
        raise ValueError(f"particles must be at least 10, got {particles!r}")
    if not (np.isfinite(smoothing_ratio) and smoothing_ratio > 0.0):
        raise ValueError(f"smoothing_ratio (h / spacing) must be positive, got {smoothing_ratio!r}")
    plugins.lookup("basis", basis)  # an unknown name fails here, naming the registered ones
    if lagrangian not in LAGRANGIAN:
        raise ValueError(f"lagrangian must be one of {tuple(LAGRANGIAN)}, got {lagrangian!r}")
    if not (isinstance(jitter, (int, float)) and 0.0 <= jitter < 0.5):
        raise ValueError(f"jitter must be a fraction of the spacing in [0, 0.5), got {jitter!r}")
    document = preset_scene()
    document["body"].update(particles=int(particles), smoothing_ratio=smoothing_ratio, jitter=jitter, seed=seed)
    document["basis"].update(kind=basis, kernel=kernel if kernel is not None else "revised_gaussian")
    document["formulation"] = {"kind": LAGRANGIAN[lagrangian],
                               "balance": {"artificial_viscosity": artificial_viscosity,
                                           "heat_conduction": heat_conduction}}
    document["boundaries"][0]["mirror"] = mirror
    document["smoother"].update(coefficient=a_cs, fields=["velocity"] if lagrangian == "total" else ["density", "velocity"])
    document["time_step"].update(number=courant_number, compression_number=compression_number)
    return build_scene(document, name="noh.toml", failure_directory=failure_directory, own_messages=True).simulation


def preset_scene() -> dict:
    """The scene of the Noh preset as a mapping (`meshfree.scenes`), read from its file shipped
    with the package; `build` fills in its keywords."""
    with resources.files("meshfree.problems").joinpath("data", "noh.toml").open("rb") as handle:
        return tomllib.load(handle)
