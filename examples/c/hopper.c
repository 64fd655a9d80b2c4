/* hopper.c: a flat-bottomed silo drains through a slot in its floor.
 *
 * The floor is a layer of frozen spheres (type 1, frozen with gran_set_frozen_type); two
 * plane walls close the silo in x, and it is periodic in y. Grains are poured in with
 * gran_insert_random in a few batches and left to settle. Then the outlet is opened: the
 * floor spheres across a slot are removed with gran_remove_in_region, and every few steps
 * the grains that have fallen below an outlet plane under the floor are removed as well.
 * The program prints the discharge rate (grains removed per unit time) as the silo drains.
 * Unlike a liquid's, a granular discharge rate hardly depends on the fill height (the
 * Beverloo law), so it stays about constant until the silo is nearly empty; the grains on
 * either side of the slot, below the angle of repose, never leave.
 * Reduced units: grain diameter about 1, density 1, gravity 1.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "gran.h"

/* On failure, print what libgran says, clean up and leave main() with an error. */
#define CHECK(call)                                                                     \
    do {                                                                                \
        gran_status st_ = (call);                                                       \
        if (st_ != GRAN_OK) {                                                           \
            fprintf(stderr, "hopper: %s failed (%s): %s\n", #call,                      \
                    gran_status_string(st_), gran_last_error(sys));                     \
            gran_destroy(sys);                                                          \
            return EXIT_FAILURE;                                                        \
        }                                                                               \
    } while (0)

#define W 12        /* silo width (x), in floor spheres */
#define D 4         /* silo depth (y, periodic), in floor spheres */
#define NFLOOR (W * D)
#define BATCHES 3   /* pours */
#define BATCH 250   /* grains asked for in each */
#define MAX_ROWS 30 /* of the discharge table */

