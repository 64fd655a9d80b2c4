/* The C API's contract (include/gran.h), call by call, and every bad input.
 *
 * Each rejected call is checked for three things: the exact status, a message that names
 * the argument (or element, or particle id) and shows the offending value, and, where the
 * system holds particles, a state bit-identical to a snapshot taken just before the call.
 * Rejected configuration calls are further checked by stepping the system side by side
 * with an untouched twin: a failed setter must not have changed the physics either.
 *
 * Everything a test allocates hangs off its fixture and is released in the teardown, which
 * cmocka runs even after a failed assertion, so the suite is leak-free under Valgrind
 * whether or not every test passes. */
#include "support.h"

#include <limits.h>
#include <time.h>

/* ------------------------------------------------------------------------------------ */
/* Fixture */

typedef struct {
    gran_system *sys;  /* the system under test */
    gran_system *twin; /* an identically built reference, never given a bad call */
    snapshot before, after;
    int have_before, have_after;
    char message[1024]; /* of the last call assert_rejected saw fail */
} fixture;

/* ------------------------------------------------------------------------------------ */
/* The standard scene: 4 particles in a closed box [0, 10]^3 under gravity, every one
 * moving and spinning. Particles 0 and 1 overlap and fly apart fast enough for the damping
 * to make their normal force attractive, so that the evolution over a few steps depends
 * bit for bit on every configuration parameter but the skin (limit_damping included). */

enum { NP = 4 };

static const double BOX_LO[3] = {0.0, 0.0, 0.0};
static const double BOX_HI[3] = {10.0, 10.0, 10.0};
static const int CLOSED[3] = {0, 0, 0};
static const double GRAVITY[3] = {0.0, 0.0, -1.0};
static const double DT = 1e-3;
static const gran_model MODEL = GRAN_HOOKE_HISTORY;
static const double KN = 2000.0, GAMMA_N = 50.0, XMU = 0.5, KT = 500.0, GAMMA_T = 20.0;
static const int DAMPFLAG = 1;

typedef struct {
    double x[3 * NP], v[3 * NP], omega[3 * NP], radius[NP], density[NP];
} batch;

static batch standard_batch(void) {
    const batch b = {
        {2.0, 2.0, 2.0, 2.9, 2.1, 2.0, 6.0, 6.0, 6.0, 8.0, 8.0, 8.0},
        {-5.0, -0.1, 0.2, 5.0, 0.1, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, -0.4},
        {1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0, 1.0, 1.0, 1.0},
        {0.5, 0.5, 0.4, 0.6},
        {2.0, 2.0, 1.5, 2.5}};
    return b;
}

static gran_status add_batch(gran_system *sys, const batch *b, int64_t *ids) {
    return gran_add_particles(sys, NP, b->x, b->v, b->omega, b->radius, b->density, ids);
}

static gran_system *standard_system(void) {
    gran_system *sys =
        make_system(BOX_LO, BOX_HI, CLOSED, DT, MODEL, KN, GAMMA_N, XMU, DAMPFLAG);
    const batch b = standard_batch();
    assert_ok(gran_set_gravity(sys, GRAVITY), sys);
    assert_ok(add_batch(sys, &b, NULL), sys);
    return sys;
}

/* Box, timestep and pair style set, no particles. */
static gran_system *configured_empty_system(void) {
    return make_system(BOX_LO, BOX_HI, CLOSED, DT, MODEL, KN, GAMMA_N, XMU, DAMPFLAG);
}

static int setup_bare(void **state) {
    fixture *f = calloc(1, sizeof *f);
    if (!f) return -1;
    *state = f;
    return 0;
}

static int setup_empty(void **state) {
    fixture *f;
    if (setup_bare(state) != 0) return -1;
    f = *state;
    return gran_create(&f->sys) == GRAN_OK ? 0 : -1;
}

static int setup_standard(void **state) {
    fixture *f;
    if (setup_bare(state) != 0) return -1;
    f = *state;
    f->sys = standard_system();
    f->twin = standard_system();
    return 0;
}

static int teardown(void **state) {
    fixture *f = *state;
    gran_destroy(f->sys);
    gran_destroy(f->twin);
    if (f->have_before) free_snapshot(&f->before);
    if (f->have_after) free_snapshot(&f->after);
    free(f);
    return 0;
}

/* ------------------------------------------------------------------------------------ */
/* Assertions */

#define assert_message_has(sys, needle)                                                  \
    do {                                                                                 \
        if (strstr(gran_last_error(sys), (needle)) == NULL)                              \
            fail_msg("message lacks \"%s\": %s", (needle), gran_last_error(sys));        \
    } while (0)

#define assert_message_lacks(sys, needle)                                                \
    do {                                                                                 \
        if (strstr(gran_last_error(sys), (needle)) != NULL)                              \
            fail_msg("message should not mention \"%s\": %s", (needle),                  \
                     gran_last_error(sys));                                              \
    } while (0)

/* expr fails with `status`; the message names `what` and shows `value`. */
#define assert_fails(expr, status, sys, what, value)                                     \
    do {                                                                                 \
        assert_status_msg(expr, status, sys, what);                                      \
        assert_message_has(sys, value);                                                  \
    } while (0)

/* A NULL handle: the status is all the caller gets; gran_last_error(NULL) says why. */
#define assert_null_handle(expr) assert_status_msg(expr, GRAN_ERR_INVALID, NULL, "NULL")

/* Snapshot f->sys before a call that must change nothing. */
static void remember(fixture *f) {
    if (f->have_before) free_snapshot(&f->before);
    f->before = take_snapshot(f->sys);
    f->have_before = 1;
}

/* assert_unchanged(f->sys, &f->before), with the new snapshot owned by the fixture so
 * that a failing comparison leaks nothing. */
static void expect_unchanged(fixture *f) {
    if (f->have_after) free_snapshot(&f->after);
    f->after = take_snapshot(f->sys);
    f->have_after = 1;
    assert_snapshots_identical(&f->before, &f->after);
}

/* A call on f->sys that must fail with the given status and message and change nothing.
 * The message is kept in f->message for assert_said, since the snapshot's own (successful)
 * getter calls clear gran_last_error. */
#define assert_rejected(f, expr, status, what, value)                                    \
    do {                                                                                 \
        remember(f);                                                                     \
        assert_fails(expr, status, (f)->sys, what, value);                               \
        snprintf((f)->message, sizeof (f)->message, "%s", gran_last_error((f)->sys));    \
        expect_unchanged(f);                                                             \
    } while (0)

/* The message of the last assert_rejected call also mentions `needle`. */
#define assert_said(f, needle)                                                           \
    do {                                                                                 \
        if (strstr((f)->message, (needle)) == NULL)                                      \
            fail_msg("message lacks \"%s\": %s", (needle), (f)->message);               \
    } while (0)

/* f->sys and f->twin are in bitwise the same state. */
static void assert_matches_twin(fixture *f) {
    remember(f);
    if (f->have_after) free_snapshot(&f->after);
    f->after = take_snapshot(f->twin);
    f->have_after = 1;
    assert_snapshots_identical(&f->before, &f->after);
}

/* f->sys and f->twin, built alike, evolve bit for bit alike: whatever calls f->sys
 * rejected left its configuration as it was. */
static void assert_same_evolution(fixture *f) {
    assert_ok(gran_step(f->sys, 20), f->sys);
    assert_ok(gran_step(f->twin, 20), f->twin);
    assert_matches_twin(f);
}

/* The box of sys has not been set: adding a particle is refused for that reason. */
static void assert_box_unset(gran_system *sys) {
    const double x[3] = {1.0, 1.0, 1.0}, r = 0.5, rho = 1.0;
    assert_status_msg(gran_add_particles(sys, 1, x, NULL, NULL, &r, &rho, NULL),
                      GRAN_ERR_STATE, sys, "gran_set_box");
    assert_int_equal(gran_count(sys), 0);
}

static void assert_close(double actual, double expected, double rel) {
    if (!(fabs(actual - expected) <= rel * fabs(expected)))
        fail_msg("%.17g differs from %.17g by more than %g relative", actual, expected, rel);
}

/* ------------------------------------------------------------------------------------ */
/* Tables */

static const struct {
    double value;
    const char *text;
} NONFINITE[] = {{NAN, "nan"}, {INFINITY, "inf"}, {-INFINITY, "-inf"}};
enum { NNONFINITE = sizeof NONFINITE / sizeof NONFINITE[0] };

static const char *const AXIS_ELEMENT[2][3] = {{"lo[0]", "lo[1]", "lo[2]"},
                                               {"hi[0]", "hi[1]", "hi[2]"}};

