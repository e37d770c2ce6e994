/* A state-feedback gain as CSV: the header "input,<state names>" then one row per input,
 * "<input name>,<gains>", or only rows of numbers (ninputs rows of 2 ndof gains). Blank lines
 * and lines starting with '#' are skipped; fields are separated by commas, blanks around them
 * ignored. */
#include "control_io.h"

#include <stdio.h>
#include <string.h>

typedef struct csv_field {
    const char *p;
    size_t n;
} csv_field;

static size_t trim(const char **p, size_t n)
{
    while (n > 0 && (**p == ' ' || **p == '\t')) (*p)++, n--;
    while (n > 0 && ((*p)[n - 1] == ' ' || (*p)[n - 1] == '\t' || (*p)[n - 1] == '\r')) n--;
    return n;
}

/* The next field of the line [*p, end): advances *p past its comma; 0 at the end of the line. */
static int next_field(const char **p, const char *end, int *more, csv_field *f)
{
    if (!*more) return 0;
    const char *c = memchr(*p, ',', (size_t)(end - *p));
    const char *fe = c ? c : end;
    f->p = *p;
    f->n = trim(&f->p, (size_t)(fe - *p));
    *more = c != NULL;
    *p = c ? c + 1 : end;
    return 1;
}

typedef struct grow {
    double *v;
    size_t n, cap;
} grow;

static int push(grow *g, double x)
{
    if (g->n == g->cap) {
        size_t cap = g->cap ? 2 * g->cap : 256;
        double *nv = pl_malloc(cap * sizeof(double));
        if (!nv) return 0;
        if (g->n) memcpy(nv, g->v, g->n * sizeof(double));
        pl_free(g->v);
        g->v = nv;
        g->cap = cap;
    }
    g->v[g->n++] = x;
    return 1;
}

#define GAIN_CSV_ALLOWED "a header input,<state names> and rows <input name>,<gains>, or rows of numbers"

/* Adds a name to a growing list of names (doubling). */
static int push_name(char (**list)[PL_CTL_NAME], int *n, int *cap, const char *p, size_t len)
{
    if (*n == *cap) {
        int nc = *cap ? 2 * *cap : 16;
        char(*nl)[PL_CTL_NAME] = pl_calloc((size_t)nc, sizeof *nl);
        if (!nl) return 0;
        if (*n) memcpy(nl, *list, (size_t)*n * sizeof *nl);
        pl_free(*list);
        *list = nl;
        *cap = nc;
    }
    memcpy((*list)[*n], p, len);
    (*list)[*n][len] = '\0';
    (*n)++;
    return 1;
}

