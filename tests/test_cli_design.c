/* piezolink design lqr|kalman|lqg and reduce, run as a user would, against references computed
 * here: the LQR and Kalman gains satisfy the optimality conditions of their Riccati equations
 * (the cost of the written gain solved as a Lyapunov or Stein equation by Kronecker products,
 * whose own optimal gain must be the written one), the reported poles are the eigenvalues of the
 * closed loop, the files read back through pl_controller_parse (state-feedback: and lti:) to the
 * same numbers and names, the LQG controller is A - B K - L C of the lqr and kalman commands'
 * gains, and the reduced model stays within its error bound on a frequency grid with the rigid
 * mode kept; the full FEM's designs, made on its condensed model, against the reduced FEM's, the
 * eigenvalues of its full closed loop and the nonlinear runs; every refusal is one line, exit
 * status 2 and no file. */
#include "support.h"

#include "controller.h"

#include <cjson/cJSON.h>
#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define AT(a, ld, i, j) ((a)[(size_t)(i) + (size_t)(ld) * (size_t)(j)])

static char g_out[1 << 20], g_err[1 << 14];

/* Runs the CLI in dir with the arguments (printf-style). */
static int cli(const char *dir, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int cli(const char *dir, const char *fmt, ...)
{
    char args[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    return pl_test_cli_env(dir, "OPENBLAS_NUM_THREADS=1", args, g_out, sizeof g_out, g_err, sizeof g_err);
}

static double *dnew(size_t n)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    assert_non_null(p);
    return p;
}

/* c = op(a) op(b) (r x c_), op = transpose when ta/tb. */
static void mul(int r, int c_, int k, const double *a, int ta, const double *b, int tb, double *c)
{
    for (int j = 0; j < c_; j++)
        for (int i = 0; i < r; i++) {
            double s = 0.0;
            for (int l = 0; l < k; l++)
                s += (ta ? AT(a, k, l, i) : AT(a, r, i, l)) * (tb ? AT(b, c_, j, l) : AT(b, k, l, j));
            AT(c, r, i, j) = s;
        }
}

static double fro(const double *a, size_t n)
{
    double s = 0.0;
    for (size_t k = 0; k < n; k++) s += a[k] * a[k];
    return sqrt(s);
}

static double rel_diff(const double *a, const double *b, size_t n)
{
    double d = 0.0;
    for (size_t k = 0; k < n; k++) d += (a[k] - b[k]) * (a[k] - b[k]);
    return sqrt(d) / fro(b, n);
}

/* ---- files --------------------------------------------------------------------------------- */

/* Matrix `name` of a MAT file (NULL when absent); its size in rows, cols. */
static double *mat_matrix(const char *path, const char *name, int *rows, int *cols)
{
    mat_t *mat = Mat_Open(path, MAT_ACC_RDONLY);
    assert_non_null(mat);
    matvar_t *v = Mat_VarRead(mat, name);
    double *out = NULL;
    if (v) {
        assert_int_equal(v->class_type, MAT_C_DOUBLE);
        assert_int_equal(v->rank, 2);
        *rows = (int)v->dims[0];
        *cols = (int)v->dims[1];
        out = dnew(v->dims[0] * v->dims[1]);
        memcpy(out, v->data, v->dims[0] * v->dims[1] * sizeof(double));
        Mat_VarFree(v);
    }
    Mat_Close(mat);
    return out;
}

/* Cell array of names `name` of a MAT file: its entries must be want[0..n-1]. */
static void mat_names(const char *path, const char *name, int n, const char *const *want)
{
    mat_t *mat = Mat_Open(path, MAT_ACC_RDONLY);
    assert_non_null(mat);
    matvar_t *v = Mat_VarRead(mat, name);
    assert_non_null(v);
    assert_int_equal(v->class_type, MAT_C_CELL);
    assert_int_equal((int)(v->dims[0] * v->dims[1]), n);
    for (int i = 0; i < n; i++) {
        matvar_t *c = Mat_VarGetCell(v, i);
        assert_non_null(c);
        char buf[64] = "";
        size_t len = c->dims[1] < sizeof buf - 1 ? c->dims[1] : sizeof buf - 1;
        memcpy(buf, c->data, len);
        assert_string_equal(buf, want[i]);
    }
    Mat_VarFree(v);
    Mat_Close(mat);
}

static cJSON *json_file(const char *path)
{
    char *text = pl_test_read_file(path, NULL);
    assert_non_null(text);
    cJSON *doc = cJSON_Parse(text);
    free(text);
    assert_non_null(doc);
    return doc;
}

/* A JSON array of rows as a rows x cols column-major matrix. */
static double *json_rows(const cJSON *a, int rows, int cols)
{
    assert_int_equal(cJSON_GetArraySize(a), rows);
    double *m = dnew((size_t)rows * (size_t)cols);
    for (int i = 0; i < rows; i++) {
        const cJSON *r = cJSON_GetArrayItem(a, i);
        assert_int_equal(cJSON_GetArraySize(r), cols);
        for (int j = 0; j < cols; j++) AT(m, rows, i, j) = cJSON_GetArrayItem(r, j)->valuedouble;
    }
    return m;
}

/* ---- the plant, as the test builds it ------------------------------------------------------ */

typedef struct plant {
    pl_system *s;
    int nq, n, m, p;
    double *A, *B, *C, *D;
    char state[256][24];
} plant;

static void plant_build(plant *pl, pl_model_kind kind, int size, double beta)
{
    pl_params p;
    pl_params_default(&p);
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    o.damping.beta = beta;
    pl_error e = {0};
    assert_int_equal(pl_system_build(&p, &o, &pl->s, &e), PL_OK);
    pl->nq = pl_system_ndof(pl->s);
    pl->n = 2 * pl->nq;
    pl->m = pl_system_ninputs(pl->s);
    pl->p = pl_system_noutputs(pl->s);
    assert_true(pl->n <= 256);
    pl->A = dnew((size_t)pl->n * pl->n);
    pl->B = dnew((size_t)pl->n * pl->m);
    pl->C = dnew((size_t)pl->p * pl->n);
    pl->D = dnew((size_t)pl->p * pl->m);
    assert_int_equal(pl_system_state_space(pl->s, pl->n, pl->A, pl->B, pl->C, pl->D, &e), PL_OK);
    for (int j = 0; j < pl->n; j++) {
        char b[PL_NAME_LEN];
        snprintf(pl->state[j], sizeof pl->state[j], "%s%s", pl_system_dof_name(pl->s, j % pl->nq, b),
                 j >= pl->nq ? "_dot" : "");
    }
}

static void plant_free(plant *pl)
{
    free(pl->A), free(pl->B), free(pl->C), free(pl->D);
    pl_system_free(pl->s);
}

/* Q = sum over (output k, weight w) of w C_k' C_k. */
static double *output_weight(const plant *pl, int count, const int *k, const double *w)
{
    double *Q = dnew((size_t)pl->n * pl->n);
    for (int t = 0; t < count; t++)
        for (int j = 0; j < pl->n; j++)
            for (int i = 0; i < pl->n; i++)
                AT(Q, pl->n, i, j) += w[t] * AT(pl->C, pl->p, k[t], i) * AT(pl->C, pl->p, k[t], j);
    return Q;
}

/* X of  F' X + X F + W = 0  (discrete: X = F' X F + W) by the Kronecker form, n^2 unknowns. */
static void lyapunov(int n, const double *F, const double *W, int discrete, double *X)
{
    size_t N = (size_t)n * n;
    double *M = dnew(N * N);
    lapack_int *piv = calloc(N, sizeof *piv);
    assert_non_null(piv);
    /* vec(F' X) = (I kron F') vec X, vec(X F) = (F' kron I) vec X, vec(F' X F) = (F' kron F') vec X */
    for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++)     /* row index a + n b of vec X */
            for (int c = 0; c < n; c++)
                for (int d = 0; d < n; d++) { /* column index c + n d */
                    double v;
                    if (discrete) v = (a == c && b == d ? 1.0 : 0.0) - AT(F, n, c, a) * AT(F, n, d, b);
                    else v = (b == d ? AT(F, n, c, a) : 0.0) + (a == c ? AT(F, n, d, b) : 0.0);
                    M[(size_t)(a + n * b) + N * (size_t)(c + n * d)] = v;
                }
    for (size_t k = 0; k < N; k++) X[k] = discrete ? W[k] : -W[k];
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, (lapack_int)N, 1, M, (lapack_int)N, piv, X, (lapack_int)N), 0);
    for (int i = 0; i < n; i++) /* symmetric part */
        for (int j = 0; j < i; j++) AT(X, n, i, j) = AT(X, n, j, i) = 0.5 * (AT(X, n, i, j) + AT(X, n, j, i));
    free(M);
    free(piv);
}

