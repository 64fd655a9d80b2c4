// Storage for the large arrays that are freed and taken again while a system steps: the
// neighbor list's, its history pools', a build's bins, a reordering's indices, a setup's
// copies of forces. They come from operator new like any other memory, but before a
// large block is freed, its whole pages are handed back to the kernel.
//
// glibc keeps a freed block resident when it came from its heap, which it does for
// blocks below a threshold that it raises after each large free: the temporaries of a
// reordering of a million particles (50 bytes per particle) stayed resident, and the
// setup's copies, mapped afresh, came on top. Handing the pages back before the block is
// freed works whichever allocator serves operator new, since it touches only memory the
// block still owns (malloc_trim() works on glibc's heap, whoever serves malloc).
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace gran {

// Hand the whole pages within [data, data + bytes) back to the kernel, for a block of
// at least kReleasedAtLeast bytes that is about to be freed; its contents are lost
// (reads give zeros). Smaller blocks are left to the allocator, which reuses them.
constexpr size_t kReleasedAtLeast = size_t(1) << 20;
inline void release_pages(void *data, size_t bytes) noexcept {
#if defined(__linux__) && defined(MADV_DONTNEED)
    if (bytes < kReleasedAtLeast) return;
    const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
    const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + page - 1) / page * page;
    const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) / page * page;
    if (end > begin) madvise(reinterpret_cast<void *>(begin), end - begin, MADV_DONTNEED);
#else
    (void)data;
    (void)bytes;
#endif
}

template <class T> struct ReleasingAllocator {
    using value_type = T;
    ReleasingAllocator() = default;
    template <class U> ReleasingAllocator(const ReleasingAllocator<U> &) noexcept {}
    T *allocate(size_t n) { return static_cast<T *>(::operator new(n * sizeof(T))); }
    void deallocate(T *data, size_t n) noexcept {
        release_pages(data, n * sizeof(T));
        ::operator delete(data);
    }
    template <class U> bool operator==(const ReleasingAllocator<U> &) const noexcept { return true; }
    template <class U> bool operator!=(const ReleasingAllocator<U> &) const noexcept { return false; }
};

// A vector whose storage goes back to the kernel when freed (see above).
template <class T> using BulkVector = std::vector<T, ReleasingAllocator<T>>;

} // namespace gran
