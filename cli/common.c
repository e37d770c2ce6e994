/* Shared option handling, number parsing, error reporting and JSON output for the CLI. */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

int cli_fail(int code, const char *fmt, ...)
{
    va_list ap;
    fputs("piezolink: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return code;
}

int cli_status_code(pl_status s)
{
    if (s == PL_OK) return CLI_OK;
    return (s == PL_E_INVALID || s == PL_E_IO) ? CLI_USAGE : CLI_RUNTIME;
}

int cli_report(const pl_error *e)
{
    return cli_fail(cli_status_code(e->status), "%s", e->message[0] ? e->message : pl_status_name(e->status));
}

const char *cli_model_name(pl_model_kind k)
{
    switch (k) {
    case PL_MODEL_AMM: return "amm";
    case PL_MODEL_FEM: return "fem";
    case PL_MODEL_FEM_FULL: return "fem-full";
    case PL_MODEL_PDE: return "pde";
    }
    return "?";
}

void cli_setup_init(cli_setup *c, pl_model_kind default_kind, int default_size)
{
    memset(c, 0, sizeof *c);
    c->model.kind = default_kind;
    c->model.size = default_size;
    c->model.magnetic = PL_MAGNETIC_ELEMENT;
}

int cli_bad_option(const char *cmd, int argc, char **argv)
{
    const char *arg = optind - 1 < argc && optind >= 1 ? argv[optind - 1] : "?";
    if (optopt && !(arg[0] == '-' && arg[1] == '-'))
        return cli_fail(CLI_USAGE, "%s: unknown option or missing value '-%c' (try piezolink %s --help)", cmd, optopt, cmd);
    return cli_fail(CLI_USAGE, "%s: unknown option or missing value '%s' (try piezolink %s --help)", cmd, arg, cmd);
}

int cli_parse_int(const char *key, const char *value, long lo, long hi, int *out)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(value, &end, 10);
    if (!*value || *end || errno == ERANGE)
        return cli_fail(CLI_USAGE, "%s = %s: not an integer (allowed: %ld to %ld)", key, value, lo, hi);
    if (v < lo || v > hi)
        return cli_fail(CLI_USAGE, "%s = %s: out of range (allowed: %ld to %ld)", key, value, lo, hi);
    *out = (int)v;
    return 0;
}

int cli_parse_double(const char *key, const char *value, double lo, double hi, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(value, &end);
    if (!*value || *end || errno == ERANGE)
        return cli_fail(CLI_USAGE, "%s = %s: not a number (allowed: %g to %g)", key, value, lo, hi);
    if (!isfinite(v))
        return cli_fail(CLI_USAGE, "%s = %s: not finite (allowed: %g to %g)", key, value, lo, hi);
    if (v < lo || v > hi)
        return cli_fail(CLI_USAGE, "%s = %s: out of range (allowed: %g to %g)", key, value, lo, hi);
    *out = v;
    return 0;
}

int cli_parse_list(const char *key, const char *value, double lo, double hi, double *out, int max, int *n)
{
    char buf[4096];
    if (strlen(value) >= sizeof buf) return cli_fail(CLI_USAGE, "%s: list too long", key);
    strcpy(buf, value);
    *n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (*n >= max) return cli_fail(CLI_USAGE, "%s = %s: too many values (allowed: at most %d)", key, value, max);
        if (cli_parse_double(key, tok, lo, hi, &out[*n])) return CLI_USAGE;
        (*n)++;
    }
    if (*n == 0) return cli_fail(CLI_USAGE, "%s = %s: empty list (allowed: comma-separated numbers)", key, value);
    return 0;
}

