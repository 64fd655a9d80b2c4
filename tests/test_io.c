/* Input and output ("Input and output" in include/gran.h): LAMMPS data files in, LAMMPS
 * dumps and VTK PolyData out.
 *
 * The references are the data file the test writes (a radius is diameter/2 exactly, a
 * position on a periodic axis is wrapped by LAMMPS's rule, a velocity is what the file
 * says, to the bit, since %.17g reads back to the same double), LAMMPS itself (`lmp`
 * reads the same file and writes its own dump, which must agree with libgran's line by
 * line, bitwise), and Python's xml module for the VTK files (the arrays it parses must
 * be the state, and the walls' geometry must be the analytic one).
 *
 * Everything a test allocates hangs off its fixture and is released in the teardown,
 * which cmocka runs even after a failed assertion, so the suite stays leak-free under
 * Valgrind. Each test works in its own temporary directory, removed in the teardown. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <dirent.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ------------------------------------------------------------------------------------ */
/* Fixture */

enum { MAX_SYSTEMS = 4, MAX_BUFFERS = 96 };

typedef struct {
    gran_system *sys[MAX_SYSTEMS];
    size_t nsys;
    void *buf[MAX_BUFFERS];
    size_t nbuf;
    char dir[64]; /* this test's temporary directory */
} fixture;

static int setup(void **state) {
    fixture *f = calloc(1, sizeof *f);
    *state = f;
    if (!f) return -1;
    strcpy(f->dir, "/tmp/gran-io-XXXXXX");
    return mkdtemp(f->dir) ? 0 : -1;
}

static int teardown(void **state) {
    fixture *f = *state;
    char cmd[128];
    size_t k;
    for (k = 0; k < f->nsys; ++k) gran_destroy(f->sys[k]);
    for (k = 0; k < f->nbuf; ++k) free(f->buf[k]);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", f->dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", f->dir);
    free(f);
    return 0;
}

/* A zeroed buffer of count elements, freed in the teardown. */
static void *scratch(fixture *f, size_t count, size_t size) {
    void *p;
    assert_true(f->nbuf < MAX_BUFFERS);
    p = calloc(count ? count : 1, size);
    assert_non_null(p);
    f->buf[f->nbuf++] = p;
    return p;
}

/* The contact law of examples/c/pour.c: t_c = 0.037 for two unit spheres, dt = t_c/74. */
static const double DT = 5e-4, KN = 2000.0, GAMMA_N = 50.0, XMU = 0.5;

static gran_system *new_system(fixture *f, const double lo[3], const double hi[3],
                               const int periodic[3]) {
    assert_true(f->nsys < MAX_SYSTEMS);
    f->sys[f->nsys] = make_system(lo, hi, periodic, DT, GRAN_HOOKE_HISTORY, KN, GAMMA_N, XMU, 1);
    return f->sys[f->nsys++];
}

/* A system with no box: gran_read_lammps_data takes the file's. */
static gran_system *new_bare_system(fixture *f) {
    assert_true(f->nsys < MAX_SYSTEMS);
    assert_int_equal(gran_create(&f->sys[f->nsys]), GRAN_OK);
    return f->sys[f->nsys++];
}

/* dir/name, in a buffer freed in the teardown. */
static char *in_dir(fixture *f, const char *name) {
    char *path = scratch(f, strlen(f->dir) + strlen(name) + 2, 1);
    sprintf(path, "%s/%s", f->dir, name);
    return path;
}

static void write_text(const char *path, const char *text) {
    FILE *out = fopen(path, "w");
    assert_non_null(out);
    assert_int_equal(fputs(text, out) >= 0, 1);
    assert_int_equal(fclose(out), 0);
}

/* The names in a directory, sorted and joined by spaces ("" when empty). */
static void list_dir(const char *dir, char *out, size_t size) {
    char names[32][256];
    size_t n = 0, k, j;
    DIR *d = opendir(dir);
    struct dirent *e;
    assert_non_null(d);
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
        assert_true(n < 32);
        snprintf(names[n++], sizeof names[0], "%s", e->d_name);
    }
    closedir(d);
    for (k = 1; k < n; ++k) /* insertion sort: a handful of names */
        for (j = k; j > 0 && strcmp(names[j - 1], names[j]) > 0; --j) {
            char t[256];
            strcpy(t, names[j]);
            strcpy(names[j], names[j - 1]);
            strcpy(names[j - 1], t);
        }
    out[0] = '\0';
    for (k = 0; k < n; ++k) {
        if (k) strncat(out, " ", size - strlen(out) - 1);
        strncat(out, names[k], size - strlen(out) - 1);
    }
}

static int have_command(const char *name) {
    char cmd[128];
    snprintf(cmd, sizeof cmd, "command -v %s >/dev/null 2>&1", name);
    return system(cmd) == 0;
}

/* ------------------------------------------------------------------------------------ */
/* A scene, and its LAMMPS data file */

/* Particles on a jittered grid, some of them overlapping (so that a step has contact
 * forces), with LAMMPS ids 7k + 3 (not 1..n, to see that ids are kept) listed in a
 * shuffled order (to see that particles are added in id order). On the periodic axes
 * x and y, some positions are written a period away, outside the box, with the image
 * flag that keeps the unwrapped position. */
typedef struct {
    size_t n;
    double lo[3], hi[3];
    int periodic[3];
    int64_t *id;      /* in id order */
    int32_t *type;
    double *d, *rho, *x, *v, *w; /* x as written in the file */
    int32_t *image;   /* flags as written */
    size_t *file_row; /* the order of the lines: file line k holds particle file_row[k] */
} scene;

static scene make_scene(fixture *f, size_t n) {
    scene s;
    uint64_t rng = 2024;
    const size_t nx = 10, ny = 10, nz = (n + 99) / 100;
    const double spacing = 1.0;
    size_t k, a;
    s.n = n;
    for (a = 0; a < 3; ++a) s.lo[a] = 0.0;
    s.hi[0] = nx * spacing;
    s.hi[1] = ny * spacing;
    s.hi[2] = nz * spacing + 1.0;
    s.periodic[0] = s.periodic[1] = 1;
    s.periodic[2] = 0;
    s.id = scratch(f, n, sizeof *s.id);
    s.type = scratch(f, n, sizeof *s.type);
    s.d = scratch(f, n, sizeof *s.d);
    s.rho = scratch(f, n, sizeof *s.rho);
    s.x = scratch(f, 3 * n, sizeof *s.x);
    s.v = scratch(f, 3 * n, sizeof *s.v);
    s.w = scratch(f, 3 * n, sizeof *s.w);
    s.image = scratch(f, 3 * n, sizeof *s.image);
    s.file_row = scratch(f, n, sizeof *s.file_row);
    for (k = 0; k < n; ++k) {
        const size_t g[3] = {k % nx, (k / nx) % ny, k / (nx * ny)};
        s.id[k] = 7 * (int64_t)k + 3;
        s.type[k] = 1 + (int32_t)(k % 3);
        s.d[k] = 0.85 + 0.3 * splitmix_uniform(&rng);
        s.rho[k] = 1.0 + 2.0 * splitmix_uniform(&rng);
        for (a = 0; a < 3; ++a) {
            double x = s.lo[a] + (g[a] + 0.5) * spacing + 0.05 * (splitmix_uniform(&rng) - 0.5);
            int32_t image = (int32_t)(3.0 * splitmix_uniform(&rng)) - 1; /* -1, 0 or 1 */
            if (a < 2 && k % 5 == 0) { /* written a period away, flag compensating */
                const double period = s.hi[a] - s.lo[a];
                const int shift = k % 10 == 0 ? 1 : -1;
                x += shift * period;
                image -= shift;
            }
            s.x[3 * k + a] = x;
            s.image[3 * k + a] = a < 2 ? image : 0;
            s.v[3 * k + a] = 2.0 * splitmix_uniform(&rng) - 1.0;
            s.w[3 * k + a] = 4.0 * splitmix_uniform(&rng) - 2.0;
        }
        s.file_row[k] = k;
    }
    for (k = n; k > 1; --k) { /* Fisher-Yates */
        const size_t j = (size_t)(splitmix_uniform(&rng) * (double)k), t = s.file_row[k - 1];
        s.file_row[k - 1] = s.file_row[j];
        s.file_row[j] = t;
    }
    return s;
}

