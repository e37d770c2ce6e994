/* piezolink sweep --plot: one metric against one varied key, a curve per value of a second key
 * (pl_plot_xy), or a heat map of the metric over two keys (pl_plot_heatmap); gnuplot draws. */
#define _POSIX_C_SOURCE 200809L
#include "sweep.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_CURVES 16

static int key_index(const sweep_sets *s, const char *key)
{
    for (int k = 0; k < s->nkeys; k++)
        if (!strcmp(s->key[k], key)) return k;
    return -1;
}

static void key_list(const sweep_sets *s, char *buf, size_t len)
{
    buf[0] = '\0';
    for (int k = 0; k < s->nkeys; k++) {
        size_t n = strlen(buf);
        snprintf(buf + n, len - n, "%s%s", k ? ", " : "", s->key[k]);
    }
}

static int by_value(const void *a, const void *b)
{
    double u = *(const double *)a, v = *(const double *)b;
    return (u > v) - (u < v);
}

/* The distinct values of key k over the first n sets, increasing, into *out (malloc'd). */
static long distinct(const sweep_sets *s, int k, long n, double **out)
{
    double *v = malloc((size_t)(n > 0 ? n : 1) * sizeof *v);
    if (!v) return -1;
    for (long i = 0; i < n; i++) v[i] = s->v[i * s->nkeys + k];
    qsort(v, (size_t)n, sizeof *v, by_value);
    long m = 0;
    for (long i = 0; i < n; i++)
        if (m == 0 || v[i] != v[m - 1]) v[m++] = v[i];
    *out = v;
    return m;
}

static long value_index(const double *v, long m, double x)
{
    const double *hit = bsearch(&x, v, (size_t)m, sizeof *v, by_value);
    return hit ? hit - v : -1;
}

/* A heat map needs every pair of values of its two keys once: the full grid. */
static int check_grid(const sweep_sets *s, const sweep_plot *p)
{
    double *xs = NULL, *ys = NULL;
    long nx = distinct(s, p->x, s->nsets, &xs), ny = distinct(s, p->y, s->nsets, &ys);
    unsigned char *seen = nx > 0 && ny > 0 && (double)nx * ny <= (double)s->nsets ? calloc((size_t)(nx * ny), 1) : NULL;
    int rc = CLI_OK;
    if (nx < 0 || ny < 0) rc = cli_fail(CLI_RUNTIME, "--plot: out of memory for %ld sets", s->nsets);
    else if (nx < 2 || ny < 2)
        rc = cli_fail(CLI_USAGE, "--plot-y: key %s takes one value (allowed: two keys of 2 values or more for a heat map)",
                      s->key[nx < 2 ? p->x : p->y]);
    else if (nx * ny != s->nsets)
        rc = cli_fail(CLI_USAGE, "--plot-y: %ld sets are not the full grid of %s and %s (%ld x %ld values; allowed: "
                      "every pair of values once)", s->nsets, s->key[p->x], s->key[p->y], nx, ny);
    else if (!seen) rc = cli_fail(CLI_RUNTIME, "--plot: out of memory for %ld sets", s->nsets);
    else
        for (long i = 0; i < s->nsets && !rc; i++) {
            long c = value_index(ys, ny, s->v[i * s->nkeys + p->y]) * nx + value_index(xs, nx, s->v[i * s->nkeys + p->x]);
            char b1[40], b2[40];
            if (seen[c]++)
                rc = cli_fail(CLI_USAGE, "--plot-y: set %ld repeats %s = %s, %s = %s: not the full grid of the two keys "
                              "(allowed: every pair of values once)", i + 1, s->key[p->x],
                              sweep_number(s->v[i * s->nkeys + p->x], b1), s->key[p->y],
                              sweep_number(s->v[i * s->nkeys + p->y], b2));
        }
    free(seen);
    free(xs);
    free(ys);
    return rc;
}

