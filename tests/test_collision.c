/* Binary collisions against closed-form results of the contact law.
 *
 * Hookean normal contact is a damped harmonic oscillator in the overlap delta:
 *   meff delta'' = -kn delta - meff gamma_n delta',
 * so a contact that starts at delta = 0 with speed v lasts half a period, pi/omega with
 * omega = sqrt(kn/meff - gamma_n^2/4), and returns the speed scaled by
 * e = exp(-gamma_n pi / (2 omega)). Hertzian contact, F = k delta^(3/2), is undamped here;
 * its duration follows from energy conservation (see hertz_contact_time()).
 * Oblique frictional impacts are checked against Coulomb's law in impulse form and against
 * the angular momentum that the tangential impulse must put into each sphere. */
#include "support.h"

/* ---- small vector helpers ------------------------------------------------------------ */

/* ---- analytic results ---------------------------------------------------------------- */

static double reduced_mass(double m0, double m1) { return m0 * m1 / (m0 + m1); }

static double hooke_omega(double kn, double gamma_n, double meff) {
    return sqrt(kn / meff - 0.25 * gamma_n * gamma_n);
}

static double hooke_restitution(double kn, double gamma_n, double meff) {
    return exp(-gamma_n * M_PI / (2.0 * hooke_omega(kn, gamma_n, meff)));
}

static double hooke_contact_time(double kn, double gamma_n, double meff) {
    return M_PI / hooke_omega(kn, gamma_n, meff);
}

/* Undamped contact with F = k delta^(3/2) hit at speed v. Energy conservation,
 * meff v^2/2 = (2/5) k delta_max^(5/2), gives the maximum overlap, and
 *   t = 2 (delta_max / v) int_0^1 dx / sqrt(1 - x^(5/2))
 *     = 2 I (5 meff / (4 k))^(2/5) v^(-1/5),
 * with I = (2/5) B(2/5, 1/2) = (2/5) Gamma(2/5) Gamma(1/2) / Gamma(9/10) = 1.47164...
 * For GRAN_HERTZ_HISTORY k = kn sqrt(Reff), so t = 3.2180 (meff^2 / (kn^2 Reff v))^(1/5). */
static double hertz_contact_time(double k, double meff, double v) {
    const double integral = 0.4 * tgamma(0.4) * tgamma(0.5) / tgamma(0.9);
    return 2.0 * integral * pow(5.0 * meff / (4.0 * k), 0.4) * pow(v, -0.2);
}

/* The prefactor k of delta^(3/2) in the normal force of a Hertzian model. */
static double hertz_stiffness(gran_model model, double kn, const double radius[2]) {
    const double radsum = radius[0] + radius[1];
    if (model == GRAN_HERTZ_HISTORY) return kn * sqrt(radius[0] * radius[1] / radsum);
    return kn / sqrt(radsum); /* GRAN_HERTZIAN */
}

/* ---- one binary collision, stepped and measured ---------------------------------------- */

/* Sphere 0 starts at the origin moving (vn, vt, 0) with spin omega0; sphere 1 rests on the
 * +x axis, a few steps of travel away, so that the contact begins with zero overlap. */
typedef struct {
    gran_model model;
    double kn, gamma_n, xmu;
    double radius[2], density[2];
    double vn, vt;
    double omega0[3];
    double dt;
} collision;

typedef struct {
    double mass[2];
    double contact_time;  /* from interpolated zero crossings of the overlap */
    int contact_steps;    /* steps that ended with gran_contact_count > 0 */
    double restitution;   /* -(normal relative velocity after) / (before) */
    /* Impulses on sphere 0 from its momentum change, each step projected on that step's
     * mean normal n (from sphere 1 to sphere 0, so repulsion is positive) and tangent
     * z x n. jn_abs is dt * sum |Fn| over the force evaluations, the integral of |Fn|
     * that bounds Coulomb friction (velocity Verlet applies each evaluated force for dt). */
    double jn, jn_abs, jt;
    double spin_gain[2];  /* z component of each sphere's change of angular velocity */
    double ke_before, ke_after;
} outcome;

