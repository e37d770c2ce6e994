/* The common system behind every finite model (AMM, FEM reduced, FEM full).
 *
 * Storage: matrices live in *solver coordinates* z, in which every FEM matrix is banded:
 * z uses the absolute nodal displacements y = w + x theta (and rotations phi + theta), so the
 * hub couples only to the root node. The paper's (relative) coordinates are r = T z with
 * T = I + t e_hub^T (t_j = -x_j for a displacement, -1 for a rotation, 0 otherwise); for the AMM
 * T = I. Coordinates flagged `alg` are condensed (zero mass: the electrical DOFs of the reduced
 * FEM, eq. 96): solving the whole band with their rows of K gives the Schur complement
 * K^M - K^CT K^E^-1 K^C without ever forming it. The public coordinates q are the dynamic
 * (non-condensed) entries of r, in node order.
 */
#ifndef PL_SYSTEM_H
#define PL_SYSTEM_H

#include "band.h"
#include "sparse.h"

/* A linear functional of a state and the inputs, y = c.z + c2.z'' + d.u, with z the solver
 * coordinates, condensed entries included (named_output.c condenses them away). */
typedef struct pl_sys_row {
    pl_spvec z, zdd, u; /* nonzeros on z, on z'' and on the inputs */
} pl_sys_row;

typedef pl_status (*pl_deflection_fn)(const pl_system *s, const double *r, double x, double *w,
                                      double *curvature);
/* Writes the name of z coordinate j to buf; the unit is a string literal. */
typedef void (*pl_dof_name_fn)(const pl_system *s, int j, char buf[PL_NAME_LEN]);
typedef const char *(*pl_dof_unit_fn)(const pl_system *s, int j);

struct pl_system {
    pl_params params;
    pl_derived d;
    pl_model_options opt;
    int nz, k, hub;          /* solver coordinates, half bandwidth of M0 and K, index of theta */
    double *t;               /* nz, hub transform (NULL: identity) */
    unsigned char *alg;      /* nz, 1 = condensed coordinate (NULL: none) */
    int n_alg;
    int nq;                  /* public (dynamic) coordinates */
    int *qz;                 /* nq: z index of q[i] */
    pl_band M0, K, G;        /* symmetric: M0, K in z (half bandwidth k); G (w^T G w of eq. 70/N_11,
                              * minus the geometric G_N with the stiffening; empty for a system
                              * linearized about a spin) in r, with its own half bandwidth G.k */
    double beta_K;           /* stiffness-proportional damping D = beta_K K (K condensed), s */
    double alpha_M;          /* mass-proportional damping D = alpha_M M0 (dynamic rows), 1/s */
    int nr;                  /* modal damping D_m = U diag(c) U^T, rank nr (z coordinates) */
    double *U, *c;
    int nu, ny;
    pl_spvec *B;             /* nu input columns, nonzeros in z coordinates */
    pl_spvec *C;             /* ny output rows, nonzeros acting on z */
    pl_bandchol mass_chol;   /* Cholesky of M0 on the dynamic coordinates (order nq, q numbering) */
    pl_bandlu cond_lu;       /* rows of K for condensed coordinates, identity elsewhere */
    /* The condensation on the condensed coordinates alone (pl_sys_condense_fast): their z
     * indices cond_z (n_alg, increasing), K_cc among them in that numbering, factored by band
     * Cholesky (cond_chol) when positive definite (K^E of the FEM), else by band LU (cond_cc,
     * cond_lu_used). */
    int *cond_z;
    pl_bandchol cond_chol;
    pl_bandlu cond_cc;
    int cond_lu_used;
    double *mass_inv_hub;    /* M0^-1 e_hub, for the hub term (Sherman-Morrison) */
    pl_dof_name_fn dof_name; /* names and units of the z coordinates, computed from the index */
    pl_dof_unit_fn dof_unit;
    unsigned char *dof_elec; /* nz */
    char (*in_name)[PL_NAME_LEN], (*in_unit)[PL_NAME_LEN];
    char (*out_name)[PL_NAME_LEN], (*out_unit)[PL_NAME_LEN];
    pl_deflection_fn deflection;
    /* per patch (params.n_patches): the electrode charge b int_patch D (C; empty for an
     * open-circuit sensor), the open-circuit voltage (V; sensors only) and the model's patch
     * capacitance (F), filled by the model builder */
    pl_sys_row *charge, *volt;
    double *cap;
    void *model;             /* model-specific constant data, freed with model_free */
    void (*model_free)(void *model);
};

/* Building (for amm.c and fem.c): allocate (M0, K of half bandwidth k, G of kg), fill M0 K G B C
 * t alg and the name functions, then finish. */
pl_status pl_sys_alloc(pl_system **out, const pl_params *p, const pl_model_options *o, int nz,
                       int k, int kg, int ny, int with_t, int with_alg, pl_error *err);
void pl_sys_row_free(pl_sys_row *r);
/* The system a named output was made for, and the index of the system output whose row it is
 * (-1: none) (named_output.c). */
const pl_system *pl_output_system(const pl_output *o);
int pl_output_sys_index(const pl_output *o);
/* v = the nonzeros of the dense scratch x (n entries), which is zeroed again for the next one. */
pl_status pl_sys_compress(pl_spvec *v, double *x, int n, pl_error *err);
pl_status pl_sys_finish(pl_system *s, pl_error *err);

