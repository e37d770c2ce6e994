/* Controller files in JSON (cJSON): one object whose members are the variables, a matrix as an
 * array of rows ([[1, 2], [3, 4]]; a flat array is one row, a number a 1 x 1 matrix, [] empty)
 * and a list of names as an array of strings. */
#include "control_io.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

/* cJSON's parser records its error position in one process-wide variable (cJSON_GetErrorPtr),
 * written by every call, so two threads parsing at once race on it. This lock serializes the
 * parse (not the reading of the parsed document): the library's only shared object, and it holds
 * no data of piezolink's. */
static pthread_mutex_t cjson_parse_lock = PTHREAD_MUTEX_INITIALIZER;

static int is_allowed(const char *const *allowed, const char *name)
{
    for (int i = 0; allowed[i]; i++)
        if (!strcmp(allowed[i], name)) return 1;
    return 0;
}

/* The number at (i, j) (0-based) of matrix `name`: finite, else an error. */
static pl_status number_at(const char *file, const char *name, const cJSON *x, int i, int j, double *out,
                           pl_error *err)
{
    char q[PL_CTL_QUOTE];
    if (!cJSON_IsNumber(x))
        return pl_fail(err, PL_E_INVALID, "%s: %s(%d,%d) is not a number (allowed: finite numbers)",
                       pl_ctl_quote(file, q), name, i + 1, j + 1);
    if (!isfinite(x->valuedouble))
        return pl_fail(err, PL_E_INVALID, "%s: %s(%d,%d) = %g: not finite (allowed: finite numbers)",
                       pl_ctl_quote(file, q), name, i + 1, j + 1, x->valuedouble);
    *out = x->valuedouble;
    return PL_OK;
}

static pl_status read_names(const char *file, const cJSON *a, pl_ctl_var *v, pl_error *err)
{
    char q[PL_CTL_QUOTE], q2[PL_CTL_QUOTE];
    int n = cJSON_IsString(a) ? 1 : cJSON_GetArraySize(a);
    v->kind = PL_CTL_NAMES;
    v->rows = n;
    v->cols = 1;
    v->str = pl_calloc((size_t)n + 1, sizeof *v->str);
    if (!v->str) return pl_fail(err, PL_E_NOMEM, "%s: out of memory", pl_ctl_quote(file, q));
    for (int i = 0; i < n; i++) {
        const cJSON *e = cJSON_IsString(a) ? a : cJSON_GetArrayItem(a, i);
        if (!cJSON_IsString(e))
            return pl_fail(err, PL_E_INVALID, "%s: %s(%d) is not a string (allowed: an array of names)",
                           pl_ctl_quote(file, q), v->name, i + 1);
        if (strlen(e->valuestring) >= PL_CTL_NAME)
            return pl_fail(err, PL_E_INVALID,
                           "%s: %s(%d) = '%s': longer than %d characters (allowed: the model's names)",
                           pl_ctl_quote(file, q), v->name, i + 1, pl_ctl_quote(e->valuestring, q2),
                           PL_CTL_NAME - 1);
        snprintf(v->str[i], sizeof v->str[i], "%s", e->valuestring);
    }
    return PL_OK;
}

static pl_status read_matrix(const char *file, const cJSON *a, pl_ctl_var *v, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    v->kind = PL_CTL_MATRIX;
    if (cJSON_IsNumber(a)) {
        v->rows = v->cols = 1;
        v->v = pl_dalloc(1, err);
        if (!v->v) return PL_E_NOMEM;
        return number_at(file, v->name, a, 0, 0, v->v, err);
    }
    int n = cJSON_GetArraySize(a);
    const cJSON *first = cJSON_GetArrayItem(a, 0);
    int nested = cJSON_IsArray(first);
    int rows = nested ? n : 1, cols = nested ? cJSON_GetArraySize(first) : n;
    v->rows = rows;
    v->cols = cols;
    if ((size_t)rows * (size_t)cols == 0) v->kind = PL_CTL_EMPTY;
    v->v = pl_dalloc((size_t)rows * (size_t)cols, err);
    if (!v->v) return PL_E_NOMEM;
    for (int i = 0; i < rows; i++) {
        const cJSON *row = nested ? cJSON_GetArrayItem(a, i) : a;
        if (nested && !cJSON_IsArray(row))
            return pl_fail(err, PL_E_INVALID,
                           "%s: %s row %d is not an array (allowed: an array of rows of numbers)",
                           pl_ctl_quote(file, q), v->name, i + 1);
        int m = cJSON_GetArraySize(row);
        if (m != cols)
            return pl_fail(err, PL_E_INVALID,
                           "%s: %s row %d has %d values, row 1 has %d (allowed: rows of equal length)",
                           pl_ctl_quote(file, q), v->name, i + 1, m, cols);
        int j = 0;
        for (const cJSON *x = row->child; x; x = x->next, j++) {
            if (!nested && cJSON_IsArray(x))
                return pl_fail(
                    err, PL_E_INVALID,
                    "%s: %s(1,%d) is an array in a row of numbers (allowed: an array of rows of numbers)",
                    pl_ctl_quote(file, q), v->name, j + 1);
            pl_status st =
                number_at(file, v->name, x, i, j, &v->v[(size_t)i + (size_t)rows * (size_t)j], err);
            if (st) return st;
        }
    }
    return PL_OK;
}

