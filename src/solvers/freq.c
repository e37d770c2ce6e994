/* Frequency responses of the linearized system at rest: one pair (pl_freqresp) or a matrix of
 * pairs from one factorization per frequency (pl_freqresp_mimo).
 *
 * At each frequency omega (rad/s) we solve F(omega) x = b u with
 *     F = (1 + j omega beta_K) K + (j omega alpha_M - omega^2) M0 + j omega U diag(c) U^T,
 * D = alpha_M M0 + beta_K K_red + U diag(c) U^T (system.h). A patch voltage loads the condensed
 * rows; D acts on the rates of the dynamic coordinates only, so its path through K_dc K_cc^-1
 * is not scaled by 1 + j omega beta_K: the condensed rows hold (1 + j omega beta_K) K on the
 * dynamic columns and the dynamic rows K on the condensed columns (pl_sys_zfactor), which leaves
 * the dynamic unknowns those of (K_red + j omega D - omega^2 M) x = b - K_dc K_cc^-1 b_c.
 * and take y = C x. The solve runs in the paper's (relative) coordinates r = T z, because the
 * solver coordinates z lose the rigid rotation and the tip deflection to cancellation: in z a
 * rigid rotation has absolute displacements x_j, K z_rigid = 0 only up to eps |K| |z_rigid|, and
 * at 0.1 Hz that rounding is as large as the inertia term omega^2 M z_rigid for a fine mesh.
 * In r the operator is banded except the hub row and column (docs/architecture.md):
 *     F_r = [[s_hh, s_row], [s_col, S_bb]],
 * S_bb = the z band without the hub (T leaves it unchanged; condensed rows hold K, which gives
 * K_red by condensation), s_col = F_z z_rigid, s_hh = z_rigid^T F_z z_rigid. The stiffness part
 * of s_col is exactly zero (a rigid rotation stores no energy); it is set to zero when K z_rigid
 * is at rounding level, so that s_hh = -omega^2 J_total holds to the last bit at low frequency.
 * One band LU of S_bb (diagonally scaled; real without Rayleigh damping) per frequency plus the Schur complement
 * sigma = s_hh - s_row S_bb^-1 s_col: O(N k^2). Modal damping (rank nr) is added by Woodbury.
 * The residual of F_r x = b is formed in double-double: from K and M apart (band products) when
 * F is complex, from F itself formed once per point in double-double when it is real
 * (freq_kernel.c). Iterative refinement runs until the correction is at rounding level (2 steps,
 * up to 6 while each correction halves the last; a scaled backward error above 1e-8 after it is
 * an error). The band factors are the narrow-band LU of band.c (real when F is real: then the
 * solves and the residual are real too). An undamped
 * resonance shows as sigma
 * cancelling to rounding level (or a zero pivot): that point is reported singular (NaN).
 * If S_bb itself has a zero pivot (an exact clamped-beam frequency), the whole z band is
 * factored instead (the operator of pl_sys_zfactor). At high frequencies (see use_z) the z band
 * is solved directly.
 */
#include "freq.h"
#include "freq_kernel.h"
#include "poles.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define FR_REFINE_TOL 1e-8   /* scaled backward error after refinement above this: failure */
#define FR_INCR_TOL 1e-7     /* relative correction below this: the next residual updated in double */
#define FR_SINGULAR_TOL 1e-13 /* |sigma| / (terms) below this: exact undamped resonance */
#define FR_RIGID_TOL 1e-9     /* |K z_rigid| / (|K| |z_rigid|) below this: rigid rotation is free */
#define FR_STEPS 2            /* refinement steps (bordered path) that are always taken when needed */
#define FR_STEPS_MAX 6        /* ... and at most this many while each correction halves the last */

typedef double complex cplx;

/* Double-double arithmetic (error-free transformations with fma) for the residual of the
 * refinement: a value hi + lo, |lo| <= ulp(hi) / 2. Portable, unlike long double (80 bits on
 * x86 only). */
typedef struct dd {
    double hi, lo;
} dd;

static dd two_sum(double a, double b)
{
    double s = a + b, z = s - a;
    return (dd){s, (a - (s - z)) + (b - z)};
}
static dd dd_add(dd a, dd b)
{
    dd t = two_sum(a.hi, b.hi);
    return two_sum(t.hi, t.lo + a.lo + b.lo);
}
/* The rounding error of a b (p = fl(a b)): fma where the hardware has it, else Dekker's
 * product by Veltkamp splitting (fma() in software would dominate the residual). */
static inline double prod_err(double a, double b, double p)
{
#ifdef FP_FAST_FMA
    return fma(a, b, -p);
#else
    double t = 134217729.0 * a, ah = t - (t - a), al = a - ah;
    t = 134217729.0 * b;
    double bh = t - (t - b), bl = b - bh;
    return ((ah * bh - p) + ah * bl + al * bh) + al * bl;
#endif
}
static dd dd_mul(dd a, dd b)
{
    double p = a.hi * b.hi, e = prod_err(a.hi, b.hi, p) + (a.hi * b.lo + a.lo * b.hi);
    return two_sum(p, e);
}
static dd dd_neg(dd a) { return (dd){-a.hi, -a.lo}; }
static dd dd_prod(double a, double b) /* a b exactly */
{
    double p = a * b;
    return (dd){p, prod_err(a, b, p)};
}

/* A dot product accumulated as s + c (Ogita, Rump and Oishi's Dot2: as accurate as twice the
 * working precision), or plainly (exact = 0: c stays 0). */
typedef struct dsum {
    double s, c;
} dsum;

static inline void dsum_add(dsum *a, double x, double y, int exact)
{
    if (!exact) {
        a->s += x * y;
        return;
    }
    double p = x * y, e = prod_err(x, y, p), t = a->s + p, z = t - a->s;
    a->c += ((a->s - (t - z)) + (p - z)) + e;
    a->s = t;
}
static dd dsum_dd(dsum a) { return two_sum(a.s, a.c); }

/* fmax(a, b) for an a that is never NaN (a running maximum), inline: the same value, also for a
 * NaN b (fmax ignores it too); libm's fmax is a call. */
static inline double maxd(double a, double b) { return b > a ? b : a; }

static double nrm1(cplx z) { return fabs(creal(z)) + fabs(cimag(z)); } /* |re| + |im| */

