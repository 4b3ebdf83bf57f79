"""Checkpoints: everything a run needs to continue, written atomically, verified on reading.

A checkpoint is one HDF5 file (h5py) under a run's ``checkpoints/`` directory, named by its
step, ``step-000001234.h5``. HDF5 is the format of the field's post-processing tools (and
of LAMMPS, PySPH and most particle codes), it stores every array with its exact bits, dtype
and shape, and a user can open a checkpoint in any language to look inside. It holds:

- every particle field, the time and the step;
- the memory of the integrator (the last time step), of the simulation (the first time step,
  for the collapse test), of the formulation's workspace (`Workspace.memory`) and of every
  callback and stop criterion that has one (``memory()`` / ``restore_memory(memory)``);
- the scene's parameters (a JSON mapping chosen by the caller) and the code version
  (`code_version`: the package version and a hash of its source);
- a SHA-256 checksum over all of it.

Nothing in a run draws random numbers after time 0 (the jittered lattices are drawn when a
scene is built, from fixed seeds), so there is no random state to keep.

Writing goes to a temporary file, which is flushed, fsync'ed and renamed over the final name
(``os.replace`` is atomic on POSIX): a run killed at any moment leaves the previous
checkpoints intact and at worst a ``.tmp`` file, which is ignored. The newest ``keep``
checkpoints are kept. Reading verifies the checksum; `latest` falls back to the newest
checkpoint that verifies and says which ones it skipped and why.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

__all__ = [
    "CheckpointError",
    "CorruptCheckpoint",
    "CheckpointMismatch",
    "Checkpoint",
    "code_version",
    "write",
    "read",
    "latest",
    "checkpoint_files",
]

FORMAT = "meshfree-checkpoint"
FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint cannot be used."""


class CorruptCheckpoint(CheckpointError):
    """A checkpoint file is truncated, damaged or fails its checksum."""


class CheckpointMismatch(CheckpointError):
    """A sound checkpoint of another code version or another scene."""


_SOURCE_HASH = None


def code_version() -> str:
    """``<package version>+<first 12 hex digits of the SHA-256 of the package's source>``:
    any change of the code (installed or in a source tree) changes it."""
    global _SOURCE_HASH
    if _SOURCE_HASH is None:
        digest = hashlib.sha256()
        root = Path(__file__).resolve().parent
        for path in sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
        _SOURCE_HASH = digest.hexdigest()[:12]
    from . import __version__

    return f"{__version__}+{_SOURCE_HASH}"


class Checkpoint:
    """What a checkpoint holds: ``fields`` (name -> array), ``time``, ``step``, ``memory``
    (a JSON-able mapping whose arrays are kept exactly), ``scene``, ``code_version`` and the
    ``path`` it was read from."""

    def __init__(self, *, fields, time, step, memory, scene, code_version, path=None):
        self.fields, self.time, self.step, self.memory = fields, float(time), int(step), memory
        self.scene, self.code_version, self.path = scene, code_version, path


def _encode(value, arrays, where):
    """The JSON form of ``value``, with each array replaced by a reference into ``arrays``."""
    if isinstance(value, np.ndarray):
        name = f"{len(arrays):06d}"
        arrays[name] = np.ascontiguousarray(value)
        return {"__array__": name}
    if isinstance(value, dict):
        return {str(key): _encode(item, arrays, f"{where}.{key}") for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(item, arrays, f"{where}[{k}]") for k, item in enumerate(value)]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"checkpoint memory {where} is a {type(value).__name__}; only numbers, strings, lists, "
                    f"dicts and numpy arrays can be saved")


def _decode(value, arrays):
    if isinstance(value, dict):
        if set(value) == {"__array__"}:
            return arrays[value["__array__"]]
        return {key: _decode(item, arrays) for key, item in value.items()}
    if isinstance(value, list):
        return [_decode(item, arrays) for item in value]
    return value


def _checksum(header: str, fields: dict, arrays: dict) -> str:
    digest = hashlib.sha256(header.encode())
    for group, contents in (("fields", fields), ("arrays", arrays)):
        for name in sorted(contents):
            values = contents[name]
            digest.update(f"{group}/{name}:{values.dtype.str}:{values.shape}".encode())
            digest.update(values.tobytes())
    return digest.hexdigest()


