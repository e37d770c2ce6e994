/* piezolink export: the linearized model as matrices for MATLAB, Octave, Python. */
#define _XOPEN_SOURCE 700 /* mkdtemp */
#include "cli.h"

#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>


enum { OPT_FORMAT = CLI_OPT_FIRST_FREE, OPT_MAXDENSE, OPT_SECOND, OPT_OUTPUTS, OPT_MODAL, OPT_TS };

#define MAX_OUTPUTS 32

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "format", .id = OPT_FORMAT, .metavar = "mat|json|csv", .deflt = "required",
     .help = "MAT5 (MATLAB, Octave, scipy.io.loadmat), one JSON file, or a folder of CSV files"},
    {.shared = CLI_OPT_OUTPUT, .deflt = "required",
     .help = "the file (mat, json; - for stdout with json) or the folder (csv); an extension that "
             "names another format is refused"},
    {.name = "max-dense", .id = OPT_MAXDENSE, .metavar = "N", .deflt = CLI_STR(PL_EXPORT_MAX_DENSE),
     .help = "largest number of states of the dense first-order A"},
    {.name = "second-order", .id = OPT_SECOND, .deflt = "off",
     .help = "write only the (sparse) second-order matrices, for any size"},
    {.name = "output", .id = OPT_OUTPUTS, .metavar = "NAME", .deflt = "none",
     .help = "add the named output NAME (theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, "
             "charge:K, voltage:K) after the model's outputs; repeatable"},
    {.name = "modal", .id = OPT_MODAL, .metavar = "N", .deflt = "0 (the full model)",
     .help = "a modal state space: the rigid mode and the first N elastic modes, the others as their "
             "static flexibility in D"},
    {.name = "sample-time", .id = OPT_TS, .metavar = "T", .deflt = "0 (continuous)", .unit = "s",
     .help = "a discrete-time state space by zero-order hold with sample time T (exact matrix exponential)"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {.shared = CLI_OPT_JSON, .refuse = "use --format json"},
    {0},
};

static const cli_spec spec = {
    .name = "export",
    .synopsis = "--format mat|json|csv -o FILE [OPTIONS]",
    .about = "Writes the model linearized at rest: Mq, Dq, Kq, Bq, Cq (Mq q'' + Dq q' + Kq q = Bq u,\n"
             "y = Cq q, in the paper's coordinates q; sparse for the FEM; the reduced FEM also as KM, KC,\n"
             "KE; with modal damping its factors Umodal, cmodal) and the state space A, B, C, D with\n"
             "x = [q; q'], plus names and units of the states, inputs and outputs. The dense A is\n"
             "refused above --max-dense states: --second-order writes only the sparse second-order\n"
             "matrices. Defaults: the AMM with 10 modes, the FEM with 16 elements (as in every command;\n"
             "earlier versions of export used 10 elements).\n",
    .notes = "Named outputs (--output): y = Cq q + Cv q' + Ca q'' + Du u in the second-order form (Cv,\n"
             "Ca, Du written when some output has them) and rows of C and D of the state space, named in\n"
             "output_names and output_units after the model's theta, tip, strain (and charges).\n"
             "--modal N and --sample-time T (both may be given) replace A, B, C, D by the reduced or\n"
             "discrete ones (x[k+1] = A x[k] + B u[k]); the file records kind, sample_time, modal_order.\n"
             "Output: mat and json write one file; csv writes the folder FILE with one NAME.csv per\n"
             "matrix, names.csv and info.txt. The file or folder appears whole or not at all.\n"
             "Exit status: 0 ok, 1 a numerical failure, 2 bad input or an output that cannot be\n"
             "written (the file named, with the reason).\n",
    .models = CLI_FINITE,
    .models_why = "the exact PDE has no matrices",
    .default_model = PL_MODEL_AMM,
    .options = options,
};

typedef struct export_args {
    pl_export_options eo;
    int format_given;
    const char *out_name[MAX_OUTPUTS];
    int n_out;
} export_args;

