/* Exact linearized PDE: characteristic roots in their limits, natural frequencies
 * and transfer functions against the FEM, closed-form quasi-static limits, reciprocity, the
 * electrical kinetic energy (mu_L) model and its electrical resonance. */
#include "support.h"
#include "internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TWO_PI (2.0 * PL_PI)

static pl_params table1(void)
{
    pl_params p;
    pl_params_default(&p);
    return p;
}

/* bL of a natural frequency omega (rad/s). */
static double bl_of(const pl_params *p, double omega)
{
    pl_derived d;
    pl_params_derive(p, &d);
    return p->length * pow(d.rho_L * omega * omega / fabs(d.EI_eff), 0.25);
}

/* Frequency (Hz) of a root bL. */
static double hz_of(const pl_params *p, double bl)
{
    pl_derived d;
    pl_params_derive(p, &d);
    return bl * bl * sqrt(d.EI_eff / d.rho_L) / (p->length * p->length) / TWO_PI;
}

static double pde1(const pl_params *p, int in, int out, int mu, double f)
{
    double re, im;
    pl_error e = {0};
    pl_status st = pl_pde_freqresp(p, in, out, mu, &f, 1, &re, &im, NULL, &e);
    if (st) fail_msg("pl_pde_freqresp(in %d, out %d, f %g): %s", in, out, f, e.message);
    assert_true(isfinite(re) && isfinite(im));
    /* undamped: the response is real */
    if (!(fabs(im) <= 1e-12 * fabs(re)))
        fail_msg("in %d, out %d, f %g Hz: G = %.17g %+.3g i is not real", in, out, f, re, im);
    return re;
}

static void clamped_free_limit(void **state)
{
    (void)state;
    pl_params p = table1();
    p.hub_inertia = 1e9; /* kg m^2: the hub does not move */
    double om[4];
    pl_error e = {0};
    assert_int_equal(pl_pde_frequencies(&p, 4, om, &e), PL_OK);
    assert_true(om[0] == 0.0);
    const double ref[3] = {1.87510407, 4.69409113, 7.85475744};
    for (int i = 0; i < 3; i++) assert_true(fabs(bl_of(&p, om[i + 1]) - ref[i]) < 1e-8);
    double bl[3];
    assert_int_equal(pl_pde_roots(INFINITY, 0.0, 3, bl, &e), PL_OK);
    for (int i = 0; i < 3; i++) assert_true(fabs(bl[i] - ref[i]) < 1e-8);
}

static void pinned_free_limit(void **state)
{
    (void)state;
    pl_params p = table1();
    p.hub_inertia = 0.0;
    double om[4];
    pl_error e = {0};
    assert_int_equal(pl_pde_frequencies(&p, 4, om, &e), PL_OK);
    assert_true(om[0] == 0.0); /* rigid rotation about the pin */
    const double ref[3] = {3.92660231, 7.06858275, 10.21017612};
    for (int i = 0; i < 3; i++) {
        double z = bl_of(&p, om[i + 1]);
        assert_true(fabs(z - ref[i]) < 1e-8);
        assert_rel(tan(z), tanh(z), 1e-12);
    }
}

/* eta (bL)^3 [1 + cos cosh + m (cos sinh - sin cosh)] + sin cosh - cos sinh + 2 m bL sin sinh,
 * divided by its largest term (scaled by e^-z so it stays finite). */
static double char_residual(double z, double eta, double m)
{
    double c = cos(z), s = sin(z), ch = 0.5 * (1.0 + exp(-2.0 * z)), sh = 0.5 * (1.0 - exp(-2.0 * z));
    double ez = exp(-z); /* cosh = ch e^z, sinh = sh e^z */
    double t1 = eta * z * z * z * (ez + c * ch + m * z * (c * sh - s * ch));
    double t2 = s * ch - c * sh + 2.0 * m * z * s * sh;
    double scale = eta * z * z * z * (ez + fabs(c * ch) + m * z * (fabs(c * sh) + fabs(s * ch))) +
                   fabs(s * ch) + fabs(c * sh) + 2.0 * m * z * fabs(s * sh);
    return (t1 + t2) / scale;
}