typedef struct fr_ws {
    const pl_system *s;
    int nz, ne, ke, nr;  /* coordinates, elastic block order (nz - 1), its half bandwidth */
    double *zr;          /* nz: the rigid rotation in z (e_hub - t) */
    double *m, *kap;     /* nz: M~ z_rigid (M0 with condensed rows/cols removed), K z_rigid */
    double J, kap_hh;    /* z_rigid^T M~ z_rigid (J_total), z_rigid^T K z_rigid */
    double *mlo, Jlo;    /* their low parts (m + mlo, J + Jlo in double-double), for the residual */
    double *Ur;          /* nz x nr: modal damping vectors in r (condensed rows 0) */
    int ni, no;          /* inputs and outputs of the pass */
    double *bz, *cz;     /* nz x ni, nz x no: input columns of B and output rows of C in z (dense) */
    double *br, *cr;     /* nz x ni, nz x no: the same in r */
    double *sc;          /* nz: diagonal scaling of the r-space rows (bordered path, residual) */
    double *scz;         /* nz: diagonal scaling of the z band (z path) */
    int real;            /* beta_K == 0: F0 = K - omega^2 M0 is real, so are its factors */
    pl_zbandlu lu, zlu;  /* complex factors of S_bb and of the z band (beta_K != 0) */
    pl_bandlu rlu, rzlu; /* real ones (beta_K == 0), half the memory; of the S_bb and the z factor
                          * only the one in use is kept */
    /* per frequency */
    double kabs, mmax;   /* size of the terms of K z_rigid that cancel; max |M~ z_rigid| */
    double omega;        /* rad/s: s = j omega, or s = omega on the real axis (raxis) */
    cplx m2;             /* the factor of M0 in F: s^2 + s alpha_M, s = j omega (or omega: raxis) */
    dd m2r, m2i, gi;     /* Re m2, Im m2 and Im g in double-double, for the residual */
    dd *ad;              /* nr x 2: j omega c_q U_r^T x (re, im) in double-double, for the residual */
    pl_freq_counts cnt;  /* solves, refinement steps, double-double residuals (freq.h) */
    int xreal;           /* F real (real, no modal damping): x is real, its im parts are 0 */
    double *rk;          /* 3 x nz x (2k+1): the rows of K (dynamic columns), K (condensed columns)
                          * and M0 (dynamic row and column), 0 outside the band, for the complex
                          * residual (NULL when F is real: freq_kernel.c reads the bands) */
    size_t rstride;      /* nz (2k+1) */
    double *xs, *rs;     /* nz: real scratch of real_solve and of the real residual */
    pl_fk fk;            /* xreal: F at the point in double-double, for the residual (freq_kernel.h) */
    int fk_hub;          /* the operator fk holds: the bordered one (the hub's index), the z band
                          * (-1), or none yet at this point (-2) */
    double *zero;        /* nz zeros */
    cplx *xl, *d, *fd;   /* nz: low part of the iterate, correction, F times it */
    cplx g;              /* 1 + j omega beta_K (raxis: undamped, 1) */
    int path;            /* 0: bordered r solve, 1: z solve (S_bb singular) */
    cplx s_hh, sigma;
    cplx *ys;            /* ne: S_bb^-1 s_col (s_col: the hub column's elastic rows) */
    cplx *Y;             /* nz x nr: F0^-1 U_r */
    cplx *W;             /* nr x nr: I + j omega diag(c) U_r^T Y, LU factored */
    lapack_int *wpiv;
    cplx *x, *r, *t1;    /* nz vectors: solution, residual (or right-hand side), scratch */
    cplx *t2;            /* nr: Woodbury coefficients */
} fr_ws;

static int is_alg(const pl_system *s, int i) { return s->alg && s->alg[i]; }

/* Entry (i, j) of the z operator, i, j != hub (as pl_sys_zfactor builds it). */
static cplx entry(const fr_ws *w, int i, int j)
{
    size_t at = (size_t)(2 * w->s->k + 1) * (size_t)i + (size_t)(j - i + w->s->k);
    const double *kd = w->rk, *ka = kd + w->rstride, *md = ka + w->rstride;
    return w->g * kd[at] + ka[at] + w->m2 * md[at];
}
/* M0 (i, j) on the dynamic rows and columns, 0 on the condensed ones */
static double m_dyn(const pl_system *s, int i, int j)
{
    return is_alg(s, i) || is_alg(s, j) ? 0.0 : PL_BAND_AT(&s->M0, i, j);
}
static double entry_real(const fr_ws *w, int i, int j) /* the same when real (g = 1, m2 real) */
{
    return PL_BAND_AT(&w->s->K, i, j) + creal(w->m2) * m_dyn(w->s, i, j);
}

static void ws_free(fr_ws *w)
{
    pl_zbandlu_free(&w->lu);
    pl_zbandlu_free(&w->zlu);
    pl_bandlu_free(&w->rlu);
    pl_bandlu_free(&w->rzlu);
    pl_fk_free(&w->fk);
    void *a[] = {w->zr, w->m, w->kap, w->Ur, w->bz, w->cz, w->br, w->cr, w->sc, w->ys, w->Y, w->W,
                 w->wpiv, w->x, w->r, w->t1, w->t2, w->scz, w->mlo, w->ad, w->rk, w->xs, w->rs, w->zero, w->xl, w->d, w->fd};
    for (size_t i = 0; i < sizeof a / sizeof a[0]; i++) pl_free(a[i]);
    memset(w, 0, sizeof *w);
}

/* The factor of S_bb, allocated if needed; the z band's factor is freed (one at a time). */
static pl_status e_alloc(fr_ws *w, pl_error *err)
{
    if (w->real) {
        pl_bandlu_free(&w->rzlu);
        return w->rlu.ab ? PL_OK : pl_bandlu_init(&w->rlu, w->ne, w->ke, err);
    }
    pl_zbandlu_free(&w->zlu);
    return w->lu.ab ? PL_OK : pl_zbandlu_init(&w->lu, w->ne, w->ke, err);
}

/* A real solve of v's real parts where v is real (xreal), else the complex one. */
static void real_solve(const fr_ws *w, const pl_bandlu *lu, cplx *v)
{
    if (!w->xreal) {
        pl_bandlu_solve_complex(lu, v, 1);
        return;
    }
    double *t = w->xs;
    for (int i = 0; i < lu->n; i++) t[i] = creal(v[i]);
    pl_bandlu_solve(lu, t, 1);
    for (int i = 0; i < lu->n; i++) v[i] = t[i];
}

static void e_solve(const fr_ws *w, cplx *v)
{
    if (w->real) real_solve(w, &w->rlu, v);
    else pl_zbandlu_solve_narrow(&w->lu, v);
}

/* The z band scaled by scz (the operator of pl_sys_zfactor: entry()), factored; the S_bb factor
 * is freed. */
static pl_status z_factor(fr_ws *w, pl_error *err)
{
    int nz = w->nz, k = w->s->k;
    size_t ld = (size_t)(3 * k + 1);
    pl_status st;
    if (w->real) {
        pl_bandlu_free(&w->rlu);
        if (!w->rzlu.ab && (st = pl_bandlu_init(&w->rzlu, nz, k, err))) return st;
    } else {
        pl_zbandlu_free(&w->lu);
        if (!w->zlu.ab && (st = pl_zbandlu_init(&w->zlu, nz, k, err))) return st;
    }
    for (int j = 0; j < nz; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < nz; i++) {
            size_t at = (size_t)(2 * k + i - j) + ld * (size_t)j;
            if (w->real) w->rzlu.ab[at] = entry_real(w, i, j) * (w->scz[i] * w->scz[j]);
            else w->zlu.ab[at] = entry(w, i, j) * (w->scz[i] * w->scz[j]);
        }
    return w->real ? pl_bandlu_factor_narrow(&w->rzlu, err) : pl_zbandlu_factor_narrow(&w->zlu, err);
}

static void z_solve(const fr_ws *w, cplx *v)
{
    if (w->real) real_solve(w, &w->rzlu, v);
    else pl_zbandlu_solve_narrow(&w->zlu, v);
}

