/* piezolink: dynamic models of a smart materials robot (one flexible link on a motor hub,
 * covered above and below by piezoelectric layers), after Ge, Lee and Gong, "Dynamic Modeling
 * of a Smart Materials Robot". The one public header; every public name starts with pl_.
 *
 * Conventions: SI units everywhere (m, kg, s, N, V, rad); frequencies in Hz unless a name says
 * rad_s. Functions return a pl_status and, when `err` is not NULL, fill it with a one-line
 * message. The library never prints and never exits. Objects are built once (a model, pl_system)
 * and used read-only by the solvers; everything that evolves lives in the caller's arrays.
 */
#ifndef PIEZOLINK_H
#define PIEZOLINK_H

#include <stddef.h>

#ifndef PL_API
#define PL_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------------------------ */
/* Status, errors, memory                                                                      */
/* ------------------------------------------------------------------------------------------ */

typedef enum pl_status {
    PL_OK = 0,
    PL_E_INVALID,      /* a parameter, option or input is out of its allowed range */
    PL_E_NOMEM,        /* an allocation failed, or the model would not fit in memory */
    PL_E_IO,           /* a file could not be read or written */
    PL_E_NUMERIC,      /* singular matrix, NaN/Inf, a root finder that did not converge, a
                          simulated state that diverged */
    PL_E_SOLVER,       /* the time integrator failed (error test or Newton failures, too much work) */
    PL_E_INTERRUPTED,  /* stopped by the caller (pl_sim_options.stop flag) */
    PL_E_EXTERNAL      /* an outside program (gnuplot) is missing or failed */
} pl_status;

#define PL_ERROR_LEN 512
typedef struct pl_error {
    pl_status status;
    char message[PL_ERROR_LEN];
} pl_error;

const char *pl_version(void);
const char *pl_status_name(pl_status s);

/* Allocator hook (the one process-wide setting, as in Box2D): every allocation the library makes
 * goes through it. Set it before building objects; NULL functions restore malloc/free. */
typedef void *(*pl_alloc_fn)(size_t size, void *user);
typedef void (*pl_free_fn)(void *ptr, void *user);
void pl_set_allocator(pl_alloc_fn alloc_fn, pl_free_fn free_fn, void *user);

/* ------------------------------------------------------------------------------------------ */
/* Parameters (params.c): the paper's Table 1 and what follows from it                        */
/* ------------------------------------------------------------------------------------------ */

#define PL_MAX_PATCHES 32

/* An actuator patch: a uniform voltage acts on the piezo layers over [x_start, x_end] (m). */
typedef struct pl_patch {
    double x_start, x_end; /* m, 0 <= x_start < x_end <= length */
} pl_patch;

typedef struct pl_params {
    double hub_inertia; /* I_h, kg m^2 */
    double a;           /* beam thickness, m */
    double c1;          /* upper piezo layer thickness, m */
    double c2;          /* lower piezo layer thickness, m */
    double b;           /* width of beam and layers, m */
    double rho1;        /* beam density, kg/m^3 */
    double rho2;        /* piezo density, kg/m^3 */
    double tip_mass;    /* m_3, point payload at x = L, kg */
    double length;      /* L, m */
    double c11_beam;    /* c11^M, N/m^2 */
    double c11_piezo;   /* c11^S, N/m^2 */
    double mu33;        /* permeability, H/m */
    double beta22;      /* impermeability, m/F */
    double h12;         /* piezo coupling, V/m */
    int n_patches;
    pl_patch patch[PL_MAX_PATCHES];
} pl_params;

/* Per-unit-length quantities (nomenclature of the paper) and the stability case (eqs. 47-49). */
typedef struct pl_derived {
    double rho_L;        /* kg/m */
    double c_L;          /* N m^2 */
    double h_L;          /* V (coupling per unit length) */
    double beta_L;       /* m^3/F (b (c1 + c2) beta22) */
    double mu_L;         /* H m */
    double EI_eff;       /* c_L - h_L^2/beta_L, N m^2 */
    double h12_critical; /* h12 at which c_L beta_L = h_L^2, V/m (inf when c1 == c2) */
    double J_total;      /* I_h + rho_L L^3/3 + m3 L^2, kg m^2 (rigid-body inertia) */
    int stability_case;  /* 1: c_L beta_L > h_L^2 (harmonic), 2: < (divergent), 3: = (trivial) */
} pl_derived;

