/* Export of the linearized model at rest (or about a steady spin, pl_model_options.spin_rate): the second-order matrices in the paper's coordinates q
 * and the first-order state space (pl_system_state_space), to MAT5 (matio), JSON (cJSON) or CSV.
 *
 * In q the FEM matrices are the z bands (T leaves the elastic block unchanged) plus a dense hub
 * row and column: M z_rigid for the mass, zero for the stiffness (a rigid rotation stores no
 * energy; K z_rigid is rounding, and it is set to exactly zero, as in freq.c). The reduced FEM's
 * K_red = KM - KC' KE^-1 KC is dense: it is written dense only for small models and always in
 * its augmented form KM, KC, KE (sparse). The first-order form is dense, and refused above a
 * stated number of states.
 */
#define _POSIX_C_SOURCE 200809L
#include "export_reduced.h"
#include "outfile.h"
#include "system.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define EX_MAX_ITEMS 64

enum { EX_DENSE, EX_SPARSE, EX_STRINGS, EX_TEXT };

typedef struct ex_item {
    char name[24];
    int kind, rows, cols;
    double *v;          /* dense: rows x cols column-major; sparse: nnz values */
    int *ri, *cp;       /* sparse CSC: row of each value, column pointers (cols + 1) */
    size_t nnz;
    char (*str)[2 * PL_NAME_LEN]; /* strings: rows entries */
    char *text;
} ex_item;

typedef struct ex_doc {
    ex_item it[EX_MAX_ITEMS];
    int n;
} ex_doc;

static void doc_free(ex_doc *d)
{
    for (int i = 0; i < d->n; i++) {
        pl_free(d->it[i].v);
        pl_free(d->it[i].ri);
        pl_free(d->it[i].cp);
        pl_free(d->it[i].str);
        pl_free(d->it[i].text);
    }
    d->n = 0;
}

static ex_item *doc_add(ex_doc *d, const char *name, int kind, int rows, int cols)
{
    if (d->n >= EX_MAX_ITEMS) return NULL;
    ex_item *it = &d->it[d->n++];
    memset(it, 0, sizeof *it);
    snprintf(it->name, sizeof it->name, "%s", name);
    it->kind = kind;
    it->rows = rows;
    it->cols = cols;
    return it;
}

static int is_alg(const pl_system *s, int i) { return s->alg && s->alg[i]; }

static pl_status add_dense(ex_doc *d, const char *name, int rows, int cols, const double *src, pl_error *err)
{
    ex_item *it = doc_add(d, name, EX_DENSE, rows, cols);
    if (!it) return pl_fail(err, PL_E_NOMEM, "export: too many variables");
    it->v = pl_dalloc((size_t)rows * (size_t)cols + 1, err);
    if (!it->v) return PL_E_NOMEM;
    if (src) memcpy(it->v, src, sizeof(double) * (size_t)rows * (size_t)cols);
    return PL_OK;
}

static pl_status add_text(ex_doc *d, const char *name, const char *text, pl_error *err)
{
    ex_item *it = doc_add(d, name, EX_TEXT, 1, (int)strlen(text));
    if (!it) return pl_fail(err, PL_E_NOMEM, "export: too many variables");
    it->text = pl_malloc(strlen(text) + 1);
    if (!it->text) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    strcpy(it->text, text);
    return PL_OK;
}

/* fn NULL: the coordinate names (pl_system_dof_name, computed into a buffer). */
typedef const char *(*name_fn)(const pl_system *, int);
static pl_status add_strings(ex_doc *d, const char *name, const pl_system *s, int n, name_fn fn,
                             const char *suffix, int twice, pl_error *err)
{
    int rows = twice ? 2 * n : n;
    ex_item *it = doc_add(d, name, EX_STRINGS, rows, 1);
    if (!it) return pl_fail(err, PL_E_NOMEM, "export: too many variables");
    it->str = pl_calloc((size_t)rows + 1, sizeof *it->str);
    if (!it->str) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    for (int i = 0; i < rows; i++) {
        char buf[PL_NAME_LEN];
        const char *base = fn ? fn(s, i % n) : pl_system_dof_name(s, i % n, buf);
        if (i < n) snprintf(it->str[i], sizeof it->str[i], "%s", base);
        else if (!strcmp(suffix, "unit/s")) /* rate of a coordinate: unit per second */
            snprintf(it->str[i], sizeof it->str[i], "%s/s", base);
        else snprintf(it->str[i], sizeof it->str[i], "%s%s", base, suffix);
    }
    return PL_OK;
}

/* The names (units: 1) of the system's outputs, then of the named outputs. */
static pl_status add_output_strings(ex_doc *d, const char *name, const pl_system *s,
                                    const pl_export_options *o, int units, pl_error *err)
{
    int rows = s->ny + o->n_outputs;
    ex_item *it = doc_add(d, name, EX_STRINGS, rows, 1);
    if (!it) return pl_fail(err, PL_E_NOMEM, "export: too many variables");
    it->str = pl_calloc((size_t)rows + 1, sizeof *it->str);
    if (!it->str) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    for (int i = 0; i < rows; i++) {
        const pl_output *y = i >= s->ny ? o->outputs[i - s->ny] : NULL;
        const char *v = y ? (units ? pl_output_unit(y) : pl_output_name(y))
                          : (units ? pl_system_output_unit(s, i) : pl_system_output_name(s, i));
        snprintf(it->str[i], sizeof it->str[i], "%s", v);
    }
    return PL_OK;
}

/* Adds rows ny.. of a (ny + no) x cols matrix M: row `which` of each named output (NULL: 0).
 * Returns whether any was nonzero. */
