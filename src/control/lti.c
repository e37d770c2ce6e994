/* A linear controller in state-space form (Ac, Bc, Cc, Dc; continuous, or discrete with its
 * sample time Ts) measuring named plant signals and driving named plant inputs: from arrays, or
 * from a file's variables (checked against the model). */
#include "control_io.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static pl_status check_finite(const char *lq, const char *name, const double *a, int rows, int cols,
                              pl_error *err)
{
    for (int j = 0; j < cols; j++)
        for (int i = 0; i < rows; i++) {
            double x = a[(size_t)i + (size_t)rows * (size_t)j];
            if (!isfinite(x))
                return pl_fail(err, PL_E_INVALID, "%s: %s(%d,%d) = %g: not finite (allowed: finite numbers)",
                               lq, name, i + 1, j + 1, x);
        }
    return PL_OK;
}

/* Appends a then b to the list buf (len bytes, *n used), cutting what does not fit. */
static void append(char *buf, size_t len, size_t *n, const char *a, const char *b)
{
    if (*n >= len) return;
    int w = snprintf(buf + *n, len - *n, "%s%s", a, b);
    *n = w < 0 ? len : *n + (size_t)w;
}

/* 1 when every byte is printable ASCII (the name may enter a message as it is). */
static int printable(const char *n)
{
    for (; *n; n++)
        if (!isprint((unsigned char)*n) || (unsigned char)*n > 126) return 0;
    return 1;
}

static int valid_state_name(const char *n)
{
    size_t len = strlen(n);
    if (len == 0 || len >= PL_NAME_LEN) return 0;
    for (size_t i = 0; i < len; i++)
        if (!(isalnum((unsigned char)n[i]) || n[i] == '_' || n[i] == '.')) return 0;
    return 1;
}

