/* Exact linearized PDE, transfer functions.
 *
 * The beam is split at the patch edges into segments on which the voltage V is constant. On
 * each, the fields obey a linear ODE with constant coefficients in x, written as a
 * second-order system u'' = B u + f(V) for
 *   mu_L = 0 (item 1):  u = [Y, m],     m = EI* Y'' + (b h_L/beta_L) V  (bending moment)
 *       Y'' = (m - (b h_L/beta_L) V)/EI*,   m'' = rho_L omega^2 Y;
 *   mu_L > 0 (item 4):  u = [Y, m, G],  m = c_L Y'' + h_L D,  G = beta_L D + h_L Y'' - b V
 *       Y'' = (beta_L m - h_L G - h_L b V)/Delta,  m'' = rho_L omega^2 Y,
 *       G'' = -mu_L omega^2 D = -mu_L omega^2 (c_L (G + b V) - h_L m)/Delta,
 *       Delta = c_L beta_L - h_L^2 = beta_L EI*  (docs/errata.md: the corrected form of eqs. 22, 27).
 * Y = w + x theta is the absolute deflection at y = Y e^{j omega t}. u and u' are continuous at
 * the patch edges (Y, Y', moment, shear, G, G'), so a voltage enters only through f: this is
 * the concentrated moment (b h_L/beta_L) V at each patch edge, the jump of EI* Y'' there.
 * Boundary conditions (eqs. 23-26 linearized, tip moment sign of docs/errata.md), for the root at
 * the hub radius r from the axis (r = 0 in the paper; Y = w + (r + x) theta):
 *   x = 0:  Y = r Y',  m - r m' + omega^2 I_h Y' = -tau  (hub: I_h theta'' = tau + m(0) - r m'(0),
 *           the root shear with the arm r; theta = Y'(0)), [G' = 0];
 *   x = L:  m = 0,  m' + m3 omega^2 Y = -F_tip,  [G = 0].
 *
 * Numerical method: B is the same in every segment. After the diagonal scaling
 * u = S u^, S = diag(1, EI* k^2, Delta k^2/h_L) with k^2 = sqrt(rho_L omega^2/EI*), the
 * mechanical block of B is k^2 [0 1; 1 0] (well conditioned at every omega), and B^ = P diag(kappa)
 * P^-1 decouples the system into scalar modes q'' = kappa q + g. Mode by mode, in a segment of
 * length h, with lambda = sqrt(kappa) (Re >= 0):
 *   |Re lambda| h <= 1: propagator basis  q = a cosh(lambda xi) + d l sinh(lambda xi)/lambda
 *                       (power series for |kappa xi^2| <= 1; exact for kappa = 0);
 *   otherwise:          decaying exponentials anchored at the end where each is 1,
 *                       q = a e^{-lambda xi} + d e^{lambda (xi - h)};
 * the derivative is carried as q'/l, l = max(|lambda|, 1/L). Every basis value is bounded by
 * e. The first piece of the beam, [0, delta] with delta^2 |B^| <= 1, is written instead in the
 * physical fields, u^(xi) = C(xi) u^(0) + S(xi) u^'(0) + E(xi) f^ (matrix power series of
 * B^ xi^2), so that theta = Y'(0) and m(0) are unknowns themselves: at high frequency theta is
 * tiny next to the modal amplitudes (the heavy hub barely turns) and would otherwise be lost
 * in their cancellation. The tip piece [L - delta, L] is written the same way from x = L (for
 * a heavy tip mass, y(L) is small in the same sense). The global system (continuity of q and q'/l between pieces, boundary
 * rows normalized) is well conditioned for any b L (tested far beyond 200) and for EI* < 0
 * (complex k). It is banded (half bandwidth 3p - 1) and solved with LAPACK zgbtrf; its
 * reciprocal condition number flags an exact resonance. */
#include "band.h"

