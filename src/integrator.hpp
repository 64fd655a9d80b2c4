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
    // The step's constants, formed as nve/sphere forms them.
    void prepare(double dt) {
        dtv_ = dt;
        dtf_ = 0.5 * dt;
        dtfrotate_ = dtf_ / 0.4;
    }

    // The kick factors of particle i, v += dtfm F and omega += dtirotate T: (dt/2)/m and
    // (dt/2)/(0.4 m r^2), formed each time as nve/sphere forms them (storing them would
    // cost 16 bytes per particle). Frozen particles get zero: their velocity (zero)
    // then stays as it is, and the loops need no branch.
    double dtfm(const Particles &p, size_t i) const { return p.frozen[i] ? 0.0 : dtf_ / p.mass[i]; }
    double dtirotate(const Particles &p, size_t i) const {
        return p.frozen[i] ? 0.0 : dtfrotate_ / (p.radius[i] * p.radius[i] * p.mass[i]);
    }

    // The kick factors of consecutive particles, formed again only when the mass, radius
    // or frozen flag differs from the last particle's: a system of a few kinds of
    // particles then divides rarely.
    class Factors {
    public:
        explicit Factors(const VelocityVerlet &verlet) : verlet_(verlet) {}
        void at(const Particles &p, size_t i, double &dtfm, double &dtirotate) {
            if (p.mass[i] != mass_ || p.radius[i] != radius_ || p.frozen[i] != frozen_) {
                mass_ = p.mass[i];
                radius_ = p.radius[i];
                frozen_ = p.frozen[i];
                dtfm_ = verlet_.dtfm(p, i);
                dtirotate_ = verlet_.dtirotate(p, i);
            }
            dtfm = dtfm_;
            dtirotate = dtirotate_;
        }

    private:
        const VelocityVerlet &verlet_;
        double mass_ = -1.0, radius_ = -1.0, dtfm_ = 0.0, dtirotate_ = 0.0; // masses are > 0
        unsigned char frozen_ = 0;
    };

    // First half kick, then drift, on up to threads threads. In the same pass, compares
    // the new positions with held ones (3 per particle, or null for none), when check.
    // Returns whether any particle moved farther than sqrt(trigger) from its held
    // position (always, without held ones; never, without check).
    bool initial(Particles &p, const double *held, bool check, double trigger, size_t threads) const {
        if (!check) held = nullptr;
        std::array<unsigned char, kMaxThreads> moved{};
        for_chunks(threads, p.size(), [&, held, trigger](size_t t, size_t begin, size_t end) {
            double *x = p.x.data(), *v = p.v.data(), *w = p.omega.data();
            const double *f = p.force.data(), *tq = p.torque.data(), dtv = dtv_;
            bool far = false;
            Factors factors(*this);
            for (size_t i = begin; i < end; ++i) {
                double dtfm_i, dtirotate_i;
                factors.at(p, i, dtfm_i, dtirotate_i);
                double d2 = 0.0;
                for (int k = 0; k < 3; ++k) {
                    const size_t ik = 3 * i + k;
                    v[ik] += dtfm_i * f[ik];
                    w[ik] += dtirotate_i * tq[ik];
                    x[ik] += dtv * v[ik];
                    const double d = held ? x[ik] - held[ik] : 0.0;
                    d2 += d * d;
                }
                far |= d2 > trigger;
            }
            moved[t] = far;
        });
        if (!check) return false;
        return !held || std::find(moved.begin(), moved.end(), 1) != moved.end();
    }

    // Second half kick, on up to threads threads, after completing each particle's force
    // with fields, when given (see FieldForces). In the same pass, checks the next step
    // as first_unstable() does, and returns what it would.
    // What final() found of the next step: its first unstable particle (size() if none)
    // and the square of the farthest any particle will drift.
    struct Next {
        size_t unstable;
        double drift_sq;
    };
    Next final(Particles &p, const FieldForces *fields, double max_drift, size_t threads) const {
        std::array<size_t, kMaxThreads> unstable;
        std::array<double, kMaxThreads> farthest{};
        unstable.fill(p.size());
        for_chunks(threads, p.size(), [&, fields](size_t t, size_t begin, size_t end) {
            double *v = p.v.data(), *w = p.omega.data();
            double *f = p.force.data(), *tq = p.torque.data();
            const double limit = max_drift * max_drift, dtv = dtv_;
            Factors factors(*this);
            bool bad = false;
            double far_sq = 0.0;
            for (size_t i = begin; i < end; ++i) {
                if (fields) fields->apply(i, &f[3 * i], &tq[3 * i]);
                double dtfm_i, dtirotate_i;
                factors.at(p, i, dtfm_i, dtirotate_i);
                for (int k = 0; k < 3; ++k) {
                    v[3 * i + k] += dtfm_i * f[3 * i + k];
                    w[3 * i + k] += dtirotate_i * tq[3 * i + k];
                }
                const double d2 = next_drift_sq(&v[3 * i], &w[3 * i], &f[3 * i], &tq[3 * i], dtfm_i,
                                                dtirotate_i, dtv);
                bad |= !(d2 <= limit);
                far_sq = std::max(far_sq, d2);
            }
            farthest[t] = far_sq;
            // a search only where the pass found something
            if (bad) unstable[t] = first_unstable(p, max_drift, begin, end);
        });
        return {*std::min_element(unstable.begin(), unstable.end()),
                *std::max_element(farthest.begin(), farthest.end())};
    }

    // The first free particle in [begin, end) whose next half kick and drift would move
    // it more than max_drift or give a non-finite velocity or angular velocity; p.size()
    // if none. Reads only, so that a refused step leaves the state untouched.
    size_t first_unstable(const Particles &p, double max_drift, size_t begin = 0,
                          size_t end = SIZE_MAX) const {
        end = std::min(end, p.size());
        const double limit = max_drift * max_drift;
        for (size_t i = begin; i < end; ++i)
            if (!p.frozen[i] && !(next_drift_sq(&p.v[3 * i], &p.omega[3 * i], &p.force[3 * i], &p.torque[3 * i],
                                                dtfm(p, i), dtirotate(p, i), dtv_) <= limit))
                return i;
        return p.size();
    }

private:
    // The square of how far the next half kick and drift of a particle (velocity v, spin
    // w, force f, torque t, 3 each, and its kick factors) move it, or infinity if they
    // give a non-finite velocity or spin. (Frozen particles, whose factors are zero, do
    // not move; first_unstable() does not blame non-finite values on them.)
    static double next_drift_sq(const double *v, const double *w, const double *f, const double *t,
                                double dtfm, double dtirotate, double dtv) {
        double drift = 0.0;
        bool finite = true;
        for (int k = 0; k < 3; ++k) {
            const double vk = v[k] + dtfm * f[k];
            const double wk = w[k] + dtirotate * t[k];
            drift += (dtv * vk) * (dtv * vk);
            finite = finite & std::isfinite(vk) & std::isfinite(wk);
        }
        return finite ? drift : HUGE_VAL;
    }

    double dtv_ = 0.0, dtf_ = 0.0, dtfrotate_ = 0.0;
};

} // namespace gran
