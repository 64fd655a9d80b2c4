// release_pages(), release_range() and clear_pages() (see storage.hpp): madvise(MADV_DONTNEED)
// on Linux, nothing (or zeros written) elsewhere.
#include "storage.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

#if defined(__linux__)
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>
#endif

namespace gran {

namespace {

// The whole pages within [begin, end), as [first, last) (first == last when none).
struct WholePages {
    uintptr_t first, last;
    WholePages(uintptr_t begin, uintptr_t end) {
#if defined(__linux__) && defined(MADV_DONTNEED)
        const uintptr_t page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
        first = std::min(end, (begin + page - 1) / page * page);
        last = std::max(first, end / page * page);
#else
        first = last = end;
#endif
    }
};

// Pages of a block still in use may go back only where they fault in again as plain
// zeros: with arm64's memory tagging on, they would come back with tag 0, and the
// block's tagged pointer would fault on them.
bool live_pages_may_go() noexcept {
#if defined(__aarch64__) && defined(PR_GET_TAGGED_ADDR_CTRL) && defined(PR_MTE_TCF_MASK)
    const int control = prctl(PR_GET_TAGGED_ADDR_CTRL, 0, 0, 0, 0);
    return control < 0 || (control & PR_MTE_TCF_MASK) == 0;
#else
    return true;
#endif
}

void release(const WholePages &pages) noexcept {
#if defined(__linux__) && defined(MADV_DONTNEED)
    if (pages.last > pages.first)
        madvise(reinterpret_cast<void *>(pages.first), pages.last - pages.first, MADV_DONTNEED);
#else
    (void)pages;
#endif
}

} // namespace

void release_pages(void *data, size_t bytes, size_t least) noexcept {
    if (bytes < least || bytes == 0) return;
    // The page that holds the block's first byte is kept, even when the block starts on
    // it: an allocator may read there as it frees the block (glibc with memory tagging
    // on arm64 does), and the allocator's own headers before it stay untouched.
    const uintptr_t at = reinterpret_cast<uintptr_t>(data);
    release(WholePages(at + 1, at + bytes));
}

void release_range(void *from, size_t bytes) noexcept {
    if (!live_pages_may_go()) return;
    const uintptr_t at = reinterpret_cast<uintptr_t>(from);
    release(WholePages(at, at + bytes));
}

void clear_pages(void *data, size_t bytes) noexcept {
    if (bytes == 0) return;
    const uintptr_t at = reinterpret_cast<uintptr_t>(data), end = at + bytes;
    const WholePages pages = live_pages_may_go() ? WholePages(at, end) : WholePages(end, end);
    std::memset(data, 0, pages.first - at);
    release(pages);
    std::memset(reinterpret_cast<void *>(pages.last), 0, end - pages.last);
}

} // namespace gran
