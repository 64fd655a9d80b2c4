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

Walls, random insertion, external forces and a post-force callback (for coupling), a
progress callback, contact records, the energy budget, the stress tensor, LAMMPS data
files in and LAMMPS dumps and VTK files out (:meth:`System.read_lammps_data`,
:meth:`System.write_lammps_dump`, :meth:`System.write_vtk`) and checkpoints
(:meth:`System.save`, :meth:`System.load`) are methods of :class:`System`;
axes are numbered 0 (x), 1 (y), 2 (z) and wall ids count up from 0, as in C.
"""

from __future__ import annotations

import array as _array
import ctypes
import enum
import math
import numbers
import os
import weakref
from collections import namedtuple
from ctypes import byref, c_double, c_int, c_int32, c_int64, c_size_t, c_void_p
from typing import Any, Callable, List, Optional, Sequence, Tuple, Union

from . import _lib

__all__ = [
    "GranError", "ClosedSystemError", "Status", "Model", "Energy", "ContactKind", "Contact",
    "EnergyBudget", "WallMotion", "Progress", "Profile", "System",
    "model_from_name", "model_name", "status_string", "library_version",
    "library_version_number", "library_path", "HAVE_NUMPY", "__version__",
]

__version__ = "0.3.13"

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
    ERR_CALLBACK = 9


class Model(enum.IntEnum):
    """gran_model: the contact laws (LAMMPS granular pair styles)."""
    HOOKE = 0
    HOOKE_HISTORY = 1
    HERTZ_HISTORY = 2
    HERTZIAN = 3


class ContactKind(enum.IntEnum):
    """gran_contact_kind: what the second body of a contact is."""
    PARTICLE = 0
    WALL = 1


#: Kinetic energy, as returned by :attr:`System.energy` (a tuple).
Energy = namedtuple("Energy", ["translational", "rotational"])

#: One contact of the last force evaluation (struct gran_contact), from
#: :attr:`System.contacts`. ``i`` and ``j`` are ids (for a pair i < j; for a wall contact j
#: is the wall id), ``kind`` a :class:`ContactKind`, ``sliding`` a bool, ``overlap`` a
#: float; the others are 3-tuples: ``normal`` (unit, from j to i), ``force`` (on i; a
#: particle j gets -force) = ``normal_elastic + normal_damping + tangential_elastic +
#: tangential_damping``, ``torque_i``, ``torque_j`` and ``shear``.
Contact = namedtuple("Contact", [name for name, _ in _lib.gran_contact._fields_])

#: The energy budget (struct gran_energy), from :attr:`System.energy_budget`; the balance
#: is kinetic + elastic + gravitational + dissipated - work = initial + injected, and
#: ``balance_error`` is its left side minus its right side.
EnergyBudget = namedtuple("EnergyBudget", [name for name, _ in _lib.gran_energy._fields_])

#: Where the time of :meth:`System.step` calls went (struct gran_profile), from
#: :attr:`System.profile`: step and neighbor-build counts, and wall-clock seconds in the
#: pair loop, neighbor builds, integration and the rest.
Profile = namedtuple("Profile", [name for name, _ in _lib.gran_profile._fields_])

#: A wall's displacement from where it was added and its velocity, from
#: :meth:`System.wall_motion`.
WallMotion = namedtuple("WallMotion", ["displacement", "velocity"])

#: Where a run stands (struct gran_progress), given to the progress callback: ``step``
#: (steps since creation), ``call_step`` and ``call_steps`` (steps done in and asked of
#: the current :meth:`System.step`), ``time``, ``kinetic`` (translational plus rotational
#: energy), ``contacts`` (pairs in contact) and ``particle_steps_per_second`` (speed since
#: the previous report, or since the call began).
Progress = namedtuple("Progress", [name for name, _ in _lib.gran_progress._fields_])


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


def _seed(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError("seed must be an int, got %s" % type(value).__name__)
    if not 0 <= int(value) < 1 << 64:
        raise ValueError("seed = %d must be in [0, 2**64)" % int(value))
    return int(value)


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


def _path(value: Any, arg: str) -> bytes:
    """A file name for C: str, bytes or os.PathLike, without NUL bytes."""
    if not isinstance(value, (str, bytes, os.PathLike)):
        raise TypeError("%s must be a str, bytes or os.PathLike, got %s"
                        % (arg, type(value).__name__))
    encoded = os.fsencode(value)
    if b"\0" in encoded:
        raise ValueError("%s must not contain NUL characters" % arg)
    return encoded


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

_INT_BITS = {"q": 64, "i": 32}


def _int_buffer(value: Any, arg: str, code: str, n: Optional[int]) -> _Buf:
    """Convert *value* (a flat sequence or 1-d NumPy array of integers) to contiguous
    int64 ("q") or int32 ("i"), n values (n=None: any number)."""
    ctype, npname = _OUT_TYPES[code]
    bits = _INT_BITS[code]
    if _is_numpy(value):
        if value.dtype.kind not in "iu":
            raise TypeError("%s must hold integers, got dtype %s" % (arg, value.dtype))
        if value.ndim != 1:
            raise ValueError("%s must have shape (n,), got %s" % (arg, value.shape))
        if value.size and not (-(1 << (bits - 1)) <= int(value.min())
                               and int(value.max()) < 1 << (bits - 1)):
            raise ValueError("%s holds values that do not fit in a %d-bit integer" % (arg, bits))
        obj: Any = _np.ascontiguousarray(value, dtype=npname)
        total = obj.size
    else:
        if isinstance(value, (str, bytes, bytearray)) or not hasattr(value, "__iter__"):
            raise TypeError("%s must be a sequence of ints, got %s" % (arg, type(value).__name__))
        obj = _array.array(code, [_integer(v, "%s[%d]" % (arg, i), bits)
                                  for i, v in enumerate(value)])
        total = len(obj)
    if n is not None and total != n:
        raise ValueError("%s must have n = %d values, got %d" % (arg, n, total))
    if total == 0:
        return _Buf(obj, (ctype * 1)(), 0)
    if _is_numpy(obj):
        return _Buf(obj, obj.ctypes.data_as(ctypes.POINTER(ctype)), total)
    return _Buf(obj, (ctype * total).from_buffer(obj), total)


def _contact(c: "_lib.gran_contact") -> Contact:
    values = [getattr(c, name) for name, _ in c._fields_]
    rec = Contact._make(tuple(v) if isinstance(v, ctypes.Array) else v for v in values)
    return rec._replace(kind=ContactKind(rec.kind), sliding=bool(rec.sliding))


def _progress(p: "_lib.gran_progress") -> Progress:
    return Progress._make(getattr(p, name) for name in Progress._fields)


def _trampoline(system: "weakref.ref[System]", fn: Callable[..., Any],
                arguments: Callable[..., Tuple[Any, ...]]) -> Callable:
    """A C callback around *fn*, called as fn(*arguments(system, *c_arguments)): nothing
    may unwind through C, so an exception is stored for System.step to re-raise, and the
    callback returns nonzero to stop."""
    def call(*c_arguments: Any) -> int:
        s = system()  # alive: C calls back only from within s.step()
        s._in_callback = True
        try:
            return 1 if fn(*arguments(s, *c_arguments)) else 0
        except BaseException as exc:
            s._callback_error = exc
            return 1
        finally:
            s._in_callback = False
    return call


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
        self._adopt(None)
        h = c_void_p()
        st = _L.gran_create(byref(h))
        if st != Status.OK or not h.value:
            raise GranError(st or int(Status.ERR_NOMEM), "System()", "gran_create failed")
        self._h = h.value

    def _adopt(self, handle: Optional[int]) -> None:
        self._h: Optional[int] = handle
        self._post_force: Any = None  # the C thunks of the callbacks, kept alive here
        self._progress: Any = None
        self._callback_error: Optional[BaseException] = None
        self._in_callback = False

    # -- lifecycle ----------------------------------------------------------------------
    def close(self) -> None:
        """Destroy the underlying system (gran_destroy). Idempotent. Not allowed from the
        post-force or progress callback (the system is being stepped)."""
        if getattr(self, "_in_callback", False):
            raise GranError(int(Status.ERR_STATE), "System.close",
                            "cannot close a system from its post-force or progress callback; "
                            "return a true value from the callback to stop step() instead")
        h, self._h = getattr(self, "_h", None), None
        if h:
            _L.gran_destroy(h)
        self._post_force = self._progress = None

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
        """Set the number of OpenMP threads that step this system (1 to 256, default 1).

        Results are bit for bit the same for any count (see gran_set_threads in gran.h).
        """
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
        """Advance by *n* velocity-Verlet steps (completed steps are kept on failure). If
        the post-force callback raised, the step it was called in is completed, stepping
        stops and that exception is raised here."""
        h = self._handle("step")
        nsteps = _integer(n, "n")
        self._callback_error = None
        st = _L.gran_step(h, nsteps)
        error, self._callback_error = self._callback_error, None
        if error is not None:
            raise error
        self._check(st, "step")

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

    @property
    def profile(self) -> Profile:
        """Where the time of step() calls went since creation or reset_profile()."""
        h = self._handle("profile")
        p = _lib.gran_profile()
        self._check(_L.gran_get_profile(h, byref(p)), "profile")
        return Profile._make(getattr(p, name) for name in Profile._fields)

    def reset_profile(self) -> None:
        """Start the profile again from zero."""
        self._check(_L.gran_reset_profile(self._handle("reset_profile")), "reset_profile")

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

    def _vector(self, fn: Any, name: str, *args: Any, width: int = 3) -> Any:
        """Call fn(handle, *args, out) for one small vector of *width* doubles."""
        h = self._handle(name)
        res, ptr = _out_buffer("d", width, 1)
        self._check(fn(h, *args, ptr), name)
        return res

    # -- input and output ---------------------------------------------------------------
    def read_lammps_data(self, path: Union[str, bytes, "os.PathLike[Any]"]) -> int:
        """Add the particles of a LAMMPS data file of atom style sphere (or granular),
        all-or-nothing; returns how many were added. Each keeps its LAMMPS id
        (:meth:`find_lammps_id`, :attr:`lammps_ids`) and type (:attr:`types`). Without a
        box the header's bounds become it, no axis periodic; with one they must equal it.
        Malformed content raises GranError (ERR_FORMAT) with the line number."""
        h = self._handle("read_lammps_data")
        added = c_size_t(0)
        self._check(_L.gran_read_lammps_data(h, _path(path, "path"), byref(added)),
                    "read_lammps_data")
        return added.value

    def find_lammps_id(self, lammps_id: int) -> int:
        """The libgran id of the particle with this LAMMPS id (GranError ERR_RANGE if none
        has it). Takes time proportional to the number of particles; for many, read
        :attr:`lammps_ids` once."""
        h = self._handle("find_lammps_id")
        out = c_int64(-1)
        self._check(_L.gran_find_lammps_id(h, _integer(lammps_id, "lammps_id"), byref(out)),
                    "find_lammps_id")
        return out.value

    @property
    def lammps_ids(self) -> Any:
        """Every particle's LAMMPS id in id order (int64), -1 for particles that did not
        come from a data file."""
        return self._get(_L.gran_get_lammps_ids, "q", 1, "lammps_ids")

    def write_lammps_dump(self, path: Union[str, bytes, "os.PathLike[Any]"],
                          append: bool = False) -> None:
        """Write the current state as one frame of a LAMMPS text dump (style custom: id type
        radius x y z vx vy vz omegax omegay omegaz fx fy fz), replacing the file or, with
        *append*, after the frames already in it. The id is the LAMMPS id of a particle
        from a data file, else the libgran id + 1. Written atomically."""
        h = self._handle("write_lammps_dump")
        self._check(_L.gran_write_lammps_dump(h, _path(path, "path"), _flag(append, "append")),
                    "write_lammps_dump")

    def write_vtk(self, path: Union[str, bytes, "os.PathLike[Any]"]) -> None:
        """Write the particles as VTK XML PolyData (.vtp, ASCII) with point data id, type,
        radius, velocity, angular_velocity and force. Written atomically."""
        h = self._handle("write_vtk")
        self._check(_L.gran_write_vtk(h, _path(path, "path")), "write_vtk")

    def write_vtk_walls(self, path: Union[str, bytes, "os.PathLike[Any]"], lo: ArrayLike,
                        hi: ArrayLike) -> None:
        """Write the walls, where they are now, as VTK XML PolyData (.vtp, ASCII) clipped to
        the region [lo, hi] (3 values each, hi > lo); cell data ``wall`` is the wall id."""
        h = self._handle("write_vtk_walls")
        self._check(_L.gran_write_vtk_walls(h, _path(path, "path"), _three(lo, "lo"),
                                            _three(hi, "hi")), "write_vtk_walls")

    # -- checkpoints --------------------------------------------------------------------
    def save(self, path: Union[str, bytes, "os.PathLike[Any]"]) -> None:
        """Save a checkpoint to *path*, atomically: written to a temporary file next to it,
        flushed and renamed over it. It holds everything that affects the future but the
        callbacks (post-force and progress); a loaded system continues bit for bit."""
        h = self._handle("save")
        self._check(_L.gran_save(h, _path(path, "path")), "save")

    def save_bytes(self) -> bytes:
        """The checkpoint :meth:`save` would write, as bytes."""
        h = self._handle("save_bytes")
        size = c_size_t(0)
        self._check(_L.gran_save_buffer(h, None, 0, byref(size)), "save_bytes")
        buffer = ctypes.create_string_buffer(max(size.value, 1))
        self._check(_L.gran_save_buffer(h, buffer, size.value, byref(size)), "save_bytes")
        return buffer.raw[:size.value]

    @classmethod
    def load(cls, path: Union[str, bytes, "os.PathLike[Any]"]) -> "System":
        """A new System from a checkpoint file (see :meth:`save`); without callbacks,
        which are not saved. Raises GranError (ERR_IO, ERR_FORMAT) saying what
        was wrong."""
        encoded = _path(path, "path")
        return cls._loaded(lambda out: _L.gran_load(encoded, out), "load")

    @classmethod
    def load_bytes(cls, data: Union[bytes, bytearray, memoryview]) -> "System":
        """A new System from a checkpoint in memory (see :meth:`save_bytes`)."""
        if isinstance(data, str) or not isinstance(data, (bytes, bytearray, memoryview)):
            raise TypeError("data must be bytes, bytearray or memoryview, got %s"
                            % type(data).__name__)
        raw = bytes(data)
        return cls._loaded(lambda out: _L.gran_load_buffer(raw, len(raw), out), "load_bytes")

    @classmethod
    def _loaded(cls, load: Callable[[Any], int], method: str) -> "System":
        """Wrap the handle a gran_load* call makes. On failure it is an empty system that
        holds the message: read, destroyed, raised."""
        h = c_void_p()
        st = load(byref(h))
        if st != Status.OK:
            message = _decode(_L.gran_last_error(h.value)) if h.value else ""
            if h.value:
                _L.gran_destroy(h.value)
            raise GranError(st, "System." + method, message)
        s = cls.__new__(cls)
        s._adopt(h.value)
        return s

    # -- walls --------------------------------------------------------------------------
    def add_wall_plane(self, axis: int, position: float, side: int = 1) -> int:
        """Add an infinite plane normal to *axis* (0, 1, 2) at coordinate *position*, with
        the particles on its high side for *side* = +1 (a floor) or its low side for -1 (a
        ceiling), as LAMMPS ``fix wall/gran``. Returns the wall id."""
        h = self._handle("add_wall_plane")
        wid = c_int(-1)
        self._check(_L.gran_add_wall_plane(h, _integer(axis, "axis", 32),
                                           _real(position, "position"),
                                           _integer(side, "side", 32), byref(wid)),
                    "add_wall_plane")
        return wid.value

    def add_wall_cylinder(self, axis: int, c1: float, c2: float, radius: float) -> int:
        """Add an infinite cylinder along *axis* with the particles inside; (c1, c2) is its
        center in the other two coordinates in cyclic order: (y, z) for axis 0, (z, x) for
        axis 1, (x, y) for axis 2. Returns the wall id."""
        h = self._handle("add_wall_cylinder")
        wid = c_int(-1)
        self._check(_L.gran_add_wall_cylinder(h, _integer(axis, "axis", 32), _real(c1, "c1"),
                                              _real(c2, "c2"), _real(radius, "radius"),
                                              byref(wid)), "add_wall_cylinder")
        return wid.value

    @property
    def wall_count(self) -> int:
        """Number of walls."""
        return int(_L.gran_wall_count(self._handle("wall_count")))

    def set_wall_pair_style(self, wall_id: int, model: Union[Model, int, str], kn: float,
                            gamma_n: float, xmu: float, dampflag: Union[int, bool] = 1) -> None:
        """Give a wall its own contact law, as :meth:`set_pair_style` (by default a wall
        uses the particles' law)."""
        h = self._handle("set_wall_pair_style")
        m = _to_model(model, "model")
        self._check(_L.gran_set_wall_pair_style(
            h, _integer(wall_id, "wall_id", 32), int(m), _real(kn, "kn"),
            _real(gamma_n, "gamma_n"), _real(xmu, "xmu"), _flag(dampflag, "dampflag")),
            "set_wall_pair_style")

    def set_wall_tangential(self, wall_id: int, kt: float, gamma_t: float) -> None:
        """Override the tangential stiffness and damping of a wall with its own law."""
        h = self._handle("set_wall_tangential")
        self._check(_L.gran_set_wall_tangential(h, _integer(wall_id, "wall_id", 32),
                                                _real(kt, "kt"), _real(gamma_t, "gamma_t")),
                    "set_wall_tangential")

    def set_wall_wiggle(self, wall_id: int, axis: int, amplitude: float, period: float) -> None:
        """Oscillate a wall along *axis*: displacement A - A cos(2 pi t / period), t from
        now. Along a plane's normal the plane moves; otherwise its surface slides."""
        h = self._handle("set_wall_wiggle")
        self._check(_L.gran_set_wall_wiggle(h, _integer(wall_id, "wall_id", 32),
                                            _integer(axis, "axis", 32),
                                            _real(amplitude, "amplitude"),
                                            _real(period, "period")), "set_wall_wiggle")

    def set_wall_shear(self, wall_id: int, axis: int, velocity: float) -> None:
        """Move a wall's surface at a constant speed: a plane slides along *axis* (in the
        plane); a cylinder turns about its own *axis* (counterclockwise for velocity > 0)."""
        h = self._handle("set_wall_shear")
        self._check(_L.gran_set_wall_shear(h, _integer(wall_id, "wall_id", 32),
                                           _integer(axis, "axis", 32),
                                           _real(velocity, "velocity")), "set_wall_shear")

    def wall_force(self, wall_id: int) -> Any:
        """The total force (3 values) the particles exerted on a wall at the last force
        evaluation."""
        return self._vector(_L.gran_get_wall_force, "wall_force",
                            _integer(wall_id, "wall_id", 32))

    def wall_motion(self, wall_id: int) -> WallMotion:
        """A wall's (displacement, velocity), 3 values each, at the current time."""
        h = self._handle("wall_motion")
        d, dp = _out_buffer("d", 3, 1)
        v, vp = _out_buffer("d", 3, 1)
        self._check(_L.gran_get_wall_motion(h, _integer(wall_id, "wall_id", 32), dp, vp),
                    "wall_motion")
        return WallMotion(d, v)

    # -- insertion, removal, types ------------------------------------------------------
    def insert_random(self, lo: ArrayLike, hi: ArrayLike, n: int, rmin: float, rmax: float,
                      density: float, v: Optional[ArrayLike] = None, seed: int = 0) -> Any:
        """Insert up to *n* spheres at random, non-overlapping places in the region
        [lo, hi], radii uniform in [rmin, rmax], all with velocity *v* (3 values, default
        zero). The same seed gives the same spheres. Returns the new ids (int64), as
        many as fitted."""
        h = self._handle("insert_random")
        count = _integer(n, "n")
        if count < 0:
            raise ValueError("n = %d must be >= 0" % count)
        ids, ptr = _out_buffer("q", count, 1)
        done = c_size_t(0)
        self._check(_L.gran_insert_random(
            h, _three(lo, "lo"), _three(hi, "hi"), count, _real(rmin, "rmin"),
            _real(rmax, "rmax"), _real(density, "density"),
            None if v is None else _three(v, "v"), _seed(seed), ptr, byref(done)),
            "insert_random")
        return ids[:done.value]

    def remove_particles(self, ids: ArrayLike) -> None:
        """Remove particles by id, all-or-nothing; the others keep their ids."""
        h = self._handle("remove_particles")
        b = _int_buffer(ids, "ids", "q", None)
        self._check(_L.gran_remove_particles(h, b.count, b.ptr), "remove_particles")

    def remove_in_region(self, lo: ArrayLike, hi: ArrayLike) -> int:
        """Remove every particle whose center lies in [lo, hi) on all three axes; returns
        how many were removed."""
        h = self._handle("remove_in_region")
        removed = c_size_t(0)
        self._check(_L.gran_remove_in_region(h, _three(lo, "lo"), _three(hi, "hi"),
                                             byref(removed)), "remove_in_region")
        return removed.value

    def set_types(self, types: ArrayLike) -> None:
        """Set every particle's integer type (n values in id order; default 0)."""
        h = self._handle("set_types")
        n = int(_L.gran_count(h))
        b = _int_buffer(types, "types", "i", n)
        self._check(_L.gran_set_types(h, b.ptr, n), "set_types")

    @property
    def types(self) -> Any:
        """Particle types (int32), (n,)."""
        return self._get(_L.gran_get_types, "i", 1, "types")

    def set_frozen_type(self, type: int, frozen: bool = True) -> None:
        """Freeze (True) or release (False) every particle that has *type* now."""
        h = self._handle("set_frozen_type")
        self._check(_L.gran_set_frozen_type(h, _integer(type, "type", 32),
                                            _flag(frozen, "frozen")), "set_frozen_type")

    # -- external forces and the post-force callback ------------------------------------
    def _forces(self, fn: Any, f: Optional[ArrayLike], torque: Optional[ArrayLike],
                method: str) -> None:
        h = self._handle(method)
        n = int(_L.gran_count(h))
        fb = None if f is None else _double_buffer(f, "f", 3, n)
        tb = None if torque is None else _double_buffer(torque, "torque", 3, n)
        self._check(fn(h, fb.ptr if fb else None, tb.ptr if tb else None, n), method)

    def set_external(self, f: Optional[ArrayLike] = None,
                     torque: Optional[ArrayLike] = None) -> None:
        """Hold a force and a torque (3n values each in id order, None for zero) on every
        particle, added at each force evaluation until changed or cleared."""
        self._forces(_L.gran_set_external, f, torque, "set_external")

    def clear_external(self) -> None:
        """Remove the forces and torques set by :meth:`set_external`."""
        h = self._handle("clear_external")
        self._check(_L.gran_clear_external(h), "clear_external")

    def _thunk(self, prototype: Any, fn: Optional[Callable[..., Any]],
               arguments: Callable[..., Tuple[Any, ...]]) -> Any:
        """The C function pointer of *prototype* that calls *fn* (NULL for None)."""
        if fn is None:
            return prototype()
        if not callable(fn):
            raise TypeError("fn must be callable or None, got %s" % type(fn).__name__)
        # a weak reference: the System owns the thunk, which must not own the System
        return prototype(_trampoline(weakref.ref(self), fn, arguments))

    def set_post_force_callback(self, fn: Optional[Callable[["System"], Any]]) -> None:
        """Call ``fn(system)`` after every force evaluation of :meth:`step`: once per step,
        and after the setup evaluation with which a step() after a change of state begins.
        Inside it the getters and :meth:`add_forces` may be used; calls that change the
        system raise GranError (ERR_STATE). A true return value ends step() after the
        current step with GranError (ERR_CALLBACK); an exception raised by fn ends it
        likewise, and step() raises that exception. None removes the callback."""
        h = self._handle("set_post_force_callback")
        thunk = self._thunk(_lib.POST_FORCE_FN, fn, lambda s, _sys, _user: (s,))
        self._check(_L.gran_set_post_force_callback(h, thunk, None), "set_post_force_callback")
        self._post_force = thunk  # C keeps only the pointer; freeing the thunk would crash

    def add_forces(self, f: Optional[ArrayLike] = None,
                   torque: Optional[ArrayLike] = None) -> None:
        """From the post-force callback only: add forces and torques (3n values each in id
        order, or None) to the current force evaluation."""
        self._forces(_L.gran_add_forces, f, torque, "add_forces")

    def set_progress_callback(self, fn: Optional[Callable[[Progress], Any]],
                              every: int = 1) -> None:
        """Call ``fn(progress)``, *progress* a :class:`Progress`, after each step whose
        number (:attr:`current_step`) is a multiple of *every* (>= 1) and after the last
        step of each :meth:`step` call, for progress bars and thermo tables. Inside it the
        getters may be used; calls that change the system raise GranError (ERR_STATE).
        A true return value ends step() with GranError (ERR_CALLBACK); an exception raised
        by fn ends it likewise, and step() raises that exception. It does not change the
        results of a run. None removes the callback."""
        h = self._handle("set_progress_callback")
        n = _integer(every, "every")
        thunk = self._thunk(_lib.PROGRESS_FN, fn, lambda _s, p, _user: (_progress(p.contents),))
        self._check(_L.gran_set_progress_callback(h, thunk, n, None), "set_progress_callback")
        self._progress = thunk  # kept alive as the post-force thunk is

    # -- contacts, energy budget, stress ------------------------------------------------
    def track_contacts(self, on: bool = True) -> None:
        """Record every contact at each force evaluation and keep the energy budget;
        needed by :attr:`contacts`, :attr:`energy_budget` and :attr:`stress`. Turning it on
        starts the budget afresh."""
        h = self._handle("track_contacts")
        self._check(_L.gran_track_contacts(h, _flag(on, "on")), "track_contacts")

    @property
    def contacts(self) -> List[Contact]:
        """Every contact of the last force evaluation as :class:`Contact` records, ordered
        particle pairs first (by i, j), then particle-wall contacts."""
        h = self._handle("contacts")
        count = c_size_t(0)
        self._check(_L.gran_get_contacts(h, None, 0, byref(count)), "contacts")
        records = (_lib.gran_contact * count.value)()
        if count.value:
            self._check(_L.gran_get_contacts(h, records, count.value, byref(count)), "contacts")
        return [_contact(c) for c in records]

    def contact_history(self, i: int, j: int) -> Any:
        """The shear history (3 values) of the pair (i, j), oriented for the normal from j
        to i; zero if they do not touch."""
        return self._vector(_L.gran_get_contact_history, "contact_history",
                            _integer(i, "i"), _integer(j, "j"))

    def set_contact_history(self, i: int, j: int, shear: ArrayLike) -> None:
        """Set the shear history of the pair (i, j) for the next step."""
        h = self._handle("set_contact_history")
        self._check(_L.gran_set_contact_history(h, _integer(i, "i"), _integer(j, "j"),
                                                _three(shear, "shear")), "set_contact_history")

    def wall_contact_history(self, id: int, wall_id: int) -> Any:
        """The shear history (3 values) of particle *id* on a wall; zero if not touching."""
        return self._vector(_L.gran_get_wall_contact_history, "wall_contact_history",
                            _integer(id, "id"), _integer(wall_id, "wall_id", 32))

    def set_wall_contact_history(self, id: int, wall_id: int, shear: ArrayLike) -> None:
        """Set the shear history of particle *id* on a wall for the next step."""
        h = self._handle("set_wall_contact_history")
        self._check(_L.gran_set_wall_contact_history(h, _integer(id, "id"),
                                                     _integer(wall_id, "wall_id", 32),
                                                     _three(shear, "shear")),
                    "set_wall_contact_history")

    @property
    def energy_budget(self) -> EnergyBudget:
        """The energy budget since contact tracking was turned on, as of the last step."""
        h = self._handle("energy_budget")
        e = _lib.gran_energy()
        self._check(_L.gran_get_energy_budget(h, byref(e)), "energy_budget")
        return EnergyBudget._make(getattr(e, name) for name in EnergyBudget._fields)

    @property
    def stress(self) -> Any:
        """The pressure tensor (kinetic plus contact virial, compression positive, as
        LAMMPS compute pressure), 6 values: xx, yy, zz, xy, xz, yz."""
        return self._vector(_L.gran_get_stress, "stress", width=6)
