/* The frequency-domain commands: poles against modes (undamped: the natural frequencies to
 * 1e-9; damped: the closed forms of stiffness-proportional and modal damping), zeros against the
 * exact PDE's antiresonances (sign changes of its closed-form response) and the rate output's
 * extra zero at 0, bode --summary against modes, the MIMO columns against single-pair runs
 * (string for string), the refined grid around the modes, and the default range. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BUF (1 << 20)
#define PI 3.14159265358979323846
static char g_out[BUF], g_err[8192];

static cJSON *run_json(const char *args)
{
    int rc = pl_test_cli(args, g_out, sizeof g_out, g_err, sizeof g_err);
    if (rc != 0) print_error("piezolink %s: exit %d: %s", args, rc, g_err);
    assert_int_equal(rc, 0);
    cJSON *doc = cJSON_Parse(g_out);
    assert_non_null(doc);
    return doc;
}

static double num(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItem(o, key);
    assert_non_null(v);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

/* freq_hz of modes' entries (count of them) into f; returns the count. */
static int modes_hz(const char *model, int count, double *f)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "modes --model %s --count %d --json", model, count);
    cJSON *doc = run_json(cmd), *arr = cJSON_GetObjectItem(doc, "frequencies");
    int n = cJSON_GetArraySize(arr);
    for (int i = 0; i < n; i++) f[i] = num(cJSON_GetArrayItem(arr, i), "freq_hz");
    cJSON_Delete(doc);
    return n;
}

static const char *const models[] = {"amm --modes 8", "fem --elements 12", "fem-full --elements 6"};

/* Undamped: every pole is +-j 2 pi f of modes' mode, to 1e-9; the rigid double pole at 0. */
static void poles_match_modes(void **state)
{
    (void)state;
    for (int m = 0; m < 3; m++) {
        double f[16];
        int nm = modes_hz(models[m], 7, f);
        assert_int_equal(nm, 7);
        char cmd[256];
        snprintf(cmd, sizeof cmd, "poles --model %s --count 7 --json", models[m]);
        cJSON *doc = run_json(cmd), *arr = cJSON_GetObjectItem(doc, "poles");
        assert_int_equal(cJSON_GetArraySize(arr), 14);
        for (int i = 0; i < 14; i++) {
            const cJSON *p = cJSON_GetArrayItem(arr, i);
            int mode = (int)num(p, "mode");
            assert_int_equal(mode, i / 2 + 1);
            assert_true(num(p, "re_rad_s") == 0.0);
            assert_rel_floor(num(p, "freq_hz"), f[mode - 1], 1e-9, 1e-300);
            assert_rel_floor(fabs(num(p, "im_rad_s")) / (2 * PI), f[mode - 1], 1e-9, 1e-300);
            assert_string_equal(cJSON_GetObjectItem(p, "kind")->valuestring, mode == 1 ? "rigid" : "elastic");
        }
        cJSON_Delete(doc);
        /* the text table and the CSV list the same */
        snprintf(cmd, sizeof cmd, "poles --model %s --count 7", models[m]);
        assert_int_equal(pl_test_cli(cmd, g_out, sizeof g_out, g_err, sizeof g_err), 0);
        assert_non_null(strstr(g_out, "pole  mode  kind"));
        snprintf(cmd, sizeof cmd, "poles --model %s --count 7 -o -", models[m]);
        assert_int_equal(pl_test_cli(cmd, g_out, sizeof g_out, g_err, sizeof g_err), 0);
        assert_memory_equal(g_out, "index,mode,kind,freq_Hz,omega_rad_s,zeta,re_rad_s,im_rad_s\n", 57);
        double fr;
        const char *row = strstr(g_out, "\n3,2,elastic,");
        assert_non_null(row);
        assert_int_equal(sscanf(row, "\n3,2,elastic,%lf", &fr), 1);
        assert_rel(fr, f[1], 1e-15);
    }
    /* --fmax: the modes up to that natural frequency */
    double f[8];
    modes_hz("fem --elements 12", 5, f);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "poles --model fem --elements 12 --fmax %.17g --json", 0.5 * (f[3] + f[4]));
    cJSON *doc = run_json(cmd);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(doc, "poles")), 8);
    cJSON_Delete(doc);
}

