/* Parity with LAMMPS: the same system run by LAMMPS (the Debian `lmp` binary) and by
 * libgran agrees to a relative 1e-8 after 2000 steps. LAMMPS is the independent
 * reference: each case writes a data file and an input script, runs lmp, reads its
 * dump back and compares with libgran's state. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <unistd.h>

enum { STEPS = 2000 };
static const double TOLERANCE = 1e-8;

typedef enum { GAS, MONO_GAS, CHUTE } scene;

typedef struct {
    const char *name;
    scene kind;
    gran_model model;
    double kn, gamma_n, xmu;
    int dampflag;
    int tangential; /* 1: override kt and gamma_t */
    double kt, gamma_t;
    int limit_damping;
} parity_case;

typedef struct {
    size_t n, nfrozen; /* the first nfrozen particles are frozen */
    double lo[3], hi[3];
    int periodic[3];
    double g[3];
    double dt;
    double *x, *v, *omega, *radius, *density;
} setup;

static uint64_t rng_state;
static double uniform(void) { return splitmix_uniform(&rng_state); }

static void allocate(setup *s, size_t n) {
    s->n = n;
    s->x = calloc(3 * n, sizeof(double));
    s->v = calloc(3 * n, sizeof(double));
    s->omega = calloc(3 * n, sizeof(double));
    s->radius = calloc(n, sizeof(double));
    s->density = calloc(n, sizeof(double));
}

static void release(setup *s) {
    free(s->x); free(s->v); free(s->omega); free(s->radius); free(s->density);
}

/* Particles on a jittered cubic lattice of spacing a starting at z0, with random
 * velocities and spins; polydisperse radii. */
static void fill_lattice(setup *s, size_t first, size_t count, const int cells[3], double a,
                         double z0, double jitter, double speed) {
    for (size_t k = 0; k < count; ++k) {
        size_t i = first + k;
        size_t c[3] = {k % (size_t)cells[0], (k / (size_t)cells[0]) % (size_t)cells[1],
                       k / ((size_t)cells[0] * (size_t)cells[1])};
        for (int d = 0; d < 3; ++d) {
            double base = d == 2 ? z0 : s->lo[d];
            s->x[3 * i + d] = base + (c[d] + 0.5) * a + jitter * a * (uniform() - 0.5);
            s->v[3 * i + d] = speed * (2.0 * uniform() - 1.0);
            s->omega[3 * i + d] = speed * (2.0 * uniform() - 1.0);
        }
        s->radius[i] = 0.4 + 0.1 * uniform();
        s->density[i] = 1.0 + 0.5 * uniform();
    }
}

/* A 1000-particle granular gas in a fully periodic box, packing fraction ~0.25. */
static void make_gas(setup *s) {
    const int cells[3] = {10, 10, 10};
    const double a = 1.15;
    allocate(s, 1000);
    s->nfrozen = 0;
    for (int d = 0; d < 3; ++d) {
        s->lo[d] = 0.0;
        s->hi[d] = cells[d] * a;
        s->periodic[d] = 1;
        s->g[d] = 0.0;
    }
    s->dt = 1e-4;
    fill_lattice(s, 0, 1000, cells, a, 0.0, 0.1, 5.0);
}

/* The same gas with every diameter 1, for the original gran/hertzian. */
static void make_mono_gas(setup *s) {
    make_gas(s);
    for (size_t i = 0; i < s->n; ++i) s->radius[i] = 0.5;
}

/* Flow down a rough incline: a frozen random base, free particles above it, gravity
 * tilted by 26 degrees; periodic in x and y, walls-free open z. */
