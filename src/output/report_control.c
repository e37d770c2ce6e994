/* `reproduce`: the closed-loop chapter, piezolink's own results (the paper stops at the open
 * loop). A rest-to-rest slew of the report's robot, 0 to 1 rad along a cycloid in 1 s, then
 * held, on the nonlinear AMM under (a) a joint PD, (b) the PD plus strain-rate feedback on the
 * patches, (c) an LQR on the full state and (d) an LQG from theta and the patch voltages; the
 * regulator and filter designed here with pl_lqr, pl_kalman, pl_lqg, the loops run by
 * pl_simulate. Writes the table closed_loop.csv, four figures, the designed controllers as files
 * that `simulate --controller` reads, and summary.json's "closed_loop". */
#define _POSIX_C_SOURCE 200809L
#include "report.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The scenario. */
#define CL_MODES        4     /* AMM modes */
#define CL_ZETA         0.005 /* modal damping ratio of every elastic mode (structural damping) */
#define CL_ANGLE        1.0   /* rad */
#define CL_SLEW         1.0   /* s */
#define CL_T_END        4.0   /* s */
#define CL_SETTLE_THETA 0.01  /* rad: |theta - angle| within this ... */
#define CL_SETTLE_TIP   1e-3  /* m: ... and |w(L)| within this, from the settling time on */
/* The joint PD: closed-loop hub pole pair of the rigid body J theta'' = tau at CL_PD_OMEGA with
 * damping ratio CL_PD_ZETA, KP = J omega^2, KD = 2 zeta omega J (J = J_total). */
#define CL_PD_OMEGA 10.0 /* rad/s */
#define CL_PD_ZETA  0.7
#define CL_SR_GAIN  1e6 /* V s: strain-rate gain of every patch, V_k = -G ds_k/dt */
/* LQR weights (Bryson-like: 0.1 rad of hub error and 0.1 m of tip deflection cost as 1 N m of
 * torque, 1e5 V of a patch voltage as 1 N m) */
#define CL_W_THETA 100.0 /* 1/rad^2 */
#define CL_W_TIP   100.0 /* 1/m^2 */
#define CL_R_TAU   1.0   /* 1/(N m)^2 */
#define CL_R_V     1e-10 /* 1/V^2 */
/* Kalman filter: process noise entering like the torque and a tip force, white measurement
 * noise on theta and on every patch voltage (intensities, unit^2 s) */
#define CL_QN_TAU   1e-2
#define CL_QN_FTIP  1e-2
#define CL_RN_THETA 1e-8
#define CL_RN_V     1.0

enum { CL_PD, CL_PDSR, CL_LQR, CL_LQG, CL_NCASE };
static const char *const case_key[CL_NCASE] = {"pd", "pd_strain_rate", "lqr", "lqg"};
static const char *const case_label[CL_NCASE] = {"(a) joint PD", "(b) PD + strain-rate feedback", "(c) LQR, full state",
                                                 "(d) LQG from theta and the voltages"};

typedef struct cl_case {
    char spec[160]; /* the controller as simulate --controller reads it */
    double *t, *theta, *tip, *tau, *v1;
    int n, cap, np;
    double peak_v, peak_tau, settle, residual, final_theta, max_pole_re;
    pl_sim_stats stats;
} cl_case;

typedef struct cl_plant {
    pl_system *s;
    int nq, n, m, p, np;
    double *A, *B, *C; /* n x n, n x m, p x n of pl_system_state_space */
} cl_plant;

static int collect(const pl_sim_row *row, void *user)
{
    cl_case *c = user;
    if (c->n >= c->cap) return 0;
    int i = c->n++;
    c->t[i] = row->t;
    c->theta[i] = row->y[PL_OUT_THETA];
    c->tip[i] = row->y[PL_OUT_TIP];
    c->tau[i] = row->u[PL_IN_TORQUE];
    c->v1[i] = c->np ? row->u[PL_IN_TORQUE + 1] : 0.0;
    if (fabs(c->tau[i]) > c->peak_tau) c->peak_tau = fabs(c->tau[i]);
    for (int k = 1; k <= c->np; k++)
        if (fabs(row->u[PL_IN_TORQUE + k]) > c->peak_v) c->peak_v = fabs(row->u[PL_IN_TORQUE + k]);
    return 0;
}

/* Settling time: the first row time from which on |theta - angle| <= CL_SETTLE_THETA and
 * |w(L)| <= CL_SETTLE_TIP at every row (NaN when the last row violates it); residual: the
 * largest |w(L)| at the rows from the end of the slew on. */
