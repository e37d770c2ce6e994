/* Natural frequencies of the linearized system at rest (issue: foundation, item 5; FEM issue,
 * item 5) and the eigenvalues of K, checked against the exact hub-beam characteristic equation
 * eta (bL)^3 (1 + cos bL cosh bL) + (sin bL cosh bL - cos bL sinh bL) = 0, eta = I_h/(rho_L L^3)
 * (m3 = 0), solved here by bisection, and the `piezolink modes` command. */
#include "support.h"
#include "internal.h"
#include "modes_dense.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The characteristic equation divided by cosh bL. */
static double hub_eq(double b, double eta)
{
    return eta * b * b * b * (1.0 / cosh(b) + cos(b)) + (sin(b) - cos(b) * tanh(b));
}

/* First n nonzero roots bL, then omega = (bL/L)^2 sqrt(EI* / rho_L) (rad/s). */
static void exact_omegas(const pl_params *p, int n, double *omega)
{
    pl_derived d;
    pl_params_derive(p, &d);
    double eta = p->hub_inertia / (d.rho_L * pow(p->length, 3));
    int k = 0;
    double step = 1e-3, a = 1e-3, fa = hub_eq(a, eta);
    while (k < n) {
        double b = a + step, fb = hub_eq(b, eta);
        if ((fa < 0.0) != (fb < 0.0)) {
            double lo = a, hi = b;
            for (int it = 0; it < 200; it++) {
                double m = 0.5 * (lo + hi);
                if ((hub_eq(m, eta) < 0.0) == (hub_eq(lo, eta) < 0.0)) lo = m;
                else hi = m;
            }
            double bl = 0.5 * (lo + hi);
            omega[k++] = pow(bl / p->length, 2) * sqrt(d.EI_eff / d.rho_L);
        }
        a = b;
        fa = fb;
    }
}

static void modes_of(const pl_params *p, pl_model_kind kind, int size, int count, double *omega)
{
    pl_system *s = pl_test_build(p, kind, size);
    pl_mode_result r;
    pl_error e = {0};
    assert_int_equal(pl_modes(s, count, 0, &r, &e), PL_OK);
    assert_int_equal(r.count, count);
    for (int j = 0; j < count; j++) {
        omega[j] = r.omega_rad_s[j];
        assert_rel(r.freq_hz[j], r.omega_rad_s[j] / (2.0 * PL_PI), 1e-15);
    }
    pl_mode_result_free(&r);
    pl_system_free(s);
}

/* Table 1: 3.386, 16.73, 46.52 Hz (docs/models.md), and the exact values to 1e-12 with 30 modes. */
static void amm_table1(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    double ex[6], w[7];
    exact_omegas(&p, 6, ex);
    modes_of(&p, PL_MODEL_AMM, 30, 7, w);
    assert_true(fabs(w[0]) < 1e-6); /* the rigid rotation */
    const double printed[3] = {3.386, 16.73, 46.52}, digits[3] = {5e-4, 5e-3, 5e-3};
    for (int j = 0; j < 3; j++) assert_true(fabs(w[j + 1] / (2.0 * PL_PI) - printed[j]) < digits[j]);
    for (int j = 0; j < 6; j++) assert_rel(w[j + 1], ex[j], 1e-12);
    modes_of(&p, PL_MODEL_AMM, 100, 7, w);
    for (int j = 0; j < 6; j++) assert_rel(w[j + 1], ex[j], 1e-13);
    /* with a heavier hub and a payload-free beam the same equation holds */
    p.hub_inertia = 0.5;
    exact_omegas(&p, 3, ex);
    modes_of(&p, PL_MODEL_AMM, 40, 4, w);
    for (int j = 0; j < 3; j++) assert_rel(w[j + 1], ex[j], 1e-12);
}

