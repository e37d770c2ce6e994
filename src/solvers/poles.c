/* Poles of the linearized system at rest: det(s^2 M + s D + K) = 0, mode by mode.
 *
 * Classical damping (the default path). With the undamped modes K phi = omega^2 M phi
 * (pl_modes, M-normalized), a damping matrix for which D phi = d M phi holds leaves the mode
 * uncoupled: (s^2 M + s D + K) phi = (s^2 + d s + omega^2) M phi, so the two poles of the mode
 * are the roots of s^2 + d s + omega^2 = 0 exactly, with d = phi^T D phi. Stiffness-proportional
 * damping (D = beta K: d = beta omega^2) and modal damping built from the same modes (d =
 * 2 zeta omega) are classical; the test D phi = d M phi is made for every mode used, in solver
 * coordinates z (forces f_z = T^T f_q), to 1e-8 of the size of its terms. This path works at
 * any size (pl_modes is O(ndof) per iteration) and keeps the modes' accuracy; undamped, the
 * poles are +-j omega of pl_modes exactly.
 *
 * Dense path (non-classical damping, or asked for). With the rigid rotation q = e_theta
 * deflated exactly (K e_theta = D e_theta = 0 in q): the coordinates q = W p, W = [w_2..w_n],
 * w_j = e_j - e_theta M_theta,j / M_theta,theta, are M-orthogonal to e_theta, and
 * W^T K W = K_ee, W^T D W = D_ee (the elastic blocks), W^T M W = M_ee - m m^T / M_theta,theta.
 * The 2(n-1) remaining poles are the eigenvalues of the first-order pencil
 *     A = [[0, I], [-K_ee, -D_ee]],  E = [[I, 0], [0, W^T M W]],  x = [p; s p],
 * by LAPACKE_dggev with right eigenvectors. Each pole is assigned to the undamped mode phi_i of
 * (K_ee, W^T M W) (LAPACKE_dsygvd) with the largest |phi_i^T W^T M W p|.
 */
#include "poles.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

#define PL_CLASSICAL_TOL 1e-8 /* |D phi - d M phi| / (|D phi| + |d M phi|): classical damping */

/* ---- shared helpers (poles.h) ----------------------------------------------------------- */

void pl_lin_dense_free(pl_lin_dense *d)
{
    pl_free(d->M);
    pl_free(d->D);
    pl_free(d->K);
    pl_free(d->B);
    pl_free(d->C);
    memset(d, 0, sizeof *d);
}

pl_status pl_lin_dense_get(const pl_system *s, int with_io, const char *what, pl_lin_dense *d,
                           pl_error *err)
{
    memset(d, 0, sizeof *d);
    int n = s->nq;
    if (n > PL_POLES_DENSE_MAX)
        return pl_fail(err, PL_E_INVALID,
                       "%s: %d coordinates refused for the dense eigenproblem (limit %d): use a smaller model",
                       what, n, PL_POLES_DENSE_MAX);
    size_t nn = (size_t)n * (size_t)n;
    d->n = n;
    d->nu = s->nu;
    d->ny = s->ny;
    d->M = pl_dalloc(nn, err);
    d->D = pl_dalloc(nn, err);
    d->K = pl_dalloc(nn, err);
    if (with_io) {
        d->B = pl_dalloc((size_t)n * (size_t)s->nu, err);
        d->C = pl_dalloc((size_t)n * (size_t)s->ny, err);
    }
    if (!d->M || !d->D || !d->K || (with_io && (!d->B || !d->C))) {
        pl_lin_dense_free(d);
        return pl_fail(err, PL_E_NOMEM, "%s: out of memory for the dense matrices of %d coordinates", what, n);
    }
    pl_status st = pl_system_dense(s, n, d->M, d->D, d->K, d->B, d->C, err);
    if (st) {
        pl_lin_dense_free(d);
        return st;
    }
    double kmax = 0.0, khub = 0.0, dmax = 0.0, dhub = 0.0;
    for (size_t i = 0; i < nn; i++) {
        kmax = fmax(kmax, fabs(d->K[i]));
        dmax = fmax(dmax, fabs(d->D[i]));
    }
    for (int i = 0; i < n; i++) {
        khub = fmax(khub, fmax(fabs(d->K[i]), fabs(d->K[(size_t)i * n])));
        dhub = fmax(dhub, fmax(fabs(d->D[i]), fabs(d->D[(size_t)i * n])));
    }
    d->rigid = khub <= PL_RIGID_TOL * kmax && dhub <= PL_RIGID_TOL * dmax;
    if (d->rigid)
        for (int i = 0; i < n; i++) d->K[i] = d->K[(size_t)i * n] = d->D[i] = d->D[(size_t)i * n] = 0.0;
    return PL_OK;
}

