/* Out of memory, simulated: tests/nomem_hook.cpp replaces operator new so that the k-th
 * allocation from now fails. Each operation is tried with k = 0, 1, 2, ... until it
 * succeeds. Every failure must return GRAN_ERR_NOMEM (never abort or leak), leave the
 * state as it was (bitwise, for the calls that promise all-or-nothing), and leave a system
 * that then works: the successful attempt must give what a run without failures gives. */
#include "support.h"

void nomem_fail_after(long allocations);

typedef gran_status (*operation)(gran_system *sys);

enum { N = 400 };

/* n particles falling into a box of side l onto a floor, with contact tracking. */
static gran_system *falling(size_t n, double l, int tracking) {
    const double lo[3] = {0, 0, 0}, hi[3] = {l, l, 10};
    static const int periodic[3] = {1, 1, 0};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 1);
    const double g[3] = {0, 0, -1}, v[3] = {0.2, 0.0, -1.0};
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, 1, NULL), sys);
    assert_ok(gran_insert_random(sys, lo, hi, n, 0.4, 0.5, 1.0, v, 3, NULL, NULL), sys);
    assert_ok(gran_track_contacts(sys, tracking), sys);
    assert_ok(gran_step(sys, 300), sys); /* contacts and history exist */
    return sys;
}

static gran_system *scene(void) { return falling(N, 10, 1); }

static gran_status add_some(gran_system *sys) {
    const double x[6] = {1, 1, 9, 3, 3, 9}, r[2] = {0.3, 0.3}, rho[2] = {1, 1};
    return gran_add_particles(sys, 2, x, NULL, NULL, r, rho, NULL);
}
static gran_status insert_some(gran_system *sys) {
    const double lo[3] = {0, 0, 7}, hi[3] = {10, 10, 10};
    return gran_insert_random(sys, lo, hi, 40, 0.3, 0.4, 1.0, NULL, 9, NULL, NULL);
}
static gran_status remove_some(gran_system *sys) {
    const int64_t ids[3] = {5, 17, 200};
    return gran_remove_particles(sys, 3, ids);
}
static gran_status add_wall(gran_system *sys) { return gran_add_wall_cylinder(sys, 2, 5, 5, 6, NULL); }
static gran_status set_history(gran_system *sys) {
    const double s[3] = {1e-4, 0, 0};
    return gran_set_contact_history(sys, 1, 2, s);
}
static gran_status hold_forces(gran_system *sys) {
    static double f[3 * (N + 2)];
    return gran_set_external(sys, f, NULL, gran_count(sys));
}
static gran_status checkpoint(gran_system *sys) {
    size_t size = 0;
    gran_status st = gran_save_buffer(sys, NULL, 0, &size);
    if (st != GRAN_OK) return st;
    void *buffer = malloc(size);
    st = gran_save_buffer(sys, buffer, size, &size);
    if (st == GRAN_OK) {
        gran_system *loaded = NULL;
        st = gran_load_buffer(buffer, size, &loaded);
        gran_destroy(loaded);
    }
    free(buffer);
    return st;
}

/* Two particles in a LAMMPS data file (in the working directory), with new ids. */
static const char *const DATA = "nomem.data";
static gran_status read_data(gran_system *sys) { return gran_read_lammps_data(sys, DATA, NULL); }
static void write_data(void) {
    FILE *out = fopen(DATA, "w");
    assert_non_null(out);
    fputs("nomem\n\n2 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms\n\n"
          "1 1 0.6 1 1 1 9\n2 1 0.6 1 3 3 9\n", out);
    assert_int_equal(fclose(out), 0);
}

/* op(sys) with allocation k failing: whether it was refused (with GRAN_ERR_NOMEM, or the
 * test fails) rather than done. */
static int refused(const char *name, operation op, gran_system *sys, long k) {
    nomem_fail_after(k);
    const gran_status st = op(sys);
    nomem_fail_after(-1);
    if (st == GRAN_OK) return 0;
    if (st != GRAN_ERR_NOMEM)
        fail_msg("%s with allocation %ld failing returned %s: %s", name, k, gran_status_string(st),
                 gran_last_error(sys));
    return 1;
}

