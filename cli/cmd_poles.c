/* piezolink poles: the poles of the linearized model, mode by mode (pl_poles). */
#include "freq_cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { OPT_COUNT = CLI_OPT_FIRST_FREE, OPT_FMAX, OPT_DENSE };

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "count", .id = OPT_COUNT, .metavar = "K", .deflt = "5",
     .help = "modes whose poles are listed (two poles each), capped to the number of coordinates"},
    {.name = "fmax", .id = OPT_FMAX, .metavar = "F", .deflt = "none", .unit = "Hz",
     .help = "instead of --count: every mode with natural frequency up to F"},
    {.name = "dense", .id = OPT_DENSE, .deflt = "off",
     .help = "the dense QZ of the quadratic pencil even for classical damping (pl_poles PL_POLES_DENSE)"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    CLI_TABLE_OUTPUT_ROWS,
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "poles",
    .synopsis = "[OPTIONS]",
    .about = "Prints the poles s (rad/s) of the model linearized at rest (det(s^2 M + s D + K) = 0),\n"
             "mode by mode in the order of piezolink modes: the rigid rotation of the free hub is a\n"
             "double pole at 0, each elastic mode a conjugate pair (or two real poles when overdamped\n"
             "or divergent). Undamped the pairs are +-j omega with omega the natural frequencies of\n"
             "modes; with damping (--damping-*) they are the damped poles. Defaults: the AMM with 10\n"
             "modes, the FEM with 16 elements.\n",
    .notes = "Columns: pole, mode (as in modes), kind (rigid, elastic, electrical), freq_Hz = |s| / 2 pi\n"
             "(the natural frequency), omega_rad_s = |s|, zeta = -re / |s| (the damping ratio; nan at\n"
             "s = 0, -1 for the growing pole of a divergent mode), re_rad_s, im_rad_s. The same columns\n"
             "in CSV (-o FILE.csv, %.17g) and JSON (--json or -o FILE.json).\n"
             "Exit status: 0 ok, 1 a numerical failure, 2 bad input or an output that cannot be\n"
             "written (no partial file).\n",
    .models = CLI_FINITE,
    .models_why = "no poles of the PDE here (its natural frequencies: piezolink modes --model pde)",
    .default_model = PL_MODEL_AMM,
    .options = options,
};

typedef struct poles_args {
    int count, dense;
    double fmax;
} poles_args;

static int poles_option(void *user, int id, const char *arg)
{
    poles_args *a = user;
    switch (id) {
    case OPT_COUNT: return cli_parse_int("--count", arg, 1, 1000000, &a->count);
    case OPT_FMAX: return cli_parse_double("--fmax", arg, 0.0, 1e18, &a->fmax);
    case OPT_DENSE: a->dense = 1; return 0;
    default: return cli_fail(CLI_RUNTIME, "internal error: poles option %d", id);
    }
}

int cmd_poles(int argc, char **argv)
{
    poles_args a = {5, 0, -1.0};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, poles_option, &a);
    if (rc) return rc;
    if (cli_given(&c, OPT_COUNT) && cli_given(&c, OPT_FMAX))
        return cli_usage(&c, "--count and --fmax: give one of them (a number of modes, or a frequency)");
    cli_roots_format fmt;
    if ((rc = cli_roots_format_of(&c, &fmt)) != 0) return rc;
    pl_params p;
    if ((rc = cli_setup_params(&c, &p)) != 0) return rc;
    pl_system *s = NULL;
    if ((rc = cli_setup_system(&c, &p, &s)) != 0) return rc;
    int ndof = pl_system_ndof(s), count = a.count;
    if (count > ndof) {
        if (cli_given(&c, OPT_COUNT))
            fprintf(stderr, "piezolink: warning: --count = %d: the model has %d coordinates; listing %d modes\n", count,
                    ndof, ndof);
        count = ndof;
    }
    pl_error e = {0};
    pl_pole_result r = {0};
    pl_status st = a.fmax >= 0.0 && !a.dense ? pl_poles_upto(s, a.fmax, &r, &e)
                                             : pl_poles(s, a.fmax >= 0.0 ? ndof : count,
                                                        a.dense ? PL_POLES_DENSE : PL_POLES_AUTO, &r, &e);
    if (st) {
        pl_system_free(s);
        return cli_report(&e);
    }
    int n = r.count;
    if (a.fmax >= 0.0) { /* the modes whose natural frequency sqrt(|s1 s2|) is up to fmax */
        n = 0;
        while (n < r.count) {
            int m = n + 1 < r.count && r.mode[n + 1] == r.mode[n] ? 2 : 1;
            double wn = m == 2 ? sqrt(hypot(r.re[n], r.im[n]) * hypot(r.re[n + 1], r.im[n + 1]))
                               : hypot(r.re[n], r.im[n]);
            if (wn > 2.0 * 3.14159265358979323846 * a.fmax) break;
            n += m;
        }
    }
    const char **kind = calloc((size_t)n + 1, sizeof *kind);
    if (!kind) {
        pl_pole_result_free(&r);
        pl_system_free(s);
        return cli_fail(CLI_RUNTIME, "out of memory for %d poles", n);
    }
    for (int i = 0; i < n; i++) kind[i] = cli_pole_kind(r.kind[i]);
    cli_roots out = {.what = "poles", .n = n, .re = r.re, .im = r.im, .mode = r.mode, .kind = kind};
    char line[300];
    snprintf(out.title, sizeof out.title, "poles (rad/s), %s%s", cli_model_line(&c, s, line, sizeof line),
             r.method == PL_POLES_DENSE ? ", dense QZ" : "");
    if (fmt == CLI_ROOTS_JSON) {
        out.meta = cli_roots_meta(&c, s);
        cJSON_AddStringToObject(out.meta, "method", r.method == PL_POLES_DENSE ? "dense" : "modal");
    }
    rc = cli_roots_emit(&c, fmt, &out);
    free(kind);
    pl_pole_result_free(&r);
    pl_system_free(s);
    return rc;
}