/* The regulator gain that is optimal for the cost of the given gain K (mw x n on the columns Bw,
 * weight Q, R diagonal r): P from  Acl' P + P Acl + Q + K' R K = 0 (discrete: the Stein form),
 * Acl = A - Bw K, then K* = R^-1 Bw' P (discrete: (R + Bw' P Bw)^-1 Bw' P A). Returns
 * ||K* - K|| / ||K||: zero for the LQR gain (its Riccati solution is P). */
static double kleinman_defect(int n, int mw, const double *A, const double *Bw, const double *Q, const double *r,
                              const double *K, int discrete)
{
    size_t nn = (size_t)n * n;
    double *Acl = dnew(nn), *W = dnew(nn), *P = dnew(nn), *BK = dnew(nn), *PB = dnew((size_t)n * mw),
           *Ks = dnew((size_t)mw * n);
    mul(n, n, mw, Bw, 0, K, 0, BK);
    for (size_t k = 0; k < nn; k++) Acl[k] = A[k] - BK[k];
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double s = AT(Q, n, i, j);
            for (int l = 0; l < mw; l++) s += AT(K, mw, l, i) * r[l] * AT(K, mw, l, j);
            AT(W, n, i, j) = s;
        }
    lyapunov(n, Acl, W, discrete, P);
    mul(n, mw, n, P, 0, Bw, 0, PB); /* P Bw */
    if (!discrete) {
        for (int l = 0; l < mw; l++)
            for (int j = 0; j < n; j++) AT(Ks, mw, l, j) = AT(PB, n, j, l) / r[l];
    } else {
        /* (R + Bw' P Bw) K* = Bw' P A */
        double *H = dnew((size_t)mw * mw), *rhs = dnew((size_t)mw * n);
        lapack_int *piv = calloc((size_t)mw, sizeof *piv);
        mul(mw, mw, n, Bw, 1, PB, 0, H);
        for (int l = 0; l < mw; l++) AT(H, mw, l, l) += r[l];
        mul(mw, n, n, PB, 1, A, 0, rhs);
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, mw, n, H, mw, piv, rhs, mw), 0);
        memcpy(Ks, rhs, sizeof(double) * (size_t)mw * n);
        free(H), free(rhs), free(piv);
    }
    double d = rel_diff(Ks, K, (size_t)mw * n);
    free(Acl), free(W), free(P), free(BK), free(PB), free(Ks);
    return d;
}

/* Sorted eigenvalues (modulus, then imaginary part), as the reports list them. */
static int cmp_pole(const void *a, const void *b)
{
    const double *x = a, *y = b;
    double mx = hypot(x[0], x[1]), my = hypot(y[0], y[1]);
    if (mx != my) return mx < my ? -1 : 1;
    return (x[1] > y[1]) - (x[1] < y[1]);
}

static void eig_sorted(int n, const double *a, double *pairs)
{
    double *c = dnew((size_t)n * n), *wr = dnew((size_t)n), *wi = dnew((size_t)n);
    memcpy(c, a, sizeof(double) * (size_t)n * n);
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, c, n, wr, wi, NULL, 1, NULL, 1), 0);
    for (int k = 0; k < n; k++) pairs[2 * k] = wr[k], pairs[2 * k + 1] = wi[k];
    qsort(pairs, (size_t)n, 2 * sizeof *pairs, cmp_pole);
    free(c), free(wr), free(wi);
}

/* The reported poles (JSON array "key" of the report; z in discrete time, sample time Ts) against
 * eig(F). */
static void check_poles(const cJSON *doc, const char *key, int n, const double *F, double Ts)
{
    int discrete = Ts > 0.0;
    const cJSON *arr = cJSON_GetObjectItem(doc, key);
    assert_int_equal(cJSON_GetArraySize(arr), n);
    double *ref = dnew(2 * (size_t)n), big = 0.0, worst = 0.0;
    eig_sorted(n, F, ref);
    for (int k = 0; k < n; k++) big = fmax(big, hypot(ref[2 * k], ref[2 * k + 1]));
    for (int k = 0; k < n; k++) {
        const cJSON *p = cJSON_GetArrayItem(arr, k);
        double re = cJSON_GetObjectItem(p, discrete ? "z_re" : "re")->valuedouble;
        double im = cJSON_GetObjectItem(p, discrete ? "z_im" : "im")->valuedouble;
        worst = fmax(worst, hypot(re - ref[2 * k], im - ref[2 * k + 1]));
        double sr = cJSON_GetObjectItem(p, "re")->valuedouble, si = cJSON_GetObjectItem(p, "im")->valuedouble;
        double w = cJSON_GetObjectItem(p, "omega_rad_s")->valuedouble;
        assert_rel(w, hypot(sr, si), 1e-14);
        assert_rel(cJSON_GetObjectItem(p, "freq_hz")->valuedouble, w / 6.28318530717958647692, 1e-14);
        assert_rel(cJSON_GetObjectItem(p, "damping")->valuedouble, -sr / w, 1e-14);
        assert_true(sr < 0.0); /* stable */
        if (discrete) assert_rel_floor(exp(sr * Ts), hypot(re, im), 1e-12, 1.0);
    }
    assert_true(worst <= 1e-9 * big);
    free(ref);
}

/* ---- LQR ------------------------------------------------------------------------------------ */

#define WEIGHT_ARGS "--model amm --modes 4 --weight theta=1 --weight tip=1e4 --input-weight tau=1"
#define LQR_ARGS "design lqr " WEIGHT_ARGS

/* The documented example (docs/control.md) in the three formats: the same K, optimal, its poles,
 * readable by pl_controller_parse as state-feedback:FILE with the driven input tau only. */
static void lqr_files_round_trip(void **state)
{
    (void)state;
    char dir[256], path[512], spec[600];
    pl_test_tmpdir(dir, sizeof dir);
    assert_int_equal(cli(dir, LQR_ARGS " -o K.mat --json"), 0);
    assert_non_null(strstr(g_err, "wrote K.mat: K 6 x 10 (rows tau .. F_tip, columns theta .. q4_dot)"));
    cJSON *rep = cJSON_Parse(g_out);
    assert_non_null(rep);
    assert_int_equal(cli(dir, LQR_ARGS " -o K.json"), 0);
    assert_non_null(strstr(g_out, "# inputs not used (rows of K zero): V1, V2, V3, V4, F_tip"));
    assert_int_equal(cli(dir, LQR_ARGS " -o K.csv"), 0);

    plant pl;
    plant_build(&pl, PL_MODEL_AMM, 4, 0.0);
    int n = pl.n, m = pl.m, rows = 0, cols = 0;
    snprintf(path, sizeof path, "%s/K.mat", dir);
    double *K = mat_matrix(path, "K", &rows, &cols);
    assert_int_equal(rows, m);
    assert_int_equal(cols, n);
    const char *states[256], *inputs[8];
    for (int j = 0; j < n; j++) states[j] = pl.state[j];
    for (int i = 0; i < m; i++) inputs[i] = pl_system_input_name(pl.s, i);
    mat_names(path, "state_names", n, states);
    mat_names(path, "input_names", m, inputs);
    for (int i = 1; i < m; i++) /* unweighted inputs: zero rows */
        for (int j = 0; j < n; j++) assert_true(AT(K, m, i, j) == 0.0);
    /* the rigid part of the double integrator J theta'' = tau: k_theta = sqrt(q/r) = 1 */
    assert_rel(AT(K, m, 0, 0), 1.0, 1e-9);

    /* optimality: the gain of the cost of K is K */
    double *Kw = dnew((size_t)n), r = 1.0;
    for (int j = 0; j < n; j++) Kw[j] = AT(K, m, 0, j);
    int outs[2] = {PL_OUT_THETA, PL_OUT_TIP};
    double w[2] = {1.0, 1e4};
    double *Q = output_weight(&pl, 2, outs, w);
    double defect = kleinman_defect(n, 1, pl.A, pl.B, Q, &r, Kw, 0);
    print_message("design lqr (AMM 4 modes): the gain optimal for the cost of K differs by %.2g\n", defect);
    assert_true(defect <= 1e-7);

    /* the reported poles: eig(A - B K) */
    double *Acl = dnew((size_t)n * n);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) AT(Acl, n, i, j) = AT(pl.A, n, i, j) - AT(pl.B, n, i, 0) * Kw[j];
    check_poles(rep, "poles", n, Acl, 0.0);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(rep, "unused_inputs")), 5);
    cJSON_Delete(rep);

    /* the JSON and CSV hold the same numbers (%.17g), and each parses as state-feedback:FILE */
    snprintf(path, sizeof path, "%s/K.json", dir);
    cJSON *doc = json_file(path);
    double *Kj = json_rows(cJSON_GetObjectItem(doc, "K"), m, n);
    assert_memory_equal(Kj, K, sizeof(double) * (size_t)m * n);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(doc, "state_names")), n);
    assert_string_equal(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "state_names"), n - 1)->valuestring, "q4_dot");
    cJSON_Delete(doc);
    static const char *const ext[3] = {"mat", "json", "csv"};
    for (int f = 0; f < 3; f++) {
        snprintf(spec, sizeof spec, "state-feedback:%s/K.%s", dir, ext[f]);
        pl_controller *c = NULL;
        pl_error e = {0};
        if (pl_controller_parse(pl.s, spec, &c, &e)) print_error("%s: %s\n", spec, e.message);
        assert_non_null(c);
        assert_int_equal(c->nd, 1); /* only tau is driven */
        assert_int_equal(c->in[0], PL_IN_TORQUE);
        assert_int_equal(c->nc, 0);
        for (int j = 0; j < n; j++) assert_true(c->Dc[j] == -AT(K, m, 0, j));
        pl_controller_free(c);
    }
    free(K), free(Kw), free(Kj), free(Q), free(Acl);
    plant_free(&pl);
    pl_test_rmdir(dir);
}

