/* piezolink bode: frequency responses of the linearized system at rest, every input-by-output
 * pair of one pass, on a log, linear or pole-refined grid; --summary gives the exact poles and
 * zeros in the range. */
#include "freq_cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PL_PI_CLI 3.14159265358979323846
#define BODE_MAX_SIGNALS 16 /* --input and --output given at most this often each */
#define BODE_PDE_MODES 64   /* PDE frequencies computed for the summary and the refined grid */

enum { OPT_INPUT = CLI_OPT_FIRST_FREE, OPT_OUTPUT, OPT_FMIN, OPT_FMAX, OPT_POINTS, OPT_SUMMARY, OPT_WITH_MU, OPT_GRID, OPT_JOBS };
enum { GRID_LOG, GRID_LINEAR, GRID_REFINED };

static const cli_option options[] = {
    CLI_MODEL_ROWS,
    {.name = "input", .id = OPT_INPUT, .metavar = "torque|patch:K|tipforce", .deflt = "required",
     .help = "the input u: hub torque (N m), voltage on patch K (V) or tip force (N); repeatable"},
    {.name = "output", .id = OPT_OUTPUT, .metavar = "NAME", .deflt = "required",
     .help = "the output y: theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, charge:K, "
             "voltage:K (see Outputs; pde: theta, tip, strain, charge:K); repeatable"},
    {.name = "fmin", .id = OPT_FMIN, .metavar = "F", .deflt = "0.1", .unit = "Hz", .help = "lowest frequency"},
    {.name = "fmax", .id = OPT_FMAX, .metavar = "F", .deflt = "auto", .unit = "Hz",
     .help = "highest frequency (auto: see Range)"},
    {.name = "points", .id = OPT_POINTS, .metavar = "N", .deflt = "400",
     .help = "frequencies of the grid (refined: of its log base)"},
    {.name = "grid", .id = OPT_GRID, .metavar = "log|linear|refined", .deflt = "log",
     .help = "log- or linearly spaced, or log-spaced plus points clustered at the exact poles and "
             "zeros (see Grid)"},
    {.name = "jobs", .short_name = 'j', .id = OPT_JOBS, .metavar = "N", .deflt = "1",
     .help = "threads over the frequencies (the output does not depend on N)"},
    CLI_DAMPING_ROWS,
    {.shared = CLI_OPT_STIFFENING},
    {.shared = CLI_OPT_SPIN_RATE},
    {.name = "with-mu", .id = OPT_WITH_MU, .deflt = "off", .help = "the PDE with the magnetic term mu_L",
     .models = CLI_PDE},
    {.shared = CLI_OPT_OUTPUT, .help = "write the CSV (with --json: the JSON) to FILE (- for stdout)"},
    {.shared = CLI_OPT_JSON, .help = "JSON instead of CSV (on stdout, or to -o FILE), numbers with %.17g"},
    {.name = "summary", .id = OPT_SUMMARY, .deflt = "off",
     .help = "print the exact resonances (poles) and antiresonances (zeros) in the range (see "
             "Summary; the CSV then only with -o)"},
    {.shared = CLI_OPT_PLOT, .help = "also draw the Bode diagram (see Plot)"},
    {.shared = CLI_OPT_DRY_RUN},
    {.shared = CLI_OPT_HELP},
    {0},
};

