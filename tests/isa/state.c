/* The ISA check (make isa-check): steps dense scenes for every contact law and writes
 * their checkpoints to stdout. The Makefile links it against the library with its
 * vector-lane loops (src/lanes.cpp) built for one instruction set at a time; the
 * outputs must be the same to the byte. Prints nothing, and exits 0, where the CPU
 * lacks the instruction set it was built for (GRAN_LANES_ISA). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "gran.h"

static void check(gran_status st, const gran_system *sys, const char *what) {
    if (st == GRAN_OK) return;
    fprintf(stderr, "%s: %s\n", what, gran_last_error(sys));
    exit(1);
}

static double uniform(uint64_t *state) { /* splitmix64 */
    uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

enum { NX = 10, NY = 10, NZ = 8, N = NX * NY * NZ, STEPS = 400 };

/* A polydisperse lattice falling on a floor in a box periodic in x and y, with one
 * frozen particle, and either held external forces (variant 0) or limit_damping, a
 * tangential law of its own and a frozen bottom layer (variant 1, whose frozen pairs the
 * neighbor search leaves out): every branch of the contact law is taken. With
 * the floor, the second kick adds no field. Variant 2 has no floor and no external forces,
 * so that the second kick adds gravity, and 5 particles fewer on 3 threads, so that each
 * thread's particles end in a part group of 8 (the AVX-512 Verlet loops take groups of
 * 8, the scalar loops the rest); its box is periodic in z too, so that the neighbor
 * search's fast axis (the one of fewest cells, x) wraps, and the AVX-512 search's strips
 * of cells along it are cut at the wrap. Variant 3 is variant 2 with held external forces,
 * which the second kick then adds too. */
static void run(gran_model model, int variant) {
    static double x[3 * N], v[3 * N], w[3 * N], r[N], rho[N], fext[3 * N], text[3 * N];
    const double lo[3] = {0, 0, 0}, hi[3] = {NX, NY, 12}, g[3] = {0.3, 0.1, -9.81};
    const int on_floor = variant < 2, external = variant == 0 || variant == 3;
    const int periodic[3] = {1, 1, !on_floor};
    uint64_t seed = 7 + (uint64_t)model;
    for (size_t i = 0; i < N; ++i) {
        const size_t c[3] = {i % NX, (i / NX) % NY, i / (NX * NY)};
        for (int d = 0; d < 3; ++d) {
            x[3 * i + d] = c[d] * (d == 2 ? 0.97 : 1.0) + 0.5 + 0.1 * (uniform(&seed) - 0.5);
            v[3 * i + d] = uniform(&seed) - 0.5;
            w[3 * i + d] = 8.0 * (uniform(&seed) - 0.5);
            fext[3 * i + d] = uniform(&seed) - 0.5;
            text[3 * i + d] = 0.1 * (uniform(&seed) - 0.5);
        }
        r[i] = 0.45 + 0.1 * uniform(&seed);
        rho[i] = 1.0 + 0.5 * uniform(&seed);
    }
    gran_system *sys = NULL;
    check(gran_create(&sys), NULL, "create");
    check(gran_set_box(sys, lo, hi, periodic), sys, "box");
    check(gran_set_timestep(sys, 5e-5), sys, "timestep");
    check(gran_set_skin(sys, 0.1), sys, "skin");
    check(gran_set_pair_style(sys, model, 2e5, 40.0, 0.5, 1), sys, "pair style");
    if (variant) {
        check(gran_set_limit_damping(sys, 1), sys, "limit_damping");
        check(gran_set_tangential(sys, 0.4 * 2e5, 25.0), sys, "tangential");
    }
    check(gran_set_gravity(sys, g), sys, "gravity");
    const size_t n = on_floor ? N : N - 5;
    check(gran_add_particles(sys, n, x, v, w, r, rho, NULL), sys, "add");
    check(gran_set_frozen(sys, 7, 1), sys, "frozen");
    for (int64_t id = 0; variant == 1 && id < NX * NY; ++id) check(gran_set_frozen(sys, id, 1), sys, "frozen");
    if (external) check(gran_set_external(sys, fext, text, n), sys, "external");
    int id = -1;
    if (on_floor) check(gran_add_wall_plane(sys, 2, 0.0, +1, &id), sys, "wall");
    else check(gran_set_threads(sys, 3), sys, "threads");
    check(gran_step(sys, STEPS), sys, "step");
    size_t size = 0;
    check(gran_save_buffer(sys, NULL, 0, &size), sys, "size");
    void *bytes = malloc(size);
    check(gran_save_buffer(sys, bytes, size, &size), sys, "save");
    fwrite(bytes, 1, size, stdout);
    free(bytes);
    gran_destroy(sys);
}

int main(void) {
#if defined(GRAN_LANES_ISA) && defined(__x86_64__) && defined(__GNUC__)
    __builtin_cpu_init();
    if (!__builtin_cpu_supports(GRAN_LANES_ISA)) return 0;
#endif
    const gran_model models[4] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY, GRAN_HERTZIAN};
    for (int m = 0; m < 4; ++m)
        for (int variant = 0; variant < 4; ++variant) run(models[m], variant);
    return 0;
}
