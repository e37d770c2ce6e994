/* Controller constructors (src/control): every spec and file format gives the expected block
 * (Dc, Sx, R, in against hand computations: the CLI's PD law, pl_system_outputs, slope
 * differences by finite differences of pl_system_deflection, the AMM's analytic voltage input),
 * K written with the names of pl_export parses back, and every malformed input is refused with
 * its one-line message. */
#include "support.h"

#include "controller.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- helpers ------------------------------------------------------------------------------ */

static double rnd(unsigned *state) /* deterministic values in [-1, 1] */
{
    *state = *state * 1664525u + 1013904223u;
    return (double)(*state >> 8) / (double)(1u << 23) - 1.0;
}

static char g_dir[256];

static const char *tmp_path(const char *name, char *buf, size_t len)
{
    snprintf(buf, len, "%s/%s", g_dir, name);
    return buf;
}

static int setup(void **state)
{
    (void)state;
    pl_test_tmpdir(g_dir, sizeof g_dir);
    return g_dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pl_test_rmdir(g_dir);
    return 0;
}

/* The call failed with status st and a one-line message containing `part`. */
#define assert_refused(call, status, part) assert_refused_at((call), &e, (status), (part), __FILE__, __LINE__)
static void assert_refused_at(pl_status got, const pl_error *e, pl_status want, const char *part,
                              const char *file, int line)
{
    if (got != want || e->status != want || !strstr(e->message, part) || strchr(e->message, '\n'))
        fail_msg("%s:%d: status %d (want %d), message '%s' (want it to contain '%s')", file, line, (int)got,
                 (int)want, e->message, part);
}

/* Parses spec on s, failing the test with the library's message. */
static pl_controller *parse_ok(const pl_system *s, const char *spec)
{
    pl_controller *c = NULL;
    pl_error e = {0};
    pl_status st = pl_controller_parse(s, spec, &c, &e);
    if (st != PL_OK || !c) fail_msg("%s: %s", spec, e.message);
    return c;
}

static double sx(const pl_controller *c, int i, int j)
{
    return c->Sx[(size_t)i + (size_t)c->nm * (size_t)j];
}
static double dc(const pl_controller *c, int i, int j)
{
    return c->Dc[(size_t)i + (size_t)c->nd * (size_t)j];
}

/* u = Dc (Sx x - R rho) for the controller without states. */
static void apply_static(const pl_controller *c, const double *x, const double rho[2], double *u, int nu)
{
    memset(u, 0, sizeof(double) * (size_t)nu);
    for (int j = 0; j < c->nd; j++)
        for (int i = 0; i < c->nm; i++) {
            double m = 0.0;
            if (c->full_state)
                m = x[i];
            else
                for (int l = 0; l < 2 * c->nq; l++) m += sx(c, i, l) * x[l];
            if (c->R) m -= c->R[i] * rho[0] + c->R[(size_t)c->nm + (size_t)i] * rho[1];
            u[c->in[j]] += dc(c, j, i) * m;
        }
}

/* w'(x) of q by finite differences of pl_system_deflection from inside [a, b] (dir +1: from the
 * right of x, -1: from the left), second order one-sided with Richardson extrapolation. */
static double fd_slope(const pl_system *s, const double *q, double x, int dir)
{
    double d[2];
    for (int k = 0; k < 2; k++) {
        double h = (k ? 0.5e-4 : 1e-4) * dir, w0, w1, w2;
        pl_error e;
        assert_int_equal(pl_system_deflection(s, q, x, &w0, NULL, &e), PL_OK);
        assert_int_equal(pl_system_deflection(s, q, x + h, &w1, NULL, &e), PL_OK);
        assert_int_equal(pl_system_deflection(s, q, x + 2 * h, &w2, NULL, &e), PL_OK);
        d[k] = (-3 * w0 + 4 * w1 - w2) / (2 * h);
    }
    return (4 * d[1] - d[0]) / 3;
}

/* ---- references --------------------------------------------------------------------------- */

static void reference_specs(void **state)
{
    (void)state;
    pl_reference r;
    pl_error e = {0};
    assert_int_equal(pl_reference_parse("step:1.5", &r, &e), PL_OK);
    assert_true(r.kind == PL_REF_STEP && r.angle == 1.5 && r.t0 == 0.0);
    assert_int_equal(pl_reference_parse("step:-0.5,0.25", &r, &e), PL_OK);
    assert_true(r.kind == PL_REF_STEP && r.angle == -0.5 && r.t0 == 0.25);
    assert_int_equal(pl_reference_parse("cycloid:1,2", &r, &e), PL_OK);
    assert_true(r.kind == PL_REF_CYCLOID && r.angle == 1.0 && r.duration == 2.0 && r.t0 == 0.0);
    assert_int_equal(pl_reference_parse("cycloid:1,2,0.5", &r, &e), PL_OK);
    assert_true(r.kind == PL_REF_CYCLOID && r.t0 == 0.5);
    assert_int_equal(pl_reference_parse("none", &r, &e), PL_OK);
    assert_int_equal(r.kind, PL_REF_NONE);

    pl_reference keep = {PL_REF_STEP, 7.0, 1.0, 0.0};
    r = keep;
    assert_refused(pl_reference_parse("ramp:1", &r, &e), PL_E_INVALID,
                   "ramp:1: unknown reference (allowed: none, step:ANGLE[,T0], cycloid:ANGLE,DURATION[,T0]");
    assert_refused(pl_reference_parse("step:", &r, &e), PL_E_INVALID, "step:: ANGLE is not a finite number");
    assert_refused(pl_reference_parse("step:x", &r, &e), PL_E_INVALID,
                   "step:x: ANGLE is not a finite number");
    assert_refused(pl_reference_parse("step:1,-1", &r, &e), PL_E_INVALID, "step:1,-1: T0 must be >= 0");
    assert_refused(pl_reference_parse("step:1,2,3", &r, &e), PL_E_INVALID, "step:1,2,3: too many values");
    assert_refused(pl_reference_parse("cycloid:1", &r, &e), PL_E_INVALID, "cycloid:1: DURATION is missing");
    assert_refused(pl_reference_parse("cycloid:1,0", &r, &e), PL_E_INVALID,
                   "cycloid:1,0: DURATION must be > 0");
    assert_refused(pl_reference_parse("cycloid:1,nan", &r, &e), PL_E_INVALID,
                   "cycloid:1,nan: DURATION is not a finite number");
    assert_refused(pl_reference_parse("cycloid:inf,1", &r, &e), PL_E_INVALID, "ANGLE is not a finite number");
    assert_refused(pl_reference_parse("step:1,", &r, &e), PL_E_INVALID, "step:1,: T0 is not a finite number");
    assert_refused(pl_reference_parse("step:1\n", &r, &e), PL_E_INVALID,
                   "step:1?: ANGLE is not a finite number");
    assert_true(r.kind == keep.kind && r.angle == keep.angle && r.t0 == keep.t0); /* unchanged on failure */
}

/* ---- pd ------------------------------------------------------------------------------------ */

static void check_pd(pl_model_kind kind, int size)
{
    pl_system *s = pl_test_build(NULL, kind, size);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    pl_controller *c = parse_ok(s, "pd:2,0.5,0.5,0.1");
    assert_int_equal(c->nq, n);
    assert_int_equal(c->nm, 3);
    assert_int_equal(c->nc, 0);
    assert_int_equal(c->nd, 1);
    assert_int_equal(c->in[0], PL_IN_TORQUE);
    assert_false(c->full_state);
    assert_true(c->Ts == 0.0);
    assert_true(dc(c, 0, 0) == -2.0 && dc(c, 0, 1) == -0.5 && dc(c, 0, 2) == -0.1);
    /* R: theta_ref into m0, theta_ref' into m1 */
    assert_true(c->R[0] == 1.0 && c->R[1] == 0.0 && c->R[2] == 0.0);
    assert_true(c->R[3] == 0.0 && c->R[4] == 1.0 && c->R[5] == 0.0);
    assert_true(c->ref.kind == PL_REF_STEP && c->ref.angle == 0.5 && c->ref.t0 == -INFINITY);
    /* rows: theta, theta', and the strain row equal to pl_system_outputs on every unit q */
    double *q = calloc((size_t)n, 8), *y = calloc((size_t)ny, 8), *x = calloc(2 * (size_t)n, 8),
           *u = calloc((size_t)nu, 8);
    for (int j = 0; j < 2 * n; j++) {
        assert_true(sx(c, 0, j) == (j == 0 ? 1.0 : 0.0));
        assert_true(sx(c, 1, j) == (j == n ? 1.0 : 0.0));
        if (j >= n) assert_true(sx(c, 2, j) == 0.0);
    }
    for (int j = 0; j < n; j++) {
        memset(q, 0, sizeof(double) * (size_t)n);
        q[j] = 1.0;
        pl_system_outputs(s, q, y);
        assert_rel_floor(sx(c, 2, j), y[PL_OUT_STRAIN], 1e-14, 1e-300);
    }
    /* the CLI's law on a random state: tau = KP (THETA_REF - theta) - KD theta' - KSTRAIN strain */
    unsigned seed = 7;
    for (int j = 0; j < 2 * n; j++) x[j] = 1e-3 * rnd(&seed);
    pl_system_outputs(s, x, y);
    double rho[2] = {0.5, 0.0};
    apply_static(c, x, rho, u, nu);
    double want = 2.0 * (0.5 - x[0]) - 0.5 * x[n] - 0.1 * y[PL_OUT_STRAIN];
    assert_rel(u[PL_IN_TORQUE], want, 1e-13);
    for (int j = 1; j < nu; j++) assert_true(u[j] == 0.0);
    pl_controller_free(c);
    /* without KSTRAIN the strain row stays, with zero gain */
    c = parse_ok(s, "pd:2,0.5,0");
    assert_true(dc(c, 0, 2) == 0.0);
    assert_true(c->ref.angle == 0.0);
    pl_controller_free(c);
    free(q);
    free(y);
    free(x);
    free(u);
    pl_system_free(s);
}

