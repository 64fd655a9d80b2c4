/* Contact history and step bookkeeping: history must survive neighbor-list rebuilds (so the
 * skin cannot change results), stepping must not depend on how the steps are split into
 * calls, frozen particles must stay put and act as infinitely massive walls, and the setup
 * evaluation at the start of a run must not advance the history. */
#include "support.h"

/* ---- small helpers -------------------------------------------------------------------- */

static void cross3(const double *a, const double *b, double *c) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Deterministic uniform numbers in [0, 1), so every run builds the same bed. */
static double uniform(uint64_t *state) {
    *state = *state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*state >> 11) / 9007199254740992.0;
}

/* Largest |a - b| over n values, relative to the largest |b|. */
static double max_rel_diff(const double *a, const double *b, size_t n) {
    double diff = 0.0, scale = 0.0;
    for (size_t k = 0; k < n; ++k) {
        diff = fmax(diff, fabs(a[k] - b[k]));
        scale = fmax(scale, fabs(b[k]));
    }
    return scale > 0.0 ? diff / scale : diff;
}

/* ---- a settling bed ------------------------------------------------------------------ */

/* Polydisperse spheres on a loose jittered lattice fall under gravity onto a frozen square
 * layer. Bottom layers touch the base within a few hundred steps and stay in contact; the
 * upper ones keep falling and moving sideways, which triggers neighbor-list rebuilds while
 * those contacts last. */
typedef struct {
    gran_model model;
    int layers;      /* free layers of BED_SIDE^2 spheres each */
    double skin;
    int periodic;    /* 1: periodic in x and y; 0: no periodic axis (and no walls) */
    double gravity;  /* downward, along -z */
} bed_config;

enum { BED_SIDE = 8, BED_BASE = BED_SIDE * BED_SIDE };
static const double bed_lo[3] = {0, 0, 0}, bed_hi[3] = {BED_SIDE, BED_SIDE, 16};
static const double bed_dt = 5e-4; /* contact time is about 0.035: dt = tc / 70 */
static const double bed_density = 1.0;

static gran_system *make_bed(const bed_config *c) {
    const int periodic[3] = {c->periodic, c->periodic, 0};
    gran_system *sys =
        make_system(bed_lo, bed_hi, periodic, bed_dt, c->model, 2000.0, 50.0, 0.5, 1);
    const double g[3] = {0.0, 0.0, -c->gravity};
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_set_skin(sys, c->skin), sys);

    const size_t n = BED_BASE * (size_t)(c->layers + 1);
    double *x = calloc(3 * n, sizeof *x), *v = calloc(3 * n, sizeof *v);
    double *r = calloc(n, sizeof *r), *rho = calloc(n, sizeof *rho);
    uint64_t seed = 12345;
    for (size_t i = 0; i < n; ++i) {
        const size_t layer = i / BED_BASE, cell = i % BED_BASE;
        const double jitter = layer == 0 ? 0.0 : 0.1;
        x[3 * i] = 0.5 + (double)(cell % BED_SIDE) + jitter * (uniform(&seed) - 0.5);
        x[3 * i + 1] = 0.5 + (double)(cell / BED_SIDE) + jitter * (uniform(&seed) - 0.5);
        x[3 * i + 2] = 0.5 + 1.0 * (double)layer;
        r[i] = layer == 0 ? 0.5 : 0.4 + 0.05 * uniform(&seed); /* no initial overlaps */
        rho[i] = bed_density;
        if (layer > 0)
            for (int k = 0; k < 3; ++k) v[3 * i + k] = 0.5 * (uniform(&seed) - 0.5);
    }
    assert_ok(gran_add_particles(sys, n, x, v, NULL, r, rho, NULL), sys);
    for (size_t i = 0; i < BED_BASE; ++i) assert_ok(gran_set_frozen(sys, (int64_t)i, 1), sys);
    free(x);
    free(v);
    free(r);
    free(rho);
    return sys;
}

/* Unwrapped positions: the coordinates the library compares against skin/2. */
static void unwrapped_positions(const gran_system *sys, double *x, size_t n) {
    int32_t *image = calloc(3 * n, sizeof *image);
    assert_ok(gran_get_positions(sys, x, n), sys);
    assert_ok(gran_get_images(sys, image, n), sys);
    for (size_t k = 0; k < 3 * n; ++k) x[k] += image[k] * (bed_hi[k % 3] - bed_lo[k % 3]);
    free(image);
}

static int overlapping(const double *x, const double *radius, size_t i, size_t j,
                       int periodic) {
    double rsq = 0.0;
    for (int k = 0; k < 3; ++k) {
        double d = x[3 * i + k] - x[3 * j + k];
        if (periodic && k < 2) d -= BED_SIDE * floor(d / BED_SIDE + 0.5);
        rsq += d * d;
    }
    return rsq < (radius[i] + radius[j]) * (radius[i] + radius[j]);
}

/* Pairs that overlap both at positions a and at positions b, leaving out the frozen base
 * pairs, which are never evaluated. */
static size_t persisting_contacts(const double *a, const double *b, const double *radius,
                                  size_t n, int periodic) {
    size_t count = 0;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1 > BED_BASE ? i + 1 : BED_BASE; j < n; ++j)
            count += overlapping(a, radius, i, j, periodic) &&
                     overlapping(b, radius, i, j, periodic);
    return count;
}

/* Step one at a time and find the rebuilds that the documented rule (some particle moved
 * more than skin/2 since the last build) implies; at each, count the contacts that were
 * there in the step before and are still there after it. */
