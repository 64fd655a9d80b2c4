/* Shared helpers for the CMocka tests. Include after the CMocka prerequisites. */
#ifndef GRAN_TEST_SUPPORT_H
#define GRAN_TEST_SUPPORT_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>

#include "gran.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- small helpers the suites share ---------------------------------------------------- */

static inline double dot3(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline double norm3(const double *a) { return sqrt(dot3(a, a)); }

static inline double sphere_mass(double radius, double density) {
    return density * 4.0 / 3.0 * M_PI * radius * radius * radius;
}

/* splitmix64 in [0, 1): small and deterministic, so that a scene is the same in every run
 * and in every code it is given to (LAMMPS included), independent of libgran's own. */
static inline double splitmix_uniform(uint64_t *state) {
    uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

/* Nonzero under `make memcheck`, where tests may use fewer steps. */
static inline int test_quick(void) { return getenv("GRAN_TEST_QUICK") != NULL; }

/* Assert a status and that the error message mentions `needle`. */
#define assert_status_msg(expr, expected, sys, needle)                                   \
    do {                                                                                 \
        gran_status st_ = (expr);                                                        \
        if (st_ != (expected))                                                           \
            fail_msg("%s returned %s (%d), expected %d; message: %s", #expr,             \
                     gran_status_string(st_), (int)st_, (int)(expected),                 \
                     gran_last_error(sys));                                              \
        if (strstr(gran_last_error(sys), (needle)) == NULL)                              \
            fail_msg("message of %s lacks \"%s\": %s", #expr, (needle),                  \
                     gran_last_error(sys));                                              \
    } while (0)

#define assert_ok(expr, sys)                                                             \
    do {                                                                                 \
        gran_status st_ = (expr);                                                        \
        if (st_ != GRAN_OK)                                                              \
            fail_msg("%s failed: %s: %s", #expr, gran_status_string(st_),                \
                     gran_last_error(sys));                                              \
    } while (0)

/* A system with a box, a timestep and a pair style: ready to step once it has particles. */
static inline gran_system *make_system(const double lo[3], const double hi[3],
                                       const int periodic[3], double dt, gran_model model,
                                       double kn, double gamma_n, double xmu, int dampflag) {
    gran_system *sys = NULL;
    assert_int_equal(gran_create(&sys), GRAN_OK);
    assert_ok(gran_set_box(sys, lo, hi, periodic), sys);
    assert_ok(gran_set_timestep(sys, dt), sys);
    assert_ok(gran_set_pair_style(sys, model, kn, gamma_n, xmu, dampflag), sys);
    return sys;
}

/* How add_lattice() fills its cells. Numbers in [0, 1) come from uniform(&seed), for each
 * particle three pairs (position, velocity) along x, y and z, then one for the radius. */
typedef struct {
    double spacing, jitter;       /* a cell's side; a centre is off the cell's by +-jitter/2 of it */
    double drift[3], spread;      /* a velocity component: drift plus up to +-spread/2 */
    double radius, radius_spread; /* radius plus up to radius_spread */
    double (*uniform)(uint64_t *state);
    uint64_t seed;
} lattice_fill;

/* One sphere of density 1 in each cell of an n[0] x n[1] x n[2] lattice from the origin,
 * pressed together where radius > spacing / 2; the caller's box is the lattice's size,
 * periodic where the lattice goes on. */
static inline void add_lattice(gran_system *sys, const size_t n[3], const lattice_fill *fill) {
    const size_t count = n[0] * n[1] * n[2];
    double *x = calloc(3 * count, sizeof *x), *v = calloc(3 * count, sizeof *v);
    double *r = calloc(count, sizeof *r), *rho = calloc(count, sizeof *rho);
    assert_non_null(x);
    assert_non_null(v);
    assert_non_null(r);
    assert_non_null(rho);
    uint64_t seed = fill->seed;
    for (size_t i = 0; i < count; ++i) {
        const size_t cell[3] = {i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])};
        for (int d = 0; d < 3; ++d) {
            x[3 * i + d] = fill->spacing * (0.5 + (double)cell[d] + fill->jitter * (fill->uniform(&seed) - 0.5));
            v[3 * i + d] = fill->drift[d] + fill->spread * (fill->uniform(&seed) - 0.5);
        }
        r[i] = fill->radius + fill->radius_spread * fill->uniform(&seed);
        rho[i] = 1.0;
    }
    assert_ok(gran_add_particles(sys, count, x, v, NULL, r, rho, NULL), sys);
    free(x);
    free(v);
    free(r);
    free(rho);
}

