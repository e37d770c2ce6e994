/* Resource limits: a model whose matrices would not fit is refused up front,
 * before any allocation, with the memory it would need; the estimate grows linearly with N and
 * bounds what a build really takes; `--dry-run` prints it and exits 0. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* An allocator that counts calls and tracks the live and peak bytes (a size header per block). */
typedef struct meter {
    long calls;
    double live, peak; /* bytes */
} meter;
static meter g_meter;

static void *meter_alloc(size_t size, void *user)
{
    meter *m = user;
    m->calls++;
    size_t *p = malloc(size + 16);
    if (!p) return NULL;
    p[0] = size;
    m->live += (double)size;
    if (m->live > m->peak) m->peak = m->live;
    return (char *)p + 16;
}

static void meter_free(void *ptr, void *user)
{
    meter *m = user;
    if (!ptr) return;
    size_t *p = (size_t *)(void *)((char *)ptr - 16);
    m->live -= (double)p[0];
    free(p);
}

static void meter_on(void)
{
    memset(&g_meter, 0, sizeof g_meter);
    pl_set_allocator(meter_alloc, meter_free, &g_meter);
}
static void meter_off(void) { pl_set_allocator(NULL, NULL, NULL); }

static double estimate(pl_model_kind kind, int size, pl_magnetic_field mag)
{
    pl_params p;
    pl_params_default(&p);
    pl_model_options o = {.kind = kind, .size = size, .magnetic = mag};
    double bytes = -1.0;
    pl_error e = {0};
    pl_status st = pl_system_estimate(&p, &o, &bytes, &e);
    if (st) print_error("%s\n", e.message);
    assert_int_equal(st, PL_OK);
    assert_true(bytes > 0.0);
    return bytes;
}

/* The number of GB quoted in a message ("... need 1.96e+03 GB ..."), or -1. */
static double message_gb(const char *msg)
{
    const char *at = strstr(msg, " GB");
    if (!at) return -1.0;
    const char *start = at;
    while (start > msg && start[-1] != ' ') start--;
    return strtod(start, NULL);
}

static void billion_elements_refused_up_front(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 2; m++) {
        pl_model_options o = {.kind = kinds[m], .size = 1000000000, .magnetic = PL_MAGNETIC_ELEMENT};
        pl_system *s = (pl_system *)&s;
        pl_error e = {0};
        meter_on();
        pl_status st = pl_system_build(&p, &o, &s, &e);
        meter_off();
        assert_int_equal(st, PL_E_NOMEM);
        assert_null(s);
        assert_int_equal(g_meter.calls, 0); /* refused before a single allocation */
        /* the memory it would need: linear in N, so 1000 times that of 1e6 elements */
        double gb = message_gb(e.message);
        double expect = 1000.0 * estimate(kinds[m], 1000000, PL_MAGNETIC_ELEMENT) / 1e9;
        if (!(fabs(gb - expect) <= 0.01 * expect)) print_error("'%s': expected %.4g GB\n", e.message, expect);
        assert_rel(gb, expect, 0.01);
        assert_true(gb > 500.0); /* about 0.7 TB (full) to 1.1 TB (reduced): beyond any machine */
        /* the estimate itself refuses the same way */
        double bytes = 0.0;
        assert_int_equal(pl_system_estimate(&p, &o, &bytes, &e), PL_E_NOMEM);
        assert_rel(message_gb(e.message), expect, 0.01);
    }
}

