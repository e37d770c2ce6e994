/* The modal state space with a static correction for the export (pl_export_modal): the first
 * modes of the linearized model, the rigid rotation included, and the residual static
 * flexibility of the others as a feedthrough, so that the static gain of every channel where
 * it is finite (the elastic outputs: tip, strain, charges) equals the full model's. */
#include "export_reduced.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

pl_status pl_export_modal(const pl_system *s, int order, int ny, const double *A, const double *B,
                          const double *C, const double *D, double *Am, double *Bm, double *Cm,
                          double *Dm, double *Phi, double *omega, pl_error *err)
{
    int n = s->nq, nu = s->nu, m = order + 1;
    size_t N = (size_t)n, n2 = 2 * N, M2 = 2 * (size_t)m;
    if (order < 1 || m > n)
        return pl_fail(err, PL_E_INVALID, "export modal order = %d: out of range (allowed: 1 to %d, the elastic modes)",
                       order, n - 1);
    pl_mode_result mr;
    pl_status st = pl_modes(s, m, 1, &mr, err);
    if (st) return st;
    double *Mq = pl_dalloc(2 * N * N + N * ((size_t)nu + (size_t)m) + N * (size_t)nu, err);
    if (!Mq) {
        pl_mode_result_free(&mr);
        return PL_E_NOMEM;
    }
    double *Kq = Mq + N * N, *Bq = Kq + N * N, *MP = Bq + N * (size_t)nu, *X = MP + N * (size_t)m;
    if ((st = pl_system_dense(s, n, Mq, NULL, Kq, NULL, NULL, err))) goto out;
    memcpy(Phi, mr.shapes, sizeof(double) * N * (size_t)m);
    for (int i = 0; i < m; i++) omega[i] = mr.omega_rad_s[i];
    int rigid = mr.omega_rad_s[0] == 0.0;
    /* Bq = M B2, MP = M Phi */
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < n; i++) {
            double v = 0.0;
            for (int k = 0; k < n; k++) v += Mq[(size_t)i + N * (size_t)k] * B[N + (size_t)k + n2 * (size_t)j];
            Bq[(size_t)i + N * (size_t)j] = v;
        }
    for (int j = 0; j < m; j++)
        for (int i = 0; i < n; i++) {
            double v = 0.0;
            for (int k = 0; k < n; k++) v += Mq[(size_t)i + N * (size_t)k] * Phi[(size_t)k + N * (size_t)j];
            MP[(size_t)i + N * (size_t)j] = v;
        }
    /* Am, Bm */
    memset(Am, 0, sizeof(double) * M2 * M2);
    memset(Bm, 0, sizeof(double) * M2 * (size_t)nu);
    for (int i = 0; i < m; i++) {
        Am[(size_t)i + M2 * ((size_t)m + (size_t)i)] = 1.0;
        Am[(size_t)m + (size_t)i + M2 * (size_t)i] = -omega[i] * fabs(omega[i]);
        for (int j = 0; j < m; j++) { /* -Phi^T M A22 Phi */
            double v = 0.0;
            for (int k = 0; k < n; k++) {
                double a = 0.0;
                for (int l = 0; l < n; l++) a += A[N + (size_t)k + n2 * (N + (size_t)l)] * Phi[(size_t)l + N * (size_t)j];
                v += MP[(size_t)k + N * (size_t)i] * a;
            }
            Am[(size_t)m + (size_t)i + M2 * ((size_t)m + (size_t)j)] = v;
        }
        for (int j = 0; j < nu; j++) {
            double v = 0.0;
            for (int k = 0; k < n; k++) v += Phi[(size_t)k + N * (size_t)i] * Bq[(size_t)k + N * (size_t)j];
            Bm[(size_t)m + (size_t)i + M2 * (size_t)j] = v;
        }
    }
    /* Cm = [C1 Phi, C2 Phi] */
    for (int i = 0; i < ny; i++)
        for (int j = 0; j < m; j++) {
            double v1 = 0.0, v2 = 0.0;
            for (int k = 0; k < n; k++) {
                v1 += C[(size_t)i + (size_t)ny * (size_t)k] * Phi[(size_t)k + N * (size_t)j];
                v2 += C[(size_t)i + (size_t)ny * (N + (size_t)k)] * Phi[(size_t)k + N * (size_t)j];
            }
            Cm[(size_t)i + (size_t)ny * (size_t)j] = v1;
            Cm[(size_t)i + (size_t)ny * ((size_t)m + (size_t)j)] = v2;
        }
    /* x = (K + M phi0 phi0^T M)^-1 (Bq - M phi0 phi0^T Bq): the elastic static deflection (the
     * rigid row and column of K are exact zeros); then x_res = x - sum_i phi_i phi_i^T Bq / omega_i^2 */
    memcpy(X, Bq, sizeof(double) * N * (size_t)nu);
    if (rigid) {
        for (int i = 0; i < n; i++) Kq[i] = Kq[(size_t)i * N] = 0.0;
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) Kq[(size_t)i + N * (size_t)j] += MP[i] * MP[j];
        for (int j = 0; j < nu; j++) {
            double a = 0.0;
            for (int k = 0; k < n; k++) a += Phi[k] * Bq[(size_t)k + N * (size_t)j];
            for (int i = 0; i < n; i++) X[(size_t)i + N * (size_t)j] -= MP[i] * a;
        }
    }
    lapack_int *piv = pl_calloc(N, sizeof(lapack_int));
    lapack_int info = piv ? LAPACKE_dgesv(LAPACK_COL_MAJOR, n, nu, Kq, n, piv, X, n) : -1;
    pl_free(piv);
    if (info != 0) {
        st = info < 0 ? pl_fail(err, PL_E_NOMEM, "export modal: out of memory")
                      : pl_fail(err, PL_E_NUMERIC, "export modal: the stiffness with the rigid mode deflated is "
                                "singular (dgesv %d): no static correction", (int)info);
        goto out;
    }
    for (int i = rigid; i < m; i++)
        for (int j = 0; j < nu; j++) {
            double a = 0.0;
            for (int k = 0; k < n; k++) a += Phi[(size_t)k + N * (size_t)i] * Bq[(size_t)k + N * (size_t)j];
            a /= omega[i] * omega[i];
            for (int k = 0; k < n; k++) X[(size_t)k + N * (size_t)j] -= a * Phi[(size_t)k + N * (size_t)i];
        }
    for (int i = 0; i < ny; i++)
        for (int j = 0; j < nu; j++) {
            double v = D[(size_t)i + (size_t)ny * (size_t)j];
            for (int k = 0; k < n; k++) v += C[(size_t)i + (size_t)ny * (size_t)k] * X[(size_t)k + N * (size_t)j];
            Dm[(size_t)i + (size_t)ny * (size_t)j] = v;
        }
out:
    pl_free(Mq);
    pl_mode_result_free(&mr);
    return st;
}
