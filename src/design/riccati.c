/* Linear quadratic regulator and steady-state Kalman filter from the algebraic Riccati equation
 * (SLICOT SB02OD, generalized Schur method), continuous or discrete time. The Kalman gain is the
 * transposed regulator gain of the dual problem (A', C', G Qn G', Rn, G Nn).
 *
 * Before the solve, the problem is tested: (A, B) stabilizable and (Qt, A - B R^-1 N')
 * detectable, Qt = Q - N R^-1 N', each by the orthogonal staircase form (no mode outside the
 * stable region may be unreachable). It is solved in states scaled by powers of 2 chosen from A
 * and then from the solution itself (are_solve). After it, the closed-loop poles eig(A - B K)
 * are computed on their own and must be stable, and the residual must be small. */
#include "design.h"

#include <cblas.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* How one Riccati problem names its failures (the regulator, or the filter as its dual): the
 * pair that is not stabilizable (detectable) and what the mode lacks. */
typedef struct are_words {
    const char *who;
    const char *unstabilizable, *unreached;
    const char *undetectable, *unseen;
} are_words;

static const are_words LQR_WORDS = {
    "lqr",
    "(A, B) is not stabilizable", "is not reached by any input",
    "(Q, A) is not detectable",
    "has no weight in Q (weight a state or an output that moves with it)",
};
static const are_words KALMAN_WORDS = {
    "kalman",
    "(C, A) is not detectable", "is not seen by any measurement",
    "(A, G) is not stabilizable", "is not driven by the process noise G w",
};

/* Stabilizability of (A, B) and detectability of (Qt, At), Qt = Q - N R^-1 N', At = A - B R^-1 N'
 * (the weight and dynamics once the cross term is completed to a square): no mode outside the
 * stable region may be unreachable, by the staircase form. Modes are named in the caller's
 * states x = diag(d) x~: a left eigenvector w~ of the scaled A is w = w~ / d there, a right one
 * v~ is v = d v~. */
static pl_status are_check(const are_words *words, int n, int m, const double *A, const double *B,
                           const double *Q, const double *R, const double *N, double Ts,
                           const double *d, pl_error *err)
{
    const char *who = words->who;
    size_t nn = (size_t)n * (size_t)n, nm = (size_t)n * (size_t)m, mm = (size_t)m * (size_t)m;
    double *w = pl_dalloc(4 * nn + nm + mm + 2 * (size_t)n, err);
    if (!w) return PL_E_NOMEM;
    double *Rc = w, *Y = Rc + mm, *At = Y + nm, *Qt = At + nn, *Cq = Qt + nn, *Att = Cq + nn,
           *ev = Att + nn, *inv_d = ev + n;
    pl_status st = PL_OK;
    char mode[160];

    /* Rc = chol(R); Y = R^-1 N'; At = A - B Y; Qt = Q - N Y */
    memcpy(Rc, R, mm * sizeof *Rc);
    LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', m, Rc, m);
    memcpy(At, A, nn * sizeof *At);
    memcpy(Qt, Q, nn * sizeof *Qt);
    if (N) {
        for (int i = 0; i < n; i++)
            for (int j = 0; j < m; j++) PL_AT(Y, m, j, i) = PL_AT(N, n, i, j);
        LAPACKE_dpotrs(LAPACK_COL_MAJOR, 'U', m, n, Rc, m, Y, m);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, m, -1.0, B, n, Y, m, 1.0, At, n);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, m, -1.0, N, n, Y, m, 1.0, Qt, n);
    }
    /* Cq' (n x r): Qt = Cq' Cq from the eigenvectors of Qt with eigenvalues above the noise */
    if (LAPACKE_dsyev(LAPACK_COL_MAJOR, 'V', 'U', n, Qt, n, ev) != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "%s: the eigenvalues of the state weight failed", who);
        goto done;
    }
    int r = 0;
    double evmax = fmax(fabs(ev[0]), fabs(ev[n - 1]));
    for (int k = 0; k < n; k++) {
        if (ev[k] <= 1e3 * n * DBL_EPSILON * evmax) continue;
        double s = sqrt(ev[k]);
        for (int i = 0; i < n; i++) PL_AT(Cq, n, i, r) = s * PL_AT(Qt, n, i, k);
        r++;
    }
    if (r == 0) { /* no weight at all: every mode of At must be stable */
        memset(Cq, 0, (size_t)n * sizeof *Cq);
        r = 1;
    }
    for (int i = 0; i < n; i++) inv_d[i] = 1.0 / d[i];
    int f = pl_design_unreachable_mode(who, n, m, A, B, Ts, inv_d, mode, sizeof mode, err);
    if (f > 0)
        st = pl_fail(err, PL_E_INVALID, "%s: %s: the mode at %s %s", who, words->unstabilizable,
                     mode, words->unreached);
    if (f == 0) { /* the dual pair (At', Cq') */
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) PL_AT(Att, n, i, j) = PL_AT(At, n, j, i);
        f = pl_design_unreachable_mode(who, n, r, Att, Cq, Ts, d, mode, sizeof mode, err);
        if (f > 0)
            st = pl_fail(err, PL_E_INVALID, "%s: %s: the mode at %s %s", who, words->undetectable,
                         mode, words->unseen);
    }
    if (f < 0) st = err ? err->status : PL_E_NUMERIC;
