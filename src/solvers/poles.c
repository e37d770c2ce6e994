/* Poles of the linearized system at rest: det(s^2 M + s D + K) = 0, mode by mode.
 *
 * Classical damping (the default path). With the undamped modes K phi = omega^2 M phi
 * (pl_modes, M-normalized), a damping matrix for which D phi = d M phi holds leaves the mode
 * uncoupled: (s^2 M + s D + K) phi = (s^2 + d s + omega^2) M phi, so the two poles of the mode
 * are the roots of s^2 + d s + omega^2 = 0 exactly, with d = phi^T D phi. The damping the
 * models build, D = alpha_M M0 + beta_K K_red + U diag(c) U^T (system.h), is checked to be what
 * pl_sys_force applies (on a generic vector); its Rayleigh part is classical (d = alpha_M +
 * beta_K omega^2, the rigid mode's pair 0 and -alpha_M; omega^2 from
 * pl_modes' Rayleigh quotient: K phi formed in double loses the smooth modes of a fine mesh
 * to cancellation), its modal part (U = M Phi_damped, c = 2 zeta omega) is checked mode by mode
 * (PL_CLASSICAL_TOL). This path works at any size (pl_modes is O(ndof) per iteration) and
 * keeps the modes' accuracy; undamped, the poles are +-j omega of pl_modes exactly.
 *
 * Dense path (non-classical damping, or asked for). With the rigid rotation q = e_theta
 * deflated exactly (K e_theta = D e_theta = 0 in q): the coordinates q = W p, W = [w_2..w_n],
 * w_j = e_j - e_theta M_theta,j / M_theta,theta, are M-orthogonal to e_theta, and
 * W^T K W = K_ee, W^T D W = D_ee (the elastic blocks), W^T M W = M_ee - m m^T / M_theta,theta.
 * The 2(n-1) remaining poles are the eigenvalues of the first-order pencil
 *     A = [[0, I], [-K_ee, -D_ee]],  E = [[I, 0], [0, W^T M W]],  x = [p; s p],
 * by LAPACKE_dggev with right eigenvectors. Each pole is assigned to the undamped mode phi_i
 * (pl_modes, all of them) with the largest |phi_i^T M W p|.
 */
#include "poles.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

/* |D phi - d M phi| / (|D phi| + |d M phi|) below this: classical damping. A coupling eps
 * between modes moves their poles by about eps^2 zeta^2 omega (omega / gap)^2: nothing, while
 * modal damping built from modes of a fine mesh couples them by the modes' orthogonality
 * (1e-8 at 1200 coordinates). */
#define PL_CLASSICAL_TOL 1e-6
#define PL_NEGLIGIBLE_D 1e-12 /* modal part of d / omega: no damping on the mode */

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
    int kzero = khub <= PL_RIGID_TOL * kmax, dzero = dhub <= PL_RIGID_TOL * dmax;
    for (int i = 0; i < n; i++) {
        if (kzero) d->K[i] = d->K[(size_t)i * n] = 0.0;
        if (dzero) d->D[i] = d->D[(size_t)i * n] = 0.0;
    }
    d->rigid = kzero && dzero;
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

/* 1 when the damping pl_sys_force applies is D = alpha_M M0 + beta_K K_red + U diag(c) U^T, the
 * form the modal formula below knows, checked on one generic rate vector; 0 otherwise (another
 * kind of damping: the dense pencil takes it as it is); -1 out of memory. */
static int damping_known(const pl_system *s)
{
    size_t nz = (size_t)s->nz;
    double *g = pl_dalloc(6 * nz, NULL);
    if (!g) return -1;
    double *zero = g + nz, *f = zero + nz, *k = f + nz, *w = k + nz;
    for (size_t i = 0; i < nz; i++) g[i] = 1.0 + 0.5 * sin(1.7 * (double)i + 0.3);
    pl_sys_force(s, zero, g, NULL, f, w); /* -D g */
    memcpy(k, g, sizeof(double) * nz);   /* -K_red g: condensed as pl_sys_force condenses rates */
    pl_sys_condense(s, k, NULL, w);
    pl_sys_force(s, k, NULL, NULL, w + nz, w);
    double diff = 0.0, size = 0.0;
    for (size_t i = 0; i < nz; i++) {
        if (s->alg && s->alg[i]) continue;
        double known = s->beta_K * w[nz + i], mag = fabs(known), mg = 0.0; /* + alpha_M M0 g */
        for (size_t j = i < (size_t)s->k ? 0 : i - (size_t)s->k; j <= i + (size_t)s->k && j < nz; j++)
            if (!(s->alg && s->alg[j])) mg += PL_BAND_AT(&s->M0, (int)i, (int)j) * g[j];
        known -= s->alpha_M * mg;
        mag += fabs(s->alpha_M * mg);
        for (int q = 0; q < s->nr; q++) {
            const double *u = &s->U[(size_t)q * nz];
            double a = 0.0;
            for (size_t j = 0; j < nz; j++) a += u[j] * g[j];
            known -= s->c[q] * a * u[i];
            mag += fabs(s->c[q] * a * u[i]);
        }
        diff = fmax(diff, fabs(f[i] - known));
        size = fmax(size, mag + fabs(f[i]));
    }
    pl_free(g);
    return diff <= 1e-12 * size;
}

