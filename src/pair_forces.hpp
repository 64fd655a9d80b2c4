// The loop over listed pairs that applies the contact law to the touching ones.
//
// Rows (particles in storage order) are split into blocks whose size depends only on
// the number of particles. Even blocks are evaluated in parallel, and each odd one
// once the even blocks on either side are done. A block writes forces to its own
// particles and the next block's; the share of a partner further on (rare: storage is
// in spatial order) is spilled and applied after all blocks, in block order. Each
// particle's force is thus summed in the same order for any thread count, and each
// pair's history is written by its row's block.
#pragma once

#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <thread>
#include <vector>

#include "contact.hpp"
#include "neighbor.hpp"
#include "lanes.hpp"
#include "parallel.hpp"
#include "particles.hpp"
#include "tracking.hpp"

namespace gran {

// The share of a contact for a partner j beyond the block's reach: subtracted from
// j's force and torque after all blocks.
struct Spill {
    uint32_t j;
    double force[3], torque[3];
};

// What one evaluation reads and writes, gathered once.
struct PairArrays {
    const Particles *particles;
    const double *x, *v, *w, *radius, *mass;
    const unsigned char *frozen;
    double *f, *t;
    const uint32_t *entries, *row_start;
    uint32_t *slots; // history slots (see NeighborList), or null without history
    HistoryPool *pools;
    double shift[27][3];

