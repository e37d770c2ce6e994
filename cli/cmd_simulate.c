/* piezolink simulate: nonlinear time response on SUNDIALS (ARKODE ESDIRK or CVODE), streamed as CSV. */
#define _XOPEN_SOURCE 700 /* sigaction, fileno */
#include "cli.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

enum {
    OPT_TORQUE = CLI_OPT_FIRST_FREE, OPT_VOLTAGE, OPT_TIPFORCE, OPT_TEND, OPT_DTOUT, OPT_RTOL, OPT_ATOL, OPT_MAXORD,
    OPT_RATESCALE, OPT_METHOD, OPT_LINEAR, OPT_THETA0, OPT_OMEGA0, OPT_MODEINIT, OPT_TIPSTATIC, OPT_CONTROLLER, OPT_REFERENCE, OPT_SAMPLE, OPT_DELAY, OPT_SATURATE,
    OPT_FIELD, OPT_SUMMARY, OPT_OUTPUTS, OPT_HUBMOTION, OPT_RHOINF
};

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "torque", .id = OPT_TORQUE, .metavar = "SPEC", .deflt = "pulse:0.1,0.1", .unit = "N m",
     .help = "hub motor torque tau(t)"},
    {.name = "voltage", .id = OPT_VOLTAGE, .metavar = "K=SPEC", .deflt = "0", .unit = "V",
     .help = "voltage on patch K (1-based); repeatable, once per patch"},
    {.name = "hub-motion", .id = OPT_HUBMOTION, .metavar = "SPEC", .deflt = "none (the torque drives the hub)",
     .unit = "rad/s, rad, s", .help = "prescribed hub angle theta(t) instead of the torque: spinup:OMEGA,T (Kane's "
     "spin-up to OMEGA over T), cycloid:ANGLE,T (rest to rest) or table:FILE.csv (rows t_s,theta_rad from 0, cubic "
     "spline); the tau_Nm column is the torque that realizes it"},
    {.name = "tipforce", .id = OPT_TIPFORCE, .metavar = "SPEC", .deflt = "0", .unit = "N",
     .help = "transverse force at the tip x = L"},
    {.name = "t-end", .id = OPT_TEND, .metavar = "SECONDS", .deflt = "2", .unit = "s", .help = "end time, from t = 0"},
    {.name = "dt-out", .id = OPT_DTOUT, .metavar = "SECONDS", .deflt = "0.001", .unit = "s",
     .help = "interval of the output rows"},
    {.name = "rtol", .id = OPT_RTOL, .metavar = "R", .deflt = "1e-8", .help = "relative tolerance of the integrator"},
    {.name = "atol", .id = OPT_ATOL, .metavar = "A", .deflt = "automatic: rtol x s x L",
     .unit = "m, rad", .help = "absolute tolerance of the coordinates (of the rates: A times "
                               "--rate-scale); automatic: s = 1e-2 for rtol >= 1e-8 (1e-10 at the "
                               "default rtol and L = 1 m), 1e-5 for rtol <= 1e-10, geometric between"},
    {.name = "rate-scale", .id = OPT_RATESCALE, .metavar = "S",
     .deflt = "automatic: omega_1 (AMM), 1e3 (FEM)", .unit = "1/s",
     .help = "scale from the coordinates' absolute tolerance to the rates'; automatic: the AMM's "
             "first elastic frequency (rad/s), 1e3 on the FEM"},
    {.name = "method", .id = OPT_METHOD, .metavar = "esdirk|bdf|adams|exact|genalpha", .deflt = "esdirk",
     .help = "integrator: L-stable 4th-order ESDIRK (ARKODE) with the structured Newton matrix, CVODE "
             "BDF, Adams (non-stiff: the AMM only), exact (the linearized model in closed form: needs --linear), "
             "or genalpha (2nd-order generalized-alpha on the second-order system, same Newton matrix)"},
    {.name = "rho-inf", .id = OPT_RHOINF, .metavar = "R", .deflt = "0.9",
     .help = "genalpha: spectral radius of a step at infinite frequency, 0 (strongest damping of "
             "unresolved modes) to 1 (none)"},
    {.name = "max-order", .id = OPT_MAXORD, .metavar = "Q", .deflt = "2 (bdf, FEM), 5 (bdf, AMM), 12 (adams)",
     .help = "largest order of bdf (the FEM's undamped high modes make orders 3-5 unstable) or adams; "
             "not for esdirk"},
    {.name = "linear", .id = OPT_LINEAR, .deflt = "off",
     .help = "integrate the equations linearized at rest (no centripetal terms)"},
    {.name = "theta0", .id = OPT_THETA0, .metavar = "RAD", .deflt = "0", .unit = "rad", .help = "initial hub angle"},
    {.name = "omega0", .id = OPT_OMEGA0, .metavar = "RAD_S", .deflt = "0", .unit = "rad/s", .help = "initial hub rate"},
    {.name = "mode-init", .id = OPT_MODEINIT, .metavar = "K=TIP_M", .deflt = "rest", .unit = "m",
     .help = "initial shape: elastic mode K scaled to a tip deflection TIP_M"},
    {.name = "tip-static", .id = OPT_TIPSTATIC, .metavar = "F_N", .deflt = "rest", .unit = "N",
     .help = "initial shape: the static deflection under a tip force F_N, hub pinned"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE, .refuse = "simulate integrates the nonlinear model: start a spin "
                                            "with --omega0"},
    {.name = "controller", .id = OPT_CONTROLLER, .metavar = "SPEC", .deflt = "none",
     .help = "closed loop, added to the signal inputs: pd:KP,KD,THETA_REF[,KSTRAIN] (tau += KP "
             "(THETA_REF - theta) - KD theta' - KSTRAIN root_strain), pd-strain-rate:KP,KD,THETA_REF,G[,G2,..] "
             "(and V_k = -G_k d/dt of patch k's strain), state-feedback:FILE (u = -K x; .mat, .json, .csv), "
             "lti:FILE (Ac, Bc, Cc, Dc; .mat, .json)"},
    {.name = "reference", .id = OPT_REFERENCE, .metavar = "SPEC", .deflt = "the controller's own",
     .unit = "rad, s", .help = "hub reference maneuver of the controller: step:ANGLE[,T0] or "
                               "cycloid:ANGLE,DURATION[,T0] (rest to rest)", .needs = "controller"},
    {.name = "sample-time", .id = OPT_SAMPLE, .metavar = "SECONDS", .deflt = "0 (continuous)", .unit = "s",
     .help = "sampled-data control: the controller runs at t = 0, T, 2T, ... and its output is held "
             "(zero-order hold)", .needs = "controller"},
    {.name = "delay", .id = OPT_DELAY, .deflt = "off",
     .help = "one sample of computation delay: the output computed at a sample acts from the next "
             "one", .needs = "sample-time"},
    {.name = "saturate", .id = OPT_SATURATE, .metavar = "INPUT=LIMIT[,...]", .deflt = "none",
     .unit = "N m, V, N", .help = "limit the controller's part of each named input (tau, V1, ..., "
                                  "F_tip) to [-LIMIT, LIMIT]", .needs = "controller"},
    {.name = "output", .id = OPT_OUTPUTS, .metavar = "NAME", .deflt = "none",
     .help = "also write the named output NAME as a column (see Outputs; with --summary or --json its "
             "final value, minimum and maximum); repeatable"},
    {.name = "field-points", .id = OPT_FIELD, .metavar = "K", .deflt = "0",
     .help = "also write the deflection w(x) at K equally spaced x in [0, L], columns w_x..._m"},
    {.name = "summary", .id = OPT_SUMMARY, .deflt = "off",
     .help = "print the peak and first extremum of the tip deflection, the final theta, the integrator "
             "counts and the wall time"},
    {.shared = CLI_OPT_OUTPUT, .deflt = "stdout, or none with --summary or --json",
     .help = "write the CSV rows to FILE (streamed, each row flushed as computed; - for stdout)"},
    {.shared = CLI_OPT_JSON, .help = "print the summary as JSON, numbers with %.17g"},
    {.shared = CLI_OPT_PLOT, .help = "also draw the tip deflection w(L, t) against t (see Plot)"},
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "simulate",
    .synopsis = "[OPTIONS]",
    .about =
        "Integrates the nonlinear equations M(q) q'' + g(q, q') + D q' + K q = B u from t = 0 and\n"
        "streams the rows as CSV. The defaults are the paper's Figs. 4/5 scenario: a torque pulse\n"
        "from rest, no damping, on the AMM with 10 modes (the FEM with 16 elements, as in every\n"
        "command; earlier versions of simulate used 4 modes and 8 elements).\n",
    .notes =
        "SPEC: 0 | pulse:AMP,DURATION | step:AMP[,T0] | sine:AMP,FREQ_HZ[,PHASE_rad] |\n"
        "      chirp:AMP,F0,F1,DURATION | table:FILE.csv (rows t_s,value, piecewise linear)\n"
        "Output: CSV t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J,tau_Nm,\n"
        "V1_V,...,F_tip_N[,w_x..._m][,OUTPUT_UNIT...][,controller states: the lti file's\n"
        "state_names, else xc1..xcN] to -o FILE or stdout; --summary / --json print\n"
        "the summary instead of the rows on stdout.\n"
        "Outputs (--output): theta, tip, strain, strain@X (at x = X m), hub_rate, tip_abs\n"
        "(L theta + w(L)), tip_acc (its acceleration, from the equations of motion), charge:K,\n"
        "voltage:K (a sensor or both patch); columns charge1_C, strain_x0.3, tip_acc_m_s2, ...\n"
        "Plot: --plot FILE.png|.svg|.pdf draws the rows computed (also after a failure) with\n"
        "gnuplot, with FILE.csv and FILE.gp (its data and script) beside it; when -o names one of\n"
        "these, the figure's files are FILE.plot.png|.svg|.pdf, FILE.plot.csv and FILE.plot.gp.\n"
        "Exit status: 0 ok, 1 integrator failure (the rows so far stay valid) or gnuplot missing or\n"
        "failing (FILE.csv and FILE.gp kept), 2 bad input or an output that cannot be written (the\n"
        "file named, with the reason; no partial file), 130 interrupted (SIGINT). With --hub-motion a\n"
        "failed run (the divergence of the conventional model: add --stiffening) leaves no file.\n",
    .models = CLI_FINITE,
    .models_why = "the exact PDE is frequency-domain only",
    .default_model = PL_MODEL_AMM,
    .options = options,
};

