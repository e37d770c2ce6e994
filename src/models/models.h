/* The model layer: the builders of the finite models (each fills the common system of
 * system.h), the damping applied to a built system, and the table of models behind
 * pl_system_estimate and pl_system_build (registry.c). */
#ifndef PL_MODELS_H
#define PL_MODELS_H

#include "system.h"

/* Assumed modes (amm.c), o->size modes. */
pl_status pl_amm_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
/* Memory estimate of an AMM build, bytes. */
double pl_amm_estimate_bytes(const pl_model_options *o, int n_patches);
/* Finite elements (fem.c), o->size elements, reduced or full by o->kind. */
pl_status pl_fem_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
/* Memory estimate of a FEM build, bytes. */
double pl_fem_estimate_bytes(const pl_model_options *o, int n_patches);

/* Applies the damping d (validated by the registry) to a freshly built, undamped system
 * (damping.c). */
pl_status pl_model_damp(pl_system *s, const pl_damping *d, pl_error *err);

#endif