/* Scalar parameters, each behind a setter of one double; the others keep standard values. */
typedef gran_status (*scalar_setter)(gran_system *, double);
static gran_status set_kn(gran_system *s, double v) {
    return gran_set_pair_style(s, MODEL, v, GAMMA_N, XMU, DAMPFLAG);
}
static gran_status set_gamma_n(gran_system *s, double v) {
    return gran_set_pair_style(s, MODEL, KN, v, XMU, DAMPFLAG);
}
static gran_status set_xmu(gran_system *s, double v) {
    return gran_set_pair_style(s, MODEL, KN, GAMMA_N, v, DAMPFLAG);
}
static gran_status set_kt(gran_system *s, double v) { return gran_set_tangential(s, v, GAMMA_T); }
static gran_status set_gamma_t(gran_system *s, double v) { return gran_set_tangential(s, KT, v); }

static const struct {
    const char *name;
    scalar_setter set;
    int zero_ok; /* domain >= 0 rather than > 0 */
} SCALARS[] = {{"dt", gran_set_timestep, 0}, {"skin", gran_set_skin, 0},
               {"kn", set_kn, 0},            {"gamma_n", set_gamma_n, 1},
               {"xmu", set_xmu, 1},          {"kt", set_kt, 1},
               {"gamma_t", set_gamma_t, 1}};
enum { NSCALARS = sizeof SCALARS / sizeof SCALARS[0] };

/* 0/1 flags, each behind a setter of one int. */
typedef gran_status (*flag_setter)(gran_system *, int);
static gran_status set_dampflag(gran_system *s, int v) {
    return gran_set_pair_style(s, MODEL, KN, GAMMA_N, XMU, v);
}
static gran_status set_frozen_1(gran_system *s, int v) { return gran_set_frozen(s, 1, v); }

static const struct {
    const char *name;
    flag_setter set;
} FLAGS[] = {{"dampflag", set_dampflag}, {"on", gran_set_limit_damping},
             {"frozen", set_frozen_1}};
enum { NFLAGS = sizeof FLAGS / sizeof FLAGS[0] };
static const struct {
    int value;
    const char *text;
} BAD_FLAGS[] = {{2, "2"}, {-1, "-1"}, {INT_MAX, "2147483647"}};
enum { NBAD_FLAGS = sizeof BAD_FLAGS / sizeof BAD_FLAGS[0] };

/* Per-particle arrays of gran_add_particles, by name, for corrupting one element. */
static const struct {
    const char *name;
    size_t offset;
    size_t width; /* values per particle */
} BATCH_FIELDS[] = {{"x", offsetof(batch, x), 3},
                    {"v", offsetof(batch, v), 3},
                    {"omega", offsetof(batch, omega), 3},
                    {"radius", offsetof(batch, radius), 1},
                    {"density", offsetof(batch, density), 1}};
enum { NBATCH_FIELDS = sizeof BATCH_FIELDS / sizeof BATCH_FIELDS[0] };

static double *batch_field(batch *b, size_t k) {
    return (double *)((char *)b + BATCH_FIELDS[k].offset);
}

/* The three bulk setters, each with the getter that reads the same quantity. */
typedef gran_status (*bulk_setter)(gran_system *, const double *, size_t);
typedef gran_status (*bulk_getter)(const gran_system *, double *, size_t);
static const struct {
    const char *name;
    bulk_setter set;
    bulk_getter get;
} BULK[] = {{"x", gran_set_positions, gran_get_positions},
            {"v", gran_set_velocities, gran_get_velocities},
            {"omega", gran_set_omegas, gran_get_omegas}};
enum { NBULK = sizeof BULK / sizeof BULK[0] };

/* Every per-particle getter behind one signature. */
typedef gran_status (*any_getter)(const gran_system *, void *, size_t);
#define GETTER(fn, type)                                                                 \
    static gran_status call_##fn(const gran_system *s, void *buf, size_t n) {            \
        return fn(s, (type *)buf, n);                                                    \
    }
GETTER(gran_get_ids, int64_t)
GETTER(gran_get_positions, double)
GETTER(gran_get_images, int32_t)
GETTER(gran_get_velocities, double)
GETTER(gran_get_omegas, double)
GETTER(gran_get_forces, double)
GETTER(gran_get_torques, double)
GETTER(gran_get_radii, double)
GETTER(gran_get_masses, double)
#undef GETTER

static const struct {
    const char *name; /* the buffer parameter's name in gran.h */
    any_getter get;
    size_t width, size;
} GETTERS[] = {{"ids", call_gran_get_ids, 1, sizeof(int64_t)},
               {"x", call_gran_get_positions, 3, sizeof(double)},
               {"image", call_gran_get_images, 3, sizeof(int32_t)},
               {"v", call_gran_get_velocities, 3, sizeof(double)},
               {"omega", call_gran_get_omegas, 3, sizeof(double)},
               {"f", call_gran_get_forces, 3, sizeof(double)},
               {"t", call_gran_get_torques, 3, sizeof(double)},
               {"r", call_gran_get_radii, 1, sizeof(double)},
               {"m", call_gran_get_masses, 1, sizeof(double)}};
enum { NGETTERS = sizeof GETTERS / sizeof GETTERS[0] };

static const struct {
    const char *name;
    gran_model model;
} MODEL_NAMES[] = {{"hooke", GRAN_HOOKE},
                   {"no_history", GRAN_HOOKE},
                   {"hooke/history", GRAN_HOOKE_HISTORY},
                   {"history", GRAN_HOOKE_HISTORY},
                   {"hertz/history", GRAN_HERTZ_HISTORY},
                   {"hertzian", GRAN_HERTZIAN}};
enum { NMODEL_NAMES = sizeof MODEL_NAMES / sizeof MODEL_NAMES[0] };

/* ------------------------------------------------------------------------------------ */
/* Lifecycle, errors, version */

static void test_create_rejects_null_out(void **state) {
    (void)state;
    assert_int_equal(gran_create(NULL), GRAN_ERR_INVALID);
}

static void test_create_gives_empty_unstepped_system(void **state) {
    fixture *f = *state;
    assert_non_null(f->sys);
    assert_int_equal(gran_count(f->sys), 0);
    assert_int_equal(gran_current_step(f->sys), 0);
    assert_true(gran_current_time(f->sys) == 0.0);
    assert_int_equal(gran_contact_count(f->sys), 0);
    assert_string_equal(gran_last_error(f->sys), "");
}

static void test_destroy_null_is_noop(void **state) {
    (void)state;
    gran_destroy(NULL);
}

static void test_last_error_of_null_handle_is_a_message(void **state) {
    const char *msg = gran_last_error(NULL);
    (void)state;
    assert_non_null(msg);
    assert_true(strlen(msg) > 0);
}

static void test_last_error_is_empty_after_success(void **state) {
    fixture *f = *state;
    double ke_t, ke_r;
    assert_status_msg(gran_set_timestep(f->sys, -1.0), GRAN_ERR_INVALID, f->sys, "dt");
    assert_true(strlen(gran_last_error(f->sys)) > 0);
    assert_ok(gran_set_timestep(f->sys, DT), f->sys);
    assert_string_equal(gran_last_error(f->sys), "");

    /* a successful query clears it too */
    assert_status_msg(gran_get_energy(f->sys, NULL, &ke_r), GRAN_ERR_INVALID, f->sys,
                      "ke_translational");
    assert_ok(gran_get_energy(f->sys, &ke_t, &ke_r), f->sys);
    assert_string_equal(gran_last_error(f->sys), "");
}

static void test_status_string_of_every_status(void **state) {
    int a, b;
    (void)state;
    for (a = GRAN_OK; a <= GRAN_ERR_CALLBACK; ++a) {
        const char *s = gran_status_string((gran_status)a);
        assert_non_null(s);
        assert_true(strlen(s) > 0);
        assert_string_not_equal(s, "unknown status");
        for (b = GRAN_OK; b < a; ++b)
            assert_string_not_equal(s, gran_status_string((gran_status)b));
    }
    assert_string_equal(gran_status_string(GRAN_OK), "ok");
    assert_string_equal(gran_status_string((gran_status)(GRAN_ERR_CALLBACK + 1)),
                        "unknown status");
    assert_string_equal(gran_status_string((gran_status)-1), "unknown status");
    assert_string_equal(gran_status_string((gran_status)1000), "unknown status");
}

static void test_version_matches_header(void **state) {
    char expected[32];
    (void)state;
    snprintf(expected, sizeof expected, "%d.%d.%d", GRAN_VERSION_MAJOR, GRAN_VERSION_MINOR,
             GRAN_VERSION_PATCH);
    assert_string_equal(gran_version_string(), expected);
    assert_int_equal(gran_version_number(), GRAN_VERSION_NUMBER);
    assert_int_equal(GRAN_VERSION_NUMBER, GRAN_VERSION_MAJOR * 10000 +
                                              GRAN_VERSION_MINOR * 100 + GRAN_VERSION_PATCH);
}

/* ------------------------------------------------------------------------------------ */
/* Model names */

