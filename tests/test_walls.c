/* Granular walls (LAMMPS `fix wall/gran`): the particle-particle law with the wall as a
 * body of infinite mass and radius, so meff = m and the Hertz radius is the particle's.
 *
 * The reference is LAMMPS itself for a floor under a settling polydisperse bed, and
 * closed-form mechanics for one sphere: the static overlap of a sphere at rest, Coulomb
 * sliding that turns into rolling, elastic bounces inside a cylinder, a wiggled floor and
 * sheared or turning walls. Every wall call is also fed bad input. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <unistd.h>

/* ---- small helpers ------------------------------------------------------------------- */

static void assert_rel(double measured, double expected, double rel, const char *what) {
    if (!(fabs(measured - expected) <= rel * fabs(expected)))
        fail_msg("%s = %.12g, expected %.12g (relative error %.3g > %.3g)", what, measured,
                 expected, fabs(measured - expected) / fabs(expected), rel);
}

/* |measured - expected| <= tol: for values whose expectation may be zero. */
static void assert_abs(double measured, double expected, double tol, const char *what) {
    if (!(fabs(measured - expected) <= tol))
        fail_msg("%s = %.12g, expected %.12g (difference %.3g > %.3g)", what, measured,
                 expected, fabs(measured - expected), tol);
}

/* One sphere of radius 0.5 and density 1 in a box [-5, 5]^3, periodic where asked. */
static const double R = 0.5, RHO = 1.0, DT = 1e-4;

static gran_system *one_sphere(const int periodic[3], gran_model model, double kn,
                               double gamma_n, double xmu, const double g[3],
                               const double x[3], const double v[3], const double w[3]) {
    static const double lo[3] = {-5, -5, -5}, hi[3] = {5, 5, 5};
    gran_system *sys = make_system(lo, hi, periodic, DT, model, kn, gamma_n, xmu, 1);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, 1, x, v, w, &R, &RHO, NULL), sys);
    return sys;
}

typedef struct {
    double x[3], v[3], w[3];
} sphere_state;

static sphere_state get_sphere(const gran_system *sys) {
    sphere_state s;
    assert_ok(gran_get_positions(sys, s.x, 1), sys);
    assert_ok(gran_get_velocities(sys, s.v, 1), sys);
    assert_ok(gran_get_omegas(sys, s.w, 1), sys);
    return s;
}

/* The overlap at which the wall's elastic force m g holds a sphere up:
 *   Hooke        kn delta                         = m g
 *   hertz/hist.  kn sqrt(R delta) delta           = m g   (Hertz radius = R)
 *   hertzian     kn sqrt(delta / d) delta         = m g   (d = 2R)             */
static double hertz_factor(gran_model model, double delta) {
    if (model == GRAN_HERTZ_HISTORY) return sqrt(R * delta);
    if (model == GRAN_HERTZIAN) return sqrt(delta / (2.0 * R));
    return 1.0;
}

static double static_overlap(gran_model model, double kn, double weight) {
    if (model == GRAN_HERTZ_HISTORY) return pow(weight / (kn * sqrt(R)), 2.0 / 3.0);
    if (model == GRAN_HERTZIAN) return pow(weight * sqrt(2.0 * R) / kn, 2.0 / 3.0);
    return weight / kn;
}

/* gamma_n that damps the contact, linearised about delta, critically: the damping force
 * is m gamma_n f(delta) v and the stiffness dF/ddelta is kn (Hooke) or 3/2 kn f (Hertz). */
static double critical_gamma(gran_model model, double kn, double m, double delta) {
    const double f = hertz_factor(model, delta);
    const double stiffness = (model == GRAN_HOOKE || model == GRAN_HOOKE_HISTORY)
                                 ? kn : 1.5 * kn * f;
    return 2.0 * sqrt(stiffness / m) / f;
}

/* ---- wall state, for the "unchanged" checks ---------------------------------------- */

enum { MAX_WALLS = 4 };
typedef struct {
    size_t count;
    double f[MAX_WALLS][3], d[MAX_WALLS][3], v[MAX_WALLS][3];
} wall_snapshot;

static wall_snapshot take_walls(const gran_system *sys) {
    wall_snapshot w;
    memset(&w, 0, sizeof w);
    w.count = gran_wall_count(sys);
    assert_true(w.count <= MAX_WALLS);
    for (int k = 0; k < (int)w.count; ++k) {
        assert_ok(gran_get_wall_force(sys, k, w.f[k]), sys);
        assert_ok(gran_get_wall_motion(sys, k, w.d[k], w.v[k]), sys);
    }
    return w;
}

static void assert_walls_unchanged(const gran_system *sys, const wall_snapshot *before) {
    wall_snapshot now = take_walls(sys);
    assert_memory_equal(&now, before, sizeof now);
}

/* ---- 1. parity with LAMMPS ------------------------------------------------------------ */

/* 288 polydisperse spheres thrown down onto a floor at z = 0 (periodic in x and y) under
 * gravity, run by LAMMPS (`fix wall/gran ... zplane 0.0 NULL`) and by libgran. The pair
 * law is softer than the wall's and has other coefficients, so that a wall that wrongly
 * used the pair's law would show. The two codes do the same arithmetic, so they agree to
 * round-off grown through 2000 steps of collisions; 1e-8 relative, as in test_parity.c. */
static const double PAIR_KN = 2e4, PAIR_GAMMA = 50.0, PAIR_XMU = 0.5;
static const double WALL_KN = 3e4, WALL_GAMMA = 80.0, WALL_XMU = 0.3;
static const double WALL_KT = 1e4, WALL_GAMMA_T = 30.0;
static const double BED_G = 10.0, BED_DT = 2e-4; /* contact time ~ 70 steps */
static const double PARITY_TOLERANCE = 1e-8;
enum { BED_NX = 18, BED_NY = 16, BED_N = BED_NX * BED_NY };

typedef struct {
    const char *name;
    gran_model model; /* the pair style */
    int own;          /* 1: the wall gets its own law wall_model with the WALL_ values */
    gran_model wall_model;
    int tangential;   /* 1: the wall's kt and gamma_t are overridden too */
} parity_case;

typedef struct {
    double lo[3], hi[3];
    double x[3 * BED_N], v[3 * BED_N], w[3 * BED_N], radius[BED_N], density[BED_N];
} bed;

static uint64_t rng_state;
static double uniform(void) { return splitmix_uniform(&rng_state); }

/* One jittered square layer of spacing a in x and y, at random heights 0.6 to 1.4 so that
 * the spheres land at different times and meet their neighbors on the rebound; random
 * velocities (sideways up to 1.5, downward 2 to 4), spins and radii 0.4-0.5; no overlaps.
 * In LAMMPS's run all 288 touch the floor and about 220 touch another sphere. */
