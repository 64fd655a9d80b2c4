// The vector-lane loops of lanes.hpp. Each is compiled once per instruction set
// (target_clones); the dynamic loader picks the best one the CPU has. The Verlet passes
// also have loops written for AVX-512 (kick_drift_groups, kick_groups), and so has the
// neighbor search (search_strips), chosen at run time where the CPU has it.
#include "lanes.hpp"

#include <algorithm>
#include <cfenv>
#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace gran {

// make isa-check builds one instruction set at a time: GRAN_LANES_ISA names it, and
// GRAN_LANES_BASELINE asks for the baseline alone.
#if defined(GRAN_LANES_ISA)
#define GRAN_CLONES [[gnu::target(GRAN_LANES_ISA)]]
#elif defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(GRAN_LANES_BASELINE) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
// (not under the sanitizers: the loader runs the choosing code before their runtimes
// start, which ThreadSanitizer does not survive)
#define GRAN_CLONES [[gnu::target_clones("avx512f", "avx2", "default")]]
#else
#define GRAN_CLONES
#endif

// The Verlet passes have loops of their own for AVX-512 (kick_drift_groups, kick_groups),
// chosen when the CPU has it; make isa-check runs them in its AVX-512 build, and the
// loops the compiler vectorizes in the others.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(GRAN_LANES_BASELINE) && \
    (!defined(GRAN_LANES_ISA) || defined(GRAN_LANES_AVX512))
#define GRAN_KICK_AVX512 1
#endif

// The iterations of the loop that follows touch distinct particles' values.
#if defined(__clang__)
#define GRAN_INDEPENDENT _Pragma("clang loop vectorize(assume_safety)")
#elif defined(__GNUC__)
#define GRAN_INDEPENDENT _Pragma("GCC ivdep")
#else
#define GRAN_INDEPENDENT
#endif

namespace {

// This file is compiled without -ftrapping-math (see the Makefile), so that the compiler
// may form values its selects then discard, and may form them from other operands than
// the code names: a discarded lane can divide by zero. While a loop runs, the caller's
// floating-point environment is therefore set aside, with any traps it enables held
// off, and put back after: the flags the loop raises are dropped, and the caller sees
// neither a trap nor a flag that the scalar arithmetic would not have raised.
class FloatingPointHeld {
public:
#if defined(__SSE2__)
    // The loops use SSE and AVX only, whose environment is MXCSR: saving and setting it
    // costs a few cycles, against a hundred or more for the whole x87 and SSE one.
    FloatingPointHeld() : saved_(_mm_getcsr()) { _mm_setcsr((saved_ | kAllMasked) & ~kAllFlags); }
    ~FloatingPointHeld() { _mm_setcsr(saved_); }
#else
    FloatingPointHeld() { feholdexcept(&saved_); }
    ~FloatingPointHeld() { fesetenv(&saved_); }
#endif
    FloatingPointHeld(const FloatingPointHeld &) = delete;
    FloatingPointHeld &operator=(const FloatingPointHeld &) = delete;

private:
#if defined(__SSE2__)
    static constexpr unsigned kAllMasked = 0x1f80, kAllFlags = 0x3f;
    unsigned saved_;
#else
    fenv_t saved_;
#endif
};

template <gran_model M, Update U>
[[gnu::always_inline]] inline void lanes_loop(const KernelParams &kp, ContactLanes &b, size_t n) {
    for (size_t l = 0; l < n; ++l) {
        const double del[3] = {b.del[0][l], b.del[1][l], b.del[2][l]};
        const double vi[3] = {b.vi[0][l], b.vi[1][l], b.vi[2][l]};
        const double vj[3] = {b.vj[0][l], b.vj[1][l], b.vj[2][l]};
        const double wi[3] = {b.wi[0][l], b.wi[1][l], b.wi[2][l]};
        const double wj[3] = {b.wj[0][l], b.wj[1][l], b.wj[2][l]};
        double shear[3] = {b.shear[0][l], b.shear[1][l], b.shear[2][l]};
        const double meff = effective_mass(b.mass_i[l], b.mass_j[l], b.frozen_i[l] != 0.0, b.frozen_j[l] != 0.0);
        double fij[3], tor[3];
        contact_force<M, Body::particle, false, U>(kp, del, b.rsq[l], b.radi[l], b.radj[l], vi, vj, wi, wj, meff, shear, fij, tor);
        for (int k = 0; k < 3; ++k) {
            b.force[k][l] = fij[k];
            b.torque_i[k][l] = b.radi[l] * tor[k];
            b.torque_j[k][l] = b.radj[l] * tor[k];
            if constexpr (M != GRAN_HOOKE) b.shear[k][l] = shear[k];
        }
    }
}

template <gran_model M>
[[gnu::always_inline]] inline void lanes_of(const KernelParams &kp, ContactLanes &b, size_t n) {
    if (kp.shear_update) lanes_loop<M, Update::always>(kp, b, n);
    else lanes_loop<M, Update::never>(kp, b, n);
}

} // namespace

