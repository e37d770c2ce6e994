/* Allocation failure: a counting allocator installed with pl_set_allocator
 * fails the k-th allocation, for every k, of a model build (AMM 4 modes, FEM reduced and full
 * 4 elements), modes, damping, a simulation, a frequency response, an export, the parameter
 * file and table readers. Each call must then return PL_E_NOMEM with a message, leave its
 * output NULL (no half-built object), and give back every byte it took: the number of live
 * allocations returns to its value before the call. Memory taken inside SUNDIALS, LAPACK,
 * matio, inih and cJSON does not go through the hook (their leaks are LeakSanitizer's job in
 * make check SANITIZE=1). */
#include "support.h"
#include "input_signal.h" /* src/signal.h was renamed: it shadowed <signal.h> */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct counter {
    long calls;   /* allocations asked for since the reset */
    long fail_at; /* fail the call with this number (1-based); 0: never */
    long live;    /* allocations not yet freed */
    long failed;  /* allocations refused */
} counter;

static counter g_count;

static void *count_alloc(size_t size, void *user)
{
    counter *c = user;
    c->calls++;
    if (c->fail_at && c->calls == c->fail_at) {
        c->failed++;
        return NULL;
    }
    void *p = malloc(size);
    if (p) c->live++;
    return p;
}

static void count_free(void *p, void *user)
{
    counter *c = user;
    if (p) c->live--;
    free(p);
}

static void hook_on(void) { pl_set_allocator(count_alloc, count_free, &g_count); }
static void hook_off(void) { pl_set_allocator(NULL, NULL, NULL); }

/* One scenario: runs the operation, and frees whatever it returned. Returns its status. */
typedef pl_status (*scenario_fn)(void *ctx, pl_error *err, int *out_was_null);

/* Runs `fn` once with no failure (must succeed, counts its allocations), then once per k with
 * the k-th allocation failing. Returns the number of allocations of the successful run. */
static long every_failure(const char *what, scenario_fn fn, void *ctx)
{
    pl_error e = {0};
    int null_out = 0;
    memset(&g_count, 0, sizeof g_count);
    hook_on();
    pl_status st = fn(ctx, &e, &null_out);
    hook_off();
    if (st != PL_OK) print_error("%s: %s\n", what, e.message);
    assert_int_equal(st, PL_OK);
    assert_int_equal(g_count.live, 0);
    long total = g_count.calls;
    assert_true(total > 0); /* the hook sees the operation's memory */
    for (long k = 1; k <= total; k++) {
        memset(&g_count, 0, sizeof g_count);
        g_count.fail_at = k;
        pl_error ek = {0};
        null_out = 0;
        hook_on();
        st = fn(ctx, &ek, &null_out);
        hook_off();
        if (st != PL_E_NOMEM || g_count.live != 0 || !null_out || !ek.message[0])
            print_error("%s, allocation %ld of %ld failing: status %d (%s), %ld live, output %s, "
                        "message '%s'\n", what, k, total, (int)st, pl_status_name(st),
                        g_count.live, null_out ? "NULL" : "set", ek.message);
        assert_int_equal(g_count.failed, 1);
        assert_int_equal(st, PL_E_NOMEM);
        assert_int_equal(ek.status, PL_E_NOMEM);
        assert_true(ek.message[0] != '\0');
        assert_int_equal(g_count.live, 0);
        assert_true(null_out);
    }
    print_message("%s: each of its %ld allocations failed in turn\n", what, total);
    return total;
}

/* ---- model builds ---- */

typedef struct build_ctx {
    pl_model_options o;
} build_ctx;

static pl_status do_build(void *ctx, pl_error *err, int *null_out)
{
    build_ctx *b = ctx;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = (pl_system *)&s; /* not NULL: the build must clear it */
    pl_status st = pl_system_build(&p, &b->o, &s, err);
    *null_out = s == NULL;
    pl_system_free(s);
    return st;
}

static void build_amm(void **state)
{
    (void)state;
    build_ctx b = {{.kind = PL_MODEL_AMM, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT}};
    assert_true(every_failure("AMM 4 modes", do_build, &b) >= 5);
}

static void build_fem(void **state)
{
    (void)state;
    build_ctx b = {{.kind = PL_MODEL_FEM, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT}};
    assert_true(every_failure("FEM reduced 4 elements", do_build, &b) >= 5);
}