static void hub_ratio_roots(void **state)
{
    (void)state;
    pl_error e = {0};
    const double eta[3] = {0.1, 1.0, 10.0}, ref[3] = {2.6389247, 2.0100033, 1.8900765};
    for (int k = 0; k < 3; k++) {
        double bl[1];
        assert_int_equal(pl_pde_roots(eta[k], 0.0, 1, bl, &e), PL_OK);
        assert_true(fabs(bl[0] - ref[k]) < 1e-7);
    }
    /* with and without a tip mass, every root satisfies the closed-form equation, the roots
     * ascend, and the tip mass lowers each one (Rayleigh) */
    const double etas[3] = {0.0, 0.3, 2.0}, ms[3] = {0.0, 0.5, 0.1};
    for (int k = 0; k < 3; k++) {
        double a[30], b[30];
        assert_int_equal(pl_pde_roots(etas[k], ms[k], 30, a, &e), PL_OK);
        assert_int_equal(pl_pde_roots(etas[k], ms[k] + 1.0, 30, b, &e), PL_OK);
        for (int i = 0; i < 30; i++) {
            assert_true(fabs(char_residual(a[i], etas[k], ms[k])) < 1e-12);
            assert_true(fabs(char_residual(b[i], etas[k], ms[k] + 1.0)) < 1e-12);
            assert_true(b[i] < a[i]);
            if (i) assert_true(a[i] > a[i - 1] + 1.0);
        }
    }
}

/* Far beyond bL = 200 the roots follow their asymptotes to full precision: clamped-free
 * cos z = -1/cosh z -> (2n-1) pi/2, pinned-free tan z = tanh z -> (4n+1) pi/4. */
static void large_bl_roots(void **state)
{
    (void)state;
    pl_error e = {0};
    double cf[90], pf[90];
    assert_int_equal(pl_pde_roots(INFINITY, 0.0, 90, cf, &e), PL_OK);
    assert_int_equal(pl_pde_roots(0.0, 0.0, 90, pf, &e), PL_OK);
    for (int n = 15; n <= 90; n++) {
        assert_rel(cf[n - 1], (2.0 * n - 1.0) * PL_PI / 2.0, 1e-14);
        assert_rel(pf[n - 1], (4.0 * n + 1.0) * PL_PI / 4.0, 1e-14);
    }
    assert_true(cf[89] > 280.0);
}

