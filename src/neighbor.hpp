// Verlet neighbor list with a skin, built by cell binning, with the contact
// history of each listed pair stored next to its entry.
//
// The list is a half list: row i holds the partners j > i whose image lies within
// Ri + Rj + skin. Each entry packs j with the periodic image shift of j relative
// to i, so owned particles and their periodic images stay separate concerns.
// A rebuild carries history over by merging each row with its last version. When
// particles are reordered, added or removed, the list first follows them (reorder());
// a list without history in place sets it aside keyed by the pair's particle ids, which
// never change.
#pragma once

#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "box.hpp"
#include "particles.hpp"
#include "storage.hpp"

namespace gran {

// The fixed split of rows (particles in storage order) into blocks, which depends only
// on their number: block b holds rows [begin(b), end(b)). The pair loop's order of
// summation and its threads follow the blocks (see pair_forces.hpp), and each block
// keeps the history of its rows' contacts.
struct RowBlocks {
    size_t rows, size;
    // Large enough that the rows of a block span more than a pair's reach in storage
    // order in most systems, small enough to give two threads 16 blocks a phase.
    explicit RowBlocks(size_t n) : rows(n), size(std::max<size_t>(512, (n + 31) / 32)) {}
    size_t count() const { return (rows + size - 1) / size; }
    size_t begin(size_t b) const { return b * size; }
    size_t end(size_t b) const { return std::min(rows, (b + 1) * size); }
    size_t of(size_t row) const { return row / size; }
};

// The shear history of the touching pairs of one block of rows, 3 values per slot.
// Only touching pairs hold a slot: in a dense flow most listed pairs do not touch, and
// in a bed most do, so this costs less than history for every listed pair. Slots of
// contacts that open are reused: each free slot holds the index of the next one.
class HistoryPool {
public:
    // A slot holding zeros; may throw std::bad_alloc.
    uint32_t take() {
        if (free_ == kNone) {
            shear_.insert(shear_.end(), 3, 0.0);
            return static_cast<uint32_t>(slots() - 1);
        }
        const uint32_t s = free_;
        std::memcpy(&free_, &shear_[3 * size_t(s)], sizeof free_);
        std::fill_n(&shear_[3 * size_t(s)], 3, 0.0);
        --free_count_;
        return s;
    }
    // Hand a slot back; never allocates.
    void give(uint32_t s) {
        std::memcpy(&shear_[3 * size_t(s)], &free_, sizeof free_);
        free_ = s;
        ++free_count_;
    }
    double *shear(uint32_t s) { return &shear_[3 * size_t(s)]; }
    const double *shear(uint32_t s) const { return &shear_[3 * size_t(s)]; }
    size_t slots() const { return shear_.size() / 3; }
    size_t free_slots() const { return free_count_; }
    size_t used_slots() const { return slots() - free_count_; }
    void reserve(size_t n) { shear_.reserve(3 * n); }
    // Whether free slots are many enough to be worth closing up (see NeighborList::compact()).
    bool sparse() const { return free_count_ > slots() / 8; }
    // Once the history of every slot in use has moved below used_slots(): the rest go, and
    // their whole pages back to the kernel (the capacity stays, to grow into again).
    void drop_free() noexcept {
        shear_.resize(3 * used_slots());
        free_ = kNone;
        free_count_ = 0;
        release_tail(shear_);
    }

private:
    static constexpr uint32_t kNone = UINT32_MAX;
    BulkVector<double> shear_;
    uint32_t free_ = kNone; // the first free slot
    size_t free_count_ = 0; // (a walk of the free slots took 100 ms a build at a million particles)
};

// The history of one listed pair as it was before an evaluation changed it (only the
// setup's evaluation saves, and one that does not advance history takes no slots, so
// there was always one). Entries are below 2^32 (a build refuses more).
struct SavedHistory {
    uint32_t entry;
    double shear[3];
};

// What an evaluation saved, in one list per row block: a block's pairs are saved by the
// thread that evaluates it, and their history lies in its own pool, so that blocks can
// be evaluated on any threads and put back in any order. The lists' storage is kept.
class SavedHistories {
public:
    SavedHistories() = default;
    SavedHistories(SavedHistories &&) = default;
    SavedHistories &operator=(SavedHistories &&other) noexcept {
        if (this != &other) {
            release_pages_together(blocks_);
            blocks_ = std::move(other.blocks_);
        }
        return *this;
    }
    // (the lists are freed together, each maybe under the MiB from which a freed block's
    // pages go back: at a million particles, 5 MB in 32 lists stayed resident after each
    // setup)
    ~SavedHistories() { release_pages_together(blocks_); }