/* Weights on a rate and on states, two inputs, discrete time: the Stein form of the optimality
 * condition on the zero-order-hold model (pl_c2d, tested against closed forms in test_c2d), and
 * the poles z = eig(Ad - Bd K). */
static void lqr_discrete_states_and_rates(void **state)
{
    (void)state;
    char dir[256], path[512];
    pl_test_tmpdir(dir, sizeof dir);
    assert_int_equal(cli(dir, "design lqr --model amm --modes 3 --weight theta=1 --weight tip_dot=10 --weight q1=50 "
                              "--weight q2_dot=0.5 --input-weight tau=1 --input-weight V2=1e-6 --sample-time 1e-3 "
                              "-o K.mat --json"),
                     0);
    cJSON *rep = cJSON_Parse(g_out);
    assert_non_null(rep);
    assert_rel(cJSON_GetObjectItem(rep, "sample_time")->valuedouble, 1e-3, 0.0);
    plant pl;
    plant_build(&pl, PL_MODEL_AMM, 3, 0.0);
    int n = pl.n, m = pl.m, nq = pl.nq, rows, cols;
    snprintf(path, sizeof path, "%s/K.mat", dir);
    double *K = mat_matrix(path, "K", &rows, &cols);
    assert_int_equal(rows, m);
    /* Q: theta, tip on the rates, the states q1 and q2_dot */
    double *Q = dnew((size_t)n * n), *row = dnew((size_t)n);
    for (int t = 0; t < 4; t++) {
        static const double w[4] = {1.0, 10.0, 50.0, 0.5};
        memset(row, 0, sizeof(double) * (size_t)n);
        if (t == 0) row[0] = 1.0;
        if (t == 1)
            for (int j = 0; j < nq; j++) row[nq + j] = AT(pl.C, pl.p, PL_OUT_TIP, j);
        if (t == 2) row[1] = 1.0;
        if (t == 3) row[nq + 2] = 1.0;
        assert_string_equal(pl.state[t == 2 ? 1 : nq + 2], t == 2 ? "q1" : "q2_dot");
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) AT(Q, n, i, j) += w[t] * row[i] * row[j];
    }
    double *Ad = dnew((size_t)n * n), *Bd = dnew((size_t)n * m), *Bw = dnew((size_t)n * 2), *Kw = dnew(2 * (size_t)n);
    pl_error e = {0};
    assert_int_equal(pl_c2d(n, m, pl.A, pl.B, 1e-3, Ad, Bd, &e), PL_OK);
    int win[2] = {PL_IN_TORQUE, PL_IN_TORQUE + 2};
    for (int i = 0; i < 2; i++) {
        memcpy(Bw + (size_t)n * i, Bd + (size_t)n * win[i], sizeof(double) * (size_t)n);
        for (int j = 0; j < n; j++) AT(Kw, 2, i, j) = AT(K, m, win[i], j);
    }
    for (int i = 0; i < m; i++)
        if (i != win[0] && i != win[1])
            for (int j = 0; j < n; j++) assert_true(AT(K, m, i, j) == 0.0);
    double r[2] = {1.0, 1e-6};
    double defect = kleinman_defect(n, 2, Ad, Bw, Q, r, Kw, 1);
    print_message("design lqr --sample-time 1e-3 (AMM 3 modes, 2 inputs): the optimal gain of the cost of K "
                  "differs by %.2g\n", defect);
    assert_true(defect <= 1e-7);
    double *Acl = dnew((size_t)n * n), *BK = dnew((size_t)n * n);
    mul(n, n, 2, Bw, 0, Kw, 0, BK);
    for (size_t k = 0; k < (size_t)n * n; k++) Acl[k] = Ad[k] - BK[k];
    check_poles(rep, "poles", n, Acl, 1e-3);
    cJSON_Delete(rep);
    free(K), free(Q), free(row), free(Ad), free(Bd), free(Bw), free(Kw), free(Acl), free(BK);
    plant_free(&pl);
    pl_test_rmdir(dir);
}

/* The reduced FEM (damped: undamped, its high modes are barely reached) writes a K that the
 * controller reads, with the FEM's state names. */
static void lqr_fem(void **state)
{
    (void)state;
    char dir[256], spec[600];
    pl_test_tmpdir(dir, sizeof dir);
    assert_int_equal(cli(dir, "design lqr --model fem --elements 4 --damping-beta 1e-5 --weight theta=1 "
                              "--weight tip=1e4 --input-weight tau=1 -o K.csv"),
                     0);
    snprintf(spec, sizeof spec, "%s/K.csv", dir);
    char *text = pl_test_read_file(spec, NULL);
    assert_non_null(text);
    assert_memory_equal(text, "input,theta,v1,phi1,", 20);
    assert_non_null(strstr(text, ",phi4_dot\ntau,"));
    free(text);
    pl_params p;
    pl_params_default(&p);
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = PL_MODEL_FEM;
    o.size = 4;
    o.damping.beta = 1e-5;
    pl_system *s = NULL;
    pl_error e = {0};
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_OK);
    snprintf(spec, sizeof spec, "state-feedback:%s/K.csv", dir);
    pl_controller *c = NULL;
    assert_int_equal(pl_controller_parse(s, spec, &c, &e), PL_OK);
    assert_int_equal(c->nd, 1);
    pl_controller_free(c);
    pl_system_free(s);
    pl_test_rmdir(dir);
}

/* The full FEM is designed on its condensed model: against the reduced FEM of the same mesh
 * (built by the library on its own, eq. 96), the mechanical columns of K are its K and the
 * electrical ones zero; the eigenvalues of the full closed loop A - B K (the exported matrices,
 * LAPACK's dgeevx after its balancing) are the reported poles plus the electrical ones, all
 * stable; the nonlinear full FEM under K follows the reduced FEM under its K; the Kalman gain's
 * electrical rows keep the static relation A21_dd L_d + A21_dm L_m = 0; the LQG controller is
 * the reduced FEM's and runs on the full FEM; reduce gives the reduced FEM's Hankel values. */
static double *csv_column(const char *path, const char *col, int *rows)
{
    char *text = pl_test_read_file(path, NULL);
    assert_non_null(text);
    char *line = strtok(text, "\n"), *tok;
    int idx = -1, k = 0;
    for (tok = line; tok; k++) {
        char *comma = strchr(tok, ',');
        if (comma) *comma = '\0';
        if (!strcmp(tok, col)) idx = k;
        tok = comma ? comma + 1 : NULL;
    }
    assert_true(idx >= 0);
    double *v = dnew(20000);
    *rows = 0;
    while ((line = strtok(NULL, "\n")) && *rows < 20000) {
        char *q = line;
        for (int j = 0; j < idx; j++) q = strchr(q, ',') + 1;
        v[(*rows)++] = strtod(q, NULL);
    }
    free(text);
    return v;
}

static double max_abs_diff(const double *a, const double *b, int n, double *scale)
{
    double d = 0.0, m = 0.0;
    for (int i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i])), m = fmax(m, fabs(b[i]));
    *scale = m;
    return d;
}

