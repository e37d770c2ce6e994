/* piezolink design lqr|kalman|lqg: a regulator gain, a Kalman filter or an LQG controller for
 * the model linearized at rest, from weights and noise intensities on named signals and inputs
 * (the library's pl_lqr, pl_kalman, pl_lqg; pl_c2d for --sample-time), written as files that
 * `simulate --controller state-feedback:FILE` and `lti:FILE` read. */
#include "design_io.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { OPT_WEIGHT = CLI_OPT_FIRST_FREE, OPT_INPUT_WEIGHT, OPT_PNOISE, OPT_MNOISE, OPT_TS };

/* What each command takes */
enum { USE_LQR = 1, USE_KALMAN = 2 };

#define DESIGN_SHARED_HEAD                                                                          \
    {.shared = CLI_OPT_CONFIG}, {.shared = CLI_OPT_SET}, {.shared = CLI_OPT_MODEL},                 \
        {.shared = CLI_OPT_MODES}, {.shared = CLI_OPT_ELEMENTS}, {.shared = CLI_OPT_MAGNETIC}
#define DESIGN_SHARED_TAIL                                                                          \
    CLI_DAMPING_ROWS,                                                                              \
        {.shared = CLI_OPT_JSON, .help = "the report (poles) as JSON on stdout, numbers with %.17g"}, \
        {.shared = CLI_OPT_DRY_RUN}, {.shared = CLI_OPT_HELP}

#define OPTION_WEIGHT                                                                              \
    {.name = "weight", .id = OPT_WEIGHT, .metavar = "NAME=W", .deflt = "required",                  \
     .help = "adds W y^2 to the cost for the signal NAME: an output (theta, tip, strain, ...), its " \
             "rate NAME_dot, or a state of export's state_names (q1, v3_dot, ...), which weights "  \
             "that state; W > 0 in 1/(unit of NAME)^2; repeatable, each name once"}
#define OPTION_INPUT_WEIGHT                                                                        \
    {.name = "input-weight", .id = OPT_INPUT_WEIGHT, .metavar = "INPUT=R", .deflt = "required",     \
     .help = "adds R u^2 for the input INPUT (tau, V1 .. Vp, F_tip); R > 0 in 1/(unit of INPUT)^2; " \
             "repeatable; inputs without one are not used (their rows of K are zero)"}
#define OPTION_PNOISE                                                                              \
    {.name = "process-noise", .id = OPT_PNOISE, .metavar = "INPUT=Q", .deflt = "required",          \
     .help = "white noise of intensity Q entering like the input INPUT (through its column of B); " \
             "Q > 0 in (unit of INPUT)^2 s (in discrete time the variance of a held sample); "      \
             "repeatable"}
#define OPTION_MNOISE                                                                              \
    {.name = "measurement-noise", .id = OPT_MNOISE, .metavar = "SIGNAL=R", .deflt = "required",     \
     .help = "measures SIGNAL (an output, its rate NAME_dot or a state, as for --weight) with white " \
             "noise of intensity R > 0 in (unit of SIGNAL)^2 s (discrete time: its variance); "     \
             "repeatable, in the order of the filter's inputs"}
#define OPTION_TS                                                                                  \
    {.name = "sample-time", .id = OPT_TS, .metavar = "T", .deflt = "0", .unit = "s",                \
     .help = "design in discrete time on the zero-order-hold model x[k+1] = Ad x[k] + Bd u[k] "     \
             "(the weights per sample); 0: continuous time"}

static const cli_option lqr_options[] = {
    DESIGN_SHARED_HEAD,
    OPTION_WEIGHT,
    OPTION_INPUT_WEIGHT,
    OPTION_TS,
    {.shared = CLI_OPT_OUTPUT, .deflt = "required",
     .help = "the gain K: FILE.mat (variable K, cell arrays state_names and input_names), FILE.json "
             "({\"K\": rows, \"state_names\", \"input_names\"}) or FILE.csv (header input,<state "
             "names>, one row per input)"},
    DESIGN_SHARED_TAIL,
    {0},
};

static const cli_option kalman_options[] = {
    DESIGN_SHARED_HEAD,
    OPTION_PNOISE,
    OPTION_MNOISE,
    OPTION_TS,
    {.shared = CLI_OPT_OUTPUT, .deflt = "required",
     .help = "the gain L: FILE.mat or FILE.json with L (states x measurements), state_names, "
             "output_names (the measured signals) and Ts"},
    DESIGN_SHARED_TAIL,
    {0},
};

static const cli_option lqg_options[] = {
    DESIGN_SHARED_HEAD,
    OPTION_WEIGHT,
    OPTION_INPUT_WEIGHT,
    OPTION_PNOISE,
    OPTION_MNOISE,
    OPTION_TS,
    {.shared = CLI_OPT_OUTPUT, .deflt = "required",
     .help = "the controller for lti:FILE: FILE.mat or FILE.json with Ac, Bc, Cc, Dc, Ts, inputs "
             "(the measured signals), outputs (the weighted inputs) and state_names (xhat_<state>)"},
    DESIGN_SHARED_TAIL,
    {0},
};

