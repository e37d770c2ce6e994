/* The common system: coordinates, condensation, forces, hub term and structured factors. */
#include "system.h"

#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

pl_status pl_sys_alloc(pl_system **out, const pl_params *p, const pl_model_options *o, int nz,
                       int k, int kg, int ny, int with_t, int with_alg, pl_error *err)
{
    *out = NULL;
    pl_system *s = pl_calloc(1, sizeof *s);
    if (!s) return pl_fail(err, PL_E_NOMEM, "out of memory for the system");
    s->params = *p;
    pl_params_derive(p, &s->d);
    s->opt = *o;
    s->nz = nz;
    s->k = k;
    s->hub = 0;
    s->nu = 2 + p->n_patches;
    s->ny = ny;
    int ok = pl_band_init(&s->M0, nz, k, err) == PL_OK && pl_band_init(&s->K, nz, k, err) == PL_OK &&
             pl_band_init(&s->G, nz, kg, err) == PL_OK;
    if (ok) {
        s->B = pl_calloc((size_t)s->nu, sizeof *s->B);
        s->C = pl_calloc((size_t)ny, sizeof *s->C);
        s->t = with_t ? pl_dalloc((size_t)nz, err) : NULL;
        s->alg = with_alg ? pl_calloc((size_t)nz, 1) : NULL;
        s->dof_elec = pl_calloc((size_t)nz, 1);
        s->qz = pl_calloc((size_t)nz, sizeof(int));
        s->in_name = pl_calloc((size_t)s->nu, PL_NAME_LEN);
        s->in_unit = pl_calloc((size_t)s->nu, PL_NAME_LEN);
        s->out_name = pl_calloc((size_t)ny, PL_NAME_LEN);
        s->out_unit = pl_calloc((size_t)ny, PL_NAME_LEN);
        size_t np = (size_t)p->n_patches + 1; /* + 1: never a zero-size allocation */
        s->charge = pl_calloc(np, sizeof *s->charge);
        s->volt = pl_calloc(np, sizeof *s->volt);
        s->cap = pl_calloc(np, sizeof *s->cap);
        ok = s->B && s->C && (!with_t || s->t) && (!with_alg || s->alg) && s->dof_elec && s->qz &&
             s->in_name && s->in_unit && s->out_name && s->out_unit && s->charge && s->volt && s->cap;
    }
    if (!ok) {
        pl_system_free(s);
        return pl_fail(err, PL_E_NOMEM, "out of memory for a system of %d coordinates", nz);
    }
    /* Inputs: torque, one voltage per patch, transverse tip force. */
    strcpy(s->in_name[0], "tau");
    strcpy(s->in_unit[0], "N m");
    for (int j = 1; j <= p->n_patches; j++) {
        snprintf(s->in_name[j], PL_NAME_LEN, "V%d", j);
        strcpy(s->in_unit[j], "V");
    }
    strcpy(s->in_name[s->nu - 1], "F_tip");
    strcpy(s->in_unit[s->nu - 1], "N");
    *out = s;
    return PL_OK;
}

pl_status pl_sys_compress(pl_spvec *v, double *x, int n, pl_error *err)
{
    pl_status st = pl_spvec_from_dense(v, x, n, err);
    memset(x, 0, sizeof(double) * (size_t)n);
    return st;
}

void pl_system_free(pl_system *s)
{
    if (!s) return;
    for (int j = 0; s->B && j < s->nu; j++) pl_spvec_free(&s->B[j]);
    for (int k = 0; s->C && k < s->ny; k++) pl_spvec_free(&s->C[k]);
    for (int j = 0; j < s->params.n_patches; j++) {
        if (s->charge) pl_sys_row_free(&s->charge[j]);
        if (s->volt) pl_sys_row_free(&s->volt[j]);
    }
    if (s->model_free) s->model_free(s->model);
    pl_band_free(&s->M0);
    pl_band_free(&s->K);
    pl_band_free(&s->G);
    pl_bandchol_free(&s->mass_chol);
    pl_bandlu_free(&s->cond_lu);
    pl_bandlu_free(&s->cond_cc);
    pl_bandchol_free(&s->cond_chol);
    void *arrays[] = {s->t, s->alg, s->qz, s->U, s->c, s->B, s->C, s->mass_inv_hub, s->dof_elec,
                      s->in_name, s->in_unit, s->out_name, s->out_unit, s->charge, s->volt, s->cap,
                      s->cond_z};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++) pl_free(arrays[i]);
    pl_free(s);
}

