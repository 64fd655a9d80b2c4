"""gran: Python binding (pure ctypes) for libgran, a granular-dynamics (DEM) library.

Quick start::

    import gran
    with gran.System() as s:
        s.set_box([0, 0, 0], [10, 10, 10], [True, True, False])
        s.set_timestep(1e-4)
        s.set_pair_style("gran/hooke/history", kn=2000, gamma_n=50, xmu=0.5)
        ids = s.add_particles([[5, 5, 5]], radius=[0.5], density=[1.0])
        s.step(100)
        print(s.positions)

Vectors are 3 values per particle in ascending id order. With NumPy installed, getters
return arrays of shape (n, 3) or (n,); without it, flat ``array.array`` objects.
Any non-OK status from the C library raises :class:`GranError`.
"""

from __future__ import annotations

import array as _array
import ctypes
import enum
import math
import numbers
import os
from collections import namedtuple
from ctypes import byref, c_double, c_int, c_int32, c_int64, c_void_p
from typing import Any, Optional, Sequence, Tuple, Union

from . import _lib

__all__ = [
    "GranError", "ClosedSystemError", "Status", "Model", "Energy", "System",
    "model_from_name", "model_name", "status_string", "library_version",
    "library_version_number", "library_path", "HAVE_NUMPY", "__version__",
]

__version__ = "0.1.0"

_L = _lib.lib
#: Path (or loader name) of the libgran actually loaded.
library_path: str = _lib.path

try:  # NumPy is optional
    if os.environ.get("GRAN_NO_NUMPY"):
        raise ImportError("disabled by GRAN_NO_NUMPY")
    import numpy as _np
    HAVE_NUMPY = True
except ImportError:
    _np = None
    HAVE_NUMPY = False


class _Config:
    """Module switches; ``use_numpy`` picks the getters' return type (tests flip it)."""
    use_numpy: bool = HAVE_NUMPY


config = _Config()

ArrayLike = Any  # sequences, nested sequences, array.array, numpy arrays


# ---------------------------------------------------------------------------------------
# enums, errors, version

class Status(enum.IntEnum):
    """gran_status: the result of every fallible C call."""
    OK = 0
    ERR_INVALID = 1
    ERR_NOMEM = 2
    ERR_STATE = 3
    ERR_RANGE = 4
    ERR_IO = 5
    ERR_FORMAT = 6
    ERR_UNSTABLE = 7
    ERR_INTERNAL = 8


class Model(enum.IntEnum):
    """gran_model: the contact laws (LAMMPS granular pair styles)."""
    HOOKE = 0
    HOOKE_HISTORY = 1
    HERTZ_HISTORY = 2
    HERTZIAN = 3


#: Kinetic energy, as returned by :attr:`System.energy` (a tuple).
Energy = namedtuple("Energy", ["translational", "rotational"])


def _decode(b: Optional[bytes]) -> str:
    return b.decode("utf-8", "replace") if b else ""


def status_string(status: int) -> str:
    """The library's short static description of a status code."""
    return _decode(_L.gran_status_string(int(status)))


def _status_name(status: int) -> str:
    try:
        return "GRAN_" + Status(status).name
    except ValueError:
        return "unknown status %d" % status


class GranError(Exception):
    """A libgran call failed.

    Attributes: ``status`` (int), ``status_name`` (e.g. ``"GRAN_ERR_INVALID"``),
    ``method`` (the Python method that failed), ``library_message`` (what
    gran_last_error() said) and ``message`` (method plus library message).
    """

    def __init__(self, status: int, method: str, library_message: str) -> None:
        self.status: int = int(status)
        self.status_name: str = _status_name(self.status)
        self.method: str = method
        self.library_message: str = library_message
        self.message: str = "%s: %s" % (method, library_message or status_string(status))
        super().__init__("%s failed with %s (%s): %s" % (
            method, self.status_name, status_string(self.status),
            library_message or "(no message)"))


class ClosedSystemError(GranError, ValueError):
    """A method was called on a :class:`System` after :meth:`System.close`."""

    def __init__(self, method: str) -> None:
        super().__init__(int(Status.ERR_STATE), method,
                         "the system is closed; create a new gran.System")


def library_version() -> str:
    """The loaded library's version, "MAJOR.MINOR.PATCH"."""
    return _decode(_L.gran_version_string())


def library_version_number() -> int:
    """The loaded library's version as MAJOR*10000 + MINOR*100 + PATCH."""
    return int(_L.gran_version_number())