GRAN_CLONES void contact_lanes(gran_model m, const KernelParams &kp, ContactLanes &lanes, size_t n) {
    const FloatingPointHeld environment;
    switch (m) {
    case GRAN_HOOKE: lanes_of<GRAN_HOOKE>(kp, lanes, n); break;
    case GRAN_HOOKE_HISTORY: lanes_of<GRAN_HOOKE_HISTORY>(kp, lanes, n); break;
    case GRAN_HERTZ_HISTORY: lanes_of<GRAN_HERTZ_HISTORY>(kp, lanes, n); break;
    case GRAN_HERTZIAN: lanes_of<GRAN_HERTZIAN>(kp, lanes, n); break;
    }
}

namespace {

constexpr size_t kRun = 64;

// f(0), f(1), f(2): a loop over components written out, so that the loop over
// particles around it is the one the compiler vectorizes.
template <class F> [[gnu::always_inline]] inline void each_axis(F &&f) {
    f(0);
    f(1);
    f(2);
}

// The kick factors of the particles of a run.
[[gnu::always_inline]] inline void kick_factors(const VerletArrays &a, size_t first, size_t n,
                                                double *__restrict dtfm, double *__restrict dtirotate) {
    const double *__restrict mass = a.mass + first, *__restrict radius = a.radius + first;
    const unsigned char *__restrict frozen = a.frozen + first;
    const double dtf = a.dtf, dtfrotate = a.dtfrotate;
    for (size_t l = 0; l < n; ++l) {
        dtfm[l] = kick_factor(dtf, mass[l], frozen[l]);
        dtirotate[l] = spin_kick_factor(dtfrotate, radius[l], mass[l], frozen[l]);
    }
}

template <bool Held>
[[gnu::always_inline]] inline Displacements kick_drift_runs(const VerletArrays &a, size_t begin, size_t end,
                                                            const double *held, double trigger) {
    double *__restrict x = a.x, *__restrict v = a.v, *__restrict w = a.w;
    const double *__restrict f = a.f, *__restrict t = a.t;
    const double dtv = a.dtv;
    size_t far = 0;
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t first = begin; first < end; first += kRun) {
        const size_t n = end - first < kRun ? end - first : kRun;
        double dtfm[kRun], dtirotate[kRun];
        kick_factors(a, first, n, dtfm, dtirotate);
        for (size_t l = 0; l < n; ++l) {
            const size_t i = first + l;
            // each value read once and written once, which the vectorizer needs
            double d2 = 0.0;
            each_axis([&](int k) {
                const double vk = v[3 * i + k] + dtfm[l] * f[3 * i + k];
                const double xk = x[3 * i + k] + dtv * vk;
                v[3 * i + k] = vk;
                w[3 * i + k] += dtirotate[l] * t[3 * i + k];
                x[3 * i + k] = xk;
                if constexpr (Held) {
                    const double d = xk - held[3 * i + k];
                    d2 += d * d;
                    lo[k] = lo[k] < d ? lo[k] : d;
                    hi[k] = hi[k] > d ? hi[k] : d;
                }
            });
            far += d2 > trigger;
        }
    }
    Displacements moved;
    if constexpr (Held) {
        moved.far = far;
        std::copy(lo, lo + 3, moved.lo);
        std::copy(hi, hi + 3, moved.hi);
    }
    return moved;
}

