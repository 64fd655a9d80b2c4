// Forces that act on each particle alone, added after the contacts in this order:
// gravity (fix gravity), then the held external forces; frozen particles report none
// (fix freeze).
#pragma once

#include <cstddef>

#include "particles.hpp"

namespace gran {

struct FieldForces {
    double g[3];
    const double *mass;
    const double *external; // force and torque, 6 per particle, or null
    const unsigned char *frozen;

    FieldForces(const Particles &p, const double gravity[3])
        : g{gravity[0], gravity[1], gravity[2]}, mass(p.mass.data()),
          external(p.external.empty() ? nullptr : p.external.data()), frozen(p.frozen.data()) {}

    // Complete particle i's force f and torque t (3 each) in place. External says
    // whether there are external forces, where a loop must not branch on it.
    void apply(size_t i, double *f, double *t) const { external ? apply<true>(i, f, t) : apply<false>(i, f, t); }
    template <bool External> void apply(size_t i, double *f, double *t) const {
        const double m = mass[i];
        const bool held = frozen[i];
        for (int k = 0; k < 3; ++k) {
            double total = f[k] + m * g[k];
            double torque = t[k];
            if constexpr (External) {
                total += external[6 * i + k];
                torque += external[6 * i + 3 + k];
            }
            f[k] = held ? 0.0 : total;
            t[k] = held ? 0.0 : torque;
        }
    }
};

} // namespace gran
