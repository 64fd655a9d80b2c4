#include "tracking.hpp"

#include <algorithm>
#include <cmath>

#include "integrator.hpp"

namespace gran {

namespace {

double dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Add s * v to the 3-vector of particle i in a channel.
void add_to(std::vector<double> &channel, size_t i, double s, const double v[3]) {
    for (int k = 0; k < 3; ++k) channel[3 * i + k] += s * v[k];
}

} // namespace

void Channels::reset(size_t n) {
    for (std::vector<double> *c :
         {&f_damp_n, &f_damp_t, &t_damp_t, &f_spring, &t_spring, &f_ext, &t_ext})
        c->assign(3 * n, 0.0);
}

void Tracker::begin(size_t n) {
    records_.clear();
    channels_.reset(n);
    sums_ = EvaluationSums();
    evaluated_ = true;
}

void Tracker::swap(Tracker &other) noexcept {
    records_.swap(other.records_);
    std::swap(channels_, other.channels_);
    std::swap(sums_, other.sums_);
    std::swap(evaluated_, other.evaluated_);
}

gran_contact &Tracker::record(const Particles &p, size_t i, int64_t j, int32_t kind,
                              const double del[3], double r, double radsum, const double fij[3],
                              const double *shear, const ContactParts &parts,
                              const LawConstants &law) {
    records_.emplace_back();
    gran_contact &c = records_.back();
    c.i = p.id[i];
    c.j = j;
    c.kind = kind;
    c.sliding = parts.sliding ? 1 : 0;
    c.overlap = radsum - r;
    for (int k = 0; k < 3; ++k) {
        c.normal[k] = del[k] / r;
        c.force[k] = fij[k];
        c.normal_elastic[k] = parts.normal_elastic[k];
        c.normal_damping[k] = parts.normal_damping[k];
        c.tangential_elastic[k] = parts.tangential_elastic[k];
        c.tangential_damping[k] = parts.tangential_damping[k];
        c.shear[k] = shear ? shear[k] : 0.0;
        c.torque_j[k] = 0.0;
    }
    // stored energy: int f kn delta d(delta), with f = 1 or f proportional to sqrt(delta)
    const double delta = c.overlap;
    const bool hertz = law.model == GRAN_HERTZ_HISTORY || law.model == GRAN_HERTZIAN;
    sums_.elastic_normal += (hertz ? 0.4 : 0.5) * law.kn * parts.factor * delta * delta;
    if (shear && law.model != GRAN_HOOKE)
        sums_.elastic_tangential += 0.5 * parts.factor * law.kt * dot(shear, shear);
    sums_.slide_power += parts.slide_power;
    // the tangential dashpot's channel: damping while the contact sticks; at the Coulomb
    // cap, dashpot and spring together are the friction, booked by its rate
    std::vector<double> &f_tangential = parts.sliding ? channels_.f_spring : channels_.f_damp_t;
    add_to(channels_.f_damp_n, i, 1.0, parts.normal_damping);
    add_to(f_tangential, i, 1.0, parts.tangential_damping);
    add_to(channels_.f_spring, i, 1.0, parts.normal_elastic);
    add_to(channels_.f_spring, i, 1.0, parts.tangential_elastic);
    return c;
}

void Tracker::add_pair(const Particles &p, size_t i, size_t j, const double del[3], double r,
                       const double fij[3], const double tor[3], const double *shear,
                       const ContactParts &parts, const LawConstants &law) {
    const double radi = p.radius[i], radj = p.radius[j];
    gran_contact &c = record(p, i, p.id[j], GRAN_CONTACT_PARTICLE, del, r, radi + radj, fij,
                             shear, parts, law);
    for (int k = 0; k < 3; ++k) {
        c.torque_i[k] = -radi * tor[k];
        c.torque_j[k] = -radj * tor[k];
    }
    std::vector<double> &f_tangential = parts.sliding ? channels_.f_spring : channels_.f_damp_t;
    std::vector<double> &t_tangential = parts.sliding ? channels_.t_spring : channels_.t_damp_t;
    add_to(channels_.f_damp_n, j, -1.0, parts.normal_damping);
    add_to(f_tangential, j, -1.0, parts.tangential_damping);
    add_to(t_tangential, i, -radi, parts.tor_damping);
    add_to(t_tangential, j, -radj, parts.tor_damping);
    add_to(channels_.f_spring, j, -1.0, parts.normal_elastic);
    add_to(channels_.f_spring, j, -1.0, parts.tangential_elastic);
    add_to(channels_.t_spring, i, -radi, parts.tor_elastic);
    add_to(channels_.t_spring, j, -radj, parts.tor_elastic);
    const int a[6] = {0, 1, 2, 0, 0, 1}, b[6] = {0, 1, 2, 1, 2, 2};
    for (int k = 0; k < 6; ++k) sums_.virial[k] += del[a[k]] * fij[b[k]];
}

void Tracker::add_wall(const Particles &p, size_t i, size_t w, const double del[3], double r,
                       const double fij[3], const double tor[3], const double *shear,
                       const ContactParts &parts, const LawConstants &law,
                       const double vwall[3]) {
    const double radi = p.radius[i];
    gran_contact &c = record(p, i, static_cast<int64_t>(w), GRAN_CONTACT_WALL, del, r, radi, fij,
                             shear, parts, law);
    for (int k = 0; k < 3; ++k) c.torque_i[k] = -radi * tor[k];
    add_to(parts.sliding ? channels_.t_spring : channels_.t_damp_t, i, -radi, parts.tor_damping);
    add_to(channels_.t_spring, i, -radi, parts.tor_elastic);
    // the wall's side of the work: F . v_wall, for the whole force and by part
    sums_.wall_power += dot(fij, vwall);
    sums_.wall_power_damp_n += dot(parts.normal_damping, vwall);
    (parts.sliding ? sums_.wall_power_spring : sums_.wall_power_damp_t) +=
        dot(parts.tangential_damping, vwall);
    sums_.wall_power_spring += dot(parts.normal_elastic, vwall) + dot(parts.tangential_elastic, vwall);
}

void sorted_contacts(const std::vector<gran_contact> &records, gran_contact *out) {
    std::copy(records.begin(), records.end(), out);
    for (size_t k = 0; k < records.size(); ++k) {
        gran_contact &c = out[k];
        if (c.kind != GRAN_CONTACT_PARTICLE || c.i < c.j) continue;
        // seen from the other particle: every vector but the torques changes sign
        std::swap(c.i, c.j);
        for (double *v : {c.normal, c.force, c.normal_elastic, c.normal_damping,
                          c.tangential_elastic, c.tangential_damping, c.shear})
            for (int d = 0; d < 3; ++d) v[d] = -v[d];
        for (int d = 0; d < 3; ++d) std::swap(c.torque_i[d], c.torque_j[d]);
    }
    std::sort(out, out + records.size(), [](const gran_contact &a, const gran_contact &b) {
        if (a.kind != b.kind) return a.kind < b.kind;
        return a.i != b.i ? a.i < b.i : a.j < b.j;
    });
}

double EnergyLedger::kinetic(const Particles &p, double &rotational) {
    double translational = 0.0;
    rotational = 0.0;
    for (size_t i = 0; i < p.size(); ++i) {
        translational += 0.5 * p.mass[i] * dot(&p.v[3 * i], &p.v[3 * i]);
        rotational += 0.5 * 0.4 * p.mass[i] * p.radius[i] * p.radius[i] * dot(&p.omega[3 * i], &p.omega[3 * i]);
    }
    return translational;
}

double EnergyLedger::potential(const Particles &p, const Box &box, const double g[3]) {
    double u = 0.0;
    for (size_t i = 0; i < p.size(); ++i)
        for (int a = 0; a < 3; ++a)
            u -= p.mass[i] * g[a] * (p.x[3 * i + a] + p.image[3 * i + a] * box.length(a));
    return u;
}

double EnergyLedger::mechanical(const Particles &p, const Box &box, const double g[3], double elastic) {
    double rotational;
    const double translational = kinetic(p, rotational);
    return translational + rotational + elastic + potential(p, box, g);
}

void EnergyLedger::evaluated(const Particles &p, const Box &box, const double g[3],
                             const Tracker &t, bool setup, double dt) {
    const EvaluationSums &sums = t.sums();
    const double elastic = sums.elastic_normal + sums.elastic_tangential;
    if (setup) {
        // springs let go here were the caller's change's doing, as is anything else new
        const double now = mechanical(p, box, g, elastic) + sums.released;
        if (!started_) {
            potential_start_ = potential(p, box, g);
            initial_ = now - potential_start_;
            started_ = true;
        } else if (stepped_) {
            injected_ += now - mechanical_end_;
        }
    } else {
        // friction over the step at its midpoint rate (the forces use half-step velocities)
        slide_ += dt * sums.slide_power;
        // what the springs stored since the last evaluation, beyond what friction and
        // release took, is what the kicks let them take from the particles (half_kick)
        numerical_ -= elastic + dt * sums.slide_power + sums.released - elastic_last_;
    }
    slide_ += sums.released;
    elastic_last_ = elastic;
}

void EnergyLedger::half_kick(const Particles &p, const VelocityVerlet &verlet, const Tracker &t,
                             const double g[3], double dt) {
    const Channels &c = t.channels();
    const double q = 0.25 * dt;
    double damp_n = 0, damp_t = 0, spring = 0, external = 0, gravity = 0;
    for (size_t i = 0; i < p.size(); ++i) {
        if (p.frozen[i]) continue;
        double v2[3], w2[3]; // velocity before plus after the kick, as kick() computes it
        for (int k = 0; k < 3; ++k) {
            const size_t ik = 3 * i + k;
            v2[k] = 2.0 * p.v[ik] + verlet.dtfm(p, i) * p.force[ik];
            w2[k] = 2.0 * p.omega[ik] + verlet.dtirotate(p, i) * p.torque[ik];
        }
        damp_n += dot(&c.f_damp_n[3 * i], v2);
        damp_t += dot(&c.f_damp_t[3 * i], v2) + dot(&c.t_damp_t[3 * i], w2);
        spring += dot(&c.f_spring[3 * i], v2) + dot(&c.t_spring[3 * i], w2);
        external += dot(&c.f_ext[3 * i], v2) + dot(&c.t_ext[3 * i], w2);
        gravity += p.mass[i] * dot(g, v2);
    }
    // dissipation is the work against the relative velocity: the particles' side
    // taken back, the walls' side (half a step of F . v_wall) given
    const EvaluationSums &s = t.sums();
    const double h = 0.5 * dt;
    damp_n_ += h * s.wall_power_damp_n - q * damp_n;
    damp_t_ += h * s.wall_power_damp_t - q * damp_t;
    numerical_ += h * s.wall_power_spring - q * spring;
    walls_ += h * s.wall_power;
    external_ += q * external;
    kick_gravity_ = q * gravity;
}

void EnergyLedger::cut_short(const Particles &p, const double g[3], double dt) {
    // Gravity's work in the kicks balances the drift's change of gravitational energy
    // over a whole step only, and the second kick never came. The rest of the drift's
    // effect, on the springs, is booked by the next call's setup.
    double drift = 0.0; // -(change of gravitational energy) / dt
    for (size_t i = 0; i < p.size(); ++i)
        if (!p.frozen[i]) drift += p.mass[i] * dot(g, &p.v[3 * i]);
    injected_ += kick_gravity_ - dt * drift;
}

void EnergyLedger::stepped(const Particles &p, const Box &box, const double g[3]) {
    mechanical_end_ = mechanical(p, box, g, elastic_last_);
    stepped_ = true;
}

void EnergyLedger::report(const Particles &p, const Box &box, const double g[3], const Tracker &t,
                          gran_energy &e) const {
    e.kinetic_translational = kinetic(p, e.kinetic_rotational);
    e.elastic_normal = t.sums().elastic_normal;
    e.elastic_tangential = t.sums().elastic_tangential;
    e.gravitational = potential(p, box, g) - potential_start_;
    e.dissipated_normal = damp_n_;
    e.dissipated_tangential = damp_t_;
    e.dissipated_sliding = slide_;
    e.dissipated_numerical = numerical_;
    e.work_walls = walls_;
    e.work_external = external_;
    e.injected = injected_;
    e.initial = initial_;
    e.balance_error = e.kinetic_translational + e.kinetic_rotational + e.elastic_normal +
                      e.elastic_tangential + e.gravitational + e.dissipated_normal +
                      e.dissipated_tangential + e.dissipated_sliding + e.dissipated_numerical -
                      e.work_walls -
                      e.work_external - (e.initial + e.injected);
}

} // namespace gran