/* The columns of two simulate CSVs in dir agree to 1e-4 of their largest value (printed). */
static void same_runs(const char *dir, const char *a_csv, const char *b_csv, int ncols, const char *what)
{
    static const char *const cols[] = {"theta_rad", "tip_m", "tau_Nm"};
    char pa[400], pb[400];
    snprintf(pa, sizeof pa, "%s/%s", dir, a_csv);
    snprintf(pb, sizeof pb, "%s/%s", dir, b_csv);
    for (int c = 0; c < ncols; c++) {
        int na, nb;
        double *a = csv_column(pa, cols[c], &na), *b = csv_column(pb, cols[c], &nb), sc;
        assert_int_equal(na, nb);
        double d = max_abs_diff(a, b, na, &sc);
        print_message("%s: simulated %s vs the reduced FEM: %.3g of %.3g\n", what, cols[c], d, sc);
        assert_true(d < 1e-4 * sc);
        free(a);
        free(b);
    }
}

static void full_fem_condensed(void **state)
{
    (void)state;
    char dir[256], path[400], path2[400];
    pl_test_tmpdir(dir, sizeof dir);
    const char *W = "--weight theta=1 --weight tip=1e4 --input-weight tau=1";
    /* undamped: the dense eigen-solve of the full closed loop keeps 1e-6 rad/s on the slow poles
     * (with stiffness-proportional damping the electrical poles reach 1e16 1/s and it does not) */
    const char *M = "--elements 4";
    /* the regulator */
    assert_int_equal(cli(dir, "design lqr --model fem-full %s %s -o Kf.mat --json", M, W), 0);
    cJSON *doc = cJSON_Parse(g_out);
    assert_non_null(doc);
    assert_int_equal(cJSON_GetObjectItem(doc, "states")->valueint, 28);
    assert_int_equal(cJSON_GetObjectItem(doc, "condensed_states")->valueint, 18);
    assert_int_equal(cli(dir, "design lqr --model fem %s %s -o Kr.mat", M, W), 0);
    assert_int_equal(cli(dir, "export --model fem-full %s --format mat -o full.mat", M), 0);
    int r1, c1, r2, c2, n, n2, m;
    snprintf(path, sizeof path, "%s/Kf.mat", dir);
    double *Kf = mat_matrix(path, "K", &r1, &c1);
    snprintf(path, sizeof path, "%s/Kr.mat", dir);
    double *Kr = mat_matrix(path, "K", &r2, &c2);
    snprintf(path, sizeof path, "%s/full.mat", dir);
    double *A = mat_matrix(path, "A", &n, &n2), *B = mat_matrix(path, "B", &n2, &m);
    assert_int_equal(r1, 6);
    assert_int_equal(c1, 28);
    assert_int_equal(c2, 18);
    assert_int_equal(n, 28);
    int nq = n / 2, mech[18], elec[10], nm = 0, ne = 0;
    for (int i = 0; i < nq; i++) { /* q = theta, d0, v1, phi1, d1, ...: every third from 1 is electrical */
        int e = i >= 1 && (i - 1) % 3 == 0;
        if (e) elec[ne] = i, elec[ne + 5] = nq + i, ne++;
        else mech[nm] = i, mech[nm + 9] = nq + i, nm++;
    }
    assert_int_equal(nm, 9);
    assert_int_equal(ne, 5);
    double *Km = dnew(6 * 18);
    for (int j = 0; j < 18; j++)
        for (int i = 0; i < 6; i++) Km[i + 6 * j] = Kf[i + 6 * mech[j]];
    for (int j = 0; j < 10; j++)
        for (int i = 0; i < 6; i++) assert_true(Kf[i + 6 * elec[j]] == 0.0);
    double dk = rel_diff(Km, Kr, 6 * 18);
    print_message("fem-full lqr: mechanical K vs the reduced FEM's %.3g\n", dk);
    assert_true(dk < 1e-9);
    /* the full closed loop, balanced (its electrical poles lie near 1e10 rad/s) */
    double *F = dnew((size_t)n * n), *wr = dnew(n), *wi = dnew(n), *scl = dnew(n), *rc = dnew(n), *rv = dnew(n);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double v = A[i + n * j];
            for (int k = 0; k < m; k++) v -= B[i + n * k] * Kf[k + 6 * j];
            F[i + n * j] = v;
        }
    lapack_int ilo, ihi;
    double abnrm;
    assert_int_equal(LAPACKE_dgeevx(LAPACK_COL_MAJOR, 'B', 'N', 'N', 'N', n, F, n, wr, wi, NULL, 1, NULL, 1, &ilo,
                                    &ihi, scl, &abnrm, rc, rv),
                     0);
    const cJSON *poles = cJSON_GetObjectItem(doc, "poles");
    assert_int_equal(cJSON_GetArraySize(poles), 18);
    double worst = 0.0, maxre = -INFINITY;
    for (int i = 0; i < n; i++) maxre = fmax(maxre, wr[i]);
    for (int k = 0; k < 18; k++) { /* each reported pole: the nearest eigenvalue of the full loop */
        const cJSON *pk = cJSON_GetArrayItem(poles, k);
        double re = cJSON_GetObjectItem(pk, "re")->valuedouble, im = cJSON_GetObjectItem(pk, "im")->valuedouble;
        double best = INFINITY;
        for (int i = 0; i < n; i++) best = fmin(best, hypot(wr[i] - re, wi[i] - im));
        worst = fmax(worst, best);
    }
    print_message("fem-full lqr: reported poles vs eig(A - B K) of the full FEM: %.3g rad/s; largest Re %.3g\n",
                  worst, maxre);
    assert_true(worst < 1e-4);
    assert_true(maxre < 1e-5); /* the undamped electrical poles near 1e10 rad/s: Re within the solver's 2e-6 */
    /* the nonlinear runs */
    assert_int_equal(cli(dir, "simulate --model fem-full %s --torque 0 --controller state-feedback:Kf.mat "
                              "--reference cycloid:1,1 --t-end 2 -o full.csv",
                         M),
                     0);
    assert_int_equal(cli(dir, "simulate --model fem %s --torque 0 --controller state-feedback:Kr.mat "
                              "--reference cycloid:1,1 --t-end 2 -o red.csv",
                         M),
                     0);
    same_runs(dir, "full.csv", "red.csv", 3, "fem-full lqr");
    /* the filter: L of the full states, its electrical rows the static relation */
    const char *NZ = "--process-noise tau=1e-2 --process-noise F_tip=1e-4 --measurement-noise theta=1e-6 "
                     "--measurement-noise tip=1e-8";
    assert_int_equal(cli(dir, "design kalman --model fem-full %s %s -o Lf.mat", M, NZ), 0);
    assert_int_equal(cli(dir, "design kalman --model fem %s %s -o Lr.mat", M, NZ), 0);
    snprintf(path, sizeof path, "%s/Lf.mat", dir);
    double *Lf = mat_matrix(path, "L", &r1, &c1);
    snprintf(path, sizeof path, "%s/Lr.mat", dir);
    double *Lr = mat_matrix(path, "L", &r2, &c2);
    assert_int_equal(r1, 28);
    assert_int_equal(r2, 18);
    double *Lm = dnew(18 * 2), res = 0.0, big = 0.0;
    for (int k = 0; k < 2; k++) {
        for (int j = 0; j < 18; j++) Lm[j + 18 * k] = Lf[mech[j] + 28 * k];
        for (int h = 0; h < 2; h++) /* q and q' halves: rows nq + elec of A21 on the same half of L */
            for (int a = 0; a < 5; a++) {
                double v = 0.0, sz = 0.0;
                for (int i = 0; i < nq; i++) {
                    double t = A[(nq + elec[a]) + n * i] * Lf[(h ? nq : 0) + i + 28 * k];
                    v += t, sz += fabs(t);
                }
                res = fmax(res, fabs(v)), big = fmax(big, sz);
            }
    }
    double dl = rel_diff(Lm, Lr, 36);
    print_message("fem-full kalman: mechanical L vs the reduced FEM's %.3g, static relation %.3g of %.3g\n", dl, res,
                  big);
    assert_true(dl < 1e-8);
    assert_true(res < 1e-12 * big);
    /* the LQG controller: the reduced FEM's, run on the full FEM */
    assert_int_equal(cli(dir, "design lqg --model fem-full %s %s %s -o Cf.json", M, W, NZ), 0);
    assert_int_equal(cli(dir, "design lqg --model fem %s %s %s -o Cr.json", M, W, NZ), 0);
    snprintf(path, sizeof path, "%s/Cf.json", dir);
    snprintf(path2, sizeof path2, "%s/Cr.json", dir);
    cJSON *cf = json_file(path), *cr = json_file(path2);
    static const char *const mats[] = {"Ac", "Bc", "Cc"};
    const int rows[] = {18, 18, 1}, colsn[] = {18, 2, 18};
    for (int k = 0; k < 3; k++) {
        double *a = json_rows(cJSON_GetObjectItem(cf, mats[k]), rows[k], colsn[k]);
        double *b = json_rows(cJSON_GetObjectItem(cr, mats[k]), rows[k], colsn[k]);
        double d = rel_diff(a, b, (size_t)rows[k] * colsn[k]);
        print_message("fem-full lqg: %s vs the reduced FEM's %.3g\n", mats[k], d);
        assert_true(d < 1e-8);
        free(a);
        free(b);
    }
    cJSON_Delete(cf);
    cJSON_Delete(cr);
    assert_int_equal(cli(dir, "simulate --model fem-full %s --torque 0 --controller lti:Cf.json --reference "
                              "cycloid:1,1 --t-end 1 -o lqg.csv",
                         M),
                     0);
    /* reduce */
    assert_int_equal(cli(dir, "reduce --model fem-full %s --damping-beta 1e-5 --order 8 -o rf.mat", M), 0);
    assert_int_equal(cli(dir, "reduce --model fem %s --damping-beta 1e-5 --order 8 -o rr.mat", M), 0);
    snprintf(path, sizeof path, "%s/rf.mat", dir);
    snprintf(path2, sizeof path2, "%s/rr.mat", dir);
    double *hf = mat_matrix(path, "hsv", &r1, &c1), *hr = mat_matrix(path2, "hsv", &r2, &c2);
    assert_int_equal(r1, r2);
    double dh = rel_diff(hf, hr, (size_t)r1);
    print_message("fem-full reduce: Hankel values vs the reduced FEM's %.3g\n", dh);
    assert_true(dh < 1e-8);
    /* damped, the full FEM under its K follows the reduced FEM under its own */
    assert_int_equal(cli(dir, "design lqr --model fem-full %s --damping-beta 1e-5 %s -o Kd.mat", M, W), 0);
    assert_int_equal(cli(dir, "design lqr --model fem %s --damping-beta 1e-5 %s -o Krd.mat", M, W), 0);
    assert_int_equal(cli(dir, "simulate --model fem-full %s --damping-beta 1e-5 --torque 0 --controller "
                              "state-feedback:Kd.mat --reference cycloid:1,1 --t-end 2 -o fulld.csv",
                         M),
                     0);
    assert_int_equal(cli(dir, "simulate --model fem %s --damping-beta 1e-5 --torque 0 --controller "
                              "state-feedback:Krd.mat --reference cycloid:1,1 --t-end 2 -o redd.csv",
                         M),
                     0);
    same_runs(dir, "fulld.csv", "redd.csv", 2, "fem-full lqr, damped");
    free(hf), free(hr), free(Lm), free(Lf), free(Lr), free(F), free(wr), free(wi), free(scl), free(rc), free(rv);
    free(Km), free(Kf), free(Kr), free(A), free(B);
    cJSON_Delete(doc);
    pl_test_rmdir(dir);
}

