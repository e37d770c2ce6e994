/* The threaded run of `piezolink sweep`: worker threads take the next set from a shared counter,
 * build their own system and write the set's row; the calling thread writes the rows in input
 * order as they complete into an atomic output file (pl_outfile), so the bytes do not depend on
 * the number of threads. Stopped (SIGINT), it keeps the rows finished in order. */
#define _POSIX_C_SOURCE 200809L
#include "sweep.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- Rows ------------------------------------------------------------------------------------ */

typedef struct text {
    char *s;
    size_t n, cap;
    int oom;
} text;

static void put(text *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(text *t, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        size_t room = t->cap - t->n;
        int w = t->s ? vsnprintf(t->s + t->n, room, fmt, ap) : -1;
        va_end(ap);
        if (w >= 0 && (size_t)w < room) {
            t->n += (size_t)w;
            return;
        }
        size_t cap = t->cap ? 2 * t->cap : 256;
        if (w >= 0 && cap < t->n + (size_t)w + 1) cap = t->n + (size_t)w + 1;
        char *s = t->oom ? NULL : realloc(t->s, cap);
        if (!s) {
            t->oom = 1;
            return;
        }
        t->s = s;
        t->cap = cap;
    }
}

static void put_number(text *t, double v, sweep_format f)
{
    char b[40];
    if (isfinite(v)) put(t, "%s", sweep_number(v, b));
    else if (f == SWEEP_JSONL) put(t, "null");
}

/* A CSV field, quoted when it holds a comma, a quote or a line break; or a JSON string. */
static void put_string(text *t, const char *s, sweep_format f)
{
    if (f == SWEEP_CSV) {
        if (!strpbrk(s, ",\"\r\n")) {
            put(t, "%s", s);
            return;
        }
        put(t, "\"");
        for (; *s; s++)
            if (*s == '"') put(t, "\"\"");
            else put(t, "%c", *s);
        put(t, "\"");
        return;
    }
    put(t, "\"");
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') put(t, "\\%c", c);
        else if (c < 0x20) put(t, "\\u%04x", c);
        else put(t, "%c", c);
    }
    put(t, "\"");
}

char *sweep_header(const sweep_sets *s, const sweep_analysis *a, sweep_format f)
{
    text t = {0};
    if (f == SWEEP_CSV) {
        put(&t, "set");
        for (int k = 0; k < s->nkeys; k++) put(&t, ",%s", s->key[k]);
        for (int k = 0; k < a->nmetrics; k++) put(&t, ",%s", a->metric[k]);
        put(&t, ",status,message\n");
    } else {
        put(&t, "%s", "");
    }
    if (t.oom) free(t.s);
    return t.oom ? NULL : t.s;
}

char *sweep_row(const sweep_sets *s, long i, const sweep_analysis *a, const double *metrics, pl_status st,
                const char *message, sweep_format f)
{
    text t = {0};
    const char *sep = f == SWEEP_CSV ? "," : ",\"";
    const char *colon = f == SWEEP_CSV ? "" : "\":";
    if (f == SWEEP_CSV) put(&t, "%ld", i + 1);
    else put(&t, "{\"set\":%ld", i + 1);
    for (int k = 0; k < s->nkeys; k++) {
        put(&t, "%s%s%s", sep, f == SWEEP_CSV ? "" : s->key[k], colon);
        put_number(&t, s->v[i * s->nkeys + k], f);
    }
    for (int k = 0; k < a->nmetrics; k++) {
        put(&t, "%s%s%s", sep, f == SWEEP_CSV ? "" : a->metric[k], colon);
        put_number(&t, metrics[k], f);
    }
    put(&t, "%s%s%s", sep, f == SWEEP_CSV ? "" : "status", colon);
    put_string(&t, st == PL_OK ? "ok" : pl_status_name(st), f);
    put(&t, "%s%s%s", sep, f == SWEEP_CSV ? "" : "message", colon);
    put_string(&t, st == PL_OK ? "" : message, f);
    put(&t, f == SWEEP_CSV ? "\n" : "}\n");
    if (t.oom) free(t.s);
    return t.oom ? NULL : t.s;
}

