/* Transmission zeros: a 2-DOF closed form for every channel, the beam clamped at the hub (the
 * exact PDE, a huge hub inertia), interlacing with the poles, |G| at a zero, the AMM against the
 * FEM, a non-minimum-phase pair checked by a dense real solve, damped zeros checked by a dense
 * complex solve, GNU Octave's zero() on an exported model, bad input. */
#include "support.h"
#include "poles.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static pl_zero_result zeros_ok(const pl_system *s, int in, int out)
{
    pl_zero_result z;
    pl_error e = {0};
    if (pl_zeros(s, in, out, &z, &e) != PL_OK) fail_msg("zeros %d -> %d: %s", in, out, e.message);
    return z;
}

/* Each expected value (n of them, complex) has a zero within tol * max(|value|, floor). */
static void assert_zeros_match(const pl_zero_result *z, const double complex *want, int n, double tol,
                               double floor, const char *what)
{
    assert_int_equal(z->count, n);
    int *used = calloc((size_t)n, sizeof(int));
    for (int i = 0; i < n; i++) {
        int best = -1;
        double bd = INFINITY;
        for (int j = 0; j < z->count; j++) {
            double dj = cabs(z->re[j] + I * z->im[j] - want[i]);
            if (!used[j] && dj < bd) {
                bd = dj;
                best = j;
            }
        }
        used[best] = 1;
        if (bd > tol * fmax(cabs(want[i]), floor))
            fail_msg("%s: zero %.17g%+.17gj vs expected %.17g%+.17gj", what, z->re[best], z->im[best], creal(want[i]),
                     cimag(want[i]));
    }
    free(used);
}

/* AMM with one mode (M = [[J, m], [m, m11]], K = diag(0, k11), D = beta K): every channel's
 * c adj(s^2 M + s D + K) b = X s^2 + c0 b0 k11 (1 + beta s), X = c0 b0 m11 - (c0 b1 + c1 b0) m
 * + c1 b1 J; when c0 b0 = 0 (a patch does not turn the hub, tip and strain do not see it) the
 * zeros are the double zero at 0. Undamped and damped. */
static void two_dof_closed_form(void **state)
{
    (void)state;
    for (int damped = 0; damped < 2; damped++) {
        pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 1);
        pl_error e = {0};
        double beta = damped ? 3e-3 : 0.0;
        s = pl_test_damped(s, beta, 0.0, 0);
        int nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
        double M[4], K[4], B[2 * 8], C[2 * 8];
        assert_int_equal(pl_system_dense(s, 2, M, NULL, K, B, C, &e), PL_OK);
        double J = M[0], m = M[1], m11 = M[3], k11 = K[3];
        int shown = 0;
        for (int in = 0; in < nu; in++)
            for (int out = 0; out < ny; out++) {
                double b0 = B[2 * in], b1 = B[2 * in + 1], c0 = C[out], c1 = C[ny + out];
                double X = c0 * b0 * m11 - (c0 * b1 + c1 * b0) * m + c1 * b1 * J, cb = c0 * b0 * k11;
                pl_zero_result z = zeros_ok(s, in, out);
                double complex want[2];
                if (fabs(c0 * b0) <= 1e-13 * (fabs(c0) + fabs(c1)) * (fabs(b0) + fabs(b1))) {
                    want[0] = want[1] = 0.0;
                    assert_zeros_match(&z, want, 2, 0.0, 1.0, "rigid decoupling");
                } else { /* X s^2 + cb beta s + cb = 0 */
                    double complex sq = csqrt(cb * beta * cb * beta - 4.0 * X * cb);
                    want[0] = (-cb * beta + sq) / (2.0 * X);
                    want[1] = (-cb * beta - sq) / (2.0 * X);
                    assert_zeros_match(&z, want, 2, 1e-11, 0.0, "2-DOF closed form");
                    shown += X * cb < 0.0; /* a real pair */
                }
                assert_int_equal(z.relative_degree, 2);
                pl_zero_result_free(&z);
            }
        assert_true(shown >= 1); /* the tip force to theta is non-minimum phase here */
        pl_system_free(s);
    }
}

/* theta/torque: the zeros are +-j times the natural frequencies of the beam clamped at the hub.
 * Against the exact PDE (pl_pde_roots, eta = INFINITY): the AMM's assumed modes are the
 * clamped-free modes, so its zeros are exact; the FEM converges as h^4. Against the same FEM
 * with a hub inertia of 1e12 kg m^2 (pl_modes, to its 1e-12 effect). */