/* Frequency-independent set-up: rigid vector, hub border, r-space input/output and damping. */
static pl_status ws_init(fr_ws *w, const pl_system *s, const int *inputs, int ni, const int *outputs,
                         int no, pl_error *err)
{
    memset(w, 0, sizeof *w);
    int nz = s->nz, h = s->hub;
    w->s = s;
    w->nz = nz;
    w->ne = nz - 1;
    w->ke = s->k < w->ne - 1 ? s->k : (w->ne > 1 ? w->ne - 1 : 0);
    w->nr = s->nr;
    size_t n = (size_t)nz, nr = (size_t)w->nr, ne = (size_t)w->ne;
    w->zr = pl_dalloc(n, err);
    w->m = pl_dalloc(n, err);
    w->mlo = pl_dalloc(n, err);
    w->rstride = n * (size_t)(2 * s->k + 1);
    w->real = s->beta_K == 0.0 && s->alpha_M == 0.0;
    w->xreal = w->real && w->nr == 0;
    w->rk = w->xreal ? NULL : pl_calloc(3 * w->rstride, sizeof(double));
    w->xs = pl_dalloc(n, err);
    w->rs = pl_dalloc(n, err);
    w->zero = pl_calloc(n, sizeof(double));
    w->xl = pl_calloc(n, sizeof(cplx));
    w->d = pl_calloc(n, sizeof(cplx));
    w->fd = pl_calloc(n, sizeof(cplx));
    w->ad = nr ? pl_calloc(2 * nr, sizeof(dd)) : NULL;
    w->kap = pl_dalloc(n, err);
    w->ni = ni;
    w->no = no;
    w->bz = pl_dalloc(n * (size_t)ni, err);
    w->cz = pl_dalloc(n * (size_t)no, err);
    w->br = pl_dalloc(n * (size_t)ni, err);
    w->cr = pl_dalloc(n * (size_t)no, err);
    w->sc = pl_dalloc(n, err);
    w->scz = pl_dalloc(n, err);
    w->Ur = nr ? pl_dalloc(n * nr, err) : NULL;
    w->ys = pl_calloc(ne + 1, sizeof(cplx));
    w->Y = nr ? pl_calloc(n * nr, sizeof(cplx)) : NULL;
    w->W = nr ? pl_calloc(nr * nr, sizeof(cplx)) : NULL;
    w->wpiv = nr ? pl_calloc(nr, sizeof(lapack_int)) : NULL;
    w->x = pl_calloc(n, sizeof(cplx));
    w->r = pl_calloc(n, sizeof(cplx));
    w->t1 = pl_calloc(n, sizeof(cplx));
    w->t2 = nr ? pl_calloc(nr, sizeof(cplx)) : NULL;
    int ok = w->zr && w->m && w->mlo && (w->xreal || w->rk) && w->xs && w->rs && w->zero && w->xl && w->d && w->fd && (!nr || w->ad) && w->kap && w->bz && w->cz && w->br && w->cr && w->sc && w->scz &&
             (!nr || (w->Ur && w->Y && w->W && w->wpiv)) &&
             w->ys && w->x && w->r && w->t1 && (!nr || w->t2);
    if (ok && w->ne > 0 && e_alloc(w, err) != PL_OK) ok = 0;
    w->fk_hub = -2;
    if (!ok) {
        ws_free(w);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the frequency response of %d coordinates", nz);
    }
    for (int i = 0; w->rk && i < nz; i++) /* the complex residual's rows */
        for (int j = i - s->k < 0 ? 0 : i - s->k; j <= i + s->k && j < nz; j++) {
            size_t at = (size_t)(2 * s->k + 1) * (size_t)i + (size_t)(j - i + s->k);
            double kij = PL_BAND_AT(&s->K, i, j);
            if (is_alg(s, j)) w->rk[w->rstride + at] = kij;
            else w->rk[at] = kij;
            w->rk[2 * w->rstride + at] = m_dyn(s, i, j);
        }
    if (w->xreal && pl_fk_init(&w->fk, &s->K, &s->M0, s->alg, err) != PL_OK) {
        ws_free(w);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the frequency response of %d coordinates", nz);
    }
    /* rigid rotation in z: theta = 1, every displacement x_j, every rotation 1 (z = T^-1 e_hub) */
    for (int i = 0; i < nz; i++) w->zr[i] = (i == h ? 1.0 : 0.0) - (s->t ? s->t[i] : 0.0);
    for (int i = 0; i < nz; i++)
        if (is_alg(s, i)) w->zr[i] = 0.0;
    /* m = M~ z_rigid, kap = K z_rigid and the size |K| |z_rigid| of the terms that cancel */
    double kmax = 0.0, kabs = 0.0;
    for (int i = 0; i < nz; i++) {
        double ki = 0.0, ka = 0.0;
        dsum mi = {0.0, 0.0};
        int j0 = i - s->k < 0 ? 0 : i - s->k, j1 = i + s->k >= nz ? nz - 1 : i + s->k;
        for (int j = j0; j <= j1; j++) {
            double kij = PL_BAND_AT(&s->K, i, j);
            ki += kij * w->zr[j];
            ka += fabs(kij * w->zr[j]);
            if (!is_alg(s, i) && !is_alg(s, j)) dsum_add(&mi, PL_BAND_AT(&s->M0, i, j), w->zr[j], 1);
        }
        dd md = dsum_dd(mi);
        w->m[i] = md.hi;
        w->mlo[i] = md.lo;
        w->kap[i] = ki;
        if (fabs(ki) > kmax) kmax = fabs(ki);
        if (ka > kabs) kabs = ka;
    }
    if (kmax <= FR_RIGID_TOL * kabs) memset(w->kap, 0, sizeof(double) * n); /* exact: no strain */
    w->kabs = kabs;
    w->mmax = 0.0;
    for (int i = 0; i < nz; i++) w->mmax = fmax(w->mmax, fabs(w->m[i]));
    w->J = 0.0;
    w->kap_hh = 0.0;
    dsum jd = {0.0, 0.0};
    for (int i = 0; i < nz; i++) {
        dsum_add(&jd, w->zr[i], w->m[i], 1);
        jd.c += w->zr[i] * w->mlo[i];
    }
    dd jt = dsum_dd(jd);
    w->J = jt.hi;
    w->Jlo = jt.lo;
    for (int i = 0; i < nz; i++) {
        w->kap_hh += w->zr[i] * w->kap[i];
    }
    /* r-space inputs b_r = T^-T b_z (hub: z_rigid . b), outputs c_r = C T^-1 (hub: C z_rigid);
     * condensed rows of B carry the voltage load (kept), condensed columns of C do not enter. */
    for (int j = 0; j < ni; j++) {
        double *b = &w->bz[n * (size_t)j], *br = &w->br[n * (size_t)j], bh = 0.0;
        pl_spvec_to_dense(&s->B[inputs[j]], b, nz);
        for (int i = 0; i < nz; i++) {
            bh += w->zr[i] * b[i];
            br[i] = b[i];
        }
        br[h] = bh;
    }
    for (int k = 0; k < no; k++) {
        double *c = &w->cz[n * (size_t)k], *cr = &w->cr[n * (size_t)k], ch = 0.0;
        pl_spvec_to_dense(&s->C[outputs[k]], c, nz);
        for (int i = 0; i < nz; i++) {
            if (!is_alg(s, i)) ch += c[i] * w->zr[i];
            cr[i] = is_alg(s, i) ? 0.0 : c[i];
        }
        cr[h] = ch;
    }
    for (int q = 0; q < w->nr; q++) {
        const double *u = &s->U[(size_t)q * n];
        double *ur = &w->Ur[(size_t)q * n];
        double uh = 0.0;
        for (int i = 0; i < nz; i++) {
            ur[i] = is_alg(s, i) ? 0.0 : u[i];
            uh += w->zr[i] * ur[i];
        }
        ur[h] = uh;
    }
    return PL_OK;
}

/* Elastic-block index e (0..ne-1) <-> z index (the hub is z index s->hub). */
static int ez(const fr_ws *w, int e) { return e < w->s->hub ? e : e + 1; }

static cplx hub_col(const fr_ws *w, int i) /* s_col at z index i != hub */
{
    if (is_alg(w->s, i)) return w->g * w->kap[i];
    return w->m2 * w->m[i] + w->g * w->kap[i];
}
static cplx hub_row(const fr_ws *w, int j) /* s_row at z index j != hub (a dynamic row) */
{
    if (is_alg(w->s, j)) return w->kap[j];
    return w->m2 * w->m[j] + w->g * w->kap[j];
}

