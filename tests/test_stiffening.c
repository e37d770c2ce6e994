/* Fast rotation: the geometric stiffening (G_N), the hub radius, the bare beam and the
 * linearization about a steady spin, against references computed here: a dense Rayleigh-Ritz of
 * the rotating beam in polynomials (clamped and on a free hub), the clamped-free roots, the
 * Southwell coefficient, the exact PDE with a hub radius, polynomial integration of the element
 * matrices, the foreshortening energy integrated the long way, Property 2 and the energy and
 * angular momentum of a free spin; then the parameter file keys and the CLI options. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"
#include "models.h"
#include "system.h"

#include <cjson/cJSON.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define BUF 65536

/* ---- independent references ---------------------------------------------------------------- */

/* Gauss-Legendre on [0, 1] by Golub-Welsch (LAPACK's tridiagonal eigensolver). */
#define NG_MAX 48
static void gauss01(int n, double *x, double *w)
{
    double d[NG_MAX] = {0}, e[NG_MAX], z[NG_MAX * NG_MAX];
    for (int i = 0; i < n - 1; i++) e[i] = (i + 1.0) / sqrt(4.0 * (i + 1.0) * (i + 1.0) - 1.0);
    assert_int_equal(LAPACKE_dstev(LAPACK_COL_MAJOR, 'V', n, d, e, z, n), 0);
    for (int i = 0; i < n; i++) {
        x[i] = 0.5 * (d[i] + 1.0);
        w[i] = z[(size_t)i * n] * z[(size_t)i * n]; /* 2 z0^2 on [-1, 1], halved */
    }
}

/* The axial force per unit hub rate squared, written from its definition
 * N(x) = int_x^L rho (r + s) ds + m3 (r + L). */
static double axial(double rho, double r, double L, double m3, double x)
{
    return rho * (r * (L - x) + 0.5 * (L * L - x * x)) + m3 * (r + L);
}

/* Rayleigh-Ritz of the rotating beam: w = sum c_j phi_j(x/L), phi_j(xi) = xi^2 P_j(2 xi - 1)
 * (Legendre: a well-conditioned polynomial basis with phi(0) = phi'(0) = 0), all integrals by
 * 40-point Gauss (exact for these polynomials). Matrices in physical units; J and m the hub
 * inertia and coupling for a free hub. */
#define RR_MAX 20
typedef struct rr_model {
    int n;
    double M[RR_MAX * RR_MAX], K[RR_MAX * RR_MAX], GN[RR_MAX * RR_MAX], m[RR_MAX], J;
} rr_model;

static void legendre_phi(int n, double xi, double *f, double *f1, double *f2)
{
    double t = 2.0 * xi - 1.0, P[RR_MAX + 1], D[RR_MAX + 1], E[RR_MAX + 1]; /* P, dP/dt, d2P/dt2 */
    P[0] = 1.0, D[0] = 0.0, E[0] = 0.0;
    P[1] = t, D[1] = 1.0, E[1] = 0.0;
    for (int j = 1; j < n; j++) {
        P[j + 1] = ((2.0 * j + 1.0) * t * P[j] - j * P[j - 1]) / (j + 1.0);
        D[j + 1] = D[j - 1] + (2.0 * j + 1.0) * P[j];
        E[j + 1] = E[j - 1] + (2.0 * j + 1.0) * D[j];
    }
    for (int j = 0; j < n; j++) { /* d/dxi = 2 d/dt */
        f[j] = xi * xi * P[j];
        f1[j] = 2.0 * xi * P[j] + 2.0 * xi * xi * D[j];
        f2[j] = 2.0 * P[j] + 8.0 * xi * D[j] + 4.0 * xi * xi * E[j];
    }
}

static void rr_init(rr_model *r, const pl_params *p, int n)
{
    pl_derived d;
    pl_params_derive(p, &d);
    double L = p->length, rho = d.rho_L, EI = d.EI_eff, R = p->hub_radius, m3 = p->tip_mass;
    memset(r, 0, sizeof *r);
    r->n = n;
    double gx[NG_MAX], gw[NG_MAX], f[RR_MAX], f1[RR_MAX], f2[RR_MAX];
    gauss01(40, gx, gw);
    for (int g = 0; g < 40; g++) {
        legendre_phi(n, gx[g], f, f1, f2);
        double x = L * gx[g], N = axial(rho, R, L, m3, x);
        for (int a = 0; a < n; a++) {
            r->m[a] += gw[g] * rho * L * (R + x) * f[a];
            for (int b = 0; b < n; b++) {
                r->M[a + n * b] += gw[g] * rho * L * f[a] * f[b];
                r->K[a + n * b] += gw[g] * EI / (L * L * L) * f2[a] * f2[b];
                r->GN[a + n * b] += gw[g] * N / L * f1[a] * f1[b];
            }
        }
    }
    legendre_phi(n, 1.0, f, f1, f2);
    for (int a = 0; a < n; a++) {
        r->m[a] += m3 * (R + L) * f[a];
        for (int b = 0; b < n; b++) r->M[a + n * b] += m3 * f[a] * f[b];
    }
    r->J = p->hub_inertia + rho * (pow(R + L, 3) - pow(R, 3)) / 3.0 + m3 * (R + L) * (R + L);
}

/* Eigenvalues omega^2 of the beam spinning at Omega: K - Omega^2 (M - stiff GN) (the bare beam:
 * G_rho = M), clamped (n values, ascending) or on the free hub (n + 1, by |omega^2|: the rigid 0
 * first). */
static void rr_eig(const rr_model *r, double Omega, int stiff, int free_hub, double *lam)
{
    int n = r->n, h = free_hub ? 1 : 0, m = n + h;
    double A[(RR_MAX + 1) * (RR_MAX + 1)] = {0}, B[(RR_MAX + 1) * (RR_MAX + 1)] = {0};
    if (free_hub) {
        B[0] = r->J;
        for (int a = 0; a < n; a++) B[a + 1] = B[(size_t)m * (a + 1)] = r->m[a];
    }
    for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++) {
            double Mab = r->M[a + n * b];
            B[(a + h) + m * (b + h)] = Mab;
            A[(a + h) + m * (b + h)] = r->K[a + n * b] - Omega * Omega * (Mab - (stiff ? r->GN[a + n * b] : 0.0));
        }
    assert_int_equal(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'N', 'U', m, A, m, B, m, lam), 0);
    if (free_hub) /* ordered by |omega^2| as pl_modes orders them: the rigid 0 first */
        for (int i = 1; i < m; i++)
            for (int j = i; j > 0 && fabs(lam[j]) < fabs(lam[j - 1]); j--) {
                double t = lam[j];
                lam[j] = lam[j - 1];
                lam[j - 1] = t;
            }
}

/* ---- the models ----------------------------------------------------------------------------- */

/* Kane's beam (examples/kane1987.ini): L = 10 m, E = 7e10 Pa, A = 4e-4 m^2, I = 2e-7 m^4,
 * rho = 3000 kg/m^3, a bare beam. */
static void kane(pl_params *p, double hub_inertia, double radius, double tip_mass)
{
    pl_params_default(p);
    p->length = 10.0;
    p->a = sqrt(12.0 * 2e-7 / 4e-4);
    p->b = 4e-4 / p->a;
    p->rho1 = 3000.0;
    p->c11_beam = 7e10;
    p->c1 = p->c2 = 0.0;
    p->n_patches = 0;
    p->hub_inertia = hub_inertia;
    p->hub_radius = radius;
    p->tip_mass = tip_mass;
}

static pl_system *build(const pl_params *p, pl_model_kind kind, int size, int stiff, double spin)
{
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    o.stiffening = stiff;
    o.spin_rate = spin;
    pl_system *s = NULL;
    pl_error e = {0};
    pl_status st = pl_system_build(p, &o, &s, &e);
    if (st) print_error("build: %s\n", e.message);
    assert_int_equal(st, PL_OK);
    return s;
}

/* The dense M, K of s in q (malloc'd, n x n). */
static int dense_mk(const pl_system *s, double **M, double **K)
{
    int n = pl_system_ndof(s);
    *M = calloc((size_t)n * n, sizeof(double));
    *K = calloc((size_t)n * n, sizeof(double));
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, 4000, *M, NULL, *K, NULL, NULL, &e), PL_OK);
    return n;
}

/* omega^2 of s with the hub clamped: theta's row and column dropped, dense dsygv, each of the
 * first `count` eigenvalues the Rayleigh quotient of its vector summed in long double (a dense
 * eigenvalue carries rounding of eps times the largest one: 1e-8 of omega_1^2 at 40 elements). */