static void build_fem_full(void **state)
{
    (void)state;
    build_ctx b = {{.kind = PL_MODEL_FEM_FULL, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT}};
    assert_true(every_failure("FEM full 4 elements", do_build, &b) >= 5);
    build_ctx r = {{.kind = PL_MODEL_FEM_FULL, .size = 4, .magnetic = PL_MAGNETIC_ROOT}};
    assert_true(every_failure("FEM full 4 elements, root field", do_build, &r) >= 5);
}

/* ---- solvers on a system built beforehand (outside the hook) ---- */

typedef struct sys_ctx {
    pl_system *s;
    const pl_signal *inputs[8];
    double f[5];
    const char *path;
} sys_ctx;

static pl_status do_simulate(void *ctx, pl_error *err, int *null_out)
{
    sys_ctx *c = ctx;
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 0.02;
    o.dt_out = 0.005;
    o.inputs = c->inputs;
    o.field_points = 3;
    pl_sim_stats stats;
    *null_out = 1; /* nothing is returned but the stats */
    return pl_simulate(c->s, &o, NULL, NULL, &stats, err);
}

static void simulate_every_failure(pl_model_kind kind, int size, const char *what)
{
    sys_ctx c = {0};
    c.s = pl_test_build(NULL, kind, size);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("pulse:0.5,0.01", &tau, &e), PL_OK);
    c.inputs[PL_IN_TORQUE] = tau;
    assert_true(every_failure(what, do_simulate, &c) >= 1);
    pl_signal_free(tau);
    pl_system_free(c.s);
}

static void simulate_amm(void **state)
{
    (void)state;
    simulate_every_failure(PL_MODEL_AMM, 4, "simulate AMM 4 modes");
}

static void simulate_fem(void **state)
{
    (void)state;
    simulate_every_failure(PL_MODEL_FEM, 4, "simulate FEM 4 elements");
    simulate_every_failure(PL_MODEL_FEM_FULL, 4, "simulate FEM full 4 elements");
}

static pl_status do_freqresp(void *ctx, pl_error *err, int *null_out)
{
    sys_ctx *c = ctx;
    double re[5], im[5];
    int sing[5];
    *null_out = 1;
    return pl_freqresp(c->s, PL_IN_TORQUE, PL_OUT_TIP, c->f, 5, re, im, sing, err);
}

static void freqresp_every_failure_damped(int damped)
{
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    const char *names[2][3] = {{"freqresp AMM 4", "freqresp FEM 4", "freqresp FEM full 4"},
                               {"freqresp AMM 4 damped", "freqresp FEM 4 damped",
                                "freqresp FEM full 4 damped"}};
    for (int m = 0; m < 3; m++) {
        sys_ctx c = {0};
        if (damped) { /* modal damping: the Woodbury path allocates more */
            pl_params p;
            pl_params_default(&p);
            pl_model_options o = {.kind = kinds[m], .size = 4, .magnetic = PL_MAGNETIC_ELEMENT,
                                  .damping = {.beta = 1e-4, .zeta = 0.02, .n_modes = 2}};
            pl_error e = {0};
            pl_status st = pl_system_build(&p, &o, &c.s, &e);
            if (st) print_error("%s\n", e.message);
            assert_int_equal(st, PL_OK);
        } else {
            c.s = pl_test_build(NULL, kinds[m], 4);
        }
        double f[5] = {0.1, 1.0, 3.3, 10.0, 100.0};
        memcpy(c.f, f, sizeof f);
        every_failure(names[damped][m], do_freqresp, &c);
        pl_system_free(c.s);
    }
}

static void freqresp_undamped(void **state)
{
    (void)state;
    freqresp_every_failure_damped(0);
}

static void freqresp_damped(void **state)
{
    (void)state;
    freqresp_every_failure_damped(1);
}

static pl_status do_modes(void *ctx, pl_error *err, int *null_out)
{
    sys_ctx *c = ctx;
    pl_mode_result r;
    memset(&r, 0, sizeof r);
    pl_status st = pl_modes(c->s, 3, 1, &r, err);
    *null_out = r.omega_rad_s == NULL && r.freq_hz == NULL && r.shapes == NULL &&
                r.is_electrical == NULL;
    if (st == PL_OK) pl_mode_result_free(&r);
    return st;
}

static void modes_every_failure(void **state)
{
    (void)state;
    sys_ctx c = {0};
    c.s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 4);
    every_failure("modes FEM full 4", do_modes, &c);
    pl_system_free(c.s);
    c.s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    every_failure("modes AMM 4", do_modes, &c);
    pl_system_free(c.s);
}

