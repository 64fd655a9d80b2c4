/* The energy budget (gran_get_energy_budget): its balance
 *   kinetic + elastic + gravitational + dissipated - work = initial + injected
 * over a long pour for every model, and each term against a closed form or an
 * independent measurement: kinetic energies from the velocities, gravitational energy
 * from the displacements, elastic energy from the overlaps, the work of a held force
 * from F . displacement, the work of a wiggled floor from the rise it gives a resting
 * sphere and from the integral of its force over its velocity, the energy of added and
 * removed particles from their velocities. */
#include "support.h"

/* ---- helpers ------------------------------------------------------------------------ */

static uint64_t rng_state;
static double uniform(void) { return splitmix_uniform(&rng_state); }

static double symmetric(double scale) { return scale * (2.0 * uniform() - 1.0); }

static const gran_model MODELS[4] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY,
                                     GRAN_HERTZIAN};

static gran_energy budget(const gran_system *sys) {
    gran_energy e;
    assert_ok(gran_get_energy_budget(sys, &e), sys);
    return e;
}

/* What damping and sliding took: the physical losses, without the timestep's share. */
static double dissipated(const gran_energy *e) {
    return e->dissipated_normal + e->dissipated_tangential + e->dissipated_sliding;
}

/* The energies the balance is measured against. */
static double budget_scale(const gran_energy *e) {
    return fmax(fmax(e->initial, fabs(e->gravitational)),
                fmax(fmax(fabs(e->work_walls), fabs(e->work_external)), fabs(e->injected)));
}

static void print_budget(const char *label, const gran_energy *e) {
    print_message("%s: kinetic %.10g + %.10g, elastic %.6g + %.6g, gravitational %.10g, "
                  "dissipated normal %.10g tangential %.6g sliding %.6g numerical %.6g, work "
                  "walls %.6g external %.6g, injected %.6g, initial %.10g; balance error %.3g "
                  "(%.3g of scale)\n",
                  label, e->kinetic_translational, e->kinetic_rotational, e->elastic_normal,
                  e->elastic_tangential, e->gravitational, e->dissipated_normal,
                  e->dissipated_tangential, e->dissipated_sliding, e->dissipated_numerical,
                  e->work_walls, e->work_external, e->injected, e->initial, e->balance_error,
                  e->balance_error / budget_scale(e));
}

/* The model factor f: reff and dist are Ri Rj/(Ri + Rj) and Ri + Rj for a pair, Ri and
 * 2 Ri for a wall. */
static double model_factor(gran_model model, double delta, double reff, double dist) {
    if (model == GRAN_HERTZ_HISTORY) return sqrt(delta * reff);
    if (model == GRAN_HERTZIAN) return sqrt(delta / dist);
    return 1.0;
}

/* Closed-form energy of the normal spring: the integral of f kn delta over delta, so
 * 1/2 kn delta^2 for Hooke and 2/5 kn sqrt(Reff) delta^(5/2) for gran/hertz/history
 * (2/5 kn delta^(5/2) / sqrt(dist) for gran/hertzian). */
static double normal_energy(gran_model model, double kn, double delta, double reff,
                            double dist) {
    if (model == GRAN_HOOKE || model == GRAN_HOOKE_HISTORY) return 0.5 * kn * delta * delta;
    return 0.4 * kn * model_factor(model, delta, reff, dist) * delta * delta;
}

/* ---- the pour ------------------------------------------------------------------------- */

/* Up to 252 spheres (radius 0.4 to 0.5, 6 x 6 per layer, 7 layers from z = 1) thrown
 * down at 2 onto a floor wall in a box periodic in x and y, with spin, under g = 1. */
enum { PER_LAYER = 36, MAX_POUR = 7 * PER_LAYER };
static const double POUR_LO[3] = {0, 0, 0}, POUR_HI[3] = {8, 8, 40};
static const int POUR_PERIODIC[3] = {1, 1, 0};
static const double POUR_G[3] = {0, 0, -1};
static const double RMIN = 0.4, RMAX = 0.5, THROW = 2.0, TOP_Z = 1.0 + 6 * 1.3;

typedef struct {
    gran_model model;
    double kn, gamma_n, xmu;
    int dampflag;
} law;

/* Hooke: kn = 2e4, gamma_n = 50 (restitution 0.8 for the lightest pair). The Hertz models
 * are scaled by 1 / f at an overlap of 0.01 between the smallest spheres, so that all
 * four laws are about as stiff and as damped. */
static law pour_law(gran_model model, int damped) {
    const double f = model_factor(model, 0.01, 0.5 * RMIN, 2.0 * RMIN);
    law l = {model, 2e4 / f, damped ? 50.0 / f : 0.0, damped ? 0.5 : 1e4, damped};
    return l;
}

