/* Plant signals as rows on the state x = [q; q'] (what a controller measures): outputs, their
 * rates, coordinates, and the strain sensor of a patch (the slope difference across it). */
#include "control_io.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void pl_ctl_output_row(const pl_system *s, int k, double *row)
{
    /* as pl_system_outputs: C acts on z, z_j = q_i - t_j theta for the dynamic j = qz[i] */
    memset(row, 0, sizeof(double) * (size_t)s->nq);
    const pl_spvec *c = &s->C[k];
    for (int n = 0; n < c->n; n++) {
        int j = c->idx[n], i = pl_sys_q_index(s, j);
        if (i < 0) continue;
        row[i] += c->val[n];
        if (s->t) row[0] -= c->val[n] * s->t[j];
    }
}

/* FEM (cubic Hermite elements of length h = L/N): w'(x) from w and w'' at two points of the
 * element e (1-based) holding x, exact for the element's cubic: with d = xb - xa,
 * w''' = (c_b - c_a)/d, w'(xa) = (w_b - w_a)/d - c_a d/2 - w''' d^2/6. */
static double fem_slope(const pl_system *s, const double *r, double x, int e, double h)
{
    double x0 = (e - 1) * h, xa = x0 + 0.25 * h, xb = x0 + 0.75 * h, d = xb - xa;
    double wa = 0.0, ca = 0.0, wb = 0.0, cb = 0.0;
    s->deflection(s, r, xa, &wa, &ca);
    s->deflection(s, r, xb, &wb, &cb);
    double w3 = (cb - ca) / d, sa = (wb - wa) / d - ca * d / 2.0 - w3 * d * d / 6.0, u = x - xa;
    return sa + ca * u + w3 * u * u / 2.0;
}

static int fem_element(double x, double h, int N)
{
    int e = (int)(x / h) + 1;
    return e < 1 ? 1 : e > N ? N : e;
}

#define SLOPE_GAUSS 16 /* Gauss-Legendre points per panel (AMM: smooth curvature) */

/* w'(xe) - w'(xs) of the configuration r: FEM from the element cubics at both ends, otherwise
 * the integral of the curvature over [xs, xe] (Gauss-Legendre on panels of at most one
 * wavelength of the highest mode: mode n has about n/2 wavelengths over L). */
static double slope_difference(const pl_system *s, const double *r, double xs, double xe, const double *gx,
                               const double *gw, int panels)
{
    if (s->opt.kind == PL_MODEL_FEM || s->opt.kind == PL_MODEL_FEM_FULL) {
        int N = s->opt.size;
        double h = s->params.length / N;
        return fem_slope(s, r, xe, fem_element(xe, h, N), h) - fem_slope(s, r, xs, fem_element(xs, h, N), h);
    }
    double sum = 0.0, len = (xe - xs) / panels;
    for (int p = 0; p < panels; p++) {
        double a = xs + p * len, part = 0.0;
        for (int g = 0; g < SLOPE_GAUSS; g++) {
            double w = 0.0, c = 0.0;
            s->deflection(s, r, a + 0.5 * len * (gx[g] + 1.0), &w, &c);
            part += gw[g] * c;
        }
        sum += 0.5 * len * part;
    }
    return sum;
}

pl_status pl_ctl_patch_slope_row(const pl_system *s, int k, double *row, pl_error *err)
{
    if (k < 0 || k >= s->params.n_patches)
        return pl_fail(err, PL_E_INVALID, "patch %d: out of range (allowed: 1 to %d)", k + 1,
                       s->params.n_patches);
    double *r = pl_dalloc((size_t)s->nz, err);
    if (!r) return PL_E_NOMEM;
    double gx[SLOPE_GAUSS], gw[SLOPE_GAUSS];
    pl_gauss_legendre(SLOPE_GAUSS, gx, gw);
    double xs = s->params.patch[k].x_start, xe = s->params.patch[k].x_end;
    int panels = 1 + (int)ceil(0.5 * s->opt.size * (xe - xs) / s->params.length);
    /* the functional is linear in r, and q_i is the entry qz[i] of r (the paper's coordinates) */
    for (int i = 0; i < s->nq; i++) {
        r[s->qz[i]] = 1.0;
        row[i] = slope_difference(s, r, xs, xe, gx, gw, panels);
        r[s->qz[i]] = 0.0;
    }
    pl_free(r);
    return PL_OK;
}

const char *pl_ctl_state_name(const pl_system *s, int j, char buf[PL_CTL_NAME])
{
    char base[PL_NAME_LEN];
    pl_system_dof_name(s, j % s->nq, base);
    snprintf(buf, PL_CTL_NAME, "%s%s", base, j >= s->nq ? "_dot" : "");
    return buf;
}

int pl_ctl_signal_row(const pl_system *s, const char *name, double *row)
{
    int nq = s->nq;
    size_t len = strlen(name);
    int rate = len > 4 && !strcmp(name + len - 4, "_dot");
    memset(row, 0, sizeof(double) * 2 * (size_t)nq);
    for (int k = 0; k < s->ny; k++) {
        const char *o = s->out_name[k];
        size_t ol = strlen(o);
        if (!strcmp(o, name) || (rate && ol == len - 4 && !strncmp(o, name, ol))) {
            pl_ctl_output_row(s, k, row + (strcmp(o, name) ? nq : 0));
            return 1;
        }
    }
    char buf[PL_CTL_NAME];
    for (int j = 0; j < 2 * nq; j++)
        if (!strcmp(pl_ctl_state_name(s, j, buf), name)) {
            row[j] = 1.0;
            return 1;
        }
    return 0;
}

int pl_ctl_input_index(const pl_system *s, const char *name)
{
    for (int j = 0; j < s->nu; j++)
        if (!strcmp(s->in_name[j], name)) return j;
    return -1;
}

pl_status pl_ctl_measurement_row(const pl_system *s, const char *name, double *row, pl_error *err)
{
    if (pl_ctl_signal_row(s, name, row)) return PL_OK;
    pl_output *o = NULL;
    pl_status st = pl_output_parse(s, name, &o, err);
    if (st) return st;
    const double *rq = pl_output_row(o, PL_OUTPUT_Q), *rv = pl_output_row(o, PL_OUTPUT_QDOT);
    int accel = pl_output_row(o, PL_OUTPUT_QDDOT) != NULL, input = pl_output_row(o, PL_OUTPUT_U) != NULL;
    int nq = s->nq;
    for (int i = 0; i < nq; i++) {
        row[i] = rq ? rq[i] : 0.0;
        row[nq + i] = rv ? rv[i] : 0.0;
    }
    pl_output_free(o);
    if (accel || input)
        return pl_fail(err, PL_E_INVALID,
                       "output '%s': depends on %s (allowed: a signal of the state x = [q; q'] alone)", name,
                       accel ? "the acceleration q''" : "the inputs u (a feedthrough)");
    return PL_OK;
}
