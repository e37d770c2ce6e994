/* piezolink reduce: balanced truncation of the model linearized at rest (pl_balred, SLICOT
 * AB09MD), the rigid rotation and every other pole on or right of the stability boundary kept
 * exactly; the Hankel singular values and the error bound printed, the reduced state space
 * written like export's. */
#include "design_io.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { OPT_ORDER = CLI_OPT_FIRST_FREE, OPT_TOL, OPT_INPUT, OPT_OUTPUT, OPT_ALPHA };

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "order", .id = OPT_ORDER, .metavar = "R", .deflt = "required (or --tol)",
     .help = "states of the reduced model, counting those kept exactly (at least their number; above "
             "a minimal realization it is lowered to one)"},
    {.name = "tol", .id = OPT_TOL, .metavar = "TOL", .deflt = "none",
     .help = "instead of --order: keep the stable states whose Hankel singular value exceeds TOL (in "
             "the units of the outputs per input)"},
    {.name = "alpha", .id = OPT_ALPHA, .metavar = "ALPHA", .deflt = "-sqrt(eps max(1, ||A||_1))", .unit = "1/s",
     .help = "the stability boundary, < 0: the poles with Re s >= ALPHA are kept exactly, the others "
             "balanced and truncated"},
    {.name = "input", .id = OPT_INPUT, .metavar = "INPUT", .deflt = "every input",
     .help = "an input of the reduced model (tau, V1 .. Vp, F_tip); repeatable, in this order"},
    {.name = "output", .id = OPT_OUTPUT, .metavar = "SIGNAL", .deflt = "every output",
     .help = "an output of the reduced model: an output of the model (theta, tip, strain, ...), its "
             "rate NAME_dot or a state name; repeatable, in this order"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_OUTPUT, .deflt = "required",
     .help = "the reduced model, FILE.mat (MAT5) or FILE.json (export's layout): A, B, C, D, "
             "state_names (xr1, ..), input_names, output_names, hsv, bound, n_exact, alpha"},
    {.shared = CLI_OPT_JSON, .help = "the report (Hankel singular values, bound) as JSON on stdout"},
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "reduce",
    .synopsis = "--order R | --tol TOL -o FILE.mat|FILE.json [--input IN ...] [--output OUT ...] [OPTIONS]",
    .about = "Balanced truncation of the model linearized at rest, x = [q; q'] (export's A, B, C, D with\n"
             "the chosen inputs and outputs). The poles with Re s >= alpha are kept exactly: the rigid\n"
             "rotation (a double pole at 0) and any mode damped less than alpha; the asymptotically\n"
             "stable rest is balanced and truncated (square-root method, SLICOT AB09MD via pl_balred).\n"
             "Prints its Hankel singular values and the bound on the error of the frequency response,\n"
             "||G - Gr||_inf <= 2 * (sum of the discarded values), at least the first discarded one. The\n"
             "model needs damping (--damping-beta, --damping-zeta): undamped, every elastic pole lies on\n"
             "the imaginary axis and nothing can be truncated.\n",
    .notes = "The reduced states: first the n_exact kept exactly (real Schur form), then the balanced ones,\n"
             "named xr1, xr2, ...; D passes unchanged.\n"
             "Exit status: 0 ok, 1 a numerical failure, 2 bad input or an output that cannot be written\n"
             "(one line; no partial file).\n",
    .models = CLI_FINITE,
    .models_why = "the exact PDE has no state space",
    .default_model = PL_MODEL_AMM,
    .options = options,
};

#define MAX_SIGNALS 256

typedef struct reduce_args {
    int order, order_given;
    double tol, alpha;
    int tol_given;
    const char *in[MAX_SIGNALS], *out[MAX_SIGNALS];
    int nin, nout;
} reduce_args;

static int add_name(const char *option, const char **list, int *n, const char *arg)
{
    for (int i = 0; i < *n; i++)
        if (!strcmp(list[i], arg))
            return cli_fail(CLI_USAGE, "%s %s: given twice (allowed: each name once)", option, arg);
    if (*n >= MAX_SIGNALS) return cli_fail(CLI_USAGE, "%s given more than %d times", option, MAX_SIGNALS);
    list[(*n)++] = arg;
    return CLI_OK;
}

static int reduce_option(void *user, int id, const char *arg)
{
    reduce_args *a = user;
    switch (id) {
    case OPT_ORDER: a->order_given = 1; return cli_parse_int("--order", arg, 1, 100000, &a->order);
    case OPT_TOL: a->tol_given = 1; return cli_parse_double("--tol", arg, DBL_MIN, 1e300, &a->tol);
    case OPT_ALPHA: return cli_parse_double("--alpha", arg, -1e300, -DBL_MIN, &a->alpha);
    case OPT_INPUT: return add_name("--input", a->in, &a->nin, arg);
    case OPT_OUTPUT: return add_name("--output", a->out, &a->nout, arg);
    default: return cli_fail(CLI_RUNTIME, "internal error: reduce option %d", id);
    }
}

