/* Physical parameters: the paper's Table 1, validation, derived per-length quantities. */
#include "internal.h"

#include <math.h>
#include <string.h>

void pl_params_default(pl_params *p)
{
    memset(p, 0, sizeof *p);
    p->hub_inertia = 0.05; /* kg m^2 */
    p->a = 0.008;          /* m */
    p->c1 = 0.008;         /* m */
    p->c2 = 0.004;         /* m */
    p->b = 0.01;           /* m */
    p->rho1 = 500.0;       /* kg/m^3 */
    p->rho2 = 500.0;       /* kg/m^3 */
    p->tip_mass = 0.0;     /* kg */
    p->length = 1.0;       /* m */
    p->c11_beam = 3e8;     /* N/m^2 */
    p->c11_piezo = 3e8;    /* N/m^2 */
    p->mu33 = 1.2e-6;      /* H/m */
    p->beta22 = 4e12;      /* m/F */
    p->h12 = 1e9;          /* V/m */
    p->n_patches = 4;      /* four equal patches; patch 1 is "the voltage at the base" */
    for (int k = 0; k < 4; k++) {
        p->patch[k].x_start = 0.25 * k;
        p->patch[k].x_end = 0.25 * (k + 1);
    }
}

/* Coupling per unit length divided by h12 (nomenclature): h_L = h12 * kappa. */
static double coupling_factor(const pl_params *p)
{
    return 0.5 * p->b * (p->c1 - p->c2) * (p->c1 + p->c2 + p->a);
}

void pl_params_derive(const pl_params *p, pl_derived *d)
{
    double a = p->a, c1 = p->c1, c2 = p->c2, b = p->b;
    d->rho_L = (c1 + c2) * b * p->rho2 + a * b * p->rho1;
    double r = p->hub_radius, L = p->length;
    d->c_L = b / 3.0 *
             (p->c11_beam * a * a * a / 4.0 +
              p->c11_piezo * (pow(a / 2 + c1, 3) + pow(a / 2 + c2, 3) - a * a * a / 4.0));
    double kappa = coupling_factor(p);
    d->h_L = p->h12 * kappa;
    d->beta_L = b * (c1 + c2) * p->beta22;
    d->mu_L = b * (c1 + c2) * p->mu33;
    int bare = c1 + c2 == 0.0; /* no piezo layers: no electrical quantities at all */
    d->EI_eff = bare ? d->c_L : d->c_L - d->h_L * d->h_L / d->beta_L;
    d->h12_critical = kappa != 0.0 ? sqrt(d->c_L * d->beta_L) / fabs(kappa) : INFINITY;
    /* I_h + int rho_L (r + x)^2 dx + m3 (r + L)^2; the r terms are added last, so that r = 0
     * gives the paper's value to the bit */
    d->J_total = p->hub_inertia + d->rho_L * pow(L, 3) / 3.0 + p->tip_mass * L * L +
                 r * (d->rho_L * (L * L + r * L) + p->tip_mass * (2.0 * L + r));
    double margin = d->c_L * d->beta_L - d->h_L * d->h_L; /* eqs. 47-49 */
    if (bare) d->stability_case = 1;
    else if (fabs(margin) <= 1e-12 * d->c_L * d->beta_L) d->stability_case = 3;
    else d->stability_case = margin > 0 ? 1 : 2;
}

static pl_status check_value(pl_error *err, const char *name, double v, double lo, int lo_open,
                             const char *allowed)
{
    if (!isfinite(v) || v < lo || (lo_open && v == lo))
        return pl_fail(err, PL_E_INVALID, "%s = %.15g: out of range (allowed: %s)", name, v, allowed);
    return PL_OK;
}

pl_status pl_params_validate(const pl_params *p, pl_error *err)
{
    struct { const char *name; double v; int open; } pos[] = {
        {"beam.thickness", p->a, 1},       {"beam.width", p->b, 1},
        {"beam.length", p->length, 1},     {"beam.density", p->rho1, 1},
        {"beam.c11", p->c11_beam, 1},      {"piezo.upper_thickness", p->c1, 0},
        {"piezo.lower_thickness", p->c2, 0}, {"piezo.density", p->rho2, 0},
        {"piezo.c11", p->c11_piezo, 0},    {"piezo.mu33", p->mu33, 0},
        {"piezo.beta22", p->beta22, 1},    {"hub.inertia", p->hub_inertia, 0},
        {"payload.mass", p->tip_mass, 0},  {"hub.radius", p->hub_radius, 0},
    };
    for (size_t i = 0; i < sizeof pos / sizeof pos[0]; i++) {
        pl_status st = check_value(err, pos[i].name, pos[i].v, 0.0, pos[i].open,
                                   pos[i].open ? "a finite number > 0" : "a finite number >= 0");
        if (st) return st;
    }
    if (!isfinite(p->h12))
        return pl_fail(err, PL_E_INVALID, "piezo.h12 = %.15g: not finite (allowed: a finite number)", p->h12);
    if (p->n_patches < 0 || p->n_patches > PL_MAX_PATCHES)
        return pl_fail(err, PL_E_INVALID, "patches = %d: too many (allowed: 0 to %d)", p->n_patches,
                       PL_MAX_PATCHES);
    if (p->c1 + p->c2 <= 0.0 && p->n_patches > 0)
        return pl_fail(err, PL_E_INVALID,
                       "piezo.upper_thickness + piezo.lower_thickness = 0 with %d patches: no piezo "
                       "layer for them (allowed: a sum > 0, or no patches for a bare beam)",
                       p->n_patches);
    for (int k = 0; k < p->n_patches; k++) {
        const pl_patch *q = &p->patch[k];
        if (!isfinite(q->x_start) || !isfinite(q->x_end) || q->x_start < 0.0 ||
            q->x_end > p->length * (1 + 1e-12) || q->x_start >= q->x_end)
            return pl_fail(err, PL_E_INVALID,
                           "patch.%d = [%.15g, %.15g]: outside the beam or empty (allowed: 0 <= start < end <= L = %.15g m)",
                           k + 1, q->x_start, q->x_end, p->length);
        for (int j = 0; j < k; j++) {
            const pl_patch *r = &p->patch[j];
            if (q->x_start < r->x_end && r->x_start < q->x_end)
                return pl_fail(err, PL_E_INVALID,
                               "patch.%d = [%.15g, %.15g]: overlaps patch.%d = [%.15g, %.15g] (allowed: disjoint patches)",
                               k + 1, q->x_start, q->x_end, j + 1, r->x_start, r->x_end);
        }
    }
    return PL_OK;
}
