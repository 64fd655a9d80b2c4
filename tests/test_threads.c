/* Distinct systems may be used from different threads at once (gran.h): four systems
 * stepped in four threads at the same time end bit for bit where the same four end when
 * stepped one after another. `make tsan` runs this suite under ThreadSanitizer, which
 * would report any shared state touched without synchronization. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <pthread.h>

enum { SYSTEMS = 4, PARTICLES = 250, STEPS = 3000 };

/* A small periodic gas, different for each k (model and seed), with walls and tracking
 * so that every part of a step runs. */
static gran_system *build(int k) {
    static const double lo[3] = {0, 0, 0}, hi[3] = {8, 8, 8};
    static const int periodic[3] = {1, 1, 0};
    const gran_model models[SYSTEMS] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY,
                                        GRAN_HERTZIAN};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, models[k], 2e5, 50.0, 0.5, 1);
    const double g[3] = {0.1, 0.0, -1.0}, v[3] = {0.5, -0.3, -1.0};
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, 1, NULL), sys);
    assert_ok(gran_insert_random(sys, lo, hi, PARTICLES, 0.4, 0.5, 1.0, v,
                                 (uint64_t)(17 + k), NULL, NULL),
              sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    return sys;
}

typedef struct {
    gran_system *sys;
    gran_status status;
} job;

static void *run(void *arg) {
    job *j = arg;
    j->status = gran_step(j->sys, STEPS);
    return NULL;
}

static void test_threads_match_sequential(void **state) {
    (void)state;
    job parallel[SYSTEMS];
    gran_system *sequential[SYSTEMS];
    pthread_t threads[SYSTEMS];
    for (int k = 0; k < SYSTEMS; ++k) {
        parallel[k].sys = build(k);
        sequential[k] = build(k);
    }
    for (int k = 0; k < SYSTEMS; ++k)
        assert_int_equal(pthread_create(&threads[k], NULL, run, &parallel[k]), 0);
    for (int k = 0; k < SYSTEMS; ++k) {
        assert_int_equal(pthread_join(threads[k], NULL), 0);
        assert_ok(parallel[k].status, parallel[k].sys);
    }
    for (int k = 0; k < SYSTEMS; ++k) {
        assert_ok(gran_step(sequential[k], STEPS), sequential[k]);
        assert_systems_identical(parallel[k].sys, sequential[k]);
        gran_energy a, b;
        assert_ok(gran_get_energy_budget(parallel[k].sys, &a), parallel[k].sys);
        assert_ok(gran_get_energy_budget(sequential[k], &b), sequential[k]);
        assert_memory_equal(&a, &b, sizeof a);
        assert_true(b.dissipated_normal > 0.0); /* the particles did collide */
        gran_destroy(parallel[k].sys);
        gran_destroy(sequential[k]);
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_threads_match_sequential)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
