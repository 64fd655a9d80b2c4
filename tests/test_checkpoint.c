/* Checkpoints (gran_save, gran_load and the buffer variants).
 *
 * The reference is the run that was never interrupted: a system saved halfway and
 * loaded, in this process or in a new one, must end bitwise equal to it in everything
 * the API can observe (and in its own next checkpoint), for every contact law, with
 * walls in motion, periodic axes, frozen particles, external forces, contact tracking
 * and a chute flow. Saving between a change of state and the next step must not change
 * the future either. Saves must be atomic under SIGKILL, and every damaged checkpoint
 * must be refused with GRAN_ERR_FORMAT and a message saying what is wrong. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <dirent.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* ---- small helpers ------------------------------------------------------------------- */

static uint64_t rng_state;
static double uniform(void) { return splitmix_uniform(&rng_state); }
static double symmetric(double scale) { return scale * (2.0 * uniform() - 1.0); }

static double now_seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* A scratch directory, and paths in it. */
typedef struct {
    char dir[64];
} scratch;

static scratch make_scratch(void) {
    scratch s;
    snprintf(s.dir, sizeof s.dir, "/tmp/gran-ckpt-XXXXXX");
    assert_non_null(mkdtemp(s.dir));
    return s;
}

static void scratch_path(const scratch *s, const char *name, char *out, size_t size) {
    snprintf(out, size, "%s/%s", s->dir, name);
}

static void remove_scratch(const scratch *s) {
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", s->dir);
    assert_int_equal(system(cmd), 0);
}

/* The names in a directory, joined by spaces (for listings in messages); returns how
 * many there are. */
static size_t list_dir(const char *dir, char *names, size_t size) {
    DIR *d = opendir(dir);
    assert_non_null(d);
    size_t count = 0;
    names[0] = '\0';
    for (struct dirent *e; (e = readdir(d)) != NULL;) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
        ++count;
        size_t used = strlen(names);
        snprintf(names + used, size - used, "%s%s", used ? " " : "", e->d_name);
    }
    closedir(d);
    return count;
}

static unsigned char *read_whole(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    if (!f) fail_msg("cannot open %s", path);
    unsigned char *bytes = NULL;
    size_t n = 0, cap = 0, got;
    do {
        if (n == cap) {
            cap = cap ? 2 * cap : 1 << 16;
            bytes = realloc(bytes, cap);
            assert_non_null(bytes);
        }
        got = fread(bytes + n, 1, cap - n, f);
        n += got;
    } while (got > 0);
    fclose(f);
    *size = n;
    return bytes;
}

static void write_whole(const char *path, const void *bytes, size_t size) {
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(bytes, 1, size, f), size);
    assert_int_equal(fclose(f), 0);
}

/* gran_save_buffer into a fresh allocation (NULL and a status on failure; no cmocka
 * assertion, so that forked children may use it). */
static unsigned char *checkpoint_of(const gran_system *sys, size_t *size, gran_status *st) {
    *st = gran_save_buffer(sys, NULL, 0, size);
    if (*st != GRAN_OK) return NULL;
    unsigned char *bytes = malloc(*size);
    if (!bytes) {
        *st = GRAN_ERR_NOMEM;
        return NULL;
    }
    *st = gran_save_buffer(sys, bytes, *size, size);
    if (*st != GRAN_OK) {
        free(bytes);
        return NULL;
    }
    return bytes;
}

static unsigned char *checkpoint_bytes(const gran_system *sys, size_t *size) {
    gran_status st;
    unsigned char *bytes = checkpoint_of(sys, size, &st);
    assert_ok(st, sys);
    return bytes;
}

/* ---- everything the API can observe, as named sections of one byte string ------------ */

typedef struct {
    unsigned char *data;
    size_t size, cap;
} blob;

static int blob_put(blob *b, const void *bytes, size_t n) {
    if (b->size + n > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->size + n) cap *= 2;
        unsigned char *grown = realloc(b->data, cap);
        if (!grown) return 0;
        b->data = grown;
        b->cap = cap;
    }
    if (n) memcpy(b->data + b->size, bytes, n);
    b->size += n;
    return 1;
}

/* A section: its name, its length, its bytes. */
static gran_status section(blob *b, const char *name, const void *bytes, size_t n) {
    const uint64_t length = n;
    return blob_put(b, name, strlen(name) + 1) && blob_put(b, &length, sizeof length) &&
                   blob_put(b, bytes, n)
               ? GRAN_OK
               : GRAN_ERR_NOMEM;
}

#define TRY(expr)                                                                          \
    do {                                                                                   \
        st = (expr);                                                                       \
        if (st != GRAN_OK) goto done;                                                      \
    } while (0)

/* Counts, step, time, every per-particle array, frozen flags, walls (force, motion,
 * each particle's shear history with each), the contact records, energy budget and
 * stress when tracking is on, and the system's own checkpoint. No cmocka assertion
 * here: forked children call it too. */
static gran_status observe(const gran_system *sys, blob *out) {
    const size_t n = gran_count(sys), cap = n ? n : 1, walls = gran_wall_count(sys);
    const size_t counts[4] = {n, walls, gran_contact_count(sys), gran_neighbor_count(sys)};
    const int64_t step = gran_current_step(sys);
    const double time = gran_current_time(sys);
    double *vec = malloc(3 * cap * sizeof(double));
    int64_t *ids = malloc(cap * sizeof(int64_t));
    int32_t *ints = malloc(3 * cap * sizeof(int32_t));
    int *flags = malloc(cap * sizeof(int));
    gran_contact *records = NULL;
    unsigned char *bytes = NULL;
    gran_status st = GRAN_ERR_NOMEM;
    if (!vec || !ids || !ints || !flags) goto done;
    TRY(section(out, "counts", counts, sizeof counts));
    TRY(section(out, "step", &step, sizeof step));
    TRY(section(out, "time", &time, sizeof time));
    TRY(gran_get_ids(sys, ids, cap));
    TRY(section(out, "ids", ids, n * sizeof(int64_t)));
#define VECTORS(getter, name, per)                                                         \
    TRY(getter(sys, vec, cap));                                                            \
    TRY(section(out, name, vec, (per) * n * sizeof(double)))
    VECTORS(gran_get_positions, "positions", 3);
    VECTORS(gran_get_velocities, "velocities", 3);
    VECTORS(gran_get_omegas, "omegas", 3);
    VECTORS(gran_get_forces, "forces", 3);
    VECTORS(gran_get_torques, "torques", 3);
    VECTORS(gran_get_radii, "radii", 1);
    VECTORS(gran_get_masses, "masses", 1);
#undef VECTORS
    TRY(gran_get_images(sys, ints, cap));
    TRY(section(out, "images", ints, 3 * n * sizeof(int32_t)));
    TRY(gran_get_types(sys, ints, cap));
    TRY(section(out, "types", ints, n * sizeof(int32_t)));
    for (size_t i = 0; i < n; ++i) TRY(gran_get_frozen(sys, ids[i], &flags[i]));
    TRY(section(out, "frozen flags", flags, n * sizeof(int)));
    double ke[2];
    TRY(gran_get_energy(sys, &ke[0], &ke[1]));
    TRY(section(out, "kinetic energy", ke, sizeof ke));
    for (int w = 0; w < (int)walls; ++w) {
        double motion[9];
        TRY(gran_get_wall_force(sys, w, motion));
        TRY(gran_get_wall_motion(sys, w, motion + 3, motion + 6));
        TRY(section(out, "wall force and motion", motion, sizeof motion));
        for (size_t i = 0; i < n; ++i)
            TRY(gran_get_wall_contact_history(sys, ids[i], w, &vec[3 * i]));
        TRY(section(out, "wall contact history", vec, 3 * n * sizeof(double)));
    }
    size_t ncontacts = 0;
    if (gran_get_contacts(sys, NULL, 0, &ncontacts) == GRAN_OK) { /* tracking is on */
        records = malloc((ncontacts ? ncontacts : 1) * sizeof(gran_contact));
        if (!records) goto done;
        TRY(gran_get_contacts(sys, records, ncontacts, &ncontacts));
        TRY(section(out, "contact records", records, ncontacts * sizeof(gran_contact)));
        gran_energy e;
        TRY(gran_get_energy_budget(sys, &e));
        TRY(section(out, "energy budget", &e, sizeof e));
        double stress[6];
        TRY(gran_get_stress(sys, stress));
        TRY(section(out, "stress", stress, sizeof stress));
    }
    size_t size;
    bytes = checkpoint_of(sys, &size, &st);
    if (!bytes) goto done;
    TRY(section(out, "checkpoint", bytes, size));
done:
    free(vec);
    free(ids);
    free(ints);
    free(flags);
    free(records);
    free(bytes);
    return st;
}