int sweep_plot_check(const sweep_sets *s, const sweep_analysis *a, const char *metric, const char *x,
                     const char *by, const char *y, sweep_plot *p)
{
    char list[SWEEP_MAX_KEYS * (SWEEP_KEY_LEN + 2)];
    key_list(s, list, sizeof list);
    p->metric = 0;
    if (metric) {
        p->metric = -1;
        for (int k = 0; k < a->nmetrics; k++)
            if (!strcmp(a->metric[k], metric)) p->metric = k;
        /* the allowed metrics: the first and the last (all of them when two or fewer) */
        char allowed[3 * SWEEP_KEY_LEN + 8];
        int last = a->nmetrics - 1;
        snprintf(allowed, sizeof allowed, "%s%s%s", a->metric[0], last > 1 ? ", ..., " : last ? ", " : "",
                 last ? a->metric[last] : "");
        if (p->metric < 0 && (!strcmp(metric, "status") || !strcmp(metric, "message") || !strcmp(metric, "set") ||
                              key_index(s, metric) >= 0))
            return cli_fail(CLI_USAGE, "--plot-metric = %s: not a numeric metric (allowed: %s)", metric, allowed);
        if (p->metric < 0)
            return cli_fail(CLI_USAGE, "--plot-metric = %s: not a metric of this sweep (allowed: %s)", metric, allowed);
    }
    p->x = x ? key_index(s, x) : 0;
    if (p->x < 0) return cli_fail(CLI_USAGE, "--plot-x = %s: not a key of this sweep (allowed: %s)", x, list);
    p->y = -1;
    if (y) {
        if (by) return cli_fail(CLI_USAGE, "--plot-by and --plot-y: give one of them (allowed: --plot-by for curves, "
                                "--plot-y for a heat map)");
        p->y = key_index(s, y);
        if (p->y < 0) return cli_fail(CLI_USAGE, "--plot-y = %s: not a key of this sweep (allowed: %s)", y, list);
        if (p->y == p->x) return cli_fail(CLI_USAGE, "--plot-y = %s: the key of the x axis (allowed: another key)", y);
    }
    p->by = y ? p->y : by ? key_index(s, by) : s->nkeys > 1 ? (p->x == 0 ? 1 : 0) : -1;
    if (by && p->by < 0) return cli_fail(CLI_USAGE, "--plot-by = %s: not a key of this sweep (allowed: %s)", by, list);
    if (p->by == p->x) return cli_fail(CLI_USAGE, "--plot-by = %s: the key of the x axis (allowed: another key)", by);
    /* the other keys must not vary, or their points would fall on one curve */
    for (int k = 0; k < s->nkeys; k++) {
        if (k == p->x || k == p->by) continue;
        for (long i = 1; i < s->nsets; i++)
            if (s->v[i * s->nkeys + k] != s->v[k])
                return cli_fail(CLI_USAGE, "--plot: key %s varies too (allowed: the keys of --plot-x and %s "
                                "vary, the others fixed)", s->key[k], y ? "--plot-y" : "--plot-by");
    }
    if (y) {
        int rc = check_grid(s, p);
        p->by = -1;
        return rc;
    }
    long curves = 0;
    if (p->by >= 0)
        for (long i = 0; i < s->nsets && curves <= MAX_CURVES; i++) {
            long j = 0;
            while (j < i && s->v[j * s->nkeys + p->by] != s->v[i * s->nkeys + p->by]) j++;
            curves += j == i;
        }
    if (curves > MAX_CURVES)
        return cli_fail(CLI_USAGE, "--plot: key %s takes more than %d values (allowed: at most %d curves)",
                        s->key[p->by], MAX_CURVES, MAX_CURVES);
    return CLI_OK;
}

/* A name as literal gnuplot enhanced text: _ ^ { } @ & ~ after a backslash (the script doubles it). */
static const char *literal(const char *name, char *buf, size_t len)
{
    size_t n = 0;
    for (const char *c = name; *c && n + 3 < len; c++) {
        if (strchr("_^{}@&~", *c)) buf[n++] = '\\';
        buf[n++] = *c;
    }
    buf[n] = '\0';
    return buf;
}

typedef struct point {
    double x, y;
} point;

static int by_x(const void *a, const void *b)
{
    double u = ((const point *)a)->x, v = ((const point *)b)->x;
    return (u > v) - (u < v);
}

/* The heat map: a cell per pair of values; the sets not run (after Ctrl-C), failed or without
 * the metric are blank. */
static int draw_heatmap(const cli_setup *c, const sweep_sets *s, const sweep_analysis *a, const sweep_plot *p,
                        const double *keep, const unsigned char *ok, long n)
{
    double *xs = NULL, *ys = NULL, *z = NULL;
    long nx = distinct(s, p->x, s->nsets, &xs), ny = distinct(s, p->y, s->nsets, &ys);
    if (nx > 0 && ny > 0) z = malloc((size_t)(nx * ny) * sizeof *z);
    int rc = CLI_OK;
    if (!z) {
        rc = cli_fail(CLI_RUNTIME, "--plot = %s: out of memory", c->plot);
        goto out;
    }
    for (long k = 0; k < nx * ny; k++) z[k] = NAN;
    long blank = nx * ny;
    for (long i = 0; i < n; i++) {
        double v = keep[i * a->nmetrics + p->metric];
        if (!ok[i] || !isfinite(v)) continue;
        z[value_index(ys, ny, s->v[i * s->nkeys + p->y]) * nx + value_index(xs, nx, s->v[i * s->nkeys + p->x])] = v;
        blank--;
    }
    if (blank == nx * ny) {
        rc = cli_fail(CLI_RUNTIME, "--plot = %s: no set with status ok and a value of %s to draw", c->plot,
                      a->metric[p->metric]);
        goto out;
    }
    char title[600], target[4096], xl[2 * SWEEP_KEY_LEN], yl[2 * SWEEP_KEY_LEN], zl[2 * SWEEP_KEY_LEN];
    literal(a->metric[p->metric], zl, sizeof zl);
    literal(s->key[p->x], xl, sizeof xl);
    literal(s->key[p->y], yl, sizeof yl);
    int len = snprintf(title, sizeof title, "%s over %s and %s", zl, xl, yl);
    if (blank) snprintf(title + len, sizeof title - (size_t)len, " (%ld of %ld cells blank: no value)", blank, nx * ny);
    pl_plot_options po;
    pl_plot_options_default(&po);
    po.title = title;
    po.xlabel = xl;
    po.ylabel = yl;
    po.logx = xs[0] > 0.0 && xs[nx - 1] >= 100.0 * xs[0]; /* a range over decades (a log --vary) */
    po.logy = ys[0] > 0.0 && ys[ny - 1] >= 100.0 * ys[0];
    pl_error e = {0};
    rc = cli_plot_target(c, target, sizeof target);
    if (!rc && pl_plot_heatmap(xs, (int)nx, ys, (int)ny, z, zl, &po, target, &e)) rc = cli_report(&e);
out:
    free(z);
    free(xs);
    free(ys);
    return rc;
}

