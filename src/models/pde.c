/* Exact linearized PDE, natural frequencies.
 *
 * Free vibration of the linearized eqs. 29-32 (mu_L = 0, V = 0): with y = w + x theta and
 * EI* = c_L - h_L^2/beta_L, rho_L y'' + EI* y'''' = 0, y(0) = 0, I_h theta'' = EI* y''(0) with
 * theta = y'(0), EI* y''(L) = 0, EI* y'''(L) = m3 y''(L) (dots). At y = Y(x) e^{j omega t},
 * Y'''' = b^4 Y with b^4 = rho_L omega^2 / EI*. In z = bL, t = x/L and derivatives scaled by
 * 1/z each, the four conditions read
 *     Y(0) = 0,                        Y''(0) + gamma Y'(0) = 0,  gamma = eta z^3,
 *     Y''(1) = 0,                      Y'''(1) + mu z Y(1) = 0,
 * with eta = I_h/(rho_L L^3) and mu = m3/(rho_L L). Their 4x4 determinant, in the basis
 * (cos, sin, cosh, sinh), is 2 times
 *     eta z^3 [1 + cos z cosh z + mu z (cos z sinh z - sin z cosh z)]
 *       + (sin z cosh z - cos z sinh z) + 2 mu z sin z sinh z,
 * which for mu = 0 is the classical hub-beam equation. A hub radius r (root at r from the axis)
 * turns y(0) = 0 into y(0) = r theta and the hub equation into I_h theta'' = EI* (y''(0) -
 * r y'''(0)) (the shear force at the root acts with the arm r): with rr = r/L the root rows read
 *     Y(0) - rr z Y'(0) = 0,           Y''(0) - rr z Y'''(0) + gamma Y'(0) = 0,
 * and the determinant is evaluated numerically. For large z cosh and sinh are replaced by
 * e^{-zt} and e^{z(t-1)} (bounded on [0, 1]); that basis change multiplies the determinant by
 * 2 e^{-z} > 0, so the sign is the same in both and roots bracket across the switch. */
#include "internal.h"

#include <float.h>
#include <math.h>

#define PDE_SWITCH 2.0   /* z above which the hyperbolic pair is replaced by exponentials */
#define PDE_GRID 0.01    /* grid step in z for bracketing (root spacing is about pi) */
#define PDE_ZSTART 1e-3  /* first grid point (z = 0 is the rigid mode, counted separately) */

/* Scaled value and first three scaled derivatives of the four basis functions at t. */
static void basis(double z, double t, double f[4][4])
{
    double c = cos(z * t), s = sin(z * t);
    /* f[d][k]: derivative d of function k */
    f[0][0] = c;  f[1][0] = -s; f[2][0] = -c; f[3][0] = s;
    f[0][1] = s;  f[1][1] = c;  f[2][1] = -s; f[3][1] = -c;
    if (z <= PDE_SWITCH) {
        double ch = cosh(z * t), sh = sinh(z * t);
        f[0][2] = ch; f[1][2] = sh; f[2][2] = ch; f[3][2] = sh;
        f[0][3] = sh; f[1][3] = ch; f[2][3] = sh; f[3][3] = ch;
    } else {
        double e = exp(-z * t), g = exp(z * (t - 1.0));
        f[0][2] = e; f[1][2] = -e; f[2][2] = e; f[3][2] = -e;
        f[0][3] = g; f[1][3] = g;  f[2][3] = g; f[3][3] = g;
    }
}

/* Determinant of a 4x4 matrix by Gaussian elimination with partial pivoting. */
static double det4(double a[4][4])
{
    double d = 1.0;
    for (int k = 0; k < 4; k++) {
        int piv = k;
        for (int i = k + 1; i < 4; i++)
            if (fabs(a[i][k]) > fabs(a[piv][k])) piv = i;
        if (a[piv][k] == 0.0) return 0.0;
        if (piv != k) {
            for (int j = 0; j < 4; j++) {
                double tmp = a[k][j];
                a[k][j] = a[piv][j];
                a[piv][j] = tmp;
            }
            d = -d;
        }
        d *= a[k][k];
        for (int i = k + 1; i < 4; i++) {
            double m = a[i][k] / a[k][k];
            for (int j = k; j < 4; j++) a[i][j] -= m * a[k][j];
        }
    }
    return d;
}

/* Scaled characteristic determinant (bounded for all z; rows normalized by positive factors). */
static double char_det(double z, double eta, double mu, double rr)
{
    double f0[4][4], f1[4][4], a[4][4];
    basis(z, 0.0, f0);
    basis(z, 1.0, f1);
    double gamma = isinf(eta) ? 0.0 : eta * z * z * z, rz = rr * z;
    for (int k = 0; k < 4; k++) {
        if (rr == 0.0) {
            a[0][k] = f0[0][k];
            a[1][k] = isinf(eta) ? f0[1][k] : (f0[2][k] + gamma * f0[1][k]) / (1.0 + gamma);
        } else {
            a[0][k] = (f0[0][k] - rz * f0[1][k]) / (1.0 + rz);
            a[1][k] = isinf(eta) ? f0[1][k]
                                 : (f0[2][k] - rz * f0[3][k] + gamma * f0[1][k]) / (1.0 + rz + gamma);
        }
        a[2][k] = f1[2][k];
        a[3][k] = (f1[3][k] + mu * z * f1[0][k]) / (1.0 + mu * z);
    }
    return det4(a);
}

/* Refines a sign change of char_det on [a, b] to full precision (Illinois regula falsi with a
 * bisection safeguard). */
