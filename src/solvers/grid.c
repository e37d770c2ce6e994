/* Frequency grids: linear, logarithmic, and a logarithmic grid refined around the exact poles
 * (and the zeros of one channel), so that the peaks and notches of a lightly damped or undamped
 * response are drawn where they are and not where a coarse grid happens to fall.
 *
 * Refinement: for every pole (and zero) s with im > 0 and f_c = im / (2 pi) in [f_min, f_max]
 * (Hz), the points f_c (1 +- 10^-k), k = PL_GRID_KMIN..PL_GRID_KMAX, are added (those inside the
 * range and not equal to f_c: an undamped pole is never a point of its own cluster, so the
 * response there is large and finite, not singular). The poles come from pl_poles for as many
 * modes as reach past f_max, the zeros from pl_zeros. Sorted, duplicates removed.
 */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PL_GRID_KMIN 2
#define PL_GRID_KMAX 6
#define PL_GRID_FIRST_MODES 16 /* modes asked for first; doubled until past f_max */

/* The common checks: f_min, f_max finite, f_min >= 0 (> 0 on a log scale), n >= 1, and
 * f_min < f_max for n >= 2 (f_min == f_max for n == 1). */
static pl_status check_range(const char *what, double f_min, double f_max, int n, int log_scale,
                             pl_error *err)
{
    if (!isfinite(f_min) || (log_scale ? !(f_min > 0.0) : !(f_min >= 0.0)))
        return pl_fail(err, PL_E_INVALID, "%s grid: f_min = %.17g Hz: out of range (allowed: a finite value %s 0)",
                       what, f_min, log_scale ? ">" : ">=");
    if (!isfinite(f_max) || !(f_max >= f_min))
        return pl_fail(err, PL_E_INVALID, "%s grid: f_max = %.17g Hz: out of range (allowed: finite, >= f_min = %.17g)",
                       what, f_max, f_min);
    if (n < 1) return pl_fail(err, PL_E_INVALID, "%s grid: points = %d: out of range (allowed: 1 or more)", what, n);
    if (n == 1 && f_max != f_min)
        return pl_fail(err, PL_E_INVALID, "%s grid: points = 1 needs f_min = f_max (here %.17g and %.17g Hz)", what,
                       f_min, f_max);
    if (n > 1 && f_max == f_min)
        return pl_fail(err, PL_E_INVALID, "%s grid: points = %d needs f_min < f_max (both %.17g Hz)", what, n, f_min);
    return PL_OK;
}

static pl_status check_increasing(const char *what, const double *f, int n, pl_error *err)
{
    for (int i = 1; i < n; i++)
        if (!(f[i] > f[i - 1]))
            return pl_fail(err, PL_E_INVALID,
                           "%s grid: %d points from %.17g to %.17g Hz are closer than the resolution of a double",
                           what, n, f[0], f[n - 1]);
    return PL_OK;
}

pl_status pl_grid_linear(double f_min_hz, double f_max_hz, int n, double *f_hz, pl_error *err)
{
    if (!f_hz) return pl_fail(err, PL_E_INVALID, "linear grid: no output array (f_hz is NULL)");
    pl_status st = check_range("linear", f_min_hz, f_max_hz, n, 0, err);
    if (st) return st;
    f_hz[0] = f_min_hz;
    for (int i = 1; i < n - 1; i++) f_hz[i] = f_min_hz + (f_max_hz - f_min_hz) * i / (n - 1);
    if (n > 1) f_hz[n - 1] = f_max_hz;
    return check_increasing("linear", f_hz, n, err);
}

pl_status pl_grid_log(double f_min_hz, double f_max_hz, int n, double *f_hz, pl_error *err)
{
    if (!f_hz) return pl_fail(err, PL_E_INVALID, "log grid: no output array (f_hz is NULL)");
    pl_status st = check_range("log", f_min_hz, f_max_hz, n, 1, err);
    if (st) return st;
    double a = log10(f_min_hz), b = log10(f_max_hz);
    f_hz[0] = f_min_hz;
    for (int i = 1; i < n - 1; i++) f_hz[i] = pow(10.0, a + (b - a) * i / (n - 1));
    if (n > 1) f_hz[n - 1] = f_max_hz;
    return check_increasing("log", f_hz, n, err);
}

