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
#include "parallel.hpp"
#include "particles.hpp"

namespace gran {

class VelocityVerlet {
public:
    // Per-particle kick factors (dt/2)/m and (dt/2)/(0.4 m r^2), formed as nve/sphere
    // forms them, computed once for a timestep and a storage order instead of every
    // step. Frozen particles get zero: their velocity (zero) then stays as it is, and
    // the loops need no branch.
    void prepare(const Particles &p, double dt) {
        dtv_ = dt;
        const double dtf = 0.5 * dt, dtfrotate = dtf / 0.4;
        dtfm_.resize(p.size());
        dtirotate_.resize(p.size());
        for (size_t i = 0; i < p.size(); ++i) {
            dtfm_[i] = p.frozen[i] ? 0.0 : dtf / p.mass[i];
            dtirotate_[i] = p.frozen[i] ? 0.0 : dtfrotate / (p.radius[i] * p.radius[i] * p.mass[i]);
        }
    }

    // The kick factors of particle i: v += dtfm F, omega += dtirotate T.
    double dtfm(size_t i) const { return dtfm_[i]; }
    double dtirotate(size_t i) const { return dtirotate_[i]; }

    // First half kick, then drift, on up to threads threads. In the same pass, compares
    // the new positions with held ones (3 per particle, or null for none). Returns
    // whether any particle moved farther than sqrt(trigger) from its held position.
    bool initial(Particles &p, const double *held, double trigger, size_t threads) const {
        std::array<unsigned char, kMaxThreads> moved{};
        for_chunks(threads, p.size(), [&, held, trigger](size_t t, size_t begin, size_t end) {
            double *x = p.x.data(), *v = p.v.data(), *w = p.omega.data();
            const double *f = p.force.data(), *tq = p.torque.data();
            const double *dtfm = dtfm_.data(), *dtirotate = dtirotate_.data(), dtv = dtv_;
            bool far = false;
            for (size_t i = begin; i < end; ++i) {
                double d2 = 0.0;
                for (int k = 0; k < 3; ++k) {
                    const size_t ik = 3 * i + k;
                    v[ik] += dtfm[i] * f[ik];
                    w[ik] += dtirotate[i] * tq[ik];
                    x[ik] += dtv * v[ik];
                    const double d = held ? x[ik] - held[ik] : 0.0;
                    d2 += d * d;
                }
                far |= d2 > trigger;
            }
            moved[t] = far;
        });
        return !held || std::find(moved.begin(), moved.end(), 1) != moved.end();
    }

    // Second half kick, on up to threads threads, after completing each particle's force
    // with fields, when given (see FieldForces). In the same pass, checks the next step
    // as first_unstable() does, and returns what it would.
    size_t final(Particles &p, const FieldForces *fields, double max_drift, size_t threads) const {
        std::array<size_t, kMaxThreads> unstable;
        unstable.fill(p.size());
        for_chunks(threads, p.size(), [&, fields](size_t t, size_t begin, size_t end) {
            double *v = p.v.data(), *w = p.omega.data();
            double *f = p.force.data(), *tq = p.torque.data();
            const double *dtfm = dtfm_.data(), *dtirotate = dtirotate_.data();
            for (size_t i = begin; i < end; ++i) {
                if (fields) fields->apply(i, &f[3 * i], &tq[3 * i]);
                for (int k = 0; k < 3; ++k) {
                    v[3 * i + k] += dtfm[i] * f[3 * i + k];
                    w[3 * i + k] += dtirotate[i] * tq[3 * i + k];
                }
            }
            unstable[t] = first_unstable(p, max_drift, begin, end);
        });
        return *std::min_element(unstable.begin(), unstable.end());
    }

    // The first free particle in [begin, end) whose next half kick and drift would move
    // it more than max_drift or give a non-finite velocity or angular velocity; p.size()
    // if none. Reads only, so that a refused step leaves the state untouched.
    size_t first_unstable(const Particles &p, double max_drift, size_t begin = 0,
                          size_t end = SIZE_MAX) const {
        end = std::min(end, p.size());
        const double *v = p.v.data(), *w = p.omega.data();
        const double *f = p.force.data(), *tq = p.torque.data();
        const double *dtfm = dtfm_.data(), *dtirotate = dtirotate_.data(), dtv = dtv_;
        const double limit = max_drift * max_drift;
        // one branch-free pass, then a search only where it found something
        bool bad = false;
        for (size_t i = begin; i < end; ++i) bad |= !next_stable(v, w, f, tq, dtfm, dtirotate, dtv, i, limit);
        if (bad)
            for (size_t i = begin; i < end; ++i)
                if (!p.frozen[i] && !next_stable(v, w, f, tq, dtfm, dtirotate, dtv, i, limit)) return i;
        return p.size();
    }

private:
    // The next half kick of particle i stays finite and drifts the particle by no more
    // than sqrt(limit). (Frozen particles, whose factors are zero, always pass but for
    // non-finite values, which first_unstable() does not blame on them.)
    static bool next_stable(const double *v, const double *w, const double *f, const double *tq,
                            const double *dtfm, const double *dtirotate, double dtv, size_t i,
                            double limit) {
        double drift = 0.0;
        bool finite = true;
        for (int k = 0; k < 3; ++k) {
            const double vk = v[3 * i + k] + dtfm[i] * f[3 * i + k];
            const double wk = w[3 * i + k] + dtirotate[i] * tq[3 * i + k];
            drift += (dtv * vk) * (dtv * vk);
            finite = finite & std::isfinite(vk) & std::isfinite(wk);
        }
        return finite & (drift <= limit);
    }

    double dtv_ = 0.0;
    std::vector<double> dtfm_, dtirotate_;
};

} // namespace gran