pl_status pl_ctl_lti(const pl_system *s, const char *label, int nc, int nm, int nd, const double *Ac,
                     const double *Bc, const double *Cc, const double *Dc, double Ts,
                     const char *const *inputs, const char *const *outputs, const char *const *state_names,
                     pl_controller **out, pl_error *err)
{
    char q[PL_CTL_QUOTE], q2[PL_CTL_QUOTE], list[PL_ERROR_LEN];
    const char *lq = pl_ctl_quote(label, q);
    *out = NULL;
    if (nc < 0 || nm < 0 || nd < 1)
        return pl_fail(err, PL_E_INVALID,
                       "%s: nc = %d, nm = %d, nd = %d (allowed: nc >= 0, nm >= 0, nd >= 1 driven input)", lq,
                       nc, nm, nd);
    if ((nc > 0 && (!Ac || !Bc || !Cc)) || !Dc || (nm > 0 && !inputs) || !outputs)
        return pl_fail(err, PL_E_INVALID, "%s: a matrix or a list of names is missing", lq);
    if (!isfinite(Ts) || Ts < 0.0)
        return pl_fail(err, PL_E_INVALID,
                       "%s: Ts = %g (allowed: 0 for a continuous controller, > 0 s for a discrete one)", lq,
                       Ts);
    pl_status st = PL_OK;
    if (nc > 0) {
        if ((st = check_finite(lq, "Ac", Ac, nc, nc, err))) return st;
        if ((st = check_finite(lq, "Bc", Bc, nc, nm, err))) return st;
        if ((st = check_finite(lq, "Cc", Cc, nd, nc, err))) return st;
    }
    if ((st = check_finite(lq, "Dc", Dc, nd, nm, err))) return st;
    for (int j = 0; j < nd; j++) {
        if (!outputs[j] || pl_ctl_input_index(s, outputs[j]) < 0) {
            size_t n = 0;
            for (int i = 0; i < s->nu; i++) append(list, sizeof list, &n, i ? ", " : "", s->in_name[i]);
            return pl_fail(err, PL_E_INVALID,
                           "%s: outputs(%d) = '%s': not an input of the model (allowed: %s)", lq, j + 1,
                           pl_ctl_quote(outputs[j], q2), list);
        }
        for (int i = 0; i < j; i++)
            if (!strcmp(outputs[i], outputs[j]))
                return pl_fail(
                    err, PL_E_INVALID,
                    "%s: outputs(%d) = '%s' drives the same input as outputs(%d) (allowed: each input once)",
                    lq, j + 1, pl_ctl_quote(outputs[j], q2), i + 1);
    }
    for (int i = 0; state_names && i < nc; i++) {
        if (!state_names[i] || !valid_state_name(state_names[i]))
            return pl_fail(err, PL_E_INVALID,
                           "%s: state_names(%d) = '%s' (allowed: 1 to %d letters, digits, '_' or '.')", lq,
                           i + 1, pl_ctl_quote(state_names[i], q2), PL_NAME_LEN - 1);
        for (int k = 0; k < i; k++)
            if (!strcmp(state_names[k], state_names[i]))
                return pl_fail(err, PL_E_INVALID,
                               "%s: state_names(%d) = '%s' repeats state_names(%d) (allowed: distinct names)",
                               lq, i + 1, pl_ctl_quote(state_names[i], q2), k + 1);
    }
    pl_controller *c = pl_ctl_new(s, nm, nc, nd, 0, err);
    if (!c) return PL_E_NOMEM;
    size_t n2 = 2 * (size_t)s->nq;
    double *row = pl_dalloc(n2, err);
    if (!row) {
        pl_controller_free(c);
        return PL_E_NOMEM;
    }
    for (int i = 0; i < nm; i++) {
        pl_error why = {0};
        if (!inputs[i] || pl_ctl_measurement_row(s, inputs[i], row, &why)) {
            char a[PL_CTL_NAME], b[PL_CTL_NAME];
            size_t n = 0;
            for (int k = 0; k < s->ny; k++) append(list, sizeof list, &n, s->out_name[k], ", ");
            append(list, sizeof list, &n, "an output + _dot, a state ", pl_ctl_state_name(s, 0, a));
            append(list, sizeof list, &n, " .. ", pl_ctl_state_name(s, (int)n2 - 1, b));
            append(list, sizeof list, &n, ", or a named output of the state: ",
                   "voltage:K of a sensor patch, strain@X, hub_rate, tip_abs, charge:K");
            /* why.message quotes the name as given: used only for a printable name, and the
             * "depends on" reason searched after the name (which may contain those words) */
            int plain = inputs[i] && printable(inputs[i]);
            const char *m = why.message, *dep = NULL;
            if (plain && !strncmp(m, "output '", 8) && !strncmp(m + 8, inputs[i], strlen(inputs[i])))
                dep = strstr(m + 8 + strlen(inputs[i]), "': depends on ");
            if (dep)
                st = pl_fail(err, PL_E_INVALID, "%s: inputs(%d) = '%s'%s", lq, i + 1, pl_ctl_quote(inputs[i], q2),
                             dep + 1);
            else if (plain && (strchr(inputs[i], ':') || strchr(inputs[i], '@')))
                st = pl_fail(err, PL_E_INVALID, "%s: inputs(%d): %s", lq, i + 1, m); /* a named output's why */
            else
                st = pl_fail(err, PL_E_INVALID, "%s: inputs(%d) = '%s': not a signal of the model (allowed: %s)",
                             lq, i + 1, pl_ctl_quote(inputs[i], q2), list);
            break;
        }
        for (size_t j = 0; j < n2; j++) c->Sx[(size_t)i + (size_t)nm * j] = row[j];
    }
    pl_free(row);
    if (st) {
        pl_controller_free(c);
        return st;
    }
    if (nc > 0) {
        memcpy(c->Ac, Ac, sizeof(double) * (size_t)nc * (size_t)nc);
        if (nm) memcpy(c->Bc, Bc, sizeof(double) * (size_t)nc * (size_t)nm);
        memcpy(c->Cc, Cc, sizeof(double) * (size_t)nd * (size_t)nc);
    }
    if (nm) memcpy(c->Dc, Dc, sizeof(double) * (size_t)nd * (size_t)nm);
    for (int j = 0; j < nd; j++) c->in[j] = pl_ctl_input_index(s, outputs[j]);
    for (int i = 0; i < nc; i++)
        if (state_names)
            snprintf(c->state_name[i], PL_NAME_LEN, "%s", state_names[i]);
        else
            snprintf(c->state_name[i], PL_NAME_LEN, "xc%d", i + 1);
    c->Ts = Ts;
    c->ref0.kind = PL_REF_NONE;
    pl_ctl_finish(c);
    *out = c;
    return PL_OK;
}

pl_status pl_controller_lti(const pl_system *s, int nc, int nm, int nd, const double *Ac, const double *Bc,
                            const double *Cc, const double *Dc, double Ts, const char *const *inputs,
                            const char *const *outputs, const char *const *state_names, pl_controller **out,
                            pl_error *err)
{
    if (out) *out = NULL;
    if (!s || !out) return pl_fail(err, PL_E_INVALID, "lti: the system or out is missing");
    return pl_ctl_lti(s, "lti", nc, nm, nd, Ac, Bc, Cc, Dc, Ts, inputs, outputs, state_names, out, err);
}

/* ---- from a file's variables ------------------------------------------------------------- */

/* Matrix `name` of rows x cols (absent or empty allowed when rows * cols == 0). */
static pl_status get_matrix(const char *fq, const pl_ctl_vars *v, const char *name, int rows, int cols,
                            const char *dims, const double **out, pl_error *err)
{
    const pl_ctl_var *m = pl_ctl_vars_find(v, name);
    *out = NULL;
    if ((size_t)rows * (size_t)cols == 0 &&
        (!m || m->kind == PL_CTL_EMPTY || (m->kind == PL_CTL_MATRIX && m->rows * m->cols == 0)))
        return PL_OK;
    if (!m)
        return pl_fail(
            err, PL_E_INVALID,
            "%s: variable %s is missing (allowed: Ac, Bc, Cc, Dc, Ts, inputs, outputs, state_names)", fq,
            name);
    if (m->kind == PL_CTL_NAMES)
        return pl_fail(err, PL_E_INVALID, "%s: %s holds names (allowed: a matrix of numbers)", fq, name);
    if (m->rows != rows || m->cols != cols)
        return pl_fail(err, PL_E_INVALID, "%s: %s is %d x %d, expected %s = %d x %d", fq, name, m->rows,
                       m->cols, dims, rows, cols);
    *out = m->v;
    return PL_OK;
}

