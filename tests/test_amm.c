/* Assumed-modes model (issue: foundation, item 4): roots of eq. 46, mode shapes (54) with
 * gamma (51) and the normalization (61), orthogonality (59)-(60), M_A, K_A, F_A, C_A (70-78). */
#include "support.h"
#include "system.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

#define NQ 32 /* Gauss-Legendre points per panel in the test's own quadrature */

static double scaled46(double v, double r)
{
    return 1.0 / cosh(v) + cos(v) + r * v * (tanh(v) * cos(v) - sin(v));
}

static unsigned long long rng_state = 12345;
static double rnd(void) /* uniform in [-1, 1) */
{
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng_state >> 11) / 4503599627370496.0 - 1.0;
}

static pl_system *build(double tip_mass, double mu33, int n)
{
    pl_params p;
    pl_params_default(&p);
    p.tip_mass = tip_mass;
    if (mu33 > 0.0) p.mu33 = mu33;
    pl_system *s = pl_test_build(&p, PL_MODEL_AMM, n);
    assert_non_null(s);
    return s;
}

/* psi_i(x) and psi_i''(x), i = 1..n, through the public deflection of q = e_i. */
static void mode_at(const pl_system *s, int i, double x, double *w, double *c)
{
    double q[PL_MAX_MODES + 1] = {0};
    q[i] = 1.0;
    pl_error e = {0};
    assert_int_equal(pl_system_deflection(s, q, x, w, c, &e), PL_OK);
}

/* Tabulates psi and psi'' of all n modes at the nodes of `panels` Gauss panels on [0, L]. */
typedef struct table {
    int n, m;
    double *x, *w, *p0, *p2;
} table;

static table tabulate(const pl_system *s, int n, double L, int panels)
{
    table t = {n, panels * NQ, NULL, NULL, NULL, NULL};
    t.x = test_malloc(sizeof(double) * (size_t)t.m * (2 + 2 * (size_t)n));
    t.w = t.x + t.m;
    t.p0 = t.w + t.m;
    t.p2 = t.p0 + (size_t)t.m * n;
    double gx[NQ], gw[NQ];
    /* the library's rule; checked below by integrating x^7 exactly */
    pl_gauss_legendre(NQ, gx, gw);
    for (int k = 0; k < panels; k++)
        for (int j = 0; j < NQ; j++) {
            double h = L / panels;
            t.x[k * NQ + j] = h * k + 0.5 * h * (gx[j] + 1.0);
            t.w[k * NQ + j] = 0.5 * h * gw[j];
        }
    double xk = 0.0;
    for (int q = 0; q < t.m; q++) xk += t.w[q] * pow(t.x[q], 7);
    assert_rel(xk, pow(L, 8) / 8.0, 1e-14);
    for (int i = 0; i < n; i++)
        for (int q = 0; q < t.m; q++)
            mode_at(s, i + 1, t.x[q], &t.p0[(size_t)i * t.m + q], &t.p2[(size_t)i * t.m + q]);
    return t;
}

static double dot(const table *t, const double *a, const double *b)
{
    double sum = 0.0;
    for (int q = 0; q < t->m; q++) sum += t->w[q] * a[q] * b[q];
    return sum;
}

/* ---- roots ------------------------------------------------------------------------------ */

static void roots_clamped_free(void **state)
{
    (void)state;
    double v[PL_MAX_MODES];
    pl_error e = {0};
    assert_int_equal(pl_amm_roots(0.0, PL_MAX_MODES, v, &e), PL_OK);
    const double ref[5] = {1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839};
    for (int i = 0; i < 5; i++) assert_true(fabs(v[i] - ref[i]) < 1e-8);
    /* asymptotics cos v = -1/cosh v: v_i = (2i - 1) pi/2 + O(e^-v) */
    for (int i = 10; i < PL_MAX_MODES; i++) {
        assert_true(fabs(v[i] - (2.0 * i + 1.0) * PL_PI / 2.0) < 1e-10);
        assert_true(fabs(scaled46(v[i], 0.0)) < 1e-12);
    }
}