static blob observed(const gran_system *sys) {
    blob b = {NULL, 0, 0};
    assert_ok(observe(sys, &b), sys);
    return b;
}

/* Bitwise equality, section by section, naming the first that differs. */
static void assert_same_observation(const blob *expected, const blob *got, const char *what) {
    size_t at = 0;
    while (at < expected->size) {
        const char *name = (const char *)expected->data + at;
        const size_t header = strlen(name) + 1 + sizeof(uint64_t);
        uint64_t length;
        memcpy(&length, expected->data + at + header - sizeof length, sizeof length);
        const size_t end = at + header + (size_t)length;
        if (got->size < end || memcmp(expected->data + at, got->data + at, header) != 0)
            fail_msg("%s: section \"%s\" differs in length (or is missing)", what, name);
        for (size_t k = at + header; k < end; ++k)
            if (expected->data[k] != got->data[k])
                fail_msg("%s: section \"%s\" differs at byte %zu of %zu", what, name,
                         k - at - header, (size_t)length);
        at = end;
    }
    if (got->size != expected->size) fail_msg("%s: extra sections", what);
}

/* ---- scenes ---------------------------------------------------------------------------- */

typedef enum { PIPE, CHUTE } scene_kind;

/* A horizontal pipe, periodic along its axis x, with a flat floor across it: the floor
 * (wall 0) has its own law and is wiggled vertically, the cylinder (wall 1) turns about
 * x. 300 spheres thrown down and sideways under gravity tilted along the pipe; ids 0-9
 * frozen, held external forces on every particle, types 0-2, contact tracking on. */
static gran_system *make_pipe(gran_model model) {
    const double lo[3] = {0, -3, -3}, hi[3] = {8, 3, 3}, g[3] = {1, 0, -5};
    const int periodic[3] = {1, 0, 0};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, model, 1e4, 50, 0.5, 1);
    int floor_id, pipe_id;
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_wall_plane(sys, 2, -1.8, 1, &floor_id), sys);
    assert_ok(gran_set_wall_pair_style(sys, floor_id, model, 2e4, 30, 0.3, 1), sys);
    assert_ok(gran_set_wall_wiggle(sys, floor_id, 2, 0.02, 0.05), sys);
    assert_ok(gran_add_wall_cylinder(sys, 0, 0, 0, 2.5, &pipe_id), sys);
    assert_ok(gran_set_wall_shear(sys, pipe_id, 0, 1.0), sys);
    /* the lower part of the pipe, about a quarter full; insertion keeps spheres inside
     * the cylinder and above the floor */
    const double rlo[3] = {0, -2.5, -1.8}, rhi[3] = {8, 2.5, 0.2}, v0[3] = {0, 0, -2};
    size_t n = 0;
    assert_ok(gran_insert_random(sys, rlo, rhi, 300, 0.18, 0.24, 1.0, v0, 7, NULL, &n), sys);
    assert_int_equal(n, 300);
    double *v = malloc(3 * n * sizeof(double)), *w = malloc(3 * n * sizeof(double));
    double *f = malloc(3 * n * sizeof(double)), *t = malloc(3 * n * sizeof(double));
    int32_t *types = malloc(n * sizeof(int32_t));
    rng_state = 2024;
    for (size_t k = 0; k < 3 * n; ++k) {
        v[k] = symmetric(1.5) + v0[k % 3];
        w[k] = symmetric(5.0);
        f[k] = symmetric(0.02);
        t[k] = symmetric(1e-3);
    }
    for (size_t i = 0; i < n; ++i) types[i] = (int32_t)(i % 3);
    assert_ok(gran_set_velocities(sys, v, n), sys);
    assert_ok(gran_set_omegas(sys, w, n), sys);
    assert_ok(gran_set_external(sys, f, t, n), sys);
    assert_ok(gran_set_types(sys, types, n), sys);
    for (int64_t id = 0; id < 10; ++id) assert_ok(gran_set_frozen(sys, id, 1), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    free(v); free(w); free(f); free(t); free(types);
    return sys;
}

/* tests/test_parity.c's chute, small: a frozen rough base of 8 x 4 spheres, 126 free
 * ones thrown onto it, gravity tilted by 26 degrees, periodic in x and y; tracking off. */
static gran_system *make_chute(gran_model model) {
    const double lo[3] = {0, 0, -1}, hi[3] = {8, 4, 12};
    const int periodic[3] = {1, 1, 0};
    const double g[3] = {sin(26.0 * M_PI / 180.0), 0, -cos(26.0 * M_PI / 180.0)};
    enum { NBASE = 8 * 4, NFLOW = 7 * 3 * 6, N = NBASE + NFLOW };
    double x[3 * N], v[3 * N], w[3 * N], r[N], rho[N];
    rng_state = 12345;
    for (size_t i = 0; i < N; ++i) {
        const int flow = i >= NBASE;
        const size_t k = flow ? i - NBASE : i, nx = flow ? 7 : 8, ny = flow ? 3 : 4;
        const double a = flow ? 1.02 : 1.0;
        x[3 * i] = (k % nx + 0.5) * a + symmetric(0.02);
        x[3 * i + 1] = (k / nx % ny + 0.5) * a + symmetric(0.02);
        x[3 * i + 2] = flow ? 1.0 + (k / (nx * ny) + 0.5) * a : 0.5 * uniform();
        for (int d = 0; d < 3; ++d) {
            v[3 * i + d] = flow ? symmetric(1.0) - 3.0 * (d == 2) : 0.0;
            w[3 * i + d] = flow ? symmetric(1.0) : 0.0;
        }
        r[i] = 0.4 + 0.1 * uniform();
        rho[i] = 1.0 + 0.5 * uniform();
    }
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, model, 2e5, 50, 0.5, 1);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, N, x, v, w, r, rho, NULL), sys);
    for (int64_t id = 0; id < NBASE; ++id) assert_ok(gran_set_frozen(sys, id, 1), sys);
    return sys;
}

