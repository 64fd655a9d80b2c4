// The C ABI of "Input and output" in gran.h: argument checks, then io.hpp.
#include <string>

#include "capi_util.hpp"
#include "io.hpp"

namespace {

using namespace gran::capi;
using gran::fail;

} // namespace

extern "C" {

gran_status gran_read_lammps_data(gran_system *sys, const char *path, size_t *added) {
    if (added) *added = 0;
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        sys->sys.require_mutable();
        need(path, "path");
        const size_t n = gran::read_lammps_data(sys->sys, path);
        if (added) *added = n;
    });
}

gran_status gran_find_lammps_id(const gran_system *sys, int64_t lammps_id, int64_t *id) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(id, "id");
        const gran::Particles &p = sys->sys.particles();
        // -1 marks particles without a LAMMPS id, so only ids >= 1 are looked for
        for (size_t i = 0; i < p.size() && lammps_id >= 1; ++i)
            if (p.lammps_id(i) == lammps_id) {
                *id = p.id[i];
                return;
            }
        fail(GRAN_ERR_RANGE, "no particle has LAMMPS id lammps_id = " + std::to_string(lammps_id) +
                                 " (LAMMPS ids come from gran_read_lammps_data and are >= 1)");
    });
}

gran_status gran_get_lammps_ids(const gran_system *sys, int64_t *out, size_t n) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(out, "out");
        need_capacity(sys, n, "out");
        const gran::Particles &p = sys->sys.particles();
        p.in_id_order([&](size_t k, size_t i) { out[k] = p.lammps_id(i); });
    });
}

gran_status gran_write_lammps_dump(const gran_system *sys, const char *path, int append) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(path, "path");
        need_flag(append, "append");
        gran::write_lammps_dump(sys->sys, path, append != 0);
    });
}

gran_status gran_write_vtk(const gran_system *sys, const char *path) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(path, "path");
        gran::write_vtk(sys->sys, path);
    });
}

gran_status gran_write_vtk_walls(const gran_system *sys, const char *path, const double lo[3],
                                 const double hi[3]) {
    GRAN_REQUIRE_HANDLE(sys);
    return guarded(sys, [&] {
        need(path, "path");
        need_region(lo, hi, false);
        gran::write_vtk_walls(sys->sys, path, lo, hi);
    });
}

} // extern "C"