void pl_sys_row_free(pl_sys_row *r)
{
    pl_spvec_free(&r->z);
    pl_spvec_free(&r->zdd);
    pl_spvec_free(&r->u);
}

static int is_alg(const pl_system *s, int i) { return s->alg && s->alg[i]; }

/* The position of j in the increasing list v (n values), which holds it. */
static int find_sorted(const int *v, int n, int j)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        int mid = lo + (hi - lo) / 2;
        if (v[mid] < j) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* Index of z coordinate j among the condensed ones (cond_z is increasing), -1 if dynamic. */
static int cond_index(const pl_system *s, int j) { return is_alg(s, j) ? find_sorted(s->cond_z, s->n_alg, j) : -1; }

/* f = the lower band of A restricted to the z coordinates idx (n, increasing) in their own
 * numbering, half bandwidth f->k (A's half bandwidth k). */
static void fill_sub_band(const pl_band *A, const int *idx, int n, pl_bandchol *f)
{
    for (int a = 0; a < n; a++)
        for (int b = a; b <= a + f->k && b < n; b++)
            PL_BANDCHOL_AT(f, b, a) = idx[b] - idx[a] <= A->k ? PL_BAND_AT(A, idx[b], idx[a]) : 0.0;
}

/* The condensation restricted to the condensed coordinates (pl_sys_condense_fast): K_cc in their
 * own numbering, whose half bandwidth there is that of the nonzero pairs (1 for the FEM's d's
 * against 5 in z), by band Cholesky, or by band LU when not positive definite. Solving
 * K_cc z_c = b_c - K_cd z_d is what the solve with cond_lu does, with a band of n_alg unknowns
 * instead of nz. */
static pl_status condense_setup(pl_system *s, pl_error *err)
{
    int nz = s->nz, k = s->k, na = s->n_alg, ka = 0;
    s->cond_z = pl_calloc((size_t)na, sizeof(int));
    if (!s->cond_z) return pl_fail(err, PL_E_NOMEM, "out of memory for the condensation of %d coordinates", na);
    for (int i = 0, a = 0; i < nz; i++)
        if (is_alg(s, i)) s->cond_z[a++] = i;
    for (int a = 0; a < na; a++)
        for (int j = s->cond_z[a] + 1; j <= s->cond_z[a] + k && j < nz; j++)
            if (PL_BAND_AT(&s->K, j, s->cond_z[a]) != 0.0 && is_alg(s, j)) {
                int d = cond_index(s, j) - a;
                if (d > ka) ka = d;
            }
    pl_status st = pl_bandchol_init(&s->cond_chol, na, ka, err);
    if (st) return st;
    fill_sub_band(&s->K, s->cond_z, na, &s->cond_chol);
    if (pl_bandchol_factor(&s->cond_chol, NULL) == PL_OK) return PL_OK; /* K, hence K_cc, symmetric */
    pl_bandchol_free(&s->cond_chol);
    s->cond_lu_used = 1;
    st = pl_bandlu_init(&s->cond_cc, na, ka, err);
    if (st) return st;
    memset(s->cond_cc.ab, 0, sizeof(double) * (size_t)(3 * ka + 1) * (size_t)na);
    for (int a = 0; a < na; a++)
        for (int b = a - ka < 0 ? 0 : a - ka; b <= a + ka && b < na; b++)
            if (abs(s->cond_z[b] - s->cond_z[a]) <= k)
                PL_BANDLU_AT(&s->cond_cc, a, b) = PL_BAND_AT(&s->K, s->cond_z[a], s->cond_z[b]);
    if (pl_bandlu_factor(&s->cond_cc, err))
        return pl_fail(err, PL_E_NUMERIC, "the electrical stiffness K^E is singular");
    return PL_OK;
}

