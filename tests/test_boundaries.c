/* Boundaries: a contact across a periodic boundary must be the same contact as in the
 * interior; on non-periodic axes particles may leave the starting box and keep their
 * dynamics; constant gravity is integrated exactly by velocity Verlet. */
#include "support.h"

/* ---- small vector helpers ------------------------------------------------------------ */

static double dist3(const double *a, const double *b) {
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return norm3(d);
}

static void normalize3(double *a) {
    const double len = norm3(a);
    for (int k = 0; k < 3; ++k) a[k] /= len;
}

/* |a - b| <= rel * |b| for 3-vectors, with a message naming the quantity; returns the
 * relative difference. */
static double assert_vec_close(const double *a, const double *b, double rel,
                               const char *what, int step) {
    const double err = dist3(a, b), scale = norm3(b);
    if (!(err <= rel * scale))
        fail_msg("step %d: %s differs: (%.17g %.17g %.17g) vs (%.17g %.17g %.17g), "
                 "relative %.3g > %.3g",
                 step, what, a[0], a[1], a[2], b[0], b[1], b[2], err / scale, rel);
    return err / scale;
}

/* The two spheres used throughout: unequal, so that meff is neither mass. */
static const double radius[2] = {0.5, 0.3};
static const double density[2] = {1.0, 2.5};

static double pair_meff(void) {
    double m[2];
    for (int i = 0; i < 2; ++i) m[i] = density[i] * 4.0 / 3.0 * M_PI * pow(radius[i], 3);
    return m[0] * m[1] / (m[0] + m[1]);
}

static double hooke_omega(double kn, double gamma_n, double meff) {
    return sqrt(kn / meff - 0.25 * gamma_n * gamma_n);
}

/* ---- a contact across a periodic boundary --------------------------------------------- */

enum { CROSS_STEPS = 40 };

static const double box_lo[3] = {0, 0, 0}, box_hi[3] = {10, 10, 10};
static const double box_len = 10.0;

/* Component k of a vector given for axis 0, cyclically permuted for another axis: every
 * axis then sees the same configuration, rotated. */
static double along(const double base[3], int axis, int k) { return base[(k - axis + 3) % 3]; }

/* A pair in mid-contact, sphere 0 at p0, sphere 1 along n, drifting along +axis so that
 * sphere 0 crosses a boundary when p0 sits just below it. Relative motion has normal,
 * sliding and spinning parts: the contact sticks for about 20 steps, then slides. Rebuilds
 * (every two steps or so) carry the history over the crossing. The two copies differ only
 * by round-off in coordinates of size 10, about 2e-15, so the overlap is kept large (0.02
 * to 0.04, with a soft kn) for that to stay near 1e-13 of the force. */
static gran_system *drifting_pair(gran_model model, int axis, const double p0[3],
                                  const double n[3], double dt) {
    static const int periodic[3] = {1, 1, 1};
    gran_system *sys = make_system(box_lo, box_hi, periodic, dt, model, 500.0, 10.0, 0.5, 1);
    assert_ok(gran_set_skin(sys, 0.01), sys); /* rebuilds every few steps */
    const double overlap = 0.02, drift = 2.0;
    const double slide[3] = {1.2, -3.2, 2.0}, w0[3] = {3.0, -2.0, 5.0}, w1[3] = {-4.0, 1.0, 2.0};
    double x[6], v[6], w[6];
    for (int k = 0; k < 3; ++k) {
        x[k] = p0[k];
        x[3 + k] = p0[k] + (radius[0] + radius[1] - overlap) * n[k];
        v[k] = (k == axis ? drift : 0.0) + 0.6 * n[k] + along(slide, axis, k);
        v[3 + k] = (k == axis ? drift : 0.0) - 0.4 * n[k];
        w[k] = along(w0, axis, k);
        w[3 + k] = along(w1, axis, k);
    }
    assert_ok(gran_add_particles(sys, 2, x, v, w, radius, density, NULL), sys);
    return sys;
}