/* Rayleigh-Ritz: the frequencies fall monotonically as modes are added, towards the limit. */
static void amm_monotone(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    double ex[5], prev[6] = {0}, w[6];
    exact_omegas(&p, 5, ex);
    double prev_err = INFINITY;
    for (int n = 1; n <= 40; n++) {
        int cnt = n + 1 < 6 ? n + 1 : 6;
        modes_of(&p, PL_MODEL_AMM, n, cnt, w);
        for (int j = 1; j < cnt; j++) {
            assert_true(w[j] >= ex[j - 1] * (1.0 - 1e-14)); /* an upper bound */
            if (n > j) assert_true(w[j] <= prev[j] * (1.0 + 1e-14));
        }
        double err = (w[1] - ex[0]) / ex[0];
        if (n <= 25) assert_true(err < prev_err); /* strictly down to round-off */
        prev_err = err;
        memcpy(prev, w, sizeof w);
    }
    assert_true(prev_err < 1e-13);
}

/* A very heavy hub clamps the root: the clamped-free frequencies (v_i/L)^2 sqrt(EI* / rho_L). */
static void amm_clamped_limit(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.hub_inertia = 1e9;
    pl_derived d;
    pl_params_derive(&p, &d);
    double w[6];
    modes_of(&p, PL_MODEL_AMM, 20, 6, w);
    const double v[5] = {1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839};
    for (int j = 0; j < 5; j++)
        assert_rel(w[j + 1], pow(v[j] / p.length, 2) * sqrt(d.EI_eff / d.rho_L), 2e-8);
    /* and a light hub tends to the pinned-free roots tan bL = tanh bL */
    p.hub_inertia = 1e-9;
    pl_params_derive(&p, &d);
    double ex[3];
    exact_omegas(&p, 3, ex);
    modes_of(&p, PL_MODEL_AMM, 100, 4, w);
    const double pf[3] = {3.92660231, 7.06858275, 10.21017612};
    for (int j = 0; j < 3; j++) {
        assert_rel(w[j + 1], ex[j], 1e-9);
        assert_rel(w[j + 1], pow(pf[j] / p.length, 2) * sqrt(d.EI_eff / d.rho_L), 1e-5);
    }
}

/* Shapes: M0-orthonormal, K-orthogonal with K x = omega^2 M0 x; the rigid shape is e_theta. */
static void amm_shapes(void **state)
{
    (void)state;
    const double tips[2] = {0.0, 0.05};
    for (int c = 0; c < 2; c++) {
        pl_params p;
        pl_params_default(&p);
        p.tip_mass = tips[c];
        pl_derived d;
        pl_params_derive(&p, &d);
        const int nm = 12, n = nm + 1;
        pl_system *s = pl_test_build(&p, PL_MODEL_AMM, nm);
        pl_mode_result r;
        pl_error e = {0};
        assert_int_equal(pl_modes(s, n, 1, &r, &e), PL_OK);
        double M[13 * 13], K[13 * 13];
        assert_int_equal(pl_system_dense(s, 100, M, NULL, K, NULL, NULL, &e), PL_OK);
        assert_true(r.omega_rad_s[0] == 0.0);
        assert_rel(r.shapes[0], 1.0 / sqrt(d.J_total), 1e-12);
        for (int i = 1; i < n; i++) assert_true(r.shapes[i] == 0.0);
        double kmax = r.omega_rad_s[n - 1] * r.omega_rad_s[n - 1];
        for (int a = 0; a < n; a++)
            for (int b = 0; b < n; b++) {
                double xm = 0.0, xk = 0.0;
                for (int i = 0; i < n; i++)
                    for (int j = 0; j < n; j++) {
                        xm += r.shapes[(size_t)a * n + i] * M[(size_t)j * n + i] * r.shapes[(size_t)b * n + j];
                        xk += r.shapes[(size_t)a * n + i] * K[(size_t)j * n + i] * r.shapes[(size_t)b * n + j];
                    }
                assert_true(fabs(xm - (a == b ? 1.0 : 0.0)) < 1e-10);
                double ref = a == b ? r.omega_rad_s[a] * r.omega_rad_s[a] : 0.0;
                assert_true(fabs(xk - ref) < 1e-10 * kmax);
            }
        for (int j = 1; j < n; j++) {
            assert_true(r.omega_rad_s[j] > r.omega_rad_s[j - 1]);
            assert_int_equal(r.is_electrical[j], 0);
        }
        pl_mode_result_free(&r);
        pl_system_free(s);
    }
}

