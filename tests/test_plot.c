/* Plots: data as CSV and a gnuplot script beside every figure, gnuplot run as
 * a child process, PNG/SVG/PDF by extension, the Bode layout, and the missing-gnuplot error. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define PI 3.14159265358979323846

#define NPT 200
static double X[NPT], Y1[NPT], Y2[NPT];

static void fill_curves(void)
{
    for (int i = 0; i < NPT; i++) {
        X[i] = 2.0 * i / (NPT - 1);
        Y1[i] = exp(-X[i]) * sin(2 * PI * 3 * X[i]);
        Y2[i] = 0.5 * cos(2 * PI * X[i]);
    }
}

static void xy_png_with_csv_and_script(void **state)
{
    (void)state;
    fill_curves();
    char dir[256], png[400], csv[400], gp[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(png, sizeof png, "%s/time.png", dir);
    snprintf(csv, sizeof csv, "%s/time.csv", dir);
    snprintf(gp, sizeof gp, "%s/time.gp", dir);
    pl_plot_series s[2] = {{"decaying, 3 Hz", X, Y1, NULL, NPT, 0}, {"cosine, 1 Hz", X, Y2, NULL, NPT, 0}};
    pl_plot_options o;
    pl_plot_options_default(&o);
    o.width = 640;
    o.height = 480;
    o.title = "Two curves";
    o.xlabel = "time t (s)";
    o.ylabel = "tip deflection w(L) (m)";
    pl_error e = {0};
    assert_int_equal(pl_plot_xy(s, 2, &o, png, &e), PL_OK);
    assert_png_size(png, 640, 480);
    int colours = pl_test_png_colours(png);
    if (colours < 0) fprintf(stderr, "note: python3-pil missing, PNG checked for size only\n");
    else assert_true(colours > 8); /* two coloured curves, text and grid, antialiased */

    /* The CSV has a header naming the curves, then x, y1, y2 per row with the exact values. */
    char *text = pl_test_read_file(csv, NULL);
    assert_non_null(text);
    assert_non_null(strstr(text, "time t (s),decaying  3 Hz,cosine  1 Hz\n"));
    char *row = strchr(text, '\n') + 1;
    for (int i = 0; i < NPT; i++) {
        double a, b, c;
        assert_int_equal(sscanf(row, "%lf,%lf,%lf", &a, &b, &c), 3);
        assert_rel_floor(a, X[i], 1e-11, 1e-300);
        assert_rel_floor(b, Y1[i], 1e-11, 1e-12);
        assert_rel_floor(c, Y2[i], 1e-11, 1e-12);
        row = strchr(row, '\n') + 1;
    }
    assert_int_equal(*row, '\0');
    free(text);
    /* The script is readable and names its terminal, size, data and the labels. */
    text = pl_test_read_file(gp, NULL);
    assert_non_null(text);
    assert_non_null(strstr(text, "pngcairo size 640,480"));
    assert_non_null(strstr(text, "\"time.csv\" using 1:2"));
    assert_non_null(strstr(text, "\"time.csv\" using 1:3"));
    assert_non_null(strstr(text, "set xlabel \"time t (s)\""));
    assert_non_null(strstr(text, "title \"decaying, 3 Hz\" noenhanced"));
    free(text);
    /* Only the figure, its data and its script: no temporaries left. */
    assert_int_equal(pl_test_count_entries(dir), 3);

    /* Restyling: the user edits the script and reruns gnuplot in the folder. */
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "cd '%s' && rm time.png && sed -i 's/size 640,480/size 320,200/' time.gp && gnuplot time.gp", dir);
    assert_int_equal(system(cmd), 0);
    assert_png_size(png, 320, 200);
    pl_test_rmdir(dir);
}

