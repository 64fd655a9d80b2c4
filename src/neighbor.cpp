#include "neighbor.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "error.hpp"

namespace gran {

namespace {

// Uniform cells at least as wide as the largest pair cutoff, so that all
// partners of a particle lie in its own and the 26 adjacent cells.
struct Grid {
    double origin[3], inv_width[3];
    long cells[3];
    bool periodic[3];

    long cell_of(int axis, double x) const {
        const long c = static_cast<long>((x - origin[axis]) * inv_width[axis]);
        return std::clamp(c, 0L, cells[axis] - 1);
    }
    size_t flat(long cx, long cy, long cz) const {
        return static_cast<size_t>((cz * cells[1] + cy) * cells[0] + cx);
    }
    size_t total() const { return static_cast<size_t>(cells[0] * cells[1] * cells[2]); }
};

double largest_cutoff(const Particles &p, double skin) {
    double rmax = 0.0;
    for (double r : p.radius) rmax = std::max(rmax, r);
    return 2.0 * rmax + skin;
}

Grid make_grid(const Particles &p, const Box &box, double skin) {
    const double cutoff = largest_cutoff(p, skin);
    const size_t n = p.size();
    Grid g;
    long min_cells[3];
    double extent[3];
    for (int a = 0; a < 3; ++a) {
        double lo = box.lo[a], hi = box.hi[a];
        if (!box.periodic[a]) {
            // the grid follows the particles, wherever they have gone
            lo = hi = n ? p.x[a] : 0.0;
            for (size_t i = 0; i < n; ++i) {
                lo = std::min(lo, p.x[3 * i + a]);
                hi = std::max(hi, p.x[3 * i + a]);
            }
        }
        g.periodic[a] = box.periodic[a];
        g.origin[a] = lo;
        extent[a] = hi - lo;
        min_cells[a] = box.periodic[a] ? 3 : 1;
        // (no particles: cutoff 0, one cell or three)
        const double fit = cutoff > 0.0 ? std::min(std::floor(extent[a] / cutoff), double(1L << 20)) : 0.0;
        g.cells[a] = std::max(min_cells[a], static_cast<long>(fit));
    }
    // A dilute system in a large domain does not need more cells than particles:
    // coarsen the axis with the most cells first, so that one particle far away
    // along one axis does not merge the cells of the others.
    const size_t max_cells = std::max<size_t>(2 * n, 64);
    while (g.total() > max_cells) {
        int widest = -1;
        for (int a = 0; a < 3; ++a)
            if (g.cells[a] > min_cells[a] && (widest < 0 || g.cells[a] > g.cells[widest])) widest = a;
        if (widest < 0) break;
        g.cells[widest] = std::max(min_cells[widest], g.cells[widest] / 2);
    }
    for (int a = 0; a < 3; ++a)
        g.inv_width[a] = extent[a] > 0.0 ? static_cast<double>(g.cells[a]) / extent[a] : 0.0;
    return g;
}

} // namespace

void NeighborList::check_box(const Particles &p, const Box &box, double skin) {
    const double cutoff = largest_cutoff(p, skin);
    for (int a = 0; a < 3; ++a) {
        if (box.periodic[a] && box.length(a) < 3.0 * cutoff)
            fail(GRAN_ERR_STATE,
                 std::string("periodic box length ") + num(box.length(a)) + " along " +
                     axis_name(a) + " is shorter than 3 x (largest diameter + skin) = " +
                     num(3.0 * cutoff) +
                     "; enlarge the box, or make the axis non-periodic");
    }
}

namespace {

// Particles binned by cell (a counting sort), for the stencil search.
struct Bins {
    std::vector<uint32_t> start, particles; // start: one per cell, plus an end

