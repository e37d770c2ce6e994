/* All the modes of the linearized system at rest for the exact simulation: one dense solve in
 * the paper's relative coordinates, then a perturbation correction of the low modes with the
 * stiffness applied on the band in extended precision.
 *
 * In q = (theta, elastic) the stiffness has an exactly zero row and column theta, so the rigid
 * rotation is the mode e_theta / sqrt(J) with w = 0 exactly, and the elastic modes phi =
 * [-m^T v / J; v] solve the definite problem of order n - 1
 *     K_bb v = w^2 (M_bb - m m^T / J) v,    M = [J m^T; m M_bb],
 * (the rigid rotation deflated by the Schur complement of the mass, no cancellation). LAPACK's
 * dsygvd errs by about eps |K| in w^2, which is large relative to the low modes of a fine FEM
 * (eps N^4): their computed vectors mix with their neighbours by eps |K| / gap. That mixing is
 * removed by first-order perturbation theory on the modes L with w^2 <= PL_MD_LOW max w^2:
 *     A = V_L^T K V_L (K z summed in long double on the band, z condensed),
 *     v_a += sum_b A_ba / (lambda_a - lambda_b) v_b,  lambda_a = A_aa + sum_b A_ab^2 / (lambda_a - lambda_b),
 * repeated until the mixing is below PL_MD_DONE (two passes at 100 elements). The modes above
 * L mix by at most eps |K| / (PL_MD_LOW |K|) with the others and are kept as dsygvd gives them.
 */
#include "modes_dense.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

#define PL_MD_LOW 1e-3    /* modes corrected: w^2 at most this fraction of the largest */
#define PL_MD_DONE 1e-10  /* largest mixing coefficient left uncorrected */
#define PL_MD_CLOSE 1e-3  /* mixing beyond this: close eigenvalues, perturbation theory fails */
#define PL_MD_PASSES 4

/* y = K z on the band (lower storage), summed in long double; also returns z^T K z. */
static double band_apply_ld(const pl_band *b, const double *z, double *y, long double *acc)
{
    int n = b->n, k = b->k;
    for (int i = 0; i < n; i++) acc[i] = 0.0L;
    for (int j = 0; j < n; j++) {
        const double *col = b->a + (size_t)(k + 1) * (size_t)j;
        long double zj = z[j], sj = (long double)col[0] * zj;
        int imax = j + k < n - 1 ? j + k : n - 1;
        for (int i = j + 1; i <= imax; i++) {
            long double a = col[i - j];
            acc[i] += a * zj;
            sj += a * z[i];
        }
        acc[j] += sj;
    }
    long double q = 0.0L;
    for (int i = 0; i < n; i++) {
        q += acc[i] * z[i];
        y[i] = (double)acc[i];
    }
    return (double)q;
}

/* The B-norm of v: v^T M_bb v - (m^T v)^2 / J (M the dense q mass, n x n). */
static double bnorm2(int n, const double *M, const double *v)
{
    int ne = n - 1;
    double mv = 0.0, q = 0.0;
    for (int j = 0; j < ne; j++) {
        const double *col = M + (size_t)n * (size_t)(j + 1) + 1;
        double s = 0.0;
        for (int i = 0; i < ne; i++) s += col[i] * v[i];
        q += s * v[j];
        mv += M[j + 1] * v[j];
    }
    return q - mv * mv / M[0];
}

