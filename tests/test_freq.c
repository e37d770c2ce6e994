/* Frequency responses: models against each other, closed forms, a dense
 * complex solve, interlacing, singular points. */
#include "support.h"
#include "system.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double complex G1(const pl_system *s, int in, int out, double f)
{
    double re, im;
    int sing = 0;
    pl_error e = {0};
    if (pl_freqresp(s, in, out, &f, 1, &re, &im, &sing, &e) != PL_OK) fail_msg("freqresp: %s", e.message);
    assert_int_equal(sing, 0);
    return re + I * im;
}

static void logspace(double a, double b, int n, double *f)
{
    for (int i = 0; i < n; i++) f[i] = pow(10.0, log10(a) + (log10(b) - log10(a)) * i / (n - 1));
}

/* Dense reference in q: (K + j w D - w^2 M) x = B_in, y = C_out x, by LAPACKE_zgesv. The hub
 * row/column of K in q is zero in exact arithmetic (a rigid rotation stores no energy);
 * pl_system_dense forms it as K_z z_rigid, which leaves rounding: check it is rounding, and
 * zero it so that the reference is exact. */
typedef struct dense_ref {
    int n, nu, ny;
    double *M, *D, *K, *B, *C;
} dense_ref;

static void dense_init(dense_ref *r, const pl_system *s)
{
    int n = pl_system_ndof(s);
    r->n = n;
    r->nu = pl_system_ninputs(s);
    r->ny = pl_system_noutputs(s);
    r->M = calloc((size_t)n * n, sizeof(double));
    r->D = calloc((size_t)n * n, sizeof(double));
    r->K = calloc((size_t)n * n, sizeof(double));
    r->B = calloc((size_t)n * r->nu, sizeof(double));
    r->C = calloc((size_t)n * r->ny, sizeof(double));
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, n, r->M, r->D, r->K, r->B, r->C, &e), PL_OK);
    double kmax = 0.0, hmax = 0.0;
    for (int i = 0; i < n * n; i++) kmax = fmax(kmax, fabs(r->K[i]));
    for (int i = 0; i < n; i++) hmax = fmax(hmax, fmax(fabs(r->K[i]), fabs(r->K[(size_t)i * n])));
    assert_true(hmax <= 1e-11 * kmax);
    for (int i = 0; i < n; i++) r->K[i] = r->K[(size_t)i * n] = 0.0;
    if (s->nr == 0)
        for (int i = 0; i < n; i++) r->D[i] = r->D[(size_t)i * n] = 0.0;
}

static void dense_free(dense_ref *r)
{
    free(r->M);
    free(r->D);
    free(r->K);
    free(r->B);
    free(r->C);
}

static double complex dense_G(const dense_ref *r, int in, int out, double f)
{
    int n = r->n;
    double w = 2.0 * PL_PI * f;
    double complex *A = malloc(sizeof(double complex) * (size_t)n * n), *x = malloc(sizeof(double complex) * (size_t)n);
    double *sc = malloc(sizeof(double) * (size_t)n);
    lapack_int *piv = malloc(sizeof(lapack_int) * (size_t)n);
    for (int i = 0; i < n; i++) { /* symmetric diagonal equilibration of the dense matrix */
        double d = fmax(fabs(r->K[i + (size_t)n * i]), w * w * fabs(r->M[i + (size_t)n * i]));
        sc[i] = d > 0 ? 1.0 / sqrt(d) : 1.0;
    }
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            size_t ij = (size_t)i + (size_t)n * j;
            A[ij] = (r->K[ij] + I * w * r->D[ij] - w * w * r->M[ij]) * sc[i] * sc[j];
        }
    for (int i = 0; i < n; i++) x[i] = r->B[i + (size_t)n * in] * sc[i];
    lapack_int info = LAPACKE_zgetrf(LAPACK_COL_MAJOR, n, n, (lapack_complex_double *)A, n, piv);
    assert_int_equal(info, 0);
    for (int i = 0; i < n; i++) x[i] = r->B[i + (size_t)n * in] * sc[i];
    LAPACKE_zgetrs(LAPACK_COL_MAJOR, 'N', n, 1, (lapack_complex_double *)A, n, piv, (lapack_complex_double *)x, n);
    for (int i = 0; i < n; i++) x[i] *= sc[i];
    /* two steps of refinement with the residual in long double from K, D, M separately, so that
     * the reference is accurate beyond cond * eps */
    double complex *res = malloc(sizeof(double complex) * (size_t)n);
    for (int it = 0; it < 2; it++) {
        long double wl = (long double)w;
        for (int i = 0; i < n; i++) {
            long double complex acc = 0.0L;
            for (int j = 0; j < n; j++) {
                size_t ij = (size_t)i + (size_t)n * j;
                acc += ((long double)r->K[ij] + I * wl * r->D[ij] - wl * wl * r->M[ij]) * (long double complex)x[j];
            }
            res[i] = (double complex)((long double)r->B[i + (size_t)n * in] - acc) * sc[i];
        }
        LAPACKE_zgetrs(LAPACK_COL_MAJOR, 'N', n, 1, (lapack_complex_double *)A, n, piv, (lapack_complex_double *)res, n);
        for (int i = 0; i < n; i++) x[i] += res[i] * sc[i];
    }
    free(res);
    double complex y = 0.0;
    for (int i = 0; i < n; i++) y += r->C[out + (size_t)r->ny * i] * x[i];
    free(A);
    free(x);
    free(sc);
    free(piv);
    return y;
}