/* A build with damping: the modal damping's eigenpairs are computed inside the build. */
static void damping_every_failure(void **state)
{
    (void)state;
    build_ctx b = {{.kind = PL_MODEL_FEM, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT,
                    .damping = {.beta = 1e-4, .zeta = 0.02, .n_modes = 3}}};
    assert_true(every_failure("modal damping FEM 4", do_build, &b) >= 5);
}

/* ---- readers ---- */

static pl_status do_table(void *ctx, pl_error *err, int *null_out)
{
    const char *text = ctx;
    pl_signal *sig = (pl_signal *)&sig;
    pl_status st = pl_signal_table_from_text("t.csv", text, strlen(text), &sig, err);
    *null_out = sig == NULL;
    pl_signal_free(sig);
    return st;
}

static void table_every_failure(void **state)
{
    (void)state;
    /* 40 rows: the table grows past its first capacity (16 rows) twice */
    char text[2048] = "t_s,tau_Nm\n";
    for (int i = 0; i < 40; i++) {
        char row[64];
        snprintf(row, sizeof row, "%g,%g\n", 0.01 * i, sin(0.3 * i));
        strcat(text, row);
    }
    assert_true(every_failure("table reader", do_table, text) >= 3);
}

static pl_status do_signal(void *ctx, pl_error *err, int *null_out)
{
    const char *spec = ctx;
    pl_signal *sig = (pl_signal *)&sig;
    pl_status st = pl_signal_parse(spec, &sig, err);
    *null_out = sig == NULL;
    pl_signal_free(sig);
    return st;
}

static void signal_every_failure(void **state)
{
    (void)state;
    const char *specs[] = {"0", "pulse:1,0.1", "step:2,0.5", "sine:1,10", "chirp:1,0,10,1"};
    for (int i = 0; i < 5; i++) every_failure(specs[i], do_signal, (void *)specs[i]);
    char dir[256], spec[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(spec, sizeof spec, "table:%s/u.csv", dir);
    char path[300];
    snprintf(path, sizeof path, "%s/u.csv", dir);
    assert_int_equal(pl_test_write_file(path, "0,0\n0.1,1\n0.2,0\n"), 0);
    every_failure("table:FILE", do_signal, spec);
    pl_test_rmdir(dir);
}

static pl_status do_config(void *ctx, pl_error *err, int *null_out)
{
    const char *path = ctx;
    pl_params p, before;
    pl_params_default(&p);
    p.tip_mass = 0.5;
    before = p;
    pl_status st = pl_config_load(path, &p, err);
    /* "no half-built object": a failed load leaves *p as it was */
    *null_out = st == PL_OK || memcmp(&p, &before, sizeof p) == 0;
    return st;
}

static void config_every_failure(void **state)
{
    (void)state;
    char path[512];
    snprintf(path, sizeof path, "%s/examples/table1.ini", PL_SOURCE_DIR);
    assert_true(every_failure("pl_config_load", do_config, path) >= 1);
}

static pl_status do_export(void *ctx, pl_error *err, int *null_out)
{
    sys_ctx *c = ctx;
    const char *path = c->path;
    *null_out = 1;
    pl_export_options eo = {.format = PL_EXPORT_JSON, .max_dense_states = 100, .second_order_only = 0};
    pl_status st = pl_export(c->s, &eo, path, err);
    /* a failed export leaves no file behind */
    if (st != PL_OK) *null_out = !pl_test_file_exists(path);
    else unlink(path);
    return st;
}

static void export_every_failure(void **state)
{
    (void)state;
    char dir[256], path[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/m.json", dir);
    sys_ctx c = {0};
    c.s = pl_test_build(NULL, PL_MODEL_FEM, 4);
    c.path = path;
    every_failure("export JSON FEM 4", do_export, &c);
    pl_system_free(c.s);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(build_amm),
        cmocka_unit_test(build_fem),
        cmocka_unit_test(build_fem_full),
        cmocka_unit_test(simulate_amm),
        cmocka_unit_test(simulate_fem),
        cmocka_unit_test(freqresp_undamped),
        cmocka_unit_test(freqresp_damped),
        cmocka_unit_test(modes_every_failure),
        cmocka_unit_test(damping_every_failure),
        cmocka_unit_test(table_every_failure),
        cmocka_unit_test(signal_every_failure),
        cmocka_unit_test(config_every_failure),
        cmocka_unit_test(export_every_failure),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
