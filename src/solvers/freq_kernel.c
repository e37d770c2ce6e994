/* The real residual of the frequency response's refinement (freq_kernel.h): the operator at one
 * point in double-double by diagonals, and its residual by rows in blocks, the inner loop over
 * the rows of one diagonal (contiguous, no branch: x is padded with zeros), so that it runs in
 * vector registers. Every kernel is written once (the *_body functions) and compiled twice:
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

/* FK_BLOCK entries of one diagonal of F (vectorized as diag_exact below) */
FK_INLINE void set_block(double *restrict hi, double *restrict lo, double *restrict ab, const double *restrict kd,
                         const double *restrict mdd, double m2hi, double m2lo, double om2, int use_fma)
{
    for (int i = 0; i < FK_BLOCK; i++) {
        dd_axpc(m2hi, m2lo, mdd[i], 0.0, kd[i], &hi[i], &lo[i], use_fma);
        ab[i] = fabs(kd[i]) + om2 * fabs(mdd[i]);
    }
}

FK_INLINE void set_body(pl_fk *f, double m2hi, double m2lo, int hub, const double *m, const double *mlo,
                        const double *kap, double J, double Jlo, double kap_hh, int use_fma)
{
    const int n = f->n, np = f->np, k = f->k, wd = 2 * k + 1;
    const double om2 = fabs(m2hi);
    f->hub = hub;
    for (size_t at = 0; at < (size_t)wd * (size_t)np; at += FK_BLOCK)
        set_block(f->hi + at, f->lo + at, f->ab + at, f->kd + at, f->md + at, m2hi, m2lo, om2, use_fma);
    if (hub < 0) return;
    for (int d = 0; d < wd; d++) { /* the hub's row and column leave the band */
        f->hi[(size_t)d * (size_t)np + (size_t)hub] = f->lo[(size_t)d * (size_t)np + (size_t)hub] = 0.0;
        f->ab[(size_t)d * (size_t)np + (size_t)hub] = 0.0;
        int i = hub - d + k; /* the row whose column hub is diagonal d */
        if (i >= 0 && i < n) {
            f->hi[(size_t)d * (size_t)np + (size_t)i] = f->lo[(size_t)d * (size_t)np + (size_t)i] = 0.0;
            f->ab[(size_t)d * (size_t)np + (size_t)i] = 0.0;
        }
    }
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

/* One diagonal's terms for FK_BLOCK rows: a constant trip count and restrict operands, so that
 * the loop is vectorized without a remainder or an overlap check. */
FK_INLINE void diag_exact(double *restrict s, double *restrict c, double *restrict m, const double *restrict hi,
                          const double *restrict lo, const double *restrict ab, const double *restrict x,
                          const double *restrict xa, int use_fma)
{
    for (int i = 0; i < FK_BLOCK; i++) {
        double p = hi[i] * x[i], t = s[i] + p, z = t - s[i];
        c[i] += ((s[i] - (t - z)) + (p - z)) + perr(hi[i], x[i], p, use_fma) + lo[i] * x[i];
        s[i] = t;
        m[i] += ab[i] * xa[i];
    }
}
FK_INLINE void diag_plain(double *restrict s, double *restrict m, const double *restrict hi,
                          const double *restrict ab, const double *restrict x, const double *restrict xa)
{
    for (int i = 0; i < FK_BLOCK; i++) {
        s[i] += hi[i] * x[i];
        m[i] += ab[i] * xa[i];
    }
}

/* Rows i0..i1-1 of r = v - F x, their max sc |r| and sc (|F||x| + |v|) into num, den; the hub
 * row is left out (set by the caller). */
FK_INLINE void rows_body(pl_fk *f, const double *v, double *r, const double *sc, int i0, int i1, int exact,
                         double *num, double *den, int use_fma)
{
    const int np = f->np, k = f->k, wd = 2 * k + 1, hub = f->hub;
    double *s = f->s, *c = f->c, *m = f->m;
    if (hub >= 0) { /* the hub column's terms */
        double xh = f->xp[hub + k], xa = fabs(xh);
        for (int i = i0; i < i0 + FK_BLOCK; i++) {
            double p = f->chi[i] * xh;
            s[i] = p;
            c[i] = exact ? perr(f->chi[i], xh, p, use_fma) + f->clo[i] * xh : 0.0;
            m[i] = f->cab[i] * xa;
        }
    } else {
        for (int i = i0; i < i0 + FK_BLOCK; i++) s[i] = c[i] = m[i] = 0.0;
    }
    for (int d = 0; d < wd; d++) {
        size_t at = (size_t)d * (size_t)np + (size_t)i0;
        const double *x = f->xp + d + i0, *xa = f->xa + d + i0; /* x_{i - k + d} */
        if (exact) diag_exact(s + i0, c + i0, m + i0, f->hi + at, f->lo + at, f->ab + at, x, xa, use_fma);
        else diag_plain(s + i0, m + i0, f->hi + at, f->ab + at, x, xa);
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

pl_status pl_fk_init(pl_fk *f, int n, int k, const double *kall, const double *md, pl_error *err)
{
    memset(f, 0, sizeof *f);
    f->n = n;
    f->k = k;
    f->hub = -1;
    f->fma = pl_fk_fma_available();
    f->np = (n + FK_BLOCK - 1) / FK_BLOCK * FK_BLOCK;
    size_t np = (size_t)f->np, band = (size_t)(2 * k + 1) * np, pad = np + 2 * (size_t)k;
    f->hi = pl_calloc(band, sizeof(double));
    f->lo = pl_calloc(band, sizeof(double));
    f->ab = pl_calloc(band, sizeof(double));
    f->chi = pl_calloc(np, sizeof(double));
    f->clo = pl_calloc(np, sizeof(double));
    f->cab = pl_calloc(np, sizeof(double));
    f->xp = pl_calloc(pad, sizeof(double));
    f->xa = pl_calloc(pad, sizeof(double));
    f->s = pl_calloc(np, sizeof(double));
    f->c = pl_calloc(np, sizeof(double));
    f->m = pl_calloc(np, sizeof(double));
    f->kd = pl_calloc(band, sizeof(double));
    f->md = pl_calloc(band, sizeof(double));
    if (!f->kd || !f->md || !f->hi || !f->lo || !f->ab || !f->chi || !f->clo || !f->cab || !f->xp || !f->xa || !f->s || !f->c || !f->m) {
        pl_fk_free(f);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the residual of %d coordinates", n);
    }
    for (int i = 0; i < n; i++) /* rows to diagonals */
        for (int d = 0; d < 2 * k + 1; d++) {
            f->kd[(size_t)d * np + (size_t)i] = kall[(size_t)(2 * k + 1) * (size_t)i + (size_t)d];
            f->md[(size_t)d * np + (size_t)i] = md[(size_t)(2 * k + 1) * (size_t)i + (size_t)d];
        }
    return PL_OK;
}

void pl_fk_free(pl_fk *f)
{
    void *a[] = {f->kd, f->md, f->hi, f->lo, f->ab, f->chi, f->clo, f->cab, f->xp, f->xa, f->s, f->c, f->m};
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