static void clamped_eig(const pl_system *s, int count, double *lam)
{
    double *M, *K;
    int n = dense_mk(s, &M, &K), m = n - 1;
    double *A = malloc(sizeof(double) * (size_t)m * m), *B = malloc(sizeof(double) * (size_t)m * m);
    double *w = malloc(sizeof(double) * (size_t)m);
    for (int j = 0; j < m; j++)
        for (int i = 0; i < m; i++) {
            A[i + (size_t)m * j] = K[(i + 1) + (size_t)n * (j + 1)];
            B[i + (size_t)m * j] = M[(i + 1) + (size_t)n * (j + 1)];
        }
    assert_int_equal(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'V', 'U', m, A, m, B, m, w), 0);
    for (int c = 0; c < count; c++) {
        const double *x = &A[(size_t)m * c];
        long double num = 0.0L, den = 0.0L;
        for (int j = 0; j < m; j++)
            for (int i = 0; i < m; i++) {
                num += (long double)x[i] * K[(i + 1) + (size_t)n * (j + 1)] * x[j];
                den += (long double)x[i] * M[(i + 1) + (size_t)n * (j + 1)] * x[j];
            }
        lam[c] = (double)(num / den);
    }
    free(A);
    free(B);
    free(w);
    free(M);
    free(K);
}

static unsigned long long rng = 0x9E3779B97F4A7C15ull;
static double urand(void) /* uniform in (-1, 1) */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return 2.0 * ((double)(rng >> 11) / 9007199254740992.0) - 1.0;
}

/* ---- the axial force and the geometric element matrix --------------------------------------- */

/* The foreshortening term of the kinetic energy, theta'^2 [int rho (r + x) u dx + m3 (r + L)
 * u(L)] with u(x) = -1/2 int_0^x w'^2, integrated as written (nested quadrature), equals
 * -1/2 theta'^2 int N w'^2 dx: the swap of the integration order that defines N. */
static void foreshortening_swap(void **state)
{
    (void)state;
    double rho = 1.7, r = 0.35, L = 2.5, m3 = 0.8;
    pl_params p;
    pl_params_default(&p);
    p.length = L, p.hub_radius = r, p.tip_mass = m3;
    pl_derived d;
    pl_params_derive(&p, &d);
    d.rho_L = rho; /* pl_axial_force reads rho_L from d */
    double gx[NG_MAX], gw[NG_MAX];
    gauss01(24, gx, gw);
    /* w = 0.3 x^2 - 0.05 x^3 + 0.01 sin(2 x): w' below */
#define WP(x) (0.6 * (x) - 0.15 * (x) * (x) + 0.02 * cos(2.0 * (x)))
    double direct = 0.0, swapped = 0.0, uL = 0.0;
    for (int g = 0; g < 24; g++) {
        double x = L * gx[g], u = 0.0;
        for (int k = 0; k < 24; k++) {
            double s = x * gx[k];
            u += -0.5 * x * gw[k] * WP(s) * WP(s);
        }
        direct += L * gw[g] * rho * (r + x) * u;
        swapped += -0.5 * L * gw[g] * pl_axial_force(&p, &d, x) * WP(x) * WP(x);
        uL += -0.5 * L * gw[g] * WP(x) * WP(x);
        assert_rel(pl_axial_force(&p, &d, x), axial(rho, r, L, m3, x), 1e-15);
    }
#undef WP
    direct += m3 * (r + L) * uL;
    print_message("foreshortening energy: direct %.15e, with N(x) %.15e\n", direct, swapped);
    assert_rel(direct, swapped, 1e-13);
}

/* pl_fem_geometric_element against the exact integral of the polynomial integrand: N(x) and the
 * Hermite slopes expanded in powers of u = (x - xa)/h and integrated term by term. */
static void geometric_element(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.length = 1.3, p.hub_radius = 0.2, p.tip_mass = 0.4;
    pl_derived d;
    pl_params_derive(&p, &d);
    double rho = d.rho_L, r = p.hub_radius, L = p.length, m3 = p.tip_mass;
    for (int trial = 0; trial < 3; trial++) {
        double h = trial == 0 ? 0.1 : trial == 1 ? 0.45 : 1.3, xa = trial == 2 ? 0.0 : 0.37;
        /* N(xa + h u) = n0 + n1 u + n2 u^2 */
        double n0 = axial(rho, r, L, m3, xa), n1 = -rho * (r + xa) * h, n2 = -0.5 * rho * h * h;
        /* slopes: s_a(u) = sum_k c[a][k] u^k */
        double c[4][3] = {{0, -6 / h, 6 / h}, {1, -4, 3}, {0, 6 / h, -6 / h}, {0, -2, 3}};
        double ref[16], G[16];
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++) {
                double v = 0.0, nn[3] = {n0, n1, n2};
                for (int i = 0; i < 3; i++)
                    for (int j = 0; j < 3; j++)
                        for (int k = 0; k < 3; k++) v += nn[i] * c[a][j] * c[b][k] / (i + j + k + 1.0);
                ref[4 * a + b] = h * v;
            }
        pl_fem_geometric_element(&p, &d, xa, h, G);
        double big = 0.0;
        for (int i = 0; i < 16; i++) big = fmax(big, fabs(ref[i]));
        for (int i = 0; i < 16; i++) assert_rel_floor(G[i], ref[i], 1e-13, big);
    }
}

/* ---- the reference itself -------------------------------------------------------------------- */

/* The Rayleigh-Ritz reference: the clamped-free frequencies (roots 1.8751.., 4.6941.., 7.8548..
 * of 1 + cos z cosh z = 0, found here by bisection) and the Southwell coefficient of the first
 * mode, K_s = phi^T G_N phi / phi^T M phi = 1 + d(omega^2)/d(Omega^2) at rest, 1.1933 for the
 * uniform clamped beam at r = 0 (Wright et al. 1982). */
static double southwell_rr = 0.0; /* K_s of mode 1 from the reference, used below */

static void rayleigh_ritz_reference(void **state)
{
    (void)state;
    pl_params p;
    kane(&p, 0.0, 0.0, 0.0);
    rr_model r;
    rr_init(&r, &p, 16);
    double lam[RR_MAX + 1];
    rr_eig(&r, 0.0, 1, 0, lam);
    double EI = 14000.0, rho = 1.2, L = 10.0, sc = sqrt(EI / (rho * L * L * L * L));
    for (int k = 0; k < 3; k++) {
        double a = (k + 0.5) * PI - 0.5, b = (k + 0.5) * PI + 0.5; /* 1 + cos z cosh z: one root */
        for (int it = 0; it < 200; it++) {
            double m = 0.5 * (a + b);
            if ((1.0 + cos(a) * cosh(a) > 0) == (1.0 + cos(m) * cosh(m) > 0)) a = m;
            else b = m;
        }
        double z = 0.5 * (a + b), w = z * z * sc;
        print_message("clamped-free mode %d: Rayleigh-Ritz %.12f rad/s, exact %.12f rad/s\n", k + 1, sqrt(lam[k]), w);
        assert_rel(sqrt(lam[k]), w, 1e-11);
    }
    /* K_s by the Rayleigh quotient of the first mode, and by the slope of omega^2 */
    int n = r.n;
    double A[RR_MAX * RR_MAX], B[RR_MAX * RR_MAX], w[RR_MAX];
    memcpy(A, r.K, sizeof A);
    memcpy(B, r.M, sizeof B);
    assert_int_equal(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'V', 'U', n, A, n, B, n, w), 0);
    double num = 0.0, den = 0.0;
    for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++) {
            num += A[a] * r.GN[a + n * b] * A[b];
            den += A[a] * r.M[a + n * b] * A[b];
        }
    southwell_rr = num / den;
    double Om = 1e-3 * sqrt(lam[0]), l1[RR_MAX + 1];
    rr_eig(&r, Om, 1, 0, l1);
    double slope = (l1[0] - lam[0]) / (Om * Om);
    print_message("Southwell coefficient of mode 1: %.10f (Rayleigh quotient), 1 + %.10f (slope)\n",
                  southwell_rr, slope);
    assert_rel(slope + 1.0, southwell_rr, 1e-6);
    assert_true(fabs(southwell_rr - 1.1933) < 1e-4);
}

/* ---- spin: the clamped beam ---------------------------------------------------------------- */