/* The shortest contact time among the four laws, for the lightest pair at the fastest
 * impact (the throw plus the fall from the top layer). Hooke: pi / sqrt(kn/meff -
 * gamma_n^2/4). Hertz, F = k delta^(3/2), undamped, from energy conservation:
 * tc = 3.2180 (meff / k)^(2/5) v^(-1/5) (derived in tests/test_collision.c); damping
 * shortens it by a few percent. */
static double pour_dt(void) {
    const double meff = 0.5 * sphere_mass(RMIN, 1.0);
    const double vmax = THROW * 1.1 + sqrt(2.0 * TOP_Z);
    double tc = INFINITY;
    for (int m = 0; m < 4; ++m) {
        const law l = pour_law(MODELS[m], 1);
        double t;
        if (l.model == GRAN_HOOKE || l.model == GRAN_HOOKE_HISTORY)
            t = M_PI / sqrt(l.kn / meff - 0.25 * l.gamma_n * l.gamma_n);
        else {
            const double k = l.kn * model_factor(l.model, 1.0, 0.5 * RMIN, 2.0 * RMIN);
            t = 3.2180 * pow(meff / k, 0.4) * pow(vmax, -0.2);
        }
        tc = fmin(tc, t);
    }
    return tc / 50.0;
}

typedef struct {
    size_t n;
    double x[3 * MAX_POUR], v[3 * MAX_POUR], w[3 * MAX_POUR], r[MAX_POUR], rho[MAX_POUR];
} pour_state;

static gran_system *pour_system(const law *l, size_t n, double dt, pour_state *s) {
    gran_system *sys = make_system(POUR_LO, POUR_HI, POUR_PERIODIC, dt, l->model, l->kn,
                                   l->gamma_n, l->xmu, l->dampflag);
    assert_true(n <= MAX_POUR);
    s->n = n;
    rng_state = 31;
    for (size_t i = 0; i < n; ++i) {
        const size_t k = i % PER_LAYER, layer = i / PER_LAYER;
        s->x[3 * i] = (k % 6 + 0.5) * (8.0 / 6.0) + symmetric(0.1);
        s->x[3 * i + 1] = (k / 6 + 0.5) * (8.0 / 6.0) + symmetric(0.1);
        s->x[3 * i + 2] = 1.0 + 1.3 * layer;
        s->v[3 * i] = symmetric(0.2);
        s->v[3 * i + 1] = symmetric(0.2);
        s->v[3 * i + 2] = -THROW + symmetric(0.2);
        for (int d = 0; d < 3; ++d) s->w[3 * i + d] = symmetric(1.0);
        s->r[i] = RMIN + (RMAX - RMIN) * uniform();
        s->rho[i] = 1.0;
    }
    assert_ok(gran_add_particles(sys, n, s->x, s->v, s->w, s->r, s->rho, NULL), sys);
    assert_ok(gran_set_gravity(sys, POUR_G), sys);
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, NULL), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    return sys;
}

/* Kinetic energy of the given state: sum 1/2 m v^2 + 1/2 (2/5 m r^2) omega^2. */
static double state_kinetic(const pour_state *s) {
    double e = 0.0;
    for (size_t i = 0; i < s->n; ++i) {
        const double m = sphere_mass(s->r[i], s->rho[i]);
        e += 0.5 * m * dot3(&s->v[3 * i], &s->v[3 * i]) +
             0.2 * m * s->r[i] * s->r[i] * dot3(&s->w[3 * i], &s->w[3 * i]);
    }
    return e;
}

/* -sum m g . (x - x_start) from the unwrapped positions. */
static double released_gravity(const gran_system *sys, const pour_state *s) {
    snapshot now = take_snapshot(sys);
    double e = 0.0;
    for (size_t i = 0; i < s->n; ++i)
        for (int d = 0; d < 3; ++d) {
            const double len = POUR_HI[d] - POUR_LO[d];
            const double x = now.x[3 * i + d] + now.image[3 * i + d] * len;
            e -= now.m[i] * POUR_G[d] * (x - s->x[3 * i + d]);
        }
    free_snapshot(&now);
    return e;
}

/* Sum of the closed-form spring energies over the contact records. */
static double records_normal_energy(const gran_system *sys, const law *l) {
    size_t count = 0, n = gran_count(sys);
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    gran_contact *c = calloc(count + 1, sizeof *c);
    double *r = malloc(n * sizeof(double)), e = 0.0;
    assert_ok(gran_get_contacts(sys, c, count, &count), sys);
    assert_ok(gran_get_radii(sys, r, n), sys);
    for (size_t k = 0; k < count; ++k) {
        const double ri = r[c[k].i];
        if (c[k].kind == GRAN_CONTACT_PARTICLE) {
            const double rj = r[c[k].j];
            e += normal_energy(l->model, l->kn, c[k].overlap, ri * rj / (ri + rj), ri + rj);
        } else {
            e += normal_energy(l->model, l->kn, c[k].overlap, ri, 2.0 * ri);
        }
    }
    free(c);
    free(r);
    return e;
}

