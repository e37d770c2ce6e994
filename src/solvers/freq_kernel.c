/* The real residual of the frequency response's refinement (freq_kernel.h): by rows in blocks,
 * the inner loop over the rows of one diagonal (no branch inside a block: x is padded with
 * zeros), which forms that diagonal's entries of F = K + m2 M0 in double-double from the bands
 * and adds their Dot2 terms, so that it runs in vector registers. Every kernel is written once (the *_body functions) and compiled twice:
 * with fma(a, b, -p) for the rounding error of a product, in a function built for FMA
 * (x86-64, GCC or Clang, chosen at run time), and with Dekker's product by Veltkamp's split.
 * Both give the exact error of a product of doubles (no overflow or underflow here), so both
 * builds give the same bits; that needs a*b+c never contracted into an fma elsewhere, which
 * ISO C mode (-std=c17, -ffp-contract=off in GCC) and the pragma below (Clang) ensure. */
#include "freq_kernel.h"

#include <math.h>
#include <string.h>

#ifdef __clang__
#pragma STDC FP_CONTRACT OFF
#endif

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define FK_HAVE_FMA 1
#define FK_INLINE static inline __attribute__((always_inline))
#define FK_FMA_TARGET __attribute__((target("fma,avx2")))
#else
#define FK_HAVE_FMA 0
#define FK_INLINE static inline
#endif

#define FK_BLOCK 256 /* rows per block: the block's sums stay in the first-level cache */

/* The rounding error of p = fl(a b): fma, or Dekker's product (exact without over/underflow). */
FK_INLINE double perr(double a, double b, double p, int use_fma)
{
    if (use_fma) return fma(a, b, -p);
    double t = 134217729.0 * a, ah = t - (t - a), al = a - ah;
    t = 134217729.0 * b;
    double bh = t - (t - b), bl = b - bh;
    return ((ah * bh - p) + ah * bl + al * bh) + al * bl;
}

/* (hi, lo) = c + (a + al) (b + bl) in double-double (a b + error, the small cross terms, then
 * Knuth's two-sum with c and a renormalization). */
FK_INLINE void dd_axpc(double a, double al, double b, double bl, double c, double *hi, double *lo, int use_fma)
{
    double p = a * b, e = perr(a, b, p, use_fma) + (a * bl + al * b);
    double s = c + p, z = s - c, t = (c - (s - z)) + (p - z);
    t += e;
    double h = s + t;
    *hi = h;
    *lo = t - (h - s);
}

FK_INLINE void set_body(pl_fk *f, double m2hi, double m2lo, int hub, const double *m, const double *mlo,
                        const double *kap, double J, double Jlo, double kap_hh, int use_fma)
{
    const int n = f->n;
    const double om2 = fabs(m2hi);
    f->hub = hub;
    f->m2hi = m2hi;
    f->m2lo = m2lo;
    f->om2 = om2;
    if (hub < 0) return;
    for (int i = 0; i < n; i++) {
        dd_axpc(m2hi, m2lo, m[i], mlo[i], kap[i], &f->chi[i], &f->clo[i], use_fma);
        f->cab[i] = om2 * fabs(m[i]) + fabs(kap[i]);
    }
    dd_axpc(m2hi, m2lo, J, Jlo, kap_hh, &f->chi[hub], &f->clo[hub], use_fma);
    f->cab[hub] = om2 * fabs(J) + fabs(kap_hh);
}

/* The hub row of the bordered operator: a dense Dot2 in four interleaved sums (the rows' chains
 * of dependent additions are four times shorter), combined in double-double. */
