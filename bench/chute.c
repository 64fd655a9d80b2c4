/* Chute-flow benchmark: ~32,000 monodisperse spheres (d = 1) flowing down a 40 x 20
 * periodic cell over a frozen rough base, gravity tilted 26 degrees, gran/hooke/history
 * kn = 2e5, gamma_n = 50, xmu = 0.5, dampflag 0, dt = 1e-4, skin 0.1: the setup of
 * LAMMPS's bench/in.chute.
 *
 * The dense flowing state is built once by letting a lattice collapse and flow, and
 * cached in build/bench/; later runs start from the cache. Times 1000 steps of it for
 * gran/hooke/history and gran/hertz/history on 1 and 2 threads, and with contact
 * tracking, and prints ns per particle-step, the share of neighbor-list builds, the
 * 1-thread profile and peak memory per particle, the cores' speeds before and after (on
 * a shared host one core can run far slower than another; 1-thread runs and LAMMPS run
 * on the core that was fastest at the start), and the time LAMMPS takes for the same
 * steps of the same state when `lmp` is installed (set GRAN_BENCH_NO_LAMMPS=1 to skip
 * it, e.g. under a profiler). */
#define _GNU_SOURCE /* sched_setaffinity() and sched_getcpu() (see common.h) */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

enum { NX = 40, NY = 20, LAYERS = 39, SETTLE_STEPS = 16000, FLOW_STEPS = 10000, TIMED_STEPS = 1000 };
static const char *CACHE = "build/bench/chute-32000.state";
static const double LO[3] = {0, 0, -2}, HI[3] = {NX, NY, 60};

typedef struct {
    size_t n;
    double *x, *v, *omega;
    unsigned char *frozen;
} state;

/* tilt: gravity angle in degrees; dt and gamma_n differ while the bed settles. */
static gran_system *make_chute(const state *s, double tilt, double dt, double gamma_n, gran_model model) {
    gran_system *sys = NULL;
    const int periodic[3] = {1, 1, 0};
    const double theta = tilt * M_PI / 180.0;
    const double g[3] = {sin(theta), 0.0, -cos(theta)};
    double *radius = malloc(s->n * sizeof(double)), *density = malloc(s->n * sizeof(double));
    for (size_t i = 0; i < s->n; ++i) {
        radius[i] = 0.5;
        density[i] = 1.0;
    }
    check(gran_create(&sys), NULL, "gran_create");
    check(gran_set_box(sys, LO, HI, periodic), sys, "gran_set_box");
    check(gran_set_timestep(sys, dt), sys, "gran_set_timestep");
    check(gran_set_skin(sys, 0.1), sys, "gran_set_skin");
    check(gran_set_gravity(sys, g), sys, "gran_set_gravity");
    /* Hertz contacts are as stiff as the Hooke ones at an overlap of 5e-4, about the
       flow's typical one (kn f(delta) = 2e5 with f = sqrt(delta / 4)), so that both laws
       flow alike and are timed on a like number of contacts */
    const double kn = model == GRAN_HERTZ_HISTORY ? 2e5 / sqrt(5e-4 / 4.0) : 2e5;
    check(gran_set_pair_style(sys, model, kn, gamma_n, 0.5, 0), sys, "pair style");
    check(gran_add_particles(sys, s->n, s->x, s->v, s->omega, radius, density, NULL), sys,
          "gran_add_particles");
    for (size_t i = 0; i < s->n; ++i)
        if (s->frozen[i]) check(gran_set_frozen(sys, (int64_t)i, 1), sys, "gran_set_frozen");
    free(radius);
    free(density);
    return sys;
}

static void allocate(state *s, size_t n) {
    s->n = n;
    s->x = calloc(3 * n, sizeof(double));
    s->v = calloc(3 * n, sizeof(double));
    s->omega = calloc(3 * n, sizeof(double));
    s->frozen = calloc(n, 1);
}