static const char *const LOSS_NAMES[3] = {"dissipated_normal", "dissipated_tangential",
                                          "dissipated_sliding"};

typedef struct {
    double worst_balance; /* max |balance_error| / max(initial, |gravitational|) */
    double lowest[3];     /* per dissipation term: most negative value / scale, ... */
    long lowest_at[3];    /* ... at this step */
    double drop[3];       /* largest decrease between chunks / scale, ... */
    long drop_at[3];      /* ... ending at this step */
    gran_energy end;
} pour_result;

/* Steps the pour in chunks, watching the dissipation terms after each and the balance at
 * every checkpoint. */
static pour_result run_pour(gran_system *sys, const char *name, long steps, long chunk,
                            long checkpoint) {
    pour_result res;
    memset(&res, 0, sizeof res);
    double prev[3] = {0.0, 0.0, 0.0};
    for (long done = 0; done < steps; done += chunk) {
        assert_ok(gran_step(sys, chunk), sys);
        const gran_energy e = budget(sys);
        const double scale = fmax(e.initial, fabs(e.gravitational));
        const double now[3] = {e.dissipated_normal, e.dissipated_tangential,
                               e.dissipated_sliding};
        for (int k = 0; k < 3; ++k) {
            if (now[k] / scale < res.lowest[k]) {
                res.lowest[k] = now[k] / scale;
                res.lowest_at[k] = done + chunk;
            }
            if ((prev[k] - now[k]) / scale > res.drop[k]) {
                res.drop[k] = (prev[k] - now[k]) / scale;
                res.drop_at[k] = done + chunk;
            }
            prev[k] = now[k];
        }
        if ((done + chunk) % checkpoint == 0 || done + chunk >= steps) {
            char label[96];
            snprintf(label, sizeof label, "%-18s step %6ld", name, done + chunk);
            print_budget(label, &e);
            res.worst_balance = fmax(res.worst_balance, fabs(e.balance_error) / scale);
        }
        res.end = e;
    }
    return res;
}

/* The bar: for every model, over a 100,000-step pour-and-settle run at dt =
 * tc/50 with damping and friction, |balance_error| <= 1e-6 max(initial, |gravitational|)
 * at every checkpoint; the damping terms >= 0 and nondecreasing to rounding (1e-12 of
 * the scale). Sliding is let fall by up to 1e-4 of the scale: LAMMPS's Coulomb rescale,
 * s' = ratio (s + m gamma_t v / kt) - m gamma_t v / kt, can put energy back into the
 * spring (docs/energy.md; measured: at most 3e-5). The terms are checked independently at the end: initial against
 * the thrown kinetic energy, gravitational against the displacements (1e-10: it sums
 * m g dz over hundreds of particles), kinetic against gran_get_energy, elastic against
 * the closed forms summed over the contact records. All models run before any is
 * asserted, so that a failure shows every model's figures. */
