/* Export: .mat read back with matio equals pl_system_dense, the state space
 * is consistent with it, JSON parses, CSV folder, refusal of a huge dense A, failures leave no file. */
#include "support.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Reads a real matrix (dense or sparse) into a dense column-major array of rows x cols. */
static double *mat_read(mat_t *mat, const char *name, int rows, int cols)
{
    matvar_t *v = Mat_VarRead(mat, name);
    if (!v) fail_msg("variable %s missing", name);
    assert_int_equal(v->rank, 2);
    assert_int_equal((int)v->dims[0], rows);
    assert_int_equal((int)v->dims[1], cols);
    double *out = calloc((size_t)rows * cols + 1, sizeof(double));
    if (v->class_type == MAT_C_SPARSE) {
        mat_sparse_t *sp = v->data;
        const double *d = sp->data;
        for (int j = 0; j < cols; j++)
            for (mat_uint32_t p = sp->jc[j]; p < sp->jc[j + 1]; p++) out[sp->ir[p] + (size_t)rows * j] = d[p];
    } else {
        assert_int_equal(v->class_type, MAT_C_DOUBLE);
        memcpy(out, v->data, sizeof(double) * (size_t)rows * cols);
    }
    Mat_VarFree(v);
    return out;
}

static void assert_matrix(const char *what, const double *a, const double *b, int n, double tol)
{
    double mx = 0.0, d = 0.0;
    for (int i = 0; i < n; i++) {
        mx = fmax(mx, fabs(b[i]));
        d = fmax(d, fabs(a[i] - b[i]));
    }
    if (d > tol * fmax(mx, 1e-300)) fail_msg("%s: max difference %.3g of max %.3g", what, d, mx);
}

static void check_mat(pl_model_kind kind, int size)
{
    pl_system *s = pl_test_build(NULL, kind, size);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    char dir[256], path[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/m.mat", dir);
    pl_export_options o = {.format = PL_EXPORT_MAT, .max_dense_states = 0, .second_order_only = 0};
    pl_error e = {0};
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK);
    double *M = calloc((size_t)n * n, 8), *D = calloc((size_t)n * n, 8), *K = calloc((size_t)n * n, 8);
    double *B = calloc((size_t)n * nu, 8), *C = calloc((size_t)n * ny, 8);
    assert_int_equal(pl_system_dense(s, n, M, D, K, B, C, &e), PL_OK);
    /* K's hub row and column in q are zero (a rigid rotation stores no energy): the export writes
     * exact zeros, pl_system_dense leaves rounding there */
    double kmax = 0.0;
    for (int i = 0; i < n * n; i++) kmax = fmax(kmax, fabs(K[i]));
    for (int i = 0; i < n; i++) {
        assert_true(fabs(K[i]) <= 1e-11 * kmax && fabs(K[(size_t)i * n]) <= 1e-11 * kmax);
        K[i] = K[(size_t)i * n] = 0.0;
    }
    mat_t *mat = Mat_Open(path, MAT_ACC_RDONLY);
    assert_non_null(mat);
    assert_int_equal(Mat_GetVersion(mat), MAT_FT_MAT5);
    double *Mr = mat_read(mat, "Mq", n, n), *Kr = mat_read(mat, "Kq", n, n), *Dr = mat_read(mat, "Dq", n, n);
    double *Br = mat_read(mat, "Bq", n, nu), *Cr = mat_read(mat, "Cq", ny, n);
    assert_matrix("Mq", Mr, M, n * n, 1e-14);
    assert_matrix("Kq", Kr, K, n * n, 1e-13);
    assert_matrix("Bq", Br, B, n * nu, 1e-13);
    assert_matrix("Cq", Cr, C, n * ny, 1e-15);
    for (int i = 0; i < n * n; i++) assert_true(Dr[i] == 0.0); /* undamped, as in the paper */
    /* state space: A = [0 I; -M^-1 K, -M^-1 D], so M A21 = -K; B2 = M^-1 Bq; C = [Cq 0] */
    int N2 = 2 * n;
    double *A = mat_read(mat, "A", N2, N2), *B1 = mat_read(mat, "B", N2, nu), *C1 = mat_read(mat, "C", ny, N2),
           *D1 = mat_read(mat, "D", ny, nu);
    double *MA = calloc((size_t)n * n, 8), *MB = calloc((size_t)n * nu, 8);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            assert_true(A[i + (size_t)N2 * j] == 0.0);
            assert_true(A[i + (size_t)N2 * (n + j)] == (i == j ? 1.0 : 0.0));
            for (int k = 0; k < n; k++) MA[i + (size_t)n * j] -= M[i + (size_t)n * k] * A[n + k + (size_t)N2 * j];
        }
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < n; i++) {
            assert_true(B1[i + (size_t)N2 * j] == 0.0);
            for (int k = 0; k < n; k++) MB[i + (size_t)n * j] += M[i + (size_t)n * k] * B1[n + k + (size_t)N2 * j];
        }
    assert_matrix("M A21 = -K", MA, K, n * n, 1e-9);
    assert_matrix("M B2 = Bq", MB, B, n * nu, 1e-9);
    for (int j = 0; j < n; j++)
        for (int k = 0; k < ny; k++) {
            assert_true(C1[k + (size_t)ny * j] == C[k + (size_t)ny * j]);
            assert_true(C1[k + (size_t)ny * (n + j)] == 0.0);
        }
    for (int i = 0; i < ny * nu; i++) assert_true(D1[i] == 0.0);
    /* names: cell arrays of char */
    matvar_t *names = Mat_VarRead(mat, "state_names");
    assert_non_null(names);
    assert_int_equal(names->class_type, MAT_C_CELL);
    assert_int_equal((int)names->dims[0], N2);
    matvar_t *c0 = Mat_VarGetCell(names, 0), *cn = Mat_VarGetCell(names, n);
    assert_int_equal(c0->class_type, MAT_C_CHAR);
    char buf[64] = {0};
    memcpy(buf, c0->data, c0->dims[1]);
    assert_string_equal(buf, "theta");
    memset(buf, 0, sizeof buf);
    memcpy(buf, cn->data, cn->dims[1]);
    assert_string_equal(buf, "theta_dot");
    Mat_VarFree(names);
    matvar_t *iu = Mat_VarRead(mat, "input_units");
    memset(buf, 0, sizeof buf);
    matvar_t *iu0 = Mat_VarGetCell(iu, 0);
    memcpy(buf, iu0->data, iu0->dims[1]);
    assert_string_equal(buf, "N m");
    Mat_VarFree(iu);
    if (kind == PL_MODEL_FEM) { /* augmented form: Kq = KM - KC' KE^-1 KC, checked on a vector */
        int na;
        matvar_t *ke = Mat_VarReadInfo(mat, "KE");
        assert_non_null(ke);
        na = (int)ke->dims[0];
        Mat_VarFree(ke);
        double *KM = mat_read(mat, "KM", n, n), *KC = mat_read(mat, "KC", na, n), *KE = mat_read(mat, "KE", na, na);
        double *x = calloc((size_t)n, 8), *t = calloc((size_t)na, 8), *y = calloc((size_t)n, 8);
        for (int i = 0; i < n; i++) x[i] = sin(1.0 + i);
        for (int a = 0; a < na; a++)
            for (int j = 0; j < n; j++) t[a] += KC[a + (size_t)na * j] * x[j];
        /* solve KE u = t (dense Gauss, small) */
        for (int k = 0; k < na; k++)
            for (int i = k + 1; i < na; i++) {
                double f = KE[i + (size_t)na * k] / KE[k + (size_t)na * k];
                for (int j = k; j < na; j++) KE[i + (size_t)na * j] -= f * KE[k + (size_t)na * j];
                t[i] -= f * t[k];
            }
        for (int i = na - 1; i >= 0; i--) {
            for (int j = i + 1; j < na; j++) t[i] -= KE[i + (size_t)na * j] * t[j];
            t[i] /= KE[i + (size_t)na * i];
        }
        double *kx = calloc((size_t)n, 8);
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) {
                y[i] += KM[i + (size_t)n * j] * x[j];
                kx[i] += K[i + (size_t)n * j] * x[j];
            }
            for (int a = 0; a < na; a++) y[i] -= KC[a + (size_t)na * i] * t[a];
        }
        assert_matrix("KM - KC' KE^-1 KC", y, kx, n, 1e-9);
        free(KM), free(KC), free(KE), free(x), free(t), free(y), free(kx);
    }
    Mat_Close(mat);
    free(M), free(D), free(K), free(B), free(C), free(Mr), free(Kr), free(Dr), free(Br), free(Cr);
    free(A), free(B1), free(C1), free(D1), free(MA), free(MB);
    pl_test_rmdir(dir);
    pl_system_free(s);
}

static void mat_roundtrip(void **state)
{
    (void)state;
    check_mat(PL_MODEL_AMM, 6);
    check_mat(PL_MODEL_FEM, 6);
    check_mat(PL_MODEL_FEM_FULL, 5);
}

