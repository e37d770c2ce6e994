/* The CLI's option grammar: the shared options defined once, each command's table resolved
 * against them, getopt_long's arrays generated from the table, one-line errors (with a
 * suggestion for a mistyped name), the model and companion checks, and the --help text. */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"

#include <getopt.h>
#include <limits.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>


/* The shared options: every command that takes one lists its id in its table. */
static const cli_option shared[] = {
    {.name = "config", .short_name = 'c', .id = CLI_OPT_CONFIG, .metavar = "FILE", .deflt = "Table 1",
     .help = "read the parameters from an INI file (sections and keys as printed by params)"},
    {.name = "set", .id = CLI_OPT_SET, .metavar = "SECTION.KEY=VALUE", .deflt = "none",
     .help = "override one parameter after -c (SI units); repeatable, the last one wins"},
    {.name = "model", .id = CLI_OPT_MODEL, .metavar = "MODEL", .deflt = "amm", .help = "the model:"},
    {.name = "modes", .id = CLI_OPT_MODES, .metavar = "N", .deflt = CLI_STR(CLI_DEFAULT_MODES),
     .help = "assumed modes of the AMM, 1 to " CLI_STR(PL_MAX_MODES), .models = CLI_AMM},
    {.name = "elements", .id = CLI_OPT_ELEMENTS, .metavar = "N", .deflt = CLI_STR(CLI_DEFAULT_ELEMENTS),
     .help = "finite elements (a size beyond the memory limit is refused with the memory it needs)",
     .models = CLI_FEM | CLI_FULL},
    {.name = "magnetic", .id = CLI_OPT_MAGNETIC, .metavar = "element|root", .deflt = "element",
     .help = "magnetic field H_z of the full FEM: integrated element by element, or from the root "
             "(eq. 9)",
     .models = CLI_FULL},
    {.name = "damping-alpha", .id = CLI_OPT_DALPHA, .metavar = "ALPHA", .deflt = "0", .unit = "1/s",
     .help = "mass-proportional (Rayleigh) damping D = ALPHA M (it also damps the rigid rotation)",
     .models = CLI_FINITE},
    {.name = "damping-beta", .id = CLI_OPT_DBETA, .metavar = "BETA", .deflt = "0", .unit = "s",
     .help = "stiffness-proportional damping D = BETA K", .models = CLI_FINITE},
    {.name = "damping-zeta", .id = CLI_OPT_DZETA, .metavar = "ZETA|Z1,Z2,...", .deflt = "0",
     .help = "modal damping ratio of the first --damping-modes elastic modes, or one ratio per mode "
             "from a list (the first modes, as many as listed)",
     .models = CLI_FINITE},
    {.name = "damping-modes", .id = CLI_OPT_DMODES, .metavar = "N", .deflt = "0",
     .help = "number of elastic modes with modal damping (--damping-zeta, --damping-loss-factor)",
     .models = CLI_FINITE},
    {.name = "damping-loss-factor", .id = CLI_OPT_DLOSS, .metavar = "ETA", .deflt = "0",
     .help = "loss factor of the piezo layers: each damped mode gets the ratio ETA/2 times the share "
             "of its strain energy in the layers",
     .models = CLI_FINITE},
    {.short_name = 'o', .id = CLI_OPT_OUTPUT, .metavar = "FILE", .deflt = "stdout",
     .help = "write the output to FILE (- for stdout)"},
    {.name = "json", .id = CLI_OPT_JSON, .deflt = "off", .help = "JSON on stdout, numbers with %.17g"},
    {.name = "plot", .id = CLI_OPT_PLOT, .metavar = "FILE.png|.svg|.pdf", .deflt = "none",
     .help = "also draw the figure with gnuplot (see Plot below)"},
    {.name = "stiffening", .id = CLI_OPT_STIFFENING, .deflt = "off, or [model] stiffening of -c",
     .help = "geometric (centrifugal) stiffening of the rotating link: its axial foreshortening "
             "kept in the kinetic energy (needed for fast rotation)",
     .models = CLI_FINITE},
    {.name = "spin-rate", .id = CLI_OPT_SPIN_RATE, .metavar = "OMEGA", .deflt = "0", .unit = "rad/s",
     .help = "the model linearized about the steady spin theta' = OMEGA, the link straight (theta "
             "relative to the spinning frame)",
     .models = CLI_FINITE},
    {.name = "dry-run", .id = CLI_OPT_DRY_RUN, .deflt = "off",
     .help = "print the model size and estimated memory, build nothing", .models = CLI_FINITE},
    {.name = "help", .short_name = 'h', .id = CLI_OPT_HELP, .deflt = "off", .help = "print this help"},
};
static const int n_shared = (int)(sizeof shared / sizeof shared[0]);

