"""Locating and loading libgran, and declaring every C prototype of include/gran.h.

The library is looked up, in order, at:

1. the path in the environment variable ``GRAN_LIBRARY`` (if set, only there);
2. a ``libgran.so*`` next to this package (a bundled copy);
3. the build tree: ``lib/libgran.so`` in this package's directory or any parent;
4. the system loader (``ctypes.util.find_library('gran')``, then ``libgran.so.0``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from ctypes import (POINTER, CFUNCTYPE, Structure, c_char_p, c_double, c_int, c_int32, c_int64,
                    c_size_t, c_uint64, c_void_p)
from pathlib import Path
from typing import List, Optional, Tuple

#: The major version of the C ABI this binding is written against (GRAN_VERSION_MAJOR).
EXPECTED_MAJOR = 0

_PKG_DIR = Path(__file__).resolve().parent

_c_double_p = POINTER(c_double)
_c_int_p = POINTER(c_int)
_c_int32_p = POINTER(c_int32)
_c_int64_p = POINTER(c_int64)
_c_size_p = POINTER(c_size_t)
_sys_p = c_void_p  # opaque gran_system *
_status = c_int    # gran_status (a C enum: int)
_model = c_int     # gran_model
_v3 = c_double * 3

#: gran_post_force_fn: int (*)(gran_system *sys, void *user).
POST_FORCE_FN = CFUNCTYPE(c_int, _sys_p, c_void_p)


class gran_contact(Structure):
    """struct gran_contact: one contact of the last force evaluation (C layout)."""
    _fields_ = [
        ("i", c_int64), ("j", c_int64), ("kind", c_int32), ("sliding", c_int32),
        ("overlap", c_double), ("normal", _v3), ("force", _v3), ("normal_elastic", _v3),
        ("normal_damping", _v3), ("tangential_elastic", _v3), ("tangential_damping", _v3),
        ("torque_i", _v3), ("torque_j", _v3), ("shear", _v3),
    ]


class gran_energy(Structure):
    """struct gran_energy: the energy budget (C layout, 14 doubles)."""
    _fields_ = [(name, c_double) for name in (
        "kinetic_translational", "kinetic_rotational", "elastic_normal", "elastic_tangential",
        "gravitational", "dissipated_normal", "dissipated_tangential", "dissipated_sliding",
        "dissipated_numerical", "work_walls", "work_external", "injected", "initial",
        "balance_error")]


class gran_profile(Structure):
    """struct gran_profile: where gran_step's time went (C layout)."""
    _fields_ = [("steps", c_int64), ("neighbor_builds", c_int64)] + [
        (name, c_double) for name in ("pair_seconds", "neighbor_seconds", "integrate_seconds",
                                      "other_seconds")]


class gran_progress(Structure):
    """struct gran_progress: what a progress callback is told (C layout)."""
    _fields_ = [
        ("step", c_int64), ("call_step", c_int64), ("call_steps", c_int64), ("time", c_double),
        ("kinetic", c_double), ("contacts", c_size_t), ("particle_steps_per_second", c_double),
    ]


#: gran_progress_fn: int (*)(const gran_progress *progress, void *user).
PROGRESS_FN = CFUNCTYPE(c_int, POINTER(gran_progress), c_void_p)

# gran.h documents gran_contact as 248 bytes without padding; gran_energy is 14 doubles.
assert ctypes.sizeof(gran_contact) == 248, ctypes.sizeof(gran_contact)
assert ctypes.sizeof(gran_energy) == 14 * 8, ctypes.sizeof(gran_energy)

