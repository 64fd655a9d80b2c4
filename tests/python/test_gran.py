"""Tests of the gran Python binding. Run from the repository root:

    python3 -m unittest discover -s tests/python -v      (or: python3 -m pytest tests/python)
"""

import array
import ctypes
import gc
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest
import weakref
import xml.etree.ElementTree as ET
from pathlib import Path

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
PKG = os.path.join(ROOT, "bindings", "python")
sys.path.insert(0, PKG)

import gran  # noqa: E402
from gran import _lib  # noqa: E402

try:
    import numpy as np
except ImportError:
    np = None


def _run_python(code, **env):
    e = dict(os.environ)
    e.pop("GRAN_LIBRARY", None)
    e["PYTHONPATH"] = PKG
    e.update(env)
    return subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, text=True,
                          timeout=60)


def _system(n=2):
    s = gran.System()
    s.set_box([0, 0, 0], [10, 10, 10], [True, True, False])
    s.set_timestep(1e-4)
    s.set_pair_style("gran/hooke/history", 2000.0, 50.0, 0.5)
    if n:
        s.add_particles([[1 + 2 * i, 1, 1] for i in range(n)], 0.5, 1.0)
    return s


class TestLoading(unittest.TestCase):
    def test_version(self):
        # the library built from this tree reports the header's version
        with open(os.path.join(ROOT, "include", "gran.h")) as f:
            parts = dict(re.findall(r"#define GRAN_VERSION_(MAJOR|MINOR|PATCH) (\d+)", f.read()))
        self.assertEqual(gran.library_version(), "%s.%s.%s" % (
            parts["MAJOR"], parts["MINOR"], parts["PATCH"]))
        self.assertEqual(gran.library_version_number() // 10000, _lib.EXPECTED_MAJOR)
        self.assertTrue(os.path.exists(gran.library_path))

    def test_version_mismatch_message(self):
        self.assertIsNone(_lib.version_mismatch(102, "x"))
        msg = _lib.version_mismatch(10203, "/some/libgran.so")
        self.assertIn("1.2.3", msg)
        self.assertIn("major version 1", msg)
        self.assertIn("major version 0", msg)

    def test_missing_library_subprocess(self):
        r = _run_python("import gran", GRAN_LIBRARY="/nonexistent/dir/libgran.so")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("ImportError", r.stderr)
        self.assertIn("GRAN_LIBRARY", r.stderr)
        self.assertIn("/nonexistent/dir/libgran.so", r.stderr)
        self.assertIn("make", r.stderr)

    def test_build_tree_lookup_subprocess(self):
        r = _run_python("import gran; print(gran.library_path)")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(r.stdout.strip())

    @unittest.skipUnless(shutil.which("cc"), "needs a C compiler")
    def test_wrong_major_subprocess(self):
        d = tempfile.mkdtemp()
        try:
            src, so = os.path.join(d, "fake.c"), os.path.join(d, "libgran.so")
            with open(src, "w") as f:
                f.write("int gran_version_number(void) { return 10203; }\n")
            subprocess.run(["cc", "-shared", "-fPIC", src, "-o", so], check=True)
            r = _run_python("import gran", GRAN_LIBRARY=so)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("ImportError", r.stderr)
            self.assertIn("1.2.3", r.stderr)
            self.assertIn("major version 0", r.stderr)
        finally:
            shutil.rmtree(d)


class TestEnums(unittest.TestCase):
    def test_values(self):
        self.assertEqual([int(m) for m in gran.Model], [0, 1, 2, 3])
        self.assertEqual(gran.Status.ERR_INVALID, 1)
        self.assertEqual(gran.Status.ERR_INTERNAL, 8)
        self.assertEqual(gran.Status.ERR_CALLBACK, 9)
        self.assertEqual([int(k) for k in gran.ContactKind], [0, 1])

    def test_model_names(self):
        self.assertIs(gran.model_from_name("gran/hooke/history"), gran.Model.HOOKE_HISTORY)
        self.assertIs(gran.model_from_name("no_history"), gran.Model.HOOKE)
        self.assertEqual(gran.model_name(gran.Model.HERTZ_HISTORY), "gran/hertz/history")
        with self.assertRaises(ValueError) as cm:
            gran.model_from_name("gran/bogus")
        self.assertIn("gran/bogus", str(cm.exception))
        with self.assertRaises(TypeError):
            gran.model_from_name(3)


class TestCollision(unittest.TestCase):
    def _restitution(self, model):
        kn, gamma_n, r, rho, v0 = 1e4, 20.0, 0.5, 1.0, 1.0
        m = rho * 4.0 / 3.0 * math.pi * r ** 3
        meff = m / 2
        omega = math.sqrt(kn / meff - gamma_n ** 2 / 4)
        t_c = math.pi / omega
        e_theory = math.exp(-gamma_n * math.pi / (2 * omega))
        dt = t_c / 100
        with gran.System() as s:
            s.set_box([-5, -5, -5], [5, 5, 5], [False, False, False])
            s.set_timestep(dt)
            s.set_pair_style(model, kn, gamma_n, 0.0)
            s.add_particles([-0.6, 0, 0, 0.6, 0, 0], [r, r], [rho, rho],
                            v=[v0, 0, 0, -v0, 0, 0])
            s.step(int(round(0.4 / dt)))
            self.assertEqual(s.contact_count, 0)
            vel = list(s.velocities)
            vx = [float(vel[0][0]), float(vel[1][0])] if np is not None and gran.config.use_numpy \
                else [vel[0], vel[3]]
        e = (vx[1] - vx[0]) / (2 * v0)
        self.assertAlmostEqual(e / e_theory, 1.0, delta=0.005)

    def test_hooke_restitution(self):
        self._restitution(gran.Model.HOOKE)

    def test_hooke_by_name(self):
        self._restitution("gran/hooke")


class ArrayMixin:
    numpy_mode = False

    def setUp(self):
        self._saved = gran.config.use_numpy
        gran.config.use_numpy = self.numpy_mode

    def tearDown(self):
        gran.config.use_numpy = self._saved

    def flat(self, a):
        if self.numpy_mode:
            return [float(c) for c in np.asarray(a).ravel()]
        return list(a)

    def test_round_trip(self):
        with _system(3) as s:
            x = [1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
            for form in (x, [x[0:3], x[3:6], x[6:9]], array.array("d", x), tuple(x)):
                s.set_positions(form)
                self.assertEqual(self.flat(s.positions), x)
            s.set_velocities(array.array("d", [0.5] * 9))
            self.assertEqual(self.flat(s.velocities), [0.5] * 9)
            s.set_omegas([[1, 2, 3]] * 3)
            self.assertEqual(self.flat(s.omegas), [1, 2, 3] * 3)
            self.assertEqual(self.flat(s.radii), [0.5] * 3)
            self.assertEqual(self.flat(s.ids), [0, 1, 2])
            self.assertEqual(self.flat(s.images), [0] * 9)
            self.assertEqual(len(self.flat(s.masses)), 3)
            self.assertEqual(self.flat(s.forces), [0.0] * 9)
            self.assertEqual(self.flat(s.torques), [0.0] * 9)
            s.step(2)
            self.assertEqual(s.current_step, 2)
            self.assertAlmostEqual(s.time, 2e-4)
            self.assertEqual(len(s), 3)
            self.assertEqual(s.count, 3)
            ke = s.energy
            self.assertIsInstance(ke, tuple)
            self.assertGreater(ke.translational, 0)
            self.assertGreater(ke[1], 0)

    def test_types(self):
        with _system(2) as s:
            if self.numpy_mode:
                self.assertEqual(s.positions.shape, (2, 3))
                self.assertEqual(s.positions.dtype, np.float64)
                self.assertEqual(s.ids.dtype, np.int64)
                self.assertEqual(s.images.dtype, np.int32)
                self.assertEqual(s.radii.shape, (2,))
            else:
                self.assertIsInstance(s.positions, array.array)
                self.assertEqual(s.positions.typecode, "d")
                self.assertEqual(len(s.positions), 6)
                self.assertEqual(s.ids.typecode, "q")
                self.assertEqual(s.images.typecode, "i")

    def test_periodic_images(self):
        with _system(1) as s:
            s.set_positions([12.0, -3.0, 1.0])
            self.assertEqual(self.flat(s.images), [1, -1, 0])
            self.assertEqual(self.flat(s.positions), [2.0, 7.0, 1.0])

    def test_empty(self):
        with _system(0) as s:
            self.assertEqual(len(self.flat(s.positions)), 0)
            self.assertEqual(len(self.flat(s.add_particles([], [], []))), 0)


class TestArraysPython(ArrayMixin, unittest.TestCase):
    numpy_mode = False


@unittest.skipUnless(np is not None, "NumPy not installed")
class TestArraysNumpy(ArrayMixin, unittest.TestCase):
    numpy_mode = True

    def test_numpy_inputs(self):
        with _system(2) as s:
            x = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
            s.set_positions(x)
            np.testing.assert_array_equal(s.positions, x)
            s.set_positions(np.asfortranarray(x + 1))
            np.testing.assert_array_equal(s.positions, x + 1)
            s.set_positions((x + 2).ravel().astype(np.float32))
            np.testing.assert_array_equal(s.positions, x + 2)
            s.set_velocities(np.zeros((2, 3), dtype=np.int64))
            with self.assertRaises(ValueError) as cm:
                s.set_positions(np.zeros((2, 4)))
            self.assertIn("x", str(cm.exception))
            with self.assertRaises(ValueError):
                s.set_positions(np.zeros((3, 3)))
            with self.assertRaises(TypeError):
                s.set_positions(np.array(["a"] * 6))
            ids = s.add_particles(np.array([[7.0, 7.0, 7.0]]), np.array([0.5]), np.array([1.0]))
            self.assertEqual(list(ids), [2])


class TestBadInput(unittest.TestCase):
    def test_lengths(self):
        with _system(2) as s:
            with self.assertRaises(ValueError) as cm:
                s.set_positions([1.0] * 5)
            self.assertIn("x must have 3*n = 6 values, got 5", str(cm.exception))
            with self.assertRaises(ValueError) as cm:
                s.set_velocities([[1, 2]] * 2)
            self.assertIn("v[0]", str(cm.exception))
            with self.assertRaises(ValueError) as cm:
                s.add_particles([[5, 5, 5]], [0.5, 0.5], [1.0])
            self.assertIn("radius", str(cm.exception))
            with self.assertRaises(ValueError) as cm:
                s.add_particles([5, 5, 5, 6], 0.5, 1.0)
            self.assertIn("x", str(cm.exception))
            with self.assertRaises(ValueError) as cm:
                s.set_gravity([0, 0])
            self.assertIn("g", str(cm.exception))
            with self.assertRaises(ValueError):
                s.add_particles([[5, 5, 5]], 0.5, 1.0, v=[1, 2])
            self.assertEqual(s.count, 2)

    def test_types(self):
        with _system(2) as s:
            for call, name in ((lambda: s.set_timestep("x"), "dt"),
                               (lambda: s.set_positions("abcdef"), "x"),
                               (lambda: s.set_positions([1, 2, 3, 4, 5, "6"]), "x[5]"),
                               (lambda: s.set_positions(None), "x"),
                               (lambda: s.set_frozen(1.5, True), "id"),
                               (lambda: s.step(2.0), "n"),
                               (lambda: s.set_pair_style(1.5, 1, 1, 1), "model"),
                               (lambda: s.set_gravity(5), "g")):
                with self.assertRaises(TypeError, msg=name) as cm:
                    call()
                self.assertIn(name, str(cm.exception))

    def test_nan(self):
        with _system(2) as s:
            with self.assertRaises(gran.GranError) as cm:
                s.set_positions([1, 1, 1, 3, float("nan"), 1])
            e = cm.exception
            self.assertEqual(e.status, gran.Status.ERR_INVALID)
            self.assertEqual(e.status_name, "GRAN_ERR_INVALID")
            self.assertIn("set_positions", e.message)
            self.assertIn("nan", e.library_message.lower())
            with self.assertRaises(gran.GranError):
                s.set_timestep(float("nan"))

    def test_unknown_model_and_id(self):
        with _system(2) as s:
            with self.assertRaises(ValueError) as cm:
                s.set_pair_style("gran/nonsense", 1, 1, 1)
            self.assertIn("gran/nonsense", str(cm.exception))
            with self.assertRaises(ValueError):
                s.set_pair_style(7, 1, 1, 1)
            with self.assertRaises(gran.GranError) as cm:
                s.set_frozen(99, True)
            self.assertEqual(cm.exception.status, gran.Status.ERR_RANGE)
            self.assertIn("set_frozen", str(cm.exception))
            with self.assertRaises(gran.GranError):
                s.is_frozen(-1)
            s.set_frozen(1, True)
            self.assertTrue(s.is_frozen(1))
            self.assertFalse(s.is_frozen(0))

    def test_library_errors(self):
        with _system(2) as s:
            with self.assertRaises(gran.GranError) as cm:
                s.set_threads(257)
            self.assertEqual(cm.exception.status, gran.Status.ERR_RANGE)
            s.set_threads(2)
            s.set_threads(1)
            with self.assertRaises(gran.GranError) as cm:
                s.set_box([0, 0, 0], [1, 1, 1])
            self.assertEqual(cm.exception.status, gran.Status.ERR_STATE)
            with self.assertRaises(gran.GranError):
                s.step(-1)
            s.set_tangential(100.0, 1.0)
            s.set_limit_damping(True)
            s.set_skin(0.2)
            s.step(1)
            self.assertGreaterEqual(s.neighbor_count, 0)
            p = s.profile
            self.assertEqual(p.steps, 1)
            self.assertGreaterEqual(p.neighbor_builds, 1)
            self.assertGreaterEqual(min(p.pair_seconds, p.neighbor_seconds, p.integrate_seconds,
                                        p.other_seconds), 0.0)
            s.reset_profile()
            self.assertEqual(s.profile.steps, 0)
        with gran.System() as s:
            with self.assertRaises(gran.GranError) as cm:
                s.step(1)
            self.assertEqual(cm.exception.status, gran.Status.ERR_STATE)

    def test_closed(self):
        s = _system(1)
        s.close()
        s.close()
        self.assertTrue(s.closed)
        for name, call in (("step", lambda: s.step()), ("positions", lambda: s.positions),
                           ("set_timestep", lambda: s.set_timestep(1.0)),
                           ("count", lambda: s.count), ("energy", lambda: s.energy)):
            with self.assertRaises(gran.GranError) as cm:
                call()
            self.assertIsInstance(cm.exception, ValueError)
            self.assertIn(name, str(cm.exception))
        del s


# ---------------------------------------------------------------------------------------
# the 0.2 API: walls, insertion and removal, types, external forces and the callback,
# contacts, energy budget, stress

R, RHO = 0.5, 1.0
M = RHO * 4.0 / 3.0 * math.pi * R ** 3  # mass of a test sphere
I = 0.4 * M * R ** 2                    # its moment of inertia
INVALID, STATE, RANGE = gran.Status.ERR_INVALID, gran.Status.ERR_STATE, gran.Status.ERR_RANGE


def _vec(a):
    """A getter's result (array.array or NumPy array, any shape) as a flat list of floats."""
    return [float(c) for c in (a.ravel() if hasattr(a, "ravel") else a)]


def _rows(a):
    v = _vec(a)
    return [v[k:k + 3] for k in range(0, len(v), 3)]


def _floor(kn=1e4, gamma_n=200.0, xmu=0.5, dt=2e-4, g=1.0):
    """One sphere just touching a floor (wall 0, z = 0) under gravity g; x, y periodic.
    With m = 0.52, sqrt(kn/m) = 138 and gamma_n/2 = 100, so contacts settle within
    0.4 time units (2000 steps) to rounding, and dt is 1/165 of the contact time."""
    s = gran.System()
    s.set_box([0, 0, 0], [10, 10, 10], [True, True, False])
    s.set_timestep(dt)
    s.set_pair_style("gran/hooke/history", kn, gamma_n, xmu)
    s.set_gravity([0, 0, -g])
    s.add_wall_plane(2, 0.0, 1)
    s.add_particles([[5, 5, R]], R, RHO)
    return s


def _box():
    s = gran.System()
    s.set_box([0, 0, 0], [4, 4, 10], [True, True, False])
    s.set_timestep(1e-4)
    s.set_pair_style("gran/hooke/history", 1e4, 100.0, 0.5)
    return s


def _free(n=1):
    """n spheres far apart in an open box, without gravity or contacts."""
    s = gran.System()
    s.set_box([0, 0, 0], [10, 10, 10])
    s.set_timestep(1e-3)
    s.set_pair_style("gran/hooke", 1e4, 10.0, 0.5)
    s.add_particles([[2 + 3 * k, 5, 5] for k in range(n)], R, RHO)
    return s


def _pressed_pair(model="gran/hooke/history", kn=1e4, d=0.99):
    """Two spheres d apart along x, held at overlap 2R - d by opposite external forces
    kn (2R - d), so that they stay at rest (to rounding)."""
    s = gran.System()
    s.set_box([0, 0, 0], [4, 4, 4])
    s.set_timestep(1e-4)
    s.set_pair_style(model, kn, 50.0, 0.5)
    s.add_particles([[1.5, 2, 2], [1.5 + d, 2, 2]], R, RHO)
    f = kn * (2 * R - d)
    s.set_external([f, 0, 0, -f, 0, 0])
    return s


def _pile(g=10.0, dt=1e-4):
    """40 spheres poured onto a floor (3 x 3, periodic) and settling, with tracking on from
    the start; after 2 time units there are some 70 contacts."""
    s = gran.System()
    s.set_box([0, 0, 0], [3, 3, 20], [True, True, False])
    s.set_timestep(dt)
    s.set_pair_style("gran/hooke/history", 2e4, 100.0, 0.5)
    s.set_gravity([0, 0, -g])
    s.add_wall_plane(2, 0.0, 1)
    s.insert_random([0, 0, 0], [3, 3, 6], 40, 0.3, 0.4, 1.0, seed=5)
    s.track_contacts()
    s.step(20000)
    return s


class _GranCase(unittest.TestCase):
    def assertGranError(self, call, status, needle):
        """call() raises GranError with this status and a library message naming needle."""
        with self.assertRaises(gran.GranError) as cm:
            call()
        self.assertEqual(cm.exception.status, status, cm.exception)
        self.assertIn(needle, cm.exception.library_message)


class TestStructLayout(unittest.TestCase):
    def test_sizes(self):
        self.assertEqual(ctypes.sizeof(_lib.gran_contact), 248)
        self.assertEqual(ctypes.sizeof(_lib.gran_energy), 14 * 8)
        self.assertEqual(gran.Contact._fields[:5], ("i", "j", "kind", "sliding", "overlap"))
        self.assertEqual(gran.EnergyBudget._fields[-1], "balance_error")
        self.assertEqual(gran.Progress._fields, ("step", "call_step", "call_steps", "time",
                                                 "kinetic", "contacts",
                                                 "particle_steps_per_second"))

    @unittest.skipUnless(shutil.which("cc"), "needs a C compiler")
    def test_offsets_match_the_header(self):
        # a C program built against include/gran.h prints every field's offset
        want, lines = [], []
        for struct in (_lib.gran_contact, _lib.gran_energy, _lib.gran_progress):
            c = struct.__name__
            want.append("%s sizeof %d" % (c, ctypes.sizeof(struct)))
            lines.append('printf("%s sizeof %%zu\\n", sizeof(struct %s));' % (c, c))
            for name, _ in struct._fields_:
                want.append("%s %s %d" % (c, name, getattr(struct, name).offset))
                lines.append('printf("%s %s %%zu\\n", offsetof(struct %s, %s));'
                             % (c, name, c, name))
        d = tempfile.mkdtemp()
        try:
            src, exe = os.path.join(d, "layout.c"), os.path.join(d, "layout")
            with open(src, "w") as f:
                f.write('#include <stddef.h>\n#include <stdio.h>\n#include "gran.h"\n'
                        "int main(void) {\n%s\nreturn 0;\n}\n" % "\n".join(lines))
            subprocess.run(["cc", "-std=c99", "-I", os.path.join(ROOT, "include"), src,
                            "-o", exe], check=True)
            out = subprocess.run([exe], check=True, capture_output=True, text=True).stdout
        finally:
            shutil.rmtree(d)
        self.assertEqual(out.split("\n")[:-1], want)


class TestWalls(_GranCase):
    def test_floor_carries_weight(self):
        # At rest on a floor with its own law (kn_w), the overlap is m g / kn_w and the
        # sphere pushes the wall down with its weight; settled to rounding (see _floor),
        # so 1e-9 covers the rounding of a 2e-5 overlap taken from positions near 0.5.
        knw, g = 3e4, 1.0
        with _floor(g=g) as s:
            s.set_wall_pair_style(0, "gran/hooke/history", knw, 300.0, 0.5)
            s.track_contacts()
            s.step(2000)
            overlap = R - _vec(s.positions)[2]
            self.assertAlmostEqual(overlap / (M * g / knw), 1.0, delta=1e-9)
            fw = _vec(s.wall_force(0))
            self.assertEqual(fw[:2], [0.0, 0.0])
            self.assertAlmostEqual(fw[2] / (-M * g), 1.0, delta=1e-12)
            (c,) = s.contacts
            self.assertEqual((c.kind, c.i, c.j, c.sliding), (gran.ContactKind.WALL, 0, 0, False))
            self.assertEqual(c.normal, (0.0, 0.0, 1.0))
            self.assertAlmostEqual(c.overlap, overlap, delta=1e-15)
            self.assertAlmostEqual(c.force[2], -fw[2], delta=1e-15)

    def test_cylinder_holds_external_force(self):
        # A sphere pushed outward by a held force F against a z-cylinder of radius Rc comes
        # to rest at overlap F/kn (1e-12: rounding of positions near 6.5), and the wall
        # feels F.
        kn, F, Rc = 1e4, 2.0, 2.0
        with gran.System() as s:
            s.set_box([0, 0, 0], [10, 10, 10], [False, False, True])
            s.set_timestep(2e-4)
            s.set_pair_style("gran/hooke", kn, 200.0, 0.0)
            w = s.add_wall_cylinder(2, 5.0, 5.0, Rc)
            s.add_particles([[5 + Rc - R, 5, 5]], R, RHO)  # touching the wall
            s.set_external([F, 0, 0])
            s.step(3000)
            x = _vec(s.positions)
            self.assertAlmostEqual(x[0], 5 + Rc - R + F / kn, delta=1e-12)
            self.assertEqual(x[1:], [5.0, 5.0])
            fw = _vec(s.wall_force(w))
            self.assertAlmostEqual(fw[0], F, delta=1e-10)
            self.assertEqual(fw[1:], [0.0, 0.0])
            self.assertEqual(s.wall_count, 1)

    def test_static_friction_spring(self):
        # A held tangential force F < xmu m g, with the torque -R F y that keeps the sphere
        # from rolling, is carried by the wall's tangential spring alone: s = F / kt along
        # x. 1e-6: the tangential mode has not quite died out after 5000 steps (measured
        # 2e-9).
        kt, F = 1000.0, 0.1 * M
        with _floor() as s:
            s.set_wall_pair_style(0, "gran/hooke/history", 1e4, 200.0, 0.5)
            s.set_wall_tangential(0, kt, 100.0)
            s.set_external([F, 0, 0], [0, -R * F, 0])
            s.step(5000)
            shear = _vec(s.wall_contact_history(0, 0))
            self.assertAlmostEqual(shear[0] / (F / kt), 1.0, delta=1e-6)
            self.assertEqual(shear[1:], [0.0, 0.0])

    def test_set_wall_contact_history(self):
        # A sphere at rest on the floor given shear s: the next step's spring force is
        # -kt s', with s' = s + v_t dt the step's update, where the spring has accelerated
        # the contact point at (1 + m R^2 / I) kt s / m = (7/2) kt s / m for half a step:
        # s' = s (1 - 7 kt dt^2 / (4 m)), a change of 4e-4 predicted to 1e-6.
        kn, dt, s0 = 1e4, 2e-4, 1e-5
        kt = 2.0 / 7.0 * kn  # the default
        with _floor(kn=kn, dt=dt) as s:
            s.step(2000)
            s.track_contacts()
            s.set_wall_contact_history(0, 0, [s0, 0, 0])
            s.step(1)
            updated = s0 * (1 - 7 * kt * dt ** 2 / (4 * M))
            (c,) = s.contacts
            self.assertAlmostEqual(c.tangential_elastic[0] / (-kt * updated), 1.0, delta=1e-6)
            self.assertAlmostEqual(_vec(s.wall_contact_history(0, 0))[0] / updated, 1.0,
                                   delta=1e-6)

    def test_shear_belt(self):
        # A sphere on a floor sliding at V along x is spun up by friction until it rolls.
        # Its angular momentum about the contact line is conserved (friction acts on that
        # line; gravity and the normal force cancel), so m v R + I w_y = 0, and rolling,
        # v - R w_y = V, gives v = 2V/7 and w_y = -5V/(7R). Settled to rounding (1e-9).
        V = 0.5
        with _floor() as s:
            s.set_wall_shear(0, 0, V)
            s.step(5000)
            v, w = _vec(s.velocities), _vec(s.omegas)
            self.assertAlmostEqual(v[0], 2 * V / 7, delta=1e-9)
            self.assertAlmostEqual(w[1], -5 * V / (7 * R), delta=1e-9)
            self.assertEqual(_vec(s.wall_motion(0).displacement), [0.0, 0.0, 0.0])

    def test_wiggle_motion(self):
        # Displacement A - A cos(2 pi t/T) and velocity (2 pi A/T) sin(2 pi t/T), t counted
        # from the call (1e-12: rounding); the sphere rides on the floor (within its 5e-5
        # overlap). The floor's peak acceleration, A (2 pi/T)^2 = 0.3, is below g.
        A, T, dt, n = 0.002, 0.5, 2e-4, 300
        with _floor(dt=dt) as s:
            s.step(10)
            s.set_wall_wiggle(0, 2, A, T)
            s.step(n)
            t = n * dt
            d, v = s.wall_motion(0)
            d, v = _vec(d), _vec(v)
            self.assertEqual(d[:2] + v[:2], [0.0] * 4)
            self.assertAlmostEqual(d[2], A - A * math.cos(2 * math.pi * t / T), delta=1e-12)
            self.assertAlmostEqual(v[2], 2 * math.pi * A / T * math.sin(2 * math.pi * t / T),
                                   delta=1e-12)
            self.assertAlmostEqual(_vec(s.positions)[2], R + d[2], delta=1e-4)

    def test_bad_wall_arguments(self):
        with _floor() as s:
            before = _vec(s.positions)
            for call, status, needle in (
                    (lambda: s.add_wall_plane(3, 0.0, 1), INVALID, "axis"),
                    (lambda: s.add_wall_plane(2, 0.0, 0), INVALID, "side"),
                    (lambda: s.add_wall_plane(2, float("inf"), 1), INVALID, "position"),
                    (lambda: s.add_wall_cylinder(-1, 1.0, 1.0, 1.0), INVALID, "axis"),
                    (lambda: s.add_wall_cylinder(0, 1.0, 1.0, -1.0), INVALID, "radius"),
                    (lambda: s.set_wall_shear(0, 2, 1.0), INVALID, "axis"),
                    (lambda: s.set_wall_wiggle(0, 1, 0.1, 0.0), INVALID, "period"),
                    (lambda: s.set_wall_tangential(0, 1.0, 1.0), STATE,
                     "gran_set_wall_pair_style"),
                    (lambda: s.set_wall_pair_style(5, "hooke", 1.0, 0.0, 0.0), RANGE, "wall"),
                    (lambda: s.set_wall_pair_style(0, "hooke", -1.0, 0.0, 0.0), INVALID, "kn"),
                    (lambda: s.wall_force(7), RANGE, "wall"),
                    (lambda: s.wall_motion(-1), RANGE, "wall"),
                    (lambda: s.wall_contact_history(0, 3), RANGE, "wall")):
                self.assertGranError(call, status, needle)
            with self.assertRaises(TypeError):
                s.add_wall_plane(2.0, 0.0, 1)
            self.assertEqual(s.wall_count, 1)
            self.assertEqual(_vec(s.positions), before)
            s.step(10)  # the failed set_wall_shear left the floor still: the sphere too
            self.assertEqual(_vec(s.velocities)[0], 0.0)


class TestInsertRemoveTypes(_GranCase):
    @staticmethod
    def _cylinder_with_floor(s):
        s.add_particles([[2, 2, 5]], 0.5, 1.0)  # an existing sphere to keep clear of
        s.add_wall_plane(2, 1.0, 1)
        s.add_wall_cylinder(2, 2.0, 2.0, 1.9)
        return s.insert_random([0, 0, 0], [4, 4, 6], 40, 0.2, 0.3, 1.0, seed=3)

    def test_insert_random(self):
        # Each new sphere lies in the region, above the floor at z = 1, inside the cylinder
        # of radius 1.9 and clear of every other sphere (1e-12: rounding). The cylinder
        # keeps them 0.1 from the periodic x and y faces, so images need no check.
        with _box() as s:
            ids = self._cylinder_with_floor(s)
            self.assertEqual(_vec(ids), list(range(1, 41)))
            x, r = _rows(s.positions), _vec(s.radii)
            for k in range(1, 41):
                self.assertTrue(0.2 <= r[k] <= 0.3)
                self.assertGreaterEqual(x[k][2] - r[k], 1.0 - 1e-12)
                self.assertLessEqual(x[k][2] + r[k], 6.0 + 1e-12)
                self.assertLessEqual(math.hypot(x[k][0] - 2, x[k][1] - 2) + r[k], 1.9 + 1e-12)
                for j in range(k):
                    self.assertGreaterEqual(math.dist(x[j], x[k]), r[j] + r[k] - 1e-12)
            with _box() as t:  # the same seed and state give the same spheres
                self._cylinder_with_floor(t)
                self.assertEqual(_vec(t.positions), _vec(s.positions))
            self.assertGranError(lambda: s.insert_random([0, 0, 0], [4, 4, 6], 5, 0.3, 0.2, 1.0),
                                 INVALID, "rmax")
            self.assertGranError(lambda: s.insert_random([0, 0, 0], [0.1, 4, 6], 5, 0.2, 0.3, 1.0),
                                 INVALID, "region")
            with self.assertRaises(ValueError):
                s.insert_random([0, 0, 0], [4, 4, 6], 5, 0.2, 0.3, 1.0, seed=-1)
            self.assertEqual(s.count, 41)

    def test_remove_particles_keeps_ids(self):
        with _box() as s:
            s.add_particles([[0.5 + 0.7 * k, 2, 2] for k in range(5)], 0.3, 1.0)
            x = _rows(s.positions)
            s.remove_particles([3, 1])
            self.assertEqual(_vec(s.ids), [0, 2, 4])
            self.assertEqual(_rows(s.positions), [x[0], x[2], x[4]])
            self.assertEqual(_vec(s.add_particles([[3.5, 3.5, 3.5]], 0.3, 1.0)), [5])
            self.assertGranError(lambda: s.remove_particles([0, 0]), INVALID, "id 0")
            self.assertGranError(lambda: s.remove_particles([2, 1]), RANGE, "id 1")
            with self.assertRaises(TypeError):
                s.remove_particles([2.0])
            self.assertEqual(_vec(s.ids), [0, 2, 4, 5])
            s.remove_particles(np.array([5, 0]) if np is not None and gran.config.use_numpy
                               else array.array("q", [5, 0]))
            self.assertEqual(_vec(s.ids), [2, 4])

    def test_remove_in_region(self):
        with _box() as s:
            s.insert_random([0, 0, 0], [4, 4, 6], 60, 0.2, 0.3, 1.0, seed=11)
            lo, hi = [0, 0, 0], [4, 4, 3]
            ids, x = _vec(s.ids), _rows(s.positions)
            inside = [i for i, p in zip(ids, x) if all(lo[a] <= p[a] < hi[a] for a in range(3))]
            self.assertGreater(len(inside), 0)
            self.assertEqual(s.remove_in_region(lo, hi), len(inside))
            self.assertEqual(_vec(s.ids), [i for i in ids if i not in inside])
            self.assertGranError(lambda: s.remove_in_region([0, 0, 0], [4, 4, 0]), INVALID, "hi")
            self.assertEqual(s.count, 60 - len(inside))

    def test_types_and_frozen_type(self):
        # Type 1 frozen, the others fall freely: v = g t exactly for a constant force in
        # velocity Verlet (1e-15: rounding); frozen ones stay where they are.
        g, n, dt = 2.0, 100, 1e-4
        with _box() as s:
            s.set_gravity([0, 0, -g])
            s.add_particles([[0.5 + k, 2, 5] for k in range(4)], 0.3, 1.0)
            self.assertEqual(_vec(s.types), [0] * 4)
            s.set_types([0, 1, 0, 1])
            self.assertEqual(_vec(s.types), [0, 1, 0, 1])
            s.set_frozen_type(1)
            self.assertEqual([s.is_frozen(k) for k in range(4)], [False, True, False, True])
            x0 = _rows(s.positions)
            s.step(n)
            vz = _vec(s.velocities)[2::3]
            for k, expect in enumerate([-g * n * dt, 0.0, -g * n * dt, 0.0]):
                self.assertAlmostEqual(vz[k], expect, delta=1e-15)
            self.assertEqual(_rows(s.positions)[1::2], x0[1::2])
            self.assertGranError(lambda: s.set_frozen_type(9), RANGE, "type 9")
            self.assertGranError(lambda: s.set_frozen_type(1, 3), INVALID, "frozen")
            with self.assertRaises(ValueError) as cm:
                s.set_types([0, 1])
            self.assertIn("types", str(cm.exception))
            with self.assertRaises(ValueError):
                s.set_types([0, 1, 0, 1 << 31])
            self.assertEqual(_vec(s.types), [0, 1, 0, 1])
            s.set_frozen_type(1, False)
            self.assertFalse(any(s.is_frozen(k) for k in range(4)))


class TestExternalAndCallback(_GranCase):
    def test_external_force_and_torque(self):
        # A held force and torque on a free sphere: v = F t / m and w = T t / I, exact for
        # constant forces in velocity Verlet (1e-14: rounding of 200 kicks); the other
        # sphere gets none. Cleared, nothing acts: velocities stay bitwise the same.
        F, T, n, dt = [0.3, -0.2, 0.1], [0.0, 0.05, 0.0], 200, 1e-3
        with _free(2) as s:
            s.set_external(F + [0.0] * 3, T + [0.0] * 3)
            s.step(n)
            v, w = _vec(s.velocities), _vec(s.omegas)
            for k in range(3):
                self.assertAlmostEqual(v[k], F[k] * n * dt / M, delta=1e-14)
                self.assertAlmostEqual(w[k], T[k] * n * dt / I, delta=1e-14)
            self.assertEqual(v[3:] + w[3:], [0.0] * 6)
            s.clear_external()
            s.step(50)
            self.assertEqual(_vec(s.velocities), v)
            with self.assertRaises(ValueError) as cm:
                s.set_external([1.0, 2.0, 3.0])
            self.assertIn("f", str(cm.exception))
            self.assertGranError(lambda: s.set_external(None, [float("nan")] + [0.0] * 5),
                                 INVALID, "torque")
            s.step(1)  # the failures held nothing
            self.assertEqual(_vec(s.velocities), v)

    def test_callback_once_per_step_and_add_forces(self):
        # Called after the setup evaluation and once per step; a force it adds acts as a
        # held one, v = F t / m (1e-14, as above).
        calls, F, dt = [], 0.4, 1e-3

        def push(system):
            calls.append(system.count)
            system.add_forces([F, 0, 0], torque=[0, 0, F])

        with _free() as s:
            s.set_post_force_callback(push)
            s.step(10)
            self.assertEqual(len(calls), 11)
            s.step(5)  # no change of state: no setup evaluation
            self.assertEqual(len(calls), 16)
            self.assertAlmostEqual(_vec(s.velocities)[0], F * 15 * dt / M, delta=1e-14)
            self.assertAlmostEqual(_vec(s.omegas)[2], F * 15 * dt / I, delta=1e-14)
            self.assertAlmostEqual(_vec(s.forces)[0], F, delta=1e-15)
            s.set_post_force_callback(None)
            s.step(3)
            self.assertEqual(len(calls), 16)

    def test_callback_stops_step(self):
        calls = []

        def third_stops(system):
            calls.append(1)
            return len(calls) == 3

        with _free() as s:
            s.set_post_force_callback(third_stops)
            self.assertGranError(lambda: s.step(10), gran.Status.ERR_CALLBACK, "callback")
            self.assertEqual(s.current_step, 2)  # setup, step 1, step 2 (completed)

    def test_callback_exception_is_reraised(self):
        class Boom(Exception):
            pass
        err, calls = Boom("from the callback"), []

        def fourth_raises(system):
            calls.append(1)
            if len(calls) == 4:
                raise err

        with _free() as s:
            s.set_post_force_callback(fourth_raises)
            with self.assertRaises(Boom) as cm:
                s.step(10)
            self.assertIs(cm.exception, err)
            self.assertEqual(s.current_step, 3)
            s.set_post_force_callback(None)
            s.step(2)
            self.assertEqual(s.current_step, 5)

    def test_callback_may_not_change_the_system(self):
        with _free() as s:
            s.set_post_force_callback(lambda system: system.set_timestep(1e-4))
            self.assertGranError(lambda: s.step(5), STATE, "callback")
            self.assertEqual(s.current_step, 0)  # refused in the setup evaluation
            s.set_post_force_callback(lambda system: system.close())
            with self.assertRaises(gran.GranError) as cm:
                s.step(5)
            self.assertIn("close", str(cm.exception))
            self.assertFalse(s.closed)
            s.set_post_force_callback(lambda system: system.add_forces([1.0, 2.0]))
            with self.assertRaises(ValueError):
                s.step(1)
            self.assertGranError(lambda: s.add_forces([1.0, 0, 0]), STATE, "callback")
            with self.assertRaises(TypeError):
                s.set_post_force_callback(42)

    def test_callback_lifetime(self):
        # Only the System refers to the callable and its C thunk: both must survive a
        # collection. And the thunk must not keep the System alive.
        counter = [0]

        def install(system):
            def count(_):
                counter[0] += 1
            system.set_post_force_callback(count)

        with _free() as s:
            install(s)
            gc.collect()
            s.step(3)
            self.assertEqual(counter[0], 4)
        s = _free()
        install(s)
        ref = weakref.ref(s)
        del s
        self.assertIsNone(ref())


class TestContactsEnergyStress(_GranCase):
    def test_contacts_sum_to_forces(self):
        # Each record's force is its four parts' sum, and the records summed per particle
        # (j a particle gets -force) plus gravity give the particle forces and torques, to
        # the rounding of the order of summation (1e-12 of the largest force).
        g = 10.0
        with _pile(g) as s:
            cs = s.contacts
            pairs = [c for c in cs if c.kind == gran.ContactKind.PARTICLE]
            self.assertGreater(len(pairs), 20)
            self.assertEqual(len(pairs), s.contact_count)
            self.assertEqual(cs[:len(pairs)], pairs)  # pairs first
            self.assertEqual([(c.kind, c.i, c.j) for c in cs],
                             sorted((c.kind, c.i, c.j) for c in cs))
            ids, m = _vec(s.ids), _vec(s.masses)
            at = {int(i): k for k, i in enumerate(ids)}
            f, t = [[0.0, 0.0, -g * mk] for mk in m], [[0.0] * 3 for _ in m]
            scale = max(abs(c) for c in _vec(s.forces))
            for c in cs:
                self.assertGreater(c.overlap, 0.0)
                self.assertAlmostEqual(math.hypot(*c.normal), 1.0, delta=1e-12)
                for a in range(3):
                    parts = (c.normal_elastic[a] + c.normal_damping[a]
                             + c.tangential_elastic[a] + c.tangential_damping[a])
                    self.assertAlmostEqual(c.force[a], parts, delta=1e-12 * scale)
                    f[at[c.i]][a] += c.force[a]
                    t[at[c.i]][a] += c.torque_i[a]
                    if c.kind == gran.ContactKind.PARTICLE:
                        self.assertLess(c.i, c.j)
                        f[at[c.j]][a] -= c.force[a]
                        t[at[c.j]][a] += c.torque_j[a]
                    else:
                        self.assertEqual(c.torque_j[a], 0.0)
            for got, want in ((_rows(s.forces), f), (_rows(s.torques), t)):
                for k in range(len(m)):
                    for a in range(3):
                        self.assertAlmostEqual(got[k][a], want[k][a], delta=1e-12 * scale)

    def test_energy_budget_balance(self):
        # The budget closes to rounding but for gravity's closed form, which differs from
        # the kicks by (dt^2/8) sum g.(F_end - F_start); F_start is the weight (the
        # inserted spheres start apart). That prediction must hold to 1e-10 of the terms
        # (measured 1.5e-13), and the whole error is below 1e-8 of them.
        g, dt = 10.0, 1e-4
        with _pile(g, dt) as s:
            e = s.energy_budget
            ke = s.energy
            self.assertAlmostEqual(e.kinetic_translational, ke.translational, delta=1e-12)
            self.assertAlmostEqual(e.kinetic_rotational, ke.rotational, delta=1e-12)
            weight = -g * sum(_vec(s.masses))
            predicted = dt ** 2 / 8 * -g * (sum(_vec(s.forces)[2::3]) - weight)
            scale = max(abs(v) for v in e)
            self.assertLess(abs(e.balance_error - predicted), 1e-10 * scale)
            self.assertLess(abs(e.balance_error), 1e-8 * scale)
            self.assertGreater(e.dissipated_normal, 0.0)
            self.assertLess(e.gravitational, 0.0)
            self.assertEqual((e.work_walls, e.work_external, e.injected, e.initial),
                             (0.0, 0.0, 0.0, 0.0))

    def test_sliding_sphere_loses_two_sevenths(self):
        # A sphere set sliding at v0 without spin on a rough floor ends rolling at 5/7 v0
        # (angular momentum about the contact line is conserved), having lost 2/7 of its
        # kinetic energy; the budget books all of it as dissipation (1e-9: measured 2e-13).
        v0 = 1.0
        with _floor(xmu=0.3) as s:
            s.step(2000)
            s.track_contacts()
            s.set_velocities([v0, 0, 0])
            s.step(20000)
            v, w = _vec(s.velocities), _vec(s.omegas)
            self.assertAlmostEqual(v[0], 5 * v0 / 7, delta=1e-9)
            self.assertAlmostEqual(v[0] - R * w[1], 0.0, delta=1e-9)  # rolling
            e = s.energy_budget
            lost = (e.dissipated_normal + e.dissipated_tangential + e.dissipated_sliding
                    + e.dissipated_numerical)
            ke0 = 0.5 * M * v0 ** 2
            self.assertAlmostEqual(lost / (2 / 7 * ke0), 1.0, delta=1e-9)
            self.assertLess(abs(e.balance_error), 1e-10 * ke0)

    def test_stress_of_a_pressed_pair(self):
        # Two spheres at rest d apart, pressed with F = kn (2R - d): only the contact
        # virial is left, P_xx = d F / V (compression positive), the rest zero; 1e-12:
        # rounding (the kinetic part is ~1e-32).
        kn, d = 1e4, 0.99
        with _pressed_pair(kn=kn, d=d) as s:
            s.track_contacts()
            s.step(1)
            p = _vec(s.stress)
            self.assertEqual(len(p), 6)
            self.assertAlmostEqual(p[0] / (d * kn * (2 * R - d) / 64.0), 1.0, delta=1e-12)
            for k in range(1, 6):
                self.assertAlmostEqual(p[k], 0.0, delta=1e-12)

    def test_pair_contact_history(self):
        # Shear s set on a pressed pair at rest: the next step's spring force on i is
        # -kt s', s' = s (1 - 7 kt dt^2 / (2 m)), the update of one step in which both
        # spheres (each as in test_set_wall_contact_history) respond; 1e-6 as there.
        kn, dt, s0 = 1e4, 1e-4, 1e-4
        kt = 2.0 / 7.0 * kn
        with _pressed_pair(kn=kn) as s:
            self.assertEqual(_vec(s.contact_history(0, 1)), [0.0] * 3)
            s.set_contact_history(0, 1, [0.0, s0, 0.0])
            self.assertEqual(_vec(s.contact_history(0, 1)), [0.0, s0, 0.0])
            s.track_contacts()
            s.step(1)
            updated = s0 * (1 - 7 * kt * dt ** 2 / (2 * M))
            (c,) = s.contacts
            self.assertAlmostEqual(c.tangential_elastic[1] / (-kt * updated), 1.0, delta=1e-6)
            h01, h10 = _vec(s.contact_history(0, 1)), _vec(s.contact_history(1, 0))
            self.assertEqual(list(c.shear), h01)
            self.assertEqual(h10, [-x for x in h01])
            self.assertAlmostEqual(h01[1] / updated, 1.0, delta=1e-6)

    def test_bad_contact_calls(self):
        with _pressed_pair() as s:
            for call in (lambda: s.contacts, lambda: s.energy_budget, lambda: s.stress):
                self.assertGranError(call, STATE, "tracking")
            s.track_contacts()
            self.assertGranError(lambda: s.contacts, STATE, "gran_step")
            self.assertGranError(lambda: s.track_contacts(2), INVALID, "on")
            self.assertGranError(lambda: s.set_contact_history(0, 0, [0, 0, 0]), INVALID, "i = j")
            self.assertGranError(lambda: s.set_contact_history(0, 9, [0, 0, 0]), RANGE, "9")
            self.assertGranError(lambda: s.set_contact_history(0, 1, [float("nan"), 0, 0]),
                                 INVALID, "shear")
            with self.assertRaises(ValueError):
                s.set_contact_history(0, 1, [0.0, 0.0])
            self.assertEqual(_vec(s.contact_history(0, 1)), [0.0] * 3)
        with _pressed_pair("gran/hooke") as s:
            self.assertGranError(lambda: s.set_contact_history(0, 1, [0, 1e-4, 0]), STATE,
                                 "history")


FORMAT, IO = gran.Status.ERR_FORMAT, gran.Status.ERR_IO


class TestCheckpoints(_GranCase):
    """The reference is the run never saved: a loaded system must continue bitwise as it
    (tests/test_checkpoint.c checks every part of the state; here, the binding's four
    calls and their errors)."""

    @staticmethod
    def _state(s):
        return [_vec(a) for a in (s.positions, s.velocities, s.omegas, s.forces,
                                  s.torques)] + [s.current_step, s.time, s.contacts]

    def test_file_and_bytes_continue_bitwise(self):
        d = tempfile.mkdtemp()
        try:
            path = os.path.join(d, "pile.gran")
            with _pile() as plain, _pile() as saved:
                self.assertGreater(plain.contact_count, 0)  # history is saved and used
                saved.save(path)
                data = saved.save_bytes()
                self.assertEqual(data[:8], b"GRANSAVE")
                with open(path, "rb") as f:
                    self.assertEqual(f.read(), data)
                self.assertEqual(os.listdir(d), ["pile.gran"])  # no temporary left
                with gran.System.load(path) as a, \
                        gran.System.load_bytes(bytearray(data)) as b:
                    self.assertIsInstance(a, gran.System)
                    for s in (plain, a, b):
                        s.step(500)
                    self.assertEqual(self._state(a), self._state(plain))
                    self.assertEqual(self._state(b), self._state(plain))
                    self.assertEqual(a.save_bytes(), plain.save_bytes())
        finally:
            shutil.rmtree(d)

    def test_callback_is_not_saved(self):
        calls = [0]

        def count(_):
            calls[0] += 1
        with _free() as s:
            s.set_post_force_callback(count)
            s.set_progress_callback(count)
            s.step(2)
            self.assertEqual(calls[0], 5)  # the setup evaluation and two steps, two reports
            with gran.System.load_bytes(s.save_bytes()) as t:
                t.step(2)
            self.assertEqual(calls[0], 5)

    def test_bad_checkpoints(self):
        # A failed load raises with the message of the empty system it made (then freed).
        with _free() as s:
            data = s.save_bytes()
        for bad, needle in ((b"", "not a libgran checkpoint"),
                            (b"hello, world\n", "not a libgran checkpoint"),
                            (data[:-1], "truncated"), (data + b"\0", "appended"),
                            (data[:40] + bytes([data[40] ^ 1]) + data[41:], "checksum")):
            self.assertGranError(lambda: gran.System.load_bytes(bad), FORMAT, needle)
        d = tempfile.mkdtemp()
        try:
            missing = os.path.join(d, "missing.gran")
            self.assertGranError(lambda: gran.System.load(missing), IO, missing)
            with _free() as s:
                nowhere = os.path.join(d, "no", "such", "dir.gran")
                self.assertGranError(lambda: s.save(nowhere), IO, nowhere)
            self.assertEqual(os.listdir(d), [])
        finally:
            shutil.rmtree(d)
        for call in (lambda: gran.System.load(3), lambda: gran.System.load_bytes("GRANSAVE"),
                     lambda: gran.System.load_bytes(None)):
            with self.assertRaises(TypeError):
                call()
        with self.assertRaises(ValueError):
            gran.System.load("a\0b")

    def test_no_save_from_callback(self):
        seen = []

        def try_saving(system):
            for call in (system.save_bytes, lambda: system.save(os.devnull)):
                try:
                    call()
                except gran.GranError as exc:
                    seen.append((exc.status, "callback" in exc.library_message))
        with _free() as s:
            s.set_post_force_callback(try_saving)
            s.step(1)
        self.assertEqual(seen, [(STATE, True)] * 4)  # setup evaluation and step, two calls
        s = _free()
        s.close()
        with self.assertRaises(gran.ClosedSystemError):
            s.save_bytes()


# Three spheres of a LAMMPS data file, their lines out of id order (ids 7, 3, 5), with
# velocities. Line 11 is the first atom.
DATA = """LAMMPS data file: three spheres

3 atoms
2 atom types
0 4 xlo xhi
0 4 ylo yhi
0 6 zlo zhi

Atoms # sphere

7 2 1.0 1.5 1 1 1
3 1 0.8 2.0 3 1 1
5 1 1.0 1.0 1 3 2

Velocities

3 0.1 0 0 0 0 0
5 0 0.2 0 0 0 0
7 0 0 -0.3 0 0 0.5
"""


class TestInputOutput(_GranCase):
    """The file formats are checked against LAMMPS in tests/test_io.c; here, the binding's
    calls: what they read and write, parsed back independently, and their errors."""

    def setUp(self):
        self.dir = tempfile.mkdtemp()
        self.addCleanup(shutil.rmtree, self.dir)

    def _file(self, name, text):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def _read(self):
        """A System read from DATA, then a fourth sphere added that has no LAMMPS id."""
        s = gran.System()
        self.assertEqual(s.read_lammps_data(Path(self._file("three.data", DATA))), 3)
        s.add_particles([[3, 3, 4]], R, RHO)
        s.set_timestep(1e-3)
        s.set_pair_style("gran/hooke", 1e4, 10.0, 0.5)
        return s

    def test_read_lammps_data(self):
        # Added in ascending LAMMPS id order (3, 5, 7), each a sphere of radius d/2 and
        # mass density pi/6 d^3 (1e-15: the order of LAMMPS's product may round the last
        # bit differently from this one), positions and velocities as written.
        with self._read() as s:
            self.assertEqual(s.count, 4)
            self.assertEqual(_vec(s.lammps_ids), [3, 5, 7, -1])
            self.assertEqual(_vec(s.types), [1, 1, 2, 0])
            self.assertEqual([s.find_lammps_id(k) for k in (3, 5, 7)], [0, 1, 2])
            self.assertEqual(_rows(s.positions)[:3], [[3, 1, 1], [1, 3, 2], [1, 1, 1]])
            self.assertEqual(_vec(s.radii), [0.4, 0.5, 0.5, R])
            for got, (d, rho) in zip(_vec(s.masses), ((0.8, 2.0), (1.0, 1.0), (1.0, 1.5))):
                self.assertAlmostEqual(got / (rho * math.pi / 6 * d ** 3), 1.0, delta=1e-15)
            self.assertEqual(_rows(s.velocities)[:3], [[0.1, 0, 0], [0, 0.2, 0], [0, 0, -0.3]])
            self.assertEqual(_rows(s.omegas)[:3], [[0, 0, 0], [0, 0, 0], [0, 0, 0.5]])
            for missing in (4, -1):  # not held, and the id of a sphere that has none
                self.assertGranError(lambda: s.find_lammps_id(missing), RANGE, "lammps_id")
            # a second read of the same ids is refused and adds nothing
            again = os.path.join(self.dir, "three.data")
            self.assertGranError(lambda: s.read_lammps_data(again), STATE,
                                 "LAMMPS id 3 is already held")
            self.assertEqual(s.count, 4)

    def test_bad_data_files(self):
        # Malformed content: ERR_FORMAT naming the file, the line and the field (as in
        # docs/io.md: "'run.data', line 212: diameter = 0 ..."); nothing is added.
        lines = DATA.split("\n")
        for k, bad, needle in ((12, "3 1 0.8 x 3 1 1", "density"),
                               (13, "5 1 0 1.0 1 3 2", "diameter")):
            path = self._file("bad%d.data" % k, "\n".join(lines[:k - 1] + [bad] + lines[k:]))
            with gran.System() as s:
                self.assertGranError(lambda: s.read_lammps_data(path.encode()), FORMAT,
                                     "'%s', line %d: %s" % (path, k, needle))
                self.assertEqual(s.count, 0)
        with gran.System() as s:
            missing = os.path.join(self.dir, "missing.data")
            self.assertGranError(lambda: s.read_lammps_data(missing), IO, missing)
            for call, error in ((lambda: s.read_lammps_data(3), TypeError),
                                (lambda: s.read_lammps_data("a\0b"), ValueError),
                                (lambda: s.find_lammps_id(1.0), TypeError)):
                with self.assertRaises(error):
                    call()
        with self.assertRaises(gran.ClosedSystemError):
            s.read_lammps_data(missing)

    def test_lammps_dump(self):
        # One frame per call, its numbers the getters' to the bit (%.17g reads back
        # exactly); ids are the LAMMPS ids, and libgran id + 1 (4) for the added sphere.
        # Gravity makes the forces nonzero. Appending adds a frame, the first unchanged.
        path = os.path.join(self.dir, "run.dump")
        with self._read() as s:
            s.set_gravity([0, 0, -1])
            s.step(2)
            s.write_lammps_dump(Path(path))
            with open(path) as f:
                first = f.read().splitlines()
            self.assertEqual(first[:9], ["ITEM: TIMESTEP", "2", "ITEM: NUMBER OF ATOMS", "4",
                                         "ITEM: BOX BOUNDS ff ff ff", "0 4", "0 4", "0 6",
                                         "ITEM: ATOMS id type radius x y z vx vy vz "
                                         "omegax omegay omegaz fx fy fz"])
            self.assertEqual(len(first), 13)
            want = zip([3, 5, 7, 4], _vec(s.types), _vec(s.radii), _rows(s.positions),
                       _rows(s.velocities), _rows(s.omegas), _rows(s.forces))
            for line, (lid, typ, rad, x, v, w, f) in zip(first[9:], want):
                fields = line.split()
                self.assertEqual([int(c) for c in fields[:2]], [lid, typ])
                self.assertEqual([float(c) for c in fields[2:]], [rad] + x + v + w + f)
                self.assertLess(f[2], 0.0)
            s.step(1)
            s.write_lammps_dump(os.fsencode(path), append=True)
            with open(path) as f:
                both = f.read().splitlines()
            self.assertEqual(both[:13], first)
            self.assertEqual(both[13:15], ["ITEM: TIMESTEP", "3"])
            self.assertEqual(len(both), 26)
            self.assertGranError(lambda: s.write_lammps_dump(path, append=2), INVALID, "append")
            nowhere = os.path.join(self.dir, "no", "run.dump")
            self.assertGranError(lambda: s.write_lammps_dump(nowhere), IO, nowhere)
            self.assertEqual(sorted(os.listdir(self.dir)), ["run.dump", "three.data"])
        with gran.System() as s:
            self.assertGranError(lambda: s.write_lammps_dump(path), STATE, "box")

    @staticmethod
    def _vtk_arrays(path):
        """The Piece of a .vtp file and its DataArrays by name, as (type, components,
        values)."""
        root = ET.parse(path).getroot()
        assert (root.tag, root.get("type")) == ("VTKFile", "PolyData"), root.attrib
        piece = root.find("PolyData/Piece")
        arrays = {}
        for a in piece.iter("DataArray"):
            number = int if a.get("type").startswith("Int") else float
            arrays[a.get("Name")] = (a.get("type"), int(a.get("NumberOfComponents")),
                                     [number(c) for c in a.text.split()])
        return piece, arrays

    def test_vtk(self):
        # Point data in id order, the getters' numbers to the bit.
        path = os.path.join(self.dir, "run.vtp")
        with self._read() as s:
            s.step(2)
            s.write_vtk(Path(path))
            piece, arrays = self._vtk_arrays(path)
            self.assertEqual((piece.get("NumberOfPoints"), piece.get("NumberOfVerts")),
                             ("4", "4"))
            self.assertEqual(arrays["Points"], ("Float64", 3, _vec(s.positions)))
            self.assertEqual(arrays["id"], ("Int64", 1, [0, 1, 2, 3]))
            self.assertEqual(arrays["type"], ("Int32", 1, [1, 1, 2, 0]))
            self.assertEqual(arrays["radius"], ("Float64", 1, _vec(s.radii)))
            for name, got in (("velocity", s.velocities), ("angular_velocity", s.omegas),
                              ("force", s.forces)):
                self.assertEqual(arrays[name], ("Float64", 3, _vec(got)), name)
            nowhere = os.path.join(self.dir, "no", "run.vtp")
            self.assertGranError(lambda: s.write_vtk(nowhere), IO, nowhere)

    def test_vtk_walls(self):
        # A floor clipped to the box is the box's bottom face: one quad, wall id 0.
        path = os.path.join(self.dir, "walls.vtp")
        lo, hi = [0, 0, 0], [4, 4, 6]
        with self._read() as s:
            s.add_wall_plane(2, 0.0, 1)
            s.write_vtk_walls(path, lo, hi)
            piece, arrays = self._vtk_arrays(path)
            self.assertEqual((piece.get("NumberOfPoints"), piece.get("NumberOfPolys")),
                             ("4", "1"))
            self.assertEqual(arrays["wall"], ("Int32", 1, [0]))
            points = arrays["Points"][2]
            self.assertEqual(sorted(points[k:k + 3] for k in range(0, 12, 3)),
                             [[0, 0, 0], [0, 4, 0], [4, 0, 0], [4, 4, 0]])
            self.assertEqual(arrays["offsets"][2], [4])
            self.assertGranError(lambda: s.write_vtk_walls(path, lo, [4, 0, 6]), INVALID,
                                 "hi[1]")
            self.assertGranError(lambda: s.write_vtk_walls(path, [0, 0, float("nan")], hi),
                                 INVALID, "lo[2]")
            with self.assertRaises(ValueError):
                s.write_vtk_walls(path, lo, [4, 4])
            with self.assertRaises(TypeError):
                s.write_vtk_walls(None, lo, hi)


class TestProgress(_GranCase):
    @staticmethod
    def _pair():
        """Two spheres 0.002 apart closing at 2: in contact from step 6 (dt = tc / 80)."""
        s = gran.System()
        s.set_box([-5, -5, -5], [5, 5, 5])
        s.set_timestep(2e-4)
        s.set_pair_style("gran/hooke", 1e4, 20.0, 0.0)
        s.add_particles([[-0.501, 0, 0], [0.501, 0, 0]], R, RHO, v=[1, 0, 0, -1, 0, 0])
        return s

    def test_reports(self):
        # Reported after steps 10, 20, 30 and the call's last (35), then 40 and 42 (the
        # next call's last); each report agrees with the getters at that moment, and the
        # run is bitwise the one without a callback.
        reports = []
        with self._pair() as s, self._pair() as plain:
            def record(p):
                self.assertIsInstance(p, gran.Progress)
                reports.append((p.step, p.call_step, p.call_steps))
                self.assertEqual((p.step, p.time, p.kinetic, p.contacts),
                                 (s.current_step, s.time, sum(s.energy), s.contact_count))
                self.assertGreaterEqual(p.particle_steps_per_second, 0.0)
            s.set_progress_callback(record, 10)
            gc.collect()  # only the System refers to the thunk
            s.step(35)
            s.step(7)
            plain.step(42)
            self.assertEqual(reports, [(10, 10, 35), (20, 20, 35), (30, 30, 35), (35, 35, 35),
                                       (40, 5, 7), (42, 7, 7)])
            self.assertEqual(s.contact_count, 1)
            for name in ("positions", "velocities", "omegas", "forces"):
                self.assertEqual(_vec(getattr(s, name)), _vec(getattr(plain, name)), name)
            s.set_progress_callback(None)
            s.step(10)
            self.assertEqual(len(reports), 6)
        s = self._pair()
        s.set_progress_callback(lambda p: None)
        ref = weakref.ref(s)
        del s
        self.assertIsNone(ref())  # the thunk does not keep the System alive

    def test_stop_and_exception(self):
        # A true return stops step() after the step reported, with ERR_CALLBACK; an
        # exception stops it likewise and is raised from step(), as is a refused change.
        class Boom(Exception):
            pass
        err = Boom("from the progress callback")

        def raise_it(_):
            raise err
        with self._pair() as s:
            s.set_progress_callback(lambda p: p.call_step == 6, 3)
            self.assertGranError(lambda: s.step(100), gran.Status.ERR_CALLBACK,
                                 "progress callback")
            self.assertEqual(s.current_step, 6)
            s.set_progress_callback(raise_it, 4)
            with self.assertRaises(Boom) as cm:
                s.step(100)
            self.assertIs(cm.exception, err)
            self.assertEqual(s.current_step, 8)
            s.set_progress_callback(lambda p: s.set_timestep(1e-4), 5)
            self.assertGranError(lambda: s.step(100), STATE, "callback")
            self.assertEqual(s.current_step, 10)
            s.set_progress_callback(lambda p: s.close())
            with self.assertRaises(gran.GranError) as cm:
                s.step(1)
            self.assertIn("close", str(cm.exception))
            self.assertFalse(s.closed)

    def test_no_forces_after_a_step(self):
        # gran_add_forces belongs to the post-force callback: added after a complete step,
        # forces would act in the next step's first half kick, and gran.h says of the
        # progress callback that "calls that change the system return GRAN_ERR_STATE".
        with self._pair() as s, self._pair() as plain:
            s.set_progress_callback(lambda p: s.add_forces([[1, 0, 0]] * 2), 2)
            self.assertGranError(lambda: s.step(5), STATE, "callback")
            self.assertEqual(s.current_step, 2)
            plain.step(2)
            self.assertEqual(_vec(s.forces), _vec(plain.forces))

    def test_bad_arguments(self):
        with self._pair() as s:
            self.assertGranError(lambda: s.set_progress_callback(print, 0), INVALID, "every")
            for call in (lambda: s.set_progress_callback(42),
                         lambda: s.set_progress_callback(print, 2.0)):
                with self.assertRaises(TypeError):
                    call()
            s.step(3)  # the failures installed nothing
            self.assertEqual(s.current_step, 3)


if __name__ == "__main__":
    unittest.main()
