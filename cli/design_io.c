/* The plant, option values, files and pole lists of `piezolink design` and `piezolink reduce`
 * (design_io.h). Files go through the library's atomic pl_outfile; a MAT file is written by matio
 * into a private temporary file first (matio writes only to a named file) and copied into it. */
#define _POSIX_C_SOURCE 200809L
#include "design_io.h"

#include <errno.h>
#include <math.h>
#include <matio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#define TWO_PI 6.28318530717958647692

/* ---- the plant --------------------------------------------------------------------------- */

int cli_plant_load(const pl_system *s, cli_plant *pl)
{
    memset(pl, 0, sizeof *pl);
    pl->s = s;
    pl->nq = pl_system_ndof(s);
    pl->n = 2 * pl->nq;
    pl->m = pl_system_ninputs(s);
    pl->p = pl_system_noutputs(s);
    int n = pl->n, m = pl->m, p = pl->p;
    if (n > PL_EXPORT_MAX_DENSE)
        return cli_fail(CLI_USAGE,
                        "the model has %d states: the dense design is limited to %d (choose fewer "
                        "--modes or --elements)", n, PL_EXPORT_MAX_DENSE);
    size_t nn = (size_t)n * (size_t)n;
    pl->A = calloc(nn + (size_t)n * (size_t)m + (size_t)p * (size_t)n + (size_t)p * (size_t)m, sizeof(double));
    pl->state = calloc((size_t)n, sizeof *pl->state);
    if (!pl->A || !pl->state) {
        cli_plant_free(pl);
        return cli_fail(CLI_RUNTIME, "out of memory for the state space of %d states", n);
    }
    pl->B = pl->A + nn;
    pl->C = pl->B + (size_t)n * (size_t)m;
    pl->D = pl->C + (size_t)p * (size_t)n;
    pl_error e = {0};
    if (pl_system_state_space(s, n, pl->A, pl->B, pl->C, pl->D, &e)) {
        cli_plant_free(pl);
        return cli_report(&e);
    }
    for (int j = 0; j < n; j++) {
        char buf[PL_NAME_LEN];
        pl_system_dof_name(s, j % pl->nq, buf);
        snprintf(pl->state[j], CLI_SIGNAL_LEN, "%s%s", buf, j >= pl->nq ? "_dot" : "");
    }
    return CLI_OK;
}

void cli_plant_free(cli_plant *pl)
{
    free(pl->A);
    free(pl->state);
    pl->A = pl->B = pl->C = pl->D = NULL;
    pl->state = NULL;
}

int cli_plant_condense(const cli_plant *full, cli_plant *cond, int **keep, double **T, double **S)
{
    int nq = full->nq, n = full->n, m = full->m, p = full->p, nf = 0;
    memset(cond, 0, sizeof *cond);
    *keep = NULL, *T = NULL, *S = NULL;
    int *fast = calloc((size_t)nq, sizeof *fast);
    if (!fast) return cli_fail(CLI_RUNTIME, "out of memory");
    for (int i = 0; i < nq; i++) nf += fast[i] = pl_system_dof_is_electrical(full->s, i) != 0;
    int nr = n - 2 * nf;
    size_t rr = (size_t)nr * (size_t)nr;
    cond->A = calloc(rr + (size_t)nr * (size_t)m + (size_t)p * (size_t)nr + (size_t)p * (size_t)m, sizeof(double));
    cond->state = calloc((size_t)nr, sizeof *cond->state);
    *keep = calloc((size_t)nr, sizeof **keep);
    *T = calloc((size_t)n * (size_t)nr, sizeof **T);
    *S = calloc((size_t)n * (size_t)(m ? m : 1), sizeof **S);
    if (!cond->A || !cond->state || !*keep || !*T || !*S) {
        free(fast);
        return cli_fail(CLI_RUNTIME, "out of memory for the condensed model of %d states", nr);
    }
    cond->s = full->s;
    cond->nq = nr / 2, cond->n = nr, cond->m = m, cond->p = p;
    cond->B = cond->A + rr;
    cond->C = cond->B + (size_t)nr * (size_t)m;
    cond->D = cond->C + (size_t)p * (size_t)nr;
    for (int i = 0, r = 0; i < nq; i++)
        if (!fast[i]) {
            (*keep)[r] = i, (*keep)[r + nr / 2] = nq + i;
            snprintf(cond->state[r], CLI_SIGNAL_LEN, "%s", full->state[i]);
            snprintf(cond->state[r + nr / 2], CLI_SIGNAL_LEN, "%s", full->state[nq + i]);
            r++;
        }
    pl_error e = {0};
    int got = 0;
    pl_status st = pl_condense(nq, m, p, full->A, full->B, full->C, full->D, fast, &got, cond->A, cond->B, cond->C,
                               cond->D, *T, *S, &e);
    free(fast);
    return st ? cli_report(&e) : CLI_OK;
}