static void test_model_from_name_accepts_all_twelve_names(void **state) {
    int k;
    (void)state;
    for (k = 0; k < NMODEL_NAMES; ++k) {
        char prefixed[64];
        gran_model bare = (gran_model)99, full = (gran_model)99;
        snprintf(prefixed, sizeof prefixed, "gran/%s", MODEL_NAMES[k].name);
        assert_int_equal(gran_model_from_name(MODEL_NAMES[k].name, &bare), GRAN_OK);
        assert_int_equal(gran_model_from_name(prefixed, &full), GRAN_OK);
        assert_int_equal(bare, MODEL_NAMES[k].model);
        assert_int_equal(full, MODEL_NAMES[k].model);
    }
}

static void test_model_from_name_rejects_unknown_and_leaves_out(void **state) {
    static const char *const bad[] = {"",        "gran/",          "gran",
                                      "hertz",   "GRAN/hooke",     "Hooke",
                                      "hooke ",  "gran/gran/hooke", "hooke/history/",
                                      "gran//hooke"};
    size_t k;
    gran_model out = (gran_model)99;
    (void)state;
    for (k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        assert_int_equal(gran_model_from_name(bad[k], &out), GRAN_ERR_INVALID);
        assert_int_equal(out, 99);
    }
    assert_int_equal(gran_model_from_name(NULL, &out), GRAN_ERR_INVALID);
    assert_int_equal(out, 99);
    assert_int_equal(gran_model_from_name("hooke", NULL), GRAN_ERR_INVALID);
}

static void test_model_name_round_trips(void **state) {
    static const char *const expected[] = {"gran/hooke", "gran/hooke/history",
                                           "gran/hertz/history", "gran/hertzian"};
    int m;
    (void)state;
    for (m = GRAN_HOOKE; m <= GRAN_HERTZIAN; ++m) {
        gran_model back = (gran_model)99;
        assert_string_equal(gran_model_name((gran_model)m), expected[m]);
        assert_int_equal(gran_model_from_name(gran_model_name((gran_model)m), &back), GRAN_OK);
        assert_int_equal(back, m);
    }
    assert_string_equal(gran_model_name((gran_model)4), "unknown");
    assert_string_equal(gran_model_name((gran_model)7), "unknown");
    assert_string_equal(gran_model_name((gran_model)-1), "unknown");
}

/* ------------------------------------------------------------------------------------ */
/* NULL handle */

static void test_null_handle_to_configuration_calls(void **state) {
    (void)state;
    assert_null_handle(gran_set_box(NULL, BOX_LO, BOX_HI, CLOSED));
    assert_null_handle(gran_set_timestep(NULL, DT));
    assert_null_handle(gran_set_gravity(NULL, GRAVITY));
    assert_null_handle(gran_set_skin(NULL, 0.1));
    assert_null_handle(gran_set_pair_style(NULL, MODEL, KN, GAMMA_N, XMU, DAMPFLAG));
    assert_null_handle(gran_set_tangential(NULL, KT, GAMMA_T));
    assert_null_handle(gran_set_limit_damping(NULL, 1));
    assert_null_handle(gran_set_threads(NULL, 1));
}

static void test_null_handle_to_particle_calls(void **state) {
    const batch b = standard_batch();
    int frozen = 7;
    (void)state;
    assert_null_handle(add_batch(NULL, &b, NULL));
    assert_null_handle(gran_add_particles(NULL, 0, NULL, NULL, NULL, NULL, NULL, NULL));
    assert_null_handle(gran_set_frozen(NULL, 0, 1));
    assert_null_handle(gran_get_frozen(NULL, 0, &frozen));
    assert_int_equal(frozen, 7);
    assert_null_handle(gran_set_positions(NULL, b.x, NP));
    assert_null_handle(gran_set_velocities(NULL, b.v, NP));
    assert_null_handle(gran_set_omegas(NULL, b.omega, NP));
    assert_null_handle(gran_step(NULL, 1));
    assert_null_handle(gran_step(NULL, 0));
}

static void test_null_handle_to_getters(void **state) {
    double buf[3 * NP], ke_t = 7.0, ke_r = 7.0;
    int k;
    (void)state;
    for (k = 0; k < NGETTERS; ++k) assert_null_handle(GETTERS[k].get(NULL, buf, NP));
    assert_null_handle(gran_get_energy(NULL, &ke_t, &ke_r));
    assert_true(ke_t == 7.0 && ke_r == 7.0);
}

static void test_null_handle_counts_are_zero(void **state) {
    (void)state;
    assert_int_equal(gran_count(NULL), 0);
    assert_int_equal(gran_current_step(NULL), 0);
    assert_true(gran_current_time(NULL) == 0.0);
    assert_int_equal(gran_contact_count(NULL), 0);
}

/* ------------------------------------------------------------------------------------ */
/* NULL required pointers */

static void test_set_box_rejects_null_pointers(void **state) {
    fixture *f = *state;
    assert_fails(gran_set_box(f->sys, NULL, BOX_HI, CLOSED), GRAN_ERR_INVALID, f->sys, "lo",
                 "NULL");
    assert_fails(gran_set_box(f->sys, BOX_LO, NULL, CLOSED), GRAN_ERR_INVALID, f->sys, "hi",
                 "NULL");
    assert_fails(gran_set_box(f->sys, BOX_LO, BOX_HI, NULL), GRAN_ERR_INVALID, f->sys,
                 "periodic", "NULL");
    assert_box_unset(f->sys);
}

static void test_set_gravity_rejects_null(void **state) {
    fixture *f = *state;
    assert_rejected(f, gran_set_gravity(f->sys, NULL), GRAN_ERR_INVALID, "g", "NULL");
    assert_same_evolution(f);
}

static void test_add_particles_rejects_null_required_arrays(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    assert_rejected(f, gran_add_particles(f->sys, NP, NULL, b.v, b.omega, b.radius,
                                          b.density, NULL),
                    GRAN_ERR_INVALID, "x", "NULL");
    assert_rejected(f, gran_add_particles(f->sys, NP, b.x, b.v, b.omega, NULL, b.density,
                                          NULL),
                    GRAN_ERR_INVALID, "radius", "NULL");
    assert_rejected(f, gran_add_particles(f->sys, NP, b.x, b.v, b.omega, b.radius, NULL,
                                          NULL),
                    GRAN_ERR_INVALID, "density", "NULL");
    assert_int_equal(gran_count(f->sys), NP);
    assert_same_evolution(f);
}

static void test_add_particles_accepts_null_optional_arrays(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    double v[6 * NP], w[6 * NP];
    int k;
    /* NULL v, omega and ids: the new particles are at rest */
    assert_ok(gran_add_particles(f->sys, NP, b.x, NULL, NULL, b.radius, b.density, NULL),
              f->sys);
    assert_int_equal(gran_count(f->sys), 2 * NP);
    assert_ok(gran_get_velocities(f->sys, v, 2 * NP), f->sys);
    assert_ok(gran_get_omegas(f->sys, w, 2 * NP), f->sys);
    for (k = 0; k < 3 * NP; ++k) {
        assert_true(v[3 * NP + k] == 0.0);
        assert_true(w[3 * NP + k] == 0.0);
    }
    /* n = 0 does nothing, whatever the pointers */
    assert_ok(gran_add_particles(f->sys, 0, NULL, NULL, NULL, NULL, NULL, NULL), f->sys);
    assert_int_equal(gran_count(f->sys), 2 * NP);
}

static void test_bulk_setters_reject_null(void **state) {
    fixture *f = *state;
    int k;
    for (k = 0; k < NBULK; ++k)
        assert_rejected(f, BULK[k].set(f->sys, NULL, NP), GRAN_ERR_INVALID, BULK[k].name,
                        "NULL");
    assert_same_evolution(f);
}

static void test_getters_reject_null_buffer(void **state) {
    fixture *f = *state;
    int k;
    for (k = 0; k < NGETTERS; ++k)
        assert_rejected(f, GETTERS[k].get(f->sys, NULL, NP), GRAN_ERR_INVALID,
                        GETTERS[k].name, "NULL");
}

static void test_get_energy_rejects_null_outputs(void **state) {
    fixture *f = *state;
    double ke = 7.0;
    assert_rejected(f, gran_get_energy(f->sys, NULL, &ke), GRAN_ERR_INVALID,
                    "ke_translational", "NULL");
    assert_rejected(f, gran_get_energy(f->sys, &ke, NULL), GRAN_ERR_INVALID, "ke_rotational",
                    "NULL");
    assert_rejected(f, gran_get_energy(f->sys, NULL, NULL), GRAN_ERR_INVALID, "ke_", "NULL");
    assert_true(ke == 7.0);
}

static void test_get_frozen_rejects_null_out(void **state) {
    fixture *f = *state;
    assert_rejected(f, gran_get_frozen(f->sys, 0, NULL), GRAN_ERR_INVALID, "frozen", "NULL");
}

/* ------------------------------------------------------------------------------------ */
/* Non-finite values */

