/* The linearized system at rest in the paper's coordinates q: the rigid rotation, the output
 * matrix, and the first-order state space x = [q; q'],
 *     A = [0 I; -Mq^-1 Kq, -Mq^-1 Dq],  B = [0; Mq^-1 Bq],  C = [Cq 0],  D = 0.
 *
 * In q the matrices are the z bands (T leaves the elastic block unchanged) plus a dense hub row
 * and column: M z_rigid for the mass, zero for the stiffness and the damping (a rigid rotation
 * stores no energy and only alpha M0 damps it; K z_rigid is rounding and is set to exactly zero). The
 * reduced FEM's K_red and a modal D are not banded: they come dense from pl_system_dense.
 */
#include "system.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

#define PL_RIGID_TOL 1e-9 /* |K z_rigid| relative to the sum of its terms' magnitudes */

static int is_alg(const pl_system *s, int i) { return s->alg && s->alg[i]; }

void pl_sys_rigid(const pl_system *s, double *zr, double *m, double *J, int *free_rot)
{
    int nz = s->nz, k = s->k;
    for (int i = 0; i < nz; i++) zr[i] = (i == s->hub ? 1.0 : 0.0) - (s->t ? s->t[i] : 0.0);
    for (int i = 0; i < nz; i++)
        if (is_alg(s, i)) zr[i] = 0.0;
    double kmax = 0.0, kabs = 0.0, Jsum = 0.0;
    for (int i = 0; i < nz; i++) {
        double mi = 0.0, ki = 0.0, ka = 0.0;
        for (int j = i - k < 0 ? 0 : i - k; j <= i + k && j < nz; j++) {
            double kij = PL_BAND_AT(&s->K, i, j);
            ki += kij * zr[j];
            ka += fabs(kij * zr[j]);
            if (!is_alg(s, i) && !is_alg(s, j)) mi += PL_BAND_AT(&s->M0, i, j) * zr[j];
        }
        m[i] = mi;
        Jsum += zr[i] * mi;
        kmax = fmax(kmax, fabs(ki));
        kabs = fmax(kabs, ka);
    }
    *J = Jsum;
    *free_rot = kmax <= PL_RIGID_TOL * kabs;
}

void pl_sys_output_matrix(const pl_system *s, const double *zr, double *Cq, double *work)
{
    int nz = s->nz, ny = s->ny;
    for (int kk = 0; kk < ny; kk++) {
        const double *c = work;
        pl_spvec_to_dense(&s->C[kk], work, nz);
        double ch = 0.0;
        for (int i = 0; i < nz; i++)
            if (!is_alg(s, i)) ch += c[i] * zr[i];
        for (int i = 0; i < nz; i++)
            if (!is_alg(s, i))
                Cq[(size_t)kk + (size_t)ny * (size_t)pl_sys_q_index(s, i)] = i == s->hub ? ch : c[i];
    }
}

/* out (n x n, zeroed) = fac b on the dynamic rows and columns, hub column hubv (hub-hub hubhub),
 * hub row hubv; entries that are zero stay +0. */
static void dense_block(const pl_system *s, const pl_band *b, double fac, const double *hubv,
                        double hubhub, double *out)
{
    int nz = s->nz, k = s->k, h = s->hub;
    size_t n = (size_t)s->nq;
    for (int j = 0; j < nz; j++) {
        if (is_alg(s, j)) continue;
        size_t cj = (size_t)pl_sys_q_index(s, j);
        if (j == h) {
            for (int i = 0; i < nz; i++) {
                if (is_alg(s, i)) continue;
                double v = i == h ? hubhub : hubv[i];
                if (v != 0.0) out[(size_t)pl_sys_q_index(s, i) + n * cj] = v;
            }
            continue;
        }
        if (hubv[j] != 0.0) out[(size_t)pl_sys_q_index(s, h) + n * cj] = hubv[j];
        for (int i = j - k < 1 ? 1 : j - k; i <= j + k && i < nz; i++) {
            if (i == h || is_alg(s, i)) continue;
            double v = fac * PL_BAND_AT(b, i, j);
            if (v != 0.0) out[(size_t)pl_sys_q_index(s, i) + n * cj] = v;
        }
    }
}

/* The rigid rotation's row and column of a dense n x n matrix: exact zeros. */
static void zero_rigid(double *X, int n)
{
    for (int i = 0; i < n; i++) X[i] = X[(size_t)i * (size_t)n] = 0.0;
}