// Running extremes four lanes wide, so that each comparison waits for the one four
// values back, as a loop of one extreme would.
struct Extremes {
    double lo[4] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[4] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -HUGE_VAL};

    [[gnu::always_inline]] inline void add(const double *values, size_t n) {
        for (size_t l = 0; l < n; ++l) {
            lo[l % 4] = lo[l % 4] < values[l] ? lo[l % 4] : values[l];
            hi[l % 4] = hi[l % 4] > values[l] ? hi[l % 4] : values[l];
        }
    }
    double least() const { return std::min(std::min(lo[0], lo[1]), std::min(lo[2], lo[3])); }
    double most() const { return std::max(std::max(hi[0], hi[1]), std::max(hi[2], hi[3])); }
};

// Fields: 0 none, 1 gravity, 2 gravity and external forces. Without Kick, only the check
// of the next step, on particles whose kick is done (Fields 0): it reads, and writes nothing.
template <int Fields, bool Kick = true>
[[gnu::always_inline]] inline double kick_runs(const VerletArrays &a, const FieldForces *fields, size_t begin,
                                               size_t end, double limit, Displacements &next) {
    static_assert(Kick || Fields == 0, "the check alone adds no fields");
    double *__restrict v = a.v, *__restrict w = a.w, *__restrict f = a.f, *__restrict t = a.t;
    const double dtv = a.dtv;
    // (drift is never NaN, and the largest is the same whichever way it is found; a step
    // is NaN only where a value is not finite, which the drift reports)
    Extremes farthest, steps[3];
    size_t count = 0;
    for (size_t first = begin; first < end; first += kRun) {
        const size_t n = end - first < kRun ? end - first : kRun;
        double dtfm[kRun], dtirotate[kRun], drift[kRun], step[3][kRun];
        kick_factors(a, first, n, dtfm, dtirotate);
        GRAN_INDEPENDENT
        for (size_t l = 0; l < n; ++l) {
            const size_t i = first + l;
            // each value read once and written once, which the vectorizer needs
            double fi[3] = {f[3 * i], f[3 * i + 1], f[3 * i + 2]}, ti[3] = {t[3 * i], t[3 * i + 1], t[3 * i + 2]};
            if constexpr (Fields != 0) fields->apply<Fields == 2>(i, fi, ti);
            double vi[3], wi[3];
            each_axis([&](int k) {
                vi[k] = Kick ? v[3 * i + k] + dtfm[l] * fi[k] : v[3 * i + k];
                wi[k] = Kick ? w[3 * i + k] + dtirotate[l] * ti[k] : w[3 * i + k];
                if constexpr (Kick) {
                    f[3 * i + k] = fi[k];
                    t[3 * i + k] = ti[k];
                    v[3 * i + k] = vi[k];
                    w[3 * i + k] = wi[k];
                }
            });
            double si[3];
            drift[l] = next_drift(vi, wi, fi, ti, dtfm[l], dtirotate[l], dtv, si);
            each_axis([&](int k) { step[k][l] = si[k]; });
            count += !(drift[l] <= limit);
        }
        farthest.add(drift, n);
        each_axis([&](int k) { steps[k].add(step[k], n); });
    }
    next.far += count;
    each_axis([&](int k) {
        next.lo[k] = std::min(next.lo[k], steps[k].least());
        next.hi[k] = std::max(next.hi[k], steps[k].most());
    });
    return std::max(0.0, farthest.most());
}

#if defined(GRAN_KICK_AVX512)
// The Verlet passes on groups of 8 particles in AVX-512 registers, on the stride-3
// arrays as they are: a group's 24 values of an array fill 3 registers, and each value
// gets its particle's factors, spread over its 3 components by a permutation, so that
// every operation is the scalar one on the same operands. A sum over a particle's 3
// components gathers them into one lane each first and adds them in the scalar order.
// (The masked forms of the intrinsics name every input: GCC 12 warns of the unnamed
// ones of the plain forms.)
struct Group {
    __m512d mass, dtfm, dtirotate;
    __m512i frozen; // a particle's flag byte per lane
};

