// The threads of a system's loops (OpenMP, when built with it). Every parallel loop
// gives each item to one thread, which alone writes what the item owns, and forms
// sums in a fixed order: results are the same for any thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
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

// The part of a thread's chunk not yet taken, [front, back), in one word: pieces are
// taken from either end, each by one compare-and-swap, so that no item is taken twice
// however the threads meet. Items are numbered below 2^32.
struct alignas(64) Claim {
    std::atomic<uint64_t> range;

    void set(size_t front, size_t back) { range.store(uint64_t(front) << 32 | back, std::memory_order_relaxed); }

    // Up to grain items from the front, or from the back; false once none are left.
    bool take(bool from_front, size_t grain, size_t &begin, size_t &end) {
        uint64_t was = range.load(std::memory_order_relaxed);
        for (;;) {
            const size_t front = size_t(was >> 32), back = size_t(was & 0xffffffffu);
            if (front >= back) return false;
            const size_t n = std::min(grain, back - front);
            begin = from_front ? front : back - n;
            end = begin + n;
            const uint64_t left = from_front ? uint64_t(end) << 32 | back : uint64_t(front) << 32 | begin;
            if (range.compare_exchange_weak(was, left, std::memory_order_relaxed)) return true;
        }
    }
};

// Call body(phase, t, begin, end) for each of Phases phases in turn, over pieces of
// [0, items(phase)) of up to grain items, on up to threads threads, or for all of each
// on the calling thread when threads <= 1 (no OpenMP team is then started at all). One
// team serves all phases, as starting one costs several microseconds, and no barrier
// parts them: a thread goes on to the next phase once every item of this one has been
// taken, while others may still be running theirs. A body that needs items of an
// earlier phase done must wait for them itself (see pair_forces()); they are then
// running, or done, or the phase has thrown. Once a body has thrown, threads start no
// further phase, and the first exception is rethrown.
//
// Each thread t has a contiguous chunk of the items, balanced by weight(phase, k), the
// cumulative cost of the phase's items [0, k), and takes its pieces first; once it is
// done, it takes pieces left of the others', so that cores of unequal speed (a busy
// neighbour on a shared host, a hybrid CPU's small cores) finish together. Threads go
// in pairs (0 and 1, 2 and 3, ...) whose chunks are adjacent: the first takes its pieces
// from the front, the second from the back, and each goes on into its partner's chunk
// from the same side, so that the pair meets at one item and each thread's items stay
// contiguous, mostly the ones its cache holds from the step before. The chunks are
// those of the threads asked for: should the team have fewer (a nested region), its
// threads take the missing ones' pieces too. body may be called many times per thread
// and phase, with any piece: what it computes must not depend on who takes which.
// Items are numbered below 2^32 (see Claim).
template <size_t Phases, class Body, class Items, class Weight>
void for_phases(size_t threads, const Items &items, const Weight &weight, size_t grain, Body &&body) {
#ifdef _OPENMP
    size_t most = 0;
    for (size_t phase = 0; phase < Phases; ++phase) most = std::max(most, size_t(items(phase)));
    if (threads > 1 && most > 1) {
        const size_t chunks = std::min(threads, kMaxThreads);
        // (16 KB of the caller's stack per phase, so that stepping does not allocate)
        Claim claims[Phases][kMaxThreads];
        for (size_t phase = 0; phase < Phases; ++phase) {
            const size_t n = items(phase);
            const auto cost = [&](size_t k) { return weight(phase, k); };
            const double total = static_cast<double>(cost(n));
            for (size_t t = 0, begin = 0; t < chunks; ++t) {
                const size_t end = t + 1 == chunks ? n : split_at(n, total * double(t + 1) / double(chunks), cost);
                claims[phase][t].set(begin, std::max(begin, end));
                begin = std::max(begin, end);
            }
        }
        std::exception_ptr failure;
        std::atomic<bool> failed{false};
#pragma omp parallel num_threads(static_cast<int>(chunks))
        {
            const size_t t = static_cast<size_t>(omp_get_thread_num());
            const bool front = t % 2 == 0;
            const size_t partner = t ^ 1;
            for (size_t phase = 0; phase < Phases && !failed.load(std::memory_order_relaxed); ++phase) try {
                    const auto take_all = [&](size_t owner) {
                        size_t first, last;
                        while (claims[phase][owner].take(front, grain, first, last)) body(phase, t, first, last);
                    };
                    take_all(t);
                    if (partner < chunks) take_all(partner);
                    for (size_t k = 1; k < chunks; ++k)
                        if ((t + k) % chunks != partner) take_all((t + k) % chunks);
                } catch (...) {
#pragma omp critical(gran_failure)
                    if (!failure) failure = std::current_exception();
                    failed.store(true, std::memory_order_relaxed);
                }
        }
        if (failure) std::rethrow_exception(failure);
        return;
    }
#endif
    (void)threads;
    (void)weight;
    (void)grain;
    for (size_t phase = 0; phase < Phases; ++phase) body(phase, size_t(0), size_t(0), size_t(items(phase)));
}

// Call body(t, begin, end) for pieces of [0, n), each thread taking those of its own
// chunk first and then those left of the others' (for_phases() with one phase and a
// grain): pieces of about a thirty-second of a chunk, and of no fewer than least items
// (the last of a chunk excepted).
template <class Body> void for_pieces(size_t threads, size_t n, Body &&body, size_t least = 1024) {
    const size_t grain = std::max<size_t>(least, n / (32 * std::max<size_t>(threads, 1)));
    for_phases<1>(
        threads, [n](size_t) { return n; }, [](size_t, size_t k) { return k; }, grain,
        [&](size_t, size_t t, size_t begin, size_t end) { body(t, begin, end); });
}

} // namespace gran