done:
    pl_free(w);
    return st;
}

/* Solves the ARE of (A, B, Q, R, N) (all checked) in the coordinates x = diag(d) x~, writes K
 * (m x n), X (n x n) and the sorted closed-loop poles (may be NULL), all of the scaled problem;
 * d names the modes in the original states. checks: test stabilizability and detectability
 * first (they do not depend on the scaling). */
static pl_status are_solve_scaled(const are_words *words, int checks, int n, int m, const double *A,
                                  const double *B, const double *Q, const double *R,
                                  const double *N, double Ts, const double *d, double *K,
                                  double *X, double *pre, double *pim, pl_error *err)
{
    const char *who = words->who;
    size_t nn = (size_t)n * (size_t)n, nm = (size_t)n * (size_t)m, mm = (size_t)m * (size_t)m;
    int n2 = 2 * n, nnm = 2 * n + m;
    int ldwork = 7 * (2 * n + 1) + 16;
    if (16 * n > ldwork) ldwork = 16 * n;
    if (nnm > ldwork) ldwork = nnm;
    if (3 * m > ldwork) ldwork = 3 * m;
    ldwork += 64 * nnm; /* room for blocked QZ */
    size_t total = 3 * nn + 3 * nm + 2 * mm + 2 * (size_t)n + 3 * (size_t)n2 +
                   (size_t)nnm * (size_t)nnm * 2 + (size_t)n2 * (size_t)n2 + (size_t)ldwork;
    double *w = pl_dalloc(total, err);
    int liwork = (m > n2 ? m : n2) + 1;
    int *iw = pl_calloc((size_t)liwork + (size_t)n2, sizeof *iw);
    if (!w || !iw) {
        pl_free(w);
        pl_free(iw);
        return pl_fail(err, PL_E_NOMEM, "%s: out of memory (n = %d, m = %d)", who, n, m);
    }
    double *Qc = w, *Rc = Qc + nn, *Nc = Rc + mm, *Xs = Nc + nm, *Y = Xs + nn, *M = Y + nm,
           *H = M + nm, *Acl = H + mm, *re = Acl + nn, *im = re + n, *alfar = im + n,
           *alfai = alfar + n2, *beta = alfai + n2, *S = beta + n2,
           *T = S + (size_t)nnm * (size_t)nnm, *U = T + (size_t)nnm * (size_t)nnm,
           *dwork = U + (size_t)n2 * (size_t)n2;
    int *iwork = iw, *bwork = iw + liwork;
    pl_status st = PL_OK;

    if (checks && (st = are_check(words, n, m, A, B, Q, R, N, Ts, d, err)) != PL_OK) goto done;

    /* SB02OD modifies Q, R and N internally (restored on exit): pass copies. */
    memcpy(Qc, Q, nn * sizeof *Qc);
    memcpy(Rc, R, mm * sizeof *Rc);
    if (N) memcpy(Nc, N, nm * sizeof *Nc);
    int p = 0, info = 0, ldl = N ? n : 1;
    double rcond = 0.0, tol = 0.0;
    sb02od_(Ts > 0.0 ? "D" : "C", "B", "N", "U", N ? "N" : "Z", "S", &n, &m, &p, A, &n, B, &n, Qc,
            &n, Rc, &m, Nc, &ldl, &rcond, Xs, &n, alfar, alfai, beta, S, &nnm, T, &nnm, U, &n2, &tol,
            iwork, dwork, &ldwork, bwork, &info, 1, 1, 1, 1, 1, 1);
    if (info == 4 || info == 5) {
        /* The pencil's eigenvalues come in pairs s, -s (z, 1/z): one on the boundary splits no
         * way. Name the closest to it. */
        int kb = -1;
        double best = INFINITY;
        for (int k = 0; k < n2; k++) {
            if (!(fabs(beta[k]) > DBL_EPSILON * hypot(alfar[k], alfai[k]))) continue;
            double zr = alfar[k] / beta[k], zi = alfai[k] / beta[k];
            double dist = Ts > 0.0 ? fabs(hypot(zr, zi) - 1.0) : fabs(zr) / fmax(1.0, hypot(zr, zi));
            if (dist < best) best = dist, kb = k;
        }
        char pole[64] = "?";
        if (kb >= 0)
            pl_design_format_pole(pole, sizeof pole, alfar[kb] / beta[kb], alfai[kb] / beta[kb], Ts);
        st = pl_fail(err, PL_E_NUMERIC,
                     "%s: the Riccati equation has no stabilizing solution to working precision: "
                     "its Hamiltonian has the eigenvalue %s on the stability boundary (a lightly "
                     "damped mode that the inputs barely move or the weights barely see; damping "
                     "or a weight on it helps) (SLICOT SB02OD info %d)", who, pole, info);
        goto done;
    }
    if (info != 0) {
        static const char *why[] = {
            "",
            "the extended matrix pencil is singular",
            "the QZ algorithm failed",
            "reordering the generalized Schur form failed",
            "",
            "",
            /* one literal: clang warns of concatenation inside an array of strings */
            "the stable deflating subspace is singular (a mode not stabilizable or not detectable to working precision)",
        };
        st = pl_fail(err, PL_E_NUMERIC, "%s: the Riccati equation has no stabilizing solution: "
                     "%s (SLICOT SB02OD info %d)", who, info > 0 && info <= 6 ? why[info] : "bad argument",
                     info);
        goto done;
    }
    /* X = (X + X') / 2: SB02OD solves U1' X = U2', symmetric up to rounding. */
    for (int j = 0; j < n; j++)
        for (int i = 0; i < j; i++) {
            double v = 0.5 * (PL_AT(Xs, n, i, j) + PL_AT(Xs, n, j, i));
            PL_AT(Xs, n, i, j) = PL_AT(Xs, n, j, i) = v;
        }

    /* continuous: K = R^-1 (B'X + N');  discrete: K = (R + B'XB)^-1 (B'XA + N') */
    memcpy(H, R, mm * sizeof *H);
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, m, n, n, 1.0, B, n, Xs, n, 0.0, Y, m); /* B'X */
    if (Ts > 0.0) {
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, m, n, n, 1.0, Y, m, A, n, 0.0, M, m);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, m, m, n, 1.0, Y, m, B, n, 1.0, H, m);
    } else {
        memcpy(M, Y, nm * sizeof *M);
    }
    if (N)
        for (int i = 0; i < n; i++)
            for (int j = 0; j < m; j++) PL_AT(M, m, j, i) += PL_AT(N, n, i, j);
    if (LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', m, n, H, m, M, m) != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "%s: R + B'XB is not positive definite to working precision",
                     who);
        goto done;
    }

    /* The closed loop A - B K, stable with the margin of its size. */
    memcpy(Acl, A, nn * sizeof *Acl);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, m, -1.0, B, n, M, m, 1.0, Acl, n);
    double margin = fmax(pl_design_margin(n, A), pl_design_margin(n, Acl));
    if ((st = pl_design_eig(who, n, Acl, re, im, err)) != PL_OK) goto done;
    for (int k = 0; k < n; k++)
        if (!pl_design_is_stable(re[k], im[k], Ts, margin)) {
            char pole[64];
            pl_design_format_pole(pole, sizeof pole, re[k], im[k], Ts);
            st = pl_fail(err, PL_E_NUMERIC,
                         "%s: the closed-loop pole %s is not stable (%s): the Riccati solution "
                         "does not stabilize to working precision", who, pole,
                         Ts > 0.0 ? "|z| must be < 1" : "Re s must be < 0");
            goto done;
        }
    memcpy(K, M, nm * sizeof *K);
    if (X) memcpy(X, Xs, nn * sizeof *X);
    if (pre) memcpy(pre, re, (size_t)n * sizeof *pre);
    if (pim) memcpy(pim, im, (size_t)n * sizeof *pim);