static void test_set_box_rejects_nonfinite_corner(void **state) {
    fixture *f = *state;
    int corner, axis, k;
    for (corner = 0; corner < 2; ++corner)
        for (axis = 0; axis < 3; ++axis)
            for (k = 0; k < NNONFINITE; ++k) {
                double c[2][3] = {{0.0, 0.0, 0.0}, {10.0, 10.0, 10.0}};
                c[corner][axis] = NONFINITE[k].value;
                assert_fails(gran_set_box(f->sys, c[0], c[1], CLOSED), GRAN_ERR_INVALID,
                             f->sys, AXIS_ELEMENT[corner][axis], NONFINITE[k].text);
            }
    assert_box_unset(f->sys);
}

static void test_scalar_parameters_reject_nonfinite(void **state) {
    fixture *f = *state;
    int p, k;
    for (p = 0; p < NSCALARS; ++p)
        for (k = 0; k < NNONFINITE; ++k)
            assert_rejected(f, SCALARS[p].set(f->sys, NONFINITE[k].value), GRAN_ERR_INVALID,
                            SCALARS[p].name, NONFINITE[k].text);
    assert_same_evolution(f);
}

static void test_set_gravity_rejects_nonfinite_element(void **state) {
    static const char *const element[3] = {"g[0]", "g[1]", "g[2]"};
    fixture *f = *state;
    int axis, k;
    for (axis = 0; axis < 3; ++axis)
        for (k = 0; k < NNONFINITE; ++k) {
            double g[3] = {0.0, 0.0, -1.0};
            g[axis] = NONFINITE[k].value;
            assert_rejected(f, gran_set_gravity(f->sys, g), GRAN_ERR_INVALID, element[axis],
                            NONFINITE[k].text);
        }
    assert_same_evolution(f);
}

/* Element `index` of a batch field, as the message must name it: "x[4]". */
static void element_name(char *out, size_t size, const char *name, size_t index) {
    snprintf(out, size, "%s[%lu]", name, (unsigned long)index);
}

static void test_add_particles_rejects_nonfinite_element(void **state) {
    fixture *f = *state;
    size_t field;
    int k;
    for (field = 0; field < NBATCH_FIELDS; ++field)
        for (k = 0; k < NNONFINITE; ++k) {
            batch b = standard_batch();
            /* an element in the middle: particle 1's y for vectors, particle 2 for scalars */
            const size_t index = BATCH_FIELDS[field].width == 3 ? 4 : 2;
            char name[32];
            batch_field(&b, field)[index] = NONFINITE[k].value;
            element_name(name, sizeof name, BATCH_FIELDS[field].name, index);
            assert_rejected(f, add_batch(f->sys, &b, NULL), GRAN_ERR_INVALID, name,
                            NONFINITE[k].text);
        }
    assert_int_equal(gran_count(f->sys), NP);
    assert_same_evolution(f);
}

static void test_bulk_setters_reject_nonfinite_element(void **state) {
    fixture *f = *state;
    int s, k;
    for (s = 0; s < NBULK; ++s)
        for (k = 0; k < NNONFINITE; ++k) {
            double values[3 * NP];
            char name[32];
            assert_ok(BULK[s].get(f->sys, values, NP), f->sys);
            values[4] = NONFINITE[k].value;
            element_name(name, sizeof name, BULK[s].name, 4);
            assert_rejected(f, BULK[s].set(f->sys, values, NP), GRAN_ERR_INVALID, name,
                            NONFINITE[k].text);
        }
    assert_same_evolution(f);
}

/* ------------------------------------------------------------------------------------ */
/* Out-of-domain values */

static void test_scalar_parameters_reject_out_of_domain(void **state) {
    fixture *f = *state;
    int p;
    for (p = 0; p < NSCALARS; ++p) {
        assert_rejected(f, SCALARS[p].set(f->sys, -2.5), GRAN_ERR_INVALID, SCALARS[p].name,
                        "-2.5");
        assert_rejected(f, SCALARS[p].set(f->sys, -1e-300), GRAN_ERR_INVALID,
                        SCALARS[p].name, "-1e-300");
        if (!SCALARS[p].zero_ok) {
            char needle[32];
            snprintf(needle, sizeof needle, "%s = 0", SCALARS[p].name);
            assert_rejected(f, SCALARS[p].set(f->sys, 0.0), GRAN_ERR_INVALID,
                            SCALARS[p].name, needle);
        }
    }
    assert_same_evolution(f);
}

static void test_scalar_parameters_accept_domain_edges(void **state) {
    fixture *f = *state;
    int p;
    for (p = 0; p < NSCALARS; ++p) {
        assert_ok(SCALARS[p].set(f->sys, SCALARS[p].zero_ok ? 0.0 : 1e-300), f->sys);
        assert_ok(SCALARS[p].set(f->sys, 1e300), f->sys);
    }
}

static void test_add_particles_rejects_nonpositive_radius_and_density(void **state) {
    static const struct {
        double value;
        const char *text;
    } bad[] = {{0.0, "= 0"}, {-0.0, "-0"}, {-2.5, "-2.5"}};
    fixture *f = *state;
    size_t field, k;
    for (field = 0; field < NBATCH_FIELDS; ++field) {
        if (BATCH_FIELDS[field].width != 1) continue; /* radius and density */
        for (k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
            batch b = standard_batch();
            char name[32];
            batch_field(&b, field)[2] = bad[k].value;
            element_name(name, sizeof name, BATCH_FIELDS[field].name, 2);
            assert_rejected(f, add_batch(f->sys, &b, NULL), GRAN_ERR_INVALID, name,
                            bad[k].text);
        }
    }
    assert_int_equal(gran_count(f->sys), NP);
    assert_same_evolution(f);
}

/* ------------------------------------------------------------------------------------ */
/* Flags and enums */

static void test_flags_reject_values_other_than_0_and_1(void **state) {
    fixture *f = *state;
    int p, k;
    for (p = 0; p < NFLAGS; ++p)
        for (k = 0; k < NBAD_FLAGS; ++k)
            assert_rejected(f, FLAGS[p].set(f->sys, BAD_FLAGS[k].value), GRAN_ERR_INVALID,
                            FLAGS[p].name, BAD_FLAGS[k].text);
    assert_same_evolution(f);
}

static void test_set_box_rejects_bad_periodic_flag(void **state) {
    static const char *const element[3] = {"periodic[0]", "periodic[1]", "periodic[2]"};
    fixture *f = *state;
    int axis, k;
    for (axis = 0; axis < 3; ++axis)
        for (k = 0; k < NBAD_FLAGS; ++k) {
            int periodic[3] = {0, 1, 0};
            periodic[axis] = BAD_FLAGS[k].value;
            assert_fails(gran_set_box(f->sys, BOX_LO, BOX_HI, periodic), GRAN_ERR_INVALID,
                         f->sys, element[axis], BAD_FLAGS[k].text);
        }
    assert_box_unset(f->sys);
}

static void test_set_pair_style_rejects_unknown_model(void **state) {
    fixture *f = *state;
    assert_rejected(f, gran_set_pair_style(f->sys, (gran_model)7, KN, GAMMA_N, XMU, DAMPFLAG),
                    GRAN_ERR_INVALID, "model", "7");
    assert_rejected(f, gran_set_pair_style(f->sys, (gran_model)4, KN, GAMMA_N, XMU, DAMPFLAG),
                    GRAN_ERR_INVALID, "model", "4");
    assert_rejected(f,
                    gran_set_pair_style(f->sys, (gran_model)-1, KN, GAMMA_N, XMU, DAMPFLAG),
                    GRAN_ERR_INVALID, "model", "-1");
    assert_same_evolution(f);
}

/* ------------------------------------------------------------------------------------ */
/* Box */

static void test_set_box_rejects_hi_not_above_lo(void **state) {
    fixture *f = *state;
    int axis, k;
    for (axis = 0; axis < 3; ++axis)
        for (k = 0; k < 2; ++k) {
            double hi[3] = {10.0, 10.0, 10.0};
            hi[axis] = k == 0 ? 0.0 : -3.5; /* equal to lo, then below it */
            assert_fails(gran_set_box(f->sys, BOX_LO, hi, CLOSED), GRAN_ERR_INVALID, f->sys,
                         AXIS_ELEMENT[1][axis], k == 0 ? "0" : "-3.5");
            assert_message_has(f->sys, AXIS_ELEMENT[0][axis]);
        }
    assert_box_unset(f->sys);
}