/* The data file LAMMPS's write_data would write for the scene, with comments and
 * blank lines where a person might put them. */
static void write_data(const scene *s, const char *path) {
    static const char *axis[3] = {"x", "y", "z"};
    FILE *out = fopen(path, "w");
    size_t k, a;
    assert_non_null(out);
    fprintf(out, "LAMMPS data file written by test_io\n\n%zu atoms # a comment\n3 atom types\n\n", s->n);
    for (a = 0; a < 3; ++a)
        fprintf(out, "%.17g %.17g %slo %shi\n", s->lo[a], s->hi[a], axis[a], axis[a]);
    fprintf(out, "\n# the particles\nAtoms # sphere\n\n");
    for (k = 0; k < s->n; ++k) {
        const size_t i = s->file_row[k];
        fprintf(out, "%lld %d %.17g %.17g %.17g %.17g %.17g %d %d %d\n", (long long)s->id[i],
                (int)s->type[i], s->d[i], s->rho[i], s->x[3 * i], s->x[3 * i + 1], s->x[3 * i + 2],
                (int)s->image[3 * i], (int)s->image[3 * i + 1], (int)s->image[3 * i + 2]);
    }
    fprintf(out, "\nVelocities\n\n");
    for (k = 0; k < s->n; ++k) {
        const size_t i = s->file_row[(k * 7) % s->n]; /* yet another order (n is not a multiple of 7) */
        fprintf(out, "%lld %.17g %.17g %.17g %.17g %.17g %.17g\n", (long long)s->id[i], s->v[3 * i],
                s->v[3 * i + 1], s->v[3 * i + 2], s->w[3 * i], s->w[3 * i + 1], s->w[3 * i + 2]);
    }
    assert_int_equal(fclose(out), 0);
}

/* Where LAMMPS's read_data puts a coordinate: Domain::remap moves it by whole periods
 * into [lo, hi) on a periodic axis, counting them in the image flag. */
static void lammps_remap(const scene *s, size_t i, int a, double *x, int32_t *image) {
    const double period = s->hi[a] - s->lo[a];
    *x = s->x[3 * i + a];
    *image = s->image[3 * i + a];
    if (!s->periodic[a]) return;
    while (*x < s->lo[a]) {
        *x += period;
        --*image;
    }
    while (*x >= s->hi[a]) {
        *x -= period;
        ++*image;
    }
}

/* ------------------------------------------------------------------------------------ */
/* Reading dumps back */

/* One frame of a LAMMPS text dump: the columns after id and type as doubles. */
typedef struct {
    long long step;
    size_t n, ncol;
    char bounds[3][3];
    double lo[3], hi[3];
    char columns[256];
    int64_t *id;
    int32_t *type;
    double *col; /* ncol per atom */
} frame;

static int next_line(FILE *in, char *line, size_t size) {
    if (!fgets(line, (int)size, in)) return 0;
    line[strcspn(line, "\n")] = '\0';
    return 1;
}

/* The next frame of in into fr, allocated from the fixture; 0 at the end of the file. */
static int read_frame(fixture *f, FILE *in, frame *fr) {
    char line[2048], *p, *end;
    size_t k, c, a;
    if (!next_line(in, line, sizeof line)) return 0;
    assert_string_equal(line, "ITEM: TIMESTEP");
    assert_true(next_line(in, line, sizeof line));
    fr->step = strtoll(line, NULL, 10);
    assert_true(next_line(in, line, sizeof line));
    assert_string_equal(line, "ITEM: NUMBER OF ATOMS");
    assert_true(next_line(in, line, sizeof line));
    fr->n = (size_t)strtoull(line, NULL, 10);
    assert_true(next_line(in, line, sizeof line));
    assert_int_equal(sscanf(line, "ITEM: BOX BOUNDS %2s %2s %2s", fr->bounds[0], fr->bounds[1],
                            fr->bounds[2]), 3);
    for (a = 0; a < 3; ++a) {
        assert_true(next_line(in, line, sizeof line));
        fr->lo[a] = strtod(line, &end);
        fr->hi[a] = strtod(end, NULL);
    }
    assert_true(next_line(in, line, sizeof line));
    assert_memory_equal(line, "ITEM: ATOMS id type ", 20);
    assert_true(strlen(line + 12) < sizeof fr->columns);
    strcpy(fr->columns, line + 12);
    fr->ncol = 0;
    for (p = line + 20; *p; ++p)
        if (*p != ' ' && (p[-1] == ' ')) ++fr->ncol;
    fr->id = scratch(f, fr->n, sizeof *fr->id);
    fr->type = scratch(f, fr->n, sizeof *fr->type);
    fr->col = scratch(f, fr->n * fr->ncol, sizeof *fr->col);
    for (k = 0; k < fr->n; ++k) {
        assert_true(next_line(in, line, sizeof line));
        fr->id[k] = strtoll(line, &end, 10);
        fr->type[k] = (int32_t)strtol(end, &end, 10);
        for (c = 0; c < fr->ncol; ++c) {
            p = end;
            fr->col[fr->ncol * k + c] = strtod(p, &end);
            assert_true(end != p);
        }
        while (*end == ' ') ++end;
        assert_int_equal(*end, '\0');
    }
    return 1;
}

/* The only frame of a file. */
static frame read_single_frame(fixture *f, const char *path) {
    frame fr, after;
    FILE *in = fopen(path, "r");
    assert_non_null(in);
    assert_int_equal(read_frame(f, in, &fr), 1);
    assert_int_equal(read_frame(f, in, &after), 0); /* nothing after it */
    fclose(in);
    return fr;
}

/* Column c of every atom, into out (n values). */
static void column(const frame *fr, size_t c, double *out) {
    size_t k;
    for (k = 0; k < fr->n; ++k) out[k] = fr->col[fr->ncol * k + c];
}

/* Columns c, c+1, c+2 as 3-vectors. */
static void columns3(const frame *fr, size_t c, double *out) {
    size_t k, d;
    for (k = 0; k < fr->n; ++k)
        for (d = 0; d < 3; ++d) out[3 * k + d] = fr->col[fr->ncol * k + c + d];
}

static void assert_bits(const double *a, const double *b, size_t count, const char *what) {
    size_t k;
    for (k = 0; k < count; ++k)
        if (memcmp(&a[k], &b[k], sizeof a[k]) != 0)
            fail_msg("%s[%zu]: %.17g != %.17g", what, k, a[k], b[k]);
}

/* The dump frame holds the system's state, bit for bit: LAMMPS ids (or libgran id + 1),
 * types, radii, wrapped positions, velocities, spins and forces, in id order. */
static void assert_frame_is_state(fixture *f, const frame *fr, const gran_system *sys) {
    const size_t n = gran_count(sys);
    int64_t *ids = scratch(f, n, sizeof *ids), *lammps = scratch(f, n, sizeof *lammps);
    int32_t *types = scratch(f, n, sizeof *types);
    double *got = scratch(f, 3 * n, sizeof *got), *want = scratch(f, 3 * n, sizeof *want);
    size_t k;
    assert_int_equal(fr->n, n);
    assert_int_equal(fr->step, gran_current_step(sys));
    assert_string_equal(fr->columns, "id type radius x y z vx vy vz omegax omegay omegaz fx fy fz");
    assert_ok(gran_get_ids(sys, ids, n), sys);
    assert_ok(gran_get_lammps_ids(sys, lammps, n), sys);
    assert_ok(gran_get_types(sys, types, n), sys);
    for (k = 0; k < n; ++k) {
        assert_int_equal(fr->id[k], lammps[k] >= 0 ? lammps[k] : ids[k] + 1);
        assert_int_equal(fr->type[k], types[k]);
    }
    assert_ok(gran_get_radii(sys, want, n), sys);
    column(fr, 0, got);
    assert_bits(got, want, n, "radius");
    assert_ok(gran_get_positions(sys, want, n), sys);
    columns3(fr, 1, got);
    assert_bits(got, want, 3 * n, "x");
    assert_ok(gran_get_velocities(sys, want, n), sys);
    columns3(fr, 4, got);
    assert_bits(got, want, 3 * n, "v");
    assert_ok(gran_get_omegas(sys, want, n), sys);
    columns3(fr, 7, got);
    assert_bits(got, want, 3 * n, "omega");
    assert_ok(gran_get_forces(sys, want, n), sys);
    columns3(fr, 10, got);
    assert_bits(got, want, 3 * n, "f");
}

