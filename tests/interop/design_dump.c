/* The library side of the Octave design check: reads design problems from a MAT5 file written
 * by check_design.m ('prepare'), solves each with pl_lqr, pl_kalman or pl_balred and writes the
 * results to another MAT5 file that check_design.m ('compare') checks against Octave's lqr, dlqr,
 * kalman, hsvd and btamodred.
 *   usage: design_dump PROBLEMS.mat RESULTS.mat
 * Case k (1-based) of ncase: ck_kind (1 lqr, 2 kalman, 3 balred) and its matrices ck_A, ck_B,
 * ck_Q, ck_R, ck_N (lqr), ck_A, ck_G, ck_C, ck_Qn, ck_Rn, ck_Nn (kalman), ck_A, ck_B, ck_C,
 * ck_D, ck_alpha, ck_order (balred), each with ck_Ts. Results: ck_status, ck_message and
 * ck_K, ck_X, ck_pr, ck_pi (lqr), ck_L, ck_P, ck_pr, ck_pi (kalman), ck_Ar, ck_Br, ck_Cr, ck_Dr,
 * ck_hsv, ck_bound, ck_nr, ck_ns (balred). */
#include "piezolink.h"

#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct mat_in {
    double *v;
    int rows, cols;
} mat_in;

/* Variable "c<k>_<name>" as doubles (NULL when absent or empty). */
static mat_in read_var(mat_t *mat, int k, const char *name)
{
    char full[64];
    snprintf(full, sizeof full, "c%d_%s", k, name);
    mat_in r = {NULL, 0, 0};
    matvar_t *v = Mat_VarRead(mat, full);
    if (!v) return r;
    if (v->rank == 2 && v->class_type == MAT_C_DOUBLE && !v->isComplex && v->dims[0] * v->dims[1] > 0) {
        size_t n = v->dims[0] * v->dims[1];
        r.v = malloc(n * sizeof *r.v);
        if (r.v) {
            memcpy(r.v, v->data, n * sizeof *r.v);
            r.rows = (int)v->dims[0];
            r.cols = (int)v->dims[1];
        }
    }
    Mat_VarFree(v);
    return r;
}

static double read_scalar(mat_t *mat, int k, const char *name, double fallback)
{
    mat_in r = read_var(mat, k, name);
    double x = r.v ? r.v[0] : fallback;
    free(r.v);
    return x;
}

static int write_var(mat_t *mat, int k, const char *name, const double *v, int rows, int cols)
{
    char full[64];
    snprintf(full, sizeof full, "c%d_%s", k, name);
    size_t dims[2] = {(size_t)rows, (size_t)cols};
    matvar_t *var = Mat_VarCreate(full, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, (void *)v, 0);
    int rc = var ? Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE) : 1;
    Mat_VarFree(var);
    return rc;
}

static int write_text(mat_t *mat, int k, const char *name, const char *text)
{
    char full[64];
    snprintf(full, sizeof full, "c%d_%s", k, name);
    size_t dims[2] = {1, strlen(text)};
    matvar_t *var = Mat_VarCreate(full, MAT_C_CHAR, MAT_T_UINT8, 2, dims, (void *)text, 0);
    int rc = var ? Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE) : 1;
    Mat_VarFree(var);
    return rc;
}