static int named_rows(const pl_system *s, const pl_export_options *o, int which, double *M, int cols)
{
    int rows = s->ny + o->n_outputs, any = 0;
    for (int k = 0; k < o->n_outputs; k++) {
        const double *r = pl_output_row(o->outputs[k], which);
        if (!r) continue;
        any = 1;
        for (int j = 0; j < cols; j++) M[(size_t)(s->ny + k) + (size_t)rows * (size_t)j] = r[j];
    }
    return any;
}

/* Sparse block of a q-space matrix: rows/cols are the dynamic (set 0) or condensed (set 1)
 * coordinates; band entries from `b` scaled by `fac`, hub column/row from hubv, hub-hub hubhub. */
static pl_status add_sparse(ex_doc *d, const char *name, const pl_system *s, const pl_band *b, double fac,
                            double facm, int rowset, int colset, const double *hubv, double hubhub, const int *idx,
                            pl_error *err)
{
    int nz = s->nz, k = s->k, h = s->hub;
    int rows = 0, cols = 0;
    for (int i = 0; i < nz; i++) {
        if (is_alg(s, i) == rowset) rows++;
        if (is_alg(s, i) == colset) cols++;
    }
    ex_item *it = doc_add(d, name, EX_SPARSE, rows, cols);
    if (!it) return pl_fail(err, PL_E_NOMEM, "export: too many variables");
    size_t cap = (size_t)(2 * k + 2) * (size_t)cols + (size_t)rows + 1;
    it->v = pl_dalloc(cap, err);
    it->ri = pl_calloc(cap, sizeof(int));
    it->cp = pl_calloc((size_t)cols + 1, sizeof(int));
    if (!it->v || !it->ri || !it->cp) return pl_fail(err, PL_E_NOMEM, "export: out of memory for %s", name);
    size_t nnz = 0;
    int c = 0;
    for (int j = 0; j < nz; j++) {
        if (is_alg(s, j) != colset) continue;
        it->cp[c++] = (int)nnz;
        if (j == h) { /* dense hub column */
            for (int i = 0; i < nz; i++) {
                if (is_alg(s, i) != rowset) continue;
                double v = i == h ? hubhub : hubv[i];
                if (v != 0.0) it->ri[nnz] = idx[i], it->v[nnz++] = v;
            }
            continue;
        }
        if (rowset == 0 && hubv[j] != 0.0) it->ri[nnz] = idx[h], it->v[nnz++] = hubv[j];
        for (int i = j - k < 1 ? 1 : j - k; i <= j + k && i < nz; i++) {
            if (i == h || is_alg(s, i) != rowset) continue;
            double v = fac * PL_BAND_AT(b, i, j);
            if (facm != 0.0 && !is_alg(s, i) && !is_alg(s, j)) v += facm * PL_BAND_AT(&s->M0, i, j);
            if (v != 0.0) it->ri[nnz] = idx[i], it->v[nnz++] = v;
        }
    }
    it->cp[cols] = (int)nnz;
    it->nnz = nnz;
    return PL_OK;
}

static void sparse_to_dense(const ex_item *it, double *out)
{
    memset(out, 0, sizeof(double) * (size_t)it->rows * (size_t)it->cols);
    for (int j = 0; j < it->cols; j++)
        for (int p = it->cp[j]; p < it->cp[j + 1]; p++) out[(size_t)it->ri[p] + (size_t)it->rows * (size_t)j] = it->v[p];
}

/* Replaces a sparse item by its dense form (the AMM, whose matrices are full). */
static pl_status densify(ex_item *it, pl_error *err)
{
    double *v = pl_dalloc((size_t)it->rows * (size_t)it->cols + 1, err);
    if (!v) return PL_E_NOMEM;
    sparse_to_dense(it, v);
    pl_free(it->v);
    pl_free(it->ri);
    pl_free(it->cp);
    it->ri = it->cp = NULL;
    it->v = v;
    it->kind = EX_DENSE;
    return PL_OK;
}

/* Collects every variable of the export. */
/* The modal state space (pl_export_modal) in place of the full one in the items A, B, C, D
 * (their buffers are larger), its state names eta0.., eta0_dot.. and the shapes and frequencies. */
static pl_status modal_items(ex_doc *d, const pl_system *s, int order, int ny, ex_item *A, ex_item *B,
                             ex_item *C, ex_item *D, pl_error *err)
{
    int n = s->nq, nu = s->nu, m = order + 1, nx = 2 * m;
    size_t sz = (size_t)nx * (size_t)nx + (size_t)nx * (size_t)nu + (size_t)ny * (size_t)nx + (size_t)ny * (size_t)nu;
    double *w = pl_dalloc(sz + (size_t)n * (size_t)m + (size_t)m + 1, err);
    if (!w) return PL_E_NOMEM;
    double *Am = w, *Bm = Am + (size_t)nx * (size_t)nx, *Cm = Bm + (size_t)nx * (size_t)nu;
    double *Dm = Cm + (size_t)ny * (size_t)nx, *Phi = Dm + (size_t)ny * (size_t)nu, *om = Phi + (size_t)n * (size_t)m;
    pl_status st = pl_export_modal(s, order, ny, A->v, B->v, C->v, D->v, Am, Bm, Cm, Dm, Phi, om, err);
    if (!st) {
        memcpy(A->v, Am, sizeof(double) * (size_t)nx * (size_t)nx);
        memcpy(B->v, Bm, sizeof(double) * (size_t)nx * (size_t)nu);
        memcpy(C->v, Cm, sizeof(double) * (size_t)ny * (size_t)nx);
        memcpy(D->v, Dm, sizeof(double) * (size_t)ny * (size_t)nu);
        A->rows = A->cols = B->rows = C->cols = nx;
        st = add_dense(d, "modal_shapes", n, m, Phi, err);
        if (!st) st = add_dense(d, "modal_omega", m, 1, om, err);
    }
    pl_free(w);
    if (st) return st;
    ex_item *nm = doc_add(d, "state_names", EX_STRINGS, nx, 1), *un = nm ? doc_add(d, "state_units", EX_STRINGS, nx, 1) : NULL;
    if (!nm || !un) return pl_fail(err, PL_E_NOMEM, "export: too many variables");
    nm->str = pl_calloc((size_t)nx + 1, sizeof *nm->str);
    un->str = pl_calloc((size_t)nx + 1, sizeof *un->str);
    if (!nm->str || !un->str) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    for (int i = 0; i < nx; i++) {
        snprintf(nm->str[i], sizeof nm->str[i], "eta%d%s", i % m, i < m ? "" : "_dot");
        snprintf(un->str[i], sizeof un->str[i], "%s", i < m ? "kg^0.5 m" : "kg^0.5 m/s");
    }
    return PL_OK;
}