pl_status pl_system_state_space(const pl_system *s, int max_states, double *A, double *B,
                                double *C, double *D, pl_error *err)
{
    int n = s->nq, nz = s->nz, nu = s->nu, ny = s->ny;
    if (2 * n > max_states)
        return pl_fail(err, PL_E_INVALID,
                       "dense state space of %d states refused (limit %d): use the sparse second-order form",
                       2 * n, max_states);
    if (D) memset(D, 0, sizeof(double) * (size_t)ny * (size_t)nu);
    if (C) {
        memset(C, 0, sizeof(double) * (size_t)ny * 2 * (size_t)n);
        double *zr = pl_dalloc(3 * (size_t)nz, err);
        if (!zr) return PL_E_NOMEM;
        double J;
        int free_rot;
        pl_sys_rigid(s, zr, zr + nz, &J, &free_rot);
        pl_sys_output_matrix(s, zr, C, zr + 2 * nz); /* C = [Cq 0]: Cq is the first ny x n block */
        pl_free(zr);
    }
    if (!A && !B) return PL_OK;
    size_t nn = (size_t)n * (size_t)n, n2 = 2 * (size_t)n;
    double *zr = pl_dalloc(3 * (size_t)nz, err);
    double *Md = pl_dalloc(nn, err), *X = pl_dalloc(2 * nn + (size_t)n * (size_t)nu, err);
    pl_status st = PL_OK;
    if (!zr || !Md || !X) {
        st = PL_E_NOMEM;
        goto out;
    }
    double *m = zr + nz, *zero = m + nz, J = 0.0;
    int free_rot = 0;
    pl_sys_rigid(s, zr, m, &J, &free_rot);
    if (!free_rot) {
        st = pl_fail(err, PL_E_NUMERIC, "state space: the rigid rotation is not free of stiffness (K z_rigid != 0)");
        goto out;
    }
    /* X = [Kq Dq Bq], then Mq^-1 X */
    int reduced = s->n_alg > 0;
    dense_block(s, &s->M0, 1.0, m, J, Md);
    if (reduced) {
        if ((st = pl_system_dense(s, n, NULL, X + nn, X, NULL, NULL, err))) goto out;
        zero_rigid(X, n);
        zero_rigid(X + nn, n);
    } else {
        dense_block(s, &s->K, 1.0, zero, 0.0, X);
        if (s->nr == 0 && s->alpha_M == 0.0) dense_block(s, &s->K, s->beta_K, zero, 0.0, X + nn);
        else {
            if ((st = pl_system_dense(s, n, NULL, X + nn, NULL, NULL, NULL, err))) goto out;
            zero_rigid(X + nn, n);
        }
    }
    if (s->alpha_M != 0.0) /* the rigid row and column of D = alpha_M M0 + ...: alpha_M M z_rigid */
        for (int i = 0; i < n; i++) X[nn + (size_t)i] = X[nn + (size_t)i * (size_t)n] = s->alpha_M * Md[i];
    if ((st = pl_system_dense(s, n, NULL, NULL, NULL, X + 2 * nn, NULL, err))) goto out;
    lapack_int info = LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', n, 2 * n + nu, Md, n, X, n);
    if (info != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "state space: the mass matrix is not positive definite (dposv %d)", (int)info);
        goto out;
    }
    if (A) {
        memset(A, 0, sizeof(double) * n2 * n2);
        for (size_t i = 0; i < (size_t)n; i++) {
            A[i + n2 * ((size_t)n + i)] = 1.0;
            for (size_t j = 0; j < (size_t)n; j++) {
                A[(size_t)n + i + n2 * j] = -X[i + (size_t)n * j];
                A[(size_t)n + i + n2 * ((size_t)n + j)] = -X[nn + i + (size_t)n * j];
            }
        }
    }
    if (B) {
        memset(B, 0, sizeof(double) * n2 * (size_t)nu);
        for (size_t j = 0; j < (size_t)nu; j++)
            for (size_t i = 0; i < (size_t)n; i++) B[(size_t)n + i + n2 * j] = X[2 * nn + i + (size_t)n * j];
    }
out:
    pl_free(zr);
    pl_free(Md);
    pl_free(X);
    return st;
}
