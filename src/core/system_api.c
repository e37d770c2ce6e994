/* Public face of the common system: accessors, dense copies, products. */
#include "system.h"

#include <math.h>
#include <string.h>

pl_model_kind pl_system_kind(const pl_system *s) { return s->opt.kind; }
int pl_system_size(const pl_system *s) { return s->opt.size; }
int pl_system_ndof(const pl_system *s) { return s->nq; }
int pl_system_ninputs(const pl_system *s) { return s->nu; }
int pl_system_noutputs(const pl_system *s) { return s->ny; }
int pl_system_input_tipforce(const pl_system *s) { return s->nu - 1; }
const pl_params *pl_system_params(const pl_system *s) { return &s->params; }
const pl_model_options *pl_system_options(const pl_system *s) { return &s->opt; }

static int in_range(int i, int n) { return i >= 0 && i < n; }
const char *pl_system_dof_name(const pl_system *s, int i, char buf[PL_NAME_LEN])
{
    if (in_range(i, s->nq)) s->dof_name(s, s->qz[i], buf);
    else buf[0] = '\0';
    return buf;
}
const char *pl_system_dof_unit(const pl_system *s, int i)
{
    return in_range(i, s->nq) ? s->dof_unit(s, s->qz[i]) : "";
}
int pl_system_dof_is_electrical(const pl_system *s, int i)
{
    return in_range(i, s->nq) ? s->dof_elec[s->qz[i]] : 0;
}
const char *pl_system_input_name(const pl_system *s, int j) { return in_range(j, s->nu) ? s->in_name[j] : ""; }
const char *pl_system_input_unit(const pl_system *s, int j) { return in_range(j, s->nu) ? s->in_unit[j] : ""; }
const char *pl_system_output_name(const pl_system *s, int k) { return in_range(k, s->ny) ? s->out_name[k] : ""; }
const char *pl_system_output_unit(const pl_system *s, int k) { return in_range(k, s->ny) ? s->out_unit[k] : ""; }

void pl_system_outputs(const pl_system *s, const double *q, double *y)
{
    /* C acts on z; dynamic z follows from q, condensed entries do not enter the outputs. */
    double th = q[0];
    for (int k = 0; k < s->ny; k++) {
        const pl_spvec *ck = &s->C[k];
        double v = 0.0;
        for (int n = 0; n < ck->n; n++) {
            int j = ck->idx[n], i = pl_sys_q_index(s, j);
            if (i >= 0) v += ck->val[n] * (q[i] - (s->t ? s->t[j] * th : 0.0));
        }
        y[k] = v;
    }
}

/* out = T^-T A T^-1 x for A = M0 or K (condensed), x and out in q. */
static pl_status apply(const pl_system *s, int stiffness, const double *x, double *out, pl_error *err)
{
    double *z = pl_dalloc((size_t)s->nz * 2, err);
    if (!z) return PL_E_NOMEM;
    double *f = z + s->nz;
    pl_sys_q_to_z(s, x, z);
    if (stiffness) {
        pl_sys_condense(s, z, NULL, f);
        pl_sys_force(s, z, NULL, NULL, f, NULL); /* f = -K z */
        for (int i = 0; i < s->nz; i++) f[i] = -f[i];
    } else {
        pl_band_gemv(&s->M0, z, f);
    }
    pl_sys_force_to_q(s, f, out);
    pl_free(z);
    return PL_OK;
}

pl_status pl_system_mass_apply(const pl_system *s, const double *x, double *out, pl_error *err)
{
    return apply(s, 0, x, out, err);
}

pl_status pl_system_stiffness_apply(const pl_system *s, const double *x, double *out, pl_error *err)
{
    return apply(s, 1, x, out, err);
}