/* ---- Kalman filter and LQG --------------------------------------------------------------------- */

#define NOISE_ARGS "--process-noise tau=1e-2 --process-noise F_tip=1e-4 --measurement-noise theta=1e-6 " \
                   "--measurement-noise tip=1e-8"

/* L = P C' Rn^-1 with P the error covariance of the filter L itself, from
 * Ae P + P Ae' + G Qn G' + L Rn L' = 0, Ae = A - L C (the dual of kleinman_defect). */
static double kalman_defect(const plant *pl, const double *L, int p, const double *Cm, const double *rn,
                            const int *gin, const double *qn, int mg)
{
    int n = pl->n;
    size_t nn = (size_t)n * n;
    double *Kd = dnew((size_t)p * n), *Ct = dnew((size_t)n * p), *Q = dnew(nn), *At = dnew(nn);
    /* the dual regulator: A' with "inputs" C', the gain L' */
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) AT(At, n, i, j) = AT(pl->A, n, j, i);
    for (int k = 0; k < p; k++)
        for (int j = 0; j < n; j++) AT(Ct, n, j, k) = AT(Cm, p, k, j), AT(Kd, p, k, j) = AT(L, n, j, k);
    for (int t = 0; t < mg; t++)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) AT(Q, n, i, j) += qn[t] * AT(pl->B, n, i, gin[t]) * AT(pl->B, n, j, gin[t]);
    double d = kleinman_defect(n, p, At, Ct, Q, rn, Kd, 0);
    free(Kd), free(Ct), free(Q), free(At);
    return d;
}

static void kalman_gain_and_poles(void **state)
{
    (void)state;
    char dir[256], path[512];
    pl_test_tmpdir(dir, sizeof dir);
    assert_int_equal(cli(dir, "design kalman --modes 4 " NOISE_ARGS " -o L.json --json"), 0);
    assert_non_null(strstr(g_err, "wrote L.json: L 10 x 2 (rows theta .. q4_dot, columns theta, tip)"));
    cJSON *rep = cJSON_Parse(g_out);
    assert_non_null(rep);
    plant pl;
    plant_build(&pl, PL_MODEL_AMM, 4, 0.0);
    int n = pl.n, p = 2;
    snprintf(path, sizeof path, "%s/L.json", dir);
    cJSON *doc = json_file(path);
    double *L = json_rows(cJSON_GetObjectItem(doc, "L"), n, p);
    assert_string_equal(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "output_names"), 1)->valuestring, "tip");
    assert_true(cJSON_GetObjectItem(doc, "Ts")->valuedouble == 0.0);
    cJSON_Delete(doc);
    double *Cm = dnew((size_t)p * n);
    for (int j = 0; j < n; j++) {
        AT(Cm, p, 0, j) = AT(pl.C, pl.p, PL_OUT_THETA, j);
        AT(Cm, p, 1, j) = AT(pl.C, pl.p, PL_OUT_TIP, j);
    }
    double rn[2] = {1e-6, 1e-8}, qn[2] = {1e-2, 1e-4};
    int gin[2] = {PL_IN_TORQUE, pl_system_input_tipforce(pl.s)};
    double defect = kalman_defect(&pl, L, p, Cm, rn, gin, qn, 2);
    print_message("design kalman (AMM 4 modes): the filter optimal for the covariance of L differs by %.2g\n", defect);
    assert_true(defect <= 1e-7);
    double *Ae = dnew((size_t)n * n), *LC = dnew((size_t)n * n);
    mul(n, n, p, L, 0, Cm, 0, LC);
    for (size_t k = 0; k < (size_t)n * n; k++) Ae[k] = pl.A[k] - LC[k];
    check_poles(rep, "estimator_poles", n, Ae, 0.0);
    cJSON_Delete(rep);
    free(L), free(Cm), free(Ae), free(LC);
    plant_free(&pl);
    pl_test_rmdir(dir);
}

/* design lqg = the gains of design lqr and design kalman combined, Ac = A - B K - L C, written
 * for lti:FILE (continuous and discrete), read back by pl_controller_parse. */