    // Within a cell, particles come in id order: the binning then depends on the
    // positions and ids alone, never on the storage order it starts from.
    Bins(const Particles &p, const Grid &g) : start(g.total() + 1, 0), particles(p.size()) {
        const size_t n = p.size();
        for (size_t i = 0; i < n; ++i) ++start[cell_of(p, g, i) + 1];
        for (size_t c = 0; c < g.total(); ++c) start[c + 1] += start[c];
        std::vector<uint32_t> fill(start.begin(), start.end() - 1);
        p.in_id_order([&](size_t, size_t i) { particles[fill[cell_of(p, g, i)]++] = static_cast<uint32_t>(i); });
    }
    static size_t cell_of(const Particles &p, const Grid &g, size_t i) {
        const double *xi = &p.x[3 * i];
        return g.flat(g.cell_of(0, xi[0]), g.cell_of(1, xi[1]), g.cell_of(2, xi[2]));
    }
};

// Call visit(i, entry) once for each pair closer than Ri + Rj + skin, i being the
// lower index and entry packing the partner j with the shift of j's image. Cells
// are paired with a half stencil, so each pair of cells is searched once.
// Frozen pairs are skipped.
template <class Visit>
void for_each_pair(const Particles &p, const Grid &g, const Bins &bins, const double (*shift)[3],
                   double skin, Visit &&visit) {
    for (long cz = 0; cz < g.cells[2]; ++cz)
        for (long cy = 0; cy < g.cells[1]; ++cy)
            for (long cx = 0; cx < g.cells[0]; ++cx) {
                const size_t home = g.flat(cx, cy, cz);
                const long ci[3] = {cx, cy, cz};
                for (int offset = 13; offset < 27; ++offset) { // (0,0,0) and the 13 after it
                    const int d[3] = {offset % 3 - 1, (offset / 3) % 3 - 1, offset / 9 - 1};
                    long c[3];
                    int s[3];
                    bool inside = true;
                    for (int a = 0; a < 3; ++a) {
                        c[a] = ci[a] + d[a];
                        s[a] = c[a] < 0 ? -1 : c[a] >= g.cells[a] ? 1 : 0;
                        if (s[a] != 0 && !g.periodic[a]) inside = false;
                        c[a] -= s[a] * g.cells[a];
                    }
                    if (!inside) continue;
                    const uint32_t code = (s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1);
                    const double *sh = shift[code];
                    const size_t other = g.flat(c[0], c[1], c[2]);
                    for (uint32_t ka = bins.start[home]; ka < bins.start[home + 1]; ++ka) {
                        const uint32_t a = bins.particles[ka];
                        const double *xa = &p.x[3 * a];
                        const uint32_t kb0 = other == home ? ka + 1 : bins.start[other];
                        for (uint32_t kb = kb0; kb < bins.start[other + 1]; ++kb) {
                            const uint32_t b = bins.particles[kb];
                            if (p.frozen[a] && p.frozen[b]) continue;
                            const double cut = p.radius[a] + p.radius[b] + skin;
                            double rsq = 0.0;
                            for (int k = 0; k < 3; ++k) {
                                const double del = xa[k] - (p.x[3 * b + k] + sh[k]);
                                rsq += del * del;
                            }
                            if (!(rsq < cut * cut)) continue;
                            // listed under the lower index; seen from b, the shift is negated
                            if (a < b) visit(a, b | (code << 27));
                            else visit(b, a | ((26 - code) << 27));
                        }
                    }
                }
            }
}

} // namespace

std::vector<uint32_t> NeighborList::cell_order(const Particles &p, const Box &box) {
    // cells one diameter wide, whatever the skin, so that the order is the same
    // for any skin
    const Grid g = make_grid(p, box, 0.0);
    return Bins(p, g).particles;
}

void NeighborList::release(const Particles &p) {
    // Touching pairs have nonzero history; key it by the pair's ids, lower id first,
    // with the sign that goes with that orientation. (Should this run out of memory
    // halfway, the list stays and is set aside again next time: a pair carried twice
    // carries the same values.)
    for (size_t i = 0; i < rows() && !slot_.empty(); ++i)
        for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e) {
            const double *s = history_of(i, e);
            if (!s || (s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0)) continue;
            const int64_t a = p.id[i], b = p.id[partner(entry_[e])];
            const double sign = a < b ? 1.0 : -1.0;
            carried_.push_back({std::min(a, b), std::max(a, b), {sign * s[0], sign * s[1], sign * s[2]}});
        }
    if (!entry_.empty()) size_hint_ = entry_.size();
    std::vector<uint32_t>().swap(entry_);
    std::vector<uint32_t>().swap(slot_);
    std::vector<HistoryPool>().swap(pools_);
    std::vector<uint32_t>().swap(row_start_);
    std::vector<double>().swap(xhold_);
}