static int refine(double eta, double mu, double rr, double a, double fa, double b, double fb,
                  double *root)
{
    int side = 0;
    for (int it = 0; it < 200; it++) {
        double c = (a * fb - b * fa) / (fb - fa);
        if (!(c > a && c < b)) c = 0.5 * (a + b);
        if (b - a <= 4.0 * DBL_EPSILON * b) break;
        double fc = char_det(c, eta, mu, rr);
        if (fc == 0.0) {
            *root = c;
            return 0;
        }
        if ((fc > 0) == (fb > 0)) {
            b = c;
            fb = fc;
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = c;
            fa = fc;
            if (side == 1) fb *= 0.5;
            side = 1;
        }
        /* bisect when the interval shrinks too slowly */
        if (it % 8 == 7) {
            double m = 0.5 * (a + b), fm = char_det(m, eta, mu, rr);
            if (fm == 0.0) {
                *root = m;
                return 0;
            }
            if ((fm > 0) == (fb > 0)) { b = m; fb = fm; }
            else { a = m; fa = fm; }
            side = 0;
        }
    }
    if (b - a > 64.0 * DBL_EPSILON * b) return -1;
    *root = fabs(fa) < fabs(fb) ? a : b;
    return 0;
}

/* The first `count` roots for the hub radius ratio rr = r/L (>= 0). */
static pl_status roots(double eta, double mass_ratio, double rr, int count, double *bl, pl_error *err)
{
    if (!(eta >= 0.0) || isnan(eta))
        return pl_fail(err, PL_E_INVALID, "pde roots: eta = %.17g: out of range (allowed: >= 0, or inf for a clamped root)", eta);
    if (!(mass_ratio >= 0.0) || !isfinite(mass_ratio))
        return pl_fail(err, PL_E_INVALID, "pde roots: tip mass ratio = %.17g: out of range (allowed: a finite number >= 0)", mass_ratio);
    if (count < 0 || count > 100000)
        return pl_fail(err, PL_E_INVALID, "pde roots: count = %d: out of range (allowed: 0 to 100000)", count);
    int found = 0;
    double z0 = PDE_ZSTART, f0 = char_det(z0, eta, mass_ratio, rr);
    /* roots lie near (n - 1/2) pi .. n pi: a generous bound on the search */
    double zmax = (count + 2.0) * PL_PI + 10.0;
    for (long i = 1; found < count; i++) {
        double z1 = PDE_ZSTART + (double)i * PDE_GRID;
        if (z1 > zmax)
            return pl_fail(err, PL_E_NUMERIC,
                           "pde roots: found %d of %d roots below bL = %.6g (eta = %.6g, tip mass ratio = %.6g)",
                           found, count, zmax, eta, mass_ratio);
        double f1 = char_det(z1, eta, mass_ratio, rr);
        if (f1 == 0.0) {
            bl[found++] = z1;
            /* step past the exact zero so it is not counted twice */
            i++;
            z0 = PDE_ZSTART + (double)i * PDE_GRID;
            f0 = char_det(z0, eta, mass_ratio, rr);
            if (f0 == 0.0)
                return pl_fail(err, PL_E_NUMERIC, "pde roots: determinant vanishes at two grid points near bL = %.6g", z1);
            continue;
        }
        if ((f0 > 0) != (f1 > 0)) {
            double r;
            if (refine(eta, mass_ratio, rr, z0, f0, z1, f1, &r))
                return pl_fail(err, PL_E_NUMERIC, "pde roots: root %d in [%.17g, %.17g] did not converge",
                               found + 1, z0, z1);
            bl[found++] = r;
        }
        z0 = z1;
        f0 = f1;
    }
    return PL_OK;
}

pl_status pl_pde_roots(double eta, double mass_ratio, int count, double *bl, pl_error *err)
{
    return roots(eta, mass_ratio, 0.0, count, bl, err);
}

pl_status pl_pde_frequencies(const pl_params *p, int count, double *omega_rad_s, pl_error *err)
{
    pl_status st = pl_params_validate(p, err);
    if (st) return st;
    if (count < 1 || count > 100000)
        return pl_fail(err, PL_E_INVALID, "pde frequencies: count = %d: out of range (allowed: 1 to 100000)", count);
    pl_derived d;
    pl_params_derive(p, &d);
    if (d.EI_eff == 0.0 || d.stability_case == 3)
        return pl_fail(err, PL_E_INVALID,
                       "pde frequencies: EI* = c_L - h_L^2/beta_L = %.6g N m^2 vanishes (h12 = %.17g V/m, stability case 3): the linearized PDE is degenerate",
                       d.EI_eff, p->h12);
    double L = p->length;
    double eta = p->hub_inertia / (d.rho_L * L * L * L);
    double mu = p->tip_mass / (d.rho_L * L);
    omega_rad_s[0] = 0.0; /* rigid rotation of the free hub */
    if (count == 1) return PL_OK;
    st = roots(eta, mu, p->hub_radius / L, count - 1, omega_rad_s + 1, err);
    if (st) return st;
    /* omega = (bL)^2 sqrt(EI* / rho_L) / L^2. For EI* < 0 (case 2) omega^2 < 0: with
     * EI* -> -EI*, omega^2 -> -sigma^2 the problem is the same, so the divergence rates sigma
     * follow from the same roots; they are returned negative (as pl_modes does). */
    double scale = sqrt(fabs(d.EI_eff) / d.rho_L) / (L * L), sign = d.EI_eff > 0.0 ? 1.0 : -1.0;
    for (int i = 1; i < count; i++) omega_rad_s[i] = sign * omega_rad_s[i] * omega_rad_s[i] * scale;
    return PL_OK;
}
