// The C ABI: argument validation, exception-to-status translation, id-ordered
// copies. No physics lives here.
#include <algorithm>
#include <cmath>
#include <cstring>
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

namespace {

using gran::fail;
using gran::num;

// Record a message on sys; without memory for it, record nothing rather than throw.
void record(const gran_system *sys, const char *message) noexcept {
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

// Enum arguments are read as the integers they are, so that a value outside the
// enum is not undefined behaviour before it can be rejected.
template <class Enum> int as_int(const Enum &value) {
    int code;
    static_assert(sizeof code == sizeof value, "enums are int-sized");
    std::memcpy(&code, &value, sizeof code);
    return code;
}

// gran_system with a NULL check: the error can go nowhere but the status.
#define GRAN_REQUIRE_HANDLE(sys)                                                             \
    do {                                                                                     \
        if (!(sys)) return GRAN_ERR_INVALID;                                                 \
    } while (0)

void need(const void *ptr, const char *name) {
    if (!ptr) fail(GRAN_ERR_INVALID, std::string(name) + " is NULL");
}

void need_finite(double value, const std::string &name) {
    if (!std::isfinite(value))
        fail(GRAN_ERR_INVALID, name + " = " + num(value) + " is not finite");
}

void need_positive(double value, const std::string &name) {
    need_finite(value, name);
    if (!(value > 0.0)) fail(GRAN_ERR_INVALID, name + " = " + num(value) + " must be > 0");
}

void need_nonnegative(double value, const std::string &name) {
    need_finite(value, name);
    if (value < 0.0) fail(GRAN_ERR_INVALID, name + " = " + num(value) + " must be >= 0");
}

void need_flag(int value, const char *name) {
    if (value != 0 && value != 1)
        fail(GRAN_ERR_INVALID, std::string(name) + " = " + std::to_string(value) +
                                   " must be 0 or 1");
}

std::string element(const char *name, size_t k) {
    return std::string(name) + "[" + std::to_string(k) + "]";
}

void need_all_finite(const double *a, size_t count, const char *name) {
    for (size_t k = 0; k < count; ++k) need_finite(a[k], element(name, k));
}

void need_all_positive(const double *a, size_t count, const char *name) {
    for (size_t k = 0; k < count; ++k) need_positive(a[k], element(name, k));
}

void need_capacity(const gran_system *sys, size_t n, const char *name) {
    const size_t count = sys->sys.particles().size();
    if (n < count)
        fail(GRAN_ERR_RANGE, std::string(name) + " holds " + std::to_string(n) +
                                 " particles but the system has " + std::to_string(count) +
                                 "; pass a buffer of at least gran_count() particles");
}

void need_exact_count(const gran_system *sys, size_t n) {
    const size_t count = sys->sys.particles().size();
    if (n != count)
        fail(GRAN_ERR_RANGE, "n = " + std::to_string(n) + " but the system has " +
                                 std::to_string(count) + " particles; pass gran_count()");
}

bool valid_model(const gran_model &model) {
    return as_int(model) >= GRAN_HOOKE && as_int(model) <= GRAN_HERTZIAN;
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

} // namespace

extern "C" {

gran_status gran_create(gran_system **out) {
    if (!out) return GRAN_ERR_INVALID;
    *out = nullptr;
    try {
        *out = new gran_system();
    } catch (...) {
        return GRAN_ERR_NOMEM;
    }
    return GRAN_OK;
}

void gran_destroy(gran_system *sys) { delete sys; }

const char *gran_last_error(const gran_system *sys) {
    if (!sys) return "the gran_system handle is NULL; create one with gran_create";
    return sys->error.c_str();
}

const char *gran_status_string(gran_status status) {
    switch (as_int(status)) {
    case GRAN_OK: return "ok";
    case GRAN_ERR_INVALID: return "invalid argument";
    case GRAN_ERR_NOMEM: return "out of memory";
    case GRAN_ERR_STATE: return "call not allowed in this state";
    case GRAN_ERR_RANGE: return "id, index or size out of range";
    case GRAN_ERR_IO: return "input/output error";
    case GRAN_ERR_FORMAT: return "malformed input";
    case GRAN_ERR_UNSTABLE: return "integration unstable";
    case GRAN_ERR_INTERNAL: return "internal error";
    }
    return "unknown status";
}

#define GRAN_STR2(x) #x
#define GRAN_STR(x) GRAN_STR2(x)
const char *gran_version_string(void) {
    return GRAN_STR(GRAN_VERSION_MAJOR) "." GRAN_STR(GRAN_VERSION_MINOR) "." GRAN_STR(
        GRAN_VERSION_PATCH);
}

int gran_version_number(void) { return GRAN_VERSION_NUMBER; }

gran_status gran_set_box(gran_system *sys, const double lo[3], const double hi[3],
                         const int periodic[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(lo, "lo");
        need(hi, "hi");
        need(periodic, "periodic");
        bool flags[3];
        for (int a = 0; a < 3; ++a) {
            need_finite(lo[a], element("lo", a));
            need_finite(hi[a], element("hi", a));
            if (!(hi[a] > lo[a]))
                fail(GRAN_ERR_INVALID, "hi[" + std::to_string(a) + "] = " + num(hi[a]) +
                                           " must be greater than lo[" + std::to_string(a) +
                                           "] = " + num(lo[a]));
            if (!std::isfinite(hi[a] - lo[a]))
                fail(GRAN_ERR_INVALID, "the box length hi[" + std::to_string(a) + "] - lo[" +
                                           std::to_string(a) + "] overflows; use a smaller box");
            need_flag(periodic[a], element("periodic", a).c_str());
            flags[a] = periodic[a] != 0;
        }
        sys->sys.set_box(lo, hi, flags);
    });
}

gran_status gran_set_timestep(gran_system *sys, double dt) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need_positive(dt, "dt");
        sys->sys.set_timestep(dt);
    });
}

