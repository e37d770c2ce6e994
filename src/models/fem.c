/* The finite-element model (paper eqs. 79-96 and the Appendix), full (eq. 95) and reduced
 * (eq. 96), with the factors of docs/errata.md: K_i^M = c_L P^M, K_i^E = beta_L P^E, K_i^C = h_L P^C,
 * M_i^M = rho_L N^M, M_i^E = mu_L N^E, and the coupling energy Q2^T K^C Q1 without a 1/2.
 *
 * N equal elements of length h = L/N. Solver coordinates z (see system.h), node by node:
 *   z[0] = theta (the absolute rotation of node 0), z[1] = d_0,
 *   node k = 1..N: z[3k-1] = y_k, z[3k] = psi_k, z[3k+1] = d_k,
 * with the absolute displacement y = w + x theta and rotation psi = phi + theta. The cubic
 * Hermite interpolation of y reproduces x theta exactly, so y'' = w'' and every element matrix
 * acts on its own nodes only: M0, K are banded with half bandwidth 5. The paper's relative
 * coordinates r = z + t z[0] (t = -x_k on y_k, -1 on psi_k) make them banded-plus-hub. The
 * reduced model keeps the same z and marks the d's as condensed (zero mass), so that solving the
 * band with the d rows of K applies K^M - K^CT K^E^-1 K^C without forming it.
 *
 * A hub radius r puts the root at r from the axis: y = w + (r + x) theta, so y_0 = r theta is
 * carried by theta (element 1 maps its y_a to theta with the factor r) and t = -(r + x_k) on y_k.
 * The geometric stiffening subtracts the element matrices int N s_a s_b dx (geometric.c) from G;
 * a spin rate Omega puts -Omega^2 T^T G T into K instead. With the stiffening that is banded:
 * the element forms on the absolute coordinates plus one hub entry. Without it, the centrifugal
 * softening -Omega^2 int rho_L (y - (r + x) theta)^2 couples theta to every node: K gets a dense
 * hub row and column, stored as a full band (refused above PL_FEM_DENSE_MAX_ELEMENTS elements;
 * docs/models.md, "Fast rotation").
 *
 * The option PL_MAGNETIC_ROOT replaces the element-local magnetic field of eq. (81) by
 * H_z(x) = -int_0^x D-dot (eq. 9, docs/errata.md). That field couples every d to all others, so the
 * electrical mass is dense: the band widens to 3N, memory grows as N^2 and the build is refused
 * above PL_FEM_ROOT_MAX_ELEMENTS elements.
 */
#include "models.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PL_FEM_MAX_BYTES 8e9           /* refuse builds that would need more, bytes */
#define PL_FEM_ROOT_MAX_ELEMENTS 500   /* dense electrical mass of the root-integrated field */
#define PL_FEM_DENSE_MAX_ELEMENTS 500  /* dense hub row of a spin without stiffening */

/* z index of y_k, psi_k (k >= 1) and d_k (k >= 0). */
static int iy(int k) { return 3 * k - 1; }
static int ipsi(int k) { return 3 * k; }
static int id(int k) { return 3 * k + 1; }

