// release_pages() (see storage.hpp): madvise(MADV_DONTNEED) on Linux, nothing elsewhere.
#include "storage.hpp"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace gran {

void release_pages(void *data, size_t bytes) noexcept {
#if defined(__linux__) && defined(MADV_DONTNEED)
    if (bytes < kReleasedAtLeast) return;
    const uintptr_t page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE)), at = reinterpret_cast<uintptr_t>(data);
    // The page that holds the block's first byte is kept, even when the block starts on
    // it: an allocator may read there as it frees the block (glibc with memory tagging
    // on arm64 does), and the allocator's own headers before it stay untouched.
    const uintptr_t begin = (at + page) / page * page, end = (at + bytes) / page * page;
    if (end > begin) madvise(reinterpret_cast<void *>(begin), end - begin, MADV_DONTNEED);
#else
    (void)data;
    (void)bytes;
#endif
}

} // namespace gran
