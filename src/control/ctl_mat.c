/* Controller files in MAT format (matio: v5, v7 and, where matio has HDF5, v7.3): the variables
 * named in `allowed`, a matrix as a real double array, a list of names as a cell array of char
 * row vectors or a char matrix (rows padded with blanks, as scipy writes a list of strings).
 * Other variables are ignored, except near misses in letter case (k for K), which are refused. */
#define _POSIX_C_SOURCE 200809L /* strcasecmp, stat */
#include "control_io.h"

#include <errno.h>
#include <limits.h>
#include <matio.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

/* Character c of a char array of `size` bytes per character; -1 if it is not ASCII. */
static int char_at(const matvar_t *m, size_t c)
{
    unsigned long x;
    if (m->data_size == 1)
        x = ((const unsigned char *)m->data)[c];
    else if (m->data_size == 2)
        x = ((const unsigned short *)m->data)[c];
    else
        x = ((const unsigned int *)m->data)[c];
    return x < 128 ? (int)x : -1;
}

static int char_ok(const matvar_t *m, size_t numel)
{
    return m->class_type == MAT_C_CHAR && m->rank == 2 && m->data &&
           (m->data_size == 1 || m->data_size == 2 || m->data_size == 4) &&
           m->nbytes >= numel * (size_t)m->data_size;
}

/* Row r of the char matrix m (rows x len, column-major), trailing blanks dropped, into out. */
static pl_status char_row(const char *file, const char *name, int index, const matvar_t *m, size_t r,
                          char out[PL_CTL_NAME], pl_error *err)
{
    char q[PL_CTL_QUOTE];
    size_t rows = m->dims[0], len = m->dims[1];
    while (len > 0 && char_at(m, r + rows * (len - 1)) == ' ') len--;
    if (len >= PL_CTL_NAME)
        return pl_fail(err, PL_E_INVALID,
                       "%s: %s(%d) is longer than %d characters (allowed: the model's names)",
                       pl_ctl_quote(file, q), name, index, PL_CTL_NAME - 1);
    for (size_t j = 0; j < len; j++) {
        int c = char_at(m, r + rows * j);
        if (c < 0)
            return pl_fail(err, PL_E_INVALID,
                           "%s: %s(%d) has a non-ASCII character (allowed: the model's names)",
                           pl_ctl_quote(file, q), name, index);
        out[j] = (char)c;
    }
    out[len] = '\0';
    return PL_OK;
}

static pl_status read_names(const char *file, matvar_t *m, pl_ctl_var *v, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    size_t numel = m->rank == 2 ? m->dims[0] * m->dims[1] : 0;
    if (numel == 0) {
        v->kind = PL_CTL_EMPTY;
        return PL_OK;
    }
    int cell = m->class_type == MAT_C_CELL;
    size_t n = cell ? numel : m->dims[0];
    if (n > INT_MAX)
        return pl_fail(err, PL_E_INVALID, "%s: %s: too many names", pl_ctl_quote(file, q), v->name);
    v->kind = PL_CTL_NAMES;
    v->rows = (int)n;
    v->cols = 1;
    v->str = pl_calloc(n, sizeof *v->str);
    if (!v->str) return pl_fail(err, PL_E_NOMEM, "%s: out of memory", pl_ctl_quote(file, q));
    if (!cell)
        return char_ok(m, numel) ? PL_OK
                                 : pl_fail(err, PL_E_INVALID, "%s: %s: unreadable char array",
                                           pl_ctl_quote(file, q), v->name);
    for (size_t i = 0; i < n; i++) {
        matvar_t *c = Mat_VarGetCell(m, (int)i);
        size_t ce = c && c->rank == 2 ? c->dims[0] * c->dims[1] : 0;
        if (!c || !char_ok(c, ce) || c->dims[0] != 1)
            return pl_fail(err, PL_E_INVALID,
                           "%s: %s{%zu} is not a name (allowed: a cell array of char row vectors)",
                           pl_ctl_quote(file, q), v->name, i + 1);
        pl_status st = char_row(file, v->name, (int)i + 1, c, 0, v->str[i], err);
        if (st) return st;
    }
    return PL_OK;
}

