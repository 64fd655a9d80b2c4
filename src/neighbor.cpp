#include "neighbor.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "error.hpp"
#include "lanes.hpp"
#include "parallel.hpp"

namespace gran {

namespace {

// Uniform cells at least as wide as the largest pair cutoff, so that all
// partners of a particle lie in its own and the 26 adjacent cells. Cells are numbered
// with the axis of the most cells varying slowest (z first on ties, then y): in that
// order, as storage follows it, a slab of cells across that axis holds the fewest
// particles, so that a pair's partners lie close by in storage, within the next block
// of rows (see RowBlocks) in all but thin systems.
struct Grid {
    double origin[3], inv_width[3];
    long cells[3];
    bool periodic[3];
    int slow, middle, fast; // the axes, from slowest varying to fastest
    long interior[27];      // the numbers of the cells around one away from the edges, less its own
    long strip[9];          // the same for the middle cells of the 9 rows of 3 along the fast axis

    long cell_of(int axis, double x) const {
        const long c = static_cast<long>((x - origin[axis]) * inv_width[axis]);
        return std::clamp(c, 0L, cells[axis] - 1);
    }
    size_t flat(long cx, long cy, long cz) const {
        const long c[3] = {cx, cy, cz};
        return static_cast<size_t>((c[slow] * cells[middle] + c[middle]) * cells[fast] + c[fast]);
    }
    size_t total() const { return static_cast<size_t>(cells[0] * cells[1] * cells[2]); }
};

double largest_cutoff(const Particles &p, double skin) {
    double rmax = 0.0;
    for (double r : p.radius) rmax = std::max(rmax, r);
    return 2.0 * rmax + skin;
}

// The offset-th of the 27 cells around one: -1, 0 or 1 cells along each axis.
void around_offset(int offset, int d[3]) {
    d[0] = offset % 3 - 1;
    d[1] = (offset / 3) % 3 - 1;
    d[2] = offset / 9 - 1;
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
    int axes[3] = {2, 1, 0};
    for (int k = 1; k < 3; ++k) // insertion sort: stable, and it does not allocate
        for (int m = k; m > 0 && g.cells[axes[m]] > g.cells[axes[m - 1]]; --m) std::swap(axes[m], axes[m - 1]);
    g.slow = axes[0];
    g.middle = axes[1];
    g.fast = axes[2];
    const long step[3] = {long(g.flat(1, 0, 0)), long(g.flat(0, 1, 0)), long(g.flat(0, 0, 1))};
    for (int offset = 0; offset < 27; ++offset) {
        int d[3];
        around_offset(offset, d);
        g.interior[offset] = d[0] * step[0] + d[1] * step[1] + d[2] * step[2];
    }
    for (int k = 0; k < 9; ++k) {
        long d[3] = {0, 0, 0};
        d[g.middle] = k % 3 - 1;
        d[g.slow] = k / 3 - 1;
        g.strip[k] = d[0] * step[0] + d[1] * step[1] + d[2] * step[2];
    }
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
    BulkVector<uint32_t> start, particles; // start: one per cell, plus an end

    // Within a cell, particles come in id order when by_id (the binning then depends on
    // the positions and ids alone, never on the storage order it starts from), and in
    // storage order otherwise.
    Bins(const Particles &p, const Grid &g, bool by_id) : start(g.total() + 1, 0), particles(p.size()) {
        const size_t n = p.size();
        for (size_t i = 0; i < n; ++i) ++start[cell_of(p, g, i) + 1];
        for (size_t c = 0; c < g.total(); ++c) start[c + 1] += start[c];
        BulkVector<uint32_t> fill(start.begin(), start.end() - 1);
        const auto place = [&](size_t, size_t i) { particles[fill[cell_of(p, g, i)]++] = static_cast<uint32_t>(i); };
        if (by_id) p.in_id_order(place);
        else
            for (size_t i = 0; i < n; ++i) place(i, i);
    }
    static size_t cell_of(const Particles &p, const Grid &g, size_t i) {
        const double *xi = &p.x[3 * i];
        return g.flat(g.cell_of(0, xi[0]), g.cell_of(1, xi[1]), g.cell_of(2, xi[2]));
    }
};

// The particles' positions in the order of the bins, written into storage (3 values
// per particle) that the caller lends (see SearchBins).
SearchBins bin_values(const Particles &p, const Bins &bins, BulkVector<double> &storage) {
    const size_t n = bins.particles.size();
    storage.resize(3 * n);
    double *x = storage.data(), *y = x + n, *z = y + n;
    for (size_t k = 0; k < n; ++k) {
        const double *at = &p.x[3 * size_t(bins.particles[k])];
        x[k] = at[0];
        y[k] = at[1];
        z[k] = at[2];
    }
    return {x, y, z, bins.particles.data(), p.radius.data(), p.frozen.data()};
}

// The bin ranges of the cells around one cell, with the image shift of each (27 or
// fewer on open axes). With strips (see search_in_strips()), cells adjacent along the
// grid's fast axis are joined into one range where they are adjacent in the bins too
// and share a shift: 9 ranges away from the edges.
struct Stencil {
    size_t cell = SIZE_MAX; // whose stencil this is
    size_t count = 0;
    uint32_t first[27], last[27], code[27];

