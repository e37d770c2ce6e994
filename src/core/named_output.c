/* Named outputs (theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, charge:K,
 * voltage:K): each a linear functional y = c0.q + c1.q' + c2.q'' + d.u of one system, its
 * rows built once from the model's output rows (system.h), in the paper's coordinates q.
 *
 * A row on the solver coordinates z may act on condensed coordinates (the electrical
 * displacements of the reduced FEM): with z_a = K_aa^-1 (B_a u - K_ad z_d) it becomes
 * g_d - K_da x on z_d and x^T B_a on u, x = K_aa^-1 g_a (K symmetric), solved with the factor
 * of the condensed rows. A row on z then acts on q through z_j = q_j - t_j theta. */
#include "system.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct pl_output {
    const pl_system *s;
    char name[PL_OUTPUT_NAME_LEN], unit[8];
    int nq, nu;
    int sys_index;  /* >= 0: the system's own output row of that index */
    double *row[4]; /* q, q', q'' (nq), u (nu); NULL when zero */
    double *block;
};

#define ALLOWED "theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, charge:K, voltage:K"

static int is_alg(const pl_system *s, int i) { return s->alg && s->alg[i]; }

void pl_output_free(pl_output *o)
{
    if (!o) return;
    pl_free(o->block);
    pl_free(o);
}

const char *pl_output_name(const pl_output *o) { return o->name; }
const pl_system *pl_output_system(const pl_output *o) { return o->s; }
int pl_output_sys_index(const pl_output *o) { return o->sys_index; }
const char *pl_output_unit(const pl_output *o) { return o->unit; }
const double *pl_output_row(const pl_output *o, int which)
{
    return which >= 0 && which < 4 ? o->row[which] : NULL;
}

double pl_output_eval(const pl_output *o, const double *q, const double *qdot, const double *qddot,
                      const double *u)
{
    const double *x[4] = {q, qdot, qddot, u};
    double y = 0.0;
    for (int k = 0; k < 4; k++) {
        if (!o->row[k] || !x[k]) continue;
        int n = k == PL_OUTPUT_U ? o->nu : o->nq;
        for (int i = 0; i < n; i++) y += o->row[k][i] * x[k][i];
    }
    return y;
}

/* Folds the condensed entries of the z row g (nz, dense) into its dynamic entries and the
 * input row du (nu, added to). work: nz. */
static void condense_row(const pl_system *s, double *g, double *du, double *work)
{
    int nz = s->nz, k = s->k, any = 0;
    for (int i = 0; i < nz; i++) {
        work[i] = is_alg(s, i) ? g[i] : 0.0;
        any |= work[i] != 0.0;
    }
    if (!any) return;
    pl_bandlu_solve(&s->cond_lu, work, 1); /* dynamic rows: identity, so x_d = 0 */
    for (int i = 0; i < nz; i++) {
        if (is_alg(s, i)) continue;
        for (int a = i - k < 0 ? 0 : i - k; a <= i + k && a < nz; a++)
            if (is_alg(s, a)) g[i] -= PL_BAND_AT(&s->K, i, a) * work[a];
    }
    for (int j = 0; j < s->nu; j++) {
        const pl_spvec *b = &s->B[j];
        for (int n = 0; n < b->n; n++)
            if (is_alg(s, b->idx[n])) du[j] += work[b->idx[n]] * b->val[n];
    }
    for (int i = 0; i < nz; i++)
        if (is_alg(s, i)) g[i] = 0.0;
}

/* row_q += f * (the z row g on the dynamic coordinates) in q. */
static void add_zrow(const pl_system *s, const double *g, double f, double *row_q)
{
    double hub = g[s->hub];
    for (int i = 0; i < s->nq; i++) {
        int j = s->qz[i];
        if (j == s->hub) continue;
        row_q[i] += f * g[j];
        if (s->t) hub -= s->t[j] * g[j];
    }
    row_q[0] += f * hub;
}

/* o's rows += f * the model row r (z, z'', u), condensed. work: 2 nz. */
static void add_sys_row(pl_output *o, const pl_sys_row *r, double f, double *work)
{
    const pl_system *s = o->s;
    double *g = work, *w = work + s->nz;
    pl_spvec_to_dense(&r->z, g, s->nz);
    condense_row(s, g, o->row[PL_OUTPUT_U], w);
    add_zrow(s, g, f, o->row[PL_OUTPUT_Q]);
    pl_spvec_to_dense(&r->zdd, g, s->nz); /* no condensed entries: those have no mass */
    add_zrow(s, g, f, o->row[PL_OUTPUT_QDDOT]);
    for (int n = 0; n < r->u.n; n++) o->row[PL_OUTPUT_U][r->u.idx[n]] += f * r->u.val[n];
}

