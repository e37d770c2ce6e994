/* Transmission zeros of one input/output channel of the linearized system at rest.
 *
 * The zeros are the s for which [[s^2 M + s D + K, -b], [c, 0]] [q; u] = 0 has a solution with
 * (q, u) != 0: with x = [q; v], v = s q, the generalized eigenvalues of the pencil (A, E),
 *     A = [[0, I, 0], [-K, -D, b], [c, 0, 0]],  E = blockdiag(I, M, 0)     (order 2n + 1),
 * whose finite eigenvalues are the roots of c adj(s^2 M + s D + K) b = C adj(sI - A1) B, a
 * polynomial of degree 2n - r with leading coefficient the Markov parameter C A1^(r-1) B (A1, B,
 * C the first-order state space). So exactly 2n - r of the 2n + 1 eigenvalues are finite: those
 * of smallest modulus are kept. The relative degree r is the first k with C A1^(k-1) B not zero
 * to 1e-8 of the size of its terms (C B = 0 always: position outputs).
 *
 * QZ computes every eigenvalue to eps times the norm of the pencil, so the zeros of the low modes
 * of a fine mesh, and the high real pairs of a non-collocated channel, lose digits. Undamped
 * (D = 0), G is real on both axes: G(j omega) = c (K - omega^2 M)^-1 b and G(sigma) =
 * c (K + sigma^2 M)^-1 b, and a zero on an axis is a sign change there. Each zero within 1e-3 of
 * the imaginary axis is bracketed (up to 1e-4 relative around the QZ value) and refined by the
 * Illinois method on pl_freqresp; each real zero sigma > 0 likewise (up to 1e-2: K + sigma^2 M is
 * positive definite when stable, no pole lies there) on pl_freq_real_axis, and its mirror set
 * to -sigma. Accurate to the model at any size; a root is kept only if |G| there is below |G|
 * at the bracket's ends (a sign change across a pole is rejected), the QZ value otherwise.
 *
 * A feedthrough d (y = c q + d u, the charge of a driven patch: d its capacitance) puts d in the
 * pencil's corner: then every one of the 2n eigenvalues but the one at infinity is finite (r = 0),
 * and the refinement uses G + d.
 */
#include "poles.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

#define ZR_MARKOV_TOL 1e-8  /* |C A1^(k-1) B| / (its terms) below this: zero */
#define ZR_AXIS_TOL 1e-3    /* |re| / |s| below this: a candidate for the imaginary axis */
#define ZR_BRACKET_MAX 1e-4 /* widest relative bracket searched around the QZ value */
#define ZR_BRACKET_REAL 1e-2 /* the same on the positive real axis (no pole there when stable) */
#define ZR_RIGID_TOL 1e-12  /* |b_theta| or |c_theta| / (sum of |entries|) below this: zero */

void pl_zero_result_free(pl_zero_result *r)
{
    if (!r) return;
    pl_free(r->re);
    memset(r, 0, sizeof *r);
}

/* Relative degree r (1..2n) of (M, D, K, b, c) of order n from the Markov parameters, or 0 when
 * every one vanishes (G = 0). Lc: Cholesky factor of M (dpotrf, 'L'); x, work: 2n each. */
static int relative_degree(int n, const double *D, const double *K, const double *Lc, const double *b,
                           const double *c, double *x, double *work)
{
    /* x_1 = B = [0; M^-1 b] */
    memset(x, 0, sizeof(double) * (size_t)n);
    memcpy(x + n, b, sizeof(double) * (size_t)n);
    LAPACKE_dpotrs(LAPACK_COL_MAJOR, 'L', n, 1, Lc, n, x + n, n);
    for (int k = 1; k <= 2 * n; k++) {
        double h = 0.0, t = 0.0, xmax = 0.0;
        for (int i = 0; i < n; i++) {
            h += c[i] * x[i];
            t += fabs(c[i] * x[i]);
        }
        for (int i = 0; i < 2 * n; i++) xmax = fmax(xmax, fabs(x[i]));
        if (k > 1 && fabs(h) > ZR_MARKOV_TOL * t) return k;
        if (!(xmax > 0.0) || !isfinite(xmax)) return 0;
        /* x <- A1 x = [v; -M^-1 (K q + D v)], rescaled (only the ratio h / t is used) */
        double *q = x, *v = x + n, *y = work;
        for (int i = 0; i < n; i++) {
            double a = 0.0;
            for (int j = 0; j < n; j++) a -= K[(size_t)i + (size_t)n * j] * q[j] + D[(size_t)i + (size_t)n * j] * v[j];
            y[i] = a / xmax;
        }
        LAPACKE_dpotrs(LAPACK_COL_MAJOR, 'L', n, 1, Lc, n, y, n);
        for (int i = 0; i < n; i++) {
            q[i] = v[i] / xmax;
            v[i] = y[i];
        }
    }
    return 0;
}