static void test_pour_balance_all_models(void **state) {
    (void)state;
    const int quick = test_quick();
    const size_t n = quick ? PER_LAYER : MAX_POUR;
    const long steps = quick ? 4000 : 100000, chunk = quick ? 500 : 1000;
    const long checkpoint = quick ? 2000 : 10000;
    const double dt = pour_dt();
    pour_result res[4];
    double thrown[4], settled[4], elastic[4], grav[4], trans[4], rot[4];
    static pour_state s;
    print_message("pour: %zu spheres, %ld steps of dt %.4g (tc/50 of the stiffest law)\n", n,
                  steps, dt);
    for (int m = 0; m < 4; ++m) {
        const law l = pour_law(MODELS[m], 1);
        gran_system *sys = pour_system(&l, n, dt, &s);
        thrown[m] = state_kinetic(&s);
        res[m] = run_pour(sys, gran_model_name(MODELS[m]), steps, chunk, checkpoint);
        assert_ok(gran_get_energy(sys, &trans[m], &rot[m]), sys);
        grav[m] = released_gravity(sys, &s);
        elastic[m] = records_normal_energy(sys, &l);
        settled[m] = (res[m].end.kinetic_translational + res[m].end.kinetic_rotational) /
                     (res[m].end.initial - res[m].end.gravitational);
        print_message("%-18s worst balance error %.3g of max(initial, |gravitational|); "
                      "gravitational energy released %.6g, initial %.6g; kinetic left %.3g "
                      "of the energy in\n",
                      gran_model_name(MODELS[m]), res[m].worst_balance,
                      -res[m].end.gravitational, res[m].end.initial, settled[m]);
        for (int k = 0; k < 3; ++k)
            print_message("%-18s %-21s lowest %.3g of the scale (step %ld), largest drop "
                          "%.3g (step %ld)\n", gran_model_name(MODELS[m]), LOSS_NAMES[k],
                          res[m].lowest[k], res[m].lowest_at[k], res[m].drop[k],
                          res[m].drop_at[k]);
        gran_destroy(sys);
    }
    for (int m = 0; m < 4; ++m) {
        const gran_energy *e = &res[m].end;
        const double scale = fmax(e->initial, fabs(e->gravitational));
        assert_true(fabs(e->initial - thrown[m]) <= 1e-12 * thrown[m]);
        assert_true(fabs(e->gravitational - grav[m]) <= 1e-10 * scale);
        assert_true(fabs(e->kinetic_translational - trans[m]) <= 1e-12 * scale);
        assert_true(fabs(e->kinetic_rotational - rot[m]) <= 1e-12 * scale);
        assert_true(fabs(e->elastic_normal - elastic[m]) <= 1e-10 * fmax(elastic[m], 1e-300));
        assert_true(e->work_walls == 0.0 && e->work_external == 0.0 && e->injected == 0.0);
        /* the run poured and settled: the particles fell, and little motion is left */
        assert_true(e->gravitational < 0.0);
        if (!quick) assert_true(settled[m] < 0.01);
        for (int k = 0; k < 3; ++k)
            if (!(res[m].lowest[k] >= -1e-12 && res[m].drop[k] <= 1e-12))
                fail_msg("%s: %s fell to %.3g of the scale (step %ld) and dropped by %.3g "
                         "(step %ld); it must be >= 0 and nondecreasing",
                         gran_model_name(MODELS[m]), LOSS_NAMES[k], res[m].lowest[k],
                         res[m].lowest_at[k], res[m].drop[k], res[m].drop_at[k]);
        if (!(res[m].worst_balance <= 1e-6))
            fail_msg("%s: balance error %.3g of max(initial, |gravitational|) exceeds 1e-6",
                     gran_model_name(MODELS[m]), res[m].worst_balance);
    }
}

/* Without damping (gamma_n = 0, dampflag 0) nothing is lost to damping.
 *
 * With friction too strong to slide (the tangential springs on), the damping losses are
 * 0 to rounding and the balance closes to the bar (1e-6). Sliding is not quite 0: a
 * history spring whose contact opens with s != 0 lets its energy 1/2 kt |s|^2 go, which
 * the budget books as sliding for gran/hooke/history (as the Coulomb cap xmu |Fn| -> 0
 * would in continuous time); it must be >= 0. For the Hertz models 1/2 f kt |s|^2 also
 * changes with f(delta) at fixed s without any work being done, which lands in
 * dissipated_numerical. So kinetic + elastic + gravitational is not a conserved quantity
 * of the contact law with tangential springs, even as dt -> 0 (measured on this scene:
 * 1e-5 to 4e-5 of the energy for the Hertz models, at dt = tc/800 and tc/3200 alike).
 * So conservation proper is checked with the normal springs alone (kt = 0), whose laws
 * have potentials: at dt = tc/800 kinetic + elastic + gravitational keeps its initial value
 * to the bar, 1e-6 of the energy, and drifts less than at tc/50 (velocity Verlet
 * converges as dt^2). */
typedef struct {
    double drift;  /* largest |kinetic + elastic + gravitational - initial| / scale */
    double losses; /* largest |damping losses| / scale */
    double sliding; /* lowest dissipated_sliding / scale */
    double balance; /* largest |balance_error| / scale */
    size_t touching; /* contact records seen, summed over the checks */
} undamped_result;

static undamped_result run_undamped(const law *l, int springs, size_t n, double dt,
                                    double duration) {
    static pour_state s;
    gran_system *sys = pour_system(l, n, dt, &s);
    if (!springs) assert_ok(gran_set_tangential(sys, 0.0, 0.0), sys);
    undamped_result res = {0.0, 0.0, 0.0, 0.0, 0};
    const long steps = (long)(duration / dt + 0.5), chunk = steps / 20;
    for (long done = 0; done + chunk <= steps; done += chunk) {
        size_t count = 0;
        assert_ok(gran_step(sys, chunk), sys);
        const gran_energy e = budget(sys);
        assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
        res.touching += count;
        const double scale = fmax(e.initial, fabs(e.gravitational));
        const double total = e.kinetic_translational + e.kinetic_rotational +
                             e.elastic_normal + e.elastic_tangential + e.gravitational;
        res.drift = fmax(res.drift, fabs(total - e.initial) / scale);
        res.losses = fmax(res.losses, fabs(e.dissipated_normal + e.dissipated_tangential) / scale);
        res.sliding = fmin(res.sliding, e.dissipated_sliding / scale);
        res.balance = fmax(res.balance, fabs(e.balance_error) / scale);
    }
    gran_destroy(sys);
    return res;
}