// The particle of each of a group's 24 values, register r by register.
[[gnu::target("avx512f")]] inline __m512i particle_of(int r) {
    return r == 0 ? _mm512_set_epi64(2, 2, 1, 1, 1, 0, 0, 0)
                  : r == 1 ? _mm512_set_epi64(5, 4, 4, 4, 3, 3, 3, 2) : _mm512_set_epi64(7, 7, 7, 6, 6, 6, 5, 5);
}

// The values of per (one per particle) over register r's 24 / 3 values.
[[gnu::target("avx512f")]] inline __m512d spread(int r, __m512d per) {
    return _mm512_mask_permutexvar_pd(_mm512_setzero_pd(), 0xff, particle_of(r), per);
}

// Component k of each particle of a group, from its 3 registers.
[[gnu::target("avx512f")]] inline __m512d component(const __m512d v[3], int k) {
    const __m512i first = k == 0 ? _mm512_set_epi64(0, 0, 15, 12, 9, 6, 3, 0)
                          : k == 1 ? _mm512_set_epi64(0, 0, 0, 13, 10, 7, 4, 1) : _mm512_set_epi64(0, 0, 0, 14, 11, 8, 5, 2);
    const __m512i second = k == 0 ? _mm512_set_epi64(13, 10, 5, 4, 3, 2, 1, 0)
                           : k == 1 ? _mm512_set_epi64(14, 11, 8, 4, 3, 2, 1, 0) : _mm512_set_epi64(15, 12, 9, 4, 3, 2, 1, 0);
    return _mm512_permutex2var_pd(_mm512_permutex2var_pd(v[0], first, v[1]), second, v[2]);
}

// The kick factors of particles i to i + 7 (kick_factor(), spin_kick_factor()).
[[gnu::target("avx512f")]] inline Group group_at(const VerletArrays &a, size_t i) {
    const __m512d mass = _mm512_loadu_pd(a.mass + i), radius = _mm512_loadu_pd(a.radius + i);
    const __m128i bytes = _mm_loadl_epi64(reinterpret_cast<const __m128i *>(a.frozen + i));
    const __m512i frozen = _mm512_maskz_cvtepu8_epi64(0xff, bytes);
    const __mmask8 free = _mm512_cmpeq_epi64_mask(frozen, _mm512_setzero_si512());
    const __m512d inertia = _mm512_mul_pd(_mm512_mul_pd(radius, radius), mass);
    return {mass, _mm512_maskz_div_pd(free, _mm512_set1_pd(a.dtf), mass),
            _mm512_maskz_div_pd(free, _mm512_set1_pd(a.dtfrotate), inertia), frozen};
}

// Widens box by the extremes of a group's 3 registers of stride-3 values, by component.
[[gnu::target("avx512f")]] inline void widen(Displacements &box, const __m512d lo[3], const __m512d hi[3]) {
    double los[24], his[24];
    for (int r = 0; r < 3; ++r) {
        _mm512_storeu_pd(los + 8 * r, lo[r]);
        _mm512_storeu_pd(his + 8 * r, hi[r]);
    }
    for (int e = 0; e < 24; ++e) {
        box.lo[e % 3] = std::min(box.lo[e % 3], los[e]);
        box.hi[e % 3] = std::max(box.hi[e % 3], his[e]);
    }
}

