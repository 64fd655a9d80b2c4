// The C ABI: argument validation, exception-to-status translation, id-ordered
// copies. No physics lives here.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "capi_util.hpp"
#include "checkpoint.hpp"
#include "io.hpp"
#include "error.hpp"
#include "gran.h"
#include "system.hpp"

namespace {

using namespace gran::capi;
using gran::fail;
using gran::num;

// Enum arguments are read as the integers they are, so that a value outside the
// enum is not undefined behaviour before it can be rejected.
template <class Enum> int as_int(const Enum &value) {
    int code;
    static_assert(sizeof code == sizeof value, "enums are int-sized");
    std::memcpy(&code, &value, sizeof code);
    return code;
}

void need_positive(double value, const std::string &name) {
    need_finite(value, name);
    if (!(value > 0.0)) fail(GRAN_ERR_INVALID, name + " = " + num(value) + " must be > 0");
}

void need_nonnegative(double value, const std::string &name) {
    need_finite(value, name);
    if (value < 0.0) fail(GRAN_ERR_INVALID, name + " = " + num(value) + " must be >= 0");
}

// (an element is named only once it fails: the name took longer to build than the test,
// and bulk calls such as gran_set_external() come every step in a coupled code)
void need_all_finite(const double *a, size_t count, const char *name) {
    for (size_t k = 0; k < count; ++k)
        if (!std::isfinite(a[k])) need_finite(a[k], element(name, k));
}

void need_all_positive(const double *a, size_t count, const char *name) {
    for (size_t k = 0; k < count; ++k)
        if (!(a[k] > 0.0 && std::isfinite(a[k]))) need_positive(a[k], element(name, k));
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


void need_axis(int axis, const char *name = "axis") {
    if (axis < 0 || axis > 2)
        fail(GRAN_ERR_INVALID, std::string(name) + " = " + std::to_string(axis) +
                                   " must be 0 (x), 1 (y) or 2 (z)");
}

void need_model(const gran_model &model) {
    if (!valid_model(model))
        fail(GRAN_ERR_INVALID, "model = " + std::to_string(as_int(model)) +
                                   " is not a gran_model (GRAN_HOOKE .. GRAN_HERTZIAN)");
}

// The checks gran_set_pair_style and gran_set_wall_pair_style share.
void need_law(const gran_model &model, double kn, double gamma_n, double xmu, int dampflag) {
    need_model(model);
    need_positive(kn, "kn");
    need_nonnegative(gamma_n, "gamma_n");
    need_nonnegative(xmu, "xmu");
    need_flag(dampflag, "dampflag");
}

// The storage index of a particle id passed as the argument name.
size_t index_named(const gran_system *sys, int64_t id, const char *name) {
    try {
        return sys->sys.index_of(id);
    } catch (const gran::Error &e) {
        fail(e.status(), std::string(name) + " = " + std::to_string(id) + ": " + e.what());
    }
}

// Two distinct particle ids, as storage indices.
std::pair<size_t, size_t> need_pair(const gran_system *sys, int64_t i, int64_t j) {
    if (i == j)
        fail(GRAN_ERR_INVALID, "i = j = " + std::to_string(i) + ": a contact needs two particles");
    return {index_named(sys, i, "i"), index_named(sys, j, "j")};
}

// A fresh system into *out, then the checkpoint read into it; on failure the system
// stays empty and holds the message (SQLite's convention for open).
template <class Read> gran_status load_into(gran_system **out, Read &&read) {
    if (!out) return GRAN_ERR_INVALID;
    if (gran_create(out) != GRAN_OK) return GRAN_ERR_NOMEM;
    gran_system *sys = *out;
    return guarded(sys, [&] {
        std::unique_ptr<gran::System> loaded = read();
        std::swap(sys->sys, *loaded);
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
    case GRAN_ERR_CALLBACK: return "stopped by the post-force callback";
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
        sys->sys.require_mutable();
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
        sys->sys.require_mutable();
        need_positive(dt, "dt");
        sys->sys.set_timestep(dt);
    });
}

gran_status gran_set_gravity(gran_system *sys, const double g[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(g, "g");
        need_all_finite(g, 3, "g");
        sys->sys.set_gravity(g);
    });
}

gran_status gran_set_skin(gran_system *sys, double skin) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_positive(skin, "skin");
        sys->sys.set_skin(skin);
    });
}

gran_status gran_set_pair_style(gran_system *sys, gran_model model, double kn, double gamma_n,
                                double xmu, int dampflag) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_law(model, kn, gamma_n, xmu, dampflag);
        sys->sys.set_pair_style(model, kn, gamma_n, xmu, dampflag);
    });
}

