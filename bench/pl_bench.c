/* pl_bench: times the piezolink library on one case and prints one JSON line (bench/run reads
 * it). A measurement program, not a test: it asserts nothing.
 *
 *   pl_bench sim  --model amm|fem|fem-full --size N [--linear] [--rtol R] [--atol A]
 *                 [--t-end T] [--dt-out DT] [--rate-scale S] [--max-order Q] [--budget S]
 *                 [--method bdf|adams|esdirk|exact] [--tip-out FILE]
 *       the paper's scenario (torque pulse 0.1 N m for 0.1 s, from rest): wall time of
 *       pl_simulate (model build excluded, timed separately), steps, time per step, peak |tip|;
 *       --tip-out writes "t_s,tip_m" rows at dt_out for the comparison with the peers.
 *   pl_bench freq --model M --size N [--points P] [--fmin F0] [--fmax F1] [--input J]
 *                 [--output K] [--freq-in FILE] [--out FILE] [--jobs T] [--counts]
 *       pl_freqresp at P log-spaced frequencies (or those of FILE, one per line): wall time,
 *       time per frequency (wall and CPU seconds: on a busy machine the CPU time is the
 *       comparable one); --jobs spreads them over T threads; --out writes "f_Hz,re,im";
 *       --counts adds the work per frequency (refinement steps, double-double residuals) from a
 *       second, untimed pass (pl_freqresp_counted).
 * Both print the build time and the peak resident memory of the process (getrusage), so that
 * one process per case gives the memory of that case alone.
 */
#define _POSIX_C_SOURCE 200809L
#include "piezolink.h"
#include "freq.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

/* --method NAME: every integrator of pl_sim_options.method, one row each */
static const struct {
    const char *name;
    pl_sim_method method;
} METHODS[] = {
    {"bdf", PL_SIM_BDF}, {"adams", PL_SIM_ADAMS}, {"esdirk", PL_SIM_ESDIRK}, {"exact", PL_SIM_EXACT},
    {"genalpha", PL_SIM_GENALPHA}, {NULL, PL_SIM_BDF},
};

