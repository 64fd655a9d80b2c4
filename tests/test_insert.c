/* Random insertion, removal and particle types ("Insertion, removal and types" in
 * include/gran.h), against their contracts.
 *
 * Insertion is checked geometrically, sphere by sphere and pair by pair (O(n^2), for a few
 * thousand spheres): inside the region and the box, clear of walls, of each other and of
 * the particles already there (minimum image on periodic axes); radii against the moments
 * of the uniform distribution; the packing reached when the region fills against random
 * sequential adsorption (RSA).
 * Removal is checked against systems that never had the removed particles, bit for bit:
 * the survivors keep their ids, state and contact history, the removed ones leave nothing.
 *
 * Everything a test allocates hangs off its fixture and is released in the teardown, which
 * cmocka runs even after a failed assertion, so the suite stays leak-free under Valgrind. */
#include "support.h"

/* ------------------------------------------------------------------------------------ */
/* Fixture */

enum { MAX_SYSTEMS = 4, MAX_BUFFERS = 64, MAX_STATES = 4 };

/* Everything observable about the particles: the snapshot plus ids, types and flags. */
typedef struct {
    int valid;
    snapshot s;
    int64_t *id;
    int32_t *type;
    int *frozen;
} state;

typedef struct {
    gran_system *sys[MAX_SYSTEMS];
    size_t nsys;
    void *buf[MAX_BUFFERS];
    size_t nbuf;
    state st[MAX_STATES];
    char message[1024]; /* of the last call assert_rejected saw fail */
} fixture;

/* State slots: a test reads a system into one of these, overwriting what was there. */
enum { BEFORE = 0, AFTER = 1, SLOT_A = 2, SLOT_B = 3 };

static void free_state(state *st) {
    if (!st->valid) return;
    free_snapshot(&st->s);
    free(st->id);
    free(st->type);
    free(st->frozen);
    st->valid = 0;
}

static int setup(void **state_) {
    fixture *f = calloc(1, sizeof *f);
    *state_ = f;
    return f ? 0 : -1;
}

static int teardown(void **state_) {
    fixture *f = *state_;
    size_t k;
    for (k = 0; k < f->nsys; ++k) gran_destroy(f->sys[k]);
    for (k = 0; k < f->nbuf; ++k) free(f->buf[k]);
    for (k = 0; k < MAX_STATES; ++k) free_state(&f->st[k]);
    free(f);
    return 0;
}

/* A zeroed buffer of count elements, freed in the teardown. */
static void *scratch(fixture *f, size_t count, size_t size) {
    void *p;
    assert_true(f->nbuf < MAX_BUFFERS);
    p = calloc(count ? count : 1, size);
    assert_non_null(p);
    f->buf[f->nbuf++] = p;
    return p;
}

/* The contact law of examples/c/pour.c: t_c = 0.037 for two unit spheres, dt = t_c/74. */
static const double DT = 5e-4, KN = 2000.0, GAMMA_N = 50.0, XMU = 0.5;
static const int CLOSED[3] = {0, 0, 0};

static gran_system *new_system(fixture *f, const double lo[3], const double hi[3],
                               const int periodic[3]) {
    assert_true(f->nsys < MAX_SYSTEMS);
    f->sys[f->nsys] = make_system(lo, hi, periodic, DT, GRAN_HOOKE_HISTORY, KN, GAMMA_N, XMU, 1);
    return f->sys[f->nsys++];
}

static state *read_state(fixture *f, int slot, const gran_system *sys) {
    state *st = &f->st[slot];
    size_t n, cap, k;
    free_state(st);
    st->s = take_snapshot(sys);
    n = st->s.n;
    cap = n ? n : 1;
    st->id = calloc(cap, sizeof *st->id);
    st->type = calloc(cap, sizeof *st->type);
    st->frozen = calloc(cap, sizeof *st->frozen);
    st->valid = 1;
    assert_true(st->id && st->type && st->frozen);
    assert_ok(gran_get_ids(sys, st->id, cap), sys);
    assert_ok(gran_get_types(sys, st->type, cap), sys);
    for (k = 0; k < n; ++k) assert_ok(gran_get_frozen(sys, st->id[k], &st->frozen[k]), sys);
    return st;
}

static void assert_states_identical(const state *a, const state *b) {
    assert_snapshots_identical(&a->s, &b->s);
    assert_memory_equal(a->id, b->id, a->s.n * sizeof *a->id + (a->s.n == 0));
    assert_memory_equal(a->type, b->type, a->s.n * sizeof *a->type + (a->s.n == 0));
    assert_memory_equal(a->frozen, b->frozen, a->s.n * sizeof *a->frozen + (a->s.n == 0));
}

/* The same particles in the same physical state, bit for bit, where the step counters,
 * the ids and the periodic image counts may differ by construction. */
static void assert_same_particles(const state *a, const state *b) {
    size_t n = a->s.n, v = 3 * n * sizeof(double);
    assert_int_equal(n, b->s.n);
    assert_memory_equal(a->s.x, b->s.x, v + (n == 0));
    assert_memory_equal(a->s.v, b->s.v, v + (n == 0));
    assert_memory_equal(a->s.omega, b->s.omega, v + (n == 0));
    assert_memory_equal(a->s.f, b->s.f, v + (n == 0));
    assert_memory_equal(a->s.t, b->s.t, v + (n == 0));
    assert_memory_equal(a->s.r, b->s.r, n * sizeof(double) + (n == 0));
    assert_memory_equal(a->s.m, b->s.m, n * sizeof(double) + (n == 0));
    assert_memory_equal(a->type, b->type, n * sizeof *a->type + (n == 0));
    assert_memory_equal(a->frozen, b->frozen, n * sizeof *a->frozen + (n == 0));
}

/* ------------------------------------------------------------------------------------ */
/* Rejected calls */

#define assert_message_has(sys, needle)                                                  \
    do {                                                                                 \
        if (strstr(gran_last_error(sys), (needle)) == NULL)                              \
            fail_msg("message lacks \"%s\": %s", (needle), gran_last_error(sys));        \
    } while (0)

/* A NULL handle: the status is all the caller gets; gran_last_error(NULL) says why. */
#define assert_null_handle(expr) assert_status_msg(expr, GRAN_ERR_INVALID, NULL, "NULL")

/* expr on sys fails with `status`, its message names `what` and shows `value`, and the
 * particles, their ids, types and flags, and the walls are as before, bit for bit. (The
 * message is kept in f->message, since the getters of read_state clear it.) */
#define assert_rejected(f, sys, expr, status, what, value)                               \
    do {                                                                                 \
        const size_t walls_ = gran_wall_count(sys);                                      \
        read_state(f, BEFORE, sys);                                                      \
        assert_status_msg(expr, status, sys, what);                                      \
        assert_message_has(sys, value);                                                  \
        snprintf((f)->message, sizeof (f)->message, "%s", gran_last_error(sys));         \
        assert_states_identical(&(f)->st[BEFORE], read_state(f, AFTER, sys));            \
        assert_int_equal(gran_wall_count(sys), walls_);                                  \
    } while (0)

/* assert_rejected's message also mentions `needle`. */
#define assert_said(f, needle)                                                           \
    do {                                                                                 \
        if (strstr((f)->message, (needle)) == NULL)                                      \
            fail_msg("message lacks \"%s\": %s", (needle), (f)->message);                \
    } while (0)

static const struct {
    double value;
    const char *text;
} NONFINITE[] = {{NAN, "nan"}, {INFINITY, "inf"}, {-INFINITY, "-inf"}};
enum { NNONFINITE = sizeof NONFINITE / sizeof NONFINITE[0] };