static pl_status fem_modes(const pl_params *p, int N, int count, double *om)
{
    pl_model_options o = {.kind = PL_MODEL_FEM, .size = N, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_error e = {0};
    pl_status st = pl_system_build(p, &o, &s, &e);
    if (st) fail_msg("FEM build (N = %d): %s", N, e.message);
    pl_mode_result r;
    st = pl_modes(s, count, 0, &r, &e);
    if (st) fail_msg("pl_modes (N = %d): %s", N, e.message);
    for (int i = 0; i < count; i++) om[i] = r.omega_rad_s[i];
    pl_mode_result_free(&r);
    pl_system_free(s);
    return PL_OK;
}

static void table1_vs_fem(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_error e = {0};
    double ex[41], fem[41];
    assert_int_equal(pl_pde_frequencies(&p, 41, ex, &e), PL_OK);
    /* the paper's hub-beam system: 3.386, 16.73, 46.52 Hz (docs/models.md) */
    assert_rel(ex[1] / TWO_PI, 3.386, 2e-4);
    assert_rel(ex[2] / TWO_PI, 16.73, 3e-4);
    assert_rel(ex[3] / TWO_PI, 46.52, 2e-4);
    fem_modes(&p, 256, 41, fem);
    assert_true(fem[0] == 0.0);
    for (int i = 1; i <= 5; i++) assert_rel(fem[i], ex[i], 1e-7);
    /* cubic Hermite rate: the error falls about 16x per halving of h */
    double e8[4], e16[4], e32[4];
    fem_modes(&p, 8, 4, e8);
    fem_modes(&p, 16, 4, e16);
    fem_modes(&p, 32, 4, e32);
    for (int i = 1; i <= 3; i++) {
        double r1 = (e8[i] - ex[i]) / (e16[i] - ex[i]), r2 = (e16[i] - ex[i]) / (e32[i] - ex[i]);
        assert_true(r1 > 13.0 && r1 < 19.0);
        assert_true(r2 > 14.0 && r2 < 18.0);
        assert_true(e32[i] > ex[i]); /* conforming elements bound from above */
    }
}

/* No root missed or repeated: the FEM's modes pair one to one with the roots, by a dense
 * generalized eigensolve (LAPACK dsygv, N = 128, 25 modes) and by pl_modes (N = 256, 40). */
static void fem_mode_count(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_error e = {0};
    double ex[41], fem[41];
    assert_int_equal(pl_pde_frequencies(&p, 41, ex, &e), PL_OK);
    pl_model_options o = {.kind = PL_MODEL_FEM, .size = 128, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    if (pl_system_build(&p, &o, &s, &e)) fail_msg("FEM build: %s", e.message);
    int n = pl_system_ndof(s);
    double *M = calloc((size_t)n * n, sizeof(double)), *K = calloc((size_t)n * n, sizeof(double));
    double *lam = calloc((size_t)n, sizeof(double));
    assert_non_null(M);
    assert_non_null(K);
    assert_non_null(lam);
    assert_int_equal(pl_system_dense(s, n, M, NULL, K, NULL, NULL, &e), PL_OK);
    assert_int_equal(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'N', 'U', n, K, n, M, n, lam), 0);
    assert_true(fabs(lam[0]) < 1e-6); /* the rigid mode */
    for (int i = 1; i <= 25; i++) assert_rel(sqrt(lam[i]), ex[i], 1e-3);
    free(M);
    free(K);
    free(lam);
    pl_system_free(s);
    fem_modes(&p, 256, 41, fem);
    for (int i = 1; i <= 40; i++) assert_rel(fem[i], ex[i], 2e-3);
}

static void tip_mass_vs_fem(void **state)
{
    (void)state;
    pl_params p = table1();
    p.tip_mass = 0.05; /* kg */
    pl_error e = {0};
    double ex[6], fem[6];
    assert_int_equal(pl_pde_frequencies(&p, 6, ex, &e), PL_OK);
    fem_modes(&p, 256, 6, fem);
    for (int i = 1; i <= 5; i++) assert_rel(fem[i], ex[i], 1e-7);
}

/* The AMM (Rayleigh-Ritz with clamped modes) approaches the exact values from above. */
static void amm_limit(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_error e = {0};
    double ex[4];
    assert_int_equal(pl_pde_frequencies(&p, 4, ex, &e), PL_OK);
    double prev[4] = {INFINITY, INFINITY, INFINITY, INFINITY};
    const int nm[3] = {5, 10, 40};
    for (int k = 0; k < 3; k++) {
        pl_model_options o = {.kind = PL_MODEL_AMM, .size = nm[k], .magnetic = PL_MAGNETIC_ELEMENT};
        pl_system *s = NULL;
        if (pl_system_build(&p, &o, &s, &e)) fail_msg("AMM build: %s", e.message);
        pl_mode_result r;
        if (pl_modes(s, 4, 0, &r, &e)) fail_msg("AMM modes: %s", e.message);
        for (int i = 1; i < 4; i++) {
            assert_true(r.omega_rad_s[i] >= ex[i] * (1.0 - 1e-12));
            assert_true(r.omega_rad_s[i] <= prev[i] * (1.0 + 1e-12));
            prev[i] = r.omega_rad_s[i];
        }
        pl_mode_result_free(&r);
        pl_system_free(s);
    }
    for (int i = 1; i < 4; i++) assert_rel(prev[i], ex[i], 1e-4);
}

/* Stability case 2: the divergence rates (returned negative) equal the FEM's. */
static void unstable_rates_vs_fem(void **state)
{
    (void)state;
    pl_params p = table1();
    p.h12 = 1e11; /* V/m, above the critical 8.1975e10 */
    pl_error e = {0};
    double ex[4], fem[4];
    assert_int_equal(pl_pde_frequencies(&p, 4, ex, &e), PL_OK);
    fem_modes(&p, 128, 4, fem);
    for (int i = 1; i < 4; i++) {
        assert_true(ex[i] < 0.0);
        assert_rel(fem[i], ex[i], 1e-6);
    }
}

/* FEM response y = C (K - omega^2 M)^-1 B (undamped: real) by a dense solve, for all inputs
 * and outputs: G[in * 3 + out]. */
static void fem_response(const pl_params *p, int N, double f, double *G)
{
    pl_model_options o = {.kind = PL_MODEL_FEM, .size = N, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(p, &o, &s, &e)) fail_msg("FEM build: %s", e.message);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    double *M = calloc((size_t)n * n, sizeof(double)), *K = calloc((size_t)n * n, sizeof(double));
    double *B = calloc((size_t)n * nu, sizeof(double)), *C = calloc((size_t)n * ny, sizeof(double));
    lapack_int *ipiv = calloc((size_t)n, sizeof(lapack_int));
    assert_non_null(M);
    assert_non_null(K);
    assert_non_null(B);
    assert_non_null(C);
    assert_non_null(ipiv);
    assert_int_equal(pl_system_dense(s, n, M, NULL, K, B, C, &e), PL_OK);
    double w2 = TWO_PI * f * TWO_PI * f;
    for (size_t i = 0; i < (size_t)n * n; i++) K[i] -= w2 * M[i];
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, nu, K, n, ipiv, B, n), 0);
    for (int j = 0; j < nu; j++)
        for (int k = 0; k < 3; k++) {
            double v = 0.0;
            for (int i = 0; i < n; i++) v += C[(size_t)i * ny + k] * B[(size_t)j * n + i];
            G[j * 3 + k] = v;
        }
    free(M);
    free(K);
    free(B);
    free(C);
    free(ipiv);
    pl_system_free(s);
}

