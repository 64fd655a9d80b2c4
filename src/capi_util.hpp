// What every C entry point shares (src/capi.cpp, src/capi_io.cpp): the handle,
// the exception-to-status guard, and the argument checks more than one file uses.
#pragma once

#include <algorithm>
#include <cmath>
#include <new>
#include <string>
#include <vector>

#include "error.hpp"
#include "gran.h"
#include "system.hpp"

struct gran_system {
    gran::System sys;
    std::string error;
};

// gran_system with a NULL check: the error can go nowhere but the status.
#define GRAN_REQUIRE_HANDLE(sys)                                                             \
    do {                                                                                     \
        if (!(sys)) return GRAN_ERR_INVALID;                                                 \
    } while (0)

namespace gran {
namespace capi {

// Record a message on sys; without memory for it, record nothing rather than throw.
inline void record(const gran_system *sys, const char *message) noexcept {
    if (!sys) return;
    std::string &error = const_cast<gran_system *>(sys)->error;
    try {
        error = message;
    } catch (...) {
        error.clear();
    }
}

// Run body; turn whatever it throws into a status and a message on sys.
template <class Body>
gran_status guarded(const gran_system *sys, Body &&body) noexcept {
    try {
        body();
        record(sys, "");
        return GRAN_OK;
    } catch (const gran::Error &e) {
        record(sys, e.what());
        return e.status();
    } catch (const std::bad_alloc &) {
        record(sys, "out of memory");
        return GRAN_ERR_NOMEM;
    } catch (const std::exception &e) {
        record(sys, "internal error (please report it): ");
        if (sys) {
            try {
                const_cast<gran_system *>(sys)->error += e.what();
            } catch (...) {
            }
        }
        return GRAN_ERR_INTERNAL;
    } catch (...) {
        record(sys, "internal error (please report it): unknown exception");
        return GRAN_ERR_INTERNAL;
    }
}

inline void need(const void *ptr, const char *name) {
    if (!ptr) fail(GRAN_ERR_INVALID, std::string(name) + " is NULL");
}

inline void need_finite(double value, const std::string &name) {
    if (!std::isfinite(value))
        fail(GRAN_ERR_INVALID, name + " = " + num(value) + " is not finite");
}

inline void need_flag(int value, const char *name) {
    if (value != 0 && value != 1)
        fail(GRAN_ERR_INVALID, std::string(name) + " = " + std::to_string(value) +
                                   " must be 0 or 1");
}

inline std::string element(const char *name, size_t k) {
    return std::string(name) + "[" + std::to_string(k) + "]";
}

inline void need_capacity(const gran_system *sys, size_t n, const char *name) {
    const size_t count = sys->sys.particles().size();
    if (n < count)
        fail(GRAN_ERR_RANGE, std::string(name) + " holds " + std::to_string(n) +
                                 " particles but the system has " + std::to_string(count) +
                                 "; pass a buffer of at least gran_count() particles");
}

// A region [lo, hi] with hi > lo on every axis; infinite corners only if allowed.
inline void need_region(const double *lo, const double *hi, bool infinite_allowed) {
    need(lo, "lo");
    need(hi, "hi");
    for (int a = 0; a < 3; ++a) {
        if (!infinite_allowed || std::isnan(lo[a]) || std::isnan(hi[a])) {
            need_finite(lo[a], element("lo", a));
            need_finite(hi[a], element("hi", a));
        }
        if (!(hi[a] > lo[a]))
            fail(GRAN_ERR_INVALID, "hi[" + std::to_string(a) + "] = " + num(hi[a]) +
                                       " must be greater than lo[" + std::to_string(a) +
                                       "] = " + num(lo[a]));
    }
}

// Copy a per-particle array out, in ascending id order.
template <class T>
gran_status copy_out(const gran_system *sys, T *out, size_t n,
                     std::vector<T> gran::Particles::*field, const char *name) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(out, name);
        need_capacity(sys, n, name);
        const gran::Particles &p = sys->sys.particles();
        const std::vector<T> &src = p.*field;
        p.gather(src, src.size() / std::max<size_t>(p.size(), 1), out);
    });
}

} // namespace capi
} // namespace gran