#include <complex.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PDE_MAXSEG (2 * PL_MAX_PATCHES + 1)
#define PDE_ANCHOR 1.0          /* |Re lambda| h above which a mode is written as exponentials */
#define PDE_SINGULAR (64.0 * DBL_EPSILON) /* rcond below which a point is an exact resonance */

typedef struct pde_piece {
    double x0, h;               /* start and length, m */
    double V;                   /* input voltage on the piece, V per unit input */
    int phys;                   /* 0: modal; 1: physical fields from the left end (root
                                   piece); 2: physical fields from the right end (tip piece) */
} pde_piece;

typedef struct pde_ws {
    int p;                      /* fields: 2 ([Y, m]) or 3 ([Y, m, G]) */
    int nseg;                   /* segments of constant voltage */
    double x[PDE_MAXSEG + 1];   /* segment edges, m */
    double v[PDE_MAXSEG];       /* input voltage in each segment, V per unit input */
    int npc;                    /* pieces at the current frequency (at most nseg + 2) */
    pde_piece pc[PDE_MAXSEG + 2];
    double tau, force;          /* torque (N m) and tip force (N) per unit input */
    double L, I_h, m3, rho, EI, c, hL, beta, mu, Delta, kv, b, ystrain, r;
    /* per frequency */
    double omega;               /* rad/s */
    double complex k2, s2, s3;
    double complex B[3][3], P[3][3], Pinv[3][3], kappa[3], lam[3];
    double ell[3], ell0;        /* derivative scales of the modes and of the root piece, 1/m */
    pl_zbandlu lu;
    double complex *rhs;        /* n */
} pde_ws;

/* cosh(lambda xi), sinh(lambda xi)/lambda and (cosh(lambda xi) - 1)/kappa for kappa = lambda^2,
 * without cancellation for small |kappa xi^2|. */
static void prop_functions(double complex kappa, double complex lam, double xi,
                           double complex *C, double complex *S, double complex *E)
{
    double complex t = kappa * xi * xi;
    if (cabs(t) <= 1.0) {
        double complex c = 1.0, s = 1.0, e = 0.5, tc = 1.0, ts = 1.0, te = 0.5;
        for (int n = 1; n < 30; n++) {
            tc *= t / ((2.0 * n - 1.0) * (2.0 * n));
            ts *= t / ((2.0 * n) * (2.0 * n + 1.0));
            te *= t / ((2.0 * n + 1.0) * (2.0 * n + 2.0));
            c += tc;
            s += ts;
            e += te;
            if (cabs(tc) < 1e-18 && cabs(ts) < 1e-18 && cabs(te) < 1e-18) break;
        }
        *C = c;
        *S = s * xi;
        *E = e * xi * xi;
    } else {
        double complex ch = ccosh(lam * xi);
        *C = ch;
        *S = csinh(lam * xi) / lam;
        *E = (ch - 1.0) / kappa;
    }
}

/* Scaled forcing f^ = S^-1 f(V) for a voltage V (V). */
static void forcing(const pde_ws *w, double V, double complex fh[3])
{
    fh[0] = -w->kv * V / w->EI;
    fh[1] = 0.0;
    fh[2] = w->p == 3 ? -w->mu * w->omega * w->omega * w->c * w->b * V / (w->Delta * w->s3) : 0.0;
}

/* State of piece k at local xi, as rows of (unknowns of the piece) plus a constant:
 * modal form (want_phys = 0): rows 2i, 2i+1 = q_i, q_i'/l_i;
 * physical form (want_phys = 1): rows j, p+j = u^_j, u^_j'. */
