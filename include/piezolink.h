/* piezolink: dynamic models of a smart materials robot (one flexible link on a motor hub,
 * covered above and below by piezoelectric layers), after Ge, Lee and Gong, "Dynamic Modeling
 * of a Smart Materials Robot". The one public header; every public name starts with pl_.
 *
 * Conventions: SI units everywhere (m, kg, s, N, V, rad); frequencies in Hz unless a name says
 * rad_s. Functions return a pl_status and, when `err` is not NULL, fill it with a one-line
 * message. The library never prints and never exits. Objects are built once (a model, pl_system)
 * and used read-only by the solvers; everything that evolves lives in the caller's arrays.
 *
 * Ownership and lifetime. The caller owns what a pl_*_build / _parse / _open call returns and
 * gives it back with the matching _free / _commit / _abort (each accepts NULL, except commit).
 * Pointers the library returns into an object (names, units, parameters) live as long as that
 * object; static strings (pl_version, pl_status_name) live forever; arrays and strings passed to a
 * callback (sink, controller, progress) live until the callback returns. Pointers the caller
 * passes in (options, signals, initial states, labels) are only read during the call: nothing
 * keeps them afterwards. On failure an output pointer is NULL and there is nothing to free.
 *
 * Threads. A pl_system is immutable after pl_system_build (its damping is a build option), so a
 * `const pl_system *` may be shared by any number of threads: every function taking one is
 * reentrant and does not modify it (no caches, no hidden state; the work arrays of a call are its
 * own). The same holds for `const pl_signal *` and `const pl_params *`. Different threads may
 * build, simulate, export and plot at the same time; the one exception is pl_set_allocator, a
 * process-wide setting. BLAS/LAPACK must be a thread-safe build (Debian's OpenBLAS is).
 */
#ifndef PIEZOLINK_H
#define PIEZOLINK_H

#include <stddef.h>
#include <stdio.h>

#include "piezolink_version.h" /* PL_VERSION_MAJOR, PL_VERSION_MINOR, PL_VERSION_PATCH */

/* Marks the exported functions: the shared library is built with -fvisibility=hidden, so its
 * dynamic symbols are exactly the functions declared here. */
#if defined(__GNUC__) || defined(__clang__)
#define PL_API __attribute__((visibility("default")))
#else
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

/* "MAJOR.MINOR.PATCH" of the library actually loaded (compare with the PL_VERSION_* macros of
 * the header compiled against); a static string. */
PL_API const char *pl_version(void);
/* A short static name of a status ("ok", "invalid input", ...). */
PL_API const char *pl_status_name(pl_status s);

/* Allocator hook (the one process-wide setting, as in Box2D): every allocation piezolink itself
 * makes goes through it (systems, mode results, signals, work arrays). The libraries it calls
 * allocate on their own with malloc: SUNDIALS (integrator memory), LAPACK/OpenBLAS (workspace),
 * matio (MAT files), cJSON (JSON documents) and inih (the parameter file reader). Not thread-safe:
 * set it before any other call, and keep it while objects allocated under it are alive (they are
 * freed through it). NULL functions restore malloc/free. */
typedef void *(*pl_alloc_fn)(size_t size, void *user);
typedef void (*pl_free_fn)(void *ptr, void *user);
PL_API void pl_set_allocator(pl_alloc_fn alloc_fn, pl_free_fn free_fn, void *user);

/* ------------------------------------------------------------------------------------------ */
/* Parameters (params.c): the paper's Table 1 and what follows from it                        */
/* ------------------------------------------------------------------------------------------ */

#define PL_MAX_PATCHES 32

/* What a patch's electrodes are connected to (docs/models.md, "Sensors"). The electrodes of
 * a patch cover the outer surfaces of both piezo layers over [x_start, x_end], the layers in
 * series through the beam (one electrical displacement D through both, eq. 12). */
typedef enum pl_patch_role {
    PL_PATCH_ACTUATOR = 0, /* driven by a voltage source: input V_k (0 V: shorted) */
    PL_PATCH_SENSOR = 1,   /* open circuit: no input; its charge is zero, its voltage an output,
                              and it stiffens the beam */
    PL_PATCH_BOTH = 2      /* driven like an actuator; its charge and strain voltage are outputs */
} pl_patch_role;

/* A patch: a uniform voltage on the piezo layers over [x_start, x_end] (m). */
typedef struct pl_patch {
    double x_start, x_end; /* m, 0 <= x_start < x_end <= length */
    pl_patch_role role;    /* PL_PATCH_ACTUATOR (0) unless set */
} pl_patch;

typedef struct pl_params {
    double hub_inertia; /* I_h, kg m^2 */
    double hub_radius;  /* r, m: distance of the beam root from the hub axis (0 in the paper) */
    double a;           /* beam thickness, m */
    double c1;          /* upper piezo layer thickness, m (c1 = c2 = 0: a bare beam, no patches) */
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
    double beta_L;       /* m^3/F (b (c1 + c2) beta22; 0 for a bare beam) */
    double mu_L;         /* H m */
    double EI_eff;       /* c_L - h_L^2/beta_L, N m^2 (c_L for a bare beam) */
    double h12_critical; /* h12 at which c_L beta_L = h_L^2, V/m (inf when c1 == c2) */
    double J_total;      /* I_h + rho_L ((r + L)^3 - r^3)/3 + m3 (r + L)^2, kg m^2 (rigid-body
                            inertia; r = hub_radius) */
    int stability_case;  /* 1: c_L beta_L > h_L^2 (harmonic; a bare beam), 2: < (divergent),
                            3: = (trivial) */
} pl_derived;

/* Table 1 exactly, with the default actuator patches (4 equal patches from the root). */
PL_API void pl_params_default(pl_params *p);
/* Checks every field (finite, positive sizes, patches inside [0, L] and not overlapping, a
 * known role; piezo layers of zero total thickness only without patches: a bare beam, whose
 * electrical quantities h_L, beta_L, mu_L vanish). */
PL_API pl_status pl_params_validate(const pl_params *p, pl_error *err);
PL_API void pl_params_derive(const pl_params *p, pl_derived *d);
/* Capacitance of patch k (0-based) between its electrodes, F: the two layers in series,
 * C_p = b (x_end - x_start) / ((c1 + c2) beta22) = b^2 l / beta_L (docs/models.md); 0 when k is
 * not a patch. */
PL_API double pl_patch_capacitance(const pl_params *p, int k);
/* "actuator", "sensor", "both" ("" for an unknown value); a static string. */
PL_API const char *pl_patch_role_name(pl_patch_role r);

/* ------------------------------------------------------------------------------------------ */
/* Parameter files (config.c): INI sections [hub] [beam] [piezo] [payload] [patch.N] [model]  */
/* ------------------------------------------------------------------------------------------ */

/* Reads FILE (the sections above, each key as pl_config_write writes it) over the values already
 * in *p; keys not in the file keep their values. If the file has any [patch.N] (N = 1..32, gaps
 * allowed) or [patches] count, its patches, in increasing N, replace those in *p. Errors
 * (PL_E_INVALID) read "FILE:LINE: section.key = value: why (allowed: ...)"; an unreadable file
 * is PL_E_IO "FILE: cannot read: reason". *p is left unchanged on failure. */
PL_API pl_status pl_config_load(const char *path, pl_params *p, pl_error *err);
/* Applies one "section.key=value" override (as --set gives it): the keys of the file, with
 * patch.N.start/end/role/length for the existing patch N (1-based; role = actuator|sensor|both;
 * length = L moves the end to start + L, m) and
 * patches.count=K keeping the first K.
 * Errors read "--set ASSIGNMENT: why (allowed: ...)"; *p is left unchanged on failure. */
PL_API pl_status pl_config_set(pl_params *p, const char *assignment, pl_error *err);
/* Writes *p (validated first) as an INI file that pl_config_load reads back to the same values
 * (%.17g; a patch's role only when it is not actuator), atomically ("-" writes to standard
 * output). It has no [model] section. */
PL_API pl_status pl_config_write(const char *path, const pl_params *p, pl_error *err);
struct pl_model_options; /* defined with the models below */
/* The build options a parameter file sets in its [model] section, over *o: `stiffening = on|off`
 * (o->stiffening 1 or 0), and in its [damping] section: alpha (1/s), beta (s), zeta (a ratio or a
 * list of at most PL_DAMPING_MAX_LIST ratios), modes, loss_factor (o->damping; a zeta list replaces
 * a single zeta and the other way round); options the file does not give keep their values. The whole file is
 * read as pl_config_load reads it (the same one-line errors for a bad line, key or value) but
 * the parameters are not checked against each other: that is pl_config_load's job. In --set,
 * "model.KEY" and "damping.KEY" are refused: build options are the commands' options. *o is left
 * unchanged on failure. */
