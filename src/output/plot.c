/* Figures through gnuplot: the data as CSV and a readable script beside the output, gnuplot run
 * as a child process (fork + execvp, no shell) in the output's folder, its exit status checked.
 * The image is written under a temporary name and renamed into place, so a failed run never
 * leaves a truncated figure. */
#define _POSIX_C_SOURCE 200809L
#include "plot.h"
#include "outfile.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

enum { PLOT_XY = 0, PLOT_BODE = 1 };

void pl_plot_options_default(pl_plot_options *o)
{
    memset(o, 0, sizeof *o);
    o->width = 1000;
    o->height = 700;
}

pl_status pl_plot_format_of(const char *path, pl_plot_format *fmt, pl_error *err)
{
    const char *dot = path ? strrchr(path, '.') : NULL;
    const char *slash = path ? strrchr(path, '/') : NULL;
    if (dot && (!slash || dot > slash)) {
        if (!strcasecmp(dot, ".png")) { *fmt = PL_PLOT_PNG; return PL_OK; }
        if (!strcasecmp(dot, ".svg")) { *fmt = PL_PLOT_SVG; return PL_OK; }
        if (!strcasecmp(dot, ".pdf")) { *fmt = PL_PLOT_PDF; return PL_OK; }
    }
    return pl_fail(err, PL_E_INVALID, "plot file %s: unknown format (allowed: FILE.png, FILE.svg, FILE.pdf)",
                   path ? path : "(null)");
}

int pl_plot_sibling(const char *path, const char *ext, char *buf, size_t len)
{
    const char *dot = strrchr(path, '.');
    const char *slash = strrchr(path, '/');
    size_t stem = (dot && (!slash || dot > slash)) ? (size_t)(dot - path) : strlen(path);
    int n = snprintf(buf, len, "%.*s%s", (int)stem, path, ext);
    return n < 0 || (size_t)n >= len ? -1 : 0;
}

/* Folder and file name of path ("." for a bare name). */
static int split_path(const char *path, char *dir, size_t dlen, const char **name)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        *name = path;
        return snprintf(dir, dlen, ".") >= (int)dlen ? -1 : 0;
    }
    *name = slash + 1;
    size_t n = slash == path ? 1 : (size_t)(slash - path);
    if (n >= dlen) return -1;
    memcpy(dir, path, n);
    dir[n] = '\0';
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Running gnuplot                                                                             */
/* ------------------------------------------------------------------------------------------ */

static void write_all(int fd, const void *buf, size_t n)
{
    const char *p = buf;
    while (n > 0) {
        ssize_t w = write(fd, p, n);
        if (w <= 0) return;
        p += w;
        n -= (size_t)w;
    }
}

pl_status pl_plot_run_gnuplot(const char *program, const char *dir, const char *script,
                              const char *outfile, int *missing, pl_error *err)
{
    const char *prog = program && *program ? program : "gnuplot";
    *missing = 0;
    /* -e "outfile='NAME'": single quotes inside the name are doubled (gnuplot's rule). */
    char assign[1200];
    size_t k = 0;
    k += (size_t)snprintf(assign, sizeof assign, "outfile='");
    for (const char *c = outfile; *c && k + 4 < sizeof assign; c++) {
        if (*c == '\'') assign[k++] = '\'';
        assign[k++] = *c;
    }
    if (k + 2 >= sizeof assign) return pl_fail(err, PL_E_INVALID, "plot: output name too long: %s", outfile);
    assign[k++] = '\'';
    assign[k] = '\0';

    int errp[2], execp[2];
    if (pipe(errp) != 0) return pl_fail(err, PL_E_EXTERNAL, "plot: cannot create a pipe: %s", strerror(errno));
    if (pipe(execp) != 0) {
        close(errp[0]);
        close(errp[1]);
        return pl_fail(err, PL_E_EXTERNAL, "plot: cannot create a pipe: %s", strerror(errno));
    }
    fcntl(execp[1], F_SETFD, FD_CLOEXEC);
    pid_t pid = fork();
    if (pid < 0) {
        int e = errno;
        close(errp[0]); close(errp[1]); close(execp[0]); close(execp[1]);
        return pl_fail(err, PL_E_EXTERNAL, "plot: cannot start %s: %s", prog, strerror(e));
    }
    if (pid == 0) {
        /* Child: stdin and stdout from/to /dev/null, stderr into the pipe, then exec. On any
         * failure the errno goes through the close-on-exec pipe. */
        close(errp[0]);
        close(execp[0]);
        int nul = open("/dev/null", O_RDWR);
        if (nul >= 0) {
            dup2(nul, 0);
            dup2(nul, 1);
        }
        dup2(errp[1], 2);
        int e = 0;
        if (chdir(dir) != 0) e = errno;
        if (!e) {
            char *argv[] = {(char *)prog, "-e", assign, (char *)script, NULL};
            execvp(prog, argv);
            e = errno;
        }
        write_all(execp[1], &e, sizeof e);
        _exit(127);
    }
    close(errp[1]);
    close(execp[1]);
    int child_errno = 0;
    ssize_t got;
    do got = read(execp[0], &child_errno, sizeof child_errno);
    while (got < 0 && errno == EINTR);
    close(execp[0]);
    char msg[1024];
    size_t mlen = 0;
    for (;;) {
        char chunk[512];
        ssize_t r = read(errp[0], chunk, sizeof chunk);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        size_t take = (size_t)r < sizeof msg - 1 - mlen ? (size_t)r : sizeof msg - 1 - mlen;
        memcpy(msg + mlen, chunk, take);
        mlen += take;
    }
    msg[mlen] = '\0';
    close(errp[0]);
    int wst = 0;
    while (waitpid(pid, &wst, 0) < 0)
        if (errno != EINTR) break;
    if (got == (ssize_t)sizeof child_errno) {
        if (child_errno == ENOENT || child_errno == EACCES || child_errno == ENOTDIR) {
            *missing = 1;
            return pl_fail(err, PL_E_EXTERNAL, "%s not found on PATH", prog);
        }
        return pl_fail(err, PL_E_EXTERNAL, "cannot run %s in %s: %s", prog, dir, strerror(child_errno));
    }
    if (WIFEXITED(wst) && WEXITSTATUS(wst) == 0) return PL_OK;
    /* The most informative line of gnuplot's stderr is the last non-empty one ("FILE" line N: why). */
    char *last = NULL;
    char *save = NULL;
    for (char *line = strtok_r(msg, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        while (*line == ' ' || *line == '\t') line++;
        if (*line && *line != '^') last = line;
    }
    if (WIFEXITED(wst))
        return pl_fail(err, PL_E_EXTERNAL, "%s failed on %s/%s (exit status %d): %s", prog, dir, script,
                       WEXITSTATUS(wst), last ? last : "no message");
    return pl_fail(err, PL_E_EXTERNAL, "%s was killed by signal %d on %s/%s", prog,
                   WIFSIGNALED(wst) ? WTERMSIG(wst) : 0, dir, script);
}

/* ------------------------------------------------------------------------------------------ */
/* Data and script                                                                             */
/* ------------------------------------------------------------------------------------------ */

/* A CSV header field: commas, quotes and line breaks would break the columns. */
static void put_field(FILE *f, const char *s, const char *suffix)
{
    for (const char *c = s ? s : ""; *c; c++) fputc((*c == ',' || *c == '"' || *c == '\n' || *c == '\r') ? ' ' : *c, f);
    fputs(suffix, f);
}

/* A gnuplot double-quoted string. */
static void put_gp_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const char *c = s ? s : ""; *c; c++) {
        if (*c == '"' || *c == '\\') fputc('\\', f);
        if (*c == '\n') { fputs("\\n", f); continue; }
        fputc(*c, f);
    }
    fputc('"', f);
}