static void piece_state(const pde_ws *w, int k, double xi, int want_phys,
                        double complex M[6][6], double complex c0[6])
{
    const pde_piece *pc = &w->pc[k];
    int p = w->p;
    double complex fh[3], g[3];
    forcing(w, pc->V, fh);
    for (int i = 0; i < p; i++) {
        g[i] = 0.0;
        for (int j = 0; j < p; j++) g[i] += w->Pinv[i][j] * fh[j];
    }
    double complex ph[6][6], pc0[6]; /* physical rows */
    memset(ph, 0, sizeof ph);
    memset(pc0, 0, sizeof pc0);
    if (pc->phys) {
        /* u^ = C u0 + l0 S w0 + E f^, u^' = B^ S u0 + l0 C w0 + S f^, unknowns [u0, w0 = u^'/l0]
         * at the anchor end (xi measured from it: negative in a tip piece); C, S, E: power
         * series in B^ xi^2 (|B^| xi^2 <= 1) */
        if (pc->phys == 2) xi -= pc->h;
        double complex C[3][3], S[3][3], E[3][3], T[3][3], Tn[3][3];
        memset(C, 0, sizeof C);
        memset(S, 0, sizeof S);
        memset(E, 0, sizeof E);
        memset(T, 0, sizeof T);
        for (int i = 0; i < p; i++) T[i][i] = 1.0; /* (B^ xi^2)^n */
        double fc = 1.0, fs = 1.0, fe = 0.5;  /* 1/(2n)!, 1/(2n+1)!, 1/(2n+2)! */
        for (int n = 0; n < 40; n++) {
            double big = 0.0;
            for (int i = 0; i < p; i++)
                for (int j = 0; j < p; j++) {
                    C[i][j] += fc * T[i][j];
                    S[i][j] += fs * xi * T[i][j];
                    E[i][j] += fe * xi * xi * T[i][j];
                    if (cabs(T[i][j]) > big) big = cabs(T[i][j]);
                }
            if (big * fc < 1e-20) break;
            for (int i = 0; i < p; i++)
                for (int j = 0; j < p; j++) {
                    Tn[i][j] = 0.0;
                    for (int l = 0; l < p; l++) Tn[i][j] += T[i][l] * w->B[l][j] * xi * xi;
                }
            memcpy(T, Tn, sizeof T);
            fc /= (2.0 * n + 1.0) * (2.0 * n + 2.0);
            fs /= (2.0 * n + 2.0) * (2.0 * n + 3.0);
            fe /= (2.0 * n + 3.0) * (2.0 * n + 4.0);
        }
        for (int i = 0; i < p; i++) {
            for (int j = 0; j < p; j++) {
                double complex BS = 0.0;
                for (int l = 0; l < p; l++) BS += w->B[i][l] * S[l][j];
                ph[i][j] = C[i][j];
                ph[i][p + j] = w->ell0 * S[i][j];
                ph[p + i][j] = BS;
                ph[p + i][p + j] = w->ell0 * C[i][j];
                pc0[i] += E[i][j] * fh[j];
                pc0[p + i] += S[i][j] * fh[j];
            }
        }
        if (want_phys) {
            memcpy(M, ph, sizeof ph);
            memcpy(c0, pc0, sizeof pc0);
            return;
        }
        /* modal rows: q = P^-1 u^, q'/l = P^-1 u^' / l */
        for (int i = 0; i < p; i++) {
            for (int c = 0; c < 2 * p; c++) {
                double complex a = 0.0, d = 0.0;
                for (int j = 0; j < p; j++) {
                    a += w->Pinv[i][j] * ph[j][c];
                    d += w->Pinv[i][j] * ph[p + j][c];
                }
                M[2 * i][c] = a;
                M[2 * i + 1][c] = d / w->ell[i];
            }
            double complex a = 0.0, d = 0.0;
            for (int j = 0; j < p; j++) {
                a += w->Pinv[i][j] * pc0[j];
                d += w->Pinv[i][j] * pc0[p + j];
            }
            c0[2 * i] = a;
            c0[2 * i + 1] = d / w->ell[i];
        }
        return;
    }
    /* modal piece: mode i has unknowns (2i, 2i+1) */
    double complex mo[6][6], mc0[6];
    memset(mo, 0, sizeof mo);
    for (int i = 0; i < p; i++) {
        double l = w->ell[i], h = pc->h;
        double complex kap = w->kappa[i], lam = w->lam[i];
        if (creal(lam) * h > PDE_ANCHOR) {
            double complex e1 = cexp(-lam * xi), e2 = cexp(lam * (xi - h));
            mo[2 * i][2 * i] = e1;
            mo[2 * i][2 * i + 1] = e2;
            mo[2 * i + 1][2 * i] = -lam / l * e1;
            mo[2 * i + 1][2 * i + 1] = lam / l * e2;
            mc0[2 * i] = -g[i] / kap;
            mc0[2 * i + 1] = 0.0;
        } else {
            double complex C, S, E;
            prop_functions(kap, lam, xi, &C, &S, &E);
            mo[2 * i][2 * i] = C;
            mo[2 * i][2 * i + 1] = l * S;
            mo[2 * i + 1][2 * i] = kap * S / l;
            mo[2 * i + 1][2 * i + 1] = C;
            mc0[2 * i] = g[i] * E;
            mc0[2 * i + 1] = g[i] * S / l;
        }
    }
    if (!want_phys) {
        memcpy(M, mo, sizeof mo);
        memcpy(c0, mc0, sizeof mc0);
        return;
    }
    /* u^ = P q, u^' = P diag(l) (q'/l) */
    for (int j = 0; j < p; j++) {
        for (int c = 0; c < 2 * p; c++) {
            double complex a = 0.0, d = 0.0;
            for (int i = 0; i < p; i++) {
                a += w->P[j][i] * mo[2 * i][c];
                d += w->P[j][i] * w->ell[i] * mo[2 * i + 1][c];
            }
            M[j][c] = a;
            M[p + j][c] = d;
        }
        double complex a = 0.0, d = 0.0;
        for (int i = 0; i < p; i++) {
            a += w->P[j][i] * mc0[2 * i];
            d += w->P[j][i] * w->ell[i] * mc0[2 * i + 1];
        }
        c0[j] = a;
        c0[p + j] = d;
    }
}

