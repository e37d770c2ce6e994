/* piezolink bode: frequency response of the linearized system at rest (issue 6, item 2). */
#define _XOPEN_SOURCE 700 /* realpath */
#include "cli.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>


#define PL_PI_CLI 3.14159265358979323846

static void help(FILE *out)
{
    fprintf(out,
            "usage: piezolink bode --model amm|fem|fem-full|pde [--modes N | --elements N]\n"
            "         --input torque|patch:K|tipforce --output theta|tip|strain|charge:K\n"
            "         [--fmin 0.1] [--fmax 1e13] [--points 400] [--damping-beta B] [--with-mu]\n"
            "         [-o FILE] [--json] [--summary] [--plot FILE.png|.svg|.pdf] [-c FILE]\n"
            "         [--set SECTION.KEY=VALUE ...]\n"
            "Frequency response G(j 2 pi f) of the model linearized at rest, at log-spaced f (Hz).\n"
            "CSV columns f_Hz,mag_dB,phase_deg,re,im (phase unwrapped, continuous); an exact undamped\n"
            "resonance is written as nan (with a note on stderr). --summary lists the resonance\n"
            "(|G| maxima) and anti-resonance (minima) frequencies, refined by a parabola in log f.\n"
            "Defaults: 10 modes (amm), 10 elements (fem, fem-full). charge:K is the full FEM's patch\n"
            "charge. --damping-beta B adds D = B K (s). --with-mu: the PDE with mu_L (pde only).\n"
            "--plot FILE also draws the Bode diagram with gnuplot (magnitude in dB over the phase in\n"
            "deg, log frequency axis, 1000 x 800 px; resonances written as nan leave a gap), with\n"
            "FILE.csv and FILE.gp (its data and script) beside it; exit 1 if gnuplot is missing or\n"
            "fails (the CSV and script are kept, the response is still written).\n");
}

enum { OPT_INPUT = CLI_OPT_FIRST_FREE, OPT_OUTPUT, OPT_FMIN, OPT_FMAX, OPT_POINTS, OPT_BETA,
       OPT_SUMMARY, OPT_WITH_MU, OPT_PLOT };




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
        else s = "Q", *unit = "C"; /* charge:K */
    }
    const char *colon = strchr(v, ':'); /* patch:K, charge:K: K as a subscript */
    if (colon) snprintf(sym, len, "%s_{%s}", s, colon + 1);
    else snprintf(sym, len, "%s", s);
}