static void put_num(FILE *f, double v)
{
    if (isnan(v)) fputs("nan", f);
    else if (isinf(v)) fputs(v > 0 ? "inf" : "-inf", f);
    else fprintf(f, "%.12g", v);
}

static int shared_x(const pl_plot_series *s, int ns)
{
    for (int i = 1; i < ns; i++) {
        if (s[i].n != s[0].n) return 0;
        if (s[i].x == s[0].x) continue;
        for (int j = 0; j < s[0].n; j++)
            if (s[i].x[j] != s[0].x[j]) return 0;
    }
    return 1;
}

/* Writes the CSV; sets the gnuplot column of each curve's y (and y2) in ycol/y2col and the x
 * column in xcol. */
static void write_csv(FILE *f, const pl_plot_series *s, int ns, int kind, const char *xname, int *xcol,
                      int *ycol, int *y2col)
{
    int bode = kind == PLOT_BODE;
    if (shared_x(s, ns)) {
        put_field(f, xname, "");
        int col = 2;
        for (int i = 0; i < ns; i++) {
            xcol[i] = 1;
            fputc(',', f);
            put_field(f, s[i].label, bode ? " mag_dB" : "");
            ycol[i] = col++;
            if (bode) {
                fputc(',', f);
                put_field(f, s[i].label, " phase_deg");
                y2col[i] = col++;
            }
        }
        fputc('\n', f);
        for (int j = 0; j < s[0].n; j++) {
            put_num(f, s[0].x[j]);
            for (int i = 0; i < ns; i++) {
                fputc(',', f);
                put_num(f, s[i].y[j]);
                if (bode) {
                    fputc(',', f);
                    put_num(f, s[i].y2[j]);
                }
            }
            fputc('\n', f);
        }
        return;
    }
    /* Curves on different x: one column pair (or triple) per curve, shorter ones padded with
     * empty fields (which gnuplot skips). */
    int col = 1, nmax = 0;
    for (int i = 0; i < ns; i++) {
        if (i) fputc(',', f);
        put_field(f, s[i].label, " ");
        put_field(f, xname, ",");
        xcol[i] = col++;
        put_field(f, s[i].label, bode ? " mag_dB" : " y");
        ycol[i] = col++;
        if (bode) {
            fputc(',', f);
            put_field(f, s[i].label, " phase_deg");
            y2col[i] = col++;
        }
        if (s[i].n > nmax) nmax = s[i].n;
    }
    fputc('\n', f);
    for (int j = 0; j < nmax; j++) {
        for (int i = 0; i < ns; i++) {
            if (i) fputc(',', f);
            if (j < s[i].n) {
                put_num(f, s[i].x[j]);
                fputc(',', f);
                put_num(f, s[i].y[j]);
                if (bode) {
                    fputc(',', f);
                    put_num(f, s[i].y2[j]);
                }
            } else {
                fputs(bode ? ",," : ",", f);
            }
        }
        fputc('\n', f);
    }
}