    PairArrays(Particles &p, NeighborList &list)
        : particles(&p), x(p.x.data()), v(p.v.data()), w(p.omega.data()), radius(p.radius.data()),
          mass(p.mass.data()), frozen(p.frozen.data()), f(p.force.data()), t(p.torque.data()),
          entries(list.entries()), row_start(list.row_starts()), slots(list.history_slots()),
          pools(list.pools()) {
        for (uint32_t c = 0; c < 27; ++c)
            for (int k = 0; k < 3; ++k) shift[c][k] = list.shift(c)[k];
    }
};

// What a block's evaluation writes besides forces.
struct BlockOutput {
    size_t direct_end;          // partners below it are written directly, others spilled
    HistoryPool *pool;          // the block's history, for models that keep it
    std::vector<Spill> *spill;
    BulkVector<SavedHistory> *saved; // the block's list (see SavedHistories), or null
    Tracker *tracker;
    const LawConstants *constants;
};

// Adds a contact's force on i (fij) and the torques i and j lose (ti, tj) to i and
// j, or spills j's share.
inline void add_contact(const PairArrays &a, const BlockOutput &out, size_t i, uint32_t j, const double fij[3],
                        const double ti[3], const double tj[3]) {
    double *f = a.f, *t = a.t;
    for (int k = 0; k < 3; ++k) {
        f[3 * i + k] += fij[k];
        t[3 * i + k] -= ti[k];
    }
    if (j < out.direct_end) {
        for (int k = 0; k < 3; ++k) {
            f[3 * j + k] -= fij[k];
            t[3 * j + k] -= tj[k];
        }
    } else {
        out.spill->push_back({j, {fij[0], fij[1], fij[2]}, {tj[0], tj[1], tj[2]}});
    }
}

// The history of entry e for an evaluation: its slot, given one first if it is new
// and the evaluation updates history (may throw std::bad_alloc). A new contact's
// history stays zero without an update (the setup evaluation): it needs no slot yet,
// and there is nothing to undo.
inline uint32_t history_slot(const PairArrays &a, const KernelParams &kp, const BlockOutput &out, size_t e) {
    uint32_t &slot = a.slots[e];
    if (slot == NeighborList::kNoHistory && kp.shear_update) slot = out.pool->take();
    return slot;
}

// With out.saved, records the history of entry e as it was, when the evaluation has
// changed it, so that the change can be undone.
inline void save_if_changed(const BlockOutput &out, size_t e, const double was[3], const double now[3]) {
    if (out.saved && !std::equal(was, was + 3, now))
        out.saved->push_back({uint32_t(e), {was[0], was[1], was[2]}});
}

// A touching pair (i, j) of list entry e, evaluated alone and recorded in the tracker
// with the parts of its force; del = xi - xj(image), rsq = |del|^2.
template <gran_model M>
[[gnu::noinline]] void tracked_pair(const PairArrays &a, const KernelParams &kp, const BlockOutput &out,
                                    size_t i, uint32_t j, size_t e, const double del[3], double rsq) {
    const double radi = a.radius[i], radj = a.radius[j];
    // The history is updated in a copy, and saved and written back before the tracker
    // records the pair (which may throw std::bad_alloc): a failure leaves no change
    // unsaved. A pair without a slot keeps zero history (see history_slot()).
    double *held = nullptr, updated[3] = {0.0, 0.0, 0.0};
    if constexpr (M != GRAN_HOOKE) {
        const uint32_t slot = history_slot(a, kp, out, e);
        if (slot != NeighborList::kNoHistory) {
            held = out.pool->shear(slot);
            std::copy(held, held + 3, updated);
        }
    }
    double *const shear = M != GRAN_HOOKE ? updated : nullptr;
    const double meff = effective_mass(a.mass[i], a.mass[j], a.frozen[i], a.frozen[j]);

    double fij[3], tor[3];
    ContactParts parts;
    contact_force<M, Body::particle, true>(kp, del, rsq, radi, radj, &a.v[3 * i], &a.v[3 * j], &a.w[3 * i],
                                           &a.w[3 * j], meff, shear, fij, tor, &parts);
    if (held) {
        save_if_changed(out, e, held, updated);
        std::copy(updated, updated + 3, held);
    }
    out.tracker->add_pair(*a.particles, i, j, del, std::sqrt(rsq), fij, tor, shear, parts, *out.constants);
    const double ti[3] = {radi * tor[0], radi * tor[1], radi * tor[2]};
    const double tj[3] = {radj * tor[0], radj * tor[1], radj * tor[2]};
    add_contact(a, out, i, j, fij, ti, tj);
}

// A listed pair that does not touch but still has history: its contact has opened,
// and the history is erased.
template <bool Track>
[[gnu::noinline]] void opened_pair(const PairArrays &a, const BlockOutput &out, size_t e) {
    uint32_t &slot = a.slots[e];
    const double *shear = out.pool->shear(slot);
    if (out.saved) out.saved->push_back({uint32_t(e), {shear[0], shear[1], shear[2]}});
    if constexpr (Track) out.tracker->opened(shear, *out.constants);
    out.pool->give(slot);
    slot = NeighborList::kNoHistory;
}

// Touching pairs gathered into vector lanes, evaluated together by contact_lanes()
// when the batch is full, and then added to the particles in the order they came.
// With Equal, all particles have the radius of the first (see block_pairs()).
template <gran_model M, bool Equal>
class LaneBatch {
public:
    LaneBatch(const PairArrays &a, const KernelParams &kp, const BlockOutput &out) : a_(a), kp_(kp), out_(out) {}

    // The touching pair (i, j) of entry e, del = xi - xj(image), rsq = |del|^2. Its
    // particles' values are read when the batch is evaluated, all in one loop, so
    // that the reads wait for memory together.
    void add(size_t i, uint32_t j, size_t e, const double del[3], double rsq) {
        const size_t l = n_++;
        row_[l] = uint32_t(i);
        partner_[l] = j;
        lanes_.rsq[l] = rsq;
        for (int k = 0; k < 3; ++k) lanes_.del[k][l] = del[k];
        if constexpr (M != GRAN_HOOKE) {
            entry_[l] = e;
            slot_[l] = history_slot(a_, kp_, out_, e);
            if (slot_[l] != NeighborList::kNoHistory) __builtin_prefetch(out_.pool->shear(slot_[l]));
        }
        const size_t j3 = 3 * size_t(partner_[l]);
        __builtin_prefetch(&a_.v[j3]);
        __builtin_prefetch(&a_.w[j3]);
        __builtin_prefetch(&a_.f[j3], 1);
        __builtin_prefetch(&a_.t[j3], 1);
        // (at a million particles, the partner's mass and radius were the loads that
        // waited longest in gather())
        __builtin_prefetch(&a_.mass[partner_[l]]);
        if constexpr (!Equal) __builtin_prefetch(&a_.radius[partner_[l]]);
        if (n_ == ContactLanes::kLanes) flush();
    }

