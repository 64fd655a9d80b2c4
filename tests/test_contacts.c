/* Contact records, contact history, the pressure tensor, external forces and the
 * post-force callback.
 *
 * The contact records are checked against what they must add up to (the particles'
 * forces and torques, from gran_get_forces() and gran_get_torques()), against geometry
 * computed here from the positions (overlap, normal, which pairs touch at all), and
 * against the contact law term by term (spring, dashpot, Coulomb). The pressure tensor is
 * checked against the closed-form virial of a compressed simple cubic lattice, the kinetic
 * tensor of a gas, and LAMMPS's `compute pressure`. External forces are checked against
 * gravity, which is the same force by another route, and against free motion. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <unistd.h>

/* ---- small helpers --------------------------------------------------------------------- */

static uint64_t rng_state;
static double uniform(void) { return splitmix_uniform(&rng_state); }

static double symmetric(double scale) { return scale * (2.0 * uniform() - 1.0); }

static void cross3(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* |a - b| for 3-vectors. */
static double dist3(const double *a, const double *b) {
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return norm3(d);
}

static double max_abs(const double *a, size_t count) {
    double m = 0.0;
    for (size_t k = 0; k < count; ++k) m = fmax(m, fabs(a[k]));
    return m;
}

/* Largest |a - b| over count values, relative to the largest |b|. */
static double max_rel_diff(const double *a, const double *b, size_t count) {
    double diff = 0.0;
    for (size_t k = 0; k < count; ++k) diff = fmax(diff, fabs(a[k] - b[k]));
    const double scale = max_abs(b, count);
    return scale > 0.0 ? diff / scale : diff;
}

typedef struct {
    double lo[3], hi[3];
    int periodic[3];
} box;

/* x_i - x_j at the nearest periodic image. */
static void separation(const box *b, const double *xi, const double *xj, double del[3]) {
    for (int d = 0; d < 3; ++d) {
        del[d] = xi[d] - xj[d];
        if (b->periodic[d]) {
            const double len = b->hi[d] - b->lo[d];
            del[d] -= len * round(del[d] / len);
        }
    }
}

/* The model factor f of the contact law; reff and dist are Ri Rj/(Ri + Rj) and Ri + Rj for
 * a pair, Ri and 2 Ri for a wall (header, "Walls"). */
static double model_factor(gran_model model, double delta, double reff, double dist) {
    if (model == GRAN_HERTZ_HISTORY) return sqrt(delta * reff);
    if (model == GRAN_HERTZIAN) return sqrt(delta / dist);
    return 1.0;
}

static gran_contact *fetch_contacts(const gran_system *sys, size_t *count) {
    assert_ok(gran_get_contacts(sys, NULL, 0, count), sys);
    gran_contact *c = calloc(*count ? *count : 1, sizeof *c);
    size_t again = 0;
    assert_ok(gran_get_contacts(sys, c, *count, &again), sys);
    assert_int_equal(again, *count);
    return c;
}

static const gran_model MODELS[4] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY,
                                     GRAN_HERTZIAN};

/* ---- the dense scene ------------------------------------------------------------------- */

/* 144 polydisperse spheres on a jittered 6 x 6 x 4 lattice, closer than their diameters,
 * squeezed between a floor (wall 0, z = 0) and a ceiling (wall 1, z = 3.9) in a box
 * periodic in x and y, under gravity tilted along x, moving and spinning fast enough that
 * many contacts slide. */
enum { DX = 6, DY = 6, DZ = 4, NDENSE = DX * DY * DZ, FLOOR = 0, CEILING = 1 };
static const box DENSE_BOX = {{0.0, 0.0, 0.0}, {6.0, 6.0, 12.0}, {1, 1, 0}};
static const double DENSE_G[3] = {0.2, 0.0, -1.0};
static const double CEILING_Z = 3.9;
/* m >= 0.38 (r 0.45, density 1), so tc >= pi / sqrt(kn / 0.19 - gamma_n^2 / 4) = 97 dt */
static const double DENSE_DT = 1e-4, DENSE_KN = 2e4, DENSE_GAMMA = 20.0, DENSE_XMU = 0.3;

/* Deterministic: every call builds the same system. With fext and text non-NULL, random
 * external forces and torques (3 NDENSE values each) are drawn, held on the system and
 * returned. */
static gran_system *make_dense(gran_model model, double *fext, double *text) {
    gran_system *sys = make_system(DENSE_BOX.lo, DENSE_BOX.hi, DENSE_BOX.periodic, DENSE_DT,
                                   model, DENSE_KN, DENSE_GAMMA, DENSE_XMU, 1);
    double x[3 * NDENSE], v[3 * NDENSE], w[3 * NDENSE], r[NDENSE], rho[NDENSE];
    rng_state = 2024;
    for (size_t i = 0; i < NDENSE; ++i) {
        const size_t c[3] = {i % DX, (i / DX) % DY, i / (DX * DY)};
        x[3 * i] = c[0] + 0.5 + symmetric(0.05);
        x[3 * i + 1] = c[1] + 0.5 + symmetric(0.05);
        x[3 * i + 2] = 0.5 + 0.97 * c[2] + symmetric(0.05);
        for (int d = 0; d < 3; ++d) {
            v[3 * i + d] = symmetric(0.5);
            w[3 * i + d] = symmetric(4.0);
        }
        r[i] = 0.45 + 0.1 * uniform();
        rho[i] = 1.0 + 0.5 * uniform();
    }
    assert_ok(gran_add_particles(sys, NDENSE, x, v, w, r, rho, NULL), sys);
    assert_ok(gran_set_gravity(sys, DENSE_G), sys);
    int id = -1;
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, &id), sys);
    assert_int_equal(id, FLOOR);
    assert_ok(gran_add_wall_plane(sys, 2, CEILING_Z, -1, &id), sys);
    assert_int_equal(id, CEILING);
    if (fext && text) {
        for (size_t k = 0; k < 3 * NDENSE; ++k) {
            fext[k] = symmetric(0.5);
            text[k] = symmetric(0.05);
        }
        assert_ok(gran_set_external(sys, fext, text, NDENSE), sys);
    }
    return sys;
}

static int dense_steps(void) { return test_quick() ? 60 : 300; }

/* The overlap and normal a wall contact must have: plane z = zw, particles on side s. */
static double wall_geometry(int wall, const double *xi, double ri, double normal[3]) {
    const double zw = wall == FLOOR ? 0.0 : CEILING_Z, side = wall == FLOOR ? 1.0 : -1.0;
    normal[0] = normal[1] = 0.0;
    normal[2] = side;
    return ri - side * (xi[2] - zw);
}

/* ---- contact records ------------------------------------------------------------------- */

typedef struct {
    size_t pairs, walls, sliding_pairs, sliding_walls;
    double max_force;
} record_stats;

/* Every record against geometry and the contact law. Tolerances are rounding: lengths
 * are O(1), so 1e-12 absolute on overlaps and normals is ~1e4 ulps, and force parts are
 * compared relative to the largest part of the same record. */