/* Damped: D = beta K gives zeta = beta omega / 2 at the undamped omega (the modes unchanged);
 * modal damping zeta on the first n elastic modes gives exactly that ratio there and none above. */
static void damped_poles_closed_form(void **state)
{
    (void)state;
    double f[8];
    modes_hz("fem --elements 12", 6, f);
    const double beta = 1e-4;
    cJSON *doc = run_json("poles --model fem --elements 12 --count 6 --damping-beta 1e-4 --json");
    cJSON *arr = cJSON_GetObjectItem(doc, "poles");
    for (int i = 2; i < 12; i++) {
        const cJSON *p = cJSON_GetArrayItem(arr, i);
        double w = 2 * PI * f[i / 2];
        assert_rel(num(p, "omega_rad_s"), w, 1e-9);
        assert_rel(num(p, "zeta"), beta * w / 2, 1e-9);
        assert_rel(num(p, "re_rad_s"), -beta * w * w / 2, 1e-9);
    }
    cJSON_Delete(doc);
    doc = run_json("poles --model fem --elements 12 --count 6 --damping-zeta 0.02 --damping-modes 3 --json");
    arr = cJSON_GetObjectItem(doc, "poles");
    for (int i = 2; i < 12; i++) {
        const cJSON *p = cJSON_GetArrayItem(arr, i);
        assert_rel(num(p, "omega_rad_s"), 2 * PI * f[i / 2], 1e-9);
        if (i < 8) assert_rel(num(p, "zeta"), 0.02, 1e-8);
        else assert_true(fabs(num(p, "zeta")) < 1e-9);
    }
    cJSON_Delete(doc);
}

/* the values after `key ` on its line of text (at most max) */
static int line_values(const char *text, const char *key, double *v, int max)
{
    char k[96];
    snprintf(k, sizeof k, "\n%s ", key);
    const char *p = strstr(text, k);
    if (!p) return -1;
    p += strlen(k);
    int n = 0;
    char *end;
    while (n < max && *p != '\n') {
        v[n] = strtod(p, &end);
        if (end == p) break;
        n++;
        p = end;
    }
    return n;
}

/* The zeros of the fine FEM against the PDE's antiresonances (an independent closed form,
 * bisected), collocated (theta/torque: the clamped beam's frequencies) and not (tip/torque);
 * hub_rate has those of theta and one more at 0. */