PL_API pl_status pl_config_load_model(const char *path, struct pl_model_options *o, pl_error *err);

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

/* Damping (none when zero, as in the paper), one meaning in every solver (docs/models.md,
 * "Damping"): D = alpha M0 + beta K (Rayleigh; K_red for the reduced FEM, M0 the linearized
 * mass) plus a modal term on the first n elastic modes of the undamped linearized model, each
 * mode i of them with the ratio zeta_i = zeta (or zeta_list[i]) + loss_factor/2 kappa_i, kappa_i
 * the fraction of the mode's strain energy stored in the piezo layers (their c11^S share).
 * n = n_modes, or n_zeta_list when a list is given. Only alpha M0 damps the rigid rotation (a
 * pole at -alpha: viscous drag proportional to the mass). */
#define PL_DAMPING_MAX_LIST 64
typedef struct pl_damping {
    double beta; /* s, D = beta K; >= 0 */
    double zeta; /* modal damping ratio, >= 0; > 0 needs n_modes >= 1 */
    int n_modes; /* 0 to ndof - 1 elastic modes (electrical modes of the full FEM skipped) */
    double alpha;       /* 1/s, D = alpha M0; >= 0 */
    double loss_factor; /* eta of the piezo layers, >= 0; > 0 needs modes (n_modes or a list) */
    int n_zeta_list;    /* 0 to PL_DAMPING_MAX_LIST: ratios of the first modes, one each (then
                         * zeta must be 0 and n_modes 0 or n_zeta_list) */
    double zeta_list[PL_DAMPING_MAX_LIST];
} pl_damping;

typedef struct pl_model_options {
    pl_model_kind kind;
    int size;                  /* modes (AMM) or elements (FEM) */
    pl_magnetic_field magnetic; /* FEM full only */
    pl_damping damping;        /* applied by the build; all zero: undamped */
    /* Geometric (centrifugal) stiffening, 0 off (the paper's model) or 1 on: the axial
     * foreshortening u(x) = -1/2 int_0^x w'^2 ds of the link is kept in the kinetic energy, so
     * that M(q) = M0 + e_theta e_theta^T (w^T (G_rho - G_N) w) with the geometric matrix
     * G_N = int N(x) psi' psi'^T dx, N(x) = rho_L [r (L - x) + (L^2 - x^2)/2] + m3 (r + L) the
     * axial force per unit hub rate squared (docs/models.md, "Fast rotation"). */
    int stiffening;
    /* rad/s; 0: the linearization at rest. Otherwise the system is the model linearized about
     * the steady spin theta' = spin_rate with the beam straight: K becomes K - spin_rate^2 G
     * (G = G_rho, or G_rho - G_N with stiffening) on the elastic coordinates, theta is the angle
     * relative to the spinning frame, and the system is linear (no hub term: pl_simulate
     * integrates the linearized model). Damping D = beta K uses this K. The linear tools below
     * (pl_system_dense, pl_system_state_space, pl_modes, pl_freqresp, pl_export) then work about
     * the spin where they say "at rest". */
    double spin_rate;
} pl_model_options;

/* kind PL_MODEL_FEM (the reduced FEM), size 16 elements, magnetic PL_MAGNETIC_ELEMENT, no
 * damping, no stiffening, at rest (spin_rate 0). For the AMM set kind PL_MODEL_AMM and size (10
 * modes is the CLI's default). */
PL_API void pl_model_options_default(pl_model_options *o);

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

/* Memory a build would take, bytes (for --dry-run and the refusal of absurd sizes), after the
 * same checks as pl_system_build (nothing is built). */
PL_API pl_status pl_system_estimate(const pl_params *p, const pl_model_options *o, double *bytes,
                                    pl_error *err);
/* Builds the model o->kind of o->size modes or elements for the parameters p, with the damping
 * o->damping. Everything is checked first: p (pl_params_validate), the size (PL_E_INVALID, or
 * PL_E_NOMEM naming the memory a too large model would need), the magnetic field, and the
 * damping ("damping beta = B: out of range (allowed: >= 0 s)", "damping zeta = Z: ...",
 * "damping modes = N: out of range (allowed: 0 to ndof - 1, the elastic modes)", a zeta > 0
 * without modes, alpha, loss_factor and the zeta list likewise). Modal damping computes the first modes of the undamped model (pl_modes); a
 * divergent one (stability case 2) is refused. *out is the new system, owned by the caller
 * (pl_system_free); NULL on failure. */
PL_API pl_status pl_system_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                                 pl_error *err);
PL_API void pl_system_free(pl_system *s); /* NULL is ignored */

PL_API pl_model_kind pl_system_kind(const pl_system *s);
PL_API int pl_system_size(const pl_system *s);     /* modes or elements */
PL_API int pl_system_ndof(const pl_system *s);     /* dynamic coordinates q */
PL_API int pl_system_ninputs(const pl_system *s);  /* 1 + patches + 1 */
PL_API int pl_system_noutputs(const pl_system *s);
PL_API int pl_system_input_tipforce(const pl_system *s); /* index of the tip force input */
/* Name of coordinate q_i ("theta", "v3", "phi3", "d3", "q2"; "" out of range), written to buf
 * (computed on demand, the system stores no names); returns buf. The units, input and output
 * names and units below are strings owned by the system ("" out of range), valid until
 * pl_system_free; pl_system_params points at the system's copy of the parameters. */
#define PL_NAME_LEN 16
PL_API const char *pl_system_dof_name(const pl_system *s, int i, char buf[PL_NAME_LEN]);
PL_API const char *pl_system_dof_unit(const pl_system *s, int i); /* "rad", "m", "C/m^2", "m^1.5" */
PL_API int pl_system_dof_is_electrical(const pl_system *s, int i);
PL_API const char *pl_system_input_name(const pl_system *s, int j);  /* "tau", "V1", ..., "F_tip" */
PL_API const char *pl_system_input_unit(const pl_system *s, int j);
/* "theta", "tip", "strain", "charge1" */
PL_API const char *pl_system_output_name(const pl_system *s, int k);
PL_API const char *pl_system_output_unit(const pl_system *s, int k);
PL_API const pl_params *pl_system_params(const pl_system *s);
/* The build options of s (its copy; kind, size, damping, stiffening, spin rate). */
PL_API const pl_model_options *pl_system_options(const pl_system *s);

/* Dense copies of the linearized matrices at rest, in the paper's coordinates q (n = ndof):
 * M, D, K are n x n (reduced FEM: K = K^M - K^CT K^E^-1 K^C), B is n x ninputs, C is
 * noutputs x n, all column-major. Any pointer may be NULL. Refused above max_n. */
PL_API pl_status pl_system_dense(const pl_system *s, int max_n, double *M, double *D, double *K,
                                 double *B, double *C, pl_error *err);
/* The first-order state space of the linearized model at rest, x = [q; q'] (2 ndof states):
 *     x' = A x + B u,  y = C x + D u,
 *     A = [0 I; -M^-1 K, -M^-1 D],  B = [0; M^-1 Bq],  C = [Cq 0],  D = 0,
 * with the linearized M, D, K, Bq, Cq of pl_system_dense (the rigid rotation's row and column of
 * K and D exactly zero); pl_export writes these. Column-major: A is 2n x 2n, B 2n x ninputs,
 * C noutputs x 2n, D noutputs x ninputs (n = ndof). Any pointer may be NULL. Refused
 * (PL_E_INVALID) above max_states states. */
PL_API pl_status pl_system_state_space(const pl_system *s, int max_states, double *A, double *B,
                                       double *C, double *D, pl_error *err);
/* Products in the paper's coordinates, O(n): out = M0 x, K x (condensed for the reduced FEM). */
PL_API pl_status pl_system_mass_apply(const pl_system *s, const double *x, double *out,
                                      pl_error *err);
PL_API pl_status pl_system_stiffness_apply(const pl_system *s, const double *x, double *out,
                                           pl_error *err);