#define DESIGN_NOTES_TAIL                                                                          \
    "Defaults: the AMM with 10 modes, the FEM with 16 elements (as in every command). A problem\n" \
    "without a stabilizing solution (an unstable or marginal mode, such as the rigid rotation, that\n" \
    "no weighted input reaches, or that no weight or measurement sees) is refused with the mode and\n" \
    "the state that moves most in it.\n"                                                            \
    "Exit status: 0 ok, 1 a numerical failure, 2 bad input, a refused problem or an output that\n"  \
    "cannot be written (one line; no partial file).\n"

static const cli_spec lqr_spec = {
    .name = "design lqr",
    .synopsis = "--weight NAME=W ... --input-weight INPUT=R ... -o K.mat|K.json|K.csv [OPTIONS]",
    .about = "Linear quadratic regulator u = -K x on the state x = [q; q'] of the model linearized at\n"
             "rest: K minimizes the integral of x'Qx + u'Ru (with --sample-time, the sum over the\n"
             "samples), Q = sum of W c'c over the weighted signals (c the signal's row on x: an output's\n"
             "row of C, on the q' part for a rate, a unit row for a state), R = diag of the input\n"
             "weights. The Riccati equation is solved by SLICOT SB02OD (pl_lqr). K has one row per input\n"
             "of the model and one column per state, in the order of export's input_names and\n"
             "state_names; the rows of inputs without a weight are zero. Prints the closed-loop poles,\n"
             "eig(A - B K) sorted by modulus, in rad/s and Hz with their damping ratios.\n",
    .notes = "Use: piezolink simulate --controller state-feedback:K.mat (the same model options).\n" DESIGN_NOTES_TAIL,
    .models = CLI_FINITE,
    .models_why = "the exact PDE has no state space",
    .default_model = PL_MODEL_AMM,
    .options = lqr_options,
};

static const cli_spec kalman_spec = {
    .name = "design kalman",
    .synopsis = "--process-noise INPUT=Q ... --measurement-noise SIGNAL=R ... -o L.mat|L.json [OPTIONS]",
    .about = "Steady-state Kalman filter of the model linearized at rest, x' = A x + B u + G w,\n"
             "y = C x + v: G holds the columns of B of the process-noise inputs, E[w w'] = diag of their\n"
             "intensities, C the rows of the measured signals, E[v v'] = diag of theirs. The estimator\n"
             "is x^' = A x^ + B u + L (y - C x^) (with --sample-time the one-step predictor x^[k+1] =\n"
             "Ad x^[k] + Bd u[k] + L (y[k] - C x^[k])); the dual Riccati equation is solved by SLICOT\n"
             "SB02OD (pl_kalman). Prints the estimator poles, eig(A - L C).\n",
    .notes = DESIGN_NOTES_TAIL,
    .models = CLI_FINITE,
    .models_why = "the exact PDE has no state space",
    .default_model = PL_MODEL_AMM,
    .options = kalman_options,
};

static const cli_spec lqg_spec = {
    .name = "design lqg",
    .synopsis = "--weight NAME=W ... --input-weight INPUT=R ... --process-noise INPUT=Q ...\n"
                "       --measurement-noise SIGNAL=R ... -o C.mat|C.json [OPTIONS]",
    .about = "LQG controller: the regulator of design lqr on the estimate of the Kalman filter of design\n"
             "kalman, as one linear controller from the measured signals y to the weighted inputs u\n"
             "(pl_lqg): xc' = Ac xc + Bc y (with --sample-time: xc[k+1] = Ac xc[k] + Bc y[k]), u = Cc xc,\n"
             "Ac = A - B K - L C, Bc = L, Cc = -K, Dc = 0, xc the estimate of x. Prints the regulator\n"
             "poles eig(A - B K) and the estimator poles eig(A - L C): together those of the loop.\n",
    .notes = "Use: piezolink simulate --controller lti:C.mat (the same model options).\n" DESIGN_NOTES_TAIL,
    .models = CLI_FINITE,
    .models_why = "the exact PDE has no state space",
    .default_model = PL_MODEL_AMM,
    .options = lqg_options,
};

/* ---- option values ----------------------------------------------------------------------- */

#define MAX_TERMS 256

typedef struct term {
    const char *arg; /* as given: "tip=1e4" */
    char name[CLI_SIGNAL_LEN];
    double value;
} term;

typedef struct term_list {
    const char *option, *what; /* "--weight", "W" */
    term t[MAX_TERMS];
    int n;
} term_list;

typedef struct design_args {
    term_list w, r, qn, rn;
    double Ts;
} design_args;