/* Below the first resonance (3.39 Hz) every transfer function equals the FEM's. N = 64: the
 * FEM's discretization error is below 5e-7 there, while its dense double-precision solve
 * loses more than that to round-off beyond N = 128. */
static void freqresp_vs_fem_case(const pl_params *p, const double *f, int nf)
{
    for (int q = 0; q < nf; q++) {
        double G[3 * (PL_MAX_PATCHES + 2)];
        fem_response(p, 64, f[q], G);
        for (int in = 0; in < p->n_patches + 2; in++)
            for (int out = 0; out < 3; out++) {
                double g = pde1(p, in, out, 0, f[q]);
                if (fabs(G[in * 3 + out] - g) > 1e-6 * fabs(g))
                    fail_msg("f = %g Hz, input %d, output %d: FEM %.12g, PDE %.12g", f[q], in, out,
                             G[in * 3 + out], g);
            }
    }
}

static void freqresp_vs_fem(void **state)
{
    (void)state;
    pl_params p = table1();
    const double f[4] = {0.3, 1.0, 2.0, 3.0};
    freqresp_vs_fem_case(&p, f, 4);
}

/* EI* < 0 (h12 = 1e11): finite, real values that equal the FEM's. */
static void unstable_freqresp_vs_fem(void **state)
{
    (void)state;
    pl_params p = table1();
    p.h12 = 1e11;
    const double f[2] = {0.3, 3.0};
    freqresp_vs_fem_case(&p, f, 2);
}