typedef struct reduction {
    int mi, po, nr, ns;
    double *B, *C, *D;           /* the chosen columns and rows */
    double *Ar, *Br, *Cr, *Dr, *hsv, bound;
    const char **in, **out, **xr;
    char (*xbuf)[PL_NAME_LEN];
} reduction;

static void reduction_free(reduction *r)
{
    free(r->B);
    free(r->C);
    free(r->D);
    free(r->Ar);
    free(r->Br);
    free(r->Cr);
    free(r->Dr);
    free(r->hsv);
    free(r->in);
    free(r->out);
    free(r->xr);
    free(r->xbuf);
}

/* The inputs and outputs asked for (every input and output by default). */
static int select_signals(const cli_setup *c, const cli_plant *pl, const reduce_args *a, reduction *r)
{
    int n = pl->n;
    r->mi = a->nin ? a->nin : pl->m;
    r->po = a->nout ? a->nout : pl->p;
    r->B = calloc((size_t)n * (size_t)r->mi, sizeof(double));
    r->C = calloc((size_t)r->po * (size_t)n, sizeof(double));
    r->D = calloc((size_t)r->po * (size_t)r->mi, sizeof(double));
    r->in = calloc((size_t)r->mi, sizeof *r->in);
    r->out = calloc((size_t)r->po, sizeof *r->out);
    double *row = calloc((size_t)n, sizeof(double));
    int *oidx = calloc((size_t)r->po, sizeof(int)), *iidx = calloc((size_t)r->mi, sizeof(int));
    int ok = r->B && r->C && r->D && r->in && r->out && row && oidx && iidx;
    int rc = ok ? CLI_OK : cli_fail(CLI_RUNTIME, "out of memory");
    for (int j = 0; !rc && j < r->mi; j++) {
        int k = a->nin ? cli_plant_input(c, pl, "--input", a->in[j], a->in[j]) : j;
        if (k < 0) rc = CLI_USAGE;
        else {
            iidx[j] = k;
            r->in[j] = pl_system_input_name(pl->s, k);
            memcpy(r->B + (size_t)n * (size_t)j, pl->B + (size_t)n * (size_t)k, sizeof(double) * (size_t)n);
        }
    }
    for (int i = 0; !rc && i < r->po; i++) {
        oidx[i] = -1; /* a model output: its row of D; a rate or a state has none */
        if (a->nout) {
            rc = cli_plant_signal(c, pl, "--output", a->out[i], a->out[i], row);
            for (int k = 0; k < pl->p; k++)
                if (!strcmp(pl_system_output_name(pl->s, k), a->out[i])) oidx[i] = k;
            r->out[i] = a->out[i];
        } else {
            for (int j = 0; j < n; j++) row[j] = pl->C[(size_t)i + (size_t)pl->p * (size_t)j];
            oidx[i] = i;
            r->out[i] = pl_system_output_name(pl->s, i);
        }
        for (int j = 0; !rc && j < n; j++) r->C[(size_t)i + (size_t)r->po * (size_t)j] = row[j];
    }
    for (int i = 0; !rc && i < r->po; i++)
        for (int j = 0; oidx[i] >= 0 && j < r->mi; j++)
            r->D[(size_t)i + (size_t)r->po * (size_t)j] = pl->D[(size_t)oidx[i] + (size_t)pl->p * (size_t)iidx[j]];
    free(row);
    free(oidx);
    free(iidx);
    return rc;
}

static void print_report(const cli_setup *c, const cli_plant *pl, const reduction *r, double alpha)
{
    int nexact = pl->n - r->ns, kept = r->nr - nexact;
    printf("# reduce: model %s (%d %s), %d states x = [q; q'] -> %d (balanced truncation of the stable part)\n",
           cli_model_name(c->model.kind), c->model.size, c->model.kind == PL_MODEL_AMM ? "modes" : "elements", pl->n,
           r->nr);
    if (c->model.kind == PL_MODEL_FEM_FULL)
        printf("# the condensed model: %d mechanical states, the electrical coordinates static (d'' = 0)\n", pl->n);
    printf("# kept exactly: %d states (poles with Re s >= alpha = %.6g 1/s: the rigid rotation%s)\n", nexact, alpha,
           nexact > 2 ? " and modes damped less" : "");
    printf("# inputs:");
    for (int j = 0; j < r->mi; j++) printf("%s %s", j ? "," : "", r->in[j]);
    printf("; outputs:");
    for (int i = 0; i < r->po; i++) printf("%s %s", i ? "," : "", r->out[i]);
    printf("\n# Hankel singular values of the stable part (%d), decreasing\n", r->ns);
    printf("%-5s %-22s %s\n", "k", "hsv", "kept");
    for (int k = 0; k < r->ns; k++) printf("%-5d %-22.12g %s\n", k + 1, r->hsv[k], k < kept ? "yes" : "no");
    if (kept < r->ns)
        printf("# error bound: ||G - Gr||_inf <= 2 sum(discarded hsv) = %.12g (and >= the first discarded, %.12g)\n",
               r->bound, r->hsv[kept]);
    else
        printf("# error bound: 0 (nothing discarded: a minimal realization of the stable part)\n");
}

