/* Damping with one meaning in every solver: Rayleigh alpha M + beta K, a per-mode list of ratios
 * and the piezo layers' loss factor. The poles of pl_poles (the modal formula) against the
 * eigenvalues of the dense state space (LAPACKE_dgeev) and closed forms; the loss factor's
 * strain-energy shares against the derivative of omega^2 in c11^S (finite differences of
 * pl_modes); the free decay of a mode simulated against the damped poles; the damped Bode peak
 * against the poles; the reduced FEM's voltage path against the state space; bad input. */
#include "support.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

static pl_system *build(pl_model_kind kind, int size, const pl_params *p, const pl_damping *d)
{
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    if (d) o.damping = *d;
    pl_params q;
    pl_params_default(&q);
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(p ? p : &q, &o, &s, &e) != PL_OK) fail_msg("build: %s", e.message);
    return s;
}

static pl_damping none(void)
{
    pl_damping d;
    memset(&d, 0, sizeof d);
    return d;
}

/* The four kinds and all of them together. */
static pl_damping kind_of(int k)
{
    pl_damping d = none();
    if (k == 0 || k == 4) d.alpha = 3.0;  /* 1/s */
    if (k == 1 || k == 4) d.beta = 2e-4;  /* s */
    if (k == 2 || k == 4) {
        d.n_zeta_list = 3;
        d.zeta_list[0] = 0.01;
        d.zeta_list[1] = 0.02;
        d.zeta_list[2] = 0.005;
    }
    if (k == 3 || k == 4) {
        d.loss_factor = 0.3;
        if (k == 3) d.n_modes = 3;
    }
    return d;
}

static pl_pole_result poles_ok(const pl_system *s, int count)
{
    pl_pole_result r;
    pl_error e = {0};
    if (pl_poles(s, count, PL_POLES_AUTO, &r, &e) != PL_OK) fail_msg("poles: %s", e.message);
    return r;
}

/* kappa_i = (c11 / omega_i^2) d omega_i^2 / d c11^S by central differences (undamped builds). */
static void fd_kappa(pl_model_kind kind, int size, int count, double *kappa)
{
    pl_params p;
    pl_params_default(&p);
    double c = p.c11_piezo, h = 1e-4, w2[2][8];
    for (int k = 0; k < 2; k++) {
        p.c11_piezo = c * (k ? 1.0 - h : 1.0 + h);
        pl_system *s = build(kind, size, &p, NULL);
        pl_mode_result mr;
        pl_error e = {0};
        assert_int_equal(pl_modes(s, count, 0, &mr, &e), PL_OK);
        for (int i = 0; i < count; i++) w2[k][i] = mr.omega_rad_s[i] * mr.omega_rad_s[i];
        pl_mode_result_free(&mr);
        pl_system_free(s);
    }
    for (int i = 1; i < count; i++) kappa[i] = (w2[0][i] - w2[1][i]) / (2.0 * h) / (0.5 * (w2[0][i] + w2[1][i]));
}

/* Every kind: each pole of the modal formula is an eigenvalue of the state space's A (1e-8 of
 * |s|), and the closed forms: alpha: rigid pair 0, -alpha, elastic re = -alpha/2; beta:
 * re = -beta omega^2/2; list: re = -zeta_i omega_i (the fourth mode undamped); loss factor:
 * re = -(eta/2) kappa_i omega_i with kappa from the finite differences. */