/* Okabe-Ito colours (told apart also by colour-blind readers), dashed from the fifth curve. */
static const char *const colours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                      "#E69F00", "#56B4E9", "#000000", "#999999"};

static void write_terminal(FILE *f, pl_plot_format fmt, int w, int h)
{
    switch (fmt) {
    case PL_PLOT_PNG:
        fprintf(f, "set terminal pngcairo size %d,%d enhanced font \"Sans,13\" linewidth 1.2 background rgb \"white\"\n", w, h);
        break;
    case PL_PLOT_SVG:
        fprintf(f, "set terminal svg size %d,%d dynamic enhanced font \"Sans,13\" linewidth 1.2 background rgb \"white\"\n", w, h);
        break;
    case PL_PLOT_PDF:
        fprintf(f, "set terminal pdfcairo size %.2fin,%.2fin enhanced font \"Sans,11\" linewidth 1.2\n", w / 100.0, h / 100.0);
        break;
    }
}

/* A tick step for the phase axis: a multiple of 45 deg giving 3 to 8 ticks. */
static double phase_step(const pl_plot_series *s, int ns)
{
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < ns; i++)
        for (int j = 0; j < s[i].n; j++)
            if (isfinite(s[i].y2[j])) {
                if (s[i].y2[j] < lo) lo = s[i].y2[j];
                if (s[i].y2[j] > hi) hi = s[i].y2[j];
            }
    if (!(hi > lo)) return 45.0;
    double step = 45.0;
    while ((hi - lo) / step > 8.0) step *= 2.0;
    return step;
}

static void write_axis_setup(FILE *f, const pl_plot_options *o, int logx, int logy, int points)
{
    if (logx) fputs("set logscale x 10\nset format x \"10^{%L}\"\nset mxtics 10\n", f);
    else fputs("set format x \"%g\"\n", f);
    if (logy) fputs("set logscale y 10\nset format y \"10^{%L}\"\nset mytics 10\n", f);
    else fputs("set format y \"%g\"\n", f);
    fputs("set grid xtics ytics lc rgb \"#bbbbbb\" lw 1 dt 1\n", f);
    if (o->xmin < o->xmax) fprintf(f, "set xrange [%.12g:%.12g]\n", o->xmin, o->xmax);
    else if (logx && !points) fputs("set autoscale xfix\n", f); /* lines end at the frame */
    else if (points) fputs("set offsets graph 0.03, graph 0.03, graph 0.03, graph 0.03\n", f);
    if (o->ymin < o->ymax) fprintf(f, "set yrange [%.12g:%.12g]\n", o->ymin, o->ymax);
}

static void write_plot_command(FILE *f, const char *csv, const pl_plot_series *s, int ns, const int *xcol,
                               const int *col, int with_titles)
{
    fputs("plot ", f);
    for (int i = 0; i < ns; i++) {
        if (i) fputs(", \\\n     ", f);
        put_gp_string(f, csv);
        fprintf(f, " using %d:%d with %s ls %d ", xcol[i], col[i], s[i].points ? "linespoints" : "lines", i % 8 + 1);
        if (with_titles) {
            fputs("title ", f);
            put_gp_string(f, s[i].label);
            fputs(" noenhanced", f);
        } else {
            fputs("notitle", f);
        }
    }
    fputc('\n', f);
}

/* The script's first lines: what it draws, how to redraw it, its data (csv, then about), the
 * terminal, the output and the CSV reading. */
static void write_head(FILE *f, const pl_plot_options *o, pl_plot_format fmt, const char *what, const char *name,
                       const char *csv, const char *about)
{
    int w = o->width > 0 ? o->width : 1000, h = o->height > 0 ? o->height : 700;
    fprintf(f, "# piezolink %s%s", what, o->title ? ": " : "");
    put_field(f, o->title, "\n");
    fprintf(f, "# Redraw after editing: run `gnuplot %.*s.gp` in this folder (writes %s).\n",
            (int)(strrchr(name, '.') ? (size_t)(strrchr(name, '.') - name) : strlen(name)), name, name);
    fprintf(f, "# Data: %s%s\n", csv, about);
    fputs("if (!exists(\"outfile\")) outfile = ", f);
    put_gp_string(f, name);
    fputc('\n', f);
    write_terminal(f, fmt, w, h);
    fputs("set output outfile\nset datafile separator comma\nset datafile columnheaders\n", f);
}

/* The title (if any) and the axis labels. */
static void write_labels(FILE *f, const pl_plot_options *o)
{
    if (o->title) {
        fputs("set title ", f);
        put_gp_string(f, o->title);
        fputc('\n', f);
    }
    fputs("set xlabel ", f);
    put_gp_string(f, o->xlabel ? o->xlabel : "x");
    fputs("\nset ylabel ", f);
    put_gp_string(f, o->ylabel ? o->ylabel : "y");
    fputc('\n', f);
}