/* For the calls that promise all-or-nothing: each failure leaves the state bitwise. */
static void all_or_nothing(const char *name, operation op) {
    gran_system *sys = scene();
    long failures = 0;
    for (long k = 0;; ++k) {
        snapshot before = take_snapshot(sys);
        if (!refused(name, op, sys, k)) {
            free_snapshot(&before);
            break;
        }
        assert_unchanged(sys, &before);
        free_snapshot(&before);
        ++failures;
    }
    /* the system still steps as a fresh twin that never ran out does */
    gran_system *twin = scene();
    assert_ok(op(twin), twin);
    assert_ok(gran_step(sys, 200), sys);
    assert_ok(gran_step(twin, 200), twin);
    assert_systems_identical(sys, twin);
    print_message("%-22s %ld allocation failures, each refused cleanly\n", name, failures);
    assert_true(failures > 0); /* the call does allocate: the test reached it */
    gran_destroy(sys);
    gran_destroy(twin);
}

static void test_setters_all_or_nothing(void **state) {
    (void)state;
    all_or_nothing("gran_add_particles", add_some);
    all_or_nothing("gran_insert_random", insert_some);
    all_or_nothing("gran_remove_particles", remove_some);
    all_or_nothing("gran_add_wall_cylinder", add_wall);
    all_or_nothing("gran_set_contact_history", set_history);
    all_or_nothing("gran_set_external", hold_forces);
    all_or_nothing("save and load buffer", checkpoint);
    write_data();
    all_or_nothing("gran_read_lammps_data", read_data);
    remove(DATA);
}

/* The system of step_runs_out(), before the call that fails. */
static gran_system *before_step(int threads, int mid_step) {
    /* on threads, enough particles for several blocks of the pair loop, and no
       tracking, which runs it on one thread */
    gran_system *sys = threads > 1 ? falling(3000, 24, 0) : scene();
    assert_ok(gran_set_skin(sys, 0.05), sys); /* a setup, and rebuilds soon */
    assert_ok(gran_set_threads(sys, threads), sys);
    if (mid_step) assert_ok(gran_step(sys, 1), sys);
    return sys;
}

/* gran_step may run out in its setup (then nothing changed) or mid-step, while the
 * neighbor list is rebuilt or forces are evaluated (then the steps before are kept, the
 * contacts and the budget wait for the next call, and that call starts with a setup).
 * Either way it returns GRAN_ERR_NOMEM, the system goes on stepping, and the energy
 * budget still balances. A system whose setup ran out then goes on as one that never
 * failed, to the bit: its evaluation's changes to forces and history were all put back,
 * on threads too. With mid_step, the setup has been done before the failing call, so
 * that every failure comes mid-step. */
static void step_runs_out(int threads, int mid_step) {
    long failures = 0, in_setup = 0;
    gran_system *twin = before_step(threads, mid_step);
    assert_ok(gran_step(twin, 200), twin);
    /* every allocation in turn, but a sample of them in the setup alone */
    for (long k = 0;; k += threads > 1 || mid_step ? 1 : 1 + k / 4) {
        gran_system *sys = before_step(threads, mid_step);
        nomem_fail_after(k);
        /* mid-step, long enough for rebuilds, new contacts and a reordering */
        const gran_status st = gran_step(sys, threads > 1 ? 50 : mid_step ? 2000 : 200);
        nomem_fail_after(-1);
        if (st == GRAN_OK) {
            gran_destroy(sys);
            break;
        }
        if (st != GRAN_ERR_NOMEM)
            fail_msg("gran_step with allocation %ld failing returned %s: %s", k,
                     gran_status_string(st), gran_last_error(sys));
        ++failures;
        const int setup_failed = strstr(gran_last_error(sys), "restarts with a setup evaluation") == NULL;
        if (mid_step) {
            assert_false(setup_failed);
            gran_energy e;
            assert_status_msg(gran_get_energy_budget(sys, &e), GRAN_ERR_STATE, sys, "failed in the middle");
        }
        assert_ok(gran_step(sys, 200), sys);
        if (setup_failed) {
            assert_systems_identical(sys, twin);
            ++in_setup;
        }
        if (threads == 1) { /* the budget needs contact tracking */
            gran_energy e;
            assert_ok(gran_get_energy_budget(sys, &e), sys);
            const double scale = fmax(fabs(e.initial), fabs(e.gravitational));
            if (!(fabs(e.balance_error) <= 1e-8 * scale))
                fail_msg("allocation %ld failing: balance error %g of a scale %g", k, e.balance_error, scale);
        } else {
            double translational, rotational;
            assert_ok(gran_get_energy(sys, &translational, &rotational), sys);
            assert_true(isfinite(translational) && isfinite(rotational) && translational > 0.0);
        }
        gran_destroy(sys);
    }
    print_message("gran_step on %d threads%s: %ld allocation failures, each survived (%ld in the setup)\n",
                  threads, mid_step ? ", set up before" : "", failures, in_setup);
    assert_true(failures > 0);
    assert_true(mid_step || in_setup > 0);
    gran_destroy(twin);
}

