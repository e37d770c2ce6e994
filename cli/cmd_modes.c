/* piezolink modes: natural frequencies of the linearized system at rest. */
#include "cli.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

enum { OPT_COUNT = CLI_OPT_FIRST_FREE, OPT_PLOT };
#define PLOT_MAX_SHAPES 8 /* distinct line styles of plot.c (they repeat after 8) */

static void help(FILE *out)
{
    fprintf(out,
            "usage: piezolink modes [--model amm|fem|fem-full|pde] [--modes N | --elements N]\n"
            "                       [--count K] [--magnetic element|root] [--json]\n"
            "                       [--plot FILE.png|.svg|.pdf] [-c FILE] [--set SECTION.KEY=VALUE ...]\n"
            "Prints the first K natural frequencies (Hz and rad/s) of the model linearized at rest\n"
            "(K x = omega^2 M0 x), the rigid rotation of the free hub first (omega = 0).\n"
            "  --model     amm (assumed modes, default), fem (reduced FEM), fem-full (FEM with the\n"
            "              electrical coordinates; electrical modes are marked), pde (exact)\n"
            "  --modes N   AMM modes (1 to %d, default 10)\n"
            "  --elements N  FEM elements (default 16)\n"
            "  --count K   frequencies to print (default 5, capped to the number of coordinates)\n"
            "  --plot FILE also draw the shapes w(x) of the listed elastic modes (at most %d, each\n"
            "              scaled to max |w| = 1, against x in m) with gnuplot; FILE.csv and FILE.gp\n"
            "              beside it; exit 1 if gnuplot is missing or fails (CSV and script kept).\n"
            "              Elastic mode k of the plot is line k + 1 of the table. Not for --model pde.\n"
            "In stability case 2 (h12 above critical) elastic modes diverge: they are listed as\n"
            "'divergent' with a negative omega, the divergence rate in 1/s.\n",
            PL_MAX_MODES, PLOT_MAX_SHAPES);
}


static const char *kind_of(const pl_mode_result *r, int j, int is_rigid)
{
    if (is_rigid) return "rigid";
    if (r && r->is_electrical[j]) return "electrical";
    return "elastic";
}