static record_stats check_records(gran_model model, const gran_contact *c, size_t count,
                                  const double *x, const double *r) {
    record_stats st;
    memset(&st, 0, sizeof st);
    for (size_t k = 0; k < count; ++k) {
        const gran_contact *ck = &c[k];
        assert_true(ck->kind == GRAN_CONTACT_PARTICLE || ck->kind == GRAN_CONTACT_WALL);
        assert_true(ck->sliding == 0 || ck->sliding == 1);
        /* ordered by (kind, i, j), pairs with i < j */
        if (k > 0) {
            const gran_contact *p = &c[k - 1];
            const int after = ck->kind > p->kind ||
                              (ck->kind == p->kind &&
                               (ck->i > p->i || (ck->i == p->i && ck->j > p->j)));
            if (!after)
                fail_msg("record %zu (%d, %lld, %lld) is not after (%d, %lld, %lld)", k,
                         ck->kind, (long long)ck->i, (long long)ck->j, p->kind,
                         (long long)p->i, (long long)p->j);
        }
        assert_true(ck->i >= 0 && ck->i < NDENSE);
        const double *xi = &x[3 * ck->i];
        const double ri = r[ck->i];
        double n[3], delta, reff, dist, rj = 0.0;
        if (ck->kind == GRAN_CONTACT_PARTICLE) {
            assert_true(ck->j > ck->i && ck->j < NDENSE);
            rj = r[ck->j];
            double del[3];
            separation(&DENSE_BOX, xi, &x[3 * ck->j], del);
            const double rr = norm3(del);
            for (int d = 0; d < 3; ++d) n[d] = del[d] / rr;
            delta = ri + rj - rr;
            reff = ri * rj / (ri + rj);
            dist = ri + rj;
            ++st.pairs;
            st.sliding_pairs += (size_t)ck->sliding;
        } else {
            assert_true(ck->j == FLOOR || ck->j == CEILING);
            delta = wall_geometry((int)ck->j, xi, ri, n);
            reff = ri;
            dist = 2.0 * ri;
            ++st.walls;
            st.sliding_walls += (size_t)ck->sliding;
        }
        assert_true(ck->overlap > 0.0);
        if (!(fabs(ck->overlap - delta) <= 1e-12))
            fail_msg("record %zu: overlap %.17g, geometry gives %.17g", k, ck->overlap, delta);
        if (!(dist3(ck->normal, n) <= 1e-12 && fabs(norm3(ck->normal) - 1.0) <= 1e-14))
            fail_msg("record %zu: normal (%.17g %.17g %.17g), geometry gives (%g %g %g)", k,
                     ck->normal[0], ck->normal[1], ck->normal[2], n[0], n[1], n[2]);

        double fnormal[3], ftan[3], sum[3], expect_ne[3];
        const double f = model_factor(model, ck->overlap, reff, dist);
        for (int d = 0; d < 3; ++d) {
            fnormal[d] = ck->normal_elastic[d] + ck->normal_damping[d];
            ftan[d] = ck->tangential_elastic[d] + ck->tangential_damping[d];
            sum[d] = fnormal[d] + ftan[d];
            expect_ne[d] = f * DENSE_KN * ck->overlap * ck->normal[d];
        }
        const double parts = fmax(fmax(norm3(ck->normal_elastic), norm3(ck->normal_damping)),
                                  fmax(norm3(ck->tangential_elastic),
                                       norm3(ck->tangential_damping)));
        st.max_force = fmax(st.max_force, norm3(ck->force));
        if (!(dist3(ck->force, sum) <= 1e-12 * parts))
            fail_msg("record %zu: force differs from the sum of its parts by %.3g (parts %.3g)",
                     k, dist3(ck->force, sum), parts);
        /* spring: f kn delta n, as the law is written */
        if (!(dist3(ck->normal_elastic, expect_ne) <= 1e-12 * norm3(expect_ne)))
            fail_msg("record %zu: normal_elastic %.17g, f kn delta = %.17g", k,
                     norm3(ck->normal_elastic), norm3(expect_ne));
        /* normal parts along n, tangential parts across it */
        assert_true(fabs(fabs(dot3(ck->normal_damping, ck->normal)) -
                         norm3(ck->normal_damping)) <= 1e-12 * parts);
        assert_true(fabs(dot3(ck->tangential_elastic, ck->normal)) <= 1e-12 * parts);
        assert_true(fabs(dot3(ck->tangential_damping, ck->normal)) <= 1e-12 * parts);
        if (model == GRAN_HOOKE) {
            /* no history: no spring, the dashpot is all of Ft */
            const double zero[3] = {0.0, 0.0, 0.0};
            assert_memory_equal(ck->tangential_elastic, zero, sizeof zero);
            assert_memory_equal(ck->shear, zero, sizeof zero);
        }
        /* Coulomb: |Ft| <= xmu |Fn|, with equality where the contact slides */
        const double cap = DENSE_XMU * norm3(fnormal), ft = norm3(ftan);
        if (!(ft <= cap + 1e-12 * parts))
            fail_msg("record %zu: |Ft| = %.17g exceeds xmu |Fn| = %.17g", k, ft, cap);
        if (ck->sliding && !(fabs(ft - cap) <= 1e-12 * parts))
            fail_msg("record %zu slides but |Ft| = %.17g, xmu |Fn| = %.17g", k, ft, cap);
        /* torques: -Ri n x Ft on i, -Rj n x Ft on j, none on a wall */
        double nxf[3];
        cross3(ck->normal, ftan, nxf);
        for (int d = 0; d < 3; ++d) {
            assert_true(fabs(ck->torque_i[d] + ri * nxf[d]) <= 1e-12 * parts);
            assert_true(fabs(ck->torque_j[d] + rj * nxf[d]) <= 1e-12 * parts);
        }
    }
    return st;
}

/* Brute force over all pairs and walls: how many touch, from the positions alone. */
static void count_touching(const double *x, const double *r, size_t *pairs, size_t *walls) {
    *pairs = *walls = 0;
    for (size_t i = 0; i < NDENSE; ++i) {
        double n[3];
        for (int w = FLOOR; w <= CEILING; ++w)
            *walls += wall_geometry(w, &x[3 * i], r[i], n) >= 0.0;
        for (size_t j = i + 1; j < NDENSE; ++j) {
            double del[3];
            separation(&DENSE_BOX, &x[3 * i], &x[3 * j], del);
            *pairs += dot3(del, del) < (r[i] + r[j]) * (r[i] + r[j]);
        }
    }
}

/* Tracking evaluates each contact alone (the scalar contact law, with its parts), the
 * untracked pair loop in batches of vector lanes. Both must do the same arithmetic: the
 * state after a dense run, with sliding contacts, a frozen particle, walls, external
 * forces, limit_damping and a tangential law of its own, must be bitwise the same. */
static void test_tracking_changes_nothing(void **state) {
    (void)state;
    for (int m = 0; m < 4; ++m)
        for (int variant = 0; variant < 2; ++variant) {
            double x[2][3 * NDENSE], v[2][3 * NDENSE], w[2][3 * NDENSE], f[2][3 * NDENSE], t[2][3 * NDENSE];
            for (int tracked = 0; tracked < 2; ++tracked) {
                double fext[3 * NDENSE], text[3 * NDENSE];
                gran_system *sys = make_dense(MODELS[m], fext, text);
                assert_ok(gran_set_frozen(sys, 7, 1), sys);
                if (variant) {
                    assert_ok(gran_set_limit_damping(sys, 1), sys);
                    assert_ok(gran_set_tangential(sys, 0.4 * DENSE_KN, 0.3 * DENSE_GAMMA), sys);
                }
                assert_ok(gran_track_contacts(sys, tracked), sys);
                assert_ok(gran_step(sys, dense_steps()), sys);
                assert_ok(gran_get_positions(sys, x[tracked], NDENSE), sys);
                assert_ok(gran_get_velocities(sys, v[tracked], NDENSE), sys);
                assert_ok(gran_get_omegas(sys, w[tracked], NDENSE), sys);
                assert_ok(gran_get_forces(sys, f[tracked], NDENSE), sys);
                assert_ok(gran_get_torques(sys, t[tracked], NDENSE), sys);
                assert_true(gran_contact_count(sys) > NDENSE);
                gran_destroy(sys);
            }
            assert_memory_equal(x[0], x[1], sizeof x[0]);
            assert_memory_equal(v[0], v[1], sizeof v[0]);
            assert_memory_equal(w[0], w[1], sizeof w[0]);
            assert_memory_equal(f[0], f[1], sizeof f[0]);
            assert_memory_equal(t[0], t[1], sizeof t[0]);
        }
}

/* Forces and torques rebuilt from the records plus gravity m g and the external force
 * must be those gran_get_forces() and gran_get_torques() report. Each particle sums about
 * ten contacts, so the order of summation changes the result by ~10 ulps of the largest
 * contact force; 1e-12 of it is the bar. */
static void test_records_add_up_to_forces(void **state) {
    (void)state;
    for (int m = 0; m < 4; ++m) {
        double fext[3 * NDENSE], text[3 * NDENSE];
        gran_system *sys = make_dense(MODELS[m], fext, text);
        assert_ok(gran_track_contacts(sys, 1), sys);
        assert_ok(gran_step(sys, dense_steps()), sys);

        double x[3 * NDENSE], r[NDENSE], mass[NDENSE], f[3 * NDENSE], t[3 * NDENSE];
        assert_ok(gran_get_positions(sys, x, NDENSE), sys);
        assert_ok(gran_get_radii(sys, r, NDENSE), sys);
        assert_ok(gran_get_masses(sys, mass, NDENSE), sys);
        assert_ok(gran_get_forces(sys, f, NDENSE), sys);
        assert_ok(gran_get_torques(sys, t, NDENSE), sys);
        size_t count = 0;
        gran_contact *c = fetch_contacts(sys, &count);
        const record_stats st = check_records(MODELS[m], c, count, x, r);

        size_t pairs = 0, walls = 0;
        count_touching(x, r, &pairs, &walls);
        assert_int_equal(gran_contact_count(sys), pairs);
        assert_int_equal(st.pairs, pairs);
        assert_int_equal(st.walls, walls);
        assert_int_equal(count, gran_contact_count(sys) + walls);

        double fsum[3 * NDENSE], tsum[3 * NDENSE];
        for (size_t i = 0; i < NDENSE; ++i)
            for (int d = 0; d < 3; ++d) {
                fsum[3 * i + d] = mass[i] * DENSE_G[d] + fext[3 * i + d];
                tsum[3 * i + d] = text[3 * i + d];
            }
        for (size_t k = 0; k < count; ++k)
            for (int d = 0; d < 3; ++d) {
                fsum[3 * c[k].i + d] += c[k].force[d];
                tsum[3 * c[k].i + d] += c[k].torque_i[d];
                if (c[k].kind == GRAN_CONTACT_PARTICLE) {
                    fsum[3 * c[k].j + d] -= c[k].force[d];
                    tsum[3 * c[k].j + d] += c[k].torque_j[d];
                }
            }
        double fdiff = 0.0, tdiff = 0.0, tmax = 0.0;
        for (size_t k = 0; k < 3 * NDENSE; ++k) {
            fdiff = fmax(fdiff, fabs(fsum[k] - f[k]));
            tdiff = fmax(tdiff, fabs(tsum[k] - t[k]));
        }
        for (size_t k = 0; k < count; ++k)
            tmax = fmax(tmax, fmax(norm3(c[k].torque_i), norm3(c[k].torque_j)));
        print_message("%-18s %zu pairs (%zu sliding), %zu wall contacts (%zu sliding); "
                      "force sum off by %.3g of max %.4g, torque sum by %.3g of max %.4g\n",
                      gran_model_name(MODELS[m]), st.pairs, st.sliding_pairs, st.walls,
                      st.sliding_walls, fdiff / st.max_force, st.max_force, tdiff / tmax,
                      tmax);
        /* the scene means something: most particles touch, some contacts slide */
        assert_true(st.pairs > NDENSE && st.walls > DX * DY / 2 && st.sliding_pairs > 0);
        assert_true(fdiff <= 1e-12 * st.max_force);
        assert_true(tdiff <= 1e-12 * tmax);
        free(c);
        gran_destroy(sys);
    }
}