static gran_system *make_scene(scene_kind kind, gran_model model) {
    return kind == PIPE ? make_pipe(model) : make_chute(model);
}

/* Wall contacts in the last force evaluation (tracking must be on). */
static size_t wall_contacts(const gran_system *sys) {
    size_t count = 0, walls = 0;
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    gran_contact *c = malloc((count ? count : 1) * sizeof *c);
    assert_ok(gran_get_contacts(sys, c, count, &count), sys);
    for (size_t k = 0; k < count; ++k) walls += c[k].kind == GRAN_CONTACT_WALL;
    free(c);
    return walls;
}

/* ---- 1. the bar: a restart changes nothing ------------------------------------------- */

/* N steps in all, restarted at N/2. Storage is reordered every 1000 steps by absolute
 * count, so N = 2400 puts the reorder of step 2000 after the restart at 1200 (and under
 * Valgrind N = 1100 that of step 1000 after 550); the neighbor list is rebuilt several
 * times after it too (counted below). */
static int64_t total_steps(void) { return test_quick() ? 1100 : 2400; }

/* A new process is this test program started afresh (fork and exec), so that nothing of
 * the saving process's memory is there: a checkpoint that leaned on it would fail. It
 * runs natively even under Valgrind (no --trace-children), which checks the same load
 * in this process through the buffer variant. */
static char self_path[4096];

/* This program's file, wherever it was started from (Valgrind reports the client's). */
static void find_self(const char *argv0) {
    const ssize_t n = readlink("/proc/self/exe", self_path, sizeof self_path - 1);
    if (n > 0) self_path[n] = '\0';
    else snprintf(self_path, sizeof self_path, "%s", argv0);
}

/* The child's side: load the checkpoint, step, write what it observes (unless result is
 * "-"). The exit code names the stage that failed. */
static int continue_from(const char *checkpoint, int64_t steps, const char *result) {
    gran_system *sys = NULL;
    blob b = {NULL, 0, 0};
    int code = 0;
    if (gran_load(checkpoint, &sys) != GRAN_OK) code = 2;
    else if (gran_step(sys, steps) != GRAN_OK) code = 3;
    else if (strcmp(result, "-") != 0) {
        FILE *f = NULL;
        if (observe(sys, &b) != GRAN_OK) code = 4;
        else if (!(f = fopen(result, "wb")) || fwrite(b.data, 1, b.size, f) != b.size) code = 5;
        if (f && fclose(f) != 0) code = 5;
    }
    gran_destroy(sys);
    free(b.data);
    return code;
}

/* Run continue_from in a new process; returns its wait status. */
static int continue_elsewhere(const char *checkpoint, int64_t steps, const char *result) {
    char count[32];
    snprintf(count, sizeof count, "%lld", (long long)steps);
    fflush(stdout);
    const pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        execl(self_path, self_path, "--continue", checkpoint, count, result, (char *)NULL);
        _exit(127);
    }
    int status;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    return status;
}

typedef struct {
    const char *name;
    scene_kind kind;
    gran_model model;
} bar_case;

static void test_restart_is_bitwise(void **state) {
    const bar_case *bc = *state;
    const int64_t n = total_steps(), half = n / 2;
    assert_true(half % 1000 != 0 && half / 1000 < n / 1000); /* a reorder after the restart */

    gran_system *a = make_scene(bc->kind, bc->model);
    assert_ok(gran_step(a, n), a);
    blob expected = observed(a);

    gran_system *b = make_scene(bc->kind, bc->model);
    assert_ok(gran_step(b, half), b);
    /* the restart carries history: pairs (and, in the pipe, walls) are in contact */
    assert_true(gran_contact_count(b) > 0);
    if (bc->kind == PIPE) assert_true(wall_contacts(b) > 0);

    /* in a new process, through a file */
    scratch dir = make_scratch();
    char path[128], result[128];
    scratch_path(&dir, "state.gran", path, sizeof path);
    scratch_path(&dir, "after", result, sizeof result);
    assert_ok(gran_save(b, path), b);
    const int status = continue_elsewhere(path, n - half, result);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
        fail_msg("the new process failed (wait status %#x)", (unsigned)status);
    blob child = {NULL, 0, 0};
    child.data = read_whole(result, &child.size);
    assert_same_observation(&expected, &child, "loaded in another process");

    /* in this process, through a buffer */
    size_t size;
    unsigned char *bytes = checkpoint_bytes(b, &size);
    gran_system *c = NULL;
    assert_ok(gran_load_buffer(bytes, size, &c), c);
    free(bytes); /* the loaded system owns nothing of the buffer */
    assert_ok(gran_step(c, n - half), c);
    blob loaded = observed(c);
    assert_same_observation(&expected, &loaded, "loaded from a buffer");

    /* and the saved system itself goes on as if never saved; in chunks (bitwise the same
     * as one call) to count the rebuilds by the changes of the neighbor count */
    int rebuilds = 0;
    for (int64_t done = half; done < n; done += 50) {
        const size_t before = gran_neighbor_count(b);
        assert_ok(gran_step(b, done + 50 <= n ? 50 : n - done), b);
        rebuilds += gran_neighbor_count(b) != before;
    }
    blob saved = observed(b);
    assert_same_observation(&expected, &saved, "the saved system, stepped on");
    printf("  %-26s %zu bytes/particle, %d neighbor-count changes after the restart\n",
           bc->name, size / gran_count(b), rebuilds);
    assert_true(rebuilds >= 2);

    free(expected.data); free(child.data); free(loaded.data); free(saved.data);
    gran_destroy(a); gran_destroy(b); gran_destroy(c);
    remove_scratch(&dir);
}

/* ---- 2. saving between a change of state and the next step ----------------------------- */

/* The first contact record of a kind (tracking is on in the pipe). */
static gran_contact first_contact(const gran_system *sys, gran_contact_kind kind) {
    size_t count = 0;
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    gran_contact *c = malloc((count ? count : 1) * sizeof *c);
    assert_ok(gran_get_contacts(sys, c, count, &count), sys);
    size_t k = 0;
    while (k < count && c[k].kind != (int32_t)kind) ++k;
    if (k == count) fail_msg("no contact of kind %d among %zu", (int)kind, count);
    const gran_contact found = c[k];
    free(c);
    return found;
}

typedef void (*state_change)(gran_system *sys);

