/* Scaling benchmark: how the cost per particle-step and the memory per particle grow
 * with N, on a settled bed at rest (gran/hooke/history kn = 2e5, gamma_n = 50, xmu = 0.5,
 * dampflag 0, dt = 1e-4, skin 0.1, gravity (0, 0, -1)).
 *
 * A tile of 8000 monodisperse spheres (d = 1), periodic in x and y (20 x 20) over a frozen
 * rough base, is settled once and cached in build/bench/bed-tile.state. Each case then
 * repeats the tile 1x1, 4x2, 8x8 and 16x8 times in x and y (8000 to 1,024,000 particles),
 * warms up 100 steps and times 500 steps (200 above 64,000 particles) in blocks of 100.
 * The bed stays at rest, so the neighbor list is built once, in the setup: the timed steps
 * are force evaluation and integration only. Memory is also measured over the steps on to
 * step 1000, whose scheduled reordering puts storage in cell order and carries every
 * contact's history with it, and over one more step after a setup (which reorders too, and
 * copies forces to put back should the step be refused). Then the bed is stirred: each free
 * particle is given a random velocity of up to 20 d/t per axis, so that its list is rebuilt
 * every 15 to 20 steps, and memory is measured over the 199 steps after the setup that follows.
 * Each case runs in a child process of its
 * own, so that its memory figures do not depend on the cases before it; the cases run in
 * turn twice over, and each keeps its faster round. On one thread, all of them run on one
 * core, the one that ran a fixed loop fastest at the start (on Linux; see common.h).
 * Targets, printed next to the figures and not enforced: the fastest-block cost varies by
 * at most 1.3x across N, and the peak memory stays at most 300 bytes per particle at 1M.
 *
 * GRAN_SCALING_MAX=N runs only the cases of at most N particles (e.g. 64000 for a quick
 * run). GRAN_BENCH_THREADS=T sets the threads inside each system, where the library
 * supports it. */
#define _GNU_SOURCE /* sched_setaffinity() (see common.h) */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "common.h"

enum {
    TILE_NX = 20, TILE_NY = 20, LAYERS = 19, /* 20 x 20 x (19 + base) = 8000 per tile */
    SETTLE_CHUNK = 2000, SETTLE_MAX = 40000, WARMUP_STEPS = 100, BLOCK_STEPS = 100,
    SCHEDULED_REORDERING = 1000, /* the step the library reorders storage at (every 1000th) */
    STIRRED_STEPS = 199 /* measured, after the step that sets up once the bed is stirred */
};
static const char *CACHE = "build/bench/bed-tile.state";
/* z is open: the library's grid follows the particles along it, so its extent costs nothing */
static const double ZLO = -2.0, ZHI = 30.0;
/* settled: kinetic energy per particle this small against m g d = 0.52 */
static const double SETTLED_KE = 1e-6;

typedef struct {
    size_t n;
    double length[2]; /* the tile's periodic box in x and y, from lo = 0 */
    double *x, *v, *omega;
    unsigned char *frozen;
} tile;

typedef struct {
    int tiles_x, tiles_y, timed_steps;
} scale;

static const scale CASES[] = {{1, 1, 500}, {4, 2, 500}, {8, 8, 200}, {16, 8, 200}};
enum { NCASES = sizeof CASES / sizeof CASES[0] };

/* What a measurement sends back from its child process. */
typedef struct {
    size_t n;
    double contacts, neighbors, ke; /* per particle, after the timed steps */
    double ns_total, ns_best;       /* per particle-step: all timed steps, fastest block */
    /* per particle, above the RSS before gran_create; after: the RSS once the step after a
       setup has returned */
    double bytes_timed, bytes_setup, bytes_scheduled, bytes_reorder, bytes_after, bytes_insert;
    /* stirred: over the stirred steps, and its RSS after them; builds: the stirred steps' */
    double bytes_stirred, bytes_after_stirred, builds_stirred;
    double baseline, peak_timed, peak_setup, peak_scheduled, peak_reorder, peak_insert, peak_stirred; /* bytes */
} result;

static void *allocate_or_die(size_t bytes) {
    void *p = malloc(bytes ? bytes : 1);
    if (!p) {
        fprintf(stderr, "out of memory (%zu bytes)\n", bytes);
        exit(1);
    }
    return p;
}