static void test_undamped_conserves(void **state) {
    (void)state;
    const int quick = test_quick();
    const size_t n = PER_LAYER * (quick ? 1 : 2);
    const double duration = quick ? 0.4 : 1.0, dt = pour_dt(), refine = quick ? 4.0 : 16.0;
    undamped_result friction[4], coarse[4], fine[4];
    for (int m = 0; m < 4; ++m) {
        const law l = pour_law(MODELS[m], 0);
        friction[m] = run_undamped(&l, 1, n, dt, duration);
        coarse[m] = run_undamped(&l, 0, n, dt, duration);
        fine[m] = run_undamped(&l, 0, n, dt / refine, duration);
        print_message("%-18s undamped, friction on: losses %.3g, balance %.3g, drift of "
                      "kinetic + elastic + gravitational %.3g; normal springs only: drift "
                      "%.3g at tc/50, %.3g at tc/%.0f\n",
                      gran_model_name(MODELS[m]), friction[m].losses, friction[m].balance,
                      friction[m].drift, coarse[m].drift, fine[m].drift, 50.0 * refine);
    }
    for (int m = 0; m < 4; ++m) {
        assert_true(friction[m].touching > 0 && fine[m].touching > 0); /* they collided */
        assert_true(friction[m].losses <= 1e-12 && coarse[m].losses <= 1e-12);
        assert_true(friction[m].sliding >= -1e-12 && coarse[m].sliding >= -1e-12);
        assert_true(friction[m].balance <= 1e-6 && fine[m].balance <= 1e-6);
        assert_true(fine[m].drift < coarse[m].drift);
        if (!quick && !(fine[m].drift <= 1e-6))
            fail_msg("%s undamped: energy drift %.3g at tc/%.0f exceeds 1e-6",
                     gran_model_name(MODELS[m]), fine[m].drift, 50.0 * refine);
    }
}

/* ---- closed forms for one contact --------------------------------------------------------- */

/* Two unequal spheres (0.5, 0.3) overlapping by 0.01 at rest, and a sphere of 0.4 pressed
 * 0.01 into a floor, each alone in a closed box with no gravity. E0 is the spring energy
 * of the initial overlap; after a step the budget's elastic_normal is the closed form at
 * the overlap the positions show then. With a shear history s given to the pair (and
 * friction too strong to cap it), elastic_tangential is 1/2 f kt |s|^2 with the history
 * read back after the step (kt = 2/7 kn). Rounding only: 1e-12 relative. */
static double pair_overlap(const gran_system *sys, const double *r) {
    double x[6];
    assert_ok(gran_get_positions(sys, x, 2), sys);
    const double d[3] = {x[0] - x[3], x[1] - x[4], x[2] - x[5]};
    return r[0] + r[1] - sqrt(dot3(d, d));
}

static void assert_close(double measured, double expected, double rel, const char *what) {
    if (!(fabs(measured - expected) <= rel * fabs(expected)))
        fail_msg("%s = %.17g, expected %.17g (relative error %.3g > %.3g)", what, measured,
                 expected, fabs(measured - expected) / fabs(expected), rel);
}