static volatile int g_stop;
static void on_sigint(int sig)
{
    (void)sig;
    g_stop = 1;
}

#define MAX_OUTPUTS 32

/* The --output columns: the named outputs, their running extremes, q'' when one needs it. */
typedef struct out_cols {
    int n, need_acc, linear;
    pl_output *o[MAX_OUTPUTS];
    double last[MAX_OUTPUTS], min[MAX_OUTPUTS], max[MAX_OUTPUTS];
    long rows;
    const pl_system *s;
    double *qdd;
    pl_error e;
    int failed;
} out_cols;

/* Evaluates the outputs of a row into oc->last; nonzero when q'' could not be computed. */
static int out_eval(out_cols *oc, const pl_sim_row *r)
{
    if (oc->need_acc && pl_system_acceleration(oc->s, r->q, r->qdot, r->u, oc->linear, oc->qdd, &oc->e)) {
        oc->failed = 1;
        return 1;
    }
    for (int k = 0; k < oc->n; k++) {
        double v = pl_output_eval(oc->o[k], r->q, r->qdot, oc->qdd, r->u);
        oc->last[k] = v;
        if (oc->rows == 0 || v < oc->min[k]) oc->min[k] = v;
        if (oc->rows == 0 || v > oc->max[k]) oc->max[k] = v;
    }
    oc->rows++;
    return 0;
}