    void clear() noexcept {
        for (BulkVector<SavedHistory> &block : blocks_) block.clear();
    }
    // Room for the lists of count blocks; may throw std::bad_alloc.
    void cover(size_t count) {
        if (blocks_.size() < count) blocks_.resize(count);
    }
    BulkVector<SavedHistory> &of(size_t block) { return blocks_[block]; }
    const std::vector<BulkVector<SavedHistory>> &blocks() const { return blocks_; }

private:
    std::vector<BulkVector<SavedHistory>> blocks_;
};

class NeighborList {
public:
    static constexpr uint32_t kIndexMask = (1u << 27) - 1;     // up to 2^27 particles
    static constexpr size_t kMaxParticles = size_t(kIndexMask) + 1;
    static constexpr uint32_t kNoShift = 13; // the shift code of (0, 0, 0)

    // Set the history of touching pairs aside, keyed by particle ids, and empty the
    // list (its storage is kept for the next build). build() and reorder() call it when
    // the list holds no history in place.
    void release(const Particles &p);

    // Reorder the particles (new index k holds what index order[k] held) and the list's
    // history with them. The list becomes one of the touching pairs alone, in the new
    // order and to be rebuilt, which the next build merges with what it finds. All or
    // nothing; with the order, it holds about 13 bytes per particle and 8 per contact
    // more meanwhile, where setting history aside by ids would hold 40 per contact.
    // Forces and torques move with the rest, unless they are spent. Particles added since
    // the last build (past its rows) have no pairs to carry. The list keeps rows for the
    // first kept of the new order alone, and drops the pairs of the rest, for the caller
    // to remove.
    void reorder(Particles &p, const BulkVector<uint32_t> &order, Particles::Forces forces, size_t kept);

    // Rebuild from the current (already wrapped) positions, in a box that passed
    // check_box(). Frozen-frozen pairs are left out, as with LAMMPS's neigh_modify
    // exclude, so their history does not outlast a rebuild. When keep_history, the history of pairs present before and after is
    // kept and new pairs start at zero; otherwise no history is stored.
    void build(const Particles &p, const Box &box, double skin, bool keep_history, size_t threads);

    // Particle indices in the order of the cells (one diameter wide) they fall in:
    // a storage order with good locality for the search and the force loop.
    static BulkVector<uint32_t> cell_order(const Particles &p, const Box &box);

    // Positions at the last build, 3 per particle, or null when they are not those of
    // p's particles: a rebuild is due once any particle has moved skin/2 from them.
    const double *held_positions(const Particles &p) const {
        return xhold_.size() == p.x.size() && !xhold_.empty() ? xhold_.data() : nullptr;
    }