static void make_bed(bed *b) {
    const double a = 1.15;
    rng_state = 2024;
    for (int d = 0; d < 3; ++d) b->lo[d] = 0.0;
    b->hi[0] = BED_NX * a;
    b->hi[1] = BED_NY * a;
    b->hi[2] = 12.0;
    for (int i = 0; i < BED_N; ++i) {
        const int c[2] = {i % BED_NX, i / BED_NX};
        for (int d = 0; d < 3; ++d) {
            b->v[3 * i + d] = 1.5 * (2.0 * uniform() - 1.0);
            b->w[3 * i + d] = 5.0 * (2.0 * uniform() - 1.0);
        }
        for (int d = 0; d < 2; ++d)
            b->x[3 * i + d] = (c[d] + 0.5) * a + 0.1 * a * (uniform() - 0.5);
        b->x[3 * i + 2] = 0.6 + 0.8 * uniform();
        b->v[3 * i + 2] = -2.0 - 2.0 * uniform();
        b->radius[i] = 0.4 + 0.1 * uniform();
        b->density[i] = 1.0 + 0.5 * uniform();
    }
}

static void write_lammps_inputs(const parity_case *pc, const bed *b, const char *dir,
                                int steps) {
    char path[512];
    snprintf(path, sizeof path, "%s/data.gran", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "libgran wall parity %s\n\n%d atoms\n1 atom types\n\n", pc->name, BED_N);
    static const char *axis[3] = {"x", "y", "z"};
    for (int d = 0; d < 3; ++d)
        fprintf(f, "%.17g %.17g %slo %shi\n", b->lo[d], b->hi[d], axis[d], axis[d]);
    fprintf(f, "\nAtoms # sphere\n\n");
    for (int i = 0; i < BED_N; ++i)
        fprintf(f, "%d 1 %.17g %.17g %.17g %.17g %.17g\n", i + 1, 2.0 * b->radius[i],
                b->density[i], b->x[3 * i], b->x[3 * i + 1], b->x[3 * i + 2]);
    fprintf(f, "\nVelocities\n\n");
    for (int i = 0; i < BED_N; ++i)
        fprintf(f, "%d %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, b->v[3 * i],
                b->v[3 * i + 1], b->v[3 * i + 2], b->w[3 * i], b->w[3 * i + 1],
                b->w[3 * i + 2]);
    fclose(f);

    snprintf(path, sizeof path, "%s/in.gran", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "units lj\natom_style sphere\nboundary p p f\ncomm_modify vel yes\n"
               "read_data data.gran\n");
    fprintf(f, "pair_style %s %.17g NULL %.17g NULL %.17g 1\npair_coeff * *\n",
            gran_model_name(pc->model), PAIR_KN, PAIR_GAMMA, PAIR_XMU);
    fprintf(f, "neighbor 0.1 bin\nneigh_modify delay 0 every 1 check yes\n");
    fprintf(f, "timestep %.17g\nfix grav all gravity %.17g vector 0 0 -1\n", BED_DT, BED_G);
    /* fix wall/gran takes the style name without "gran/" and always its own coefficients */
    const char *style = gran_model_name(pc->own ? pc->wall_model : pc->model) + 5;
    char kt[32] = "NULL", gt[32] = "NULL";
    if (pc->tangential) {
        snprintf(kt, sizeof kt, "%.17g", WALL_KT);
        snprintf(gt, sizeof gt, "%.17g", WALL_GAMMA_T);
    }
    fprintf(f, "fix floor all wall/gran %s %.17g %s %.17g %s %.17g 1 zplane 0.0 NULL\n", style,
            pc->own ? WALL_KN : PAIR_KN, kt, pc->own ? WALL_GAMMA : PAIR_GAMMA, gt,
            pc->own ? WALL_XMU : PAIR_XMU);
    fprintf(f, "fix integrate all nve/sphere\nrun %d\n", steps);
    fprintf(f, "write_dump all custom final.dump id xu yu zu vx vy vz omegax omegay omegaz "
               "modify format float %%.17g sort id\n");
    fclose(f);
}

/* LAMMPS's final state: 9 values (unwrapped x, v, omega) per particle in id order. */
static void run_lammps(const char *dir, double *out) {
    char line[1024];
    snprintf(line, sizeof line, "cd '%s' && lmp -in in.gran -log log.lammps -screen none", dir);
    const int rc = system(line);
    if (rc != 0) fail_msg("LAMMPS failed (%d); see %s/log.lammps. Is lmp installed?", rc, dir);
    snprintf(line, sizeof line, "%s/final.dump", dir);
    FILE *f = fopen(line, "r");
    if (!f) fail_msg("LAMMPS wrote no dump; see %s/log.lammps", dir);
    while (fgets(line, sizeof line, f) && strncmp(line, "ITEM: ATOMS", 11) != 0) {
    }
    for (int i = 0; i < BED_N; ++i) {
        long id;
        double *r = &out[9 * i];
        assert_int_equal(fscanf(f, "%ld %lf %lf %lf %lf %lf %lf %lf %lf %lf", &id, &r[0], &r[1],
                                &r[2], &r[3], &r[4], &r[5], &r[6], &r[7], &r[8]), 10);
        assert_int_equal(id, i + 1);
    }
    fclose(f);
}

/* libgran's final state in the same layout. Returns how many particles touched the floor
 * (overlapped it at the end of some step), and the sum over steps of pairs in contact. */