int cli_setup_option(cli_setup *c, int opt, const char *arg)
{
    switch (opt) {
    case 'c':
        c->config = arg;
        return 1;
    case CLI_OPT_SET:
        if (c->n_sets >= CLI_MAX_SETS) {
            cli_fail(CLI_USAGE, "--set given more than %d times", CLI_MAX_SETS);
            return -1;
        }
        c->sets[c->n_sets++] = arg;
        return 1;
    case CLI_OPT_MODEL:
        if (!strcmp(arg, "amm")) c->model.kind = PL_MODEL_AMM;
        else if (!strcmp(arg, "fem")) c->model.kind = PL_MODEL_FEM;
        else if (!strcmp(arg, "fem-full")) c->model.kind = PL_MODEL_FEM_FULL;
        else if (!strcmp(arg, "pde")) c->model.kind = PL_MODEL_PDE;
        else {
            cli_fail(CLI_USAGE, "--model = %s: unknown model (allowed: amm, fem, fem-full, pde)", arg);
            return -1;
        }
        return 1;
    case CLI_OPT_MODES:
        if (cli_parse_int("--modes", arg, 1, PL_MAX_MODES, &c->model.size)) return -1;
        c->modes_given = 1;
        return 1;
    case CLI_OPT_ELEMENTS:
        /* sizes beyond PL_MAX_ELEMENTS parse: the library refuses them with the memory needed */
        if (cli_parse_int("--elements", arg, 1, INT_MAX, &c->model.size)) return -1;
        c->elements_given = 1;
        return 1;
    case CLI_OPT_MAGNETIC:
        if (!strcmp(arg, "element")) c->model.magnetic = PL_MAGNETIC_ELEMENT;
        else if (!strcmp(arg, "root")) c->model.magnetic = PL_MAGNETIC_ROOT;
        else {
            cli_fail(CLI_USAGE, "--magnetic = %s: unknown (allowed: element, root)", arg);
            return -1;
        }
        return 1;
    case CLI_OPT_JSON:
        c->json = 1;
        return 1;
    case CLI_OPT_DRY_RUN:
        c->dry_run = 1;
        return 1;
    default:
        return 0;
    }
}

int cli_setup_params(const cli_setup *c, pl_params *p)
{
    pl_error e = {0};
    pl_params_default(p);
    if (c->config && pl_config_load(c->config, p, &e)) return cli_report(&e);
    for (int i = 0; i < c->n_sets; i++)
        if (pl_config_set(p, c->sets[i], &e)) return cli_report(&e);
    if (pl_params_validate(p, &e)) return cli_report(&e);
    pl_derived d;
    pl_params_derive(p, &d);
    if (d.stability_case == 2)
        fprintf(stderr, "piezolink: warning: h12 = %.6g V/m exceeds the critical %.6g V/m "
                        "(c_L beta_L < h_L^2, stability case 2): the open loop diverges\n",
                p->h12, d.h12_critical);
    else if (d.stability_case == 3)
        fprintf(stderr, "piezolink: warning: c_L beta_L = h_L^2 (stability case 3): the effective "
                        "stiffness vanishes and the elastic motion is trivial\n");
    return CLI_OK;
}

int cli_setup_system(const cli_setup *c, const pl_params *p, pl_system **out)
{
    if (c->model.kind == PL_MODEL_AMM && c->elements_given)
        return cli_fail(CLI_USAGE, "--elements: not for --model amm (use --modes N)");
    if ((c->model.kind == PL_MODEL_FEM || c->model.kind == PL_MODEL_FEM_FULL) && c->modes_given)
        return cli_fail(CLI_USAGE, "--modes: not for --model %s (use --elements N)", cli_model_name(c->model.kind));
    pl_error e = {0};
    if (c->dry_run) {
        double bytes = 0.0;
        if (pl_system_estimate(p, &c->model, &bytes, &e)) return cli_report(&e);
        /* coordinates q: theta and the modes (AMM); theta, v and phi at the N nodes (reduced
         * FEM); and the N + 1 electrical d's (full FEM) */
        long n = c->model.size;
        long ndof = c->model.kind == PL_MODEL_AMM ? 1 + n
                    : c->model.kind == PL_MODEL_FEM ? 1 + 2 * n : 2 + 3 * n;
        printf("model %s, N = %ld %s, ndof %ld, estimated memory %.3f MB\n",
               cli_model_name(c->model.kind), n, c->model.kind == PL_MODEL_AMM ? "modes" : "elements",
               ndof, bytes / 1e6);
        return fflush(stdout) == 0 ? CLI_DONE : cli_fail(CLI_RUNTIME, "standard output: write failed");
    }
    if (pl_system_build(p, &c->model, out, &e)) return cli_report(&e);
    return CLI_OK;
}

cJSON *cli_json_number(double v)
{
    if (!isfinite(v)) return cJSON_CreateNull();
    char buf[40];
    snprintf(buf, sizeof buf, "%.17g", v);
    return cJSON_CreateRaw(buf);
}

void cli_json_add_number(cJSON *obj, const char *name, double v)
{
    cJSON_AddItemToObject(obj, name, cli_json_number(v));
}

int cli_json_emit(cJSON *doc)
{
    char *text = doc ? cJSON_Print(doc) : NULL;
    cJSON_Delete(doc);
    if (!text) return cli_fail(CLI_RUNTIME, "out of memory writing JSON");
    puts(text);
    cJSON_free(text);
    return fflush(stdout) == 0 ? CLI_OK : cli_fail(CLI_RUNTIME, "standard output: write failed");
}