static const char *const model_help[4] = {
    "amm (assumed modes)", "fem (reduced FEM)", "fem-full (FEM with the electrical coordinates)",
    "pde (exact, frequency domain)"};

int cli_usage(const cli_setup *c, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "piezolink: %s: ", c->spec->name);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return CLI_USAGE;
}

/* "amm, fem, fem-full" for a model mask. */
static void model_list(unsigned mask, char *buf, size_t len)
{
    buf[0] = '\0';
    for (int k = 0; k < 4; k++)
        if (mask & CLI_M(k)) {
            size_t n = strlen(buf);
            snprintf(buf + n, len - n, "%s%s", n ? ", " : "", cli_model_name((pl_model_kind)k));
        }
}

/* The command's table with its shared rows filled in from the shared definitions. */
static int resolve(const cli_spec *spec, cli_setup *c)
{
    c->n_opt = 0;
    for (const cli_option *o = spec->options; o->shared || o->name || o->short_name; o++) {
        if (c->n_opt >= CLI_MAX_OPTIONS) return -1;
        cli_option r = *o;
        if (o->shared) {
            const cli_option *s = NULL;
            for (int i = 0; i < n_shared && !s; i++)
                if (shared[i].id == o->shared) s = &shared[i];
            if (!s) return -1;
            r = *s;
            if (o->metavar) r.metavar = o->metavar;
            if (o->deflt) r.deflt = o->deflt;
            if (o->unit) r.unit = o->unit;
            if (o->help) r.help = o->help;
            if (o->models) r.models = o->models;
            if (o->refuse) r.refuse = o->refuse;
        }
        c->opt[c->n_opt++] = r;
    }
    return 0;
}

static const cli_option *by_id(const cli_setup *c, int id, int *index)
{
    for (int i = 0; i < c->n_opt; i++)
        if (c->opt[i].id == id) {
            if (index) *index = i;
            return &c->opt[i];
        }
    return NULL;
}

/* "--name" or "-o" as the user would type it. */
static const char *spelled(const cli_option *o, char *buf, size_t len)
{
    if (o->name) snprintf(buf, len, "--%s", o->name);
    else snprintf(buf, len, "-%c", o->short_name);
    return buf;
}

int cli_edit_distance(const char *a, const char *b, size_t bn)
{
    enum { MAXLEN = 64 };
    size_t an = strlen(a);
    if (an >= MAXLEN || bn >= MAXLEN) return INT_MAX;
    int d[MAXLEN + 1][MAXLEN + 1];
    for (size_t i = 0; i <= an; i++) d[i][0] = (int)i;
    for (size_t j = 0; j <= bn; j++) d[0][j] = (int)j;
    for (size_t i = 1; i <= an; i++)
        for (size_t j = 1; j <= bn; j++) {
            int cost = a[i - 1] != b[j - 1];
            int v = d[i - 1][j] + 1;
            if (d[i][j - 1] + 1 < v) v = d[i][j - 1] + 1;
            if (d[i - 1][j - 1] + cost < v) v = d[i - 1][j - 1] + cost;
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] && d[i - 2][j - 2] + 1 < v)
                v = d[i - 2][j - 2] + 1;
            d[i][j] = v;
        }
    return d[an][bn];
}

/* The listed long option nearest to the name typed (its first n bytes), or NULL when none is
 * close: at most 1 edit for names up to 4 letters, 2 up to 8, 3 beyond. */