static int run_libgran(const parity_case *pc, const bed *b, int steps, double *out,
                       size_t *pair_steps) {
    static const int periodic[3] = {1, 1, 0};
    const double g[3] = {0.0, 0.0, -BED_G};
    gran_system *sys = make_system(b->lo, b->hi, periodic, BED_DT, pc->model, PAIR_KN,
                                   PAIR_GAMMA, PAIR_XMU, 1);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, BED_N, b->x, b->v, b->w, b->radius, b->density, NULL),
              sys);
    int floor_id = -1;
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, &floor_id), sys);
    assert_int_equal(floor_id, 0);
    assert_int_equal(gran_wall_count(sys), 1);
    if (pc->own)
        assert_ok(gran_set_wall_pair_style(sys, floor_id, pc->wall_model, WALL_KN, WALL_GAMMA,
                                           WALL_XMU, 1), sys);
    if (pc->tangential)
        assert_ok(gran_set_wall_tangential(sys, floor_id, WALL_KT, WALL_GAMMA_T), sys);

    static double x[3 * BED_N], v[3 * BED_N], w[3 * BED_N];
    static int32_t image[3 * BED_N];
    static int touched[BED_N];
    memset(touched, 0, sizeof touched);
    *pair_steps = 0;
    for (int s = 0; s < steps; ++s) { /* one step at a time is bitwise gran_step(steps) */
        assert_ok(gran_step(sys, 1), sys);
        *pair_steps += gran_contact_count(sys);
        assert_ok(gran_get_positions(sys, x, BED_N), sys);
        for (int i = 0; i < BED_N; ++i) touched[i] |= x[3 * i + 2] < b->radius[i];
    }
    assert_ok(gran_get_velocities(sys, v, BED_N), sys);
    assert_ok(gran_get_omegas(sys, w, BED_N), sys);
    assert_ok(gran_get_images(sys, image, BED_N), sys);
    int count = 0;
    for (int i = 0; i < BED_N; ++i) {
        count += touched[i];
        for (int d = 0; d < 3; ++d) {
            out[9 * i + d] = x[3 * i + d] + image[3 * i + d] * (b->hi[d] - b->lo[d]);
            out[9 * i + 3 + d] = v[3 * i + d];
            out[9 * i + 6 + d] = w[3 * i + d];
        }
    }
    gran_destroy(sys);
    return count;
}

/* Largest difference relative to the largest reference magnitude, per quantity. */
static void compare(const char *name, const double *ours, const double *ref) {
    static const char *quantity[3] = {"position", "velocity", "angular velocity"};
    for (int q = 0; q < 3; ++q) {
        double diff = 0.0, scale = 0.0;
        int worst = 0;
        for (int i = 0; i < BED_N; ++i)
            for (int d = 0; d < 3; ++d) {
                const double a = ours[9 * i + 3 * q + d], r = ref[9 * i + 3 * q + d];
                if (fabs(a - r) > diff) {
                    diff = fabs(a - r);
                    worst = i;
                }
                if (fabs(r) > scale) scale = fabs(r);
            }
        const double rel = diff / scale;
        print_message("  %-32s %-16s max |diff| / max |ref| = %.3g (particle %d)\n", name,
                      quantity[q], rel, worst);
        if (!(rel <= PARITY_TOLERANCE))
            fail_msg("%s: %s differs from LAMMPS by %.3g relative (> %.0e) at particle %d",
                     name, quantity[q], rel, PARITY_TOLERANCE, worst);
    }
}

