"""Scene files: any simulation described in TOML, built from registered components.

A scene names every component as it is registered (``meshfree info`` lists them) with
``kind = "..."``; the table's other keys are the constructor's arguments, in SI units. A
table inside a component's table is a component too: with a ``kind`` it is looked up in the
registry of the kind the parameter takes (``artificial_viscosity = {kind = "compression"}``),
without one it builds the parameter's own class (``[formulation.hourglass]``). Plugin
components work in scenes unchanged. A scene builds exactly what it names.

Top-level keys and tables::

    end_time = 100e-6                 # [s]; `meshfree run --end-time` overrides it
    [geometry]   kind = "axisymmetric"   (planar takes dimension = 1, 2 or 3)
    [body]       the particles (below), or one [[bodies]] table per body, each with a name
                 and the keys of a [body] table (`meshfree.bodies`)
    [basis]      kind = "msph", kernel = "revised_gaussian" (or a [basis.kernel] table)
    [formulation]  kind = "variational_solid" ...
    [[boundaries]] kind = "symmetry_axis" ... (one table per boundary, in order)
    [smoother]   kind = "conservative_smoothing" ... (optional)
    [integrator] kind = "central_difference" (optional; the default)
    [time_step]  number = 0.2 ... (kind = "courant", `CourantTimeStep`, the default; optional)
    [output]     vtk_every = 10e-6, vtk_revolve = false (optional)
    [stop]       plastic_work_settled = {window = 5e-6, tolerance = 1e-3},
                 kinetic_energy_below = {fraction = 0.02} (optional; the run ends when all
                 hold, at end_time at the latest; `meshfree.callbacks`)

The body is a lattice filling the box ``lower``-``upper`` (one value per coordinate, e.g.
(R, Z) for an axisymmetric body) with the given ``spacing``, or with ``particles`` along the
first coordinate and the same spacing, as near as fits, along the others. Each particle's
volume is the geometry's tributary volume (rings in axisymmetric geometry). Or it is read
from a ``particle_file``: a ``.npz`` file, relative to the scene, with ``position`` (n, d)
and ``volume`` (n,) [m^d, rings in axisymmetric geometry], and optionally
``smoothing_length`` (n,). Its keys:

- ``lower``, ``upper``, and ``spacing`` or ``particles``; or ``particle_file``;
- ``cylinder = {axis = 2, radius = R, centre = [0, 0]}`` (3-D): only the lattice's
  particles within ``radius`` of the line along ``axis`` through ``centre`` (the other two
  coordinates, default the origin), e.g. a rod, or the quarter of one in the box
  ``[0, 0, 0]``-``[R, R, L]`` with `SymmetryPlane` boundaries at X = 0 and Y = 0. Each keeps
  its box cell, so the mass differs from the cylinder's by the staircase of cells at the rim,
  O(spacing / radius) (docs/taylor-3d.md gives it for the 3-D rod);
- ``rotation = {axis = 1, degrees = 10.0, about = [x, y, z]}``: the lattice turned rigidly by
  ``degrees`` about the line along ``axis`` through ``about`` (3-D; in 2-D about the point
  ``about``, with no ``axis``), after the cut and the jitter, e.g. a rod tilted against the
  anvil for an oblique impact (``examples/scenes/oblique_impact_3d.toml``);
- ``smoothing_ratio``: h / spacing (first coordinate's spacing) of a lattice, or
  ``smoothing_length`` [m] of a particle file without one;
- ``material``: a material table (as in a material file), or ``material_file``: the path of
  a material file, relative to the scene file;
- ``density``: the initial density (default the EOS's reference density);
- ``jitter``, ``seed``: a lattice's particles moved by uniform random offsets of at most
  ``jitter`` spacings, each on the box's faces staying on its face (`meshfree.setups.jitter`);
- ``velocity``: a uniform initial velocity, one value per coordinate, or ``radial_velocity``:
  a velocity along R, zero on the axis (radial and axisymmetric geometries);
- any other state field with a uniform initial value (``specific_energy``, ``temperature``).

A mistake names the key, its line in the file, and what is allowed (`SceneError`).

A scene is also a Python mapping: `build_scene` builds one (the presets of
`meshfree.problems` read their scene files shipped with the package and build them so), and
`apply_overrides` changes it by dotted keys (``formulation.hourglass.coefficient``,
``boundaries.1.friction``), as ``meshfree run --set KEY=VALUE`` does. In a mapping, a
component may also be given as the object itself (``body.material``, ``basis.kernel``).
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path

import attrs
import numpy as np

from . import plugins
from .material_files import MaterialFileError, load_material, material_from_table, read_toml
from .particles import FIELD_KINDS

__all__ = ["SceneError", "Scene", "load_scene", "build_scene", "apply_overrides", "parse_override"]

TOP_LEVEL = {"end_time", "geometry", "body", "bodies", "basis", "formulation", "boundaries", "smoother", "integrator",
             "time_step", "output", "stop"}
BODY_KEYS = {"lower", "upper", "spacing", "particles", "smoothing_ratio", "particle_file", "smoothing_length", "cylinder",
             "rotation",
             "material", "material_file", "density", "velocity", "radial_velocity", "jitter", "seed"}
OUTPUT_KEYS = {"vtk_every", "vtk_revolve"}
#: The stop criteria a scene's [stop] table can combine (all must hold), by key.
STOP_KEYS = ("plastic_work_settled", "kinetic_energy_below")


class SceneError(ValueError):
    """A scene file that cannot be built: the message names the key, its line and what is allowed."""


class _Lines:
    """Where each key of a TOML text is: (table path, key) -> line number. Table paths are
    dotted (``formulation.hourglass``), arrays of tables indexed (``boundaries[1]``)."""

    def __init__(self, text: str):
        self.lines: dict[tuple[str, str], int] = {}
        self.tables: dict[str, int] = {}
        counts: dict[str, int] = {}
        current = ""
        for number, line in enumerate(text.splitlines(), start=1):
            stripped = line.split("#", 1)[0].strip()
            if match := re.fullmatch(r"\[\[\s*([\w.]+)\s*\]\]", stripped):
                name = match.group(1)
                counts[name] = counts.get(name, -1) + 1
                current = f"{name}[{counts[name]}]"
                self.tables[current] = number
            elif match := re.fullmatch(r"\[\s*([\w.]+)\s*\]", stripped):
                current = self._indexed(match.group(1), counts)
                self.tables[current] = number
            elif match := re.match(r"([\w\"-]+)\s*=", stripped):
                self.lines.setdefault((current, match.group(1).strip('"')), number)

    @staticmethod
    def _indexed(name, counts):
        head, _, rest = name.partition(".")
        if head in counts:  # a table inside the latest element of an array of tables
            return f"{head}[{counts[head]}]" + (f".{rest}" if rest else "")
        return name

    def at(self, path: str, key: str | None = None) -> str:
        if key is not None and (path, key) in self.lines:
            return f"line {self.lines[(path, key)]}"
        if key is not None and "." in path:  # an inline table: the line of its key in the parent
            parent, _, child = path.rpartition(".")
            if (parent, child) in self.lines:
                return f"line {self.lines[(parent, child)]}"
        if path in self.tables:
            return f"line {self.tables[path]}"
        return "the file"


@attrs.frozen
class Scene:
    """A built scene: the `Simulation`, its end time and its outputs' settings."""

    simulation: object
    end_time: float
    vtk_every: float | None
    vtk_revolve: bool
    source: dict
    #: A fresh stop criterion for each run (they keep memory), or None.
    stop: object = None

    def stop_when(self):
        """A new stop criterion of this scene (None without a [stop] table)."""
        return None if self.stop is None else self.stop()