// kick_drift_runs on whole groups from begin on; returns the first particle it left.
template <bool Held>
[[gnu::target("avx512f")]] size_t kick_drift_groups(const VerletArrays &a, size_t begin, size_t end,
                                                    const double *held, double trigger, Displacements &moved) {
    const __m512d dtv = _mm512_set1_pd(a.dtv), far_sq = _mm512_set1_pd(trigger);
    __m512d lo[3], hi[3];
    for (int r = 0; r < 3; ++r) {
        lo[r] = _mm512_set1_pd(HUGE_VAL);
        hi[r] = _mm512_set1_pd(-HUGE_VAL);
    }
    size_t i = begin;
    for (; i + 8 <= end; i += 8) {
        const Group group = group_at(a, i);
        __m512d moved_sq[3];
        for (int r = 0; r < 3; ++r) {
            const size_t at = 3 * i + 8 * r;
            const __m512d vr = _mm512_add_pd(_mm512_loadu_pd(a.v + at),
                                             _mm512_mul_pd(spread(r, group.dtfm), _mm512_loadu_pd(a.f + at)));
            const __m512d xr = _mm512_add_pd(_mm512_loadu_pd(a.x + at), _mm512_mul_pd(dtv, vr));
            const __m512d wr = _mm512_add_pd(_mm512_loadu_pd(a.w + at),
                                             _mm512_mul_pd(spread(r, group.dtirotate), _mm512_loadu_pd(a.t + at)));
            _mm512_storeu_pd(a.v + at, vr);
            _mm512_storeu_pd(a.w + at, wr);
            _mm512_storeu_pd(a.x + at, xr);
            if constexpr (Held) {
                const __m512d d = _mm512_sub_pd(xr, _mm512_loadu_pd(held + at));
                moved_sq[r] = _mm512_mul_pd(d, d);
                lo[r] = _mm512_mask_min_pd(lo[r], 0xff, lo[r], d); // lo < d ? lo : d, as the scalar loop
                hi[r] = _mm512_mask_max_pd(hi[r], 0xff, hi[r], d);
            }
        }
        if constexpr (Held) {
            const __m512d d2 = _mm512_add_pd(_mm512_add_pd(component(moved_sq, 0), component(moved_sq, 1)),
                                             component(moved_sq, 2));
            moved.far += size_t(__builtin_popcount(unsigned(_mm512_cmp_pd_mask(d2, far_sq, _CMP_GT_OQ))));
        }
    }
    if constexpr (Held) widen(moved, lo, hi);
    return i;
}

// Where held external forces are (6 values per particle, force then torque), the
// external force of each value of register r of a group's stride-3 values, from the
// group's first particle's: value q = 3i + 8r + l is axis k = q mod 3 of particle
// (q - k) / 3, held at 6 (q - k) / 3 + k = 2q - k, which is 16r + 2l - k from 6i, with
// k = (2r + l) mod 3 (as 8 = 2 mod 3). The torque's is 3 further.
struct ExternalOffsets {
    alignas(64) int64_t at[3][8];
    constexpr ExternalOffsets() : at{} {
        for (int r = 0; r < 3; ++r)
            for (int l = 0; l < 8; ++l) at[r][l] = 16 * r + 2 * l - (2 * r + l) % 3;
    }
};
constexpr ExternalOffsets kExternalOffsets;

