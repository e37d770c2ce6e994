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

/* Applies the damping d (validated by the registry) to a freshly built, undamped system
 * (damping.c). */
pl_status pl_model_damp(pl_system *s, const pl_damping *d, pl_error *err);

#endif
