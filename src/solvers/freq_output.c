/* Named outputs (pl_output) in the frequency domain: their responses (one pair, or the whole
 * input-by-output matrix from one factorization per frequency) and the transmission zeros of a
 * channel. pl_freqresp, pl_freqresp_mimo and pl_zeros take their output rows from s->C; a view
 * of the system with the named outputs' rows on q appended as more outputs reuses them
 * unchanged (the view shares every other array of s and is only read). A row on q' or q''
 * contributes its response on q times j omega or -omega^2; a feedthrough d adds d_j. */
#include "poles.h"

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

/* s with room for `extra` more output rows, named as they are added. */
typedef struct out_view {
    pl_system v;
    pl_spvec *C;
    char (*name)[PL_NAME_LEN], (*unit)[PL_NAME_LEN];
    double *g; /* nz */
} out_view;

static void view_close(out_view *w)
{
    pl_free(w->C);
    pl_free(w->name);
    pl_free(w->unit);
    pl_free(w->g);
    memset(w, 0, sizeof *w);
}

static pl_status view_open(const pl_system *s, int extra, out_view *w, pl_error *err)
{
    memset(w, 0, sizeof *w);
    size_t ny = (size_t)s->ny + (size_t)extra + 1;
    w->C = pl_calloc(ny, sizeof *w->C);
    w->name = pl_calloc(ny, sizeof *w->name);
    w->unit = pl_calloc(ny, sizeof *w->unit);
    w->g = pl_dalloc((size_t)s->nz, err);
    if (!w->C || !w->name || !w->unit || !w->g) {
        view_close(w);
        return pl_fail(err, PL_E_NOMEM, "named outputs: out of memory for %d rows", extra);
    }
    w->v = *s;
    memcpy(w->C, s->C, sizeof *w->C * (size_t)s->ny);
    memcpy(w->name, s->out_name, sizeof *w->name * (size_t)s->ny);
    memcpy(w->unit, s->out_unit, sizeof *w->unit * (size_t)s->ny);
    w->v.C = w->C;
    w->v.out_name = w->name;
    w->v.out_unit = w->unit;
    return PL_OK;
}

/* Appends the row c on q as output w->v.ny (named after o); returns its index, or -1. */
static int view_add(out_view *w, const pl_system *s, const double *c, const pl_output *o, pl_error *err)
{
    int k = w->v.ny;
    q_row_to_z(s, c, w->g);
    if (pl_spvec_from_dense(&w->C[k], w->g, s->nz, err)) return -1;
    snprintf(w->name[k], PL_NAME_LEN, "%s", pl_output_name(o));
    snprintf(w->unit[k], PL_NAME_LEN, "%s", pl_output_unit(o));
    w->v.ny = k + 1;
    return k;
}

/* Frees the rows view_add made (those past the system's own). */
static void view_free_rows(out_view *w, const pl_system *s)
{
    for (int k = s->ny; k < w->v.ny; k++) pl_spvec_free(&w->C[k]);
    w->v.ny = s->ny;
}

static pl_status check_output(const pl_system *s, const pl_output *o, pl_error *err)
{
    if (!o) return pl_fail(err, PL_E_INVALID, "frequency response: no output");
    if (pl_output_system(o) != s)
        return pl_fail(err, PL_E_INVALID, "output '%s': made for another system", pl_output_name(o));
    return PL_OK;
}

