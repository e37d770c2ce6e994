/* `piezolink reproduce`: the paper's tables and figures regenerated into one folder, with an
 * HTML page (index.html), the data behind every figure (CSV), a gnuplot script per figure and
 * summary.json. The numbers come from the public solvers (pl_stiffness_eigenvalues, pl_simulate,
 * pl_freqresp, pl_pde_*, pl_modes); this file only arranges, compares and writes them. */
#define _POSIX_C_SOURCE 200809L
#include "report.h"
#include "outfile.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

void pl_report_options_default(pl_report_options *o)
{
    memset(o, 0, sizeof *o);
    o->out_dir = "report";
}

/* ------------------------------------------------------------------------------------------ */
/* Growing text buffers                                                                        */
/* ------------------------------------------------------------------------------------------ */

void pl_sb_vprintf(pl_sbuf *b, const char *fmt, va_list ap)
{
    if (b->oom) return;
    va_list aq;
    va_copy(aq, ap);
    int need = vsnprintf(NULL, 0, fmt, aq);
    va_end(aq);
    if (need < 0) return;
    if (b->len + (size_t)need + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->len + (size_t)need + 1) cap *= 2;
        char *s = pl_malloc(cap);
        if (!s) {
            b->oom = 1;
            return;
        }
        if (b->s) memcpy(s, b->s, b->len + 1);
        pl_free(b->s);
        b->s = s;
        b->cap = cap;
    }
    vsnprintf(b->s + b->len, (size_t)need + 1, fmt, ap);
    b->len += (size_t)need;
}

void pl_sb_printf(pl_sbuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pl_sb_vprintf(b, fmt, ap);
    va_end(ap);
}

void pl_sb_html(pl_sbuf *b, const char *text)
{
    for (const char *c = text ? text : ""; *c; c++) {
        switch (*c) {
        case '<': pl_sb_printf(b, "&lt;"); break;
        case '>': pl_sb_printf(b, "&gt;"); break;
        case '&': pl_sb_printf(b, "&amp;"); break;
        case '"': pl_sb_printf(b, "&quot;"); break;
        default: pl_sb_printf(b, "%c", *c);
        }
    }
}

void pl_sb_json_number(pl_sbuf *b, double v)
{
    if (isfinite(v)) pl_sb_printf(b, "%.17g", v);
    else pl_sb_printf(b, "null");
}

void pl_sb_json_array(pl_sbuf *b, const double *v, int n)
{
    pl_sb_printf(b, "[");
    for (int i = 0; i < n; i++) {
        if (i) pl_sb_printf(b, ", ");
        pl_sb_json_number(b, v[i]);
    }
    pl_sb_printf(b, "]");
}

void pl_sb_free(pl_sbuf *b)
{
    pl_free(b->s);
    memset(b, 0, sizeof *b);
}

/* ------------------------------------------------------------------------------------------ */
/* Files, progress, figures                                                                    */
/* ------------------------------------------------------------------------------------------ */