static void halve_velocities(gran_system *sys) {
    const size_t n = gran_count(sys);
    double *v = malloc(3 * n * sizeof(double));
    assert_ok(gran_get_velocities(sys, v, n), sys);
    for (size_t k = 0; k < 3 * n; ++k) v[k] *= 0.5;
    assert_ok(gran_set_velocities(sys, v, n), sys);
    free(v);
}

/* Removing one particle of a touching pair sets the other contacts' history aside,
 * keyed by id, until the next build: the checkpoint must carry it. */
static void remove_touching(gran_system *sys) {
    const gran_contact c = first_contact(sys, GRAN_CONTACT_PARTICLE);
    assert_ok(gran_remove_particles(sys, 1, &c.j), sys);
}

/* The same without tracking, and with history to carry: another contact, of a pair
 * that stays, has a nonzero shear. */
static void remove_touching_untracked(gran_system *sys) {
    size_t count = 0;
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    gran_contact *c = malloc((count ? count : 1) * sizeof *c);
    assert_ok(gran_get_contacts(sys, c, count, &count), sys);
    const gran_contact gone = first_contact(sys, GRAN_CONTACT_PARTICLE);
    int carried = 0;
    for (size_t k = 0; k < count; ++k)
        carried |= c[k].kind == GRAN_CONTACT_PARTICLE && c[k].i != gone.j && c[k].j != gone.j &&
                   norm3(c[k].shear) > 0.0;
    free(c);
    assert_true(carried);
    assert_ok(gran_track_contacts(sys, 0), sys);
    assert_ok(gran_remove_particles(sys, 1, &gone.j), sys);
}

static void set_pair_history(gran_system *sys) {
    const gran_contact c = first_contact(sys, GRAN_CONTACT_PARTICLE);
    const double shear[3] = {1e-3, -2e-3, 5e-4};
    assert_ok(gran_set_contact_history(sys, c.i, c.j, shear), sys);
}

static void set_wall_history(gran_system *sys) {
    const gran_contact c = first_contact(sys, GRAN_CONTACT_WALL);
    const double shear[3] = {-1e-3, 1e-3, 2e-3};
    assert_ok(gran_set_wall_contact_history(sys, c.i, (int)c.j, shear), sys);
}

/* The history of every pair of ids, pending, carried or listed, as the getter reports
 * it (observe() covers the walls'). */
static void assert_same_history(const gran_system *a, const gran_system *b) {
    const size_t n = gran_count(a);
    int64_t *ids = malloc(n * sizeof(int64_t));
    assert_ok(gran_get_ids(a, ids, n), a);
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j) {
            double sa[3], sb[3];
            assert_ok(gran_get_contact_history(a, ids[i], ids[j], sa), a);
            assert_ok(gran_get_contact_history(b, ids[i], ids[j], sb), b);
            if (memcmp(sa, sb, sizeof sa) != 0)
                fail_msg("history of pair %lld-%lld differs after loading", (long long)ids[i],
                         (long long)ids[j]);
        }
    free(ids);
}

/* A few more spheres where the pipe has room, above the others. */
static void insert_more(gran_system *sys) {
    const double lo[3] = {0, -1, 1.2}, hi[3] = {8, 1, 1.6};
    size_t inserted = 0;
    assert_ok(gran_insert_random(sys, lo, hi, 5, 0.18, 0.2, 1.0, NULL, 11, NULL, &inserted), sys);
    assert_true(inserted > 0);
}

/* A ceiling, with its shear history to come. */
static void add_ceiling(gran_system *sys) {
    assert_ok(gran_add_wall_plane(sys, 2, 1.0, -1, NULL), sys);
}

static void stop_tracking(gran_system *sys) { assert_ok(gran_track_contacts(sys, 0), sys); }

/* Another law: the list's history must follow at the next setup. */
static void change_law(gran_system *sys) {
    assert_ok(gran_set_pair_style(sys, GRAN_HERTZ_HISTORY, 1e4, 40, 0.4, 1), sys);
}

/* Only held forces: the next step starts with a setup evaluation on the list as it is
 * (not on a fresh list in a new storage order), which the checkpoint must carry. */
static void set_drag(gran_system *sys) {
    const size_t n = gran_count(sys);
    double *f = malloc(3 * n * sizeof(double));
    assert_non_null(f);
    for (size_t k = 0; k < 3 * n; ++k) f[k] = 1e-3 * (double)((int)(k % 7) - 3);
    assert_ok(gran_set_external(sys, f, NULL, n), sys);
    free(f);
}

static void freeze_and_clear(gran_system *sys) {
    assert_ok(gran_set_frozen(sys, 20, 1), sys);
    assert_ok(gran_set_frozen(sys, 0, 0), sys);
    assert_ok(gran_clear_external(sys), sys);
}

typedef struct {
    const char *name;
    state_change change;
} change_case;

/* Two identical pipes, stepped, changed alike; one is saved to a buffer right after
 * the change and replaced by what loads from it. Before any step and after some, the
 * two must be bitwise the same (pending and carried history included). */
static void test_save_after_state_change(void **state) {
    const change_case *cc = *state;
    const int64_t steps = test_quick() ? 300 : 400;
    gran_system *plain = make_pipe(GRAN_HOOKE_HISTORY), *saved = make_pipe(GRAN_HOOKE_HISTORY);
    assert_ok(gran_step(plain, steps), plain);
    assert_ok(gran_step(saved, steps), saved);
    cc->change(plain);
    cc->change(saved);
    size_t size;
    unsigned char *bytes = checkpoint_bytes(saved, &size);
    gran_system *loaded = NULL;
    assert_ok(gran_load_buffer(bytes, size, &loaded), loaded);
    free(bytes);
    gran_destroy(saved);
    blob x = observed(plain), y = observed(loaded);
    assert_same_observation(&x, &y, cc->name);
    assert_same_history(plain, loaded);
    free(x.data);
    free(y.data);
    assert_ok(gran_step(plain, steps), plain);
    assert_ok(gran_step(loaded, steps), loaded);
    x = observed(plain);
    y = observed(loaded);
    assert_same_observation(&x, &y, cc->name);
    free(x.data);
    free(y.data);
    gran_destroy(plain);
    gran_destroy(loaded);
}

/* ---- 3. atomic saves -------------------------------------------------------------------- */

/* n spheres on a cubic lattice in a periodic box (at least 4 sites a side, which a
 * periodic box needs), stepped once (so that there are forces and a neighbor list to
 * save). */
static gran_system *make_lattice(size_t n) {
    const size_t side = (size_t)fmax(4.0, ceil(cbrt((double)n)));
    const double a = 1.1, lo[3] = {0, 0, 0}, hi[3] = {side * a, side * a, side * a};
    const int periodic[3] = {1, 1, 1};
    double *x = malloc(3 * n * sizeof(double)), *v = malloc(3 * n * sizeof(double));
    double *r = malloc(n * sizeof(double)), *rho = malloc(n * sizeof(double));
    rng_state = 99;
    for (size_t i = 0; i < n; ++i) {
        const size_t c[3] = {i % side, i / side % side, i / (side * side)};
        for (int d = 0; d < 3; ++d) {
            x[3 * i + d] = (c[d] + 0.5) * a;
            v[3 * i + d] = symmetric(1.0);
        }
        r[i] = 0.45 + 0.1 * uniform();
        rho[i] = 1.0;
    }
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 1);
    assert_ok(gran_add_particles(sys, n, x, v, NULL, r, rho, NULL), sys);
    assert_ok(gran_step(sys, 1), sys);
    free(x); free(v); free(r); free(rho);
    return sys;
}

