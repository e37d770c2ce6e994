/* sweep --plot-y: the heat map of a metric over two keys. The figure exists (PNG size, SVG
 * header), the data gnuplot was given equal the rows (every cell's x, y and value, blank where
 * a set failed), the cell edges are the midpoints (geometric on a log axis), and what cannot be
 * a heat map (not the full grid, a non-numeric metric, a third varying key) is refused with one
 * line, exit 2 and no output or figure. */
#define _GNU_SOURCE
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BIG (1 << 20)

static char out[BIG], err[8192];

static int run(const char *args)
{
    out[0] = err[0] = '\0';
    return pl_test_cli(args, out, sizeof out, err, sizeof err);
}

static int lines(const char *s)
{
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n;
}

/* Line `line` (0 = header) of text, into buf without its '\n'. */
static const char *line_of(const char *text, int line, char *buf, size_t len)
{
    const char *p = text;
    for (int l = 0; l < line && p; l++) {
        p = strchr(p, '\n');
        if (p) p++;
    }
    assert_non_null(p);
    size_t n = strcspn(p, "\n");
    assert_true(n < len);
    memcpy(buf, p, n);
    buf[n] = '\0';
    return buf;
}

/* The file dir/name (malloc'd), failing the test when it cannot be read. */
static char *read_in(const char *dir, const char *name)
{
    char path[400];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    char *t = pl_test_read_file(path, NULL);
    assert_non_null(t);
    return t;
}

/* The fields of a CSV line without quotes, split in place: returns their number. */
static int split(char *line, char **f, int max)
{
    int n = 0;
    for (char *p = line; n < max;) {
        f[n++] = p;
        p = strchr(p, ',');
        if (!p) break;
        *p++ = '\0';
    }
    return n;
}

/* Payload mass on x (one invalid, negative value: blank cells), h12 on a log y axis; the rows
 * of the sweep and the cells of the figure's data are compared as text (both write the
 * shortest digits that read back exactly). */