    void center(const Grid &g, const Bins &bins, const long ci[3], size_t home, bool strips) {
        bool interior = true;
        for (int a = 0; a < 3; ++a) interior = interior && ci[a] > 0 && ci[a] + 1 < g.cells[a];
        count = 0;
        const auto add = [&](size_t from, size_t to, uint32_t shift) { // cells [from, to)
            first[count] = bins.start[from];
            last[count] = bins.start[to];
            code[count++] = shift;
        };
        if (interior) { // the common case: no wrapping, no edge, the offsets of any cell
            if (strips)
                for (int k = 0; k < 9; ++k) {
                    const size_t middle = size_t(long(home) + g.strip[k]);
                    add(middle - 1, middle + 2, NeighborList::kNoShift);
                }
            else
                for (int offset = 0; offset < 27; ++offset) {
                    const size_t c = size_t(long(home) + g.interior[offset]);
                    add(c, c + 1, NeighborList::kNoShift);
                }
            return;
        }
        size_t previous = SIZE_MAX; // the cell added last, when it may be joined
        for (int offset = 0; offset < 27; ++offset) {
            long d[3];
            d[g.slow] = offset / 9 - 1;
            d[g.middle] = (offset / 3) % 3 - 1;
            d[g.fast] = offset % 3 - 1; // fastest, so that joinable cells come in turn
            long c[3];
            int s[3];
            bool inside = true;
            for (int a = 0; a < 3; ++a) {
                c[a] = ci[a] + d[a];
                s[a] = c[a] < 0 ? -1 : c[a] >= g.cells[a] ? 1 : 0;
                if (s[a] != 0 && !g.periodic[a]) inside = false;
                c[a] -= s[a] * g.cells[a];
            }
            if (!inside) {
                previous = SIZE_MAX;
                continue;
            }
            const size_t around = g.flat(c[0], c[1], c[2]);
            const uint32_t shift = uint32_t((s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1));
            if (strips && d[g.fast] > -1 && previous != SIZE_MAX && around == previous + 1 && code[count - 1] == shift)
                last[count - 1] = bins.start[around + 1];
            else
                add(around, around + 1, shift);
            previous = around;
        }
    }
};

// Sort a row's len entries by partner, and their slots with them WithSlots. Rows are
// short: insertion sort.
template <bool WithSlots> void sort_by_partner(uint32_t *entry, uint32_t *slot, size_t len) {
    for (size_t a = 1; a < len; ++a) {
        const uint32_t moving_entry = entry[a], moving_slot = WithSlots ? slot[a] : 0;
        size_t b = a;
        for (; b > 0 && NeighborList::partner(entry[b - 1]) > NeighborList::partner(moving_entry); --b) {
            entry[b] = entry[b - 1];
            if constexpr (WithSlots) slot[b] = slot[b - 1];
        }
        entry[b] = moving_entry;
        if constexpr (WithSlots) slot[b] = moving_slot;
    }
}

// Append row i of the list to row: the partners j > i (storage order) whose image lies
// closer than Ri + Rj + skin, each packed with the shift of its image, sorted by j.
// Frozen pairs are left out. The cells around i's are searched (stencil is kept from
// row to row while they share a cell, as storage in cell order mostly does); a pair is
// examined only from its lower index, so each distance is computed once. Returns how
// many of the row's pairs touch.
size_t search_row(const Particles &p, const Grid &g, const Bins &bins, const SearchBins &values,
                  const double (*shift)[3], double skin, uint32_t i, Stencil &stencil, std::vector<uint32_t> &row) {
    const size_t first = row.size();
    const double *xi = &p.x[3 * i];
    const long ci[3] = {g.cell_of(0, xi[0]), g.cell_of(1, xi[1]), g.cell_of(2, xi[2])};
    const size_t home = g.flat(ci[0], ci[1], ci[2]);
    if (stencil.cell != home) {
        stencil.center(g, bins, ci, home, search_in_strips());
        stencil.cell = home;
    }
    size_t candidates = 0;
    for (size_t c = 0; c < stencil.count; ++c) candidates += stencil.last[c] - stencil.first[c];
    row.resize(first + candidates + 8);
    const SearchRow search{i, {xi[0], xi[1], xi[2]}, p.radius[i], skin, bool(p.frozen[i]),
                           stencil.count, stencil.first, stencil.last, stencil.code};
    size_t touching = 0;
    row.resize(first + search_lanes(values, search, shift, row.data() + first, touching));
    // Sorted by partner: the order in which forces are summed then does not depend on
    // the grid, and so not on the skin.
    sort_by_partner<false>(row.data() + first, nullptr, row.size() - first);
    return touching;
}

// Rows this far apart are searched to estimate where each row's pairs begin in a new
// list whose rows have changed (see build()).
constexpr size_t kSampleStride = 16;

// The expected offsets of rows 0, kSampleStride, 2 kSampleStride, ..., and of row n
// last: the first row of each stride is searched, and its pairs stand for each row's.
std::vector<size_t> sample_rows(const Particles &p, const Grid &g, const Bins &bins, const SearchBins &values,
                                const double (*shift)[3], double skin, size_t threads) {
    const size_t n = p.size(), strides = (n + kSampleStride - 1) / kSampleStride;
    std::vector<size_t> offset(strides + 1, 0);
    for_pieces(threads, strides, [&](size_t, size_t first, size_t last) {
        std::vector<uint32_t> row;
        Stencil stencil;
        for (size_t s = first; s < last; ++s) {
            row.clear();
            search_row(p, g, bins, values, shift, skin, static_cast<uint32_t>(s * kSampleStride), stencil, row);
            offset[s + 1] = row.size() * std::min(kSampleStride, n - s * kSampleStride);
        }
    });
    for (size_t s = 0; s < strides; ++s) offset[s + 1] += offset[s];
    return offset;
}

// The expected offset of a row of n, from sample_rows()'s: in proportion between samples.
size_t sampled_offset(const std::vector<size_t> &offset, size_t n, size_t row) {
    const size_t s = row / kSampleStride;
    if (s + 1 >= offset.size()) return offset.back();
    const size_t len = std::min(kSampleStride, n - s * kSampleStride);
    return offset[s] + (offset[s + 1] - offset[s]) * (row - s * kSampleStride) / len;
}

} // namespace

BulkVector<uint32_t> NeighborList::cell_order(const Particles &p, const Box &box) {
    // cells one diameter wide, whatever the skin, so that the order is the same
    // for any skin
    const Grid g = make_grid(p, box, 0.0);
    return Bins(p, g, true).particles;
}

namespace {

// Keeps the larger of two buffers as spare storage for a later build (its contents
// are not needed) and frees the other, leaving used empty.
template <class V> void retire(V &used, V &spare) {
    if (used.capacity() > spare.capacity()) used.swap(spare);
    V().swap(used);
}

// Spare storage of size elements, whose contents do not matter: one too small is freed
// before exactly enough is taken (resize() would copy it, and take twice its size).
template <class V> void fit(V &spare, size_t size) {
    if (spare.capacity() < size) V().swap(spare);
    spare.resize(size);
}

// Where one part of the rows goes: its region of the new arrays, then, should the
// part have grown past it, a buffer of its own.
struct PartRows {
    uint32_t *entry = nullptr, *slot = nullptr; // the region; slot null without merge
    size_t used = 0, room = 0;
    BulkVector<uint32_t> more_entry, more_slot;

