"""Traced programs kept on disk: a scan's first call in a new process skips Python tracing.

The persistent compilation cache (`jaxhump.core.cache`) spares a new process the XLA compilation
of a scan's program, but not the tracing and lowering that come before it, which are a
large part of a warm first call (`benchmarks/bench_compile.py`). `stored_jit(fun)` is
`equinox.filter_jit(fun)` whose traced program is also exported (`jax.export`) into
`<cache folder>/traces/`, under a key that covers everything the trace depends on. A later
process with the same key deserializes that program instead of tracing `fun`, and compiles
it (a hit in the compilation cache, which the first process filled with the same program).

The key (SHA-256) covers:

- the function (module and qualified name) and this store's format;
- jaxhump's own source (every `.py` file of the package) and the versions of Python, JAX,
  jaxlib, diffrax, equinox, lineax, optimistix and NumPy;
- the platform and devices, and the JAX and equinox settings that change a trace
  (`jax_enable_x64`, precision and promotion settings, NaN/Inf debugging, `EQX_ON_ERROR`);
- the arguments as `equinox.filter_jit` sees them: each array's shape, dtype, weak type and
  placement, and the value of every other leaf.

Only values whose meaning the key can pin are accepted as non-array leaves: None, bools,
numbers, strings, enums, tuples, lists and dicts of them, functions and classes defined at
module level in jaxhump, JAX, NumPy or the Patrick Kidger libraries (diffrax, equinox, lineax,
optimistix), instances of those classes (dataclasses and equinox modules, field by field) and
device meshes. Anything else (a user's function or class, a lambda), a tracer among the
arguments, `jax.disable_jit`, or a program JAX cannot export, and the call is a plain
`filter_jit` call: the store is an optimisation, never a different answer. What the key
cannot see is code replaced at run time (a function of jaxhump or of a dependency patched
in memory, an edited dependency of the same version): switch the store off to trace such
code.

Each file holds a header, the SHA-256 of its payload and the payload (`Exported.serialize`);
one that fails that check is reported (a warning), traced again and written anew. Files are
written to a temporary name and renamed, so a process killed while writing leaves no partial
entry. `JAXHUMP_NO_TRACES=1` switches the store off alone, `JAXHUMP_NO_CACHE=1` with the
compilation cache.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import importlib.metadata
import os
import sys
import tempfile
import types
import warnings
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from ..core.cache import cache_dir, truthy

__all__ = ["stored_jit", "traces_dir"]

_FORMAT = b"jaxhump-trace-1\n"
_PACKAGES = ("jax", "jaxlib", "diffrax", "equinox", "lineax", "optimistix", "numpy")
# Modules whose functions and classes may be leaves of the key: their code is pinned by the
# source digest (jaxhump) or by the versions above.
_PINNED = ("jaxhump", "jax", "jaxlib", "numpy", "diffrax", "equinox", "lineax", "optimistix")
_CONFIG = ("jax_enable_x64", "jax_default_matmul_precision", "jax_numpy_dtype_promotion",
           "jax_numpy_rank_promotion", "jax_debug_nans", "jax_debug_infs",
           "jax_default_prng_impl", "jax_platforms")


class _NotStorable(Exception):
    """An argument whose meaning the key cannot pin: the call is traced as usual."""


def traces_dir(environ=None) -> Path | None:
    """The folder of the stored traces, or None when the store is switched off.

    Args:
        environ: a mapping of environment variables (default `os.environ`).

    Returns:
        `<cache folder>/traces` (`jaxhump.core.cache.cache_dir`); None if `JAXHUMP_NO_TRACES` or
        `JAXHUMP_NO_CACHE` is set to a true value.

    Example:
        >>> from jaxhump.numerics.traces import traces_dir
        >>> str(traces_dir({"JAXHUMP_CACHE_DIR": "/tmp/c"}))
        '/tmp/c/traces'
        >>> print(traces_dir({"JAXHUMP_CACHE_DIR": "/tmp/c", "JAXHUMP_NO_TRACES": "1"}))
        None
    """
    env = os.environ if environ is None else environ
    folder = cache_dir(env)
    if folder is None or truthy(env.get("JAXHUMP_NO_TRACES")):
        return None
    return folder / "traces"


@functools.cache
def _environment() -> bytes:
    """What every key shares: jaxhump's source, the packages' versions, the platform."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]  # the whole jaxhump package
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    versions = []
    for name in _PACKAGES:
        try:
            versions.append(f"{name}={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name}=none")
    devices = [(d.platform, d.device_kind, d.id) for d in jax.devices()]
    return repr((digest.hexdigest(), sys.version, versions, devices)).encode()


