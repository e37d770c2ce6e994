/* Assumed-modes model (paper eqs. 28-78, with the corrections of docs/errata.md).
 *
 * The deflection is expanded in the constrained (clamped-base, tip-mass) modes of the beam,
 * w(x, t) = sum_i psi_i(x) q_i(t) (eq. 66), and the generalized coordinates are
 * Q = [theta, q_1 .. q_N] (eq. 68). The model fills the common system of system.h with the
 * identity hub transform and no condensed coordinates:
 *   M0 = M_A at rest (eqs. 70-71), K = K_A (eq. 73), G = rho_L I on q (the rho_L sum q_i^2 of
 *   d in eq. 70), B from the virtual work (eq. 74) plus a transverse tip force, and
 *   C = [theta; w(L); root strain].
 * A hub radius r moves the root to r from the axis: every moment arm x becomes r + x. The
 * geometric stiffening subtracts G_N = int N psi_i' psi_j' dx from G (dense), and a spin rate
 * Omega turns K into K - Omega^2 G with no hub term left (docs/models.md, "Fast rotation").
 * Units: v_i, gamma_i dimensionless; psi_i in m^-1/2 (normalization (59)), so q_i in m^1.5.
 */
#include "models.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ---- roots of the frequency equation (46) -------------------------------------------- */

/* Eq. (46) divided by cosh v (finite for every v > 0): r = m3 / (rho_L L). */
static double freq_eq(double v, double r)
{
    return 1.0 / cosh(v) + cos(v) + r * v * (tanh(v) * cos(v) - sin(v));
}

/* Clamped-pinned limit (r -> infinity): sin v cosh v - cos v sinh v = 0, divided by cosh v. */
static double pinned_eq(double v, double r)
{
    (void)r;
    return sin(v) - tanh(v) * cos(v);
}