static const cli_spec spec = {
    .name = "bode",
    .synopsis = "--input IN --output OUT [OPTIONS]",
    .about = "Frequency response G(j 2 pi f) of the model linearized at rest, f in Hz. With several\n"
             "--input and --output, the whole input-by-output matrix in one pass (one factorization\n"
             "per frequency). Defaults: the AMM with 10 modes, the FEM with 16 elements.\n",
    .notes = "Outputs: theta (rad), tip w(L) (m), strain at the root or strain@X at x = X m (outer\n"
             "surface of the upper layer), hub_rate (rad/s), tip_abs L theta + w(L) (m), tip_acc its\n"
             "acceleration (m/s^2), charge:K of patch K (C), voltage:K of a sensor or both patch K (V).\n"
             "Output: CSV columns f_Hz,mag_dB,phase_deg,re,im (phase unwrapped, continuous); an exact\n"
             "undamped resonance is written as nan (with a note on stderr). Several pairs: f_Hz, then\n"
             "per pair (outputs in the order given, inputs within) OUT/IN_mag_dB, OUT/IN_phase_deg,\n"
             "OUT/IN_re, OUT/IN_im (e.g. tip/torque_mag_dB); JSON: \"pairs\", each with its input,\n"
             "output, points and summary. -o FILE.json needs --json, and -o FILE.csv is refused with it.\n"
             "Range: --fmax auto is 1.25 times the fifth elastic natural frequency (or the highest\n"
             "there is) rounded up to 1, 2 or 5 times a power of ten (200 Hz for the default FEM), and\n"
             "at least 10 --fmin.\n"
             "Grid: refined adds, around every pole and lightly damped zero (|re| < im) of the pairs\n"
             "with f_c = im / 2 pi in the range, the points f_c (1 +- 10^-k), k = 2..6: an undamped\n"
             "peak is drawn within 1e-6 of where it is (the PDE: around its natural frequencies).\n"
             "Summary: resonances_Hz, the natural frequencies |s| / 2 pi of the poles in the range\n"
             "(piezolink poles), and antiresonances_Hz, those of the lightly damped zeros (|re| < 0.1 im;\n"
             "piezolink zeros), with resonance_zeta and antiresonance_zeta when damped and real_zeros_rad_s or\n"
             "complex_zeros_rad_s (re,im) for the other zeros in the range; several pairs: one\n"
             "antiresonances_Hz:OUT/IN line (and so on) per pair. The PDE's resonances are exact, its\n"
             "antiresonances the sign changes of the real response between grid points refined by\n"
             "bisection. JSON: resonances_Hz and antiresonances_Hz the same.\n"
             "Plot: --plot FILE.png|.svg|.pdf draws the magnitude in dB over the phase in deg against a\n"
             "log frequency axis (1000 x 800 px; resonances written as nan leave a gap) with gnuplot,\n"
             "with FILE.csv and FILE.gp (its data and script) beside it; when -o names one of these, the\n"
             "figure's files are FILE.plot.png|.svg|.pdf, FILE.plot.csv and FILE.plot.gp. Several\n"
             "pairs: one figure per pair, FILE-OUT-IN.EXT (characters other than letters, digits, '.'\n"
             "and '_' written as '_').\n"
             "Exit status: 0 ok, 1 a numerical failure or gnuplot missing or failing (the CSV and\n"
             "script are kept, the response is still written), 2 bad input or an output that cannot be\n"
             "written (the file named, with the reason; no partial file).\n",
    .models = CLI_ALL_MODELS,
    .default_model = PL_MODEL_AMM,
    .options = options,
};

typedef struct bode_args {
    const char *in_s[BODE_MAX_SIGNALS], *out_s[BODE_MAX_SIGNALS];
    int ni, no;
    double fmin, fmax;
    int points, summary, with_mu, grid, jobs;
} bode_args;