FK_INLINE double hub_row_body(const pl_fk *f, const double *x, double *mag, double *rlo, int exact, int use_fma)
{
    const int n = f->n;
    double s[4] = {0.0, 0.0, 0.0, 0.0}, c[4] = {0.0, 0.0, 0.0, 0.0}, a[4] = {0.0, 0.0, 0.0, 0.0};
    int j = 0;
    for (; j + 4 <= n; j += 4)
        for (int l = 0; l < 4; l++) {
            double h = f->chi[j + l], xj = x[j + l], p = h * xj;
            a[l] += f->cab[j + l] * fabs(xj);
            if (!exact) {
                s[l] += p;
                continue;
            }
            double t = s[l] + p, z = t - s[l];
            c[l] += ((s[l] - (t - z)) + (p - z)) + perr(h, xj, p, use_fma) + f->clo[j + l] * xj;
            s[l] = t;
        }
    for (; j < n; j++) {
        double h = f->chi[j], xj = x[j], p = h * xj;
        a[0] += f->cab[j] * fabs(xj);
        if (!exact) {
            s[0] += p;
            continue;
        }
        double t = s[0] + p, z = t - s[0];
        c[0] += ((s[0] - (t - z)) + (p - z)) + perr(h, xj, p, use_fma) + f->clo[j] * xj;
        s[0] = t;
    }
    *mag = (a[0] + a[1]) + (a[2] + a[3]);
    if (!exact) {
        *rlo = 0.0;
        return (s[0] + s[1]) + (s[2] + s[3]);
    }
    double hs = s[0], hc = c[0];
    for (int l = 1; l < 4; l++) { /* (hs + hc) + (s_l + c_l) */
        double t = hs + s[l], z = t - hs;
        hc += ((hs - (t - z)) + (s[l] - z)) + c[l];
        hs = t;
    }
    double h = hs + hc;
    *rlo = hc - (h - hs);
    return h;
}

/* One entry F_ij = kv + m2 mv of a row: formed in double-double, its size (|kv| + |m2| |mv|)
 * |x_j| added to *m, and F_ij x_j to the row's Dot2 sum *s + *c (to *s alone when not exact). */
FK_INLINE void term(double *s, double *c, double *m, double kv, double mv, double xj, double xa, double m2hi,
                    double m2lo, double om2, int exact, int use_fma)
{
    double hi, lo;
    dd_axpc(m2hi, m2lo, mv, 0.0, kv, &hi, &lo, use_fma);
    *m += (fabs(kv) + om2 * fabs(mv)) * xa;
    if (!exact) {
        *s += hi * xj;
        return;
    }
    double p = hi * xj, t = *s + p, z = t - *s;
    *c += ((*s - (t - z)) + (p - z)) + perr(hi, xj, p, use_fma) + lo * xj;
    *s = t;
}

/* One diagonal's terms for FK_BLOCK rows: the entries F_ij = K_ij + m2 M_ij (j = i + o) formed
 * in double-double from the bands (kb[(k+1) i], mb[(k+1) i]: the symmetric storage walks a
 * diagonal with stride k+1; dr[i] dc[i]: the dynamic flags of row and column), then their Dot2
 * terms. A constant trip count and restrict operands: the loop is vectorized without a remainder
 * or an overlap check. */
FK_INLINE void diag_terms(double *restrict s, double *restrict c, double *restrict m, const double *restrict kb,
                          const double *restrict mb, int ld, const double *restrict dr, const double *restrict dc,
                          const double *restrict x, const double *restrict xa, double m2hi, double m2lo, double om2,
                          int exact, int use_fma)
{
    for (int i = 0; i < FK_BLOCK; i++) {
        term(&s[i], &c[i], &m[i], kb[(ptrdiff_t)ld * i], mb[(ptrdiff_t)ld * i] * dr[i] * dc[i], x[i], xa[i], m2hi,
             m2lo, om2, exact, use_fma);
    }
}

/* The same for a block at the border of the matrix or holding the hub: entries outside the
 * matrix, in the hub's row or in its column are 0 (the hub's are the bordered row and column). */
FK_INLINE void diag_terms_edge(double *restrict s, double *restrict c, double *restrict m, const pl_fk *f, int i0,
                               int o, const double *restrict x, const double *restrict xa, int exact, int use_fma)
{
    const int n = f->n, k = f->k, ld = k + 1;
    for (int i = 0; i < FK_BLOCK; i++) {
        int r = i0 + i, j = r + o;
        if (r >= n || j < 0 || j >= n || r == f->hub || j == f->hub) continue;
        ptrdiff_t at = (ptrdiff_t)ld * r + (o <= 0 ? (ptrdiff_t)o * k : o);
        term(&s[i], &c[i], &m[i], f->K->a[at], f->M->a[at] * f->dyn[r] * f->dyn[j], x[i], xa[i], f->m2hi, f->m2lo,
             f->om2, exact, use_fma);
    }
}