static void heatmap_png_data_equal_rows(void **state)
{
    (void)state;
    char dir[256], args[1200], path[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(args, sizeof args, "sweep --model pde --vary piezo.h12=1e7:1e10:log:4 --vary payload.mass=-0.05:0.1:4 "
             "--frequencies 2 --plot %s/hm.png --plot-x payload.mass --plot-y piezo.h12 --plot-metric f2_hz -o %s/rows.csv",
             dir, dir);
    int rc = run(args);
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    snprintf(path, sizeof path, "%s/hm.png", dir);
    assert_png_size(path, 1000, 700);
    char *data = read_in(dir, "hm.csv"), *rows = read_in(dir, "rows.csv");
    assert_int_equal(lines(data), 17);
    assert_int_equal(lines(rows), 17);
    char b[512], *f[16] = {0};
    assert_string_equal(line_of(data, 0, b, sizeof b), "payload.mass,piezo.h12,f2_hz,x_lo,x_hi,y_lo,y_hi");
    /* the sets: h12 outer, mass inner; the cells: y (h12) outer, x (mass) inner: the same order */
    int blank = 0;
    for (int i = 1; i <= 16; i++) {
        char r[512];
        line_of(rows, i, r, sizeof r);
        char *rf[16] = {0};
        assert_true(split(r, rf, 16) >= 7); /* set,h12,mass,f1,f2,status,message (may hold commas) */
        line_of(data, i, b, sizeof b);
        assert_int_equal(split(b, f, 16), 7);
        assert_string_equal(f[0], rf[2]);
        assert_string_equal(f[1], rf[1]);
        assert_string_equal(f[2], rf[4]); /* empty for the failed sets */
        if (strcmp(rf[5], "ok")) {
            assert_string_equal(f[2], "");
            blank++;
        } else {
            assert_true(f[2][0] != '\0');
        }
        /* the edges: linear midpoints of the masses (step 0.05), geometric ones of h12 */
        double x = atof(f[0]), y = atof(f[1]);
        assert_rel_floor(atof(f[3]), x - 0.025, 1e-12, 1e-15);
        assert_rel_floor(atof(f[4]), x + 0.025, 1e-12, 1e-15);
        assert_rel(atof(f[5]), y / sqrt(10.0), 1e-12);
        assert_rel(atof(f[6]), y * sqrt(10.0), 1e-12);
    }
    assert_int_equal(blank, 4); /* mass -0.05 at each h12 */
    char *gp = read_in(dir, "hm.gp");
    assert_non_null(strstr(gp, "set logscale y 10"));
    assert_null(strstr(gp, "set logscale x"));
    assert_non_null(strstr(gp, "4 of 16 cells blank"));
    assert_non_null(strstr(gp, "fillstyle pattern")); /* the blank cells are hatched */
    free(gp);
    free(data);
    free(rows);
    pl_test_rmdir(dir);
}

/* A CSV of the full grid in any order gives the same cells, sorted; SVG output. */
static void heatmap_svg_from_csv(void **state)
{
    (void)state;
    char dir[256], args[1200], path[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/sets.csv", dir);
    assert_int_equal(pl_test_write_file(path, "beam.length,payload.mass\n1.1,0.1\n1,0\n1.1,0\n1,0.1\n1.2,0\n1.2,0.1\n"),
                     0);
    snprintf(args, sizeof args, "sweep --model pde --from-csv %s --frequencies 1 --plot %s/hm.svg --plot-y payload.mass "
             "-o %s/rows.csv", path, dir, dir);
    int rc = run(args);
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    char *svg = read_in(dir, "hm.svg");
    assert_true(!strncmp(svg, "<?xml", 5) || !strncmp(svg, "<svg", 4));
    assert_non_null(strstr(svg, "<svg"));
    free(svg);
    char *data = read_in(dir, "hm.csv"), *rows = read_in(dir, "rows.csv");
    assert_int_equal(lines(data), 7);
    /* cell k: y = mass (0, 0.1) outer, x = length (1, 1.1, 1.2) inner; set s of the CSV */
    static const int set_of_cell[6] = {2, 3, 5, 4, 1, 6};
    for (int k = 0; k < 6; k++) {
        char b[512], r[512], *f[16], *rf[16];
        line_of(data, k + 1, b, sizeof b);
        line_of(rows, set_of_cell[k], r, sizeof r);
        split(b, f, 16);
        split(r, rf, 16);
        assert_string_equal(f[0], rf[1]);
        assert_string_equal(f[1], rf[2]);
        assert_string_equal(f[2], rf[3]);
        assert_string_equal(rf[4], "ok");
    }
    free(data);
    free(rows);
    pl_test_rmdir(dir);
}

/* What cannot be a heat map, refused before the sweep runs. */
static void heatmap_bad_input(void **state)
{
    (void)state;
    char dir[256];
    pl_test_tmpdir(dir, sizeof dir);
    static const struct {
        const char *args, *csv, *want;
    } cases[] = {
        {"--vary payload.mass=0:0.1:3 --vary beam.length=0.5:0.7:3 --plot-y hub.radius", NULL,
         "--plot-y = hub.radius: not a key of this sweep (allowed: payload.mass, beam.length)"},
        {"--vary payload.mass=0:0.1:3 --vary beam.length=0.5:0.7:3 --plot-y payload.mass", NULL,
         "--plot-y = payload.mass: the key of the x axis (allowed: another key)"},
        {"--vary payload.mass=0:0.1:3 --vary beam.length=0.5:0.7:3 --plot-y beam.length --plot-by beam.length", NULL,
         "--plot-by and --plot-y: give one of them"},
        {"--vary payload.mass=0:0.1:3 --vary beam.length=0.7:0.7:1 --plot-y beam.length", NULL,
         "--plot-y: key beam.length takes one value (allowed: two keys of 2 values or more for a heat map)"},
        {"--vary payload.mass=0:0.1:2 --vary beam.length=0.5:0.7:2 --vary hub.radius=0.01:0.02:2 "
         "--plot-y beam.length", NULL, "--plot: key hub.radius varies too (allowed: the keys of --plot-x and --plot-y"},
        {"--vary payload.mass=0:0.1:3 --vary beam.length=0.5:0.7:3 --plot-y beam.length --plot-metric status", NULL,
         "--plot-metric = status: not a numeric metric (allowed: f1_hz)"},
        {"--vary payload.mass=0:0.1:3 --plot-metric payload.mass", NULL,
         "--plot-metric = payload.mass: not a numeric metric"},
        {"--plot-y payload.mass", "beam.length,payload.mass\n0.5,0\n0.6,0\n0.5,0.1\n",
         "--plot-y: 3 sets are not the full grid of beam.length and payload.mass (2 x 2 values; allowed: every pair "
         "of values once)"},
        {"--plot-y payload.mass", "beam.length,payload.mass\n0.5,0\n0.6,0\n0.5,0.1\n0.5,0\n",
         "--plot-y: set 4 repeats beam.length = 0.5, payload.mass = 0: not the full grid"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[1400], csv[400], o[400], png[400];
        snprintf(o, sizeof o, "%s/out%zu.csv", dir, i);
        snprintf(png, sizeof png, "%s/fig%zu.png", dir, i);
        if (cases[i].csv) {
            snprintf(csv, sizeof csv, "%s/in%zu.csv", dir, i);
            assert_int_equal(pl_test_write_file(csv, cases[i].csv), 0);
            snprintf(args, sizeof args, "sweep --model pde --from-csv %s %s --frequencies 1 --plot %s -o %s", csv,
                     cases[i].args, png, o);
        } else {
            snprintf(args, sizeof args, "sweep --model pde %s --frequencies 1 --plot %s -o %s", cases[i].args, png, o);
        }
        const char *files[] = {o, png, NULL};
        assert_cli_refused(args, cases[i].want, files);
    }
    pl_test_rmdir(dir);
}

/* The library's own checks of the axes and the values. */
static void heatmap_library_bad_input(void **state)
{
    (void)state;
    char dir[256], path[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/h.png", dir);
    double x[3] = {1, 2, 3}, down[3] = {1, 3, 2}, y[2] = {-1, 1}, z[6] = {1, 2, 3, 4, 5, 6};
    double none[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
    pl_error e = {0};
    assert_int_equal(pl_plot_heatmap(down, 3, y, 2, z, "z", NULL, path, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "x[2] = 2 (allowed: finite, strictly increasing)"));
    assert_int_equal(pl_plot_heatmap(x, 1, y, 2, z, "z", NULL, path, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "1 x values (allowed: 2 to 100000)"));
    pl_plot_options o;
    pl_plot_options_default(&o);
    o.logy = 1;
    assert_int_equal(pl_plot_heatmap(x, 3, y, 2, z, "z", &o, path, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "y[0] = -1 on a log axis (allowed: > 0)"));
    assert_int_equal(pl_plot_heatmap(x, 3, y, 2, none, "z", NULL, path, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "no cell has a value"));
    assert_int_equal(pl_plot_heatmap(x, 3, y, 2, z, "z", NULL, "h.bmp", &e), PL_E_INVALID);
    assert_false(pl_test_file_exists(path));
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(heatmap_png_data_equal_rows),
        cmocka_unit_test(heatmap_svg_from_csv),
        cmocka_unit_test(heatmap_bad_input),
        cmocka_unit_test(heatmap_library_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