static void make_chute(setup *s) {
    const int base_cells[3] = {12, 6, 1};
    const int flow_cells[3] = {11, 5, 10};
    const double a_base = 1.0, a_flow = 1.02;
    const size_t nbase = 12 * 6, nflow = 550;
    allocate(s, nbase + nflow);
    s->nfrozen = nbase;
    s->lo[0] = s->lo[1] = 0.0;
    s->hi[0] = 12.0;
    s->hi[1] = 6.0;
    s->lo[2] = -1.0;
    s->hi[2] = 16.0;
    s->periodic[0] = s->periodic[1] = 1;
    s->periodic[2] = 0;
    s->dt = 1e-4;
    fill_lattice(s, 0, nbase, base_cells, a_base, 0.0, 0.1, 0.0);
    for (size_t i = 0; i < nbase; ++i) s->x[3 * i + 2] = 0.5 * uniform();
    fill_lattice(s, nbase, nflow, flow_cells, a_flow, 1.0, 0.02, 1.0);
    for (size_t i = nbase; i < s->n; ++i) s->v[3 * i + 2] -= 3.0; /* thrown onto the base */
    /* the vector LAMMPS derives from `gravity 1.0 vector gx 0 gz` */
    double gx = sin(26.0 * M_PI / 180.0), gz = -cos(26.0 * M_PI / 180.0);
    double length = sqrt(gx * gx + 0.0 * 0.0 + gz * gz);
    s->g[0] = 1.0 * (gx / length);
    s->g[1] = 1.0 * (0.0 / length);
    s->g[2] = 1.0 * (gz / length);
}

static void write_lammps_inputs(const parity_case *pc, const setup *s, const char *dir) {
    char path[512];
    snprintf(path, sizeof path, "%s/data.gran", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "libgran parity case %s\n\n%zu atoms\n2 atom types\n\n", pc->name, s->n);
    static const char *axis[3] = {"x", "y", "z"};
    for (int d = 0; d < 3; ++d)
        fprintf(f, "%.17g %.17g %slo %shi\n", s->lo[d], s->hi[d], axis[d], axis[d]);
    fprintf(f, "\nAtoms # sphere\n\n");
    for (size_t i = 0; i < s->n; ++i)
        fprintf(f, "%zu %d %.17g %.17g %.17g %.17g %.17g\n", i + 1, i < s->nfrozen ? 2 : 1,
                2.0 * s->radius[i], s->density[i], s->x[3 * i], s->x[3 * i + 1], s->x[3 * i + 2]);
    fprintf(f, "\nVelocities\n\n");
    for (size_t i = 0; i < s->n; ++i)
        fprintf(f, "%zu %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, s->v[3 * i],
                s->v[3 * i + 1], s->v[3 * i + 2], s->omega[3 * i], s->omega[3 * i + 1],
                s->omega[3 * i + 2]);
    fclose(f);

    snprintf(path, sizeof path, "%s/in.gran", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "units lj\natom_style sphere\nboundary %s %s %s\ncomm_modify vel yes\n",
            s->periodic[0] ? "p" : "f", s->periodic[1] ? "p" : "f", s->periodic[2] ? "p" : "f");
    fprintf(f, "read_data data.gran\n");
    /* Today's LAMMPS has no gran/hertzian. For spheres of diameter d its factor
       sqrt(delta/d) is 2/d times gran/hertz/history's sqrt(delta d/4), so the original
       style is gran/hertz/history with all four coefficients scaled by 2/d. */
    const int hertzian = pc->model == GRAN_HERTZIAN;
    const double scale = hertzian ? 2.0 / (2.0 * s->radius[0]) : 1.0;
    char kt[64] = "NULL", gt[64] = "NULL";
    if (pc->tangential || hertzian) {
        snprintf(kt, sizeof kt, "%.17g", scale * (pc->tangential ? pc->kt : pc->kn * 2.0 / 7.0));
        snprintf(gt, sizeof gt, "%.17g",
                 scale * (pc->tangential ? pc->gamma_t : 0.5 * pc->gamma_n));
    }
    fprintf(f, "pair_style %s %.17g %s %.17g %s %.17g %d%s\npair_coeff * *\n",
            gran_model_name(hertzian ? GRAN_HERTZ_HISTORY : pc->model), scale * pc->kn, kt,
            scale * pc->gamma_n, gt, pc->xmu, pc->dampflag,
            pc->limit_damping ? " limit_damping" : "");
    fprintf(f, "neighbor 0.1 bin\nneigh_modify delay 0 every 1 check yes\n");
    fprintf(f, "timestep %.17g\n", s->dt);
    fprintf(f, "group frozen type 2\ngroup flow type 1\n");
    if (s->nfrozen) {
        fprintf(f, "neigh_modify exclude group frozen frozen\n");
        fprintf(f, "fix grav all gravity 1.0 vector %.17g 0 %.17g\n",
                sin(26.0 * M_PI / 180.0), -cos(26.0 * M_PI / 180.0));
        fprintf(f, "fix freeze frozen freeze\n");
    }
    fprintf(f, "fix integrate flow nve/sphere\n");
    fprintf(f, "run %d\n", STEPS);
    fprintf(f, "write_dump all custom final.dump id xu yu zu vx vy vz omegax omegay omegaz "
               "modify format float %%.17g sort id\n");
    fclose(f);
}