static pl_status collect(const pl_system *s, const pl_export_options *o, ex_doc *d, pl_error *err)
{
    int n = s->nq, nz = s->nz, nu = s->nu, ny0 = s->ny, ny = ny0 + (o->n_outputs > 0 ? o->n_outputs : 0);
    int limit = o->max_dense_states > 0 ? o->max_dense_states : PL_EXPORT_MAX_DENSE;
    int reduced = s->opt.kind == PL_MODEL_FEM, amm = s->opt.kind == PL_MODEL_AMM;
    for (int k = 0; k < o->n_outputs; k++)
        if (!o->outputs || !o->outputs[k] || pl_output_system(o->outputs[k]) != s)
            return pl_fail(err, PL_E_INVALID, "export: named output %d is missing or made for another system", k + 1);
    if (o->modal_order < 0 || o->modal_order > n - 1)
        return pl_fail(err, PL_E_INVALID, "export modal order = %d: out of range (allowed: 0 full, 1 to %d elastic modes)",
                       o->modal_order, n - 1);
    if (!(isfinite(o->sample_time) && o->sample_time >= 0.0))
        return pl_fail(err, PL_E_INVALID, "export sample time = %g s: out of range (allowed: 0 continuous, > 0 s)",
                       o->sample_time);
    if (o->second_order_only && (o->modal_order > 0 || o->sample_time > 0.0))
        return pl_fail(err, PL_E_INVALID, "export: a %s state space needs the first-order form (not with second_order_only)",
                       o->modal_order > 0 ? "modal" : "discrete");
    if (!o->second_order_only && 2 * n > limit)
        return pl_fail(err, PL_E_INVALID,
                       "dense state space of %d states refused (limit %d): write the sparse second-order "
                       "form only (piezolink export --second-order; pl_export_options.second_order_only) "
                       "or raise the limit (--max-dense)", 2 * n, limit);
    int dense_red = n <= limit; /* K_red and a modal D dense only while small */
    pl_status st = PL_OK;
    double *zr = pl_dalloc(4 * (size_t)nz, err);
    int *idx = pl_calloc((size_t)nz, sizeof(int));
    double *dense = NULL;
    if (!zr || !idx) {
        pl_free(zr);
        pl_free(idx);
        return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    }
    double *m = zr + nz, *zero = m + nz, *col = zero + nz, J = 0.0; /* col: a dense B or C */
    int free_rot = 0;
    pl_sys_rigid(s, zr, m, &J, &free_rot);
    if (!free_rot) {
        st = pl_fail(err, PL_E_NUMERIC, "export: the rigid rotation is not free of stiffness (K z_rigid != 0)");
        goto out;
    }
    for (int i = 0, a = 0, q = 0; i < nz; i++) idx[i] = is_alg(s, i) ? a++ : q++;

    char info[1024], about[160] = "at rest";
    if (s->opt.spin_rate != 0.0) /* K - Omega^2 G (pl_model_options.spin_rate) */
        snprintf(about, sizeof about, "about the steady spin theta' = %.17g rad/s (geometric stiffening "
                 "%s; theta relative to the spinning frame)", s->opt.spin_rate, s->opt.stiffening ? "on" : "off");
    snprintf(info, sizeof info,
             "piezolink %s: %s model (size %d) linearized %s. Second order: Mq q'' + Dq q' + Kq q = Bq u, "
             "y = Cq q. First order: x = [q; q'], x' = A x + B u, y = C x + D u.%s",
             pl_version(), amm ? "amm" : reduced ? "fem (reduced)" : "fem-full", s->opt.size, about,
             reduced ? " Reduced FEM: Kq = KM - KC' * (KE \\ KC), Bq = BM - KC' * (KE \\ BE); "
                       "[KM KC'; KC KE] [q; e] = [BM; BE] u with e the condensed electrical coordinates." : "");
    if (o->modal_order > 0 || o->sample_time > 0.0) { /* what A, B, C, D are */
        size_t len = strlen(info);
        char kind[200] = "";
        if (o->modal_order > 0)
            snprintf(kind, sizeof kind, " Modal: x = [eta; eta'] of the rigid and the first %d elastic modes (q ~ "
                     "modal_shapes eta), the others' static flexibility in D.", o->modal_order);
        if (o->sample_time > 0.0)
            snprintf(kind + strlen(kind), sizeof kind - strlen(kind),
                     " Discrete (zero-order hold, T = %.17g s): x[k+1] = A x[k] + B u[k].", o->sample_time);
        snprintf(info + len, sizeof info - len, "%s", kind);
    }
    if ((st = add_text(d, "info", info, err))) goto out;
    if ((st = add_text(d, "model", amm ? "amm" : reduced ? "fem" : "fem-full", err))) goto out;
    double meta[3] = {(double)s->opt.size, s->beta_K, s->alpha_M};
    if ((st = add_dense(d, "size", 1, 1, &meta[0], err))) goto out;
    if ((st = add_dense(d, "beta_K", 1, 1, &meta[1], err))) goto out;
    if (s->alpha_M != 0.0 && (st = add_dense(d, "alpha_M", 1, 1, &meta[2], err))) goto out;
    if (s->opt.spin_rate != 0.0 && (st = add_dense(d, "spin_rate", 1, 1, &s->opt.spin_rate, err))) goto out;
    if ((st = add_strings(d, "dof_names", s, n, NULL, "", 0, err))) goto out;
    if ((st = add_strings(d, "dof_units", s, n, pl_system_dof_unit, "", 0, err))) goto out;
    if ((st = add_strings(d, "input_names", s, nu, pl_system_input_name, "", 0, err))) goto out;
    if ((st = add_strings(d, "input_units", s, nu, pl_system_input_unit, "", 0, err))) goto out;
    if ((st = add_output_strings(d, "output_names", s, o, 0, err))) goto out;
    if ((st = add_output_strings(d, "output_units", s, o, 1, err))) goto out;

    /* Mq: band + hub row/column M z_rigid, hub-hub J_total */
    if ((st = add_sparse(d, "Mq", s, &s->M0, 1.0, 0.0, 0, 0, m, J, idx, err))) goto out;
    memset(zero, 0, sizeof(double) * (size_t)nz);
    if (!reduced) {
        if ((st = add_sparse(d, "Kq", s, &s->K, 1.0, 0.0, 0, 0, zero, 0.0, idx, err))) goto out;
        if (s->nr == 0) { /* D = alpha_M M0 + beta_K K: the hub column alpha_M M z_rigid */
            for (int i = 0; i < nz; i++) zero[i] = s->alpha_M * m[i];
            st = add_sparse(d, "Dq", s, &s->K, s->beta_K, s->alpha_M, 0, 0, zero, s->alpha_M * J, idx, err);
            memset(zero, 0, sizeof(double) * (size_t)nz);
            if (st) goto out;
        }
    } else {
        if ((st = add_sparse(d, "KM", s, &s->K, 1.0, 0.0, 0, 0, zero, 0.0, idx, err))) goto out;
        if ((st = add_sparse(d, "KC", s, &s->K, 1.0, 0.0, 1, 0, zero, 0.0, idx, err))) goto out;
        if ((st = add_sparse(d, "KE", s, &s->K, 1.0, 0.0, 1, 1, zero, 0.0, idx, err))) goto out;
    }
    /* Bq (condensed) and Cq, O(N) each */
    ex_item *Bq = NULL, *Cq = NULL;
    if ((st = add_dense(d, "Bq", n, nu, NULL, err))) goto out;
    Bq = &d->it[d->n - 1];
    if ((st = pl_system_dense(s, n, NULL, NULL, NULL, Bq->v, NULL, err))) goto out;
    if ((st = add_dense(d, "Cq", ny, n, NULL, err))) goto out;
    Cq = &d->it[d->n - 1];
    if (ny == ny0) pl_sys_output_matrix(s, zr, Cq->v, col);
    else {
        double *c0 = pl_dalloc((size_t)ny0 * (size_t)n + 1, err);
        if (!c0) {
            st = PL_E_NOMEM;
            goto out;
        }
        pl_sys_output_matrix(s, zr, c0, col);
        for (int j = 0; j < n; j++)
            for (int i = 0; i < ny0; i++) Cq->v[(size_t)i + (size_t)ny * (size_t)j] = c0[(size_t)i + (size_t)ny0 * (size_t)j];
        pl_free(c0);
        named_rows(s, o, PL_OUTPUT_Q, Cq->v, n);
        /* the rows on q', q'' and u, where some output has one */
        static const char *const extra[] = {"Cv", "Ca", "Du"};
        for (int w = PL_OUTPUT_QDOT; w <= PL_OUTPUT_U; w++) {
            int any = 0;
            for (int k = 0; k < o->n_outputs; k++) any |= pl_output_row(o->outputs[k], w) != NULL;
            if (!any) continue;
            int cols = w == PL_OUTPUT_U ? nu : n;
            if ((st = add_dense(d, extra[w - 1], ny, cols, NULL, err))) goto out;
            named_rows(s, o, w, d->it[d->n - 1].v, cols);
        }
    }
    if (reduced) { /* BM, BE: the uncondensed load */
        ex_item *BM, *BE;
        if ((st = add_dense(d, "BM", n, nu, NULL, err))) goto out;
        BM = &d->it[d->n - 1];
        if ((st = add_dense(d, "BE", s->n_alg, nu, NULL, err))) goto out;
        BE = &d->it[d->n - 1];
        for (int j = 0; j < nu; j++) {
            const double *b = col;
            pl_spvec_to_dense(&s->B[j], col, nz);
            double bh = 0.0;
            for (int i = 0; i < nz; i++) bh += zr[i] * b[i];
            for (int i = 0; i < nz; i++) {
                double v = i == s->hub ? bh : b[i];
                if (is_alg(s, i)) BE->v[(size_t)idx[i] + (size_t)s->n_alg * (size_t)j] = v;
                else BM->v[(size_t)idx[i] + (size_t)n * (size_t)j] = v;
            }
        }
    }
    /* dense K_red and D where they are not banded */
    if ((reduced || s->nr > 0) && dense_red) {
        dense = pl_dalloc(2 * (size_t)n * (size_t)n, err);
        if (!dense) {
            st = PL_E_NOMEM;
            goto out;
        }
        double *Kd = dense, *Dd = dense + (size_t)n * (size_t)n;
        if ((st = pl_system_dense(s, n, NULL, Dd, Kd, NULL, NULL, err))) goto out;
        for (int i = 0; i < n; i++) { /* rigid rotation: no stiffness, no damping but alpha M */
            Kd[i] = Kd[(size_t)i * (size_t)n] = 0.0;
            Dd[i] = Dd[(size_t)i * (size_t)n] = 0.0;
        }
        if (s->alpha_M != 0.0)
            for (int i = 0; i < nz; i++) {
                if (is_alg(s, i)) continue;
                size_t a = (size_t)idx[i], hq = (size_t)idx[s->hub];
                Dd[a + (size_t)n * hq] = Dd[hq + (size_t)n * a] = s->alpha_M * (i == s->hub ? J : m[i]);
            }
        if (reduced && (st = add_dense(d, "Kq", n, n, Kd, err))) goto out;
        if ((st = add_dense(d, "Dq", n, n, Dd, err))) goto out;
    }
    if (s->nr > 0) { /* modal damping factors, D_modal = Umodal diag(cmodal) Umodal' */
        ex_item *U;
        if ((st = add_dense(d, "Umodal", n, s->nr, NULL, err))) goto out;
        U = &d->it[d->n - 1];
        for (int r = 0; r < s->nr; r++) {
            const double *u = &s->U[(size_t)r * (size_t)nz];
            double uh = 0.0;
            for (int i = 0; i < nz; i++)
                if (!is_alg(s, i)) uh += zr[i] * u[i];
            for (int i = 0; i < nz; i++)
                if (!is_alg(s, i)) U->v[(size_t)idx[i] + (size_t)n * (size_t)r] = i == s->hub ? uh : u[i];
        }
        if ((st = add_dense(d, "cmodal", s->nr, 1, s->c, err))) goto out;
    }
    if (amm)
        for (int i = 0; i < d->n; i++)
            if (d->it[i].kind == EX_SPARSE && (st = densify(&d->it[i], err))) goto out;

    if (!o->second_order_only) { /* first order, dense */
        ex_item *A, *B, *C, *D;
        if ((st = add_dense(d, "A", 2 * n, 2 * n, NULL, err))) goto out;
        A = &d->it[d->n - 1];
        if ((st = add_dense(d, "B", 2 * n, nu, NULL, err))) goto out;
        B = &d->it[d->n - 1];
        if ((st = add_dense(d, "C", ny, 2 * n, NULL, err))) goto out;
        C = &d->it[d->n - 1];
        if ((st = add_dense(d, "D", ny, nu, NULL, err))) goto out;
        D = &d->it[d->n - 1];
        if (ny == ny0) {
            if ((st = pl_system_state_space(s, limit, A->v, B->v, C->v, D->v, err))) goto out;
        } else { /* C = [Cq + Ca A21, Cv + Ca A22], D = Du + Ca B2 for the named outputs */
            size_t n2 = 2 * (size_t)n;
            double *c0 = pl_dalloc((size_t)ny0 * (n2 + (size_t)nu) + 1, err);
            if (!c0) {
                st = PL_E_NOMEM;
                goto out;
            }
            st = pl_system_state_space(s, limit, A->v, B->v, c0, c0 + (size_t)ny0 * n2, err);
            for (size_t j = 0; !st && j < n2; j++)
                for (int i = 0; i < ny0; i++) C->v[(size_t)i + (size_t)ny * j] = c0[(size_t)i + (size_t)ny0 * j];
            pl_free(c0);
            if (st) goto out;
            for (int k = 0; k < o->n_outputs; k++) {
                const pl_output *y = o->outputs[k];
                const double *r0 = pl_output_row(y, PL_OUTPUT_Q), *r1 = pl_output_row(y, PL_OUTPUT_QDOT);
                const double *r2 = pl_output_row(y, PL_OUTPUT_QDDOT), *du = pl_output_row(y, PL_OUTPUT_U);
                size_t row = (size_t)(ny0 + k), ld = (size_t)ny;
                for (size_t j = 0; j < n2; j++) {
                    double v = j < (size_t)n ? (r0 ? r0[j] : 0.0) : (r1 ? r1[j - (size_t)n] : 0.0);
                    for (size_t i = 0; r2 && i < (size_t)n; i++) v += r2[i] * A->v[(size_t)n + i + n2 * j];
                    C->v[row + ld * j] = v;
                }
                for (size_t j = 0; j < (size_t)nu; j++) {
                    double v = du ? du[j] : 0.0;
                    for (size_t i = 0; r2 && i < (size_t)n; i++) v += r2[i] * B->v[(size_t)n + i + n2 * j];
                    D->v[row + ld * j] = v;
                }
            }
        }
        if (o->modal_order > 0) {
            if ((st = modal_items(d, s, o->modal_order, ny, A, B, C, D, err))) goto out;
        } else {
            if ((st = add_strings(d, "state_names", s, n, NULL, "_dot", 1, err))) goto out;
            if ((st = add_strings(d, "state_units", s, n, pl_system_dof_unit, "unit/s", 1, err))) goto out;
        }
        if (o->sample_time > 0.0) { /* x[k+1] = Ad x[k] + Bd u[k] */
            int nx = A->rows;
            double *ad = pl_dalloc((size_t)nx * ((size_t)nx + (size_t)nu) + 1, err);
            if (!ad) {
                st = PL_E_NOMEM;
                goto out;
            }
            st = pl_c2d(nx, nu, A->v, B->v, o->sample_time, ad, ad + (size_t)nx * (size_t)nx, err);
            if (!st) {
                memcpy(A->v, ad, sizeof(double) * (size_t)nx * (size_t)nx);
                memcpy(B->v, ad + (size_t)nx * (size_t)nx, sizeof(double) * (size_t)nx * (size_t)nu);
            }
            pl_free(ad);
            if (st) goto out;
        }
    }
    double kind_meta[2] = {o->sample_time, (double)o->modal_order};
    if ((st = add_text(d, "kind", o->sample_time > 0.0 ? "discrete" : "continuous", err))) goto out;
    if ((st = add_dense(d, "sample_time", 1, 1, &kind_meta[0], err))) goto out;
    if ((st = add_dense(d, "modal_order", 1, 1, &kind_meta[1], err))) goto out;
out:
    pl_free(zr);
    pl_free(idx);
    pl_free(dense);
    return st;
}

