/* The integrators behind pl_simulate, one interface for two SUNDIALS packages:
 *   PL_SIM_BDF, PL_SIM_ADAMS: CVODE (variable-order multistep);
 *   PL_SIM_ESDIRK: ARKODE's ARKStep with a fully implicit, L-stable, stiffly accurate ESDIRK
 *   of order 4 (ESDIRK436L2SA: 6 stages, the first explicit, one diagonal coefficient, so one
 *   factor serves every stage of a step). Chosen by measurement on the paper's scenario at
 *   N = 100 (steps for 2 s at rtol 1e-8): ESDIRK436L2SA 8400, ESDIRK43I6L2SA 12417,
 *   ARK436L2SA 15298, ARK548L2SAb 14955, ESDIRK547L2SA 71832, BDF2 35170; its error at N = 10
 *   is 2e-6 of the peak against a rtol 1e-12 run, BDF2's 9e-5 (global error of a 2nd order).
 *   PL_SIM_GENALPHA: the generalized-alpha method of sim_genalpha.c.
 * All hand their Newton systems I - gamma J to the structured solver of sim_linsol.c. */
#include "sim.h"

#include <arkode/arkode_arkstep.h>
#include <cvode/cvode.h>
#include <stdio.h>
#include <stdlib.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

_Static_assert(CV_TSTOP_RETURN == PL_INTEG_TSTOP && ARK_TSTOP_RETURN == PL_INTEG_TSTOP &&
                   CV_ROOT_RETURN == PL_INTEG_ROOT && ARK_ROOT_RETURN == PL_INTEG_ROOT &&
                   CV_SUCCESS == 0 && ARK_SUCCESS == 0,
               "CVODE and ARKODE return flags agree");

static int is_ark(const pl_sim_ctx *c) { return c->o->method == PL_SIM_ESDIRK; }
static int is_ga(const pl_sim_ctx *c) { return c->o->method == PL_SIM_GENALPHA; }

int pl_integ_create(pl_sim_ctx *c, CVRhsFn rhs, CVRootFn root, CVErrHandlerFn eh, N_Vector atol,
                    int max_order, long max_steps)
{
    const pl_sim_options *o = c->o;
    int flag;
    if (is_ga(c)) return pl_ga_create(c, rhs, root, atol, max_steps);
#define PL_TRY(call)                     \
    do {                                 \
        if ((flag = (call)) < 0) return flag; \
    } while (0)
    if (is_ark(c)) {
        c->integ = ARKStepCreate(NULL, rhs, 0.0, c->x, c->sunctx);
        if (!c->integ) return PL_INTEG_NOMEM;
        ARKStepSetErrHandlerFn(c->integ, eh, c);
        PL_TRY(ARKStepSetUserData(c->integ, c));
        PL_TRY(ARKStepSetTableNum(c->integ, ARKODE_ESDIRK436L2SA_6_3_4, ARKODE_ERK_NONE));
        PL_TRY(ARKStepSVtolerances(c->integ, o->rtol, atol));
        PL_TRY(ARKStepSetMaxNumSteps(c->integ, max_steps));
        PL_TRY(ARKStepSetMaxHnilWarns(c->integ, -1));
        PL_TRY(ARKStepRootInit(c->integ, 1, root));
        c->nls = pl_sim_nls_new(c);
        if (!c->nls) return PL_INTEG_NOMEM;
        PL_TRY(ARKStepSetNonlinearSolver(c->integ, c->nls));
        /* the linearized system with a Newton matrix equal to its Jacobian (no callback, no
         * saturation in the right-hand side) is linear in x: one Newton iteration */
        if (c->newton_exact) PL_TRY(ARKStepSetLinear(c->integ, 0));
        /* the stage derivatives follow from the Newton solutions: one rhs per stage, not two.
         * A deduced derivative is (z - data)/(h gamma) = f(z*) + (z - z*)/(h gamma): the Newton
         * error of the accepted iterate enters the step as it is, at every stage, where no error
         * estimate sees it, and adds up over the steps (an evaluated f(z) carries it times
         * h J instead). Only where the Newton solve is exact (newton_exact), and for the full
         * FEM with a strict convergence test (sim_state.c, sim_linsol.c). Measured: deduced with
         * the rate-based test, the nonlinear AMM (6 modes, paper scenario) kept an error of 6e-8
         * of theta at any rtol, a PD closed loop with the feedback outside the Newton matrix one
         * of 2e-4. */
        if (c->deduce) PL_TRY(ARKStepSetDeduceImplicitRhs(c->integ, SUNTRUE));
        return 0;
    }
    c->integ = CVodeCreate(o->method == PL_SIM_ADAMS ? CV_ADAMS : CV_BDF, c->sunctx);
    if (!c->integ) return PL_INTEG_NOMEM;
    CVodeSetErrHandlerFn(c->integ, eh, c);
    PL_TRY(CVodeInit(c->integ, rhs, 0.0, c->x));
    PL_TRY(CVodeSetUserData(c->integ, c));
    PL_TRY(CVodeSVtolerances(c->integ, o->rtol, atol));
    PL_TRY(CVodeSetMaxNumSteps(c->integ, max_steps));
    PL_TRY(CVodeSetMaxHnilWarns(c->integ, -1));
    PL_TRY(CVodeSetMaxOrd(c->integ, max_order));
    PL_TRY(CVodeRootInit(c->integ, 1, root));
    if (o->method == PL_SIM_ADAMS) {
        c->nls = SUNNonlinSol_FixedPoint(c->x, 0, c->sunctx);
        if (!c->nls) return PL_INTEG_NOMEM;
        PL_TRY(CVodeSetNonlinearSolver(c->integ, c->nls));
    } else {
        c->ls = pl_sim_linsol_new(c);
        if (!c->ls) return PL_INTEG_NOMEM;
        PL_TRY(CVodeSetLinearSolver(c->integ, c->ls, NULL));
    }
    return 0;
#undef PL_TRY
}