/* "lo[1]" and the like: how a message names an array element. */
static const char *element(char *out, size_t size, const char *name, int k) {
    snprintf(out, size, "%s[%d]", name, k);
    return out;
}

/* ------------------------------------------------------------------------------------ */
/* Scenes */

static double uniform(uint64_t *rng, double lo, double hi) { return lo + (hi - lo) * splitmix_uniform(rng); }

typedef struct {
    int axis;
    double position;
    int side;
} plane_wall;

typedef struct {
    int axis;
    double c1, c2, radius;
} cylinder_wall;

/* A box, its walls, and one call to gran_insert_random. */
typedef struct {
    double box_lo[3], box_hi[3];
    int periodic[3];
    const plane_wall *planes;
    size_t nplanes;
    const cylinder_wall *cylinders;
    size_t ncylinders;
    double lo[3], hi[3]; /* the region */
    size_t n;
    double rmin, rmax, density, v[3];
    uint64_t seed;
} scene;

static gran_system *scene_system(fixture *f, const scene *sc) {
    gran_system *sys = new_system(f, sc->box_lo, sc->box_hi, sc->periodic);
    size_t k;
    for (k = 0; k < sc->nplanes; ++k)
        assert_ok(gran_add_wall_plane(sys, sc->planes[k].axis, sc->planes[k].position,
                                      sc->planes[k].side, NULL),
                  sys);
    for (k = 0; k < sc->ncylinders; ++k)
        assert_ok(gran_add_wall_cylinder(sys, sc->cylinders[k].axis, sc->cylinders[k].c1,
                                         sc->cylinders[k].c2, sc->cylinders[k].radius, NULL),
                  sys);
    return sys;
}

/* Insert as the scene says; checks the reported ids and count. Returns the count. */
static size_t scene_insert(fixture *f, gran_system *sys, const scene *sc) {
    int64_t *ids = scratch(f, sc->n, sizeof *ids);
    const size_t before = gran_count(sys);
    int64_t next = 0;
    size_t inserted = 0, k;
    if (before > 0) {
        int64_t *old = scratch(f, before, sizeof *old);
        assert_ok(gran_get_ids(sys, old, before), sys);
        next = old[before - 1] + 1;
    }
    assert_ok(gran_insert_random(sys, sc->lo, sc->hi, sc->n, sc->rmin, sc->rmax, sc->density,
                                 sc->v, sc->seed, ids, &inserted),
              sys);
    assert_true(inserted <= sc->n);
    assert_int_equal(gran_count(sys), before + inserted);
    /* new ids count up from above every id given so far */
    for (k = 0; k < inserted; ++k) assert_int_equal(ids[k], next + (int64_t)k);
    return inserted;
}

/* Rounding allowance for the geometric checks: coordinates here are at most 40, so the
 * library's and this test's arithmetic differ by ~1e-14; 1e-12 is far below any radius. */
static const double TOL = 1e-12;

/* Center distance minus the radii sum; minimum image on periodic axes (positions are
 * wrapped into the box there, so one shift by a box length at most). */
static double pair_gap(const scene *sc, const double *xi, const double *xj, double ri,
                       double rj) {
    double dd = 0.0;
    int a;
    for (a = 0; a < 3; ++a) {
        double d = xi[a] - xj[a];
        if (sc->periodic[a]) {
            const double L = sc->box_hi[a] - sc->box_lo[a];
            if (d > 0.5 * L) d -= L;
            else if (d < -0.5 * L) d += L;
        }
        dd += d * d;
    }
    return sqrt(dd) - (ri + rj);
}

/* Distance of a sphere's surface from a wall, on the particles' side (>= 0: no overlap). */
static double plane_clearance(const plane_wall *w, const double *x, double r) {
    return w->side * (x[w->axis] - w->position) - r;
}

static double cylinder_clearance(const cylinder_wall *w, const double *x, double r) {
    /* the center's coordinates in cyclic order: (y, z), (z, x), (x, y) */
    const double d1 = x[(w->axis + 1) % 3] - w->c1, d2 = x[(w->axis + 2) % 3] - w->c2;
    return w->radius - sqrt(d1 * d1 + d2 * d2) - r;
}

/* Particles from id position `first` on (in id order) were inserted by the scene: check
 * each against the region, the box, the walls, its radius, mass and velocity, and against
 * every other particle. Returns the solid volume inserted. */
static double check_insertion(fixture *f, const gran_system *sys, const scene *sc,
                              size_t first) {
    const state *st = read_state(f, SLOT_A, sys);
    const size_t n = st->s.n;
    double volume = 0.0;
    size_t i, j, k;
    for (i = first; i < n; ++i) {
        const double *x = &st->s.x[3 * i];
        const double r = st->s.r[i];
        int a;
        if (!(r >= sc->rmin && r <= sc->rmax))
            fail_msg("particle %lu: radius %.17g outside [%g, %g]", (unsigned long)i, r,
                     sc->rmin, sc->rmax);
        /* mass = density 4/3 pi r^3, up to the rounding of the order of the product (five
         * roundings at most, 1e-15 is nine) */
        assert_true(fabs(st->s.m[i] - sphere_mass(r, sc->density)) <= 1e-15 * st->s.m[i]);
        assert_memory_equal(&st->s.v[3 * i], sc->v, sizeof sc->v);
        for (a = 0; a < 3; ++a) {
            double u = x[a]; /* unwrapped coordinate */
            if (sc->periodic[a]) {
                const double L = sc->box_hi[a] - sc->box_lo[a];
                assert_true(x[a] >= sc->box_lo[a] && x[a] < sc->box_hi[a]);
                u += st->s.image[3 * i + a] * L;
            } else {
                if (!(x[a] - r >= sc->box_lo[a] - TOL && x[a] + r <= sc->box_hi[a] + TOL))
                    fail_msg("particle %lu sticks out of the box along axis %d: x = %.17g, "
                             "r = %.17g", (unsigned long)i, a, x[a], r);
            }
            if (!(u - r >= sc->lo[a] - TOL && u + r <= sc->hi[a] + TOL))
                fail_msg("particle %lu sticks out of the region along axis %d: x = %.17g "
                         "(unwrapped %.17g), r = %.17g, region [%g, %g]",
                         (unsigned long)i, a, x[a], u, r, sc->lo[a], sc->hi[a]);
        }
        for (k = 0; k < sc->nplanes; ++k)
            if (!(plane_clearance(&sc->planes[k], x, r) >= -TOL))
                fail_msg("particle %lu overlaps plane %lu by %.3g", (unsigned long)i,
                         (unsigned long)k, -plane_clearance(&sc->planes[k], x, r));
        for (k = 0; k < sc->ncylinders; ++k)
            if (!(cylinder_clearance(&sc->cylinders[k], x, r) >= -TOL))
                fail_msg("particle %lu overlaps cylinder %lu by %.3g", (unsigned long)i,
                         (unsigned long)k, -cylinder_clearance(&sc->cylinders[k], x, r));
        for (j = 0; j < i; ++j) {
            const double g = pair_gap(sc, x, &st->s.x[3 * j], r, st->s.r[j]);
            if (!(g >= -TOL))
                fail_msg("particles %lu and %lu (ids %ld, %ld) overlap by %.3g",
                         (unsigned long)j, (unsigned long)i, (long)st->id[j],
                         (long)st->id[i], -g);
        }
        volume += 4.0 / 3.0 * M_PI * r * r * r;
    }
    return volume;
}

/* ------------------------------------------------------------------------------------ */
/* Insertion: geometry */