static void ten_million_elements(void **state)
{
    (void)state;
    /* PL_MAX_ELEMENTS itself: the estimate answers (about 10.6 GB reduced, 7.1 GB full, whose
     * sparse B and C and absent name arrays leave fewer vectors of nz), the reduced build refuses
     * before allocating since the model would not leave room on a 24 GB machine (8 GB limit in
     * fem.c); the full one is within that limit and not built here (7 GB in a unit test) */
    assert_int_equal(PL_MAX_ELEMENTS, 10000000);
    pl_params p;
    pl_params_default(&p);
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 2; m++) {
        double bytes = estimate(kinds[m], PL_MAX_ELEMENTS, PL_MAGNETIC_ELEMENT);
        assert_true(bytes > 4e9 && bytes < 24e9);
        if (bytes <= 8e9) continue;
        pl_model_options o = {.kind = kinds[m], .size = PL_MAX_ELEMENTS, .magnetic = PL_MAGNETIC_ELEMENT};
        pl_system *s = (pl_system *)&s;
        pl_error e = {0};
        meter_on();
        pl_status st = pl_system_build(&p, &o, &s, &e);
        meter_off();
        if (st == PL_OK) { /* a build within memory is allowed too, if it fits */
            assert_true(g_meter.peak <= bytes);
            pl_system_free(s);
            continue;
        }
        assert_int_equal(st, PL_E_NOMEM);
        assert_null(s);
        assert_int_equal(g_meter.calls, 0);
        assert_rel(message_gb(e.message), bytes / 1e9, 0.01);
    }
    /* one more element than the limit: refused as too large, naming the memory */
    pl_model_options o = {.kind = PL_MODEL_FEM, .size = PL_MAX_ELEMENTS + 1, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_error e = {0};
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_NOMEM);
    assert_true(message_gb(e.message) > 8.0);
}

static void root_field_is_dense(void **state)
{
    (void)state;
    /* the root-integrated magnetic field couples every element (half bandwidth 3N): the
     * estimate grows like N^2 and a large N is refused before any allocation */
    double e1 = estimate(PL_MODEL_FEM_FULL, 1000, PL_MAGNETIC_ROOT);
    double e2 = estimate(PL_MODEL_FEM_FULL, 2000, PL_MAGNETIC_ROOT);
    assert_rel(e2 / e1, 4.0, 0.01);
    pl_params p;
    pl_params_default(&p);
    pl_model_options o = {.kind = PL_MODEL_FEM_FULL, .size = 100000, .magnetic = PL_MAGNETIC_ROOT};
    pl_system *s = (pl_system *)&s;
    pl_error e = {0};
    meter_on();
    pl_status st = pl_system_build(&p, &o, &s, &e);
    meter_off();
    assert_true(st == PL_E_INVALID || st == PL_E_NOMEM);
    assert_null(s);
    assert_int_equal(g_meter.calls, 0);
    assert_non_null(strstr(e.message, "elements = 100000"));
    assert_non_null(strstr(e.message, "allowed"));
}

static void estimate_linear_and_honest(void **state)
{
    (void)state;
    /* linear in N for the banded models (ratio of 2 for twice the elements, to 0.1 %) */
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 2; m++) {
        double a = estimate(kinds[m], 100000, PL_MAGNETIC_ELEMENT);
        double b = estimate(kinds[m], 200000, PL_MAGNETIC_ELEMENT);
        assert_rel(b / a, 2.0, 1e-3);
    }
    /* and it bounds what a build takes through the allocator: N = 20000 (~40 MB) */
    pl_model_kind all[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    int sizes[3] = {60, 20000, 20000};
    pl_params p;
    pl_params_default(&p);
    for (int m = 0; m < 3; m++) {
        double est = estimate(all[m], sizes[m], PL_MAGNETIC_ELEMENT);
        pl_model_options o = {.kind = all[m], .size = sizes[m], .magnetic = PL_MAGNETIC_ELEMENT};
        pl_system *s = NULL;
        pl_error e = {0};
        meter_on();
        assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_OK);
        double held = g_meter.live, peak = g_meter.peak;
        pl_system_free(s);
        meter_off();
        /* the AMM's transient quadrature work (about 1.7 MB at 60 modes) is not in its estimate,
         * which counts what the model keeps; the FEM estimate bounds the peak */
        double bound = all[m] == PL_MODEL_AMM ? held : peak;
        if (!(bound <= est && held >= 0.25 * est))
            print_error("model %d N %d: estimate %.4g B, peak %.4g B, held %.4g B\n", m, sizes[m], est,
                        peak, held);
        assert_true(bound <= est);       /* never more than announced */
        assert_true(held >= 0.25 * est); /* and not a wild overestimate */
    }
}

