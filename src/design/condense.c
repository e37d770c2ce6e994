/* Static condensation of fast coordinates in a second-order state space x = [q; q'] (the
 * electrical coordinates of the full FEM, whose modes lie above 1e9 Hz): their rows of
 * q'' = A21 q + A22 q' + B2 u with q_f'' = 0 give q_f = -E^-1 (A21_fs q_s + B2_f u), E = A21_ff,
 * and q_f' = -E^-1 A21_fs q_s' (the rate of that relation without u'). Hence x = T xr + S u with
 * xr = [q_s; q_s'] and Ar = P A T, Br = P (A S + B), Cr = C T, Dr = D + C S, P the rows of xr.
 * The slow poles move by O((omega_s / omega_f)^2): the relation is exact for q_f'' = 0. */
#include "design.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

pl_status pl_condense(int nq, int m, int p, const double *A, const double *B, const double *C,
                      const double *D, const int *fast, int *nr, double *Ar, double *Br, double *Cr,
                      double *Dr, double *T, double *S, pl_error *err)
{
    pl_error_clear(err);
    const char *who = "condense";
    pl_status st;
    if ((st = pl_design_check_size(who, "nq", nq, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "m", m, 0, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "p", p, 0, err)) != PL_OK) return st;
    int n = 2 * nq;
    if ((st = pl_design_check_finite(who, "A", A, n, n, err)) != PL_OK) return st;
    if (m && (st = pl_design_check_finite(who, "B", B, n, m, err)) != PL_OK) return st;
    if (p && (st = pl_design_check_finite(who, "C", C, p, n, err)) != PL_OK) return st;
    if (p && m && D && (st = pl_design_check_finite(who, "D", D, p, m, err)) != PL_OK) return st;
    if (!fast || !nr || !Ar || (m && !Br) || (p && !Cr) || (p && m && !Dr) || !T || (m && !S))
        return pl_fail(err, PL_E_INVALID, "condense: fast, nr or an output matrix is NULL");
    int nf = 0;
    for (int i = 0; i < nq; i++) nf += fast[i] != 0;
    if (nf == nq)
        return pl_fail(err, PL_E_INVALID, "condense: all %d coordinates are fast (allowed: at least one slow)", nq);
    int ns = nq - nf, nrr = 2 * ns;
    size_t un = (size_t)n;
    double *w = pl_dalloc((size_t)nf * ((size_t)nf + (size_t)ns + (size_t)m) + un * ((size_t)nrr + (size_t)m), err);
    int *ipiv = pl_calloc((size_t)nf + 1, sizeof *ipiv);
    if (!w || !ipiv) {
        pl_free(w);
        pl_free(ipiv);
        return pl_fail(err, PL_E_NOMEM, "condense: out of memory for %d states", n);
    }
    double *E = w, *F = E + (size_t)nf * (size_t)nf, *AT = F + (size_t)nf * ((size_t)ns + (size_t)m);
    /* the slow and fast coordinates in order */
    int *sidx = pl_calloc((size_t)nq, sizeof *sidx), *fidx = pl_calloc((size_t)nf + 1, sizeof *fidx);
    if (!sidx || !fidx) {
        pl_free(w);
        pl_free(ipiv);
        pl_free(sidx);
        pl_free(fidx);
        return pl_fail(err, PL_E_NOMEM, "condense: out of memory for %d states", n);
    }
    for (int i = 0, a = 0, b = 0; i < nq; i++)
        if (fast[i]) fidx[b++] = i;
        else sidx[a++] = i;
    /* E = A21_ff; F = [A21_fs, B2_f]; F <- E^-1 F */
    for (int j = 0; j < nf; j++)
        for (int i = 0; i < nf; i++) PL_AT(E, nf, i, j) = PL_AT(A, n, nq + fidx[i], fidx[j]);
    for (int i = 0; i < nf; i++) {
        for (int j = 0; j < ns; j++) PL_AT(F, nf, i, j) = PL_AT(A, n, nq + fidx[i], sidx[j]);
        for (int j = 0; j < m; j++) PL_AT(F, nf, i, ns + j) = PL_AT(B, n, nq + fidx[i], j);
    }
    if (nf > 0 && LAPACKE_dgesv(LAPACK_COL_MAJOR, nf, ns + m, E, nf, ipiv, F, nf) != 0) {
        st = pl_fail(err, PL_E_NUMERIC,
                     "condense: the stiffness of the fast coordinates is singular (they have no static relation)");
        goto done;
    }
    /* T (n x nrr): the slow states map to themselves, q_f = -F_s q_s, q_f' = -F_s q_s' */
    memset(T, 0, sizeof(double) * un * (size_t)nrr);
    if (m) memset(S, 0, sizeof(double) * un * (size_t)m);
    for (int j = 0; j < ns; j++) {
        PL_AT(T, n, sidx[j], j) = 1.0;
        PL_AT(T, n, nq + sidx[j], ns + j) = 1.0;
        for (int i = 0; i < nf; i++) {
            PL_AT(T, n, fidx[i], j) = -PL_AT(F, nf, i, j);
            PL_AT(T, n, nq + fidx[i], ns + j) = -PL_AT(F, nf, i, j);
        }
    }
    for (int j = 0; j < m; j++)
        for (int i = 0; i < nf; i++) PL_AT(S, n, fidx[i], j) = -PL_AT(F, nf, i, ns + j);
    /* Ar = P (A T), Br = P (A S + B) */
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, nrr, n, 1.0, A, n, T, n, 0.0, AT, n);
    for (int j = 0; j < nrr; j++)
        for (int r = 0; r < nrr; r++) {
            int i = r < ns ? sidx[r] : nq + sidx[r - ns];
            PL_AT(Ar, nrr, r, j) = PL_AT(AT, n, i, j);
        }
    if (m) {
        double *AS = AT; /* n x m, AT no longer needed */
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, m, n, 1.0, A, n, S, n, 0.0, AS, n);
        for (int j = 0; j < m; j++)
            for (int r = 0; r < nrr; r++) {
                int i = r < ns ? sidx[r] : nq + sidx[r - ns];
                PL_AT(Br, nrr, r, j) = PL_AT(AS, n, i, j) + PL_AT(B, n, i, j);
            }
    }
    if (p) {
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, p, nrr, n, 1.0, C, p, T, n, 0.0, Cr, p);
        if (m) {
            if (D) memcpy(Dr, D, sizeof(double) * (size_t)p * (size_t)m);
            cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, p, m, n, 1.0, C, p, S, n, D ? 1.0 : 0.0, Dr, p);
        }
    }
    *nr = nrr;
done:
    pl_free(w);
    pl_free(ipiv);
    pl_free(sidx);
    pl_free(fidx);
    return st;
}
