/* TEMPORARY during parallel development: weak fallbacks so the tree links while modules are
 * written. Each module's real definition overrides these. This file is deleted before release. */
#include "models.h"

#define PL_WEAK __attribute__((weak))
#define PENDING(name) pl_fail(err, PL_E_INVALID, "%s: not available in this build", name)

PL_WEAK pl_status pl_amm_build(const pl_params *p, const pl_model_options *o, pl_system **out, pl_error *err)
{ (void)p; (void)o; *out = NULL; return PENDING("amm"); }
