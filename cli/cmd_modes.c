/* piezolink modes: natural frequencies of the linearized system at rest. */
#include "cli.h"

#include <stdlib.h>
#include <string.h>

enum { OPT_COUNT = CLI_OPT_FIRST_FREE };
#define PLOT_MAX_SHAPES 8 /* distinct line styles of plot.c (they repeat after 8) */

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "count", .id = OPT_COUNT, .metavar = "K", .deflt = "5",
     .help = "frequencies to print, capped to the number of coordinates"},
    {.shared = CLI_OPT_JSON},
    {.shared = CLI_OPT_PLOT, .models = CLI_FINITE,
     .help = "also draw the shapes w(x) of the listed elastic modes (see Plot)"},
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "modes",
    .synopsis = "[OPTIONS]",
    .about = "Prints the first K natural frequencies (Hz and rad/s) of the model linearized at rest\n"
             "(K x = omega^2 M0 x), the rigid rotation of the free hub first (omega = 0); the full\n"
             "FEM marks its electrical modes. In stability case 2 (h12 above critical) elastic modes\n"
             "diverge: they are listed as 'divergent' with a negative omega, the divergence rate in\n"
             "1/s. With --spin-rate OMEGA the model is linearized about the steady spin instead\n"
             "(K - OMEGA^2 G): without --stiffening the frequencies fall and the modes diverge above\n"
             "the first clamped frequency; with it they rise. Defaults: the AMM with 10 modes, the\n"
             "FEM with 16 elements.\n",
    .notes = "Plot: --plot FILE.png|.svg|.pdf draws the shapes of the listed elastic modes (at most\n"
             "the first " CLI_STR(PLOT_MAX_SHAPES) ", each scaled to max |w| = 1, against x in m) with gnuplot, with\n"
             "FILE.csv and FILE.gp (its data and script) beside it. Elastic mode k of the plot is line\n"
             "k + 1 of the table.\n"
             "Exit status: 0 ok, 1 a numerical failure or gnuplot missing or failing (the CSV and\n"
             "script kept), 2 bad input or an output that cannot be written.\n",
    .models = CLI_ALL_MODELS,
    .default_model = PL_MODEL_AMM,
    .options = options,
};

typedef struct modes_args {
    int count;
} modes_args;

static int modes_option(void *user, int id, const char *arg)
{
    modes_args *a = user;
    (void)id; /* --count is the only one */
    return cli_parse_int("--count", arg, 1, 1000000, &a->count);
}

static const char *kind_of(const pl_mode_result *r, int j, int is_rigid)
{
    if (is_rigid) return "rigid";
    if (r && r->is_electrical[j]) return "electrical";
    return "elastic";
}

int cmd_modes(int argc, char **argv)
{
    modes_args a = {5};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, modes_option, &a);
    if (rc) return rc;
    pl_model_kind kind = c.model.kind;
    const char *plot = c.plot;
    int count = a.count, count_given = cli_given(&c, OPT_COUNT);
    pl_params p;
    rc = cli_setup_params(&c, &p);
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
    char lin[160];
    if (c.json) {
        cJSON *doc = cJSON_CreateObject();
        cJSON_AddStringToObject(doc, "model", model);
        if (kind == PL_MODEL_AMM) cJSON_AddNumberToObject(doc, "modes", size);
        else if (kind != PL_MODEL_PDE) cJSON_AddNumberToObject(doc, "elements", size);
        if (kind != PL_MODEL_PDE) cJSON_AddNumberToObject(doc, "ndof", ndof);
        cli_json_add_build(doc, s);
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
            printf("# natural frequencies, model %s (%d %s, %d coordinates), %s\n", model, size,
                   kind == PL_MODEL_AMM ? "modes" : "elements", ndof, cli_linearization(s, lin, sizeof lin));
        printf("%-5s %-22s %-22s %s\n", "mode", "freq_Hz", "omega_rad_s", "kind");
        for (int j = 0; j < count; j++) {
            const char *k = kind_of(rp, j, j == 0 && omega[0] == 0.0);
            printf("%-5d %-22.12g %-22.12g %s\n", j + 1, freq[j], omega[j],
                   omega[j] < 0.0 ? "divergent (rate 1/s)" : k);
        }
        rc = cli_stdout_done();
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
            snprintf(title, sizeof title, "Elastic mode shapes, model %s (%d %s), %s", model, size,
                     kind == PL_MODEL_AMM ? "modes" : "elements", cli_linearization(s, lin, sizeof lin));
            pl_plot_options po;
            pl_plot_options_default(&po);
            po.title = title;
            char target[4096];
            rc = cli_plot_target(&c, target, sizeof target);
            if (!rc && pl_plot_mode_shapes(s, elastic, 201, &po, target, &e)) rc = cli_report(&e);
        }
    }
    if (kind == PL_MODEL_PDE) free(omega);
    pl_mode_result_free(&res);
    pl_system_free(s);
    return rc;
}