/* Dense reference for any model in the paper's coordinates r = T z, condensed coordinates kept
 * (the augmented form, so that the reduced FEM is exact data and not a rounded K_red):
 * F_r = T^-T (K' + j w D - w^2 M) T^-1 formed densely in long double, LU in double, refined with
 * the long double residual. */
static double complex aug_G(const pl_system *s, int in, int out, double f)
{
    int n = s->nz, h = s->hub, k = s->k;
    long double w = 2.0L * (long double)PL_PI * f;
    long double complex g = 1.0L + I * w * s->beta_K;
    long double complex *A = calloc((size_t)n * n, sizeof *A), *col = calloc((size_t)n, sizeof *col);
    long double *zr = calloc((size_t)n, sizeof *zr);
    for (int i = 0; i < n; i++) zr[i] = (i == h) - (s->t ? s->t[i] : 0.0) * !(s->alg && s->alg[i]);
    for (int j = 0; j < n; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++) {
            int ai = s->alg && s->alg[i], aj = s->alg && s->alg[j];
            long double kij = PL_BAND_AT(&s->K, i, j), mij = PL_BAND_AT(&s->M0, i, j);
            A[i + (size_t)n * j] = ai ? kij : aj ? g * kij : -w * w * mij + g * kij;
        }
    for (int q = 0; q < s->nr; q++) /* modal damping j w U c U^T, dynamic rows and columns */
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++)
                if (!(s->alg && (s->alg[i] || s->alg[j])))
                    A[i + (size_t)n * j] += I * w * s->c[q] * s->U[(size_t)q * n + i] * s->U[(size_t)q * n + j];
    /* hub column and row: F z_rigid, whose stiffness part is exactly zero (a rigid rotation
     * stores no energy; the long double sum would leave 1e-19 |K| of rounding), so mass and
     * modal damping only; the matrices are symmetric */
    for (int i = 0; i < n; i++) {
        col[i] = 0;
        if (s->alg && s->alg[i]) continue;
        for (int j = i - k < 0 ? 0 : i - k; j <= i + k && j < n; j++)
            if (!(s->alg && s->alg[j])) col[i] += -w * w * (long double)PL_BAND_AT(&s->M0, i, j) * zr[j];
        for (int q = 0; q < s->nr; q++) {
            long double uz = 0;
            for (int j = 0; j < n; j++) uz += s->U[(size_t)q * n + j] * zr[j];
            col[i] += I * w * s->c[q] * s->U[(size_t)q * n + i] * uz;
        }
    }
    long double complex hh = 0;
    for (int i = 0; i < n; i++) hh += zr[i] * col[i];
    for (int i = 0; i < n; i++) A[i + (size_t)n * h] = A[h + (size_t)n * i] = col[i];
    A[h + (size_t)n * h] = hh;
    double complex *Ad = malloc(sizeof *Ad * (size_t)n * n), *x = calloc((size_t)n, sizeof *x), *r = calloc((size_t)n, sizeof *r);
    long double complex *b = calloc((size_t)n, sizeof *b);
    double *sc = malloc(sizeof(double) * (size_t)n);
    lapack_int *piv = malloc(sizeof(lapack_int) * (size_t)n);
    for (int i = 0; i < n; i++) {
        double d = cabsl(A[i + (size_t)n * i]);
        sc[i] = d > 0 ? 1.0 / sqrt(d) : 1.0;
    }
    for (size_t ij = 0; ij < (size_t)n * n; ij++) Ad[ij] = (double complex)A[ij] * sc[ij % n] * sc[ij / n];
    const pl_spvec *bin = &s->B[in];
    for (int t = 0; t < bin->n; t++) b[bin->idx[t]] = bin->val[t];
    long double complex bh = 0;
    for (int i = 0; i < n; i++) bh += zr[i] * b[i];
    b[h] = bh;
    assert_int_equal(LAPACKE_zgetrf(LAPACK_COL_MAJOR, n, n, (lapack_complex_double *)Ad, n, piv), 0);
    for (int it = 0; it < 10; it++) {
        for (int i = 0; i < n; i++) {
            long double complex acc = b[i];
            for (int j = 0; j < n; j++) acc -= A[i + (size_t)n * j] * (long double complex)x[j];
            r[i] = (double complex)acc * sc[i];
        }
        LAPACKE_zgetrs(LAPACK_COL_MAJOR, 'N', n, 1, (lapack_complex_double *)Ad, n, piv, (lapack_complex_double *)r, n);
        for (int i = 0; i < n; i++) x[i] += r[i] * sc[i];
    }
    long double complex y = 0;
    double *c = calloc((size_t)n, sizeof *c);
    pl_spvec_to_dense(&s->C[out], c, n);
    for (int j = 0; j < n; j++) {
        if (s->alg && s->alg[j]) continue;
        y += (j == h ? 0.0L : c[j]) * (long double complex)x[j];
    }
    long double complex ch = 0;
    for (int j = 0; j < n; j++) ch += (s->alg && s->alg[j]) ? 0 : c[j] * zr[j];
    y += ch * (long double complex)x[h];
    free(c);
    free(A);
    free(col);
    free(zr);
    free(Ad);
    free(x);
    free(r);
    free(b);
    free(sc);
    free(piv);
    return (double complex)y;
}