/* Base solve F0 x = v in r-space (F0 = F without modal damping), vectors of nz, in place. */
static void base_solve(fr_ws *w, cplx *v)
{
    const pl_system *s = w->s;
    int nz = w->nz, h = s->hub, ne = w->ne;
    if (w->path == 0) {
        cplx *zb = w->t1;
        for (int e = 0; e < ne; e++) zb[e] = w->sc[ez(w, e)] * v[ez(w, e)];
        if (ne > 0) e_solve(w, zb);
        cplx acc = v[h];
        for (int e = 0; e < ne; e++) {
            zb[e] *= w->sc[ez(w, e)];
            acc -= hub_row(w, ez(w, e)) * zb[e];
        }
        cplx xh = acc / w->sigma;
        v[h] = xh;
        for (int e = 0; e < ne; e++) v[ez(w, e)] = zb[e] - w->ys[e] * xh;
        return;
    }
    /* z path: x_z = S_z^-1 T^T v, x_r = T x_z */
    cplx th = v[h];
    if (s->t)
        for (int j = 0; j < nz; j++) th += s->t[j] * v[j];
    v[h] = th;
    for (int j = 0; j < nz; j++) v[j] *= w->scz[j];
    z_solve(w, v);
    for (int j = 0; j < nz; j++) v[j] *= w->scz[j];
    if (s->t)
        for (int j = 0; j < nz; j++)
            if (j != h) v[j] += s->t[j] * v[h];
}

/* Full solve with modal damping by Woodbury: x = x0 - Y W^-1 (j omega c o U_r^T x0). */
static void full_solve(fr_ws *w, cplx *v)
{
    base_solve(w, v);
    if (w->nr == 0) return;
    int nz = w->nz, nr = w->nr;
    cplx *eta = w->t2;
    for (int q = 0; q < nr; q++) {
        const double *u = &w->Ur[(size_t)q * (size_t)nz];
        cplx a = 0.0;
        for (int i = 0; i < nz; i++) a += u[i] * v[i];
        eta[q] = I * w->omega * w->s->c[q] * a;
    }
    LAPACKE_zgetrs(LAPACK_COL_MAJOR, 'N', nr, 1, (lapack_complex_double *)w->W, nr, w->wpiv,
                   (lapack_complex_double *)eta, nr);
    for (int q = 0; q < nr; q++) {
        const cplx *y = &w->Y[(size_t)q * (size_t)nz];
        for (int i = 0; i < nz; i++) v[i] -= y[i] * eta[q];
    }
}

/* Row i of F x, the band part: K on the dynamic columns (sum 0, 1), on the condensed ones
 * (2, 3: K unscaled), M0 on the dynamic ones of a dynamic row (4, 5), re and im apart, from the
 * rows of ws_init; column `skip` (the hub in r, -1 in z) left out. *mag += |F_ij| |x_j|
 * (|.| = |re| + |im|). Complex F or x only (the real case: freq_kernel.c). */
static inline void band_row(const fr_ws *w, int i, int skip, const cplx *x, int exact, dsum sum[6], double *mag)
{
    int nz = w->nz, k = w->s->k, wd = 2 * k + 1;
    int j0 = i - k < 0 ? 0 : i - k, j1 = i + k >= nz ? nz - 1 : i + k;
    const double *kd = &w->rk[(size_t)wd * (size_t)i - (size_t)(i - k)], *ka = kd + w->rstride,
                 *md = ka + w->rstride; /* indexed by the column j */
    double kabs = 0.0, aabs = 0.0, mabs = 0.0;
    for (int j = j0; j <= j1; j++) {
        if (j == skip) continue;
        double xr = creal(x[j]), xi = cimag(x[j]), xa = fabs(xr) + fabs(xi);
        dsum_add(&sum[0], kd[j], xr, exact);
        dsum_add(&sum[2], ka[j], xr, exact);
        dsum_add(&sum[4], md[j], xr, exact);
        dsum_add(&sum[1], kd[j], xi, exact);
        dsum_add(&sum[3], ka[j], xi, exact);
        dsum_add(&sum[5], md[j], xi, exact);
        kabs += fabs(kd[j]) * xa;
        aabs += fabs(ka[j]) * xa;
        mabs += fabs(md[j]) * xa;
    }
    *mag += nrm1(w->g) * kabs + aabs + nrm1(w->m2) * mabs;
}

/* r_i = v_i - (g K x + K_alg x + m2 M x)_i - (j omega U_r c U_r^T x)_i from the row sums, in
 * double-double (exact) or double. */
static inline cplx row_residual(const fr_ws *w, int i, double v, const dsum sum[6], int exact)
{
    int nr = w->nr;
    if (!exact) {
        double kr = sum[0].s, ki = sum[1].s, mr = sum[4].s, mi = sum[5].s;
        double gi = cimag(w->g), m2r = creal(w->m2), m2i = cimag(w->m2);
        double re = kr - gi * ki + sum[2].s + m2r * mr - m2i * mi;
        double im = ki + gi * kr + sum[3].s + m2r * mi + m2i * mr;
        for (int q = 0; q < nr; q++) {
            double u = w->Ur[(size_t)q * (size_t)w->nz + (size_t)i];
            re += w->ad[2 * q].hi * u;
            im += w->ad[2 * q + 1].hi * u;
        }
        return (v - re) - I * im;
    }
    dd kr = dsum_dd(sum[0]), ki = dsum_dd(sum[1]), mr = dsum_dd(sum[4]), mi = dsum_dd(sum[5]);
    dd re = dd_add(dd_add(kr, dd_neg(dd_mul(w->gi, ki))), dsum_dd(sum[2]));
    dd im = dd_add(dd_add(ki, dd_mul(w->gi, kr)), dsum_dd(sum[3]));
    re = dd_add(re, dd_add(dd_mul(w->m2r, mr), dd_neg(dd_mul(w->m2i, mi))));
    im = dd_add(im, dd_add(dd_mul(w->m2r, mi), dd_mul(w->m2i, mr)));
    for (int q = 0; q < nr; q++) {
        dd u = {w->Ur[(size_t)q * (size_t)w->nz + (size_t)i], 0.0};
        re = dd_add(re, dd_mul(w->ad[2 * q], u));
        im = dd_add(im, dd_mul(w->ad[2 * q + 1], u));
    }
    dd rr = two_sum(v, -re.hi);
    return (rr.hi + (rr.lo - re.lo)) - I * im.hi - I * im.lo;
}

/* The terms of the hub's row or column at x = xr + j xi: (m + mlo) x into the M sums (with_m)
 * and kap x into the K sums kslot, kslot + 1 (0: dynamic, 2: condensed). */
static inline void rigid_terms(dsum sum[6], int with_m, double m, double mlo, double kap, int kslot, double xr,
                               double xi, int exact)
{
    if (with_m) {
        dsum_add(&sum[4], m, xr, exact);
        dsum_add(&sum[5], m, xi, exact);
        sum[4].c += mlo * xr;
        sum[5].c += mlo * xi;
    }
    dsum_add(&sum[kslot], kap, xr, exact);
    dsum_add(&sum[kslot + 1], kap, xi, exact);
}

/* r = v - F x, in r-space (z = 0: the bordered operator, scaling sc) or in z (z = 1: the z band,
 * scaling scz), with K x and M x formed separately from the stored (exact) matrix entries;
 * exact: in double-double (the refinement's residual, so that refinement improves the forward
 * error and not only the backward error), else in double (the check whether refinement is
 * needed). Returns the scaled backward error max|sc r| / max(sc (|F||x| + |v|)). */