/* Table 1 exactly, with the default actuator patches (4 equal patches from the root). */
void pl_params_default(pl_params *p);
/* Checks every field (finite, positive sizes, patches inside [0, L] and not overlapping). */
pl_status pl_params_validate(const pl_params *p, pl_error *err);
void pl_params_derive(const pl_params *p, pl_derived *d);

/* ------------------------------------------------------------------------------------------ */
/* Parameter files (config.c): INI sections [hub] [beam] [piezo] [payload] [patch.N]          */
/* ------------------------------------------------------------------------------------------ */

/* Reads FILE (format: README, "Parameter files") over the values already in *p; keys not in the file keep
 * their values. If the file has any [patch.N] (N = 1..32, gaps allowed) or [patches] count,
 * its patches, in increasing N, replace those in *p. Errors (PL_E_INVALID) read
 * "FILE:LINE: section.key = value: why (allowed: ...)"; an unreadable file is PL_E_IO
 * "FILE: cannot read: reason". *p is left unchanged on failure. */
pl_status pl_config_load(const char *path, pl_params *p, pl_error *err);
/* Applies one "section.key=value" override (as --set gives it): the keys of the file, with
 * patch.N.start/end for the existing patch N (1-based) and patches.count=K keeping the first K.
 * Errors read "--set ASSIGNMENT: why (allowed: ...)"; *p is left unchanged on failure. */
pl_status pl_config_set(pl_params *p, const char *assignment, pl_error *err);
/* Writes *p (validated first) as an INI file that pl_config_load reads back to the same values
 * (%.17g), atomically ("-" writes to standard output). */
pl_status pl_config_write(const char *path, const pl_params *p, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Models and the common system (system.c, amm.c, fem.c)                                       */
/* ------------------------------------------------------------------------------------------ */

typedef enum pl_model_kind {
    PL_MODEL_AMM = 0,      /* assumed modes, eqs. 66-78 */
    PL_MODEL_FEM = 1,      /* reduced FEM, eq. 96 (electrical DOFs condensed) */
    PL_MODEL_FEM_FULL = 2, /* full FEM, eq. 95 (electrical DOFs dynamic) */
    PL_MODEL_PDE = 3       /* exact linearized PDE (pde.c; frequency domain only) */
} pl_model_kind;

typedef enum pl_magnetic_field {
    PL_MAGNETIC_ELEMENT = 0, /* the paper's FEM: H restarts in every element (eq. 81) */
    PL_MAGNETIC_ROOT = 1     /* H_z(x) = -int_0^x D-dot from the root (eq. 9) */
} pl_magnetic_field;

typedef struct pl_model_options {
    pl_model_kind kind;
    int size;                  /* modes (AMM) or elements (FEM) */
    pl_magnetic_field magnetic; /* FEM full only */
} pl_model_options;

/* Limits that a model build refuses beyond (with the memory it would need). */
#define PL_MAX_MODES 100
#define PL_MAX_ELEMENTS 10000000

/* The common second-order system of every finite model (eqs. 76, 95, 96):
 *     M(q) q'' + g(q, q') + D q' + K q = B u,   y = C q,
 *     M(q) = M0 + e_theta e_theta^T (w^T G w),  g from it (eqs. 77-78),
 * q = the paper's coordinates [theta, elastic..., (electrical...)], u = [tau, V_1..V_p, F_tip],
 * y = [theta, tip deflection w(L), root strain, (patch charges, full FEM)].
 * Opaque; built once, then read-only. */
typedef struct pl_system pl_system;

/* Inputs and outputs by index. */
enum { PL_IN_TORQUE = 0 };       /* then PL_IN_TORQUE + k for patch k (1-based), then tip force */
enum { PL_OUT_THETA = 0, PL_OUT_TIP = 1, PL_OUT_STRAIN = 2 }; /* then charges (full FEM) */

/* Memory a build would take, bytes (for --dry-run and the refusal of absurd sizes). */
pl_status pl_system_estimate(const pl_params *p, const pl_model_options *o, double *bytes,
                             pl_error *err);
pl_status pl_system_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                          pl_error *err);
void pl_system_free(pl_system *s);