pl_status pl_freqresp_mimo_output(const pl_system *s, const int *inputs, int ni, const pl_output *const *outputs,
                                  int no, const double *f_hz, int n, double *re, double *im, int *singular,
                                  pl_error *err)
{
    if (!s) return pl_fail(err, PL_E_INVALID, "frequency response: no system");
    if (!outputs || no < 1)
        return pl_fail(err, PL_E_INVALID, "frequency response: output count = %d: no outputs (allowed: 1 or more)",
                       outputs ? no : 0);
    if (!inputs || ni < 1)
        return pl_fail(err, PL_E_INVALID, "frequency response: input count = %d: no inputs (allowed: 1 or more)",
                       inputs ? ni : 0);
    if (!f_hz || !re || !im || n < 1)
        return pl_fail(err, PL_E_INVALID, "frequency response: frequency count = %d or an array NULL", n);
    pl_status st = PL_OK;
    for (int k = 0; k < no && !st; k++) st = check_output(s, outputs[k], err);
    if (st) return st;
    /* the rows solved for: the system's own output of an output that is one, else its rows */
    int *rows = pl_calloc(4 * (size_t)no + 1, sizeof(int)), nr = 0;
    out_view w;
    if (!rows) return pl_fail(err, PL_E_NOMEM, "frequency response: out of memory for %d outputs", no);
    if ((st = view_open(s, 3 * no, &w, err)) != PL_OK) {
        pl_free(rows);
        return st;
    }
    for (int k = 0; k < no && !st; k++) {
        int sys = pl_output_sys_index(outputs[k]);
        for (int r = 0; r < 3; r++) {
            const double *c = sys >= 0 ? NULL : pl_output_row(outputs[k], r);
            int at = (4 * k) + r;
            rows[at] = -1;
            if (sys >= 0 && r == 0) rows[at] = nr++;
            else if (c) rows[at] = nr++;
        }
    }
    int *idx = pl_calloc((size_t)nr + 1, sizeof(int));
    size_t m = (size_t)n * (size_t)nr * (size_t)ni;
    double *yr = pl_dalloc(2 * m + 1, err), *yi = yr ? yr + m : NULL;
    if (!idx || !yr) st = pl_fail(err, PL_E_NOMEM, "frequency response: out of memory for %d rows at %d points", nr, n);
    for (int k = 0; k < no && !st; k++) {
        int sys = pl_output_sys_index(outputs[k]);
        for (int r = 0; r < 3 && !st; r++) {
            int at = rows[4 * k + r];
            if (at < 0) continue;
            if (sys >= 0) idx[at] = sys;
            else if ((idx[at] = view_add(&w, s, pl_output_row(outputs[k], r), outputs[k], err)) < 0) st = PL_E_NOMEM;
        }
    }
    int *sing = pl_calloc((size_t)n, sizeof(int)), first = -1;
    if (!st && !sing) st = pl_fail(err, PL_E_NOMEM, "frequency response: out of memory for %d points", n);
    if (!st) st = pl_freqresp_mimo(&w.v, inputs, ni, idx, nr, f_hz, n, yr, yi, sing, err);
    pl_free(sing);
    if (st) goto done;
    for (int p = 0; p < n; p++) {
        int any = 0;
        double om = 2.0 * PL_PI * f_hz[p];
        for (int k = 0; k < no; k++) {
            const double *du = pl_output_row(outputs[k], PL_OUTPUT_U);
            int sys = pl_output_sys_index(outputs[k]);
            for (int j = 0; j < ni; j++) {
                size_t at = ((size_t)p * (size_t)no + (size_t)k) * (size_t)ni + (size_t)j;
                double vr = sys < 0 && du ? du[inputs[j]] : 0.0, vi = 0.0;
                int sing = 0;
                for (int r = 0; r < 3; r++) {
                    int row = rows[4 * k + r];
                    if (row < 0) continue;
                    size_t y = ((size_t)p * (size_t)nr + (size_t)row) * (size_t)ni + (size_t)j;
                    if (isnan(yr[y]) || isnan(yi[y])) {
                        sing = 1;
                        continue;
                    }
                    if (sys >= 0) {
                        vr = yr[y];
                        vi = yi[y];
                        continue;
                    }
                    double complex v = (yr[y] + I * yi[y]) * (r == 0 ? 1.0 : r == 1 ? I * om : -om * om);
                    vr += creal(v);
                    vi += cimag(v);
                }
                re[at] = sing ? NAN : vr;
                im[at] = sing ? NAN : vi;
                any |= sing;
            }
        }
        if (singular) singular[p] = any;
        if (any && first < 0) first = p;
    }
    if (!singular && first >= 0)
        st = pl_fail(err, PL_E_NUMERIC, "frequency response at f = %.9g Hz: exact undamped resonance (singular system)",
                     f_hz[first]);
done:
    view_free_rows(&w, s);
    view_close(&w);
    pl_free(rows);
    pl_free(idx);
    pl_free(yr);
    return st;
}