void pl_fem_element(int i, double h, const double alpha[4], double NM[25], double NE[4],
                    double PM[25], double PE[4], double PC[10])
{
    double h2 = h * h, h3 = h2 * h;
    if (NM) {
        double n1 = 13.0 / 35.0 * h, n2 = h3 / 105.0, n3 = 13.0 / 35.0 * h, n4 = h3 / 105.0;
        double n5 = 11.0 / 210.0 * h2, n6 = 9.0 / 70.0 * h, n7 = -13.0 / 420.0 * h2;
        double n8 = 13.0 / 420.0 * h2, n9 = -h3 / 140.0, n10 = -11.0 / 210.0 * h2;
        double im = i - 1.0;
        double n11 = im * im * h3 + im * h3 + h3 / 3.0; /* int ((i-1)h + x)^2 dx */
        double va = 0, pa = 0, vb = 0, pb = 0;
        if (alpha) {
            va = alpha[0];
            pa = alpha[1];
            vb = alpha[2];
            pb = alpha[3];
        }
        /* N_11 = int (X^2 + w^2) dx (eq. 82), the deflection-dependent hub inertia */
        NM[0] = n1 * va * va + n2 * pa * pa + n3 * vb * vb + n4 * pb * pb + 2 * n5 * va * pa +
                2 * n6 * va * vb + 2 * n7 * va * pb + 2 * n8 * pa * vb + 2 * n9 * pa * pb +
                2 * n10 * vb * pb + n11;
        double row[4] = {(i / 2.0 - 7.0 / 20.0) * h2, (i / 12.0 - 1.0 / 20.0) * h3,
                         (i / 2.0 - 3.0 / 20.0) * h2, (-i / 12.0 + 1.0 / 30.0) * h3};
        double m[4][4] = {{n1, n5, n6, n7}, {n5, n2, n8, n9}, {n6, n8, n3, n10}, {n7, n9, n10, n4}};
        for (int a = 0; a < 4; a++) {
            NM[1 + a] = NM[5 * (1 + a)] = row[a];
            for (int b = 0; b < 4; b++) NM[5 * (1 + a) + 1 + b] = m[a][b];
        }
    }
    if (NE) { /* int P_H P_H^T dx (eq. 83) */
        NE[0] = 2.0 / 15.0 * h3;
        NE[1] = NE[2] = 3.0 / 40.0 * h3;
        NE[3] = h3 / 20.0;
    }
    if (PM) { /* int P_s P_s^T dx (eq. 86); theta row and column zero */
        double k4[4][4] = {{12 / h3, 6 / h2, -12 / h3, 6 / h2},
                           {6 / h2, 4 / h, -6 / h2, 2 / h},
                           {-12 / h3, -6 / h2, 12 / h3, -6 / h2},
                           {6 / h2, 2 / h, -6 / h2, 4 / h}};
        for (int a = 0; a < 25; a++) PM[a] = 0.0;
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++) PM[5 * (1 + a) + 1 + b] = k4[a][b];
    }
    if (PE) { /* int P_D P_D^T dx */
        PE[0] = PE[3] = h / 3.0;
        PE[1] = PE[2] = h / 6.0;
    }
    if (PC) { /* int P_D P_s^T dx */
        double c[10] = {0, -1 / h, -1, 1 / h, 0, 0, 1 / h, 0, -1 / h, 1};
        memcpy(PC, c, sizeof c);
    }
}

static int root_field(const pl_model_options *o)
{
    return o->kind == PL_MODEL_FEM_FULL && o->magnetic == PL_MAGNETIC_ROOT;
}

/* A spin rate without the stiffening: K has a dense hub row and column. */
static int dense_hub(const pl_model_options *o) { return o->spin_rate != 0.0 && !o->stiffening; }

/* Half bandwidth of M0 and K in z. */
static int fem_band(const pl_model_options *o)
{
    int N = o->size;
    return dense_hub(o) ? 3 * N + 1 : root_field(o) ? 3 * N : 5;
}

double pl_fem_estimate_bytes(const pl_model_options *o, int n_patches)
{
    double N = o->size, nz = 2.0 + 3.0 * N;
    double k = dense_hub(o) ? 3.0 * N + 1.0 : root_field(o) ? 3.0 * N : 5.0;
    double nu = 2.0 + n_patches, ny = 3.0 + (o->kind == PL_MODEL_FEM_FULL ? n_patches : 0);
    double bands = (2.0 * (k + 1.0) + 5.0) * nz * 8.0; /* M0, K; G of half bandwidth 4 */
    double factors = (k + 1.0) * 8.0 * nz;             /* Cholesky of the mass */
    if (o->kind == PL_MODEL_FEM) factors += ((3.0 * k + 1.0) * 8.0 + 4.0) * nz; /* LU of the K^E rows */
    double vectors = nz * (8.0 * 2.0 + 1.0 + 1.0 + 4.0); /* t, M0^-1 e_hub, alg, dof_elec, qz */
    /* sparse B and C: a patch column (and its charge row) holds at most N + 1 d's, every other
     * column or row a few entries; 12 bytes a nonzero */
    double copies = o->kind == PL_MODEL_FEM_FULL ? 2.0 : 1.0;
    double io = 12.0 * ((N + 1.0) * n_patches * copies + 4.0 * (nu + ny));
    return bands + factors + vectors + io + 4096.0;
}

