// The granular contact law of LAMMPS's gran/* pair styles (Silbert et al. 2001):
//
//   F = f * [ (kn delta n - meff gamma_n v_n) - (kt s + meff gamma_t v_t) ]
//
// with f = 1 (Hooke), sqrt(delta Ri Rj / (Ri + Rj)) (hertz/history) or
// sqrt(delta / (Ri + Rj)) (the original hertzian). The arithmetic follows LAMMPS's
// PairGranHookeHistory::compute() operation by operation, since parity to
// round-off depends on it. A wall is the body j of infinite mass and radius, as in
// LAMMPS's FixWallGran: Rj = 0 in the sums, f = sqrt(delta Ri) or sqrt(delta / 2Ri).
#pragma once

#include <cmath>

#include "gran.h"

namespace gran {

// Parameters resolved once per force evaluation.
struct KernelParams {
    double kn, kt, gamma_n, gamma_t, xmu, dt;
    bool limit_damping;
    bool shear_update; // false in the setup evaluation, as LAMMPS's setupflag
};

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
    KernelParams kernel_params(double dt, bool shear_update) const {
        return {kn, kt(), gamma_n, gamma_t(), xmu, dt, limit_damping, shear_update};
    }
};


// meff of two particles of masses mi and mj, or the free one's mass when the other is
// frozen.
inline double effective_mass(double mi, double mj, bool frozen_i, bool frozen_j) {
    return frozen_j ? mi : frozen_i ? mj : mi * mj / (mi + mj);
}

// What a contact's second body is: another particle, or a wall (radj = 0, vj the
// wall's surface velocity, wj = 0).
enum class Body { particle, wall };

template <gran_model M, Body B>
inline double hertz_factor(double delta, double radi, double radj, double radsum) {
    if constexpr (M == GRAN_HERTZ_HISTORY) {
        if constexpr (B == Body::wall) return std::sqrt(delta * radi);
        else return std::sqrt(delta * radi * radj / radsum);
    } else if constexpr (M == GRAN_HERTZIAN) {
        if constexpr (B == Body::wall) return std::sqrt(delta / (2.0 * radi));
        else return std::sqrt(delta / radsum);
    } else {
        return 1.0;
    }
}

// A contact's force split into its parts, for the contact records and the energy
// budget. Each vector is a force on i; tor_* are the matching torque terms.
struct ContactParts {
    double normal_elastic[3], normal_damping[3];
    double tangential_elastic[3], tangential_damping[3];
    double tor_elastic[3], tor_damping[3];
    double factor;       // f: 1 or the Hertz factor
    double slide_power;  // -Ft . v_t at a sliding contact (the Coulomb friction's rate), else 0
    bool sliding;        // |Ft| was capped at xmu |Fn|
};

// (del x f) / r, the torque term of a tangential force f.
inline void cross_over_r(double rinv, const double del[3], const double f[3], double out[3]) {
    out[0] = rinv * (del[1] * f[2] - del[2] * f[1]);
    out[1] = rinv * (del[2] * f[0] - del[0] * f[2]);
    out[2] = rinv * (del[0] * f[1] - del[1] * f[0]);
}