/* Minimum-image vector from sphere 0 to sphere 1. */
static void separation(const double *x, double d[3]) {
    for (int k = 0; k < 3; ++k) {
        d[k] = x[3 + k] - x[k];
        d[k] -= box_len * floor(d[k] / box_len + 0.5);
    }
}

static void check_across_boundary(gran_model model, int axis) {
    /* the line of centers leans mostly along the axis under test */
    const double n0[3] = {1.0, 0.3, -0.2};
    double n[3];
    for (int k = 0; k < 3; ++k) n[k] = along(n0, axis, k);
    normalize3(n);
    const double dt = M_PI / hooke_omega(500.0, 10.0, pair_meff()) / 100.0;
    const double inside[3] = {4.5, 4.6, 4.4};
    double across[3];
    memcpy(across, inside, sizeof across);
    across[axis] = box_lo[axis] - 0.02; /* given unwrapped: it starts at hi - 0.02 */
    gran_system *in = drifting_pair(model, axis, inside, n, dt);
    gran_system *pb = drifting_pair(model, axis, across, n, dt);
    double shift[3];
    for (int k = 0; k < 3; ++k) shift[k] = across[k] - inside[k];

    int32_t image[6];
    double x_pb[6];
    assert_ok(gran_get_images(pb, image, 2), pb);
    assert_ok(gran_get_positions(pb, x_pb, 2), pb);
    assert_int_equal(image[axis], -1);
    assert_true(x_pb[axis] >= box_hi[axis] - 0.0201 && x_pb[axis] < box_hi[axis]);

    double worst = 0.0; /* largest relative force or torque difference */
    double tangential_share = 0.0; /* |Ft| / |F| */
    for (int step = 1; step <= CROSS_STEPS; ++step) {
        assert_ok(gran_step(in, 1), in);
        assert_ok(gran_step(pb, 1), pb);
        assert_int_equal(gran_contact_count(in), 1);
        assert_int_equal(gran_contact_count(pb), 1);
        snapshot a = take_snapshot(in), b = take_snapshot(pb);
        for (int i = 0; i < 2; ++i) {
            const double *f = &b.f[3 * i], *t = &b.t[3 * i];
            worst = fmax(worst, assert_vec_close(f, &a.f[3 * i], 1e-12, "force", step));
            worst = fmax(worst, assert_vec_close(t, &a.t[3 * i], 1e-12, "torque", step));
            /* |T| = R |Ft|: the tangential force is a sizeable part of the contact */
            tangential_share = norm3(t) / (radius[i] * norm3(f));
            assert_true(tangential_share > 0.1);
            assert_vec_close(&b.v[3 * i], &a.v[3 * i], 1e-12, "velocity", step);
            assert_vec_close(&b.omega[3 * i], &a.omega[3 * i], 1e-12, "omega", step);
            /* wrapped into the box, and unwrapping gives the interior pair, shifted */
            for (int k = 0; k < 3; ++k) {
                const double x = b.x[3 * i + k];
                assert_true(x >= box_lo[k] && x < box_hi[k]);
                const double unwrapped = x + b.image[3 * i + k] * box_len;
                assert_true(fabs(unwrapped - (a.x[3 * i + k] + shift[k])) <= 1e-12 * box_len);
            }
        }
        double da[3], db[3];
        separation(a.x, da);
        separation(b.x, db);
        assert_vec_close(db, da, 1e-12, "minimum-image separation", step);
        free_snapshot(&a);
        free_snapshot(&b);
    }
    /* the contact stuck at first and slides by now: |Ft| = xmu |Fn| */
    assert_true(fabs(tangential_share - 0.5 / sqrt(1.25)) <= 1e-9);
    /* sphere 0 has crossed from hi into [lo, ...), and is counted in image 0 */
    assert_ok(gran_get_images(pb, image, 2), pb);
    assert_ok(gran_get_positions(pb, x_pb, 2), pb);
    assert_int_equal(image[axis], 0);
    assert_true(x_pb[axis] >= box_lo[axis] && x_pb[axis] < box_lo[axis] + 0.1);
    for (int k = 0; k < 6; ++k)
        if (k != axis) assert_int_equal(image[k], 0);
    print_message("%-18s across %c: largest relative force/torque difference %.2g\n",
                  gran_model_name(model), "xyz"[axis], worst);
    gran_destroy(in);
    gran_destroy(pb);
}