/* Rows i0..i1-1 of r = v - F x, their max sc |r| and sc (|F||x| + |v|) into num, den; the hub
 * row is left out (set by the caller). */
FK_INLINE void rows_body(pl_fk *f, const double *v, double *r, const double *sc, int i0, int i1, int exact,
                         double *num, double *den, int use_fma)
{
    const int n = f->n, k = f->k, wd = 2 * k + 1, hub = f->hub, ld = k + 1;
    double sb[FK_BLOCK], cb[FK_BLOCK], mb[FK_BLOCK]; /* the block's row sums (Dot2 sum, its correction), term sizes */
    double *s = sb - i0, *c = cb - i0, *m = mb - i0;  /* indexed by the row */
    if (hub >= 0) { /* the hub column's terms */
        double xh = f->xp[hub + k], xa = fabs(xh);
        for (int i = i0; i < i0 + FK_BLOCK; i++) {
            double p = f->chi[i] * xh;
            s[i] = p;
            c[i] = exact ? perr(f->chi[i], xh, p, use_fma) + f->clo[i] * xh : 0.0;
            m[i] = f->cab[i] * xa;
        }
    } else {
        for (int i = 0; i < FK_BLOCK; i++) sb[i] = cb[i] = mb[i] = 0.0;
    }
    /* inside: every row and column of the block in the matrix, the hub's neither */
    int inside = i0 >= k && i0 + FK_BLOCK + k <= n && (hub < 0 || hub < i0 - k || hub >= i0 + FK_BLOCK + k);
    for (int d = 0; d < wd; d++) {
        int o = d - k; /* column j = i + o */
        const double *x = f->xp + d + i0, *xa = f->xa + d + i0; /* x_{i - k + d} */
        if (inside) {
            ptrdiff_t at = (ptrdiff_t)ld * i0 + (o <= 0 ? (ptrdiff_t)o * k : o);
            diag_terms(sb, cb, mb, f->K->a + at, f->M->a + at, ld, f->dyn + i0, f->dyn + i0 + o, x, xa, f->m2hi,
                       f->m2lo, f->om2, exact, use_fma);
        } else {
            diag_terms_edge(sb, cb, mb, f, i0, o, x, xa, exact, use_fma);
        }
    }
    double nm = *num, dn = *den;
    for (int i = i0; i < i1; i++) {
        double ri;
        if (exact) { /* v - (s + c): two-sums, as freq.c's double-double residual */
            double h = s[i] + c[i], l = c[i] - (h - s[i]);
            double q = v[i] - h, z = q - v[i], e = (v[i] - (q - z)) + (-h - z);
            ri = q + (e - l);
        } else {
            ri = v[i] - s[i];
        }
        r[i] = ri;
        double a = sc[i] * fabs(ri), b = sc[i] * (m[i] + fabs(v[i]));
        if (i != hub) {
            nm = a > nm ? a : nm;
            dn = b > dn ? b : dn;
        }
    }
    *num = nm;
    *den = dn;
}

FK_INLINE void residual_body(pl_fk *f, const double *v, const double *x, double *r, const double *sc, int exact,
                             double *num, double *den, int use_fma)
{
    const int n = f->n, k = f->k;
    for (int i = 0; i < n; i++) f->xp[i + k] = x[i], f->xa[i + k] = fabs(x[i]);
    double nm = 0.0, dn = 0.0;
    for (int i0 = 0; i0 < n; i0 += FK_BLOCK) {
        int i1 = i0 + FK_BLOCK < n ? i0 + FK_BLOCK : n;
        if (exact) rows_body(f, v, r, sc, i0, i1, 1, &nm, &dn, use_fma);
        else rows_body(f, v, r, sc, i0, i1, 0, &nm, &dn, use_fma);
    }
    if (f->hub >= 0) {
        int h = f->hub;
        double mag, lo, sh = hub_row_body(f, x, &mag, &lo, exact, use_fma);
        double ri;
        if (exact) {
            double q = v[h] - sh, z = q - v[h], e = (v[h] - (q - z)) + (-sh - z);
            ri = q + (e - lo);
        } else {
            ri = v[h] - sh;
        }
        r[h] = ri;
        double a = sc[h] * fabs(ri), b = sc[h] * (mag + fabs(v[h]));
        nm = a > nm ? a : nm;
        dn = b > dn ? b : dn;
    }
    *num = nm;
    *den = dn;
}