// One touching pair. del = xi - xj, rsq = |del|^2 < (radi + radj)^2. shear is the
// pair's history (3 values, ignored for GRAN_HOOKE). On return fij is the force on i
// (j gets -fij) and tor is the torque term: torque_i -= radi*tor, torque_j -= radj*tor.
// With parts, the force is also split there (at some extra cost); fij is the same.
// Update says whether the history is updated: as p.shear_update says, or fixed at
// compile time (a loop over vector lanes must not branch on it).
enum class Update { from_params, always, never };
template <gran_model M, Body B = Body::particle, bool Split = false, Update U = Update::from_params>
[[gnu::always_inline]] inline void contact_force(const KernelParams &p, const double del[3], double rsq,
                          double radi, double radj, const double *vi, const double *vj,
                          const double *wi, const double *wj, double meff,
                          double *shear, double fij[3], double tor[3], ContactParts *parts = nullptr) {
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
    const double poly = hertz_factor<M, B>(radsum - r, radi, radj, radsum);
    if constexpr (M != GRAN_HOOKE && M != GRAN_HOOKE_HISTORY) ccel *= poly;
    if (p.limit_damping) ccel = ccel < 0.0 ? 0.0 : ccel;
    if constexpr (Split) {
        // with limit_damping, the damping part cancels what the spring part exceeds
        const double elastic = p.kn * (radsum - r) * rinv * poly;
        for (int k = 0; k < 3; ++k) {
            parts->normal_elastic[k] = del[k] * elastic;
            parts->normal_damping[k] = del[k] * (ccel - elastic);
        }
        parts->factor = poly;
        parts->slide_power = 0.0;
        parts->sliding = false;
    }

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
        if constexpr (Split) parts->sliding = fn < fsmag;
    } else {
        // Selects rather than branches, so that batches of contacts can be evaluated in
        // vector lanes (see lanes.hpp).
        const bool update = U == Update::from_params ? p.shear_update : U == Update::always;
        if (update)
            for (int k = 0; k < 3; ++k) shear[k] += vtr[k] * p.dt;
        // LAMMPS tests sqrt(|s|^2) != 0, which holds exactly when |s|^2 != 0
        const double shrmag_sq = shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2];

        // keep the history in the current tangent plane
        const double rsht = (shear[0] * del[0] + shear[1] * del[1] + shear[2] * del[2]) * rsqinv;
        if (update)
            for (int k = 0; k < 3; ++k) shear[k] -= rsht * del[k];

        // tangential force: spring on the history plus dashpot
        for (int k = 0; k < 3; ++k) {
            const double elastic_viscous = p.kt * shear[k] + meff * p.gamma_t * vtr[k];
            if constexpr (M == GRAN_HOOKE_HISTORY) fs[k] = -elastic_viscous;
            else fs[k] = -poly * elastic_viscous;
        }

        // Coulomb: rescale history and force so that |Ft| = xmu |Fn|, where history
        // exists; with no history to rescale, there is no tangential force. The safe
        // denominators keep trapping floating-point environments quiet.
        const double fsmag = std::sqrt(fs[0] * fs[0] + fs[1] * fs[1] + fs[2] * fs[2]);
        const bool sliding = fsmag > fn, rescaled = sliding && shrmag_sq != 0.0;
        if constexpr (Split) parts->sliding = sliding;
        const double ratio = fn / (rescaled ? fsmag : 1.0);
        const double kt = p.kt != 0.0 ? p.kt : 1.0;
        for (int k = 0; k < 3; ++k) {
            const double viscous = meff * p.gamma_t * vtr[k] / kt;
            const double capped = ratio * (shear[k] + viscous) - viscous;
            shear[k] = rescaled && p.kt != 0.0 ? capped : shear[k];
            fs[k] = rescaled ? fs[k] * ratio : sliding ? 0.0 : fs[k];
        }
    }

    for (int k = 0; k < 3; ++k) fij[k] = del[k] * ccel + fs[k];
    cross_over_r(rinv, del, fs, tor);
    if constexpr (Split) {
        if (parts->sliding) parts->slide_power = -(fs[0] * vtr[0] + fs[1] * vtr[1] + fs[2] * vtr[2]);
        // the spring holds -f kt s; the rest of Ft is the dashpot (all of it for gran/hooke)
        for (int k = 0; k < 3; ++k) {
            parts->tangential_elastic[k] = M == GRAN_HOOKE ? 0.0 : -poly * p.kt * shear[k];
            parts->tangential_damping[k] = fs[k] - parts->tangential_elastic[k];
        }
        cross_over_r(rinv, del, parts->tangential_elastic, parts->tor_elastic);
        cross_over_r(rinv, del, parts->tangential_damping, parts->tor_damping);
    }
}

} // namespace gran