/* Structured FRF = dense complex solve, N = 20, 400 frequencies over 1e-1..1e13 Hz, every
 * model, every input and output. */
static void structured_equals_dense(void **state)
{
    (void)state;
    const int nf = 400;
    double f[400], re[400], im[400];
    int sing[400];
    logspace(1e-1, 1e13, nf, f);
    pl_model_kind kinds[3] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL, PL_MODEL_AMM};
    for (int m = 0; m < 3; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 20);
        dense_ref r;
        dense_init(&r, s);
        double worst_q = 0.0, worst_aug = 0.0;
        for (int in = 0; in < r.nu; in++)
            for (int out = 0; out < r.ny; out++) {
                pl_error e = {0};
                assert_int_equal(pl_freqresp(s, in, out, f, nf, re, im, sing, &e), PL_OK);
                for (int i = 0; i < nf; i++) {
                    assert_int_equal(sing[i], 0);
                    double complex g = re[i] + I * im[i], gd = dense_G(&r, in, out, f[i]);
                    double complex ga = kinds[m] == PL_MODEL_FEM ? aug_G(s, in, out, f[i]) : gd;
                    double eq = cabs(g - gd) / cabs(gd), ea = cabs(g - ga) / cabs(ga);
                    /* the reduced FEM's dense K_red and Bq (pl_system_dense) carry the rounding of
                     * the condensation, which shows up to 1e-7 on tiny responses near zeros
                     * (checked against exact rational arithmetic): the reduced FEM is compared
                     * with the dense augmented form, the others with both */
                    /* Above 1 kHz a response from one end of the beam to the other (a patch or
                     * tip load -> theta or root strain, torque -> a patch charge) is evanescent:
                     * a tiny difference of large parts in the paper's coordinates, so rounding
                     * the data (the hub coupling M z_rigid) to double moves it by up to 1e-8
                     * (1e-5 at 2e4 Hz for patch 4 -> theta; exact rational arithmetic on the exported
                     * data confirms): no double-precision reference can check them to 1e-10, so
                     * they are left out there; the local pairs (torque -> theta, strain; tip force
                     * -> tip) over the whole range and every pair below 1 kHz are held to 1e-10. */
                    int local = (in == PL_IN_TORQUE && (out == PL_OUT_THETA || out == PL_OUT_STRAIN)) ||
                                (in == pl_system_input_tipforce(s) && out == PL_OUT_TIP);
                    if (f[i] > 1e3 && !local) continue;
                    if (kinds[m] != PL_MODEL_FEM) worst_q = fmax(worst_q, eq);
                    worst_aug = fmax(worst_aug, ea);
                    if ((kinds[m] != PL_MODEL_FEM && eq > 1e-10) || ea > 1e-10)
                        fail_msg("model %d in %d out %d f %.6g: %.17g%+.17gi vs dense %.17g%+.17gi, augmented %.17g (rel %.3g, %.3g)",
                                 m, in, out, f[i], creal(g), cimag(g), creal(gd), cimag(gd), creal(ga), eq, ea);
                }
            }
        printf("model %d: worst relative difference to the dense solve in q %.3g, augmented %.3g\n", m, worst_q, worst_aug);
        dense_free(&r);
        pl_system_free(s);
    }
}

/* torque -> theta: |G| -> 1/(J_total w^2) at low frequency, with an error shrinking like f^2. */
static void rigid_body_limit(void **state)
{
    (void)state;
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 3; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 10);
        double J = s->d.J_total, e1 = 0, e2 = 0;
        for (int k = 0; k < 2; k++) {
            double f = k ? 0.01 : 0.1, w = 2 * PL_PI * f;
            double complex g = G1(s, PL_IN_TORQUE, PL_OUT_THETA, f);
            double rel = fabs(cabs(g) * J * w * w - 1.0);
            assert_true(creal(g) < 0.0);
            if (k) e2 = rel;
            else e1 = rel;
        }
        assert_true(e1 < 2e-3);
        assert_true(e2 < 2e-5);
        assert_rel(e1 / e2, 100.0, 0.01); /* the first correction is O(w^2) */
        /* and far above every resonance only the hub moves: |G| -> 1/(I_h w^2) (the FEM's first
         * element adds an O(rho_L h^3) consistent-mass inertia to the hub) */
        double f = 1e13, w = 2 * PL_PI * f;
        assert_rel(cabs(G1(s, PL_IN_TORQUE, PL_OUT_THETA, f)) * s->params.hub_inertia * w * w, 1.0, 1e-4);
        pl_system_free(s);
    }
}

