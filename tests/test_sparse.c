/* Sparse vectors (src/core/sparse.c) against dense loops: compression keeps exactly the entries
 * with x != 0 (so -0.0 is dropped and NaN kept) in increasing index order, expansion writes +0.0
 * elsewhere, the dot product equals the dense loop bit for bit (same order; the skipped terms are
 * zeros), axpy leaves the entries outside the pattern untouched (a dense y += a x would turn -0.0
 * into +0.0 and spread a NaN a), the edge cases (empty, all zero, one entry, length 1), reuse
 * without leaks and allocation failure. */
#include "support.h"
#include "sparse.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- helpers ------------------------------------------------------------------------------ */

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static double urand(void) /* uniform in (-1, 1) */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return 2.0 * ((double)(rng >> 11) / 9007199254740992.0) - 1.0;
}

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

/* Counting allocator: live blocks, and the call that fails (0: none). */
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

/* x of length len: each entry nonzero with probability density (a value in (-1, 1), with
 * `extreme` sometimes scaled by 1e-300 or 1e300), otherwise +0.0 or -0.0. */
static void random_vector(double *x, int len, double density, int extreme)
{
    for (int i = 0; i < len; i++) {
        double u = 0.5 * (urand() + 1.0);
        if (u < density) {
            double v = urand();
            if (v == 0.0) v = 0.5;
            double r = urand();
            x[i] = !extreme ? v : r > 0.9 ? v * 1e300 : r < -0.9 ? v * 1e-300 : v;
        } else {
            x[i] = urand() > 0 ? 0.0 : -0.0;
        }
    }
}

/* The structure v must have for the dense x: n = #{x_i != 0}, idx increasing, val = x[idx]. */
static void assert_pattern(const pl_spvec *v, const double *x, int len)
{
    int k = 0;
    for (int i = 0; i < len; i++) {
        if (!(x[i] != 0.0)) continue; /* NaN != 0: kept */
        if (!(k < v->n && v->idx[k] == i))
            fail_msg("entry %d (%g) of %d missing at position %d of %d", i, x[i], len, k, v->n);
        if (!same_bits(v->val[k], x[i])) fail_msg("value %d: %g, expected %g", i, v->val[k], x[i]);
        k++;
    }
    assert_int_equal(v->n, k);
    for (int m = 1; m < v->n; m++) assert_true(v->idx[m - 1] < v->idx[m]);
}

/* ---- compression and expansion ------------------------------------------------------------ */

static void compress_expand(void **state)
{
    (void)state;
    const int lens[6] = {1, 2, 3, 17, 64, 1000};
    const double dens[5] = {0.0, 0.05, 0.3, 0.8, 1.0};
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < 5; b++)
            for (int rep = 0; rep < 4; rep++) {
                int len = lens[a];
                double *x = malloc(sizeof(double) * (size_t)len), *y = malloc(sizeof(double) * (size_t)(len + 2));
                random_vector(x, len, dens[b], 1);
                pl_spvec v = {0};
                pl_error e = {0};
                assert_int_equal(pl_spvec_from_dense(&v, x, len, &e), PL_OK);
                assert_pattern(&v, x, len);
                /* to_dense writes exactly len entries: +0.0 off the pattern, the values on it */
                for (int i = 0; i < len + 2; i++) y[i] = NAN;
                pl_spvec_to_dense(&v, y + 1, len);
                assert_true(isnan(y[0]) && isnan(y[len + 1]));
                for (int i = 0; i < len; i++) {
                    if (x[i] != 0.0) assert_true(same_bits(y[1 + i], x[i]));
                    else assert_true(same_bits(y[1 + i], 0.0)); /* -0.0 comes back as +0.0 */
                }
                pl_spvec_free(&v);
                free(x);
                free(y);
            }
}

/* -0.0 compares equal to 0 (dropped), NaN and infinities do not (kept), nor does the smallest
 * subnormal. */
