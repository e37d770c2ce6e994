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
 * One band LU of S_bb (diagonally scaled; real when beta_K = 0) per frequency plus the scalar Schur complement
 * sigma = s_hh - s_row S_bb^-1 s_col: O(N k^2). Modal damping (rank nr) is added by Woodbury.
 * The residual of F_r x = b is checked with band products; one step of iterative refinement is
 * taken when the scaled backward error exceeds 1e-8. An undamped resonance shows as sigma
 * cancelling to rounding level (or a zero pivot): that point is reported singular (NaN).
 * If S_bb itself has a zero pivot (an exact clamped-beam frequency), the whole z band is
 * factored instead (pl_sys_zfactor). At high frequencies (see use_z) the z band is solved directly.
 */
#include "poles.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define FR_REFINE_TOL 1e-8   /* scaled backward error that triggers refinement / failure */
#define FR_SINGULAR_TOL 1e-13 /* |sigma| / (terms) below this: exact undamped resonance */
#define FR_RIGID_TOL 1e-9     /* |K z_rigid| / (|K| |z_rigid|) below this: rigid rotation is free */

typedef double complex cplx;
typedef long double complex lcplx;

typedef struct fr_ws {
    const pl_system *s;
    int nz, ne, ke, nr;  /* coordinates, elastic block order (nz - 1), its half bandwidth */
    double *zr;          /* nz: the rigid rotation in z (e_hub - t) */
    double *m, *kap;     /* nz: M~ z_rigid (M0 with condensed rows/cols removed), K z_rigid */
    double J, kap_hh;    /* z_rigid^T M~ z_rigid (J_total), z_rigid^T K z_rigid */
    long double *mL, JL; /* the same in extended precision, for the residual */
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
    lcplx m2L;           /* the same from the extended product */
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
    const pl_system *s = w->s;
    double kij = PL_BAND_AT(&s->K, i, j);
    if (is_alg(s, i)) return is_alg(s, j) ? kij : w->g * kij;
    if (is_alg(s, j)) return kij;
    return w->m2 * PL_BAND_AT(&s->M0, i, j) + w->g * kij;
}

