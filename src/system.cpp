#include "system.hpp"

#include <algorithm>
#include <cmath>
#include <new>
#include <string>
#include <vector>

#include "error.hpp"
#include "integrator.hpp"
#include "pair_forces.hpp"

namespace gran {

void System::set_box(const double lo[3], const double hi[3], const bool periodic[3]) {
    if (p_.size() > 0)
        fail(GRAN_ERR_STATE, "the box cannot be changed once particles have been added; "
                             "set it before gran_add_particles");
    for (int a = 0; a < 3; ++a) {
        box_.lo[a] = lo[a];
        box_.hi[a] = hi[a];
        box_.periodic[a] = periodic[a];
    }
    box_.defined = true;
    needs_setup_ = true;
}

void System::set_timestep(double dt) {
    dt_ = dt;
    needs_setup_ = true;
}

void System::set_gravity(const double g[3]) {
    std::copy(g, g + 3, gravity_);
    needs_setup_ = true;
}

void System::set_skin(double skin) {
    skin_ = skin;
    needs_setup_ = true;
}

void System::set_pair_style(gran_model model, double kn, double gamma_n, double xmu,
                            int dampflag) {
    law_.model = model;
    law_.kn = kn;
    law_.gamma_n = gamma_n;
    law_.xmu = xmu;
    law_.dampflag = dampflag;
    law_.defined = true;
    needs_setup_ = true;
}

void System::set_tangential(double kt, double gamma_t) {
    law_.tangential_override = true;
    law_.kt_override = kt;
    law_.gamma_t_override = gamma_t;
    needs_setup_ = true;
}

void System::set_limit_damping(bool on) {
    law_.limit_damping = on;
    needs_setup_ = true;
}

void System::require_in_box(const double *x, size_t n) const {
    if (!box_.defined)
        fail(GRAN_ERR_STATE, "the box is not set; call gran_set_box before adding particles");
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) {
            const double xa = x[3 * i + a];
            if (!box_.periodic[a] && (xa < box_.lo[a] || xa > box_.hi[a]))
                fail(GRAN_ERR_INVALID,
                     "x[" + std::to_string(3 * i + a) + "] = " + num(xa) + " (particle " +
                         std::to_string(i) + " of this call) lies outside the non-periodic box along " +
                         axis_name(a) + ", [" + num(box_.lo[a]) + ", " + num(box_.hi[a]) +
                         "]; enlarge the box or move the particle");
        }
}

void System::wrap_input(double *xs, int32_t *images, size_t n) const {
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a)
            if (!box_.wrap_far(a, xs[3 * i + a], images[3 * i + a]))
                fail(GRAN_ERR_INVALID, "x[" + std::to_string(3 * i + a) + "] = " +
                                           num(xs[3 * i + a]) +
                                           " is too many box lengths away from the box");
}

void System::add_particles(size_t n, const double *x, const double *v, const double *omega,
                           const double *radius, const double *density, int64_t *ids) {
    require_room(n);
    require_in_box(x, n);
    const size_t old_n = p_.size();
    std::vector<double> masses(n);
    for (size_t k = 0; k < n; ++k) {
        const double r = radius[k];
        // the operation order of LAMMPS's read_data, for bitwise-equal masses
        masses[k] = density[k] * (4.0 * M_PI / 3.0 * r * r * r);
        const double inertia = 0.4 * masses[k] * r * r;
        if (!(masses[k] > 0.0) || !std::isfinite(masses[k]) || !(inertia > 0.0) ||
            !std::isfinite(inertia))
            fail(GRAN_ERR_INVALID, "radius[" + std::to_string(k) + "] = " + num(r) +
                                       " with density[" + std::to_string(k) + "] = " +
                                       num(density[k]) + " gives mass " + num(masses[k]) +
                                       " and moment of inertia " + num(inertia) +
                                       ", beyond the range of doubles; rescale the units");
    }
    std::vector<double> xs(x, x + 3 * n);
    std::vector<int32_t> images(3 * n, 0);
    wrap_input(xs.data(), images.data(), n);
    try {
        p_.resize(old_n + n);
    } catch (...) {
        p_.resize(old_n); // shrinking never allocates: back to the old state
        throw;
    }
    const int64_t first_id = static_cast<int64_t>(old_n); // ids are dense
    for (size_t k = 0; k < n; ++k) {
        const size_t i = old_n + k;
        for (int a = 0; a < 3; ++a) {
            p_.x[3 * i + a] = xs[3 * k + a];
            p_.image[3 * i + a] = images[3 * k + a];
            p_.v[3 * i + a] = v ? v[3 * k + a] : 0.0;
            p_.omega[3 * i + a] = omega ? omega[3 * k + a] : 0.0;
        }
        p_.radius[i] = radius[k];
        p_.mass[i] = masses[k];
        p_.id[i] = first_id + static_cast<int64_t>(k);
        p_.slot[static_cast<size_t>(p_.id[i])] = static_cast<uint32_t>(i);
        if (ids) ids[k] = p_.id[i];
    }
    needs_setup_ = true;
}

