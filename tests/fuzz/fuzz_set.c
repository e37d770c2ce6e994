/* libFuzzer harness: --set overrides (pl_config_set). The input is split at newlines into
 * successive assignments applied to the same parameters, as repeated --set options are.
 * Contract checked: failure leaves *p unchanged with a one-line "--set ARG: why" message;
 * success keeps the parameters valid. */
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_set";
    char *text = fuzz_cstring(data, size);
    pl_params p;
    pl_params_default(&p);
    char *save = text;
    for (int n = 0; save && n < 64; n++) {
        char *arg = save;
        char *nl = strchr(arg, '\n');
        if (nl) *nl = '\0';
        save = nl ? nl + 1 : NULL;
        pl_params before = p;
        pl_error e = {0};
        pl_status st = pl_config_set(&p, arg, &e);
        fuzz_check_error(H, st, &e);
        if (st != PL_OK) {
            if (st != PL_E_INVALID) fuzz_fail(H, "unexpected status", e.message);
            if (!fuzz_params_equal(&p, &before)) fuzz_fail(H, "failed --set changed *p", e.message);
            if (strncmp(e.message, "--set ", 6) != 0)
                fuzz_fail(H, "message does not start with --set", e.message);
            continue;
        }
        pl_error v = {0};
        if (pl_params_validate(&p, &v) != PL_OK) fuzz_fail(H, "accepted --set left invalid parameters", v.message);
    }
    free(text);
    return 0;
}