pl_status pl_system_dense(const pl_system *s, int max_n, double *M, double *D, double *K,
                          double *B, double *C, pl_error *err)
{
    int n = s->nq, nz = s->nz;
    if (n > max_n)
        return pl_fail(err, PL_E_INVALID,
                       "dense matrices of order %d refused (limit %d): use the sparse second-order form",
                       n, max_n);
    double *x = pl_dalloc((size_t)n + 5 * (size_t)nz, err);
    if (!x) return PL_E_NOMEM;
    double *z = x + n, *f = z + nz, *w = f + nz;
    for (int j = 0; j < n; j++) {
        memset(x, 0, sizeof(double) * (size_t)n);
        x[j] = 1.0;
        double *cols[3] = {M, K, D};
        for (int m = 0; m < 3; m++) {
            if (!cols[m]) continue;
            pl_sys_q_to_z(s, x, z);
            if (m == 0) pl_band_gemv(&s->M0, z, f);
            else if (m == 1) {
                pl_sys_condense(s, z, NULL, w);
                pl_sys_force(s, z, NULL, NULL, f, w);
                for (int i = 0; i < nz; i++) f[i] = -f[i];
            } else { /* D zdot with zdot = T^-1 e_j (z = 0) */
                double *zero = w + 2 * nz;
                memset(zero, 0, sizeof(double) * (size_t)nz);
                pl_sys_force(s, zero, z, NULL, f, w);
                for (int i = 0; i < nz; i++) f[i] = -f[i];
            }
            pl_sys_force_to_q(s, f, &cols[m][(size_t)j * (size_t)n]);
        }
    }
    if (B)
        for (int j = 0; j < s->nu; j++) {
            double *u = pl_dalloc((size_t)s->nu, err);
            if (!u) {
                pl_free(x);
                return PL_E_NOMEM;
            }
            u[j] = 1.0;
            memset(z, 0, sizeof(double) * (size_t)nz);
            pl_sys_condense(s, z, u, w);
            pl_sys_force(s, z, NULL, u, f, w);
            pl_sys_force_to_q(s, f, &B[(size_t)j * (size_t)n]);
            pl_free(u);
        }
    if (C)
        for (int j = 0; j < n; j++) {
            memset(x, 0, sizeof(double) * (size_t)n);
            x[j] = 1.0;
            double *y = w;
            pl_system_outputs(s, x, y);
            for (int k = 0; k < s->ny; k++) C[(size_t)j * (size_t)s->ny + (size_t)k] = y[k];
        }
    pl_free(x);
    return PL_OK;
}

pl_status pl_system_deflection(const pl_system *s, const double *q, double x, double *w,
                               double *curvature, pl_error *err)
{
    if (!(x >= 0.0 && x <= s->params.length))
        return pl_fail(err, PL_E_INVALID, "x = %.17g: outside the beam (allowed: 0 to %.17g m)", x,
                       s->params.length);
    double *z = pl_dalloc(2 * (size_t)s->nz, err);
    if (!z) return PL_E_NOMEM;
    pl_sys_q_to_z(s, q, z);
    pl_sys_z_to_r(s, z, z + s->nz);
    double wv = 0.0, cv = 0.0;
    pl_status st = s->deflection(s, z + s->nz, x, &wv, &cv);
    pl_free(z);
    if (st) return pl_fail(err, st, "deflection at x = %.17g failed", x);
    if (w) *w = wv;
    if (curvature) *curvature = cv;
    return PL_OK;
}

pl_status pl_system_energy(const pl_system *s, const double *q, const double *qdot,
                           const double *u, double *kinetic, double *potential, pl_error *err)
{
    size_t nz = (size_t)s->nz;
    double *z = pl_dalloc(3 * nz, err); /* z, zdot, and one work vector */
    if (!z) return PL_E_NOMEM;
    pl_sys_q_to_z(s, q, z);
    pl_sys_q_to_z(s, qdot, z + nz);
    pl_sys_energy(s, z, z + nz, u, kinetic, potential, z + 2 * nz);
    pl_free(z);
    return PL_OK;
}