pl_model_kind pl_system_kind(const pl_system *s);
int pl_system_size(const pl_system *s);     /* modes or elements */
int pl_system_ndof(const pl_system *s);     /* dynamic coordinates q */
int pl_system_ninputs(const pl_system *s);  /* 1 + patches + 1 */
int pl_system_noutputs(const pl_system *s);
int pl_system_input_tipforce(const pl_system *s); /* index of the tip force input */
/* Name of coordinate q_i ("theta", "v3", "phi3", "d3", "q2"; "" out of range), written to buf
 * (computed on demand, the system stores no names); returns buf. */
#define PL_NAME_LEN 16
const char *pl_system_dof_name(const pl_system *s, int i, char buf[PL_NAME_LEN]);
const char *pl_system_dof_unit(const pl_system *s, int i); /* "rad", "m", "C/m^2", "m^1.5" */
int pl_system_dof_is_electrical(const pl_system *s, int i);
const char *pl_system_input_name(const pl_system *s, int j);  /* "tau", "V1", ..., "F_tip" */
const char *pl_system_input_unit(const pl_system *s, int j);
const char *pl_system_output_name(const pl_system *s, int k); /* "theta", "tip", "strain", "charge1" */
const char *pl_system_output_unit(const pl_system *s, int k);
const pl_params *pl_system_params(const pl_system *s);

/* Dense copies of the linearized matrices at rest, in the paper's coordinates q (n = ndof):
 * M, D, K are n x n (reduced FEM: K = K^M - K^CT K^E^-1 K^C), B is n x ninputs, C is
 * noutputs x n, all column-major. Any pointer may be NULL. Refused above max_n. */
pl_status pl_system_dense(const pl_system *s, int max_n, double *M, double *D, double *K,
                          double *B, double *C, pl_error *err);
/* Products in the paper's coordinates, O(n): out = M0 x, K x (condensed for the reduced FEM). */
pl_status pl_system_mass_apply(const pl_system *s, const double *x, double *out, pl_error *err);
pl_status pl_system_stiffness_apply(const pl_system *s, const double *x, double *out,
                                    pl_error *err);
/* Outputs y = C q (noutputs values). */
void pl_system_outputs(const pl_system *s, const double *q, double *y);
/* Deflection w(x) (m) and curvature w''(x) (1/m) of the configuration q at x in [0, L]. */
pl_status pl_system_deflection(const pl_system *s, const double *q, double x, double *w,
                               double *curvature, pl_error *err);
/* Energies of a state (q, q'): kinetic (mechanical + magnetic) and potential, J. For the reduced
 * FEM the condensed electrical energy is included in the potential. */
pl_status pl_system_energy(const pl_system *s, const double *q, const double *qdot,
                           const double *u, double *kinetic, double *potential, pl_error *err);

/* Damping (none by default, as in the paper): D = beta K (stiffness-proportional, s) plus modal
 * damping with ratio zeta on the first n_modes elastic modes of the linearized model. The rigid
 * rotation is never damped. */
pl_status pl_system_set_damping(pl_system *s, double beta, double zeta, int n_modes,
                                pl_error *err);

/* FEM element matrices of the Appendix for element i (1-based) of length h (m), in the
 * element's coordinates [theta, v_a, phi_a, v_b, phi_b] and [d_a, d_b]; alpha = [v_a, phi_a,
 * v_b, phi_b] enters N_11 (eq. 82). Unscaled: K_i^M = c_L P^M, K_i^E = beta_L P^E,
 * K_i^C = h_L P^C, M_i^E = mu_L N^E, M_i^M = rho_L N^M. Row-major 5x5, 2x2, 2x5. */
void pl_fem_element(int i, double h, const double alpha[4], double NM[25], double NE[4],
                    double PM[25], double PE[4], double PC[10]);

/* AMM: the first n roots v_i of the frequency equation (46) for mass ratio
 * m3/(rho_L L) >= 0, by bracketing (none missed or repeated). */