/* All 201 modes of the reduced FEM N = 100 (the dense start, refined and M-orthonormalized at
 * the end): a complete basis with Phi^T M Phi = I and Phi^T K Phi = diag(omega^2) of the dense
 * linearized matrices, i.e. the eigenpairs of that pencil, in ascending order. */
static void fem_all_modes(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = pl_test_build(&p, PL_MODEL_FEM, 100);
    int n = pl_system_ndof(s);
    assert_int_equal(n, 201);
    pl_mode_result r;
    pl_error e = {0};
    assert_int_equal(pl_modes(s, n, 1, &r, &e), PL_OK);
    size_t nn = (size_t)n * (size_t)n;
    double *M = calloc(4 * nn, sizeof(double)), *K = M + nn, *XM = K + nn, *XK = XM + nn;
    assert_non_null(M);
    assert_int_equal(pl_system_dense(s, n, M, NULL, K, NULL, NULL, &e), PL_OK);
    for (int i = 0; i < n; i++) K[i] = K[(size_t)n * i] = 0.0; /* the rigid rotation's rounding */
    for (int b = 0; b < n; b++) /* XM = M Phi, XK = K Phi */
        for (int j = 0; j < n; j++) {
            double x = r.shapes[(size_t)b * n + j];
            for (int i = 0; i < n; i++) {
                XM[(size_t)b * n + i] += M[(size_t)j * n + i] * x;
                XK[(size_t)b * n + i] += K[(size_t)j * n + i] * x;
            }
        }
    double kmax = r.omega_rad_s[n - 1] * r.omega_rad_s[n - 1], worst_m = 0.0, worst_k = 0.0;
    for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++) {
            double xm = 0.0, xk = 0.0;
            for (int i = 0; i < n; i++) {
                xm += r.shapes[(size_t)a * n + i] * XM[(size_t)b * n + i];
                xk += r.shapes[(size_t)a * n + i] * XK[(size_t)b * n + i];
            }
            double ref = a == b ? r.omega_rad_s[a] * r.omega_rad_s[a] : 0.0;
            worst_m = fmax(worst_m, fabs(xm - (a == b ? 1.0 : 0.0)));
            worst_k = fmax(worst_k, fabs(xk - ref) / kmax);
        }
    assert_true(worst_m < 1e-12);
    assert_true(worst_k < 1e-12);
    assert_true(r.omega_rad_s[0] == 0.0);
    for (int j = 1; j < n; j++) assert_true(r.omega_rad_s[j] > r.omega_rad_s[j - 1]);
    free(M);
    pl_mode_result_free(&r);
    pl_system_free(s);
}

/* Stability case 2: K scales with EI* < 0, M0 does not (to 1e-22): the elastic modes become
 * divergent with rate sqrt(|EI*_2| / EI*_1) omega_1, reported as negative omega. */
static void amm_unstable(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    double ws[6], wu[6];
    modes_of(&p, PL_MODEL_AMM, 8, 6, ws);
    pl_derived d1, d2;
    pl_params_derive(&p, &d1);
    p.h12 = 1e11;
    pl_params_derive(&p, &d2);
    modes_of(&p, PL_MODEL_AMM, 8, 6, wu);
    assert_true(wu[0] == 0.0);
    for (int j = 1; j < 6; j++) {
        assert_true(wu[j] < 0.0);
        assert_rel(wu[j], -sqrt(-d2.EI_eff / d1.EI_eff) * ws[j], 1e-10);
    }
}

static void stiffness_eigs(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    pl_system *s = pl_test_build(&p, PL_MODEL_AMM, 6);
    double *vals = NULL, v[6];
    int n = 0;
    pl_error e = {0};
    assert_int_equal(pl_stiffness_eigenvalues(s, &vals, &n, &e), PL_OK);
    assert_int_equal(n, 7);
    assert_int_equal(pl_amm_roots(0.0, 6, v, &e), PL_OK);
    assert_true(fabs(vals[0]) < 1e-12);
    for (int i = 0; i < 6; i++) assert_rel(vals[i + 1], d.EI_eff * pow(v[i] / p.length, 4), 1e-13);
    pl_free(vals);
    /* count out of range */
    pl_mode_result r;
    assert_int_equal(pl_modes(s, 0, 0, &r, &e), PL_E_INVALID);
    assert_int_equal(pl_modes(s, 8, 0, &r, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "count = 8"));
    pl_system_free(s);
    /* refused above 2000 coordinates (reduced FEM, 1000 elements: 2001) */
    s = pl_test_build(&p, PL_MODEL_FEM, 1000);
    assert_int_equal(pl_stiffness_eigenvalues(s, &vals, &n, &e), PL_E_INVALID);
    assert_null(vals);
    assert_non_null(strstr(e.message, "2000"));
    pl_system_free(s);
}