typedef struct {
    int rebuilds;
    size_t fewest_persisting; /* over the rebuilds after the first quarter of the run */
    double max_travel;        /* largest distance any particle moved in the run */
} rebuild_log;

static rebuild_log run_logging_rebuilds(gran_system *sys, const bed_config *c, int steps) {
    const size_t n = gran_count(sys);
    double *held = calloc(3 * n, sizeof *held), *start = calloc(3 * n, sizeof *start);
    double *x = calloc(3 * n, sizeof *x), *prev = calloc(3 * n, sizeof *prev);
    double *radius = calloc(n, sizeof *radius);
    assert_ok(gran_get_radii(sys, radius, n), sys);
    unwrapped_positions(sys, x, n);
    memcpy(start, x, 3 * n * sizeof *start);
    memcpy(held, x, 3 * n * sizeof *held);
    rebuild_log log = {0, (size_t)-1, 0.0};
    for (int s = 0; s < steps; ++s) {
        memcpy(prev, x, 3 * n * sizeof *prev);
        assert_ok(gran_step(sys, 1), sys);
        unwrapped_positions(sys, x, n);
        int rebuilt = 0;
        for (size_t i = 0; i < n && !rebuilt; ++i) {
            const double d[3] = {x[3 * i] - held[3 * i], x[3 * i + 1] - held[3 * i + 1],
                                 x[3 * i + 2] - held[3 * i + 2]};
            rebuilt = norm3(d) > 0.5 * c->skin;
        }
        if (!rebuilt) continue;
        /* the library checks after the drift, before the forces of the step */
        memcpy(held, x, 3 * n * sizeof *held);
        ++log.rebuilds;
        if (s > steps / 4) {
            const size_t kept = persisting_contacts(prev, x, radius, n, c->periodic);
            if (kept < log.fewest_persisting) log.fewest_persisting = kept;
        }
    }
    for (size_t i = 0; i < n; ++i) {
        const double d[3] = {x[3 * i] - start[3 * i], x[3 * i + 1] - start[3 * i + 1],
                             x[3 * i + 2] - start[3 * i + 2]};
        log.max_travel = fmax(log.max_travel, norm3(d));
    }
    free(held);
    free(start);
    free(x);
    free(prev);
    free(radius);
    return log;
}

/* Run the bed with skin 0.1 and with skin 0.5, check that rebuilds happened at different
 * times while contacts lasted across them, and leave both systems for comparison. Quick
 * runs (under Valgrind) are half as long and see fewer rebuilds and contacts. */
static void run_two_skins(bed_config c, int steps, gran_system **small, gran_system **large) {
    c.skin = 0.1;
    *small = make_bed(&c);
    const rebuild_log ls = run_logging_rebuilds(*small, &c, steps);
    c.skin = 0.5;
    *large = make_bed(&c);
    const rebuild_log ll = run_logging_rebuilds(*large, &c, steps);
    print_message("%s, g %.0f: skin 0.1: %d rebuilds, skin 0.5: %d; at each after the first "
                  "quarter at least %zu (skin 0.1) and %zu (0.5) contacts lasted across it; "
                  "max travel %.2f\n",
                  c.periodic ? "periodic" : "non-periodic", c.gravity, ls.rebuilds,
                  ll.rebuilds, ls.fewest_persisting, ll.fewest_persisting, ll.max_travel);
    const int quick = test_quick();
    const size_t persisting = quick ? 10 : 30;
    assert_true(ll.max_travel > (quick ? 1.0 : 2.0) * c.skin);
    assert_true(ll.rebuilds >= (quick ? 2 : 3) && ls.rebuilds > 2 * ll.rebuilds);
    assert_true(ls.fewest_persisting != (size_t)-1 && ls.fewest_persisting >= persisting);
    assert_true(ll.fewest_persisting != (size_t)-1 && ll.fewest_persisting >= persisting);
}

/* Different rebuild times, same end state: every rebuild carried every live contact's
 * history over. Without periodic axes nothing else depends on when lists are rebuilt, so
 * the two runs agree bit for bit. */
static void test_history_survives_rebuilds_exactly(void **state) {
    (void)state;
    const bed_config c = {GRAN_HOOKE_HISTORY, 4, 0.0, 0, 10.0};
    gran_system *a = NULL, *b = NULL;
    run_two_skins(c, test_quick() ? 1500 : 3000, &a, &b);
    assert_systems_identical(a, b);
    gran_destroy(a);
    gran_destroy(b);
}

/* A fresh system with the same particles and state as sys, but no contact history. */
static gran_system *clone_without_history(const gran_system *sys, const bed_config *c) {
    bed_config empty = *c;
    empty.layers = 0;
    gran_system *copy = make_bed(&empty); /* the frozen base only, same settings */
    const size_t n = gran_count(sys);
    snapshot s = take_snapshot(sys);
    double *rho = calloc(n, sizeof *rho);
    for (size_t i = 0; i < n; ++i) rho[i] = bed_density;
    assert_ok(gran_add_particles(copy, n - BED_BASE, s.x + 3 * BED_BASE, s.v + 3 * BED_BASE,
                                 s.omega + 3 * BED_BASE, s.r + BED_BASE, rho + BED_BASE, NULL),
              copy);
    free(rho);
    free_snapshot(&s);
    return copy;
}

