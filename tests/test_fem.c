/* The finite-element model: Appendix entries, Tables 2 and 3, structure of M and K, symmetry of
 * the dense M, D, K, the critical coupling, the banded storage against a dense assembly in the
 * paper's coordinates, Property 2, convergence of the natural frequencies, memory refusal and
 * `piezolink eig`. */
#include "support.h"
#include "system.h"

#include <cjson/cJSON.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- independent references: Gauss-Legendre by Golub-Welsch, shape functions of eqs. 79-81 -- */

#define PI 3.14159265358979323846
#define NG 10
static double gx[NG], gw[NG];

static void gauss_init(void)
{
    double d[NG] = {0}, e[NG], z[NG * NG];
    for (int i = 0; i < NG - 1; i++) e[i] = (i + 1.0) / sqrt(4.0 * (i + 1.0) * (i + 1.0) - 1.0);
    assert_int_equal(LAPACKE_dstev(LAPACK_COL_MAJOR, 'V', NG, d, e, z, NG), 0);
    for (int i = 0; i < NG; i++) {
        gx[i] = d[i];
        gw[i] = 2.0 * z[(size_t)i * NG] * z[(size_t)i * NG];
    }
}

/* Quadrature point q of [lo, hi]: returns the weight, sets *x. */
static double gpoint(double lo, double hi, int q, double *x)
{
    *x = 0.5 * (lo + hi) + 0.5 * (hi - lo) * gx[q];
    return 0.5 * (hi - lo) * gw[q];
}

static void shape_w(double x, double h, double P[4]) /* P_w, eq. 79 */
{
    P[0] = 1 - 3 * x * x / (h * h) + 2 * x * x * x / (h * h * h);
    P[1] = x - 2 * x * x / h + x * x * x / (h * h);
    P[2] = 3 * x * x / (h * h) - 2 * x * x * x / (h * h * h);
    P[3] = -x * x / h + x * x * x / (h * h);
}
static void shape_s(double x, double h, double P[5]) /* P_s (strain vector, first entry theta) */
{
    P[0] = 0;
    P[1] = -6 / (h * h) + 12 * x / (h * h * h);
    P[2] = -4 / h + 6 * x / (h * h);
    P[3] = 6 / (h * h) - 12 * x / (h * h * h);
    P[4] = -2 / h + 6 * x / (h * h);
}
static void shape_d(double x, double h, double P[2]) /* P_D, eq. 80 */
{
    P[0] = 1 - x / h;
    P[1] = x / h;
}
static void shape_h(double x, double h, double P[2]) /* P_H, eq. 81 */
{
    P[0] = -x + x * x / (2 * h);
    P[1] = -x * x / (2 * h);
}

/* Consistent mass int P_w P_w^T over [0, h] by quadrature (4x4 row-major). */
static void quad_mass(double h, double m[16])
{
    memset(m, 0, 16 * sizeof(double));
    for (int q = 0; q < NG; q++) {
        double x, P[4], w = gpoint(0, h, q, &x);
        shape_w(x, h, P);
        for (int a = 0; a < 16; a++) m[a] += w * P[a / 4] * P[a % 4];
    }
}

static double maxabs(const double *a, int n)
{
    double m = 0;
    for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i]));
    return m;
}

static unsigned long long rng = 88172645463325252ull;
static double urand(void) /* uniform in (-1, 1) */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return 2.0 * ((double)(rng >> 11) / 9007199254740992.0) - 1.0;
}

/* ---- helpers ----------------------------------------------------------------------------- */

static pl_system *build(pl_model_kind kind, int N, double h12, double m3)
{
    pl_params p;
    pl_params_default(&p);
    p.h12 = h12;
    p.tip_mass = m3;
    return pl_test_build(&p, kind, N);
}

/* Sorted eigenvalues of a dense symmetric matrix (copied). */
static void sym_eig(int n, const double *A, double *ev)
{
    double *a = malloc(sizeof(double) * (size_t)n * (size_t)n);
    memcpy(a, A, sizeof(double) * (size_t)n * (size_t)n);
    assert_int_equal(LAPACKE_dsyev(LAPACK_COL_MAJOR, 'N', 'U', n, a, n, ev), 0);
    free(a);
}

static int qindex(const pl_system *s, const char *name)
{
    for (int i = 0; i < pl_system_ndof(s); i++)
        if (!strcmp(pl_system_dof_name(s, i, (char[PL_NAME_LEN]){0}), name)) return i;
    return -1;
}

/* Cholesky (dpbtrf) of the band A restricted to the rows with keep[i] (identity elsewhere);
 * returns LAPACK's info (0: positive definite). */
static int band_cholesky(const pl_band *A, const unsigned char *keep)
{
    int n = A->n, k = A->k;
    double *ab = calloc((size_t)(k + 1) * (size_t)n, sizeof(double));
    for (int j = 0; j < n; j++)
        for (int i = j; i <= j + k && i < n; i++) {
            double v = (keep[i] && keep[j]) ? PL_BAND_AT(A, i, j) : (i == j ? 1.0 : 0.0);
            ab[(size_t)(i - j) + (size_t)(k + 1) * (size_t)j] = v;
        }
    int info = LAPACKE_dpbtrf(LAPACK_COL_MAJOR, 'L', n, k, ab, k + 1);
    free(ab);
    return info;
}

/* Asymmetry max |A_ij - A_ji| / max |A| of a dense n x n matrix; 0 for A = 0. The largest
 * off-diagonal magnitude relative to max |A| goes to *offdiag (NULL: not wanted), so that a
 * caller can tell a symmetric matrix from a diagonal or zero one, which would pass trivially. */
static double dense_asymmetry(int n, const double *A, double *offdiag)
{
    double worst = 0, big = maxabs(A, n * n), off = 0;
    for (int j = 0; j < n; j++)
        for (int i = j + 1; i < n; i++) {
            double a = A[i + (size_t)n * j], b = A[j + (size_t)n * i];
            worst = fmax(worst, fabs(a - b));
            off = fmax(off, fmax(fabs(a), fabs(b)));
            if (a != a || b != b) worst = INFINITY; /* NaN fails the check */
        }
    if (offdiag) *offdiag = big > 0 ? off / big : 0.0;
    return big > 0 ? worst / big : worst;
}

/* ---- Appendix entries against numerical integration -------------------------------------- */

