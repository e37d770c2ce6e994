/* `--plot FILE` on simulate, bode, modes and eig: a valid PNG of the documented
 * size with the figure's data (FILE.csv) and script (FILE.gp) beside it, the data equal to what
 * the command itself writes, the physics behind them (rigid-body magnitude, mode-shape nodes),
 * SVG and PDF by extension, bad extensions, -o naming one of the plot's files (the figure's files
 * then take FILE.plot), --model pde, and a PATH without gnuplot (exit 1, CSV and script kept). */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define GNUPLOT_MISSING "gnuplot not found on PATH: install gnuplot-nox (scripts/install-deps); the data ("

static char g_tmp[256];
static char g_out[1 << 16], g_err[8192];

/* Runs the CLI in the folder dir with an environment prefix ("" or "PATH=..."); stdout and
 * stderr into g_out and g_err. Returns the exit status. */
static int run(const char *dir, const char *env, const char *args)
{
    char full[760];
    snprintf(full, sizeof full, "OPENBLAS_NUM_THREADS=1 %s", env);
    return pl_test_cli_env(dir, full, args, g_out, sizeof g_out, g_err, sizeof g_err);
}

/* A fresh folder for one test inside g_tmp. */
static void fresh_dir(const char *name, char *dir, size_t len)
{
    snprintf(dir, len, "%s/%s", g_tmp, name);
    pl_test_rmdir(dir);
    char cmd[700];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static char *file_in(const char *dir, const char *name)
{
    static char path[4][800];
    static int k;
    k = (k + 1) % 4;
    snprintf(path[k], sizeof path[k], "%s/%s", dir, name);
    return path[k];
}

static void assert_not_blank(const char *png)
{
    int c = pl_test_png_colours(png);
    if (c < 0) fprintf(stderr, "note: python3-pil missing, %s checked for size only\n", png);
    else assert_true(c > 8); /* curve, text, grid, antialiasing */
}

/* The CSV rows after the header: up to maxcol numbers per row ("nan" read as NaN) into
 * v[row * maxcol + col]; returns the number of rows. *header gets the first line. */
static int read_csv(const char *path, char *header, size_t hlen, double *v, int maxcol, int maxrow, int *ncol)
{
    char *text = pl_test_read_file(path, NULL);
    assert_non_null(text);
    char *save = NULL, *line = strtok_r(text, "\n", &save);
    assert_non_null(line);
    snprintf(header, hlen, "%s", line);
    int rows = 0;
    *ncol = 0;
    while ((line = strtok_r(NULL, "\n", &save)) && rows < maxrow) {
        int c = 0;
        for (char *p = line; c < maxcol;) {
            char *end;
            double x = strtod(p, &end);
            if (end == p) break;
            v[(size_t)rows * maxcol + c++] = x;
            if (*end != ',') break;
            p = end + 1;
        }
        if (c > *ncol) *ncol = c;
        rows++;
    }
    free(text);
    return rows;
}

static int setup(void **state)
{
    (void)state;
    pl_test_tmpdir(g_tmp, sizeof g_tmp);
    return g_tmp[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pl_test_rmdir(g_tmp);
    return 0;
}

/* simulate --plot: the figure's data are the t_s and tip_m columns of the rows written by -o. */
static void simulate_plot(void **state)
{
    (void)state;
    char dir[400];
    fresh_dir("sim", dir, sizeof dir);
    assert_int_equal(run(dir, "", "simulate --t-end 0.3 -o rows.csv --plot tip.png --summary"), 0);
    assert_png_size(file_in(dir, "tip.png"), 1000, 700);
    assert_not_blank(file_in(dir, "tip.png"));
    assert_non_null(strstr(g_out, "first_extremum_tip_m"));

    enum { MAXR = 400, MAXC = 12 };
    static double rows[MAXR * MAXC], fig[MAXR * MAXC];
    char h1[1024], h2[1024];
    int c1, c2;
    int n1 = read_csv(file_in(dir, "rows.csv"), h1, sizeof h1, rows, MAXC, MAXR, &c1);
    int n2 = read_csv(file_in(dir, "tip.csv"), h2, sizeof h2, fig, MAXC, MAXR, &c2);
    assert_int_equal(n1, 301); /* t = 0, 1 ms, ..., 0.3 s */
    assert_int_equal(n2, n1);
    assert_int_equal(c2, 2);
    assert_non_null(strstr(h1, "t_s,theta_rad,omega_rad_s,tip_m,"));
    assert_string_equal(h2, "time t (s),amm  10 modes"); /* the legend entry "amm, 10 modes" (the default size) */
    double lo = 0.0, tlo = 0.0;
    for (int i = 0; i < n1; i++) {
        assert_rel_floor(fig[i * MAXC], rows[i * MAXC], 1e-11, 1e-12);         /* t (s) */
        assert_rel_floor(fig[i * MAXC + 1], rows[i * MAXC + 3], 1e-11, 1e-15); /* w(L) (m) */
        if (fig[i * MAXC + 1] < lo) lo = fig[i * MAXC + 1], tlo = fig[i * MAXC];
    }
    /* The paper's first swing (Fig. 4): 5-12 mm near t = 0.124 s, and the summary's extremum. */
    assert_true(lo < -0.005 && lo > -0.012);
    assert_true(fabs(tlo - 0.124) < 0.002);
    const char *fe = strstr(g_out, "first_extremum_tip_m");
    double sum_tip = strtod(fe + strlen("first_extremum_tip_m"), NULL);
    assert_true(fabs(lo - sum_tip) <= 1e-3 * fabs(sum_tip)); /* rows every 1 ms, the extremum between */

    char *gp = pl_test_read_file(file_in(dir, "tip.gp"), NULL);
    assert_non_null(gp);
    assert_non_null(strstr(gp, "set terminal pngcairo size 1000,700"));
    assert_non_null(strstr(gp, "\"tip.csv\" using 1:2"));
    assert_non_null(strstr(gp, "set xlabel \"time t (s)\""));
    assert_non_null(strstr(gp, "set ylabel \"tip deflection w(L, t) (m)\""));
    assert_non_null(strstr(gp, "title \"amm, 10 modes\""));
    free(gp);
    assert_int_equal(pl_test_count_entries(dir), 4); /* rows.csv, tip.png, tip.csv, tip.gp: no temporary */
}

/* bode --plot: the figure's columns are the command's f_Hz, mag_dB, phase_deg; at 0.01 Hz torque
 * -> theta is the rigid body's 1/(J_total w^2). */
static void bode_plot(void **state)
{
    (void)state;
    char dir[400];
    fresh_dir("bode", dir, sizeof dir);
    assert_int_equal(run(dir, "", "bode --model amm --modes 8 --input torque --output theta --fmin 0.01 --fmax 1e4 "
                                  "--points 300 -o g.csv --plot bode.png"),
                     0);
    assert_png_size(file_in(dir, "bode.png"), 1000, 800);
    assert_not_blank(file_in(dir, "bode.png"));
    enum { MAXR = 400, MAXC = 8 };
    static double g[MAXR * MAXC], fig[MAXR * MAXC];
    char h1[1024], h2[1024];
    int c1, c2;
    int n1 = read_csv(file_in(dir, "g.csv"), h1, sizeof h1, g, MAXC, MAXR, &c1);
    int n2 = read_csv(file_in(dir, "bode.csv"), h2, sizeof h2, fig, MAXC, MAXR, &c2);
    assert_int_equal(n1, 300);
    assert_int_equal(n2, 300);
    assert_int_equal(c2, 3);
    assert_string_equal(h1, "f_Hz,mag_dB,phase_deg,re,im");
    assert_string_equal(h2, "f_Hz,amm  8 modes mag_dB,amm  8 modes phase_deg");
    for (int i = 0; i < n1; i++)
        for (int k = 0; k < 3; k++) {
            double a = fig[i * MAXC + k], b = g[i * MAXC + k];
            if (isnan(b)) assert_true(isnan(a)); /* a resonance on the grid: a gap */
            else assert_rel_floor(a, b, 1e-11, 1e-9);
        }
    pl_params p;
    pl_derived d;
    pl_params_default(&p);
    pl_params_derive(&p, &d);
    double w = 2.0 * PI * 0.01;
    assert_rel(fig[0], 0.01, 1e-12);
    assert_true(fabs(fig[1] - 20.0 * log10(1.0 / (d.J_total * w * w))) < 1e-3); /* dB; elastic part ~(f/3.4 Hz)^2 */
    assert_true(fabs(fig[2] + 180.0) < 1e-3);                                   /* -1/(J w^2): -180 deg */

    char *gp = pl_test_read_file(file_in(dir, "bode.gp"), NULL);
    assert_non_null(gp);
    assert_non_null(strstr(gp, "set terminal pngcairo size 1000,800"));
    assert_non_null(strstr(gp, "set multiplot"));
    assert_non_null(strstr(gp, "set logscale x 10"));
    assert_non_null(strstr(gp, "set ylabel \"|theta/tau| (dB re 1 rad/(N m))\""));
    assert_non_null(strstr(gp, "set ylabel \"phase (deg)\""));
    assert_non_null(strstr(gp, "set xlabel \"frequency f (Hz)\""));
    assert_non_null(strstr(gp, "\"bode.csv\" using 1:2"));
    assert_non_null(strstr(gp, "\"bode.csv\" using 1:3"));
    free(gp);

    /* A voltage input and a strain output: their units in the label; PDF by extension. */
    assert_int_equal(run(dir, "", "bode --model fem --elements 4 --input patch:1 --output strain --points 50 --fmax 1e4 "
                                  "--summary --plot v.pdf"),
                     0);
    char *pdf = pl_test_read_file(file_in(dir, "v.pdf"), NULL);
    assert_non_null(pdf);
    assert_memory_equal(pdf, "%PDF", 4);
    free(pdf);
    gp = pl_test_read_file(file_in(dir, "v.gp"), NULL);
    assert_non_null(gp);
    assert_non_null(strstr(gp, "set terminal pdfcairo"));
    assert_non_null(strstr(gp, "set ylabel \"|root strain/V_{1}| (dB re 1/V)\""));
    free(gp);
}

/* modes --plot: the listed elastic modes, each scaled to max |w| = 1, zero at the hub, elastic
 * mode k with k - 1 nodes inside the beam, its frequency as printed in the table. */
static void modes_plot(void **state)
{
    (void)state;
    char dir[400];
    fresh_dir("modes", dir, sizeof dir);
    assert_int_equal(run(dir, "", "modes --model fem --elements 16 --count 5 --plot shapes.png"), 0);
    assert_png_size(file_in(dir, "shapes.png"), 1000, 700);
    assert_not_blank(file_in(dir, "shapes.png"));
    enum { MAXR = 300, MAXC = 12 };
    static double v[MAXR * MAXC];
    char h[1024];
    int nc;
    int n = read_csv(file_in(dir, "shapes.csv"), h, sizeof h, v, MAXC, MAXR, &nc);
    assert_int_equal(n, 201);
    assert_int_equal(nc, 5); /* x and 4 elastic modes: lines 2-5 of the table */
    assert_true(v[0] == 0.0);
    assert_rel(v[(n - 1) * MAXC], 1.0, 1e-12); /* x = L = 1 m (Table 1) */
    /* The table's frequencies, printed lines 2-5, appear in the legend with 4 digits. */
    for (int k = 1; k <= 4; k++) {
        char key[32], label[64];
        snprintf(key, sizeof key, "\n%-5d ", k + 1);
        const char *line = strstr(g_out, key);
        assert_non_null(line);
        double f = strtod(line + strlen(key), NULL);
        snprintf(label, sizeof label, "mode %d  %.4g Hz", k, f);
        assert_non_null(strstr(h, label));
    }
    for (int k = 1; k <= 4; k++) {
        double big = 0.0;
        int changes = 0;
        for (int j = 0; j < n; j++) {
            double w = v[j * MAXC + k];
            if (fabs(w) > big) big = fabs(w);
            if (j + 1 < n && w * v[(j + 1) * MAXC + k] < 0.0) changes++;
        }
        assert_rel(big, 1.0, 1e-12);
        assert_true(fabs(v[k]) < 1e-12); /* w(0) = 0: the beam is clamped to the hub */
        assert_int_equal(changes, k - 1);
    }
    char *gp = pl_test_read_file(file_in(dir, "shapes.gp"), NULL);
    assert_non_null(gp);
    assert_non_null(strstr(gp, "set xlabel \"position along the beam x (m)\""));
    assert_non_null(strstr(gp, "Elastic mode shapes, model fem (16 elements)"));
    free(gp);

    /* fem-full with 3 elements: 11 coordinates, the rigid mode, 6 elastic and 4 electrical
     * modes; only the elastic ones are drawn. SVG by extension. */
    assert_int_equal(run(dir, "", "modes --model fem-full --elements 3 --count 11 --plot full.svg"), 0);
    int electrical = 0;
    for (const char *p = g_out; (p = strstr(p, "electrical")); p++) electrical++;
    assert_int_equal(electrical, 4);
    n = read_csv(file_in(dir, "full.csv"), h, sizeof h, v, MAXC, MAXR, &nc);
    assert_int_equal(nc, 7);
    char *svg = pl_test_read_file(file_in(dir, "full.svg"), NULL);
    assert_non_null(svg);
    assert_non_null(strstr(svg, "<svg"));
    assert_non_null(strstr(svg, "width=\"1000\""));
    assert_non_null(strstr(svg, "</svg>"));
    free(svg);

    /* More than 8 listed elastic modes: the first 8 are drawn (the line styles repeat after 8). */
    assert_int_equal(run(dir, "", "modes --modes 12 --count 12 --plot many.png"), 0);
    assert_non_null(strstr(g_err, "drawing the first 8 of the 11 listed elastic modes"));
    n = read_csv(file_in(dir, "many.csv"), h, sizeof h, v, MAXC, MAXR, &nc);
    assert_int_equal(nc, 9);
    assert_png_size(file_in(dir, "many.png"), 1000, 700);
}

/* eig --plot (the stability map) is one of the four commands too. */
static void eig_plot(void **state)
{
    (void)state;
    char dir[400];
    fresh_dir("eig", dir, sizeof dir);
    assert_int_equal(run(dir, "", "eig --plot map.png"), 0);
    assert_png_size(file_in(dir, "map.png"), 1000, 700);
    assert_not_blank(file_in(dir, "map.png"));
    assert_true(pl_test_file_exists(file_in(dir, "map.csv")));
    assert_true(pl_test_file_exists(file_in(dir, "map.gp")));
}

/* One line naming --plot and the allowed extensions, exit 2, nothing written. */
static void bad_extension(void **state)
{
    (void)state;
    static const char *const cmds[] = {
        "simulate --t-end 0.01 --plot tip.txt",
        "bode --model amm --input torque --output tip --plot bode.jpg",
        "modes --plot shapes",
        "simulate -o rows.csv --plot dir.png/noext",
    };
    char dir[400];
    for (size_t i = 0; i < sizeof cmds / sizeof *cmds; i++) {
        fresh_dir("badext", dir, sizeof dir);
        assert_int_equal(run(dir, "", cmds[i]), 2);
        assert_non_null(strstr(g_err, "piezolink: --plot = "));
        assert_non_null(strstr(g_err, "unknown format (allowed: FILE.png, FILE.svg, FILE.pdf)\n"));
        assert_ptr_equal(strchr(g_err, '\n'), g_err + strlen(g_err) - 1); /* one line */
        assert_string_equal(g_out, "");
        assert_int_equal(pl_test_count_entries(dir), 0);
    }
}

/* -o naming the plot's own CSV or script: both stand, the figure's files take the stem
 * FILE.plot (a note on stderr says so), and its script draws from its own data. */
static void plot_beside_output(void **state)
{
    (void)state;
    char dir[400];
    fresh_dir("beside", dir, sizeof dir);
    assert_int_equal(run(dir, "", "simulate --t-end 0.05 -o ./fig.csv --plot fig.png"), 0);
    assert_string_equal(g_err, "piezolink: note: -o ./fig.csv is a file of --plot = fig.png: the figure is fig.plot.png "
                               "(data fig.plot.csv, script fig.plot.gp)\n");
    enum { MAXR = 100, MAXC = 16 };
    static double rows[MAXR * MAXC], fig[MAXR * MAXC];
    char h1[1024], h2[1024];
    int c1, c2;
    int n1 = read_csv(file_in(dir, "fig.csv"), h1, sizeof h1, rows, MAXC, MAXR, &c1);
    int n2 = read_csv(file_in(dir, "fig.plot.csv"), h2, sizeof h2, fig, MAXC, MAXR, &c2);
    assert_non_null(strstr(h1, "t_s,theta_rad,omega_rad_s,tip_m,")); /* the command's rows */
    assert_int_equal(n1, 51);
    assert_int_equal(n2, n1);
    assert_int_equal(c2, 2);
    for (int i = 0; i < n1; i++) assert_rel_floor(fig[i * MAXC + 1], rows[i * MAXC + 3], 1e-11, 1e-15); /* w(L) (m) */
    assert_png_size(file_in(dir, "fig.plot.png"), 1000, 700);
    char *gp = pl_test_read_file(file_in(dir, "fig.plot.gp"), NULL);
    assert_non_null(gp);
    assert_non_null(strstr(gp, "\"fig.plot.csv\" using 1:2"));
    assert_non_null(strstr(gp, "outfile = \"fig.plot.png\""));
    free(gp);
    assert_int_equal(pl_test_count_entries(dir), 4); /* fig.csv and the figure's three files */

    /* bode writing its CSV under the name of the figure's script */
    assert_int_equal(run(dir, "", "bode --model amm --input torque --output tip --points 30 -o fig2.gp --plot fig2.svg"), 0);
    char *g = pl_test_read_file(file_in(dir, "fig2.gp"), NULL);
    assert_non_null(g);
    assert_memory_equal(g, "f_Hz,mag_dB,phase_deg,re,im\n", 28);
    free(g);
    assert_true(pl_test_file_exists(file_in(dir, "fig2.plot.svg")));
    assert_true(pl_test_file_exists(file_in(dir, "fig2.plot.csv")));
    assert_true(pl_test_file_exists(file_in(dir, "fig2.plot.gp")));
    assert_false(pl_test_file_exists(file_in(dir, "fig2.svg")));
}

/* --plot with --model pde, or with nothing to draw: exit 2 before any work. */
static void refused_combinations(void **state)
{
    (void)state;
    char dir[400];
    fresh_dir("clash", dir, sizeof dir);
    assert_int_equal(run(dir, "", "modes --model pde --plot pde.png"), 2);
    assert_string_equal(g_err, "piezolink: modes: option '--plot' is not for --model pde (only amm, fem, fem-full)\n");
    assert_string_equal(g_out, "");
    /* --count 1 lists the rigid rotation only: nothing to draw. */
    assert_int_equal(run(dir, "", "modes --count 1 --plot rigid.png"), 2);
    assert_non_null(strstr(g_err, "--plot = rigid.png: the listed modes include no elastic mode"));
    assert_int_equal(pl_test_count_entries(dir), 0);
}

/* A PATH without gnuplot: exit 1, the documented message, the CSV and script kept, no image,
 * the command's own output still complete; the kept script draws the figure afterwards. */
static void missing_gnuplot(void **state)
{
    (void)state;
    char dir[400], env[700];
    fresh_dir("nognuplot", dir, sizeof dir);
    snprintf(env, sizeof env, "PATH='%s/emptybin'", g_tmp);
    char mk[800];
    snprintf(mk, sizeof mk, "mkdir -p '%s/emptybin'", g_tmp);
    assert_int_equal(system(mk), 0);
    static const struct { const char *args, *stem; } cases[] = {
        {"simulate --t-end 0.05 -o rows.csv --plot sim.png", "sim"},
        {"bode --model amm --input torque --output tip --points 40 -o g.csv --plot bode.png", "bode"},
        {"modes --model fem --elements 8 --plot modes.png", "modes"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        assert_int_equal(run(dir, env, cases[i].args), 1);
        char msg[300], name[64];
        snprintf(msg, sizeof msg, GNUPLOT_MISSING "%s.csv) and script (%s.gp) were kept\n", cases[i].stem, cases[i].stem);
        assert_non_null(strstr(g_err, msg));
        snprintf(name, sizeof name, "%s.csv", cases[i].stem);
        assert_true(pl_test_file_exists(file_in(dir, name)));
        snprintf(name, sizeof name, "%s.gp", cases[i].stem);
        assert_true(pl_test_file_exists(file_in(dir, name)));
        snprintf(name, sizeof name, "%s.png", cases[i].stem);
        assert_false(pl_test_file_exists(file_in(dir, name)));
    }
    /* The command's own output is complete: 51 rows of simulate, 40 frequencies of bode, the
     * modes table on stdout. */
    enum { MAXR = 100, MAXC = 12 };
    static double v[MAXR * MAXC];
    char h[1024];
    int nc;
    assert_int_equal(read_csv(file_in(dir, "rows.csv"), h, sizeof h, v, MAXC, MAXR, &nc), 51);
    assert_int_equal(read_csv(file_in(dir, "g.csv"), h, sizeof h, v, MAXC, MAXR, &nc), 40);
    assert_non_null(strstr(g_out, "# natural frequencies, model fem (8 elements"));
    assert_int_equal(pl_test_count_entries(dir), 8); /* rows.csv, g.csv and three .csv + .gp pairs */

    char cmd[800];
    snprintf(cmd, sizeof cmd, "cd '%s' && gnuplot bode.gp 2>/dev/null", dir);
    assert_int_equal(system(cmd), 0);
    assert_png_size(file_in(dir, "bode.png"), 1000, 800);
}

/* Every command's --help names --plot and its extensions. */
static void help_texts(void **state)
{
    (void)state;
    static const char *const cmds[] = {"simulate --help", "bode --help", "modes --help", "eig --help"};
    for (size_t i = 0; i < sizeof cmds / sizeof *cmds; i++) {
        assert_int_equal(run(g_tmp, "", cmds[i]), 0);
        assert_non_null(strstr(g_out, "\n      --plot FILE.png|.svg|.pdf\n"));
        assert_non_null(strstr(g_out, "FILE.csv and FILE.gp"));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(simulate_plot),        cmocka_unit_test(bode_plot),     cmocka_unit_test(modes_plot),
        cmocka_unit_test(eig_plot),             cmocka_unit_test(bad_extension), cmocka_unit_test(plot_beside_output),
        cmocka_unit_test(refused_combinations),
        cmocka_unit_test(missing_gnuplot),      cmocka_unit_test(help_texts),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
