/* libFuzzer harness: the CLI's strict number parsers (cli/common.c: cli_parse_int,
 * cli_parse_double, cli_parse_list), which read every numeric option (--elements, --t-end,
 * --fmin, --rtol, lists). The first input byte picks the parser and its range, the rest is the
 * option's value. Contract checked: success gives values inside [lo, hi] (finite), a list of 1
 * to max values; failure returns the usage status (2) and leaves the outputs alone. The
 * parsers' one-line error messages go to stderr, which is pointed at /dev/null meanwhile. */
#define _GNU_SOURCE
#include "fuzz_common.h"
#include "../../cli/cli.h"

#include <fcntl.h>
#include <math.h>
#include <unistd.h>

static int numbers_null_fd = -1;

static void numbers_quiet(int on, int *saved)
{
    fflush(stderr);
    if (on) {
        if (numbers_null_fd < 0) numbers_null_fd = open("/dev/null", O_WRONLY);
        *saved = dup(2);
        if (numbers_null_fd >= 0) dup2(numbers_null_fd, 2);
    } else if (*saved >= 0) {
        dup2(*saved, 2);
        close(*saved);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_cli_numbers";
    if (size < 1) return 0;
    static const double lo[4] = {0.0, 1e-300, -1e308, 1.0};
    static const double hi[4] = {1e6, 1.0, 1e308, 1e13};
    static const long ilo[4] = {1, 0, -2147483647L, 1};
    static const long ihi[4] = {2147483647L, 100, 2147483647L, 10000000};
    int which = data[0] % 3, range = (data[0] / 3) % 4;
    char *value = fuzz_cstring(data + 1, size - 1);
    int saved = -1;
    numbers_quiet(1, &saved);
    int rc = 0, iv = -7, n = -7;
    double dv = -7.0, list[8];
    for (int i = 0; i < 8; i++) list[i] = -7.0;
    if (which == 0) rc = cli_parse_int("--n", value, ilo[range], ihi[range], &iv);
    else if (which == 1) rc = cli_parse_double("--x", value, lo[range], hi[range], &dv);
    else rc = cli_parse_list("--list", value, lo[range], hi[range], list, 8, &n);
    numbers_quiet(0, &saved);
    if (rc != 0 && rc != CLI_USAGE) fuzz_fail(H, "unexpected return value", value);
    if (which == 0) {
        if (rc == 0 && (iv < ilo[range] || iv > ihi[range])) fuzz_fail(H, "integer outside its range", value);
        if (rc != 0 && iv != -7) fuzz_fail(H, "failed parse wrote the integer", value);
    } else if (which == 1) {
        if (rc == 0 && !(isfinite(dv) && dv >= lo[range] && dv <= hi[range]))
            fuzz_fail(H, "number outside its range", value);
        if (rc != 0 && dv != -7.0) fuzz_fail(H, "failed parse wrote the number", value);
    } else if (rc == 0) {
        if (n < 1 || n > 8) fuzz_fail(H, "list count outside 1..max", value);
        for (int i = 0; i < n; i++)
            if (!(isfinite(list[i]) && list[i] >= lo[range] && list[i] <= hi[range]))
                fuzz_fail(H, "list value outside its range", value);
        for (int i = n; i < 8; i++)
            if (list[i] != -7.0) fuzz_fail(H, "list wrote beyond its count", value);
    }
    free(value);
    return 0;
}
