/* Soak: 10,000 grains poured onto a floor under tilted gravity and let land for 3000
 * steps, then run 5000 steps more (50 million particle-steps) twice: straight through,
 * and with a checkpoint saved and the system replaced by its reload every 250 steps (to
 * memory, and every fourth time to a file). The two must end bit for bit the same, and
 * memory must stay flat: the resident set after the last reload may exceed that after
 * the first by at most 10%. `make soak`; not part of the regular suite. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "gran.h"

enum { GRAINS = 10000, LANDING = 3000, STEPS = 5000, EVERY = 250 };

static void check(gran_status st, const gran_system *sys, const char *what) {
    if (st == GRAN_OK) return;
    fprintf(stderr, "%s: %s: %s\n", what, gran_status_string(st), gran_last_error(sys));
    exit(1);
}

static double resident_mib(void) {
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    double kib = 0.0;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0) kib = atof(line + 6);
    if (f) fclose(f);
    return kib / 1024.0;
}

static gran_system *pour(void) {
    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) exit(1);
    const double lo[3] = {0, 0, 0}, hi[3] = {40, 40, 30}, g[3] = {0.3, 0.0, -1.0};
    const double region_lo[3] = {0, 0, 0.5}, region_hi[3] = {40, 40, 29.5}, v[3] = {0, 0, -1};
    const int periodic[3] = {1, 1, 0};
    size_t inserted = 0;
    check(gran_set_box(sys, lo, hi, periodic), sys, "box");
    check(gran_set_timestep(sys, 1e-4), sys, "timestep");
    check(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 2e5, 50.0, 0.5, 1), sys, "pair style");
    check(gran_set_gravity(sys, g), sys, "gravity");
    check(gran_add_wall_plane(sys, 2, 0.0, 1, NULL), sys, "floor");
    check(gran_insert_random(sys, region_lo, region_hi, GRAINS, 0.45, 0.5, 1.0, v, 1, NULL, &inserted),
          sys, "pour");
    check(gran_track_contacts(sys, 1), sys, "tracking");
    return sys;
}

/* Replace *sys by the system loaded from its checkpoint. */
static void reload(gran_system **sys, int through_file) {
    gran_system *loaded = NULL;
    if (through_file) {
        check(gran_save(*sys, "build/bench/soak.ckpt"), *sys, "save");
        check(gran_load("build/bench/soak.ckpt", &loaded), loaded, "load");
    } else {
        size_t size = 0;
        check(gran_save_buffer(*sys, NULL, 0, &size), *sys, "size");
        void *bytes = malloc(size);
        check(gran_save_buffer(*sys, bytes, size, &size), *sys, "save");
        check(gran_load_buffer(bytes, size, &loaded), loaded, "load");
        free(bytes);
    }
    gran_destroy(*sys);
    *sys = loaded;
}

static int same(const gran_system *a, const gran_system *b) {
    const size_t n = gran_count(a);
    double *x = malloc(3 * n * sizeof *x), *y = malloc(3 * n * sizeof *y);
    gran_status (*const get[])(const gran_system *, double *, size_t) = {
        gran_get_positions, gran_get_velocities, gran_get_omegas, gran_get_forces, gran_get_torques};
    int equal = n == gran_count(b) && gran_current_step(a) == gran_current_step(b);
    for (size_t k = 0; equal && k < sizeof get / sizeof get[0]; ++k) {
        get[k](a, x, n);
        get[k](b, y, n);
        equal = memcmp(x, y, 3 * n * sizeof *x) == 0;
    }
    gran_energy ea, eb;
    equal = equal && gran_get_energy_budget(a, &ea) == GRAN_OK &&
            gran_get_energy_budget(b, &eb) == GRAN_OK && memcmp(&ea, &eb, sizeof ea) == 0;
    free(x);
    free(y);
    return equal;
}

int main(void) {
#ifdef __GLIBC__
    mallopt(M_MMAP_THRESHOLD, 64 * 1024); /* as in chute.c: freed large blocks go back */
#endif
    gran_system *straight = pour(), *reloaded = pour();
    check(gran_step(straight, LANDING + STEPS), straight, "straight run");
    check(gran_step(reloaded, LANDING), reloaded, "landing");
    double first = 0.0, last = 0.0;
    for (int block = 0; block < STEPS / EVERY; ++block) {
        check(gran_step(reloaded, EVERY), reloaded, "reloaded run");
        reload(&reloaded, block % 4 == 3);
        if (block == 0) first = resident_mib();
        last = resident_mib();
    }
    const int equal = same(straight, reloaded);
    printf("soak: %d grains, %d steps after %d of landing (%.0f million particle-steps), %d reloads\n",
           GRAINS, STEPS, LANDING, GRAINS * (double)STEPS / 1e6, STEPS / EVERY);
    printf("  resident set after the first reload %.1f MiB, after the last %.1f MiB\n", first, last);
    printf("  end state with reloads %s the straight run's\n",
           equal ? "is bit for bit" : "DIFFERS from");
    gran_destroy(straight);
    gran_destroy(reloaded);
    return equal && last <= 1.10 * first ? 0 : 1;
}