static void test_rejected_box_keeps_previous_box(void **state) {
    fixture *f = *state;
    static const double bad_hi[3] = {20.0, 20.0, NAN};
    static const int periodic[3] = {1, 1, 1};
    const double inside[3] = {9.0, 9.0, 9.0}, beyond[3] = {9.0, 9.0, 15.0};
    const double r = 0.5, rho = 1.0;
    assert_ok(gran_set_box(f->sys, BOX_LO, BOX_HI, CLOSED), f->sys);
    assert_fails(gran_set_box(f->sys, BOX_LO, bad_hi, periodic), GRAN_ERR_INVALID, f->sys,
                 "hi[2]", "nan");
    /* still [0, 10]^3 and closed: z = 15 is outside, not wrapped */
    assert_fails(gran_add_particles(f->sys, 1, beyond, NULL, NULL, &r, &rho, NULL),
                 GRAN_ERR_INVALID, f->sys, "x[2]", "15");
    assert_ok(gran_add_particles(f->sys, 1, inside, NULL, NULL, &r, &rho, NULL), f->sys);
}

static void test_set_box_after_particles_is_state_error(void **state) {
    fixture *f = *state;
    static const double small_hi[3] = {5.0, 5.0, 5.0};
    static const int periodic[3] = {1, 1, 1};
    double x[3 * NP];
    assert_rejected(f, gran_set_box(f->sys, BOX_LO, small_hi, periodic), GRAN_ERR_STATE, "box",
                    "particles");
    /* the old box still holds: a position inside it but outside [0, 5] is accepted */
    assert_ok(gran_get_positions(f->sys, x, NP), f->sys);
    x[9] = 9.0;
    assert_ok(gran_set_positions(f->sys, x, NP), f->sys);
}

static void test_add_particles_before_box_is_state_error(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    assert_status_msg(add_batch(f->sys, &b, NULL), GRAN_ERR_STATE, f->sys, "gran_set_box");
    assert_int_equal(gran_count(f->sys), 0);
    /* configured otherwise, still refused */
    assert_ok(gran_set_timestep(f->sys, DT), f->sys);
    assert_ok(gran_set_pair_style(f->sys, MODEL, KN, GAMMA_N, XMU, DAMPFLAG), f->sys);
    assert_status_msg(add_batch(f->sys, &b, NULL), GRAN_ERR_STATE, f->sys, "gran_set_box");
    assert_int_equal(gran_count(f->sys), 0);
}

static void test_closed_axis_rejects_particle_outside(void **state) {
    static const double outside[2] = {-0.5, 10.5};
    static const char *const text[2] = {"-0.5", "10.5"};
    fixture *f = *state;
    int axis, side;
    for (axis = 0; axis < 3; ++axis)
        for (side = 0; side < 2; ++side) {
            batch b = standard_batch();
            double x[3 * NP];
            char name[32];
            element_name(name, sizeof name, "x", (size_t)(3 + axis));
            b.x[3 + axis] = outside[side];
            assert_rejected(f, add_batch(f->sys, &b, NULL), GRAN_ERR_INVALID, name,
                            text[side]);
            assert_ok(gran_get_positions(f->sys, x, NP), f->sys);
            x[3 + axis] = outside[side];
            assert_rejected(f, gran_set_positions(f->sys, x, NP), GRAN_ERR_INVALID, name,
                            text[side]);
        }
    assert_int_equal(gran_count(f->sys), NP);
    assert_same_evolution(f);
}

static void test_closed_box_includes_its_faces(void **state) {
    fixture *f = *state;
    const double x[6] = {0.0, 10.0, 0.0, 10.0, 0.0, 10.0};
    const double r[2] = {0.5, 0.5}, rho[2] = {1.0, 1.0};
    double all[3 * (NP + 2)];
    assert_ok(gran_add_particles(f->sys, 2, x, NULL, NULL, r, rho, NULL), f->sys);
    assert_ok(gran_get_positions(f->sys, all, NP + 2), f->sys);
    assert_memory_equal(&all[3 * NP], x, sizeof x);
    /* and gran_set_positions puts particles on them too */
    memcpy(all, x, sizeof x);
    assert_ok(gran_set_positions(f->sys, all, NP + 2), f->sys);
}

/* Periodic x and y on [-1, 3) (L = 4), closed z on [-1, 3]. */
static gran_system *periodic_xy_system(void) {
    static const double lo[3] = {-1.0, -1.0, -1.0}, hi[3] = {3.0, 3.0, 3.0};
    static const int periodic[3] = {1, 1, 0};
    return make_system(lo, hi, periodic, DT, MODEL, KN, GAMMA_N, XMU, DAMPFLAG);
}

/* Wrapped positions and image counts of sys against expectations, and the unwrapped
 * position x + image L against the original input. */
static void assert_wrapped(const gran_system *sys, size_t n, const double *input,
                           const double *wrapped, const int32_t *image) {
    double x[3 * 3];
    int32_t im[3 * 3];
    size_t k;
    assert_true(n <= 3);
    assert_ok(gran_get_positions(sys, x, n), sys);
    assert_ok(gran_get_images(sys, im, n), sys);
    for (k = 0; k < 3 * n; ++k) {
        assert_true(x[k] == wrapped[k]);
        assert_int_equal(im[k], image[k]);
        assert_true(x[k] + im[k] * 4.0 == input[k]);
    }
}

static void test_periodic_axis_wraps_and_counts_images(void **state) {
    fixture *f = *state;
    /* particle 0: x = lo + 2.5 L, y = lo - 0.25 L; particle 1: x = lo - 2.75 L, y = hi */
    const double input[6] = {9.0, -2.0, 1.0, -12.0, 3.0, 0.0};
    const double wrapped[6] = {1.0, 2.0, 1.0, 0.0, -1.0, 0.0};
    const int32_t image[6] = {2, -1, 0, -3, 1, 0};
    const double r[2] = {0.5, 0.5}, rho[2] = {1.0, 1.0};
    /* gran_set_positions takes unwrapped positions too: y = lo + 1.25 L, image 1 */
    const double input2[6] = {1.0, 4.0, 1.0, 1.0, 1.0, 1.0};
    const double wrapped2[6] = {1.0, 0.0, 1.0, 1.0, 1.0, 1.0};
    const int32_t image2[6] = {0, 1, 0, 0, 0, 0};
    f->sys = periodic_xy_system();
    assert_ok(gran_add_particles(f->sys, 2, input, NULL, NULL, r, rho, NULL), f->sys);
    assert_wrapped(f->sys, 2, input, wrapped, image);
    assert_ok(gran_set_positions(f->sys, input2, 2), f->sys);
    assert_wrapped(f->sys, 2, input2, wrapped2, image2);
}

static void test_periodic_axis_still_rejects_closed_axis_outside(void **state) {
    fixture *f = *state;
    const double x[3] = {100.0, -100.0, 3.5}, r = 0.5, rho = 1.0;
    f->sys = periodic_xy_system();
    assert_fails(gran_add_particles(f->sys, 1, x, NULL, NULL, &r, &rho, NULL),
                 GRAN_ERR_INVALID, f->sys, "x[2]", "3.5");
    assert_int_equal(gran_count(f->sys), 0);
}

static void test_periodic_axis_rejects_unrepresentable_image(void **state) {
    fixture *f = *state;
    const double ok[3] = {1.0, 1.0, 1.0}, far[3] = {1.0, 1e300, 1.0}, r = 0.5, rho = 1.0;
    f->sys = periodic_xy_system();
    assert_ok(gran_add_particles(f->sys, 1, ok, NULL, NULL, &r, &rho, NULL), f->sys);
    assert_rejected(f, gran_add_particles(f->sys, 1, far, NULL, NULL, &r, &rho, NULL),
                    GRAN_ERR_INVALID, "x[1]", "1e+300");
    assert_rejected(f, gran_set_positions(f->sys, far, 1), GRAN_ERR_INVALID, "x[1]",
                    "1e+300");
}

/* ------------------------------------------------------------------------------------ */
/* Ids and frozen particles */

static void test_frozen_calls_reject_unknown_id(void **state) {
    static const struct {
        int64_t id;
        const char *text;
    } bad[] = {{-1, "-1"},
               {NP, "4"},
               {100, "100"},
               {INT64_MIN, "-9223372036854775808"},
               {INT64_MAX, "9223372036854775807"}};
    fixture *f = *state;
    size_t k;
    for (k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        int frozen = 7;
        assert_rejected(f, gran_set_frozen(f->sys, bad[k].id, 1), GRAN_ERR_RANGE, "id",
                        bad[k].text);
        assert_rejected(f, gran_get_frozen(f->sys, bad[k].id, &frozen), GRAN_ERR_RANGE, "id",
                        bad[k].text);
        assert_int_equal(frozen, 7);
    }
    assert_same_evolution(f);
}