/* fork(), with the child's fatal signals back to their defaults: cmocka's handlers
 * would have a crashing child run the rest of the suite. */
static pid_t fork_child(void) {
    fflush(stdout);
    const pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        const int fatal[5] = {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT};
        for (int k = 0; k < 5; ++k) signal(fatal[k], SIG_DFL);
    }
    return pid;
}

/* The child saves two states to the same path, in turn, until it is killed; it says
 * when the first save is done. */
static void save_forever(gran_system *const states[2], const char *path, int ready_fd) {
    for (unsigned k = 0;; ++k) {
        if (gran_save(states[k % 2], path) != GRAN_OK) _exit(2);
        if (k == 0 && write(ready_fd, "r", 1) != 1) _exit(3);
    }
}

/* SIGKILL a writer at random moments in its loop of saves: after each kill the file at
 * the path must load and be, byte for byte, one of the two complete checkpoints.
 * What is left besides it can only be the killed writer's temporary, path.tmp.<pid>
 * (the writer cannot clean up after SIGKILL; the next save by a process of that pid
 * would truncate and reuse it); it is counted, reported and removed. */
static void test_atomic_save_under_sigkill(void **state) {
    (void)state;
    const size_t n = test_quick() ? 5000 : 100000;
    const int kills = test_quick() ? 3 : 10;
    gran_system *states[2] = {make_lattice(n), make_lattice(n)};
    assert_ok(gran_step(states[1], 1), states[1]); /* another state of the same size */
    size_t size[2];
    unsigned char *expected[2] = {checkpoint_bytes(states[0], &size[0]),
                                  checkpoint_bytes(states[1], &size[1])};
    assert_true(size[0] == size[1] && memcmp(expected[0], expected[1], size[0]) != 0);

    scratch dir = make_scratch();
    char path[128], names[1024];
    scratch_path(&dir, "state.gran", path, sizeof path);
    double t0 = now_seconds();
    assert_ok(gran_save(states[0], path), states[0]);
    const double save_time = now_seconds() - t0;
    gran_system *check = NULL;
    t0 = now_seconds();
    assert_ok(gran_load(path, &check), check);
    const double load_time = now_seconds() - t0;
    gran_destroy(check);
    printf("  %zu particles: checkpoint %zu bytes (%.1f per particle), save %.3f s, "
           "load %.3f s\n", n, size[0], (double)size[0] / (double)n, save_time, load_time);

    int leftovers = 0, seen[2] = {0, 0};
    rng_state = 4242;
    for (int k = 0; k < kills; ++k) {
        int ready[2];
        assert_int_equal(pipe(ready), 0);
        const pid_t pid = fork_child();
        if (pid == 0) {
            close(ready[0]);
            save_forever(states, path, ready[1]);
        }
        close(ready[1]);
        char byte;
        assert_int_equal(read(ready[0], &byte, 1), 1);
        close(ready[0]);
        /* anywhere in the next one or two saves */
        const double delay = 2.0 * save_time * uniform();
        const struct timespec pause = {(time_t)delay, (long)(1e9 * (delay - floor(delay)))};
        nanosleep(&pause, NULL);
        assert_int_equal(kill(pid, SIGKILL), 0);
        int status;
        assert_int_equal(waitpid(pid, &status, 0), pid);
        assert_true(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

        size_t got;
        unsigned char *bytes = read_whole(path, &got);
        int which = -1;
        for (int s = 0; s < 2; ++s)
            if (got == size[s] && memcmp(bytes, expected[s], got) == 0) which = s;
        if (which < 0)
            fail_msg("kill %d after %.4f s: %s is no complete checkpoint (%zu bytes)", k, delay,
                     path, got);
        ++seen[which];
        free(bytes);
        gran_system *loaded = NULL;
        assert_ok(gran_load(path, &loaded), loaded);
        assert_int_equal(gran_count(loaded), n);
        gran_destroy(loaded);

        char temporary[160];
        snprintf(temporary, sizeof temporary, "%s.tmp.%ld", path, (long)pid);
        const size_t entries = list_dir(dir.dir, names, sizeof names);
        const int left = access(temporary, F_OK) == 0;
        if (entries != 1 + (size_t)left)
            fail_msg("after kill %d the directory holds: %s", k, names);
        if (left) {
            ++leftovers;
            assert_int_equal(unlink(temporary), 0);
        }
    }
    printf("  %d kills: the file held the first state %d times, the second %d; the killed "
           "writer's temporary was left %d times\n", kills, seen[0], seen[1], leftovers);
    free(expected[0]);
    free(expected[1]);
    gran_destroy(states[0]);
    gran_destroy(states[1]);
    remove_scratch(&dir);
}

/* A failed save leaves nothing behind: not in a missing directory, not next to a
 * directory that the rename cannot replace. */
static void test_failed_save_leaves_nothing(void **state) {
    (void)state;
    gran_system *sys = make_lattice(8);
    snapshot before = take_snapshot(sys);
    scratch dir = make_scratch();
    char path[160], names[256];
    scratch_path(&dir, "missing/state.gran", path, sizeof path);
    assert_status_msg(gran_save(sys, path), GRAN_ERR_IO, sys, path);
    assert_int_equal(list_dir(dir.dir, names, sizeof names), 0);

    scratch_path(&dir, "taken", path, sizeof path);
    assert_int_equal(mkdir(path, 0755), 0);
    assert_status_msg(gran_save(sys, path), GRAN_ERR_IO, sys, path);
    if (list_dir(dir.dir, names, sizeof names) != 1) fail_msg("left behind: %s", names);
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    gran_destroy(sys);
    remove_scratch(&dir);
}

/* ---- 4. bad checkpoints ---------------------------------------------------------------- */

/* The header, as src/checkpoint.cpp writes it: "GRANSAVE", the byte-order tag
 * 0x01020304, the format version (uint32), the payload's size (uint64); then the
 * payload and its FNV-1a checksum (uint64). */
enum { ORDER_AT = 8, VERSION_AT = 12, LENGTH_AT = 16, PAYLOAD_AT = 24 };

/* Loading must fail with `expected`, a message containing `needle`, and an empty
 * system that holds it. */
static void assert_refused(const void *bytes, size_t size, gran_status expected,
                           const char *needle) {
    gran_system *out = NULL;
    assert_status_msg(gran_load_buffer(bytes, size, &out), expected, out, needle);
    assert_non_null(out);
    assert_int_equal(gran_count(out), 0);
    assert_int_equal(gran_wall_count(out), 0);
    gran_destroy(out);
}

static void assert_file_refused(const char *path, gran_status expected, const char *needle) {
    gran_system *out = NULL;
    assert_status_msg(gran_load(path, &out), expected, out, needle);
    assert_non_null(out);
    assert_int_equal(gran_count(out), 0);
    gran_destroy(out);
}

/* A small checkpoint with every part present: walls with history, tracking, frozen
 * particles, external forces. */
static unsigned char *small_checkpoint(size_t *size) {
    gran_system *sys = make_pipe(GRAN_HERTZ_HISTORY);
    const double lo[3] = {1.0, -INFINITY, -INFINITY}, hi[3] = {INFINITY, INFINITY, INFINITY};
    assert_ok(gran_step(sys, 400), sys);
    assert_ok(gran_remove_in_region(sys, lo, hi, NULL), sys); /* keep a slice 1 long */
    assert_ok(gran_step(sys, 10), sys);
    unsigned char *bytes = checkpoint_bytes(sys, size);
    gran_destroy(sys);
    return bytes;
}

static uint64_t fnv1a(const unsigned char *bytes, size_t n) {
    uint64_t h = 1469598103934665603ULL;
    for (size_t k = 0; k < n; ++k) h = (h ^ bytes[k]) * 1099511628211ULL;
    return h;
}

/* After an edit of the payload: the size field and the checksum made right again, so
 * that only the validation of the state itself can refuse it. */
static void reseal(unsigned char *bytes, size_t size) {
    const uint64_t length = size - PAYLOAD_AT - 8;
    memcpy(bytes + LENGTH_AT, &length, 8);
    const uint64_t sum = fnv1a(bytes + PAYLOAD_AT, (size_t)length);
    memcpy(bytes + size - 8, &sum, 8);
}

static void test_not_a_checkpoint(void **state) {
    (void)state;
    unsigned char noise[1000];
    rng_state = 5;
    for (size_t k = 0; k < sizeof noise; ++k) noise[k] = (unsigned char)(256 * uniform());
    const char *text = "pair_style gran/hooke/history 2000 50 0.5 1\n";
    assert_refused(noise, sizeof noise, GRAN_ERR_FORMAT, "not a libgran checkpoint");
    assert_refused(text, strlen(text), GRAN_ERR_FORMAT, "not a libgran checkpoint");
    assert_refused(NULL, 0, GRAN_ERR_FORMAT, "not a libgran checkpoint");

    scratch dir = make_scratch();
    char path[128];
    scratch_path(&dir, "empty", path, sizeof path);
    write_whole(path, "", 0);
    assert_file_refused(path, GRAN_ERR_FORMAT, "not a libgran checkpoint");
    scratch_path(&dir, "noise", path, sizeof path);
    write_whole(path, noise, sizeof noise);
    assert_file_refused(path, GRAN_ERR_FORMAT, "not a libgran checkpoint");
    scratch_path(&dir, "text", path, sizeof path);
    write_whole(path, text, strlen(text));
    assert_file_refused(path, GRAN_ERR_FORMAT, "not a libgran checkpoint");
    scratch_path(&dir, "missing", path, sizeof path);
    assert_file_refused(path, GRAN_ERR_IO, path);
    assert_file_refused(dir.dir, GRAN_ERR_IO, dir.dir); /* a directory is no file to read */
    remove_scratch(&dir);
}

/* Every shorter prefix is refused: before the magic is complete as "not a checkpoint",
 * after the header as truncated. Longer inputs are refused as having bytes appended. */
static void test_truncated_and_appended(void **state) {
    (void)state;
    size_t size;
    unsigned char *bytes = small_checkpoint(&size);
    const size_t stride = test_quick() ? 7 : 1;
    for (size_t length = 0; length < 8; ++length)
        assert_refused(bytes, length, GRAN_ERR_FORMAT, "not a libgran checkpoint");
    for (size_t length = PAYLOAD_AT; length < size; length += length < 64 ? 1 : stride)
        assert_refused(bytes, length, GRAN_ERR_FORMAT, "truncated");
    unsigned char *longer = malloc(size + 3);
    memcpy(longer, bytes, size);
    memset(longer + size, 0, 3);
    for (size_t extra = 1; extra <= 3; ++extra)
        assert_refused(longer, size + extra, GRAN_ERR_FORMAT, "appended");
    printf("  %zu-byte checkpoint refused at every length\n", size);
    free(longer);
    free(bytes);
}

/* Cut inside the header, after a complete "GRANSAVE": the file does start with the
 * magic, so the message must say truncated, not that it does not. */
static void test_truncated_header(void **state) {
    (void)state;
    size_t size;
    unsigned char *bytes = small_checkpoint(&size);
    for (size_t length = 8; length < PAYLOAD_AT; ++length)
        assert_refused(bytes, length, GRAN_ERR_FORMAT, "truncated");
    free(bytes);
}

/* One flipped bit anywhere is refused, and the message says where it fell. */
static void test_flipped_bits(void **state) {
    (void)state;
    size_t size;
    unsigned char *bytes = small_checkpoint(&size);
    const size_t stride = test_quick() ? 61 : 1;
    for (size_t at = 0; at < size; at += stride) {
        const unsigned char mask = (unsigned char)(1u << (at % 8));
        const char *needle = at < ORDER_AT     ? "not a libgran checkpoint"
                             : at < VERSION_AT ? "header is corrupt"
                             : at < LENGTH_AT  ? "format version"
                             : at < PAYLOAD_AT ? "bytes appended"
                                               : "checksum";
        bytes[at] ^= mask;
        assert_refused(bytes, size, GRAN_ERR_FORMAT, needle);
        bytes[at] ^= mask;
    }
    free(bytes);
}

static void test_other_version_and_byte_order(void **state) {
    (void)state;
    size_t size;
    unsigned char *bytes = small_checkpoint(&size);
    const uint32_t version = 2, swapped = 0x04030201, original_version = 1;
    memcpy(bytes + VERSION_AT, &version, 4); /* checked before the checksum */
    assert_refused(bytes, size, GRAN_ERR_FORMAT, "format version 2");
    memcpy(bytes + VERSION_AT, &original_version, 4);
    memcpy(bytes + ORDER_AT, &swapped, 4);
    assert_refused(bytes, size, GRAN_ERR_FORMAT, "other byte order");
    free(bytes);
}

/* Where a byte pattern occurs in a buffer, which must be exactly once. */
static size_t find_once(const unsigned char *bytes, size_t size, const void *pattern, size_t n) {
    size_t found = size, count = 0;
    for (size_t at = 0; at + n <= size; ++at)
        if (memcmp(bytes + at, pattern, n) == 0) {
            found = at;
            ++count;
        }
    if (count != 1) fail_msg("pattern found %zu times", count);
    return found;
}

/* A checkpoint with a valid checksum over an impossible state: found by its layout in
 * src/checkpoint.cpp. Eight particles never stepped, so that storage is in id order:
 * the ids are stored as uint64 8 then int64 0..7, the id map as uint64 8 then uint32
 * 0..7, and the positions as uint64 24 then the 24 doubles given. */
enum { NC = 8 };

static unsigned char *crafted_base(size_t *size, double x[3 * NC]) {
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10};
    const int open[3] = {0, 0, 0};
    double r[NC], rho[NC];
    for (int i = 0; i < NC; ++i) {
        x[3 * i] = 1.0 + i;
        x[3 * i + 1] = 2.0 + 0.5 * i;
        x[3 * i + 2] = 3.0;
        r[i] = 0.4;
        rho[i] = 1.0;
    }
    gran_system *sys = make_system(lo, hi, open, 1e-4, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 1);
    assert_ok(gran_add_particles(sys, NC, x, NULL, NULL, r, rho, NULL), sys);
    unsigned char *bytes = checkpoint_bytes(sys, size);
    gran_destroy(sys);
    return bytes;
}

