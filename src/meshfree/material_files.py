"""Materials from TOML files, by their registered names.

A material file has one ``[material]`` table. Its ``kind`` is the name under which a
material is registered in the ``meshfree.materials`` entry-point group (``meshfree info``
lists them); every other key is an argument of that class's constructor, in SI units. A
nested ``[material.eos]`` table gives the equation of state the same way, with a ``kind``
registered in ``meshfree.eos``, an optional ``[material.failure]`` table a failure
criterion registered in ``meshfree.failures`` (`meshfree.failure`), and for the composed
``kind = "solid"`` a ``[material.strength]`` table a flow-stress law registered in
``meshfree.flow_stresses`` (`meshfree.strength`). Plugin materials, EOS and
failure criteria work unchanged.

Example (the paper's 4340 steel)::

    [material]
    kind = "johnson_cook"
    shear_modulus = 82.9e9         # mu [Pa]
    yield_stress = 792e6           # A [Pa]
    ...
    [material.eos]
    kind = "linear_bulk"
    bulk_modulus = 169.1e9         # K [Pa]
    reference_density = 7830.0     # rho_0 [kg/m^3]
"""

from __future__ import annotations

import inspect
import tomllib
from pathlib import Path

import attrs

from . import plugins

__all__ = ["MaterialFileError", "load_material", "material_from_table", "component_from_table", "material_table"]


class MaterialFileError(ValueError):
    """A material file is missing, malformed, or names a key or value that is not allowed."""


def _parameters(cls) -> list[str]:
    if attrs.has(cls):
        return [a.alias or a.name for a in attrs.fields(cls) if a.init]
    return [name for name in inspect.signature(cls).parameters if name != "self"]


def component_from_table(kind: str, table: dict, where: str, nested: dict | None = None):
    """Construct the component registered as ``table["kind"]`` in ``kind``'s group from the
    table's other keys (plus ``nested`` components already built). ``where`` names the table
    in messages."""
    if "kind" not in table:
        names = ", ".join(sorted(plugins.available(kind)))
        raise MaterialFileError(f"{where}: the key 'kind' is missing; registered {kind} kinds: {names}")
    name = table["kind"]
    found = plugins.available(kind)
    if name not in found:
        raise MaterialFileError(f"{where}.kind = {name!r} is not a registered {kind}; registered: {', '.join(sorted(found))}")
    cls = found[name]
    allowed = _parameters(cls)
    arguments = dict(nested or {})
    for key, value in table.items():
        if key == "kind" or key in arguments:
            continue
        if key not in allowed:
            raise MaterialFileError(f"{where}.{key} is not a parameter of {name} ({cls.__name__}); allowed: {', '.join(allowed)}")
        if isinstance(value, dict):
            raise MaterialFileError(f"{where}.{key} is a table, but {name} takes a value for {key!r}")
        arguments[key] = value
    try:
        return cls(**arguments)
    except TypeError as error:
        raise MaterialFileError(f"{where} ({name}): {error}; parameters: {', '.join(allowed)}") from None
    except ValueError as error:
        raise MaterialFileError(f"{where} ({name}): {error}") from None


def material_from_table(table: dict, where: str = "[material]"):
    """A material from the contents of a ``[material]`` table (with ``eos``, ``failure`` and
    ``strength`` nested)."""
    if not isinstance(table, dict):
        raise MaterialFileError(f"{where} must be a table, got {table!r}")
    nested = {}
    for key, kind in (("eos", "eos"), ("failure", "failure"), ("strength", "flow_stress")):
        if key in table:
            if not isinstance(table[key], dict):
                raise MaterialFileError(f"{where}.{key} must be a table with a 'kind', got {table[key]!r}")
            nested[key] = component_from_table(kind, table[key], f"{where[:-1]}.{key}]")
    return component_from_table("material", table, where, nested)


def read_toml(path: Path, what: str, error_class):
    """(document, text) of a TOML file; ``error_class`` names the file as ``what`` when it
    cannot be read or parsed."""
    try:
        text = path.read_text()
    except OSError as error:
        raise error_class(f"{what} {str(path)!r} cannot be read: {error.strerror}") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as error:
        raise error_class(f"{what} {str(path)!r} is not valid TOML: {error}") from None


def load_material(path):
    """The material described by the TOML file at ``path`` (module docstring)."""
    path = Path(path)
    document = read_toml(path, "material file", MaterialFileError)[0]
    extra = sorted(set(document) - {"material"})
    if "material" not in document:
        raise MaterialFileError(f"material file {str(path)!r} has no [material] table (found: {', '.join(extra) or 'nothing'})")
    if extra:
        raise MaterialFileError(f"material file {str(path)!r}: unknown top-level key(s) {', '.join(extra)}; only [material] is read")
    return material_from_table(document["material"])


def material_table(material) -> dict:
    """The ``[material]`` table of a material (with its ``eos`` and ``failure`` tables): what a
    material file holds, so that `material_from_table` builds an equal material. Every
    component must be registered (its ``kind``)."""

    def table(component, kind):
        names = [name for name, cls in plugins.available(kind).items() if cls is type(component)]
        if not names:
            raise MaterialFileError(f"{type(component).__name__} is not a registered {kind}: it has no kind to write")
        result = {"kind": names[0]}
        for attribute in attrs.fields(type(component)):
            if not attribute.init:
                continue
            value = getattr(component, attribute.name)
            if attribute.name == "eos":
                value = table(value, "eos")
            elif attribute.name == "strength":
                value = table(value, "flow_stress")
            elif attribute.name == "failure":
                if value is None:
                    continue
                value = table(value, "failure")
            result[attribute.alias or attribute.name] = value
        return result

    return table(material, "material")