static void zeros_against_pde(void **state)
{
    (void)state;
    const char *outs[2] = {"theta", "tip"};
    for (int k = 0; k < 2; k++) {
        char cmd[256];
        snprintf(cmd, sizeof cmd, "bode --model pde --input torque --output %s --fmin 1 --fmax 160 --points 800 --summary",
                 outs[k]);
        assert_int_equal(pl_test_cli(cmd, g_out, sizeof g_out, g_err, sizeof g_err), 0);
        double ref[32];
        int nref = line_values(g_out, "antiresonances_Hz", ref, 32);
        assert_int_equal(nref, k == 0 ? 5 : 4);
        snprintf(cmd, sizeof cmd, "zeros --model fem --elements 48 --input torque --output %s --fmax 160 --json", outs[k]);
        cJSON *doc = run_json(cmd), *arr = cJSON_GetObjectItem(doc, "zeros");
        int n = 0;
        for (int i = 0; i < cJSON_GetArraySize(arr); i++) {
            const cJSON *z = cJSON_GetArrayItem(arr, i);
            if (!(num(z, "im_rad_s") > 0.0) || num(z, "freq_hz") < 1.0) continue;
            assert_true(num(z, "re_rad_s") == 0.0); /* undamped: on the axis */
            assert_true(n < nref);
            assert_rel(num(z, "freq_hz"), ref[n], 1e-5); /* the FEM's discretization error */
            n++;
        }
        assert_int_equal(n, nref);
        assert_int_equal((int)num(doc, "relative_degree"), 2);
        cJSON_Delete(doc);
    }
    cJSON *th = run_json("zeros --model fem --elements 10 --input torque --output theta --json");
    cJSON *hr = run_json("zeros --model fem --elements 10 --input torque --output hub_rate --json");
    cJSON *zt = cJSON_GetObjectItem(th, "zeros"), *zh = cJSON_GetObjectItem(hr, "zeros");
    int nt = cJSON_GetArraySize(zt);
    assert_int_equal(cJSON_GetArraySize(zh), nt + 1);
    assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(zh, 0), "kind")->valuestring, "origin");
    for (int i = 0; i < nt; i++) {
        assert_true(num(cJSON_GetArrayItem(zh, i + 1), "im_rad_s") == num(cJSON_GetArrayItem(zt, i), "im_rad_s"));
        assert_true(num(cJSON_GetArrayItem(zh, i + 1), "re_rad_s") == num(cJSON_GetArrayItem(zt, i), "re_rad_s"));
    }
    assert_int_equal((int)num(hr, "relative_degree"), 1);
    cJSON_Delete(th);
    cJSON_Delete(hr);
    /* the collocated patch pair: the reduced FEM's charge:1 has the feedthrough C_1 V_1 (relative
     * degree 0), the full FEM's is a row of its electrical coordinates (no feedthrough): the same
     * zeros */
    cJSON *zr = run_json("zeros --model fem --elements 12 --input patch:1 --output charge:1 --fmax 300 --json");
    cJSON *zf = run_json("zeros --model fem-full --elements 12 --input patch:1 --output charge:1 --fmax 300 --json");
    cJSON *ar = cJSON_GetObjectItem(zr, "zeros"), *af = cJSON_GetObjectItem(zf, "zeros");
    assert_int_equal((int)num(zr, "relative_degree"), 0);
    assert_int_equal(cJSON_GetArraySize(ar), cJSON_GetArraySize(af));
    assert_true(cJSON_GetArraySize(ar) >= 8);
    for (int i = 0; i < cJSON_GetArraySize(ar); i++) {
        assert_rel_floor(num(cJSON_GetArrayItem(ar, i), "im_rad_s"), num(cJSON_GetArrayItem(af, i), "im_rad_s"), 1e-8, 1e-300);
        assert_true(num(cJSON_GetArrayItem(ar, i), "re_rad_s") == 0.0);
    }
    cJSON_Delete(zr);
    cJSON_Delete(zf);
    /* a patch does not turn the free hub: the rigid pair is matched by a double zero at 0 */
    cJSON *pt = run_json("zeros --model amm --modes 6 --input patch:1 --output tip --json");
    zt = cJSON_GetObjectItem(pt, "zeros");
    for (int i = 0; i < 2; i++)
        assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(zt, i), "kind")->valuestring, "origin");
    cJSON_Delete(pt);
}

/* bode --summary's resonances are the modes in the range, to 1e-9 (JSON, %.17g), on every finite
 * model; its antiresonances are the zeros command's. */
static void summary_matches_modes(void **state)
{
    (void)state;
    for (int m = 0; m < 3; m++) {
        double f[40];
        int nm = modes_hz(models[m], 30, f);
        char cmd[256];
        snprintf(cmd, sizeof cmd, "bode --model %s --input torque --output theta --fmin 1 --fmax 400 --points 20 --json",
                 models[m]);
        cJSON *doc = run_json(cmd), *res = cJSON_GetObjectItem(doc, "resonances_Hz");
        int n = 0;
        for (int j = 1; j < nm; j++)
            if (f[j] >= 1 && f[j] <= 400) {
                assert_true(n < cJSON_GetArraySize(res));
                assert_rel(cJSON_GetArrayItem(res, n)->valuedouble, f[j], 1e-9);
                n++;
            }
        assert_true(n >= 3);
        assert_int_equal(cJSON_GetArraySize(res), n);
        cJSON_Delete(doc);
    }
    assert_int_equal(pl_test_cli("bode --model fem --elements 12 --input torque --output tip --fmin 1 --fmax 400 "
                                 "--points 20 --summary",
                                 g_out, sizeof g_out, g_err, sizeof g_err),
                     0);
    double anti[32];
    int na = line_values(g_out, "antiresonances_Hz", anti, 32);
    cJSON *doc = run_json("zeros --model fem --elements 12 --input torque --output tip --fmax 400 --json");
    cJSON *arr = cJSON_GetObjectItem(doc, "zeros");
    int n = 0;
    for (int i = 0; i < cJSON_GetArraySize(arr); i++) {
        const cJSON *z = cJSON_GetArrayItem(arr, i);
        if (num(z, "im_rad_s") > 0.0 && num(z, "freq_hz") >= 1.0) {
            assert_true(n < na);
            assert_rel(anti[n++], num(z, "freq_hz"), 1e-8); /* printed with 9 digits */
        }
    }
    assert_int_equal(n, na);
    assert_true(na >= 3);
    cJSON_Delete(doc);
    /* damped: the poles' ratio on its own line */
    assert_int_equal(pl_test_cli("bode --model fem --elements 12 --input torque --output theta --fmin 1 --fmax 60 "
                                 "--points 20 --damping-zeta 0.05 --damping-modes 2 --summary",
                                 g_out, sizeof g_out, g_err, sizeof g_err),
                     0);
    double z[8];
    assert_int_equal(line_values(g_out, "resonance_zeta", z, 8), 3);
    assert_rel(z[0], 0.05, 1e-5);
    assert_rel(z[1], 0.05, 1e-5);
    assert_true(fabs(z[2]) < 1e-9);
}