static void test_corrupt_counts_and_ids(void **state) {
    (void)state;
    size_t size;
    double x[3 * NC];
    unsigned char *bytes = crafted_base(&size, x);
    unsigned char ids[8 + 8 * NC], map[8 + 4 * NC], positions[8 + sizeof x];
    const uint64_t count = NC, vector_count = 3 * NC;
    memcpy(ids, &count, 8);
    memcpy(map, &count, 8);
    memcpy(positions, &vector_count, 8);
    for (int i = 0; i < NC; ++i) {
        const int64_t id = i;
        const uint32_t slot = (uint32_t)i;
        memcpy(ids + 8 + 8 * i, &id, 8);
        memcpy(map + 8 + 4 * i, &slot, 4);
    }
    memcpy(positions + 8, x, sizeof x);
    const size_t ids_at = find_once(bytes, size, ids, sizeof ids);
    const size_t map_at = find_once(bytes, size, map, sizeof map);
    const size_t x_at = find_once(bytes, size, positions, sizeof positions);
    unsigned char *copy = malloc(size);

    /* the id map sends id 1 to particle 0 */
    memcpy(copy, bytes, size);
    memset(copy + map_at + 8 + 4, 0, 4);
    reseal(copy, size);
    assert_refused(copy, size, GRAN_ERR_FORMAT, "corrupt");
    assert_refused(copy, size, GRAN_ERR_FORMAT, "id map");

    /* two particles with id 1 */
    memcpy(copy, bytes, size);
    const int64_t one = 1;
    memcpy(copy + ids_at + 8, &one, 8);
    reseal(copy, size);
    assert_refused(copy, size, GRAN_ERR_FORMAT, "id map");

    /* an id beyond the map */
    memcpy(copy, bytes, size);
    const int64_t far = 1000;
    memcpy(copy + ids_at + 8 + 8 * 3, &far, 8);
    reseal(copy, size);
    assert_refused(copy, size, GRAN_ERR_FORMAT, "id map");

    /* one position fewer (its 24 bytes cut out): the vectors no longer fit the count */
    const uint64_t fewer = 3 * NC - 3;
    const size_t cut_at = x_at + 8 + 3 * (NC - 1) * sizeof(double);
    memcpy(copy, bytes, cut_at);
    memcpy(copy + x_at, &fewer, 8);
    memcpy(copy + cut_at, bytes + cut_at + 24, size - cut_at - 24);
    reseal(copy, size - 24);
    assert_refused(copy, size - 24, GRAN_ERR_FORMAT, "corrupt");

    /* a count larger than the whole checkpoint */
    memcpy(copy, bytes, size);
    const uint64_t huge = (uint64_t)1 << 60;
    memcpy(copy + ids_at, &huge, 8);
    reseal(copy, size);
    assert_refused(copy, size, GRAN_ERR_FORMAT, "corrupt");

    /* the wall count (the uint64 just before the id map) without walls */
    memcpy(copy, bytes, size);
    const uint64_t walls = 2;
    memcpy(copy + map_at - 8, &walls, 8);
    reseal(copy, size);
    assert_refused(copy, size, GRAN_ERR_FORMAT, "corrupt");
    free(copy);
    free(bytes);
}