static void lqg_round_trip(void **state)
{
    (void)state;
    char dir[256], path[512], spec[600];
    pl_test_tmpdir(dir, sizeof dir);
    static const char *const ts[2] = {"0", "2e-3"};
    plant pl;
    plant_build(&pl, PL_MODEL_AMM, 4, 0.0);
    int n = pl.n, m = pl.m, p = 2, rows, cols;
    for (int d = 0; d < 2; d++) {
        double T = d ? 2e-3 : 0.0;
        assert_int_equal(cli(dir, LQR_ARGS " --sample-time %s -o K.mat", ts[d]), 0);
        assert_int_equal(cli(dir, "design kalman --modes 4 " NOISE_ARGS " --sample-time %s -o L.mat", ts[d]), 0);
        assert_int_equal(cli(dir, "design lqg " WEIGHT_ARGS " " NOISE_ARGS " --sample-time %s -o C.mat --json", ts[d]), 0);
        cJSON *rep = cJSON_Parse(g_out);
        assert_non_null(rep);
        assert_int_equal(cli(dir, "design lqg " WEIGHT_ARGS " " NOISE_ARGS " --sample-time %s -o C.json", ts[d]), 0);
        snprintf(path, sizeof path, "%s/K.mat", dir);
        double *K = mat_matrix(path, "K", &rows, &cols);
        snprintf(path, sizeof path, "%s/L.mat", dir);
        double *L = mat_matrix(path, "L", &rows, &cols);
        assert_int_equal(rows, n);
        assert_int_equal(cols, p);
        snprintf(path, sizeof path, "%s/C.mat", dir);
        double *Ac = mat_matrix(path, "Ac", &rows, &cols), *Bc = mat_matrix(path, "Bc", &rows, &cols);
        double *Cc = mat_matrix(path, "Cc", &rows, &cols), *Dc = mat_matrix(path, "Dc", &rows, &cols);
        double *Ts = mat_matrix(path, "Ts", &rows, &cols);
        assert_true(Ts[0] == T);
        assert_int_equal(rows, 1);
        const char *meas[2] = {"theta", "tip"}, *drive[1] = {"tau"};
        mat_names(path, "inputs", 2, meas);
        mat_names(path, "outputs", 1, drive);
        /* the plant as the design saw it: A, B of tau, or their zero-order hold */
        double *A = dnew((size_t)n * n), *Bd = dnew((size_t)n * m), *Cm = dnew((size_t)p * n);
        pl_error e = {0};
        if (T > 0.0) assert_int_equal(pl_c2d(n, m, pl.A, pl.B, T, A, Bd, &e), PL_OK);
        else memcpy(A, pl.A, sizeof(double) * (size_t)n * n), memcpy(Bd, pl.B, sizeof(double) * (size_t)n * m);
        for (int j = 0; j < n; j++) AT(Cm, p, 0, j) = AT(pl.C, pl.p, 0, j), AT(Cm, p, 1, j) = AT(pl.C, pl.p, 1, j);
        double *ref = dnew((size_t)n * n), big = 0.0, worst = 0.0;
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                double v = AT(A, n, i, j) - AT(Bd, n, i, 0) * AT(K, m, 0, j);
                for (int k = 0; k < p; k++) v -= AT(L, n, i, k) * AT(Cm, p, k, j);
                AT(ref, n, i, j) = v;
                big = fmax(big, fabs(v));
                worst = fmax(worst, fabs(v - AT(Ac, n, i, j)));
            }
        assert_true(worst <= 1e-13 * big);
        assert_memory_equal(Bc, L, sizeof(double) * (size_t)n * p);
        for (int j = 0; j < n; j++) assert_true(Cc[j] == -AT(K, m, 0, j));
        for (int k = 0; k < p; k++) assert_true(Dc[k] == 0.0);
        /* the reported poles: those of the regulator and of the estimator */
        double *F = dnew((size_t)n * n);
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) AT(F, n, i, j) = AT(A, n, i, j) - AT(Bd, n, i, 0) * AT(K, m, 0, j);
        check_poles(rep, "regulator_poles", n, F, T);
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                double v = AT(A, n, i, j);
                for (int k = 0; k < p; k++) v -= AT(L, n, i, k) * AT(Cm, p, k, j);
                AT(F, n, i, j) = v;
            }
        check_poles(rep, "estimator_poles", n, F, T);
        cJSON_Delete(rep);
        /* lti:FILE in both formats: the same matrices, measurements theta and tip, state names */
        for (int f = 0; f < 2; f++) {
            snprintf(spec, sizeof spec, "lti:%s/C.%s", dir, f ? "json" : "mat");
            pl_controller *c = NULL;
            if (pl_controller_parse(pl.s, spec, &c, &e)) print_error("%s: %s\n", spec, e.message);
            assert_non_null(c);
            assert_int_equal(c->nc, n);
            assert_int_equal(c->nm, p);
            assert_int_equal(c->nd, 1);
            assert_int_equal(c->in[0], PL_IN_TORQUE);
            assert_true(c->Ts == T);
            assert_memory_equal(c->Ac, Ac, sizeof(double) * (size_t)n * n);
            assert_memory_equal(c->Bc, Bc, sizeof(double) * (size_t)n * p);
            assert_memory_equal(c->Cc, Cc, sizeof(double) * (size_t)n);
            for (int k = 0; k < p; k++)
                for (int j = 0; j < n; j++) assert_true(c->Sx[(size_t)k + (size_t)p * j] == AT(Cm, p, k, j));
            assert_string_equal(pl_controller_state_name(c, 0), "xhat_theta");
            assert_string_equal(pl_controller_state_name(c, n - 1), "xhat_q4_dot");
            pl_controller_free(c);
        }
        free(K), free(L), free(Ac), free(Bc), free(Cc), free(Dc), free(Ts), free(A), free(Bd), free(Cm), free(ref), free(F);
    }
    plant_free(&pl);
    pl_test_rmdir(dir);
}

/* ---- reduce ------------------------------------------------------------------------------------- */

/* sigma_max of the p x m complex matrix G(jw) - Gr(jw), and |G| at (out, in). */
static void freq_response(int n, int m, int p, const double *A, const double *B, const double *C, const double *D,
                          double w, double complex *G)
{
    double complex *M = calloc((size_t)n * n, sizeof *M), *X = calloc((size_t)n * m, sizeof *X);
    lapack_int *piv = calloc((size_t)n, sizeof *piv);
    assert_non_null(M);
    assert_non_null(X);
    assert_non_null(piv);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) AT(M, n, i, j) = (i == j ? I * w : 0.0) - AT(A, n, i, j);
    for (size_t k = 0; k < (size_t)n * m; k++) X[k] = B[k];
    assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, n, m, M, n, piv, X, n), 0);
    for (int j = 0; j < m; j++)
        for (int i = 0; i < p; i++) {
            double complex s = AT(D, p, i, j);
            for (int k = 0; k < n; k++) s += AT(C, p, i, k) * AT(X, n, k, j);
            AT(G, p, i, j) = s;
        }
    free(M), free(X), free(piv);
}