/* Obstacles: a 3 x 3 x 3 lattice of big spheres. */
static void add_obstacles(gran_system *sys, double spacing, double offset, double radius) {
    double x[81], r[27], rho[27];
    int k;
    for (k = 0; k < 27; ++k) {
        x[3 * k + 0] = offset + spacing * (k % 3);
        x[3 * k + 1] = offset + spacing * ((k / 3) % 3);
        x[3 * k + 2] = offset + spacing * (k / 9);
        r[k] = radius;
        rho[k] = 1.0;
    }
    assert_ok(gran_add_particles(sys, 27, x, NULL, NULL, r, rho, NULL), sys);
}

/* A closed box with particles and two planes in it; the region reaches past the box in x,
 * so the box clips it. 2000 spheres fill 16% of the room: all of them must fit. */
static void test_insert_avoids_particles_planes_and_box(void **state_) {
    static const plane_wall planes[2] = {{2, 2.0, +1}, {0, 8.5, -1}};
    const scene sc = {{0, 0, 0}, {10, 10, 10}, {0, 0, 0}, planes, 2, NULL, 0,
                      {-2, 0, 1}, {12, 10, 9}, 2000, 0.1, 0.3, 2.5, {0.5, -1.0, 0.25}, 11};
    fixture *f = *state_;
    gran_system *sys = scene_system(f, &sc);
    add_obstacles(sys, 3.0, 2.0, 0.9);
    assert_int_equal(scene_insert(f, sys, &sc), sc.n);
    check_insertion(f, sys, &sc, 27);
}

/* Periodic in x and y, with the region straddling the box on both (so that its spheres
 * meet across the boundary) and two particles lying across a boundary and a corner. */
static void test_insert_periodic_minimum_image(void **state_) {
    const scene sc = {{0, 0, 0}, {8, 8, 4}, {1, 1, 0}, NULL, 0, NULL, 0,
                      {-4, 2, 0}, {4, 10, 4}, 1000, 0.15, 0.25, 1.0, {0, 0, -1}, 5};
    const double x[6] = {0.05, 7.95, 2.0, 4.0, 0.1, 1.0}, r[2] = {0.6, 0.5}, rho[2] = {1, 1};
    fixture *f = *state_;
    gran_system *sys = scene_system(f, &sc);
    assert_ok(gran_add_particles(sys, 2, x, NULL, NULL, r, rho, NULL), sys);
    assert_int_equal(scene_insert(f, sys, &sc), sc.n);
    check_insertion(f, sys, &sc, 2);
}

/* Inside a cylinder along each axis; the center's two coordinates differ, so that the
 * cyclic order (y, z), (z, x), (x, y) is checked too. 800 spheres fill 9% of it. */
static void test_insert_inside_cylinders(void **state_) {
    fixture *f = *state_;
    int axis;
    for (axis = 0; axis < 3; ++axis) {
        const cylinder_wall cyl = {axis, 1.0, -1.0, 4.0};
        const scene sc = {{-6, -6, -6}, {6, 6, 6}, {0, 0, 0}, NULL, 0, &cyl, 1,
                          {-6, -6, -6}, {6, 6, 6}, 800, 0.2, 0.3, 1.0, {0, 0, 0}, 3};
        gran_system *sys = scene_system(f, &sc);
        assert_int_equal(scene_insert(f, sys, &sc), sc.n);
        check_insertion(f, sys, &sc, 0);
    }
}

/* ------------------------------------------------------------------------------------ */
/* Insertion: distribution, reproducibility, saturation, size */

/* Dilute (2% solid), so that nearly every first try succeeds and crowding does not skew
 * the radii toward small ones. For N uniform values in [a, b] (w = b - a) the sample
 * mean has standard deviation w / sqrt(12 N) and the sample variance
 * w^2 sqrt((1/80 - 1/144) / N); the tolerances are 5 of those. The smallest and largest
 * radius each miss the 0.5% of the range at their end with probability
 * 0.995^N = 2e-9. The centers must be spread over the region too: their mean along each
 * axis has standard deviation (L - 2 E[r]) / sqrt(12 N), within 5 of it. */
static void test_insert_radii_spread_uniformly(void **state_) {
    const scene sc = {{0, 0, 0}, {40, 40, 40}, {0, 0, 0}, NULL, 0, NULL, 0,
                      {0, 0, 0}, {40, 40, 40}, 4000, 0.2, 0.6, 2.5, {0, 0, 0}, 2024};
    const double w = sc.rmax - sc.rmin, N = (double)sc.n;
    fixture *f = *state_;
    gran_system *sys = scene_system(f, &sc);
    const state *st;
    double mean = 0.0, var = 0.0, rlo = sc.rmax, rhi = sc.rmin, center[3] = {0, 0, 0};
    size_t k;
    int a;
    assert_int_equal(scene_insert(f, sys, &sc), sc.n);
    st = read_state(f, SLOT_B, sys);
    for (k = 0; k < sc.n; ++k) {
        mean += st->s.r[k] / N;
        if (st->s.r[k] < rlo) rlo = st->s.r[k];
        if (st->s.r[k] > rhi) rhi = st->s.r[k];
        for (a = 0; a < 3; ++a) center[a] += st->s.x[3 * k + a] / N;
    }
    for (k = 0; k < sc.n; ++k) var += (st->s.r[k] - mean) * (st->s.r[k] - mean) / (N - 1);
    assert_true(fabs(mean - 0.5 * (sc.rmin + sc.rmax)) <= 5.0 * w / sqrt(12.0 * N));
    assert_true(fabs(var - w * w / 12.0) <= 5.0 * w * w * sqrt((1.0 / 80 - 1.0 / 144) / N));
    assert_true(rlo < sc.rmin + 0.005 * w && rhi > sc.rmax - 0.005 * w);
    for (a = 0; a < 3; ++a)
        assert_true(fabs(center[a] - 20.0) <= 5.0 * (40.0 - 0.8) / sqrt(12.0 * N));
    check_insertion(f, sys, &sc, 0);
}

/* rmin == rmax: every radius is exactly that. */
static void test_insert_single_radius(void **state_) {
    const scene sc = {{0, 0, 0}, {10, 10, 10}, {0, 0, 0}, NULL, 0, NULL, 0,
                      {0, 0, 0}, {10, 10, 10}, 300, 0.35, 0.35, 1.0, {0, 0, 0}, 9};
    fixture *f = *state_;
    gran_system *sys = scene_system(f, &sc);
    size_t k;
    assert_int_equal(scene_insert(f, sys, &sc), sc.n);
    check_insertion(f, sys, &sc, 0);
    for (k = 0; k < sc.n; ++k) assert_true(f->st[SLOT_A].s.r[k] == 0.35);
}

/* NULL velocity means at rest; NULL ids and count are allowed. */
static void test_insert_optional_outputs(void **state_) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {5, 5, 5};
    fixture *f = *state_;
    gran_system *sys = new_system(f, lo, hi, CLOSED);
    const state *st;
    size_t k;
    assert_ok(gran_insert_random(sys, lo, hi, 20, 0.2, 0.3, 1.0, NULL, 3, NULL, NULL), sys);
    assert_int_equal(gran_count(sys), 20);
    st = read_state(f, SLOT_A, sys);
    for (k = 0; k < 60; ++k) assert_true(st->s.v[k] == 0.0 && st->s.omega[k] == 0.0);
    /* n = 0 inserts nothing */
    assert_ok(gran_insert_random(sys, lo, hi, 0, 0.2, 0.3, 1.0, NULL, 3, NULL, NULL), sys);
    assert_int_equal(gran_count(sys), 20);
}

/* A system with particles and a wall, built the same way each time. */
static gran_system *prepared_system(fixture *f, const scene *sc) {
    gran_system *sys = scene_system(f, sc);
    add_obstacles(sys, 2.5, 2.0, 0.7);
    return sys;
}

