/* piezolink simulate: nonlinear time response on SUNDIALS (ARKODE ESDIRK or CVODE), streamed as CSV. */
#define _XOPEN_SOURCE 700 /* realpath */
#include "cli.h"

#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

static void help(FILE *out)
{
    fprintf(out,
            "usage: piezolink simulate [--model amm|fem|fem-full] [--modes N | --elements N]\n"
            "         [--torque SPEC] [--voltage K=SPEC ...] [--tipforce SPEC] [--t-end T] [--dt-out DT]\n"
            "         [--rtol R] [--atol A] [--max-order Q] [--rate-scale S] [--method esdirk|bdf|adams]\n"
            "         [--linear] [--theta0 RAD] [--omega0 RAD_S]\n"
            "         [--mode-init K=TIP_M] [--tip-static F_N] [--damping-beta S] [--damping-zeta Z\n"
            "         --damping-modes N] [--controller pd:KP,KD,THETA_REF[,KSTRAIN]] [--field-points K]\n"
            "         [--summary] [--json] [-o FILE] [--plot FILE.png|.svg|.pdf] [-c FILE]\n"
            "         [--set SECTION.KEY=VALUE ...]\n"
            "Integrates M(q) q'' + g(q, q') + D q' + K q = B u from t = 0 (L-stable 4th-order ESDIRK +\n"
            "structured Newton by default; bdf: CVODE BDF, adams: non-stiff AMM only). Defaults: the\n"
            "paper's Figs. 4/5 scenario: --model amm --modes 4 (fem: 8 elements), --torque\n"
            "pulse:0.1,0.1, no voltage, --t-end 2, --dt-out 0.001, --rtol 1e-8, --atol 1e-10 (m, rad;\n"
            "rates: atol * rate-scale, 1e3 1/s), from rest, no damping. --max-order (bdf, adams only):\n"
            "BDF order <= 2 for the FEM (A-stable: its undamped high modes make orders 3-5 unstable),\n"
            "<= 5 for the AMM; Adams <= 12.\n"
            "SPEC: 0 | pulse:AMP,DURATION | step:AMP[,T0] | sine:AMP,FREQ_HZ[,PHASE_rad] |\n"
            "      chirp:AMP,F0,F1,DURATION | table:FILE.csv (rows t_s,value, piecewise linear)\n"
            "--voltage K=SPEC: voltage (V) on patch K (1-based); --tipforce: transverse force (N) at x = L.\n"
            "--mode-init K=TIP_M: initial shape = elastic mode K scaled to a tip deflection TIP_M (m);\n"
            "--tip-static F_N: initial shape = static deflection under a tip force F_N, hub pinned.\n"
            "--controller pd:...: tau += KP (THETA_REF - theta) - KD theta' - KSTRAIN root_strain.\n"
            "Output: CSV t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J,tau_Nm,\n"
            "V1_V,...,F_tip_N[,w_x..._m] to FILE (streamed, rows flushed as computed) or stdout;\n"
            "--summary / --json print peak and first extremum of the tip deflection, final theta,\n"
            "integrator counts and wall time. --plot FILE also draws the tip deflection w(L, t) (m)\n"
            "against t (s) with gnuplot (the rows computed, also after a failure), with FILE.csv and FILE.gp\n"
            "(its data and script) beside it. Exit: 0 ok, 1 integrator failure (the rows so far stay\n"
            "valid) or gnuplot missing or failing (FILE.csv and FILE.gp kept), 2 bad input,\n"
            "130 interrupted (SIGINT).\n");
}

enum {
    OPT_TORQUE = CLI_OPT_FIRST_FREE, OPT_VOLTAGE, OPT_TIPFORCE, OPT_TEND, OPT_DTOUT, OPT_RTOL, OPT_ATOL, OPT_MAXORD, OPT_RATESCALE,
    OPT_METHOD, OPT_LINEAR, OPT_THETA0, OPT_OMEGA0, OPT_MODEINIT, OPT_TIPSTATIC, OPT_DBETA, OPT_DZETA,
    OPT_DMODES, OPT_CONTROLLER, OPT_FIELD, OPT_SUMMARY, OPT_PLOT
};

static volatile int g_stop;
static void on_sigint(int sig)
{
    (void)sig;
    g_stop = 1;
}

typedef struct pd_ctrl {
    double kp, kd, ref, kstrain;
} pd_ctrl;

