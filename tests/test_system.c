/* The coordinate maps of the common system (src/core/system.c) against dense references, for
 * the AMM, the reduced FEM and the full FEM (element and root field), with and without tip mass.
 *
 * The transform T (r = T z, solver to relative coordinates) is built here from the coordinate
 * names and the node positions: T = I + t e_theta^T with t_j = -x_k for the displacement v_k of
 * node k at x_k = k L/N, -1 for a rotation phi_k, 0 for theta and the charges d_k; T = I for the
 * AMM. Against it: z_to_r is T z; q_to_z is T^-1 on the dynamic coordinates with the condensed
 * ones 0; z_to_q is T z restricted; the round trips z -> q -> z and q -> z -> q; force_to_q is
 * T^-T f restricted (LAPACK solve with T^T), and keeps the virtual work f.dz = (T^-T f).dq;
 * q_index inverts qz; output_dot_q is the output row on the dynamic z. The dense M, D, K, B, C
 * of pl_system_dense equal T^-T A T^-1 of the band matrices (the Schur complement formed
 * densely for the reduced FEM), D = beta K for stiffness-proportional damping, and the
 * energies of pl_sys_energy from z equal 1/2 qdot^T M qdot + 1/2 theta'^2 (rho_L int w^2 dx +
 * m3 w(L)^2) (eq. 69, w from pl_system_deflection) and 1/2 q^T K q. */
#include "support.h"
#include "system.h"

#include <lapacke.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- models -------------------------------------------------------------------------------- */

typedef struct model_case {
    pl_model_kind kind;
    int size;
    pl_magnetic_field magnetic;
    double m3; /* tip mass, kg */
} model_case;

static const model_case cases[] = {
    {.kind = PL_MODEL_AMM, .size = 1, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.0},
    {.kind = PL_MODEL_AMM, .size = 5, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.0},
    {.kind = PL_MODEL_AMM, .size = 5, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.05},
    {.kind = PL_MODEL_FEM, .size = 1, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.05},
    {.kind = PL_MODEL_FEM, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.0},
    {.kind = PL_MODEL_FEM, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.05},
    {.kind = PL_MODEL_FEM_FULL, .size = 1, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.05},
    {.kind = PL_MODEL_FEM_FULL, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.0},
    {.kind = PL_MODEL_FEM_FULL, .size = 4, .magnetic = PL_MAGNETIC_ELEMENT, .m3 = 0.05},
    {.kind = PL_MODEL_FEM_FULL, .size = 3, .magnetic = PL_MAGNETIC_ROOT, .m3 = 0.05},
};
#define NCASES ((int)(sizeof cases / sizeof cases[0]))

static pl_system *build_damped_case(const model_case *c, double beta)
{
    pl_params p;
    pl_params_default(&p);
    p.tip_mass = c->m3;
    pl_model_options o = {.kind = c->kind, .size = c->size, .magnetic = c->magnetic,
                          .damping = {.beta = beta}};
    pl_system *s = NULL;
    pl_error e = {0};
    pl_status st = pl_system_build(&p, &o, &s, &e);
    if (st) fail_msg("build kind %d, size %d: %s", (int)c->kind, c->size, e.message);
    return s;
}

static pl_system *build_case(const model_case *c) { return build_damped_case(c, 0.0); }

static const char *case_name(const model_case *c, char buf[64])
{
    const char *k = c->kind == PL_MODEL_AMM ? "amm" : c->kind == PL_MODEL_FEM ? "fem" : "fem-full";
    snprintf(buf, 64, "%s %d%s, m3 = %g", k, c->size, c->magnetic == PL_MAGNETIC_ROOT ? " root" : "", c->m3);
    return buf;
}

/* ---- helpers ------------------------------------------------------------------------------- */

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static double urand(void) /* uniform in (-1, 1) */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return 2.0 * ((double)(rng >> 11) / 9007199254740992.0) - 1.0;
}

static double *dvec(size_t n) { return calloc(n ? n : 1, sizeof(double)); }

static double maxabs(const double *a, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++) m = fmax(m, fabs(a[i]));
    return m;
}

static int is_alg(const pl_system *s, int j) { return s->alg && s->alg[j]; }

