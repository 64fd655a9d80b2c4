/* chute.c: chute flow as LAMMPS's bench/in.chute sets it up, translated to libgran.
 *
 * 2936 spheres (d = 1) start on a loose lattice above a frozen rough base and flow down a
 * 20 x 10 periodic cell under gravity tilted 26 degrees: gran/hooke/history, kn = 2e5,
 * gamma_n = 50, xmu = 0.5, dampflag 0, dt = 1e-4, skin 0.1, 20000 steps.
 * docs/migration.md shows the LAMMPS input next to main() below, which follows it line
 * for line (the comments quote it).
 *
 *   chute [DATA_FILE]
 *
 * First writes the initial state as a LAMMPS data file (atom_style sphere), DATA_FILE or
 * data.chute: the file that the LAMMPS input reads, so that LAMMPS can run the same
 * system. Then reads it back and runs, printing LAMMPS's thermo columns (step atoms ke
 * c_1, with c_1 = erotate/sphere) every 1000 steps. Reduced units: d = 1, density 1,
 * gravity 1.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "gran.h"

#define PI 3.14159265358979323846
#define NX 20          /* cell length in x and y, in diameters */
#define NY 10
#define LAYERS 16      /* lattice layers of free spheres above the base */
#define NBASE (NX * NY)
#define NLAYER ((NX - 1) * (NY - 1))
#define NTOTAL (NBASE + LAYERS * NLAYER)
#define RISE 1.1       /* height between layers */

/* On failure, print what libgran says, clean up and leave main() with an error. */
#define CHECK(call)                                                                     \
    do {                                                                                \
        gran_status st_ = (call);                                                       \
        if (st_ != GRAN_OK) {                                                           \
            fprintf(stderr, "chute: %s failed (%s): %s\n", #call,                       \
                    gran_status_string(st_), gran_last_error(sys));                     \
            gran_destroy(sys);                                                          \
            return EXIT_FAILURE;                                                        \
        }                                                                               \
    } while (0)

/* splitmix64 in [0, 1): every run, and LAMMPS through the data file, gets the same state. */
static double uniform(uint64_t *state) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) / 9007199254740992.0;
}

static const double LO[3] = {0.0, 0.0, -1.0}, HI[3] = {NX, NY, LAYERS * RISE + 2.0};

static double x[3 * NTOTAL], v[3 * NTOTAL];
static int type[NTOTAL];

static void put(int n, double px, double py, double pz, int t) {
    x[3 * n + 0] = px;
    x[3 * n + 1] = py;
    x[3 * n + 2] = pz;
    type[n] = t;
}

/* The initial state. The base: one sphere per unit square at a random height in [0, 0.4), type 2, at rest.
 * Above it, layers of (NX - 1) x (NY - 1) spheres RISE apart, each shifted at random, with
 * random velocities up to 0.25 per component, type 1. No two spheres touch at the start:
 * pairs at exactly d apart are decided by the last bit of their distance, which LAMMPS
 * and libgran need not round alike. */
static void make_state(void) {
    uint64_t rng = 2024;
    int n = 0;
    for (int j = 0; j < NY; ++j)
        for (int i = 0; i < NX; ++i, ++n) put(n, i + 0.5, j + 0.5, 0.4 * uniform(&rng), 2);
    for (int k = 1; k <= LAYERS; ++k) {
        const double shift[2] = {uniform(&rng), uniform(&rng)};
        for (int j = 0; j < NY - 1; ++j)
            for (int i = 0; i < NX - 1; ++i, ++n) {
                put(n, fmod((i + shift[0]) * NX / (NX - 1.0), NX),
                    fmod((j + shift[1]) * NY / (NY - 1.0), NY), 0.4 + k * RISE, 1);
                for (int d = 0; d < 3; ++d) v[3 * n + d] = 0.5 * (uniform(&rng) - 0.5);
            }
    }
}

/* The initial state as a LAMMPS data file: Atoms (id type diameter density x y z), every
 * sphere of diameter 1 and density 1, and Velocities (id vx vy vz wx wy wz), ids from 1. */