static void poles_equal_state_space_and_closed_forms(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    int sizes[2] = {6, 8};
    for (int m = 0; m < 2; m++) {
        double kappa[5] = {0};
        fd_kappa(kinds[m], sizes[m], 5, kappa);
        pl_system *s0 = build(kinds[m], sizes[m], NULL, NULL);
        pl_mode_result mr;
        pl_error e = {0};
        assert_int_equal(pl_modes(s0, 5, 0, &mr, &e), PL_OK);
        for (int k = 0; k < 5; k++) {
            pl_damping d = kind_of(k);
            pl_system *s = build(kinds[m], sizes[m], NULL, &d);
            pl_pole_result r = poles_ok(s, 5);
            assert_int_equal(r.method, PL_POLES_AUTO);
            int n = pl_system_ndof(s), nx = 2 * n;
            double *A = malloc(sizeof(double) * (size_t)nx * (size_t)nx), *wr = malloc(sizeof(double) * (size_t)nx),
                   *wi = malloc(sizeof(double) * (size_t)nx);
            assert_int_equal(pl_system_state_space(s, nx, A, NULL, NULL, NULL, &e), PL_OK);
            assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', nx, A, nx, wr, wi, NULL, 1, NULL, 1), 0);
            for (int j = 0; j < r.count; j++) {
                double best = INFINITY, mag = fmax(hypot(r.re[j], r.im[j]), 1.0);
                for (int i = 0; i < nx; i++) best = fmin(best, hypot(wr[i] - r.re[j], wi[i] - r.im[j]));
                if (best > 1e-8 * mag)
                    fail_msg("model %d kind %d pole %d %.12g%+.12gj: nearest eigenvalue of A at %.3g", m, k, j, r.re[j],
                             r.im[j], best);
            }
            for (int i = 0; i < 5; i++) {
                double om = mr.omega_rad_s[i], re = r.re[2 * i], expect = 0.0;
                if (i == 0) { /* rigid pair: 0 and -alpha */
                    assert_true(r.re[0] == 0.0 && r.im[0] == 0.0 && r.im[1] == 0.0);
                    assert_rel_floor(r.re[1], -d.alpha, 1e-12, 1e-300);
                    continue;
                }
                if (k == 0) expect = -0.5 * d.alpha;
                if (k == 1) expect = -0.5 * d.beta * om * om;
                if (k == 2) expect = i <= 3 ? -d.zeta_list[i - 1] * om : 0.0;
                if (k == 3) expect = i <= 3 ? -0.5 * d.loss_factor * kappa[i] * om : 0.0;
                if (k == 4)
                    expect = -0.5 * (d.alpha + d.beta * om * om) -
                             (i <= 3 ? (d.zeta_list[i - 1] + 0.5 * d.loss_factor * kappa[i]) * om : 0.0);
                if (fabs(re - expect) > 1e-6 * fabs(expect) + 1e-12 * om)
                    fail_msg("model %d kind %d mode %d: re %.12g, expected %.12g", m, k, i, re, expect);
                if (k == 3 && i <= 3) assert_true(kappa[i] > 0.01 && kappa[i] < 1.0);
            }
            free(A);
            free(wr);
            free(wi);
            pl_pole_result_free(&r);
            pl_system_free(s);
        }
        pl_mode_result_free(&mr);
        pl_system_free(s0);
    }
}

typedef struct decay {
    int n, k;
    double t[64], q[64][64];
} decay;

static int keep(const pl_sim_row *row, void *user)
{
    decay *d = user;
    if (d->k < 64) {
        d->t[d->k] = row->t;
        for (int i = 0; i < d->n && i < 64; i++) d->q[d->k][i] = row->q[i];
        d->k++;
    }
    return 0;
}

/* The free decay of elastic mode 1 (q0 = a phi_1, at rest): q(t) = a phi_1 e^(re t) (cos(im t) -
 * re/im sin(im t)) with re +- j im the damped poles of the mode, for every kind (AMM 4 modes,
 * and the reduced FEM of 6 elements whose D = beta K_red acts through the condensation), to
 * 1e-6 of the amplitude. */
static void simulated_decay_equals_poles(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    int sizes[2] = {4, 6};
    for (int m = 0; m < 2; m++)
        for (int k = 0; k < 5; k++) {
            pl_damping d = kind_of(k);
            pl_system *s = build(kinds[m], sizes[m], NULL, &d);
            int n = pl_system_ndof(s);
            pl_mode_result mr;
            pl_error e = {0};
            assert_int_equal(pl_modes(s, 2, 1, &mr, &e), PL_OK);
            pl_pole_result r = poles_ok(s, 2);
            double re = r.re[2], im = r.im[2], a = 1e-3, q0[64], peak = 0.0;
            for (int i = 0; i < n; i++) {
                q0[i] = a * mr.shapes[(size_t)n + (size_t)i];
                peak = fmax(peak, fabs(q0[i]));
            }
            pl_sim_options o;
            pl_sim_options_default(&o);
            o.t_end = 0.6;
            o.dt_out = 0.02;
            o.rtol = 1e-10;
            o.linear = 1;
            o.q0 = q0;
            static decay dc;
            memset(&dc, 0, sizeof dc);
            dc.n = n;
            assert_int_equal(pl_simulate(s, &o, keep, &dc, NULL, &e), PL_OK);
            assert_true(dc.k >= 30);
            for (int j = 0; j < dc.k; j++) {
                double t = dc.t[j], eta = exp(re * t) * (cos(im * t) - re / im * sin(im * t));
                for (int i = 0; i < n; i++)
                    if (fabs(dc.q[j][i] - q0[i] * eta) > 1e-6 * peak)
                        fail_msg("model %d kind %d t %g q%d: %.12g vs %.12g", m, k, t, i, dc.q[j][i], q0[i] * eta);
            }
            assert_true(re < 0.0);
            pl_pole_result_free(&r);
            pl_mode_result_free(&mr);
            pl_system_free(s);
        }
}