static void roots_tip_mass(void **state)
{
    (void)state;
    double v0[PL_MAX_MODES], v[PL_MAX_MODES], vprev[PL_MAX_MODES];
    pl_error e = {0};
    assert_int_equal(pl_amm_roots(0.0, PL_MAX_MODES, v0, &e), PL_OK);
    memcpy(vprev, v0, sizeof v0);
    const double ratios[] = {0.01, 0.5, 2.0, 50.0};
    for (int k = 0; k < 4; k++) {
        double r = ratios[k];
        assert_int_equal(pl_amm_roots(r, PL_MAX_MODES, v, &e), PL_OK);
        for (int i = 0; i < PL_MAX_MODES; i++) {
            /* each root satisfies (46) (scaled by cosh v) to 1e-12 of its terms */
            assert_true(fabs(scaled46(v[i], r)) <= 1e-12 * (1.0 + r * v[i]));
            /* interlacing: below the clamped-free root, above the previous one; a heavier
             * tip mass lowers every root */
            assert_true(v[i] < v0[i]);
            if (i > 0) assert_true(v[i] > v0[i - 1]);
            assert_true(v[i] < vprev[i]);
        }
        /* none missed: a fine scan of (0, v_n] holds exactly n sign changes */
        int changes = 0;
        double fa = scaled46(1e-9, r);
        for (double x = 1e-3; x <= v[PL_MAX_MODES - 1] + 1e-3; x += 1e-3) {
            double fb = scaled46(x, r);
            if ((fa < 0.0) != (fb < 0.0)) changes++;
            fa = fb;
        }
        assert_int_equal(changes, PL_MAX_MODES);
        memcpy(vprev, v, sizeof v);
    }
    /* a very heavy tip pins the tip: v_2 -> the clamped-pinned root 3.9266023 (tan v = tanh v) */
    assert_int_equal(pl_amm_roots(1e7, 3, v, &e), PL_OK);
    assert_true(fabs(v[1] - 3.92660231) < 1e-6);
}

static void roots_errors(void **state)
{
    (void)state;
    double v[PL_MAX_MODES + 1];
    pl_error e = {0};
    assert_int_equal(pl_amm_roots(-0.1, 3, v, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "mass ratio"));
    assert_int_equal(pl_amm_roots(NAN, 3, v, &e), PL_E_INVALID);
    assert_int_equal(pl_amm_roots(0.0, 0, v, &e), PL_E_INVALID);
    assert_int_equal(pl_amm_roots(0.0, PL_MAX_MODES + 1, v, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "n = 101"));
}

/* ---- mode shapes ------------------------------------------------------------------------ */

static void check_orthogonality(double tip_mass)
{
    const int n = 30;
    pl_system *s = build(tip_mass, 0.0, n);
    const pl_derived *d = &s->d;
    double L = s->params.length, rho = d->rho_L;
    double v[PL_MAX_MODES];
    pl_error e = {0};
    assert_int_equal(pl_amm_roots(tip_mass / (rho * L), n, v, &e), PL_OK);
    table t = tabulate(s, n, L, 40);
    double tip[PL_MAX_MODES], c0, cL;
    for (int i = 0; i < n; i++) {
        mode_at(s, i + 1, L, &tip[i], &cL);
        double w0;
        mode_at(s, i + 1, 0.0, &w0, &c0);
        double k2 = (v[i] / L) * (v[i] / L);
        assert_true(fabs(w0) < 1e-14);            /* psi(0) = 0 */
        assert_true(fabs(cL) < 1e-10 * k2 * 2.0); /* psi''(L) = 0, free end (eq. 40) */
        if (tip_mass == 0.0) assert_rel(fabs(tip[i]), 2.0 / sqrt(L), 1e-12);
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) {
            const double *pi = &t.p0[(size_t)i * t.m], *pj = &t.p0[(size_t)j * t.m];
            double o59 = rho * dot(&t, pi, pj) + tip_mass * tip[i] * tip[j];
            assert_true(fabs(o59 - (i == j ? rho : 0.0)) <= 1e-10 * rho);
            double scale = pow(v[i] * v[j] / (L * L), 2); /* (60): omega_i^2 rho_L / EI* */
            double o60 = dot(&t, &t.p2[(size_t)i * t.m], &t.p2[(size_t)j * t.m]);
            assert_true(fabs(o60 / scale - (i == j ? 1.0 : 0.0)) <= 1e-10);
        }
    test_free(t.x);
    pl_system_free(s);
}