/* ---- MAT5 (matio) ------------------------------------------------------------------------ */

static int mat_write_item(mat_t *mat, const ex_item *it)
{
    size_t dims[2] = {(size_t)it->rows, (size_t)it->cols};
    matvar_t *v = NULL;
    int rc = 0;
    if (it->kind == EX_DENSE) {
        v = Mat_VarCreate(it->name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, it->v, MAT_F_DONT_COPY_DATA);
    } else if (it->kind == EX_TEXT) {
        dims[1] = strlen(it->text);
        v = Mat_VarCreate(it->name, MAT_C_CHAR, MAT_T_UINT8, 2, dims, it->text, MAT_F_DONT_COPY_DATA);
    } else if (it->kind == EX_SPARSE) {
        mat_sparse_t sp;
        memset(&sp, 0, sizeof sp);
        mat_uint32_t *ir = calloc(it->nnz + 1, sizeof *ir), *jc = calloc((size_t)it->cols + 1, sizeof *jc);
        if (!ir || !jc) {
            free(ir);
            free(jc);
            return -1;
        }
        for (size_t p = 0; p < it->nnz; p++) ir[p] = (mat_uint32_t)it->ri[p];
        for (int j = 0; j <= it->cols; j++) jc[j] = (mat_uint32_t)it->cp[j];
        sp.nzmax = (mat_uint32_t)it->nnz;
        sp.ir = ir;
        sp.nir = (mat_uint32_t)it->nnz;
        sp.jc = jc;
        sp.njc = (mat_uint32_t)it->cols + 1;
        sp.ndata = (mat_uint32_t)it->nnz;
        sp.data = it->v;
        v = Mat_VarCreate(it->name, MAT_C_SPARSE, MAT_T_DOUBLE, 2, dims, &sp, MAT_F_DONT_COPY_DATA);
        if (v) rc = Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
        else rc = -1;
        Mat_VarFree(v);
        free(ir);
        free(jc);
        return rc;
    } else { /* cell array of char row vectors */
        v = Mat_VarCreate(it->name, MAT_C_CELL, MAT_T_CELL, 2, dims, NULL, 0);
        if (!v) return -1;
        for (int i = 0; i < it->rows; i++) {
            size_t cd[2] = {1, strlen(it->str[i])};
            matvar_t *c = Mat_VarCreate(NULL, MAT_C_CHAR, MAT_T_UINT8, 2, cd, (void *)it->str[i], MAT_F_DONT_COPY_DATA);
            if (!c) {
                Mat_VarFree(v);
                return -1;
            }
            Mat_VarSetCell(v, i, c);
        }
    }
    if (!v) return -1;
    rc = Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
    return rc;
}

