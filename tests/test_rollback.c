/* Refused calls change nothing, and inputs at the edges of the double range are
 * refused or handled, never a trap or a silent loss. Each case here once failed. */
#define _GNU_SOURCE /* feenableexcept */
#include "support.h"

#include <fenv.h>

static const double LO[3] = {0, 0, 0}, HI[3] = {20, 20, 20};
static const int OPEN[3] = {0, 0, 0};

/* A refused first step after a state change must not scramble forces, although
 * the setup reorders storage: particles added later sort before the first ones. */
static void test_refused_setup_keeps_forces_per_id(void **state) {
    (void)state;
    gran_system *sys = make_system(LO, HI, OPEN, 1e-4, GRAN_HOOKE_HISTORY, 2000, 50, 0.5, 1);
    const double g[3] = {0, 0, -10};
    const double x[12] = {15, 15, 1, 15, 15, 2.0, 1, 1, 1, 1, 1, 1.95};
    const double r[4] = {0.5, 0.5, 0.5, 0.5}, rho[4] = {1, 2, 3, 4};
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, 2, x, NULL, NULL, r, rho, NULL), sys);
    assert_ok(gran_step(sys, 3), sys);
    assert_ok(gran_add_particles(sys, 2, x + 6, NULL, NULL, r + 2, rho + 2, NULL), sys);
    snapshot before = take_snapshot(sys);
    assert_ok(gran_set_timestep(sys, 10.0), sys);
    assert_int_equal(gran_step(sys, 1), GRAN_ERR_UNSTABLE);
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    gran_destroy(sys);
}

/* Two systems through the same setters, one with a refused step in between, go on
 * identically: what the setup evaluation changed of the history was undone, the Coulomb
 * rescaling of sliding contacts (with the friction lowered) or the erasing of opened
 * ones (with the upper spheres lifted off), whose slots go back to their blocks' pools.
 * With many pairs on two threads, the blocks of the pair loop save what they change in
 * parallel, each in a list of its own. */
typedef enum { RESCALED, OPENED } history_change;

static void refused_setup_keeps_history(size_t side, int threads, history_change change) {
    if (threads > 1 && !threads_supported()) skip();
    gran_system *a = sliding_pairs(side), *b = sliding_pairs(side);
    gran_system *both[2] = {a, b};
    const size_t n = gran_count(a);
    double *x = malloc(3 * n * sizeof *x), *lifted = malloc(3 * n * sizeof *lifted);
    assert_non_null(x);
    assert_non_null(lifted);
    assert_ok(gran_get_positions(a, x, n), a);
    memcpy(lifted, x, 3 * n * sizeof *x);
    for (size_t k = 1; k < n; k += 2) lifted[3 * k + 2] += 0.02; /* ids 1, 3, ...: the upper spheres */
    for (int k = 0; k < 2; ++k) {
        assert_ok(gran_set_threads(both[k], threads), both[k]);
        if (change == RESCALED) assert_ok(gran_set_pair_style(both[k], GRAN_HOOKE_HISTORY, 2000, 50, 0.001, 1), both[k]);
        else assert_ok(gran_set_positions(both[k], lifted, n), both[k]);
        assert_ok(gran_set_timestep(both[k], 1.0), both[k]);
        if (k == 0) assert_int_equal(gran_step(a, 1), GRAN_ERR_UNSTABLE);
        if (change == RESCALED) assert_ok(gran_set_pair_style(both[k], GRAN_HOOKE_HISTORY, 2000, 50, 0.5, 1), both[k]);
        else assert_ok(gran_set_positions(both[k], x, n), both[k]);
        assert_ok(gran_set_timestep(both[k], 1e-4), both[k]);
        assert_ok(gran_step(both[k], 50), both[k]);
    }
    assert_systems_identical(a, b);
    free(x);
    free(lifted);
    gran_destroy(a);
    gran_destroy(b);
}

/* One pair, on one thread. */
static void test_refused_setup_keeps_history(void **state) {
    (void)state;
    refused_setup_keeps_history(1, 1, RESCALED);
    refused_setup_keeps_history(1, 1, OPENED);
}

/* 1600 pairs: 3200 particles in 7 blocks */
static void test_refused_threaded_setup_keeps_history(void **state) {
    (void)state;
    refused_setup_keeps_history(40, 2, RESCALED);
    refused_setup_keeps_history(40, 2, OPENED);
}