int sweep_plot_draw(const cli_setup *c, const sweep_sets *s, const sweep_analysis *a, const sweep_plot *p,
                    const double *keep, const unsigned char *ok, long n)
{
    if (p->y >= 0) return draw_heatmap(c, s, a, p, keep, ok, n);
    double byv[MAX_CURVES];
    int nc = 0;
    for (long i = 0; i < n && p->by >= 0; i++) {
        double v = s->v[i * s->nkeys + p->by];
        int j = 0;
        while (j < nc && byv[j] != v) j++;
        if (j == nc && nc < MAX_CURVES) byv[nc++] = v;
    }
    if (p->by < 0) nc = 1;
    point *pt = malloc((size_t)(n > 0 ? n : 1) * sizeof(point));
    double *xy = malloc(2 * (size_t)(n > 0 ? n : 1) * sizeof(double));
    pl_plot_series ser[MAX_CURVES];
    char label[MAX_CURVES][SWEEP_KEY_LEN + 48];
    if (!pt || !xy) {
        free(pt);
        free(xy);
        return cli_fail(CLI_RUNTIME, "--plot = %s: out of memory", c->plot);
    }
    long used = 0;
    double xmin = 0.0, xmax = 0.0;
    int drawn = 0;
    for (int j = 0; j < nc; j++) {
        long m = 0;
        for (long i = 0; i < n; i++) {
            if (!ok[i] || (p->by >= 0 && s->v[i * s->nkeys + p->by] != byv[j])) continue;
            pt[m].x = s->v[i * s->nkeys + p->x];
            pt[m++].y = keep[i * a->nmetrics + p->metric];
        }
        if (m == 0) continue;
        qsort(pt, (size_t)m, sizeof *pt, by_x);
        for (long i = 0; i < m; i++) {
            xy[used + i] = pt[i].x;
            xy[n + used + i] = pt[i].y;
            if (!drawn && i == 0) xmin = xmax = pt[i].x;
            if (pt[i].x < xmin) xmin = pt[i].x;
            if (pt[i].x > xmax) xmax = pt[i].x;
        }
        char b[40];
        if (p->by >= 0) snprintf(label[drawn], sizeof label[drawn], "%s = %s", s->key[p->by], sweep_number(byv[j], b));
        else snprintf(label[drawn], sizeof label[drawn], "%s", a->metric[p->metric]);
        ser[drawn] = (pl_plot_series){label[drawn], xy + used, xy + n + used, NULL, (int)m, 1};
        used += m;
        drawn++;
    }
    free(pt);
    int rc = CLI_OK;
    if (drawn == 0) rc = cli_fail(CLI_RUNTIME, "--plot = %s: no set with status ok to draw", c->plot);
    else {
        char title[400], target[4096], xl[2 * SWEEP_KEY_LEN], yl[2 * SWEEP_KEY_LEN];
        snprintf(title, sizeof title, "%s against %s", literal(a->metric[p->metric], yl, sizeof yl),
                 literal(s->key[p->x], xl, sizeof xl));
        pl_plot_options po;
        pl_plot_options_default(&po);
        po.title = title;
        po.xlabel = xl;
        po.ylabel = yl;
        po.logx = xmin > 0.0 && xmax >= 100.0 * xmin; /* a range over decades (a log --vary) */
        pl_error e = {0};
        rc = cli_plot_target(c, target, sizeof target);
        if (!rc && pl_plot_xy(ser, drawn, &po, target, &e)) rc = cli_report(&e);
    }
    free(xy);
    return rc;
}