static void tile_allocate(tile *t, size_t n) {
    t->n = n;
    t->x = allocate_or_die(3 * n * sizeof(double));
    t->v = allocate_or_die(3 * n * sizeof(double));
    t->omega = allocate_or_die(3 * n * sizeof(double));
    t->frozen = allocate_or_die(n);
}

static void tile_release(tile *t) {
    free(t->x); free(t->v); free(t->omega); free(t->frozen);
}

/* An empty system of tiles_x x tiles_y tiles of a periodic cell of the given size. */
static gran_system *make_bed(const double length[2], int tiles_x, int tiles_y, double dt,
                             double gamma_n) {
    gran_system *sys = NULL;
    const int periodic[3] = {1, 1, 0};
    const double lo[3] = {0.0, 0.0, ZLO}, hi[3] = {tiles_x * length[0], tiles_y * length[1], ZHI};
    const double g[3] = {0.0, 0.0, -1.0};
    check(gran_create(&sys), NULL, "gran_create");
    check(gran_set_box(sys, lo, hi, periodic), sys, "gran_set_box");
    check(gran_set_timestep(sys, dt), sys, "gran_set_timestep");
    check(gran_set_skin(sys, 0.1), sys, "gran_set_skin");
    check(gran_set_gravity(sys, g), sys, "gran_set_gravity");
    check(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 2e5, gamma_n, 0.5, 0), sys, "pair style");
#ifdef GRAN_HAVE_THREADS
    const char *threads = getenv("GRAN_BENCH_THREADS");
    if (threads) check(gran_set_threads(sys, atoi(threads)), sys, "gran_set_threads");
#endif
    return sys;
}

/* The benchmark's own buffers for adding one tile: allocated and written before the
 * baseline RSS is read, so that only the library's memory counts as the system's. */
typedef struct {
    double *x, *radius, *density;
    int64_t *ids;
} scratch;

static scratch scratch_allocate(size_t n) {
    scratch s;
    s.x = allocate_or_die(3 * n * sizeof(double));
    s.radius = allocate_or_die(n * sizeof(double));
    s.density = allocate_or_die(n * sizeof(double));
    s.ids = allocate_or_die(n * sizeof(int64_t));
    memset(s.x, 0, 3 * n * sizeof(double));
    memset(s.ids, 0, n * sizeof(int64_t));
    for (size_t i = 0; i < n; ++i) {
        s.radius[i] = 0.5;
        s.density[i] = 1.0;
    }
    return s;
}

static void scratch_release(scratch *s) {
    free(s->x); free(s->radius); free(s->density); free(s->ids);
}

/* Add the tile tiles_x x tiles_y times, one copy at a time, shifted by whole tiles. */
static void add_tiles(gran_system *sys, const tile *t, int tiles_x, int tiles_y, scratch *s) {
    for (int ty = 0; ty < tiles_y; ++ty)
        for (int tx = 0; tx < tiles_x; ++tx) {
            const double shift[3] = {tx * t->length[0], ty * t->length[1], 0.0};
            for (size_t i = 0; i < 3 * t->n; ++i) s->x[i] = t->x[i] + shift[i % 3];
            check(gran_add_particles(sys, t->n, s->x, t->v, t->omega, s->radius, s->density,
                                     s->ids),
                  sys, "gran_add_particles");
            for (size_t i = 0; i < t->n; ++i)
                if (t->frozen[i]) check(gran_set_frozen(sys, s->ids[i], 1), sys, "gran_set_frozen");
        }
}

/* A rough frozen base (a square lattice with random heights) under square layers of
 * free spheres with small random velocities, as in bench/chute.c. */
static tile initial_lattice(void) {
    tile t;
    tile_allocate(&t, (size_t)TILE_NX * TILE_NY * (LAYERS + 1));
    t.length[0] = TILE_NX;
    t.length[1] = TILE_NY;
    memset(t.v, 0, 3 * t.n * sizeof(double));
    memset(t.omega, 0, 3 * t.n * sizeof(double));
    size_t i = 0;
    for (int k = 0; k <= LAYERS; ++k) {
        /* each layer shifted at random, so that it falls into the hollows of the one below */
        const double shift[2] = {uniform(), uniform()};
        for (int j = 0; j < TILE_NY; ++j)
            for (int l = 0; l < TILE_NX; ++l, ++i) {
                t.x[3 * i] = l + 0.5 + (k ? shift[0] : 0.0);
                t.x[3 * i + 1] = j + 0.5 + (k ? shift[1] : 0.0);
                t.x[3 * i + 2] = k == 0 ? 0.4 * uniform() : 0.4 + k * 1.0;
                t.frozen[i] = k == 0;
                for (int d = 0; d < 3 && k > 0; ++d) t.v[3 * i + d] = 0.5 * (uniform() - 0.5);
            }
    }
    return t;
}

