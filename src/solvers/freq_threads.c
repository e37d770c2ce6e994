/* Frequency responses spread over POSIX threads: the frequencies are cut into contiguous blocks,
 * one per thread, each solved by the serial pl_freqresp / pl_freqresp_output on its own block.
 * Each frequency is computed from the read-only system alone (a workspace per call), so the
 * values do not depend on the thread count; the error reported is that of the first block that
 * failed, which holds the first failing frequency, as in a serial run. */
#include "system.h"

#include <math.h>
#include <pthread.h>

#define FT_MAX_THREADS 256

typedef struct ft_job {
    const pl_system *s;
    const pl_output *o; /* NULL: output index */
    int input, output, n;
    const double *f;
    double *re, *im;
    int *singular;
    pl_status st;
    pl_error err;
} ft_job;

static void *ft_run(void *arg)
{
    ft_job *j = arg;
    j->st = j->o ? pl_freqresp_output(j->s, j->input, j->o, j->f, j->n, j->re, j->im, j->singular, &j->err)
                 : pl_freqresp(j->s, j->input, j->output, j->f, j->n, j->re, j->im, j->singular, &j->err);
    return NULL;
}

static pl_status ft_spread(const pl_system *s, int input, int output, const pl_output *o, const double *f_hz,
                           int n, int threads, double *re, double *im, int *singular, pl_error *err)
{
    if (threads > FT_MAX_THREADS)
        return pl_fail(err, PL_E_INVALID, "threads = %d: out of range (allowed: 1 to %d)", threads, FT_MAX_THREADS);
    if (threads > n) threads = n;
    for (int i = 0; threads > 1 && f_hz && i < n; i++) /* as pl_freqresp, with the whole array's index */
        if (!(f_hz[i] >= 0.0) || !isfinite(f_hz[i]))
            return pl_fail(err, PL_E_INVALID, "frequency %d = %.17g Hz: not a finite value >= 0", i, f_hz[i]);
    if (threads <= 1 || !f_hz || !re || !im) {
        return o ? pl_freqresp_output(s, input, o, f_hz, n, re, im, singular, err)
                 : pl_freqresp(s, input, output, f_hz, n, re, im, singular, err);
    }
    ft_job *jobs = pl_calloc((size_t)threads, sizeof *jobs);
    pthread_t *tid = pl_calloc((size_t)threads, sizeof *tid);
    unsigned char *started = pl_calloc((size_t)threads, 1);
    if (!jobs || !tid || !started) {
        pl_free(jobs);
        pl_free(tid);
        pl_free(started);
        return pl_fail(err, PL_E_NOMEM, "out of memory for %d threads", threads);
    }
    for (int t = 0; t < threads; t++) {
        int p0 = (int)((long long)n * t / threads), p1 = (int)((long long)n * (t + 1) / threads);
        ft_job *j = &jobs[t];
        *j = (ft_job){.s = s, .o = o, .input = input, .output = output, .n = p1 - p0, .f = f_hz + p0,
                      .re = re + p0, .im = im + p0, .singular = singular ? singular + p0 : NULL};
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
    pl_free(jobs);
    pl_free(tid);
    pl_free(started);
    return st;
}

pl_status pl_freqresp_threads(const pl_system *s, int input, int output, const double *f_hz, int n, int threads,
                              double *re, double *im, int *singular, pl_error *err)
{
    return ft_spread(s, input, output, NULL, f_hz, n, threads, re, im, singular, err);
}

pl_status pl_freqresp_output_threads(const pl_system *s, int input, const pl_output *o, const double *f_hz, int n,
                                     int threads, double *re, double *im, int *singular, pl_error *err)
{
    if (!o) return pl_fail(err, PL_E_INVALID, "frequency response: no system or no output");
    return ft_spread(s, input, -1, o, f_hz, n, threads, re, im, singular, err);
}