pl_status pl_sys_finish(pl_system *s, pl_error *err)
{
    int nz = s->nz, k = s->k;
    s->nq = 0;
    s->n_alg = 0;
    for (int i = 0; i < nz; i++) {
        if (is_alg(s, i)) s->n_alg++;
        else s->qz[s->nq++] = i;
    }
    /* M0 on the dynamic coordinates in their own numbering q: the condensed rows and columns
     * (zero mass) dropped, which narrows the band too (the reduced FEM's 5 in z to 3 in q) */
    int nq = s->nq, km = 0;
    for (int a = 0; a < nq; a++)
        for (int b = a + 1; b < nq && s->qz[b] - s->qz[a] <= k; b++)
            if (PL_BAND_AT(&s->M0, s->qz[b], s->qz[a]) != 0.0 && b - a > km) km = b - a;
    pl_status st = pl_bandchol_init(&s->mass_chol, nq, km, err);
    if (st) return st;
    fill_sub_band(&s->M0, s->qz, nq, &s->mass_chol);
    st = pl_bandchol_factor(&s->mass_chol, err);
    if (st) return pl_fail(err, PL_E_NUMERIC, "the mass matrix is not positive definite: %s", err ? err->message : "");
    s->mass_inv_hub = pl_dalloc((size_t)nz, err);
    if (!s->mass_inv_hub) return PL_E_NOMEM;
    if (s->n_alg > 0) {
        st = pl_bandlu_init(&s->cond_lu, nz, k, err);
        if (st) return st;
        for (int j = 0; j < nz; j++)
            for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < nz; i++)
                PL_BANDLU_AT(&s->cond_lu, i, j) =
                    is_alg(s, i) ? PL_BAND_AT(&s->K, i, j) : (i == j ? 1.0 : 0.0);
        st = pl_bandlu_factor(&s->cond_lu, err);
        if (st) return pl_fail(err, PL_E_NUMERIC, "the electrical stiffness K^E is singular");
        st = condense_setup(s, err);
        if (st) return st;
    }
    s->mass_inv_hub[s->hub] = 1.0;
    pl_sys_mass_solve(s, 0.0, s->mass_inv_hub);
    return PL_OK;
}

/* ---- coordinates ---------------------------------------------------------------------- */

void pl_sys_q_to_z(const pl_system *s, const double *q, double *z)
{
    memset(z, 0, sizeof(double) * (size_t)s->nz);
    double th = q[0]; /* the hub is q[0] and z[0] */
    for (int i = 0; i < s->nq; i++) {
        int j = s->qz[i];
        z[j] = q[i] - (s->t ? s->t[j] * th : 0.0);
    }
}

void pl_sys_z_to_r(const pl_system *s, const double *z, double *r)
{
    double th = z[s->hub];
    for (int j = 0; j < s->nz; j++) r[j] = z[j] + (s->t ? s->t[j] * th : 0.0);
}

void pl_sys_z_to_q(const pl_system *s, const double *z, double *q)
{
    double th = z[s->hub];
    for (int i = 0; i < s->nq; i++) {
        int j = s->qz[i];
        q[i] = z[j] + (s->t ? s->t[j] * th : 0.0);
    }
}

void pl_sys_force_to_q(const pl_system *s, const double *f, double *out_q)
{
    double tf = 0.0;
    if (s->t)
        for (int j = 0; j < s->nz; j++) tf += s->t[j] * f[j];
    for (int i = 0; i < s->nq; i++) out_q[i] = f[s->qz[i]];
    out_q[0] -= tf; /* (T^-T f)_hub = f_hub - t.f */
}

int pl_sys_q_index(const pl_system *s, int j)
{
    if (!s->alg) return j; /* no condensed coordinates: q is z */
    if (s->alg[j]) return -1;
    return find_sorted(s->qz, s->nq, j); /* qz is increasing */
}

