/* Balanced truncation of the stable part of a state-space model, the unstable and marginal part
 * (the rigid hub mode: a double pole at s = 0) kept exactly (SLICOT AB09MD).
 *
 * A is split by an ordered, block-diagonal Schur form into the alpha-unstable part Gu (Re s >=
 * alpha, or |z| >= alpha in discrete time) and the alpha-stable part Gs, G = Gu + Gs; Gs is
 * balanced (square root method, after scaling A, B, C) and truncated to Gsr, and Gr = Gu + Gsr.
 * The H-infinity error ||G - Gr|| = ||Gs - Gsr|| lies between the first discarded Hankel singular
 * value of Gs and twice the sum of the discarded ones. D passes through unchanged. */
#include "design.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

pl_status pl_balred(int n, int m, int p, const double *A, const double *B, const double *C,
                    const double *D, double Ts, double alpha, int order, double tol, int *nr,
                    int *ns, double *Ar, double *Br, double *Cr, double *Dr, double *hsv,
                    double *bound, pl_error *err)
{
    pl_error_clear(err);
    const char *who = "balred";
    pl_status st;
    if ((st = pl_design_check_size(who, "n", n, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "m", m, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "p", p, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_ts(who, Ts, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "A", A, n, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "B", B, n, m, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, "C", C, p, n, err)) != PL_OK) return st;
    if (D && (st = pl_design_check_finite(who, "D", D, p, m, err)) != PL_OK) return st;
    if (order > n)
        return pl_fail(err, PL_E_INVALID,
                       "balred: order = %d (allowed: 0 .. n = %d, or < 0 to choose it by tol)",
                       order, n);
    if (!isfinite(tol))
        return pl_fail(err, PL_E_INVALID, "balred: tol = %g (allowed: a finite Hankel value)", tol);
    /* alpha: 0 selects sqrt(eps max(1, ||A||_1)) inside the boundary: a double eigenvalue on
     * the boundary (the rigid mode, a Jordan block) moves by about that much in rounding. */
    double anorm = LAPACKE_dlange(LAPACK_COL_MAJOR, '1', n, n, A, n);
    double shift = sqrt(DBL_EPSILON * fmax(1.0, anorm));
    if (Ts > 0.0) {
        if (alpha == 0.0 && shift >= 1.0)
            return pl_fail(err, PL_E_INVALID, "balred: ||A||_1 = %g is too large for the default "
                           "alpha in discrete time (pass 0 < alpha < 1)", anorm);
        if (alpha == 0.0) alpha = 1.0 - shift;
        if (!(alpha > 0.0 && alpha < 1.0))
            return pl_fail(err, PL_E_INVALID, "balred: alpha = %g (allowed in discrete time: 0 < "
                           "alpha < 1, the modulus below which poles are stable; 0: default)", alpha);
    } else {
        if (alpha == 0.0) alpha = -shift;
        if (!(alpha < 0.0) || !isfinite(alpha))
            return pl_fail(err, PL_E_INVALID, "balred: alpha = %g (allowed in continuous time: "
                           "alpha < 0, the real part below which poles are stable; 0: default)",
                           alpha);
    }
    if (!nr || !ns || !Ar || !Br || !Cr || !hsv)
        return pl_fail(err, PL_E_INVALID, "balred: an output array is NULL (nr, ns, Ar, Br, Cr "
                       "and hsv are required)");

    size_t nn = (size_t)n * (size_t)n, nm = (size_t)n * (size_t)m, pn = (size_t)p * (size_t)n;
    int mx = n > m ? n : m;
    if (p > mx) mx = p;
    int ldwork = n * (2 * n + mx + 5) + n * (n + 1) / 2;
    ldwork = 2 * (ldwork > 1 ? ldwork : 1) + 64 * n;
    double *w = pl_dalloc(nn + nm + pn + 2 * (size_t)n + (size_t)ldwork, err);
    if (!w) return PL_E_NOMEM;
    double *a = w, *b = a + nn, *c = b + nm, *h = c + pn, *dwork = h + 2 * (size_t)n;
    memcpy(a, A, nn * sizeof *a);
    memcpy(b, B, nm * sizeof *b);
    memcpy(c, C, pn * sizeof *c);
    int r = order >= 0 ? order : 0, s = 0, iwork = 0, iwarn = 0, info = 0;
    double t = order >= 0 ? 0.0 : tol;
    ab09md_(Ts > 0.0 ? "D" : "C", "B", "S", order >= 0 ? "F" : "A", &n, &m, &p, &r, &alpha, a, &n,
            b, &n, c, &p, &s, h, &t, &iwork, dwork, &ldwork, &iwarn, &info, 1, 1, 1, 1);
    if (info == 0 && iwarn == 0 && order >= 0 && r == n - s && s > 0) {
        /* Order = the unstable part alone: AB09MD returns before the Hankel values; they come
         * from a second run asked for one stable state more (the same split). */
        double *a2 = pl_dalloc(nn + nm + pn, err);
        if (!a2) {
            st = PL_E_NOMEM;
            goto done;
        }
        double *b2 = a2 + nn, *c2 = b2 + nm;
        memcpy(a2, A, nn * sizeof *a2);
        memcpy(b2, B, nm * sizeof *b2);
        memcpy(c2, C, pn * sizeof *c2);
        int r2 = r + 1, s2 = 0, iwarn2 = 0, info2 = 0;
        ab09md_(Ts > 0.0 ? "D" : "C", "B", "S", "F", &n, &m, &p, &r2, &alpha, a2, &n, b2, &n, c2,
                &p, &s2, h, &t, &iwork, dwork, &ldwork, &iwarn2, &info2, 1, 1, 1, 1);
        pl_free(a2);
        if (info2 != 0 || s2 != s) info = info2 != 0 ? info2 : 2;
    }
    if (info != 0) {
        static const char *why[] = {
            "",
            "the ordered Schur form of A failed",
            "the stable and unstable parts cannot be separated: eigenvalues too close to alpha",
            "the Hankel singular values failed",
        };
        st = pl_fail(err, PL_E_NUMERIC, "balred: %s (SLICOT AB09MD info %d)",
                     info > 0 && info <= 3 ? why[info] : "bad argument", info);
        goto done;
    }
    int nu = n - s;
    /* AB09MD warns (iwarn 2) of an order below the unstable part, except when there is no
     * stable part at all (every pole marginal, an undamped model): then it returns the full
     * order silently. Both are the same refusal. */
    if (iwarn == 2 || (order >= 0 && order < nu)) {
        st = pl_fail(err, PL_E_INVALID,
                     "balred: order = %d is below the %d states of the unstable and marginal part "
                     "(%s >= %g), which are kept exactly (allowed: order >= %d)",
                     order, nu, Ts > 0.0 ? "|z|" : "Re s", alpha, nu);
        goto done;
    }
    /* leading r x r, r x m and p x r parts, compacted to leading dimension r */
    for (int j = 0; j < r; j++)
        for (int i = 0; i < r; i++) PL_AT(Ar, r, i, j) = PL_AT(a, n, i, j);
    for (int j = 0; j < m; j++)
        for (int i = 0; i < r; i++) PL_AT(Br, r, i, j) = PL_AT(b, n, i, j);
    memcpy(Cr, c, (size_t)p * (size_t)r * sizeof *Cr);
    if (Dr) {
        if (D) memcpy(Dr, D, (size_t)p * (size_t)m * sizeof *Dr);
        else memset(Dr, 0, (size_t)p * (size_t)m * sizeof *Dr);
    }
    memcpy(hsv, h, (size_t)s * sizeof *hsv);
    if (bound) {
        double sum = 0.0;
        for (int k = r - nu; k < s; k++) sum += h[k];
        *bound = 2.0 * sum;
    }
    *nr = r;
    *ns = s;
done:
    pl_free(w);
    return st;
}
