// Storage for the large arrays that are freed and taken again while a system steps: the
// neighbor list's, its history pools', a build's bins, a reordering's indices, a setup's
// copies of forces. They come from operator new like any other memory, but before a
// large block is freed, its pages (all but the one its first byte is on) are handed back
// to the kernel.
//
// glibc keeps a freed block resident when it came from its heap, which it does for
// blocks below a threshold that it raises after each large free: the temporaries of a
// reordering of a million particles (50 bytes per particle) stayed resident, and the
// setup's copies, mapped afresh, came on top. Handing the pages back before the block is
// freed works whichever allocator serves operator new, since it touches only memory the
// block still owns; malloc_trim() would reach only glibc's own heap, and only when glibc
// serves malloc.
#pragma once

#include <algorithm>
#include <cstddef>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace gran {

// Hand the pages of a block of at least least bytes (kReleasedAtLeast unless said) back
// to the kernel (the whole pages within it, but the one its first byte is on), just
// before the block is freed; its contents are lost. Smaller blocks are left to the
// allocator, which reuses them resident.
constexpr size_t kReleasedAtLeast = size_t(1) << 20;
void release_pages(void *data, size_t bytes, size_t least = kReleasedAtLeast) noexcept;
// The same for vectors whose blocks are freed together, each maybe smaller: once they
// reach kReleasedAtLeast together, all their pages go back.
template <class Vs> void release_pages_together(Vs &vectors) noexcept {
    size_t bytes = 0;
    for (const auto &v : vectors) bytes += v.capacity() * sizeof(*v.data());
    if (bytes >= kReleasedAtLeast)
        for (auto &v : vectors) release_pages(v.data(), v.capacity() * sizeof(*v.data()), 0);
}
// Give a std::vector room for exactly n elements, handing the pages of the block it
// leaves back (as release_pages()), which std::vector would free with its pages resident.
// Strong guarantee: should taking the new block fail, v is as it was.
template <class V> void reserve_releasing(V &v, size_t n) {
    static_assert(std::is_trivially_copyable_v<typename V::value_type>, "the old block's pages are zeros when it is destroyed");
    if (n <= v.capacity()) return;
    V larger;
    larger.reserve(n);
    larger.assign(v.begin(), v.end());
    release_pages(v.data(), v.capacity() * sizeof(*v.data()));
    v.swap(larger);
}
// Hand back the whole pages in [from, from + bytes) of a block still in use (they fault in
// afresh, as zeros), where the platform allows it (not with arm64's memory tagging on).
void release_range(void *from, size_t bytes) noexcept;
// The same for a vector's storage past its size, once it has shrunk and may grow into it
// again, where that is more than a few pages; the page of its first byte is kept, as by
// release_pages().
template <class V> void release_tail(V &v) noexcept {
    const size_t kept = std::max<size_t>(v.size(), 1);
    if (v.capacity() > kept && (v.capacity() - kept) * sizeof(*v.data()) >= kReleasedAtLeast / 8)
        release_range(v.data() + kept, (v.capacity() - kept) * sizeof(*v.data()));
}
// Set memory to zeros, handing its whole pages back to the kernel where release_range()
// may (they read as zeros) and writing the rest.
void clear_pages(void *data, size_t bytes) noexcept;
template <class V> void clear_pages(V &v) noexcept { clear_pages(v.data(), v.size() * sizeof(*v.data())); }

template <class T> struct ReleasingAllocator {
    static_assert(alignof(T) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__, "operator new(size) ignores over-alignment");
    using value_type = T;
    ReleasingAllocator() = default;
    template <class U> ReleasingAllocator(const ReleasingAllocator<U> &) noexcept {}
    T *allocate(size_t n) { return static_cast<T *>(::operator new(n * sizeof(T))); }
    // Elements made without a value are default-initialized (left as they are, for the
    // numbers these vectors hold): resize() does not write, and so fault in, pages that
    // are written later anyway, such as the margins of a build's parts. Fill before reading.
    template <class U> void construct(U *at) noexcept(std::is_nothrow_default_constructible_v<U>) {
        ::new (static_cast<void *>(at)) U;
    }
    template <class U, class... Args> void construct(U *at, Args &&...args) {
        ::new (static_cast<void *>(at)) U(std::forward<Args>(args)...);
    }
    void deallocate(T *data, size_t n) noexcept {
        release_pages(data, n * sizeof(T));
#if defined(__cpp_sized_deallocation) // (clang before 19 leaves it off by default)
        ::operator delete(data, n * sizeof(T));
#else
        ::operator delete(data);
#endif
    }
    template <class U> bool operator==(const ReleasingAllocator<U> &) const noexcept { return true; }
    template <class U> bool operator!=(const ReleasingAllocator<U> &) const noexcept { return false; }
};

// A vector whose storage goes back to the kernel when freed (see above).
template <class T> using BulkVector = std::vector<T, ReleasingAllocator<T>>;

} // namespace gran