int pl_lin_damped(const pl_system *s)
{
    size_t nz = (size_t)s->nz;
    double *z = pl_dalloc(5 * nz, NULL);
    if (!z) return -1;
    double *zdot = z + nz, *f = zdot + nz, *work = f + nz;
    for (size_t i = 0; i < nz; i++) zdot[i] = 1.0 + 0.5 * sin(1.7 * (double)i + 0.3);
    pl_sys_force(s, z, zdot, NULL, f, work); /* -D zdot (K z = 0) */
    int damped = 0;
    for (size_t i = 0; i < nz; i++)
        if (f[i] != 0.0) damped = 1;
    pl_free(z);
    return damped;
}

/* ---- results -------------------------------------------------------------------------- */

void pl_pole_result_free(pl_pole_result *r)
{
    if (!r) return;
    pl_free(r->re);
    pl_free(r->mode);
    memset(r, 0, sizeof *r);
}

static pl_status result_alloc(pl_pole_result *r, int count, pl_error *err)
{
    memset(r, 0, sizeof *r);
    r->re = pl_dalloc(2 * (size_t)(count > 0 ? count : 1), err);
    r->mode = pl_calloc(2 * (size_t)(count > 0 ? count : 1), sizeof(int));
    if (!r->re || !r->mode) {
        pl_pole_result_free(r);
        return pl_fail(err, PL_E_NOMEM, "poles: out of memory for %d poles", count);
    }
    r->im = r->re + count;
    r->kind = r->mode + count;
    return PL_OK;
}

/* The two roots of s^2 + d s + lambda = 0 (lambda = +-omega^2 of the mode, omega as pl_modes
 * reports it: negative for a divergence rate), the larger imaginary (then real) part first. */
static void mode_pair(double omega, double d, double re[2], double im[2])
{
    double lambda = omega >= 0.0 ? omega * omega : -omega * omega;
    if (d == 0.0) {
        re[0] = re[1] = 0.0;
        im[0] = im[1] = 0.0;
        if (omega > 0.0) {
            im[0] = omega;
            im[1] = -omega;
        } else if (omega < 0.0) {
            re[0] = -omega;
            re[1] = omega;
        }
        return;
    }
    double h = 0.5 * d;
    if (omega > 0.0 && fabs(h) < omega) { /* underdamped: -h +- j sqrt((omega - h)(omega + h)) */
        double wd = sqrt((omega - fabs(h)) * (omega + fabs(h)));
        re[0] = re[1] = -h;
        im[0] = wd;
        im[1] = -wd;
        return;
    }
    /* real roots, without cancellation: q = -(h + sign(h) sqrt(h^2 - lambda)), q and lambda / q */
    double q = -(h + copysign(sqrt(h * h - lambda), h));
    double r1 = q, r2 = q != 0.0 ? lambda / q : 0.0;
    re[0] = fmax(r1, r2);
    re[1] = fmin(r1, r2);
    im[0] = im[1] = 0.0;
}

/* ---- classical damping ---------------------------------------------------------------- */

/* d = phi^T D phi for the M-normalized shape phi (in q); *res = |D phi - d M phi| and *size =
 * |D phi| + |d M phi| (max norms of the forces in z; condensed rows excluded). work: 6 nz. */
static void modal_damping(const pl_system *s, const double *phi, double *work, double *d, double *res,
                          double *size)
{
    size_t nz = (size_t)s->nz;
    double *z = work, *zero = z + nz, *f = zero + nz, *mz = f + nz, *w = mz + nz;
    memset(zero, 0, sizeof(double) * nz);
    pl_sys_q_to_z(s, phi, z);
    pl_sys_force(s, zero, z, NULL, f, w); /* f = -D_z z */
    pl_band_gemv(&s->M0, z, mz);
    long double dd = 0.0L, mm = 0.0L;
    for (size_t i = 0; i < nz; i++) {
        if (s->alg && s->alg[i]) continue;
        dd -= (long double)z[i] * f[i];
        mm += (long double)z[i] * mz[i];
    }
    *d = (double)(dd / mm); /* phi^T D phi / phi^T M phi (the denominator is 1 up to rounding) */
    *res = *size = 0.0;
    for (size_t i = 0; i < nz; i++) {
        if (s->alg && s->alg[i]) continue;
        *res = fmax(*res, fabs(-f[i] - *d * mz[i]));
        *size = fmax(*size, fabs(f[i]) + fabs(*d * mz[i]));
    }
}