static int json_report(const cli_setup *c, const cli_plant *pl, const reduction *r, double alpha)
{
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "command", "reduce");
    cJSON_AddStringToObject(doc, "model", cli_model_name(c->model.kind));
    cJSON_AddNumberToObject(doc, c->model.kind == PL_MODEL_AMM ? "modes" : "elements", c->model.size);
    cJSON_AddNumberToObject(doc, "states", pl->n);
    cJSON_AddNumberToObject(doc, "order", r->nr);
    cJSON_AddNumberToObject(doc, "n_exact", pl->n - r->ns);
    cli_json_add_number(doc, "alpha", alpha);
    cJSON *in = cJSON_AddArrayToObject(doc, "inputs"), *out = cJSON_AddArrayToObject(doc, "outputs");
    for (int j = 0; j < r->mi; j++) cJSON_AddItemToArray(in, cJSON_CreateString(r->in[j]));
    for (int i = 0; i < r->po; i++) cJSON_AddItemToArray(out, cJSON_CreateString(r->out[i]));
    cJSON *h = cJSON_AddArrayToObject(doc, "hsv");
    for (int k = 0; k < r->ns; k++) cJSON_AddItemToArray(h, cli_json_number(r->hsv[k]));
    cJSON_AddNumberToObject(doc, "hsv_kept", r->nr - (pl->n - r->ns));
    cli_json_add_number(doc, "bound", r->bound);
    cJSON_AddStringToObject(doc, "file", c->out);
    return cli_json_emit(doc);
}