static void release(state *s) {
    free(s->x); free(s->v); free(s->omega); free(s->frozen);
}

/* A rough frozen base (a square lattice with random heights) under square layers of
 * free spheres with small random velocities. */
static state initial_lattice(void) {
    state s;
    allocate(&s, (size_t)NX * NY * (LAYERS + 1));
    size_t i = 0;
    for (int k = 0; k <= LAYERS; ++k) {
        /* each layer shifted at random, so that it falls into the hollows of the one below */
        const double shift[2] = {uniform(), uniform()};
        for (int j = 0; j < NY; ++j)
            for (int l = 0; l < NX; ++l, ++i) {
                s.x[3 * i] = l + 0.5 + (k ? shift[0] : 0.0);
                s.x[3 * i + 1] = j + 0.5 + (k ? shift[1] : 0.0);
                s.x[3 * i + 2] = k == 0 ? 0.4 * uniform() : 0.4 + k * 1.0;
                s.frozen[i] = k == 0;
                for (int d = 0; d < 3 && k > 0; ++d) s.v[3 * i + d] = 0.5 * (uniform() - 0.5);
            }
    }
    return s;
}

/* Unwrapped state of a system, so that re-adding it restores the images. */
static state capture(const gran_system *sys) {
    state s;
    allocate(&s, gran_count(sys));
    int32_t *image = malloc(3 * s.n * sizeof(int32_t));
    check(gran_get_positions(sys, s.x, s.n), sys, "positions");
    check(gran_get_images(sys, image, s.n), sys, "images");
    check(gran_get_velocities(sys, s.v, s.n), sys, "velocities");
    check(gran_get_omegas(sys, s.omega, s.n), sys, "omegas");
    for (size_t i = 0; i < s.n; ++i) {
        int frozen;
        check(gran_get_frozen(sys, (int64_t)i, &frozen), sys, "frozen");
        s.frozen[i] = (unsigned char)frozen;
        for (int d = 0; d < 3; ++d) s.x[3 * i + d] += image[3 * i + d] * (HI[d] - LO[d]);
    }
    free(image);
    return s;
}

static int load(state *s) {
    FILE *f = fopen(CACHE, "rb");
    uint64_t n;
    if (!f) return 0;
    int ok = fread(&n, sizeof n, 1, f) == 1 && n > 0 && n < 100000000;
    if (ok) {
        allocate(s, (size_t)n);
        ok = fread(s->x, sizeof(double), 3 * n, f) == 3 * n &&
             fread(s->v, sizeof(double), 3 * n, f) == 3 * n &&
             fread(s->omega, sizeof(double), 3 * n, f) == 3 * n &&
             fread(s->frozen, 1, n, f) == n;
        if (!ok) release(s);
    }
    fclose(f);
    return ok;
}

static void save(const state *s) {
    FILE *f = fopen(CACHE, "wb");
    uint64_t n = s->n;
    if (!f) {
        perror(CACHE);
        return;
    }
    fwrite(&n, sizeof n, 1, f);
    fwrite(s->x, sizeof(double), 3 * n, f);
    fwrite(s->v, sizeof(double), 3 * n, f);
    fwrite(s->omega, sizeof(double), 3 * n, f);
    fwrite(s->frozen, 1, n, f);
    fclose(f);
}

static void report(const gran_system *sys) {
    double ket, ker;
    const double n = (double)gran_count(sys);
    check(gran_get_energy(sys, &ket, &ker), sys, "energy");
    printf("  step %6lld  KE/particle %9.4g  contacts/particle %.2f  neighbors/particle %.2f\n",
           (long long)gran_current_step(sys), (ket + ker) / n, gran_contact_count(sys) / n,
           gran_neighbor_count(sys) / n);
}

/* Settle the layers into a dense bed under vertical gravity, with heavy damping and a
 * coarse step (only the packing matters here), then tilt to 26 degrees, set it
 * flowing, and run with the benchmark's own parameters. */