static double sigma_max(int p, int m, const double complex *E)
{
    double complex *a = calloc((size_t)p * m, sizeof *a);
    double s[16], superb[16];
    assert_true(p <= 16 && m <= 16);
    memcpy(a, E, sizeof *a * (size_t)p * m);
    assert_int_equal(LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', 'N', p, m, a, p, s, NULL, 1, NULL, 1, superb), 0);
    free(a);
    return s[0];
}

/* Balanced truncation of the damped AMM of 6 modes to 8 states: the error of the frequency
 * response stays below the bound on a grid from 0.1 rad/s (where the rigid mode makes |G| 1e4
 * times the bound) to beyond the highest mode, with extra points on the poles of the model; the
 * two states kept exactly are the rigid double pole at 0; .mat and .json agree. */
static void reduce_bound_on_grid(void **state)
{
    (void)state;
    char dir[256], path[512];
    pl_test_tmpdir(dir, sizeof dir);
    assert_int_equal(cli(dir, "reduce --model amm --modes 6 --damping-beta 1e-4 --order 8 -o red.mat --json"), 0);
    cJSON *rep = cJSON_Parse(g_out);
    assert_non_null(rep);
    assert_int_equal(cli(dir, "reduce --model amm --modes 6 --damping-beta 1e-4 --order 8 -o red.json"), 0);
    assert_non_null(strstr(g_out, "# kept exactly: 2 states"));
    plant pl;
    plant_build(&pl, PL_MODEL_AMM, 6, 1e-4);
    int n = pl.n, m = pl.m, p = pl.p, r, rows, cols;
    snprintf(path, sizeof path, "%s/red.mat", dir);
    double *Ar = mat_matrix(path, "A", &r, &cols), *Br = mat_matrix(path, "B", &rows, &cols);
    double *Cr = mat_matrix(path, "C", &rows, &cols), *Dr = mat_matrix(path, "D", &rows, &cols);
    double *hsv = mat_matrix(path, "hsv", &rows, &cols), *bound = mat_matrix(path, "bound", &rows, &cols);
    double *nexact = mat_matrix(path, "n_exact", &rows, &cols);
    assert_int_equal(r, 8);
    assert_true(nexact[0] == 2.0);
    int ns = (int)cJSON_GetArraySize(cJSON_GetObjectItem(rep, "hsv"));
    assert_int_equal(ns, n - 2);
    /* the bound: twice the sum of the discarded values (Hankel values decreasing) */
    double sum = 0.0;
    for (int k = 0; k < ns; k++) {
        assert_rel(hsv[k], cJSON_GetArrayItem(cJSON_GetObjectItem(rep, "hsv"), k)->valuedouble, 0.0);
        if (k > 0) assert_true(hsv[k] <= hsv[k - 1]);
        if (k >= r - 2) sum += hsv[k];
    }
    assert_rel(bound[0], 2.0 * sum, 1e-14);
    assert_rel(cJSON_GetObjectItem(rep, "bound")->valuedouble, bound[0], 0.0);
    const char *names[8] = {"xr1", "xr2", "xr3", "xr4", "xr5", "xr6", "xr7", "xr8"};
    mat_names(path, "state_names", 8, names);
    const char *ins[6];
    for (int j = 0; j < m; j++) ins[j] = pl_system_input_name(pl.s, j);
    mat_names(path, "input_names", m, ins);
    /* the JSON (export's layout) holds the same numbers */
    snprintf(path, sizeof path, "%s/red.json", dir);
    cJSON *doc = json_file(path);
    assert_string_equal(cJSON_GetObjectItem(doc, "format")->valuestring, "piezolink-export-1");
    const cJSON *mats = cJSON_GetObjectItem(doc, "matrices");
    double *Aj = json_rows(cJSON_GetObjectItem(cJSON_GetObjectItem(mats, "A"), "data"), r, r);
    assert_memory_equal(Aj, Ar, sizeof(double) * (size_t)r * r);
    assert_int_equal(cJSON_GetObjectItem(cJSON_GetObjectItem(mats, "C"), "rows")->valueint, p);
    cJSON_Delete(doc);
    /* the kept part: the rigid double pole, exactly at 0 to rounding */
    double pr[4];
    double blk[4] = {AT(Ar, r, 0, 0), AT(Ar, r, 1, 0), AT(Ar, r, 0, 1), AT(Ar, r, 1, 1)};
    eig_sorted(2, blk, pr);
    assert_true(hypot(pr[2], pr[3]) < 1e-5);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < r - 2; j++) assert_true(AT(Ar, r, 2 + j, i) == 0.0); /* block diagonal */
    assert_memory_equal(Dr, pl.D, sizeof(double) * (size_t)p * m);
    /* the grid: 300 log-spaced points from 0.1 to 1e5 rad/s and the model's resonances */
    double *ev = dnew(2 * (size_t)n);
    eig_sorted(n, pl.A, ev);
    double complex *G = calloc((size_t)p * m, sizeof *G), *Gr = calloc((size_t)p * m, sizeof *Gr);
    double worst = 0.0, rigid = 0.0;
    for (int k = 0; k < 300 + n; k++) {
        double w = k < 300 ? 0.1 * pow(10.0, 6.0 * k / 299.0) : fabs(ev[2 * (k - 300) + 1]);
        if (w < 0.1) continue;
        freq_response(n, m, p, pl.A, pl.B, pl.C, pl.D, w, G);
        freq_response(r, m, p, Ar, Br, Cr, Dr, w, Gr);
        for (int i = 0; i < p * m; i++) Gr[i] = G[i] - Gr[i];
        double e = sigma_max(p, m, Gr);
        worst = fmax(worst, e);
        if (k == 0) rigid = cabs(AT(G, p, PL_OUT_THETA, PL_IN_TORQUE));
    }
    print_message("reduce (AMM 6 modes, 14 -> 8 states): largest error on the grid %.4g, bound %.4g, first discarded "
                  "Hankel value %.4g; |G theta/tau| at 0.1 rad/s %.4g\n",
                  worst, bound[0], hsv[r - 2], rigid);
    assert_true(worst <= bound[0]);
    assert_true(worst >= 0.5 * hsv[r - 2]); /* the error is at least the first discarded value (theory: >=) */
    assert_true(rigid >= 1e4 * bound[0]);   /* at 0.1 rad/s the rigid mode dominates: kept exactly */
    cJSON_Delete(rep);
    free(Ar), free(Br), free(Cr), free(Dr), free(hsv), free(bound), free(nexact), free(Aj), free(ev), free(G), free(Gr);
    plant_free(&pl);
    pl_test_rmdir(dir);
}

/* --tol keeps the values above it; chosen inputs and outputs (a rate among them). */
static void reduce_tol_and_signals(void **state)
{
    (void)state;
    char dir[256], path[512];
    pl_test_tmpdir(dir, sizeof dir);
    assert_int_equal(cli(dir, "reduce --modes 4 --damping-beta 1e-4 --tol 1e-2 --input tau --input V1 --output tip "
                              "--output theta_dot -o r.mat --json"),
                     0);
    cJSON *rep = cJSON_Parse(g_out);
    assert_non_null(rep);
    const cJSON *h = cJSON_GetObjectItem(rep, "hsv");
    int kept = cJSON_GetObjectItem(rep, "hsv_kept")->valueint, above = 0;
    for (int k = 0; k < cJSON_GetArraySize(h); k++) above += cJSON_GetArrayItem(h, k)->valuedouble > 1e-2;
    assert_int_equal(kept, above);
    assert_int_equal(cJSON_GetObjectItem(rep, "order")->valueint, kept + 2);
    snprintf(path, sizeof path, "%s/r.mat", dir);
    int rows, cols;
    double *C = mat_matrix(path, "C", &rows, &cols), *B = mat_matrix(path, "B", &rows, &cols);
    assert_int_equal(cols, 2);
    const char *outs[2] = {"tip", "theta_dot"}, *ins[2] = {"tau", "V1"};
    mat_names(path, "output_names", 2, outs);
    mat_names(path, "input_names", 2, ins);
    cJSON_Delete(rep);
    free(C), free(B);
    /* the reduced FEM: a boundary closer to the axis keeps only the rigid pair exactly */
    assert_int_equal(cli(dir, "reduce --model fem --elements 4 --damping-beta 1e-5 --order 6 --alpha -1e-3 -o f.json "
                              "--json"),
                     0);
    rep = cJSON_Parse(g_out);
    assert_non_null(rep);
    assert_int_equal(cJSON_GetObjectItem(rep, "n_exact")->valueint, 2);
    assert_true(cJSON_GetObjectItem(rep, "alpha")->valuedouble == -1e-3);
    assert_int_equal(cJSON_GetObjectItem(rep, "states")->valueint, 18);
    cJSON_Delete(rep);
    pl_test_rmdir(dir);
}

/* ---- refusals ------------------------------------------------------------------------------------ */

/* Exit status 2, one line on stderr containing `want`, nothing written in dir. */
static void refused(const char *dir, const char *args, const char *want)
{
    int rc = cli(dir, "%s", args);
    if (rc != 2 || !strstr(g_err, want)) print_error("%s\n  -> %d: %s  (wanted: %s)\n", args, rc, g_err, want);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(g_err, want));
    char *nl = strchr(g_err, '\n');
    assert_non_null(nl);
    assert_true(nl[1] == '\0');
    assert_int_equal(pl_test_count_entries(dir), 0);
}