/* With periodic axes, positions are wrapped at rebuilds (as in LAMMPS), and a wrapped
 * coordinate rounds differently from an unwrapped one, so the skin changes results at the
 * round-off level: a gentle bed keeps that far below 1e-12. The control shows that the
 * history matters here: dropping it once, halfway, changes the end state by far more. */
static void test_history_survives_rebuilds_periodic(void **state) {
    (void)state;
    const int steps = test_quick() ? 1500 : 3000;
    const bed_config c = {GRAN_HOOKE_HISTORY, 4, 0.1, 1, 2.0};
    gran_system *a = NULL, *b = NULL;
    run_two_skins(c, steps, &a, &b);
    snapshot sa = take_snapshot(a), sb = take_snapshot(b);
    const size_t n = sa.n;
    const double dx = max_rel_diff(sa.x, sb.x, 3 * n), dv = max_rel_diff(sa.v, sb.v, 3 * n);
    print_message("periodic, skin 0.1 vs 0.5 after %d steps: positions differ by %.3g, "
                  "velocities by %.3g (relative)\n", steps, dx, dv);
    assert_true(dx <= 1e-12);
    assert_true(dv <= 1e-12);

    /* control: the same run from the same start, with the history forgotten at half time;
     * the reference re-does the setup evaluation too (setting the skin does), so that the
     * two differ only by the history */
    gran_system *ref = make_bed(&c);
    assert_ok(gran_step(ref, steps / 2), ref);
    gran_system *fresh = clone_without_history(ref, &c);
    assert_ok(gran_set_skin(ref, c.skin), ref);
    assert_ok(gran_step(ref, steps - steps / 2), ref);
    assert_ok(gran_step(fresh, steps - steps / 2), fresh);
    snapshot sr = take_snapshot(ref), sf = take_snapshot(fresh);
    const double dforget = max_rel_diff(sf.v, sr.v, 3 * n);
    print_message("history dropped once at half time: velocities differ by %.3g (relative)\n",
                  dforget);
    assert_true(dforget > 1e-3);
    free_snapshot(&sa);
    free_snapshot(&sb);
    free_snapshot(&sr);
    free_snapshot(&sf);
    gran_destroy(a);
    gran_destroy(b);
    gran_destroy(ref);
    gran_destroy(fresh);
}

/* ---- stepping in pieces ---------------------------------------------------------------- */

static void test_split_steps_bitwise_equal(void **state) {
    (void)state;
    const gran_model models[4] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY,
                                  GRAN_HERTZIAN};
    const int steps = test_quick() ? 300 : 600;
    for (int m = 0; m < 4; ++m) {
        const bed_config c = {models[m], 2, 0.1, 1, 5.0};
        gran_system *one = make_bed(&c), *many = make_bed(&c);
        for (int s = 0; s < steps; ++s) assert_ok(gran_step(one, 1), one);
        assert_ok(gran_step(many, steps), many);
        assert_true(gran_contact_count(many) > 0);
        snapshot a = take_snapshot(one), b = take_snapshot(many);
        assert_snapshots_identical(&a, &b);
        const double ta = gran_current_time(one), tb = gran_current_time(many);
        assert_memory_equal(&ta, &tb, sizeof ta);
        assert_int_equal(gran_contact_count(one), gran_contact_count(many));
        free_snapshot(&a);
        free_snapshot(&b);
        gran_destroy(one);
        gran_destroy(many);
    }
}

/* ---- frozen particles -------------------------------------------------------------------- */

static const double lo10[3] = {-5, -5, -5}, hi10[3] = {5, 5, 5};
static const int no_periodic[3] = {0, 0, 0};

/* Three spinning spheres hit a frozen one obliquely from three sides, under gravity: it
 * must not move, and must report no force and no torque, though it feels all of them. */
static void test_frozen_particle_never_moves(void **state) {
    (void)state;
    const double dt = 4e-5; /* contact times 2.5e-3 .. 4e-3 */
    gran_system *sys =
        make_system(lo10, hi10, no_periodic, dt, GRAN_HOOKE_HISTORY, 2.0e5, 50.0, 0.5, 1);
    const double g[3] = {0.3, -1.0, -9.8};
    assert_ok(gran_set_gravity(sys, g), sys);
    const double r[4] = {0.5, 0.3, 0.35, 0.25}, rho[4] = {1.0, 2.0, 1.0, 3.0};
    /* each free sphere starts 0.01 from the frozen one along dir, moving in at speed 2
     * with a sideways part, and spinning */
    const double dir[9] = {-0.95, 0.15, 0.0, 0.0, 0.94, -0.34, 0.23, 0.0, -0.97};
    const double side[9] = {0.0, 0.5, 0.4, -0.3, 0.2, 0.4, 0.0, 0.6, 0.0};
    const double w[12] = {0, 0, 0, 5.0, 0.0, -3.0, 0.0, 4.0, 2.0, -6.0, 1.0, 0.0};
    double x[12] = {0.1, 0.2, 0.3}, v[12] = {0};
    for (int i = 1; i < 4; ++i) {
        const double *d = &dir[3 * (i - 1)];
        const double len = norm3(d);
        for (int k = 0; k < 3; ++k) {
            x[3 * i + k] = x[k] + (r[0] + r[i] + 0.01) * d[k] / len;
            v[3 * i + k] = -2.0 * d[k] / len + side[3 * (i - 1) + k];
        }
    }
    assert_ok(gran_add_particles(sys, 4, x, NULL, NULL, r, rho, NULL), sys);
    assert_ok(gran_set_frozen(sys, 0, 1), sys);
    assert_ok(gran_set_velocities(sys, v, 4), sys);
    assert_ok(gran_set_omegas(sys, w, 4), sys);
    size_t contact_steps = 0;
    const double zero[3] = {0, 0, 0};
    for (int s = 0; s < 500; ++s) {
        assert_ok(gran_step(sys, 1), sys);
        contact_steps += gran_contact_count(sys);
        snapshot now = take_snapshot(sys);
        assert_memory_equal(now.x, x, 3 * sizeof(double));
        assert_memory_equal(now.v, zero, sizeof zero);
        assert_memory_equal(now.omega, zero, sizeof zero);
        assert_memory_equal(now.f, zero, sizeof zero);
        assert_memory_equal(now.t, zero, sizeof zero);
        free_snapshot(&now);
    }
    int frozen = 0;
    assert_ok(gran_get_frozen(sys, 0, &frozen), sys);
    assert_int_equal(frozen, 1);
    /* all three hit it and bounced off: their velocities changed by far more than the
     * 0.2 that gravity gives in this time */
    assert_true(contact_steps > 3 * 40);
    double vnow[12];
    assert_ok(gran_get_velocities(sys, vnow, 4), sys);
    for (int i = 1; i < 4; ++i) {
        const double dv[3] = {vnow[3 * i] - v[3 * i], vnow[3 * i + 1] - v[3 * i + 1],
                              vnow[3 * i + 2] - v[3 * i + 2]};
        assert_true(norm3(dv) > 2.0);
    }
    gran_destroy(sys);
}