    // Room for a row of len entries: where its entries and slots go.
    std::pair<uint32_t *, uint32_t *> place(size_t len) {
        if (more_entry.empty() && used + len <= room) {
            used += len;
            return {entry + used - len, slot ? slot + used - len : nullptr};
        }
        more_entry.resize(more_entry.size() + len);
        if (slot) more_slot.resize(more_entry.size());
        return {more_entry.data() + more_entry.size() - len,
                slot ? more_slot.data() + more_slot.size() - len : nullptr};
    }
};

} // namespace

bool NeighborList::carries_history(size_t i, size_t e) const {
    const double *s = history_of(i, e);
    return s && !(s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0);
}

void NeighborList::release(const Particles &p) {
    // Touching pairs have nonzero history; key it by the pair's ids, lower id first,
    // with the sign that goes with that orientation. Room for exactly those is taken
    // first, so that nothing changes should it fail: growing by doubling held up to
    // twice as much, and both buffers while it grew.
    size_t carried = 0;
    for (size_t i = 0; i < rows() && !slot_.empty(); ++i)
        for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e) carried += carries_history(i, e);
    carried_.reserve(carried_.size() + carried);
    for (size_t i = 0; i < rows() && !slot_.empty(); ++i)
        for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e) {
            if (!carries_history(i, e)) continue;
            const double *s = history_of(i, e);
            const int64_t a = p.id[i], b = p.id[partner(entry_[e])];
            const double sign = a < b ? 1.0 : -1.0;
            carried_.push_back({std::min(a, b), std::max(a, b), {sign * s[0], sign * s[1], sign * s[2]}});
        }
    retire(entry_, spare_entry_);
    retire(slot_, spare_slot_);
    // (the old row starts become the spare, by which a build places its parts)
    spare_start_.swap(row_start_);
    BulkVector<uint32_t>().swap(row_start_);
    xhold_.clear(); // (its storage is kept, for the positions in bin order)
    std::vector<HistoryPool>().swap(pools_);
}

