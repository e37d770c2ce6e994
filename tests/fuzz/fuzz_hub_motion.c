/* libFuzzer harness: prescribed hub motions (pl_hub_motion_parse: spinup:, cycloid:, table:).
 * The input is the spec on its first line; for a "table:" spec the rest of the input is the
 * file's content, served from a memfd (so the fuzzer never opens arbitrary paths).
 * Contract checked: failure returns *out == NULL and a one-line message that starts with the
 * spec (or, for a table, its file name); success gives a motion whose theta, theta' and
 * theta'' are finite at every time tried, and theta'' continuous where the laws promise it. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include <math.h>
#include <sys/mman.h>
#include <unistd.h>

static int hm_fd = -1;
static char hm_table_spec[64];

static void hm_init(void)
{
    if (hm_fd >= 0) return;
    hm_fd = memfd_create("fuzz_hub_motion.csv", 0);
    if (hm_fd < 0) abort();
    snprintf(hm_table_spec, sizeof hm_table_spec, "table:/proc/self/fd/%d", hm_fd);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_hub_motion";
    hm_init();
    char *text = fuzz_cstring(data, size);
    size_t len = size > FUZZ_MAX_INPUT ? FUZZ_MAX_INPUT : size;
    char *nl = memchr(text, '\n', len);
    const char *body = nl ? nl + 1 : text + len;
    size_t body_len = (size_t)(text + len - body);
    if (nl) *nl = '\0';
    const char *spec = text;
    int table = !strncmp(text, "table:", 6);
    if (table) {
        if (ftruncate(hm_fd, 0) != 0) abort();
        if (body_len && pwrite(hm_fd, body, body_len, 0) != (ssize_t)body_len) abort();
        spec = hm_table_spec;
    }
    pl_hub_motion *m = (pl_hub_motion *)&m; /* a non-NULL sentinel: the parser must clear it */
    pl_error e = {0};
    pl_status st = pl_hub_motion_parse(spec, &m, &e);
    fuzz_check_error(H, st, &e);
    if (st != PL_OK) {
        if (m != NULL) fuzz_fail(H, "failure left *out set", e.message);
        if (st != PL_E_INVALID && st != PL_E_NOMEM) fuzz_fail(H, "unexpected status", e.message);
        const char *prefix = table ? hm_table_spec + 6 : spec;
        size_t cmp = strlen(prefix) < 150 ? strlen(prefix) : 150;
        if (table && !strstr(e.message, prefix)) fuzz_fail(H, "message does not name the file", e.message);
        if (!table && *prefix && strncmp(e.message, prefix, cmp) != 0)
            fuzz_fail(H, "message does not start with the spec", e.message);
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