/* ------------------------------------------------------------------------------------ */
/* Reading a data file */

/* Every particle is the file's: LAMMPS id and type kept, radius d/2 and velocities to the
 * bit, the position where LAMMPS's remap puts it (bitwise: the same one addition), the
 * unwrapped position x + i L kept through the image counts, and the mass rho pi d^3 / 6
 * to 1.5e-15 relative: the library groups the product as LAMMPS does, the test as
 * written, and each side rounds about 6 times (6 u = 6.7e-16 each). */
static void read_data_gives_the_files_particles(void **state) {
    fixture *f = *state;
    const size_t n = 500;
    scene s = make_scene(f, n);
    const char *path = in_dir(f, "data.sphere");
    gran_system *sys = new_system(f, s.lo, s.hi, s.periodic);
    int64_t *ids = scratch(f, n, sizeof *ids), *lammps = scratch(f, n, sizeof *lammps), found;
    int32_t *types = scratch(f, n, sizeof *types), *image = scratch(f, 3 * n, sizeof *image);
    double *x = scratch(f, 3 * n, sizeof *x), *v = scratch(f, 3 * n, sizeof *v);
    double *w = scratch(f, 3 * n, sizeof *w), *r = scratch(f, n, sizeof *r), *m = scratch(f, n, sizeof *m);
    size_t added = 0, k;
    int a;
    write_data(&s, path);
    assert_ok(gran_read_lammps_data(sys, path, &added), sys);
    assert_int_equal(added, n);
    assert_int_equal(gran_count(sys), n);
    assert_ok(gran_get_ids(sys, ids, n), sys);
    assert_ok(gran_get_lammps_ids(sys, lammps, n), sys);
    assert_ok(gran_get_types(sys, types, n), sys);
    assert_ok(gran_get_positions(sys, x, n), sys);
    assert_ok(gran_get_images(sys, image, n), sys);
    assert_ok(gran_get_velocities(sys, v, n), sys);
    assert_ok(gran_get_omegas(sys, w, n), sys);
    assert_ok(gran_get_radii(sys, r, n), sys);
    assert_ok(gran_get_masses(sys, m, n), sys);
    for (k = 0; k < n; ++k) { /* the scene is in LAMMPS id order, as the particles must be */
        const double want_m = s.rho[k] * M_PI / 6.0 * s.d[k] * s.d[k] * s.d[k];
        assert_int_equal(ids[k], (int64_t)k);
        assert_int_equal(lammps[k], s.id[k]);
        assert_int_equal(types[k], s.type[k]);
        assert_ok(gran_find_lammps_id(sys, s.id[k], &found), sys);
        assert_int_equal(found, ids[k]);
        assert_true(r[k] == 0.5 * s.d[k]);
        if (!(fabs(m[k] - want_m) <= 1.5e-15 * want_m))
            fail_msg("mass of LAMMPS id %lld: %.17g, rho pi d^3/6 = %.17g", (long long)s.id[k], m[k], want_m);
        for (a = 0; a < 3; ++a) {
            double want_x;
            int32_t want_image;
            lammps_remap(&s, k, a, &want_x, &want_image);
            assert_true(x[3 * k + a] == want_x);
            assert_int_equal(image[3 * k + a], want_image);
            assert_true(v[3 * k + a] == s.v[3 * k + a]);
            assert_true(w[3 * k + a] == s.w[3 * k + a]);
        }
    }
}

/* Without a box, the header's becomes the box, non-periodic on every axis (the dump
 * says ff ff ff); and a failed read leaves no box behind. */
static void read_data_sets_a_missing_box(void **state) {
    fixture *f = *state;
    const char *good = in_dir(f, "good.data"), *bad = in_dir(f, "bad.data");
    const char *dump = in_dir(f, "box.dump");
    const double x[3] = {0, 0, 0}, radius = 0.5, density = 1.0;
    gran_system *sys = new_bare_system(f), *other = new_bare_system(f);
    frame fr;
    size_t added = 7;
    int a;
    write_text(good, "title\n\n2 atoms\n-1 2 xlo xhi\n-3 4 ylo yhi\n-5 6.5 zlo zhi\n\nAtoms\n\n"
                     "1 1 1 1 0 0 0\n2 1 1 1 1 1 1\n");
    write_text(bad, "title\n\n2 atoms\n-1 2 xlo xhi\n-3 4 ylo yhi\n-5 6.5 zlo zhi\n\nAtoms\n\n"
                    "1 1 1 1 0 0 0\n2 1 0 1 1 1 1\n");
    assert_ok(gran_read_lammps_data(sys, good, &added), sys);
    assert_int_equal(added, 2);
    assert_ok(gran_write_lammps_dump(sys, dump, 0), sys);
    fr = read_single_frame(f, dump);
    for (a = 0; a < 3; ++a) assert_string_equal(fr.bounds[a], "ff");
    assert_true(fr.lo[0] == -1 && fr.hi[0] == 2 && fr.lo[1] == -3 && fr.hi[1] == 4);
    assert_true(fr.lo[2] == -5 && fr.hi[2] == 6.5);

    assert_status_msg(gran_read_lammps_data(other, bad, &added), GRAN_ERR_FORMAT, other, "line 11");
    assert_int_equal(added, 0);
    assert_status_msg(gran_add_particles(other, 1, x, NULL, NULL, &radius, &density, NULL),
                      GRAN_ERR_STATE, other, "box");
}

/* With a box set, the header must give the same bounds; the box keeps its periodicity. */
static void read_data_checks_a_set_box(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10}, hi_wrong[3] = {10, 12, 10};
    const int periodic[3] = {1, 0, 1};
    const char *path = in_dir(f, "box.data"), *dump = in_dir(f, "box.dump");
    gran_system *sys = new_system(f, lo, hi, periodic), *wrong = new_system(f, lo, hi_wrong, periodic);
    snapshot before;
    frame fr;
    write_text(path, "title\n\n1 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms\n\n"
                     "1 1 1 1 5 5 5 1 0 -1\n");
    before = take_snapshot(wrong);
    assert_status_msg(gran_read_lammps_data(wrong, path, NULL), GRAN_ERR_STATE, wrong, "line 5");
    assert_status_msg(gran_read_lammps_data(wrong, path, NULL), GRAN_ERR_STATE, wrong, "[0, 12]");
    assert_unchanged(wrong, &before);
    free_snapshot(&before);

    assert_ok(gran_read_lammps_data(sys, path, NULL), sys);
    assert_ok(gran_write_lammps_dump(sys, dump, 0), sys);
    fr = read_single_frame(f, dump);
    assert_string_equal(fr.bounds[0], "pp");
    assert_string_equal(fr.bounds[1], "ff");
    assert_string_equal(fr.bounds[2], "pp");
}

/* What else LAMMPS writes or takes: CRLF line ends, tabs, a leading '+', no image flags,
 * `Atoms # granular`, a Masses section (skipped: the mass comes from the density), a
 * header without bounds (LAMMPS's default, -0.5 0.5). A Masses section needs the number
 * of types. */
