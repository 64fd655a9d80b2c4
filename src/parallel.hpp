// The threads of a system's loops (OpenMP, when built with it). Every parallel loop
// gives each item to one thread, which alone writes what the item owns, and forms
// sums in a fixed order: results are the same for any thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace gran {

// The most threads a system may be given (gran_set_threads), so that per-thread
// results fit in fixed arrays and stepping need not allocate for them.
constexpr size_t kMaxThreads = 256;

// The most threads a system of this build may be given: 1 without OpenMP.
inline size_t supported_threads() {
#ifdef _OPENMP
    return kMaxThreads;
#else
    return 1;
#endif
}

// The first k in [0, n] with weight(k) >= target, for weight(k) nondecreasing: the
// cumulative weight of items [0, k).
template <class Weight> size_t split_at(size_t n, double target, const Weight &weight) {
    size_t lo = 0, hi = n;
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (weight(mid) < target) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

// Call body(phase, t, begin, end) for each phase in turn, over contiguous chunks of
// [0, items(phase)), one per thread t, or for all of each on the calling thread when
// threads <= 1 (no OpenMP team is then started at all). weight(phase, k), the cumulative
// cost of the phase's items [0, k), balances the chunks. A phase begins once every thread
// has done the one before; one team serves all phases, as starting one costs several
// microseconds. Once a body has thrown, the phases left are not run, and the first
// exception is rethrown.
template <class Body, class Items, class Weight>
void for_phases(size_t threads, size_t phases, const Items &items, const Weight &weight, Body &&body) {
#ifdef _OPENMP
    size_t most = 0;
    for (size_t phase = 0; phase < phases; ++phase) most = std::max(most, size_t(items(phase)));
    if (threads > 1 && most > 1) {
        std::exception_ptr failure;
#pragma omp parallel num_threads(static_cast<int>(threads))
        {
            const size_t t = static_cast<size_t>(omp_get_thread_num());
            const size_t count = static_cast<size_t>(omp_get_num_threads());
            for (size_t phase = 0; phase < phases; ++phase) {
                const size_t n = items(phase);
                const auto cost = [&](size_t k) { return weight(phase, k); };
                const double total = static_cast<double>(cost(n));
                const size_t begin = t == 0 ? 0 : split_at(n, total * double(t) / double(count), cost);
                const size_t end = t + 1 == count ? n : split_at(n, total * double(t + 1) / double(count), cost);
                bool failed = false;
                if (phase > 0) {
#pragma omp critical(gran_failure)
                    failed = bool(failure);
                }
                if (!failed) try {
                        body(phase, t, begin, end);
                    } catch (...) {
#pragma omp critical(gran_failure)
                        if (!failure) failure = std::current_exception();
                    }
                if (phase + 1 < phases) {
#pragma omp barrier
                }
            }
        }
        if (failure) std::rethrow_exception(failure);
        return;
    }
#endif
    (void)threads;
    (void)weight;
    for (size_t phase = 0; phase < phases; ++phase) body(phase, size_t(0), size_t(0), size_t(items(phase)));
}

// Call body(t, begin, end) for contiguous chunks of [0, n), one per thread t (for_phases()
// with one phase). weight(k), the cumulative cost of items [0, k), balances the chunks;
// without one they hold equal numbers of items.
template <class Body, class Weight>
void for_chunks(size_t threads, size_t n, Body &&body, const Weight &weight) {
    for_phases(
        threads, 1, [n](size_t) { return n; }, [&](size_t, size_t k) { return weight(k); },
        [&](size_t, size_t t, size_t begin, size_t end) { body(t, begin, end); });
}

template <class Body> void for_chunks(size_t threads, size_t n, Body &&body) {
    for_chunks(threads, n, body, [](size_t k) { return k; });
}

} // namespace gran