static void appendix_entries(void **state)
{
    (void)state;
    const int ii[3] = {1, 3, 7};
    const double hh[3] = {1.0, 0.37, 0.05};
    for (int c = 0; c < 3; c++) {
        int i = ii[c];
        double h = hh[c], X0 = (i - 1) * h;
        double al[4] = {0.3 * h, -0.7, 0.2 * h, 1.1};
        double NM[25], NE[4], PM[25], PE[4], PC[10];
        pl_fem_element(i, h, al, NM, NE, PM, PE, PC);
        double rNM[25] = {0}, rNE[4] = {0}, rPM[25] = {0}, rPE[4] = {0}, rPC[10] = {0};
        for (int q = 0; q < NG; q++) {
            double x, Pw[4], Ps[5], Pd[2], Ph[2], w = gpoint(0, h, q, &x);
            shape_w(x, h, Pw);
            shape_s(x, h, Ps);
            shape_d(x, h, Pd);
            shape_h(x, h, Ph);
            double X = X0 + x, wv = 0;
            for (int a = 0; a < 4; a++) wv += Pw[a] * al[a];
            /* a_i^T a_i of eq. 82: [[w^2 + X^2, X P_w^T], [X P_w, P_w P_w^T]] */
            double col[5] = {0, Pw[0], Pw[1], Pw[2], Pw[3]};
            rNM[0] += w * (X * X + wv * wv);
            for (int a = 1; a < 5; a++) {
                rNM[a] += w * X * col[a];
                rNM[5 * a] += w * X * col[a];
                for (int b = 1; b < 5; b++) rNM[5 * a + b] += w * col[a] * col[b];
            }
            for (int a = 0; a < 2; a++)
                for (int b = 0; b < 2; b++) {
                    rNE[2 * a + b] += w * Ph[a] * Ph[b];
                    rPE[2 * a + b] += w * Pd[a] * Pd[b];
                }
            for (int a = 0; a < 5; a++) {
                for (int b = 0; b < 5; b++) rPM[5 * a + b] += w * Ps[a] * Ps[b];
                for (int b = 0; b < 2; b++) rPC[5 * b + a] += w * Pd[b] * Ps[a];
            }
        }
        struct { const double *got, *ref; int n; } m[5] = {
            {NM, rNM, 25}, {NE, rNE, 4}, {PM, rPM, 25}, {PE, rPE, 4}, {PC, rPC, 10}};
        for (int k = 0; k < 5; k++) {
            double scale = maxabs(m[k].ref, m[k].n);
            for (int a = 0; a < m[k].n; a++) assert_rel_floor(m[k].got[a], m[k].ref[a], 1e-12, scale);
        }
        /* a few printed closed forms, as a guard against a wrong quadrature */
        assert_rel(NM[1], (i / 2.0 - 7.0 / 20.0) * h * h, 1e-13);
        assert_rel(PC[1], -1.0 / h, 1e-13);
        assert_rel(NE[0], 2.0 / 15.0 * h * h * h, 1e-13);
    }
}

/* ---- Tables 2 and 3 ----------------------------------------------------------------------- */

/* The computed value shows the printed one to every printed digit: rounding (|c - p| <= ulp/2)
 * or, where the paper truncates, truncation toward zero. */
static void assert_printed(double computed, double printed, double ulp, int truncated)
{
    double diff = computed - printed;
    int ok = truncated ? (fabs(computed) >= fabs(printed) && fabs(diff) < ulp) : fabs(diff) <= 0.5 * ulp;
    if (!ok) {
        print_error("computed %.10g does not print as %.10g (last digit %g, %s)\n", computed, printed,
                    ulp, truncated ? "truncated" : "rounded");
        fail();
    }
}

/* Nonzero eigenvalues (sorted) of the dense K in the paper's coordinates; the one rigid-body
 * eigenvalue (smallest magnitude) is checked to be zero and dropped. Returns the count. */
static int stiffness_eigs(const pl_system *s, double *out)
{
    int n = pl_system_ndof(s);
    double *K = calloc((size_t)n * (size_t)n, sizeof(double)), ev[16];
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, 16, NULL, NULL, K, NULL, NULL, &e), PL_OK);
    /* K e_theta = 0 exactly in the paper's coordinates (rigid rotation) */
    for (int i = 0; i < n; i++) assert_true(fabs(K[i]) <= 1e-12 * maxabs(K, n * n));
    sym_eig(n, K, ev);
    int r = 0;
    for (int i = 1; i < n; i++)
        if (fabs(ev[i]) < fabs(ev[r])) r = i;
    double top = fmax(fabs(ev[0]), fabs(ev[n - 1]));
    if (!(fabs(ev[r]) <= 1e-12 * top)) fail_msg("rigid eigenvalue %g (largest magnitude %g)", ev[r], top);
    int m = 0;
    for (int i = 0; i < n; i++)
        if (i != r) out[m++] = ev[i];
    free(K);
    return m;
}

static void tables_2_and_3(void **state)
{
    (void)state;
    struct { double h12, k_full[4], ulp_full[4], k_red[2], ulp_red[2]; } t[4] = {
        {1e9, {1.7669, 34.0678, 0.8e8, 2.4e8}, {1e-4, 1e-4, 1e7, 1e7}, {1.7669, 34.0678}, {1e-4, 1e-4}},
        {1e10, {1.7408, 33.5658, 0.8e8, 2.4e8}, {1e-4, 1e-4, 1e7, 1e7}, {1.7408, 33.5658}, {1e-4, 1e-4}},
        {1e11, {-16.631, -0.8625, 0.8e8, 2.4e8}, {1e-3, 1e-4, 1e7, 1e7}, {-16.631, -0.8625}, {1e-3, 1e-4}},
        /* 1e12: the paper prints -261.119 in both tables; the computed value is -261.198 (see
         * the closed form below), pinned here instead. -5035.97 is -5035.9786 truncated. */
        {1e12, {-5035.97, -261.198, 0.8e8, 2.4e8}, {1e-2, 1e-3, 1e7, 1e7}, {-5036.29, -261.199}, {1e-2, 1e-3}},
    };
    for (int c = 0; c < 4; c++) {
        double ev[16];
        pl_system *s = build(PL_MODEL_FEM_FULL, 1, t[c].h12, 0.0);
        assert_int_equal(pl_system_ndof(s), 5);
        assert_int_equal(stiffness_eigs(s, ev), 4);
        for (int k = 0; k < 4; k++)
            assert_printed(ev[k], t[c].k_full[k], t[c].ulp_full[k], c == 3 && k == 0);
        if (c == 3) assert_true(fabs(ev[1] - (-261.119)) > 0.05); /* the misprint */
        pl_system_free(s);

        s = build(PL_MODEL_FEM, 1, t[c].h12, 0.0);
        assert_int_equal(pl_system_ndof(s), 3);
        assert_int_equal(stiffness_eigs(s, ev), 2);
        for (int k = 0; k < 2; k++) assert_printed(ev[k], t[c].k_red[k], t[c].ulp_red[k], 0);
        /* one element: the Schur complement is exactly EI* P^M, eigenvalues EI* (8 -/+ sqrt 52) */
        double EI = s->d.EI_eff;
        double lo = EI * (8 - sqrt(52.0)), hi = EI * (8 + sqrt(52.0));
        assert_rel(ev[0], EI > 0 ? lo : hi, 1e-12);
        assert_rel(ev[1], EI > 0 ? hi : lo, 1e-12);
        pl_system_free(s);
    }
}

/* ---- structure: symmetry, definiteness, critical coupling ---------------------------------- */