/* Copies the file src to the special file path (matio writes only to a named regular file). */
static pl_status copy_to(const char *src, const char *path, pl_error *err)
{
    FILE *in = fopen(src, "rb");
    if (!in) return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    pl_atomic_file of;
    pl_status st = pl_atomic_open(&of, path, err);
    if (!st) {
        char buf[65536];
        size_t n;
        while ((n = fread(buf, 1, sizeof buf, in)) > 0)
            if (fwrite(buf, 1, n, of.fp) != n) break;
        st = pl_atomic_commit(&of, err);
    }
    fclose(in);
    return st;
}

static pl_status write_mat(const ex_doc *d, const char *path, pl_error *err)
{
    /* a temporary beside the file, renamed into place; for a device or a pipe, one in TMPDIR */
    char *target = pl_malloc(4096);
    if (!target) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    target[0] = '\0'; /* a device or a pipe leaves it unset: its temporary goes to TMPDIR */
    int kind = pl_output_kind(path, target, 4096);
    if (kind < 0 || kind == PL_OUTPUT_FOLDER) {
        pl_status st = pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(kind < 0 ? errno : EISDIR));
        pl_free(target);
        return st;
    }
    int special = kind == PL_OUTPUT_DIRECT;
    const char *tdir = special && getenv("TMPDIR") && *getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp";
    size_t len = strlen(target) + strlen(tdir);
    char *tmp = pl_malloc(len + 32);
    if (!tmp) {
        pl_free(target);
        return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    }
    if (special) snprintf(tmp, len + 32, "%s/piezolink-matXXXXXX", tdir);
    else snprintf(tmp, len + 32, "%s.tmpXXXXXX", target);
    int fd = pl_temp_file(tmp);
    if (fd < 0) {
        pl_status st = pl_fail(err, PL_E_IO, "%s: cannot write: %s", special ? tmp : path, strerror(errno));
        pl_free(tmp);
        pl_free(target);
        return st;
    }
    close(fd);
    errno = 0;
    mat_t *mat = Mat_CreateVer(tmp, NULL, MAT_FT_MAT5);
    int bad = mat == NULL;
    for (int i = 0; !bad && i < d->n; i++) bad = mat_write_item(mat, &d->it[i]) != 0;
    if (mat && Mat_Close(mat) != 0) bad = 1;
    int e = errno;
    pl_status st = PL_OK;
    if (bad) st = pl_fail(err, PL_E_IO, "%s: writing the MAT file failed%s%s", path, e ? ": " : "", e ? strerror(e) : "");
    else if (special) st = copy_to(tmp, path, err);
    else if (rename(tmp, target) != 0) st = pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    if (st || special) unlink(tmp);
    pl_free(tmp);
    pl_free(target);
    return st;
}