/* The poles of the first count modes by the modal formula; *classical = 0 (nothing filled, *bad
 * = the first coupled mode) when D phi = d M phi fails for one of them. */
static pl_status poles_modal(const pl_system *s, int count, int damped, pl_pole_result *out,
                             int *classical, int *bad, pl_error *err)
{
    *classical = 1;
    int nm = damped && count < 2 && s->nq >= 2 ? 2 : count; /* mode 1 sets the scale of D e_theta */
    pl_mode_result mr;
    pl_status st = pl_modes(s, nm, damped, &mr, err);
    if (st) return st;
    double *work = damped ? pl_dalloc(6 * (size_t)s->nz + 3 * (size_t)nm, err) : NULL;
    if ((damped && !work) || result_alloc(out, 2 * count, err)) {
        pl_free(work);
        pl_mode_result_free(&mr);
        return pl_fail(err, PL_E_NOMEM, "poles: out of memory for %d modes", count);
    }
    double *d = damped ? work + 6 * (size_t)s->nz : NULL, *res = d ? d + nm : NULL, *size = res ? res + nm : NULL;
    int rigid = mr.omega_rad_s[0] == 0.0;
    for (int i = 0; damped && i < nm; i++)
        modal_damping(s, &mr.shapes[(size_t)i * (size_t)s->nq], work, &d[i], &res[i], &size[i]);
    /* the rigid rotation: D e_theta is 0 in exact arithmetic for the damping the models build;
     * rounding of it (small against D on mode 1) is taken as 0 */
    if (damped && rigid && nm > 1 && size[0] <= PL_CLASSICAL_TOL * size[1]) d[0] = res[0] = 0.0;
    for (int i = 0; i < count; i++) {
        if (damped && !(res[i] <= PL_CLASSICAL_TOL * size[i])) {
            *classical = 0;
            *bad = i;
            pl_pole_result_free(out);
            break;
        }
        mode_pair(mr.omega_rad_s[i], damped ? d[i] : 0.0, &out->re[2 * i], &out->im[2 * i]);
        int kind = i == 0 && rigid ? PL_POLE_RIGID : mr.is_electrical[i] ? PL_POLE_ELECTRICAL : PL_POLE_ELASTIC;
        for (int k = 0; k < 2; k++) {
            out->mode[2 * i + k] = i;
            out->kind[2 * i + k] = kind;
        }
    }
    if (*classical) {
        out->count = 2 * count;
        out->method = PL_POLES_AUTO;
    }
    pl_free(work);
    pl_mode_result_free(&mr);
    return PL_OK;
}

/* ---- dense pencil --------------------------------------------------------------------- */

typedef struct pole_entry {
    double re, im;
    int mode, kind;
} pole_entry;

static int entry_before(const pole_entry *a, const pole_entry *b)
{
    if (a->mode != b->mode) return a->mode < b->mode;
    if (a->im != b->im) return a->im > b->im;
    return a->re > b->re;
}