static void symmetric_definite(void **state)
{
    (void)state;
    const int Ns[3] = {1, 10, 1000};
    for (int c = 0; c < 3; c++)
        for (int kind = PL_MODEL_FEM; kind <= PL_MODEL_FEM_FULL; kind++) {
            pl_system *s = build((pl_model_kind)kind, Ns[c], 1e9, 0.05);
            int nz = s->nz;
            unsigned char *keep = malloc((size_t)nz), *mech = malloc((size_t)nz), *elec = malloc((size_t)nz);
            for (int i = 0; i < nz; i++) {
                keep[i] = !(s->alg && s->alg[i]);
                elec[i] = s->dof_elec[i];
                mech[i] = !elec[i] && i != 0; /* clamped elastic coordinates */
            }
            assert_int_equal(s->G.k, 4); /* G couples the [v, phi] of an element's two nodes */
            assert_int_equal(band_cholesky(&s->M0, keep), 0);  /* M positive definite (dynamic) */
            assert_int_equal(band_cholesky(&s->G, mech), 0);   /* N_11 term: w^T G w > 0 */
            assert_int_equal(band_cholesky(&s->K, elec), 0);   /* K^E positive definite */
            assert_int_equal(band_cholesky(&s->K, mech), 0);   /* K^M clamped: positive definite */
            /* K^M's null space is the rigid rotation: y = x theta, psi = theta */
            double *z = calloc((size_t)nz, sizeof(double)), *f = calloc((size_t)nz, sizeof(double));
            z[0] = 1.0;
            for (int n = 1; n <= Ns[c]; n++) {
                z[3 * n - 1] = -s->t[3 * n - 1];
                z[3 * n] = 1.0;
            }
            pl_band_gemv(&s->K, z, f);
            double big = maxabs(s->K.a, (int)pl_band_size(&s->K));
            for (int i = 0; i < nz; i++)
                if (!elec[i]) assert_true(fabs(f[i]) <= 1e-12 * big);
            free(z);
            free(f);
            free(keep);
            free(mech);
            free(elec);
            pl_system_free(s);
        }
}

/* The dense M, D, K of pl_system_dense in the paper's coordinates q are symmetric to rounding:
 * they are T^-T A T^-1 of the symmetric band A = M0, D, K (K condensed for the reduced model),
 * formed column by column through the coordinate maps, so an error in q_to_z or force_to_q
 * (a T^-1 on one side only), in the condensation or in the modal damping shows up here. Both
 * FEM kinds, the root-integrated field, with and without tip mass, in the harmonic (h12 = 1e9)
 * and divergent (1e11) cases, undamped (D = 0 exactly) and damped (beta = 1e-4 s, zeta = 0.02 on
 * up to 3 elastic modes). */
static void dense_symmetric(void **state)
{
    (void)state;
    const int Ns[4] = {1, 2, 7, 30};
    const double m3s[2] = {0.0, 0.05}, h12s[2] = {1e9, 1e11};
    for (int kind = 0; kind < 3; kind++)
        for (int c = 0; c < 4; c++)
            for (int t = 0; t < 2; t++)
                for (int h = 0; h < 2; h++)
                    for (int damped = 0; damped <= (h == 0); damped++) {
                        pl_params p;
                        pl_params_default(&p);
                        p.tip_mass = m3s[t];
                        p.h12 = h12s[h];
                        pl_model_options o = {.kind = kind == 0 ? PL_MODEL_FEM : PL_MODEL_FEM_FULL,
                                              .size = Ns[c],
                                              .magnetic = kind == 2 ? PL_MAGNETIC_ROOT : PL_MAGNETIC_ELEMENT};
                        /* elastic mechanical modes (v, phi at N nodes), at most 3 damped */
                        int nm = 2 * Ns[c] < 3 ? 2 * Ns[c] : 3;
                        if (damped) o.damping = (pl_damping){.beta = 1e-4, .zeta = 0.02, .n_modes = nm};
                        pl_system *s = NULL;
                        pl_error e = {0};
                        if (pl_system_build(&p, &o, &s, &e)) fail_msg("build: %s", e.message);
                        int n = pl_system_ndof(s);
                        size_t nn = (size_t)n * (size_t)n;
                        double *M = malloc(3 * nn * sizeof(double)), *D = M + nn, *K = D + nn;
                        assert_int_equal(pl_system_dense(s, n, M, D, K, NULL, NULL, &e), PL_OK);
                        double *A[3] = {M, D, K}, off;
                        const char *name[3] = {"M", "D", "K"};
                        for (int m = 0; m < 3; m++) {
                            double asym = dense_asymmetry(n, A[m], &off);
                            if (!(asym <= 1e-14))
                                fail_msg("%s of kind %d, N = %d, m3 = %g, h12 = %g, damped %d: "
                                         "asymmetry %.3g max|A|", name[m], kind, Ns[c], m3s[t],
                                         h12s[h], damped, asym);
                            /* not trivially symmetric: coupled off the diagonal (D only damped) */
                            if (m != 1 || damped) assert_true(off > 1e-6);
                            else assert_true(maxabs(D, n * n) == 0.0);
                        }
                        free(M);
                        pl_system_free(s);
                    }
}

static void critical_coupling(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    const int Ns[3] = {1, 10, 1000};
    for (int c = 0; c < 3; c++)
        for (int side = -1; side <= 1; side += 2) {
            double h12 = d.h12_critical * (1.0 + side * 1e-3);
            pl_system *s = build(PL_MODEL_FEM, Ns[c], h12, 0.0);
            assert_int_equal(s->d.stability_case, side < 0 ? 1 : 2);
            /* by the inertia of the Schur complement (K^E > 0), K_red without theta is positive
             * definite exactly when the whole band without theta is */
            int nz = s->nz;
            unsigned char *keep = malloc((size_t)nz);
            for (int i = 0; i < nz; i++) keep[i] = i != 0;
            int info = band_cholesky(&s->K, keep);
            if (side < 0) assert_int_equal(info, 0);
            else assert_true(info > 0);
            /* witness: w = x^2/2 (clamped, w'' = 1 reproduced exactly): x^T K_red x = EI* L */
            int nq = pl_system_ndof(s), N = Ns[c];
            double *x = calloc((size_t)nq, sizeof(double)), *kx = calloc((size_t)nq, sizeof(double));
            for (int n = 1; n <= N; n++) {
                double xn = p.length * n / N;
                x[2 * n - 1] = 0.5 * xn * xn;
                x[2 * n] = xn;
            }
            pl_error e = {0};
            assert_int_equal(pl_system_stiffness_apply(s, x, kx, &e), PL_OK);
            double quad = 0;
            for (int i = 0; i < nq; i++) quad += x[i] * kx[i];
            /* x^T K x cancels terms of size c_L/h^3 down to EI* L: exact only for coarse meshes */
            if (N <= 10) assert_rel(quad, s->d.EI_eff * p.length, 1e-8);
            assert_true(side < 0 ? quad > 0 : quad < 0);
            free(x);
            free(kx);
            free(keep);
            pl_system_free(s);
        }
}

static void rigid_inertia(void **state)
{
    (void)state;
    for (int kind = PL_MODEL_FEM; kind <= PL_MODEL_FEM_FULL; kind++)
        for (int N = 1; N <= 5; N += 2) {
            pl_system *s = build((pl_model_kind)kind, N, 1e9, 0.05);
            int n = pl_system_ndof(s);
            double *M = calloc((size_t)n * (size_t)n, sizeof(double));
            assert_int_equal(pl_system_dense(s, 100, M, NULL, NULL, NULL, NULL, NULL), PL_OK);
            assert_rel(M[0], 0.05 + 0.1 / 3.0 + 0.05 * 1.0, 1e-13); /* I_h + rho_L L^3/3 + m3 L^2 */
            assert_rel(M[0], s->d.J_total, 1e-13);
            free(M);
            pl_system_free(s);
        }
}

