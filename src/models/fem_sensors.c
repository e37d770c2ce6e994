/* The patches of the finite-element model as electrical ports (docs/models.md, "Sensors"):
 * the charge row and capacitance of every patch, and open-circuit sensor patches.
 *
 * The charge of patch k is Q_k = gamma_k . d (C), gamma_k = b int_patch P_D dx on the nodal
 * electrical displacements d: the same vector as the patch's voltage column of B (eq. 88) and
 * the full FEM's charge output. With the structure held still the charges of voltages V on the
 * patches are Q = Cm V, Cm = Gamma^T (K^E)^-1 Gamma (K^E = beta_L P^E, tridiagonal in d; the
 * continuous D couples neighbouring patches). The capacitance of patch k is its charge per volt
 * with the open sensor patches held at zero charge: C_k = 1 / (Cm_S^-1)_kk over S = the sensors
 * and k.
 *
 * An open-circuit sensor patch imposes gamma_k . d = 0; its voltage V_k is the multiplier of
 * that constraint, which enters as the load gamma_k V_k on the d's, as a voltage input would
 * (the electrodes are at one potential). The constraint is built into the coordinates: over the
 * patch's nodes a..e the d's are replaced by the scaled partial charges
 *     s_n = sum_{m=a..n} gamma_m d_m / (b h),  n = a..e-1,
 *     d_a = (b h/gamma_a) s_a,  d_n = (b h/gamma_n)(s_n - s_{n-1}),  d_e = -(b h/gamma_e) s_{e-1},
 * so that gamma_k . d = 0 for every s (the sum telescopes). s_n sits in the slot of d_n; the slot
 * of d_e is left as a condensed coordinate with an identity row (it is always 0). A sensor patch
 * whose first node ends the previous sensor patch starts its sum from that node's d, already
 * expressed; two sensor patches sharing more than one node (both inside one element) are
 * refused. With d = P x, the matrices become P^T M0 P and P^T K P, the loads P^T B and the
 * outputs C P: the reduced FEM condenses the constrained field (K_red of the open circuit), the
 * full FEM keeps it dynamic. The voltage follows from the d rows of the equations of motion,
 *     r = M^E d'' + K^E d + K^C q_m - B_d u = sum_k gamma_k V_k   (k over the sensors),
 * as V_k = w_k . r with the dual vectors w_k (w_k . gamma_l = delta_kl).
 */
#include "models.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXL 4 /* terms of a d in the new coordinates */

typedef struct plist {
    int n;
    int slot[MAXL];
    double c[MAXL];
} plist;

static int idz(int n) { return 3 * n + 1; } /* z index of d_n (fem.c's layout) */

static void pl_add(plist *l, int slot, double c)
{
    for (int i = 0; i < l->n; i++)
        if (l->slot[i] == slot) {
            l->c[i] += c;
            return;
        }
    if (l->n < MAXL) {
        l->slot[l->n] = slot;
        l->c[l->n++] = c;
    }
}

/* out = a * x + b * y */
static plist pl_comb(double a, const plist *x, double b, const plist *y)
{
    plist o = {0};
    for (int i = 0; x && i < x->n; i++) pl_add(&o, x->slot[i], a * x->c[i]);
    for (int i = 0; y && i < y->n; i++) pl_add(&o, y->slot[i], b * y->c[i]);
    return o;
}

typedef struct xform {
    int nz, N;
    plist *P;            /* N + 1: d_n in the new coordinates */
    unsigned char *elim; /* N + 1: the slot of d_n is eliminated */
} xform;

/* z slot i of the old coordinates in the new ones: a list. */
static plist expand(const xform *x, int i)
{
    plist one = {1, {i}, {1.0}};
    if (i % 3 != 1) return one;
    return x->P[(i - 1) / 3];
}

/* new = P^T old for a row or column vector (dense, nz). */
static void transform_vec(const xform *x, const double *old, double *out)
{
    memset(out, 0, sizeof(double) * (size_t)x->nz);
    for (int i = 0; i < x->nz; i++) {
        if (old[i] == 0.0) continue;
        plist l = expand(x, i);
        for (int a = 0; a < l.n; a++) out[l.slot[a]] += l.c[a] * old[i];
    }
}

/* The half bandwidth of P^T A P for the nonzeros of A. */
static int transformed_width(const xform *x, const pl_band *A, int k)
{
    for (int j = 0; j < A->n; j++)
        for (int i = j; i <= j + A->k && i < A->n; i++) {
            if (PL_BAND_AT(A, i, j) == 0.0) continue;
            plist li = expand(x, i), lj = expand(x, j);
            for (int a = 0; a < li.n; a++)
                for (int b = 0; b < lj.n; b++) {
                    int dd = abs(li.slot[a] - lj.slot[b]);
                    if (dd > k) k = dd;
                }
        }
    return k;
}