static pl_status poles_dense(const pl_system *s, int count, pl_pole_result *out, pl_error *err)
{
    pl_lin_dense ld;
    pl_status st = pl_lin_dense_get(s, 0, "poles", &ld, err);
    if (st) return st;
    int n = ld.n, o = ld.rigid ? 1 : 0, m = n - o, N = 2 * m;
    size_t mm = (size_t)m * (size_t)m, NN = (size_t)N * (size_t)N;
    double *Mt = pl_dalloc(mm, err), *Kt = pl_dalloc(mm, err), *Phi = pl_dalloc(mm, err), *G = pl_dalloc(mm, err);
    double *A = pl_dalloc(NN, err), *E = pl_dalloc(NN, err), *VR = pl_dalloc(NN, err), *P = pl_dalloc((size_t)m * N, err);
    double *ar = pl_dalloc((size_t)N, err), *ai = pl_dalloc((size_t)N, err), *be = pl_dalloc((size_t)N, err);
    double *lam = pl_dalloc((size_t)m, err);
    int *rank = pl_calloc(3 * (size_t)m + 1, sizeof(int)), *mode_of = rank + m, *elec_of = mode_of + m;
    pole_entry *pe = pl_calloc((size_t)N + 2, sizeof(pole_entry));
    if (!Mt || !Kt || !Phi || !G || !A || !E || !VR || !P || !ar || !ai || !be || !lam || !rank || !pe) {
        st = pl_fail(err, PL_E_NOMEM, "poles: out of memory for the dense pencil of order %d", N);
        goto done;
    }
    for (int j = 0; j < m; j++)
        for (int i = 0; i < m; i++) {
            size_t qi = (size_t)(i + o), qj = (size_t)(j + o);
            double mij = ld.M[qi + (size_t)n * qj];
            if (o) mij -= ld.M[qi] * ld.M[qj] / ld.M[0]; /* W^T M W */
            Mt[(size_t)i + (size_t)m * j] = mij;
            Kt[(size_t)i + (size_t)m * j] = ld.K[qi + (size_t)n * qj];
            A[(size_t)(m + i) + (size_t)N * j] = -ld.K[qi + (size_t)n * qj];
            A[(size_t)(m + i) + (size_t)N * (m + j)] = -ld.D[qi + (size_t)n * qj];
            E[(size_t)(m + i) + (size_t)N * (m + j)] = mij;
        }
    for (int i = 0; i < m; i++) {
        A[(size_t)i + (size_t)N * (m + i)] = 1.0;
        E[(size_t)i + (size_t)N * i] = 1.0;
    }
    /* undamped modes of the deflated problem, for the assignment: G = Phi^T Mt */
    memcpy(Phi, Kt, sizeof(double) * mm);
    memcpy(G, Mt, sizeof(double) * mm);
    lapack_int info = LAPACKE_dsygvd(LAPACK_COL_MAJOR, 1, 'V', 'U', m, Phi, m, G, m, lam);
    if (info != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "poles: LAPACKE_dsygvd failed (info %d)", (int)info);
        goto done;
    }
    for (int i = 0; i < m; i++) /* G = Phi^T Mt, row i = mode i */
        for (int j = 0; j < m; j++) {
            double a = 0.0;
            for (int k = 0; k < m; k++) a += Phi[(size_t)k + (size_t)m * i] * Mt[(size_t)k + (size_t)m * j];
            G[(size_t)i + (size_t)m * j] = a;
        }
    /* mode numbers in pl_modes' order (by |lambda|, after the rigid one) and the electrical ones
     * (more than half of the M-energy in electrical coordinates, as pl_modes tells them) */
    for (int i = 0; i < m; i++) rank[i] = i;
    for (int i = 1; i < m; i++)
        for (int j = i; j > 0 && fabs(lam[rank[j]]) < fabs(lam[rank[j - 1]]); j--) {
            int t = rank[j];
            rank[j] = rank[j - 1];
            rank[j - 1] = t;
        }
    for (int r = 0; r < m; r++) mode_of[rank[r]] = r + o;
    int n_elec = 0;
    for (int i = 0; i < m; i++) n_elec += pl_system_dof_is_electrical(s, i + o);
    for (int b = 0; b < m && n_elec > 0; b++) {
        const double *ph = &Phi[(size_t)m * b];
        double ee = 0.0, tot = 0.0;
        for (int j = 0; j < m; j++) {
            double mj = 0.0, ej = 0.0;
            int je = pl_system_dof_is_electrical(s, j + o);
            for (int i = 0; i < m; i++) {
                double t = ph[i] * Mt[(size_t)i + (size_t)m * j];
                mj += t;
                if (je && pl_system_dof_is_electrical(s, i + o)) ej += t;
            }
            tot += mj * ph[j];
            ee += ej * ph[j];
        }
        elec_of[b] = ee > 0.5 * tot;
    }
    info = LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'V', N, A, N, E, N, ar, ai, be, NULL, 1, VR, N);
    if (info != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "poles: LAPACKE_dggev failed (info %d)", (int)info);
        goto done;
    }
    /* P = G (the p part of the eigenvectors): the modal participations */
    for (int c = 0; c < N; c++)
        for (int i = 0; i < m; i++) {
            double a = 0.0;
            for (int k = 0; k < m; k++) a += G[(size_t)i + (size_t)m * k] * VR[(size_t)k + (size_t)N * c];
            P[(size_t)i + (size_t)m * c] = a;
        }
    int np = 0;
    if (o) {
        pe[np++] = (pole_entry){0.0, 0.0, 0, PL_POLE_RIGID};
        pe[np++] = (pole_entry){0.0, 0.0, 0, PL_POLE_RIGID};
    }
    for (int c = 0; c < N; c++) {
        if (!(be[c] != 0.0)) {
            st = pl_fail(err, PL_E_NUMERIC, "poles: the dense pencil has an infinite eigenvalue (singular mass)");
            goto done;
        }
        int pair = ai[c] != 0.0, c2 = ai[c] > 0.0 ? c + 1 : c - 1; /* the conjugate's column */
        int best = 0;
        double bv = -1.0;
        for (int i = 0; i < m; i++) {
            double a = P[(size_t)i + (size_t)m * c], b = pair ? P[(size_t)i + (size_t)m * c2] : 0.0;
            double v = a * a + b * b;
            if (v > bv) {
                bv = v;
                best = i;
            }
        }
        int q = mode_of[best], elec = elec_of[best];
        pe[np++] = (pole_entry){ar[c] / be[c], ai[c] / be[c], q, elec ? PL_POLE_ELECTRICAL : PL_POLE_ELASTIC};
    }
    for (int i = 1; i < np; i++) /* insertion sort: by mode, im descending, re descending */
        for (int j = i; j > 0 && entry_before(&pe[j], &pe[j - 1]); j--) {
            pole_entry t = pe[j];
            pe[j] = pe[j - 1];
            pe[j - 1] = t;
        }
    int keep = 0;
    for (int i = 0; i < np; i++) keep += pe[i].mode < count;
    if ((st = result_alloc(out, keep, err)) != PL_OK) goto done;
    for (int i = 0, k = 0; i < np; i++) {
        if (pe[i].mode >= count) continue;
        out->re[k] = pe[i].re;
        out->im[k] = pe[i].im;
        out->mode[k] = pe[i].mode;
        out->kind[k] = pe[i].kind;
        k++;
    }
    out->count = keep;
    out->method = PL_POLES_DENSE;