def checkpoint_files(directory) -> list[Path]:
    """The checkpoint files of ``directory``, oldest first (temporary files excluded)."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    return sorted(directory.glob("step-*.h5"))


def write(directory, *, fields, time, step, memory, scene, keep: int = 3) -> Path:
    """Write a checkpoint atomically (module docstring) and keep the newest ``keep``."""
    import h5py

    if not (isinstance(keep, int) and keep >= 1):
        raise ValueError(f"keep must be a positive number of checkpoints, got {keep!r}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    header = json.dumps({
        "format": FORMAT, "format_version": FORMAT_VERSION, "code_version": code_version(),
        "time": float(time), "step": int(step), "scene": scene, "memory": _encode(memory, arrays, "memory"),
    }, sort_keys=True)
    fields = {name: np.ascontiguousarray(values) for name, values in fields.items()}
    final = directory / f"step-{int(step):09d}.h5"
    temporary = final.with_name(final.name + ".tmp")
    with h5py.File(temporary, "w") as handle:
        handle.attrs["header"] = header
        handle.attrs["checksum"] = _checksum(header, fields, arrays)
        for group, contents in (("fields", fields), ("arrays", arrays)):
            created = handle.create_group(group)
            for name, values in contents.items():
                created.create_dataset(name, data=values)
        handle.flush()
    with open(temporary, "rb+") as raw:
        os.fsync(raw.fileno())
    os.replace(temporary, final)
    _sync_directory(directory)
    for old in checkpoint_files(directory)[:-keep]:
        old.unlink(missing_ok=True)
    return final


def _sync_directory(directory: Path) -> None:
    try:
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:  # Not every platform opens directories; the rename is still atomic.
        return
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def read(path) -> Checkpoint:
    """Read and verify one checkpoint; `CorruptCheckpoint` says what is wrong with it."""
    import h5py

    path = Path(path)
    try:
        with h5py.File(path, "r") as handle:
            header = str(handle.attrs["header"])
            stored = str(handle.attrs["checksum"])
            fields = {name: dataset[()] for name, dataset in handle["fields"].items()}
            arrays = {name: dataset[()] for name, dataset in handle["arrays"].items()}
    except Exception as error:  # h5py raises OSError, KeyError or ValueError on damaged files
        raise CorruptCheckpoint(f"{path} cannot be read ({type(error).__name__}: {error})") from None
    if _checksum(header, fields, arrays) != stored:
        raise CorruptCheckpoint(f"{path} fails its checksum: its contents changed after it was written")
    try:
        meta = json.loads(header)
    except ValueError as error:
        raise CorruptCheckpoint(f"{path} has an unreadable header ({error})") from None
    if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointMismatch(f"{path} is not a meshfree checkpoint of format {FORMAT_VERSION}")
    return Checkpoint(fields=fields, time=meta["time"], step=meta["step"], memory=_decode(meta["memory"], arrays),
                      scene=meta["scene"], code_version=meta["code_version"], path=path)


def latest(directory, *, scene=None, report=None) -> Checkpoint:
    """The newest checkpoint of ``directory`` that verifies. Corrupt ones are skipped, each
    announced through ``report(message)``. A sound checkpoint of another code version, or of
    another ``scene`` (when one is given), is refused with `CheckpointMismatch`."""
    files = checkpoint_files(directory)
    if not files:
        raise CheckpointError(f"no checkpoint in {directory} (a run writes them with --checkpoint-every)")
    problems = []
    for path in reversed(files):
        try:
            checkpoint = read(path)
        except CorruptCheckpoint as error:
            problems.append(str(error))
            if report is not None:
                report(f"skipping a corrupt checkpoint: {error}")
            continue
        if checkpoint.code_version != code_version():
            raise CheckpointMismatch(
                f"{path} was written by meshfree {checkpoint.code_version}; this is {code_version()}. "
                f"A run continues only with the code that started it"
            )
        if scene is not None and checkpoint.scene != scene:
            differences = sorted(key for key in set(scene) | set(checkpoint.scene)
                                 if scene.get(key) != checkpoint.scene.get(key))
            shown = "; ".join(f"{key}: checkpoint {checkpoint.scene.get(key)!r}, now {scene.get(key)!r}"
                              for key in differences)
            raise CheckpointMismatch(f"{path} belongs to another scene ({shown})")
        return checkpoint
    raise CorruptCheckpoint(f"every checkpoint in {directory} is corrupt:\n  " + "\n  ".join(problems))