gran_status gran_set_gravity(gran_system *sys, const double g[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(g, "g");
        need_all_finite(g, 3, "g");
        sys->sys.set_gravity(g);
    });
}

gran_status gran_set_skin(gran_system *sys, double skin) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need_positive(skin, "skin");
        sys->sys.set_skin(skin);
    });
}

gran_status gran_set_pair_style(gran_system *sys, gran_model model, double kn, double gamma_n,
                                double xmu, int dampflag) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        if (!valid_model(model))
            fail(GRAN_ERR_INVALID, "model = " + std::to_string(as_int(model)) +
                                       " is not a gran_model (GRAN_HOOKE .. GRAN_HERTZIAN)");
        need_positive(kn, "kn");
        need_nonnegative(gamma_n, "gamma_n");
        need_nonnegative(xmu, "xmu");
        need_flag(dampflag, "dampflag");
        sys->sys.set_pair_style(model, kn, gamma_n, xmu, dampflag);
    });
}

gran_status gran_set_tangential(gran_system *sys, double kt, double gamma_t) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need_nonnegative(kt, "kt");
        need_nonnegative(gamma_t, "gamma_t");
        sys->sys.set_tangential(kt, gamma_t);
    });
}

gran_status gran_set_limit_damping(gran_system *sys, int on) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need_flag(on, "limit_damping flag on");
        sys->sys.set_limit_damping(on != 0);
    });
}

gran_status gran_model_from_name(const char *name, gran_model *out) {
    if (!name || !out) return GRAN_ERR_INVALID;
    const char *bare = std::strncmp(name, "gran/", 5) == 0 ? name + 5 : name;
    static const struct {
        const char *name;
        gran_model model;
    } names[] = {{"hooke", GRAN_HOOKE},
                 {"no_history", GRAN_HOOKE},
                 {"hooke/history", GRAN_HOOKE_HISTORY},
                 {"history", GRAN_HOOKE_HISTORY},
                 {"hertz/history", GRAN_HERTZ_HISTORY},
                 {"hertzian", GRAN_HERTZIAN}};
    for (const auto &entry : names)
        if (std::strcmp(bare, entry.name) == 0) {
            *out = entry.model;
            return GRAN_OK;
        }
    return GRAN_ERR_INVALID;
}

const char *gran_model_name(gran_model model) {
    switch (as_int(model)) {
    case GRAN_HOOKE: return "gran/hooke";
    case GRAN_HOOKE_HISTORY: return "gran/hooke/history";
    case GRAN_HERTZ_HISTORY: return "gran/hertz/history";
    case GRAN_HERTZIAN: return "gran/hertzian";
    }
    return "unknown";
}

gran_status gran_set_threads(gran_system *sys, int nthreads) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        if (nthreads < 1)
            fail(GRAN_ERR_INVALID, "nthreads = " + std::to_string(nthreads) + " must be >= 1");
        if (nthreads > 1)
            fail(GRAN_ERR_RANGE, "nthreads = " + std::to_string(nthreads) +
                                     ": this build of libgran is single-threaded; pass 1");
    });
}