/* The clamped rotating beam (theta's row and column dropped from the models' matrices) against
 * the Rayleigh-Ritz reference, with and without stiffening, for r = 0 and for a hub radius and
 * a tip mass; FEM with 40 and 80 elements (the error falls as h^4: their Richardson
 * extrapolation is checked too), AMM with 12 modes. Without stiffening omega^2 = omega_0^2 -
 * Omega^2 (G_rho = M for a bare beam): the first frequency reaches zero at Omega = omega_1. */
static void spin_clamped(void **state)
{
    (void)state;
    const double radius[2] = {0.0, 1.5}, tip[2] = {0.0, 4.0};
    double amm_err[3] = {0};
    for (int c = 0; c < 2; c++) {
        pl_params p;
        kane(&p, 1.0, radius[c], tip[c]);
        rr_model r;
        rr_init(&r, &p, 18);
        double l0[RR_MAX + 1];
        rr_eig(&r, 0.0, 0, 0, l0);
        double w1 = sqrt(l0[0]);
        const double spins[4] = {0.5 * w1, w1, 6.0, 12.0};
        for (int stiff = 0; stiff <= 1; stiff++)
            for (int k = 0; k < 4; k++) {
                double ref[RR_MAX + 1], f40[3], fem[3], amm[3];
                rr_eig(&r, spins[k], stiff, 0, ref);
                pl_system *s40 = build(&p, PL_MODEL_FEM, 40, stiff, spins[k]);
                pl_system *sf = build(&p, PL_MODEL_FEM, 80, stiff, spins[k]);
                pl_system *sa = build(&p, PL_MODEL_AMM, 12, stiff, spins[k]);
                clamped_eig(s40, 3, f40);
                clamped_eig(sf, 3, fem);
                clamped_eig(sa, 3, amm);
                for (int i = 0; i < 3; i++) {
                    /* relative to the largest of omega^2 and Omega^2 (omega^2 passes through 0) */
                    double scale = fmax(fabs(ref[i]), spins[k] * spins[k]);
                    if (!stiff) assert_rel_floor(ref[i], l0[i] - spins[k] * spins[k], 1e-10, scale);
                    assert_rel_floor(fem[i], ref[i], 2e-7, scale);
                    assert_rel_floor(fem[i] + (fem[i] - f40[i]) / 15.0, ref[i], 2e-8, scale);
                    assert_rel_floor(amm[i], ref[i], i == 0 ? 1e-4 : 1e-3, scale);
                    amm_err[i] = fmax(amm_err[i], fabs(amm[i] - ref[i]) / scale);
                    if (c == 1 && k == 2 && i == 0)
                        print_message("clamped, r = %g m, m3 = %g kg, stiffening %s, Omega = 6 rad/s: omega_1^2 = "
                                      "%.10g (Rayleigh-Ritz), %.10g (FEM 80), %.10g (AMM 12) rad^2/s^2\n",
                                      radius[c], tip[c], stiff ? "on" : "off", ref[0], fem[0], amm[0]);
                }
                if (!stiff && k == 1) assert_true(fabs(ref[0]) < 1e-9 * l0[0]); /* Omega = omega_1 */
                pl_system_free(s40);
                pl_system_free(sf);
                pl_system_free(sa);
            }
    }
    print_message("clamped: largest AMM (12 modes) error in omega^2 of modes 1-3: %.2g %.2g %.2g (of "
                  "max(omega^2, Omega^2))\n", amm_err[0], amm_err[1], amm_err[2]);
}

/* The Southwell coefficient from the models: omega_1^2 = omega_0^2 + (K_s - 1) Omega^2 for small
 * Omega (in-plane bending: the softening G_rho gives the -1), r = 0 and no tip mass. */
static void southwell_models(void **state)
{
    (void)state;
    if (southwell_rr == 0.0) rayleigh_ritz_reference(state);
    pl_params p;
    kane(&p, 1.0, 0.0, 0.0);
    const pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_AMM};
    const int sizes[2] = {40, 12};
    for (int m = 0; m < 2; m++) {
        pl_system *s0 = build(&p, kinds[m], sizes[m], 1, 0.0);
        double l0[1], l1[1];
        clamped_eig(s0, 1, l0);
        double Om = 1e-2 * sqrt(l0[0]);
        pl_system *s1 = build(&p, kinds[m], sizes[m], 1, Om);
        clamped_eig(s1, 1, l1);
        double ks = 1.0 + (l1[0] - l0[0]) / (Om * Om);
        print_message("Southwell coefficient, %s %d: %.8f (Rayleigh-Ritz %.8f)\n", m ? "amm" : "fem", sizes[m], ks,
                      southwell_rr);
        /* the slope at Omega = 0.01 omega_1 carries O(Omega^2) of curvature and the rounding of
         * a difference of 1e-4 omega^2 */
        assert_true(fabs(ks - southwell_rr) < (m ? 2e-4 : 2e-5));
        pl_system_free(s0);
        pl_system_free(s1);
    }
}

/* ---- spin: the free hub ---------------------------------------------------------------------- */

/* The free hub (inertia 50 kg m^2, r = 0.8 m, tip mass 2 kg) spinning: pl_modes (the structured
 * solvers, with the rigid mode deflated; FEM 80 elements, AMM 12 modes) against the Rayleigh-Ritz
 * model with the hub angle as a coordinate; and without stiffening an elastic eigenvalue through zero at Omega = omega_1 of
 * the clamped beam (there (0, clamped mode) is a null vector of K - Omega^2 G). */
static void spin_free_hub(void **state)
{
    (void)state;
    pl_params p;
    kane(&p, 50.0, 0.8, 2.0);
    rr_model r;
    rr_init(&r, &p, 18);
    const double spins[3] = {1.0, 3.0, 7.0};
    const pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_AMM};
    const int sizes[2] = {80, 12};
    for (int stiff = 0; stiff <= 1; stiff++)
        for (int k = 0; k < 3; k++) {
            double ref[RR_MAX + 1];
            rr_eig(&r, spins[k], stiff, 1, ref);
            for (int m = 0; m < 2; m++) {
                pl_system *s = build(&p, kinds[m], sizes[m], stiff, spins[k]);
                pl_mode_result mr;
                pl_error e = {0};
                assert_int_equal(pl_modes(s, 4, 0, &mr, &e), PL_OK);
                assert_true(mr.omega_rad_s[0] == 0.0); /* the rigid rotation, found exactly */
                for (int i = 1; i < 4; i++) {
                    double o = mr.omega_rad_s[i], lam = o < 0 ? -o * o : o * o;
                    double scale = fmax(fabs(ref[i]), spins[k] * spins[k]);
                    assert_rel_floor(lam, ref[i], m ? (i == 1 ? 1e-5 : 1e-3) : 2e-7, scale);
                }
                if (k == 2 && m == 0)
                    print_message("free hub, stiffening %s, Omega = 7 rad/s: omega_1^2 = %.10g (Rayleigh-Ritz), "
                                  "%.10g (FEM 80) rad^2/s^2\n", stiff ? "on" : "off", ref[1],
                                  mr.omega_rad_s[1] < 0 ? -mr.omega_rad_s[1] * mr.omega_rad_s[1]
                                                        : mr.omega_rad_s[1] * mr.omega_rad_s[1]);
                pl_mode_result_free(&mr);
                pl_system_free(s);
            }
        }
    /* the softening alone: the first elastic eigenvalue changes sign at the clamped omega_1 */
    double l0[RR_MAX + 1];
    rr_eig(&r, 0.0, 0, 0, l0);
    double w1 = sqrt(l0[0]);
    for (int side = -1; side <= 1; side += 2) {
        pl_system *s = build(&p, PL_MODEL_FEM, 40, 0, w1 * (1.0 + side * 1e-4));
        pl_mode_result mr;
        pl_error e = {0};
        assert_int_equal(pl_modes(s, 2, 0, &mr, &e), PL_OK);
        print_message("free hub, no stiffening, Omega = omega_1 (1 %+g): omega_1 = %.6g (%s)\n", side * 1e-4,
                      mr.omega_rad_s[1], mr.omega_rad_s[1] < 0 ? "divergent" : "elastic");
        assert_true(side < 0 ? mr.omega_rad_s[1] > 0 : mr.omega_rad_s[1] < 0);
        assert_true(fabs(mr.omega_rad_s[1]) < 0.05 * w1);
        pl_mode_result_free(&mr);
        pl_system_free(s);
    }
}

/* ---- the spun matrices against the hub term of the model at rest ----------------------------- */

/* K(Omega) = K - Omega^2 G in the paper's coordinates, G the matrix of the rest model's hub term
 * (q^T G q = pl_sys_hub_terms' phi, taken apart by polarization), for every finite model with and
 * without stiffening, a hub radius and a tip mass; M, B, C unchanged; the spun system has no hub
 * term left. This checks the banded assembly in absolute coordinates (stiffening on) and the
 * dense hub row (off). */