static void write_script(FILE *f, const pl_plot_series *s, int ns, const pl_plot_options *o, int kind,
                         pl_plot_format fmt, const char *name, const char *csv, const int *xcol,
                         const int *ycol, const int *y2col)
{
    write_head(f, o, fmt, "figure", name, csv, " (first row names the columns). Change the terminal line for "
               "another format.");
    /* Curves that coincide must stay visible: earlier curves are drawn wider, later ones thinner
     * and dashed on top of them. */
    static const double widths[8] = {4.0, 3.0, 2.3, 1.6, 3.4, 2.6, 2.0, 1.4};
    static const int dashes[8] = {1, 2, 1, 4, 1, 2, 5, 1};
    fputs("# Line styles: Okabe-Ito colours; earlier curves wider so that coinciding ones stay visible.\n", f);
    for (int i = 0; i < 8; i++)
        fprintf(f, "set style line %d lc rgb \"%s\" lw %.1f dt %d pt %d ps 1.3\n", i + 1, colours[i], widths[i],
                dashes[i], i + 5);
    fputs("set border lw 1.2\nset tics out nomirror\nset border 3\n", f);
    if (o->key && !strcmp(o->key, "below") && kind == PLOT_XY) {
        /* Under the x label, in two columns, with the bottom margin made for it (gnuplot's own
         * "below" placement lets a boxed key overlap the label). */
        int rows = (ns + 1) / 2;
        fprintf(f, "set bmargin %.1f\n", 3.6 + 1.4 * rows);
        fputs("set key at screen 0.5, screen 0.015 center bottom horizontal maxcols 2 box opaque samplen 3 "
              "spacing 1.15 width 1\n", f);
    } else {
        fprintf(f, "set key %s box opaque samplen 3 spacing 1.15\n", o->key ? o->key : "top right");
    }
    if (o->has_vline) {
        fprintf(f, "set arrow 1 from first %.12g, graph 0 to first %.12g, graph 1 nohead lc rgb \"#444444\" lw 1.5 dt 2 front\n",
                o->vline, o->vline);
        if (o->vline_label) {
            fprintf(f, "set label 1 ");
            put_gp_string(f, o->vline_label);
            fprintf(f, " at first %.12g, graph 0.5 offset -0.8,0 right front\n", o->vline);
        }
    }
    if (o->has_hline)
        fprintf(f, "set arrow 2 from graph 0, first %.12g to graph 1, first %.12g nohead lc rgb \"#000000\" lw 1.2 front\n",
                o->hline, o->hline);
    if (kind == PLOT_XY) {
        write_labels(f, o);
        int points = 0;
        for (int i = 0; i < ns; i++) points |= s[i].points;
        write_axis_setup(f, o, o->logx, o->logy, points);
        write_plot_command(f, csv, s, ns, xcol, ycol, 1);
        fputs("unset output\n", f);
        return;
    }
    /* Bode: two panels sharing the frequency axis, with the same left and right margins so that
     * the axes line up. */
    fputs("set multiplot\nset lmargin at screen 0.12\nset rmargin at screen 0.97\n", f);
    fputs("set tmargin at screen 0.92\nset bmargin at screen 0.52\n", f);
    if (o->title) {
        fputs("set title ", f);
        put_gp_string(f, o->title);
        fputc('\n', f);
    }
    write_axis_setup(f, o, 1, 0, 0);
    fputs("set format x \"\"\nunset xlabel\nset ylabel ", f);
    put_gp_string(f, o->ylabel ? o->ylabel : "magnitude (dB)");
    fputc('\n', f);
    write_plot_command(f, csv, s, ns, xcol, ycol, 1);
    fputs("# Phase panel\nunset title\nunset arrow 2\nunset label 1\nset key off\n", f);
    fputs("set tmargin at screen 0.48\nset bmargin at screen 0.11\nset format x \"10^{%L}\"\n", f);
    fprintf(f, "set ytics %g\nset xlabel ", phase_step(s, ns));
    put_gp_string(f, o->xlabel ? o->xlabel : "frequency f (Hz)");
    fputs("\nset ylabel ", f);
    put_gp_string(f, o->y2label ? o->y2label : "phase (deg)");
    fputc('\n', f);
    write_plot_command(f, csv, s, ns, xcol, y2col, 0);
    fputs("unset multiplot\nunset output\n", f);
}

/* The figure's size checked, and its files: the data csv and the script gp beside path, the
 * folder dir and the figure's name in it (4096 bytes each). */
static pl_status figure_files(const char *path, const pl_plot_options *o, char *csv, char *gp, char *dir,
                              const char **name, pl_error *err)
{
    if (o->width < 0 || o->height < 0 || o->width > 20000 || o->height > 20000)
        return pl_fail(err, PL_E_INVALID, "plot %s: size %d x %d (allowed: 1 to 20000 pixels)", path, o->width, o->height);
    if (pl_plot_sibling(path, ".csv", csv, 4096) || pl_plot_sibling(path, ".gp", gp, 4096) ||
        split_path(path, dir, 4096, name))
        return pl_fail(err, PL_E_INVALID, "plot file %s: path too long", path);
    return PL_OK;
}

/* The options to draw with (the defaults when none are given) and the format named by path. */
static pl_status plot_begin(const pl_plot_options **o, pl_plot_options *defaults, const char *path,
                            pl_plot_format *fmt, pl_error *err)
{
    if (!*o) {
        pl_plot_options_default(defaults);
        *o = defaults;
    }
    return pl_plot_format_of(path, fmt, err);
}

