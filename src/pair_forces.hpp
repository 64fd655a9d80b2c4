// The loop over listed pairs that applies the contact law to the touching ones.
#pragma once

#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <vector>

#include "contact.hpp"
#include "neighbor.hpp"
#include "particles.hpp"
#include "tracking.hpp"

namespace gran {

// Sum the forces and torques of all touching pairs into p.force and p.torque, and
// erase the history of pairs that have come apart; returns the number of contacts.
// With saved, the history of every pair the evaluation changes is recorded there
// first, so that the change can be undone.
// The kernel is a template so that each model's loop is compiled without per-pair
// branching on the model. (A branch-free pass that first marks touching pairs was
// measured slower: the touching test predicts well.) With Track, every contact is
// recorded in the tracker as well.
template <gran_model M, bool Track = false>
inline size_t pair_forces(Particles &p, NeighborList &list, const KernelParams kp,
                          std::vector<SavedHistory> *saved, Tracker *tracker = nullptr,
                          const LawConstants *constants = nullptr) {
    const double *x = p.x.data(), *v = p.v.data(), *w = p.omega.data();
    const double *radius = p.radius.data(), *mass = p.mass.data();
    const unsigned char *frozen = p.frozen.data();
    double *f = p.force.data(), *t = p.torque.data();
    const uint32_t *entries = list.entries();
    double *history = list.history();
    unsigned char *history_set = list.history_set();
    size_t contacts = 0;
    // Local copies: the flag stores below go through unsigned char, which may alias
    // anything, so the compiler would otherwise reload these from the list each time.
    const uint32_t *row_start = list.row_starts();
    const size_t rows = list.rows();
    double shift[27][3];
    for (uint32_t c = 0; c < 27; ++c)
        for (int k = 0; k < 3; ++k) shift[c][k] = list.shift(c)[k];

    for (size_t i = 0; i < rows; ++i) {
        const double xi[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
        const double radi = radius[i];
        const size_t end = row_start[i + 1];
        for (size_t e = row_start[i]; e < end; ++e) {
            const uint32_t j = NeighborList::partner(entries[e]);
            const uint32_t code = NeighborList::shift_code(entries[e]);
            double del[3];
            if (code == NeighborList::kNoShift) {
                for (int k = 0; k < 3; ++k) del[k] = xi[k] - x[3 * j + k];
            } else {
                // j's periodic image, formed as LAMMPS forms a ghost's coordinates
                const double *sh = shift[code];
                for (int k = 0; k < 3; ++k) del[k] = xi[k] - (x[3 * j + k] + sh[k]);
            }
            const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
            const double radj = radius[j];
            const double radsum = radi + radj;
            double *shear = M == GRAN_HOOKE ? nullptr : &history[3 * e];
            if (rsq >= radsum * radsum) {
                // the contact is open: its history is erased
                if constexpr (M != GRAN_HOOKE) {
                    if (history_set[e]) {
                        if (saved) saved->push_back({e, {shear[0], shear[1], shear[2]}, 1});
                        if constexpr (Track) tracker->opened(shear, *constants);
                        shear[0] = shear[1] = shear[2] = 0.0;
                        history_set[e] = 0;
                    }
                }
                continue;
            }
            SavedHistory before;
            if constexpr (M != GRAN_HOOKE) {
                if (saved) before = {e, {shear[0], shear[1], shear[2]}, history_set[e]};
                history_set[e] = 1;
            }
            double meff = mass[i] * mass[j] / (mass[i] + mass[j]);
            if (frozen[i]) meff = mass[j];
            if (frozen[j]) meff = mass[i];

            double fij[3], tor[3];
            ContactParts parts;
            contact_force<M, Body::particle, Track>(kp, del, rsq, radi, radj, &v[3 * i], &v[3 * j],
                                                    &w[3 * i], &w[3 * j], meff, shear, fij, tor,
                                                    &parts);
            if constexpr (Track)
                tracker->add_pair(p, i, j, del, std::sqrt(rsq), fij, tor, shear, parts, *constants);
            if constexpr (M != GRAN_HOOKE)
                if (saved && !std::equal(shear, shear + 3, before.shear)) saved->push_back(before);
            for (int k = 0; k < 3; ++k) {
                f[3 * i + k] += fij[k];
                t[3 * i + k] -= radi * tor[k];
                f[3 * j + k] -= fij[k];
                t[3 * j + k] -= radj * tor[k];
            }
            ++contacts;
        }
    }
    return contacts;
}

} // namespace gran