/* Read the 10 columns of LAMMPS's dump into out (10 values per particle, id order). */
static void read_dump(const char *dir, size_t n, double *out) {
    char path[512], line[1024];
    snprintf(path, sizeof path, "%s/final.dump", dir);
    FILE *f = fopen(path, "r");
    if (!f) fail_msg("LAMMPS wrote no dump %s; see %s/log.lammps", path, dir);
    while (fgets(line, sizeof line, f) && strncmp(line, "ITEM: ATOMS", 11) != 0) {
    }
    for (size_t i = 0; i < n; ++i) {
        long id;
        double *row = &out[10 * i];
        assert_int_equal(fscanf(f, "%ld %lf %lf %lf %lf %lf %lf %lf %lf %lf", &id, &row[0],
                                &row[1], &row[2], &row[3], &row[4], &row[5], &row[6], &row[7],
                                &row[8]), 10);
        assert_int_equal(id, (long)(i + 1));
    }
    fclose(f);
}

static void run_lammps(const char *dir) {
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "cd '%s' && lmp -in in.gran -log log.lammps -screen none", dir);
    int rc = system(cmd);
    if (rc != 0) fail_msg("LAMMPS failed (%d); see %s/log.lammps. Is Debian's lammps installed?", rc, dir);
}

/* The same state from libgran, in the dump's columns (unwrapped positions). */
static void run_libgran(const parity_case *pc, const setup *s, double *out) {
    gran_system *sys = make_system(s->lo, s->hi, s->periodic, s->dt, pc->model, pc->kn,
                                   pc->gamma_n, pc->xmu, pc->dampflag);
    if (pc->tangential) assert_ok(gran_set_tangential(sys, pc->kt, pc->gamma_t), sys);
    assert_ok(gran_set_limit_damping(sys, pc->limit_damping), sys);
    assert_ok(gran_set_gravity(sys, s->g), sys);
    assert_ok(gran_add_particles(sys, s->n, s->x, s->v, s->omega, s->radius, s->density, NULL),
              sys);
    for (size_t i = 0; i < s->nfrozen; ++i) assert_ok(gran_set_frozen(sys, (int64_t)i, 1), sys);
    assert_ok(gran_step(sys, STEPS), sys);
    assert_true(gran_contact_count(sys) > 0);

    double *x = malloc(3 * s->n * sizeof(double)), *v = malloc(3 * s->n * sizeof(double));
    double *w = malloc(3 * s->n * sizeof(double));
    int32_t *image = malloc(3 * s->n * sizeof(int32_t));
    assert_ok(gran_get_positions(sys, x, s->n), sys);
    assert_ok(gran_get_velocities(sys, v, s->n), sys);
    assert_ok(gran_get_omegas(sys, w, s->n), sys);
    assert_ok(gran_get_images(sys, image, s->n), sys);
    for (size_t i = 0; i < s->n; ++i)
        for (int d = 0; d < 3; ++d) {
            out[10 * i + d] = x[3 * i + d] + image[3 * i + d] * (s->hi[d] - s->lo[d]);
            out[10 * i + 3 + d] = v[3 * i + d];
            out[10 * i + 6 + d] = w[3 * i + d];
        }
    free(x); free(v); free(w); free(image);
    gran_destroy(sys);
}

/* The test means something only if most particles collided: count those whose
 * velocity is not the free-flight v0 + g t. */
static void require_collisions(const char *name, const setup *s, const double *ours) {
    size_t collided = 0;
    for (size_t i = s->nfrozen; i < s->n; ++i) {
        double change = 0.0;
        for (int d = 0; d < 3; ++d)
            change += fabs(ours[10 * i + 3 + d] - (s->v[3 * i + d] + s->g[d] * STEPS * s->dt));
        if (change > 1e-6) ++collided;
    }
    printf("  %-28s %zu of %zu free particles collided\n", name, collided, s->n - s->nfrozen);
    assert_true(collided > (s->n - s->nfrozen) / 2);
}