static double kinetic_energy(const gran_system *sys) {
    double trans = 0.0, rot = 0.0;
    assert_ok(gran_get_energy(sys, &trans, &rot), sys);
    return trans + rot;
}

/* Unit normal from sphere 1 to sphere 0 and the overlap, from 6 position values. */
static double contact_geometry(const double *x, const double radius[2], double n[3]) {
    double d[3] = {x[0] - x[3], x[1] - x[4], x[2] - x[5]};
    const double r = norm3(d);
    for (int k = 0; k < 3; ++k) n[k] = d[k] / r;
    return radius[0] + radius[1] - r;
}

/* Time at which the overlap, linear between two steps, crosses zero. */
static double zero_crossing(double t_before, double delta_before, double delta_after,
                            double dt) {
    return t_before + dt * delta_before / (delta_before - delta_after);
}

static outcome run_collision(const collision *c) {
    static const double lo[3] = {-5, -5, -5}, hi[3] = {5, 5, 5};
    static const int walls[3] = {0, 0, 0};
    gran_system *sys =
        make_system(lo, hi, walls, c->dt, c->model, c->kn, c->gamma_n, c->xmu, 1);
    const double gap = 3.5 * c->vn * c->dt;
    const double x[6] = {0, 0, 0, c->radius[0] + c->radius[1] + gap, 0, 0};
    const double v[6] = {c->vn, c->vt, 0, 0, 0, 0};
    const double w[6] = {c->omega0[0], c->omega0[1], c->omega0[2], 0, 0, 0};
    assert_ok(gran_add_particles(sys, 2, x, v, w, c->radius, c->density, NULL), sys);

    outcome out;
    memset(&out, 0, sizeof out);
    assert_ok(gran_get_masses(sys, out.mass, 2), sys);
    out.ke_before = kinetic_energy(sys);

    double xs[6], vs[6], ws[6], n_prev[3], v_prev[6];
    memcpy(xs, x, sizeof xs);
    memcpy(v_prev, v, sizeof v_prev);
    double delta_prev = contact_geometry(xs, c->radius, n_prev);
    double n_start[3];
    memcpy(n_start, n_prev, sizeof n_start);
    double t_in = -1.0, t_out = -1.0;
    const int max_steps = 100000; /* a guard only: every collision here is far shorter */
    for (int step = 1; step <= max_steps && t_out < 0.0; ++step) {
        assert_ok(gran_step(sys, 1), sys);
        assert_ok(gran_get_positions(sys, xs, 2), sys);
        assert_ok(gran_get_velocities(sys, vs, 2), sys);
        double n[3], f[6];
        assert_ok(gran_get_forces(sys, f, 2), sys);
        const double delta = contact_geometry(xs, c->radius, n);
        const size_t contacts = gran_contact_count(sys);
        assert_true(contacts == (delta > 0.0 ? 1u : 0u));
        out.contact_steps += contacts > 0;

        /* impulse of this step on sphere 0, split along the step's mean normal */
        double nm[3] = {n_prev[0] + n[0], n_prev[1] + n[1], n_prev[2] + n[2]};
        const double nm_len = norm3(nm);
        for (int k = 0; k < 3; ++k) nm[k] /= nm_len;
        const double tm[3] = {-nm[1], nm[0], 0.0}; /* z x n */
        double dp[3];
        for (int k = 0; k < 3; ++k) dp[k] = out.mass[0] * (vs[k] - v_prev[k]);
        out.jn += dot3(dp, nm);
        out.jn_abs += c->dt * fabs(dot3(f, n));
        out.jt += dot3(dp, tm);

        const double t_prev = (step - 1) * c->dt;
        if (t_in < 0.0 && delta > 0.0) t_in = zero_crossing(t_prev, delta_prev, delta, c->dt);
        if (t_in >= 0.0 && delta <= 0.0) {
            t_out = zero_crossing(t_prev, delta_prev, delta, c->dt);
            /* separated: no force acts any more, these velocities are final */
            const double vrel_in[3] = {v[0] - v[3], v[1] - v[4], v[2] - v[5]};
            const double vrel_out[3] = {vs[0] - vs[3], vs[1] - vs[4], vs[2] - vs[5]};
            out.restitution = -dot3(vrel_out, n) / dot3(vrel_in, n_start);
        }
        memcpy(n_prev, n, sizeof n_prev);
        memcpy(v_prev, vs, sizeof v_prev);
        delta_prev = delta;
    }
    if (t_out < 0.0) fail_msg("the collision did not end within %d steps", max_steps);
    out.contact_time = t_out - t_in;

    assert_ok(gran_get_omegas(sys, ws, 2), sys);
    out.spin_gain[0] = ws[2] - c->omega0[2];
    out.spin_gain[1] = ws[5];
    out.ke_after = kinetic_energy(sys);
    gran_destroy(sys);
    return out;
}