static void theta_torque_clamped(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    double bl[5];
    pl_error e = {0};
    assert_int_equal(pl_pde_roots(INFINITY, p.tip_mass / (d.rho_L * p.length), 5, bl, &e), PL_OK);
    struct {
        pl_model_kind kind;
        int size;
        double tol[5];
    } cases[] = {{PL_MODEL_AMM, 10, {1e-12, 1e-12, 1e-12, 1e-12, 1e-12}},
                 {PL_MODEL_FEM, 16, {2e-7, 6e-6, 5e-5, 2e-4, 5e-4}},
                 {PL_MODEL_FEM, 64, {1e-9, 3e-8, 2e-7, 8e-7, 2e-6}}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pl_system *s = pl_test_build(NULL, cases[c].kind, cases[c].size);
        pl_zero_result z = zeros_ok(s, PL_IN_TORQUE, PL_OUT_THETA);
        assert_int_equal(z.count, 2 * pl_system_ndof(s) - 2);
        assert_true(z.refined >= 10); /* the low ones on the axis, exactly */
        for (int i = 0; i < 5; i++) {
            double w = bl[i] * bl[i] * sqrt(d.EI_eff / d.rho_L) / (p.length * p.length);
            assert_true(z.re[2 * i] == 0.0 && z.re[2 * i + 1] == 0.0);
            assert_true(z.im[2 * i] == -z.im[2 * i + 1]);
            assert_rel(z.im[2 * i], w, cases[c].tol[i]);
            if (cases[c].kind == PL_MODEL_FEM) assert_true(z.im[2 * i] > w); /* the FEM is stiff: from above */
        }
        pl_params ph = p;
        ph.hub_inertia = 1e12;
        pl_system *h = pl_test_build(&ph, cases[c].kind, cases[c].size);
        int n = pl_system_ndof(s);
        pl_mode_result mr;
        assert_int_equal(pl_modes(h, n, 0, &mr, &e), PL_OK);
        for (int i = 1; i < n; i++) assert_rel(fabs(z.im[2 * (i - 1)]), mr.omega_rad_s[i], 1e-10);
        pl_mode_result_free(&mr);
        pl_system_free(h);
        pl_zero_result_free(&z);
        pl_system_free(s);
    }
}

/* Collocated pairs interlace with the poles: theta/torque (AMM, FEM) and the full FEM's patch
 * voltage / patch charge; |G| (pl_freqresp) at a zero is tiny against its neighbours and, for
 * theta/torque, huge next to a pole (the charge is dominated by the patch capacitance). */
static void interlacing_and_gain(void **state)
{
    (void)state;
    struct {
        pl_model_kind kind;
        int size, in, out;
    } cases[] = {{PL_MODEL_AMM, 12, PL_IN_TORQUE, PL_OUT_THETA},
                 {PL_MODEL_FEM, 16, PL_IN_TORQUE, PL_OUT_THETA},
                 {PL_MODEL_FEM_FULL, 6, 1, 3}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pl_system *s = pl_test_build(NULL, cases[c].kind, cases[c].size);
        pl_error e = {0};
        int n = pl_system_ndof(s);
        pl_mode_result mr;
        assert_int_equal(pl_modes(s, n, 0, &mr, &e), PL_OK);
        pl_zero_result z = zeros_ok(s, cases[c].in, cases[c].out);
        /* the positive imaginary parts, ascending */
        double *w = calloc((size_t)z.count, sizeof(double));
        int nw = 0;
        for (int i = 0; i < z.count; i++)
            if (z.im[i] > 0.0) w[nw++] = z.im[i];
        for (int i = 1; i < nw; i++) assert_true(w[i] > w[i - 1]);
        /* each gap between consecutive nonzero poles holds exactly one zero (in the lower half of
         * the spectrum: at the top a pole nearly cancels its zero, closer than the QZ resolves) */
        int in_gap = 0;
        for (int k = 1; k + 1 < n && k < n / 2; k++) {
            int cnt = 0;
            for (int i = 0; i < nw; i++) cnt += w[i] > mr.omega_rad_s[k] && w[i] < mr.omega_rad_s[k + 1];
            if (cnt != 1) fail_msg("case %zu: %d zeros between poles %.9g and %.9g", c, cnt, mr.omega_rad_s[k], mr.omega_rad_s[k + 1]);
            in_gap++;
        }
        assert_true(in_gap >= 5);
        for (int i = 0; i < 3; i++) { /* |G| at the zero and a pole */
            double fp = mr.freq_hz[i + 1], fz = w[i] / (2 * PL_PI);
            double f[5] = {fz, fz * 0.999, fz * 1.001, fp * (1 + 1e-7), sqrt(fp * fz)};
            double re[5], im[5];
            int sg[5];
            assert_int_equal(pl_freqresp(s, cases[c].in, cases[c].out, f, 5, re, im, sg, &e), PL_OK);
            double g[5];
            for (int k = 0; k < 5; k++) g[k] = hypot(re[k], im[k]);
            if (!(g[0] < 1e-8 * fmin(g[1], g[2]))) fail_msg("case %zu zero %d: |G| %.3g, neighbours %.3g %.3g", c, i, g[0], g[1], g[2]);
            if (cases[c].in == PL_IN_TORQUE && !(g[3] > 1e2 * g[4])) fail_msg("case %zu pole %d: |G| %.3g, between it and the zero %.3g", c, i, g[3], g[4]);
        }
        free(w);
        pl_zero_result_free(&z);
        pl_mode_result_free(&mr);
        pl_system_free(s);
    }
}