static void test_lammps_parity(void **state) {
    const parity_case *pc = *state;
    const int steps = test_quick() ? 1000 : 2000; /* 1000: most have landed */
    static bed b;
    static double ref[9 * BED_N], ours[9 * BED_N];
    make_bed(&b);
    char dir[] = "/tmp/gran-walls-XXXXXX";
    assert_non_null(mkdtemp(dir));
    write_lammps_inputs(pc, &b, dir, steps);
    run_lammps(dir, ref);
    size_t pair_steps = 0;
    const int touched = run_libgran(pc, &b, steps, ours, &pair_steps);
    /* a Hooke pair contact lasts about 55 steps, pi sqrt(meff / kn) with meff ~ 0.25 (a
       Hertz one longer): pair-contact steps / 55 estimates the number of collisions */
    print_message("  %-32s %d of %d touched the floor; ~%zu pair collisions\n", pc->name,
                  touched, BED_N, pair_steps / 55);
    assert_true(touched > BED_N / 2);
    assert_true(pair_steps / 55 >= 50);
    compare(pc->name, ours, ref);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static parity_case parity_cases[] = {
    {"floor gran/hooke", GRAN_HOOKE, 1, GRAN_HOOKE, 0},
    {"floor gran/hooke/history", GRAN_HOOKE_HISTORY, 1, GRAN_HOOKE_HISTORY, 0},
    {"floor gran/hertz/history", GRAN_HERTZ_HISTORY, 1, GRAN_HERTZ_HISTORY, 0},
    {"floor hertz/history Kt,gt", GRAN_HERTZ_HISTORY, 1, GRAN_HERTZ_HISTORY, 1},
    {"floor hertz/history, pairs hooke/h", GRAN_HOOKE_HISTORY, 1, GRAN_HERTZ_HISTORY, 0},
    {"floor with the pair law (hooke/h)", GRAN_HOOKE_HISTORY, 0, GRAN_HOOKE_HISTORY, 0},
};

/* ---- 2. static overlap ---------------------------------------------------------------- */

/* A sphere set down touching a plane, with gravity into it and critical damping, comes to
 * rest where the elastic force carries its weight: overlap static_overlap() to 1e-6
 * (the damped transient has decayed by far more after 5000 steps; round-off in a position
 * near 1 is ~1e-10 of a 1e-6 overlap). Velocity Verlet has force balance as an exact
 * fixed point, so nothing of the timestep remains. The particle then pushes the wall
 * with its weight, m g along gravity. Every axis and both sides for Hooke; the two Hertz
 * laws on a floor check that the Hertz radius is R (hertz/history) and d = 2R (hertzian). */
static void settle_on_plane(gran_model model, int axis, int side) {
    const double kn = 2e5, gravity = 1.0, position = 0.3;
    const double m = sphere_mass(R, RHO);
    const double delta = static_overlap(model, kn, m * gravity);
    static const int closed[3] = {0, 0, 0};
    double g[3] = {0, 0, 0}, x[3] = {0.1, -0.2, 0.15};
    g[axis] = -side * gravity;
    x[axis] = position + side * R;
    gran_system *sys = one_sphere(closed, model, kn, critical_gamma(model, kn, m, delta), 0.5,
                                  g, x, NULL, NULL);
    int id = -1;
    assert_ok(gran_add_wall_plane(sys, axis, position, side, &id), sys);
    assert_int_equal(id, 0);
    double f[3];
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    assert_true(f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0); /* before the first step */
    assert_ok(gran_step(sys, 5000), sys);
    const sphere_state s = get_sphere(sys);
    const double overlap = R - side * (s.x[axis] - position);
    print_message("  %-18s axis %d side %+d: overlap %.10g, analytic %.10g\n",
                  gran_model_name(model), axis, side, overlap, delta);
    assert_rel(overlap, delta, 1e-6, "static overlap");
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    for (int d = 0; d < 3; ++d) assert_abs(f[d], m * g[d], 1e-6 * m * gravity, "wall force");
    gran_destroy(sys);
}

static void test_static_overlap(void **state) {
    (void)state;
    for (int axis = 0; axis < 3; ++axis)
        for (int side = -1; side <= 1; side += 2) settle_on_plane(GRAN_HOOKE, axis, side);
    settle_on_plane(GRAN_HERTZ_HISTORY, 2, +1);
    settle_on_plane(GRAN_HERTZIAN, 2, +1);
}

/* ---- 3. sliding to rolling ------------------------------------------------------------- */

/* A sphere launched at v0 along x without spin on a floor slides: Coulomb friction mu m g
 * decelerates it (dv/dt = -mu g) and spins it up (R domega/dt = 5/2 mu g, I = 2/5 m R^2), so
 * the slip v - omega R falls at 7/2 mu g and vanishes at t = 2 v0 / (7 mu g), where v =
 * omega R = 5/7 v0; then it rolls on. The normal force stays the weight, since the sphere
 * starts at rest at its static overlap, and while sliding the law is exactly Coulomb's, so
 * the time comes out within 1e-4; 2% allows for the tangential spring, which loads in a
 * fraction of a step here. The speed at that moment is 5/7 v0 for any tangential law,
 * since friction leaves the angular momentum about the contact point, m R (v + 2/5 omega
 * R), as it was; that holds to round-off all along. Once the contact sticks, the spring
 * rings: the slip swings by up to 3.5 mu g / omega_t, omega_t = sqrt(3.5 kt / m), which is
 * 3% of v0 for Hertz (kt scaled by sqrt(R delta) ~ 0.01) and far less for Hooke; 5% is
 * the bound that tells sticking from sliding on. */
static void slide_to_roll(gran_model model) {
    const double kn = 2e5, xmu = 0.5, gravity = 1.0, v0 = 1.0;
    const double m = sphere_mass(R, RHO);
    static const int periodic[3] = {1, 1, 0};
    const double g[3] = {0, 0, -gravity}, v[3] = {v0, 0, 0};
    const double x[3] = {0, 0, -4.0 + R - static_overlap(model, kn, m * gravity)};
    gran_system *sys = one_sphere(periodic, model, kn, 50.0, xmu, g, x, v, NULL);
    assert_ok(gran_add_wall_plane(sys, 2, -4.0, +1, NULL), sys);

    const double t_roll = 2.0 * v0 / (7.0 * xmu * gravity);
    const int steps = (int)(1.5 * t_roll / DT);
    double slip_prev = v0, v_prev = v0, t_measured = -1.0, v_measured = 0.0, ring = 0.0;
    for (int k = 1; k <= steps; ++k) {
        assert_ok(gran_step(sys, 1), sys);
        const sphere_state s = get_sphere(sys);
        const double slip = s.v[0] - R * s.w[1];
        if (t_measured < 0.0 && slip <= 0.0) { /* interpolated zero crossing */
            const double before = slip_prev / (slip_prev - slip);
            t_measured = gran_current_time(sys) - DT * (1.0 - before);
            v_measured = v_prev + before * (s.v[0] - v_prev);
        }
        if (t_measured >= 0.0 && fabs(slip) > ring) ring = fabs(slip);
        assert_rel(s.v[0] + 0.4 * R * s.w[1], v0, 1e-10, "angular momentum about the contact");
        slip_prev = slip;
        v_prev = s.v[0];
    }
    const sphere_state s = get_sphere(sys);
    print_message("  %-18s rolls at t = %.6g (Coulomb %.6g) at v = %.6g (5/7 v0 = %.6g); "
                  "then |slip| <= %.3g\n", gran_model_name(model), t_measured, t_roll,
                  v_measured, 5.0 / 7.0 * v0, ring);
    assert_true(t_measured > 0.0);
    assert_rel(t_measured, t_roll, 0.02, "time to rolling");
    assert_rel(v_measured, 5.0 / 7.0 * v0, 0.01, "rolling speed");
    assert_true(ring <= 0.05 * v0);
    assert_abs(s.v[1], 0.0, 1e-12, "sideways speed");
    gran_destroy(sys);
}

/* Frozen particles do not touch walls (they could not move away): a frozen sphere pressed
 * into a floor feels nothing and the floor nothing of it; released, the same sphere is
 * pushed out with the elastic force kn delta (Hooke, undamped, at the first evaluation). */
static void test_frozen_particles_ignore_walls(void **state) {
    (void)state;
    const double kn = 2e5, delta = 0.01 * R;
    static const int closed[3] = {0, 0, 0};
    const double g[3] = {0, 0, 0}, x[3] = {0.0, 0.0, R - delta};
    gran_system *sys = one_sphere(closed, GRAN_HOOKE_HISTORY, kn, 0.0, 0.5, g, x, NULL, NULL);
    int id;
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, 1, &id), sys);
    assert_ok(gran_set_frozen(sys, 0, 1), sys);
    assert_ok(gran_track_contacts(sys, 1), sys);
    assert_ok(gran_step(sys, 10), sys);
    double f[3];
    size_t count = 99;
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    assert_true(f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0);
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    assert_int_equal(count, 0);
    const sphere_state frozen = get_sphere(sys);
    assert_true(frozen.x[2] == x[2]);
    assert_ok(gran_set_frozen(sys, 0, 0), sys);
    assert_ok(gran_step(sys, 1), sys);
    assert_ok(gran_get_contacts(sys, NULL, 0, &count), sys);
    assert_int_equal(count, 1);
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    assert_rel(-f[2], kn * delta, 0.05, "push of the released sphere"); /* moved 1 step */
    gran_destroy(sys);
}

static void test_sliding_to_rolling(void **state) {
    (void)state;
    slide_to_roll(GRAN_HOOKE_HISTORY);
    slide_to_roll(GRAN_HERTZ_HISTORY);
}

/* ---- 4. cylinder containment ------------------------------------------------------------- */

/* A sphere inside a cylinder (off-center axis, each axis in turn) is fired radially
 * outward, a few steps from the wall, with an extra axial velocity. Undamped Hooke
 * contact is a harmonic half-oscillation: the deepest overlap is v / omega, omega =
 * sqrt(kn / m), and the sphere leaves with its radial velocity reversed. The ratio of the
 * step's travel to that overlap is omega dt = 0.06 at every speed, so the step resolves
 * all speeds alike; the top speed is set instead by keeping the overlap small, v / omega =
 * R / 5. Tolerance 2% on the overlap and 1% on the return speed: Verlet's error is
 * (omega dt)^2 ~ 0.4%. No tangential force acts (gran/hooke with gamma_n = 0 has none),
 * so the axial velocity comes through exactly. */
