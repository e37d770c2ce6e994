/* A digital controller of your own through the stepping API: a PD on the hub angle, sampled at
 * 1 kHz with its output held between samples (zero-order hold), slews the arm of the paper's
 * Table 1 robot from 0 to 0.5 rad on the nonlinear assumed-modes model (6 modes). The loop is
 * the caller's: read the state, compute the torque, hold it, advance one sample.
 *
 * Build against the installed library:  make -C examples   (uses pkg-config piezolink) */
#include <math.h>
#include <piezolink.h>
#include <stdio.h>
#include <stdlib.h>

int main(void)
{
    pl_params p;
    pl_params_default(&p);
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = PL_MODEL_AMM;
    mo.size = 6; /* modes */
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(&p, &mo, &s, &e) != PL_OK) {
        fprintf(stderr, "sampled_pd: %s\n", e.message);
        return 1;
    }
    pl_sim_options o;
    pl_sim_options_default(&o); /* ESDIRK, rtol 1e-8, automatic atol, no signal inputs */
    pl_sim *sim = NULL;
    if (pl_sim_create(s, &o, &sim, &e) != PL_OK) {
        fprintf(stderr, "sampled_pd: %s\n", e.message);
        pl_system_free(s);
        return 1;
    }
    const double T = 1e-3;                            /* sample time, s */
    const double kp = 2.0, kd = 0.6, theta_ref = 0.5; /* N m/rad, N m s/rad, rad */
    int nu = pl_system_ninputs(s);
    double *u = calloc((size_t)nu, sizeof(double));
    double peak_tip = 0.0;
    int rc = 0;
    for (long k = 0; k < 8000 && u; k++) { /* 8 s */
        const double *q = pl_sim_q(sim), *qd = pl_sim_qdot(sim), *y = pl_sim_outputs(sim);
        if (fabs(y[PL_OUT_TIP]) > fabs(peak_tip)) peak_tip = y[PL_OUT_TIP];
        u[PL_IN_TORQUE] = kp * (theta_ref - q[0]) - kd * qd[0]; /* held until the next sample */
        if (pl_sim_set_held_inputs(sim, u, &e) != PL_OK || pl_sim_advance(sim, (double)(k + 1) * T, &e) != PL_OK) {
            fprintf(stderr, "sampled_pd: %s\n", e.message);
            rc = 1;
            break;
        }
        if ((k + 1) % 1000 == 0)
            printf("t = %4.1f s  theta = %.6f rad  tip = %+.3e m  tau = %+.4f N m\n", pl_sim_time(sim),
                   pl_sim_q(sim)[0], pl_sim_outputs(sim)[PL_OUT_TIP], u[PL_IN_TORQUE]);
    }
    pl_sim_stats st;
    pl_sim_get_stats(sim, &st);
    double theta = pl_sim_q(sim)[0];
    printf("final theta %.6f rad (target %.3f), peak tip %.4e m, %ld integrator steps\n", theta, theta_ref,
           peak_tip, st.steps);
    free(u);
    pl_sim_free(sim);
    pl_system_free(s);
    return rc == 0 && fabs(theta - theta_ref) < 1e-2 ? 0 : 1;
}