/* Spheres of the given radius and density 1, moving at v, into the holes (the cube
 * centres, 0.87 spacing from the corners) of every every-th cell of add_lattice()'s
 * lattice from cell first on; each cell's hole lies beyond its far corner. Returns how
 * many were added. */
static inline size_t add_to_lattice_holes(gran_system *sys, const size_t n[3], double spacing, size_t first,
                                          size_t every, double radius, const double v[3]) {
    const size_t cells = n[0] * n[1] * n[2], count = first < cells ? (cells - first + every - 1) / every : 0;
    double *x = calloc(3 * count + 1, sizeof *x), *vs = calloc(3 * count + 1, sizeof *vs);
    double *r = calloc(count + 1, sizeof *r), *rho = calloc(count + 1, sizeof *rho);
    assert_true(x && vs && r && rho);
    for (size_t k = 0; k < count; ++k) {
        const size_t i = first + k * every, cell[3] = {i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])};
        for (int d = 0; d < 3; ++d) {
            x[3 * k + d] = spacing * (1.0 + (double)cell[d]);
            vs[3 * k + d] = v[d];
        }
        r[k] = radius;
        rho[k] = 1.0;
    }
    assert_ok(gran_add_particles(sys, count, x, vs, NULL, r, rho, NULL), sys);
    free(x);
    free(vs);
    free(r);
    free(rho);
    return count;
}

/* Whether this build steps systems on OpenMP threads (gran_set_threads() takes 2). */
static inline int threads_supported(void) {
    gran_system *sys = NULL;
    assert_int_equal(gran_create(&sys), GRAN_OK);
    const gran_status st = gran_set_threads(sys, 2);
    gran_destroy(sys);
    return st == GRAN_OK;
}

/* side x side pairs of spheres 3 apart in x and y (side 1: the pair alone, in a box of
 * 20), each a frozen sphere and one that falls onto it sideways under gravity and slides
 * on it, stepped until they touch (200 steps of 1e-4, xmu 0.5): a contact whose history
 * the setup evaluation rescales once the friction is lowered. With many pairs, the
 * contacts lie in several blocks of the pair loop (at least 512 particles a block). */
static inline gran_system *sliding_pairs(size_t side) {
    const double length = fmax(20.0, 3.0 * (double)side + 10.0);
    const double lo[3] = {0, 0, 0}, hi[3] = {length, length, 20};
    static const int open[3] = {0, 0, 0};
    gran_system *sys = make_system(lo, hi, open, 1e-4, GRAN_HOOKE_HISTORY, 2000, 50, 0.5, 1);
    const double g[3] = {0, 0, -10};
    const size_t pairs = side * side;
    double *x = calloc(6 * pairs, sizeof *x), *v = calloc(6 * pairs, sizeof *v);
    double *r = calloc(2 * pairs, sizeof *r), *rho = calloc(2 * pairs, sizeof *rho);
    assert_non_null(x);
    assert_non_null(v);
    assert_non_null(r);
    assert_non_null(rho);
    for (size_t k = 0; k < pairs; ++k) {
        const double at[3] = {5.0 + 3.0 * (double)(k % side), 5.0 + 3.0 * (double)(k / side), 5.0};
        const double offset[3] = {0.3, 0.0, 0.95};
        for (int d = 0; d < 3; ++d) {
            x[6 * k + d] = at[d];
            x[6 * k + 3 + d] = at[d] + offset[d];
        }
        v[6 * k + 3] = 0.5;
        r[2 * k] = r[2 * k + 1] = 0.5;
        rho[2 * k] = rho[2 * k + 1] = 1.0;
    }
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, 2 * pairs, x, v, NULL, r, rho, NULL), sys);
    for (size_t k = 0; k < pairs; ++k) assert_ok(gran_set_frozen(sys, (int64_t)(2 * k), 1), sys);
    assert_ok(gran_step(sys, 200), sys);
    assert_true(gran_contact_count(sys) == pairs);
    free(x);
    free(v);
    free(r);
    free(rho);
    return sys;
}