static void build_cache(void) {
    state lattice = initial_lattice();
    gran_system *sys = make_chute(&lattice, 0.0, 2.5e-4, 500.0, GRAN_HOOKE_HISTORY);
    release(&lattice);
    printf("building the dense flowing state once (cached in %s)\n", CACHE);
    for (int k = 0; k < 5; ++k) {
        check(gran_step(sys, SETTLE_STEPS / 5), sys, "settling");
        report(sys);
    }
    state settled = capture(sys);
    gran_destroy(sys);
    /* start the flow from a Bagnold-like profile, u ~ 1 - (depth/H)^(3/2), rather than
       waiting for it to accelerate from rest */
    double top = 0.0;
    for (size_t i = 0; i < settled.n; ++i) top = fmax(top, settled.x[3 * i + 2]);
    for (size_t i = 0; i < settled.n; ++i)
        if (!settled.frozen[i]) {
            const double depth = 1.0 - fmax(settled.x[3 * i + 2], 0.0) / top;
            settled.v[3 * i] = 10.0 * (1.0 - depth * sqrt(depth));
        }
    sys = make_chute(&settled, 26.0, 1e-4, 50.0, GRAN_HOOKE_HISTORY);
    release(&settled);
    for (int k = 0; k < 5; ++k) {
        check(gran_step(sys, FLOW_STEPS / 5), sys, "flowing");
        report(sys);
    }
    state flowing = capture(sys);
    gran_destroy(sys);
    save(&flowing);
    release(&flowing);
}

/* The same state run by LAMMPS (bench/in.chute's settings), when `lmp` is installed:
 * the reference to compare with, timed in the same run on the same machine.
 * Returns ns per particle-step, or 0 when LAMMPS is not available. */
static double lammps_reference(const state *s) {
    const char *dir = "build/bench";
    char path[256], line[512];
    if (getenv("GRAN_BENCH_NO_LAMMPS") || system("command -v lmp >/dev/null 2>&1") != 0)
        return 0.0;
    snprintf(path, sizeof path, "%s/chute.data", dir);
    FILE *f = fopen(path, "w");
    if (!f) return 0.0;
    fprintf(f, "libgran chute benchmark state\n\n%zu atoms\n2 atom types\n\n", s->n);
    fprintf(f, "%g %g xlo xhi\n%g %g ylo yhi\n%g %g zlo zhi\n\nAtoms # sphere\n\n", LO[0],
            HI[0], LO[1], HI[1], LO[2], HI[2]);
    for (size_t i = 0; i < s->n; ++i) {
        double x[3];
        for (int d = 0; d < 3; ++d) {
            const double length = HI[d] - LO[d];
            x[d] = d < 2 ? s->x[3 * i + d] - length * floor((s->x[3 * i + d] - LO[d]) / length)
                         : s->x[3 * i + d];
        }
        fprintf(f, "%zu %d 1 1 %.17g %.17g %.17g\n", i + 1, s->frozen[i] ? 2 : 1, x[0], x[1], x[2]);
    }
    fprintf(f, "\nVelocities\n\n");
    for (size_t i = 0; i < s->n; ++i)
        fprintf(f, "%zu %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, s->v[3 * i], s->v[3 * i + 1],
                s->v[3 * i + 2], s->omega[3 * i], s->omega[3 * i + 1], s->omega[3 * i + 2]);
    fclose(f);
    snprintf(path, sizeof path, "%s/in.chute", dir);
    f = fopen(path, "w");
    if (!f) return 0.0;
    fprintf(f, "units lj\natom_style sphere\nboundary p p fm\nnewton off\ncomm_modify vel yes\n"
               "read_data chute.data\n"
               "pair_style gran/hooke/history 200000.0 NULL 50.0 NULL 0.5 0\npair_coeff * *\n"
               "neighbor 0.1 bin\nneigh_modify every 1 delay 0\ntimestep 0.0001\n"
               "group bottom type 2\nneigh_modify exclude group bottom bottom\n"
               "fix 1 all nve/sphere\nfix 2 bottom freeze\nfix 3 all gravity 1.0 chute 26.0\n"
               "thermo 1000\nrun 100\nrun %d\n", TIMED_STEPS);
    fclose(f);
    snprintf(line, sizeof line, "cd %s && lmp -in in.chute -log lammps.log -screen none", dir);
    if (system(line) != 0) return 0.0;
    snprintf(path, sizeof path, "%s/lammps.log", dir);
    f = fopen(path, "r");
    if (!f) return 0.0;
    double seconds = 0.0;
    int steps = 0;
    while (fgets(line, sizeof line, f))
        sscanf(line, "Loop time of %lf on 1 procs for %d steps", &seconds, &steps);
    fclose(f);
    return steps == TIMED_STEPS ? 1e9 * seconds / ((double)s->n * steps) : 0.0;
}