static void bounce_in_cylinder(int axis, double speed) {
    const double kn = 2e5, radius = 3.0, c1 = 1.0, c2 = -0.5, theta = 0.7;
    const double omega = sqrt(kn / sphere_mass(R, RHO));
    const int e1 = (axis + 1) % 3, e2 = (axis + 2) % 3;
    int periodic[3] = {0, 0, 0};
    periodic[axis] = 1;
    double x[3], v[3], u[3] = {0, 0, 0};
    u[e1] = cos(theta);
    u[e2] = sin(theta);
    const double start = radius - R - 3.5 * speed * DT;
    x[axis] = 0.0;
    x[e1] = c1 + start * u[e1];
    x[e2] = c2 + start * u[e2];
    for (int d = 0; d < 3; ++d) v[d] = speed * u[d];
    v[axis] = 0.5 * speed;
    static const double g0[3] = {0, 0, 0};
    gran_system *sys = one_sphere(periodic, GRAN_HOOKE, kn, 0.0, 0.5, g0, x, v, NULL);
    assert_ok(gran_add_wall_cylinder(sys, axis, c1, c2, radius, NULL), sys);

    double deepest = 0.0;
    int touched = 0, left = 0;
    for (int k = 0; k < 1000 && left < 10; ++k) { /* ~55 steps to leave; 1000 is a guard */
        assert_ok(gran_step(sys, 1), sys);
        const sphere_state s = get_sphere(sys);
        const double overlap = hypot(s.x[e1] - c1, s.x[e2] - c2) + R - radius;
        if (overlap > deepest) deepest = overlap;
        touched |= overlap > 0.0;
        if (touched && overlap <= 0.0) ++left; /* a few more steps, still inside */
    }
    assert_true(left == 10);
    const sphere_state s = get_sphere(sys);
    const double dist = hypot(s.x[e1] - c1, s.x[e2] - c2);
    const double radial = ((s.x[e1] - c1) * s.v[e1] + (s.x[e2] - c2) * s.v[e2]) / dist;
    const double across = (s.x[e1] - c1) * s.v[e2] - (s.x[e2] - c2) * s.v[e1];
    print_message("  axis %d v %8.4g: deepest overlap %.6g (v/omega %.6g), back at %.6g\n",
                  axis, speed, deepest, speed / omega, -radial);
    assert_rel(deepest, speed / omega, 0.02, "deepest overlap");
    assert_true(dist + R < radius);
    assert_rel(-radial, speed, 0.01, "inward speed after the bounce");
    assert_abs(across / dist, 0.0, 1e-9 * speed, "tangential speed after the bounce");
    assert_rel(s.v[axis], 0.5 * speed, 1e-12, "axial speed");
    gran_destroy(sys);
}

static void test_cylinder_containment(void **state) {
    (void)state;
    const double omega = sqrt(2e5 / sphere_mass(R, RHO));
    const double speeds[5] = {0.01, 0.1, 1.0, 10.0, 0.2 * R * omega};
    for (int axis = 0; axis < 3; ++axis)
        for (int k = 0; k < 5; ++k) bounce_in_cylinder(axis, speeds[k]);
}

/* ---- 5. wiggled floor ---------------------------------------------------------------- */

/* A floor wiggled along its normal, started after the sphere on it has settled (so that
 * t counts from the call): displacement A - A cos(2 pi t/T), velocity (2 pi A/T)
 * sin(2 pi t/T), to 1e-12 of A (the time is a sum of steps). The peak acceleration
 * A (2 pi/T)^2 = 0.39 g keeps the sphere on the floor, and the contact (omega = 618,
 * critically damped) follows a drive of 2 pi/T = 6.3 quasi-statically: the overlap stays
 * within the static overlap delta of delta, 0.39 delta from the load plus the transient
 * of the start. Stopped (amplitude 0) the floor stays where it is, and once the sphere is
 * at rest again it presses on it with its weight. */
static void test_wiggled_floor(void **state) {
    (void)state;
    const double kn = 2e5, gravity = 1.0, floor_z = 0.25, amplitude = 0.01, period = 1.0;
    const double m = sphere_mass(R, RHO), delta = m * gravity / kn;
    static const int periodic[3] = {1, 1, 0};
    const double g[3] = {0, 0, -gravity}, x[3] = {0.2, 0.3, floor_z + R};
    gran_system *sys = one_sphere(periodic, GRAN_HOOKE, kn,
                                  critical_gamma(GRAN_HOOKE, kn, m, delta), 0.5, g, x, NULL,
                                  NULL);
    int id = -1;
    assert_ok(gran_add_wall_plane(sys, 2, floor_z, +1, &id), sys);
    assert_ok(gran_step(sys, 1000), sys);
    double d[3], vw[3];
    assert_ok(gran_get_wall_motion(sys, id, d, vw), sys);
    for (int k = 0; k < 3; ++k) {
        assert_true(d[k] == 0.0);
        assert_true(vw[k] == 0.0);
    }

    assert_ok(gran_set_wall_wiggle(sys, id, 2, amplitude, period), sys);
    const double t0 = gran_current_time(sys), w = 2.0 * M_PI / period;
    const int steps = (int)(1.25 * period / DT), every = test_quick() ? 1250 : 97;
    double worst = 0.0;
    for (int k = 0; k < steps; k += every) {
        assert_ok(gran_step(sys, every), sys);
        const double t = gran_current_time(sys) - t0;
        assert_ok(gran_get_wall_motion(sys, id, d, vw), sys);
        assert_abs(d[2], amplitude - amplitude * cos(w * t), 1e-12 * amplitude, "wiggle z");
        assert_abs(vw[2], amplitude * w * sin(w * t), 1e-12 * amplitude, "wiggle vz");
        for (int j = 0; j < 2; ++j) {
            assert_true(d[j] == 0.0);
            assert_true(vw[j] == 0.0);
        }
        const sphere_state s = get_sphere(sys);
        const double overlap = floor_z + d[2] + R - s.x[2];
        if (fabs(overlap - delta) > worst) worst = fabs(overlap - delta);
    }
    print_message("  carried: overlap within %.3g of the static %.3g\n", worst, delta);
    assert_true(worst <= delta);

    double stopped[3];
    assert_ok(gran_get_wall_motion(sys, id, stopped, NULL), sys);
    assert_ok(gran_set_wall_wiggle(sys, id, 2, 0.0, period), sys);
    assert_ok(gran_step(sys, 5000), sys);
    assert_ok(gran_get_wall_motion(sys, id, d, vw), sys);
    for (int k = 0; k < 3; ++k) {
        assert_true(d[k] == stopped[k]);
        assert_true(vw[k] == 0.0);
    }
    double f[3];
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    print_message("  stopped at %.6g: wall force %.10g, weight %.10g\n", stopped[2], f[2],
                  m * gravity);
    assert_rel(f[2], -m * gravity, 1e-6, "wall force after the wiggle");
    assert_abs(f[0], 0.0, 1e-9 * m * gravity, "wall force x");
    assert_abs(f[1], 0.0, 1e-9 * m * gravity, "wall force y");
    const sphere_state s = get_sphere(sys);
    assert_rel(floor_z + stopped[2] + R - s.x[2], delta, 1e-6, "overlap after the wiggle");
    gran_destroy(sys);
}