static pl_status setup_frequency(pde_ws *w, double omega, pl_error *err)
{
    int p = w->p;
    double complex o2 = omega * omega;
    w->omega = omega;
    w->k2 = csqrt((double complex)(w->rho * omega * omega / w->EI));
    w->s2 = w->EI * w->k2;
    memset(w->B, 0, sizeof w->B);
    w->B[0][1] = w->k2;
    w->B[1][0] = w->k2;
    if (p == 2) {
        w->kappa[0] = w->k2;
        w->kappa[1] = -w->k2;
        w->P[0][0] = 1.0; w->P[0][1] = 1.0;
        w->P[1][0] = 1.0; w->P[1][1] = -1.0;
        w->Pinv[0][0] = 0.5; w->Pinv[0][1] = 0.5;
        w->Pinv[1][0] = 0.5; w->Pinv[1][1] = -0.5;
    } else {
        w->s3 = w->hL != 0.0 ? w->Delta * w->k2 / w->hL : w->Delta * w->k2;
        w->B[0][2] = -w->hL * w->s3 / w->Delta;
        w->B[2][1] = w->mu * o2 * w->hL * w->s2 / (w->Delta * w->s3);
        w->B[2][2] = -w->mu * o2 * w->c / w->Delta;
        lapack_complex_double a[9], ev[9], vl[1], lam[3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) a[i + 3 * j] = w->B[i][j];
        lapack_int info = LAPACKE_zgeev(LAPACK_COL_MAJOR, 'N', 'V', 3, a, 3, lam, vl, 1, ev, 3);
        if (info != 0)
            return pl_fail(err, PL_E_NUMERIC, "pde: eigenvalues of the field matrix failed at f = %.17g Hz",
                           omega / (2.0 * PL_PI));
        for (int i = 0; i < 3; i++) {
            w->kappa[i] = lam[i];
            for (int j = 0; j < 3; j++) w->P[j][i] = ev[j + 3 * i];
        }
        lapack_complex_double inv[9];
        lapack_int ipiv[3];
        memcpy(inv, ev, sizeof inv);
        double anorm = 0.0;
        for (int j = 0; j < 3; j++) {
            double s = 0.0;
            for (int i = 0; i < 3; i++) s += cabs(ev[i + 3 * j]);
            if (s > anorm) anorm = s;
        }
        double rcond = 0.0;
        info = LAPACKE_zgetrf(LAPACK_COL_MAJOR, 3, 3, inv, 3, ipiv);
        if (info == 0) info = LAPACKE_zgecon(LAPACK_COL_MAJOR, '1', 3, inv, 3, anorm, &rcond);
        if (info != 0 || rcond < 1e-10)
            return pl_fail(err, PL_E_NUMERIC,
                           "pde: mechanical and electrical wave numbers nearly coincide at f = %.17g Hz (eigenvector condition %.3g): the modal decoupling is not reliable there",
                           omega / (2.0 * PL_PI), rcond);
        LAPACKE_zgetri(LAPACK_COL_MAJOR, 3, inv, 3, ipiv);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) w->Pinv[i][j] = inv[i + 3 * j];
    }
    w->ell0 = 1.0 / w->L;
    for (int i = 0; i < p; i++) {
        w->lam[i] = csqrt(w->kappa[i]);
        double a = cabs(w->lam[i]);
        w->ell[i] = a > 1.0 / w->L ? a : 1.0 / w->L;
        if (w->ell[i] > w->ell0) w->ell0 = w->ell[i];
    }
    /* pieces: the root piece [0, delta] and the tip piece [L - delta, L] in physical fields
     * (|B^| delta^2 <= 1; one piece when the beam is that short), modal pieces between */
    double nb = 0.0;
    for (int i = 0; i < p; i++) {
        double s = 0.0;
        for (int j = 0; j < p; j++) s += cabs(w->B[i][j]);
        if (s > nb) nb = s;
    }
    double delta = nb * w->L * w->L <= 1.0 ? w->L : 1.0 / sqrt(nb);
    w->npc = 0;
    for (int k = 0; k < w->nseg; k++) {
        double a = w->x[k], b = w->x[k + 1];
        if (k == 0) {
            double e = a + delta < b ? a + delta : b;
            w->pc[w->npc++] = (pde_piece){a, e - a, w->v[k], 1};
            a = e;
        }
        if (a >= b) continue;
        if (k == w->nseg - 1) {
            double e = b - delta > a ? b - delta : a;
            if (e > a) w->pc[w->npc++] = (pde_piece){a, e - a, w->v[k], 0};
            w->pc[w->npc++] = (pde_piece){e, b - e, w->v[k], 2};
        } else {
            w->pc[w->npc++] = (pde_piece){a, b - a, w->v[k], 0};
        }
    }
    return PL_OK;
}