done:
    pl_free(w);
    pl_free(iw);
    return st;
}

/* A~ = D^-1 A D, B~ = D^-1 B, Q~ = D Q D, N~ = D N for x = D x~, D = diag(d). */
static void scale_problem(int n, int m, const double *A, const double *B, const double *Q,
                          const double *N, const double *d, double *As, double *Bs, double *Qs,
                          double *Ns)
{
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            PL_AT(As, n, i, j) = PL_AT(A, n, i, j) / d[i] * d[j];
            PL_AT(Qs, n, i, j) = d[i] * PL_AT(Q, n, i, j) * d[j];
        }
    for (int j = 0; j < m; j++)
        for (int i = 0; i < n; i++) {
            PL_AT(Bs, n, i, j) = PL_AT(B, n, i, j) / d[i];
            if (N) PL_AT(Ns, n, i, j) = PL_AT(N, n, i, j) * d[i];
        }
}

/* ||residual||_F / (sum of the norms of its terms) of the Riccati equation at X (see pl_lqr). */
static double are_residual(int n, int m, const double *A, const double *B, const double *Q,
                           const double *R, const double *N, double Ts, const double *X,
                           pl_error *err)
{
    size_t nn = (size_t)n * (size_t)n, nm = (size_t)n * (size_t)m, mm = (size_t)m * (size_t)m;
    double *w = pl_dalloc(3 * nn + 3 * nm + mm, err);
    if (!w) return INFINITY;
    double *res = w, *T1 = res + nn, *T2 = T1 + nn, *F = T2 + nn, *G = F + nm, *XB = G + nm, *H = XB + nm;
    double fq = LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, Q, n), scale;
    /* F = XB + N (continuous) or A'XB + N (discrete); H = R (+ B'XB) */
    memcpy(H, R, mm * sizeof *H);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, m, n, 1.0, X, n, B, n, 0.0, XB, n);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, n, 1.0, X, n, A, n, 0.0, T2, n); /* XA */
    if (Ts > 0.0) {
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, n, m, n, 1.0, A, n, XB, n, 0.0, F, n);
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, m, m, n, 1.0, B, n, XB, n, 1.0, H, m);
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, n, n, n, 1.0, A, n, T2, n, 0.0, T1, n); /* A'XA */
        scale = LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, T1, n) +
                LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, X, n) + fq;
        for (size_t k = 0; k < nn; k++) res[k] = T1[k] - X[k] + Q[k];
    } else {
        memcpy(F, XB, nm * sizeof *F);
        scale = 2.0 * LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, T2, n) + fq;
        for (int j = 0; j < n; j++) /* XA + (XA)' + Q */
            for (int i = 0; i < n; i++)
                PL_AT(res, n, i, j) = PL_AT(T2, n, i, j) + PL_AT(T2, n, j, i) + PL_AT(Q, n, i, j);
    }
    if (N)
        for (size_t k = 0; k < nm; k++) F[k] += N[k];
    /* res -= F H^-1 F' */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < m; j++) PL_AT(G, m, j, i) = PL_AT(F, n, i, j);
    double r = INFINITY;
    if (LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', m, n, H, m, G, m) == 0) {
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, m, 1.0, F, n, G, m, 0.0, T1, n);
        scale += LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, T1, n);
        for (size_t k = 0; k < nn; k++) res[k] -= T1[k];
        r = LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, res, n) / (scale > 0.0 ? scale : 1.0);
    }
    pl_free(w);
    return r;
}