static void measures(cl_case *c)
{
    int last_bad = -1;
    c->residual = 0.0;
    for (int i = 0; i < c->n; i++) {
        if (fabs(c->theta[i] - CL_ANGLE) > CL_SETTLE_THETA || fabs(c->tip[i]) > CL_SETTLE_TIP) last_bad = i;
        if (c->t[i] >= CL_SLEW && fabs(c->tip[i]) > c->residual) c->residual = fabs(c->tip[i]);
    }
    c->settle = last_bad < 0 ? 0.0 : last_bad + 1 < c->n ? c->t[last_bad + 1] : NAN;
    c->final_theta = c->n ? c->theta[c->n - 1] : NAN;
}

static double max_re(const double *re, int n)
{
    double v = -INFINITY;
    for (int i = 0; i < n; i++) v = re[i] > v ? re[i] : v;
    return v;
}

/* ---- the plant and the designs ------------------------------------------------------------ */

static pl_status plant_build(const pl_report *r, cl_plant *pl, pl_error *err)
{
    pl_params p = *r->p;
    for (int k = 0; k < p.n_patches; k++) p.patch[k].role = PL_PATCH_BOTH; /* driven and read */
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = PL_MODEL_AMM;
    mo.size = CL_MODES;
    mo.damping.zeta = CL_ZETA;
    mo.damping.n_modes = CL_MODES;
    pl_status st = pl_system_build(&p, &mo, &pl->s, err);
    if (st) return st;
    pl->nq = pl_system_ndof(pl->s);
    pl->n = 2 * pl->nq;
    pl->m = pl_system_ninputs(pl->s);
    pl->p = pl_system_noutputs(pl->s);
    pl->np = p.n_patches;
    size_t n = (size_t)pl->n;
    pl->A = pl_dalloc(n * (n + (size_t)pl->m + (size_t)pl->p), err);
    if (!pl->A) return PL_E_NOMEM;
    pl->B = pl->A + n * n;
    pl->C = pl->B + n * (size_t)pl->m;
    return pl_system_state_space(pl->s, PL_EXPORT_MAX_DENSE, pl->A, pl->B, pl->C, NULL, err);
}

static void plant_free(cl_plant *pl)
{
    pl_free(pl->A);
    pl_system_free(pl->s);
}

/* The designs: the LQR gain on tau and the patch voltages (Kw, mw x n), the full K (m x n) for
 * state feedback, the Kalman gain of the measurements theta, voltage:1 .. voltage:np, and the
 * LQG controller as an lti block. */
typedef struct cl_design {
    int mw, pm;
    double *Kw, *K, *L, *Ac, *Bc, *Cc, *Dc, *Cm, *kr, *ki, *gr, *gi, *lr, *li;
} cl_design;

