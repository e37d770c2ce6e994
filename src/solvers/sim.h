/* Time simulation internals shared by sim.c (options, right-hand side, pl_simulate),
 * sim_state.c (the stepping state pl_sim), sim_control.c (controllers, sampling, saturation),
 * sim_integrator.c and sim_linsol.c (the structured Newton solve). */
#ifndef PL_SIM_H
#define PL_SIM_H

#include "controller.h"
#include "input_signal.h"
#include "system.h"

#include <cvode/cvode.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_nonlinearsolver.h>
#include <sundials/sundials_nvector.h>

typedef struct pl_sim_ctx {
    const pl_system *s;
    const pl_sim_options *o; /* the copy held by the pl_sim */
    pl_sim_stats *stats;
    int nz, nd;            /* solver coordinates, dynamic coordinates */
    int nc, nx;            /* controller states integrated with the plant; state 2 nd + nc */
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
    /* A held right-hand side (sim.c): its state's 2 nd mechanical values, its inputs and its
     * accelerations (nd), with the hub term; rc_valid once one is held, rc_hit: the last call
     * returned it. */
    double *rc_x, *rc_u, *rc_a, rc_phi;
    int rc_valid, rc_hit;
    double seg_mid;        /* midpoint of the current integration segment (signal pieces) */
    double phi_last;       /* hub term r^T G r at the last right-hand side */
    double pin;            /* prescribed hub motion: the hub pivot added to the Newton matrix */
    double tau;            /* prescribed hub motion: the realizing torque at the last acceleration */
    long n_rhs;
    int fail_nan, fail_stop, fail_ctrl, fail_lu, fail_nomem;
    double fail_t;
    char integ_msg[256], lu_msg[PL_ERROR_LEN];

    /* Inputs and controllers (sim_control.c); one block, ctl_mem. */
    double *ctl_mem;
    double *u_hold;        /* nu: held inputs (pl_sim_set_held_inputs) */
    double *u_samp;        /* nu: sampled controller output in effect (sampled mode) */
    double *u_next;        /* nu: output of the last sample, applied at the next (delay 1) */
    double *ufn;           /* nu: the callback's output */
    int held;              /* some held input is nonzero */
    double *u_min, *u_max; /* nu each, or NULL: limits of the controllers' part */
    double *xc_disc;       /* nc of a discrete controller: its state at the current sample */
    double *xc_tmp;        /* nc scratch */
    double *meas;          /* nm measurements */
    double *ud;            /* nd of the controller: its outputs */
    unsigned char *sat;    /* nu: 1 where the controllers' part was clipped at the last rhs */
    int ctrl_rhs;          /* the linear controller runs inside the right-hand side */
    int fn_rhs;            /* the callback runs inside the right-hand side */
    int sampled;

    /* SUNDIALS objects */
    SUNContext sunctx;
    void *integ;           /* CVODE or ARKStep memory (sim_integrator.c) */
    N_Vector x;
    SUNLinearSolver ls;
    SUNNonlinearSolver nls;
    int newton_exact;      /* linearized model and a Newton matrix equal to the Jacobian */
    int deduce;            /* ARKODE may deduce the stage derivatives from the Newton solution */

    /* structured Newton solver (sim_linsol.c) */
    pl_bandchol lu;      /* S = M(phi_f) + gamma_f D + gamma_f^2 K, condensation built in */
    int have_lu;
    double gamma_f, phi_f; /* gamma and hub term of the current factor */
    long conv_fails_seen;
    double *W, *H;         /* modal damping (Woodbury): W = S^-1 U (nz x nr), H LU (nr x nr) */
    int *Hpiv;
    long n_factor, n_solve;
    /* The linear controller's feedback in the Newton matrix (bordering, rank nd of the
     * controller): see sim_linsol.c. */
    int newton_fb;
    double *fb_mem;
    double *beff;          /* nd x nz: condensed input columns of the driven inputs */
    double *Wc;            /* nd x nz */
    double *Gc;            /* nd x nm: Dc + g Cc (I - g Ac)^-1 Bc */
    double *Hc;            /* nd x nd LU */
    double *Ai;            /* nc x nc LU of I - g Ac */
    double *Y;             /* nc x nm scratch of the factor */
    double *fb_q1, *fb_q2, *fb_qv, *fb_m, *fb_t, *fb_y, *fb_r3; /* nq x3, nm, nd, nc, nc scratch */
    int *Hcpiv, *Aipiv;
    unsigned char *sat_f;  /* sat at the current factor */
} pl_sim_ctx;