int main(void) {
    /* contact law (LAMMPS: pair_style gran/hooke/history 2000 NULL 50 NULL 0.5 1) */
    const double kn = 2000.0, gamma_n = 50.0, xmu = 0.5;
    const double dt = 5e-4, skin = 0.1;
    const double gravity[3] = {0.0, 0.0, -1.0};
    const double height = 24.0;
    const double lo[3] = {0.0, 0.0, -5.0}, hi[3] = {W, D, height};
    const int periodic[3] = {0, 1, 0};
    const double rmin = 0.45, rmax = 0.55, density = 1.0;
    const double slot = 5.0;       /* outlet width: floor spheres with x in [3.5, 8.5) go */
    const double outlet_z = -3.0;  /* grains whose centers fall below this plane leave */
    const int64_t settle_steps = 12000, remove_every = 250, row_steps = 4000;
    const double row_time = row_steps * dt;

    static double x[3 * NFLOOR], radius[NFLOOR], rho[NFLOOR];
    static int32_t type[NFLOOR];
    for (int i = 0; i < W; ++i)
        for (int j = 0; j < D; ++j) {
            const int k = i * D + j;
            x[3 * k + 0] = i + 0.5;
            x[3 * k + 1] = j + 0.5;
            x[3 * k + 2] = 0.0;
            radius[k] = 0.5;
            rho[k] = density;
            type[k] = 1;
        }

    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) {
        fprintf(stderr, "hopper: gran_create failed: out of memory\n");
        return EXIT_FAILURE;
    }
    CHECK(gran_set_box(sys, lo, hi, periodic));
    CHECK(gran_set_timestep(sys, dt));
    CHECK(gran_set_skin(sys, skin));
    CHECK(gran_set_gravity(sys, gravity));
    CHECK(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, kn, gamma_n, xmu, 1));
    CHECK(gran_add_wall_plane(sys, 0, 0.0, +1, NULL));
    CHECK(gran_add_wall_plane(sys, 0, W, -1, NULL));
    /* the floor: a square layer of touching spheres, too tight for a grain to pass */
    CHECK(gran_add_particles(sys, NFLOOR, x, NULL, NULL, radius, rho, NULL));
    CHECK(gran_set_types(sys, type, NFLOOR));
    CHECK(gran_set_frozen_type(sys, 1, 1));

    printf("libgran %s: a %d x %d silo (periodic in y) on a floor of %d frozen spheres\n",
           gran_version_string(), W, D, NFLOOR);

    /* pour: each batch into the space above the floor, falling, then settling */
    const double pour_lo[3] = {0.0, 0.0, 2.0}, pour_hi[3] = {W, D, height};
    const double down[3] = {0.0, 0.0, -1.0};
    for (int b = 0; b < BATCHES; ++b) {
        size_t inserted = 0;
        CHECK(gran_insert_random(sys, pour_lo, pour_hi, BATCH, rmin, rmax, density, down,
                                 (uint64_t)(b + 1), NULL, &inserted));
        CHECK(gran_step(sys, settle_steps));
        double ke_trans, ke_rot;
        CHECK(gran_get_energy(sys, &ke_trans, &ke_rot));
        printf("pour %d: %lu grains inserted, settled for t = %g to kinetic energy %.3g\n",
               b + 1, (unsigned long)inserted, settle_steps * dt, ke_trans + ke_rot);
    }
    const size_t grains = gran_count(sys) - NFLOOR;

    /* open the outlet: the floor spheres whose centers lie across the slot go */
    const double slot_lo[3] = {0.5 * (W - slot), 0.0, -0.25};
    const double slot_hi[3] = {0.5 * (W + slot), D, 0.25};
    size_t opened = 0;
    CHECK(gran_remove_in_region(sys, slot_lo, slot_hi, &opened));
    printf("\n%lu grains settled; outlet opened: %lu floor spheres removed, a slot %g wide\n",
           (unsigned long)grains, (unsigned long)opened, slot);
    printf("grains below z = %g leave, checked every %ld steps\n\n", outlet_z,
           (long)remove_every);

    /* the outlet region: everything below the plane (far below the box too, since
     * particles that leave a non-periodic box are still simulated) */
    const double out_lo[3] = {lo[0] - 100.0, lo[1], lo[2] - 1000.0};
    const double out_hi[3] = {hi[0] + 100.0, hi[1], outlet_z};
    double rate[MAX_ROWS], remaining[MAX_ROWS];
    size_t total = 0;
    int rows = 0;
    printf("%8s %8s %14s %14s\n", "time", "removed", "rate (1/time)", "grains left");
    while (rows < MAX_ROWS) {
        size_t removed_row = 0;
        for (int64_t s = 0; s < row_steps; s += remove_every) {
            size_t removed = 0;
            CHECK(gran_step(sys, remove_every));
            CHECK(gran_remove_in_region(sys, out_lo, out_hi, &removed));
            removed_row += removed;
        }
        total += removed_row;
        rate[rows] = removed_row / row_time;
        remaining[rows] = (double)(grains - total);
        printf("%8.1f %8lu %14.2f %14lu\n", (rows + 1) * row_time,
               (unsigned long)removed_row, rate[rows], (unsigned long)(grains - total));
        ++rows;
        /* the flow has (all but) stopped: fewer than 1% of the grains in a row */
        if (total > 0 && 100 * removed_row < grains) break;
    }

    /* the steady rate: rows that started with between 90% and 30% of the grains left */
    double steady = 0.0;
    int steady_rows = 0;
    for (int r = 0; r < rows; ++r) {
        const double before = r == 0 ? (double)grains : remaining[r - 1];
        if (before <= 0.9 * grains && before >= 0.3 * grains) {
            steady += rate[r];
            ++steady_rows;
        }
    }
    printf("\ndischarged %lu of %lu grains in t = %g; steady rate %.1f grains per unit time "
           "(mean of %d rows); %lu left on either side of the outlet\n",
           (unsigned long)total, (unsigned long)grains, rows * row_time,
           steady_rows ? steady / steady_rows : 0.0, steady_rows,
           (unsigned long)(grains - total));
    gran_destroy(sys);
    return EXIT_SUCCESS;
}