static void spun_matrices(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.hub_radius = 0.3;
    p.tip_mass = 0.05;
    const pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    const double Om = 7.0;
    for (int m = 0; m < 3; m++)
        for (int stiff = 0; stiff <= 1; stiff++) {
            pl_system *s0 = build(&p, kinds[m], 6, stiff, 0.0), *s1 = build(&p, kinds[m], 6, stiff, Om);
            int n = pl_system_ndof(s0), nz = s0->nz, nu = pl_system_ninputs(s0), ny = pl_system_noutputs(s0);
            double *M0 = calloc((size_t)n * n, 8), *K0 = calloc((size_t)n * n, 8), *M1 = calloc((size_t)n * n, 8);
            double *K1 = calloc((size_t)n * n, 8), *B0 = calloc((size_t)n * nu, 8), *B1 = calloc((size_t)n * nu, 8);
            double *C0 = calloc((size_t)n * ny, 8), *C1 = calloc((size_t)n * ny, 8), *G = calloc((size_t)n * n, 8);
            pl_error e = {0};
            assert_int_equal(pl_system_dense(s0, 4000, M0, NULL, K0, B0, C0, &e), PL_OK);
            assert_int_equal(pl_system_dense(s1, 4000, M1, NULL, K1, B1, C1, &e), PL_OK);
            double *q = calloc((size_t)n, 8), *z = calloc((size_t)nz, 8), *work = calloc(3 * (size_t)nz, 8);
            double *ph = calloc((size_t)n, 8);
            for (int i = 0; i < n; i++) {
                memset(q, 0, sizeof(double) * (size_t)n);
                q[i] = 1.0;
                pl_sys_q_to_z(s0, q, z);
                pl_sys_hub_terms(s0, z, NULL, &ph[i], NULL, work);
            }
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    memset(q, 0, sizeof(double) * (size_t)n);
                    q[i] += 1.0;
                    q[j] += 1.0;
                    double pij;
                    pl_sys_q_to_z(s0, q, z);
                    pl_sys_hub_terms(s0, z, NULL, &pij, NULL, work);
                    G[i + (size_t)n * j] = i == j ? ph[i] : 0.5 * (pij - ph[i] - ph[j]);
                }
            double big = 0.0;
            for (size_t i = 0; i < (size_t)n * n; i++) big = fmax(big, fabs(K0[i]));
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    size_t ij = (size_t)i + (size_t)n * j;
                    double ref = K0[ij] - Om * Om * G[ij];
                    /* the mechanical entries to 1e-13 of the largest in their row and column */
                    double sc = fmax(fabs(K0[(size_t)i * (n + 1)]), fabs(K0[(size_t)j * (n + 1)]));
                    /* theta stores no energy: its row is zero to rounding (exactly, but for the
                     * reduced FEM's Schur complement) */
                    if (i == 0 || j == 0 || pl_system_dof_is_electrical(s0, i) || pl_system_dof_is_electrical(s0, j))
                        sc = big;
                    assert_rel_floor(K1[ij], ref, 1e-12, sc);
                    if (i == 0 || j == 0) assert_true(fabs(K1[ij]) <= 1e-12 * big);
                    assert_true(M1[ij] == M0[ij]);
                }
            /* (the reduced FEM's condensed B and C pass through a solve with K: rounding) */
            for (int j = 0; j < nu; j++) {
                double bj = 0.0;
                for (int i = 0; i < n; i++) bj = fmax(bj, fabs(B0[i + (size_t)n * j]));
                for (int i = 0; i < n; i++) assert_rel_floor(B1[i + (size_t)n * j], B0[i + (size_t)n * j], 1e-13, bj);
            }
            for (int k = 0; k < ny; k++) {
                double ck = 0.0;
                for (int i = 0; i < n; i++) ck = fmax(ck, fabs(C0[k + (size_t)ny * i]));
                for (int i = 0; i < n; i++) assert_rel_floor(C1[k + (size_t)ny * i], C0[k + (size_t)ny * i], 1e-13, ck);
            }
            /* a random state: the spun system's hub term is gone */
            for (int i = 0; i < n; i++) q[i] = urand() * (pl_system_dof_is_electrical(s1, i) ? 0.0 : 0.01);
            pl_sys_q_to_z(s1, q, z);
            double phi1;
            pl_sys_hub_terms(s1, z, NULL, &phi1, NULL, work);
            assert_true(phi1 == 0.0);
            free(M0), free(K0), free(M1), free(K1), free(B0), free(B1), free(C0), free(C1), free(G);
            free(q), free(z), free(work), free(ph);
            pl_system_free(s0);
            pl_system_free(s1);
        }
}

/* ---- the hub radius ---------------------------------------------------------------------------- */

/* The root at r from the axis (Table 1, r = 0.2 m, tip mass 0.05 kg): J = I_h + rho_L ((r + L)^3 -
 * r^3)/3 + m3 (r + L)^2 in every model, the tip force's torque arm r + L, the outputs of a rigid
 * rotation zero; natural frequencies of the FEM (128 elements) and the AMM (20 modes) against the
 * exact PDE with the radius (its own root conditions, pde.c), and the FEM's (64 elements)
 * transfer functions against the PDE's (pde_freq.c). */
static void hub_radius(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.hub_radius = 0.2;
    p.tip_mass = 0.05;
    pl_derived d;
    pl_params_derive(&p, &d);
    double r = 0.2, L = 1.0, J = p.hub_inertia + d.rho_L * (pow(r + L, 3) - pow(r, 3)) / 3.0 + 0.05 * (r + L) * (r + L);
    assert_rel(d.J_total, J, 1e-14);
    double pde[5];
    pl_error e = {0};
    assert_int_equal(pl_pde_frequencies(&p, 5, pde, &e), PL_OK);
    const pl_model_kind kinds[3] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL, PL_MODEL_AMM};
    const int sizes[3] = {128, 16, 20};
    for (int m = 0; m < 3; m++) {
        pl_system *s = build(&p, kinds[m], sizes[m], 0, 0.0);
        int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
        double *M = calloc((size_t)n * n, 8), *B = calloc((size_t)n * nu, 8), *C = calloc((size_t)n * ny, 8);
        assert_int_equal(pl_system_dense(s, 4000, M, NULL, NULL, B, C, &e), PL_OK);
        assert_rel(M[0], J, 1e-13);
        assert_rel(B[(size_t)n * pl_system_input_tipforce(s)], r + L, 1e-15);
        for (int k = 0; k < ny; k++) assert_true(fabs(C[k]) <= (k == PL_OUT_THETA ? 1.0 : 1e-12));
        assert_true(C[PL_OUT_THETA] == 1.0);
        if (kinds[m] != PL_MODEL_FEM_FULL) {
            pl_mode_result mr;
            assert_int_equal(pl_modes(s, 4, 0, &mr, &e), PL_OK);
            for (int i = 1; i < 4; i++) {
                print_message("r = 0.2 m, mode %d: %s %.12g rad/s, PDE %.12g rad/s\n", i + 1,
                              m ? "amm 20" : "fem 128", mr.omega_rad_s[i], pde[i]);
                /* the FEM's h^4 error grows with the mode: 1e-11 on the first, 7e-9 on the third */
                assert_rel(mr.omega_rad_s[i], pde[i], m ? 2e-4 : i == 1 ? 1e-10 : 2e-8);
            }
            pl_mode_result_free(&mr);
        }
        free(M), free(B), free(C);
        pl_system_free(s);
    }
    /* transfer functions: torque and tip force to theta and tip (the root strain of the cubic
     * elements converges too slowly for this; the rigid rotation's zero strain above checks its
     * radius term) */
    pl_system *s = build(&p, PL_MODEL_FEM, 64, 0, 0.0);
    const double f[3] = {0.7, 9.0, 31.0};
    const int inputs[2] = {0, pl_system_input_tipforce(s)};
    for (int a = 0; a < 2; a++)
        for (int out = 0; out < 2; out++) {
            double re[3], im[3], pre[3], pim[3];
            assert_int_equal(pl_freqresp(s, inputs[a], out, f, 3, re, im, NULL, &e), PL_OK);
            assert_int_equal(pl_pde_freqresp(&p, inputs[a], out, 0, f, 3, pre, pim, NULL, &e), PL_OK);
            for (int i = 0; i < 3; i++) {
                assert_true(fabs(im[i]) <= 1e-12 * fabs(re[i]) && fabs(pim[i]) <= 1e-12 * fabs(pre[i]));
                assert_rel(re[i], pre[i], 1e-6);
            }
        }
    pl_system_free(s);
    /* the radius matters: r = 0 moves the first frequency by more than the tolerance above */
    pl_params p0 = p;
    p0.hub_radius = 0.0;
    double pde0[2];
    assert_int_equal(pl_pde_frequencies(&p0, 2, pde0, &e), PL_OK);
    print_message("first elastic frequency: %.9g rad/s at r = 0, %.9g rad/s at r = 0.2 m\n", pde0[1], pde[1]);
    assert_true(fabs(pde0[1] / pde[1] - 1.0) > 1e-3);
}