static void other_limits(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_error e = {0};
    pl_system *s = NULL;
    pl_model_options o = {.kind = PL_MODEL_AMM, .size = PL_MAX_MODES + 1, .magnetic = PL_MAGNETIC_ELEMENT};
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "modes = 101"));
    o.kind = PL_MODEL_FEM;
    o.size = 4;
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_OK);
    /* dense copies refused above their limit */
    assert_int_equal(pl_system_dense(s, 8, NULL, NULL, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "order 9"));
    /* a simulation asking for more than 1e9 output rows */
    pl_sim_options so;
    pl_sim_options_default(&so);
    so.t_end = 1e4;
    so.dt_out = 1e-6;
    pl_sim_stats stats;
    meter_on();
    pl_status st = pl_simulate(s, &so, NULL, NULL, &stats, &e);
    meter_off();
    assert_int_equal(st, PL_E_INVALID);
    assert_int_equal(g_meter.calls, 0);
    assert_non_null(strstr(e.message, "rows"));
    pl_system_free(s);
}

/* ---- --dry-run ---- */

static void dry_run_prints_the_estimate(void **state)
{
    (void)state;
    const char *models[3] = {"amm --modes 4", "fem --elements 4", "fem-full --elements 4"};
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    const char *cmds[4] = {"modes", "bode --input torque --output tip", "simulate", "export --format json -o -"};
    for (int m = 0; m < 3; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 4);
        int ndof = pl_system_ndof(s);
        pl_system_free(s);
        double est = estimate(kinds[m], 4, PL_MAGNETIC_ELEMENT);
        for (int c = 0; c < 4; c++) {
            char args[256], out[4096], err[4096];
            snprintf(args, sizeof args, "%s --model %s --dry-run", cmds[c], models[m]);
            int rc = pl_test_cli(args, out, sizeof out, err, sizeof err);
            if (rc != 0) print_error("piezolink %s: exit %d: %s\n", args, rc, err);
            assert_int_equal(rc, 0);
            char model[32], unit[32];
            long n = 0, nd = 0;
            double mb = 0.0;
            int got = sscanf(out, "model %31[^,], N = %ld %31[^,], ndof %ld, estimated memory %lf MB", model,
                             &n, unit, &nd, &mb);
            if (got != 5) print_error("piezolink %s printed '%s'\n", args, out);
            assert_int_equal(got, 5);
            assert_int_equal(n, 4);
            assert_int_equal(nd, ndof); /* the coordinates the build would have */
            assert_true(fabs(mb * 1e6 - est) <= 500.0); /* printed to 0.001 MB */
            assert_non_null(strchr(out, '\n'));
            assert_null(strchr(strchr(out, '\n') + 1, '\n')); /* one line, nothing computed */
        }
    }
    /* the paper's limit: printed (about 10.6 GB), exit 0, nothing allocated */
    char out[4096], err[4096];
    assert_int_equal(pl_test_cli("modes --model fem --elements 10000000 --dry-run", out, sizeof out, err,
                                 sizeof err), 0);
    double mb = 0.0;
    assert_non_null(strstr(out, "ndof 20000001"));
    assert_int_equal(sscanf(strstr(out, "memory "), "memory %lf MB", &mb), 1);
    assert_rel(mb * 1e6, estimate(PL_MODEL_FEM, PL_MAX_ELEMENTS, PL_MAGNETIC_ELEMENT), 1e-3);
    /* a billion elements: refused with the memory it would need (runtime failure, exit 1) */
    int rc = pl_test_cli("bode --model fem --elements 1000000000 --input torque --output tip --dry-run", out,
                         sizeof out, err, sizeof err);
    assert_int_equal(rc, 1);
    assert_non_null(strstr(err, "elements = 1000000000"));
    assert_true(message_gb(err) > 1000.0);
    /* the same without --dry-run: refused just as fast */
    rc = pl_test_cli("modes --model fem-full --elements 1000000000", out, sizeof out, err, sizeof err);
    assert_int_equal(rc, 1);
    assert_true(message_gb(err) > 500.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(billion_elements_refused_up_front),
        cmocka_unit_test(ten_million_elements),
        cmocka_unit_test(root_field_is_dense),
        cmocka_unit_test(estimate_linear_and_honest),
        cmocka_unit_test(other_limits),
        cmocka_unit_test(dry_run_prints_the_estimate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