/* Largest difference relative to the largest magnitude, per quantity. */
static void compare(const char *name, const double *ours, const double *ref, size_t n) {
    static const char *quantity[3] = {"position", "velocity", "angular velocity"};
    for (int q = 0; q < 3; ++q) {
        double diff = 0.0, scale = 0.0;
        size_t worst = 0;
        for (size_t i = 0; i < n; ++i)
            for (int d = 0; d < 3; ++d) {
                double a = ours[10 * i + 3 * q + d], b = ref[10 * i + 3 * q + d];
                if (fabs(a - b) > diff) {
                    diff = fabs(a - b);
                    worst = i;
                }
                if (fabs(b) > scale) scale = fabs(b);
            }
        double rel = scale > 0 ? diff / scale : diff;
        printf("  %-28s %-17s max |diff| / max |ref| = %.3g (particle %zu)\n", name,
               quantity[q], rel, worst);
        if (!(rel <= TOLERANCE))
            fail_msg("%s: %s differs from LAMMPS by %.3g relative (> %.0e) at particle %zu",
                     name, quantity[q], rel, TOLERANCE, worst);
    }
}

static void run_case(void **state) {
    const parity_case *pc = *state;
    setup s;
    rng_state = 12345;
    if (pc->kind == GAS) make_gas(&s);
    else if (pc->kind == MONO_GAS) make_mono_gas(&s);
    else make_chute(&s);

    char dir[] = "/tmp/gran-parity-XXXXXX";
    assert_non_null(mkdtemp(dir));
    write_lammps_inputs(pc, &s, dir);
    run_lammps(dir);
    double *ref = malloc(10 * s.n * sizeof(double)), *ours = malloc(10 * s.n * sizeof(double));
    read_dump(dir, s.n, ref);
    run_libgran(pc, &s, ours);
    require_collisions(pc->name, &s, ours);
    compare(pc->name, ours, ref, s.n);

    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
    free(ref);
    free(ours);
    release(&s);
}

static parity_case cases[] = {
    {"gas gran/hooke", GAS, GRAN_HOOKE, 2e5, 50, 0.5, 1, 0, 0, 0, 0},
    {"gas gran/hooke/history", GAS, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 1, 0, 0, 0, 0},
    {"gas gran/hertz/history", GAS, GRAN_HERTZ_HISTORY, 2e5, 50, 0.5, 1, 0, 0, 0, 0},
    {"gas hooke/history Kt,gt", GAS, GRAN_HOOKE_HISTORY, 2e5, 50, 0.3, 1, 1, 7e4, 40, 0},
    {"gas hertz/history Kt,gt", GAS, GRAN_HERTZ_HISTORY, 2e5, 50, 0.3, 1, 1, 7e4, 40, 0},
    {"gas hooke/history damp 0", GAS, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 0, 0, 0, 0, 0},
    {"gas hooke limit_damping", GAS, GRAN_HOOKE, 2e5, 400, 0.5, 1, 0, 0, 0, 1},
    {"gas hooke/hist limit_damping", GAS, GRAN_HOOKE_HISTORY, 2e5, 400, 0.5, 1, 0, 0, 0, 1},
    {"gas hertz/hist limit_damping", GAS, GRAN_HERTZ_HISTORY, 2e5, 400, 0.5, 1, 0, 0, 0, 1},
    {"d=1 gas gran/hertzian", MONO_GAS, GRAN_HERTZIAN, 2e5, 50, 0.5, 1, 0, 0, 0, 0},
    {"d=1 gas hertzian Kt,gt", MONO_GAS, GRAN_HERTZIAN, 2e5, 50, 0.3, 1, 1, 7e4, 40, 0},
    {"chute gran/hooke", CHUTE, GRAN_HOOKE, 2e5, 50, 0.5, 1, 0, 0, 0, 0},
    {"chute gran/hooke/history", CHUTE, GRAN_HOOKE_HISTORY, 2e5, 50, 0.5, 0, 0, 0, 0, 0},
    {"chute gran/hertz/history", CHUTE, GRAN_HERTZ_HISTORY, 2e5, 50, 0.5, 1, 0, 0, 0, 0},
};

int main(void) {
    struct CMUnitTest tests[sizeof cases / sizeof cases[0]];
    size_t count = sizeof cases / sizeof cases[0];
    for (size_t k = 0; k < count; ++k) {
        struct CMUnitTest t = {cases[k].name, run_case, NULL, NULL, &cases[k]};
        tests[k] = t;
    }
    return _cmocka_run_group_tests("parity", tests, count, NULL, NULL);
}
