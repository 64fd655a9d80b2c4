/* collisions.c: head-on collisions of two equal spheres, measured, for the figures.
 *
 *   collisions restitution   gran/hooke/history, gamma_n swept: restitution and contact time
 *   collisions hertz         gran/hertz/history, undamped, impact speed swept: contact time
 *
 * Prints one row per collision, with the analytic value next to each measured one. The
 * contact time is measured from the overlap's zero crossings, interpolated linearly
 * between steps; the restitution coefficient from the relative velocity once the spheres
 * have separated. Reduced units: diameter d = 1, density rho = 1 (no gravity).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gran.h"

#define PI 3.14159265358979323846

static const double RADIUS = 0.5, DENSITY = 1.0;

static void die(const char *what) {
    fprintf(stderr, "collisions: %s\n", what);
    exit(EXIT_FAILURE);
}

static void check(gran_status st, const gran_system *sys, const char *what) {
    if (st != GRAN_OK) {
        fprintf(stderr, "collisions: %s failed (%s): %s\n", what, gran_status_string(st),
                gran_last_error(sys));
        exit(EXIT_FAILURE);
    }
}

/* Effective mass of two equal spheres: m/2. */
static double meff(void) { return 0.5 * DENSITY * 4.0 / 3.0 * PI * RADIUS * RADIUS * RADIUS; }

typedef struct {
    double contact_time; /* between the interpolated zero crossings of the overlap */
    double restitution;  /* relative speed after / before */
} outcome;

/* Spheres approaching along x at relative speed v, 3.5 steps of travel apart, so that the
 * contact begins between two steps with zero overlap. Stepped one step at a time until
 * the overlap has gone back to zero. */
static outcome collide(gran_model model, double kn, double gamma_n, double v, double dt) {
    const double lo[3] = {-5, -5, -5}, hi[3] = {5, 5, 5};
    const int periodic[3] = {0, 0, 0};
    const double gap = 3.5 * v * dt;
    const double x[6] = {-0.5 * (2 * RADIUS + gap), 0, 0, 0.5 * (2 * RADIUS + gap), 0, 0};
    const double vel[6] = {0.5 * v, 0, 0, -0.5 * v, 0, 0};
    const double radius[2] = {RADIUS, RADIUS}, density[2] = {DENSITY, DENSITY};
    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) die("gran_create failed: out of memory");
    check(gran_set_box(sys, lo, hi, periodic), sys, "gran_set_box");
    check(gran_set_timestep(sys, dt), sys, "gran_set_timestep");
    check(gran_set_pair_style(sys, model, kn, gamma_n, 0.5, 1), sys, "gran_set_pair_style");
    check(gran_add_particles(sys, 2, x, vel, NULL, radius, density, NULL), sys,
          "gran_add_particles");

    double pos[6], delta_prev = -gap, t_in = -1.0, t_out = -1.0;
    for (long step = 1; t_out < 0.0; ++step) {
        if (step > 10000000L) die("a collision never ended");
        check(gran_step(sys, 1), sys, "gran_step");
        check(gran_get_positions(sys, pos, 2), sys, "gran_get_positions");
        const double delta = 2 * RADIUS - (pos[3] - pos[0]);
        const double t_prev = (double)(step - 1) * dt;
        const double crossing = t_prev + dt * delta_prev / (delta_prev - delta);
        if (delta_prev <= 0.0 && delta > 0.0) t_in = crossing;
        if (delta_prev > 0.0 && delta <= 0.0) t_out = crossing;
        delta_prev = delta;
    }
    /* apart now, so no force acts: these are the final velocities */
    double vout[6];
    check(gran_get_velocities(sys, vout, 2), sys, "gran_get_velocities");
    gran_destroy(sys);
    outcome o = {t_out - t_in, (vout[3] - vout[0]) / v};
    return o;
}

/* Hooke: a damped oscillator in the overlap, meff delta'' = -kn delta - meff gamma_n delta',
 * so the contact lasts t_c = pi / omega, omega = sqrt(kn/meff - gamma_n^2/4), and
 * e = exp(-gamma_n t_c / 2). Each gamma_n at dt = t_c/50, the rule of docs/physics.md,
 * and at t_c/500 to show that the difference is the timestep's. Up to 150, e = 0.005:
 * nearer critical damping (174.8) the discrete contact need not end at all. */