static int export_option(void *user, int id, const char *arg)
{
    export_args *a = user;
    switch (id) {
    case OPT_FORMAT:
        a->format_given = 1;
        if (!strcmp(arg, "mat")) a->eo.format = PL_EXPORT_MAT;
        else if (!strcmp(arg, "json")) a->eo.format = PL_EXPORT_JSON;
        else if (!strcmp(arg, "csv")) a->eo.format = PL_EXPORT_CSV;
        else return cli_fail(CLI_USAGE, "--format = %s: unknown (allowed: mat, json, csv)", arg);
        return 0;
    case OPT_MAXDENSE: return cli_parse_int("--max-dense", arg, 2, 100000, &a->eo.max_dense_states);
    case OPT_SECOND: a->eo.second_order_only = 1; return 0;
    case OPT_MODAL: return cli_parse_int("--modal", arg, 1, 1000000, &a->eo.modal_order);
    case OPT_TS: return cli_parse_double("--sample-time", arg, 1e-12, 1e6, &a->eo.sample_time);
    case OPT_OUTPUTS:
        if (a->n_out >= MAX_OUTPUTS) return cli_fail(CLI_USAGE, "--output given more than %d times", MAX_OUTPUTS);
        a->out_name[a->n_out++] = arg;
        return 0;
    default: return cli_fail(CLI_RUNTIME, "internal error: export option %d", id);
    }
}

/* A device, FIFO or stdout as the target: the library writes a private temporary file, which
 * is then copied to the target, so that a write error names it with its reason. */

int cmd_export(int argc, char **argv)
{
    export_args a = {.format_given = 0, .n_out = 0};
    cli_export_options(&a.eo);
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, export_option, &a);
    if (rc) return rc;
    pl_export_options *eo = &a.eo;
    const char *path = c.out;
    static const char *const format_name[] = {"mat", "json", "csv"};
    if (!a.format_given) return cli_usage(&c, "--format is required (allowed: mat, json, csv)");
    if (!path) return cli_usage(&c, "-o FILE is required");
    char what[32], allowed[64];
    snprintf(what, sizeof what, "--format %s", format_name[eo->format]);
    snprintf(allowed, sizeof allowed, "%s", eo->format == PL_EXPORT_CSV ? "a folder name without .json or .mat"
                                            : eo->format == PL_EXPORT_JSON ? "FILE.json, or - for stdout" : "FILE.mat");
    if (cli_check_extension(&c, path, format_name[eo->format], what, allowed)) return CLI_USAGE;
    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    pl_system *s = NULL;
    rc = cli_setup_system(&c, &p, &s);
    if (rc) return rc;
    pl_error e = {0};
    pl_output *yo[MAX_OUTPUTS] = {0};
    for (int k = 0; k < a.n_out && !rc; k++)
        if (pl_output_parse(s, a.out_name[k], &yo[k], &e)) rc = cli_fail(CLI_USAGE, "--%s", e.message);
    eo->outputs = (const pl_output *const *)yo;
    eo->n_outputs = a.n_out;
    if (!rc && pl_export(s, eo, path, &e)) rc = cli_report(&e);
    if (!rc && strcmp(path, "-")) {
        int n = pl_system_ndof(s);
        char states[64] = " (2x as states)";
        if (eo->modal_order > 0) snprintf(states, sizeof states, " (%d modal states)", 2 * (eo->modal_order + 1));
        if (eo->second_order_only) states[0] = 0;
        fprintf(stderr, "piezolink: wrote %s: %d coordinates q%s%s, %d inputs, %d outputs\n", path, n, states,
                eo->sample_time > 0.0 ? ", discrete" : "", pl_system_ninputs(s), pl_system_noutputs(s) + a.n_out);
    }
    for (int k = 0; k < a.n_out; k++) pl_output_free(yo[k]);
    pl_system_free(s);
    return rc;
}
