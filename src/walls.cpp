#include "walls.hpp"

#include <cmath>

#include "tracking.hpp"

namespace gran {

void Wall::motion(double t, double displacement[3], double velocity[3]) const {
    for (int k = 0; k < 3; ++k) {
        displacement[k] = offset[k];
        velocity[k] = 0.0;
    }
    if (amplitude != 0.0) {
        const double omega = 2.0 * M_PI / period;
        const double arg = omega * (t - wiggle_start);
        displacement[wiggle_axis] += amplitude - amplitude * std::cos(arg);
        velocity[wiggle_axis] = amplitude * omega * std::sin(arg);
    }
}

void Wall::set_wiggle(double t, int new_axis, double new_amplitude, double new_period) {
    double displacement[3], velocity[3];
    motion(t, displacement, velocity);
    for (int k = 0; k < 3; ++k) offset[k] = displacement[k];
    wiggle_axis = new_axis;
    amplitude = new_amplitude;
    period = new_period;
    wiggle_start = t;
}

namespace {

// Where particle i touches the wall: del from the wall to the center (LAMMPS's dx,
// dy, dz) and the wall's surface velocity there. A particle whose center has crossed
// the wall's surface no longer touches it.
bool touches(const Wall &w, const double *x, double radius, const double disp[3],
             const double vel[3], double del[3], double vwall[3]) {
    const int a = w.axis;
    for (int k = 0; k < 3; ++k) {
        del[k] = 0.0;
        vwall[k] = vel[k];
    }
    if (w.shape == Wall::Shape::plane) {
        del[a] = x[a] - (w.position + disp[a]);
        if (!(w.side * del[a] > 0.0)) return false;
        if (w.shear_axis >= 0) vwall[w.shear_axis] += w.shear_speed;
    } else {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        const double db = x[b] - (w.center[0] + disp[b]), dc = x[c] - (w.center[1] + disp[c]);
        const double delxy = std::sqrt(db * db + dc * dc);
        const double delr = w.radius - delxy; // the center's depth inside the surface
        if (!(delr > 0.0) || delr > radius) return false;
        del[b] = -delr / delxy * db;
        del[c] = -delr / delxy * dc;
        if (w.shear_axis >= 0) {
            // turning about the axis, right-handed: surface velocity along axis x radial
            vwall[b] -= w.shear_speed * dc / delxy;
            vwall[c] += w.shear_speed * db / delxy;
        }
    }
    return true;
}

template <gran_model M, bool Track>
size_t wall_loop(Wall &wall, size_t w, Particles &p, const KernelParams &kp,
                 const LawConstants &constants, double t, Tracker *tracker) {
    double disp[3], vel[3];
    wall.motion(t, disp, vel);
    const double zero[3] = {0.0, 0.0, 0.0};
    const size_t stride = 3 * p.walls;
    size_t contacts = 0;
    for (int k = 0; k < 3; ++k) wall.force[k] = 0.0;
    for (size_t i = 0; i < p.size(); ++i) {
        if (p.frozen[i]) continue;
        double *shear = M == GRAN_HOOKE ? nullptr : &p.wall_shear[stride * i + 3 * w];
        const double radius = p.radius[i];
        double del[3], vwall[3];
        const bool near = touches(wall, &p.x[3 * i], radius, disp, vel, del, vwall);
        const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
        if (!near || rsq > radius * radius) { // LAMMPS: touching at rsq == radius^2
            if (shear) {
                if constexpr (Track) tracker->opened(shear, constants);
                shear[0] = shear[1] = shear[2] = 0.0;
            }
            continue;
        }
        double fij[3], tor[3];
        ContactParts parts;
        contact_force<M, Body::wall, Track>(kp, del, rsq, radius, 0.0, &p.v[3 * i], vwall,
                                            &p.omega[3 * i], zero, p.mass[i], shear, fij, tor,
                                            &parts);
        for (int k = 0; k < 3; ++k) {
            p.force[3 * i + k] += fij[k];
            p.torque[3 * i + k] -= radius * tor[k];
            wall.force[k] -= fij[k];
        }
        if constexpr (Track)
            tracker->add_wall(p, i, w, del, std::sqrt(rsq), fij, tor, shear, parts, constants, vwall);
        ++contacts;
    }
    return contacts;
}

template <bool Track>
size_t wall_dispatch(Wall &wall, size_t w, Particles &p, const KernelParams &kp,
                     const LawConstants &c, double t, Tracker *tracker) {
    switch (c.model) {
    case GRAN_HOOKE: return wall_loop<GRAN_HOOKE, Track>(wall, w, p, kp, c, t, tracker);
    case GRAN_HOOKE_HISTORY: return wall_loop<GRAN_HOOKE_HISTORY, Track>(wall, w, p, kp, c, t, tracker);
    case GRAN_HERTZ_HISTORY: return wall_loop<GRAN_HERTZ_HISTORY, Track>(wall, w, p, kp, c, t, tracker);
    case GRAN_HERTZIAN: return wall_loop<GRAN_HERTZIAN, Track>(wall, w, p, kp, c, t, tracker);
    }
    return 0;
}

} // namespace

size_t wall_forces(Wall &wall, size_t w, Particles &p, const ContactLaw &pair_law, double dt,
                   bool shear_update, double t, Tracker *tracker) {
    ContactLaw law = wall.own_law ? wall.law : pair_law;
    law.limit_damping = pair_law.limit_damping;
    const KernelParams kp = law.kernel_params(dt, shear_update);
    const LawConstants constants{law.model, law.kn, law.kt()};
    return tracker ? wall_dispatch<true>(wall, w, p, kp, constants, t, tracker)
                   : wall_dispatch<false>(wall, w, p, kp, constants, t, tracker);
}

} // namespace gran
