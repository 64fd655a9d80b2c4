/* Memory that a system takes for a while (a setup's reordering of the particles and
 * their contact history, the copies of forces it keeps in case the step is refused, a
 * build's bins) goes back to the kernel once freed, rather than staying resident in the
 * allocator's heap: glibc keeps freed blocks below its mmap threshold, which it raises
 * after each large free, and so held 55 bytes per particle of them in the scene below
 * (the bench's 1M bed: 50 after its reordering of step 1000). Read from /proc and
 * glibc's mallinfo2(), so only where glibc's malloc serves the process as it is by
 * default: skipped elsewhere, under Valgrind and the sanitizers (GRAN_TEST_QUICK, whose
 * own memory would be read), with another allocator preloaded, and with glibc's
 * perturbation of freed memory (which writes them all). */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "gran.h"
#include "support.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define UNDER_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define UNDER_SANITIZER 1
#endif

#if defined(__linux__) && defined(__GLIBC__) && (__GLIBC__ > 2 || __GLIBC_MINOR__ >= 33) && \
    !defined(UNDER_SANITIZER)
#define HAVE_MALLINFO2 1
#include <malloc.h>
#include <string.h>
#include <sys/prctl.h>
#include <unistd.h>

/* Memory the allocations use, in bytes, as glibc counts it. */
static double in_use(void) {
    const struct mallinfo2 m = mallinfo2();
    return (double)(m.uordblks + m.hblkhd);
}

/* What the process holds resident beyond what its allocations use, in bytes. */
static double resident_unused(void) {
    FILE *f = fopen("/proc/self/statm", "r");
    assert_non_null(f);
    unsigned long size = 0, resident = 0;
    const int read = fscanf(f, "%lu %lu", &size, &resident);
    fclose(f);
    assert_int_equal(read, 2);
    return (double)resident * (double)sysconf(_SC_PAGESIZE) - in_use();
}

/* Whether glibc's malloc perturbs freed memory (writing it all) in this process. */
static int perturbed(void) {
    const char *tunables = getenv("GLIBC_TUNABLES");
    return getenv("MALLOC_PERTURB_") != NULL || (tunables && strstr(tunables, "perturb"));
}
#endif

#if defined(HAVE_MALLINFO2)
/* A periodic lattice of 294,912 spheres pressed together, with a skin that lists each
 * particle's next-nearest neighbours too (nine listed pairs a particle, three touching,
 * as in a bed), large enough that the arrays the library takes and frees per pair, and
 * the copies of forces, are above a MiB. */
enum { NX = 64, NY = 64, NZ = 72, N = NX * NY * NZ };
static gran_system *pressed_lattice(void) {
    const double spacing = 0.98, lo[3] = {0, 0, 0}, hi[3] = {NX * spacing, NY * spacing, NZ * spacing};
    static const int periodic[3] = {1, 1, 1};
    gran_system *sys = make_system(lo, hi, periodic, 1e-4, GRAN_HOOKE_HISTORY, 2e5, 50.0, 0.5, 1);
    assert_ok(gran_set_skin(sys, 0.5), sys);
    static const size_t cells[3] = {NX, NY, NZ};
    const lattice_fill fill = {.spacing = spacing, .jitter = 0.02, .drift = {0.0, 0.0, 0.0}, .spread = 0.1,
                               .radius = 0.5, .radius_spread = 0.0, .uniform = splitmix_uniform, .seed = 7};
    add_lattice(sys, cells, &fill);
    return sys;
}

/* Smaller spheres, touching none, into the holes of every 97th cell of the lattice from
 * first on. */
static void add_to_holes(gran_system *sys, size_t first) {
    static const size_t cells[3] = {NX, NY, NZ};
    static const double at_rest[3] = {0.0, 0.0, 0.0};
    add_to_lattice_holes(sys, cells, 0.98, first, 97, 0.2, at_rest);
}

/* Every 101st sphere of the lattice out. */
static void remove_some(gran_system *sys) {
    enum { EVERY = 101, REMOVED = (N + EVERY - 1) / EVERY };
    int64_t *ids = calloc(REMOVED, sizeof *ids);
    assert_non_null(ids);
    for (size_t k = 0; k < REMOVED; ++k) ids[k] = (int64_t)(k * EVERY);
    assert_ok(gran_remove_particles(sys, REMOVED, ids), sys);
    free(ids);
}
#endif

/* Eight setups in turn (a change, then a step), each reordering the particles with the
 * history of about three contacts a particle: the process then holds resident at most
 * 8 bytes per particle more than its allocations use. (The figure reads below zero,
 * since mapped blocks count whole though not all their pages are touched.) Four change
 * the friction, two of them lowering it so that their evaluation rescales the history
 * of a fifth to a third of the contacts and saves it to put back, in a list per block of
 * the pair loop, each under a MiB; three add particles, and one removes some. The
 * setups leave at most 4 bytes per particle more resident beyond what is in use than
 * the first steps did (12.5 when the lists stayed in the heap; 29.7 when the arrays,
 * grown then for each insertion, left their old blocks there). */
static void test_setups_give_memory_back(void **state) {
    (void)state;
#if defined(HAVE_MALLINFO2)
    if (test_quick() || perturbed()) skip();
    /* (transparent huge pages, where the system has them always, would fault the heap in
       2 MiB at a time when small blocks are reused, and collapse pages handed back) */
    prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0);
    const double before = resident_unused(), used_before = in_use();
    gran_system *sys = pressed_lattice();
    if ((in_use() - used_before) / N < 100.0) { /* another allocator serves the library */
        gran_destroy(sys);
        skip();
    }
    assert_ok(gran_step(sys, 10), sys);
    const double stepped = resident_unused();
    assert_true(gran_contact_count(sys) > 2 * (size_t)N);
    assert_true(gran_neighbor_count(sys) > 2 * gran_contact_count(sys));
    for (int k = 0; k < 8; ++k) {
        if (k % 2 == 0) assert_ok(gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 2e5, 50.0, k % 4 ? 0.5 : 0.1, 1), sys);
        else if (k < 7) add_to_holes(sys, (size_t)k);
        else remove_some(sys);
        assert_ok(gran_step(sys, 1), sys);
    }
    const double unused = resident_unused(), held = (unused - before) / N, added = (unused - stepped) / N;
    printf("%d particles, %.2f contacts and %.2f listed pairs each: resident beyond what is in use "
           "%.1f bytes per particle (at most 8), %.1f more than after the first steps (at most 4)\n",
           N, (double)gran_contact_count(sys) / N, (double)gran_neighbor_count(sys) / N, held, added);
    gran_destroy(sys);
    if (held > 8.0) fail_msg("the process holds %.1f bytes per particle that it does not use", held);
    if (added > 4.0) fail_msg("the setups left %.1f bytes per particle resident that are not in use", added);
#else
    skip();
#endif
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_setups_give_memory_back),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