static void transform_band(const xform *x, const pl_band *A, pl_band *out)
{
    for (int j = 0; j < A->n; j++)
        for (int i = j - A->k < 0 ? 0 : j - A->k; i <= j + A->k && i < A->n; i++) {
            double v = PL_BAND_AT(A, i, j);
            if (v == 0.0) continue;
            plist li = expand(x, i), lj = expand(x, j);
            for (int a = 0; a < li.n; a++)
                for (int b = 0; b < lj.n; b++)
                    pl_band_add(out, li.slot[a], lj.slot[b], li.c[a] * lj.c[b] * v);
        }
}

/* Replaces the sparse vector v (on old z) by P^T v; zero: an empty vector. */
static pl_status transform_spvec(const xform *x, pl_spvec *v, int zero, double *w1, double *w2, pl_error *err)
{
    pl_spvec_to_dense(v, w1, x->nz);
    if (zero) memset(w1, 0, sizeof(double) * (size_t)x->nz);
    transform_vec(x, w1, w2);
    return pl_sys_compress(v, w2, x->nz, err);
}

/* Solves the tridiagonal K^E y = r in place (node index; Thomas, K^E positive definite). */
static void solve_ke(const pl_system *s, int N, double *r, double *work)
{
    double *cp = work;
    double b0 = PL_BAND_AT(&s->K, idz(0), idz(0));
    double c0 = N > 0 ? PL_BAND_AT(&s->K, idz(0), idz(1)) : 0.0;
    cp[0] = c0 / b0;
    r[0] /= b0;
    for (int n = 1; n <= N; n++) {
        double a = PL_BAND_AT(&s->K, idz(n), idz(n - 1));
        double c = n < N ? PL_BAND_AT(&s->K, idz(n), idz(n + 1)) : 0.0;
        double m = PL_BAND_AT(&s->K, idz(n), idz(n)) - a * cp[n - 1];
        cp[n] = c / m;
        r[n] = (r[n] - a * r[n - 1]) / m;
    }
    for (int n = N - 1; n >= 0; n--) r[n] -= cp[n] * r[n + 1];
}

/* Solves A x = b in place for the symmetric positive definite A (m x m, column-major,
 * overwritten by its Cholesky factor); m <= PL_MAX_PATCHES + 1. */
static void cholesky_solve(double *A, int m, double *x)
{
    for (int j = 0; j < m; j++) {
        for (int i = 0; i < j; i++) A[j + m * j] -= A[j + m * i] * A[j + m * i];
        A[j + m * j] = sqrt(A[j + m * j]);
        for (int i = j + 1; i < m; i++) {
            for (int k = 0; k < j; k++) A[i + m * j] -= A[i + m * k] * A[j + m * k];
            A[i + m * j] /= A[j + m * j];
        }
    }
    for (int i = 0; i < m; i++) {
        for (int k = 0; k < i; k++) x[i] -= A[i + m * k] * x[k];
        x[i] /= A[i + m * i];
    }
    for (int i = m - 1; i >= 0; i--) {
        for (int k = i + 1; k < m; k++) x[i] -= A[k + m * i] * x[k];
        x[i] /= A[i + m * i];
    }
}

static void fem_info_free(void *p)
{
    pl_fem_info *f = p;
    if (!f) return;
    pl_free(f->sum_slot);
    pl_free(f);
}