static int write_data_file(const char *path) {
    make_state();
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 0;
    }
    fprintf(f, "chute flow from examples/c/chute.c\n\n%d atoms\n2 atom types\n\n", NTOTAL);
    fprintf(f, "%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n%.17g %.17g zlo zhi\n", LO[0], HI[0],
            LO[1], HI[1], LO[2], HI[2]);
    fprintf(f, "\nAtoms # sphere\n\n");
    for (int i = 0; i < NTOTAL; ++i)
        fprintf(f, "%d %d 1 1 %.17g %.17g %.17g\n", i + 1, type[i], x[3 * i], x[3 * i + 1],
                x[3 * i + 2]);
    fprintf(f, "\nVelocities\n\n");
    for (int i = 0; i < NTOTAL; ++i)
        fprintf(f, "%d %.17g %.17g %.17g 0 0 0\n", i + 1, v[3 * i], v[3 * i + 1], v[3 * i + 2]);
    return fclose(f) == 0;
}

/* One thermo line: step atoms ke c_1, with thermo_modify norm no (totals). */
static gran_status print_thermo(const gran_system *sys) {
    double ke, erotate;
    const gran_status st = gran_get_energy(sys, &ke, &erotate);
    if (st == GRAN_OK)
        printf("%-8ld %-6lu %-22.15g %-22.15g\n", (long)gran_current_step(sys),
               (unsigned long)gran_count(sys), ke, erotate);
    return st;
}

/* The progress callback, every 1000 steps; nonzero stops the run. */
static int thermo(const gran_progress *progress, void *user) {
    (void)progress;
    return print_thermo(user) != GRAN_OK;
}

int main(int argc, char **argv) {
    const char *data_file = argc > 1 ? argv[1] : "data.chute";
    if (!write_data_file(data_file)) return EXIT_FAILURE;

    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) {
        fprintf(stderr, "chute: gran_create failed: out of memory\n");
        return EXIT_FAILURE;
    }
    /* units lj, atom_style sphere: libgran has no unit system and only spheres.
     * newton off, comm_modify vel yes: nothing to set. */
    /* boundary p p fs: periodic in x and y; along z the box only bounds the particles as
     * they are read. The box must be the data file's. */
    const int periodic[3] = {1, 1, 0};
    CHECK(gran_set_box(sys, LO, HI, periodic));
    /* read_data data.chute: particles, types (1 flowing, 2 base), velocities */
    CHECK(gran_read_lammps_data(sys, data_file, NULL));
    /* pair_style gran/hooke/history 200000.0 NULL 50.0 NULL 0.5 0, pair_coeff * *:
     * the NULLs are Kt = 2/7 Kn and gamma_t = gamma_n / 2, libgran's defaults */
    CHECK(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 200000.0, 50.0, 0.5, 0));
    /* neighbor 0.1 bin, neigh_modify every 1 delay 0 */
    CHECK(gran_set_skin(sys, 0.1));
    /* timestep 0.0001 */
    CHECK(gran_set_timestep(sys, 0.0001));
    /* group bottom type 2, group active subtract all bottom: no groups in libgran;
     * neigh_modify exclude group bottom bottom: libgran skips pairs of frozen particles */
    /* fix 1 all gravity 1.0 chute 26.0: magnitude 1 along theta = 180 - 26 degrees from
     * +z in the x-z plane, (sin 26, 0, -cos 26), computed as LAMMPS does */
    const double theta = (180.0 - 26.0) * (PI / 180.0);
    const double g[3] = {1.0 * sin(theta), 0.0, 1.0 * cos(theta)};
    CHECK(gran_set_gravity(sys, g));
    /* fix 2 bottom freeze */
    CHECK(gran_set_frozen_type(sys, 2, 1));
    /* fix 3 active nve/sphere: libgran integrates every particle that is not frozen */
    /* compute 1 all erotate/sphere, thermo_style custom step atoms ke c_1,
     * thermo_modify norm no, thermo 1000: LAMMPS prints step 0 at the start of the run */
    printf("%-8s %-6s %-22s %-22s\n", "Step", "Atoms", "KinEng", "c_1");
    CHECK(print_thermo(sys));
    CHECK(gran_set_progress_callback(sys, thermo, 1000, sys));
    /* run 20000 */
    CHECK(gran_step(sys, 20000));
    gran_destroy(sys);
    return EXIT_SUCCESS;
}