/* Everything observable about the particles, for "unchanged" and "identical" checks. */
typedef struct {
    size_t n;
    int64_t step;
    double *x, *v, *omega, *f, *t, *r, *m;
    int32_t *image;
} snapshot;

static inline snapshot take_snapshot(const gran_system *sys) {
    snapshot s;
    size_t n = gran_count(sys);
    size_t cap = n ? n : 1;
    s.n = n;
    s.step = gran_current_step(sys);
    s.x = calloc(3 * cap, sizeof(double));
    s.v = calloc(3 * cap, sizeof(double));
    s.omega = calloc(3 * cap, sizeof(double));
    s.f = calloc(3 * cap, sizeof(double));
    s.t = calloc(3 * cap, sizeof(double));
    s.r = calloc(cap, sizeof(double));
    s.m = calloc(cap, sizeof(double));
    s.image = calloc(3 * cap, sizeof(int32_t));
    assert_int_equal(gran_get_positions(sys, s.x, cap), GRAN_OK);
    assert_int_equal(gran_get_velocities(sys, s.v, cap), GRAN_OK);
    assert_int_equal(gran_get_omegas(sys, s.omega, cap), GRAN_OK);
    assert_int_equal(gran_get_forces(sys, s.f, cap), GRAN_OK);
    assert_int_equal(gran_get_torques(sys, s.t, cap), GRAN_OK);
    assert_int_equal(gran_get_radii(sys, s.r, cap), GRAN_OK);
    assert_int_equal(gran_get_masses(sys, s.m, cap), GRAN_OK);
    assert_int_equal(gran_get_images(sys, s.image, cap), GRAN_OK);
    return s;
}

static inline void free_snapshot(snapshot *s) {
    free(s->x); free(s->v); free(s->omega); free(s->f); free(s->t);
    free(s->r); free(s->m); free(s->image);
}

/* Bitwise equality of two snapshots. */
static inline void assert_snapshots_identical(const snapshot *a, const snapshot *b) {
    assert_int_equal(a->n, b->n);
    assert_int_equal(a->step, b->step);
    size_t n = a->n;
    assert_memory_equal(a->x, b->x, 3 * n * sizeof(double) + (n == 0));
    assert_memory_equal(a->v, b->v, 3 * n * sizeof(double) + (n == 0));
    assert_memory_equal(a->omega, b->omega, 3 * n * sizeof(double) + (n == 0));
    assert_memory_equal(a->f, b->f, 3 * n * sizeof(double) + (n == 0));
    assert_memory_equal(a->t, b->t, 3 * n * sizeof(double) + (n == 0));
    assert_memory_equal(a->r, b->r, n * sizeof(double) + (n == 0));
    assert_memory_equal(a->m, b->m, n * sizeof(double) + (n == 0));
    assert_memory_equal(a->image, b->image, 3 * n * sizeof(int32_t) + (n == 0));
}

/* Assert that two systems are in the same state, bit for bit. */
static inline void assert_systems_identical(const gran_system *a, const gran_system *b) {
    snapshot sa = take_snapshot(a), sb = take_snapshot(b);
    assert_snapshots_identical(&sa, &sb);
    free_snapshot(&sa);
    free_snapshot(&sb);
}

/* Assert that a system's state equals an earlier snapshot, bit for bit. */
static inline void assert_unchanged(const gran_system *sys, const snapshot *before) {
    snapshot now = take_snapshot(sys);
    assert_snapshots_identical(before, &now);
    free_snapshot(&now);
}

#endif