static pl_status run_script(const pl_plot_options *o, const char *path, const char *dir, const char *csv,
                            const char *gp, pl_error *err);

static pl_status render(const pl_plot_series *s, int ns, const pl_plot_options *opt, int kind,
                        const char *path, pl_error *err)
{
    pl_plot_options defaults;
    const pl_plot_options *o = opt;
    pl_plot_format fmt;
    pl_status st = plot_begin(&o, &defaults, path, &fmt, err);
    if (st) return st;
    if (!s || ns < 1) return pl_fail(err, PL_E_INVALID, "plot %s: no curves to draw", path);
    for (int i = 0; i < ns; i++) {
        if (s[i].n < 1 || !s[i].x || !s[i].y || (kind == PLOT_BODE && !s[i].y2))
            return pl_fail(err, PL_E_INVALID, "plot %s: curve %d (%s) has no data", path, i + 1,
                           s[i].label ? s[i].label : "unnamed");
    }
    char csv[4096], gp[4096], dir[4096];
    const char *name;
    if ((st = figure_files(path, o, csv, gp, dir, &name, err))) return st;
    const char *csv_name = strrchr(csv, '/') ? strrchr(csv, '/') + 1 : csv;

    int *cols = pl_calloc((size_t)ns * 3, sizeof *cols);
    if (!cols) return pl_fail(err, PL_E_NOMEM, "plot %s: out of memory", path);
    pl_atomic_file f;
    st = pl_atomic_open(&f, csv, err);
    if (!st) {
        write_csv(f.fp, s, ns, kind, kind == PLOT_BODE ? "f_Hz" : (o->xlabel ? o->xlabel : "x"), cols, cols + ns,
                  cols + 2 * ns);
        st = pl_atomic_commit(&f, err);
    }
    if (!st) st = pl_atomic_open(&f, gp, err);
    if (!st) {
        write_script(f.fp, s, ns, o, kind, fmt, name, csv_name, cols, cols + ns, cols + 2 * ns);
        st = pl_atomic_commit(&f, err);
    }
    pl_free(cols);
    if (st) return st;
    return run_script(o, path, dir, csv, gp, err);
}

/* Runs the script gp (written beside path, in dir) with gnuplot: the figure is written to a
 * temporary beside path and renamed into place once gnuplot succeeded. */
static pl_status run_script(const pl_plot_options *o, const char *path, const char *dir, const char *csv,
                            const char *gp, pl_error *err)
{
    const char *gp_name = strrchr(gp, '/') ? strrchr(gp, '/') + 1 : gp;
    pl_status st;
    char tmp[4160];
    snprintf(tmp, sizeof tmp, "%s.tmpXXXXXX", path);
    int fd = pl_temp_file(tmp);
    if (fd < 0) return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    close(fd);
    const char *tmp_name = strrchr(tmp, '/') ? strrchr(tmp, '/') + 1 : tmp;
    int missing = 0;
    pl_error run_err = {0};
    st = pl_plot_run_gnuplot(o->gnuplot, dir, gp_name, tmp_name, &missing, &run_err);
    struct stat sb;
    if (!st && (stat(tmp, &sb) != 0 || sb.st_size == 0))
        st = pl_fail(&run_err, PL_E_EXTERNAL, "gnuplot wrote no image for %s (see %s)", path, gp);
    if (st) {
        unlink(tmp);
        if (missing)
            return pl_fail(err, PL_E_EXTERNAL,
                           "%s: install gnuplot-nox (scripts/install-deps); the data (%s) and script (%s) were kept",
                           run_err.message, csv, gp);
        return pl_fail(err, st, "%s", run_err.message);
    }
    if (rename(tmp, path) != 0) {
        int e = errno;
        unlink(tmp);
        return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(e));
    }
    return PL_OK;
}

pl_status pl_plot_xy(const pl_plot_series *series, int n_series, const pl_plot_options *o,
                     const char *path, pl_error *err)
{
    return render(series, n_series, o, PLOT_XY, path, err);
}

pl_status pl_plot_bode(const pl_plot_series *series, int n_series, const pl_plot_options *o,
                       const char *path, pl_error *err)
{
    return render(series, n_series, o, PLOT_BODE, path, err);
}

/* ------------------------------------------------------------------------------------------ */
/* Heat maps                                                                                   */
/* ------------------------------------------------------------------------------------------ */

/* The edges of the cells around the n points v (increasing): halfway between neighbours (the
 * geometric mean on a log axis), the outer edges half a step beyond the ends. */
static void cell_edges(const double *v, int n, int logv, double *lo, double *hi)
{
    for (int i = 0; i < n; i++) {
        double prev = i > 0 ? v[i - 1] : (logv ? v[i] * v[i] / v[i + 1] : 2.0 * v[i] - v[i + 1]);
        double next = i + 1 < n ? v[i + 1] : (logv ? v[i] * v[i] / v[i - 1] : 2.0 * v[i] - v[i - 1]);
        lo[i] = logv ? sqrt(prev * v[i]) : 0.5 * (prev + v[i]);
        hi[i] = logv ? sqrt(v[i] * next) : 0.5 * (v[i] + next);
    }
}

/* A label of gnuplot enhanced text as a CSV header field: the escapes of literal characters
 * ("f1\\_hz") dropped. */