/* The problem solved in scaled states x = D x~ (then X = D^-1 X~ D^-1, K = K~ D^-1), D = diag(d)
 * of powers of 2 (exact in binary). The Schur method is accurate for the problem it is given
 * when that problem is well scaled, and the flexible link's states differ in scale by many
 * decades: D starts from LAPACK dgebal (rows and columns of A of comparable norms) and is then
 * corrected from each solution so that X~ gets a unit diagonal (an equilibrated solution), the
 * problem solved again, until D no longer changes (at most 4 solves; a failed later solve keeps
 * the previous one). On the reduced FEM with 8 elements and stiffness damping the Riccati
 * residual goes from 0.7 (dgebal alone) to 4e-8 and 3e-10 of its terms. A final residual above
 * 1e-6 is refused: the gain would not be worth its digits. */
static pl_status are_solve(const are_words *words, int n, int m, const double *A, const double *B,
                           const double *Q, const double *R, const double *N, double Ts,
                           double *K, double *X, double *pre, double *pim, pl_error *err)
{
    size_t nn = (size_t)n * (size_t)n, nm = (size_t)n * (size_t)m;
    double *w = pl_dalloc(4 * nn + 4 * nm + 4 * (size_t)n, err);
    if (!w) return PL_E_NOMEM;
    double *As = w, *Qs = As + nn, *Xs = Qs + nn, *X2 = Xs + nn, *Bs = X2 + nn, *Ns = Bs + nm,
           *Ks = Ns + nm, *K2 = Ks + nm, *d = K2 + nm, *d2 = d + n, *p2r = d2 + n, *p2i = p2r + n;
    memcpy(As, A, nn * sizeof *As);
    lapack_int ilo = 1, ihi = n;
    if (LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', n, As, n, &ilo, &ihi, d2) != 0) {
        pl_free(w);
        return pl_fail(err, PL_E_NUMERIC, "%s: balancing A failed (LAPACK dgebal)", words->who);
    }
    pl_status st = PL_OK;
    for (int pass = 0; pass < 4; pass++) {
        pl_error e2;
        scale_problem(n, m, A, B, Q, N, d2, As, Bs, Qs, Ns);
        pl_status s2 = are_solve_scaled(words, pass == 0, n, m, As, Bs, Qs, R, N ? Ns : NULL, Ts,
                                        d2, K2, X2, p2r, p2i, pass == 0 ? err : &e2);
        if (s2 != PL_OK) {
            if (pass == 0) st = s2;
            break;
        }
        memcpy(d, d2, (size_t)n * sizeof *d);
        memcpy(Ks, K2, nm * sizeof *Ks);
        memcpy(Xs, X2, nn * sizeof *Xs);
        if (pre) memcpy(pre, p2r, (size_t)n * sizeof *pre);
        if (pim) memcpy(pim, p2i, (size_t)n * sizeof *pim);
        int changed = 0;
        for (int i = 0; i < n; i++) {
            double x = PL_AT(Xs, n, i, i);
            int e = x > 0.0 && isfinite(x) ? (int)lround(-0.5 * log2(x)) : 0;
            e = e > 40 ? 40 : e < -40 ? -40 : e;
            d2[i] = ldexp(d[i], e);
            changed |= e != 0;
        }
        if (!changed) break;
    }
    if (st == PL_OK) {
        /* the residual of the kept solution, in its own scaled coordinates */
        scale_problem(n, m, A, B, Q, N, d, As, Bs, Qs, Ns);
        double res = are_residual(n, m, As, Bs, Qs, R, N ? Ns : NULL, Ts, Xs, err);
        if (!(res <= 1e-6)) {
            st = pl_fail(err, PL_E_NUMERIC,
                         "%s: the Riccati solution leaves a residual of %.2g of its terms: the "
                         "problem is too ill-conditioned for a trustworthy gain", words->who, res);
        } else {
            for (int j = 0; j < n; j++)
                for (int i = 0; i < m; i++) PL_AT(K, m, i, j) = PL_AT(Ks, m, i, j) / d[j];
            if (X)
                for (int j = 0; j < n; j++)
                    for (int i = 0; i < n; i++) PL_AT(X, n, i, j) = PL_AT(Xs, n, i, j) / (d[i] * d[j]);
        }
    }
    pl_free(w);
    return st;
}

