/* `reproduce`: Table 1 (parameters and derived quantities), Tables 2-3 (stiffness eigenvalues of
 * the one-element FEM beside the paper's printed values) and the natural frequencies of the
 * exact PDE, the AMM and the FEM with the convergence plot. */
#define _POSIX_C_SOURCE 200809L
#include "report.h"
#include "outfile.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------ */
/* Table 1                                                                                     */
/* ------------------------------------------------------------------------------------------ */

pl_status pl_report_table1(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    const pl_params *p = r->p;
    const pl_derived *d = &r->d;
    struct { const char *name, *sym, *unit; double v, paper; } rows[] = {
        {"hub inertia", "I_h", "kg m^2", p->hub_inertia, 0.05},
        {"beam thickness", "a", "m", p->a, 0.008},
        {"upper piezo thickness", "c1", "m", p->c1, 0.008},
        {"lower piezo thickness", "c2", "m", p->c2, 0.004},
        {"width", "b", "m", p->b, 0.01},
        {"beam density", "rho1", "kg/m^3", p->rho1, 500},
        {"piezo density", "rho2", "kg/m^3", p->rho2, 500},
        {"tip mass", "m3", "kg", p->tip_mass, 0},
        {"length", "L", "m", p->length, 1},
        {"beam stiffness", "c11^M", "N/m^2", p->c11_beam, 3e8},
        {"piezo stiffness", "c11^S", "N/m^2", p->c11_piezo, 3e8},
        {"permeability", "mu33", "H/m", p->mu33, 1.2e-6},
        {"impermeability", "beta22", "m/F", p->beta22, 4e12},
        {"piezo coupling", "h12", "V/m", p->h12, 1e9},
    };
    struct { const char *name, *sym, *unit; double v; } der[] = {
        {"mass per length", "rho_L", "kg/m", d->rho_L},
        {"bending stiffness", "c_L", "N m^2", d->c_L},
        {"coupling per length", "h_L", "V", d->h_L},
        {"impermeability per length", "beta_L", "m^3/F", d->beta_L},
        {"permeability per length", "mu_L", "H m", d->mu_L},
        {"effective stiffness c_L - h_L^2/beta_L", "EI*", "N m^2", d->EI_eff},
        {"critical coupling (c_L beta_L = h_L^2)", "h12_crit", "V/m", d->h12_critical},
        {"rigid-body inertia I_h + rho_L L^3/3 + m3 L^2", "J_total", "kg m^2", d->J_total},
    };
    const int nr = (int)(sizeof rows / sizeof rows[0]), nd = (int)(sizeof der / sizeof der[0]);
    pl_sbuf csv = {0};
    pl_sb_printf(&csv, "quantity,symbol,value,unit,paper_table1\n");
    for (int i = 0; i < nr; i++)
        pl_sb_printf(&csv, "%s,%s,%.17g,%s,%.17g\n", rows[i].name, rows[i].sym, rows[i].v, rows[i].unit, rows[i].paper);
    for (int i = 0; i < nd; i++)
        pl_sb_printf(&csv, "%s,%s,%.17g,%s,\n", der[i].name, der[i].sym, der[i].v, der[i].unit);
    for (int k = 0; k < p->n_patches; k++)
        pl_sb_printf(&csv, "patch %d start,x_a,%.17g,m,\npatch %d end,x_b,%.17g,m,\n", k + 1, p->patch[k].x_start, k + 1,
                     p->patch[k].x_end);
    pl_status st = pl_report_write_text(r, "table1.csv", &csv, err);
    pl_sb_free(&csv);
    if (st) return st;
    char ini[4400];
    pl_report_path(r, "parameters.ini", ini, sizeof ini);
    st = pl_config_write(ini, p, err);
    if (st) return st;

    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"table1\">Table 1: system parameters and derived quantities</h2>\n");
    pl_sb_printf(h, "<table>\n<tr><th class=\"l\">quantity</th><th class=\"l\">symbol</th><th>value</th>"
                    "<th class=\"l\">unit</th><th>paper (Table 1)</th></tr>\n");
    for (int i = 0; i < nr; i++) {
        pl_sb_printf(h, "<tr><td class=\"l\">%s</td><td class=\"l\">%s</td><td>%.10g</td><td class=\"l\">", rows[i].name,
                     rows[i].sym, rows[i].v);
        pl_sb_html(h, rows[i].unit);
        pl_sb_printf(h, "</td><td%s>%.10g</td></tr>\n", rows[i].v == rows[i].paper ? "" : " class=\"bad\"", rows[i].paper);
    }
    pl_sb_printf(h, "<tr><th class=\"l\" colspan=\"5\">derived per unit length (nomenclature of the paper)</th></tr>\n");
    for (int i = 0; i < nd; i++) {
        pl_sb_printf(h, "<tr><td class=\"l\">");
        pl_sb_html(h, der[i].name);
        pl_sb_printf(h, "</td><td class=\"l\">%s</td><td>%.10g</td><td class=\"l\">", der[i].sym, der[i].v);
        pl_sb_html(h, der[i].unit);
        pl_sb_printf(h, "</td><td></td></tr>\n");
    }
    pl_sb_printf(h, "</table>\n<p>Actuator patches:");
    for (int k = 0; k < p->n_patches; k++)
        pl_sb_printf(h, "%s [%g, %g] m", k ? "," : "", p->patch[k].x_start, p->patch[k].x_end);
    if (p->n_patches == 0) pl_sb_printf(h, " none");
    static const char *case_text[] = {"", "1: c_L beta_L > h_L^2, harmonic, the open loop is stable",
                                      "2: c_L beta_L < h_L^2, the open loop diverges",
                                      "3: c_L beta_L = h_L^2, trivial elastic motion"};
    pl_sb_printf(h, ". Stability case (eqs. 47-49): ");
    pl_sb_html(h, case_text[r->d.stability_case >= 1 && r->d.stability_case <= 3 ? r->d.stability_case : 0]);
    pl_sb_printf(h, ". Files: <a href=\"table1.csv\">table1.csv</a>, <a href=\"parameters.ini\">parameters.ini</a>.</p>\n");

    pl_sbuf *j = &r->json;
    pl_sb_printf(j, ",\n  \"parameters\": {");
    for (int i = 0; i < nr; i++) {
        pl_sb_printf(j, "%s\"%s\": ", i ? ", " : "", rows[i].sym);
        pl_sb_json_number(j, rows[i].v);
    }
    pl_sb_printf(j, "},\n  \"derived\": {");
    for (int i = 0; i < nd; i++) {
        pl_sb_printf(j, "%s\"%s\": ", i ? ", " : "", der[i].sym);
        pl_sb_json_number(j, der[i].v);
    }
    pl_sb_printf(j, ", \"stability_case\": %d}", r->d.stability_case);
    pl_report_done(r, "table1.csv + parameters.ini (Table 1 and derived quantities)", t0);
    return PL_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Tables 2 and 3                                                                              */