/* The same seed on identically prepared systems gives the same spheres, bit for bit;
 * another seed gives others. */
static void test_insert_reproducible(void **state_) {
    static const plane_wall floor_[1] = {{2, 1.0, +1}};
    scene sc = {{0, 0, 0}, {8, 8, 8}, {1, 0, 0}, floor_, 1, NULL, 0,
                {0, 0, 0}, {8, 8, 8}, 500, 0.2, 0.4, 1.0, {0, 0, -0.5}, 77};
    fixture *f = *state_;
    gran_system *a = prepared_system(f, &sc), *b = prepared_system(f, &sc);
    gran_system *c = prepared_system(f, &sc);
    const state *sa, *other;
    assert_int_equal(scene_insert(f, a, &sc), sc.n);
    assert_int_equal(scene_insert(f, b, &sc), sc.n);
    sc.seed = 78;
    assert_int_equal(scene_insert(f, c, &sc), sc.n);
    assert_states_identical(read_state(f, SLOT_A, a), read_state(f, SLOT_B, b));
    sa = &f->st[SLOT_A];
    other = read_state(f, SLOT_B, c);
    /* the 27 obstacles come first and are the same; the inserted spheres are not */
    assert_memory_equal(sa->s.x, other->s.x, 81 * sizeof(double));
    assert_memory_not_equal(sa->s.x + 81, other->s.x + 81, 3 * sc.n * sizeof(double));
    assert_memory_not_equal(sa->s.r + 27, other->s.r + 27, sc.n * sizeof(double));
    /* and the systems go on alike: stepping does not see anything that differs */
    assert_ok(gran_step(a, 20), a);
    assert_ok(gran_step(b, 20), b);
    assert_states_identical(read_state(f, SLOT_A, a), read_state(f, SLOT_B, b));
}

/* Asking for far more than fit: fewer, with GRAN_OK. Random sequential insertion with
 * 1000 tries per sphere, stopping at the first sphere that fails them all, was simulated
 * independently (a short NumPy model, 3 seeds each in cubes of side 6 and 8, these radii):
 * it stops at a solid fraction of 0.235-0.252 when a sphere keeps its radius over its
 * tries, 0.268-0.280 when each try draws a new one; with only 100 tries, 0.19-0.21, with
 * 10, 0.08-0.12. So below 0.20 the tries or the search fall short. RSA of equal spheres
 * jams at 0.384, and the walls of a small region only lower that. A second call finds
 * little or no room, without error and without overlap. */
static void test_insert_saturates(void **state_) {
    scene sc = {{0, 0, 0}, {8, 8, 8}, {0, 0, 0}, NULL, 0, NULL, 0,
                {0, 0, 0}, {8, 8, 8}, 100000, 0.25, 0.35, 1.0, {0, 0, 0}, 1};
    fixture *f = *state_;
    gran_system *sys = scene_system(f, &sc);
    const double region = 8.0 * 8.0 * 8.0;
    const size_t inserted = scene_insert(f, sys, &sc);
    double fraction;
    assert_true(inserted > 0 && inserted < sc.n);
    fraction = check_insertion(f, sys, &sc, 0) / region;
    print_message("region full after %lu spheres, solid fraction %.3f\n",
                  (unsigned long)inserted, fraction);
    assert_true(fraction > 0.20 && fraction < 0.384);
    sc.seed = 2;
    scene_insert(f, sys, &sc);
    fraction = check_insertion(f, sys, &sc, 0) / region;
    assert_true(fraction < 0.384);
}

/* 100000 small spheres (10000 under Valgrind) in a large region, 3% solid: all fit, in
 * one call, and the system steps. With a cost O(n) this takes well under a second. */
static void test_insert_many(void **state_) {
    const size_t n = test_quick() ? 10000 : 100000;
    const scene sc = {{0, 0, 0}, {40, 40, 20}, {1, 1, 0}, NULL, 0, NULL, 0,
                      {0, 0, 0}, {40, 40, 20}, n, 0.1, 0.15, 1.0, {0, 0, 0}, 123};
    fixture *f = *state_;
    gran_system *sys = scene_system(f, &sc);
    assert_int_equal(scene_insert(f, sys, &sc), n);
    assert_ok(gran_step(sys, 1), sys);
    /* no two of them touch */
    assert_int_equal(gran_contact_count(sys), 0);
}

/* ------------------------------------------------------------------------------------ */
/* Removal */

/* Ten spheres apart from each other, each with its own velocity and spin. */
enum { NAPART = 10 };

typedef struct {
    double x[3 * NAPART], v[3 * NAPART], omega[3 * NAPART], r[NAPART], rho[NAPART];
} apart;

static apart apart_batch(void) {
    apart b;
    uint64_t rng = 99;
    int k, a;
    for (k = 0; k < NAPART; ++k) {
        for (a = 0; a < 3; ++a) {
            b.x[3 * k + a] = 1.0 + 0.8 * k + 0.1 * a;
            b.v[3 * k + a] = uniform(&rng, -0.1, 0.1);
            b.omega[3 * k + a] = uniform(&rng, -1.0, 1.0);
        }
        b.r[k] = 0.2 + 0.01 * k;
        b.rho[k] = 1.0 + 0.1 * k;
    }
    return b;
}

static const double APART_LO[3] = {0, 0, 0}, APART_HI[3] = {10, 10, 10};

static gran_system *apart_system(fixture *f) {
    const apart b = apart_batch();
    gran_system *sys = new_system(f, APART_LO, APART_HI, CLOSED);
    assert_ok(gran_add_particles(sys, NAPART, b.x, b.v, b.omega, b.r, b.rho, NULL), sys);
    return sys;
}

static void assert_ids(const gran_system *sys, const int64_t *expected, size_t n) {
    int64_t ids[NAPART + 8];
    assert_int_equal(gran_count(sys), n);
    assert_ok(gran_get_ids(sys, ids, NAPART + 8), sys);
    assert_memory_equal(ids, expected, n * sizeof *ids);
}

/* Survivors keep their ids (reported in ascending order) and their state; new ids go
 * above every id ever given, even after the highest ones are removed; stepping goes on. */
static void test_remove_keeps_ids_and_state(void **state_) {
    static const int64_t gone[3] = {7, 2, 3};
    static const int64_t left[7] = {0, 1, 4, 5, 6, 8, 9};
    static const int64_t top[3] = {11, 10, 9};
    static const int64_t later[7] = {0, 1, 4, 5, 6, 8, 12};
    const apart b = apart_batch();
    fixture *f = *state_;
    gran_system *sys = apart_system(f);
    const state *st;
    int64_t ids[3];
    size_t k, inserted = 0;
    assert_ok(gran_remove_particles(sys, 3, gone), sys);
    assert_ids(sys, left, 7);
    st = read_state(f, SLOT_A, sys);
    for (k = 0; k < 7; ++k) {
        const size_t id = (size_t)left[k];
        assert_memory_equal(&st->s.x[3 * k], &b.x[3 * id], 3 * sizeof(double));
        assert_memory_equal(&st->s.v[3 * k], &b.v[3 * id], 3 * sizeof(double));
        assert_memory_equal(&st->s.omega[3 * k], &b.omega[3 * id], 3 * sizeof(double));
        assert_true(st->s.r[k] == b.r[id]);
        assert_true(fabs(st->s.m[k] - sphere_mass(b.r[id], b.rho[id])) <= 1e-15 * st->s.m[k]);
    }
    /* new particles where 2 and 3 were */
    assert_ok(gran_add_particles(sys, 2, &b.x[6], NULL, NULL, &b.r[2], &b.rho[2], ids), sys);
    assert_int_equal(ids[0], 10);
    assert_int_equal(ids[1], 11);
    assert_ok(gran_remove_particles(sys, 3, top), sys);
    assert_ok(gran_add_particles(sys, 1, &b.x[27], NULL, NULL, &b.r[9], &b.rho[9], ids), sys);
    assert_int_equal(ids[0], 12);
    assert_ids(sys, later, 7);
    /* insertion counts on from there too */
    assert_ok(gran_insert_random(sys, APART_LO, APART_HI, 3, 0.1, 0.1, 1.0, NULL, 4, ids,
                                 &inserted),
              sys);
    assert_int_equal(inserted, 3);
    for (k = 0; k < 3; ++k) assert_int_equal(ids[k], 13 + (int64_t)k);
    assert_ok(gran_step(sys, 10), sys);
    assert_int_equal(gran_current_step(sys), 10);
    assert_int_equal(gran_count(sys), 10);
}