/* The model is the first field after the box (3 x (lo, hi, periodic flag) and the
 * box flag: 52 bytes). A system of gran/hooke keeps no shear history in its neighbor
 * list; relabelled gran/hooke/history after a step, its list lacks the history the
 * law needs. The load must refuse it as corrupt; if it does not, stepping it must at
 * least not crash (tried in a child process, so that a crash fails only this test). */
enum { MODEL_AT = PAYLOAD_AT + 3 * (8 + 8 + 1) + 1 };

static void test_corrupt_model_without_history(void **state) {
    (void)state;
    gran_system *sys = make_pipe(GRAN_HOOKE);
    assert_ok(gran_step(sys, 200), sys);
    assert_true(gran_contact_count(sys) > 0);
    size_t size;
    unsigned char *bytes = checkpoint_bytes(sys, &size);
    gran_destroy(sys);
    int32_t model;
    memcpy(&model, bytes + MODEL_AT, 4);
    assert_int_equal(model, GRAN_HOOKE); /* the layout is as described */
    model = GRAN_HOOKE_HISTORY;
    memcpy(bytes + MODEL_AT, &model, 4);
    reseal(bytes, size);
    scratch dir = make_scratch();
    char path[128];
    scratch_path(&dir, "relabelled.gran", path, sizeof path);
    write_whole(path, bytes, size);
    const int status = continue_elsewhere(path, 10, "-");
    remove_scratch(&dir);
    if (WIFSIGNALED(status))
        fail_msg("the relabelled checkpoint was accepted, and stepping it crashed (signal %d)",
                 WTERMSIG(status));
    assert_refused(bytes, size, GRAN_ERR_FORMAT, "corrupt");
    free(bytes);
}

static void test_null_arguments(void **state) {
    (void)state;
    gran_system *sys = make_lattice(8), *out = sys;
    snapshot before = take_snapshot(sys);
    unsigned char buffer[16];
    size_t size = 0;
    assert_int_equal(gran_save(NULL, "x.gran"), GRAN_ERR_INVALID);
    assert_status_msg(gran_save(sys, NULL), GRAN_ERR_INVALID, sys, "path");
    assert_int_equal(gran_save_buffer(NULL, NULL, 0, &size), GRAN_ERR_INVALID);
    assert_status_msg(gran_save_buffer(sys, NULL, 0, NULL), GRAN_ERR_INVALID, sys, "size");
    assert_status_msg(gran_save_buffer(sys, NULL, 16, &size), GRAN_ERR_INVALID, sys, "buffer");
    assert_int_equal(gran_load(NULL, &out), GRAN_ERR_INVALID);
    assert_null(out);
    assert_int_equal(gran_load("x.gran", NULL), GRAN_ERR_INVALID);
    out = sys;
    assert_int_equal(gran_load_buffer(NULL, 16, &out), GRAN_ERR_INVALID);
    assert_null(out);
    assert_int_equal(gran_load_buffer(buffer, sizeof buffer, NULL), GRAN_ERR_INVALID);
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    gran_destroy(sys);
}

/* ---- 5. buffer sizes and the callback --------------------------------------------------- */