static void test_contact_across_periodic_boundary(void **state) {
    (void)state;
    const gran_model models[2] = {GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY};
    for (int m = 0; m < 2; ++m)
        for (int axis = 0; axis < 3; ++axis) check_across_boundary(models[m], axis);
}

/* ---- leaving a non-periodic box -------------------------------------------------------- */

/* Three spheres fly far out of a non-periodic 10^3 box: A chases B along u, closing at
 * speed 1, so they meet about 200 box units out; C flies off the other way. In flight
 * every position is x0 + v t; the far collision must rebound with the analytic e. */
static void test_far_outside_nonperiodic_box(void **state) {
    (void)state;
    static const int walls[3] = {0, 0, 0};
    const double kn = 2.0e5, gamma_n = 50.0, speed = 50.0, closing = 1.0;
    const double fly_dt = 0.01;
    const int fly_steps = test_quick() ? 100 : 400;
    const double fly_time = fly_steps * fly_dt;
    gran_system *sys = make_system(box_lo, box_hi, walls, fly_dt, GRAN_HOOKE_HISTORY, kn,
                                   gamma_n, 0.5, 1);
    /* a skin of 2 lets each 0.5-long flight step pass */
    assert_ok(gran_set_skin(sys, 2.0), sys);
    double u[3] = {1.0, 0.5, 0.25};
    normalize3(u);
    const double gap = closing * fly_time + 0.002;
    double x0[9], v0[9];
    const double vc[3] = {-30.0, 20.0, 10.0}, xc[3] = {8.0, 8.0, 8.0};
    for (int k = 0; k < 3; ++k) {
        x0[k] = 2.0 + k;
        x0[3 + k] = x0[k] + (radius[0] + radius[1] + gap) * u[k];
        x0[6 + k] = xc[k];
        v0[k] = (speed + closing) * u[k];
        v0[3 + k] = speed * u[k];
        v0[6 + k] = vc[k];
    }
    const double rad3[3] = {radius[0], radius[1], 0.4};
    const double dens3[3] = {density[0], density[1], 1.0};
    assert_ok(gran_add_particles(sys, 3, x0, v0, NULL, rad3, dens3, NULL), sys);

    double x[9], v[9];
    for (int step = 1; step <= fly_steps; ++step) {
        assert_ok(gran_step(sys, 1), sys);
        assert_int_equal(gran_count(sys), 3);
        assert_int_equal(gran_contact_count(sys), 0);
        assert_ok(gran_get_positions(sys, x, 3), sys);
        const double t = step * fly_dt;
        for (int k = 0; k < 9; ++k)
            assert_true(fabs(x[k] - (x0[k] + v0[k] * t)) <= 1e-12 * fabs(x[k]));
    }
    assert_true(x[0] > 10.0 * box_hi[0] || test_quick()); /* far outside the box */
    assert_true(x[6] < -10.0 * box_hi[0] || test_quick());

    /* resolve the collision: dt = contact time / 100 */
    const double omega = hooke_omega(kn, gamma_n, pair_meff());
    const double dt = M_PI / omega / 100.0;
    assert_ok(gran_set_timestep(sys, dt), sys);
    assert_ok(gran_set_skin(sys, 0.1), sys);
    double n_in[3], vrel_in[3];
    for (int k = 0; k < 3; ++k) {
        n_in[k] = x[k] - x[3 + k];
        vrel_in[k] = v0[k] - v0[3 + k];
    }
    normalize3(n_in);
    int touched = 0, contact_steps = 0;
    for (int step = 0; step < 2000 && !(touched && gran_contact_count(sys) == 0); ++step) {
        assert_ok(gran_step(sys, 1), sys);
        touched |= gran_contact_count(sys) > 0;
        contact_steps += gran_contact_count(sys) > 0;
    }
    assert_true(touched && gran_contact_count(sys) == 0);
    assert_int_equal(gran_count(sys), 3);
    assert_ok(gran_get_positions(sys, x, 3), sys);
    assert_ok(gran_get_velocities(sys, v, 3), sys);
    double n_out[3], vrel_out[3];
    for (int k = 0; k < 3; ++k) {
        n_out[k] = x[k] - x[3 + k];
        vrel_out[k] = v[k] - v[3 + k];
    }
    normalize3(n_out);
    const double e = -dot3(vrel_out, n_out) / dot3(vrel_in, n_in);
    const double e_exact = exp(-gamma_n * M_PI / (2.0 * omega));
    print_message("far collision at x = %.1f: e %.6f (analytic %.6f), %d steps in contact "
                  "(analytic %.2f)\n",
                  x[0], e, e_exact, contact_steps, M_PI / omega / dt);
    assert_true(fabs(e - e_exact) <= 0.005 * e_exact);
    assert_true(abs(contact_steps - 100) <= 1);

    /* C flew on untouched through the change of timestep */
    const double t = gran_current_time(sys);
    for (int k = 6; k < 9; ++k) {
        assert_true(fabs(x[k] - (x0[k] + v0[k] * t)) <= 1e-12 * fabs(x[k]));
        assert_true(v[k] == v0[k]);
    }
    gran_destroy(sys);
}