int cli_plant_signal(const cli_setup *c, const cli_plant *pl, const char *option, const char *arg,
                     const char *name, double *row)
{
    int n = pl->n, nq = pl->nq;
    size_t len = strlen(name);
    int rate = len > 4 && !strcmp(name + len - 4, "_dot");
    memset(row, 0, sizeof(double) * (size_t)n);
    for (int k = 0; k < pl->p; k++) { /* outputs first (as pl_controller_lti reads its inputs) */
        const char *o = pl_system_output_name(pl->s, k);
        size_t ol = strlen(o);
        int exact = !strcmp(o, name);
        if (exact || (rate && ol == len - 4 && !strncmp(o, name, ol))) {
            /* C = [Cq 0]: the output's row on q, or on q' for its rate */
            for (int j = 0; j < nq; j++) row[j + (exact ? 0 : nq)] = pl->C[(size_t)k + (size_t)pl->p * (size_t)j];
            return CLI_OK;
        }
    }
    for (int j = 0; j < n; j++)
        if (!strcmp(pl->state[j], name)) {
            row[j] = 1.0;
            return CLI_OK;
        }
    /* a named output of the state alone (a sensor: voltage:K, strain@X, hub_rate, ...), as the lti
     * controller measures it */
    pl_output *o = NULL;
    pl_error e = {0};
    if (pl_output_parse(pl->s, name, &o, &e) != PL_OK) {
        if (strchr(name, ':') || strchr(name, '@')) return cli_usage(c, "%s %s: %s", option, arg, e.message);
    } else {
        const double *rq = pl_output_row(o, PL_OUTPUT_Q), *rv = pl_output_row(o, PL_OUTPUT_QDOT);
        int accel = pl_output_row(o, PL_OUTPUT_QDDOT) != NULL, input = pl_output_row(o, PL_OUTPUT_U) != NULL;
        for (int j = 0; j < nq; j++) {
            row[j] = rq ? rq[j] : 0.0;
            row[nq + j] = rv ? rv[j] : 0.0;
        }
        pl_output_free(o);
        if (accel || input)
            return cli_usage(c, "%s %s: '%s' depends on %s (allowed: a signal of the state x = [q; q'] alone)", option,
                             arg, name, accel ? "the acceleration q''" : "the inputs u (a feedthrough)");
        return CLI_OK;
    }
    char list[600] = "";
    size_t used = 0;
    for (int k = 0; k < pl->p && used < sizeof list; k++)
        used += (size_t)snprintf(list + used, sizeof list - used, "%s, ", pl_system_output_name(pl->s, k));
    if (used < sizeof list)
        snprintf(list + used, sizeof list - used,
                 "an output + _dot (its rate), a state %s .. %s, or a named output of the state: voltage:K of a "
                 "sensor patch, strain@X, hub_rate, tip_abs, charge:K",
                 pl->state[0], pl->state[n - 1]);
    return cli_usage(c, "%s %s: '%s' is not an output or a state of the model (allowed: %s)", option, arg, name,
                     list);
}

int cli_plant_input(const cli_setup *c, const cli_plant *pl, const char *option, const char *arg,
                    const char *name)
{
    for (int j = 0; j < pl->m; j++)
        if (!strcmp(pl_system_input_name(pl->s, j), name)) return j;
    char list[400] = "";
    size_t used = 0;
    for (int j = 0; j < pl->m && used < sizeof list; j++)
        used += (size_t)snprintf(list + used, sizeof list - used, "%s%s", j ? ", " : "", pl_system_input_name(pl->s, j));
    cli_usage(c, "%s %s: '%s' is not an input of the model (allowed: %s)", option, arg, name, list);
    return -1;
}

/* ---- files ------------------------------------------------------------------------------- */

int cli_file_format_of(const cli_setup *c, const char *path, unsigned allowed, const char *what,
                       cli_file_format *fmt)
{
    static const struct {
        const char *ext;
        cli_file_format f;
    } known[] = {{"mat", CLI_FILE_MAT}, {"json", CLI_FILE_JSON}, {"csv", CLI_FILE_CSV}};
    char list[64] = "";
    size_t used = 0;
    for (int i = 0; i < 3; i++)
        if (allowed & known[i].f)
            used += (size_t)snprintf(list + used, sizeof list - used, "%sFILE.%s", used ? ", " : "", known[i].ext);
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    if (!strcmp(path, "-"))
        return cli_usage(c, "-o -: %s is a file (allowed: %s; the extension picks the format)", what, list);
    for (int i = 0; dot && (!slash || dot > slash) && i < 3; i++)
        if (!strcasecmp(dot + 1, known[i].ext)) {
            if (!(allowed & known[i].f))
                return cli_usage(c, "-o %s: a .%s name for %s (allowed: %s)", path, known[i].ext, what, list);
            *fmt = known[i].f;
            return CLI_OK;
        }
    return cli_usage(c, "-o %s: unknown extension for %s (allowed: %s; the extension picks the format)", path, what,
                     list);
}

