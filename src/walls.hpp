// Granular walls, as LAMMPS fix wall/gran: infinite planes and cylinders that touch
// particles through the contact law, with the wall as body j of infinite mass and
// radius. Walls may oscillate (wiggle) and slide or turn (shear).
#pragma once

#include <cstddef>

#include "contact.hpp"
#include "particles.hpp"

namespace gran {

class Tracker;

struct Wall {
    enum class Shape { plane, cylinder };
    Shape shape = Shape::plane;
    int axis = 2;           // a plane's normal, or a cylinder's axis
    double position = 0.0;  // plane: coordinate along the axis
    int side = 1;           // plane: +1 particles on the high side, -1 on the low side
    double center[2] = {};  // cylinder: in axes (axis + 1) % 3 and (axis + 2) % 3
    double radius = 0.0;    // cylinder

    bool own_law = false;   // otherwise the particle-particle law applies
    ContactLaw law;

    // Wiggle: offset + A (1 - cos(2 pi (t - start) / period)) along wiggle_axis.
    int wiggle_axis = 2;
    double amplitude = 0.0, period = 1.0, wiggle_start = 0.0;
    double offset[3] = {};  // where earlier wiggles left the wall
    // Shear: a plane slides along shear_axis; a cylinder turns about its axis.
    int shear_axis = -1;
    double shear_speed = 0.0;

    double force[3] = {};   // exerted by the particles at the last force evaluation

    // Displacement from where the wall was added, and translational velocity, at t.
    void motion(double t, double displacement[3], double velocity[3]) const;
    // Restart the wiggle at time t from where it has taken the wall.
    void set_wiggle(double t, int axis, double amplitude, double period);
};

// Forces of one wall on all free particles at time t, added to p.force and p.torque,
// with the wall's history in p.wall_shear; wall.force gets the reaction. With a
// tracker, every contact is recorded there. Returns the number of contacts.
size_t wall_forces(Wall &wall, size_t wall_index, Particles &p, const ContactLaw &law,
                   double dt, bool shear_update, double t, Tracker *tracker);

} // namespace gran