/* A free sphere hits a frozen one head-on. The frozen one acts as a wall: meff is the free
 * mass m, so e = exp(-gamma_n pi / (2 omega)) with omega = sqrt(kn/m - gamma_n^2/4),
 * whatever the frozen density (the two-body meff would differ by orders of magnitude for
 * the light one). */
static double frozen_rebound(double frozen_density, double gamma_n, double kn, double dt) {
    gran_system *sys =
        make_system(lo10, hi10, no_periodic, dt, GRAN_HOOKE_HISTORY, kn, gamma_n, 0.5, 1);
    const double x[6] = {0, 0, 0, 0.8 + 4e-3, 0, 0}, v[6] = {0, 0, 0, -1.0, 0, 0};
    const double r[2] = {0.5, 0.3}, rho[2] = {frozen_density, 2.5};
    assert_ok(gran_add_particles(sys, 2, x, v, NULL, r, rho, NULL), sys);
    assert_ok(gran_set_frozen(sys, 0, 1), sys);
    int touched = 0;
    for (int s = 0; s < 10000 && !(touched && gran_contact_count(sys) == 0); ++s) {
        assert_ok(gran_step(sys, 1), sys);
        touched |= gran_contact_count(sys) > 0;
    }
    assert_true(touched && gran_contact_count(sys) == 0);
    double vout[6];
    assert_ok(gran_get_velocities(sys, vout, 2), sys);
    gran_destroy(sys);
    return vout[3]; /* head-on along x at speed 1: e = v_after / |v_before| */
}

static void test_frozen_effective_mass(void **state) {
    (void)state;
    const double kn = 2.0e5, m_free = sphere_mass(0.3, 2.5);
    const double gammas[2] = {50.0, 200.0}, densities[3] = {0.01, 1.0, 100.0};
    for (int g = 0; g < 2; ++g) {
        const double omega = sqrt(kn / m_free - 0.25 * gammas[g] * gammas[g]);
        const double e = exp(-gammas[g] * M_PI / (2.0 * omega));
        for (int d = 0; d < 3; ++d) {
            const double measured = frozen_rebound(densities[d], gammas[g], kn,
                                                   M_PI / omega / 200.0);
            /* what the two-body meff would give: far off for the light frozen sphere */
            const double m_frozen = sphere_mass(0.5, densities[d]);
            const double meff2 = m_free * m_frozen / (m_free + m_frozen);
            const double e2 = exp(-gammas[g] * M_PI /
                                  (2.0 * sqrt(kn / meff2 - 0.25 * gammas[g] * gammas[g])));
            print_message("frozen density %6.2f gamma_n %5.1f: e %.6f (analytic %.6f; "
                          "two-body meff would give %.6f)\n",
                          densities[d], gammas[g], measured, e, e2);
            assert_true(fabs(measured - e) <= 0.005 * e);
            if (d == 0) assert_true(fabs(e2 - e) > 0.05);
        }
    }
}

/* ---- the setup evaluation ------------------------------------------------------------------ */

/* Two overlapping spheres, sphere 0 sliding tangentially. Undamped (gamma_n = 0,
 * dampflag 0) and with a friction cap out of reach, the tangential force is the spring
 * alone, -kt * shear. The setup evaluation sees shear = 0, so it gives no tangential force
 * and no torque; step 1 then adds one increment, shear = vtr dt, with vtr the slip of the
 * half-step velocities at the drifted positions. Had the setup advanced the history too,
 * the force would be twice that. */
static gran_system *sliding_pair(double dt, double kn, double delta0, double u) {
    gran_system *sys =
        make_system(lo10, hi10, no_periodic, dt, GRAN_HOOKE_HISTORY, kn, 0.0, 10.0, 0);
    const double x[6] = {0, 0, 0, 0.8 - delta0, 0, 0}, v[6] = {0, u, 0, 0, 0, 0};
    const double r[2] = {0.5, 0.3}, rho[2] = {1.0, 2.5};
    assert_ok(gran_add_particles(sys, 2, x, v, NULL, r, rho, NULL), sys);
    return sys;
}

