/* libFuzzer target: the bytes are decoded into a sequence of C API calls with arbitrary
 * arguments (NaN, infinities, huge and negative values, unknown ids, short buffers), made
 * on one system. Every call must return a status and leave a usable system; the system
 * must still report itself consistently afterwards. */
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "gran.h"

typedef struct {
    const uint8_t *at, *end;
} input;

static uint8_t byte(input *in) { return in->at < in->end ? *in->at++ : 0; }

/* A double: mostly from a table of values that find edges, sometimes raw bits. */
static double real(input *in) {
    static const double table[] = {0.0, 1.0, -1.0, 0.5, 2.0, 10.0, 1e-3, 1e-12, 1e6, 1e300, -1e300,
                                   INFINITY, -INFINITY, NAN, 0.1, 3.0, 5.0, 1e4, 2e5, 50.0};
    const uint8_t b = byte(in);
    if (b < 200) return table[b % (sizeof table / sizeof table[0])];
    double raw = 0.0;
    for (size_t k = 0; k < sizeof raw; ++k) ((uint8_t *)&raw)[k] = byte(in);
    return raw;
}

static int64_t integer(input *in) {
    const uint8_t b = byte(in);
    if (b < 128) return (int64_t)(b % 16) - 2; /* small, and -2, -1 */
    if (b < 192) return INT64_MAX - (b % 4);
    return INT64_MIN + (b % 4);
}

static void reals(input *in, double *out, size_t n) {
    for (size_t k = 0; k < n; ++k) out[k] = real(in);
}

/* Room for every particle the calls below can add (64 calls, at most 31 each), so that
   buffers of the right size can be passed. */