static void test_ids_are_sequential_across_adds(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    int64_t first[NP], single = -7, last[NP], ids[3 * NP + 1];
    size_t k;
    f->sys = configured_empty_system();
    assert_ok(add_batch(f->sys, &b, first), f->sys); /* 0..3 */
    for (k = 0; k < NP; ++k) assert_int_equal(first[k], (int64_t)k);
    /* n = 0 adds nothing and reports nothing */
    assert_ok(gran_add_particles(f->sys, 0, b.x, NULL, NULL, b.radius, b.density, &single),
              f->sys);
    assert_int_equal(single, -7);
    /* 4 .. 7 with ids NULL, then 8 alone, then 9 .. 12 */
    assert_ok(add_batch(f->sys, &b, NULL), f->sys);
    assert_ok(gran_add_particles(f->sys, 1, b.x, NULL, NULL, b.radius, b.density, &single),
              f->sys);
    assert_int_equal(single, 2 * NP);
    assert_ok(add_batch(f->sys, &b, last), f->sys);
    for (k = 0; k < NP; ++k) assert_int_equal(last[k], (int64_t)(2 * NP + 1 + k));
    /* all of them, ascending */
    assert_int_equal(gran_count(f->sys), 3 * NP + 1);
    assert_ok(gran_get_ids(f->sys, ids, 3 * NP + 1), f->sys);
    for (k = 0; k < 3 * NP + 1; ++k) assert_int_equal(ids[k], (int64_t)k);
}

static void test_failed_add_adds_nothing(void **state) {
    fixture *f = *state;
    batch b = standard_batch();
    int64_t ids[NP] = {-7, -7, -7, -7};
    size_t k;
    b.radius[2] = -1.0; /* one bad particle in the middle of the batch */
    assert_rejected(f, add_batch(f->sys, &b, ids), GRAN_ERR_INVALID, "radius[2]", "-1");
    assert_int_equal(gran_count(f->sys), NP);
    for (k = 0; k < NP; ++k) assert_int_equal(ids[k], -7);
    /* the next ids continue from the last successful add */
    b.radius[2] = 0.4;
    assert_ok(add_batch(f->sys, &b, ids), f->sys);
    for (k = 0; k < NP; ++k) assert_int_equal(ids[k], (int64_t)(NP + k));
}

static void test_frozen_particle_rejects_nonzero_velocity(void **state) {
    fixture *f = *state;
    int s;
    assert_ok(gran_set_frozen(f->sys, 1, 1), f->sys);
    for (s = 1; s < NBULK; ++s) { /* velocities, angular velocities */
        double values[3 * NP];
        char name[32];
        assert_ok(BULK[s].get(f->sys, values, NP), f->sys);
        values[4] = 0.5; /* particle 1's y */
        element_name(name, sizeof name, BULK[s].name, 4);
        assert_rejected(f, BULK[s].set(f->sys, values, NP), GRAN_ERR_INVALID, name,
                        "particle 1");
        assert_said(f, "0.5");
        /* zero for the frozen one, anything for the others: accepted */
        values[4] = 0.0;
        values[0] = 1.25;
        assert_ok(BULK[s].set(f->sys, values, NP), f->sys);
    }
}

static void test_freezing_zeroes_velocity_and_omega(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    double v[3 * NP], w[3 * NP], x0[3 * NP], x[3 * NP], force[3 * NP], torque[3 * NP];
    int frozen, k;
    assert_ok(gran_get_frozen(f->sys, 2, &frozen), f->sys);
    assert_int_equal(frozen, 0);
    assert_ok(gran_set_frozen(f->sys, 2, 1), f->sys);
    assert_ok(gran_get_frozen(f->sys, 2, &frozen), f->sys);
    assert_int_equal(frozen, 1);
    assert_ok(gran_get_velocities(f->sys, v, NP), f->sys);
    assert_ok(gran_get_omegas(f->sys, w, NP), f->sys);
    for (k = 0; k < 3 * NP; ++k) {
        const int mine = k / 3 == 2;
        assert_true(v[k] == (mine ? 0.0 : b.v[k]));
        assert_true(w[k] == (mine ? 0.0 : b.omega[k]));
    }
    /* a frozen particle does not move under gravity and reports no force or torque */
    assert_ok(gran_get_positions(f->sys, x0, NP), f->sys);
    assert_ok(gran_step(f->sys, 10), f->sys);
    assert_ok(gran_get_positions(f->sys, x, NP), f->sys);
    assert_ok(gran_get_forces(f->sys, force, NP), f->sys);
    assert_ok(gran_get_torques(f->sys, torque, NP), f->sys);
    for (k = 6; k < 9; ++k) {
        assert_true(x[k] == x0[k]);
        assert_true(force[k] == 0.0);
        assert_true(torque[k] == 0.0);
    }
    /* releasing keeps it at rest */
    assert_ok(gran_set_frozen(f->sys, 2, 0), f->sys);
    assert_ok(gran_get_frozen(f->sys, 2, &frozen), f->sys);
    assert_int_equal(frozen, 0);
    assert_ok(gran_get_velocities(f->sys, v, NP), f->sys);
    for (k = 6; k < 9; ++k) assert_true(v[k] == 0.0);
}

/* ------------------------------------------------------------------------------------ */
/* Buffer sizes */

static void test_getters_reject_small_buffer(void **state) {
    fixture *f = *state;
    double buf[3 * NP];
    int k;
    for (k = 0; k < NGETTERS; ++k) {
        assert_rejected(f, GETTERS[k].get(f->sys, buf, NP - 1), GRAN_ERR_RANGE,
                        GETTERS[k].name, "3");
        assert_said(f, "4");
        assert_rejected(f, GETTERS[k].get(f->sys, buf, 0), GRAN_ERR_RANGE, GETTERS[k].name,
                        "0");
    }
}

static void test_getters_accept_larger_buffer(void **state) {
    fixture *f = *state;
    enum { EXTRA = 3 };
    unsigned char exact[3 * NP * sizeof(double)], large[3 * (NP + EXTRA) * sizeof(double)];
    int k;
    for (k = 0; k < NGETTERS; ++k) {
        const size_t used = GETTERS[k].width * GETTERS[k].size * NP;
        assert_ok(GETTERS[k].get(f->sys, exact, NP), f->sys);
        assert_ok(GETTERS[k].get(f->sys, large, NP + EXTRA), f->sys);
        assert_memory_equal(exact, large, used);
    }
}

static void test_bulk_setters_reject_wrong_count(void **state) {
    static const struct {
        size_t n;
        const char *text;
    } bad[] = {{NP - 1, "3"}, {NP + 1, "5"}, {0, "0"}};
    fixture *f = *state;
    double values[3 * (NP + 1)] = {0};
    int s;
    size_t k;
    for (s = 0; s < NBULK; ++s) {
        assert_ok(BULK[s].get(f->sys, values, NP), f->sys);
        for (k = 0; k < sizeof bad / sizeof bad[0]; ++k)
            assert_rejected(f, BULK[s].set(f->sys, values, bad[k].n), GRAN_ERR_RANGE, "n",
                            bad[k].text);
    }
    assert_same_evolution(f);
}

/* ------------------------------------------------------------------------------------ */
/* Threads */

static void test_set_threads(void **state) {
    fixture *f = *state;
    assert_ok(gran_set_threads(f->sys, 1), f->sys);
    assert_rejected(f, gran_set_threads(f->sys, 0), GRAN_ERR_INVALID, "nthreads", "0");
    assert_rejected(f, gran_set_threads(f->sys, -3), GRAN_ERR_INVALID, "nthreads", "-3");
    assert_rejected(f, gran_set_threads(f->sys, INT_MIN), GRAN_ERR_INVALID, "nthreads",
                    "-2147483648");
    assert_rejected(f, gran_set_threads(f->sys, 257), GRAN_ERR_RANGE, "nthreads", "257");
    assert_rejected(f, gran_set_threads(f->sys, INT_MAX), GRAN_ERR_RANGE, "nthreads", "256");
    assert_ok(gran_set_threads(f->sys, 2), f->sys);
    assert_ok(gran_set_threads(f->sys, 256), f->sys);
}

/* ------------------------------------------------------------------------------------ */
/* Profile */

static int reset_in_callback(gran_system *sys, void *user) {
    *(gran_status *)user = gran_reset_profile(sys);
    return 0;
}

/* The profile counts the steps and builds taken, splits no more time than the calls took,
 * and starts again from zero when reset; NULLs and a reset from the callback are refused. */