static void ws_free(fr_ws *w)
{
    pl_zbandlu_free(&w->lu);
    pl_zbandlu_free(&w->zlu);
    pl_bandlu_free(&w->rlu);
    pl_bandlu_free(&w->rzlu);
    void *a[] = {w->zr, w->m, w->kap, w->Ur, w->bz, w->cz, w->br, w->cr, w->sc, w->ys, w->Y, w->W,
                 w->wpiv, w->x, w->r, w->t1, w->t2, w->scz, w->mL};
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

static void e_solve(const fr_ws *w, cplx *v)
{
    if (w->real) pl_bandlu_solve_complex(&w->rlu, v, 1);
    else pl_zbandlu_solve(&w->lu, v, 1);
}

/* The z band scaled by scz, as pl_sys_zfactor builds it, factored; the S_bb factor is freed. */
static pl_status z_factor(fr_ws *w, pl_error *err)
{
    const pl_system *s = w->s;
    if (!w->real) {
        pl_zbandlu_free(&w->lu);
        return pl_sys_zfactor(s, &w->zlu, creal(w->m2), I * w->omega, 1.0, w->scz, err);
    }
    pl_bandlu_free(&w->rlu);
    return pl_sys_factor(s, &w->rzlu, creal(w->m2), 0.0, 1.0, 0.0, w->scz, err);
}

static void z_solve(const fr_ws *w, cplx *v)
{
    if (w->real) pl_bandlu_solve_complex(&w->rzlu, v, 1);
    else pl_zbandlu_solve(&w->zlu, v, 1);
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
    w->mL = pl_calloc(n, sizeof(long double));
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
    int ok = w->zr && w->m && w->mL && w->kap && w->bz && w->cz && w->br && w->cr && w->sc && w->scz &&
             (!nr || (w->Ur && w->Y && w->W && w->wpiv)) &&
             w->ys && w->x && w->r && w->t1 && (!nr || w->t2);
    w->real = s->beta_K == 0.0 && s->alpha_M == 0.0;
    if (ok && w->ne > 0 && e_alloc(w, err) != PL_OK) ok = 0;
    if (!ok) {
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
        long double mi = 0.0L;
        int j0 = i - s->k < 0 ? 0 : i - s->k, j1 = i + s->k >= nz ? nz - 1 : i + s->k;
        for (int j = j0; j <= j1; j++) {
            double kij = PL_BAND_AT(&s->K, i, j);
            ki += kij * w->zr[j];
            ka += fabs(kij * w->zr[j]);
            if (!is_alg(s, i) && !is_alg(s, j)) mi += (long double)PL_BAND_AT(&s->M0, i, j) * w->zr[j];
        }
        w->mL[i] = mi;
        w->m[i] = (double)mi;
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
    w->JL = 0.0L;
    for (int i = 0; i < nz; i++) w->JL += w->zr[i] * w->mL[i];
    w->J = (double)w->JL;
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

/* r = v - F x (r-space) in extended precision, with K x and M x formed separately from the
 * stored (exact) matrix entries, so that refinement improves the forward error and not only the
 * backward error; returns the scaled backward error max|sc r| / max(sc (|F||x| + |v|)). */
static double residual(fr_ws *w, const double *v, const cplx *x, cplx *r)
{
    const pl_system *s = w->s;
    int nz = w->nz, h = s->hub, k = s->k;
    lcplx m2 = w->m2L; /* s^2 + s alpha_M */
    long double om2 = cabsl(m2);
    lcplx g = 1.0L + I * (long double)w->omega * (long double)s->beta_K;
    double num = 0.0, den = 0.0;
    lcplx xh = x[h];
    for (int i = 0; i < nz; i++) {
        lcplx kx = 0.0L, mx = 0.0L;
        double mag = 0.0;
        if (i == h) { /* hub row: z_rigid^T F (M~ z_rigid, K z_rigid) */
            mx = w->JL * xh;
            kx = (long double)w->kap_hh * xh;
            lcplx kc = 0.0L; /* condensed columns: K unscaled */
            for (int j = 0; j < nz; j++) {
                if (j == h) continue;
                if (!is_alg(s, j)) mx += w->mL[j] * (lcplx)x[j];
                if (is_alg(s, j)) kc += (long double)w->kap[j] * (lcplx)x[j];
                else kx += (long double)w->kap[j] * (lcplx)x[j];
                mag += (om2 * fabsl(w->mL[j]) + (is_alg(s, j) ? 1.0L : cabsl(g)) * fabs(w->kap[j])) * cabs(x[j]);
            }
            mag += (om2 * fabsl(w->JL) + cabsl(g) * fabs(w->kap_hh)) * cabs(x[h]);
            r[i] = (cplx)((lcplx)v[i] - (g * kx + kc + m2 * mx));
        } else {
            int alg_i = is_alg(s, i);
            if (!alg_i) mx = w->mL[i] * xh;
            kx = (long double)w->kap[i] * xh;
            mag = (alg_i ? cabsl(g) * fabs(w->kap[i]) : om2 * fabsl(w->mL[i]) + cabsl(g) * fabs(w->kap[i])) * cabs(x[h]);
            int j0 = i - k < 0 ? 0 : i - k, j1 = i + k >= nz ? nz - 1 : i + k;
            /* real long double accumulators (K, M real): re/im parts apart, cheap */
            long double kr = 0.0L, ki = 0.0L, ar = 0.0L, ai = 0.0L, mr = 0.0L, mi = 0.0L;
            double kabs = 0.0, mabs = 0.0;
            for (int j = j0; j <= j1; j++) {
                if (j == h) continue;
                double xr = creal(x[j]), xi = cimag(x[j]), xa = fabs(xr) + fabs(xi);
                double kij = PL_BAND_AT(&s->K, i, j);
                if (is_alg(s, j)) { /* condensed column: K unscaled in every row */
                    ar += (long double)kij * xr;
                    ai += (long double)kij * xi;
                } else {
                    kr += (long double)kij * xr;
                    ki += (long double)kij * xi;
                }
                kabs += fabs(kij) * xa;
                if (!alg_i && !is_alg(s, j)) {
                    double mij = PL_BAND_AT(&s->M0, i, j);
                    mr += (long double)mij * xr;
                    mi += (long double)mij * xi;
                    mabs += fabs(mij) * xa;
                }
            }
            kx += kr + I * ki;
            mx += mr + I * mi;
            lcplx kalg = ar + I * ai;
            mag += cabsl(g) * kabs + (alg_i ? 0.0L : om2 * mabs);
            /* g K x on the dynamic columns, K x on the condensed ones, m2 M x (dynamic rows) */
            lcplx acc = g * kx + kalg + m2 * mx;
            r[i] = (cplx)((lcplx)v[i] - acc);
        }
        double si = w->sc[i];
        if (si * (mag + fabs(v[i])) > den) den = si * (mag + fabs(v[i]));
    }
    for (int q = 0; q < w->nr; q++) { /* - j omega U_r c U_r^T x */
        const double *u = &w->Ur[(size_t)q * (size_t)nz];
        lcplx a = 0.0L;
        for (int i = 0; i < nz; i++) a += (long double)u[i] * (lcplx)x[i];
        a *= I * (long double)w->omega * (long double)s->c[q];
        for (int i = 0; i < nz; i++) r[i] = (cplx)((lcplx)r[i] - a * (long double)u[i]);
    }
    for (int i = 0; i < nz; i++)
        if (w->sc[i] * cabs(r[i]) > num) num = w->sc[i] * cabs(r[i]);
    if (!(den > 0.0)) return num > 0.0 ? INFINITY : 0.0;
    return num / den;
}

static double safe_scale(double d) { return d > 0.0 && isfinite(d) ? 1.0 / sqrt(d) : 1.0; }

/* The point s = j omega, or s = omega (raxis, undamped systems only). */
static void set_point(fr_ws *w, double omega, int raxis)
{
    w->omega = omega;
    double al = w->s->alpha_M; /* raxis: undamped only */
    w->m2 = raxis ? omega * omega : -(omega * omega) + I * omega * al;
    long double l2 = (long double)omega * (long double)omega;
    w->m2L = raxis ? l2 : -l2 + I * (long double)omega * (long double)al;
    w->g = 1.0 + I * omega * w->s->beta_K;
}

/* Factors at the point of set_point. *singular = 1 for an exact undamped resonance. force_z:
 * factor the whole z band (path 1) without trying S_bb. */
static pl_status prepare(fr_ws *w, int force_z, int *singular, pl_error *err)
{
    const pl_system *s = w->s;
    int nz = w->nz, h = s->hub, ne = w->ne, ke = w->ke;
    double omega = w->omega, om2 = cabs(w->m2);
    *singular = 0;
    double ag = cabs(w->g);
    for (int i = 0; i < nz; i++) {
        double kd = fabs(PL_BAND_AT(&s->K, i, i)), md = fabs(PL_BAND_AT(&s->M0, i, i));
        double d = is_alg(s, i) ? kd : fmax(ag * kd, om2 * md);
        if (i == h) d = fmax(om2 * fabs(w->J), ag * fabs(w->kap_hh));
        w->sc[i] = safe_scale(d);
    }
    w->s_hh = w->m2 * w->J + w->g * w->kap_hh;
    w->path = 0;
    pl_status st = force_z ? PL_E_NUMERIC : PL_OK;
    if (ne > 0 && !force_z) { /* elastic band, scaled: lu(e, f) = sc_e F(ez e, ez f) sc_f */
        pl_error e2 = {0};
        if ((st = e_alloc(w, &e2)) != PL_OK) return pl_fail(err, st, "%s", e2.message);
        size_t ld = (size_t)(3 * ke + 1);
        for (int f = 0; f < ne; f++) {
            int j = ez(w, f);
            for (int e = f - ke < 0 ? 0 : f - ke; e <= f + ke && e < ne; e++) {
                int i = ez(w, e);
                size_t at = (size_t)(2 * ke + e - f) + ld * (size_t)f;
                if (w->real) w->rlu.ab[at] = creal(entry(w, i, j)) * w->sc[i] * w->sc[j];
                else w->lu.ab[at] = entry(w, i, j) * w->sc[i] * w->sc[j];
            }
        }
        st = w->real ? pl_bandlu_factor(&w->rlu, &e2) : pl_zbandlu_factor(&w->lu, &e2);
    }
    if (st == PL_OK) {
        cplx *y = w->ys;
        for (int e = 0; e < ne; e++) y[e] = w->sc[ez(w, e)] * hub_col(w, ez(w, e));
        if (ne > 0) e_solve(w, y);
        cplx acc = 0.0;
        double mag = cabs(w->s_hh);
        for (int e = 0; e < ne; e++) {
            y[e] *= w->sc[ez(w, e)];
            cplx t = hub_row(w, ez(w, e)) * y[e];
            acc += t;
            mag += cabs(t);
        }
        w->sigma = w->s_hh - acc;
        if (!(cabs(w->sigma) > FR_SINGULAR_TOL * mag) || !isfinite(cabs(w->sigma))) {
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
            w->scz[i] = safe_scale(is_alg(s, i) ? kd : fmax(ag * kd, om2 * md));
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
 * Refined with the z residual in extended precision. */
static int use_z(const fr_ws *w, double omega)
{
    return w->s->t && w->nr == 0 && DBL_EPSILON * w->kabs <= 1e-14 * omega * omega * w->mmax;
}

/* The scaled z band at the point, factored once for every input; *singular for a zero pivot. */
static pl_status z_prepare(fr_ws *w, int *singular, pl_error *err)
{
    const pl_system *s = w->s;
    int nz = w->nz;
    double om2 = cabs(w->m2);
    cplx g = w->g;
    *singular = 0;
    for (int i = 0; i < nz; i++) {
        double kd = fabs(PL_BAND_AT(&s->K, i, i)), md = fabs(PL_BAND_AT(&s->M0, i, i));
        w->scz[i] = safe_scale(is_alg(s, i) ? kd : fmax(cabs(g) * kd, om2 * md));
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
    return dn <= 4.0 * DBL_EPSILON * xn && cabs(dy) <= 4.0 * DBL_EPSILON * cabs(y);
}

/* z path, one input b (z) and every output: the refinement steps are shared, and each output
 * stops at the step at which a single-output solve would stop (its own correction at rounding
 * level), so that every pair equals the solve of that pair alone, bit for bit. */
static void z_solve_input(fr_ws *w, const double *b, fr_out *o)
{
    const pl_system *s = w->s;
    int nz = w->nz, k = s->k, no = w->no;
    double om2 = cabs(w->m2), omega = w->omega;
    cplx g = w->g;
    cplx *x = w->x, *r = w->r;
    for (int i = 0; i < nz; i++) x[i] = w->scz[i] * b[i];
    z_solve(w, x);
    for (int i = 0; i < nz; i++) x[i] *= w->scz[i];
    lcplx L2 = w->m2L; /* s^2 + s alpha_M */
    long double complex gl = 1.0L + I * (long double)omega * (long double)s->beta_K;
    double eta = 0.0;
    int active = no;
    for (int q = 0; q < no; q++) o[q].done = o[q].fail = 0;
    for (int it = 0; it < 4 && active > 0; it++) {
        double num = 0.0, den = 0.0;
        for (int i = 0; i < nz; i++) { /* r = b - S_z x, K and M products kept apart */
            long double kr = 0.0L, kim = 0.0L, mr = 0.0L, mim = 0.0L, cr = 0.0L, cim = 0.0L;
            double kabs = 0.0, mabs = 0.0, cabs_ = 0.0;
            for (int j = i - k < 0 ? 0 : i - k; j <= i + k && j < nz; j++) {
                double xr = creal(x[j]), xi = cimag(x[j]), xa = fabs(xr) + fabs(xi);
                double kij = PL_BAND_AT(&s->K, i, j);
                if (is_alg(s, j)) { /* condensed column: K unscaled in every row */
                    cr += (long double)kij * xr;
                    cim += (long double)kij * xi;
                    cabs_ += fabs(kij) * xa;
                    continue;
                }
                kr += (long double)kij * xr;
                kim += (long double)kij * xi;
                kabs += fabs(kij) * xa;
                if (!is_alg(s, i) && !is_alg(s, j)) {
                    double mij = PL_BAND_AT(&s->M0, i, j);
                    mr += (long double)mij * xr;
                    mim += (long double)mij * xi;
                    mabs += fabs(mij) * xa;
                }
            }
            long double complex kx = kr + I * kim, mx = mr + I * mim, kc = cr + I * cim;
            double mag = fabs(b[i]) + cabs(g) * kabs + cabs_ + (is_alg(s, i) ? 0.0 : om2 * mabs);
            long double complex acc = gl * kx + kc + (is_alg(s, i) ? 0.0L : L2 * mx);
            r[i] = (cplx)((long double)b[i] - acc);
            num = fmax(num, w->scz[i] * cabs(r[i]));
            den = fmax(den, w->scz[i] * mag);
        }
        eta = den > 0.0 ? num / den : 0.0;
        if (it == 3 || num == 0.0) break;
        for (int i = 0; i < nz; i++) r[i] *= w->scz[i];
        z_solve(w, r);
        double dn = 0.0, xn = 0.0;
        for (int i = 0; i < nz; i++) {
            r[i] *= w->scz[i];
            x[i] += r[i];
            dn = fmax(dn, cabs(r[i]) / w->scz[i]);
            xn = fmax(xn, cabs(x[i]) / w->scz[i]);
        }
        for (int q = 0; q < no; q++) {
            if (o[q].done) continue;
            const double *c = &w->cz[(size_t)nz * (size_t)q];
            cplx dy = 0.0, yy = 0.0;
            for (int i = 0; i < nz; i++)
                if (!is_alg(s, i)) {
                    dy += c[i] * r[i];
                    yy += c[i] * x[i];
                }
            if (!refine_done(dn, xn, dy, yy)) continue;
            o[q].done = 1; /* stopped here: finished below with this x and eta */
            o[q].eta = eta;
            o[q].sing = !all_finite(x, nz);
            cplx acc = 0.0;
            for (int i = 0; i < nz; i++)
                if (!is_alg(s, i)) acc += c[i] * x[i];
            o[q].y = acc;
            active--;
        }
    }
    int fin = all_finite(x, nz);
    for (int q = 0; q < no; q++) {
        if (o[q].done) continue;
        const double *c = &w->cz[(size_t)nz * (size_t)q];
        o[q].eta = eta;
        o[q].sing = !fin;
        cplx acc = 0.0;
        for (int i = 0; i < nz; i++)
            if (!is_alg(s, i)) acc += c[i] * x[i];
        o[q].y = acc;
    }
    for (int q = 0; q < no; q++) /* z path: a non-finite solution is singular before the residual */
        o[q].fail = !o[q].sing && !(o[q].eta <= FR_REFINE_TOL);
}

/* Bordered r path, one input v (r) and every output, after prepare(): iterative refinement
 * with the extended-precision residual, at most 2 steps, until the correction is at the
 * rounding level of x and of the output (a tiny output, such as the hub's reaction to a
 * self-equilibrated patch load, is controlled on its own); each output stops where a
 * single-output solve would (see z_solve_input). */
static void r_solve_input(fr_ws *w, const double *v, fr_out *o)
{
    int nz = w->nz, no = w->no;
    cplx *x = w->x, *r = w->r;
    for (int q = 0; q < no; q++) o[q].done = o[q].sing = o[q].fail = 0;
    for (int i = 0; i < nz; i++) x[i] = v[i];
    full_solve(w, x);
    if (!all_finite(x, nz)) {
        for (int q = 0; q < no; q++) o[q].sing = 1;
        return;
    }
    double eta = residual(w, v, x, r);
    int active = no;
    for (int it = 0; it < 2 && eta > 0.0 && active > 0; it++) {
        full_solve(w, r);
        double dn = 0.0, xn = 0.0;
        for (int i = 0; i < nz; i++) {
            x[i] += r[i];
            dn = fmax(dn, cabs(r[i]) / w->sc[i]);
            xn = fmax(xn, cabs(x[i]) / w->sc[i]);
        }
        for (int q = 0; q < no; q++) { /* the outputs' criteria, before r is overwritten */
            if (o[q].done) continue;
            const double *c = &w->cr[(size_t)nz * (size_t)q];
            cplx d = 0.0, y = 0.0;
            for (int i = 0; i < nz; i++) {
                d += c[i] * r[i];
                y += c[i] * x[i];
            }
            o[q].done = refine_done(dn, xn, d, y) ? 2 : 0; /* 2: stops after this residual */
        }
        eta = residual(w, v, x, r);
        for (int q = 0; q < no; q++) {
            if (o[q].done != 2) continue;
            o[q].done = 1;
            o[q].eta = eta;
            o[q].sing = !all_finite(x, nz);
            const double *c = &w->cr[(size_t)nz * (size_t)q];
            cplx y = 0.0;
            for (int i = 0; i < nz; i++) y += c[i] * x[i];
            o[q].y = y;
            active--;
        }
    }
    int fin = all_finite(x, nz);
    for (int q = 0; q < no; q++) {
        if (o[q].done) continue;
        o[q].eta = eta;
        o[q].sing = !fin;
        const double *c = &w->cr[(size_t)nz * (size_t)q];
        cplx y = 0.0;
        for (int i = 0; i < nz; i++) y += c[i] * x[i];
        o[q].y = y;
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
                      int label, int *first_sing, pl_error *err)
{
    *first_sing = -1;
    fr_ws w;
    pl_status st = ws_init(&w, s, inputs, ni, outputs, no, err);
    if (st) return st;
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
    pl_free(o);
    ws_free(&w);
    return st;
}

pl_status pl_freqresp(const pl_system *s, int input, int output, const double *f_hz, int n,
                      double *re, double *im, int *singular, pl_error *err)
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
    pl_status st = pass(s, &input, 1, &output, 1, f_hz, n, 0, re, im, singular, 0, &first_sing, err);
    if (!st && !singular && first_sing >= 0) /* no flag array to report it in: never a silent NaN */
        st = pl_fail(err, PL_E_NUMERIC,
                     "frequency response at f = %.9g Hz: exact undamped resonance (singular system)",
                     f_hz[first_sing]);
    return st;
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
    pl_status st = pass(s, inputs, ni, outputs, no, f_hz, n, 0, re, im, singular, ni * no > 1, &first_sing, err);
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
    pl_status st = pass(s, &input, 1, &output, 1, &f, 1, 1, g, &im, &sing, 0, &first_sing, err);
    if (!st && sing) st = pl_fail(err, PL_E_NUMERIC, "response on the real axis: singular at s = %.17g", sigma);
    return st;
}