static void zero_coupling(void **state)
{
    (void)state;
    int N = 6;
    pl_system *r = build(PL_MODEL_FEM, N, 0.0, 0.0), *f = build(PL_MODEL_FEM_FULL, N, 0.0, 0.0);
    for (int i = 0; i < f->nz; i++)
        for (int j = 0; j < f->nz; j++)
            if (f->dof_elec[i] != f->dof_elec[j]) assert_true(pl_band_get(&f->K, i, j) == 0.0);
    int nr = pl_system_ndof(r), nf = pl_system_ndof(f);
    double *Kr = calloc((size_t)nr * nr, sizeof(double)), *Kf = calloc((size_t)nf * nf, sizeof(double));
    assert_int_equal(pl_system_dense(r, 100, NULL, NULL, Kr, NULL, NULL, NULL), PL_OK);
    assert_int_equal(pl_system_dense(f, 100, NULL, NULL, Kf, NULL, NULL, NULL), PL_OK);
    /* K_red = K^M: the mechanical block of the full K */
    double big = maxabs(Kf, nf * nf);
    for (int a = 0; a < nr; a++)
        for (int b = 0; b < nr; b++) {
            char na[PL_NAME_LEN], nb[PL_NAME_LEN];
            int fa = qindex(f, pl_system_dof_name(r, a, na));
            int fb = qindex(f, pl_system_dof_name(r, b, nb));
            assert_true(fa >= 0 && fb >= 0);
            assert_rel_floor(Kr[a + (size_t)nr * b], Kf[fa + (size_t)nf * fb], 1e-12, big);
        }
    free(Kr);
    free(Kf);
    pl_system_free(r);
    pl_system_free(f);
}

/* ---- dense assembly in the paper's coordinates -------------------------------------------- */

typedef struct dense_model {
    int n;
    double *M, *K, *B, *C;
} dense_model;

/* Assembles eq. 95 (full) or eq. 96 (reduced) densely in the system's q order from the Appendix
 * matrices, with the clamp v_1a = phi_1a = 0, the hub inertia, the tip mass (a point mass m3 at
 * x = L: m3 L^2 on theta, m3 L between theta and v_N, m3 on v_N), torque on
 * theta, voltages b V int P_D over each patch (quadrature), the tip force, and the outputs. */
static void dense_assemble(const pl_system *s, dense_model *dm)
{
    const pl_params *p = pl_system_params(s);
    const pl_derived *d = &s->d;
    int full = pl_system_kind(s) == PL_MODEL_FEM_FULL, N = pl_system_size(s);
    double L = p->length, h = L / N;
    /* work in the full coordinate set [theta, v, phi, d] ordered like the full model */
    int nf = 2 + 3 * N, nu = pl_system_ninputs(s);
    double *M = calloc((size_t)nf * nf, sizeof(double)), *K = calloc((size_t)nf * nf, sizeof(double));
    double *B = calloc((size_t)nf * nu, sizeof(double));
#define AT(A, i, j) (A)[(size_t)(i) + (size_t)nf * (size_t)(j)]
    /* local index of paper coordinates: theta 0, d_k 3k+1, v_k 3k-1, phi_k 3k */
    AT(M, 0, 0) += p->hub_inertia;
    for (int i = 1; i <= N; i++) {
        double NM[25], NE[4], PM[25], PE[4], PC[10];
        pl_fem_element(i, h, NULL, NM, NE, PM, PE, PC);
        int q1[5] = {0, i == 1 ? -1 : 3 * (i - 1) - 1, i == 1 ? -1 : 3 * (i - 1), 3 * i - 1, 3 * i};
        int q2[2] = {3 * (i - 1) + 1, 3 * i + 1};
        for (int a = 0; a < 5; a++)
            for (int b = 0; b < 5; b++) {
                if (q1[a] < 0 || q1[b] < 0) continue;
                AT(M, q1[a], q1[b]) += d->rho_L * NM[5 * a + b];
                AT(K, q1[a], q1[b]) += d->c_L * PM[5 * a + b];
            }
        for (int a = 0; a < 2; a++) {
            for (int b = 0; b < 2; b++) {
                AT(K, q2[a], q2[b]) += d->beta_L * PE[2 * a + b];
                if (full) AT(M, q2[a], q2[b]) += d->mu_L * NE[2 * a + b];
            }
            for (int b = 0; b < 5; b++) {
                if (q1[b] < 0) continue;
                AT(K, q2[a], q1[b]) += d->h_L * PC[5 * a + b];
                AT(K, q1[b], q2[a]) += d->h_L * PC[5 * a + b];
            }
        }
        /* voltages: b int_{patch and element} P_D dx by quadrature (eq. 88) */
        for (int j = 0; j < p->n_patches; j++) {
            double lo = fmax(p->patch[j].x_start, (i - 1) * h), hi = fmin(p->patch[j].x_end, i * h);
            if (hi <= lo) continue;
            for (int q = 0; q < NG; q++) {
                double x, Pd[2], w = gpoint(lo, hi, q, &x);
                shape_d(x - (i - 1) * h, h, Pd);
                for (int a = 0; a < 2; a++) B[q2[a] + (size_t)nf * (1 + j)] += p->b * w * Pd[a];
            }
        }
    }
    int vN = 3 * N - 1;
    AT(M, 0, 0) += p->tip_mass * L * L; /* tip mass: 1/2 m3 (L theta' + v_N')^2 */
    AT(M, 0, vN) += p->tip_mass * L;
    AT(M, vN, 0) += p->tip_mass * L;
    AT(M, vN, vN) += p->tip_mass;
    B[0] = 1.0;                           /* torque on theta only */
    B[0 + (size_t)nf * (nu - 1)] = L;     /* tip force: w(L) + L theta */
    B[vN + (size_t)nf * (nu - 1)] = 1.0;
    int ny = pl_system_noutputs(s);
    double *C = calloc((size_t)ny * nf, sizeof(double)); /* ny x nf column-major */
    C[0] = 1.0;
    C[1 + (size_t)ny * vN] = 1.0;
    double e = -(p->a / 2 + p->c1);
    C[2 + (size_t)ny * 2] = e * 6 / (h * h); /* w''(0) = 6/h^2 v_1 - 2/h phi_1 */
    C[2 + (size_t)ny * 3] = e * -2 / h;
    for (int k = 3; k < ny; k++)
        for (int i = 0; i < nf; i++) C[k + (size_t)ny * i] = B[i + (size_t)nf * (k - 2)];
    /* map to the system's q (condense the d's for the reduced model) */
    int n = pl_system_ndof(s);
    dm->n = n;
    dm->M = calloc((size_t)n * n, sizeof(double));
    dm->K = calloc((size_t)n * n, sizeof(double));
    dm->B = calloc((size_t)n * nu, sizeof(double));
    dm->C = calloc((size_t)ny * n, sizeof(double));
    int *map = malloc(sizeof(int) * (size_t)n);
    for (int i = 0; i < n; i++) {
        char nm[PL_NAME_LEN];
        pl_system_dof_name(s, i, nm);
        int k;
        if (!strcmp(nm, "theta")) map[i] = 0;
        else if (sscanf(nm, "v%d", &k) == 1) map[i] = 3 * k - 1;
        else if (sscanf(nm, "phi%d", &k) == 1) map[i] = 3 * k;
        else if (sscanf(nm, "d%d", &k) == 1) map[i] = 3 * k + 1;
        else fail_msg("unexpected coordinate name %s", nm);
    }
    if (!full) { /* K_red = K^M - K^CT K^E^-1 K^C, F_red = F1 - K^CT K^E^-1 F2 (eq. 96) */
        int ne = N + 1, nm = nf - ne;
        int *ie = malloc(sizeof(int) * ne), *im = malloc(sizeof(int) * nm);
        for (int k = 0, a = 0, b = 0; k < nf; k++) {
            if (k % 3 == 1) ie[a++] = k;
            else im[b++] = k;
        }
        double *KE = malloc(sizeof(double) * ne * ne), *R = malloc(sizeof(double) * ne * (nm + nu));
        for (int a = 0; a < ne; a++) {
            for (int b = 0; b < ne; b++) KE[a + ne * b] = AT(K, ie[a], ie[b]);
            for (int b = 0; b < nm; b++) R[a + ne * b] = AT(K, ie[a], im[b]);
            for (int b = 0; b < nu; b++) R[a + ne * (nm + b)] = B[ie[a] + (size_t)nf * b];
        }
        assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', ne, nm + nu, KE, ne, R, ne), 0);
        double *Kn = calloc((size_t)nf * nf, sizeof(double)), *Bn = calloc((size_t)nf * nu, sizeof(double));
        for (int a = 0; a < nm; a++) {
            for (int b = 0; b < nm; b++) {
                double v = AT(K, im[a], im[b]);
                for (int c = 0; c < ne; c++) v -= AT(K, ie[c], im[a]) * R[c + ne * b];
                Kn[im[a] + (size_t)nf * im[b]] = v;
            }
            for (int b = 0; b < nu; b++) {
                double v = B[im[a] + (size_t)nf * b];
                for (int c = 0; c < ne; c++) v -= AT(K, ie[c], im[a]) * R[c + ne * (nm + b)];
                Bn[im[a] + (size_t)nf * b] = v;
            }
        }
        memcpy(K, Kn, sizeof(double) * (size_t)nf * nf);
        memcpy(B, Bn, sizeof(double) * (size_t)nf * nu);
        free(Kn);
        free(Bn);
        free(KE);
        free(R);
        free(ie);
        free(im);
    }
    for (int a = 0; a < n; a++) {
        for (int b = 0; b < n; b++) {
            dm->M[a + (size_t)n * b] = AT(M, map[a], map[b]);
            dm->K[a + (size_t)n * b] = AT(K, map[a], map[b]);
        }
        for (int b = 0; b < nu; b++) dm->B[a + (size_t)n * b] = B[map[a] + (size_t)nf * b];
        for (int k = 0; k < ny; k++) dm->C[k + (size_t)ny * a] = C[k + (size_t)ny * map[a]];
    }
#undef AT
    free(map);
    free(M);
    free(K);
    free(B);
    free(C);
}