static int add_term(term_list *l, const char *arg)
{
    term t = {.arg = arg};
    if (cli_parse_assignment(l->option, arg, l->what, t.name, sizeof t.name, &t.value)) return CLI_USAGE;
    for (int i = 0; i < l->n; i++)
        if (!strcmp(l->t[i].name, t.name))
            return cli_fail(CLI_USAGE, "%s %s: '%s' is given twice (%s %s before; allowed: each name once)", l->option,
                            arg, t.name, l->option, l->t[i].arg);
    if (l->n >= MAX_TERMS) return cli_fail(CLI_USAGE, "%s given more than %d times", l->option, MAX_TERMS);
    l->t[l->n++] = t;
    return CLI_OK;
}

static int design_option(void *user, int id, const char *arg)
{
    design_args *a = user;
    switch (id) {
    case OPT_WEIGHT: return add_term(&a->w, arg);
    case OPT_INPUT_WEIGHT: return add_term(&a->r, arg);
    case OPT_PNOISE: return add_term(&a->qn, arg);
    case OPT_MNOISE: return add_term(&a->rn, arg);
    case OPT_TS: return cli_parse_double("--sample-time", arg, 0.0, 1e6, &a->Ts);
    default: return cli_fail(CLI_RUNTIME, "internal error: design option %d", id);
    }
}

/* ---- the problem ------------------------------------------------------------------------- */

typedef struct problem {
    int n;
    double *A;              /* A, or Ad with a sample time */
    double *Bd;             /* the discrete B of every input (NULL in continuous time) */
    int mw, *win;           /* the weighted inputs (regulator) */
    double *Bw, *Q, *R;
    int mg, *gin;           /* the process-noise inputs (filter) */
    double *G, *Qn;
    int pm;                 /* the measured signals */
    double *Cm, *Rn;
    const char **meas, **drive; /* their names; the weighted inputs' names */
} problem;

static void problem_free(problem *pb)
{
    free(pb->A);
    free(pb->Bd);
    free(pb->win);
    free(pb->Bw);
    free(pb->Q);
    free(pb->R);
    free(pb->gin);
    free(pb->G);
    free(pb->Qn);
    free(pb->Cm);
    free(pb->Rn);
    free(pb->meas);
    free(pb->drive);
    memset(pb, 0, sizeof *pb);
}

static double *dalloc(size_t count) { return calloc(count ? count : 1, sizeof(double)); }

/* The input columns of `l` (of B, or Bd) with their indices, checked against the model. */
static int input_columns(const cli_setup *c, const cli_plant *pl, const term_list *l, const double *B, int **idx,
                         double **cols, double **diag)
{
    int n = pl->n, k = l->n;
    *idx = calloc((size_t)k, sizeof **idx);
    *cols = dalloc((size_t)n * (size_t)k);
    *diag = dalloc((size_t)k * (size_t)k);
    if (!*idx || !*cols || !*diag) return cli_fail(CLI_RUNTIME, "out of memory");
    for (int i = 0; i < k; i++) {
        int j = cli_plant_input(c, pl, l->option, l->t[i].arg, l->t[i].name);
        if (j < 0) return CLI_USAGE;
        (*idx)[i] = j;
        memcpy(*cols + (size_t)n * (size_t)i, B + (size_t)n * (size_t)j, sizeof(double) * (size_t)n);
        (*diag)[(size_t)i * (size_t)k + (size_t)i] = l->t[i].value;
    }
    return CLI_OK;
}

