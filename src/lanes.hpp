// The hot loops that evaluate many particles or pairs at once in vector lanes. Each is
// compiled for AVX-512, AVX2 and the baseline CPU, and the best the CPU has is chosen
// when the library loads (lanes.cpp):
//
// - contact_lanes() applies the contact law to a batch of touching pairs;
// - kick_drift_lanes() and kick_lanes() are the two passes of velocity Verlet (with
//   loops of their own for AVX-512, see lanes.cpp), and next_drift_lanes() the second's
//   check of the next step alone;
// - search_lanes() finds a neighbor list row's partners among the candidates of its
//   cells (in AVX-512 registers where the CPU has it, scalar otherwise);
// - all_equal() tells whether all particles have one radius.
//
// Each lane does exactly the scalar operations, in IEEE double precision without fused
// multiply-adds, so that results do not depend on the CPU the library runs on, and
// agree with the scalar code (and LAMMPS) to the bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "contact.hpp"
#include "field_forces.hpp"
#include "gran.h"
#include "neighbor.hpp"

namespace gran {

// The separation del = xi - xj of the pair (i, entry) (j's periodic image formed as
// LAMMPS forms a ghost's coordinates; shift holds 3 values per shift code) and its
// square, (dx^2 + dy^2) + dz^2 as the scalar sum rounds. x and y go as one pair of lanes
// (SSE2 on any x86-64): the pair loop's rows, whose scan is bound by its instructions,
// then take 12% fewer.
inline double pair_separation(const double *x, const double *shift, size_t i, uint32_t entry, double del[3]) {
    using Pair = double __attribute__((vector_size(16)));
    const auto load = [](const double *at) {
        Pair v;
        __builtin_memcpy(&v, at, sizeof v);
        return v;
    };
    const size_t j = NeighborList::partner(entry);
    const uint32_t code = NeighborList::shift_code(entry);
    Pair xj = load(&x[3 * j]);
    double zj = x[3 * j + 2];
    if (code != NeighborList::kNoShift) {
        xj += load(&shift[3 * code]);
        zj += shift[3 * code + 2];
    }
    const Pair d = load(&x[3 * i]) - xj;
    del[0] = d[0];
    del[1] = d[1];
    del[2] = x[3 * i + 2] - zj;
    const Pair square = d * d;
    return (square[0] + square[1]) + del[2] * del[2];
}

// A batch of touching pairs, one per lane, structure of arrays: what the contact law
// reads (filled by the caller) and writes.
struct ContactLanes {
    static constexpr size_t kLanes = 64;
    // in
    double del[3][kLanes], rsq[kLanes], radi[kLanes], radj[kLanes];
    double vi[3][kLanes], vj[3][kLanes], wi[3][kLanes], wj[3][kLanes];
    double mass_i[kLanes], mass_j[kLanes];
    double frozen_i[kLanes], frozen_j[kLanes]; // 1 or 0
    // in and out: the history (ignored for GRAN_HOOKE)
    double shear[3][kLanes];
    // out: the force on i (j gets minus it), and the torques radi tor and radj tor
    // that i and j lose (see contact_force)
    double force[3][kLanes], torque_i[3][kLanes], torque_j[3][kLanes];
};

// The contact law of model m for lanes 0 .. n - 1 of a batch.
void contact_lanes(gran_model m, const KernelParams &kp, ContactLanes &lanes, size_t n);

// The kick factors of a particle, v += dtfm F and omega += dtirotate T, formed as
// nve/sphere forms them from dtf = dt/2 and dtfrotate = dtf / 0.4. Frozen particles get
// zero: their velocity (zero) then stays as it is, and the loops need no branch.
inline double kick_factor(double dtf, double mass, unsigned char frozen) { return frozen ? 0.0 : dtf / mass; }
inline double spin_kick_factor(double dtfrotate, double radius, double mass, unsigned char frozen) {
    return frozen ? 0.0 : dtfrotate / (radius * radius * mass);
}

// The square of how far the next half kick and drift of a particle (velocity v, spin
// w, force f, torque t, 3 each, and its kick factors) move it, or infinity if they
// give a non-finite velocity or spin; step gets the drift's components (dtv vk, as the
// drift forms them).
inline double next_drift(const double *v, const double *w, const double *f, const double *t, double dtfm,
                         double dtirotate, double dtv, double step[3]) {
    double drift = 0.0;
    int finite = 1; // (combined with & rather than &&, so that the loops stay free of branches)
    for (int k = 0; k < 3; ++k) {
        const double vk = v[k] + dtfm * f[k];
        const double wk = w[k] + dtirotate * t[k];
        step[k] = dtv * vk;
        drift += step[k] * step[k];
        finite &= int(std::isfinite(vk)) & int(std::isfinite(wk));
    }
    return finite ? drift : HUGE_VAL;
}
inline double next_drift_sq(const double *v, const double *w, const double *f, const double *t, double dtfm,
                            double dtirotate, double dtv) {
    double step[3];
    return next_drift(v, w, f, t, dtfm, dtirotate, dtv, step);
}

// What the integration passes read and write, and the step's constants.
struct VerletArrays {
    double *x, *v, *w, *f, *t; // 3 per particle
    const double *mass, *radius;
    const unsigned char *frozen;
    double dtv, dtf, dtfrotate;
};

// How particles have moved since their held positions, or will move in the next drift:
// how many farther than a trigger distance, and the box that bounds their displacements
// (lo, hi per axis; empty for no particles).
struct Displacements {
    size_t far = 0;
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};