void NeighborList::reorder(Particles &p, const BulkVector<uint32_t> &order, Particles::Forces forces,
                           size_t kept) {
    const size_t n = p.size();
    // Without history in the list (none kept, or set aside by ids since the last build),
    // the history goes by ids. Rows for fewer particles than p has are those of the first
    // ones: the rest were added since, and have no pairs yet.
    if (slot_.empty() || rows() > n || !carried_.empty()) {
        Particles::PermuteScratch scratch = p.permute_scratch(); // (before anything changes)
        release(p);
        p.permute(order, scratch, forces);
        return;
    }
    // The list of touching pairs is written into the spare arrays, and the old arrays
    // become the spares, for the build to write the new list into: no third copy.
    BulkVector<uint32_t> &start = spare_start_, &entry = spare_entry_, &slot = spare_slot_;
    // (the blocks of the rows as they are, and as they will be: with particles added or
    // removed, a block's rows change, though its pool stays where it is)
    const RowBlocks was(rows()), blocks(kept);
    BulkVector<uint32_t> renamed(n); // new index of each old one
    for (size_t k = 0; k < n; ++k) renamed[order[k]] = static_cast<uint32_t>(k);
    // A pair with history goes to the row of its lower new index, and so perhaps to
    // another block's pool; a pair with a particle that goes is dropped.
    const auto carried = [&](size_t i, size_t e) {
        return renamed[i] < kept && renamed[partner(entry_[e])] < kept && carries_history(i, e);
    };
    const auto each_carried = [&](auto &&visit) {
        for (size_t i = 0; i < rows(); ++i)
            for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
                if (carried(i, e)) visit(i, e, renamed[i], renamed[partner(entry_[e])]);
    };
    fit(start, kept + 1);
    std::fill(start.begin(), start.end(), 0);
    std::vector<size_t> incoming(blocks.count(), 0);
    each_carried([&](size_t i, size_t, uint32_t a, uint32_t b) {
        const size_t lo = std::min(a, b);
        ++start[lo + 1];
        if (blocks.of(lo) != was.of(i)) ++incoming[blocks.of(lo)];
    });
    for (size_t i = 0; i < kept; ++i) start[i + 1] += start[i];
    fit(entry, start[kept]);
    fit(slot, start[kept]);
    Particles::PermuteScratch scratch = p.permute_scratch();
    const size_t had = pools_.size();
    pools_.resize(std::max(had, blocks.count()));
    try {
        for (size_t b = 0; b < blocks.count(); ++b) { // room for the pairs coming in, beyond its free slots
            const size_t free = pools_[b].free_slots();
            if (incoming[b] > free) pools_[b].reserve(pools_[b].slots() + incoming[b] - free);
        }
    } catch (...) {
        pools_.resize(had);
        throw;
    }

    // nothing below can fail
    // (slots of zero history, which a build would not carry either, and of pairs dropped,
    // are handed back first, while every slot still holds its own values)
    for (size_t i = 0; i < rows(); ++i)
        for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
            if (slot_[e] != kNoHistory && !carried(i, e)) {
                pools_[was.of(i)].give(slot_[e]);
                slot_[e] = kNoHistory;
            }
    each_carried([&](size_t i, size_t e, uint32_t a, uint32_t b) {
        const uint32_t lo = std::min(a, b), hi = std::max(a, b);
        // history goes with del = x_row - x_partner: the other way round, it changes
        // sign, and the image shift turns round
        const double sign = a < b ? 1.0 : -1.0;
        HistoryPool &from = pools_[was.of(i)], &to = pools_[blocks.of(lo)];
        uint32_t s = slot_[e];
        if (&from != &to) { // (the pool has room: taking cannot allocate)
            const uint32_t moved = to.take();
            for (int k = 0; k < 3; ++k) to.shear(moved)[k] = sign * from.shear(s)[k];
            from.give(s);
            s = moved;
        } else {
            for (int k = 0; k < 3; ++k) from.shear(s)[k] *= sign;
        }
        const uint32_t code = a < b ? shift_code(entry_[e]) : 26 - shift_code(entry_[e]);
        const uint32_t at = start[lo]++;
        entry[at] = hi | code << 27;
        slot[at] = s;
    });
    // (the pools past the last block now hold free slots alone)
    pools_.resize(blocks.count());
    for (size_t i = kept; i > 0; --i) start[i] = start[i - 1]; // each row's end back to its start
    start[0] = 0;
    for (size_t i = 0; i < kept; ++i) // as a build leaves rows
        sort_by_partner<true>(entry.data() + start[i], slot.data() + start[i], start[i + 1] - start[i]);
    p.permute(order, scratch, forces);
    swap_spares();
    xhold_.clear(); // to be rebuilt (its storage is kept)
}

