/* State feedback u = -K (x - x_ref) on x = [q; q'], x_ref = [theta_ref, 0, ..., theta_ref', 0,
 * ...]: from an array, or from a file's K (checked against the model's sizes and names). */
#include "control_io.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

pl_status pl_ctl_state_feedback(const pl_system *s, const char *label, const double *K, pl_controller **out,
                                pl_error *err)
{
    char q[PL_CTL_QUOTE];
    const char *lq = pl_ctl_quote(label, q);
    int nu = s->nu, n2 = 2 * s->nq, nd = 0;
    for (int i = 0; i < nu; i++) {
        int nonzero = 0;
        for (int j = 0; j < n2; j++) {
            double k = K[(size_t)i + (size_t)nu * (size_t)j];
            if (!isfinite(k))
                return pl_fail(err, PL_E_INVALID, "%s: K(%d,%d) = %g: not finite (allowed: finite numbers)",
                               lq, i + 1, j + 1, k);
            nonzero |= k != 0.0;
        }
        nd += nonzero;
    }
    pl_controller *c = pl_ctl_new(s, n2, 0, nd, 1, err);
    if (!c) return PL_E_NOMEM;
    int d = 0;
    for (int i = 0; i < nu; i++) { /* the inputs whose row is not zero, in order */
        int nonzero = 0;
        for (int j = 0; j < n2; j++) nonzero |= K[(size_t)i + (size_t)nu * (size_t)j] != 0.0;
        if (!nonzero) continue;
        c->in[d] = i;
        for (int j = 0; j < n2; j++)
            c->Dc[(size_t)d + (size_t)nd * (size_t)j] = -K[(size_t)i + (size_t)nu * (size_t)j];
        d++;
    }
    c->ref0.kind = PL_REF_NONE;
    pl_ctl_finish(c);
    *out = c;
    return PL_OK;
}

pl_status pl_controller_state_feedback(const pl_system *s, const double *K, pl_controller **out,
                                       pl_error *err)
{
    if (out) *out = NULL;
    if (!s || !K || !out)
        return pl_fail(err, PL_E_INVALID, "state feedback: the system, K or out is missing");
    return pl_ctl_state_feedback(s, "state-feedback", K, out, err);
}

/* The names of the file against the model's, in order: the first mismatch, one line. */
static pl_status check_names(const pl_system *s, const char *fq, const pl_ctl_var *v, int states,
                             pl_error *err)
{
    char buf[PL_CTL_NAME], last[PL_CTL_NAME], q[PL_CTL_QUOTE];
    int n = states ? 2 * s->nq : s->nu;
    const char *what = states ? "state" : "input";
    int count = v->kind == PL_CTL_NAMES ? v->rows : 0;
    if (v->kind == PL_CTL_MATRIX)
        return pl_fail(err, PL_E_INVALID, "%s: %s_names holds numbers (allowed: a list of names)", fq, what);
    if (count != n)
        return pl_fail(err, PL_E_INVALID,
                       "%s: %d %s names, the model has %d %ss (%s .. %s, as in piezolink export's %s_names)",
                       fq, count, what, n, what, states ? pl_ctl_state_name(s, 0, buf) : s->in_name[0],
                       states ? pl_ctl_state_name(s, n - 1, last) : s->in_name[n - 1],
                       what);
    for (int i = 0; i < n; i++) {
        const char *want = states ? pl_ctl_state_name(s, i, buf) : s->in_name[i];
        if (strcmp(v->str[i], want))
            return pl_fail(
                err, PL_E_INVALID,
                "%s: %s %d is '%s' in the file but '%s' in the model (allowed: the order of piezolink export's %s_names)",
                fq, what, i + 1, pl_ctl_quote(v->str[i], q), want, what);
    }
    return PL_OK;
}

pl_status pl_ctl_gain_from_vars(const pl_system *s, const char *file, const pl_ctl_vars *v,
                                pl_controller **out, pl_error *err)
{
    char q[PL_CTL_QUOTE], a[PL_CTL_NAME], b[PL_CTL_NAME];
    const char *fq = pl_ctl_quote(file, q);
    *out = NULL;
    const pl_ctl_var *K = pl_ctl_vars_find(v, "K");
    if (!K)
        return pl_fail(err, PL_E_INVALID, "%s: variable K is missing (allowed: K, state_names, input_names)",
                       fq);
    if (K->kind == PL_CTL_NAMES)
        return pl_fail(err, PL_E_INVALID, "%s: K holds names (allowed: a matrix of numbers)", fq);
    if (K->rows != s->nu || K->cols != 2 * s->nq)
        return pl_fail(
            err, PL_E_INVALID,
            "%s: K is %d x %d, the model needs ninputs x 2 ndof = %d x %d (inputs %s .. %s, states %s .. %s)",
            fq, K->rows, K->cols, s->nu, 2 * s->nq, s->in_name[0], s->in_name[s->nu - 1],
            pl_ctl_state_name(s, 0, a), pl_ctl_state_name(s, 2 * s->nq - 1, b));
    const pl_ctl_var *sn = pl_ctl_vars_find(v, "state_names"), *in = pl_ctl_vars_find(v, "input_names");
    pl_status st = sn ? check_names(s, fq, sn, 1, err) : PL_OK;
    if (!st && in) st = check_names(s, fq, in, 0, err);
    if (!st) st = pl_ctl_state_feedback(s, file, K->v, out, err);
    return st;
}
