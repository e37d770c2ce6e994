/* The analyses of `piezolink sweep` on one parameter set and their metrics: the natural
 * frequencies (pl_modes, or the exact PDE), the poles, zeros and peak of one frequency response,
 * and the summary of a nonlinear simulation. */
#include "sweep.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Appends a metric column; fmt holds one %d (k) or none. */
static void add(sweep_analysis *a, const char *fmt, int k)
{
    if (a->nmetrics < SWEEP_MAX_METRICS) snprintf(a->metric[a->nmetrics++], SWEEP_KEY_LEN, fmt, k);
}

static const char *const sim_metrics[] = {"peak_tip_m", "peak_tip_time_s", "first_extremum_tip_m",
                                          "first_extremum_time_s", "settling_time_s", "final_theta_rad",
                                          "energy_drift_J"};
#define N_SIM ((int)(sizeof sim_metrics / sizeof sim_metrics[0]))
#define TWO_PI 6.28318530717958647692

void sweep_metric_names(sweep_analysis *a)
{
    a->nmetrics = 0;
    for (int k = 1; k <= a->frequencies; k++) add(a, "f%d_hz", k);
    if (a->bode) {
        for (int k = 1; k <= a->bode_count; k++) add(a, "pole%d_re_rad_s", k), add(a, "pole%d_im_rad_s", k);
        for (int k = 1; k <= a->bode_count; k++) add(a, "zero%d_re_rad_s", k), add(a, "zero%d_im_rad_s", k);
        add(a, "peak_db", 0);
        add(a, "peak_hz", 0);
    }
    if (a->simulate)
        for (int k = 0; k < N_SIM; k++) add(a, sim_metrics[k], 0);
}

/* The first K elastic frequencies (Hz): the rigid mode (omega = 0, first) skipped. */
static pl_status frequencies(const sweep_analysis *a, const pl_params *p, const pl_system *s, double *m,
                             pl_error *e)
{
    int K = a->frequencies;
    if (!s) {
        double *w = malloc((size_t)(K + 1) * sizeof(double));
        if (!w) return e->status = PL_E_NOMEM;
        pl_status st = pl_pde_frequencies(p, K + 1, w, e);
        for (int k = 0; k < K && !st; k++) m[k] = w[k + 1] / TWO_PI;
        free(w);
        return st;
    }
    int n = pl_system_ndof(s), want = K + 1 < n ? K + 1 : n;
    pl_mode_result r = {0};
    pl_status st = pl_modes(s, want, 0, &r, e);
    if (st) return st;
    int first = r.omega_rad_s[0] == 0.0 ? 1 : 0;
    for (int k = 0; k < K && first + k < r.count; k++) m[k] = r.freq_hz[first + k];
    pl_mode_result_free(&r);
    return PL_OK;
}

/* Poles (one per elastic mode: the one listed first, im >= 0), zeros (im > 0, or real and > 0:
 * one of each pair; the decoupling zeros at 0 skipped) and the peak of |G| on a refined grid. */
static pl_status bode(const sweep_analysis *a, const pl_system *s, double *m, pl_error *e)
{
    int K = a->bode_count, n = pl_system_ndof(s);
    pl_pole_result pr = {0};
    pl_status st = pl_poles(s, K + 1 < n ? K + 1 : n, PL_POLES_AUTO, &pr, e);
    if (st) return st;
    for (int k = 1, j = 0; k <= K; k++) {
        while (j < pr.count && pr.mode[j] < k) j++;
        if (j < pr.count && pr.mode[j] == k) m[2 * (k - 1)] = pr.re[j], m[2 * (k - 1) + 1] = pr.im[j];
    }
    pl_pole_result_free(&pr);
    m += 2 * K;
    pl_zero_result zr = {0};
    st = pl_zeros(s, a->bode_input, a->bode_output, &zr, e);
    if (st) return st;
    for (int j = 0, k = 0; j < zr.count && k < K; j++)
        if (zr.im[j] > 0.0 || (zr.im[j] == 0.0 && zr.re[j] > 0.0)) m[2 * k] = zr.re[j], m[2 * k + 1] = zr.im[j], k++;
    pl_zero_result_free(&zr);
    m += 2 * K;
    double *f = NULL;
    int nf = 0;
    st = pl_grid_refined(s, a->fmin, a->fmax, 200, -1, -1, &f, &nf, e);
    if (st) return st;
    double *re = malloc(2 * (size_t)nf * sizeof(double));
    int *sing = calloc((size_t)nf, sizeof(int));
    if (!re || !sing) st = e->status = PL_E_NOMEM;
    if (!st) st = pl_freqresp(s, a->bode_input, a->bode_output, f, nf, re, re + nf, sing, e);
    if (!st) {
        double best = -INFINITY, at = NAN;
        for (int i = 0; i < nf; i++) {
            double mag = hypot(re[i], re[nf + i]);
            if (!sing[i] && mag > 0.0 && 20.0 * log10(mag) > best) best = 20.0 * log10(mag), at = f[i];
        }
        if (isfinite(best)) m[0] = best, m[1] = at;
    }
    free(re);
    free(sing);
    pl_free(f);
    return st;
}

