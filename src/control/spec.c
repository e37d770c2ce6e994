/* Controllers from a spec string: pd, pd-strain-rate, state-feedback:FILE, lti:FILE. */
#include "control_io.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

#define ALLOWED_SPECS                                                                   \
    "pd:KP,KD,THETA_REF[,KSTRAIN], pd-strain-rate:KP,KD,THETA_REF,G or ...,G1,...,Gp, " \
    "state-feedback:FILE.mat|.csv|.json, lti:FILE.mat|.json"

#define MAX_VALUES (3 + PL_MAX_PATCHES)

/* The comma-separated numbers after the spec's prefix: count in *n (at most MAX_VALUES). */
static pl_status numbers(const char *spec, const char *args, const char *allowed, const char *const *names,
                         double *v, int *n, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    *n = 0;
    const char *p = args;
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if (*n >= MAX_VALUES)
            return pl_fail(err, PL_E_INVALID, "%s: too many values (allowed: %s)", pl_ctl_quote(spec, q),
                           allowed);
        if (!pl_parse_number(p, len, &v[*n]))
            return pl_fail(err, PL_E_INVALID, "%s: %s is not a finite number (allowed: %s)",
                           pl_ctl_quote(spec, q), *n < 3 ? names[*n] : "a gain", allowed);
        (*n)++;
        if (!comma) break;
        p = comma + 1;
    }
    return PL_OK;
}

static const char *const pd_names[] = {"KP", "KD", "THETA_REF"};

/* The joint PD rows: m0 = theta - theta_ref, m1 = theta' - theta_ref', tau = -KP m0 - KD m1. */
static void joint_pd(pl_controller *c, double kp, double kd, double theta_ref)
{
    size_t nm = (size_t)c->nm, nd = (size_t)c->nd;
    c->Sx[0] = 1.0; /* theta: column 0 */
    c->Sx[1 + nm * (size_t)c->nq] = 1.0; /* theta': column nq */
    c->in[0] = PL_IN_TORQUE;
    c->Dc[0] = -kp;
    c->Dc[nd] = -kd;
    c->ref0.kind = PL_REF_STEP; /* a constant theta_ref: a step at t0 = -inf */
    c->ref0.angle = theta_ref;
    c->ref0.t0 = -INFINITY;
    c->ref_final = 1;
}

static pl_status parse_pd(const pl_system *s, const char *spec, pl_controller **out, pl_error *err)
{
    static const char *allowed = "pd:KP,KD,THETA_REF[,KSTRAIN], finite numbers";
    char q[PL_CTL_QUOTE];
    double v[MAX_VALUES];
    int n = 0;
    pl_status st = numbers(spec, spec + 3, allowed, pd_names, v, &n, err);
    if (st) return st;
    if (n < 3 || n > 4)
        return pl_fail(err, PL_E_INVALID, "%s: %d values (allowed: %s)", pl_ctl_quote(spec, q), n, allowed);
    pl_controller *c = pl_ctl_new(s, 3, 0, 1, 0, err);
    if (!c) return PL_E_NOMEM;
    joint_pd(c, v[0], v[1], v[2]);
    /* m2 = root strain (output PL_OUT_STRAIN, on q), tau -= KSTRAIN m2 */
    double *row = pl_dalloc((size_t)s->nq, err);
    if (!row) {
        pl_controller_free(c);
        return PL_E_NOMEM;
    }
    pl_ctl_output_row(s, PL_OUT_STRAIN, row);
    for (int i = 0; i < s->nq; i++) c->Sx[2 + 3 * (size_t)i] = row[i];
    pl_free(row);
    c->Dc[2] = n > 3 ? -v[3] : 0.0;
    pl_ctl_finish(c);
    *out = c;
    return PL_OK;
}