static inline double residual_in(fr_ws *w, const double *v, const cplx *x, cplx *r, int z, int exact,
                                 double *den_out)
{
    const pl_system *s = w->s;
    int nz = w->nz, h = s->hub;
    const double *sc = z ? w->scz : w->sc;
    double num = 0.0, den = 0.0, om2 = nrm1(w->m2), ag = nrm1(w->g);
    for (int q = 0; q < w->nr; q++) { /* j omega c_q (U_r^T x)_q */
        const double *u = &w->Ur[(size_t)q * (size_t)nz];
        dsum ar = {0.0, 0.0}, ai = {0.0, 0.0};
        for (int i = 0; i < nz; i++) {
            dsum_add(&ar, u[i], creal(x[i]), exact);
            dsum_add(&ai, u[i], cimag(x[i]), exact);
        }
        dd oc = exact ? dd_prod(w->omega, s->c[q]) : (dd){w->omega * s->c[q], 0.0};
        w->ad[2 * q] = exact ? dd_neg(dd_mul(oc, dsum_dd(ai))) : (dd){-oc.hi * ai.s, 0.0};
        w->ad[2 * q + 1] = exact ? dd_mul(oc, dsum_dd(ar)) : (dd){oc.hi * ar.s, 0.0};
    }
    for (int i = 0; i < nz; i++) {
        dsum sum[6] = {{0.0, 0.0}};
        double mag = 0.0;
        if (z) {
            band_row(w, i, -1, x, exact, sum, &mag);
        } else if (i == h) { /* hub row: z_rigid^T F (M~ z_rigid, K z_rigid) */
            double xr = creal(x[h]), xi = cimag(x[h]), xa = fabs(xr) + fabs(xi);
            rigid_terms(sum, 1, w->J, w->Jlo, w->kap_hh, 0, xr, xi, exact);
            mag += (om2 * fabs(w->J) + ag * fabs(w->kap_hh)) * xa;
            for (int j = 0; j < nz; j++) {
                if (j == h) continue;
                xr = creal(x[j]), xi = cimag(x[j]), xa = fabs(xr) + fabs(xi);
                int aj = is_alg(s, j);
                rigid_terms(sum, !aj, w->m[j], w->mlo[j], w->kap[j], aj ? 2 : 0, xr, xi, exact);
                mag += (om2 * fabs(w->m[j]) + (aj ? 1.0 : ag) * fabs(w->kap[j])) * xa;
            }
        } else { /* the hub column (s_col), then the band */
            double xr = creal(x[h]), xi = cimag(x[h]), xa = fabs(xr) + fabs(xi);
            int alg_i = is_alg(s, i);
            rigid_terms(sum, !alg_i, w->m[i], w->mlo[i], w->kap[i], 0, xr, xi, exact);
            mag += ((alg_i ? 0.0 : om2 * fabs(w->m[i])) + ag * fabs(w->kap[i])) * xa;
            band_row(w, i, h, x, exact, sum, &mag);
        }
        r[i] = row_residual(w, i, v[i], sum, exact);
        double si = sc[i], ri = si * nrm1(r[i]), di = si * (mag + fabs(v[i]));
        if (ri > num) num = ri;
        if (di > den) den = di;
    }
    *den_out = den;
    if (!(den > 0.0)) return num > 0.0 ? INFINITY : 0.0;
    return num / den;
}

/* residual_in (complex F or x; each case compiled with its constants), or the real kernel of
 * freq_kernel.c, the operator at this point (bordered or z) set up at its first residual. */
static double residual(fr_ws *w, const double *v, const cplx *x, cplx *r, int z, int exact, double *den)
{
    w->cnt.exact += exact;
    if (!w->xreal) return exact ? residual_in(w, v, x, r, z, 1, den) : residual_in(w, v, x, r, z, 0, den);
    int nz = w->nz, hub = z ? -1 : w->s->hub;
    if (w->fk_hub != hub) {
        pl_fk_set(&w->fk, w->m2r.hi, w->m2r.lo, hub, w->m, w->mlo, w->kap, w->J, w->Jlo, w->kap_hh);
        w->fk_hub = hub;
    }
    for (int i = 0; i < nz; i++) w->xs[i] = creal(x[i]);
    double num;
    pl_fk_residual(&w->fk, v, w->xs, w->rs, z ? w->scz : w->sc, exact, &num, den);
    for (int i = 0; i < nz; i++) r[i] = w->rs[i];
    if (!(*den > 0.0)) return num > 0.0 ? INFINITY : 0.0;
    return num / *den;
}

/* One refinement step's bookkeeping after the correction d = F^-1 r (relative size rel =
 * max|d| / max|x|, scaled). Where d is small the iterate x + xl (a double-double pair, so that
 * the step is not lost to the rounding of x) gains d and the residual becomes r - F d with F d in
 * double: its error eps |F| |d| moves x by about cond eps |d| <= rel |d| (the first correction
 * measures cond eps), below FR_INCR_TOL^2 |x|. Otherwise x gains d and the residual is computed
 * anew in double-double. Returns the scaled backward error (den = max sc (|F||x| + |v|) of the
 * first residual, in the incremental case). */
static double refine_step(fr_ws *w, const double *v, const cplx *d, cplx *r, int z, double rel, double den)
{
    int nz = w->nz;
    const double *sc = z ? w->scz : w->sc;
    cplx *x = w->x, *xl = w->xl, *fd = w->fd;
    if (!(rel <= FR_INCR_TOL)) {
        for (int i = 0; i < nz; i++) x[i] += xl[i] + d[i], xl[i] = 0.0;
        return residual(w, v, x, r, z, 1, &den);
    }
    for (int i = 0; i < nz; i++) {
        dd re = two_sum(creal(x[i]), creal(d[i])), im = two_sum(cimag(x[i]), cimag(d[i]));
        x[i] = re.hi + I * im.hi;
        xl[i] += re.lo + I * im.lo;
    }
    double den2;
    residual(w, w->zero, d, fd, z, 0, &den2); /* fd = -F d */
    double num = 0.0;
    for (int i = 0; i < nz; i++) {
        r[i] += fd[i];
        num = maxd(num, sc[i] * nrm1(r[i]));
    }
    if (!(den > 0.0)) return num > 0.0 ? INFINITY : 0.0;
    return num / den;
}

/* c^T (x + xl) over the dynamic coordinates (z: condensed ones left out) */
static cplx out_value(const fr_ws *w, const double *c, int z)
{
    cplx y = 0.0, yl = 0.0;
    for (int i = 0; i < w->nz; i++)
        if (!z || !is_alg(w->s, i)) {
            y += c[i] * w->x[i];
            yl += c[i] * w->xl[i];
        }
    return y + yl;
}

static double safe_scale(double d) { return d > 0.0 && isfinite(d) ? 1.0 / sqrt(d) : 1.0; }

/* The point s = j omega, or s = omega (raxis, undamped systems only). */
static void set_point(fr_ws *w, double omega, int raxis)
{
    w->omega = omega;
    double al = w->s->alpha_M; /* raxis: undamped only */
    w->m2 = raxis ? omega * omega : -(omega * omega) + I * omega * al;
    dd l2 = dd_prod(omega, omega);
    w->m2r = raxis ? l2 : dd_neg(l2);
    w->m2i = raxis ? (dd){0.0, 0.0} : dd_prod(omega, al);
    w->g = 1.0 + I * omega * w->s->beta_K;
    w->gi = dd_prod(omega, w->s->beta_K);
    w->fk_hub = -2;
}

/* Factors at the point of set_point. *singular = 1 for an exact undamped resonance. force_z:
 * factor the whole z band (path 1) without trying S_bb. */