/* omega -> 0: closed-form quasi-static limits of the free robot. */
static void low_frequency_limits(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_derived d;
    pl_params_derive(&p, &d);
    double f = 1e-3, w = TWO_PI * f, L = p.length, EI = d.EI_eff, rho = d.rho_L, J = d.J_total;
    /* torque: rigid rotation, and the beam bent by its own inertia rho x theta'' */
    assert_rel(pde1(&p, 0, PL_OUT_THETA, 0, f) * (-J * w * w), 1.0, 1e-6);
    assert_rel(pde1(&p, 0, PL_OUT_TIP, 0, f), -11.0 * rho * pow(L, 5) / (120.0 * J * EI), 1e-6);
    assert_rel(pde1(&p, 0, PL_OUT_STRAIN, 0, f),
               (0.5 * p.a + p.c1) * (rho * L * L * L / 3.0) / (J * EI), 1e-6);
    /* patch voltage on [xa, xb]: curvature -kv V/EI* there (kv = b h_L/beta_L), and the hub
     * turns so that the angular momentum stays zero: theta = -int rho x w dx / J */
    double kv = p.b * d.h_L / d.beta_L;
    for (int k = 1; k <= p.n_patches; k++) {
        double xa = p.patch[k - 1].x_start, xb = p.patch[k - 1].x_end, c = -kv / EI;
        double wL = c * (xb - xa) * (L - 0.5 * (xa + xb));
        /* int_0^L x w(x) dx for w = c (x - xa)^2/2 on [xa, xb], c (xb - xa)(x - (xa + xb)/2) after */
        double xg[8], wg[8], mom = 0.0;
        pl_gauss_legendre(8, xg, wg);
        for (int i = 0; i < 8; i++) {
            double x1 = xa + 0.5 * (xb - xa) * (xg[i] + 1.0), x2 = xb + 0.5 * (L - xb) * (xg[i] + 1.0);
            mom += 0.5 * (xb - xa) * wg[i] * x1 * c * 0.5 * (x1 - xa) * (x1 - xa);
            mom += 0.5 * (L - xb) * wg[i] * x2 * c * (xb - xa) * (x2 - 0.5 * (xa + xb));
        }
        double th = -rho * mom / J;
        assert_rel(pde1(&p, k, PL_OUT_THETA, 0, f), th, 1e-6);
        assert_rel(pde1(&p, k, PL_OUT_TIP, 0, f), wL, 1e-6);
    }
    /* the root patch bends the root: strain -(a/2 + c1) (-kv/EI*) */
    assert_rel(pde1(&p, 1, PL_OUT_STRAIN, 0, f), (0.5 * p.a + p.c1) * kv / EI, 1e-6);
    /* tip force on the free robot: the rigid part -1/(J omega^2) L at the hub */
    assert_rel(pde1(&p, p.n_patches + 1, PL_OUT_THETA, 0, f) * (-J * w * w), L, 1e-6);
}

/* Maxwell-Betti: G(torque -> y(L)) = G(tip force -> theta), y(L) = w(L) + L theta, at low and
 * very high frequency, with and without mu_L and with a tip mass. (With a tip mass far above
 * bL = 400 the problem itself is ill-conditioned: the beam's tip shear is the small
 * difference of F and m3 omega^2 y(L), so that case stops at 1e5 Hz.) */
static void reciprocity(void **state)
{
    (void)state;
    const double f[8] = {0.7, 5.0, 40.0, 300.0, 5e3, 1e5, 1e7, 1e8};
    for (int c = 0; c < 2; c++) {
        pl_params p = table1();
        if (c) p.tip_mass = 0.05;
        int tip = p.n_patches + 1;
        for (int mu = 0; mu < 2; mu++)
            for (int i = 0; i < (c ? 6 : 8); i++) {
                double y = pde1(&p, 0, PL_OUT_TIP, mu, f[i]) + p.length * pde1(&p, 0, PL_OUT_THETA, mu, f[i]);
                assert_rel(y, pde1(&p, tip, PL_OUT_THETA, mu, f[i]), 1e-10);
            }
    }
}

/* The 6-state model with mu_L = 0 is the 4-state one. */
static void mu_zero_reproduces(void **state)
{
    (void)state;
    const double f[6] = {0.2, 2.0, 30.0, 900.0, 4e4, 1e6};
    for (int c = 0; c < 2; c++) {
        pl_params p = table1();
        p.mu33 = 0.0;
        int nf = 6;
        if (c) {
            p.tip_mass = 0.02;
            p.h12 = 1e11; /* EI* < 0: every wave is evanescent, responses far from the input
                             fall like e^{-bx/sqrt 2}; stay where they are not tiny */
            nf = 3;
        }
        for (int in = 0; in < p.n_patches + 2; in++)
            for (int out = 0; out < 3; out++)
                for (int i = 0; i < nf; i++)
                    assert_rel(pde1(&p, in, out, 1, f[i]), pde1(&p, in, out, 0, f[i]), 1e-12);
    }
}

/* With mu_L > 0, the relative change of every response is of the size of the electrical
 * wave number squared, (k_e L)^2 = mu_L omega^2 L^2 / beta_L (3e-19 omega^2 for Table 1). */