static int build_problem(const cli_setup *c, const cli_plant *pl, const design_args *a, unsigned use, problem *pb)
{
    int n = pl->n, m = pl->m, rc;
    memset(pb, 0, sizeof *pb);
    pb->n = n;
    pb->A = dalloc((size_t)n * (size_t)n);
    double *row = dalloc((size_t)n);
    if (!pb->A || !row) {
        free(row);
        return cli_fail(CLI_RUNTIME, "out of memory");
    }
    const double *B = pl->B;
    if (a->Ts > 0.0) { /* zero-order hold over the sample time */
        pb->Bd = dalloc((size_t)n * (size_t)m);
        pl_error e = {0};
        if (!pb->Bd) rc = cli_fail(CLI_RUNTIME, "out of memory");
        else rc = pl_c2d(n, m, pl->A, pl->B, a->Ts, pb->A, pb->Bd, &e) ? cli_report_design(c, pl, &e) : CLI_OK;
        if (rc) {
            free(row);
            return rc;
        }
        B = pb->Bd;
    } else {
        memcpy(pb->A, pl->A, sizeof(double) * (size_t)n * (size_t)n);
    }
    if (use & USE_LQR) {
        pb->mw = a->r.n;
        pb->Q = dalloc((size_t)n * (size_t)n);
        pb->drive = calloc((size_t)pb->mw, sizeof *pb->drive);
        if (!pb->Q || !pb->drive) rc = cli_fail(CLI_RUNTIME, "out of memory");
        else rc = input_columns(c, pl, &a->r, B, &pb->win, &pb->Bw, &pb->R);
        for (int i = 0; !rc && i < pb->mw; i++) {
            pb->drive[i] = pl_system_input_name(pl->s, pb->win[i]);
            for (int k = 0; k < i; k++)
                if (pb->win[k] == pb->win[i])
                    rc = cli_usage(c, "--input-weight %s: the input is weighted twice", a->r.t[i].arg);
        }
        /* Q = sum of W c'c: exactly symmetric (each entry a product of the same factors) */
        for (int t = 0; !rc && t < a->w.n; t++) {
            rc = cli_plant_signal(c, pl, "--weight", a->w.t[t].arg, a->w.t[t].name, row);
            for (int j = 0; !rc && j < n; j++)
                for (int i = 0; i < n; i++) pb->Q[(size_t)i + (size_t)n * (size_t)j] += a->w.t[t].value * row[i] * row[j];
        }
        if (rc) {
            free(row);
            return rc;
        }
    }
    if (use & USE_KALMAN) {
        pb->mg = a->qn.n;
        pb->pm = a->rn.n;
        rc = input_columns(c, pl, &a->qn, B, &pb->gin, &pb->G, &pb->Qn);
        pb->Cm = dalloc((size_t)pb->pm * (size_t)n);
        pb->Rn = dalloc((size_t)pb->pm * (size_t)pb->pm);
        pb->meas = calloc((size_t)pb->pm, sizeof *pb->meas);
        if (!rc && (!pb->Cm || !pb->Rn || !pb->meas)) rc = cli_fail(CLI_RUNTIME, "out of memory");
        for (int k = 0; !rc && k < pb->pm; k++) {
            rc = cli_plant_signal(c, pl, "--measurement-noise", a->rn.t[k].arg, a->rn.t[k].name, row);
            for (int j = 0; !rc && j < n; j++) pb->Cm[(size_t)k + (size_t)pb->pm * (size_t)j] = row[j];
            pb->Rn[(size_t)k * (size_t)pb->pm + (size_t)k] = a->rn.t[k].value;
            pb->meas[k] = a->rn.t[k].name;
        }
        if (rc) {
            free(row);
            return rc;
        }
    }
    free(row);
    return CLI_OK;
}

/* ---- reports ----------------------------------------------------------------------------- */

static const char *size_word(const cli_setup *c) { return c->model.kind == PL_MODEL_AMM ? "modes" : "elements"; }

static void print_terms(const char *label, const term_list *l)
{
    printf("# %s:", label);
    for (int i = 0; i < l->n; i++) printf("%s %s = %.12g", i ? "," : "", l->t[i].name, l->t[i].value);
    printf("\n");
}

static cJSON *json_terms(const term_list *l, const char *key)
{
    cJSON *arr = cJSON_CreateArray();
    for (int i = 0; arr && i < l->n; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "name", l->t[i].name);
        cli_json_add_number(o, key, l->t[i].value);
        cJSON_AddItemToArray(arr, o);
    }
    return arr;
}

/* The weights (regulator) and noise intensities (filter) of the command, as JSON members of doc
 * or, doc NULL, as "# ..." lines. */
static void report_terms(const design_args *a, unsigned use, cJSON *doc)
{
    const struct {
        unsigned use;
        const term_list *l;
        const char *key, *value, *label;
    } rows[] = {
        {USE_LQR, &a->w, "weights", "weight", "state weights Q"},
        {USE_LQR, &a->r, "input_weights", "weight", "input weights R"},
        {USE_KALMAN, &a->qn, "process_noise", "intensity", "process noise"},
        {USE_KALMAN, &a->rn, "measurement_noise", "intensity", "measurement noise"},
    };
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        if (!(use & rows[i].use)) continue;
        if (doc) cJSON_AddItemToObject(doc, rows[i].key, json_terms(rows[i].l, rows[i].value));
        else print_terms(rows[i].label, rows[i].l);
    }
}

static cJSON *json_head(const cli_setup *c, const cli_plant *pl, const design_args *a, const char *path)
{
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "command", c->spec->name);
    cJSON_AddStringToObject(doc, "model", cli_model_name(c->model.kind));
    cJSON_AddNumberToObject(doc, size_word(c), c->model.size);
    cJSON_AddNumberToObject(doc, "states", pl->n);
    cli_json_add_number(doc, "sample_time", a->Ts);
    cJSON_AddStringToObject(doc, "file", path);
    return doc;
}

static void text_head(const cli_setup *c, const cli_plant *pl, const design_args *a)
{
    printf("# %s: model %s (%d %s), %d states x = [q; q'], ", c->spec->name, cli_model_name(c->model.kind),
           c->model.size, size_word(c), pl->n);
    if (a->Ts > 0.0) printf("discrete time, sample time %.12g s (zero-order hold)\n", a->Ts);
    else printf("continuous time\n");
}