void System::require_room(size_t n) const {
    if (n > NeighborList::kMaxParticles - p_.size())
        fail(GRAN_ERR_RANGE, "adding " + std::to_string(n) + " particles to " +
                                 std::to_string(p_.size()) + " would exceed the limit of " +
                                 std::to_string(NeighborList::kMaxParticles));
}

size_t System::index_of(int64_t id) const {
    if (id < 0 || static_cast<uint64_t>(id) >= p_.slot.size())
        fail(GRAN_ERR_RANGE, "no particle has id " + std::to_string(id) +
                                 (p_.slot.empty() ? std::string(" (there are no particles)")
                                                  : " (ids are 0 to " +
                                                        std::to_string(p_.slot.size() - 1) + ")"));
    return p_.slot[static_cast<size_t>(id)];
}

void System::set_frozen(size_t i, bool frozen) {
    p_.frozen[i] = frozen;
    if (frozen)
        for (int k = 0; k < 3; ++k)
            p_.v[3 * i + k] = p_.omega[3 * i + k] = p_.force[3 * i + k] = p_.torque[3 * i + k] = 0.0;
    needs_setup_ = true;
}

void System::set_positions(const double *x) {
    const size_t n = p_.size();
    require_in_box(x, n);
    std::vector<double> xs(x, x + 3 * n);
    std::vector<int32_t> images(3 * n, 0);
    wrap_input(xs.data(), images.data(), n);
    p_.scatter(p_.x, 3, xs.data());
    p_.scatter(p_.image, 3, images.data());
    needs_setup_ = true;
}

void System::require_still(const double *values, const char *what) const {
    for (size_t id = 0; id < p_.size(); ++id)
        for (int k = 0; k < 3; ++k)
            if (p_.frozen[p_.slot[id]] && values[3 * id + k] != 0.0)
                fail(GRAN_ERR_INVALID, std::string(what) + "[" + std::to_string(3 * id + k) +
                                           "] = " + num(values[3 * id + k]) + " but particle " +
                                           std::to_string(id) +
                                           " is frozen; give frozen particles 0");
}

void System::set_velocities(const double *v) {
    require_still(v, "v");
    p_.scatter(p_.v, 3, v);
    needs_setup_ = true;
}

void System::set_omegas(const double *omega) {
    require_still(omega, "omega");
    p_.scatter(p_.omega, 3, omega);
    needs_setup_ = true;
}

void System::require_ready() const {
    std::string missing;
    if (!box_.defined) missing += " gran_set_box";
    if (!(dt_ > 0.0)) missing += " gran_set_timestep";
    if (!law_.defined) missing += " gran_set_pair_style";
    if (!missing.empty())
        fail(GRAN_ERR_STATE, "cannot step before the system is configured; call" + missing);
}

void System::rebuild_neighbors(bool reorder) {
    NeighborList::check_box(p_, box_, skin_);
    const size_t n = p_.size();
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) box_.wrap(a, p_.x[3 * i + a], p_.image[3 * i + a]);
    if (reorder) {
        // particles in cell order, for locality in the search and the force loop;
        // history is keyed by ids meanwhile, so it survives the reordering
        const std::vector<uint32_t> order = NeighborList::cell_order(p_, box_);
        neighbors_.release(p_);
        p_.permute(order);
        verlet_.prepare(p_, dt_); // per-particle factors follow the new order
    }
    neighbors_.build(p_, box_, skin_, law_.has_history());
}

void System::compute_forces(bool shear_update, std::vector<SavedHistory> *saved) {
    std::fill(p_.force.begin(), p_.force.end(), 0.0);
    std::fill(p_.torque.begin(), p_.torque.end(), 0.0);
    const KernelParams kp{law_.kn,      law_.kt(),          law_.gamma_n, law_.gamma_t(),
                          law_.xmu,     dt_,                law_.limit_damping, shear_update};
    switch (law_.model) {
    case GRAN_HOOKE: contacts_ = pair_forces<GRAN_HOOKE>(p_, neighbors_, kp, saved); break;
    case GRAN_HOOKE_HISTORY:
        contacts_ = pair_forces<GRAN_HOOKE_HISTORY>(p_, neighbors_, kp, saved);
        break;
    case GRAN_HERTZ_HISTORY:
        contacts_ = pair_forces<GRAN_HERTZ_HISTORY>(p_, neighbors_, kp, saved);
        break;
    case GRAN_HERTZIAN: contacts_ = pair_forces<GRAN_HERTZIAN>(p_, neighbors_, kp, saved); break;
    }
    // gravity after contacts (fix gravity); frozen particles report nothing (fix freeze)
    const size_t n = p_.size();
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double total = p_.force[3 * i + k] + p_.mass[i] * gravity_[k];
            p_.force[3 * i + k] = p_.frozen[i] ? 0.0 : total;
            p_.torque[3 * i + k] = p_.frozen[i] ? 0.0 : p_.torque[3 * i + k];
        }
}