// kick_runs (with or without the kick) on whole groups from begin on; returns the first
// particle it left.
template <int Fields, bool Kick>
[[gnu::target("avx512f")]] size_t kick_groups(const VerletArrays &a, const FieldForces *fields, size_t begin,
                                              size_t end, double limit, Displacements &next, double &most) {
    const double g[3] = {Fields ? fields->g[0] : 0.0, Fields ? fields->g[1] : 0.0, Fields ? fields->g[2] : 0.0};
    const __m512d gravity[3] = {_mm512_set_pd(g[1], g[0], g[2], g[1], g[0], g[2], g[1], g[0]),
                                _mm512_set_pd(g[0], g[2], g[1], g[0], g[2], g[1], g[0], g[2]),
                                _mm512_set_pd(g[2], g[1], g[0], g[2], g[1], g[0], g[2], g[1])};
    const __m512d zero = _mm512_setzero_pd(), dtv = _mm512_set1_pd(a.dtv), huge = _mm512_set1_pd(HUGE_VAL),
                  bound = _mm512_set1_pd(limit);
    __m512d largest = zero, lo[3], hi[3];
    for (int r = 0; r < 3; ++r) {
        lo[r] = huge;
        hi[r] = _mm512_set1_pd(-HUGE_VAL);
    }
    size_t count = 0, i = begin;
    for (; i + 8 <= end; i += 8) {
        const Group group = group_at(a, i);
        const __m512d frozen = _mm512_castsi512_pd(group.frozen);
        __m512d drift_sq[3];
        for (int r = 0; r < 3; ++r) {
            const size_t at = 3 * i + 8 * r;
            const __m512d kick = spread(r, group.dtfm), spin_kick = spread(r, group.dtirotate);
            __m512d fr = _mm512_loadu_pd(a.f + at), tr = _mm512_loadu_pd(a.t + at);
            if constexpr (Fields != 0) {
                // frozen particles report no force and no torque (FieldForces::apply)
                const __mmask8 held =
                    _mm512_test_epi64_mask(_mm512_castpd_si512(spread(r, frozen)), _mm512_set1_epi64(0xff));
                __m512d total = _mm512_add_pd(fr, _mm512_mul_pd(spread(r, group.mass), gravity[r]));
                if constexpr (Fields == 2) {
                    // (masked gathers with every lane on: GCC 12's plain gather leaves its
                    // source undefined and warns)
                    const double *external = fields->external + 6 * i;
                    const __m512i offsets = _mm512_load_si512(kExternalOffsets.at[r]);
                    total = _mm512_add_pd(total, _mm512_mask_i64gather_pd(zero, 0xff, offsets, external, 8));
                    tr = _mm512_add_pd(tr, _mm512_mask_i64gather_pd(zero, 0xff, offsets, external + 3, 8));
                }
                fr = _mm512_mask_blend_pd(held, total, zero);
                tr = _mm512_mask_blend_pd(held, tr, zero);
                _mm512_storeu_pd(a.f + at, fr); // without fields, f and t stay as they are
                _mm512_storeu_pd(a.t + at, tr);
            }
            __m512d vr = _mm512_loadu_pd(a.v + at), wr = _mm512_loadu_pd(a.w + at);
            if constexpr (Kick) {
                vr = _mm512_add_pd(vr, _mm512_mul_pd(kick, fr));
                wr = _mm512_add_pd(wr, _mm512_mul_pd(spin_kick, tr));
                _mm512_storeu_pd(a.v + at, vr);
                _mm512_storeu_pd(a.w + at, wr);
            }
            // next_drift_sq(): (dtv vk)^2 per value, plus vk 0 + wk 0, which is zero
            // (and leaves the square as it is) unless a value is not finite
            const __m512d vk = _mm512_add_pd(vr, _mm512_mul_pd(kick, fr));
            const __m512d wk = _mm512_add_pd(wr, _mm512_mul_pd(spin_kick, tr));
            const __m512d step = _mm512_mul_pd(dtv, vk);
            lo[r] = _mm512_mask_min_pd(lo[r], 0xff, lo[r], step); // as the scalar loop's extremes
            hi[r] = _mm512_mask_max_pd(hi[r], 0xff, hi[r], step);
            const __m512d poison = _mm512_add_pd(_mm512_mul_pd(vk, zero), _mm512_mul_pd(wk, zero));
            drift_sq[r] = _mm512_add_pd(_mm512_mul_pd(step, step), poison);
        }
        __m512d drift = _mm512_add_pd(_mm512_add_pd(component(drift_sq, 0), component(drift_sq, 1)),
                                      component(drift_sq, 2));
        drift = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(drift, drift, _CMP_UNORD_Q), drift, huge);
        count += size_t(__builtin_popcount(unsigned(__mmask8(~_mm512_cmp_pd_mask(drift, bound, _CMP_LE_OQ)))));
        largest = _mm512_mask_max_pd(largest, 0xff, largest, drift);
    }
    double lanes[8];
    _mm512_storeu_pd(lanes, largest);
    most = std::max(most, *std::max_element(lanes, lanes + 8));
    next.far += count;
    widen(next, lo, hi);
    return i;
}
#endif