static void pd_amm(void **state)
{
    (void)state;
    check_pd(PL_MODEL_AMM, 4);
}
static void pd_fem(void **state)
{
    (void)state;
    check_pd(PL_MODEL_FEM, 8);
}
static void pd_fem_full(void **state)
{
    (void)state;
    check_pd(PL_MODEL_FEM_FULL, 8);
}

/* ---- strain-rate feedback ------------------------------------------------------------------ */

static void check_strain_rate(pl_model_kind kind, int size)
{
    pl_system *s = pl_test_build(NULL, kind, size);
    const pl_params *p = pl_system_params(s);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), np = p->n_patches;
    assert_int_equal(np, 4);
    /* patch 3 gets no gain: it is not driven and not measured */
    pl_controller *c = parse_ok(s, "pd-strain-rate:2,0.5,0.3,100,200,0,400");
    assert_int_equal(c->nm, 2 + 3);
    assert_int_equal(c->nd, 1 + 3);
    int want_in[4] = {0, 1, 2, 4};
    double want_g[4] = {0, 100, 200, 400};
    int patch[3] = {0, 1, 3};
    for (int j = 0; j < 4; j++) assert_int_equal(c->in[j], want_in[j]);
    assert_true(dc(c, 0, 0) == -2.0 && dc(c, 0, 1) == -0.5);
    for (int j = 1; j < 4; j++)
        for (int i = 0; i < c->nm; i++) assert_true(dc(c, j, i) == (i == j + 1 ? -want_g[j] : 0.0));
    for (int i = 2; i < c->nm; i++) assert_true(c->R[i] == 0.0 && c->R[c->nm + i] == 0.0);
    pl_derived d;
    pl_params_derive(p, &d);
    assert_true(d.h_L > 0.0); /* Table 1: c1 > c2, so s_k = -(w'(x_end) - w'(x_start)) */
    /* each measurement row acts on q' only; on a random q it is the slope difference by finite
     * differences of pl_system_deflection, taken from inside the patch */
    double *q = calloc((size_t)n, 8);
    unsigned seed = 11;
    for (int i = 0; i < n; i++) q[i] = 1e-3 * rnd(&seed);
    for (int r = 0; r < 3; r++) {
        int k = patch[r], m = 2 + r;
        double row_q = 0.0, mag = 0.0;
        for (int i = 0; i < n; i++) {
            assert_true(sx(c, m, i) == 0.0);
            row_q += sx(c, m, n + i) * q[i];
            mag += fabs(sx(c, m, n + i) * q[i]);
        }
        double fd = fd_slope(s, q, p->patch[k].x_end, -1) - fd_slope(s, q, p->patch[k].x_start, +1);
        assert_rel_floor(row_q, -fd, 1e-8, 1e-8 * mag);
    }
    /* one gain for every patch */
    pl_controller *c1 = parse_ok(s, "pd-strain-rate:2,0.5,0.3,50");
    assert_int_equal(c1->nd, 1 + np);
    for (int k = 0; k < np; k++) {
        assert_int_equal(c1->in[1 + k], 1 + k);
        assert_true(dc(c1, 1 + k, 2 + k) == -50.0);
    }
    /* the law damps: V_k = -g s_k' works against the structure, g B_k s_k^T has a positive
     * diagonal on the elastic modes (the AMM's B_k is exactly (b |h_L| / beta_L) s_k) */
    double *B = calloc((size_t)n * nu, 8);
    pl_error e;
    assert_int_equal(pl_system_dense(s, n, NULL, NULL, NULL, B, NULL, &e), PL_OK);
    pl_mode_result modes;
    assert_int_equal(pl_modes(s, 4, 1, &modes, &e), PL_OK);
    for (int k = 0; k < np; k++) {
        const double *Bk = B + (size_t)(1 + k) * n; /* the column of V_{k+1} */
        if (kind == PL_MODEL_AMM) {
            double kappa = p->b * fabs(d.h_L) / d.beta_L, mx = 0.0;
            for (int i = 0; i < n; i++) mx = fmax(mx, fabs(Bk[i]));
            for (int i = 0; i < n; i++)
                assert_rel_floor(Bk[i], kappa * sx(c1, 2 + k, n + i), 1e-11, 1e-11 * mx);
        }
        for (int mo = 1; mo < modes.count; mo++) { /* elastic modes */
            const double *phi = modes.shapes + (size_t)mo * n;
            double bphi = 0.0, sphi = 0.0;
            for (int i = 0; i < n; i++) {
                bphi += Bk[i] * phi[i];
                sphi += sx(c1, 2 + k, n + i) * phi[i];
            }
            if (fabs(sphi) > 1e-9) assert_true(bphi * sphi > 0.0);
        }
    }
    pl_mode_result_free(&modes);
    free(B);
    pl_controller_free(c1);
    pl_controller_free(c);
    free(q);
    pl_system_free(s);
}

static void strain_rate_amm(void **state)
{
    (void)state;
    check_strain_rate(PL_MODEL_AMM, 6);
}

/* The quadrature of the AMM's slope rows holds up to the last mode: at 100 modes the row is the
 * model's own voltage input B_k (analytic mode slopes, eq. 74) over b |h_L| / beta_L. */
static void strain_rate_amm_100(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 100);
    const pl_params *p = pl_system_params(s);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
    pl_controller *c = parse_ok(s, "pd-strain-rate:0,0,0,1");
    double *B = calloc((size_t)n * nu, 8);
    pl_error e;
    assert_int_equal(pl_system_dense(s, n, NULL, NULL, NULL, B, NULL, &e), PL_OK);
    pl_derived d;
    pl_params_derive(p, &d);
    double kappa = p->b * fabs(d.h_L) / d.beta_L;
    for (int k = 0; k < p->n_patches; k++) {
        const double *Bk = B + (size_t)(1 + k) * n;
        double mx = 0.0;
        for (int i = 0; i < n; i++) mx = fmax(mx, fabs(Bk[i]));
        for (int i = 0; i < n; i++) assert_rel_floor(kappa * sx(c, 2 + k, n + i), Bk[i], 1e-11, 1e-11 * mx);
    }
    free(B);
    pl_controller_free(c);
    pl_system_free(s);
}
static void strain_rate_fem(void **state)
{
    (void)state;
    check_strain_rate(PL_MODEL_FEM, 16);
}
static void strain_rate_fem_odd(void **state)
{
    (void)state;
    check_strain_rate(PL_MODEL_FEM, 7);
} /* patch ends inside elements */
static void strain_rate_fem_full(void **state)
{
    (void)state;
    check_strain_rate(PL_MODEL_FEM_FULL, 8);
}

/* ---- state feedback: arrays and files ----------------------------------------------------- */

/* A K with rows for tau, V2 and F_tip; V1, V3, V4 rows zero. Column-major nu x 2n. */
static double *test_gain(int nu, int n)
{
    double *K = calloc((size_t)nu * 2 * n, 8);
    for (int j = 0; j < 2 * n; j++) {
        K[0 + (size_t)nu * j] = 1.0 + j;
        K[2 + (size_t)nu * j] = -0.5 * j;
        K[(nu - 1) + (size_t)nu * j] = j % 2 ? 1e-3 : 0.0;
    }
    return K;
}

static void check_gain_controller(const pl_controller *c, const double *K, int nu, int n)
{
    assert_true(c->full_state);
    assert_null(c->Sx);
    assert_int_equal(c->nm, 2 * n);
    assert_int_equal(c->nc, 0);
    assert_int_equal(c->nd, 3);
    int want[3] = {0, 2, nu - 1};
    for (int j = 0; j < 3; j++) {
        assert_int_equal(c->in[j], want[j]);
        for (int i = 0; i < 2 * n; i++) assert_true(dc(c, j, i) == -K[want[j] + (size_t)nu * i]);
    }
    assert_non_null(c->R);
    for (int i = 0; i < 2 * n; i++) {
        assert_true(c->R[i] == (i == 0 ? 1.0 : 0.0));
        assert_true(c->R[2 * n + i] == (i == n ? 1.0 : 0.0));
    }
    assert_int_equal(c->ref.kind, PL_REF_NONE);
}

static void state_name(const pl_system *s, int j, char *buf)
{
    int n = pl_system_ndof(s);
    char b[PL_NAME_LEN];
    snprintf(buf, 32, "%s%s", pl_system_dof_name(s, j % n, b), j >= n ? "_dot" : "");
}

static void write_gain_csv(const pl_system *s, const double *K, const char *path, int header)
{
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    if (header) {
        fprintf(f, "input");
        for (int j = 0; j < 2 * n; j++) {
            char b[32];
            state_name(s, j, b);
            fprintf(f, ",%s", b);
        }
        fprintf(f, "\r\n");
    } else {
        fprintf(f, "# gains, rows tau .. F_tip\n\n");
    }
    for (int i = 0; i < nu; i++) {
        if (header) fprintf(f, "%s", pl_system_input_name(s, i));
        for (int j = 0; j < 2 * n; j++) fprintf(f, "%s %.17g", header || j ? "," : "", K[i + (size_t)nu * j]);
        fprintf(f, header ? "\r\n" : "\n");
    }
    fclose(f);
}

