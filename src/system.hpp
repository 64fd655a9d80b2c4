// A System owns particle storage, the contact law, the neighbor list with its
// contact history, and the integrator settings, and advances them in time.
// It checks state (box set, particle in box, ...); the C ABI layer checks the
// arguments themselves.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "box.hpp"
#include "contact.hpp"
#include "integrator.hpp"
#include "neighbor.hpp"
#include "pair_forces.hpp"
#include "particles.hpp"
#include "storage.hpp"
#include "tracking.hpp"
#include "walls.hpp"

namespace gran {

// What a LAMMPS data file gives beyond gran_add_particles: n values each, or null for
// type 0, no LAMMPS id (-1) and image counts from the positions alone.
struct Imported {
    const int32_t *type = nullptr;
    const int64_t *external_id = nullptr;
    const int32_t *image = nullptr; // added to the images that wrapping gives
};

class System {
public:
    void set_box(const double lo[3], const double hi[3], const bool periodic[3]);
    void set_timestep(double dt);
    void set_gravity(const double g[3]);
    void set_skin(double skin);
    void set_pair_style(gran_model model, double kn, double gamma_n, double xmu, int dampflag);
    void set_tangential(double kt, double gamma_t);
    void set_limit_damping(bool on);

    // Arrays as in gran_add_particles; v and omega may be null.
    void add_particles(size_t n, const double *x, const double *v, const double *omega,
                       const double *radius, const double *density, int64_t *ids,
                       const Imported &imported = Imported());
    void set_frozen(size_t index, bool frozen);
    void set_positions(const double *x);
    void set_velocities(const double *v);
    void set_omegas(const double *omega);

    void step(int64_t nsteps);
    // Threads for stepping (1 to kMaxThreads); results do not depend on it.
    void set_threads(size_t threads) { threads_ = threads; }
    size_t threads() const { return threads_; }

    // Walls (see walls.hpp). Arguments are checked by the caller, ids by wall().
    size_t add_wall(const Wall &wall);
    Wall &wall(int id);
    const Wall &wall(int id) const;
    size_t wall_count() const { return walls_.size(); }
    void set_wall_law(int id, gran_model model, double kn, double gamma_n, double xmu, int dampflag);
    void set_wall_tangential(int id, double kt, double gamma_t);
    void set_wall_wiggle(int id, int axis, double amplitude, double period);
    void set_wall_shear(int id, int axis, double velocity);

    // Insertion and removal; indices are storage indices.
    void insert_random(const double lo[3], const double hi[3], size_t n, double rmin, double rmax,
                       double density, const double *v, uint64_t seed, int64_t *ids,
                       size_t *inserted);
    void remove(const std::vector<size_t> &indices);
    void set_types(const int32_t *types);
    // Returns how many particles have the type.
    size_t set_frozen_type(int32_t type, bool frozen);

    // External forces (6 per particle in id order: force, torque) and the callback.
    void set_external(const double *f, const double *torque);
    void clear_external();
    void set_post_force_callback(std::function<int()> callback);
    // The progress callback, told after every `every` steps and after a call's last.
    void set_progress_callback(std::function<int(const gran_progress &)> callback, int64_t every);
    void add_forces(const double *f, const double *torque);
    // Throws GRAN_ERR_STATE from inside the post-force callback.
    void require_mutable() const;
    // After a checkpoint is read into this System: throws GRAN_ERR_FORMAT unless the
    // state is one a System can be in, then prepares what is derived from it.
    void validate_restored();
    // Throws GRAN_ERR_STATE outside it.
    void require_in_callback() const;

    // Contact tracking, history, energy and stress.
    void track_contacts(bool on);
    // Throws GRAN_ERR_STATE unless contacts have been tracked at an evaluation.
    const Tracker &tracked() const;
    // Shear of the pair (i, j) oriented with x_i - x_j (storage indices).
    void contact_history(size_t i, size_t j, double shear[3]) const;
    void set_contact_history(size_t i, size_t j, const double shear[3]);
    void wall_history(size_t i, int wall, double shear[3]) const;
    void set_wall_history(size_t i, int wall, const double shear[3]);
    void energy_budget(gran_energy &e) const;
    void stress(double s[6]) const;
    bool has_history() const { return law_.has_history(); }

    // Throws GRAN_ERR_RANGE unless n more particles fit.
    void require_room(size_t n) const;
    // Throws GRAN_ERR_RANGE for an id that names no particle.
    size_t index_of(int64_t id) const;
    const Particles &particles() const { return p_; }
    const Box &box() const { return box_; }
    // Forget the box, as before gran_set_box (only while there are no particles).
    void clear_box();
    // Position of particle i wrapped into the box, with its image counts.
    void wrapped(size_t i, double x[3], int32_t image[3]) const;
    void energy(double &translational, double &rotational) const;
    int64_t current_step() const { return step_; }
    double current_time() const { return time_; }
    size_t contact_count() const { return contacts_; }
    size_t neighbor_count() const { return neighbors_.size(); }
    const gran_profile &profile() const { return profile_; }
    void reset_profile() { profile_ = gran_profile(); }