static matvar_t *mat_var(const cli_var *v)
{
    size_t dims[2] = {(size_t)v->rows, (size_t)v->cols};
    switch (v->kind) {
    case CLI_VAR_MATRIX:
        return Mat_VarCreate(v->name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, (void *)v->v, MAT_F_DONT_COPY_DATA);
    case CLI_VAR_SCALAR:
        dims[0] = dims[1] = 1;
        return Mat_VarCreate(v->name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, (void *)v->v, MAT_F_DONT_COPY_DATA);
    case CLI_VAR_TEXT:
        dims[0] = 1;
        dims[1] = strlen(v->text);
        return Mat_VarCreate(v->name, MAT_C_CHAR, MAT_T_UINT8, 2, dims, (void *)v->text, MAT_F_DONT_COPY_DATA);
    case CLI_VAR_NAMES: {
        dims[1] = 1; /* a column cell array, as export writes its names */
        matvar_t *cell = Mat_VarCreate(v->name, MAT_C_CELL, MAT_T_CELL, 2, dims, NULL, 0);
        for (int i = 0; cell && i < v->rows; i++) {
            size_t cd[2] = {1, strlen(v->names[i])};
            matvar_t *s = Mat_VarCreate(NULL, MAT_C_CHAR, MAT_T_UINT8, 2, cd, (void *)v->names[i],
                                        MAT_F_DONT_COPY_DATA);
            if (!s) {
                Mat_VarFree(cell);
                return NULL;
            }
            Mat_VarSetCell(cell, i, s);
        }
        return cell;
    }
    }
    return NULL;
}

/* matio into a private temporary file (TMPDIR or /tmp), then its bytes into f. */
static int write_mat(pl_outfile *f, const char *path, const cli_var *vars, int nvars)
{
    const char *dir = getenv("TMPDIR") && *getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp";
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s/piezolink-matXXXXXX", dir);
    int fd = mkstemp(tmp);
    if (fd < 0) return cli_fail(CLI_RUNTIME, "%s: cannot create a temporary file in %s: %s", path, dir, strerror(errno));
    close(fd);
    mat_t *mat = Mat_CreateVer(tmp, NULL, MAT_FT_MAT5);
    int bad = !mat;
    for (int i = 0; !bad && i < nvars; i++) {
        matvar_t *v = mat_var(&vars[i]);
        bad = !v || Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE) != 0;
        Mat_VarFree(v);
    }
    if (mat && Mat_Close(mat) != 0) bad = 1;
    int rc = CLI_OK;
    FILE *in = bad ? NULL : fopen(tmp, "rb");
    if (!in) {
        rc = cli_fail(CLI_RUNTIME, "%s: writing the MAT file failed (temporary %s)", path, tmp);
    } else {
        FILE *out = pl_outfile_stream(f);
        char buf[65536];
        size_t k;
        while ((k = fread(buf, 1, sizeof buf, in)) > 0)
            if (fwrite(buf, 1, k, out) != k) break;
        if (ferror(in)) rc = cli_fail(CLI_RUNTIME, "%s: reading back the temporary %s failed", path, tmp);
        fclose(in);
    }
    unlink(tmp);
    return rc;
}

static cJSON *json_matrix_rows(const cli_var *v)
{
    cJSON *rows = cJSON_CreateArray();
    for (int i = 0; rows && i < v->rows; i++) {
        cJSON *r = cJSON_CreateArray();
        for (int j = 0; r && j < v->cols; j++)
            cJSON_AddItemToArray(r, cli_json_number(v->v[(size_t)i + (size_t)v->rows * (size_t)j]));
        cJSON_AddItemToArray(rows, r);
    }
    return rows;
}

