/* The hub reference maneuver from a spec string: none, step:ANGLE[,T0], cycloid:ANGLE,DURATION[,T0]. */
#include "control_io.h"

#include <string.h>

#define ALLOWED_REFS "none, step:ANGLE[,T0], cycloid:ANGLE,DURATION[,T0] with DURATION > 0 s, T0 >= 0 s"

pl_status pl_reference_parse(const char *spec, pl_reference *out, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    if (!spec || !out) return pl_fail(err, PL_E_INVALID, "reference is missing (allowed: " ALLOWED_REFS ")");
    const char *sq = pl_ctl_quote(spec, q);
    if (!strcmp(spec, "none")) {
        *out = (pl_reference){PL_REF_NONE, 0.0, 0.0, 0.0};
        return PL_OK;
    }
    int cycloid = !strncmp(spec, "cycloid:", 8);
    if (!cycloid && strncmp(spec, "step:", 5))
        return pl_fail(err, PL_E_INVALID, "%s: unknown reference (allowed: " ALLOWED_REFS ")", sq);
    static const char *const step_names[] = {"ANGLE", "T0"}, *const cyc_names[] = {"ANGLE", "DURATION", "T0"};
    const char *const *names = cycloid ? cyc_names : step_names;
    int min = cycloid ? 2 : 1, max = cycloid ? 3 : 2, n = 0;
    double v[3] = {0.0, 0.0, 0.0};
    const char *p = spec + (cycloid ? 8 : 5);
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if (n >= max)
            return pl_fail(err, PL_E_INVALID, "%s: too many values (allowed: " ALLOWED_REFS ")", sq);
        if (!pl_parse_number(p, len, &v[n]))
            return pl_fail(err, PL_E_INVALID, "%s: %s is not a finite number (allowed: " ALLOWED_REFS ")", sq,
                           names[n]);
        n++;
        if (!comma) break;
        p = comma + 1;
    }
    if (n < min)
        return pl_fail(err, PL_E_INVALID, "%s: %s is missing (allowed: " ALLOWED_REFS ")", sq, names[n]);
    pl_reference r = {cycloid ? PL_REF_CYCLOID : PL_REF_STEP, v[0], 0.0, 0.0};
    if (cycloid) {
        r.duration = v[1];
        r.t0 = n > 2 ? v[2] : 0.0;
        if (!(r.duration > 0.0))
            return pl_fail(err, PL_E_INVALID, "%s: DURATION must be > 0 (allowed: " ALLOWED_REFS ")", sq);
    } else {
        r.t0 = n > 1 ? v[1] : 0.0;
    }
    if (!(r.t0 >= 0.0))
        return pl_fail(err, PL_E_INVALID, "%s: T0 must be >= 0 (allowed: " ALLOWED_REFS ")", sq);
    *out = r;
    return PL_OK;
}
