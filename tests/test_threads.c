/* Several simulation states sharing one const pl_system from several threads (the stepping
 * API's contract): two threads run at once and give, bit for bit, what the same runs give one
 * after the other. Small and fast: it runs under ThreadSanitizer (label threads, make check
 * TSAN=1). */
#define _POSIX_C_SOURCE 200809L
#include "support.h"
#include "controller.h"

#include <pthread.h>
#include <string.h>

/* The hub PD as a callback: tau = kp (ref - theta) - kd theta' (gains per thread). */
typedef struct pd {
    double kp, kd, ref;
} pd;

static int pd_law(double t, const double *q, const double *qdot, const double *y, double *u, void *user)
{
    (void)t, (void)y;
    const pd *c = user;
    u[PL_IN_TORQUE] = c->kp * (c->ref - q[0]) - c->kd * qdot[0];
    return 0;
}

/* Several states on one system from several threads: two threads run (a PD block on the FEM,
 * nonlinear; a callback and a signal) on one shared system and give, bit for bit, what the
 * same runs give one after the other. */
typedef struct thread_run {
    const pl_system *s;
    const pl_controller *k;
    int use_callback;
    pd gains;
    double out[40][2];
    long steps;
    pl_status st;
} thread_run;

static void *thread_body(void *arg)
{
    thread_run *r = arg;
    pl_signal *tau = NULL;
    pl_error e = {0};
    const pl_signal *in[PL_MAX_PATCHES + 2] = {0};
    r->st = pl_signal_parse("pulse:0.05,0.1", &tau, &e);
    in[PL_IN_TORQUE] = tau;
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.inputs = in;
    o.ctrl = r->k;
    if (r->use_callback) o.controller = pd_law, o.controller_user = &r->gains;
    pl_sim *sim = NULL;
    if (!r->st) r->st = pl_sim_create(r->s, &o, &sim, &e);
    for (int k = 0; k < 40 && !r->st; k++) {
        r->st = pl_sim_advance(sim, 0.005 * (k + 1), &e);
        r->out[k][0] = pl_sim_q(sim)[0];
        r->out[k][1] = pl_sim_outputs(sim)[PL_OUT_TIP];
    }
    pl_sim_stats st;
    if (sim) pl_sim_get_stats(sim, &st), r->steps = st.steps;
    pl_sim_free(sim);
    pl_signal_free(tau);
    return NULL;
}

static void threads(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 8);
    int n = pl_system_ndof(s);
    pl_controller k = {0};
    double Sx[2 * 2 * 40] = {0}, Dc[2] = {-2.0, -0.5};
    int drive[1] = {PL_IN_TORQUE};
    assert_true(n <= 40);
    Sx[0] = 1.0, Sx[(size_t)n * 2 + 1] = 1.0;
    k.nq = n, k.nm = 2, k.nd = 1, k.Sx = Sx, k.Dc = Dc, k.in = drive;
    thread_run seq[2], par[2];
    memset(seq, 0, sizeof seq);
    seq[0].s = seq[1].s = s;
    seq[0].k = &k;
    seq[1].use_callback = 1;
    seq[1].gains = (pd){1.0, 0.3, 0.2};
    memcpy(par, seq, sizeof seq);
    for (int i = 0; i < 2; i++) thread_body(&seq[i]);
    pthread_t th[2];
    for (int i = 0; i < 2; i++) assert_int_equal(pthread_create(&th[i], NULL, thread_body, &par[i]), 0);
    for (int i = 0; i < 2; i++) assert_int_equal(pthread_join(th[i], NULL), 0);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(seq[i].st, PL_OK);
        assert_int_equal(par[i].st, PL_OK);
        assert_memory_equal(seq[i].out, par[i].out, sizeof seq[i].out);
        assert_int_equal(seq[i].steps, par[i].steps);
    }
    print_message("two threads on one system: %ld and %ld steps, bit for bit as sequential runs\n", par[0].steps,
                  par[1].steps);
    pl_system_free(s);
}

/* Controller files in JSON parsed by two threads at once: each thread gets what a parse on its
 * own gives, a good file a controller and a malformed one the same one-line error (positions
 * from the parse's own end pointer). cJSON also writes one process-wide error position on every
 * parse, which the library serializes with a lock; ThreadSanitizer cannot see that write (Debian's
 * libcjson is not instrumented), so this test checks the results, not the lock. */
typedef struct json_run {
    const pl_system *s;
    const char *spec;
    pl_status st;
    char message[sizeof(((pl_error *)0)->message)];
    int nstates;
} json_run;

static void *json_body(void *arg)
{
    json_run *r = arg;
    for (int k = 0; k < 40; k++) {
        pl_error e = {0};
        pl_controller *c = NULL;
        r->st = pl_controller_parse(r->s, r->spec, &c, &e);
        memcpy(r->message, e.message, sizeof r->message);
        r->nstates = c ? pl_controller_nstates(c) : -1;
        pl_controller_free(c);
    }
    return NULL;
}

static void json_parsers(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 2);
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    char dir[256], good[300], bad[300], text[4096];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(good, sizeof good, "%s/k.json", dir);
    snprintf(bad, sizeof bad, "%s/bad.json", dir);
    size_t w = (size_t)snprintf(text, sizeof text, "{\"K\": [");
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < 2 * n; j++)
            w += (size_t)snprintf(text + w, sizeof text - w, "%s%s%g%s", j ? "" : (i ? ", [" : "["), j ? ", " : "",
                                  i == 0 && j == 0 ? 2.0 : 0.0, j == 2 * n - 1 ? "]" : "");
    snprintf(text + w, sizeof text - w, "]}\n");
    assert_int_equal(pl_test_write_file(good, text), 0);
    assert_int_equal(pl_test_write_file(bad, "{\"K\": [[1, 2,, 3]]}\n"), 0);
    char sg[320], sb[320];
    snprintf(sg, sizeof sg, "state-feedback:%s", good);
    snprintf(sb, sizeof sb, "state-feedback:%s", bad);
    json_run seq[2] = {{.s = s, .spec = sg}, {.s = s, .spec = sb}}, par[2];
    memcpy(par, seq, sizeof seq);
    for (int i = 0; i < 2; i++) json_body(&seq[i]);
    pthread_t th[2];
    for (int i = 0; i < 2; i++) assert_int_equal(pthread_create(&th[i], NULL, json_body, &par[i]), 0);
    for (int i = 0; i < 2; i++) assert_int_equal(pthread_join(th[i], NULL), 0);
    assert_int_equal(seq[0].st, PL_OK);
    assert_int_equal(seq[0].nstates, 0);
    assert_int_not_equal(seq[1].st, PL_OK);
    assert_non_null(strstr(seq[1].message, "not valid JSON at byte"));
    for (int i = 0; i < 2; i++) {
        assert_int_equal(par[i].st, seq[i].st);
        assert_string_equal(par[i].message, seq[i].message);
        assert_int_equal(par[i].nstates, seq[i].nstates);
    }
    pl_test_rmdir(dir);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(json_parsers),
        cmocka_unit_test(threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