static pl_status design(const cl_plant *pl, cl_design *d, pl_error *err)
{
    int n = pl->n, nq = pl->nq, m = pl->m, mw = 1 + pl->np, pm = 1 + pl->np;
    size_t N = (size_t)n;
    d->mw = mw;
    d->pm = pm;
    size_t MW = (size_t)mw, PM = (size_t)pm;
    /* Kw K L Ac Bc Cc Dc Cm, 4 n pole parts, 2 (2 n) of the loop; scratch Q Bw R G Qn Rn */
    size_t need = MW * N + (size_t)m * N + N * PM + N * N + N * PM + MW * N + MW * PM + PM * N +
                  8 * N + N * N + N * MW + MW * MW + 2 * N + 4 + PM * PM;
    double *w = pl_dalloc(need, err);
    if (!w) return PL_E_NOMEM;
    d->Kw = w, w += (size_t)mw * N;
    d->K = w, w += (size_t)m * N;
    d->L = w, w += N * (size_t)pm;
    d->Ac = w, w += N * N;
    d->Bc = w, w += N * (size_t)pm;
    d->Cc = w, w += (size_t)mw * N;
    d->Dc = w, w += (size_t)mw * (size_t)pm;
    d->Cm = w, w += (size_t)pm * N;
    d->kr = w, w += N;
    d->ki = w, w += N;
    d->lr = w, w += N;
    d->li = w, w += N;
    d->gr = w, w += 2 * N;
    d->gi = w, w += 2 * N;
    double *Q = w, *Bw = w + N * N, *R = Bw + N * (size_t)mw, *G = R + (size_t)mw * (size_t)mw;
    double *Qn = G + 2 * N, *Rn = Qn + 4;
    /* Q = W_theta c_theta'c_theta + W_tip c_tip'c_tip: exactly symmetric */
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            const double *C = pl->C;
            int p = pl->p;
            Q[i + N * (size_t)j] =
                CL_W_THETA * C[PL_OUT_THETA + (size_t)p * (size_t)i] * C[PL_OUT_THETA + (size_t)p * (size_t)j] +
                CL_W_TIP * C[PL_OUT_TIP + (size_t)p * (size_t)i] * C[PL_OUT_TIP + (size_t)p * (size_t)j];
        }
    for (int k = 0; k < mw; k++) { /* the inputs tau, V1 .. Vp: the first mw of the model */
        memcpy(Bw + N * (size_t)k, pl->B + N * (size_t)(PL_IN_TORQUE + k), sizeof(double) * N);
        R[k + (size_t)mw * (size_t)k] = k ? CL_R_V : CL_R_TAU;
    }
    pl_status st = pl_lqr(n, mw, pl->A, Bw, Q, R, NULL, 0.0, d->Kw, NULL, d->kr, d->ki, err);
    if (st) return st;
    for (int i = 0; i < mw; i++)
        for (int j = 0; j < n; j++)
            d->K[(size_t)(PL_IN_TORQUE + i) + (size_t)m * (size_t)j] = d->Kw[(size_t)i + (size_t)mw * (size_t)j];
    /* the filter: noise like the torque and the tip force; theta and the voltages measured */
    memcpy(G, pl->B + N * PL_IN_TORQUE, sizeof(double) * N);
    memcpy(G + N, pl->B + N * (size_t)(m - 1), sizeof(double) * N);
    Qn[0] = CL_QN_TAU, Qn[3] = CL_QN_FTIP;
    d->Cm[0] = 1.0; /* theta: the unit row of the first coordinate */
    for (int k = 1; k <= pl->np; k++) {
        char name[32];
        snprintf(name, sizeof name, "voltage:%d", k);
        pl_output *o = NULL;
        if ((st = pl_output_parse(pl->s, name, &o, err))) return st;
        const double *rq = pl_output_row(o, PL_OUTPUT_Q);
        int other =
            pl_output_row(o, PL_OUTPUT_QDOT) || pl_output_row(o, PL_OUTPUT_QDDOT) || pl_output_row(o, PL_OUTPUT_U);
        for (int j = 0; rq && j < nq; j++) d->Cm[k + (size_t)pm * (size_t)j] = rq[j];
        pl_output_free(o);
        if (!rq || other)
            return pl_fail(err, PL_E_NUMERIC, "closed loop: %s is not a function of the coordinates alone", name);
    }
    for (int k = 0; k < pm; k++) Rn[k + (size_t)pm * (size_t)k] = k ? CL_RN_V : CL_RN_THETA;
    if ((st = pl_kalman(n, 2, pm, pl->A, G, d->Cm, Qn, Rn, NULL, 0.0, d->L, NULL, d->lr, d->li, err))) return st;
    if ((st = pl_lqg(n, mw, pm, pl->A, Bw, d->Cm, NULL, d->Kw, d->L, 0.0, d->Ac, d->Bc, d->Cc, d->Dc, d->gr, d->gi,
                     err)))
        return st;
    return PL_OK;
}

/* ---- the files of the designs ----------------------------------------------------------- */

static void json_rows(pl_sbuf *b, const char *name, const double *M, int rows, int cols)
{
    pl_sb_printf(b, "  \"%s\": [", name);
    for (int i = 0; i < rows; i++) {
        pl_sb_printf(b, "%s\n    [", i ? "," : "");
        for (int j = 0; j < cols; j++) {
            if (j) pl_sb_printf(b, ", ");
            pl_sb_json_number(b, M[(size_t)i + (size_t)rows * (size_t)j] + 0.0);
        }
        pl_sb_printf(b, "]");
    }
    pl_sb_printf(b, "\n  ]");
}

static void json_names(pl_sbuf *b, const char *name, const char *const *names, int n)
{
    pl_sb_printf(b, "  \"%s\": [", name);
    for (int i = 0; i < n; i++) pl_sb_printf(b, "%s\"%s\"", i ? ", " : "", names[i]);
    pl_sb_printf(b, "]");
}

/* The measured signals of the LQG, by name: theta, voltage:1 .. voltage:np. */
static void measured_names(const cl_plant *pl, char (*buf)[PL_NAME_LEN], const char **names)
{
    snprintf(buf[0], PL_NAME_LEN, "theta");
    for (int k = 1; k <= pl->np && k <= PL_MAX_PATCHES; k++) snprintf(buf[k], PL_NAME_LEN, "voltage:%d", k % 1000);
    for (int k = 0; k <= pl->np; k++) names[k] = buf[k];
}

static pl_status write_designs(pl_report *r, const cl_plant *pl, const cl_design *d, pl_error *err)
{
    int n = pl->n, nq = pl->nq;
    char(*buf)[PL_NAME_LEN] = pl_malloc(sizeof *buf * (size_t)(n + n));
    const char **names = pl_malloc(sizeof *names * (size_t)(n + n + pl->m));
    if (!buf || !names) {
        pl_free(buf);
        pl_free(names);
        return pl_fail(err, PL_E_NOMEM, "report: out of memory");
    }
    const char **xhat = names + n, **inputs = xhat + n, *meas[PL_MAX_PATCHES + 1];
    char mbuf[PL_MAX_PATCHES + 1][PL_NAME_LEN];
    measured_names(pl, mbuf, meas);
    for (int j = 0; j < nq; j++) {
        char q[PL_NAME_LEN];
        const char *name = pl_system_dof_name(pl->s, j, q);
        snprintf(buf[j], PL_NAME_LEN, "%s", name);
        snprintf(buf[nq + j], PL_NAME_LEN, "%.10s_dot", name);
    }
    for (int j = 0; j < n; j++) {
        names[j] = buf[j];
        snprintf(buf[n + j], PL_NAME_LEN, "xhat%d", j + 1);
        xhat[j] = buf[n + j];
    }
    for (int i = 0; i < pl->m; i++) inputs[i] = pl_system_input_name(pl->s, i);
    pl_sbuf k = {0}, c = {0};
    pl_sb_printf(&k, "{\n");
    json_rows(&k, "K", d->K, pl->m, n);
    pl_sb_printf(&k, ",\n");
    json_names(&k, "state_names", names, n);
    pl_sb_printf(&k, ",\n");
    json_names(&k, "input_names", inputs, pl->m);
    pl_sb_printf(&k, "\n}\n");
    pl_sb_printf(&c, "{\n");
    json_rows(&c, "Ac", d->Ac, n, n);
    pl_sb_printf(&c, ",\n");
    json_rows(&c, "Bc", d->Bc, n, d->pm);
    pl_sb_printf(&c, ",\n");
    json_rows(&c, "Cc", d->Cc, d->mw, n);
    pl_sb_printf(&c, ",\n");
    json_rows(&c, "Dc", d->Dc, d->mw, d->pm);
    pl_sb_printf(&c, ",\n  \"Ts\": 0,\n");
    json_names(&c, "inputs", meas, d->pm);
    pl_sb_printf(&c, ",\n");
    json_names(&c, "outputs", inputs, d->mw);
    pl_sb_printf(&c, ",\n");
    json_names(&c, "state_names", xhat, n);
    pl_sb_printf(&c, "\n}\n");
    pl_status st = pl_report_write_text(r, "closed_loop_lqr.json", &k, err);
    if (!st) st = pl_report_write_text(r, "closed_loop_lqg.json", &c, err);
    pl_sb_free(&k);
    pl_sb_free(&c);
    pl_free(buf);
    pl_free(names);
    return st;
}

/* ---- the runs ------------------------------------------------------------------------------ */

static pl_status run_case(const pl_report *r, const cl_plant *pl, const cl_design *d, int which, cl_case *c,
                          pl_error *err)
{
    pl_sim_options so;
    pl_sim_options_default(&so);
    so.t_end = CL_T_END;
    so.dt_out = r->quick ? 2e-3 : 1e-3;
    so.rtol = r->quick ? 1e-6 : 1e-8;
    so.atol = r->quick ? 1e-8 : 1e-10;
    pl_controller *ctrl = NULL;
    pl_status st;
    if (which == CL_LQR) {
        st = pl_controller_state_feedback(pl->s, d->K, &ctrl, err);
    } else if (which == CL_LQG) {
        char buf[PL_MAX_PATCHES + 1][PL_NAME_LEN];
        const char *in[PL_MAX_PATCHES + 1], *out[PL_MAX_PATCHES + 1];
        measured_names(pl, buf, in);
        for (int k = 0; k < d->mw; k++) out[k] = pl_system_input_name(pl->s, PL_IN_TORQUE + k);
        st = pl_controller_lti(pl->s, pl->n, d->pm, d->mw, d->Ac, d->Bc, d->Cc, d->Dc, 0.0, in, out, NULL, &ctrl,
                               err);
    } else {
        st = pl_controller_parse(pl->s, c->spec, &ctrl, err);
    }
    pl_reference ref = {.kind = PL_REF_CYCLOID, .angle = CL_ANGLE, .t0 = 0.0, .duration = CL_SLEW};
    if (!st) st = pl_controller_set_reference(ctrl, &ref, err);
    if (!st) {
        c->cap = (int)(so.t_end / so.dt_out + 0.5) + 2;
        c->t = pl_dalloc((size_t)c->cap * 5, err);
        if (!c->t) st = PL_E_NOMEM;
    }
    if (!st) {
        c->theta = c->t + c->cap, c->tip = c->theta + c->cap, c->tau = c->tip + c->cap, c->v1 = c->tau + c->cap;
        c->np = pl->np;
        so.ctrl = ctrl;
        st = pl_simulate(pl->s, &so, collect, c, &c->stats, err);
    }
    pl_controller_free(ctrl);
    if (st) return st;
    measures(c);
    c->max_pole_re = which == CL_LQR ? max_re(d->kr, pl->n) : which == CL_LQG ? max_re(d->gr, 2 * pl->n) : NAN;
    return PL_OK;
}

/* ---- figures, table, page -------------------------------------------------------------------- */

static pl_status figure(pl_report *r, cl_case *c, const char *name, const char *title, const char *ylabel, int what,
                        pl_error *err)
{
    pl_plot_series ser[CL_NCASE + 1];
    for (int i = 0; i < CL_NCASE; i++) {
        const double *y = what == 0 ? c[i].tip : what == 1 ? c[i].theta : what == 2 ? c[i].tau : c[i].v1;
        ser[i] = (pl_plot_series){case_label[i], c[i].t, y, NULL, c[i].n, 0};
    }
    int ns = CL_NCASE;
    double *ref = NULL;
    if (what == 1) { /* the reference beside the hub angles */
        ref = pl_dalloc((size_t)c[0].n, err);
        if (!ref) return PL_E_NOMEM;
        for (int i = 0; i < c[0].n; i++) {
            double u = c[0].t[i] / CL_SLEW;
            ref[i] = u >= 1.0 ? CL_ANGLE : CL_ANGLE * (u - sin(2.0 * PL_PI * u) / (2.0 * PL_PI));
        }
        ser[ns++] = (pl_plot_series){"reference (cycloid)", c[0].t, ref, NULL, c[0].n, 0};
    }
    pl_plot_options po;
    pl_report_options_plot(r, &po);
    po.title = title;
    po.xlabel = "time t (s)";
    po.ylabel = ylabel;
    po.has_hline = what != 1;
    po.hline = 0.0;
    po.key = "below";
    char path[4400];
    pl_report_path(r, name, path, sizeof path);
    pl_error perr = {0};
    pl_status st = pl_report_figure_status(r, name, pl_plot_xy(ser, ns, &po, path, &perr), &perr, err);
    pl_free(ref);
    return st;
}

static void page(pl_report *r, const cl_plant *pl, const cl_case *c, double kp, double kd, double J)
{
    pl_sbuf *h = &r->html;
    pl_sb_printf(h, "<h2 id=\"control\">Closed loop: a rest-to-rest slew (piezolink's own results)</h2>\n");
    pl_sb_printf(
        h,
        "<p><b>These are the project's own results, not the paper's</b>: the paper stops at the open loop. "
        "The robot above turns its hub from 0 to %g rad along the cycloid &theta;<sub>ref</sub>(t) = "
        "%g (t/T - sin(2&pi;t/T)/(2&pi;)), T = %g s, and holds it to t = %g s, under four controllers. "
        "Plant: the nonlinear equations of motion (eq. 76, centripetal terms included) of the AMM with %d "
        "modes, with modal damping &zeta; = %g on every elastic mode (a small structural damping), integrated by ARKODE (ESDIRK, rtol %g, atol %g), "
        "rows every %g s. The %d patches are driven and read at once (role <i>both</i>: input V<sub>k</sub>, "
        "output voltage:k, the strain voltage); the controllers are continuous (analog), not sampled.</p>\n",
        CL_ANGLE, CL_ANGLE, CL_SLEW, CL_T_END, CL_MODES, CL_ZETA, r->quick ? 1e-6 : 1e-8, r->quick ? 1e-8 : 1e-10,
        r->quick ? 2e-3 : 1e-3, pl->np);
    pl_sb_printf(
        h,
        "<ul>\n<li>(a) joint PD <code>%s</code>: &tau; = -K<sub>P</sub> (&theta; - &theta;<sub>ref</sub>) - "
        "K<sub>D</sub> (&theta;' - &theta;'<sub>ref</sub>), K<sub>P</sub> = J&omega;<sup>2</sup> = %.6g N m/rad, "
        "K<sub>D</sub> = 2&zeta;&omega;J = %.6g N m s/rad with &omega; = %g rad/s, &zeta; = %g and the rigid-body "
        "inertia J = %.6g kg m<sup>2</sup>.</li>\n",
        c[CL_PD].spec, kp, kd, CL_PD_OMEGA, CL_PD_ZETA, J);
    pl_sb_printf(h,
                 "<li>(b) the same PD plus strain-rate feedback on every patch <code>%s</code>: V<sub>k</sub> = -G "
                 "ds<sub>k</sub>/dt, G = %g V s, s<sub>k</sub> the patch's strain (slope difference across it).</li>\n",
                 c[CL_PDSR].spec, CL_SR_GAIN);
    pl_sb_printf(
        h,
        "<li>(c) LQR on the full state x = [q; q'] (<code>pl_lqr</code>, SLICOT SB02OD): u = -K (x - "
        "x<sub>ref</sub>) on &tau; and V<sub>1</sub>..V<sub>%d</sub>, Q = %g c<sub>&theta;</sub>'c<sub>&theta;</sub> "
        "+ %g c<sub>tip</sub>'c<sub>tip</sub> (1/rad<sup>2</sup>, 1/m<sup>2</sup>), R = diag(%g, %g, ..) "
        "(1/(N m)<sup>2</sup>, 1/V<sup>2</sup>); largest real part of eig(A - BK): %.6g 1/s. Gain: "
        "<a href=\"closed_loop_lqr.json\">closed_loop_lqr.json</a> (<code>--controller "
        "state-feedback:closed_loop_lqr.json</code>).</li>\n",
        pl->np, CL_W_THETA, CL_W_TIP, CL_R_TAU, CL_R_V, c[CL_LQR].max_pole_re);
    pl_sb_printf(h,
                 "<li>(d) LQG (<code>pl_kalman</code>, <code>pl_lqg</code>): the regulator of (c) on the estimate of a "
                 "Kalman filter that measures &theta; (the hub encoder: LQG needs &theta; measured, since the patch "
                 "voltages do not see the rigid rotation) and the %d patch voltages; process noise entering like the "
                 "torque (%g N<sup>2</sup> m<sup>2</sup> s) and a tip force (%g N<sup>2</sup> s), measurement noise %g "
                 "rad<sup>2</sup> s on &theta; and %g V<sup>2</sup> s on each voltage (the simulation itself is "
                 "noise-free). Closed loop of plant and controller: largest real part %.6g 1/s. The controller "
                 "(<a href=\"closed_loop_lqg.json\">closed_loop_lqg.json</a>, an <code>lti:</code> file) measures "
                 "&theta; and the sensors voltage:1 .. voltage:%d by name. The filter knows the model, not the reference maneuver.</li>\n</ul>\n",
                 pl->np, CL_QN_TAU, CL_QN_FTIP, CL_RN_THETA, CL_RN_V, c[CL_LQG].max_pole_re, pl->np);
    pl_report_html_figure(r, "closed_loop_tip.png", "Closed loop: tip deflection w(L, t) during and after the slew.",
                          1000, 700);
    pl_report_html_figure(r, "closed_loop_theta.png", "Closed loop: hub angle against the cycloid reference.", 1000,
                          700);
    pl_report_html_figure(r, "closed_loop_torque.png", "Closed loop: hub torque.", 1000, 700);
    pl_report_html_figure(r, "closed_loop_voltage.png", "Closed loop: voltage of patch 1 (at the root).", 1000, 700);
    pl_sb_printf(
        h,
        "<table>\n<tr><th class=\"l\">controller</th><th>settling time (s)</th><th>peak residual |w(L)| for "
        "t &ge; %g s (m)</th><th>peak |V| (V)</th><th>peak |&tau;| (N m)</th><th>final &theta; (rad)</th></tr>\n",
        CL_SLEW);
    for (int i = 0; i < CL_NCASE; i++) {
        pl_sb_printf(h, "<tr><td class=\"l\">%s</td>", case_label[i]);
        if (isfinite(c[i].settle)) pl_sb_printf(h, "<td>%.4f</td>", c[i].settle);
        else pl_sb_printf(h, "<td>&gt; %g</td>", CL_T_END);
        pl_sb_printf(h, "<td>%.6g</td><td>%.6g</td><td>%.6g</td>", c[i].residual, c[i].peak_v, c[i].peak_tau);
        if (isfinite(c[i].final_theta)) pl_sb_printf(h, "<td>%.8f</td>", c[i].final_theta);
        else pl_sb_printf(h, "<td>-</td>");
        pl_sb_printf(h, "</tr>\n");
    }
    pl_sb_printf(
        h,
        "</table>\n<p class=\"note\">Settling time: the first output row from which on |&theta; - %g rad| "
        "&le; %g rad and |w(L)| &le; %g m at every row up to t = %g s. Peaks are taken over the output rows "
        "(voltage: over all patches). Table: <a href=\"closed_loop.csv\">closed_loop.csv</a>; the same "
        "numbers in summary.json (<code>closed_loop</code>). Cases (a) and (b) rerun with <code>piezolink "
        "simulate --model amm --modes %d --damping-zeta %g --damping-modes %d --set patch.K.role=both "
        "--torque 0 --controller SPEC --reference cycloid:%g,%g --t-end %g</code>, (c) and (d) with "
        "<code>--controller state-feedback:closed_loop_lqr.json</code> and <code>lti:closed_loop_lqg.json</code>.</p>\n",
        CL_ANGLE, CL_SETTLE_THETA, CL_SETTLE_TIP, CL_T_END, CL_MODES, CL_ZETA, CL_MODES, CL_ANGLE, CL_SLEW, CL_T_END);
    double ra = c[CL_PD].residual, rb = c[CL_PDSR].residual, bv = 0.0, bt = 0.0;
    for (int i = pl->nq + 1; i < pl->n; i++) { /* the elastic accelerations per volt and per N m */
        double v = pl->B[(size_t)i + (size_t)pl->n * (PL_IN_TORQUE + 1)],
               t = pl->B[(size_t)i + (size_t)pl->n * PL_IN_TORQUE];
        bv += v * v, bt += t * t;
    }
    pl_sb_printf(
        h,
        "<p class=\"note\">Reading: per volt, patch 1 accelerates the elastic coordinates %.3g times as much "
        "as the hub torque does per N m (the 2-norms of their columns of B). Strain-rate feedback changes the peak "
        "residual vibration from %.4g m to %.4g m (%+.2f%%) at a peak voltage of %.4g V, and the LQR, "
        "charged for a volt %g times less than for a newton metre, uses at most %.4g V: with these patches "
        "the torque does most of the work.</p>\n",
        bt > 0.0 ? sqrt(bv / bt) : 0.0, ra, rb, ra > 0.0 ? 100.0 * (rb - ra) / ra : 0.0, c[CL_PDSR].peak_v,
        CL_R_TAU / CL_R_V, c[CL_LQR].peak_v);
}