static void dense_free(dense_model *dm)
{
    free(dm->M);
    free(dm->K);
    free(dm->B);
    free(dm->C);
}

static void assert_close_arrays(const double *a, const double *b, int n, double tol)
{
    double scale = maxabs(b, n);
    for (int i = 0; i < n; i++) assert_rel_floor(a[i], b[i], tol, scale);
}

static void banded_equals_dense(void **state)
{
    (void)state;
    const int N = 7;
    for (int kind = PL_MODEL_FEM; kind <= PL_MODEL_FEM_FULL; kind++) {
        pl_system *s = build((pl_model_kind)kind, N, 1e10, 0.05);
        dense_model dm;
        dense_assemble(s, &dm);
        int n = dm.n, nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
        assert_int_equal(n, kind == PL_MODEL_FEM ? 1 + 2 * N : 2 + 3 * N);
        assert_int_equal(ny, kind == PL_MODEL_FEM ? 3 : 3 + pl_system_params(s)->n_patches);
        double *M = calloc((size_t)n * n, sizeof(double)), *K = calloc((size_t)n * n, sizeof(double));
        double *B = calloc((size_t)n * nu, sizeof(double)), *C = calloc((size_t)ny * n, sizeof(double));
        pl_error e = {0};
        assert_int_equal(pl_system_dense(s, 100, M, NULL, K, B, C, &e), PL_OK);
        /* the electrical block of M is 1e-11 of the mechanical one: compare each on its own scale */
        double me = 0, mm = 0;
        for (int a = 0; a < n * n; a++) {
            int el = pl_system_dof_is_electrical(s, a % n) && pl_system_dof_is_electrical(s, a / n);
            if (el) me = fmax(me, fabs(dm.M[a]));
            else mm = fmax(mm, fabs(dm.M[a]));
        }
        for (int a = 0; a < n * n; a++) {
            int el = pl_system_dof_is_electrical(s, a % n) && pl_system_dof_is_electrical(s, a / n);
            assert_rel_floor(M[a], dm.M[a], 1e-12, el ? me : mm);
        }
        assert_close_arrays(K, dm.K, n * n, 1e-11);
        assert_close_arrays(B, dm.B, n * nu, 1e-12);
        assert_close_arrays(C, dm.C, ny * n, 1e-12);
        /* products: random x, O(n) applies against the dense products */
        double *x = malloc(sizeof(double) * n), *y = malloc(sizeof(double) * n), *ref = malloc(sizeof(double) * n);
        for (int t = 0; t < 3; t++) {
            for (int i = 0; i < n; i++) x[i] = urand() * (pl_system_dof_is_electrical(s, i) ? 1e-6 : 1.0);
            for (int pass = 0; pass < 2; pass++) {
                const double *A = pass ? dm.K : dm.M;
                for (int i = 0; i < n; i++) {
                    ref[i] = 0;
                    for (int j = 0; j < n; j++) ref[i] += A[i + (size_t)n * j] * x[j];
                }
                if (pass) assert_int_equal(pl_system_stiffness_apply(s, x, y, &e), PL_OK);
                else assert_int_equal(pl_system_mass_apply(s, x, y, &e), PL_OK);
                double scale = maxabs(ref, n);
                for (int i = 0; i < n; i++)
                    if (!pass && pl_system_dof_is_electrical(s, i)) assert_rel_floor(y[i], ref[i], 1e-10, fabs(ref[i]) + 1e-300);
                    else assert_rel_floor(y[i], ref[i], 1e-10, scale);
            }
        }
        /* the N_11 term: phi = r^T G r equals rho_L sum (N_11(alpha_i) - n_11) + m3 w(L)^2 */
        double *z = calloc((size_t)s->nz, sizeof(double)), *work = calloc(2 * (size_t)s->nz, sizeof(double));
        pl_sys_q_to_z(s, x, z);
        double phi;
        pl_sys_hub_terms(s, z, NULL, &phi, NULL, work);
        double ref_phi = 0, h = 1.0 / N;
        for (int i = 1; i <= N; i++) {
            char nm[16];
            double al[4] = {0, 0, 0, 0}, NM0[25], NM1[25];
            if (i > 1) {
                snprintf(nm, sizeof nm, "v%d", i - 1);
                al[0] = x[qindex(s, nm)];
                snprintf(nm, sizeof nm, "phi%d", i - 1);
                al[1] = x[qindex(s, nm)];
            }
            snprintf(nm, sizeof nm, "v%d", i);
            al[2] = x[qindex(s, nm)];
            snprintf(nm, sizeof nm, "phi%d", i);
            al[3] = x[qindex(s, nm)];
            pl_fem_element(i, h, al, NM1, NULL, NULL, NULL, NULL);
            pl_fem_element(i, h, NULL, NM0, NULL, NULL, NULL, NULL);
            ref_phi += s->d.rho_L * (NM1[0] - NM0[0]);
            if (i == N) ref_phi += 0.05 * al[2] * al[2];
        }
        assert_rel(phi, ref_phi, 1e-12);
        free(z);
        free(work);
        free(x);
        free(y);
        free(ref);
        free(M);
        free(K);
        free(B);
        free(C);
        dense_free(&dm);
        pl_system_free(s);
    }
}

