/* piezolink sweep: a parameter study, one output row per parameter set (docs/sweep.md). */
#define _POSIX_C_SOURCE 200809L
#include "sweep.h"

#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

enum {
    OPT_VARY = CLI_OPT_FIRST_FREE, OPT_CSV, OPT_JOBS, OPT_FORMAT, OPT_FREQ, OPT_BODE, OPT_COUNT, OPT_FMIN, OPT_FMAX,
    OPT_SIM, OPT_TORQUE, OPT_VOLTAGE, OPT_TIPFORCE, OPT_TEND, OPT_DTOUT, OPT_RTOL, OPT_METHOD, OPT_RHOINF, OPT_LINEAR,
    OPT_CONTROLLER, OPT_REFERENCE, OPT_SAMPLE, OPT_SETTLE, OPT_PLOT_METRIC, OPT_PLOT_X, OPT_PLOT_BY,
    OPT_PLOT_Y
};

static const cli_option options[] = {
    {.shared = CLI_OPT_CONFIG},
    {.shared = CLI_OPT_SET},
    {.name = "vary", .id = OPT_VARY, .metavar = "KEY=START:STOP[:lin|log]:COUNT", .deflt = "none",
     .help = "a grid axis: COUNT values of KEY from START to STOP; repeatable, the sets are the product "
             "(the first --vary varies slowest)"},
    {.name = "from-csv", .id = OPT_CSV, .metavar = "FILE", .deflt = "none",
     .help = "the sets from FILE: a header of keys, one row of numbers per set (instead of --vary)"},
    {.shared = CLI_OPT_MODEL},
    {.shared = CLI_OPT_MODES},
    {.shared = CLI_OPT_ELEMENTS},
    {.shared = CLI_OPT_MAGNETIC},
    {.shared = CLI_OPT_DBETA},
    {.shared = CLI_OPT_DZETA},
    {.shared = CLI_OPT_DMODES},
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    {.name = "frequencies", .id = OPT_FREQ, .metavar = "K", .deflt = "off",
     .help = "metrics f1_hz..fK_hz: the first K elastic natural frequencies"},
    {.name = "bode", .id = OPT_BODE, .metavar = "IN:OUT", .deflt = "off", .models = CLI_FINITE,
     .help = "metrics of the channel IN (torque, patch:K, tipforce) to OUT (theta, tip, strain): "
             "poles, zeros and the peak of |G|"},
    {.name = "count", .id = OPT_COUNT, .metavar = "K", .deflt = "3", .needs = "bode",
     .help = "poles and zeros listed by --bode"},
    {.name = "fmin", .id = OPT_FMIN, .metavar = "F", .deflt = "0.1", .unit = "Hz", .needs = "bode",
     .help = "lowest frequency of the peak search"},
    {.name = "fmax", .id = OPT_FMAX, .metavar = "F", .deflt = "1000", .unit = "Hz", .needs = "bode",
     .help = "highest frequency of the peak search"},
    {.name = "simulate", .id = OPT_SIM, .deflt = "off", .models = CLI_FINITE,
     .help = "metrics of a nonlinear run from rest (peak tip, first extremum, settling time, final theta, "
             "energy drift)"},
    {.name = "torque", .id = OPT_TORQUE, .metavar = "SPEC", .deflt = "pulse:0.1,0.1", .unit = "N m",
     .needs = "simulate", .help = "hub motor torque tau(t) (the SPEC of simulate)"},
    {.name = "voltage", .id = OPT_VOLTAGE, .metavar = "K=SPEC", .deflt = "0", .unit = "V", .needs = "simulate",
     .help = "voltage on patch K; repeatable"},
    {.name = "tipforce", .id = OPT_TIPFORCE, .metavar = "SPEC", .deflt = "0", .unit = "N", .needs = "simulate",
     .help = "transverse force at the tip"},
    {.name = "t-end", .id = OPT_TEND, .metavar = "SECONDS", .deflt = "2", .unit = "s", .needs = "simulate",
     .help = "end time"},
    {.name = "dt-out", .id = OPT_DTOUT, .metavar = "SECONDS", .deflt = "0.001", .unit = "s", .needs = "simulate",
     .help = "interval of the rows the settling time is read from"},
    {.name = "rtol", .id = OPT_RTOL, .metavar = "R", .deflt = "1e-8", .needs = "simulate",
     .help = "relative tolerance of the integrator"},
    {.name = "method", .id = OPT_METHOD, .metavar = "esdirk|bdf|adams|exact|genalpha", .deflt = "esdirk",
     .needs = "simulate", .help = "integrator (as in simulate; exact needs --linear)"},
    {.name = "rho-inf", .id = OPT_RHOINF, .metavar = "R", .deflt = "0.9", .needs = "simulate",
     .help = "genalpha: spectral radius at infinite frequency, 0 to 1 (as in simulate)"},
    {.name = "linear", .id = OPT_LINEAR, .deflt = "off", .needs = "simulate",
     .help = "integrate the equations linearized at rest"},
    {.name = "controller", .id = OPT_CONTROLLER, .metavar = "SPEC", .deflt = "none", .needs = "simulate",
     .help = "closed loop: pd:..., pd-strain-rate:..., state-feedback:FILE, lti:FILE (as in simulate)"},
    {.name = "reference", .id = OPT_REFERENCE, .metavar = "SPEC", .deflt = "the controller's own",
     .unit = "rad, s", .needs = "controller", .help = "hub reference maneuver: step:ANGLE[,T0] or "
                                                      "cycloid:ANGLE,DURATION[,T0]"},
    {.name = "sample-time", .id = OPT_SAMPLE, .metavar = "SECONDS", .deflt = "0 (continuous)", .unit = "s",
     .needs = "controller", .help = "sampled-data control with zero-order hold"},
    {.name = "settle-band", .id = OPT_SETTLE, .metavar = "FRACTION", .deflt = "0.02", .needs = "simulate",
     .help = "settling: |w(L)| within FRACTION of its peak from then on"},
    {.name = "jobs", .short_name = 'j', .id = OPT_JOBS, .metavar = "N", .deflt = "the number of cores",
     .help = "worker threads (the output does not depend on N)"},
    {.name = "format", .id = OPT_FORMAT, .metavar = "csv|jsonl", .deflt = "from -o's extension, else csv",
     .help = "CSV with a header, or JSON Lines (one object per set)"},
    {.shared = CLI_OPT_OUTPUT, .help = "write the rows to FILE atomically (- for stdout)"},
    {.shared = CLI_OPT_PLOT, .help = "also draw a metric against a varied key, a curve per value of another "
                                     "(see Plot)"},
    {.name = "plot-metric", .id = OPT_PLOT_METRIC, .metavar = "NAME", .deflt = "the first metric", .needs = "plot",
     .help = "the metric drawn (a column name: f1_hz, peak_tip_m, ...)"},
    {.name = "plot-x", .id = OPT_PLOT_X, .metavar = "KEY", .deflt = "the first key", .needs = "plot",
     .help = "the key of the x axis"},
    {.name = "plot-by", .id = OPT_PLOT_BY, .metavar = "KEY", .deflt = "the next key", .needs = "plot",
     .help = "a curve per value of KEY (at most 16)"},
    {.name = "plot-y", .id = OPT_PLOT_Y, .metavar = "KEY", .deflt = "none (curves)", .needs = "plot",
     .help = "a heat map instead: the metric's colour over --plot-x and KEY (the full grid of the two keys)"},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "sweep",
    .synopsis = "--vary KEY=RANGE... | --from-csv FILE  --frequencies K | --bode IN:OUT | --simulate [OPTIONS]",
    .about = "Runs the chosen analyses on every parameter set and writes one row per set, in input order:\n"
             "the set's number and values, the metrics, the status and the message of a failure (a\n"
             "failing set does not stop the sweep). The sets are applied over -c and --set. Keys: the\n"
             "numeric --set keys (hub.inertia, beam.length, piezo.h12, payload.mass, ...) and\n"
             "patch.N.start, patch.N.end, patch.N.length (m; the end is start + length).\n",
    .notes = "RANGE: START:STOP:COUNT (linear) or START:STOP:lin|log:COUNT, both ends exact; COUNT 1 to\n"
             CLI_STR(SWEEP_MAX_COUNT) ", at most " CLI_STR(SWEEP_MAX_SETS) " sets in all. The grid is the product of the\n"
             "--vary ranges, the first varying slowest (nested loops in the order given).\n"
             "Output: CSV set,KEYS...,METRICS...,status,message (numbers %.17g, a missing value empty)\n"
             "or JSON Lines (-o FILE.jsonl or --format jsonl; a missing value null). The file appears\n"
             "when the sweep ends; Ctrl-C stops it and keeps the rows of the sets finished in order.\n"
             "Plot: --plot FILE.png|.svg|.pdf draws the metric of the sets with status ok against the key\n"
             "of --plot-x (a log axis when its range spans two decades), a curve per value of --plot-by,\n"
             "with gnuplot, with FILE.csv and FILE.gp beside it; the other keys must be fixed. With\n"
             "--plot-y KEY it is a heat map over the keys of --plot-x and --plot-y instead (the sets must\n"
             "hold every pair of their values once; a set without a value is a blank, hatched cell). Not\n"
             "under mpirun (draw the output there).\n"
             "Exit status: 0 every set ran (whatever their status), 1 a runtime failure, 2 bad input or\n"
             "an output that cannot be written, 130 interrupted (SIGINT).\n",
    .models = CLI_ALL_MODELS,
    .default_model = PL_MODEL_AMM,
    .options = options,
};

