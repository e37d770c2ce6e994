/* Model builders behind pl_system_build. Each fills the common system of system.h. */
#ifndef PL_MODELS_H
#define PL_MODELS_H

#include "system.h"

/* Assumed modes (amm.c), o->size modes. */
pl_status pl_amm_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
/* Finite elements (fem.c), o->size elements, reduced or full by o->kind. */
pl_status pl_fem_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
/* Memory estimate of a build, bytes. */
double pl_fem_estimate_bytes(const pl_model_options *o, int n_patches);

#endif