static const cli_option *nearest(const cli_setup *c, const char *name, size_t n)
{
    int limit = n <= 4 ? 1 : n <= 8 ? 2 : 3, best = INT_MAX;
    const cli_option *pick = NULL;
    for (int i = 0; i < c->n_opt; i++) {
        const cli_option *o = &c->opt[i];
        if (!o->name || o->refuse) continue;
        int d = cli_edit_distance(o->name, name, n);
        if (d < best) best = d, pick = o;
    }
    return best <= limit ? pick : NULL;
}

/* An option getopt_long did not recognize: "--name[=value]", "-x" or a cluster "-xyz". */
static int unknown_option(const cli_setup *c, const char *arg, int short_opt)
{
    char sug[80] = "";
    if (short_opt) {
        /* "-json" typed for "--json": suggest the long option */
        const cli_option *o = arg && arg[0] == '-' && arg[1] && arg[1] != '-' && arg[2]
                                  ? nearest(c, arg + 1, strlen(arg + 1)) : NULL;
        if (o) snprintf(sug, sizeof sug, " (did you mean --%s?)", o->name);
        return cli_usage(c, "unknown option '-%c'%s", short_opt, sug);
    }
    const char *name = arg + 2, *eq = strchr(name, '=');
    size_t n = eq ? (size_t)(eq - name) : strlen(name);
    /* several options start with the name (getopt_long accepts unique prefixes) */
    char list[400] = "";
    int matches = 0;
    for (int i = 0; i < c->n_opt; i++) {
        const cli_option *o = &c->opt[i];
        if (!o->name || o->refuse || n == 0 || strncmp(o->name, name, n) != 0) continue;
        size_t len = strlen(list);
        snprintf(list + len, sizeof list - len, "%s--%s", matches++ ? ", " : "", o->name);
    }
    if (matches > 1) return cli_usage(c, "option '--%.*s' is ambiguous (%s)", (int)n, name, list);
    const cli_option *o = nearest(c, name, n);
    if (o) snprintf(sug, sizeof sug, " (did you mean --%s?)", o->name);
    return cli_usage(c, "unknown option '--%.*s'%s", (int)n, name, sug);
}

/* The shared options' values. */
static int shared_value(cli_setup *c, int id, const char *arg)
{
    switch (id) {
    case CLI_OPT_CONFIG: c->config = arg; return 0;
    case CLI_OPT_SET:
        if (c->n_sets >= CLI_MAX_SETS) return cli_fail(CLI_USAGE, "--set given more than %d times", CLI_MAX_SETS);
        c->sets[c->n_sets++] = arg;
        return 0;
    case CLI_OPT_MODEL:
        for (int k = 0; k < 4; k++)
            if (!strcmp(arg, cli_model_name((pl_model_kind)k))) {
                c->model.kind = (pl_model_kind)k;
                return 0;
            }
        return cli_fail(CLI_USAGE, "--model = %s: unknown model (allowed: amm, fem, fem-full, pde)", arg);
    case CLI_OPT_MODES: return cli_parse_int("--modes", arg, 1, PL_MAX_MODES, &c->model.size);
    case CLI_OPT_ELEMENTS:
        /* sizes beyond PL_MAX_ELEMENTS parse: the library refuses them with the memory needed */
        return cli_parse_int("--elements", arg, 1, INT_MAX, &c->model.size);
    case CLI_OPT_MAGNETIC:
        if (!strcmp(arg, "element")) c->model.magnetic = PL_MAGNETIC_ELEMENT;
        else if (!strcmp(arg, "root")) c->model.magnetic = PL_MAGNETIC_ROOT;
        else return cli_fail(CLI_USAGE, "--magnetic = %s: unknown (allowed: element, root)", arg);
        return 0;
    case CLI_OPT_DBETA: return cli_parse_double("--damping-beta", arg, 0.0, 1e6, &c->model.damping.beta);
    case CLI_OPT_DZETA:
        if (!strchr(arg, ',')) {
            c->model.damping.n_zeta_list = 0;
            return cli_parse_double("--damping-zeta", arg, 0.0, 1e6, &c->model.damping.zeta);
        }
        c->model.damping.zeta = 0.0;
        return cli_parse_list("--damping-zeta", arg, 0.0, 1e6, c->model.damping.zeta_list, PL_DAMPING_MAX_LIST,
                              &c->model.damping.n_zeta_list);
    case CLI_OPT_DALPHA: return cli_parse_double("--damping-alpha", arg, 0.0, 1e6, &c->model.damping.alpha);
    case CLI_OPT_DLOSS:
        return cli_parse_double("--damping-loss-factor", arg, 0.0, 1e6, &c->model.damping.loss_factor);
    case CLI_OPT_DMODES: return cli_parse_int("--damping-modes", arg, 0, 1000000, &c->model.damping.n_modes);
    case CLI_OPT_OUTPUT:
        if (!*arg) return cli_fail(CLI_USAGE, "-o = '': empty name (allowed: a path)");
        c->out = arg;
        return 0;
    case CLI_OPT_JSON: c->json = 1; return 0;
    case CLI_OPT_PLOT:
        if (cli_check_plot_path(arg)) return CLI_USAGE;
        c->plot = arg;
        return 0;
    case CLI_OPT_DRY_RUN: c->dry_run = 1; return 0;
    case CLI_OPT_STIFFENING: c->model.stiffening = 1; return 0;
    case CLI_OPT_SPIN_RATE: return cli_parse_double("--spin-rate", arg, 0.0, 1e6, &c->model.spin_rate);
    default: return cli_fail(CLI_RUNTIME, "internal error: option id %d has no handler", id);
    }
}

