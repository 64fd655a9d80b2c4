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

// Call body(t, begin, end) for contiguous chunks of [0, n), one per thread t, or
// once for all of it on the calling thread when threads <= 1 (no OpenMP team is then
// started at all).
template <class Body> void for_chunks(size_t threads, size_t n, Body &&body) {
#ifdef _OPENMP
    if (threads > 1 && n > 1) {
        std::exception_ptr failure;
#pragma omp parallel num_threads(static_cast<int>(threads))
        {
            const size_t t = static_cast<size_t>(omp_get_thread_num());
            const size_t count = static_cast<size_t>(omp_get_num_threads());
            try {
                body(t, n * t / count, n * (t + 1) / count);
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
    body(size_t(0), size_t(0), n);
}

} // namespace gran