#define EPS 2.220446049250313e-16
#define AT(A, ld, i, j) (A)[(size_t)(i) + (size_t)(ld) * (size_t)(j)]

/* Fails unless |a - b| <= tol * scale. */
#define assert_near(a, b, tol, scale, ...)                                                    \
    do {                                                                                      \
        double a_ = (a), b_ = (b);                                                            \
        if (!(fabs(a_ - b_) <= (tol) * (scale))) {                                            \
            print_error(__VA_ARGS__);                                                         \
            fail_msg(": %.17g vs %.17g (diff %.3g, allowed %.3g)", a_, b_, fabs(a_ - b_),     \
                     (tol) * (scale));                                                        \
        }                                                                                     \
    } while (0)

/* t_j of the z coordinate j from its name and the node positions (see the file comment); the
 * hub index goes to *hub. */
static double node_t(const pl_system *s, int j, int *hub)
{
    char name[PL_NAME_LEN];
    s->dof_name(s, j, name);
    int k;
    char tail;
    if (!strcmp(name, "theta")) {
        *hub = j;
        return 0.0;
    }
    if (pl_system_kind(s) == PL_MODEL_AMM) {
        if (sscanf(name, "q%d%c", &k, &tail) != 1) fail_msg("amm coordinate %d named '%s'", j, name);
        return 0.0;
    }
    int N = pl_system_size(s);
    double L = pl_system_params(s)->length;
    if (sscanf(name, "v%d%c", &k, &tail) == 1 && k >= 1 && k <= N) return -(k * L / N);
    if (sscanf(name, "phi%d%c", &k, &tail) == 1 && k >= 1 && k <= N) return -1.0;
    if (sscanf(name, "d%d%c", &k, &tail) == 1 && k >= 0 && k <= N) return 0.0;
    fail_msg("fem coordinate %d named '%s'", j, name);
    return 0.0;
}

/* The explicit nz x nz transform T (column-major); returns the hub's z index. */
static int explicit_T(const pl_system *s, double *T)
{
    int nz = s->nz, hub = -1;
    memset(T, 0, sizeof(double) * (size_t)nz * (size_t)nz);
    double *t = dvec((size_t)nz);
    for (int j = 0; j < nz; j++) t[j] = node_t(s, j, &hub);
    assert_true(hub >= 0);
    for (int j = 0; j < nz; j++) {
        AT(T, nz, j, j) = 1.0;
        AT(T, nz, j, hub) += t[j];
    }
    free(t);
    return hub;
}

/* X = A^-1 B (n x n, n x m), A copied. */
static void dense_solve(int n, const double *A, int m, double *B)
{
    double *a = dvec((size_t)n * (size_t)n);
    int *piv = calloc((size_t)n, sizeof(int));
    memcpy(a, A, sizeof(double) * (size_t)n * (size_t)n);
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, m, a, n, piv, B, n), 0);
    free(a);
    free(piv);
}

/* C = op(A) B for n x n A (transposed when ta), n x m B. */
static void matmul(int n, int m, const double *A, int ta, const double *B, double *C)
{
    for (int j = 0; j < m; j++)
        for (int i = 0; i < n; i++) {
            double v = 0;
            for (int k = 0; k < n; k++) v += (ta ? AT(A, n, k, i) : AT(A, n, i, k)) * AT(B, n, k, j);
            AT(C, n, i, j) = v;
        }
}

/* ---- z_to_r, q_to_z, z_to_q and the round trips -------------------------------------------- */

