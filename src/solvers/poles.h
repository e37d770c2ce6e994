/* Private helpers of the pole and zero solvers (poles.c, zeros.c): the dense linearized
 * matrices with the rigid rotation made exact, and whether the system is damped at all. */
#ifndef PL_POLES_H
#define PL_POLES_H

#include "system.h"

/* Above this many coordinates the dense eigenproblems (a QZ on 2 ndof + 1 unknowns) are
 * refused: the same bound as the dense state space of pl_export (PL_EXPORT_MAX_DENSE states). */
#define PL_POLES_DENSE_MAX (PL_EXPORT_MAX_DENSE / 2)

/* The linearized matrices at rest in q (pl_system_dense), column-major. The hub row and column
 * of K, and of D for the damping the models build, are zero in exact arithmetic (a rigid
 * rotation stores no energy and dissipates none); pl_system_dense forms them as products that
 * leave rounding: each is set to zero when it is at rounding level (below PL_RIGID_TOL of the
 * largest entry), and rigid = 1 when both are (the rigid mode is then an undamped double pole
 * at 0, deflated exactly). */
#define PL_RIGID_TOL 1e-9
typedef struct pl_lin_dense {
    int n, nu, ny;
    double *M, *D, *K; /* n x n */
    double *B, *C;     /* n x nu, ny x n (NULL unless asked for) */
    int rigid;
} pl_lin_dense;

/* what names the caller in messages ("poles", "zeros"). */
pl_status pl_lin_dense_get(const pl_system *s, int with_io, const char *what, pl_lin_dense *d,
                           pl_error *err);
void pl_lin_dense_free(pl_lin_dense *d);

/* 1 when the damping matrix D (as pl_sys_force applies it) is not zero, 0 when the system is
 * undamped, -1 out of memory. Probed with one generic rate vector: a nonzero D maps a generic
 * vector to zero only by accident (its null space is a proper subspace). */
int pl_lin_damped(const pl_system *s);

/* G(s) = c (K + s^2 M)^-1 b at the real s = 2 pi (sigma / (2 pi)) > 0 (rad/s) of an undamped
 * system, by pl_freqresp's solves with s^2 = +omega^2 (freq.c): the function whose sign changes
 * are the real zeros. PL_E_INVALID when damped. */
pl_status pl_freq_real_axis(const pl_system *s, int input, int output, double sigma, double *g,
                            pl_error *err);

/* pl_zeros of the channel y = c q + d u (output row c of s): d = 0 is pl_zeros; d != 0 a
 * feedthrough (relative degree 0, 2 ndof finite zeros). */
pl_status pl_zeros_feedthrough(const pl_system *s, int input, int output, double d, pl_zero_result *out,
                               pl_error *err);

#endif