double pl_sys_output_dot_q(const pl_system *s, int k, const double *x)
{
    const pl_spvec *c = &s->C[k];
    double v = 0.0;
    for (int n = 0; n < c->n; n++) {
        int i = pl_sys_q_index(s, c->idx[n]);
        if (i >= 0) v += c->val[n] * x[i];
    }
    return v;
}

/* ---- forces --------------------------------------------------------------------------- */

void pl_sys_condense(const pl_system *s, double *z, const double *u, double *work)
{
    if (s->n_alg == 0) return;
    for (int i = 0; i < s->nz; i++) work[i] = is_alg(s, i) ? 0.0 : z[i];
    for (int j = 0; u && j < s->nu; j++) { /* condensed rows: (B u)_i, summed over j in order */
        const pl_spvec *b = &s->B[j];
        for (int n = 0; n < b->n; n++)
            if (is_alg(s, b->idx[n])) work[b->idx[n]] += b->val[n] * u[j];
    }
    pl_bandlu_solve(&s->cond_lu, work, 1);
    for (int i = 0; i < s->nz; i++)
        if (is_alg(s, i)) z[i] = work[i];
}

void pl_sys_condense_fast(const pl_system *s, double *z, const double *u, double *work)
{
    int na = s->n_alg, k = s->k, nz = s->nz, ld = k + 1;
    if (na == 0) return;
    const double *kb = s->K.a;
    for (int a = 0; a < na; a++) z[s->cond_z[a]] = 0.0;
    for (int a = 0; a < na; a++) { /* -K_cd z_d: row i of K, the condensed entries of z being 0 */
        int i = s->cond_z[a], lo = i - k < 0 ? 0 : i - k, hi = i + k >= nz ? nz - 1 : i + k;
        double v = 0.0;
        for (int j = lo; j < i; j++) v -= kb[(size_t)ld * (size_t)j + (size_t)(i - j)] * z[j];
        for (int j = i + 1; j <= hi; j++) v -= kb[(size_t)ld * (size_t)i + (size_t)(j - i)] * z[j];
        work[a] = v;
    }
    for (int j = 0; u && j < s->nu; j++) { /* + (B u)_c */
        const pl_spvec *b = &s->B[j];
        for (int n = 0; n < b->n; n++)
            if (is_alg(s, b->idx[n])) work[cond_index(s, b->idx[n])] += b->val[n] * u[j];
    }
    if (s->cond_lu_used) pl_bandlu_solve(&s->cond_cc, work, 1);
    else pl_bandchol_solve(&s->cond_chol, work, 1);
    for (int a = 0; a < na; a++) z[s->cond_z[a]] = work[a];
}

void pl_sys_force(const pl_system *s, const double *z, const double *zdot, const double *u,
                  double *f, double *work)
{
    int nz = s->nz;
    pl_band_gemv(&s->K, z, f);
    for (int i = 0; i < nz; i++) f[i] = -f[i];
    if (zdot && s->beta_K != 0.0) { /* -beta_K K_red zdot: condense the rates with u = 0 */
        double *zc = work + nz;
        memcpy(zc, zdot, sizeof(double) * (size_t)nz);
        pl_sys_condense(s, zc, NULL, work);
        pl_band_gemv(&s->K, zc, work);
        for (int i = 0; i < nz; i++) f[i] -= s->beta_K * work[i];
    }
    if (zdot && s->alpha_M != 0.0) /* -alpha_M M0 zdot on the dynamic rows and columns */
        for (int i = 0; i < nz; i++) {
            if (is_alg(s, i)) continue;
            double a = 0.0;
            for (int j = i - s->k < 0 ? 0 : i - s->k; j <= i + s->k && j < nz; j++)
                if (!is_alg(s, j)) a += PL_BAND_AT(&s->M0, i, j) * zdot[j];
            f[i] -= s->alpha_M * a;
        }
    if (zdot && s->nr > 0) { /* modal damping: f -= U diag(c) U^T zdot */
        for (int r = 0; r < s->nr; r++) {
            const double *ur = &s->U[(size_t)r * (size_t)nz];
            double a = 0.0;
            for (int i = 0; i < nz; i++) a += ur[i] * zdot[i];
            a *= s->c[r];
            for (int i = 0; i < nz; i++) f[i] -= a * ur[i];
        }
    }
    if (u) { /* + B u by columns. A dense column also added 0 u_j to every other row, which turns
              * -0 into +0 (u_j > 0) or NaN (u_j not finite): z0 does that once, as the sum of
              * those zeros, so f stays bitwise that of the dense product. */
        double z0 = -0.0;
        for (int j = 0; j < s->nu; j++)
            if (u[j] != 0.0) {
                pl_spvec_axpy(&s->B[j], u[j], f);
                z0 += 0.0 * u[j];
            }
        if (!(z0 == 0.0 && signbit(z0)))
            for (int i = 0; i < nz; i++) f[i] += z0;
    }
    for (int a = 0; a < s->n_alg; a++) f[s->cond_z[a]] = 0.0;
}

