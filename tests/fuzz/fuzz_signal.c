/* libFuzzer harness: input specs (pl_signal_parse: 0, pulse:, step:, sine:, chirp:, table:).
 * The input is the spec on its first line; for a "table:" spec the rest of the input is the
 * file's content, served from a memfd (so the fuzzer never opens arbitrary paths).
 * Contract checked: failure returns *out == NULL and a one-line message that starts with the
 * spec (or the table's file name); success gives a signal whose breaks lie strictly inside the
 * interval asked for, in increasing order, and whose values are finite wherever the spec cannot
 * overflow (pulse, step, tables; sine and chirp are amp sin(...) and may reach sin(inf)). */
#define _GNU_SOURCE
#include "fuzz_common.h"
#include "input_signal.h" /* src/signal.h was renamed: it shadowed <signal.h> */

#include "fuzz_table_spec.h"

#include <math.h>

static fuzz_table_file signal_file = {.fd = -1};

static void signal_check(const char *H, const char *spec, const pl_signal *sig)
{
    static const double t0[] = {-1.0, 0.0, 0.5, 1e-3};
    static const double t1[] = {1.0, 2.0, 1e3, 1e-3};
    for (int k = 0; k < 4; k++) {
        int n = pl_signal_breaks(sig, t0[k], t1[k], NULL, 0);
        if (n < 0) fuzz_fail(H, "negative break count", spec);
        double times[64];
        int m = pl_signal_breaks(sig, t0[k], t1[k], times, 64);
        if (m != n) fuzz_fail(H, "break count depends on the buffer", spec);
        for (int i = 0; i < n && i < 64; i++) {
            if (!(times[i] > t0[k] && times[i] < t1[k])) fuzz_fail(H, "break outside (t0, t1)", spec);
            if (i > 0 && !(times[i] > times[i - 1])) fuzz_fail(H, "breaks not increasing", spec);
        }
    }
    int may_overflow = !strncmp(spec, "sine:", 5) || !strncmp(spec, "chirp:", 6);
    static const double ts[] = {-1.0, 0.0, 1e-9, 0.25, 1.0, 2.0, 1e6};
    for (int i = 0; i < 7; i++) {
        double v = pl_signal_eval(sig, ts[i]);
        if (!may_overflow && !isfinite(v)) fuzz_fail(H, "non-finite value", spec);
        double mid = ts[i] + 1e-6;
        double w = pl_signal_eval_piece(sig, ts[i], mid);
        if (!may_overflow && !isfinite(w)) fuzz_fail(H, "non-finite piece value", spec);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_signal";
    char *text = fuzz_cstring(data, size);
    int table;
    const char *spec = fuzz_table_spec(&signal_file, "fuzz_signal.csv", text, size, &table);
    pl_signal *sig = (pl_signal *)&sig; /* a non-NULL sentinel: the parser must clear it */
    pl_error e = {0};
    pl_status st = pl_signal_parse(spec, &sig, &e);
    fuzz_check_error(H, st, &e);
    if (st != PL_OK) {
        fuzz_spec_failure(H, &signal_file, spec, table, sig != NULL, st, &e, 200, 0);
    } else {
        if (!sig) fuzz_fail(H, "success without a signal", spec);
        signal_check(H, spec, sig);
        pl_signal_free(sig);
    }
    free(text);
    return 0;
}