/* The AMM and the FEM agree to their truncation errors: theta/torque, where the AMM is exact
 * (its assumed modes are the clamped-free ones) and the FEM of 128 elements within 1e-7, and
 * the tip deflection from the tip force, where the AMM converges slowly (a point load on the
 * clamped-free modes: 1e-6 with 100 modes). */
static void amm_vs_fem(void **state)
{
    (void)state;
    pl_system *a = pl_test_build(NULL, PL_MODEL_AMM, 100), *f = pl_test_build(NULL, PL_MODEL_FEM, 128);
    int ins[2] = {PL_IN_TORQUE, 5}, outs[2] = {PL_OUT_THETA, PL_OUT_TIP};
    double tol[2] = {1e-7, 3e-6};
    for (int c = 0; c < 2; c++) {
        pl_zero_result za = zeros_ok(a, ins[c], outs[c]), zf = zeros_ok(f, ins[c], outs[c]);
        for (int i = 0; i < 8; i++) { /* the first pairs, in the same order (tip: the pair at 0 first) */
            if (!(fabs(zf.im[i] - za.im[i]) <= tol[c] * fabs(za.im[i])))
                fail_msg("channel %d zero %d: FEM %.17g AMM %.17g", c, i, zf.im[i], za.im[i]);
            if (!(zf.re[i] == 0.0 && za.re[i] == 0.0)) fail_msg("channel %d zero %d: %.17g %.17g", c, i, zf.re[i], za.re[i]);
        }
        pl_zero_result_free(&za);
        pl_zero_result_free(&zf);
    }
    pl_system_free(a);
    pl_system_free(f);
}

/* c (s^2 M + s D + K)^-1 b at complex s by a dense LU, and the size of the products that cancel
 * in it (sum |c_i x_i|), from pl_system_dense. */
static double complex dense_G(const pl_system *s, int in, int out, double complex sv, double *size)
{
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    double *M = calloc((size_t)n * n, 8), *D = calloc((size_t)n * n, 8), *K = calloc((size_t)n * n, 8);
    double *B = calloc((size_t)n * nu, 8), *C = calloc((size_t)n * ny, 8);
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, n, M, D, K, B, C, &e), PL_OK);
    for (int i = 0; i < n; i++) K[i] = K[(size_t)i * n] = D[i] = D[(size_t)i * n] = 0.0; /* rigid: exact */
    double complex *A = malloc(sizeof(double complex) * (size_t)n * n), *x = malloc(sizeof(double complex) * (size_t)n);
    lapack_int *piv = malloc(sizeof(lapack_int) * (size_t)n);
    for (size_t ij = 0; ij < (size_t)n * n; ij++) A[ij] = sv * sv * M[ij] + sv * D[ij] + K[ij];
    for (int i = 0; i < n; i++) x[i] = B[i + (size_t)n * in];
    assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, n, 1, (lapack_complex_double *)A, n, piv, (lapack_complex_double *)x, n), 0);
    double complex y = 0.0;
    *size = 0.0;
    for (int i = 0; i < n; i++) {
        y += C[out + (size_t)ny * i] * x[i];
        *size += cabs(C[out + (size_t)ny * i] * x[i]);
    }
    free(M);
    free(D);
    free(K);
    free(B);
    free(C);
    free(A);
    free(x);
    free(piv);
    return y;
}

/* The absolute tip position L theta + w(L) (in z: the tip node's absolute displacement) from the
 * torque is non-minimum phase: real pairs +-sigma, where a dense real solve changes sign and
 * cancels (the smallest found again by bisecting it), and the response on the real axis equals
 * the dense one. Damped (beta K), the zeros are off the axis and G vanishes there (dense complex
 * solve). */
