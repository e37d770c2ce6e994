/* A state-feedback gain designed outside piezolink (Octave, scipy: examples/python/lqr_gain.py on
 * the model `piezolink export` wrote) closes the loop on the nonlinear assumed-modes model
 * (6 modes) of the paper's Table 1 robot: u = -K x, x = [q; q'], against a torque pulse that
 * knocks the arm. Prints the peak and final tip deflection with and without the gain.
 *
 *   state_feedback K.mat        (or K.json, K.csv; the file names its rows and columns)
 * Build against the installed library:  make -C examples   (uses pkg-config piezolink) */
#include <math.h>
#include <piezolink.h>
#include <stdio.h>
#include <string.h>

/* Runs 3 s after a 0.1 N m, 0.1 s torque pulse; returns the statistics of the run. */
static pl_status run(const pl_system *s, const pl_controller *k, pl_sim_stats *st, pl_error *e)
{
    pl_signal *pulse = NULL;
    pl_status r = pl_signal_parse("pulse:0.1,0.1", &pulse, e);
    if (r) return r;
    const pl_signal *inputs[PL_MAX_PATCHES + 2] = {pulse}; /* torque; the other inputs 0 */
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 3.0;
    o.dt_out = 1e-2;
    o.inputs = inputs;
    o.ctrl = k; /* NULL: open loop */
    r = pl_simulate(s, &o, NULL, NULL, st, e);
    pl_signal_free(pulse);
    return r;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: state_feedback K.mat|K.json|K.csv\n");
        return 2;
    }
    pl_params p;
    pl_params_default(&p);
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = PL_MODEL_AMM;
    mo.size = 6; /* modes: the model the gain was designed on */
    pl_system *s = NULL;
    pl_controller *k = NULL;
    pl_error e = {0};
    char spec[4200];
    snprintf(spec, sizeof spec, "state-feedback:%s", argv[1]);
    pl_sim_stats open, closed;
    int rc = 1;
    if (pl_system_build(&p, &mo, &s, &e) || pl_controller_parse(s, spec, &k, &e) || run(s, NULL, &open, &e) ||
        run(s, k, &closed, &e)) {
        fprintf(stderr, "state_feedback: %s\n", e.message);
    } else {
        printf("open loop:   peak tip %+.4e m at %.3f s, theta(3 s) = %.5f rad\n", open.peak_tip,
               open.peak_tip_time, open.final_theta);
        printf("with K:      peak tip %+.4e m at %.3f s, theta(3 s) = %.5f rad\n", closed.peak_tip,
               closed.peak_tip_time, closed.final_theta);
        /* the gain holds the hub near 0 where the open loop drifts away after the pulse */
        rc = fabs(closed.final_theta) < 0.1 * fabs(open.final_theta) ? 0 : 1;
    }
    pl_controller_free(k);
    pl_system_free(s);
    return rc;
}