/* What one timed run measured. */
typedef struct {
    double ns, fastest;   /* ns per particle-step over all blocks, and in the fastest */
    int core;             /* the core a 1-thread run ran each block on; -1 if it moved */
    double neighbor_share; /* of the step time, in neighbor-list builds */
    double contacts, neighbors; /* per particle */
    double peak;          /* bytes per particle, when asked for */
    double parts[4];      /* ns per particle-step: pair, neighbor, integrate, other */
} timing;

/* The state run with a model on a number of threads: 100 warm-up steps (contact history
   forms again), then TIMED_STEPS in blocks of 100, the fastest of which is the figure
   least disturbed by other load on a shared machine. With memory, the peak resident
   memory of the timed steps is measured too (the first run only: later systems reuse
   the freed memory of earlier ones). With tracking, contact tracking is on. Each
   gran_step call takes per_call steps (a divisor of 100): a code coupled to another
   solver takes one at a time. */
/* The core that 1-thread runs and LAMMPS run on: the fastest when the benchmark starts,
   so that "one core" means the same core for every 1-thread figure; -1 for any. */
static int one_core = -1;

static timing timed_run(const state *s, gran_model model, int threads, int tracking, int memory, int per_call) {
    if (threads == 1) pin_to_core(one_core);
    const double baseline = proc_status_bytes("VmRSS:");
    gran_system *sys = make_chute(s, 26.0, 1e-4, 50.0, model);
    const double n = (double)s->n;
    check(gran_set_threads(sys, threads), sys, "threads");
    check(gran_track_contacts(sys, tracking), sys, "tracking");
    check(gran_step(sys, 100), sys, "warm-up");
    reset_peak_rss();
    check(gran_reset_profile(sys), sys, "profile");
    timing t = {0, 1e300, current_core(), 0, 0, 0, 0, {0, 0, 0, 0}};
    double elapsed = 0.0;
    for (int block = 0; block < TIMED_STEPS / 100; ++block) {
        const double t0 = now();
        for (int call = 0; call < 100 / per_call; ++call) check(gran_step(sys, per_call), sys, "timed run");
        const double dt = now() - t0;
        elapsed += dt;
        if (dt < t.fastest) t.fastest = dt;
        if (current_core() != t.core) t.core = -1;
    }
    gran_profile profile;
    check(gran_get_profile(sys, &profile), sys, "profile");
    t.ns = 1e9 * elapsed / (n * TIMED_STEPS);
    t.fastest = 1e9 * t.fastest / (n * 100);
    t.neighbor_share = profile.neighbor_seconds /
                       (profile.pair_seconds + profile.neighbor_seconds + profile.integrate_seconds +
                        profile.other_seconds);
    const double seconds[4] = {profile.pair_seconds, profile.neighbor_seconds,
                               profile.integrate_seconds, profile.other_seconds};
    for (int k = 0; k < 4; ++k) t.parts[k] = 1e9 * seconds[k] / (n * TIMED_STEPS);
    t.contacts = (double)gran_contact_count(sys) / n;
    t.neighbors = (double)gran_neighbor_count(sys) / n;
    if (memory) t.peak = (proc_status_bytes("VmHWM:") - baseline) / n;
    gran_destroy(sys);
    unpin();
    return t;
}