static double *zeros(size_t n) { return calloc(n ? n : 1, sizeof(double)); }

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: design_dump PROBLEMS.mat RESULTS.mat\n");
        return 2;
    }
    mat_t *in = Mat_Open(argv[1], MAT_ACC_RDONLY);
    if (!in) {
        fprintf(stderr, "design_dump: cannot read %s\n", argv[1]);
        return 1;
    }
    mat_t *out = Mat_CreateVer(argv[2], NULL, MAT_FT_MAT5);
    if (!out) {
        fprintf(stderr, "design_dump: cannot write %s\n", argv[2]);
        return 1;
    }
    matvar_t *nv = Mat_VarRead(in, "ncase");
    int ncase = nv && nv->class_type == MAT_C_DOUBLE ? (int)((double *)nv->data)[0] : 0;
    Mat_VarFree(nv);
    int bad = 0;
    for (int k = 1; k <= ncase; k++) {
        int kind = (int)read_scalar(in, k, "kind", 0.0);
        double Ts = read_scalar(in, k, "Ts", 0.0);
        pl_error e = {0};
        pl_status st = PL_E_INVALID;
        if (kind == 1) {
            mat_in A = read_var(in, k, "A"), B = read_var(in, k, "B"), Q = read_var(in, k, "Q"),
                   R = read_var(in, k, "R"), N = read_var(in, k, "N");
            int n = A.rows, m = B.cols;
            double *K = zeros((size_t)m * n), *X = zeros((size_t)n * n), *pr = zeros(n), *pi = zeros(n);
            st = pl_lqr(n, m, A.v, B.v, Q.v, R.v, N.v, Ts, K, X, pr, pi, &e);
            if (st == PL_OK)
                bad |= write_var(out, k, "K", K, m, n) | write_var(out, k, "X", X, n, n) |
                       write_var(out, k, "pr", pr, n, 1) | write_var(out, k, "pi", pi, n, 1);
            free(A.v), free(B.v), free(Q.v), free(R.v), free(N.v), free(K), free(X), free(pr), free(pi);
        } else if (kind == 2) {
            mat_in A = read_var(in, k, "A"), G = read_var(in, k, "G"), C = read_var(in, k, "C"),
                   Qn = read_var(in, k, "Qn"), Rn = read_var(in, k, "Rn"), Nn = read_var(in, k, "Nn");
            int n = A.rows, mw = G.cols, p = C.rows;
            double *L = zeros((size_t)n * p), *P = zeros((size_t)n * n), *pr = zeros(n), *pi = zeros(n);
            st = pl_kalman(n, mw, p, A.v, G.v, C.v, Qn.v, Rn.v, Nn.v, Ts, L, P, pr, pi, &e);
            if (st == PL_OK)
                bad |= write_var(out, k, "L", L, n, p) | write_var(out, k, "P", P, n, n) |
                       write_var(out, k, "pr", pr, n, 1) | write_var(out, k, "pi", pi, n, 1);
            free(A.v), free(G.v), free(C.v), free(Qn.v), free(Rn.v), free(Nn.v), free(L), free(P), free(pr), free(pi);
        } else if (kind == 3) {
            mat_in A = read_var(in, k, "A"), B = read_var(in, k, "B"), C = read_var(in, k, "C"),
                   D = read_var(in, k, "D");
            int n = A.rows, m = B.cols, p = C.rows, nr = 0, ns = 0;
            double alpha = read_scalar(in, k, "alpha", 0.0), bound = 0.0;
            int order = (int)read_scalar(in, k, "order", -1.0);
            double *Ar = zeros((size_t)n * n), *Br = zeros((size_t)n * m), *Cr = zeros((size_t)p * n),
                   *Dr = zeros((size_t)p * m), *hsv = zeros(n);
            st = pl_balred(n, m, p, A.v, B.v, C.v, D.v, Ts, alpha, order, 0.0, &nr, &ns, Ar, Br, Cr, Dr,
                           hsv, &bound, &e);
            if (st == PL_OK) {
                double dnr = nr, dns = ns;
                bad |= write_var(out, k, "Ar", Ar, nr, nr) | write_var(out, k, "Br", Br, nr, m) |
                       write_var(out, k, "Cr", Cr, p, nr) | write_var(out, k, "Dr", Dr, p, m) |
                       write_var(out, k, "hsv", hsv, ns, 1) | write_var(out, k, "bound", &bound, 1, 1) |
                       write_var(out, k, "nr", &dnr, 1, 1) | write_var(out, k, "ns", &dns, 1, 1);
            }
            free(A.v), free(B.v), free(C.v), free(D.v), free(Ar), free(Br), free(Cr), free(Dr), free(hsv);
        } else {
            snprintf(e.message, sizeof e.message, "design_dump: case %d has no kind", k);
        }
        double ds = st;
        bad |= write_var(out, k, "status", &ds, 1, 1) | write_text(out, k, "message", st == PL_OK ? "ok" : e.message);
    }
    Mat_Close(in);
    if (Mat_Close(out) != 0) bad = 1;
    if (bad) fprintf(stderr, "design_dump: writing %s failed\n", argv[2]);
    return bad ? 1 : 0;
}