static void set_portable(pl_fk *f, double m2hi, double m2lo, int hub, const double *m, const double *mlo,
                         const double *kap, double J, double Jlo, double kap_hh)
{
    set_body(f, m2hi, m2lo, hub, m, mlo, kap, J, Jlo, kap_hh, 0);
}
static void residual_portable(pl_fk *f, const double *v, const double *x, double *r, const double *sc, int exact,
                              double *num, double *den)
{
    residual_body(f, v, x, r, sc, exact, num, den, 0);
}

#if FK_HAVE_FMA
FK_FMA_TARGET static void set_fma(pl_fk *f, double m2hi, double m2lo, int hub, const double *m, const double *mlo,
                                  const double *kap, double J, double Jlo, double kap_hh)
{
    set_body(f, m2hi, m2lo, hub, m, mlo, kap, J, Jlo, kap_hh, 1);
}
FK_FMA_TARGET static void residual_fma(pl_fk *f, const double *v, const double *x, double *r, const double *sc,
                                       int exact, double *num, double *den)
{
    residual_body(f, v, x, r, sc, exact, num, den, 1);
}
#endif

int pl_fk_fma_available(void)
{
#if FK_HAVE_FMA
    __builtin_cpu_init();
    return __builtin_cpu_supports("fma") && __builtin_cpu_supports("avx2");
#else
    return 0;
#endif
}

pl_status pl_fk_init(pl_fk *f, const pl_band *K, const pl_band *M0, const unsigned char *alg, pl_error *err)
{
    memset(f, 0, sizeof *f);
    const int n = K->n, k = K->k;
    f->n = n;
    f->k = k;
    f->K = K;
    f->M = M0;
    f->hub = -1;
    f->fma = pl_fk_fma_available();
    f->np = (n + FK_BLOCK - 1) / FK_BLOCK * FK_BLOCK;
    size_t np = (size_t)f->np, pad = np + 2 * (size_t)k;
    f->dyn = pl_calloc(np + (size_t)k, sizeof(double));
    f->chi = pl_calloc(np, sizeof(double));
    f->clo = pl_calloc(np, sizeof(double));
    f->cab = pl_calloc(np, sizeof(double));
    f->xp = pl_calloc(pad, sizeof(double));
    f->xa = pl_calloc(pad, sizeof(double));
    if (!f->dyn || !f->chi || !f->clo || !f->cab || !f->xp || !f->xa) {
        pl_fk_free(f);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the residual of %d coordinates", n);
    }
    for (int i = 0; i < n; i++) f->dyn[i] = alg && alg[i] ? 0.0 : 1.0;
    return PL_OK;
}

void pl_fk_free(pl_fk *f)
{
    void *a[] = {f->dyn, f->chi, f->clo, f->cab, f->xp, f->xa};
    for (size_t i = 0; i < sizeof a / sizeof a[0]; i++) pl_free(a[i]);
    memset(f, 0, sizeof *f);
}

void pl_fk_set(pl_fk *f, double m2hi, double m2lo, int hub, const double *m, const double *mlo, const double *kap,
               double J, double Jlo, double kap_hh)
{
#if FK_HAVE_FMA
    if (f->fma) {
        set_fma(f, m2hi, m2lo, hub, m, mlo, kap, J, Jlo, kap_hh);
        return;
    }
#endif
    set_portable(f, m2hi, m2lo, hub, m, mlo, kap, J, Jlo, kap_hh);
}

void pl_fk_residual(pl_fk *f, const double *v, const double *x, double *r, const double *sc, int exact,
                    double *num, double *den)
{
#if FK_HAVE_FMA
    if (f->fma) {
        residual_fma(f, v, x, r, sc, exact, num, den);
        return;
    }
#endif
    residual_portable(f, v, x, r, sc, exact, num, den);
}