static void read_data_takes_lammps_variants(void **state) {
    fixture *f = *state;
    const char *path = in_dir(f, "variants.data"), *no_types = in_dir(f, "no-types.data");
    gran_system *sys = new_bare_system(f), *other = new_bare_system(f);
    double x[6], v[6], w[6], r[2], m[2];
    int32_t types[2];
    int64_t lammps[2];
    write_text(path, "crlf title\r\n\r\n2 atoms\r\n2 atom types\r\n\r\nMasses\r\n\r\n1 9.0\r\n"
                     "2 9.0\r\n\r\nAtoms # granular\r\n\r\n"
                     "12\t2\t+0.5\t2\t0.25\t-0.25\t+0.125\r\n5 1 0.25 4 0 0 -0.5\r\n\r\n"
                     "Velocities\r\n\r\n5 1 2 3 4 5 6\r\n12 -1 -2 -3 -4 -5 -6\r\n");
    assert_ok(gran_read_lammps_data(sys, path, NULL), sys);
    assert_int_equal(gran_count(sys), 2);
    assert_ok(gran_get_lammps_ids(sys, lammps, 2), sys);
    assert_ok(gran_get_types(sys, types, 2), sys);
    assert_ok(gran_get_positions(sys, x, 2), sys);
    assert_ok(gran_get_velocities(sys, v, 2), sys);
    assert_ok(gran_get_omegas(sys, w, 2), sys);
    assert_ok(gran_get_radii(sys, r, 2), sys);
    assert_ok(gran_get_masses(sys, m, 2), sys);
    assert_int_equal(lammps[0], 5); /* id order */
    assert_int_equal(lammps[1], 12);
    assert_int_equal(types[0], 1);
    assert_int_equal(types[1], 2);
    assert_true(r[0] == 0.125 && r[1] == 0.25);
    assert_true(x[2] == -0.5 && x[3] == 0.25 && x[4] == -0.25 && x[5] == 0.125);
    assert_true(v[0] == 1 && w[2] == 6 && v[5] == -3 && w[3] == -4);
    /* rho pi d^3 / 6, not the Masses section's 9: 4 pi/384 and 2 pi/48 (see above for 1.5e-15) */
    assert_true(fabs(m[0] - 4.0 * M_PI / 384.0) <= 1.5e-15 * m[0]);
    assert_true(fabs(m[1] - 2.0 * M_PI / 48.0) <= 1.5e-15 * m[1]);

    write_text(no_types, "title\n\n2 atoms\n\nMasses\n\n1 1\n");
    assert_status_msg(gran_read_lammps_data(other, no_types, NULL), GRAN_ERR_FORMAT, other, "line 5");
    assert_status_msg(gran_read_lammps_data(other, no_types, NULL), GRAN_ERR_FORMAT, other, "atom types");
    assert_int_equal(gran_count(other), 0);
}

/* ------------------------------------------------------------------------------------ */
/* Malformed data files */

/* A small valid file; each case below changes one line of it. Line numbers are those of
 * the array, from 1. */
static const char *const BASE[] = {
    "bad-input case",                    /* 1 */
    "",                                  /* 2 */
    "4 atoms",                           /* 3 */
    "3 atom types",                      /* 4 */
    "0 10 xlo xhi",                      /* 5 */
    "0 10 ylo yhi",                      /* 6 */
    "0 10 zlo zhi",                      /* 7 */
    "",                                  /* 8 */
    "Atoms # sphere",                    /* 9 */
    "",                                  /* 10 */
    "1 1 1.0 1.5 1 1 1 0 0 0",           /* 11 */
    "2 2 1.0 1.5 3 3 3 0 0 0",           /* 12 */
    "3 1 1.0 1.5 5 5 5 0 0 0  # comment", /* 13 */
    "4 3 1.0 1.5 7 7 7 0 0 0",           /* 14 */
    "",                                  /* 15 */
    "Velocities",                        /* 16 */
    "",                                  /* 17 */
    "1 0 0 0 0 0 0",                     /* 18 */
    "2 0 0 0 0 0 0",                     /* 19 */
    "3 0 0 0 0 0 0",                     /* 20 */
    "4 0 0 0 0 0 0",                     /* 21 */
};
enum { NBASE = sizeof BASE / sizeof BASE[0] };

typedef struct {
    const char *what;
    int line;            /* the line to replace, from 1 */
    const char *text;    /* its new text; NULL deletes it */
    int truncate;        /* nonzero: the file ends after the changed line */
    gran_status status;
    int at;              /* the line the message must name */
    const char *needle;  /* and something else it must say */
} bad_case;

static const bad_case BAD_CASES[] = {
    {"diameter 0 (a point particle)", 12, "2 2 0 1.5 3 3 3 0 0 0", 0, GRAN_ERR_FORMAT, 12, "diameter"},
    {"negative diameter", 12, "2 2 -1 1.5 3 3 3 0 0 0", 0, GRAN_ERR_FORMAT, 12, "diameter"},
    {"density 0", 13, "3 1 1.0 0 5 5 5 0 0 0", 0, GRAN_ERR_FORMAT, 13, "density"},
    {"negative density", 13, "3 1 1.0 -2 5 5 5 0 0 0", 0, GRAN_ERR_FORMAT, 13, "density"},
    {"a field that is not a number", 14, "4 3 1.0 1.5 7 seven 7 0 0 0", 0, GRAN_ERR_FORMAT, 14, "seven"},
    {"a number with trailing junk", 14, "4 3 1.0 1.5 7 7 7x 0 0 0", 0, GRAN_ERR_FORMAT, 14, "7x"},
    {"a line with a field missing", 12, "2 2 1.0 1.5 3 3 0 0 0", 0, GRAN_ERR_FORMAT, 12, "fields"},
    {"a line cut short", 12, "2 2 1.0 1.5 3", 0, GRAN_ERR_FORMAT, 12, "fields"},
    {"a Velocities line cut short", 20, "3 0 0 0 0 0", 0, GRAN_ERR_FORMAT, 20, "fields"},
    {"an infinite coordinate", 11, "1 1 1.0 1.5 inf 1 1 0 0 0", 0, GRAN_ERR_FORMAT, 11, "not finite"},
    {"a NaN velocity", 19, "2 0 nan 0 0 0 0", 0, GRAN_ERR_FORMAT, 19, "not finite"},
    {"a coordinate beyond doubles", 11, "1 1 1.0 1.5 1e999 1 1 0 0 0", 0, GRAN_ERR_FORMAT, 11, "range"},
    {"a duplicated id", 13, "1 1 1.0 1.5 5 5 5 0 0 0", 0, GRAN_ERR_FORMAT, 13, "line 11"},
    {"a Velocities id not in Atoms", 21, "5 0 0 0 0 0 0", 0, GRAN_ERR_FORMAT, 21, "id 5"},
    {"a Velocities id twice", 21, "3 0 0 0 0 0 0", 0, GRAN_ERR_FORMAT, 21, "twice"},
    {"fewer Atoms lines than atoms", 14, NULL, 0, GRAN_ERR_FORMAT, 15, "3 of the 4"},
    {"the file ends inside Atoms", 13, "3 1 1.0 1.5 5 5 5 0 0 0", 1, GRAN_ERR_FORMAT, 13, "ends"},
    {"more Atoms lines than atoms", 15, "5 1 1.0 1.5 9 9 9 0 0 0", 0, GRAN_ERR_FORMAT, 15, "more lines"},
    {"an id of 0", 11, "0 1 1.0 1.5 1 1 1 0 0 0", 0, GRAN_ERR_FORMAT, 11, "id"},
    {"a fractional id", 11, "1.5 1 1.0 1.5 1 1 1 0 0 0", 0, GRAN_ERR_FORMAT, 11, "integer"},
    {"a type of 0", 11, "1 0 1.0 1.5 1 1 1 0 0 0", 0, GRAN_ERR_FORMAT, 11, "type"},
    {"a type above atom types", 11, "1 4 1.0 1.5 1 1 1 0 0 0", 0, GRAN_ERR_FORMAT, 11, "type"},
    {"an image flag on an open axis", 12, "2 2 1.0 1.5 3 3 3 0 0 1", 0, GRAN_ERR_FORMAT, 12, "iz"},
    {"outside the box on an open axis", 12, "2 2 1.0 1.5 3 3 10.5 0 0 0", 0, GRAN_ERR_FORMAT, 12, "outside"},
    {"another atom style", 9, "Atoms # atomic", 0, GRAN_ERR_FORMAT, 9, "atomic"},
    {"an unsupported section", 16, "Bonds", 0, GRAN_ERR_FORMAT, 16, "Bonds"},
    {"Atoms twice", 16, "Atoms", 0, GRAN_ERR_FORMAT, 16, "second"},
    {"bonds", 4, "2 bonds", 0, GRAN_ERR_FORMAT, 4, "bonds"},
    {"a tilted box", 8, "0 0 0 xy xz yz", 0, GRAN_ERR_FORMAT, 8, "triclinic"},
    {"an unknown header line", 4, "3 atom kinds", 0, GRAN_ERR_FORMAT, 4, "atom kinds"},
    {"an inverted box", 6, "10 0 ylo yhi", 0, GRAN_ERR_FORMAT, 6, "yhi"},
    {"Velocities before Atoms", 9, "Velocities", 0, GRAN_ERR_FORMAT, 9, "after the Atoms"},
    {"no Atoms section", 8, "", 1, GRAN_ERR_FORMAT, 8, "without an Atoms"},
    {"the header's box differs", 7, "0 11 zlo zhi", 0, GRAN_ERR_STATE, 7, "[0, 11]"},
};
enum { NBAD = sizeof BAD_CASES / sizeof BAD_CASES[0] };

