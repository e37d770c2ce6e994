/* libFuzzer harness: named outputs (pl_output_parse: theta, tip, strain, strain@X, hub_rate,
 * tip_abs, tip_acc, charge:K, voltage:K). Each line of the input is one name, parsed for an AMM
 * and a FEM whose patches are an actuator, a sensor, both and an actuator (built once).
 * Contract checked: failure returns *out == NULL and a one-line message starting with
 * "output '"; success gives an output that keeps the name, has a unit, finite rows (all may be
 * left out: the AMM's strain@L is zero) and a finite value for a unit state. */
#include "fuzz_common.h"

#include <math.h>

static pl_system *output_sys[2];

static void output_init(void)
{
    if (output_sys[0]) return;
    pl_params p;
    pl_params_default(&p);
    p.patch[1].role = PL_PATCH_SENSOR;
    p.patch[2].role = PL_PATCH_BOTH;
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = PL_MODEL_AMM;
    o.size = 3;
    pl_error e = {0};
    if (pl_system_build(&p, &o, &output_sys[0], &e)) fuzz_fail("fuzz_output", "build amm", e.message);
    o.kind = PL_MODEL_FEM;
    o.size = 4;
    if (pl_system_build(&p, &o, &output_sys[1], &e)) fuzz_fail("fuzz_output", "build fem", e.message);
}

static void output_check(const char *H, const pl_system *s, const char *name)
{
    pl_output *o = (pl_output *)&o;
    pl_error e = {0};
    pl_status st = pl_output_parse(s, name, &o, &e);
    fuzz_check_error(H, st, &e);
    if (st != PL_OK) {
        if (o) fuzz_fail(H, "failed parse left an output", name);
        if (st != PL_E_INVALID) fuzz_fail(H, "unexpected status", e.message);
        if (strncmp(e.message, "output '", 8) != 0)
            fuzz_fail(H, "message does not start with output '", e.message);
        return;
    }
    if (strcmp(pl_output_name(o), name)) fuzz_fail(H, "name not kept", name);
    if (!*pl_output_unit(o)) fuzz_fail(H, "no unit", name);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
    double x[64], u[64];
    for (int i = 0; i < 64; i++) x[i] = u[i] = 1.0;
    for (int k = 0; k < 4; k++) {
        const double *r = pl_output_row(o, k);
        if (!r) continue;
        for (int i = 0; i < (k == PL_OUTPUT_U ? nu : n); i++)
            if (!isfinite(r[i])) fuzz_fail(H, "row not finite", name);
    }
    if (!isfinite(pl_output_eval(o, x, x, x, u))) fuzz_fail(H, "value not finite", name);
    pl_output_free(o);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_output";
    output_init();
    char *text = fuzz_cstring(data, size);
    char *save = text;
    for (int n = 0; save && n < 64; n++) {
        char *name = save;
        char *nl = strchr(name, '\n');
        if (nl) *nl = '\0';
        save = nl ? nl + 1 : NULL;
        for (int m = 0; m < 2; m++) output_check(H, output_sys[m], name);
    }
    free(text);
    return 0;
}