/* The state of a one-tile system, positions wrapped into the tile. */
static tile capture(const gran_system *sys, const double length[2]) {
    tile t;
    tile_allocate(&t, gran_count(sys));
    t.length[0] = length[0];
    t.length[1] = length[1];
    check(gran_get_positions(sys, t.x, t.n), sys, "positions");
    check(gran_get_velocities(sys, t.v, t.n), sys, "velocities");
    check(gran_get_omegas(sys, t.omega, t.n), sys, "omegas");
    for (size_t i = 0; i < t.n; ++i) {
        int frozen;
        check(gran_get_frozen(sys, (int64_t)i, &frozen), sys, "frozen");
        t.frozen[i] = (unsigned char)frozen;
    }
    return t;
}

/* chute.c's cache format, with the tile's box size after the count. */
static int load(tile *t) {
    FILE *f = fopen(CACHE, "rb");
    uint64_t n;
    if (!f) return 0;
    int ok = fread(&n, sizeof n, 1, f) == 1 && n > 0 && n < 100000000;
    if (ok) {
        tile_allocate(t, (size_t)n);
        ok = fread(t->length, sizeof(double), 2, f) == 2 && isfinite(t->length[0]) &&
             isfinite(t->length[1]) && t->length[0] > 0.0 && t->length[1] > 0.0 &&
             fread(t->x, sizeof(double), 3 * n, f) == 3 * n &&
             fread(t->v, sizeof(double), 3 * n, f) == 3 * n &&
             fread(t->omega, sizeof(double), 3 * n, f) == 3 * n &&
             fread(t->frozen, 1, n, f) == n;
        if (!ok) tile_release(t);
    }
    fclose(f);
    return ok;
}

static void save(const tile *t) {
    FILE *f = fopen(CACHE, "wb");
    uint64_t n = t->n;
    if (!f) {
        perror(CACHE);
        return;
    }
    fwrite(&n, sizeof n, 1, f);
    fwrite(t->length, sizeof(double), 2, f);
    fwrite(t->x, sizeof(double), 3 * n, f);
    fwrite(t->v, sizeof(double), 3 * n, f);
    fwrite(t->omega, sizeof(double), 3 * n, f);
    fwrite(t->frozen, 1, n, f);
    fclose(f);
}

/* Settle the layers onto the base with heavy damping and a coarse step (only the packing
 * matters), until the bed is at rest, and cache it. */
static void build_tile(const void *unused, void *no_result) {
    (void)unused;
    (void)no_result;
    tile lattice = initial_lattice();
    gran_system *sys = make_bed(lattice.length, 1, 1, 2.5e-4, 500.0);
    scratch s = scratch_allocate(lattice.n);
    add_tiles(sys, &lattice, 1, 1, &s);
    scratch_release(&s);
    printf("building the settled tile once (cached in %s)\n", CACHE);
    double ke = INFINITY;
    while (ke > SETTLED_KE) {
        if (gran_current_step(sys) >= SETTLE_MAX) {
            fprintf(stderr, "the tile did not settle in %d steps\n", SETTLE_MAX);
            exit(1);
        }
        double ket, ker;
        check(gran_step(sys, SETTLE_CHUNK), sys, "settling");
        check(gran_get_energy(sys, &ket, &ker), sys, "energy");
        ke = (ket + ker) / (double)lattice.n;
        printf("  step %6lld  KE/particle %9.3g  contacts/particle %.2f\n",
               (long long)gran_current_step(sys), ke,
               (double)gran_contact_count(sys) / (double)lattice.n);
    }
    tile settled = capture(sys, lattice.length);
    gran_destroy(sys);
    tile_release(&lattice);
    save(&settled);
    tile_release(&settled);
}