/* The damped Bode magnitude of torque -> tip peaks where the poles say: for a lightly damped
 * mode of natural frequency w_n = |s| and ratio zeta = -re/|s| the peak of a displacement
 * response is at w_n sqrt(1 - 2 zeta^2) and its half-power bandwidth is 2 zeta w_n (a single
 * mode; the other modes shift the peak by O(zeta^2 w_n): allowed 20 zeta^2 w_n plus two grid
 * steps of 4e-3 zeta w_n, and 5% on the bandwidth). AMM 6 modes, each kind alone. */
static void bode_peak_at_damped_pole(void **state)
{
    (void)state;
    for (int k = 0; k < 4; k++) {
        pl_damping d = kind_of(k);
        if (d.alpha > 0.0) d.alpha = 0.5; /* light enough for a sharp peak at each mode */
        if (d.beta > 0.0) d.beta = 5e-5;
        if (d.loss_factor > 0.0) d.loss_factor = 0.01;
        pl_system *s = build(PL_MODEL_AMM, 6, NULL, &d);
        pl_pole_result r = poles_ok(s, 3);
        int checked = 0;
        for (int i = 1; i < 3; i++) {
            double re = r.re[2 * i], im = r.im[2 * i], wn = hypot(re, im), zeta = -re / wn;
            if (!(zeta > 0.0 && zeta < 0.012)) continue; /* lightly damped: the single-mode formulas */
            double wp = wn * sqrt(1.0 - 2.0 * zeta * zeta);
            checked++;
            enum { N = 2001 };
            static double f[N], gr[N], gi[N];
            double span = 4.0 * zeta * wn;
            for (int j = 0; j < N; j++) f[j] = (wp - span + 2.0 * span * j / (N - 1)) / (2.0 * PI);
            pl_error e = {0};
            assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_TIP, f, N, gr, gi, NULL, &e), PL_OK);
            int best = 0;
            for (int j = 1; j < N; j++)
                if (hypot(gr[j], gi[j]) > hypot(gr[best], gi[best])) best = j;
            double wpk = 2.0 * PI * f[best], step = 2.0 * span / (N - 1), top = hypot(gr[best], gi[best]);
            assert_true(best > 0 && best < N - 1);
            if (fabs(wpk - wp) > 2.0 * step + 20.0 * zeta * zeta * wn)
                fail_msg("kind %d mode %d: the Bode peak at %.9g rad/s, the poles say %.9g (zeta %.3g)", k, i, wpk, wp,
                         zeta);
            /* the half-power points: bandwidth 2 zeta w_n */
            int lo = best, hi = best;
            while (lo > 0 && hypot(gr[lo], gi[lo]) > top / sqrt(2.0)) lo--;
            while (hi < N - 1 && hypot(gr[hi], gi[hi]) > top / sqrt(2.0)) hi++;
            assert_true(lo > 0 && hi < N - 1);
            double bw = 2.0 * PI * (f[hi] - f[lo]);
            if (fabs(bw - 2.0 * zeta * wn) > 0.05 * 2.0 * zeta * wn + 2.0 * step)
                fail_msg("kind %d mode %d: half-power bandwidth %.6g rad/s, 2 zeta w_n = %.6g", k, i, bw, 2.0 * zeta * wn);
        }
        if (checked == 0) fail_msg("kind %d: no lightly damped mode to check", k);
        pl_pole_result_free(&r);
        pl_system_free(s);
    }
}

/* The reduced FEM with D = beta K_red (and alpha): pl_freqresp of a patch voltage equals
 * C (j w I - A)^-1 B of the state space (the voltage path is not scaled by 1 + j w beta). */