/* After the arguments: the model the command takes, the options that do not apply to it, and
 * the options that need a companion. */
static int check_combinations(cli_setup *c)
{
    const cli_spec *spec = c->spec;
    char buf[64], models[64];
    if (spec->models && !(spec->models & CLI_M(c->model.kind))) {
        model_list(spec->models, models, sizeof models);
        return cli_fail(CLI_USAGE, "--model = %s: %s (allowed: %s)", cli_model_name(c->model.kind),
                        spec->models_why ? spec->models_why : "not for this command", models);
    }
    for (int i = 0; i < c->n_opt; i++) {
        const cli_option *o = &c->opt[i];
        if (!c->given[i]) continue;
        if (spec->models && o->models && !(o->models & CLI_M(c->model.kind))) {
            model_list(o->models & spec->models, models, sizeof models);
            return cli_usage(c, "option '%s' is not for --model %s (only %s)", spelled(o, buf, sizeof buf),
                             cli_model_name(c->model.kind), models);
        }
        if (o->needs) {
            int j = 0;
            while (j < c->n_opt && !(c->opt[j].name && !strcmp(c->opt[j].name, o->needs))) j++;
            if (j < c->n_opt && !c->given[j])
                return cli_usage(c, "option '%s' needs --%s %s", spelled(o, buf, sizeof buf), o->needs,
                                 c->opt[j].metavar ? c->opt[j].metavar : "");
        }
    }
    /* the modal damping's companions: a count, or a list that gives it */
    const pl_damping *d = &c->model.damping;
    int list = d->n_zeta_list > 0, zeta = cli_given(c, CLI_OPT_DZETA), modes = cli_given(c, CLI_OPT_DMODES);
    if (zeta && !list && !modes)
        return cli_usage(c, "option '--damping-zeta' needs --damping-modes N (or a list of ratios Z1,Z2,...)");
    if (modes && !zeta && !cli_given(c, CLI_OPT_DLOSS))
        return cli_usage(c, "option '--damping-modes' needs --damping-zeta ZETA or --damping-loss-factor ETA");
    if (cli_given(c, CLI_OPT_DLOSS) && !modes && !list)
        return cli_usage(c, "option '--damping-loss-factor' needs --damping-modes N (or a --damping-zeta list)");
    return 0;
}