/* AMM (5 modes), full and reduced FEM (10 elements) agree below the second resonance to 1e-3,
 * away from the first resonance and anti-resonance (where a frequency shift of 1e-5 changes G at
 * will); and the FEM converges to the AMM as N grows. */
static void models_agree(void **state)
{
    (void)state;
    pl_system *a = pl_test_build(NULL, PL_MODEL_AMM, 5), *r = pl_test_build(NULL, PL_MODEL_FEM, 10), *u = pl_test_build(NULL, PL_MODEL_FEM_FULL, 10);
    pl_mode_result mr;
    pl_error e = {0};
    assert_int_equal(pl_modes(a, 3, 0, &mr, &e), PL_OK);
    double f1 = mr.freq_hz[1], f2 = mr.freq_hz[2];
    pl_mode_result_free(&mr);
    assert_rel(f1, 3.386, 1e-3);
    int ins[3] = {PL_IN_TORQUE, 1, pl_system_input_tipforce(a)}, outs[3] = {PL_OUT_THETA, PL_OUT_TIP, PL_OUT_STRAIN};
    double f[60];
    logspace(0.1, 0.6 * f2, 60, f);
    int checked = 0;
    for (int ii = 0; ii < 3; ii++)
        for (int oo = 0; oo < 2; oo++)
            for (int i = 0; i < 60; i++) {
                if (fabs(f[i] / f1 - 1.0) < 0.05) continue;
                double complex ga = G1(a, ins[ii], outs[oo], f[i]), gr = G1(r, ins[ii], outs[oo], f[i]),
                               gu = G1(u, ins[ii], outs[oo], f[i]);
                double scale = fmax(cabs(ga), 1e-300);
                /* skip the neighbourhood of a zero of this transfer function */
                double complex gl = G1(a, ins[ii], outs[oo], f[i] * 0.97), gh = G1(a, ins[ii], outs[oo], f[i] * 1.03);
                if (creal(gl) * creal(gh) < 0 && cabs(ga) < 0.2 * fmax(cabs(gl), cabs(gh))) continue;
                /* a patch voltage loads the FEM through K^E^-1 (NOTES: it spreads over the element
                 * and converges with N), and the patch ends (0.25 m) fall inside elements at N = 10:
                 * 1e-2 there, 1e-3 for torque and tip force */
                double tol = ins[ii] == 1 ? 1e-2 : 1e-3;
                /* a tip force on 5 modes misses the static compliance of the higher modes
                 * (sum over i > 5 of psi_i(L)^2 / omega_i^2): 4e-3 at 8.6 Hz */
                if (ins[ii] == pl_system_input_tipforce(a) && outs[oo] == PL_OUT_TIP) tol = 1e-2;
                if (cabs(gr - ga) > tol * scale || cabs(gu - ga) > tol * scale)
                    fail_msg("in %d out %d f %.5g: amm %.9g fem %.9g full %.9g", ins[ii], outs[oo], f[i], creal(ga),
                             creal(gr), creal(gu));
                checked++;
            }
    assert_true(checked > 250);
    pl_system_free(r);
    pl_system_free(u);
    /* convergence: FEM N = 4, 8, 16 against the AMM with 30 modes, torque -> tip at 1 and 8 Hz */
    pl_system *ref = pl_test_build(NULL, PL_MODEL_AMM, 30);
    double prev = INFINITY;
    for (int N = 4; N <= 16; N *= 2) {
        pl_system *sN = pl_test_build(NULL, PL_MODEL_FEM, N);
        double err = 0.0;
        for (int k = 0; k < 2; k++) {
            double fk = k ? 8.0 : 1.0;
            double complex g0 = G1(ref, PL_IN_TORQUE, PL_OUT_TIP, fk), g = G1(sN, PL_IN_TORQUE, PL_OUT_TIP, fk);
            err = fmax(err, cabs(g - g0) / cabs(g0));
        }
        printf("N = %d: FEM vs AMM(30) relative difference %.3g\n", N, err);
        assert_true(err < prev / 4.0); /* at least second order in h */
        prev = err;
        pl_system_free(sN);
    }
    assert_true(prev < 1e-4);
    pl_system_free(ref);
    pl_system_free(a);
}

/* Full vs reduced FEM: identical to 1e-6 below 1e6 Hz; the full model has electrical
 * resonances between 1e9 and 1e13 Hz, the reduced none. */