gran_status gran_add_particles(gran_system *sys, size_t n, const double *x, const double *v,
                               const double *omega, const double *radius,
                               const double *density, int64_t *ids) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        if (n == 0) return;
        sys->sys.require_room(n); // before reading 3n values
        need(x, "x");
        need(radius, "radius");
        need(density, "density");
        need_all_finite(x, 3 * n, "x");
        if (v) need_all_finite(v, 3 * n, "v");
        if (omega) need_all_finite(omega, 3 * n, "omega");
        need_all_positive(radius, n, "radius");
        need_all_positive(density, n, "density");
        sys->sys.add_particles(n, x, v, omega, radius, density, ids);
    });
}

gran_status gran_set_frozen(gran_system *sys, int64_t id, int frozen) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need_flag(frozen, "frozen");
        sys->sys.set_frozen(sys->sys.index_of(id), frozen != 0);
    });
}

gran_status gran_get_frozen(const gran_system *sys, int64_t id, int *frozen) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(frozen, "frozen");
        *frozen = sys->sys.particles().frozen[sys->sys.index_of(id)] ? 1 : 0;
    });
}

size_t gran_count(const gran_system *sys) { return sys ? sys->sys.particles().size() : 0; }

gran_status gran_set_positions(gran_system *sys, const double *x, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(x, "x");
        need_exact_count(sys, n);
        need_all_finite(x, 3 * n, "x");
        sys->sys.set_positions(x);
    });
}

gran_status gran_set_velocities(gran_system *sys, const double *v, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(v, "v");
        need_exact_count(sys, n);
        need_all_finite(v, 3 * n, "v");
        sys->sys.set_velocities(v);
    });
}

gran_status gran_set_omegas(gran_system *sys, const double *omega, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(omega, "omega");
        need_exact_count(sys, n);
        need_all_finite(omega, 3 * n, "omega");
        sys->sys.set_omegas(omega);
    });
}

gran_status gran_step(gran_system *sys, int64_t nsteps) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        if (nsteps < 0)
            fail(GRAN_ERR_INVALID, "nsteps = " + std::to_string(nsteps) + " must be >= 0");
        sys->sys.step(nsteps);
    });
}

int64_t gran_current_step(const gran_system *sys) { return sys ? sys->sys.current_step() : 0; }

double gran_current_time(const gran_system *sys) { return sys ? sys->sys.current_time() : 0.0; }

gran_status gran_get_ids(const gran_system *sys, int64_t *ids, size_t n) {
    return copy_out(sys, ids, n, &gran::Particles::id, "ids");
}

gran_status gran_get_positions(const gran_system *sys, double *x, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(x, "x");
        need_capacity(sys, n, "x");
        int32_t image[3];
        const gran::Particles &p = sys->sys.particles();
        for (size_t id = 0; id < p.size(); ++id) sys->sys.wrapped(p.slot[id], &x[3 * id], image);
    });
}

gran_status gran_get_images(const gran_system *sys, int32_t *image, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(image, "image");
        need_capacity(sys, n, "image");
        double x[3];
        const gran::Particles &p = sys->sys.particles();
        for (size_t id = 0; id < p.size(); ++id) sys->sys.wrapped(p.slot[id], x, &image[3 * id]);
    });
}

gran_status gran_get_velocities(const gran_system *sys, double *v, size_t n) {
    return copy_out(sys, v, n, &gran::Particles::v, "v");
}

gran_status gran_get_omegas(const gran_system *sys, double *omega, size_t n) {
    return copy_out(sys, omega, n, &gran::Particles::omega, "omega");
}

gran_status gran_get_forces(const gran_system *sys, double *f, size_t n) {
    return copy_out(sys, f, n, &gran::Particles::force, "f");
}

gran_status gran_get_torques(const gran_system *sys, double *t, size_t n) {
    return copy_out(sys, t, n, &gran::Particles::torque, "t");
}

gran_status gran_get_radii(const gran_system *sys, double *r, size_t n) {
    return copy_out(sys, r, n, &gran::Particles::radius, "r");
}

gran_status gran_get_masses(const gran_system *sys, double *m, size_t n) {
    return copy_out(sys, m, n, &gran::Particles::mass, "m");
}

gran_status gran_get_energy(const gran_system *sys, double *ke_translational,
                            double *ke_rotational) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(ke_translational, "ke_translational");
        need(ke_rotational, "ke_rotational");
        sys->sys.energy(*ke_translational, *ke_rotational);
    });
}

size_t gran_contact_count(const gran_system *sys) { return sys ? sys->sys.contact_count() : 0; }

size_t gran_neighbor_count(const gran_system *sys) { return sys ? sys->sys.neighbor_count() : 0; }

} // extern "C"
