/* `reproduce`: fast prescribed hub motion (pl_sim_options.hub_motion) with and without the
 * geometric stiffening: Kane, Ryan and Banerjee's spin-up of a bare 10 m beam (AMM and FEM; the
 * conventional model drawn up to where its divergence stops it), and the robot of the report in a
 * fast cycloidal slew. */
#define _POSIX_C_SOURCE 200809L
#include "report.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

typedef struct motion_curve {
    pl_model_kind kind;
    int size, stiffening;
    const char *spec, *what; /* the hub motion; what: its legend text (NULL: none) */
    pl_tip_rows rows; /* (t, w(L)) */
    pl_status st; /* PL_OK, or PL_E_NUMERIC: diverged (the rows up to there kept) */
    pl_sim_stats stats;
    char label[96];
} motion_curve;

/* Kane's beam (L = 10 m, E = 7e10 Pa, A = 4e-4 m^2, I = 2e-7 m^4, rho = 3000 kg/m^3) as a
 * rectangle b a with b a = A, b a^3/12 = I, no piezo layers, clamped on the axis of a base of
 * 1e9 kg m^2 (the prescribed motion makes the base inertia matter for the torque only). */
static void kane_params(pl_params *p)
{
    pl_params_default(p);
    p->hub_inertia = 1e9;
    p->hub_radius = 0.0;
    p->length = 10.0;
    p->a = sqrt(12.0 * 2e-7 / 4e-4);
    p->b = 4e-4 / p->a;
    p->rho1 = 3000.0;
    p->c11_beam = 7e10;
    p->c1 = p->c2 = 0.0;
    p->tip_mass = 0.0;
    p->n_patches = 0;
}

static pl_status run_motion(const pl_params *p, const pl_sim_options *so, motion_curve *c, pl_error *err)
{
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = c->kind;
    mo.size = c->size;
    mo.stiffening = c->stiffening;
    pl_system *s = NULL;
    pl_status st = pl_system_build(p, &mo, &s, err);
    pl_hub_motion *m = NULL;
    if (!st) st = pl_hub_motion_parse(c->spec, &m, err);
    if (!st) st = pl_tip_rows_alloc(&c->rows, so, err);
    if (!st) {
        pl_sim_options o = *so;
        o.hub_motion = m;
        pl_error e = {0};
        c->st = pl_simulate(s, &o, pl_report_keep_tip, &c->rows, &c->stats, &e);
        /* the conventional model's divergence is a result here, every other failure an error */
        if (c->st != PL_OK && !(c->st == PL_E_NUMERIC && !c->stiffening && c->rows.n > 1))
            st = pl_fail(err, c->st, "%s", e.message);
    }
    pl_hub_motion_free(m);
    pl_system_free(s);
    if (st) return st;
    snprintf(c->label, sizeof c->label, "%s %d %s, %s%sstiffening %s%s", c->kind == PL_MODEL_AMM ? "AMM" : "FEM",
             c->size, c->kind == PL_MODEL_AMM ? "modes" : "elements", c->what ? c->what : "", c->what ? ", " : "",
             c->stiffening ? "on" : "off",
             c->st ? " (diverged)" : "");
    return PL_OK;
}

static double peak_of(const motion_curve *c, double t_from, double *at)
{
    double pk = 0.0;
    *at = NAN;
    for (int i = 0; i < c->rows.n; i++)
        if (c->rows.t[i] >= t_from && fabs(c->rows.tip[i]) > fabs(pk)) pk = c->rows.tip[i], *at = c->rows.t[i];
    return pk;
}

static pl_status motion_figure(pl_report *r, const char *name, const char *title, motion_curve *c, int n,
                               double ymin, double ymax, const char *key, pl_error *err)
{
    pl_plot_series ser[4];
    for (int i = 0; i < n; i++)
        ser[i] = (pl_plot_series){c[i].label, c[i].rows.t, c[i].rows.tip, NULL, c[i].rows.n, 0};
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    po.title = title;
    po.xlabel = "time t (s)";
    po.ylabel = "tip deflection w(L, t) (m)";
    po.has_hline = 1;
    po.hline = 0.0;
    po.ymin = ymin;
    po.ymax = ymax;
    po.key = key;
    char path[4400];
    pl_report_path(r, name, path, sizeof path);
    pl_error perr = {0};
    return pl_report_figure_status(r, name, pl_plot_xy(ser, n, &po, path, &perr), &perr, err);
}