static void transforms(void **state)
{
    (void)state;
    for (int c = 0; c < NCASES; c++) {
        char nm[64];
        case_name(&cases[c], nm);
        pl_system *s = build_case(&cases[c]);
        int nz = s->nz, n = s->nq;
        assert_int_equal(n, pl_system_ndof(s));
        double *T = dvec((size_t)nz * nz);
        int hub = explicit_T(s, T);
        assert_int_equal(hub, s->hub);
        assert_int_equal(s->qz[0], hub); /* q[0] is theta */
        if (cases[c].kind == PL_MODEL_AMM) assert_null(s->t);
        double *z = dvec(nz), *r = dvec(nz), *Tz = dvec(nz), *q = dvec(n), *q2 = dvec(n), *z2 = dvec(nz);
        /* the columns of T: z_to_r of the unit vectors */
        for (int j = 0; j < nz; j++) {
            memset(z, 0, sizeof(double) * (size_t)nz);
            z[j] = 1.0;
            pl_sys_z_to_r(s, z, r);
            for (int i = 0; i < nz; i++)
                assert_near(r[i], AT(T, nz, i, j), 2 * EPS, fabs(AT(T, nz, i, j)), "%s: T[%d, %d]", nm, i, j);
        }
        for (int rep = 0; rep < 20; rep++) {
            /* r = T z for random z */
            for (int j = 0; j < nz; j++) z[j] = urand() * (rep % 3 ? 1.0 : 1e3);
            matmul(nz, 1, T, 0, z, Tz);
            pl_sys_z_to_r(s, z, r);
            for (int j = 0; j < nz; j++)
                assert_near(r[j], Tz[j], 2 * EPS, fabs(z[j]) + fabs(AT(T, nz, j, hub) * z[hub]),
                            "%s: z_to_r[%d]", nm, j);
            /* z_to_q: T z at the dynamic coordinates */
            pl_sys_z_to_q(s, z, q);
            for (int i = 0; i < n; i++) assert_true(q[i] == r[s->qz[i]]);
            /* z -> q -> z: the dynamic entries back to rounding, the condensed ones 0 */
            pl_sys_q_to_z(s, q, z2);
            for (int j = 0; j < nz; j++) {
                if (is_alg(s, j)) assert_true(z2[j] == 0.0);
                else
                    assert_near(z2[j], z[j], 2 * EPS, fabs(z[j]) + 2 * fabs(AT(T, nz, j, hub) * z[hub]),
                                "%s: z -> q -> z [%d]", nm, j);
            }
            /* q_to_z is T^-1 on the dynamic coordinates: T z2 = q embedded, 0 condensed */
            for (int i = 0; i < n; i++) q[i] = urand() * (rep % 2 ? 1.0 : 1e-3);
            pl_sys_q_to_z(s, q, z2);
            matmul(nz, 1, T, 0, z2, Tz);
            for (int j = 0; j < nz; j++)
                if (is_alg(s, j)) assert_true(z2[j] == 0.0 && Tz[j] == 0.0);
            for (int i = 0; i < n; i++) {
                int j = s->qz[i];
                assert_near(Tz[j], q[i], 4 * EPS, fabs(q[i]) + 2 * fabs(AT(T, nz, j, hub) * q[0]),
                            "%s: T q_to_z(q) [%d]", nm, i);
            }
            /* q -> z -> q */
            pl_sys_z_to_q(s, z2, q2);
            for (int i = 0; i < n; i++)
                assert_near(q2[i], q[i], 2 * EPS,
                            fabs(q[i]) + 2 * fabs(AT(T, nz, s->qz[i], hub) * q[0]), "%s: q -> z -> q [%d]", nm, i);
        }
        free(T);
        free(z);
        free(r);
        free(Tz);
        free(q);
        free(q2);
        free(z2);
        pl_system_free(s);
    }
}

/* ---- force_to_q = T^-T f restricted ------------------------------------------------------- */

static void forces(void **state)
{
    (void)state;
    for (int c = 0; c < NCASES; c++) {
        char nm[64];
        case_name(&cases[c], nm);
        pl_system *s = build_case(&cases[c]);
        int nz = s->nz, n = s->nq;
        double *T = dvec((size_t)nz * nz), *TT = dvec((size_t)nz * nz);
        explicit_T(s, T);
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) AT(TT, nz, i, j) = AT(T, nz, j, i);
        double *f = dvec(nz), *g = dvec(nz), *fq = dvec(n), *dq = dvec(n), *dz = dvec(nz);
        for (int rep = 0; rep < 20; rep++) {
            for (int j = 0; j < nz; j++) f[j] = urand() * (rep % 2 ? 1.0 : 1e4);
            memcpy(g, f, sizeof(double) * (size_t)nz);
            dense_solve(nz, TT, 1, g); /* g = T^-T f */
            pl_sys_force_to_q(s, f, fq);
            double scale = 0;
            for (int j = 0; j < nz; j++) scale += fabs(f[j]) * (1.0 + fabs(AT(T, nz, j, s->hub)));
            for (int i = 0; i < n; i++)
                assert_near(fq[i], g[s->qz[i]], 8 * EPS, scale, "%s: force_to_q[%d]", nm, i);
            /* virtual work: f . q_to_z(dq) = force_to_q(f) . dq */
            for (int i = 0; i < n; i++) dq[i] = urand();
            pl_sys_q_to_z(s, dq, dz);
            double wz = 0, wq = 0, wabs = 0;
            for (int j = 0; j < nz; j++) {
                wz += f[j] * dz[j];
                wabs += fabs(f[j] * dz[j]);
            }
            for (int i = 0; i < n; i++) {
                wq += fq[i] * dq[i];
                wabs += fabs(fq[i] * dq[i]);
            }
            assert_near(wz, wq, 8 * EPS * nz, wabs, "%s: virtual work", nm);
        }
        free(T);
        free(TT);
        free(f);
        free(g);
        free(fq);
        free(dq);
        free(dz);
        pl_system_free(s);
    }
}