/* Splits a CSV line into fields (in place); returns the count. */
static int fields(char *line, char **f, int max)
{
    int n = 0;
    for (char *p = line; n < max;) {
        f[n++] = p;
        char *c = strchr(p, ',');
        if (!c) break;
        *c = '\0';
        p = c + 1;
    }
    return n;
}

/* Two inputs by two outputs in one run: every column group is the single-pair run's CSV, value
 * for value as written. */
static void mimo_columns_equal_pairs(void **state)
{
    (void)state;
    const char *ins[2] = {"torque", "patch:1"}, *outs[2] = {"tip", "charge:2"};
    static char all[BUF], one[BUF];
    assert_int_equal(pl_test_cli("bode --model fem --elements 8 --input torque --input patch:1 --output tip --output charge:2 "
                                 "--fmin 0.5 --fmax 300 --points 40",
                                 all, sizeof all, g_err, sizeof g_err),
                     0);
    char *save_a = NULL, *la = strtok_r(all, "\n", &save_a);
    char *hf[32];
    assert_int_equal(fields(la, hf, 32), 17);
    assert_string_equal(hf[1], "tip/torque_mag_dB");
    assert_string_equal(hf[8], "tip/patch:1_im");
    assert_string_equal(hf[10], "charge:2/torque_phase_deg");
    char *rows[64];
    int nr = 0;
    while ((la = strtok_r(NULL, "\n", &save_a)) && nr < 64) rows[nr++] = la;
    assert_int_equal(nr, 40);
    char *af[64][17];
    for (int i = 0; i < nr; i++) assert_int_equal(fields(rows[i], af[i], 17), 17);
    for (int k = 0; k < 2; k++)
        for (int j = 0; j < 2; j++) {
            char cmd[256];
            snprintf(cmd, sizeof cmd, "bode --model fem --elements 8 --input %s --output %s --fmin 0.5 --fmax 300 --points 40",
                     ins[j], outs[k]);
            assert_int_equal(pl_test_cli(cmd, one, sizeof one, g_err, sizeof g_err), 0);
            char *save = NULL, *l = strtok_r(one, "\n", &save);
            assert_string_equal(l, "f_Hz,mag_dB,phase_deg,re,im");
            for (int i = 0; i < nr; i++) {
                l = strtok_r(NULL, "\n", &save);
                assert_non_null(l);
                char *of[5];
                assert_int_equal(fields(l, of, 5), 5);
                assert_string_equal(of[0], af[i][0]);
                for (int c = 0; c < 4; c++) assert_string_equal(of[1 + c], af[i][1 + 4 * (2 * k + j) + c]);
            }
        }
    /* JSON: one entry per pair with its points */
    cJSON *doc = run_json("bode --model fem --elements 8 --input torque --input patch:1 --output tip --points 5 --json");
    cJSON *pairs = cJSON_GetObjectItem(doc, "pairs");
    assert_int_equal(cJSON_GetArraySize(pairs), 2);
    assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(pairs, 1), "input")->valuestring, "patch:1");
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetArrayItem(pairs, 1), "points")), 5);
    cJSON_Delete(doc);
}

