/* drum.c: a rotating drum, partly filled, and its dynamic angle of repose.
 *
 * A cylinder wall along x (gravity along -z) with plane end caps is filled to a bit under
 * half with gran_insert_random in a few batches, then turned with gran_set_wall_shear at
 * a Froude number Fr = omega^2 R / g = 0.01, in the rolling regime: the bed turns with the
 * drum and its surface settles at a steady tilt, with grains rolling down a thin layer on
 * top.
 * The tilt is measured two ways:
 * - from the center of mass: for a flat surface, the bed is a circular segment whose
 *   center of mass lies on the radius perpendicular to the surface, so the angle of that
 *   radius from the downward vertical is the surface's angle;
 * - from a straight-line fit of the free surface: the highest grain top in each of a few
 *   bins across the middle of the drum.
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
            fprintf(stderr, "drum: %s failed (%s): %s\n", #call, gran_status_string(st_), \
                    gran_last_error(sys));                                              \
            free(x);                                                                    \
            free(radius);                                                               \
            gran_destroy(sys);                                                          \
            return EXIT_FAILURE;                                                        \
        }                                                                               \
    } while (0)

#define PI 3.14159265358979323846
#define BATCHES 3 /* pours */
#define BATCH 80  /* grains asked for in each */
#define BINS 6    /* surface bins, 1 wide, across the middle of the drum */
#define ROWS 12   /* of the measurement table */

/* The bed's angle from its center of mass, and from a line fit of its surface, in
 * degrees; positive when the surface rises toward +y. */
static void repose_angles(const double *x, const double *radius, size_t n, double *com,
                          double *fit) {
    double ycom = 0.0, zcom = 0.0, top[BINS];
    for (int b = 0; b < BINS; ++b) top[b] = -1e300;
    for (size_t i = 0; i < n; ++i) {
        const double y = x[3 * i + 1], z = x[3 * i + 2];
        ycom += y / (double)n;
        zcom += z / (double)n;
        const int b = (int)floor(y + 0.5 * BINS);
        if (b >= 0 && b < BINS && z + radius[i] > top[b]) top[b] = z + radius[i];
    }
    *com = atan2(ycom, -zcom) * 180.0 / PI;
    /* least squares z = a + s y over the bin centers */
    double sy = 0.0, sz = 0.0, syy = 0.0, syz = 0.0;
    for (int b = 0; b < BINS; ++b) {
        const double y = b + 0.5 - 0.5 * BINS;
        sy += y;
        sz += top[b];
        syy += y * y;
        syz += y * top[b];
    }
    *fit = atan((BINS * syz - sy * sz) / (BINS * syy - sy * sy)) * 180.0 / PI;
}

