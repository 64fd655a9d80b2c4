// The simulation box: extent and per-axis periodicity, and the LAMMPS rule for
// wrapping a coordinate back into a periodic box.
#pragma once

#include <cmath>
#include <cstdint>

namespace gran {

inline const char *axis_name(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }

struct Box {
    double lo[3] = {0, 0, 0};
    double hi[3] = {0, 0, 0};
    bool periodic[3] = {false, false, false};
    bool defined = false;

    double length(int axis) const { return hi[axis] - lo[axis]; }

    // Same arithmetic as LAMMPS Domain::pbc(), so that wrapped coordinates agree to the bit.
    void wrap(int axis, double &x, int32_t &image) const {
        if (!periodic[axis]) return;
        const double period = length(axis);
        if (x < lo[axis]) {
            x += period;
            --image;
        }
        if (x >= hi[axis]) {
            x -= period;
            if (x < lo[axis]) x = lo[axis];
            ++image;
        }
    }

    // Wrap a coordinate that may lie any number of periods away (user input).
    // Returns false when the image count would not fit in 32 bits.
    bool wrap_far(int axis, double &x, int32_t &image) const {
        image = 0;
        if (!periodic[axis]) return true;
        const double periods = std::floor((x - lo[axis]) / length(axis));
        if (!(std::fabs(periods) < 2e9)) return false;
        if (periods != 0.0) {
            image = static_cast<int32_t>(periods);
            x -= periods * length(axis);
        }
        wrap(axis, x, image);
        return true;
    }
};

} // namespace gran