/* Bisection to the last bit on [a, b], where f(a) and f(b) differ in sign. */
static double bisect(double (*f)(double, double), double r, double a, double b)
{
    double fa = f(a, r);
    for (int it = 0; it < 400; it++) {
        double m = a + 0.5 * (b - a);
        if (m <= a || m >= b) break;
        double fm = f(m, r);
        if (fm == 0.0) return m;
        if ((fm < 0.0) == (fa < 0.0)) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    /* return whichever end has the smaller residual */
    return fabs(f(a, r)) <= fabs(f(b, r)) ? a : b;
}

pl_status pl_amm_roots(double mass_ratio, int n, double *v, pl_error *err)
{
    if (!(mass_ratio >= 0.0) || !isfinite(mass_ratio))
        return pl_fail(err, PL_E_INVALID, "amm roots: mass ratio = %.17g: not allowed (allowed: >= 0)",
                       mass_ratio);
    if (n < 1 || n > PL_MAX_MODES)
        return pl_fail(err, PL_E_INVALID, "amm roots: n = %d: out of range (allowed: 1 to %d)", n,
                       PL_MAX_MODES);
    /* For r = 0 (clamped-free) the i-th root lies in ((i-1) pi, i pi), where cos v = -1/cosh v
     * has exactly one solution; the clamped-pinned root cp_i lies in (i pi, i pi + pi/2), where
     * sin v - tanh v cos v is monotone. A tip mass lowers every root, but not below the next
     * lower clamped-pinned one (interlacing of constrained eigenvalues), so root i of (46) is the
     * single root in (cp_{i-1}, cf_i], cp_0 = 0, and the next root lies above cp_i. The scan
     * runs over (cp_{i-1}, cp_i), whose ends are never roots for r > 0 (there eq. 46 reduces to
     * 1/cosh v + cos v != 0), so a root at cf_i - 1e-300 is not lost to rounding. Each bracket
     * is scanned to prove it holds exactly one sign change: no root is missed or repeated. */
    double cp_prev = 0.0;
    for (int i = 1; i <= n; i++) {
        double cf = bisect(freq_eq, 0.0, (i - 1) * PL_PI, i * PL_PI);
        double cp = bisect(pinned_eq, 0.0, i * PL_PI, i * PL_PI + 0.5 * PL_PI);
        if (mass_ratio == 0.0) {
            v[i - 1] = cf;
        } else {
            double lo = cp_prev, hi = cp;
            const int scan = 64;
            int changes = 0;
            double a = lo, ra = lo, rb = hi;
            int neg_a = freq_eq(lo, mass_ratio) < 0.0;
            for (int k = 1; k <= scan; k++) {
                double b = k == scan ? hi : lo + (hi - lo) * k / scan;
                int neg_b = freq_eq(b, mass_ratio) < 0.0;
                if (neg_b != neg_a && changes++ == 0) {
                    ra = a;
                    rb = b;
                }
                a = b;
                neg_a = neg_b;
            }
            if (changes != 1)
                return pl_fail(err, PL_E_NUMERIC,
                               "amm roots: eq. 46 has %d sign changes in bracket %d [%.17g, %.17g] "
                               "(mass ratio %.17g): expected exactly 1",
                               changes, i, lo, hi, mass_ratio);
            v[i - 1] = bisect(freq_eq, mass_ratio, ra, rb);
        }
        cp_prev = cp;
    }
    return PL_OK;
}

/* ---- mode shapes (eq. 54) -------------------------------------------------------------- */

typedef struct amm_model {
    int n;
    double L;       /* m */
    double *v;      /* roots of (46) */
    double *gamma;  /* eq. (51) */
    double *dscale; /* (1 - gamma) e^v, finite for any v */
    double *A;      /* eq. (61), m^-1/2 */
} amm_model;

static void amm_model_free(void *p)
{
    amm_model *m = p;
    if (!m) return;
    pl_free(m->v);
    pl_free(m);
}

/* gamma (eq. 51) and (1 - gamma) e^v. With s = v x / L, cosh s - gamma sinh s
 * = e^-s + (1 - gamma) sinh s, and (1 - gamma) = e^-v 2 (sin v - cos v - e^-v) /
 * (1 - e^-2v + 2 e^-v sin v): every term below is O(1), nothing cancels catastrophically. */
static void mode_constants(double v, double *gamma, double *dscale)
{
    double e = exp(-v);
    double ds = 2.0 * (sin(v) - cos(v) - e) / (1.0 - e * e + 2.0 * e * sin(v));
    *dscale = ds;
    *gamma = 1.0 - ds * e;
}

/* Unnormalized psi-bar (eq. 54) and its derivatives in s (d/dx = (v/L) d/ds): out[0..3]. */
static void mode_eval(double v, double gamma, double ds, double s, double out[4])
{
    double e = exp(-s), ep = exp(s - v), em = exp(-s - v);
    double dsh = 0.5 * ds * (ep - em), dch = 0.5 * ds * (ep + em); /* (1-gamma) sinh s, cosh s */
    double c = cos(s), sn = sin(s);
    out[0] = e + dsh - c + gamma * sn;
    out[1] = -e + dch + sn + gamma * c;
    out[2] = e + dsh + c - gamma * sn;
    out[3] = -e + dch - sn - gamma * c;
}

/* psi_i and its first two x-derivatives at x (m), normalized. */
static void psi(const amm_model *m, int i, double x, double *p0, double *p1, double *p2)
{
    double out[4], k = m->v[i] / m->L;
    mode_eval(m->v[i], m->gamma[i], m->dscale[i], m->v[i] * x / m->L, out);
    if (p0) *p0 = m->A[i] * out[0];
    if (p1) *p1 = m->A[i] * k * out[1];
    if (p2) *p2 = m->A[i] * k * k * out[2];
}

static pl_status amm_deflection(const pl_system *s, const double *r, double x, double *w,
                                double *curvature)
{
    const amm_model *m = s->model;
    double wv = 0.0, cv = 0.0;
    for (int i = 0; i < m->n; i++) {
        double p0, p2;
        psi(m, i, x, &p0, NULL, &p2);
        wv += p0 * r[i + 1];
        cv += p2 * r[i + 1];
    }
    *w = wv;
    *curvature = cv;
    return PL_OK;
}

/* ---- the system ------------------------------------------------------------------------ */

/* Coordinates theta, q_1..q_n; w = sum psi_i q_i with psi_i in m^-1/2, so q_i in m^1.5. */
static void amm_dof_name(const pl_system *s, int j, char buf[PL_NAME_LEN])
{
    (void)s;
    if (j == 0) snprintf(buf, PL_NAME_LEN, "theta");
    else snprintf(buf, PL_NAME_LEN, "q%d", j);
}

static const char *amm_dof_unit(const pl_system *s, int j)
{
    (void)s;
    return j == 0 ? "rad" : "m^1.5";
}

double pl_amm_estimate_bytes(const pl_model_options *o, int n_patches)
{
    double n = o->size + 1.0;
    return 8.0 * n * n * 12.0 + 8.0 * n * (n_patches + 8.0);
}

#define AMM_QPTS 24 /* Gauss-Legendre points per panel */

pl_status pl_amm_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err)
{
    *out = NULL;
    int n = o->size, nz = n + 1;
    if (n < 1 || n > PL_MAX_MODES)
        return pl_fail(err, PL_E_INVALID, "modes = %d: out of range (allowed: 1 to %d)", n,
                       PL_MAX_MODES);
    pl_system *s = NULL;
    /* G = rho_L I (diagonal), minus the dense G_N with stiffening; none when linearized about a
     * spin (its term is then in K) */
    int stiff = o->stiffening, spun = o->spin_rate != 0.0;
    pl_status st = pl_sys_alloc(&s, p, o, nz, n, stiff && !spun ? n : 0, 3, 0, 0, err);
    if (st) return st;
    const pl_derived *d = &s->d;
    double L = p->length, m3 = p->tip_mass, rho = d->rho_L, r = p->hub_radius;
    double om2 = o->spin_rate * o->spin_rate;

    amm_model *m = pl_calloc(1, sizeof *m);
    if (!m) {
        pl_system_free(s);
        return pl_fail(err, PL_E_NOMEM, "amm: out of memory for %d modes", n);
    }
    s->model = m;
    s->model_free = amm_model_free;
    m->n = n;
    m->L = L;
    m->v = pl_dalloc(4 * (size_t)n, err); /* v, gamma, dscale, A in one block */
    /* quadrature: n + 4 panels (each under half a wavelength of the highest mode) */
    int panels = n + 4, nq = panels * AMM_QPTS;
    int nu = s->nu;
    double *xq = pl_dalloc((size_t)nq * (3 + 2 * (size_t)n) + (size_t)nz * (size_t)(nu + 3), err);
    if (!m->v || !xq) {
        pl_free(xq);
        pl_system_free(s);
        return pl_fail(err, PL_E_NOMEM, "amm: out of memory for %d modes", n);
    }
    m->gamma = m->v + n;
    m->dscale = m->v + 2 * n;
    m->A = m->v + 3 * n;
    double *wq = xq + nq, *Nq = wq + nq; /* nodes, weights, axial force N(x) at the nodes */
    double *P0 = Nq + nq, *P1 = P0 + (size_t)nq * n; /* psi, psi' at the nodes */
    double *B = P1 + (size_t)nq * n, *C = B + (size_t)nz * nu; /* dense nz x nu, 3 x nz (rows) */

    st = pl_amm_roots(m3 / (rho * L), n, m->v, err);
    if (st) {
        pl_free(xq);
        pl_system_free(s);
        return st;
    }
    double gx[AMM_QPTS], gw[AMM_QPTS];
    pl_gauss_legendre(AMM_QPTS, gx, gw);
    for (int k = 0; k < panels; k++) {
        double a = L * k / panels, h = L / panels;
        for (int j = 0; j < AMM_QPTS; j++) {
            xq[k * AMM_QPTS + j] = a + 0.5 * h * (gx[j] + 1.0);
            wq[k * AMM_QPTS + j] = 0.5 * h * gw[j];
            Nq[k * AMM_QPTS + j] = pl_axial_force(p, d, xq[k * AMM_QPTS + j]);
        }
    }
    for (int i = 0; i < n; i++) {
        mode_constants(m->v[i], &m->gamma[i], &m->dscale[i]);
        double kv = m->v[i] / L, e[4], int2 = 0.0;
        for (int q = 0; q < nq; q++) {
            mode_eval(m->v[i], m->gamma[i], m->dscale[i], m->v[i] * xq[q] / L, e);
            P0[(size_t)i * nq + q] = e[0];
            P1[(size_t)i * nq + q] = kv * e[1];
            int2 += wq[q] * e[0] * e[0];
        }
        mode_eval(m->v[i], m->gamma[i], m->dscale[i], m->v[i], e);
        m->A[i] = 1.0 / sqrt(int2 + (m3 / rho) * e[0] * e[0]); /* eq. (61), any m3 */
        for (int q = 0; q < nq; q++) {
            P0[(size_t)i * nq + q] *= m->A[i];
            P1[(size_t)i * nq + q] *= m->A[i];
        }
    }

    /* M0 = M_A at rest (eqs. 70-71); moment arms r + x. */
    /* mu_L h_L^2 / beta_L^2 of eq. 71 (none for a bare beam) */
    double elec = d->beta_L > 0.0 ? d->mu_L * d->h_L * d->h_L / (d->beta_L * d->beta_L) : 0.0;
    PL_BAND_AT(&s->M0, 0, 0) = p->hub_inertia + rho * L * L * L / 3.0 + m3 * L * L +
                               r * (rho * (L * L + r * L) + m3 * (2.0 * L + r));
    for (int i = 0; i < n; i++) {
        double pl0, pr2;
        psi(m, i, L, &pl0, NULL, NULL);
        psi(m, i, 0.0, NULL, NULL, &pr2);
        double xm = 0.0, x0m = 0.0;
        const double *pi0 = &P0[(size_t)i * nq], *pi1 = &P1[(size_t)i * nq];
        for (int q = 0; q < nq; q++) xm += wq[q] * xq[q] * pi0[q];
        if (r != 0.0)
            for (int q = 0; q < nq; q++) x0m += wq[q] * pi0[q];
        /* rho_L int (r + x) psi_i + m3 (r + L) psi_i(L), the r terms last (r = 0: eq. 71) */
        double mA = rho * xm + m3 * L * pl0 + r * (rho * x0m + m3 * pl0);
        PL_BAND_AT(&s->M0, 0, i + 1) = mA;
        PL_BAND_AT(&s->M0, i + 1, 0) = mA;
        for (int j = 0; j <= i; j++) {
            const double *pj1 = &P1[(size_t)j * nq];
            double sij = 0.0, gn = 0.0;
            for (int q = 0; q < nq; q++) sij += wq[q] * pi1[q] * pj1[q];
            if (stiff) /* G_N (same quadrature: the axial force N is a smooth quadratic) */
                for (int q = 0; q < nq; q++) gn += wq[q] * Nq[q] * pi1[q] * pj1[q];
            double v = elec * sij + (i == j ? rho : 0.0);
            PL_BAND_AT(&s->M0, i + 1, j + 1) = v;
            PL_BAND_AT(&s->M0, j + 1, i + 1) = v;
            /* G = rho_L I - G_N (the modes are rho_L-orthonormal with the tip mass, eq. 59) */
            double g = (i == j ? rho : 0.0) - gn;
            if (spun) { /* K - Omega^2 G; the diagonal is set below */
                PL_BAND_AT(&s->K, i + 1, j + 1) = -om2 * g;
                PL_BAND_AT(&s->K, j + 1, i + 1) = -om2 * g;
            } else if (stiff) {
                PL_BAND_AT(&s->G, i + 1, j + 1) = g;
                PL_BAND_AT(&s->G, j + 1, i + 1) = g;
            }
        }
        /* K_A (eq. 73): omega_i^2 rho_L = EI* (v_i/L)^4 by (60); negative in stability case 2. */
        double kv = m->v[i] / L;
        if (spun) PL_BAND_AT(&s->K, i + 1, i + 1) += d->EI_eff * kv * kv * kv * kv;
        else PL_BAND_AT(&s->K, i + 1, i + 1) = d->EI_eff * kv * kv * kv * kv;
        if (!stiff && !spun) PL_BAND_AT(&s->G, i + 1, i + 1) = rho;
        /* B (eq. 74): torque on theta; patch voltage -(b h_L/beta_L)(psi'(x_b) - psi'(x_a));
         * tip force F does work F ((r + L) d theta + d w(L)). */
        for (int k = 0; k < p->n_patches; k++) {
            double da, db;
            psi(m, i, p->patch[k].x_start, NULL, &da, NULL);
            psi(m, i, p->patch[k].x_end, NULL, &db, NULL);
            B[(size_t)(k + 1) * nz + (size_t)(i + 1)] = -(p->b * d->h_L / d->beta_L) * (db - da);
        }
        B[(size_t)(nu - 1) * nz + (size_t)(i + 1)] = pl0;
        /* C: tip deflection and root strain -(a/2 + c1) w''(0) at the upper layer's surface */
        C[(size_t)1 * nz + (size_t)(i + 1)] = pl0;
        C[(size_t)2 * nz + (size_t)(i + 1)] = -(0.5 * p->a + p->c1) * pr2;
    }
    B[0] = 1.0;
    B[(size_t)(nu - 1) * nz] = r + L;
    C[0] = 1.0;
    for (int j = 0; !st && j < nu; j++) st = pl_sys_compress(&s->B[j], &B[(size_t)j * nz], nz, err);
    for (int k = 0; !st && k < 3; k++) st = pl_sys_compress(&s->C[k], &C[(size_t)k * nz], nz, err);
    pl_free(xq);
    if (st) {
        pl_system_free(s);
        return st;
    }

    s->dof_name = amm_dof_name;
    s->dof_unit = amm_dof_unit;
    static const char *on[3] = {"theta", "tip", "strain"}, *ou[3] = {"rad", "m", "1"};
    for (int k = 0; k < 3; k++) {
        strcpy(s->out_name[k], on[k]);
        strcpy(s->out_unit[k], ou[k]);
    }
    s->deflection = amm_deflection;
    st = pl_sys_finish(s, err);
    if (st) {
        pl_system_free(s);
        return st;
    }
    *out = s;
    return PL_OK;
}