double pl_report_clock(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void pl_report_path(const pl_report *r, const char *name, char *buf, size_t len)
{
    snprintf(buf, len, "%s/%s", r->dir, name);
}

void pl_report_done(pl_report *r, const char *artefact, double t0)
{
    if (r->o->progress) r->o->progress(artefact, pl_report_clock() - t0, r->o->progress_user);
}

pl_status pl_report_write_text(pl_report *r, const char *name, const pl_sbuf *text, pl_error *err)
{
    if (text->oom) return pl_fail(err, PL_E_NOMEM, "report: out of memory writing %s", name);
    char path[4400];
    pl_report_path(r, name, path, sizeof path);
    pl_atomic_file f;
    pl_status st = pl_atomic_open(&f, path, err);
    if (st) return st;
    if (text->len) fwrite(text->s, 1, text->len, f.fp);
    return pl_atomic_commit(&f, err);
}

void pl_report_options_plot(const pl_report *r, pl_plot_options *po)
{
    pl_plot_options_default(po);
    po->gnuplot = r->o->gnuplot;
}

/* A figure's result: PL_OK, a gnuplot problem (remembered; the data and script are kept and the
 * page says so), or a real failure. */
pl_status pl_report_figure_status(pl_report *r, const char *name, pl_status st, const pl_error *perr,
                                  pl_error *err)
{
    if (st == PL_OK) return PL_OK;
    if (st != PL_E_EXTERNAL) return pl_fail(err, st, "%s", perr->message);
    if (!r->plot_failed) r->plot_err = *perr;
    r->plot_failed = 1;
    /* An image of an earlier run would no longer match the data beside it. */
    char png[4400];
    pl_report_path(r, name, png, sizeof png);
    unlink(png);
    return PL_OK;
}

/* The HTML block of one figure: the image (when gnuplot drew it), the caption and its files. */
void pl_report_html_figure(pl_report *r, const char *name, const char *caption, int width, int height)
{
    char png[4400], csv[300], gp[300];
    pl_report_path(r, name, png, sizeof png);
    pl_plot_sibling(name, ".csv", csv, sizeof csv);
    pl_plot_sibling(name, ".gp", gp, sizeof gp);
    struct stat st;
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<figure>\n");
    if (stat(png, &st) == 0) {
        pl_sb_printf(h, "<img src=\"%s\" width=\"%d\" height=\"%d\" alt=\"", name, width, height);
        pl_sb_html(h, caption);
        pl_sb_printf(h, "\"/>\n");
    } else {
        pl_sb_printf(h, "<p class=\"missing\">Figure not drawn (gnuplot failed or is missing). Its data and script "
                        "are here: run <code>gnuplot %s</code> in this folder.</p>\n", gp);
    }
    pl_sb_printf(h, "<figcaption>");
    pl_sb_html(h, caption);
    pl_sb_printf(h, " <span class=\"files\">Data: <a href=\"%s\">%s</a>, script: <a href=\"%s\">%s</a>.</span></figcaption>\n</figure>\n",
                 csv, csv, gp, gp);
}

/* ------------------------------------------------------------------------------------------ */
/* The output folder                                                                           */
/* ------------------------------------------------------------------------------------------ */

/* Checks, before anything is written, that dir is (or can be made) a writable folder: a probe
 * file is created and removed. A folder made here is removed again if the probe fails. */
static pl_status prepare_dir(const char *dir, pl_error *err)
{
    struct stat st;
    int made = 0;
    if (stat(dir, &st) == 0) {
        if (!S_ISDIR(st.st_mode))
            return pl_fail(err, PL_E_IO, "output folder %s: exists and is not a folder (allowed: a writable folder)", dir);
    } else {
        if (errno != ENOENT && errno != ENOTDIR)
            return pl_fail(err, PL_E_IO, "output folder %s: %s (allowed: a writable folder)", dir, strerror(errno));
        if (mkdir(dir, 0777) != 0)
            return pl_fail(err, PL_E_IO, "output folder %s: cannot create it: %s (allowed: a writable folder)", dir,
                           strerror(errno));
        made = 1;
    }
    char probe[4400];
    snprintf(probe, sizeof probe, "%s/.piezolink-probeXXXXXX", dir);
    int fd = mkstemp(probe);
    if (fd < 0) {
        int e = errno;
        if (made) rmdir(dir);
        return pl_fail(err, PL_E_IO, "output folder %s: not writable: %s (allowed: a writable folder)", dir, strerror(e));
    }
    close(fd);
    unlink(probe);
    return PL_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* The page                                                                                    */
/* ------------------------------------------------------------------------------------------ */

static void html_head(pl_report *r)
{
    pl_sbuf *h = &r->html;
    pl_sb_printf(h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n"
        "<title>piezolink: the smart materials robot paper, reproduced</title>\n<style>\n"
        "body { font-family: sans-serif; max-width: 1060px; margin: 2em auto; padding: 0 1em; line-height: 1.45; color: #222; }\n"
        "h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }\n"
        "table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }\n"
        "th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }\n"
        "th { background: #f2f2f2; } td.l, th.l { text-align: left; }\n"
        "td.ok { color: #1a7f37; } td.bad { color: #b42318; font-weight: bold; }\n"
        "figure { margin: 1.5em 0; } img { max-width: 100%%; height: auto; border: 1px solid #ddd; }\n"
        "figcaption { font-size: 0.92em; color: #444; } .files { color: #666; }\n"
        ".missing { background: #fff4e5; padding: 0.5em; } code { background: #f5f5f5; padding: 0 0.2em; }\n"
        ".note { font-size: 0.9em; color: #444; }\n"
        "</style>\n</head>\n<body>\n");
    pl_sb_printf(h, "<h1>Dynamic modeling of a smart materials robot, reproduced by piezolink %s</h1>\n", pl_version());
    pl_sb_printf(h, "<p>Every table and figure of Ge, Lee and Gong, <i>Dynamic Modeling of a Smart Materials Robot</i>, "
                    "regenerated from the models of piezolink, beside the paper's printed values, with the paper's "
                    "slips explained (errata). Beyond the paper: the exact natural frequencies of the linearized PDE, the "
                    "convergence of the finite models to them, and the stability map. Parameters: ");
    pl_sb_html(h, r->o->config_label ? r->o->config_label : "the built-in Table 1 robot");
    pl_sb_printf(h, ". Grids: %s.</p>\n", r->quick ? "<b>quick</b> (coarse; for a publishable report run without --quick)"
                                                 : "full resolution");
    pl_sb_printf(h, "<p>Contents: <a href=\"#table1\">Table 1</a>, <a href=\"#tables23\">Tables 2 and 3</a>, "
                    "<a href=\"#fig4\">Fig. 4</a>, <a href=\"#fig5\">Fig. 5</a>, <a href=\"#fig6\">Figs. 6-9</a>, "
                    "<a href=\"#freq\">natural frequencies</a>, <a href=\"#conv\">convergence</a>, "
                    "<a href=\"#stab\">stability map</a>, <a href=\"#shapes\">mode shapes</a>, "
                    "<a href=\"#control\">closed loop</a>, "
                    "<a href=\"#errata\">errata</a>, <a href=\"#files\">files</a>.</p>\n");
}

static void html_errata(pl_report *r)
{
    pl_sbuf *h = &r->html;
    pl_sb_printf(h,
        "<h2 id=\"errata\">Errata: where the paper and piezolink part ways</h2>\n<ul>\n"
        "<li>Table 3 (and Table 2), h<sub>12</sub> = 10<sup>12</sup> V/m: printed -261.119. For one element the Schur "
        "complement K<sup>M</sup> - K<sup>CT</sup> K<sup>E-1</sup> K<sup>C</sup> is exactly (c<sub>L</sub> - "
        "h<sub>L</sub><sup>2</sup>/&beta;<sub>L</sub>) P<sup>M</sup>, so its eigenvalues are EI* (8 &#8723; &#8730;52) "
        "in closed form (L = 1 m): -261.198&#8230; and -5036.29. The printed value is a slip; every other entry agrees "
        "to the printed digits.</li>\n"
        "<li>Table 2, h<sub>12</sub> = 10<sup>12</sup> V/m: -5035.97 is the computed -5035.9786&#8230; truncated, not "
        "rounded.</li>\n"
        "<li>Eqs. (86)/(90): the potential energy is printed with dots (q-dot); it depends on q. The coupling term of "
        "eq. (90) carries no factor 1/2 (that is what reproduces Tables 2 and 3).</li>\n"
        "<li>Eq. (32): the tip moment condition reads (c<sub>L</sub> - h<sub>L</sub><sup>2</sup>/&beta;<sub>L</sub>) "
        "w''(L) = -(h<sub>L</sub> b/&beta;<sub>L</sub>) V(L); the printed + is a slip.</li>\n"
        "<li>Eq. (45), third row, and eq. (40): -C<sub>4</sub> sinh v and &#936;''''(L) are slips (+C<sub>4</sub> "
        "sinh v, &#936;'''(L)); eq. (64) is wrong with a tip mass (normalized with eq. (61) instead).</li>\n"
        "<li>Eq. (56) gives the clamped-base frequencies (2.648, 16.60, 46.47 Hz for Table 1), not those of the hub-beam "
        "system (see the natural frequencies below).</li>\n"
        "<li>Figs. 6-9: the full FEM's electrical resonances fall at about 4.6&#183;10<sup>9</sup>-1.7&#183;10<sup>10</sup> "
        "Hz, where the text places them at 10<sup>10</sup>-10<sup>12</sup> (the paper's axis is probably in rad/s); the "
        "&#8220;-100 dB&#8221; quoted for the voltage responses is about -190 to -200 dB from Table 1.</li>\n"
        "<li>The paper's FEM integrates the magnetic field within each element (eq. 81), eq. (9) from the root; "
        "piezolink uses the paper's version here (the other is <code>--magnetic root</code>).</li>\n"
        "</ul>\n<p class=\"note\">The full list, with the reasoning, is in docs/errata.md of the piezolink "
        "sources.</p>\n");
}

static void html_files(pl_report *r)
{
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"files\">Files</h2>\n<p>Every number behind every figure is in the CSV of the same name; "
                    "each figure's gnuplot script (<code>.gp</code>) redraws it (edit and run <code>gnuplot NAME.gp</code> "
                    "here). Tables: <a href=\"table1.csv\">table1.csv</a>, <a href=\"tables23.csv\">tables23.csv</a>, "
                    "<a href=\"fig45_peaks.csv\">fig45_peaks.csv</a>, <a href=\"frequencies.csv\">frequencies.csv</a>. "
                    "Machine-readable summary: <a href=\"summary.json\">summary.json</a>. Parameters used: "
                    "<a href=\"parameters.ini\">parameters.ini</a> (<code>piezolink reproduce -c parameters.ini</code> "
                    "regenerates this report).</p>\n");
    pl_sb_printf(h, "<p class=\"note\">Generated by piezolink %s (<code>piezolink reproduce%s</code>).</p>\n</body>\n</html>\n",
                 pl_version(), r->quick ? " --quick" : "");
}

pl_status pl_reproduce(const pl_params *p, const pl_report_options *opt, pl_error *err)
{
    pl_report_options defaults;
    pl_report_options_default(&defaults);
    const pl_report_options *o = opt ? opt : &defaults;
    pl_status st = pl_params_validate(p, err);
    if (st) return st;
    const char *dir = o->out_dir && *o->out_dir ? o->out_dir : "report";
    if (strlen(dir) > 3800) return pl_fail(err, PL_E_INVALID, "output folder name too long (allowed: < 3800 characters)");
    st = prepare_dir(dir, err);
    if (st) return st;

    pl_report r;
    memset(&r, 0, sizeof r);
    r.p = p;
    r.o = o;
    r.quick = o->quick;
    pl_params_derive(p, &r.d);
    snprintf(r.dir, sizeof r.dir, "%s", dir);
    pl_params t1;
    pl_params_default(&t1);
    t1.h12 = p->h12;
    r.is_table1 = !memcmp(&t1, p, sizeof t1);
    p = NULL; /* from here on r.p */

    html_head(&r);
    pl_sb_printf(&r.json, "{\n  \"piezolink_version\": \"%s\",\n  \"quick\": %s", pl_version(), r.quick ? "true" : "false");

    typedef pl_status (*artefact_fn)(pl_report *, pl_error *);
    static const artefact_fn steps[] = {pl_report_table1, pl_report_tables23, pl_report_fig45, pl_report_bode,
                                        pl_report_frequencies, pl_report_stability, pl_report_shapes,
                                        pl_report_patch_study, pl_report_motion,
                                        pl_report_closed_loop};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0] && !st; i++) st = steps[i](&r, err);

    if (!st) {
        html_errata(&r);
        html_files(&r);
        pl_sb_printf(&r.json, ",\n  \"figures_drawn\": %s\n}\n", r.plot_failed ? "false" : "true");
        double t0 = pl_report_clock();
        st = pl_report_write_text(&r, "summary.json", &r.json, err);
        if (!st) pl_report_done(&r, "summary.json", t0);
        t0 = pl_report_clock();
        if (!st) st = pl_report_write_text(&r, "index.html", &r.html, err);
        if (!st) pl_report_done(&r, "index.html", t0);
    }
    pl_sb_free(&r.html);
    pl_sb_free(&r.json);
    if (!st && r.plot_failed) return pl_fail(err, PL_E_EXTERNAL, "%s", r.plot_err.message);
    return st;
}

pl_status pl_tip_rows_alloc(pl_tip_rows *r, const pl_sim_options *so, pl_error *err)
{
    r->n = 0;
    r->cap = (int)(so->t_end / so->dt_out + 0.5) + 2;
    r->t = pl_dalloc((size_t)r->cap * 2, err);
    if (!r->t) return PL_E_NOMEM;
    r->tip = r->t + r->cap;
    return PL_OK;
}

int pl_report_keep_tip(const pl_sim_row *row, void *user)
{
    pl_tip_rows *r = user;
    if (r->n < r->cap) {
        r->t[r->n] = row->t;
        r->tip[r->n] = row->y[PL_OUT_TIP];
        r->n++;
    }
    return 0;
}