/* The names of list `name` as pointers (NULL-terminated), count in *n; required or not. */
static pl_status get_names(const char *fq, const pl_ctl_vars *v, const char *name, int required,
                           const char ***out, int *n, pl_error *err)
{
    const pl_ctl_var *m = pl_ctl_vars_find(v, name);
    *out = NULL;
    *n = 0;
    if (!m)
        return required
                   ? pl_fail(
                         err, PL_E_INVALID,
                         "%s: variable %s is missing (allowed: Ac, Bc, Cc, Dc, Ts, inputs, outputs, state_names)",
                         fq, name)
                   : PL_OK;
    if (m->kind == PL_CTL_MATRIX)
        return pl_fail(err, PL_E_INVALID, "%s: %s holds numbers (allowed: a list of names)", fq, name);
    int count = m->kind == PL_CTL_NAMES ? m->rows : 0;
    const char **p = pl_calloc((size_t)count + 1, sizeof *p);
    if (!p) return pl_fail(err, PL_E_NOMEM, "%s: out of memory", fq);
    for (int i = 0; i < count; i++) p[i] = m->str[i];
    *out = p;
    *n = count;
    return PL_OK;
}

pl_status pl_ctl_lti_from_vars(const pl_system *s, const char *file, const pl_ctl_vars *v,
                               pl_controller **out, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    const char *fq = pl_ctl_quote(file, q);
    *out = NULL;
    const char **inputs = NULL, **outputs = NULL, **names = NULL;
    int nm = 0, nd = 0, nn = 0, nc = 0;
    pl_status st = get_names(fq, v, "inputs", 1, &inputs, &nm, err);
    if (!st) st = get_names(fq, v, "outputs", 1, &outputs, &nd, err);
    if (!st) st = get_names(fq, v, "state_names", 0, &names, &nn, err);
    if (!st && nd == 0)
        st = pl_fail(err, PL_E_INVALID,
                     "%s: outputs is empty (allowed: the names of the plant inputs it drives)", fq);
    const pl_ctl_var *A = pl_ctl_vars_find(v, "Ac");
    if (!st && A && A->kind == PL_CTL_NAMES)
        st = pl_fail(err, PL_E_INVALID, "%s: Ac holds names (allowed: a matrix of numbers)", fq);
    if (!st && A && A->kind == PL_CTL_MATRIX) {
        nc = A->rows;
        if (A->rows != A->cols)
            st = pl_fail(err, PL_E_INVALID, "%s: Ac is %d x %d (allowed: a square matrix)", fq, A->rows,
                         A->cols);
    }
    const double *Ac = NULL, *Bc = NULL, *Cc = NULL, *Dc = NULL;
    if (!st) st = get_matrix(fq, v, "Bc", nc, nm, "nc x nm (nc from Ac, nm inputs)", &Bc, err);
    if (!st) st = get_matrix(fq, v, "Cc", nd, nc, "nd x nc (nd outputs, nc from Ac)", &Cc, err);
    if (!st) st = get_matrix(fq, v, "Dc", nd, nm, "nd x nm (nd outputs, nm inputs)", &Dc, err);
    if (!st && !Dc && !pl_ctl_vars_find(v, "Dc"))
        st = pl_fail(err, PL_E_INVALID,
                     "%s: variable Dc is missing (allowed: Ac, Bc, Cc, Dc, Ts, inputs, outputs, state_names)",
                     fq);
    if (!st && names && nn != nc)
        st = pl_fail(err, PL_E_INVALID, "%s: %d state_names for %d states (nc from Ac)", fq, nn, nc);
    double Ts = 0.0;
    const pl_ctl_var *T = pl_ctl_vars_find(v, "Ts");
    if (!st && T) {
        if (T->kind != PL_CTL_MATRIX || T->rows != 1 || T->cols != 1)
            st = pl_fail(err, PL_E_INVALID,
                         "%s: Ts is not one number (allowed: 0 for continuous, > 0 s for discrete)", fq);
        else
            Ts = T->v[0];
    }
    if (!st && nc > 0) Ac = A->v;
    static const double zero = 0.0;
    if (!st)
        st = pl_ctl_lti(s, file, nc, nm, nd, Ac, Bc ? Bc : &zero, Cc ? Cc : &zero, Dc ? Dc : &zero, Ts,
                        inputs, outputs, names, out, err);
    pl_free(inputs);
    pl_free(outputs);
    pl_free(names);
    return st;
}
