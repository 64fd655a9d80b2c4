// Contact tracking (gran_track_contacts): each force evaluation's contacts, the
// per-particle parts of the force that the energy budget needs, and the budget
// itself. The budget's accounting is exact at each step: see docs/energy.md.
#pragma once

#include <cstddef>
#include <vector>

#include "box.hpp"
#include "contact.hpp"
#include "gran.h"
#include "particles.hpp"

namespace gran {

class VelocityVerlet;

// Per-particle sums of the force parts whose work the budget books, 3 per particle.
struct Channels {
    std::vector<double> f_damp_n;          // normal damping
    std::vector<double> f_damp_t, t_damp_t; // tangential damping where contacts stick
    // the springs, and the tangential dashpot where the contact slides: the forces whose
    // work the budget compares with the stored energy and the friction
    std::vector<double> f_spring, t_spring;
    std::vector<double> f_ext, t_ext;      // external and callback forces
    void reset(size_t n);
};

// Sums over one force evaluation's contacts.
struct EvaluationSums {
    double elastic_normal = 0, elastic_tangential = 0;
    double slide_power = 0; // Coulomb friction's rate at sliding contacts, -sum Ft . v_t
    double released = 0;    // energy of Hooke springs erased as their contacts opened
    // power of the contact forces (all, and by part) against the walls' velocities
    double wall_power = 0, wall_power_damp_n = 0, wall_power_damp_t = 0, wall_power_spring = 0;
    double virial[6] = {}; // particle pairs: sum of r_a F_b (xx yy zz xy xz yz)
};

// The constants of the law a contact follows, for its stored energy.
struct LawConstants {
    gran_model model;
    double kn, kt;
};

class Tracker {
public:
    // Start an evaluation for n particles.
    void begin(size_t n);
    // A particle pair (storage indices i, j) or particle-wall contact (i, wall index
    // w, surface velocity vwall). del = xi - xj (or from the wall), r = |del|.
    void add_pair(const Particles &p, size_t i, size_t j, const double del[3], double r,
                  const double fij[3], const double tor[3], const double *shear,
                  const ContactParts &parts, const LawConstants &law);
    void add_wall(const Particles &p, size_t i, size_t w, const double del[3], double r,
                  const double fij[3], const double tor[3], const double *shear,
                  const ContactParts &parts, const LawConstants &law, const double vwall[3]);

    // A Hooke spring (f = 1) erased because its contact opened: its energy was let go
    // by sliding as the normal force vanished.
    void opened(const double *shear, const LawConstants &law) {
        if (law.model == GRAN_HOOKE_HISTORY)
            sums_.released += 0.5 * law.kt * (shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2]);
    }

    const std::vector<gran_contact> &records() const { return records_; }
    const Channels &channels() const { return channels_; }
    Channels &channels() { return channels_; }
    const EvaluationSums &sums() const { return sums_; }
    bool evaluated() const { return evaluated_; }
    void reset() { evaluated_ = false; }
    // Undo a refused evaluation: everything goes back to what was.
    void swap(Tracker &other) noexcept;

    // checkpoint.cpp saves and restores everything, private state included
    template <class Archive> friend void transfer(Archive &, Tracker &);

private:
    gran_contact &record(const Particles &p, size_t i, int64_t j, int32_t kind, const double del[3],
                         double r, double radsum, const double fij[3], const double *shear,
                         const ContactParts &parts, const LawConstants &law);

    std::vector<gran_contact> records_;
    Channels channels_;
    EvaluationSums sums_;
    bool evaluated_ = false;
};

// Copy records out ordered by (kind, i, j), each pair oriented so that i < j.
void sorted_contacts(const std::vector<gran_contact> &records, gran_contact *out);

// The cumulative budget. Each half kick books the work of every force part on the
// particles, as (dt/4) F . (v_before + v_after): the kinetic energy changes by
// exactly their sum.
class EnergyLedger {
public:
    void start() { *this = EnergyLedger(); }
    // After an evaluation (setup says whether it began a gran_step call, dt is the
    // step's otherwise): book its friction and the springs it let go, and at a setup,
    // the energy the caller changed since the last step.
    void evaluated(const Particles &p, const Box &box, const double g[3], const Tracker &t,
                   bool setup, double dt);
    // Book the half kick about to be applied with the current forces.
    void half_kick(const Particles &p, const VelocityVerlet &verlet, const Tracker &t, const double g[3],
                   double dt);
    // A step cut short after its first half kick and drift (it ran out of memory):
    // book what they left unbalanced.
    void cut_short(const Particles &p, const double g[3], double dt);
    // Remember the mechanical energy at the end of a gran_step call, with the springs'
    // energy of the last complete evaluation (a step that failed mid-way has none of its own).
    void stepped(const Particles &p, const Box &box, const double g[3]);
    void report(const Particles &p, const Box &box, const double g[3], const Tracker &t,
                gran_energy &e) const;

    // checkpoint.cpp saves and restores everything, private state included
    template <class Archive> friend void transfer(Archive &, EnergyLedger &);

private:
    static double kinetic(const Particles &p, double &rotational);
    // -sum m g . x over unwrapped positions
    static double potential(const Particles &p, const Box &box, const double g[3]);
    static double mechanical(const Particles &p, const Box &box, const double g[3], double elastic);

    bool started_ = false;
    double initial_ = 0, injected_ = 0, potential_start_ = 0, mechanical_end_ = 0;
    double damp_n_ = 0, damp_t_ = 0, slide_ = 0, numerical_ = 0, walls_ = 0, external_ = 0;
    double elastic_last_ = 0; // stored in the contacts at the last evaluation
    bool stepped_ = false; // mechanical_end_ is valid
    double kick_gravity_ = 0; // gravity's work in the last half kick (for cut_short only)
};

} // namespace gran
