/* Shared by the CLI's commands: error reporting, strict number parsing, the parameters and the
 * system of the chosen model, atomic output files and JSON output. */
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

const char *cli_linearization(const pl_system *s, char *buf, size_t len)
{
    const pl_model_options *o = s ? pl_system_options(s) : NULL;
    if (!o || o->spin_rate == 0.0) snprintf(buf, len, "linearized at rest");
    else
        snprintf(buf, len, "linearized about the spin theta' = %.10g rad/s, stiffening %s", o->spin_rate,
                 o->stiffening ? "on" : "off");
    return buf;
}

void cli_json_add_build(cJSON *obj, const pl_system *s)
{
    const pl_model_options *o = s ? pl_system_options(s) : NULL;
    if (!o || (o->spin_rate == 0.0 && !o->stiffening)) return;
    cli_json_add_number(obj, "spin_rate_rad_s", o->spin_rate);
    cJSON_AddBoolToObject(obj, "stiffening", o->stiffening);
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

int cli_parse_method(const char *value, pl_sim_method *out)
{
    static const struct {
        const char *name;
        pl_sim_method method;
    } methods[] = {{"esdirk", PL_SIM_ESDIRK}, {"bdf", PL_SIM_BDF}, {"adams", PL_SIM_ADAMS},
                   {"exact", PL_SIM_EXACT}, {"genalpha", PL_SIM_GENALPHA}};
    for (size_t i = 0; i < sizeof methods / sizeof *methods; i++)
        if (!strcmp(value, methods[i].name)) return *out = methods[i].method, 0;
    return cli_fail(CLI_USAGE, "--method = %s: unknown (allowed: esdirk, bdf, adams, exact, genalpha)", value);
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

/* ---- The library calls whose form follows the build options and the output files ---------- */

int cli_given(const cli_setup *c, int id)
{
    for (int i = 0; i < c->n_opt; i++)
        if (c->opt[i].id == id) return c->given[i];
    return 0;
}

void cli_model_options(pl_model_options *o, pl_model_kind kind, int size)
{
    pl_model_options_default(o);
    o->kind = kind;
    o->size = size;
}

void cli_export_options(pl_export_options *o) { pl_export_options_default(o); }

int cli_model_build_options(const cli_setup *c, pl_model_options *o)
{
    pl_error e = {0};
    *o = c->model;
    if (c->config && pl_config_load_model(c->config, o, &e)) return cli_report(&e);
    if (c->model.stiffening) o->stiffening = 1;
    /* the damping options given on the command line replace the file's [damping] keys */
    const pl_damping *d = &c->model.damping;
    if (cli_given(c, CLI_OPT_DALPHA)) o->damping.alpha = d->alpha;
    if (cli_given(c, CLI_OPT_DBETA)) o->damping.beta = d->beta;
    if (cli_given(c, CLI_OPT_DMODES)) o->damping.n_modes = d->n_modes;
    if (cli_given(c, CLI_OPT_DLOSS)) o->damping.loss_factor = d->loss_factor;
    if (cli_given(c, CLI_OPT_DZETA)) {
        o->damping.zeta = d->zeta;
        o->damping.n_zeta_list = d->n_zeta_list;
        memcpy(o->damping.zeta_list, d->zeta_list, sizeof d->zeta_list);
    }
    return CLI_OK;
}

int cli_setup_system(const cli_setup *c, const pl_params *p, pl_system **out)
{
    pl_error e = {0};
    pl_model_options o;
    int rc = cli_model_build_options(c, &o);
    if (rc) return rc;
    if (c->dry_run) {
        double bytes = 0.0;
        if (pl_system_estimate(p, &o, &bytes, &e)) return cli_report(&e);
        /* coordinates q: theta and the modes (AMM); theta, v and phi at the N nodes (reduced
         * FEM); and the N + 1 electrical d's (full FEM), less one per open sensor patch */
        long n = c->model.size, sensors = 0;
        for (int k = 0; k < p->n_patches; k++) sensors += p->patch[k].role == PL_PATCH_SENSOR;
        long ndof = c->model.kind == PL_MODEL_AMM ? 1 + n
                    : c->model.kind == PL_MODEL_FEM ? 1 + 2 * n : 2 + 3 * n - sensors;
        printf("model %s, N = %ld %s, ndof %ld, estimated memory %.3f MB\n",
               cli_model_name(c->model.kind), n, c->model.kind == PL_MODEL_AMM ? "modes" : "elements",
               ndof, bytes / 1e6);
        rc = cli_stdout_done();
        return rc ? rc : CLI_DONE;
    }
    return pl_system_build(p, &o, out, &e) ? cli_report(&e) : CLI_OK;
}

int cli_write_failed(const char *path, int errnum)
{
    return cli_fail(CLI_USAGE, "%s: write failed: %s", path, strerror(errnum ? errnum : EIO));
}

int cli_stdout_done(void)
{
    /* stdio drops the data of a failed write and keeps only the error flag: when nothing is left
     * to flush, the reason is the errno of that write (the last failing call) */
    int earlier = errno;
    if (fflush(stdout) != 0) return cli_write_failed("standard output", errno);
    if (ferror(stdout)) return cli_write_failed("standard output", earlier);
    return CLI_OK;
}

/* Output files are the library's atomic pl_outfile (devices, pipes and stdout written in place);
 * these only turn its errors into the CLI's exit status. */
int cli_outfile_open(const char *path, pl_outfile **out)
{
    pl_error e = {0};
    return pl_outfile_open(path, out, &e) ? cli_report(&e) : CLI_OK;
}

int cli_outfile_commit(pl_outfile *f)
{
    pl_error e = {0};
    return pl_outfile_commit(f, &e) ? cli_report(&e) : CLI_OK;
}

/* ---- JSON ---------------------------------------------------------------------------------- */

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
    return cli_stdout_done();
}