static void test_buffer_size_query(void **state) {
    (void)state;
    gran_system *sys = make_lattice(27);
    snapshot before = take_snapshot(sys);
    size_t size = 0, again = 0;
    assert_ok(gran_save_buffer(sys, NULL, 0, &size), sys);
    assert_true(size > 27 * 100); /* at least the per-particle arrays */
    unsigned char *buffer = malloc(size + 1);
    memset(buffer, 0xAB, size + 1);
    assert_status_msg(gran_save_buffer(sys, buffer, size - 1, &again), GRAN_ERR_RANGE, sys,
                      "capacity");
    assert_int_equal(again, size);
    for (size_t k = 0; k <= size; ++k) assert_int_equal(buffer[k], 0xAB); /* nothing written */
    again = 0;
    assert_ok(gran_save_buffer(sys, buffer, size + 1, &again), sys); /* room to spare is fine */
    assert_int_equal(again, size);
    assert_int_equal(buffer[size], 0xAB);
    assert_memory_equal(buffer, "GRANSAVE", 8);
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    free(buffer);
    gran_destroy(sys);
}

typedef struct {
    const char *path;
    int calls, named; /* named: the message mentions the callback */
    gran_status file, buffer, query;
} callback_record;

static int try_saving(gran_system *sys, void *user) {
    callback_record *r = user;
    unsigned char buffer[8];
    size_t size;
    ++r->calls;
    r->file = gran_save(sys, r->path);
    r->named = strstr(gran_last_error(sys), "callback") != NULL;
    r->buffer = gran_save_buffer(sys, buffer, sizeof buffer, &size);
    r->query = gran_save_buffer(sys, NULL, 0, &size);
    return 0;
}

/* In the middle of a step there is no consistent state to save. */
static void test_no_save_from_callback(void **state) {
    (void)state;
    gran_system *sys = make_lattice(27);
    scratch dir = make_scratch();
    char path[128], names[256];
    scratch_path(&dir, "state.gran", path, sizeof path);
    callback_record r = {path, 0, 0, GRAN_OK, GRAN_OK, GRAN_OK};
    assert_ok(gran_set_post_force_callback(sys, try_saving, &r), sys);
    assert_ok(gran_step(sys, 2), sys);
    assert_int_equal(r.calls, 3); /* the setup evaluation and two steps */
    assert_int_equal(r.file, GRAN_ERR_STATE);
    assert_true(r.named);
    assert_int_equal(r.buffer, GRAN_ERR_STATE);
    assert_int_equal(r.query, GRAN_ERR_STATE);
    assert_int_equal(list_dir(dir.dir, names, sizeof names), 0);
    gran_destroy(sys);
    remove_scratch(&dir);
}

/* ---- 6. the callback is not saved -------------------------------------------------------- */

static int count_calls(gran_system *sys, void *user) {
    (void)sys;
    ++*(int *)user;
    return 0;
}

/* The header says so: a function pointer means nothing in another process, so a loaded
 * system has no callback until one is installed again. */
static void test_callback_not_saved(void **state) {
    (void)state;
    gran_system *sys = make_lattice(27);
    int calls = 0;
    assert_ok(gran_set_post_force_callback(sys, count_calls, &calls), sys);
    assert_ok(gran_step(sys, 3), sys);
    assert_int_equal(calls, 4); /* the setup evaluation and three steps */
    size_t size;
    unsigned char *bytes = checkpoint_bytes(sys, &size);
    gran_system *loaded = NULL;
    assert_ok(gran_load_buffer(bytes, size, &loaded), loaded);
    free(bytes);
    assert_ok(gran_step(loaded, 5), loaded);
    assert_int_equal(calls, 4);
    assert_ok(gran_set_post_force_callback(loaded, count_calls, &calls), loaded);
    assert_ok(gran_step(loaded, 2), loaded);
    assert_int_equal(calls, 7);
    gran_destroy(sys);
    gran_destroy(loaded);
}

static bar_case bars[] = {
    {"pipe gran/hooke", PIPE, GRAN_HOOKE},
    {"pipe gran/hooke/history", PIPE, GRAN_HOOKE_HISTORY},
    {"pipe gran/hertz/history", PIPE, GRAN_HERTZ_HISTORY},
    {"pipe gran/hertzian", PIPE, GRAN_HERTZIAN},
    {"chute gran/hooke", CHUTE, GRAN_HOOKE},
    {"chute gran/hooke/history", CHUTE, GRAN_HOOKE_HISTORY},
    {"chute gran/hertz/history", CHUTE, GRAN_HERTZ_HISTORY},
    {"chute gran/hertzian", CHUTE, GRAN_HERTZIAN},
};

static change_case changes[] = {
    {"save after gran_set_velocities", halve_velocities},
    {"save after gran_remove_particles", remove_touching},
    {"save after gran_remove_particles, untracked", remove_touching_untracked},
    {"save after gran_insert_random", insert_more},
    {"save after gran_set_contact_history", set_pair_history},
    {"save after gran_set_wall_contact_history", set_wall_history},
    {"save after gran_add_wall_plane", add_ceiling},
    {"save after gran_track_contacts off", stop_tracking},
    {"save after gran_set_pair_style", change_law},
    {"save after gran_set_frozen, clear_external", freeze_and_clear},
    {"save after gran_set_external", set_drag},
};

int main(int argc, char **argv) {
    if (argc == 5 && strcmp(argv[1], "--continue") == 0)
        return continue_from(argv[2], atoll(argv[3]), argv[4]);
    find_self(argv[0]);
    const struct CMUnitTest fixed[] = {
        cmocka_unit_test(test_atomic_save_under_sigkill),
        cmocka_unit_test(test_failed_save_leaves_nothing),
        cmocka_unit_test(test_not_a_checkpoint),
        cmocka_unit_test(test_truncated_and_appended),
        cmocka_unit_test(test_truncated_header),
        cmocka_unit_test(test_flipped_bits),
        cmocka_unit_test(test_other_version_and_byte_order),
        cmocka_unit_test(test_corrupt_counts_and_ids),
        cmocka_unit_test(test_corrupt_model_without_history),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_buffer_size_query),
        cmocka_unit_test(test_no_save_from_callback),
        cmocka_unit_test(test_callback_not_saved),
    };
    enum {
        NFIXED = sizeof fixed / sizeof fixed[0],
        NCHANGES = sizeof changes / sizeof changes[0],
        NBARS = sizeof bars / sizeof bars[0]
    };
    struct CMUnitTest tests[NFIXED + NCHANGES + NBARS];
    memcpy(tests, fixed, sizeof fixed);
    size_t count = NFIXED;
    for (size_t k = 0; k < NCHANGES; ++k) {
        struct CMUnitTest t = {changes[k].name, test_save_after_state_change, NULL, NULL,
                               &changes[k]};
        tests[count++] = t;
    }
    for (size_t k = 0; k < NBARS; ++k) {
        struct CMUnitTest t = {bars[k].name, test_restart_is_bitwise, NULL, NULL, &bars[k]};
        tests[count++] = t;
    }
    return _cmocka_run_group_tests("checkpoint", tests, count, NULL, NULL);
}