int cli_parse(const cli_spec *spec, cli_setup *c, int argc, char **argv, cli_option_fn fn, void *user)
{
    memset(c, 0, sizeof *c);
    c->spec = spec;
    cli_model_options(&c->model, spec->default_model, 0);
    if (resolve(spec, c)) return cli_fail(CLI_RUNTIME, "internal error: the option table of %s", spec->name);

    /* getopt_long's arrays, generated from the table */
    struct option lo[CLI_MAX_OPTIONS + 1];
    char shorts[2 * CLI_MAX_OPTIONS + 2] = ":"; /* ':' first: a missing value returns ':' */
    int nl = 0;
    for (int i = 0; i < c->n_opt; i++) {
        const cli_option *o = &c->opt[i];
        if (o->name) lo[nl++] = (struct option){o->name, o->metavar ? required_argument : no_argument, NULL, o->id};
        if (o->short_name) {
            size_t n = strlen(shorts);
            shorts[n++] = o->short_name;
            if (o->metavar) shorts[n++] = ':';
            shorts[n] = '\0';
        }
    }
    lo[nl] = (struct option){NULL, 0, NULL, 0};

    char buf[64];
    int opt;
    optind = 1;
    opterr = 0;
    while ((opt = getopt_long(argc, argv, shorts, lo, NULL)) != -1) {
        const char *current = optind - 1 >= 1 && optind - 1 < argc ? argv[optind - 1] : "";
        const cli_option *o = NULL;
        int index = -1;
        if (opt == '?' || opt == ':') {
            int known = optopt;
            if (optopt > 0 && optopt < 256) /* a short option: its row */
                for (int i = 0; i < c->n_opt && !o; i++)
                    if (c->opt[i].short_name == optopt) o = &c->opt[i];
            if (!o && optopt >= CLI_OPT_HELP) o = by_id(c, optopt, NULL);
            /* named as typed: "-c" or "--config" */
            if (o && optopt < 256) snprintf(buf, sizeof buf, "-%c", optopt);
            else if (o) spelled(o, buf, sizeof buf);
            if (opt == ':' && o) return cli_usage(c, "option '%s' needs a value (%s)", buf, o->metavar);
            if (o) return cli_usage(c, "option '%s' takes no value", buf);
            if (known > 0 && known < 256) {
                /* the element holding the unknown letter: this one, or the next while inside a cluster */
                const char *el = optind < argc && argv[optind][0] == '-' && strchr(argv[optind], known)
                                     ? argv[optind] : current;
                return unknown_option(c, el, known);
            }
            return unknown_option(c, current, 0);
        }
        for (int i = 0; i < c->n_opt && index < 0; i++)
            if (c->opt[i].id == opt || (opt < 256 && c->opt[i].short_name == opt)) index = i;
        if (index < 0) return cli_fail(CLI_RUNTIME, "internal error: getopt returned %d", opt);
        o = &c->opt[index];
        if (o->refuse) return cli_usage(c, "option '%s' does not apply (%s)", spelled(o, buf, sizeof buf), o->refuse);
        c->given[index] = 1;
        if (o->id == CLI_OPT_HELP) {
            cli_help(spec, stdout);
            int rc = cli_stdout_done();
            return rc ? rc : CLI_DONE;
        }
        int rc = o->id < CLI_OPT_FIRST_FREE ? shared_value(c, o->id, optarg) : fn ? fn(user, o->id, optarg) : CLI_RUNTIME;
        if (rc) return rc;
    }
    if (optind < argc) return cli_usage(c, "unexpected argument '%s'", argv[optind]);
    int rc = check_combinations(c);
    if (rc) return rc;
    if (!cli_given(c, CLI_OPT_MODES) && !cli_given(c, CLI_OPT_ELEMENTS))
        c->model.size = c->model.kind == PL_MODEL_AMM ? CLI_DEFAULT_MODES
                        : c->model.kind == PL_MODEL_PDE ? 0
                        : spec->default_elements ? spec->default_elements : CLI_DEFAULT_ELEMENTS;
    return CLI_OK;
}

/* ---- --help ------------------------------------------------------------------------------- */

enum { HELP_COL = 28, HELP_WIDTH = 80 };
#define NBSP '\1' /* a space the wrapping keeps: "default: 2 s" stays on one line */