/* In the post-force callback the velocities are those the forces were computed from (the
 * half step), so there the dashpot can be checked: -f meff gamma_n ((vi - vj) . n) n, with
 * meff = mi mj / (mi + mj) for a pair and mi for a wall (at rest). */
typedef struct {
    gran_model model;
    int calls;
    gran_status failed; /* the first getter that failed in the callback, if any */
    size_t checked;
    double worst; /* largest |error| relative to its scale */
} damping_probe;

/* Callbacks assert nothing (a failed assertion would jump out through the library):
 * they record, and the test asserts afterwards. */
static int check_damping(gran_system *sys, void *user) {
    damping_probe *p = user;
    double v[3 * NDENSE], mass[NDENSE], r[NDENSE];
    size_t count = 0;
    ++p->calls;
    gran_status st = gran_get_velocities(sys, v, NDENSE);
    if (st == GRAN_OK) st = gran_get_masses(sys, mass, NDENSE);
    if (st == GRAN_OK) st = gran_get_radii(sys, r, NDENSE);
    if (st == GRAN_OK) st = gran_get_contacts(sys, NULL, 0, &count);
    gran_contact *c = calloc(count + 1, sizeof *c);
    if (st == GRAN_OK) st = gran_get_contacts(sys, c, count, &count);
    if (st != GRAN_OK) {
        if (p->failed == GRAN_OK) p->failed = st;
        free(c);
        return 0;
    }
    for (size_t k = 0; k < count; ++k) {
        const gran_contact *ck = &c[k];
        const int pair = ck->kind == GRAN_CONTACT_PARTICLE;
        const double *vi = &v[3 * ck->i];
        const double zero[3] = {0.0, 0.0, 0.0};
        const double *vj = pair ? &v[3 * ck->j] : zero;
        const double mi = mass[ck->i], mj = pair ? mass[ck->j] : 0.0;
        const double meff = pair ? mi * mj / (mi + mj) : mi;
        const double ri = r[ck->i], rj = pair ? r[ck->j] : 0.0;
        const double f = pair ? model_factor(p->model, ck->overlap, ri * rj / (ri + rj), ri + rj)
                              : model_factor(p->model, ck->overlap, ri, 2.0 * ri);
        const double vr[3] = {vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]};
        const double vn = dot3(vr, ck->normal);
        double expect[3];
        for (int d = 0; d < 3; ++d) expect[d] = -f * meff * DENSE_GAMMA * vn * ck->normal[d];
        const double scale = f * meff * DENSE_GAMMA * norm3(vr);
        if (scale > 0.0) p->worst = fmax(p->worst, dist3(ck->normal_damping, expect) / scale);
        ++p->checked;
    }
    free(c);
    return 0;
}

/* The dashpot is linear in the normal velocity: errors are rounding, 1e-12 of
 * f meff gamma_n |vr| (the largest it could be). */
static void test_records_damping_in_callback(void **state) {
    (void)state;
    for (int m = 0; m < 4; ++m) {
        gran_system *sys = make_dense(MODELS[m], NULL, NULL);
        assert_ok(gran_track_contacts(sys, 1), sys);
        damping_probe p = {MODELS[m], 0, GRAN_OK, 0, 0.0};
        assert_ok(gran_set_post_force_callback(sys, check_damping, &p), sys);
        assert_ok(gran_step(sys, 20), sys);
        assert_int_equal(p.failed, GRAN_OK);
        print_message("%-18s dashpot of %zu records over %d calls: worst relative error %.3g\n",
                      gran_model_name(MODELS[m]), p.checked, p.calls, p.worst);
        assert_int_equal(p.calls, 21);
        assert_true(p.checked > 21 * NDENSE);
        assert_true(p.worst <= 1e-12);
        gran_destroy(sys);
    }
}

/* gran_get_contacts: the count query, capacities, and its preconditions. */
static void test_contacts_capacity_and_state(void **state) {
    (void)state;
    gran_system *sys = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    gran_contact one;
    size_t count = 12345;

    /* tracking off */
    assert_status_msg(gran_get_contacts(sys, NULL, 0, &count), GRAN_ERR_STATE, sys,
                      "gran_track_contacts");
    assert_ok(gran_step(sys, 5), sys);
    assert_status_msg(gran_get_contacts(sys, NULL, 0, &count), GRAN_ERR_STATE, sys,
                      "gran_track_contacts");
    /* turned on, but no force evaluation since */
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_status_msg(gran_get_contacts(sys, NULL, 0, &count), GRAN_ERR_STATE, sys,
                      "force evaluation");
    assert_status_msg(gran_track_contacts(sys, 2), GRAN_ERR_INVALID, sys, "on");
    assert_status_msg(gran_track_contacts(NULL, 1), GRAN_ERR_INVALID, NULL, "NULL");
    assert_ok(gran_step(sys, 5), sys);

    snapshot before = take_snapshot(sys);
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    assert_true(count > 2);
    const size_t total = count;
    gran_contact *c = calloc(total, sizeof *c);
    /* one too few: RANGE, with the count still reported */
    count = 0;
    assert_status_msg(gran_get_contacts(sys, c, total - 1, &count), GRAN_ERR_RANGE, sys,
                      "capacity");
    assert_int_equal(count, total);
    count = 0;
    assert_status_msg(gran_get_contacts(sys, &one, 1, &count), GRAN_ERR_RANGE, sys, "capacity");
    assert_int_equal(count, total);
    assert_status_msg(gran_get_contacts(sys, NULL, 3, &count), GRAN_ERR_INVALID, sys, "out");
    assert_status_msg(gran_get_contacts(sys, c, total, NULL), GRAN_ERR_INVALID, sys, "count");
    assert_status_msg(gran_get_contacts(NULL, c, total, &count), GRAN_ERR_INVALID, NULL, "NULL");
    /* exact and larger capacities succeed */
    assert_ok(gran_get_contacts(sys, c, total, &count), sys);
    assert_int_equal(count, total);
    gran_contact *more = calloc(total + 5, sizeof *more);
    assert_ok(gran_get_contacts(sys, more, total + 5, &count), sys);
    assert_int_equal(count, total);
    assert_memory_equal(c, more, total * sizeof *c);
    assert_unchanged(sys, &before);

    /* turned off: the records go */
    assert_ok(gran_track_contacts(sys, 0), sys);
    assert_status_msg(gran_get_contacts(sys, c, total, &count), GRAN_ERR_STATE, sys,
                      "gran_track_contacts");
    free_snapshot(&before);
    free(c);
    free(more);
    gran_destroy(sys);
}

/* The record layout the header promises: 2 int64, 2 int32, 30 doubles, no padding. */
static void test_contact_layout(void **state) {
    (void)state;
    assert_int_equal(sizeof(gran_contact), 248);
    assert_int_equal(offsetof(gran_contact, kind), 16);
    assert_int_equal(offsetof(gran_contact, overlap), 24);
    assert_int_equal(offsetof(gran_contact, shear), 248 - 24);
}

/* ---- contact history ------------------------------------------------------------------- */

/* The history getters read what the records show, bit for bit, since both are the stored
 * value after the last evaluation; swapping the ids flips the normal and so the sign. */
static void test_history_matches_records(void **state) {
    (void)state;
    for (int m = 1; m < 4; ++m) {
        gran_system *sys = make_dense(MODELS[m], NULL, NULL);
        assert_ok(gran_track_contacts(sys, 1), sys);
        assert_ok(gran_step(sys, dense_steps()), sys);
        size_t count = 0, sliding = 0;
        gran_contact *c = fetch_contacts(sys, &count);
        for (size_t k = 0; k < count; ++k) {
            double s[3], back[3];
            if (c[k].kind == GRAN_CONTACT_PARTICLE) {
                assert_ok(gran_get_contact_history(sys, c[k].i, c[k].j, s), sys);
                assert_memory_equal(s, c[k].shear, sizeof s);
                assert_ok(gran_get_contact_history(sys, c[k].j, c[k].i, back), sys);
                for (int d = 0; d < 3; ++d) assert_true(back[d] == -s[d]);
                sliding += (size_t)c[k].sliding;
            } else {
                assert_ok(gran_get_wall_contact_history(sys, c[k].i, (int)c[k].j, s), sys);
                assert_memory_equal(s, c[k].shear, sizeof s);
            }
        }
        assert_true(sliding > 0);
        /* particle 0 is in the bottom layer, NDENSE - 1 in the top: never in contact */
        double s[3] = {1, 1, 1};
        assert_ok(gran_get_contact_history(sys, 0, NDENSE - 1, s), sys);
        assert_true(s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0);
        /* a top-layer particle is far from the floor */
        s[0] = s[1] = s[2] = 1.0;
        assert_ok(gran_get_wall_contact_history(sys, NDENSE - 1, FLOOR, s), sys);
        assert_true(s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0);
        free(c);
        gran_destroy(sys);
    }
}

/* Every bad history argument: status, message, and no change (the history read back and
 * the particles). */