static void mu_low_frequency(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_derived d;
    pl_params_derive(&p, &d);
    double maxrel = 0.0;
    for (double f = 1.0; f <= 2e6; f *= 7.3) {
        double w = TWO_PI * f, size = d.mu_L * w * w * p.length * p.length / d.beta_L;
        for (int in = 0; in < p.n_patches + 2; in++)
            for (int out = 0; out < 3; out++) {
                double g0 = pde1(&p, in, out, 0, f), g1 = pde1(&p, in, out, 1, f);
                double rel = fabs(g1 / g0 - 1.0);
                if (rel > 10.0 * size + 1e-12)
                    fail_msg("f = %g Hz, input %d, output %d: mu_L changes G by %.3g (size %.3g)", f,
                             in, out, rel, size);
                if (rel > maxrel) maxrel = rel;
            }
    }
    assert_true(maxrel > 1e-7); /* and it is seen at the top of the range */
}

/* The first electrical resonance: with mu_L, V1 -> theta changes sign through a pole near
 * f_e = sqrt(beta_L/mu_L)/(4 L) = 4.564e8 Hz (the electrical line with G'(0) = G(L) = 0),
 * where the full FEM with the root-integrated magnetic field has its first electrical mode. */
static void electrical_resonance(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_model_options o = {.kind = PL_MODEL_FEM_FULL, .size = 32, .magnetic = PL_MAGNETIC_ROOT};
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(&p, &o, &s, &e)) fail_msg("full FEM: %s", e.message);
    pl_mode_result r;
    if (pl_modes(s, pl_system_ndof(s), 0, &r, &e)) fail_msg("full FEM modes: %s", e.message);
    double fe = 0.0;
    for (int i = 0; i < r.count && fe == 0.0; i++)
        if (r.is_electrical[i]) fe = r.freq_hz[i];
    pl_mode_result_free(&r);
    pl_system_free(s);
    pl_derived d;
    pl_params_derive(&p, &d);
    assert_rel(fe, sqrt(d.beta_L / d.mu_L) / (4.0 * p.length), 1e-4);
    /* scan the PDE at bL = n pi (between mechanical poles) over +-2 % */
    int n0 = (int)(sqrt(0.98 * fe / hz_of(&p, 1.0)) / PL_PI), n1 = (int)(sqrt(1.02 * fe / hz_of(&p, 1.0)) / PL_PI);
    int changes = 0;
    double prev = 0.0, fprev = 0.0, lo = 0.0, hi = 0.0;
    for (int n = n0; n <= n1; n += 3) {
        double f = hz_of(&p, n * PL_PI);
        double rel = pde1(&p, 1, PL_OUT_THETA, 1, f) / pde1(&p, 1, PL_OUT_THETA, 0, f) - 1.0;
        if (n > n0 && (rel > 0) != (prev > 0)) {
            changes++;
            lo = fprev;
            hi = f;
            assert_true(prev > 1.0 && rel < -1.0); /* through a pole, + to - */
        }
        prev = rel;
        fprev = f;
    }
    assert_int_equal(changes, 1);
    assert_true(lo < fe && fe < hi);
    assert_true(hi - lo < 5e-3 * fe);
}

/* Poles: exactly at a natural frequency the value is NaN and the call says where; just beside
 * it the value is large and changes sign. Zeros of the collocated torque -> theta response are
 * the clamped-free frequencies (the hub held still), up to bL = 200. The segmentation at the
 * patch edges does not change the response, at any bL. */