/* The options as the stepping state needs them (t_end and dt_out are pl_simulate's). */
pl_status pl_sim_check_options(const pl_system *s, const pl_sim_options *o, pl_error *err);
/* The automatic absolute tolerance (pl_sim_options.atol = 0), m and rad. */
double pl_sim_auto_atol(double rtol, double length);
/* Right-hand side x' = f(t, x) of the state x = [z_d; z_d'; xc] (sim.c). */
int pl_sim_rhs(sunrealtype t, N_Vector x, N_Vector xdot, void *user);

/* Controllers (sim_control.c). */
pl_status pl_simc_check(const pl_system *s, const pl_sim_options *o, pl_error *err);
/* Allocates ctl_mem and sets the mode flags (ctrl_rhs, fn_rhs, sampled, nc). */
pl_status pl_simc_alloc(pl_sim_ctx *c, pl_error *err);
void pl_simc_free(pl_sim_ctx *c);
/* m = Sx [q; qd] - R rho (qd NULL: zero rates; rho NULL: no reference). */
void pl_simc_measure(const pl_controller *k, const double *q, const double *qd, const double *rho,
                     double *m);
/* The reference of the segment: a step selects its side by the segment's midpoint mid. */
void pl_simc_reference(const pl_controller *k, double t, double mid, double rho[2]);
/* u = signals + held + controllers at time t from c->z, c->zd (dynamic entries set) and the
 * integrated controller states xc; writes xc' = Ac xc + Bc m to xcdot when not NULL. Returns
 * nonzero when the callback asks to stop. */
int pl_simc_inputs(pl_sim_ctx *c, double t, const double *xc, double *xcdot);
/* The sample at time t of the state x (2 nd values): runs the controllers, updates the discrete
 * states, saturates and holds (delay). Returns nonzero when the callback asks to stop. */
int pl_simc_sample(pl_sim_ctx *c, double t, const double *xv);
/* Clears the controller states, the held inputs and the sampled outputs. */
void pl_simc_clear(pl_sim_ctx *c);

/* Newton solver (sim_linsol.c). */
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
/* Restart at t from c->x; fresh: forget the last step size too (a new run). */
int pl_integ_reinit(pl_sim_ctx *c, double t, CVRhsFn rhs, int fresh);
int pl_integ_set_stop(pl_sim_ctx *c, double t);
int pl_integ_advance(pl_sim_ctx *c, double tout, double *tret);
double pl_integ_time(const pl_sim_ctx *c);
int pl_integ_gamma(const pl_sim_ctx *c, double *gamma);
long pl_integ_conv_fails(const pl_sim_ctx *c);
void pl_integ_counters(const pl_sim_ctx *c, long *steps, long *nonlin_iters, long *err_fails);
void pl_integ_flag_name(const pl_sim_ctx *c, int flag, char *buf, size_t len);

/* Generalized-alpha (sim_genalpha.c) behind the interface above; c->integ holds its state.
 * Failure flags (< 0, named by pl_ga_flag_name): */
