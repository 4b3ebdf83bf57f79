"""Compiled loops specialised for a combination of components, cached on disk.

A component that takes part in a formulation's hot loop provides plain scalar functions
(its *kernels*, e.g. `EOS.state_kernel`, `J2Plasticity.flow_stress_kernel`) and a tuple of
floats (its parameters); `Kernel.shape` works the same way. A formulation writes its loop
once, as a *template*: the source of a module whose functions call the kernels by fixed
global names (``eos_state``, ``flow_stress``, ...). `specialised` writes, for each
combination of kernels, a module that binds those names to the components' functions and
then holds the template's source, compiles it with numba, and caches it. A name may also be
bound to a constant (an int, float or bool, e.g. ``DIMENSION = 3``): numba reads a module's
global as a compile-time constant, so a branch on it is removed and a loop over it has a
fixed trip count, inside parallel loops too (a function returning the constant is a call
there, and its branches stay). The generated module is cached:

- in this process, by the kernels' identity (`functools.cache`);
- on disk, by numba's cache, next to the generated file under `cache_directory`. The file's
  name is a hash of the template, of the meshfree modules it imports and of each kernel's
  source, so a change to any of them gives a new file and a fresh compilation (numba's cache
  itself does not see a change in a function that a cached one calls).

A kernel defined where no module can import it again (``__main__``, a notebook) is compiled
in this process only (no disk cache): it still runs at the speed of a built-in one.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
from pathlib import Path

import numba

__all__ = ["declared_for", "specialised", "cache_directory", "defined_by", "kernel_of", "TEMPLATE_CACHE_LINE"]

#: The line by which a template sets ``CACHE`` for its own import (nothing of it is compiled
#: then); the generated module sets it instead.
TEMPLATE_CACHE_LINE = "CACHE = False  # the generated module sets it"


def cache_directory() -> Path:
    """Where the generated modules live: ``$MESHFREE_CACHE_DIR``, else the user's cache
    (``$XDG_CACHE_HOME/meshfree`` or ``~/.cache/meshfree``), else a temporary directory."""
    configured = os.environ.get("MESHFREE_CACHE_DIR")
    if configured:
        base = Path(configured)
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "meshfree"
    directory = base / "specialised"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".writable"
        probe.touch()
    except OSError:
        directory = Path(tempfile.gettempdir()) / f"meshfree-specialised-{os.getuid() if hasattr(os, 'getuid') else 0}"
        directory.mkdir(parents=True, exist_ok=True)
    return directory


def defined_by(cls: type, name: str) -> type | None:
    """The class of ``cls``'s MRO whose own namespace defines ``name``."""
    for klass in cls.__mro__:
        if name in vars(klass):
            return klass
    return None


def kernel_of(cls: type, kernel: str, method: str):
    """``cls``'s scalar ``kernel`` where it stands for ``method``: None where the class has
    none, or where a subclass overrides the numpy ``method`` below the class that gives the
    kernel (the kernel would then not be the subclass's law)."""
    function = getattr(cls, kernel, None)
    if function is None:
        return None
    kernel_owner, method_owner = defined_by(cls, kernel), defined_by(cls, method)
    if method_owner is not None and method_owner is not kernel_owner and issubclass(method_owner, kernel_owner):
        return None
    return function


def declared_for(cls: type, declaration: str, methods) -> bool:
    """Whether ``cls`` makes the claim ``declaration`` (a true class attribute) for each of
    its ``methods``: not where a subclass overrides one of them below the class that makes it
    (as `kernel_of`), so that a claim written for a class's own arithmetic is not inherited by
    a subclass that changed it."""
    if not getattr(cls, declaration, False):
        return False
    return all(kernel_of(cls, declaration, method) is not None for method in methods)


def _importable(function) -> tuple[str, str] | None:
    """(module, qualified name) by which ``function`` can be imported again, or None."""
    module, qualname = getattr(function, "__module__", None), getattr(function, "__qualname__", "")
    if not module or module == "__main__" or "<locals>" in qualname:
        return None
    try:
        owner = importlib.import_module(module)
    except ImportError:
        return None
    value = owner
    for part in qualname.split("."):
        value = getattr(value, part, None)
    return (module, qualname) if value is function else None


def _source(function) -> str:
    try:
        return inspect.getsource(function)
    except (OSError, TypeError):  # defined in an interactive session: its code object identifies it
        return repr(function.__code__.co_code) + repr(function.__code__.co_consts)


def _is_constant(value) -> bool:
    return isinstance(value, (bool, int, float))


@functools.cache
def specialised(template: str, kernels: tuple[tuple[str, object], ...]):
    """The template module ``template`` (a dotted name) compiled with ``kernels`` (pairs of
    global name and plain scalar function, or constant) bound to its free names; returns the
    module."""
    template_module = importlib.import_module(template)
    template_source = inspect.getsource(template_module)
    constants = [(name, value) for name, value in kernels if _is_constant(value)]
    kernels = tuple((name, function) for name, function in kernels if not _is_constant(function))
    imports = [(name, _importable(function)) for name, function in kernels]
    digest = hashlib.sha256()
    digest.update(numba.__version__.encode())
    digest.update(template_source.encode())
    for dependency in getattr(template_module, "DEPENDS_ON", ()):
        digest.update(inspect.getsource(importlib.import_module(dependency)).encode())
    for (name, function), where in zip(kernels, imports):
        digest.update(f"{name}={where}".encode())
        digest.update(_source(function).encode())
    for name, value in constants:
        digest.update(f"{name}={value!r}".encode())
    cacheable = all(where is not None for _, where in imports)
    described = ", ".join([f"{name} = {value!r}" for name, value in constants]
                          + [f"{name} = {where[0]}:{where[1]}" if where else f"{name} = (in-process)"
                             for name, where in imports])
    lines = [f'"""{template} specialised for {described}."""',
             "import functools as _functools", "import importlib as _importlib", "import numba as _numba",
             f"CACHE = {cacheable}"]
    lines += [f"{name} = {value!r}" for name, value in constants]
    for name, where in imports:
        if where is None:
            function = f"_KERNELS[{name!r}]"
        else:  # the plain function, imported again by its qualified name
            function = f"_functools.reduce(getattr, {where[1]!r}.split('.'), _importlib.import_module({where[0]!r}))"
        lines.append(f"{name} = _numba.njit(cache=CACHE)({function})")
    body = template_source.replace(TEMPLATE_CACHE_LINE, "")
    source = "\n".join(lines) + "\n\n" + body
    module_name = f"_meshfree_specialised_{template.rsplit('.', 1)[-1]}_{digest.hexdigest()[:16]}"
    if cacheable:
        path = cache_directory() / f"{module_name}.py"
        if not path.exists() or path.read_text() != source:
            temporary = path.with_suffix(f".{os.getpid()}.tmp")
            temporary.write_text(source)
            os.replace(temporary, path)  # atomic: processes compiling the same one at once agree
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
        return module
    module = type(sys)(module_name)
    module.__dict__["_KERNELS"] = dict(kernels)
    exec(compile(source, f"<{module_name}>", "exec"), module.__dict__)
    return module
