/* Closing the loop through the piezolink C API: a PD controller on the hub angle with root-strain
 * feedback moves the arm of the paper's Table 1 robot to 0.5 rad, simulated on the nonlinear
 * assumed-modes model (4 modes). Prints a row per second and the summary.
 *
 * Build against the installed library:  make -C examples   (uses pkg-config piezolink) */
#include <math.h>
#include <piezolink.h>
#include <stdio.h>

typedef struct gains {
    double kp, kd, theta_ref, kstrain;
} gains;

/* u = f(t, q, q', y): torque on the hub (input 0); q[0] is theta, y the outputs. */
static int controller(double t, const double *q, const double *qdot, const double *y, double *u,
                      void *user)
{
    (void)t;
    const gains *g = user;
    u[PL_IN_TORQUE] = g->kp * (g->theta_ref - q[0]) - g->kd * qdot[0] - g->kstrain * y[PL_OUT_STRAIN];
    return 0; /* nonzero would stop the run */
}

static int print_row(const pl_sim_row *r, void *user)
{
    (void)user;
    if (fabs(r->t - floor(r->t + 0.5)) < 1e-9) /* once per second */
        printf("t = %5.2f s  theta = %.6f rad  tip = %+.3e m  tau = %+.4f N m\n", r->t, r->q[0],
               r->y[PL_OUT_TIP], r->u[PL_IN_TORQUE]);
    return 0;
}

int main(void)
{
    pl_params p;
    pl_params_default(&p); /* the paper's Table 1 */
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = PL_MODEL_AMM;
    mo.size = 4; /* modes */
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(&p, &mo, &s, &e) != PL_OK) {
        fprintf(stderr, "closed_loop: %s\n", e.message);
        return 1;
    }
    gains g = {.kp = 2.0, .kd = 0.6, .theta_ref = 0.5, .kstrain = 0.0};
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 10.0;
    o.dt_out = 1e-3;
    o.rtol = 1e-6;
    o.atol = 1e-9;
    o.controller = controller;
    o.controller_user = &g;
    pl_sim_stats st;
    pl_status r = pl_simulate(s, &o, print_row, NULL, &st, &e);
    if (r != PL_OK) {
        fprintf(stderr, "closed_loop: %s\n", e.message);
        pl_system_free(s);
        return 1;
    }
    printf("final theta %.6f rad (target %.3f), peak tip %.4e m at %.3f s, %ld steps, %.3f s wall\n",
           st.final_theta, g.theta_ref, st.peak_tip, st.peak_tip_time, st.steps, st.wall_seconds);
    pl_system_free(s);
    return fabs(st.final_theta - g.theta_ref) < 1e-2 ? 0 : 1;
}
