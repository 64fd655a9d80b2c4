/* What the benchmarks share: status checks, a clock, resident-memory figures from /proc,
 * the CPU's name, the cores' speeds and a seeded random stream. */
#ifndef GRAN_BENCH_COMMON_H
#define GRAN_BENCH_COMMON_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if defined(__linux__) && defined(_GNU_SOURCE)
#include <sched.h>
#endif

#include "gran.h"

static void check(gran_status st, const gran_system *sys, const char *what) {
    if (st != GRAN_OK) {
        fprintf(stderr, "%s failed: %s: %s\n", what, gran_status_string(st), gran_last_error(sys));
        exit(1);
    }
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* Resident-set figures from /proc, in bytes (0 where unavailable). */
static double proc_status_bytes(const char *key) {
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    double kb = 0;
    if (!f) return 0;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, key, strlen(key)) == 0) kb = atof(line + strlen(key) + 1);
    fclose(f);
    return kb * 1024.0;
}

/* Start the high-water mark of the resident set (VmHWM) again from the current RSS. */
static void reset_peak_rss(void) {
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (f) {
        fputs("5", f);
        fclose(f);
    }
}

/* The CPU's model name from /proc/cpuinfo, or "unknown CPU". */
static void cpu_model(char *out, size_t size) {
    FILE *f = fopen("/proc/cpuinfo", "r");
    char line[256];
    snprintf(out, size, "unknown CPU");
    if (!f) return;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, "model name", 10) == 0) {
            const char *colon = strchr(line, ':');
            if (colon) snprintf(out, size, "%s", colon + 2);
            out[strcspn(out, "\n")] = 0;
            break;
        }
    fclose(f);
}

/* The cores this process may run on, and how fast each does a fixed arithmetic loop
   (about 50 ms), relative to the fastest: on a shared host one core can run far slower
   than another for minutes, which bounds what a second thread can gain, and a 1-thread
   run measures whichever core it was given. Linux only (the file that includes this one
   defines _GNU_SOURCE first); elsewhere there are none. Returns how many there are. */
#if defined(__linux__) && defined(_GNU_SOURCE)
static volatile uint64_t core_loop_result; /* (so that the loop is not optimized away) */
#endif
enum { MOST_CORES = 64 };
static inline int core_speeds(int cores[MOST_CORES], double speed[MOST_CORES]) {
    int count = 0;
#if defined(__linux__) && defined(_GNU_SOURCE)
    cpu_set_t allowed;
    if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) return 0;
    double fastest = 1e300;
    for (int c = 0; c < CPU_SETSIZE && count < MOST_CORES; ++c) {
        if (!CPU_ISSET(c, &allowed)) continue;
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(c, &one);
        if (sched_setaffinity(0, sizeof one, &one) != 0) continue;
        uint64_t x = (uint64_t)c + 1;
        const double t0 = now();
        for (long k = 0; k < 50000000L; ++k) x = x * 6364136223846793005ULL + 1442695040888963407ULL;
        speed[count] = now() - t0; /* seconds, for now */
        core_loop_result = x;
        if (speed[count] < fastest) fastest = speed[count];
        cores[count++] = c;
    }
    sched_setaffinity(0, sizeof allowed, &allowed);
    for (int k = 0; k < count; ++k) speed[k] = fastest / speed[k];
#else
    (void)cores;
    (void)speed;
#endif
    return count;
}

/* Prints the cores' speeds (see core_speeds()), measured now; returns the fastest core,
   or -1 where none is known. */
static inline int print_core_speeds(const char *when) {
    int cores[MOST_CORES];
    double speed[MOST_CORES];
    const int count = core_speeds(cores, speed);
    if (count == 0) return -1;
    printf("  core speeds %s (a fixed loop, relative to the fastest):", when);
    int fastest = 0;
    for (int k = 0; k < count; ++k) {
        printf(" cpu%d %.2f", cores[k], speed[k]);
        if (speed[k] > speed[fastest]) fastest = k;
    }
    printf("\n");
    return cores[fastest];
}

/* Keeps this process (and the children it starts) on one core, until unpin(); false
   where it cannot. */
#if defined(__linux__) && defined(_GNU_SOURCE)
static cpu_set_t cores_before_pin;
static int pinned;
#endif
static inline int pin_to_core(int core) {
#if defined(__linux__) && defined(_GNU_SOURCE)
    if (core < 0) return 0;
    if (!pinned && sched_getaffinity(0, sizeof cores_before_pin, &cores_before_pin) != 0) return 0;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(core, &one);
    if (sched_setaffinity(0, sizeof one, &one) != 0) return 0;
    pinned = 1;
    return 1;
#else
    (void)core;
    return 0;
#endif
}

/* Lets this process run on the cores it had before pin_to_core() again. */
static inline void unpin(void) {
#if defined(__linux__) && defined(_GNU_SOURCE)
    if (pinned) sched_setaffinity(0, sizeof cores_before_pin, &cores_before_pin);
    pinned = 0;
#endif
}

/* The core the calling thread runs on, or -1 where that is not known. */
static inline int current_core(void) {
#if defined(__linux__) && defined(_GNU_SOURCE)
    return sched_getcpu();
#else
    return -1;
#endif
}

/* splitmix64, seeded, so that every run builds the same state. */
static uint64_t rng = 2024;
static double uniform(void) {
    uint64_t z = (rng += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return (double)((z ^ (z >> 31)) >> 11) * (1.0 / 9007199254740992.0);
}

#endif