typedef struct {
    const tile *t;
    scale c;
} job;

/* Add INSERTED spheres above the bed (on an 8 x 8 grid over the first tile), as a pour adds
 * them, and take the step that sets up after it. */
enum { INSERTED = 64 };
static void insert_above(gran_system *sys, const tile *t) {
    double x[3 * INSERTED], r[INSERTED], rho[INSERTED];
    for (int k = 0; k < INSERTED; ++k) {
        x[3 * k] = (k % 8 + 0.5) * t->length[0] / 8;
        x[3 * k + 1] = (k / 8 + 0.5) * t->length[1] / 8;
        x[3 * k + 2] = ZHI - 2.0;
        r[k] = 0.5;
        rho[k] = 1.0;
    }
    check(gran_add_particles(sys, INSERTED, x, NULL, NULL, r, rho, NULL), sys, "gran_add_particles");
    check(gran_step(sys, 1), sys, "the step after an insertion");
}

/* Give each free particle of the bed (ids in the order add_tiles() added them) a random
 * velocity of up to vmax per axis, and take the step that sets up after it. */
static void stir(gran_system *sys, const tile *t, double vmax) {
    const size_t n = gran_count(sys);
    double *v = allocate_or_die(3 * n * sizeof(double));
    for (size_t i = 0; i < n; ++i)
        for (int d = 0; d < 3; ++d) v[3 * i + d] = t->frozen[i % t->n] ? 0.0 : vmax * (2.0 * uniform() - 1.0);
    check(gran_set_velocities(sys, v, n), sys, "gran_set_velocities");
    free(v);
    check(gran_step(sys, 1), sys, "the step after stirring");
}

/* One case, in its own process: the RSS before gran_create; the process's high-water
 * mark through the warm-up (the setup: adding particles, the first neighbor build); the
 * high-water mark over the timed steps; over the steps on to step 1000, whose scheduled
 * reordering puts storage in cell order with all contacts' history to carry, which the
 * timed steps do not reach; and over one step after a setup (the first step after any
 * change of state reorders too, and copies forces); then the RSS once that step has
 * returned; over the stirred steps, which rebuild, and the RSS after them; over an
 * insertion and the step after it (the arrays grow, and the bed's history goes with the
 * reordering). glibc keeps
 * small freed blocks resident (the library hands the pages of its
 * large ones back), so the timed figure falls below the setup's only where the setup's
 * transient blocks were large. */
static void measure(const void *arg, void *out) {
    const job *jb = arg;
    result *r = out;
    scratch s = scratch_allocate(jb->t->n);
    r->baseline = proc_status_bytes("VmRSS:");
    gran_system *sys = make_bed(jb->t->length, jb->c.tiles_x, jb->c.tiles_y, 1e-4, 50.0);
    add_tiles(sys, jb->t, jb->c.tiles_x, jb->c.tiles_y, &s);
    r->n = gran_count(sys);
    check(gran_step(sys, WARMUP_STEPS), sys, "warm-up"); /* contact history forms again */
    r->peak_setup = proc_status_bytes("VmHWM:");
    reset_peak_rss();

    /* the total, and the fastest block, the figure least disturbed by other load on a
       shared machine */
    double elapsed = 0.0, best = INFINITY;
    for (int block = 0; block < jb->c.timed_steps / BLOCK_STEPS; ++block) {
        const double t0 = now();
        check(gran_step(sys, BLOCK_STEPS), sys, "timed run");
        const double dt = now() - t0;
        elapsed += dt;
        if (dt < best) best = dt;
    }
    r->peak_timed = proc_status_bytes("VmHWM:");

    const double n = (double)r->n;
    r->contacts = (double)gran_contact_count(sys) / n;
    r->neighbors = (double)gran_neighbor_count(sys) / n;
    double ket, ker;
    check(gran_get_energy(sys, &ket, &ker), sys, "energy");
    r->ke = (ket + ker) / n;

    reset_peak_rss();
    check(gran_step(sys, SCHEDULED_REORDERING - gran_current_step(sys)), sys, "steps to 1000");
    r->peak_scheduled = proc_status_bytes("VmHWM:");

    reset_peak_rss();
    check(gran_set_skin(sys, 0.1), sys, "gran_set_skin"); /* unchanged, but a setup follows */
    check(gran_step(sys, 1), sys, "reordering step");
    r->peak_reorder = proc_status_bytes("VmHWM:");
    r->bytes_after = (proc_status_bytes("VmRSS:") - r->baseline) / n;

    stir(sys, jb->t, 20.0);
    reset_peak_rss();
    gran_profile before, stirred;
    check(gran_get_profile(sys, &before), sys, "gran_get_profile");
    check(gran_step(sys, STIRRED_STEPS), sys, "stirred steps");
    check(gran_get_profile(sys, &stirred), sys, "gran_get_profile");
    r->peak_stirred = proc_status_bytes("VmHWM:");
    r->builds_stirred = (double)(stirred.neighbor_builds - before.neighbor_builds);
    r->bytes_stirred = (r->peak_stirred - r->baseline) / n;
    r->bytes_after_stirred = (proc_status_bytes("VmRSS:") - r->baseline) / n;

    reset_peak_rss();
    insert_above(sys, jb->t);
    r->peak_insert = proc_status_bytes("VmHWM:");
    r->bytes_insert = (r->peak_insert - r->baseline) / n;
    r->ns_total = 1e9 * elapsed / (n * jb->c.timed_steps);
    r->ns_best = 1e9 * best / (n * BLOCK_STEPS);
    r->bytes_timed = (r->peak_timed - r->baseline) / n;
    r->bytes_setup = (r->peak_setup - r->baseline) / n;
    r->bytes_scheduled = (r->peak_scheduled - r->baseline) / n;
    r->bytes_reorder = (r->peak_reorder - r->baseline) / n;
    gran_destroy(sys);
    scratch_release(&s);
}