/* Outputs y = C q (noutputs values). */
PL_API void pl_system_outputs(const pl_system *s, const double *q, double *y);
/* Deflection w(x) (m) and curvature w''(x) (1/m) of the configuration q at x in [0, L]. */
PL_API pl_status pl_system_deflection(const pl_system *s, const double *q, double x, double *w,
                                      double *curvature, pl_error *err);
/* Energies of a state (q, q'): kinetic (mechanical + magnetic) and potential, J. For the reduced
 * FEM the condensed electrical energy is included in the potential. */
PL_API pl_status pl_system_energy(const pl_system *s, const double *q, const double *qdot,
                                  const double *u, double *kinetic, double *potential,
                                  pl_error *err);


/* The acceleration q'' of the state (q, q') under the inputs u (ninputs values, NULL: 0; qdot
 * NULL: at rest), as the simulation integrates it: M(q) q'' = B u - K q - D q' - g(q, q'), with
 * linear = 1 the equations linearized at rest (M = M0, no g). O(ndof). */
PL_API pl_status pl_system_acceleration(const pl_system *s, const double *q, const double *qdot,
                                        const double *u, int linear, double *qddot, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Named outputs (named_output.c): what a control engineer measures                           */
/* ------------------------------------------------------------------------------------------ */

/* A named output of a system, a linear functional of the state, its derivatives and the inputs,
 *     y = c0 . q + c1 . q' + c2 . q'' + d . u,
 * by name (docs/models.md, "Named outputs"):
 *   theta       hub angle (rad)
 *   tip         tip deflection w(L) in the hub frame (m)
 *   strain      root strain -(a/2 + c1) w''(0) at the outer surface of the upper layer (1)
 *   strain@X    the same strain at x = X m, 0 <= X <= L (1)
 *   hub_rate    theta' (rad/s)
 *   tip_abs     L theta + w(L), the tip's transverse position, linearized (m)
 *   tip_acc     L theta'' + w''(L) at x = L, the tip's transverse acceleration in the fixed
 *               frame, linearized (the centripetal -theta'^2 w(L) is second order) (m/s^2)
 *   charge:K    charge of patch K, b int_patch D (C): the short-circuit charge of a shorted patch
 *               (V_K = 0); of an actuator or both patch, plus the charge C_K V_K of its voltage;
 *               of an open sensor patch, -C_K voltage:K, the charge a short would let flow
 *   voltage:K   voltage of patch K (V): of a sensor patch the open-circuit voltage; of a both
 *               patch the strain voltage V_K - charge:K / C_K (what a bridge against C_K reads);
 *               refused for an actuator patch
 * with C_K the model's capacitance of patch K. Built once for one system s (and usable with s
 * only, while it lives); read-only afterwards. Errors (PL_E_INVALID) read "output 'NAME': why
 * (allowed: ...)". *out is the caller's (pl_output_free); NULL on failure. */
typedef struct pl_output pl_output;
#define PL_OUTPUT_NAME_LEN 32 /* names are shorter */
PL_API pl_status pl_output_parse(const pl_system *s, const char *name, pl_output **out,
                                 pl_error *err);
PL_API void pl_output_free(pl_output *o); /* NULL is ignored */
PL_API const char *pl_output_name(const pl_output *o); /* as given: "strain@0.3", "charge:1" */
PL_API const char *pl_output_unit(const pl_output *o); /* "rad", "m", "1", "m/s^2", "C", "V" */
/* The rows: which = PL_OUTPUT_Q, _QDOT, _QDDOT (ndof values, in the order of the coordinates
 * q) or _U (ninputs values); NULL where the output does not depend on that part. Owned by o. */
enum { PL_OUTPUT_Q = 0, PL_OUTPUT_QDOT = 1, PL_OUTPUT_QDDOT = 2, PL_OUTPUT_U = 3 };
PL_API const double *pl_output_row(const pl_output *o, int which);
/* y of the state: qdot, qddot and u may be NULL (zero); pl_system_acceleration gives qddot. */
PL_API double pl_output_eval(const pl_output *o, const double *q, const double *qdot,
                             const double *qddot, const double *u);

/* FEM element matrices of the Appendix for element i (1-based) of length h (m), in the
 * element's coordinates [theta, v_a, phi_a, v_b, phi_b] and [d_a, d_b]; alpha = [v_a, phi_a,
 * v_b, phi_b] enters N_11 (eq. 82). Unscaled: K_i^M = c_L P^M, K_i^E = beta_L P^E,
 * K_i^C = h_L P^C, M_i^E = mu_L N^E, M_i^M = rho_L N^M. Row-major 5x5, 2x2, 2x5. */
PL_API void pl_fem_element(int i, double h, const double alpha[4], double NM[25], double NE[4],
                           double PM[25], double PE[4], double PC[10]);

/* AMM: the first n roots v_i of the frequency equation (46) for mass ratio
 * m3/(rho_L L) >= 0, by bracketing (none missed or repeated). */
PL_API pl_status pl_amm_roots(double mass_ratio, int n, double *v, pl_error *err);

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
 * iteration above 400 coordinates). The arrays of *out are allocated for the caller and live
 * until pl_mode_result_free; on failure *out holds no arrays. */
PL_API pl_status pl_modes(const pl_system *s, int count, int with_shapes, pl_mode_result *out,
                          pl_error *err);
/* Frees the arrays of r (owned by r from a successful pl_modes until this call) and clears it. */
PL_API void pl_mode_result_free(pl_mode_result *r);

/* All eigenvalues of the stiffness K (ascending, N/m or N m per coordinate, as in Tables 2-3),
 * dense (LAPACKE_dsyev), refused above 2000 coordinates. *n is set to the count; *values is
 * allocated for the caller, who frees it with pl_free (NULL on failure). */
PL_API pl_status pl_stiffness_eigenvalues(const pl_system *s, double **values, int *n,
                                          pl_error *err);
PL_API void pl_free(void *p); /* frees memory the library allocated for the caller; NULL ok */

/* ------------------------------------------------------------------------------------------ */
/* Exact linearized PDE (pde.c)                                                                 */
/* ------------------------------------------------------------------------------------------ */

/* The first `count` natural frequencies of the linearized PDE (rad/s), the rigid mode (0) first
 * (count >= 1). mu_L is neglected (the mechanical problem of eqs. 29-32 with the corrected tip
 * moment); they do not depend on the patches. In stability case 2 (EI* = c_L - h_L^2/beta_L < 0)
 * the elastic entries are negative: -sigma, the divergence rates (1/s), as in pl_modes.
 * PL_E_INVALID in case 3 (EI* = 0). */
PL_API pl_status pl_pde_frequencies(const pl_params *p, int count, double *omega_rad_s,
                                    pl_error *err);
/* The first `count` nonzero roots bL of the characteristic equation
 *   eta (bL)^3 [1 + cos bL cosh bL + m (cos bL sinh bL - sin bL cosh bL)]
 *     + sin bL cosh bL - cos bL sinh bL + 2 m bL sin bL sinh bL = 0
 * for the hub ratio eta = I_h/(rho_L L^3) and tip mass ratio m = m3/(rho_L L), ascending;
 * eta = INFINITY gives the clamped-free case. omega = (bL)^2 sqrt(EI* / rho_L) / L^2. */
PL_API pl_status pl_pde_roots(double eta, double mass_ratio, int count, double *bl, pl_error *err);

/* Exact transfer functions G(j omega) of the PDE linearized at rest, from input `input`
 * (0 = torque N m, 1..n_patches = patch voltage V, n_patches + 1 = transverse tip force N) to
 * output `output` (PL_OUT_THETA rad, PL_OUT_TIP w(L) m, PL_OUT_STRAIN -(a/2 + c1) w''(0), then
 * PL_OUT_STRAIN + k the charge of patch k, C: -(b h_L/beta_L)(w'(x_b) - w'(x_a)) + C_p V_k,
 * with_mu = 0 only) at n frequencies f_hz (> 0, Hz). A patch with role sensor is refused (the
 * exact PDE has no open-circuit patch). with_mu = 0: mu_L neglected (item 1, EI* model); with_mu = 1:
 * the electrical kinetic energy included (corrected eqs. 22/27 of docs/errata.md, 6-state model).
 * re, im: n values each. Near a resonance the value is large and finite; at an exact undamped
 * resonance (reciprocal condition below 64 eps) it is NaN and singular[i] is set to 1, as in
 * pl_freqresp; singular may be NULL: such a point then makes the call return PL_E_NUMERIC
 * naming the first one (every other frequency is still computed). */
