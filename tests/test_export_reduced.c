/* Reduced exports: the modal state space with its static correction (pl_export_modal) against
 * the full model (pl_freqresp: the static gains of the elastic channels exact, the response
 * below the first retained resonance within a stated error), the discrete export (zero-order
 * hold) against Octave's c2d, and the file's record of the kind; bad input. */
#include "export_reduced.h"
#include "support.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

static pl_system *build(pl_model_kind kind, int size, double beta)
{
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    o.damping.beta = beta;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(&p, &o, &s, &e) != PL_OK) fail_msg("build: %s", e.message);
    return s;
}

typedef struct model {
    int nx, nu, ny;
    double *A, *B, *C, *D;
} model;

static model full_model(const pl_system *s)
{
    model m = {2 * pl_system_ndof(s), pl_system_ninputs(s), pl_system_noutputs(s), NULL, NULL, NULL, NULL};
    m.A = calloc((size_t)m.nx * (size_t)m.nx, sizeof(double));
    m.B = calloc((size_t)m.nx * (size_t)m.nu, sizeof(double));
    m.C = calloc((size_t)m.ny * (size_t)m.nx, sizeof(double));
    m.D = calloc((size_t)m.ny * (size_t)m.nu, sizeof(double));
    pl_error e = {0};
    assert_int_equal(pl_system_state_space(s, m.nx, m.A, m.B, m.C, m.D, &e), PL_OK);
    return m;
}

static model modal_model(const pl_system *s, const model *f, int order)
{
    int mm = order + 1;
    model m = {2 * mm, f->nu, f->ny, NULL, NULL, NULL, NULL};
    m.A = calloc((size_t)m.nx * (size_t)m.nx, sizeof(double));
    m.B = calloc((size_t)m.nx * (size_t)m.nu, sizeof(double));
    m.C = calloc((size_t)m.ny * (size_t)m.nx, sizeof(double));
    m.D = calloc((size_t)m.ny * (size_t)m.nu, sizeof(double));
    double *phi = calloc((size_t)pl_system_ndof(s) * (size_t)mm, sizeof(double)), *om = calloc((size_t)mm, sizeof(double));
    pl_error e = {0};
    if (pl_export_modal(s, order, f->ny, f->A, f->B, f->C, f->D, m.A, m.B, m.C, m.D, phi, om, &e) != PL_OK)
        fail_msg("modal: %s", e.message);
    free(phi);
    free(om);
    return m;
}

static void model_free(model *m)
{
    free(m->A);
    free(m->B);
    free(m->C);
    free(m->D);
}

/* C (s I - A)^-1 B + D of one channel, s = j w; skip: states left out (the rigid pair, for the
 * static gain at s = 0), -1 for none. */
static double complex response(const model *m, int in, int out, double complex s, int skip0, int skip1)
{
    int n = m->nx;
    double complex *S = calloc((size_t)n * (size_t)n, sizeof(double complex)), *x = calloc((size_t)n, sizeof(double complex));
    lapack_int *piv = calloc((size_t)n, sizeof(lapack_int));
    for (int j = 0; j < n; j++) {
        for (int i = 0; i < n; i++) S[i + n * j] = (i == j ? s : 0.0) - m->A[i + n * j];
        x[j] = m->B[j + n * in];
        if (j == skip0 || j == skip1) { /* an identity row and column, no load */
            for (int i = 0; i < n; i++) S[i + n * j] = S[j + n * i] = 0.0;
            S[j + n * j] = 1.0;
            x[j] = 0.0;
        }
    }
    assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, n, 1, S, n, piv, x, n), 0);
    double complex g = m->D[out + m->ny * in];
    for (int j = 0; j < n; j++) g += m->C[out + m->ny * j] * x[j];
    free(S);
    free(x);
    free(piv);
    return g;
}

static double complex full_freqresp(const pl_system *s, int in, int out, double f)
{
    double re, im;
    pl_error e = {0};
    if (pl_freqresp(s, in, out, &f, 1, &re, &im, NULL, &e) != PL_OK) fail_msg("freqresp: %s", e.message);
    return re + I * im;
}