static void json_case(pl_sbuf *j, const cl_case *c, int i)
{
    pl_sb_printf(j, "%s\n      {\"case\": \"%s\", \"controller\": \"%s\", \"settling_time_s\": ", i ? "," : "",
                 case_key[i], c->spec);
    pl_sb_json_number(j, c->settle);
    pl_sb_printf(j, ", \"residual_tip_m\": ");
    pl_sb_json_number(j, c->residual);
    pl_sb_printf(j, ", \"peak_voltage_V\": ");
    pl_sb_json_number(j, c->peak_v);
    pl_sb_printf(j, ", \"peak_torque_Nm\": ");
    pl_sb_json_number(j, c->peak_tau);
    pl_sb_printf(j, ", \"final_theta_rad\": ");
    pl_sb_json_number(j, c->final_theta);
    pl_sb_printf(j, ", \"max_pole_re\": ");
    pl_sb_json_number(j, c->max_pole_re);
    pl_sb_printf(j, ", \"rows\": %d, \"steps\": %ld}", c->n, c->stats.steps);
}

static void summary(pl_report *r, const cl_case *c, double kp, double kd)
{
    pl_sbuf *j = &r->json;
    pl_sb_printf(
        j,
        ",\n  \"closed_loop\": {\"model\": \"amm\", \"modes\": %d, \"damping_zeta\": %.17g, "
        "\"reference\": \"cycloid:%.17g,%.17g\", \"t_end\": %.17g, \"dt_out\": %.17g, \"rtol\": %.17g, "
        "\"atol\": %.17g, \"settle_theta_rad\": %.17g, \"settle_tip_m\": %.17g,\n    \"kp\": %.17g, \"kd\": %.17g, "
        "\"strain_rate_gain_Vs\": %.17g, \"weights\": {\"theta\": %.17g, \"tip\": %.17g}, "
        "\"input_weights\": {\"tau\": %.17g, \"V\": %.17g},\n    \"process_noise\": {\"tau\": %.17g, "
        "\"F_tip\": %.17g}, \"measurement_noise\": {\"theta\": %.17g, \"voltage\": %.17g},\n    \"cases\": [",
        CL_MODES, CL_ZETA, CL_ANGLE, CL_SLEW, CL_T_END, r->quick ? 2e-3 : 1e-3, r->quick ? 1e-6 : 1e-8,
        r->quick ? 1e-8 : 1e-10, CL_SETTLE_THETA, CL_SETTLE_TIP, kp, kd, CL_SR_GAIN, CL_W_THETA, CL_W_TIP, CL_R_TAU,
        CL_R_V, CL_QN_TAU, CL_QN_FTIP, CL_RN_THETA, CL_RN_V);
    for (int i = 0; i < CL_NCASE; i++) json_case(j, &c[i], i);
    pl_sb_printf(j, "\n    ]}");
}