static void test_profile_counts_the_steps(void **state) {
    fixture *f = *state;
    gran_profile p;
    assert_ok(gran_get_profile(f->sys, &p), f->sys);
    assert_int_equal(p.steps, 0);
    assert_int_equal(p.neighbor_builds, 0);
    const clock_t started = clock();
    assert_ok(gran_step(f->sys, 30), f->sys);
    assert_ok(gran_step(f->sys, 20), f->sys);
    const double elapsed = (double)(clock() - started) / CLOCKS_PER_SEC;
    assert_ok(gran_get_profile(f->sys, &p), f->sys);
    assert_int_equal(p.steps, 50);
    assert_true(p.neighbor_builds >= 1); /* the setup's, at least */
    const double parts[4] = {p.pair_seconds, p.neighbor_seconds, p.integrate_seconds, p.other_seconds};
    double total = 0.0;
    for (int k = 0; k < 4; ++k) {
        assert_true(parts[k] >= 0.0);
        total += parts[k];
    }
    assert_true(p.pair_seconds > 0.0 && p.integrate_seconds > 0.0 && p.neighbor_seconds > 0.0);
    assert_true(total <= 2.0 * elapsed + 0.01); /* wall clock against CPU time: loosely */
    assert_ok(gran_reset_profile(f->sys), f->sys);
    assert_ok(gran_get_profile(f->sys, &p), f->sys);
    assert_int_equal(p.steps, 0);
    assert_true(p.pair_seconds == 0.0 && p.other_seconds == 0.0);
    assert_null_handle(gran_reset_profile(NULL));
    assert_null_handle(gran_get_profile(NULL, &p));
    assert_status_msg(gran_get_profile(f->sys, NULL), GRAN_ERR_INVALID, f->sys, "out");
    gran_status inside = GRAN_OK;
    assert_ok(gran_set_post_force_callback(f->sys, reset_in_callback, &inside), f->sys);
    assert_ok(gran_step(f->sys, 1), f->sys);
    assert_int_equal(inside, GRAN_ERR_STATE);
}

/* ------------------------------------------------------------------------------------ */
/* Stepping */

/* gran_step refused for want of configuration: the message names each missing call and
 * none of the calls already made. */
static void assert_step_needs(gran_system *sys, int box, int timestep, int pair_style) {
    const int missing[3] = {!box, !timestep, !pair_style};
    static const char *const call[3] = {"gran_set_box", "gran_set_timestep",
                                        "gran_set_pair_style"};
    int k;
    assert_int_equal(gran_step(sys, 1), GRAN_ERR_STATE);
    for (k = 0; k < 3; ++k) {
        if (missing[k]) assert_message_has(sys, call[k]);
        else assert_message_lacks(sys, call[k]);
    }
    assert_int_equal(gran_current_step(sys), 0);
}

static void test_step_before_configuration_names_missing_calls(void **state) {
    fixture *f = *state;
    assert_step_needs(f->sys, 0, 0, 0);
    assert_ok(gran_set_timestep(f->sys, DT), f->sys);
    assert_step_needs(f->sys, 0, 1, 0);
    assert_ok(gran_set_pair_style(f->sys, MODEL, KN, GAMMA_N, XMU, DAMPFLAG), f->sys);
    assert_step_needs(f->sys, 0, 1, 1);
    assert_ok(gran_set_box(f->sys, BOX_LO, BOX_HI, CLOSED), f->sys);
    assert_ok(gran_step(f->sys, 1), f->sys);
}

static void test_step_with_particles_before_configuration_changes_nothing(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    assert_ok(gran_set_box(f->sys, BOX_LO, BOX_HI, CLOSED), f->sys);
    assert_ok(add_batch(f->sys, &b, NULL), f->sys);
    remember(f);
    assert_step_needs(f->sys, 1, 0, 0);
    expect_unchanged(f);
    assert_ok(gran_set_pair_style(f->sys, MODEL, KN, GAMMA_N, XMU, DAMPFLAG), f->sys);
    assert_step_needs(f->sys, 1, 0, 1);
    expect_unchanged(f);
    assert_ok(gran_set_timestep(f->sys, DT), f->sys);
    assert_ok(gran_step(f->sys, 1), f->sys);
    assert_int_equal(gran_current_step(f->sys), 1);
}

static void test_step_rejects_negative_nsteps(void **state) {
    fixture *f = *state;
    assert_rejected(f, gran_step(f->sys, -1), GRAN_ERR_INVALID, "nsteps", "-1");
    assert_rejected(f, gran_step(f->sys, INT64_MIN), GRAN_ERR_INVALID, "nsteps",
                    "-9223372036854775808");
    assert_same_evolution(f);
}

static void test_step_zero_changes_nothing(void **state) {
    fixture *f = *state;
    remember(f);
    assert_ok(gran_step(f->sys, 0), f->sys);
    expect_unchanged(f);
    assert_true(gran_current_time(f->sys) == 0.0);
    /* nor after some steps */
    assert_ok(gran_step(f->sys, 5), f->sys);
    remember(f);
    assert_ok(gran_step(f->sys, 0), f->sys);
    expect_unchanged(f);
    assert_int_equal(gran_current_step(f->sys), 5);
    /* and a later run is that of a system never given gran_step(sys, 0) */
    assert_ok(gran_step(f->twin, 5), f->twin);
    assert_same_evolution(f);
}

static void test_small_periodic_box_is_state_error(void **state) {
    fixture *f = *state;
    /* periodic x of length 3 < 3 x (2 x 0.5 + 0.1) = 3.3 */
    static const double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {3.0, 10.0, 10.0};
    static const int periodic[3] = {1, 0, 0};
    const double x[6] = {0.5, 5.0, 5.0, 2.0, 5.0, 5.0}, r[2] = {0.5, 0.5},
                 rho[2] = {1.0, 1.0};
    f->sys = make_system(lo, hi, periodic, DT, MODEL, KN, GAMMA_N, XMU, DAMPFLAG);
    assert_ok(gran_set_gravity(f->sys, GRAVITY), f->sys);
    assert_ok(gran_add_particles(f->sys, 2, x, NULL, NULL, r, rho, NULL), f->sys);
    assert_rejected(f, gran_step(f->sys, 1), GRAN_ERR_STATE, "periodic", "enlarge the box");
    assert_said(f, "skin");
    assert_int_equal(gran_current_step(f->sys), 0);
    /* still refused with a smaller skin, 3 x (1 + 0.01) > 3 */
    assert_ok(gran_set_skin(f->sys, 0.01), f->sys);
    assert_rejected(f, gran_step(f->sys, 1), GRAN_ERR_STATE, "periodic", "enlarge the box");
}

/* The message gives the lengths as they would be typed back in, at any scale: here SI
 * units, a 10 nm grain in a periodic box of 50 nm, shorter than 3 x (20 nm + 1 nm). */
static void test_small_periodic_box_message_shows_lengths_at_any_scale(void **state) {
    fixture *f = *state;
    static const double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {5e-8, 1e-6, 1e-6};
    static const int periodic[3] = {1, 0, 0};
    const double x[3] = {2e-8, 5e-7, 5e-7}, r = 1e-8, rho = 2500.0;
    f->sys = make_system(lo, hi, periodic, 1e-12, GRAN_HOOKE, 1e3, 0.0, 0.5, 1);
    assert_ok(gran_set_skin(f->sys, 1e-9), f->sys);
    assert_ok(gran_add_particles(f->sys, 1, x, NULL, NULL, &r, &rho, NULL), f->sys);
    assert_rejected(f, gran_step(f->sys, 1), GRAN_ERR_STATE, "periodic", "5e-08");
    assert_said(f, "enlarge the box");
}

/* Three isolated particles falling under g = 10 with dt = 0.01 and skin 0.1: particle 2
 * starts at 4 down, so its half-kick velocity in step s is 4.05 + 0.1 (s - 1) and the
 * drift first exceeds skin/2 = 0.05 in step 11. */
static gran_system *falling_system(void) {
    static const double g[3] = {0.0, 0.0, -10.0};
    const double x[9] = {2.0, 2.0, 8.0, 5.0, 5.0, 8.0, 8.0, 8.0, 8.0};
    const double v[9] = {0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, -4.0};
    const double r[3] = {0.5, 0.5, 0.5}, rho[3] = {1.0, 1.0, 1.0};
    gran_system *sys =
        make_system(BOX_LO, BOX_HI, CLOSED, 0.01, MODEL, KN, GAMMA_N, XMU, DAMPFLAG);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_set_skin(sys, 0.1), sys);
    assert_ok(gran_add_particles(sys, 3, x, v, NULL, r, rho, NULL), sys);
    return sys;
}

static void test_unstable_step_stops_at_last_complete_step(void **state) {
    fixture *f = *state;
    f->sys = falling_system();
    f->twin = falling_system();
    assert_ok(gran_step(f->sys, 5), f->sys);
    assert_status_msg(gran_step(f->sys, 100), GRAN_ERR_UNSTABLE, f->sys, "particle 2");
    assert_message_has(f->sys, "step 11");
    assert_message_has(f->sys, "smaller timestep");
    assert_message_has(f->sys, "larger skin");
    assert_int_equal(gran_current_step(f->sys), 10);
    /* bit for bit the state of a run that stopped at step 10 on its own */
    assert_ok(gran_step(f->twin, 5), f->twin);
    assert_ok(gran_step(f->twin, 5), f->twin);
    assert_matches_twin(f);
    assert_true(gran_current_time(f->sys) == gran_current_time(f->twin));
    /* and the refusal repeats without moving anything */
    assert_rejected(f, gran_step(f->sys, 1), GRAN_ERR_UNSTABLE, "particle 2", "step 11");
}