/* ---- gravity ---------------------------------------------------------------------------- */

/* Velocity Verlet integrates a constant force exactly: x = x0 + v0 t + g t^2 / 2 and
 * v = v0 + g t, up to round-off. x is periodic (the particle wraps once), y and z are not
 * (it falls out of the starting box). */
static void test_free_fall(void **state) {
    (void)state;
    static const int periodic[3] = {1, 0, 0};
    const double dt = 1e-3;
    gran_system *sys =
        make_system(box_lo, box_hi, periodic, dt, GRAN_HOOKE_HISTORY, 2.0e5, 50.0, 0.5, 1);
    const double g[3] = {0.5, -9.81, 0.2};
    assert_ok(gran_set_gravity(sys, g), sys);
    const double x0[3] = {5.0, 5.0, 5.0}, v0[3] = {3.0, 2.0, -1.0};
    assert_ok(gran_add_particles(sys, 1, x0, v0, NULL, radius, density, NULL), sys);
    const int steps = 2000, every = test_quick() ? 500 : 1;
    for (int done = 0; done < steps; done += every) {
        assert_ok(gran_step(sys, every), sys);
        const double t = (done + every) * dt;
        double x[3], v[3];
        int32_t image[3];
        assert_ok(gran_get_positions(sys, x, 1), sys);
        assert_ok(gran_get_velocities(sys, v, 1), sys);
        assert_ok(gran_get_images(sys, image, 1), sys);
        for (int k = 0; k < 3; ++k) {
            const double exact = x0[k] + v0[k] * t + 0.5 * g[k] * t * t;
            const double unwrapped = x[k] + image[k] * box_len;
            assert_true(fabs(unwrapped - exact) <= 1e-12 * fmax(fabs(exact), box_len));
            /* relative to |v0| + |g| t: v_y passes through zero */
            const double vscale = fabs(v0[k]) + fabs(g[k]) * t;
            assert_true(fabs(v[k] - (v0[k] + g[k] * t)) <= 1e-12 * vscale);
        }
    }
    int32_t image[3];
    assert_ok(gran_get_images(sys, image, 1), sys);
    assert_int_equal(image[0], 1); /* x went 5 -> 12: wrapped once */
    gran_destroy(sys);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_contact_across_periodic_boundary),
        cmocka_unit_test(test_far_outside_nonperiodic_box),
        cmocka_unit_test(test_free_fall),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