static void voltage_path_equals_state_space(void **state)
{
    (void)state;
    pl_damping d = kind_of(4);
    pl_system *s = build(PL_MODEL_FEM, 6, NULL, &d);
    int n = pl_system_ndof(s), nx = 2 * n, nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    double *A = malloc(sizeof(double) * (size_t)nx * (size_t)nx), *B = malloc(sizeof(double) * (size_t)nx * (size_t)nu),
           *C = malloc(sizeof(double) * (size_t)ny * (size_t)nx);
    pl_error e = {0};
    assert_int_equal(pl_system_state_space(s, nx, A, B, C, NULL, &e), PL_OK);
    double f[3] = {0.9, 12.0, 300.0};
    for (int out = 0; out < 3; out++) {
        double re[3], im[3];
        assert_int_equal(pl_freqresp(s, 1, out, f, 3, re, im, NULL, &e), PL_OK);
        for (int p = 0; p < 3; p++) {
            double complex *S = malloc(sizeof(double complex) * (size_t)nx * (size_t)nx),
                           *x = malloc(sizeof(double complex) * (size_t)nx);
            lapack_int *piv = malloc(sizeof(lapack_int) * (size_t)nx);
            double w = 2.0 * PI * f[p];
            for (int j = 0; j < nx; j++) {
                for (int i = 0; i < nx; i++) S[i + nx * j] = -A[i + nx * j] + (i == j ? I * w : 0.0);
                x[j] = B[j + nx * 1];
            }
            assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, nx, 1, S, nx, piv, x, nx), 0);
            double complex g = 0.0;
            for (int j = 0; j < nx; j++) g += C[out + ny * j] * x[j];
            if (cabs(g - (re[p] + I * im[p])) > 1e-8 * cabs(g))
                fail_msg("V1 -> output %d at %g Hz: %.12g%+.12gj vs %.12g%+.12gj", out, f[p], re[p], im[p], creal(g),
                         cimag(g));
            free(S);
            free(x);
            free(piv);
        }
    }
    free(A);
    free(B);
    free(C);
    pl_system_free(s);
}

static void refused(pl_damping d, const char *msg)
{
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = PL_MODEL_AMM;
    o.size = 4;
    o.damping = d;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = NULL;
    pl_error e = {0};
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_INVALID);
    assert_null(s);
    if (strcmp(e.message, msg)) fail_msg("message '%s', expected '%s'", e.message, msg);
}

static void bad_input(void **state)
{
    (void)state;
    pl_damping d = none();
    d.alpha = -1.0;
    refused(d, "damping alpha = -1: out of range (allowed: >= 0 1/s)");
    d = none();
    d.loss_factor = NAN;
    refused(d, "damping loss_factor = nan: out of range (allowed: >= 0)");
    d = none();
    d.loss_factor = 0.1;
    refused(d, "damping loss_factor = 0.1 needs the number of damped modes (allowed: 1 to 4)");
    d = kind_of(2);
    d.zeta = 0.01;
    refused(d, "damping zeta = 0.01 with a list of 3 ratios: give one or the other");
    d = kind_of(2);
    d.n_modes = 2;
    refused(d, "damping modes = 2 with a list of 3 ratios (allowed: 0 or 3)");
    d = kind_of(2);
    d.zeta_list[1] = -0.1;
    refused(d, "damping zeta 2 = -0.1: out of range (allowed: >= 0)");
    d = none();
    d.n_zeta_list = 5;
    refused(d, "damping zeta list of 5 values: out of range (allowed: 0 to 4, the elastic modes)");
}

/* The CLI takes the same description in every command (export shown): a list, alpha and the
 * loss factor; the exported state space carries alpha_M. */
static void cli_options(void **state)
{
    (void)state;
    static char out[1 << 20];
    char err[1024];
    int rc = pl_test_cli("export --modes 4 --damping-alpha 2 --damping-zeta 0.01,0.02 --damping-loss-factor 0.1 "
                         "--format json -o -",
                         out, sizeof out, err, sizeof err);
    if (rc != 0) fail_msg("export: %s", err);
    assert_non_null(strstr(out, "\"alpha_M\""));
    rc = pl_test_cli("bode --modes 4 --damping-zeta 0.01,x --input torque --output tip", out, sizeof out, err,
                     sizeof err);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(err, "--damping-zeta = x: not a number"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(poles_equal_state_space_and_closed_forms),
        cmocka_unit_test(simulated_decay_equals_poles),
        cmocka_unit_test(bode_peak_at_damped_pole),
        cmocka_unit_test(voltage_path_equals_state_space),
        cmocka_unit_test(bad_input),
        cmocka_unit_test(cli_options),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