def _settings() -> tuple:
    """The settings read at each call (they may change within a process)."""
    values = tuple((name, str(getattr(jax.config, name, None))) for name in _CONFIG)
    try:
        import equinox._errors as eqx_errors

        on_error = eqx_errors.EQX_ON_ERROR
    except (ImportError, AttributeError):
        on_error = os.environ.get("EQX_ON_ERROR", "")
    return values + (("EQX_ON_ERROR", str(on_error)),)


def _pinned(obj) -> str:
    """`module:qualname` of a module-level function or class of a pinned package."""
    module = getattr(obj, "__module__", None) or ""
    qualname = getattr(obj, "__qualname__", None) or ""
    if module.split(".")[0] not in _PINNED or not qualname or "<" in qualname:
        raise _NotStorable(f"{obj!r} is not a module-level object of a pinned package")
    return f"{module}:{qualname}"


def _fingerprint(obj, meshes: list):
    """A canonical, process-independent description of one argument (see the module text).

    Arrays are described by type only (they are the program's inputs); every other leaf by
    value. Device meshes found are appended to `meshes`.
    """
    if eqx.is_array(obj):
        if isinstance(obj, jax.Array):
            aval = jax.typeof(obj)
            return ("array", aval.shape, str(aval.dtype), aval.weak_type, str(obj.sharding))
        return ("array", np.shape(obj), str(np.asarray(obj).dtype), False, "host")
    if obj is None or isinstance(obj, bool | str | bytes):
        return (type(obj).__name__, obj)
    if isinstance(obj, enum.Enum):
        return ("enum", _pinned(type(obj)), obj.name)
    if isinstance(obj, int):
        return ("int", int(obj))
    if isinstance(obj, float):
        return ("float", float(obj).hex())
    if isinstance(obj, complex):
        return ("complex", obj.real.hex(), obj.imag.hex())
    if isinstance(obj, np.dtype):
        return ("dtype", str(obj))
    if isinstance(obj, tuple | list):
        return (type(obj).__name__, tuple(_fingerprint(x, meshes) for x in obj))
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise _NotStorable("a dict with keys other than strings")
        return ("dict", tuple((k, _fingerprint(obj[k], meshes)) for k in sorted(obj)))
    if isinstance(obj, jax.sharding.Mesh):
        meshes.append(obj)
        return ("mesh", tuple(obj.axis_names), tuple(obj.devices.shape),
                tuple(d.id for d in obj.devices.flat))
    if isinstance(obj, functools.partial):
        return ("partial", _fingerprint(obj.func, meshes), _fingerprint(obj.args, meshes),
                _fingerprint(obj.keywords, meshes))
    if isinstance(obj, type | types.FunctionType | types.BuiltinFunctionType):
        return ("code", _pinned(obj))
    if dataclasses.is_dataclass(obj):
        fields = tuple((f.name, _fingerprint(getattr(obj, f.name), meshes))
                       for f in dataclasses.fields(obj))
        return ("instance", _pinned(type(obj)), fields)
    raise _NotStorable(f"an argument of type {type(obj).__qualname__}")


