/* Frequency responses spread over POSIX threads: the frequencies are cut into contiguous blocks,
 * one per thread, each solved by the serial pl_freqresp / pl_freqresp_output / pl_freqresp_mimo /
 * pl_freqresp_mimo_output on its own block. Each frequency is computed from the read-only system
 * alone (a workspace per call), so the values do not depend on the thread count. The error is
 * the serial one: a failing frequency stops a serial run, so the first block that failed holds
 * it; without a flag array an undamped resonance is an error only when no frequency failed (the
 * blocks always get flag arrays, and the first flagged frequency is reported). */
#include "system.h"

#include <math.h>
#include <pthread.h>

#define FT_MAX_THREADS 256

typedef struct ft_job {
    const pl_system *s;
    const int *inputs, *outputs;        /* pl_freqresp_mimo: ni inputs, no outputs */
    const pl_output *const *named;      /* pl_freqresp_mimo_output: no named outputs */
    const pl_output *o;                 /* pl_freqresp_output */
    int kind, input, output, ni, no, n; /* kind: FT_PAIR, FT_OUTPUT, FT_MIMO, FT_MIMO_OUTPUT */
    const double *f;
    double *re, *im;
    int *singular;
    pl_status st;
    pl_error err;
} ft_job;

enum { FT_PAIR, FT_OUTPUT, FT_MIMO, FT_MIMO_OUTPUT };

static pl_status ft_call(ft_job *j, pl_error *err)
{
    switch (j->kind) {
    case FT_OUTPUT: return pl_freqresp_output(j->s, j->input, j->o, j->f, j->n, j->re, j->im, j->singular, err);
    case FT_MIMO:
        return pl_freqresp_mimo(j->s, j->inputs, j->ni, j->outputs, j->no, j->f, j->n, j->re, j->im, j->singular,
                                err);
    case FT_MIMO_OUTPUT:
        return pl_freqresp_mimo_output(j->s, j->inputs, j->ni, j->named, j->no, j->f, j->n, j->re, j->im,
                                       j->singular, err);
    default: return pl_freqresp(j->s, j->input, j->output, j->f, j->n, j->re, j->im, j->singular, err);
    }
}

static void *ft_run(void *arg)
{
    ft_job *j = arg;
    j->st = ft_call(j, &j->err);
    return NULL;
}

/* Runs *proto (its n frequencies f, values re/im of `per` numbers per frequency) over `threads`
 * threads. */
static pl_status ft_spread(const ft_job *proto, int per, int threads, pl_error *err)
{
    int n = proto->n;
    const double *f_hz = proto->f;
    if (threads > FT_MAX_THREADS)
        return pl_fail(err, PL_E_INVALID, "threads = %d: out of range (allowed: 1 to %d)", threads, FT_MAX_THREADS);
    if (threads > n) threads = n;
    if (threads <= 1 || !f_hz || !proto->re || !proto->im || per < 1) {
        ft_job j = *proto;
        return ft_call(&j, err);
    }
    for (int i = 0; i < n; i++) /* as the serial call, with the whole array's index */
        if (!(f_hz[i] >= 0.0) || !isfinite(f_hz[i]))
            return pl_fail(err, PL_E_INVALID, "frequency %d = %.17g Hz: not a finite value >= 0", i, f_hz[i]);
    ft_job *jobs = pl_calloc((size_t)threads, sizeof *jobs);
    pthread_t *tid = pl_calloc((size_t)threads, sizeof *tid);
    unsigned char *started = pl_calloc((size_t)threads, 1);
    int *flags = proto->singular ? NULL : pl_calloc((size_t)n, sizeof(int));
    if (!jobs || !tid || !started || (!proto->singular && !flags)) {
        pl_free(jobs);
        pl_free(tid);
        pl_free(started);
        pl_free(flags);
        return pl_fail(err, PL_E_NOMEM, "out of memory for %d threads", threads);
    }
    int *sing = proto->singular ? proto->singular : flags;
    for (int t = 0; t < threads; t++) {
        int p0 = (int)((long long)n * t / threads), p1 = (int)((long long)n * (t + 1) / threads);
        ft_job *j = &jobs[t];
        *j = *proto;
        j->n = p1 - p0;
        j->f = f_hz + p0;
        j->re = proto->re + (size_t)p0 * (size_t)per;
        j->im = proto->im + (size_t)p0 * (size_t)per;
        j->singular = sing + p0;
        /* the first block runs in this thread; a thread that cannot start runs here too */
        if (t > 0 && pthread_create(&tid[t], NULL, ft_run, j) == 0) started[t] = 1;
    }
    ft_run(&jobs[0]);
    for (int t = 1; t < threads; t++) {
        if (started[t]) pthread_join(tid[t], NULL);
        else ft_run(&jobs[t]);
    }
    pl_status st = PL_OK;
    for (int t = 0; t < threads && !st; t++)
        if (jobs[t].st) st = pl_fail(err, jobs[t].st, "%s", jobs[t].err.message);
    for (int i = 0; !st && flags && i < n; i++) /* no flag array: a resonance is an error */
        if (flags[i])
            st = pl_fail(err, PL_E_NUMERIC,
                         "frequency response at f = %.9g Hz: exact undamped resonance (singular system)", f_hz[i]);
    pl_free(jobs);
    pl_free(tid);
    pl_free(started);
    pl_free(flags);
    return st;
}

pl_status pl_freqresp_threads(const pl_system *s, int input, int output, const double *f_hz, int n, int threads,
                              double *re, double *im, int *singular, pl_error *err)
{
    ft_job j = {.kind = FT_PAIR, .s = s, .input = input, .output = output, .n = n, .f = f_hz, .re = re, .im = im,
                .singular = singular};
    return ft_spread(&j, 1, threads, err);
}

pl_status pl_freqresp_output_threads(const pl_system *s, int input, const pl_output *o, const double *f_hz, int n,
                                     int threads, double *re, double *im, int *singular, pl_error *err)
{
    if (!o) return pl_fail(err, PL_E_INVALID, "frequency response: no system or no output");
    ft_job j = {.kind = FT_OUTPUT, .s = s, .input = input, .o = o, .n = n, .f = f_hz, .re = re, .im = im,
                .singular = singular};
    return ft_spread(&j, 1, threads, err);
}

pl_status pl_freqresp_mimo_threads(const pl_system *s, const int *inputs, int ni, const int *outputs, int no,
                                   const double *f_hz, int n, int threads, double *re, double *im, int *singular,
                                   pl_error *err)
{
    ft_job j = {.kind = FT_MIMO, .s = s, .inputs = inputs, .ni = ni, .outputs = outputs, .no = no, .n = n,
                .f = f_hz, .re = re, .im = im, .singular = singular};
    int ok = s && inputs && outputs && ni >= 1 && no >= 1; /* else the serial call reports it */
    return ft_spread(&j, ok ? ni * no : 0, threads, err);
}

pl_status pl_freqresp_mimo_output_threads(const pl_system *s, const int *inputs, int ni,
                                          const pl_output *const *outputs, int no, const double *f_hz, int n,
                                          int threads, double *re, double *im, int *singular, pl_error *err)
{
    ft_job j = {.kind = FT_MIMO_OUTPUT, .s = s, .inputs = inputs, .ni = ni, .named = outputs, .no = no, .n = n,
                .f = f_hz, .re = re, .im = im, .singular = singular};
    int ok = s && inputs && outputs && ni >= 1 && no >= 1;
    return ft_spread(&j, ok ? ni * no : 0, threads, err);
}