void pl_sys_hub_terms(const pl_system *s, const double *z, const double *zdot, double *phi,
                      double *psi, double *work)
{
    double *r = work, *rd = work + s->nz;
    pl_sys_z_to_r(s, z, r);
    *phi = pl_band_dot(&s->G, r, r);
    if (psi) {
        pl_sys_z_to_r(s, zdot, rd);
        *psi = pl_band_dot(&s->G, r, rd);
    }
}

void pl_sys_energy(const pl_system *s, double *z, const double *zdot, const double *u,
                   double *kinetic, double *potential, double *work)
{
    pl_sys_condense(s, z, u, work);
    double phi;
    pl_sys_hub_terms(s, z, NULL, &phi, NULL, work);
    double om = zdot[s->hub];
    /* kinetic: 1/2 zdot^T M0 zdot + 1/2 phi theta'^2 (eq. 69); potential: 1/2 z^T K z (eq. 72) */
    *kinetic = 0.5 * pl_band_dot(&s->M0, zdot, zdot) + 0.5 * phi * om * om;
    *potential = 0.5 * pl_band_dot(&s->K, z, z);
}

void pl_sys_add_gyroscopic(const pl_system *s, const double *z, const double *zdot, double *f,
                           double *work)
{
    double phi;
    pl_sys_add_gyroscopic_phi(s, z, zdot, f, &phi, work);
}

void pl_sys_add_gyroscopic_phi(const pl_system *s, const double *z, const double *zdot, double *f,
                               double *phi, double *work)
{
    int nz = s->nz;
    double *r = work, *rd = work + nz, *gr = work + 2 * nz;
    pl_sys_z_to_r(s, z, r);
    pl_sys_z_to_r(s, zdot, rd);
    pl_band_gemv(&s->G, r, gr); /* G r */
    double psi = 0.0, ph = 0.0;
    for (int i = 0; i < nz; i++) {
        psi += rd[i] * gr[i];
        ph += r[i] * gr[i];
    }
    *phi = ph;
    double w = zdot[s->hub];
    /* In r: g_theta = 2 theta' (r^T G r'), g_r = -theta'^2 G r; in z: g_z = T^T g_r. */
    double g_hub = 2.0 * w * psi, tg = 0.0;
    for (int i = 0; i < nz; i++) {
        double gi = -w * w * gr[i];
        f[i] -= gi;
        if (s->t) tg += s->t[i] * gi;
    }
    f[s->hub] -= g_hub + tg;
    for (int a = 0; a < s->n_alg; a++) f[s->cond_z[a]] = 0.0;
}

void pl_sys_mass_solve(const pl_system *s, double phi, double *f)
{
    if (s->n_alg > 0) { /* gather the dynamic rows in place (qz[i] >= i, increasing) */
        for (int i = 0; i < s->nq; i++) f[i] = f[s->qz[i]];
        pl_bandchol_solve(&s->mass_chol, f, 1);
        for (int i = s->nq - 1; i >= 0; i--) f[s->qz[i]] = f[i];
        for (int a = 0; a < s->n_alg; a++) f[s->cond_z[a]] = 0.0;
    } else {
        pl_bandchol_solve(&s->mass_chol, f, 1);
    }
    if (phi != 0.0) { /* Sherman-Morrison for M0 + phi e e^T */
        const double *m = s->mass_inv_hub;
        double c = phi * f[s->hub] / (1.0 + phi * m[s->hub]);
        for (int i = 0; i < s->nz; i++) f[i] -= c * m[i];
    }
}