void pl_integ_free(pl_sim_ctx *c)
{
    if (c->integ) {
        if (is_ga(c)) pl_ga_free(c);
        else if (is_ark(c)) ARKStepFree(&c->integ);
        else CVodeFree(&c->integ);
    }
    c->integ = NULL;
}

int pl_integ_reinit(pl_sim_ctx *c, double t, CVRhsFn rhs, int fresh)
{
    /* ESDIRK restarts with the last step size: the default initial-step estimate starts tiny,
     * where the stiff modes (the electrical ones of the full FEM near 1e10 rad/s) are neither
     * resolved nor damped, and the full FEM at N = 1000 stalled there at the end of the torque
     * pulse. A fresh start (a new run) estimates it as at the creation. */
    sunrealtype h = 0.0;
    int flag;
    if (is_ga(c)) return pl_ga_reinit(c, t, fresh); /* keeps its step unless fresh */
    if (is_ark(c)) {
        if (!fresh) ARKStepGetLastStep(c->integ, &h);
        flag = ARKStepReInit(c->integ, NULL, rhs, t, c->x);
        if (flag == 0 && (h > 0.0 || fresh)) flag = ARKStepSetInitStep(c->integ, h);
    } else { /* BDF and Adams restart at order 1: their own initial step is the safer one */
        flag = CVodeReInit(c->integ, t, c->x);
    }
    return flag;
}

int pl_integ_set_stop(pl_sim_ctx *c, double t)
{
    if (is_ga(c)) return pl_ga_set_stop(c, t);
    return is_ark(c) ? ARKStepSetStopTime(c->integ, t) : CVodeSetStopTime(c->integ, t);
}

int pl_integ_advance(pl_sim_ctx *c, double tout, double *tret)
{
    if (is_ga(c)) return pl_ga_advance(c, tout, tret);
    sunrealtype tr = *tret;
    int flag = is_ark(c) ? ARKStepEvolve(c->integ, tout, c->x, &tr, ARK_NORMAL)
                         : CVode(c->integ, tout, c->x, &tr, CV_NORMAL);
    *tret = tr;
    return flag;
}

double pl_integ_time(const pl_sim_ctx *c)
{
    sunrealtype t = 0.0;
    if (c->integ) {
        if (is_ga(c)) t = pl_ga_time(c);
        else if (is_ark(c)) ARKStepGetCurrentTime(c->integ, &t);
        else CVodeGetCurrentTime(c->integ, &t);
    }
    return t;
}

int pl_integ_gamma(const pl_sim_ctx *c, double *gamma)
{
    if (is_ga(c)) {
        *gamma = pl_ga_gamma(c);
        return 0;
    }
    sunrealtype g = 0.0;
    int flag = is_ark(c) ? ARKStepGetCurrentGamma(c->integ, &g) : CVodeGetCurrentGamma(c->integ, &g);
    *gamma = g;
    return flag;
}

long pl_integ_conv_fails(const pl_sim_ctx *c)
{
    long v = 0;
    if (is_ga(c)) v = pl_ga_conv_fails(c);
    else if (is_ark(c)) ARKStepGetNumNonlinSolvConvFails(c->integ, &v);
    else CVodeGetNumNonlinSolvConvFails(c->integ, &v);
    return v;
}

void pl_integ_counters(const pl_sim_ctx *c, long *steps, long *nonlin_iters, long *err_fails)
{
    long a = 0, b = 0, d = 0;
    if (is_ga(c)) {
        pl_ga_counters(c, &a, &b, &d);
    } else if (is_ark(c)) {
        ARKStepGetNumSteps(c->integ, &a);
        ARKStepGetNumNonlinSolvIters(c->integ, &b);
        ARKStepGetNumErrTestFails(c->integ, &d);
    } else {
        CVodeGetNumSteps(c->integ, &a);
        CVodeGetNumNonlinSolvIters(c->integ, &b);
        CVodeGetNumErrTestFails(c->integ, &d);
    }
    *steps = a;
    *nonlin_iters = b;
    *err_fails = d;
}

/* The flag's name in a buffer of the caller (SUNDIALS allocates the string). */
void pl_integ_flag_name(const pl_sim_ctx *c, int flag, char *buf, size_t len)
{
    if (is_ga(c)) {
        snprintf(buf, len, "%s", pl_ga_flag_name(flag));
        return;
    }
    char *name = is_ark(c) ? ARKStepGetReturnFlagName(flag) : CVodeGetReturnFlagName(flag);
    snprintf(buf, len, "%s", name ? name : "integrator error");
    free(name);
}