/* The inputs without a weight (their rows of K zero), on one line. */
static void unused_inputs(const cli_plant *pl, const problem *pb, cJSON *doc)
{
    cJSON *arr = doc ? cJSON_AddArrayToObject(doc, "unused_inputs") : NULL;
    int any = 0;
    for (int j = 0; j < pl->m; j++) {
        int used = 0;
        for (int i = 0; i < pb->mw; i++) used |= pb->win[i] == j;
        if (used) continue;
        if (arr) cJSON_AddItemToArray(arr, cJSON_CreateString(pl_system_input_name(pl->s, j)));
        else printf("%s %s", any ? "," : "# inputs not used (rows of K zero):", pl_system_input_name(pl->s, j));
        any = 1;
    }
    if (!doc && any) printf("\n");
}

/* "a, b, c" (cut to len bytes). */
static const char *join(char *buf, size_t len, const char *const *names, int n)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < n && used < len; i++)
        used += (size_t)snprintf(buf + used, len - used, "%s%s", i ? ", " : "", names[i]);
    return buf;
}

/* ---- files ------------------------------------------------------------------------------- */

/* K as CSV: "input,<state names>" and one "<input>,<gains>" row per input (%.17g). */
static void write_gain_csv(pl_outfile *f, const cli_plant *pl, const double *K)
{
    FILE *out = pl_outfile_stream(f);
    fprintf(out, "input");
    for (int j = 0; j < pl->n; j++) fprintf(out, ",%s", pl->state[j]);
    fprintf(out, "\n");
    for (int i = 0; i < pl->m; i++) {
        fprintf(out, "%s", pl_system_input_name(pl->s, i));
        for (int j = 0; j < pl->n; j++) fprintf(out, ",%.17g", K[(size_t)i + (size_t)pl->m * (size_t)j] + 0.0);
        fprintf(out, "\n");
    }
}

/* Name lists for the files: the plant's state and input names as pointers. */
typedef struct name_lists {
    const char **state, **input, **xhat;
    char (*xbuf)[PL_NAME_LEN];
} name_lists;

static int names_make(const cli_plant *pl, name_lists *nl)
{
    nl->state = calloc((size_t)pl->n, sizeof *nl->state);
    nl->xhat = calloc((size_t)pl->n, sizeof *nl->xhat);
    nl->input = calloc((size_t)pl->m, sizeof *nl->input);
    nl->xbuf = calloc((size_t)pl->n, sizeof *nl->xbuf);
    if (!nl->state || !nl->xhat || !nl->input || !nl->xbuf) return cli_fail(CLI_RUNTIME, "out of memory");
    for (int j = 0; j < pl->n; j++) {
        nl->state[j] = pl->state[j];
        /* the estimate of state j: xhat_<name> (a controller state name has at most 15 characters) */
        if (strlen(pl->state[j]) + 5 < PL_NAME_LEN) snprintf(nl->xbuf[j], PL_NAME_LEN, "xhat_%s", pl->state[j]);
        else snprintf(nl->xbuf[j], PL_NAME_LEN, "xhat%d", j + 1);
        nl->xhat[j] = nl->xbuf[j];
    }
    for (int i = 0; i < pl->m; i++) nl->input[i] = pl_system_input_name(pl->s, i);
    return CLI_OK;
}

static void names_free(name_lists *nl)
{
    free(nl->state);
    free(nl->input);
    free(nl->xhat);
    free(nl->xbuf);
}

/* ---- the commands ------------------------------------------------------------------------ */

typedef struct run {
    cli_setup c;
    design_args a;
    cli_plant pl;
    problem pb;
    pl_system *s;
    pl_outfile *f;
    cli_file_format fmt;
    name_lists nl;
} run;

static void run_free(run *r)
{
    pl_outfile_abort(r->f); /* NULL after a commit */
    problem_free(&r->pb);
    cli_plant_free(&r->pl);
    names_free(&r->nl);
    pl_system_free(r->s);
}

/* The full FEM keeps its electrical coordinates, whose modes lie above 1e9 Hz: ||A||_1 reaches
 * 1e21, so eps ||A|| is far above the mechanical poles and the dense rank tests of
 * stabilizability and detectability cannot tell the rigid mode from any other. */
static int refuse_full_fem(const cli_setup *c, const cli_plant *pl)
{
    if (c->model.kind != PL_MODEL_FEM_FULL) return CLI_OK;
    double norm = 0.0;
    for (int j = 0; j < pl->n; j++) {
        double col = 0.0;
        for (int i = 0; i < pl->n; i++) col += fabs(pl->A[(size_t)i + (size_t)pl->n * (size_t)j]);
        norm = col > norm ? col : norm;
    }
    return cli_usage(c, "--model fem-full: refused: its electrical modes (above 1e9 Hz, ||A||_1 = %.3g) leave the "
                        "rank tests of the design no precision (allowed: --model fem, the same mechanics with the "
                        "electrical coordinates condensed, or --model amm)",
                     norm);
}

/* A failed solve; on an undamped model a numerical failure says to add damping: its flexible
 * modes sit on the imaginary axis, where the Riccati solution loses its precision. */