/* ---- Property 2: M' - 2C skew-symmetric, and g = C(q, q') q' ---------------------------- */

static void property_2(void **state)
{
    (void)state;
    const int N = 5;
    for (int kind = PL_MODEL_FEM; kind <= PL_MODEL_FEM_FULL; kind++) {
        pl_system *s = build((pl_model_kind)kind, N, 1e9, 0.05);
        int n = pl_system_ndof(s), nz = s->nz;
        double h = 1.0 / N, m[16];
        quad_mass(h, m);
        /* G of M_00(q) = M0_00 + q^T G q, from the consistent mass by quadrature (eq. 82, N_11) */
        double *G = calloc((size_t)n * n, sizeof(double));
        for (int i = 1; i <= N; i++) {
            char nm[16];
            int ix[4] = {-1, -1, -1, -1};
            if (i > 1) {
                snprintf(nm, sizeof nm, "v%d", i - 1);
                ix[0] = qindex(s, nm);
                snprintf(nm, sizeof nm, "phi%d", i - 1);
                ix[1] = qindex(s, nm);
            }
            snprintf(nm, sizeof nm, "v%d", i);
            ix[2] = qindex(s, nm);
            snprintf(nm, sizeof nm, "phi%d", i);
            ix[3] = qindex(s, nm);
            for (int a = 0; a < 4; a++)
                for (int b = 0; b < 4; b++)
                    if (ix[a] >= 0 && ix[b] >= 0) G[ix[a] + (size_t)n * ix[b]] += s->d.rho_L * m[4 * a + b];
            if (i == N) G[ix[2] + (size_t)n * ix[2]] += 0.05;
        }
        double *q = malloc(sizeof(double) * n), *qd = malloc(sizeof(double) * n), *Gq = calloc(n, sizeof(double));
        double *C = calloc((size_t)n * n, sizeof(double)), *S = calloc((size_t)n * n, sizeof(double));
        double *z = calloc(nz, sizeof(double)), *zd = calloc(nz, sizeof(double)), *f = calloc(nz, sizeof(double));
        double *work = calloc(3 * (size_t)nz, sizeof(double)), *g = calloc(n, sizeof(double));
        for (int trial = 0; trial < 5; trial++) {
            for (int i = 0; i < n; i++) {
                int el = pl_system_dof_is_electrical(s, i);
                q[i] = urand() * (el ? 0.0 : 0.05); /* electrical coordinates do not enter M(q) */
                qd[i] = urand() * (el ? 1e-6 : 2.0);
            }
            for (int i = 0; i < n; i++) {
                Gq[i] = 0;
                for (int j = 0; j < n; j++) Gq[i] += G[i + (size_t)n * j] * q[j];
            }
            /* the system's M_00(q) is M0_00 + q^T G q */
            double phi;
            pl_sys_q_to_z(s, q, z);
            pl_sys_hub_terms(s, z, NULL, &phi, NULL, work);
            double qGq = 0;
            for (int i = 0; i < n; i++) qGq += q[i] * Gq[i];
            assert_rel(phi, qGq, 1e-12);
            /* Christoffel symbols of M(q) (only M_00 depends on q, dM_00/dq_l = 2 (G q)_l) */
            double Mdot = 0;
            for (int l = 0; l < n; l++) Mdot += 2 * Gq[l] * qd[l];
            memset(C, 0, sizeof(double) * (size_t)n * n);
            for (int j = 0; j < n; j++)
                for (int k = 0; k < n; k++) {
                    double c = 0;
                    for (int l = 0; l < n; l++) {
                        double dMjk = (j == 0 && k == 0) ? 2 * Gq[l] : 0.0;
                        double dMjl = (j == 0 && l == 0) ? 2 * Gq[k] : 0.0;
                        double dMkl = (k == 0 && l == 0) ? 2 * Gq[j] : 0.0;
                        c += 0.5 * (dMjk + dMjl - dMkl) * qd[l];
                    }
                    C[j + (size_t)n * k] = c;
                }
            double big = 0;
            for (int j = 0; j < n; j++)
                for (int k = 0; k < n; k++) {
                    S[j + (size_t)n * k] = ((j == 0 && k == 0) ? Mdot : 0.0) - 2 * C[j + (size_t)n * k];
                    big = fmax(big, fabs(S[j + (size_t)n * k]));
                }
            assert_true(big > 0);
            for (int j = 0; j < n; j++)
                for (int k = 0; k < n; k++)
                    assert_true(fabs(S[j + (size_t)n * k] + S[k + (size_t)n * j]) <= 1e-14 * big);
            /* the system's -g (pl_sys_add_gyroscopic, in z) equals -C q' in the paper's q */
            pl_sys_q_to_z(s, qd, zd);
            memset(f, 0, sizeof(double) * nz);
            pl_sys_add_gyroscopic(s, z, zd, f, work);
            pl_sys_force_to_q(s, f, g);
            double gs = 0;
            for (int j = 0; j < n; j++) {
                double cq = 0;
                for (int k = 0; k < n; k++) cq += C[j + (size_t)n * k] * qd[k];
                gs = fmax(gs, fabs(cq));
            }
            for (int j = 0; j < n; j++) {
                double cq = 0;
                for (int k = 0; k < n; k++) cq += C[j + (size_t)n * k] * qd[k];
                assert_rel_floor(-g[j], cq, 1e-12, gs);
            }
        }
        free(G);
        free(q);
        free(qd);
        free(Gq);
        free(C);
        free(S);
        free(z);
        free(zd);
        free(f);
        free(work);
        free(g);
        pl_system_free(s);
    }
}

/* ---- convergence of the natural frequencies ------------------------------------------------ */

/* First `count` elastic natural frequencies (rad/s) of the linearized model at rest (pl_modes,
 * refined eigenpairs: dense eigenvalues would carry a noise floor of 1e-16 N^4, the condition
 * number of K growing as N^4). */