def load_scene(path, *, failure_directory=".", kernel: str | None = None, overrides=None) -> Scene:
    """Read and build the scene file at ``path`` (module docstring); ``kernel``, a registered
    kernel name, replaces the one the scene's basis names; ``overrides`` (dotted key ->
    value) change the file's values first (`apply_overrides`)."""
    path = Path(path)
    document, text = read_toml(path, "scene file", SceneError)
    if kernel is not None:
        basis = document.get("basis")
        if not isinstance(basis, dict):
            raise SceneError(f"{path.name}: --kernel {kernel} replaces the [basis] kernel, but the scene has no [basis] table")
        basis["kernel"] = kernel
    if overrides:
        document = apply_overrides(document, overrides, where=path.name)
    return _Builder(path, _Lines(text)).scene(document, failure_directory)


def build_scene(document: dict, *, name: str = "scene", directory=".", failure_directory=".",
                own_messages: bool = False) -> Scene:
    """Build a scene from a mapping laid out as a scene file (module docstring); ``name``
    names it in messages, ``directory`` is where its relative paths start. With
    ``own_messages`` a component that refuses its parameters raises its own message alone
    (for a preset, whose user typed keywords, not the scene's tables)."""
    return _Builder(Path(directory) / name, _Lines(""), own_messages=own_messages).scene(document, failure_directory)