pl_status pl_ctl_gain_csv_text(const char *file, const char *text, size_t len, pl_ctl_vars *out,
                               pl_error *err)
{
    char q[PL_CTL_QUOTE], q2[PL_CTL_QUOTE];
    const char *fq = pl_ctl_quote(file, q);
    memset(out, 0, sizeof *out);
    if (pl_ctl_blank(text, len))
        return pl_fail(err, PL_E_INVALID, "%s: empty file (allowed: " GAIN_CSV_ALLOWED ")", fq);
    grow g = {0};
    char(*states)[PL_CTL_NAME] = NULL, (*inputs)[PL_CTL_NAME] = NULL;
    int nstates = 0, cap_states = 0, ninputs = 0, cap_inputs = 0;
    int header = -1; /* -1: not known yet, 1: named rows, 0: numbers only */
    int cols = -1, rows = 0, line = 0;
    pl_status st = PL_OK;
    size_t pos = 0;
    while (pos < len && !st) {
        const char *ln = text + pos;
        const char *nl = memchr(ln, '\n', len - pos);
        const char *end = nl ? nl : text + len;
        pos = (size_t)(end - text) + (nl ? 1 : 0);
        line++;
        const char *p = ln;
        size_t ll = trim(&p, (size_t)(end - ln));
        if (ll == 0 || p[0] == '#') continue;
        end = p + ll;
        csv_field f;
        int more = 1, field = 0, count = 0;
        if (header < 0) { /* the first content line decides */
            next_field(&p, end, &more, &f);
            double x;
            if (pl_parse_number(f.p, f.n, &x)) {
                header = 0;
                p = f.p; /* read it again, as a number */
                more = 1;
            } else if (f.n == 5 && !memcmp(f.p, "input", 5)) {
                header = 1;
                while (!st && next_field(&p, end, &more, &f)) {
                    field++;
                    if (f.n == 0 || f.n >= PL_CTL_NAME)
                        st = pl_fail(err, PL_E_INVALID,
                                     "%s:%d: state name %d %s (allowed: the model's state names)", fq, line,
                                     field, f.n ? "is too long" : "is empty");
                    else if (!push_name(&states, &nstates, &cap_states, f.p, f.n))
                        st = pl_fail(err, PL_E_NOMEM, "%s:%d: out of memory", fq, line);
                }
                if (!st && nstates == 0)
                    st =
                        pl_fail(err, PL_E_INVALID,
                                "%s:%d: the header names no state (allowed: " GAIN_CSV_ALLOWED ")", fq, line);
                cols = nstates;
                continue;
            } else {
                st = pl_fail(
                    err, PL_E_INVALID,
                    "%s:%d: '%s': neither a number nor the header's 'input' (allowed: " GAIN_CSV_ALLOWED ")",
                    fq, line, pl_ctl_quote_n(f.p, f.n, q2));
                break;
            }
        }
        if (header == 1) { /* the input's name first */
            next_field(&p, end, &more, &f);
            double x;
            if (f.n == 0 || f.n >= PL_CTL_NAME || pl_parse_number(f.p, f.n, &x)) {
                st = pl_fail(
                    err, PL_E_INVALID,
                    "%s:%d: '%s': not an input name (allowed: rows <input name>,<gains> after the header)",
                    fq, line, pl_ctl_quote_n(f.p, f.n, q2));
                break;
            }
            if (!push_name(&inputs, &ninputs, &cap_inputs, f.p, f.n)) {
                st = pl_fail(err, PL_E_NOMEM, "%s:%d: out of memory", fq, line);
                break;
            }
        }
        while (!st && next_field(&p, end, &more, &f)) {
            field++;
            double x;
            if (!pl_parse_number(f.p, f.n, &x)) {
                st = pl_fail(err, PL_E_INVALID,
                             "%s:%d: gain %d = '%s': not a finite number (allowed: finite numbers)", fq, line,
                             field, pl_ctl_quote_n(f.p, f.n, q2));
                break;
            }
            if (!push(&g, x)) st = pl_fail(err, PL_E_NOMEM, "%s:%d: out of memory", fq, line);
            count++;
        }
        if (st) break;
        if (cols < 0) cols = count;
        if (count != cols) {
            st = pl_fail(err, PL_E_INVALID, "%s:%d: %d gains, %s %d (allowed: rows of equal length)", fq,
                         line, count, header ? "the header names" : "the first row has", cols);
            break;
        }
        rows++;
    }
    if (!st && rows == 0)
        st = pl_fail(err, PL_E_INVALID, "%s: no rows of gains (allowed: " GAIN_CSV_ALLOWED ")", fq);
    pl_ctl_var *K = st ? NULL : pl_ctl_vars_add(out, file, "K", err);
    if (!st && !K) st = PL_E_INVALID;
    if (!st) {
        K->kind = PL_CTL_MATRIX;
        K->rows = rows;
        K->cols = cols;
        K->v = pl_dalloc((size_t)rows * (size_t)cols, err);
        if (!K->v) st = PL_E_NOMEM;
        for (int i = 0; !st && i < rows; i++) /* row-major in g, column-major in K */
            for (int j = 0; j < cols; j++)
                K->v[(size_t)i + (size_t)rows * (size_t)j] = g.v[(size_t)i * (size_t)cols + (size_t)j];
    }
    if (!st && header == 1) {
        pl_ctl_var *sn = pl_ctl_vars_add(out, file, "state_names", err);
        pl_ctl_var *in = sn ? pl_ctl_vars_add(out, file, "input_names", err) : NULL;
        if (!in)
            st = PL_E_INVALID;
        else {
            sn->kind = in->kind = PL_CTL_NAMES;
            sn->rows = nstates;
            in->rows = ninputs;
            sn->cols = in->cols = 1;
            sn->str = states;
            in->str = inputs;
            states = inputs = NULL;
        }
    }
    pl_free(g.v);
    pl_free(states);
    pl_free(inputs);
    if (st) pl_ctl_vars_free(out);
    return st;
}