def model_name(model: Union[Model, int, str]) -> str:
    """The LAMMPS style name of a model, e.g. ``"gran/hooke/history"``."""
    return _decode(_L.gran_model_name(int(_to_model(model, "model"))))


def model_from_name(name: str) -> Model:
    """Look a model up by LAMMPS style name (``hooke``, ``hooke/history``,
    ``hertz/history``, ``no_history``, ``history``, ``hertzian``, with or without
    ``gran/``). Raises TypeError for a non-string, ValueError for an unknown name."""
    if not isinstance(name, str):
        raise TypeError("model name must be a str, got %s" % type(name).__name__)
    out = c_int(-1)
    st = _L.gran_model_from_name(name.encode("utf-8"), byref(out))
    if st != Status.OK:
        raise ValueError("unknown model name %r: %s" % (name, _decode(_L.gran_last_error(None))
                                                       or "known names are hooke, "
                                                       "hooke/history, hertz/history, "
                                                       "no_history, history, hertzian"))
    return Model(out.value)


def _to_model(model: Union[Model, int, str], arg: str) -> Model:
    if isinstance(model, str):
        return model_from_name(model)
    if isinstance(model, bool) or not isinstance(model, numbers.Integral):
        raise TypeError("%s must be a gran.Model, an int or a style name, got %s"
                        % (arg, type(model).__name__))
    try:
        return Model(int(model))
    except ValueError:
        raise ValueError("%s: %d is not a gran.Model (valid: %s)"
                         % (arg, int(model), ", ".join("%d=%s" % (m, m.name) for m in Model)))


# ---------------------------------------------------------------------------------------
# argument conversion

def _real(value: Any, arg: str) -> float:
    if isinstance(value, (str, bytes)) or not isinstance(value, numbers.Real):
        raise TypeError("%s must be a real number, got %s" % (arg, type(value).__name__))
    return float(value)


def _integer(value: Any, arg: str, bits: int = 64) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError("%s must be an int, got %s" % (arg, type(value).__name__))
    v = int(value)
    if not -(1 << (bits - 1)) <= v < (1 << (bits - 1)):
        raise ValueError("%s = %d does not fit in a %d-bit integer" % (arg, v, bits))
    return v


def _flag(value: Any, arg: str) -> int:
    if isinstance(value, bool):
        return int(value)
    return _integer(value, arg, 32)


def _is_numpy(value: Any) -> bool:
    return _np is not None and isinstance(value, _np.ndarray)


def _flatten(value: Any, arg: str, width: int) -> "_array.array":
    """Python sequences (flat or nested rows of *width*) -> array('d')."""
    if isinstance(value, (str, bytes, bytearray)) or not isinstance(value, (Sequence, _array.array)) \
            and not hasattr(value, "__iter__"):
        raise TypeError("%s must be a sequence of numbers%s, got %s" % (
            arg, " or of %d-value rows" % width if width > 1 else "", type(value).__name__))
    out = _array.array("d")
    try:
        items = list(value)
    except TypeError:
        raise TypeError("%s must be a sequence of numbers, got %s" % (arg, type(value).__name__))
    nested = None
    for i, item in enumerate(items):
        is_row = not isinstance(item, (str, bytes)) and not isinstance(item, numbers.Number) \
            and hasattr(item, "__len__")
        if nested is None:
            nested = is_row
        elif nested != is_row:
            raise TypeError("%s mixes numbers and rows (element %d)" % (arg, i))
        if is_row:
            if width == 1:
                raise ValueError("%s must be a flat sequence of numbers, element %d is a "
                                 "sequence" % (arg, i))
            if len(item) != width:
                raise ValueError("%s[%d] must have %d values, got %d" % (arg, i, width, len(item)))
            for j, c in enumerate(item):
                out.append(_real(c, "%s[%d][%d]" % (arg, i, j)))
        else:
            out.append(_real(item, "%s[%d]" % (arg, i)))
    return out


class _Buf:
    """A C double buffer built from user input, kept alive while the call runs."""
    __slots__ = ("obj", "ptr", "count")

    def __init__(self, obj: Any, ptr: Any, count: int) -> None:
        self.obj, self.ptr, self.count = obj, ptr, count


_DUMMY = (c_double * 1)()