static void write_case(const char *path, const bad_case *c) {
    FILE *out = fopen(path, "w");
    int k;
    assert_non_null(out);
    for (k = 1; k <= NBASE; ++k) {
        const char *text = k == c->line ? c->text : BASE[k - 1];
        if (text) fprintf(out, "%s\n", text);
        if (c->truncate && k == c->line) break;
    }
    assert_int_equal(fclose(out), 0);
}

/* Every malformed file gives its status and a message with the line, and adds nothing:
 * the system that already holds a particle is as before, bit for bit. */
static void malformed_data_is_refused_with_its_line(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10}, x[3] = {9, 9, 9}, radius = 0.5, density = 1.0;
    const int periodic[3] = {1, 1, 0};
    const char *path = in_dir(f, "bad.data");
    const bad_case valid = {"the base file", 0, NULL, 0, GRAN_OK, 0, ""};
    gran_system *sys = new_system(f, lo, hi, periodic), *check = new_system(f, lo, hi, periodic);
    int64_t lammps;
    size_t k, added;
    snapshot before;
    assert_ok(gran_add_particles(sys, 1, x, NULL, NULL, &radius, &density, NULL), sys);
    write_case(path, &valid); /* the base file itself is fine */
    assert_ok(gran_read_lammps_data(check, path, &added), check);
    assert_int_equal(added, 4);
    before = take_snapshot(sys);
    for (k = 0; k < NBAD; ++k) {
        const bad_case *c = &BAD_CASES[k];
        char at[32];
        snprintf(at, sizeof at, "line %d", c->at);
        write_case(path, c);
        added = 99;
        assert_status_msg(gran_read_lammps_data(sys, path, &added), c->status, sys, at);
        if (strstr(gran_last_error(sys), c->needle) == NULL || strstr(gran_last_error(sys), path) == NULL)
            fail_msg("%s: the message lacks \"%s\" or the path: %s", c->what, c->needle, gran_last_error(sys));
        assert_int_equal(added, 0);
        assert_unchanged(sys, &before);
        assert_ok(gran_get_lammps_ids(sys, &lammps, 1), sys);
        assert_int_equal(lammps, -1);
    }
    free_snapshot(&before);
}

/* A missing file is an I/O error naming it; bad arguments and a second read of the same
 * LAMMPS ids are refused, and the system is as before. */
static void read_data_refuses_bad_calls(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10};
    const int periodic[3] = {1, 1, 0};
    const char *missing = in_dir(f, "no-such-file.data"), *path = in_dir(f, "ok.data");
    const bad_case valid = {"the base file", 0, NULL, 0, GRAN_OK, 0, ""};
    gran_system *sys = new_system(f, lo, hi, periodic);
    size_t added = 5;
    snapshot before;
    write_case(path, &valid);
    assert_ok(gran_read_lammps_data(sys, path, NULL), sys);
    before = take_snapshot(sys);
    assert_status_msg(gran_read_lammps_data(sys, missing, &added), GRAN_ERR_IO, sys, missing);
    assert_status_msg(gran_read_lammps_data(sys, missing, &added), GRAN_ERR_IO, sys, "No such file");
    assert_int_equal(added, 0);
    assert_status_msg(gran_read_lammps_data(sys, f->dir, NULL), GRAN_ERR_IO, sys, f->dir);
    assert_status_msg(gran_read_lammps_data(sys, NULL, NULL), GRAN_ERR_INVALID, sys, "path");
    assert_int_equal(gran_read_lammps_data(NULL, path, &added), GRAN_ERR_INVALID);
    /* the same LAMMPS ids again: gran_find_lammps_id could not tell them apart */
    assert_status_msg(gran_read_lammps_data(sys, path, &added), GRAN_ERR_STATE, sys, "line 11");
    assert_status_msg(gran_read_lammps_data(sys, path, &added), GRAN_ERR_STATE, sys, "LAMMPS id 1");
    assert_unchanged(sys, &before);
    free_snapshot(&before);
}

/* Reading 32,000 particles with velocities: the time is printed, not asserted. Under
 * Valgrind (GRAN_TEST_QUICK) 2,000 are enough. */
static void read_data_of_32000_particles(void **state) {
    fixture *f = *state;
    const size_t n = test_quick() ? 2000 : 32000;
    scene s = make_scene(f, n);
    const char *path = in_dir(f, "big.data");
    gran_system *sys = new_system(f, s.lo, s.hi, s.periodic);
    struct timespec t0, t1;
    size_t added = 0;
    struct stat st;
    write_data(&s, path);
    assert_int_equal(stat(path, &st), 0);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    assert_ok(gran_read_lammps_data(sys, path, &added), sys);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    assert_int_equal(added, n);
    printf("  read %zu particles (%.1f MB) in %.1f ms\n", n, (double)st.st_size / 1e6,
           1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec));
}

/* ------------------------------------------------------------------------------------ */
/* LAMMPS ids */

/* The mapping survives the storage reordering of a step, a removal and a checkpoint;
 * particles added otherwise have none (-1, and dump id = libgran id + 1). */
static void lammps_ids_follow_the_particles(void **state) {
    fixture *f = *state;
    const size_t n = 200;
    scene s = make_scene(f, n);
    const char *path = in_dir(f, "ids.data"), *dump = in_dir(f, "ids.dump");
    const double x[3] = {5.5, 5.5, 2.9}, radius = 0.1, density = 1.0;
    gran_system *sys = new_system(f, s.lo, s.hi, s.periodic);
    int64_t *lammps = scratch(f, n + 1, sizeof *lammps), found = -7, removed = 17, extra;
    int64_t *restored = scratch(f, n, sizeof *restored);
    gran_system *loaded;
    frame fr;
    size_t k;
    write_data(&s, path);
    assert_ok(gran_read_lammps_data(sys, path, NULL), sys);
    assert_ok(gran_step(sys, 3), sys); /* the setup puts storage in cell order */
    assert_ok(gran_remove_particles(sys, 1, &removed), sys);
    assert_ok(gran_add_particles(sys, 1, x, NULL, NULL, &radius, &density, &extra), sys);
    assert_int_equal(extra, (int64_t)n);
    assert_ok(gran_get_lammps_ids(sys, lammps, n), sys);
    for (k = 0; k < n; ++k) {
        const size_t i = k < 17 ? k : k + 1; /* scene row of the k-th particle */
        if (k == n - 1) {
            assert_int_equal(lammps[k], -1);
            continue;
        }
        assert_int_equal(lammps[k], s.id[i]);
        assert_ok(gran_find_lammps_id(sys, s.id[i], &found), sys);
        assert_int_equal(found, (int64_t)i);
    }
    assert_ok(gran_write_lammps_dump(sys, dump, 0), sys);
    fr = read_single_frame(f, dump);
    assert_frame_is_state(f, &fr, sys);
    assert_int_equal(fr.id[n - 1], (int64_t)n + 1);

    found = -7;
    assert_status_msg(gran_find_lammps_id(sys, s.id[17], &found), GRAN_ERR_RANGE, sys, "lammps_id");
    assert_status_msg(gran_find_lammps_id(sys, -1, &found), GRAN_ERR_RANGE, sys, "-1");
    assert_status_msg(gran_find_lammps_id(sys, 0, &found), GRAN_ERR_RANGE, sys, "lammps_id");
    assert_int_equal(found, -7);
    assert_status_msg(gran_find_lammps_id(sys, s.id[0], NULL), GRAN_ERR_INVALID, sys, "id");
    assert_int_equal(found, -7);
    assert_int_equal(gran_find_lammps_id(NULL, s.id[0], &found), GRAN_ERR_INVALID);
    assert_status_msg(gran_get_lammps_ids(sys, lammps, n - 1), GRAN_ERR_RANGE, sys, "out");
    assert_status_msg(gran_get_lammps_ids(sys, NULL, n), GRAN_ERR_INVALID, sys, "out");
    assert_int_equal(gran_get_lammps_ids(NULL, lammps, n), GRAN_ERR_INVALID);

    /* a checkpoint keeps them */
    assert_ok(gran_save(sys, in_dir(f, "ids.save")), sys);
    assert_true(f->nsys < MAX_SYSTEMS);
    assert_int_equal(gran_load(in_dir(f, "ids.save"), &f->sys[f->nsys]), GRAN_OK);
    loaded = f->sys[f->nsys++];
    assert_ok(gran_get_lammps_ids(loaded, restored, n), loaded);
    assert_memory_equal(restored, lammps, n * sizeof *lammps);
}