/* CSV column of a named output: ':' dropped, '@' as "_x", then "_UNIT" (none for strains). */
static void out_column(const pl_output *o, char *buf, size_t len)
{
    const char *name = pl_output_name(o), *unit = pl_output_unit(o);
    size_t n = 0;
    for (const char *c = name; *c && n + 3 < len; c++) {
        if (*c == ':') continue;
        if (*c == '@') buf[n++] = '_', buf[n++] = 'x';
        else buf[n++] = *c;
    }
    buf[n] = '\0';
    const char *u = !strcmp(unit, "1") ? "" : !strcmp(unit, "rad/s") ? "rad_s" : !strcmp(unit, "m/s^2") ? "m_s2" : unit;
    if (*u) snprintf(buf + n, len - n, "_%s", u);
}

typedef struct sink_ctx {
    out_cols *oc;
    FILE *fp;
    int nu, fp_points, write_ok, write_errno, progress;
    double t_end, last_progress, L;
    /* --plot: t (s) and tip deflection (m) of every row, grown by doubling */
    int plot, n_plot, cap_plot, plot_oom;
    double *t_plot, *tip_plot;
    int n_xc;       /* controller states: columns after the outputs, their last values for --json */
    double *xc_last;
} sink_ctx;

/* Keeps one row for --plot; out of memory stops the collecting, not the simulation. */
static void plot_keep(sink_ctx *c, const pl_sim_row *r)
{
    if (!c->plot || c->plot_oom) return;
    if (c->n_plot == c->cap_plot) {
        int cap = c->cap_plot == 0 ? 1024 : c->cap_plot <= INT_MAX / 2 ? 2 * c->cap_plot : 0;
        double *t = cap ? realloc(c->t_plot, (size_t)cap * sizeof(double)) : NULL;
        if (t) c->t_plot = t;
        double *w = t ? realloc(c->tip_plot, (size_t)cap * sizeof(double)) : NULL;
        if (w) c->tip_plot = w;
        if (!t || !w) {
            c->plot_oom = 1;
            return;
        }
        c->cap_plot = cap;
    }
    c->t_plot[c->n_plot] = r->t;
    c->tip_plot[c->n_plot++] = r->y[PL_OUT_TIP];
}

static int csv_sink(const pl_sim_row *r, void *user)
{
    sink_ctx *c = user;
    plot_keep(c, r);
    if (c->n_xc) memcpy(c->xc_last, r->xc, sizeof(double) * (size_t)c->n_xc);
    if (c->oc->n && out_eval(c->oc, r)) return 1;
    if (c->fp) {
        int bad = fprintf(c->fp, "%.15g,%.15g,%.15g,%.15g,%.15g,%.15g,%.15g", r->t, r->q[0], r->qdot[0],
                          r->y[PL_OUT_TIP], r->tip_rate, r->y[PL_OUT_STRAIN], r->energy) < 0;
        for (int j = 0; j < c->nu; j++) bad |= fprintf(c->fp, ",%.15g", r->u[j]) < 0;
        for (int k = 0; k < c->fp_points; k++) bad |= fprintf(c->fp, ",%.15g", r->field[k]) < 0;
        for (int k = 0; k < c->oc->n; k++) bad |= fprintf(c->fp, ",%.15g", c->oc->last[k]) < 0;
        for (int k = 0; k < c->n_xc; k++) bad |= fprintf(c->fp, ",%.15g", r->xc[k]) < 0;
        bad |= fputc('\n', c->fp) == EOF;
        bad |= fflush(c->fp) != 0;
        if (bad) {
            c->write_ok = 0;
            c->write_errno = errno;
            return 1;
        }
    }
    if (c->progress && (r->t - c->last_progress >= 0.01 * c->t_end || r->t >= c->t_end)) {
        int done = (int)(40.0 * r->t / c->t_end + 0.5);
        fprintf(stderr, "\r[%.*s%*s] %3.0f%% t = %.4g s", done, "########################################",
                40 - done, "", 100.0 * r->t / c->t_end, r->t);
        c->last_progress = r->t;
    }
    return 0;
}