/* ---- q_index and output_dot_q ------------------------------------------------------------- */

static void indices_and_outputs(void **state)
{
    (void)state;
    for (int c = 0; c < NCASES; c++) {
        char nm[64];
        case_name(&cases[c], nm);
        pl_system *s = build_case(&cases[c]);
        int nz = s->nz, n = s->nq, ny = pl_system_noutputs(s);
        /* q_index: the rank of j among the dynamic coordinates, -1 for a condensed one */
        int rank = 0, n_alg = 0;
        for (int j = 0; j < nz; j++) {
            int i = pl_sys_q_index(s, j);
            if (is_alg(s, j)) {
                assert_int_equal(i, -1);
                n_alg++;
                continue;
            }
            assert_int_equal(i, rank);
            assert_int_equal(s->qz[i], j);
            char a[PL_NAME_LEN], b[PL_NAME_LEN];
            s->dof_name(s, j, a);
            assert_string_equal(pl_system_dof_name(s, i, b), a);
            rank++;
        }
        assert_int_equal(rank, n);
        assert_int_equal(n_alg, s->n_alg);
        if (cases[c].kind == PL_MODEL_FEM) assert_int_equal(n_alg, cases[c].size + 1); /* d_0..d_N */

        /* output_dot_q: row k of C (dense, z coordinates) on the dynamic entries of z; with
         * z = q_to_z(q) that is the public output y = C q of pl_system_outputs and of the dense C */
        double *T = dvec((size_t)nz * nz), *Cq = dvec((size_t)ny * n), *row = dvec(nz);
        double *q = dvec(n), *x = dvec(n), *z = dvec(nz), *y = dvec(ny);
        explicit_T(s, T);
        pl_error e = {0};
        assert_int_equal(pl_system_dense(s, n, NULL, NULL, NULL, NULL, Cq, &e), PL_OK);
        for (int rep = 0; rep < 10; rep++) {
            for (int i = 0; i < n; i++) {
                x[i] = urand();
                q[i] = urand();
            }
            pl_sys_q_to_z(s, q, z);
            pl_system_outputs(s, q, y);
            for (int k = 0; k < ny; k++) {
                pl_spvec_to_dense(&s->C[k], row, nz);
                double ref = 0, refabs = 0;
                for (int i = 0; i < n; i++) {
                    ref += row[s->qz[i]] * x[i];
                    refabs += fabs(row[s->qz[i]] * x[i]);
                }
                assert_near(pl_sys_output_dot_q(s, k, x), ref, 2 * EPS * n, refabs, "%s: output %d", nm, k);
                double *zd = dvec(n), cq = 0, cqabs = 0, zabs = 0;
                for (int i = 0; i < n; i++) {
                    zd[i] = z[s->qz[i]];
                    cq += AT(Cq, ny, k, i) * q[i];
                    cqabs += fabs(AT(Cq, ny, k, i) * q[i]);
                    zabs += fabs(row[s->qz[i]] * zd[i]);
                }
                double v = pl_sys_output_dot_q(s, k, zd);
                assert_near(v, y[k], 8 * EPS * n, zabs + cqabs, "%s: output %d of z vs outputs", nm, k);
                assert_near(v, cq, 8 * EPS * n, zabs + cqabs, "%s: output %d of z vs dense C", nm, k);
                free(zd);
            }
        }
        free(T);
        free(Cq);
        free(row);
        free(q);
        free(x);
        free(z);
        free(y);
        pl_system_free(s);
    }
}