/* ---- the bare beam ------------------------------------------------------------------------------ */

/* No piezo layers and no patches: h_L = beta_L = mu_L = 0, EI* = c_L = E I, stability case 1;
 * the AMM and the reduced FEM build (no electrical mass), the full FEM is refused; with patches
 * the layers are required; the example file is Kane's beam; the exact PDE of a bare beam on a
 * free hub against the FEM, with and without mu_L (which is zero). */
static void bare_beam(void **state)
{
    (void)state;
    pl_params p, f;
    kane(&p, 50.0, 0.0, 0.0);
    pl_derived d;
    pl_params_derive(&p, &d);
    assert_true(d.h_L == 0.0 && d.beta_L == 0.0 && d.mu_L == 0.0 && d.stability_case == 1);
    assert_rel(d.c_L, 7e10 * 2e-7, 1e-14);
    assert_rel(d.EI_eff, d.c_L, 0.0);
    assert_rel(d.rho_L, 3000.0 * 4e-4, 1e-14);
    pl_error e = {0};
    assert_int_equal(pl_params_validate(&p, &e), PL_OK);
    pl_system *s = NULL;
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = PL_MODEL_FEM_FULL;
    o.size = 4;
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_INVALID);
    assert_null(s);
    assert_non_null(strstr(e.message, "bare beam"));
    f = p;
    f.n_patches = 1;
    f.patch[0].x_start = 0.0;
    f.patch[0].x_end = 1.0;
    assert_int_equal(pl_params_validate(&f, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "bare beam"));
    /* examples/kane1987.ini */
    pl_params_default(&f);
    assert_int_equal(pl_config_load(PL_SOURCE_DIR "/examples/kane1987.ini", &f, &e), PL_OK);
    pl_params k;
    kane(&k, 1e9, 0.0, 0.0);
    assert_rel(f.a, k.a, 1e-16);
    assert_rel(f.b, k.b, 1e-16);
    assert_true(f.length == 10.0 && f.rho1 == 3000.0 && f.c11_beam == 7e10 && f.c1 == 0.0 && f.c2 == 0.0 &&
                f.n_patches == 0 && f.hub_inertia == 1e9 && f.hub_radius == 0.0);
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.stiffening = 1;
    assert_int_equal(pl_config_load_model(PL_SOURCE_DIR "/examples/kane1987.ini", &mo, &e), PL_OK);
    assert_int_equal(mo.stiffening, 0);
    /* the PDE of the bare beam on a free hub; with_mu = 1 is the same (mu_L = 0) */
    double pde[4];
    assert_int_equal(pl_pde_frequencies(&p, 4, pde, &e), PL_OK);
    s = build(&p, PL_MODEL_FEM, 128, 0, 0.0);
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 4, 0, &mr, &e), PL_OK);
    for (int i = 1; i < 4; i++) assert_rel(mr.omega_rad_s[i], pde[i], i == 1 ? 1e-10 : 2e-8);
    pl_mode_result_free(&mr);
    double fr[2] = {0.3, 2.0}, r0[2], i0[2], r1[2], i1[2], rf[2], imf[2];
    assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_TIP, 0, fr, 2, r0, i0, NULL, &e), PL_OK);
    assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_TIP, 1, fr, 2, r1, i1, NULL, &e), PL_OK);
    assert_int_equal(pl_freqresp(s, 0, PL_OUT_TIP, fr, 2, rf, imf, NULL, &e), PL_OK);
    for (int i = 0; i < 2; i++) {
        assert_true(r0[i] == r1[i]);
        assert_rel(rf[i], r0[i], 1e-7);
    }
    pl_system_free(s);
    s = build(&p, PL_MODEL_AMM, 8, 0, 0.0);
    assert_int_equal(pl_system_ninputs(s), 2); /* torque and tip force */
    pl_system_free(s);
}

/* ---- Property 2 and the hub term with the stiffening ---------------------------------------- */

/* Checks, for the system s and the matrix G (n x n, in q) of its hub term: phi = q^T G q
 * (pl_sys_hub_terms), the skew-symmetry of M' - 2C with C the Christoffel symbols of
 * M(q) = M0 + e_theta e_theta^T q^T G q, and -g (pl_sys_add_gyroscopic) = -C(q, q') q'. */
static void check_property2(const pl_system *s, const double *G)
{
    int n = pl_system_ndof(s), nz = s->nz;
    double *q = calloc((size_t)n, 8), *qd = calloc((size_t)n, 8), *Gq = calloc((size_t)n, 8);
    double *C = calloc((size_t)n * n, 8), *z = calloc((size_t)nz, 8), *zd = calloc((size_t)nz, 8);
    double *f = calloc((size_t)nz, 8), *work = calloc(3 * (size_t)nz, 8), *g = calloc((size_t)n, 8);
    for (int trial = 0; trial < 5; trial++) {
        for (int i = 0; i < n; i++) {
            int el = pl_system_dof_is_electrical(s, i);
            q[i] = urand() * (el ? 0.0 : 0.05);
            qd[i] = urand() * (el ? 1e-6 : 2.0);
        }
        double qGq = 0.0;
        for (int i = 0; i < n; i++) {
            Gq[i] = 0.0;
            for (int j = 0; j < n; j++) Gq[i] += G[i + (size_t)n * j] * q[j];
            qGq += q[i] * Gq[i];
        }
        double phi, gbig = 0.0;
        for (size_t i = 0; i < (size_t)n * n; i++) gbig = fmax(gbig, fabs(G[i]));
        pl_sys_q_to_z(s, q, z);
        pl_sys_hub_terms(s, z, NULL, &phi, NULL, work);
        double qq = 0.0;
        for (int i = 0; i < n; i++) qq += q[i] * q[i];
        assert_rel_floor(phi, qGq, 1e-11, gbig * qq);
        /* C_jk = sum_l 1/2 (dM_jk/dq_l + dM_jl/dq_k - dM_kl/dq_j) qd_l; only M_00 depends on q */
        double Mdot = 0.0;
        for (int l = 0; l < n; l++) Mdot += 2.0 * Gq[l] * qd[l];
        memset(C, 0, sizeof(double) * (size_t)n * n);
        C[0] = Mdot / 2.0;
        for (int k = 1; k < n; k++) {
            C[(size_t)n * k] = Gq[k] * qd[0];  /* C_0k */
            C[k] = -Gq[k] * qd[0];             /* C_k0 */
        }
        double big = 0.0;
        for (size_t i = 0; i < (size_t)n * n; i++) big = fmax(big, fabs(2.0 * C[i]));
        assert_true(big > 0.0);
        for (int j = 0; j < n; j++)
            for (int k = 0; k < n; k++) {
                double sjk = (j == 0 && k == 0 ? Mdot : 0.0) - 2.0 * C[j + (size_t)n * k];
                double skj = (j == 0 && k == 0 ? Mdot : 0.0) - 2.0 * C[k + (size_t)n * j];
                assert_true(fabs(sjk + skj) <= 1e-14 * big);
            }
        pl_sys_q_to_z(s, qd, zd);
        memset(f, 0, sizeof(double) * (size_t)nz);
        pl_sys_add_gyroscopic(s, z, zd, f, work);
        pl_sys_force_to_q(s, f, g);
        double gs = 0.0, cq[64];
        for (int j = 0; j < n; j++) {
            cq[j] = 0.0;
            for (int k = 0; k < n; k++) cq[j] += C[j + (size_t)n * k] * qd[k];
            gs = fmax(gs, fabs(cq[j]));
        }
        for (int j = 0; j < n; j++) assert_rel_floor(-g[j], cq[j], 1e-11, gs);
    }
    free(q), free(qd), free(Gq), free(C), free(z), free(zd), free(f), free(work), free(g);
}