int cmd_reduce(int argc, char **argv)
{
    reduce_args a;
    memset(&a, 0, sizeof a);
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, reduce_option, &a);
    if (rc) return rc;
    if (a.order_given && a.tol_given) return cli_usage(&c, "--order and --tol exclude each other (allowed: one)");
    if (!a.order_given && !a.tol_given) return cli_usage(&c, "give --order R or --tol TOL");
    if (!c.out) return cli_usage(&c, "-o FILE is required");
    cli_file_format fmt;
    if ((rc = cli_file_format_of(&c, c.out, CLI_FILE_MAT | CLI_FILE_JSON, "the reduced model", &fmt))) return rc;
    const pl_damping *dm = &c.model.damping;
    if (dm->beta == 0.0 && dm->zeta == 0.0 && dm->alpha == 0.0 && dm->loss_factor == 0.0 && dm->n_zeta_list == 0)
        return cli_usage(&c, "the undamped model has no asymptotically stable part to truncate (every elastic pole "
                             "is on the imaginary axis): give --damping-beta BETA or --damping-zeta Z "
                             "--damping-modes N");
    pl_params p;
    if ((rc = cli_setup_params(&c, &p))) return rc;
    pl_system *s = NULL;
    if ((rc = cli_setup_system(&c, &p, &s))) return rc;
    cli_plant pl;
    reduction r;
    memset(&r, 0, sizeof r);
    pl_outfile *f = NULL;
    rc = cli_plant_load(s, &pl);
    if (!rc && c.model.kind == PL_MODEL_FEM_FULL) {
        /* the full FEM's electrical modes (above 1e9 Hz) leave the Gramians no precision: its
         * condensed model (the electrical coordinates static, design_io.h) is reduced */
        cli_plant cond;
        int *keep = NULL;
        double *T = NULL, *S = NULL;
        rc = cli_plant_condense(&pl, &cond, &keep, &T, &S);
        free(keep);
        free(T);
        free(S);
        cli_plant_free(&pl);
        pl = cond;
    }
    int n = pl.n;
    if (!rc && a.order_given && a.order > n)
        rc = cli_usage(&c, "--order %d: the model has %d states (allowed: 1 to %d)", a.order, n, n);
    if (!rc) rc = select_signals(&c, &pl, &a, &r);
    if (!rc) {
        r.Ar = calloc((size_t)n * (size_t)n, sizeof(double));
        r.Br = calloc((size_t)n * (size_t)r.mi, sizeof(double));
        r.Cr = calloc((size_t)r.po * (size_t)n, sizeof(double));
        r.Dr = calloc((size_t)r.po * (size_t)r.mi, sizeof(double));
        r.hsv = calloc((size_t)n, sizeof(double));
        if (!r.Ar || !r.Br || !r.Cr || !r.Dr || !r.hsv) rc = cli_fail(CLI_RUNTIME, "out of memory");
    }
    if (!rc) rc = cli_outfile_open(c.out, &f);
    /* the library's default boundary, printed in the report */
    double anorm = 0.0;
    for (int j = 0; !rc && j < n; j++) {
        double col = 0.0;
        for (int i = 0; i < n; i++) col += fabs(pl.A[(size_t)i + (size_t)n * (size_t)j]);
        anorm = fmax(anorm, col);
    }
    double alpha = a.alpha < 0.0 ? a.alpha : -sqrt(DBL_EPSILON * fmax(1.0, anorm));
    pl_error e = {0};
    if (!rc && pl_balred(n, r.mi, r.po, pl.A, r.B, r.C, r.D, 0.0, alpha, a.order_given ? a.order : -1, a.tol, &r.nr,
                         &r.ns, r.Ar, r.Br, r.Cr, r.Dr, r.hsv, &r.bound, &e))
        rc = cli_report_design(&c, &pl, &e);
    if (!rc && r.ns == 0)
        rc = cli_usage(&c, "no pole of the model has Re s < %.6g 1/s: nothing to truncate (more damping?)", alpha);
    if (!rc) {
        r.xr = calloc((size_t)r.nr, sizeof *r.xr);
        r.xbuf = calloc((size_t)r.nr, sizeof *r.xbuf);
        if (!r.xr || !r.xbuf) rc = cli_fail(CLI_RUNTIME, "out of memory");
        for (int k = 0; !rc && k < r.nr; k++) {
            snprintf(r.xbuf[k], PL_NAME_LEN, "xr%d", k + 1);
            r.xr[k] = r.xbuf[k];
        }
    }
    if (!rc) {
        char info[512], model[64];
        snprintf(info, sizeof info,
                 "piezolink %s: %s model (size %d) linearized at rest, reduced by balanced truncation to %d states: "
                 "the first n_exact = %d (poles with Re s >= %.6g) kept exactly, then the balanced states of the "
                 "stable part (Hankel singular values hsv); ||G - Gr||_inf <= bound. x' = A x + B u, y = C x + D u.",
                 pl_version(), cli_model_name(c.model.kind), c.model.size, r.nr, n - r.ns, alpha);
        snprintf(model, sizeof model, "%s", cli_model_name(c.model.kind));
        double size = c.model.size, nexact = n - r.ns;
        const cli_var vars[] = {
            {.name = "info", .kind = CLI_VAR_TEXT, .text = info},
            {.name = "model", .kind = CLI_VAR_TEXT, .text = model},
            {.name = "size", .kind = CLI_VAR_SCALAR, .v = &size},
            {.name = "A", .kind = CLI_VAR_MATRIX, .rows = r.nr, .cols = r.nr, .v = r.Ar},
            {.name = "B", .kind = CLI_VAR_MATRIX, .rows = r.nr, .cols = r.mi, .v = r.Br},
            {.name = "C", .kind = CLI_VAR_MATRIX, .rows = r.po, .cols = r.nr, .v = r.Cr},
            {.name = "D", .kind = CLI_VAR_MATRIX, .rows = r.po, .cols = r.mi, .v = r.Dr},
            {.name = "state_names", .kind = CLI_VAR_NAMES, .rows = r.nr, .names = r.xr},
            {.name = "input_names", .kind = CLI_VAR_NAMES, .rows = r.mi, .names = r.in},
            {.name = "output_names", .kind = CLI_VAR_NAMES, .rows = r.po, .names = r.out},
            {.name = "hsv", .kind = CLI_VAR_MATRIX, .rows = r.ns, .cols = 1, .v = r.hsv},
            {.name = "bound", .kind = CLI_VAR_SCALAR, .v = &r.bound},
            {.name = "n_exact", .kind = CLI_VAR_SCALAR, .v = &nexact},
            {.name = "alpha", .kind = CLI_VAR_SCALAR, .v = &alpha},
        };
        rc = cli_write_vars(f, c.out, fmt, 1, vars, (int)(sizeof vars / sizeof vars[0]));
        if (!rc) {
            pl_outfile *g = f;
            f = NULL;
            rc = cli_outfile_commit(g);
        }
    }
    if (!rc) {
        fprintf(stderr, "piezolink: wrote %s: %d states (%d kept exactly), %d input%s, %d output%s\n", c.out, r.nr,
                n - r.ns, r.mi, r.mi == 1 ? "" : "s", r.po, r.po == 1 ? "" : "s");
        if (c.json) rc = json_report(&c, &pl, &r, alpha);
        else {
            print_report(&c, &pl, &r, alpha);
            rc = cli_stdout_done();
        }
    }
    pl_outfile_abort(f);
    reduction_free(&r);
    cli_plant_free(&pl);
    pl_system_free(s);
    return rc;
}
