// Particle storage, structure of arrays. Vectors are 3 consecutive doubles per
// particle. Storage is kept in spatial (cell) order for locality; slot maps a
// particle id to its storage index, so that the C API can read and write in
// ascending id order whatever the storage order is. Ids count up in insertion
// order and are never reused; a removed particle's id keeps a slot marked kNoSlot.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "storage.hpp"

namespace gran {

// A sphere's mass, in the operation order of LAMMPS's read_data so that masses agree to
// the bit; false unless it and the moment of inertia 2/5 m r^2 are finite and > 0.
inline bool sphere_mass(double r, double density, double &mass) {
    mass = density * (4.0 * M_PI / 3.0 * r * r * r);
    const double inertia = 0.4 * mass * r * r;
    return mass > 0.0 && std::isfinite(mass) && inertia > 0.0 && std::isfinite(inertia);
}

struct Particles {
    std::vector<double> x, v, omega, force, torque; // 3 per particle
    std::vector<double> radius, mass;
    std::vector<int64_t> id;
    std::vector<int32_t> image; // 3 per particle
    std::vector<int32_t> type; // or empty while every particle has type 0
    // The LAMMPS ids from a data file (-1 for particles added otherwise), or empty
    // while no particle has one: most systems never need them.
    std::vector<int64_t> external_id;
    std::vector<unsigned char> frozen;
    // Held external force and torque, 6 per particle, or empty when none is set.
    std::vector<double> external;
    // Shear history of each particle-wall contact, 3 per particle and wall.
    std::vector<double> wall_shear;
    size_t walls = 0;
    std::vector<uint32_t> slot; // slot[id] = storage index, for every id ever given

    static constexpr uint32_t kNoSlot = UINT32_MAX;

    size_t size() const { return radius.size(); }
    int64_t lammps_id(size_t i) const { return external_id.empty() ? -1 : external_id[i]; }
    int32_t type_of(size_t i) const { return type.empty() ? 0 : type[i]; }
    int64_t next_id() const { return static_cast<int64_t>(slot.size()); }
    bool live(int64_t i) const {
        return i >= 0 && static_cast<uint64_t>(i) < slot.size() && slot[static_cast<size_t>(i)] != kNoSlot;
    }

    // Call f(k, i) for the particles in ascending id order: k counts them from 0 and
    // i is the storage index.
    template <class F> void in_id_order(F &&f) const {
        size_t k = 0;
        for (const uint32_t i : slot)
            if (i != kNoSlot) f(k++, static_cast<size_t>(i));
    }

    // Grow (or shrink) every per-particle array to n particles (see make_room()). The
    // id-to-slot map is the caller's.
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
        if (!type.empty()) grow(type, n);
        if (!external_id.empty()) grow(external_id, n, int64_t(-1));
        grow(frozen, n);
        if (!external.empty()) grow(external, 6 * n);
        grow(wall_shear, 3 * walls * n);
    }

    // Give every particle room for one more wall's history, zero.
    void add_wall() {
        std::vector<double> shear(3 * (walls + 1) * size(), 0.0);
        for (size_t i = 0; i < size(); ++i)
            std::copy_n(wall_shear.data() + 3 * walls * i, 3 * walls, shear.data() + 3 * (walls + 1) * i);
        release_pages(wall_shear.data(), wall_shear.capacity() * sizeof(double));
        wall_shear.swap(shear);
        ++walls;
    }

    // Copy a per-particle field out in ascending id order (stride values each).
    template <class T>
    void gather(const std::vector<T> &field, size_t stride, T *out) const {
        in_id_order([&](size_t k, size_t i) {
            for (size_t d = 0; d < stride; ++d) out[stride * k + d] = field[stride * i + d];
        });
    }

    // Write a per-particle field from values given in ascending id order.
    template <class T>
    void scatter(std::vector<T> &field, size_t stride, const T *in) {
        in_id_order([&](size_t k, size_t i) {
            for (size_t d = 0; d < stride; ++d) field[stride * i + d] = in[stride * k + d];
        });
    }

    // What permute() needs besides the particles: allocated first, so that a caller
    // can make sure of it before anything changes.
    struct PermuteScratch {
        BulkVector<unsigned char> done;
        std::vector<double> start; // one cycle's first values
    };
    PermuteScratch permute_scratch() const {
        return {BulkVector<unsigned char>(size()), std::vector<double>(std::max<size_t>(6, 3 * walls))};
    }
    // Whether a reordering moves forces and torques too, or leaves them where they are,
    // as they hold nothing to keep (see System::spend_forces()).
    enum class Forces { moved, spent };
    // Reorder storage: new index k holds what index order[k] held. Works in place
    // along the permutation's cycles: nothing can fail.
    template <class Order> void permute(const Order &order, PermuteScratch &s, Forces forces) noexcept {
        BulkVector<unsigned char> &done = s.done;
        double *scratch = s.start.data();
        permute_field(x, 3, order, done, scratch);
        permute_field(v, 3, order, done, scratch);
        permute_field(omega, 3, order, done, scratch);
        if (forces == Forces::moved) {
            permute_field(force, 3, order, done, scratch);
            permute_field(torque, 3, order, done, scratch);
        }
        permute_field(radius, 1, order, done, scratch);
        permute_field(mass, 1, order, done, scratch);
        int64_t id_scratch[1];
        int32_t int_scratch[3];
        unsigned char flag_scratch[1];
        permute_field(id, 1, order, done, id_scratch);
        permute_field(image, 3, order, done, int_scratch);
        if (!type.empty()) permute_field(type, 1, order, done, int_scratch);
        if (!external_id.empty()) permute_field(external_id, 1, order, done, id_scratch);
        permute_field(frozen, 1, order, done, flag_scratch);
        if (!external.empty()) permute_field(external, 6, order, done, scratch);
        if (walls) permute_field(wall_shear, 3 * walls, order, done, scratch);
        for (size_t k = 0; k < order.size(); ++k) slot[static_cast<size_t>(id[k])] = static_cast<uint32_t>(k);
    }
    template <class Order> void permute(const Order &order, Forces forces) {
        PermuteScratch s = permute_scratch();
        permute(order, s, forces);
    }

    // Room for n elements. An array that must move takes an eighth more than that, so that
    // particles added a few at a time (a pour) copy it only now and then: at a million,
    // each copy of them all took 0.4 s. The room past the particles is never written,
    // and so is not resident.
    template <class T> static void make_room(std::vector<T> &a, size_t n) {
        if (n > a.capacity()) reserve_releasing(a, std::max(n, a.capacity() + a.capacity() / 8));
    }

private:
    template <class T> static void grow(std::vector<T> &a, size_t n, T fill = T()) {
        make_room(a, n);
        a.resize(n, fill);
    }
    template <class T, class Order>
    static void permute_field(std::vector<T> &a, size_t stride, const Order &order, BulkVector<unsigned char> &done,
                              T *saved) {
        std::fill(done.begin(), done.end(), 0);
        for (size_t start = 0; start < order.size(); ++start) {
            if (done[start]) continue;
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
