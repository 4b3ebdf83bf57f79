"""The Taylor impact scene: any rod of any material on a rigid anvil (Batra & Zhang 2008,
section 4.2, whose anvil is smooth; the House-Lewis tests of its Table 1 are named presets).

Two formulations (docs/taylor.md):

- ``"variational"`` (default): Lagrangian MSPH with the internal force built as the
  transpose of the stress-power operator (`meshfree.formulations.VariationalSolid`), its
  reference configuration updated where the deformation passes ``reference_update``, an
  hourglass and a bulk viscosity whose work becomes heat, and the anvil as a plane of mirror
  symmetry over its contact (`meshfree.boundaries.RigidAnvil` with ``mirror=True``); every
  energy term is accounted for. The anvil has Coulomb friction, ``ANVIL_FRICTION`` by default
  (docs/taylor.md, "Friction at the anvil").
- ``"updated"``: the paper's updated-Lagrangian MSPH, the basis rebuilt every step, traction-
  free surfaces found at every step, the anvil as a velocity condition, and conservative
  smoothing (eq. 3.23) as the only dissipation.
"""

from __future__ import annotations

import csv
import tomllib
from importlib import resources

import numpy as np
from attrs import field, frozen, validators

from ... import plugins
from ...materials import JohnsonCook, Material
from ...scenes import build_scene
from ...simulation import Simulation

__all__ = ["Rod", "TEST_TABLE", "TEST7_REFERENCE", "HOUSE_LEWIS", "FORMULATIONS", "ANVIL_FRICTION", "PRESET_VALUE",
           "PRESET_KEYS", "build", "house_lewis", "preset_scene", "preset_owners"]


def _shipped_presets() -> tuple[str, ...]:
    """The names of the Taylor scene files shipped with the package, ``taylor_<name>.toml``,
    the default first."""
    names = [entry.name[len("taylor_"):-len(".toml")] for entry in resources.files("meshfree.problems").joinpath("data").iterdir()
             if entry.name.startswith("taylor_") and entry.name.endswith(".toml")]
    return tuple(sorted(names, key=lambda name: (name != "variational", name)))


#: The Taylor presets, one per scene file ``taylor_<name>.toml`` shipped with the package
#: (`preset_scene`); each names its formulation by registered kind. A new file is a new preset.
FORMULATIONS = _shipped_presets()


class _PresetValue:
    def __repr__(self):
        return "PRESET_VALUE"


#: The default of a keyword of `build` that sets a value of the preset's scene: keep the file's
#: value. A keyword given another value must name a value the preset's scene has.
PRESET_VALUE = _PresetValue()
#: The keywords of `build` that set one value of the preset's scene, by dotted key
#: (`meshfree.scenes.apply_overrides`); ``meshfree taylor``'s options map to the same keys.
PRESET_KEYS = {"hourglass": "formulation.hourglass.coefficient", "reference_update": "formulation.reference_update",
               "friction": "boundaries.1.friction", "a_cs": "smoother.coefficient"}


def _read_table(name):
    with resources.files("meshfree.problems").joinpath("data", name).open() as handle:
        return list(csv.DictReader(handle))


#: The twelve House-Lewis tests (initial diameter, length, speed; measured and MSPH results).
TEST_TABLE = {int(row["test"]): {k: float(v) for k, v in row.items() if k != "test"} for row in _read_table("taylor_table1.csv")}
#: Test 7 as reported by the paper, LS-DYNA and the experiment.
TEST7_REFERENCE = {row["quantity"]: row for row in _read_table("taylor_test7_paper.csv")}


def _positive(instance, attribute, value):
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"rod {attribute.name} must be positive and finite, got {value!r}")


@frozen(kw_only=True)
class Rod:
    """A cylindrical rod before impact: diameter and length [m], impact speed [m/s] toward
    the anvil, and initial temperature [K] (None: the material's room temperature)."""

    diameter: float = field(converter=float, validator=_positive)
    length: float = field(converter=float, validator=_positive)
    speed: float = field(converter=float, validator=_positive)
    temperature: float | None = field(default=None, validator=validators.optional(_positive))

    @property
    def radius(self) -> float:
        return 0.5 * self.diameter

    @property
    def kinetic_energy_per_mass(self) -> float:
        return 0.5 * self.speed**2