static void put_plain(FILE *f, const char *s, const char *suffix)
{
    char buf[256];
    size_t n = 0;
    for (const char *c = s; *c && n + 1 < sizeof buf; c++)
        if (!(*c == '\\' && c[1] && strchr("_^{}@&~", c[1]))) buf[n++] = *c;
    buf[n] = '\0';
    put_field(f, buf, suffix);
}

/* v with the fewest of 15, 16 or 17 significant digits that read back to it exactly. */
static void put_exact(FILE *f, double v, const char *suffix)
{
    char buf[40];
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(buf, sizeof buf, "%.*g", digits, v);
        if (strtod(buf, NULL) == v) break;
    }
    fputs(buf, f);
    fputs(suffix, f);
}

static pl_status check_axis(const char *path, const char *name, const double *v, int n, int logv, pl_error *err)
{
    if (!v || n < 2 || n > 100000)
        return pl_fail(err, PL_E_INVALID, "heat map %s: %d %s values (allowed: 2 to 100000)", path, v ? n : 0, name);
    for (int i = 0; i < n; i++) {
        if (!isfinite(v[i]) || (i > 0 && !(v[i] > v[i - 1])))
            return pl_fail(err, PL_E_INVALID, "heat map %s: %s[%d] = %g (allowed: finite, strictly increasing)",
                           path, name, i, v[i]);
        if (logv && !(v[i] > 0.0))
            return pl_fail(err, PL_E_INVALID, "heat map %s: %s[%d] = %g on a log axis (allowed: > 0)", path, name,
                           i, v[i]);
    }
    return PL_OK;
}

static void write_heatmap_script(FILE *f, const pl_plot_options *o, pl_plot_format fmt, const char *name,
                                 const char *csv, const char *zlabel, int blanks)
{
    write_head(f, o, fmt, "heat map", name, csv, ", a row per cell: x,y,z and the cell's edges (z empty: no value, "
               "a blank cell).");
    fputs("# viridis: perceptually uniform, readable in grey and by colour-blind readers\n"
          "set palette defined (0 \"#440154\", 1 \"#3b528b\", 2 \"#21918c\", 3 \"#5ec962\", 4 \"#fde725\")\n", f);
    fputs("set border lw 1.2\nset tics out nomirror\nset colorbox\nset cbtics out\n", f);
    write_labels(f, o);
    fputs("set cblabel ", f);
    put_gp_string(f, zlabel ? zlabel : "z");
    fputc('\n', f);
    fputs(o->logx ? "set logscale x 10\nset format x \"10^{%L}\"\n" : "set format x \"%g\"\n", f);
    fputs(o->logy ? "set logscale y 10\nset format y \"10^{%L}\"\n" : "set format y \"%g\"\n", f);
    fputs("set autoscale xfix\nset autoscale yfix\n", f);
    /* the key under the x label, with the bottom margin made for it */
    fputs(blanks ? "set bmargin 5.5\nset key at screen 0.5, screen 0.015 center bottom box opaque samplen 2\n"
                 : "unset key\n", f);
    fputs("plot ", f);
    put_gp_string(f, csv);
    fputs(" using 1:2:4:5:6:7:3 with boxxyerror fillstyle solid 1.0 noborder lc palette notitle", f);
    if (blanks) {
        /* the cells without a value, hatched in grey so that they are told from low values */
        fputs(", \\\n     ", f);
        put_gp_string(f, csv);
        fputs(" using (valid(3) ? NaN : $1):2:4:5:6:7 with boxxyerror lc rgb \"#888888\" fillstyle pattern 4 "
              "noborder title \"no value (a set that failed or did not run)\"", f);
    }
    fputs("\nunset output\n", f);
}

pl_status pl_plot_heatmap(const double *x, int nx, const double *y, int ny, const double *z, const char *zlabel,
                          const pl_plot_options *opt, const char *path, pl_error *err)
{
    pl_plot_options defaults;
    const pl_plot_options *o = opt;
    pl_plot_format fmt;
    pl_status st = plot_begin(&o, &defaults, path, &fmt, err);
    if (st) return st;
    if ((st = check_axis(path, "x", x, nx, o->logx, err)) || (st = check_axis(path, "y", y, ny, o->logy, err)))
        return st;
    if (!z) return pl_fail(err, PL_E_INVALID, "heat map %s: no z values", path);
    if ((double)nx * ny > 1e7)
        return pl_fail(err, PL_E_INVALID, "heat map %s: %d x %d cells (allowed: at most 10^7)", path, nx, ny);
    long cells = (long)nx * ny, blanks = 0;
    for (long k = 0; k < cells; k++) blanks += !isfinite(z[k]);
    if (blanks == cells) return pl_fail(err, PL_E_INVALID, "heat map %s: no cell has a value", path);
    char csv[4096], gp[4096], dir[4096];
    const char *name;
    if ((st = figure_files(path, o, csv, gp, dir, &name, err))) return st;
    double *e = pl_dalloc(2 * ((size_t)nx + (size_t)ny), err);
    if (!e) return PL_E_NOMEM;
    double *xlo = e, *xhi = e + nx, *ylo = e + 2 * nx, *yhi = e + 2 * nx + ny;
    cell_edges(x, nx, o->logx, xlo, xhi);
    cell_edges(y, ny, o->logy, ylo, yhi);
    pl_atomic_file f;
    st = pl_atomic_open(&f, csv, err);
    if (!st) {
        put_plain(f.fp, o->xlabel ? o->xlabel : "x", ",");
        put_plain(f.fp, o->ylabel ? o->ylabel : "y", ",");
        put_plain(f.fp, zlabel ? zlabel : "z", ",x_lo,x_hi,y_lo,y_hi\n");
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++) {
                double v = z[(size_t)j * (size_t)nx + (size_t)i];
                put_exact(f.fp, x[i], ",");
                put_exact(f.fp, y[j], ",");
                if (isfinite(v)) put_exact(f.fp, v, "");
                fputc(',', f.fp);
                put_exact(f.fp, xlo[i], ",");
                put_exact(f.fp, xhi[i], ",");
                put_exact(f.fp, ylo[j], ",");
                put_exact(f.fp, yhi[j], "\n");
            }
        st = pl_atomic_commit(&f, err);
    }
    pl_free(e);
    if (!st) st = pl_atomic_open(&f, gp, err);
    if (!st) {
        write_heatmap_script(f.fp, o, fmt, name, strrchr(csv, '/') ? strrchr(csv, '/') + 1 : csv, zlabel, blanks > 0);
        st = pl_atomic_commit(&f, err);
    }
    if (st) return st;
    return run_script(o, path, dir, csv, gp, err);
}