/* ---- JSON -------------------------------------------------------------------------------- */

static cJSON *jnum(double v) /* %.17g, NaN/Inf as null (the library's own helper) */
{
    if (!isfinite(v)) return cJSON_CreateNull();
    char buf[40];
    snprintf(buf, sizeof buf, "%.17g", v);
    return cJSON_CreateRaw(buf);
}

static cJSON *json_item(const ex_item *it)
{
    if (it->kind == EX_TEXT) return cJSON_CreateString(it->text);
    if (it->kind == EX_STRINGS) {
        cJSON *a = cJSON_CreateArray();
        for (int i = 0; a && i < it->rows; i++) cJSON_AddItemToArray(a, cJSON_CreateString(it->str[i]));
        return a;
    }
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddNumberToObject(o, "rows", it->rows);
    cJSON_AddNumberToObject(o, "cols", it->cols);
    if (it->kind == EX_DENSE) {
        cJSON_AddStringToObject(o, "storage", "dense");
        cJSON *rows = cJSON_AddArrayToObject(o, "data"); /* row by row */
        for (int i = 0; rows && i < it->rows; i++) {
            cJSON *r = cJSON_CreateArray();
            for (int j = 0; r && j < it->cols; j++) cJSON_AddItemToArray(r, jnum(it->v[(size_t)i + (size_t)it->rows * (size_t)j]));
            cJSON_AddItemToArray(rows, r);
        }
    } else {
        cJSON_AddStringToObject(o, "storage", "sparse");
        cJSON *ri = cJSON_AddArrayToObject(o, "i"), *cj = cJSON_AddArrayToObject(o, "j"), *v = cJSON_AddArrayToObject(o, "v");
        for (int j = 0; j < it->cols; j++)
            for (int p = it->cp[j]; p < it->cp[j + 1]; p++) {
                cJSON_AddItemToArray(ri, cJSON_CreateNumber(it->ri[p]));
                cJSON_AddItemToArray(cj, cJSON_CreateNumber(j));
                cJSON_AddItemToArray(v, jnum(it->v[p]));
            }
    }
    return o;
}