void NeighborList::build(const Particles &p, const Box &box, double skin, bool keep_history) {
    release(p);
    const size_t n = p.size();
    for (int code = 0; code < 27; ++code) {
        const int s[3] = {code % 3 - 1, (code / 3) % 3 - 1, code / 9 - 1};
        for (int a = 0; a < 3; ++a) shift_[code][a] = s[a] == 0 ? 0.0 : s[a] * box.length(a);
    }
    const Grid g = make_grid(p, box, skin);
    const Bins bins(p, g);

    // one search collects the pairs, a counting sort by row lays them out
    std::vector<uint64_t> pairs;
    pairs.reserve(size_hint_ + size_hint_ / 8 + 16);
    for_each_pair(p, g, bins, shift_, skin,
                  [&](uint32_t i, uint32_t e) { pairs.push_back(uint64_t(i) << 32 | e); });
    std::vector<uint32_t> start(n + 1, 0);
    for (const uint64_t pr : pairs) ++start[(pr >> 32) + 1];
    uint64_t total = 0;
    for (size_t i = 0; i < n; ++i) {
        total += start[i + 1];
        if (total > UINT32_MAX)
            fail(GRAN_ERR_NOMEM, "the neighbor list would exceed 2^32 pairs; use a smaller skin");
        start[i + 1] = static_cast<uint32_t>(total);
    }
    std::vector<uint32_t> entry(start[n]);
    {
        std::vector<uint32_t> fill(start.begin(), start.end() - 1);
        for (const uint64_t pr : pairs) entry[fill[pr >> 32]++] = static_cast<uint32_t>(pr);
    }
    std::vector<uint64_t>().swap(pairs);
    // Rows sorted by partner: the order in which forces are summed then does not
    // depend on the grid, and so not on the skin. Rows are short: insertion sort.
    for (size_t i = 0; i < n; ++i) {
        uint32_t *row = entry.data() + start[i];
        const size_t len = start[i + 1] - start[i];
        for (size_t a = 1; a < len; ++a) {
            const uint32_t e = row[a];
            size_t b = a;
            for (; b > 0 && partner(row[b - 1]) > partner(e); --b) row[b] = row[b - 1];
            row[b] = e;
        }
    }

    std::vector<uint32_t> slot;
    std::vector<HistoryPool> pools;
    if (keep_history) {
        slot.assign(entry.size(), kNoHistory);
        const RowBlocks blocks(n);
        pools.resize(blocks.count());
        // the pair is listed under its lower storage index, if it still is
        const auto listed = [&](const CarriedHistory &c, uint32_t &i, size_t &e, double &sign) {
            if (!p.live(c.lo) || !p.live(c.hi)) return false; // removed since
            const uint32_t a = p.slot[static_cast<size_t>(c.lo)], b = p.slot[static_cast<size_t>(c.hi)];
            i = std::min(a, b);
            const uint32_t j = std::max(a, b);
            sign = i == a ? 1.0 : -1.0; // the carried shear goes with x_lo - x_hi
            for (e = start[i]; e < start[i + 1]; ++e)
                if (partner(entry[e]) == j) return true;
            return false;
        };
        // room for the pairs that touch now, and some to spare, so that the pools seldom
        // grow between builds
        std::vector<size_t> touching(pools.size(), 0);
        for (size_t i = 0; i < n; ++i)
            for (uint32_t e = start[i]; e < start[i + 1]; ++e) {
                const uint32_t j = partner(entry[e]);
                const double *sh = shift_[shift_code(entry[e])];
                double rsq = 0.0;
                for (int k = 0; k < 3; ++k) {
                    const double d = p.x[3 * i + k] - (p.x[3 * j + k] + sh[k]);
                    rsq += d * d;
                }
                const double radsum = p.radius[i] + p.radius[j];
                touching[blocks.of(i)] += rsq < radsum * radsum;
            }
        for (size_t b = 0; b < pools.size(); ++b) pools[b].reserve(touching[b] + touching[b] / 8 + 4);
        uint32_t i;
        size_t e;
        double sign;
        for (const CarriedHistory &c : carried_)
            if (listed(c, i, e, sign)) {
                HistoryPool &pool = pools[blocks.of(i)];
                if (slot[e] == kNoHistory) slot[e] = pool.take();
                for (int k = 0; k < 3; ++k) pool.shear(slot[e])[k] = sign * c.shear[k];
            }
    }
    std::vector<double> xhold(p.x.begin(), p.x.end());

    row_start_.swap(start);
    entry_.swap(entry);
    slot_.swap(slot);
    pools_.swap(pools);
    malformed_history_ = false;
    xhold_.swap(xhold);
    std::vector<CarriedHistory>().swap(carried_);
}

void NeighborList::export_history(std::vector<double> &history, std::vector<unsigned char> &set) const {
    history.clear();
    set.clear();
    if (slot_.empty()) return;
    history.assign(3 * entry_.size(), 0.0);
    set.assign(entry_.size(), 0);
    for (size_t i = 0; i < rows(); ++i)
        for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
            if (const double *s = history_of(i, e)) {
                std::copy(s, s + 3, &history[3 * e]);
                set[e] = 1;
            }
}

void NeighborList::import_history(const std::vector<double> &history, const std::vector<unsigned char> &set) {
    slot_.clear();
    pools_.clear();
    malformed_history_ = false;
    if (history.empty() && set.empty()) return;
    // the rows must make sense before they are used to place the history
    bool rows_ok = !row_start_.empty() && row_start_.front() == 0 && row_start_.back() == entry_.size();
    for (size_t i = 0; rows_ok && i + 1 < row_start_.size(); ++i) rows_ok = row_start_[i] <= row_start_[i + 1];
    if (!rows_ok || history.size() != 3 * entry_.size() || set.size() != entry_.size()) {
        malformed_history_ = true;
        return;
    }
    slot_.assign(entry_.size(), kNoHistory);
    pools_.resize(blocks().count());
    for (size_t i = 0; i < rows(); ++i)
        for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
            if (set[e]) std::copy(&history[3 * e], &history[3 * e] + 3, history_for(i, e));
}

} // namespace gran