    // Evaluates the pending pairs; returns how many pairs the batch has evaluated.
    size_t finish() {
        flush();
        return evaluated_;
    }

private:
    void flush() {
        const size_t n = n_;
        evaluated_ += n;
        for (size_t l = 0; l < n; ++l) gather(l);
        contact_lanes(M, kp_, lanes_, n);
        const ContactLanes &b = lanes_;
        for (size_t l = 0; l < n; ++l) {
            if constexpr (M != GRAN_HOOKE) store_history(l);
            const double fij[3] = {b.force[0][l], b.force[1][l], b.force[2][l]};
            const double ti[3] = {b.torque_i[0][l], b.torque_i[1][l], b.torque_i[2][l]};
            const double tj[3] = {b.torque_j[0][l], b.torque_j[1][l], b.torque_j[2][l]};
            add_contact(a_, out_, row_[l], partner_[l], fij, ti, tj);
        }
        n_ = 0;
    }

    // Lane l's particle values and history.
    void gather(size_t l) {
        const size_t i = row_[l], j = partner_[l];
        ContactLanes &b = lanes_;
        for (int k = 0; k < 3; ++k) {
            b.vi[k][l] = a_.v[3 * i + k];
            b.vj[k][l] = a_.v[3 * j + k];
            b.wi[k][l] = a_.w[3 * i + k];
            b.wj[k][l] = a_.w[3 * j + k];
        }
        b.radi[l] = Equal ? a_.radius[0] : a_.radius[i];
        b.radj[l] = Equal ? a_.radius[0] : a_.radius[j];
        b.mass_i[l] = a_.mass[i];
        b.mass_j[l] = a_.mass[j];
        b.frozen_i[l] = a_.frozen[i];
        b.frozen_j[l] = a_.frozen[j];
        if constexpr (M != GRAN_HOOKE) {
            const double *shear = slot_[l] == NeighborList::kNoHistory ? kZero : out_.pool->shear(slot_[l]);
            for (int k = 0; k < 3; ++k) b.shear[k][l] = shear[k];
        }
    }

    // Lane l's updated history into its slot, saved first when it changed.
    void store_history(size_t l) {
        if (slot_[l] == NeighborList::kNoHistory) return; // stays zero (see history_slot)
        double *shear = out_.pool->shear(slot_[l]);
        const double updated[3] = {lanes_.shear[0][l], lanes_.shear[1][l], lanes_.shear[2][l]};
        save_if_changed(out_, entry_[l], shear, updated);
        std::copy(updated, updated + 3, shear);
    }