/* Removing everyone leaves an empty system that steps and takes new particles, with new
 * ids. */
static void test_remove_all(void **state_) {
    static const int64_t all[NAPART] = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0};
    const apart b = apart_batch();
    fixture *f = *state_;
    gran_system *sys = apart_system(f);
    int64_t id = -1;
    assert_ok(gran_remove_particles(sys, NAPART, all), sys);
    assert_int_equal(gran_count(sys), 0);
    assert_ok(gran_step(sys, 3), sys);
    assert_ok(gran_add_particles(sys, 1, b.x, NULL, NULL, b.r, b.rho, &id), sys);
    assert_int_equal(id, NAPART);
    assert_int_equal(gran_count(sys), 1);
}

/* A compressed periodic lattice: M^3 spheres 0.98 apart with radii 0.50-0.52, so that
 * every sphere presses on its six neighbors (overlaps 0.02-0.06), with jitter, random
 * velocities and spins, so that contacts persist, slide and build shear history, and most
 * spheres sum more than two contact forces (their order of summation matters). */
enum { M = 4, NLAT = M * M * M, K = 21 }; /* K: the sphere removed, (1, 1, 1) */
static const double SPACING = 0.98;

typedef struct {
    double x[3 * NLAT], v[3 * NLAT], omega[3 * NLAT], r[NLAT], rho[NLAT];
} lattice;

static lattice lattice_batch(void) {
    lattice b;
    uint64_t rng = 31;
    int k, a;
    for (k = 0; k < NLAT; ++k) {
        const int cell[3] = {k % M, (k / M) % M, k / (M * M)};
        for (a = 0; a < 3; ++a) {
            b.x[3 * k + a] = SPACING * cell[a] + uniform(&rng, -0.02, 0.02);
            b.v[3 * k + a] = uniform(&rng, -0.3, 0.3);
            b.omega[3 * k + a] = uniform(&rng, -2.0, 2.0);
        }
        b.r[k] = uniform(&rng, 0.50, 0.52);
        b.rho[k] = uniform(&rng, 0.9, 1.1);
    }
    return b;
}

static gran_system *lattice_system(fixture *f) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {M * SPACING, M * SPACING, M * SPACING};
    static const int periodic[3] = {1, 1, 1};
    return new_system(f, lo, hi, periodic);
}

/* Add the lattice's spheres but those listed in skip (ascending), in id order. */
static void add_lattice_except(gran_system *sys, const lattice *b, const int *skip,
                               size_t nskip) {
    size_t k, s = 0;
    for (k = 0; k < NLAT; ++k) {
        if (s < nskip && (size_t)skip[s] == k) {
            ++s;
            continue;
        }
        assert_ok(gran_add_particles(sys, 1, &b->x[3 * k], &b->v[3 * k], &b->omega[3 * k],
                                     &b->r[k], &b->rho[k], NULL),
                  sys);
    }
}

/* Removed before any step, a particle leaves no trace: the rest evolve exactly as the same
 * particles added without it, in the same order (ids differ but keep their order, so the
 * storage order and with it the order of summation are the same). One of the two removed
 * particles holds the highest id, one is inside the lattice. */
static void test_remove_before_stepping_equals_never_added(void **state_) {
    static const int skip[2] = {K, NLAT - 1};
    static const int64_t gone[2] = {NLAT - 1, K};
    const lattice b = lattice_batch();
    const int64_t steps = test_quick() ? 100 : 400;
    fixture *f = *state_;
    gran_system *with = lattice_system(f), *without = lattice_system(f);
    add_lattice_except(with, &b, NULL, 0);
    assert_ok(gran_remove_particles(with, 2, gone), with);
    add_lattice_except(without, &b, skip, 2);
    assert_ok(gran_step(with, steps), with);
    assert_ok(gran_step(without, steps), without);
    assert_true(gran_contact_count(with) > NLAT); /* the lattice did stay pressed */
    assert_int_equal(gran_contact_count(with), gran_contact_count(without));
    read_state(f, SLOT_A, with);
    read_state(f, SLOT_B, without);
    assert_snapshots_identical(&f->st[SLOT_A].s, &f->st[SLOT_B].s);
    assert_same_particles(&f->st[SLOT_A], &f->st[SLOT_B]);
}

static int has_shear(const double s[3]) { return s[0] != 0.0 || s[1] != 0.0 || s[2] != 0.0; }

/* Removed in the middle of a run while pressed on its neighbors, particle K takes its
 * contacts and their history along. What stays is exactly a fresh system built from the
 * survivors' state and the survivors' pair histories (copied with
 * gran_set_contact_history): both then step bit for bit alike. With readd, a new particle
 * then takes K's place and state, with a new id: it must start its contacts afresh, as it
 * does in the fresh system, not inherit K's. The run stays below step 999, where storage
 * is reordered on a schedule that counts steps since creation. */