done:
    pl_free(Mt);
    pl_free(Kt);
    pl_free(Phi);
    pl_free(G);
    pl_free(A);
    pl_free(E);
    pl_free(VR);
    pl_free(P);
    pl_free(ar);
    pl_free(ai);
    pl_free(be);
    pl_free(lam);
    pl_free(rank);
    pl_free(pe);
    pl_lin_dense_free(&ld);
    return st;
}

/* ---- public --------------------------------------------------------------------------- */

pl_status pl_poles(const pl_system *s, int count, pl_pole_method method, pl_pole_result *out,
                   pl_error *err)
{
    if (!out) return pl_fail(err, PL_E_INVALID, "poles: no result to fill (out is NULL)");
    memset(out, 0, sizeof *out);
    if (!s) return pl_fail(err, PL_E_INVALID, "poles: no system");
    if (count < 1 || count > s->nq)
        return pl_fail(err, PL_E_INVALID, "poles: count = %d: out of range (allowed: 1 to %d, the number of modes)",
                       count, s->nq);
    if (method != PL_POLES_AUTO && method != PL_POLES_DENSE)
        return pl_fail(err, PL_E_INVALID, "poles: method = %d: unknown (allowed: auto, dense)", (int)method);
    if (method == PL_POLES_DENSE) return poles_dense(s, count, out, err);
    int damped = pl_lin_damped(s);
    if (damped < 0) return pl_fail(err, PL_E_NOMEM, "poles: out of memory");
    int classical = 0, bad = -1;
    pl_status st = poles_modal(s, count, damped, out, &classical, &bad, err);
    if (st || classical) return st;
    if (s->nq > PL_POLES_DENSE_MAX)
        return pl_fail(err, PL_E_INVALID,
                       "poles: the damping couples mode %d to others (not classical) and the dense eigenproblem "
                       "is limited to %d coordinates (this model has %d): use a smaller model",
                       bad, PL_POLES_DENSE_MAX, s->nq);
    return poles_dense(s, count, out, err);
}