/* The FEM (reduced and full, 5 elements, r = 0.3 m, tip mass 0.05 kg): G = rho_L times the
 * consistent mass minus the geometric matrix, both integrated here by Gauss quadrature of the
 * Hermite functions, plus m3 on v_N. The AMM (6 modes): phi = rho_L sum q_i^2 - int N w'^2 dx
 * with w' integrated from the curvature of pl_system_deflection (not from the mode slopes), then
 * Property 2 with the G the hub term defines. */
static void property2_stiffening(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.hub_radius = 0.3;
    p.tip_mass = 0.05;
    pl_derived d;
    pl_params_derive(&p, &d);
    double gx[NG_MAX], gw[NG_MAX];
    gauss01(10, gx, gw);
    const int N = 5;
    double h = p.length / N;
    for (int kind = PL_MODEL_FEM; kind <= PL_MODEL_FEM_FULL; kind++) {
        pl_system *s = build(&p, (pl_model_kind)kind, N, 1, 0.0);
        int n = pl_system_ndof(s);
        double *G = calloc((size_t)n * n, 8);
        for (int i = 1; i <= N; i++) {
            char nm[PL_NAME_LEN], buf[PL_NAME_LEN];
            int ix[4] = {-1, -1, -1, -1};
            for (int a = 0; a < 4; a++) {
                int node = a < 2 ? i - 1 : i;
                if (node == 0) continue;
                snprintf(nm, sizeof nm, "%s%d", a % 2 ? "phi" : "v", node);
                for (int j = 0; j < n; j++)
                    if (!strcmp(pl_system_dof_name(s, j, buf), nm)) ix[a] = j;
                assert_true(ix[a] >= 0);
            }
            for (int g = 0; g < 10; g++) {
                double u = gx[g], x = (i - 1) * h + u * h, wt = gw[g] * h;
                double P[4] = {1 - 3 * u * u + 2 * u * u * u, h * (u - 2 * u * u + u * u * u), 3 * u * u - 2 * u * u * u,
                               h * (u * u * u - u * u)};
                double S[4] = {(-6 * u + 6 * u * u) / h, 1 - 4 * u + 3 * u * u, (6 * u - 6 * u * u) / h, 3 * u * u - 2 * u};
                double Nx = axial(d.rho_L, p.hub_radius, p.length, p.tip_mass, x);
                for (int a = 0; a < 4; a++)
                    for (int b = 0; b < 4; b++)
                        if (ix[a] >= 0 && ix[b] >= 0)
                            G[ix[a] + (size_t)n * ix[b]] += wt * (d.rho_L * P[a] * P[b] - Nx * S[a] * S[b]);
            }
            if (i == N) G[ix[2] + (size_t)n * ix[2]] += p.tip_mass;
        }
        check_property2(s, G);
        free(G);
        pl_system_free(s);
    }
    /* AMM */
    const int nm = 6;
    pl_system *s = build(&p, PL_MODEL_AMM, nm, 1, 0.0);
    int n = nm + 1, nz = s->nz;
    double work[3 * (nm + 1)], q[nm + 1], z[nm + 1];
    const int panels = 40;
    for (int trial = 0; trial < 4; trial++) {
        double sq = 0.0;
        q[0] = urand();
        for (int i = 1; i < n; i++) {
            q[i] = 0.05 * urand();
            sq += q[i] * q[i];
        }
        /* w'(x) = int_0^x w'' ds, panel by panel; int N w'^2 dx with the same points */
        double slope = 0.0, integral = 0.0, hp = p.length / panels;
        pl_error e = {0};
        for (int k = 0; k < panels; k++) {
            double xa = k * hp;
            for (int g = 0; g < 10; g++) {
                double x = xa + gx[g] * hp, sl = slope; /* slope at x: the panel's part again */
                for (int j = 0; j < 10; j++) {
                    double w, c;
                    assert_int_equal(pl_system_deflection(s, q, xa + gx[g] * gx[j] * hp, &w, &c, &e), PL_OK);
                    sl += gx[g] * hp * gw[j] * c;
                }
                integral += gw[g] * hp * axial(d.rho_L, p.hub_radius, p.length, p.tip_mass, x) * sl * sl;
            }
            for (int j = 0; j < 10; j++) {
                double w, c;
                assert_int_equal(pl_system_deflection(s, q, xa + gx[j] * hp, &w, &c, &e), PL_OK);
                slope += hp * gw[j] * c;
            }
        }
        double phi;
        memcpy(z, q, sizeof z); /* the AMM's z is q */
        pl_sys_hub_terms(s, z, NULL, &phi, NULL, work);
        print_message("amm hub term: %.15e, from the curvature %.15e\n", phi, d.rho_L * sq - integral);
        assert_rel(phi, d.rho_L * sq - integral, 1e-10);
    }
    double *G = calloc((size_t)n * n, 8), ph[nm + 1];
    for (int i = 0; i < n; i++) {
        memset(z, 0, sizeof z);
        z[i] = 1.0;
        pl_sys_hub_terms(s, z, NULL, &ph[i], NULL, work);
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            memset(z, 0, sizeof z);
            z[i] += 1.0;
            z[j] += 1.0;
            double pij;
            pl_sys_hub_terms(s, z, NULL, &pij, NULL, work);
            G[i + (size_t)n * j] = i == j ? ph[i] : 0.5 * (pij - ph[i] - ph[j]);
        }
    (void)nz;
    check_property2(s, G);
    free(G);
    pl_system_free(s);
}

/* ---- the nonlinear model spinning freely ------------------------------------------------------ */

typedef struct spin_rows {
    const pl_system *s;
    int n, nq;
    double e0, de, p0, dp, peak_tip;
    double *M0row; /* row theta of M0 in q */
} spin_rows;

/* Energy and angular momentum p_theta = (M(q) q')_theta = (M0 q')_theta + (q^T G q) theta'. */
static int spin_sink(const pl_sim_row *r, void *user)
{
    spin_rows *c = user;
    const pl_system *s = c->s;
    double z[512], work[1024], phi;
    pl_sys_q_to_z(s, r->q, z);
    pl_sys_hub_terms(s, z, NULL, &phi, NULL, work);
    double p = phi * r->qdot[0];
    for (int i = 0; i < c->nq; i++) p += c->M0row[i] * r->qdot[i];
    if (c->n == 0) c->e0 = r->energy, c->p0 = p;
    c->de = fmax(c->de, fabs(r->energy - c->e0));
    c->dp = fmax(c->dp, fabs(p - c->p0));
    c->peak_tip = fmax(c->peak_tip, fabs(r->y[PL_OUT_TIP]));
    c->n++;
    return 0;
}

/* A free spin with the stiffening on, no input: the paper's robot (hub radius 0.1 m, tip mass
 * 0.05 kg) started at theta' = 30 rad/s, above its first clamped frequency (16.6 rad/s: the
 * conventional model's stiffness would be gone), with the static shape under a tip force of
 * 0.2 N. The energy (the Lagrangian's: it includes the foreshortening term) and the angular
 * momentum are conserved: no input, no damping, and M(q) - 2C skew-symmetric. */
static void free_spin_energy(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.hub_radius = 0.1;
    p.tip_mass = 0.05;
    const pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_AMM};
    const int sizes[2] = {8, 6};
    for (int m = 0; m < 2; m++) {
        pl_system *s = build(&p, kinds[m], sizes[m], 1, 0.0);
        int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
        double *M = calloc((size_t)n * n, 8), *q0 = calloc((size_t)n, 8), *qd0 = calloc((size_t)n, 8);
        double *u = calloc((size_t)nu, 8), *row = calloc((size_t)n, 8);
        pl_error e = {0};
        assert_int_equal(pl_system_dense(s, 4000, M, NULL, NULL, NULL, NULL, &e), PL_OK);
        for (int i = 0; i < n; i++) row[i] = M[(size_t)n * i];
        u[pl_system_input_tipforce(s)] = 0.2;
        assert_int_equal(pl_sim_static_deflection(s, u, q0, &e), PL_OK);
        qd0[0] = 30.0;
        pl_sim_options o;
        pl_sim_options_default(&o);
        o.t_end = 0.5;
        o.dt_out = 0.005;
        o.rtol = m ? 1e-12 : 1e-10;
        o.atol = m ? 1e-14 : 1e-12;
        o.q0 = q0;
        o.qdot0 = qd0;
        spin_rows c = {.s = s, .nq = n, .M0row = row};
        pl_sim_stats st;
        pl_status rc = pl_simulate(s, &o, spin_sink, &c, &st, &e);
        if (rc) print_error("%s\n", e.message);
        assert_int_equal(rc, PL_OK);
        /* the elastic energy at the start: what the drift is compared with */
        double K0 = 0.0, kin0 = 0.0, pot0 = 0.0;
        assert_int_equal(pl_system_energy(s, q0, qd0, NULL, &kin0, &pot0, &e), PL_OK);
        K0 = pot0;
        print_message("free spin (%s %d, stiffening): E = %.12g J (elastic %.3g J), drift %.2g J; p_theta = %.12g N m s, "
                      "drift %.2g; peak tip %.4g m\n", m ? "amm" : "fem", sizes[m], c.e0, K0, c.de, c.p0, c.dp, c.peak_tip);
        assert_true(c.n == 101);
        assert_true(c.de <= 3e-6 * K0);
        assert_true(c.dp <= 1e-9 * fabs(c.p0));
        assert_true(c.peak_tip < 0.1);
        free(M), free(q0), free(qd0), free(u), free(row);
        pl_system_free(s);
    }
}

