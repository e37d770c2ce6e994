/* NAME=VALUE option values of `piezolink design` (--weight, --input-weight, --process-noise,
 * --measurement-noise): a signal or input name and a positive finite number (design_io.h). */
#include "design_io.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int cli_parse_assignment(const char *option, const char *arg, const char *what, char *name, size_t len,
                         double *value)
{
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg)
        return cli_fail(CLI_USAGE, "%s %s: not NAME=%s (allowed: a name, '=' and a number > 0)", option, arg, what);
    size_t nl = (size_t)(eq - arg);
    if (nl >= len || nl >= CLI_SIGNAL_LEN)
        return cli_fail(CLI_USAGE, "%s %s: the name is longer than %d characters (allowed: the model's names)",
                        option, arg, (int)(len < CLI_SIGNAL_LEN ? len : CLI_SIGNAL_LEN) - 1);
    const char *v = eq + 1;
    char *end = NULL;
    errno = 0;
    double x = strtod(v, &end);
    if (!*v || *end || errno == ERANGE || !isfinite(x))
        return cli_fail(CLI_USAGE, "%s %s: %s = '%s' is not a finite number (allowed: a number > 0)", option, arg,
                        what, v);
    if (!(x > 0.0))
        return cli_fail(CLI_USAGE, "%s %s: %s = %s: out of range (allowed: > 0)", option, arg, what, v);
    memcpy(name, arg, nl);
    name[nl] = '\0';
    *value = x;
    return CLI_OK;
}