/* Names and units of the paper's relative coordinates by z index: theta, then per node d_k, v_k,
 * phi_k (see the layout above). */
static void fem_dof_name(const pl_system *s, int j, char buf[PL_NAME_LEN])
{
    const pl_fem_info *f = s->model; /* with sensor patches: their partial charges s_k */
    if (j == 0) snprintf(buf, PL_NAME_LEN, "theta");
    else if (j % 3 == 1) snprintf(buf, PL_NAME_LEN, "%s%d", f && f->sum_slot[j] ? "s" : "d", (j - 1) / 3);
    else if (j % 3 == 2) snprintf(buf, PL_NAME_LEN, "v%d", (j + 1) / 3);
    else snprintf(buf, PL_NAME_LEN, "phi%d", j / 3);
}

static const char *fem_dof_unit(const pl_system *s, int j)
{
    (void)s;
    return j % 3 == 1 ? "C/m^2" : j % 3 == 2 ? "m" : "rad";
}

/* Deflection and curvature at x from the relative coordinates r (Hermite interpolation, eq. 79). */
static pl_status fem_deflection(const pl_system *s, const double *r, double x, double *w,
                                double *curvature)
{
    int N = s->opt.size;
    double h = s->params.length / N;
    int i = (int)floor(x / h) + 1;
    if (i < 1) i = 1;
    if (i > N) i = N;
    double xi = x - (i - 1) * h, u = xi / h;
    double va = i == 1 ? 0.0 : r[iy(i - 1)], pa = i == 1 ? 0.0 : r[ipsi(i - 1)];
    double vb = r[iy(i)], pb = r[ipsi(i)];
    double P[4] = {1 - 3 * u * u + 2 * u * u * u, h * (u - 2 * u * u + u * u * u), 3 * u * u - 2 * u * u * u,
                   h * (-u * u + u * u * u)};
    double S[4] = {(-6 + 12 * u) / (h * h), (-4 + 6 * u) / h, (6 - 12 * u) / (h * h), (-2 + 6 * u) / h};
    *w = P[0] * va + P[1] * pa + P[2] * vb + P[3] * pb;
    *curvature = S[0] * va + S[1] * pa + S[2] * vb + S[3] * pb;
    return PL_OK;
}

/* Dense electrical mass of the root-integrated field: (1/2) mu_L int_0^L H^2 dx with
 * H = -c_i^T d' + P_H^T q2i' in element i, c_i the trapezoid weights of int_0^{x_{i-1}} D. */
static void root_electrical_mass(pl_band *M, int N, double h, double mu)
{
    double NE[4];
    pl_fem_element(1, h, NULL, NULL, NE, NULL, NULL, NULL);
    double iph[2] = {-h * h / 3.0, -h * h / 6.0}; /* int_0^h P_H dx */
    /* weight of d_j in int_0^{x_{i-1}} D dx (trapezoid rule, exact for the linear D) */
#define CW(i, j) ((i) == 1 || (j) > (i) - 1 ? 0.0 : ((j) == 0 || (j) == (i) - 1) ? 0.5 * h : h)
    /* h sum_i c_i c_i^T: for j <= k only elements i >= k + 1 contribute. */
    for (int k = 0; k <= N; k++)
        for (int j = 0; j <= k; j++) {
            double v = 0.0;
            if (k + 1 <= N) v += CW(k + 1, j) * CW(k + 1, k);
            if (k + 2 <= N) {
                double wj = j == 0 ? 0.5 * h : h, wk = k == 0 ? 0.5 * h : h;
                v += (N - k - 1) * wj * wk;
            }
            v *= mu * h;
            pl_band_add(M, id(j), id(k), v);
            if (j != k) pl_band_add(M, id(k), id(j), v);
        }
    for (int i = 1; i <= N; i++) {
        int dl[2] = {id(i - 1), id(i)};
        for (int a = 0; a < 2; a++)
            for (int b = 0; b < 2; b++) pl_band_add(M, dl[a], dl[b], mu * NE[2 * a + b]);
        /* cross terms -(c m^T + m c^T), m = int P_H on (d_{i-1}, d_i) */
        for (int j = 0; j <= i - 1; j++) {
            double c = CW(i, j);
            for (int a = 0; a < 2; a++) {
                double v = -mu * c * iph[a];
                pl_band_add(M, id(j), dl[a], v);
                pl_band_add(M, dl[a], id(j), v);
            }
        }
    }
#undef CW
}