void NeighborList::condense(size_t threads) {
    // Written into the spare arrays, and the full arrays become the spares, as in
    // reorder(); the spare row starts are then the full list's. Each entry with history
    // holds a slot of its row block's pool of its own, so the slots a pool has in use
    // tell where each block's entries go, and the blocks are condensed in parallel.
    const size_t n = rows();
    const RowBlocks blocks(n);
    std::vector<size_t> first(blocks.count() + 1, 0);
    for (size_t b = 0; b < blocks.count(); ++b) first[b + 1] = first[b] + pools_[b].used_slots();
    BulkVector<uint32_t> &start = spare_start_, &entry = spare_entry_, &slot = spare_slot_;
    fit(start, n + 1);
    fit(entry, first.back());
    fit(slot, first.back());
    std::atomic<bool> miscounted{false};
    for_pieces(threads, blocks.count(), [&](size_t, size_t first_block, size_t last_block) {
        for (size_t b = first_block; b < last_block; ++b) {
            size_t at = first[b];
            const size_t end = first[b + 1];
            for (size_t i = blocks.begin(b); i < blocks.end(b); ++i) {
                start[i] = uint32_t(at);
                // (written whether kept or not: a branch on it mispredicted often; counted
                // on past the block's room, so that a miscount either way is found)
                for (uint32_t e = row_start_[i]; e < row_start_[i + 1]; ++e) {
                    if (at < end) {
                        entry[at] = entry_[e];
                        slot[at] = slot_[e];
                    }
                    at += slot_[e] != kNoHistory;
                }
            }
            if (at != end) miscounted = true;
        }
    }, 1);
    if (miscounted) fail(GRAN_ERR_INTERNAL, "a history pool's slots in use do not match its list entries");
    start[n] = uint32_t(first.back());
    swap_spares();
}

