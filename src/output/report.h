/* Private pieces of `reproduce` (report.c: driver, page, files; report_tables.c: Tables 1-3 and
 * natural frequencies; report_figs.c: Figs. 4-9, stability map, mode shapes; report_study.c: the
 * patch study; report_motion.c: prescribed fast hub motion;
 * report_control.c: the closed-loop chapter). */
#ifndef PL_REPORT_H
#define PL_REPORT_H

#include "plot.h"

#include <stdarg.h>

/* A growing text buffer (pl_malloc); after an allocation failure it stays empty-handed (oom). */
typedef struct pl_sbuf {
    char *s;
    size_t len, cap;
    int oom;
} pl_sbuf;

void pl_sb_printf(pl_sbuf *b, const char *fmt, ...) PL_PRINTF(2, 3);
void pl_sb_vprintf(pl_sbuf *b, const char *fmt, va_list ap);
void pl_sb_html(pl_sbuf *b, const char *text);              /* escaped for HTML */
void pl_sb_json_number(pl_sbuf *b, double v);               /* %.17g, null if not finite */
void pl_sb_json_array(pl_sbuf *b, const double *v, int n);
void pl_sb_free(pl_sbuf *b);

typedef struct pl_report {
    const pl_params *p;
    pl_derived d;
    const pl_report_options *o;
    int quick;
    int is_table1;     /* the parameters are Table 1's (h12 aside): the paper's values apply */
    char dir[3840];
    pl_sbuf html, json; /* the page and summary.json, appended artefact by artefact */
    int plot_failed;   /* gnuplot missing or failing: data and scripts kept, error at the end */
    pl_error plot_err;
} pl_report;

double pl_report_clock(void);
void pl_report_path(const pl_report *r, const char *name, char *buf, size_t len);
/* Reports one artefact (name and what it is) with the time since t0 to the progress callback. */
void pl_report_done(pl_report *r, const char *artefact, double t0);
pl_status pl_report_write_text(pl_report *r, const char *name, const pl_sbuf *text, pl_error *err);
void pl_report_options_plot(const pl_report *r, pl_plot_options *po);
pl_status pl_report_figure_status(pl_report *r, const char *name, pl_status st, const pl_error *perr,
                                  pl_error *err);
void pl_report_html_figure(pl_report *r, const char *name, const char *caption, int width, int height);

/* The rows (t in s, w(L) in m) of a simulation, at most cap of them; t and tip are one
 * allocation (t, then tip at t + cap). */
typedef struct pl_tip_rows {
    double *t, *tip;
    int n, cap;
} pl_tip_rows;
/* Room for every output row of a run of so (t_end / dt_out + 2); PL_E_NOMEM. Freed by pl_free(t). */
pl_status pl_tip_rows_alloc(pl_tip_rows *r, const pl_sim_options *so, pl_error *err);
/* A pl_simulate row callback (user: a pl_tip_rows): keeps (t, w(L)) while there is room. */
int pl_report_keep_tip(const pl_sim_row *row, void *user);

/* The artefacts, in page order. Each appends its HTML and its summary.json members. */
pl_status pl_report_table1(pl_report *r, pl_error *err);
pl_status pl_report_tables23(pl_report *r, pl_error *err);
pl_status pl_report_fig45(pl_report *r, pl_error *err);
pl_status pl_report_bode(pl_report *r, pl_error *err);
pl_status pl_report_frequencies(pl_report *r, pl_error *err);
pl_status pl_report_stability(pl_report *r, pl_error *err);
pl_status pl_report_shapes(pl_report *r, pl_error *err);
pl_status pl_report_patch_study(pl_report *r, pl_error *err); /* report_study.c */
/* Fast prescribed hub motion, stiffening on and off (report_motion.c). */
pl_status pl_report_motion(pl_report *r, pl_error *err);
pl_status pl_report_closed_loop(pl_report *r, pl_error *err); /* report_control.c */

#endif