static void restitution_sweep(void) {
    const double kn = 2000.0, v = 1.0;
    const double gamma_crit = 2.0 * sqrt(kn / meff());
    printf("# gran/hooke/history, kn = %g, two spheres d = 1, rho = 1 (meff = %.6f), "
           "v = %g\n# critical damping gamma_n = %.4f\n", kn, meff(), v, gamma_crit);
    printf("#@ kn %.17g meff %.17g\n", kn, meff()); /* for plot.py's analytic curve */
    printf("# %-9s %-14s %-14s %-14s %-14s %-14s %-14s\n", "gamma_n", "e_analytic",
           "e_dt/50", "e_dt/500", "tc_analytic", "tc_dt/50", "tc_dt/500");
    for (int k = 0; k <= 15; ++k) {
        const double gamma_n = 10.0 * k;
        const double tc = PI / sqrt(kn / meff() - 0.25 * gamma_n * gamma_n);
        const outcome coarse = collide(GRAN_HOOKE_HISTORY, kn, gamma_n, v, tc / 50.0);
        const outcome fine = collide(GRAN_HOOKE_HISTORY, kn, gamma_n, v, tc / 500.0);
        printf("%-11g %-14.8g %-14.8g %-14.8g %-14.8g %-14.8g %-14.8g\n", gamma_n,
               exp(-0.5 * gamma_n * tc), coarse.restitution, fine.restitution, tc,
               coarse.contact_time, fine.contact_time);
    }
}

/* Hertz, undamped: meff delta'' = -k delta^(3/2) with k = kn sqrt(Reff) for
 * gran/hertz/history. Energy conservation gives delta_max = (5 meff v^2 / (4 k))^(2/5)
 * and t_c = 2 (delta_max / v) int_0^1 dx / sqrt(1 - x^(5/2)) = 2.9432 delta_max / v,
 * that is t_c = 3.2180 (meff^2 / (k^2 v))^(1/5). The integral is
 * (2/5) B(2/5, 1/2) = 1.47164. dt = t_c/50 at each speed. */
static void hertz_sweep(void) {
    const double kn = 2e5, reff = RADIUS * RADIUS / (2 * RADIUS), k = kn * sqrt(reff);
    const double integral = 0.4 * tgamma(0.4) * tgamma(0.5) / tgamma(0.9);
    const double prefactor = 2.0 * integral * pow(1.25, 0.4);
    printf("# gran/hertz/history, kn = %g, gamma_n = 0, two spheres d = 1, rho = 1 "
           "(meff = %.6f, Reff = %g, k = kn sqrt(Reff) = %g), dt = t_c/50\n", kn, meff(),
           reff, k);
    printf("# t_c = %.6f (meff^2 / (k^2 v))^(1/5) = %.6f delta_max / v\n", prefactor,
           2.0 * integral);
    printf("#@ k %.17g meff %.17g prefactor %.17g\n", k, meff(), prefactor);
    printf("# %-9s %-14s %-14s %-14s %-12s\n", "v", "tc_measured", "tc_analytic",
           "e_measured", "dt");
    for (int i = 0; i <= 12; ++i) {
        const double v = 0.01 * pow(10.0, 0.25 * i); /* 0.01 to 10 */
        const double tc = prefactor * pow(meff() * meff() / (k * k * v), 0.2);
        const double dt = tc / 50.0;
        const outcome o = collide(GRAN_HERTZ_HISTORY, kn, 0.0, v, dt);
        printf("%-11.6g %-14.8g %-14.8g %-14.8g %-12.6g\n", v, o.contact_time, tc,
               o.restitution, dt);
    }
}

int main(int argc, char **argv) {
    if (argc == 2 && strcmp(argv[1], "restitution") == 0)
        restitution_sweep();
    else if (argc == 2 && strcmp(argv[1], "hertz") == 0)
        hertz_sweep();
    else {
        fprintf(stderr, "usage: collisions restitution|hertz\n");
        return EXIT_FAILURE;
    }
    return EXIT_SUCCESS;
}
