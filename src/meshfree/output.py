"""Particle output for ParaView: a VTK series, one ``.vtu`` file per output time and a
``.pvd`` collection that lists them with their times.

The files are written with meshio, a small pure-Python package that writes and reads the
VTK XML formats (and many others) without the multi-hundred-megabyte VTK library; users can
read the series back with the same package (``meshio.read``). Each particle is a vertex cell
and every state field is point data: scalars as they are, vectors with three components
(zero-padded in 1-D and 2-D), tensors as nine components in row order. In a scene of several
bodies (`meshfree.bodies`) every body is in the one series, with its index (``body``) and an
array named after it (``body: <name>``, 1 on its particles) for ParaView's threshold filter.

Axisymmetric bodies are computed in the meridional plane (R, Z). With ``revolve=True`` each
particle is also written as ``segments`` copies turned about the Z axis, so that ParaView
shows the whole body (the Taylor rod's mushroom) in 3-D. There, vectors are turned with their
particle into Cartesian components; tensors stay in the particle's own (R, Z, theta) frame,
as their names say (``deviatoric_stress_RZtheta``).

`VTKSeries` is a callback: pass it to `Simulation.run` (``callbacks=[series]``) and call
`VTKSeries.close` at the end. It keeps its memory in a checkpoint, so a restarted run writes
the series of the uninterrupted run.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["VTKSeries"]


class VTKSeries:
    """Writes ``<directory>/<name>_<k>.vtu`` at t = 0 and every ``every`` simulated seconds,
    and ``<directory>/<name>.pvd`` listing them (module docstring).

    Parameters
    ----------
    directory : where the files go (created).
    every : simulated seconds between outputs.
    name : the files' stem.
    revolve : also write each particle turned about the Z axis (axisymmetric scenes only).
    segments : how many copies of each particle a revolved output holds.
    time_scale, time_unit : the times listed in the .pvd (ParaView's time axis), e.g. 1e6 and
        "us"; they are also in each file's ``time`` field data, in seconds.
    """

    def __init__(self, directory, *, every: float, name: str = "particles", revolve: bool = False,
                 segments: int = 24, time_scale: float = 1.0, time_unit: str = "s"):
        if not (isinstance(every, (int, float)) and math.isfinite(every) and every > 0.0):
            raise ValueError(f"every must be a positive time in seconds, got {every!r}")
        if not (isinstance(segments, int) and segments >= 3):
            raise ValueError(f"segments must be an integer of at least 3, got {segments!r}")
        if not name or "/" in name:
            raise ValueError(f"name must be a file stem, got {name!r}")
        self.directory, self.every, self.name = Path(directory), float(every), name
        self.revolve, self.segments, self.time_scale, self.time_unit = revolve, segments, time_scale, time_unit
        self.written: list[tuple[float, str]] = []
        self.next_time = 0.0

    # ------------------------------------------------------------------ the callback
    def observes(self, state) -> bool:
        """Whether a call after this step writes a file (a parallel run gathers the body for
        those steps alone, `meshfree.parallel.DistributedRun`)."""
        return state.time >= self.next_time * (1.0 - 1e-12)

    def __call__(self, simulation) -> None:
        state = simulation.state
        if state.time >= self.next_time * (1.0 - 1e-12):
            self.write(simulation)
            self.next_time = (math.floor(state.time / self.every * (1.0 + 1e-12)) + 1) * self.every

    def write(self, simulation) -> Path:
        """Write the state now, and the collection that lists it."""
        import meshio

        state, geometry = simulation.state, simulation.geometry
        if self.revolve and geometry.radial_axis != 0:
            raise ValueError(f"revolve=True turns an axisymmetric body about its Z axis; {geometry.name} is not one")
        self.directory.mkdir(parents=True, exist_ok=True)
        points, data = _points_and_fields(state, simulation.integrator.synchronised_velocity(state))
        for index, body in enumerate(getattr(simulation, "bodies", ())):
            # One array per body, named after it (1 on its particles): ParaView thresholds on it.
            data[f"body: {body.name}"] = (state.body == index).astype(np.float64)
        if self.revolve:
            points, data = _revolved(points, data, self.segments)
        cells = [("vertex", np.arange(points.shape[0]).reshape(-1, 1))]
        path = self.directory / f"{self.name}_{len(self.written):05d}.vtu"
        mesh = meshio.Mesh(points, cells, point_data=data, field_data={"time": np.array([state.time])})
        meshio.write(path, mesh, file_format="vtu", binary=True)
        self.written.append((state.time, path.name))
        self._write_collection()
        return path

    def close(self, simulation) -> None:
        """Write the final state if it is not the last one written."""
        if not self.written or self.written[-1][0] < simulation.state.time:
            self.write(simulation)

    def _write_collection(self) -> Path:
        path = self.directory / f"{self.name}.pvd"
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 f"  <!-- times in {self.time_unit} -->", "  <Collection>"]
        for time, name in self.written:
            lines.append(f'    <DataSet timestep="{time * self.time_scale:.9g}" part="0" file={quoteattr(name)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        temporary = path.with_name(path.name + ".tmp")
        temporary.write_text("\n".join(lines))
        temporary.replace(path)
        return path

    # ------------------------------------------------------------------ checkpoints
    def memory(self) -> dict:
        return {"written": [[time, name] for time, name in self.written], "next_time": self.next_time}

    def restore_memory(self, memory) -> None:
        self.written = [(float(time), str(name)) for time, name in memory["written"]]
        self.next_time = float(memory["next_time"])


def _points_and_fields(state, velocity):
    n, dim = state.position.shape
    points = np.zeros((n, 3))
    points[:, :dim] = state.position
    data = {}
    for name, values in sorted(state.arrays.items()):
        values = velocity if name == "velocity" else values
        if values.ndim == 1:
            data[name] = np.ascontiguousarray(values, dtype=float)
        elif values.ndim == 2 and values.shape[1] == dim and name != "position":
            padded = np.zeros((n, 3))
            padded[:, :dim] = values
            data[name] = padded
        elif values.ndim == 3:
            data[name] = values.reshape(n, 9).astype(float)
        elif name != "position":
            data[name] = values.reshape(n, -1).astype(float)
    return points, data


def _revolved(points, data, segments):
    """Each (R, Z) particle as ``segments`` copies at angles 2 pi k / segments about Z: points
    (R cos, R sin, Z); vectors (v_R cos, v_R sin, v_Z); the rest repeated, tensors renamed
    ``<name>_RZtheta``, their components in the (R, Z, theta) frame."""
    angles = 2.0 * np.pi * np.arange(segments) / segments
    cos, sin = np.cos(angles)[None, :], np.sin(angles)[None, :]
    radius, axial = points[:, 0:1], points[:, 1:2]
    turned = np.stack([(radius * cos).ravel(), (radius * sin).ravel(), np.repeat(axial, segments, axis=1).ravel()],
                      axis=1)
    revolved = {}
    for name, values in data.items():
        if values.ndim == 2 and values.shape[1] == 3:
            r, z = values[:, 0:1], values[:, 1:2]
            revolved[name] = np.stack([(r * cos).ravel(), (r * sin).ravel(), np.repeat(z, segments, axis=1).ravel()],
                                      axis=1)
        elif values.ndim == 2 and values.shape[1] == 9:
            revolved[f"{name}_RZtheta"] = np.repeat(values, segments, axis=0)
        else:
            revolved[name] = np.repeat(values, segments, axis=0)
    return turned, revolved