static void refusals(void **state)
{
    (void)state;
    char dir[256], cmd[1200];
    pl_test_tmpdir(dir, sizeof dir);
    const char *lqr = "design lqr --modes 4 --input-weight tau=1";
    static const struct {
        const char *args, *want;
    } cases[] = {
        {" --weight tipp=1 -o K.mat", "--weight tipp=1: 'tipp' is not an output or a state of the model (allowed: theta, "
                                      "tip, strain, an output + _dot (its rate), a state theta .. q4_dot, or a named output of the state"},
        {" --weight tip=-1 -o K.mat", "--weight tip=-1: W = -1: out of range (allowed: > 0)"},
        {" --weight tip=0 -o K.mat", "--weight tip=0: W = 0: out of range (allowed: > 0)"},
        {" --weight tip=1e400 -o K.mat", "--weight tip=1e400: W = '1e400' is not a finite number"},
        {" --weight tip -o K.mat", "--weight tip: not NAME=W"},
        {" --weight =1 -o K.mat", "--weight =1: not NAME=W"},
        {" --weight theta=1 --weight theta=2 -o K.mat", "'theta' is given twice (--weight theta=1 before"},
        {" -o K.mat", "design lqr: no --weight given"},
        {" --weight theta=1 --input-weight torque=1 -o K.mat",
         "--input-weight torque=1: 'torque' is not an input of the model (allowed: tau, V1, V2, V3, V4, F_tip)"},
        {" --weight theta=1 --input-weight tau=2 -o K.mat", "'tau' is given twice"},
        {" --weight theta=1 -o K.txt", "-o K.txt: unknown extension for the gain K (allowed: FILE.mat, FILE.json, "
                                       "FILE.csv; the extension picks the format)"},
        {" --weight theta=1 -o K", "-o K: unknown extension"},
        {" --weight theta=1 -o -", "-o -: the gain K is a file"},
        {" --weight theta=1", "design lqr: -o FILE is required"},
        {" --weight theta=1 -o nodir/K.mat", "nodir/K.mat: cannot write: No such file or directory"},
        {" --weight theta=1 -o K.mat --model pde", "--model = pde: the exact PDE has no state space"},
        {" --weight theta=1 -o K.mat --sample-time -1", "--sample-time = -1: out of range"},
        /* not detectable: nothing weights the rigid rotation */
        {" --weight tip=1e4 -o K.mat", "design lqr: lqr: (Q, A) is not detectable: the mode at s = 0+0i (largest in "
                                       "state x[0] = theta) has no weight in Q"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(cmd, sizeof cmd, "%s%s", lqr, cases[i].args);
        refused(dir, cmd, cases[i].want);
    }
    /* not stabilizable: a patch voltage cannot turn the hub (angular momentum is conserved) */
    refused(dir, "design lqr --modes 4 --weight theta=1 --input-weight V1=1 -o K.mat",
            "lqr: (A, B) is not stabilizable: the mode at s = 0+0i (largest in state x[5] = theta_dot) is not reached "
            "by any input");
    refused(dir, "design kalman --modes 4 --process-noise tau=1 --measurement-noise tip=1 -o L.mat",
            "design kalman: kalman: (C, A) is not detectable: the mode at s = 0+0i (largest in state x[0] = theta) is "
            "not seen by any measurement");
    refused(dir, "design kalman --modes 4 --process-noise tau=1 --measurement-noise theta=1 -o L.csv",
            "design kalman: -o L.csv: a .csv name for the Kalman gain L (allowed: FILE.mat, FILE.json)");
    refused(dir, "design kalman --modes 4 --measurement-noise theta=1 -o L.mat", "no --process-noise given");
    refused(dir, "design kalman --modes 4 --process-noise tau=1 -o L.mat", "no --measurement-noise given");
    refused(dir, "design kalman --modes 4 --process-noise tau=1 --measurement-noise thetta=1 -o L.mat",
            "--measurement-noise thetta=1: 'thetta' is not an output or a state of the model");
    refused(dir, "design lqg --modes 4 --weight theta=1 --input-weight tau=1 " NOISE_ARGS " -o C.csv",
            "design lqg: -o C.csv: a .csv name for the LQG controller (allowed: FILE.mat, FILE.json)");
    refused(dir, "design lqg --modes 4 --weight theta=1 " NOISE_ARGS " -o C.mat", "no --input-weight given");
    refused(dir, "design lqg --modes 4 --weight theta=1 --input-weight tau=1 --process-noise F_tip=1 "
                 "--measurement-noise tip=1 -o C.mat",
            "design lqg: kalman: (C, A) is not detectable");
    refused(dir, "design lqx", "design: unknown kind 'lqx' (allowed: lqr, kalman, lqg)");
    refused(dir, "design", "design: no kind given (allowed: lqr, kalman, lqg)");
    refused(dir, "design lqr --weigth theta=1", "unknown option '--weigth' (did you mean --weight?)");
    refused(dir, "reduce --modes 4 --order 6 -o r.mat", "reduce: the undamped model has no asymptotically stable part");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 6 -o r.csv",
            "reduce: -o r.csv: a .csv name for the reduced model (allowed: FILE.mat, FILE.json)");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 1 -o r.mat",
            "reduce: balred: order = 1 is below the 2 states of the unstable and marginal part");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 11 -o r.mat",
            "reduce: --order 11: the model has 10 states (allowed: 1 to 10)");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 6 --tol 1e-3 -o r.mat",
            "reduce: --order and --tol exclude each other");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 -o r.mat", "reduce: give --order R or --tol TOL");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 6 --alpha 1 -o r.mat", "--alpha = 1: out of range");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 6 --input tau --input tau -o r.mat",
            "--input tau: given twice");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 6 --output tipp -o r.mat",
            "reduce: --output tipp: 'tipp' is not an output or a state of the model");
    refused(dir, "reduce --modes 4 --damping-beta 1e-4 --order 6 --input Vx -o r.mat",
            "reduce: --input Vx: 'Vx' is not an input of the model");
    pl_test_rmdir(dir);
}

/* An output folder without write permission: refused with the reason, nothing left behind. */
static void unwritable_folder(void **state)
{
    (void)state;
    char dir[256], sub[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(sub, sizeof sub, "%s/ro", dir);
    assert_int_equal(mkdir(sub, 0555), 0);
    int rc = cli(dir, LQR_ARGS " -o ro/K.mat");
    if (getuid() != 0) { /* root writes anywhere */
        assert_int_equal(rc, 2);
        assert_non_null(strstr(g_err, "ro/K.mat: cannot write: Permission denied"));
        assert_int_equal(pl_test_count_entries(sub), 0);
    }
    pl_test_rmdir(dir);
}

/* --help of every command lists its options with defaults; a missing value names the
 * metavariable; --dry-run prints the default sizes and writes nothing. */
static void help_and_defaults(void **state)
{
    (void)state;
    char dir[256];
    pl_test_tmpdir(dir, sizeof dir);
    static const struct {
        const char *cmd;
        const char *opts[8];
    } cmds[] = {
        {"design lqr", {"--weight NAME=W", "--input-weight INPUT=R", "--sample-time T"}},
        {"design kalman", {"--process-noise INPUT=Q", "--measurement-noise SIGNAL=R", "--sample-time T"}},
        {"design lqg", {"--weight NAME=W", "--input-weight INPUT=R", "--process-noise INPUT=Q",
                        "--measurement-noise SIGNAL=R"}},
        {"reduce", {"--order R", "--tol TOL", "--alpha ALPHA", "--input INPUT", "--output SIGNAL"}},
    };
    static char help[1 << 16];
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        assert_int_equal(cli(dir, "%s --help", cmds[i].cmd), 0);
        memcpy(help, g_out, sizeof help - 1); /* refused() below runs the CLI again */
        char usage[64];
        snprintf(usage, sizeof usage, "usage: piezolink %s ", cmds[i].cmd);
        assert_memory_equal(g_out, usage, strlen(usage));
        assert_non_null(strstr(g_out, "Exit status: 0 ok"));
        assert_non_null(strstr(g_out, "--modes N             assumed modes of the AMM, 1 to 100 (default: 10; amm"));
        assert_non_null(strstr(g_out, "(default: 16; fem,"));
        assert_non_null(strstr(g_out, "--damping-beta BETA"));
        assert_non_null(strstr(g_out, "  -o FILE "));
        for (int k = 0; cmds[i].opts[k]; k++) {
            if (!strstr(help, cmds[i].opts[k])) print_error("%s --help lacks %s\n", cmds[i].cmd, cmds[i].opts[k]);
            assert_non_null(strstr(help, cmds[i].opts[k]));
            char opt[64], want[200], args[160];
            sscanf(cmds[i].opts[k], "%63s", opt);
            snprintf(want, sizeof want, "%s: option '%s' needs a value (%s)", cmds[i].cmd, opt,
                     strchr(cmds[i].opts[k], ' ') + 1);
            snprintf(args, sizeof args, "%s %s", cmds[i].cmd, opt);
            refused(dir, args, want);
        }
    }
    assert_int_equal(cli(dir, "design --help"), 0);
    assert_non_null(strstr(g_out, "  lqg      LQG controller"));
    assert_int_equal(cli(dir, "--help"), 0);
    assert_non_null(strstr(g_out, "  design     LQR gain"));
    assert_non_null(strstr(g_out, "  reduce     balanced truncation"));
    assert_int_equal(cli(dir, LQR_ARGS " --modes 10 -o K.mat --dry-run"), 0);
    assert_memory_equal(g_out, "model amm, N = 10 modes, ndof 11,", 33);
    assert_int_equal(cli(dir, "design lqr --weight theta=1 --input-weight tau=1 -o K.mat --model fem --dry-run"), 0);
    assert_memory_equal(g_out, "model fem, N = 16 elements, ndof 33,", 36);
    assert_int_equal(cli(dir, "reduce --damping-beta 1e-4 --order 8 -o r.mat --dry-run"), 0);
    assert_memory_equal(g_out, "model amm, N = 10 modes, ndof 11,", 33);
    assert_int_equal(pl_test_count_entries(dir), 0);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(lqr_files_round_trip),
        cmocka_unit_test(lqr_discrete_states_and_rates),
        cmocka_unit_test(lqr_fem),
        cmocka_unit_test(full_fem_condensed),
        cmocka_unit_test(kalman_gain_and_poles),
        cmocka_unit_test(lqg_round_trip),
        cmocka_unit_test(reduce_bound_on_grid),
        cmocka_unit_test(reduce_tol_and_signals),
        cmocka_unit_test(refusals),
        cmocka_unit_test(unwritable_folder),
        cmocka_unit_test(help_and_defaults),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