/* Tangential part of sphere 0's force, with respect to the current line of centers. */
static void tangential_force(const gran_system *sys, double ft[3]) {
    double x[6], f[6];
    assert_ok(gran_get_positions(sys, x, 2), sys);
    assert_ok(gran_get_forces(sys, f, 2), sys);
    const double del[3] = {x[0] - x[3], x[1] - x[4], x[2] - x[5]};
    const double fn = dot3(f, del) / dot3(del, del);
    for (int k = 0; k < 3; ++k) ft[k] = f[k] - fn * del[k];
}

static void test_setup_does_not_advance_history(void **state) {
    (void)state;
    const double dt = 1e-5, kn = 2.0e5, delta0 = 0.01, u = 0.7, kt = kn * 2.0 / 7.0;
    const double r[2] = {0.5, 0.3};
    gran_system *sys = sliding_pair(dt, kn, delta0, u);
    double m[2];
    assert_ok(gran_get_masses(sys, m, 2), sys);
    assert_ok(gran_step(sys, 1), sys);

    /* velocity Verlet by hand: the setup force is kn delta0 along -x on sphere 0 */
    const double f0 = -kn * delta0;
    const double vh[6] = {0.5 * dt * f0 / m[0], u, 0, -0.5 * dt * f0 / m[1], 0, 0};
    const double del[3] = {-(0.8 - delta0) + dt * (vh[0] - vh[3]), dt * (vh[1] - vh[4]), 0};
    const double vr[3] = {vh[0] - vh[3], vh[1] - vh[4], 0};
    const double vn = dot3(vr, del) / dot3(del, del);
    double expected[3], ft[3];
    for (int k = 0; k < 3; ++k) expected[k] = -kt * dt * (vr[k] - vn * del[k]);
    tangential_force(sys, ft);
    const double err[3] = {ft[0] - expected[0], ft[1] - expected[1], ft[2] - expected[2]};
    print_message("tangential force after step 1: %.12g (one increment: %.12g)\n", ft[1],
                  expected[1]);
    assert_true(norm3(err) <= 1e-9 * norm3(expected));
    /* the torque is that of the tangential force at the contact point, -R0 n */
    double t[6];
    assert_ok(gran_get_torques(sys, t, 2), sys);
    double n[3], t_expected[3];
    for (int k = 0; k < 3; ++k) n[k] = del[k] / norm3(del);
    cross3(ft, n, t_expected); /* (-R0 n) x Ft = R0 Ft x n */
    for (int k = 0; k < 3; ++k) t_expected[k] *= r[0];
    const double terr[3] = {t[0] - t_expected[0], t[1] - t_expected[1], t[2] - t_expected[2]};
    assert_true(norm3(terr) <= 1e-9 * norm3(t_expected));

    /* and each later step adds one increment: the spring has doubled after step 2 */
    assert_ok(gran_step(sys, 1), sys);
    double ft2[3];
    tangential_force(sys, ft2);
    assert_true(fabs(norm3(ft2) / norm3(ft) - 2.0) <= 0.01);
    gran_destroy(sys);
}

/* A change of state between steps causes a new setup evaluation; it must keep the history
 * and not advance it. Undamped, the setup then reproduces the last step's forces exactly,
 * so the run is bitwise the same as one without the interruption. */
static void test_resetup_keeps_history(void **state) {
    (void)state;
    const double dt = 1e-5;
    gran_system *plain = sliding_pair(dt, 2.0e5, 0.01, 0.7);
    gran_system *touched = sliding_pair(dt, 2.0e5, 0.01, 0.7);
    assert_ok(gran_step(plain, 20), plain);
    assert_ok(gran_step(touched, 20), touched);
    double v[6];
    assert_ok(gran_get_velocities(touched, v, 2), touched);
    assert_ok(gran_set_velocities(touched, v, 2), touched); /* same values: setup only */
    assert_ok(gran_step(plain, 20), plain);
    assert_ok(gran_step(touched, 20), touched);
    snapshot a = take_snapshot(plain), b = take_snapshot(touched);
    assert_snapshots_identical(&a, &b);
    free_snapshot(&a);
    free_snapshot(&b);
    gran_destroy(plain);
    gran_destroy(touched);
}

/* A dense lattice of 2048 spheres (four blocks of the pair loop's rows) in a fully
 * periodic box, all pressed together, drifting as a whole so that storage order changes;
 * undamped and with friction high enough that no contact slides: a setup evaluation then
 * leaves every history as it was and finds the forces of the last step again. */
enum { LATTICE_X = 16, LATTICE_Y = 16, LATTICE_Z = 8, LATTICE_N = LATTICE_X * LATTICE_Y * LATTICE_Z };
static const double lattice_spacing = 0.98;
static gran_system *sticking_lattice(void) {
    static const double lo[3] = {0, 0, 0};
    const double hi[3] = {LATTICE_X * lattice_spacing, LATTICE_Y * lattice_spacing, LATTICE_Z * lattice_spacing};
    static const int periodic[3] = {1, 1, 1};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, GRAN_HOOKE_HISTORY, 2e5, 0.0, 10.0, 0);
    static const size_t cells[3] = {LATTICE_X, LATTICE_Y, LATTICE_Z};
    const lattice_fill fill = {.spacing = lattice_spacing, .jitter = 0.02, .drift = {4.0, 1.5, 0.5}, .spread = 0.2,
                               .radius = 0.5, .radius_spread = 0.01, .uniform = uniform, .seed = 99};
    add_lattice(sys, cells, &fill);
    return sys;
}

