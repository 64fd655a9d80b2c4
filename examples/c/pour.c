/* pour.c: pour a few thousand grains onto a frozen rough bed and let them settle.
 *
 * `make demo` builds and runs it. It shows the whole libgran workflow: configure a
 * system, add particles, freeze some, step, read state back, and check every status.
 * With a file name as argument, it also writes the final positions and velocities
 * there, one particle a line in id order, for comparison with other runs.
 * Reduced units: grain diameter about 1, density 1, gravity 1.
 */
#define _POSIX_C_SOURCE 199309L /* for clock_gettime */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "gran.h"

/* On failure, print what libgran says, clean up and leave main() with an error. */
#define CHECK(call)                                                                     \
    do {                                                                                \
        gran_status st_ = (call);                                                       \
        if (st_ != GRAN_OK) {                                                           \
            fprintf(stderr, "pour: %s failed (%s): %s\n", #call,                        \
                    gran_status_string(st_), gran_last_error(sys));                     \
            gran_destroy(sys);                                                          \
            return EXIT_FAILURE;                                                        \
        }                                                                               \
    } while (0)

/* splitmix64: a tiny deterministic generator, so every run gives the same numbers. */
static double uniform(uint64_t *state, double lo, double hi) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return lo + (hi - lo) * (double)(z >> 11) / 9007199254740992.0; /* [0, 1) * 2^53 */
}

/* Wall-clock seconds. */
/* What the thermo rows keep: the latest and the largest kinetic energy. */
typedef struct {
    double kinetic, peak;
} thermo;

/* A LAMMPS-like thermo row, with how much of the run is done. */
static int print_row(const gran_progress *p, void *user) {
    thermo *t = user;
    t->kinetic = p->kinetic;
    if (p->kinetic > t->peak) t->peak = p->kinetic;
    printf("%8ld %8.2f %15.6g %9lu %17.3g %5.1f%%\n", (long)p->step, p->time, p->kinetic,
           (unsigned long)p->contacts, p->particle_steps_per_second,
           100.0 * (double)p->call_step / (double)p->call_steps);
    fflush(stdout);
    return 0;
}

static double seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#define PI 3.14159265358979323846
#define BED 30                           /* bed spheres per side */
#define SIDE 24                          /* grains per side of one lattice layer */
#define LAYERS 5                         /* lattice layers */
#define NBED (BED * BED)                 /* 900 frozen bed spheres */
#define NGRAIN (SIDE * SIDE * LAYERS)    /* 2880 free grains */
#define NTOTAL (NBED + NGRAIN)
#define ROWS 20                          /* rows of the progress table */

