/* libFuzzer target: gran_read_lammps_data on arbitrary text, into a fresh system and into
 * one that already has a box and particles. It must return a status, never crash or leak,
 * and add nothing when it fails; what it reads must step and write back out as a dump. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "gran.h"

static void read_into(gran_system *sys, const char *path) {
    const size_t before = gran_count(sys);
    size_t added = 0;
    if (gran_read_lammps_data(sys, path, &added) != GRAN_OK) {
        if (gran_count(sys) != before) abort(); /* a failed read adds nothing */
        return;
    }
    if (gran_count(sys) != before + added) abort();
    if (gran_set_timestep(sys, 1e-4) == GRAN_OK &&
        gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 2e5, 50.0, 0.5, 1) == GRAN_OK)
        gran_step(sys, 2);
    char dump[64];
    snprintf(dump, sizeof dump, "fuzz-%ld.dump", (long)getpid());
    gran_write_lammps_dump(sys, dump, 0);
    unlink(dump);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    char path[64];
    snprintf(path, sizeof path, "fuzz-%ld.data", (long)getpid());
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    fwrite(data, 1, size, f);
    fclose(f);
    gran_system *fresh = NULL, *used = NULL;
    if (gran_create(&fresh) == GRAN_OK) read_into(fresh, path);
    if (gran_create(&used) == GRAN_OK) {
        const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10}, x[3] = {5, 5, 5}, r = 0.5, rho = 1;
        const int periodic[3] = {1, 0, 0};
        gran_set_box(used, lo, hi, periodic);
        gran_add_particles(used, 1, x, NULL, NULL, &r, &rho, NULL);
        read_into(used, path);
    }
    gran_destroy(fresh);
    gran_destroy(used);
    unlink(path);
    return 0;
}
