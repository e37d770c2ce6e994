/* The report's patch study (beyond the paper): one actuator patch of several lengths moved along
 * the beam; the first two natural frequencies and the static tip deflection under 1 V on the
 * patch (hub pinned, pl_sim_static_deflection) against the patch's position, on the reduced FEM
 * with 16 elements. */
#include "report.h"

#include <math.h>
#include <string.h>

#define STUDY_LENGTHS 3
#define STUDY_MAX_POS 21

/* f1, f2 (Hz) and the tip deflection (m) under 1 V with the one patch [x0, x0 + len]. */
static pl_status study_point(const pl_params *base, double x0, double len, double out[3], pl_error *err)
{
    pl_params q = *base;
    q.n_patches = 1;
    q.patch[0].x_start = x0;
    q.patch[0].x_end = fmin(x0 + len, q.length);
    q.patch[0].role = PL_PATCH_ACTUATOR;
    pl_model_options mo;
    pl_model_options_default(&mo); /* the reduced FEM, 16 elements */
    pl_system *s = NULL;
    pl_status st = pl_system_build(&q, &mo, &s, err);
    if (st) return st;
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    double *u = pl_calloc((size_t)(nu + n + ny), sizeof(double));
    pl_mode_result mr = {0};
    if (!u) st = pl_fail(err, PL_E_NOMEM, "patch study: out of memory");
    if (!st) st = pl_modes(s, 3, 0, &mr, err);
    if (!st) {
        out[0] = mr.freq_hz[1];
        out[1] = mr.freq_hz[2];
        u[PL_IN_TORQUE + 1] = 1.0; /* 1 V on the patch */
        st = pl_sim_static_deflection(s, u, u + nu, err);
    }
    if (!st) {
        pl_system_outputs(s, u + nu, u + nu + n);
        out[2] = u[nu + n + PL_OUT_TIP];
    }
    pl_mode_result_free(&mr);
    pl_free(u);
    pl_system_free(s);
    return st;
}

static pl_status study_figure(pl_report *r, const char *name, const char *title, const char *ylabel,
                              const pl_plot_series *ser, int ns, pl_error *err)
{
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    po.title = title;
    po.xlabel = "patch start x_a (m)";
    po.ylabel = ylabel;
    char path[4400];
    pl_report_path(r, name, path, sizeof path);
    pl_error perr = {0};
    return pl_report_figure_status(r, name, pl_plot_xy(ser, ns, &po, path, &perr), &perr, err);
}

pl_status pl_report_patch_study(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"patches\">Where to put a patch (beyond the paper)</h2>\n");
    if (r->p->c1 + r->p->c2 <= 0.0) {
        pl_sb_printf(h, "<p>A bare beam: no piezo layer, no patch to place.</p>\n");
        pl_sb_printf(&r->json, ",\n  \"patch_study\": null");
        return PL_OK;
    }
    const double L = r->p->length, frac[STUDY_LENGTHS] = {0.125, 0.25, 0.5};
    int npos = r->quick ? 6 : STUDY_MAX_POS;
    double x[STUDY_LENGTHS][STUDY_MAX_POS], v[3][STUDY_LENGTHS][STUDY_MAX_POS];
    for (int j = 0; j < STUDY_LENGTHS; j++)
        for (int i = 0; i < npos; i++) {
            double len = frac[j] * L, out[3];
            x[j][i] = (L - len) * i / (npos - 1);
            pl_status st = study_point(r->p, x[j][i], len, out, err);
            if (st) return st;
            for (int k = 0; k < 3; k++) v[k][j][i] = out[k];
        }
    char label[2 * STUDY_LENGTHS][64];
    pl_plot_series ser[2 * STUDY_LENGTHS];
    for (int j = 0; j < STUDY_LENGTHS; j++) {
        snprintf(label[j], sizeof label[j], "patch length %.4g m", frac[j] * L);
        ser[j] = (pl_plot_series){label[j], x[j], v[2][j], NULL, npos, 1};
    }
    pl_status st = study_figure(r, "patch_tip.png", "Static tip deflection under 1 V on one patch (hub pinned)",
                                "tip deflection w(L) (m)", ser, STUDY_LENGTHS, err);
    for (int j = 0; j < STUDY_LENGTHS && !st; j++)
        for (int k = 0; k < 2; k++) {
            snprintf(label[2 * j + k], sizeof label[2 * j + k], "f_%d, patch length %.4g m", k + 1, frac[j] * L);
            ser[2 * j + k] = (pl_plot_series){label[2 * j + k], x[j], v[k][j], NULL, npos, 1};
        }
    if (!st) {
        st = study_figure(r, "patch_freq.png", "First two natural frequencies against the patch position",
                          "natural frequency (Hz)", ser, 2 * STUDY_LENGTHS, err);
    }
    if (st) return st;
    pl_sb_printf(h, "<p>One actuator patch of length %.4g, %.4g or %.4g m (the robot's other parameters as above) "
                    "moved from the root to the tip on the reduced FEM with 16 elements. Under a constant voltage "
                    "a patch bends the beam by a uniform moment over its span, so with the hub pinned the tip "
                    "deflection is that moment over EI* times the patch length times the distance from the patch's "
                    "middle to the tip, l (L - x<sub>a</sub> - l/2): largest for a patch at the root. The natural "
                    "frequencies do not move: the piezo layers cover the whole beam, a patch is only the electrode "
                    "that drives them (shorted, it changes no stiffness).</p>\n", frac[0] * L, frac[1] * L,
                 frac[2] * L);
    pl_report_html_figure(r, "patch_tip.png", "Static tip deflection w(L) under 1 V on one patch against the patch's "
                                              "start, a curve per patch length.", 1000, 700);
    pl_report_html_figure(r, "patch_freq.png", "First two natural frequencies against the patch's start, a curve per "
                                               "frequency and patch length.", 1000, 700);
    pl_sb_printf(&r->json, ",\n  \"patch_study\": {\"model\": \"fem\", \"elements\": 16, \"voltage_V\": 1, \"lengths_m\": [");
    for (int j = 0; j < STUDY_LENGTHS; j++) {
        pl_sb_printf(&r->json, "%s", j ? ", " : "");
        pl_sb_json_number(&r->json, frac[j] * L);
    }
    static const char *const names[3] = {"f1_hz", "f2_hz", "tip_m"};
    pl_sb_printf(&r->json, "], \"start_m\": [");
    for (int j = 0; j < STUDY_LENGTHS; j++) {
        pl_sb_printf(&r->json, "%s", j ? ", " : "");
        pl_sb_json_array(&r->json, x[j], npos);
    }
    pl_sb_printf(&r->json, "]");
    for (int k = 0; k < 3; k++) {
        pl_sb_printf(&r->json, ", \"%s\": [", names[k]);
        for (int j = 0; j < STUDY_LENGTHS; j++) {
            pl_sb_printf(&r->json, "%s", j ? ", " : "");
            pl_sb_json_array(&r->json, v[k][j], npos);
        }
        pl_sb_printf(&r->json, "]");
    }
    pl_sb_printf(&r->json, "}");
    pl_report_done(r, "patch_tip.png, patch_freq.png (one patch moved along the beam)", t0);
    return PL_OK;
}