/* Unequal spheres, so that meff differs from either mass. */
static collision base_collision(gran_model model, double gamma_n, double xmu) {
    collision c;
    memset(&c, 0, sizeof c);
    c.model = model;
    c.kn = 2.0e5;
    c.gamma_n = gamma_n;
    c.xmu = xmu;
    c.radius[0] = 0.5;
    c.radius[1] = 0.3;
    c.density[0] = 1.0;
    c.density[1] = 2.5;
    c.vn = 1.0;
    return c;
}

static double collision_meff(const collision *c) {
    return reduced_mass(sphere_mass(c->radius[0], c->density[0]),
                        sphere_mass(c->radius[1], c->density[1]));
}

static void assert_within(double measured, double expected, double rel, const char *what) {
    if (!(fabs(measured - expected) <= rel * fabs(expected)))
        fail_msg("%s = %.10g, expected %.10g (relative error %.3g > %.3g)", what, measured,
                 expected, fabs(measured - expected) / fabs(expected), rel);
}

/* ---- Hookean head-on collisions ------------------------------------------------------ */

/* At the coarsest recommended step, tc / 50, and at tc / 100. */
static void test_hooke_restitution_and_contact_time(void **state) {
    (void)state;
    const gran_model models[2] = {GRAN_HOOKE_HISTORY, GRAN_HOOKE};
    const double gammas[4] = {0.0, 10.0, 50.0, 200.0}, steps_per_contact[2] = {50.0, 100.0};
    for (int m = 0; m < 2; ++m)
        for (int g = 0; g < 4; ++g)
            for (int d = 0; d < 2; ++d) {
                collision c = base_collision(models[m], gammas[g], 0.5);
                const double meff = collision_meff(&c);
                const double tc = hooke_contact_time(c.kn, c.gamma_n, meff);
                const double e = hooke_restitution(c.kn, c.gamma_n, meff);
                c.dt = tc / steps_per_contact[d];
                const outcome o = run_collision(&c);
                print_message("%-18s gamma_n %5.1f dt tc/%.0f: e %.6f (analytic %.6f), tc %.7g "
                              "(analytic %.7g), %d steps in contact\n",
                              gran_model_name(c.model), c.gamma_n, steps_per_contact[d],
                              o.restitution, e, o.contact_time, tc, o.contact_steps);
                assert_within(o.restitution, e, 0.005, "restitution");
                assert_within(o.contact_time, tc, 0.005, "contact time");
                /* the step count brackets the same duration to within one step */
                assert_true(fabs(o.contact_steps * c.dt - tc) <= 1.0001 * c.dt);
            }
}

/* Undamped contacts are conservative: all kinetic energy comes back. Sphere 0 also spins
 * about the line of centers, which no model couples to the contact, so the rotational
 * part is nonzero and must come through unchanged. */