/* ---- The pool -------------------------------------------------------------------------------- */

/* rows[i]: NULL while set i runs or waits; INTERRUPTED when it was stopped before its end */
static char interrupted_mark;
#define INTERRUPTED (&interrupted_mark)

typedef struct pool {
    const sweep_sets *s;
    const pl_params *base;
    const sweep_analysis *a;
    const sweep_run_options *o;
    sweep_format format;
    volatile int *stop;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    long first, end; /* the sets [first, end) of this pool; rows[i - first] */
    long next, finished;
    int running, oom;
    char **rows;
} pool;

static void *worker(void *arg)
{
    pool *p = arg;
    double *m = malloc(((size_t)p->a->nmetrics + 1) * sizeof(double));
    for (;;) {
        pthread_mutex_lock(&p->mu);
        long i = p->next;
        int stop = !m || p->oom || i >= p->end || *p->stop;
        if (!stop) p->next++;
        pthread_mutex_unlock(&p->mu);
        if (stop) break;
        pl_error e = {0};
        pl_params q;
        pl_status st = sweep_apply(p->base, p->s, i, &q, &e);
        if (!st) st = sweep_eval(p->a, &q, m, &e);
        else
            for (int k = 0; k < p->a->nmetrics; k++) m[k] = NAN;
        char *row = NULL;
        if (st == PL_E_INTERRUPTED && *p->stop) row = INTERRUPTED;
        else row = sweep_row(p->s, i, p->a, m, st, e.message, p->format);
        if (p->o && p->o->keep && row != INTERRUPTED) {
            memcpy(p->o->keep + i * p->a->nmetrics, m, (size_t)p->a->nmetrics * sizeof(double));
            p->o->keep_ok[i] = st == PL_OK;
        }
        pthread_mutex_lock(&p->mu);
        if (!row) p->oom = 1;
        p->rows[i - p->first] = row;
        p->finished++;
        pthread_cond_signal(&p->cv);
        pthread_mutex_unlock(&p->mu);
    }
    free(m);
    pthread_mutex_lock(&p->mu);
    if (!m) p->oom = 1;
    p->running--;
    pthread_cond_signal(&p->cv);
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void progress(long done, long total, double t0, int final)
{
    double el = now() - t0, rate = el > 0.0 ? (double)done / el : 0.0;
    if (rate > 0.0)
        fprintf(stderr, "\rsweep: %ld/%ld sets, %.3g sets/s, %.0f s left   ", done, total, rate,
                (double)(total - done) / rate);
    else
        fprintf(stderr, "\rsweep: %ld/%ld sets   ", done, total);
    if (final) fputc('\n', stderr);
}

/* Starts up to n workers on p; returns how many started (their ids in tid). */
static int pool_start(pool *p, int n, pthread_t *tid)
{
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, NULL);
    int started = 0;
    for (; started < n; started++) {
        pthread_mutex_lock(&p->mu);
        p->running++;
        pthread_mutex_unlock(&p->mu);
        if (pthread_create(&tid[started], NULL, worker, p) != 0) {
            pthread_mutex_lock(&p->mu);
            p->running--;
            pthread_mutex_unlock(&p->mu);
            break;
        }
    }
    return started;
}

static int pool_threads(int threads, long n)
{
    return threads < 1 ? 1 : (long)threads > n ? (int)n : threads;
}