/* ---- pl_system_dense = T^-T A T^-1 of the band matrices -------------------------------------- */

/* Dense restriction of the band A to the rows rs and columns cs (index lists). */
static void band_block(const pl_band *A, const int *rs, int nr, const int *cs, int nc, double *out)
{
    for (int j = 0; j < nc; j++)
        for (int i = 0; i < nr; i++) AT(out, nr, i, j) = pl_band_get(A, rs[i], cs[j]);
}

static void dense_matrices(void **state)
{
    (void)state;
    for (int c = 0; c < NCASES; c++) {
        char nm[64];
        case_name(&cases[c], nm);
        const double beta = 1e-3; /* stiffness-proportional damping, s */
        pl_system *s = build_damped_case(&cases[c], beta);
        int nz = s->nz, n = s->nq, na = s->n_alg, nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
        pl_error e = {0};
        size_t nn = (size_t)n * (size_t)n;
        double *M = dvec(nn), *D = dvec(nn), *K = dvec(nn), *B = dvec((size_t)n * nu), *C = dvec((size_t)ny * n);
        assert_int_equal(pl_system_dense(s, n, M, D, K, B, C, &e), PL_OK);

        /* dynamic (qz) and condensed index lists; T is block diagonal over them (t = 0 on the
         * condensed d's, which are not the hub), so T_dd^-1 is all that is needed */
        int *dyn = calloc((size_t)n, sizeof(int)), *alg = calloc((size_t)na + 1, sizeof(int));
        for (int i = 0, a = 0; i < nz; i++) {
            if (is_alg(s, i)) alg[a++] = i;
        }
        for (int i = 0; i < n; i++) dyn[i] = s->qz[i];
        double *T = dvec((size_t)nz * nz), *Td = dvec(nn), *Ti = dvec(nn), *TiT = dvec(nn);
        explicit_T(s, T);
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) AT(Td, n, i, j) = AT(T, nz, dyn[i], dyn[j]);
        for (int i = 0; i < n; i++) AT(Ti, n, i, i) = 1.0;
        dense_solve(n, Td, n, Ti); /* T_dd^-1 */
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) AT(TiT, n, i, j) = AT(Ti, n, j, i);

        /* band blocks: M0_dd, K_dd, K_da, K_aa; the Schur complement K_dd - K_da K_aa^-1 K_ad */
        double *Mz = dvec(nn), *Kz = dvec(nn), *Kda = dvec((size_t)n * (na + 1)), *Kaa = dvec((size_t)(na + 1) * (na + 1));
        band_block(&s->M0, dyn, n, dyn, n, Mz);
        band_block(&s->K, dyn, n, dyn, n, Kz);
        double *Bz = dvec((size_t)nz * nu), *Ba = dvec((size_t)(na + 1) * nu);
        for (int j = 0; j < nu; j++) pl_spvec_to_dense(&s->B[j], &Bz[(size_t)j * nz], nz);
        double *Bd = dvec((size_t)n * nu);
        for (int j = 0; j < nu; j++)
            for (int i = 0; i < n; i++) AT(Bd, n, i, j) = Bz[(size_t)j * nz + dyn[i]];
        if (na > 0) {
            band_block(&s->K, dyn, n, alg, na, Kda);
            band_block(&s->K, alg, na, alg, na, Kaa);
            double *X = dvec((size_t)na * n); /* K_aa^-1 K_ad */
            for (int j = 0; j < n; j++)
                for (int i = 0; i < na; i++) AT(X, na, i, j) = AT(Kda, n, j, i);
            dense_solve(na, Kaa, n, X);
            for (int j = 0; j < nu; j++)
                for (int i = 0; i < na; i++) AT(Ba, na, i, j) = Bz[(size_t)j * nz + alg[i]];
            dense_solve(na, Kaa, nu, Ba); /* K_aa^-1 b_a: the condensed response to an input */
            for (int j = 0; j < n; j++)
                for (int i = 0; i < n; i++) {
                    double v = 0;
                    for (int a = 0; a < na; a++) v += AT(Kda, n, i, a) * AT(X, na, a, j);
                    AT(Kz, n, i, j) -= v;
                }
            for (int j = 0; j < nu; j++)
                for (int i = 0; i < n; i++) {
                    double v = 0;
                    for (int a = 0; a < na; a++) v += AT(Kda, n, i, a) * AT(Ba, na, a, j);
                    AT(Bd, n, i, j) -= v;
                }
            free(X);
        }
        /* M = T^-T M0 T^-1, K likewise, D = beta K, B = T^-T (b_d - K_da K_aa^-1 b_a) */
        double *W = dvec(nn), *R = dvec(nn), *RB = dvec((size_t)n * nu);
        double *ref[2] = {Mz, Kz}, *got[2] = {M, K};
        const char *mn[2] = {"M", "K"};
        for (int m = 0; m < 2; m++) {
            matmul(n, n, ref[m], 0, Ti, W);
            matmul(n, n, TiT, 0, W, R);
            double big = maxabs(R, nn);
            for (size_t i = 0; i < nn; i++) {
                assert_near(got[m][i], R[i], 1e-14, big, "%s: %s[%zu]", nm, mn[m], i);
                if (m == 1) assert_near(D[i], beta * R[i], 1e-14, beta * big, "%s: D[%zu]", nm, i);
            }
        }
        matmul(n, nu, TiT, 0, Bd, RB);
        for (int j = 0; j < nu; j++) {
            double big = maxabs(&RB[(size_t)j * n], (size_t)n);
            for (int i = 0; i < n; i++)
                assert_near(AT(B, n, i, j), AT(RB, n, i, j), 1e-14, big, "%s: B[%d, %d]", nm, i, j);
        }
        /* C = C_d T_dd^-1: the rows of C at the dynamic coordinates */
        double *row = dvec(nz), *RC = dvec((size_t)ny * n);
        for (int k = 0; k < ny; k++) {
            pl_spvec_to_dense(&s->C[k], row, nz);
            for (int a = 0; a < na; a++) assert_true(row[alg[a]] == 0.0); /* no output reads a condensed d */
            double big = 0;
            for (int j = 0; j < n; j++) {
                double v = 0;
                for (int i = 0; i < n; i++) v += row[dyn[i]] * AT(Ti, n, i, j);
                AT(RC, ny, k, j) = v;
                big = fmax(big, fabs(v));
            }
            for (int j = 0; j < n; j++)
                assert_near(AT(C, ny, k, j), AT(RC, ny, k, j), 1e-14, big, "%s: C[%d, %d]", nm, k, j);
        }
        void *all[] = {M, D, K, B, C, dyn, alg, T, Td, Ti, TiT, Mz, Kz, Kda, Kaa, Bz, Ba, Bd, W, R, RB, row, RC};
        for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) free(all[i]);
        pl_system_free(s);
    }
}

