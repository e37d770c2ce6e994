/* All the modes of K phi = w^2 M phi for the exact simulation (modes_dense.c). */
#ifndef PL_MODES_DENSE_H
#define PL_MODES_DENSE_H

#include "system.h"

/* Every mode of the dense q-coordinate M, K (n = s->nq, column-major, K with its row and column
 * theta exactly zero): Phi (n x n, M-orthonormal, the rigid rotation first) and lam (n values of
 * w^2, rad^2/s^2, the rigid one exactly 0). PL_E_NUMERIC when the model is outside the method's
 * reach (dynamic electrical coordinates, a hub that is not free, close eigenvalues): the caller
 * then uses pl_modes. M is kept, K is overwritten. */
pl_status pl_modes_dense_all(const pl_system *s, const double *M, double *K, double *Phi,
                             double *lam, pl_error *err);

#endif
