// Verlet neighbor list with a skin, built by cell binning, with the contact
// history of each listed pair stored next to its entry.
//
// The list is a half list: row i holds the partners j > i whose image lies within
// Ri + Rj + skin. Each entry packs j with the periodic image shift of j relative
// to i, so owned particles and their periodic images stay separate concerns.
// Across a rebuild, history is set aside keyed by the pair's particle ids, which
// never change, so that particles may be reordered in between.
#pragma once

#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <vector>

#include "box.hpp"
#include "particles.hpp"

namespace gran {

// The history of one listed pair as it was before an evaluation changed it.
struct SavedHistory {
    size_t entry;
    double shear[3];
    unsigned char set;
};

class NeighborList {
public:
    static constexpr uint32_t kIndexMask = (1u << 27) - 1;     // up to 2^27 particles
    static constexpr size_t kMaxParticles = size_t(kIndexMask) + 1;
    static constexpr uint32_t kNoShift = 13; // the shift code of (0, 0, 0)

    // Set the history of touching pairs aside, keyed by particle ids, and free the
    // list. Call before reordering particles; build() calls it too.
    void release(const Particles &p);

    // Rebuild from the current (already wrapped) positions, in a box that passed
    // check_box(). Frozen-frozen pairs are left out, as with LAMMPS's neigh_modify
    // exclude, so their history does not outlast a rebuild. When keep_history, the history of pairs present before and after is
    // kept and new pairs start at zero; otherwise no history is stored.
    void build(const Particles &p, const Box &box, double skin, bool keep_history);

    // Particle indices in the order of the cells (one diameter wide) they fall in:
    // a storage order with good locality for the search and the force loop.
    static std::vector<uint32_t> cell_order(const Particles &p, const Box &box);

    // Positions at the last build, 3 per particle, or null when they are not those of
    // p's particles: a rebuild is due once any particle has moved skin/2 from them.
    const double *held_positions(const Particles &p) const {
        return xhold_.size() == p.x.size() && !xhold_.empty() ? xhold_.data() : nullptr;
    }

    // Throws GRAN_ERR_STATE when a periodic axis is shorter than three cells.
    static void check_box(const Particles &p, const Box &box, double skin);

    size_t size() const { return entry_.size(); }
    size_t rows() const { return row_start_.empty() ? 0 : row_start_.size() - 1; }
    // Row i holds entries row_starts()[i] to row_starts()[i + 1].
    const uint32_t *row_starts() const { return row_start_.data(); }
    static uint32_t partner(uint32_t entry) { return entry & kIndexMask; }
    static uint32_t shift_code(uint32_t entry) { return entry >> 27; }
    const uint32_t *entries() const { return entry_.data(); }
    double *history() { return history_.empty() ? nullptr : history_.data(); }
    // One flag per entry, set while its history may be nonzero, so that the many
    // open pairs are passed over without touching their history.
    unsigned char *history_set() { return history_set_.empty() ? nullptr : history_set_.data(); }
    // Put back history saved while an evaluation changed it (see pair_forces).
    void restore(const std::vector<SavedHistory> &saved) {
        for (auto it = saved.rbegin(); it != saved.rend(); ++it) {
            std::copy(it->shear, it->shear + 3, &history_[3 * it->entry]);
            history_set_[it->entry] = it->set;
        }
    }
    // The entry of the listed pair of storage indices i < j, or size() if the pair is
    // not listed. Its history is history()[3 * entry], when history is kept.
    size_t find(uint32_t i, uint32_t j) const {
        if (i < rows())
            for (uint32_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
                if (partner(entry_[e]) == j) return e;
        return size();
    }
    const double *history() const { return history_.empty() ? nullptr : history_.data(); }
    // History set aside since the last build for the pair of ids lo < hi (oriented
    // with x_lo - x_hi); false if none.
    bool carried(int64_t lo, int64_t hi, double shear[3]) const {
        for (const CarriedHistory &c : carried_)
            if (c.lo == lo && c.hi == hi) {
                std::copy(c.shear, c.shear + 3, shear);
                return true;
            }
        return false;
    }
    // Whether the list could belong to n particles and a pair style that keeps history
    // or not (for restored checkpoints). A stale list, to be rebuilt before use, may
    // have fewer rows (particles added since) and lack history (style changed since).
    bool consistent(size_t n, bool stale, bool with_history) const {
        if (row_start_.empty()) return entry_.empty() && history_.empty() && history_set_.empty();
        const size_t rows = row_start_.size() - 1;
        if ((stale ? rows > n : rows != n) || row_start_.front() != 0 || row_start_.back() != entry_.size())
            return false;
        for (size_t i = 0; i < rows; ++i)
            if (row_start_[i] > row_start_[i + 1]) return false;
        for (const uint32_t e : entry_)
            if (partner(e) >= rows || shift_code(e) >= 27) return false;
        if (!history_.empty() && (history_.size() != 3 * entry_.size() || history_set_.size() != entry_.size()))
            return false;
        if (!stale && with_history && history_.empty() && !entry_.empty()) return false;
        return stale || xhold_.empty() || xhold_.size() == 3 * n;
    }
    // Image shift vectors (3 doubles per code) for the box of the last build.
    const double *shift(uint32_t code) const { return shift_[code]; }

    // checkpoint.cpp saves and restores everything, private state included
    template <class Archive> friend void transfer(Archive &, NeighborList &);

private:
    // History of a touching pair set aside across a rebuild: lo < hi are the
    // pair's ids, and shear belongs to the orientation del = x_lo - x_hi.
    struct CarriedHistory {
        int64_t lo, hi;
        double shear[3];
    };

    std::vector<uint32_t> row_start_;
    std::vector<uint32_t> entry_;
    std::vector<double> history_;  // 3 per entry, or empty
    std::vector<unsigned char> history_set_; // 1 per entry, or empty
    std::vector<double> xhold_;    // positions at the last build
    std::vector<CarriedHistory> carried_;
    size_t size_hint_ = 0; // the size of the last list, to reserve for the next
    double shift_[27][3] = {};
};

} // namespace gran