/* ---- 6. shear ---------------------------------------------------------------------------- */

/* A floor sheared at V along an in-plane axis under a sphere at rest on it: the contact
 * slides, so friction is exactly the cap xmu |Fn| (|Fn| = m g at rest) and drags the
 * sphere along +V, which also spins it. As in sliding_to_rolling(), the contact-point
 * velocity v + omega x (-R z) gains 7/2 mu g until it equals V, at t = 2 V / (7 mu g);
 * then the sphere rolls on the belt at v = 2/7 V (1%: the Hooke spring's ring after
 * sticking is ~0.3% of the slip there, and the same here). The
 * shear is a surface motion: the wall's own displacement and velocity stay zero. */
static void shear_floor(int axis) {
    const double kn = 2e5, xmu = 0.4, gravity = 1.0, speed = 0.5;
    const double m = sphere_mass(R, RHO), delta = m * gravity / kn;
    static const int periodic[3] = {1, 1, 0};
    const double g[3] = {0, 0, -gravity}, x[3] = {0, 0, R - delta};
    gran_system *sys = one_sphere(periodic, GRAN_HOOKE_HISTORY, kn, 50.0, xmu, g, x, NULL,
                                  NULL);
    int id = -1;
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, &id), sys);
    assert_ok(gran_set_wall_shear(sys, id, axis, speed), sys);
    const double t_stick = 2.0 * speed / (7.0 * xmu * gravity);
    assert_ok(gran_step(sys, (int64_t)(0.5 * t_stick / DT)), sys);
    double f[3], d[3], vw[3];
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    print_message("  shear along %d, sliding: wall force (%.8g, %.8g, %.8g), mu m g = %.8g\n",
                  axis, f[0], f[1], f[2], xmu * m * gravity);
    assert_rel(f[2], -m * gravity, 1e-6, "normal force while sliding");
    assert_rel(f[axis], xmu * f[2], 1e-9, "friction while sliding");
    assert_abs(f[1 - axis], 0.0, 1e-12, "friction across the shear");
    assert_ok(gran_get_wall_motion(sys, id, d, vw), sys);
    for (int k = 0; k < 3; ++k) assert_true(d[k] == 0.0 && vw[k] == 0.0);

    assert_ok(gran_step(sys, (int64_t)(t_stick / DT)), sys);
    const sphere_state s = get_sphere(sys);
    /* x component of omega x (-R z) is -R w_y; its y component is R w_x */
    const double contact = axis == 0 ? s.v[0] - R * s.w[1] : s.v[1] + R * s.w[0];
    print_message("  shear along %d, rolling: v = %.6g (2/7 V = %.6g), contact point %.6g\n",
                  axis, s.v[axis], 2.0 / 7.0 * speed, contact);
    assert_rel(s.v[axis], 2.0 / 7.0 * speed, 0.01, "speed on the sheared floor");
    assert_rel(contact, speed, 0.01, "contact-point speed on the sheared floor");
    gran_destroy(sys);
}

/* A sphere resting at the bottom of a drum (gravity along -e2, perpendicular to the axis
 * a, with e1 = a + 1, e2 = a + 2 cyclic) that starts turning right-handed about a: there
 * the surface moves as a x (-e2) = +e1, so friction, sliding at first (|Ft| = xmu |Fn|),
 * pulls the sphere along +e1 and up the side: its angle about the axis grows. */
static void turn_drum(int axis) {
    const double kn = 2e5, xmu = 0.4, gravity = 1.0, speed = 0.5, radius = 2.0;
    const double c1 = 0.3, c2 = -0.2, m = sphere_mass(R, RHO), delta = m * gravity / kn;
    const int e1 = (axis + 1) % 3, e2 = (axis + 2) % 3;
    int periodic[3] = {0, 0, 0};
    periodic[axis] = 1;
    double g[3] = {0, 0, 0}, x[3];
    g[e2] = -gravity;
    x[axis] = 0.4;
    x[e1] = c1;
    x[e2] = c2 - (radius - R + delta);
    const double gamma_n = critical_gamma(GRAN_HOOKE_HISTORY, kn, m, delta);
    gran_system *sys = one_sphere(periodic, GRAN_HOOKE_HISTORY, kn, gamma_n, xmu, g, x, NULL,
                                  NULL);
    int id = -1;
    assert_ok(gran_add_wall_cylinder(sys, axis, c1, c2, radius, &id), sys);
    assert_ok(gran_set_wall_shear(sys, id, axis, speed), sys);
    assert_ok(gran_step(sys, 20), sys);
    double f[3];
    assert_ok(gran_get_wall_force(sys, id, f), sys);
    assert_true(f[e1] < 0.0); /* the sphere is pulled +e1, so it pulls the wall -e1 */
    assert_rel(-f[e1], xmu * fabs(f[e2]), 1e-3, "drum friction while sliding");
    assert_abs(f[axis], 0.0, 1e-12, "drum force along its axis");

    assert_ok(gran_step(sys, 3000), sys);
    const sphere_state s = get_sphere(sys);
    const double angle = atan2(s.x[e2] - c2, s.x[e1] - c1) + M_PI / 2.0;
    print_message("  drum about %d: sphere turned %.4g rad, v_e1 = %.4g\n", axis, angle,
                  s.v[e1]);
    assert_true(angle > 1e-3);
    assert_true(s.v[e1] > 0.0);
    gran_destroy(sys);
}

static void test_shear(void **state) {
    (void)state;
    shear_floor(0);
    shear_floor(1);
    for (int axis = 0; axis < 3; ++axis) turn_drum(axis);
}

/* ---- 7. bad input ------------------------------------------------------------------------ */

/* Three spheres moving in a drum (wall 1, axis z, turning, with the pair law) on a wiggled
 * floor (wall 0, with its own law), stepped into contact. */