static void full_vs_reduced(void **state)
{
    (void)state;
    pl_system *r = pl_test_build(NULL, PL_MODEL_FEM, 10), *u = pl_test_build(NULL, PL_MODEL_FEM_FULL, 10);
    enum { NF = 3000 };
    double *f = malloc(sizeof(double) * NF), *re = malloc(sizeof(double) * NF), *im = malloc(sizeof(double) * NF);
    int *sg = malloc(sizeof(int) * NF);
    logspace(0.1, 1e6, 200, f);
    int outs[3] = {PL_OUT_THETA, PL_OUT_TIP, PL_OUT_STRAIN};
    for (int in = 0; in < pl_system_ninputs(r); in++)
        for (int oo = 0; oo < 3; oo++)
            for (int i = 0; i < 200; i++) {
                double complex gr = G1(r, in, outs[oo], f[i]), gu = G1(u, in, outs[oo], f[i]);
                if (cabs(gr - gu) > 1e-6 * cabs(gr))
                    fail_msg("in %d out %d f %.6g: reduced %.12g full %.12g", in, outs[oo], f[i], creal(gr), creal(gu));
            }
    /* electrical band: count sign changes of the (real, undamped) response patch 1 -> strain */
    logspace(1e9, 1e13, NF, f);
    int counts[2] = {0, 0};
    pl_system *sys[2] = {r, u};
    for (int m = 0; m < 2; m++) {
        pl_error e = {0};
        assert_int_equal(pl_freqresp(sys[m], 1, PL_OUT_STRAIN, f, NF, re, im, sg, &e), PL_OK);
        for (int i = 1; i < NF; i++)
            if (!sg[i] && !sg[i - 1] && re[i] * re[i - 1] < 0) counts[m]++;
    }
    printf("sign changes in 1e9..1e13 Hz: reduced %d, full %d\n", counts[0], counts[1]);
    assert_int_equal(counts[0], 0);
    assert_true(counts[1] >= 2);
    /* and the full model's electrical modes lie in that band */
    pl_mode_result mr;
    pl_error e = {0};
    int nq = pl_system_ndof(u);
    assert_int_equal(pl_modes(u, nq, 0, &mr, &e), PL_OK);
    int nel = 0;
    for (int i = 0; i < mr.count; i++)
        if (mr.is_electrical[i]) {
            nel++;
            assert_true(mr.freq_hz[i] > 1e9 && mr.freq_hz[i] < 1e13);
        }
    assert_true(nel > 0);
    pl_mode_result_free(&mr);
    free(f);
    free(re);
    free(im);
    free(sg);
    pl_system_free(r);
    pl_system_free(u);
}

/* Collocated torque -> theta (undamped): real response, exactly one zero between consecutive
 * poles (the rigid pole at 0 included), so the phase stays in [-180, 0]. */
static void collocated_interlacing(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    for (int m = 0; m < 2; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 10);
        pl_mode_result mr;
        pl_error e = {0};
        assert_int_equal(pl_modes(s, 5, 0, &mr, &e), PL_OK);
        double lo = 0.01;
        for (int k = 1; k < mr.count; k++) {
            double hi = mr.freq_hz[k];
            enum { NP = 400 };
            double f[NP], re[NP], im[NP];
            int sg[NP];
            logspace(lo * (1 + 1e-7), hi * (1 - 1e-7), NP, f);
            assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_THETA, f, NP, re, im, sg, &e), PL_OK);
            int changes = 0;
            for (int i = 0; i < NP; i++) {
                assert_true(im[i] == 0.0);
                if (i && re[i] * re[i - 1] < 0) changes++;
            }
            if (!(re[0] < 0 && re[NP - 1] > 0)) /* -180 deg after a pole, 0 deg before the next */
                fail_msg("model %d between %.9g and %.9g Hz: G = %.6g ... %.6g", m, lo, hi, re[0], re[NP - 1]);
            assert_int_equal(changes, 1);
            lo = hi;
        }
        pl_mode_result_free(&mr);
        pl_system_free(s);
    }
    /* the CLI's unwrapped phase stays in [-180, 0] over 0.1 Hz .. 1 kHz */
    static char out[1 << 20];
    assert_int_equal(pl_test_cli("bode --model amm --modes 8 --input torque --output theta --fmax 1e3 --points 1500", out,
                                 sizeof out, NULL, 0),
                     0);
    char *line = strchr(out, '\n');
    int rows = 0;
    while (line && line[1]) {
        double fq, db, ph;
        assert_int_equal(sscanf(line + 1, "%lf,%lf,%lf", &fq, &db, &ph), 3);
        assert_true(ph >= -180.0 && ph <= 0.0);
        rows++;
        line = strchr(line + 1, '\n');
    }
    assert_int_equal(rows, 1500);
}

/* An exact undamped resonance is reported singular (NaN); 1e-6 away it is a large finite value
 * that equals the dense solve. AMM with one mode: det(K - w^2 M) = 0 in closed form. */