/* ------------------------------------------------------------------------------------ */
/* Dumps */

/* Read, step (so that there are contact forces), dump; the dump read back is the state
 * to the last bit. Appending adds a second frame and leaves the first as it was, byte
 * for byte; append 0 replaces the file. */
static void dump_reads_back_to_the_state(void **state) {
    fixture *f = *state;
    const size_t n = 500;
    scene s = make_scene(f, n);
    const char *path = in_dir(f, "data.sphere"), *dump = in_dir(f, "run.dump");
    const char *first = in_dir(f, "first.dump");
    gran_system *sys = new_system(f, s.lo, s.hi, s.periodic);
    const double g[3] = {0, 0, -1};
    frame fr, fr2;
    FILE *in;
    char cmd[512];
    size_t k;
    write_data(&s, path);
    assert_ok(gran_set_gravity(sys, g), sys);
    assert_ok(gran_read_lammps_data(sys, path, NULL), sys);
    assert_ok(gran_step(sys, 20), sys);
    assert_true(gran_contact_count(sys) > 0);
    assert_ok(gran_write_lammps_dump(sys, dump, 0), sys);
    fr = read_single_frame(f, dump);
    assert_frame_is_state(f, &fr, sys);
    assert_string_equal(fr.bounds[0], "pp");
    assert_string_equal(fr.bounds[1], "pp");
    assert_string_equal(fr.bounds[2], "ff");
    for (k = 0; k < 3; ++k) assert_true(fr.lo[k] == s.lo[k] && fr.hi[k] == s.hi[k]);

    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", dump, first);
    assert_int_equal(system(cmd), 0);
    assert_ok(gran_step(sys, 20), sys);
    assert_ok(gran_write_lammps_dump(sys, dump, 1), sys);
    in = fopen(dump, "r");
    assert_non_null(in);
    assert_int_equal(read_frame(f, in, &fr), 1);
    assert_int_equal(fr.step, 20);
    assert_int_equal(read_frame(f, in, &fr2), 1);
    assert_frame_is_state(f, &fr2, sys);
    assert_int_equal(read_frame(f, in, &fr2), 0);
    fclose(in);
    snprintf(cmd, sizeof cmd, "head -c $(wc -c < '%s') '%s' | cmp -s - '%s'", first, dump, first);
    assert_int_equal(system(cmd), 0);

    assert_ok(gran_write_lammps_dump(sys, dump, 0), sys);
    fr = read_single_frame(f, dump);
    assert_int_equal(fr.step, 40);

    /* appending to a file that does not exist yet creates it */
    assert_ok(gran_write_lammps_dump(sys, in_dir(f, "new.dump"), 1), sys);
    fr = read_single_frame(f, in_dir(f, "new.dump"));
    assert_frame_is_state(f, &fr, sys);
}

/* The LAMMPS cross-check: lmp reads the same data file and writes its own dump after
 * run 0; ids, types, radii, positions (both wrap the same way), velocities, spins and
 * masses agree with libgran's, line by line and bit for bit. */
static void lammps_reads_the_same_file_the_same_way(void **state) {
    fixture *f = *state;
    const size_t n = 500;
    scene s = make_scene(f, n);
    const char *data = in_dir(f, "data.sphere"), *input = in_dir(f, "in.check");
    const char *theirs_path = in_dir(f, "lammps.dump"), *ours_path = in_dir(f, "libgran.dump");
    gran_system *sys = new_system(f, s.lo, s.hi, s.periodic);
    double *m = scratch(f, n, sizeof *m), *lm = scratch(f, n, sizeof *lm);
    double *a = scratch(f, 3 * n, sizeof *a), *b = scratch(f, 3 * n, sizeof *b);
    char cmd[1024];
    frame theirs, ours;
    size_t k, moved = 0;
    write_data(&s, data);
    snprintf(cmd, sizeof cmd,
             "units lj\natom_style sphere\nboundary p p f\ncomm_modify vel yes\n"
             "read_data data.sphere\npair_style gran/hooke/history %.17g NULL %.17g NULL %.17g 1\n"
             "pair_coeff * *\nfix integrate all nve/sphere\ntimestep %.17g\nrun 0\n"
             "write_dump all custom lammps.dump id type radius x y z vx vy vz omegax omegay omegaz "
             "mass modify format float %%.17g sort id\n",
             KN, GAMMA_N, XMU, DT);
    write_text(input, cmd);
    snprintf(cmd, sizeof cmd, "cd '%s' && lmp -in in.check -log log.lammps -screen none", f->dir);
    if (system(cmd) != 0) fail_msg("LAMMPS failed; see %s/log.lammps. Is Debian's lammps installed?", f->dir);
    theirs = read_single_frame(f, theirs_path);

    assert_ok(gran_read_lammps_data(sys, data, NULL), sys);
    assert_ok(gran_write_lammps_dump(sys, ours_path, 0), sys);
    ours = read_single_frame(f, ours_path);
    assert_int_equal(theirs.n, n);
    assert_int_equal(ours.n, n);
    assert_string_equal(theirs.columns, "id type radius x y z vx vy vz omegax omegay omegaz mass");
    for (k = 0; k < 3; ++k) {
        assert_string_equal(ours.bounds[k], theirs.bounds[k]);
        assert_true(ours.lo[k] == theirs.lo[k] && ours.hi[k] == theirs.hi[k]);
    }
    for (k = 0; k < n; ++k) {
        assert_int_equal(ours.id[k], theirs.id[k]);
        assert_int_equal(ours.type[k], theirs.type[k]);
    }
    /* the first 10 columns have the same meaning in both: radius, x, v, omega */
    for (k = 0; k < n; ++k) assert_bits(&ours.col[ours.ncol * k], &theirs.col[theirs.ncol * k], 10, "row");
    assert_ok(gran_get_masses(sys, m, n), sys);
    column(&theirs, 10, lm);
    assert_bits(m, lm, n, "mass");
    /* positions written outside the box were moved in, by both */
    columns3(&ours, 1, a);
    for (k = 0; k < n; ++k) moved += a[3 * k] != s.x[3 * k];
    columns3(&theirs, 1, b);
    assert_bits(a, b, 3 * n, "x");
    printf("  LAMMPS and libgran agree bitwise on %zu particles (%zu wrapped into the box)\n", n, moved);
    assert_true(moved > 0);
}

/* Bad arguments to the writers are refused, naming the argument. */
static void writers_refuse_bad_calls(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10}, flat[3] = {10, 0, 10};
    const int periodic[3] = {1, 1, 0};
    const char *path = in_dir(f, "out");
    gran_system *sys = new_system(f, lo, hi, periodic), *bare = new_bare_system(f);
    char names[256];
    assert_status_msg(gran_write_lammps_dump(sys, NULL, 0), GRAN_ERR_INVALID, sys, "path");
    assert_status_msg(gran_write_lammps_dump(sys, path, 2), GRAN_ERR_INVALID, sys, "append");
    assert_status_msg(gran_write_lammps_dump(bare, path, 0), GRAN_ERR_STATE, bare, "box");
    assert_status_msg(gran_write_vtk(sys, NULL), GRAN_ERR_INVALID, sys, "path");
    assert_status_msg(gran_write_vtk_walls(sys, NULL, lo, hi), GRAN_ERR_INVALID, sys, "path");
    assert_status_msg(gran_write_vtk_walls(sys, path, NULL, hi), GRAN_ERR_INVALID, sys, "lo");
    assert_status_msg(gran_write_vtk_walls(sys, path, lo, NULL), GRAN_ERR_INVALID, sys, "hi");
    assert_status_msg(gran_write_vtk_walls(sys, path, lo, flat), GRAN_ERR_INVALID, sys, "hi[1]");
    assert_int_equal(gran_write_lammps_dump(NULL, path, 0), GRAN_ERR_INVALID);
    assert_int_equal(gran_write_vtk(NULL, path), GRAN_ERR_INVALID);
    assert_int_equal(gran_write_vtk_walls(NULL, path, lo, hi), GRAN_ERR_INVALID);
    list_dir(f->dir, names, sizeof names);
    assert_string_equal(names, ""); /* none of them wrote anything */
}