void pl_bode_mag_phase(const double *re, const double *im, int n, double *mag_db, double *phase_deg)
{
    /* Unwrapped: each step is taken within (-180, 180] deg of the previous valid point. The first
     * point lies in (-270, 90] (a rigid body's -1/(J w^2) reads -180, not +180). An exact 180 deg
     * step (the sign change of an undamped, real response) is ambiguous: it goes to whichever of
     * the two candidates lies in [-180, 0] (the one nearer the first point if both or neither
     * do), so undamped collocated responses stay in [-180, 0]. NaN points (singular
     * frequencies) are skipped. */
    double prev = NAN, first = NAN;
    for (int i = 0; i < n; i++) {
        if (!isfinite(re[i]) || !isfinite(im[i])) {
            mag_db[i] = phase_deg[i] = NAN;
            continue;
        }
        mag_db[i] = 20.0 * log10(hypot(re[i], im[i]));
        double ph = atan2(im[i], re[i]) * 180.0 / PL_PI;
        if (!isfinite(prev)) {
            if (ph > 90.0) ph -= 360.0;
            first = ph;
        } else {
            ph -= 360.0 * round((ph - prev) / 360.0);
            double step = ph - prev;
            if (fabs(fabs(step) - 180.0) < 1e-9) {
                double other = step > 0 ? ph - 360.0 : ph + 360.0;
                int in_ph = ph >= -180.0 - 1e-9 && ph <= 1e-9;
                int in_other = other >= -180.0 - 1e-9 && other <= 1e-9;
                if ((in_other && !in_ph) || (in_other == in_ph && fabs(other - first) < fabs(ph - first)))
                    ph = other;
            }
        }
        phase_deg[i] = prev = ph;
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Figures computed from a model                                                               */
/* ------------------------------------------------------------------------------------------ */

pl_status pl_plot_mode_shapes(const pl_system *s, int count, int points, const pl_plot_options *o,
                              const char *path, pl_error *err)
{
    if (count < 1 || count > 16)
        return pl_fail(err, PL_E_INVALID, "mode shapes: count = %d (allowed: 1 to 16)", count);
    if (points < 2 || points > 100000)
        return pl_fail(err, PL_E_INVALID, "mode shapes: points = %d (allowed: 2 to 100000)", points);
    int ndof = pl_system_ndof(s);
    int want = count + 1; /* the rigid mode comes first */
    if (want > ndof) want = ndof;
    pl_mode_result mr = {0};
    pl_status st = pl_modes(s, want, 1, &mr, err);
    if (st) return st;
    if (!mr.shapes) {
        pl_mode_result_free(&mr);
        return pl_fail(err, PL_E_NUMERIC, "mode shapes: pl_modes returned no eigenvectors");
    }
    double L = pl_system_params(s)->length;
    double *x = pl_dalloc((size_t)points, err);
    double *w = pl_dalloc((size_t)points * (size_t)count, err);
    pl_plot_series *ser = pl_calloc((size_t)count, sizeof *ser);
    char (*labels)[64] = pl_calloc((size_t)count, sizeof *labels);
    if (!x || !w || !ser || !labels) {
        st = pl_fail(err, PL_E_NOMEM, "mode shapes: out of memory");
        goto done;
    }
    for (int j = 0; j < points; j++) x[j] = L * j / (points - 1);
    int ns = 0;
    for (int m = 0; m < mr.count && ns < count; m++) {
        if (mr.omega_rad_s[m] <= 0.0 || (mr.is_electrical && mr.is_electrical[m])) continue;
        const double *q = mr.shapes + (size_t)m * (size_t)ndof;
        double *wm = w + (size_t)ns * (size_t)points, big = 0.0;
        for (int j = 0; j < points; j++) {
            double curv;
            st = pl_system_deflection(s, q, x[j], &wm[j], &curv, err);
            if (st) goto done;
            if (fabs(wm[j]) > fabs(big)) big = wm[j];
        }
        if (big == 0.0) continue; /* a mode without deflection (pure hub rotation) */
        for (int j = 0; j < points; j++) wm[j] /= big;
        snprintf(labels[ns], sizeof labels[ns], "mode %d, %.4g Hz", ns + 1, mr.freq_hz[m]);
        ser[ns] = (pl_plot_series){labels[ns], x, wm, NULL, points, 0};
        ns++;
    }
    if (ns == 0) {
        st = pl_fail(err, PL_E_NUMERIC, "mode shapes: the model has no elastic mode to draw");
        goto done;
    }
    pl_plot_options po;
    if (o) po = *o;
    else pl_plot_options_default(&po);
    if (!po.xlabel) po.xlabel = "position along the beam x (m)";
    if (!po.ylabel) po.ylabel = "deflection w(x), scaled to max |w| = 1";
    if (!po.title) po.title = "Elastic mode shapes of the linearized system at rest";
    if (!po.key) po.key = "below";
    po.has_hline = 1;
    po.hline = 0.0;
    st = pl_plot_xy(ser, ns, &po, path, err);
done:
    pl_free(x);
    pl_free(w);
    pl_free(ser);
    pl_free(labels);
    pl_mode_result_free(&mr);
    return st;
}

/* The lowest eigenvalue of K apart from the rigid rotation's zero (the one nearest 0). */
static pl_status lowest_nonzero(const pl_params *p, pl_model_kind kind, int elements, double *out, pl_error *err)
{
    pl_model_options mo = {.kind = kind, .size = elements, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_status st = pl_system_build(p, &mo, &s, err);
    if (st) return st;
    double *ev = NULL;
    int n = 0;
    st = pl_stiffness_eigenvalues(s, &ev, &n, err);
    pl_system_free(s);
    if (st) return st;
    if (n < 2) {
        pl_free(ev);
        return pl_fail(err, PL_E_NUMERIC, "stability map: only %d stiffness eigenvalue(s)", n);
    }
    int rigid = 0;
    for (int i = 1; i < n; i++)
        if (fabs(ev[i]) < fabs(ev[rigid])) rigid = i;
    double lo = INFINITY;
    for (int i = 0; i < n; i++)
        if (i != rigid && ev[i] < lo) lo = ev[i];
    pl_free(ev);
    *out = lo;
    return PL_OK;
}

pl_status pl_plot_stability_map(const pl_params *p, int elements, double h12_min, double h12_max,
                                int points, const pl_plot_options *o, const char *path, pl_error *err)
{
    if (!(h12_min > 0.0) || !(h12_max > h12_min) || !isfinite(h12_max))
        return pl_fail(err, PL_E_INVALID, "stability map: h12 range [%g, %g] V/m (allowed: 0 < min < max)",
                       h12_min, h12_max);
    if (points < 2 || points > 10000)
        return pl_fail(err, PL_E_INVALID, "stability map: points = %d (allowed: 2 to 10000)", points);
    if (elements < 1 || elements > 1000)
        return pl_fail(err, PL_E_INVALID, "stability map: elements = %d (allowed: 1 to 1000)", elements);
    double *h = pl_dalloc((size_t)points * 3, err);
    if (!h) return PL_E_NOMEM;
    double *full = h + points, *red = h + 2 * points;
    pl_params q = *p;
    pl_status st = PL_OK;
    for (int i = 0; i < points && !st; i++) {
        h[i] = h12_min * pow(h12_max / h12_min, (double)i / (points - 1));
        q.h12 = h[i];
        st = lowest_nonzero(&q, PL_MODEL_FEM_FULL, elements, &full[i], err);
        if (!st) st = lowest_nonzero(&q, PL_MODEL_FEM, elements, &red[i], err);
    }
    if (!st) {
        char lf[64], lr[64], vl[96];
        snprintf(lf, sizeof lf, "full FEM, K (%d element%s)", elements, elements > 1 ? "s" : "");
        snprintf(lr, sizeof lr, "reduced FEM, K_red (%d element%s)", elements, elements > 1 ? "s" : "");
        pl_plot_series ser[2] = {{lf, h, full, NULL, points, 0}, {lr, h, red, NULL, points, 0}};
        pl_plot_options po;
        if (o) po = *o;
        else pl_plot_options_default(&po);
        pl_derived d;
        pl_params_derive(p, &d);
        if (isfinite(d.h12_critical) && d.h12_critical > 0) {
            po.has_vline = 1;
            po.vline = d.h12_critical;
            snprintf(vl, sizeof vl, "critical h_{12} = %.5g V/m", d.h12_critical);
            po.vline_label = vl;
        }
        po.has_hline = 1;
        po.hline = 0.0;
        po.logx = 1;
        if (!po.xlabel) po.xlabel = "piezo coupling h_{12} (V/m)";
        if (!po.ylabel) po.ylabel = "lowest nonzero eigenvalue of K (N/m, as in Tables 2-3)";
        if (!po.title) po.title = "Open-loop stability: stable while the lowest eigenvalue is positive";
        if (!po.key) po.key = "bottom left";
        st = pl_plot_xy(ser, 2, &po, path, err);
    }
    pl_free(h);
    return st;
}