static void write_gain_json(const pl_system *s, const double *K, const char *path, int names)
{
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    cJSON *doc = cJSON_CreateObject(), *rows = cJSON_AddArrayToObject(doc, "K");
    for (int i = 0; i < nu; i++) {
        cJSON *r = cJSON_CreateArray();
        for (int j = 0; j < 2 * n; j++) cJSON_AddItemToArray(r, cJSON_CreateNumber(K[i + (size_t)nu * j]));
        cJSON_AddItemToArray(rows, r);
    }
    if (names) {
        cJSON *sn = cJSON_AddArrayToObject(doc, "state_names"),
              *in = cJSON_AddArrayToObject(doc, "input_names");
        for (int j = 0; j < 2 * n; j++) {
            char b[32];
            state_name(s, j, b);
            cJSON_AddItemToArray(sn, cJSON_CreateString(b));
        }
        for (int i = 0; i < nu; i++) cJSON_AddItemToArray(in, cJSON_CreateString(pl_system_input_name(s, i)));
    }
    char *text = cJSON_Print(doc);
    assert_int_equal(pl_test_write_file(path, text), 0);
    free(text);
    cJSON_Delete(doc);
}

/* MAT helpers: a double matrix, a cell array of names, a char matrix of names padded with blanks. */
static void mat_double(mat_t *m, const char *name, int rows, int cols, const double *v)
{
    size_t dims[2] = {(size_t)rows, (size_t)cols};
    matvar_t *x = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, (void *)v, 0);
    assert_non_null(x);
    assert_int_equal(Mat_VarWrite(m, x, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(x);
}

static void mat_cell(mat_t *m, const char *name, int n, const char *const *names)
{
    size_t dims[2] = {(size_t)n, 1};
    matvar_t *x = Mat_VarCreate(name, MAT_C_CELL, MAT_T_CELL, 2, dims, NULL, 0);
    assert_non_null(x);
    for (int i = 0; i < n; i++) {
        size_t cd[2] = {1, strlen(names[i])};
        matvar_t *c = Mat_VarCreate(NULL, MAT_C_CHAR, MAT_T_UINT8, 2, cd, (void *)names[i], 0);
        assert_non_null(c);
        Mat_VarSetCell(x, i, c);
    }
    assert_int_equal(Mat_VarWrite(m, x, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(x);
}

static void mat_charmatrix(mat_t *m, const char *name, int n, const char *const *names)
{
    size_t w = 0;
    for (int i = 0; i < n; i++) w = strlen(names[i]) > w ? strlen(names[i]) : w;
    char *data = malloc((size_t)n * w + 1);
    for (int i = 0; i < n; i++)
        for (size_t j = 0; j < w; j++) data[i + (size_t)n * j] = j < strlen(names[i]) ? names[i][j] : ' ';
    size_t dims[2] = {(size_t)n, w};
    matvar_t *x = Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UINT8, 2, dims, data, 0);
    assert_non_null(x);
    assert_int_equal(Mat_VarWrite(m, x, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(x);
    free(data);
}

static char **model_names(const pl_system *s, int states)
{
    int n = states ? 2 * pl_system_ndof(s) : pl_system_ninputs(s);
    char **v = calloc((size_t)n, sizeof *v);
    for (int i = 0; i < n; i++) {
        v[i] = calloc(32, 1);
        if (states)
            state_name(s, i, v[i]);
        else
            snprintf(v[i], 32, "%s", pl_system_input_name(s, i));
    }
    return v;
}

static void free_names(char **v, int n)
{
    for (int i = 0; i < n; i++) free(v[i]);
    free(v);
}

static void write_gain_mat(const pl_system *s, const double *K, const char *path, int names, int charmatrix)
{
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    mat_t *m = Mat_CreateVer(path, NULL, MAT_FT_MAT5);
    assert_non_null(m);
    mat_double(m, "other", 1, 1, K); /* other variables are ignored */
    mat_double(m, "K", nu, 2 * n, K);
    if (names) {
        char **sn = model_names(s, 1), **in = model_names(s, 0);
        if (charmatrix) {
            mat_charmatrix(m, "state_names", 2 * n, (const char *const *)sn);
            mat_charmatrix(m, "input_names", nu, (const char *const *)in);
        } else {
            mat_cell(m, "state_names", 2 * n, (const char *const *)sn);
            mat_cell(m, "input_names", nu, (const char *const *)in);
        }
        free_names(sn, 2 * n);
        free_names(in, nu);
    }
    Mat_Close(m);
}

static void state_feedback_formats(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    double *K = test_gain(nu, n);
    pl_controller *c = NULL;
    pl_error e = {0};
    assert_int_equal(pl_controller_state_feedback(s, K, &c, &e), PL_OK);
    check_gain_controller(c, K, nu, n);
    /* u = -K (x - x_ref) on a random state with theta_ref = 0.2 rad, theta_ref' = 0.1 rad/s */
    double x[8], u[6], rho[2] = {0.2, 0.1};
    unsigned seed = 5;
    for (int j = 0; j < 2 * n; j++) x[j] = rnd(&seed);
    apply_static(c, x, rho, u, nu);
    for (int i = 0; i < nu; i++) {
        double want = 0.0;
        for (int j = 0; j < 2 * n; j++)
            want -= K[i + (size_t)nu * j] * (x[j] - (j == 0 ? 0.2 : j == n ? 0.1 : 0.0));
        assert_rel_floor(u[i], want, 1e-14, 1e-300);
    }
    pl_controller_free(c);
    char path[320], spec[400];
    const char *files[] = {"k_named.csv", "k_plain.csv", "k.json",     "k_names.json",
                           "k.mat",       "k_names.mat", "k_char.mat", "K.JSON"};
    for (int f = 0; f < 8; f++) {
        tmp_path(files[f], path, sizeof path);
        if (f == 0 || f == 1)
            write_gain_csv(s, K, path, f == 0);
        else if (f == 2 || f == 3 || f == 7)
            write_gain_json(s, K, path, f == 3);
        else
            write_gain_mat(s, K, path, f != 4, f == 6);
        snprintf(spec, sizeof spec, "state-feedback:%s", path);
        c = parse_ok(s, spec);
        check_gain_controller(c, K, nu, n);
        pl_controller_free(c);
    }
    free(K);
    pl_system_free(s);
}

/* The names piezolink export writes, read back from its JSON and MAT files, label a K that
 * parses; rows and columns land where the names say. */
static void export_round_trip(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 4);
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    char path[320], kpath[320], spec[400];
    pl_error e = {0};
    /* JSON */
    pl_export_options o = {.format = PL_EXPORT_JSON, .max_dense_states = 0, .second_order_only = 0};
    tmp_path("model.json", path, sizeof path);
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK);
    char *text = pl_test_read_file(path, NULL);
    cJSON *doc = cJSON_Parse(text);
    free(text);
    const cJSON *sn = cJSON_GetObjectItem(doc, "state_names"), *in = cJSON_GetObjectItem(doc, "input_names");
    assert_int_equal(cJSON_GetArraySize(sn), 2 * n);
    assert_int_equal(cJSON_GetArraySize(in), nu);
    cJSON *k = cJSON_CreateObject(), *rows = cJSON_AddArrayToObject(k, "K");
    for (int i = 0; i < nu; i++) {
        cJSON *r = cJSON_CreateArray();
        for (int j = 0; j < 2 * n; j++)
            cJSON_AddItemToArray(r, cJSON_CreateNumber(i == 1 ? 10.0 * (j + 1) : 0.0));
        cJSON_AddItemToArray(rows, r);
    }
    cJSON_AddItemToObject(k, "state_names", cJSON_Duplicate(sn, 1));
    cJSON_AddItemToObject(k, "input_names", cJSON_Duplicate(in, 1));
    char *kt = cJSON_Print(k);
    tmp_path("k_export.json", kpath, sizeof kpath);
    assert_int_equal(pl_test_write_file(kpath, kt), 0);
    free(kt);
    cJSON_Delete(k);
    cJSON_Delete(doc);
    snprintf(spec, sizeof spec, "state-feedback:%s", kpath);
    pl_controller *c = parse_ok(s, spec);
    assert_int_equal(c->nd, 1);
    assert_int_equal(c->in[0], 1); /* V1 */
    for (int j = 0; j < 2 * n; j++) assert_true(dc(c, 0, j) == -10.0 * (j + 1));
    pl_controller_free(c);
    /* MAT */
    o.format = PL_EXPORT_MAT;
    tmp_path("model.mat", path, sizeof path);
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK);
    mat_t *m = Mat_Open(path, MAT_ACC_RDONLY);
    assert_non_null(m);
    matvar_t *vs = Mat_VarRead(m, "state_names"), *vi = Mat_VarRead(m, "input_names");
    assert_non_null(vs);
    assert_non_null(vi);
    Mat_Close(m);
    double *K = calloc((size_t)nu * 2 * n, 8);
    for (int j = 0; j < 2 * n; j++) K[(size_t)nu * j] = 1.0 + j; /* tau */
    tmp_path("k_export.mat", kpath, sizeof kpath);
    m = Mat_CreateVer(kpath, NULL, MAT_FT_MAT5);
    mat_double(m, "K", nu, 2 * n, K);
    assert_int_equal(Mat_VarWrite(m, vs, MAT_COMPRESSION_ZLIB), 0);
    assert_int_equal(Mat_VarWrite(m, vi, MAT_COMPRESSION_ZLIB), 0);
    Mat_Close(m);
    Mat_VarFree(vs);
    Mat_VarFree(vi);
    snprintf(spec, sizeof spec, "state-feedback:%s", kpath);
    c = parse_ok(s, spec);
    assert_int_equal(c->nd, 1);
    assert_int_equal(c->in[0], 0);
    for (int j = 0; j < 2 * n; j++) assert_true(dc(c, 0, j) == -(1.0 + j));
    pl_controller_free(c);
    free(K);
    pl_system_free(s);
}

/* ---- LTI ----------------------------------------------------------------------------------- */

/* nc = 2, inputs theta, tip, strain_dot, q2_dot; outputs V1, tau. */
static const double lti_A[4] = {-1.0, 2.0, -3.0, -4.0}, lti_B[8] = {1, 0, 0, 1, 2, 0, 0, 3};
static const double lti_C[4] = {5, 0, 0, 6}, lti_D[8] = {0.5, 0, 0, -0.25, 0, 0, 1.5, 0};
static const char *const lti_in[4] = {"theta", "tip", "strain_dot", "q2_dot"}, *const lti_out[2] = {"V1",
                                                                                                    "tau"};
static const char *const lti_states[2] = {"obs.theta", "filter_1"};

static void check_lti_controller(const pl_system *s, const pl_controller *c, double Ts, int named)
{
    int n = pl_system_ndof(s), ny = pl_system_noutputs(s);
    assert_false(c->full_state);
    assert_int_equal(c->nc, 2);
    assert_int_equal(c->nm, 4);
    assert_int_equal(c->nd, 2);
    assert_int_equal(c->in[0], 1);
    assert_int_equal(c->in[1], 0);
    assert_true(c->Ts == Ts);
    for (int i = 0; i < 4; i++) assert_true(c->Ac[i] == lti_A[i] && c->Cc[i] == lti_C[i]);
    for (int i = 0; i < 8; i++) assert_true(c->Bc[i] == lti_B[i] && c->Dc[i] == lti_D[i]);
    assert_string_equal(pl_controller_state_name(c, 0), named ? "obs.theta" : "xc1");
    assert_string_equal(pl_controller_state_name(c, 1), named ? "filter_1" : "xc2");
    assert_string_equal(pl_controller_state_name(c, 2), "");
    assert_int_equal(pl_controller_nstates(c), 2);
    /* rows: theta = e_0; tip and strain_dot from pl_system_outputs; q2_dot = e_{n+2} */
    double *q = calloc((size_t)n, 8), *y = calloc((size_t)ny, 8);
    for (int j = 0; j < n; j++) {
        memset(q, 0, sizeof(double) * (size_t)n);
        q[j] = 1.0;
        pl_system_outputs(s, q, y);
        assert_true(sx(c, 0, j) == (j == 0 ? 1.0 : 0.0) && sx(c, 0, n + j) == 0.0);
        assert_rel_floor(sx(c, 1, j), y[PL_OUT_TIP], 1e-14, 1e-300);
        assert_true(sx(c, 1, n + j) == 0.0);
        assert_true(sx(c, 2, j) == 0.0);
        assert_rel_floor(sx(c, 2, n + j), y[PL_OUT_STRAIN], 1e-14, 1e-300);
        assert_true(sx(c, 3, j) == 0.0 && sx(c, 3, n + j) == (j == 2 ? 1.0 : 0.0));
    }
    /* the reference enters theta only */
    assert_non_null(c->R);
    double wantR[8] = {1, 0, 0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 8; i++) assert_true(c->R[i] == wantR[i]);
    free(q);
    free(y);
}

static cJSON *json_matrix(const double *a, int rows, int cols)
{
    cJSON *m = cJSON_CreateArray();
    for (int i = 0; i < rows; i++) {
        cJSON *r = cJSON_CreateArray();
        for (int j = 0; j < cols; j++) cJSON_AddItemToArray(r, cJSON_CreateNumber(a[i + rows * j]));
        cJSON_AddItemToArray(m, r);
    }
    return m;
}

static void lti_formats(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    pl_controller *c = NULL;
    pl_error e = {0};
    assert_int_equal(
        pl_controller_lti(s, 2, 4, 2, lti_A, lti_B, lti_C, lti_D, 0.0, lti_in, lti_out, NULL, &c, &e), PL_OK);
    check_lti_controller(s, c, 0.0, 0);
    pl_controller_free(c);
    /* JSON, discrete */
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddItemToObject(doc, "Ac", json_matrix(lti_A, 2, 2));
    cJSON_AddItemToObject(doc, "Bc", json_matrix(lti_B, 2, 4));
    cJSON_AddItemToObject(doc, "Cc", json_matrix(lti_C, 2, 2));
    cJSON_AddItemToObject(doc, "Dc", json_matrix(lti_D, 2, 4));
    cJSON_AddNumberToObject(doc, "Ts", 0.001);
    cJSON_AddItemToObject(doc, "inputs", cJSON_CreateStringArray(lti_in, 4));
    cJSON_AddItemToObject(doc, "outputs", cJSON_CreateStringArray(lti_out, 2));
    cJSON_AddItemToObject(doc, "state_names", cJSON_CreateStringArray(lti_states, 2));
    char *text = cJSON_Print(doc);
    char path[320], spec[400];
    assert_int_equal(pl_test_write_file(tmp_path("c.json", path, sizeof path), text), 0);
    free(text);
    cJSON_Delete(doc);
    snprintf(spec, sizeof spec, "lti:%s", path);
    c = parse_ok(s, spec);
    check_lti_controller(s, c, 0.001, 1);
    pl_controller_free(c);
    /* MAT, continuous (no Ts), names as a char matrix for the inputs and cells elsewhere */
    mat_t *m = Mat_CreateVer(tmp_path("c.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "Ac", 2, 2, lti_A);
    mat_double(m, "Bc", 2, 4, lti_B);
    mat_double(m, "Cc", 2, 2, lti_C);
    mat_double(m, "Dc", 2, 4, lti_D);
    mat_charmatrix(m, "inputs", 4, lti_in);
    mat_cell(m, "outputs", 2, lti_out);
    Mat_Close(m);
    snprintf(spec, sizeof spec, "lti:%s", path);
    c = parse_ok(s, spec);
    check_lti_controller(s, c, 0.0, 0);
    pl_controller_free(c);
    /* a static gain (nc = 0) without Ac, Bc, Cc, measuring theta_dot (R column 2) */
    assert_int_equal(
        pl_test_write_file(
            tmp_path("static.json", path, sizeof path),
            "{\"Dc\": [[-3, -4]], \"inputs\": [\"theta\", \"theta_dot\"], \"outputs\": [\"tau\"]}"),
        0);
    snprintf(spec, sizeof spec, "lti:%s", path);
    c = parse_ok(s, spec);
    assert_int_equal(c->nc, 0);
    assert_null(c->Ac);
    assert_true(c->Dc[0] == -3.0 && c->Dc[1] == -4.0);
    assert_true(c->R[0] == 1.0 && c->R[1] == 0.0 && c->R[2] == 0.0 && c->R[3] == 1.0);
    assert_int_equal(pl_controller_nstates(c), 0);
    pl_controller_free(c);
    pl_system_free(s);
}

/* ---- maneuvers on controllers --------------------------------------------------------------- */

/* An lti controller measuring named sensors (theta and the patch voltages voltage:K of patches
 * with role both) against the same controller written on the coordinates q (Bc C_m, the rows of
 * the voltages from pl_output_parse): the two closed loops on the nonlinear model agree to
 * rounding. The controller: the LQG of the regulator on tau, V1 and a Kalman filter of theta
 * and the voltages (pl_lqr, pl_kalman, pl_lqg). */
typedef struct lq_rows {
    int n;
    double t[800], theta[800], tip[800], tau[800];
} lq_rows;

static int lq_keep(const pl_sim_row *r, void *user)
{
    lq_rows *k = user;
    if (k->n >= 800) return 1;
    k->t[k->n] = r->t, k->theta[k->n] = r->q[0], k->tip[k->n] = r->y[PL_OUT_TIP], k->tau[k->n] = r->u[0];
    k->n++;
    return 0;
}

static void lti_named_sensors(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    for (int k = 0; k < p.n_patches; k++) p.patch[k].role = PL_PATCH_BOTH;
    pl_system *s = pl_test_build(&p, PL_MODEL_AMM, 4);
    int nq = pl_system_ndof(s), n = 2 * nq, m = pl_system_ninputs(s), np = p.n_patches, pm = 1 + np, mw = 2;
    double *A = calloc((size_t)n * n, sizeof *A), *B = calloc((size_t)n * m, sizeof *B);
    double *C = calloc((size_t)3 * n, sizeof *C), *D = calloc((size_t)3 * m, sizeof *D);
    double Q[100 * 1] = {0}, R[4] = {1, 0, 0, 1e-8}, Bw[2 * 10], G[10], Qn[1] = {1e-2}, Cm[5 * 10] = {0},
           Rn[25] = {0}, K[2 * 10], L[10 * 5], Ac[100], Bc[50], Cc[20], Dc[10], Bq[100];
    assert_true(n == 10 && pm == 5);
    pl_error e = {0};
    assert_int_equal(pl_system_state_space(s, n, A, B, C, D, &e), PL_OK);
    for (int i = 0; i < n; i++) Bw[i] = B[i], Bw[n + i] = B[(size_t)n + i], G[i] = B[i];
    Q[0] = 1.0;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) Q[i + n * j] += 1e4 * C[1 + 3 * i] * C[1 + 3 * j]; /* tip */
    Cm[0] = 1.0;
    const char *in_named[5] = {"theta", "voltage:1", "voltage:2", "voltage:3", "voltage:4"}, *in_q[5];
    char qn[5][PL_NAME_LEN];
    for (int k = 1; k <= np; k++) {
        pl_output *o = NULL;
        assert_int_equal(pl_output_parse(s, in_named[k], &o, &e), PL_OK);
        const double *rq = pl_output_row(o, PL_OUTPUT_Q);
        assert_non_null(rq);
        assert_null(pl_output_row(o, PL_OUTPUT_U));
        for (int j = 0; j < nq; j++) Cm[k + pm * j] = rq[j];
        pl_output_free(o);
    }
    for (int k = 0; k < pm; k++) Rn[k + pm * k] = k ? 1e-4 : 1e-6;
    assert_int_equal(pl_lqr(n, mw, A, Bw, Q, R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_OK);
    assert_int_equal(pl_kalman(n, 1, pm, A, G, Cm, Qn, Rn, NULL, 0.0, L, NULL, NULL, NULL, &e), PL_OK);
    assert_int_equal(pl_lqg(n, mw, pm, A, Bw, Cm, NULL, K, L, 0.0, Ac, Bc, Cc, Dc, NULL, NULL, &e), PL_OK);
    for (int j = 0; j < nq; j++) { /* the coordinate form: Bq = Bc C_m on q */
        in_q[j] = pl_system_dof_name(s, j, qn[j]);
        for (int i = 0; i < n; i++) {
            double v = 0.0;
            for (int k = 0; k < pm; k++) v += Bc[i + n * k] * Cm[k + pm * j];
            Bq[i + n * j] = v;
        }
    }
    double Dq[10] = {0};
    const char *out[2] = {"tau", "V1"};
    pl_controller *cn = NULL, *cq = NULL;
    assert_int_equal(pl_controller_lti(s, n, pm, mw, Ac, Bc, Cc, Dc, 0.0, in_named, out, NULL, &cn, &e), PL_OK);
    assert_int_equal(pl_controller_lti(s, n, nq, mw, Ac, Bq, Cc, Dq, 0.0, in_q, out, NULL, &cq, &e), PL_OK);
    pl_reference ref = {.kind = PL_REF_CYCLOID, .angle = 1.0, .t0 = 0.0, .duration = 1.0};
    lq_rows *run[2];
    for (int k = 0; k < 2; k++) {
        pl_controller *c = k ? cq : cn;
        assert_int_equal(pl_controller_set_reference(c, &ref, &e), PL_OK);
        pl_sim_options o;
        pl_sim_options_default(&o);
        o.t_end = 1.5, o.dt_out = 2e-3, o.rtol = 1e-10, o.atol = 1e-12, o.ctrl = c;
        run[k] = calloc(1, sizeof *run[k]);
        if (pl_simulate(s, &o, lq_keep, run[k], NULL, &e)) fail_msg("simulate: %s", e.message);
    }
    assert_int_equal(run[0]->n, run[1]->n);
    assert_true(run[0]->n == 751);
    double dth = 0, dtip = 0, dtau = 0, tipmax = 0, taumax = 0;
    for (int i = 0; i < run[0]->n; i++) {
        dth = fmax(dth, fabs(run[0]->theta[i] - run[1]->theta[i]));
        dtip = fmax(dtip, fabs(run[0]->tip[i] - run[1]->tip[i]));
        dtau = fmax(dtau, fabs(run[0]->tau[i] - run[1]->tau[i]));
        tipmax = fmax(tipmax, fabs(run[1]->tip[i]));
        taumax = fmax(taumax, fabs(run[1]->tau[i]));
    }
    print_message("named sensors vs coordinates (theta(end) = %.4g): theta %.3g rad, tip %.3g of %.3g m, tau %.3g of %.3g N m\n", run[1]->theta[run[1]->n - 1], dth, dtip,
                  tipmax, dtau, taumax);
    assert_true(run[1]->theta[run[1]->n - 1] > 0.02); /* the loop follows the slew (slowly: rigid poles at 0.25 Hz) */
    assert_true(dth < 1e-12 && dtip < 1e-12 * fmax(1.0, tipmax) && dtau < 1e-12 * fmax(1.0, taumax));
    free(run[0]);
    free(run[1]);
    pl_controller_free(cn);
    pl_controller_free(cq);
    free(A);
    free(B);
    free(C);
    free(D);
    pl_system_free(s);
}

static void set_reference(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 2);
    pl_error e = {0};
    pl_reference r;
    pl_controller *c = parse_ok(s, "pd:2,0.5,1");
    assert_int_equal(pl_reference_parse("cycloid:1,1", &r, &e), PL_OK);
    assert_int_equal(pl_controller_set_reference(c, &r, &e), PL_OK);
    assert_true(c->ref.kind == PL_REF_CYCLOID && c->ref.angle == 1.0 && c->ref.duration == 1.0);
    assert_int_equal(pl_controller_set_reference(c, NULL, &e), PL_OK); /* back to THETA_REF */
    assert_true(c->ref.kind == PL_REF_STEP && c->ref.angle == 1.0 && c->ref.t0 == -INFINITY);
    assert_int_equal(pl_reference_parse("step:0.5,0.2", &r, &e), PL_OK);
    assert_refused(
        pl_controller_set_reference(c, &r, &e), PL_E_INVALID,
        "reference step:0.5,0.20000000000000001 ends at 0.5 rad but the controller's THETA_REF is 1 rad (allowed: the same final angle)");
    r = (pl_reference){PL_REF_CYCLOID, 1.0, 0.0, -1.0};
    assert_refused(pl_controller_set_reference(c, &r, &e), PL_E_INVALID,
                   "the duration must be finite and > 0 s");
    r = (pl_reference){(pl_reference_kind)9, 1.0, 0.0, 1.0};
    assert_refused(pl_controller_set_reference(c, &r, &e), PL_E_INVALID, "reference kind = 9: unknown");
    pl_controller_free(c);
    /* state feedback: any maneuver */
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    double *K = test_gain(nu, n);
    assert_int_equal(pl_controller_state_feedback(s, K, &c, &e), PL_OK);
    assert_int_equal(pl_reference_parse("step:0.5,0.2", &r, &e), PL_OK);
    assert_int_equal(pl_controller_set_reference(c, &r, &e), PL_OK);
    assert_true(c->ref.kind == PL_REF_STEP && c->ref.angle == 0.5 && c->ref.t0 == 0.2);
    pl_controller_free(c);
    free(K);
    /* an LTI that measures neither theta nor theta' */
    const char *in[1] = {"tip"}, *out[1] = {"V1"};
    double D = 1.0;
    assert_int_equal(pl_controller_lti(s, 0, 1, 1, NULL, NULL, NULL, &D, 0.0, in, out, NULL, &c, &e), PL_OK);
    assert_null(c->R);
    assert_refused(pl_controller_set_reference(c, &r, &e), PL_E_INVALID,
                   "the controller measures neither theta nor theta_dot");
    pl_controller_free(c);
    pl_system_free(s);
}

/* ---- refusals -------------------------------------------------------------------------------- */

static void bad_specs(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 2);
    pl_controller *c = (pl_controller *)&c;
    pl_error e = {0};
    assert_refused(pl_controller_parse(s, "foo:1", &c, &e), PL_E_INVALID,
                   "foo:1: unknown controller (allowed: pd:KP,KD,THETA_REF[,KSTRAIN], pd-strain-rate:");
    assert_null(c);
    assert_refused(pl_controller_parse(s, "", &c, &e), PL_E_INVALID, "controller spec is missing");
    assert_refused(pl_controller_parse(s, NULL, &c, &e), PL_E_INVALID, "controller spec is missing");
    assert_refused(pl_controller_parse(NULL, "pd:1,2,3", &c, &e), PL_E_INVALID,
                   "the system or out is missing");
    assert_refused(pl_controller_parse(s, "pd:1,2", &c, &e), PL_E_INVALID,
                   "pd:1,2: 2 values (allowed: pd:KP,KD,THETA_REF[,KSTRAIN], finite numbers)");
    assert_refused(pl_controller_parse(s, "pd:1,2,3,4,5", &c, &e), PL_E_INVALID, "pd:1,2,3,4,5: 5 values");
    assert_refused(pl_controller_parse(s, "pd:1,nan,0", &c, &e), PL_E_INVALID,
                   "pd:1,nan,0: KD is not a finite number");
    assert_refused(pl_controller_parse(s, "pd:1,2,inf", &c, &e), PL_E_INVALID,
                   "THETA_REF is not a finite number");
    assert_refused(pl_controller_parse(s, "pd:1,,3", &c, &e), PL_E_INVALID,
                   "pd:1,,3: KD is not a finite number");
    assert_refused(pl_controller_parse(s, "pd:1,2,3,x", &c, &e), PL_E_INVALID,
                   "a gain is not a finite number");
    assert_refused(pl_controller_parse(s, "pd: 1,2,3", &c, &e), PL_E_INVALID, "KP is not a finite number");
    assert_refused(pl_controller_parse(s, "pd-strain-rate:1,2,3", &c, &e), PL_E_INVALID,
                   "pd-strain-rate:1,2,3: 3 values, the model has 4 patches (allowed: 4 or 7 values");
    assert_refused(pl_controller_parse(s, "pd-strain-rate:1,2,3,4,5", &c, &e), PL_E_INVALID,
                   "5 values, the model has 4 patches");
    assert_refused(pl_controller_parse(s, "state-feedback:", &c, &e), PL_E_INVALID,
                   "state-feedback:: FILE is missing (allowed: state-feedback:FILE with .mat, .csv, .json)");
    assert_refused(pl_controller_parse(s, "state-feedback:K.txt", &c, &e), PL_E_INVALID,
                   "state-feedback:K.txt: unknown file type '.txt' (allowed: .mat, .csv, .json)");
    assert_refused(pl_controller_parse(s, "lti:c.csv", &c, &e), PL_E_INVALID,
                   "lti:c.csv: unknown file type '.csv' (allowed: .mat, .json)");
    assert_refused(pl_controller_parse(s, "lti:dir.d/c", &c, &e), PL_E_INVALID, "unknown file type ''");
    assert_null(c);
    pl_system_free(s);
    /* a model without patches has no strain-rate feedback */
    pl_params p;
    pl_params_default(&p);
    p.n_patches = 0;
    s = pl_test_build(&p, PL_MODEL_AMM, 2);
    assert_refused(pl_controller_parse(s, "pd-strain-rate:1,2,3,4", &c, &e), PL_E_INVALID,
                   "the model has no piezo patches");
    pl_system_free(s);
}

/* Writes text to name in the temporary folder, parses kind:path, expects a refusal. */
static void refuse_file(const pl_system *s, const char *kind, const char *name, const char *text,
                        pl_status status, const char *part)
{
    char path[320], spec[400], want[700];
    tmp_path(name, path, sizeof path);
    if (text) assert_int_equal(pl_test_write_file(path, text), 0);
    snprintf(spec, sizeof spec, "%s:%s", kind, path);
    snprintf(want, sizeof want, "%s%s", part[0] == ':' ? path : "", part);
    pl_controller *c = (pl_controller *)&c;
    pl_error e = {0};
    pl_status st = pl_controller_parse(s, spec, &c, &e);
    if (st != status || !strstr(e.message, want) || strchr(e.message, '\n') || c)
        fail_msg("%s: status %d (want %d), message '%s' (want '%s')", name, (int)st, (int)status, e.message,
                 want);
}

static void bad_gain_files(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 1); /* 2 coordinates, 6 inputs: K is 6 x 4 */
    const char *SF = "state-feedback";
    const char *rows6 = "1,2,3,4\n1,2,3,4\n1,2,3,4\n1,2,3,4\n1,2,3,4\n";
    char buf[600];
    refuse_file(s, SF, "missing.csv", NULL, PL_E_IO, ": cannot read: No such file or directory");
    refuse_file(s, SF, "missing.mat", NULL, PL_E_IO, ": cannot read: No such file or directory");
    refuse_file(s, SF, ".", NULL, PL_E_INVALID, "unknown file type");
    char cmd[700];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s/folder.json' '%s/folder.mat'", g_dir, g_dir);
    assert_int_equal(system(cmd), 0);
    refuse_file(s, SF, "folder.json", NULL, PL_E_IO, ": cannot read: Is a directory");
    refuse_file(s, SF, "folder.mat", NULL, PL_E_IO, ": cannot read: Is a directory");
    /* CSV */
    refuse_file(s, SF, "empty.csv", "", PL_E_INVALID, ": empty file (allowed: a header input,<state names>");
    refuse_file(s, SF, "blank.csv", " \n\r\n", PL_E_INVALID, ": empty file");
    refuse_file(s, SF, "comments.csv", "# nothing\n", PL_E_INVALID, ": no rows of gains");
    refuse_file(s, SF, "word.csv", "1,abc,3,4\n", PL_E_INVALID,
                ":1: gain 2 = 'abc': not a finite number (allowed: finite numbers)");
    refuse_file(s, SF, "nan.csv", "1,2,3,4\n1,nan,3,4\n", PL_E_INVALID,
                ":2: gain 2 = 'nan': not a finite number");
    refuse_file(s, SF, "inf.csv", "1,2,3,-inf\n", PL_E_INVALID, ":1: gain 4 = '-inf': not a finite number");
    refuse_file(s, SF, "huge.csv", "1,2,3,1e999\n", PL_E_INVALID,
                ":1: gain 4 = '1e999': not a finite number");
    refuse_file(s, SF, "emptycell.csv", "1,,3,4\n", PL_E_INVALID, ":1: gain 2 = '': not a finite number");
    refuse_file(s, SF, "ragged.csv", "1,2,3,4\n1,2,3\n", PL_E_INVALID,
                ":2: 3 gains, the first row has 4 (allowed: rows of equal length)");
    refuse_file(
        s, SF, "rows5.csv", rows6, PL_E_INVALID,
        ": K is 5 x 4, the model needs ninputs x 2 ndof = 6 x 4 (inputs tau .. F_tip, states theta .. q1_dot)");
    refuse_file(s, SF, "cols3.csv", "1,2,3\n1,2,3\n1,2,3\n1,2,3\n1,2,3\n1,2,3\n", PL_E_INVALID,
                ": K is 6 x 3, the model needs");
    refuse_file(s, SF, "header.csv", "theta,q1\n", PL_E_INVALID,
                ":1: 'theta': neither a number nor the header's 'input'");
    refuse_file(s, SF, "onlyheader.csv", "input,theta,q1,theta_dot,q1_dot\n", PL_E_INVALID,
                ": no rows of gains");
    refuse_file(s, SF, "noname.csv", "input,theta,q1,theta_dot,q1_dot\n1,2,3,4\n", PL_E_INVALID,
                ":2: '1': not an input name");
    refuse_file(s, SF, "headergap.csv", "input,theta,,theta_dot,q1_dot\n", PL_E_INVALID,
                ":1: state name 2 is empty");
    refuse_file(s, SF, "namedshort.csv", "input,theta,q1,theta_dot,q1_dot\ntau,1,2,3\n", PL_E_INVALID,
                ":2: 3 gains, the header names 4");
    const char *names_ok =
        "input,theta,q1,theta_dot,q1_dot\ntau,1,2,3,4\nV1,0,0,0,0\nV2,0,0,0,0\nV3,0,0,0,0\nV4,0,0,0,0\nF_tip,0,0,0,0\n";
    snprintf(buf, sizeof buf, "%s", names_ok);
    *strstr(buf, "q1_dot") = 'x'; /* "x1_dot" */
    refuse_file(
        s, SF, "badstate.csv", buf, PL_E_INVALID,
        ": state 4 is 'x1_dot' in the file but 'q1_dot' in the model (allowed: the order of piezolink export's state_names)");
    snprintf(buf, sizeof buf, "%s", names_ok);
    memcpy(strstr(buf, "V3"), "V9", 2);
    refuse_file(s, SF, "badinput.csv", buf, PL_E_INVALID,
                ": input 4 is 'V9' in the file but 'V3' in the model");
    refuse_file(s, SF, "fewstates.csv", "input,theta,q1,theta_dot\ntau,1,2,3\n", PL_E_INVALID,
                ": K is 1 x 3, the model needs");
    /* JSON */
    refuse_file(s, SF, "empty.json", "", PL_E_INVALID,
                ": empty file (allowed: a JSON object with K, state_names, input_names)");
    refuse_file(s, SF, "broken.json", "{\"K\": [[1, 2], [3, }", PL_E_INVALID, ": not valid JSON at byte");
    refuse_file(s, SF, "trailing.json", "{\"K\": [[1]]} x", PL_E_INVALID,
                ": text after the JSON object at byte 12");
    refuse_file(s, SF, "array.json", "[[1, 2]]", PL_E_INVALID, ": not a JSON object");
    refuse_file(s, SF, "noK.json", "{\"state_names\": [\"theta\"]}", PL_E_INVALID,
                ": variable K is missing (allowed: K, state_names, input_names)");
    refuse_file(s, SF, "unknown.json", "{\"K\": [[1]], \"Q\": 1}", PL_E_INVALID,
                ": unknown variable 'Q' (allowed: K, state_names, input_names)");
    refuse_file(s, SF, "twice.json", "{\"K\": [[1]], \"K\": [[2]]}", PL_E_INVALID, ": K is given twice");
    refuse_file(s, SF, "string.json", "{\"K\": [[1, \"2\"]]}", PL_E_INVALID,
                ": K(1,2) is not a number (allowed: finite numbers)");
    refuse_file(s, SF, "null.json", "{\"K\": [[1], [null]]}", PL_E_INVALID, ": K(2,1) is not a number");
    refuse_file(s, SF, "ragged.json", "{\"K\": [[1, 2], [3]]}", PL_E_INVALID,
                ": K row 2 has 1 values, row 1 has 2 (allowed: rows of equal length)");
    refuse_file(s, SF, "mixed.json", "{\"K\": [[1, 2], 3]}", PL_E_INVALID, ": K row 2 is not an array");
    refuse_file(s, SF, "huge.json", "{\"K\": [[1, 1e999]]}", PL_E_INVALID,
                ": K(1,2) = inf: not finite (allowed: finite numbers)");
    refuse_file(s, SF, "names.json", "{\"K\": [\"a\"]}", PL_E_INVALID,
                ": K holds names (allowed: a matrix of numbers)");
    refuse_file(s, SF, "object.json", "{\"K\": {\"a\": 1}}", PL_E_INVALID,
                ": K is neither a matrix nor a list of names");
    refuse_file(s, SF, "size.json", "{\"K\": [[1, 2, 3, 4]]}", PL_E_INVALID,
                ": K is 1 x 4, the model needs ninputs x 2 ndof = 6 x 4");
    const char *kjson = "{\"K\": [[1,2,3,4],[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0]], ";
    snprintf(buf, sizeof buf, "%s\"state_names\": [\"theta\", \"q1\", \"theta_dot\"]}", kjson);
    refuse_file(
        s, SF, "fewnames.json", buf, PL_E_INVALID,
        ": 3 state names, the model has 4 states (theta .. q1_dot, as in piezolink export's state_names)");
    snprintf(buf, sizeof buf, "%s\"input_names\": [\"tau\", \"V1\", \"V2\", \"V3\", \"V4\", \"Ftip\"]}",
             kjson);
    refuse_file(s, SF, "badinput.json", buf, PL_E_INVALID,
                ": input 6 is 'Ftip' in the file but 'F_tip' in the model");
    snprintf(buf, sizeof buf, "%s\"input_names\": [1, 2]}", kjson);
    refuse_file(s, SF, "numnames.json", buf, PL_E_INVALID,
                ": input_names holds numbers (allowed: a list of names)");
    snprintf(buf, sizeof buf, "%s\"state_names\": [\"theta\", 2]}", kjson);
    refuse_file(s, SF, "mixednames.json", buf, PL_E_INVALID, ": state_names(2) is not a string");
    snprintf(buf, sizeof buf, "%s\"state_names\": [\"a_name_much_longer_than_any_state\"]}", kjson);
    refuse_file(s, SF, "longname.json", buf, PL_E_INVALID,
                ": state_names(1) = 'a_name_much_longer_than_any_state': longer than 23 characters");
    /* in memory */
    double K[24] = {0};
    K[5] = NAN;
    pl_controller *c = NULL;
    pl_error e = {0};
    assert_refused(pl_controller_state_feedback(s, K, &c, &e), PL_E_INVALID,
                   "state-feedback: K(6,1) = nan: not finite (allowed: finite numbers)");
    K[5] = 0.0;
    K[23] = INFINITY;
    assert_refused(pl_controller_state_feedback(s, K, &c, &e), PL_E_INVALID,
                   "state-feedback: K(6,4) = inf: not finite");
    assert_refused(pl_controller_state_feedback(s, NULL, &c, &e), PL_E_INVALID,
                   "state feedback: the system, K or out is missing");
    assert_null(c);
    pl_system_free(s);
}