/* Modal damping of mode phi (M-normalized, in q) with eigenvalue lambda (signed omega^2):
 * d = beta_K lambda + sum_q c_q (u_q . z)^2, z = T^-1 phi. The stiffness part is classical by
 * construction (its d is the Rayleigh quotient of pl_modes, which K z formed in double would
 * lose on the smooth modes of a fine mesh); the modal part is classical when
 * U diag(c) U^T z = d_m M z to PL_CLASSICAL_TOL. A modal part below PL_NEGLIGIBLE_D omega_ref
 * (1/s) is rounding of u_q . z = 0 (a mode the modal damping leaves out, the rigid rotation)
 * and taken as 0. Returns 0 when not classical. work: 3 nz + nr. */
static int modal_damping(const pl_system *s, const double *phi, double lambda, double omega_ref, double *work,
                         double *d)
{
    size_t nz = (size_t)s->nz;
    double *z = work, *mz = z + nz, *r = mz + nz, *a = r + nz;
    *d = s->beta_K * lambda + s->alpha_M; /* alpha_M M0 phi = alpha_M M phi: classical */
    if (s->nr == 0) return 1;
    pl_sys_q_to_z(s, phi, z);
    long double dm = 0.0L;
    for (int q = 0; q < s->nr; q++) {
        const double *u = &s->U[(size_t)q * nz];
        long double t = 0.0L;
        for (size_t i = 0; i < nz; i++) t += (long double)u[i] * z[i];
        a[q] = (double)t;
        dm += (long double)s->c[q] * t * t;
    }
    if ((double)dm <= PL_NEGLIGIBLE_D * omega_ref) return 1;
    pl_band_gemv(&s->M0, z, mz);
    double res = 0.0, size = 0.0;
    for (size_t i = 0; i < nz; i++) {
        if (s->alg && s->alg[i]) continue;
        double f = 0.0, mag = 0.0;
        for (int q = 0; q < s->nr; q++) {
            double t = s->c[q] * a[q] * s->U[(size_t)q * nz + i];
            f += t;
            mag += fabs(t);
        }
        res = fmax(res, fabs(f - (double)dm * mz[i]));
        size = fmax(size, mag + fabs((double)dm * mz[i]));
    }
    *d += (double)dm;
    return res <= PL_CLASSICAL_TOL * size;
}

/* The poles of the first count modes by the modal formula; *classical = 0 (nothing filled, *bad
 * = the first coupled mode, -1 for a damping of another form) when it does not apply. */