/* Writes leave no temporary file; writing into a missing directory, or over a directory,
 * is an I/O error naming the path, and leaves nothing behind and the target as it was. */
static void writes_are_atomic(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10};
    const int periodic[3] = {1, 1, 0};
    const double x[6] = {1, 1, 1, 3, 3, 3}, radius[2] = {0.5, 0.5}, density[2] = {1, 1};
    char *missing = in_dir(f, "missing/run.dump"), *missing_vtk = in_dir(f, "missing/p.vtp");
    char *blocked = in_dir(f, "blocked.vtp"), names[512];
    gran_system *sys = new_system(f, lo, hi, periodic);
    assert_ok(gran_add_particles(sys, 2, x, NULL, NULL, radius, density, NULL), sys);
    assert_ok(gran_add_wall_plane(sys, 2, 0.0, 1, NULL), sys);
    assert_ok(gran_write_lammps_dump(sys, in_dir(f, "a.dump"), 0), sys);
    assert_ok(gran_write_lammps_dump(sys, in_dir(f, "a.dump"), 1), sys);
    assert_ok(gran_write_vtk(sys, in_dir(f, "p.vtp")), sys);
    assert_ok(gran_write_vtk_walls(sys, in_dir(f, "w.vtp"), lo, hi), sys);
    assert_ok(gran_save(sys, in_dir(f, "s.save")), sys); /* checkpoints write the same way */
    list_dir(f->dir, names, sizeof names);
    assert_string_equal(names, "a.dump p.vtp s.save w.vtp");

    assert_status_msg(gran_write_lammps_dump(sys, missing, 0), GRAN_ERR_IO, sys, missing);
    assert_status_msg(gran_write_lammps_dump(sys, missing, 1), GRAN_ERR_IO, sys, "No such file");
    assert_status_msg(gran_write_vtk(sys, missing_vtk), GRAN_ERR_IO, sys, missing_vtk);
    assert_status_msg(gran_write_vtk_walls(sys, missing_vtk, lo, hi), GRAN_ERR_IO, sys, missing_vtk);
    assert_status_msg(gran_save(sys, missing), GRAN_ERR_IO, sys, missing);
    assert_int_equal(mkdir(blocked, 0700), 0); /* rename cannot replace a directory */
    assert_status_msg(gran_write_vtk(sys, blocked), GRAN_ERR_IO, sys, blocked);
    assert_status_msg(gran_write_vtk(sys, f->dir), GRAN_ERR_IO, sys, f->dir);
    list_dir(f->dir, names, sizeof names);
    assert_string_equal(names, "a.dump blocked.vtp p.vtp s.save w.vtp");
    list_dir(blocked, names, sizeof names);
    assert_string_equal(names, "");
}

/* Inside the post-force callback the writers work and the reader is refused. */
typedef struct {
    const char *dump, *data;
    gran_status write, read;
    int calls;
} callback_record;

static int callback(gran_system *sys, void *user) {
    callback_record *r = user;
    r->write = gran_write_lammps_dump(sys, r->dump, 1);
    r->read = gran_read_lammps_data(sys, r->data, NULL);
    ++r->calls;
    return 0;
}

static void callback_may_write_but_not_read(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 10, 10};
    const int periodic[3] = {1, 1, 0};
    const double x[3] = {5, 5, 5}, radius = 0.5, density = 1.0;
    const bad_case valid = {"the base file", 0, NULL, 0, GRAN_OK, 0, ""};
    callback_record r = {NULL, NULL, GRAN_ERR_INTERNAL, GRAN_OK, 0};
    gran_system *sys = new_system(f, lo, hi, periodic);
    FILE *in;
    frame fr;
    int frames = 0;
    r.dump = in_dir(f, "cb.dump");
    r.data = in_dir(f, "cb.data");
    write_case(r.data, &valid);
    assert_ok(gran_add_particles(sys, 1, x, NULL, NULL, &radius, &density, NULL), sys);
    assert_ok(gran_set_post_force_callback(sys, callback, &r), sys);
    assert_ok(gran_step(sys, 2), sys);
    assert_int_equal(r.calls, 3); /* the setup evaluation and two steps */
    assert_int_equal(r.write, GRAN_OK);
    assert_int_equal(r.read, GRAN_ERR_STATE);
    assert_int_equal(gran_count(sys), 1);
    in = fopen(r.dump, "r");
    assert_non_null(in);
    while (read_frame(f, in, &fr)) ++frames;
    fclose(in);
    assert_int_equal(frames, 3);
}

/* ------------------------------------------------------------------------------------ */
/* VTK */

/* Parses a .vtp with Python's xml module, checks its structure (counts against the
 * arrays, offsets against connectivity) and prints what it holds: for particles one line
 * "id type radius x y z vx vy vz wx wy wz fx fy fz" per point; for walls "P x y z" per
 * point, then "C wall p0 p1 ..." per polygon. */
static const char *const VTK_CHECK =
    "import sys, xml.etree.ElementTree as ET\n"
    "root = ET.parse(sys.argv[2]).getroot()\n"
    "assert root.tag == 'VTKFile' and root.get('type') == 'PolyData', root.tag\n"
    "piece = root.find('PolyData/Piece')\n"
    "counts = {k: int(piece.get('Number' + 'Of' + k)) for k in ('Points', 'Verts', 'Lines', 'Strips', 'Polys')}\n"
    "def array(parent, name, length, comps, kind):\n"
    "    for a in piece.find(parent).findall('DataArray'):\n"
    "        if a.get('Name') == name:\n"
    "            assert int(a.get('NumberOfComponents', '1')) == comps, name\n"
    "            v = [kind(t) for t in (a.text or '').split()]\n"
    "            assert len(v) == length * comps, (name, len(v), length, comps)\n"
    "            return [v[comps * i:comps * i + comps] for i in range(length)]\n"
    "    raise SystemExit('no array ' + name)\n"
    "n = counts['Points']\n"
    "points = array('Points', 'Points', n, 3, float)\n"
    "cells = 'Verts' if sys.argv[1] == 'particles' else 'Polys'\n"
    "m = counts[cells]\n"
    "assert all(counts[k] == 0 for k in counts if k not in ('Points', cells)), counts\n"
    "conn = [c[0] for c in array(cells, 'connectivity', len(piece.find(cells + '/DataArray').text.split()), 1, int)]\n"
    "offsets = [o[0] for o in array(cells, 'offsets', m, 1, int)]\n"
    "assert offsets == sorted(offsets) and (not offsets or offsets[-1] == len(conn)), 'offsets'\n"
    "assert all(0 <= p < n for p in conn), 'connectivity'\n"
    "cell = [conn[(offsets[k - 1] if k else 0):offsets[k]] for k in range(m)]\n"
    "if sys.argv[1] == 'particles':\n"
    "    assert cell == [[k] for k in range(n)], 'one vertex per point'\n"
    "    ids = array('PointData', 'id', n, 1, int)\n"
    "    types = array('PointData', 'type', n, 1, int)\n"
    "    data = [array('PointData', a, n, c, float) for a, c in\n"
    "            (('radius', 1), ('velocity', 3), ('angular_velocity', 3), ('force', 3))]\n"
    "    for k in range(n):\n"
    "        row = [ids[k][0], types[k][0], data[0][k][0]] + points[k] + data[1][k] + data[2][k] + data[3][k]\n"
    "        print(' '.join(repr(v) for v in row))\n"
    "else:\n"
    "    walls = array('CellData', 'wall', m, 1, int)\n"
    "    for p in points: print('P', *[repr(v) for v in p])\n"
    "    for k in range(m): print('C', walls[k][0], *cell[k])\n";