def house_lewis(test: int) -> Rod:
    """The rod of House-Lewis test ``test`` (1-12, the paper's Table 1)."""
    if test not in TEST_TABLE:
        raise ValueError(f"test must be one of {sorted(TEST_TABLE)}, got {test!r}")
    row = TEST_TABLE[test]
    return Rod(diameter=1e-3 * row["initial_diameter_mm"], length=1e-3 * row["initial_length_mm"],
               speed=row["impact_speed_m_s"])


#: The House-Lewis rods by test number; their material is the paper's 4340 steel.
HOUSE_LEWIS = {test: house_lewis(test) for test in TEST_TABLE}


def build(
    *,
    rod: Rod | None = None,
    test: int | None = None,
    material: Material | None = None,
    radial_particles: int = 20,
    smoothing_ratio: float = 1.5,
    basis: str = "msph",
    kernel=None,
    formulation: str = "variational",
    hourglass: float = PRESET_VALUE,
    reference_update: float | None = PRESET_VALUE,
    friction: float | None = PRESET_VALUE,
    a_cs: float = PRESET_VALUE,
    courant_number: float = 0.2,
    jitter: float = 0.0,
    seed: int = 0,
    failure_directory=".",
) -> Simulation:
    """A Taylor scene. Give ``rod`` (any `Rod`) or ``test`` (a House-Lewis preset; test 7
    when neither is given) and any solid ``material`` (default the paper's 4340 steel).
    ``basis`` and ``kernel`` are registered names (or a kernel instance); ``formulation`` is
    one of the presets (`FORMULATIONS`). Four keywords set a value of the preset's scene
    (`PRESET_KEYS`), and by default keep the file's (`PRESET_VALUE`); one that the chosen
    preset's scene does not have is refused, naming the presets that have it, so that nothing
    given is ignored. ``hourglass`` is the hourglass-viscosity coefficient of the variational
    formulation (0: off; its file's 0.1) and ``reference_update`` the principal stretch at
    which it updates its reference (None: never; its file's 0.8); ``friction`` the anvil's
    coefficient of Coulomb friction (its file's ``ANVIL_FRICTION``; None also keeps it; the
    updated preset's anvil is smooth); ``a_cs`` the conservative-smoothing coefficient of the
    updated one (its file's 0.3). ``jitter`` moves the particles by
    uniform random offsets of at most that fraction of the spacing (`meshfree.setups.jitter`,
    with ``seed``); those on the axis, the mantle, the impact face and the free end stay on
    their surface, and the ring masses are the lattice's.

    The scene is the preset's file shipped with the package (`preset_scene`), with these
    keywords filled in, built by `meshfree.scenes.build_scene`: the code that builds every
    scene file (`meshfree run`)."""
    if rod is not None and test is not None:
        raise ValueError(f"give either rod= or test=, not both (got test={test!r})")
    if rod is None:
        rod = house_lewis(7 if test is None else test)
    document = preset_scene(formulation)
    if friction is None:
        friction = PRESET_VALUE
    given = {"hourglass": hourglass, "reference_update": reference_update, "friction": friction, "a_cs": a_cs}
    for keyword, value in given.items():
        if value is not PRESET_VALUE and not _holds(document, PRESET_KEYS[keyword]):
            owners = " or ".join(repr(name) for name in preset_owners(PRESET_KEYS[keyword]))
            raise ValueError(f"{keyword}={value!r} sets {PRESET_KEYS[keyword]} of the scene, which the {formulation!r} "
                             f"preset does not have (it would be ignored): it needs formulation={owners}")
    if friction is not PRESET_VALUE and not (isinstance(friction, (int, float)) and np.isfinite(friction)
                                             and friction >= 0.0):
        raise ValueError(f"friction (the anvil's coefficient of friction) must be a number >= 0, got {friction!r}")
    material = material if material is not None else JohnsonCook.low_strength_4340_steel()
    if not isinstance(material, Material):
        raise ValueError(f"material must be a meshfree Material, got {material!r}")
    missing = {"deviatoric_stress", "plastic_work"} - set(material.internal_fields)
    if missing:
        raise ValueError(f"a Taylor rod needs a solid material with {sorted(missing)}; {material.name} has "
                         f"internal fields {sorted(material.internal_fields) or 'none'}")
    melt = getattr(material, "melt_temperature", None)
    if rod.temperature is not None and melt is not None and not rod.temperature < melt:
        raise ValueError(f"the rod's temperature {rod.temperature!r} K is not below the melting temperature {melt!r} K "
                         f"of {material.name}: it would have no strength")
    if not (np.isfinite(smoothing_ratio) and smoothing_ratio > 0.0):
        raise ValueError(f"smoothing_ratio (h / spacing) must be positive, got {smoothing_ratio!r}")
    if not (isinstance(radial_particles, (int, np.integer)) and radial_particles >= 3):
        raise ValueError(f"radial_particles must be an integer of at least 3, got {radial_particles!r}")
    if not (isinstance(jitter, (int, float)) and 0.0 <= jitter < 0.5):
        raise ValueError(f"jitter must be a fraction of the spacing in [0, 0.5), got {jitter!r}")
    plugins.lookup("basis", basis)  # an unknown name fails here, naming the registered ones
    if isinstance(kernel, str) or kernel is None:
        kernel = plugins.lookup("kernel", kernel or "revised_gaussian")()
    body = document["body"]
    body.update(upper=[rod.radius, rod.length], particles=int(radial_particles), smoothing_ratio=smoothing_ratio,
                velocity=[0.0, -rod.speed], material=material, jitter=jitter, seed=seed)
    if rod.temperature is not None and "temperature" in material.internal_fields:
        body["temperature"] = rod.temperature
    document["basis"].update(kind=basis, kernel=kernel)
    document["time_step"]["number"] = courant_number
    if hourglass is not PRESET_VALUE and not hourglass > 0.0:
        del document["formulation"]["hourglass"]
        given["hourglass"] = PRESET_VALUE
    for keyword, value in given.items():
        if value is not PRESET_VALUE:
            *path, last = PRESET_KEYS[keyword].split(".")
            _node(document, path)[last] = value  # None stays (reference_update=None: never)
    return build_scene(document, name=f"taylor_{formulation}.toml", failure_directory=failure_directory,
                       own_messages=True).simulation


