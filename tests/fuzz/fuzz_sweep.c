/* libFuzzer harness: the two parsers of piezolink sweep's parameter sets (cli/sweep_sets.c): the
 * --vary grammar KEY=START:STOP[:lin|log]:COUNT (sweep_vary_parse) and the CSV of sets
 * (sweep_csv_parse). The first input byte picks the parser (even: --vary, odd: CSV), the rest is
 * the option's value or the file. Contract checked: --vary success gives a key the sweep accepts,
 * 1 to SWEEP_MAX_COUNT finite values, monotone from START to STOP; CSV success gives 1 to
 * SWEEP_MAX_KEYS accepted, distinct keys and at least one set of finite values; failure returns
 * the usage status (2) and leaves no values. The one-line errors go to /dev/null meanwhile. */
#define _GNU_SOURCE
#include "fuzz_common.h"
#include "../../cli/sweep.h"

#include <fcntl.h>
#include <math.h>
#include <unistd.h>

static int sweep_null_fd = -1;

static void sweep_quiet(int on, int *saved)
{
    fflush(stderr);
    if (on) {
        if (sweep_null_fd < 0) sweep_null_fd = open("/dev/null", O_WRONLY);
        *saved = dup(2);
        if (sweep_null_fd >= 0) dup2(sweep_null_fd, 2);
    } else if (*saved >= 0) {
        dup2(*saved, 2);
        close(*saved);
    }
}

static void check_vary(const char *arg)
{
    static const char *H = "fuzz_sweep";
    char key[SWEEP_KEY_LEN];
    double *v = (double *)&key; /* must become NULL or the values */
    long n = -7;
    int saved = -1;
    sweep_quiet(1, &saved);
    int rc = sweep_vary_parse(arg, key, &v, &n);
    int known = rc == 0 ? sweep_key_check("fuzz", key) : 0;
    sweep_quiet(0, &saved);
    if (rc != 0) {
        if (rc != CLI_USAGE) fuzz_fail(H, "--vary: unexpected return value", arg);
        if (v) fuzz_fail(H, "--vary: failed parse left values", arg);
        return;
    }
    if (known != 0) fuzz_fail(H, "--vary: accepted an unknown key", arg);
    if (!v || n < 1 || n > SWEEP_MAX_COUNT) fuzz_fail(H, "--vary: count out of range", arg);
    for (long i = 0; i < n; i++) {
        if (!isfinite(v[i])) fuzz_fail(H, "--vary: a value is not finite", arg);
        if (i && (v[n - 1] >= v[0] ? v[i] < v[i - 1] : v[i] > v[i - 1]))
            fuzz_fail(H, "--vary: values not monotone from START to STOP", arg);
    }
    free(v);
}

static void check_csv(const char *text, size_t len)
{
    static const char *H = "fuzz_sweep";
    sweep_sets s;
    int saved = -1;
    sweep_quiet(1, &saved);
    int rc = sweep_csv_parse(text, len, "fuzz.csv", &s);
    int known = 0;
    for (int k = 0; rc == 0 && k < s.nkeys; k++) known |= sweep_key_check("fuzz", s.key[k]);
    sweep_quiet(0, &saved);
    if (rc != 0) {
        if (rc != CLI_USAGE) fuzz_fail(H, "CSV: unexpected return value", "");
        if (s.v) fuzz_fail(H, "CSV: failed parse left values", "");
        return;
    }
    if (s.nkeys < 1 || s.nkeys > SWEEP_MAX_KEYS || s.nsets < 1 || !s.v) fuzz_fail(H, "CSV: no keys or sets", "");
    if (known) fuzz_fail(H, "CSV: accepted an unknown key", "");
    for (int a = 0; a < s.nkeys; a++)
        for (int b = 0; b < a; b++)
            if (!strcmp(s.key[a], s.key[b])) fuzz_fail(H, "CSV: a repeated key", "");
    for (long i = 0; i < s.nsets * s.nkeys; i++)
        if (!isfinite(s.v[i])) fuzz_fail(H, "CSV: a value is not finite", "");
    sweep_sets_free(&s);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0) return 0;
    if (size > FUZZ_MAX_INPUT) size = FUZZ_MAX_INPUT;
    char *arg = fuzz_cstring(data + 1, size - 1);
    if (data[0] % 2 == 0) check_vary(arg);
    else check_csv((const char *)data + 1, size - 1);
    free(arg);
    return 0;
}
