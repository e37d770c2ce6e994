/* The model layer: the builders of the finite models (each fills the common system of
 * system.h), the damping applied to a built system, and the table of models behind
 * pl_system_estimate and pl_system_build (registry.c). */
#ifndef PL_MODELS_H
#define PL_MODELS_H

#include "system.h"

/* Assumed modes (amm.c), o->size modes. */
pl_status pl_amm_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
/* Memory estimate of an AMM build, bytes. */
double pl_amm_estimate_bytes(const pl_model_options *o, int n_patches);
/* Finite elements (fem.c), o->size elements, reduced or full by o->kind. */
pl_status pl_fem_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err);
/* The FEM sizes refused for a dense hub row: a spin without the stiffening above 500 elements
 * (fem.c; pl_system_estimate and pl_system_build both check). */
pl_status pl_fem_check_dense(const pl_model_options *o, pl_error *err);
/* Memory estimate of a FEM build, bytes. */
double pl_fem_estimate_bytes(const pl_model_options *o, int n_patches);

/* Geometric stiffening (geometric.c). The axial force per unit hub rate squared at x (m),
 * N(x) = rho_L [r (L - x) + (L^2 - x^2)/2] + m3 (r + L), kg m (N per (rad/s)^2). */
double pl_axial_force(const pl_params *p, const pl_derived *d, double x);
/* The geometric element matrix int N(x) s_a(x) s_b(x) dx over [xa, xa + h] (m), s the slopes of
 * the cubic Hermite functions on [v_a, phi_a, v_b, phi_b], row-major 4x4, in the units of the
 * consistent mass (kg on v v) (exact: 4-point Gauss on a degree-6 integrand). */
void pl_fem_geometric_element(const pl_params *p, const pl_derived *d, double xa, double h,
                              double Gn[16]);
/* Model data of a FEM with open-circuit sensor patches: which electrical slots hold a patch's
 * partial charge s_n instead of d_n (fem_sensors.c). */
typedef struct pl_fem_info {
    unsigned char *sum_slot; /* nz */
} pl_fem_info;
/* After the assembly of a FEM of N elements of length h (B and C compressed, before
 * pl_sys_finish): every patch's charge row and capacitance; with sensor patches, their charge
 * constraint in the coordinates, their voltage rows, the zero input columns (fem_sensors.c). */
pl_status pl_fem_patch_rows(pl_system *s, int N, double h, pl_error *err);

/* Applies the damping d (validated by the registry) to a freshly built, undamped system
 * (damping.c). */
pl_status pl_model_damp(pl_system *s, const pl_damping *d, pl_error *err);

#endif
