/* Prescribed hub motions theta(t) (rad) with their rate and acceleration: Kane's spin-up, the
 * rest-to-rest cycloid and a table interpolated by a natural cubic spline (continuous
 * acceleration). Strict parsing of the spec, as for the input signals. */
#include "input_signal.h"

#include <math.h>
#include <string.h>

typedef enum { HM_SPINUP, HM_CYCLOID, HM_TABLE } hm_kind;

struct pl_hub_motion {
    hm_kind kind;
    double a, T;          /* spin-up: OMEGA rad/s; cycloid: ANGLE rad; T s */
    int n;                /* table: knots (>= 2) */
    double *t, *th, *m;   /* knot times (s, from 0, increasing), angles (rad), theta'' (rad/s^2) */
};

#define ALLOWED_HM                                                                           \
    "spinup:OMEGA,T, cycloid:ANGLE,T with T from 1e-6 to 1e9 s, or table:FILE.csv (rows " \
    "t_s,theta_rad from t = 0)"

void pl_hub_motion_free(pl_hub_motion *m)
{
    if (!m) return;
    pl_free(m->t);
    pl_free(m);
}

/* The natural cubic spline's second derivatives m (m_0 = m_n-1 = 0) by the tridiagonal
 * (Thomas) solve of its continuity equations; c is n scratch values. */
static void spline_fit(int n, const double *t, const double *y, double *m, double *c)
{
    m[0] = m[n - 1] = 0.0;
    if (n < 3) return;
    c[0] = 0.0;
    for (int i = 1; i < n - 1; i++) { /* h0 m_i-1 + 2 (h0 + h1) m_i + h1 m_i+1 = 6 (s1 - s0) */
        double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
        double r = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
        double piv = 2.0 * (h0 + h1) - h0 * c[i - 1];
        c[i] = h1 / piv;
        m[i] = (r - h0 * m[i - 1]) / piv;
    }
    for (int i = n - 3; i >= 1; i--) m[i] -= c[i] * m[i + 1];
}

static pl_status from_table(const char *spec, const char *path, pl_hub_motion **out, pl_error *err)
{
    char sspec[PL_ERROR_LEN];
    snprintf(sspec, sizeof sspec, "table:%s", path);
    pl_signal *sig = NULL;
    pl_status st = pl_signal_parse(sspec, &sig, err); /* the CSV reader of the input tables */
    if (st) return st;
    int n = pl_signal_breaks(sig, -INFINITY, INFINITY, NULL, 0);
    pl_hub_motion *m = NULL;
    if (n < 2) st = pl_fail(err, PL_E_INVALID, "%s: %d rows (allowed: at least 2, " ALLOWED_HM ")", spec, n);
    else if (!(m = pl_calloc(1, sizeof *m)) || !(m->t = pl_dalloc(4 * (size_t)n, err)))
        st = pl_fail(err, PL_E_NOMEM, "%s: out of memory for the table", spec);
    if (st == PL_OK) {
        m->kind = HM_TABLE;
        m->n = n;
        m->th = m->t + n;
        m->m = m->th + n;
        pl_signal_breaks(sig, -INFINITY, INFINITY, m->t, n);
        for (int i = 0; i < n; i++) m->th[i] = pl_signal_eval(sig, m->t[i]); /* knots: exact */
        if (m->t[0] != 0.0)
            st = pl_fail(err, PL_E_INVALID, "%s: the first row is at t = %g s (allowed: " ALLOWED_HM ")", spec,
                         m->t[0]);
        else spline_fit(n, m->t, m->th, m->m, m->th + 2 * n);
    }
    pl_signal_free(sig);
    if (st) pl_hub_motion_free(m);
    else *out = m;
    return st;
}