static int parse_indexed(const char *key, const char *arg, int *k, const char **rest)
{
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg)
        return cli_fail(CLI_USAGE, "%s = %s: expected K=VALUE with K a 1-based index", key, arg);
    char num[32];
    size_t n = (size_t)(eq - arg);
    if (n >= sizeof num) return cli_fail(CLI_USAGE, "%s = %s: index too long", key, arg);
    memcpy(num, arg, n);
    num[n] = '\0';
    if (cli_parse_int(key, num, 1, 1000000, k)) return CLI_USAGE;
    *rest = eq + 1;
    return 0;
}

#define MAX_INPUTS (PL_MAX_PATCHES + 2)

/* The command's own options. */
typedef struct sim_args {
    pl_sim_options o;
    const char *torque, *tipforce;
    const char *volt_spec[MAX_INPUTS];
    int volt_k[MAX_INPUTS], n_volt, summary, mode_k, have_static, delay;
    const char *ctrl_spec, *ref_spec, *saturate;
    double sample_time;
    const char *out_name[MAX_OUTPUTS];
    int n_out;
    const char *hub_spec;
    double theta0, omega0, mode_amp, tip_static;
} sim_args;

static int sim_option(void *user, int id, const char *arg)
{
    sim_args *a = user;
    pl_sim_options *o = &a->o;
    const char *rest;
    switch (id) {
    case OPT_TORQUE: a->torque = arg; return 0;
    case OPT_TIPFORCE: a->tipforce = arg; return 0;
    case OPT_VOLTAGE:
        if (a->n_volt >= MAX_INPUTS) return cli_fail(CLI_USAGE, "--voltage given too often (allowed: one per patch)");
        if (parse_indexed("--voltage", arg, &a->volt_k[a->n_volt], &rest)) return CLI_USAGE;
        a->volt_spec[a->n_volt++] = rest;
        return 0;
    case OPT_TEND: return cli_parse_double("--t-end", arg, 1e-12, 1e9, &o->t_end);
    case OPT_DTOUT: return cli_parse_double("--dt-out", arg, 1e-12, 1e9, &o->dt_out);
    case OPT_RHOINF: return cli_parse_double("--rho-inf", arg, 0.0, 1.0, &o->rho_inf);
    case OPT_MAXORD: return cli_parse_int("--max-order", arg, 1, 12, &o->max_order);
    case OPT_RATESCALE: return cli_parse_double("--rate-scale", arg, 1e-12, 1e12, &o->rate_scale);
    case OPT_RTOL: return cli_parse_double("--rtol", arg, 1e-15, 0.1, &o->rtol);
    case OPT_ATOL: return cli_parse_double("--atol", arg, 1e-30, 1.0, &o->atol);
    case OPT_METHOD: return cli_parse_method(arg, &o->method);
    case OPT_LINEAR: o->linear = 1; return 0;
    case OPT_THETA0: return cli_parse_double("--theta0", arg, -1e6, 1e6, &a->theta0);
    case OPT_OMEGA0: return cli_parse_double("--omega0", arg, -1e6, 1e6, &a->omega0);
    case OPT_MODEINIT:
        if (parse_indexed("--mode-init", arg, &a->mode_k, &rest)) return CLI_USAGE;
        return cli_parse_double("--mode-init amplitude", rest, -1e3, 1e3, &a->mode_amp);
    case OPT_TIPSTATIC:
        a->have_static = 1;
        return cli_parse_double("--tip-static", arg, -1e9, 1e9, &a->tip_static);
    case OPT_CONTROLLER: a->ctrl_spec = arg; return 0;
    case OPT_REFERENCE: a->ref_spec = arg; return 0;
    case OPT_SAMPLE: return cli_parse_double("--sample-time", arg, 1e-9, 1e6, &a->sample_time);
    case OPT_DELAY: a->delay = 1; return 0;
    case OPT_SATURATE: a->saturate = arg; return 0;
    case OPT_FIELD: return cli_parse_int("--field-points", arg, 0, 10000, &o->field_points);
    case OPT_OUTPUTS:
        if (a->n_out >= MAX_OUTPUTS) return cli_fail(CLI_USAGE, "--output given more than %d times", MAX_OUTPUTS);
        a->out_name[a->n_out++] = arg;
        return 0;
    case OPT_SUMMARY: a->summary = 1; return 0;
    case OPT_HUBMOTION: a->hub_spec = arg; return 0;
    default: return cli_fail(CLI_RUNTIME, "internal error: simulate option %d", id);
    }
}