/* Kane's beam on a hub 10^6 times heavier than the beam (theta' stays 6 rad/s, above the
 * clamped omega_1 = 3.80 rad/s), started straight with the rate of the first spinning mode of
 * 5 cm amplitude at the tip: the
 * conventional model diverges (the run stops: "diverged"), the stiffened one oscillates about
 * the straight beam, bounded. FEM 8 elements and AMM 4 modes. */
static void kane_spin_divergence(void **state)
{
    (void)state;
    pl_params p;
    kane(&p, 4e8, 0.0, 0.0);
    const pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_AMM};
    const int sizes[2] = {8, 4};
    for (int m = 0; m < 2; m++)
        for (int stiff = 0; stiff <= 1; stiff++) {
            pl_system *s = build(&p, kinds[m], sizes[m], stiff, 0.0);
            int n = pl_system_ndof(s);
            double *q0 = calloc((size_t)n, 8), *qd0 = calloc((size_t)n, 8);
            double *row = calloc((size_t)n, 8), *M = calloc((size_t)n * n, 8), y[8];
            pl_error e = {0};
            assert_int_equal(pl_system_dense(s, 4000, M, NULL, NULL, NULL, NULL, &e), PL_OK);
            for (int i = 0; i < n; i++) row[i] = M[(size_t)n * i];
            /* the first mode of the model linearized about the spin, 1 mm at the tip: a smooth start
             * (a shape off the spin's equilibrium would ring the high modes) */
            pl_system *sl = build(&p, kinds[m], sizes[m], stiff, 6.0);
            pl_mode_result mr;
            assert_int_equal(pl_modes(sl, 2, 1, &mr, &e), PL_OK);
            double w1 = fabs(mr.omega_rad_s[1]);
            memcpy(qd0, &mr.shapes[n], sizeof(double) * (size_t)n);
            pl_mode_result_free(&mr);
            pl_system_free(sl);
            qd0[0] = 0.0;
            pl_system_outputs(s, qd0, y);
            /* from straight, moving. 5 cm: the FEM's tip rate is y_N' - L theta', the difference
             * of 60 m/s rates here, which rounds to exactly 0 for a while about each extremum; at
             * 1 mm that while outlasts SUNDIALS' root resolution ("root found at and very near
             * t") */
            for (int i = 0; i < n; i++) qd0[i] *= 0.05 * w1 / y[PL_OUT_TIP];
            qd0[0] = 6.0;
            pl_sim_options o;
            pl_sim_options_default(&o);
            o.t_end = 8.0;
            o.dt_out = 0.05;

            o.q0 = q0;
            o.qdot0 = qd0;
            spin_rows c = {.s = s, .nq = n, .M0row = row};
            pl_sim_stats st;
            pl_status rc = pl_simulate(s, &o, spin_sink, &c, &st, &e);
            print_message("Kane's beam spinning at 6 rad/s (%s %d), stiffening %s: %s, t = %.3g s, peak tip %.3g m\n",
                          m ? "amm" : "fem", sizes[m], stiff ? "on" : "off", rc ? e.message : "ok", st.t_reached,
                          c.peak_tip);
            if (stiff) {
                assert_int_equal(rc, PL_OK);
                assert_true(c.peak_tip > 0.04 && c.peak_tip < 0.06);
                assert_true(c.de <= 1e-6 * fabs(c.e0));
            } else {
                assert_int_equal(rc, PL_E_NUMERIC);
                assert_non_null(strstr(e.message, "diverged"));
                assert_true(st.t_reached < o.t_end);
            }
            free(q0), free(qd0), free(row), free(M);
            pl_system_free(s);
        }
}

/* ---- parameter files ---------------------------------------------------------------------------- */

static void write_ini(const char *dir, const char *name, const char *text, char *path, size_t len)
{
    snprintf(path, len, "%s/%s", dir, name);
    assert_int_equal(pl_test_write_file(path, text), 0);
}

/* hub.radius and [model] stiffening: read, refused with the key, the value and what is allowed,
 * written back; the bare beam's layers against its patches, in files and in --set. */
static void parameter_files(void **state)
{
    (void)state;
    char dir[256], path[512], what[640];
    pl_test_tmpdir(dir, sizeof dir);
    pl_params p;
    pl_error e = {0};
    pl_model_options o;
    /* the radius */
    write_ini(dir, "r.ini", "[hub]\nradius = 0.25\n\n[model]\nstiffening = on\n", path, sizeof path);
    pl_params_default(&p);
    assert_int_equal(pl_config_load(path, &p, &e), PL_OK);
    assert_true(p.hub_radius == 0.25);
    pl_model_options_default(&o);
    assert_int_equal(pl_config_load_model(path, &o, &e), PL_OK);
    assert_int_equal(o.stiffening, 1);
    snprintf(what, sizeof what, "%s/w.ini", dir);
    p.hub_radius = 0.12345678901234567;
    assert_int_equal(pl_config_write(what, &p, &e), PL_OK);
    pl_params q;
    pl_params_default(&q);
    assert_int_equal(pl_config_load(what, &q, &e), PL_OK);
    assert_true(q.hub_radius == p.hub_radius);
    write_ini(dir, "neg.ini", "[hub]\nradius = -0.1\n", path, sizeof path);
    assert_int_equal(pl_config_load(path, &p, &e), PL_E_INVALID);
    snprintf(what, sizeof what, "%s:2: hub.radius = -0.1: negative (allowed: a finite number >= 0, in m)", path);
    assert_string_equal(e.message, what);
    pl_params_default(&p);
    assert_int_equal(pl_config_set(&p, "hub.radius=0.3", &e), PL_OK);
    assert_true(p.hub_radius == 0.3);
    assert_int_equal(pl_config_set(&p, "hub.radius=abc", &e), PL_E_INVALID);
    assert_string_equal(e.message, "--set hub.radius=abc: not a number (allowed: a finite number >= 0, in m)");
    p.hub_radius = INFINITY;
    assert_int_equal(pl_params_validate(&p, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "hub.radius"));
    /* [model] */
    static const struct { const char *text, *msg; } bad[] = {
        {"[model]\nstiffening = yes\n", "2: model.stiffening = yes: not on or off (allowed: on, off;"},
        {"[model]\nstiffening = on\nstiffening = off\n", "3: model.stiffening = off: duplicate key, first at line 2"},
        {"[model]\nspin = 3\n", "2: model.spin = 3: unknown key (allowed: stiffening)"},
        {"[models]\n", "1: [models]: unknown section (allowed: [hub], [beam], [piezo], [payload], [patches], [model],"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        write_ini(dir, "bad.ini", bad[i].text, path, sizeof path);
        pl_model_options_default(&o);
        assert_int_equal(pl_config_load_model(path, &o, &e), PL_E_INVALID);
        assert_int_equal(o.stiffening, 0);
        snprintf(what, sizeof what, "%s:%s", path, bad[i].msg);
        if (strncmp(e.message, what, strlen(what))) print_error("%s\n", e.message);
        assert_true(strncmp(e.message, what, strlen(what)) == 0);
        pl_params_default(&p);
        assert_int_equal(pl_config_load(path, &p, &e), PL_E_INVALID); /* the same file, the same check */
        assert_true(strncmp(e.message, what, strlen(what)) == 0);
    }
    write_ini(dir, "off.ini", "[model]\nstiffening = off\n", path, sizeof path);
    o.stiffening = 1;
    assert_int_equal(pl_config_load_model(path, &o, &e), PL_OK);
    assert_int_equal(o.stiffening, 0);
    write_ini(dir, "none.ini", "[hub]\ninertia = 1\n", path, sizeof path);
    o.stiffening = 1;
    assert_int_equal(pl_config_load_model(path, &o, &e), PL_OK);
    assert_int_equal(o.stiffening, 1); /* not in the file: kept */
    pl_params_default(&p);
    assert_int_equal(pl_config_set(&p, "model.stiffening=on", &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "--set model.stiffening=on: a build option, not a parameter"));
    /* the bare beam */
    write_ini(dir, "bare.ini", "[piezo]\nupper_thickness = 0\nlower_thickness = 0\n", path, sizeof path);
    pl_params_default(&p);
    assert_int_equal(pl_config_load(path, &p, &e), PL_E_INVALID);
    snprintf(what, sizeof what, "%s:3: piezo.lower_thickness = 0: no piezo layer left for the 4 patches", path);
    assert_true(strncmp(e.message, what, strlen(what)) == 0);
    write_ini(dir, "bare.ini", "[piezo]\nupper_thickness = 0\nlower_thickness = 0\n[patches]\ncount = 0\n", path,
              sizeof path);
    assert_int_equal(pl_config_load(path, &p, &e), PL_OK);
    assert_true(p.c1 == 0.0 && p.c2 == 0.0 && p.n_patches == 0);
    pl_params_default(&p);
    assert_int_equal(pl_config_set(&p, "piezo.upper_thickness=0", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "piezo.lower_thickness=0", &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "set patches.count=0 first"));
    assert_int_equal(pl_config_set(&p, "patches.count=0", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "piezo.lower_thickness=0", &e), PL_OK);
    snprintf(what, sizeof what, "%s/bare_out.ini", dir);
    assert_int_equal(pl_config_write(what, &p, &e), PL_OK); /* a bare beam round-trips */
    pl_params_default(&q);
    assert_int_equal(pl_config_load(what, &q, &e), PL_OK);
    assert_true(q.c1 == 0.0 && q.c2 == 0.0 && q.n_patches == 0);
    pl_test_rmdir(dir);
}

/* ---- the command line ------------------------------------------------------------------------------ */

static double json_omega(const char *text, int index)
{
    cJSON *doc = cJSON_Parse(text);
    assert_non_null(doc);
    cJSON *f = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "frequencies"), index);
    assert_non_null(f);
    double v = cJSON_GetObjectItem(f, "omega_rad_s")->valuedouble;
    cJSON_Delete(doc);
    return v;
}