def _double_buffer(value: Any, arg: str, width: int, n: Optional[int]) -> _Buf:
    """Convert *value* to contiguous float64 with width*n values (n=None: infer n, which
    must then be a whole number of rows). Raises TypeError/ValueError naming *arg*."""
    if _is_numpy(value):
        if value.dtype.kind not in "biuf":
            raise TypeError("%s must hold real numbers, got dtype %s" % (arg, value.dtype))
        if width > 1 and value.ndim == 2:
            if value.shape[1] != width:
                raise ValueError("%s must have shape (n, %d), got %s" % (arg, width, value.shape))
        elif value.ndim != 1:
            raise ValueError("%s must have shape %s, got %s" % (
                arg, "(n, %d) or (%d*n,)" % (width, width) if width > 1 else "(n,)", value.shape))
        arr = _np.ascontiguousarray(value, dtype=_np.float64)
        total = arr.size
        obj: Any = arr
    elif isinstance(value, _array.array):
        arr = value if value.typecode == "d" else _array.array("d", value)
        total = len(arr)
        obj = arr
    else:
        if _np is not None and not isinstance(value, (list, tuple)) and hasattr(value, "__array__"):
            return _double_buffer(_np.asarray(value), arg, width, n)
        obj = _flatten(value, arg, width)
        total = len(obj)
    if n is None:
        if total % width:
            raise ValueError("%s must have a multiple of %d values (%d per particle), got %d"
                             % (arg, width, width, total))
        n = total // width
    elif total != width * n:
        if width == 1:
            raise ValueError("%s must have n = %d values, got %d" % (arg, n, total))
        raise ValueError("%s must have %d*n = %d values, got %d" % (arg, width, width * n, total))
    if total == 0:
        return _Buf(obj, _DUMMY, 0)
    if _is_numpy(obj):
        ptr = obj.ctypes.data_as(ctypes.POINTER(c_double))
    else:
        ptr = (c_double * total).from_buffer(obj)
    return _Buf(obj, ptr, n)


def _three(value: Any, arg: str) -> Any:
    return _double_buffer(value, arg, 1, 3).ptr


_OUT_TYPES = {"d": (c_double, "float64"), "q": (c_int64, "int64"), "i": (c_int32, "int32")}


def _out_buffer(code: str, n: int, width: int) -> Tuple[Any, Any]:
    """(result object, C pointer) for n particles of *width* values each."""
    ctype, npname = _OUT_TYPES[code]
    if config.use_numpy and _np is not None:
        shape = (n, width) if width > 1 else (n,)
        res = _np.zeros(shape, dtype=npname)
        if n == 0:
            return res, (ctype * 1)()
        return res, res.ctypes.data_as(ctypes.POINTER(ctype))
    res = _array.array(code, bytes(_array.array(code).itemsize * n * width))
    if n == 0:
        return res, (ctype * 1)()
    return res, (ctype * (n * width)).from_buffer(res)


assert _array.array("i").itemsize == 4 and _array.array("q").itemsize == 8


# ---------------------------------------------------------------------------------------
# the system

