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
        const double fit = std::min(std::floor(extent[a] / cutoff), double(1L << 20));
        g.cells[a] = std::max(min_cells[a], static_cast<long>(fit));
    }
    // A dilute system in a large domain does not need more cells than particles.
    const size_t max_cells = std::max<size_t>(2 * n, 64);
    bool shrunk = true;
    while (g.total() > max_cells && shrunk) {
        shrunk = false;
        for (int a = 0; a < 3; ++a) {
            if (g.cells[a] > min_cells[a]) {
                g.cells[a] = std::max(min_cells[a], g.cells[a] / 2);
                shrunk = true;
            }
        }
    }
    for (int a = 0; a < 3; ++a)
        g.inv_width[a] = extent[a] > 0.0 ? static_cast<double>(g.cells[a]) / extent[a] : 0.0;
    return g;
}

// Merge the history of one row: both rows are sorted by partner index.
void carry_row(const uint32_t *old_e, const double *old_h, size_t old_n,
               const uint32_t *new_e, double *new_h, size_t new_n) {
    size_t a = 0;
    for (size_t b = 0; b < new_n && a < old_n; ++b) {
        const uint32_t j = NeighborList::partner(new_e[b]);
        while (a < old_n && NeighborList::partner(old_e[a]) < j) ++a;
        if (a < old_n && NeighborList::partner(old_e[a]) == j)
            std::copy(old_h + 3 * a, old_h + 3 * a + 3, new_h + 3 * b);
    }
}

} // namespace

void NeighborList::check_box(const Particles &p, const Box &box, double skin) {
    const double cutoff = largest_cutoff(p, skin);
    for (int a = 0; a < 3; ++a) {
        if (box.periodic[a] && box.length(a) < 3.0 * cutoff)
            fail(GRAN_ERR_STATE,
                 std::string("periodic box length ") + num(box.length(a)) + " along " +
                     "xyz"[a] + " is shorter than 3 x (largest diameter + skin) = " +
                     num(3.0 * cutoff) +
                     "; enlarge the box, or make the axis non-periodic");
    }
}

void NeighborList::build(const Particles &p, const Box &box, double skin, bool keep_history) {
    check_box(p, box, skin);
    const size_t n = p.size();
    const Grid g = make_grid(p, box, skin);

    // bin particles: counting sort by cell
    std::vector<uint32_t> cell_start(g.total() + 1, 0), cell_of(n), binned(n);
    for (size_t i = 0; i < n; ++i) {
        const double *xi = &p.x[3 * i];
        const size_t c = g.flat(g.cell_of(0, xi[0]), g.cell_of(1, xi[1]), g.cell_of(2, xi[2]));
        cell_of[i] = static_cast<uint32_t>(c);
        ++cell_start[c + 1];
    }
    for (size_t c = 0; c < g.total(); ++c) cell_start[c + 1] += cell_start[c];
    {
        std::vector<uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
        for (size_t i = 0; i < n; ++i) binned[fill[cell_of[i]]++] = static_cast<uint32_t>(i);
    }

    for (int code = 0; code < 27; ++code) {
        const int s[3] = {code % 3 - 1, (code / 3) % 3 - 1, code / 9 - 1};
        for (int a = 0; a < 3; ++a) shift_[code][a] = s[a] * box.length(a);
    }

    std::vector<size_t> new_start(n + 1, 0);
    std::vector<uint32_t> new_entry;
    new_entry.reserve(entry_.size() + entry_.size() / 8 + n);

    for (size_t i = 0; i < n; ++i) {
        const double *xi = &p.x[3 * i];
        const double ri = p.radius[i];
        const long ci[3] = {g.cell_of(0, xi[0]), g.cell_of(1, xi[1]), g.cell_of(2, xi[2])};
        const size_t row = new_entry.size();
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int d[3] = {dx, dy, dz};
                    long c[3];
                    int s[3];
                    bool inside = true;
                    for (int a = 0; a < 3; ++a) {
                        c[a] = ci[a] + d[a];
                        s[a] = 0;
                        if (c[a] < 0) {
                            if (!g.periodic[a]) inside = false;
                            c[a] += g.cells[a];
                            s[a] = -1;
                        } else if (c[a] >= g.cells[a]) {
                            if (!g.periodic[a]) inside = false;
                            c[a] -= g.cells[a];
                            s[a] = 1;
                        }
                    }
                    if (!inside) continue;
                    const uint32_t code = (s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1);
                    const double *sh = shift_[code];
                    const size_t cell = g.flat(c[0], c[1], c[2]);
                    for (uint32_t k = cell_start[cell]; k < cell_start[cell + 1]; ++k) {
                        const uint32_t j = binned[k];
                        if (j <= i || (p.frozen[i] && p.frozen[j])) continue;
                        const double cut = ri + p.radius[j] + skin;
                        double rsq = 0.0;
                        for (int a = 0; a < 3; ++a) {
                            const double del = xi[a] - (p.x[3 * j + a] + sh[a]);
                            rsq += del * del;
                        }
                        if (rsq < cut * cut) new_entry.push_back(j | (code << 27));
                    }
                }
        // sort the row by partner (rows are short: insertion sort)
        for (size_t a = row + 1; a < new_entry.size(); ++a) {
            const uint32_t e = new_entry[a];
            size_t b = a;
            while (b > row && partner(new_entry[b - 1]) > partner(e)) {
                new_entry[b] = new_entry[b - 1];
                --b;
            }
            new_entry[b] = e;
        }
        new_start[i + 1] = new_entry.size();
    }
    if (new_entry.capacity() > new_entry.size() + new_entry.size() / 4 + 64)
        new_entry.shrink_to_fit();

    std::vector<double> new_history;
    if (keep_history) {
        new_history.reserve(3 * new_entry.size());
        new_history.assign(3 * new_entry.size(), 0.0);
        const size_t old_rows = history_.empty() ? 0 : std::min(rows(), n);
        for (size_t i = 0; i < old_rows; ++i)
            carry_row(&entry_[row_start_[i]], &history_[3 * row_start_[i]],
                      row_start_[i + 1] - row_start_[i], &new_entry[new_start[i]],
                      &new_history[3 * new_start[i]], new_start[i + 1] - new_start[i]);
    }
    row_start_.swap(new_start);
    entry_.swap(new_entry);
    history_.swap(new_history);
    xhold_.reserve(p.x.size());
    xhold_.assign(p.x.begin(), p.x.end());
}

bool NeighborList::needs_rebuild(const Particles &p, double skin) const {
    if (xhold_.size() != p.x.size()) return true;
    const double trigger = 0.25 * skin * skin;
    const size_t n = p.size();
    for (size_t i = 0; i < n; ++i) {
        const double dx = p.x[3 * i] - xhold_[3 * i];
        const double dy = p.x[3 * i + 1] - xhold_[3 * i + 1];
        const double dz = p.x[3 * i + 2] - xhold_[3 * i + 2];
        if (dx * dx + dy * dy + dz * dz > trigger) return true;
    }
    return false;
}

} // namespace gran