static void removal_mid_run(fixture *f, int readd) {
    const lattice b = lattice_batch();
    const int64_t steps = test_quick() ? 100 : 300;
    const int64_t k_id = K;
    gran_system *a = lattice_system(f), *fresh = lattice_system(f);
    double *x = scratch(f, 3 * NLAT, sizeof(double));
    double *v = scratch(f, 3 * NLAT, sizeof(double));
    double *w = scratch(f, 3 * NLAT, sizeof(double));
    double *shear = scratch(f, 3 * NLAT * NLAT, sizeof(double));
    double *reported = scratch(f, 3 * NLAT * NLAT, sizeof(double));
    int64_t id;
    int i, j, touching_k = 0;
    double s[3];

    add_lattice_except(a, &b, NULL, 0);
    assert_ok(gran_step(a, steps), a);
    for (j = 0; j < NLAT; ++j)
        if (j != K) {
            assert_ok(gran_get_contact_history(a, k_id, j, s), a);
            touching_k += has_shear(s);
        }
    assert_true(touching_k >= 3);
    /* the survivors' pair histories, before the removal */
    for (i = 0; i < NLAT; ++i)
        for (j = i + 1; j < NLAT; ++j)
            if (i != K && j != K)
                assert_ok(gran_get_contact_history(a, i, j, &shear[3 * (i * NLAT + j)]), a);
    assert_ok(gran_get_positions(a, x, NLAT), a);
    assert_ok(gran_get_velocities(a, v, NLAT), a);
    assert_ok(gran_get_omegas(a, w, NLAT), a);

    assert_ok(gran_remove_particles(a, 1, &k_id), a);
    assert_status_msg(gran_get_contact_history(a, k_id, 0, s), GRAN_ERR_RANGE, a, "21");
    /* the survivors' histories as reported now, compared at the end */
    for (i = 0; i < NLAT; ++i)
        for (j = i + 1; j < NLAT; ++j)
            if (i != K && j != K)
                assert_ok(gran_get_contact_history(a, i, j, &reported[3 * (i * NLAT + j)]), a);

    /* the fresh system: the survivors as they are now, in id order, with their histories;
     * survivor i has id i there below K and i - 1 above */
    for (i = 0; i < NLAT; ++i)
        if (i != K)
            assert_ok(gran_add_particles(fresh, 1, &x[3 * i], &v[3 * i], &w[3 * i], &b.r[i],
                                         &b.rho[i], NULL),
                      fresh);
    for (i = 0; i < NLAT; ++i)
        for (j = i + 1; j < NLAT; ++j)
            if (i != K && j != K && has_shear(&shear[3 * (i * NLAT + j)]))
                assert_ok(gran_set_contact_history(fresh, i - (i > K), j - (j > K),
                                                   &shear[3 * (i * NLAT + j)]),
                          fresh);
    if (readd) {
        assert_ok(gran_add_particles(a, 1, &x[3 * K], &v[3 * K], &w[3 * K], &b.r[K],
                                     &b.rho[K], &id),
                  a);
        assert_int_equal(id, NLAT); /* not K's id */
        for (j = 0; j < NLAT; ++j)
            if (j != K) {
                assert_ok(gran_get_contact_history(a, id, j, s), a);
                assert_false(has_shear(s));
            }
        assert_ok(gran_add_particles(fresh, 1, &x[3 * K], &v[3 * K], &w[3 * K], &b.r[K],
                                     &b.rho[K], NULL),
                  fresh);
    }
    assert_ok(gran_step(a, steps), a);
    assert_ok(gran_step(fresh, steps), fresh);
    assert_true(gran_contact_count(a) > NLAT);
    assert_same_particles(read_state(f, SLOT_A, a), read_state(f, SLOT_B, fresh));
    /* between the removal and the next step, the survivors' histories read as before */
    for (i = 0; i < NLAT; ++i)
        for (j = i + 1; j < NLAT; ++j)
            if (memcmp(&reported[3 * (i * NLAT + j)], &shear[3 * (i * NLAT + j)], sizeof s))
                fail_msg("after removing %d, the history of (%d, %d) reads (%g, %g, %g), "
                         "was (%g, %g, %g)", K, i, j, reported[3 * (i * NLAT + j)],
                         reported[3 * (i * NLAT + j) + 1], reported[3 * (i * NLAT + j) + 2],
                         shear[3 * (i * NLAT + j)], shear[3 * (i * NLAT + j) + 1],
                         shear[3 * (i * NLAT + j) + 2]);
}

static void test_remove_in_contact_drops_its_history(void **state_) {
    removal_mid_run(*state_, 0);
}

static void test_readded_particle_has_no_history(void **state_) {
    removal_mid_run(*state_, 1);
}

/* Centers on the region's low faces are in, on its high faces out ([lo, hi)); periodic
 * coordinates count wrapped; frozen particles go too. */
static void test_remove_in_region(void **state_) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10};
    static const int periodic[3] = {1, 0, 0};
    static const double region_lo[3] = {2, 2, 2}, region_hi[3] = {5, 5, 5};
    enum { N = 11 };
    static const double x[3 * N] = {
        2, 3, 3,          3, 2, 3,       3, 3, 2,        /* on a low face: in */
        5, 3, 3,          3, 5, 3,       3, 3, 5,        /* on a high face: out */
        3, 3, 3,                                         /* inside, frozen below: in */
        12.5, 3, 3,                                      /* wraps to 2.5: in */
        1.9999999, 3, 3,                                 /* just below: out */
        4.9999999, 4.9999999, 4.9999999,                 /* just inside: in */
        -7.5, 4, 4};                                     /* wraps to 2.5: in */
    static const int64_t left[5] = {3, 4, 5, 8, 11};
    static const double everywhere_lo[3] = {-INFINITY, -INFINITY, -INFINITY};
    static const double below[3] = {INFINITY, INFINITY, 3.5};
    double r[N + 1], rho[N + 1], extra[3] = {3, 3, 3};
    size_t removed = 99, k;
    int64_t ids[N + 1];
    fixture *f = *state_;
    gran_system *sys = new_system(f, lo, hi, periodic);
    for (k = 0; k <= N; ++k) r[k] = 0.05, rho[k] = 1.0;
    assert_ok(gran_add_particles(sys, N, x, NULL, NULL, r, rho, NULL), sys);
    assert_ok(gran_set_frozen(sys, 6, 1), sys);
    assert_ok(gran_remove_in_region(sys, region_lo, region_hi, &removed), sys);
    assert_int_equal(removed, 7);
    assert_ok(gran_add_particles(sys, 1, extra, NULL, NULL, r, rho, ids), sys);
    assert_int_equal(ids[0], 11);
    assert_int_equal(gran_count(sys), 5);
    assert_ok(gran_get_ids(sys, ids, N + 1), sys);
    assert_memory_equal(ids, left, sizeof left);
    /* an empty region removes nothing; NULL for the count is allowed */
    assert_ok(gran_remove_in_region(sys, region_lo, region_hi, NULL), sys);
    assert_int_equal(gran_count(sys), 4);
    assert_ok(gran_remove_in_region(sys, region_lo, region_hi, &removed), sys);
    assert_int_equal(removed, 0);
    /* infinite corners: everything with z < 3.5, not id 5 at z = 5 */
    assert_ok(gran_remove_in_region(sys, everywhere_lo, below, &removed), sys);
    assert_int_equal(removed, 3); /* ids 3, 4 and 8 */
    assert_int_equal(gran_count(sys), 1);
    assert_ok(gran_get_ids(sys, ids, N + 1), sys);
    assert_int_equal(ids[0], 5);
}

/* ------------------------------------------------------------------------------------ */
/* Types */

/* Types start at 0 for added and inserted particles, round-trip in id order (any int32),
 * follow their particles through removal and through the storage reordering at step 999. */
static void test_types_follow_particles(void **state_) {
    static const int32_t types[NAPART + 3] = {5, -1, 7, INT32_MAX, INT32_MIN, 0, 5,
                                              3, 3, 9, 4, 4, 2};
    static const int64_t gone[3] = {1, 4, 12};
    static const int32_t left[NAPART] = {5, 7, INT32_MAX, 0, 5, 3, 3, 9, 4, 4};
    fixture *f = *state_;
    gran_system *sys = apart_system(f);
    int32_t got[NAPART + 3];
    size_t k, inserted = 0;
    assert_ok(gran_insert_random(sys, APART_LO, APART_HI, 3, 0.1, 0.2, 1.0, NULL, 8, NULL,
                                 &inserted),
              sys);
    assert_int_equal(inserted, 3);
    for (k = 0; k < NAPART + 3; ++k) got[k] = 42;
    assert_ok(gran_get_types(sys, got, NAPART + 3), sys);
    for (k = 0; k < NAPART + 3; ++k) assert_int_equal(got[k], 0);
    assert_ok(gran_set_types(sys, types, NAPART + 3), sys);
    assert_ok(gran_get_types(sys, got, NAPART + 3), sys);
    assert_memory_equal(got, types, sizeof types);
    assert_ok(gran_remove_particles(sys, 3, gone), sys);
    assert_ok(gran_get_types(sys, got, NAPART + 3), sys); /* a larger buffer is fine */
    assert_memory_equal(got, left, sizeof left);
    assert_ok(gran_step(sys, 1000), sys);
    assert_ok(gran_get_types(sys, got, NAPART), sys);
    assert_memory_equal(got, left, sizeof left);
}

/* gran_set_frozen_type freezes exactly the particles of the type (zeroing their velocity
 * and spin, leaving the others' alone), which then stay put; particles given the type
 * later are not affected; releasing works by type too. */
