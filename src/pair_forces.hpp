// The loop over listed pairs that applies the contact law to the touching ones.
//
// Rows (particles in storage order) are split into blocks whose size depends only on
// the number of particles. Even blocks are evaluated first, in parallel, then odd
// ones. A block writes forces to its own particles and the next block's; the share of
// a partner further on (rare: storage is in spatial order) is spilled and applied
// after all blocks, in block order. Each particle's force is thus summed in the same
// order for any thread count, and each pair's history is written by its row's block.
#pragma once

#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <vector>

#include "contact.hpp"
#include "neighbor.hpp"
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
    std::vector<SavedHistory> *saved;
    Tracker *tracker;
    const LawConstants *constants;
};

// A touching pair (i, j) of list entry e, del = xi - xj(image), rsq = |del|^2: the contact
// law, and its force and torque added to i and j (or spilled). Kept out of line, so that
// the scan over the many open pairs stays a short loop with its values in registers.
template <gran_model M, bool Track>
[[gnu::noinline]] void touching_pair(const PairArrays &a, const KernelParams &kp, const BlockOutput &out,
                                     size_t i, uint32_t j, size_t e, const double del[3], double rsq) {
    const double radi = a.radius[i], radj = a.radius[j];
    double *shear = nullptr, fresh[3] = {0.0, 0.0, 0.0};
    SavedHistory before;
    if constexpr (M != GRAN_HOOKE) {
        uint32_t &slot = a.slots[e];
        // A new contact starts from zero. Without a shear update (the setup evaluation)
        // its history stays zero: it needs no slot yet, and there is nothing to undo.
        if (slot == NeighborList::kNoHistory && kp.shear_update) slot = out.pool->take();
        shear = slot == NeighborList::kNoHistory ? fresh : out.pool->shear(slot);
        if (out.saved) before = {i, e, {shear[0], shear[1], shear[2]}, 1};
    }
    const double *mass = a.mass;
    double meff = mass[i] * mass[j] / (mass[i] + mass[j]);
    if (a.frozen[i]) meff = mass[j];
    if (a.frozen[j]) meff = mass[i];

    double fij[3], tor[3];
    ContactParts parts;
    contact_force<M, Body::particle, Track>(kp, del, rsq, radi, radj, &a.v[3 * i], &a.v[3 * j],
                                            &a.w[3 * i], &a.w[3 * j], meff, shear, fij, tor, &parts);
    if constexpr (Track)
        out.tracker->add_pair(*a.particles, i, j, del, std::sqrt(rsq), fij, tor, shear, parts, *out.constants);
    if constexpr (M != GRAN_HOOKE)
        if (out.saved && !std::equal(shear, shear + 3, before.shear)) out.saved->push_back(before);
    double *f = a.f, *t = a.t;
    for (int k = 0; k < 3; ++k) {
        f[3 * i + k] += fij[k];
        t[3 * i + k] -= radi * tor[k];
    }
    if (j < out.direct_end) {
        for (int k = 0; k < 3; ++k) {
            f[3 * j + k] -= fij[k];
            t[3 * j + k] -= radj * tor[k];
        }
    } else {
        out.spill->push_back({j, {fij[0], fij[1], fij[2]}, {radj * tor[0], radj * tor[1], radj * tor[2]}});
    }
}

// A listed pair that does not touch but still has history: its contact has opened,
// and the history is erased.
template <bool Track>
[[gnu::noinline]] void opened_pair(const PairArrays &a, const BlockOutput &out, size_t i, size_t e) {
    uint32_t &slot = a.slots[e];
    const double *shear = out.pool->shear(slot);
    if (out.saved) out.saved->push_back({i, e, {shear[0], shear[1], shear[2]}, 1});
    if constexpr (Track) out.tracker->opened(shear, *out.constants);
    out.pool->give(slot);
    slot = NeighborList::kNoHistory;
}