gran_status gran_set_tangential(gran_system *sys, double kt, double gamma_t) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_nonnegative(kt, "kt");
        need_nonnegative(gamma_t, "gamma_t");
        sys->sys.set_tangential(kt, gamma_t);
    });
}

gran_status gran_set_limit_damping(gran_system *sys, int on) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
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
        sys->sys.require_mutable();
        if (nthreads < 1)
            fail(GRAN_ERR_INVALID, "nthreads = " + std::to_string(nthreads) + " must be >= 1");
        const size_t most = gran::supported_threads();
        if (static_cast<size_t>(nthreads) > most)
            fail(GRAN_ERR_RANGE, "nthreads = " + std::to_string(nthreads) + " exceeds the " +
                                     std::to_string(most) + " this build of libgran supports" +
                                     (most == 1 ? " (it was built without OpenMP)" : ""));
        sys->sys.set_threads(static_cast<size_t>(nthreads));
    });
}

gran_status gran_add_particles(gran_system *sys, size_t n, const double *x, const double *v,
                               const double *omega, const double *radius,
                               const double *density, int64_t *ids) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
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
        sys->sys.require_mutable();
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
        sys->sys.require_mutable();
        need(x, "x");
        need_exact_count(sys, n);
        need_all_finite(x, 3 * n, "x");
        sys->sys.set_positions(x);
    });
}

gran_status gran_set_velocities(gran_system *sys, const double *v, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(v, "v");
        need_exact_count(sys, n);
        need_all_finite(v, 3 * n, "v");
        sys->sys.set_velocities(v);
    });
}

gran_status gran_set_omegas(gran_system *sys, const double *omega, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(omega, "omega");
        need_exact_count(sys, n);
        need_all_finite(omega, 3 * n, "omega");
        sys->sys.set_omegas(omega);
    });
}

gran_status gran_step(gran_system *sys, int64_t nsteps) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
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
        p.in_id_order([&](size_t k, size_t i) { sys->sys.wrapped(i, &x[3 * k], image); });
    });
}

gran_status gran_get_images(const gran_system *sys, int32_t *image, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(image, "image");
        need_capacity(sys, n, "image");
        double x[3];
        const gran::Particles &p = sys->sys.particles();
        p.in_id_order([&](size_t k, size_t i) { sys->sys.wrapped(i, x, &image[3 * k]); });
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

gran_status gran_get_profile(const gran_system *sys, gran_profile *out) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(out, "out");
        *out = sys->sys.profile();
    });
}

gran_status gran_reset_profile(gran_system *sys) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        sys->sys.reset_profile();
    });
}

// ---- walls ----------------------------------------------------------------------------

gran_status gran_add_wall_plane(gran_system *sys, int axis, double position, int side,
                                int *wall_id) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_axis(axis);
        need_finite(position, "position");
        if (side != 1 && side != -1)
            fail(GRAN_ERR_INVALID, "side = " + std::to_string(side) +
                                       " must be +1 (particles above the plane) or -1 (below)");
        gran::Wall w;
        w.shape = gran::Wall::Shape::plane;
        w.axis = axis;
        w.position = position;
        w.side = side;
        const size_t id = sys->sys.add_wall(w);
        if (wall_id) *wall_id = static_cast<int>(id);
    });
}

gran_status gran_add_wall_cylinder(gran_system *sys, int axis, double c1, double c2,
                                   double radius, int *wall_id) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_axis(axis);
        need_finite(c1, "c1");
        need_finite(c2, "c2");
        need_positive(radius, "radius");
        gran::Wall w;
        w.shape = gran::Wall::Shape::cylinder;
        w.axis = axis;
        w.center[0] = c1;
        w.center[1] = c2;
        w.radius = radius;
        const size_t id = sys->sys.add_wall(w);
        if (wall_id) *wall_id = static_cast<int>(id);
    });
}

size_t gran_wall_count(const gran_system *sys) { return sys ? sys->sys.wall_count() : 0; }

gran_status gran_set_wall_pair_style(gran_system *sys, int wall_id, gran_model model, double kn,
                                     double gamma_n, double xmu, int dampflag) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        sys->sys.wall(wall_id);
        need_law(model, kn, gamma_n, xmu, dampflag);
        sys->sys.set_wall_law(wall_id, model, kn, gamma_n, xmu, dampflag);
    });
}

gran_status gran_set_wall_tangential(gran_system *sys, int wall_id, double kt, double gamma_t) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        sys->sys.wall(wall_id);
        need_nonnegative(kt, "kt");
        need_nonnegative(gamma_t, "gamma_t");
        sys->sys.set_wall_tangential(wall_id, kt, gamma_t);
    });
}

gran_status gran_set_wall_wiggle(gran_system *sys, int wall_id, int axis, double amplitude,
                                 double period) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        sys->sys.wall(wall_id);
        need_axis(axis);
        need_finite(amplitude, "amplitude");
        need_positive(period, "period");
        sys->sys.set_wall_wiggle(wall_id, axis, amplitude, period);
    });
}