/* The same through the reordering that the setup makes, after 1500 steps of drift
 * (storage follows the cells the particles are in, and the list's history follows
 * storage: 2038 of the 2048 particles move, 285 touching pairs turn round and 97 change
 * block; the scheduled reordering of step 1000 has filled the spare arrays it writes
 * into). The order of summation changes with it, so the twin that was not interrupted
 * agrees to rounding rather than bitwise: 20 steps later, every touching pair's history
 * agrees to 1e-9 of the largest. A history left unturned differed by 0.57 of the
 * largest, and one left in its old block's pool crashed. Under Valgrind the drift is 300
 * steps, too few for pairs to turn round: there the test looks for memory errors. */
static void test_reordering_keeps_history(void **state) {
    (void)state;
    gran_system *plain = sticking_lattice(), *touched = sticking_lattice();
    const int64_t drift_steps = test_quick() ? 300 : 1500; /* (under Valgrind, fewer) */
    assert_ok(gran_step(plain, drift_steps), plain);
    assert_ok(gran_step(touched, drift_steps), touched);
    double *v = malloc(3 * LATTICE_N * sizeof *v);
    assert_ok(gran_get_velocities(touched, v, LATTICE_N), touched);
    assert_ok(gran_set_velocities(touched, v, LATTICE_N), touched); /* same values: setup only */
    free(v);
    assert_ok(gran_step(plain, 20), plain);
    assert_ok(gran_step(touched, 20), touched);

    double *x = malloc(3 * LATTICE_N * sizeof *x), *radius = malloc(LATTICE_N * sizeof *radius);
    assert_ok(gran_get_positions(plain, x, LATTICE_N), plain);
    assert_ok(gran_get_radii(plain, radius, LATTICE_N), plain);
    size_t carried = 0;
    double largest = 0.0, worst = 0.0;
    for (size_t i = 0; i < LATTICE_N; ++i)
        for (size_t j = i + 1; j < LATTICE_N; ++j) {
            double rsq = 0.0;
            for (int k = 0; k < 3; ++k) {
                double d = x[3 * i + k] - x[3 * j + k];
                const double side = lattice_spacing * (k == 0 ? LATTICE_X : k == 1 ? LATTICE_Y : LATTICE_Z);
                d -= side * floor(d / side + 0.5);
                rsq += d * d;
            }
            if (rsq >= (radius[i] + radius[j]) * (radius[i] + radius[j])) continue;
            double a[3], b[3];
            assert_ok(gran_get_contact_history(plain, (int64_t)i, (int64_t)j, a), plain);
            assert_ok(gran_get_contact_history(touched, (int64_t)i, (int64_t)j, b), touched);
            carried += norm3(a) > 0.0;
            largest = fmax(largest, norm3(a));
            const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
            worst = fmax(worst, norm3(d));
        }
    free(x);
    free(radius);
    print_message("%zu touching pairs with history; largest %.3g, worst difference %.3g\n", carried,
                  largest, worst);
    assert_true(carried > LATTICE_N); /* the reordering had much to carry */
    assert_true(worst <= 1e-9 * largest);
    gran_destroy(plain);
    gran_destroy(touched);
}

/* A pressed periodic lattice sticking as the one above, of n[0] x n[1] x n[2] spheres;
 * every add_every-th cell gets a smaller sphere in its hole (touching none), or, when
 * removing, every id of the given residue modulo remove_every goes. */
typedef struct {
    int n[3];
    int add_every, remove_every, removed_residue;
} grid;
static const double grid_drift[3] = {4.0, 1.5, 0.5};
static int grid_count(const grid *g) { return g->n[0] * g->n[1] * g->n[2]; }
static gran_system *sticking_box(const grid *g) {
    static const double lo[3] = {0, 0, 0};
    static const int periodic[3] = {1, 1, 1};
    const double hi[3] = {g->n[0] * lattice_spacing, g->n[1] * lattice_spacing, g->n[2] * lattice_spacing};
    return make_system(lo, hi, periodic, 1e-4, GRAN_HOOKE_HISTORY, 2e5, 0.0, 10.0, 0);
}
/* The id of the sphere next to sphere id along axis a, wrapped: its face neighbor. */
static int64_t grid_next(const grid *g, int64_t id, int a) {
    int c[3] = {(int)(id % g->n[0]), (int)(id / g->n[0] % g->n[1]), (int)(id / (g->n[0] * g->n[1]))};
    ++c[a];
    int64_t next = 0;
    for (int b = 2; b >= 0; --b) next = next * g->n[b] + c[b] % g->n[b];
    return next;
}

/* The histories of the lattice's face neighbors (the pairs that touch), 3 values for
 * each cell and axis: the pair of the cell and the next one along the axis. */
static double *face_histories(const grid *g, const gran_system *sys) {
    const int64_t count = grid_count(g);
    double *shear = calloc(9 * (size_t)count, sizeof *shear);
    assert_non_null(shear);
    for (int64_t id = 0; id < count; ++id)
        for (int a = 0; a < 3; ++a)
            assert_ok(gran_get_contact_history(sys, id, grid_next(g, id, a), &shear[9 * id + 3 * a]), sys);
    return shear;
}