/* ------------------------------------------------------------------------------------------ */

/* The paper's printed values (N = 1), ascending, as printed (their digits set the tolerance). */
static const struct {
    double h12;
    const char *full[4];
    const char *red[2];
} paper_tables[4] = {
    {1e9, {"1.7669", "34.0678", "0.8e8", "2.4e8"}, {"1.7669", "34.0678"}},
    {1e10, {"1.7408", "33.5658", "0.8e8", "2.4e8"}, {"1.7408", "33.5658"}},
    {1e11, {"-16.631", "-0.8625", "0.8e8", "2.4e8"}, {"-16.631", "-0.8625"}},
    {1e12, {"-5035.97", "-261.119", "0.8e8", "2.4e8"}, {"-5036.29", "-261.119"}},
};

/* Value of a printed number and the size of its last printed digit. */
static double printed(const char *s, double *digit)
{
    const char *e = strpbrk(s, "eE");
    int ex = e ? atoi(e + 1) : 0, dec = 0;
    const char *dot = strchr(s, '.');
    if (dot)
        for (const char *c = dot + 1; *c >= '0' && *c <= '9'; c++) dec++;
    *digit = pow(10.0, ex - dec);
    return strtod(s, NULL);
}

typedef enum { AGREE_ROUNDED, AGREE_TRUNCATED, DIFFERS } agreement;

static agreement compare(double computed, double value, double digit)
{
    if (fabs(computed - value) <= 0.5 * digit * (1 + 1e-9)) return AGREE_ROUNDED;
    if (fabs(trunc(computed / digit) * digit - value) <= 1e-6 * digit) return AGREE_TRUNCATED;
    return DIFFERS;
}

/* Eigenvalues of K (full) or K_red (reduced) of the one-element FEM, without the rigid zero
 * (the one nearest 0), ascending. */