static void special_values(void **state)
{
    (void)state;
    const double x[8] = {-0.0, NAN, 0.0, INFINITY, -INFINITY, 4.9406564584124654e-324, -0.0, -NAN};
    pl_spvec v = {0};
    assert_int_equal(pl_spvec_from_dense(&v, x, 8, NULL), PL_OK);
    assert_int_equal(v.n, 5);
    const int idx[5] = {1, 3, 4, 5, 7};
    for (int k = 0; k < 5; k++) {
        assert_int_equal(v.idx[k], idx[k]);
        assert_true(same_bits(v.val[k], x[idx[k]]));
    }
    double y[8];
    pl_spvec_to_dense(&v, y, 8);
    assert_true(same_bits(y[0], 0.0) && same_bits(y[2], 0.0) && same_bits(y[6], 0.0));
    assert_true(isnan(y[1]) && isnan(y[7]) && y[3] == INFINITY && y[4] == -INFINITY);
    assert_true(y[5] == x[5]);

    /* dot: a NaN or infinity at a stored index propagates; one outside the pattern is not read */
    pl_spvec w = {0};
    const double c[4] = {2.0, 0.0, -0.0, 3.0};
    assert_int_equal(pl_spvec_from_dense(&w, c, 4, NULL), PL_OK);
    assert_true(pl_spvec_dot(&w, (double[4]){1.0, NAN, INFINITY, 1.0}) == 5.0);
    assert_true(isnan(pl_spvec_dot(&w, (double[4]){NAN, 1.0, 1.0, 1.0})));
    assert_true(pl_spvec_dot(&w, (double[4]){INFINITY, 0.0, 0.0, 1.0}) == INFINITY);
    assert_true(isnan(pl_spvec_dot(&v, (double[8]){0, 1, 0, 0, 0, 0, 0, 0})));
    pl_spvec_free(&v);
    pl_spvec_free(&w);
}

/* ---- products ----------------------------------------------------------------------------- */

static void dot_and_axpy(void **state)
{
    (void)state;
    const int lens[5] = {1, 2, 9, 100, 777};
    const double dens[4] = {0.0, 0.1, 0.5, 1.0};
    const double alphas[5] = {1.0, -2.5, 0.0, 1e-310, 3.75e200};
    for (int a = 0; a < 5; a++)
        for (int b = 0; b < 4; b++)
            for (int rep = 0; rep < 3; rep++) {
                int len = lens[a];
                double *x = malloc(sizeof(double) * (size_t)len), *y = malloc(sizeof(double) * (size_t)len);
                double *yd = malloc(sizeof(double) * (size_t)len), *ys = malloc(sizeof(double) * (size_t)len);
                random_vector(x, len, dens[b], 1);
                random_vector(y, len, 0.7, 0); /* in (-1, 1), with zeros of both signs */
                pl_spvec v = {0};
                assert_int_equal(pl_spvec_from_dense(&v, x, len, NULL), PL_OK);
                /* dot: the dense loop in index order, bit for bit (its extra terms are zeros,
                 * which change neither a nonzero partial sum nor the +0.0 it starts from) */
                double dense = 0.0, sumabs = 0.0;
                for (int i = 0; i < len; i++) {
                    dense += x[i] * y[i];
                    sumabs += fabs(x[i] * y[i]);
                }
                double sp = pl_spvec_dot(&v, y);
                if (!same_bits(sp, dense)) fail_msg("len %d: dot %.17g, dense %.17g", len, sp, dense);
                /* and the exact sum to rounding (long double accumulation) */
                long double exact = 0.0L;
                for (int i = 0; i < len; i++) exact += (long double)x[i] * (long double)y[i];
                assert_true(fabs(sp - (double)exact) <= 1e-15 * len * sumabs);
                /* axpy: y + a x on the pattern (the dense expression, bit for bit), y elsewhere */
                for (int m = 0; m < 5; m++) {
                    double al = alphas[m];
                    for (int i = 0; i < len; i++) {
                        yd[i] = y[i] + al * x[i];
                        ys[i] = y[i];
                    }
                    pl_spvec_axpy(&v, al, ys);
                    for (int i = 0; i < len; i++) {
                        if (x[i] != 0.0) assert_true(same_bits(ys[i], yd[i]));
                        else assert_true(same_bits(ys[i], y[i]));
                    }
                }
                pl_spvec_free(&v);
                free(x);
                free(y);
                free(yd);
                free(ys);
            }

    /* outside the pattern: -0.0 stays -0.0 and a NaN a is not spread (the dense loop gives +0.0
     * and NaN there); on the pattern a NaN a gives NaN */
    pl_spvec v = {0};
    assert_int_equal(pl_spvec_from_dense(&v, (double[4]){0.0, 2.0, 0.0, 0.0}, 4, NULL), PL_OK);
    double y[4] = {-0.0, 1.0, -0.0, NAN};
    pl_spvec_axpy(&v, 1.0, y);
    assert_true(same_bits(y[0], -0.0) && y[1] == 3.0 && same_bits(y[2], -0.0) && isnan(y[3]));
    pl_spvec_axpy(&v, NAN, y);
    assert_true(same_bits(y[0], -0.0) && isnan(y[1]) && same_bits(y[2], -0.0));
    pl_spvec_free(&v);
}

/* ---- edge cases --------------------------------------------------------------------------- */