// A pass over [begin, end): the AVX-512 groups where the CPU has them, then the scalar
// loop on the rest.
template <bool Held>
[[gnu::always_inline]] inline Displacements kick_drift_all(const VerletArrays &a, size_t begin, size_t end,
                                                           const double *held, double trigger) {
#if defined(GRAN_KICK_AVX512)
    if (__builtin_cpu_supports("avx512f")) {
        Displacements moved;
        const size_t rest = kick_drift_groups<Held>(a, begin, end, held, trigger, moved);
        moved.merge(kick_drift_runs<Held>(a, rest, end, held, trigger));
        return moved;
    }
#endif
    return kick_drift_runs<Held>(a, begin, end, held, trigger);
}

template <int Fields, bool Kick = true>
[[gnu::always_inline]] inline double kick_all(const VerletArrays &a, const FieldForces *fields, size_t begin,
                                              size_t end, double limit, Displacements &next) {
#if defined(GRAN_KICK_AVX512)
    if (__builtin_cpu_supports("avx512f")) {
        double most = 0.0;
        const size_t rest = kick_groups<Fields, Kick>(a, fields, begin, end, limit, next, most);
        return std::max(most, kick_runs<Fields, Kick>(a, fields, rest, end, limit, next));
    }
#endif
    return kick_runs<Fields, Kick>(a, fields, begin, end, limit, next);
}

} // namespace

GRAN_CLONES Displacements kick_drift_lanes(const VerletArrays &a, size_t begin, size_t end, const double *held,
                                           double trigger) {
    const FloatingPointHeld environment;
    return held ? kick_drift_all<true>(a, begin, end, held, trigger)
                : kick_drift_all<false>(a, begin, end, held, trigger);
}

GRAN_CLONES double kick_lanes(const VerletArrays &a, const FieldForces *fields, size_t begin, size_t end,
                              double limit, Displacements &next) {
    const FloatingPointHeld environment;
    if (!fields) return kick_all<0>(a, fields, begin, end, limit, next);
    if (!fields->external) return kick_all<1>(a, fields, begin, end, limit, next);
    return kick_all<2>(a, fields, begin, end, limit, next);
}

GRAN_CLONES double next_drift_lanes(const VerletArrays &a, size_t begin, size_t end, double limit,
                                    Displacements &next) {
    const FloatingPointHeld environment;
    return kick_all<0, false>(a, nullptr, begin, end, limit, next);
}

GRAN_CLONES bool all_equal(const double *values, size_t n) {
    const FloatingPointHeld environment;
    size_t differ = 0; // (a count rather than a search for the first, so that it runs in lanes)
    for (size_t i = 0; i < n; ++i) differ += values[i] != values[0];
    return differ == 0;
}