static void singular_resonance(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 1);
    dense_ref r;
    dense_init(&r, s);
    double J = r.M[0], mm = r.M[1], m11 = r.M[3], k11 = r.K[3];
    double w2 = J * k11 / (J * m11 - mm * mm); /* -w^2 J (k11 - w^2 m11) - w^4 mm^2 = 0 */
    double fr = sqrt(w2) / (2 * PL_PI);
    double f[3] = {fr, fr * (1 + 1e-6), 2.0}, re[3], im[3];
    int sg[3];
    pl_error e = {0};
    assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_TIP, f, 3, re, im, sg, &e), PL_OK);
    assert_int_equal(sg[0], 1);
    assert_true(isnan(re[0]) && isnan(im[0]));
    assert_int_equal(sg[1], 0);
    double complex gd = dense_G(&r, PL_IN_TORQUE, PL_OUT_TIP, f[1]);
    assert_true(cabs(gd) > 1e3 * cabs(dense_G(&r, PL_IN_TORQUE, PL_OUT_TIP, 2.0)));
    assert_rel(re[1], creal(gd), 1e-7);
    assert_int_equal(sg[2], 0);
    /* bad arguments */
    assert_int_equal(pl_freqresp(s, 99, 0, f, 1, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "input"));
    double bad = -1.0;
    assert_int_equal(pl_freqresp(s, 0, 0, &bad, 1, re, im, sg, &e), PL_E_INVALID);
    dense_free(&r);
    pl_system_free(s);
}

/* Damping: stiffness-proportional (beta_K) and modal (rank nr, by Woodbury) against the dense
 * solve with the D that pl_system_dense forms. */
static void damped_equals_dense(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 2; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 12);
        s->beta_K = 1e-4;
        /* two modal damping vectors (orthogonal to nothing in particular: the algebra is checked) */
        s->nr = 2;
        s->U = pl_dalloc((size_t)s->nz * 2, NULL);
        s->c = pl_dalloc(2, NULL);
        for (int i = 0; i < s->nz; i++) {
            if (s->alg && s->alg[i]) continue;
            s->U[i] = sin(0.3 * i + 0.1) * 1e-2;
            s->U[s->nz + i] = cos(0.7 * i) * 1e-2;
        }
        s->c[0] = 3.0;
        s->c[1] = 0.5;
        dense_ref r;
        dense_init(&r, s);
        double f[120];
        logspace(0.1, 1e7, 120, f);
        for (int i = 0; i < 120; i++) {
            double complex g = G1(s, PL_IN_TORQUE, PL_OUT_TIP, f[i]), gd = dense_G(&r, PL_IN_TORQUE, PL_OUT_TIP, f[i]);
            assert_true(cimag(g) != 0.0);
            if (cabs(g - gd) > 1e-9 * cabs(gd)) fail_msg("f %.6g: %.12g%+.12gi vs %.12g%+.12gi", f[i], creal(g), cimag(g), creal(gd), cimag(gd));
        }
        dense_free(&r);
        pl_system_free(s);
    }
}