void NeighborList::compact(size_t b, uint64_t *marks) {
    HistoryPool &pool = pools_[b];
    const RowBlocks blocks(rows());
    const uint32_t first = row_start_[blocks.begin(b)], last = row_start_[blocks.end(b)];
    const size_t used = pool.used_slots();
    const auto marked = [&](size_t s) { return marks[s / 64] >> (s % 64) & 1; };
    std::fill_n(marks, used / 64 + 1, 0);
    size_t below = 0, above = 0; // entries with history in slots below used, and past it
    for (uint32_t e = first; e < last; ++e) {
        if (slot_[e] < used) {
            below += !marked(slot_[e]);
            marks[slot_[e] / 64] |= uint64_t(1) << (slot_[e] % 64);
        } else {
            above += slot_[e] != kNoHistory;
        }
    }
    // A miscount (which the next condense() reports) leaves the pool as it is.
    if (below + above != used) return;
    // each slot in use past the first used goes to the lowest free one below (there are as
    // many of these as of those)
    size_t hole = 0;
    for (uint32_t e = first; e < last; ++e) {
        if (slot_[e] == kNoHistory || slot_[e] < used) continue;
        while (hole < used && marked(hole)) ++hole;
        std::copy_n(pool.shear(slot_[e]), 3, pool.shear(uint32_t(hole)));
        slot_[e] = uint32_t(hole++);
    }
    pool.drop_free();
}