static pl_status prepare(fr_ws *w, int force_z, int *singular, pl_error *err)
{
    const pl_system *s = w->s;
    int nz = w->nz, h = s->hub, ne = w->ne, ke = w->ke;
    double omega = w->omega, om2 = nrm1(w->m2);
    *singular = 0;
    double ag = nrm1(w->g);
    for (int i = 0; i < nz; i++) {
        double kd = fabs(PL_BAND_AT(&s->K, i, i)), md = fabs(PL_BAND_AT(&s->M0, i, i));
        double d = is_alg(s, i) ? kd : maxd(ag * kd, om2 * md);
        if (i == h) d = maxd(om2 * fabs(w->J), ag * fabs(w->kap_hh));
        w->sc[i] = safe_scale(d);
    }
    w->s_hh = w->m2 * w->J + w->g * w->kap_hh;
    w->path = 0;
    pl_status st = force_z ? PL_E_NUMERIC : PL_OK;
    if (ne > 0 && !force_z) { /* elastic band, scaled: lu(e, f) = sc_e F(ez e, ez f) sc_f */
        pl_error e2 = {0};
        if ((st = e_alloc(w, &e2)) != PL_OK) return pl_fail(err, st, "%s", e2.message);
        size_t ld = (size_t)(3 * ke + 1);
        const double *sc = w->sc;
        double m2 = creal(w->m2);
        for (int f = 0; f < ne; f++) {
            int j = ez(w, f), e0 = f - ke < 0 ? 0 : f - ke, e1 = f + ke < ne ? f + ke : ne - 1;
            if (!w->real) {
                for (int e = e0; e <= e1; e++) {
                    int i = ez(w, e);
                    w->lu.ab[(size_t)(2 * ke + e - f) + ld * (size_t)f] = entry(w, i, j) * w->sc[i] * w->sc[j];
                }
                continue;
            }
            /* entry_real, inline: column j of K and M0 from their symmetric bands */
            double *col = w->rlu.ab + ((ptrdiff_t)ld * f + 2 * ke - f), sj = sc[j];
            const unsigned char *alg = s->alg;
            int dj = !(alg && alg[j]);
            for (int e = e0; e <= e1; e++) {
                int i = e < h ? e : e + 1;
                double mv = dj && !(alg && alg[i]) ? PL_BAND_AT(&s->M0, i, j) : 0.0;
                col[e] = (PL_BAND_AT(&s->K, i, j) + m2 * mv) * sc[i] * sj;
            }
        }
        st = w->real ? pl_bandlu_factor_narrow(&w->rlu, &e2) : pl_zbandlu_factor_narrow(&w->lu, &e2);
    }
    if (st == PL_OK) {
        cplx *y = w->ys;
        for (int e = 0; e < ne; e++) y[e] = w->sc[ez(w, e)] * hub_col(w, ez(w, e));
        if (ne > 0) e_solve(w, y);
        cplx acc = 0.0;
        double mag = nrm1(w->s_hh);
        for (int e = 0; e < ne; e++) {
            y[e] *= w->sc[ez(w, e)];
            cplx t = hub_row(w, ez(w, e)) * y[e];
            acc += t;
            mag += nrm1(t);
        }
        w->sigma = w->s_hh - acc;
        if (!(nrm1(w->sigma) > FR_SINGULAR_TOL * mag) || !isfinite(nrm1(w->sigma))) {
            if (w->nr == 0) {
                *singular = 1;
                return PL_OK;
            }
            if (w->sigma == 0.0) w->sigma = DBL_EPSILON * mag; /* the residual check judges */
        }
    } else { /* exact clamped-beam frequency (or forced): factor the whole z band */
        w->path = 1;
        for (int i = 0; i < nz; i++) {
            double kd = fabs(PL_BAND_AT(&s->K, i, i)), md = fabs(PL_BAND_AT(&s->M0, i, i));
            w->scz[i] = safe_scale(is_alg(s, i) ? kd : maxd(ag * kd, om2 * md));
        }
        pl_error e2 = {0};
        if (z_factor(w, &e2) != PL_OK) {
            if (e2.status == PL_E_NOMEM) return pl_fail(err, PL_E_NOMEM, "%s", e2.message);
            if (w->nr == 0) {
                *singular = 1;
                return PL_OK;
            }
            return pl_fail(err, PL_E_NUMERIC, "frequency response at f = %.9g Hz: singular system",
                           omega / (2.0 * PL_PI));
        }
    }
    if (w->nr > 0) { /* Y = F0^-1 U_r, W = I + j omega diag(c) U_r^T Y */
        int nr = w->nr;
        for (int q = 0; q < nr; q++) {
            cplx *y = &w->Y[(size_t)q * (size_t)nz];
            const double *u = &w->Ur[(size_t)q * (size_t)nz];
            for (int i = 0; i < nz; i++) y[i] = u[i];
            base_solve(w, y);
        }
        for (int a = 0; a < nr; a++)
            for (int b = 0; b < nr; b++) {
                const double *u = &w->Ur[(size_t)a * (size_t)nz];
                const cplx *y = &w->Y[(size_t)b * (size_t)nz];
                cplx d = 0.0;
                for (int i = 0; i < nz; i++) d += u[i] * y[i];
                w->W[(size_t)a + (size_t)nr * (size_t)b] = (a == b ? 1.0 : 0.0) + I * omega * s->c[a] * d;
            }
        lapack_int info = LAPACKE_zgetrf(LAPACK_COL_MAJOR, nr, nr, (lapack_complex_double *)w->W, nr, w->wpiv);
        if (info != 0)
            return pl_fail(err, PL_E_NUMERIC, "frequency response at f = %.9g Hz: singular modal damping correction",
                           omega / (2.0 * PL_PI));
    }
    return PL_OK;
}

static int all_finite(const cplx *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(creal(x[i])) || !isfinite(cimag(x[i]))) return 0;
    return 1;
}

/* High frequencies: where omega^2 M z_rigid dwarfs the rounding eps |K| |z_rigid| of the rigid
 * cancellation, the z band is solved directly (pl_sys_zfactor). There the bordered form would
 * lose the hub's reaction to a remote load (an evanescent, tiny theta computed as a difference),
 * while in z it is an ordinary band unknown. Undamped or beta_K only (modal damping stays in r).
 * Refined with the z residual in double-double. */
static int use_z(const fr_ws *w, double omega)
{
    return w->s->t && w->nr == 0 && DBL_EPSILON * w->kabs <= 1e-14 * omega * omega * w->mmax;
}

/* The scaled z band at the point, factored once for every input; *singular for a zero pivot. */
static pl_status z_prepare(fr_ws *w, int *singular, pl_error *err)
{
    const pl_system *s = w->s;
    int nz = w->nz;
    double om2 = nrm1(w->m2), ag = nrm1(w->g);
    *singular = 0;
    for (int i = 0; i < nz; i++) {
        double kd = fabs(PL_BAND_AT(&s->K, i, i)), md = fabs(PL_BAND_AT(&s->M0, i, i));
        w->scz[i] = safe_scale(is_alg(s, i) ? kd : maxd(ag * kd, om2 * md));
    }
    pl_error e2 = {0};
    if (z_factor(w, &e2) != PL_OK) {
        if (e2.status == PL_E_NOMEM) return pl_fail(err, PL_E_NOMEM, "%s", e2.message);
        *singular = 1;
    }
    return PL_OK;
}

/* Where one output's refinement stopped: its value, or singular, or the failed residual. */
typedef struct fr_out {
    int done;  /* refinement stopped (1), or stops after the next residual (2) */
    int sing;  /* singular point: the value is NaN */
    int fail;  /* the residual stayed above FR_REFINE_TOL: an error */
    double eta;
    cplx y;
} fr_out;

static int refine_done(double dn, double xn, cplx dy, cplx y)
{
    return dn <= 4.0 * DBL_EPSILON * xn && nrm1(dy) <= 4.0 * DBL_EPSILON * nrm1(y);
}

/* z path, one input b (z) and every output: the refinement steps are shared, and each output
 * stops at the step at which a single-output solve would stop (its own correction at rounding
 * level), so that every pair equals the solve of that pair alone, bit for bit. */