#: name -> (restype, argtypes), one entry per function of include/gran.h.
PROTOTYPES = {
    # lifecycle, errors, version
    "gran_create": (_status, [POINTER(c_void_p)]),
    "gran_destroy": (None, [_sys_p]),
    "gran_last_error": (c_char_p, [_sys_p]),
    "gran_status_string": (c_char_p, [_status]),
    "gran_version_string": (c_char_p, []),
    "gran_version_number": (c_int, []),
    # configuration
    "gran_set_box": (_status, [_sys_p, _c_double_p, _c_double_p, _c_int_p]),
    "gran_set_timestep": (_status, [_sys_p, c_double]),
    "gran_set_gravity": (_status, [_sys_p, _c_double_p]),
    "gran_set_skin": (_status, [_sys_p, c_double]),
    "gran_set_pair_style": (_status, [_sys_p, _model, c_double, c_double, c_double, c_int]),
    "gran_set_tangential": (_status, [_sys_p, c_double, c_double]),
    "gran_set_limit_damping": (_status, [_sys_p, c_int]),
    "gran_model_from_name": (_status, [c_char_p, POINTER(_model)]),
    "gran_model_name": (c_char_p, [_model]),
    "gran_set_threads": (_status, [_sys_p, c_int]),
    # particles
    "gran_add_particles": (_status, [_sys_p, c_size_t, _c_double_p, _c_double_p, _c_double_p,
                                     _c_double_p, _c_double_p, _c_int64_p]),
    "gran_set_frozen": (_status, [_sys_p, c_int64, c_int]),
    "gran_get_frozen": (_status, [_sys_p, c_int64, _c_int_p]),
    "gran_count": (c_size_t, [_sys_p]),
    "gran_set_positions": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_set_velocities": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_set_omegas": (_status, [_sys_p, _c_double_p, c_size_t]),
    # running
    "gran_step": (_status, [_sys_p, c_int64]),
    "gran_current_step": (c_int64, [_sys_p]),
    "gran_current_time": (c_double, [_sys_p]),
    # reading state
    "gran_get_ids": (_status, [_sys_p, _c_int64_p, c_size_t]),
    "gran_get_positions": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_images": (_status, [_sys_p, _c_int32_p, c_size_t]),
    "gran_get_velocities": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_omegas": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_forces": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_torques": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_radii": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_masses": (_status, [_sys_p, _c_double_p, c_size_t]),
    "gran_get_energy": (_status, [_sys_p, _c_double_p, _c_double_p]),
    "gran_contact_count": (c_size_t, [_sys_p]),
    "gran_neighbor_count": (c_size_t, [_sys_p]),
    "gran_get_profile": (_status, [_sys_p, POINTER(gran_profile)]),
    "gran_reset_profile": (_status, [_sys_p]),
    # input and output
    "gran_read_lammps_data": (_status, [_sys_p, c_char_p, _c_size_p]),
    "gran_find_lammps_id": (_status, [_sys_p, c_int64, _c_int64_p]),
    "gran_get_lammps_ids": (_status, [_sys_p, _c_int64_p, c_size_t]),
    "gran_write_lammps_dump": (_status, [_sys_p, c_char_p, c_int]),
    "gran_write_vtk": (_status, [_sys_p, c_char_p]),
    "gran_write_vtk_walls": (_status, [_sys_p, c_char_p, _c_double_p, _c_double_p]),
    # checkpoints
    "gran_save": (_status, [_sys_p, c_char_p]),
    "gran_load": (_status, [c_char_p, POINTER(c_void_p)]),
    "gran_save_buffer": (_status, [_sys_p, c_void_p, c_size_t, _c_size_p]),
    "gran_load_buffer": (_status, [c_void_p, c_size_t, POINTER(c_void_p)]),
    # walls
    "gran_add_wall_plane": (_status, [_sys_p, c_int, c_double, c_int, _c_int_p]),
    "gran_add_wall_cylinder": (_status, [_sys_p, c_int, c_double, c_double, c_double, _c_int_p]),
    "gran_wall_count": (c_size_t, [_sys_p]),
    "gran_set_wall_pair_style": (_status, [_sys_p, c_int, _model, c_double, c_double, c_double,
                                           c_int]),
    "gran_set_wall_tangential": (_status, [_sys_p, c_int, c_double, c_double]),
    "gran_set_wall_wiggle": (_status, [_sys_p, c_int, c_int, c_double, c_double]),
    "gran_set_wall_shear": (_status, [_sys_p, c_int, c_int, c_double]),
    "gran_get_wall_force": (_status, [_sys_p, c_int, _c_double_p]),
    "gran_get_wall_motion": (_status, [_sys_p, c_int, _c_double_p, _c_double_p]),
    # insertion, removal, types
    "gran_insert_random": (_status, [_sys_p, _c_double_p, _c_double_p, c_size_t, c_double,
                                     c_double, c_double, _c_double_p, c_uint64, _c_int64_p,
                                     _c_size_p]),
    "gran_remove_particles": (_status, [_sys_p, c_size_t, _c_int64_p]),
    "gran_remove_in_region": (_status, [_sys_p, _c_double_p, _c_double_p, _c_size_p]),
    "gran_set_types": (_status, [_sys_p, _c_int32_p, c_size_t]),
    "gran_get_types": (_status, [_sys_p, _c_int32_p, c_size_t]),
    "gran_set_frozen_type": (_status, [_sys_p, c_int32, c_int]),
    # external forces and the post-force callback
    "gran_set_external": (_status, [_sys_p, _c_double_p, _c_double_p, c_size_t]),
    "gran_clear_external": (_status, [_sys_p]),
    "gran_set_post_force_callback": (_status, [_sys_p, POST_FORCE_FN, c_void_p]),
    "gran_add_forces": (_status, [_sys_p, _c_double_p, _c_double_p, c_size_t]),
    "gran_set_progress_callback": (_status, [_sys_p, PROGRESS_FN, c_int64, c_void_p]),
    # contacts, energy budget, stress
    "gran_track_contacts": (_status, [_sys_p, c_int]),
    "gran_get_contacts": (_status, [_sys_p, POINTER(gran_contact), c_size_t, _c_size_p]),
    "gran_get_contact_history": (_status, [_sys_p, c_int64, c_int64, _c_double_p]),
    "gran_set_contact_history": (_status, [_sys_p, c_int64, c_int64, _c_double_p]),
    "gran_get_wall_contact_history": (_status, [_sys_p, c_int64, c_int, _c_double_p]),
    "gran_set_wall_contact_history": (_status, [_sys_p, c_int64, c_int, _c_double_p]),
    "gran_get_energy_budget": (_status, [_sys_p, POINTER(gran_energy)]),
    "gran_get_stress": (_status, [_sys_p, _c_double_p]),
}


