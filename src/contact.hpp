// The granular contact law of LAMMPS's gran/* pair styles (Silbert et al. 2001):
//
//   F = f * [ (kn delta n - meff gamma_n v_n) - (kt s + meff gamma_t v_t) ]
//
// with f = 1 (Hooke), sqrt(delta Ri Rj / (Ri + Rj)) (hertz/history) or
// sqrt(delta / (Ri + Rj)) (the original hertzian). The arithmetic follows LAMMPS's
// PairGranHookeHistory::compute() operation by operation, since parity to
// round-off depends on it.
#pragma once

#include <cmath>

#include "gran.h"

namespace gran {

struct ContactLaw {
    gran_model model = GRAN_HOOKE_HISTORY;
    double kn = 0, gamma_n = 0, xmu = 0;
    int dampflag = 1;
    bool limit_damping = false;
    bool tangential_override = false;
    double kt_override = 0, gamma_t_override = 0;
    bool defined = false;

    // LAMMPS: kt = kn*2/7 and gamma_t = gamma_n/2 unless given; dampflag 0 zeroes gamma_t.
    double kt() const { return tangential_override ? kt_override : kn * 2.0 / 7.0; }
    double gamma_t() const {
        if (dampflag == 0) return 0.0;
        return tangential_override ? gamma_t_override : 0.5 * gamma_n;
    }
    bool has_history() const { return model != GRAN_HOOKE; }
};

// Parameters resolved once per force evaluation.
struct KernelParams {
    double kn, kt, gamma_n, gamma_t, xmu, dt;
    bool limit_damping;
    bool shear_update; // false in the setup evaluation, as LAMMPS's setupflag
};

template <gran_model M>
inline double hertz_factor(double delta, double radi, double radj, double radsum) {
    if constexpr (M == GRAN_HERTZ_HISTORY) return std::sqrt(delta * radi * radj / radsum);
    else if constexpr (M == GRAN_HERTZIAN) return std::sqrt(delta / radsum);
    else return 1.0;
}

// One touching pair. del = xi - xj, rsq = |del|^2 < (radi + radj)^2. shear is the
// pair's history (3 values, ignored for GRAN_HOOKE). On return fij is the force on i
// (j gets -fij) and tor is the torque term: torque_i -= radi*tor, torque_j -= radj*tor.
template <gran_model M>
[[gnu::always_inline]] inline void contact_force(const KernelParams &p, const double del[3], double rsq,
                          double radi, double radj, const double *vi, const double *vj,
                          const double *wi, const double *wj, double meff,
                          double *shear, double fij[3], double tor[3]) {
    const double radsum = radi + radj;
    const double r = std::sqrt(rsq);
    const double rinv = 1.0 / r;
    const double rsqinv = 1.0 / rsq;

    // relative translational velocity, split into normal and tangential parts
    const double vr[3] = {vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]};
    const double vnnr = vr[0] * del[0] + vr[1] * del[1] + vr[2] * del[2];
    double vt[3];
    for (int k = 0; k < 3; ++k) vt[k] = vr[k] - del[k] * vnnr * rsqinv;

    // relative rotational velocity
    double wr[3];
    for (int k = 0; k < 3; ++k) wr[k] = (radi * wi[k] + radj * wj[k]) * rinv;

    // normal force: ccel * del, scaled by the Hertz factor
    const double damp = meff * p.gamma_n * vnnr * rsqinv;
    double ccel = p.kn * (radsum - r) * rinv - damp;
    const double poly = hertz_factor<M>(radsum - r, radi, radj, radsum);
    if constexpr (M != GRAN_HOOKE && M != GRAN_HOOKE_HISTORY) ccel *= poly;
    if (p.limit_damping && ccel < 0.0) ccel = 0.0;

    // relative velocity at the contact point: vt + del x wr
    const double vtr[3] = {vt[0] - (del[2] * wr[1] - del[1] * wr[2]),
                           vt[1] - (del[0] * wr[2] - del[2] * wr[0]),
                           vt[2] - (del[1] * wr[0] - del[0] * wr[1])};
    const double fn = p.xmu * std::fabs(ccel * r);
    double fs[3];

    if constexpr (M == GRAN_HOOKE) {
        // no history: tangential damping capped by Coulomb
        (void)shear;
        const double vrel = std::sqrt(vtr[0] * vtr[0] + vtr[1] * vtr[1] + vtr[2] * vtr[2]);
        const double fsmag = meff * p.gamma_t * vrel;
        // selects rather than branches: whether a contact slides is unpredictable, and
        // the safe denominator keeps trapping floating-point environments quiet
        const double capped = (fn < fsmag ? fn : fsmag) / (vrel != 0.0 ? vrel : 1.0);
        const double ft = vrel != 0.0 ? capped : 0.0;
        for (int k = 0; k < 3; ++k) fs[k] = -ft * vtr[k];
    } else {
        if (p.shear_update)
            for (int k = 0; k < 3; ++k) shear[k] += vtr[k] * p.dt;
        // LAMMPS tests sqrt(|s|^2) != 0, which holds exactly when |s|^2 != 0
        const double shrmag_sq = shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2];

        // keep the history in the current tangent plane
        const double rsht = (shear[0] * del[0] + shear[1] * del[1] + shear[2] * del[2]) * rsqinv;
        if (p.shear_update)
            for (int k = 0; k < 3; ++k) shear[k] -= rsht * del[k];

        // tangential force: spring on the history plus dashpot
        for (int k = 0; k < 3; ++k) {
            const double elastic_viscous = p.kt * shear[k] + meff * p.gamma_t * vtr[k];
            if constexpr (M == GRAN_HOOKE_HISTORY) fs[k] = -elastic_viscous;
            else fs[k] = -poly * elastic_viscous;
        }

        // Coulomb: rescale history and force so that |Ft| = xmu |Fn|, where history
        // exists; with no history to rescale, there is no tangential force.
        const double fsmag = std::sqrt(fs[0] * fs[0] + fs[1] * fs[1] + fs[2] * fs[2]);
        if (fsmag > fn) {
            if (shrmag_sq != 0.0) {
                const double ratio = fn / fsmag;
                if (p.kt != 0.0) {
                    for (int k = 0; k < 3; ++k) {
                        const double viscous = meff * p.gamma_t * vtr[k] / p.kt;
                        shear[k] = ratio * (shear[k] + viscous) - viscous;
                    }
                }
                for (int k = 0; k < 3; ++k) fs[k] *= ratio;
            } else {
                fs[0] = fs[1] = fs[2] = 0.0;
            }
        }
    }

    for (int k = 0; k < 3; ++k) fij[k] = del[k] * ccel + fs[k];
    tor[0] = rinv * (del[1] * fs[2] - del[2] * fs[1]);
    tor[1] = rinv * (del[2] * fs[0] - del[0] * fs[2]);
    tor[2] = rinv * (del[0] * fs[1] - del[1] * fs[0]);
}

} // namespace gran