pl_status pl_modes_dense_all(const pl_system *s, const double *M, double *K, double *Phi,
                             double *lam, pl_error *err)
{
    int n = s->nq, ne = n - 1, nz = s->nz;
    if (n < 2 || s->qz[0] != s->hub || !(M[0] > 0.0))
        return pl_fail(err, PL_E_NUMERIC, "modes: no free rigid rotation in q[0]");
    for (int i = 0; i < n; i++)
        if (s->dof_elec[s->qz[i]])
            return pl_fail(err, PL_E_NUMERIC, "modes: dynamic electrical coordinates (the dense solve is inexact)");
    size_t nee = (size_t)ne * (size_t)ne;
    /* V: the elastic block of K, moved forward in place (each entry moves to a lower index) */
    double *V = K, J = M[0];
    for (int j = 0; j < ne; j++)
        for (int i = 0; i < ne; i++) V[i + (size_t)ne * j] = K[(size_t)(i + 1) + (size_t)n * (size_t)(j + 1)];
    /* one block: B and the dsygvd workspace, then (B is dead) the correction's arrays */
    double wq = 0.0;
    lapack_int iwq = 0, info = LAPACKE_dsygvd_work(LAPACK_COL_MAJOR, 1, 'V', 'U', ne, V, ne, NULL, ne, NULL, &wq, -1, &iwq, -1);
    if (info != 0) return pl_fail(err, PL_E_NUMERIC, "modes: LAPACKE_dsygvd workspace query failed (info %d)", (int)info);
    size_t lwork = (size_t)wq, liwork = (size_t)iwq, nblk = nee + 2 * (size_t)ne + lwork;
    double *blk = pl_dalloc(nblk, err);
    lapack_int *iwork = pl_calloc(liwork, sizeof *iwork);
    double *mem = NULL, *w = blk, *Bm = blk ? blk + ne : NULL;
    long double *acc = NULL;
    int *idx = NULL;
    pl_status st = PL_OK;
    if (!blk || !iwork) {
        st = blk ? pl_fail(err, PL_E_NOMEM, "modes: out of memory") : PL_E_NOMEM;
        goto out;
    }
    double *work = Bm + nee;
    for (int j = 0; j < ne; j++)
        for (int i = 0; i < ne; i++)
            Bm[i + (size_t)ne * j] = M[(size_t)(i + 1) + (size_t)n * (size_t)(j + 1)] - M[i + 1] * M[j + 1] / J;
    info = LAPACKE_dsygvd_work(LAPACK_COL_MAJOR, 1, 'V', 'U', ne, V, ne, Bm, ne, w, work, (lapack_int)lwork, iwork,
                               (lapack_int)liwork);
    if (info != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "modes: LAPACKE_dsygvd failed (info %d)", (int)info);
        goto out;
    }
    /* the low modes L */
    double wmax = 0.0;
    for (int i = 0; i < ne; i++) wmax = fmax(wmax, fabs(w[i]));
    int nl = 0;
    for (int i = 0; i < ne; i++) nl += fabs(w[i]) <= PL_MD_LOW * wmax;
    size_t nzl = (size_t)nz * (size_t)nl;
    size_t need = 2 * nzl + 3 * (size_t)ne * (size_t)nl + 3 * (size_t)nl * (size_t)nl + 2 * (size_t)nl;
    mem = need <= nblk - (size_t)ne ? Bm : pl_dalloc(need, err);
    acc = pl_calloc((size_t)nz, sizeof *acc);
    idx = pl_calloc((size_t)nl + 1, sizeof *idx);
    if (!mem || !acc || !idx) {
        st = mem ? pl_fail(err, PL_E_NOMEM, "modes: out of memory") : PL_E_NOMEM;
        goto out;
    }
    double *Z = mem, *W = Z + nzl, *VL = W + nzl, *VN = VL + (size_t)ne * (size_t)nl, *A = VN + (size_t)ne * (size_t)nl;
    double *C = A + (size_t)nl * (size_t)nl, *Ad = C + (size_t)nl * (size_t)nl, *lamL = Ad + (size_t)nl * (size_t)nl;
    for (int i = 0, c = 0; i < ne; i++)
        if (fabs(w[i]) <= PL_MD_LOW * wmax) idx[c++] = i;
    for (int a = 0; a < nl; a++) memcpy(VL + (size_t)ne * a, V + (size_t)ne * idx[a], sizeof(double) * (size_t)ne);
    int done = nl == 0;
    for (int pass = 0; pass < PL_MD_PASSES && !done; pass++) {
        /* Z: the low modes in z (theta = 0: r = z), condensed; W = K Z */
        for (int a = 0; a < nl; a++) {
            double *z = Z + (size_t)nz * a;
            memset(z, 0, sizeof(double) * (size_t)nz);
            for (int i = 1; i < n; i++) z[s->qz[i]] = VL[(size_t)ne * a + (size_t)(i - 1)];
            pl_sys_condense(s, z, NULL, W + (size_t)nz * a);
            Ad[a] = band_apply_ld(&s->K, z, W + (size_t)nz * a, acc);
        }
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, nl, nl, nz, 1.0, Z, nz, W, nz, 0.0, A, nl);
        double cmax = 0.0;
        for (int a = 0; a < nl; a++) {
            double la = Ad[a], l2 = la;
            for (int b = 0; b < nl; b++) {
                double c = 0.0;
                if (b != a) {
                    double ab = 0.5 * (A[a + (size_t)nl * b] + A[b + (size_t)nl * a]), d = la - Ad[b];
                    c = ab / d;
                    if (!isfinite(c)) c = INFINITY;
                    l2 += ab * c;
                }
                C[b + (size_t)nl * a] = c; /* coefficient of v_b in v_a */
                cmax = fmax(cmax, fabs(c));
            }
            lamL[a] = l2;
        }
        if (!(cmax <= PL_MD_CLOSE)) {
            st = pl_fail(err, PL_E_NUMERIC, "modes: close eigenvalues (mixing %g)", cmax);
            goto out;
        }
        if (cmax <= PL_MD_DONE) {
            done = 1;
            break;
        }
        for (int a = 0; a < nl; a++) C[a + (size_t)nl * a] = 1.0;
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, ne, nl, nl, 1.0, VL, ne, C, nl, 0.0, VN, ne);
        for (int a = 0; a < nl; a++) { /* renormalized: the update keeps orthogonality to O(c^2) */
            double *v = VN + (size_t)ne * a, nr = sqrt(bnorm2(n, M, v));
            for (int i = 0; i < ne; i++) v[i] /= nr;
        }
        memcpy(VL, VN, sizeof(double) * (size_t)ne * (size_t)nl);
    }
    if (!done) {
        st = pl_fail(err, PL_E_NUMERIC, "modes: the low modes did not settle in %d passes", PL_MD_PASSES);
        goto out;
    }
    for (int a = 0; a < nl; a++) {
        memcpy(V + (size_t)ne * idx[a], VL + (size_t)ne * a, sizeof(double) * (size_t)ne);
        w[idx[a]] = lamL[a];
    }
    /* Phi: the rigid rotation, then [-m^T v / J; v] */
    memset(Phi, 0, sizeof(double) * (size_t)n);
    Phi[0] = 1.0 / sqrt(J);
    lam[0] = 0.0;
    for (int a = 0; a < ne; a++) {
        const double *v = V + (size_t)ne * a;
        double *ph = Phi + (size_t)n * (size_t)(a + 1), mv = 0.0;
        for (int i = 0; i < ne; i++) mv += M[i + 1] * v[i];
        ph[0] = -mv / J;
        memcpy(ph + 1, v, sizeof(double) * (size_t)ne);
        lam[a + 1] = w[a];
    }
out:
    pl_free(idx);
    pl_free(acc);
    if (mem != Bm) pl_free(mem);
    pl_free(iwork);
    pl_free(blk);
    return st;
}
