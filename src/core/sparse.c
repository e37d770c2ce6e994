/* Sparse vectors (see sparse.h). */
#include "sparse.h"

#include <string.h>

pl_status pl_spvec_from_dense(pl_spvec *v, const double *x, int len, pl_error *err)
{
    pl_spvec_free(v);
    int n = 0;
    for (int i = 0; i < len; i++)
        if (x[i] != 0.0) n++;
    v->idx = pl_calloc((size_t)n + 1, sizeof(int));
    v->val = pl_dalloc((size_t)n + 1, err);
    if (!v->idx || !v->val) {
        pl_spvec_free(v);
        return pl_fail(err, PL_E_NOMEM, "out of memory for a sparse vector of %d nonzeros", n);
    }
    for (int i = 0; i < len; i++)
        if (x[i] != 0.0) {
            v->idx[v->n] = i;
            v->val[v->n++] = x[i];
        }
    return PL_OK;
}

void pl_spvec_free(pl_spvec *v)
{
    pl_free(v->idx);
    pl_free(v->val);
    v->idx = NULL;
    v->val = NULL;
    v->n = 0;
}

double pl_spvec_dot(const pl_spvec *v, const double *x)
{
    double s = 0.0;
    for (int i = 0; i < v->n; i++) s += v->val[i] * x[v->idx[i]];
    return s;
}

void pl_spvec_axpy(const pl_spvec *v, double a, double *y)
{
    for (int i = 0; i < v->n; i++) y[v->idx[i]] += v->val[i] * a;
}

void pl_spvec_to_dense(const pl_spvec *v, double *x, int len)
{
    memset(x, 0, sizeof(double) * (size_t)len);
    for (int i = 0; i < v->n; i++) x[v->idx[i]] = v->val[i];
}
