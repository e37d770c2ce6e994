/* Prescribed hub motion in the time simulation (pl_sim_options.hub_motion): the hub angle
 * follows theta(t), so the hub equation no longer determines theta'' but the torque tau that
 * realizes the motion, and the elastic rows of the equations of motion (docs/models.md,
 * "Prescribed hub motion")
 *     M_ee z_e'' = f_e - M_e,hub theta''(t),   f = B u - K z - D z' - g(z, z')
 * are solved with the hub pinned at the prescribed acceleration. In M0^-1 terms (one band
 * solve and the stored M0^-1 e_hub): a = M0^-1 f + lambda M0^-1 e_hub with lambda chosen so
 * that a_hub = theta'', and the hub row (M0 + phi e e^T) a = f + tau e gives
 *     tau = phi theta'' + (theta'' - (M0^-1 f)_hub) / (M0^-1 e_hub)_hub,
 * which is d/dt of the hub's angular momentum e_hub^T M(phi) z' less the hub's own forces. The
 * hub's two states are integrated with the rest (theta' from theta'', theta from theta'), so
 * the Newton matrix keeps its structure: sim_linsol pins the hub by a pivot far above the
 * others (pl_simp_pivot), which leaves the elastic rows of its solve those of the hub-pinned
 * beam and returns the hub's correction unchanged. */
#include "sim.h"

#include <math.h>
#include <string.h>

pl_status pl_simp_check(const pl_system *s, const pl_sim_options *o, pl_error *err)
{
    if (!o->hub_motion) return PL_OK;
    if (s->opt.spin_rate != 0.0)
        return pl_fail(err, PL_E_INVALID,
                       "hub motion on a system linearized about the spin rate %g rad/s (allowed: a "
                       "system built at rest, spin_rate 0)", s->opt.spin_rate);
    if (o->inputs && o->inputs[PL_IN_TORQUE])
        return pl_fail(err, PL_E_INVALID,
                       "hub motion and a torque signal: the prescribed motion replaces the torque "
                       "input (allowed: no torque signal)");
    const pl_controller *k = o->ctrl;
    for (int j = 0; k && j < k->nd; j++)
        if (k->in[j] == PL_IN_TORQUE)
            return pl_fail(err, PL_E_INVALID,
                           "hub motion and a controller on the torque: the prescribed motion "
                           "replaces the torque input (allowed: controllers of the voltages)");
    if (k && k->ref.kind != PL_REF_NONE)
        return pl_fail(err, PL_E_INVALID,
                       "hub motion and a controller reference: the hub follows the prescribed "
                       "theta(t) (allowed: no reference)");
    return PL_OK;
}

double pl_simp_pin(const pl_system *s)
{
    double dmax = 0.0;
    for (int i = 0; i < s->nz; i++) dmax = fmax(dmax, fabs(PL_BAND_AT(&s->M0, i, i)));
    return 1e12 * dmax;
}

double pl_simp_pivot(const pl_sim_ctx *c, double gamma, double phi)
{
    const pl_system *s = c->s;
    int h = s->hub;
    return PL_BAND_AT(&s->M0, h, h) + phi + c->pin +
           (gamma * gamma + gamma * s->beta_K) * PL_BAND_AT(&s->K, h, h);
}

double pl_simp_solve(const pl_sim_ctx *c, double t, double phi, double *f)
{
    const pl_system *s = c->s;
    double th[3];
    pl_hub_motion_eval(c->o->hub_motion, t, th);
    pl_sys_mass_solve(s, 0.0, f); /* M0^-1 f */
    const double *mi = s->mass_inv_hub;
    double lam = (th[2] - f[s->hub]) / mi[s->hub];
    for (int i = 0; i < s->nz; i++) f[i] += lam * mi[i];
    f[s->hub] = th[2];
    return phi * th[2] + lam;
}

void pl_simp_set_hub(pl_sim_ctx *c, double t, double *xv)
{
    const pl_system *s = c->s;
    int nd = c->nd;
    double th[3];
    pl_hub_motion_eval(c->o->hub_motion, t, th);
    for (int part = 0; part < 2; part++) { /* theta, then theta', in the paper's coordinates */
        memset(c->z, 0, sizeof(double) * (size_t)c->nz);
        for (int i = 0; i < nd; i++) c->z[s->qz[i]] = xv[part * nd + i];
        pl_sys_z_to_q(s, c->z, c->q);
        c->q[0] = th[part];
        pl_sys_q_to_z(s, c->q, c->z);
        for (int i = 0; i < nd; i++) xv[part * nd + i] = c->z[s->qz[i]];
    }
}

int pl_simp_diverged(const pl_system *s, double t, double tip, pl_error *div)
{
    double L = s->params.length;
    if (s->opt.stiffening || !(fabs(tip) > 0.5 * L)) return 0;
    pl_fail(div, PL_E_NUMERIC,
            "the prescribed hub motion diverged at t = %.6g s (|w(L)| = %.4g m > L/2): without geometric "
            "stiffening the link loses its stiffness once theta' exceeds its first clamped frequency, "
            "which is not physical (add --stiffening, or stiffening = on in [model])",
            t, fabs(tip));
    return 1;
}