static pl_status tables_eigs(const pl_params *p, pl_model_kind kind, double *out, int max, int *n, pl_error *err)
{
    pl_model_options mo = {.kind = kind, .size = 1, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_status st = pl_system_build(p, &mo, &s, err);
    if (st) return st;
    double *ev = NULL;
    int m = 0;
    st = pl_stiffness_eigenvalues(s, &ev, &m, err);
    pl_system_free(s);
    if (st) return st;
    int rigid = 0;
    for (int i = 1; i < m; i++)
        if (fabs(ev[i]) < fabs(ev[rigid])) rigid = i;
    *n = 0;
    for (int i = 0; i < m && *n < max; i++)
        if (i != rigid) out[(*n)++] = ev[i];
    pl_free(ev);
    for (int i = 1; i < *n; i++) /* ascending (pl_stiffness_eigenvalues sorts; kept safe) */
        for (int k = i; k > 0 && out[k] < out[k - 1]; k--) {
            double t = out[k];
            out[k] = out[k - 1];
            out[k - 1] = t;
        }
    return PL_OK;
}

pl_status pl_report_tables23(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    double full[4][8], red[4][8], closed[4][2];
    int nf[4], nred[4];
    for (int i = 0; i < 4; i++) {
        pl_params q = *r->p;
        q.h12 = paper_tables[i].h12;
        pl_status st = tables_eigs(&q, PL_MODEL_FEM_FULL, full[i], 8, &nf[i], err);
        if (!st) st = tables_eigs(&q, PL_MODEL_FEM, red[i], 8, &nred[i], err);
        if (st) return st;
        /* One element: K_red = EI* P^M exactly, P^M = [[12, -6h], [-6h, 4h^2]]/h^3 on (v_b, phi_b),
         * eigenvalues EI* ((6 + 2h^2) -/+ sqrt((6 + 2h^2)^2 - 12 h^2))/h^3; L = 1: EI* (8 -/+ sqrt 52). */
        pl_derived d;
        pl_params_derive(&q, &d);
        double hL = q.length, a = 6 + 2 * hL * hL, b = sqrt(a * a - 12 * hL * hL), sc = d.EI_eff / (hL * hL * hL);
        closed[i][0] = sc * (a - b);
        closed[i][1] = sc * (a + b);
        if (closed[i][0] > closed[i][1]) {
            double t = closed[i][0];
            closed[i][0] = closed[i][1];
            closed[i][1] = t;
        }
    }
    static const char *agree_text[] = {"agrees to the printed digits", "agrees, printed truncated (not rounded)",
                                       "differs: printing slip (see errata)"};
    pl_sbuf csv = {0};
    pl_sb_printf(&csv, "table,h12_V_per_m,index,computed,paper,rel_difference,agreement,closed_form\n");
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"tables23\">Tables 2 and 3: stiffness eigenvalues of the one-element FEM</h2>\n");
    pl_sb_printf(h, "<p>Eigenvalues of K of the full model (eq. 95; Table 2) and of the Schur complement K<sup>M</sup> - "
                    "K<sup>CT</sup> K<sup>E-1</sup> K<sup>C</sup> of the reduced model (eq. 96; Table 3) for N = 1 element "
                    "(the zero eigenvalue of the rigid rotation &theta; is left out, as in the paper). Negative values mean "
                    "an unstable open loop (Remark 3).%s</p>\n",
                 r->is_table1 ? "" : " <b>The parameters differ from Table 1: the paper's values do not apply and are "
                                     "shown for reference only.</b>");
    for (int t = 0; t < 2; t++) {
        pl_sb_printf(h, "<table>\n<caption>Table %d: eigenvalues of %s</caption>\n<tr><th>h<sub>12</sub> (V/m)</th>"
                        "<th>computed</th><th>paper</th><th>relative difference</th>%s<th class=\"l\">agreement</th></tr>\n",
                     t + 2, t ? "K<sub>red</sub>" : "K", t ? "<th>closed form EI* (8 &#8723; &#8730;52)/L<sup>3</sup></th>" : "");
        for (int i = 0; i < 4; i++) {
            int n = t ? nred[i] : nf[i], np = t ? 2 : 4;
            const double *v = t ? red[i] : full[i];
            for (int k = 0; k < n; k++) {
                const char *ps = k < np ? (t ? paper_tables[i].red[k] : paper_tables[i].full[k]) : NULL;
                double digit = 0, pv = ps ? printed(ps, &digit) : NAN, rel = ps ? (v[k] - pv) / fabs(pv) : NAN;
                agreement ag = ps ? compare(v[k], pv, digit) : DIFFERS;
                double cf = t && k < 2 ? closed[i][k] : NAN;
                pl_sb_printf(&csv, "%d,%.17g,%d,%.17g,%s,%.17g,%s,", t + 2, paper_tables[i].h12, k + 1, v[k], ps ? ps : "",
                             rel, ps ? agree_text[ag] : "");
                if (isfinite(cf)) pl_sb_printf(&csv, "%.17g", cf);
                pl_sb_printf(&csv, "\n");
                pl_sb_printf(h, "<tr><td>%s</td><td>%.10g</td><td>%s</td><td>%s", k ? "" : (i == 0 ? "10<sup>9</sup>" : i == 1 ? "10<sup>10</sup>" : i == 2 ? "10<sup>11</sup>" : "10<sup>12</sup>"),
                             v[k], ps ? ps : "", ps ? "" : "-");
                if (ps) pl_sb_printf(h, "%.2e", rel);
                pl_sb_printf(h, "</td>");
                if (t) pl_sb_printf(h, "<td>%.10g</td>", cf);
                pl_sb_printf(h, "<td class=\"l %s\">%s</td></tr>\n", !ps ? "" : ag == DIFFERS ? "bad" : "ok",
                             ps && r->is_table1 ? agree_text[ag] : "");
            }
        }
        pl_sb_printf(h, "</table>\n");
    }
    pl_sb_printf(h, "<p class=\"note\">The computed values are double-precision eigenvalues of the assembled matrices "
                    "(pl_stiffness_eigenvalues); <code>piezolink eig --elements 1</code> prints the same. All values: "
                    "<a href=\"tables23.csv\">tables23.csv</a>.</p>\n");
    pl_status st = pl_report_write_text(r, "tables23.csv", &csv, err);
    pl_sb_free(&csv);
    if (st) return st;
    pl_sbuf *j = &r->json;
    for (int t = 0; t < 2; t++) {
        pl_sb_printf(j, ",\n  \"table%d\": [", t + 2);
        for (int i = 0; i < 4; i++) {
            pl_sb_printf(j, "%s\n    {\"h12\": %.17g, \"eigenvalues\": ", i ? "," : "", paper_tables[i].h12);
            pl_sb_json_array(j, t ? red[i] : full[i], t ? nred[i] : nf[i]);
            pl_sb_printf(j, "}");
        }
        pl_sb_printf(j, "\n  ]");
    }
    pl_report_done(r, "tables23.csv (Tables 2 and 3 against the paper)", t0);
    return PL_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Natural frequencies and convergence                                                         */
/* ------------------------------------------------------------------------------------------ */

/* The first `count` natural frequencies (Hz) of a model, rigid mode first; *got may be less
 * than count when the model has fewer coordinates. */
static pl_status model_hz(const pl_params *p, pl_model_kind kind, int size, int count, double *hz, int *got,
                          pl_error *err)
{
    pl_model_options mo = {.kind = kind, .size = size, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_status st = pl_system_build(p, &mo, &s, err);
    if (st) return st;
    int n = count < pl_system_ndof(s) ? count : pl_system_ndof(s);
    pl_mode_result mr = {0};
    st = pl_modes(s, n, 0, &mr, err);
    pl_system_free(s);
    if (st) return st;
    for (int i = 0; i < count; i++) hz[i] = i < mr.count ? mr.freq_hz[i] : NAN;
    *got = mr.count;
    pl_mode_result_free(&mr);
    return PL_OK;
}

#define NFREQ 6 /* rigid + 5 elastic */
#define NCONV 3 /* elastic modes in the convergence plot */

static const char *kind_label(pl_model_kind k)
{
    return k == PL_MODEL_AMM ? "AMM" : k == PL_MODEL_FEM ? "FEM reduced" : k == PL_MODEL_FEM_FULL ? "FEM full" : "PDE";
}
static const char *kind_key(pl_model_kind k)
{
    return k == PL_MODEL_AMM ? "amm" : k == PL_MODEL_FEM ? "fem" : k == PL_MODEL_FEM_FULL ? "fem-full" : "pde";
}

pl_status pl_report_frequencies(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    const pl_params *p = r->p;
    double pde_w[NFREQ], pde[NFREQ];
    pl_status st = pl_pde_frequencies(p, NFREQ, pde_w, err);
    if (st) return st;
    for (int i = 0; i < NFREQ; i++) pde[i] = pde_w[i] / (2 * PL_PI);
    static const struct { pl_model_kind kind; int size; } models[] = {
        {PL_MODEL_AMM, 4}, {PL_MODEL_AMM, 8}, {PL_MODEL_AMM, 16}, {PL_MODEL_FEM, 4},
        {PL_MODEL_FEM, 16}, {PL_MODEL_FEM, 64}, {PL_MODEL_FEM_FULL, 16},
    };
    enum { NM = sizeof models / sizeof models[0] };
    double hz[NM][NFREQ];
    for (int m = 0; m < NM; m++) {
        int got;
        st = model_hz(p, models[m].kind, models[m].size, NFREQ, hz[m], &got, err);
        if (st) return st;
    }
    pl_sbuf csv = {0};
    pl_sb_printf(&csv, "mode,pde_Hz");
    for (int m = 0; m < NM; m++)
        pl_sb_printf(&csv, ",%s_%d_Hz,%s_%d_rel_error", kind_key(models[m].kind), models[m].size, kind_key(models[m].kind),
                     models[m].size);
    pl_sb_printf(&csv, "\n");
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"freq\">Natural frequencies: exact PDE, AMM and FEM (beyond the paper)</h2>\n");
    pl_sb_printf(h, "<p>Natural frequencies of the system linearized at rest, in Hz; mode 0 is the rigid rotation of the "
                    "free hub. The exact values solve the characteristic equation of the linearized PDE (eqs. 29-32, "
                    "&mu;<sub>L</sub> neglected); below each model's frequency, its relative error against them.</p>\n");
    pl_sb_printf(h, "<table>\n<tr><th>mode</th><th>exact PDE</th>");
    for (int m = 0; m < NM; m++)
        pl_sb_printf(h, "<th>%s, %d %s</th>", kind_label(models[m].kind), models[m].size,
                     models[m].kind == PL_MODEL_AMM ? "modes" : "elements");
    pl_sb_printf(h, "</tr>\n");
    for (int i = 0; i < NFREQ; i++) {
        pl_sb_printf(&csv, "%d,%.17g", i, pde[i]);
        pl_sb_printf(h, "<tr><td>%d</td><td>%.10g</td>", i, pde[i]);
        for (int m = 0; m < NM; m++) {
            double e = i > 0 ? fabs(hz[m][i] - pde[i]) / pde[i] : NAN;
            pl_sb_printf(&csv, ",%.17g,%.17g", hz[m][i], e);
            if (!isfinite(hz[m][i])) pl_sb_printf(h, "<td>-</td>");
            else if (i == 0) pl_sb_printf(h, "<td>%.3g</td>", hz[m][i]);
            else pl_sb_printf(h, "<td>%.8g<br/><span class=\"note\">%.1e</span></td>", hz[m][i], e);
        }
        pl_sb_printf(&csv, "\n");
        pl_sb_printf(h, "</tr>\n");
    }
    pl_sb_printf(h, "</table>\n<p class=\"note\">All values: <a href=\"frequencies.csv\">frequencies.csv</a>. "
                    "<code>piezolink modes --model M --modes N|--elements N --count 6</code> prints each column.</p>\n");
    st = pl_report_write_text(r, "frequencies.csv", &csv, err);
    pl_sb_free(&csv);
    if (st) return st;
    pl_sbuf *j = &r->json;
    pl_sb_printf(j, ",\n  \"frequencies_hz\": {\n    \"pde\": ");
    pl_sb_json_array(j, pde, NFREQ);
    pl_sb_printf(j, ",\n    \"models\": [");
    for (int m = 0; m < NM; m++) {
        pl_sb_printf(j, "%s\n      {\"model\": \"%s\", \"size\": %d, \"hz\": ", m ? "," : "", kind_key(models[m].kind),
                     models[m].size);
        int n = 0;
        while (n < NFREQ && isfinite(hz[m][n])) n++;
        pl_sb_json_array(j, hz[m], n);
        pl_sb_printf(j, "}");
    }
    pl_sb_printf(j, "\n    ]\n  }");
    pl_report_done(r, "frequencies.csv (natural frequencies: PDE, AMM, FEM)", t0);

    /* Convergence: relative errors of the first elastic frequencies against the exact PDE. */
    t0 = pl_report_clock();
    static const int fem_n[] = {1, 2, 4, 8, 16, 32, 64, 128};
    static const int amm_n[] = {1, 2, 3, 4, 6, 8, 12, 16, 24, 32};
    int nfe = r->quick ? 6 : 8, nam = r->quick ? 8 : 10;
    double xf[8], xa[10], ef[NCONV][8], ea[NCONV][10];
    for (int k = 0; k < nfe + nam; k++) {
        int is_fem = k < nfe, n = is_fem ? fem_n[k] : amm_n[k - nfe], got;
        double f[NCONV + 1];
        st = model_hz(p, is_fem ? PL_MODEL_FEM : PL_MODEL_AMM, n, NCONV + 1, f, &got, err);
        if (st) return st;
        if (is_fem) xf[k] = n;
        else xa[k - nfe] = n;
        for (int m = 0; m < NCONV; m++) {
            double e = fabs(f[m + 1] - pde[m + 1]) / pde[m + 1];
            if (!(e > 0)) e = NAN; /* exactly equal (or missing): nothing to draw on a log axis */
            if (is_fem) ef[m][k] = e;
            else ea[m][k - nfe] = e;
        }
    }
    char lab[2 * NCONV][48];
    pl_plot_series ser[2 * NCONV];
    for (int m = 0; m < NCONV; m++) {
        snprintf(lab[m], sizeof lab[m], "FEM reduced, mode %d", m + 1);
        snprintf(lab[NCONV + m], sizeof lab[m], "AMM, mode %d", m + 1);
        ser[m] = (pl_plot_series){lab[m], xf, ef[m], NULL, nfe, 1};
        ser[NCONV + m] = (pl_plot_series){lab[NCONV + m], xa, ea[m], NULL, nam, 1};
    }
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    po.logx = po.logy = 1;
    po.title = "Convergence of the natural frequencies to the exact PDE";
    po.xlabel = "elements N (FEM) or assumed modes n (AMM)";
    po.ylabel = "relative error of the natural frequency";
    po.key = "top right";
    char path[4400];
    pl_report_path(r, "convergence.png", path, sizeof path);
    pl_error perr = {0};
    st = pl_report_figure_status(r, "convergence.png", pl_plot_xy(ser, 2 * NCONV, &po, path, &perr), &perr, err);
    if (st) return st;
    /* Observed FEM rate for mode 1: error ratio per halving of h on the finest pair above the
     * round-off floor. Cubic Hermite elements: h^4, a factor 16. */
    double rate = NAN;
    for (int k = 0; k + 1 < nfe; k++)
        if (isfinite(ef[0][k + 1]) && ef[0][k + 1] > 1e-11) rate = ef[0][k] / ef[0][k + 1];
    pl_sb_printf(h, "<h2 id=\"conv\">Convergence to the exact PDE (beyond the paper)</h2>\n");
    pl_report_html_figure(r, "convergence.png",
                          "Relative error of the first three elastic natural frequencies of the reduced FEM (cubic Hermite "
                          "elements) and of the AMM against the exact PDE, log-log. Points at the round-off floor "
                          "(about 1e-12) are exact to double precision.",
                          1000, 700);
    pl_sb_printf(h, "<p>Observed FEM rate, mode 1: the error falls by a factor %.1f per halving of the element length "
                    "(the h<sup>4</sup> rate of cubic Hermite elements is 16).</p>\n", rate);
    pl_sb_printf(j, ",\n  \"convergence\": {\"fem_elements\": ");
    pl_sb_json_array(j, xf, nfe);
    pl_sb_printf(j, ", \"fem_rel_error\": [");
    for (int m = 0; m < NCONV; m++) {
        if (m) pl_sb_printf(j, ", ");
        pl_sb_json_array(j, ef[m], nfe);
    }
    pl_sb_printf(j, "], \"amm_modes\": ");
    pl_sb_json_array(j, xa, nam);
    pl_sb_printf(j, ", \"amm_rel_error\": [");
    for (int m = 0; m < NCONV; m++) {
        if (m) pl_sb_printf(j, ", ");
        pl_sb_json_array(j, ea[m], nam);
    }
    pl_sb_printf(j, "], \"fem_rate_mode1\": ");
    pl_sb_json_number(j, rate);
    pl_sb_printf(j, "}");
    pl_report_done(r, "convergence.png (FEM and AMM errors against the exact PDE)", t0);
    return PL_OK;
}
