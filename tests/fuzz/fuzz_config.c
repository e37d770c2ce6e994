/* libFuzzer harness: the parameter file reader (pl_config_load and pl_config_load_model, inih
 * underneath). The input is the file's bytes, served from a memfd through /proc/self/fd/N
 * (pl_config_load takes a path). Contract checked: failure leaves *p (*o) unchanged with a
 * one-line message naming the file; success gives parameters that validate and survive
 * pl_config_write -> load, and a stiffening of 0 or 1; a file pl_config_load accepts,
 * pl_config_load_model accepts too (it checks less). */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include <sys/mman.h>
#include <unistd.h>

static int config_fd = -1;
static char config_path[64];
static char config_dir[64];

static void config_cleanup(void) { rmdir(config_dir); }

static void config_init(void)
{
    if (config_fd >= 0) return;
    config_fd = memfd_create("fuzz_config.ini", 0);
    if (config_fd < 0) abort();
    snprintf(config_path, sizeof config_path, "/proc/self/fd/%d", config_fd);
    snprintf(config_dir, sizeof config_dir, "/tmp/plfuzzcfgXXXXXX");
    if (!mkdtemp(config_dir)) abort();
    atexit(config_cleanup);
}

static void config_feed(const uint8_t *data, size_t size)
{
    if (ftruncate(config_fd, 0) != 0) abort();
    size_t done = 0;
    while (done < size) {
        ssize_t w = pwrite(config_fd, data + done, size - done, (off_t)done);
        if (w <= 0) abort();
        done += (size_t)w;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_config";
    if (size > FUZZ_MAX_INPUT) size = FUZZ_MAX_INPUT;
    config_init();
    config_feed(data, size);

    pl_params p, before;
    pl_params_default(&p);
    /* start from something else than the defaults so "unchanged" is a real check */
    p.tip_mass = 0.125;
    p.n_patches = 2;
    before = p;
    pl_error e = {0};
    pl_status st = pl_config_load(config_path, &p, &e);
    fuzz_check_error(H, st, &e);
    pl_model_options o, o_before;
    pl_model_options_default(&o);
    o.stiffening = 1; /* the file's "off" must show */
    o_before = o;
    pl_error em = {0};
    pl_status sm = pl_config_load_model(config_path, &o, &em);
    fuzz_check_error(H, sm, &em);
    if (sm != PL_OK) {
        if (o.stiffening != o_before.stiffening) fuzz_fail(H, "failed model load changed *o", em.message);
        if (strncmp(em.message, config_path, strlen(config_path)) != 0)
            fuzz_fail(H, "model load message does not start with the file name", em.message);
        if (st == PL_OK) fuzz_fail(H, "pl_config_load accepted what pl_config_load_model refused", em.message);
    } else if (o.stiffening != 0 && o.stiffening != 1) {
        fuzz_fail(H, "stiffening not 0 or 1", NULL);
    }
    if (st != PL_OK) {
        if (!fuzz_params_equal(&p, &before)) fuzz_fail(H, "failed load changed *p", e.message);
        if (strncmp(e.message, config_path, strlen(config_path)) != 0)
            fuzz_fail(H, "message does not start with the file name", e.message);
        if (st != PL_E_INVALID && st != PL_E_IO && st != PL_E_NOMEM)
            fuzz_fail(H, "unexpected status", e.message);
        return 0;
    }
    pl_error v = {0};
    if (pl_params_validate(&p, &v) != PL_OK) fuzz_fail(H, "accepted parameters do not validate", v.message);

    /* round trip: what was read is written and read back to the same values */
    char out[128];
    snprintf(out, sizeof out, "%s/p.ini", config_dir);
    if (pl_config_write(out, &p, &e) != PL_OK) fuzz_fail(H, "pl_config_write failed", e.message);
    pl_params q;
    pl_params_default(&q);
    q.n_patches = 1;
    if (pl_config_load(out, &q, &e) != PL_OK) fuzz_fail(H, "written file does not load", e.message);
    if (!fuzz_params_equal(&p, &q)) fuzz_fail(H, "write -> load round trip changed a value", NULL);
    unlink(out);
    return 0;
}