static void test_history_bad_input(void **state) {
    (void)state;
    gran_system *sys = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_step(sys, 20), sys);
    size_t count = 0;
    gran_contact *c = fetch_contacts(sys, &count);
    const int64_t i = c[0].i, j = c[0].j; /* a touching pair */
    size_t w = 0;
    while (c[w].kind != GRAN_CONTACT_WALL) ++w;
    const int64_t pw = c[w].i;
    const int wall = (int)c[w].j;
    double s_pair[3], s_wall[3], s[3];
    const double good[3] = {1e-3, 0.0, 0.0}, bad[3] = {0.0, NAN, 0.0}, inf[3] = {0, 0, INFINITY};
    assert_ok(gran_get_contact_history(sys, i, j, s_pair), sys);
    assert_ok(gran_get_wall_contact_history(sys, pw, wall, s_wall), sys);
    snapshot before = take_snapshot(sys);

    /* with two particle ids, the message must say which one is wrong */
    assert_status_msg(gran_get_contact_history(sys, i, i, s), GRAN_ERR_INVALID, sys, "j = ");
    assert_status_msg(gran_get_contact_history(sys, i, NDENSE, s), GRAN_ERR_RANGE, sys, "j = ");
    assert_status_msg(gran_get_contact_history(sys, -1, j, s), GRAN_ERR_RANGE, sys, "i = ");
    assert_status_msg(gran_get_contact_history(sys, i, j, NULL), GRAN_ERR_INVALID, sys, "shear");
    assert_status_msg(gran_get_contact_history(NULL, i, j, s), GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_set_contact_history(sys, i, i, good), GRAN_ERR_INVALID, sys, "j = ");
    assert_status_msg(gran_set_contact_history(sys, i, NDENSE + 7, good), GRAN_ERR_RANGE, sys,
                      "j = ");
    assert_status_msg(gran_set_contact_history(sys, i, j, bad), GRAN_ERR_INVALID, sys,
                      "shear[1]");
    assert_status_msg(gran_set_contact_history(sys, i, j, inf), GRAN_ERR_INVALID, sys,
                      "shear[2]");
    assert_status_msg(gran_set_contact_history(sys, i, j, NULL), GRAN_ERR_INVALID, sys, "shear");
    assert_status_msg(gran_set_contact_history(NULL, i, j, good), GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_get_wall_contact_history(sys, pw, 2, s), GRAN_ERR_RANGE, sys,
                      "wall has id 2");
    assert_status_msg(gran_get_wall_contact_history(sys, NDENSE, wall, s), GRAN_ERR_RANGE, sys,
                      "particle has id 144");
    assert_status_msg(gran_get_wall_contact_history(sys, pw, wall, NULL), GRAN_ERR_INVALID, sys,
                      "shear");
    assert_status_msg(gran_set_wall_contact_history(sys, pw, -1, good), GRAN_ERR_RANGE, sys,
                      "wall has id -1");
    assert_status_msg(gran_set_wall_contact_history(sys, -3, wall, good), GRAN_ERR_RANGE, sys,
                      "particle has id -3");
    assert_status_msg(gran_set_wall_contact_history(sys, pw, wall, bad), GRAN_ERR_INVALID, sys,
                      "shear[1]");
    assert_status_msg(gran_set_wall_contact_history(sys, pw, wall, NULL), GRAN_ERR_INVALID, sys,
                      "shear");
    assert_unchanged(sys, &before);
    assert_ok(gran_get_contact_history(sys, i, j, s), sys);
    assert_memory_equal(s, s_pair, sizeof s);
    assert_ok(gran_get_wall_contact_history(sys, pw, wall, s), sys);
    assert_memory_equal(s, s_wall, sizeof s);
    free_snapshot(&before);
    free(c);
    gran_destroy(sys);

    /* gran/hooke keeps no history to set; a wall with its own gran/hooke law neither */
    sys = make_dense(GRAN_HOOKE, NULL, NULL);
    before = take_snapshot(sys);
    assert_status_msg(gran_set_contact_history(sys, i, j, good), GRAN_ERR_STATE, sys,
                      "history");
    assert_status_msg(gran_set_wall_contact_history(sys, pw, wall, good), GRAN_ERR_STATE, sys,
                      "history");
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    gran_destroy(sys);
}

/* Carrying history to a fresh system. A runs N steps; B, built identically, takes A's
 * positions, velocities and spins and every pair and wall history; C takes the state
 * only. B's setters make its next step begin with a setup evaluation (forces at the
 * full-step velocities, history not advanced), which an uninterrupted A would not do, so
 * A is given the same setup with a no-op setter. From there A and B hold the same
 * positions, velocities, spins and histories and are stepped with the same arithmetic:
 * results do not depend on how the state was reached (as n x gran_step(s, 1) =
 * gran_step(s, n)), so positions, velocities and spins must agree bit for bit after M
 * steps. (Images are not compared: B was given wrapped positions.) C lacks the tangential
 * springs and differs at first order in them: by far more than 1e-6. */
static void max_state_diff(gran_system *a, gran_system *b, double out[3]) {
    snapshot sa = take_snapshot(a), sb = take_snapshot(b);
    out[0] = max_rel_diff(sb.x, sa.x, 3 * sa.n);
    out[1] = max_rel_diff(sb.v, sa.v, 3 * sa.n);
    out[2] = max_rel_diff(sb.omega, sa.omega, 3 * sa.n);
    free_snapshot(&sa);
    free_snapshot(&sb);
}

static void copy_state(gran_system *from, gran_system *to) {
    snapshot s = take_snapshot(from);
    assert_ok(gran_set_positions(to, s.x, s.n), to);
    assert_ok(gran_set_velocities(to, s.v, s.n), to);
    assert_ok(gran_set_omegas(to, s.omega, s.n), to);
    free_snapshot(&s);
}

static void test_history_carried_to_new_system(void **state) {
    (void)state;
    const int n_steps = dense_steps(), m_steps = test_quick() ? 50 : 200;
    for (int m = 1; m < 4; ++m) {
        gran_system *a = make_dense(MODELS[m], NULL, NULL);
        assert_ok(gran_track_contacts(a, 1), a);
        assert_ok(gran_step(a, n_steps), a);
        gran_system *b = make_dense(MODELS[m], NULL, NULL);
        gran_system *c = make_dense(MODELS[m], NULL, NULL);
        copy_state(a, b);
        copy_state(a, c);
        size_t count = 0, carried = 0;
        gran_contact *rec = fetch_contacts(a, &count);
        for (size_t k = 0; k < count; ++k) {
            if (rec[k].kind == GRAN_CONTACT_PARTICLE)
                assert_ok(gran_set_contact_history(b, rec[k].i, rec[k].j, rec[k].shear), b);
            else
                assert_ok(gran_set_wall_contact_history(b, rec[k].i, (int)rec[k].j,
                                                        rec[k].shear), b);
            carried += norm3(rec[k].shear) > 0.0;
        }
        assert_ok(gran_set_timestep(a, DENSE_DT), a); /* the setup B gets */
        assert_ok(gran_step(a, m_steps), a);
        assert_ok(gran_step(b, m_steps), b);
        assert_ok(gran_step(c, m_steps), c);
        double with[3], without[3];
        max_state_diff(a, b, with);
        max_state_diff(a, c, without);
        print_message("%-18s %zu histories carried; after %d more steps, relative difference "
                      "with history x %.3g v %.3g omega %.3g, without x %.3g v %.3g omega %.3g\n",
                      gran_model_name(MODELS[m]), carried, m_steps, with[0], with[1], with[2],
                      without[0], without[1], without[2]);
        assert_true(carried > NDENSE);
        for (int q = 0; q < 3; ++q) assert_true(with[q] == 0.0);
        assert_true(without[1] > 1e-6 && without[2] > 1e-6);
        free(rec);
        gran_destroy(a);
        gran_destroy(b);
        gran_destroy(c);
    }
}

/* ---- stress ------------------------------------------------------------------------------ */

/* A fully periodic cubic lattice of n^3 spheres of spacing a, with jittered positions,
 * radii uniform in [rmin, rmax], random velocities and spins of the given size. */
typedef struct {
    size_t n;
    box b;
    double x[3 * 216], v[3 * 216], w[3 * 216], r[216], rho[216];
} lattice;

static void fill_lattice(lattice *l, int cells, double a, double jitter, double rmin,
                         double rmax, double speed) {
    assert_true(cells * cells * cells <= 216);
    l->n = (size_t)(cells * cells * cells);
    for (int d = 0; d < 3; ++d) {
        l->b.lo[d] = 0.0;
        l->b.hi[d] = cells * a;
        l->b.periodic[d] = 1;
    }
    for (size_t i = 0; i < l->n; ++i) {
        const size_t c[3] = {i % (size_t)cells, (i / (size_t)cells) % (size_t)cells,
                             i / (size_t)(cells * cells)};
        for (int d = 0; d < 3; ++d) {
            l->x[3 * i + d] = (c[d] + 0.5) * a + symmetric(jitter);
            l->v[3 * i + d] = symmetric(speed);
            l->w[3 * i + d] = symmetric(speed);
        }
        l->r[i] = rmin + (rmax - rmin) * uniform();
        l->rho[i] = 1.0 + 0.5 * uniform();
    }
}

