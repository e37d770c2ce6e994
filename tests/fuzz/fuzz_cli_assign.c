/* libFuzzer harness: the NAME=VALUE values of the design options (cli/assign.c:
 * cli_parse_assignment, which reads --weight, --input-weight, --process-noise and
 * --measurement-noise). The input is the option's value. Contract checked: success gives the text
 * before the first '=' as the name (1 to CLI_SIGNAL_LEN - 1 bytes, NUL-terminated) and a finite
 * value > 0; failure returns the usage status (2) and leaves the name and the value alone. The
 * one-line error messages go to stderr, which is pointed at /dev/null meanwhile. */
#define _GNU_SOURCE
#include "fuzz_common.h"
#include "../../cli/design_io.h"

#include <fcntl.h>
#include <math.h>
#include <unistd.h>

static int assign_null_fd = -1;

static void assign_quiet(int on, int *saved)
{
    fflush(stderr);
    if (on) {
        if (assign_null_fd < 0) assign_null_fd = open("/dev/null", O_WRONLY);
        *saved = dup(2);
        if (assign_null_fd >= 0) dup2(assign_null_fd, 2);
    } else if (*saved >= 0) {
        dup2(*saved, 2);
        close(*saved);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_cli_assign";
    char *arg = fuzz_cstring(data, size);
    char name[CLI_SIGNAL_LEN + 8];
    memset(name, 'x', sizeof name);
    double value = -7.0;
    int saved = -1;
    assign_quiet(1, &saved);
    int rc = cli_parse_assignment("--weight", arg, "W", name, CLI_SIGNAL_LEN, &value);
    assign_quiet(0, &saved);
    if (rc != 0 && rc != CLI_USAGE) fuzz_fail(H, "unexpected return value", arg);
    if (rc != 0) {
        for (size_t i = 0; i < sizeof name; i++)
            if (name[i] != 'x') fuzz_fail(H, "failed parse wrote the name", arg);
        if (value != -7.0) fuzz_fail(H, "failed parse wrote the value", arg);
    } else {
        size_t n = strnlen(name, CLI_SIGNAL_LEN);
        if (n == 0 || n >= CLI_SIGNAL_LEN) fuzz_fail(H, "name empty or unterminated", arg);
        if (strncmp(name, arg, n) != 0 || arg[n] != '=') fuzz_fail(H, "name is not the text before '='", arg);
        if (memchr(name, '=', n)) fuzz_fail(H, "name holds '='", arg);
        if (!(isfinite(value) && value > 0.0)) fuzz_fail(H, "value not finite and positive", arg);
        if (name[CLI_SIGNAL_LEN] != 'x') fuzz_fail(H, "wrote beyond the name buffer", arg);
    }
    free(arg);
    return 0;
}