/* Band matrix entry (row r, column c) of the unfactored system in zgbtrf's layout. */
static double complex *at(pde_ws *w, int r, int c)
{
    int k = w->lu.k;
    return &w->lu.ab[(size_t)(2 * k + r - c) + (size_t)(3 * k + 1) * (size_t)c];
}

/* One boundary row at x = 0 (end = 0) or x = L (end = 1): sum_j alpha_j u^_j + delta_j u^'_j
 * = rhs, normalized by its largest coefficient. */
static void boundary_row(pde_ws *w, int row, int end, const double complex alpha[3],
                         const double complex delta[3], double complex rhs)
{
    int p = w->p, k = end ? w->npc - 1 : 0;
    double complex M[6][6], c0[6], coef[6];
    piece_state(w, k, end ? w->pc[k].h : 0.0, 1, M, c0);
    for (int c = 0; c < 2 * p; c++) {
        coef[c] = 0.0;
        for (int j = 0; j < p; j++) coef[c] += alpha[j] * M[j][c] + delta[j] * M[p + j][c];
    }
    for (int j = 0; j < p; j++) rhs -= alpha[j] * c0[j] + delta[j] * c0[p + j];
    double big = 0.0;
    for (int c = 0; c < 2 * p; c++)
        if (cabs(coef[c]) > big) big = cabs(coef[c]);
    for (int c = 0; c < 2 * p; c++) *at(w, row, 2 * p * k + c) = coef[c] / big;
    w->rhs[row] = rhs / big;
}