static void curves_on_different_grids(void **state)
{
    (void)state;
    fill_curves();
    char dir[256], png[400], csv[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(png, sizeof png, "%s/conv.png", dir);
    snprintf(csv, sizeof csv, "%s/conv.csv", dir);
    double n1[4] = {1, 2, 4, 8}, e1[4] = {1e-1, 6e-3, 4e-4, 2.5e-5};
    double n2[3] = {2, 4, 8}, e2[3] = {3e-2, 2e-4, 1e-6};
    pl_plot_series s[2] = {{"FEM", n1, e1, NULL, 4, 1}, {"AMM", n2, e2, NULL, 3, 1}};
    pl_plot_options o;
    pl_plot_options_default(&o);
    o.logx = o.logy = 1;
    o.xlabel = "N";
    o.ylabel = "relative error";
    pl_error e = {0};
    assert_int_equal(pl_plot_xy(s, 2, &o, png, &e), PL_OK);
    assert_png_size(png, 1000, 700);
    char *text = pl_test_read_file(csv, NULL);
    assert_non_null(text);
    /* One column pair per curve; the shorter one padded with empty fields. */
    assert_non_null(strstr(text, "FEM N,FEM y,AMM N,AMM y\n1,0.1,2,0.03\n"));
    assert_non_null(strstr(text, "\n8,2.5e-05,,\n"));
    free(text);
    pl_test_rmdir(dir);
}

static void bode_svg_and_pdf(void **state)
{
    (void)state;
    /* G = 1 / (1 - (w/w0)^2 + 2 j z w/w0): magnitude and phase against the closed form. */
    enum { NF = 300 };
    double f[NF], re[NF], im[NF], mag[NF], ph[NF];
    for (int i = 0; i < NF; i++) {
        f[i] = pow(10.0, -1.0 + 4.0 * i / (NF - 1));
        double r = f[i] / 10.0, z = 0.05, den = (1 - r * r) * (1 - r * r) + 4 * z * z * r * r;
        re[i] = (1 - r * r) / den;
        im[i] = -2 * z * r / den;
    }
    re[5] = NAN; /* a singular point leaves a gap */
    pl_bode_mag_phase(re, im, NF, mag, ph);
    for (int i = 0; i < NF; i++) {
        if (i == 5) {
            assert_true(isnan(mag[i]) && isnan(ph[i]));
            continue;
        }
        double r = f[i] / 10.0;
        assert_rel_floor(mag[i], -10.0 * log10((1 - r * r) * (1 - r * r) + 0.01 * r * r), 1e-10, 1e-6);
        assert_rel_floor(ph[i], -atan2(0.1 * r, 1 - r * r) * 180.0 / PI, 1e-12, 1e-12);
        assert_true(ph[i] <= 0.0 && ph[i] >= -180.0);
    }
    /* Undamped collocated response, real, alternating sign (-1/(J w^2), then zero, pole, ...):
     * the phase starts at -180 (not +180) and alternates between -180 and 0. */
    double r2[6] = {-5, -1, 2, 0.5, -0.1, 3e-3}, i2[6] = {0, 0, 0, 0, -0.0, 0}, m2[6], p2[6];
    pl_bode_mag_phase(r2, i2, 6, m2, p2);
    const double p_expect[6] = {-180, -180, 0, 0, -180, 0};
    for (int i = 0; i < 6; i++) {
        assert_rel_floor(p2[i], p_expect[i], 1e-12, 1e-9);
        assert_rel(m2[i], 20 * log10(fabs(r2[i])), 1e-12);
    }
    char dir[256], svg[400], pdf[400], gp[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(svg, sizeof svg, "%s/bode.svg", dir);
    snprintf(pdf, sizeof pdf, "%s/bode.pdf", dir);
    snprintf(gp, sizeof gp, "%s/bode.gp", dir);
    pl_plot_series s = {"oscillator, zeta = 0.05", f, mag, ph, NF, 0};
    pl_plot_options o;
    pl_plot_options_default(&o);
    o.width = 800;
    o.height = 600;
    o.ylabel = "|G| (dB re 1 m/N)";
    pl_error e = {0};
    assert_int_equal(pl_plot_bode(&s, 1, &o, svg, &e), PL_OK);
    char *text = pl_test_read_file(svg, NULL);
    assert_non_null(text);
    assert_non_null(strstr(text, "<svg"));
    assert_non_null(strstr(text, "width=\"800\""));
    assert_non_null(strstr(text, "</svg>"));
    free(text);
    text = pl_test_read_file(gp, NULL);
    assert_non_null(text);
    /* Two panels with the same left margin, log frequency axis, magnitude and phase columns. */
    assert_non_null(strstr(text, "set multiplot"));
    assert_non_null(strstr(text, "set lmargin at screen 0.12"));
    assert_non_null(strstr(text, "set logscale x 10"));
    assert_non_null(strstr(text, "using 1:2"));
    assert_non_null(strstr(text, "using 1:3"));
    assert_non_null(strstr(text, "set ylabel \"phase (deg)\""));
    assert_non_null(strstr(text, "set xlabel \"frequency f (Hz)\""));
    free(text);
    assert_int_equal(pl_plot_bode(&s, 1, &o, pdf, &e), PL_OK);
    text = pl_test_read_file(pdf, NULL);
    assert_non_null(text);
    assert_memory_equal(text, "%PDF", 4);
    free(text);
    pl_test_rmdir(dir);
}

static void missing_gnuplot_keeps_data(void **state)
{
    (void)state;
    fill_curves();
    char dir[256], empty[256], png[400], csv[400], gp[400];
    pl_test_tmpdir(dir, sizeof dir);
    pl_test_tmpdir(empty, sizeof empty);
    snprintf(png, sizeof png, "%s/fig.png", dir);
    snprintf(csv, sizeof csv, "%s/fig.csv", dir);
    snprintf(gp, sizeof gp, "%s/fig.gp", dir);
    pl_plot_series s = {"curve", X, Y1, NULL, NPT, 0};
    char *old = getenv("PATH") ? strdup(getenv("PATH")) : NULL;
    setenv("PATH", empty, 1); /* a PATH without gnuplot */
    pl_error e = {0};
    pl_status st = pl_plot_xy(&s, 1, NULL, png, &e);
    if (old) setenv("PATH", old, 1);
    free(old);
    assert_int_equal(st, PL_E_EXTERNAL);
    assert_int_equal(e.status, PL_E_EXTERNAL);
    assert_non_null(strstr(e.message, "gnuplot not found on PATH"));
    assert_non_null(strstr(e.message, "install gnuplot-nox (scripts/install-deps)"));
    assert_non_null(strstr(e.message, csv));
    assert_non_null(strstr(e.message, gp));
    assert_true(pl_test_file_exists(csv));
    assert_true(pl_test_file_exists(gp));
    assert_false(pl_test_file_exists(png));
    assert_int_equal(pl_test_count_entries(dir), 2);
    pl_test_rmdir(dir);
    pl_test_rmdir(empty);
}

static void failing_gnuplot_leaves_no_image(void **state)
{
    (void)state;
    fill_curves();
    char dir[256], png[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(png, sizeof png, "%s/fig.png", dir);
    pl_plot_series s = {"curve", X, Y1, NULL, NPT, 0};
    pl_plot_options o;
    pl_plot_options_default(&o);
    o.gnuplot = "false"; /* runs, exits with status 1 */
    pl_error e = {0};
    assert_int_equal(pl_plot_xy(&s, 1, &o, png, &e), PL_E_EXTERNAL);
    assert_non_null(strstr(e.message, "exit status 1"));
    assert_false(pl_test_file_exists(png));
    assert_int_equal(pl_test_count_entries(dir), 2); /* CSV and script, no temporary image */
    /* A broken script: gnuplot's own complaint is passed on. */
    o.gnuplot = NULL;
    double neg[NPT];
    for (int i = 0; i < NPT; i++) neg[i] = -1.0 - X[i];
    s.y = neg;
    o.logy = 1; /* only negative values on a log axis: gnuplot refuses to draw */
    assert_int_equal(pl_plot_xy(&s, 1, &o, png, &e), PL_E_EXTERNAL);
    assert_non_null(strstr(e.message, "gnuplot failed on"));
    assert_false(pl_test_file_exists(png));
    pl_test_rmdir(dir);
}

static void bad_requests(void **state)
{
    (void)state;
    fill_curves();
    pl_plot_series s = {"curve", X, Y1, NULL, NPT, 0};
    pl_error e = {0};
    assert_int_equal(pl_plot_xy(&s, 1, NULL, "/tmp/figure.jpg", &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "allowed: FILE.png, FILE.svg, FILE.pdf"));
    assert_int_equal(pl_plot_xy(&s, 0, NULL, "/tmp/figure.png", &e), PL_E_INVALID);
    assert_int_equal(pl_plot_bode(&s, 1, NULL, "/tmp/figure.png", &e), PL_E_INVALID); /* no phase */
    assert_non_null(strstr(e.message, "has no data"));
    assert_int_equal(pl_plot_xy(&s, 1, NULL, "/nonexistent-dir/figure.png", &e), PL_E_IO);
}

/* The stability map: the reduced FEM curve for one element equals the closed form of the Schur
 * complement, EI* (8 - sqrt 52) below the critical h12 (EI* (8 + sqrt 52) above), and the full
 * K crosses zero at the same h12. Drawn through `piezolink eig --plot`. */
static void stability_map_via_eig(void **state)
{
    (void)state;
    char dir[256], args[600], png[400], csv[400], err[2048];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(png, sizeof png, "%s/stab.png", dir);
    snprintf(csv, sizeof csv, "%s/stab.csv", dir);
    snprintf(args, sizeof args, "eig --plot '%s'", png);
    assert_int_equal(pl_test_cli(args, NULL, 0, err, sizeof err), 0);
    assert_png_size(png, 1000, 700);
    char *text = pl_test_read_file(csv, NULL);
    assert_non_null(text);
    char *row = strchr(text, '\n') + 1;
    int rows = 0, sign_changes = 0;
    double prev_full = NAN;
    pl_derived d;
    pl_params p;
    pl_params_default(&p);
    pl_params_derive(&p, &d);
    for (; *row; row = strchr(row, '\n') + 1, rows++) {
        double h, full, red;
        assert_int_equal(sscanf(row, "%lf,%lf,%lf", &h, &full, &red), 3);
        double hL = 4e-7 * h, ei = d.c_L - hL * hL / d.beta_L;
        assert_rel(red, ei * (ei > 0 ? 8 - sqrt(52.0) : 8 + sqrt(52.0)), 1e-9);
        if (isfinite(prev_full) && (prev_full > 0) != (full > 0)) {
            sign_changes++;
            assert_true(h > d.h12_critical); /* the first point past the critical coupling */
        }
        prev_full = full;
    }
    assert_int_equal(rows, 81);
    assert_int_equal(sign_changes, 1);
    free(text);
    pl_test_rmdir(dir);
}

/* Mode shapes: each curve scaled to max |w| = 1, zero at the clamped root. */
static void mode_shapes_scaled(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 6);
    pl_error e = {0};
    char dir[256], svg[400], csv[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(svg, sizeof svg, "%s/shapes.svg", dir);
    snprintf(csv, sizeof csv, "%s/shapes.csv", dir);
    assert_int_equal(pl_plot_mode_shapes(s, 3, 101, NULL, svg, &e), PL_OK);
    pl_system_free(s);
    char *text = pl_test_read_file(csv, NULL);
    assert_non_null(text);
    assert_non_null(strstr(text, "mode 1  3.386 Hz")); /* the comma of the label is blanked in the CSV header */
    double big[3] = {0, 0, 0};
    int rows = 0;
    for (char *row = strchr(text, '\n') + 1; *row; row = strchr(row, '\n') + 1, rows++) {
        double x, w[3];
        assert_int_equal(sscanf(row, "%lf,%lf,%lf,%lf", &x, &w[0], &w[1], &w[2]), 4);
        for (int k = 0; k < 3; k++) {
            if (rows == 0) assert_true(fabs(w[k]) < 1e-12);
            big[k] = fmax(big[k], fabs(w[k]));
        }
    }
    assert_int_equal(rows, 101);
    for (int k = 0; k < 3; k++) assert_rel(big[k], 1.0, 1e-12);
    free(text);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(xy_png_with_csv_and_script),
        cmocka_unit_test(curves_on_different_grids),
        cmocka_unit_test(bode_svg_and_pdf),
        cmocka_unit_test(missing_gnuplot_keeps_data),
        cmocka_unit_test(failing_gnuplot_leaves_no_image),
        cmocka_unit_test(bad_requests),
        cmocka_unit_test(stability_map_via_eig),
        cmocka_unit_test(mode_shapes_scaled),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