/* The static gains of the elastic channels (torque, patch voltage, tip force to tip and root
 * strain; the rigid mode's states left out, the channels do not see it) of the modal model equal
 * the full model's to 1e-8, for 1 and 3 modes: the full one extrapolated from pl_freqresp at 2
 * and 4 mHz (Richardson; lower frequencies lose digits to the rigid rotation's cancellation in
 * the fine FEM's root strain); without the correction the gain is off by
 * the truncated modes' share (checked to be above 1e-4 for one mode: the test can fail). The
 * low-frequency response up to half the first elastic resonance stays within 2e-3 (3 modes: the
 * error grows as (f / f_(N+1))^2 times the static share of the modes left out). AMM 10 modes and
 * the reduced FEM of 8 elements, with D = 1e-4 K. */
static void modal_static_gain_exact(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    int sizes[2] = {10, 8};
    for (int k = 0; k < 2; k++) {
        pl_system *s = build(kinds[k], sizes[k], 1e-4);
        model f = full_model(s);
        int ins[3] = {PL_IN_TORQUE, 1, pl_system_input_tipforce(s)}, outs[2] = {PL_OUT_TIP, PL_OUT_STRAIN};
        int orders[2] = {1, 3};
        pl_mode_result mr;
        pl_error e = {0};
        assert_int_equal(pl_modes(s, 2, 0, &mr, &e), PL_OK);
        double f1 = mr.freq_hz[1];
        pl_mode_result_free(&mr);
        for (int o = 0; o < 2; o++) {
            model m = modal_model(s, &f, orders[o]);
            int mm = orders[o] + 1;
            double worst_corr = 0.0;
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 2; b++) {
                    /* Richardson from 2 and 4 mHz on the real part: Re G(f) = G0 + c f^2 + O(f^4) */
                    double gf = (4.0 * creal(full_freqresp(s, ins[a], outs[b], 2e-3)) -
                                 creal(full_freqresp(s, ins[a], outs[b], 4e-3))) / 3.0;
                    double complex gm = response(&m, ins[a], outs[b], 0.0, 0, mm);
                    if (cabs(gm - gf) > 1e-8 * fabs(gf))
                        fail_msg("model %d order %d in %d out %d: static gain %.15g vs full %.15g", k, orders[o], ins[a],
                                 outs[b], creal(gm), gf);
                    double corr = fabs(m.D[outs[b] + m.ny * ins[a]] - f.D[outs[b] + f.ny * ins[a]]);
                    worst_corr = fmax(worst_corr, corr / fabs(gf));
                    for (int p = 1; p <= 10; p++) {
                        double fr = 0.05 * f1 * p;
                        double complex g1 = full_freqresp(s, ins[a], outs[b], fr);
                        double complex g2 = response(&m, ins[a], outs[b], 2.0 * PI * fr * I, -1, -1);
                        if (o == 1 && cabs(g2 - g1) > 2e-3 * cabs(g1))
                            fail_msg("model %d in %d out %d at %g Hz: modal %.9g%+.9gj vs full %.9g%+.9gj", k, ins[a], outs[b],
                                     fr, creal(g2), cimag(g2), creal(g1), cimag(g1));
                    }
                }
            if (o == 0) assert_true(worst_corr > 1e-4);
            model_free(&m);
        }
        model_free(&f);
        pl_system_free(s);
    }
}

/* The modal model's poles are those of the retained modes (the eigenvalues of Am against
 * pl_poles to 1e-9 of |s|). */
static void modal_poles(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM, 8, 1e-4);
    model f = full_model(s);
    model m = modal_model(s, &f, 3);
    pl_pole_result r;
    pl_error e = {0};
    assert_int_equal(pl_poles(s, 4, PL_POLES_AUTO, &r, &e), PL_OK);
    double wr[8], wi[8], *A = malloc(sizeof(double) * 64);
    memcpy(A, m.A, sizeof(double) * 64);
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', 8, A, 8, wr, wi, NULL, 1, NULL, 1), 0);
    for (int j = 0; j < r.count; j++) {
        double best = INFINITY;
        for (int i = 0; i < 8; i++) best = fmin(best, hypot(wr[i] - r.re[j], wi[i] - r.im[j]));
        if (best > 1e-9 * fmax(1.0, hypot(r.re[j], r.im[j]))) fail_msg("pole %d: %.3g from Am's eigenvalues", j, best);
    }
    free(A);
    pl_pole_result_free(&r);
    model_free(&m);
    model_free(&f);
    pl_system_free(s);
}

