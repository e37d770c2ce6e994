/* Reduced state spaces for the export (export_reduced.c). */
#ifndef PL_EXPORT_REDUCED_H
#define PL_EXPORT_REDUCED_H

#include "system.h"

/* The modal state space of order 2 m, m = order + 1 (the first m modes of pl_modes, the rigid
 * one included) from the full one (A 2n x 2n, B 2n x nu, C ny x 2n, D ny x nu, x = [q; q']):
 * x_m = [eta; eta'], q ~ Phi eta (Phi M-normalized),
 *     Am = [0 I; -diag(omega^2), -Phi^T M A22 Phi],  Bm = [0; Phi^T M B2],
 *     Cm = [C1 Phi, C2 Phi],  Dm = D + C1 x_res,
 * C1, C2 the columns of C on q and q', A22, B2 the rows of q' of A and B, and x_res = F B2 the
 * residual static flexibility of the modes left out: F = K^+ M - Phi diag(1/omega^2) Phi^T M on
 * the elastic modes, K^+ the inverse of K on the M-complement of the rigid mode. Out: Am
 * (2m x 2m), Bm (2m x nu), Cm (ny x 2m), Dm (ny x nu), Phi (n x m) and omega (m, rad/s). */
pl_status pl_export_modal(const pl_system *s, int order, int ny, const double *A, const double *B,
                          const double *C, const double *D, double *Am, double *Bm, double *Cm,
                          double *Dm, double *Phi, double *omega, pl_error *err);

#endif