/* ---- kinetic and potential energy from z against the dense M and K ----------------------- */

/* rho_L int_0^L w^2 dx + m3 w(L)^2 of the configuration q, w from pl_system_deflection: 8 Gauss
 * points on each of P panels (the elements for the FEM, where w^2 is a polynomial of degree 6). */
static double hub_inertia_of_deflection(const pl_system *s, const double *q)
{
    const pl_params *p = pl_system_params(s);
    pl_derived d;
    pl_params_derive(p, &d);
    double gx[8], gw[8];
    pl_gauss_legendre(8, gx, gw);
    int P = pl_system_kind(s) == PL_MODEL_AMM ? 64 : pl_system_size(s);
    double L = p->length, h = L / P, sum = 0, w;
    pl_error e = {0};
    for (int k = 0; k < P; k++)
        for (int g = 0; g < 8; g++) {
            double x = k * h + 0.5 * h * (gx[g] + 1.0);
            assert_int_equal(pl_system_deflection(s, q, x, &w, NULL, &e), PL_OK);
            sum += 0.5 * h * gw[g] * w * w;
        }
    assert_int_equal(pl_system_deflection(s, q, L, &w, NULL, &e), PL_OK);
    return d.rho_L * sum + p->tip_mass * w * w;
}

static void energy(void **state)
{
    (void)state;
    for (int c = 0; c < NCASES; c++) {
        char nm[64];
        case_name(&cases[c], nm);
        pl_system *s = build_case(&cases[c]);
        int nz = s->nz, n = s->nq;
        size_t nn = (size_t)n * (size_t)n;
        double *M = dvec(nn), *K = dvec(nn);
        pl_error e = {0};
        assert_int_equal(pl_system_dense(s, n, M, NULL, K, NULL, NULL, &e), PL_OK);
        double *q = dvec(n), *qd = dvec(n), *z = dvec(nz), *zd = dvec(nz), *work = dvec(nz);
        for (int rep = 0; rep < 12; rep++) {
            int mode = rep % 3; /* 0: theta' = 0; 1: q = 0; 2: q, and theta' only */
            for (int i = 0; i < n; i++) {
                q[i] = mode == 1 ? 0.0 : 0.1 * urand();
                qd[i] = mode == 2 ? 0.0 : urand();
            }
            if (mode == 0) qd[0] = 0.0;
            if (mode == 2) qd[0] = 3.0 * urand();
            double kin = 0, kabs = 0, pot = 0, pabs = 0;
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    kin += 0.5 * qd[i] * AT(M, n, i, j) * qd[j];
                    kabs += 0.5 * fabs(qd[i] * AT(M, n, i, j) * qd[j]);
                    pot += 0.5 * q[i] * AT(K, n, i, j) * q[j];
                    pabs += 0.5 * fabs(q[i] * AT(K, n, i, j) * q[j]);
                }
            double phi = 0; /* r^T G r by the deflection (the AMM's G = rho_L I rests on the
                             * orthogonality of its modes) */
            if (mode == 2) {
                phi = hub_inertia_of_deflection(s, q);
                kin += 0.5 * phi * qd[0] * qd[0];
                kabs += 0.5 * phi * qd[0] * qd[0];
                assert_true(phi > 0.0);
            }
            pl_sys_q_to_z(s, q, z);
            pl_sys_q_to_z(s, qd, zd);
            double ke, pe;
            pl_sys_energy(s, z, zd, NULL, &ke, &pe, work);
            assert_near(ke, kin, 1e-13, kabs, "%s: kinetic energy (case %d, phi %g)", nm, mode, phi);
            if (mode == 2) { /* the deflection's hub inertia alone: 2 (ke - M_tt theta'^2 / 2) / theta'^2 */
                double th2 = qd[0] * qd[0], phi_sys = 2.0 * (ke - 0.5 * AT(M, n, 0, 0) * th2) / th2;
                assert_near(phi_sys, phi, 1e-11, phi, "%s: r^T G r against rho_L int w^2 + m3 w(L)^2", nm);
            }
            assert_near(pe, pot, 1e-13, pabs, "%s: potential energy (case %d)", nm, mode);
            if (mode == 1) assert_true(pe == 0.0);
        }
        free(M);
        free(K);
        free(q);
        free(qd);
        free(z);
        free(zd);
        free(work);
        pl_system_free(s);
    }
}

/* ---- pl_sys_compress: the nonzeros, and the scratch zeroed again ------------------------- */

static void compress_scratch(void **state)
{
    (void)state;
    double x[7] = {0.0, -0.0, 2.5, 0.0, -1.0, NAN, -0.0};
    pl_spvec v = {0};
    assert_int_equal(pl_sys_compress(&v, x, 7, NULL), PL_OK);
    assert_int_equal(v.n, 3);
    assert_int_equal(v.idx[0], 2);
    assert_int_equal(v.idx[1], 4);
    assert_int_equal(v.idx[2], 5);
    assert_true(v.val[0] == 2.5 && v.val[1] == -1.0 && isnan(v.val[2]));
    for (int i = 0; i < 7; i++) {
        double zero = 0.0;
        assert_memory_equal(&x[i], &zero, sizeof zero); /* +0.0 */
    }
    pl_spvec_free(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(transforms),
        cmocka_unit_test(forces),
        cmocka_unit_test(indices_and_outputs),
        cmocka_unit_test(dense_matrices),
        cmocka_unit_test(energy),
        cmocka_unit_test(compress_scratch),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