/* Particles added to the lattice mid-run or taken out of it: the other contacts keep
 * their history where it lies, moved between the pair loop's row blocks, whose size and
 * number change with the particles (RowBlocks: 512 rows, or a 32nd of them). What stays
 * is exactly a fresh system built from the particles' state and the histories read
 * before the change (set with gran_set_contact_history, by ids): the two then step bit
 * for bit alike. A fresh system without the histories steps differently. */
static void lattice_changes_mid_run(const grid *g, int adding) {
    gran_system *sys = sticking_box(g);
    const size_t cells[3] = {(size_t)g->n[0], (size_t)g->n[1], (size_t)g->n[2]};
    const lattice_fill fill = {.spacing = lattice_spacing, .jitter = 0.02, .drift = {4.0, 1.5, 0.5}, .spread = 0.2,
                               .radius = 0.5, .radius_spread = 0.01, .uniform = uniform, .seed = 7};
    add_lattice(sys, cells, &fill);
    assert_ok(gran_step(sys, test_quick() ? 20 : 100), sys);
    double *shear = face_histories(g, sys);

    const int64_t count = grid_count(g);
    int64_t *gone = calloc((size_t)count, sizeof *gone), *renamed = calloc((size_t)count, sizeof *renamed);
    assert_true(gone && renamed);
    size_t removed = 0;
    for (int64_t id = 0; id < count; ++id) {
        const int out = !adding && id % g->remove_every == g->removed_residue;
        renamed[id] = out ? -1 : id - (int64_t)removed;
        if (out) gone[removed++] = id;
    }
    const size_t added = adding ? add_to_lattice_holes(sys, cells, lattice_spacing, 0, (size_t)g->add_every, 0.2, grid_drift) : 0;
    if (!adding) assert_ok(gran_remove_particles(sys, removed, gone), sys);

    /* the fresh systems: the same particles in the same order, one with the histories */
    gran_system *fresh = sticking_box(g), *forgetful = sticking_box(g);
    snapshot now = take_snapshot(sys);
    const size_t lattice_left = (size_t)count - removed;
    double *rho = calloc(now.n, sizeof *rho);
    assert_non_null(rho);
    for (size_t k = 0; k < now.n; ++k) rho[k] = 1.0;
    for (gran_system **t = (gran_system *[]){fresh, forgetful, NULL}; *t; ++t) {
        assert_ok(gran_add_particles(*t, lattice_left, now.x, now.v, now.omega, now.r, rho, NULL), *t);
        if (adding)
            assert_ok(gran_add_particles(*t, added, now.x + 3 * count, now.v + 3 * count, now.omega + 3 * count,
                                         now.r + count, rho, NULL),
                      *t);
    }
    size_t copied = 0;
    for (int64_t id = 0; id < count; ++id)
        for (int a = 0; a < 3; ++a) {
            const double *s = &shear[9 * id + 3 * a];
            const int64_t other = grid_next(g, id, a);
            if (renamed[id] < 0 || renamed[other] < 0 || (s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0)) continue;
            assert_ok(gran_set_contact_history(fresh, renamed[id], renamed[other], s), fresh);
            ++copied;
        }
    print_message("%d spheres, %s %zu: %zu contacts with history\n", (int)count, adding ? "added" : "removed",
                  adding ? added : removed, copied);
    assert_true(copied > lattice_left);

    const int64_t steps = 20;
    assert_ok(gran_step(sys, steps), sys);
    assert_ok(gran_step(fresh, steps), fresh);
    assert_ok(gran_step(forgetful, steps), forgetful);
    snapshot a = take_snapshot(sys), b = take_snapshot(fresh), c = take_snapshot(forgetful);
    const size_t bytes = 3 * now.n * sizeof(double);
    assert_int_equal(a.n, b.n);
    assert_memory_equal(a.x, b.x, bytes);
    assert_memory_equal(a.v, b.v, bytes);
    assert_memory_equal(a.omega, b.omega, bytes);
    assert_memory_equal(a.f, b.f, bytes);
    assert_memory_equal(a.t, b.t, bytes);
    const double forgot = max_rel_diff(c.omega, b.omega, 3 * now.n);
    print_message("without the history, spins differ by %.3g (relative)\n", forgot);
    assert_true(forgot > 1e-3);
    free_snapshot(&now);
    free_snapshot(&a);
    free_snapshot(&b);
    free_snapshot(&c);
    free(shear);
    free(gone);
    free(renamed);
    free(rho);
    gran_destroy(sys);
    gran_destroy(fresh);
    gran_destroy(forgetful);
}

/* Over 16,384 particles, so that the 32 blocks change their size: 17,408 spheres, 1,024
 * added (544 rows a block, then 576) or 1,339 removed (512). */
static const grid large_grid = {{32, 32, 17}, 17, 13, 5};
/* Three blocks of 512 rows: 768 added (five blocks), or every other sphere removed (two). */
static const grid small_grid = {{16, 12, 8}, 2, 2, 1};

static void test_added_particles_leave_history_in_place(void **state) {
    (void)state;
    lattice_changes_mid_run(&large_grid, 1);
    lattice_changes_mid_run(&small_grid, 1);
}

static void test_removed_particles_leave_history_in_place(void **state) {
    (void)state;
    lattice_changes_mid_run(&large_grid, 0);
    lattice_changes_mid_run(&small_grid, 0);
}

/* ---- the rebuild rule ------------------------------------------------------------------ */

/* Touching pairs counted by brute force over all pairs, with minimum images in a fully
 * periodic cubic box of side L: those closer than (Ri + Rj)(1 + margin). */