def version_mismatch(number: int, path: str = "libgran", expected_major: int = EXPECTED_MAJOR
                     ) -> Optional[str]:
    """Return an error message if the version *number* (MAJOR*10000 + MINOR*100 + PATCH)
    has another major version than *expected_major*, else None."""
    major = number // 10000
    if major == expected_major:
        return None
    found = "%d.%d.%d" % (major, (number // 100) % 100, number % 100)
    return ("%s is libgran %s (major version %d), but this Python binding (gran %s) "
            "needs major version %d; rebuild libgran from the matching sources or point "
            "GRAN_LIBRARY at a compatible libgran.so"
            % (path, found, major, _binding_version(), expected_major))


def _binding_version() -> str:
    return "%d.2.0" % EXPECTED_MAJOR


def candidates() -> List[Tuple[str, str]]:
    """The (description, path-or-name) pairs tried, in order, when no GRAN_LIBRARY is set."""
    out: List[Tuple[str, str]] = []
    # 2. next to the package
    bundled = sorted(_PKG_DIR.glob("libgran.so*"), key=lambda p: (p.name != "libgran.so.0", p.name))
    for p in bundled:
        out.append(("package directory", str(p)))
    if not bundled:
        out.append(("package directory", str(_PKG_DIR / "libgran.so*")))
    # 3. the build tree
    for d in [_PKG_DIR] + list(_PKG_DIR.parents):
        p = d / "lib" / "libgran.so"
        if p.exists():
            out.append(("build tree", str(p)))
    # 4. the system loader
    found = ctypes.util.find_library("gran")
    if found:
        out.append(("system loader (find_library)", found))
    out.append(("system loader", "libgran.so.0"))
    return out


def _declare(lib: ctypes.CDLL) -> None:
    for name, (restype, argtypes) in PROTOTYPES.items():
        fn = getattr(lib, name)  # AttributeError if missing
        fn.restype = restype
        fn.argtypes = argtypes


def _try_load(path: str) -> Tuple[Optional[ctypes.CDLL], str]:
    """Load *path*, check its version and declare the prototypes; (lib, '') or (None, why)."""
    try:
        lib = ctypes.CDLL(path)
    except OSError as exc:
        return None, str(exc)
    try:
        fn = lib.gran_version_number
    except AttributeError:
        return None, "not libgran: no gran_version_number symbol"
    fn.restype = c_int
    fn.argtypes = []
    why = version_mismatch(int(fn()), path)
    if why:
        return None, why
    try:
        _declare(lib)
    except AttributeError as exc:
        # a library of the same major version but an older minor one
        return None, "missing symbol: %s (this binding needs libgran >= %s)" % (
            exc, _binding_version())
    return lib, ""


def load() -> Tuple[ctypes.CDLL, str]:
    """Find and load libgran; return (library, path). Raises ImportError with every place
    looked at and how to fix it."""
    env = os.environ.get("GRAN_LIBRARY")
    if env:
        lib, why = _try_load(env)
        if lib is None:
            raise ImportError(
                "gran: cannot load libgran from GRAN_LIBRARY=%r: %s\n"
                "Fix: set GRAN_LIBRARY to the path of a built libgran.so (run `make` in the "
                "libgran source tree; it builds lib/libgran.so), or unset it to search the "
                "package directory, the build tree and the system loader." % (env, why))
        return lib, env
    tried = []
    for where, path in candidates():
        if "*" in path:
            tried.append("  %s: %s (none found)" % (where, path))
            continue
        lib, why = _try_load(path)
        if lib is not None:
            return lib, path
        tried.append("  %s: %s (%s)" % (where, path, why))
    raise ImportError(
        "gran: cannot find a usable libgran shared library. Looked at:\n%s\n"
        "Fix: run `make` in the libgran source tree (it builds lib/libgran.so), or set "
        "GRAN_LIBRARY to the full path of libgran.so, or install libgran where the system "
        "loader finds it (e.g. `make install` then `ldconfig`)." % "\n".join(tried))


lib, path = load()