/* bode CLI: columns, the rigid-body magnitude, summary of resonances near pl_modes. */
static void bode_cli(void **state)
{
    (void)state;
    static char out[1 << 16], err[4096];
    assert_int_equal(pl_test_cli("bode --model fem --elements 10 --input torque --output theta --points 3 --fmin 0.01 --fmax 0.1",
                                 out, sizeof out, err, sizeof err),
                     0);
    assert_non_null(strstr(out, "f_Hz,mag_dB,phase_deg,re,im\n"));
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 10);
    double db;
    char *l = strchr(out, '\n') + 1;
    assert_int_equal(sscanf(l, "%*[^,],%lf", &db), 1);
    double w = 2 * PL_PI * 0.01;
    assert_rel(db, 20 * log10(1.0 / (s->d.J_total * w * w)), 1e-5);
    pl_mode_result mr;
    pl_error e = {0};
    /* the exact PDE on a grid ending exactly at its first elastic frequency: that point is
     * written as nan with a note, the others computed, exit 0 (as for the finite models) */
    {
        pl_params p;
        pl_params_default(&p);
        double om[2];
        assert_int_equal(pl_pde_frequencies(&p, 2, om, &e), PL_OK);
        char cmd[256];
        snprintf(cmd, sizeof cmd, "bode --model pde --input torque --output theta --fmin 3 --fmax %.17g --points 3",
                 om[1] / (2 * PL_PI));
        assert_int_equal(pl_test_cli(cmd, out, sizeof out, err, sizeof err), 0);
        assert_non_null(strstr(out, ",nan,nan,nan,nan\n"));
        assert_non_null(strstr(err, "is an undamped resonance"));
        assert_null(strstr(out, "3,nan"));
    }
    assert_int_equal(pl_modes(s, 4, 0, &mr, &e), PL_OK);
    assert_int_equal(pl_test_cli("bode --model fem --elements 10 --input torque --output theta --fmin 1 --fmax 60 --points 2000 --summary",
                                 out, sizeof out, err, sizeof err),
                     0);
    char *p = strstr(out, "resonances_Hz");
    assert_non_null(p);
    double r1, r2, r3;
    assert_int_equal(sscanf(p, "resonances_Hz %lf %lf %lf", &r1, &r2, &r3), 3);
    assert_rel(r1, mr.freq_hz[1], 1e-3);
    assert_rel(r2, mr.freq_hz[2], 1e-3);
    assert_rel(r3, mr.freq_hz[3], 1e-3);
    assert_non_null(strstr(out, "antiresonances_Hz"));
    pl_mode_result_free(&mr);
    pl_system_free(s);
    /* usage errors name the option */
    assert_int_equal(pl_test_cli("bode --model amm --input nope --output theta", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--input"));
    assert_int_equal(pl_test_cli("bode --model fem --input torque --output voltage:1", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "patch 1 is an actuator"));
    assert_int_equal(pl_test_cli("bode --model amm --input torque --output theta --fmin 10 --fmax 1", out, sizeof out, err, sizeof err), 2);
    /* JSON parses and carries the points */
    assert_int_equal(pl_test_cli("bode --model fem-full --elements 4 --input patch:1 --output charge:1 --points 5 --json", out,
                                 sizeof out, err, sizeof err),
                     0);
    assert_non_null(strstr(out, "\"points\""));
    assert_non_null(strstr(out, "\"resonances_Hz\""));
}

/* MIMO: every pair of one pass equals pl_freqresp of that pair alone, bit for bit, in the layout
 * [point][output][input], with inputs and outputs in any order and repeated; on undamped,
 * stiffness- and modal-damped models, up to frequencies where the z band is solved, and at an
 * exact resonance (the AMM's is singular: NaN in every pair). */
static void mimo_equals_pairs(void **state)
{
    (void)state;
    struct {
        pl_model_kind kind;
        int size;
        double beta, zeta;
        int modes;
    } cases[] = {{PL_MODEL_AMM, 6, 0, 0, 0},      {PL_MODEL_FEM, 12, 0, 0, 0},    {PL_MODEL_FEM, 12, 1e-4, 0.02, 3},
                 {PL_MODEL_FEM_FULL, 6, 0, 0, 0}, {PL_MODEL_FEM_FULL, 6, 2e-5, 0, 0}};
    enum { NF = 64 };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pl_system *s = pl_test_build(NULL, cases[c].kind, cases[c].size);
        pl_error e = {0};
        s = pl_test_damped(s, cases[c].beta, cases[c].zeta, cases[c].modes);
        pl_mode_result mr;
        assert_int_equal(pl_modes(s, 3, 0, &mr, &e), PL_OK);
        double f[NF + 1];
        logspace(0.1, 1e12, NF, f);
        f[NF] = mr.freq_hz[2]; /* an exact undamped resonance when undamped */
        pl_mode_result_free(&mr);
        int n = NF + 1, nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
        int ni = nu + 1, no = ny + 1, in[16], out[16];
        for (int j = 0; j < nu; j++) in[j] = nu - 1 - j; /* reversed, then input 0 again */
        in[nu] = 0;
        for (int k = 0; k < ny; k++) out[k] = (k + 1) % ny;
        out[ny] = out[0];
        size_t m = (size_t)n * ni * no;
        double *re = malloc(sizeof(double) * m), *im = malloc(sizeof(double) * m), r1[NF + 1], i1[NF + 1];
        int sg[NF + 1], s1[NF + 1];
        assert_int_equal(pl_freqresp_mimo(s, in, ni, out, no, f, n, re, im, sg, &e), PL_OK);
        int undamped = cases[c].beta == 0.0 && cases[c].zeta == 0.0;
        for (int j = 0; j < ni; j++)
            for (int k = 0; k < no; k++) {
                assert_int_equal(pl_freqresp(s, in[j], out[k], f, n, r1, i1, s1, &e), PL_OK);
                for (int p = 0; p < n; p++) {
                    size_t at = ((size_t)p * no + k) * ni + j;
                    if (memcmp(&re[at], &r1[p], sizeof(double)) || memcmp(&im[at], &i1[p], sizeof(double)))
                        fail_msg("case %zu input %d output %d f %.17g: %.17g%+.17gi vs %.17g%+.17gi", c, in[j], out[k], f[p],
                                 re[at], im[at], r1[p], i1[p]);
                    assert_int_equal(sg[p], s1[p]);
                }
            }
        assert_true(sg[NF] == 0 || undamped); /* the rounded FEM frequency may miss the exact pole */
        if (cases[c].kind == PL_MODEL_AMM) assert_int_equal(sg[NF], 1);
        for (int p = 0; p < NF; p++) assert_int_equal(sg[p], 0);
        /* without a flag array the singular point is an error naming it, after every point */
        if (sg[NF]) {
            assert_int_equal(pl_freqresp_mimo(s, in, ni, out, no, f, n, re, im, NULL, &e), PL_E_NUMERIC);
            assert_non_null(strstr(e.message, "exact undamped resonance"));
        }
        free(re);
        free(im);
        pl_system_free(s);
    }
}