static void print_run(const char *what, int threads, const timing *t) {
    char core[16] = "-";
    if (threads == 1 && t->core >= 0) snprintf(core, sizeof core, "cpu%d", t->core);
    printf("  %-20s %7d %12.1f %14.1f %13.1f%% %11.3f %12.3f %6s\n", what, threads, t->ns, t->fastest,
           100.0 * t->neighbor_share, t->contacts, t->neighbors, core);
}

int main(void) {
    state s;
    if (!load(&s)) {
        build_cache();
        if (!load(&s)) {
            fprintf(stderr, "cannot read back %s\n", CACHE);
            return 1;
        }
    }
    char cpu[128];
    cpu_model(cpu, sizeof cpu);
    printf("chute flow, %zu particles, %d steps timed, %s\n", s.n, TIMED_STEPS, cpu);
    one_core = print_core_speeds("before");
    if (one_core >= 0) printf("  1-thread runs and LAMMPS run on cpu%d, the fastest core\n", one_core);
    printf("  %-20s %7s %12s %14s %14s %11s %12s %6s\n", "pair style", "threads", "ns/p-step",
           "fastest block", "neighbor time", "contacts/p", "neighbors/p", "core");
    const timing hooke1 = timed_run(&s, GRAN_HOOKE_HISTORY, 1, 0, 1, 100);
    print_run("gran/hooke/history", 1, &hooke1);
    const timing hooke2 = timed_run(&s, GRAN_HOOKE_HISTORY, 2, 0, 0, 100);
    print_run("gran/hooke/history", 2, &hooke2);
    const timing hertz1 = timed_run(&s, GRAN_HERTZ_HISTORY, 1, 0, 0, 100);
    print_run("gran/hertz/history", 1, &hertz1);
    const timing hertz2 = timed_run(&s, GRAN_HERTZ_HISTORY, 2, 0, 0, 100);
    print_run("gran/hertz/history", 2, &hertz2);
    const timing tracked = timed_run(&s, GRAN_HOOKE_HISTORY, 1, 1, 0, 100);
    print_run("  with tracking", 1, &tracked);
    const timing single = timed_run(&s, GRAN_HOOKE_HISTORY, 1, 0, 0, 1);
    print_run("  one step per call", 1, &single);
    printf("  2 threads over 1 (fastest blocks): hooke %.2f x, hertz %.2f x; hertz over hooke %.2f\n",
           hooke1.fastest / hooke2.fastest, hertz1.fastest / hertz2.fastest, hertz1.fastest / hooke1.fastest);
    printf("  contact tracking costs %.2f x (fastest blocks); one step per gran_step call %.2f x\n",
           tracked.fastest / hooke1.fastest, single.fastest / hooke1.fastest);
    printf("  gran/hooke/history on 1 thread, ns per particle-step (gran_get_profile): pair %.1f, "
           "neighbor %.1f, integrate %.1f, other %.1f\n",
           hooke1.parts[0], hooke1.parts[1], hooke1.parts[2], hooke1.parts[3]);
    printf("  peak bytes per particle %.0f (timed steps, gran/hooke/history, 1 thread)\n", hooke1.peak);
    print_core_speeds("after");
    pin_to_core(one_core);
    const double reference = lammps_reference(&s);
    unpin();
    if (reference > 0.0)
        printf("  LAMMPS on the same state: %.1f ns per particle-step (Debian lmp, serial "
               "gran/hooke/history); LAMMPS / libgran on 1 thread %.2f (over all blocks)\n",
               reference, reference / hooke1.ns);
    release(&s);
    return 0;
}