def preset_scene(formulation: str = "variational") -> dict:
    """The scene the preset of ``formulation`` builds, as a mapping (`meshfree.scenes`), read
    from its file shipped with the package; `build` fills in the rod, the material and its
    keywords."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of the presets {FORMULATIONS} (the package's taylor_<name>.toml "
                         f"files), got {formulation!r}")
    with resources.files("meshfree.problems").joinpath("data", f"taylor_{formulation}.toml").open("rb") as handle:
        return tomllib.load(handle)


def preset_owners(key: str) -> list[str]:
    """The presets whose scene has the value at dotted ``key``."""
    return [name for name in FORMULATIONS if _holds(preset_scene(name), key)]


def _node(document, path):
    node = document
    for part in path:
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def _holds(document, key: str) -> bool:
    """Whether ``document`` has a value at dotted ``key`` (an index selects a table of an array)."""
    node = document
    for part in key.split("."):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return False
    return True


#: The anvil's coefficient of Coulomb friction for the variational formulation: the top of the
#: range 0-0.3 over which it was measured, calibrated on House-Lewis test 7 alone (its face
#: diameter falls monotonically with it) and kept for every rod (docs/taylor.md, "Friction at
#: the anvil").
ANVIL_FRICTION = preset_scene("variational")["boundaries"][1]["friction"]  # one value: the preset file's
