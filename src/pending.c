/* TEMPORARY during parallel development: weak fallbacks so the tree links while modules are
 * written. Each module's real definition overrides these. This file is deleted before release. */
#include "models.h"

#define PL_WEAK __attribute__((weak))
#define PENDING(name) pl_fail(err, PL_E_INVALID, "%s: not available in this build", name)