static int cmp_double(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

/* Appends the cluster of f_c (Hz) inside [lo, hi] to f (room checked by the caller). */
static int add_cluster(double fc, double lo, double hi, double *f, int m)
{
    if (!(fc >= lo && fc <= hi)) return m;
    for (int k = PL_GRID_KMIN; k <= PL_GRID_KMAX; k++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            double x = fc * (1.0 + sgn * pow(10.0, -k));
            if (x >= lo && x <= hi && x != fc) f[m++] = x;
        }
    return m;
}

pl_status pl_poles_upto(const pl_system *s, double f_max, pl_pole_result *r, pl_error *err)
{
    if (!r) return pl_fail(err, PL_E_INVALID, "poles: no result to fill (out is NULL)");
    memset(r, 0, sizeof *r);
    if (!s) return pl_fail(err, PL_E_INVALID, "poles: no system");
    if (!(f_max >= 0.0)) return pl_fail(err, PL_E_INVALID, "poles: f_max = %.17g Hz: out of range (allowed: >= 0)", f_max);
    int nq = pl_system_ndof(s), count = nq < PL_GRID_FIRST_MODES ? nq : PL_GRID_FIRST_MODES;
    for (;;) {
        pl_pole_result t;
        pl_error e2 = {0};
        pl_status st = pl_poles(s, count, PL_POLES_AUTO, &t, &e2);
        if (st) {
            /* the full FEM above the size whose electrical modes pl_modes gives: keep the
             * mechanical ones already found */
            if (st == PL_E_INVALID && r->count > 0) return PL_OK;
            return pl_fail(err, st, "%s", e2.message);
        }
        pl_pole_result_free(r);
        *r = t;
        /* the natural frequency of the last mode, sqrt(|s1 s2|), past f_max: done */
        int last = t.count - 1;
        double wn = last >= 1 && t.mode[last - 1] == t.mode[last]
                        ? sqrt(hypot(t.re[last - 1], t.im[last - 1]) * hypot(t.re[last], t.im[last]))
                        : hypot(t.re[last], t.im[last]);
        if (count >= nq || wn > 2.0 * PL_PI * f_max) return PL_OK;
        count = 2 * count > nq ? nq : 2 * count;
    }
}

pl_status pl_grid_refined_at(double f_min_hz, double f_max_hz, int n_base, const double *f_c_hz, int nc,
                             double **f_hz, int *n, pl_error *err)
{
    if (!f_hz || !n) return pl_fail(err, PL_E_INVALID, "refined grid: no output (f_hz or n is NULL)");
    *f_hz = NULL;
    *n = 0;
    if (n_base < 2)
        return pl_fail(err, PL_E_INVALID, "refined grid: points = %d: out of range (allowed: 2 or more)", n_base);
    if (nc < 0 || (nc > 0 && !f_c_hz))
        return pl_fail(err, PL_E_INVALID, "refined grid: %d centre frequencies and no array", nc);
    pl_status st = check_range("refined", f_min_hz, f_max_hz, n_base, 1, err);
    if (st) return st;
    size_t cap = (size_t)n_base + (size_t)nc * 2 * (PL_GRID_KMAX - PL_GRID_KMIN + 1);
    double *f = pl_dalloc(cap, err);
    if (!f) return pl_fail(err, PL_E_NOMEM, "refined grid: out of memory for %zu points", cap);
    if ((st = pl_grid_log(f_min_hz, f_max_hz, n_base, f, err)) != PL_OK) {
        pl_free(f);
        return st;
    }
    int m = n_base;
    for (int i = 0; i < nc; i++)
        if (isfinite(f_c_hz[i])) m = add_cluster(f_c_hz[i], f_min_hz, f_max_hz, f, m);
    qsort(f, (size_t)m, sizeof(double), cmp_double);
    int u = 0;
    for (int i = 0; i < m; i++)
        if (u == 0 || f[i] != f[u - 1]) f[u++] = f[i];
    *f_hz = f;
    *n = u;
    return PL_OK;
}

pl_status pl_grid_refined(const pl_system *s, double f_min_hz, double f_max_hz, int n_base,
                          int input, int output, double **f_hz, int *n, pl_error *err)
{
    if (!f_hz || !n) return pl_fail(err, PL_E_INVALID, "refined grid: no output (f_hz or n is NULL)");
    *f_hz = NULL;
    *n = 0;
    if (!s) return pl_fail(err, PL_E_INVALID, "refined grid: no system");
    if (n_base < 2)
        return pl_fail(err, PL_E_INVALID, "refined grid: points = %d: out of range (allowed: 2 or more)", n_base);
    pl_status st = check_range("refined", f_min_hz, f_max_hz, n_base, 1, err);
    if (st) return st;
    int with_zeros = input >= 0 || output >= 0;
    if (with_zeros && (input < 0 || input >= pl_system_ninputs(s)))
        return pl_fail(err, PL_E_INVALID, "refined grid: input = %d: out of range (allowed: 0 to %d, or -1 with output -1)",
                       input, pl_system_ninputs(s) - 1);
    if (with_zeros && (output < 0 || output >= pl_system_noutputs(s)))
        return pl_fail(err, PL_E_INVALID, "refined grid: output = %d: out of range (allowed: 0 to %d, or -1 with input -1)",
                       output, pl_system_noutputs(s) - 1);
    pl_pole_result pr;
    if ((st = pl_poles_upto(s, f_max_hz, &pr, err)) != PL_OK) return st;
    pl_zero_result zr = {0};
    if (with_zeros && (st = pl_zeros(s, input, output, &zr, err)) != PL_OK) {
        pl_pole_result_free(&pr);
        return st;
    }
    double *fc = pl_dalloc((size_t)(pr.count + zr.count) + 1, err);
    int nc = 0;
    if (fc) {
        for (int i = 0; i < pr.count; i++)
            if (pr.im[i] > 0.0) fc[nc++] = pr.im[i] / (2.0 * PL_PI);
        for (int i = 0; i < zr.count; i++) /* notches: zeros nearer the axis than 45 degrees */
            if (zr.im[i] > 0.0 && fabs(zr.re[i]) < zr.im[i]) fc[nc++] = zr.im[i] / (2.0 * PL_PI);
        st = pl_grid_refined_at(f_min_hz, f_max_hz, n_base, fc, nc, f_hz, n, err);
    } else {
        st = pl_fail(err, PL_E_NOMEM, "refined grid: out of memory for %d centres", pr.count + zr.count);
    }
    pl_free(fc);
    pl_pole_result_free(&pr);
    pl_zero_result_free(&zr);
    return st;
}
