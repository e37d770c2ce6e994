/* pl_limit: the "limit" row of the benchmark, the time of the band factor and solve alone that
 * a frequency response needs at one frequency, measured on the model's own band (the z band of
 * K - w^2 M0 with its order nz and half bandwidth k): LAPACK-free plain C, one real band LU with
 * partial pivoting and one solve, the best of several repetitions. A measurement program, not a
 * test: it asserts nothing.
 *
 *   pl_limit --model fem|fem-full --size N [--reps R] [--freq F]
 *
 * Prints one JSON line: nz, k and the seconds of one real factor + solve (the undamped
 * response is real).
 */
#define _POSIX_C_SOURCE 200809L
#include "system.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Band LU with partial pivoting in LAPACK's dgbtrf layout (ld = 3k + 1, row 2k + i - j), then one
 * forward and back solve: the plain loops a C programmer writes for this band. */
static void band_lu_solve(int n, int k, double *ab, int *piv, double *b)
{
    int ld = 3 * k + 1, ku = 2 * k;
#define AB(i, j) ab[(size_t)(ku + (i) - (j)) + (size_t)ld * (size_t)(j)]
    for (int j = 0; j < n; j++) {
        int last = j + k < n ? j + k : n - 1, p = j;
        for (int i = j + 1; i <= last; i++)
            if (fabs(AB(i, j)) > fabs(AB(p, j))) p = i;
        piv[j] = p;
        int jl = j + ku < n ? j + ku : n - 1;
        if (p != j)
            for (int c = j; c <= jl; c++) {
                double t = AB(j, c);
                AB(j, c) = AB(p, c);
                AB(p, c) = t;
            }
        double d = 1.0 / AB(j, j);
        for (int i = j + 1; i <= last; i++) AB(i, j) *= d;
        for (int c = j + 1; c <= jl; c++) {
            double a = AB(j, c);
            if (a == 0.0) continue;
            for (int i = j + 1; i <= last; i++) AB(i, c) -= AB(i, j) * a;
        }
    }
    for (int j = 0; j < n; j++) {
        int p = piv[j];
        double t = b[p];
        b[p] = b[j];
        b[j] = t;
        int last = j + k < n ? j + k : n - 1;
        for (int i = j + 1; i <= last; i++) b[i] -= AB(i, j) * t;
    }
    for (int j = n - 1; j >= 0; j--) {
        b[j] /= AB(j, j);
        int first = j - ku > 0 ? j - ku : 0;
        for (int i = first; i < j; i++) b[i] -= AB(i, j) * b[j];
    }
#undef AB
}

int main(int argc, char **argv)
{
    const char *model = "fem";
    int size = 1000, reps = 20;
    double f = 10.0;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--model")) model = argv[i + 1];
        else if (!strcmp(argv[i], "--size")) size = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--reps")) reps = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--freq")) f = atof(argv[i + 1]);
        else {
            fprintf(stderr, "pl_limit: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = !strcmp(model, "fem-full") ? PL_MODEL_FEM_FULL : PL_MODEL_FEM;
    mo.size = size;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(&p, &mo, &s, &e)) {
        fprintf(stderr, "pl_limit: %s\n", e.message);
        return 1;
    }
    int n = s->nz, k = s->k, ld = 3 * k + 1;
    double w2 = pow(2.0 * PL_PI * f, 2.0);
    double *ab0 = calloc((size_t)ld * (size_t)n, sizeof(double)), *ab = calloc((size_t)ld * (size_t)n, sizeof(double));
    double *b = calloc((size_t)n, sizeof(double));
    int *piv = calloc((size_t)n, sizeof(int));
    if (!ab0 || !ab || !b || !piv) return 1;
    for (int j = 0; j < n; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++)
            ab0[(size_t)(2 * k + i - j) + (size_t)ld * (size_t)j] =
                PL_BAND_AT(&s->K, i, j) - w2 * PL_BAND_AT(&s->M0, i, j);
    double best = INFINITY, check = 0.0;
    for (int r = 0; r < reps; r++) {
        memcpy(ab, ab0, sizeof(double) * (size_t)ld * (size_t)n);
        for (int i = 0; i < n; i++) b[i] = 1.0;
        double t0 = now();
        band_lu_solve(n, k, ab, piv, b);
        double t = now() - t0;
        if (t < best) best = t;
        check += b[n / 2];
    }
    printf("{\"kind\":\"limit\",\"model\":\"%s\",\"size\":%d,\"nz\":%d,\"k\":%d,\"factor_solve_s\":%.9g,"
           "\"check\":%.6g}\n",
           model, size, n, k, best, check);
    pl_system_free(s);
    free(ab0);
    free(ab);
    free(b);
    free(piv);
    return 0;
}