pl_status pl_fem_patch_rows(pl_system *s, int N, double h, pl_error *err)
{
    const pl_params *p = &s->params;
    int nz = s->nz, np = p->n_patches, nu = s->nu, full = s->opt.kind == PL_MODEL_FEM_FULL;
    int ns = 0, sens[PL_MAX_PATCHES];
    for (int j = 0; j < np; j++)
        if (p->patch[j].role == PL_PATCH_SENSOR) sens[ns++] = j;
    size_t n1 = (size_t)N + 1;
    double *w1 = pl_dalloc(4 * (size_t)nz + 2 * n1 * (size_t)(ns + 1) + 2 * n1 * (size_t)(np + 1), err);
    if (!w1) return PL_E_NOMEM;
    double *w2 = w1 + nz, *w3 = w2 + nz, *w4 = w3 + nz;
    double *gam = w4 + nz, *wd = gam + n1 * (size_t)(ns + 1);                  /* gamma, duals by node */
    double *ga = wd + n1 * (size_t)(ns + 1), *ya = ga + n1 * (size_t)(np + 1); /* Gamma, K^E^-1 Gamma */
    pl_status st = PL_OK;
    /* the charge rows in the coordinates as assembled; the capacitances */
    for (int j = 0; j < np && !st; j++) {
        const pl_spvec *g = &s->B[1 + j];
        double *gj = &ga[n1 * (size_t)j], *yj = &ya[n1 * (size_t)j];
        for (int i = 0; i < g->n; i++) gj[(g->idx[i] - 1) / 3] = g->val[i];
        memcpy(yj, gj, sizeof(double) * n1);
        solve_ke(s, N, yj, w2);
        if (p->patch[j].role != PL_PATCH_SENSOR) {
            pl_spvec_to_dense(g, w1, nz);
            st = pl_spvec_from_dense(&s->charge[j].z, w1, nz, err);
        }
    }
    for (int j = 0; j < np && !st; j++) {
        int set[PL_MAX_PATCHES + 1], m = 0, at = 0;
        for (int i = 0; i < np; i++)
            if (i == j || p->patch[i].role == PL_PATCH_SENSOR) {
                if (i == j) at = m;
                set[m++] = i;
            }
        double Cm[(PL_MAX_PATCHES + 1) * (PL_MAX_PATCHES + 1)], x[PL_MAX_PATCHES + 1];
        for (int a = 0; a < m; a++)
            for (int b = 0; b < m; b++) {
                double v = 0.0;
                for (size_t n = 0; n < n1; n++)
                    v += ga[n1 * (size_t)set[a] + n] * ya[n1 * (size_t)set[b] + n];
                Cm[a + m * b] = v;
            }
        for (int a = 0; a < m; a++) x[a] = a == at ? 1.0 : 0.0;
        cholesky_solve(Cm, m, x); /* x = Cm^-1 e_at */
        s->cap[j] = 1.0 / x[at];
    }
    if (st || ns == 0) {
        pl_free(w1);
        return st;
    }

    /* the sensors in the order of x: node ranges, gamma by node */
    for (int a = 1; a < ns; a++)
        for (int b = a; b > 0 && p->patch[sens[b]].x_start < p->patch[sens[b - 1]].x_start; b--) {
            int t = sens[b];
            sens[b] = sens[b - 1];
            sens[b - 1] = t;
        }
    xform x = {nz, N, pl_calloc((size_t)N + 1, sizeof(plist)), pl_calloc((size_t)N + 1, 1)};
    pl_fem_info *info = pl_calloc(1, sizeof *info);
    if (info) info->sum_slot = pl_calloc((size_t)nz, 1);
    pl_band M0n = {0}, Kn = {0};
    if (!x.P || !x.elim || !info || !info->sum_slot) {
        st = pl_fail(err, PL_E_NOMEM, "out of memory for the sensor patches of %d elements", N);
        goto out;
    }
    for (int n = 0; n <= N; n++) x.P[n] = (plist){1, {idz(n)}, {1.0}};
    double gbar = p->b * h; /* gamma of a node inside a patch */
    int prev_e = -1, prev_k = -1;
    for (int t = 0; t < ns; t++) {
        int k = sens[t];
        const pl_spvec *g = &s->B[1 + k];
        double *gk = &gam[(size_t)t * (size_t)(N + 1)];
        int a = N + 1, e = -1;
        for (int i = 0; i < g->n; i++) {
            int n = (g->idx[i] - 1) / 3;
            gk[n] = g->val[i];
            if (n < a) a = n;
            if (n > e) e = n;
        }
        if (e <= a || a < prev_e) { /* e <= a cannot happen: a patch touches two nodes */
            st = pl_fail(err, PL_E_INVALID,
                         "patch.%d and patch.%d: two open-circuit sensor patches in one element of %.6g m "
                         "(allowed: sensor patches with an element boundary between them; use more elements)",
                         prev_k + 1, k + 1, h);
            goto out;
        }
        int shared = a == prev_e;
        plist sprev, one;
        for (int n = a; n <= e; n++) {
            one = (plist){1, {idz(n)}, {1.0}};
            if (n == a) {
                if (shared)
                    sprev = pl_comb(gk[a] / gbar, &x.P[a], 0.0, NULL);
                else {
                    x.P[a] = (plist){1, {idz(a)}, {gbar / gk[a]}};
                    sprev = one;
                    info->sum_slot[idz(a)] = 1;
                }
            } else if (n < e) {
                x.P[n] = pl_comb(gbar / gk[n], &one, -gbar / gk[n], &sprev);
                sprev = one;
                info->sum_slot[idz(n)] = 1;
            } else {
                x.P[e] = pl_comb(-gbar / gk[e], &sprev, 0.0, NULL);
                x.elim[e] = 1;
            }
        }
        prev_e = e;
        prev_k = k;
    }

    /* dual vectors w_k = Gamma G^-1 e_k, G = Gamma^T Gamma (ns x ns) */
    for (int t = 0; t < ns; t++) {
        double G[PL_MAX_PATCHES * PL_MAX_PATCHES], y[PL_MAX_PATCHES];
        for (int a = 0; a < ns; a++)
            for (int b = 0; b < ns; b++) {
                double v = 0.0;
                for (int n = 0; n <= N; n++) v += gam[(size_t)a * (N + 1) + n] * gam[(size_t)b * (N + 1) + n];
                G[a + ns * b] = v;
            }
        for (int i = 0; i < ns; i++) y[i] = i == t ? 1.0 : 0.0;
        cholesky_solve(G, ns, y);
        double *wk = &wd[(size_t)t * (N + 1)];
        for (int n = 0; n <= N; n++) {
            double v = 0.0;
            for (int b = 0; b < ns; b++) v += gam[(size_t)b * (N + 1) + n] * y[b];
            wk[n] = v;
        }
    }
    /* voltage rows in the coordinates as assembled: V_k = w_k . (M0 z'' + K z - B u) on the d's */
    for (int t = 0; t < ns && !st; t++) {
        int k = sens[t];
        const double *wk = &wd[(size_t)t * (N + 1)];
        memset(w1, 0, sizeof(double) * (size_t)nz);
        for (int n = 0; n <= N; n++) w1[idz(n)] = wk[n];
        pl_band_gemv(&s->K, w1, w2);
        transform_vec(&x, w2, w3);
        st = pl_sys_compress(&s->volt[k].z, w3, nz, err);
        if (!st && full) {
            pl_band_gemv(&s->M0, w1, w2);
            transform_vec(&x, w2, w3);
            st = pl_sys_compress(&s->volt[k].zdd, w3, nz, err);
        }
        for (int j = 0; j < nu && !st; j++) w2[j] = -pl_spvec_dot(&s->B[j], w1);
        if (!st) st = pl_sys_compress(&s->volt[k].u, w2, nu, err);
    }
    if (st) goto out;

    /* the matrices, loads and outputs in the new coordinates */
    int kn = transformed_width(&x, &s->K, transformed_width(&x, &s->M0, s->k));
    if ((st = pl_band_init(&M0n, nz, kn, err)) || (st = pl_band_init(&Kn, nz, kn, err))) goto out;
    transform_band(&x, &s->M0, &M0n);
    transform_band(&x, &s->K, &Kn);
    if (!s->alg) s->alg = pl_calloc((size_t)nz, 1);
    if (!s->alg) {
        st = pl_fail(err, PL_E_NOMEM, "out of memory for the sensor patches of %d elements", N);
        goto out;
    }
    for (int n = 0; n <= N; n++)
        if (x.elim[n]) {
            PL_BAND_AT(&Kn, idz(n), idz(n)) = 1.0; /* the eliminated slot: 0, decoupled */
            s->alg[idz(n)] = 1;
        }
    for (int j = 0; j < nu && !st; j++) {
        int zero = j >= 1 && j <= np && p->patch[j - 1].role == PL_PATCH_SENSOR; /* not an input */
        st = transform_spvec(&x, &s->B[j], zero, w1, w2, err);
    }
    for (int k = 0; k < s->ny && !st; k++) {
        int zero = k >= 3 && p->patch[k - 3].role == PL_PATCH_SENSOR; /* full FEM: its charge is 0 */
        st = transform_spvec(&x, &s->C[k], zero, w1, w2, err);
    }
    for (int j = 0; j < np && !st; j++)
        if (p->patch[j].role != PL_PATCH_SENSOR) st = transform_spvec(&x, &s->charge[j].z, 0, w1, w2, err);
    if (st) goto out;
    pl_band_free(&s->M0);
    pl_band_free(&s->K);
    s->M0 = M0n;
    s->K = Kn;
    M0n = (pl_band){0};
    Kn = (pl_band){0};
    s->k = kn;
    s->model = info;
    s->model_free = fem_info_free;
    info = NULL;
out:
    pl_band_free(&M0n);
    pl_band_free(&Kn);
    fem_info_free(info);
    pl_free(x.P);
    pl_free(x.elim);
    pl_free(w1);
    return st;
}
