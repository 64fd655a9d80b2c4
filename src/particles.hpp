// Particle storage, structure of arrays. Vectors are 3 consecutive doubles per
// particle. Storage is kept in ascending id order (ids are assigned in insertion
// order and never reused), so index order is id order; code that reorders
// particles must keep the getters' id-order promise.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace gran {

struct Particles {
    std::vector<double> x, v, omega, force, torque; // 3 per particle
    std::vector<double> radius, mass;
    std::vector<int64_t> id;
    std::vector<int32_t> image; // 3 per particle
    std::vector<unsigned char> frozen;

    size_t size() const { return radius.size(); }

    // Grow every array to n particles with exactly that capacity: a granular
    // system's memory budget has no room for geometric over-allocation.
    void resize(size_t n) {
        for (auto *a : {&x, &v, &omega, &force, &torque}) {
            a->reserve(3 * n);
            a->resize(3 * n, 0.0);
        }
        for (auto *a : {&radius, &mass}) {
            a->reserve(n);
            a->resize(n, 0.0);
        }
        id.reserve(n);
        id.resize(n, 0);
        image.reserve(3 * n);
        image.resize(3 * n, 0);
        frozen.reserve(n);
        frozen.resize(n, 0);
    }
};

} // namespace gran