def parse_override(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of ``--set``: the value read as TOML (a number, a boolean, a quoted
    string, a list, an inline table; a bare word is taken as a string)."""
    import tomllib

    key, separator, value = text.partition("=")
    key = key.strip()
    if not separator or not key:
        raise SceneError(f"--set {text!r}: expected KEY=VALUE, e.g. formulation.hourglass.coefficient=0.2")
    try:
        return key, tomllib.loads(f"value = {value.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        return key, value.strip()


def apply_overrides(document: dict, overrides, *, where: str = "scene") -> dict:
    """A copy of ``document`` with each dotted key of ``overrides`` (a mapping, or pairs) set
    to its value; an index selects an element of an array of tables (``boundaries.1.friction``);
    the value None removes the key. A key through a value that is not a table names both."""
    import copy

    result = copy.deepcopy(document)
    for key, value in (overrides.items() if isinstance(overrides, dict) else overrides):
        parts = key.split(".")
        node = result
        for depth, part in enumerate(parts[:-1]):
            done = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                if not (part.isdigit() and int(part) < len(node)):
                    raise SceneError(f"{where}: {key} = {value!r}: {done!r} must index one of the {len(node)} tables")
                node = node[int(part)]
            elif isinstance(node, dict):
                if part not in node and value is not None:
                    node[part] = {}
                node = node.get(part)
                if node is None:
                    break
            else:
                raise SceneError(f"{where}: {key} = {value!r}: {'.'.join(parts[:depth])!r} is a value, not a table")
        else:
            last = parts[-1]
            if isinstance(node, list):
                if not (last.isdigit() and int(last) < len(node)):
                    raise SceneError(f"{where}: {key} = {value!r}: {last!r} must index one of the {len(node)} tables")
                node[int(last)] = value
            elif not isinstance(node, dict):
                raise SceneError(f"{where}: {key} = {value!r}: {'.'.join(parts[:-1])!r} is a value, not a table")
            elif value is None:
                node.pop(last, None)
            else:
                node[last] = value
    return result


class _Builder:
    #: The table a body's mistakes are reported in: [body], or [[bodies]] number k.
    body_table = "body"

    def __init__(self, path: Path, lines: _Lines, own_messages: bool = False):
        self.path, self.lines, self.own_messages = path, lines, own_messages

    def fail(self, table: str, key: str | None, message: str):
        where = f"[{table}]" + (f".{key}" if key else "") if table else (key or "the scene")
        place = self.lines.at(table, key)
        prefix = self.path.name if place == "the file" else f"{self.path.name}, {place}"
        raise SceneError(f"{prefix}: {where} {message}")

    # ------------------------------------------------------------------ the scene
    def scene(self, document: dict, failure_directory) -> Scene:
        from .simulation import ConfigurationError, Simulation

        for key in document:
            if key not in TOP_LEVEL:
                self.fail("", key, f"is not a scene key; allowed: {', '.join(sorted(TOP_LEVEL))}")
        for key in ("geometry", "basis", "formulation"):
            if key not in document:
                self.fail("", None, f"needs a [{key}] table")
        if ("body" in document) == ("bodies" in document):
            self.fail("", None, "needs either a [body] table or one [[bodies]] table per body (not both)")
        end_time = document.get("end_time")
        if end_time is not None and not (isinstance(end_time, (int, float)) and np.isfinite(end_time) and end_time > 0):
            self.fail("", "end_time", f"must be a positive time in seconds, got {end_time!r}")
        geometry = self.component("geometry", document["geometry"], "geometry")
        if "body" in document:
            material, initial = self.body(document["body"], geometry)
            bodies = ()
        else:
            bodies = self.bodies(document["bodies"], geometry)
            material = initial = None
        basis = self.component("basis", document["basis"], "basis")
        formulation = self.component("formulation", document["formulation"], "formulation")
        boundaries = document.get("boundaries", [])
        if not isinstance(boundaries, list):
            self.fail("", "boundaries", "is a list of tables: write each as [[boundaries]]")
        boundaries = [self.component("boundary", table, f"boundaries[{k}]") for k, table in enumerate(boundaries)]
        smoother = self.component("smoother", document["smoother"], "smoother") if "smoother" in document else None
        extra = {}
        for key, default in (("time_step", "courant"), ("integrator", "central_difference")):
            if key in document:
                table = document[key]
                if isinstance(table, dict) and "kind" not in table:
                    table = {"kind": default, **table}  # the one meshfree ships
                extra[key] = self.component(key, table, key)
        output = document.get("output", {})
        for key in output:
            if key not in OUTPUT_KEYS:
                self.fail("output", key, f"is not an output setting; allowed: {', '.join(sorted(OUTPUT_KEYS))}")
        vtk_every = output.get("vtk_every")
        if vtk_every is not None and not (isinstance(vtk_every, (int, float)) and vtk_every > 0):
            self.fail("output", "vtk_every", f"must be a positive time in seconds, got {vtk_every!r}")
        stop = self.stop(document.get("stop"))
        try:
            simulation = Simulation(initial=initial, bodies=bodies, geometry=geometry, basis=basis, material=material,
                                    formulation=formulation, boundaries=boundaries, smoother=smoother,
                                    failure_directory=failure_directory, **extra)
        except ConfigurationError as error:
            if self.own_messages:
                raise
            raise SceneError(f"{self.path.name}: the scene's components do not fit together: {error}") from None
        return Scene(simulation=simulation, end_time=end_time, vtk_every=vtk_every,
                     vtk_revolve=bool(output.get("vtk_revolve", False)), source=document, stop=stop)

    def stop(self, table):
        """A factory of the [stop] table's criterion (all of them must hold), or None."""
        from .callbacks import AllOf, KineticEnergyBelow, PlasticWorkSettled

        if table is None:
            return None
        classes = {"plastic_work_settled": PlasticWorkSettled, "kinetic_energy_below": KineticEnergyBelow}
        if not isinstance(table, dict) or not table:
            self.fail("", "stop", f"is a table of one or more of {', '.join(STOP_KEYS)}")
        arguments = {}
        for key, value in table.items():
            if key not in classes:
                self.fail("stop", key, f"is not a stop criterion; allowed: {', '.join(STOP_KEYS)}")
            if not isinstance(value, dict):
                self.fail("stop", key, f"is a table of {classes[key].__name__}'s parameters, got {value!r}")
            try:
                classes[key](**value)  # checked now, made afresh for each run
            except (TypeError, ValueError) as error:
                self.fail("stop", key, f"({classes[key].__name__}): {error}")
            arguments[key] = value
        return lambda: AllOf(*(classes[key](**value) for key, value in arguments.items()))

    def bodies(self, tables, geometry) -> tuple:
        """The `meshfree.bodies.Body` of each [[bodies]] table: a body table with a ``name``."""
        from .bodies import Body

        if not isinstance(tables, list) or not tables:
            self.fail("", "bodies", "is a list of body tables: write each as [[bodies]] with a name")
        bodies = []
        for index, table in enumerate(tables):
            self.body_table = f"bodies[{index}]"
            if not isinstance(table, dict):
                self.fail("", "bodies", "is a list of body tables: write each as [[bodies]] with a name")
            name = table.get("name")
            if not (isinstance(name, str) and name):
                self.fail(self.body_table, "name", f"must name the body (a non-empty string), got {name!r}")
            material, initial = self.body({key: value for key, value in table.items() if key != "name"}, geometry)
            bodies.append(Body(name=name, material=material, initial=initial))
        self.body_table = "body"
        return tuple(bodies)

    def body(self, table, geometry):
        if not isinstance(table, dict):
            self.fail("", self.body_table, "must be a table")
        for key in table:
            if key not in BODY_KEYS and key not in FIELD_KINDS:
                self.fail(self.body_table, key, f"is not a body key; allowed: {', '.join(sorted(BODY_KEYS))} and uniform "
                                       f"initial values of state fields ({', '.join(sorted(FIELD_KINDS))})")
        dim = geometry.dim
        if "particle_file" in table:
            points, volumes, smoothing_length = self.particle_file(table, dim)
        else:
            points, volumes, smoothing_length = self.lattice(table, geometry)
        material = self.material(table)
        density = table.get("density", getattr(getattr(material, "eos", None), "reference_density", None))
        if not (isinstance(density, (int, float)) and density > 0):
            self.fail(self.body_table, "density", f"must be a positive density in kg/m^3 (the EOS gives none), got {density!r}")
        n = points.shape[0]
        initial = {"position": points, "mass": density * volumes, "density": np.full(n, float(density)),
                   "smoothing_length": smoothing_length, **material.internal_fields}
        if "velocity" in table and "radial_velocity" in table:
            self.fail(self.body_table, "radial_velocity", "and velocity both set the velocity; give one")
        if "radial_velocity" in table:
            if geometry.radial_axis is None:
                self.fail(self.body_table, "radial_velocity", f"needs a radial axis; {geometry.name} geometry has none")
            velocity = np.zeros((n, dim))
            axis = geometry.radial_axis
            velocity[:, axis] = np.where(points[:, axis] > 0.0, float(table["radial_velocity"]), 0.0)
            initial["velocity"] = velocity
        else:
            initial["velocity"] = np.broadcast_to(self.vector(table, "velocity", dim, default=0.0), (n, dim)).copy()
        for key, value in table.items():
            if key in FIELD_KINDS and key not in ("velocity", "density", "smoothing_length"):
                if not isinstance(value, (int, float)):
                    self.fail(self.body_table, key, f"is a uniform initial value (a number), got {value!r}")
                initial[key] = float(value)
        return material, initial

    def lattice(self, table, geometry):
        """Points, tributary volumes and smoothing length of a lattice body."""
        dim = geometry.dim
        if "smoothing_length" in table:
            self.fail(self.body_table, "smoothing_length", "belongs to a particle_file body; a lattice takes smoothing_ratio")
        lower, upper = self.vector(table, "lower", dim), self.vector(table, "upper", dim)
        if not np.all(upper > lower):
            self.fail(self.body_table, "upper", f"must exceed lower along every coordinate; got lower {lower.tolist()}, "
                                       f"upper {upper.tolist()}")
        if ("spacing" in table) == ("particles" in table):
            self.fail(self.body_table, None, "needs exactly one of spacing (m) and particles (along the first coordinate)")
        if "particles" in table:
            count = table["particles"]
            if not (isinstance(count, int) and count >= 3):
                self.fail(self.body_table, "particles", f"must be an integer of at least 3, got {count!r}")
            spacing = (upper[0] - lower[0]) / (count - 1)
        else:
            spacing = table["spacing"]
            if not (isinstance(spacing, (int, float)) and spacing > 0):
                self.fail(self.body_table, "spacing", f"must be a positive length in metres, got {spacing!r}")
        axes = [np.linspace(lo, hi, int(round((hi - lo) / spacing)) + 1) for lo, hi in zip(lower, upper)]
        if any(axis.size < 2 for axis in axes):
            self.fail(self.body_table, "spacing", f"{spacing!r} m leaves fewer than two particles along a coordinate")
        points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
        spacings = tuple(axis[1] - axis[0] for axis in axes)
        volumes = geometry.lattice_volumes(points, spacings if dim > 1 else spacings[0], lower, upper)
        ratio = table.get("smoothing_ratio", 1.5)
        if not (isinstance(ratio, (int, float)) and ratio > 0):
            self.fail(self.body_table, "smoothing_ratio", f"must be a positive h / spacing, got {ratio!r}")
        if "cylinder" in table:
            inside = self.cylinder(table["cylinder"], points, geometry)
            points, volumes = points[inside], volumes[inside]
        jitter, seed = table.get("jitter", 0.0), table.get("seed", 0)
        if not (isinstance(jitter, (int, float)) and 0.0 <= jitter < 0.5):
            self.fail(self.body_table, "jitter", f"must be a fraction of the spacing in [0, 0.5), got {jitter!r}")
        if not (isinstance(seed, int) and not isinstance(seed, bool)):
            self.fail(self.body_table, "seed", f"must be an integer, got {seed!r}")
        if jitter:
            from .setups import jitter as jittered

            points = jittered(points, np.asarray(spacings), jitter, lower=lower, upper=upper, seed=seed)
        if "rotation" in table:
            points = self.rotated(table["rotation"], points, geometry)
        return points, volumes, ratio * spacings[0]

    def rotated(self, table, points, geometry) -> np.ndarray:
        """The lattice turned by the body's ``rotation`` (module docstring)."""
        dim = geometry.dim
        allowed = {"axis", "degrees", "about"} if dim == 3 else {"degrees", "about"}
        if geometry.radial_axis is not None or dim == 1:
            self.fail(self.body_table, "rotation", f"turns a planar 2-D or 3-D lattice; the geometry is {dim}-D "
                                                   f"{geometry.name}")
        if not isinstance(table, dict) or set(table) - allowed or "degrees" not in table:
            self.fail(self.body_table, "rotation", f"is a table of {', '.join(sorted(allowed))} (degrees required), "
                                                   f"got {table!r}")
        degrees = table["degrees"]
        if not (isinstance(degrees, (int, float)) and np.isfinite(degrees)):
            self.fail(self.body_table, "rotation", f"degrees must be a finite angle, got {degrees!r}")
        about = table.get("about", [0.0] * dim)
        if not (isinstance(about, list) and len(about) == dim and all(isinstance(c, (int, float)) for c in about)):
            self.fail(self.body_table, "rotation", f"about must be a point of {dim} coordinates, got {about!r}")
        axis = table.get("axis", 2)
        if not (isinstance(axis, int) and not isinstance(axis, bool) and 0 <= axis <= 2):
            self.fail(self.body_table, "rotation", f"axis must be 0, 1 or 2, got {axis!r}")
        angle = np.radians(degrees)
        # the right-handed rotation about the axis: the two other coordinates (a, b) in cyclic order
        a, b = ((1, 2), (2, 0), (0, 1))[axis] if dim == 3 else (0, 1)
        centre = np.asarray(about, dtype=float)
        turned = points - centre
        first, second = turned[:, a].copy(), turned[:, b].copy()
        turned[:, a] = np.cos(angle) * first - np.sin(angle) * second
        turned[:, b] = np.sin(angle) * first + np.cos(angle) * second
        return turned + centre

    def cylinder(self, table, points, geometry) -> np.ndarray:
        """The lattice particles inside the body's ``cylinder`` (module docstring)."""
        if geometry.dim != 3 or geometry.radial_axis is not None:
            self.fail(self.body_table, "cylinder", f"cuts a rod out of a 3-D planar lattice; the geometry is "
                                          f"{geometry.dim}-D {geometry.name}")
        if not isinstance(table, dict) or set(table) - {"axis", "radius", "centre"} or "radius" not in table:
            self.fail(self.body_table, "cylinder", f"is a table {{axis = 0-2, radius = R [m], centre = [a, b]}} (radius "
                                          f"required), got {table!r}")
        axis, radius = table.get("axis", 2), table["radius"]
        if not (isinstance(axis, int) and not isinstance(axis, bool) and 0 <= axis <= 2):
            self.fail(self.body_table, "cylinder", f"axis must be 0, 1 or 2, got {axis!r}")
        if not (isinstance(radius, (int, float)) and np.isfinite(radius) and radius > 0):
            self.fail(self.body_table, "cylinder", f"radius must be a positive length in metres, got {radius!r}")
        centre = table.get("centre", [0.0, 0.0])
        if not (isinstance(centre, list) and len(centre) == 2 and all(isinstance(c, (int, float)) for c in centre)):
            self.fail(self.body_table, "cylinder", f"centre must be two numbers (the coordinates other than axis {axis}), "
                                          f"got {centre!r}")
        across = [a for a in range(3) if a != axis]
        distance = np.hypot(points[:, across[0]] - centre[0], points[:, across[1]] - centre[1])
        inside = distance <= radius * (1.0 + 1e-9)
        if not inside.any():
            self.fail(self.body_table, "cylinder", f"of radius {radius!r} m holds none of the lattice's particles")
        return inside

    def particle_file(self, table, dim):
        """Points, volumes and smoothing lengths of a body read from a .npz file."""
        for key in ("lower", "upper", "spacing", "particles", "smoothing_ratio"):
            if key in table:
                self.fail(self.body_table, key, "belongs to a lattice; a body from a particle_file takes smoothing_length")
        path = self.path.parent / str(table["particle_file"])
        try:
            with np.load(path) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError) as error:
            self.fail(self.body_table, "particle_file", f"= {str(path)!r} cannot be read as a .npz file ({error})")
        missing = sorted({"position", "volume"} - set(arrays))
        if missing:
            self.fail(self.body_table, "particle_file", f"= {str(path)!r} has no {', '.join(missing)} (it holds "
                                               f"{', '.join(sorted(arrays))})")
        points, volumes = np.asarray(arrays["position"], float), np.asarray(arrays["volume"], float)
        if points.ndim != 2 or points.shape[1] != dim or volumes.shape != (points.shape[0],):
            self.fail(self.body_table, "particle_file", f"needs position (n, {dim}) and volume (n,), got {points.shape} and "
                                               f"{volumes.shape}")
        if not (np.all(np.isfinite(points)) and np.all(volumes > 0)):
            self.fail(self.body_table, "particle_file", "needs finite positions and positive volumes")
        if "smoothing_length" in arrays:
            if "smoothing_length" in table:
                self.fail(self.body_table, "smoothing_length", "is also in the particle file; give it in one place")
            smoothing_length = np.asarray(arrays["smoothing_length"], float)
        elif "smoothing_length" in table:
            smoothing_length = table["smoothing_length"]
        else:
            self.fail(self.body_table, None, "needs smoothing_length [m]: the particle file has none")
        if not np.all(np.asarray(smoothing_length) > 0):
            self.fail(self.body_table, "smoothing_length", f"must be positive, got {smoothing_length!r}")
        return points, volumes, smoothing_length

    def material(self, table):
        from .materials import Material

        if isinstance(table.get("material"), Material) and "material_file" not in table:
            return table["material"]  # given as the object (a scene built from Python)
        if ("material" in table) == ("material_file" in table):
            self.fail(self.body_table, None, "needs exactly one of a [body.material] table and material_file")
        try:
            if "material_file" in table:
                return load_material(self.path.parent / table["material_file"])
            return material_from_table(table["material"], "[body.material]")
        except MaterialFileError as error:
            key = "material_file" if "material_file" in table else "material"
            raise SceneError(f"{self.path.name}, {self.lines.at('body', key)}: {error}") from None

    def vector(self, table, key, dim, default=None):
        value = table.get(key, default)
        if value is None:
            self.fail(self.body_table, key, f"is missing: {dim} value(s), one per coordinate")
        array = np.asarray(value, dtype=float) if isinstance(value, (list, int, float)) else None
        if array is None or not (array.ndim == 0 or array.shape == (dim,)) or not np.all(np.isfinite(array)):
            self.fail(self.body_table, key, f"takes {dim} number(s), one per coordinate, got {value!r}")
        return np.broadcast_to(array, (dim,)).astype(float)

    # ------------------------------------------------------------------ components
    def component(self, kind: str, table, where: str):
        """The component registered as ``table["kind"]`` in ``kind``'s group (a bare string
        is a kind with no parameters)."""
        if isinstance(table, str):
            table = {"kind": table}
        if not isinstance(table, dict):
            self.fail(where, None, f"must be a table with a 'kind', got {table!r}")
        found = plugins.available(kind)
        if "kind" not in table:
            self.fail(where, None, f"needs a 'kind'; registered {kind} kinds: {', '.join(sorted(found))}")
        if table["kind"] not in found:
            self.fail(where, "kind", f"= {table['kind']!r} is not a registered {kind}; registered: "
                                     f"{', '.join(sorted(found))}")
        return self.instance(found[table["kind"]], {k: v for k, v in table.items() if k != "kind"}, where)

    def instance(self, cls, table, where: str):
        """``cls`` from the table's keys, nested tables built as components of the type each
        parameter takes."""
        if not isinstance(table, dict):
            self.fail(where, None, f"must be a table of {cls.__name__}'s parameters, got {table!r}")
        try:
            resolved = attrs.resolve_types(cls)
        except Exception:  # an annotation that cannot be evaluated: take the values as they are
            resolved = cls
        fields = {field.alias or field.name: field for field in attrs.fields(resolved) if field.init}
        arguments = {}
        for key, value in table.items():
            if key not in fields:
                self.fail(where, key, f"is not a parameter of {cls.__name__}; allowed: {', '.join(fields) or 'none'}")
            kind = self._registered_kind(fields[key].type)
            if isinstance(value, dict) or (isinstance(value, str) and kind is not None):
                arguments[key] = self.nested(fields[key].type, kind, value, f"{where}.{key}")
            else:
                arguments[key] = value
        try:
            return cls(**arguments)
        except (TypeError, ValueError) as error:
            if self.own_messages:
                raise SceneError(str(error)) from None
            self.fail(where, None, f"({cls.__name__}): {error}")

    @staticmethod
    def _classes(annotation) -> list:
        """The classes a parameter's annotation allows (the members of a union)."""
        if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
            candidates = typing.get_args(annotation)
        else:
            candidates = (annotation,)
        return [candidate for candidate in candidates if isinstance(candidate, type) and candidate is not type(None)]

    def _registered_kind(self, annotation):
        """The registry kind whose base class a parameter's annotation allows, or None."""
        for kind in plugins.GROUPS:
            base = plugins._base_class(kind)
            if any(issubclass(candidate, base) for candidate in self._classes(annotation)):
                return kind
        return None

    def nested(self, annotation, kind, value, where):
        candidates = self._classes(annotation)
        if isinstance(value, str) or "kind" in value:
            if kind is None:
                self.fail(where, "kind", f"names a registered component, but the parameter takes "
                                         f"{', '.join(c.__name__ for c in candidates) or 'a value'}")
            return self.component(kind, value, where)
        concrete = [c for c in candidates if attrs.has(c) and not getattr(c, "__abstractmethods__", None)]
        if len(concrete) != 1:
            names = ", ".join(c.__name__ for c in candidates) or "a value, not a table"
            self.fail(where, None, f"needs a 'kind': the parameter takes {names}")
        return self.instance(concrete[0], value, where)
