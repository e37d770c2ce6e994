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

#define DESIGN_SHARED_TAIL                                                                          \
    CLI_DAMPING_ROWS,                                                                              \
        {.shared = CLI_OPT_JSON, .help = "the report (poles) as JSON on stdout, numbers with %.17g"}, \
        {.shared = CLI_OPT_DRY_RUN}, {.shared = CLI_OPT_HELP}

#define OPTION_WEIGHT                                                                              \
    {.name = "weight", .id = OPT_WEIGHT, .metavar = "NAME=W", .deflt = "required",                  \
     .help = "adds W y^2 to the cost for the signal NAME: an output (theta, tip, strain, ...), its " \
             "rate NAME_dot, a state of export's state_names (q1, v3_dot, ...), which weights "      \
             "that state, or a named output of the state (voltage:K, strain@X, hub_rate, ...); W > 0 in 1/(unit of NAME)^2; repeatable, each name once"}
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
    CLI_MODEL_ROWS,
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
    CLI_MODEL_ROWS,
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
    CLI_MODEL_ROWS,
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
    "The full FEM is designed on its condensed model (the electrical coordinates static, d'' = 0:\n" \
    "the reduced FEM of the same mesh) and the result mapped back to its states.\n"                \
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

/* The plant of the design: the model's, or for the full FEM its condensed model (design_io.h,
 * cli_plant_condense), whose states keep[] are the mechanical states of x = T xr + S u. */
typedef struct design_plant {
    const cli_plant *full; /* the model's: names of the files, signal rows */
    const cli_plant *dp;   /* what the Riccati equations see (full, or the condensed model) */
    const int *keep;       /* dp->n: the index in x of each state of dp */
    const double *T, *S;   /* NULL unless condensed */
} design_plant;