/* Whole-string decimal integer 1..999 (no sign, no leading zero); 0 when it is not one. */
static int parse_index(const char *v)
{
    if (!isdigit((unsigned char)v[0]) || v[0] == '0' || strlen(v) > 3) return 0;
    for (const char *c = v; *c; c++)
        if (!isdigit((unsigned char)*c)) return 0;
    return atoi(v);
}

/* "1, 3" or "none": the patches of the given roles, for the allowed list of a message. */
static void patch_list(const pl_params *p, int sensor_or_both, char *buf, size_t len)
{
    buf[0] = '\0';
    for (int k = 0; k < p->n_patches; k++) {
        pl_patch_role r = p->patch[k].role;
        if (sensor_or_both && r == PL_PATCH_ACTUATOR) continue;
        size_t n = strlen(buf);
        snprintf(buf + n, len - n, "%s%d", n ? ", " : "", k + 1);
    }
    if (!buf[0]) snprintf(buf, len, "none");
}

pl_status pl_output_parse(const pl_system *s, const char *name, pl_output **out, pl_error *err)
{
    *out = NULL;
    if (!s || !name) return pl_fail(err, PL_E_INVALID, "output: no system or no name");
    if (strlen(name) >= PL_OUTPUT_NAME_LEN || !*name)
        return pl_fail(err, PL_E_INVALID, "output '%.40s%s': %s (allowed: " ALLOWED ")", name,
                       strlen(name) > 40 ? "..." : "", *name ? "name too long" : "empty name");
    const pl_params *p = &s->params;
    enum { THETA, TIP, STRAIN, STRAIN_AT, HUB_RATE, TIP_ABS, TIP_ACC, CHARGE, VOLTAGE } kind;
    double x = 0.0;
    int patch = 0;
    if (!strcmp(name, "theta"))
        kind = THETA;
    else if (!strcmp(name, "tip"))
        kind = TIP;
    else if (!strcmp(name, "strain"))
        kind = STRAIN;
    else if (!strcmp(name, "hub_rate"))
        kind = HUB_RATE;
    else if (!strcmp(name, "tip_abs"))
        kind = TIP_ABS;
    else if (!strcmp(name, "tip_acc"))
        kind = TIP_ACC;
    else if (!strncmp(name, "strain@", 7)) {
        kind = STRAIN_AT;
        const char *v = name + 7;
        char *end = NULL;
        errno = 0;
        x = strtod(v, &end);
        if (!*v || *end || end == v || errno == ERANGE || !isfinite(x) || isspace((unsigned char)*v))
            return pl_fail(err, PL_E_INVALID,
                           "output '%s': '%s' is not a number (allowed: strain@X with X "
                           "in m, 0 <= X <= L = %.15g m)",
                           name, v, p->length);
        if (!(x >= 0.0 && x <= p->length * (1 + 1e-12)))
            return pl_fail(err, PL_E_INVALID,
                           "output '%s': x = %.15g m is %s (allowed: strain@X with "
                           "0 <= X <= L = %.15g m)",
                           name, x, x < 0.0 ? "before the hub" : "beyond the tip", p->length);
        if (x > p->length) x = p->length;
    } else if (!strncmp(name, "charge:", 7) || !strncmp(name, "voltage:", 8)) {
        int volt = name[0] == 'v';
        const char *v = name + (volt ? 8 : 7);
        kind = volt ? VOLTAGE : CHARGE;
        patch = parse_index(v);
        if (!patch)
            return pl_fail(err, PL_E_INVALID,
                           "output '%s': '%s' is not a patch number (allowed: %s:K with "
                           "K = 1 to %d)",
                           name, v, volt ? "voltage" : "charge", p->n_patches);
        if (patch > p->n_patches) {
            if (p->n_patches == 0)
                return pl_fail(err, PL_E_INVALID,
                               "output '%s': the parameters define no patch (allowed: "
                               "theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc)",
                               name);
            return pl_fail(err, PL_E_INVALID, "output '%s': no patch %d (allowed: K = 1 to %d, the patches)",
                           name, patch, p->n_patches);
        }
        if (volt && p->patch[patch - 1].role == PL_PATCH_ACTUATOR) {
            char list[200];
            patch_list(p, 1, list, sizeof list);
            return pl_fail(err, PL_E_INVALID,
                           "output '%s': patch %d is an actuator, its voltage is the input "
                           "V%d (allowed: voltage:K for a patch with role sensor or both: %s)",
                           name, patch, patch, list);
        }
    } else {
        return pl_fail(err, PL_E_INVALID, "output '%s': unknown (allowed: " ALLOWED ")", name);
    }

    pl_output *o = pl_calloc(1, sizeof *o);
    size_t nq = (size_t)s->nq, nu = (size_t)s->nu;
    double *work = pl_dalloc(3 * (size_t)s->nz, err);
    if (o) o->block = pl_dalloc(3 * nq + nu, err);
    if (!o || !o->block || !work) {
        pl_output_free(o);
        pl_free(work);
        return pl_fail(err, PL_E_NOMEM, "output '%s': out of memory for %d coordinates", name, s->nq);
    }
    o->s = s;
    o->nq = s->nq;
    o->nu = s->nu;
    o->sys_index = -1;
    snprintf(o->name, sizeof o->name, "%s", name);
    for (int k = 0; k < 3; k++) o->row[k] = o->block + (size_t)k * nq;
    o->row[PL_OUTPUT_U] = o->block + 3 * nq;
    static const char *const units[] = {"rad", "m", "1", "1", "rad/s", "m", "m/s^2", "C", "V"};
    snprintf(o->unit, sizeof o->unit, "%s", units[kind]);
    double *g = work;
    pl_status st = PL_OK;
    double L = p->length;
    switch (kind) {
    case THETA:
        o->row[PL_OUTPUT_Q][0] = 1.0;
        o->sys_index = PL_OUT_THETA;
        break;
    case HUB_RATE: o->row[PL_OUTPUT_QDOT][0] = 1.0; break;
    case TIP:
    case STRAIN:
        pl_spvec_to_dense(&s->C[kind == TIP ? PL_OUT_TIP : PL_OUT_STRAIN], g, s->nz);
        add_zrow(s, g, 1.0, o->row[PL_OUTPUT_Q]);
        o->sys_index = kind == TIP ? PL_OUT_TIP : PL_OUT_STRAIN;
        break;
    case TIP_ABS:
    case TIP_ACC: {
        double *r = o->row[kind == TIP_ABS ? PL_OUTPUT_Q : PL_OUTPUT_QDDOT];
        pl_spvec_to_dense(&s->C[PL_OUT_TIP], g, s->nz);
        add_zrow(s, g, 1.0, r);
        r[0] += L;
        break;
    }
    case STRAIN_AT: { /* -(a/2 + c1) w''(x): the curvature of each coordinate of r = q */
        double e = -(0.5 * p->a + p->c1);
        memset(g, 0, sizeof(double) * (size_t)s->nz);
        for (int i = 0; i < s->nq && !st; i++) {
            int j = s->qz[i];
            double w, c;
            g[j] = 1.0;
            st = s->deflection(s, g, x, &w, &c);
            g[j] = 0.0;
            o->row[PL_OUTPUT_Q][i] = e * c;
        }
        if (st) st = pl_fail(err, st, "output '%s': the curvature at x = %.15g m failed", name, x);
        break;
    }
    case CHARGE:
    case VOLTAGE: {
        int k = patch - 1, sensor = p->patch[k].role == PL_PATCH_SENSOR;
        double cap = s->cap[k], f = 1.0;
        add_sys_row(o, sensor ? &s->volt[k] : &s->charge[k], 1.0, work);
        if (sensor && kind == CHARGE) f = -cap;         /* open: the charge -C_K V of a short */
        if (!sensor && kind == VOLTAGE) f = -1.0 / cap; /* the strain voltage V_K - Q / C_K */
        double vk = o->row[PL_OUTPUT_U][1 + k];
        for (size_t i = 0; i < 3 * nq + nu; i++) o->block[i] *= f;
        if (!sensor && kind == VOLTAGE) o->row[PL_OUTPUT_U][1 + k] = (cap - vk) / cap;
        if (!sensor && kind == CHARGE && s->opt.kind == PL_MODEL_FEM_FULL) o->sys_index = 3 + k;
        break;
    }
    }
    pl_free(work);
    if (st) {
        pl_output_free(o);
        return st;
    }
    for (int k = 0; k < 4; k++) { /* rows that are zero are left out */
        int n = k == PL_OUTPUT_U ? o->nu : o->nq, nonzero = 0;
        for (int i = 0; i < n; i++) nonzero |= o->row[k][i] != 0.0;
        if (!nonzero) o->row[k] = NULL;
    }
    *out = o;
    return PL_OK;
}