/* --budget: the run is stopped through pl_sim_options.stop when the wall time is spent. */
static volatile int g_stop = 0;
static void on_alarm(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* CPU seconds of the process: on a shared machine the wall time also counts the waits */
static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static long maxrss_kb(void)
{
    struct rusage ru;
    return getrusage(RUSAGE_SELF, &ru) == 0 ? ru.ru_maxrss : -1;
}

static int die(const char *what, const pl_error *e)
{
    fprintf(stderr, "pl_bench: %s: %s\n", what, e ? e->message : "bad arguments");
    return 1;
}

typedef struct tip_sink {
    FILE *f;
} tip_sink;

static int sink_tip(const pl_sim_row *row, void *user)
{
    tip_sink *t = user;
    if (t->f) fprintf(t->f, "%.17g,%.17g\n", row->t, row->y[PL_OUT_TIP]);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2 || (strcmp(argv[1], "sim") && strcmp(argv[1], "freq"))) {
        fprintf(stderr, "usage: pl_bench sim|freq --model M --size N [options] (see pl_bench.c)\n");
        return 2;
    }
    int is_sim = !strcmp(argv[1], "sim");
    const char *model = "fem", *tip_out = NULL, *out = NULL, *freq_in = NULL;
    int size = 10, linear = 0, counts = 0, points = 1000, input = PL_IN_TORQUE, output = PL_OUT_TIP, jobs = 1;
    pl_sim_options so;
    pl_sim_options_default(&so);
    double fmin = 0.1, fmax = 1e4;
    int budget = 0;
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--linear")) {
            linear = 1;
            continue;
        }
        if (!strcmp(a, "--counts")) {
            counts = 1;
            continue;
        }
        if (!v) return die(a, NULL);
        i++;
        if (!strcmp(a, "--model")) model = v;
        else if (!strcmp(a, "--size")) size = atoi(v);
        else if (!strcmp(a, "--rtol")) so.rtol = atof(v);
        else if (!strcmp(a, "--atol")) so.atol = atof(v);
        else if (!strcmp(a, "--t-end")) so.t_end = atof(v);
        else if (!strcmp(a, "--rate-scale")) so.rate_scale = atof(v);
        else if (!strcmp(a, "--budget")) budget = atoi(v);
        else if (!strcmp(a, "--max-order")) so.max_order = atoi(v);
        else if (!strcmp(a, "--method")) {
            int m = 0;
            while (METHODS[m].name && strcmp(METHODS[m].name, v)) m++;
            if (!METHODS[m].name) return die("--method (allowed: bdf, adams, esdirk, exact, genalpha)", NULL);
            so.method = METHODS[m].method;
        }
        else if (!strcmp(a, "--dt-out")) so.dt_out = atof(v);
        else if (!strcmp(a, "--tip-out")) tip_out = v;
        else if (!strcmp(a, "--points")) points = atoi(v);
        else if (!strcmp(a, "--fmin")) fmin = atof(v);
        else if (!strcmp(a, "--fmax")) fmax = atof(v);
        else if (!strcmp(a, "--input")) input = atoi(v);
        else if (!strcmp(a, "--output")) output = atoi(v);
        else if (!strcmp(a, "--jobs")) jobs = atoi(v);
        else if (!strcmp(a, "--freq-in")) freq_in = v;
        else if (!strcmp(a, "--out")) out = v;
        else return die(a, NULL);
    }
    pl_model_options mo = {.kind = PL_MODEL_FEM, .size = size, .magnetic = PL_MAGNETIC_ELEMENT};
    if (!strcmp(model, "amm")) mo.kind = PL_MODEL_AMM;
    else if (!strcmp(model, "fem-full")) mo.kind = PL_MODEL_FEM_FULL;
    else if (strcmp(model, "fem")) return die(model, NULL);

    pl_params p;
    pl_params_default(&p);
    pl_error e = {0};
    pl_system *s = NULL;
    double t0 = now();
    if (pl_system_build(&p, &mo, &s, &e)) return die("build", &e);
    double build_s = now() - t0;
    int rc = 0;

    if (is_sim) {
        pl_signal *torque = NULL;
        if (pl_signal_parse("pulse:0.1,0.1", &torque, &e)) return die("signal", &e);
        int nu = pl_system_ninputs(s);
        const pl_signal **inputs = calloc((size_t)nu, sizeof *inputs);
        if (!inputs) return die("out of memory", NULL);
        inputs[PL_IN_TORQUE] = torque;
        so.inputs = inputs;
        so.linear = linear;
        tip_sink ts = {NULL};
        if (tip_out && !(ts.f = fopen(tip_out, "w"))) return die(tip_out, NULL);
        if (ts.f) fprintf(ts.f, "t_s,tip_m\n");
        pl_sim_stats st;
        if (budget > 0) {
            so.stop = &g_stop;
            signal(SIGALRM, on_alarm);
            alarm((unsigned)budget);
        }
        t0 = now();
        double c0 = cpu_now();
        pl_status r = pl_simulate(s, &so, sink_tip, &ts, &st, &e);
        double wall = now() - t0, cpu = cpu_now() - c0;
        if (ts.f) fclose(ts.f);
        int stopped = r == PL_E_INTERRUPTED && g_stop;
        if (r && !stopped) rc = die("simulate", &e);
        printf("{\"kind\":\"sim\",\"model\":\"%s\",\"size\":%d,\"ndof\":%d,\"linear\":%d,"
               "\"rtol\":%.3g,\"atol\":%.3g,\"build_s\":%.9g,\"wall_s\":%.9g,\"cpu_s\":%.9g,\"steps\":%ld,"
               "\"rhs\":%ld,\"factorizations\":%ld,\"lin_solves\":%ld,\"per_step_s\":%.9g,"
               "\"peak_tip\":%.17g,\"t_reached\":%.17g,\"maxrss_kb\":%ld,\"finished\":%d,\"ok\":%d}\n",
               model, size, pl_system_ndof(s), linear, so.rtol, so.atol, build_s, wall, cpu, st.steps,
               st.rhs_evals, st.jac_evals, st.lin_solves, st.steps > 0 ? wall / (double)st.steps : 0.0,
               st.peak_tip, st.t_reached, maxrss_kb(), r == PL_OK, r == PL_OK || stopped);
        free(inputs);
        pl_signal_free(torque);
    } else {
        double *f = NULL;
        int n = 0;
        if (freq_in) {
            FILE *fi = fopen(freq_in, "r");
            if (!fi) return die(freq_in, NULL);
            int cap = 1024;
            f = malloc(sizeof(double) * (size_t)cap);
            double v;
            while (f && fscanf(fi, "%lf", &v) == 1) {
                if (n == cap) {
                    double *g = realloc(f, sizeof(double) * (size_t)(cap *= 2));
                    if (!g) {
                        free(f);
                        f = NULL;
                        break;
                    }
                    f = g;
                }
                f[n++] = v;
            }
            fclose(fi);
        } else {
            n = points;
            f = malloc(sizeof(double) * (size_t)n);
            for (int i = 0; f && i < n; i++)
                f[i] = n > 1 ? fmin * pow(fmax / fmin, (double)i / (double)(n - 1)) : fmin;
        }
        double *re = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
        double *im = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
        int *sing = calloc((size_t)(n > 0 ? n : 1), sizeof(int));
        if (!f || !re || !im || !sing || n < 1) return die("frequencies", NULL);
        t0 = now();
        double c0 = cpu_now();
        pl_status r = pl_freqresp_threads(s, input, output, f, n, jobs, re, im, sing, &e);
        double wall = now() - t0, cpu = cpu_now() - c0;
        if (r) rc = die("freqresp", &e);
        pl_freq_counts cnt = {0, 0, 0};
        if (counts && !r && pl_freqresp_counted(s, input, output, f, n, re, im, sing, &cnt, &e))
            rc = die("freqresp (counted)", &e);
        int ns = 0;
        for (int i = 0; i < n; i++) ns += sing[i];
        if (out) {
            FILE *fo = fopen(out, "w");
            if (!fo) return die(out, NULL);
            fprintf(fo, "f_Hz,re,im\n");
            for (int i = 0; i < n; i++) fprintf(fo, "%.17g,%.17g,%.17g\n", f[i], re[i], im[i]);
            fclose(fo);
        }
        printf("{\"kind\":\"freq\",\"model\":\"%s\",\"size\":%d,\"ndof\":%d,\"points\":%d,"
               "\"build_s\":%.9g,\"wall_s\":%.9g,\"cpu_s\":%.9g,\"per_freq_s\":%.9g,\"threads\":%d,\"singular\":%d,"
               "\"maxrss_kb\":%ld,\"steps_per_freq\":%.9g,\"exact_per_freq\":%.9g,\"ok\":%d}\n",
               model, size, pl_system_ndof(s), n, build_s, wall, cpu, wall / n, jobs, ns, maxrss_kb(),
               counts ? (double)cnt.steps / n : -1.0, counts ? (double)cnt.exact / n : -1.0, r == PL_OK);
        free(f);
        free(re);
        free(im);
        free(sing);
    }
    pl_system_free(s);
    return rc;
}