    // checkpoint.cpp saves and restores everything, private state included
    template <class Archive> friend void transfer(Archive &, System &);

private:
    void require_ready() const;
    void require_in_box(const double *x, size_t n) const;
    void require_still(const double *values, const char *what) const;
    // Wrap periodic coordinates of xs (3n values) into the box, setting images.
    void wrap_input(double *xs, int32_t *images, size_t n) const;
    // Wrap, rebuild the list; with reorder, first put storage in cell order (the
    // setup evaluation always does, which also prepares the integrator), forces and
    // torques too unless they are spent.
    void rebuild_neighbors(bool reorder, Particles::Forces forces);
    // In a step, once the first kick has used the last evaluation's forces and torques:
    // where they are large, their pages go back to the kernel (they read as zeros), so
    // that a rebuild's temporaries take their place. The evaluation sums them anew.
    Particles::Forces spend_forces();
    // Whether the coming step's drift (its check foresaw next) must be compared with the
    // held positions, to tell whether the list may miss a contact; widens the bounds on
    // how far particles have moved since the last build by that drift.
    bool needs_comparison(const VelocityVerlet::Next &next);
    // Contact forces plus gravity and external forces at time t, from zero; with saved,
    // history changed on the way is recorded there (see pair_forces). Then walls and
    // the callback; returns what the callback returned (0 without one). With
    // fields_in_kick, only the contacts: the final kick adds the fields (see
    // fields_in_kick()).
    int compute_forces(bool shear_update, SavedHistories *saved, double t,
                       bool fields_in_kick);
    // Whether a step may leave gravity and external forces to the final kick, which
    // saves a pass over the particles: when no wall, callback or tracking comes between.
    bool fields_in_kick() const { return walls_.empty() && !callback_ && !tracking_; }
    template <bool Track> void pair_dispatch(const KernelParams &kp, SavedHistories *saved);
    // The setup evaluation with which a gran_step call begins after a change of
    // state, on a fresh list in cell order when rebuild; if it fails, everything it
    // changed is put back. Returns what check_stable() found of the first step.
    VelocityVerlet::Next setup(bool rebuild);
    void apply_pending_history();
    void clear_wall_history(size_t wall);
    // Throws GRAN_ERR_UNSTABLE unless the next step is safe to take; returns what the
    // check found of it.
    VelocityVerlet::Next check_stable();
    // Throws GRAN_ERR_UNSTABLE for particle i (none when i == size()), naming a
    // non-finite value first if there is one.
    void report_unstable(size_t i) const;
    // Throws GRAN_ERR_UNSTABLE if any velocity or angular velocity is non-finite.
    void report_nonfinite() const;

    // Storage is put back in cell order this often (LAMMPS sorts atoms as often).
    static constexpr int64_t kReorderEvery = 1000;

    Particles p_;
    Box box_;
    ContactLaw law_;
    NeighborList neighbors_;
    VelocityVerlet verlet_;
    // A bound on how far any particle has moved since the last build (infinite while
    // unknown). It holds across gran_step calls: between them, positions change only by
    // calls that require a setup, whose build resets it.
    double drift_bound_ = HUGE_VAL;
    // A box that holds every particle's displacement since the last build (unbounded
    // while unknown), which holds across calls too. Each step's drift widens it by the
    // box its check foresaw; a comparison with the held positions sets it to the exact
    // one. While its diagonal stays under a skin, no comparison is needed.
    Displacements moved_bound_ = Displacements::unknown();
    // The largest magnitude of a coordinate at the last build (infinite while unknown),
    // which bounds how much rounding adds to a drift.
    double position_bound_ = HUGE_VAL;
    size_t threads_ = 1;
    gran_profile profile_ = gran_profile();
    PairScratch pair_scratch_;
    double dt_ = 0.0;
    double skin_ = 0.1;
    double gravity_[3] = {0, 0, 0};
    int64_t step_ = 0;
    double time_ = 0.0;
    size_t contacts_ = 0, wall_contacts_ = 0;
    std::vector<Wall> walls_;
    bool tracking_ = false;
    Tracker tracker_;
    EnergyLedger ledger_;
    std::function<int()> callback_;
    std::function<int(const gran_progress &)> progress_;
    int64_t progress_every_ = 1;
    // Tell the progress callback, if it is due; returns what it returned.
    int report_progress(int64_t call_step, int64_t call_steps, bool last);
    double progress_clock_ = 0.0; // wall-clock seconds at the last report
    int64_t progress_step_ = 0;   // step at the last report
    // Which callback is running, if any: it decides which calls are refused.
    enum class Callback { none, post_force, progress };
    Callback inside_ = Callback::none;
    template <class F> int inside(Callback which, F &&call) {
        struct Restore {
            Callback &flag;
            ~Restore() { flag = Callback::none; }
        } restore{inside_};
        inside_ = which;
        return call();
    }
    // Pair histories set by the caller, for the next setup: ids lo < hi, shear
    // oriented with x_lo - x_hi.
    struct PendingHistory {
        int64_t lo, hi;
        double shear[3];
    };
    std::vector<PendingHistory> pending_history_;
    // Set by every change of state: the next step starts with a setup evaluation.
    bool needs_setup_ = true;
    // Held external forces changed since the last evaluation, and nothing else did: the
    // next gran_step call starts with a setup evaluation on the list as it is (a coupled
    // code changes them every step, and a fresh, reordered list cost twenty steps of the chute).
    bool fields_changed_ = false;
    // What a setup keeps to put back should its step be refused (see setup()).
    struct SetupCopies {
        BulkVector<double> force, torque, wall_shear;
        SavedHistories history;
    } setup_copies_;
};

} // namespace gran