/* G at s = j w (axis 0) or s = w (axis 1) for an undamped system, real in both cases;
 * 0: ok, 1: singular point, -1: failed. */
static int eval_G(const pl_system *s, int input, int output, double d, int axis, double w, double *g)
{
    if (axis) {
        if (pl_freq_real_axis(s, input, output, w, g, NULL) != PL_OK) return -1;
        *g += d;
        return 0;
    }
    double f = w / (2.0 * PL_PI), re = 0.0, im = 0.0;
    int sing = 0;
    if (pl_freqresp(s, input, output, &f, 1, &re, &im, &sing, NULL) != PL_OK) return -1;
    if (sing) return 1;
    *g = re + d;
    return 0;
}

/* Refines a zero near j w0 (axis 0) or w0 (axis 1), w0 > 0, as a sign change of G on that
 * axis within a relative bracket up to wmax; returns 1 and *w when accepted. */
static int refine_axis(const pl_system *s, int input, int output, double d, int axis, double w0, double wmax,
                       double *w)
{
    double a = 0.0, b = 0.0, ga = 0.0, gb = 0.0;
    int found = 0;
    for (double delta = 1e-10; delta <= wmax * 1.0000001 && !found; delta *= 10.0) {
        a = w0 * (1.0 - delta);
        b = w0 * (1.0 + delta);
        if (eval_G(s, input, output, d, axis, a, &ga) || eval_G(s, input, output, d, axis, b, &gb)) return 0;
        if (ga == 0.0 || gb == 0.0) {
            *w = ga == 0.0 ? a : b;
            return 1;
        }
        found = (ga < 0.0) != (gb < 0.0);
    }
    if (!found) return 0;
    double ends = fmax(fabs(ga), fabs(gb)), x = a, gx = ga;
    int side = 0;
    for (int it = 0; it < 200 && b - a > 4.0 * DBL_EPSILON * b; it++) {
        x = (a * gb - b * ga) / (gb - ga); /* regula falsi with the Illinois modification */
        if (!(x > a && x < b)) x = 0.5 * (a + b);
        if (eval_G(s, input, output, d, axis, x, &gx)) return 0;
        if (gx == 0.0) break;
        if ((gx < 0.0) == (ga < 0.0)) {
            a = x;
            ga = gx;
            if (side == -1) gb *= 0.5;
            side = -1;
        } else {
            b = x;
            gb = gx;
            if (side == 1) ga *= 0.5;
            side = 1;
        }
    }
    if (!(fabs(gx) <= ends)) return 0; /* |G| grew beyond the bracket's ends: a pole, not a zero */
    *w = x;
    return 1;
}

typedef struct zero_entry {
    double re, im;
} zero_entry;

static int zero_before(const zero_entry *a, const zero_entry *b)
{
    if (fabs(a->im) != fabs(b->im)) return fabs(a->im) < fabs(b->im);
    if (a->re != b->re) return a->re > b->re;
    return a->im > b->im;
}

pl_status pl_zeros(const pl_system *s, int input, int output, pl_zero_result *out, pl_error *err)
{
    return pl_zeros_feedthrough(s, input, output, 0.0, out, err);
}