/* ---- structured factors --------------------------------------------------------------- */

pl_status pl_sys_factor(const pl_system *s, pl_bandlu *lu, double alpha, double beta,
                        double gamma, double phi, const double *scale, pl_error *err)
{
    int nz = s->nz, k = s->k;
    if (lu->ab == NULL || lu->n != nz || lu->k != k) {
        pl_bandlu_free(lu);
        pl_status st = pl_bandlu_init(lu, nz, k, err);
        if (st) return st;
    }
    double g = gamma + beta * s->beta_K, am = alpha + beta * s->alpha_M;
    for (int j = 0; j < nz; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < nz; i++) {
            double v;
            if (is_alg(s, i)) v = g != 0.0 ? PL_BAND_AT(&s->K, i, j) : (i == j ? 1.0 : 0.0);
            else if (is_alg(s, j)) v = g * PL_BAND_AT(&s->K, i, j);
            else v = am * PL_BAND_AT(&s->M0, i, j) + g * PL_BAND_AT(&s->K, i, j);
            if (scale) v *= scale[i] * scale[j];
            PL_BANDLU_AT(lu, i, j) = v;
        }
    PL_BANDLU_AT(lu, s->hub, s->hub) += alpha * phi * (scale ? scale[s->hub] * scale[s->hub] : 1.0);
    return pl_bandlu_factor(lu, err);
}

pl_status pl_sys_factor_spd(const pl_system *s, pl_bandchol *f, double alpha, double beta,
                            double gamma, double phi, pl_error *err)
{
    int nz = s->nz, k = s->k;
    if (f->ab == NULL || f->n != nz || f->k != k) {
        pl_bandchol_free(f);
        pl_status st = pl_bandchol_init(f, nz, k, err);
        if (st) return st;
    }
    double g = gamma + beta * s->beta_K, am = alpha + beta * s->alpha_M;
    for (int j = 0; j < nz; j++)
        for (int i = j; i <= j + k && i < nz; i++) {
            double v;
            if (is_alg(s, i) || is_alg(s, j)) v = g != 0.0 ? g * PL_BAND_AT(&s->K, i, j) : (i == j ? 1.0 : 0.0);
            else v = am * PL_BAND_AT(&s->M0, i, j) + g * PL_BAND_AT(&s->K, i, j);
            PL_BANDCHOL_AT(f, i, j) = v;
        }
    PL_BANDCHOL_AT(f, s->hub, s->hub) += alpha * phi;
    return pl_bandchol_factor(f, err);
}

pl_status pl_sys_zfactor(const pl_system *s, pl_zbandlu *lu, double complex alpha,
                         double complex beta, double complex gamma, const double *scale,
                         pl_error *err)
{
    int nz = s->nz, k = s->k;
    if (lu->ab == NULL || lu->n != nz || lu->k != k) {
        pl_zbandlu_free(lu);
        pl_status st = pl_zbandlu_init(lu, nz, k, err);
        if (st) return st;
    }
    double complex g = gamma + beta * s->beta_K, am = alpha + beta * s->alpha_M;
    for (int j = 0; j < nz; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < nz; i++) {
            double complex v;
            if (is_alg(s, j)) v = PL_BAND_AT(&s->K, i, j);
            else if (is_alg(s, i)) v = g * PL_BAND_AT(&s->K, i, j);
            else v = am * PL_BAND_AT(&s->M0, i, j) + g * PL_BAND_AT(&s->K, i, j);
            if (scale) v *= scale[i] * scale[j];
            lu->ab[(size_t)(2 * k + i - j) + (size_t)(3 * k + 1) * (size_t)j] = v;
        }
    return pl_zbandlu_factor(lu, err);
}
