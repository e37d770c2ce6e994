/* piezolink reproduce: the paper's tables and figures regenerated into one folder with an HTML
 * page (issue 7). Progress goes to stderr, one line per artefact with its wall time. */
#include "cli.h"

#include <string.h>

static void help(FILE *out)
{
    fprintf(out,
            "usage: piezolink reproduce [-o DIR] [--quick] [-c FILE] [--set SECTION.KEY=VALUE ...]\n"
            "Regenerates the paper on the built-in Table 1 robot (or the parameters of -c/--set) into\n"
            "DIR (default report/): Tables 1-3 beside the paper's values with the errata, Figs. 4-9,\n"
            "the exact natural frequencies with the convergence of the AMM and FEM, a stability map and\n"
            "the mode shapes, as index.html (open it in a browser), PNG figures with their CSV data and\n"
            "gnuplot scripts, the tables as CSV and summary.json. --quick uses coarser grids and looser\n"
            "tolerances (a few seconds). Needs gnuplot; without it the data and scripts are written and\n"
            "the exit status is 1.\n");
}

static void progress(const char *artefact, double seconds, void *user)
{
    (void)user;
    fprintf(stderr, "reproduce: %-78s %7.2f s\n", artefact, seconds);
}

enum { OPT_QUICK = CLI_OPT_FIRST_FREE };

int cmd_reproduce(int argc, char **argv)
{
    static const struct option opts[] = {CLI_COMMON_LONG_OPTIONS, {"output", required_argument, 0, 'o'},
                                         {"quick", no_argument, 0, OPT_QUICK}, {0, 0, 0, 0}};
    cli_setup c;
    cli_setup_init(&c, PL_MODEL_AMM, 4);
    pl_report_options ro;
    pl_report_options_default(&ro);
    int opt;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "c:o:h", opts, NULL)) != -1) {
        if (opt == 'h') {
            help(stdout);
            return CLI_OK;
        }
        if (opt == 'o') {
            if (!*optarg) return cli_fail(CLI_USAGE, "-o = '': empty folder name (allowed: a folder path)");
            ro.out_dir = optarg;
            continue;
        }
        if (opt == OPT_QUICK) {
            ro.quick = 1;
            continue;
        }
        int r = cli_setup_option(&c, opt, optarg);
        if (r < 0) return CLI_USAGE;
        if (r == 0 || opt == CLI_OPT_MODEL || opt == CLI_OPT_MODES || opt == CLI_OPT_ELEMENTS ||
            opt == CLI_OPT_MAGNETIC || opt == CLI_OPT_JSON) {
            help(stderr);
            return CLI_USAGE;
        }
    }
    if (optind < argc) return cli_fail(CLI_USAGE, "reproduce: unexpected argument '%s'", argv[optind]);
    pl_params p;
    int rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    char label[4200];
    if (c.config) snprintf(label, sizeof label, "%s%s", c.config, c.n_sets ? " with --set overrides" : "");
    else snprintf(label, sizeof label, "the built-in Table 1 robot%s", c.n_sets ? " with --set overrides" : "");
    ro.config_label = label;
    ro.progress = progress;
    pl_error e = {0};
    pl_status st = pl_reproduce(&p, &ro, &e);
    if (st) return cli_report(&e); /* bad folder: 2; gnuplot missing or failing, solver failure: 1 */
    fprintf(stderr, "reproduce: report written to %s/index.html\n", ro.out_dir);
    return CLI_OK;
}