static void test_elastic_closed_forms(void **state) {
    (void)state;
    static const double lo[3] = {-5, -5, 0}, hi[3] = {5, 5, 5};
    static const int closed[3] = {0, 0, 0};
    const double kn = 2e4, delta0 = 0.01, r[2] = {0.5, 0.3}, rho[2] = {1.0, 2.0};
    const double reff = r[0] * r[1] / (r[0] + r[1]), dist = r[0] + r[1];
    for (int m = 0; m < 4; ++m) {
        const gran_model model = MODELS[m];
        /* the pair */
        gran_system *sys = make_system(lo, hi, closed, 1e-4, model, kn, 0.0, 1e4, 0);
        const double x[6] = {0, 0, 2, dist - delta0, 0, 2};
        assert_ok(gran_add_particles(sys, 2, x, NULL, NULL, r, rho, NULL), sys);
        const double s[3] = {0.0, 2e-3, -1e-3};
        if (model != GRAN_HOOKE) assert_ok(gran_set_contact_history(sys, 0, 1, s), sys);
        assert_ok(gran_track_contacts(sys, 1), sys);
        assert_ok(gran_step(sys, 1), sys);
        gran_energy e = budget(sys);
        const double delta = pair_overlap(sys, r);
        assert_true(delta < delta0 && delta > 0.9 * delta0); /* the spheres began to part */
        const double f = model_factor(model, delta, reff, dist);
        const double f0 = model_factor(model, delta0, reff, dist), kt = 2.0 / 7.0 * kn;
        /* the history set was there at the start, tangential to the normal (x) */
        const double initial = normal_energy(model, kn, delta0, reff, dist) +
                               (model == GRAN_HOOKE ? 0.0 : 0.5 * f0 * kt * dot3(s, s));
        print_message("%-18s pair: elastic normal %.15g (closed form %.15g), initial %.15g "
                      "(%.15g), tangential %.6g\n", gran_model_name(model), e.elastic_normal,
                      normal_energy(model, kn, delta, reff, dist), e.initial, initial,
                      e.elastic_tangential);
        assert_close(e.elastic_normal, normal_energy(model, kn, delta, reff, dist), 1e-12,
                     "elastic_normal");
        assert_close(e.initial, initial, 1e-12, "initial");
        if (model == GRAN_HOOKE) {
            assert_true(e.elastic_tangential == 0.0);
        } else {
            double now[3];
            assert_ok(gran_get_contact_history(sys, 0, 1, now), sys);
            assert_close(e.elastic_tangential, 0.5 * f * kt * dot3(now, now), 1e-12,
                         "elastic_tangential");
        }
        gran_destroy(sys);

        /* the wall: Reff is the sphere's radius, dist its diameter */
        sys = make_system(lo, hi, closed, 1e-4, model, kn, 0.0, 1e4, 0);
        const double xw[3] = {0, 0, 0.4 - delta0}, rw = 0.4;
        assert_ok(gran_add_particles(sys, 1, xw, NULL, NULL, &rw, rho, NULL), sys);
        assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, NULL), sys);
        assert_ok(gran_track_contacts(sys, 1), sys);
        assert_ok(gran_step(sys, 1), sys);
        double z[3];
        assert_ok(gran_get_positions(sys, z, 1), sys);
        e = budget(sys);
        assert_close(e.initial, normal_energy(model, kn, delta0, rw, 2.0 * rw), 1e-12,
                     "wall initial");
        assert_close(e.elastic_normal, normal_energy(model, kn, rw - z[2], rw, 2.0 * rw),
                     1e-12, "wall elastic_normal");
        gran_destroy(sys);
    }
}

/* ---- work and injection ----------------------------------------------------------------- */

/* A sphere resting on a floor that is then wiggled up and down, A (1 - cos(2 pi t / T)),
 * with A (2 pi / T)^2 = 0.49 g, so that it rides along. At t = T/2 the floor stands 2A
 * higher and at rest; so does the sphere, up to a small ringing, so the walls' work less
 * the dissipation is its rise in potential energy, 2 m g A, to about 1% (the ringing and
 * the change of the spring's energy are far smaller). Independently, the walls' work is
 * the integral of the floor's force on the sphere times the floor's velocity, summed here
 * step by step from gran_get_wall_force and gran_get_wall_motion; that rectangle rule is
 * first order in dt/T = 1e-4, so it must agree to 1e-3. The balance closes to 1e-6. */
static void test_wiggled_floor_work(void **state) {
    (void)state;
    static const double lo[3] = {-3, -3, -1}, hi[3] = {3, 3, 5}, g[3] = {0, 0, -1};
    static const int closed[3] = {0, 0, 0};
    const double kn = 2e4, gamma_n = 50.0, radius = 0.5, rho = 1.0, amp = 0.05;
    const double period = 2.0, dt = 2.5e-4;
    const double mass = sphere_mass(radius, rho);
    gran_system *sys = make_system(lo, hi, closed, dt, GRAN_HOOKE_HISTORY, kn, gamma_n, 0.5, 1);
    const double x[3] = {0.0, 0.0, radius - mass / kn}; /* at its static overlap */
    int wall = -1;
    assert_ok(gran_add_particles(sys, 1, x, NULL, NULL, &radius, &rho, NULL), sys);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, &wall), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_set_wall_wiggle(sys, wall, 2, amp, period), sys);
    const long steps = (long)(0.5 * period / dt + 0.5);
    double riemann = 0.0;
    for (long k = 0; k < steps; ++k) {
        assert_ok(gran_step(sys, 1), sys);
        double fw[3], vw[3];
        assert_ok(gran_get_wall_force(sys, wall, fw), sys);
        assert_ok(gran_get_wall_motion(sys, wall, NULL, vw), sys);
        riemann -= dot3(fw, vw) * dt; /* the floor pushes the sphere with -fw */
    }
    const gran_energy e = budget(sys);
    print_budget("wiggled floor", &e);
    const double rise = 2.0 * mass * 1.0 * amp;
    const double lost = dissipated(&e) + e.dissipated_numerical;
    print_message("wiggled floor: work %.10g, minus dissipation %.10g, 2 m g A %.10g, "
                  "step-by-step integral %.10g\n", e.work_walls, e.work_walls - lost, rise,
                  riemann);
    assert_close(e.work_walls - lost, rise, 0.01, "wall work less dissipation");
    assert_close(e.work_walls, riemann, 1e-3, "wall work");
    assert_true(fabs(e.balance_error) <= 1e-6 * budget_scale(&e));
    gran_destroy(sys);
}