static void test_undamped_energy_conserved(void **state) {
    (void)state;
    const gran_model models[4] = {GRAN_HOOKE_HISTORY, GRAN_HOOKE, GRAN_HERTZ_HISTORY,
                                  GRAN_HERTZIAN};
    for (int m = 0; m < 4; ++m) {
        collision c = base_collision(models[m], 0.0, 0.5);
        const double meff = collision_meff(&c);
        c.omega0[0] = 3.0;
        c.dt = hooke_contact_time(c.kn, 0.0, meff) / 400.0;
        if (c.model == GRAN_HERTZ_HISTORY || c.model == GRAN_HERTZIAN)
            c.dt = hertz_contact_time(hertz_stiffness(c.model, c.kn, c.radius), meff, c.vn) /
                   400.0;
        const outcome o = run_collision(&c);
        const double rel = fabs(o.ke_after - o.ke_before) / o.ke_before;
        print_message("%-18s undamped: relative kinetic energy change %.3g\n",
                      gran_model_name(c.model), rel);
        assert_true(rel <= 1e-6);
        assert_within(o.restitution, 1.0, 1e-6, "undamped restitution");
    }
}

/* ---- oblique frictional collisions ---------------------------------------------------- */

/* Coulomb's law |Ft| <= xmu |Fn| holds at every force evaluation, so the impulses obey
 * |Jt| <= xmu * integral |Fn| dt. With gamma_n = 0 the normal force never pulls and that
 * integral is the normal impulse Jn; with damping the force pulls at the end of the
 * contact, so a sliding contact has Jt = xmu * integral |Fn| dt > xmu * Jn.
 * The tangential force removes 3.5 / meff of contact-point slip speed per unit impulse
 * (1 from translation, 2.5 from the spin of solid spheres), so with kt = 2/7 kn the
 * tangential spring obeys the same equation as the normal overlap, s'' = -(kn f / meff) s:
 * undamped, the ratio Ft/Fn stays kt vt / (kn vn) all through the contact. Below
 * vt/vn = 3.5 xmu the contact sticks throughout and the slip reverses, Jt = 2 meff vt / 3.5.
 * Above it the spring exceeds the cap from the first step; the slip lost is at most
 * 3.5 xmu (1 + e) vn, so vt/vn > 7 xmu slides to the end and reaches the bound.
 * Whatever the regime, the torque is R x Ft, so each sphere gains spin R Jt / I. */
static void test_oblique_coulomb_and_spin(void **state) {
    (void)state;
    const gran_model models[2] = {GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY};
    const double gammas[2] = {0.0, 50.0};
    const double xmu = 0.3;
    const double ratios[5] = {0.05, 0.3, 1.0, 2.5, 4.0}; /* vt / vn; > 7 xmu slides */
    for (int m = 0; m < 2; ++m)
        for (int g = 0; g < 2; ++g)
            for (int k = 0; k < 5; ++k) {
                collision c = base_collision(models[m], gammas[g], xmu);
                const double meff = collision_meff(&c);
                c.vt = ratios[k] * c.vn;
                double tc = hooke_contact_time(c.kn, c.gamma_n, meff);
                if (c.model == GRAN_HERTZ_HISTORY)
                    tc = hertz_contact_time(hertz_stiffness(c.model, c.kn, c.radius), meff,
                                            c.vn);
                c.dt = tc / 200.0;
                const outcome o = run_collision(&c);
                const double bound = xmu * o.jn_abs;
                if (c.gamma_n == 0.0) assert_within(o.jn_abs, o.jn, 1e-6, "|Fn| integral");
                assert_true(o.jn > 0.0 && o.jt >= 0.0);
                if (!(o.jt <= bound * (1.0 + 1e-9)))
                    fail_msg("%s vt/vn %g: Jt = %.10g exceeds xmu * Jn = %.10g",
                             gran_model_name(c.model), ratios[k], o.jt, bound);
                print_message("%-18s gamma_n %4.1f vt/vn %.2f: Jt / (xmu int|Fn|dt) = %.9f\n",
                              gran_model_name(c.model), c.gamma_n, ratios[k], o.jt / bound);
                if (ratios[k] > 7.0 * xmu)
                    assert_within(o.jt, bound, 0.01, "sliding tangential impulse");
                if (ratios[k] < 3.5 * xmu && c.gamma_n == 0.0) {
                    /* sticking: the slip reverses, Jt = 2 (meff / 3.5) vt, up to the
                     * rotation of the normal, O(vn tc / (Ri + Rj)): 0.4% (Hooke) and 2%
                     * (Hertz) here, which mixes normal into tangential velocity */
                    const double tol = c.model == GRAN_HOOKE_HISTORY ? 0.005 : 0.015;
                    assert_within(o.jt, 2.0 * meff * c.vt / 3.5, tol,
                                  "sticking tangential impulse");
                }
                for (int i = 0; i < 2; ++i) {
                    const double inertia = 0.4 * o.mass[i] * c.radius[i] * c.radius[i];
                    /* the tangential impulse on 0 points along z x n: both spheres turn
                     * about -z */
                    assert_within(o.spin_gain[i], -c.radius[i] * o.jt / inertia, 1e-6,
                                  "spin gained");
                }
            }
}