gran_status gran_set_wall_shear(gran_system *sys, int wall_id, int axis, double velocity) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        sys->sys.wall(wall_id);
        need_axis(axis);
        need_finite(velocity, "velocity");
        sys->sys.set_wall_shear(wall_id, axis, velocity);
    });
}

gran_status gran_get_wall_force(const gran_system *sys, int wall_id, double f[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(f, "f");
        std::copy_n(sys->sys.wall(wall_id).force, 3, f);
    });
}

gran_status gran_get_wall_motion(const gran_system *sys, int wall_id, double displacement[3],
                                 double velocity[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        double d[3], v[3];
        sys->sys.wall(wall_id).motion(sys->sys.current_time(), d, v);
        if (displacement) std::copy_n(d, 3, displacement);
        if (velocity) std::copy_n(v, 3, velocity);
    });
}

// ---- insertion, removal, types -----------------------------------------------------------

gran_status gran_insert_random(gran_system *sys, const double lo[3], const double hi[3], size_t n,
                               double rmin, double rmax, double density, const double v[3],
                               uint64_t seed, int64_t *ids, size_t *inserted) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_region(lo, hi, false);
        need_positive(rmin, "rmin");
        need_finite(rmax, "rmax");
        if (rmax < rmin)
            fail(GRAN_ERR_INVALID, "rmax = " + num(rmax) + " must be >= rmin = " + num(rmin));
        need_positive(density, "density");
        if (v) need_all_finite(v, 3, "v");
        if (inserted) *inserted = 0;
        sys->sys.insert_random(lo, hi, n, rmin, rmax, density, v, seed, ids, inserted);
    });
}

gran_status gran_remove_particles(gran_system *sys, size_t n, const int64_t *ids) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        if (n == 0) return;
        need(ids, "ids");
        std::vector<size_t> indices(n);
        for (size_t k = 0; k < n; ++k) indices[k] = sys->sys.index_of(ids[k]);
        std::vector<size_t> sorted(indices);
        std::sort(sorted.begin(), sorted.end());
        const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
        if (twice != sorted.end())
            fail(GRAN_ERR_INVALID, "id " + std::to_string(sys->sys.particles().id[*twice]) +
                                       " is given more than once in ids; give each id once");
        sys->sys.remove(indices);
    });
}

gran_status gran_remove_in_region(gran_system *sys, const double lo[3], const double hi[3],
                                  size_t *removed) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_region(lo, hi, true); // "everything below the outlet" is a region too
        std::vector<size_t> inside;
        const gran::Particles &p = sys->sys.particles();
        for (size_t i = 0; i < p.size(); ++i) {
            double x[3];
            int32_t image[3];
            sys->sys.wrapped(i, x, image);
            bool in = true;
            for (int a = 0; a < 3; ++a) in = in && x[a] >= lo[a] && x[a] < hi[a];
            if (in) inside.push_back(i);
        }
        sys->sys.remove(inside);
        if (removed) *removed = inside.size();
    });
}

gran_status gran_set_types(gran_system *sys, const int32_t *types, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(types, "types");
        need_exact_count(sys, n);
        sys->sys.set_types(types);
    });
}

gran_status gran_get_types(const gran_system *sys, int32_t *types, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(types, "types");
        need_capacity(sys, n, "types");
        const gran::Particles &p = sys->sys.particles();
        p.in_id_order([&](size_t k, size_t i) { types[k] = p.type_of(i); });
    });
}

gran_status gran_set_frozen_type(gran_system *sys, int32_t type, int frozen) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_flag(frozen, "frozen");
        const gran::Particles &p = sys->sys.particles();
        bool found = false;
        for (size_t i = 0; i < p.size() && !found; ++i) found = p.type_of(i) == type;
        if (!found)
            fail(GRAN_ERR_RANGE, "no particle has type " + std::to_string(type) +
                                     "; set types with gran_set_types first");
        sys->sys.set_frozen_type(type, frozen != 0);
    });
}

// ---- external forces, callback ------------------------------------------------------------

gran_status gran_set_external(gran_system *sys, const double *f, const double *torque, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_exact_count(sys, n);
        if (f) need_all_finite(f, 3 * n, "f");
        if (torque) need_all_finite(torque, 3 * n, "torque");
        sys->sys.set_external(f, torque);
    });
}

gran_status gran_clear_external(gran_system *sys) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        sys->sys.clear_external();
    });
}

gran_status gran_set_post_force_callback(gran_system *sys, gran_post_force_fn fn, void *user) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        std::function<int()> callback;
        if (fn) callback = [sys, fn, user] { return fn(sys, user); };
        sys->sys.set_post_force_callback(std::move(callback));
    });
}