static void test_step_runs_out(void **state) {
    (void)state;
    step_runs_out(1, 0);
}

/* A balance within 1e-8 of the scale after each (the worst seen is 4e-9): a step cut
 * short once left gravity's half kick unbalanced (4e-4 of it), and once booked a partial
 * evaluation's springs. */
static void test_step_runs_out_mid_step(void **state) {
    (void)state;
    step_runs_out(1, 1);
}

/* The same on 2 threads, where an allocation can fail in either thread (about a third
 * of them fail in the other thread, in its parts of the neighbor search). */
static void test_threaded_step_runs_out(void **state) {
    (void)state;
    if (!threads_supported()) skip();
    step_runs_out(2, 0);
}

/* A setup evaluation that rescales the history of contacts in every block of the pair
 * loop, running out while the blocks save what they change (each in a list of its own):
 * with the friction raised again, the system goes on as one that never took the call,
 * to the bit. On 2 threads, the blocks save in parallel; with contact tracking, on one
 * thread, each contact is also recorded as it is evaluated. This checks that nothing is
 * changed before it is saved; test_rollback checks that everything changed is saved. */
static gran_system *with_friction(gran_system *sys, double xmu) {
    assert_ok(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 2000, 50, xmu, 1), sys);
    return sys;
}
static gran_system *lowered_friction(int threads, int tracking) {
    gran_system *sys = sliding_pairs(23); /* 1058 particles in 3 blocks, both phases */
    assert_ok(gran_set_threads(sys, threads), sys);
    assert_ok(gran_track_contacts(sys, tracking), sys);
    return with_friction(sys, 0.001);
}

static gran_status step_once(gran_system *sys) { return gran_step(sys, 1); }

/* gran_step(sys, 1) with allocation k failing: whether it was refused, and whether in its
 * setup, which then changed nothing (one that ran out in the step after the setup kept
 * the setup). */
static int step_refused(gran_system *sys, long k, int *in_setup) {
    if (!refused("gran_step", step_once, sys, k)) return 0;
    *in_setup = strstr(gran_last_error(sys), "restarts with a setup evaluation") == NULL;
    return 1;
}

static void setup_runs_out_saving(int threads, int tracking) {
    gran_system *twin = with_friction(lowered_friction(threads, tracking), 0.5);
    assert_ok(gran_step(twin, 50), twin);
    long failures = 0;
    int in_setup = 0;
    for (long k = 0;; ++k) {
        gran_system *sys = lowered_friction(threads, tracking);
        if (!step_refused(sys, k, &in_setup)) {
            gran_destroy(sys);
            break;
        }
        failures += in_setup;
        assert_ok(gran_step(with_friction(sys, 0.5), 50), sys);
        if (in_setup) assert_systems_identical(sys, twin);
        gran_destroy(sys);
    }
    print_message("a saving setup on %d threads%s: %ld allocation failures, each put back\n", threads,
                  tracking ? ", tracking contacts" : "", failures);
    assert_true(failures > 0);
    gran_destroy(twin);
}

/* On 2 threads, where the blocks save in parallel. */
static void test_threaded_setup_runs_out_saving(void **state) {
    (void)state;
    if (!threads_supported()) skip();
    setup_runs_out_saving(2, 0);
}

/* With contact tracking, on one thread: each contact is recorded as it is evaluated, and
 * its history is saved before the record, which may run out. */
static void test_tracked_setup_runs_out_saving(void **state) {
    (void)state;
    setup_runs_out_saving(1, 1);
}

/* A pressed periodic lattice of 1536 spheres, three blocks of the pair loop's rows,
 * stepped so that its contacts hold history where the style keeps it. */