static void test_frozen_type(void **state_) {
    static const int32_t types[NAPART] = {0, 2, 1, 2, 0, 2, 1, 1, 0, 0};
    static const int32_t retyped[NAPART] = {2, 2, 1, 2, 0, 2, 1, 1, 0, 0};
    const double zero[3] = {0, 0, 0};
    fixture *f = *state_;
    gran_system *sys = apart_system(f);
    const state *before, *st;
    size_t k;
    assert_ok(gran_set_types(sys, types, NAPART), sys);
    before = read_state(f, SLOT_A, sys);
    assert_ok(gran_set_frozen_type(sys, 2, 1), sys);
    st = read_state(f, SLOT_B, sys);
    for (k = 0; k < NAPART; ++k) {
        assert_int_equal(st->frozen[k], types[k] == 2);
        if (types[k] == 2) {
            assert_memory_equal(&st->s.v[3 * k], zero, sizeof zero);
            assert_memory_equal(&st->s.omega[3 * k], zero, sizeof zero);
        } else {
            assert_memory_equal(&st->s.v[3 * k], &before->s.v[3 * k], sizeof zero);
            assert_memory_equal(&st->s.omega[3 * k], &before->s.omega[3 * k], sizeof zero);
        }
    }
    assert_ok(gran_step(sys, 200), sys);
    st = read_state(f, SLOT_B, sys);
    for (k = 0; k < NAPART; ++k) {
        const int same = memcmp(&st->s.x[3 * k], &before->s.x[3 * k], sizeof zero) == 0;
        assert_int_equal(same, types[k] == 2);
    }
    assert_ok(gran_set_types(sys, retyped, NAPART), sys);
    st = read_state(f, SLOT_B, sys);
    assert_int_equal(st->frozen[0], 0);
    assert_ok(gran_set_frozen_type(sys, 2, 0), sys);
    st = read_state(f, SLOT_B, sys);
    for (k = 0; k < NAPART; ++k) assert_int_equal(st->frozen[k], 0);
    assert_ok(gran_set_frozen_type(sys, 1, 1), sys);
    st = read_state(f, SLOT_B, sys);
    for (k = 0; k < NAPART; ++k) assert_int_equal(st->frozen[k], retyped[k] == 1);
}

/* ------------------------------------------------------------------------------------ */
/* Bad input */

static void test_null_handles(void **state_) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    static const int64_t id = 0;
    int32_t type = 0;
    size_t count = 0;
    (void)state_;
    assert_null_handle(gran_insert_random(NULL, lo, hi, 1, 0.1, 0.1, 1.0, NULL, 1, NULL,
                                          &count));
    assert_null_handle(gran_remove_particles(NULL, 1, &id));
    assert_null_handle(gran_remove_in_region(NULL, lo, hi, &count));
    assert_null_handle(gran_set_types(NULL, &type, 1));
    assert_null_handle(gran_get_types(NULL, &type, 1));
    assert_null_handle(gran_set_frozen_type(NULL, 0, 1));
}

/* The apart scene with a wall, the system every rejected call below is made on. */
static gran_system *bad_input_system(fixture *f) {
    gran_system *sys = apart_system(f);
    static const int32_t types[NAPART] = {0, 1, 2, 3, 4, 0, 1, 2, 3, 4};
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, NULL), sys);
    assert_ok(gran_set_types(sys, types, NAPART), sys);
    assert_ok(gran_step(sys, 2), sys); /* forces, so the snapshot has some to compare */
    return sys;
}

/* The arguments of one insertion call, to spoil one at a time. */
typedef struct {
    double lo[3], hi[3], rmin, rmax, density, v[3];
} insert_args;

static const insert_args GOOD_INSERT = {{0, 0, 1}, {10, 10, 9}, 0.1, 0.2, 1.0, {0, 0, 0}};

static gran_status insert_with(gran_system *sys, const insert_args *a) {
    int64_t ids[5];
    size_t inserted = 0;
    return gran_insert_random(sys, a->lo, a->hi, 5, a->rmin, a->rmax, a->density, a->v, 1, ids,
                              &inserted);
}

static void test_insert_rejects_bad_input(void **state_) {
    fixture *f = *state_;
    gran_system *sys = bad_input_system(f);
    const insert_args g = GOOD_INSERT;
    char name[16], other[16];
    int axis, k, corner;
    size_t inserted = 0;
    assert_rejected(f, sys, gran_insert_random(sys, NULL, g.hi, 5, 0.1, 0.2, 1.0, NULL, 1, NULL,
                                               &inserted),
                    GRAN_ERR_INVALID, "lo", "NULL");
    assert_rejected(f, sys, gran_insert_random(sys, g.lo, NULL, 5, 0.1, 0.2, 1.0, NULL, 1, NULL,
                                               &inserted),
                    GRAN_ERR_INVALID, "hi", "NULL");
    for (axis = 0; axis < 3; ++axis) {
        insert_args a = g;
        a.hi[axis] = a.lo[axis]; /* empty */
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID,
                        element(name, sizeof name, "hi", axis),
                        element(other, sizeof other, "lo", axis));
        a.hi[axis] = a.lo[axis] - 0.5; /* inverted */
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID,
                        element(name, sizeof name, "hi", axis),
                        element(other, sizeof other, "lo", axis));
    }
    for (k = 0; k < NNONFINITE; ++k) {
        insert_args a = g;
        a.rmin = NONFINITE[k].value;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmin",
                        NONFINITE[k].text);
        a = g;
        a.rmax = NONFINITE[k].value;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmax",
                        NONFINITE[k].text);
        a = g;
        a.density = NONFINITE[k].value;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "density",
                        NONFINITE[k].text);
        for (axis = 0; axis < 3; ++axis) {
            for (corner = 0; corner < 2; ++corner) {
                a = g;
                (corner ? a.hi : a.lo)[axis] = NONFINITE[k].value;
                assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID,
                                element(name, sizeof name, corner ? "hi" : "lo", axis),
                                NONFINITE[k].text);
            }
            a = g;
            a.v[axis] = NONFINITE[k].value;
            assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID,
                            element(name, sizeof name, "v", axis), NONFINITE[k].text);
        }
    }
    {
        insert_args a = g;
        a.rmin = 0.0;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmin", "rmin = 0");
        a.rmin = -0.1;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmin", "rmin = -0.1");
        a = g;
        a.rmax = 0.05; /* below rmin = 0.1 */
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmax", "0.05");
        assert_said(f, "rmin");
        a = g;
        a.density = 0.0;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "density", "density = 0");
        a.density = -2.0;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "density", "density = -2");
        /* no room for a sphere of radius rmax: a region 0.3 thick, and a region that the
         * box (closed in x, [0, 10]) clips to 0.3 */
        a = g;
        a.hi[2] = a.lo[2] + 0.3;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmax", "0.2");
        a = g;
        a.lo[0] = 9.7;
        a.hi[0] = 20.0;
        assert_rejected(f, sys, insert_with(sys, &a), GRAN_ERR_INVALID, "rmax", "0.2");
    }
}

static void test_insert_needs_a_box(void **state_) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {5, 5, 5};
    fixture *f = *state_;
    gran_system *sys = NULL;
    size_t inserted = 7;
    assert_int_equal(gran_create(&sys), GRAN_OK);
    f->sys[f->nsys++] = sys;
    assert_status_msg(gran_insert_random(sys, lo, hi, 5, 0.1, 0.2, 1.0, NULL, 1, NULL,
                                         &inserted),
                      GRAN_ERR_STATE, sys, "gran_set_box");
    assert_int_equal(gran_count(sys), 0);
}