/* Assembles the global system at the current frequency; returns its 1-norm. */
static double assemble(pde_ws *w)
{
    int p = w->p, n = 2 * p * w->npc;
    pl_zbandlu_zero(&w->lu);
    memset(w->rhs, 0, sizeof(double complex) * (size_t)n);
    /* continuity of each mode's q and q'/l between pieces */
    for (int k = 0; k + 1 < w->npc; k++) {
        double complex Ma[6][6], ca[6], Mb[6][6], cb[6];
        piece_state(w, k, w->pc[k].h, 0, Ma, ca);
        piece_state(w, k + 1, 0.0, 0, Mb, cb);
        for (int r = 0; r < 2 * p; r++) {
            int row = p + 2 * p * k + r;
            double big = 0.0;
            for (int c = 0; c < 2 * p; c++) {
                if (cabs(Ma[r][c]) > big) big = cabs(Ma[r][c]);
                if (cabs(Mb[r][c]) > big) big = cabs(Mb[r][c]);
            }
            for (int c = 0; c < 2 * p; c++) {
                *at(w, row, 2 * p * k + c) = Ma[r][c] / big;
                *at(w, row, 2 * p * (k + 1) + c) = -Mb[r][c] / big;
            }
            w->rhs[row] = (cb[r] - ca[r]) / big;
        }
    }
    /* x = 0: Y - r Y' = 0; m - r m' + omega^2 I_h Y' = -tau (divided by s2); [G' = 0] */
    double mr = w->r > 0.0 ? -w->r : 0.0; /* +0 for r = 0 */
    double complex al[3] = {1.0, 0.0, 0.0}, de[3] = {mr, 0.0, 0.0};
    boundary_row(w, 0, 0, al, de, 0.0);
    al[0] = 0.0;
    al[1] = 1.0;
    de[0] = w->omega * w->omega * w->I_h / w->s2;
    de[1] = mr;
    boundary_row(w, 1, 0, al, de, -w->tau / w->s2);
    if (p == 3) {
        double complex a3[3] = {0.0, 0.0, 0.0}, d3[3] = {0.0, 0.0, 1.0};
        boundary_row(w, 2, 0, a3, d3, 0.0);
    }
    /* x = L: m = 0; m' + m3 omega^2 Y = -F (divided by s2); [G = 0] */
    int r0 = p + 2 * p * (w->npc - 1);
    double complex b1[3] = {0.0, 1.0, 0.0}, z3[3] = {0.0, 0.0, 0.0};
    boundary_row(w, r0, 1, b1, z3, 0.0);
    double complex b2[3] = {w->m3 * w->omega * w->omega / w->s2, 0.0, 0.0}, d2[3] = {0.0, 1.0, 0.0};
    boundary_row(w, r0 + 1, 1, b2, d2, -w->force / w->s2);
    if (p == 3) {
        double complex b3[3] = {0.0, 0.0, 1.0};
        boundary_row(w, r0 + 2, 1, b3, z3, 0.0);
    }
    double norm = 0.0;
    int k = w->lu.k;
    for (int c = 0; c < n; c++) {
        double s = 0.0;
        for (int r = c - k < 0 ? 0 : c - k; r <= c + k && r < n; r++) s += cabs(*at(w, r, c));
        if (s > norm) norm = s;
    }
    return norm;
}