/* --stiffening and --spin-rate in modes, bode and export, the [model] section of -c, the
 * refusals (the PDE, simulate's --spin-rate, a negative rate), and the example file. */
static void cli_options(void **state)
{
    (void)state;
    static char out[BUF], err[BUF];
    const char *kane_ini = "-c " PL_SOURCE_DIR "/examples/kane1987.ini";
    char cmd[1024];
    /* modes --json against the library */
    snprintf(cmd, sizeof cmd, "modes %s --model fem --elements 20 --stiffening --spin-rate 6 --count 3 --json", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 0);
    pl_params p;
    pl_params_default(&p);
    pl_error e = {0};
    assert_int_equal(pl_config_load(PL_SOURCE_DIR "/examples/kane1987.ini", &p, &e), PL_OK);
    pl_system *s = build(&p, PL_MODEL_FEM, 20, 1, 6.0);
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 3, 0, &mr, &e), PL_OK);
    for (int i = 0; i < 3; i++) assert_true(json_omega(out, i) == mr.omega_rad_s[i]);
    assert_non_null(strstr(out, "\"spin_rate_rad_s\":\t6"));
    assert_non_null(strstr(out, "\"stiffening\":\ttrue"));
    print_message("modes -c examples/kane1987.ini --model fem --elements 20 --stiffening --spin-rate 6: "
                  "omega_1 = %.10g rad/s\n", mr.omega_rad_s[1]);
    pl_mode_result_free(&mr);
    pl_system_free(s);
    /* the text output names the linearization; without stiffening the first mode diverges */
    snprintf(cmd, sizeof cmd, "modes %s --model amm --modes 8 --spin-rate 6 --count 2", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 0);
    assert_non_null(strstr(out, "linearized about the spin theta' = 6 rad/s, stiffening off"));
    assert_non_null(strstr(out, "divergent (rate 1/s)"));
    /* [model] stiffening = on in the file gives what --stiffening gives */
    char dir[256], path[512], text[2048];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/k.ini", dir);
    char *ini = pl_test_read_file(PL_SOURCE_DIR "/examples/kane1987.ini", NULL);
    assert_non_null(ini);
    char *off = strstr(ini, "stiffening = off");
    assert_non_null(off);
    memcpy(off, "stiffening = on ", 16);
    assert_int_equal(pl_test_write_file(path, ini), 0);
    free(ini);
    snprintf(cmd, sizeof cmd, "modes -c %s --model fem --elements 12 --spin-rate 4 --count 3", path);
    assert_int_equal(pl_test_cli(cmd, text, sizeof text, err, BUF), 0);
    snprintf(cmd, sizeof cmd, "modes %s --model fem --elements 12 --spin-rate 4 --count 3 --stiffening", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 0);
    assert_string_equal(text, out);
    assert_non_null(strstr(out, "stiffening on"));
    /* export writes the spun matrices and says so */
    snprintf(cmd, sizeof cmd, "export %s --model amm --modes 3 --spin-rate 2 --stiffening --format json -o %s/x.json",
             kane_ini, dir);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 0);
    snprintf(path, sizeof path, "%s/x.json", dir);
    char *xj = pl_test_read_file(path, NULL);
    assert_non_null(xj);
    assert_non_null(strstr(xj, "linearized about the steady spin theta' = 2 rad/s (geometric stiffening on"));
    cJSON *doc = cJSON_Parse(xj);
    assert_non_null(doc);
    cJSON *sr = cJSON_GetObjectItem(doc, "spin_rate");
    assert_non_null(sr);
    assert_true((cJSON_IsArray(sr) ? cJSON_GetArrayItem(sr, 0)->valuedouble : sr->valuedouble) == 2.0);
    cJSON_Delete(doc);
    free(xj);
    /* bode takes the options and labels its summary */
    snprintf(cmd, sizeof cmd, "bode %s --model fem --elements 8 --spin-rate 3 --stiffening --input torque --output tip "
             "--summary", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 0);
    assert_non_null(strstr(out, "linearized about the spin theta' = 3 rad/s, stiffening on"));
    pl_test_rmdir(dir);
    /* refusals */
    assert_int_equal(pl_test_cli("modes --model pde --stiffening", out, BUF, err, BUF), 2);
    assert_non_null(strstr(err, "option '--stiffening' is not for --model pde"));
    assert_int_equal(pl_test_cli("bode --model pde --spin-rate 2 --input torque --output tip", out, BUF, err, BUF), 2);
    assert_non_null(strstr(err, "option '--spin-rate' is not for --model pde"));
    assert_int_equal(pl_test_cli("simulate --spin-rate 2", out, BUF, err, BUF), 2);
    assert_non_null(strstr(err, "option '--spin-rate' does not apply"));
    assert_int_equal(pl_test_cli("modes --spin-rate -1", out, BUF, err, BUF), 2);
    assert_non_null(strstr(err, "--spin-rate = -1: out of range"));
    snprintf(cmd, sizeof cmd, "modes %s --model fem-full", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 2);
    assert_non_null(strstr(err, "a bare beam"));
    snprintf(cmd, sizeof cmd, "modes %s --model fem --elements 501 --spin-rate 1", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 2);
    assert_non_null(strstr(err, "dense row"));
    /* params shows the radius and the bare beam */
    snprintf(cmd, sizeof cmd, "params %s", kane_ini);
    assert_int_equal(pl_test_cli(cmd, out, BUF, err, BUF), 0);
    assert_non_null(strstr(out, "hub      radius           0"));
    assert_non_null(strstr(out, "1 (a bare beam"));
    /* simulate takes --stiffening */
    assert_int_equal(pl_test_cli("simulate --model amm --modes 3 --stiffening --omega0 20 --torque 0 --t-end 0.05 "
                                 "--summary", out, BUF, err, BUF), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(foreshortening_swap), cmocka_unit_test(geometric_element),
        cmocka_unit_test(rayleigh_ritz_reference), cmocka_unit_test(spin_clamped),
        cmocka_unit_test(southwell_models), cmocka_unit_test(spin_free_hub),
        cmocka_unit_test(spun_matrices), cmocka_unit_test(hub_radius),
        cmocka_unit_test(bare_beam), cmocka_unit_test(property2_stiffening),
        cmocka_unit_test(free_spin_energy), cmocka_unit_test(kane_spin_divergence),
        cmocka_unit_test(parameter_files), cmocka_unit_test(cli_options),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