/* bode -j N: the same bytes for any thread count (damped, several pairs); a bad count refused. */
static void jobs_do_not_change_the_output(void **state)
{
    (void)state;
    static char one[BUF], many[BUF];
    const char *base = "bode --model fem --elements 12 --input torque --input patch:1 --output tip --output theta "
                       "--damping-alpha 0.1 --damping-beta 1e-4 --damping-zeta 0.01 --damping-modes 2 --fmin 0.5 --fmax 500 --points 57";
    char cmd[512];
    snprintf(cmd, sizeof cmd, "%s -j 1", base);
    assert_int_equal(pl_test_cli(cmd, one, sizeof one, g_err, sizeof g_err), 0);
    const char *jobs[2] = {"-j 3", "--jobs 64"};
    for (int t = 0; t < 2; t++) {
        snprintf(cmd, sizeof cmd, "%s %s", base, jobs[t]);
        assert_int_equal(pl_test_cli(cmd, many, sizeof many, g_err, sizeof g_err), 0);
        assert_string_equal(many, one);
    }
    snprintf(cmd, sizeof cmd, "%s -j 0", base);
    assert_int_equal(pl_test_cli(cmd, many, sizeof many, g_err, sizeof g_err), 2);
    assert_non_null(strstr(g_err, "--jobs"));
}

/* --grid refined: the log base plus f_c (1 +- 10^-k), k = 2..6, at each mode in the range; the
 * largest |G| of the undamped response is within 1e-6 of a mode. --grid linear is evenly spaced.
 * The default range ends at 200 Hz for the default FEM (1.25 times its fifth elastic frequency,
 * 91.1 Hz, rounded up to 1, 2 or 5 times a power of ten). */
static void grids_and_default_range(void **state)
{
    (void)state;
    double fm[16];
    modes_hz("fem --elements 8", 8, fm);
    assert_int_equal(pl_test_cli("bode --model fem --elements 8 --input torque --output tip --fmin 1 --fmax 100 --points 30 "
                                 "--grid refined",
                                 g_out, sizeof g_out, g_err, sizeof g_err),
                     0);
    static double f[4096], db[4096];
    int n = 0;
    char *save = NULL, *l = strtok_r(g_out, "\n", &save);
    while ((l = strtok_r(NULL, "\n", &save)) && n < 4096) {
        assert_int_equal(sscanf(l, "%lf,%lf", &f[n], &db[n]), 2);
        n++;
    }
    assert_true(f[0] == 1.0 && f[n - 1] == 100.0);
    int in_range = 0, imax = 0;
    for (int j = 1; j < 8; j++) {
        if (fm[j] < 1 || fm[j] > 100) continue;
        in_range++;
        for (int k = 2; k <= 6; k++)
            for (int s = -1; s <= 1; s += 2) {
                double x = fm[j] * (1 + s * pow(10.0, -k));
                int found = 0;
                for (int i = 0; i < n; i++) found |= fabs(f[i] / x - 1) < 1e-12;
                assert_true(found);
            }
    }
    assert_true(in_range >= 3);
    for (int i = 0; i < n; i++)
        if (db[i] > db[imax]) imax = i;
    double near = 1.0;
    for (int j = 1; j < 8; j++) near = fmin(near, fabs(f[imax] / fm[j] - 1));
    assert_true(near <= 1.0000001e-6);
    /* linear */
    assert_int_equal(pl_test_cli("bode --modes 3 --input torque --output tip --fmin 0 --fmax 10 --points 11 --grid linear",
                                 g_out, sizeof g_out, g_err, sizeof g_err),
                     0);
    assert_non_null(strstr(g_out, "\n0,nan,nan,nan,nan\n1,"));
    assert_non_null(strstr(g_out, "\n10,"));
    /* the default range */
    assert_int_equal(pl_test_cli("bode --model fem --input torque --output tip --points 3", g_out, sizeof g_out, g_err,
                                 sizeof g_err),
                     0);
    assert_non_null(strstr(g_out, "\n0.10000000000000001,"));
    assert_non_null(strstr(g_out, "\n200,"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(poles_match_modes),        cmocka_unit_test(damped_poles_closed_form),
        cmocka_unit_test(zeros_against_pde),        cmocka_unit_test(summary_matches_modes),
        cmocka_unit_test(mimo_columns_equal_pairs), cmocka_unit_test(grids_and_default_range),
        cmocka_unit_test(jobs_do_not_change_the_output),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
