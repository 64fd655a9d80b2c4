// A failing allocator for tests/test_nomem.c: global operator new, replaced for the whole
// process (libgran's allocations included), throws std::bad_alloc at the allocation the
// test arms. C cannot replace operator new, hence this one C++ file.
// Atomic, as a threaded step allocates from several threads at once.
#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> countdown{-1}; // allocations to let through before one fails; -1: never fail
}

extern "C" void nomem_fail_after(long allocations) { countdown = allocations; }

void *operator new(std::size_t size) {
    long left = countdown.load();
    while (left >= 0 && !countdown.compare_exchange_weak(left, left == 0 ? -1 : left - 1)) {
    }
    if (left == 0) throw std::bad_alloc();
    if (void *p = std::malloc(size ? size : 1)) return p;
    throw std::bad_alloc();
}
void *operator new[](std::size_t size) { return operator new(size); }
void *operator new(std::size_t size, const std::nothrow_t &) noexcept {
    try {
        return operator new(size);
    } catch (...) {
        return nullptr;
    }
}
void *operator new[](std::size_t size, const std::nothrow_t &t) noexcept { return operator new(size, t); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }
