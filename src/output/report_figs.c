/* `reproduce`: Figs. 4-5 (tip deflection after the paper's torque pulse, pl_simulate), Figs. 6-9
 * (frequency responses, pl_freqresp and the exact pl_pde_freqresp, over the paper's range and in
 * the control range on a pole-refined grid), the stability map and the mode shapes. */
#define _POSIX_C_SOURCE 200809L
#include "report.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------ */
/* Figs. 4 and 5                                                                               */
/* ------------------------------------------------------------------------------------------ */

#define TORQUE_SPEC "pulse:0.1,0.1" /* the paper's scenario: 0.1 N m on the hub for 0.1 s */

typedef struct sim_curve {
    pl_model_kind kind;
    int size;
    pl_tip_rows rows; /* (t, w(L)) */
    pl_sim_stats stats;
    char label[48];
} sim_curve;

static pl_status run_curve(const pl_report *r, const pl_sim_options *so, const pl_signal *torque, sim_curve *c,
                           pl_error *err)
{
    pl_model_options mo = {.kind = c->kind, .size = c->size, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_status st = pl_system_build(r->p, &mo, &s, err);
    if (st) return st;
    const pl_signal *in[PL_MAX_PATCHES + 2] = {torque};
    pl_sim_options o = *so;
    o.inputs = in;
    if ((st = pl_tip_rows_alloc(&c->rows, so, err))) {
        pl_system_free(s);
        return st;
    }
    st = pl_simulate(s, &o, pl_report_keep_tip, &c->rows, &c->stats, err);
    pl_system_free(s);
    if (st) return st;
    const char *what = c->kind == PL_MODEL_AMM ? "AMM" : c->kind == PL_MODEL_FEM ? "FEM reduced" : "FEM full";
    const char *unit = c->kind == PL_MODEL_AMM ? "mode" : "element";
    snprintf(c->label, sizeof c->label, "%s, %d %s%s", what, c->size, unit, c->size > 1 ? "s" : "");
    return PL_OK;
}

static const char *kkey(pl_model_kind k)
{
    return k == PL_MODEL_AMM ? "amm" : k == PL_MODEL_FEM ? "fem" : "fem-full";
}

static void peaks_json(pl_sbuf *j, const char *name, sim_curve *const *c, int n)
{
    pl_sb_printf(j, ",\n  \"%s\": [", name);
    for (int i = 0; i < n; i++) {
        pl_sb_printf(j, "%s\n    {\"model\": \"%s\", \"size\": %d, \"peak_tip_m\": ", i ? "," : "", kkey(c[i]->kind), c[i]->size);
        pl_sb_json_number(j, c[i]->stats.peak_tip);
        pl_sb_printf(j, ", \"peak_tip_time_s\": ");
        pl_sb_json_number(j, c[i]->stats.peak_tip_time);
        pl_sb_printf(j, ", \"first_extremum_tip_m\": ");
        pl_sb_json_number(j, c[i]->stats.first_extremum_tip);
        pl_sb_printf(j, ", \"first_extremum_time_s\": ");
        pl_sb_json_number(j, c[i]->stats.first_extremum_time);
        pl_sb_printf(j, ", \"steps\": %ld}", c[i]->stats.steps);
    }
    pl_sb_printf(j, "\n  ]");
}

static void peaks_html(pl_sbuf *h, sim_curve *const *c, int n)
{
    pl_sb_printf(h, "<table>\n<tr><th class=\"l\">model</th><th>first extremum of w(L) (m)</th><th>at t (s)</th>"
                    "<th>largest |w(L)| over the run (m)</th><th>at t (s)</th><th>integrator steps</th></tr>\n");
    for (int i = 0; i < n; i++)
        pl_sb_printf(h, "<tr><td class=\"l\">%s</td><td>%.6g</td><td>%.4f</td><td>%.6g</td><td>%.4f</td><td>%ld</td></tr>\n",
                     c[i]->label, c[i]->stats.first_extremum_tip, c[i]->stats.first_extremum_time, c[i]->stats.peak_tip,
                     c[i]->stats.peak_tip_time, c[i]->stats.steps);
    pl_sb_printf(h, "</table>\n");
}

static pl_status sim_figure(pl_report *r, const char *name, const char *title, sim_curve *const *c, int n, pl_error *err)
{
    pl_plot_series ser[8];
    for (int i = 0; i < n; i++)
        ser[i] = (pl_plot_series){c[i]->label, c[i]->rows.t, c[i]->rows.tip, NULL, c[i]->rows.n, 0};
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    po.title = title;
    po.xlabel = "time t (s)";
    po.ylabel = "tip deflection w(L, t) (m)";
    po.has_hline = 1;
    po.hline = 0.0;
    po.key = "below";
    char path[4400];
    pl_report_path(r, name, path, sizeof path);
    pl_error perr = {0};
    pl_status st = pl_report_figure_status(r, name, pl_plot_xy(ser, n, &po, path, &perr), &perr, err);
    if (st) return st;
    /* The same curves around the first extremum, where the models differ most visibly. */
    char zname[64], ztitle[200];
    pl_plot_sibling(name, "_zoom.png", zname, sizeof zname);
    snprintf(ztitle, sizeof ztitle, "%s, first swing", title);
    po.title = ztitle;
    po.xmin = 0.0;
    po.xmax = 0.3;
    pl_report_path(r, zname, path, sizeof path);
    return pl_report_figure_status(r, zname, pl_plot_xy(ser, n, &po, path, &perr), &perr, err);
}

pl_status pl_report_fig45(pl_report *r, pl_error *err)
{
    pl_sim_options so;
    pl_sim_options_default(&so); /* 2 s, 1 ms rows, rtol 1e-8, atol 1e-10, ESDIRK */
    if (r->quick) {
        so.dt_out = 2e-3;
        so.rtol = 1e-6;
        so.atol = 1e-8;
    }
    pl_signal *torque = NULL;
    pl_status st = pl_signal_parse(TORQUE_SPEC, &torque, err);
    if (st) return st;
    enum { NC = 9 };
    static const pl_model_kind kinds[NC] = {PL_MODEL_AMM, PL_MODEL_AMM, PL_MODEL_AMM, PL_MODEL_AMM, PL_MODEL_FEM,
                                            PL_MODEL_FEM, PL_MODEL_FEM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    static const int sizes[NC] = {1, 2, 3, 4, 1, 2, 4, 8, 8};
    sim_curve cur[NC];
    memset(cur, 0, sizeof cur);
    for (int i = 0; i < NC; i++) {
        cur[i].kind = kinds[i];
        cur[i].size = sizes[i];
    }
    double t0 = pl_report_clock();
    for (int i = 0; i < 4 && !st; i++) st = run_curve(r, &so, torque, &cur[i], err);
    sim_curve *fig4[4] = {&cur[0], &cur[1], &cur[2], &cur[3]};
    if (!st) st = sim_figure(r, "fig4.png", "Fig. 4: tip deflection, AMM with 1 to 4 modes (0.1 N m for 0.1 s)", fig4, 4, err);
    if (!st) pl_report_done(r, "fig4.png (AMM with 1, 2, 3, 4 modes)", t0);
    t0 = pl_report_clock();
    for (int i = 4; i < NC && !st; i++) st = run_curve(r, &so, torque, &cur[i], err);
    sim_curve *fig5[6] = {&cur[3], &cur[4], &cur[5], &cur[6], &cur[7], &cur[8]};
    if (!st) st = sim_figure(r, "fig5.png", "Fig. 5: tip deflection, AMM against the FEM (0.1 N m for 0.1 s)", fig5, 6, err);
    if (!st) pl_report_done(r, "fig5.png (AMM against reduced FEM 1, 2, 4, 8 and full FEM 8)", t0);

    if (!st) {
        pl_sbuf csv = {0};
        pl_sb_printf(&csv, "figure,model,size,first_extremum_tip_m,first_extremum_time_s,peak_tip_m,peak_tip_time_s,steps\n");
        for (int f = 0; f < 2; f++)
            for (int i = 0; i < (f ? 6 : 4); i++) {
                const sim_curve *c = f ? fig5[i] : fig4[i];
                pl_sb_printf(&csv, "%d,%s,%d,%.17g,%.17g,%.17g,%.17g,%ld\n", f + 4, kkey(c->kind), c->size,
                             c->stats.first_extremum_tip, c->stats.first_extremum_time, c->stats.peak_tip,
                             c->stats.peak_tip_time, c->stats.steps);
            }
        st = pl_report_write_text(r, "fig45_peaks.csv", &csv, err);
        pl_sb_free(&csv);
    }
    if (!st) {
        pl_sbuf *h = &r->html;
        pl_sb_printf(h, "<h2 id=\"fig4\">Fig. 4: tip deflection with different numbers of assumed modes</h2>\n");
        pl_sb_printf(h, "<p>No voltage; a torque of 0.1 N m on the hub for 0.1 s, from rest; the nonlinear equations "
                        "of motion (eq. 76) integrated by ARKODE (L-stable 4th-order ESDIRK, rtol %g, atol %g), rows every %g s over %g s.</p>\n",
                     so.rtol, so.atol, so.dt_out, so.t_end);
        pl_report_html_figure(r, "fig4.png", "Fig. 4: tip deflection w(L, t) of the AMM with 1, 2, 3 and 4 modes. The "
                                             "responses close up as modes are added (the paper's observation).", 1000, 700);
        pl_report_html_figure(r, "fig4_zoom.png", "Fig. 4, the first swing (t up to 0.3 s).", 1000, 700);
        peaks_html(h, fig4, 4);
        pl_sb_printf(h, "<h2 id=\"fig5\">Fig. 5: AMM against the FEM</h2>\n");
        pl_report_html_figure(r, "fig5.png", "Fig. 5: tip deflection of the AMM (4 modes) against the reduced FEM with 1, "
                                             "2, 4 and 8 elements and the full FEM with 8 elements; the FEM approaches "
                                             "the AMM as elements are added, and the full and reduced FEM coincide "
                                             "(the electrical dynamics are negligible).", 1000, 700);
        pl_report_html_figure(r, "fig5_zoom.png", "Fig. 5, the first swing (t up to 0.3 s).", 1000, 700);
        peaks_html(h, fig5, 6);
        pl_sb_printf(h, "<p class=\"note\">The undamped response has recurring, nearly equal extrema, so the largest "
                        "deflection over 2 s can jump from one to another between models; the first extremum is the "
                        "stable quantity to compare. Table: <a href=\"fig45_peaks.csv\">fig45_peaks.csv</a>. "
                        "<code>piezolink simulate --model M --modes N|--elements N --summary</code> prints each row.</p>\n");
        pl_sbuf *j = &r->json;
        pl_sb_printf(j, ",\n  \"simulation\": {\"torque\": \"%s\", \"t_end\": %.17g, \"dt_out\": %.17g, \"rtol\": %.17g, "
                        "\"atol\": %.17g, \"method\": \"bdf\"}", TORQUE_SPEC, so.t_end, so.dt_out, so.rtol, so.atol);
        peaks_json(j, "fig4", fig4, 4);
        peaks_json(j, "fig5", fig5, 6);
    }
    for (int i = 0; i < NC; i++) pl_free(cur[i].rows.t);
    pl_signal_free(torque);
    return st;
}

/* ------------------------------------------------------------------------------------------ */
/* Figs. 6-9                                                                                   */
/* ------------------------------------------------------------------------------------------ */

#define BODE_MODES 8
#define BODE_ELEMENTS 8
#define CONTROL_FMIN 0.1   /* Hz: the control-range views of the same responses */
#define CONTROL_FMAX 200.0 /* Hz: past the fifth elastic mode (about 150 Hz) */

typedef struct bode_fig {
    const char *name, *title, *ylabel, *what;
    int input, output;
} bode_fig;

/* The control-range view of one figure (FIG_control.png): CONTROL_FMIN to CONTROL_FMAX on a log
 * grid refined around each model's exact poles and zeros of the channel (pl_grid_refined; the
 * PDE's around its natural frequencies), so that the undamped peaks are drawn where they are,
 * with the phase unwrapped (pl_bode_mag_phase). */
static pl_status control_view(pl_report *r, pl_system *const sys[3], const bode_fig *fg, char label[4][48],
                              char *name, size_t name_len, pl_error *err)
{
    const pl_params *p = r->p;
    int nbase = r->quick ? 60 : 200;
    double *f[4] = {NULL, NULL, NULL, NULL}, *mag[4] = {NULL, NULL, NULL, NULL};
    int n[4] = {0, 0, 0, 0};
    pl_status st = PL_OK;
    double om[32], hz[32];
    int nh = 0;
    if ((st = pl_pde_frequencies(p, 32, om, err)) != PL_OK) return st;
    for (int k = 1; k < 32; k++)
        if (om[k] > 0.0) hz[nh++] = om[k] / (2 * PL_PI);
    st = pl_grid_refined_at(CONTROL_FMIN, CONTROL_FMAX, nbase, hz, nh, &f[0], &n[0], err);
    for (int c = 1; c < 4 && !st; c++)
        st = pl_grid_refined(sys[c - 1], CONTROL_FMIN, CONTROL_FMAX, nbase, fg->input, fg->output, &f[c], &n[c], err);
    for (int c = 0; c < 4 && !st; c++) {
        size_t m = (size_t)n[c];
        mag[c] = pl_dalloc(4 * m, err);
        if (!mag[c]) {
            st = PL_E_NOMEM;
            break;
        }
        double *ph = mag[c] + m, *re = ph + m, *im = re + m;
        st = c == 0 ? pl_pde_freqresp(p, fg->input, fg->output, 0, f[0], n[0], re, im, NULL, err)
                    : pl_freqresp(sys[c - 1], fg->input, fg->output, f[c], n[c], re, im, NULL, err);
        if (!st) pl_bode_mag_phase(re, im, n[c], mag[c], ph);
    }
    if (!st) {
        pl_plot_series ser[4];
        for (int c = 0; c < 4; c++)
            ser[c] = (pl_plot_series){c == 0 ? "exact PDE" : label[c], f[c], mag[c], mag[c] + n[c], n[c], 0};
        char title[160];
        snprintf(title, sizeof title, "%s, control range %g-%g Hz", fg->title, CONTROL_FMIN, CONTROL_FMAX);
        pl_plot_options po;
        pl_report_options_plot(r, &po);
        po.title = title;
        po.ylabel = fg->ylabel;
        po.xlabel = "frequency f (Hz)";
        po.height = 800;
        po.key = "bottom left";
        snprintf(name, name_len, "%.*s_control.png", (int)(strlen(fg->name) - 4), fg->name);
        char path[4400];
        pl_report_path(r, name, path, sizeof path);
        pl_error perr = {0};
        st = pl_report_figure_status(r, name, pl_plot_bode(ser, 4, &po, path, &perr), &perr, err);
    }
    for (int c = 0; c < 4; c++) {
        pl_free(f[c]);
        pl_free(mag[c]);
    }
    return st;
}

pl_status pl_report_bode(pl_report *r, pl_error *err)
{
    const pl_params *p = r->p;
    /* Log-spaced in three bands, denser where the resonances are: the mechanical modes
     * (0.1 Hz - 1 kHz), the quiet middle, and the full FEM's electrical modes (1e9 - 1e13 Hz). */
    static const double band_edge[4] = {0.1, 1e3, 1e9, 1e13};
    int band_n[3] = {500, 150, 350};
    if (r->quick) {
        band_n[0] = 100;
        band_n[1] = 30;
        band_n[2] = 70;
    }
    int nf = band_n[0] + band_n[1] + band_n[2];
    double fmin = band_edge[0], fmax = band_edge[3];
    /* The exact PDE where its solution is resolved: b L <= 200, b^4 = rho_L w^2 / |EI*|. */
    double ei = fabs(r->d.EI_eff);
    double pde_fmax = ei > 0 ? (200.0 / p->length) * (200.0 / p->length) * sqrt(ei / r->d.rho_L) / (2 * PL_PI) : 0.0;
    static const pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM_FULL, PL_MODEL_FEM};
    pl_system *sys[3] = {NULL, NULL, NULL};
    double *buf = pl_dalloc((size_t)nf * 21, err);
    if (!buf) return PL_E_NOMEM;
    double *f = buf, *re = f + nf, *im = re + nf, *mag = im + nf, *ph = mag + 4 * nf; /* 4 curves */
    for (int b = 0, i = 0; b < 3; b++)
        for (int k = 0; k < band_n[b]; k++, i++) /* each band excludes its lower edge but the first */
            f[i] = band_edge[b] * pow(band_edge[b + 1] / band_edge[b], b == 0 ? (double)k / (band_n[b] - 1)
                                                                               : (double)(k + 1) / band_n[b]);
    pl_status st = PL_OK;
    for (int m = 0; m < 3 && !st; m++) {
        pl_model_options mo = {.kind = kinds[m], .size = kinds[m] == PL_MODEL_AMM ? BODE_MODES : BODE_ELEMENTS,
                               .magnetic = PL_MAGNETIC_ELEMENT};
        st = pl_system_build(p, &mo, &sys[m], err);
    }
    /* the control-range views with the report's damping (the same systems when undamped) */
    const pl_damping *dmp = &r->o->damping;
    int damped = dmp->alpha != 0.0 || dmp->beta != 0.0 || dmp->zeta != 0.0 || dmp->n_modes != 0 ||
                 dmp->loss_factor != 0.0 || dmp->n_zeta_list != 0;
    pl_system *csys[3] = {sys[0], sys[1], sys[2]}, *dsys[3] = {NULL, NULL, NULL};
    for (int m = 0; m < 3 && !st && damped; m++) {
        pl_model_options mo = {.kind = kinds[m], .size = kinds[m] == PL_MODEL_AMM ? BODE_MODES : BODE_ELEMENTS,
                               .magnetic = PL_MAGNETIC_ELEMENT, .damping = *dmp};
        pl_error be = {0};
        st = pl_system_build(p, &mo, &dsys[m], &be);
        if (st) pl_fail(err, st, "control-range views with the report's damping: %.400s", be.message);
        csys[m] = dsys[m];
    }
    int npde = 0;
    while (npde < nf && f[npde] <= pde_fmax) npde++;
    static const bode_fig figs[4] = {
        {"fig6.png", "Fig. 6: torque to joint angle", "|theta/tau| (dB re 1 rad/(N m))", "torque to joint angle", PL_IN_TORQUE,
         PL_OUT_THETA},
        {"fig7.png", "Fig. 7: torque to tip deflection", "|w(L)/tau| (dB re 1 m/(N m))", "torque to tip deflection",
         PL_IN_TORQUE, PL_OUT_TIP},
        {"fig8.png", "Fig. 8: base voltage (patch 1) to joint angle", "|theta/V_1| (dB re 1 rad/V)",
         "base voltage to joint angle", PL_IN_TORQUE + 1, PL_OUT_THETA},
        {"fig9.png", "Fig. 9: base voltage (patch 1) to tip deflection", "|w(L)/V_1| (dB re 1 m/V)",
         "base voltage to tip deflection", PL_IN_TORQUE + 1, PL_OUT_TIP},
    };
    pl_sbuf *h = &r->html;
    if (!st) {
        pl_sb_printf(h, "<h2 id=\"fig6\">Figs. 6-9: frequency responses</h2>\n");
        pl_sb_printf(h, "<p>Linearized at rest, undamped, %d frequencies from 0.1 Hz to 10<sup>13</sup> Hz (log-spaced, denser "
                        "below 1 kHz and above 1 GHz where the resonances are): the "
                        "AMM (%d modes), the full FEM (eq. 95) and the reduced FEM (eq. 96) with %d elements, and the exact "
                        "solution of the linearized PDE up to %.3g Hz (where b L = 200; above it the finite models "
                        "no longer resolve the beam anyway). Undamped resonances that fall on a grid point are left out "
                        "(gaps). The base voltage is the voltage on patch 1, [%g, %g] m.</p>\n",
                     nf, BODE_MODES, BODE_ELEMENTS, pde_fmax, p->n_patches ? p->patch[0].x_start : 0.0,
                     p->n_patches ? p->patch[0].x_end : 0.0);
    }
    char label[4][48];
    snprintf(label[0], sizeof label[0], "exact PDE (to %.2g Hz)", pde_fmax);
    snprintf(label[1], sizeof label[1], "AMM, %d modes", BODE_MODES);
    snprintf(label[2], sizeof label[2], "FEM full, %d elements", BODE_ELEMENTS);
    snprintf(label[3], sizeof label[3], "FEM reduced, %d elements", BODE_ELEMENTS);
    for (int k = 0; k < 4 && !st; k++) {
        if (figs[k].input > p->n_patches) {
            pl_sb_printf(h, "<p>%s: the parameters define no actuator patch.</p>\n", figs[k].title);
            continue;
        }
        double t0 = pl_report_clock();
        /* curve 0: PDE (NaN above pde_fmax); 1-3: the finite models */
        for (int c = 0; c < 4 && !st; c++) {
            for (int i = 0; i < nf; i++) re[i] = im[i] = NAN;
            if (c == 0) {
                if (npde > 0) st = pl_pde_freqresp(p, figs[k].input, figs[k].output, 0, f, npde, re, im, NULL, err);
            } else {
                st = pl_freqresp(sys[c - 1], figs[k].input, figs[k].output, f, nf, re, im, NULL, err);
            }
            if (!st) pl_bode_mag_phase(re, im, nf, mag + (size_t)c * nf, ph + (size_t)c * nf);
        }
        if (st) break;
        pl_plot_series ser[4];
        for (int c = 0; c < 4; c++) ser[c] = (pl_plot_series){label[c], f, mag + (size_t)c * nf, ph + (size_t)c * nf, nf, 0};
        pl_plot_options po;
        pl_report_options_plot(r, &po);
        po.title = figs[k].title;
        po.ylabel = figs[k].ylabel;
        po.xlabel = "frequency f (Hz)";
        po.height = 800;
        po.key = "top right";
        char path[4400];
        pl_report_path(r, figs[k].name, path, sizeof path);
        pl_error perr = {0};
        st = pl_report_figure_status(r, figs[k].name, pl_plot_bode(ser, 4, &po, path, &perr), &perr, err);
        if (st) break;
        char caption[800];
        snprintf(caption, sizeof caption, "%s: magnitude and phase of the response from %s.%s", figs[k].title, figs[k].what,
                 k >= 2 ? " The full FEM alone shows the electrical resonances at about 1e10 Hz; the AMM and the reduced "
                          "FEM have none." : "");
        pl_report_html_figure(r, figs[k].name, caption, 1000, 800);
        char what[120];
        snprintf(what, sizeof what, "%s (%s: PDE, AMM, FEM full, FEM reduced)", figs[k].name, figs[k].what);
        pl_report_done(r, what, t0);
        /* the same response in the control range */
        t0 = pl_report_clock();
        char cname[64];
        st = control_view(r, csys, &figs[k], label, cname, sizeof cname, err);
        if (st) break;
        char dtext[320] = "";
        if (damped)
            snprintf(dtext, sizeof dtext, " The AMM and the FEM with the report's damping (alpha %g 1/s, beta %g s, "
                     "zeta %g on %d modes or a list of %d ratios, loss factor %g); the exact PDE undamped.",
                     dmp->alpha, dmp->beta, dmp->zeta, dmp->n_modes, dmp->n_zeta_list, dmp->loss_factor);
        snprintf(caption, sizeof caption, "%s in the control range %g-%g Hz, on a log grid refined at each model's exact "
                 "poles and zeros (the peaks drawn where they are), phase unwrapped.%s", figs[k].title, CONTROL_FMIN,
                 CONTROL_FMAX, dtext);
        pl_report_html_figure(r, cname, caption, 1000, 800);
        snprintf(what, sizeof what, "%s (%s, %g-%g Hz)", cname, figs[k].what, CONTROL_FMIN, CONTROL_FMAX);
        pl_report_done(r, what, t0);
    }
    if (!st) {
        pl_sb_printf(&r->json, ",\n  \"bode\": {\"points\": %d, \"fmin_hz\": %.17g, \"fmax_hz\": %.17g, \"pde_fmax_hz\": "
                               "%.17g, \"amm_modes\": %d, \"fem_elements\": %d, \"control_fmin_hz\": %.17g, "
                               "\"control_fmax_hz\": %.17g, \"control_grid\": \"refined\"}",
                     nf, fmin, fmax, pde_fmax, BODE_MODES, BODE_ELEMENTS, CONTROL_FMIN, CONTROL_FMAX);
        pl_sb_printf(&r->json, ",\n  \"control_damping\": {\"alpha\": %.17g, \"beta\": %.17g, \"zeta\": %.17g, "
                               "\"modes\": %d, \"zeta_list\": [",
                     dmp->alpha, dmp->beta, dmp->zeta, dmp->n_modes);
        for (int i = 0; i < dmp->n_zeta_list; i++) pl_sb_printf(&r->json, "%s%.17g", i ? ", " : "", dmp->zeta_list[i]);
        pl_sb_printf(&r->json, "], \"loss_factor\": %.17g}", dmp->loss_factor);
    }
    for (int m = 0; m < 3; m++) pl_system_free(sys[m]);
    for (int m = 0; m < 3; m++) pl_system_free(dsys[m]);
    pl_free(buf);
    return st;
}

/* ------------------------------------------------------------------------------------------ */
/* Stability map and mode shapes                                                               */
/* ------------------------------------------------------------------------------------------ */

pl_status pl_report_stability(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    double crit = r->d.h12_critical, lo, hi;
    if (isfinite(crit) && crit > 0) {
        lo = crit / 100.0;
        hi = 1.25 * crit; /* beyond, the negative branch (EI* (8 + sqrt 52) per element) dwarfs the rest */
    } else {
        lo = 1e8;
        hi = 1e12;
    }
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    char path[4400];
    pl_report_path(r, "stability.png", path, sizeof path);
    pl_error perr = {0};
    pl_status st = pl_report_figure_status(
        r, "stability.png", pl_plot_stability_map(r->p, 1, lo, hi, r->quick ? 41 : 121, &po, path, &perr), &perr, err);
    if (st) return st;
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"stab\">Stability map (beyond the paper)</h2>\n");
    pl_sb_printf(h, "<p>Remark 3 and Tables 2-3 as a curve: the lowest nonzero eigenvalue of the stiffness against the "
                    "coupling h<sub>12</sub> (one element, everything else as above). It crosses zero at the critical "
                    "coupling of eqs. 47-49, h<sub>12</sub> = %.6g V/m, where c<sub>L</sub> &beta;<sub>L</sub> = "
                    "h<sub>L</sub><sup>2</sup>; above it the open loop diverges. This robot: h<sub>12</sub> = %.6g V/m, "
                    "stability case %d.</p>\n", crit, r->p->h12, r->d.stability_case);
    pl_report_html_figure(r, "stability.png", "Stability map: lowest nonzero eigenvalue of K (full FEM) and K_red (reduced "
                                              "FEM) against h12; the dashed line marks the critical coupling.", 1000, 700);
    pl_sb_printf(&r->json, ",\n  \"stability\": {\"h12_critical\": ");
    pl_sb_json_number(&r->json, crit);
    pl_sb_printf(&r->json, ", \"h12\": %.17g, \"stability_case\": %d}", r->p->h12, r->d.stability_case);
    pl_report_done(r, "stability.png (lowest stiffness eigenvalue against h12)", t0);
    return PL_OK;
}

pl_status pl_report_shapes(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    pl_model_options mo = {.kind = PL_MODEL_FEM, .size = 16, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_status st = pl_system_build(r->p, &mo, &s, err);
    if (st) return st;
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    po.title = "First four elastic mode shapes (reduced FEM, 16 elements)";
    char path[4400];
    pl_report_path(r, "modeshapes.png", path, sizeof path);
    pl_error perr = {0};
    st = pl_report_figure_status(r, "modeshapes.png", pl_plot_mode_shapes(s, 4, r->quick ? 81 : 201, &po, path, &perr),
                                 &perr, err);
    pl_system_free(s);
    if (st) return st;
    pl_sb_printf(&r->html, "<h2 id=\"shapes\">Mode shapes</h2>\n");
    pl_report_html_figure(r, "modeshapes.png", "Deflection w(x) of the first four elastic modes of the system linearized "
                                               "at rest (hub free), each scaled to a largest deflection of 1.", 1000, 700);
    pl_report_done(r, "modeshapes.png (first four elastic mode shapes)", t0);
    return PL_OK;
}