int main(void) {
    /* contact law (LAMMPS: pair_style gran/hooke/history 2000 NULL 50 NULL 0.5 1) */
    const double kn = 2000.0, gamma_n = 50.0, xmu = 0.5, wall_xmu = 1.0;
    const double dt = 5e-4, skin = 0.1;
    const double gravity[3] = {0.0, 0.0, -1.0};
    const double R = 6.0, L = 4.0; /* drum radius; length along its axis, x */
    const double lo[3] = {0.0, -R - 0.5, -R - 0.5}, hi[3] = {L, R + 0.5, R + 0.5};
    const int periodic[3] = {0, 0, 0};
    const double rmin = 0.45, rmax = 0.55, density = 1.0;
    const double froude = 0.01;
    const double omega = sqrt(froude * -gravity[2] / R), speed = omega * R;
    const double revolution = 2.0 * PI / omega;
    const int64_t settle_steps = 10000;
    /* a quarter turn to reach the steady state, then half a turn measured */
    const int64_t spinup_steps = (int64_t)(0.25 * revolution / dt);
    const int64_t row_steps = (int64_t)(0.5 * revolution / dt / ROWS);

    double *x = NULL, *radius = NULL;
    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) {
        fprintf(stderr, "drum: gran_create failed: out of memory\n");
        return EXIT_FAILURE;
    }
    int drum;
    CHECK(gran_set_box(sys, lo, hi, periodic));
    CHECK(gran_set_timestep(sys, dt));
    CHECK(gran_set_skin(sys, skin));
    CHECK(gran_set_gravity(sys, gravity));
    CHECK(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, kn, gamma_n, xmu, 1));
    CHECK(gran_add_wall_cylinder(sys, 0, 0.0, 0.0, R, &drum));
    /* a rougher drum wall, so that the bed turns with it rather than slides */
    CHECK(gran_set_wall_pair_style(sys, drum, GRAN_HOOKE_HISTORY, kn, gamma_n, wall_xmu, 1));
    CHECK(gran_add_wall_plane(sys, 0, 0.0, +1, NULL));
    CHECK(gran_add_wall_plane(sys, 0, L, -1, NULL));

    printf("libgran %s: a drum of radius %g and length %g, turning at Fr = %g "
           "(omega = %.4f, a turn in t = %.1f = %.0f steps)\n",
           gran_version_string(), R, L, froude, omega, revolution, revolution / dt);

    /* fill: each batch into the upper part of the drum (insertion keeps inside the
     * cylinder and clear of the grains already there), falling, then settling */
    const double fill_lo[3] = {0.0, -R, -1.0}, fill_hi[3] = {L, R, R};
    for (int b = 0; b < BATCHES; ++b) {
        size_t inserted = 0;
        CHECK(gran_insert_random(sys, fill_lo, fill_hi, BATCH, rmin, rmax, density, NULL,
                                 (uint64_t)(b + 1), NULL, &inserted));
        CHECK(gran_step(sys, settle_steps));
        printf("fill %d: %lu grains inserted and settled\n", b + 1, (unsigned long)inserted);
    }
    const size_t n = gran_count(sys);
    x = malloc(3 * n * sizeof *x);
    radius = malloc(n * sizeof *radius);
    if (!x || !radius) {
        fprintf(stderr, "drum: out of memory\n");
        free(x);
        free(radius);
        gran_destroy(sys);
        return EXIT_FAILURE;
    }
    CHECK(gran_get_radii(sys, radius, n));
    double solid = 0.0;
    for (size_t i = 0; i < n; ++i) solid += 4.0 / 3.0 * PI * pow(radius[i], 3.0);
    printf("%lu grains, %.0f%% of the drum's volume as solid\n\n", (unsigned long)n,
           100.0 * solid / (PI * R * R * L));

    /* turn: counterclockwise about +x, so the bed is carried up toward +y */
    CHECK(gran_set_wall_shear(sys, drum, 0, speed));
    CHECK(gran_step(sys, spinup_steps));
    printf("spun up for a quarter turn; then every 1/%d of a turn:\n", 2 * ROWS);
    printf("%8s %10s %12s %12s %15s\n", "time", "turns", "angle (com)", "angle (fit)",
           "kinetic energy");

    double sum_com = 0.0, sum_com2 = 0.0, sum_fit = 0.0;
    for (int row = 0; row < ROWS; ++row) {
        double com, fit, ke_trans, ke_rot;
        CHECK(gran_step(sys, row_steps));
        CHECK(gran_get_positions(sys, x, n));
        CHECK(gran_get_energy(sys, &ke_trans, &ke_rot));
        repose_angles(x, radius, n, &com, &fit);
        sum_com += com;
        sum_com2 += com * com;
        sum_fit += fit;
        printf("%8.1f %10.3f %12.1f %12.1f %15.4g\n", gran_current_time(sys),
               (gran_current_time(sys) - BATCHES * settle_steps * dt) / revolution, com, fit,
               ke_trans + ke_rot);
    }
    const double mean = sum_com / ROWS;
    const double spread = sqrt(fmax(0.0, sum_com2 / ROWS - mean * mean));
    printf("\ndynamic angle of repose: %.1f degrees from the center of mass (+- %.1f over "
           "half a turn), %.1f from the surface fit\n",
           mean, spread, sum_fit / ROWS);
    free(x);
    free(radius);
    gran_destroy(sys);
    return EXIT_SUCCESS;
}