/* An array of strings (or one string) is a list of names; numbers and arrays of them a matrix. */
static int is_names(const cJSON *a)
{
    if (cJSON_IsString(a)) return 1;
    const cJSON *first = cJSON_IsArray(a) ? cJSON_GetArrayItem(a, 0) : NULL;
    return cJSON_IsString(first);
}

pl_status pl_ctl_json_text(const char *file, const char *text, size_t len, const char *const *allowed,
                           pl_ctl_vars *out, pl_error *err)
{
    char q[PL_CTL_QUOTE], q2[PL_CTL_QUOTE], list[160];
    memset(out, 0, sizeof *out);
    pl_ctl_names_list(allowed, list, sizeof list);
    if (pl_ctl_blank(text, len))
        return pl_fail(err, PL_E_INVALID, "%s: empty file (allowed: a JSON object with %s)",
                       pl_ctl_quote(file, q), list);
    const char *end = NULL;
    pthread_mutex_lock(&cjson_parse_lock);
    cJSON *doc = cJSON_ParseWithLengthOpts(text, len, &end, 0);
    pthread_mutex_unlock(&cjson_parse_lock);
    if (!doc) {
        size_t at = end && end >= text && end <= text + len ? (size_t)(end - text) : 0;
        return pl_fail(err, PL_E_INVALID, "%s: not valid JSON at byte %zu (allowed: a JSON object with %s)",
                       pl_ctl_quote(file, q), at, list);
    }
    pl_status st = PL_OK;
    size_t used = end && end >= text && end <= text + len ? (size_t)(end - text) : len;
    if (!pl_ctl_blank(text + used, len - used))
        st = pl_fail(err, PL_E_INVALID,
                     "%s: text after the JSON object at byte %zu (allowed: one JSON object)",
                     pl_ctl_quote(file, q), used);
    else if (!cJSON_IsObject(doc))
        st = pl_fail(err, PL_E_INVALID, "%s: not a JSON object (allowed: a JSON object with %s)",
                     pl_ctl_quote(file, q), list);
    for (const cJSON *m = doc->child; !st && m; m = m->next) {
        const char *name = m->string ? m->string : "";
        if (!is_allowed(allowed, name)) {
            st = pl_fail(err, PL_E_INVALID, "%s: unknown variable '%s' (allowed: %s)", pl_ctl_quote(file, q),
                         pl_ctl_quote(name, q2), list);
            break;
        }
        pl_ctl_var *v = pl_ctl_vars_add(out, file, name, err);
        if (!v) {
            st = PL_E_INVALID;
            break;
        }
        if (cJSON_IsArray(m) && cJSON_GetArraySize(m) == 0) {
            v->kind = PL_CTL_EMPTY;
            continue;
        }
        if (is_names(m))
            st = read_names(file, m, v, err);
        else if (cJSON_IsArray(m) || cJSON_IsNumber(m))
            st = read_matrix(file, m, v, err);
        else
            st = pl_fail(
                err, PL_E_INVALID,
                "%s: %s is neither a matrix nor a list of names (allowed: numbers, arrays of rows of numbers, arrays of strings)",
                pl_ctl_quote(file, q), name);
    }
    cJSON_Delete(doc);
    if (st) pl_ctl_vars_free(out);
    return st;
}