namespace {

// search_lanes() cell by cell. A cell lists its particles in storage order, so its
// candidates j > i are those from its end down to the first j <= i. Each candidate is
// written, and the row grows by whether it is kept: a branch on that mispredicted often
// (1 candidate in 4 is kept), and the build took 20% longer.
size_t search_cells(const SearchBins &b, const SearchRow &row, const double (*shift)[3], uint32_t *out,
                    size_t &touching) {
    size_t kept = 0, touch = 0;
    for (size_t c = 0; c < row.ranges; ++c) {
        const uint32_t code = row.code[c];
        const double *sh = shift[code];
        for (uint32_t k = row.last[c]; k > row.first[c] && b.index[k - 1] > row.i; --k) {
            const uint32_t j = b.index[k - 1];
            const double radsum = row.radius + b.radius[j];
            const double cut = radsum + row.skin;
            const double d0 = row.xi[0] - (b.x[k - 1] + sh[0]), d1 = row.xi[1] - (b.y[k - 1] + sh[1]),
                         d2 = row.xi[2] - (b.z[k - 1] + sh[2]);
            const double rsq = d0 * d0 + d1 * d1 + d2 * d2;
            const bool listed = !(row.frozen && b.frozen[j]);
            out[kept] = j | (code << 27);
            kept += listed & (rsq < cut * cut);
            touch += listed & (rsq < radsum * radsum);
        }
    }
    touching = touch;
    return kept;
}

#if defined(GRAN_KICK_AVX512)
// search_lanes() 8 candidates at a time, over ranges that may span several cells: the
// lanes past a range's end are masked off, the partners kept are packed to the front of
// a register and stored together.
[[gnu::target("avx512f")]] size_t search_strips(const SearchBins &b, const SearchRow &row,
                                                const double (*shift)[3], uint32_t *out, size_t &touching) {
    const __m512d xi0 = _mm512_set1_pd(row.xi[0]), xi1 = _mm512_set1_pd(row.xi[1]), xi2 = _mm512_set1_pd(row.xi[2]);
    const __m512d radi = _mm512_set1_pd(row.radius), skin = _mm512_set1_pd(row.skin);
    const __m512i i = _mm512_set1_epi64(int64_t(row.i));
    size_t kept = 0, touch = 0;
    for (size_t c = 0; c < row.ranges; ++c) {
        const double *sh = shift[row.code[c]];
        const __m512d s0 = _mm512_set1_pd(sh[0]), s1 = _mm512_set1_pd(sh[1]), s2 = _mm512_set1_pd(sh[2]);
        const __m512i code = _mm512_set1_epi64(int64_t(row.code[c]) << 27);
        for (size_t k = row.first[c]; k < row.last[c]; k += 8) {
            const size_t left = row.last[c] - k;
            const __mmask8 in = left >= 8 ? __mmask8(0xff) : __mmask8((1u << left) - 1);
            const __m512i index = _mm512_maskz_loadu_epi32(__mmask16(in), b.index + k);
            const __m512i j = _mm512_maskz_cvtepu32_epi64(
                in, _mm512_mask_extracti64x4_epi64(_mm256_setzero_si256(), 0xf, index, 0));
            const __m512d d0 = _mm512_sub_pd(xi0, _mm512_add_pd(_mm512_maskz_loadu_pd(in, b.x + k), s0));
            const __m512d d1 = _mm512_sub_pd(xi1, _mm512_add_pd(_mm512_maskz_loadu_pd(in, b.y + k), s1));
            const __m512d d2 = _mm512_sub_pd(xi2, _mm512_add_pd(_mm512_maskz_loadu_pd(in, b.z + k), s2));
            const __m512d rsq =
                _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d0, d0), _mm512_mul_pd(d1, d1)), _mm512_mul_pd(d2, d2));
            const __m512d radsum = _mm512_add_pd(radi, _mm512_mask_i64gather_pd(_mm512_setzero_pd(), in, j, b.radius, 8));
            const __m512d cut = _mm512_add_pd(radsum, skin);
            __mmask8 keep = in & _mm512_cmpgt_epu64_mask(j, i) & _mm512_cmp_pd_mask(rsq, _mm512_mul_pd(cut, cut), _CMP_LT_OQ);
            if (row.frozen) // (frozen rows come together, at a frozen base: the branch predicts well)
                for (size_t l = 0; l < 8 && l < left; ++l)
                    if (b.frozen[b.index[k + l]]) keep &= __mmask8(~(1u << l));
            const __mmask8 touches = keep & _mm512_cmp_pd_mask(rsq, _mm512_mul_pd(radsum, radsum), _CMP_LT_OQ);
            const __m512i packed = _mm512_maskz_compress_epi64(keep, _mm512_or_si512(j, code));
            _mm256_storeu_si256(reinterpret_cast<__m256i *>(out + kept), _mm512_maskz_cvtepi64_epi32(0xff, packed));
            kept += size_t(__builtin_popcount(keep));
            touch += size_t(__builtin_popcount(touches));
        }
    }
    touching = touch;
    return kept;
}
#endif

} // namespace

bool search_in_strips() {
#if defined(GRAN_KICK_AVX512)
    return __builtin_cpu_supports("avx512f");
#else
    return false;
#endif
}

size_t search_lanes(const SearchBins &bins, const SearchRow &row, const double (*shift)[3], uint32_t *out,
                    size_t &touching) {
#if defined(GRAN_KICK_AVX512)
    if (search_in_strips()) return search_strips(bins, row, shift, out, touching);
#endif
    return search_cells(bins, row, shift, out, touching);
}

} // namespace gran