class System:
    """One simulated system (a gran_system): particles, contact law, box, integrator.

    Create it, then set the box, timestep and pair style before adding particles and
    stepping. Use it as a context manager or call :meth:`close`. Not thread-safe: one
    System must not be used from two threads at once.
    """

    def __init__(self) -> None:
        """Create an empty system (gran_create)."""
        self._h: Optional[int] = None
        h = c_void_p()
        st = _L.gran_create(byref(h))
        if st != Status.OK or not h.value:
            raise GranError(st or int(Status.ERR_NOMEM), "System()", "gran_create failed")
        self._h = h.value

    # -- lifecycle ----------------------------------------------------------------------
    def close(self) -> None:
        """Destroy the underlying system (gran_destroy). Idempotent."""
        h, self._h = getattr(self, "_h", None), None
        if h:
            _L.gran_destroy(h)

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has been called."""
        return not getattr(self, "_h", None)

    def __enter__(self) -> "System":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: never raise from __del__
            pass

    def __repr__(self) -> str:
        if self.closed:
            return "<gran.System (closed)>"
        return "<gran.System: %d particles, step %d>" % (self.count, self.current_step)

    def _handle(self, method: str) -> int:
        h = getattr(self, "_h", None)
        if not h:
            raise ClosedSystemError("System." + method)
        return h

    def _check(self, st: int, method: str) -> None:
        if st != Status.OK:
            raise GranError(st, "System." + method, _decode(_L.gran_last_error(self._h)))

    # -- configuration ------------------------------------------------------------------
    def set_box(self, lo: ArrayLike, hi: ArrayLike, periodic: Sequence[bool] = (False, False, False)
                ) -> None:
        """Set the box corners (3 values each) and per-axis periodicity (3 flags).
        Must be called before particles are added."""
        h = self._handle("set_box")
        if isinstance(periodic, (str, bytes)) or not hasattr(periodic, "__len__"):
            raise TypeError("periodic must be a sequence of 3 flags, got %s"
                            % type(periodic).__name__)
        if len(periodic) != 3:
            raise ValueError("periodic must have 3 values, got %d" % len(periodic))
        flags = (c_int * 3)(*[_flag(p, "periodic[%d]" % i) for i, p in enumerate(periodic)])
        self._check(_L.gran_set_box(h, _three(lo, "lo"), _three(hi, "hi"), flags), "set_box")

    def set_timestep(self, dt: float) -> None:
        """Set the fixed timestep (> 0; at most 1/50 of the shortest contact time)."""
        h = self._handle("set_timestep")
        self._check(_L.gran_set_timestep(h, _real(dt, "dt")), "set_timestep")

    def set_gravity(self, g: ArrayLike) -> None:
        """Set gravity, a constant acceleration vector (3 values) on free particles."""
        h = self._handle("set_gravity")
        self._check(_L.gran_set_gravity(h, _three(g, "g")), "set_gravity")

    def set_skin(self, skin: float) -> None:
        """Set the neighbor-list skin distance (> 0, default 0.1)."""
        h = self._handle("set_skin")
        self._check(_L.gran_set_skin(h, _real(skin, "skin")), "set_skin")

    def set_pair_style(self, model: Union[Model, int, str], kn: float, gamma_n: float,
                       xmu: float, dampflag: Union[int, bool] = 1) -> None:
        """Choose the contact law (a :class:`Model` or a LAMMPS style name such as
        ``"gran/hooke/history"``) and its normal stiffness, normal damping, friction
        coefficient and tangential-damping flag."""
        h = self._handle("set_pair_style")
        m = _to_model(model, "model")
        self._check(_L.gran_set_pair_style(h, int(m), _real(kn, "kn"), _real(gamma_n, "gamma_n"),
                                           _real(xmu, "xmu"), _flag(dampflag, "dampflag")),
                    "set_pair_style")

    def set_tangential(self, kt: float, gamma_t: float) -> None:
        """Override the tangential stiffness and damping (defaults 2/7 kn, gamma_n/2)."""
        h = self._handle("set_tangential")
        self._check(_L.gran_set_tangential(h, _real(kt, "kt"), _real(gamma_t, "gamma_t")),
                    "set_tangential")

    def set_limit_damping(self, on: bool) -> None:
        """Clamp attractive normal contact forces to zero (LAMMPS limit_damping)."""
        h = self._handle("set_limit_damping")
        self._check(_L.gran_set_limit_damping(h, _flag(on, "on")), "set_limit_damping")

    def set_threads(self, nthreads: int) -> None:
        """Set the number of threads (this build accepts only 1)."""
        h = self._handle("set_threads")
        self._check(_L.gran_set_threads(h, _integer(nthreads, "nthreads", 32)), "set_threads")

    # -- particles ----------------------------------------------------------------------
    def add_particles(self, x: ArrayLike, radius: Union[ArrayLike, float],
                      density: Union[ArrayLike, float], v: Optional[ArrayLike] = None,
                      omega: Optional[ArrayLike] = None) -> Any:
        """Add n spheres, all-or-nothing. *x* (and *v*, *omega*, default zero) hold 3n
        values, flat or as n rows; *radius* and *density* hold n values (a single number
        is used for every particle). Returns the n new ids (int64)."""
        h = self._handle("add_particles")
        xb = _double_buffer(x, "x", 3, None)
        n = xb.count
        if isinstance(radius, numbers.Real) and not isinstance(radius, bool):
            radius = [float(radius)] * n
        if isinstance(density, numbers.Real) and not isinstance(density, bool):
            density = [float(density)] * n
        rb = _double_buffer(radius, "radius", 1, n)
        db = _double_buffer(density, "density", 1, n)
        vb = None if v is None else _double_buffer(v, "v", 3, n)
        ob = None if omega is None else _double_buffer(omega, "omega", 3, n)
        ids, ptr = _out_buffer("q", n, 1)
        st = _L.gran_add_particles(h, n, xb.ptr, vb.ptr if vb else None,
                                   ob.ptr if ob else None, rb.ptr, db.ptr, ptr)
        self._check(st, "add_particles")
        return ids

    def set_frozen(self, id: int, frozen: bool = True) -> None:
        """Freeze (True) or release (False) particle *id* (LAMMPS fix freeze)."""
        h = self._handle("set_frozen")
        self._check(_L.gran_set_frozen(h, _integer(id, "id"), _flag(frozen, "frozen")),
                    "set_frozen")

    def is_frozen(self, id: int) -> bool:
        """Whether particle *id* is frozen."""
        h = self._handle("is_frozen")
        out = c_int(0)
        self._check(_L.gran_get_frozen(h, _integer(id, "id"), byref(out)), "is_frozen")
        return bool(out.value)

    def _set_vectors(self, fn: Any, value: ArrayLike, arg: str, method: str) -> None:
        h = self._handle(method)
        n = int(_L.gran_count(h))
        b = _double_buffer(value, arg, 3, n)
        self._check(fn(h, b.ptr, n), method)

    def set_positions(self, x: ArrayLike) -> None:
        """Replace all positions (3n values in id order; may be unwrapped on periodic axes)."""
        self._set_vectors(_L.gran_set_positions, x, "x", "set_positions")

    def set_velocities(self, v: ArrayLike) -> None:
        """Replace all velocities (3n values in id order; zero for frozen particles)."""
        self._set_vectors(_L.gran_set_velocities, v, "v", "set_velocities")

    def set_omegas(self, omega: ArrayLike) -> None:
        """Replace all angular velocities (3n values in id order; zero for frozen ones)."""
        self._set_vectors(_L.gran_set_omegas, omega, "omega", "set_omegas")

    # -- running ------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance by *n* velocity-Verlet steps (completed steps are kept on failure)."""
        h = self._handle("step")
        self._check(_L.gran_step(h, _integer(n, "n")), "step")

    # -- reading state ------------------------------------------------------------------
    def __len__(self) -> int:
        return int(_L.gran_count(self._handle("__len__")))

    @property
    def count(self) -> int:
        """Number of particles."""
        return int(_L.gran_count(self._handle("count")))

    @property
    def current_step(self) -> int:
        """Steps completed since creation."""
        return int(_L.gran_current_step(self._handle("current_step")))

    @property
    def time(self) -> float:
        """Simulated time since creation."""
        return float(_L.gran_current_time(self._handle("time")))

    @property
    def contact_count(self) -> int:
        """Pairs in contact at the last force evaluation."""
        return int(_L.gran_contact_count(self._handle("contact_count")))

    @property
    def neighbor_count(self) -> int:
        """Pairs in the neighbor list at the last rebuild."""
        return int(_L.gran_neighbor_count(self._handle("neighbor_count")))

    def _get(self, fn: Any, code: str, width: int, name: str) -> Any:
        h = self._handle(name)
        n = int(_L.gran_count(h))
        res, ptr = _out_buffer(code, n, width)
        self._check(fn(h, ptr, n), name)
        return res

    @property
    def ids(self) -> Any:
        """Particle ids, ascending (int64)."""
        return self._get(_L.gran_get_ids, "q", 1, "ids")

    @property
    def positions(self) -> Any:
        """Positions (wrapped on periodic axes), float64, (n, 3) or flat 3n."""
        return self._get(_L.gran_get_positions, "d", 3, "positions")

    @property
    def images(self) -> Any:
        """Periodic image counts (int32), (n, 3) or flat 3n."""
        return self._get(_L.gran_get_images, "i", 3, "images")

    @property
    def velocities(self) -> Any:
        """Velocities, float64, (n, 3) or flat 3n."""
        return self._get(_L.gran_get_velocities, "d", 3, "velocities")

    @property
    def omegas(self) -> Any:
        """Angular velocities, float64, (n, 3) or flat 3n."""
        return self._get(_L.gran_get_omegas, "d", 3, "omegas")

    @property
    def forces(self) -> Any:
        """Total forces of the last force evaluation, float64, (n, 3) or flat 3n."""
        return self._get(_L.gran_get_forces, "d", 3, "forces")

    @property
    def torques(self) -> Any:
        """Total torques of the last force evaluation, float64, (n, 3) or flat 3n."""
        return self._get(_L.gran_get_torques, "d", 3, "torques")

    @property
    def radii(self) -> Any:
        """Radii, float64, (n,)."""
        return self._get(_L.gran_get_radii, "d", 1, "radii")

    @property
    def masses(self) -> Any:
        """Masses (density * 4/3 pi r^3), float64, (n,)."""
        return self._get(_L.gran_get_masses, "d", 1, "masses")

    @property
    def energy(self) -> Energy:
        """Kinetic energy as an (translational, rotational) named tuple."""
        h = self._handle("energy")
        t, r = c_double(), c_double()
        self._check(_L.gran_get_energy(h, byref(t), byref(r)), "energy")
        return Energy(t.value, r.value)
