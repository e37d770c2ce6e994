/* piezolink reproduce: the paper's tables and figures regenerated into one folder with an HTML
 * page. Progress goes to stderr, one line per artefact with its wall time. */
#include "cli.h"

#include <string.h>

#define ALL_MODELS "reproduce runs every model of the paper at its own sizes"

enum { OPT_QUICK = CLI_OPT_FIRST_FREE };

static const cli_option options[] = {
    {.shared = CLI_OPT_CONFIG},
    {.shared = CLI_OPT_SET},
    {.shared = CLI_OPT_OUTPUT, .metavar = "DIR", .deflt = "report",
     .help = "the folder of the report (created if missing; its parent must exist)"},
    {.name = "quick", .id = OPT_QUICK, .deflt = "off",
     .help = "coarser grids and looser tolerances (a few seconds)"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_HELP},
    {.shared = CLI_OPT_MODEL, .refuse = ALL_MODELS},
    {.shared = CLI_OPT_MODES, .refuse = ALL_MODELS},
    {.shared = CLI_OPT_ELEMENTS, .refuse = ALL_MODELS},
    {.shared = CLI_OPT_MAGNETIC, .refuse = ALL_MODELS},
    {.shared = CLI_OPT_JSON, .refuse = "the report holds summary.json"},
    {0},
};

static const cli_spec spec = {
    .name = "reproduce",
    .synopsis = "[OPTIONS]",
    .about = "Regenerates the paper on the built-in Table 1 robot (or the parameters of -c/--set) into\n"
             "DIR: Tables 1-3 beside the paper's values with the errata, Figs. 4-9, the exact natural\n"
             "frequencies with the convergence of the AMM and FEM, a stability map and the mode shapes,\n"
             "as index.html (open it in a browser), PNG figures with their CSV data and gnuplot\n"
             "scripts, the tables as CSV and summary.json. The damping options (or [damping] of -c)\n"
             "damp the AMM and FEM of the control-range views of Figs. 6-9; the paper's figures stay\n"
             "undamped.\n",
    .notes = "Exit status: 0 ok, 1 gnuplot missing or failing (the data and scripts are written) or a\n"
             "solver failure, 2 bad input or a folder that cannot be written.\n",
    .options = options,
};

static void progress(const char *artefact, double seconds, void *user)
{
    (void)user;
    fprintf(stderr, "reproduce: %-78s %7.2f s\n", artefact, seconds);
}

static int reproduce_option(void *user, int id, const char *arg)
{
    (void)id; /* --quick is the only one */
    (void)arg;
    ((pl_report_options *)user)->quick = 1;
    return 0;
}

int cmd_reproduce(int argc, char **argv)
{
    pl_report_options ro;
    pl_report_options_default(&ro);
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, reproduce_option, &ro);
    if (rc) return rc;
    if (c.out) {
        if (!strcmp(c.out, "-")) return cli_fail(CLI_USAGE, "-o = -: not a folder (allowed: a folder path)");
        ro.out_dir = c.out;
    }
    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    char label[4200];
    if (c.config) snprintf(label, sizeof label, "%s%s", c.config, c.n_sets ? " with --set overrides" : "");
    else snprintf(label, sizeof label, "the built-in Table 1 robot%s", c.n_sets ? " with --set overrides" : "");
    ro.config_label = label;
    pl_model_options mo;
    rc = cli_model_build_options(&c, &mo);
    if (rc) return rc;
    ro.damping = mo.damping;
    ro.progress = progress;
    pl_error e = {0};
    pl_status st = pl_reproduce(&p, &ro, &e);
    if (st) return cli_report(&e); /* bad folder: 2; gnuplot missing or failing, solver failure: 1 */
    fprintf(stderr, "reproduce: report written to %s/index.html\n", ro.out_dir);
    return CLI_OK;
}