/* A held force F and torque T on a free sphere (no gravity, no contacts): velocity Verlet
 * integrates a constant force exactly, and its kinetic energy grows by exactly
 * F . displacement + T . rotation, where the rotation from rest is T t^2 / (2 I). So
 * work_external = F . (x - x0) + |T|^2 t^2 / (2 I), to rounding (1e-12), and equals the
 * kinetic energy gained; the balance closes. */
static void test_external_work(void **state) {
    (void)state;
    static const double lo[3] = {-50, -50, -50}, hi[3] = {50, 50, 50};
    static const int closed[3] = {0, 0, 0};
    const double radius = 0.5, rho = 1.3, dt = 1e-3, v0[3] = {0.5, -0.2, 0.1};
    const double f[3] = {0.2, 0.1, -0.3}, t[3] = {0.01, -0.02, 0.005}, x0[3] = {0, 0, 0};
    const long steps = test_quick() ? 500 : 5000;
    gran_system *sys = make_system(lo, hi, closed, dt, GRAN_HOOKE_HISTORY, 2e4, 20.0, 0.5, 1);
    assert_ok(gran_add_particles(sys, 1, x0, v0, NULL, &radius, &rho, NULL), sys);
    assert_ok(gran_set_external(sys, f, t, 1), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_step(sys, steps), sys);
    const gran_energy e = budget(sys);
    double x[3], ktrans, krot;
    assert_ok(gran_get_positions(sys, x, 1), sys);
    assert_ok(gran_get_energy(sys, &ktrans, &krot), sys);
    const double mass = sphere_mass(radius, rho), inertia = 0.4 * mass * radius * radius;
    const double elapsed = steps * dt;
    const double expect = f[0] * (x[0] - x0[0]) + f[1] * (x[1] - x0[1]) +
                          f[2] * (x[2] - x0[2]) +
                          dot3(t, t) * elapsed * elapsed / (2.0 * inertia);
    print_budget("held force", &e);
    print_message("held force: work %.15g, F . dx + T . dtheta = %.15g\n", e.work_external,
                  expect);
    assert_close(e.work_external, expect, 1e-12, "work_external");
    assert_close(e.work_external, ktrans + krot - 0.5 * mass * dot3(v0, v0), 1e-12,
                 "kinetic energy gained");
    assert_true(fabs(e.balance_error) <= 1e-12 * budget_scale(&e));
    gran_destroy(sys);
}

/* Particles added, removed, or given new velocities between steps bring or take their
 * kinetic energy: `injected` changes by exactly that (to rounding), and the balance keeps
 * closing, also when the first call after a change is refused. Free spheres, no
 * gravity, so nothing else changes. */
static void test_injected(void **state) {
    (void)state;
    static const double lo[3] = {-20, -20, -20}, hi[3] = {20, 20, 20};
    static const int closed[3] = {0, 0, 0};
    const double x0[3] = {-5, 0, 0}, v0[3] = {0.3, 0, 0}, radius = 0.5, rho = 1.0;
    gran_system *sys = make_system(lo, hi, closed, 1e-3, GRAN_HOOKE_HISTORY, 2e4, 20.0, 0.5, 1);
    assert_ok(gran_add_particles(sys, 1, x0, v0, NULL, &radius, &rho, NULL), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_step(sys, 100), sys);
    gran_energy e = budget(sys);
    const double mass = sphere_mass(radius, rho);
    assert_close(e.initial, 0.5 * mass * dot3(v0, v0), 1e-12, "initial");
    assert_true(e.injected == 0.0);

    /* add one, moving and spinning, far from the first */
    const double x1[3] = {5, 5, 5}, v1[3] = {0, -1.5, 0.5}, w1[3] = {2, 0, 1}, r1 = 0.4;
    assert_ok(gran_add_particles(sys, 1, x1, v1, w1, &r1, &rho, NULL), sys);
    assert_ok(gran_step(sys, 10), sys);
    e = budget(sys);
    const double m1 = sphere_mass(r1, rho);
    const double added = 0.5 * m1 * dot3(v1, v1) + 0.2 * m1 * r1 * r1 * dot3(w1, w1);
    print_budget("added", &e);
    assert_close(e.injected, added, 1e-12, "injected after adding");
    assert_true(fabs(e.balance_error) <= 1e-12 * budget_scale(&e));

    /* remove the first: its kinetic energy leaves */
    const int64_t first = 0;
    assert_ok(gran_remove_particles(sys, 1, &first), sys);
    assert_ok(gran_step(sys, 10), sys);
    e = budget(sys);
    print_budget("removed", &e);
    assert_close(e.injected, added - 0.5 * mass * dot3(v0, v0), 1e-12, "injected after removal");
    assert_true(fabs(e.balance_error) <= 1e-12 * budget_scale(&e));

    /* set the survivor's velocity: the change of its kinetic energy comes in */
    const double v2[3] = {1.0, 1.0, 1.0};
    assert_ok(gran_set_velocities(sys, v2, 1), sys);
    assert_ok(gran_step(sys, 10), sys);
    e = budget(sys);
    print_budget("velocity set", &e);
    assert_close(e.injected,
                 added - 0.5 * mass * dot3(v0, v0) + 0.5 * m1 * (dot3(v2, v2) - dot3(v1, v1)),
                 1e-12, "injected after setting velocities");
    assert_close(e.kinetic_rotational, 0.2 * m1 * r1 * r1 * dot3(w1, w1), 1e-12, "rotational");
    assert_true(fabs(e.balance_error) <= 1e-12 * budget_scale(&e));

    /* a velocity too fast for the timestep: the refused call changes nothing, and the
       change still comes in at the call that then steps */
    const double before_fast = e.injected, v3[3] = {300.0, 0.0, 0.0};
    assert_ok(gran_set_velocities(sys, v3, 1), sys);
    assert_status_msg(gran_step(sys, 10), GRAN_ERR_UNSTABLE, sys, "smaller timestep");
    assert_ok(gran_set_timestep(sys, 1e-6), sys);
    assert_ok(gran_step(sys, 10), sys);
    e = budget(sys);
    print_budget("refused, then stepped", &e);
    assert_close(e.injected - before_fast, 0.5 * m1 * (dot3(v3, v3) - dot3(v2, v2)), 1e-12,
                 "injected after a refused step");
    assert_true(fabs(e.balance_error) <= 1e-12 * budget_scale(&e));
    gran_destroy(sys);
}