/* A step refused as unstable leaves a system that can be inspected, saved and loaded,
 * and the message names the particle and the step: here a particle given a speed that
 * would carry it past skin/2 (0.05) in one step of 1e-4. */
static void test_unstable_run_can_be_saved(void **state) {
    (void)state;
    gran_system *sys = sliding_pairs(1);
    const double v[6] = {0, 0, 0, 600.0, 0, 0}; /* 0.06 per step */
    assert_ok(gran_set_velocities(sys, v, 2), sys);
    const gran_status st = gran_step(sys, 100);
    assert_int_equal(st, GRAN_ERR_UNSTABLE);
    assert_non_null(strstr(gran_last_error(sys), "particle 1"));
    assert_non_null(strstr(gran_last_error(sys), "step"));
    size_t size = 0;
    assert_ok(gran_save_buffer(sys, NULL, 0, &size), sys);
    void *bytes = malloc(size);
    assert_ok(gran_save_buffer(sys, bytes, size, &size), sys);
    gran_system *loaded = NULL;
    assert_ok(gran_load_buffer(bytes, size, &loaded), loaded);
    assert_systems_identical(sys, loaded);
    free(bytes);
    gran_destroy(sys);
    gran_destroy(loaded);
}

/* A box whose length overflows would make every distance NaN: refused. */
static void test_box_length_overflow_is_refused(void **state) {
    (void)state;
    gran_system *sys = NULL;
    const double lo[3] = {-1e308, 0, 0}, hi[3] = {1e308, 1, 1};
    assert_int_equal(gran_create(&sys), GRAN_OK);
    assert_status_msg(gran_set_box(sys, lo, hi, OPEN), GRAN_ERR_INVALID, sys, "overflows");
    gran_destroy(sys);
}

/* Radii whose mass or moment of inertia leaves the range of doubles are refused,
 * naming the radius, and nothing is added. */
static void test_mass_out_of_range_is_refused(void **state) {
    (void)state;
    gran_system *sys = make_system(LO, HI, OPEN, 1e-4, GRAN_HOOKE, 2000, 50, 0.5, 1);
    const double x[6] = {1, 1, 1, 3, 3, 3}, rho[2] = {1, 1};
    const double tiny[2] = {0.5, 1e-110}, huge[2] = {0.5, 1e110};
    assert_status_msg(gran_add_particles(sys, 2, x, NULL, NULL, tiny, rho, NULL),
                      GRAN_ERR_INVALID, sys, "radius[1]");
    assert_status_msg(gran_add_particles(sys, 2, x, NULL, NULL, huge, rho, NULL),
                      GRAN_ERR_INVALID, sys, "radius[1]");
    assert_int_equal(gran_count(sys), 0);
    gran_destroy(sys);
}

/* A count beyond the limit is refused before any array is read (these hold one
 * particle each). */
static void test_huge_count_is_refused_before_reading(void **state) {
    (void)state;
    gran_system *sys = make_system(LO, HI, OPEN, 1e-4, GRAN_HOOKE, 2000, 50, 0.5, 1);
    const double x[3] = {1, 1, 1}, r[1] = {0.5}, rho[1] = {1};
    const size_t n = (size_t)1 << 40;
    assert_status_msg(gran_add_particles(sys, n, x, NULL, NULL, r, rho, NULL), GRAN_ERR_RANGE,
                      sys, "limit");
    assert_int_equal(gran_count(sys), 0);
    gran_destroy(sys);
}

/* Stepping with no particles, periodic or not, is fine even with floating-point
 * exceptions trapping. */
static void test_empty_system_steps_without_traps(void **state) {
    (void)state;
    const int periodic[3] = {1, 1, 1};
    const int *axes[2] = {OPEN, periodic};
    for (int k = 0; k < 2; ++k) {
        gran_system *sys = make_system(LO, HI, axes[k], 1e-4, GRAN_HOOKE_HISTORY, 2000, 50, 0.5, 1);
        feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
        gran_status st = gran_step(sys, 10);
        fedisableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
        assert_int_equal(st, GRAN_OK);
        assert_int_equal(gran_current_step(sys), 10);
        gran_destroy(sys);
    }
}

