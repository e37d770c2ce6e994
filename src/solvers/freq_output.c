/* Frequency responses of a named output (pl_output): the solver of freq.c applied to each of
 * its rows on q, q' and q''. pl_freqresp takes its output row from s->C; a view of the system
 * with the row appended as one more output reuses it unchanged (the view shares every array of
 * s and is only read). */
#include "system.h"

#include <complex.h>
#include <math.h>
#include <string.h>

/* The z row (dense, nz) of a row on q: z_j = q_j - t_j theta, so g_j = c_i on the dynamic
 * coordinates and g_hub = c_0 + sum t_j g_j. */
static void q_row_to_z(const pl_system *s, const double *c, double *g)
{
    memset(g, 0, sizeof(double) * (size_t)s->nz);
    double hub = c[0];
    for (int i = 0; i < s->nq; i++) {
        int j = s->qz[i];
        if (j == s->hub) continue;
        g[j] = c[i];
        if (s->t) hub += s->t[j] * c[i];
    }
    g[s->hub] = hub;
}

pl_status pl_freqresp_output(const pl_system *s, int input, const pl_output *o, const double *f_hz, int n,
                             double *re, double *im, int *singular, pl_error *err)
{
    if (!s || !o) return pl_fail(err, PL_E_INVALID, "frequency response: no system or no output");
    if (pl_output_system(o) != s)
        return pl_fail(err, PL_E_INVALID, "output '%s': made for another system", pl_output_name(o));
    int index = pl_output_sys_index(o);
    if (index >= 0) return pl_freqresp(s, input, index, f_hz, n, re, im, singular, err);
    if (input < 0 || input >= s->nu)
        return pl_fail(err, PL_E_INVALID, "input = %d: out of range (allowed: 0 to %d)", input, s->nu - 1);
    if (n < 0) return pl_fail(err, PL_E_INVALID, "frequency count = %d: negative", n);
    size_t nn = (size_t)n;
    double *g = pl_dalloc((size_t)s->nz + 2 * nn + 1, err);
    int *sing = pl_calloc(nn + 1, sizeof(int));
    pl_spvec *C = pl_calloc((size_t)s->ny + 1, sizeof *C);
    if (!g || !sing || !C) {
        pl_free(g);
        pl_free(sing);
        pl_free(C);
        return pl_fail(err, PL_E_NOMEM, "output '%s': out of memory for %d frequencies", pl_output_name(o),
                       n);
    }
    double *yr = g + s->nz, *yi = yr + nn;
    const double *du = pl_output_row(o, PL_OUTPUT_U);
    for (int p = 0; p < n; p++) {
        re[p] = du ? du[input] : 0.0;
        im[p] = 0.0;
        if (singular) singular[p] = 0;
    }
    pl_system view = *s;
    memcpy(C, s->C, sizeof *C * (size_t)s->ny);
    view.C = C;
    view.ny = s->ny + 1;
    pl_status st = PL_OK;
    int first = -1;
    for (int k = 0; k < 3 && !st; k++) {
        const double *c = pl_output_row(o, k);
        if (!c) continue;
        q_row_to_z(s, c, g);
        st = pl_spvec_from_dense(&C[s->ny], g, s->nz, err);
        if (!st) st = pl_freqresp(&view, input, s->ny, f_hz, n, yr, yi, sing, err);
        pl_spvec_free(&C[s->ny]);
        for (int p = 0; p < n && !st; p++) {
            double om = 2.0 * PL_PI * f_hz[p];
            double complex y = (yr[p] + I * yi[p]) * (k == 0 ? 1.0 : k == 1 ? I * om : -om * om);
            if (sing[p]) {
                re[p] = im[p] = NAN;
                if (singular) singular[p] = 1;
                if (first < 0) first = p;
            } else if (!(singular && singular[p])) {
                re[p] += creal(y);
                im[p] += cimag(y);
            }
        }
    }
    pl_free(g);
    pl_free(sing);
    pl_free(C);
    if (!st && !singular && first >= 0)
        st = pl_fail(err, PL_E_NUMERIC,
                     "frequency response at f = %.9g Hz: exact undamped resonance (singular system)",
                     f_hz[first]);
    return st;
}