static void curves_csv(pl_sbuf *b, const char *figure, const motion_curve *c, int n, double t_after)
{
    for (int i = 0; i < n; i++) {
        double at, after_at, pk = peak_of(&c[i], 0.0, &at), after = peak_of(&c[i], t_after, &after_at);
        pl_sb_printf(b, "%s,\"%s\",%s,%d,%s,%s,%.17g,%.17g,%.17g,%.17g\n", figure, c[i].spec,
                     c[i].kind == PL_MODEL_AMM ? "amm" : "fem", c[i].size, c[i].stiffening ? "on" : "off",
                     c[i].st ? "diverged" : "ok", c[i].rows.t[c[i].rows.n - 1], pk, at, c[i].st ? NAN : after);
    }
}

static void curves_html(pl_sbuf *h, const motion_curve *c, int n, double t_after)
{
    pl_sb_printf(h, "<table>\n<tr><th class=\"l\">model</th><th>hub motion</th><th>largest |w(L)| (m)</th>"
                    "<th>at t (s)</th><th>largest |w(L)| from t = %g s (m)</th><th>reached t (s)</th></tr>\n", t_after);
    for (int i = 0; i < n; i++) {
        double at, after_at, pk = peak_of(&c[i], 0.0, &at), after = peak_of(&c[i], t_after, &after_at);
        pl_sb_printf(h, "<tr><td class=\"l\">%s</td><td>%s</td><td>%.5g</td><td>%.3f</td>", c[i].label, c[i].spec, pk, at);
        if (c[i].st) pl_sb_printf(h, "<td>diverged</td>");
        else pl_sb_printf(h, "<td>%.3g</td>", after);
        pl_sb_printf(h, "<td>%.3f</td></tr>\n", c[i].rows.t[c[i].rows.n - 1]);
    }
    pl_sb_printf(h, "</table>\n");
}

pl_status pl_report_motion(pl_report *r, pl_error *err)
{
    pl_sim_options so;
    pl_sim_options_default(&so);
    so.t_end = 20.0;
    so.dt_out = r->quick ? 0.05 : 0.01;
    so.rtol = r->quick ? 1e-7 : 1e-9;
    pl_params kane;
    kane_params(&kane);
    motion_curve k[4] = {
        {.kind = PL_MODEL_FEM, .size = 10, .stiffening = 1, .spec = "spinup:6,15"},
        {.kind = PL_MODEL_AMM, .size = 5, .stiffening = 1, .spec = "spinup:6,15"},
        {.kind = PL_MODEL_FEM, .size = 10, .stiffening = 0, .spec = "spinup:6,15"},
        {.kind = PL_MODEL_AMM, .size = 5, .stiffening = 0, .spec = "spinup:6,15"},
    };
    motion_curve w[4] = {
        {.kind = PL_MODEL_FEM, .size = 8, .stiffening = 1, .spec = "cycloid:20,3", .what = "20 rad in 3 s"},
        {.kind = PL_MODEL_FEM, .size = 8, .stiffening = 0, .spec = "cycloid:20,3", .what = "20 rad in 3 s"},
        {.kind = PL_MODEL_FEM, .size = 8, .stiffening = 1, .spec = "cycloid:25,3", .what = "25 rad in 3 s"},
        {.kind = PL_MODEL_FEM, .size = 8, .stiffening = 0, .spec = "cycloid:25,3", .what = "25 rad in 3 s"},
    };
    double t0 = pl_report_clock();
    pl_status st = PL_OK;
    for (int i = 0; i < 4 && !st; i++) st = run_motion(&kane, &so, &k[i], err);
    if (!st)
        st = motion_figure(r, "spinup.png", "Kane's spin-up (6 rad/s over 15 s): tip deflection with and without stiffening",
                           k, 4, -1.5, 0.8, "top right", err);
    if (!st) pl_report_done(r, "spinup.png (Kane's spin-up, AMM and FEM, stiffening on and off)", t0);
    t0 = pl_report_clock();
    so.t_end = 4.0;
    so.dt_out = r->quick ? 0.005 : 0.001;
    for (int i = 0; i < 4 && !st; i++) st = run_motion(r->p, &so, &w[i], err);
    if (!st)
        st = motion_figure(r, "slew.png", "Fast cycloidal slews of the robot: tip deflection with and without stiffening",
                           w, 4, -0.3, 0.3, "top right", err);
    if (!st) pl_report_done(r, "slew.png (fast slews of the robot, stiffening on and off)", t0);
    if (!st) {
        pl_sbuf csv = {0};
        pl_sb_printf(&csv, "figure,hub_motion,model,size,stiffening,status,t_reached_s,peak_tip_m,peak_tip_time_s,"
                           "peak_tip_after_m\n");
        curves_csv(&csv, "spinup", k, 4, 15.0);
        curves_csv(&csv, "slew", w, 4, 3.0);
        st = pl_report_write_text(r, "motion_peaks.csv", &csv, err);
        pl_sb_free(&csv);
    }
    if (!st) {
        pl_sbuf *h = &r->html;
        pl_sb_printf(h, "<h2 id=\"motion\">Fast rotation: prescribed hub motion and the geometric stiffening</h2>\n");
        pl_sb_printf(h, "<p>Beyond the paper: its model keeps the centrifugal softening of the link but not the "
                        "stiffening by the axial force of the rotation, the <i>conventional</i> model that Kane, Ryan "
                        "and Banerjee (1987) showed to diverge once the hub rate exceeds the first clamped frequency. "
                        "The hub angle is prescribed (<code>simulate --hub-motion</code>), the elastic equations take "
                        "its acceleration as a load, rtol %g, rows every %g s. Kane's beam: L = 10 m, E = 7e10 Pa, "
                        "A = 4e-4 m<sup>2</sup>, I = 2e-7 m<sup>4</sup>, &rho; = 3000 kg/m<sup>3</sup>, spun up to 6 rad/s "
                        "over 15 s. Large-deformation references report a tip deflection of about -0.575 m near t = 7 s "
                        "and a return to within a few millimetres after the spin-up; without the stiffening the run "
                        "stops at |w(L)| = L/2 with the divergence message.</p>\n", so.rtol, r->quick ? 0.05 : 0.01);
        pl_report_html_figure(r, "spinup.png", "Kane's spin-up: AMM (5 modes) and FEM (10 elements), stiffening on and off.",
                              1000, 700);
        curves_html(h, k, 4, 15.0);
        pl_sb_printf(h, "<p>The robot of this report (FEM, 8 elements) slewed by cycloids of 20 and 25 rad in 3 s (peak "
                        "rates 13.3 and 16.7 rad/s, about its first clamped frequency): the conventional model "
                        "overestimates the deflection, and at the faster slew diverges.</p>\n");
        pl_report_html_figure(r, "slew.png", "Fast slews of the robot, stiffening on and off.", 1000, 700);
        curves_html(h, w, 4, 3.0);
        /* the peaks located by the integrator's root finding, as simulate --summary gives them */
        pl_sb_printf(&r->json, ",\n  \"spinup_peak_tip_m\": {\"fem\": ");
        pl_sb_json_number(&r->json, k[0].stats.peak_tip);
        pl_sb_printf(&r->json, ", \"amm\": ");
        pl_sb_json_number(&r->json, k[1].stats.peak_tip);
        pl_sb_printf(&r->json, ", \"rtol\": ");
        pl_sb_json_number(&r->json, r->quick ? 1e-7 : 1e-9);
        pl_sb_printf(&r->json, ", \"fem_conventional_diverged_at_s\": ");
        pl_sb_json_number(&r->json, k[2].st ? k[2].rows.t[k[2].rows.n - 1] : NAN);
        pl_sb_printf(&r->json, "}");
    }
    for (int i = 0; i < 4; i++) {
        pl_free(k[i].rows.t);
        pl_free(w[i].rows.t);
    }
    return st;
}