static void nonminimum_phase_and_damped(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 8);
    pl_error e = {0};
    double *c = calloc((size_t)s->nz, sizeof(double));
    pl_spvec_to_dense(&s->C[PL_OUT_TIP], c, s->nz);
    c[s->hub] += s->params.length; /* w(L) = y_N - L theta in z: the absolute y_N */
    assert_int_equal(pl_spvec_from_dense(&s->C[PL_OUT_TIP], c, s->nz, &e), PL_OK);
    free(c);
    pl_zero_result z = zeros_ok(s, PL_IN_TORQUE, PL_OUT_TIP);
    double sigma = INFINITY; /* the dominant (smallest) non-minimum-phase zero */
    for (int i = 0; i < z.count; i++)
        if (z.im[i] == 0.0 && z.re[i] > 0.0 && z.re[i] < sigma) sigma = z.re[i];
    assert_true(sigma > 0.0 && isfinite(sigma));
    int neg = 0;
    for (int i = 0; i < z.count; i++) neg += z.im[i] == 0.0 && fabs(z.re[i] + sigma) <= 1e-9 * sigma;
    assert_int_equal(neg, 1);
    double size, size1, size2;
    double complex g0 = dense_G(s, PL_IN_TORQUE, PL_OUT_TIP, sigma, &size);
    double complex g1 = dense_G(s, PL_IN_TORQUE, PL_OUT_TIP, sigma * (1 - 1e-6), &size1);
    double complex g2 = dense_G(s, PL_IN_TORQUE, PL_OUT_TIP, sigma * (1 + 1e-6), &size2);
    assert_true(cabs(g0) <= 1e-9 * size);
    assert_true(creal(g1) * creal(g2) < 0.0);
    /* every real zero of the undamped system is refined on the real axis, pairs exactly +-sigma;
     * the three smallest against a bisection of the dense real solve */
    double pos[32];
    int np = 0;
    for (int i = 0; i < z.count; i++) {
        if (z.im[i] != 0.0 || z.re[i] <= 0.0) continue;
        int mirror = 0;
        for (int j = 0; j < z.count; j++) mirror += z.im[j] == 0.0 && z.re[j] == -z.re[i];
        assert_int_equal(mirror, 1);
        if (np < 32) pos[np++] = z.re[i];
    }
    assert_true(np >= 3);
    for (int i = 1; i < np; i++) /* ascending */
        for (int j = i; j > 0 && pos[j] < pos[j - 1]; j--) {
            double t = pos[j];
            pos[j] = pos[j - 1];
            pos[j - 1] = t;
        }
    for (int k = 0; k < 3; k++) {
        double a = pos[k] * (1 - 1e-6), b = pos[k] * (1 + 1e-6), sz;
        double ga = creal(dense_G(s, PL_IN_TORQUE, PL_OUT_TIP, a, &sz));
        for (int it = 0; it < 60; it++) {
            double m = 0.5 * (a + b), gm = creal(dense_G(s, PL_IN_TORQUE, PL_OUT_TIP, m, &sz));
            if ((gm < 0) == (ga < 0)) {
                a = m;
                ga = gm;
            } else {
                b = m;
            }
        }
        assert_rel(pos[k], 0.5 * (a + b), 1e-10);
        /* and the real-axis response itself against the dense solve */
        double gr;
        assert_int_equal(pl_freq_real_axis(s, PL_IN_TORQUE, PL_OUT_TIP, 2.0 * pos[k], &gr, &e), PL_OK);
        assert_rel(gr, creal(dense_G(s, PL_IN_TORQUE, PL_OUT_TIP, 2.0 * pos[k], &sz)), 1e-9);
    }
    pl_zero_result_free(&z);
    /* damped: every zero of theta/torque and of the tip from the tip force cancels G */
    s = pl_test_damped(s, 1e-4, 0.0, 0);
    int ins[2] = {PL_IN_TORQUE, pl_system_input_tipforce(s)}, outs[2] = {PL_OUT_THETA, PL_OUT_TIP};
    for (int ch = 0; ch < 2; ch++) {
        z = zeros_ok(s, ins[ch], outs[ch]);
        assert_int_equal(z.refined, 0);
        int checked = 0;
        for (int i = 0; i < z.count && checked < 6; i++) {
            double complex sz = z.re[i] + I * z.im[i];
            if (cabs(sz) == 0.0 || cabs(sz) > 3e3) continue;
            double complex gz = dense_G(s, ins[ch], outs[ch], sz, &size), gn = dense_G(s, ins[ch], outs[ch], sz * 1.01, &size1);
            if (!(cabs(gz) <= 1e-7 * cabs(gn))) fail_msg("channel %d zero %.9g%+.9gj: |G| %.3g vs %.3g", ch, creal(sz), cimag(sz), cabs(gz), cabs(gn));
            assert_true(creal(sz) < 0.0); /* damped, minimum phase here */
            checked++;
        }
        assert_true(checked >= 4);
        pl_zero_result_free(&z);
    }
    pl_system_free(s);
}