/* ---- Hertzian contact time ------------------------------------------------------------ */

/* Least-squares slope of log(tc) against log(v) over impact speeds 0.1 .. 3. */
static void test_hertz_contact_time_scaling(void **state) {
    (void)state;
    const gran_model models[2] = {GRAN_HERTZ_HISTORY, GRAN_HERTZIAN};
    enum { NV = 6 };
    const double speeds[NV] = {0.1, 0.2, 0.4, 0.8, 1.6, 3.0};
    for (int m = 0; m < 2; ++m) {
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (int k = 0; k < NV; ++k) {
            collision c = base_collision(models[m], 0.0, 0.5);
            const double meff = collision_meff(&c);
            const double tc =
                hertz_contact_time(hertz_stiffness(c.model, c.kn, c.radius), meff, speeds[k]);
            c.vn = speeds[k];
            c.dt = tc / 200.0;
            const outcome o = run_collision(&c);
            print_message("%-18s v %.2f: tc %.7g (analytic %.7g)\n", gran_model_name(c.model),
                          c.vn, o.contact_time, tc);
            assert_within(o.contact_time, tc, 0.01, "Hertz contact time");
            const double lx = log(c.vn), ly = log(o.contact_time);
            sx += lx;
            sy += ly;
            sxx += lx * lx;
            sxy += lx * ly;
        }
        const double slope = (NV * sxy - sx * sy) / (NV * sxx - sx * sx);
        print_message("%-18s fitted exponent %.7f (analytic -0.2)\n",
                      gran_model_name(models[m]), slope);
        assert_within(slope, -0.2, 0.02, "contact time exponent");
    }
}

/* ---- many contacts on one sphere ------------------------------------------------------- */

/* A large sphere touched by 4000 small ones on its surface, each by its own overlap,
   inserted first or amid them, with 1331 lone spheres (no neighbor at all) inserted
   among the small ones: the list row holding the large sphere's pairs is longer than the
   pair loop's window of entries, so windows begin inside it, or come after 2000 rows of
   one entry, with empty rows between them. Each small sphere's force is the Hookean
   spring along its normal, the lone ones feel none, and the large one's is minus the sum
   (dt is so short that nothing moves measurably). */