/* Coordinates. */
void pl_sys_q_to_z(const pl_system *s, const double *q, double *z); /* condensed entries -> 0 */
void pl_sys_z_to_q(const pl_system *s, const double *z, double *q);
void pl_sys_z_to_r(const pl_system *s, const double *z, double *r);
/* out_q = T^-T f_z restricted to the dynamic coordinates (a force back to the paper's q). */
void pl_sys_force_to_q(const pl_system *s, const double *f, double *out_q);
/* Index in q of z coordinate j, -1 for a condensed one. */
int pl_sys_q_index(const pl_system *s, int j);
/* sum of C_kj x_i over the nonzeros of output row k at dynamic z coordinates j = qz[i] (x in q
 * indexing: a state or a rate of the public coordinates), in z order. */
double pl_sys_output_dot_q(const pl_system *s, int k, const double *x);

/* The rigid rotation in z (zr, nz values: theta = 1, the beam following rigidly; 0 on condensed
 * coordinates), m = M0 zr (0 on condensed rows), J = zr^T M0 zr (kg m^2), and whether it stores
 * no energy (K zr at rounding level) (state_space.c). */
void pl_sys_rigid(const pl_system *s, double *zr, double *m, double *J, int *free_rot);
/* Cq (ny x nq, column-major): the outputs y = Cq q, the hub column being C zr (zr of
 * pl_sys_rigid). work has nz. */
void pl_sys_output_matrix(const pl_system *s, const double *zr, double *Cq, double *work);

/* Sets the condensed entries of z from its dynamic entries and the inputs u (NULL: 0); work
 * has nz. */
void pl_sys_condense(const pl_system *s, double *z, const double *u, double *work);
/* The same by the band of the condensed coordinates alone (the simulation's right-hand side and
 * Newton solve): equal to pl_sys_condense to rounding; work has n_alg. */
void pl_sys_condense_fast(const pl_system *s, double *z, const double *u, double *work);
/* f = B u - K z - D zdot on dynamic rows (0 on condensed rows); z condensed; zdot, u may be NULL.
 * D = alpha_M M0 + beta_K K_red + U diag(c) U^T. work has 2 nz. */
void pl_sys_force(const pl_system *s, const double *z, const double *zdot, const double *u,
                  double *f, double *work);
/* Hub term: phi = r^T G r, psi = r^T G rdot (r = T z); work has 2 nz. */
void pl_sys_hub_terms(const pl_system *s, const double *z, const double *zdot, double *phi,
                      double *psi, double *work);
/* Kinetic and potential energy, J, of the state z, zdot (z is condensed in place with the
 * inputs u, NULL: 0); work has nz. */
void pl_sys_energy(const pl_system *s, double *z, const double *zdot, const double *u,
                   double *kinetic, double *potential, double *work);
/* pl_sys_add_gyroscopic and the hub term phi = r^T G r of pl_sys_hub_terms from the same
 * product G r (one pass over G instead of two); work has 3 nz. */
void pl_sys_add_gyroscopic_phi(const pl_system *s, const double *z, const double *zdot, double *f,
                               double *phi, double *work);
/* Adds -g (centripetal/Coriolis, eqs. 77-78, in z) to f; work has 3 nz. */
void pl_sys_add_gyroscopic(const pl_system *s, const double *z, const double *zdot, double *f,
                           double *work);
/* Solves (M0 + phi e_hub e_hub^T) a = f in place (condensed rows give 0). */
void pl_sys_mass_solve(const pl_system *s, double phi, double *f);

/* S = alpha (M0 + phi e e^T) + beta alpha_M M0 + (gamma + beta beta_K) K on dynamic rows;
 * condensed rows hold K (or the identity when gamma + beta beta_K == 0), dynamic rows of
 * condensed columns (gamma + beta beta_K) K. Solving S x = [b; 0] applies
 * (alpha M + beta D + gamma K_red)^-1 for D = alpha_M M0 + beta_K K_red. Modal damping (rank nr) is not in S: add it by Woodbury. scale (NULL: none)
 * factors diag(scale) S diag(scale) instead (the real twin of pl_sys_zfactor's scaling). */
pl_status pl_sys_factor(const pl_system *s, pl_bandlu *lu, double alpha, double beta,
                        double gamma, double phi, const double *scale, pl_error *err);
/* The same S with the condensed rows scaled by g = gamma + beta beta_K (identity rows and columns
 * when g == 0), which makes it symmetric, and positive definite for alpha > 0 (M positive
 * definite, K_red positive semidefinite, K^E positive definite), as band Cholesky. The solution
 * of S x = [b; 0] is that of pl_sys_factor's S. PL_E_NUMERIC when not positive definite. */
pl_status pl_sys_factor_spd(const pl_system *s, pl_bandchol *f, double alpha, double beta,
                            double gamma, double phi, pl_error *err);
/* The complex S of pl_sys_factor, except that every row holds K on the condensed columns and
 * the condensed rows (gamma + beta beta_K) K on the dynamic ones (the scaling diag(1, g) S
 * diag(1, 1/g) of pl_sys_factor's S, g = gamma + beta beta_K on the condensed part): solving
 * S x = [b; b_c] then gives the dynamic x of (alpha M + beta D + gamma K_red) x = b - K_dc
 * K_cc^-1 b_c, the input on condensed rows (a patch voltage) not scaled by gamma + beta beta_K
 * (the condensed entries of x are then not the electrical state). */
pl_status pl_sys_zfactor(const pl_system *s, pl_zbandlu *lu, double complex alpha,
                         double complex beta, double complex gamma, const double *scale,
                         pl_error *err);

#endif
