/* The frequency-domain commands' shared parts: input names, root lists (poles, zeros) in the
 * three formats. */
#include "freq_cli.h"

#include <math.h>
#include <string.h>
#include <strings.h>

int cli_freq_input(const char *v, const pl_params *p, int *out)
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

const char *cli_pole_kind(int kind)
{
    return kind == PL_POLE_RIGID ? "rigid" : kind == PL_POLE_ELECTRICAL ? "electrical" : "elastic";
}

const char *cli_zero_kind(double re, double im)
{
    if (re == 0.0 && im == 0.0) return "origin";
    if (re == 0.0) return "imaginary";
    if (im == 0.0) return "real";
    return "complex";
}

const char *cli_model_line(const cli_setup *c, const pl_system *s, char *buf, size_t len)
{
    char lin[160];
    snprintf(buf, len, "model %s (%d %s, %d coordinates), %s", cli_model_name(c->model.kind), pl_system_size(s),
             c->model.kind == PL_MODEL_AMM ? "modes" : "elements", pl_system_ndof(s),
             cli_linearization(s, lin, sizeof lin));
    return buf;
}

cJSON *cli_roots_meta(const cli_setup *c, const pl_system *s)
{
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "model", cli_model_name(c->model.kind));
    cJSON_AddNumberToObject(doc, c->model.kind == PL_MODEL_AMM ? "modes" : "elements", pl_system_size(s));
    cJSON_AddNumberToObject(doc, "ndof", pl_system_ndof(s));
    cli_json_add_build(doc, s);
    return doc;
}

int cli_roots_format_of(const cli_setup *c, cli_roots_format *f)
{
    const char *path = c->out, *dot = path ? strrchr(path, '.') : NULL;
    int json = c->json || (dot && !strcasecmp(dot, ".json") && !strchr(dot, '/'));
    *f = json ? CLI_ROOTS_JSON : path ? CLI_ROOTS_CSV : CLI_ROOTS_TEXT;
    if (path && cli_check_extension(c, path, json ? "json" : "csv", json ? "the JSON output" : "the CSV output",
                                    json ? "FILE.json, or no --json for CSV" : "FILE.csv or FILE.json"))
        return CLI_USAGE;
    return CLI_OK;
}

static double zeta_of(double re, double im)
{
    double w = hypot(re, im), z = w > 0.0 ? -re / w : NAN;
    return z == 0.0 ? 0.0 : z; /* no "-0" for an undamped root */
}

int cli_roots_emit(const cli_setup *c, cli_roots_format f, cli_roots *r)
{
    if (f == CLI_ROOTS_JSON) {
        cJSON *arr = cJSON_AddArrayToObject(r->meta, r->what);
        for (int i = 0; i < r->n; i++) {
            cJSON *o = cJSON_CreateObject();
            cJSON_AddNumberToObject(o, "index", i + 1);
            if (r->mode) cJSON_AddNumberToObject(o, "mode", r->mode[i] + 1);
            cJSON_AddStringToObject(o, "kind", r->kind[i]);
            cli_json_add_number(o, "freq_hz", hypot(r->re[i], r->im[i]) / (2.0 * 3.14159265358979323846));
            cli_json_add_number(o, "omega_rad_s", hypot(r->re[i], r->im[i]));
            cli_json_add_number(o, "zeta", zeta_of(r->re[i], r->im[i]));
            cli_json_add_number(o, "re_rad_s", r->re[i]);
            cli_json_add_number(o, "im_rad_s", r->im[i]);
            cJSON_AddItemToArray(arr, o);
        }
        cJSON *doc = r->meta;
        r->meta = NULL;
        if (!c->out || !strcmp(c->out, "-")) return cli_json_emit(doc);
        char *text = cJSON_Print(doc);
        cJSON_Delete(doc);
        if (!text) return cli_fail(CLI_RUNTIME, "out of memory writing JSON");
        pl_outfile *of = NULL;
        int rc = cli_outfile_open(c->out, &of);
        if (!rc) {
            fprintf(pl_outfile_stream(of), "%s\n", text);
            rc = cli_outfile_commit(of);
        }
        cJSON_free(text);
        return rc;
    }
    cJSON_Delete(r->meta);
    r->meta = NULL;
    const double tau = 2.0 * 3.14159265358979323846;
    if (f == CLI_ROOTS_CSV) {
        pl_outfile *of = NULL;
        int rc = cli_outfile_open(c->out, &of);
        if (rc) return rc;
        FILE *fp = pl_outfile_stream(of);
        fprintf(fp, "index,%skind,freq_Hz,omega_rad_s,zeta,re_rad_s,im_rad_s\n", r->mode ? "mode," : "");
        for (int i = 0; i < r->n; i++) {
            double w = hypot(r->re[i], r->im[i]);
            fprintf(fp, "%d,", i + 1);
            if (r->mode) fprintf(fp, "%d,", r->mode[i] + 1);
            fprintf(fp, "%s,%.17g,%.17g,%.17g,%.17g,%.17g\n", r->kind[i], w / tau, w, zeta_of(r->re[i], r->im[i]),
                    r->re[i], r->im[i]);
        }
        return cli_outfile_commit(of);
    }
    printf("# %s\n", r->title);
    printf("%-5s %s%-10s %-20s %-20s %-12s %-20s %s\n", r->what[0] == 'p' ? "pole" : "zero", r->mode ? "mode  " : "",
           "kind", "freq_Hz", "omega_rad_s", "zeta", "re_rad_s", "im_rad_s");
    for (int i = 0; i < r->n; i++) {
        double w = hypot(r->re[i], r->im[i]);
        printf("%-5d ", i + 1);
        if (r->mode) printf("%-5d ", r->mode[i] + 1);
        printf("%-10s %-20.12g %-20.12g %-12.6g %-20.12g %.12g\n", r->kind[i], w / tau, w,
               zeta_of(r->re[i], r->im[i]), r->re[i], r->im[i]);
    }
    return cli_stdout_done();
}