pl_status pl_freqresp_output(const pl_system *s, int input, const pl_output *o, const double *f_hz, int n,
                             double *re, double *im, int *singular, pl_error *err)
{
    if (!s || !o) return pl_fail(err, PL_E_INVALID, "frequency response: no system or no output");
    pl_status st = check_output(s, o, err);
    if (st) return st;
    if (input < 0 || input >= s->nu)
        return pl_fail(err, PL_E_INVALID, "input = %d: out of range (allowed: 0 to %d)", input, s->nu - 1);
    if (n < 0) return pl_fail(err, PL_E_INVALID, "frequency count = %d: negative", n);
    if (n == 0) return PL_OK;
    return pl_freqresp_mimo_output(s, &input, 1, &o, 1, f_hz, n, re, im, singular, err);
}

pl_status pl_zeros_output(const pl_system *s, int input, const pl_output *o, pl_zero_result *out, pl_error *err)
{
    if (!out) return pl_fail(err, PL_E_INVALID, "zeros: no result to fill (out is NULL)");
    memset(out, 0, sizeof *out);
    if (!s) return pl_fail(err, PL_E_INVALID, "zeros: no system");
    pl_status st = check_output(s, o, err);
    if (st) return st;
    if (input < 0 || input >= s->nu)
        return pl_fail(err, PL_E_INVALID, "zeros: input = %d: out of range (allowed: 0 to %d)", input, s->nu - 1);
    int sys = pl_output_sys_index(o);
    if (sys >= 0) return pl_zeros(s, input, sys, out, err);
    const double *du = pl_output_row(o, PL_OUTPUT_U);
    double d = du ? du[input] : 0.0;
    int which = -1;
    for (int r = 0; r < 3; r++)
        if (pl_output_row(o, r)) {
            if (which >= 0)
                return pl_fail(err, PL_E_INVALID,
                               "zeros: output '%s' mixes position, rate and acceleration rows (not supported)",
                               pl_output_name(o));
            which = r;
        }
    if (which < 0)
        return pl_fail(err, PL_E_INVALID, "zeros: output '%s' is identically zero (no zeros defined)", pl_output_name(o));
    if (d != 0.0 && which > 0)
        return pl_fail(err, PL_E_INVALID,
                       "zeros: output '%s' has a rate or acceleration row and a feedthrough from input %s (not "
                       "supported)", pl_output_name(o), pl_system_input_name(s, input));
    out_view w;
    if ((st = view_open(s, 1, &w, err)) != PL_OK) return st;
    int k = view_add(&w, s, pl_output_row(o, which), o, err);
    pl_zero_result z = {0};
    st = k < 0 ? PL_E_NOMEM : pl_zeros_feedthrough(&w.v, input, k, d, &z, err);
    view_free_rows(&w, s);
    view_close(&w);
    if (st) return st;
    if (which == 0) {
        *out = z;
        return PL_OK;
    }
    /* y = s^which times the position row's response: `which` more zeros at the origin (first in
     * the order of pl_zeros: smallest |im|, then re descending) */
    int count = z.count + which;
    double *v = pl_dalloc(2 * (size_t)count, err);
    if (!v) {
        pl_zero_result_free(&z);
        return pl_fail(err, PL_E_NOMEM, "zeros: out of memory for %d zeros", count);
    }
    int at = 0, i = 0;
    while (i < z.count && z.im[i] == 0.0 && z.re[i] > 0.0) { /* real zeros right of 0 first */
        v[at] = z.re[i];
        v[count + at++] = 0.0;
        i++;
    }
    for (int r = 0; r < which; r++) v[at] = 0.0, v[count + at++] = 0.0;
    for (; i < z.count; i++) {
        v[at] = z.re[i];
        v[count + at++] = z.im[i];
    }
    out->re = v;
    out->im = v + count;
    out->count = count;
    out->relative_degree = z.relative_degree - which;
    out->refined = z.refined;
    pl_zero_result_free(&z);
    return PL_OK;
}