static void frequencies(int N, int count, double *w)
{
    pl_system *s = build(PL_MODEL_FEM, N, 1e9, 0.0);
    pl_mode_result r;
    pl_error e = {0};
    pl_status st = pl_modes(s, count + 1, 0, &r, &e);
    if (st) fail_msg("pl_modes, %d elements: %s", N, e.message);
    assert_true(fabs(r.omega_rad_s[0]) < 1e-6); /* the rigid rotation */
    for (int i = 0; i < count; i++) w[i] = r.omega_rad_s[1 + i];
    pl_mode_result_free(&r);
    pl_system_free(s);
}

static void convergence(void **state)
{
    (void)state;
    double ref[5], w[4][5];
    const int Ns[4] = {4, 8, 16, 32};
    frequencies(128, 5, ref);
    for (int c = 0; c < 4; c++) frequencies(Ns[c], 5, w[c]);
    for (int m = 0; m < 5; m++) {
        for (int c = 0; c < 4; c++) assert_true(w[c][m] > ref[m]); /* Rayleigh-Ritz: from above */
        /* asymptotic rate of cubic Hermite elements: error / 16 per halving of h */
        for (int c = 1; c < 3; c++) {
            double ratio = (w[c][m] - ref[m]) / (w[c + 1][m] - ref[m]);
            if (!(ratio > 14.0 && ratio < 17.0)) fail_msg("mode %d, N = %d: error ratio %g", m + 1, Ns[c], ratio);
        }
    }
    /* the limit: the hub-beam (exact PDE) frequencies of Table 1's parameters: 3.386, 16.73,
     * 46.52 Hz */
    assert_rel(ref[0] / (2 * PI), 3.386, 2e-4);
    assert_rel(ref[1] / (2 * PI), 16.73, 4e-4);
    assert_rel(ref[2] / (2 * PI), 46.52, 2e-4);
}

/* ---- outputs, deflection, memory ---------------------------------------------------------- */

static void outputs_and_deflection(void **state)
{
    (void)state;
    for (int kind = PL_MODEL_FEM; kind <= PL_MODEL_FEM_FULL; kind++) {
        int N = 6;
        pl_system *s = build((pl_model_kind)kind, N, 1e9, 0.0);
        const pl_params *p = pl_system_params(s);
        int n = pl_system_ndof(s);
        double *q = calloc(n, sizeof(double)), y[3 + PL_MAX_PATCHES];
        q[0] = 0.3; /* theta does not change w */
        for (int k = 1; k <= N; k++) { /* w = x^2/2 */
            char nm[16];
            double x = (double)k / N;
            snprintf(nm, sizeof nm, "v%d", k);
            q[qindex(s, nm)] = 0.5 * x * x;
            snprintf(nm, sizeof nm, "phi%d", k);
            q[qindex(s, nm)] = x;
        }
        pl_system_outputs(s, q, y);
        assert_rel(y[PL_OUT_THETA], 0.3, 1e-15);
        assert_rel(y[PL_OUT_TIP], 0.5, 1e-14);
        assert_rel(y[PL_OUT_STRAIN], -(p->a / 2 + p->c1), 1e-12);
        for (int t = 0; t < 10; t++) {
            double x = 0.5 * (urand() + 1.0), w, c;
            assert_int_equal(pl_system_deflection(s, q, x, &w, &c, NULL), PL_OK);
            assert_rel_floor(w, 0.5 * x * x, 1e-13, 1e-3);
            assert_rel(c, 1.0, 1e-11);
        }
        char nm[PL_NAME_LEN];
        assert_string_equal(pl_system_dof_name(s, 0, nm), "theta");
        assert_string_equal(pl_system_dof_name(s, -1, nm), "");
        assert_string_equal(pl_system_output_name(s, 2), "strain");
        if (kind == PL_MODEL_FEM_FULL) {
            assert_string_equal(pl_system_dof_name(s, 1, nm), "d0");
            assert_string_equal(pl_system_dof_name(s, n - 1, nm), "d6"); /* 6 elements: the last node */
            assert_string_equal(pl_system_dof_name(s, n - 2, nm), "phi6");
            assert_string_equal(pl_system_dof_unit(s, n - 2), "rad");
            assert_string_equal(pl_system_dof_name(s, n - 3, nm), "v6");
            assert_string_equal(pl_system_dof_unit(s, n - 3), "m");
            assert_string_equal(pl_system_dof_unit(s, 1), "C/m^2");
            assert_true(pl_system_dof_is_electrical(s, 1));
            assert_string_equal(pl_system_output_name(s, 3), "charge1");
            /* charge of patch 1 for a uniform D = 1: b (x_end - x_start) */
            double *qq = calloc(n, sizeof(double));
            for (int i = 0; i < n; i++) qq[i] = pl_system_dof_is_electrical(s, i) ? 1.0 : 0.0;
            pl_system_outputs(s, qq, y);
            assert_rel(y[3], p->b * (p->patch[0].x_end - p->patch[0].x_start), 1e-13);
            free(qq);
        } else {
            assert_string_equal(pl_system_dof_name(s, 1, nm), "v1");
            assert_string_equal(pl_system_dof_name(s, 2, nm), "phi1");
            assert_string_equal(pl_system_dof_name(s, n - 1, nm), "phi6");
            assert_int_equal(pl_system_noutputs(s), 3);
        }
        free(q);
        pl_system_free(s);
    }
}

/* Voltage load: a full-element patch gives (b h V / 2)[1 1] (eq. 88). */
static void voltage_load(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM_FULL, 8, 1e9, 0.0); /* patches [0, .25], ... : 2 elements each */
    const pl_params *p = pl_system_params(s);
    double h = 1.0 / 8;
    double *bj = calloc((size_t)s->nz, sizeof *bj);
    for (int j = 0; j < p->n_patches; j++) {
        const pl_spvec *v = &s->B[1 + j];
        for (int t = 1; t < v->n; t++) assert_true(v->idx[t - 1] < v->idx[t]); /* increasing */
        pl_spvec_to_dense(v, bj, s->nz);
        for (int k = 0; k <= 8; k++) {
            double expect = 0;
            if (k == 2 * j || k == 2 * j + 2) expect = p->b * h / 2;
            if (k == 2 * j + 1) expect = p->b * h;
            assert_rel_floor(bj[3 * k + 1], expect, 1e-13, p->b * h);
        }
        assert_int_equal(v->n, 3); /* the d's of the patch's two elements, nothing else */
        /* the charge row of the patch is the same integral */
        const pl_spvec *c = &s->C[3 + j];
        assert_int_equal(c->n, v->n);
        for (int t = 0; t < v->n; t++) {
            assert_int_equal(c->idx[t], v->idx[t]);
            assert_true(c->val[t] == v->val[t]);
        }
    }
    free(bj);
    pl_system_free(s);
}

static void memory_refusal(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_model_options o = {.kind = PL_MODEL_FEM, .size = 1000, .magnetic = PL_MAGNETIC_ELEMENT};
    double b1, b2;
    pl_error e = {0};
    assert_int_equal(pl_system_estimate(&p, &o, &b1, &e), PL_OK);
    o.size = 2000;
    assert_int_equal(pl_system_estimate(&p, &o, &b2, &e), PL_OK);
    assert_rel(b2 / b1, 2.0, 1e-2); /* linear in N */
    o.size = PL_MAX_ELEMENTS;
    assert_int_equal(pl_system_estimate(&p, &o, &b1, &e), PL_OK);
    assert_true(b1 > 8e9);
    pl_system *s = (pl_system *)&e; /* must be reset to NULL */
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_NOMEM);
    assert_null(s);
    assert_non_null(strstr(e.message, "GB"));
    o.size = 1000000000;
    assert_int_not_equal(pl_system_build(&p, &o, &s, &e), PL_OK);
    assert_null(s);
    o.kind = PL_MODEL_FEM_FULL;
    o.magnetic = PL_MAGNETIC_ROOT;
    o.size = 501;
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "root"));
}

