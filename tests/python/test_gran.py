"""Tests of the gran Python binding. Run from the repository root:

    python3 -m unittest discover -s tests/python -v      (or: python3 -m pytest tests/python)
"""

import array
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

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
        self.assertEqual(gran.library_version_number() // 10000, _lib.EXPECTED_MAJOR)
        # the library built from this tree reports the header's version
        with open(os.path.join(ROOT, "include", "gran.h")) as f:
            parts = dict(re.findall(r"#define GRAN_VERSION_(MAJOR|MINOR|PATCH) (\d+)", f.read()))
        self.assertEqual(gran.library_version(), "%s.%s.%s" % (
            parts["MAJOR"], parts["MINOR"], parts["PATCH"]))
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
                s.set_threads(64)
            self.assertEqual(cm.exception.status, gran.Status.ERR_RANGE)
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


if __name__ == "__main__":
    unittest.main()