static int bode_option(void *user, int id, const char *arg)
{
    bode_args *a = user;
    switch (id) {
    case OPT_INPUT:
    case OPT_OUTPUT: {
        int *n = id == OPT_INPUT ? &a->ni : &a->no;
        if (*n >= BODE_MAX_SIGNALS)
            return cli_fail(CLI_USAGE, "--%s = %s: given more than %d times", id == OPT_INPUT ? "input" : "output", arg,
                            BODE_MAX_SIGNALS);
        (id == OPT_INPUT ? a->in_s : a->out_s)[(*n)++] = arg;
        return 0;
    }
    case OPT_FMIN: return cli_parse_double("--fmin", arg, 0.0, 1e18, &a->fmin);
    case OPT_FMAX: return cli_parse_double("--fmax", arg, 1e-12, 1e18, &a->fmax);
    case OPT_POINTS: return cli_parse_int("--points", arg, 1, 10000000, &a->points);
    case OPT_JOBS: return cli_parse_int("--jobs", arg, 1, 256, &a->jobs);
    case OPT_SUMMARY: a->summary = 1; return 0;
    case OPT_WITH_MU: a->with_mu = 1; return 0;
    case OPT_GRID:
        if (!strcmp(arg, "log")) a->grid = GRID_LOG;
        else if (!strcmp(arg, "linear")) a->grid = GRID_LINEAR;
        else if (!strcmp(arg, "refined")) a->grid = GRID_REFINED;
        else return cli_fail(CLI_USAGE, "--grid = %s: unknown (allowed: log, linear, refined)", arg);
        return 0;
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

/* The figure's path for one pair of several: FILE-OUT-IN.EXT from FILE.EXT, the names with
 * characters other than letters, digits, '.' and '_' as '_'. */
static void pair_target(const char *target, const char *out_s, const char *in_s, char *buf, size_t len)
{
    const char *dot = strrchr(target, '.');
    size_t stem = dot ? (size_t)(dot - target) : strlen(target);
    char names[2][80];
    const char *src[2] = {out_s, in_s};
    for (int k = 0; k < 2; k++) {
        size_t i = 0;
        for (; src[k][i] && i + 1 < sizeof names[k]; i++) {
            char ch = src[k][i];
            int keep = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '.' ||
                       ch == '_';
            names[k][i] = keep ? ch : '_';
        }
        names[k][i] = '\0';
    }
    snprintf(buf, len, "%.*s-%s-%s%s", (int)stem, target, names[0], names[1], dot ? dot : "");
}

/* --plot: the Bode diagram of the computed response (plot.c, two aligned panels); `pair`: one
 * figure of several (its own file name). */
static int draw_bode(const cli_setup *c, const pl_system *s, const char *in_s, const char *out_s,
                     int with_mu, const double *f, const double *db, const double *ph, int n, int pair)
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
    char target[4096], named[4352];
    int rc = cli_plot_target(c, target, sizeof target);
    if (rc) return rc;
    if (pair) pair_target(target, out_s, in_s, named, sizeof named);
    return pl_plot_bode(&ps, 1, &po, pair ? named : target, &e) ? cli_report(&e) : CLI_OK;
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

/* Magnitude (dB) and phase (deg) of one pair, the phase unwrapped from a first value in
 * [-180, 180). A jump of exactly 180 deg (an undamped real response changing sign) goes down at
 * a pole (|G| was rising) and up at a zero, as the slightest damping would make it. */
static void mag_phase(const double *re, const double *im, const int *sing, int n, double *db, double *ph)
{
    int have = 0;
    double prev = 0.0;
    for (int i = 0; i < n; i++) {
        if (sing[i]) {
            db[i] = ph[i] = NAN;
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
}

/* 1, 2 or 5 times a power of ten at or above x > 0. */
static double round_125(double x)
{
    double e = pow(10.0, floor(log10(x))), m = x / e;
    return (m <= 1.0 ? 1.0 : m <= 2.0 ? 2.0 : m <= 5.0 ? 5.0 : 10.0) * e;
}

/* --fmax auto (see Range in the notes): from the fifth elastic natural frequency (Hz). */
static int auto_fmax(const pl_system *s, const pl_params *p, double fmin, double *fmax)
{
    pl_error e = {0};
    double f5 = 0.0;
    if (s) {
        pl_pole_result r;
        int ndof = pl_system_ndof(s);
        if (pl_poles(s, ndof < 7 ? ndof : 7, PL_POLES_AUTO, &r, &e)) return cli_report(&e);
        int seen = -1, elastic = 0;
        for (int i = 0; i < r.count && elastic < 5; i++) {
            if (r.kind[i] != PL_POLE_ELASTIC || r.mode[i] == seen) continue;
            seen = r.mode[i];
            int two = i + 1 < r.count && r.mode[i + 1] == r.mode[i];
            f5 = (two ? sqrt(hypot(r.re[i], r.im[i]) * hypot(r.re[i + 1], r.im[i + 1])) : hypot(r.re[i], r.im[i])) /
                 (2.0 * PL_PI_CLI);
            elastic++;
        }
        pl_pole_result_free(&r);
    } else {
        double om[6];
        if (pl_pde_frequencies(p, 6, om, &e)) return cli_report(&e);
        f5 = fabs(om[5]) / (2.0 * PL_PI_CLI);
    }
    *fmax = f5 > 0.0 ? round_125(1.25 * f5) : 100.0;
    if (*fmax < 10.0 * fmin) *fmax = 10.0 * fmin;
    return CLI_OK;
}

/* The exact natural frequencies of the PDE (Hz) up to fmax: *n of them, the rigid 0 left out. */
static int pde_poles(const pl_params *p, double fmax, double *hz, int *n)
{
    double om[BODE_PDE_MODES + 1];
    pl_error e = {0};
    if (pl_pde_frequencies(p, BODE_PDE_MODES + 1, om, &e)) return cli_report(&e);
    *n = 0;
    for (int k = 1; k <= BODE_PDE_MODES; k++)
        if (om[k] > 0.0 && om[k] / (2.0 * PL_PI_CLI) <= fmax) hz[(*n)++] = om[k] / (2.0 * PL_PI_CLI);
    return CLI_OK;
}

/* One input-output pair: its response, and its zeros in the range (summary, refined grid). */
typedef struct bode_pair {
    const char *in_s, *out_s;
    int input, output; /* output: the PDE's index */
    const pl_output *o;
    double *re, *im, *db, *ph;
    int *sing;
    pl_zero_result z;     /* finite models */
    char zeros_note[PL_ERROR_LEN]; /* why the zeros are unavailable ("" when they are) */
    double anti[BODE_PDE_MODES * 4]; /* the PDE's antiresonances (Hz) */
    int nanti;
} bode_pair;

/* G of the PDE at one frequency (real undamped): 0 ok, 1 singular, else an exit status. */
static int pde_at(const pl_params *p, const bode_pair *q, int with_mu, double f, double *g)
{
    double gi;
    int sg = 0;
    pl_error e = {0};
    if (pl_pde_freqresp(p, q->input, q->output, with_mu, &f, 1, g, &gi, &sg, &e)) return cli_report(&e) + 10;
    return sg;
}

static int cmp_pt(const void *x, const void *y)
{
    const double *a = x, *b = y;
    return (a[0] > b[0]) - (a[0] < b[0]);
}

/* The PDE's zeros: sign changes of its real response between neighbouring points of the grid and
 * of points 1e-7 either side of each natural frequency, where no natural frequency lies between,
 * refined by bisection on pl_pde_freqresp. Two zeros between neighbours are missed. */
static int pde_zeros(const pl_params *p, bode_pair *q, int with_mu, const double *f, int n, const double *pole_hz,
                     int npole)
{
    const int maxz = (int)(sizeof q->anti / sizeof q->anti[0]);
    double *pt = malloc(((size_t)n + 2 * (size_t)npole) * 2 * sizeof(double)); /* (f, G) */
    if (!pt) return cli_fail(CLI_RUNTIME, "out of memory");
    int m = 0, rc = 0;
    for (int i = 0; i < n; i++)
        if (!q->sing[i]) pt[2 * m] = f[i], pt[2 * m++ + 1] = q->re[i];
    for (int k = 0; k < npole && !rc; k++)
        for (int sgn = -1; sgn <= 1 && !rc; sgn += 2) {
            double x = pole_hz[k] * (1.0 + sgn * 1e-7), g;
            if (x < f[0] || x > f[n - 1]) continue;
            rc = pde_at(p, q, with_mu, x, &g);
            if (rc == 0) pt[2 * m] = x, pt[2 * m++ + 1] = g;
            else if (rc == 1) rc = 0;
        }
    if (rc) {
        free(pt);
        return rc - 10;
    }
    qsort(pt, (size_t)m, 2 * sizeof(double), cmp_pt);
    q->nanti = 0;
    for (int i = 0; i + 1 < m && q->nanti < maxz; i++) {
        if (!(pt[2 * i + 1] * pt[2 * i + 3] < 0.0)) continue;
        int pole = 0;
        for (int k = 0; k < npole; k++) pole |= pole_hz[k] >= pt[2 * i] && pole_hz[k] <= pt[2 * i + 2];
        if (pole) continue;
        double a = pt[2 * i], b = pt[2 * i + 2], ga = pt[2 * i + 1];
        for (int it = 0; it < 200 && b - a > 4e-16 * b; it++) {
            double x = 0.5 * (a + b), g;
            int r = pde_at(p, q, with_mu, x, &g);
            if (r > 1) {
                free(pt);
                return r - 10;
            }
            if (r) break;
            if ((g < 0.0) == (ga < 0.0)) a = x, ga = g;
            else b = x;
        }
        q->anti[q->nanti++] = 0.5 * (a + b);
    }
    free(pt);
    return CLI_OK;
}

/* Where |s| / 2 pi of a root is in [fmin, fmax]. */
static int in_range(double re, double im, double fmin, double fmax)
{
    double f = hypot(re, im) / (2.0 * PL_PI_CLI);
    return f >= fmin && f <= fmax;
}

/* The summary of one pair's zeros: lightly damped pairs (Hz, zeta), real ones, complex ones. */
typedef struct zero_lists {
    double hz[512], zeta[512], real[512], cre[512], cim[512];
    int n, nreal, ncomplex;
} zero_lists;

static void split_zeros(const bode_pair *q, double fmin, double fmax, zero_lists *l)
{
    l->n = l->nreal = l->ncomplex = 0;
    if (q->zeros_note[0]) return;
    if (!q->o) { /* the PDE */
        for (int i = 0; i < q->nanti && l->n < 512; i++) l->hz[l->n] = q->anti[i], l->zeta[l->n++] = 0.0;
        return;
    }
    for (int i = 0; i < q->z.count; i++) {
        double re = q->z.re[i], im = q->z.im[i];
        if (im < 0.0 || !in_range(re, im, fmin, fmax)) continue;
        double w = hypot(re, im);
        if (im > 0.0 && fabs(re) < 0.1 * im && l->n < 512) {
            l->hz[l->n] = w / (2.0 * PL_PI_CLI);
            l->zeta[l->n++] = re == 0.0 ? 0.0 : -re / w;
        } else if (im == 0.0 && l->nreal < 512) {
            l->real[l->nreal++] = re;
        } else if (im > 0.0 && l->ncomplex < 512) {
            l->cre[l->ncomplex] = re;
            l->cim[l->ncomplex++] = im;
        }
    }
}

static void print_list(const char *key, const char *suffix, const double *v, int n, const char *fmt)
{
    printf("%s%s", key, suffix);
    for (int i = 0; i < n; i++) printf(fmt, v[i]);
    printf("\n");
}

/* The summary lines of one pair (suffix ":OUT/IN" when there are several). */
static void print_pair_summary(const bode_pair *q, const char *suffix, double fmin, double fmax, int damped)
{
    zero_lists l;
    split_zeros(q, fmin, fmax, &l);
    if (q->zeros_note[0]) {
        fprintf(stderr, "piezolink: note: the zeros of %s -> %s are not computed: %s\n", q->in_s, q->out_s,
                q->zeros_note);
        return;
    }
    print_list("antiresonances_Hz", suffix, l.hz, l.n, " %.9g");
    if (damped) print_list("antiresonance_zeta", suffix, l.zeta, l.n, " %.6g");
    if (l.nreal) print_list("real_zeros_rad_s", suffix, l.real, l.nreal, " %.9g");
    if (l.ncomplex) {
        printf("complex_zeros_rad_s%s", suffix);
        for (int i = 0; i < l.ncomplex; i++) printf(" %.9g,%.9g", l.cre[i], l.cim[i]);
        printf("\n");
    }
}

static cJSON *pair_json(const bode_pair *q, const double *f, int n, const double *res, int nres, double fmin,
                        double fmax, cJSON *obj)
{
    cJSON *pts = cJSON_AddArrayToObject(obj, "points");
    for (int i = 0; i < n; i++) {
        cJSON *o = cJSON_CreateObject();
        cli_json_add_number(o, "f_Hz", f[i]);
        cli_json_add_number(o, "mag_dB", q->db[i]);
        cli_json_add_number(o, "phase_deg", q->ph[i]);
        cli_json_add_number(o, "re", q->re[i]);
        cli_json_add_number(o, "im", q->im[i]);
        cJSON_AddBoolToObject(o, "singular", q->sing[i]);
        cJSON_AddItemToArray(pts, o);
    }
    cJSON *r1 = cJSON_AddArrayToObject(obj, "resonances_Hz");
    for (int i = 0; i < nres; i++) cJSON_AddItemToArray(r1, cli_json_number(res[i]));
    if (q->zeros_note[0]) {
        cJSON_AddStringToObject(obj, "zeros_unavailable", q->zeros_note);
        return obj;
    }
    zero_lists l;
    split_zeros(q, fmin, fmax, &l);
    cJSON *r2 = cJSON_AddArrayToObject(obj, "antiresonances_Hz");
    for (int i = 0; i < l.n; i++) cJSON_AddItemToArray(r2, cli_json_number(l.hz[i]));
    return obj;
}

int cmd_bode(int argc, char **argv)
{
    bode_args a = {.fmin = 0.1, .fmax = 0.0, .points = 400, .jobs = 1};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, bode_option, &a);
    if (rc) return rc;
    const char *path = c.out, *plot = c.plot;
    int points = a.points, summary = a.summary, with_mu = a.with_mu, plot_rc = CLI_OK;
    if (!a.ni) return cli_usage(&c, "--input is required (allowed: torque, patch:K, tipforce)");
    if (!a.no)
        return cli_usage(&c, "--output is required (allowed: theta, tip, strain, strain@X, hub_rate, tip_abs, "
                             "tip_acc, charge:K, voltage:K)");
    int fmax_given = cli_given(&c, OPT_FMAX);
    double fmin = a.fmin, fmax = a.fmax;
    if (fmax_given && (fmax < fmin || (points > 1 && fmax == fmin)))
        return cli_fail(CLI_USAGE, "--fmax = %g: must exceed --fmin = %g", fmax, fmin);
    if (fmin < 1e-12 && a.grid != GRID_LINEAR)
        return cli_fail(CLI_USAGE, "--fmin = %g: out of range for the %s grid (allowed: 1e-12 to 1e+18, or 0 with --grid "
                        "linear)", fmin, a.grid == GRID_LOG ? "log" : "refined");
    if (a.grid == GRID_REFINED && points < 2)
        return cli_fail(CLI_USAGE, "--points = %d: the refined grid needs 2 or more", points);
    if (path && cli_check_extension(&c, path, c.json ? "json" : "csv", c.json ? "the JSON output of --json" : "the CSV output",
                                    c.json ? "FILE.json, or no --json for CSV" : "FILE.csv, or --json for JSON"))
        return CLI_USAGE;
    int pde = c.model.kind == PL_MODEL_PDE, ni = a.ni, no = a.no, np = ni * no, single = np == 1;

    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    pl_system *s = NULL;
    if (!pde) {
        rc = cli_setup_system(&c, &p, &s);
        if (rc) return rc;
    }
    int inputs[BODE_MAX_SIGNALS], outputs[BODE_MAX_SIGNALS] = {0};
    pl_output *yo[BODE_MAX_SIGNALS] = {NULL};
    bode_pair *pairs = calloc((size_t)np, sizeof *pairs);
    double *f = NULL, *re = NULL, *im = NULL, *block = NULL, *res = NULL, *rzeta = NULL, *pole_hz = NULL;
    int *sing = NULL, *sblock = NULL, n = 0, nres = 0, npole = 0, damped = 0;
    pl_pole_result pr = {0};
    pl_error e = {0};
    if (!pairs) {
        rc = cli_fail(CLI_RUNTIME, "out of memory for %d pairs", np);
        goto done;
    }
    for (int j = 0; j < ni; j++)
        if (cli_freq_input(a.in_s[j], &p, &inputs[j])) {
            rc = CLI_USAGE;
            goto done;
        }
    for (int k = 0; k < no; k++)
        if (parse_output(a.out_s[k], s, p.n_patches, &yo[k], &outputs[k])) {
            rc = CLI_USAGE;
            goto done;
        }
    if (!fmax_given) {
        if ((rc = auto_fmax(s, &p, fmin, &fmax)) != 0) goto done;
        if (points == 1) fmax = fmin;
    }
    for (int k = 0; k < no; k++)
        for (int j = 0; j < ni; j++) {
            bode_pair *q = &pairs[k * ni + j];
            q->in_s = a.in_s[j], q->out_s = a.out_s[k], q->input = inputs[j], q->output = outputs[k], q->o = yo[k];
        }

    /* the exact poles (and zeros) in the range: for the summary, the JSON and the refined grid */
    int want_roots = summary || c.json || a.grid == GRID_REFINED;
    pole_hz = calloc(BODE_PDE_MODES + 1, sizeof(double));
    if (!pole_hz) {
        rc = cli_fail(CLI_RUNTIME, "out of memory");
        goto done;
    }
    if (want_roots && !pde) {
        if (pl_poles_upto(s, fmax, &pr, &e)) {
            rc = cli_report(&e);
            goto done;
        }
        for (int i = 0; i < pr.count; i++) damped |= pr.re[i] != 0.0;
        for (int k = 0; k < np; k++) {
            pl_error ez = {0};
            if (pl_zeros_output(s, pairs[k].input, pairs[k].o, &pairs[k].z, &ez) != PL_OK) {
                if (ez.status != PL_E_INVALID || a.grid == GRID_REFINED) {
                    rc = cli_report(&ez);
                    goto done;
                }
                snprintf(pairs[k].zeros_note, sizeof pairs[k].zeros_note, "%s", ez.message);
            }
        }
    } else if (want_roots && (rc = pde_poles(&p, fmax, pole_hz, &npole)) != 0) {
        goto done;
    }
    res = calloc((size_t)pr.count + BODE_PDE_MODES + 1, sizeof(double));
    rzeta = calloc((size_t)pr.count + BODE_PDE_MODES + 1, sizeof(double));
    if (!res || !rzeta) {
        rc = cli_fail(CLI_RUNTIME, "out of memory");
        goto done;
    }
    for (int i = 0; i < pr.count; i++) /* resonances: the pairs with im > 0 in the range */
        if (pr.im[i] > 0.0 && in_range(pr.re[i], pr.im[i], fmin, fmax)) {
            double w = hypot(pr.re[i], pr.im[i]);
            res[nres] = w / (2.0 * PL_PI_CLI);
            rzeta[nres++] = pr.re[i] == 0.0 ? 0.0 : -pr.re[i] / w;
        }
    for (int i = 0; i < npole; i++)
        if (pole_hz[i] >= fmin) res[nres++] = pole_hz[i];

    /* the grid */
    if (a.grid == GRID_REFINED) {
        int cap = pr.count + npole + 1;
        for (int k = 0; k < np; k++) cap += pairs[k].z.count;
        double *fc = calloc((size_t)cap, sizeof(double));
        int nc = 0;
        if (!fc) {
            rc = cli_fail(CLI_RUNTIME, "out of memory");
            goto done;
        }
        for (int i = 0; i < pr.count; i++)
            if (pr.im[i] > 0.0) fc[nc++] = pr.im[i] / (2.0 * PL_PI_CLI);
        for (int i = 0; i < npole; i++) fc[nc++] = pole_hz[i];
        for (int k = 0; k < np; k++)
            for (int i = 0; i < pairs[k].z.count; i++)
                if (pairs[k].z.im[i] > 0.0 && fabs(pairs[k].z.re[i]) < pairs[k].z.im[i])
                    fc[nc++] = pairs[k].z.im[i] / (2.0 * PL_PI_CLI);
        double *fr = NULL;
        pl_status st = pl_grid_refined_at(fmin, fmax, points, fc, nc, &fr, &n, &e);
        free(fc);
        if (st) {
            rc = cli_report(&e);
            goto done;
        }
        f = malloc((size_t)n * sizeof(double)); /* the library's array freed by the library */
        if (f) memcpy(f, fr, (size_t)n * sizeof(double));
        pl_free(fr);
        if (!f) {
            rc = cli_fail(CLI_RUNTIME, "out of memory for %d frequencies", n);
            goto done;
        }
    } else {
        n = points;
        f = malloc((size_t)n * sizeof(double));
        if (!f) {
            rc = cli_fail(CLI_RUNTIME, "out of memory for %d frequencies", points);
            goto done;
        }
        pl_status st = PL_OK;
        if (points == 1) f[0] = fmin;
        else if (a.grid == GRID_LINEAR) st = pl_grid_linear(fmin, fmax, n, f, &e);
        else st = pl_grid_log(fmin, fmax, n, f, &e);
        if (st) {
            rc = cli_report(&e);
            goto done;
        }
    }

    /* the responses: [point][output][input], then pair by pair */
    size_t nn = (size_t)n, m = nn * (size_t)np;
    re = calloc(m, sizeof(double)), im = calloc(m, sizeof(double)), block = calloc(4 * m, sizeof(double));
    sing = calloc(nn, sizeof(int)), sblock = calloc(m, sizeof(int));
    if (!re || !im || !block || !sing || !sblock) {
        rc = cli_fail(CLI_RUNTIME, "out of memory for %d frequencies", n);
        goto done;
    }
    pl_status st = PL_OK;
    if (pde) {
        double *pr_ = block, *pi_ = block + nn;
        for (int k = 0; k < np && !st; k++) {
            int *ps = sblock;
            st = pl_pde_freqresp(&p, pairs[k].input, pairs[k].output, with_mu, f, n, pr_, pi_, ps, &e);
            for (size_t i = 0; i < nn && !st; i++) {
                re[i * (size_t)np + (size_t)k] = pr_[i];
                im[i * (size_t)np + (size_t)k] = pi_[i];
                sing[i] |= ps[i];
            }
        }
    } else {
        st = pl_freqresp_mimo_output_threads(s, inputs, ni, (const pl_output *const *)yo, no, f, n, a.jobs, re, im,
                                             sing, &e);
    }
    if (st) {
        rc = cli_report(&e);
        goto done;
    }
    int nsing = 0;
    for (int i = 0; i < n; i++)
        if (sing[i]) {
            nsing++;
            fprintf(stderr, "piezolink: note: f = %.9g Hz is an undamped resonance: written as nan\n", f[i]);
        }
    for (int k = 0; k < np; k++) {
        bode_pair *q = &pairs[k];
        q->re = block + (size_t)k * 4 * nn, q->im = q->re + nn, q->db = q->im + nn, q->ph = q->db + nn;
        q->sing = sblock + (size_t)k * nn;
        for (size_t i = 0; i < nn; i++) {
            q->re[i] = re[i * (size_t)np + (size_t)k];
            q->im[i] = im[i * (size_t)np + (size_t)k];
            q->sing[i] = single ? sing[i] : isnan(q->re[i]) || isnan(q->im[i]);
        }
        mag_phase(q->re, q->im, q->sing, n, q->db, q->ph);
        if (pde && want_roots && (rc = pde_zeros(&p, q, with_mu, f, n, pole_hz, npole)) != 0) goto done;
    }
    /* The figures first; a missing gnuplot still lets the response be written (exit 1 at the end). */
    for (int k = 0; plot && k < np; k++) {
        int r1 = draw_bode(&c, s, pairs[k].in_s, pairs[k].out_s, with_mu, f, pairs[k].db, pairs[k].ph, n, !single);
        if (r1 == CLI_USAGE) {
            rc = r1;
            goto done;
        }
        if (r1) plot_rc = r1;
    }

    if (c.json) {
        cJSON *doc = cJSON_CreateObject();
        cJSON_AddStringToObject(doc, "model", cli_model_name(c.model.kind));
        if (s) cJSON_AddNumberToObject(doc, "size", pl_system_size(s));
        cli_json_add_build(doc, s);
        if (single) {
            cJSON_AddStringToObject(doc, "input", pairs[0].in_s);
            cJSON_AddStringToObject(doc, "output", pairs[0].out_s);
            pair_json(&pairs[0], f, n, res, nres, fmin, fmax, doc);
        } else {
            cJSON *ins = cJSON_AddArrayToObject(doc, "inputs"), *outs = cJSON_AddArrayToObject(doc, "outputs");
            for (int j = 0; j < ni; j++) cJSON_AddItemToArray(ins, cJSON_CreateString(a.in_s[j]));
            for (int k = 0; k < no; k++) cJSON_AddItemToArray(outs, cJSON_CreateString(a.out_s[k]));
            cJSON *arr = cJSON_AddArrayToObject(doc, "pairs");
            for (int k = 0; k < np; k++) {
                cJSON *o = cJSON_CreateObject();
                cJSON_AddStringToObject(o, "input", pairs[k].in_s);
                cJSON_AddStringToObject(o, "output", pairs[k].out_s);
                cJSON_AddItemToArray(arr, pair_json(&pairs[k], f, n, res, nres, fmin, fmax, o));
            }
        }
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
        if (single) {
            const bode_pair *q = &pairs[0];
            fprintf(fp, "f_Hz,mag_dB,phase_deg,re,im\n");
            for (int i = 0; i < n; i++) {
                if (q->sing[i]) fprintf(fp, "%.17g,nan,nan,nan,nan\n", f[i]);
                else fprintf(fp, "%.17g,%.17g,%.17g,%.17g,%.17g\n", f[i], q->db[i], q->ph[i], q->re[i], q->im[i]);
            }
        } else {
            fprintf(fp, "f_Hz");
            for (int k = 0; k < np; k++)
                fprintf(fp, ",%s/%s_mag_dB,%s/%s_phase_deg,%s/%s_re,%s/%s_im", pairs[k].out_s, pairs[k].in_s, pairs[k].out_s,
                        pairs[k].in_s, pairs[k].out_s, pairs[k].in_s, pairs[k].out_s, pairs[k].in_s);
            fprintf(fp, "\n");
            for (int i = 0; i < n; i++) {
                fprintf(fp, "%.17g", f[i]);
                for (int k = 0; k < np; k++) {
                    const bode_pair *q = &pairs[k];
                    if (q->sing[i]) fprintf(fp, ",nan,nan,nan,nan");
                    else fprintf(fp, ",%.17g,%.17g,%.17g,%.17g", q->db[i], q->ph[i], q->re[i], q->im[i]);
                }
                fprintf(fp, "\n");
            }
        }
        if ((rc = cli_outfile_commit(of)) != 0) goto done;
    }
    if (summary) {
        char lin[160] = "", grid[32] = "";
        if (s && pl_system_options(s)->spin_rate != 0.0) {
            lin[0] = ',', lin[1] = ' ';
            cli_linearization(s, lin + 2, sizeof lin - 2);
        }
        if (a.grid != GRID_LOG) snprintf(grid, sizeof grid, " (%s grid)", a.grid == GRID_LINEAR ? "linear" : "refined");
        if (single) {
            printf("# %s %s -> %s, %d points%s from %.6g to %.6g Hz%s\n", cli_model_name(c.model.kind), pairs[0].in_s,
                   pairs[0].out_s, n, grid, fmin, fmax, lin);
        } else {
            printf("# %s inputs", cli_model_name(c.model.kind));
            for (int j = 0; j < ni; j++) printf("%s%s", j ? "," : " ", a.in_s[j]);
            printf(" -> outputs");
            for (int k = 0; k < no; k++) printf("%s%s", k ? "," : " ", a.out_s[k]);
            printf(", %d points%s from %.6g to %.6g Hz%s\n", n, grid, fmin, fmax, lin);
        }
        print_list("resonances_Hz", "", res, nres, " %.9g");
        if (damped) print_list("resonance_zeta", "", rzeta, nres, " %.6g");
        for (int k = 0; k < np; k++) {
            char suffix[160] = "";
            if (!single) snprintf(suffix, sizeof suffix, ":%s/%s", pairs[k].out_s, pairs[k].in_s);
            print_pair_summary(&pairs[k], suffix, fmin, fmax, damped);
        }
        if (nsing) printf("singular_points %d\n", nsing);
    }
    rc = cli_stdout_done();
done:
    if (rc == CLI_OK) rc = plot_rc;
    free(f);
    free(re);
    free(im);
    free(block);
    free(sing);
    free(sblock);
    free(res);
    free(rzeta);
    free(pole_hz);
    pl_pole_result_free(&pr);
    for (int k = 0; pairs && k < np; k++) pl_zero_result_free(&pairs[k].z);
    free(pairs);
    for (int k = 0; k < no; k++) pl_output_free(yo[k]);
    pl_system_free(s);
    return rc;
}
