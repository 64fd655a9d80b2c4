/* pour_energy.c: the demo's pour (examples/c/pour.c), sampled for the figures.
 *
 *   pour_energy ENERGY PARTICLES STATE EARLY
 *
 * Builds the same system as examples/c/pour.c, from the same generator and in the same
 * order, and runs it for the same 32,000 steps. pour.c prints only 20 rows, and its state
 * file has no radii, so this program writes:
 *   ENERGY     step, time, translational and rotational kinetic energy and the contact
 *              count, every SAMPLE steps (gran_get_energy(), gran_contact_count());
 *   PARTICLES  radius and frozen flag of each particle, in id order;
 *   STATE      the final state in pour.c's format, so that `cmp` with the state file of
 *              `pour STATE` proves that this is the demo's run, bit for bit;
 *   EARLY      the state in the same format at t = 2 (step 4000), while the grains land.
 * Sampling only reads the state, and gran_step(sys, a) then gran_step(sys, b) is bitwise
 * gran_step(sys, a + b), so the sampled run is the demo's run.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "gran.h"

#define BED 30                        /* as in pour.c */
#define SIDE 24
#define LAYERS 5
#define NBED (BED * BED)
#define NGRAIN (SIDE * SIDE * LAYERS)
#define NTOTAL (NBED + NGRAIN)
#define SAMPLE 20                     /* steps between samples: 0.01 time units */
#define EARLY_STEP 4000               /* t = 2 */

static void check(gran_status st, const gran_system *sys, const char *what) {
    if (st != GRAN_OK) {
        fprintf(stderr, "pour_energy: %s failed (%s): %s\n", what, gran_status_string(st),
                gran_last_error(sys));
        exit(EXIT_FAILURE);
    }
}

static FILE *open_or_die(const char *path) {
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        exit(EXIT_FAILURE);
    }
    return f;
}

/* Positions and velocities, one particle a line in id order, as pour.c writes them. */
static void write_state(const gran_system *sys, const char *path) {
    static double x[3 * NTOTAL], v[3 * NTOTAL];
    check(gran_get_positions(sys, x, NTOTAL), sys, "gran_get_positions");
    check(gran_get_velocities(sys, v, NTOTAL), sys, "gran_get_velocities");
    FILE *f = open_or_die(path);
    for (int p = 0; p < NTOTAL; ++p)
        fprintf(f, "%.17g %.17g %.17g %.17g %.17g %.17g\n", x[3 * p], x[3 * p + 1],
                x[3 * p + 2], v[3 * p], v[3 * p + 1], v[3 * p + 2]);
    fclose(f);
}

/* pour.c's generator, splitmix64 */
static double uniform(uint64_t *state, double lo, double hi) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return lo + (hi - lo) * (double)(z >> 11) / 9007199254740992.0;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: pour_energy ENERGY PARTICLES STATE EARLY\n");
        return EXIT_FAILURE;
    }
    /* pour.c's parameters, scene and order of calls */
    const double kn = 2000.0, gamma_n = 50.0, xmu = 0.5;
    const double dt = 5e-4, t_end = 16.0, skin = 0.1;
    const double gravity[3] = {0.0, 0.0, -1.0};
    const double L = 30.0, spacing = L / SIDE, z0 = 1.5;
    const double lo[3] = {0.0, 0.0, -1.0};
    const double hi[3] = {L, L, z0 + LAYERS * spacing + 1.0};
    const int periodic[3] = {1, 1, 0};
    const int64_t nsteps = (int64_t)(t_end / dt + 0.5) / 20 * 20; /* pour.c's 20 rows */

    static double x[3 * NTOTAL], v[3 * NTOTAL], radius[NTOTAL], density[NTOTAL];
    static int64_t ids[NTOTAL];
    uint64_t rng = 2024;
    int n = 0;
    for (int i = 0; i < BED; ++i)
        for (int j = 0; j < BED; ++j, ++n) {
            x[3 * n + 0] = (i + 0.5) * (L / BED) + uniform(&rng, -0.1, 0.1);
            x[3 * n + 1] = (j + 0.5) * (L / BED) + uniform(&rng, -0.1, 0.1);
            x[3 * n + 2] = uniform(&rng, -0.15, 0.15);
            v[3 * n + 0] = v[3 * n + 1] = v[3 * n + 2] = 0.0;
            radius[n] = 0.5;
            density[n] = 1.0;
        }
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
    check(gran_create(&sys), NULL, "gran_create");
    check(gran_set_box(sys, lo, hi, periodic), sys, "gran_set_box");
    check(gran_set_timestep(sys, dt), sys, "gran_set_timestep");
    check(gran_set_skin(sys, skin), sys, "gran_set_skin");
    check(gran_set_gravity(sys, gravity), sys, "gran_set_gravity");
    check(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, kn, gamma_n, xmu, 1), sys,
          "gran_set_pair_style");
    check(gran_add_particles(sys, NTOTAL, x, v, NULL, radius, density, ids), sys,
          "gran_add_particles");
    for (int b = 0; b < NBED; ++b) check(gran_set_frozen(sys, ids[b], 1), sys, "gran_set_frozen");

    FILE *energy = open_or_die(argv[1]);
    fprintf(energy, "# the demo pour (examples/c/pour.c): %d grains onto %d frozen spheres\n"
                    "# %-8s %-8s %-22s %-22s %s\n",
            NGRAIN, NBED, "step", "time", "ke_translational", "ke_rotational", "contacts");
    for (int64_t done = 0;; done += SAMPLE) {
        double ke_trans, ke_rot;
        check(gran_get_energy(sys, &ke_trans, &ke_rot), sys, "gran_get_energy");
        fprintf(energy, "%-10ld %-8.3f %-22.17g %-22.17g %lu\n", (long)gran_current_step(sys),
                gran_current_time(sys), ke_trans, ke_rot,
                (unsigned long)gran_contact_count(sys));
        if (done == EARLY_STEP) write_state(sys, argv[4]);
        if (done == nsteps) break;
        check(gran_step(sys, SAMPLE), sys, "gran_step");
    }
    fclose(energy);

    FILE *particles = open_or_die(argv[2]);
    check(gran_get_radii(sys, radius, NTOTAL), sys, "gran_get_radii");
    fprintf(particles, "# radius frozen, one particle a line in id order\n");
    for (int p = 0; p < NTOTAL; ++p) {
        int frozen;
        check(gran_get_frozen(sys, ids[p], &frozen), sys, "gran_get_frozen");
        fprintf(particles, "%.17g %d\n", radius[p], frozen);
    }
    fclose(particles);

    write_state(sys, argv[3]);
    gran_destroy(sys);
    return EXIT_SUCCESS;
}