/* Physical fields u^ and u^' at x = 0 (end = 0) or x = L (end = 1) from the solution. */
static void end_fields(const pde_ws *w, const double complex *sol, int end, double complex u[3],
                       double complex du[3])
{
    int p = w->p, k = end ? w->npc - 1 : 0;
    double complex M[6][6], c0[6];
    piece_state(w, k, end ? w->pc[k].h : 0.0, 1, M, c0);
    const double complex *x = sol + 2 * p * k;
    for (int j = 0; j < p; j++) {
        u[j] = c0[j];
        du[j] = c0[p + j];
        for (int c = 0; c < 2 * p; c++) {
            u[j] += M[j][c] * x[c];
            du[j] += M[p + j][c] * x[c];
        }
    }
}

static double complex output_value(const pde_ws *w, int output)
{
    double complex u0[3], d0[3], uL[3], dL[3];
    end_fields(w, w->rhs, 0, u0, d0);
    double complex theta = d0[0]; /* Y'(0) */
    if (output == PL_OUT_THETA) return theta;
    if (output == PL_OUT_TIP) {
        end_fields(w, w->rhs, 1, uL, dL);
        return uL[0] - (w->r + w->L) * theta; /* w(L) = y(L) - (r + L) theta */
    }
    /* root strain -(a/2 + c1) w''(0+), w'' = Y'' = (B^ u^ + f^)_1 */
    double complex fh[3];
    forcing(w, w->pc[0].V, fh);
    double complex ypp = fh[0];
    for (int j = 0; j < w->p; j++) ypp += w->B[0][j] * u0[j];
    return -w->ystrain * ypp;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}
