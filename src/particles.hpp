// Particle storage, structure of arrays. Vectors are 3 consecutive doubles per
// particle. Storage is kept in spatial (cell) order for locality; slot maps a
// particle id to its storage index, so that the C API can read and write in
// ascending id order whatever the storage order is. Ids are dense (0, 1, 2, ...
// in insertion order) and never reused.
#pragma once

#include <algorithm>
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
    std::vector<uint32_t> slot; // slot[id] = storage index

    size_t size() const { return radius.size(); }

    // Grow every array to n particles with exactly that capacity: a granular
    // system's memory budget has no room for geometric over-allocation.
    void resize(size_t n) {
        grow(x, 3 * n);
        grow(v, 3 * n);
        grow(omega, 3 * n);
        grow(force, 3 * n);
        grow(torque, 3 * n);
        grow(radius, n);
        grow(mass, n);
        grow(id, n);
        grow(image, 3 * n);
        grow(frozen, n);
        grow(slot, n);
    }

    // Copy a per-particle field out in ascending id order (stride values each).
    template <class T>
    void gather(const std::vector<T> &field, size_t stride, T *out) const {
        for (size_t k = 0; k < slot.size(); ++k)
            for (size_t d = 0; d < stride; ++d) out[stride * k + d] = field[stride * slot[k] + d];
    }

    // Write a per-particle field from values given in ascending id order.
    template <class T>
    void scatter(std::vector<T> &field, size_t stride, const T *in) {
        for (size_t k = 0; k < slot.size(); ++k)
            for (size_t d = 0; d < stride; ++d) field[stride * slot[k] + d] = in[stride * k + d];
    }

    // Reorder storage: new index k holds what index order[k] held. Works in place
    // along the permutation's cycles, so that after the one allocation below
    // nothing can fail halfway.
    void permute(const std::vector<uint32_t> &order) {
        std::vector<unsigned char> done(order.size());
        permute_field(x, 3, order, done);
        permute_field(v, 3, order, done);
        permute_field(omega, 3, order, done);
        permute_field(force, 3, order, done);
        permute_field(torque, 3, order, done);
        permute_field(radius, 1, order, done);
        permute_field(mass, 1, order, done);
        permute_field(id, 1, order, done);
        permute_field(image, 3, order, done);
        permute_field(frozen, 1, order, done);
        for (size_t k = 0; k < order.size(); ++k) slot[static_cast<size_t>(id[k])] = static_cast<uint32_t>(k);
    }

private:
    template <class T> static void grow(std::vector<T> &a, size_t n) {
        a.reserve(n);
        a.resize(n, T());
    }
    template <class T>
    static void permute_field(std::vector<T> &a, size_t stride, const std::vector<uint32_t> &order,
                              std::vector<unsigned char> &done) {
        std::fill(done.begin(), done.end(), 0);
        for (size_t start = 0; start < order.size(); ++start) {
            if (done[start]) continue;
            T saved[3];
            std::copy(&a[stride * start], &a[stride * start] + stride, saved);
            size_t k = start;
            for (; order[k] != start; k = order[k]) {
                std::copy(&a[stride * order[k]], &a[stride * order[k]] + stride, &a[stride * k]);
                done[k] = 1;
            }
            std::copy(saved, saved + stride, &a[stride * k]);
            done[k] = 1;
        }
    }
};

} // namespace gran