enum { BLOCKS_X = 16, BLOCKS_Y = 12, BLOCKS_Z = 8, BLOCKS_N = BLOCKS_X * BLOCKS_Y * BLOCKS_Z };
static const double blocks_spacing = 0.98;
static gran_system *pressed_blocks(gran_model model) {
    const double lo[3] = {0, 0, 0},
                 hi[3] = {BLOCKS_X * blocks_spacing, BLOCKS_Y * blocks_spacing, BLOCKS_Z * blocks_spacing};
    static const int periodic[3] = {1, 1, 1};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, model, 2e5, 50.0, 0.5, 1);
    static const size_t cells[3] = {BLOCKS_X, BLOCKS_Y, BLOCKS_Z};
    const lattice_fill fill = {.spacing = blocks_spacing, .jitter = 0.02, .drift = {0.0, 0.0, 0.0}, .spread = 0.2,
                               .radius = 0.5, .radius_spread = 0.01, .uniform = splitmix_uniform, .seed = 3};
    add_lattice(sys, cells, &fill);
    assert_ok(gran_step(sys, 50), sys);
    return sys;
}
/* Every other sphere out: two blocks left. */
static gran_status remove_every_other(gran_system *sys) {
    static int64_t ids[BLOCKS_N / 2];
    for (int k = 0; k < BLOCKS_N / 2; ++k) ids[k] = 2 * k + 1;
    return gran_remove_particles(sys, BLOCKS_N / 2, ids);
}
/* A smaller sphere in the hole of every other cell, touching none: five blocks. */
static void add_to_holes(gran_system *sys) {
    static const size_t cells[3] = {BLOCKS_X, BLOCKS_Y, BLOCKS_Z};
    static const double at_rest[3] = {0.0, 0.0, 0.0};
    add_to_lattice_holes(sys, cells, blocks_spacing, 0, 2, 0.2, at_rest);
}

/* A removal refused at each of its allocations leaves the state as it was, and the system
 * then steps as a twin that never took the call, to the bit: the neighbor list as well
 * was left whole. (Without history, the list used to be emptied before the last
 * allocation, and the next steps ran on no pairs.) */
static void refused_removal_steps_on(gran_model model) {
    gran_system *twin = pressed_blocks(model);
    assert_ok(gran_step(twin, 20), twin);
    long failures = 0;
    for (long k = 0;; ++k) {
        gran_system *sys = pressed_blocks(model);
        snapshot before = take_snapshot(sys);
        const size_t listed = gran_neighbor_count(sys);
        if (!refused("gran_remove_particles", remove_every_other, sys, k)) {
            free_snapshot(&before);
            gran_destroy(sys);
            break;
        }
        assert_unchanged(sys, &before);
        assert_int_equal(gran_neighbor_count(sys), listed);
        assert_ok(gran_step(sys, 20), sys);
        assert_systems_identical(sys, twin);
        free_snapshot(&before);
        gran_destroy(sys);
        ++failures;
    }
    print_message("%s: %ld allocation failures of the removal, each refused cleanly\n", gran_model_name(model),
                  failures);
    assert_true(failures > 0);
    gran_destroy(twin);
}

static void test_refused_removal_steps_on(void **state) {
    (void)state;
    refused_removal_steps_on(GRAN_HOOKE);
    refused_removal_steps_on(GRAN_HOOKE_HISTORY);
}

/* The setup after an insertion that takes the lattice from three blocks to five, running
 * out at each of its allocations (the history moves to the pools of the new blocks):
 * the system then goes on as a twin that never failed, to the bit. */
static void test_setup_after_insertion_runs_out(void **state) {
    (void)state;
    gran_system *twin = pressed_blocks(GRAN_HOOKE_HISTORY);
    add_to_holes(twin);
    assert_ok(gran_step(twin, 20), twin);
    long failures = 0, setups = 0;
    for (long k = 0;; ++k) {
        gran_system *sys = pressed_blocks(GRAN_HOOKE_HISTORY);
        add_to_holes(sys);
        int in_setup = 0;
        if (!step_refused(sys, k, &in_setup)) {
            gran_destroy(sys);
            break;
        }
        ++failures;
        if (in_setup) {
            ++setups;
            assert_ok(gran_step(sys, 20), sys);
            assert_systems_identical(sys, twin);
        }
        gran_destroy(sys);
    }
    print_message("the step after an insertion: %ld allocation failures, %ld in the setup, each survived\n",
                  failures, setups);
    assert_true(setups > 0);
    gran_destroy(twin);
}

int main(void) {
    /* Valgrind, for one, puts its own operator new in front of the library's calls */
    gran_system *probe = NULL;
    nomem_fail_after(0);
    const gran_status st = gran_create(&probe);
    nomem_fail_after(-1);
    if (st == GRAN_OK) {
        gran_destroy(probe);
        printf("libgran's allocations do not reach the failing allocator (Valgrind?): skipped\n");
        return 0;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_setters_all_or_nothing),
        cmocka_unit_test(test_step_runs_out),
        cmocka_unit_test(test_step_runs_out_mid_step),
        cmocka_unit_test(test_threaded_step_runs_out),
        cmocka_unit_test(test_threaded_setup_runs_out_saving),
        cmocka_unit_test(test_tracked_setup_runs_out_saving),
        cmocka_unit_test(test_refused_removal_steps_on),
        cmocka_unit_test(test_setup_after_insertion_runs_out),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