static pl_status parse_strain_rate(const pl_system *s, const char *spec, pl_controller **out, pl_error *err)
{
    static const char *allowed =
        "pd-strain-rate:KP,KD,THETA_REF,G (every patch) or KP,KD,THETA_REF,G1,...,Gp, finite numbers";
    char q[PL_CTL_QUOTE];
    const char *sq = pl_ctl_quote(spec, q);
    double v[MAX_VALUES];
    int n = 0, p = s->params.n_patches;
    pl_status st = numbers(spec, spec + strlen("pd-strain-rate:"), allowed, pd_names, v, &n, err);
    if (st) return st;
    if (p == 0)
        return pl_fail(err, PL_E_INVALID, "%s: the model has no piezo patches (allowed: pd:KP,KD,THETA_REF)",
                       sq);
    if (n != 4 && n != 3 + p)
        return pl_fail(err, PL_E_INVALID,
                       "%s: %d values, the model has %d patches (allowed: 4 or %d values: %s)", sq, n, p,
                       3 + p, allowed);
    double g[PL_MAX_PATCHES];
    int active = 0;
    for (int k = 0; k < p; k++) {
        g[k] = n == 4 ? v[3] : v[3 + k];
        active += g[k] != 0.0;
    }
    pl_controller *c = pl_ctl_new(s, 2 + active, 0, 1 + active, 0, err);
    if (!c) return PL_E_NOMEM;
    joint_pd(c, v[0], v[1], v[2]);
    double *row = pl_dalloc((size_t)s->nq, err);
    st = row ? PL_OK : PL_E_NOMEM;
    /* s_k = -sgn(h_L) (w'(x_end) - w'(x_start)): the sign of the patch's short-circuit charge,
     * under which V_k = -g_k s_k' does work V_k Q_k' <= 0 on the structure for g_k > 0 */
    double sign = s->d.h_L < 0.0 ? 1.0 : -1.0;
    size_t nm = (size_t)c->nm, nd = (size_t)c->nd;
    for (int k = 0, m = 2, d = 1; !st && k < p; k++) {
        if (g[k] == 0.0) continue;
        st = pl_ctl_patch_slope_row(s, k, row, err);
        for (int i = 0; !st && i < s->nq; i++) c->Sx[(size_t)m + nm * (size_t)(s->nq + i)] = sign * row[i];
        c->in[d] = PL_IN_TORQUE + 1 + k;
        c->Dc[(size_t)d + nd * (size_t)m] = -g[k];
        m++;
        d++;
    }
    pl_free(row);
    if (st) {
        pl_controller_free(c);
        return st;
    }
    pl_ctl_finish(c);
    *out = c;
    return PL_OK;
}

static pl_status from_file(const pl_system *s, const char *spec, const char *path, int lti,
                           pl_controller **out, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    const char *kind = lti ? "lti" : "state-feedback", *exts = lti ? ".mat, .json" : ".mat, .csv, .json";
    if (!*path)
        return pl_fail(err, PL_E_INVALID, "%s: FILE is missing (allowed: %s:FILE with %s)",
                       pl_ctl_quote(spec, q), kind, exts);
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    const char *ext = dot && (!slash || dot > slash) ? dot : "";
    int is_mat = !strcasecmp(ext, ".mat"), is_json = !strcasecmp(ext, ".json"),
        is_csv = !lti && !strcasecmp(ext, ".csv");
    if (!is_mat && !is_json && !is_csv)
        return pl_fail(err, PL_E_INVALID, "%s: unknown file type '%s' (allowed: %s)", pl_ctl_quote(spec, q),
                       ext, exts);
    const char *const *allowed = lti ? pl_ctl_lti_names : pl_ctl_gain_names;
    pl_ctl_vars v;
    pl_status st;
    if (is_mat)
        st = pl_ctl_mat_file(path, allowed, &v, err);
    else {
        char *text = NULL;
        size_t len = 0;
        st = pl_ctl_read_file(path, &text, &len, err);
        if (!st)
            st = is_csv ? pl_ctl_gain_csv_text(path, text, len, &v, err)
                        : pl_ctl_json_text(path, text, len, allowed, &v, err);
        pl_free(text);
    }
    if (st) return st;
    st = lti ? pl_ctl_lti_from_vars(s, path, &v, out, err) : pl_ctl_gain_from_vars(s, path, &v, out, err);
    pl_ctl_vars_free(&v);
    return st;
}

pl_status pl_controller_parse(const pl_system *s, const char *spec, pl_controller **out, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    if (out) *out = NULL;
    if (!s || !out) return pl_fail(err, PL_E_INVALID, "controller: the system or out is missing");
    if (!spec || !*spec)
        return pl_fail(err, PL_E_INVALID, "controller spec is missing (allowed: " ALLOWED_SPECS ")");
    if (!strncmp(spec, "pd:", 3)) return parse_pd(s, spec, out, err);
    if (!strncmp(spec, "pd-strain-rate:", 15)) return parse_strain_rate(s, spec, out, err);
    if (!strncmp(spec, "state-feedback:", 15)) return from_file(s, spec, spec + 15, 0, out, err);
    if (!strncmp(spec, "lti:", 4)) return from_file(s, spec, spec + 4, 1, out, err);
    return pl_fail(err, PL_E_INVALID, "%s: unknown controller (allowed: " ALLOWED_SPECS ")",
                   pl_ctl_quote(spec, q));
}