    // The box of no displacement, and the one of displacements unknown (unbounded).
    static Displacements none() { return box(0.0); }
    static Displacements unknown() { return box(HUGE_VAL); }

    void merge(const Displacements &d) {
        far += d.far;
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], d.lo[k]);
            hi[k] = std::max(hi[k], d.hi[k]);
        }
    }
    // The square of the box's diagonal.
    double spread_sq() const {
        double s = 0.0;
        for (int k = 0; k < 3; ++k) s += (hi[k] - lo[k]) * (hi[k] - lo[k]);
        return s;
    }

private:
    static Displacements box(double half) {
        Displacements d;
        for (int k = 0; k < 3; ++k) {
            d.lo[k] = -half;
            d.hi[k] = half;
        }
        return d;
    }
};

// The first half kick and the drift of particles [begin, end). With held positions (3
// per particle), returns how the particles moved from them, counting those that end
// farther than sqrt(trigger); without, returns an empty Displacements.
Displacements kick_drift_lanes(const VerletArrays &a, size_t begin, size_t end, const double *held,
                               double trigger);

// The second half kick of particles [begin, end), after completing each one's force
// with fields, when given. Returns the largest next_drift_sq() of them; next gets the
// next drift's box (next_drift()'s steps), and counts those over limit.
double kick_lanes(const VerletArrays &a, const FieldForces *fields, size_t begin, size_t end, double limit,
                  Displacements &next);

// The same check of the next step as kick_lanes() makes, alone, for particles [begin, end)
// whose second half kick is done. Reads only.
double next_drift_lanes(const VerletArrays &a, size_t begin, size_t end, double limit, Displacements &next);

// Whether values[0, n) are all the same (true for n = 0).
bool all_equal(const double *values, size_t n);

// The particles of the neighbor search's cells, cell by cell, each cell's in storage
// order: their positions in that order (so that a run of cells reads as contiguous
// memory), and their storage indices. radius and frozen are by storage index.
struct SearchBins {
    const double *x, *y, *z;
    const uint32_t *index;
    const double *radius;
    const unsigned char *frozen;
};

// The search of one row: particle i (storage index) and the ranges [first[c], last[c])
// of SearchBins that hold its candidates, with the image shift code of each.
struct SearchRow {
    uint32_t i;
    double xi[3], radius, skin;
    bool frozen;
    size_t ranges;
    const uint32_t *first, *last, *code;
};

// Whether search_lanes() takes its ranges in vector lanes, where the CPU has AVX-512:
// then a range may span several cells (adjacent ones that are adjacent in the bins too),
// and each candidate is tested for j > i. Otherwise each range must be one cell, whose
// candidates are taken from its end down to the first j <= i.
bool search_in_strips();

// The entries of row i (partners j > i within Ri + Rj + skin of their image, packed with
// the shift code, frozen pairs left out) written to out, in no particular order; out has
// room for every candidate of the ranges and 8 more. Returns how many, and counts in
// touching those closer than Ri + Rj. Both forms compare the same doubles, formed as the
// scalar code forms them, so that they find the same rows.
size_t search_lanes(const SearchBins &bins, const SearchRow &row, const double (*shift)[3], uint32_t *out,
                    size_t &touching);

} // namespace gran
