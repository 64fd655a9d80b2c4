#include "system.hpp"

#include <algorithm>
#include <array>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <new>
#include <string>
#include <vector>

#include "error.hpp"
#include "integrator.hpp"
#include "pair_forces.hpp"

namespace gran {

namespace {

double seconds_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

} // namespace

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
    // walls that follow the pair style start afresh when history comes or goes
    const bool had_history = law_.has_history();
    law_.model = model;
    if (had_history != law_.has_history())
        for (size_t w = 0; w < walls_.size(); ++w)
            if (!walls_[w].own_law) clear_wall_history(w);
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

void System::clear_box() {
    if (p_.size() > 0) fail(GRAN_ERR_STATE, "the box cannot be cleared once particles have been added");
    box_ = Box();
    needs_setup_ = true;
}

void System::add_particles(size_t n, const double *x, const double *v, const double *omega,
                           const double *radius, const double *density, int64_t *ids,
                           const Imported &imported) {
    require_room(n);
    require_in_box(x, n);
    const size_t old_n = p_.size();
    std::vector<double> masses(n);
    for (size_t k = 0; k < n; ++k) {
        const double r = radius[k];
        if (!sphere_mass(r, density[k], masses[k]))
            fail(GRAN_ERR_INVALID, "radius[" + std::to_string(k) + "] = " + num(r) +
                                       " with density[" + std::to_string(k) + "] = " +
                                       num(density[k]) + " gives mass " + num(masses[k]) +
                                       " and moment of inertia " + num(0.4 * masses[k] * r * r) +
                                       ", beyond the range of doubles; rescale the units");
    }
    std::vector<double> xs(x, x + 3 * n);
    std::vector<int32_t> images(3 * n, 0);
    wrap_input(xs.data(), images.data(), n);
    if (imported.image)
        for (size_t k = 0; k < 3 * n; ++k) {
            const int64_t sum = int64_t(images[k]) + imported.image[k];
            if (sum < INT32_MIN || sum > INT32_MAX)
                fail(GRAN_ERR_INVALID, "image count " + std::to_string(sum) + " of particle " +
                                           std::to_string(k / 3) + " of this call does not fit in 32 bits");
            images[k] = static_cast<int32_t>(sum);
        }
    const bool first_lammps_ids = imported.external_id && p_.external_id.empty();
    const bool first_types = imported.type && p_.type.empty();
    try {
        p_.resize(old_n + n);
        if (first_lammps_ids) p_.external_id.assign(old_n + n, -1);
        if (first_types) p_.type.assign(old_n + n, 0);
        Particles::make_room(p_.slot, p_.slot.size() + n);
    } catch (...) {
        p_.resize(old_n); // shrinking never allocates: back to the old state
        if (first_lammps_ids) std::vector<int64_t>().swap(p_.external_id);
        if (first_types) std::vector<int32_t>().swap(p_.type);
        throw;
    }
    const int64_t first_id = p_.next_id();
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
        if (imported.type) p_.type[i] = imported.type[k];
        if (imported.external_id) p_.external_id[i] = imported.external_id[k];
        p_.id[i] = first_id + static_cast<int64_t>(k);
        p_.slot.push_back(static_cast<uint32_t>(i));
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
    if (!p_.live(id)) {
        std::string why = " (there are no particles)";
        if (id >= 0 && id < p_.next_id()) why = " (it was removed)";
        else if (p_.size() > 0) why = " (ids given so far are 0 to " + std::to_string(p_.next_id() - 1) + ")";
        fail(GRAN_ERR_RANGE, "no particle has id " + std::to_string(id) + why);
    }
    return p_.slot[static_cast<size_t>(id)];
}

void System::set_frozen(size_t i, bool frozen) {
    p_.frozen[i] = frozen;
    if (frozen) {
        for (int k = 0; k < 3; ++k)
            p_.v[3 * i + k] = p_.omega[3 * i + k] = p_.force[3 * i + k] = p_.torque[3 * i + k] = 0.0;
        // frozen particles do not touch walls: their wall contacts end
        std::fill_n(p_.wall_shear.data() + 3 * p_.walls * i, 3 * p_.walls, 0.0);
    }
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
    p_.in_id_order([&](size_t k, size_t i) {
        for (int d = 0; d < 3; ++d)
            if (p_.frozen[i] && values[3 * k + d] != 0.0)
                fail(GRAN_ERR_INVALID, std::string(what) + "[" + std::to_string(3 * k + d) +
                                           "] = " + num(values[3 * k + d]) + " but particle " +
                                           std::to_string(p_.id[i]) +
                                           " is frozen; give frozen particles 0");
    });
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

Particles::Forces System::spend_forces() {
    // (arrays under a MiB are left as they are, as storage.hpp leaves small blocks)
    if (p_.force.size() * sizeof(double) < kReleasedAtLeast) return Particles::Forces::moved;
    clear_pages(p_.force);
    clear_pages(p_.torque);
    return Particles::Forces::spent;
}

void System::rebuild_neighbors(bool reorder, Particles::Forces forces) {
    const double started = seconds_now();
    struct Booked { // however it ends
        gran_profile &profile;
        double started;
        ~Booked() { profile.neighbor_seconds += seconds_now() - started; }
    } booked{profile_, started};
    ++profile_.neighbor_builds;
    NeighborList::check_box(p_, box_, skin_);
    std::array<double, kMaxThreads> largest{};
    for_pieces(threads_, p_.size(), [&](size_t t, size_t begin, size_t end) {
        double *x = p_.x.data();
        int32_t *image = p_.image.data();
        // (in a local: largest[t] shares a line with the other threads', and while each
        // wrote it per coordinate the loop took longer on 2 threads than on one)
        double piece = 0.0;
        for (size_t i = begin; i < end; ++i)
            for (int a = 0; a < 3; ++a) {
                box_.wrap(a, x[3 * i + a], image[3 * i + a]);
                piece = std::max(piece, std::fabs(x[3 * i + a]));
            }
        largest[t] = std::max(largest[t], piece);
    });
    if (reorder) // particles in cell order, for locality in the search and the force loop
        neighbors_.reorder(p_, NeighborList::cell_order(p_, box_), forces, p_.size());
    neighbors_.build(p_, box_, skin_, law_.has_history(), threads_);
    drift_bound_ = 0.0;
    moved_bound_ = Displacements::none();
    position_bound_ = *std::max_element(largest.begin(), largest.end());
}

bool System::needs_comparison(const VelocityVerlet::Next &next) {
    // The drift bound adds the farthest any particle goes: while it stays well under
    // skin/2, none has gone skin/2 from its held position.
    const double farthest = std::sqrt(next.drift_sq);
    drift_bound_ += farthest;
    // The drift moves a coordinate x by fl(x + d) - x, within half an ulp of x + d from
    // d; x is at most its value at the build plus how far it has moved since.
    double reach = 0.0;
    for (int k = 0; k < 3; ++k) reach = std::max({reach, -moved_bound_.lo[k], moved_bound_.hi[k]});
    const double rounding = (position_bound_ + reach + farthest) * DBL_EPSILON;
    for (int k = 0; k < 3; ++k) {
        moved_bound_.lo[k] += next.drift.lo[k] - rounding;
        moved_bound_.hi[k] += next.drift.hi[k] + rounding;
    }
    // (a margin for the rounding of the comparison's own differences, so that it is
    // skipped only where it would find the list whole)
    return !(drift_bound_ < 0.45 * skin_) && !(moved_bound_.spread_sq() < 0.998 * skin_ * skin_);
}

template <bool Track>
void System::pair_dispatch(const KernelParams &kp, SavedHistories *saved) {
    const LawConstants constants{law_.model, law_.kn, law_.kt()};
    Tracker *t = Track ? &tracker_ : nullptr;
    switch (law_.model) {
    case GRAN_HOOKE:
        contacts_ = pair_forces<GRAN_HOOKE, Track>(p_, neighbors_, kp, saved, pair_scratch_, threads_, t, &constants);
        break;
    case GRAN_HOOKE_HISTORY:
        contacts_ = pair_forces<GRAN_HOOKE_HISTORY, Track>(p_, neighbors_, kp, saved, pair_scratch_, threads_, t, &constants);
        break;
    case GRAN_HERTZ_HISTORY:
        contacts_ = pair_forces<GRAN_HERTZ_HISTORY, Track>(p_, neighbors_, kp, saved, pair_scratch_, threads_, t, &constants);
        break;
    case GRAN_HERTZIAN:
        contacts_ = pair_forces<GRAN_HERTZIAN, Track>(p_, neighbors_, kp, saved, pair_scratch_, threads_, t, &constants);
        break;
    }
}

int System::compute_forces(bool shear_update, SavedHistories *saved, double t,
                           bool fields_in_kick) {
    const size_t n = p_.size();
    if (tracking_) tracker_.begin(n);
    const KernelParams kp = law_.kernel_params(dt_, shear_update);
    const double started = seconds_now();
    tracking_ ? pair_dispatch<true>(kp, saved) : pair_dispatch<false>(kp, saved);
    profile_.pair_seconds += seconds_now() - started;
    if (fields_in_kick) return 0;
    const FieldForces fields(p_, gravity_);
    for_pieces(threads_, n, [&](size_t, size_t begin, size_t end) {
        double *f = p_.force.data(), *tq = p_.torque.data();
        for (size_t i = begin; i < end; ++i) fields.apply(i, &f[3 * i], &tq[3 * i]);
    });
    const double *ext = fields.external;
    if (ext && tracking_)
        for (size_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k) {
                tracker_.channels().f_ext[3 * i + k] = ext[6 * i + k];
                tracker_.channels().t_ext[3 * i + k] = ext[6 * i + 3 + k];
            }
    // walls last, as a script that defines fix wall/gran after fix gravity; they skip
    // frozen particles
    wall_contacts_ = 0;
    for (size_t w = 0; w < walls_.size(); ++w)
        wall_contacts_ += wall_forces(walls_[w], w, p_, law_, dt_, shear_update, t,
                                      tracking_ ? &tracker_ : nullptr);
    return callback_ ? inside(Callback::post_force, callback_) : 0;
}

void System::require_in_callback() const {
    if (inside_ != Callback::post_force)
        fail(GRAN_ERR_STATE, "gran_add_forces may only be called from the post-force callback; "
                             "use gran_set_external to hold forces between steps");
}

void System::add_forces(const double *f, const double *torque) {
    require_in_callback();
    p_.in_id_order([&](size_t k, size_t i) {
        if (p_.frozen[i]) return; // frozen particles report nothing
        for (int d = 0; d < 3; ++d) {
            if (f) p_.force[3 * i + d] += f[3 * k + d];
            if (torque) p_.torque[3 * i + d] += torque[3 * k + d];
            if (tracking_) {
                if (f) tracker_.channels().f_ext[3 * i + d] += f[3 * k + d];
                if (torque) tracker_.channels().t_ext[3 * i + d] += torque[3 * k + d];
            }
        }
    });
}

VelocityVerlet::Next System::check_stable() {
    const VelocityVerlet::Next next = verlet_.next_step(p_, 0.5 * skin_, threads_);
    report_unstable(next.unstable);
    return next;
}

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

VelocityVerlet::Next System::setup(bool rebuild) {
    // As LAMMPS's setup: a fresh list (with rebuild), and forces without advancing shear
    // history.
    // If the first step is then refused, forces, history and records are put back,
    // so that the failed call leaves the particles and their contacts as they were.
    verlet_.prepare(dt_);
    if (rebuild) rebuild_neighbors(true, Particles::Forces::moved);
    // (all +0.0, as before a system's first step, need no copy)
    const auto copy_unless_zero = [](const std::vector<double> &v, auto &copy) {
        const bool zero = std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0 && !std::signbit(x); });
        if (zero) copy.clear();
        else copy.assign(v.begin(), v.end());
    };
    const auto put_back = [](std::vector<double> &v, const auto &copy) {
        if (copy.empty()) std::fill(v.begin(), v.end(), 0.0);
        else std::copy(copy.begin(), copy.end(), v.begin());
    };
    // The copies stay allocated while external forces are held: a coupled code changes
    // them, and so sets up, every step, and fresh arrays fault in page by page (in this
    // VM the copies took longer than the evaluation). Otherwise they are freed, and their
    // pages go back to the kernel (see storage.hpp).
    struct FreedUnlessHeld {
        System &s;
        ~FreedUnlessHeld() {
            if (s.p_.external.empty()) s.setup_copies_ = SetupCopies();
        }
    } freed_unless_held{*this};
    // Right after a rebuild the held positions are the current ones, which setup does not move:
    // their storage holds the copy of the forces meanwhile (24 bytes a particle less at
    // this step's peak), and they are written again however the setup ends.
    struct HeldLent {
        NeighborList &list;
        const Particles &p;
        BulkVector<double> storage;
        const bool lent = !storage.empty();
        ~HeldLent() {
            if (lent) list.return_held(p, storage);
        }
    } held{neighbors_, p_, rebuild ? neighbors_.lend_held(p_) : BulkVector<double>()};
    BulkVector<double> &force = setup_copies_.force, &torque = setup_copies_.torque,
                       &wall_shear = setup_copies_.wall_shear;
    const auto with_force_copy = [&](auto &&use) { held.lent ? use(held.storage) : use(force); };
    with_force_copy([&](auto &copy) { copy_unless_zero(p_.force, copy); });
    copy_unless_zero(p_.torque, torque);
    copy_unless_zero(p_.wall_shear, wall_shear);
    std::vector<Wall> walls(walls_);
    const size_t contacts = contacts_, wall_contacts = wall_contacts_;
    Tracker tracked;
    if (tracking_) tracked = tracker_;
    SavedHistories &saved = setup_copies_.history;
    saved.clear();
    VelocityVerlet::Next next;
    try {
        apply_pending_history();
        if (const int verdict = compute_forces(false, &saved, time_, false))
            fail(GRAN_ERR_CALLBACK, "the post-force callback returned " + std::to_string(verdict) +
                                        " in the setup evaluation; no step was taken");
        next = check_stable();
    } catch (...) {
        with_force_copy([&](const auto &copy) { put_back(p_.force, copy); });
        put_back(p_.torque, torque);
        put_back(p_.wall_shear, wall_shear);
        walls_.swap(walls);
        contacts_ = contacts;
        wall_contacts_ = wall_contacts;
        if (tracking_) tracker_.swap(tracked);
        neighbors_.restore(saved);
        throw;
    }
    pending_history_.clear();
    if (tracking_) ledger_.evaluated(p_, box_, gravity_, tracker_, true, dt_);
    needs_setup_ = fields_changed_ = false;
    return next;
}