/* tau = KP (THETA_REF - theta) - KD theta' - KSTRAIN root_strain */
static int pd_control(double t, const double *q, const double *qdot, const double *y, double *u,
                      void *user)
{
    (void)t;
    const pd_ctrl *c = user;
    u[PL_IN_TORQUE] = c->kp * (c->ref - q[0]) - c->kd * qdot[0] - c->kstrain * y[PL_OUT_STRAIN];
    return 0;
}

typedef struct sink_ctx {
    FILE *fp;
    int nu, fp_points, write_ok, progress;
    double t_end, last_progress, L;
    /* --plot: t (s) and tip deflection (m) of every row, grown by doubling */
    int plot, n_plot, cap_plot, plot_oom;
    double *t_plot, *tip_plot;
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
    if (c->fp) {
        int bad = fprintf(c->fp, "%.15g,%.15g,%.15g,%.15g,%.15g,%.15g,%.15g", r->t, r->q[0], r->qdot[0],
                          r->y[PL_OUT_TIP], r->tip_rate, r->y[PL_OUT_STRAIN], r->energy) < 0;
        for (int j = 0; j < c->nu; j++) bad |= fprintf(c->fp, ",%.15g", r->u[j]) < 0;
        for (int k = 0; k < c->fp_points; k++) bad |= fprintf(c->fp, ",%.15g", r->field[k]) < 0;
        bad |= fputc('\n', c->fp) == EOF;
        bad |= fflush(c->fp) != 0;
        if (bad) {
            c->write_ok = 0;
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

int cmd_simulate(int argc, char **argv)
{
    static const struct option opts[] = {
        CLI_COMMON_LONG_OPTIONS,
        {"torque", required_argument, 0, OPT_TORQUE},
        {"voltage", required_argument, 0, OPT_VOLTAGE},
        {"tipforce", required_argument, 0, OPT_TIPFORCE},
        {"t-end", required_argument, 0, OPT_TEND},
        {"dt-out", required_argument, 0, OPT_DTOUT},
        {"rtol", required_argument, 0, OPT_RTOL},
        {"atol", required_argument, 0, OPT_ATOL},
        {"max-order", required_argument, 0, OPT_MAXORD},
        {"rate-scale", required_argument, 0, OPT_RATESCALE},
        {"method", required_argument, 0, OPT_METHOD},
        {"linear", no_argument, 0, OPT_LINEAR},
        {"theta0", required_argument, 0, OPT_THETA0},
        {"omega0", required_argument, 0, OPT_OMEGA0},
        {"mode-init", required_argument, 0, OPT_MODEINIT},
        {"tip-static", required_argument, 0, OPT_TIPSTATIC},
        {"damping-beta", required_argument, 0, OPT_DBETA},
        {"damping-zeta", required_argument, 0, OPT_DZETA},
        {"damping-modes", required_argument, 0, OPT_DMODES},
        {"controller", required_argument, 0, OPT_CONTROLLER},
        {"field-points", required_argument, 0, OPT_FIELD},
        {"summary", no_argument, 0, OPT_SUMMARY},
        {"output", required_argument, 0, 'o'},
        {"plot", required_argument, 0, OPT_PLOT},
        {0, 0, 0, 0}};
    cli_setup c;
    cli_setup_init(&c, PL_MODEL_AMM, 4);
    pl_sim_options o;
    pl_sim_options_default(&o);
    const char *torque = "pulse:0.1,0.1", *tipforce = NULL, *out_path = NULL, *plot = NULL;
    const char *volt_spec[MAX_INPUTS] = {0};
    int volt_k[MAX_INPUTS], n_volt = 0, summary = 0, have_ctrl = 0, mode_k = 0, have_static = 0;
    double theta0 = 0.0, omega0 = 0.0, mode_amp = 0.0, tip_static = 0.0, dbeta = 0.0, dzeta = 0.0;
    int dmodes = 0;
    pd_ctrl pd = {0, 0, 0, 0};
    int opt;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "c:ho:", opts, NULL)) != -1) {
        int r = cli_setup_option(&c, opt, optarg);
        if (r < 0) return CLI_USAGE;
        if (r > 0) continue;
        const char *rest;
        double v[4];
        int nv = 0;
        switch (opt) {
        case 'h': help(stdout); return CLI_OK;
        case 'o': out_path = optarg; break;
        case OPT_TORQUE: torque = optarg; break;
        case OPT_TIPFORCE: tipforce = optarg; break;
        case OPT_VOLTAGE:
            if (n_volt >= MAX_INPUTS) return cli_fail(CLI_USAGE, "--voltage given too often (allowed: one per patch)");
            if (parse_indexed("--voltage", optarg, &volt_k[n_volt], &rest)) return CLI_USAGE;
            volt_spec[n_volt++] = rest;
            break;
        case OPT_TEND: if (cli_parse_double("--t-end", optarg, 1e-12, 1e9, &o.t_end)) return CLI_USAGE; break;
        case OPT_DTOUT: if (cli_parse_double("--dt-out", optarg, 1e-12, 1e9, &o.dt_out)) return CLI_USAGE; break;
        case OPT_MAXORD: if (cli_parse_int("--max-order", optarg, 1, 12, &o.max_order)) return CLI_USAGE; break;
        case OPT_RATESCALE: if (cli_parse_double("--rate-scale", optarg, 1e-12, 1e12, &o.rate_scale)) return CLI_USAGE; break;
        case OPT_RTOL: if (cli_parse_double("--rtol", optarg, 1e-15, 0.1, &o.rtol)) return CLI_USAGE; break;
        case OPT_ATOL: if (cli_parse_double("--atol", optarg, 1e-30, 1.0, &o.atol)) return CLI_USAGE; break;
        case OPT_METHOD:
            if (!strcmp(optarg, "bdf")) o.method = PL_SIM_BDF;
            else if (!strcmp(optarg, "adams")) o.method = PL_SIM_ADAMS;
            else if (!strcmp(optarg, "esdirk")) o.method = PL_SIM_ESDIRK;
            else return cli_fail(CLI_USAGE, "--method = %s: unknown (allowed: esdirk, bdf, adams)", optarg);
            break;
        case OPT_LINEAR: o.linear = 1; break;
        case OPT_THETA0: if (cli_parse_double("--theta0", optarg, -1e6, 1e6, &theta0)) return CLI_USAGE; break;
        case OPT_OMEGA0: if (cli_parse_double("--omega0", optarg, -1e6, 1e6, &omega0)) return CLI_USAGE; break;
        case OPT_MODEINIT:
            if (parse_indexed("--mode-init", optarg, &mode_k, &rest)) return CLI_USAGE;
            if (cli_parse_double("--mode-init amplitude", rest, -1e3, 1e3, &mode_amp)) return CLI_USAGE;
            break;
        case OPT_TIPSTATIC:
            if (cli_parse_double("--tip-static", optarg, -1e9, 1e9, &tip_static)) return CLI_USAGE;
            have_static = 1;
            break;
        case OPT_DBETA: if (cli_parse_double("--damping-beta", optarg, 0.0, 1e6, &dbeta)) return CLI_USAGE; break;
        case OPT_DZETA: if (cli_parse_double("--damping-zeta", optarg, 0.0, 1e6, &dzeta)) return CLI_USAGE; break;
        case OPT_DMODES: if (cli_parse_int("--damping-modes", optarg, 0, 1000000, &dmodes)) return CLI_USAGE; break;
        case OPT_CONTROLLER:
            if (strncmp(optarg, "pd:", 3) != 0)
                return cli_fail(CLI_USAGE, "--controller = %s: unknown (allowed: pd:KP,KD,THETA_REF[,KSTRAIN])", optarg);
            if (cli_parse_list("--controller", optarg + 3, -1e12, 1e12, v, 4, &nv)) return CLI_USAGE;
            if (nv < 3)
                return cli_fail(CLI_USAGE, "--controller = %s: needs KP,KD,THETA_REF (allowed: pd:KP,KD,THETA_REF[,KSTRAIN])", optarg);
            pd.kp = v[0], pd.kd = v[1], pd.ref = v[2], pd.kstrain = nv > 3 ? v[3] : 0.0;
            have_ctrl = 1;
            break;
        case OPT_FIELD: if (cli_parse_int("--field-points", optarg, 0, 10000, &o.field_points)) return CLI_USAGE; break;
        case OPT_SUMMARY: summary = 1; break;
        case OPT_PLOT:
            if (cli_check_plot_path(optarg)) return CLI_USAGE;
            plot = optarg;
            break;
        default: help(stderr); return CLI_USAGE;
        }
    }
    if (optind < argc) return cli_fail(CLI_USAGE, "simulate: unexpected argument '%s'", argv[optind]);
    if (c.model.kind == PL_MODEL_PDE)
        return cli_fail(CLI_USAGE, "--model = pde: the exact PDE is frequency-domain only (allowed: amm, fem, fem-full)");
    if (c.model.kind != PL_MODEL_AMM && !c.elements_given) c.model.size = 8;
    if (mode_k && have_static) return cli_fail(CLI_USAGE, "--mode-init and --tip-static: give one initial shape");
    if (cli_check_plot_clash(plot, out_path)) return CLI_USAGE;

    pl_params p;
    int rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    c.model.damping.beta = dbeta;
    c.model.damping.zeta = dzeta;
    c.model.damping.n_modes = dmodes;
    pl_system *s = NULL;
    rc = cli_setup_system(&c, &p, &s);
    if (rc) return rc;
    pl_error e = {0};
    int nu = pl_system_ninputs(s), nq = pl_system_ndof(s);
    pl_signal *sig[MAX_INPUTS] = {0};
    double *q0 = calloc((size_t)nq, sizeof(double)), *qd0 = calloc((size_t)nq, sizeof(double));
    double *ub = calloc((size_t)nu, sizeof(double));
    FILE *fp = NULL;
    int code = CLI_OK;
    if (!q0 || !qd0 || !ub) {
        code = cli_fail(CLI_RUNTIME, "out of memory");
        goto out;
    }
    if (pl_signal_parse(torque, &sig[PL_IN_TORQUE], &e)) {
        code = cli_fail(cli_status_code(e.status), "--torque = %s", e.message);
        goto out;
    }
    if (tipforce && pl_signal_parse(tipforce, &sig[pl_system_input_tipforce(s)], &e)) {
        code = cli_fail(cli_status_code(e.status), "--tipforce = %s", e.message);
        goto out;
    }
    for (int i = 0; i < n_volt; i++) {
        int k = volt_k[i];
        if (k > p.n_patches) {
            code = cli_fail(CLI_USAGE, "--voltage = %d=%s: no patch %d (allowed: 1 to %d)", k, volt_spec[i], k, p.n_patches);
            goto out;
        }
        if (sig[k]) {
            code = cli_fail(CLI_USAGE, "--voltage: patch %d given twice", k);
            goto out;
        }
        if (pl_signal_parse(volt_spec[i], &sig[k], &e)) {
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
        for (int i = 0; i < nq; i++) q0[i] = mode_amp / y[PL_OUT_TIP] * shape[i];
        pl_mode_result_free(&mr);
    }
    if (have_static) {
        ub[pl_system_input_tipforce(s)] = tip_static;
        if (pl_sim_static_deflection(s, ub, q0, &e)) {
            code = cli_report(&e);
            goto out;
        }
    }
    q0[0] += theta0;
    qd0[0] = omega0;
    o.q0 = q0;
    o.qdot0 = qd0;
    o.inputs = (const pl_signal *const *)sig;
    if (have_ctrl) {
        o.controller = pd_control;
        o.controller_user = &pd;
    }
    g_stop = 0;
    o.stop = &g_stop;

    /* The CSV streams: to the final path directly (a failed run keeps its valid rows). */
    int csv = out_path != NULL || (!summary && !c.json);
    if (out_path && strcmp(out_path, "-") != 0) {
        fp = fopen(out_path, "w");
        if (!fp) {
            code = cli_fail(CLI_USAGE, "-o %s: cannot write", out_path);
            goto out;
        }
    } else if (csv) {
        fp = stdout;
    }
    if (fp) {
        fprintf(fp, "t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J");
        for (int j = 0; j < nu; j++) {
            const char *unit = pl_system_input_unit(s, j);
            fprintf(fp, ",%s_%s", pl_system_input_name(s, j),
                    !strcmp(unit, "N m") ? "Nm" : unit);
        }
        for (int k = 0; k < o.field_points; k++)
            fprintf(fp, ",w_x%.3f_m", o.field_points > 1 ? p.length * k / (o.field_points - 1) : p.length);
        fputc('\n', fp);
        fflush(fp);
    }
    sink_ctx sc = {fp, nu, o.field_points, 1, isatty(STDERR_FILENO), o.t_end, -1.0, p.length,
                   plot != NULL, 0, 0, 0, NULL, NULL};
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
        if (fclose(fp) != 0) sc.write_ok = 0;
        fp = NULL;
    }
    if (!sc.write_ok) {
        code = cli_fail(CLI_RUNTIME, "%s: write failed", out_path ? out_path : "standard output");
        free(sc.t_plot);
        free(sc.tip_plot);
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
            if (pl_plot_xy(&ps, 1, &po, plot, &pe)) pc = cli_report(&pe);
        }
        if (code == CLI_OK) code = pc;
    }
    free(sc.t_plot);
    free(sc.tip_plot);
out:
    if (fp && fp != stdout) fclose(fp);
    for (int j = 0; j < MAX_INPUTS; j++) pl_signal_free(sig[j]);
    free(q0);
    free(qd0);
    free(ub);
    pl_system_free(s);
    return code;
}