/* FEM (reduced and full): cubic-Hermite convergence towards the exact values, through both
 * the dense path (<= 400 coordinates) and the shift-invert path (above), refined to 1e-9 at
 * N = 256. */
static void fem_convergence(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    double ex[5], w64[6], w128[6], w256[6];
    exact_omegas(&p, 5, ex);
    modes_of(&p, PL_MODEL_FEM, 64, 6, w64);
    modes_of(&p, PL_MODEL_FEM, 128, 6, w128);  /* 257 coordinates: dense + refinement */
    modes_of(&p, PL_MODEL_FEM, 256, 6, w256);  /* 513: shift-invert subspace + refinement */
    for (int j = 0; j < 5; j++) {
        double e64 = w64[j + 1] / ex[j] - 1.0, e128 = w128[j + 1] / ex[j] - 1.0;
        double e256 = w256[j + 1] / ex[j] - 1.0;
        assert_true(e64 > 0.0 && e128 > 0.0);
        assert_true(fabs(e256) < 1e-8);
        if (j < 3) assert_true(fabs(e256) < 1e-9);
        double rate = e64 / e128; /* about 16 for cubic Hermite elements */
        assert_true(rate > 14.0 && rate < 18.0);
        if (j >= 1) assert_true(e128 / e256 > 14.0 && e128 / e256 < 18.0);
    }
    /* the full model: the same mechanical modes (electrical dynamics negligible) */
    double wf[6];
    modes_of(&p, PL_MODEL_FEM_FULL, 256, 6, wf);
    for (int j = 1; j < 6; j++) assert_rel(wf[j], w256[j], 1e-9);
}

/* Full FEM: every mode up to ndof; the electrical ones (N + 1 of them) are marked and sit far
 * above the mechanical ones. */
static void fem_full_electrical(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    const int N = 4;
    pl_system *s = pl_test_build(&p, PL_MODEL_FEM_FULL, N);
    int n = pl_system_ndof(s);
    assert_int_equal(n, 3 * N + 2);
    pl_mode_result r;
    pl_error e = {0};
    assert_int_equal(pl_modes(s, n, 1, &r, &e), PL_OK);
    double wr[2 * 4 + 1];
    modes_of(&p, PL_MODEL_FEM, N, 2 * N + 1, wr);
    int nel = 0;
    for (int j = 0; j < n; j++) {
        nel += r.is_electrical[j];
        if (j <= 2 * N) {
            assert_int_equal(r.is_electrical[j], 0);
            if (j > 0) assert_rel(r.omega_rad_s[j], wr[j], 1e-7);
        } else {
            assert_int_equal(r.is_electrical[j], 1);
            assert_true(r.freq_hz[j] > 1e8);
        }
    }
    assert_int_equal(nel, N + 1);
    /* each shape is an eigenvector: K x = omega^2 M0 x, relative residual */
    double *x = r.shapes, *kx = malloc(sizeof(double) * n * 2), *mx = kx + n;
    for (int j = 1; j < n; j++) {
        assert_int_equal(pl_system_stiffness_apply(s, &x[(size_t)j * n], kx, &e), PL_OK);
        assert_int_equal(pl_system_mass_apply(s, &x[(size_t)j * n], mx, &e), PL_OK);
        double l = r.omega_rad_s[j] * r.omega_rad_s[j], res = 0.0, ref = 0.0;
        for (int i = 0; i < n; i++) {
            res = fmax(res, fabs(kx[i] - l * mx[i]));
            ref = fmax(ref, fabs(kx[i]));
        }
        assert_true(res <= 1e-7 * ref);
    }
    free(kx);
    pl_mode_result_free(&r);
    pl_system_free(s);
}