static pl_status write_json(const ex_doc *d, const char *path, pl_error *err)
{
    cJSON *doc = cJSON_CreateObject();
    if (!doc) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    cJSON_AddStringToObject(doc, "format", "piezolink-export-1");
    cJSON *mats = cJSON_AddObjectToObject(doc, "matrices");
    for (int i = 0; i < d->n; i++) {
        const ex_item *it = &d->it[i];
        cJSON *j = json_item(it);
        if (!j) {
            cJSON_Delete(doc);
            return pl_fail(err, PL_E_NOMEM, "export: out of memory");
        }
        if (it->kind == EX_DENSE && it->rows == 1 && it->cols == 1) { /* scalars as numbers */
            cJSON_Delete(j);
            cJSON_AddItemToObject(doc, it->name, jnum(it->v[0]));
        } else if (it->kind == EX_DENSE || it->kind == EX_SPARSE) cJSON_AddItemToObject(mats, it->name, j);
        else cJSON_AddItemToObject(doc, it->name, j);
    }
    char *text = cJSON_PrintUnformatted(doc);
    cJSON_Delete(doc);
    if (!text) return pl_fail(err, PL_E_NOMEM, "export: out of memory writing JSON");
    pl_atomic_file of;
    pl_status st = pl_atomic_open(&of, path, err);
    if (!st) {
        fputs(text, of.fp);
        fputc('\n', of.fp);
        st = pl_atomic_commit(&of, err);
    }
    cJSON_free(text);
    return st;
}

/* ---- CSV: a folder with one file per variable -------------------------------------------- */

static int csv_item(FILE *fp, const ex_item *it)
{
    if (it->kind == EX_DENSE) {
        for (int i = 0; i < it->rows; i++)
            for (int j = 0; j < it->cols; j++)
                fprintf(fp, "%.17g%c", it->v[(size_t)i + (size_t)it->rows * (size_t)j], j + 1 < it->cols ? ',' : '\n');
    } else { /* sparse: 1-based triplets, the first line gives the size */
        fprintf(fp, "row,col,value\n%d,%d,0\n", it->rows, it->cols);
        for (int j = 0; j < it->cols; j++)
            for (int p = it->cp[j]; p < it->cp[j + 1]; p++) fprintf(fp, "%d,%d,%.17g\n", it->ri[p] + 1, j + 1, it->v[p]);
    }
    return ferror(fp);
}

static int is_dir(const char *dir)
{
    struct stat sb;
    return stat(dir, &sb) == 0 && S_ISDIR(sb.st_mode);
}

/* Removes from folder dir the files write_csv writes there (<name>.csv per item, names.csv,
 * info.txt), and no others; dir is at most 3900 characters plus a mkdtemp suffix. */