static void test_many_contacts_on_one_sphere(void **state) {
    (void)state;
    enum { N = 4000, LONE = 11 * 11 * 11, TOTAL = N + 1 + LONE };
    static const double lo[3] = {-12, -12, -12}, hi[3] = {12, 12, 12};
    static const int open_axes[3] = {0, 0, 0};
    const double kn = 1e5, big = 10.0, small = 0.1, golden = M_PI * (3.0 - sqrt(5.0));
    static double x[3 * TOTAL], radius[TOTAL], density[TOTAL], f[3 * TOTAL], overlap[TOTAL];
    for (int threads = 1; threads <= 2; ++threads)
        for (int place = 0; place < 2; ++place) { /* the large sphere first, or amid them */
            int at = -1, count = 0;
            for (int s = 0, lone = 0; s < N; ++s) {
                if (s == (place ? N / 2 : 0)) { /* the large sphere */
                    at = count++;
                    x[3 * at] = x[3 * at + 1] = x[3 * at + 2] = 0.0;
                    radius[at] = big;
                    overlap[at] = 0.0;
                }
                const int k = count++;
                const double z = 1.0 - 2.0 * (s + 0.5) / N, rho = sqrt(1.0 - z * z), phi = golden * s;
                overlap[k] = 1e-3 * (1.0 + (s % 7) / 7.0);
                const double r = big + small - overlap[k];
                x[3 * k] = r * rho * cos(phi);
                x[3 * k + 1] = r * rho * sin(phi);
                x[3 * k + 2] = r * z;
                radius[k] = small;
                if (s % 3 == 0 && lone < LONE) { /* 0.4 apart in a corner, far from the rest */
                    const int m = count++;
                    x[3 * m] = 7.0 + 0.4 * (lone % 11);
                    x[3 * m + 1] = 7.0 + 0.4 * (lone / 11 % 11);
                    x[3 * m + 2] = 7.0 + 0.4 * (lone / 121);
                    radius[m] = small;
                    overlap[m] = -1.0; /* touches nothing */
                    ++lone;
                }
            }
            assert_int_equal(count, TOTAL);
            for (int k = 0; k < TOTAL; ++k) density[k] = 1.0;
            gran_system *sys = make_system(lo, hi, open_axes, 1e-9, GRAN_HOOKE, kn, 0.0, 0.5, 0);
            if (threads > 1 && gran_set_threads(sys, threads) != GRAN_OK) { /* no OpenMP */
                gran_destroy(sys);
                return;
            }
            assert_ok(gran_add_particles(sys, TOTAL, x, NULL, NULL, radius, density, NULL), sys);
            assert_ok(gran_step(sys, 1), sys);
            assert_int_equal(gran_contact_count(sys), N);
            assert_ok(gran_get_forces(sys, f, TOTAL), sys);
            double worst = 0.0, sum[3] = {0, 0, 0}, scale = 0.0;
            for (int k = 0; k < TOTAL; ++k) {
                if (k == at) continue;
                if (overlap[k] < 0.0) {
                    for (int d = 0; d < 3; ++d) assert_true(f[3 * k + d] == 0.0);
                    continue;
                }
                const double r = norm3(&x[3 * k]);
                for (int d = 0; d < 3; ++d) {
                    const double expected = kn * overlap[k] * x[3 * k + d] / r;
                    worst = fmax(worst, fabs(f[3 * k + d] - expected) / (kn * overlap[k]));
                    sum[d] += f[3 * k + d];
                }
                scale += kn * overlap[k];
            }
            double third_law = 0.0;
            for (int d = 0; d < 3; ++d) third_law = fmax(third_law, fabs(f[3 * at + d] + sum[d]) / scale);
            print_message("%d thread(s), large sphere at %d: worst relative force error %.2e, "
                          "its own off by %.2e of the total\n", threads, at, worst, third_law);
            assert_true(worst < 1e-8);
            assert_true(third_law < 1e-12);
            gran_destroy(sys);
        }
}

/* ---- many collisions in one large system -------------------------------------------- */