void System::step(int64_t nsteps) {
    require_ready();
    if (nsteps == 0) return;
    // whatever the named parts did not take of the call is booked as other
    struct Timed {
        gran_profile &p;
        const double started = seconds_now(), named = p.pair_seconds + p.neighbor_seconds + p.integrate_seconds;
        ~Timed() {
            p.other_seconds += (seconds_now() - started) - (p.pair_seconds + p.neighbor_seconds + p.integrate_seconds - named);
        }
    } timed{profile_};
    // what the check of the coming step foresaw of it: first the call's own check, then
    // each second kick's
    VelocityVerlet::Next next;
    if (needs_setup_ || fields_changed_) {
        next = setup(needs_setup_);
    } else {
        const double started = seconds_now();
        next = check_stable();
        profile_.integrate_seconds += seconds_now() - started;
    }
    // Once the setup or check has passed, however the call ends, the budget learns where
    // it left the system. (A refused setup changed nothing: what the caller changed
    // before it is still to be booked by the next one.)
    struct BookEnd {
        System &s;
        ~BookEnd() {
            if (s.tracking_) s.ledger_.stepped(s.p_, s.box_, s.gravity_);
        }
    } book_end{*this};
    // mid-step, the evaluation may be partial: none is reported until the next call's
    // setup evaluation
    const auto interrupted = [this] {
        needs_setup_ = true;
        if (!tracking_) return;
        tracker_.reset();
        ledger_.cut_short(p_, gravity_, dt_);
    };
    progress_clock_ = seconds_now();
    progress_step_ = step_;
    for (int64_t s = 0; s < nsteps; ++s) {
        if (tracking_) ledger_.half_kick(p_, verlet_, tracker_, gravity_, dt_);
        double started = seconds_now();
        const bool check = needs_comparison(next);
        Displacements moved;
        const bool moved_far = verlet_.initial(p_, neighbors_.held_positions(p_), check, skin_, threads_, moved);
        if (check && !moved_far) moved_bound_ = moved;
        profile_.integrate_seconds += seconds_now() - started;
        // Reordering on a fixed schedule, not at rebuilds, keeps the order of summation
        // independent of the skin (results are bitwise the same on open axes; on
        // periodic ones, wrapping only at rebuilds still rounds differently).
        const bool reorder = (step_ + 1) % kReorderEvery == 0;
        const bool deferred = fields_in_kick();
        int verdict = 0;
        try {
            if (reorder || moved_far) rebuild_neighbors(reorder, spend_forces());
            verdict = compute_forces(true, nullptr, time_ + dt_, deferred);
        } catch (const std::bad_alloc &) {
            interrupted();
            fail(GRAN_ERR_NOMEM, "out of memory in step " + std::to_string(step_ + 1) +
                                     " (rebuilding the neighbor list or evaluating its forces); "
                                     "the system was left after that step's drift and restarts "
                                     "with a setup evaluation");
        } catch (...) {
            interrupted();
            throw;
        }
        if (tracking_) {
            ledger_.evaluated(p_, box_, gravity_, tracker_, false, dt_);
            ledger_.half_kick(p_, verlet_, tracker_, gravity_, dt_);
        }
        // the second half kick checks the next step's first one as it goes
        const FieldForces fields(p_, gravity_);
        started = seconds_now();
        next = verlet_.final(p_, deferred ? &fields : nullptr, 0.5 * skin_, threads_);
        const size_t unstable = next.unstable;
        profile_.integrate_seconds += seconds_now() - started;
        ++profile_.steps;
        ++step_;
        time_ += dt_;
        if (verdict)
            fail(GRAN_ERR_CALLBACK, "the post-force callback returned " + std::to_string(verdict) +
                                        " in step " + std::to_string(step_) +
                                        ", which was completed; the call stopped there");
        if (const int told = report_progress(s + 1, nsteps, s + 1 == nsteps))
            fail(GRAN_ERR_CALLBACK, "the progress callback returned " + std::to_string(told) +
                                        " after step " + std::to_string(step_) + "; the call stopped there");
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

namespace gran {

void System::require_mutable() const {
    if (inside_ == Callback::post_force)
        fail(GRAN_ERR_STATE, "this call changes the system and is not allowed from the "
                             "post-force callback; only getters and gran_add_forces are");
    if (inside_ == Callback::progress)
        fail(GRAN_ERR_STATE, "this call changes the system and is not allowed from the "
                             "progress callback; only getters are");
}

// ---- walls ---------------------------------------------------------------------------

size_t System::add_wall(const Wall &wall) {
    walls_.reserve(walls_.size() + 1);
    p_.add_wall(); // the only step that can fail after the reservation
    walls_.push_back(wall);
    needs_setup_ = true;
    return walls_.size() - 1;
}

const Wall &System::wall(int id) const {
    if (id < 0 || static_cast<size_t>(id) >= walls_.size())
        fail(GRAN_ERR_RANGE, "no wall has id " + std::to_string(id) +
                                 (walls_.empty() ? std::string(" (there are no walls)")
                                                 : " (wall ids are 0 to " +
                                                       std::to_string(walls_.size() - 1) + ")"));
    return walls_[static_cast<size_t>(id)];
}

Wall &System::wall(int id) { return const_cast<Wall &>(static_cast<const System *>(this)->wall(id)); }

void System::set_wall_law(int id, gran_model model, double kn, double gamma_n, double xmu,
                          int dampflag) {
    Wall &w = wall(id);
    const bool had_history = (w.own_law ? w.law : law_).has_history();
    w.own_law = true;
    w.law = ContactLaw();
    w.law.model = model;
    w.law.kn = kn;
    w.law.gamma_n = gamma_n;
    w.law.xmu = xmu;
    w.law.dampflag = dampflag;
    w.law.defined = true;
    if (had_history != w.law.has_history()) clear_wall_history(static_cast<size_t>(id));
    needs_setup_ = true;
}

void System::clear_wall_history(size_t w) {
    for (size_t i = 0; i < p_.size(); ++i) std::fill_n(&p_.wall_shear[3 * (p_.walls * i + w)], 3, 0.0);
}

void System::set_wall_tangential(int id, double kt, double gamma_t) {
    Wall &w = wall(id);
    if (!w.own_law)
        fail(GRAN_ERR_STATE, "wall " + std::to_string(id) +
                                 " follows the pair style; give it its own with "
                                 "gran_set_wall_pair_style before overriding kt and gamma_t");
    w.law.tangential_override = true;
    w.law.kt_override = kt;
    w.law.gamma_t_override = gamma_t;
    needs_setup_ = true;
}

void System::set_wall_wiggle(int id, int axis, double amplitude, double period) {
    wall(id).set_wiggle(time_, axis, amplitude, period);
    needs_setup_ = true;
}

void System::set_wall_shear(int id, int axis, double velocity) {
    Wall &w = wall(id);
    const bool plane = w.shape == Wall::Shape::plane;
    if (plane ? axis == w.axis : axis != w.axis)
        fail(GRAN_ERR_INVALID,
             "axis = " + std::to_string(axis) + ": wall " + std::to_string(id) + " is a " +
                 (plane ? "plane normal to " : "cylinder along ") + axis_name(w.axis) +
                 (plane ? ", which shears along the other two axes"
                        : ", which shears by turning about its own axis (pass " +
                              std::to_string(w.axis) + ")"));
    w.shear_axis = velocity != 0.0 ? axis : -1;
    w.shear_speed = velocity;
    needs_setup_ = true;
}

// ---- external forces, callback -------------------------------------------------------

void System::set_external(const double *f, const double *torque) {
    // into the held array itself once it exists (only its allocation can fail): a coupled
    // code sets it every step, and a fresh array faults in page by page
    if (p_.external.size() != 6 * p_.size()) std::vector<double>(6 * p_.size()).swap(p_.external);
    double *held = p_.external.data();
    p_.in_id_order([&](size_t k, size_t i) {
        for (int d = 0; d < 3; ++d) {
            held[6 * i + d] = f ? f[3 * k + d] : 0.0;
            held[6 * i + 3 + d] = torque ? torque[3 * k + d] : 0.0;
        }
    });
    fields_changed_ = true;
}

void System::clear_external() {
    std::vector<double>().swap(p_.external);
    setup_copies_ = SetupCopies(); // kept only while forces are held (see setup())
    fields_changed_ = true;
}

void System::set_post_force_callback(std::function<int()> callback) {
    callback_.swap(callback);
    needs_setup_ = true;
}

void System::set_progress_callback(std::function<int(const gran_progress &)> callback, int64_t every) {
    progress_.swap(callback);
    progress_every_ = every;
}

int System::report_progress(int64_t call_step, int64_t call_steps, bool last) {
    if (!progress_ || (!last && step_ % progress_every_ != 0)) return 0;
    const double now = seconds_now();
    gran_progress p;
    p.step = step_;
    p.call_step = call_step;
    p.call_steps = call_steps;
    p.time = time_;
    double translational, rotational;
    energy(translational, rotational);
    p.kinetic = translational + rotational;
    p.contacts = contacts_;
    const double elapsed = now - progress_clock_;
    p.particle_steps_per_second =
        elapsed > 0.0 ? static_cast<double>(p_.size()) * static_cast<double>(step_ - progress_step_) / elapsed : 0.0;
    progress_clock_ = now;
    progress_step_ = step_;
    return inside(Callback::progress, [&] { return progress_(p); });
}

// ---- tracking --------------------------------------------------------------------------

void System::track_contacts(bool on) {
    tracking_ = on;
    tracker_ = Tracker();
    ledger_.start();
    needs_setup_ = true;
}

const Tracker &System::tracked() const {
    if (!tracking_)
        fail(GRAN_ERR_STATE, "contact tracking is off; call gran_track_contacts(sys, 1) "
                             "before stepping");
    if (!tracker_.evaluated())
        fail(GRAN_ERR_STATE, "no complete force evaluation to report since contact tracking was "
                             "turned on or since a gran_step that failed in the middle of a step; "
                             "call gran_step first");
    return tracker_;
}

void System::contact_history(size_t i, size_t j, double shear[3]) const {
    const int64_t a = p_.id[i], b = p_.id[j];
    const double sign = a < b ? 1.0 : -1.0; // pending values go with x_lo - x_hi
    for (const PendingHistory &h : pending_history_)
        if (h.lo == std::min(a, b) && h.hi == std::max(a, b)) {
            for (int k = 0; k < 3; ++k) shear[k] = sign * h.shear[k];
            return;
        }
    std::fill_n(shear, 3, 0.0);
    if (neighbors_.carried(std::min(a, b), std::max(a, b), shear)) { // set aside by a build that failed
        for (int k = 0; k < 3; ++k) shear[k] *= sign;
        return;
    }
    const uint32_t lo = static_cast<uint32_t>(std::min(i, j)), hi = static_cast<uint32_t>(std::max(i, j));
    const size_t e = neighbors_.find(lo, hi);
    if (e == neighbors_.size()) return;
    const double *listed = neighbors_.history_of(lo, e);
    if (!listed) return;
    const double list_sign = i < j ? 1.0 : -1.0; // listed with x_lo - x_hi of storage
    for (int k = 0; k < 3; ++k) shear[k] = list_sign * listed[k];
}

void System::set_contact_history(size_t i, size_t j, const double shear[3]) {
    if (!law_.has_history())
        fail(GRAN_ERR_STATE, std::string("the pair style ") + gran_model_name(law_.model) +
                                 " keeps no shear history");
    const int64_t a = p_.id[i], b = p_.id[j];
    const double sign = a < b ? 1.0 : -1.0;
    PendingHistory h{std::min(a, b), std::max(a, b), {sign * shear[0], sign * shear[1], sign * shear[2]}};
    auto same = std::find_if(pending_history_.begin(), pending_history_.end(),
                             [&](const PendingHistory &o) { return o.lo == h.lo && o.hi == h.hi; });
    if (same != pending_history_.end()) *same = h;
    else pending_history_.push_back(h);
    needs_setup_ = true;
}

void System::apply_pending_history() {
    if (!neighbors_.history_slots()) return;
    for (const PendingHistory &h : pending_history_) {
        if (!p_.live(h.lo) || !p_.live(h.hi)) continue;
        const uint32_t a = p_.slot[static_cast<size_t>(h.lo)], b = p_.slot[static_cast<size_t>(h.hi)];
        const size_t e = neighbors_.find(std::min(a, b), std::max(a, b));
        if (e == neighbors_.size()) continue; // too far apart to touch: nothing to keep
        const double sign = a < b ? 1.0 : -1.0;
        double *history = neighbors_.history_for(std::min(a, b), e);
        for (int k = 0; k < 3; ++k) history[k] = sign * h.shear[k];
    }
}

void System::energy_budget(gran_energy &e) const { ledger_.report(p_, box_, gravity_, tracked(), e); }

void System::stress(double s[6]) const {
    const Tracker &t = tracked();
    const int a[6] = {0, 1, 2, 0, 0, 1}, b[6] = {0, 1, 2, 1, 2, 2};
    const double volume = box_.length(0) * box_.length(1) * box_.length(2);
    for (int k = 0; k < 6; ++k) {
        double kinetic = 0.0;
        for (size_t i = 0; i < p_.size(); ++i) kinetic += p_.mass[i] * p_.v[3 * i + a[k]] * p_.v[3 * i + b[k]];
        s[k] = (kinetic + t.sums().virial[k]) / volume;
    }
}

// ---- checkpoints -------------------------------------------------------------------------

namespace {

[[noreturn]] void corrupt(const std::string &what) {
    fail(GRAN_ERR_FORMAT, "the checkpoint is corrupt: " + what);
}

bool finite_all(const std::vector<double> &v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

bool valid_law(const ContactLaw &law) {
    const int model = static_cast<int>(law.model);
    return model >= GRAN_HOOKE && model <= GRAN_HERTZIAN && (law.dampflag == 0 || law.dampflag == 1);
}

} // namespace

void System::validate_restored() {
    const size_t n = p_.size();
    const auto sized = [&](size_t size, size_t per, const char *what) {
        if (size != per * n) corrupt(std::string(what) + " do not match the particle count");
    };
    for (const std::vector<double> *v : {&p_.x, &p_.v, &p_.omega, &p_.force, &p_.torque})
        sized(v->size(), 3, "vectors");
    sized(p_.mass.size(), 1, "masses");
    sized(p_.id.size(), 1, "ids");
    sized(p_.image.size(), 3, "images");
    if (!p_.type.empty()) sized(p_.type.size(), 1, "types");
    if (!p_.external_id.empty()) sized(p_.external_id.size(), 1, "LAMMPS ids");
    sized(p_.frozen.size(), 1, "frozen flags");
    if (!p_.external.empty()) sized(p_.external.size(), 6, "external forces");
    if (p_.walls != walls_.size()) corrupt("the wall count does not match the walls");
    sized(p_.wall_shear.size(), 3 * p_.walls, "wall histories");
    for (const std::vector<double> *v : {&p_.x, &p_.v, &p_.omega, &p_.force, &p_.torque, &p_.external,
                                         &p_.wall_shear})
        if (!finite_all(*v)) corrupt("a particle value is not finite");
    for (size_t i = 0; i < n; ++i)
        if (!(p_.radius[i] > 0.0) || !(p_.mass[i] > 0.0) || !std::isfinite(p_.radius[i]) ||
            !std::isfinite(p_.mass[i]) || p_.frozen[i] > 1)
            corrupt("particle " + std::to_string(i) + " has an impossible radius, mass or flag");
    size_t live = 0;
    for (size_t id = 0; id < p_.slot.size(); ++id) {
        const uint32_t i = p_.slot[id];
        if (i == Particles::kNoSlot) continue;
        if (i >= n || p_.id[i] != static_cast<int64_t>(id)) corrupt("the id map is inconsistent");
        ++live;
    }
    if (live != n || n > NeighborList::kMaxParticles) corrupt("the id map is inconsistent");
    for (int a = 0; a < 3; ++a)
        if (box_.defined && !(box_.hi[a] > box_.lo[a] && std::isfinite(box_.length(a))))
            corrupt("the box is empty or not finite");
    if (!valid_law(law_) || !(dt_ >= 0.0) || !(skin_ > 0.0) || !std::isfinite(time_) || step_ < 0)
        corrupt("a parameter is out of its domain");
    for (const Wall &w : walls_)
        if (w.axis < 0 || w.axis > 2 || (w.side != 1 && w.side != -1) || w.wiggle_axis < 0 ||
            w.wiggle_axis > 2 || w.shear_axis < -1 || w.shear_axis > 2 || !(w.period > 0.0) ||
            (w.shape != Wall::Shape::plane && w.shape != Wall::Shape::cylinder) ||
            (w.own_law && !valid_law(w.law)))
            corrupt("a wall is out of its domain");
    if (!neighbors_.consistent(n, needs_setup_, law_.has_history()))
        corrupt("the neighbor list does not fit the particles or the pair style");
    // a setup evaluation on the list as it is needs all of it, with its held positions
    if (fields_changed_ && !(neighbors_.rows() == n && neighbors_.held_positions(p_))) needs_setup_ = true;
    // the force parts feed the next half kick, unless a setup evaluation comes first
    const Channels &c = tracker_.channels();
    if (tracking_ && !needs_setup_ && !tracker_.evaluated()) corrupt("contact tracking has no evaluation");
    if (tracking_ && !needs_setup_)
        for (const std::vector<double> *v :
             {&c.f_damp_n, &c.f_damp_t, &c.t_damp_t, &c.f_spring, &c.t_spring, &c.f_ext, &c.t_ext})
            sized(v->size(), 3, "energy channels");
    if (dt_ > 0.0) verlet_.prepare(dt_);
}

} // namespace gran
