// Changing who is in the system: random insertion, removal, types, and the
// per-particle wall history.
#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

#include "error.hpp"
#include "system.hpp"

namespace gran {

namespace {

// splitmix64: small, fast, and the same everywhere, so that a seed means one result.
struct Random {
    uint64_t state;
    double uniform() { // in [0, 1)
        uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        z ^= z >> 31;
        return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
    }
};

// Spheres already placed (existing particles, with their periodic images, and new
// ones), hashed into cells at least as wide as the largest contact distance, so that
// each try looks at the 27 cells around it.
class Occupancy {
    static constexpr double kMaxCells = double(1L << 40);

public:
    Occupancy(const Box &box, double width) : box_(box) {
        for (int a = 0; a < 3; ++a) {
            // on a periodic axis, a whole number of cells fits the period
            cells_[a] = box.periodic[a] ? static_cast<long>(std::clamp(std::floor(box.length(a) / width), 1.0, kMaxCells)) : 0;
            width_[a] = box.periodic[a] ? box.length(a) / static_cast<double>(cells_[a]) : width;
        }
    }

    void add(const double x[3], double r) {
        spheres_.push_back({{x[0], x[1], x[2]}, r});
        cells_of_[key(cell(x))].push_back(static_cast<uint32_t>(spheres_.size() - 1));
    }

    bool overlaps(const double x[3], double r) const {
        const Cell c = cell(x);
        std::vector<uint64_t> seen; // a short periodic axis visits a cell more than once
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    Cell n = {{c.v[0] + dx, c.v[1] + dy, c.v[2] + dz}};
                    for (int a = 0; a < 3; ++a)
                        if (cells_[a]) n.v[a] = ((n.v[a] % cells_[a]) + cells_[a]) % cells_[a];
                    const uint64_t k = key(n);
                    if (std::find(seen.begin(), seen.end(), k) != seen.end()) continue;
                    seen.push_back(k);
                    const auto found = cells_of_.find(k);
                    if (found == cells_of_.end()) continue;
                    for (const uint32_t s : found->second)
                        if (touching(spheres_[s], x, r)) return true;
                }
        return false;
    }

private:
    struct Sphere {
        double x[3], r;
    };
    struct Cell {
        long v[3];
    };

    bool touching(const Sphere &s, const double x[3], double r) const {
        double rsq = 0.0;
        for (int a = 0; a < 3; ++a) {
            double d = x[a] - s.x[a];
            if (box_.periodic[a]) d -= box_.length(a) * std::round(d / box_.length(a)); // nearest image
            rsq += d * d;
        }
        return rsq < (r + s.r) * (r + s.r);
    }
    Cell cell(const double x[3]) const {
        Cell c;
        for (int a = 0; a < 3; ++a) {
            // far-flung coordinates share the outermost cells: only the checks get longer
            c.v[a] = static_cast<long>(std::clamp(std::floor((x[a] - box_.lo[a]) / width_[a]), -kMaxCells, kMaxCells));
            if (cells_[a]) c.v[a] = std::clamp(c.v[a], 0L, cells_[a] - 1);
        }
        return c;
    }
    static uint64_t key(const Cell &c) { // FNV-1a; colliding cells only cost extra checks
        uint64_t k = 1469598103934665603ULL;
        for (long v : c.v) k = (k ^ static_cast<uint64_t>(v)) * 1099511628211ULL;
        return k;
    }

    const Box &box_;
    long cells_[3];
    double width_[3];
    std::vector<Sphere> spheres_;
    std::unordered_map<uint64_t, std::vector<uint32_t>> cells_of_;
};

} // namespace

namespace {

// Whether a sphere stays clear of a wall (on its side of a plane, inside a cylinder).
bool clear_of(const Wall &w, const double disp[3], const double x[3], double r) {
    const int a = w.axis;
    if (w.shape == Wall::Shape::plane) return w.side * (x[a] - (w.position + disp[a])) > r;
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const double db = x[b] - (w.center[0] + disp[b]), dc = x[c] - (w.center[1] + disp[c]);
    return w.radius - std::sqrt(db * db + dc * dc) > r;
}

} // namespace