typedef struct sim_rows {
    double *t, *tip;
    long n, cap;
    int oom;
} sim_rows;

static int keep_row(const pl_sim_row *r, void *user)
{
    sim_rows *k = user;
    if (k->n == k->cap) {
        long cap = k->cap ? 2 * k->cap : 1024;
        double *t = realloc(k->t, (size_t)cap * sizeof(double));
        if (t) k->t = t;
        double *w = t ? realloc(k->tip, (size_t)cap * sizeof(double)) : NULL;
        if (w) k->tip = w;
        if (!t || !w) return k->oom = 1;
        k->cap = cap;
    }
    k->t[k->n] = r->t;
    k->tip[k->n++] = r->y[PL_OUT_TIP];
    return 0;
}

/* The summary of pl_simulate, and the settling time: the first output time after the last row
 * with |w(L)| above settle_band |peak| (NaN when the last row is above it). */
static pl_status simulate(const sweep_analysis *a, const pl_system *s, double *m, pl_error *e)
{
    int nu = pl_system_ninputs(s), np = nu - 2;
    const pl_signal *sig[SWEEP_MAX_INPUTS] = {0};
    sig[PL_IN_TORQUE] = a->torque;
    sig[pl_system_input_tipforce(s)] = a->tipforce;
    for (int k = 1; k <= np; k++) sig[k] = a->voltage[k];
    pl_sim_options o = a->sim;
    o.inputs = sig;
    o.stop = a->stop;
    pl_controller *ctrl = NULL;
    pl_status st = PL_OK;
    if (a->ctrl_spec) {
        st = pl_controller_parse(s, a->ctrl_spec, &ctrl, e);
        if (!st && a->ref_spec) {
            pl_reference ref;
            st = pl_reference_parse(a->ref_spec, &ref, e);
            if (!st) st = pl_controller_set_reference(ctrl, &ref, e);
        }
        o.ctrl = ctrl;
        o.sample_time = a->sample_time;
    }
    sim_rows k = {0};
    pl_sim_stats ss;
    if (!st) st = pl_simulate(s, &o, keep_row, &k, &ss, e);
    if (k.oom && st) {
        snprintf(e->message, sizeof e->message, "out of memory keeping %ld rows", k.n);
        st = e->status = PL_E_NOMEM;
    }
    if (!st) {
        double band = a->settle_band * fabs(ss.peak_tip), settle = 0.0;
        for (long i = 0; i < k.n; i++)
            if (fabs(k.tip[i]) > band) settle = i + 1 < k.n ? k.t[i + 1] : NAN;
        double v[N_SIM] = {ss.peak_tip, ss.peak_tip_time, ss.first_extremum_tip, ss.first_extremum_time, settle,
                           ss.final_theta, ss.energy_final - ss.energy_initial};
        memcpy(m, v, sizeof v);
    }
    free(k.t);
    free(k.tip);
    pl_controller_free(ctrl);
    return st;
}

pl_status sweep_eval(const sweep_analysis *a, const pl_params *p, double *metrics, pl_error *e)
{
    for (int k = 0; k < a->nmetrics; k++) metrics[k] = NAN;
    pl_system *s = NULL;
    pl_status st = PL_OK;
    if (a->model.kind != PL_MODEL_PDE) st = pl_system_build(p, &a->model, &s, e);
    double *m = metrics;
    if (!st && a->frequencies) st = frequencies(a, p, s, m, e);
    m += a->frequencies;
    if (!st && a->bode) st = bode(a, s, m, e);
    m += a->bode ? 4 * a->bode_count + 2 : 0;
    if (!st && a->simulate) st = simulate(a, s, m, e);
    pl_system_free(s);
    if (st && !e->message[0]) snprintf(e->message, sizeof e->message, "%s", pl_status_name(st));
    return st;
}