pl_status pl_lqr(int n, int m, const double *A, const double *B, const double *Q, const double *R,
                 const double *N, double Ts, double *K, double *X, double *poles_re,
                 double *poles_im, pl_error *err)
{
    pl_error_clear(err);
    const char *who = "lqr";
    pl_status st;
    if ((st = pl_design_check_size(who, "n", n, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "m", m, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_ts(who, Ts, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "A", A, n, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "B", B, n, m, err)) != PL_OK) return st;
    if ((st = pl_design_check_weights(who, "Q", "R", "N", n, m, Q, R, N, err)) != PL_OK) return st;
    if (!K) return pl_fail(err, PL_E_INVALID, "lqr: K is NULL (an m x n array is required)");
    return are_solve(&LQR_WORDS, n, m, A, B, Q, R, N, Ts, K, X, poles_re, poles_im, err);
}

pl_status pl_kalman(int n, int mw, int p, const double *A, const double *G, const double *C,
                    const double *Qn, const double *Rn, const double *Nn, double Ts, double *L,
                    double *P, double *poles_re, double *poles_im, pl_error *err)
{
    pl_error_clear(err);
    const char *who = "kalman";
    pl_status st;
    if ((st = pl_design_check_size(who, "n", n, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "mw", mw, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "p", p, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_ts(who, Ts, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "A", A, n, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "G", G, n, mw, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "C", C, p, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_weights(who, "Qn", "Rn", "Nn", mw, p, Qn, Rn, Nn, err)) != PL_OK)
        return st;
    if (!L) return pl_fail(err, PL_E_INVALID, "kalman: L is NULL (an n x p array is required)");

    /* The dual regulator: A' and C' with Q = G Qn G', R = Rn, N = G Nn. */
    size_t nn = (size_t)n * (size_t)n, np = (size_t)n * (size_t)p;
    double *w = pl_dalloc(2 * nn + 3 * np + (size_t)n * (size_t)mw, err);
    if (!w) return PL_E_NOMEM;
    double *At = w, *Qd = At + nn, *Ct = Qd + nn, *Nd = Ct + np, *Kd = Nd + np, *GQ = Kd + np;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) PL_AT(At, n, i, j) = PL_AT(A, n, j, i);
    for (int j = 0; j < p; j++)
        for (int i = 0; i < n; i++) PL_AT(Ct, n, i, j) = PL_AT(C, p, j, i);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, mw, mw, 1.0, G, n, Qn, mw, 0.0, GQ, n);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasTrans, n, n, mw, 1.0, GQ, n, G, n, 0.0, Qd, n);
    for (int j = 0; j < n; j++) /* exactly symmetric */
        for (int i = 0; i < j; i++) PL_AT(Qd, n, j, i) = PL_AT(Qd, n, i, j);
    if (Nn) cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, p, mw, 1.0, G, n, Nn, mw, 0.0, Nd, n);
    st = are_solve(&KALMAN_WORDS, n, p, At, Ct, Qd, Rn, Nn ? Nd : NULL, Ts, Kd, P, poles_re,
                   poles_im, err);
    if (st == PL_OK)
        for (int j = 0; j < p; j++)
            for (int i = 0; i < n; i++) PL_AT(L, n, i, j) = PL_AT(Kd, p, j, i);
    pl_free(w);
    return st;
}