static pl_status table_csv(pl_report *r, const cl_case *c, pl_error *err)
{
    pl_sbuf csv = {0};
    pl_sb_printf(&csv, "case,controller,settling_time_s,residual_tip_m,peak_voltage_V,peak_torque_Nm,final_theta_rad,"
                       "max_pole_re\n");
    for (int i = 0; i < CL_NCASE; i++)
        pl_sb_printf(&csv, "%s,\"%s\",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", case_key[i], c[i].spec, c[i].settle,
                     c[i].residual, c[i].peak_v, c[i].peak_tau, c[i].final_theta, c[i].max_pole_re);
    pl_status st = pl_report_write_text(r, "closed_loop.csv", &csv, err);
    pl_sb_free(&csv);
    return st;
}

pl_status pl_report_closed_loop(pl_report *r, pl_error *err)
{
    double t0 = pl_report_clock();
    if (r->p->n_patches < 1) { /* nothing to drive or read: the chapter says so */
        pl_sb_printf(&r->html, "<h2 id=\"control\">Closed loop</h2>\n<p>Not computed: these parameters have no "
                               "patches to drive and read (the chapter compares controllers on the patches).</p>\n");
        return PL_OK;
    }
    cl_plant pl;
    memset(&pl, 0, sizeof pl);
    cl_design d;
    memset(&d, 0, sizeof d);
    cl_case c[CL_NCASE];
    memset(c, 0, sizeof c);
    double J = r->d.J_total, kp = J * CL_PD_OMEGA * CL_PD_OMEGA, kd = 2.0 * CL_PD_ZETA * CL_PD_OMEGA * J;
    snprintf(c[CL_PD].spec, sizeof c[CL_PD].spec, "pd:%.17g,%.17g,%.17g", kp, kd, CL_ANGLE);
    snprintf(c[CL_PDSR].spec, sizeof c[CL_PDSR].spec, "pd-strain-rate:%.17g,%.17g,%.17g,%.17g", kp, kd, CL_ANGLE,
             CL_SR_GAIN);
    snprintf(c[CL_LQR].spec, sizeof c[CL_LQR].spec, "state-feedback:closed_loop_lqr.json");
    snprintf(c[CL_LQG].spec, sizeof c[CL_LQG].spec, "lti:closed_loop_lqg.json");
    pl_status st = plant_build(r, &pl, err);
    if (!st) st = design(&pl, &d, err);
    if (!st) st = write_designs(r, &pl, &d, err);
    for (int i = 0; i < CL_NCASE && !st; i++) st = run_case(r, &pl, &d, i, &c[i], err);
    if (st) {
        pl_error e = *err;
        pl_fail(err, st, "closed loop: %s", e.message);
    }
    if (!st)
        st = figure(r, c, "closed_loop_tip.png", "Closed loop: tip deflection, slew 0 to 1 rad in 1 s",
                    "tip deflection w(L, t) (m)", 0, err);
    if (!st)
        st = figure(r, c, "closed_loop_theta.png", "Closed loop: hub angle", "hub angle {/Symbol q} (rad)", 1, err);
    if (!st) st = figure(r, c, "closed_loop_torque.png", "Closed loop: hub torque", "torque {/Symbol t} (N m)", 2, err);
    if (!st) st = figure(r, c, "closed_loop_voltage.png", "Closed loop: voltage of patch 1", "V_1 (V)", 3, err);
    if (!st) st = table_csv(r, c, err);
    if (!st) {
        page(r, &pl, c, kp, kd, J);
        summary(r, c, kp, kd);
        pl_report_done(r, "closed_loop_*.png (slew under PD, PD + strain rate, LQR, LQG)", t0);
    }
    for (int i = 0; i < CL_NCASE; i++) pl_free(c[i].t);
    pl_free(d.Kw);
    plant_free(&pl);
    return st;
}