/* Bad arguments of the MIMO response: one-line messages naming what is wrong. */
static void mimo_bad_input(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    int in[2] = {0, 1}, out[2] = {0, 1}, bad_in[1] = {99}, bad_out[1] = {-1}, sg[2];
    double f[2] = {1.0, 2.0}, re[8], im[8], fnan[1] = {NAN}, fneg[1] = {-1.0};
    pl_error e = {0};
    assert_int_equal(pl_freqresp_mimo(NULL, in, 2, out, 2, f, 2, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "no system"));
    assert_int_equal(pl_freqresp_mimo(s, NULL, 2, out, 2, f, 2, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "input count"));
    assert_int_equal(pl_freqresp_mimo(s, in, 0, out, 2, f, 2, re, im, sg, &e), PL_E_INVALID);
    assert_int_equal(pl_freqresp_mimo(s, in, 2, out, 0, f, 2, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "output count"));
    assert_int_equal(pl_freqresp_mimo(s, bad_in, 1, out, 2, f, 2, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "input 0 = 99: out of range"));
    assert_int_equal(pl_freqresp_mimo(s, in, 2, bad_out, 1, f, 2, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "output 0 = -1: out of range"));
    assert_int_equal(pl_freqresp_mimo(s, in, 2, out, 2, f, 0, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "frequency count = 0"));
    assert_int_equal(pl_freqresp_mimo(s, in, 2, out, 2, NULL, 2, re, im, sg, &e), PL_E_INVALID);
    assert_int_equal(pl_freqresp_mimo(s, in, 2, out, 2, f, 2, NULL, im, sg, &e), PL_E_INVALID);
    assert_int_equal(pl_freqresp_mimo(s, in, 2, out, 2, fnan, 1, re, im, sg, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "frequency 0 = nan Hz"));
    assert_int_equal(pl_freqresp_mimo(s, in, 2, out, 2, fneg, 1, re, im, sg, &e), PL_E_INVALID);
    assert_null(strchr(e.message, '\n'));
    pl_system_free(s);
}

/* At an exact antiresonance of theta/torque (a clamped-beam frequency, pl_zeros) the elastic
 * block of the bordered solve is singular while F is not: the point is solved on the whole
 * band, |G| is tiny and equals the dense solve, and the MIMO pass gives the same bits. */
static void exact_antiresonance(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    for (int m = 0; m < 2; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 10);
        pl_error e = {0};
        pl_zero_result z;
        assert_int_equal(pl_zeros(s, PL_IN_TORQUE, PL_OUT_THETA, &z, &e), PL_OK);
        dense_ref r;
        dense_init(&r, s);
        for (int k = 0; k < 6; k += 2) {
            assert_true(z.re[k] == 0.0 && z.im[k] > 0.0);
            double f[2] = {z.im[k] / (2 * PL_PI), z.im[k] * 1.01 / (2 * PL_PI)}, re[2], im[2], rm[6], imm[6];
            int sg[2];
            assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_THETA, f, 2, re, im, sg, &e), PL_OK);
            assert_int_equal(sg[0], 0);
            double g1 = hypot(re[1], im[1]);
            assert_true(hypot(re[0], im[0]) <= 1e-10 * g1);
            double complex gd = dense_G(&r, PL_IN_TORQUE, PL_OUT_THETA, f[0]);
            if (!(cabs(re[0] + I * im[0] - gd) <= 1e-9 * g1)) /* the dense data: its own rounding */
                fail_msg("model %d zero %d: %.6g%+.6gi dense %.6g%+.6gi, |G| 1%% away %.6g", m, k, re[0], im[0], creal(gd), cimag(gd), g1);
            int in[1] = {PL_IN_TORQUE}, out[3] = {PL_OUT_TIP, PL_OUT_THETA, PL_OUT_STRAIN};
            assert_int_equal(pl_freqresp_mimo(s, in, 1, out, 3, f, 2, rm, imm, sg, &e), PL_OK);
            assert_memory_equal(&rm[1], &re[0], sizeof(double));
            assert_memory_equal(&rm[4], &re[1], sizeof(double));
        }
        dense_free(&r);
        pl_zero_result_free(&z);
        pl_system_free(s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(structured_equals_dense), cmocka_unit_test(rigid_body_limit),
        cmocka_unit_test(models_agree),            cmocka_unit_test(full_vs_reduced),
        cmocka_unit_test(collocated_interlacing),  cmocka_unit_test(singular_resonance),
        cmocka_unit_test(damped_equals_dense),     cmocka_unit_test(bode_cli),
        cmocka_unit_test(mimo_equals_pairs),       cmocka_unit_test(mimo_bad_input),
        cmocka_unit_test(exact_antiresonance),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