static void test_remove_particles_rejects_bad_input(void **state_) {
    static const int64_t twice[3] = {3, 5, 3};
    static const int64_t unknown[3] = {0, 1, 987654};
    static const int64_t negative[1] = {-1};
    static const int64_t two[1] = {2};
    fixture *f = *state_;
    gran_system *sys = bad_input_system(f);
    assert_rejected(f, sys, gran_remove_particles(sys, 2, NULL), GRAN_ERR_INVALID, "ids",
                    "NULL");
    assert_rejected(f, sys, gran_remove_particles(sys, 3, twice), GRAN_ERR_INVALID, "ids",
                    "3");
    assert_rejected(f, sys, gran_remove_particles(sys, 3, unknown), GRAN_ERR_RANGE, "id",
                    "987654");
    assert_rejected(f, sys, gran_remove_particles(sys, 1, negative), GRAN_ERR_RANGE, "id",
                    "-1");
    assert_ok(gran_remove_particles(sys, 1, two), sys);
    assert_rejected(f, sys, gran_remove_particles(sys, 1, two), GRAN_ERR_RANGE, "id", "2");
}

static void test_remove_in_region_rejects_bad_input(void **state_) {
    fixture *f = *state_;
    gran_system *sys = bad_input_system(f);
    char name[16], other[16];
    size_t removed = 0;
    int axis, corner;
    assert_rejected(f, sys, gran_remove_in_region(sys, NULL, APART_HI, &removed),
                    GRAN_ERR_INVALID, "lo", "NULL");
    assert_rejected(f, sys, gran_remove_in_region(sys, APART_LO, NULL, &removed),
                    GRAN_ERR_INVALID, "hi", "NULL");
    for (axis = 0; axis < 3; ++axis) {
        for (corner = 0; corner < 2; ++corner) {
            double c[2][3] = {{0, 0, 0}, {10, 10, 10}};
            c[corner][axis] = NAN;
            assert_rejected(f, sys, gran_remove_in_region(sys, c[0], c[1], &removed),
                            GRAN_ERR_INVALID,
                            element(name, sizeof name, corner ? "hi" : "lo", axis), "nan");
        }
        {
            double hi[3] = {10, 10, 10};
            element(other, sizeof other, "lo", axis);
            hi[axis] = 0.0; /* equal to lo */
            assert_rejected(f, sys, gran_remove_in_region(sys, APART_LO, hi, &removed),
                            GRAN_ERR_INVALID, element(name, sizeof name, "hi", axis), other);
            hi[axis] = -1.0;
            assert_rejected(f, sys, gran_remove_in_region(sys, APART_LO, hi, &removed),
                            GRAN_ERR_INVALID, element(name, sizeof name, "hi", axis), other);
        }
    }
}

static void test_types_reject_bad_input(void **state_) {
    fixture *f = *state_;
    gran_system *sys = bad_input_system(f);
    int32_t types[NAPART + 1] = {0};
    static const int64_t only_four[2] = {4, 9}; /* every particle of type 4 */
    assert_rejected(f, sys, gran_set_types(sys, NULL, NAPART), GRAN_ERR_INVALID, "types",
                    "NULL");
    assert_rejected(f, sys, gran_set_types(sys, types, NAPART - 1), GRAN_ERR_RANGE, "n", "9");
    assert_rejected(f, sys, gran_set_types(sys, types, NAPART + 1), GRAN_ERR_RANGE, "n", "11");
    assert_rejected(f, sys, gran_get_types(sys, NULL, NAPART), GRAN_ERR_INVALID, "types",
                    "NULL");
    assert_rejected(f, sys, gran_get_types(sys, types, NAPART - 1), GRAN_ERR_RANGE, "types",
                    "9");
    assert_rejected(f, sys, gran_set_frozen_type(sys, 1, 2), GRAN_ERR_INVALID, "frozen", "2");
    assert_rejected(f, sys, gran_set_frozen_type(sys, 1, -1), GRAN_ERR_INVALID, "frozen",
                    "-1");
    assert_rejected(f, sys, gran_set_frozen_type(sys, 42, 1), GRAN_ERR_RANGE, "type", "42");
    assert_ok(gran_remove_particles(sys, 2, only_four), sys);
    assert_rejected(f, sys, gran_set_frozen_type(sys, 4, 1), GRAN_ERR_RANGE, "type", "4");
}

/* From the post-force callback every call here that changes the system is refused. */
typedef struct {
    gran_status insert, remove, remove_region, set_types, frozen_type, get_types;
    size_t calls;
} callback_record;

static int try_everything(gran_system *sys, void *user) {
    callback_record *rec = user;
    static const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10};
    static const int64_t id = 0;
    int32_t types[NAPART] = {0};
    size_t count = 0;
    rec->insert = gran_insert_random(sys, lo, hi, 2, 0.1, 0.1, 1.0, NULL, 1, NULL, &count);
    rec->remove = gran_remove_particles(sys, 1, &id);
    rec->remove_region = gran_remove_in_region(sys, lo, hi, &count);
    rec->set_types = gran_set_types(sys, types, NAPART);
    rec->frozen_type = gran_set_frozen_type(sys, 1, 1);
    rec->get_types = gran_get_types(sys, types, NAPART);
    ++rec->calls;
    return 0;
}

static void test_calls_from_callback_are_refused(void **state_) {
    fixture *f = *state_;
    gran_system *sys = bad_input_system(f);
    callback_record rec;
    memset(&rec, 0, sizeof rec);
    assert_ok(gran_set_post_force_callback(sys, try_everything, &rec), sys);
    read_state(f, BEFORE, sys);
    assert_ok(gran_step(sys, 1), sys);
    assert_true(rec.calls >= 1);
    assert_int_equal(rec.insert, GRAN_ERR_STATE);
    assert_int_equal(rec.remove, GRAN_ERR_STATE);
    assert_int_equal(rec.remove_region, GRAN_ERR_STATE);
    assert_int_equal(rec.set_types, GRAN_ERR_STATE);
    assert_int_equal(rec.frozen_type, GRAN_ERR_STATE);
    assert_int_equal(rec.get_types, GRAN_OK);
    read_state(f, AFTER, sys);
    assert_memory_equal(f->st[AFTER].id, f->st[BEFORE].id, NAPART * sizeof(int64_t));
    assert_memory_equal(f->st[AFTER].type, f->st[BEFORE].type, NAPART * sizeof(int32_t));
    assert_memory_equal(f->st[AFTER].frozen, f->st[BEFORE].frozen, NAPART * sizeof(int));
}

/* ------------------------------------------------------------------------------------ */

#define TEST(name) cmocka_unit_test_setup_teardown(name, setup, teardown)

int main(void) {
    const struct CMUnitTest tests[] = {
        TEST(test_insert_avoids_particles_planes_and_box),
        TEST(test_insert_periodic_minimum_image),
        TEST(test_insert_inside_cylinders),
        TEST(test_insert_radii_spread_uniformly),
        TEST(test_insert_single_radius),
        TEST(test_insert_optional_outputs),
        TEST(test_insert_reproducible),
        TEST(test_insert_saturates),
        TEST(test_insert_many),
        TEST(test_remove_keeps_ids_and_state),
        TEST(test_remove_all),
        TEST(test_remove_before_stepping_equals_never_added),
        TEST(test_remove_in_contact_drops_its_history),
        TEST(test_readded_particle_has_no_history),
        TEST(test_remove_in_region),
        TEST(test_types_follow_particles),
        TEST(test_frozen_type),
        TEST(test_null_handles),
        TEST(test_insert_rejects_bad_input),
        TEST(test_insert_needs_a_box),
        TEST(test_remove_particles_rejects_bad_input),
        TEST(test_remove_in_region_rejects_bad_input),
        TEST(test_types_reject_bad_input),
        TEST(test_calls_from_callback_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