static size_t overlaps(const gran_system *sys, double L, double margin) {
    const size_t n = gran_count(sys);
    double *x = malloc(3 * n * sizeof *x), *r = malloc(n * sizeof *r);
    assert_ok(gran_get_positions(sys, x, n), sys);
    assert_ok(gran_get_radii(sys, r, n), sys);
    size_t count = 0;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j) {
            double rsq = 0.0;
            for (int a = 0; a < 3; ++a) {
                double d = x[3 * i + a] - x[3 * j + a];
                d -= L * round(d / L);
                rsq += d * d;
            }
            const double cut = (r[i] + r[j]) * (1.0 + margin);
            count += rsq < cut * cut;
        }
    free(x);
    free(r);
    return count;
}

enum { GAS_SIDE = 8 };

/* A dense gas in a periodic cube: spheres of radii 0.40-0.49 on a unit lattice, each
 * moving with drift plus a random velocity of up to 2 per axis; when counter, the layers
 * of odd y move against the drift instead, and every fourth sphere is frozen. Steps it,
 * requires that every step finds exactly the pairs that touch, and returns the number of
 * neighbor-list builds. */
static int64_t gas_builds(const double drift[3], int counter, int steps) {
    const double L = GAS_SIDE, lo[3] = {0, 0, 0}, hi[3] = {L, L, L};
    const int periodic[3] = {1, 1, 1};
    gran_system *sys = make_system(lo, hi, periodic, 2e-4, GRAN_HOOKE_HISTORY, 2e5, 20.0, 0.5, 1);
    assert_ok(gran_set_skin(sys, 0.1), sys);
    const size_t n = GAS_SIDE * GAS_SIDE * GAS_SIDE;
    double *x = calloc(3 * n, sizeof *x), *v = calloc(3 * n, sizeof *v);
    double *r = calloc(n, sizeof *r), *rho = calloc(n, sizeof *rho);
    uint64_t seed = 7;
    for (size_t i = 0; i < n; ++i) {
        const size_t c[3] = {i % GAS_SIDE, (i / GAS_SIDE) % GAS_SIDE, i / (GAS_SIDE * GAS_SIDE)};
        const double sign = counter && c[1] % 2 ? -1.0 : 1.0;
        for (int a = 0; a < 3; ++a) {
            x[3 * i + a] = c[a] + 0.5;
            v[3 * i + a] = sign * drift[a] + 4.0 * (uniform(&seed) - 0.5);
        }
        r[i] = 0.40 + 0.09 * uniform(&seed);
        rho[i] = 1.0;
    }
    assert_ok(gran_add_particles(sys, n, x, v, NULL, r, rho, NULL), sys);
    for (size_t i = 0; counter && i < n; i += 4) assert_ok(gran_set_frozen(sys, (int64_t)i, 1), sys);
    size_t touching = 0;
    for (int s = 0; s < steps; ++s) {
        assert_ok(gran_step(sys, 1), sys);
        const size_t found = gran_contact_count(sys);
        /* (a margin either side, for pairs exactly at contact, rounded otherwise here) */
        assert_true(found >= overlaps(sys, L, -1e-12));
        assert_true(found <= overlaps(sys, L, 1e-12));
        touching += found;
    }
    assert_true(touching > (size_t)steps); /* the gas collides */
    gran_profile profile;
    assert_ok(gran_get_profile(sys, &profile), sys);
    free(x);
    free(v);
    free(r);
    free(rho);
    gran_destroy(sys);
    return profile.neighbor_builds;
}

/* A gas carried along by a common drift: the list is rebuilt when the displacements
 * spread by a skin, not when the drift has carried the particles skin/2; and no contact
 * is missed. The fastest sphere moves at least 43 - 2 sqrt(3), a skin/2 of 0.05 every 6
 * steps. */
static void test_drift_does_not_rebuild(void **state) {
    (void)state;
    const int steps = test_quick() ? 120 : 600;
    const double drift[3] = {40.0, 15.0, 5.0};
    const int64_t builds = gas_builds(drift, 0, steps);
    assert_true(builds >= 2);
    assert_true(builds * 6 * 4 <= steps);
}

/* Streams that cross, over frozen spheres: the displacements spread as fast as the
 * particles move, the list is rebuilt as often as the fastest one needs, and no contact
 * is missed. */
static void test_crossing_streams_miss_no_contact(void **state) {
    (void)state;
    const int steps = test_quick() ? 120 : 600;
    const double drift[3] = {40.0, 0.0, 0.0};
    const int64_t builds = gas_builds(drift, 1, steps);
    assert_true(builds * 8 >= steps); /* a skin of 0.1 closes within 0.1 / (2 x 42 x 2e-4) = 6 steps */
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_history_survives_rebuilds_exactly),
        cmocka_unit_test(test_history_survives_rebuilds_periodic),
        cmocka_unit_test(test_split_steps_bitwise_equal),
        cmocka_unit_test(test_frozen_particle_never_moves),
        cmocka_unit_test(test_frozen_effective_mass),
        cmocka_unit_test(test_setup_does_not_advance_history),
        cmocka_unit_test(test_resetup_keeps_history),
        cmocka_unit_test(test_reordering_keeps_history),
        cmocka_unit_test(test_added_particles_leave_history_in_place),
        cmocka_unit_test(test_removed_particles_leave_history_in_place),
        cmocka_unit_test(test_drift_does_not_rebuild),
        cmocka_unit_test(test_crossing_streams_miss_no_contact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