    // Right after a build, the held positions are p's current ones: their storage, for the
    // caller to use meanwhile (empty if the list holds none); return_held() writes them
    // again.
    BulkVector<double> lend_held(const Particles &p) {
        BulkVector<double> storage;
        if (held_positions(p)) storage.swap(xhold_);
        return storage;
    }
    // Never allocates: the lent storage has room for them.
    void return_held(const Particles &p, BulkVector<double> &storage) noexcept {
        storage.assign(p.x.begin(), p.x.end());
        xhold_.swap(storage);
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
    static constexpr uint32_t kNoHistory = UINT32_MAX;
    // Per entry, the slot of its history in its row block's pool, or kNoHistory while the
    // pair does not touch; null when no history is kept.
    uint32_t *history_slots() { return slot_.empty() ? nullptr : slot_.data(); }
    HistoryPool *pools() { return pools_.data(); }
    RowBlocks blocks() const { return RowBlocks(rows()); }
    // The history of entry e of row i (3 values), or null if it has none.
    const double *history_of(size_t i, size_t e) const {
        if (slot_.empty() || slot_[e] == kNoHistory) return nullptr;
        return pools_[blocks().of(i)].shear(slot_[e]);
    }
    // The same, given a slot first if it has none (may throw std::bad_alloc).
    double *history_for(size_t i, size_t e) {
        HistoryPool &pool = pools_[blocks().of(i)];
        if (slot_[e] == kNoHistory) slot_[e] = pool.take();
        return pool.shear(slot_[e]);
    }
    // Put back history saved while an evaluation changed it (see pair_forces). Slots
    // freed on the way are taken again, so this does not allocate; each block's in
    // reverse, so that its pool's free list (last in, first out) gives each entry the
    // slot it had.
    void restore(const SavedHistories &saved) {
        for (size_t b = 0; b < saved.blocks().size(); ++b) {
            const BulkVector<SavedHistory> &block = saved.blocks()[b];
            for (auto it = block.rbegin(); it != block.rend(); ++it) {
                uint32_t &slot = slot_[it->entry];
                if (slot == kNoHistory) slot = pools_[b].take();
                std::copy(it->shear, it->shear + 3, pools_[b].shear(slot));
            }
        }
    }
    // The history of every entry (3 values each) and whether it is set (the form of a
    // checkpoint), or empty vectors when no history is kept.
    void export_history(std::vector<double> &history, std::vector<unsigned char> &set) const;
    // From that form, after row_start_ and entry_ were read; a malformed one leaves the
    // list inconsistent() for the caller to refuse.
    void import_history(const std::vector<double> &history, const std::vector<unsigned char> &set);
    // The entry of the listed pair of storage indices i < j, or size() if the pair is
    // not listed. Its history is history_of(i, entry).
    size_t find(uint32_t i, uint32_t j) const {
        if (i < rows())
            for (uint32_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
                if (partner(entry_[e]) == j) return e;
        return size();
    }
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
        if (row_start_.empty()) return entry_.empty() && slot_.empty() && !malformed_history_;
        const size_t rows = row_start_.size() - 1;
        if ((stale ? rows > n : rows != n) || row_start_.front() != 0 || row_start_.back() != entry_.size())
            return false;
        for (size_t i = 0; i < rows; ++i)
            if (row_start_[i] > row_start_[i + 1]) return false;
        for (const uint32_t e : entry_)
            if (partner(e) >= rows || shift_code(e) >= 27) return false;
        if (malformed_history_) return false;
        if (!slot_.empty()) {
            if (slot_.size() != entry_.size() || pools_.size() != blocks().count()) return false;
            for (size_t i = 0; i < rows; ++i)
                for (size_t e = row_start_[i]; e < row_start_[i + 1]; ++e)
                    if (slot_[e] != kNoHistory && slot_[e] >= pools_[blocks().of(i)].slots()) return false;
        }
        if (!stale && with_history && slot_.empty() && !entry_.empty()) return false;
        return stale || xhold_.empty() || xhold_.size() == 3 * n;
    }
    // Image shift vectors (3 doubles per code) for the box of the last build.
    const double *shift(uint32_t code) const { return shift_[code]; }

    // checkpoint.cpp saves and restores everything, private state included
    template <class Archive> friend void transfer(Archive &, NeighborList &);

private:
    bool carries_history(size_t i, size_t e) const; // entry e of row i has nonzero history
    // Keep only the entries with history, for a build to merge with (see build()).
    void condense(size_t threads);
    // Move the history of block b's entries into its pool's lowest slots, so that the pool
    // holds no free ones; marks has a bit for each of its slots. Never allocates.
    void compact(size_t b, uint64_t *marks);
    // The spare arrays become the list's, and the list's the spares.
    void swap_spares() {
        row_start_.swap(spare_start_);
        entry_.swap(spare_entry_);
        slot_.swap(spare_slot_);
    }

    // History of a touching pair set aside across a rebuild: lo < hi are the
    // pair's ids, and shear belongs to the orientation del = x_lo - x_hi.
    struct CarriedHistory {
        int64_t lo, hi;
        double shear[3];
    };

    BulkVector<uint32_t> row_start_;
    BulkVector<uint32_t> entry_;
    BulkVector<uint32_t> slot_;     // 1 per entry, or empty when no history is kept
    std::vector<HistoryPool> pools_; // 1 per row block, when history is kept
    bool malformed_history_ = false; // a checkpoint's history did not fit its list
    BulkVector<double> xhold_;   // positions at the last build
    BulkVector<CarriedHistory> carried_;
    // Storage for the next build, kept mapped (see build()), and for the list of the
    // touching pairs that reorder() and condense() write; the contents do not matter.
    BulkVector<uint32_t> spare_start_, spare_entry_, spare_slot_;
    double shift_[27][3] = {};
};

} // namespace gran