static void cross3(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Pairs far apart on a lattice, each a collision of its own along a random line, in a
 * system large enough (forces and torques of over 1 MiB each) that each rebuild in a step
 * hands back the pages of the spent forces and torques, with collisions under way at step
 * 1000, where storage is reordered without them (under `make memcheck`, 43,904 particles,
 * just enough, and collisions from step 30). In half the pairs the spheres meet
 * head-on without spin: each pair comes out with the analytic restitution and no
 * sideways motion. In the other half the larger sphere also spins about an axis across
 * the line of centers, so that friction acts: each pair keeps its momentum, and each
 * sphere's spin changes by the torque of the impulse its translation took, at its radius
 * along the line of centers (the line turns by under 1e-3 rad in contact). */
static void test_collisions_in_a_large_system(void **state) {
    (void)state;
    const int side = test_quick() ? 28 : 30; /* pairs along each edge of the lattice */
    const size_t pairs = (size_t)side * side * side, n = 2 * pairs;
    const double spacing = 2.5, spin = 20.0;
    collision c = base_collision(GRAN_HOOKE_HISTORY, 50.0, 0.3);
    const double meff = collision_meff(&c), tc = hooke_contact_time(c.kn, c.gamma_n, meff);
    const double e = hooke_restitution(c.kn, c.gamma_n, meff), d = c.radius[0] + c.radius[1];
    c.dt = tc / 50.0;
    const int approach = test_quick() ? 30 : 990; /* steps to contact */
    const double gap = approach * c.vn * c.dt;
    double *x = malloc(3 * n * sizeof *x), *v = calloc(3 * n, sizeof *v), *w = calloc(3 * n, sizeof *w);
    double *radius = malloc(n * sizeof *radius), *density = malloc(n * sizeof *density);
    double *normal = malloc(3 * pairs * sizeof *normal); /* from sphere 0 to sphere 1 */
    assert_true(x && v && w && radius && density && normal);
    uint64_t seed = 7;
    for (size_t q = 0; q < pairs; ++q) {
        const double centre[3] = {spacing * (q % side + 0.5), spacing * (q / side % side + 0.5),
                                  spacing * (q / side / side + 0.5)};
        const double z = 2.0 * splitmix_uniform(&seed) - 1.0, phi = 2.0 * M_PI * splitmix_uniform(&seed);
        double *u = &normal[3 * q];
        u[0] = sqrt(1.0 - z * z) * cos(phi);
        u[1] = sqrt(1.0 - z * z) * sin(phi);
        u[2] = z;
        for (int s = 0; s < 2; ++s) {
            const size_t i = 2 * q + s;
            for (int k = 0; k < 3; ++k) x[3 * i + k] = centre[k] + (s ? 0.5 : -0.5) * (d + gap) * u[k];
            radius[i] = c.radius[s];
            density[i] = c.density[s];
        }
        for (int k = 0; k < 3; ++k) v[6 * q + k] = c.vn * u[k];
        if (q % 2) { /* about u x (an axis u is not near) */
            const double axis[3] = {fabs(u[0]) < 0.6 ? 1.0 : 0.0, fabs(u[0]) < 0.6 ? 0.0 : 1.0, 0.0};
            double across[3];
            cross3(u, axis, across);
            const double len = norm3(across);
            for (int k = 0; k < 3; ++k) w[6 * q + k] = spin * across[k] / len;
        }
    }
    static const int open_axes[3] = {0, 0, 0};
    const double lo[3] = {0, 0, 0}, hi[3] = {spacing * side, spacing * side, spacing * side};
    gran_system *sys = make_system(lo, hi, open_axes, c.dt, c.model, c.kn, c.gamma_n, c.xmu, 1);
    assert_ok(gran_set_skin(sys, 0.01), sys); /* a rebuild every 80 steps or so */
    assert_ok(gran_add_particles(sys, n, x, v, w, radius, density, NULL), sys);
    double *mass = malloc(n * sizeof *mass);
    assert_true(mass != NULL);
    assert_ok(gran_get_masses(sys, mass, n), sys);
    assert_ok(gran_step(sys, approach + 20), sys);
    assert_int_equal(gran_contact_count(sys), pairs); /* all in contact (past step 1000) */
    assert_ok(gran_step(sys, 100), sys);
    assert_int_equal(gran_contact_count(sys), 0);
    gran_profile profile;
    assert_ok(gran_get_profile(sys, &profile), sys);
    assert_true(profile.neighbor_builds >= (test_quick() ? 2 : 10));
    double *vout = malloc(3 * n * sizeof *vout), *wout = malloc(3 * n * sizeof *wout);
    assert_true(vout && wout);
    assert_ok(gran_get_velocities(sys, vout, n), sys);
    assert_ok(gran_get_omegas(sys, wout, n), sys);
    double worst_e = 0.0, worst_side = 0.0, worst_momentum = 0.0, worst_spin = 0.0, least_spin = INFINITY;
    for (size_t q = 0; q < pairs; ++q) {
        const double *u = &normal[3 * q];
        const size_t a = 2 * q, b = a + 1;
        if (q % 2 == 0) {
            double rel[3], sideways[3];
            for (int k = 0; k < 3; ++k) rel[k] = vout[3 * a + k] - vout[3 * b + k];
            const double along = dot3(rel, u);
            for (int k = 0; k < 3; ++k) sideways[k] = rel[k] - along * u[k];
            worst_e = fmax(worst_e, fabs(-along / c.vn - e) / e);
            worst_side = fmax(worst_side, norm3(sideways) / c.vn);
            continue;
        }
        double momentum[3];
        for (int k = 0; k < 3; ++k)
            momentum[k] = mass[a] * (vout[3 * a + k] - v[3 * a + k]) + mass[b] * vout[3 * b + k];
        worst_momentum = fmax(worst_momentum, norm3(momentum) / (mass[a] * c.vn));
        for (int s = 0; s < 2; ++s) {
            const size_t i = s ? b : a;
            /* the contact point lies at -R n from sphere i's centre, n pointing to it from
             * the other sphere */
            double impulse[3], arm[3], torque[3], gained[3];
            for (int k = 0; k < 3; ++k) {
                impulse[k] = mass[i] * (vout[3 * i + k] - v[3 * i + k]);
                arm[k] = (s ? -1.0 : 1.0) * radius[i] * u[k];
            }
            cross3(arm, impulse, torque);
            const double inertia = 0.4 * mass[i] * radius[i] * radius[i];
            for (int k = 0; k < 3; ++k) gained[k] = inertia * (wout[3 * i + k] - w[3 * i + k]) - torque[k];
            worst_spin = fmax(worst_spin, norm3(gained) / norm3(torque));
            least_spin = fmin(least_spin, norm3(torque) / (radius[i] * c.xmu * mass[a] * c.vn));
        }
    }
    print_message("%zu pairs, %lld builds: restitution off by %.2e of %.6f, sideways %.1e vn; "
                  "spinning pairs: momentum off by %.1e, spin gained off by %.1e of the "
                  "impulse's torque (at least %.2f R xmu m vn)\n",
                  pairs, (long long)profile.neighbor_builds, worst_e, e, worst_side, worst_momentum,
                  worst_spin, least_spin);
    assert_true(worst_e < 0.005);
    assert_true(worst_side < 1e-9);
    assert_true(worst_momentum < 1e-12);
    assert_true(worst_spin < 0.01);
    assert_true(least_spin > 0.1); /* friction did act */
    gran_destroy(sys);
    free(x), free(v), free(w), free(radius), free(density), free(normal), free(mass), free(vout), free(wout);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hooke_restitution_and_contact_time),
        cmocka_unit_test(test_undamped_energy_conserved),
        cmocka_unit_test(test_oblique_coulomb_and_spin),
        cmocka_unit_test(test_hertz_contact_time_scaling),
        cmocka_unit_test(test_many_contacts_on_one_sphere),
        cmocka_unit_test(test_collisions_in_a_large_system),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