void System::insert_random(const double lo[3], const double hi[3], size_t n, double rmin,
                           double rmax, double density, const double *v, uint64_t seed,
                           int64_t *ids, size_t *inserted) {
    constexpr int kTries = 1000;
    if (!box_.defined)
        fail(GRAN_ERR_STATE, "the box is not set; call gran_set_box before inserting particles");
    n = std::min(n, NeighborList::kMaxParticles - p_.size()); // "up to n": as many as may be
    // where centers may go: the region, less a radius, and inside the box on open axes
    double from[3], to[3];
    for (int a = 0; a < 3; ++a) {
        from[a] = box_.periodic[a] ? lo[a] : std::max(lo[a], box_.lo[a]);
        to[a] = box_.periodic[a] ? hi[a] : std::min(hi[a], box_.hi[a]);
        if (!(to[a] - from[a] > 2.0 * rmax))
            fail(GRAN_ERR_INVALID, std::string("the region [lo, hi] has no room along ") + axis_name(a) +
                                       " for a sphere of radius rmax = " + num(rmax) +
                                       " (inside the box, it spans [" + num(from[a]) + ", " +
                                       num(to[a]) + "]); enlarge the region or use smaller spheres");
    }
    double rmax_all = rmax;
    for (double r : p_.radius) rmax_all = std::max(rmax_all, r);
    Occupancy placed(box_, rmax + rmax_all);
    for (size_t i = 0; i < p_.size(); ++i) {
        double x[3];
        int32_t image[3];
        wrapped(i, x, image);
        placed.add(x, p_.radius[i]);
    }
    std::vector<double> disp(3 * walls_.size()), vel(3);
    for (size_t w = 0; w < walls_.size(); ++w) walls_[w].motion(time_, &disp[3 * w], vel.data());

    Random random{seed};
    std::vector<double> xs, radii;
    for (size_t k = 0; k < n; ++k) {
        const double r = rmin + (rmax - rmin) * random.uniform();
        bool done = false;
        for (int attempt = 0; attempt < kTries && !done; ++attempt) {
            double x[3];
            for (int a = 0; a < 3; ++a) x[a] = from[a] + r + (to[a] - from[a] - 2.0 * r) * random.uniform();
            double wrapped_x[3];
            for (int a = 0; a < 3; ++a) {
                wrapped_x[a] = x[a];
                int32_t image = 0;
                box_.wrap_far(a, wrapped_x[a], image);
            }
            done = !placed.overlaps(wrapped_x, r);
            for (size_t w = 0; w < walls_.size() && done; ++w) done = clear_of(walls_[w], &disp[3 * w], x, r);
            if (done) {
                placed.add(wrapped_x, r);
                xs.insert(xs.end(), x, x + 3);
                radii.push_back(r);
            }
        }
        if (!done) break; // the region is full
    }
    const size_t count = radii.size();
    std::vector<double> vs(3 * count), densities(count, density);
    for (size_t k = 0; k < count; ++k)
        for (int a = 0; a < 3; ++a) vs[3 * k + a] = v ? v[a] : 0.0;
    if (count) add_particles(count, xs.data(), vs.data(), nullptr, radii.data(), densities.data(), ids);
    if (inserted) *inserted = count;
}

void System::remove(const std::vector<size_t> &indices) {
    if (indices.empty()) return;
    const size_t n = p_.size();
    std::vector<unsigned char> gone(n, 0);
    for (size_t i : indices) gone[i] = 1;
    BulkVector<uint32_t> order;
    order.reserve(n);
    for (size_t i = 0; i < n; ++i)
        if (!gone[i]) order.push_back(static_cast<uint32_t>(i));
    const size_t kept = order.size();
    for (size_t i = 0; i < n; ++i)
        if (gone[i]) order.push_back(static_cast<uint32_t>(i));
    std::vector<int64_t> removed_ids;
    removed_ids.reserve(n - kept);
    for (size_t k = kept; k < n; ++k) removed_ids.push_back(p_.id[order[k]]);
    // the survivors' history goes with them (by ids, if the list holds none in place);
    // the removed ones' pairs are dropped, or go when the list is built again
    neighbors_.reorder(p_, order, Particles::Forces::moved, kept);
    p_.resize(kept);
    for (int64_t id : removed_ids) p_.slot[static_cast<size_t>(id)] = Particles::kNoSlot;
    pending_history_.erase(std::remove_if(pending_history_.begin(), pending_history_.end(),
                                          [&](const PendingHistory &h) { return !p_.live(h.lo) || !p_.live(h.hi); }),
                           pending_history_.end());
    needs_setup_ = true;
}

void System::set_types(const int32_t *types) {
    if (p_.type.empty()) p_.type.assign(p_.size(), 0); // the only step that can fail
    p_.scatter(p_.type, 1, types);
}

size_t System::set_frozen_type(int32_t type, bool frozen) {
    size_t count = 0;
    for (size_t i = 0; i < p_.size(); ++i)
        if (p_.type_of(i) == type) {
            set_frozen(i, frozen);
            ++count;
        }
    return count;
}

void System::wall_history(size_t i, int w, double shear[3]) const {
    wall(w);
    std::copy_n(&p_.wall_shear[3 * (p_.walls * i + static_cast<size_t>(w))], 3, shear);
}

void System::set_wall_history(size_t i, int w, const double shear[3]) {
    const Wall &wl = wall(w);
    if (!(wl.own_law ? wl.law : law_).has_history())
        fail(GRAN_ERR_STATE, "wall " + std::to_string(w) + " follows " +
                                 gran_model_name((wl.own_law ? wl.law : law_).model) +
                                 ", which keeps no shear history");
    std::copy_n(shear, 3, &p_.wall_shear[3 * (p_.walls * i + static_cast<size_t>(w))]);
    needs_setup_ = true;
}

} // namespace gran