def _write(path: Path, payload: bytes) -> None:
    """Write a verified entry atomically (a temporary file in the same folder, renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = _FORMAT + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read(path: Path) -> bytes | None:
    """The payload of a stored entry, None if there is none; a damaged one is reported."""
    try:
        blob = path.read_bytes()
    except FileNotFoundError:
        return None
    head, _, rest = blob.partition(b"\n")
    digest, _, payload = rest.partition(b"\n")
    if head + b"\n" != _FORMAT or hashlib.sha256(payload).hexdigest().encode() != digest:
        warnings.warn(f"the stored trace {path} failed its check (damaged or of another "
                      f"format); the program is traced again and the entry rewritten",
                      RuntimeWarning, stacklevel=4)
        return None
    return payload


class StoredJit:
    """`equinox.filter_jit(fun)` whose traced program is kept on disk (see the module text).

    Called with positional arguments only. `lower` is `filter_jit`'s, for inspection.
    """

    def __init__(self, fun):
        self._fun = fun
        self._jitted = eqx.filter_jit(fun)
        self._calls = {}  # key -> jitted call of the exported program, or None (not storable)
        functools.update_wrapper(self, fun)

    def lower(self, *args):
        return self._jitted.lower(*args)

    def __call__(self, *args):
        folder = traces_dir()
        dynamic, static = eqx.partition(args, eqx.is_array)
        leaves, treedef = jax.tree.flatten(dynamic)
        if (folder is None or jax.config.jax_disable_jit
                or any(isinstance(x, jax.core.Tracer) for x in leaves)):
            return self._jitted(*args)
        meshes = []
        try:
            # The fingerprint holds the arguments' whole structure (field by field), so the
            # treedef is not added: its text may hold a static leaf's repr with an address.
            described = (_FORMAT, _pinned(self._fun), _environment(), _settings(),
                         _fingerprint(args, meshes))
        except _NotStorable:
            return self._jitted(*args)
        if len({id(m) for m in meshes}) > 1:
            return self._jitted(*args)
        key = hashlib.sha256(repr(described).encode()).hexdigest()
        if key not in self._calls:
            path = folder / f"{self._fun.__name__}-{key}.jaxexport"
            mesh = meshes[0] if meshes else None
            self._calls[key] = self._load(path, leaves, mesh) or self._export(
                path, leaves, treedef, static, mesh)
        call = self._calls[key]
        return self._jitted(*args) if call is None else call(*leaves)

    def _wrap(self, exported, mesh):
        """The exported program as a jitted call named after `fun` (the compilation cache's
        entry and JAX's logs keep the name), placed on `mesh`'s devices when it has one."""

        def program(*leaves):
            return exported.call(*leaves)

        program.__name__ = program.__qualname__ = self._fun.__name__
        if mesh is None:
            return jax.jit(program)
        return jax.jit(program, in_shardings=exported.in_shardings_jax(mesh),
                       out_shardings=exported.out_shardings_jax(mesh))

    def _load(self, path, leaves, mesh):
        try:
            payload = _read(path)
        except OSError:
            return None
        if payload is None:
            return None
        try:
            exported = jax.export.deserialize(bytearray(payload))
        except Exception as error:  # of another JAX, or damaged despite its digest
            warnings.warn(f"the stored trace {path} could not be read ({error}); the program "
                          f"is traced again and the entry rewritten", RuntimeWarning,
                          stacklevel=3)
            return None
        avals = tuple((tuple(a.shape), str(a.dtype)) for a in exported.in_avals)
        if avals != tuple((tuple(np.shape(x)), str(jax.typeof(x).dtype)) for x in leaves):
            return None
        return self._wrap(exported, mesh)

    def _export(self, path, leaves, treedef, static, mesh):
        fun = self._fun

        def flat(*leaves):
            return fun(*eqx.combine(jax.tree.unflatten(treedef, leaves), static))

        flat.__name__ = flat.__qualname__ = fun.__name__
        avals = [jax.ShapeDtypeStruct(np.shape(x), jax.typeof(x).dtype,
                                      weak_type=jax.typeof(x).weak_type) for x in leaves]
        if mesh is None:
            jitted = jax.jit(flat)
        else:  # the inputs replicated on the mesh; the program splits them itself
            replicated = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
            jitted = jax.jit(flat, in_shardings=(replicated,) * len(leaves))
        try:
            exported = jax.export.export(jitted)(*avals)
            payload = bytes(exported.serialize())
        except Exception:  # not exportable (e.g. a host callback) or no serializer: plain jit
            return None
        try:
            _write(path, payload)
        except OSError:  # a read-only cache: the program is still used in this process
            pass
        return self._wrap(exported, mesh)


def stored_jit(fun) -> StoredJit:
    """`equinox.filter_jit(fun)`, with its traced program kept on disk between processes.

    Args:
        fun: a module-level function of jaxhump, called with positional arguments only.

    Returns:
        A callable with `fun`'s signature; `.lower(*args)` is `filter_jit`'s.
    """
    return StoredJit(fun)