PL_API pl_status pl_pde_freqresp(const pl_params *p, int input, int output, int with_mu,
                                 const double *f_hz, int n, double *re, double *im, int *singular,
                                 pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Time simulation (sim.c, signal.c)                                                           */
/* ------------------------------------------------------------------------------------------ */

/* An input signal u(t), in the unit of its input (N m, V, N): parsed from "pulse:AMP,DURATION"
 * (AMP for 0 <= t < DURATION), "step:AMP[,T0]" (AMP from T0, default 0), "sine:AMP,FREQ_HZ[,PHASE]"
 * (AMP sin(2 pi f t + PHASE), PHASE in rad), "chirp:AMP,F0,F1,DURATION" (linear chirp from F0 to
 * F1 Hz over DURATION, 0 after), "table:FILE.csv" (rows t_s,value, an optional header line;
 * strictly increasing times; piecewise linear, the first value before the first row and the last
 * after the last), or "0". Errors read "SPEC: why (allowed: ...)", for tables "FILE:LINE: why".
 * *out is owned by the caller (pl_signal_free; a table's rows are copied in, the file is not
 * kept) and immutable: it may be shared by threads and simulations. */
typedef struct pl_signal pl_signal;
PL_API pl_status pl_signal_parse(const char *spec, pl_signal **out, pl_error *err);
PL_API void pl_signal_free(pl_signal *sig); /* NULL is ignored */
PL_API double pl_signal_eval(const pl_signal *sig, double t); /* NULL means 0 */
/* Times in (t0, t1) where the signal or its slope jumps (pulse end, step time, chirp end, table
 * knots): the integrator stops and restarts there. Stores at most max (times may be NULL) and
 * returns the number of such times. */
PL_API int pl_signal_breaks(const pl_signal *sig, double t0, double t1, double *times, int max);

/* Closed loop by a callback (any law, nonlinear included): u (ninputs values, zeroed before the
 * call) from time, state (q, q') in the paper's coordinates and outputs y; it is added to the
 * signal inputs. Continuous (sample_time == 0): evaluated inside the right-hand side and at the
 * output rows; the Newton matrix cannot know its Jacobian, so the integrator then iterates every
 * implicit stage to its convergence test (no one-iteration or deduced-derivative shortcut).
 * Sampled (sample_time > 0): called once per sample. It runs on the thread that called
 * pl_simulate or pl_sim_advance; q, qdot, y and u are the library's arrays, valid until the
 * callback returns. Return nonzero to stop the run (PL_E_INTERRUPTED). */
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
    PL_SIM_ESDIRK = 2, /* ARKODE's ESDIRK436L2SA: L-stable, stiffly accurate, 4th order, 6 stages;
                         same Newton matrix */
    PL_SIM_EXACT = 3, /* the linearized model integrated exactly between input breaks (modal
                         superposition or the matrix exponential; docs/simulation.md): needs
                         linear = 1 or a model linearized about a spin; pl_simulate only */
    PL_SIM_GENALPHA = 4 /* generalized-alpha (Chung and Hulbert 1993) on the second-order system:
                           2nd order, high-frequency spectral radius rho_inf, same Newton matrix */
} pl_sim_method;

/* The automatic absolute tolerance (atol = 0): rtol * s * L (L the beam length, m; the same
 * number in rad for the angles) with s = PL_SIM_ATOL_SIZE for rtol >= 1e-8 (1e-10 at the default
 * rtol and L = 1 m), s = 1e-5 for rtol <= 1e-10, geometric in between. */
#define PL_SIM_ATOL_SIZE 1e-2

/* A prescribed hub motion theta(t) (rad) for pl_sim_options.hub_motion: "spinup:OMEGA,T" (Kane's
 * spin-up, theta' = (OMEGA/T) (t - (T/(2 pi)) sin(2 pi t/T)) for t < T, then OMEGA; rad/s, s),
 * "cycloid:ANGLE,T" (rest to rest, theta = ANGLE (t/T - sin(2 pi t/T)/(2 pi)); rad, s) or
 * "table:FILE.csv" (rows t_s,theta_rad from t = 0, strictly increasing, at least 2: the natural
 * cubic spline through them, continuous in theta''; straight on at the end rates outside). */
typedef struct pl_hub_motion pl_hub_motion;
PL_API pl_status pl_hub_motion_parse(const char *spec, pl_hub_motion **out, pl_error *err);
/* theta, theta' and theta'' at t (s): th[0] rad, th[1] rad/s, th[2] rad/s^2. */
PL_API void pl_hub_motion_eval(const pl_hub_motion *m, double t, double th[3]);
PL_API void pl_hub_motion_free(pl_hub_motion *m);

typedef struct pl_sim_options {
    double t_end;        /* s */
    double dt_out;       /* output interval, s */
    /* Integrator tolerances. The local error of every state component x_i per step is held to
     * rtol |x_i| + atol_i (rates: atol_i = atol * rate_scale); the global error grows from it
     * with the time span and the conditioning of the motion (measured on closed loops: up to 20
     * times for ESDIRK, 100 for BDF). atol is in m and rad (scaled by h_L/beta_L for the electrical coordinates
     * of the full FEM; controller states use atol as it is); 0 (the default) is automatic (see
     * PL_SIM_ATOL_SIZE): at rtol <= 1e-10 the error follows rtol for motions above 10 um; at
     * the default rtol 1e-8 the rates' absolute part (atol rate_scale) bounds it. */
    double rtol, atol;
    double rate_scale;   /* 1/s: the rates' absolute tolerance is atol * rate_scale; 0 (the
                            default) is automatic: the AMM's first elastic frequency omega_1
                            (rad/s), 1e3 on the FEM */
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
    /* Prescribed hub motion (NULL: none, the torque drives the hub): theta(t) replaces the
     * torque input, the elastic equations take its acceleration as a load, and the inputs'
     * torque entry of every row (pl_sim_row.u, pl_sim_inputs) is the torque that realizes the
     * motion (a torque a callback or a held input adds is part of it, the motion unchanged). Refused with a torque signal, a controller on the torque or with a reference, and
     * on a system linearized about a spin. The hub state follows theta(t) from the start (the
     * theta entries of q0, qdot0 are replaced). Without the stiffening a tip deflection beyond
     * L/2 stops the run as diverged (the conventional model's spurious loss of stiffness). */
    const pl_hub_motion *hub_motion;
    /* PL_SIM_GENALPHA: the spectral radius of the step at infinite frequency, 0 (the strongest
     * damping of unresolved modes) to 1 (none: the trapezoidal rule); 0.9 in
     * pl_sim_options_default (0 is a valid value, so set the options with it). */
    double rho_inf;
} pl_sim_options;

/* 2 s, 1 ms rows, rtol 1e-8, atol 0 (automatic: 1e-10 m and rad at L = 1 m), ESDIRK,
 * continuous, no controller, rho_inf 0.9 */
PL_API void pl_sim_options_default(pl_sim_options *o);

/* One output row, handed to the sink as soon as it is computed. The row and every array it
 * points to belong to the library and live until the sink returns: copy what you keep. */