int sweep_rows(const sweep_sets *s, const pl_params *base, const sweep_analysis *a, int threads, sweep_format f,
               volatile int *stop, long first, long count, char **rows)
{
    pool p = {.s = s, .base = base, .a = a, .format = f, .stop = stop, .first = first, .end = first + count,
              .next = first, .rows = rows};
    for (long i = 0; i < count; i++) rows[i] = NULL;
    int nt = pool_threads(threads, count);
    pthread_t *tid = malloc((size_t)nt * sizeof(pthread_t));
    int started = tid ? pool_start(&p, nt, tid) : 0;
    for (int k = 0; k < started; k++) pthread_join(tid[k], NULL);
    free(tid);
    if (tid) {
        pthread_cond_destroy(&p.cv);
        pthread_mutex_destroy(&p.mu);
    }
    for (long i = 0; i < count; i++)
        if (rows[i] == INTERRUPTED) rows[i] = NULL;
    return started == 0 || p.oom;
}

int sweep_run(const sweep_sets *s, const pl_params *base, const sweep_analysis *a, const sweep_run_options *o,
              long *n_done)
{
    *n_done = 0;
    pool p = {.s = s, .base = base, .a = a, .o = o, .format = o->format, .stop = o->stop, .first = 0,
              .end = s->nsets};
    p.rows = calloc((size_t)s->nsets, sizeof(char *));
    if (!p.rows) return cli_fail(CLI_RUNTIME, "out of memory for %ld rows", s->nsets);
    const char *path = o->out ? o->out : "-";
    pl_outfile *f = NULL;
    int rc = cli_outfile_open(path, &f);
    if (rc) {
        free(p.rows);
        return rc;
    }
    FILE *fp = pl_outfile_stream(f);
    char *head = sweep_header(s, a, o->format);
    if (!head) {
        pl_outfile_abort(f);
        free(p.rows);
        return cli_fail(CLI_RUNTIME, "out of memory");
    }
    fputs(head, fp);
    free(head);
    int nt = pool_threads(o->threads, s->nsets);
    pthread_t *tid = malloc((size_t)nt * sizeof(pthread_t));
    int started = tid ? pool_start(&p, nt, tid) : 0;
    long written = 0;
    double t0 = now(), shown = t0;
    int stopped_at_gap = 0;
    if (started == 0) { /* not even one thread: nothing runs */
        free(tid);
        free(p.rows);
        pl_outfile_abort(f);
        return cli_fail(CLI_RUNTIME, "sweep: cannot start a worker thread");
    }
    pthread_mutex_lock(&p.mu);
    for (;;) {
        while (written < s->nsets && p.rows[written] && p.rows[written] != INTERRUPTED) {
            char *row = p.rows[written];
            p.rows[written++] = NULL;
            pthread_mutex_unlock(&p.mu);
            fputs(row, fp);
            free(row);
            pthread_mutex_lock(&p.mu);
        }
        if (written < s->nsets && p.rows[written] == INTERRUPTED) stopped_at_gap = 1;
        if (p.running == 0 || stopped_at_gap) break;
        if (o->progress && now() - shown >= 0.5) {
            long done = p.finished;
            pthread_mutex_unlock(&p.mu);
            progress(done, s->nsets, t0, 0);
            shown = now();
            pthread_mutex_lock(&p.mu);
        }
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += 200000000L;
        if (ts.tv_nsec >= 1000000000L) ts.tv_sec++, ts.tv_nsec -= 1000000000L;
        pthread_cond_timedwait(&p.cv, &p.mu, &ts);
    }
    long finished = p.finished;
    int oom = p.oom;
    pthread_mutex_unlock(&p.mu);
    for (int k = 0; k < started; k++) pthread_join(tid[k], NULL);
    free(tid);
    if (o->progress) progress(finished, s->nsets, t0, 1);
    for (long i = 0; i < s->nsets; i++)
        if (p.rows[i] != INTERRUPTED) free(p.rows[i]);
    free(p.rows);
    if (tid) {
        pthread_cond_destroy(&p.cv);
        pthread_mutex_destroy(&p.mu);
    }
    *n_done = written;
    if (oom && !*o->stop) {
        pl_outfile_abort(f);
        return cli_fail(CLI_RUNTIME, "sweep: out of memory (no output written)");
    }
    rc = cli_outfile_commit(f);
    if (rc) return rc;
    return written < s->nsets ? 130 : CLI_OK;
}