/* The budget needs tracking, and a force evaluation since it was turned on; turning it
 * off and on starts afresh (E0 is then the kinetic energy at that point). */
static void test_budget_state(void **state) {
    (void)state;
    static const double lo[3] = {-20, -20, -20}, hi[3] = {20, 20, 20};
    static const int closed[3] = {0, 0, 0};
    const double x0[3] = {0, 0, 0}, v0[3] = {0.3, 0, 0}, f[3] = {0.1, 0, 0}, radius = 0.5;
    const double rho = 1.0;
    gran_system *sys = make_system(lo, hi, closed, 1e-3, GRAN_HOOKE_HISTORY, 2e4, 20.0, 0.5, 1);
    assert_ok(gran_add_particles(sys, 1, x0, v0, NULL, &radius, &rho, NULL), sys);
    gran_energy e;
    assert_status_msg(gran_get_energy_budget(sys, &e), GRAN_ERR_STATE, sys,
                      "gran_track_contacts");
    assert_ok(gran_step(sys, 10), sys);
    assert_status_msg(gran_get_energy_budget(sys, &e), GRAN_ERR_STATE, sys,
                      "gran_track_contacts");
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_status_msg(gran_get_energy_budget(sys, &e), GRAN_ERR_STATE, sys, "force evaluation");
    assert_ok(gran_set_external(sys, f, NULL, 1), sys);
    assert_ok(gran_step(sys, 10), sys);
    snapshot before = take_snapshot(sys);
    assert_status_msg(gran_get_energy_budget(sys, NULL), GRAN_ERR_INVALID, sys, "e");
    assert_status_msg(gran_get_energy_budget(NULL, &e), GRAN_ERR_INVALID, NULL, "NULL");
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    e = budget(sys);
    assert_true(e.work_external > 0.0);

    /* off and on again: a fresh budget from the current kinetic energy */
    assert_ok(gran_track_contacts(sys, 0), sys);
    assert_status_msg(gran_get_energy_budget(sys, &e), GRAN_ERR_STATE, sys,
                      "gran_track_contacts");
    assert_ok(gran_clear_external(sys), sys);
    double ktrans, krot;
    assert_ok(gran_get_energy(sys, &ktrans, &krot), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_step(sys, 10), sys);
    e = budget(sys);
    assert_close(e.initial, ktrans + krot, 1e-12, "initial after restart");
    assert_true(e.work_external == 0.0 && e.injected == 0.0 && dissipated(&e) == 0.0 &&
                e.dissipated_numerical == 0.0);
    gran_destroy(sys);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_budget_state),
        cmocka_unit_test(test_elastic_closed_forms),
        cmocka_unit_test(test_external_work),
        cmocka_unit_test(test_injected),
        cmocka_unit_test(test_wiggled_floor_work),
        cmocka_unit_test(test_undamped_conserves),
        cmocka_unit_test(test_pour_balance_all_models),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
