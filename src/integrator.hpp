// Velocity Verlet for translation and rotation of spheres, with the arithmetic of
// LAMMPS fix nve/sphere (moment of inertia 2/5 m r^2). Frozen particles are not
// integrated.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include "particles.hpp"

namespace gran {

class VelocityVerlet {
public:
    // Per-particle kick factors (dt/2)/m and (dt/2)/(0.4 m r^2), formed as nve/sphere
    // forms them,
    // computed once for a timestep and a storage order instead of every step.
    void prepare(const Particles &p, double dt) {
        dtv_ = dt;
        const double dtf = 0.5 * dt, dtfrotate = dtf / 0.4;
        dtfm_.resize(p.size());
        dtirotate_.resize(p.size());
        for (size_t i = 0; i < p.size(); ++i) {
            dtfm_[i] = dtf / p.mass[i];
            dtirotate_[i] = dtfrotate / (p.radius[i] * p.radius[i] * p.mass[i]);
        }
    }

    // The kick factors of particle i: v += dtfm F, omega += dtirotate T.
    double dtfm(size_t i) const { return dtfm_[i]; }
    double dtirotate(size_t i) const { return dtirotate_[i]; }

    // First half kick, then drift.
    void initial(Particles &p) const {
        for (size_t i = 0; i < p.size(); ++i) {
            if (p.frozen[i]) continue;
            kick(p, i);
            for (int k = 0; k < 3; ++k) p.x[3 * i + k] += dtv_ * p.v[3 * i + k];
        }
    }

    // Second half kick. In the same pass, checks the next step as first_unstable()
    // does, and returns what it would.
    size_t final(Particles &p, double max_drift) const {
        size_t unstable = p.size();
        for (size_t i = 0; i < p.size(); ++i) {
            if (p.frozen[i]) continue;
            kick(p, i);
            if (unstable == p.size() && !next_stable(p, i, max_drift * max_drift)) unstable = i;
        }
        return unstable;
    }

    // The first free particle whose next half kick and drift would move it more than
    // max_drift or give a non-finite velocity or angular velocity; size() if none.
    // Reads only, so that a refused step leaves the state untouched.
    size_t first_unstable(const Particles &p, double max_drift) const {
        for (size_t i = 0; i < p.size(); ++i)
            if (!p.frozen[i] && !next_stable(p, i, max_drift * max_drift)) return i;
        return p.size();
    }

private:
    void kick(Particles &p, size_t i) const {
        for (int k = 0; k < 3; ++k) {
            p.v[3 * i + k] += dtfm_[i] * p.force[3 * i + k];
            p.omega[3 * i + k] += dtirotate_[i] * p.torque[3 * i + k];
        }
    }

    // The next half kick of particle i, as kick() would compute it, stays finite and
    // drifts the particle by no more than sqrt(limit).
    bool next_stable(const Particles &p, size_t i, double limit) const {
        double drift = 0.0;
        bool finite = true;
        for (int k = 0; k < 3; ++k) {
            const double v = p.v[3 * i + k] + dtfm_[i] * p.force[3 * i + k];
            const double w = p.omega[3 * i + k] + dtirotate_[i] * p.torque[3 * i + k];
            drift += (dtv_ * v) * (dtv_ * v);
            finite = finite && std::isfinite(v) && std::isfinite(w);
        }
        return finite && drift <= limit;
    }

    double dtv_ = 0.0;
    std::vector<double> dtfm_, dtirotate_;
};

} // namespace gran