pl_status pl_hub_motion_parse(const char *spec, pl_hub_motion **out, pl_error *err)
{
    if (out) *out = NULL;
    if (!spec || !out) return pl_fail(err, PL_E_INVALID, "hub motion is missing (allowed: " ALLOWED_HM ")");
    char sq[160];
    snprintf(sq, sizeof sq, "%.150s", spec);
    if (!strncmp(spec, "table:", 6)) {
        if (!spec[6]) return pl_fail(err, PL_E_INVALID, "%s: FILE is missing (allowed: " ALLOWED_HM ")", sq);
        return from_table(sq, spec + 6, out, err);
    }
    int spin = !strncmp(spec, "spinup:", 7), cyc = !strncmp(spec, "cycloid:", 8);
    if (!spin && !cyc) return pl_fail(err, PL_E_INVALID, "%s: unknown hub motion (allowed: " ALLOWED_HM ")", sq);
    const char *p = spec + (spin ? 7 : 8), *comma = strchr(p, ',');
    const char *first = spin ? "OMEGA" : "ANGLE";
    double v[2];
    if (!comma) return pl_fail(err, PL_E_INVALID, "%s: T is missing (allowed: " ALLOWED_HM ")", sq);
    if (!pl_parse_number(p, (size_t)(comma - p), &v[0]))
        return pl_fail(err, PL_E_INVALID, "%s: %s is not a finite number (allowed: " ALLOWED_HM ")", sq, first);
    if (strchr(comma + 1, ','))
        return pl_fail(err, PL_E_INVALID, "%s: too many values (allowed: " ALLOWED_HM ")", sq);
    if (!pl_parse_number(comma + 1, strlen(comma + 1), &v[1]))
        return pl_fail(err, PL_E_INVALID, "%s: T is not a finite number (allowed: " ALLOWED_HM ")", sq);
    if (!(v[1] >= 1e-6 && v[1] <= 1e9))
        return pl_fail(err, PL_E_INVALID, "%s: T = %g s (allowed: 1e-6 to 1e9 s)", sq, v[1]);
    if (!(fabs(v[0]) <= 1e6))
        return pl_fail(err, PL_E_INVALID, "%s: %s = %g out of range (allowed: |%s| <= 1e6)", sq, first, v[0], first);
    pl_hub_motion *m = pl_calloc(1, sizeof *m);
    if (!m) return pl_fail(err, PL_E_NOMEM, "%s: out of memory", sq);
    m->kind = spin ? HM_SPINUP : HM_CYCLOID;
    m->a = v[0];
    m->T = v[1];
    *out = m;
    return PL_OK;
}

void pl_hub_motion_eval(const pl_hub_motion *m, double t, double th[3])
{
    double T = m->T, a = m->a;
    if (m->kind != HM_TABLE) {
        double tt = t < 0.0 ? 0.0 : t;
        if (tt >= T) { /* spin-up: at the rate OMEGA from theta(T) = OMEGA T / 2; cycloid: at rest */
            th[0] = m->kind == HM_SPINUP ? a * (0.5 * T + (tt - T)) : a;
            th[1] = m->kind == HM_SPINUP ? a : 0.0;
            th[2] = 0.0;
            return;
        }
        double w = 2.0 * PL_PI / T, s = sin(w * tt), c = cos(w * tt);
        if (m->kind == HM_SPINUP) { /* theta' = (OMEGA/T) (t - sin(w t)/w), Kane et al. */
            th[0] = a / T * (0.5 * tt * tt + (c - 1.0) / (w * w));
            th[1] = a / T * (tt - s / w);
            th[2] = a / T * (1.0 - c);
        } else { /* theta = ANGLE (t/T - sin(w t)/(2 pi)) */
            th[0] = a * (tt / T - s / (2.0 * PL_PI));
            th[1] = a / T * (1.0 - c);
            th[2] = a * w / T * s;
        }
        return;
    }
    int n = m->n;
    const double *x = m->t, *y = m->th, *mm = m->m;
    if (t <= x[0] || t >= x[n - 1]) { /* straight on at the end slope (theta'' = 0 there) */
        int e = t <= x[0] ? 0 : n - 1, i = e == 0 ? 0 : n - 2;
        double h = x[i + 1] - x[i];
        double slope = (y[i + 1] - y[i]) / h + (e == 0 ? -h * (2.0 * mm[i] + mm[i + 1]) / 6.0
                                                        : h * (mm[i] + 2.0 * mm[i + 1]) / 6.0);
        th[0] = y[e] + slope * (t - x[e]);
        th[1] = slope;
        th[2] = 0.0;
        return;
    }
    int lo = 0, hi = n - 1; /* x[lo] <= t < x[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (x[mid] <= t) lo = mid;
        else hi = mid;
    }
    double h = x[hi] - x[lo], A = (x[hi] - t) / h, B = (t - x[lo]) / h;
    th[0] = A * y[lo] + B * y[hi] + ((A * A * A - A) * mm[lo] + (B * B * B - B) * mm[hi]) * h * h / 6.0;
    th[1] = (y[hi] - y[lo]) / h + ((1.0 - 3.0 * A * A) * mm[lo] + (3.0 * B * B - 1.0) * mm[hi]) * h / 6.0;
    th[2] = A * mm[lo] + B * mm[hi];
}