static gran_system *bad_input_scene(void) {
    static const double lo[3] = {-3, -3, 0}, hi[3] = {3, 3, 6}, g[3] = {0, 0, -1};
    static const int closed[3] = {0, 0, 0};
    static const double x[9] = {0, 0, 0.6, 1.2, 0.3, 0.55, -1.0, -1.0, 1.5};
    static const double v[9] = {1, 0, -1, -0.5, 0.5, 0, 0, 0, -2};
    static const double r[3] = {0.5, 0.5, 0.5}, rho[3] = {1, 1, 1};
    gran_system *sys = make_system(lo, hi, closed, DT, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 1);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_add_particles(sys, 3, x, v, NULL, r, rho, NULL), sys);
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, +1, NULL), sys);
    assert_ok(gran_add_wall_cylinder(sys, 2, 0.0, 0.0, 2.5, NULL), sys);
    assert_ok(gran_set_wall_pair_style(sys, 0, GRAN_HERTZ_HISTORY, 3e5, 80, 0.3, 1), sys);
    assert_ok(gran_set_wall_wiggle(sys, 0, 2, 0.01, 0.1), sys);
    assert_ok(gran_set_wall_shear(sys, 1, 2, 0.3), sys);
    assert_ok(gran_step(sys, 50), sys);
    return sys;
}

/* expr fails with `status` and a message naming `needle`, and changes nothing visible. */
#define assert_rejected(sys, expr, status, needle)                                       \
    do {                                                                                 \
        snapshot before_ = take_snapshot(sys);                                           \
        wall_snapshot walls_ = take_walls(sys);                                          \
        assert_status_msg(expr, status, sys, needle);                                    \
        assert_unchanged(sys, &before_);                                                 \
        assert_walls_unchanged(sys, &walls_);                                            \
        free_snapshot(&before_);                                                         \
    } while (0)

static void test_bad_input(void **state) {
    (void)state;
    gran_system *sys = bad_input_scene(), *twin = bad_input_scene();
    int id = 77;
    const double nan = NAN, inf = INFINITY;
    double out[3];

    /* adding walls */
    assert_rejected(sys, gran_add_wall_plane(sys, 3, 0.0, 1, &id), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_add_wall_plane(sys, -1, 0.0, 1, &id), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_add_wall_plane(sys, 2, 0.0, 0, &id), GRAN_ERR_INVALID, "side");
    assert_rejected(sys, gran_add_wall_plane(sys, 2, 0.0, 2, &id), GRAN_ERR_INVALID, "side");
    assert_rejected(sys, gran_add_wall_plane(sys, 2, 0.0, -2, &id), GRAN_ERR_INVALID, "side");
    assert_rejected(sys, gran_add_wall_plane(sys, 2, nan, 1, &id), GRAN_ERR_INVALID,
                    "position");
    assert_rejected(sys, gran_add_wall_plane(sys, 2, -inf, 1, &id), GRAN_ERR_INVALID,
                    "position");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 3, 0, 0, 1, &id), GRAN_ERR_INVALID,
                    "axis");
    assert_rejected(sys, gran_add_wall_cylinder(sys, -1, 0, 0, 1, &id), GRAN_ERR_INVALID,
                    "axis");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 2, 0, 0, 0.0, &id), GRAN_ERR_INVALID,
                    "radius");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 2, 0, 0, -1.0, &id), GRAN_ERR_INVALID,
                    "radius");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 2, 0, 0, nan, &id), GRAN_ERR_INVALID,
                    "radius");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 2, 0, 0, inf, &id), GRAN_ERR_INVALID,
                    "radius");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 2, nan, 0, 1, &id), GRAN_ERR_INVALID,
                    "c1");
    assert_rejected(sys, gran_add_wall_cylinder(sys, 2, 0, inf, 1, &id), GRAN_ERR_INVALID,
                    "c2");
    assert_int_equal(id, 77);

    /* wall ids that name no wall, for every call that takes one (there are 2 walls) */
    const int bad_ids[2] = {-1, 2};
    for (int k = 0; k < 2; ++k) {
        const int b = bad_ids[k];
        const int64_t p = 0;
        const double zero[3] = {0, 0, 0};
        char id_text[16]; /* the message names the id */
        snprintf(id_text, sizeof id_text, "id %d", b);
        assert_rejected(sys, gran_set_wall_pair_style(sys, b, GRAN_HOOKE, 1e5, 10, 0.5, 1),
                        GRAN_ERR_RANGE, id_text);
        assert_rejected(sys, gran_set_wall_tangential(sys, b, 1e4, 5), GRAN_ERR_RANGE, id_text);
        assert_rejected(sys, gran_set_wall_wiggle(sys, b, 2, 0.1, 1), GRAN_ERR_RANGE, id_text);
        assert_rejected(sys, gran_set_wall_shear(sys, b, 0, 0.1), GRAN_ERR_RANGE, id_text);
        assert_rejected(sys, gran_get_wall_force(sys, b, out), GRAN_ERR_RANGE, id_text);
        assert_rejected(sys, gran_get_wall_motion(sys, b, out, out), GRAN_ERR_RANGE, id_text);
        assert_rejected(sys, gran_get_wall_contact_history(sys, p, b, out), GRAN_ERR_RANGE,
                        id_text);
        assert_rejected(sys, gran_set_wall_contact_history(sys, p, b, zero), GRAN_ERR_RANGE,
                        id_text);
    }

    /* the wall's own law */
    assert_rejected(sys, gran_set_wall_pair_style(sys, 1, (gran_model)4, 1e5, 10, 0.5, 1),
                    GRAN_ERR_INVALID, "model");
    assert_rejected(sys, gran_set_wall_pair_style(sys, 1, GRAN_HOOKE, 0.0, 10, 0.5, 1),
                    GRAN_ERR_INVALID, "kn");
    assert_rejected(sys, gran_set_wall_pair_style(sys, 1, GRAN_HOOKE, nan, 10, 0.5, 1),
                    GRAN_ERR_INVALID, "kn");
    assert_rejected(sys, gran_set_wall_pair_style(sys, 1, GRAN_HOOKE, 1e5, -1, 0.5, 1),
                    GRAN_ERR_INVALID, "gamma_n");
    assert_rejected(sys, gran_set_wall_pair_style(sys, 1, GRAN_HOOKE, 1e5, 10, -0.5, 1),
                    GRAN_ERR_INVALID, "xmu");
    assert_rejected(sys, gran_set_wall_pair_style(sys, 1, GRAN_HOOKE, 1e5, 10, 0.5, 2),
                    GRAN_ERR_INVALID, "dampflag");
    assert_rejected(sys, gran_set_wall_tangential(sys, 0, -1.0, 5), GRAN_ERR_INVALID, "kt");
    assert_rejected(sys, gran_set_wall_tangential(sys, 0, inf, 5), GRAN_ERR_INVALID, "kt");
    assert_rejected(sys, gran_set_wall_tangential(sys, 0, 1e4, -5), GRAN_ERR_INVALID,
                    "gamma_t");
    /* wall 1 uses the pair law: nothing of its own to override */
    assert_rejected(sys, gran_set_wall_tangential(sys, 1, 1e4, 5), GRAN_ERR_STATE,
                    "gran_set_wall_pair_style");

    /* wiggle */
    assert_rejected(sys, gran_set_wall_wiggle(sys, 0, 3, 0.1, 1.0), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_wiggle(sys, 0, -1, 0.1, 1.0), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_wiggle(sys, 0, 2, nan, 1.0), GRAN_ERR_INVALID,
                    "amplitude");
    assert_rejected(sys, gran_set_wall_wiggle(sys, 0, 2, inf, 1.0), GRAN_ERR_INVALID,
                    "amplitude");
    const double periods[4] = {0.0, -1.0, NAN, INFINITY};
    for (int k = 0; k < 4; ++k)
        assert_rejected(sys, gran_set_wall_wiggle(sys, 1, 2, 0.1, periods[k]), GRAN_ERR_INVALID,
                        "period");

    /* shear: in the plane for a plane, the own axis for a cylinder */
    assert_rejected(sys, gran_set_wall_shear(sys, 0, 3, 0.1), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_shear(sys, 0, -1, 0.1), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_shear(sys, 0, 2, 0.1), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_shear(sys, 1, 0, 0.1), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_shear(sys, 1, 1, 0.1), GRAN_ERR_INVALID, "axis");
    assert_rejected(sys, gran_set_wall_shear(sys, 0, 0, nan), GRAN_ERR_INVALID, "velocity");

    /* NULL outputs (gran_get_wall_motion's are optional) */
    assert_rejected(sys, gran_get_wall_force(sys, 0, NULL), GRAN_ERR_INVALID, "NULL");
    assert_ok(gran_get_wall_motion(sys, 0, NULL, NULL), sys);

    /* NULL handle: the status is all the caller gets; gran_last_error(NULL) says why */
    assert_status_msg(gran_add_wall_plane(NULL, 2, 0.0, 1, &id), GRAN_ERR_INVALID, NULL,
                      "NULL");
    assert_status_msg(gran_add_wall_cylinder(NULL, 2, 0, 0, 1, &id), GRAN_ERR_INVALID, NULL,
                      "NULL");
    assert_status_msg(gran_set_wall_pair_style(NULL, 0, GRAN_HOOKE, 1e5, 10, 0.5, 1),
                      GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_set_wall_tangential(NULL, 0, 1e4, 5), GRAN_ERR_INVALID, NULL,
                      "NULL");
    assert_status_msg(gran_set_wall_wiggle(NULL, 0, 2, 0.1, 1.0), GRAN_ERR_INVALID, NULL,
                      "NULL");
    assert_status_msg(gran_set_wall_shear(NULL, 0, 0, 0.1), GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_get_wall_force(NULL, 0, out), GRAN_ERR_INVALID, NULL, "NULL");
    assert_status_msg(gran_get_wall_motion(NULL, 0, out, out), GRAN_ERR_INVALID, NULL, "NULL");
    assert_int_equal(gran_wall_count(NULL), 0);
    assert_int_equal(id, 77);

    /* Nothing hidden changed either (laws, wiggles, shears, histories, the pending setup
     * evaluation): the system evolves bit for bit as its twin that saw none of this. */
    assert_ok(gran_step(sys, 50), sys);
    assert_ok(gran_step(twin, 50), twin);
    assert_systems_identical(sys, twin);
    wall_snapshot w_twin = take_walls(twin);
    assert_walls_unchanged(sys, &w_twin);
    gran_destroy(sys);
    gran_destroy(twin);
}