int main(int argc, char **argv) {
    /* contact law (LAMMPS: pair_style gran/hooke/history 2000 NULL 50 NULL 0.5 1) */
    const double kn = 2000.0, gamma_n = 50.0, xmu = 0.5;
    const int dampflag = 1;
    const double dt = 5e-4, t_end = 16.0, skin = 0.1;
    const double gravity[3] = {0.0, 0.0, -1.0};
    const double L = 30.0;             /* box side in x and y, periodic */
    const double spacing = L / SIDE;   /* 1.25: a loose lattice */
    const double z0 = 1.5;             /* height of the lowest lattice layer */
    const double lo[3] = {0.0, 0.0, -1.0};
    const double hi[3] = {L, L, z0 + LAYERS * spacing + 1.0};
    const int periodic[3] = {1, 1, 0};

    /* dt against the shortest contact, two of the smallest grains (meff = m/2):
     * t_c = pi / sqrt(kn/meff - gamma_n^2/4); use dt <= t_c/50 */
    const double meff = 0.5 * (4.0 / 3.0 * PI * 0.45 * 0.45 * 0.45);
    const double t_c = PI / sqrt(kn / meff - 0.25 * gamma_n * gamma_n);
    const int64_t chunk = (int64_t)(t_end / dt + 0.5) / ROWS;

    static double x[3 * NTOTAL], v[3 * NTOTAL], radius[NTOTAL], density[NTOTAL];
    static int64_t ids[NTOTAL];
    uint64_t rng = 2024;
    int n = 0;

    /* the bed: a jittered square lattice of spheres around z = 0 */
    for (int i = 0; i < BED; ++i)
        for (int j = 0; j < BED; ++j, ++n) {
            x[3 * n + 0] = (i + 0.5) * (L / BED) + uniform(&rng, -0.1, 0.1);
            x[3 * n + 1] = (j + 0.5) * (L / BED) + uniform(&rng, -0.1, 0.1);
            x[3 * n + 2] = uniform(&rng, -0.15, 0.15);
            v[3 * n + 0] = v[3 * n + 1] = v[3 * n + 2] = 0.0;
            radius[n] = 0.5;
            density[n] = 1.0;
        }
    /* the grains: radius 0.45-0.55, on a loose lattice above the bed, small velocities */
    for (int k = 0; k < LAYERS; ++k)
        for (int i = 0; i < SIDE; ++i)
            for (int j = 0; j < SIDE; ++j, ++n) {
                x[3 * n + 0] = (i + 0.5) * spacing;
                x[3 * n + 1] = (j + 0.5) * spacing;
                x[3 * n + 2] = z0 + k * spacing;
                for (int a = 0; a < 3; ++a) v[3 * n + a] = uniform(&rng, -0.1, 0.1);
                radius[n] = uniform(&rng, 0.45, 0.55);
                density[n] = 1.0;
            }

    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) {
        fprintf(stderr, "pour: gran_create failed: out of memory\n");
        return EXIT_FAILURE;
    }
    CHECK(gran_set_box(sys, lo, hi, periodic));
    CHECK(gran_set_timestep(sys, dt));
    CHECK(gran_set_skin(sys, skin));
    CHECK(gran_set_gravity(sys, gravity));
    CHECK(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, kn, gamma_n, xmu, dampflag));
    CHECK(gran_add_particles(sys, NTOTAL, x, v, NULL, radius, density, ids));
    for (int b = 0; b < NBED; ++b) CHECK(gran_set_frozen(sys, ids[b], 1));

    printf("libgran %s, %s: %d grains poured onto %d frozen bed spheres\n",
           gran_version_string(), gran_model_name(GRAN_HOOKE_HISTORY), NGRAIN, NBED);
    printf("dt = %g = t_c/%.0f (shortest contact time t_c = %.3g), %ld steps\n", dt,
           t_c / dt, t_c, (long)(ROWS * chunk));
    printf("particle-steps/s counts all %d particles, frozen ones included\n\n", NTOTAL);
    printf("%8s %8s %15s %9s %17s %6s\n", "step", "time", "kinetic energy", "contacts",
           "particle-steps/s", "done");

    /* one call for the whole run; the progress callback prints a thermo row every chunk */
    thermo t = {0.0, 0.0};
    const double start = seconds();
    CHECK(gran_set_progress_callback(sys, print_row, chunk, &t));
    CHECK(gran_step(sys, ROWS * chunk));
    const double busy = seconds() - start;
    const double ke = t.kinetic, ke_peak = t.peak;

    /* read the positions back: the height of the settled pile */
    CHECK(gran_get_positions(sys, x, NTOTAL));
    double ztop = 0.0;
    for (int g = NBED; g < NTOTAL; ++g)
        if (x[3 * g + 2] + radius[g] > ztop) ztop = x[3 * g + 2] + radius[g];

    printf("\nsettled: kinetic energy %.3g (%.1e of its peak), %lu contacts, pile height "
           "%.2f, %.3g particle-steps/s\n",
           ke, ke / ke_peak, (unsigned long)gran_contact_count(sys), ztop,
           NTOTAL * (double)(ROWS * chunk) / busy);

    /* optionally, the final state, to compare runs (and languages) digit for digit */
    if (argc > 1) {
        FILE *out = fopen(argv[1], "w");
        if (!out) {
            perror(argv[1]);
            gran_destroy(sys);
            return EXIT_FAILURE;
        }
        CHECK(gran_get_velocities(sys, v, NTOTAL));
        for (int p = 0; p < NTOTAL; ++p)
            fprintf(out, "%.17g %.17g %.17g %.17g %.17g %.17g\n", x[3 * p], x[3 * p + 1],
                    x[3 * p + 2], v[3 * p], v[3 * p + 1], v[3 * p + 2]);
        fclose(out);
    }
    gran_destroy(sys);
    return EXIT_SUCCESS;
}