void System::check_stable() const { report_unstable(verlet_.first_unstable(p_, 0.5 * skin_)); }

void System::report_nonfinite() const {
    for (size_t k = 0; k < 3 * p_.size(); ++k)
        if (!std::isfinite(p_.v[k]) || !std::isfinite(p_.omega[k]))
            fail(GRAN_ERR_UNSTABLE, "particle " + std::to_string(p_.id[k / 3]) +
                                        " reached a non-finite velocity in step " +
                                        std::to_string(step_) + "; use a smaller timestep");
}

void System::report_unstable(size_t i) const {
    if (i == p_.size()) return;
    report_nonfinite(); // a value already non-finite is named first
    fail(GRAN_ERR_UNSTABLE,
         "particle " + std::to_string(p_.id[i]) + " would move more than skin/2 = " +
             num(0.5 * skin_) + " or reach a non-finite velocity in step " +
             std::to_string(step_ + 1) + " (the system is left at step " +
             std::to_string(step_) + "); use a smaller timestep or a larger skin");
}

void System::step(int64_t nsteps) {
    require_ready();
    if (nsteps == 0) return;
    if (needs_setup_) {
        // As LAMMPS's setup: a fresh list, and forces without advancing shear history.
        // If the first step is then refused, forces and history are put back, so that
        // the failed call leaves the particles and their contacts as they were.
        rebuild_neighbors(true);
        std::vector<double> force(p_.force), torque(p_.torque);
        const size_t contacts = contacts_;
        std::vector<SavedHistory> saved;
        try {
            compute_forces(false, &saved);
            check_stable();
        } catch (...) {
            p_.force.swap(force);
            p_.torque.swap(torque);
            contacts_ = contacts;
            neighbors_.restore(saved);
            throw;
        }
        needs_setup_ = false;
    } else {
        check_stable();
    }
    for (int64_t s = 0; s < nsteps; ++s) {
        verlet_.initial(p_);
        // Reordering on a fixed schedule, not at rebuilds, keeps the order of summation
        // independent of the skin (results are bitwise the same on open axes; on
        // periodic ones, wrapping only at rebuilds still rounds differently).
        const bool reorder = (step_ + 1) % kReorderEvery == 0;
        if (reorder || neighbors_.needs_rebuild(p_, skin_)) {
            try {
                rebuild_neighbors(reorder);
            } catch (const std::bad_alloc &) {
                // mid-step: the next call starts again from a setup evaluation
                needs_setup_ = true;
                fail(GRAN_ERR_NOMEM, "out of memory rebuilding the neighbor list in step " +
                                         std::to_string(step_ + 1) +
                                         "; the system was left after that step's drift and "
                                         "restarts with a setup evaluation");
            } catch (...) {
                needs_setup_ = true;
                throw;
            }
        }
        compute_forces(true, nullptr);
        // the second half kick checks the next step's first one as it goes
        const size_t unstable = verlet_.final(p_, 0.5 * skin_);
        ++step_;
        time_ += dt_;
        // after the call's last step, only a non-finite value is this call's to
        // report; a step that would be too long is refused by the next call
        if (unstable != p_.size()) s + 1 < nsteps ? report_unstable(unstable) : report_nonfinite();
    }
}

void System::wrapped(size_t i, double x[3], int32_t image[3]) const {
    for (int a = 0; a < 3; ++a) {
        x[a] = p_.x[3 * i + a];
        image[a] = p_.image[3 * i + a];
        box_.wrap(a, x[a], image[a]);
    }
}

void System::energy(double &translational, double &rotational) const {
    translational = rotational = 0.0;
    for (size_t i = 0; i < p_.size(); ++i) {
        double vv = 0.0, ww = 0.0;
        for (int k = 0; k < 3; ++k) {
            vv += p_.v[3 * i + k] * p_.v[3 * i + k];
            ww += p_.omega[3 * i + k] * p_.omega[3 * i + k];
        }
        translational += 0.5 * p_.mass[i] * vv;
        rotational += 0.5 * 0.4 * p_.mass[i] * p_.radius[i] * p_.radius[i] * ww;
    }
}

} // namespace gran