static void orthogonality_no_tip(void **state)
{
    (void)state;
    check_orthogonality(0.0);
}

static void orthogonality_tip(void **state)
{
    (void)state;
    check_orthogonality(0.05);
    check_orthogonality(1.0);
}

/* ---- matrices --------------------------------------------------------------------------- */

static void matrices(void **state)
{
    (void)state;
    const double tips[2] = {0.0, 0.05};
    for (int c = 0; c < 2; c++) {
        const int n = 12;
        double m3 = tips[c];
        pl_system *s = build(m3, 1e14, n); /* mu33 exaggerated so that eq. 71's terms show */
        const pl_params *p = &s->params;
        const pl_derived *d = &s->d;
        double L = p->length, rho = d->rho_L, elec = d->mu_L * d->h_L * d->h_L / (d->beta_L * d->beta_L);
        int nd = pl_system_ndof(s), nu = pl_system_ninputs(s);
        assert_int_equal(nd, n + 1);
        assert_int_equal(nu, 2 + p->n_patches);
        double *M = test_malloc(sizeof(double) * nd * nd * 2), *K = M + nd * nd;
        double *B = test_malloc(sizeof(double) * nd * nu), *C = test_malloc(sizeof(double) * 3 * nd);
        pl_error e = {0};
        assert_int_equal(pl_system_dense(s, 1000, M, NULL, K, B, C, &e), PL_OK);
        table t = tabulate(s, n, L, 20);
        double v[PL_MAX_MODES], tip[PL_MAX_MODES], c0[PL_MAX_MODES], slopeL[PL_MAX_MODES];
        assert_int_equal(pl_amm_roots(m3 / (rho * L), n, v, &e), PL_OK);
        double ones[20 * NQ];
        for (int q = 0; q < t.m; q++) ones[q] = 1.0;
        for (int i = 0; i < n; i++) {
            double w;
            mode_at(s, i + 1, L, &tip[i], &w);
            mode_at(s, i + 1, 0.0, &w, &c0[i]);
            slopeL[i] = dot(&t, ones, &t.p2[(size_t)i * t.m]); /* psi'(L) = int psi'' */
        }
        /* hub entry at rest: I_h + rho_L L^3/3 + m3 L^2 */
        assert_rel(M[0], p->hub_inertia + rho * L * L * L / 3.0 + m3 * L * L, 1e-12);
        for (int i = 0; i < n; i++) {
            const double *pi = &t.p0[(size_t)i * t.m];
            double xm = 0.0;
            for (int q = 0; q < t.m; q++) xm += t.w[q] * t.x[q] * pi[q];
            double mA = rho * xm + m3 * L * tip[i]; /* eq. 71 */
            assert_rel_floor(M[i + 1], mA, 1e-11, 1e-3);
            assert_true(M[(size_t)(i + 1) * nd] == M[i + 1]);
            if (m3 == 0.0) /* int x psi = psi''(0) / (v/L)^4 (two integrations by parts) */
                assert_rel_floor(xm, c0[i] / pow(v[i] / L, 4), 1e-10, 1e-4);
            for (int j = 0; j < n; j++) {
                /* int psi_i' psi_j' = psi_i(L) psi_j'(L) - int psi_i psi_j'' */
                double sij = tip[i] * slopeL[j] - dot(&t, pi, &t.p2[(size_t)j * t.m]);
                double ref = elec * sij + (i == j ? rho : 0.0);
                assert_rel_floor(M[(size_t)(j + 1) * nd + i + 1], ref, 1e-9, 1e-3 * rho);
                double kref = i == j ? d->EI_eff * pow(v[i] / L, 4) : 0.0;
                assert_rel_floor(K[(size_t)(j + 1) * nd + i + 1], kref, 1e-13, 1e-300);
            }
            assert_true(K[i + 1] == 0.0 && K[(size_t)(i + 1) * nd] == 0.0);
            /* B: torque on theta only; tip force L on theta, psi_i(L) on q_i; patch voltages */
            assert_true(B[i + 1] == 0.0);
            assert_rel(B[(size_t)(nu - 1) * nd + i + 1], tip[i], 1e-12);
            for (int k = 0; k < p->n_patches; k++) {
                double sa = 0.0, sb = 0.0;
                for (int q = 0; q < t.m; q++) {
                    double pq = t.w[q] * t.p2[(size_t)i * t.m + q];
                    if (t.x[q] < p->patch[k].x_start) sa += pq;
                    if (t.x[q] < p->patch[k].x_end) sb += pq;
                }
                /* patches of Table 1 end on panel boundaries (quarters of L, 20 panels) */
                double ref = -(p->b * d->h_L / d->beta_L) * (sb - sa);
                assert_rel_floor(B[(size_t)(k + 1) * nd + i + 1], ref, 1e-10, 1e-9 * fabs(p->b * d->h_L / d->beta_L));
                assert_true(B[(size_t)(k + 1) * nd] == 0.0);
            }
            /* C: theta, tip deflection, root strain -(a/2 + c1) psi''(0) */
            assert_true(C[(size_t)(i + 1) * 3 + 0] == 0.0);
            assert_rel(C[(size_t)(i + 1) * 3 + 1], tip[i], 1e-12);
            assert_rel(C[(size_t)(i + 1) * 3 + 2], -(0.5 * p->a + p->c1) * c0[i], 1e-12);
        }
        assert_true(B[0] == 1.0 && B[(size_t)(nu - 1) * nd] == L);
        assert_true(C[0] == 1.0 && C[1] == 0.0 && C[2] == 0.0);
        /* M_A symmetric positive definite */
        for (int i = 0; i < nd; i++)
            for (int j = 0; j < nd; j++) assert_true(M[(size_t)j * nd + i] == M[(size_t)i * nd + j]);
        assert_int_equal(LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', nd, M, nd), 0);
        test_free(t.x);
        test_free(M);
        test_free(B);
        test_free(C);
        pl_system_free(s);
    }
}

static void names_units(void **state)
{
    (void)state;
    pl_system *s = build(0.0, 0.0, 3);
    char nm[PL_NAME_LEN];
    assert_string_equal(pl_system_dof_name(s, 0, nm), "theta");
    assert_string_equal(pl_system_dof_unit(s, 0), "rad");
    assert_string_equal(pl_system_dof_name(s, 3, nm), "q3");
    assert_string_equal(pl_system_dof_name(s, 4, nm), ""); /* 3 modes: q_0..q_3 only */
    assert_string_equal(pl_system_dof_unit(s, 3), "m^1.5");
    assert_int_equal(s->G.k, 0); /* G = rho_L I on q: diagonal */
    assert_int_equal(pl_system_dof_is_electrical(s, 1), 0);
    assert_int_equal(pl_system_noutputs(s), 3);
    assert_string_equal(pl_system_output_name(s, PL_OUT_TIP), "tip");
    assert_string_equal(pl_system_output_unit(s, PL_OUT_STRAIN), "1");
    assert_int_equal(pl_system_kind(s), PL_MODEL_AMM);
    assert_int_equal(pl_system_size(s), 3);
    pl_system_free(s);
    pl_params p;
    pl_params_default(&p);
    pl_model_options o = {.kind = PL_MODEL_AMM, .size = 0, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_error e = {0};
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_INVALID);
    assert_null(s);
    o.size = PL_MAX_MODES + 1;
    assert_int_equal(pl_system_build(&p, &o, &s, &e), PL_E_INVALID);
}

/* ---- Property 2 and the centripetal terms (eqs. 70, 77, 78) ----------------------------- */

static void property2(void **state)
{
    (void)state;
    const double tips[2] = {0.0, 0.05};
    for (int c = 0; c < 2; c++) {
        const int n = 6, nz = n + 1;
        pl_system *s = build(tips[c], 0.0, n);
        double rho = s->d.rho_L, L = s->params.length;
        double J = s->params.hub_inertia + rho * L * L * L / 3.0 + tips[c] * L * L;
        double work[3 * (n + 1)];
        for (int trial = 0; trial < 20; trial++) {
            double q[n + 1], qd[n + 1], qp[n + 1], qm[n + 1];
            for (int i = 0; i < nz; i++) {
                q[i] = rnd() * 0.3;
                qd[i] = rnd() * 2.0;
            }
            /* M_A(Q) = M0 + e e^T (q^T G q); its rate by a central difference along qdot (exact
             * for a quadratic dependence) */
            double phi, phip, phim, h = 1e-3;
            for (int i = 0; i < nz; i++) {
                qp[i] = q[i] + h * qd[i];
                qm[i] = q[i] - h * qd[i];
            }
            pl_sys_hub_terms(s, q, NULL, &phi, NULL, work);
            pl_sys_hub_terms(s, qp, NULL, &phip, NULL, work);
            pl_sys_hub_terms(s, qm, NULL, &phim, NULL, work);
            double sumq2 = 0.0, sumqqd = 0.0;
            for (int i = 1; i < nz; i++) {
                sumq2 += q[i] * q[i];
                sumqqd += q[i] * qd[i];
            }
            /* d of eq. 70 */
            assert_rel(PL_BAND_AT(&s->M0, 0, 0) + phi, J + rho * sumq2, 1e-12);
            double Md[nz][nz], CA[nz][nz];
            memset(Md, 0, sizeof Md);
            memset(CA, 0, sizeof CA);
            Md[0][0] = (phip - phim) / (2.0 * h);
            /* eq. 78 */
            CA[0][0] = rho * sumqqd;
            for (int i = 1; i < nz; i++) {
                CA[0][i] = rho * q[i] * qd[0];
                CA[i][0] = -rho * q[i] * qd[0];
            }
            double big = fabs(Md[0][0]) + 1e-300;
            for (int i = 0; i < nz; i++)
                for (int j = 0; j < nz; j++) big = fmax(big, fabs(2.0 * CA[i][j]));
            for (int i = 0; i < nz; i++)
                for (int j = 0; j < nz; j++) {
                    double sij = Md[i][j] - 2.0 * CA[i][j], sji = Md[j][i] - 2.0 * CA[j][i];
                    assert_true(fabs(sij + sji) <= 1e-12 * big);
                }
            /* the system's gyroscopic force equals -C_A qdot */
            double f[n + 1];
            memset(f, 0, sizeof f);
            pl_sys_add_gyroscopic(s, q, qd, f, work);
            double fbig = 0.0;
            for (int i = 0; i < nz; i++) {
                double ref = 0.0;
                for (int j = 0; j < nz; j++) ref -= CA[i][j] * qd[j];
                fbig = fmax(fbig, fabs(ref));
                assert_true(fabs(f[i] - ref) <= 1e-12 * (fabs(ref) + fbig + 1e-300));
            }
            /* M_A(Q) stays symmetric positive definite */
            double MA[nz * nz];
            for (int i = 0; i < nz; i++)
                for (int j = 0; j < nz; j++) MA[j * nz + i] = pl_band_get(&s->M0, i, j);
            MA[0] += phi;
            assert_int_equal(LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', nz, MA, nz), 0);
        }
        pl_system_free(s);
    }
}

/* Stability case 2: K_A = EI* (v_i/L)^4 is negative (divergence), and the build still works. */
static void unstable_case(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.h12 = 1e11;
    pl_system *s = pl_test_build(&p, PL_MODEL_AMM, 4);
    pl_error e = {0};
    double v[4];
    assert_int_equal(pl_amm_roots(0.0, 4, v, &e), PL_OK);
    assert_true(s->d.EI_eff < 0.0);
    for (int i = 0; i < 4; i++)
        assert_rel(PL_BAND_AT(&s->K, i + 1, i + 1), s->d.EI_eff * pow(v[i] / p.length, 4), 1e-13);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(roots_clamped_free), cmocka_unit_test(roots_tip_mass),
        cmocka_unit_test(roots_errors),       cmocka_unit_test(orthogonality_no_tip),
        cmocka_unit_test(orthogonality_tip),  cmocka_unit_test(matrices),
        cmocka_unit_test(names_units),        cmocka_unit_test(property2),
        cmocka_unit_test(unstable_case),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