/* ---- the CLI ---------------------------------------------------------------------------- */

static void cli_modes(void **state)
{
    (void)state;
    static char out[65536], err[4096];
    pl_params p;
    pl_params_default(&p);
    double ex[4];
    exact_omegas(&p, 4, ex);
    assert_int_equal(pl_test_cli("modes --model amm --modes 30 --count 5", out, sizeof out, err, sizeof err), 0);
    /* rows: mode freq_Hz omega_rad_s kind */
    int rows = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        if (line[0] == '#' || !strncmp(line, "mode", 4)) continue;
        int idx;
        double f, w;
        char kind[32];
        assert_int_equal(sscanf(line, "%d %lf %lf %31s", &idx, &f, &w, kind), 4);
        assert_int_equal(idx, rows + 1);
        if (rows == 0) {
            assert_true(f == 0.0 && w == 0.0);
            assert_string_equal(kind, "rigid");
        } else {
            assert_rel(w, ex[rows - 1], 1e-11);
            assert_rel(f, ex[rows - 1] / (2.0 * PL_PI), 1e-11);
            assert_string_equal(kind, "elastic");
        }
        rows++;
    }
    assert_int_equal(rows, 5);

    assert_int_equal(pl_test_cli("modes --modes 30 --count 3 --json", out, sizeof out, err, sizeof err), 0);
    cJSON *doc = cJSON_Parse(out);
    assert_non_null(doc);
    assert_string_equal(cJSON_GetObjectItem(doc, "model")->valuestring, "amm");
    assert_int_equal(cJSON_GetObjectItem(doc, "ndof")->valueint, 31);
    cJSON *arr = cJSON_GetObjectItem(doc, "frequencies");
    assert_int_equal(cJSON_GetArraySize(arr), 3);
    assert_rel(cJSON_GetObjectItem(cJSON_GetArrayItem(arr, 1), "omega_rad_s")->valuedouble, ex[0], 1e-12);
    assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(arr, 0), "kind")->valuestring, "rigid");
    cJSON_Delete(doc);

    /* defaults: amm 10 modes, count 5; --count capped to the coordinates */
    assert_int_equal(pl_test_cli("modes --json", out, sizeof out, err, sizeof err), 0);
    doc = cJSON_Parse(out);
    assert_int_equal(cJSON_GetObjectItem(doc, "modes")->valueint, 10);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(doc, "frequencies")), 5);
    cJSON_Delete(doc);
    assert_int_equal(pl_test_cli("modes --modes 2 --count 9 --json", out, sizeof out, err, sizeof err), 0);
    doc = cJSON_Parse(out);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(doc, "frequencies")), 3);
    cJSON_Delete(doc);
    assert_non_null(strstr(err, "--count = 9"));

    /* fem: 16 elements by default */
    assert_int_equal(pl_test_cli("modes --model fem --json --count 2", out, sizeof out, err, sizeof err), 0);
    doc = cJSON_Parse(out);
    assert_int_equal(cJSON_GetObjectItem(doc, "elements")->valueint, 16);
    assert_rel(cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "frequencies"), 1),
                                   "omega_rad_s")->valuedouble, ex[0], 1e-6);
    cJSON_Delete(doc);

    /* parameter overrides reach the model: a heavy hub gives the clamped-free frequency */
    assert_int_equal(pl_test_cli("modes --set hub.inertia=1e9 --count 2 --json", out, sizeof out, err, sizeof err), 0);
    doc = cJSON_Parse(out);
    pl_derived d;
    pl_params_derive(&p, &d);
    assert_rel(cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "frequencies"), 1),
                                   "omega_rad_s")->valuedouble,
               1.87510407 * 1.87510407 * sqrt(d.EI_eff / d.rho_L), 1e-8);
    cJSON_Delete(doc);

    /* unstable parameters: a warning and divergent modes, exit 0 */
    assert_int_equal(pl_test_cli("modes --set piezo.h12=1e11 --count 2", out, sizeof out, err, sizeof err), 0);
    assert_non_null(strstr(out, "divergent"));
    assert_non_null(strstr(err, "diverges"));

    /* bad usage: exit 2 with the key and the allowed values */
    assert_int_equal(pl_test_cli("modes --count 0", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--count = 0"));
    assert_int_equal(pl_test_cli("modes --count x", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --modes 0", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--modes = 0"));
    assert_int_equal(pl_test_cli("modes --modes 101", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --model nope", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "allowed: amm, fem, fem-full, pde"));
    assert_int_equal(pl_test_cli("modes --model amm --elements 4", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --model fem --modes 4", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --model pde --modes 4", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes extra", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --bogus", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --set beam.length=-1", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes -c /nonexistent/robot.ini", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("modes --help", out, sizeof out, err, sizeof err), 0);
    assert_non_null(strstr(out, "usage: piezolink modes"));
}

/* The exact simulation's modes (one dense solve in q and a perturbation correction of the low
 * modes on the band) against pl_modes (inverse iteration on the band factor): the reduced FEM at
 * 60 elements, whose dense eigenvalues alone are off by about eps N^4 at the first mode. Every
 * frequency to 1e-11, the shapes to 1e-8 (up to sign), M-orthonormal to 1e-12, the rigid mode
 * exactly at 0, and the hub-beam closed form for the first elastic modes. */
static void dense_all_modes(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = pl_test_build(&p, PL_MODEL_FEM, 60);
    int n = pl_system_ndof(s);
    size_t nn = (size_t)n * (size_t)n;
    double *M = calloc(3 * nn + (size_t)n, sizeof *M), *K = M + nn, *Phi = K + nn, *lam = Phi + nn;
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, n, M, NULL, K, NULL, NULL, &e), PL_OK);
    for (int i = 0; i < n; i++) K[i] = K[(size_t)n * i] = 0.0;
    assert_int_equal(pl_modes_dense_all(s, M, K, Phi, lam, &e), PL_OK);
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, n, 1, &mr, &e), PL_OK);
    assert_true(lam[0] == 0.0);
    double ex[4];
    exact_omegas(&p, 4, ex);
    for (int j = 1; j <= 4; j++) assert_rel(sqrt(lam[j]), ex[j - 1], 1e-5);
    for (int j = 0; j < n; j++) { /* lam ascends; pl_modes orders by |w|, the same here */
        double wj = sqrt(lam[j]);
        if (j > 0) assert_rel(wj, mr.omega_rad_s[j], 1e-11);
        const double *a = Phi + (size_t)n * (size_t)j, *b = mr.shapes + (size_t)n * (size_t)j;
        double dot = 0.0, amax = 0.0;
        for (int i = 0; i < n; i++) dot += a[i] * b[i], amax = fmax(amax, fabs(b[i]));
        double sg = dot < 0.0 ? -1.0 : 1.0;
        for (int i = 0; i < n; i++) assert_true(fabs(a[i] - sg * b[i]) <= 1e-8 * amax);
    }
    for (int j = 0; j < n; j += 7) /* Phi^T M Phi = I, sampled columns */
        for (int k = 0; k < n; k++) {
            const double *a = Phi + (size_t)n * (size_t)j, *b = Phi + (size_t)n * (size_t)k;
            double g = 0.0;
            for (int c = 0; c < n; c++) {
                double mb = 0.0;
                for (int r = 0; r < n; r++) mb += M[r + (size_t)n * (size_t)c] * b[r];
                g += a[c] * mb;
            }
            assert_true(fabs(g - (j == k ? 1.0 : 0.0)) <= 1e-12);
        }
    pl_mode_result_free(&mr);
    free(M);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(amm_table1),      cmocka_unit_test(amm_monotone),
        cmocka_unit_test(amm_clamped_limit), cmocka_unit_test(amm_shapes), cmocka_unit_test(fem_all_modes),
        cmocka_unit_test(amm_unstable),    cmocka_unit_test(stiffness_eigs),
        cmocka_unit_test(fem_convergence), cmocka_unit_test(fem_full_electrical),
        cmocka_unit_test(cli_modes),       cmocka_unit_test(dense_all_modes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