static void json_and_csv(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 4);
    int n = pl_system_ndof(s);
    char dir[256], path[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/m.json", dir);
    pl_export_options o = {.format = PL_EXPORT_JSON, .max_dense_states = 0, .second_order_only = 0};
    pl_error e = {0};
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK);
    FILE *fp = fopen(path, "r");
    assert_non_null(fp);
    static char text[1 << 21];
    size_t len = fread(text, 1, sizeof text - 1, fp);
    fclose(fp);
    text[len] = 0;
    cJSON *doc = cJSON_Parse(text);
    assert_non_null(doc);
    cJSON *A = cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "matrices"), "A");
    assert_non_null(A);
    assert_int_equal(cJSON_GetObjectItem(A, "rows")->valueint, 2 * n);
    cJSON *rows = cJSON_GetObjectItem(A, "data");
    assert_int_equal(cJSON_GetArraySize(rows), 2 * n);
    assert_true(cJSON_GetArrayItem(cJSON_GetArrayItem(rows, 0), n)->valuedouble == 1.0); /* A(1, n+1) = 1 */
    cJSON *Mq = cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "matrices"), "Mq");
    assert_string_equal(cJSON_GetObjectItem(Mq, "storage")->valuestring, "sparse");
    /* the hub-hub mass is J_total in q */
    cJSON *v = cJSON_GetObjectItem(Mq, "v");
    pl_derived d;
    pl_params_derive(pl_system_params(s), &d);
    assert_rel(cJSON_GetArrayItem(v, 0)->valuedouble, d.J_total, 1e-12);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(doc, "state_names")), 2 * n);
    assert_string_equal(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "output_names"), 1)->valuestring, "tip");
    cJSON_Delete(doc);
    /* CSV: a folder with one file per matrix */
    snprintf(path, sizeof path, "%s/csv", dir);
    o.format = PL_EXPORT_CSV;
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK);
    const char *files[] = {"A.csv", "B.csv", "C.csv", "D.csv", "Mq.csv", "Kq.csv", "Bq.csv", "names.csv", "info.txt"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char f[400];
        snprintf(f, sizeof f, "%s/%s", path, files[i]);
        assert_true(pl_test_file_exists(f));
    }
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK); /* a second export replaces the folder */
    pl_test_rmdir(dir);
    pl_system_free(s);
}

static void refusals(void **state)
{
    (void)state;
    char dir[256], path[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/big.mat", dir);
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 400); /* 1202 coordinates, 2404 states */
    pl_export_options o = {.format = PL_EXPORT_MAT, .max_dense_states = 0, .second_order_only = 0};
    pl_error e = {0};
    assert_int_equal(pl_export(s, &o, path, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "2404 states"));
    assert_non_null(strstr(e.message, "--second-order"));
    assert_false(pl_test_file_exists(path));
    o.second_order_only = 1; /* the sparse second-order form of any size */
    assert_int_equal(pl_export(s, &o, path, &e), PL_OK);
    mat_t *mat = Mat_Open(path, MAT_ACC_RDONLY);
    assert_non_null(mat);
    matvar_t *M = Mat_VarRead(mat, "Mq");
    assert_int_equal(M->class_type, MAT_C_SPARSE);
    mat_sparse_t *sp = M->data;
    int n = pl_system_ndof(s);
    assert_true((int)sp->ndata < 12 * n); /* banded plus the hub row and column: O(N) */
    Mat_VarFree(M);
    assert_null(Mat_VarReadInfo(mat, "A"));
    Mat_Close(mat);
    pl_system_free(s);
    /* unwritable path: error, and nothing left behind */
    s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    o.second_order_only = 0;
    assert_int_equal(pl_export(s, &o, "/nonexistent-folder/x.mat", &e), PL_E_IO);
    assert_false(pl_test_file_exists("/nonexistent-folder/x.mat"));
    o.format = PL_EXPORT_JSON;
    assert_int_equal(pl_export(s, &o, "/nonexistent-folder/x.json", &e), PL_E_IO);
    o.format = PL_EXPORT_CSV;
    assert_int_equal(pl_export(s, &o, "/nonexistent-folder/x", &e), PL_E_IO);
    pl_system_free(s);
    pl_test_rmdir(dir);
}

static void export_cli(void **state)
{
    (void)state;
    char dir[256], cmd[600];
    static char out[1 << 16], err[4096];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(cmd, sizeof cmd, "export --model fem --elements 3 --format mat -o %s/a.mat", dir);
    assert_int_equal(pl_test_cli(cmd, out, sizeof out, err, sizeof err), 0);
    snprintf(cmd, sizeof cmd, "%s/a.mat", dir);
    assert_true(pl_test_file_exists(cmd));
    assert_int_equal(pl_test_cli("export --model amm --format xls -o x", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--format"));
    snprintf(cmd, sizeof cmd, "export --model fem --elements 1200 --format mat -o %s/b.mat", dir);
    assert_int_equal(pl_test_cli(cmd, out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "--second-order"));
    assert_int_equal(pl_test_cli("export --model pde --format mat -o x.mat", out, sizeof out, err, sizeof err), 2);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(mat_roundtrip),
        cmocka_unit_test(json_and_csv),
        cmocka_unit_test(refusals),
        cmocka_unit_test(export_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