/* The controller of --controller, its --reference, and the symmetric limits of --saturate
 * (u_lim: ninputs minima, then ninputs maxima). Prints the error and returns an exit status. */
static int setup_controller(const sim_args *a, const pl_system *s, pl_controller **ctrl, double *u_lim)
{
    pl_error e = {0};
    if (pl_controller_parse(s, a->ctrl_spec, ctrl, &e))
        return cli_fail(cli_status_code(e.status), "--controller = %s", e.message);
    if (a->ref_spec) {
        pl_reference r;
        if (pl_reference_parse(a->ref_spec, &r, &e) || pl_controller_set_reference(*ctrl, &r, &e))
            return cli_fail(cli_status_code(e.status), "--reference = %s", e.message);
    }
    int nu = pl_system_ninputs(s);
    for (int j = 0; j < nu; j++) u_lim[j] = -INFINITY, u_lim[nu + j] = INFINITY;
    for (const char *p = a->saturate; p && *p;) {
        const char *end = strchr(p, ','), *eq = strchr(p, '=');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        if (!eq || eq >= p + n || eq == p)
            return cli_fail(CLI_USAGE, "--saturate = %s: expected INPUT=LIMIT[,INPUT=LIMIT...]", a->saturate);
        char name[PL_NAME_LEN + 1], val[64];
        size_t nn = (size_t)(eq - p), nv = n - nn - 1;
        if (nn > PL_NAME_LEN || nv >= sizeof val)
            return cli_fail(CLI_USAGE, "--saturate = %s: entry too long", a->saturate);
        memcpy(name, p, nn);
        name[nn] = '\0';
        memcpy(val, eq + 1, nv);
        val[nv] = '\0';
        int j = 0;
        while (j < nu && strcmp(pl_system_input_name(s, j), name) != 0) j++;
        if (j == nu)
            return cli_fail(CLI_USAGE, "--saturate = %s: no input '%s' (allowed: tau, V1, ..., F_tip)", a->saturate, name);
        double lim;
        if (cli_parse_double("--saturate limit", val, 0.0, 1e12, &lim)) return CLI_USAGE;
        u_lim[j] = -lim;
        u_lim[nu + j] = lim;
        p += n + (end ? 1 : 0);
    }
    return CLI_OK;
}