static void unlink_csv_files(const ex_doc *d, const char *dir)
{
    char file[4200];
    for (int i = 0; i < d->n; i++) {
        snprintf(file, sizeof file, "%s/%s.csv", dir, d->it[i].name);
        unlink(file);
    }
    snprintf(file, sizeof file, "%s/names.csv", dir);
    unlink(file);
    snprintf(file, sizeof file, "%s/info.txt", dir);
    unlink(file);
}

static pl_status write_csv(const ex_doc *d, const char *path, pl_error *err)
{
    size_t len = strlen(path);
    if (len == 0 || len > 3900) return pl_fail(err, PL_E_INVALID, "export: bad output folder name");
    char tmp[4096], file[4200];
    struct stat sb;
    if (stat(path, &sb) == 0 && !S_ISDIR(sb.st_mode)) /* CSV writes a folder */
        return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(ENOTDIR));
    snprintf(tmp, sizeof tmp, "%s.tmpXXXXXX", path);
    if (pl_temp_dir(tmp) != 0) return pl_fail(err, PL_E_IO, "%s: cannot create the folder: %s", path, strerror(errno));
    pl_status st = PL_OK;
    FILE *names = NULL;
    for (int i = 0; i < d->n && !st; i++) {
        const ex_item *it = &d->it[i];
        if (it->kind == EX_STRINGS || it->kind == EX_TEXT) continue;
        snprintf(file, sizeof file, "%s/%s.csv", tmp, it->name);
        FILE *fp = fopen(file, "w");
        int bad = !fp || csv_item(fp, it);
        if (fp && fclose(fp) != 0) bad = 1;
        if (bad) st = pl_fail(err, PL_E_IO, "%s: cannot write %s.csv", path, it->name);
    }
    if (!st) { /* names.csv: kind,index,name,unit (1-based); info.txt: the text variables */
        snprintf(file, sizeof file, "%s/names.csv", tmp);
        names = fopen(file, "w");
        if (!names) st = pl_fail(err, PL_E_IO, "%s: cannot write names.csv", path);
        else {
            fprintf(names, "kind,index,name,unit\n");
            const char *kinds[][3] = {{"dof", "dof_names", "dof_units"}, {"state", "state_names", "state_units"},
                                      {"input", "input_names", "input_units"}, {"output", "output_names", "output_units"}};
            for (int k = 0; k < 4; k++) {
                const ex_item *a = NULL, *b = NULL;
                for (int i = 0; i < d->n; i++) {
                    if (!strcmp(d->it[i].name, kinds[k][1])) a = &d->it[i];
                    if (!strcmp(d->it[i].name, kinds[k][2])) b = &d->it[i];
                }
                for (int i = 0; a && b && i < a->rows; i++) fprintf(names, "%s,%d,%s,%s\n", kinds[k][0], i + 1, a->str[i], b->str[i]);
            }
            if (ferror(names) | (fclose(names) != 0)) st = pl_fail(err, PL_E_IO, "%s: cannot write names.csv", path);
        }
        snprintf(file, sizeof file, "%s/info.txt", tmp);
        FILE *fp = st ? NULL : fopen(file, "w");
        if (!st) {
            if (!fp) st = pl_fail(err, PL_E_IO, "%s: cannot write info.txt", path);
            else {
                for (int i = 0; i < d->n; i++)
                    if (d->it[i].kind == EX_TEXT) fprintf(fp, "%s: %s\n", d->it[i].name, d->it[i].text);
                if (ferror(fp) | (fclose(fp) != 0)) st = pl_fail(err, PL_E_IO, "%s: cannot write info.txt", path);
            }
        }
    }
    /* replace an existing folder of a previous export (only files we write) */
    if (!st && is_dir(path)) {
        unlink_csv_files(d, path);
        if (rmdir(path) != 0)
            st = pl_fail(err, PL_E_IO, "%s: exists and holds other files (choose another folder)", path);
    }
    if (!st && rename(tmp, path) != 0) st = pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    if (st) { /* remove the temporary folder */
        unlink_csv_files(d, tmp);
        rmdir(tmp);
    }
    return st;
}

pl_status pl_export(const pl_system *s, const pl_export_options *o, const char *path, pl_error *err)
{
    if (!s || !o || !path || !*path) return pl_fail(err, PL_E_INVALID, "export: missing system, options or path");
    if (o->format != PL_EXPORT_MAT && o->format != PL_EXPORT_JSON && o->format != PL_EXPORT_CSV)
        return pl_fail(err, PL_E_INVALID, "export format = %d: unknown (allowed: mat, json, csv)", (int)o->format);
    if (o->format != PL_EXPORT_JSON && !strcmp(path, "-"))
        return pl_fail(err, PL_E_INVALID, "export: -o - (standard output) only for --format json");
    ex_doc *d = pl_calloc(1, sizeof *d);
    if (!d) return pl_fail(err, PL_E_NOMEM, "export: out of memory");
    pl_status st = collect(s, o, d, err);
    if (!st) {
        if (o->format == PL_EXPORT_MAT) st = write_mat(d, path, err);
        else if (o->format == PL_EXPORT_JSON) st = write_json(d, path, err);
        else st = write_csv(d, path, err);
    }
    doc_free(d);
    pl_free(d);
    return st;
}

void pl_export_options_default(pl_export_options *o)
{
    o->format = PL_EXPORT_MAT;
    o->max_dense_states = PL_EXPORT_MAX_DENSE;
    o->second_order_only = 0;
    o->outputs = NULL;
    o->n_outputs = 0;
    o->modal_order = 0;
    o->sample_time = 0.0;
}