static int write_json(pl_outfile *f, int export_layout, const cli_var *vars, int nvars)
{
    cJSON *doc = cJSON_CreateObject(), *mats = NULL;
    if (doc && export_layout) {
        cJSON_AddStringToObject(doc, "format", "piezolink-export-1");
        mats = cJSON_AddObjectToObject(doc, "matrices");
    }
    for (int i = 0; doc && i < nvars; i++) {
        const cli_var *v = &vars[i];
        if (v->kind == CLI_VAR_SCALAR) {
            cJSON_AddItemToObject(doc, v->name, cli_json_number(v->v[0]));
        } else if (v->kind == CLI_VAR_TEXT) {
            cJSON_AddStringToObject(doc, v->name, v->text);
        } else if (v->kind == CLI_VAR_NAMES) {
            cJSON *a = cJSON_AddArrayToObject(doc, v->name);
            for (int k = 0; a && k < v->rows; k++) cJSON_AddItemToArray(a, cJSON_CreateString(v->names[k]));
        } else if (export_layout) {
            cJSON *m = cJSON_AddObjectToObject(mats, v->name);
            cJSON_AddNumberToObject(m, "rows", v->rows);
            cJSON_AddNumberToObject(m, "cols", v->cols);
            cJSON_AddStringToObject(m, "storage", "dense");
            cJSON_AddItemToObject(m, "data", json_matrix_rows(v));
        } else {
            cJSON_AddItemToObject(doc, v->name, json_matrix_rows(v));
        }
    }
    char *text = doc ? cJSON_PrintUnformatted(doc) : NULL;
    cJSON_Delete(doc);
    if (!text) return cli_fail(CLI_RUNTIME, "out of memory writing JSON");
    FILE *out = pl_outfile_stream(f);
    fputs(text, out);
    fputc('\n', out);
    cJSON_free(text);
    return CLI_OK;
}

int cli_write_vars(pl_outfile *f, const char *path, cli_file_format fmt, int export_layout,
                   const cli_var *vars, int nvars)
{
    if (fmt == CLI_FILE_MAT) return write_mat(f, path, vars, nvars);
    if (fmt == CLI_FILE_JSON) return write_json(f, export_layout, vars, nvars);
    return cli_fail(CLI_RUNTIME, "internal error: %s: no writer for this format", path);
}

/* ---- poles ------------------------------------------------------------------------------- */

/* The continuous pole (of z = re + i im when Ts > 0: s = ln(z)/Ts). */
static void s_of(double re, double im, double Ts, double *sr, double *si)
{
    if (Ts > 0.0) {
        *sr = log(hypot(re, im)) / Ts;
        *si = atan2(im, re) / Ts;
    } else {
        *sr = re;
        *si = im;
    }
}

void cli_print_poles(FILE *out, int n, const double *re, const double *im, double Ts)
{
    if (Ts > 0.0)
        fprintf(out, "%-5s %-22s %-22s %-22s %-22s %-22s %-22s %s\n", "pole", "z_re", "z_im", "s_re_1_s",
                "s_im_rad_s", "omega_rad_s", "freq_Hz", "damping");
    else
        fprintf(out, "%-5s %-22s %-22s %-22s %-22s %s\n", "pole", "re_1_s", "im_rad_s", "omega_rad_s", "freq_Hz",
                "damping");
    for (int k = 0; k < n; k++) {
        double sr, si;
        s_of(re[k], im[k], Ts, &sr, &si);
        double w = hypot(sr, si), zeta = w > 0.0 ? -sr / w : 1.0;
        if (Ts > 0.0) fprintf(out, "%-5d %-22.12g %-22.12g ", k + 1, re[k] + 0.0, im[k] + 0.0);
        else fprintf(out, "%-5d ", k + 1);
        fprintf(out, "%-22.12g %-22.12g %-22.12g %-22.12g %.12g\n", sr + 0.0, si + 0.0, w, w / TWO_PI, zeta);
    }
}

cJSON *cli_json_poles(int n, const double *re, const double *im, double Ts)
{
    cJSON *arr = cJSON_CreateArray();
    for (int k = 0; arr && k < n; k++) {
        double sr, si;
        s_of(re[k], im[k], Ts, &sr, &si);
        double w = hypot(sr, si);
        cJSON *p = cJSON_CreateObject();
        if (Ts > 0.0) {
            cli_json_add_number(p, "z_re", re[k] + 0.0);
            cli_json_add_number(p, "z_im", im[k] + 0.0);
        }
        cli_json_add_number(p, "re", sr + 0.0);
        cli_json_add_number(p, "im", si + 0.0);
        cli_json_add_number(p, "omega_rad_s", w);
        cli_json_add_number(p, "freq_hz", w / TWO_PI);
        cli_json_add_number(p, "damping", w > 0.0 ? -sr / w : 1.0);
        cJSON_AddItemToArray(arr, p);
    }
    return arr;
}

int cli_report_design(const cli_setup *c, const cli_plant *pl, const pl_error *e)
{
    const char *msg = e->message[0] ? e->message : pl_status_name(e->status);
    const char *x = strstr(msg, "state x[");
    int k = -1, used = 0;
    if (x && sscanf(x, "state x[%d]%n", &k, &used) == 1 && used > 0 && k >= 0 && k < pl->n)
        fprintf(stderr, "piezolink: %s: %.*s = %s%s\n", c->spec->name, (int)(x - msg) + used, msg, pl->state[k],
                x + used);
    else
        fprintf(stderr, "piezolink: %s: %s\n", c->spec->name, msg);
    return cli_status_code(e->status);
}
