/* piezolink bode: frequency response of the linearized system at rest. */
#include "cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PL_PI_CLI 3.14159265358979323846

enum { OPT_INPUT = CLI_OPT_FIRST_FREE, OPT_OUTPUT, OPT_FMIN, OPT_FMAX, OPT_POINTS, OPT_SUMMARY, OPT_WITH_MU, OPT_JOBS };

static const cli_option options[] = {
    {.shared = CLI_OPT_CONFIG},
    {.shared = CLI_OPT_SET},
    {.shared = CLI_OPT_MODEL},
    {.shared = CLI_OPT_MODES},
    {.shared = CLI_OPT_ELEMENTS},
    {.shared = CLI_OPT_MAGNETIC},
    {.name = "input", .id = OPT_INPUT, .metavar = "torque|patch:K|tipforce", .deflt = "required",
     .help = "the input u: hub torque (N m), voltage on patch K (V) or tip force (N)"},
    {.name = "output", .id = OPT_OUTPUT, .metavar = "NAME", .deflt = "required",
     .help = "the output y: theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, charge:K, "
             "voltage:K (see Outputs; pde: theta, tip, strain, charge:K)"},
    {.name = "fmin", .id = OPT_FMIN, .metavar = "F", .deflt = "0.1", .unit = "Hz", .help = "lowest frequency"},
    {.name = "fmax", .id = OPT_FMAX, .metavar = "F", .deflt = "1e13", .unit = "Hz", .help = "highest frequency"},
    {.name = "points", .id = OPT_POINTS, .metavar = "N", .deflt = "400", .help = "log-spaced frequencies"},
    {.name = "jobs", .short_name = 'j', .id = OPT_JOBS, .metavar = "N", .deflt = "1",
     .help = "threads the frequencies are spread over (the same values for any N; not with --with-mu)"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    {.name = "with-mu", .id = OPT_WITH_MU, .deflt = "off", .help = "the PDE with the magnetic term mu_L",
     .models = CLI_PDE},
    {.shared = CLI_OPT_OUTPUT, .help = "write the CSV (with --json: the JSON) to FILE (- for stdout)"},
    {.shared = CLI_OPT_JSON, .help = "JSON instead of CSV (on stdout, or to -o FILE), numbers with %.17g"},
    {.name = "summary", .id = OPT_SUMMARY, .deflt = "off",
     .help = "print the resonance (|G| maxima) and anti-resonance (minima) frequencies, refined by a "
             "parabola in log f (the CSV then only with -o)"},
    {.shared = CLI_OPT_PLOT, .help = "also draw the Bode diagram (see Plot)"},
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "bode",
    .synopsis = "--input IN --output OUT [OPTIONS]",
    .about = "Frequency response G(j 2 pi f) of the model linearized at rest, at log-spaced f (Hz).\n"
             "Defaults: the AMM with 10 modes, the FEM with 16 elements (as in every command; earlier\n"
             "versions of bode used 10 elements).\n",
    .notes = "Outputs: theta (rad), tip w(L) (m), strain at the root or strain@X at x = X m (outer\n"
             "surface of the upper layer), hub_rate (rad/s), tip_abs L theta + w(L) (m), tip_acc its\n"
             "acceleration (m/s^2), charge:K of patch K (C), voltage:K of a sensor or both patch K (V).\n"
             "Output: CSV columns f_Hz,mag_dB,phase_deg,re,im (phase unwrapped, continuous); an exact\n"
             "undamped resonance is written as nan (with a note on stderr). -o FILE.json needs --json,\n"
             "and -o FILE.csv is refused with it.\n"
             "Plot: --plot FILE.png|.svg|.pdf draws the magnitude in dB over the phase in deg against a\n"
             "log frequency axis (1000 x 800 px; resonances written as nan leave a gap) with gnuplot,\n"
             "with FILE.csv and FILE.gp (its data and script) beside it; when -o names one of these, the\n"
             "figure's files are FILE.plot.png|.svg|.pdf, FILE.plot.csv and FILE.plot.gp.\n"
             "Exit status: 0 ok, 1 a numerical failure or gnuplot missing or failing (the CSV and\n"
             "script are kept, the response is still written), 2 bad input or an output that cannot be\n"
             "written (the file named, with the reason; no partial file).\n",
    .models = CLI_ALL_MODELS,
    .default_model = PL_MODEL_AMM,
    .options = options,
};

typedef struct bode_args {
    const char *in_s, *out_s;
    double fmin, fmax;
    int points, summary, with_mu;
    int jobs; /* --jobs: threads over the frequencies */
} bode_args;

static int bode_option(void *user, int id, const char *arg)
{
    bode_args *a = user;
    switch (id) {
    case OPT_INPUT: a->in_s = arg; return 0;
    case OPT_OUTPUT: a->out_s = arg; return 0;
    case OPT_FMIN: return cli_parse_double("--fmin", arg, 1e-12, 1e18, &a->fmin);
    case OPT_FMAX: return cli_parse_double("--fmax", arg, 1e-12, 1e18, &a->fmax);
    case OPT_POINTS: return cli_parse_int("--points", arg, 1, 10000000, &a->points);
    case OPT_JOBS: return cli_parse_int("--jobs", arg, 1, 256, &a->jobs);
    case OPT_SUMMARY: a->summary = 1; return 0;
    case OPT_WITH_MU: a->with_mu = 1; return 0;
    default: return cli_fail(CLI_RUNTIME, "internal error: bode option %d", id);
    }
}

/* Symbol (gnuplot enhanced text) and SI unit of an input or output named as on the command line. */
static void signal_name(const char *v, int is_input, char *sym, size_t len, const char **unit)
{
    const char *s;
    if (is_input) {
        if (!strcmp(v, "torque")) s = "tau", *unit = "N m";
        else if (!strcmp(v, "tipforce")) s = "F_{tip}", *unit = "N";
        else s = "V", *unit = "V"; /* patch:K */
    } else {
        if (!strcmp(v, "theta")) s = "theta", *unit = "rad";
        else if (!strcmp(v, "tip")) s = "w(L)", *unit = "m";
        else if (!strcmp(v, "strain")) s = "root strain", *unit = "";
        else if (!strncmp(v, "strain@", 7)) s = "strain", *unit = "";
        else if (!strcmp(v, "hub_rate")) s = "theta'", *unit = "rad/s";
        else if (!strcmp(v, "tip_abs")) s = "y(L)", *unit = "m";
        else if (!strcmp(v, "tip_acc")) s = "y''(L)", *unit = "m/s^2";
        else if (!strncmp(v, "voltage:", 8)) s = "V", *unit = "V";
        else s = "Q", *unit = "C"; /* charge:K */
    }
    const char *colon = strchr(v, ':'); /* patch:K, charge:K: K as a subscript */
    if (!colon && strchr(v, '@')) colon = strchr(v, '@'); /* strain@X: at x = X */
    if (colon) snprintf(sym, len, "%s_{%s}", s, colon + 1);
    else snprintf(sym, len, "%s", s);
}

/* --plot: the Bode diagram of the computed response (plot.c, two aligned panels). */
static int draw_bode(const cli_setup *c, const pl_system *s, const char *in_s, const char *out_s,
                     int with_mu, const double *f, const double *db, const double *ph, int n)
{
    char label[160], title[260], ylabel[160], isym[32], osym[32];
    const char *iu, *ou;
    signal_name(in_s, 1, isym, sizeof isym, &iu);
    signal_name(out_s, 0, osym, sizeof osym, &ou);
    const char *model = cli_model_name(c->model.kind);
    if (s) {
        int size = pl_system_size(s);
        const pl_model_options *bo = pl_system_options(s);
        char spin[48] = "";
        if (bo->spin_rate != 0.0)
            snprintf(spin, sizeof spin, ", spin %.6g rad/s%s", bo->spin_rate, bo->stiffening ? ", stiffened" : "");
        snprintf(label, sizeof label, "%s, %d %s%s", model, size, c->model.kind == PL_MODEL_AMM ? "modes" : "elements",
                 spin);
    } else {
        snprintf(label, sizeof label, "%s, exact%s", model, with_mu ? ", with mu_L" : "");
    }
    snprintf(title, sizeof title, "Frequency response %s -> %s, %s", in_s, out_s, label);
    int paren = strchr(iu, ' ') != NULL; /* rad/(N m) */
    snprintf(ylabel, sizeof ylabel, "|%s/%s| (dB re 1%s%s/%s%s%s)", osym, isym, *ou ? " " : "", ou, paren ? "(" : "", iu,
             paren ? ")" : "");
    pl_plot_series ps = {label, f, db, ph, n, 0};
    pl_plot_options po;
    pl_plot_options_default(&po);
    po.title = title;
    po.xlabel = "frequency f (Hz)";
    po.ylabel = ylabel;
    po.height = 800; /* two panels */
    pl_error e = {0};
    char target[4096];
    int rc = cli_plot_target(c, target, sizeof target);
    return rc ? rc : pl_plot_bode(&ps, 1, &po, target, &e) ? cli_report(&e) : CLI_OK;
}

/* Input index as pl_system numbers them (torque, patches 1..p, tip force). */
static int parse_input(const char *v, const pl_params *p, int *out)
{
    int n_patches = p->n_patches;
    if (!strcmp(v, "torque")) *out = PL_IN_TORQUE;
    else if (!strcmp(v, "tipforce")) *out = 1 + n_patches;
    else if (!strncmp(v, "patch:", 6)) {
        int k;
        if (n_patches < 1)
            return cli_fail(CLI_USAGE, "--input = %s: the parameters define no patch (allowed: torque, tipforce)", v);
        if (cli_parse_int("--input patch", v + 6, 1, n_patches, &k)) return CLI_USAGE;
        if (p->patch[k - 1].role == PL_PATCH_SENSOR)
            return cli_fail(CLI_USAGE, "--input = %s: patch %d is an open-circuit sensor (role = sensor), not "
                            "an input (allowed: torque, tipforce, patch:K of an actuator or both patch)", v, k);
        *out = PL_IN_TORQUE + k;
    } else
        return cli_fail(CLI_USAGE, "--input = %s: unknown (allowed: torque, patch:K with K = 1..%d, tipforce)", v,
                        n_patches);
    return 0;
}

/* The named output of a finite model (*o), or the output index of the PDE (*out). */
static int parse_output(const char *v, const pl_system *s, int n_patches, pl_output **o, int *out)
{
    if (s) {
        pl_error e = {0};
        if (pl_output_parse(s, v, o, &e)) return cli_fail(CLI_USAGE, "--%s", e.message);
        return 0;
    }
    int k = 0;
    if (!strcmp(v, "theta")) *out = PL_OUT_THETA;
    else if (!strcmp(v, "tip")) *out = PL_OUT_TIP;
    else if (!strcmp(v, "strain")) *out = PL_OUT_STRAIN;
    else if (!strncmp(v, "charge:", 7)) {
        if (cli_parse_int("--output charge", v + 7, 1, n_patches > 0 ? n_patches : 1, &k)) return CLI_USAGE;
        if (k > n_patches) return cli_fail(CLI_USAGE, "--output = %s: the parameters define no patch", v);
        *out = PL_OUT_STRAIN + k;
    } else
        return cli_fail(CLI_USAGE, "--output = %s: not for --model pde (allowed there: theta, tip, strain, charge:K)", v);
    return 0;
}

/* Local extrema of |G| in dB, refined by a parabola through three points in (log10 f, dB). */
static int extrema(const double *f, const double *db, const int *sing, int n, int maxima, double *out, int max)
{
    int c = 0;
    for (int i = 0; i < n && c < max; i++) {
        if (sing[i]) {
            if (maxima) out[c++] = f[i]; /* an exact resonance */
            continue;
        }
        if (i == 0 || i == n - 1 || sing[i - 1] || sing[i + 1]) continue;
        double a = db[i - 1], b = db[i], d = db[i + 1];
        if (!isfinite(a) || !isfinite(b) || !isfinite(d)) continue;
        int is = maxima ? (b > a && b >= d) : (b < a && b <= d);
        if (!is) continue;
        double x0 = log10(f[i - 1]), x1 = log10(f[i]), x2 = log10(f[i + 1]);
        double den = (x0 - x1) * (x0 - x2) * (x1 - x2);
        double A = (x2 * (b - a) + x1 * (a - d) + x0 * (d - b)) / den;
        double B = (x2 * x2 * (a - b) + x1 * x1 * (d - a) + x0 * x0 * (b - d)) / den;
        double xv = (A != 0.0) ? -B / (2.0 * A) : x1;
        if (!(xv >= x0 && xv <= x2)) xv = x1;
        out[c++] = pow(10.0, xv);
    }
    return c;
}

int cmd_bode(int argc, char **argv)
{
    bode_args a = {NULL, NULL, 0.1, 1e13, 400, 0, 0, 1};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, bode_option, &a);
    if (rc) return rc;
    const char *in_s = a.in_s, *out_s = a.out_s, *path = c.out, *plot = c.plot;
    double fmin = a.fmin, fmax = a.fmax;
    int points = a.points, summary = a.summary, with_mu = a.with_mu, plot_rc = CLI_OK;
    if (!in_s) return cli_usage(&c, "--input is required (allowed: torque, patch:K, tipforce)");
    if (!out_s)
        return cli_usage(&c, "--output is required (allowed: theta, tip, strain, strain@X, hub_rate, tip_abs, "
                             "tip_acc, charge:K, voltage:K)");
    if (fmax < fmin || (points > 1 && fmax == fmin))
        return cli_fail(CLI_USAGE, "--fmax = %g: must exceed --fmin = %g", fmax, fmin);
    if (path && cli_check_extension(&c, path, c.json ? "json" : "csv", c.json ? "the JSON output of --json" : "the CSV output",
                                    c.json ? "FILE.json, or no --json for CSV" : "FILE.csv, or --json for JSON"))
        return CLI_USAGE;
    int pde = c.model.kind == PL_MODEL_PDE;

    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    pl_system *s = NULL;
    if (!pde) {
        rc = cli_setup_system(&c, &p, &s);
        if (rc) return rc;
    }
    int input = 0, output = 0;
    pl_output *yo = NULL;
    if (parse_input(in_s, &p, &input) || parse_output(out_s, s, p.n_patches, &yo, &output)) {
        pl_system_free(s);
        return CLI_USAGE;
    }
    pl_error e = {0};

    size_t n = (size_t)points;
    double *f = calloc(n, sizeof(double)), *re = calloc(n, sizeof(double)), *im = calloc(n, sizeof(double));
    double *db = calloc(n, sizeof(double)), *ph = calloc(n, sizeof(double));
    int *sing = calloc(n, sizeof(int));
    double *res = calloc(n + 1, sizeof(double)), *anti = calloc(n + 1, sizeof(double));
    if (!f || !re || !im || !db || !ph || !sing || !res || !anti) {
        rc = cli_fail(CLI_RUNTIME, "out of memory for %d frequencies", points);
        goto done;
    }
    for (int i = 0; i < points; i++)
        f[i] = points == 1 ? fmin : pow(10.0, log10(fmin) + (log10(fmax) - log10(fmin)) * i / (points - 1));
    if (points > 1) f[points - 1] = fmax;
    pl_status st = pde ? pl_pde_freqresp(&p, input, output, with_mu, f, points, re, im, sing, &e)
                       : pl_freqresp_output_threads(s, input, yo, f, points, a.jobs, re, im, sing, &e);
    if (st) {
        rc = cli_report(&e);
        goto done;
    }
    /* magnitude, and the phase unwrapped from a first value in [-180, 180). A jump of exactly
     * 180 deg (an undamped real response changing sign) goes down at a pole (|G| was rising)
     * and up at a zero, as the slightest damping would make it. */
    int have = 0, nsing = 0;
    double prev = 0.0;
    for (int i = 0; i < points; i++) {
        if (sing[i]) {
            db[i] = ph[i] = NAN;
            nsing++;
            fprintf(stderr, "piezolink: note: f = %.9g Hz is an undamped resonance: written as nan\n", f[i]);
            continue;
        }
        double mag = hypot(re[i], im[i]);
        db[i] = 20.0 * log10(mag);
        double a = atan2(im[i], re[i]) * 180.0 / PL_PI_CLI;
        if (!have) {
            if (a >= 180.0 - 1e-9) a -= 360.0;
        } else {
            double d = a - prev;
            d -= 360.0 * floor(d / 360.0 + 0.5); /* nearest branch, d in [-180, 180) */
            if (fabs(fabs(d) - 180.0) < 1e-6) {
                int j = i - 1;
                while (j > 0 && sing[j]) j--;
                int rising = j >= 1 && !sing[j - 1] && db[j] > db[j - 1];
                d = rising ? -180.0 : 180.0;
            }
            a = prev + d;
        }
        ph[i] = a;
        prev = a;
        have = 1;
    }
    int nres = extrema(f, db, sing, points, 1, res, points), nanti = extrema(f, db, sing, points, 0, anti, points);
    /* The figure first; a missing gnuplot still lets the response be written (exit 1 at the end). */
    if (plot) plot_rc = draw_bode(&c, s, in_s, out_s, with_mu, f, db, ph, points);

    if (c.json) {
        cJSON *doc = cJSON_CreateObject();
        cJSON_AddStringToObject(doc, "model", cli_model_name(c.model.kind));
        if (s) cJSON_AddNumberToObject(doc, "size", pl_system_size(s));
        cli_json_add_build(doc, s);
        cJSON_AddStringToObject(doc, "input", in_s);
        cJSON_AddStringToObject(doc, "output", out_s);
        cJSON *pts = cJSON_AddArrayToObject(doc, "points");
        for (int i = 0; i < points; i++) {
            cJSON *o = cJSON_CreateObject();
            cli_json_add_number(o, "f_Hz", f[i]);
            cli_json_add_number(o, "mag_dB", db[i]);
            cli_json_add_number(o, "phase_deg", ph[i]);
            cli_json_add_number(o, "re", re[i]);
            cli_json_add_number(o, "im", im[i]);
            cJSON_AddBoolToObject(o, "singular", sing[i]);
            cJSON_AddItemToArray(pts, o);
        }
        cJSON *r1 = cJSON_AddArrayToObject(doc, "resonances_Hz"), *r2 = cJSON_AddArrayToObject(doc, "antiresonances_Hz");
        for (int i = 0; i < nres; i++) cJSON_AddItemToArray(r1, cli_json_number(res[i]));
        for (int i = 0; i < nanti; i++) cJSON_AddItemToArray(r2, cli_json_number(anti[i]));
        if (!path) {
            rc = cli_json_emit(doc);
            goto done;
        }
        char *text = cJSON_Print(doc);
        cJSON_Delete(doc);
        pl_outfile *of = NULL;
        if (!text) {
            rc = cli_fail(CLI_RUNTIME, "out of memory writing JSON");
            goto done;
        }
        if ((rc = cli_outfile_open(path, &of)) != 0) {
            cJSON_free(text);
            goto done;
        }
        fprintf(pl_outfile_stream(of), "%s\n", text);
        cJSON_free(text);
        rc = cli_outfile_commit(of);
        goto done;
    }
    if (path || !summary) {
        pl_outfile *of = NULL;
        if ((rc = cli_outfile_open(path ? path : "-", &of)) != 0) goto done;
        FILE *fp = pl_outfile_stream(of);
        fprintf(fp, "f_Hz,mag_dB,phase_deg,re,im\n");
        for (int i = 0; i < points; i++) {
            if (sing[i]) fprintf(fp, "%.17g,nan,nan,nan,nan\n", f[i]);
            else fprintf(fp, "%.17g,%.17g,%.17g,%.17g,%.17g\n", f[i], db[i], ph[i], re[i], im[i]);
        }
        if ((rc = cli_outfile_commit(of)) != 0) goto done;
    }
    if (summary) {
        char lin[160] = "";
        if (s && pl_system_options(s)->spin_rate != 0.0) {
            lin[0] = ',', lin[1] = ' ';
            cli_linearization(s, lin + 2, sizeof lin - 2);
        }
        printf("# %s %s -> %s, %d points from %.6g to %.6g Hz%s\n", cli_model_name(c.model.kind), in_s, out_s,
               points, fmin, fmax, lin);
        printf("resonances_Hz");
        for (int i = 0; i < nres; i++) printf(" %.9g", res[i]);
        printf("\nantiresonances_Hz");
        for (int i = 0; i < nanti; i++) printf(" %.9g", anti[i]);
        printf("\n");
        if (nsing) printf("singular_points %d\n", nsing);
    }
    rc = cli_stdout_done();
done:
    if (rc == CLI_OK) rc = plot_rc;
    free(f);
    free(re);
    free(im);
    free(db);
    free(ph);
    free(sing);
    free(res);
    free(anti);
    pl_output_free(yo);
    pl_system_free(s);
    return rc;
}
