/* The table of finite models behind pl_system_estimate and pl_system_build: for each kind its
 * option checks, number of coordinates, memory estimate and builder; then the damping of the
 * build options, applied to the built system. */
#include "models.h"

#include <math.h>
#include <string.h>

typedef struct pl_model_entry {
    pl_model_kind kind;
    /* model-specific option checks (size, magnetic field) */
    pl_status (*check)(const pl_params *p, const pl_model_options *o, pl_error *err);
    int (*ndof)(const pl_params *p, int size); /* dynamic coordinates q of a valid size */
    double (*estimate)(const pl_model_options *o, int n_patches); /* bytes */
    pl_status (*build)(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
} pl_model_entry;

static pl_status amm_check(const pl_params *p, const pl_model_options *o, pl_error *err)
{
    (void)p;
    if (o->size < 1 || o->size > PL_MAX_MODES)
        return pl_fail(err, PL_E_INVALID, "modes = %d: out of range (allowed: 1 to %d)", o->size,
                       PL_MAX_MODES);
    return PL_OK;
}

static pl_status fem_check(const pl_params *p, const pl_model_options *o, pl_error *err)
{
    if (o->size < 1)
        return pl_fail(err, PL_E_INVALID, "elements = %d: out of range (allowed: 1 to %d)", o->size,
                       PL_MAX_ELEMENTS);
    if (o->size > PL_MAX_ELEMENTS)
        return pl_fail(err, PL_E_NOMEM,
                       "elements = %d: too large, the model would need %.3g GB (allowed: 1 to %d)",
                       o->size, pl_fem_estimate_bytes(o, p->n_patches) / 1e9, PL_MAX_ELEMENTS);
    if (o->magnetic != PL_MAGNETIC_ELEMENT && o->magnetic != PL_MAGNETIC_ROOT)
        return pl_fail(err, PL_E_INVALID, "magnetic = %d: unknown (allowed: element, root)",
                       (int)o->magnetic);
    if (o->kind == PL_MODEL_FEM_FULL && p->c1 + p->c2 == 0.0)
        return pl_fail(err, PL_E_INVALID,
                       "model = fem-full: a bare beam (piezo.upper_thickness + "
                       "piezo.lower_thickness = 0) has no electrical coordinates (allowed: amm, fem)");
    return pl_fem_check_dense(o, err);
}

/* theta and the modes; theta, v and phi at the N nodes (the d's condensed); and the N + 1 d's,
 * one fewer per open sensor patch (its charge constraint, fem_sensors.c) */
static int amm_ndof(const pl_params *p, int n)
{
    (void)p;
    return 1 + n;
}
static int fem_ndof(const pl_params *p, int n)
{
    (void)p;
    return 1 + 2 * n;
}
static int fem_full_ndof(const pl_params *p, int n)
{
    int sensors = 0;
    for (int k = 0; k < p->n_patches; k++) sensors += p->patch[k].role == PL_PATCH_SENSOR;
    return 2 + 3 * n - sensors;
}

static const pl_model_entry models[] = {
    {PL_MODEL_AMM, amm_check, amm_ndof, pl_amm_estimate_bytes, pl_amm_build},
    {PL_MODEL_FEM, fem_check, fem_ndof, pl_fem_estimate_bytes, pl_fem_build},
    {PL_MODEL_FEM_FULL, fem_check, fem_full_ndof, pl_fem_estimate_bytes, pl_fem_build},
};

void pl_model_options_default(pl_model_options *o)
{
    o->kind = PL_MODEL_FEM;
    o->size = 16;
    o->magnetic = PL_MAGNETIC_ELEMENT;
    o->damping.beta = 0.0;
    o->damping.zeta = 0.0;
    o->damping.n_modes = 0;
    o->damping.alpha = 0.0;
    o->damping.loss_factor = 0.0;
    o->damping.n_zeta_list = 0;
    memset(o->damping.zeta_list, 0, sizeof o->damping.zeta_list);
    o->stiffening = 0;
    o->spin_rate = 0.0;
}

/* The damping request against the elastic modes of a system of nq coordinates. */
static pl_status check_damping(const pl_damping *d, int nq, pl_error *err)
{
    if (!(isfinite(d->beta) && d->beta >= 0.0))
        return pl_fail(err, PL_E_INVALID, "damping beta = %g: out of range (allowed: >= 0 s)", d->beta);
    if (!(isfinite(d->zeta) && d->zeta >= 0.0))
        return pl_fail(err, PL_E_INVALID, "damping zeta = %g: out of range (allowed: >= 0)", d->zeta);
    if (d->n_modes < 0 || d->n_modes > nq - 1)
        return pl_fail(err, PL_E_INVALID,
                       "damping modes = %d: out of range (allowed: 0 to %d, the elastic modes)",
                       d->n_modes, nq - 1);
    if (!(isfinite(d->alpha) && d->alpha >= 0.0))
        return pl_fail(err, PL_E_INVALID, "damping alpha = %g: out of range (allowed: >= 0 1/s)", d->alpha);
    if (!(isfinite(d->loss_factor) && d->loss_factor >= 0.0))
        return pl_fail(err, PL_E_INVALID, "damping loss_factor = %g: out of range (allowed: >= 0)",
                       d->loss_factor);
    if (d->n_zeta_list < 0 || d->n_zeta_list > PL_DAMPING_MAX_LIST || d->n_zeta_list > nq - 1)
        return pl_fail(err, PL_E_INVALID,
                       "damping zeta list of %d values: out of range (allowed: 0 to %d, the elastic modes)",
                       d->n_zeta_list, PL_DAMPING_MAX_LIST < nq - 1 ? PL_DAMPING_MAX_LIST : nq - 1);
    for (int i = 0; i < d->n_zeta_list; i++)
        if (!(isfinite(d->zeta_list[i]) && d->zeta_list[i] >= 0.0))
            return pl_fail(err, PL_E_INVALID, "damping zeta %d = %g: out of range (allowed: >= 0)", i + 1,
                           d->zeta_list[i]);
    if (d->n_zeta_list > 0 && d->zeta != 0.0)
        return pl_fail(err, PL_E_INVALID,
                       "damping zeta = %g with a list of %d ratios: give one or the other", d->zeta,
                       d->n_zeta_list);
    if (d->n_zeta_list > 0 && d->n_modes != 0 && d->n_modes != d->n_zeta_list)
        return pl_fail(err, PL_E_INVALID,
                       "damping modes = %d with a list of %d ratios (allowed: 0 or %d)", d->n_modes,
                       d->n_zeta_list, d->n_zeta_list);
    int n = d->n_zeta_list > 0 ? d->n_zeta_list : d->n_modes;
    if ((d->zeta > 0.0 || d->loss_factor > 0.0) && n == 0)
        return pl_fail(err, PL_E_INVALID, "damping %s = %g needs the number of damped modes (allowed: 1 to %d)",
                       d->zeta > 0.0 ? "zeta" : "loss_factor", d->zeta > 0.0 ? d->zeta : d->loss_factor,
                       nq - 1);
    return PL_OK;
}

/* Every check of a build, before any allocation; *entry is the model's row of the table. */
static pl_status check_options(const pl_params *p, const pl_model_options *o,
                               const pl_model_entry **entry, pl_error *err)
{
    pl_status st = pl_params_validate(p, err);
    if (st) return st;
    if (o->kind == PL_MODEL_PDE)
        return pl_fail(err, PL_E_INVALID,
                       "model = pde: the exact PDE has no finite system (allowed here: amm, fem, fem-full)");
    if (o->stiffening != 0 && o->stiffening != 1)
        return pl_fail(err, PL_E_INVALID, "stiffening = %d: unknown (allowed: 0 off, 1 on)",
                       o->stiffening);
    if (!isfinite(o->spin_rate))
        return pl_fail(err, PL_E_INVALID, "spin rate = %g rad/s: not finite (allowed: a finite number)",
                       o->spin_rate);
    for (size_t i = 0; i < sizeof models / sizeof models[0]; i++) {
        if (models[i].kind != o->kind) continue;
        st = models[i].check(p, o, err);
        if (st) return st;
        st = check_damping(&o->damping, models[i].ndof(p, o->size), err);
        if (st) return st;
        *entry = &models[i];
        return PL_OK;
    }
    return pl_fail(err, PL_E_INVALID, "model = %d: unknown (allowed: amm, fem, fem-full)", (int)o->kind);
}

pl_status pl_system_estimate(const pl_params *p, const pl_model_options *o, double *bytes,
                             pl_error *err)
{
    const pl_model_entry *m = NULL;
    pl_status st = check_options(p, o, &m, err);
    if (st) return st;
    *bytes = m->estimate(o, p->n_patches);
    return PL_OK;
}

pl_status pl_system_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                          pl_error *err)
{
    *out = NULL;
    const pl_model_entry *m = NULL;
    pl_status st = check_options(p, o, &m, err);
    if (st) return st;
    pl_system *s = NULL;
    st = m->build(p, o, &s, err);
    if (st) return st;
    st = pl_model_damp(s, &o->damping, err);
    if (st) {
        pl_system_free(s);
        return st;
    }
    *out = s;
    return PL_OK;
}
