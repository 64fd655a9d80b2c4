// release_pages() and release_range() (see storage.hpp): madvise(MADV_DONTNEED) on Linux, nothing elsewhere.
#include "storage.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace gran {

namespace {

// madvise(MADV_DONTNEED) on the whole pages in [begin, end).
void release_between(uintptr_t begin, uintptr_t end) noexcept {
#if defined(__linux__) && defined(MADV_DONTNEED)
    const uintptr_t page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
    begin = (begin + page - 1) / page * page;
    end = end / page * page;
    if (end > begin) madvise(reinterpret_cast<void *>(begin), end - begin, MADV_DONTNEED);
#else
    (void)begin;
    (void)end;
#endif
}

} // namespace

void release_pages(void *data, size_t bytes) noexcept {
    if (bytes < kReleasedAtLeast) return;
    // The page that holds the block's first byte is kept, even when the block starts on
    // it: an allocator may read there as it frees the block (glibc with memory tagging
    // on arm64 does), and the allocator's own headers before it stay untouched.
    const uintptr_t at = reinterpret_cast<uintptr_t>(data);
    release_between(at + 1, at + bytes);
}

void clear_pages(void *data, size_t bytes) noexcept {
    if (bytes == 0) return;
    const uintptr_t at = reinterpret_cast<uintptr_t>(data), end = at + bytes;
#if defined(__linux__) && defined(MADV_DONTNEED)
    const uintptr_t page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
    const uintptr_t first = std::min(end, (at + page - 1) / page * page), last = std::max(first, end / page * page);
#else
    const uintptr_t first = end, last = end;
#endif
    std::memset(data, 0, first - at);
    release_between(first, last);
    std::memset(reinterpret_cast<void *>(last), 0, end - last);
}

void release_range(void *from, size_t bytes) noexcept {
    const uintptr_t at = reinterpret_cast<uintptr_t>(from);
    release_between(at, at + bytes);
}

} // namespace gran
