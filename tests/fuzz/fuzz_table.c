/* libFuzzer harness: the CSV table reader behind table:FILE (pl_signal_table_from_text, from
 * memory: the bytes are the file, embedded NULs included). Contract checked: failure returns
 * *out == NULL and a one-line "NAME:LINE: why" or "NAME: why" message; success gives a table
 * whose knots are the breaks (strictly increasing) and whose value is finite and between the
 * smallest and the largest tabulated values everywhere (piecewise linear interpolation). */
#include "fuzz_common.h"
#include "input_signal.h" /* src/signal.h was renamed: it shadowed <signal.h> */

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_table";
    static const char *name = "fuzz.csv";
    if (size > FUZZ_MAX_INPUT) size = FUZZ_MAX_INPUT;
    pl_signal *sig = (pl_signal *)&sig;
    pl_error e = {0};
    pl_status st = pl_signal_table_from_text(name, (const char *)data, size, &sig, &e);
    fuzz_check_error(H, st, &e);
    if (st != PL_OK) {
        if (sig != NULL) fuzz_fail(H, "failure left *out set", e.message);
        if (st != PL_E_INVALID && st != PL_E_NOMEM) fuzz_fail(H, "unexpected status", e.message);
        if (strncmp(e.message, "fuzz.csv:", 9) != 0) fuzz_fail(H, "message does not name the file", e.message);
        return 0;
    }
    if (!sig) fuzz_fail(H, "success without a signal", NULL);
    /* the knots, as breaks over the whole line */
    int n = pl_signal_breaks(sig, -INFINITY, INFINITY, NULL, 0);
    if (n < 1) fuzz_fail(H, "a table without knots", NULL);
    double *t = malloc(sizeof(double) * (size_t)n);
    if (!t) abort();
    if (pl_signal_breaks(sig, -INFINITY, INFINITY, t, n) != n) fuzz_fail(H, "break count changed", NULL);
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < n; i++) {
        if (!isfinite(t[i])) fuzz_fail(H, "non-finite knot", NULL);
        if (i > 0 && !(t[i] > t[i - 1])) fuzz_fail(H, "knots not strictly increasing", NULL);
        double v = pl_signal_eval(sig, t[i]);
        if (!isfinite(v)) fuzz_fail(H, "non-finite value at a knot", NULL);
        if (v < lo) lo = v;
        if (v > hi) hi = v;
    }
    /* between the knots, before the first and after the last */
    for (int i = 0; i <= n; i++) {
        double x = i == 0 ? t[0] - 1.0 : i == n ? t[n - 1] + 1.0 : 0.5 * t[i - 1] + 0.5 * t[i];
        double v = pl_signal_eval(sig, x);
        if (!isfinite(v)) fuzz_fail(H, "non-finite interpolated value", NULL);
        if (v < lo - 1e-9 * fabs(lo) || v > hi + 1e-9 * fabs(hi))
            fuzz_fail(H, "interpolated value outside the tabulated range", NULL);
    }
    free(t);
    pl_signal_free(sig);
    return 0;
}