/* From the post-force callback every wall call that changes the system is refused. */
typedef struct {
    gran_status status[6];
    char message[6][256];
    int calls;
} callback_record;

static int try_wall_calls(gran_system *sys, void *user) {
    callback_record *rec = user;
    if (rec->calls++ > 0) return 0;
#define TRY(k, expr)                                                                     \
    do {                                                                                 \
        rec->status[k] = (expr);                                                         \
        snprintf(rec->message[k], sizeof rec->message[k], "%s", gran_last_error(sys));   \
    } while (0)
    TRY(0, gran_add_wall_plane(sys, 2, 0.0, 1, NULL));
    TRY(1, gran_add_wall_cylinder(sys, 2, 0, 0, 1, NULL));
    TRY(2, gran_set_wall_pair_style(sys, 0, GRAN_HOOKE, 1e5, 10, 0.5, 1));
    TRY(3, gran_set_wall_tangential(sys, 0, 1e4, 5));
    TRY(4, gran_set_wall_wiggle(sys, 0, 2, 0.1, 1.0));
    TRY(5, gran_set_wall_shear(sys, 0, 0, 0.1));
#undef TRY
    return 0;
}

static void test_wall_calls_from_callback(void **state) {
    (void)state;
    gran_system *sys = bad_input_scene(), *twin = bad_input_scene();
    callback_record rec;
    memset(&rec, 0, sizeof rec);
    assert_ok(gran_set_post_force_callback(sys, try_wall_calls, &rec), sys);
    assert_ok(gran_set_post_force_callback(twin, NULL, NULL), twin); /* same setup marks */
    assert_ok(gran_step(sys, 20), sys);
    assert_ok(gran_step(twin, 20), twin);
    assert_true(rec.calls > 0);
    for (int k = 0; k < 6; ++k) {
        if (rec.status[k] != GRAN_ERR_STATE || strstr(rec.message[k], "callback") == NULL)
            fail_msg("wall call %d from the callback: %s, %s", k,
                     gran_status_string(rec.status[k]), rec.message[k]);
    }
    assert_int_equal(gran_wall_count(sys), 2);
    assert_systems_identical(sys, twin);
    gran_destroy(sys);
    gran_destroy(twin);
}

int main(void) {
    enum { NPARITY = sizeof parity_cases / sizeof parity_cases[0] };
    static const struct CMUnitTest fixed[] = {
        cmocka_unit_test(test_static_overlap),
        cmocka_unit_test(test_frozen_particles_ignore_walls),
        cmocka_unit_test(test_sliding_to_rolling),
        cmocka_unit_test(test_cylinder_containment),
        cmocka_unit_test(test_wiggled_floor),
        cmocka_unit_test(test_shear),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_wall_calls_from_callback),
    };
    enum { NFIXED = sizeof fixed / sizeof fixed[0] };
    struct CMUnitTest tests[NPARITY + NFIXED];
    for (int k = 0; k < NPARITY; ++k) {
        struct CMUnitTest t = {parity_cases[k].name, test_lammps_parity, NULL, NULL,
                               &parity_cases[k]};
        tests[k] = t;
    }
    memcpy(&tests[NPARITY], fixed, sizeof fixed);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
