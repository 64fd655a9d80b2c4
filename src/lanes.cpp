// The vector-lane loops of lanes.hpp. Each is compiled once per instruction set
// (target_clones); the dynamic loader picks the best one the CPU has.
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

// Fields: 0 none, 1 gravity, 2 gravity and external forces.
template <int Fields>
[[gnu::always_inline]] inline double kick_runs(const VerletArrays &a, const FieldForces *fields, size_t begin,
                                               size_t end, double limit, size_t &over) {
    double *__restrict v = a.v, *__restrict w = a.w, *__restrict f = a.f, *__restrict t = a.t;
    const double dtv = a.dtv;
    double most[4] = {0.0, 0.0, 0.0, 0.0};
    size_t count = 0;
    for (size_t first = begin; first < end; first += kRun) {
        const size_t n = end - first < kRun ? end - first : kRun;
        double dtfm[kRun], dtirotate[kRun], drift[kRun];
        kick_factors(a, first, n, dtfm, dtirotate);
        GRAN_INDEPENDENT
        for (size_t l = 0; l < n; ++l) {
            const size_t i = first + l;
            // each value read once and written once, which the vectorizer needs
            double fi[3] = {f[3 * i], f[3 * i + 1], f[3 * i + 2]}, ti[3] = {t[3 * i], t[3 * i + 1], t[3 * i + 2]};
            if constexpr (Fields != 0) fields->apply<Fields == 2>(i, fi, ti);
            double vi[3], wi[3];
            each_axis([&](int k) {
                vi[k] = v[3 * i + k] + dtfm[l] * fi[k];
                wi[k] = w[3 * i + k] + dtirotate[l] * ti[k];
                f[3 * i + k] = fi[k];
                t[3 * i + k] = ti[k];
                v[3 * i + k] = vi[k];
                w[3 * i + k] = wi[k];
            });
            drift[l] = next_drift_sq(vi, wi, fi, ti, dtfm[l], dtirotate[l], dtv);
            count += !(drift[l] <= limit);
        }
        // four running maxima, so that each waits for the one four particles back (drift
        // is never NaN, and the largest is the same whichever way it is found)
        for (size_t l = 0; l < n; ++l) most[l % 4] = most[l % 4] < drift[l] ? drift[l] : most[l % 4];
    }
    over = count;
    return std::max(std::max(most[0], most[1]), std::max(most[2], most[3]));
}

} // namespace

GRAN_CLONES Displacements kick_drift_lanes(const VerletArrays &a, size_t begin, size_t end, const double *held,
                                           double trigger) {
    const FloatingPointHeld environment;
    return held ? kick_drift_runs<true>(a, begin, end, held, trigger)
                : kick_drift_runs<false>(a, begin, end, held, trigger);
}

GRAN_CLONES double kick_lanes(const VerletArrays &a, const FieldForces *fields, size_t begin, size_t end,
                              double limit, size_t &over) {
    const FloatingPointHeld environment;
    if (!fields) return kick_runs<0>(a, fields, begin, end, limit, over);
    if (!fields->external) return kick_runs<1>(a, fields, begin, end, limit, over);
    return kick_runs<2>(a, fields, begin, end, limit, over);
}

} // namespace gran