static void z_solve_input(fr_ws *w, const double *b, fr_out *o)
{
    const pl_system *s = w->s;
    int nz = w->nz, no = w->no;
    cplx *x = w->x, *r = w->r, *d = w->d;
    w->cnt.solves++;
    for (int i = 0; i < nz; i++) x[i] = w->scz[i] * b[i], w->xl[i] = 0.0;
    z_solve(w, x);
    for (int i = 0; i < nz; i++) x[i] *= w->scz[i];
    double den, eta = residual(w, b, x, r, 1, 1, &den);
    int active = no;
    for (int q = 0; q < no; q++) o[q].done = o[q].fail = 0;
    for (int it = 0; it < 3 && active > 0 && eta != 0.0; it++) {
        for (int i = 0; i < nz; i++) d[i] = r[i] * w->scz[i];
        z_solve(w, d);
        w->cnt.steps++;
        double dn = 0.0, xn = 0.0;
        for (int i = 0; i < nz; i++) {
            d[i] *= w->scz[i];
            dn = maxd(dn, nrm1(d[i]) / w->scz[i]);
            xn = maxd(xn, nrm1(x[i] + d[i]) / w->scz[i]);
        }
        for (int q = 0; q < no; q++) {
            if (o[q].done) continue;
            const double *c = &w->cz[(size_t)nz * (size_t)q];
            cplx dy = 0.0, yy = 0.0;
            for (int i = 0; i < nz; i++)
                if (!is_alg(s, i)) {
                    dy += c[i] * d[i];
                    yy += c[i] * (x[i] + d[i]);
                }
            o[q].done = refine_done(dn, xn, dy, yy) ? 2 : 0; /* 2: stops with this step */
        }
        double eta0 = eta;
        eta = refine_step(w, b, d, r, 1, dn / xn, den);
        for (int q = 0; q < no; q++) {
            if (o[q].done != 2) continue;
            o[q].done = 1; /* the value after this step, the residual before it */
            o[q].eta = eta0;
            o[q].sing = !all_finite(x, nz);
            o[q].y = out_value(w, &w->cz[(size_t)nz * (size_t)q], 1);
            active--;
        }
    }
    int fin = all_finite(x, nz);
    for (int q = 0; q < no; q++) {
        if (o[q].done) continue;
        o[q].eta = eta;
        o[q].sing = !fin;
        o[q].y = out_value(w, &w->cz[(size_t)nz * (size_t)q], 1);
    }
    for (int q = 0; q < no; q++) /* z path: a non-finite solution is singular before the residual */
        o[q].fail = !o[q].sing && !(o[q].eta <= FR_REFINE_TOL);
}

/* Bordered r path, one input v (r) and every output, after prepare(): iterative refinement
 * with the double-double residual until the correction is at the rounding level of x and of
 * the output (a tiny output, such as the hub's reaction to a self-equilibrated patch load, is
 * controlled on its own): up to FR_STEPS steps, then up to FR_STEPS_MAX while each correction
 * is at most half the previous one (refinement still converging: cond(F) eps near 1e-2 next to
 * a resonance of a fine mesh needs more than two steps; a correction that does not shrink is
 * not applied). Each output stops where a single-output solve would (see z_solve_input). */
static void r_solve_input(fr_ws *w, const double *v, fr_out *o)
{
    int nz = w->nz, no = w->no;
    cplx *x = w->x, *r = w->r, *d = w->d;
    for (int q = 0; q < no; q++) o[q].done = o[q].sing = o[q].fail = 0;
    w->cnt.solves++;
    for (int i = 0; i < nz; i++) x[i] = v[i], w->xl[i] = 0.0;
    full_solve(w, x);
    if (!all_finite(x, nz)) {
        for (int q = 0; q < no; q++) o[q].sing = 1;
        return;
    }
    double den, eta = residual(w, v, x, r, 0, 1, &den), dprev = INFINITY;
    int active = no;
    for (int it = 0; it < FR_STEPS_MAX && eta > 0.0 && active > 0; it++) {
        for (int i = 0; i < nz; i++) d[i] = r[i];
        full_solve(w, d);
        w->cnt.steps++;
        double dn = 0.0, xn = 0.0;
        for (int i = 0; i < nz; i++) {
            dn = maxd(dn, nrm1(d[i]) / w->sc[i]);
            xn = maxd(xn, nrm1(x[i] + d[i]) / w->sc[i]);
        }
        if (it >= FR_STEPS && !(dn <= 0.5 * dprev)) break; /* no longer converging */
        dprev = dn;
        for (int q = 0; q < no; q++) { /* the outputs' criteria on this correction */
            if (o[q].done) continue;
            const double *c = &w->cr[(size_t)nz * (size_t)q];
            cplx dy = 0.0, y = 0.0;
            for (int i = 0; i < nz; i++) {
                dy += c[i] * d[i];
                y += c[i] * (x[i] + d[i]);
            }
            o[q].done = refine_done(dn, xn, dy, y) ? 2 : 0; /* 2: stops after this step */
        }
        eta = refine_step(w, v, d, r, 0, dn / xn, den);
        for (int q = 0; q < no; q++) {
            if (o[q].done != 2) continue;
            o[q].done = 1;
            o[q].eta = eta;
            o[q].sing = !all_finite(x, nz);
            o[q].y = out_value(w, &w->cr[(size_t)nz * (size_t)q], 0);
            active--;
        }
    }
    int fin = all_finite(x, nz);
    for (int q = 0; q < no; q++) {
        if (o[q].done) continue;
        o[q].eta = eta;
        o[q].sing = !fin;
        o[q].y = out_value(w, &w->cr[(size_t)nz * (size_t)q], 0);
    }
    for (int q = 0; q < no; q++) { /* a failed residual is singular only when undamped and x not finite */
        if (o[q].eta <= FR_REFINE_TOL) o[q].sing = 0;
        else if (!(w->nr == 0 && o[q].sing)) o[q].fail = 1;
    }
}

/* Every pair at every point: re, im [point][output][input]; singular[p] = 1 (when not NULL)
 * where any pair is singular (those are NaN). label: name the pair in messages. One
 * factorization per point, ni solves. A pair whose bordered solve fails the residual test (near
 * an exact clamped-beam frequency S_bb is nearly singular while F is not: the antiresonances of
 * theta/torque) is solved again on the whole z band. *first_sing: the first singular point or
 * -1. */
static pl_status pass(const pl_system *s, const int *inputs, int ni, const int *outputs, int no,
                      const double *f_hz, int n, int raxis, double *re, double *im, int *singular,
                      int label, int *first_sing, pl_freq_counts *counts, int kernel, pl_error *err)
{
    *first_sing = -1;
    fr_ws w;
    pl_status st = ws_init(&w, s, inputs, ni, outputs, no, err);
    if (st) return st;
    if (kernel == 1) w.fk.fma = 0;
    size_t np = (size_t)ni * (size_t)no;
    fr_out *o = pl_calloc(np + (size_t)no, sizeof(fr_out)), *o2 = o + np;
    if (!o) {
        ws_free(&w);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the frequency response of %d x %d pairs", ni, no);
    }
    size_t nz = (size_t)w.nz;
    for (int p = 0; p < n && !st; p++) {
        double omega = 2.0 * PL_PI * f_hz[p];
        int sing = 0, z = use_z(&w, omega), any = 0, failed = 0;
        set_point(&w, omega, raxis);
        st = z ? z_prepare(&w, &sing, err) : prepare(&w, 0, &sing, err);
        for (int j = 0; j < ni && !st; j++) {
            fr_out *oj = &o[(size_t)j * (size_t)no];
            if (sing) {
                for (int q = 0; q < no; q++) oj[q].sing = 1, oj[q].fail = 0;
            } else if (z) {
                z_solve_input(&w, &w.bz[nz * (size_t)j], oj);
            } else {
                r_solve_input(&w, &w.br[nz * (size_t)j], oj);
            }
            for (int q = 0; q < no; q++) failed |= oj[q].fail;
        }
        if (!st && failed && !z && w.path == 0) { /* the failed pairs on the whole z band */
            int sing2 = 0;
            pl_error e2 = {0};
            pl_status s2 = prepare(&w, 1, &sing2, &e2);
            if (s2 == PL_E_NOMEM) st = pl_fail(err, s2, "%s", e2.message);
            for (int j = 0; j < ni && !st && !s2; j++) {
                fr_out *oj = &o[(size_t)j * (size_t)no];
                int again = 0;
                for (int q = 0; q < no; q++) again |= oj[q].fail;
                if (!again) continue;
                if (sing2) {
                    for (int q = 0; q < no; q++) o2[q].sing = 1, o2[q].fail = 0;
                } else {
                    r_solve_input(&w, &w.br[nz * (size_t)j], o2);
                }
                for (int q = 0; q < no; q++)
                    if (oj[q].fail && !o2[q].fail) oj[q] = o2[q];
            }
        }
        for (int j = 0; j < ni && !st; j++)
            for (int q = 0; q < no && !st; q++) {
                const fr_out *oq = &o[(size_t)j * (size_t)no + (size_t)q];
                size_t at = ((size_t)p * (size_t)no + (size_t)q) * (size_t)ni + (size_t)j;
                if (oq->fail) {
                    char pair[96] = "";
                    if (label)
                        snprintf(pair, sizeof pair, " (input %s, output %s)", pl_system_input_name(s, inputs[j]),
                                 pl_system_output_name(s, outputs[q]));
                    st = pl_fail(err, PL_E_NUMERIC, "frequency response at f = %.9g Hz%s: relative residual %.2g after refinement",
                                 z ? omega / (2.0 * PL_PI) : f_hz[p], pair, oq->eta);
                    break;
                }
                any |= oq->sing;
                re[at] = oq->sing ? NAN : creal(oq->y);
                im[at] = oq->sing ? NAN : cimag(oq->y);
            }
        if (st) break;
        if (singular) singular[p] = any;
        if (any && *first_sing < 0) *first_sing = p;
    }
    if (counts) *counts = w.cnt;
    pl_free(o);
    ws_free(&w);
    return st;
}