enum { MAX_N = 64 * 32 };

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    input in = {data, data + size};
    gran_system *sys = NULL;
    if (gran_create(&sys) != GRAN_OK) return 0;
    static double a[6 * MAX_N], b[6 * MAX_N], c[MAX_N], d[MAX_N];
    static int64_t ids[MAX_N];
    static int32_t types[MAX_N];
    static gran_contact contacts[8];
    for (int call = 0; call < 64 && in.at < in.end; ++call) {
        const size_t count = gran_count(sys);
        /* a buffer size that is right, one short, or zero */
        const uint8_t pick = byte(&in);
        const size_t n = pick % 3 == 0 ? count : pick % 3 == 1 ? (count ? count - 1 : 0) : (size_t)(pick % MAX_N);
        const size_t cap = n > MAX_N ? MAX_N : n;
        int periodic[3] = {byte(&in) % 3, byte(&in) % 2, byte(&in) % 2};
        int out_int = 0;
        size_t out_size = 0;
        gran_energy e;
        switch (byte(&in) % 36) {
        case 0: reals(&in, a, 6); gran_set_box(sys, a, a + 3, periodic); break;
        case 1: gran_set_timestep(sys, real(&in)); break;
        case 2: reals(&in, a, 3); gran_set_gravity(sys, a); break;
        case 3: gran_set_skin(sys, real(&in)); break;
        case 4: gran_set_pair_style(sys, (gran_model)(integer(&in)), real(&in), real(&in), real(&in), (int)integer(&in)); break;
        case 5: gran_set_tangential(sys, real(&in), real(&in)); break;
        case 6: gran_set_limit_damping(sys, (int)integer(&in)); break;
        case 7: {
            const size_t k = byte(&in) % 8;
            reals(&in, a, 3 * k);
            reals(&in, b, 3 * k);
            reals(&in, c, k);
            reals(&in, d, k);
            gran_add_particles(sys, k, a, byte(&in) % 2 ? b : NULL, NULL, c, d, ids);
            break;
        }
        case 8: gran_set_frozen(sys, integer(&in), (int)integer(&in)); break;
        case 9: reals(&in, a, 3 * cap); gran_set_positions(sys, a, n); break;
        case 10: reals(&in, a, 3 * cap); gran_set_velocities(sys, a, n); break;
        case 11: reals(&in, a, 3 * cap); gran_set_omegas(sys, a, n); break;
        case 12: gran_step(sys, integer(&in) % 20); break;
        case 13: gran_get_positions(sys, a, cap); gran_get_velocities(sys, a, cap); gran_get_forces(sys, a, cap); break;
        case 14: gran_get_ids(sys, ids, cap); gran_get_images(sys, (int32_t *)a, cap); break;
        case 15: gran_add_wall_plane(sys, (int)integer(&in), real(&in), (int)integer(&in), &out_int); break;
        case 16: gran_add_wall_cylinder(sys, (int)integer(&in), real(&in), real(&in), real(&in), &out_int); break;
        case 17: gran_set_wall_pair_style(sys, (int)integer(&in), (gran_model)integer(&in), real(&in), real(&in), real(&in), (int)integer(&in)); break;
        case 18: gran_set_wall_wiggle(sys, (int)integer(&in), (int)integer(&in), real(&in), real(&in)); break;
        case 19: gran_set_wall_shear(sys, (int)integer(&in), (int)integer(&in), real(&in)); break;
        case 20: gran_get_wall_force(sys, (int)integer(&in), a); gran_get_wall_motion(sys, (int)integer(&in), a, b); break;
        case 21: reals(&in, a, 6); reals(&in, b, 3);
            gran_insert_random(sys, a, a + 3, byte(&in) % 32, real(&in), real(&in), real(&in), b, byte(&in), ids, &out_size);
            break;
        case 22: ids[0] = integer(&in); ids[1] = integer(&in); gran_remove_particles(sys, byte(&in) % 3, ids); break;
        case 23: reals(&in, a, 6); gran_remove_in_region(sys, a, a + 3, &out_size); break;
        case 24: for (size_t k = 0; k < cap; ++k) types[k] = (int32_t)integer(&in);
            gran_set_types(sys, types, n); gran_set_frozen_type(sys, (int32_t)integer(&in), byte(&in) % 2); break;
        case 25: reals(&in, a, 3 * cap); reals(&in, b, 3 * cap); gran_set_external(sys, a, byte(&in) % 2 ? b : NULL, n); break;
        case 26: gran_clear_external(sys); gran_add_forces(sys, a, b, n); break;
        case 27: gran_track_contacts(sys, (int)integer(&in)); break;
        case 28: gran_get_contacts(sys, contacts, byte(&in) % 9, &out_size); gran_get_contacts(sys, NULL, 0, &out_size); break;
        case 29: reals(&in, a, 3); gran_set_contact_history(sys, integer(&in), integer(&in), a);
            gran_get_contact_history(sys, integer(&in), integer(&in), a); break;
        case 30: reals(&in, a, 3); gran_set_wall_contact_history(sys, integer(&in), (int)integer(&in), a);
            gran_get_wall_contact_history(sys, integer(&in), (int)integer(&in), a); break;
        case 31: gran_get_energy_budget(sys, &e); gran_get_stress(sys, a); gran_get_energy(sys, a, b); break;
        case 32: gran_set_wall_tangential(sys, (int)integer(&in), real(&in), real(&in)); break;
        case 33: gran_get_types(sys, types, cap); gran_get_radii(sys, c, cap); gran_get_masses(sys, d, cap); break;
        case 34: { /* a round trip through a checkpoint replaces the system */
            size_t bytes = 0;
            if (gran_save_buffer(sys, NULL, 0, &bytes) != GRAN_OK) break;
            void *copy = malloc(bytes);
            gran_system *loaded = NULL;
            if (copy && gran_save_buffer(sys, copy, bytes, &bytes) == GRAN_OK &&
                gran_load_buffer(copy, bytes, &loaded) != GRAN_OK) {
                fprintf(stderr, "own checkpoint refused: %s\n", gran_last_error(loaded));
                abort(); /* a system's own checkpoint always loads */
            }
            free(copy);
            if (loaded) {
                gran_destroy(sys);
                sys = loaded;
            }
            break;
        }
        default: gran_model_from_name((const char *)"gran/hooke", (gran_model *)&out_int); break;
        }
        /* whatever happened, the system answers for itself */
        if (strlen(gran_last_error(sys)) > 4096) abort();
        if (gran_count(sys) > MAX_N) abort();
    }
    gran_destroy(sys);
    return 0;
}