static void test_unstable_first_step_changes_nothing(void **state) {
    fixture *f = *state;
    double v[9], force[9];
    int k;
    f->sys = falling_system();
    assert_ok(gran_get_velocities(f->sys, v, 3), f->sys);
    v[8] = -50.0; /* particle 2 would drift 0.5 > skin/2 in step 1 */
    assert_ok(gran_set_velocities(f->sys, v, 3), f->sys);
    remember(f);
    assert_fails(gran_step(f->sys, 3), GRAN_ERR_UNSTABLE, f->sys, "particle 2", "step 1");
    assert_message_has(f->sys, "smaller timestep");
    assert_int_equal(gran_current_step(f->sys), 0);
    assert_true(gran_current_time(f->sys) == 0.0);
    /* still at step 0, so the forces are still those "before the first step": zero */
    assert_ok(gran_get_forces(f->sys, force, 3), f->sys);
    for (k = 0; k < 9; ++k)
        if (force[k] != f->before.f[k])
            fail_msg("the failed gran_step left force[%d] = %g (it was %g)", k, force[k],
                     f->before.f[k]);
    expect_unchanged(f);
}

/* ------------------------------------------------------------------------------------ */
/* Values read back */

static void test_getters_return_inputs_in_id_order(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    batch c = standard_batch();
    double x[6 * NP], v[6 * NP], w[6 * NP], r[2 * NP], m[2 * NP];
    int64_t ids[2 * NP];
    int k;
    for (k = 0; k < NP; ++k) { /* a second, different batch */
        c.radius[k] = 0.1 * (k + 1);
        c.density[k] = 3.0 + k;
        c.x[3 * k] += 0.5;
        c.v[3 * k + 1] = -k;
        c.omega[3 * k + 2] = 10.0 * k;
    }
    f->sys = configured_empty_system();
    assert_ok(add_batch(f->sys, &b, NULL), f->sys);
    assert_ok(add_batch(f->sys, &c, NULL), f->sys);
    assert_ok(gran_get_ids(f->sys, ids, 2 * NP), f->sys);
    assert_ok(gran_get_positions(f->sys, x, 2 * NP), f->sys);
    assert_ok(gran_get_velocities(f->sys, v, 2 * NP), f->sys);
    assert_ok(gran_get_omegas(f->sys, w, 2 * NP), f->sys);
    assert_ok(gran_get_radii(f->sys, r, 2 * NP), f->sys);
    assert_ok(gran_get_masses(f->sys, m, 2 * NP), f->sys);
    for (k = 0; k < 2 * NP; ++k) {
        const batch *src = k < NP ? &b : &c;
        const int i = k % NP;
        const double rad = src->radius[i];
        int a;
        assert_int_equal(ids[k], k);
        assert_true(r[k] == rad);
        assert_close(m[k], src->density[i] * 4.0 / 3.0 * M_PI * rad * rad * rad, 1e-15);
        for (a = 0; a < 3; ++a) {
            assert_true(x[3 * k + a] == src->x[3 * i + a]);
            assert_true(v[3 * k + a] == src->v[3 * i + a]);
            assert_true(w[3 * k + a] == src->omega[3 * i + a]);
        }
    }
}

static void test_forces_are_zero_before_first_step(void **state) {
    fixture *f = *state;
    double force[3 * NP], torque[3 * NP];
    int k;
    assert_ok(gran_get_forces(f->sys, force, NP), f->sys);
    assert_ok(gran_get_torques(f->sys, torque, NP), f->sys);
    for (k = 0; k < 3 * NP; ++k) {
        assert_true(force[k] == 0.0);
        assert_true(torque[k] == 0.0);
    }
    assert_int_equal(gran_contact_count(f->sys), 0);
}

static void test_energy_matches_definition(void **state) {
    fixture *f = *state;
    const batch b = standard_batch();
    double m[NP], ke_t, ke_r, want_t = 0.0, want_r = 0.0;
    int k, a;
    assert_ok(gran_get_masses(f->sys, m, NP), f->sys);
    for (k = 0; k < NP; ++k)
        for (a = 0; a < 3; ++a) {
            const double vv = b.v[3 * k + a], ww = b.omega[3 * k + a];
            want_t += 0.5 * m[k] * vv * vv;
            want_r += 0.5 * 0.4 * m[k] * b.radius[k] * b.radius[k] * ww * ww;
        }
    assert_ok(gran_get_energy(f->sys, &ke_t, &ke_r), f->sys);
    assert_close(ke_t, want_t, 1e-14);
    assert_close(ke_r, want_r, 1e-14);
}

/* ------------------------------------------------------------------------------------ */

#define BARE(t) cmocka_unit_test_setup_teardown(t, setup_bare, teardown)
#define EMPTY(t) cmocka_unit_test_setup_teardown(t, setup_empty, teardown)
#define STANDARD(t) cmocka_unit_test_setup_teardown(t, setup_standard, teardown)

int main(void) {
    const struct CMUnitTest tests[] = {
        /* lifecycle, errors, version */
        BARE(test_create_rejects_null_out),
        EMPTY(test_create_gives_empty_unstepped_system),
        BARE(test_destroy_null_is_noop),
        BARE(test_last_error_of_null_handle_is_a_message),
        STANDARD(test_last_error_is_empty_after_success),
        BARE(test_status_string_of_every_status),
        BARE(test_version_matches_header),
        /* model names */
        BARE(test_model_from_name_accepts_all_twelve_names),
        BARE(test_model_from_name_rejects_unknown_and_leaves_out),
        BARE(test_model_name_round_trips),
        /* NULL handle */
        BARE(test_null_handle_to_configuration_calls),
        BARE(test_null_handle_to_particle_calls),
        BARE(test_null_handle_to_getters),
        BARE(test_null_handle_counts_are_zero),
        /* NULL required pointers */
        EMPTY(test_set_box_rejects_null_pointers),
        STANDARD(test_set_gravity_rejects_null),
        STANDARD(test_add_particles_rejects_null_required_arrays),
        STANDARD(test_add_particles_accepts_null_optional_arrays),
        STANDARD(test_bulk_setters_reject_null),
        STANDARD(test_getters_reject_null_buffer),
        STANDARD(test_get_energy_rejects_null_outputs),
        STANDARD(test_get_frozen_rejects_null_out),
        /* non-finite values */
        EMPTY(test_set_box_rejects_nonfinite_corner),
        STANDARD(test_scalar_parameters_reject_nonfinite),
        STANDARD(test_set_gravity_rejects_nonfinite_element),
        STANDARD(test_add_particles_rejects_nonfinite_element),
        STANDARD(test_bulk_setters_reject_nonfinite_element),
        /* out-of-domain values */
        STANDARD(test_scalar_parameters_reject_out_of_domain),
        STANDARD(test_scalar_parameters_accept_domain_edges),
        STANDARD(test_add_particles_rejects_nonpositive_radius_and_density),
        /* flags and enums */
        STANDARD(test_flags_reject_values_other_than_0_and_1),
        EMPTY(test_set_box_rejects_bad_periodic_flag),
        STANDARD(test_set_pair_style_rejects_unknown_model),
        /* box */
        EMPTY(test_set_box_rejects_hi_not_above_lo),
        EMPTY(test_rejected_box_keeps_previous_box),
        STANDARD(test_set_box_after_particles_is_state_error),
        EMPTY(test_add_particles_before_box_is_state_error),
        STANDARD(test_closed_axis_rejects_particle_outside),
        STANDARD(test_closed_box_includes_its_faces),
        BARE(test_periodic_axis_wraps_and_counts_images),
        BARE(test_periodic_axis_still_rejects_closed_axis_outside),
        BARE(test_periodic_axis_rejects_unrepresentable_image),
        /* ids and frozen particles */
        STANDARD(test_frozen_calls_reject_unknown_id),
        BARE(test_ids_are_sequential_across_adds),
        STANDARD(test_failed_add_adds_nothing),
        STANDARD(test_frozen_particle_rejects_nonzero_velocity),
        STANDARD(test_freezing_zeroes_velocity_and_omega),
        /* buffer sizes */
        STANDARD(test_getters_reject_small_buffer),
        STANDARD(test_getters_accept_larger_buffer),
        STANDARD(test_bulk_setters_reject_wrong_count),
        /* threads */
        STANDARD(test_set_threads),
        STANDARD(test_profile_counts_the_steps),
        /* stepping */
        EMPTY(test_step_before_configuration_names_missing_calls),
        EMPTY(test_step_with_particles_before_configuration_changes_nothing),
        STANDARD(test_step_rejects_negative_nsteps),
        STANDARD(test_step_zero_changes_nothing),
        BARE(test_small_periodic_box_is_state_error),
        BARE(test_small_periodic_box_message_shows_lengths_at_any_scale),
        BARE(test_unstable_step_stops_at_last_complete_step),
        BARE(test_unstable_first_step_changes_nothing),
        /* values read back */
        BARE(test_getters_return_inputs_in_id_order),
        STANDARD(test_forces_are_zero_before_first_step),
        STANDARD(test_energy_matches_definition),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