#define PL_GA_TOO_MUCH_WORK (-1)
#define PL_GA_STEP_TINY (-3)
#define PL_GA_LSOLVE_FAIL (-6)
#define PL_GA_RHS_FAIL (-8)
int pl_ga_create(pl_sim_ctx *c, CVRhsFn rhs, CVRootFn root, N_Vector atol, long max_steps);
void pl_ga_free(pl_sim_ctx *c);
int pl_ga_reinit(pl_sim_ctx *c, double t, int fresh);
int pl_ga_set_stop(pl_sim_ctx *c, double t);
int pl_ga_advance(pl_sim_ctx *c, double tout, double *tret);
double pl_ga_time(const pl_sim_ctx *c);
double pl_ga_gamma(const pl_sim_ctx *c);
long pl_ga_conv_fails(const pl_sim_ctx *c);
void pl_ga_counters(const pl_sim_ctx *c, long *steps, long *iters, long *fails);
const char *pl_ga_flag_name(int flag);
/* Fixed steps of h (s; the stops still clip them), no error test; 0: step control. */
void pl_ga_fix_step(pl_sim_ctx *c, double h);
/* The method's coefficients of the spectral radius rho at infinite frequency. */
void pl_ga_coefficients(double rho, double *am, double *af, double *beta, double *gam);
/* One step of size h from the state x0 (nx values) at t with the pseudo-accelerations a0
 * (nx - nd values, of the rates and controller states), without error control: the one-step
 * map (x1, a1) whose amplification matrix the tests check. 0 or a failure flag. */
int pl_ga_probe(pl_sim_ctx *c, double t, double h, const double *x0, const double *a0, double *x1,
                double *a1);
/* The same two on a stepping state created with method PL_SIM_GENALPHA (sim_state.c): the tests'
 * access to the fixed-step method (its order and its amplification matrix). */
pl_status pl_sim_ga_fix_step(pl_sim *sim, double h, pl_error *err);
pl_status pl_sim_ga_probe(pl_sim *sim, double h, const double *x0, const double *a0, double *x1,
                          double *a1, pl_error *err);
/* x = (I - gamma J)^-1 b of the structured Newton matrix (sim_linsol.c; x may be b), gamma from
 * the integrator; returns a SUNLS_* code (> 0 recoverable). */
int pl_sim_structured_solve(pl_sim_ctx *c, const double *b, double *x);

/* pl_simulate with method PL_SIM_EXACT (sim_exact.c): checks its own options. */
pl_status pl_sim_exact(const pl_system *s, const pl_sim_options *o, pl_sim_sink sink, void *sink_user,
                       pl_sim_stats *stats, pl_error *err);

/* The stepping state (sim_state.c) as pl_simulate uses it: horizon > 0 is a stop of the
 * integrator (t_end); dense = 1 takes the state at t_target from the dense output without
 * stopping there. Rows read the state with pl_sim_row_of. */
pl_status pl_sim_create_run(const pl_system *s, const pl_sim_options *o, double horizon,
                            pl_sim **out, pl_error *err);
pl_status pl_sim_advance_to(pl_sim *sim, double t_target, int dense, pl_error *err);
/* The row of the current state; field points computed when asked. Returns nonzero when
 * the last advance stopped because the tip diverged (its message in *div). */
int pl_sim_row_of(pl_sim *sim, pl_sim_row *row, pl_error *div);

/* The acceleration of c->z, c->zd, c->u at time t into c->f (sim.c). */
void pl_sim_accel(pl_sim_ctx *c, double t);

/* Prescribed hub motion (sim_prescribed.c). The refusals (torque signal, controller on the
 * torque or with a reference, a system linearized about a spin). */
pl_status pl_simp_check(const pl_system *s, const pl_sim_options *o, pl_error *err);
/* The pin added to the hub pivot of the Newton matrix, far above every mass entry. */
double pl_simp_pin(const pl_system *s);
/* The hub diagonal of the pinned Newton matrix M + gamma D + gamma^2 K (+ pin) of phi. */
double pl_simp_pivot(const pl_sim_ctx *c, double gamma, double phi);
/* f (forces, z) -> accelerations with the hub's prescribed theta''(t); returns tau (N m). */
double pl_simp_solve(const pl_sim_ctx *c, double t, double phi, double *f);
/* Sets the hub entries of the state x (2 nd values) to theta(t), theta'(t) in the paper's
 * coordinates (uses c->z, c->q). */
void pl_simp_set_hub(pl_sim_ctx *c, double t, double *xv);
/* Without the stiffening: |tip| beyond L/2 is the spurious divergence; its message in *div. */
int pl_simp_diverged(const pl_system *s, double t, double tip, pl_error *div);

#endif