/* GNU Octave (control package): zero(ss(A, B(:, j), C(k, :), 0)) on the exported state space of
 * a small FEM equals pl_zeros. Skipped when octave-cli with the control package is missing. */
static void against_octave(void **state)
{
    (void)state;
    if (system("octave-cli --norc --no-history --quiet --eval 'pkg load control' >/dev/null 2>&1") != 0) {
        print_message("SKIPPED: octave-cli with the control package not found\n");
        skip();
    }
    char dir[512], mat[600], txt[600], cmd[2048];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(mat, sizeof mat, "%s/model.mat", dir);
    snprintf(txt, sizeof txt, "%s/zeros.txt", dir);
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 6);
    pl_error e = {0};
    pl_export_options eo = {PL_EXPORT_MAT, 0, 0};
    assert_int_equal(pl_export(s, &eo, mat, &e), PL_OK);
    int ch[4][2] = {{PL_IN_TORQUE, PL_OUT_THETA}, {PL_IN_TORQUE, PL_OUT_TIP}, {5, PL_OUT_TIP}, {1, PL_OUT_STRAIN}};
    snprintf(cmd, sizeof cmd,
             "octave-cli --norc --no-history --quiet --eval \"pkg load control; d = load('%s'); f = fopen('%s', 'w'); "
             "ch = [1 1; 1 2; 6 2; 2 3]; for k = 1:4, z = zero(ss(d.A, d.B(:, ch(k, 1)), d.C(ch(k, 2), :), 0)); "
             "fprintf(f, '%%d %%.17g %%.17g\\n', [repmat(k, numel(z), 1) real(z) imag(z)]'); end; fclose(f);\"",
             mat, txt);
    assert_int_equal(system(cmd), 0);
    char *t = pl_test_read_file(txt, NULL);
    assert_non_null(t);
    for (int k = 0; k < 4; k++) {
        double complex want[64];
        int n = 0;
        for (char *l = t; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL) {
            int kk;
            double re, im;
            if (sscanf(l, "%d %lf %lf", &kk, &re, &im) == 3 && kk == k + 1 && n < 64) want[n++] = re + I * im;
        }
        pl_zero_result z = zeros_ok(s, ch[k][0], ch[k][1]);
        double w1 = 2 * PL_PI * 3.0; /* rad/s: the floor for zeros at 0 */
        char what[64];
        snprintf(what, sizeof what, "octave channel %d", k + 1);
        assert_zeros_match(&z, want, n, 1e-8, w1, what);
        pl_zero_result_free(&z);
    }
    free(t);
    pl_system_free(s);
    pl_test_rmdir(dir);
}

/* Bad input and limits: one-line messages. */
static void bad_input(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    pl_zero_result z;
    pl_error e = {0};
    assert_int_equal(pl_zeros(NULL, 0, 0, &z, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "no system"));
    assert_int_equal(pl_zeros(s, 0, 0, NULL, &e), PL_E_INVALID);
    assert_int_equal(pl_zeros(s, 6, 0, &z, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "input = 6: out of range (allowed: 0 to 5)"));
    assert_int_equal(pl_zeros(s, 0, -1, &z, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "output = -1: out of range (allowed: 0 to 2)"));
    assert_null(z.re);
    /* a channel that is identically zero (an output row emptied) */
    pl_spvec_free(&s->C[PL_OUT_STRAIN]);
    assert_int_equal(pl_zeros(s, 0, PL_OUT_STRAIN, &z, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "identically zero"));
    assert_null(strchr(e.message, '\n'));
    pl_zero_result_free(NULL);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_FEM, 600);
    assert_int_equal(pl_zeros(s, 0, 0, &z, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "1201 coordinates refused"));
    assert_non_null(strstr(e.message, "limit 1000"));
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(two_dof_closed_form),         cmocka_unit_test(theta_torque_clamped),
        cmocka_unit_test(interlacing_and_gain),        cmocka_unit_test(amm_vs_fem),
        cmocka_unit_test(nonminimum_phase_and_damped), cmocka_unit_test(against_octave),
        cmocka_unit_test(bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
