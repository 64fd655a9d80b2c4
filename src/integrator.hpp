// Velocity Verlet for translation and rotation of spheres, with the arithmetic of
// LAMMPS fix nve/sphere (moment of inertia 2/5 m r^2). Frozen particles are not
// integrated.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "field_forces.hpp"
#include "lanes.hpp"
#include "parallel.hpp"
#include "particles.hpp"

namespace gran {

class VelocityVerlet {
public:
    // The step's constants, formed as nve/sphere forms them.
    void prepare(double dt) {
        dtv_ = dt;
        dtf_ = 0.5 * dt;
        dtfrotate_ = dtf_ / 0.4;
    }

    // The kick factors of particle i (see kick_factor()).
    double dtfm(const Particles &p, size_t i) const { return kick_factor(dtf_, p.mass[i], p.frozen[i]); }
    double dtirotate(const Particles &p, size_t i) const {
        return spin_kick_factor(dtfrotate_, p.radius[i], p.mass[i], p.frozen[i]);
    }

    // First half kick, then drift, on up to threads threads. In the same pass, compares
    // the new positions with held ones (3 per particle, or null for none), when check,
    // and then sets moved to how they moved from them. Returns whether the list built at
    // the held positions may miss a pair closer than Ri + Rj (always, without held ones;
    // never, without check).
    //
    // It cannot while every particle is within skin/2 of its held position. Nor can it
    // while the displacements d fit in a box whose diagonal is at most a skin: each
    // particle is then within skin/2 of the box's centre c, and two particles close a
    // gap by at most |(d_i - c) - (d_j - c)| <= skin. A flow that carries all particles
    // along (a chute over its base, a shear band) is thus rebuilt when the displacements
    // differ by a skin, not whenever the fastest particle has moved half of one.
    bool initial(Particles &p, const double *held, bool check, double skin, size_t threads,
                 Displacements &moved) const {
        if (!check) held = nullptr;
        std::array<Displacements, kMaxThreads> each{};
        const VerletArrays arrays = arrays_of(p);
        const double trigger = 0.25 * skin * skin;
        for_pieces(threads, p.size(), [&, held, trigger](size_t t, size_t begin, size_t end) {
            each[t].merge(kick_drift_lanes(arrays, begin, end, held, trigger));
        });
        if (!check) return false;
        if (!held) return true;
        moved = Displacements();
        for (size_t t = 0; t < team(threads); ++t) moved.merge(each[t]);
        return moved.far > 0 && !(moved.spread_sq() <= skin * skin);
    }

    // What a check of the next step found: its first unstable particle (size() if none),
    // the square of the farthest any particle will drift, and the box of the drift's
    // displacements.
    struct Next {
        size_t unstable;
        double drift_sq;
        Displacements drift;
    };

    // Second half kick, on up to threads threads, after completing each particle's force
    // with fields, when given (see FieldForces). In the same pass, checks the next step
    // as first_unstable() does, and returns what it found.
    Next final(Particles &p, const FieldForces *fields, double max_drift, size_t threads) const {
        return checked(p, max_drift, threads, [fields](const VerletArrays &a, size_t begin, size_t end,
                                                       double limit, Displacements &next) {
            return kick_lanes(a, fields, begin, end, limit, next);
        });
    }

    // The same check of the next step alone, once the second half kick is done (at the
    // start of a gran_step call). Reads only, so that a refused step leaves the state
    // untouched.
    Next next_step(Particles &p, double max_drift, size_t threads) const {
        return checked(p, max_drift, threads, next_drift_lanes);
    }

private:
    // The first free particle in [begin, end) whose next half kick and drift would move
    // it more than max_drift or give a non-finite velocity or angular velocity; p.size()
    // if none. Reads only, so that a refused step leaves the state untouched.
    size_t first_unstable(const Particles &p, double max_drift, size_t begin, size_t end) const {
        const double limit = max_drift * max_drift;
        for (size_t i = begin; i < end; ++i)
            if (!p.frozen[i] && !(next_drift_sq(&p.v[3 * i], &p.omega[3 * i], &p.force[3 * i], &p.torque[3 * i],
                                                dtfm(p, i), dtirotate(p, i), dtv_) <= limit))
                return i;
        return p.size();
    }

    // pass(arrays, begin, end, limit, next) over pieces of the particles on up to threads
    // threads (see for_pieces()), returning the largest next_drift_sq() of its piece and
    // its drift's box in next, which counts those over limit; the first unstable particle
    // is searched for only in pieces that have one.
    template <class Pass> Next checked(Particles &p, double max_drift, size_t threads, const Pass &pass) const {
        std::array<size_t, kMaxThreads> unstable;
        std::array<double, kMaxThreads> farthest{};
        std::array<Displacements, kMaxThreads> drift{};
        unstable.fill(p.size());
        const VerletArrays arrays = arrays_of(p);
        for_pieces(threads, p.size(), [&](size_t t, size_t begin, size_t end) {
            Displacements piece;
            farthest[t] = std::max(farthest[t], pass(arrays, begin, end, max_drift * max_drift, piece));
            if (piece.far) unstable[t] = std::min(unstable[t], first_unstable(p, max_drift, begin, end));
            drift[t].merge(piece);
        });
        const size_t used = team(threads);
        Next next{*std::min_element(unstable.begin(), unstable.begin() + used),
                  *std::max_element(farthest.begin(), farthest.begin() + used), Displacements()};
        for (size_t t = 0; t < used; ++t) next.drift.merge(drift[t]);
        return next;
    }

    // How many of the per-thread results a loop on up to threads threads fills.
    static size_t team(size_t threads) { return std::clamp<size_t>(threads, 1, kMaxThreads); }

    VerletArrays arrays_of(Particles &p) const {
        return {p.x.data(), p.v.data(), p.omega.data(), p.force.data(), p.torque.data(), p.mass.data(),
                p.radius.data(), p.frozen.data(), dtv_, dtf_, dtfrotate_};
    }

    double dtv_ = 0.0, dtf_ = 0.0, dtfrotate_ = 0.0;
};

} // namespace gran