#define MAX_VARY SWEEP_MAX_KEYS

typedef struct sweep_args {
    const char *vary[MAX_VARY];
    int n_vary;
    const char *csv, *format, *bode, *torque, *tipforce, *ctrl, *ref, *plot_metric, *plot_x, *plot_by,
        *plot_y;
    const char *volt_spec[SWEEP_MAX_INPUTS];
    int volt_k[SWEEP_MAX_INPUTS], n_volt;
    int jobs, frequencies, count, simulate, linear;
    pl_sim_method method;
    int method_given, rho_inf_given;
    double rho_inf;
    double fmin, fmax, t_end, dt_out, rtol, sample_time, settle;
} sweep_args;

static int sweep_option(void *user, int id, const char *arg)
{
    sweep_args *a = user;
    switch (id) {
    case OPT_VARY:
        if (a->n_vary >= MAX_VARY) return cli_fail(CLI_USAGE, "--vary given more than %d times", MAX_VARY);
        a->vary[a->n_vary++] = arg;
        return 0;
    case OPT_CSV: a->csv = arg; return 0;
    case OPT_JOBS: return cli_parse_int("--jobs", arg, 1, 4096, &a->jobs);
    case OPT_FORMAT:
        if (strcmp(arg, "csv") && strcmp(arg, "jsonl"))
            return cli_fail(CLI_USAGE, "--format = %s: unknown (allowed: csv, jsonl)", arg);
        a->format = arg;
        return 0;
    case OPT_FREQ: return cli_parse_int("--frequencies", arg, 1, 1000, &a->frequencies);
    case OPT_BODE: a->bode = arg; return 0;
    case OPT_COUNT: return cli_parse_int("--count", arg, 1, 100, &a->count);
    case OPT_FMIN: return cli_parse_double("--fmin", arg, 1e-12, 1e18, &a->fmin);
    case OPT_FMAX: return cli_parse_double("--fmax", arg, 1e-12, 1e18, &a->fmax);
    case OPT_SIM: a->simulate = 1; return 0;
    case OPT_TORQUE: a->torque = arg; return 0;
    case OPT_TIPFORCE: a->tipforce = arg; return 0;
    case OPT_VOLTAGE: {
        const char *eq = strchr(arg, '=');
        char num[16];
        if (a->n_volt >= SWEEP_MAX_INPUTS) return cli_fail(CLI_USAGE, "--voltage given too often (allowed: one per patch)");
        if (!eq || eq == arg || (size_t)(eq - arg) >= sizeof num)
            return cli_fail(CLI_USAGE, "--voltage = %s: expected K=SPEC with K a 1-based patch number", arg);
        memcpy(num, arg, (size_t)(eq - arg));
        num[eq - arg] = '\0';
        if (cli_parse_int("--voltage patch", num, 1, PL_MAX_PATCHES, &a->volt_k[a->n_volt])) return CLI_USAGE;
        a->volt_spec[a->n_volt++] = eq + 1;
        return 0;
    }
    case OPT_TEND: return cli_parse_double("--t-end", arg, 1e-12, 1e9, &a->t_end);
    case OPT_DTOUT: return cli_parse_double("--dt-out", arg, 1e-12, 1e9, &a->dt_out);
    case OPT_RTOL: return cli_parse_double("--rtol", arg, 1e-15, 0.1, &a->rtol);
    case OPT_METHOD: a->method_given = 1; return cli_parse_method(arg, &a->method);
    case OPT_RHOINF: a->rho_inf_given = 1; return cli_parse_double("--rho-inf", arg, 0.0, 1.0, &a->rho_inf);
    case OPT_LINEAR: a->linear = 1; return 0;
    case OPT_CONTROLLER: a->ctrl = arg; return 0;
    case OPT_REFERENCE: a->ref = arg; return 0;
    case OPT_SAMPLE: return cli_parse_double("--sample-time", arg, 1e-9, 1e6, &a->sample_time);
    case OPT_PLOT_METRIC: a->plot_metric = arg; return 0;
    case OPT_PLOT_X: a->plot_x = arg; return 0;
    case OPT_PLOT_BY: a->plot_by = arg; return 0;
    case OPT_PLOT_Y: a->plot_y = arg; return 0;
    case OPT_SETTLE: return cli_parse_double("--settle-band", arg, 1e-12, 1.0, &a->settle);
    default: return cli_fail(CLI_RUNTIME, "internal error: sweep option %d", id);
    }
}