typedef struct problem {
    int n;
    double *A;              /* A, or Ad with a sample time */
    double *Bd;             /* the discrete B of every input (NULL in continuous time) */
    int mw, *win;           /* the weighted inputs (regulator) */
    double *Bw, *Q, *R, *N; /* N: the cross weight of a signal with a feedthrough (or NULL) */
    int mg, *gin;           /* the process-noise inputs (filter) */
    double *G, *Qn;
    int pm;                 /* the measured signals */
    double *Cm, *Rn, *Dm;   /* Dm (pm x mw): their feedthrough from the weighted inputs (or NULL) */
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
    free(pb->N);
    free(pb->gin);
    free(pb->G);
    free(pb->Qn);
    free(pb->Cm);
    free(pb->Rn);
    free(pb->Dm);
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

/* The signal's row on the design's states (row, dp->n values) and its feedthrough from the
 * inputs (du, m values): on the condensed model y = c x = (c T) xr + (c S) u. work: full n. */
static int design_signal(const cli_setup *c, const design_plant *d, const char *option, const term *t, double *row,
                         double *du, double *work)
{
    const cli_plant *f = d->full;
    int rc = cli_plant_signal(c, f, option, t->arg, t->name, d->T ? work : row);
    memset(du, 0, sizeof(double) * (size_t)f->m);
    if (rc || !d->T) return rc;
    for (int r = 0; r < d->dp->n; r++) {
        double v = 0.0;
        for (int i = 0; i < f->n; i++) v += work[i] * d->T[(size_t)i + (size_t)f->n * (size_t)r];
        row[r] = v;
    }
    for (int j = 0; j < f->m; j++) {
        double v = 0.0;
        for (int i = 0; i < f->n; i++) v += work[i] * d->S[(size_t)i + (size_t)f->n * (size_t)j];
        du[j] = v;
    }
    return CLI_OK;
}

static int any_nonzero(const double *a, size_t count)
{
    for (size_t i = 0; i < count; i++)
        if (a[i] != 0.0) return 1;
    return 0;
}

static int build_problem(const cli_setup *c, const design_plant *d, const design_args *a, unsigned use, problem *pb)
{
    const cli_plant *pl = d->dp;
    int n = pl->n, m = pl->m, nf = d->full->n, rc;
    memset(pb, 0, sizeof *pb);
    pb->n = n;
    pb->A = dalloc((size_t)n * (size_t)n);
    double *row = dalloc((size_t)n + (size_t)m + (size_t)nf);
    if (!pb->A || !row) {
        free(row);
        return cli_fail(CLI_RUNTIME, "out of memory");
    }
    double *du = row + n, *work = du + m;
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
        int mw = pb->mw = a->r.n;
        pb->Q = dalloc((size_t)n * (size_t)n);
        pb->N = dalloc((size_t)n * (size_t)mw);
        pb->drive = calloc((size_t)mw, sizeof *pb->drive);
        if (!pb->Q || !pb->N || !pb->drive) rc = cli_fail(CLI_RUNTIME, "out of memory");
        else rc = input_columns(c, pl, &a->r, B, &pb->win, &pb->Bw, &pb->R);
        for (int i = 0; !rc && i < mw; i++) {
            pb->drive[i] = pl_system_input_name(pl->s, pb->win[i]);
            for (int k = 0; k < i; k++)
                if (pb->win[k] == pb->win[i])
                    rc = cli_usage(c, "--input-weight %s: the input is weighted twice", a->r.t[i].arg);
        }
        /* Q = sum of W c'c (exactly symmetric: each entry a product of the same factors); a
         * signal with a feedthrough d (the condensed full FEM) adds N += W c'd, R += W d'd */
        for (int t = 0; !rc && t < a->w.n; t++) {
            double W = a->w.t[t].value;
            rc = design_signal(c, d, "--weight", &a->w.t[t], row, du, work);
            for (int j = 0; !rc && j < n; j++)
                for (int i = 0; i < n; i++) pb->Q[(size_t)i + (size_t)n * (size_t)j] += W * row[i] * row[j];
            for (int k = 0; !rc && k < mw; k++) {
                double dk = du[pb->win[k]];
                for (int i = 0; i < n; i++) pb->N[(size_t)i + (size_t)n * (size_t)k] += W * row[i] * dk;
                for (int l = 0; l < mw; l++) pb->R[(size_t)l + (size_t)mw * (size_t)k] += W * du[pb->win[l]] * dk;
            }
        }
        if (!rc && !any_nonzero(pb->N, (size_t)n * (size_t)mw)) {
            free(pb->N);
            pb->N = NULL;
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
        pb->Dm = dalloc((size_t)pb->pm * (size_t)(pb->mw ? pb->mw : 1));
        pb->meas = calloc((size_t)pb->pm, sizeof *pb->meas);
        if (!rc && (!pb->Cm || !pb->Rn || !pb->Dm || !pb->meas)) rc = cli_fail(CLI_RUNTIME, "out of memory");
        for (int k = 0; !rc && k < pb->pm; k++) {
            rc = design_signal(c, d, "--measurement-noise", &a->rn.t[k], row, du, work);
            for (int j = 0; !rc && j < n; j++) pb->Cm[(size_t)k + (size_t)pb->pm * (size_t)j] = row[j];
            for (int j = 0; !rc && j < pb->mw; j++) pb->Dm[(size_t)k + (size_t)pb->pm * (size_t)j] = du[pb->win[j]];
            pb->Rn[(size_t)k * (size_t)pb->pm + (size_t)k] = a->rn.t[k].value;
            pb->meas[k] = a->rn.t[k].name;
        }
        if (!rc && !any_nonzero(pb->Dm, (size_t)pb->pm * (size_t)pb->mw)) {
            free(pb->Dm);
            pb->Dm = NULL;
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

/* The head of the report: the model, its states and the time; the full FEM says that its
 * design is on the condensed model. */
static cJSON *json_head(const cli_setup *c, const design_plant *d, const design_args *a, const char *path)
{
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "command", c->spec->name);
    cJSON_AddStringToObject(doc, "model", cli_model_name(c->model.kind));
    cJSON_AddNumberToObject(doc, size_word(c), c->model.size);
    cJSON_AddNumberToObject(doc, "states", d->full->n);
    if (d->T) cJSON_AddNumberToObject(doc, "condensed_states", d->dp->n);
    cli_json_add_number(doc, "sample_time", a->Ts);
    cJSON_AddStringToObject(doc, "file", path);
    return doc;
}

static void text_head(const cli_setup *c, const design_plant *d, const design_args *a)
{
    printf("# %s: model %s (%d %s), %d states x = [q; q'], ", c->spec->name, cli_model_name(c->model.kind),
           c->model.size, size_word(c), d->full->n);
    if (a->Ts > 0.0) printf("discrete time, sample time %.12g s (zero-order hold)\n", a->Ts);
    else printf("continuous time\n");
    if (d->T)
        printf("# designed on the condensed model: %d mechanical states, the electrical coordinates static "
               "(d'' = 0: the reduced FEM of the same mesh), mapped back to x\n",
               d->dp->n);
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

/* Name lists for the files: the model's state and input names as pointers, and the names of the
 * estimates xhat_<state> of the design's states. */
typedef struct name_lists {
    const char **state, **input, **xhat;
    char (*xbuf)[PL_NAME_LEN];
} name_lists;

static int names_make(const design_plant *d, name_lists *nl)
{
    const cli_plant *pl = d->full, *dp = d->dp;
    nl->state = calloc((size_t)pl->n, sizeof *nl->state);
    nl->xhat = calloc((size_t)dp->n, sizeof *nl->xhat);
    nl->input = calloc((size_t)pl->m, sizeof *nl->input);
    nl->xbuf = calloc((size_t)dp->n, sizeof *nl->xbuf);
    if (!nl->state || !nl->xhat || !nl->input || !nl->xbuf) return cli_fail(CLI_RUNTIME, "out of memory");
    for (int j = 0; j < pl->n; j++) nl->state[j] = pl->state[j];
    for (int j = 0; j < dp->n; j++) {
        /* the estimate of state j: xhat_<name> (a controller state name has at most 15 characters) */
        if (strlen(dp->state[j]) + 5 < PL_NAME_LEN) snprintf(nl->xbuf[j], PL_NAME_LEN, "xhat_%s", dp->state[j]);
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
    cli_plant pl, cond; /* the model's plant; the condensed one of the full FEM */
    int *keep;          /* the states of the design in x (identity unless condensed) */
    double *T, *S;      /* the map back x = T xr + S u (condensed only) */
    design_plant d;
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
    cli_plant_free(&r->cond);
    free(r->keep);
    free(r->T);
    free(r->S);
    names_free(&r->nl);
    pl_system_free(r->s);
}

/* The design plant: the model's, or for the full FEM (its electrical modes above 1e9 Hz give
 * ||A||_1 near 1e21, so eps ||A|| is far above the mechanical poles and no dense rank test or
 * Riccati solver keeps their precision) the condensed model, whose design is mapped back. */
static int design_plant_make(run *r)
{
    design_plant *d = &r->d;
    d->full = d->dp = &r->pl;
    if (r->c.model.kind == PL_MODEL_FEM_FULL) {
        int rc = cli_plant_condense(&r->pl, &r->cond, &r->keep, &r->T, &r->S);
        if (rc) return rc;
        d->dp = &r->cond, d->T = r->T, d->S = r->S;
    } else {
        r->keep = calloc((size_t)r->pl.n, sizeof *r->keep);
        if (!r->keep) return cli_fail(CLI_RUNTIME, "out of memory");
        for (int j = 0; j < r->pl.n; j++) r->keep[j] = j;
    }
    d->keep = r->keep;
    return CLI_OK;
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
    if ((rc = design_plant_make(r))) return rc;
    if ((rc = names_make(&r->d, &r->nl))) return rc;
    if ((rc = build_problem(c, &r->d, a, use, &r->pb))) return rc;
    return cli_outfile_open(c->out, &r->f); /* an unwritable path fails before the solve */
}

/* The file's variables, then the report: the head, the terms, the unused inputs (lqr) and the
 * pole sets, as JSON or text. */
typedef struct pole_set {
    const char *key, *label, *title, *title_discrete;
    const double *re, *im;
} pole_set;

static int finish(run *r, unsigned use, const cli_var *vars, int nvars, const pole_set *sets, int nsets,
                  const char *wrote)
{
    int rc = CLI_OK;
    if (vars) rc = cli_write_vars(r->f, r->c.out, r->fmt, 0, vars, nvars);
    if (!rc) {
        pl_outfile *f = r->f;
        r->f = NULL;
        rc = cli_outfile_commit(f);
    }
    if (rc) return rc;
    fprintf(stderr, "piezolink: wrote %s: %s\n", r->c.out, wrote);
    int n = r->pb.n, lqr_only = use == USE_LQR;
    if (r->c.json) {
        cJSON *doc = json_head(&r->c, &r->d, &r->a, r->c.out);
        report_terms(&r->a, use, doc);
        if (lqr_only) unused_inputs(r->d.dp, &r->pb, doc);
        for (int k = 0; k < nsets; k++)
            cJSON_AddItemToObject(doc, sets[k].key, cli_json_poles(n, sets[k].re, sets[k].im, r->a.Ts));
        return cli_json_emit(doc);
    }
    text_head(&r->c, &r->d, &r->a);
    report_terms(&r->a, use, NULL);
    if (lqr_only) unused_inputs(r->d.dp, &r->pb, NULL);
    for (int k = 0; k < nsets; k++) {
        printf("# %s %s\n", sets[k].label, r->a.Ts > 0.0 ? sets[k].title_discrete : sets[k].title);
        cli_print_poles(stdout, n, sets[k].re, sets[k].im, r->a.Ts);
    }
    return cli_stdout_done();
}

#define REGULATOR_TITLES "eig(A - B K), by |s|", "eig(Ad - Bd K), z by |z|, with s = ln(z)/T"
#define ESTIMATOR_TITLES "eig(A - L C), by |s|", "eig(Ad - L C), z by |z|, with s = ln(z)/T"

static int design_lqr(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int rc = prepare(&r, &lqr_spec, USE_LQR, CLI_FILE_MAT | CLI_FILE_JSON | CLI_FILE_CSV, "the gain K", argc, argv);
    const cli_plant *pl = &r.pl;
    const problem *pb = &r.pb;
    int n = pl->n, m = pl->m, mw = pb->mw, nd = pb->n;
    double *Kw = NULL, *K = NULL, *pr = NULL, *pi = NULL;
    if (!rc) {
        Kw = dalloc((size_t)mw * (size_t)nd);
        K = dalloc((size_t)m * (size_t)n);
        pr = dalloc((size_t)nd);
        pi = dalloc((size_t)nd);
        if (!Kw || !K || !pr || !pi) rc = cli_fail(CLI_RUNTIME, "out of memory");
    }
    pl_error e = {0};
    if (!rc && pl_lqr(nd, mw, pb->A, pb->Bw, pb->Q, pb->R, pb->N, r.a.Ts, Kw, NULL, pr, pi, &e))
        rc = solve_failed(&r.c, r.d.dp, &e);
    if (!rc) {
        /* the rows of the weighted inputs on the design's states; the others stay zero (and the
         * columns of the condensed electrical states: u = -K xr) */
        for (int i = 0; i < mw; i++)
            for (int j = 0; j < nd; j++)
                K[(size_t)pb->win[i] + (size_t)m * (size_t)r.keep[j]] = Kw[(size_t)i + (size_t)mw * (size_t)j];
        const cli_var vars[] = {
            {.name = "K", .kind = CLI_VAR_MATRIX, .rows = m, .cols = n, .v = K},
            {.name = "state_names", .kind = CLI_VAR_NAMES, .rows = n, .names = r.nl.state},
            {.name = "input_names", .kind = CLI_VAR_NAMES, .rows = m, .names = r.nl.input},
        };
        if (r.fmt == CLI_FILE_CSV) write_gain_csv(r.f, pl, K);
        const pole_set sets[] = {{"poles", "closed-loop poles", REGULATOR_TITLES, pr, pi}};
        char wrote[256];
        snprintf(wrote, sizeof wrote, "K %d x %d (rows %s .. %s, columns %s .. %s)", m, n, r.nl.input[0],
                 r.nl.input[m - 1], pl->state[0], pl->state[n - 1]);
        rc = finish(&r, USE_LQR, r.fmt == CLI_FILE_CSV ? NULL : vars, 3, sets, 1, wrote);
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
    int n = pl->n, p = pb->pm, nd = pb->n;
    double *L = NULL, *Lf = NULL, *pr = NULL, *pi = NULL;
    if (!rc) {
        L = dalloc((size_t)nd * (size_t)p);
        Lf = dalloc((size_t)n * (size_t)p);
        pr = dalloc((size_t)nd);
        pi = dalloc((size_t)nd);
        if (!L || !Lf || !pr || !pi) rc = cli_fail(CLI_RUNTIME, "out of memory");
    }
    pl_error e = {0};
    if (!rc && pl_kalman(nd, pb->mg, p, pb->A, pb->G, pb->Cm, pb->Qn, pb->Rn, NULL, r.a.Ts, L, NULL, pr, pi, &e))
        rc = solve_failed(&r.c, r.d.dp, &e);
    if (!rc) {
        /* the correction of x: T L on the condensed model (the electrical states follow the
         * static relation), L itself otherwise */
        for (int k = 0; k < p; k++)
            for (int j = 0; j < nd; j++) {
                double l = L[(size_t)j + (size_t)nd * (size_t)k];
                if (!r.T) Lf[(size_t)j + (size_t)n * (size_t)k] = l;
                else
                    for (int i = 0; i < n; i++) Lf[(size_t)i + (size_t)n * (size_t)k] += r.T[(size_t)i + (size_t)n * (size_t)j] * l;
            }
        const cli_var vars[] = {
            {.name = "L", .kind = CLI_VAR_MATRIX, .rows = n, .cols = p, .v = Lf},
            {.name = "state_names", .kind = CLI_VAR_NAMES, .rows = n, .names = r.nl.state},
            {.name = "output_names", .kind = CLI_VAR_NAMES, .rows = p, .names = pb->meas},
            {.name = "Ts", .kind = CLI_VAR_SCALAR, .v = &r.a.Ts},
        };
        const pole_set sets[] = {{"estimator_poles", "estimator poles", ESTIMATOR_TITLES, pr, pi}};
        char cols[256], wrote[512];
        snprintf(wrote, sizeof wrote, "L %d x %d (rows %s .. %s, columns %s)", n, p, pl->state[0], pl->state[n - 1],
                 join(cols, sizeof cols, pb->meas, p));
        rc = finish(&r, USE_KALMAN, vars, 4, sets, 1, wrote);
    }
    free(L);
    free(Lf);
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
    const problem *pb = &r.pb;
    int n = pb->n, p = pb->pm, mw = pb->mw;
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
    /* on the design's states (the condensed model's of the full FEM: the controller's own
     * states, its inputs the measured signals of the model) */
    const cli_plant *dp = r.d.dp;
    pl_error e = {0};
    if (!rc && pl_lqr(n, mw, pb->A, pb->Bw, pb->Q, pb->R, pb->N, r.a.Ts, K, NULL, kr, ki, &e))
        rc = solve_failed(&r.c, dp, &e);
    if (!rc && pl_kalman(n, pb->mg, p, pb->A, pb->G, pb->Cm, pb->Qn, pb->Rn, NULL, r.a.Ts, L, NULL, lr, li, &e))
        rc = solve_failed(&r.c, dp, &e);
    if (!rc && pl_lqg(n, mw, p, pb->A, pb->Bw, pb->Cm, pb->Dm, K, L, r.a.Ts, Ac, Bc, Cc, Dc, NULL, NULL, &e))
        rc = cli_report_design(&r.c, dp, &e);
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
        const pole_set sets[] = {{"regulator_poles", "regulator poles", REGULATOR_TITLES, kr, ki},
                                 {"estimator_poles", "estimator poles", ESTIMATOR_TITLES, lr, li}};
        char from[256], to[256], wrote[640];
        snprintf(wrote, sizeof wrote, "LQG controller of %d states from %s to %s", n,
                 join(from, sizeof from, pb->meas, p), join(to, sizeof to, pb->drive, mw));
        rc = finish(&r, USE_LQR | USE_KALMAN, vars, 8, sets, 2, wrote);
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