pl_status pl_pde_freqresp(const pl_params *p, int input, int output, int with_mu,
                          const double *f_hz, int n, double *re, double *im, int *singular,
                          pl_error *err)
{
    pl_status st = pl_params_validate(p, err);
    if (st) return st;
    int np = p->n_patches;
    if (input < 0 || input > np + 1)
        return pl_fail(err, PL_E_INVALID, "pde: input = %d: out of range (allowed: 0 = torque, 1..%d = patch voltage, %d = tip force)",
                       input, np, np + 1);
    if (output < PL_OUT_THETA || output > PL_OUT_STRAIN)
        return pl_fail(err, PL_E_INVALID, "pde: output = %d: out of range (allowed: 0 = theta, 1 = tip, 2 = strain)", output);
    if (n < 0) return pl_fail(err, PL_E_INVALID, "pde: n = %d frequencies: out of range (allowed: >= 0)", n);
    for (int i = 0; i < n; i++)
        if (!isfinite(f_hz[i]) || !(f_hz[i] > 0.0))
            return pl_fail(err, PL_E_INVALID, "pde: frequency %d = %.17g Hz: out of range (allowed: a finite number > 0)",
                           i + 1, f_hz[i]);
    pl_derived d;
    pl_params_derive(p, &d);
    if (d.stability_case == 3 || d.EI_eff == 0.0)
        return pl_fail(err, PL_E_INVALID,
                       "pde: EI* = c_L - h_L^2/beta_L = %.6g N m^2 vanishes (h12 = %.17g V/m at its critical value): the linearized PDE is degenerate (stability case 3)",
                       d.EI_eff, p->h12);

    pde_ws w;
    memset(&w, 0, sizeof w);
    int bare = d.beta_L == 0.0; /* no piezo layers: mu_L = 0, the 2-field model is exact */
    w.p = with_mu && !bare ? 3 : 2;
    w.r = p->hub_radius;
    w.L = p->length;
    w.I_h = p->hub_inertia;
    w.m3 = p->tip_mass;
    w.rho = d.rho_L;
    w.EI = d.EI_eff;
    w.c = d.c_L;
    w.hL = d.h_L;
    w.beta = d.beta_L;
    w.mu = d.mu_L;
    w.b = p->b;
    w.Delta = d.c_L * d.beta_L - d.h_L * d.h_L;
    w.kv = bare ? 0.0 : p->b * d.h_L / d.beta_L;
    w.ystrain = 0.5 * p->a + p->c1;
    w.tau = input == 0 ? 1.0 : 0.0;
    w.force = input == np + 1 ? 1.0 : 0.0;

    /* segments: edges at 0, L and every patch end */
    double e[2 * PL_MAX_PATCHES + 2];
    int ne = 0;
    e[ne++] = 0.0;
    e[ne++] = w.L;
    for (int k = 0; k < np; k++) {
        e[ne++] = p->patch[k].x_start;
        e[ne++] = p->patch[k].x_end < w.L ? p->patch[k].x_end : w.L;
    }
    qsort(e, (size_t)ne, sizeof e[0], cmp_double);
    w.x[0] = 0.0;
    w.nseg = 0;
    for (int i = 1; i < ne; i++)
        if (e[i] - w.x[w.nseg] > 1e-12 * w.L) w.x[++w.nseg] = e[i];
    w.x[w.nseg] = w.L;
    for (int k = 0; k < w.nseg; k++) {
        double xm = 0.5 * (w.x[k] + w.x[k + 1]);
        w.v[k] = 0.0;
        if (input >= 1 && input <= np && xm > p->patch[input - 1].x_start &&
            xm < p->patch[input - 1].x_end)
            w.v[k] = 1.0;
    }

    int nmax = 2 * w.p * (w.nseg + 2); /* pieces: the segments, the root and tip pieces */
    st = pl_zbandlu_init(&w.lu, nmax, 3 * w.p - 1, err);
    if (st) return st;
    w.rhs = pl_calloc((size_t)nmax, sizeof(double complex));
    if (!w.rhs) {
        pl_zbandlu_free(&w.lu);
        return pl_fail(err, PL_E_NOMEM, "pde: out of memory for a system of order %d", nmax);
    }
    double first_singular = -1.0;
    for (int i = 0; i < n && st == PL_OK; i++) {
        double omega = 2.0 * PL_PI * f_hz[i];
        st = setup_frequency(&w, omega, err);
        if (st) break;
        int nn = 2 * w.p * w.npc;
        w.lu.n = nn;
        double anorm = assemble(&w);
        lapack_int info = LAPACKE_zgbtrf(LAPACK_COL_MAJOR, nn, nn, w.lu.k, w.lu.k,
                                         (lapack_complex_double *)w.lu.ab, 3 * w.lu.k + 1, w.lu.ipiv);
        double rcond = 0.0;
        if (info == 0)
            info = LAPACKE_zgbcon(LAPACK_COL_MAJOR, '1', nn, w.lu.k, w.lu.k,
                                  (const lapack_complex_double *)w.lu.ab, 3 * w.lu.k + 1, w.lu.ipiv,
                                  anorm, &rcond);
        if (info < 0) {
            st = pl_fail(err, PL_E_NUMERIC, "pde: LAPACK band factor failed at f = %.17g Hz", f_hz[i]);
            break;
        }
        int sing = info > 0 || !(rcond >= PDE_SINGULAR);
        double complex G = NAN;
        if (!sing) {
            pl_zbandlu_solve(&w.lu, w.rhs, 1);
            G = output_value(&w, output);
            if (!isfinite(creal(G)) || !isfinite(cimag(G))) sing = 1;
        }
        if (sing) {
            G = NAN;
            if (first_singular < 0.0) first_singular = f_hz[i];
        }
        re[i] = creal(G);
        im[i] = cimag(G);
        if (singular) singular[i] = sing;
    }
    pl_free(w.rhs);
    pl_zbandlu_free(&w.lu);
    if (st) return st;
    if (first_singular >= 0.0 && !singular)
        return pl_fail(err, PL_E_NUMERIC,
                       "pde: G(j omega) is singular at f = %.17g Hz (an undamped resonance of the exact model)",
                       first_singular);
    return PL_OK;
}
