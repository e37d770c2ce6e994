/* Time simulation internals shared by sim.c and sim_linsol.c. */
#ifndef PL_SIM_H
#define PL_SIM_H

#include "input_signal.h"
#include "system.h"

#include <cvode/cvode.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_nonlinearsolver.h>
#include <sundials/sundials_nvector.h>

typedef struct pl_sim_ctx {
    const pl_system *s;
    const pl_sim_options *o;
    pl_sim_stats *stats;
    int nz, nd;            /* solver coordinates, dynamic coordinates */
    /* One block of 6 nz (+ small) work values, shared by phases that never overlap, so that
     * the full FEM at N = 1e5 stays small: the right-hand side uses z, zd, f, work; an output
     * row or a controller call holds q in f and qd in work + 2 nz (read before the forces
     * overwrite them); the linear solve (sim_linsol.c) uses all six nz as scratch. */
    double *mem;
    double *z, *zd, *f;    /* nz each: state in z, forces / accelerations */
    double *work;          /* 3 nz */
    double *q, *qd;        /* nq each, aliases of f and work + 2 nz (see above) */
    double *u, *uc;        /* nu each: inputs, controller part */
    double *y;             /* ny outputs */
    double *field;         /* field_points */
    double *wood;          /* nr, the Woodbury coefficients of the linear solve */
    double seg_mid;        /* midpoint of the current integration segment (signal pieces) */
    double phi_last;       /* hub term r^T G r at the last right-hand side */
    long n_rhs, rows;
    int fail_nan, fail_stop, fail_ctrl, fail_lu, fail_nomem;
    double fail_t;
    char integ_msg[256], lu_msg[PL_ERROR_LEN];

    /* SUNDIALS objects */
    SUNContext sunctx;
    void *integ;           /* CVODE or ARKStep memory (sim_integrator.c) */
    N_Vector x;
    SUNLinearSolver ls;
    SUNNonlinearSolver nls;

    /* structured Newton solver (sim_linsol.c) */
    pl_bandchol lu;      /* S = M(phi_f) + gamma_f D + gamma_f^2 K, condensation built in */
    int have_lu;
    double gamma_f, phi_f; /* gamma and hub term of the current factor */
    long conv_fails_seen;
    double *W, *H;         /* modal damping (Woodbury): W = S^-1 U (nz x nr), H LU (nr x nr) */
    int *Hpiv;
    long n_factor, n_solve;
} pl_sim_ctx;

pl_status pl_sim_linsol_alloc(pl_sim_ctx *c, pl_error *err);
void pl_sim_linsol_free(pl_sim_ctx *c);
/* The matrix-embedded SUNLinearSolver that solves with I - gamma J through one band solve. */
SUNLinearSolver pl_sim_linsol_new(pl_sim_ctx *c);
/* The Newton solver (SUNNonlinearSolver) for ARKODE around the same structured solve. */
SUNNonlinearSolver pl_sim_nls_new(pl_sim_ctx *c);

/* The integrator (sim_integrator.c): CVODE for BDF/Adams, ARKStep for ESDIRK. Flags are the
 * packages' own (0 success, 1 stop time reached, 2 root, < 0 failure), or PL_INTEG_NOMEM
 * when an object could not be created. */
#define PL_INTEG_NOMEM (-100)
#define PL_INTEG_TSTOP 1 /* CV_TSTOP_RETURN, ARK_TSTOP_RETURN */
#define PL_INTEG_ROOT 2  /* CV_ROOT_RETURN, ARK_ROOT_RETURN */
int pl_integ_create(pl_sim_ctx *c, CVRhsFn rhs, CVRootFn root, CVErrHandlerFn eh, N_Vector atol,
                    int max_order, long max_steps);
void pl_integ_free(pl_sim_ctx *c);
int pl_integ_reinit(pl_sim_ctx *c, double t, CVRhsFn rhs);
int pl_integ_set_stop(pl_sim_ctx *c, double t);
int pl_integ_advance(pl_sim_ctx *c, double tout, double *tret);
double pl_integ_time(const pl_sim_ctx *c);
int pl_integ_gamma(const pl_sim_ctx *c, double *gamma);
long pl_integ_conv_fails(const pl_sim_ctx *c);
void pl_integ_counters(const pl_sim_ctx *c, long *steps, long *nonlin_iters, long *err_fails);
void pl_integ_flag_name(const pl_sim_ctx *c, int flag, char *buf, size_t len);

#endif
