/* Results do not depend on the thread count (gran_set_threads): the same system stepped
 * on 1, 2, 3 and 4 threads ends in the same state bit for bit, down to every byte of its
 * checkpoint (positions, velocities, forces, contact history, neighbor list). The systems
 * are dense enough that the pair loop's blocks and their spills are all exercised, and
 * each contact law, periodic images, frozen particles, walls and the energy budget's
 * tracking are covered. Threads that finish take pieces of work left by the others
 * (parallel.hpp), so which thread does what varies from run to run, the more so with more
 * threads than cores, as 3 and 4 are on a 2-core machine. */
#include "support.h"

enum { NX = 24, NY = 12, NZ = 12, PARTICLES = NX * NY * NZ, MAX_THREADS = 4 };

typedef struct {
    gran_model model;
    int periodic_z; /* z periodic too: partners across the z boundary are spilled */
    int walls;      /* a floor and a ceiling (walls run after the pair loop) */
    int tracking;   /* contact tracking (its pair loop runs on one thread) */
} config;

/* Polydisperse spheres on a lattice slightly closer than their diameters, so that most
 * touch from the start, with random velocities; the bottom layer is frozen. */
static gran_system *build(const config *c, int threads) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {NX, NY, NZ + 1};
    const int periodic[3] = {1, 1, c->periodic_z};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, c->model, 2e5, 50.0, 0.5, 1);
    const double g[3] = {0.3, 0.0, -2.0};
    assert_ok(gran_set_gravity(sys, g), sys);
    double *x = calloc(3 * PARTICLES, sizeof *x), *v = calloc(3 * PARTICLES, sizeof *v);
    double *r = calloc(PARTICLES, sizeof *r), *rho = calloc(PARTICLES, sizeof *rho);
    uint64_t seed = 5;
    for (size_t i = 0; i < PARTICLES; ++i) {
        const size_t cell[3] = {i % NX, (i / NX) % NY, i / (NX * NY)};
        for (int d = 0; d < 3; ++d) {
            x[3 * i + d] = 0.5 + cell[d] + 0.02 * (splitmix_uniform(&seed) - 0.5);
            v[3 * i + d] = cell[2] == 0 ? 0.0 : splitmix_uniform(&seed) - 0.5;
        }
        r[i] = 0.5 + 0.03 * splitmix_uniform(&seed);
        rho[i] = 1.0;
    }
    assert_ok(gran_add_particles(sys, PARTICLES, x, v, NULL, r, rho, NULL), sys);
    for (size_t i = 0; i < NX * NY; ++i) assert_ok(gran_set_frozen(sys, (int64_t)i, 1), sys);
    free(x);
    free(v);
    free(r);
    free(rho);
    if (c->walls) {
        assert_ok(gran_add_wall_plane(sys, 2, 0.0, 1, NULL), sys);
        assert_ok(gran_add_wall_plane(sys, 2, NZ + 1.0, -1, NULL), sys);
    }
    if (c->tracking) assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_set_threads(sys, threads), sys);
    return sys;
}

/* The whole state as a checkpoint: what two systems must agree on, byte for byte. */
static unsigned char *checkpoint(const gran_system *sys, size_t *size) {
    assert_ok(gran_save_buffer(sys, NULL, 0, size), sys); /* asks the size */
    unsigned char *buffer = malloc(*size);
    assert_non_null(buffer);
    assert_ok(gran_save_buffer(sys, buffer, *size, size), sys);
    return buffer;
}

static void run_config(const config *c) {
    const int steps = test_quick() ? 300 : 1500;
    gran_system *reference = build(c, 1);
    assert_ok(gran_step(reference, steps / 3), reference);
    const double contacts = (double)gran_contact_count(reference) / PARTICLES;
    assert_ok(gran_step(reference, steps - steps / 3), reference);
    size_t reference_size;
    unsigned char *expected = checkpoint(reference, &reference_size);
    print_message("%s%s%s%s: %.2f contacts per particle after %d steps, %.2f after %d\n",
                  gran_model_name(c->model), c->periodic_z ? ", periodic z" : "",
                  c->walls ? ", walls" : "", c->tracking ? ", tracked" : "", contacts, steps / 3,
                  (double)gran_contact_count(reference) / PARTICLES, steps);
    assert_true(contacts > 0.3); /* dense: most particles interact */
    for (int threads = 2; threads <= MAX_THREADS; ++threads) {
        gran_system *sys = build(c, threads);
        /* in calls of other lengths, many of a single step, which must not matter
           either (each call checks its first step, and its drift bound carries over) */
        for (int done = 0, len = 1; done < steps; len = len % 9 + 1) {
            const int n = steps - done < len ? steps - done : len;
            assert_ok(gran_step(sys, n), sys);
            done += n;
        }
        size_t size;
        unsigned char *got = checkpoint(sys, &size);
        assert_systems_identical(sys, reference);
        assert_int_equal(size, reference_size);
        assert_memory_equal(got, expected, size);
        free(got);
        gran_destroy(sys);
    }
    free(expected);
    gran_destroy(reference);
}

static void test_hooke_history(void **state) {
    (void)state;
    const config c = {GRAN_HOOKE_HISTORY, 0, 0, 0};
    run_config(&c);
}

static void test_hooke_periodic_z(void **state) {
    (void)state;
    const config c = {GRAN_HOOKE, 1, 0, 0};
    run_config(&c);
}

static void test_hertz_walls(void **state) {
    (void)state;
    const config c = {GRAN_HERTZ_HISTORY, 0, 1, 0};
    run_config(&c);
}

static void test_hertzian_tracked(void **state) {
    (void)state;
    const config c = {GRAN_HERTZIAN, 0, 1, 1};
    run_config(&c);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hooke_history),
        cmocka_unit_test(test_hooke_periodic_z),
        cmocka_unit_test(test_hertz_walls),
        cmocka_unit_test(test_hertzian_tracked),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