typedef struct pl_sim_row {
    double t;
    const double *q, *qdot; /* ndof each */
    const double *y;        /* noutputs */
    const double *u;        /* ninputs (signals plus held inputs plus controllers) */
    double energy;          /* kinetic (mechanical + magnetic) + potential, J */
    double tip_rate;        /* m/s */
    const double *field;    /* field_points values of w(x), m, or NULL */
    const double *xc;       /* n_xc controller states (as pl_sim_controller_states), or NULL */
    int n_xc;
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

/* Integrates from t = 0 to o->t_end. The options and everything they point to (signals, initial
 * state, controller data) are read during the call only. Rows go to sink (may be NULL) at 0,
 * dt_out, 2 dt_out, ... and t_end. Extrema of w(L) are located by root finding on the tip rate,
 * not on the output grid. On failure (PL_E_SOLVER, PL_E_NUMERIC with the time reached,
 * PL_E_INTERRUPTED) the rows already delivered stay valid and stats holds the run so far. It is
 * the loop of the stepping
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
PL_API pl_status pl_sim_static_deflection(const pl_system *s, const double *u, double *q,
                                          pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Frequency responses (freq.c)                                                                */
/* ------------------------------------------------------------------------------------------ */

/* G(j 2 pi f) from input j to output k of the linearized system at rest, at n frequencies (Hz),
 * by a structured O(n) solve per frequency. singular[i] is set to 1 where the point is an
 * undamped resonance (the value is then NaN). singular may be NULL: a singular point then
 * makes the call return PL_E_NUMERIC naming its frequency (every point is still computed). */
PL_API pl_status pl_freqresp(const pl_system *s, int input, int output, const double *f_hz, int n,
                             double *re, double *im, int *singular, pl_error *err);

/* The frequency response of a named output o of s from input j, as pl_freqresp: the responses
 * of its rows on q, q' and q'' times 1, j omega and -omega^2, plus its feedthrough d_j. */
PL_API pl_status pl_freqresp_output(const pl_system *s, int input, const pl_output *o,
                                    const double *f_hz, int n, double *re, double *im,
                                    int *singular, pl_error *err);

/* pl_freqresp and pl_freqresp_output with the frequencies spread over `threads` POSIX threads
 * (contiguous blocks; threads <= 1: the calling thread only). Every frequency is solved on its
 * own, so the values are the same, bit for bit, for any thread count, and so is the error: that
 * of the first failing frequency. */
PL_API pl_status pl_freqresp_threads(const pl_system *s, int input, int output, const double *f_hz,
                                     int n, int threads, double *re, double *im, int *singular,
                                     pl_error *err);
PL_API pl_status pl_freqresp_output_threads(const pl_system *s, int input, const pl_output *o,
                                            const double *f_hz, int n, int threads, double *re,
                                            double *im, int *singular, pl_error *err);
/* pl_freqresp_mimo and pl_freqresp_mimo_output with the frequencies spread over `threads` POSIX
 * threads in the same way: the same values bit for bit, and the same error, for any count. */
PL_API pl_status pl_freqresp_mimo_threads(const pl_system *s, const int *inputs, int ni,
                                          const int *outputs, int no, const double *f_hz, int n,
                                          int threads, double *re, double *im, int *singular,
                                          pl_error *err);
PL_API pl_status pl_freqresp_mimo_output_threads(const pl_system *s, const int *inputs, int ni,
                                                 const pl_output *const *outputs, int no,
                                                 const double *f_hz, int n, int threads,
                                                 double *re, double *im, int *singular,
                                                 pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Poles, zeros and grids (freq.c, poles.c, zeros.c, grid.c)                                   */
/* ------------------------------------------------------------------------------------------ */

/* The ni x no matrix of responses G(j 2 pi f) from inputs[j] to outputs[k] at n frequencies
 * (Hz, finite, >= 0), one factorization per frequency and ni solves: each value equals
 * pl_freqresp of its pair bit for bit. re, im: n * no * ni values, [point][output][input]:
 * re[(p * no + k) * ni + j]. singular (n values, may be NULL) as in pl_freqresp: 1 where any pair
 * is singular (those pairs are NaN). Inputs or outputs may repeat. */
PL_API pl_status pl_freqresp_mimo(const pl_system *s, const int *inputs, int ni, const int *outputs,
                                  int no, const double *f_hz, int n, double *re, double *im,
                                  int *singular, pl_error *err);
/* The same for named outputs (pl_output_parse): one factorization per frequency for every row of
 * every output; each value equals pl_freqresp_output of its pair bit for bit. Same layout;
 * singular[p] = 1 where any pair is NaN (an undamped resonance). */
PL_API pl_status pl_freqresp_mimo_output(const pl_system *s, const int *inputs, int ni,
                                         const pl_output *const *outputs, int no,
                                         const double *f_hz, int n, double *re, double *im,
                                         int *singular, pl_error *err);

/* Poles of the linearized system at rest, det(s^2 M + s D + K) = 0 (s in rad/s), mode by mode:
 * each pole belongs to a mode of pl_modes (its index `mode`, 0-based in pl_modes' order); a
 * mode gives a conjugate pair re +- j im (listed im > 0 first) or, overdamped or divergent, two
 * real poles (larger re first). The free hub's rigid rotation is a double pole at 0 (mode 0;
 * with Rayleigh alpha the poles 0 and -alpha). Undamped: re = 0, im = pl_modes' omega_rad_s
 * (bit for bit; a divergent mode of stability case 2 gives +-sigma). Listed by mode, which for damping ratios below 1/sqrt(2) is
 * also the order of |im|.
 *  - PL_POLES_AUTO: when the damping is classical (D phi = d M phi for each mode phi, to 1e-6
 *    relative: Rayleigh, modal and loss-factor damping are), the pair of each mode is the root
 *    pair of s^2 + d s + omega^2 with d = phi^T D phi (phi M-normalized): exact to the modes'
 *    accuracy, any size. Otherwise as PL_POLES_DENSE.
 *  - PL_POLES_DENSE: the first-order pencil of the quadratic problem with the rigid mode deflated
 *    exactly, by LAPACKE_dggev, every pole assigned to the undamped mode that carries most of
 *    its eigenvector; ndof <= PL_EXPORT_MAX_DENSE / 2 (refused above). Its accuracy is that of a
 *    dense QZ: eps times the spread of the spectrum (the poles of low modes of fine meshes lose
 *    digits).
 * `count` modes (1 to ndof) are wanted; the result holds their poles (2 count when each mode
 * has two). */
typedef enum pl_pole_method { PL_POLES_AUTO = 0, PL_POLES_DENSE = 1 } pl_pole_method;
typedef enum pl_pole_kind {
    PL_POLE_RIGID = 0,
    PL_POLE_ELASTIC = 1,
    PL_POLE_ELECTRICAL = 2
} pl_pole_kind;
typedef struct pl_pole_result {
    int count;
    double *re, *im;       /* rad/s */
    int *mode;             /* the undamped mode (0: rigid, when the hub is free) */
    int *kind;             /* pl_pole_kind of that mode (electrical: the full FEM's) */
    pl_pole_method method; /* the method used (AUTO: the modal formula) */
} pl_pole_result;
PL_API pl_status pl_poles(const pl_system *s, int count, pl_pole_method method, pl_pole_result *out,
                          pl_error *err);
PL_API void pl_pole_result_free(pl_pole_result *r);

/* Transmission (invariant) zeros of the channel from input `input` to output `output` (indices
 * as in pl_freqresp): the finite generalized eigenvalues s (rad/s) of the Rosenbrock pencil
 * [[s^2 M + s D + K, -b], [c, 0]] [q; u] = 0, in first-order form (x = [q; q'], order
 * 2 ndof + 1, E = blockdiag(I, M, 0)) by LAPACKE_dggev. Exactly 2 ndof - r are finite, r the
 * relative degree (the first k with C A^(k-1) B above 1e-8 of the size of its terms; 2 when
 * c M^-1 b != 0): the 2 ndof - r eigenvalues of smallest |s| are kept, the r + 1 infinite ones
 * discarded. Undamped, each zero within 1e-3 of the imaginary axis is refined on it as a sign
 * change of the real G(j omega) of pl_freqresp, and each real pair +-sigma as a sign change of
 * G(sigma) (the same solver at s^2 = +sigma^2): exact to the model; the QZ value is kept where no
 * sign change is found (within 1e-4, 1e-2 on the real axis), as for a zero off the axes or one
 * that a pole nearly cancels. Decoupling zeros are included: when the input does not turn the
 * hub (a patch) or the output does not see the rigid rotation (tip, strain, charge), the rigid
 * double pole is matched by an exact double zero at 0 and the others are those of the elastic
 * part (r is then its relative degree). Cases: theta/torque (collocated): +-j times the natural
 * frequencies of the beam clamped at the hub, interlacing the poles; collocated pairs
 * interlace in general; the absolute tip position L theta + w(L) from the torque has real
 * pairs +-sigma (non-minimum phase). Sorted by |im|, then re descending (im > 0 first).
 * ndof <= PL_EXPORT_MAX_DENSE / 2; PL_E_INVALID for a channel that is identically zero. */
typedef struct pl_zero_result {
    int count;           /* finite zeros */
    double *re, *im;     /* rad/s */
    int relative_degree; /* r */
    int refined;         /* zeros refined on an axis */
} pl_zero_result;
PL_API pl_status pl_zeros(const pl_system *s, int input, int output, pl_zero_result *out,
                          pl_error *err);
PL_API void pl_zero_result_free(pl_zero_result *r);
/* The transmission zeros of input `input` to a named output o (pl_output_parse) of s: pl_zeros
 * of the output's row on q; for an output on q' or q'' (hub_rate, tip_acc) those of the matching
 * position output and one or two more at 0 (y = s^k c q; relative_degree is then r - k). A
 * feedthrough d from that input (charge:K or voltage:K of the driven patch K: y = c q + d u)
 * gives the 2 ndof zeros of c G + d (relative degree 0). PL_E_INVALID for an output that mixes
 * rows (or has a rate row and a feedthrough). */
PL_API pl_status pl_zeros_output(const pl_system *s, int input, const pl_output *o,
                                 pl_zero_result *out, pl_error *err);

/* Frequency grids (Hz) of n points with both ends exact and strictly increasing: linear from
 * f_min >= 0, or logarithmic from f_min > 0 (interior points 10^(log10 f_min + (log10 f_max -
 * log10 f_min) i / (n - 1))). n = 1 needs f_min = f_max, n >= 2 needs f_min < f_max. f_hz: n
 * values (caller's). PL_E_INVALID names the bad value. */
PL_API pl_status pl_grid_linear(double f_min_hz, double f_max_hz, int n, double *f_hz,
                                pl_error *err);
PL_API pl_status pl_grid_log(double f_min_hz, double f_max_hz, int n, double *f_hz,
                             pl_error *err);
/* A log grid of n_base points (>= 2) on [f_min, f_max] (f_min > 0) plus, around every pole of
 * pl_poles with im > 0 (and, when input and output are >= 0, every zero of that channel
 * (pl_zeros) nearer the imaginary axis than 45 degrees) whose f_c = im / (2 pi) is in the
 * range, the points f_c (1 +- 10^-k), k = 2..6, inside the range: a peak is drawn within 1e-6
 * of where it is. An exact undamped pole is never one of its own points (a base point that falls
 * on it stays, and pl_freqresp flags it). Sorted, no duplicates. *f_hz is allocated by the
 * library (free it with pl_free), *n its length. input = output = -1: poles only. The poles of
 * every mode up to f_max are used (for a full FEM above the size at which pl_modes gives its
 * electrical modes, the mechanical ones). */
PL_API pl_status pl_grid_refined(const pl_system *s, double f_min_hz, double f_max_hz, int n_base,
                                 int input, int output, double **f_hz, int *n, pl_error *err);
/* The same grid refined around given centre frequencies f_c (Hz, nc values; those outside
 * [f_min, f_max] or not finite are ignored): for the poles and zeros of several channels or of
 * named outputs (pl_zeros_output). *f_hz allocated by the library (pl_free). */
PL_API pl_status pl_grid_refined_at(double f_min_hz, double f_max_hz, int n_base, const double *f_c_hz,
                                    int nc, double **f_hz, int *n, pl_error *err);
/* pl_poles (PL_POLES_AUTO) for as many modes as reach past f_max (Hz): every mode whose
 * natural frequency is at most f_max_hz and at least one above it (all modes when fewer; the
 * full FEM above the size at which pl_modes gives its electrical modes: the mechanical ones). */
PL_API pl_status pl_poles_upto(const pl_system *s, double f_max_hz, pl_pole_result *out,
                               pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Export (export.c)                                                                           */
/* ------------------------------------------------------------------------------------------ */

typedef enum pl_export_format { PL_EXPORT_MAT = 0, PL_EXPORT_JSON = 1, PL_EXPORT_CSV = 2 } pl_export_format;
#define PL_EXPORT_MAX_DENSE 2000 /* default limit on the states of a dense first-order A */
typedef struct pl_export_options {
    pl_export_format format;
    int max_dense_states;  /* dense A (2 ndof states) refused above this; <= 0: the default */
    int second_order_only; /* 1: only Mq, Dq, Kq, Bq, Cq (sparse where large), any size */
    const pl_output *const *outputs; /* n_outputs named outputs of the system appended to the */
    int n_outputs;                   /* system's outputs (rows of Cq, C, D, names); NULL, 0: none */
    /* Reduced state spaces (docs/frequency.md, "Reduced exports"); 0: the full continuous one.
     * modal_order N >= 1: A, B, C, D of the first N elastic modes and the rigid one, x =
     * [eta; eta'] (q ~ modal_shapes eta, M-normalized), the modes left out kept as their
     * residual static flexibility in D (the static gain of every finite channel exact).
     * sample_time T > 0 (s): A, B discretized by zero-order hold (pl_c2d). The file records
     * "kind" (continuous, discrete), "sample_time" (0 continuous) and "modal_order" (0 full). */
    int modal_order;
    double sample_time;
} pl_export_options;
/* Writes the linearized model at rest: the second-order matrices Mq, Dq, Kq, Bq, Cq in the
 * paper's coordinates q (FEM: Mq, Kq, Dq sparse; reduced FEM: also the augmented KM, KC, KE,
 * sparse) and the first-order state space of pl_system_state_space, with the names and units
 * of states, inputs and outputs. Named outputs (o->outputs) add rows after the system's: their
 * rows on q to Cq, on q' to Cv, on q'' to Ca and on u to Du (y = Cq q + Cv q' + Ca q'' + Du u;
 * Cv, Ca, Du written when some output has them), and to C = [Cq + Ca A21, Cv + Ca A22] and
 * D = Du + Ca B2 of the state space (A21, A22, B2 the rows of q'' in A and B). MAT5 (matio), JSON (one file; "-" is standard output) or CSV (a
 * folder of files, one per matrix). The file appears atomically (nothing is left behind on
 * failure; a device or a pipe, such as /dev/stdout, is written directly). A dense A larger than
 * max_dense_states is refused with PL_E_INVALID (use second_order_only). */
PL_API pl_status pl_export(const pl_system *s, const pl_export_options *o, const char *path,
                           pl_error *err);
/* format PL_EXPORT_MAT, max_dense_states PL_EXPORT_MAX_DENSE, second_order_only 0 (the
 * limit the CLI uses too), no named outputs, the full continuous state space. */
PL_API void pl_export_options_default(pl_export_options *o);

/* ------------------------------------------------------------------------------------------ */
/* Atomic output files (outfile.c)                                                             */
/* ------------------------------------------------------------------------------------------ */

/* A file written through a temporary in the same folder and renamed into place by
 * pl_outfile_commit, so readers never see a partial file and a failed write leaves the old one.
 * "-" is standard output; an existing path that is not a regular file (/dev/null, a pipe) is
 * written directly. The handle is the caller's from a successful open until exactly one commit
 * or abort, which frees it; *out is NULL when the open fails ("PATH: cannot write: REASON"). */
typedef struct pl_outfile pl_outfile;
PL_API pl_status pl_outfile_open(const char *path, pl_outfile **out, pl_error *err);
/* The stream to write to (fprintf, fwrite), owned by f: never fclose it; valid until commit or
 * abort. */
PL_API FILE *pl_outfile_stream(pl_outfile *f);
/* Flushes, closes and renames into place; frees f. PL_E_IO "PATH: write failed: REASON" if any
 * write, the flush (a full disk, /dev/full), the close or the rename failed. */
PL_API pl_status pl_outfile_commit(pl_outfile *f, pl_error *err);
/* Closes and removes the temporary, frees f; NULL is ignored. */
PL_API void pl_outfile_abort(pl_outfile *f);

/* ------------------------------------------------------------------------------------------ */
/* Plots and report (plot.c, report.c)                                                         */
/* ------------------------------------------------------------------------------------------ */

/* Figures are drawn by gnuplot run as a child process. For an output FILE.png|.svg|.pdf the data
 * go to FILE.csv and a readable script to FILE.gp beside it; `gnuplot FILE.gp` in that folder
 * redraws the figure after the script is edited. If gnuplot is not on PATH the call returns
 * PL_E_EXTERNAL and keeps the CSV and the script. */

/* One curve: n points (x[i], y[i]); a NaN leaves a gap (a singular frequency, say). For Bode
 * plots x is the frequency (Hz), y the magnitude (dB) and y2 the phase (deg); y2 is NULL in
 * other plots. The arrays and strings of series and options are read during the call only. */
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

/* 1000 x 700, linear axes, automatic ranges */
PL_API void pl_plot_options_default(pl_plot_options *o);
/* Curves against x in one panel. */
PL_API pl_status pl_plot_xy(const pl_plot_series *series, int n_series, const pl_plot_options *o,
                            const char *path, pl_error *err);
/* Bode diagram: two aligned panels, magnitude (o->ylabel, dB) over phase (deg), log frequency. */
PL_API pl_status pl_plot_bode(const pl_plot_series *series, int n_series, const pl_plot_options *o,
                              const char *path, pl_error *err);
/* Heat map: cell (i, j) coloured by z[j * nx + i] over the points x[i] (nx) and y[j] (ny), both
 * strictly increasing, 2 to 100000 of each; a NaN z leaves its cell blank and hatched (a value
 * that is missing). Cell edges lie halfway between the points (geometric means on a log axis:
 * o->logx, o->logy); zlabel names the colour scale. FILE.csv holds a row per cell, x,y,z and
 * the cell's edges (z empty when NaN, %.17g otherwise). */
PL_API pl_status pl_plot_heatmap(const double *x, int nx, const double *y, int ny, const double *z,
                                 const char *zlabel, const pl_plot_options *o, const char *path,
                                 pl_error *err);
/* Magnitude (dB) and unwrapped phase (deg) of n complex values; NaN where re or im is NaN. */
PL_API void pl_bode_mag_phase(const double *re, const double *im, int n, double *mag_db,
                              double *phase_deg);
/* The first `count` elastic mode shapes w(x) of s (each scaled to max |w| = 1) on `points`
 * positions along the beam, plotted against x (m). */
PL_API pl_status pl_plot_mode_shapes(const pl_system *s, int count, int points,
                                     const pl_plot_options *o, const char *path, pl_error *err);
/* Stability map: the lowest nonzero eigenvalue of K (full FEM) and of K_red (reduced FEM) with
 * `elements` elements against h12 on [h12_min, h12_max] (V/m, log spaced, `points` values),
 * with the zero line and the critical h12 of pl_params_derive marked. */
PL_API pl_status pl_plot_stability_map(const pl_params *p, int elements, double h12_min,
                                       double h12_max, int points, const pl_plot_options *o,
                                       const char *path, pl_error *err);

/* `piezolink reproduce`: every table and figure of the paper, regenerated, into one folder. The
 * progress callback's artefact name lives until it returns. */
typedef void (*pl_progress_fn)(const char *artefact, double seconds, void *user);
typedef struct pl_report_options {
    const char *out_dir;       /* created if missing (its parent must exist); NULL: "report" */
    int quick;                 /* coarser grids and looser tolerances: a few seconds */
    const char *config_label;  /* where the parameters came from, shown in the report */
    const char *gnuplot;       /* NULL: "gnuplot" on PATH */
    pl_progress_fn progress;   /* called once per artefact written, with its wall time (s) */
    void *progress_user;
    pl_damping damping;        /* of the finite models in the control-range views of Figs. 6-9
                                * (the paper's figures stay undamped); all zero: undamped */
} pl_report_options;

PL_API void pl_report_options_default(pl_report_options *o);
/* Writes index.html, summary.json, the tables and every figure (PNG + CSV + gnuplot script)
 * into o->out_dir. An unwritable folder fails before anything is written. Without gnuplot the
 * data, scripts and the page are still written and PL_E_EXTERNAL is returned. */
PL_API pl_status pl_reproduce(const pl_params *p, const pl_report_options *o, pl_error *err);

/* ------------------------------------------------------------------------------------------ */
/* Controllers (src/control/): linear feedback blocks for the closed-loop simulation            */
/* ------------------------------------------------------------------------------------------ */

/* A linear controller built for one system (and usable with that system only): measurements
 * m = Sx x - R rho(t) of the state x = [q; q'] (rho = [theta_ref, theta_ref'] the hub
 * reference maneuver), its own states xc' = Ac xc + Bc m (continuous) or xc[k+1] = Ac xc[k] +
 * Bc m[k] (discrete, sample time Ts), and the output Cc xc + Dc m added to the plant inputs it
 * drives (on top of their signals). The reference is subtracted from every measurement of theta
 * and of theta' (and from nothing else). Opaque; constant once built and handed to a simulation. */
typedef struct pl_controller pl_controller;

/* The hub reference maneuver: none (rho = 0), a step of `angle` (rad) at t0 (s; theta_ref =
 * angle for t >= t0), or the rest-to-rest cycloid theta_ref = angle (tau - sin(2 pi tau)/(2 pi)),
 * tau = (t - t0)/duration, from 0 at t0 to `angle` at t0 + duration (s), then held. */
typedef enum pl_reference_kind { PL_REF_NONE = 0, PL_REF_STEP = 1, PL_REF_CYCLOID = 2 } pl_reference_kind;
typedef struct pl_reference {
    pl_reference_kind kind;
    double angle, t0, duration; /* rad, s, s */
} pl_reference;

/* "none", "step:ANGLE[,T0]" (T0 >= 0, default 0) or "cycloid:ANGLE,DURATION[,T0]" (DURATION > 0,
 * T0 >= 0, default 0); rad and s. Errors read "SPEC: why (allowed: ...)"; *out is unchanged. */
PL_API pl_status pl_reference_parse(const char *spec, pl_reference *out, pl_error *err);

/* A controller for s from a spec (a file is read once; its type from the extension):
 *   pd:KP,KD,THETA_REF[,KSTRAIN]   tau = -KP (theta - theta_ref) - KD (theta' - theta_ref')
 *                                  - KSTRAIN root_strain (N m/rad, N m s/rad, N m); without a
 *                                  maneuver theta_ref = THETA_REF (rad) at all times
 *   pd-strain-rate:KP,KD,THETA_REF,G  or  ...,THETA_REF,G1,...,Gp   the same PD on tau (no
 *                                  KSTRAIN) plus V_k = -G_k ds_k/dt on every patch with
 *                                  G_k != 0 (G in V s): s_k, the patch's strain sensor, is the
 *                                  slope difference across it signed like its short-circuit
 *                                  charge, s_k = -sgn(h_L) (w'(x_end) - w'(x_start)) (rad;
 *                                  sgn(0) = 1), so that G_k > 0 takes energy out
 *   state-feedback:FILE            u = -K (x - x_ref), x_ref = [theta_ref, 0.., theta_ref', 0..];
 *                                  K is ninputs x (2 ndof), rows in the order of the inputs
 *                                  (pl_system_input_name, export's input_names), columns in the
 *                                  order of x (export's state_names: theta, .., theta_dot, ..).
 *                                  FILE.mat: variable K (real double), optional state_names and
 *                                  input_names (cell arrays of strings, or char matrices);
 *                                  FILE.json: {"K": [[row of input 1], ...], "state_names":
 *                                  [...], "input_names": [...]} (names optional);
 *                                  FILE.csv: the header "input,<state names>" then one row
 *                                  "<input name>,<gains>" per input, or ninputs rows of numbers.
 *                                  Names, when given, must equal the model's, in order. Inputs
 *                                  whose row is zero are not driven.
 *   lti:FILE                       FILE.mat or FILE.json with Ac, Bc, Cc, Dc (matrices; Ac, Bc,
 *                                  Cc may be left out for nc = 0), Ts (optional: 0 continuous,
 *                                  > 0 discrete, s), inputs and outputs (names, as for
 *                                  pl_controller_lti), state_names (optional).
 * Errors (PL_E_INVALID; PL_E_IO when a file cannot be read) name the spec or file and what does
 * not fit, in one line; *out is NULL on failure. */
PL_API pl_status pl_controller_parse(const pl_system *s, const char *spec, pl_controller **out,
                                     pl_error *err);
/* u = -K (x - x_ref) with K ninputs x (2 ndof), column-major (K[i + ninputs j]), rows in the
 * order of pl_system_input_name and columns of x = [q; q'] (pl_system_dof_name, then the
 * rates). Inputs whose row is zero are not driven. */
PL_API pl_status pl_controller_state_feedback(const pl_system *s, const double *K,
                                              pl_controller **out, pl_error *err);
/* A linear controller of nc states, nm measurements and nd outputs: Ac nc x nc, Bc nc x nm,
 * Cc nd x nc, Dc nd x nm, column-major (Ac, Bc, Cc may be NULL when nc == 0); Ts = 0:
 * continuous, Ts > 0: discrete with sample time Ts (s). inputs[nm]: what it measures, each an
 * output name (pl_system_output_name), an output name + "_dot" (its rate) or a state name
 * (pl_system_dof_name, or that + "_dot"); outputs[nd]: the plant inputs it drives
 * (pl_system_input_name, each at most once); state_names[nc] (NULL: xc1, xc2, ...): letters,
 * digits, '_' and '.', at most 15 characters, distinct. */
PL_API pl_status pl_controller_lti(const pl_system *s, int nc, int nm, int nd, const double *Ac,
                                   const double *Bc, const double *Cc, const double *Dc, double Ts,
                                   const char *const *inputs, const char *const *outputs,
                                   const char *const *state_names, pl_controller **out,
                                   pl_error *err);
/* Sets the hub reference maneuver (r NULL or PL_REF_NONE: back to the controller's own, i.e. the
 * constant THETA_REF of pd specs, none otherwise). Refused when the controller measures neither
 * theta nor theta', and for pd specs when the maneuver does not end at THETA_REF. Call it
 * before the controller is handed to a simulation. */
PL_API pl_status pl_controller_set_reference(pl_controller *c, const pl_reference *r,
                                             pl_error *err);
PL_API int pl_controller_nstates(const pl_controller *c);
/* Name of controller state i (the CSV column); "" out of range. */
PL_API const char *pl_controller_state_name(const pl_controller *c, int i);
PL_API void pl_controller_free(pl_controller *c);

/* ------------------------------------------------------------------------------------------ */
/* Control design (src/design): LQR, Kalman filter, LQG, balanced truncation                   */
/* ------------------------------------------------------------------------------------------ */

/* On dense state-space matrices, column-major, sizes explicit (n states, m inputs, p outputs);
 * continuous time for Ts == 0, discrete time with sample time Ts (s) for Ts > 0. Weights must be
 * symmetric (to 1e-10 of their largest entry) and every entry finite. Poles are returned sorted
 * by modulus, then imaginary part; pole arrays may be NULL. A problem without a stabilizing
 * solution (not stabilizable, not detectable) is refused with PL_E_INVALID naming the mode, its
 * pole and the state x[k] (0-based) that moves most in it. */

/* Linear quadratic regulator u = -K x minimizing the integral (or sum) of x'Qx + u'Ru + 2x'Nu.
 * A n x n, B n x m, Q n x n (>= 0), R m x m (> 0), N n x m or NULL (zero), [Q N; N' R] >= 0.
 * (A, B) must be stabilizable and (Q - N R^-1 N', A - B R^-1 N') detectable.
 * Out: K m x n; X n x n (may be NULL) the stabilizing solution of
 *   continuous  A'X + XA - (XB + N) R^-1 (B'X + N') + Q = 0,      K = R^-1 (B'X + N'),
 *   discrete    A'XA - X - (A'XB + N)(R + B'XB)^-1 (B'XA + N') + Q = 0,
 *               K = (R + B'XB)^-1 (B'XA + N');
 * poles_re, poles_im n values: the eigenvalues of A - B K. SLICOT SB02OD solves the equation. */
PL_API pl_status pl_lqr(int n, int m, const double *A, const double *B, const double *Q,
                        const double *R, const double *N, double Ts, double *K, double *X,
                        double *poles_re, double *poles_im, pl_error *err);

/* Steady-state Kalman filter of x' = A x + B u + G w, y = C x + D u + v (or x[k+1] = ...), with
 * E[w w'] = Qn (mw x mw, >= 0), E[v v'] = Rn (p x p, > 0), E[w v'] = Nn (mw x p, or NULL).
 * A n x n, G n x mw, C p x n. (C, A) must be detectable and (A, G Qn^1/2) stabilizable.
 * Out: L n x p, the estimator x^' = A x^ + B u + L (y - C x^ - D u) (in discrete time the one-step
 * predictor x^[k+1] = A x^[k] + B u[k] + L (y[k] - C x^[k] - D u[k]));
 *   continuous  L = (P C' + G Nn) Rn^-1,   discrete  L = (A P C' + G Nn)(Rn + C P C')^-1,
 * P n x n (may be NULL) the steady error covariance (a priori in discrete time), the solution of
 * the dual Riccati equation of pl_lqr(A', C', G Qn G', Rn, G Nn); poles: eig(A - L C). */
PL_API pl_status pl_kalman(int n, int mw, int p, const double *A, const double *G,
                           const double *C, const double *Qn, const double *Rn, const double *Nn,
                           double Ts, double *L, double *P, double *poles_re, double *poles_im,
                           pl_error *err);

/* The LQG controller of the plant (A n x n, B n x m, C p x n, D p x m or NULL) from the gains
 * K (m x n, pl_lqr) and L (n x p, pl_kalman), from the measurements y to the inputs u:
 *   xc' = Ac xc + Bc y (discrete: xc[k+1] = Ac xc[k] + Bc y[k]),  u = Cc xc + Dc y,
 *   Ac = A - B K - L C + L D K (n x n),  Bc = L (n x p),  Cc = -K (m x n),  Dc = 0 (m x p, may be
 *   NULL).
 * poles_re, poles_im 2n values (may be NULL): the closed loop of plant and controller (those of
 * A - B K and A - L C); an unstable closed loop is refused. */
PL_API pl_status pl_lqg(int n, int m, int p, const double *A, const double *B, const double *C,
                        const double *D, const double *K, const double *L, double Ts, double *Ac,
                        double *Bc, double *Cc, double *Dc, double *poles_re, double *poles_im,
                        pl_error *err);

/* Balanced truncation of the stable part of (A n x n, B n x m, C p x n, D p x m or NULL), the
 * unstable and marginal part (poles with Re s >= alpha, or |z| >= alpha in discrete time; the
 * rigid mode) kept exactly. alpha: < 0 (continuous) or in (0, 1) (discrete); 0 selects the
 * default -sqrt(eps max(1, ||A||_1)) (1 - that in discrete time).
 * order >= 0: the order nr of the reduced model, counting the kept unstable states (refused below
 * their number; lowered to a minimal realization of the stable part if above it); order < 0: keep
 * the stable states whose Hankel singular value is above tol (tol <= 0: a minimal realization).
 * Out: nr, ns (order of the stable part); Ar (room n x n, nr x nr written), Br (room n x m, nr x m),
 * Cr (room p x n, p x nr), each with leading dimension nr; Ar = blockdiag(Au, Asr) with the
 * n - ns kept states first (Au in real Schur form); Dr = D (p x m, may be NULL);
 * hsv (room n, ns written, decreasing) the Hankel singular values of the stable part; bound (may
 * be NULL) = 2 sum(discarded hsv) >= ||G - Gr||_inf >= the first discarded one. SLICOT AB09MD. */
PL_API pl_status pl_balred(int n, int m, int p, const double *A, const double *B,
                           const double *C, const double *D, double Ts, double alpha, int order,
                           double tol, int *nr, int *ns, double *Ar, double *Br, double *Cr,
                           double *Dr, double *hsv, double *bound, pl_error *err);

/* Static condensation of fast coordinates (fast[i] != 0 for coordinate i of q; the electrical
 * coordinates of the full FEM, pl_system_dof_is_electrical) in the second-order state space
 * x = [q; q'] (A 2nq x 2nq, B 2nq x m, C p x 2nq, D p x m or NULL): their acceleration rows with
 * q_f'' = 0 give q_f = -E^-1 (A21_fs q_s + B2_f u), E = A21_ff, and q_f' = -E^-1 A21_fs q_s', so
 * x = T xr + S u over xr = [q_s; q_s'] (the slow coordinates in order, then their rates). Out:
 * nr = 2 (nq - number fast); Ar nr x nr = P A T, Br nr x m = P (A S + B), Cr p x nr = C T,
 * Dr p x m = D + C S, T 2nq x nr, S 2nq x m (P: the rows of xr in x). Of the full FEM this is the
 * reduced FEM of the same mesh (eq. 96). */
PL_API pl_status pl_condense(int nq, int m, int p, const double *A, const double *B, const double *C,
                             const double *D, const int *fast, int *nr, double *Ar, double *Br,
                             double *Cr, double *Dr, double *T, double *S, pl_error *err);

/* Zero-order-hold discretization of x' = A x + B u with sample time Ts > 0 (s): the input held
 * over each interval gives x[k+1] = Ad x[k] + Bd u[k], [Ad Bd; 0 I] = expm([A B; 0 0] Ts)
 * (scaling and squaring, degree-13 Pade, after a diagonal scaling by powers of 2). A n x n, B
 * n x m (m >= 0; B and Bd may be NULL when m == 0); Ad n x n, Bd n x m, column-major. */
PL_API pl_status pl_c2d(int n, int m, const double *A, const double *B, double Ts, double *Ad,
                        double *Bd, pl_error *err);

#ifdef __cplusplus
}
#endif
#endif /* PIEZOLINK_H */
