/* piezolink zeros: the transmission zeros of one input/output channel (pl_zeros_output). */
#include "freq_cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { OPT_INPUT = CLI_OPT_FIRST_FREE, OPT_OUTPUT, OPT_FMAX };

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "input", .id = OPT_INPUT, .metavar = "torque|patch:K|tipforce", .deflt = "required",
     .help = "the input u: hub torque, voltage on patch K or tip force"},
    {.name = "output", .id = OPT_OUTPUT, .metavar = "NAME", .deflt = "required",
     .help = "the output y: theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, charge:K, voltage:K"},
    {.name = "fmax", .id = OPT_FMAX, .metavar = "F", .deflt = "none", .unit = "Hz",
     .help = "list only the zeros with |s| / 2 pi up to F"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    CLI_TABLE_OUTPUT_ROWS,
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "zeros",
    .synopsis = "--input IN --output OUT [OPTIONS]",
    .about = "Prints the transmission zeros s (rad/s) of the channel IN -> OUT of the model linearized\n"
             "at rest: the finite generalized eigenvalues of [[s^2 M + s D + K, -b], [c, 0]], refined\n"
             "on the imaginary and real axes when undamped (exact to the model). When the input does\n"
             "not turn the hub (patch:K) or the output does not see the rigid rotation (tip, strain,\n"
             "charge:K, voltage:K), the rigid double pole is matched by a double zero at 0 (listed).\n"
             "An output on the rate or acceleration (hub_rate, tip_acc) has one or two more zeros at 0.\n"
             "The model's size is limited by the dense eigenproblem (" CLI_STR(PL_EXPORT_MAX_DENSE)
             " states).\n",
    .notes = "Columns: zero, kind (origin, imaginary, real, complex), freq_Hz = |s| / 2 pi,\n"
             "omega_rad_s = |s|, zeta = -re / |s| (nan at s = 0; -1 for a zero in the right half-plane\n"
             "on the real axis: non-minimum phase), re_rad_s, im_rad_s; sorted by |im|, then re\n"
             "descending. The same columns in CSV (-o FILE.csv) and JSON (--json or -o FILE.json, with\n"
             "relative_degree).\n"
             "A feedthrough (charge:K, voltage:K of the driven patch K) gives relative degree 0.\n"
             "Exit status: 0 ok, 1 a numerical failure, 2 bad input (a channel that is identically\n"
             "zero) or an output that cannot be written (no partial file).\n",
    .models = CLI_FINITE,
    .models_why = "the zeros come from the model's matrices (the PDE's antiresonances: bode --model pde "
                  "--summary)",
    .default_model = PL_MODEL_AMM,
    .options = options,
};

typedef struct zeros_args {
    const char *in_s, *out_s;
    double fmax;
} zeros_args;

static int zeros_option(void *user, int id, const char *arg)
{
    zeros_args *a = user;
    switch (id) {
    case OPT_INPUT: a->in_s = arg; return 0;
    case OPT_OUTPUT: a->out_s = arg; return 0;
    case OPT_FMAX: return cli_parse_double("--fmax", arg, 0.0, 1e18, &a->fmax);
    default: return cli_fail(CLI_RUNTIME, "internal error: zeros option %d", id);
    }
}

int cmd_zeros(int argc, char **argv)
{
    zeros_args a = {NULL, NULL, -1.0};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, zeros_option, &a);
    if (rc) return rc;
    if (!a.in_s) return cli_usage(&c, "--input is required (allowed: torque, patch:K, tipforce)");
    if (!a.out_s)
        return cli_usage(&c, "--output is required (allowed: theta, tip, strain, strain@X, hub_rate, tip_abs, "
                             "tip_acc, charge:K, voltage:K)");
    cli_roots_format fmt;
    if ((rc = cli_roots_format_of(&c, &fmt)) != 0) return rc;
    pl_params p;
    if ((rc = cli_setup_params(&c, &p)) != 0) return rc;
    int input;
    if (cli_freq_input(a.in_s, &p, &input)) return CLI_USAGE;
    pl_system *s = NULL;
    if ((rc = cli_setup_system(&c, &p, &s)) != 0) return rc;
    pl_error e = {0};
    pl_output *o = NULL;
    if (pl_output_parse(s, a.out_s, &o, &e)) {
        pl_system_free(s);
        return cli_fail(CLI_USAGE, "--%s", e.message);
    }
    pl_zero_result z = {0};
    if (pl_zeros_output(s, input, o, &z, &e)) {
        rc = cli_report(&e);
        goto done;
    }
    int n = z.count;
    if (a.fmax >= 0.0) /* sorted by |im|: a real zero beyond fmax may precede one within */
        for (int i = n = 0; i < z.count; i++)
            if (hypot(z.re[i], z.im[i]) <= 2.0 * 3.14159265358979323846 * a.fmax) {
                z.re[n] = z.re[i];
                z.im[n] = z.im[i];
                n++;
            }
    const char **kind = calloc((size_t)n + 1, sizeof *kind);
    if (!kind) {
        rc = cli_fail(CLI_RUNTIME, "out of memory for %d zeros", n);
        goto done;
    }
    for (int i = 0; i < n; i++) kind[i] = cli_zero_kind(z.re[i], z.im[i]);
    cli_roots out = {.what = "zeros", .n = n, .re = z.re, .im = z.im, .kind = kind};
    char line[300];
    snprintf(out.title, sizeof out.title, "transmission zeros (rad/s) %s -> %s, %s, relative degree %d", a.in_s,
             a.out_s, cli_model_line(&c, s, line, sizeof line), z.relative_degree);
    if (fmt == CLI_ROOTS_JSON) {
        out.meta = cli_roots_meta(&c, s);
        cJSON_AddStringToObject(out.meta, "input", a.in_s);
        cJSON_AddStringToObject(out.meta, "output", a.out_s);
        cJSON_AddNumberToObject(out.meta, "relative_degree", z.relative_degree);
    }
    rc = cli_roots_emit(&c, fmt, &out);
    free(kind);
done:
    pl_zero_result_free(&z);
    pl_output_free(o);
    pl_system_free(s);
    return rc;
}