/* Octave (control package): c2d(ss(A, B, C, D), T, 'zoh') of the continuous modal export equals
 * the discrete modal export (A, B to 1e-12 of their size; C, D unchanged), and the files record
 * kind, sample_time, modal_order. Skipped when octave-cli with the control package is missing. */
static void discrete_against_octave(void **state)
{
    (void)state;
    if (system("octave-cli --norc --no-history --quiet --eval 'pkg load control' >/dev/null 2>&1") != 0) {
        print_message("SKIPPED: octave-cli with the control package not found\n");
        skip();
    }
    char dir[512], cmd[3072];
    pl_test_tmpdir(dir, sizeof dir);
    char out[512], err[1024];
    for (int k = 0; k < 2; k++) {
        snprintf(cmd, sizeof cmd,
                 "export --model fem --elements 6 --damping-beta 1e-4 --modal 4%s --format mat -o %s/%s.mat",
                 k ? " --sample-time 0.002" : "", dir, k ? "d" : "c");
        if (pl_test_cli(cmd, out, sizeof out, err, sizeof err) != 0) fail_msg("export: %s", err);
    }
    snprintf(cmd, sizeof cmd,
             "octave-cli --norc --no-history --quiet --eval \"pkg load control; c = load('%s/c.mat'); "
             "d = load('%s/d.mat'); sd = c2d(ss(c.A, c.B, c.C, c.D), d.sample_time, 'zoh'); "
             "ea = norm(sd.a - d.A, 1) / norm(sd.a, 1); eb = norm(sd.b - d.B, 1) / norm(sd.b, 1); "
             "ok = ea < 1e-12 && eb < 1e-12 && isequal(sd.c, d.C) && isequal(sd.d, d.D) && "
             "strcmp(d.kind, 'discrete') && strcmp(c.kind, 'continuous') && d.modal_order == 4 && "
             "c.sample_time == 0 && abs(d.sample_time - 0.002) < 1e-18 && rows(d.A) == 10; "
             "printf('%%g %%g\\n', ea, eb); exit(~ok);\"",
             dir, dir);
    if (system(cmd) != 0) fail_msg("octave: the discrete export differs from c2d (command: %s)", cmd);
    pl_test_rmdir(dir);
}

static void bad_input(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 4, 0.0);
    pl_export_options o;
    pl_export_options_default(&o);
    o.format = PL_EXPORT_JSON;
    pl_error e = {0};
    o.modal_order = 5;
    assert_int_equal(pl_export(s, &o, "/nonexistent/x.json", &e), PL_E_INVALID);
    assert_string_equal(e.message, "export modal order = 5: out of range (allowed: 0 full, 1 to 4 elastic modes)");
    o.modal_order = 0;
    o.sample_time = -1.0;
    assert_int_equal(pl_export(s, &o, "/nonexistent/x.json", &e), PL_E_INVALID);
    assert_string_equal(e.message, "export sample time = -1 s: out of range (allowed: 0 continuous, > 0 s)");
    o.sample_time = 0.01;
    o.second_order_only = 1;
    assert_int_equal(pl_export(s, &o, "/nonexistent/x.json", &e), PL_E_INVALID);
    assert_string_equal(e.message, "export: a discrete state space needs the first-order form (not with second_order_only)");
    pl_system_free(s);
    char out[256], err[512];
    assert_int_equal(pl_test_cli("export --modal 0 --format json -o -", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--modal = 0: out of range"));
    assert_int_equal(pl_test_cli("export --sample-time x --format json -o -", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--sample-time = x: not a number"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(modal_static_gain_exact),
        cmocka_unit_test(modal_poles),
        cmocka_unit_test(discrete_against_octave),
        cmocka_unit_test(bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
