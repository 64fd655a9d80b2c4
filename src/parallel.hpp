// The threads of a system's loops (OpenMP, when built with it). Every parallel loop
// gives each item to one thread, which alone writes what the item owns, and forms
// sums in a fixed order: results are the same for any thread count.
#pragma once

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

// Call body(t, begin, end) for contiguous chunks of [0, n), one per thread t, or once
// for all of it on the calling thread when threads <= 1 (no OpenMP team is then started
// at all). weight(k), the cumulative cost of items [0, k), balances the chunks; without
// one they hold equal numbers of items.
template <class Body, class Weight>
void for_chunks(size_t threads, size_t n, Body &&body, const Weight &weight) {
#ifdef _OPENMP
    if (threads > 1 && n > 1) {
        std::exception_ptr failure;
        const double total = static_cast<double>(weight(n));
#pragma omp parallel num_threads(static_cast<int>(threads))
        {
            const size_t t = static_cast<size_t>(omp_get_thread_num());
            const size_t count = static_cast<size_t>(omp_get_num_threads());
            const size_t begin = t == 0 ? 0 : split_at(n, total * double(t) / double(count), weight);
            const size_t end = t + 1 == count ? n : split_at(n, total * double(t + 1) / double(count), weight);
            try {
                body(t, begin, end);
            } catch (...) {
#pragma omp critical(gran_failure)
                failure = std::current_exception();
            }
        }
        if (failure) std::rethrow_exception(failure);
        return;
    }
#endif
    (void)threads;
    (void)weight;
    body(size_t(0), size_t(0), n);
}

template <class Body> void for_chunks(size_t threads, size_t n, Body &&body) {
    for_chunks(threads, n, body, [](size_t k) { return k; });
}

} // namespace gran
