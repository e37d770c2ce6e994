/* The LQG controller: the regulator gain K on the state estimate of the Kalman filter L, as one
 * linear controller from the measurements y to the inputs u:
 *
 *   continuous   xc' = Ac xc + Bc y          discrete   xc[k+1] = Ac xc[k] + Bc y[k]
 *   u = Cc xc + Dc y,   Ac = A - B K - L C + L D K,  Bc = L,  Cc = -K,  Dc = 0,
 *
 * the estimator x^' = A x^ + B u + L (y - C x^ - D u) with u = -K x^ (in discrete time the
 * one-step predictor, L from pl_kalman). The closed loop with the plant is checked: its poles are
 * those of A - B K and A - L C. */
#include "design.h"

#include <cblas.h>
#include <math.h>
#include <string.h>

pl_status pl_lqg(int n, int m, int p, const double *A, const double *B, const double *C,
                 const double *D, const double *K, const double *L, double Ts, double *Ac,
                 double *Bc, double *Cc, double *Dc, double *poles_re, double *poles_im,
                 pl_error *err)
{
    pl_error_clear(err);
    const char *who = "lqg";
    pl_status st;
    if ((st = pl_design_check_size(who, "n", n, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "m", m, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "p", p, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_ts(who, Ts, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "A", A, n, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "B", B, n, m, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "C", C, p, n, err)) != PL_OK) return st;
    if (D && (st = pl_design_check_finite(who, "D", D, p, m, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "K", K, m, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "L", L, n, p, err)) != PL_OK) return st;
    if (!Ac || !Bc || !Cc)
        return pl_fail(err, PL_E_INVALID, "lqg: %s is NULL (the controller matrices are required)",
                       !Ac ? "Ac" : !Bc ? "Bc" : "Cc");

    size_t nn = (size_t)n * (size_t)n, n2 = 2 * (size_t)n;
    double *w = pl_dalloc(nn + (size_t)p * (size_t)n + n2 * n2 + 2 * n2, err);
    if (!w) return PL_E_NOMEM;
    double *a = w, *DK = a + nn, *cl = DK + (size_t)p * (size_t)n, *re = cl + n2 * n2, *im = re + n2;

    /* Ac = A - B K - L (C - D K) */
    memcpy(a, A, nn * sizeof *a);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, m, -1.0, B, n, K, m, 1.0, a, n);
    memcpy(DK, C, (size_t)p * (size_t)n * sizeof *DK);
    if (D) cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, p, n, m, -1.0, D, p, K, m, 1.0, DK, p);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, p, -1.0, L, n, DK, p, 1.0, a, n);

    /* The closed loop on [x; xc]: [A, B Cc; Bc C, Ac + Bc D Cc] = [A, -B K; L C, A - B K - L C]. */
    int N2 = 2 * n;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            PL_AT(cl, N2, i, j) = PL_AT(A, n, i, j);
            PL_AT(cl, N2, n + i, n + j) = PL_AT(a, n, i, j);
        }
    /* -B K into the (1,2) block, L C into the (2,1) block */
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double bk = 0.0, lc = 0.0;
            for (int k = 0; k < m; k++) bk += PL_AT(B, n, i, k) * PL_AT(K, m, k, j);
            for (int k = 0; k < p; k++) lc += PL_AT(L, n, i, k) * PL_AT(C, p, k, j);
            PL_AT(cl, N2, i, n + j) = -bk;
            PL_AT(cl, N2, n + i, j) = lc;
        }
    /* Ac + Bc D Cc = Ac - L D K: add it back to the (2,2) block */
    if (D)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                double s = 0.0;
                for (int k = 0; k < p; k++)
                    for (int l = 0; l < m; l++)
                        s += PL_AT(L, n, i, k) * PL_AT(D, p, k, l) * PL_AT(K, m, l, j);
                PL_AT(cl, N2, n + i, n + j) -= s;
            }
    if ((st = pl_design_eig(who, N2, cl, re, im, err)) != PL_OK) goto done;
    double margin = pl_design_margin(N2, cl);
    for (int k = 0; k < N2; k++)
        if (!pl_design_is_stable(re[k], im[k], Ts, margin)) {
            char pole[64];
            pl_design_format_pole(pole, sizeof pole, re[k], im[k], Ts);
            st = pl_fail(err, PL_E_INVALID,
                         "lqg: the closed loop of the plant and the controller is not stable: pole "
                         "%s (K must stabilize A - B K and L stabilize A - L C, e.g. from pl_lqr "
                         "and pl_kalman on this plant)", pole);
            goto done;
        }
    memcpy(Ac, a, nn * sizeof *Ac);
    memcpy(Bc, L, (size_t)n * (size_t)p * sizeof *Bc);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < m; i++) PL_AT(Cc, m, i, j) = -PL_AT(K, m, i, j);
    if (Dc) memset(Dc, 0, (size_t)m * (size_t)p * sizeof *Dc);
    if (poles_re) memcpy(poles_re, re, n2 * sizeof *poles_re);
    if (poles_im) memcpy(poles_im, im, n2 * sizeof *poles_im);
done:
    pl_free(w);
    return st;
}