/* A dense pile steps with floating-point exceptions trapping, for every law, and the
 * traps are still on afterwards; stepped on without traps, it raises no invalid,
 * divide-by-zero or overflow flag. The vector lanes, which may form values their
 * selects discard (a division by zero in a lane of a frozen particle, say), set the
 * caller's floating-point environment aside while they run and put it back. The pile has sliding contacts, a frozen particle, a floor, limit_damping (the
 * attractive normal forces it clamps) and, for one pass, kt = 0 (the Coulomb rescaling's
 * division by kt). */
static void test_dense_steps_without_traps(void **state) {
    (void)state;
    enum { N = 6 * 6 * 6 };
    const gran_model models[4] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY, GRAN_HERTZIAN};
    const int periodic[3] = {1, 1, 0};
    const double lo[3] = {0, 0, 0}, hi[3] = {6, 6, 12}, g[3] = {0.5, 0, -9.81};
    double x[3 * N], v[3 * N], w[3 * N], r[N], rho[N];
    for (int m = 0; m < 4; ++m)
        for (int kt_zero = 0; kt_zero < 2; ++kt_zero) {
            gran_system *sys = make_system(lo, hi, periodic, 5e-5, models[m], 2e5, 50, 0.5, 1);
            uint64_t seed = 11;
            for (size_t i = 0; i < N; ++i) {
                const size_t c[3] = {i % 6, (i / 6) % 6, i / 36};
                for (int d = 0; d < 3; ++d) {
                    x[3 * i + d] = c[d] * (d == 2 ? 0.95 : 1.0) + 0.5;
                    v[3 * i + d] = splitmix_uniform(&seed) - 0.5;
                    w[3 * i + d] = 10.0 * (splitmix_uniform(&seed) - 0.5);
                }
                r[i] = 0.5;
                rho[i] = 1.0;
            }
            assert_ok(gran_add_particles(sys, N, x, v, w, r, rho, NULL), sys);
            assert_ok(gran_set_gravity(sys, g), sys);
            assert_ok(gran_set_frozen(sys, 3, 1), sys);
            assert_ok(gran_set_limit_damping(sys, 1), sys);
            if (kt_zero) assert_ok(gran_set_tangential(sys, 0.0, 25.0), sys);
            int id = -1;
            assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, &id), sys);
            feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
            const int enabled = fegetexcept(); /* none under Valgrind, which does not trap */
            const gran_status st = gran_step(sys, 400);
            const int traps = fegetexcept(); /* the caller's, put back */
            fedisableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
            assert_ok(st, sys);
            assert_int_equal(traps, enabled);
            /* without traps, no flag is raised that the arithmetic as written would not */
            feclearexcept(FE_ALL_EXCEPT);
            assert_ok(gran_step(sys, 100), sys);
            assert_int_equal(fetestexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW), 0);
            assert_true(gran_contact_count(sys) > N);
            gran_destroy(sys);
        }
}

/* Freezing a particle zeroes what it reports at once, not only after a step. */
static void test_freezing_zeroes_reported_force(void **state) {
    (void)state;
    gran_system *sys = make_system(LO, HI, OPEN, 1e-4, GRAN_HOOKE, 2000, 50, 0.5, 1);
    const double g[3] = {0, 0, -1}, x[3] = {5, 5, 5}, r[1] = {0.5}, rho[1] = {1};
    double f[3], t[3];
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, 1, x, NULL, NULL, r, rho, NULL), sys);
    assert_ok(gran_step(sys, 2), sys);
    assert_ok(gran_get_forces(sys, f, 1), sys);
    assert_true(f[2] < 0.0);
    assert_ok(gran_set_frozen(sys, 0, 1), sys);
    assert_ok(gran_get_forces(sys, f, 1), sys);
    assert_ok(gran_get_torques(sys, t, 1), sys);
    for (int k = 0; k < 3; ++k) {
        assert_true(f[k] == 0.0);
        assert_true(t[k] == 0.0);
    }
    gran_destroy(sys);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_refused_setup_keeps_forces_per_id),
        cmocka_unit_test(test_refused_setup_keeps_history),
        cmocka_unit_test(test_refused_threaded_setup_keeps_history),
        cmocka_unit_test(test_unstable_run_can_be_saved),
        cmocka_unit_test(test_box_length_overflow_is_refused),
        cmocka_unit_test(test_mass_out_of_range_is_refused),
        cmocka_unit_test(test_huge_count_is_refused_before_reading),
        cmocka_unit_test(test_empty_system_steps_without_traps),
        cmocka_unit_test(test_dense_steps_without_traps),
        cmocka_unit_test(test_freezing_zeroes_reported_force),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