gran_status gran_set_progress_callback(gran_system *sys, gran_progress_fn fn, int64_t every,
                                       void *user) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        if (every < 1)
            fail(GRAN_ERR_INVALID, "every = " + std::to_string(every) + " must be >= 1");
        std::function<int(const gran_progress &)> callback;
        if (fn) callback = [fn, user](const gran_progress &p) { return fn(&p, user); };
        sys->sys.set_progress_callback(std::move(callback), every);
    });
}

gran_status gran_add_forces(gran_system *sys, const double *f, const double *torque, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_in_callback();
        need_exact_count(sys, n);
        if (f) need_all_finite(f, 3 * n, "f");
        if (torque) need_all_finite(torque, 3 * n, "torque");
        sys->sys.add_forces(f, torque);
    });
}

// ---- contacts, energy, stress ----------------------------------------------------------------

gran_status gran_track_contacts(gran_system *sys, int on) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need_flag(on, "on");
        sys->sys.track_contacts(on != 0);
    });
}

gran_status gran_get_contacts(const gran_system *sys, gran_contact *out, size_t capacity,
                              size_t *count) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(count, "count");
        const std::vector<gran_contact> &records = sys->sys.tracked().records();
        *count = records.size();
        if (!out && capacity == 0) return;
        need(out, "out");
        if (capacity < records.size())
            fail(GRAN_ERR_RANGE, "capacity = " + std::to_string(capacity) + " but there are " +
                                     std::to_string(records.size()) +
                                     " contacts; pass a buffer of at least *count records");
        gran::sorted_contacts(records, out);
    });
}

gran_status gran_get_contact_history(const gran_system *sys, int64_t i, int64_t j,
                                     double shear[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(shear, "shear");
        const auto ij = need_pair(sys, i, j);
        sys->sys.contact_history(ij.first, ij.second, shear);
    });
}

gran_status gran_set_contact_history(gran_system *sys, int64_t i, int64_t j,
                                     const double shear[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(shear, "shear");
        need_all_finite(shear, 3, "shear");
        const auto ij = need_pair(sys, i, j);
        sys->sys.set_contact_history(ij.first, ij.second, shear);
    });
}

gran_status gran_get_wall_contact_history(const gran_system *sys, int64_t id, int wall_id,
                                          double shear[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(shear, "shear");
        sys->sys.wall_history(sys->sys.index_of(id), wall_id, shear);
    });
}

gran_status gran_set_wall_contact_history(gran_system *sys, int64_t id, int wall_id,
                                          const double shear[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(shear, "shear");
        need_all_finite(shear, 3, "shear");
        const size_t i = sys->sys.index_of(id);
        sys->sys.set_wall_history(i, wall_id, shear);
    });
}

gran_status gran_get_energy_budget(const gran_system *sys, gran_energy *e) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(e, "e");
        sys->sys.energy_budget(*e);
    });
}

gran_status gran_get_stress(const gran_system *sys, double s[6]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(s, "s");
        sys->sys.stress(s);
    });
}

// ---- checkpoints -----------------------------------------------------------------------------

gran_status gran_save(const gran_system *sys, const char *path) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable(); // mid-step state is no checkpoint
        need(path, "path");
        gran::write_atomically(path, gran::save_checkpoint(sys->sys));
    });
}

gran_status gran_save_buffer(const gran_system *sys, void *buffer, size_t capacity, size_t *size) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(size, "size");
        const std::string bytes = gran::save_checkpoint(sys->sys);
        *size = bytes.size();
        if (!buffer && capacity == 0) return;
        need(buffer, "buffer");
        if (capacity < bytes.size())
            fail(GRAN_ERR_RANGE, "capacity = " + std::to_string(capacity) + " but the checkpoint takes " +
                                     std::to_string(bytes.size()) + " bytes; pass a buffer of *size bytes");
        std::memcpy(buffer, bytes.data(), bytes.size());
    });
}


gran_status gran_load(const char *path, gran_system **out) {
    if (!path) {
        if (out) *out = nullptr;
        return GRAN_ERR_INVALID;
    }
    return load_into(out, [&] {
        const std::string bytes = gran::read_file(path);
        return gran::load_checkpoint(reinterpret_cast<const unsigned char *>(bytes.data()), bytes.size());
    });
}

gran_status gran_load_buffer(const void *buffer, size_t size, gran_system **out) {
    if (!buffer && size > 0) {
        if (out) *out = nullptr;
        return GRAN_ERR_INVALID;
    }
    return load_into(out, [&] {
        static const unsigned char nothing = 0;
        return gran::load_checkpoint(buffer ? static_cast<const unsigned char *>(buffer) : &nothing, size);
    });
}

} // extern "C"