static void bad_mat_files(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 1);
    const char *SF = "state-feedback";
    char path[320];
    double K[24] = {1, 2, 3};
    refuse_file(s, SF, "empty.mat", "", PL_E_INVALID,
                ": empty file (allowed: a MAT file with K, state_names, input_names)");
    refuse_file(s, SF, "text.mat", "this is not a MAT file at all, only some text", PL_E_INVALID,
                ": not a MAT file (allowed: a MAT file, v5, v7 or v7.3");
    mat_t *m = Mat_CreateVer(tmp_path("noK.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "Kx", 6, 4, K);
    Mat_Close(m);
    refuse_file(s, SF, "noK.mat", NULL, PL_E_INVALID,
                ": variable K is missing (allowed: K, state_names, input_names)");
    m = Mat_CreateVer(tmp_path("case.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "k", 6, 4, K);
    Mat_Close(m);
    refuse_file(s, SF, "case.mat", NULL, PL_E_INVALID,
                ": variable 'k': names are case-sensitive (allowed: K, state_names, input_names)");
    m = Mat_CreateVer(tmp_path("size.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "K", 4, 6, K);
    Mat_Close(m);
    refuse_file(s, SF, "size.mat", NULL, PL_E_INVALID,
                ": K is 4 x 6, the model needs ninputs x 2 ndof = 6 x 4");
    K[7] = NAN;
    m = Mat_CreateVer(tmp_path("nan.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "K", 6, 4, K);
    Mat_Close(m);
    refuse_file(s, SF, "nan.mat", NULL, PL_E_INVALID, ": K(2,2) = nan: not finite (allowed: finite numbers)");
    K[7] = 0.0;
    m = Mat_CreateVer(tmp_path("char.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    const char *word[1] = {"gains"};
    mat_cell(m, "K", 1, word);
    Mat_Close(m);
    refuse_file(s, SF, "char.mat", NULL, PL_E_INVALID, ": K holds names (allowed: a matrix of numbers)");
    m = Mat_CreateVer(tmp_path("int.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    int ik[24] = {0};
    size_t dims[2] = {6, 4};
    matvar_t *v = Mat_VarCreate("K", MAT_C_INT32, MAT_T_INT32, 2, dims, ik, 0);
    Mat_VarWrite(m, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
    Mat_Close(m);
    refuse_file(s, SF, "int.mat", NULL, PL_E_INVALID,
                ": K is not a real double matrix (allowed: a real double matrix)");
    m = Mat_CreateVer(tmp_path("names.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "K", 6, 4, K);
    const char *sn[4] = {"theta", "q1", "theta_dot", "q2_dot"};
    mat_cell(m, "state_names", 4, sn);
    Mat_Close(m);
    refuse_file(s, SF, "names.mat", NULL, PL_E_INVALID,
                ": state 4 is 'q2_dot' in the file but 'q1_dot' in the model");
    pl_system_free(s);
}

static void bad_lti_files(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 2);
    const char *L = "lti";
    const char *io = "\"inputs\": [\"theta\"], \"outputs\": [\"tau\"]";
    char buf[600];
    refuse_file(
        s, L, "empty.json", "", PL_E_INVALID,
        ": empty file (allowed: a JSON object with Ac, Bc, Cc, Dc, Ts, inputs, outputs, state_names)");
    refuse_file(s, L, "noDc.json", "{\"inputs\": [\"theta\"], \"outputs\": [\"tau\"]}", PL_E_INVALID,
                ": variable Dc is missing");
    refuse_file(s, L, "noin.json", "{\"Dc\": [[1]], \"outputs\": [\"tau\"]}", PL_E_INVALID,
                ": variable inputs is missing");
    refuse_file(s, L, "noout.json", "{\"Dc\": [[1]], \"inputs\": [\"theta\"]}", PL_E_INVALID,
                ": variable outputs is missing");
    refuse_file(s, L, "emptyout.json", "{\"Dc\": [], \"inputs\": [\"theta\"], \"outputs\": []}", PL_E_INVALID,
                ": outputs is empty");
    snprintf(buf, sizeof buf, "{\"Ac\": [[1, 2]], \"Dc\": [[1]], %s}", io);
    refuse_file(s, L, "nonsquare.json", buf, PL_E_INVALID, ": Ac is 1 x 2 (allowed: a square matrix)");
    snprintf(buf, sizeof buf, "{\"Ac\": [[1]], \"Bc\": [[1, 2]], \"Cc\": [[1]], \"Dc\": [[1]], %s}", io);
    refuse_file(s, L, "Bc.json", buf, PL_E_INVALID,
                ": Bc is 1 x 2, expected nc x nm (nc from Ac, nm inputs) = 1 x 1");
    snprintf(buf, sizeof buf, "{\"Ac\": [[1]], \"Bc\": [[1]], \"Dc\": [[1]], %s}", io);
    refuse_file(s, L, "noCc.json", buf, PL_E_INVALID, ": variable Cc is missing");
    snprintf(buf, sizeof buf, "{\"Dc\": [[1, 2]], %s}", io);
    refuse_file(s, L, "Dc.json", buf, PL_E_INVALID,
                ": Dc is 1 x 2, expected nd x nm (nd outputs, nm inputs) = 1 x 1");
    snprintf(buf, sizeof buf, "{\"Dc\": [[1]], \"Ts\": -1, %s}", io);
    refuse_file(s, L, "Ts.json", buf, PL_E_INVALID,
                ": Ts = -1 (allowed: 0 for a continuous controller, > 0 s for a discrete one)");
    snprintf(buf, sizeof buf, "{\"Dc\": [[1]], \"Ts\": [1, 2], %s}", io);
    refuse_file(s, L, "Ts2.json", buf, PL_E_INVALID, ": Ts is not one number");
    snprintf(buf, sizeof buf, "{\"Dc\": [[1]], \"ts\": 0.1, %s}", io);
    refuse_file(s, L, "tscase.json", buf, PL_E_INVALID,
                ": unknown variable 'ts' (allowed: Ac, Bc, Cc, Dc, Ts, inputs, outputs, state_names)");
    refuse_file(
        s, L, "badin.json", "{\"Dc\": [[1]], \"inputs\": [\"omega\"], \"outputs\": [\"tau\"]}", PL_E_INVALID,
        ": inputs(1) = 'omega': not a signal of the model (allowed: theta, tip, strain, an output + _dot, a state theta .. q2_dot, or a named output of the state: voltage:K of a sensor patch, strain@X, hub_rate, tip_abs, charge:K)");
    /* named outputs: one of the acceleration or the inputs cannot be measured (an algebraic loop),
     * a bad patch or position gets the output's own reason */
    static const struct {
        const char *file, *input, *why;
    } named[] = {
        {"acc.json", "tip_acc",
         ": inputs(1) = 'tip_acc': depends on the acceleration q'' (allowed: a signal of the state x = [q; q'] alone)"},
        {"vact.json", "voltage:1", ": inputs(1): output 'voltage:1': patch 1 is an actuator, its voltage is the input V1"},
        {"v9.json", "voltage:9", ": inputs(1): output 'voltage:9': no patch 9 (allowed: K = 1 to 4, the patches)"},
        {"v0.json", "voltage:01", ": inputs(1): output 'voltage:01': '01' is not a patch number"},
        {"sx.json", "strain@9", ": inputs(1): output 'strain@9': x = 9 m is beyond the tip"},
        {"sn.json", "strain@x", ": inputs(1): output 'strain@x': 'x' is not a number"},
        {"ctl.json", "volt\\u0001:1", ": inputs(1) = 'volt?:1': not a signal of the model"},
    };
    for (size_t k = 0; k < sizeof named / sizeof named[0]; k++) {
        snprintf(buf, sizeof buf, "{\"Dc\": [[1]], \"inputs\": [\"%s\"], \"outputs\": [\"tau\"]}", named[k].input);
        refuse_file(s, L, named[k].file, buf, PL_E_INVALID, named[k].why);
    }
    refuse_file(s, L, "badout.json", "{\"Dc\": [[1]], \"inputs\": [\"theta\"], \"outputs\": [\"V5\"]}",
                PL_E_INVALID,
                ": outputs(1) = 'V5': not an input of the model (allowed: tau, V1, V2, V3, V4, F_tip)");
    refuse_file(
        s, L, "twice.json", "{\"Dc\": [[1], [2]], \"inputs\": [\"theta\"], \"outputs\": [\"tau\", \"tau\"]}",
        PL_E_INVALID, ": outputs(2) = 'tau' drives the same input as outputs(1) (allowed: each input once)");
    snprintf(buf, sizeof buf,
             "{\"Ac\": [[1]], \"Bc\": [[1]], \"Cc\": [[1]], \"Dc\": [[1]], \"state_names\": [\"a,b\"], %s}",
             io);
    refuse_file(s, L, "statename.json", buf, PL_E_INVALID,
                ": state_names(1) = 'a,b' (allowed: 1 to 15 letters, digits, '_' or '.')");
    snprintf(
        buf, sizeof buf,
        "{\"Ac\": [[1, 0], [0, 1]], \"Bc\": [[1], [1]], \"Cc\": [[1, 1]], \"Dc\": [[1]], \"state_names\": [\"x\", \"x\"], %s}",
        io);
    refuse_file(s, L, "samename.json", buf, PL_E_INVALID,
                ": state_names(2) = 'x' repeats state_names(1) (allowed: distinct names)");
    snprintf(
        buf, sizeof buf,
        "{\"Ac\": [[1]], \"Bc\": [[1]], \"Cc\": [[1]], \"Dc\": [[1]], \"state_names\": [\"x\", \"y\"], %s}",
        io);
    refuse_file(s, L, "countnames.json", buf, PL_E_INVALID, ": 2 state_names for 1 states");
    snprintf(buf, sizeof buf, "{\"Ac\": [[1e999]], \"Bc\": [[1]], \"Cc\": [[1]], \"Dc\": [[1]], %s}", io);
    refuse_file(s, L, "inf.json", buf, PL_E_INVALID, ": Ac(1,1) = inf: not finite");
    /* MAT */
    char path[320];
    double one = 1.0, nan = NAN;
    mat_t *m = Mat_CreateVer(tmp_path("nan.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    const char *in[1] = {"theta"}, *out[1] = {"tau"};
    mat_double(m, "Ac", 1, 1, &one);
    mat_double(m, "Bc", 1, 1, &nan);
    mat_double(m, "Cc", 1, 1, &one);
    mat_double(m, "Dc", 1, 1, &one);
    mat_cell(m, "inputs", 1, in);
    mat_cell(m, "outputs", 1, out);
    Mat_Close(m);
    refuse_file(s, L, "nan.mat", NULL, PL_E_INVALID, ": Bc(1,1) = nan: not finite");
    m = Mat_CreateVer(tmp_path("noio.mat", path, sizeof path), NULL, MAT_FT_MAT5);
    mat_double(m, "Dc", 1, 1, &one);
    mat_cell(m, "Inputs", 1, in);
    Mat_Close(m);
    refuse_file(s, L, "noio.mat", NULL, PL_E_INVALID, ": variable 'Inputs': names are case-sensitive");
    /* in memory */
    pl_controller *c = NULL;
    pl_error e = {0};
    double D = 1.0;
    assert_refused(pl_controller_lti(s, 0, 1, 0, NULL, NULL, NULL, &D, 0.0, in, out, NULL, &c, &e),
                   PL_E_INVALID,
                   "lti: nc = 0, nm = 1, nd = 0 (allowed: nc >= 0, nm >= 0, nd >= 1 driven input)");
    assert_refused(pl_controller_lti(s, 1, 1, 1, NULL, NULL, NULL, &D, 0.0, in, out, NULL, &c, &e),
                   PL_E_INVALID, "lti: a matrix or a list of names is missing");
    assert_refused(pl_controller_lti(s, 0, 1, 1, NULL, NULL, NULL, &D, NAN, in, out, NULL, &c, &e),
                   PL_E_INVALID, "lti: Ts = nan");
    assert_null(c);
    pl_system_free(s);
}

/* ---- allocation failures ------------------------------------------------------------------- */

typedef struct counter {
    long calls, fail_at, live;
} counter;

static void *count_alloc(size_t size, void *user)
{
    counter *c = user;
    if (++c->calls == c->fail_at) return NULL;
    void *p = malloc(size);
    if (p) c->live++;
    return p;
}

static void count_free(void *p, void *user)
{
    counter *c = user;
    if (p) c->live--;
    free(p);
}

/* Failing the k-th allocation of every constructor, for every k, gives PL_E_NOMEM, *out NULL and
 * every allocation back. */
static void allocation_failures(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 4);
    int nu = pl_system_ninputs(s), n = pl_system_ndof(s);
    double *K = test_gain(nu, n);
    char csv[320], json[320], mat[320], lti[320];
    write_gain_csv(s, K, tmp_path("alloc.csv", csv, sizeof csv), 1);
    write_gain_json(s, K, tmp_path("alloc.json", json, sizeof json), 1);
    write_gain_mat(s, K, tmp_path("alloc.mat", mat, sizeof mat), 1, 0);
    assert_int_equal(pl_test_write_file(tmp_path("alloc_lti.json", lti, sizeof lti),
                                        "{\"Ac\": [[-1]], \"Bc\": [[1, 1]], \"Cc\": [[2]], \"Dc\": [[0, 1]], "
                                        "\"inputs\": [\"tip\", \"v2_dot\"], \"outputs\": [\"V3\"]}"),
                     0);
    char specs[7][400];
    snprintf(specs[0], sizeof specs[0], "pd:1,2,3,4");
    snprintf(specs[1], sizeof specs[1], "pd-strain-rate:1,2,3,4");
    snprintf(specs[2], sizeof specs[2], "state-feedback:%s", csv);
    snprintf(specs[3], sizeof specs[3], "state-feedback:%s", json);
    snprintf(specs[4], sizeof specs[4], "state-feedback:%s", mat);
    snprintf(specs[5], sizeof specs[5], "lti:%s", lti);
    snprintf(specs[6], sizeof specs[6], "(in memory)");
    counter cnt;
    for (int k = 0; k < 7; k++) {
        for (long fail = 1;; fail++) {
            memset(&cnt, 0, sizeof cnt);
            cnt.fail_at = fail;
            pl_set_allocator(count_alloc, count_free, &cnt);
            pl_controller *c = (pl_controller *)&c;
            pl_error e = {0};
            pl_status st =
                k < 6 ? pl_controller_parse(s, specs[k], &c, &e) : pl_controller_state_feedback(s, K, &c, &e);
            pl_controller_free(st ? NULL : c);
            pl_set_allocator(NULL, NULL, NULL);
            if (cnt.live != 0)
                fail_msg("%s, allocation %ld failing: %ld allocations not freed", specs[k], fail, cnt.live);
            if (st == PL_OK) {
                assert_true(fail > cnt.calls &&
                            fail > 2); /* every allocation was tried, and there were some */
                break;
            }
            if (st != PL_E_NOMEM || c != NULL || !e.message[0])
                fail_msg("%s, allocation %ld failing: status %d, message '%s'", specs[k], fail, (int)st,
                         e.message);
        }
    }
    free(K);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(reference_specs),
        cmocka_unit_test(pd_amm),
        cmocka_unit_test(pd_fem),
        cmocka_unit_test(pd_fem_full),
        cmocka_unit_test(strain_rate_amm),
        cmocka_unit_test(strain_rate_amm_100),
        cmocka_unit_test(strain_rate_fem),
        cmocka_unit_test(strain_rate_fem_odd),
        cmocka_unit_test(strain_rate_fem_full),
        cmocka_unit_test(state_feedback_formats),
        cmocka_unit_test(export_round_trip),
        cmocka_unit_test(lti_formats),
        cmocka_unit_test(lti_named_sensors),
        cmocka_unit_test(set_reference),
        cmocka_unit_test(bad_specs),
        cmocka_unit_test(bad_gain_files),
        cmocka_unit_test(bad_mat_files),
        cmocka_unit_test(bad_lti_files),
        cmocka_unit_test(allocation_failures),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