/* Run work in a child process, which sends back size bytes of result through a pipe.
 * Each system thus starts from a fresh heap and high-water mark: in one process, the
 * memory glibc keeps after a system is destroyed (freed blocks, a raised mmap threshold)
 * would be reused by the next and hide part of its footprint. Exits if the child fails. */
static void in_child(void (*work)(const void *, void *), const void *arg, void *result,
                     size_t size) {
    int fd[2];
    if (pipe(fd) != 0) {
        perror("pipe");
        exit(1);
    }
    fflush(stdout); /* or the child would print the parent's buffered output again */
    const pid_t pid = fork();
    if (pid < 0) {
        perror("fork");
        exit(1);
    }
    if (pid == 0) {
        close(fd[0]);
        work(arg, result);
        const int sent = write(fd[1], result, size) == (ssize_t)size;
        exit(sent ? 0 : 1);
    }
    close(fd[1]);
    size_t got = 0;
    while (got < size) {
        const ssize_t k = read(fd[0], (char *)result + got, size - got);
        if (k <= 0) break;
        got += (size_t)k;
    }
    close(fd[0]);
    int status;
    if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0 ||
        got != size)
        exit(1); /* the child has said why */
}

int main(void) {
    char cpu[128];
    cpu_model(cpu, sizeof cpu);
    printf("CPU: %s\n", cpu);
    const char *max_env = getenv("GRAN_SCALING_MAX");
    const double max_n = max_env ? atof(max_env) : INFINITY;
#ifdef GRAN_HAVE_THREADS
    if (getenv("GRAN_BENCH_THREADS")) printf("threads: %s\n", getenv("GRAN_BENCH_THREADS"));
#endif
    /* On one thread, every case runs on the fastest core: cores of a shared host can run
       at different speeds for minutes, and a ratio across N should not compare them. */
    const char *threads_env = getenv("GRAN_BENCH_THREADS");
    if (!threads_env || atoi(threads_env) <= 1) {
        const int core = print_core_speeds("before");
        if (pin_to_core(core)) printf("  every case runs on cpu%d\n", core);
    }

    tile t;
    if (!load(&t)) {
        const double t0 = now();
        in_child(build_tile, NULL, NULL, 0);
        printf("  built in %.1f s\n", now() - t0);
        if (!load(&t)) {
            fprintf(stderr, "cannot read back %s\n", CACHE);
            return 1;
        }
    }

    int runs = 0; /* the cases within GRAN_SCALING_MAX, the smallest first */
    while (runs < NCASES && (double)t.n * CASES[runs].tiles_x * CASES[runs].tiles_y <= max_n) ++runs;
    if (runs == 0) {
        fprintf(stderr, "GRAN_SCALING_MAX=%s leaves no case to run (the smallest has %zu particles)\n",
                max_env, t.n);
        return 1;
    }

    printf("settled bed, %zu-particle %g x %g tile, gran/hooke/history, dt 1e-4, "
           "warm-up %d steps, timed in blocks of %d\n",
           t.n, t.length[0], t.length[1], WARMUP_STEPS, BLOCK_STEPS);
    printf("ns/p-step: per particle-step over all timed steps, and over the fastest block\n"
           "bytes/p: RSS high-water mark less the RSS before gran_create, per particle: over the "
           "timed steps, from gran_create on (with setup),\n  over the steps on to step %d "
           "(to %d: its scheduled reordering), and over a step after a setup (setup step);\n"
           "  after: the RSS once that step has returned, less the RSS before gran_create;\n"
           "  stirred: over %d steps once free particles move at up to 20 d/t per axis (the setup's "
           "step excepted), with the builds they took;\n  held: the RSS after them, less the RSS before gran_create;\n"
           "  insert: then over an insertion of %d spheres above the bed and the step after it\n",
           SCHEDULED_REORDERING, SCHEDULED_REORDERING, STIRRED_STEPS, INSERTED);
    printf("%9s %5s %5s %9s %10s %7s %9s %7s %7s %10s %7s %10s %6s %7s %6s %6s %6s\n", "particles", "tiles", "steps", "KE/p",
           "contacts/p", "neigh/p", "ns/p-step", "fastest", "bytes/p", "with setup", "to 1000", "setup step",
           "after", "stirred", "builds", "held", "insert");
    /* The cases run in turn, twice over, and each keeps its faster round: load on a shared
       machine comes and goes over minutes, and would otherwise weigh on whichever size
       happened to run then. */
    enum { ROUNDS = 2 };
    result r[NCASES];
    for (int round = 0; round < ROUNDS; ++round)
        for (int k = 0; k < runs; ++k) {
            const job jb = {&t, CASES[k]};
            result measured;
            in_child(measure, &jb, &measured, sizeof measured);
            printf("%9zu %2dx%-2d %5d %9.2g %10.3f %7.3f %9.1f %7.1f %7.0f %10.0f %7.0f %10.0f %6.0f %7.0f %6.0f %6.0f %6.0f\n",
                   measured.n, CASES[k].tiles_x, CASES[k].tiles_y, CASES[k].timed_steps, measured.ke,
                   measured.contacts, measured.neighbors, measured.ns_total, measured.ns_best,
                   measured.bytes_timed, measured.bytes_setup, measured.bytes_scheduled, measured.bytes_reorder,
                   measured.bytes_after, measured.bytes_stirred, measured.builds_stirred, measured.bytes_after_stirred,
                   measured.bytes_insert);
            if (round == 0 || measured.ns_best < r[k].ns_best) r[k] = measured;
        }
    tile_release(&t);

    double slowest = 0.0, fastest = INFINITY;
    for (int k = 0; k < runs; ++k) {
        slowest = fmax(slowest, r[k].ns_best);
        fastest = fmin(fastest, r[k].ns_best);
    }
    printf("slowest / fastest ns per particle-step (fastest blocks, the faster round of each): %.2f  (target <= 1.3)\n",
           slowest / fastest);
    const result *largest = &r[runs - 1];
    printf("bytes per particle at %zu particles: %.0f over the timed steps, %.0f with setup, %.0f at the "
           "reordering of step %d, %.0f at a step after a setup, %.0f after it, %.0f stirred and %.0f after, "
           "%.0f at an insertion then "
           "(target <= 300 at 1M; RSS %.1f MiB before the system, peak %.1f MiB)\n",
           largest->n, largest->bytes_timed, largest->bytes_setup, largest->bytes_scheduled, SCHEDULED_REORDERING,
           largest->bytes_reorder, largest->bytes_after, largest->bytes_stirred, largest->bytes_after_stirred,
           largest->bytes_insert,
           largest->baseline / 1048576.0,
           fmax(fmax(fmax(fmax(fmax(largest->peak_timed, largest->peak_setup), largest->peak_scheduled),
                          largest->peak_reorder), largest->peak_insert), largest->peak_stirred) / 1048576.0);
    return 0;
}
