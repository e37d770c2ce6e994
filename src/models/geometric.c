/* Geometric (centrifugal) stiffening of the rotating link: the axial force per unit hub rate
 * squared and the FEM's geometric element matrix (docs/models.md, "Fast rotation").
 *
 * Keeping the axial foreshortening u(x) = -1/2 int_0^x w'(s)^2 ds of the beam in the position
 * (r + x + u, w) of its points in the hub frame adds theta'^2 int rho_L (r + x) u dx +
 * theta'^2 m3 (r + L) u(L) to the kinetic energy; swapping the order of integration,
 * -1/2 theta'^2 int_0^L N(x) w'(x)^2 dx with N(x) = int_x^L rho_L (r + s) ds + m3 (r + L). */
#include "models.h"

double pl_axial_force(const pl_params *p, const pl_derived *d, double x)
{
    double r = p->hub_radius, L = p->length;
    return d->rho_L * (r * (L - x) + 0.5 * (L - x) * (L + x)) + p->tip_mass * (r + L);
}

void pl_fem_geometric_element(const pl_params *p, const pl_derived *d, double xa, double h,
                              double Gn[16])
{
    /* N is quadratic and the Hermite slopes quadratic in x: the integrand has degree 6, which
     * the 4-point Gauss rule (exact to degree 7) integrates exactly */
    static const double gx[4] = {-0.86113631159405257522, -0.33998104358485626480,
                                 0.33998104358485626480, 0.86113631159405257522};
    static const double gw[4] = {0.34785484513745385737, 0.65214515486254614263,
                                 0.65214515486254614263, 0.34785484513745385737};
    for (int a = 0; a < 16; a++) Gn[a] = 0.0;
    for (int g = 0; g < 4; g++) {
        double u = 0.5 * (gx[g] + 1.0), wt = 0.5 * h * gw[g];
        double n = pl_axial_force(p, d, xa + u * h);
        /* slopes of the cubic Hermite functions on [v_a, phi_a, v_b, phi_b] */
        double s[4] = {6.0 * u * (u - 1.0) / h, 1.0 - 4.0 * u + 3.0 * u * u, 6.0 * u * (1.0 - u) / h,
                       u * (3.0 * u - 2.0)};
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++) Gn[4 * a + b] += wt * n * s[a] * s[b];
    }
}