int cmd_simulate(int argc, char **argv)
{
    sim_args a;
    memset(&a, 0, sizeof a);
    pl_sim_options_default(&a.o);
    a.torque = "pulse:0.1,0.1";
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, sim_option, &a);
    if (rc) return rc;
    if (a.mode_k && a.have_static) return cli_usage(&c, "--mode-init and --tip-static: give one initial shape");
    if (a.hub_spec) { /* the prescribed motion replaces the torque input and the hub's initial state */
        static const struct { int id; const char *name; } clash[] = {
            {OPT_TORQUE, "--torque"}, {OPT_REFERENCE, "--reference"}, {OPT_THETA0, "--theta0"},
            {OPT_OMEGA0, "--omega0"}};
        for (size_t i = 0; i < sizeof clash / sizeof clash[0]; i++)
            if (cli_given(&c, clash[i].id))
                return cli_usage(&c, "--hub-motion and %s: the prescribed theta(t) replaces the torque input and "
                                 "the hub's state (allowed: one of them)", clash[i].name);
    }
    if (cli_given(&c, OPT_RHOINF) && a.o.method != PL_SIM_GENALPHA)
        return cli_fail(CLI_USAGE, "--rho-inf: applies to --method genalpha only");
    if (a.o.method == PL_SIM_EXACT && !a.o.linear)
        return cli_fail(CLI_USAGE, "--method exact: integrates the linearized model only (allowed with --linear)");
    if (a.o.method == PL_SIM_EXACT && a.hub_spec)
        return cli_fail(CLI_USAGE, "--method exact and --hub-motion: the prescribed motion makes the stiffness "
                                   "time-varying (allowed: --method esdirk, bdf or adams)");
    if (a.o.method == PL_SIM_EXACT && a.ctrl_spec && a.sample_time == 0.0 && c.model.kind == PL_MODEL_FEM_FULL)
        return cli_fail(CLI_USAGE, "--method exact: a continuous controller on the full FEM is not exact (its electrical "
                                   "modes spoil the exponential; allowed: --sample-time, or --model fem)");
    pl_sim_options o = a.o;
    const char *torque = a.torque, *tipforce = a.tipforce, *out_path = c.out;
    int summary = a.summary, mode_k = a.mode_k;
    const char *plot = c.plot;

    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    pl_system *s = NULL;
    rc = cli_setup_system(&c, &p, &s);
    if (rc) return rc;
    pl_error e = {0};
    int nu = pl_system_ninputs(s), nq = pl_system_ndof(s);
    pl_signal *sig[MAX_INPUTS] = {0};
    double *q0 = calloc((size_t)nq, sizeof(double)), *qd0 = calloc((size_t)nq, sizeof(double));
    double *ub = calloc((size_t)nu, sizeof(double)), *u_lim = calloc(2 * (size_t)nu, sizeof(double));
    pl_controller *ctrl = NULL;
    pl_hub_motion *hm = NULL;
    double *xc_last = NULL; /* the controller states of the last row */
    FILE *fp = NULL;
    int code = CLI_OK;
    out_cols oc = {.s = s, .linear = o.linear, .qdd = calloc((size_t)nq, sizeof(double))};
    if (!q0 || !qd0 || !ub || !u_lim || !oc.qdd) {
        code = cli_fail(CLI_RUNTIME, "out of memory");
        goto out;
    }
    for (int k = 0; k < a.n_out; k++) {
        if (pl_output_parse(s, a.out_name[k], &oc.o[k], &e)) {
            code = cli_fail(CLI_USAGE, "--%s", e.message);
            goto out;
        }
        oc.n++;
        if (pl_output_row(oc.o[k], PL_OUTPUT_QDDOT)) oc.need_acc = 1;
    }
    if (a.hub_spec && pl_hub_motion_parse(a.hub_spec, &hm, &e)) {
        code = cli_fail(cli_status_code(e.status), "--hub-motion = %s", e.message);
        goto out;
    }
    if (!hm && pl_signal_parse(torque, &sig[PL_IN_TORQUE], &e)) {
        code = cli_fail(cli_status_code(e.status), "--torque = %s", e.message);
        goto out;
    }
    if (tipforce && pl_signal_parse(tipforce, &sig[pl_system_input_tipforce(s)], &e)) {
        code = cli_fail(cli_status_code(e.status), "--tipforce = %s", e.message);
        goto out;
    }
    for (int i = 0; i < a.n_volt; i++) {
        int k = a.volt_k[i];
        if (k > p.n_patches) {
            code = cli_fail(CLI_USAGE, "--voltage = %d=%s: no patch %d (allowed: 1 to %d)", k, a.volt_spec[i], k, p.n_patches);
            goto out;
        }
        if (p.patch[k - 1].role == PL_PATCH_SENSOR) {
            code = cli_fail(CLI_USAGE, "--voltage = %d=%s: patch %d is an open-circuit sensor (role = sensor), not "
                            "an input (allowed: patches with role actuator or both)", k, a.volt_spec[i], k);
            goto out;
        }
        if (sig[k]) {
            code = cli_fail(CLI_USAGE, "--voltage: patch %d given twice", k);
            goto out;
        }
        if (pl_signal_parse(a.volt_spec[i], &sig[k], &e)) {
            code = cli_fail(cli_status_code(e.status), "--voltage = %d=%s", k, e.message);
            goto out;
        }
    }
    /* initial state */
    if (mode_k) {
        pl_mode_result mr;
        if (mode_k + 1 > nq) {
            code = cli_fail(CLI_USAGE, "--mode-init = %d: no such elastic mode (allowed: 1 to %d)", mode_k, nq - 1);
            goto out;
        }
        if (pl_modes(s, mode_k + 1, 1, &mr, &e)) {
            code = cli_report(&e);
            goto out;
        }
        double *shape = &mr.shapes[(size_t)mode_k * (size_t)nq];
        double y[64];
        pl_system_outputs(s, shape, y);
        if (y[PL_OUT_TIP] == 0.0) {
            pl_mode_result_free(&mr);
            code = cli_fail(CLI_USAGE, "--mode-init = %d: the mode does not move the tip", mode_k);
            goto out;
        }
        for (int i = 0; i < nq; i++) q0[i] = a.mode_amp / y[PL_OUT_TIP] * shape[i];
        pl_mode_result_free(&mr);
    }
    if (a.have_static) {
        ub[pl_system_input_tipforce(s)] = a.tip_static;
        if (pl_sim_static_deflection(s, ub, q0, &e)) {
            code = cli_report(&e);
            goto out;
        }
    }
    q0[0] += a.theta0;
    qd0[0] = a.omega0;
    o.q0 = q0;
    o.qdot0 = qd0;
    o.inputs = (const pl_signal *const *)sig;
    if (a.ctrl_spec) {
        if ((code = setup_controller(&a, s, &ctrl, u_lim)) != CLI_OK) goto out;
        o.ctrl = ctrl;
        o.sample_time = a.sample_time;
        o.delay = a.delay;
        if (a.saturate) o.u_min = u_lim, o.u_max = u_lim + nu;
    }
    o.hub_motion = hm;
    g_stop = 0;
    o.stop = &g_stop;
    int n_xc = ctrl ? pl_controller_nstates(ctrl) : 0;
    xc_last = n_xc ? calloc((size_t)n_xc, sizeof(double)) : NULL;
    if (n_xc && !xc_last) {
        code = cli_fail(CLI_RUNTIME, "out of memory for %d controller states", n_xc);
        goto out;
    }

    /* The CSV streams: to the final path directly (a failed run keeps its valid rows). */
    int csv = out_path != NULL || (!summary && !c.json), regular = 0;
    if (out_path && strcmp(out_path, "-") != 0) {
        fp = fopen(out_path, "w");
        if (!fp) {
            code = cli_fail(CLI_USAGE, "%s: cannot write: %s", out_path, strerror(errno));
            goto out;
        }
        struct stat fst;
        regular = fstat(fileno(fp), &fst) == 0 && S_ISREG(fst.st_mode);
    } else if (csv) {
        fp = stdout;
    }
    int head_errno = 0;
    if (fp) {
        fprintf(fp, "t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J");
        for (int j = 0; j < nu; j++) {
            const char *unit = pl_system_input_unit(s, j);
            fprintf(fp, ",%s_%s", pl_system_input_name(s, j),
                    !strcmp(unit, "N m") ? "Nm" : unit);
        }
        for (int k = 0; k < o.field_points; k++)
            fprintf(fp, ",w_x%.3f_m", o.field_points > 1 ? p.length * k / (o.field_points - 1) : p.length);
        for (int k = 0; k < oc.n; k++) {
            char col[64];
            out_column(oc.o[k], col, sizeof col);
            fprintf(fp, ",%s", col);
        }
        for (int k = 0; k < n_xc; k++) fprintf(fp, ",%s", pl_controller_state_name(ctrl, k));
        fputc('\n', fp);
        errno = 0;
        if (fflush(fp) != 0 || ferror(fp)) head_errno = errno ? errno : EIO;
    }
    const char *csv_name = out_path && strcmp(out_path, "-") != 0 ? out_path : "standard output";
    if (head_errno) {
        code = cli_write_failed(csv_name, head_errno);
        if (regular) unlink(out_path); /* no partial file */
        goto out;
    }
    sink_ctx sc = {.oc = &oc, .fp = fp, .nu = nu, .fp_points = o.field_points, .write_ok = 1,
                   .progress = isatty(STDERR_FILENO), .t_end = o.t_end, .last_progress = -1.0, .L = p.length,
                   .plot = plot != NULL, .n_xc = n_xc, .xc_last = xc_last};
    struct sigaction sa, old;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sigint;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old);
    pl_sim_stats st;
    pl_status r = pl_simulate(s, &o, csv_sink, &sc, &st, &e);
    sigaction(SIGINT, &old, NULL);
    if (sc.progress) fputc('\n', stderr);
    if (fp && fp != stdout) {
        if (fclose(fp) != 0 && sc.write_ok) sc.write_ok = 0, sc.write_errno = errno;
        fp = NULL;
    }
    if (oc.failed && r != PL_OK) { /* the sink stopped the run: q'' of a row failed */
        code = cli_report(&oc.e);
        if (regular) unlink(out_path);
        free(sc.t_plot);
        free(sc.tip_plot);
        goto out;
    }
    if (!sc.write_ok) {
        code = cli_write_failed(csv_name, sc.write_errno);
        if (regular) unlink(out_path); /* no partial file */
        free(sc.t_plot);
        free(sc.tip_plot);
        goto out;
    }
    if (r != PL_OK && hm && r != PL_E_INTERRUPTED) { /* a prescribed motion that failed: no file */
        if (regular) unlink(out_path);
        free(sc.t_plot);
        free(sc.tip_plot);
        code = cli_fail(cli_status_code(r), "simulate: %s", e.message);
        goto out;
    }
    if (r != PL_OK) {
        code = r == PL_E_INTERRUPTED && g_stop ? 130 : CLI_RUNTIME;
        cli_fail(code, "simulate: %s (rows up to t = %.9g s are valid%s%s)", e.message, st.t_reached,
                 out_path ? " in " : "", out_path ? out_path : "");
    }
    if (c.json) {
        cJSON *doc = cJSON_CreateObject();
        cJSON_AddStringToObject(doc, "model", cli_model_name(c.model.kind));
        cJSON_AddNumberToObject(doc, "size", c.model.size);
        cJSON_AddStringToObject(doc, "status", r == PL_OK ? "ok" : pl_status_name(r));
        if (r != PL_OK) cJSON_AddStringToObject(doc, "error", e.message);
        cli_json_add_number(doc, "t_reached_s", st.t_reached);
        cli_json_add_number(doc, "peak_tip_m", st.peak_tip);
        cli_json_add_number(doc, "peak_tip_time_s", st.peak_tip_time);
        cli_json_add_number(doc, "first_extremum_tip_m", st.first_extremum_tip);
        cli_json_add_number(doc, "first_extremum_time_s", st.first_extremum_time);
        cli_json_add_number(doc, "final_theta_rad", st.final_theta);
        cli_json_add_number(doc, "energy_initial_J", st.energy_initial);
        cli_json_add_number(doc, "energy_final_J", st.energy_final);
        cJSON_AddNumberToObject(doc, "steps", (double)st.steps);
        cJSON_AddNumberToObject(doc, "rhs_evals", (double)st.rhs_evals);
        cJSON_AddNumberToObject(doc, "jac_evals", (double)st.jac_evals);
        cJSON_AddNumberToObject(doc, "lin_solves", (double)st.lin_solves);
        cJSON_AddNumberToObject(doc, "nonlin_iters", (double)st.nonlin_iters);
        cli_json_add_number(doc, "wall_s", st.wall_seconds);
        if (oc.n) {
            cJSON *arr = cJSON_AddArrayToObject(doc, "outputs");
            for (int k = 0; k < oc.n; k++) {
                cJSON *it = cJSON_CreateObject();
                char col[64];
                out_column(oc.o[k], col, sizeof col);
                cJSON_AddStringToObject(it, "name", pl_output_name(oc.o[k]));
                cJSON_AddStringToObject(it, "unit", pl_output_unit(oc.o[k]));
                cJSON_AddStringToObject(it, "column", col);
                cli_json_add_number(it, "final", oc.rows ? oc.last[k] : NAN);
                cli_json_add_number(it, "min", oc.rows ? oc.min[k] : NAN);
                cli_json_add_number(it, "max", oc.rows ? oc.max[k] : NAN);
                cJSON_AddItemToArray(arr, it);
            }
        }
        if (n_xc) {
            cJSON *arr = cJSON_AddArrayToObject(doc, "controller_states");
            for (int k = 0; k < n_xc; k++) {
                cJSON *it = cJSON_CreateObject();
                cJSON_AddStringToObject(it, "name", pl_controller_state_name(ctrl, k));
                cli_json_add_number(it, "final", xc_last[k]);
                cJSON_AddItemToArray(arr, it);
            }
        }
        int jc = cli_json_emit(doc);
        if (code == CLI_OK) code = jc;
    } else if (summary) {
        printf("model                 %s (%d %s)\n", cli_model_name(c.model.kind), c.model.size,
               c.model.kind == PL_MODEL_AMM ? "modes" : "elements");
        printf("t_reached_s           %.10g\n", st.t_reached);
        printf("peak_tip_m            %.10g at %.10g s\n", st.peak_tip, st.peak_tip_time);
        printf("first_extremum_tip_m  %.10g at %.10g s\n", st.first_extremum_tip, st.first_extremum_time);
        printf("final_theta_rad       %.10g\n", st.final_theta);
        printf("energy_J              %.10g -> %.10g\n", st.energy_initial, st.energy_final);
        printf("steps                 %ld\nrhs_evals             %ld\njac_evals             %ld\n"
               "lin_solves            %ld\nwall_s                %.4f\n",
               st.steps, st.rhs_evals, st.jac_evals, st.lin_solves, st.wall_seconds);
        for (int k = 0; k < oc.n && oc.rows; k++)
            printf("output %-14s %.10g final, %.10g min, %.10g max (%s)\n", pl_output_name(oc.o[k]), oc.last[k],
                   oc.min[k], oc.max[k], pl_output_unit(oc.o[k]));
    }
    if (plot) { /* after the rows and the summary: a missing gnuplot changes only the exit status */
        int pc = CLI_OK;
        if (sc.plot_oom) pc = cli_fail(CLI_RUNTIME, "--plot = %s: out of memory keeping %d rows", plot, sc.n_plot);
        else if (sc.n_plot == 0) pc = cli_fail(CLI_RUNTIME, "--plot = %s: no rows to draw", plot);
        else {
            char label[96], title[160];
            snprintf(label, sizeof label, "%s, %d %s%s", cli_model_name(c.model.kind), c.model.size,
                     c.model.kind == PL_MODEL_AMM ? "modes" : "elements", o.linear ? ", linearized" : "");
            snprintf(title, sizeof title, "Tip deflection, model %s (%d %s)%s", cli_model_name(c.model.kind),
                     c.model.size, c.model.kind == PL_MODEL_AMM ? "modes" : "elements",
                     o.linear ? ", linearized equations" : "");
            pl_plot_series ps = {label, sc.t_plot, sc.tip_plot, NULL, sc.n_plot, 0};
            pl_plot_options po;
            pl_plot_options_default(&po);
            po.title = title;
            po.xlabel = "time t (s)";
            po.ylabel = "tip deflection w(L, t) (m)";
            po.has_hline = 1; /* the rest position */
            po.hline = 0.0;
            po.key = "outside top center horizontal"; /* the curve fills the frame up to +-peak */
            pl_error pe = {0};
            char target[4096];
            pc = cli_plot_target(&c, target, sizeof target);
            if (!pc && pl_plot_xy(&ps, 1, &po, target, &pe)) pc = cli_report(&pe);
        }
        if (code == CLI_OK) code = pc;
    }
    if (code == CLI_OK) code = cli_stdout_done();
    free(sc.t_plot);
    free(sc.tip_plot);
out:
    if (fp && fp != stdout) fclose(fp);
    for (int j = 0; j < MAX_INPUTS; j++) pl_signal_free(sig[j]);
    for (int k = 0; k < oc.n; k++) pl_output_free(oc.o[k]);
    free(oc.qdd);
    free(q0);
    free(qd0);
    free(ub);
    free(u_lim);
    free(xc_last);
    pl_controller_free(ctrl);
    pl_hub_motion_free(hm);
    pl_system_free(s);
    return code;
}