pl_status pl_zeros_feedthrough(const pl_system *s, int input, int output, double d, pl_zero_result *out,
                               pl_error *err)
{
    if (!out) return pl_fail(err, PL_E_INVALID, "zeros: no result to fill (out is NULL)");
    memset(out, 0, sizeof *out);
    if (!s) return pl_fail(err, PL_E_INVALID, "zeros: no system");
    if (input < 0 || input >= s->nu)
        return pl_fail(err, PL_E_INVALID, "zeros: input = %d: out of range (allowed: 0 to %d)", input, s->nu - 1);
    if (output < 0 || output >= s->ny)
        return pl_fail(err, PL_E_INVALID, "zeros: output = %d: out of range (allowed: 0 to %d)", output, s->ny - 1);
    int damped = pl_lin_damped(s);
    if (damped < 0) return pl_fail(err, PL_E_NOMEM, "zeros: out of memory");
    pl_lin_dense ld;
    pl_status st = pl_lin_dense_get(s, 1, "zeros", &ld, err);
    if (st) return st;
    /* the rigid rotation is a decoupling zero pair at 0 when the input does not turn the hub
     * (b_theta = 0: a self-equilibrated load) or the output does not see it (c_theta = 0): then
     * G is that of the elastic system in q = W p (see poles.c), whose zeros are computed */
    int nq = ld.n, o = 0;
    {
        double bt = fabs(ld.B[(size_t)nq * input]), ct = fabs(ld.C[output]), bs = 0.0, cs = 0.0;
        for (int i = 0; i < nq; i++) {
            bs += fabs(ld.B[(size_t)i + (size_t)nq * input]);
            cs += fabs(ld.C[(size_t)output + (size_t)ld.ny * i]);
        }
        o = ld.rigid && (bt <= ZR_RIGID_TOL * bs || ct <= ZR_RIGID_TOL * cs);
    }
    int n = nq - o, N = 2 * n + 1;
    size_t NN = (size_t)N * (size_t)N, nn = (size_t)n * (size_t)n;
    double *A = pl_dalloc(NN, err), *E = pl_dalloc(NN, err), *Lc = pl_dalloc(4 * nn + 1, err);
    double *ar = pl_dalloc((size_t)N, err), *ai = pl_dalloc((size_t)N, err), *be = pl_dalloc((size_t)N, err);
    double *b = pl_dalloc((size_t)n + 1, err), *c = pl_dalloc((size_t)n + 1, err), *x = pl_dalloc(4 * (size_t)n + 1, err);
    zero_entry *ze = pl_calloc((size_t)N + 2, sizeof(zero_entry));
    int *ord = pl_calloc((size_t)N, sizeof(int));
    double *mod = pl_dalloc((size_t)N, err);
    if (!A || !E || !Lc || !ar || !ai || !be || !b || !c || !x || !ze || !ord || !mod) {
        st = pl_fail(err, PL_E_NOMEM, "zeros: out of memory for the pencil of order %d", N);
        goto done;
    }
    double *Mw = Lc + nn, *Kw = Mw + nn, *Dw = Kw + nn; /* the (deflated) matrices */
    {
        const double *M = ld.M, mt = M[0];
        double bth = ld.B[(size_t)nq * input], cth = ld.C[output];
        for (int j = 0; j < n; j++) {
            size_t qj = (size_t)(j + o);
            for (int i = 0; i < n; i++) {
                size_t qi = (size_t)(i + o), at = (size_t)i + (size_t)n * j;
                Mw[at] = M[qi + (size_t)nq * qj] - (o ? M[qi] * M[qj] / mt : 0.0);
                Kw[at] = ld.K[qi + (size_t)nq * qj];
                Dw[at] = ld.D[qi + (size_t)nq * qj];
            }
            b[j] = ld.B[qj + (size_t)nq * input] - (o ? M[qj] / mt * bth : 0.0);   /* W^T b */
            c[j] = ld.C[(size_t)output + (size_t)ld.ny * qj] - (o ? cth * M[qj] / mt : 0.0); /* c W */
        }
    }
    memcpy(Lc, Mw, sizeof(double) * nn);
    if (LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'L', n, Lc, n) != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "zeros: the mass matrix is not positive definite");
        goto done;
    }
    /* a feedthrough: G(inf) = d, every one of the 2n zeros finite (r = 0) */
    int r = d != 0.0 ? 0 : relative_degree(n, Dw, Kw, Lc, b, c, x, x + 2 * n);
    if (r == 0 && d == 0.0) {
        st = pl_fail(err, PL_E_INVALID, "zeros: input %s to output %s is identically zero (no zeros defined)",
                     pl_system_input_name(s, input), pl_system_output_name(s, output));
        goto done;
    }
    for (int i = 0; i < n; i++) {
        A[(size_t)i + (size_t)N * (n + i)] = 1.0;
        E[(size_t)i + (size_t)N * i] = 1.0;
        A[(size_t)(n + i) + (size_t)N * (2 * n)] = b[i];
        A[(size_t)(2 * n) + (size_t)N * i] = c[i];
        A[(size_t)(2 * n) + (size_t)N * (2 * n)] = d;
        for (int j = 0; j < n; j++) {
            size_t at = (size_t)i + (size_t)n * j;
            A[(size_t)(n + i) + (size_t)N * j] = -Kw[at];
            A[(size_t)(n + i) + (size_t)N * (n + j)] = -Dw[at];
            E[(size_t)(n + i) + (size_t)N * (n + j)] = Mw[at];
        }
    }
    lapack_int info = LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'N', N, A, N, E, N, ar, ai, be, NULL, 1, NULL, 1);
    if (info != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "zeros: LAPACKE_dggev failed (info %d)", (int)info);
        goto done;
    }
    /* the 2n - r eigenvalues of smallest modulus are the finite ones */
    for (int i = 0; i < N; i++) {
        ord[i] = i;
        mod[i] = be[i] > 0.0 ? hypot(ar[i], ai[i]) / be[i] : INFINITY;
    }
    for (int i = 1; i < N; i++)
        for (int j = i; j > 0 && mod[ord[j]] < mod[ord[j - 1]]; j--) {
            int t = ord[j];
            ord[j] = ord[j - 1];
            ord[j - 1] = t;
        }
    int F = 2 * n - r, refined = 0;
    /* a Markov parameter below the threshold yet not zero (the full FEM's electrical rows) leaves
     * r too small: eigenvalues at infinity (beta = 0) are never zeros */
    while (F > 0 && !isfinite(mod[ord[F - 1]])) F--;
    for (int k = 0; k < F; k++) {
        int i = ord[k];
        ze[k].re = ar[i] / be[i];
        ze[k].im = ai[i] / be[i];
    }
    if (!damped) /* refine on the imaginary axis; a conjugate pair (LAPACK: columns i, i + 1) shares one */
        for (int k = 0; k < F; k++) {
            double zr = ze[k].re, zi = ze[k].im, w;
            if (!(ai[ord[k]] > 0.0) || !(fabs(zr) <= ZR_AXIS_TOL * hypot(zr, zi))) continue;
            if (!refine_axis(s, input, output, d, 0, hypot(zr, zi), ZR_BRACKET_MAX, &w)) continue;
            for (int j = 0; j < F; j++)
                if (ord[j] == ord[k] + 1) {
                    ze[j].re = 0.0;
                    ze[j].im = -w;
                    refined++;
                }
            ze[k].re = 0.0;
            ze[k].im = w;
            refined++;
        }
    if (!damped) /* real pairs +-sigma: sigma on the positive real axis, the mirror set to -sigma */
        for (int k = 0; k < F; k++) {
            double w;
            if (!(ai[ord[k]] == 0.0 && ze[k].re > 0.0)) continue;
            if (!refine_axis(s, input, output, d, 1, ze[k].re, ZR_BRACKET_REAL, &w)) continue;
            int mirror = -1;
            for (int j = 0; j < F; j++) /* the nearest real zero to -sigma */
                if (ai[ord[j]] == 0.0 && ze[j].re < 0.0 &&
                    (mirror < 0 || fabs(ze[j].re + ze[k].re) < fabs(ze[mirror].re + ze[k].re)))
                    mirror = j;
            if (mirror >= 0 && fabs(ze[mirror].re + ze[k].re) <= ZR_BRACKET_REAL * ze[k].re) {
                ze[mirror].re = -w;
                refined++;
            }
            ze[k].re = w;
            refined++;
        }
    if (o) { /* the rigid decoupling pair, exactly */
        ze[F].re = ze[F].im = ze[F + 1].re = ze[F + 1].im = 0.0;
        F += 2;
    }
    for (int i = 1; i < F; i++)
        for (int j = i; j > 0 && zero_before(&ze[j], &ze[j - 1]); j--) {
            zero_entry t = ze[j];
            ze[j] = ze[j - 1];
            ze[j - 1] = t;
        }
    out->re = pl_dalloc(2 * (size_t)(F > 0 ? F : 1), err);
    if (!out->re) {
        st = pl_fail(err, PL_E_NOMEM, "zeros: out of memory for %d zeros", F);
        goto done;
    }
    out->im = out->re + F;
    for (int k = 0; k < F; k++) {
        out->re[k] = ze[k].re;
        out->im[k] = ze[k].im;
    }
    out->count = F;
    out->relative_degree = r;
    out->refined = refined;
done:
    pl_free(A);
    pl_free(E);
    pl_free(Lc);
    pl_free(ar);
    pl_free(ai);
    pl_free(be);
    pl_free(b);
    pl_free(c);
    pl_free(x);
    pl_free(ze);
    pl_free(ord);
    pl_free(mod);
    pl_lin_dense_free(&ld);
    return st;
}