int cmd_modes(int argc, char **argv)
{
    static const struct option opts[] = {CLI_COMMON_LONG_OPTIONS,
                                         {"count", required_argument, 0, OPT_COUNT},
                                         {"plot", required_argument, 0, OPT_PLOT},
                                         {0, 0, 0, 0}};
    cli_setup c;
    cli_setup_init(&c, PL_MODEL_AMM, 10);
    const char *plot = NULL;
    int count = 5, count_given = 0, opt;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "c:h", opts, NULL)) != -1) {
        if (opt == 'h') {
            help(stdout);
            return CLI_OK;
        }
        if (opt == OPT_COUNT) {
            if (cli_parse_int("--count", optarg, 1, 1000000, &count)) return CLI_USAGE;
            count_given = 1;
            continue;
        }
        if (opt == OPT_PLOT) {
            if (cli_check_plot_path(optarg)) return CLI_USAGE;
            plot = optarg;
            continue;
        }
        int r = cli_setup_option(&c, opt, optarg);
        if (r < 0) return CLI_USAGE;
        if (r == 0) {
            help(stderr);
            return CLI_USAGE;
        }
    }
    if (optind < argc) return cli_fail(CLI_USAGE, "modes: unexpected argument '%s'", argv[optind]);
    pl_model_kind kind = c.model.kind;
    if ((kind == PL_MODEL_FEM || kind == PL_MODEL_FEM_FULL) && !c.elements_given) c.model.size = 16;
    if (kind == PL_MODEL_PDE && (c.modes_given || c.elements_given))
        return cli_fail(CLI_USAGE, "%s: not for --model pde (the exact model has no size)",
                        c.modes_given ? "--modes" : "--elements");
    if (kind == PL_MODEL_PDE && plot)
        return cli_fail(CLI_USAGE, "--plot = %s: not for --model pde (the exact frequencies come without mode "
                                   "shapes; allowed: --model amm, fem, fem-full)", plot);
    pl_params p;
    int rc = cli_setup_params(&c, &p);
    if (rc) return rc;

    pl_error e = {0};
    pl_system *s = NULL;
    pl_mode_result res = {0};
    double *omega = NULL, *freq = NULL;
    int ndof = 0;
    if (kind == PL_MODEL_PDE) {
        omega = calloc((size_t)count * 2, sizeof(double));
        if (!omega) return cli_fail(CLI_RUNTIME, "out of memory for %d frequencies", count);
        freq = omega + count;
        if (pl_pde_frequencies(&p, count, omega, &e)) {
            free(omega);
            return cli_report(&e);
        }
        for (int j = 0; j < count; j++) freq[j] = omega[j] / (2.0 * 3.14159265358979323846);
    } else {
        rc = cli_setup_system(&c, &p, &s);
        if (rc) return rc;
        ndof = pl_system_ndof(s);
        if (count > ndof) {
            if (count_given)
                fprintf(stderr, "piezolink: warning: --count = %d: the model has %d coordinates; "
                                "printing %d\n", count, ndof, ndof);
            count = ndof;
        }
        if (pl_modes(s, count, 0, &res, &e)) {
            pl_system_free(s);
            return cli_report(&e);
        }
        omega = res.omega_rad_s;
        freq = res.freq_hz;
    }
    const char *model = cli_model_name(kind);
    int size = kind == PL_MODEL_PDE ? 0 : c.model.size;
    const pl_mode_result *rp = kind == PL_MODEL_PDE ? NULL : &res;
    if (c.json) {
        cJSON *doc = cJSON_CreateObject();
        cJSON_AddStringToObject(doc, "model", model);
        if (kind == PL_MODEL_AMM) cJSON_AddNumberToObject(doc, "modes", size);
        else if (kind != PL_MODEL_PDE) cJSON_AddNumberToObject(doc, "elements", size);
        if (kind != PL_MODEL_PDE) cJSON_AddNumberToObject(doc, "ndof", ndof);
        cJSON *arr = cJSON_AddArrayToObject(doc, "frequencies");
        for (int j = 0; j < count; j++) {
            cJSON *m = cJSON_CreateObject();
            cJSON_AddNumberToObject(m, "index", j + 1);
            cli_json_add_number(m, "freq_hz", freq[j]);
            cli_json_add_number(m, "omega_rad_s", omega[j]);
            const char *k = kind_of(rp, j, j == 0 && omega[0] == 0.0);
            cJSON_AddStringToObject(m, "kind", omega[j] < 0.0 ? "divergent" : k);
            cJSON_AddItemToArray(arr, m);
        }
        rc = cli_json_emit(doc);
    } else {
        if (kind == PL_MODEL_PDE) printf("# natural frequencies, exact linearized PDE\n");
        else
            printf("# natural frequencies, model %s (%d %s, %d coordinates), linearized at rest\n",
                   model, size, kind == PL_MODEL_AMM ? "modes" : "elements", ndof);
        printf("%-5s %-22s %-22s %s\n", "mode", "freq_Hz", "omega_rad_s", "kind");
        for (int j = 0; j < count; j++) {
            const char *k = kind_of(rp, j, j == 0 && omega[0] == 0.0);
            printf("%-5d %-22.12g %-22.12g %s\n", j + 1, freq[j], omega[j],
                   omega[j] < 0.0 ? "divergent (rate 1/s)" : k);
        }
        rc = fflush(stdout) == 0 ? CLI_OK : cli_fail(CLI_RUNTIME, "standard output: write failed");
    }
    if (plot && rc == CLI_OK) { /* the shapes of the listed elastic modes (plot.c) */
        int elastic = 0;
        for (int j = 0; j < count; j++)
            if (omega[j] > 0.0 && !res.is_electrical[j]) elastic++;
        if (elastic == 0) {
            rc = cli_fail(CLI_USAGE, "--plot = %s: the listed modes include no elastic mode (use --count 2 or more)", plot);
        } else {
            if (elastic > PLOT_MAX_SHAPES) {
                fprintf(stderr, "piezolink: note: --plot = %s: drawing the first %d of the %d listed elastic modes\n",
                        plot, PLOT_MAX_SHAPES, elastic);
                elastic = PLOT_MAX_SHAPES;
            }
            char title[160];
            snprintf(title, sizeof title, "Elastic mode shapes, model %s (%d %s), linearized at rest", model, size,
                     kind == PL_MODEL_AMM ? "modes" : "elements");
            pl_plot_options po;
            pl_plot_options_default(&po);
            po.title = title;
            if (pl_plot_mode_shapes(s, elastic, 201, &po, plot, &e)) rc = cli_report(&e);
        }
    }
    if (kind == PL_MODEL_PDE) free(omega);
    pl_mode_result_free(&res);
    pl_system_free(s);
    return rc;
}