/* --bode IN:OUT: IN torque, patch:K (the spelling of bode --input; patch.K, the spelling of the
 * sweep keys, is read too) or tipforce; OUT theta, tip or strain. The input is read from the
 * left, so that the ':' of patch:K is not taken for the separator. */
static int parse_bode(const char *arg, const pl_params *p, sweep_analysis *an)
{
    const char *out = NULL;
    int k = 0, used = 0;
    if (!strncmp(arg, "torque:", 7)) an->bode_input = PL_IN_TORQUE, out = arg + 7;
    else if (!strncmp(arg, "tipforce:", 9)) an->bode_input = p->n_patches + 1, out = arg + 9;
    else if ((!strncmp(arg, "patch:", 6) || !strncmp(arg, "patch.", 6)) && sscanf(arg + 6, "%3d%n", &k, &used) == 1 &&
             arg[6] >= '1' && arg[6] <= '9' && arg[6 + used] == ':' && k >= 1 && k <= p->n_patches) {
        if (p->patch[k - 1].role == PL_PATCH_SENSOR)
            return cli_fail(CLI_USAGE, "--bode = %s: patch %d is an open-circuit sensor (role = sensor), not an input "
                            "(allowed: torque, tipforce, patch:K of an actuator or both patch)", arg, k);
        an->bode_input = k;
        out = arg + 6 + used + 1;
    } else {
        const char *colon = strchr(arg, ':');
        if (!strncmp(arg, "patch", 5) && (arg[5] == ':' || arg[5] == '.') && !strchr(arg + 6, ':'))
            return cli_fail(CLI_USAGE, "--bode = %s: no output after the input (allowed: IN:OUT, e.g. patch:1:tip)", arg);
        if (!colon) return cli_fail(CLI_USAGE, "--bode = %s: no ':' (allowed: IN:OUT, e.g. torque:tip)", arg);
        size_t n = (size_t)(colon - arg);
        if ((n == 5 && !strncmp(arg, "patch", 5)) && strchr(colon + 1, ':')) /* patch:K:OUT with a bad K */
            n = (size_t)(strchr(colon + 1, ':') - arg);
        return cli_fail(CLI_USAGE, "--bode = %s: input '%.*s' (allowed: torque, patch:1 to patch:%d, tipforce)", arg,
                        (int)(n > 40 ? 40 : n), arg, p->n_patches);
    }
    if (!strcmp(out, "theta")) an->bode_output = PL_OUT_THETA;
    else if (!strcmp(out, "tip")) an->bode_output = PL_OUT_TIP;
    else if (!strcmp(out, "strain")) an->bode_output = PL_OUT_STRAIN;
    else return cli_fail(CLI_USAGE, "--bode = %s: output '%s' (allowed: theta, tip, strain)", arg, out);
    return CLI_OK;
}