/* K -= Omega^2 T^T G T for G in the relative coordinates (its hub row is zero):
 * (T^T G T)_ij = G_ij, (T^T G T)_0j = (G t)_j, (T^T G T)_00 = t^T G t; K's band is full. G is
 * cleared afterwards: the spun system is linear. */
static pl_status spin_dense_hub(pl_system *s, double om2, pl_error *err)
{
    int nz = s->nz, kg = s->G.k;
    double *gt = pl_dalloc((size_t)nz, err);
    if (!gt) return PL_E_NOMEM;
    pl_band_gemv(&s->G, s->t, gt);
    double tgt = 0.0;
    for (int j = 0; j < nz; j++) {
        tgt += s->t[j] * gt[j];
        if (j != s->hub) pl_band_add(&s->K, j, s->hub, -om2 * gt[j]);
        for (int i = j; i <= j + kg && i < nz; i++) pl_band_add(&s->K, i, j, -om2 * PL_BAND_AT(&s->G, i, j));
    }
    pl_band_add(&s->K, s->hub, s->hub, -om2 * tgt);
    memset(s->G.a, 0, sizeof(double) * pl_band_size(&s->G));
    pl_free(gt);
    return PL_OK;
}

pl_status pl_fem_check_dense(const pl_model_options *o, pl_error *err)
{
    int N = o->size;
    if (dense_hub(o) && N > PL_FEM_DENSE_MAX_ELEMENTS)
        return pl_fail(err, PL_E_INVALID,
                       "elements = %d with a spin rate and no stiffening: the centrifugal softening "
                       "couples the hub to every node, a dense row (allowed: 1 to %d elements, or "
                       "the stiffening on)",
                       N, PL_FEM_DENSE_MAX_ELEMENTS);
    return PL_OK;
}