static void poles_and_zeros(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_error e = {0};
    double om[61];
    assert_int_equal(pl_pde_frequencies(&p, 61, om, &e), PL_OK);
    for (int i = 1; i <= 60; i += 59) {
        double f = om[i] / TWO_PI, re, im;
        assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_THETA, 0, &f, 1, &re, &im, NULL, &e), PL_E_NUMERIC);
        assert_true(isnan(re));
        /* with a singular array the pole is flagged, its neighbours computed, and the call ok */
        double fs[3] = {0.99 * f, f, 1.01 * f}, r3[3], i3[3];
        int sg[3] = {7, 7, 7};
        pl_error e2 = {0};
        assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_THETA, 0, fs, 3, r3, i3, sg, &e2), PL_OK);
        assert_true(sg[0] == 0 && sg[1] == 1 && sg[2] == 0);
        assert_true(isnan(r3[1]) && isfinite(r3[0]) && isfinite(r3[2]));
        const char *at = strstr(e.message, "f = ");
        assert_non_null(at);
        assert_rel(strtod(at + 4, NULL), f, 1e-15); /* the message names the frequency */
        double a = pde1(&p, 0, PL_OUT_THETA, 0, f * (1.0 - 1e-11));
        double b = pde1(&p, 0, PL_OUT_THETA, 0, f * (1.0 + 1e-11));
        double ref = pde1(&p, 0, PL_OUT_THETA, 0, f * 1.01);
        assert_true((a > 0) != (b > 0));
        assert_true(fabs(a) > 100.0 * fabs(ref) && fabs(b) > 100.0 * fabs(ref));
    }
    double cf[66];
    assert_int_equal(pl_pde_roots(INFINITY, 0.0, 66, cf, &e), PL_OK);
    assert_true(cf[65] > 200.0);
    for (int n = 0; n < 66; n++) {
        double f = hz_of(&p, cf[n]), w = TWO_PI * f;
        assert_true(fabs(pde1(&p, 0, PL_OUT_THETA, 0, f)) * p.hub_inertia * w * w < 1e-6);
    }
    /* 1e-10: at high bL the root moment under a torque is the small difference of tau and
     * I_h omega^2 theta (the hub takes almost all of it), a conditioning of the problem */
    pl_params q = p;
    q.n_patches = 0;
    for (double z = 40.5; z < 5000.0; z *= 2.1)
        for (int out = 0; out < 3; out++) {
            double f = hz_of(&p, z);
            assert_rel(pde1(&p, 0, out, 0, f), pde1(&q, 0, out, 0, f), 1e-10);
            assert_rel(pde1(&p, p.n_patches + 1, out, 1, f), pde1(&q, 1, out, 1, f), 1e-10);
        }
}

static void rejects(void **state)
{
    (void)state;
    pl_params p = table1();
    pl_error e = {0};
    double f = 1.0, re, im, bl[2], om[2];
    assert_int_equal(pl_pde_freqresp(&p, 6, 0, 0, &f, 1, &re, &im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "input = 6"));
    assert_int_equal(pl_pde_freqresp(&p, 0, 3 + p.n_patches, 0, &f, 1, &re, &im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "output = 7")); /* 3..6: the charges of the 4 patches */
    f = 0.0;
    assert_int_equal(pl_pde_freqresp(&p, 0, 0, 0, &f, 1, &re, &im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "frequency 1"));
    f = NAN;
    assert_int_equal(pl_pde_freqresp(&p, 0, 0, 0, &f, 1, &re, &im, NULL, &e), PL_E_INVALID);
    f = 1.0;
    pl_derived d;
    pl_params_derive(&p, &d);
    p.h12 = d.h12_critical; /* EI* = 0 */
    assert_int_equal(pl_pde_freqresp(&p, 0, 0, 0, &f, 1, &re, &im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "case 3"));
    assert_int_equal(pl_pde_frequencies(&p, 2, om, &e), PL_E_INVALID);
    p = table1();
    p.length = -1.0;
    assert_int_equal(pl_pde_frequencies(&p, 2, om, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "beam.length"));
    assert_int_equal(pl_pde_roots(-1.0, 0.0, 2, bl, &e), PL_E_INVALID);
    assert_int_equal(pl_pde_roots(1.0, NAN, 2, bl, &e), PL_E_INVALID);
    p = table1();
    assert_int_equal(pl_pde_frequencies(&p, 0, om, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "count = 0"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(clamped_free_limit),
        cmocka_unit_test(pinned_free_limit),
        cmocka_unit_test(hub_ratio_roots),
        cmocka_unit_test(large_bl_roots),
        cmocka_unit_test(table1_vs_fem),
        cmocka_unit_test(fem_mode_count),
        cmocka_unit_test(tip_mass_vs_fem),
        cmocka_unit_test(amm_limit),
        cmocka_unit_test(unstable_rates_vs_fem),
        cmocka_unit_test(freqresp_vs_fem),
        cmocka_unit_test(unstable_freqresp_vs_fem),
        cmocka_unit_test(low_frequency_limits),
        cmocka_unit_test(reciprocity),
        cmocka_unit_test(mu_zero_reproduces),
        cmocka_unit_test(mu_low_frequency),
        cmocka_unit_test(electrical_resonance),
        cmocka_unit_test(poles_and_zeros),
        cmocka_unit_test(rejects),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