static pl_status poles_modal(const pl_system *s, int count, int damped, pl_pole_result *out,
                             int *classical, int *bad, pl_error *err)
{
    *classical = 1;
    if (damped) {
        int known = damping_known(s);
        if (known < 0) return pl_fail(err, PL_E_NOMEM, "poles: out of memory");
        if (!known) {
            *classical = 0;
            *bad = -1;
            return PL_OK;
        }
    }
    int nm = damped && count < 2 && s->nq >= 2 ? 2 : count; /* mode 1: the scale for the rigid one */
    int shapes = damped && s->nr > 0;
    pl_mode_result mr;
    pl_status st = pl_modes(s, nm, shapes, &mr, err);
    if (st) return st;
    double *work = shapes ? pl_dalloc(3 * (size_t)s->nz + (size_t)s->nr, err) : NULL;
    if ((shapes && !work) || result_alloc(out, 2 * count, err)) {
        pl_free(work);
        pl_mode_result_free(&mr);
        return pl_fail(err, PL_E_NOMEM, "poles: out of memory for %d modes", count);
    }
    int rigid = mr.omega_rad_s[0] == 0.0;
    double w1 = nm > 1 ? fabs(mr.omega_rad_s[1]) : 0.0;
    for (int i = 0; i < count; i++) {
        double om = mr.omega_rad_s[i], d = 0.0;
        if (damped && !modal_damping(s, shapes ? &mr.shapes[(size_t)i * (size_t)s->nq] : NULL, om * fabs(om),
                                     fmax(fabs(om), w1), work, &d)) {
            *classical = 0;
            *bad = i;
            pl_pole_result_free(out);
            break;
        }
        mode_pair(om, d, &out->re[2 * i], &out->im[2 * i]);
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
    /* the undamped modes, for the assignment (every one: pl_modes, whose full-FEM electrical
     * modes a dense solve would swamp) */
    pl_mode_result mr;
    pl_error e2 = {0};
    if (pl_modes(s, n, 1, &mr, &e2) != PL_OK) {
        pl_lin_dense_free(&ld);
        return pl_fail(err, e2.status == PL_E_NOMEM ? PL_E_NOMEM : PL_E_INVALID,
                       "poles: the dense method assigns poles to all %d undamped modes, which failed: %s", n, e2.message);
    }
    size_t NN = (size_t)N * (size_t)N, nn = (size_t)n * (size_t)n;
    double *A = pl_dalloc(NN, err), *E = pl_dalloc(NN, err), *VR = pl_dalloc(NN, err), *G = pl_dalloc(nn, err);
    double *Q = pl_dalloc((size_t)n * 2, err), *ar = pl_dalloc((size_t)N, err), *ai = pl_dalloc((size_t)N, err);
    double *be = pl_dalloc((size_t)N, err);
    pole_entry *pe = pl_calloc((size_t)N + 2, sizeof(pole_entry));
    if (!A || !E || !VR || !G || !Q || !ar || !ai || !be || !pe) {
        st = pl_fail(err, PL_E_NOMEM, "poles: out of memory for the dense pencil of order %d", N);
        goto done;
    }
    const double *M = ld.M;
    for (int j = 0; j < m; j++)
        for (int i = 0; i < m; i++) {
            size_t qi = (size_t)(i + o), qj = (size_t)(j + o);
            double mij = M[qi + (size_t)n * qj];
            if (o) mij -= M[qi] * M[qj] / M[0]; /* W^T M W */
            A[(size_t)(m + i) + (size_t)N * j] = -ld.K[qi + (size_t)n * qj];
            A[(size_t)(m + i) + (size_t)N * (m + j)] = -ld.D[qi + (size_t)n * qj];
            E[(size_t)(m + i) + (size_t)N * (m + j)] = mij;
        }
    for (int i = 0; i < m; i++) {
        A[(size_t)i + (size_t)N * (m + i)] = 1.0;
        E[(size_t)i + (size_t)N * i] = 1.0;
    }
    for (int i = 0; i < n; i++) /* G = Phi^T M: row i gives the participation of mode i */
        for (int j = 0; j < n; j++) {
            double a = 0.0;
            for (int k = 0; k < n; k++) a += mr.shapes[(size_t)k + (size_t)n * i] * M[(size_t)k + (size_t)n * j];
            G[(size_t)i + (size_t)n * j] = a;
        }
    lapack_int info = LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'V', N, A, N, E, N, ar, ai, be, NULL, 1, VR, N);
    if (info != 0) {
        st = pl_fail(err, PL_E_NUMERIC, "poles: LAPACKE_dggev failed (info %d)", (int)info);
        goto done;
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
        /* the eigenvector's p part (real and imaginary) lifted to q = W p, then a = Phi^T M q */
        int pair = ai[c] != 0.0, c2 = ai[c] > 0.0 ? c + 1 : c - 1;
        for (int part = 0; part < 2; part++) {
            double *q = Q + (size_t)n * part;
            const double *p = &VR[(size_t)N * (part ? c2 : c)];
            if (part && !pair) {
                memset(q, 0, sizeof(double) * (size_t)n);
                continue;
            }
            double th = 0.0;
            for (int j = 0; j < m; j++) {
                q[j + o] = p[j];
                if (o) th -= M[(size_t)(j + o) * (size_t)n] * p[j];
            }
            if (o) q[0] = th / M[0];
        }
        int best = o;
        double bv = -1.0;
        for (int i = o; i < n; i++) {
            double a = 0.0, b = 0.0;
            for (int k = 0; k < n; k++) {
                a += G[(size_t)i + (size_t)n * k] * Q[k];
                b += G[(size_t)i + (size_t)n * k] * Q[(size_t)n + k];
            }
            if (a * a + b * b > bv) {
                bv = a * a + b * b;
                best = i;
            }
        }
        int kind = mr.is_electrical[best] ? PL_POLE_ELECTRICAL : PL_POLE_ELASTIC;
        if (!o && best == 0 && mr.omega_rad_s[0] == 0.0) kind = PL_POLE_RIGID;
        pe[np++] = (pole_entry){ar[c] / be[c], ai[c] / be[c], best, kind};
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
    pl_free(A);
    pl_free(E);
    pl_free(VR);
    pl_free(G);
    pl_free(Q);
    pl_free(ar);
    pl_free(ai);
    pl_free(be);
    pl_free(pe);
    pl_mode_result_free(&mr);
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
    if (s->nq > PL_POLES_DENSE_MAX && bad < 0)
        return pl_fail(err, PL_E_INVALID,
                       "poles: the damping is not of the form beta K + modal (not classical) and the dense "
                       "eigenproblem is limited to %d coordinates (this model has %d): use a smaller model",
                       PL_POLES_DENSE_MAX, s->nq);
    if (s->nq > PL_POLES_DENSE_MAX)
        return pl_fail(err, PL_E_INVALID,
                       "poles: the damping couples mode %d to others (not classical) and the dense eigenproblem "
                       "is limited to %d coordinates (this model has %d): use a smaller model",
                       bad, PL_POLES_DENSE_MAX, s->nq);
    return poles_dense(s, count, out, err);
}