/* Words of text from column col, wrapped at HELP_WIDTH with continuation lines indented to
 * indent. */
static void put_wrapped(FILE *out, const char *text, int col, int indent)
{
    const char *p = text;
    while (*p) {
        while (*p == ' ') p++;
        if (!*p) break;
        size_t w = strcspn(p, " ");
        if (col > indent && col + 1 + (int)w > HELP_WIDTH) {
            fprintf(out, "\n%*s", indent, "");
            col = indent;
        } else if (col > indent) {
            fputc(' ', out);
            col++;
        }
        for (size_t i = 0; i < w; i++) fputc(p[i] == NBSP ? ' ' : p[i], out);
        col += (int)w;
        p += w;
    }
    fputc('\n', out);
}

static int is_number(const char *s)
{
    char *end = NULL;
    strtod(s, &end);
    return *s && end && !*end;
}

/* Appends to buf (capacity cap, *len used) without running past its end. */
static void append(char *buf, size_t cap, size_t *len, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static void append(char *buf, size_t cap, size_t *len, const char *fmt, ...)
{
    if (*len + 1 >= cap) return;
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(buf + *len, cap - *len, fmt, ap);
    va_end(ap);
    if (n > 0) *len = *len + (size_t)n < cap ? *len + (size_t)n : cap - 1;
}

/* One option: "  -c, --config FILE" padded to HELP_COL, then its help with the default, the
 * unit, the models it is restricted to and its companion option. */
static void help_row(const cli_spec *spec, const cli_option *o, FILE *out)
{
    char left[128], text[1024], models[64];
    size_t n = 0, len = 0;
    left[0] = '\0';
    if (o->short_name) append(left, sizeof left, &n, "  -%c%s", o->short_name, o->name ? ", " : "");
    else append(left, sizeof left, &n, "      ");
    if (o->name) append(left, sizeof left, &n, "--%s", o->name);
    if (o->metavar) append(left, sizeof left, &n, " %s", o->metavar);
    fputs(left, out);
    if (n >= HELP_COL - 1) {
        fputc('\n', out);
        n = 0;
    }
    fprintf(out, "%*s", HELP_COL - (int)n, "");
    text[0] = '\0';
    append(text, sizeof text, &len, "%s", o->help);
    if (o->id == CLI_OPT_MODEL)
        for (int k = 0, first = 1; k < 4; k++)
            if (spec->models & CLI_M(k)) {
                append(text, sizeof text, &len, "%s %s", first ? "" : ",", model_help[k]);
                first = 0;
            }
    size_t from = len;
    if (!strcmp(o->deflt, "required")) append(text, sizeof text, &len, " (required");
    else if (o->unit && is_number(o->deflt)) append(text, sizeof text, &len, " (default: %s %s", o->deflt, o->unit);
    else append(text, sizeof text, &len, " (default: %s", o->deflt);
    if (o->unit && !is_number(o->deflt)) append(text, sizeof text, &len, "; unit: %s", o->unit);
    if (len - from < 32) /* short: kept on one line */
        for (size_t i = from + 1; i < len; i++)
            if (text[i] == ' ') text[i] = NBSP;
    if (spec->models && o->models && (o->models & spec->models) != spec->models) {
        model_list(o->models & spec->models, models, sizeof models);
        append(text, sizeof text, &len, "; %s only", models);
    }
    if (o->needs) append(text, sizeof text, &len, "; with --%s", o->needs);
    append(text, sizeof text, &len, ")");
    put_wrapped(out, text, HELP_COL, HELP_COL);
}

void cli_help(const cli_spec *spec, FILE *out)
{
    cli_setup c;
    memset(&c, 0, sizeof c);
    c.spec = spec;
    if (resolve(spec, &c)) return;
    fprintf(out, "usage: piezolink %s %s\n%s\nOptions:\n", spec->name, spec->synopsis, spec->about);
    for (int i = 0; i < c.n_opt; i++)
        if (!c.opt[i].refuse) help_row(spec, &c.opt[i], out);
    if (spec->notes) fprintf(out, "\n%s", spec->notes);
}