// The rows [begin, end): sums forces and torques of touching pairs into f and t (see
// BlockOutput), and erases the history of pairs that have come apart; returns the
// number of contacts. With saved, the history of every pair the evaluation changes is
// recorded there first, so that the change can be undone. With Track, every contact
// is recorded in the tracker as well. The kernel is a template so that each model's
// loop is compiled without per-pair branching on the model. (A branch-free pass that
// first marks touching pairs was measured slower: the touching test predicts well.)
template <gran_model M, bool Track>
inline size_t block_pairs(const PairArrays &a, const KernelParams kp, size_t begin, size_t end,
                          const BlockOutput &out) {
    const double *x = a.x, *radius = a.radius;
    const uint32_t *entries = a.entries, *row_start = a.row_start, *slots = a.slots;
    size_t contacts = 0;

    // Touching pairs are gathered in batches and then handed to the contact law in the
    // same order, fetching ahead what the next ones will need: a contact's cost is
    // mostly waiting for its partner's velocity, spin, force and torque.
    struct Touching {
        size_t i, e;
        uint32_t j;
        double del[3], rsq;
    };
    constexpr size_t kBatch = 128, kAhead = 6;
    Touching batch[kBatch];
    size_t batched = 0;
    const auto fetch = [&](const Touching &t) {
        const size_t j3 = 3 * size_t(t.j);
        __builtin_prefetch(&a.v[j3]);
        __builtin_prefetch(&a.v[j3 + 2]);
        __builtin_prefetch(&a.w[j3]);
        __builtin_prefetch(&a.w[j3 + 2]);
        __builtin_prefetch(&a.f[j3], 1);
        __builtin_prefetch(&a.f[j3 + 2], 1);
        __builtin_prefetch(&a.t[j3], 1);
        __builtin_prefetch(&a.t[j3 + 2], 1);
        __builtin_prefetch(&a.mass[t.j]);
    };
    const auto flush = [&] {
        for (size_t k = 0; k < batched && k < kAhead; ++k) fetch(batch[k]);
        for (size_t k = 0; k < batched; ++k) {
            if (k + kAhead < batched) fetch(batch[k + kAhead]);
            const Touching &t = batch[k];
            touching_pair<M, Track>(a, kp, out, t.i, t.j, t.e, t.del, t.rsq);
        }
        contacts += batched;
        batched = 0;
    };

    for (size_t i = begin; i < end; ++i) {
        const double xi[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
        const double radi = radius[i];
        const size_t row_end = row_start[i + 1];
        for (size_t e = row_start[i]; e < row_end; ++e) {
            const uint32_t j = NeighborList::partner(entries[e]);
            const uint32_t code = NeighborList::shift_code(entries[e]);
            double del[3];
            if (code == NeighborList::kNoShift) {
                for (int k = 0; k < 3; ++k) del[k] = xi[k] - x[3 * j + k];
            } else {
                // j's periodic image, formed as LAMMPS forms a ghost's coordinates
                const double *sh = a.shift[code];
                for (int k = 0; k < 3; ++k) del[k] = xi[k] - (x[3 * j + k] + sh[k]);
            }
            const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
            const double radsum = radi + radius[j];
            if (rsq < radsum * radsum) {
                batch[batched++] = {i, e, j, {del[0], del[1], del[2]}, rsq};
                if (batched == kBatch) flush();
            } else if (M != GRAN_HOOKE && slots[e] != NeighborList::kNoHistory) {
                opened_pair<Track>(a, out, i, e);
            }
        }
    }
    flush();
    return contacts;
}

// Scratch kept between evaluations, so that stepping does not allocate.
struct PairScratch {
    std::vector<std::vector<Spill>> spills; // one per block
    std::vector<size_t> contacts;           // one per block
};

// Forces and torques of all particles from zero: all rows, in the blocks' fixed order
// (see the top of this file), on up to threads threads; returns the number of contacts. Saving history or tracking contacts runs on
// one thread, in the same order.
template <gran_model M, bool Track = false>
inline size_t pair_forces(Particles &p, NeighborList &list, const KernelParams kp,
                          std::vector<SavedHistory> *saved, PairScratch &scratch, size_t threads,
                          Tracker *tracker = nullptr, const LawConstants *constants = nullptr) {
    const PairArrays arrays(p, list);
    const RowBlocks blocks = list.blocks();
    const size_t count = blocks.count();
    scratch.spills.resize(count);
    scratch.contacts.assign(count, 0);
    if (saved || Track) threads = 1;
    for (size_t phase = 0; phase < 2; ++phase) {
        // Each thread takes the blocks of one contiguous range of rows, so that the
        // particles' lines stay in its core's cache; the ranges hold like numbers of
        // listed pairs, as dense and dilute regions cost differently.
        const auto pairs_before = [&](size_t b) {
            return b < count ? size_t(list.row_starts()[blocks.begin(b)]) : list.size();
        };
        for_chunks(threads, count, [&](size_t, size_t first, size_t last) {
          for (size_t b = first + (first % 2 != phase); b < last; b += 2) {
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
                                  saved, tracker, constants};
            scratch.contacts[b] = block_pairs<M, Track>(arrays, kp, blocks.begin(b), blocks.end(b), out);
          }
        }, pairs_before);
    }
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