static volatile int g_stop;
static void on_sigint(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* The signals of --torque, --tipforce and --voltage, parsed once and shared by the workers. */
static int parse_signals(const sweep_args *a, const pl_params *p, pl_signal **sig, sweep_analysis *an)
{
    pl_error e = {0};
    if (pl_signal_parse(a->torque ? a->torque : "pulse:0.1,0.1", &sig[0], &e))
        return cli_fail(cli_status_code(e.status), "--torque = %s", e.message);
    an->torque = sig[0];
    if (a->tipforce && pl_signal_parse(a->tipforce, &sig[PL_MAX_PATCHES + 1], &e))
        return cli_fail(cli_status_code(e.status), "--tipforce = %s", e.message);
    an->tipforce = sig[PL_MAX_PATCHES + 1];
    for (int i = 0; i < a->n_volt; i++) {
        int k = a->volt_k[i];
        if (k > p->n_patches)
            return cli_fail(CLI_USAGE, "--voltage = %d=%s: no patch %d (allowed: 1 to %d)", k, a->volt_spec[i], k,
                            p->n_patches);
        if (sig[k]) return cli_fail(CLI_USAGE, "--voltage: patch %d given twice", k);
        if (pl_signal_parse(a->volt_spec[i], &sig[k], &e))
            return cli_fail(cli_status_code(e.status), "--voltage = %d=%s", k, e.message);
        an->voltage[k] = sig[k];
    }
    return CLI_OK;
}

/* The controller and its reference on the base parameters: a spec that fits no set fails here,
 * once, rather than in every row. */
static int check_controller(const sweep_analysis *an, const pl_params *base)
{
    pl_error e = {0};
    pl_system *s = NULL;
    pl_controller *ctrl = NULL;
    if (pl_system_build(base, &an->model, &s, &e)) return cli_report(&e);
    int rc = CLI_OK;
    if (pl_controller_parse(s, an->ctrl_spec, &ctrl, &e))
        rc = cli_fail(cli_status_code(e.status), "--controller = %s", e.message);
    else if (an->ref_spec) {
        pl_reference r;
        if (pl_reference_parse(an->ref_spec, &r, &e) || pl_controller_set_reference(ctrl, &r, &e))
            rc = cli_fail(cli_status_code(e.status), "--reference = %s", e.message);
    }
    pl_controller_free(ctrl);
    pl_system_free(s);
    return rc;
}

/* -o FILE's extension chooses the format unless --format is given. */
static int choose_format(const cli_setup *c, const char *format, sweep_format *f)
{
    const char *out = c->out, *dot = out ? strrchr(out, '.') : NULL;
    int ext = !dot ? -1 : !strcasecmp(dot, ".csv") ? SWEEP_CSV
              : (!strcasecmp(dot, ".jsonl") || !strcasecmp(dot, ".json")) ? SWEEP_JSONL : -1;
    *f = format ? (strcmp(format, "csv") ? SWEEP_JSONL : SWEEP_CSV) : ext >= 0 ? (sweep_format)ext : SWEEP_CSV;
    if (format && ext >= 0 && ext != (int)*f)
        return cli_usage(c, "-o %s: a %s name for --format %s (allowed: the extension of the format, or another)",
                         out, dot, format);
    return CLI_OK;
}

int cmd_sweep(int argc, char **argv)
{
    sweep_args a = {.count = 3, .fmin = 0.1, .fmax = 1000.0, .settle = 0.02};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, sweep_option, &a);
    if (rc) return rc;
    if (!a.n_vary == !a.csv)
        return cli_usage(&c, "%s", a.csv ? "--vary and --from-csv: give one of them"
                                         : "no parameter sets (allowed: --vary KEY=RANGE or --from-csv FILE)");
    if (!a.frequencies && !a.bode && !a.simulate)
        return cli_usage(&c, "no analysis (allowed: --frequencies K, --bode IN:OUT, --simulate)");
    if (a.fmin >= a.fmax) return cli_usage(&c, "--fmin = %g >= --fmax = %g (allowed: fmin < fmax)", a.fmin, a.fmax);
    sweep_format fmt;
    if ((rc = choose_format(&c, a.format, &fmt))) return rc;

    sweep_sets sets;
    memset(&sets, 0, sizeof sets);
    if (a.csv) {
        if ((rc = sweep_csv_load(a.csv, &sets))) return rc;
    } else {
        for (int i = 0; i < a.n_vary; i++) {
            char key[SWEEP_KEY_LEN];
            double *v;
            long n;
            if ((rc = sweep_vary_parse(a.vary[i], key, &v, &n)) || (rc = sweep_grid_add(&sets, key, v, n))) {
                sweep_sets_free(&sets);
                return rc;
            }
        }
        if ((rc = sweep_grid_expand(&sets))) {
            sweep_sets_free(&sets);
            return rc;
        }
    }
    pl_params base;
    sweep_analysis an;
    memset(&an, 0, sizeof an);
    pl_signal *sig[PL_MAX_PATCHES + 2] = {0};
    sweep_plot plot = {0};
    double *keep = NULL;
    unsigned char *keep_ok = NULL;
    if ((rc = cli_setup_params(&c, &base)) || (rc = sweep_check_patches(&sets, &base)) ||
        (rc = cli_model_build_options(&c, &an.model)))
        goto out;
    an.frequencies = a.frequencies;
    if (a.bode) {
        if ((rc = parse_bode(a.bode, &base, &an))) goto out;
        an.bode = 1;
        an.bode_count = a.count;
        an.fmin = a.fmin;
        an.fmax = a.fmax;
    }
    if (a.simulate) {
        an.simulate = 1;
        pl_sim_options_default(&an.sim);
        if (a.t_end > 0.0) an.sim.t_end = a.t_end;
        if (a.dt_out > 0.0) an.sim.dt_out = a.dt_out;
        if (a.rtol > 0.0) an.sim.rtol = a.rtol;
        if (a.method_given) an.sim.method = a.method;
        if (a.rho_inf_given) an.sim.rho_inf = a.rho_inf;
        an.sim.linear = a.linear;
        if (a.rho_inf_given && an.sim.method != PL_SIM_GENALPHA) {
            rc = cli_fail(CLI_USAGE, "--rho-inf: applies to --method genalpha only");
            goto out;
        }
        if (an.sim.method == PL_SIM_EXACT && !a.linear) {
            rc = cli_fail(CLI_USAGE, "--method exact: integrates the linearized model only (allowed with --linear)");
            goto out;
        }
        an.ctrl_spec = a.ctrl;
        an.ref_spec = a.ref;
        an.sample_time = a.sample_time;
        an.settle_band = a.settle;
        if ((rc = parse_signals(&a, &base, sig, &an))) goto out;
    }
    if (an.ctrl_spec && (rc = check_controller(&an, &base))) goto out;
    sweep_metric_names(&an);
    if (c.plot) {
        if ((rc = sweep_plot_check(&sets, &an, a.plot_metric, a.plot_x, a.plot_by, a.plot_y, &plot))) goto out;
        keep = malloc((size_t)sets.nsets * (size_t)an.nmetrics * sizeof(double));
        keep_ok = calloc((size_t)sets.nsets, 1);
        if (!keep || !keep_ok) {
            rc = cli_fail(CLI_RUNTIME, "--plot: out of memory for %ld sets", sets.nsets);
            goto out;
        }
    }
    g_stop = 0;
    an.stop = &g_stop;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    const char *local = getenv("OMPI_COMM_WORLD_LOCAL_SIZE"); /* ranks on this machine share its cores */
    if (local && atol(local) > 1) cores = cores / atol(local) > 0 ? cores / atol(local) : 1;
    sweep_run_options ro = {.threads = a.jobs ? a.jobs : cores > 0 ? (int)cores : 1, .format = fmt, .out = c.out,
                            .progress = isatty(STDERR_FILENO), .stop = &g_stop, .keep = keep,
                            .keep_ok = keep_ok};
    struct sigaction sa, old;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sigint;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old);
    long done = 0;
#ifdef PL_HAVE_MPI
    int mpi = 0;
    rc = sweep_mpi(&sets, &base, &an, &ro, &mpi);
    if (!mpi) rc = sweep_run(&sets, &base, &an, &ro, &done);
    else done = -1; /* rank 0 said what was written */
#else
    rc = sweep_run(&sets, &base, &an, &ro, &done);
#endif
    sigaction(SIGINT, &old, NULL);
    if (rc == 130 && done >= 0)
        cli_fail(130, "sweep: interrupted: %ld of %ld sets written%s%s", done, sets.nsets, c.out ? " to " : "",
                 c.out ? c.out : "");
    if (c.plot && done < 0) cli_fail(CLI_OK, "note: --plot = %s: not drawn under mpirun (draw the output)", c.plot);
    else if (c.plot && (rc == CLI_OK || rc == 130)) {
        int pc = sweep_plot_draw(&c, &sets, &an, &plot, keep, keep_ok, done);
        if (rc == CLI_OK) rc = pc;
    }
out:
    free(keep);
    free(keep_ok);
    for (int k = 0; k < PL_MAX_PATCHES + 2; k++) pl_signal_free(sig[k]);
    sweep_sets_free(&sets);
    return rc;
}
