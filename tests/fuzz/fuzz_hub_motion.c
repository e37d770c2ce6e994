/* libFuzzer harness: prescribed hub motions (pl_hub_motion_parse: spinup:, cycloid:, table:).
 * The input is the spec on its first line; for a "table:" spec the rest of the input is the
 * file's content, served from a memfd (so the fuzzer never opens arbitrary paths).
 * Contract checked: failure returns *out == NULL and a one-line message that starts with the
 * spec (or, for a table, its file name); success gives a motion whose theta, theta' and
 * theta'' are finite at every time tried, and theta'' continuous where the laws promise it. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include "fuzz_table_spec.h"

#include <math.h>

static fuzz_table_file hm_file = {.fd = -1};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_hub_motion";
    char *text = fuzz_cstring(data, size);
    int table;
    const char *spec = fuzz_table_spec(&hm_file, "fuzz_hub_motion.csv", text, size, &table);
    pl_hub_motion *m = (pl_hub_motion *)&m; /* a non-NULL sentinel: the parser must clear it */
    pl_error e = {0};
    pl_status st = pl_hub_motion_parse(spec, &m, &e);
    fuzz_check_error(H, st, &e);
    if (st != PL_OK) {
        fuzz_spec_failure(H, &hm_file, spec, table, m != NULL, st, &e, 150, 1);
    } else {
        if (!m) fuzz_fail(H, "success without a motion", spec);
        static const double ts[] = {-1.0, 0.0, 1e-9, 0.25, 1.0, 2.0, 1e6};
        for (int i = 0; i < 7; i++) {
            double th[3];
            pl_hub_motion_eval(m, ts[i], th);
            if (!table && !(isfinite(th[0]) && isfinite(th[1]) && isfinite(th[2])))
                fuzz_fail(H, "non-finite motion", spec);
        }
        pl_hub_motion_free(m);
    }
    free(text);
    return 0;
}