static int solve_failed(const cli_setup *c, const cli_plant *pl, pl_error *e)
{
    const pl_damping *d = &c->model.damping;
    if (e->status == PL_E_NUMERIC && d->beta == 0.0 && d->zeta == 0.0) {
        size_t len = strlen(e->message);
        snprintf(e->message + len, sizeof e->message - len, "; the model is undamped: give it damping "
                                                            "(--damping-beta 1e-5, or --damping-zeta with --damping-modes)");
    }
    return cli_report_design(c, pl, e);
}

/* Arguments, model, plant, problem and the opened output: everything before the solve. */
static int prepare(run *r, const cli_spec *spec, unsigned use, unsigned formats, const char *what, int argc,
                   char **argv)
{
    design_args *a = &r->a;
    a->w.option = "--weight", a->w.what = "W";
    a->r.option = "--input-weight", a->r.what = "R";
    a->qn.option = "--process-noise", a->qn.what = "Q";
    a->rn.option = "--measurement-noise", a->rn.what = "R";
    cli_setup *c = &r->c;
    int rc = cli_parse(spec, c, argc, argv, design_option, a);
    if (rc) return rc;
    if ((use & USE_LQR) && a->w.n == 0)
        return cli_usage(c, "no --weight given (allowed: --weight NAME=W on an output or a state, repeatable)");
    if ((use & USE_LQR) && a->r.n == 0)
        return cli_usage(c, "no --input-weight given (allowed: --input-weight INPUT=R on the inputs to use)");
    if ((use & USE_KALMAN) && a->qn.n == 0)
        return cli_usage(c, "no --process-noise given (allowed: --process-noise INPUT=Q, repeatable)");
    if ((use & USE_KALMAN) && a->rn.n == 0)
        return cli_usage(c, "no --measurement-noise given (allowed: --measurement-noise SIGNAL=R, repeatable)");
    if (!c->out) return cli_usage(c, "-o FILE is required");
    if ((rc = cli_file_format_of(c, c->out, formats, what, &r->fmt))) return rc;
    pl_params p;
    if ((rc = cli_setup_params(c, &p))) return rc;
    if ((rc = cli_setup_system(c, &p, &r->s))) return rc;
    if ((rc = cli_plant_load(r->s, &r->pl))) return rc;
    if ((rc = refuse_full_fem(c, &r->pl))) return rc;
    if ((rc = names_make(&r->pl, &r->nl))) return rc;
    if ((rc = build_problem(c, &r->pl, a, use, &r->pb))) return rc;
    return cli_outfile_open(c->out, &r->f); /* an unwritable path fails before the solve */
}

static int commit(run *r)
{
    pl_outfile *f = r->f;
    r->f = NULL;
    return cli_outfile_commit(f);
}

static int design_lqr(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int rc = prepare(&r, &lqr_spec, USE_LQR, CLI_FILE_MAT | CLI_FILE_JSON | CLI_FILE_CSV, "the gain K", argc, argv);
    const cli_plant *pl = &r.pl;
    const problem *pb = &r.pb;
    int n = pl->n, m = pl->m, mw = pb->mw;
    double *Kw = NULL, *K = NULL, *pr = NULL, *pi = NULL;
    if (!rc) {
        Kw = dalloc((size_t)mw * (size_t)n);
        K = dalloc((size_t)m * (size_t)n);
        pr = dalloc((size_t)n);
        pi = dalloc((size_t)n);
        if (!Kw || !K || !pr || !pi) rc = cli_fail(CLI_RUNTIME, "out of memory");
    }
    pl_error e = {0};
    if (!rc && pl_lqr(n, mw, pb->A, pb->Bw, pb->Q, pb->R, NULL, r.a.Ts, Kw, NULL, pr, pi, &e))
        rc = solve_failed(&r.c, pl, &e);
    if (!rc) {
        /* the rows of the weighted inputs; the others stay zero */
        for (int i = 0; i < mw; i++)
            for (int j = 0; j < n; j++)
                K[(size_t)pb->win[i] + (size_t)m * (size_t)j] = Kw[(size_t)i + (size_t)mw * (size_t)j];
        if (r.fmt == CLI_FILE_CSV) {
            write_gain_csv(r.f, pl, K);
        } else {
            const cli_var vars[] = {
                {.name = "K", .kind = CLI_VAR_MATRIX, .rows = m, .cols = n, .v = K},
                {.name = "state_names", .kind = CLI_VAR_NAMES, .rows = n, .names = r.nl.state},
                {.name = "input_names", .kind = CLI_VAR_NAMES, .rows = m, .names = r.nl.input},
            };
            rc = cli_write_vars(r.f, r.c.out, r.fmt, 0, vars, 3);
        }
        if (!rc) rc = commit(&r);
    }
    if (!rc) {
        fprintf(stderr, "piezolink: wrote %s: K %d x %d (rows %s .. %s, columns %s .. %s)\n", r.c.out, m, n,
                r.nl.input[0], r.nl.input[m - 1], pl->state[0], pl->state[n - 1]);
        if (r.c.json) {
            cJSON *doc = json_head(&r.c, pl, &r.a, r.c.out);
            report_terms(&r.a, USE_LQR, doc);
            unused_inputs(pl, pb, doc);
            cJSON_AddItemToObject(doc, "poles", cli_json_poles(n, pr, pi, r.a.Ts));
            rc = cli_json_emit(doc);
        } else {
            text_head(&r.c, pl, &r.a);
            report_terms(&r.a, USE_LQR, NULL);
            unused_inputs(pl, pb, NULL);
            printf("# closed-loop poles %s\n",
                   r.a.Ts > 0.0 ? "eig(Ad - Bd K), z by |z|, with s = ln(z)/T" : "eig(A - B K), by |s|");
            cli_print_poles(stdout, n, pr, pi, r.a.Ts);
            rc = cli_stdout_done();
        }
    }
    free(Kw);
    free(K);
    free(pr);
    free(pi);
    run_free(&r);
    return rc;
}