static void edge_cases(void **state)
{
    (void)state;
    pl_spvec v = {0};
    double sentinel[3] = {7.0, 7.0, 7.0};

    /* empty: no entries read or written; dot is +0.0 */
    assert_int_equal(pl_spvec_from_dense(&v, sentinel, 0, NULL), PL_OK);
    assert_int_equal(v.n, 0);
    pl_spvec_to_dense(&v, sentinel, 0);
    assert_true(sentinel[0] == 7.0);
    assert_true(same_bits(pl_spvec_dot(&v, sentinel), 0.0));
    pl_spvec_axpy(&v, 2.0, sentinel);
    assert_true(sentinel[0] == 7.0);

    /* all zero (either sign): nothing stored, dot +0.0 whatever the other vector holds */
    double z[5] = {0.0, -0.0, 0.0, -0.0, 0.0};
    assert_int_equal(pl_spvec_from_dense(&v, z, 5, NULL), PL_OK);
    assert_int_equal(v.n, 0);
    assert_true(same_bits(pl_spvec_dot(&v, (double[5]){NAN, INFINITY, 1, 2, 3}), 0.0));
    double y[5] = {-0.0, NAN, 1, 2, 3};
    pl_spvec_axpy(&v, NAN, y);
    assert_true(same_bits(y[0], -0.0) && isnan(y[1]) && y[4] == 3.0);
    pl_spvec_to_dense(&v, y, 5);
    for (int i = 0; i < 5; i++) assert_true(same_bits(y[i], 0.0));

    /* length 1: zero and nonzero */
    assert_int_equal(pl_spvec_from_dense(&v, (double[1]){-0.0}, 1, NULL), PL_OK);
    assert_int_equal(v.n, 0);
    assert_int_equal(pl_spvec_from_dense(&v, (double[1]){-1.5}, 1, NULL), PL_OK);
    assert_int_equal(v.n, 1);
    assert_int_equal(v.idx[0], 0);
    assert_true(pl_spvec_dot(&v, (double[1]){4.0}) == -6.0);
    double one[1] = {1.0};
    pl_spvec_axpy(&v, 2.0, one);
    assert_true(one[0] == -2.0);

    /* one entry, first, middle or last of 9 */
    const int pos[3] = {0, 4, 8};
    for (int c = 0; c < 3; c++) {
        double x[9] = {0}, w[9];
        x[pos[c]] = 0.25;
        assert_int_equal(pl_spvec_from_dense(&v, x, 9, NULL), PL_OK);
        assert_int_equal(v.n, 1);
        assert_int_equal(v.idx[0], pos[c]);
        for (int i = 0; i < 9; i++) w[i] = i + 1.0;
        assert_true(pl_spvec_dot(&v, w) == 0.25 * (pos[c] + 1.0));
        pl_spvec_axpy(&v, 4.0, w);
        for (int i = 0; i < 9; i++) assert_true(w[i] == i + 1.0 + (i == pos[c] ? 1.0 : 0.0));
    }
    pl_spvec_free(&v);
    assert_null(v.idx);
    assert_null(v.val);
    assert_int_equal(v.n, 0);
    pl_spvec_free(&v); /* twice: harmless */
}

/* ---- memory: reuse frees the old contents; a failed allocation leaves v empty ------------- */

static void memory(void **state)
{
    (void)state;
    counter c = {0};
    double x[6] = {1, 0, 2, 0, 3, 4};
    pl_set_allocator(count_alloc, count_free, &c);
    pl_spvec v = {0};
    assert_int_equal(pl_spvec_from_dense(&v, x, 6, NULL), PL_OK);
    long one = c.live;
    assert_true(one > 0);
    for (int k = 0; k < 3; k++) { /* replacing the contents keeps the number of live blocks */
        x[1] = k + 1.0;
        assert_int_equal(pl_spvec_from_dense(&v, x, 6, NULL), PL_OK);
        assert_int_equal(c.live, one);
        assert_int_equal(v.n, 5);
    }
    pl_spvec_free(&v);
    assert_int_equal(c.live, 0);
    pl_set_allocator(NULL, NULL, NULL);

    /* every allocation failing in turn, on a fresh and on a filled v */
    for (int filled = 0; filled <= 1; filled++)
        for (long k = 1; k <= 2; k++) {
            memset(&c, 0, sizeof c);
            pl_set_allocator(count_alloc, count_free, &c);
            pl_spvec w = {0};
            if (filled) assert_int_equal(pl_spvec_from_dense(&w, x, 6, NULL), PL_OK);
            c.calls = 0;
            c.fail_at = k;
            pl_error e = {0};
            pl_status st = pl_spvec_from_dense(&w, x, 6, &e);
            pl_set_allocator(NULL, NULL, NULL);
            assert_int_equal(st, PL_E_NOMEM);
            assert_non_null(strstr(e.message, "sparse vector"));
            assert_int_equal(w.n, 0);
            assert_null(w.idx);
            assert_null(w.val);
            assert_int_equal(c.live, 0);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(compress_expand),
        cmocka_unit_test(special_values),
        cmocka_unit_test(dot_and_axpy),
        cmocka_unit_test(edge_cases),
        cmocka_unit_test(memory),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
