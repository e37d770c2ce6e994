/* The acceleration of a state, M(q) q'' = B u - K q - D q' - g(q, q') (eqs. 76-78, 95-96), the
 * same evaluation as the simulation's right-hand side, in the paper's coordinates. */
#include "system.h"

pl_status pl_system_acceleration(const pl_system *s, const double *q, const double *qdot, const double *u,
                                 int linear, double *qddot, pl_error *err)
{
    if (!s || !q || !qddot) return pl_fail(err, PL_E_INVALID, "acceleration: no system or no state");
    size_t nz = (size_t)s->nz;
    double *z = pl_dalloc(6 * nz, err); /* z, z', the force, 3 nz of work */
    if (!z) return PL_E_NOMEM;
    double *zd = z + nz, *f = zd + nz, *work = f + nz;
    pl_sys_q_to_z(s, q, z);
    if (qdot) pl_sys_q_to_z(s, qdot, zd);
    pl_sys_condense_fast(s, z, u, work);
    pl_sys_force(s, z, zd, u, f, work);
    double phi = 0.0;
    if (!linear) {
        pl_sys_add_gyroscopic_phi(s, z, zd, f, &phi, work);
    }
    pl_sys_mass_solve(s, phi, f);
    pl_sys_z_to_q(s, f, qddot); /* r'' = z'' + t theta'' */
    pl_free(z);
    return PL_OK;
}