/* ---- magnetic energy: element-local (eq. 81) and root-integrated (eq. 9) ----------------- */

static void magnetic_energy(void **state)
{
    (void)state;
    const int N = 9;
    for (int root = 0; root <= 1; root++) {
        pl_params p;
        pl_params_default(&p);
        pl_model_options o = {.kind = PL_MODEL_FEM_FULL, .size = N,
                              .magnetic = root ? PL_MAGNETIC_ROOT : PL_MAGNETIC_ELEMENT};
        pl_system *s = NULL;
        assert_int_equal(pl_system_build(&p, &o, &s, NULL), PL_OK);
        int n = pl_system_ndof(s);
        double *M = calloc((size_t)n * n, sizeof(double)), *dd = calloc(n, sizeof(double));
        assert_int_equal(pl_system_dense(s, 100, M, NULL, NULL, NULL, NULL, NULL), PL_OK);
        double node[N + 1];
        for (int k = 0; k <= N; k++) {
            char nm[16];
            snprintf(nm, sizeof nm, "d%d", k);
            node[k] = urand();
            dd[qindex(s, nm)] = node[k];
        }
        double sys = 0;
        for (int a = 0; a < n; a++)
            for (int b = 0; b < n; b++) sys += dd[a] * M[a + (size_t)n * b] * dd[b];
        /* reference: mu_L int_0^L H^2 dx, H = -int_{x0}^x D-dot (x0 = element start or 0) */
        double h = 1.0 / N, ref = 0, before = 0;
        for (int i = 1; i <= N; i++) {
            for (int q = 0; q < NG; q++) {
                double x, w = gpoint(0, h, q, &x);
                double local = node[i - 1] * (x - x * x / (2 * h)) + node[i] * x * x / (2 * h);
                double H = -(local + (root ? before : 0.0));
                ref += w * H * H;
            }
            before += 0.5 * h * (node[i - 1] + node[i]);
        }
        ref *= s->d.mu_L;
        assert_rel(sys, ref, 1e-12);
        unsigned char keep[2 + 3 * N];
        memset(keep, 1, sizeof keep);
        assert_int_equal(band_cholesky(&s->M0, keep), 0);
        assert_true(dense_asymmetry(n, M, NULL) <= 1e-14);
        free(M);
        free(dd);
        pl_system_free(s);
    }
}

/* ---- piezolink eig ------------------------------------------------------------------------ */

static void cli_eig(void **state)
{
    (void)state;
    static char out[1 << 16], err[4096];
    assert_int_equal(pl_test_cli("eig", out, sizeof out, err, sizeof err), 0);
    assert_non_null(strstr(out, "1.7669"));
    assert_non_null(strstr(out, "rigid"));
    assert_non_null(strstr(out, "-5036.29"));
    assert_non_null(strstr(out, "unstable"));

    assert_int_equal(pl_test_cli("eig --json", out, sizeof out, err, sizeof err), 0);
    cJSON *doc = cJSON_Parse(out);
    assert_non_null(doc);
    cJSON *cases = cJSON_GetObjectItem(doc, "cases");
    assert_int_equal(cJSON_GetArraySize(cases), 4);
    cJSON *c3 = cJSON_GetArrayItem(cases, 3);
    assert_rel(cJSON_GetObjectItem(c3, "h12")->valuedouble, 1e12, 1e-15);
    cJSON *red = cJSON_GetObjectItem(c3, "reduced");
    cJSON *ev = cJSON_GetObjectItem(red, "eigenvalues");
    assert_int_equal(cJSON_GetArraySize(ev), 3);
    double EI = 2.24 - 4e5 * 4e5 / 4.8e8;
    assert_rel(cJSON_GetArrayItem(ev, 0)->valuedouble, EI * (8 + sqrt(52.0)), 1e-10);
    assert_rel(cJSON_GetArrayItem(ev, 1)->valuedouble, EI * (8 - sqrt(52.0)), 1e-10);
    assert_int_equal(cJSON_GetObjectItem(red, "rigid_index")->valueint, 2);
    assert_true(cJSON_IsFalse(cJSON_GetObjectItem(red, "stable")));
    cJSON *pap = cJSON_GetObjectItem(red, "paper");
    assert_rel(cJSON_GetArrayItem(pap, 1)->valuedouble, -261.119, 1e-12);
    cJSON *c0 = cJSON_GetArrayItem(cases, 0);
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(cJSON_GetObjectItem(c0, "full"), "stable")));
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(c0, "full"), "eigenvalues")), 5);
    cJSON_Delete(doc);

    /* not the paper's case: no paper column */
    assert_int_equal(pl_test_cli("eig --elements 4 --h12 5e10 --json", out, sizeof out, err, sizeof err), 0);
    doc = cJSON_Parse(out);
    assert_non_null(doc);
    assert_true(cJSON_IsFalse(cJSON_GetObjectItem(doc, "paper_case")));
    c0 = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "cases"), 0);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(c0, "reduced"), "eigenvalues")), 9);
    assert_null(cJSON_GetObjectItem(cJSON_GetObjectItem(c0, "reduced"), "paper"));
    cJSON_Delete(doc);
    /* a changed parameter leaves the paper's case too */
    assert_int_equal(pl_test_cli("eig --set payload.mass=0.1 --json", out, sizeof out, err, sizeof err), 0);
    doc = cJSON_Parse(out);
    assert_non_null(doc);
    assert_true(cJSON_IsFalse(cJSON_GetObjectItem(doc, "paper_case")));
    cJSON_Delete(doc);

    assert_int_equal(pl_test_cli("eig --elements 0", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--elements"));
    assert_int_equal(pl_test_cli("eig --h12 1e9,abc", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--h12"));
    assert_int_equal(pl_test_cli("eig --model amm", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("eig extra", out, sizeof out, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("eig --help", out, sizeof out, err, sizeof err), 0);
    assert_non_null(strstr(out, "usage: piezolink eig"));
}

int main(void)
{
    gauss_init();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(appendix_entries),
        cmocka_unit_test(tables_2_and_3),
        cmocka_unit_test(symmetric_definite),
        cmocka_unit_test(dense_symmetric),
        cmocka_unit_test(critical_coupling),
        cmocka_unit_test(rigid_inertia),
        cmocka_unit_test(zero_coupling),
        cmocka_unit_test(banded_equals_dense),
        cmocka_unit_test(property_2),
        cmocka_unit_test(convergence),
        cmocka_unit_test(outputs_and_deflection),
        cmocka_unit_test(voltage_load),
        cmocka_unit_test(memory_refusal),
        cmocka_unit_test(magnetic_energy),
        cmocka_unit_test(cli_eig),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