static int design_kalman(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int rc = prepare(&r, &kalman_spec, USE_KALMAN, CLI_FILE_MAT | CLI_FILE_JSON, "the Kalman gain L", argc, argv);
    const cli_plant *pl = &r.pl;
    const problem *pb = &r.pb;
    int n = pl->n, p = pb->pm;
    double *L = NULL, *pr = NULL, *pi = NULL;
    if (!rc) {
        L = dalloc((size_t)n * (size_t)p);
        pr = dalloc((size_t)n);
        pi = dalloc((size_t)n);
        if (!L || !pr || !pi) rc = cli_fail(CLI_RUNTIME, "out of memory");
    }
    pl_error e = {0};
    if (!rc && pl_kalman(n, pb->mg, p, pb->A, pb->G, pb->Cm, pb->Qn, pb->Rn, NULL, r.a.Ts, L, NULL, pr, pi, &e))
        rc = solve_failed(&r.c, pl, &e);
    if (!rc) {
        const cli_var vars[] = {
            {.name = "L", .kind = CLI_VAR_MATRIX, .rows = n, .cols = p, .v = L},
            {.name = "state_names", .kind = CLI_VAR_NAMES, .rows = n, .names = r.nl.state},
            {.name = "output_names", .kind = CLI_VAR_NAMES, .rows = p, .names = pb->meas},
            {.name = "Ts", .kind = CLI_VAR_SCALAR, .v = &r.a.Ts},
        };
        rc = cli_write_vars(r.f, r.c.out, r.fmt, 0, vars, 4);
        if (!rc) rc = commit(&r);
    }
    if (!rc) {
        char cols[256];
        fprintf(stderr, "piezolink: wrote %s: L %d x %d (rows %s .. %s, columns %s)\n", r.c.out, n, p, pl->state[0],
                pl->state[n - 1], join(cols, sizeof cols, pb->meas, p));
        if (r.c.json) {
            cJSON *doc = json_head(&r.c, pl, &r.a, r.c.out);
            report_terms(&r.a, USE_KALMAN, doc);
            cJSON_AddItemToObject(doc, "estimator_poles", cli_json_poles(n, pr, pi, r.a.Ts));
            rc = cli_json_emit(doc);
        } else {
            text_head(&r.c, pl, &r.a);
            report_terms(&r.a, USE_KALMAN, NULL);
            printf("# estimator poles %s\n",
                   r.a.Ts > 0.0 ? "eig(Ad - L C), z by |z|, with s = ln(z)/T" : "eig(A - L C), by |s|");
            cli_print_poles(stdout, n, pr, pi, r.a.Ts);
            rc = cli_stdout_done();
        }
    }
    free(L);
    free(pr);
    free(pi);
    run_free(&r);
    return rc;
}