static pl_status read_var(const char *file, matvar_t *m, pl_ctl_var *v, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    const char *fq = pl_ctl_quote(file, q);
    if (m->rank != 2)
        return pl_fail(err, PL_E_INVALID, "%s: %s has %d dimensions (allowed: a 2-D matrix)", fq, v->name,
                       m->rank);
    if (m->dims[0] > INT_MAX || m->dims[1] > INT_MAX)
        return pl_fail(err, PL_E_INVALID, "%s: %s is too large", fq, v->name);
    if (m->class_type == MAT_C_CELL || m->class_type == MAT_C_CHAR) {
        pl_status st = read_names(file, m, v, err);
        if (st || m->class_type == MAT_C_CELL || v->kind == PL_CTL_EMPTY) return st;
        for (size_t r = 0; r < m->dims[0]; r++) {
            st = char_row(file, v->name, (int)r + 1, m, r, v->str[r], err);
            if (st) return st;
        }
        return PL_OK;
    }
    if (m->class_type != MAT_C_DOUBLE || m->isComplex || m->isLogical)
        return pl_fail(err, PL_E_INVALID,
                       "%s: %s is not a real double matrix (allowed: a real double matrix)", fq, v->name);
    size_t rows = m->dims[0], cols = m->dims[1], numel = rows * cols;
    v->rows = (int)rows;
    v->cols = (int)cols;
    v->kind = numel ? PL_CTL_MATRIX : PL_CTL_EMPTY;
    if (numel && (!m->data || m->data_size != (int)sizeof(double) || m->nbytes < numel * sizeof(double)))
        return pl_fail(err, PL_E_INVALID, "%s: %s: unreadable matrix data", fq, v->name);
    v->v = pl_dalloc(numel, err);
    if (!v->v) return PL_E_NOMEM;
    if (numel) memcpy(v->v, m->data, numel * sizeof(double));
    return PL_OK;
}

pl_status pl_ctl_mat_file(const char *path, const char *const *allowed, pl_ctl_vars *out, pl_error *err)
{
    char q[PL_CTL_QUOTE], q2[PL_CTL_QUOTE], list[160];
    const char *fq = pl_ctl_quote(path, q);
    memset(out, 0, sizeof *out);
    pl_ctl_names_list(allowed, list, sizeof list);
    FILE *f = fopen(path, "rb");
    if (!f) return pl_fail(err, PL_E_IO, "%s: cannot read: %s", fq, strerror(errno));
    struct stat sb;
    int isdir = fstat(fileno(f), &sb) == 0 && S_ISDIR(sb.st_mode);
    int empty = fgetc(f) == EOF;
    fclose(f);
    if (isdir) return pl_fail(err, PL_E_IO, "%s: cannot read: %s", fq, strerror(EISDIR));
    if (empty) return pl_fail(err, PL_E_INVALID, "%s: empty file (allowed: a MAT file with %s)", fq, list);
    mat_t *mat = Mat_Open(path, MAT_ACC_RDONLY);
    if (!mat)
        return pl_fail(err, PL_E_INVALID, "%s: not a MAT file (allowed: a MAT file, v5, v7 or v7.3, with %s)",
                       fq, list);
    size_t n = 0;
    char **dir = Mat_GetDir(mat, &n);
    pl_status st = PL_OK;
    for (size_t i = 0; !st && dir && i < n; i++) {
        const char *name = dir[i];
        if (!name) continue;
        int exact = -1, near = -1;
        for (int a = 0; allowed[a]; a++) {
            if (!strcmp(allowed[a], name))
                exact = a;
            else if (!strcasecmp(allowed[a], name))
                near = a;
        }
        if (exact < 0) {
            if (near >= 0)
                st = pl_fail(err, PL_E_INVALID, "%s: variable '%s': names are case-sensitive (allowed: %s)",
                             fq, pl_ctl_quote(name, q2), list);
            continue;
        }
        pl_ctl_var *v = pl_ctl_vars_add(out, path, name, err);
        if (!v) {
            st = PL_E_INVALID;
            break;
        }
        matvar_t *m = Mat_VarRead(mat, name);
        if (!m)
            st = pl_fail(err, PL_E_INVALID, "%s: variable %s cannot be read (allowed: a MAT file with %s)",
                         fq, name, list);
        else
            st = read_var(path, m, v, err);
        Mat_VarFree(m);
    }
    Mat_Close(mat);
    if (st) pl_ctl_vars_free(out);
    return st;
}