/* Run the checker on a file; its output, in a buffer from the fixture. NULL (and a
 * skip) without python3. */
static char *run_vtk_check(fixture *f, const char *mode, const char *vtp, size_t max_size) {
    const char *script = in_dir(f, "check_vtk.py");
    char cmd[512], *out = scratch(f, max_size, 1);
    size_t got;
    FILE *p;
    if (!have_command("python3")) return NULL;
    write_text(script, VTK_CHECK);
    snprintf(cmd, sizeof cmd, "python3 '%s' %s '%s'", script, mode, vtp);
    p = popen(cmd, "r");
    assert_non_null(p);
    got = fread(out, 1, max_size - 1, p);
    out[got] = '\0';
    if (pclose(p) != 0) fail_msg("the VTK check of %s failed (output: %.200s)", vtp, out);
    assert_true(got < max_size - 1);
    return out;
}

/* The .vtp holds the state: Python's parse of each array, in id order, is the getters'
 * values to the bit (Python's repr of a float reads back to the same double). */
static void vtk_holds_the_particles(void **state) {
    fixture *f = *state;
    const size_t n = 300;
    scene s = make_scene(f, n);
    const char *data = in_dir(f, "data.sphere"), *vtp = in_dir(f, "particles.vtp");
    gran_system *sys = new_system(f, s.lo, s.hi, s.periodic);
    int64_t *ids = scratch(f, n, sizeof *ids);
    int32_t *types = scratch(f, n, sizeof *types);
    double *want[5], *got = scratch(f, 13 * n, sizeof *got);
    char *out, *p;
    size_t k, c, q;
    write_data(&s, data);
    assert_ok(gran_read_lammps_data(sys, data, NULL), sys);
    assert_ok(gran_step(sys, 5), sys);
    assert_ok(gran_write_vtk(sys, vtp), sys);
    out = run_vtk_check(f, "particles", vtp, 400 * n + 1024);
    if (!out) {
        printf("  python3 is missing: the VTK file is not checked\n");
        skip();
    }
    for (q = 0; q < 5; ++q) want[q] = scratch(f, 3 * n, sizeof(double));
    assert_ok(gran_get_ids(sys, ids, n), sys);
    assert_ok(gran_get_types(sys, types, n), sys);
    assert_ok(gran_get_radii(sys, want[0], n), sys);
    assert_ok(gran_get_positions(sys, want[1], n), sys);
    assert_ok(gran_get_velocities(sys, want[2], n), sys);
    assert_ok(gran_get_omegas(sys, want[3], n), sys);
    assert_ok(gran_get_forces(sys, want[4], n), sys);
    p = out;
    for (k = 0; k < n; ++k) {
        assert_int_equal(strtoll(p, &p, 10), ids[k]);
        assert_int_equal(strtol(p, &p, 10), types[k]);
        for (c = 0; c < 13; ++c) got[13 * k + c] = strtod(p, &p);
        assert_bits(&got[13 * k], &want[0][k], 1, "radius");
        for (q = 1; q < 5; ++q) assert_bits(&got[13 * k + 1 + 3 * (q - 1)], &want[q][3 * k], 3, "vector");
    }
    while (*p == '\n' || *p == ' ') ++p;
    assert_int_equal(*p, '\0');
}

/* Walls: a floor inside the region is the region's cross-section, a plane outside it is
 * left out, and a cylinder is a 64-sided tube from lo to hi along its axis, every vertex
 * at its radius, with the lateral area of the 64-gon prism, 64 * 2 R sin(pi/64) * H
 * (to 1e-12: round-off in the cross products). */
static void vtk_walls_are_their_geometry(void **state) {
    fixture *f = *state;
    const double lo[3] = {0, 0, 0}, hi[3] = {10, 8, 6};
    const int periodic[3] = {1, 1, 0};
    const double R = 3.0, c1 = 4.0, c2 = 5.0; /* a cylinder along y: center (z, x) = (4, 5) */
    const char *vtp = in_dir(f, "walls.vtp");
    gran_system *sys = new_system(f, lo, hi, periodic);
    double (*pt)[3] = scratch(f, 200, sizeof *pt), area = 0.0, prism, worst = 0.0;
    size_t np = 0, nc = 0, tube_triangles = 0;
    int floor_cells = 0, w;
    char *out, *line, *rest;
    assert_ok(gran_add_wall_plane(sys, 2, 0.5, 1, NULL), sys);   /* wall 0: floor at z = 0.5 */
    assert_ok(gran_add_wall_plane(sys, 0, 12.0, -1, NULL), sys); /* wall 1: x = 12, outside */
    assert_ok(gran_add_wall_cylinder(sys, 1, c1, c2, R, NULL), sys); /* wall 2 */
    assert_ok(gran_write_vtk_walls(sys, vtp, lo, hi), sys);
    out = run_vtk_check(f, "walls", vtp, 64 * 1024);
    if (!out) {
        printf("  python3 is missing: the VTK file is not checked\n");
        skip();
    }
    for (line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        if (line[0] == 'P') {
            assert_true(np < 200);
            pt[np][0] = strtod(line + 1, &rest);
            pt[np][1] = strtod(rest, &rest);
            pt[np][2] = strtod(rest, &rest);
            ++np;
        } else {
            size_t v[4], k = 0;
            assert_int_equal(line[0], 'C');
            w = (int)strtol(line + 1, &rest, 10);
            while (*rest && k < 4) v[k++] = (size_t)strtoul(rest, &rest, 10);
            ++nc;
            if (w == 0) { /* the floor: the region's z = 0.5 section */
                assert_int_equal(k, 4);
                for (k = 0; k < 4; ++k) {
                    assert_true(pt[v[k]][2] == 0.5);
                    assert_true(pt[v[k]][0] == lo[0] || pt[v[k]][0] == hi[0]);
                    assert_true(pt[v[k]][1] == lo[1] || pt[v[k]][1] == hi[1]);
                }
                ++floor_cells;
            } else {
                double e1[3], e2[3], cr[3];
                int d;
                assert_int_equal(w, 2);
                assert_int_equal(k, 3);
                for (k = 0; k < 3; ++k) {
                    const double dz = pt[v[k]][2] - c1, dx = pt[v[k]][0] - c2;
                    worst = fmax(worst, fabs(sqrt(dz * dz + dx * dx) - R));
                    assert_true(pt[v[k]][1] == lo[1] || pt[v[k]][1] == hi[1]);
                }
                for (d = 0; d < 3; ++d) {
                    e1[d] = pt[v[1]][d] - pt[v[0]][d];
                    e2[d] = pt[v[2]][d] - pt[v[0]][d];
                }
                cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
                cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
                cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
                area += 0.5 * norm3(cr);
                ++tube_triangles;
            }
        }
    }
    prism = 64 * 2.0 * R * sin(M_PI / 64) * (hi[1] - lo[1]);
    assert_int_equal(np, 4 + 128);
    assert_int_equal(nc, 1 + 128);
    assert_int_equal(floor_cells, 1);
    assert_int_equal(tube_triangles, 128);
    assert_true(worst <= 1e-14 * R);
    if (!(fabs(area - prism) <= 1e-12 * prism)) fail_msg("tube area %.17g, prism %.17g", area, prism);
}

/* ------------------------------------------------------------------------------------ */

#define TEST(name) cmocka_unit_test_setup_teardown(name, setup, teardown)

int main(void) {
    const struct CMUnitTest tests[] = {
        TEST(read_data_gives_the_files_particles),
        TEST(read_data_sets_a_missing_box),
        TEST(read_data_checks_a_set_box),
        TEST(read_data_takes_lammps_variants),
        TEST(malformed_data_is_refused_with_its_line),
        TEST(read_data_refuses_bad_calls),
        TEST(read_data_of_32000_particles),
        TEST(lammps_ids_follow_the_particles),
        TEST(dump_reads_back_to_the_state),
        TEST(lammps_reads_the_same_file_the_same_way),
        TEST(writers_refuse_bad_calls),
        TEST(writes_are_atomic),
        TEST(callback_may_write_but_not_read),
        TEST(vtk_holds_the_particles),
        TEST(vtk_walls_are_their_geometry),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