static int design_lqg(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int rc = prepare(&r, &lqg_spec, USE_LQR | USE_KALMAN, CLI_FILE_MAT | CLI_FILE_JSON, "the LQG controller",
                     argc, argv);
    const cli_plant *pl = &r.pl;
    const problem *pb = &r.pb;
    int n = pl->n, p = pb->pm, mw = pb->mw;
    double *w = NULL, *K = NULL, *L = NULL, *Ac = NULL, *Bc = NULL, *Cc = NULL, *Dc = NULL, *kr = NULL, *ki = NULL,
           *lr = NULL, *li = NULL;
    if (!rc) {
        w = dalloc((size_t)n * (2 * (size_t)p + 2 * (size_t)mw + (size_t)n + 4) + (size_t)mw * (size_t)p);
        if (!w) rc = cli_fail(CLI_RUNTIME, "out of memory");
    }
    if (!rc) {
        K = w, L = K + (size_t)mw * (size_t)n, Ac = L + (size_t)n * (size_t)p, Bc = Ac + (size_t)n * (size_t)n;
        Cc = Bc + (size_t)n * (size_t)p, Dc = Cc + (size_t)mw * (size_t)n, kr = Dc + (size_t)mw * (size_t)p;
        ki = kr + n, lr = ki + n, li = lr + n;
    }
    pl_error e = {0};
    if (!rc && pl_lqr(n, mw, pb->A, pb->Bw, pb->Q, pb->R, NULL, r.a.Ts, K, NULL, kr, ki, &e))
        rc = solve_failed(&r.c, pl, &e);
    if (!rc && pl_kalman(n, pb->mg, p, pb->A, pb->G, pb->Cm, pb->Qn, pb->Rn, NULL, r.a.Ts, L, NULL, lr, li, &e))
        rc = solve_failed(&r.c, pl, &e);
    if (!rc && pl_lqg(n, mw, p, pb->A, pb->Bw, pb->Cm, NULL, K, L, r.a.Ts, Ac, Bc, Cc, Dc, NULL, NULL, &e))
        rc = cli_report_design(&r.c, pl, &e);
    if (!rc) {
        const cli_var vars[] = {
            {.name = "Ac", .kind = CLI_VAR_MATRIX, .rows = n, .cols = n, .v = Ac},
            {.name = "Bc", .kind = CLI_VAR_MATRIX, .rows = n, .cols = p, .v = Bc},
            {.name = "Cc", .kind = CLI_VAR_MATRIX, .rows = mw, .cols = n, .v = Cc},
            {.name = "Dc", .kind = CLI_VAR_MATRIX, .rows = mw, .cols = p, .v = Dc},
            {.name = "Ts", .kind = CLI_VAR_SCALAR, .v = &r.a.Ts},
            {.name = "inputs", .kind = CLI_VAR_NAMES, .rows = p, .names = pb->meas},
            {.name = "outputs", .kind = CLI_VAR_NAMES, .rows = mw, .names = pb->drive},
            {.name = "state_names", .kind = CLI_VAR_NAMES, .rows = n, .names = r.nl.xhat},
        };
        rc = cli_write_vars(r.f, r.c.out, r.fmt, 0, vars, 8);
        if (!rc) rc = commit(&r);
    }
    if (!rc) {
        char from[256], to[256];
        fprintf(stderr, "piezolink: wrote %s: LQG controller of %d states from %s to %s\n", r.c.out, n,
                join(from, sizeof from, pb->meas, p), join(to, sizeof to, pb->drive, mw));
        if (r.c.json) {
            cJSON *doc = json_head(&r.c, pl, &r.a, r.c.out);
            report_terms(&r.a, USE_LQR | USE_KALMAN, doc);
            cJSON_AddItemToObject(doc, "regulator_poles", cli_json_poles(n, kr, ki, r.a.Ts));
            cJSON_AddItemToObject(doc, "estimator_poles", cli_json_poles(n, lr, li, r.a.Ts));
            rc = cli_json_emit(doc);
        } else {
            text_head(&r.c, pl, &r.a);
            report_terms(&r.a, USE_LQR | USE_KALMAN, NULL);
            int d = r.a.Ts > 0.0;
            printf("# regulator poles %s\n", d ? "eig(Ad - Bd K), z by |z|, with s = ln(z)/T" : "eig(A - B K), by |s|");
            cli_print_poles(stdout, n, kr, ki, r.a.Ts);
            printf("# estimator poles %s\n", d ? "eig(Ad - L C), z by |z|, with s = ln(z)/T" : "eig(A - L C), by |s|");
            cli_print_poles(stdout, n, lr, li, r.a.Ts);
            rc = cli_stdout_done();
        }
    }
    free(w);
    run_free(&r);
    return rc;
}

/* ---- dispatch ---------------------------------------------------------------------------- */

static const struct {
    const char *name, *summary;
    int (*run)(int, char **);
} designs[] = {
    {"lqr", "regulator gain K (u = -K x) from weights on signals and inputs", design_lqr},
    {"kalman", "steady-state Kalman filter gain L from noise intensities", design_kalman},
    {"lqg", "LQG controller (regulator on the Kalman estimate) for lti:FILE", design_lqg},
};

static void design_usage(FILE *out)
{
    fprintf(out, "usage: piezolink design lqr|kalman|lqg [OPTIONS]   (piezolink design KIND --help)\n\n"
                 "Controllers for the model linearized at rest, written as files that simulate --controller\n"
                 "reads:\n");
    for (size_t i = 0; i < sizeof designs / sizeof designs[0]; i++)
        fprintf(out, "  %-8s %s\n", designs[i].name, designs[i].summary);
}

int cmd_design(int argc, char **argv)
{
    if (argc < 2) return cli_fail(CLI_USAGE, "design: no kind given (allowed: lqr, kalman, lqg)");
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        design_usage(stdout);
        int rc = cli_stdout_done();
        return rc ? rc : CLI_DONE;
    }
    for (size_t i = 0; i < sizeof designs / sizeof designs[0]; i++)
        if (!strcmp(argv[1], designs[i].name)) return designs[i].run(argc - 1, argv + 1);
    return cli_fail(CLI_USAGE, "design: unknown kind '%s' (allowed: lqr, kalman, lqg)", argv[1]);
}