static gran_system *lattice_system(const lattice *l, gran_model model, double dt, double kn,
                                   double gamma_n, double xmu) {
    gran_system *sys = make_system(l->b.lo, l->b.hi, l->b.periodic, dt, model, kn, gamma_n,
                                   xmu, 1);
    assert_ok(gran_add_particles(sys, l->n, l->x, l->v, l->w, l->r, l->rho, NULL), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    return sys;
}

/* Spheres of radius R at spacing a = 2R - delta, at rest: every sphere presses on its 6
 * neighbours with Fn = f kn delta, and the n^3 contacts along each axis each give
 * r_a F_a = a Fn, so P_aa = n^3 a Fn / (n a)^3 = Fn / a^2 (for Hooke,
 * kn delta (2R - delta) / a^3), and every r_a F_b with a != b is zero. Forces balance, so
 * the lattice stays put: the one step moves nothing beyond rounding, and the tolerance
 * is rounding, 1e-12 relative. */
static void test_stress_static_lattice(void **state) {
    (void)state;
    const double radius = 0.5, delta = 0.02, a = 2.0 * radius - delta, kn = 2e4;
    const int cells = 4;
    for (int m = 0; m < 4; ++m) {
        static lattice l;
        rng_state = 7;
        fill_lattice(&l, cells, a, 0.0, radius, radius, 0.0);
        gran_system *sys = lattice_system(&l, MODELS[m], 1e-4, kn, 20.0, 0.5);
        assert_ok(gran_step(sys, 1), sys);
        assert_int_equal(gran_contact_count(sys), 3 * l.n);
        double p[6];
        assert_ok(gran_get_stress(sys, p), sys);
        const double fn = model_factor(MODELS[m], delta, 0.5 * radius, 2.0 * radius) * kn * delta;
        const double expect = fn / (a * a);
        print_message("%-18s P = (%.15g %.15g %.15g | %.3g %.3g %.3g), analytic %.15g\n",
                      gran_model_name(MODELS[m]), p[0], p[1], p[2], p[3], p[4], p[5], expect);
        for (int k = 0; k < 3; ++k) assert_true(fabs(p[k] - expect) <= 1e-12 * expect);
        for (int k = 3; k < 6; ++k) assert_true(fabs(p[k]) <= 1e-12 * expect);
        gran_destroy(sys);
    }
}

/* A gas of spheres that never touch: only the kinetic part, sum m v_a v_b / V. With no
 * force the velocities stay exactly as given; the tolerance is the rounding of a sum of
 * 27 terms. */
static void test_stress_kinetic_gas(void **state) {
    (void)state;
    static lattice l;
    rng_state = 11;
    fill_lattice(&l, 3, 2.0, 0.1, 0.3, 0.35, 1.0);
    gran_system *sys = lattice_system(&l, GRAN_HOOKE_HISTORY, 1e-3, 2e4, 20.0, 0.5);
    assert_ok(gran_step(sys, 1), sys);
    assert_int_equal(gran_contact_count(sys), 0);
    double p[6], mass[27], v[81];
    assert_ok(gran_get_stress(sys, p), sys);
    assert_ok(gran_get_masses(sys, mass, 27), sys);
    assert_ok(gran_get_velocities(sys, v, 27), sys);
    assert_memory_equal(v, l.v, sizeof v);
    static const int pa[6] = {0, 1, 2, 0, 0, 1}, pb[6] = {0, 1, 2, 1, 2, 2};
    double expect[6] = {0, 0, 0, 0, 0, 0};
    const double volume = 6.0 * 6.0 * 6.0;
    for (int k = 0; k < 6; ++k) {
        for (size_t i = 0; i < 27; ++i)
            expect[k] += mass[i] * v[3 * i + pa[k]] * v[3 * i + pb[k]];
        expect[k] /= volume;
    }
    const double scale = max_abs(expect, 6);
    for (int k = 0; k < 6; ++k) {
        print_message("P[%d] = %.15g, sum m v v / V = %.15g\n", k, p[k], expect[k]);
        assert_true(fabs(p[k] - expect[k]) <= 1e-13 * scale);
    }
    gran_destroy(sys);
}

/* Bad stress calls. */
static void test_stress_bad_input(void **state) {
    (void)state;
    static lattice l;
    rng_state = 13;
    fill_lattice(&l, 3, 2.0, 0.1, 0.3, 0.35, 1.0);
    gran_system *sys = make_system(l.b.lo, l.b.hi, l.b.periodic, 1e-3, GRAN_HOOKE, 2e4, 20.0,
                                   0.5, 1);
    assert_ok(gran_add_particles(sys, l.n, l.x, l.v, l.w, l.r, l.rho, NULL), sys);
    double p[6];
    assert_status_msg(gran_get_stress(sys, p), GRAN_ERR_STATE, sys, "gran_track_contacts");
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_status_msg(gran_get_stress(sys, p), GRAN_ERR_STATE, sys, "force evaluation");
    assert_ok(gran_step(sys, 1), sys);
    snapshot before = take_snapshot(sys);
    assert_status_msg(gran_get_stress(sys, NULL), GRAN_ERR_INVALID, sys, "s");
    assert_status_msg(gran_get_stress(NULL, p), GRAN_ERR_INVALID, NULL, "NULL");
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    gran_destroy(sys);
}

/* The same dense periodic system in LAMMPS: `compute pressure thermo_temp` (kinetic plus
 * virial) and `compute pressure NULL virial` after STRESS_STEPS steps. The trajectories
 * agree to ~1e-12 (tests/test_parity.c), so the tensors must agree to the parity bar,
 * 1e-8 of their largest component. */
enum { STRESS_STEPS = 200 };

static void run_lammps_pressure(const lattice *l, gran_model model, double dt, double kn,
                                double gamma_n, double xmu, double full[6], double virial[6]) {
    char dir[] = "/tmp/gran-stress-XXXXXX", path[600], line[4096];
    for (int k = 0; k < 6; ++k) full[k] = virial[k] = NAN; /* until read from the log */
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/data.gran", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "libgran stress check\n\n%zu atoms\n1 atom types\n\n", l->n);
    static const char *axis[3] = {"x", "y", "z"};
    for (int d = 0; d < 3; ++d)
        fprintf(f, "%.17g %.17g %slo %shi\n", l->b.lo[d], l->b.hi[d], axis[d], axis[d]);
    fprintf(f, "\nAtoms # sphere\n\n");
    for (size_t i = 0; i < l->n; ++i)
        fprintf(f, "%zu 1 %.17g %.17g %.17g %.17g %.17g\n", i + 1, 2.0 * l->r[i], l->rho[i],
                l->x[3 * i], l->x[3 * i + 1], l->x[3 * i + 2]);
    fprintf(f, "\nVelocities\n\n");
    for (size_t i = 0; i < l->n; ++i)
        fprintf(f, "%zu %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, l->v[3 * i],
                l->v[3 * i + 1], l->v[3 * i + 2], l->w[3 * i], l->w[3 * i + 1], l->w[3 * i + 2]);
    fclose(f);
    snprintf(path, sizeof path, "%s/in.gran", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "units lj\natom_style sphere\nboundary p p p\ncomm_modify vel yes\n"
               "read_data data.gran\n"
               "pair_style %s %.17g NULL %.17g NULL %.17g 1\npair_coeff * *\n"
               "neighbor 0.1 bin\nneigh_modify delay 0 every 1 check yes\n"
               "timestep %.17g\nfix integrate all nve/sphere\n"
               "compute p all pressure thermo_temp\ncompute pv all pressure NULL virial\n"
               "thermo_style custom step c_p[1] c_p[2] c_p[3] c_p[4] c_p[5] c_p[6] "
               "c_pv[1] c_pv[2] c_pv[3] c_pv[4] c_pv[5] c_pv[6]\n"
               "thermo_modify format float %%.17g\nthermo %d\nrun %d\n",
            gran_model_name(model), kn, gamma_n, xmu, dt, STRESS_STEPS, STRESS_STEPS);
    fclose(f);
    char cmd[800];
    snprintf(cmd, sizeof cmd, "cd '%s' && lmp -in in.gran -log log.lammps -screen none", dir);
    if (system(cmd) != 0) fail_msg("LAMMPS failed; see %s/log.lammps", dir);
    snprintf(path, sizeof path, "%s/log.lammps", dir);
    f = fopen(path, "r");
    assert_non_null(f);
    int found = 0;
    while (fgets(line, sizeof line, f)) {
        long step;
        double t[12];
        if (sscanf(line, "%ld %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &step, &t[0],
                   &t[1], &t[2], &t[3], &t[4], &t[5], &t[6], &t[7], &t[8], &t[9], &t[10],
                   &t[11]) == 13 &&
            step == STRESS_STEPS) {
            memcpy(full, t, 6 * sizeof(double));
            memcpy(virial, t + 6, 6 * sizeof(double));
            found = 1;
        }
    }
    fclose(f);
    if (!found) fail_msg("no thermo line for step %d in %s", STRESS_STEPS, path);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void test_stress_against_lammps(void **state) {
    (void)state;
    const gran_model models[3] = {GRAN_HOOKE, GRAN_HOOKE_HISTORY, GRAN_HERTZ_HISTORY};
    const double dt = 1e-4, kn = 2e4, gamma_n = 20.0, xmu = 0.5;
    for (int m = 0; m < 3; ++m) {
        static lattice l;
        rng_state = 99;
        fill_lattice(&l, 5, 1.0, 0.05, 0.45, 0.55, 1.0);
        double ref[6], ref_virial[6], p[6], virial[6], mass[125], v[375];
        run_lammps_pressure(&l, models[m], dt, kn, gamma_n, xmu, ref, ref_virial);
        gran_system *sys = lattice_system(&l, models[m], dt, kn, gamma_n, xmu);
        assert_ok(gran_step(sys, STRESS_STEPS), sys);
        assert_true(gran_contact_count(sys) > l.n / 2);
        assert_ok(gran_get_stress(sys, p), sys);
        /* the virial alone: P minus the kinetic tensor of the current velocities */
        assert_ok(gran_get_masses(sys, mass, l.n), sys);
        assert_ok(gran_get_velocities(sys, v, l.n), sys);
        static const int pa[6] = {0, 1, 2, 0, 0, 1}, pb[6] = {0, 1, 2, 1, 2, 2};
        const double volume = l.b.hi[0] * l.b.hi[1] * l.b.hi[2];
        for (int k = 0; k < 6; ++k) {
            double ke = 0.0;
            for (size_t i = 0; i < l.n; ++i) ke += mass[i] * v[3 * i + pa[k]] * v[3 * i + pb[k]];
            virial[k] = p[k] - ke / volume;
        }
        const double rel = max_rel_diff(p, ref, 6);
        const double rel_virial = max_rel_diff(virial, ref_virial, 6);
        print_message("%-18s P = (%.10g %.10g %.10g %.4g %.4g %.4g); vs LAMMPS: full %.3g, "
                      "virial %.3g relative\n",
                      gran_model_name(models[m]), p[0], p[1], p[2], p[3], p[4], p[5], rel,
                      rel_virial);
        assert_true(rel <= 1e-8);
        assert_true(rel_virial <= 1e-8);
        gran_destroy(sys);
    }
}

/* ---- external forces ----------------------------------------------------------------------- */

/* Spheres far apart in a closed box: nothing but the applied forces acts on them. */
enum { NFREE = 8 };
static gran_system *free_particles(const double g[3]) {
    static const double lo[3] = {-50, -50, -50}, hi[3] = {50, 50, 50};
    static const int closed[3] = {0, 0, 0};
    gran_system *sys = make_system(lo, hi, closed, 1e-3, GRAN_HOOKE_HISTORY, 2e4, 20.0, 0.5, 1);
    double x[3 * NFREE], v[3 * NFREE], w[3 * NFREE], r[NFREE], rho[NFREE];
    rng_state = 5;
    for (size_t i = 0; i < NFREE; ++i) {
        for (int d = 0; d < 3; ++d) {
            x[3 * i + d] = 4.0 * (double)((i >> d) & 1) - 2.0;
            v[3 * i + d] = symmetric(1.0);
            w[3 * i + d] = symmetric(1.0);
        }
        r[i] = 0.4 + 0.2 * uniform();
        rho[i] = 1.0 + uniform();
    }
    assert_ok(gran_add_particles(sys, NFREE, x, v, w, r, rho, NULL), sys);
    if (g) assert_ok(gran_set_gravity(sys, g), sys);
    return sys;
}

/* A held force m_i g is gravity by another route: with nothing else acting, both add the
 * same double to a zero force, so the twins agree bit for bit (positions, velocities,
 * forces). A held torque T spins a sphere up at T/I: omega = omega0 + T t / I, which
 * velocity Verlet integrates exactly up to rounding (1e-12 relative). Frozen particle 0
 * ignores both. */
static void test_external_like_gravity(void **state) {
    (void)state;
    const double g[3] = {0.3, -0.2, -1.0};
    const int steps = test_quick() ? 100 : 1000;
    gran_system *grav = free_particles(g), *ext = free_particles(NULL);
    double mass[NFREE], r[NFREE], f[3 * NFREE], torque[3 * NFREE];
    assert_ok(gran_get_masses(ext, mass, NFREE), ext);
    assert_ok(gran_get_radii(ext, r, NFREE), ext);
    rng_state = 17;
    for (size_t i = 0; i < NFREE; ++i)
        for (int d = 0; d < 3; ++d) {
            f[3 * i + d] = mass[i] * g[d];
            torque[3 * i + d] = symmetric(0.1);
        }
    assert_ok(gran_set_frozen(grav, 0, 1), grav);
    assert_ok(gran_set_frozen(ext, 0, 1), ext);
    snapshot start = take_snapshot(ext);
    assert_ok(gran_set_external(ext, f, torque, NFREE), ext);
    assert_ok(gran_step(grav, steps), grav);
    assert_ok(gran_step(ext, steps), ext);

    snapshot sg = take_snapshot(grav), se = take_snapshot(ext);
    assert_memory_equal(sg.x, se.x, sizeof f);
    assert_memory_equal(sg.v, se.v, sizeof f);
    assert_memory_equal(sg.f, se.f, sizeof f);
    const double t = steps * 1e-3;
    double worst = 0.0; /* relative to the larger of omega0 and the spin gained */
    for (size_t i = 0; i < NFREE; ++i)
        for (int d = 0; d < 3; ++d) {
            const size_t k = 3 * i + d;
            if (i == 0) {
                /* frozen: never moves, reports nothing */
                assert_true(se.x[k] == start.x[k] && se.v[k] == 0.0 && se.omega[k] == 0.0);
                assert_true(se.f[k] == 0.0 && se.t[k] == 0.0);
                continue;
            }
            const double inertia = 0.4 * mass[i] * r[i] * r[i];
            const double gained = torque[k] * t / inertia;
            const double expect = start.omega[k] + gained;
            worst = fmax(worst, fabs(se.omega[k] - expect) /
                                    fmax(fabs(start.omega[k]), fabs(gained)));
            assert_true(se.t[k] == torque[k]);
        }
    print_message("spin-up by a held torque over %d steps: worst relative error %.3g\n", steps,
                  worst);
    assert_true(worst <= 1e-12);
    free_snapshot(&sg);
    free_snapshot(&se);

    /* cleared: no force or torque at all, so velocities and spins stay exactly */
    assert_ok(gran_clear_external(ext), ext);
    snapshot cleared = take_snapshot(ext);
    assert_ok(gran_step(ext, 50), ext);
    snapshot after = take_snapshot(ext);
    assert_memory_equal(cleared.v, after.v, sizeof f);
    assert_memory_equal(cleared.omega, after.omega, sizeof f);
    for (size_t k = 0; k < 3 * NFREE; ++k) assert_true(after.f[k] == 0.0 && after.t[k] == 0.0);
    free_snapshot(&cleared);
    free_snapshot(&after);
    free_snapshot(&start);
    gran_destroy(grav);
    gran_destroy(ext);
}

/* A coupled code changes the held forces before every step of its own: each step's first
 * half kick must already take the new force, so that velocity Verlet advances each free
 * particle by v += dt F_k / m and x += dt (v + dt F_k / 2m) with that step's force F_k
 * (up to rounding, 1e-12 relative). A change of held forces alone needs a new evaluation
 * but no new neighbor list: builds come as the particles move (a few), not with each call. */
static void test_external_changed_every_step(void **state) {
    (void)state;
    const int steps = 200;
    const double dt = 1e-3;
    gran_system *sys = free_particles(NULL);
    double mass[NFREE], f[3 * NFREE], x[3 * NFREE], v[3 * NFREE];
    assert_ok(gran_get_masses(sys, mass, NFREE), sys);
    assert_ok(gran_get_positions(sys, x, NFREE), sys);
    assert_ok(gran_get_velocities(sys, v, NFREE), sys);
    assert_ok(gran_step(sys, 1), sys); /* the system's first setup, with its list */
    assert_ok(gran_get_positions(sys, x, NFREE), sys);
    assert_ok(gran_get_velocities(sys, v, NFREE), sys);
    gran_profile before, after;
    assert_ok(gran_get_profile(sys, &before), sys);
    for (int k = 0; k < steps; ++k) {
        for (size_t i = 0; i < NFREE; ++i) {
            const double a[3] = {sin(0.1 * k + (double)i), -cos(0.07 * k), 0.5 - 0.01 * k};
            for (int d = 0; d < 3; ++d) {
                const size_t c = 3 * i + d;
                f[c] = mass[i] * a[d];
                x[c] += dt * (v[c] + 0.5 * dt * f[c] / mass[i]);
                v[c] += dt * f[c] / mass[i];
            }
        }
        assert_ok(gran_set_external(sys, f, NULL, NFREE), sys);
        assert_ok(gran_step(sys, 1), sys);
    }
    assert_ok(gran_get_profile(sys, &after), sys);
    double got_x[3 * NFREE], got_v[3 * NFREE], worst = 0.0;
    assert_ok(gran_get_positions(sys, got_x, NFREE), sys);
    assert_ok(gran_get_velocities(sys, got_v, NFREE), sys);
    for (size_t c = 0; c < 3 * NFREE; ++c) {
        worst = fmax(worst, fabs(got_v[c] - v[c]) / fmax(fabs(v[c]), 1.0));
        worst = fmax(worst, fabs(got_x[c] - x[c]) / fmax(fabs(x[c]), 1.0));
    }
    print_message("held forces changed before each of %d steps: worst relative error %.3g, %lld "
                  "builds\n", steps, worst, (long long)(after.neighbor_builds - before.neighbor_builds));
    assert_true(worst <= 1e-12);
    assert_true(after.neighbor_builds - before.neighbor_builds < steps / 20);
    gran_destroy(sys);
}

/* Bad external forces: status, message, unchanged particles, and unchanged held forces
 * (the system still steps bit for bit as its twin that never saw the bad calls). */
static void test_external_bad_input(void **state) {
    (void)state;
    gran_system *sys = free_particles(NULL), *twin = free_particles(NULL);
    double f[3 * NFREE], t[3 * NFREE];
    for (size_t k = 0; k < 3 * NFREE; ++k) {
        f[k] = 0.1 * (double)k;
        t[k] = -0.01 * (double)k;
    }
    assert_ok(gran_set_external(sys, f, t, NFREE), sys);
    assert_ok(gran_set_external(twin, f, t, NFREE), twin);
    assert_ok(gran_step(sys, 3), sys);
    assert_ok(gran_step(twin, 3), twin);
    snapshot before = take_snapshot(sys);
    double bad[3 * NFREE];
    memcpy(bad, f, sizeof bad);
    bad[4] = NAN;
    assert_status_msg(gran_set_external(sys, bad, t, NFREE), GRAN_ERR_INVALID, sys, "f[4]");
    memcpy(bad, t, sizeof bad);
    bad[2] = -INFINITY;
    assert_status_msg(gran_set_external(sys, f, bad, NFREE), GRAN_ERR_INVALID, sys, "torque[2]");
    assert_status_msg(gran_set_external(sys, f, t, NFREE - 1), GRAN_ERR_RANGE, sys, "n = ");
    assert_status_msg(gran_set_external(sys, f, t, NFREE + 1), GRAN_ERR_RANGE, sys, "n = ");
    assert_status_msg(gran_set_external(NULL, f, t, NFREE), GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_clear_external(NULL), GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_add_forces(sys, f, t, NFREE), GRAN_ERR_STATE, sys, "callback");
    assert_status_msg(gran_add_forces(NULL, f, t, NFREE), GRAN_ERR_INVALID, NULL, "NULL");
    assert_unchanged(sys, &before);
    free_snapshot(&before);
    /* a failed call forces no setup (nothing changed), so the twins stay in step */
    assert_ok(gran_step(sys, 20), sys);
    assert_ok(gran_step(twin, 20), twin);
    assert_systems_identical(sys, twin);

    /* NULL arrays mean zero: the same as clearing */
    assert_ok(gran_set_external(sys, NULL, NULL, NFREE), sys);
    assert_ok(gran_clear_external(twin), twin);
    assert_ok(gran_step(sys, 20), sys);
    assert_ok(gran_step(twin, 20), twin);
    assert_systems_identical(sys, twin);
    gran_destroy(sys);
    gran_destroy(twin);
}

/* ---- the post-force callback ----------------------------------------------------------- */

enum { MAX_SEEN = 16 };

typedef struct {
    int calls;
    int stop_at;                      /* return nonzero at this call (1-based); 0: never */
    double x[MAX_SEEN][3], v[MAX_SEEN][3], f[MAX_SEEN][3]; /* particle 1 at each call */
    const double *add_f, *add_t;      /* added at every call when non-NULL */
    size_t add_n;
    gran_status failed;               /* the first call that failed in the callback */
} probe;

static void keep_first_failure(gran_status *failed, gran_status st) {
    if (*failed == GRAN_OK) *failed = st;
}

static int record_probe(gran_system *sys, void *user) {
    probe *p = user;
    const size_t n = gran_count(sys);
    double *buf = malloc(3 * n * sizeof(double));
    if (p->calls < MAX_SEEN) {
        keep_first_failure(&p->failed, gran_get_positions(sys, buf, n));
        memcpy(p->x[p->calls], &buf[3], 3 * sizeof(double));
        keep_first_failure(&p->failed, gran_get_velocities(sys, buf, n));
        memcpy(p->v[p->calls], &buf[3], 3 * sizeof(double));
        keep_first_failure(&p->failed, gran_get_forces(sys, buf, n));
        memcpy(p->f[p->calls], &buf[3], 3 * sizeof(double));
    }
    free(buf);
    if (p->add_f || p->add_t)
        keep_first_failure(&p->failed, gran_add_forces(sys, p->add_f, p->add_t, p->add_n));
    ++p->calls;
    return p->stop_at != 0 && p->calls == p->stop_at;
}

/* What the callback sees. A free particle under gravity g from x0, v0: velocity Verlet
 * gives x_k = x0 + v0 k dt + g (k dt)^2 / 2 at step k, and the forces are evaluated at the
 * half-step velocity v0 + g (k - 1/2) dt; the setup evaluation that begins the first call
 * sees x0, v0. So gran_step(sys, 10) calls it 11 times: once after the setup, once per
 * step. A second gran_step with no change in between has no setup (10 calls); a setter
 * brings the setup back (11); a NULL callback is never called. Tolerance: rounding of the
 * position sums, 1e-12. */
static void test_callback_calls_and_view(void **state) {
    (void)state;
    const double g[3] = {0.0, 0.0, -1.0}, dt = 1e-3;
    gran_system *sys = free_particles(g);
    probe p;
    memset(&p, 0, sizeof p);
    snapshot s0 = take_snapshot(sys);
    double mass[NFREE];
    assert_ok(gran_get_masses(sys, mass, NFREE), sys);
    assert_ok(gran_set_post_force_callback(sys, record_probe, &p), sys);
    assert_ok(gran_step(sys, 10), sys);
    assert_int_equal(p.calls, 11);
    assert_int_equal(p.failed, GRAN_OK);
    for (int k = 0; k <= 10; ++k) {
        const double hk = k == 0 ? 0.0 : k - 0.5; /* the setup sees the full-step velocity */
        for (int d = 0; d < 3; ++d) {
            const double t = k * dt;
            const double x = s0.x[3 + d] + s0.v[3 + d] * t + 0.5 * g[d] * t * t;
            const double v = s0.v[3 + d] + g[d] * hk * dt;
            if (!(fabs(p.x[k][d] - x) <= 1e-12 && fabs(p.v[k][d] - v) <= 1e-12))
                fail_msg("call %d: x %.17g v %.17g, expected %.17g %.17g", k, p.x[k][d],
                         p.v[k][d], x, v);
            assert_true(p.f[k][d] == mass[1] * g[d]);
        }
    }
    /* the last call saw the positions the step ended with */
    snapshot s1 = take_snapshot(sys);
    assert_memory_equal(p.x[10], &s1.x[3], 3 * sizeof(double));

    assert_ok(gran_step(sys, 10), sys);
    assert_int_equal(p.calls, 21);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_step(sys, 10), sys);
    assert_int_equal(p.calls, 32);
    assert_ok(gran_set_post_force_callback(sys, NULL, NULL), sys);
    assert_ok(gran_step(sys, 10), sys);
    assert_int_equal(p.calls, 32);
    assert_status_msg(gran_set_post_force_callback(NULL, record_probe, &p), GRAN_ERR_INVALID,
                      NULL, "NULL");
    free_snapshot(&s0);
    free_snapshot(&s1);
    gran_destroy(sys);
}

/* Forces added from the callback act as held external ones: the same forces through
 * either route give the same dense, wall-bounded, frictional run. Not bit for bit: the
 * callback adds its forces after every other force, held ones are summed with gravity
 * before the wall forces, and the header fixes neither order, so the two sums may round
 * differently (by an ulp) and the dense packing amplifies that slowly: 1e-12 relative
 * after 200 steps (7e-15 measured). Frozen particle 0 ignores both. */
static void test_callback_add_forces_like_external(void **state) {
    (void)state;
    double fext[3 * NDENSE], text[3 * NDENSE];
    gran_system *held = make_dense(GRAN_HOOKE_HISTORY, fext, text);
    gran_system *added = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    assert_ok(gran_set_frozen(held, 0, 1), held);
    assert_ok(gran_set_frozen(added, 0, 1), added);
    probe p;
    memset(&p, 0, sizeof p);
    p.add_f = fext;
    p.add_t = text;
    p.add_n = NDENSE;
    assert_ok(gran_set_post_force_callback(added, record_probe, &p), added);
    const int steps = test_quick() ? 20 : 200;
    assert_ok(gran_step(held, steps), held);
    assert_ok(gran_step(added, steps), added);
    assert_int_equal(p.calls, steps + 1);
    assert_int_equal(p.failed, GRAN_OK);
    double same[3], diff[3];
    max_state_diff(held, added, same);
    /* and the forces mattered: without them the run differs */
    gran_system *none = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    assert_ok(gran_set_frozen(none, 0, 1), none);
    assert_ok(gran_step(none, steps), none);
    max_state_diff(held, none, diff);
    print_message("added vs held over %d steps: x %.3g v %.3g omega %.3g relative; without "
                  "them v differs by %.3g\n", steps, same[0], same[1], same[2], diff[1]);
    for (int q = 0; q < 3; ++q) assert_true(same[q] <= 1e-12);
    assert_true(diff[1] > 1e-6);
    /* frozen: never moved, reports nothing */
    snapshot frozen = take_snapshot(added);
    for (int d = 0; d < 3; ++d)
        assert_true(frozen.v[d] == 0.0 && frozen.f[d] == 0.0 && frozen.t[d] == 0.0);
    free_snapshot(&frozen);
    gran_destroy(held);
    gran_destroy(added);
    gran_destroy(none);
}

/* From inside the callback every call that changes the system is refused with
 * GRAN_ERR_STATE and a message naming the callback; getters work; gran_add_forces checks
 * its arguments. The statuses are recorded at the first call and asserted afterwards; the
 * run must equal, bit for bit, that of a twin whose callback tried nothing. */
enum { NTRIES = 21 };

typedef struct {
    int calls;
    const char *name[NTRIES];
    gran_status status[NTRIES];
    char message[NTRIES][160]; /* the start of each call's error message */
    int tries;
} misuse;

static void note(misuse *u, gran_system *sys, const char *name, gran_status st) {
    u->name[u->tries] = name;
    u->status[u->tries] = st;
    snprintf(u->message[u->tries], sizeof u->message[0], "%s", gran_last_error(sys));
    ++u->tries;
}

static int misbehave(gran_system *sys, void *user) {
    misuse *u = user;
    if (u->calls++ > 0) return 0;
    const size_t n = gran_count(sys);
    double *x = malloc(3 * n * sizeof(double)), *v = malloc(3 * n * sizeof(double));
    double *w = malloc(3 * n * sizeof(double)), *zero = calloc(3 * n, sizeof(double));
    const double g[3] = {0, 0, -2}, xnew[3] = {3.0, 3.0, 9.0}, r = 0.5, rho = 1.0;
    const double shear[3] = {1e-4, 0, 0}, lo[3] = {0, 0, 6}, hi[3] = {6, 6, 11};
    const int64_t id = 5;
    note(u, sys, "get_positions", gran_get_positions(sys, x, n));
    note(u, sys, "get_velocities", gran_get_velocities(sys, v, n));
    note(u, sys, "get_omegas", gran_get_omegas(sys, w, n));
    note(u, sys, "step", gran_step(sys, 1));
    note(u, sys, "set_positions", gran_set_positions(sys, x, n));
    note(u, sys, "set_velocities", gran_set_velocities(sys, v, n));
    note(u, sys, "set_omegas", gran_set_omegas(sys, w, n));
    note(u, sys, "add_particles", gran_add_particles(sys, 1, xnew, NULL, NULL, &r, &rho, NULL));
    note(u, sys, "add_wall_plane", gran_add_wall_plane(sys, 2, 8.0, -1, NULL));
    note(u, sys, "set_external", gran_set_external(sys, zero, NULL, n));
    note(u, sys, "clear_external", gran_clear_external(sys));
    note(u, sys, "set_post_force_callback", gran_set_post_force_callback(sys, NULL, NULL));
    note(u, sys, "track_contacts", gran_track_contacts(sys, 1));
    note(u, sys, "set_gravity", gran_set_gravity(sys, g));
    note(u, sys, "set_timestep", gran_set_timestep(sys, 2e-4));
    note(u, sys, "set_frozen", gran_set_frozen(sys, 3, 1));
    note(u, sys, "remove_particles", gran_remove_particles(sys, 1, &id));
    note(u, sys, "set_contact_history", gran_set_contact_history(sys, 0, 1, shear));
    note(u, sys, "insert_random",
         gran_insert_random(sys, lo, hi, 3, 0.3, 0.3, 1.0, NULL, 1, NULL, NULL));
    /* gran_add_forces is allowed here, but checks its arguments */
    note(u, sys, "add_forces n", gran_add_forces(sys, zero, NULL, n - 1));
    zero[7] = NAN;
    note(u, sys, "add_forces NaN", gran_add_forces(sys, zero, NULL, n));
    free(x);
    free(v);
    free(w);
    free(zero);
    return 0;
}

static int do_nothing(gran_system *sys, void *user) {
    (void)sys;
    ++*(int *)user;
    return 0;
}

static void test_callback_refuses_changes(void **state) {
    (void)state;
    gran_system *sys = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    gran_system *twin = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    misuse u;
    memset(&u, 0, sizeof u);
    int twin_calls = 0;
    assert_ok(gran_set_post_force_callback(sys, misbehave, &u), sys);
    assert_ok(gran_set_post_force_callback(twin, do_nothing, &twin_calls), twin);
    assert_ok(gran_step(sys, 10), sys);
    assert_ok(gran_step(twin, 10), twin);
    assert_int_equal(u.calls, 11);
    assert_int_equal(u.tries, NTRIES);
    for (int k = 0; k < 3; ++k) assert_int_equal(u.status[k], GRAN_OK);
    for (int k = 3; k < NTRIES - 2; ++k)
        if (u.status[k] != GRAN_ERR_STATE || !strstr(u.message[k], "callback"))
            fail_msg("gran_%s from the callback returned %s (%s), expected GRAN_ERR_STATE "
                     "naming the callback", u.name[k], gran_status_string(u.status[k]),
                     u.message[k]);
    assert_int_equal(u.status[NTRIES - 2], GRAN_ERR_RANGE);
    assert_non_null(strstr(u.message[NTRIES - 2], "n = "));
    assert_int_equal(u.status[NTRIES - 1], GRAN_ERR_INVALID);
    assert_non_null(strstr(u.message[NTRIES - 1], "f[7]"));
    assert_int_equal(gran_count(sys), NDENSE);
    assert_int_equal(gran_wall_count(sys), 2);
    assert_systems_identical(sys, twin);
    gran_destroy(sys);
    gran_destroy(twin);
}

/* A nonzero return ends gran_step after the current step with GRAN_ERR_CALLBACK: the 4th
 * call is the one after step 3 (the 1st follows the setup), so the system stands at step 3,
 * exactly as a twin that ran 3 steps. */
static void test_callback_stops_step(void **state) {
    (void)state;
    gran_system *sys = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    gran_system *twin = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    probe p;
    memset(&p, 0, sizeof p);
    p.stop_at = 4;
    assert_ok(gran_set_post_force_callback(sys, record_probe, &p), sys);
    assert_status_msg(gran_step(sys, 10), GRAN_ERR_CALLBACK, sys, "callback");
    assert_int_equal(p.calls, 4);
    assert_int_equal(gran_current_step(sys), 3);
    assert_ok(gran_step(twin, 3), twin);
    assert_systems_identical(sys, twin);
    gran_destroy(sys);
    gran_destroy(twin);
}

/* ---- progress callback ---------------------------------------------------------------- */

typedef struct {
    gran_system *sys;
    int calls, stop_at;
    int64_t steps[16];
    int consistent; /* every report agreed with the getters at that moment */
    gran_status mutation, forces;
} progress_log;

static int on_progress(const gran_progress *p, void *user) {
    progress_log *log = user;
    double kt, kr;
    assert_ok(gran_get_energy(log->sys, &kt, &kr), log->sys);
    if (log->calls < 16) log->steps[log->calls] = p->step;
    log->consistent = log->consistent && p->step == gran_current_step(log->sys) &&
                      p->time == gran_current_time(log->sys) && p->kinetic == kt + kr &&
                      p->contacts == gran_contact_count(log->sys) && p->call_step <= p->call_steps &&
                      p->particle_steps_per_second >= 0.0;
    log->mutation = gran_step(log->sys, 1); /* not from inside a step */
    log->forces = gran_add_forces(log->sys, NULL, NULL, gran_count(log->sys)); /* post-force only */
    return ++log->calls == log->stop_at;
}

/* Reported after steps 10, 20, ... and after each call's last step; the reports agree with
 * the getters; the run is bitwise what it is without a callback; a nonzero return stops
 * gran_step after the step reported; stepping from inside is refused. */
static void test_progress_callback(void **state) {
    (void)state;
    gran_system *sys = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    gran_system *plain = make_dense(GRAN_HOOKE_HISTORY, NULL, NULL);
    progress_log log = {sys, 0, -1, {0}, 1, GRAN_OK, GRAN_OK};
    assert_status_msg(gran_set_progress_callback(sys, on_progress, 0, &log), GRAN_ERR_INVALID, sys,
                      "every = 0");
    assert_ok(gran_set_progress_callback(sys, on_progress, 10, &log), sys);
    assert_ok(gran_step(sys, 35), sys);
    assert_ok(gran_step(plain, 35), plain);
    assert_int_equal(log.calls, 4);
    const int64_t expected[4] = {10, 20, 30, 35};
    assert_memory_equal(log.steps, expected, sizeof expected);
    assert_true(log.consistent);
    assert_int_equal(log.mutation, GRAN_ERR_STATE);
    assert_int_equal(log.forces, GRAN_ERR_STATE);
    assert_systems_identical(sys, plain);
    log.stop_at = log.calls + 2; /* the second report from now stops the call */
    assert_status_msg(gran_step(sys, 100), GRAN_ERR_CALLBACK, sys, "progress callback");
    assert_int_equal(gran_current_step(sys), 50);
    assert_ok(gran_set_progress_callback(sys, NULL, 1, NULL), sys);
    assert_ok(gran_step(sys, 5), sys);
    assert_int_equal(log.calls, 6); /* removed: not called again */
    gran_destroy(sys);
    gran_destroy(plain);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_contact_layout),
        cmocka_unit_test(test_records_add_up_to_forces),
        cmocka_unit_test(test_tracking_changes_nothing),
        cmocka_unit_test(test_records_damping_in_callback),
        cmocka_unit_test(test_contacts_capacity_and_state),
        cmocka_unit_test(test_history_matches_records),
        cmocka_unit_test(test_history_bad_input),
        cmocka_unit_test(test_history_carried_to_new_system),
        cmocka_unit_test(test_stress_static_lattice),
        cmocka_unit_test(test_stress_kinetic_gas),
        cmocka_unit_test(test_stress_bad_input),
        cmocka_unit_test(test_stress_against_lammps),
        cmocka_unit_test(test_external_like_gravity),
        cmocka_unit_test(test_external_changed_every_step),
        cmocka_unit_test(test_external_bad_input),
        cmocka_unit_test(test_callback_calls_and_view),
        cmocka_unit_test(test_callback_add_forces_like_external),
        cmocka_unit_test(test_callback_refuses_changes),
        cmocka_unit_test(test_callback_stops_step),
        cmocka_unit_test(test_progress_callback),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