pl_status pl_fem_build(const pl_params *p, const pl_model_options *o, pl_system **out,
                       pl_error *err)
{
    *out = NULL;
    int N = o->size, full = o->kind == PL_MODEL_FEM_FULL, root = root_field(o);
    if (o->kind != PL_MODEL_FEM && !full)
        return pl_fail(err, PL_E_INVALID, "model = %d: not a finite-element model", (int)o->kind);
    if (N < 1) return pl_fail(err, PL_E_INVALID, "elements = %d: out of range (allowed: >= 1)", N);
    if (root && N > PL_FEM_ROOT_MAX_ELEMENTS)
        return pl_fail(err, PL_E_INVALID,
                       "elements = %d with magnetic = root: the root-integrated field makes the "
                       "electrical mass dense (allowed: 1 to %d elements, or magnetic = element)",
                       N, PL_FEM_ROOT_MAX_ELEMENTS);
    pl_status st = pl_fem_check_dense(o, err);
    if (st) return st;
    double bytes = pl_fem_estimate_bytes(o, p->n_patches);
    if (bytes > PL_FEM_MAX_BYTES)
        return pl_fail(err, PL_E_NOMEM, "elements = %d: the model would need %.3g GB (limit %.3g GB)",
                       N, bytes / 1e9, PL_FEM_MAX_BYTES / 1e9);
    int nz = 2 + 3 * N, k = fem_band(o);
    int ny = 3 + (full ? p->n_patches : 0);
    pl_system *s;
    /* G couples [v_a, phi_a, v_b, phi_b] of one element only: half bandwidth 4 */
    st = pl_sys_alloc(&s, p, o, nz, k, 4, ny, 1, !full, err);
    if (st) return st;
    const pl_derived *d = &s->d;
    double L = p->length, h = L / N, r = p->hub_radius;
    int stiff = o->stiffening, spun = o->spin_rate != 0.0, banded_spin = spun && stiff;
    double om2 = o->spin_rate * o->spin_rate;
    int bare = d->beta_L == 0.0; /* no piezo layers: no electric displacement */

    /* coordinates: names of the paper's relative coordinates, hub transform, condensed d's */
    s->dof_name = fem_dof_name;
    s->dof_unit = fem_dof_unit;
    for (int n = 0; n <= N; n++) {
        int j = id(n);
        s->dof_elec[j] = 1;
        s->t[j] = 0.0;
        if (!full) s->alg[j] = 1;
        if (n == 0) continue;
        s->t[iy(n)] = -(r + (n == N ? L : n * h));
        s->t[ipsi(n)] = -1.0;
    }
    s->t[0] = 0.0;

    /* element matrices (Appendix), identical for all elements apart from the theta couplings,
     * which the absolute coordinates carry implicitly */
    double NM[25], NE[4], PM[25], PE[4], PC[10], GN[16] = {0};
    pl_fem_element(1, h, NULL, NM, NE, PM, PE, PC);
    pl_band_add(&s->M0, 0, 0, p->hub_inertia);
    for (int i = 1; i <= N; i++) {
        /* absolute [y_a, psi_a, y_b, psi_b] with factors zc; element 1: y_a = r theta (dropped
         * for r = 0), psi_a = theta */
        int zm[4] = {i == 1 ? (r != 0.0 ? 0 : -1) : iy(i - 1), i == 1 ? 0 : ipsi(i - 1), iy(i), ipsi(i)};
        double zc[4] = {i == 1 ? r : 1.0, 1.0, 1.0, 1.0};
        /* relative [v_a, phi_a, v_b, phi_b] for G; element 1: v_a = phi_a = 0 */
        int rm[4] = {i == 1 ? -1 : iy(i - 1), i == 1 ? -1 : ipsi(i - 1), iy(i), ipsi(i)};
        int de[2] = {id(i - 1), id(i)};
        if (stiff) pl_fem_geometric_element(p, d, (i - 1) * h, h, GN);
        for (int a = 0; a < 4; a++)
            for (int b = 0; b < 4; b++) {
                double m = d->rho_L * NM[5 * (1 + a) + 1 + b];
                double g = stiff ? m - GN[4 * a + b] : m; /* G_rho - G_N */
                if (zm[a] >= 0 && zm[b] >= 0) {
                    double f = zc[a] * zc[b];
                    pl_band_add(&s->M0, zm[a], zm[b], f * m);
                    pl_band_add(&s->K, zm[a], zm[b], f * d->c_L * PM[5 * (1 + a) + 1 + b]);
                    if (banded_spin) pl_band_add(&s->K, zm[a], zm[b], -om2 * f * g);
                }
                if (!banded_spin && rm[a] >= 0 && rm[b] >= 0) pl_band_add(&s->G, rm[a], rm[b], g);
            }
        for (int a = 0; a < 2; a++) {
            for (int b = 0; b < 2; b++) {
                pl_band_add(&s->K, de[a], de[b], bare ? (a == b) : d->beta_L * PE[2 * a + b]);
                if (full && !root) pl_band_add(&s->M0, de[a], de[b], d->mu_L * NE[2 * a + b]);
            }
            for (int b = 0; b < 4; b++) { /* K^C and K^CT (eqs. 93-94) */
                if (zm[b] < 0) continue;
                double c = zc[b] * d->h_L * PC[5 * a + 1 + b];
                pl_band_add(&s->K, de[a], zm[b], c);
                pl_band_add(&s->K, zm[b], de[a], c);
            }
        }
    }
    if (root) root_electrical_mass(&s->M0, N, h, d->mu_L);
    /* tip mass m3 at x = L (docs/errata.md): kinetic 1/2 m3 y'(L)^2 + 1/2 m3 theta'^2 w(L)^2 */
    pl_band_add(&s->M0, iy(N), iy(N), p->tip_mass);
    if (banded_spin) {
        /* -Omega^2 T^T G T in z: the element forms on the absolute field y = w + (r + x) theta
         * hold it except for -r N(0) theta^2 (docs/models.md: int rho (r + x) y - int N y'
         * + m3 (r + L) y(L) = N(0) y(0) by parts, and y(0) = r theta) */
        pl_band_add(&s->K, iy(N), iy(N), -om2 * p->tip_mass);
        pl_band_add(&s->K, 0, 0, om2 * r * pl_axial_force(p, d, 0.0));
    } else {
        pl_band_add(&s->G, iy(N), iy(N), p->tip_mass);
        if (spun) {
            st = spin_dense_hub(s, om2, err);
            if (st) {
                pl_system_free(s);
                return st;
            }
        }
    }

    /* inputs: torque on theta only (F_1^M, docs/errata.md), voltages b V int P_D over the patch on the
     * d's (eq. 88), tip force on y_N (L on theta and 1 on v_N in relative coordinates); each
     * column and output row is filled densely in col (nz) and compressed */
    int nu = s->nu;
    double *col = pl_dalloc((size_t)nz, err);
    if (!col) {
        pl_system_free(s);
        return PL_E_NOMEM;
    }
    col[0] = 1.0;
    st = pl_sys_compress(&s->B[0], col, nz, err);
    for (int j = 0; !st && j < p->n_patches; j++) {
        double ps = p->patch[j].x_start, pe = p->patch[j].x_end;
        int i0 = (int)floor(ps / h), i1 = (int)ceil(pe / h) + 1;
        if (i0 < 1) i0 = 1;
        if (i1 > N) i1 = N;
        for (int i = i0; i <= i1; i++) {
            double xa = (i - 1) * h, xb = i == N ? L : i * h;
            double lo = ps > xa ? ps : xa, hi = pe < xb ? pe : xb;
            if (hi <= lo) continue;
            double sa = lo - xa, sb = hi - xa, q = (sb * sb - sa * sa) / (2.0 * h);
            col[id(i - 1)] += p->b * ((sb - sa) - q);
            col[id(i)] += p->b * q;
        }
        if (full) st = pl_spvec_from_dense(&s->C[3 + j], col, nz, err); /* b int_patch D dx, C */
        if (!st) st = pl_sys_compress(&s->B[1 + j], col, nz, err);
    }
    col[iy(N)] = 1.0;
    if (!st) st = pl_sys_compress(&s->B[nu - 1], col, nz, err);

    /* outputs: theta, tip w(L) = y_N - (r + L) theta, root strain -(a/2 + c1) w''(0), charges */
    col[0] = 1.0;
    if (!st) st = pl_sys_compress(&s->C[0], col, nz, err);
    col[iy(N)] = 1.0;
    col[0] = -(r + L);
    if (!st) st = pl_sys_compress(&s->C[1], col, nz, err);
    double e = -(p->a / 2.0 + p->c1);
    col[0] = e * (-4.0 / h - 6.0 * r / (h * h)); /* psi_0 = theta, y_0 = r theta */
    col[iy(1)] = e * (6.0 / (h * h));
    col[ipsi(1)] = e * (-2.0 / h);
    if (!st) st = pl_sys_compress(&s->C[2], col, nz, err);
    pl_free(col);
    if (st) {
        pl_system_free(s);
        return st;
    }
    strcpy(s->out_name[0], "theta");
    strcpy(s->out_unit[0], "rad");
    strcpy(s->out_name[1], "tip");
    strcpy(s->out_unit[1], "m");
    strcpy(s->out_name[2], "strain");
    strcpy(s->out_unit[2], "1");
    if (full)
        for (int j = 0; j < p->n_patches; j++) {
            snprintf(s->out_name[3 + j], PL_NAME_LEN, "charge%u", (unsigned)(j + 1) & 0xffu);
            strcpy(s->out_unit[3 + j], "C");
        }
    s->deflection = fem_deflection;
    st = pl_fem_patch_rows(s, N, h, err); /* patch charges; sensor patches constrain the d's */
    if (!st) st = pl_sys_finish(s, err);
    if (st) {
        pl_system_free(s);
        return st;
    }
    *out = s;
    return PL_OK;
}