static pl_status freqresp_pair(const pl_system *s, int input, int output, const double *f_hz, int n,
                               double *re, double *im, int *singular, pl_freq_counts *counts, int kernel,
                               pl_error *err)
{
    if (!s) return pl_fail(err, PL_E_INVALID, "frequency response: no system");
    if (input < 0 || input >= s->nu)
        return pl_fail(err, PL_E_INVALID, "input = %d: out of range (allowed: 0 to %d)", input, s->nu - 1);
    if (output < 0 || output >= s->ny)
        return pl_fail(err, PL_E_INVALID, "output = %d: out of range (allowed: 0 to %d)", output, s->ny - 1);
    if (n < 0) return pl_fail(err, PL_E_INVALID, "frequency count = %d: negative", n);
    for (int i = 0; i < n; i++)
        if (!(f_hz[i] >= 0.0) || !isfinite(f_hz[i]))
            return pl_fail(err, PL_E_INVALID, "frequency %d = %.17g Hz: not a finite value >= 0", i, f_hz[i]);
    int first_sing;
    pl_status st = pass(s, &input, 1, &output, 1, f_hz, n, 0, re, im, singular, 0, &first_sing, counts, kernel, err);
    if (!st && !singular && first_sing >= 0) /* no flag array to report it in: never a silent NaN */
        st = pl_fail(err, PL_E_NUMERIC,
                     "frequency response at f = %.9g Hz: exact undamped resonance (singular system)",
                     f_hz[first_sing]);
    return st;
}

pl_status pl_freqresp(const pl_system *s, int input, int output, const double *f_hz, int n,
                      double *re, double *im, int *singular, pl_error *err)
{
    return freqresp_pair(s, input, output, f_hz, n, re, im, singular, NULL, 0, err);
}

pl_status pl_freqresp_counted(const pl_system *s, int input, int output, const double *f_hz, int n,
                              double *re, double *im, int *singular, pl_freq_counts *counts, pl_error *err)
{
    pl_freq_counts zero = {0, 0, 0};
    if (counts) *counts = zero;
    return freqresp_pair(s, input, output, f_hz, n, re, im, singular, counts, 0, err);
}

pl_status pl_freqresp_kernel(const pl_system *s, int input, int output, const double *f_hz, int n, int kernel,
                             double *re, double *im, int *singular, pl_freq_counts *counts, pl_error *err)
{
    if (kernel < 0 || kernel > 2)
        return pl_fail(err, PL_E_INVALID, "residual kernel = %d: out of range (allowed: 0 to 2)", kernel);
    if (kernel == 2 && !pl_fk_fma_available())
        return pl_fail(err, PL_E_INVALID, "residual kernel = 2: this processor or build has no fma kernel");
    pl_freq_counts zero = {0, 0, 0};
    if (counts) *counts = zero;
    return freqresp_pair(s, input, output, f_hz, n, re, im, singular, counts, kernel, err);
}

pl_status pl_freqresp_mimo(const pl_system *s, const int *inputs, int ni, const int *outputs, int no,
                           const double *f_hz, int n, double *re, double *im, int *singular,
                           pl_error *err)
{
    if (!s) return pl_fail(err, PL_E_INVALID, "frequency response: no system");
    if (!inputs || ni < 1)
        return pl_fail(err, PL_E_INVALID, "frequency response: input count = %d: no inputs (allowed: 1 or more)",
                       inputs ? ni : 0);
    if (!outputs || no < 1)
        return pl_fail(err, PL_E_INVALID, "frequency response: output count = %d: no outputs (allowed: 1 or more)",
                       outputs ? no : 0);
    for (int j = 0; j < ni; j++)
        if (inputs[j] < 0 || inputs[j] >= s->nu)
            return pl_fail(err, PL_E_INVALID, "input %d = %d: out of range (allowed: 0 to %d)", j, inputs[j],
                           s->nu - 1);
    for (int k = 0; k < no; k++)
        if (outputs[k] < 0 || outputs[k] >= s->ny)
            return pl_fail(err, PL_E_INVALID, "output %d = %d: out of range (allowed: 0 to %d)", k, outputs[k],
                           s->ny - 1);
    if (n < 1) return pl_fail(err, PL_E_INVALID, "frequency count = %d: out of range (allowed: 1 or more)", n);
    if (!f_hz || !re || !im)
        return pl_fail(err, PL_E_INVALID, "frequency response: %s is NULL", !f_hz ? "f_hz" : !re ? "re" : "im");
    for (int i = 0; i < n; i++)
        if (!(f_hz[i] >= 0.0) || !isfinite(f_hz[i]))
            return pl_fail(err, PL_E_INVALID, "frequency %d = %.17g Hz: not a finite value >= 0", i, f_hz[i]);
    if ((size_t)ni * (size_t)no > SIZE_MAX / sizeof(double) / (size_t)n)
        return pl_fail(err, PL_E_NOMEM, "frequency response: %d x %d pairs at %d points: too large", ni, no, n);
    int first_sing;
    pl_status st = pass(s, inputs, ni, outputs, no, f_hz, n, 0, re, im, singular, ni * no > 1, &first_sing, NULL, 0, err);
    if (!st && !singular && first_sing >= 0)
        st = pl_fail(err, PL_E_NUMERIC,
                     "frequency response at f = %.9g Hz: exact undamped resonance (singular system)",
                     f_hz[first_sing]);
    return st;
}

pl_status pl_freq_real_axis(const pl_system *s, int input, int output, double sigma, double *g, pl_error *err)
{
    if (s->beta_K != 0.0 || s->alpha_M != 0.0 || s->nr != 0)
        return pl_fail(err, PL_E_INVALID, "response on the real axis: undamped systems only");
    if (!(sigma > 0.0) || !isfinite(sigma))
        return pl_fail(err, PL_E_INVALID, "response on the real axis: s = %.17g: not a finite value > 0", sigma);
    double f = sigma / (2.0 * PL_PI), im = 0.0;
    int sing = 0, first_sing;
    pl_status st = pass(s, &input, 1, &output, 1, &f, 1, 1, g, &im, &sing, 0, &first_sing, NULL, 0, err);
    if (!st && sing) st = pl_fail(err, PL_E_NUMERIC, "response on the real axis: singular at s = %.17g", sigma);
    return st;
}