pl_status pl_amm_roots(double mass_ratio, int n, double *v, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Modes and stiffness eigenvalues (modes.c)                                                   */
/* ------------------------------------------------------------------------------------------ */

typedef struct pl_mode_result {
    int count;
    double *omega_rad_s;  /* natural frequencies (0 for the rigid mode), rad/s; negative:
                             a divergence rate, 1/s (stability case 2) */
    double *freq_hz;
    int *is_electrical;   /* 1 for electrical modes of the full FEM */
    double *shapes;       /* ndof x count, column-major, M0-normalized (may be NULL) */
} pl_mode_result;

/* The first `count` natural frequencies of the linearized system at rest (K x = w^2 M0 x),
 * including the zero rigid-body mode of the free hub (first, exactly 0), then ordered by
 * |w^2|; with_shapes also returns the eigenvectors (in q, x^T M0 x = 1). Each eigenpair is
 * refined with the structured band factor. In stability case 2 (EI* < 0) elastic eigenvalues
 * are negative: such a mode has omega_rad_s = -sqrt(-w^2), a divergence rate (1/s), and
 * freq_hz = omega_rad_s / (2 pi) is negative too. Works for any model and size (O(ndof) per
 * iteration above 400 coordinates). */
pl_status pl_modes(const pl_system *s, int count, int with_shapes, pl_mode_result *out,
                   pl_error *err);
void pl_mode_result_free(pl_mode_result *r);

/* All eigenvalues of the stiffness K (ascending, N/m or N m per coordinate, as in Tables 2-3),
 * dense (LAPACKE_dsyev), refused above 2000 coordinates. *n is set to the count; the caller
 * frees *values with pl_free. */
pl_status pl_stiffness_eigenvalues(const pl_system *s, double **values, int *n, pl_error *err);
void pl_free(void *p);

/* ------------------------------------------------------------------------------------------ */
/* Exact linearized PDE (pde.c)                                                                 */
/* ------------------------------------------------------------------------------------------ */

/* The first `count` natural frequencies of the linearized PDE (rad/s), the rigid mode (0) first
 * (count >= 1). mu_L is neglected (the mechanical problem of eqs. 29-32 with the corrected tip
 * moment); they do not depend on the patches. In stability case 2 (EI* = c_L - h_L^2/beta_L < 0)
 * the elastic entries are negative: -sigma, the divergence rates (1/s), as in pl_modes.
 * PL_E_INVALID in case 3 (EI* = 0). */
pl_status pl_pde_frequencies(const pl_params *p, int count, double *omega_rad_s, pl_error *err);
/* The first `count` nonzero roots bL of the characteristic equation
 *   eta (bL)^3 [1 + cos bL cosh bL + m (cos bL sinh bL - sin bL cosh bL)]
 *     + sin bL cosh bL - cos bL sinh bL + 2 m bL sin bL sinh bL = 0
 * for the hub ratio eta = I_h/(rho_L L^3) and tip mass ratio m = m3/(rho_L L), ascending;
 * eta = INFINITY gives the clamped-free case. omega = (bL)^2 sqrt(EI* / rho_L) / L^2. */
pl_status pl_pde_roots(double eta, double mass_ratio, int count, double *bl, pl_error *err);

/* Exact transfer functions G(j omega) of the PDE linearized at rest, from input `input`
 * (0 = torque N m, 1..n_patches = patch voltage V, n_patches + 1 = transverse tip force N) to
 * output `output` (PL_OUT_THETA rad, PL_OUT_TIP w(L) m, PL_OUT_STRAIN -(a/2 + c1) w''(0)) at n
 * frequencies f_hz (> 0, Hz). with_mu = 0: mu_L neglected (item 1, EI* model); with_mu = 1:
 * the electrical kinetic energy included (corrected eqs. 22/27 of NOTES, 6-state model).
 * re, im: n values each. Near a resonance the value is large and finite; at an exact undamped
 * resonance (reciprocal condition below 64 eps) it is NaN and singular[i] is set to 1, as in
 * pl_freqresp; singular may be NULL: such a point then makes the call return PL_E_NUMERIC
 * naming the first one (every other frequency is still computed). */
pl_status pl_pde_freqresp(const pl_params *p, int input, int output, int with_mu,
                          const double *f_hz, int n, double *re, double *im, int *singular,
                          pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Time simulation (sim.c, signal.c, damping.c)                                                */
/* ------------------------------------------------------------------------------------------ */

/* An input signal u(t), in the unit of its input (N m, V, N): parsed from "pulse:AMP,DURATION"
 * (AMP for 0 <= t < DURATION), "step:AMP[,T0]" (AMP from T0, default 0), "sine:AMP,FREQ_HZ[,PHASE]"
 * (AMP sin(2 pi f t + PHASE), PHASE in rad), "chirp:AMP,F0,F1,DURATION" (linear chirp from F0 to
 * F1 Hz over DURATION, 0 after), "table:FILE.csv" (rows t_s,value, an optional header line;
 * strictly increasing times; piecewise linear, the first value before the first row and the last
 * after the last), or "0". Errors read "SPEC: why (allowed: ...)", for tables "FILE:LINE: why". */
typedef struct pl_signal pl_signal;
pl_status pl_signal_parse(const char *spec, pl_signal **out, pl_error *err);
void pl_signal_free(pl_signal *sig);
double pl_signal_eval(const pl_signal *sig, double t); /* NULL means 0 */
/* Times in (t0, t1) where the signal or its slope jumps (pulse end, step time, chirp end, table
 * knots): the integrator stops and restarts there. Stores at most max (times may be NULL) and
 * returns the number of such times. */
int pl_signal_breaks(const pl_signal *sig, double t0, double t1, double *times, int max);

/* Closed loop by a callback (any law, nonlinear included): u (ninputs values, zeroed before the
 * call) from time, state (q, q') in the paper's coordinates and outputs y; it is added to the
 * signal inputs. Continuous (sample_time == 0): evaluated inside the right-hand side and at the
 * output rows; the Newton matrix cannot know its Jacobian, so the integrator then iterates every
 * implicit stage to its convergence test (no one-iteration or deduced-derivative shortcut).
 * Sampled (sample_time > 0): called once per sample. Return nonzero to stop the run
 * (PL_E_INTERRUPTED). */
typedef int (*pl_control_fn)(double t, const double *q, const double *qdot, const double *y,
                             double *u, void *user);

/* A linear controller block (PD, strain-rate feedback, state feedback, LTI; built by the
 * controller constructors): measurements m = Sx x - R rho(t) of x = [q; q'], states xc, outputs
 * added to the driven inputs. Continuous: its feedback enters the Newton matrix exactly (a
 * correction of rank <= its driven inputs, O(N) per step) and its states are integrated with
 * the plant. Discrete (sample time Ts): run at the samples of pl_sim_options.sample_time. */
typedef struct pl_controller pl_controller;

typedef enum pl_sim_method {
    PL_SIM_BDF = 0,  /* BDF with Newton iterations on the structured Newton matrix (stiff) */
    PL_SIM_ADAMS = 1, /* Adams-Moulton with fixed-point iterations (non-stiff models only) */
    PL_SIM_ESDIRK = 2 /* ARKODE's L-stable 4th-order ESDIRK (6 stages), same Newton matrix */
} pl_sim_method;

/* The automatic absolute tolerance (atol = 0): rtol * s * L (L the beam length, m; the same
 * number in rad for the angles) with s = PL_SIM_ATOL_SIZE for rtol >= 1e-8 (1e-10 at the default
 * rtol and L = 1 m), s = 1e-5 for rtol <= 1e-10, geometric in between. */
#define PL_SIM_ATOL_SIZE 1e-2

typedef struct pl_sim_options {
    double t_end;        /* s */
    double dt_out;       /* output interval, s */
    /* Integrator tolerances. The local error of every state component x_i per step is held to
     * rtol |x_i| + atol_i (rates: atol_i = atol * rate_scale); the global error grows from it
     * with the time span and the conditioning of the motion (measured on closed loops: up to 20
     * times for ESDIRK, 100 for BDF). atol is in m and rad (scaled by h_L/beta_L for the electrical coordinates
     * of the full FEM; controller states use atol as it is); 0 (the default) is automatic (see
     * PL_SIM_ATOL_SIZE): at rtol <= 1e-10 the error follows rtol for motions above 10 um; at
     * the default rtol 1e-8 the rates' absolute part, 1e-7 m/s, bounds it. */
    double rtol, atol;
    double rate_scale;   /* 1/s: the rates' absolute tolerance is atol * rate_scale (0: 1e3) */
    int max_order;       /* BDF: largest order (1-5; 0: 2 for the FEM, whose undamped high modes
                            make orders 3-5 unstable, and 5 for the AMM); Adams: 1-12 (0: 12);
                            ESDIRK: must be 0 (one fixed method) */
    pl_sim_method method;
    int linear;          /* 1: integrate the linearized system (no centripetal terms) */
    const pl_signal *const *inputs; /* ninputs signals (NULL entries mean 0); may be NULL */
    pl_control_fn controller;       /* adds to the signal inputs; may be NULL */
    void *controller_user;
    const pl_controller *ctrl;      /* adds to the signal inputs; may be NULL (both may be set) */
    /* Sampled-data control: 0 = continuous. > 0 (s): the controllers (ctrl and the callback)
     * run at t0, t0 + T, t0 + 2T, ... (t0 the start) on the state there, and their output is
     * held until the next sample (exact zero-order hold: the integrator stops and restarts at
     * every sample). A discrete ctrl needs sample_time == its Ts; a continuous ctrl with states
     * is refused (discretize it first); one without states (PD, static gains) is sampled. */
    double sample_time;
    int delay;           /* 0, or 1: the output computed at a sample is applied from the next
                            one (one sample of computation delay; zero before). sampled only */
    /* Saturation of the controllers' part of each input (ninputs values each, -/+INFINITY for
     * none; NULL: no limit): u_j = signal_j + held_j + clamp(controller_j, u_min_j, u_max_j).
     * Continuous saturation makes the right-hand side piecewise: the Newton matrix drops the
     * saturated inputs' feedback and the integrator iterates every stage to convergence. */
    const double *u_min, *u_max;
    const double *q0, *qdot0;       /* initial state (ndof each); NULL means at rest */
    int field_points;    /* deflection w(x) at this many equally spaced x in [0, L] per row */
    double max_tip;      /* m: |w(L)| beyond this stops the run as diverged (0: 10 L) */
    long max_steps;      /* integrator steps allowed per output interval (0: 100000) */
    volatile int *stop;  /* set to nonzero (from a signal handler) to stop the run */
} pl_sim_options;

/* 2 s, 1 ms rows, rtol 1e-8, atol 0 (automatic: 1e-10 m and rad at L = 1 m), ESDIRK,
 * continuous, no controller */
PL_API void pl_sim_options_default(pl_sim_options *o);

/* One output row, handed to the sink as soon as it is computed. */
typedef struct pl_sim_row {
    double t;
    const double *q, *qdot; /* ndof each */
    const double *y;        /* noutputs */
    const double *u;        /* ninputs (signals plus held inputs plus controllers) */
    double energy;          /* kinetic (mechanical + magnetic) + potential, J */
    double tip_rate;        /* m/s */
    const double *field;    /* field_points values of w(x), m, or NULL */
} pl_sim_row;
typedef int (*pl_sim_sink)(const pl_sim_row *row, void *user); /* nonzero stops the run */

typedef struct pl_sim_stats {
    long steps, rhs_evals, jac_evals, lin_solves; /* jac_evals: Newton-matrix factorizations */
    long nonlin_iters, err_test_fails;
    double t_reached;
    double peak_tip, peak_tip_time; /* largest |w(L)| over the run, m (signed value), and when, s */
    double first_extremum_tip, first_extremum_time; /* first zero of the tip rate after the start */
    double final_theta;             /* rad */
    double energy_initial, energy_final; /* J */
    double wall_seconds;
} pl_sim_stats;

/* Integrates from t = 0 to o->t_end. Rows go to sink (may be NULL) at 0, dt_out, 2 dt_out, ...
 * and t_end. Extrema of w(L) are located by root finding on the tip rate, not on the output
 * grid. On failure (PL_E_SOLVER, PL_E_NUMERIC with the time reached, PL_E_INTERRUPTED) the rows
 * already delivered stay valid and stats holds the run so far. It is the loop of the stepping
 * API below, with rows taken from the integrator's dense output between its stops (input breaks,
 * samples, t_end) so that the rows do not limit its steps. */
PL_API pl_status pl_simulate(const pl_system *s, const pl_sim_options *o, pl_sim_sink sink,
                             void *sink_user, pl_sim_stats *stats, pl_error *err);

/* Stepping API: a simulation state (integrator, controller states, held inputs, statistics)
 * created from a system and options and advanced by the caller, e.g. around a digital
 * controller of its own. The system is only read: several states may share one system, each
 * used by one thread at a time. The options' signals, controller, callback data and stop flag
 * must outlive the state; the options struct, its inputs array, u_min and u_max are copied, q0
 * and qdot0 read at the creation. */
typedef struct pl_sim pl_sim;

/* Checks the options (as pl_simulate, t_end and dt_out aside) and starts at t = 0 in o->q0,
 * o->qdot0 (sampled: the controllers run there). */
PL_API pl_status pl_sim_create(const pl_system *s, const pl_sim_options *o, pl_sim **out,
                               pl_error *err);
PL_API void pl_sim_free(pl_sim *sim);
/* Restarts at time t (s) in the state q, qdot (ndof each, NULL: 0): controller states and held
 * inputs zero, statistics cleared, a fresh integrator; samples at t, t + T, ... */
PL_API pl_status pl_sim_reset(pl_sim *sim, double t, const double *q, const double *qdot,
                              pl_error *err);
/* Inputs (ninputs values, NULL: zeros) added to the signals from the current time on. When they
 * change, the integrator restarts there (its history would carry the jump); unchanged values
 * keep it running. */
PL_API pl_status pl_sim_set_held_inputs(pl_sim *sim, const double *u, pl_error *err);
/* Integrates to t_target (>= the current time, s). The integrator stops exactly at t_target
 * (the state there is not interpolated) and keeps its history, so consecutive calls cost no more
 * than one run; it restarts only at input breaks, reference breaks and samples. Failures as
 * pl_simulate's: the state then stays at the last time reached (pl_sim_time). A diverged tip
 * (|w(L)| > max_tip) returns PL_E_NUMERIC with the state at t_target readable. */
PL_API pl_status pl_sim_advance(pl_sim *sim, double t_target, pl_error *err);
/* The state at the current time: pointers into the simulation state, valid until the next call
 * that changes it. */
PL_API double pl_sim_time(const pl_sim *sim);
PL_API const double *pl_sim_q(const pl_sim *sim);       /* ndof */
PL_API const double *pl_sim_qdot(const pl_sim *sim);    /* ndof */
PL_API const double *pl_sim_outputs(const pl_sim *sim); /* noutputs */
PL_API const double *pl_sim_inputs(const pl_sim *sim);  /* ninputs: all that acts on the plant */
/* The controller states xc (continuous: integrated; discrete: at the last sample), NULL when
 * the controller has none. */
PL_API int pl_sim_ncontroller_states(const pl_sim *sim);
PL_API const double *pl_sim_controller_states(const pl_sim *sim);
/* Kinetic (mechanical + magnetic) and potential energy, J (either pointer may be NULL). */
PL_API void pl_sim_energy(const pl_sim *sim, double *kinetic, double *potential);
/* The statistics since the start or the last reset. */
PL_API void pl_sim_get_stats(const pl_sim *sim, pl_sim_stats *stats);

/* Static configuration under constant inputs u (ninputs values) with the hub pinned at
 * theta = 0: K q = B u on the elastic rows (reduced FEM: K_red), solved with the band factor.
 * q has ndof values. An initial deflection "the static shape under a tip force". */
pl_status pl_sim_static_deflection(const pl_system *s, const double *u, double *q, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Frequency responses (freq.c)                                                                */
/* ------------------------------------------------------------------------------------------ */

/* G(j 2 pi f) from input j to output k of the linearized system at rest, at n frequencies (Hz),
 * by a structured O(n) solve per frequency. singular[i] is set to 1 where the point is an
 * undamped resonance (the value is then NaN). singular may be NULL: a singular point then
 * makes the call return PL_E_NUMERIC naming its frequency (every point is still computed). */
pl_status pl_freqresp(const pl_system *s, int input, int output, const double *f_hz, int n,
                      double *re, double *im, int *singular, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Export (export.c)                                                                           */
/* ------------------------------------------------------------------------------------------ */

typedef enum pl_export_format { PL_EXPORT_MAT = 0, PL_EXPORT_JSON = 1, PL_EXPORT_CSV = 2 } pl_export_format;
#define PL_EXPORT_MAX_DENSE 2000 /* default limit on the states of a dense first-order A */
typedef struct pl_export_options {
    pl_export_format format;
    int max_dense_states;  /* dense A (2 ndof states) refused above this; <= 0: the default */
    int second_order_only; /* 1: only Mq, Dq, Kq, Bq, Cq (sparse where large), any size */
} pl_export_options;
/* Writes the linearized model at rest: the second-order matrices Mq, Dq, Kq, Bq, Cq in the
 * paper's coordinates q (FEM: Mq, Kq, Dq sparse; reduced FEM: also the augmented KM, KC, KE,
 * sparse) and the first-order state space A, B, C, D with x = [q; q'], with the names and units
 * of states, inputs and outputs. MAT5 (matio), JSON (one file) or CSV (a folder of files, one per
 * matrix). The file appears atomically (nothing is left behind on failure). A dense A larger
 * than max_dense_states is refused with PL_E_INVALID (use second_order_only). */
pl_status pl_export(const pl_system *s, const pl_export_options *o, const char *path, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Plots and report (plot.c, report.c)                                                         */
/* ------------------------------------------------------------------------------------------ */

/* Figures are drawn by gnuplot run as a child process. For an output FILE.png|.svg|.pdf the data
 * go to FILE.csv and a readable script to FILE.gp beside it; `gnuplot FILE.gp` in that folder
 * redraws the figure after the script is edited. If gnuplot is not on PATH the call returns
 * PL_E_EXTERNAL and keeps the CSV and the script. */

/* One curve: n points (x[i], y[i]); a NaN leaves a gap (a singular frequency, say). For Bode
 * plots x is the frequency (Hz), y the magnitude (dB) and y2 the phase (deg); y2 is NULL in
 * other plots. */
typedef struct pl_plot_series {
    const char *label; /* legend entry (printed literally) */
    const double *x, *y, *y2;
    int n;
    int points;        /* 1: mark the points as well as joining them (convergence plots) */
} pl_plot_series;

typedef struct pl_plot_options {
    const char *title;
    const char *xlabel, *ylabel; /* with units, gnuplot enhanced text: "h_{12} (V/m)" */
    const char *y2label;         /* Bode phase panel; NULL: "phase (deg)" */
    int logx, logy;
    int width, height;           /* pixels (PNG, SVG; PDF at 100 px per inch); 0: 1000 x 700 */
    double xmin, xmax;           /* axis range when xmin < xmax; otherwise automatic */
    double ymin, ymax;
    int has_hline;               /* a horizontal reference line y = hline (the zero line) */
    double hline;
    int has_vline;               /* a vertical marker x = vline with a label (critical h12) */
    double vline;
    const char *vline_label;
    const char *key;             /* gnuplot legend placement ("top right", ...); NULL: automatic */
    const char *gnuplot;         /* the program; NULL: "gnuplot" found on PATH */
} pl_plot_options;

void pl_plot_options_default(pl_plot_options *o); /* 1000 x 700, linear axes, automatic ranges */
/* Curves against x in one panel. */
pl_status pl_plot_xy(const pl_plot_series *series, int n_series, const pl_plot_options *o,
                     const char *path, pl_error *err);
/* Bode diagram: two aligned panels, magnitude (o->ylabel, dB) over phase (deg), log frequency. */
pl_status pl_plot_bode(const pl_plot_series *series, int n_series, const pl_plot_options *o,
                       const char *path, pl_error *err);
/* Magnitude (dB) and unwrapped phase (deg) of n complex values; NaN where re or im is NaN. */
void pl_bode_mag_phase(const double *re, const double *im, int n, double *mag_db,
                       double *phase_deg);
/* The first `count` elastic mode shapes w(x) of s (each scaled to max |w| = 1) on `points`
 * positions along the beam, plotted against x (m). */
pl_status pl_plot_mode_shapes(const pl_system *s, int count, int points,
                              const pl_plot_options *o, const char *path, pl_error *err);
/* Stability map: the lowest nonzero eigenvalue of K (full FEM) and of K_red (reduced FEM) with
 * `elements` elements against h12 on [h12_min, h12_max] (V/m, log spaced, `points` values),
 * with the zero line and the critical h12 of pl_params_derive marked. */
pl_status pl_plot_stability_map(const pl_params *p, int elements, double h12_min,
                                double h12_max, int points, const pl_plot_options *o,
                                const char *path, pl_error *err);

/* `piezolink reproduce`: every table and figure of the paper, regenerated, into one folder. */
typedef void (*pl_progress_fn)(const char *artefact, double seconds, void *user);
typedef struct pl_report_options {
    const char *out_dir;       /* created if missing (its parent must exist); NULL: "report" */
    int quick;                 /* coarser grids and looser tolerances: a few seconds */
    const char *config_label;  /* where the parameters came from, shown in the report */
    const char *gnuplot;       /* NULL: "gnuplot" on PATH */
    pl_progress_fn progress;   /* called once per artefact written, with its wall time (s) */
    void *progress_user;
} pl_report_options;

void pl_report_options_default(pl_report_options *o);
/* Writes index.html, summary.json, the tables and every figure (PNG + CSV + gnuplot script)
 * into o->out_dir. An unwritable folder fails before anything is written. Without gnuplot the
 * data, scripts and the page are still written and PL_E_EXTERNAL is returned. */
pl_status pl_reproduce(const pl_params *p, const pl_report_options *o, pl_error *err);

#ifdef __cplusplus
}
#endif
#endif /* PIEZOLINK_H */