/* --plot: the Bode diagram of the computed response (plot.c, two aligned panels). */
static int draw_bode(const char *plot, const cli_setup *c, const pl_system *s, const char *in_s, const char *out_s,
                     int with_mu, const double *f, const double *db, const double *ph, int n)
{
    char label[96], title[200], ylabel[160], isym[32], osym[32];
    const char *iu, *ou;
    signal_name(in_s, 1, isym, sizeof isym, &iu);
    signal_name(out_s, 0, osym, sizeof osym, &ou);
    const char *model = cli_model_name(c->model.kind);
    if (s) {
        int size = pl_system_size(s);
        snprintf(label, sizeof label, "%s, %d %s", model, size, c->model.kind == PL_MODEL_AMM ? "modes" : "elements");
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
    return pl_plot_bode(&ps, 1, &po, plot, &e) ? cli_report(&e) : CLI_OK;
}

/* Input index as pl_system numbers them (torque, patches 1..p, tip force). */
static int parse_input(const char *v, int n_patches, int *out)
{
    if (!strcmp(v, "torque")) *out = PL_IN_TORQUE;
    else if (!strcmp(v, "tipforce")) *out = 1 + n_patches;
    else if (!strncmp(v, "patch:", 6)) {
        int k;
        if (n_patches < 1)
            return cli_fail(CLI_USAGE, "--input = %s: the parameters define no patch (allowed: torque, tipforce)", v);
        if (cli_parse_int("--input patch", v + 6, 1, n_patches, &k)) return CLI_USAGE;
        *out = PL_IN_TORQUE + k;
    } else
        return cli_fail(CLI_USAGE, "--input = %s: unknown (allowed: torque, patch:K with K = 1..%d, tipforce)", v,
                        n_patches);
    return 0;
}

static int parse_output(const char *v, const pl_system *s, int n_patches, int *out)
{
    if (!strcmp(v, "theta")) *out = PL_OUT_THETA;
    else if (!strcmp(v, "tip")) *out = PL_OUT_TIP;
    else if (!strcmp(v, "strain")) *out = PL_OUT_STRAIN;
    else if (!strncmp(v, "charge:", 7)) {
        int k;
        if (cli_parse_int("--output charge", v + 7, 1, n_patches > 0 ? n_patches : 1, &k)) return CLI_USAGE;
        char name[32];
        snprintf(name, sizeof name, "charge%d", k);
        int found = -1;
        for (int i = 0; s && i < pl_system_noutputs(s); i++)
            if (!strcmp(pl_system_output_name(s, i), name)) found = i;
        if (found < 0)
            return cli_fail(CLI_USAGE, "--output = %s: patch charges exist only for --model fem-full", v);
        *out = found;
    } else
        return cli_fail(CLI_USAGE, "--output = %s: unknown (allowed: theta, tip, strain, charge:K)", v);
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
    static const struct option opts[] = {
        CLI_COMMON_LONG_OPTIONS,
        {"input", required_argument, 0, OPT_INPUT},   {"output", required_argument, 0, OPT_OUTPUT},
        {"fmin", required_argument, 0, OPT_FMIN},     {"fmax", required_argument, 0, OPT_FMAX},
        {"points", required_argument, 0, OPT_POINTS}, {"damping-beta", required_argument, 0, OPT_BETA},
        {"summary", no_argument, 0, OPT_SUMMARY},     {"with-mu", no_argument, 0, OPT_WITH_MU},
        {"plot", required_argument, 0, OPT_PLOT},
        {0, 0, 0, 0}};
    cli_setup c;
    cli_setup_init(&c, PL_MODEL_AMM, 10);
    const char *in_s = NULL, *out_s = NULL, *path = NULL, *plot = NULL;
    double fmin = 0.1, fmax = 1e13, beta = 0.0;
    int points = 400, summary = 0, with_mu = 0, plot_rc = CLI_OK;
    int opt;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "c:o:h", opts, NULL)) != -1) {
        int r = cli_setup_option(&c, opt, optarg);
        if (r < 0) return CLI_USAGE;
        if (r > 0) continue;
        switch (opt) {
        case 'h': help(stdout); return CLI_OK;
        case 'o': path = optarg; break;
        case OPT_INPUT: in_s = optarg; break;
        case OPT_OUTPUT: out_s = optarg; break;
        case OPT_FMIN: if (cli_parse_double("--fmin", optarg, 1e-12, 1e18, &fmin)) return CLI_USAGE; break;
        case OPT_FMAX: if (cli_parse_double("--fmax", optarg, 1e-12, 1e18, &fmax)) return CLI_USAGE; break;
        case OPT_POINTS: if (cli_parse_int("--points", optarg, 1, 10000000, &points)) return CLI_USAGE; break;
        case OPT_BETA: if (cli_parse_double("--damping-beta", optarg, 0.0, 1e6, &beta)) return CLI_USAGE; break;
        case OPT_SUMMARY: summary = 1; break;
        case OPT_WITH_MU: with_mu = 1; break;
        case OPT_PLOT:
            if (cli_check_plot_path(optarg)) return CLI_USAGE;
            plot = optarg;
            break;
        default: help(stderr); return CLI_USAGE;
        }
    }
    if (optind < argc) return cli_fail(CLI_USAGE, "bode: unexpected argument '%s'", argv[optind]);
    if (!in_s) return cli_fail(CLI_USAGE, "bode: --input is required (allowed: torque, patch:K, tipforce)");
    if (!out_s) return cli_fail(CLI_USAGE, "bode: --output is required (allowed: theta, tip, strain, charge:K)");
    if (fmax < fmin || (points > 1 && fmax == fmin))
        return cli_fail(CLI_USAGE, "--fmax = %g: must exceed --fmin = %g", fmax, fmin);
    int pde = c.model.kind == PL_MODEL_PDE;
    if (pde && (c.modes_given || c.elements_given))
        return cli_fail(CLI_USAGE, "--modes/--elements: not for --model pde (the exact PDE has no size)");
    if (pde && beta != 0.0) return cli_fail(CLI_USAGE, "--damping-beta: not for --model pde (undamped)");
    if (!pde && with_mu) return cli_fail(CLI_USAGE, "--with-mu: only for --model pde");
    if (cli_check_plot_clash(plot, path)) return CLI_USAGE;

    pl_params p;
    int rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    pl_system *s = NULL;
    if (!pde) {
        c.model.damping.beta = beta;
        rc = cli_setup_system(&c, &p, &s);
        if (rc) return rc;
    }
    int input = 0, output = 0;
    if (parse_input(in_s, p.n_patches, &input) || parse_output(out_s, s, p.n_patches, &output)) {
        pl_system_free(s);
        return CLI_USAGE;
    }
    if (pde && output > PL_OUT_STRAIN) return cli_fail(CLI_USAGE, "--output = %s: not for --model pde", out_s);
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
                       : pl_freqresp(s, input, output, f, points, re, im, sing, &e);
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
    if (plot) plot_rc = draw_bode(plot, &c, s, in_s, out_s, with_mu, f, db, ph, points);

    if (c.json) {
        cJSON *doc = cJSON_CreateObject();
        cJSON_AddStringToObject(doc, "model", cli_model_name(c.model.kind));
        if (s) cJSON_AddNumberToObject(doc, "size", pl_system_size(s));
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
        pl_outfile *of;
        if (!text) {
            rc = cli_fail(CLI_RUNTIME, "out of memory writing JSON");
            goto done;
        }
        if (pl_outfile_open(path, &of, &e)) {
            cJSON_free(text);
            rc = cli_report(&e);
            goto done;
        }
        fprintf(pl_outfile_stream(of), "%s\n", text);
        cJSON_free(text);
        rc = pl_outfile_commit(of, &e) ? cli_report(&e) : CLI_OK;
        goto done;
    }
    if (path || !summary) {
        pl_outfile *of;
        if (pl_outfile_open(path ? path : "-", &of, &e)) {
            rc = cli_report(&e);
            goto done;
        }
        FILE *fp = pl_outfile_stream(of);
        fprintf(fp, "f_Hz,mag_dB,phase_deg,re,im\n");
        for (int i = 0; i < points; i++) {
            if (sing[i]) fprintf(fp, "%.17g,nan,nan,nan,nan\n", f[i]);
            else fprintf(fp, "%.17g,%.17g,%.17g,%.17g,%.17g\n", f[i], db[i], ph[i], re[i], im[i]);
        }
        if (pl_outfile_commit(of, &e)) {
            rc = cli_report(&e);
            goto done;
        }
    }
    if (summary) {
        printf("# %s %s -> %s, %d points from %.6g to %.6g Hz\n", cli_model_name(c.model.kind), in_s, out_s,
               points, fmin, fmax);
        printf("resonances_Hz");
        for (int i = 0; i < nres; i++) printf(" %.9g", res[i]);
        printf("\nantiresonances_Hz");
        for (int i = 0; i < nanti; i++) printf(" %.9g", anti[i]);
        printf("\n");
        if (nsing) printf("singular_points %d\n", nsing);
    }
    rc = CLI_OK;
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
    pl_system_free(s);
    return rc;
}