    static constexpr double kZero[3] = {0.0, 0.0, 0.0};
    const PairArrays &a_;
    const KernelParams &kp_;
    const BlockOutput &out_;
    ContactLanes lanes_;
    uint32_t row_[ContactLanes::kLanes], partner_[ContactLanes::kLanes], slot_[ContactLanes::kLanes];
    size_t entry_[ContactLanes::kLanes];
    size_t n_ = 0, evaluated_ = 0;
};

// Where rows begin among the entries [first, last), at most kWindow of them: starts[k]
// counts the rows after row that begin at entry first + k, where row is the row of
// entry first - 1, or the first row of the block (rows up to end) for its first entry.
// Empty rows count where they begin, so the row of entry e is row plus the counts up
// to e. row_start is the list's.
constexpr size_t kWindow = 1024;
inline void row_starts_in_window(const uint32_t *row_start, size_t row, size_t end, size_t first, size_t last,
                                 uint32_t *starts) {
    std::fill(starts, starts + (last - first), 0u);
    for (size_t r = row + 1; r < end && row_start[r] < last; ++r) ++starts[row_start[r] - first];
}

// The rows [begin, end): sums forces and torques of touching pairs into f and t (see
// BlockOutput), and erases the history of pairs that have come apart; returns the
// number of contacts. With saved, the history of every pair the evaluation changes is
// recorded there first, so that the change can be undone. With Track, every contact
// is evaluated alone and recorded in the tracker as well; otherwise the touching pairs
// go on to the contact law in batches of vector lanes (LaneBatch), in list order.
//
// Branches that the CPU would mispredict are kept out of the scan. The entries are
// scanned in windows, where rows begin marked beforehand, rather than row by row: rows
// are short and of uneven length (the loop over rows took 10% longer). And a window's
// entries that touch or have history are first gathered without a branch, then taken
// one by one: in a flow few listed pairs touch (1 in 15 in the chute), and a branch on
// each pair's test mispredicted at almost every contact (15% longer). (A scan in
// vector lanes was measured slower: this CPU's gathers cost more than the loads.)
// With Equal, all particles have the radius of the first, and the scan loads no radius:
// the loads bound it (the chute's pair loop took 6-8% longer with them).
template <gran_model M, bool Track, bool Equal>
inline size_t block_pairs(const PairArrays &a, const KernelParams kp, size_t begin, size_t end,
                          const BlockOutput &out) {
    const double *x = a.x, *radius = a.radius, *shift = &a.shift[0][0];
    const uint32_t *entries = a.entries, *row_start = a.row_start, *slots = a.slots;
    const double equal_sum = Equal ? radius[0] + radius[0] : 0.0;
    // entry e of row i: del = xi - xj(image), and |del|^2 returned, with Ri + Rj
    const auto separation = [&](size_t i, size_t e, double del[3], double &radsum) {
        radsum = Equal ? equal_sum : radius[i] + radius[NeighborList::partner(entries[e])];
        return pair_separation(x, shift, i, entries[e], del);
    };
    LaneBatch<M, Equal> batch(a, kp, out);
    size_t contacts = 0, i = begin; // the row of entry e (of entry first - 1 between windows)
    uint32_t starts[kWindow], found[kWindow], found_row[kWindow];
    for (size_t first = row_start[begin]; first < row_start[end]; first += kWindow) {
        const size_t last = std::min<size_t>(first + kWindow, row_start[end]);
        row_starts_in_window(row_start, i, end, first, last, starts);
        size_t count = 0;
        for (size_t e = first; e < last; ++e) {
            i += starts[e - first];
            double del[3], radsum;
            const double rsq = separation(i, e, del, radsum);
            found[count] = uint32_t(e);
            found_row[count] = uint32_t(i);
            bool taken = rsq < radsum * radsum;
            if constexpr (M != GRAN_HOOKE) taken |= slots[e] != NeighborList::kNoHistory;
            count += taken;
        }
        for (size_t k = 0; k < count; ++k) {
            const size_t e = found[k], row = found_row[k];
            double del[3], radsum;
            const double rsq = separation(row, e, del, radsum);
            const uint32_t j = NeighborList::partner(entries[e]);
            if (rsq < radsum * radsum) {
                if constexpr (Track) {
                    tracked_pair<M>(a, kp, out, row, j, e, del, rsq);
                    ++contacts;
                } else {
                    batch.add(row, j, e, del, rsq);
                }
            } else if (M != GRAN_HOOKE) { // not touching, with history: it has opened
                opened_pair<Track>(a, out, e);
            }
        }
    }
    return contacts + batch.finish();
}

// Scratch kept between evaluations, so that stepping does not allocate.
struct PairScratch {
    std::vector<std::vector<Spill>> spills; // one per block
    std::vector<size_t> contacts;           // one per block
    std::vector<size_t> pairs_before[2];    // per phase, the listed pairs of its blocks before each
    std::vector<unsigned char> done;        // one per block, set (atomically) once it is evaluated
};

// Wait until a block's flag is set (see pair_forces()). Its thread is running it. The
// wait spins a while, then yields the core, which the thread waited for may need when
// there are more threads than cores.
inline void wait_done(const unsigned char &flag) {
    for (unsigned spins = 0; !__atomic_load_n(&flag, __ATOMIC_ACQUIRE); ++spins) {
        if (spins >= 4096) std::this_thread::yield();
#if defined(__x86_64__) || defined(__i386__)
        else __builtin_ia32_pause();
#endif
    }
}

// Forces and torques of all particles from zero: all rows, in the blocks' fixed order
// (see the top of this file), on up to threads threads; returns the number of contacts.
// Tracking contacts runs on one thread, in the same order; history saved goes to each
// block's own list (see SavedHistories).
template <gran_model M, bool Track = false>
inline size_t pair_forces(Particles &p, NeighborList &list, const KernelParams kp,
                          SavedHistories *saved, PairScratch &scratch, size_t threads,
                          Tracker *tracker = nullptr, const LawConstants *constants = nullptr) {
    const PairArrays arrays(p, list);
    const RowBlocks blocks = list.blocks();
    const size_t count = blocks.count();
    scratch.spills.resize(count);
    scratch.contacts.assign(count, 0);
    scratch.done.assign(count, 0);
    if (saved) saved->cover(count);
    if (Track) threads = 1;
    const bool equal = all_equal(p.radius.data(), p.size());
    // Each thread starts on a phase's blocks of one contiguous range of rows, so that the
    // particles' lines stay in its core's cache, and then takes blocks left of the others'
    // (see for_phases()); the ranges hold like numbers of listed pairs, as dense and dilute
    // regions cost differently. Phase p has blocks 2k + p. (Ranges split over all blocks
    // could give one thread a block more in each phase.)
    const auto phase_blocks = [count](size_t phase) { return (count + 1 - phase) / 2; };
    for (size_t phase = 0; phase < 2; ++phase) {
        std::vector<size_t> &before = scratch.pairs_before[phase];
        before.assign(phase_blocks(phase) + 1, 0);
        for (size_t k = 0; k < phase_blocks(phase); ++k) {
            const size_t b = 2 * k + phase;
            before[k + 1] = before[k] + list.row_starts()[blocks.end(b)] - list.row_starts()[blocks.begin(b)];
        }
    }
    // An odd block adds to the forces of its own particles and the next block's, which
    // the even blocks on either side add to too: it runs once they are done (its
    // thread waits, if need be, rather than all threads at the end of the first phase).
    // Each particle's sum is then formed in the same order for any thread count.
    for_phases<2>(threads, phase_blocks, [&](size_t phase, size_t k) { return scratch.pairs_before[phase][k]; }, 1,
                  [&](size_t phase, size_t, size_t first, size_t last) {
        for (size_t b = 2 * first + phase; b < 2 * last + phase; b += 2) {
            if (phase == 1) {
                wait_done(scratch.done[b - 1]);
                if (b + 1 < count) wait_done(scratch.done[b + 1]);
            }
            // done however the block ends (a waiter must not wait for a block that threw)
            struct Done {
                unsigned char &flag;
                ~Done() { __atomic_store_n(&flag, 1, __ATOMIC_RELEASE); }
            } mark{scratch.done[b]};
            scratch.spills[b].clear();
            const size_t reach = blocks.end(std::min(b + 1, count - 1));
            // Even blocks are the first to write their own particles and the next
            // block's: they zero them first, so that the lines are fresh in the cache
            // when the contacts add to them.
            if (phase == 0) {
                std::fill(p.force.begin() + 3 * blocks.begin(b), p.force.begin() + 3 * reach, 0.0);
                std::fill(p.torque.begin() + 3 * blocks.begin(b), p.torque.begin() + 3 * reach, 0.0);
            }
            const BlockOutput out{reach, arrays.pools ? &arrays.pools[b] : nullptr, &scratch.spills[b],
                                  saved ? &saved->of(b) : nullptr, tracker, constants};
            scratch.contacts[b] = equal ? block_pairs<M, Track, true>(arrays, kp, blocks.begin(b), blocks.end(b), out)
                                        : block_pairs<M, Track, false>(arrays, kp, blocks.begin(b), blocks.end(b), out);
        }
    });
    size_t contacts = 0;
    for (size_t b = 0; b < count; ++b) {
        contacts += scratch.contacts[b];
        for (const Spill &s : scratch.spills[b])
            for (int k = 0; k < 3; ++k) {
                p.force[3 * s.j + k] -= s.force[k];
                p.torque[3 * s.j + k] -= s.torque[k];
            }
    }
    return contacts;
}

} // namespace gran