void NeighborList::build(const Particles &p, const Box &box, double skin, bool keep_history,
                         size_t threads) {
    const size_t n = p.size();
    // a list built at the last build's positions (not one that a reordering or a failed
    // build left), whose rows tell where the new ones begin
    const bool complete = !xhold_.empty();
    // The positions in bin order borrow the held positions' storage: the comparison with
    // them is made before a build, and they are written again once nothing can fail. A
    // build that fails leaves none (the call that failed sets up again anyway), so that
    // a list never holds positions other than those it was built at, whole or condensed.
    struct Held {
        BulkVector<double> &x;
        bool written = false;
        ~Held() {
            if (!written) x.clear();
        }
    } held{xhold_};
    // Without a reordering since the last build, row i is still particle i's, and the
    // history of each pair can be carried over by merging the old and new rows, both
    // sorted by partner: the slots stay where they are.
    const bool merge = keep_history && !slot_.empty() && rows() == n && carried_.empty();
    if (!merge) release(p);
    // The old list's pairs with history are all the merge needs of it: kept alone, they
    // let the new list be written into the old list's arrays.
    else if (complete) condense(threads);
    for (int code = 0; code < 27; ++code) {
        const int s[3] = {code % 3 - 1, (code / 3) % 3 - 1, code / 9 - 1};
        for (int a = 0; a < 3; ++a) shift_[code][a] = s[a] == 0 ? 0.0 : s[a] * box.length(a);
    }
    const Grid g = make_grid(p, box, skin);
    // (freed after the search, before the list's arrays are completed and the history
    // pools reserved, so that they are not part of the build's peak)
    std::optional<Bins> bins(std::in_place, p, g, false);
    const SearchBins values = bin_values(p, *bins, xhold_);

    // The rows are searched in contiguous parts, four per thread, which the threads take
    // as they finish (for_pieces()), so that a slower core searches fewer. The new list is
    // written into the spare arrays, after condense() or a reordering the last list's own,
    // which so stay mapped from build to build (in a VM a page fault costs more than
    // copying the page): each part into a region placed where its rows were in the last
    // list, with a margin, and the regions are then closed up in place.
    const RowBlocks blocks(n);
    struct alignas(64) Part { // on lines of its own, as each thread writes its part at every row
        PartRows rows;
        std::vector<std::pair<size_t, uint32_t>> vanished; // (block, slot) of pairs no longer listed
        std::vector<size_t> touching;                      // per block, pairs that touch now
    };
    const size_t part_count = std::max<size_t>(1, std::min(threads > 1 ? 4 * threads : 1, blocks.count()));
    std::vector<Part> parts(part_count);
    // Where each row's pairs are expected to begin: where they began in the last list, or,
    // when the rows have changed (the first build, a reordering, particles added or
    // removed), as a sample of the rows finds them.
    // (a complete list was condensed or released above: its row starts are the spare's)
    const bool same_rows = complete && spare_start_.size() == n + 1;
    const std::vector<size_t> sampled =
        same_rows ? std::vector<size_t>() : sample_rows(p, g, *bins, values, shift_, skin, threads);
    const auto last_offset = [&](size_t row) {
        return same_rows ? size_t(spare_start_[row]) : sampled_offset(sampled, n, row);
    };
    const size_t last_size = last_offset(n);
    // The parts hold like shares of the work, as the last list's pairs and one per row
    // estimate it: rows in a dense region search more candidates.
    const auto work_before = [&](size_t row) { return double(last_offset(row) + row); };
    std::vector<size_t> part_start(part_count + 1, n); // first row of each part
    for (size_t k = 0; k < part_count; ++k)
        part_start[k] = split_at(n, work_before(n) * double(k) / double(part_count), work_before);
    const size_t margin = last_size / (8 * part_count) + 64;
    fit(spare_entry_, last_size + part_count * margin);
    if (merge) fit(spare_slot_, spare_entry_.size());
    for (size_t k = 0; k < part_count; ++k) {
        PartRows &rows = parts[k].rows;
        const size_t first = last_offset(part_start[k]) + k * margin;
        rows.entry = spare_entry_.data() + first;
        rows.slot = merge ? spare_slot_.data() + first : nullptr;
        rows.room = (k + 1 < part_count ? last_offset(part_start[k + 1]) + (k + 1) * margin : spare_entry_.size()) - first;
    }
    BulkVector<uint32_t> &start = spare_start_;
    fit(start, n + 1);
    start[0] = 0;
    for_pieces(threads, part_count, [&](size_t, size_t first_part, size_t last_part) {
        std::vector<uint32_t> row;
        for (size_t k = first_part; k < last_part; ++k) {
            Part &part = parts[k];
            part.touching.assign(blocks.count(), 0);
            Stencil stencil;
            for (size_t i = part_start[k]; i < part_start[k + 1]; ++i) {
                row.clear();
                part.touching[blocks.of(i)] +=
                    search_row(p, g, *bins, values, shift_, skin, static_cast<uint32_t>(i), stencil, row);
                start[i + 1] = static_cast<uint32_t>(row.size());
                const auto [entry, slot] = part.rows.place(row.size());
                std::copy(row.begin(), row.end(), entry);
                if (!merge) continue;
                size_t old = row_start_[i];
                for (size_t e = 0; e < row.size(); ++e) {
                    const uint32_t j = partner(row[e]);
                    for (; old < row_start_[i + 1] && partner(entry_[old]) < j; ++old)
                        if (slot_[old] != kNoHistory) part.vanished.push_back({blocks.of(i), slot_[old]});
                    slot[e] = old < row_start_[i + 1] && partner(entry_[old]) == j ? slot_[old++] : kNoHistory;
                }
                for (; old < row_start_[i + 1]; ++old)
                    if (slot_[old] != kNoHistory) part.vanished.push_back({blocks.of(i), slot_[old]});
            }
        }
    }, 1);
    bins.reset();
    uint64_t total = 0;
    for (size_t i = 0; i < n; ++i) {
        total += start[i + 1];
        if (total > UINT32_MAX)
            fail(GRAN_ERR_NOMEM, "the neighbor list would exceed 2^32 pairs; use a smaller skin");
        start[i + 1] = static_cast<uint32_t>(total);
    }
    BulkVector<uint32_t> &entry = spare_entry_, &slot = spare_slot_;
    const bool fitted = std::all_of(parts.begin(), parts.end(), [](const Part &part) { return part.rows.more_entry.empty(); });
    if (fitted) {
        // each region moves down (the first stays), never past the next one's start
        for (size_t k = 1; k < part_count; ++k) {
            const PartRows &rows = parts[k].rows;
            std::memmove(entry.data() + start[part_start[k]], rows.entry, rows.used * sizeof(uint32_t));
            if (merge) std::memmove(slot.data() + start[part_start[k]], rows.slot, rows.used * sizeof(uint32_t));
        }
    } else { // the list grew past a margin: lay the parts end to end in new arrays
        BulkVector<uint32_t> joined_entry(total), joined_slot(merge ? total : 0);
        for (size_t k = 0; k < part_count; ++k) {
            const PartRows &rows = parts[k].rows;
            const size_t at = start[part_start[k]];
            std::copy(rows.entry, rows.entry + rows.used, joined_entry.begin() + at);
            std::copy(rows.more_entry.begin(), rows.more_entry.end(), joined_entry.begin() + at + rows.used);
            if (!merge) continue;
            std::copy(rows.slot, rows.slot + rows.used, joined_slot.begin() + at);
            std::copy(rows.more_slot.begin(), rows.more_slot.end(), joined_slot.begin() + at + rows.used);
        }
        entry.swap(joined_entry);
        slot.swap(joined_slot);
    }
    entry.resize(total);
    if (merge) slot.resize(total);
    else if (keep_history) slot.assign(total, kNoHistory);
    else slot.clear();

    std::vector<HistoryPool> pools;
    if (keep_history && !merge) {
        pools.resize(blocks.count());
        // room for the pairs that touch now, and some to spare, so that the pools seldom
        // grow between builds
        for (size_t b = 0; b < pools.size(); ++b) {
            size_t touching = 0;
            for (const Part &part : parts) touching += part.touching[b];
            pools[b].reserve(touching + touching / 8 + 4);
        }
        for (const CarriedHistory &c : carried_) {
            // the pair is listed under its lower storage index, if it still is
            if (!p.live(c.lo) || !p.live(c.hi)) continue; // removed since
            const uint32_t a = p.slot[static_cast<size_t>(c.lo)], b = p.slot[static_cast<size_t>(c.hi)];
            const uint32_t i = std::min(a, b), j = std::max(a, b);
            const double sign = i == a ? 1.0 : -1.0; // the carried shear goes with x_lo - x_hi
            for (uint32_t e = start[i]; e < start[i + 1]; ++e)
                if (partner(entry[e]) == j) {
                    HistoryPool &pool = pools[blocks.of(i)];
                    if (slot[e] == kNoHistory) slot[e] = pool.take();
                    for (int k = 0; k < 3; ++k) pool.shear(slot[e])[k] = sign * c.shear[k];
                }
        }
    }

    // A pool whose contacts have opened since its last build holds their slots free, and
    // keeps their pages (in a stirred bed of a million, 22 bytes a particle): once the
    // pairs no longer listed have given theirs back too, it is closed up, each thread
    // marking the slots in use with a bit per slot of the largest pool.
    size_t words = 0;
    if (merge)
        for (const HistoryPool &pool : pools_) words = std::max(words, pool.slots() / 64 + 1);
    BulkVector<uint64_t> marks(std::max<size_t>(threads, 1) * words);

    // nothing below can fail
    if (merge) {
        pools.swap(pools_);
        for (const Part &part : parts)
            for (const auto &[block, s] : part.vanished) pools[block].give(s);
    }
    swap_spares();
    pools_.swap(pools);
    if (merge)
        for_pieces(threads, blocks.count(), [&](size_t t, size_t first_block, size_t last_block) {
            for (size_t b = first_block; b < last_block; ++b)
                if (pools_[b].sparse()) compact(b, marks.data() + t * words);
        }, 1);
    malformed_history_ = false;
    for_pieces(threads, n, [&](size_t, size_t begin, size_t end) {
        std::copy(p.x.begin() + 3 * begin, p.x.begin() + 3 * end, xhold_.begin() + 3 * begin);
    });
    held.written = true;
    // spares too small for the next list (after a reordering or condense(), the list of
    // the touching pairs alone), or for arrays not kept (slots without history), would only
    // hold memory, and so would the row starts of that list, and the pages of the parts'
    // margins past the list's end
    for (auto [spare, used] : {std::pair{&spare_entry_, &entry_}, {&spare_slot_, &slot_}}) {
        if (spare->capacity() < used->size() / 2 || used->empty()) BulkVector<uint32_t>().swap(*spare);
        release_tail(*used);
    }
    BulkVector<uint32_t>().swap(spare_start_);
    BulkVector<CarriedHistory>().swap(carried_);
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
