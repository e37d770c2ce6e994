/* piezolink export: the linearized model as matrices for MATLAB, Octave, Python (issue 6, item 3). */
#include "cli.h"

#include <string.h>

static void help(FILE *out)
{
    fprintf(out,
            "usage: piezolink export --model amm|fem|fem-full [--modes N | --elements N]\n"
            "         --format mat|json|csv -o FILE [--max-dense N] [--second-order]\n"
            "         [--damping-beta B] [-c FILE] [--set SECTION.KEY=VALUE ...]\n"
            "Writes the model linearized at rest: Mq, Dq, Kq, Bq, Cq (Mq q'' + Dq q' + Kq q = Bq u,\n"
            "y = Cq q, in the paper's coordinates q; sparse for the FEM; the reduced FEM also as KM, KC,\n"
            "KE) and the state space A, B, C, D with x = [q; q'], plus names and units of the states,\n"
            "inputs and outputs. mat: MAT5 (MATLAB, Octave, scipy.io.loadmat); json: one file (-o -\n"
            "for stdout); csv: FILE is a folder with one NAME.csv per matrix, names.csv and info.txt.\n"
            "The dense A is refused above --max-dense states (default %d): --second-order writes only\n"
            "the sparse second-order matrices, for any size. Defaults: 10 modes / 10 elements.\n",
            PL_EXPORT_MAX_DENSE);
}

enum { OPT_FORMAT = CLI_OPT_FIRST_FREE, OPT_MAXDENSE, OPT_SECOND, OPT_BETA };

int cmd_export(int argc, char **argv)
{
    static const struct option opts[] = {
        CLI_COMMON_LONG_OPTIONS,
        {"format", required_argument, 0, OPT_FORMAT}, {"max-dense", required_argument, 0, OPT_MAXDENSE},
        {"second-order", no_argument, 0, OPT_SECOND}, {"damping-beta", required_argument, 0, OPT_BETA},
        {0, 0, 0, 0}};
    cli_setup c;
    cli_setup_init(&c, PL_MODEL_AMM, 10);
    pl_export_options eo;
    pl_export_options_default(&eo);
    const char *path = NULL;
    int format_given = 0;
    double beta = 0.0;
    int opt;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "c:o:h", opts, NULL)) != -1) {
        int r = cli_setup_option(&c, opt, optarg);
        if (r < 0) return CLI_USAGE;
        if (r > 0) continue;
        switch (opt) {
        case 'h': help(stdout); return CLI_OK;
        case 'o': path = optarg; break;
        case OPT_FORMAT:
            format_given = 1;
            if (!strcmp(optarg, "mat")) eo.format = PL_EXPORT_MAT;
            else if (!strcmp(optarg, "json")) eo.format = PL_EXPORT_JSON;
            else if (!strcmp(optarg, "csv")) eo.format = PL_EXPORT_CSV;
            else return cli_fail(CLI_USAGE, "--format = %s: unknown (allowed: mat, json, csv)", optarg);
            break;
        case OPT_MAXDENSE:
            if (cli_parse_int("--max-dense", optarg, 2, 100000, &eo.max_dense_states)) return CLI_USAGE;
            break;
        case OPT_SECOND: eo.second_order_only = 1; break;
        case OPT_BETA: if (cli_parse_double("--damping-beta", optarg, 0.0, 1e6, &beta)) return CLI_USAGE; break;
        default: help(stderr); return CLI_USAGE;
        }
    }
    if (optind < argc) return cli_fail(CLI_USAGE, "export: unexpected argument '%s'", argv[optind]);
    if (!format_given) return cli_fail(CLI_USAGE, "export: --format is required (allowed: mat, json, csv)");
    if (!path) return cli_fail(CLI_USAGE, "export: -o FILE is required");
    if (c.json) return cli_fail(CLI_USAGE, "--json: not for export (use --format json)");
    if (c.model.kind == PL_MODEL_PDE)
        return cli_fail(CLI_USAGE, "--model = pde: the exact PDE has no matrices (allowed: amm, fem, fem-full)");
    pl_params p;
    int rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    c.model.damping.beta = beta;
    pl_system *s = NULL;
    rc = cli_setup_system(&c, &p, &s);
    if (rc) return rc;
    pl_error e = {0};
    if (pl_export(s, &eo, path, &e)) rc = cli_report(&e);
    else {
        int n = pl_system_ndof(s);
        if (strcmp(path, "-"))
            fprintf(stderr, "piezolink: wrote %s: %d coordinates q%s, %d inputs, %d outputs\n", path, n,
                    eo.second_order_only ? "" : " (2x as states)", pl_system_ninputs(s), pl_system_noutputs(s));
        rc = CLI_OK;
    }
    pl_system_free(s);
    return rc;
}
