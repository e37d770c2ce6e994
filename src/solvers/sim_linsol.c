/* The structured Newton solver: for ARKODE's ESDIRK a whole SUNNonlinearSolver (Newton
 * iterations around the solve below), for CVODE's BDF a matrix-embedded SUNLinearSolver.
 *
 * The Newton iteration solves (I - gamma J) [dx; dv; dxc] = [r1; r2; r3] for the state
 * [z; z'; xc], with J ~ [[0, I, 0], [-M^-1 K, -M^-1 D, 0], [0, 0, 0]] plus the linear
 * controller's feedback (the centripetal terms and the variation of the hub term are left to the
 * Newton iteration). Eliminating dx = r1 + gamma dv gives one solve of order nz:
 *     (M + gamma D + gamma^2 K) dv = M r2 - gamma K r1,
 * with M = M0 + phi e_hub e_hub^T, factored by pl_sys_factor_spd as a symmetric positive definite
 * band matrix (band Cholesky; the condensed rows of the reduced FEM make it apply K_red without
 * forming it), and the low-rank modal damping U diag(c) U^T added by the Woodbury identity.
 * Cost O(nz) per solve.
 *
 * The controller (controller.h) feeds u_d = Cc xc + Dc Sx [q; q'] (q = P z) into the driven
 * inputs through their condensed force columns b_j, and xc' = Ac xc + Bc Sx [q; q']. With
 * A_i = (I - gamma Ac)^-1 and G = Dc + gamma Cc A_i Bc the elimination of dxc leaves
 *     (S - gamma B G F) dv = M r2 - gamma K r1 + gamma B (Cc A_i r3 + G Sx [P r1; 0]),
 *     F dv = Sx [gamma P dv; P dv],   dxc = A_i (r3 + gamma Bc Sx [P dx; P dv]),
 * a correction of rank nd (the driven inputs) to S, solved by bordering (Woodbury again) with
 * W_c = S^-1 gamma B (nd solves at each factorization) and the nd x nd H_c = I - G F W_c: the
 * step stays O(nz) and the Newton matrix is the exact Jacobian of a linearized closed loop.
 * Inputs whose controller part is saturated (at the last right-hand side) drop out of G.
 *
 * SUNDIALS never calls setup for a matrix-embedded solver and does not rescale the correction,
 * so the solve decides itself when to refactor: ESDIRK whenever gamma changed (once per step,
 * the stages share it: the factor is exact), likewise generalized-alpha (sim_genalpha.c, which
 * calls pl_sim_structured_solve itself with gamma = sqrt of its stiffness slope); BDF when gamma has moved by more than 30% from the
 * factored one (CVODE's lsetup rule), and then it scales the correction by 2/(1 + gamma/gamma_f),
 * CVODE's own correction for a stale gamma; both after a convergence failure, when the hub
 * term changed by more than 1% of the hub inertia, or when the saturated inputs changed. */
#include "sim.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

/* The condensed force columns b_j = B e_j - K z(e_j) (dynamic rows) of the driven inputs:
 * what u_j adds to M z'' once the electrical coordinates are condensed. */
static void input_columns(pl_sim_ctx *c)
{
    const pl_system *s = c->s;
    const pl_controller *k = c->o->ctrl;
    size_t nz = (size_t)c->nz;
    for (int j = 0; j < k->nd; j++) {
        memset(c->u, 0, sizeof(double) * (size_t)s->nu);
        c->u[k->in[j]] = 1.0;
        memset(c->z, 0, sizeof(double) * nz);
        pl_sys_condense_fast(s, c->z, c->u, c->work);
        pl_sys_force(s, c->z, NULL, c->u, &c->beff[(size_t)j * nz], c->work);
    }
}

static pl_status feedback_alloc(pl_sim_ctx *c, pl_error *err)
{
    const pl_controller *k = c->o->ctrl;
    size_t nz = (size_t)c->nz, nq = (size_t)c->nd, nd = (size_t)k->nd, nm = (size_t)k->nm;
    size_t nc = (size_t)c->nc;
    c->fb_mem = pl_dalloc(2 * nd * nz + nd * nm + nd * nd + nc * nc + nc * nm + 3 * nq + nm + nd + 2 * nc, err);
    c->Hcpiv = c->fb_mem ? pl_calloc(nd + nc + 1, sizeof(int)) : NULL;
    c->sat_f = c->Hcpiv ? pl_calloc((size_t)c->s->nu + 1, 1) : NULL;
    if (!c->sat_f) return pl_fail(err, PL_E_NOMEM, "out of memory for the controller's Newton correction");
    double *m = c->fb_mem;
    c->beff = m, m += nd * nz;
    c->Wc = m, m += nd * nz;
    c->Gc = m, m += nd * nm;
    c->Hc = m, m += nd * nd;
    c->Ai = m, m += nc * nc;
    c->Y = m, m += nc * nm;
    c->fb_q1 = m, m += nq;
    c->fb_q2 = m, m += nq;
    c->fb_qv = m, m += nq;
    c->fb_m = m, m += nm;
    c->fb_t = m, m += nd;
    c->fb_y = m, m += nc;
    c->fb_r3 = m;
    c->Aipiv = c->Hcpiv + nd;
    input_columns(c);
    return PL_OK;
}

pl_status pl_sim_linsol_alloc(pl_sim_ctx *c, pl_error *err)
{
    int nr = c->s->nr;
    if (nr > 0) {
        c->W = pl_dalloc((size_t)c->nz * (size_t)nr, err);
        c->H = pl_dalloc((size_t)nr * (size_t)nr, err);
        c->Hpiv = pl_calloc((size_t)nr, sizeof(int));
        if (!c->W || !c->H || !c->Hpiv) {
            pl_sim_linsol_free(c);
            return pl_fail(err, PL_E_NOMEM, "out of memory for the modal damping (rank %d)", nr);
        }
    }
    if (c->newton_fb) {
        pl_status st = feedback_alloc(c, err);
        if (st) {
            pl_sim_linsol_free(c);
            return st;
        }
    }
    return PL_OK;
}

void pl_sim_linsol_free(pl_sim_ctx *c)
{
    pl_bandchol_free(&c->lu);
    pl_free(c->W);
    pl_free(c->H);
    pl_free(c->Hpiv);
    pl_free(c->fb_mem);
    pl_free(c->Hcpiv);
    pl_free(c->sat_f);
    c->W = c->H = c->fb_mem = NULL;
    c->Hpiv = c->Hcpiv = NULL;
    c->sat_f = NULL;
}

/* v = (S + gamma U diag(c) U^T)^-1 v in place: the band solve, then Woodbury for the modal
 * damping (v is zero on the condensed rows). */
static void solve_plant(pl_sim_ctx *c, double *v)
{
    const pl_system *s = c->s;
    int nz = c->nz, nr = s->nr;
    pl_bandchol_solve(&c->lu, v, 1);
    if (nr > 0) { /* Woodbury: dv -= W H^-1 U^T dv */
        double *t = c->wood;
        for (int r = 0; r < nr; r++) {
            const double *ur = &s->U[(size_t)r * (size_t)nz];
            double d = 0.0;
            for (int i = 0; i < nz; i++) d += ur[i] * v[i];
            t[r] = d;
        }
        LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', nr, 1, c->H, nr, c->Hpiv, t, nr);
        for (int r = 0; r < nr; r++) {
            const double *wr = &c->W[(size_t)r * (size_t)nz];
            for (int i = 0; i < nz; i++) v[i] -= t[r] * wr[i];
        }
    }
}

/* out (nd) = G Sx [g P v; P v] for v in z coordinates (nz); uses fb_q2, fb_qv, fb_m. */
static void gain_of(pl_sim_ctx *c, double g, const double *v, double *out)
{
    const pl_controller *k = c->o->ctrl;
    int nq = c->nd, nd = k->nd, nm = k->nm;
    pl_sys_z_to_q(c->s, v, c->fb_qv);
    for (int i = 0; i < nq; i++) c->fb_q2[i] = g * c->fb_qv[i];
    pl_simc_measure(k, c->fb_q2, c->fb_qv, NULL, c->fb_m);
    memset(out, 0, sizeof(double) * (size_t)nd);
    for (int r = 0; r < nm; r++)
        for (int j = 0; j < nd; j++) out[j] += c->Gc[(size_t)r * (size_t)nd + (size_t)j] * c->fb_m[r];
}

/* The controller's part of the factor at gamma g (after S): A_i, G, W_c, H_c. */
static pl_status factor_feedback(pl_sim_ctx *c, double g)
{
    const pl_controller *k = c->o->ctrl;
    int nz = c->nz, nd = k->nd, nm = k->nm, nc = c->nc;
    if (nc > 0) {
        for (int l = 0; l < nc; l++)
            for (int i = 0; i < nc; i++)
                c->Ai[(size_t)l * (size_t)nc + (size_t)i] = (i == l ? 1.0 : 0.0) - g * k->Ac[(size_t)l * (size_t)nc + (size_t)i];
        if (LAPACKE_dgetrf(LAPACK_COL_MAJOR, nc, nc, c->Ai, nc, c->Aipiv) != 0) {
            snprintf(c->lu_msg, sizeof c->lu_msg, "I - gamma Ac of the controller is singular");
            return PL_E_NUMERIC;
        }
    }
    for (size_t i = 0; i < (size_t)nd * (size_t)nm; i++) c->Gc[i] = k->Dc ? k->Dc[i] : 0.0;
    if (nc > 0 && nd > 0) { /* G += g Cc (I - g Ac)^-1 Bc */
        memcpy(c->Y, k->Bc, sizeof(double) * (size_t)nc * (size_t)nm);
        LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', nc, nm, c->Ai, nc, c->Aipiv, c->Y, nc);
        for (int r = 0; r < nm; r++)
            for (int i = 0; i < nc; i++) {
                double y = g * c->Y[(size_t)r * (size_t)nc + (size_t)i];
                for (int j = 0; j < nd; j++)
                    c->Gc[(size_t)r * (size_t)nd + (size_t)j] += k->Cc[(size_t)i * (size_t)nd + (size_t)j] * y;
            }
    }
    memcpy(c->sat_f, c->sat, (size_t)c->s->nu);
    for (int j = 0; j < nd; j++)
        if (c->sat_f[k->in[j]])
            for (int r = 0; r < nm; r++) c->Gc[(size_t)r * (size_t)nd + (size_t)j] = 0.0;
    if (nd == 0) return PL_OK;
    for (int j = 0; j < nd; j++) {
        double *w = &c->Wc[(size_t)j * (size_t)nz];
        const double *b = &c->beff[(size_t)j * (size_t)nz];
        for (int i = 0; i < nz; i++) w[i] = g * b[i];
        solve_plant(c, w);
        gain_of(c, g, w, &c->Hc[(size_t)j * (size_t)nd]);
        for (int i = 0; i < nd; i++) {
            double *h = &c->Hc[(size_t)j * (size_t)nd + (size_t)i];
            *h = (i == j ? 1.0 : 0.0) - *h;
        }
    }
    if (LAPACKE_dgetrf(LAPACK_COL_MAJOR, nd, nd, c->Hc, nd, c->Hcpiv) != 0) {
        snprintf(c->lu_msg, sizeof c->lu_msg, "the controller's correction of the Newton matrix is singular");
        return PL_E_NUMERIC;
    }
    return PL_OK;
}

/* Factors S = M(phi) + gamma D + gamma^2 K and, with modal damping, W and H. Returns the
 * status: PL_E_NOMEM (unrecoverable) or PL_E_NUMERIC for a singular matrix (CVODE retries with
 * a smaller step). */
static pl_status refactor(pl_sim_ctx *c, double gamma, double phi)
{
    const pl_system *s = c->s;
    pl_error e = {0};
    c->have_lu = 0;
    pl_status st = pl_sys_factor_spd(s, &c->lu, 1.0, gamma, gamma * gamma, phi + c->pin, &e);
    if (st != PL_OK) {
        snprintf(c->lu_msg, sizeof c->lu_msg, "%s", e.message);
        return st == PL_E_NOMEM ? st : PL_E_NUMERIC;
    }
    int nr = s->nr, nz = c->nz;
    if (nr > 0) {
        memcpy(c->W, s->U, sizeof(double) * (size_t)nz * (size_t)nr);
        pl_bandchol_solve(&c->lu, c->W, nr);
        for (int j = 0; j < nr; j++)
            for (int i = 0; i < nr; i++) {
                const double *ui = &s->U[(size_t)i * (size_t)nz], *wj = &c->W[(size_t)j * (size_t)nz];
                double d = 0.0;
                for (int k = 0; k < nz; k++) d += ui[k] * wj[k];
                if (i == j) d += 1.0 / (gamma * s->c[i]);
                c->H[(size_t)j * (size_t)nr + (size_t)i] = d;
            }
        if (LAPACKE_dgetrf(LAPACK_COL_MAJOR, nr, nr, c->H, nr, c->Hpiv) != 0) {
            snprintf(c->lu_msg, sizeof c->lu_msg, "the modal damping correction is singular");
            return PL_E_NUMERIC;
        }
    }
    if (c->newton_fb && (st = factor_feedback(c, gamma)) != PL_OK) return st;
    c->gamma_f = gamma;
    c->phi_f = phi;
    c->have_lu = 1;
    c->fail_lu = 0;
    c->n_factor++;
    return PL_OK;
}

static SUNLinearSolver_Type ls_type(SUNLinearSolver S)
{
    (void)S;
    return SUNLINEARSOLVER_MATRIX_EMBEDDED;
}

/* t (nd) = Cc A_i r3 + G Sx [P r1; 0] for the saturation-free rows; keeps P r1 in fb_q1 and
 * r3 in fb_r3 (b may be overwritten later). */
static void feedback_rhs(pl_sim_ctx *c, const double *r1z, const double *r3, double *t)
{
    const pl_controller *k = c->o->ctrl;
    int nd = k->nd, nm = k->nm, nc = c->nc;
    pl_sys_z_to_q(c->s, r1z, c->fb_q1);
    pl_simc_measure(k, c->fb_q1, NULL, NULL, c->fb_m);
    memset(t, 0, sizeof(double) * (size_t)nd);
    for (int r = 0; r < nm; r++)
        for (int j = 0; j < nd; j++) t[j] += c->Gc[(size_t)r * (size_t)nd + (size_t)j] * c->fb_m[r];
    if (nc > 0) {
        memcpy(c->fb_r3, r3, sizeof(double) * (size_t)nc);
        memcpy(c->fb_y, r3, sizeof(double) * (size_t)nc);
        LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', nc, 1, c->Ai, nc, c->Aipiv, c->fb_y, nc);
        for (int j = 0; j < nd; j++) {
            if (c->sat_f[k->in[j]]) continue;
            for (int i = 0; i < nc; i++) t[j] += k->Cc[(size_t)i * (size_t)nd + (size_t)j] * c->fb_y[i];
        }
    }
}

/* x = (I - gamma J)^-1 b (x may be b), refactoring when the factor is stale. Returns a
 * SUNLS_* code. */
int pl_sim_structured_solve(pl_sim_ctx *c, const double *b, double *x)
{
    const pl_system *s = c->s;
    int nd = c->nd, nz = c->nz, nc = c->nc;
    double gamma = 0.0;
    if (pl_integ_gamma(c, &gamma) != 0 || !(gamma > 0.0)) return SUNLS_ILL_INPUT;
    long fails = pl_integ_conv_fails(c);
    double hub = PL_BAND_AT(&s->M0, s->hub, s->hub);
    /* ESDIRK: exact factor (one per step, shared by the stages); generalized-alpha: exact (it
     * keeps its step while it can); BDF: CVODE's 30% rule */
    double tol_g = c->o->method == PL_SIM_BDF ? 0.3 : 1e-12;
    int stale = !c->have_lu || fabs(gamma / c->gamma_f - 1.0) > tol_g || fails > c->conv_fails_seen ||
                fabs(c->phi_last - c->phi_f) > 0.01 * hub ||
                (c->newton_fb && memcmp(c->sat, c->sat_f, (size_t)s->nu) != 0);
    c->conv_fails_seen = fails;
    if (stale) {
        pl_status st = refactor(c, gamma, c->phi_last);
        if (st == PL_E_NOMEM) {
            c->fail_nomem = 1;
            return SUNLS_MEM_FAIL; /* unrecoverable: CVODE stops */
        }
        if (st != PL_OK) {
            c->fail_lu = 1;
            return SUNLS_PACKAGE_FAIL_REC; /* CVODE retries with a smaller step */
        }
    }
    double g = c->gamma_f, phi = c->phi_f;
    /* scratch: the whole work block of the context (no right-hand side runs meanwhile) */
    double *r1 = c->z, *rhs = c->zd, *v2 = c->f, *kr = c->work;
    /* K r1 = -force(r1 condensed, u = 0) */
    for (int i = 0; i < nd; i++) r1[s->qz[i]] = b[i]; /* the condensed entries: set next */
    pl_sys_condense_fast(s, r1, NULL, c->work);
    pl_sys_force(s, r1, NULL, NULL, kr, c->work + nz);
    /* M r2 = M0 r2 + phi e_hub e_hub^T r2 */
    for (int i = 0; i < nd; i++) v2[s->qz[i]] = b[nd + i];
    for (int a = 0; a < s->n_alg; a++) v2[s->cond_z[a]] = 0.0;
    pl_band_gemv(&s->M0, v2, rhs);
    rhs[s->hub] += phi * v2[s->hub];
    for (int i = 0; i < nz; i++) rhs[i] += g * kr[i];
    for (int a = 0; a < s->n_alg; a++) rhs[s->cond_z[a]] = 0.0;
    const pl_controller *k = c->o->ctrl;
    if (c->newton_fb) { /* + gamma B (Cc A_i r3 + G Sx [P r1; 0]) */
        feedback_rhs(c, r1, b + 2 * nd, c->fb_t);
        for (int j = 0; j < k->nd; j++) {
            const double *bj = &c->beff[(size_t)j * (size_t)nz];
            double a = g * c->fb_t[j];
            if (a != 0.0)
                for (int i = 0; i < nz; i++) rhs[i] += a * bj[i];
        }
    }
    /* prescribed hub motion: the pinned hub row returns its correction r2_hub (sim_prescribed.c) */
    if (c->pin > 0.0) rhs[s->hub] = pl_simp_pivot(c, g, phi) * v2[s->hub];
    solve_plant(c, rhs);
    if (c->newton_fb && k->nd > 0) { /* bordering: dv += W_c H_c^-1 G F dv */
        double *t = c->fb_t;
        gain_of(c, g, rhs, t);
        LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', k->nd, 1, c->Hc, k->nd, c->Hcpiv, t, k->nd);
        for (int j = 0; j < k->nd; j++) {
            const double *wj = &c->Wc[(size_t)j * (size_t)nz];
            for (int i = 0; i < nz; i++) rhs[i] += t[j] * wj[i];
        }
    }
    double scale = c->o->method == PL_SIM_BDF ? 2.0 / (1.0 + gamma / g) : 1.0;
    if (nc > 0) { /* dxc = A_i (r3 + g Bc Sx [P dx; P dv]), P dx = P r1 + g P dv (P r1 in fb_q1) */
        double *q1 = c->fb_q1, *m = c->fb_m, *y = c->fb_y;
        pl_sys_z_to_q(s, rhs, c->fb_qv);
        for (int i = 0; i < nd; i++) q1[i] += g * c->fb_qv[i];
        pl_simc_measure(k, q1, c->fb_qv, NULL, m);
        for (int i = 0; i < nc; i++) {
            double d = c->fb_r3[i];
            for (int r = 0; r < k->nm; r++) d += g * k->Bc[(size_t)r * (size_t)nc + (size_t)i] * m[r];
            y[i] = d;
        }
        LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', nc, 1, c->Ai, nc, c->Aipiv, y, nc);
        for (int i = 0; i < nc; i++) x[2 * nd + i] = scale * y[i];
    }
    for (int i = 0; i < nd; i++) {
        double dv = rhs[s->qz[i]];
        x[nd + i] = scale * dv;
        x[i] = scale * (b[i] + g * dv);
    }
    c->n_solve++;
    return SUNLS_SUCCESS;
}

static int ls_solve(SUNLinearSolver S, SUNMatrix A, N_Vector xv, N_Vector bv, sunrealtype tol)
{
    (void)A;
    (void)tol; /* a direct solve */
    return pl_sim_structured_solve(S->content, N_VGetArrayPointer(bv), N_VGetArrayPointer(xv));
}

SUNLinearSolver pl_sim_linsol_new(pl_sim_ctx *c)
{
    SUNLinearSolver S = SUNLinSolNewEmpty(c->sunctx);
    if (!S) return NULL;
    S->content = c;
    S->ops->gettype = ls_type;
    S->ops->solve = ls_solve;
    return S;
}

/* The Newton iteration for ARKODE, with the structured solve in place of a SUNLinearSolver:
 * ARKODE's linear-solver interface would hold two more state-length vectors (9.6 MB for the
 * full FEM at N = 1e5). The iteration and the convergence test are those of SUNDIALS' Newton
 * solver and ARKODE (residual, delta = -(I - gamma J)^-1 residual, correction += delta; converged
 * when min(rate, 1) |delta|_wrms <= tol, diverged when |delta| grows by more than PL_NLS_RDIV),
 * with one difference: without a linear-solver interface ARKODE would reset its rate estimate
 * before every stage, costing a second iteration per stage; here, as with the interface, the
 * estimate lives as long as the factor. The linearized model takes one iteration only when the
 * Newton matrix is its exact Jacobian (newton_exact: no callback or saturation in the
 * right-hand side, the linear controller inside the matrix): one iteration with a matrix that
 * lacks a feedback leaves the stage unsolved by gamma times that feedback. */
#define PL_NLS_CRDOWN 0.3 /* ARKODE's default rate decay (ARKStepSetNonlinCRDown) */
#define PL_NLS_RDIV 2.3   /* ARKODE's default divergence ratio (ARKStepSetNonlinRDiv) */
typedef struct pl_nls {
    pl_sim_ctx *c;
    N_Vector delta;
    SUNNonlinSolSysFn sys;
    int max_iters, cur_iter;
    long iters, conv_fails; /* of the last solve (ARKODE sums them) */
    double rate, del_prev;  /* convergence-rate estimate and the last |delta|_wrms */
    long factor_seen;       /* c->n_factor when the rate was reset */
} pl_nls;

static int nls_converged(pl_nls *n, N_Vector d, N_Vector w, double tol)
{
    if (n->c->newton_exact) return SUN_NLS_SUCCESS; /* the solve is exact */
    if (n->c->n_factor != n->factor_seen) {      /* a new factor: forget the old rate */
        n->factor_seen = n->c->n_factor;
        n->rate = 1.0;
    }
    double del = N_VWrmsNorm(d, w);
    if (n->cur_iter > 0) n->rate = fmax(PL_NLS_CRDOWN * n->rate, del / n->del_prev);
    /* the error left is about rate del; with a deduced stage derivative it enters the step as
     * it is, at every stage: only a correction below the tolerance is accepted then (the rate
     * estimate, kept across stages, decays below the true rate: at rtol 1e-12 it accepted
     * iterates 40 times the tolerance away, and the deduced steps drifted by 6e-8 of theta) */
    double crit = n->c->deduce ? del : fmin(n->rate, 1.0) * del;
    if (crit <= tol) return SUN_NLS_SUCCESS;
    if (n->cur_iter > 0 && del > PL_NLS_RDIV * n->del_prev) return SUN_NLS_CONV_RECVR;
    n->del_prev = del;
    return SUN_NLS_CONTINUE;
}

static SUNNonlinearSolver_Type nls_type(SUNNonlinearSolver S)
{
    (void)S;
    return SUNNONLINEARSOLVER_ROOTFIND;
}

static int nls_solve(SUNNonlinearSolver S, N_Vector y0, N_Vector ycor, N_Vector w, sunrealtype tol,
                     booleantype setup, void *mem)
{
    (void)y0; /* the system function adds the predictor itself */
    (void)setup;
    pl_nls *n = S->content;
    N_Vector d = n->delta;
    n->iters = n->conv_fails = 0;
    int r = n->sys(ycor, d, mem);
    for (n->cur_iter = 0; r == SUN_NLS_SUCCESS;) {
        n->iters++;
        N_VScale(-1.0, d, d);
        double *dv = N_VGetArrayPointer(d);
        r = pl_sim_structured_solve(n->c, dv, dv);
        if (r != SUNLS_SUCCESS) break; /* SUNLS codes: > 0 recoverable, < 0 not, like NLS */
        N_VLinearSum(1.0, ycor, 1.0, d, ycor);
        r = nls_converged(n, d, w, tol);
        if (r == SUN_NLS_SUCCESS) return r;
        if (r != SUN_NLS_CONTINUE) break;
        if (++n->cur_iter >= n->max_iters) {
            r = SUN_NLS_CONV_RECVR;
            break;
        }
        r = n->sys(ycor, d, mem);
    }
    n->conv_fails++;
    return r;
}

static int nls_free(SUNNonlinearSolver S)
{
    if (!S) return SUN_NLS_SUCCESS;
    pl_nls *n = S->content;
    if (n) {
        if (n->delta) N_VDestroy(n->delta);
        pl_free(n);
    }
    S->content = NULL;
    SUNNonlinSolFreeEmpty(S);
    return SUN_NLS_SUCCESS;
}

static int nls_set_sys(SUNNonlinearSolver S, SUNNonlinSolSysFn f)
{
    ((pl_nls *)S->content)->sys = f;
    return SUN_NLS_SUCCESS;
}

/* ARKODE hands over its convergence test; nls_converged is the same test (see above). */
static int nls_set_ctest(SUNNonlinearSolver S, SUNNonlinSolConvTestFn f, void *data)
{
    (void)S;
    (void)f;
    (void)data;
    return SUN_NLS_SUCCESS;
}

static int nls_set_max_iters(SUNNonlinearSolver S, int m)
{
    if (m < 1) return SUN_NLS_ILL_INPUT;
    ((pl_nls *)S->content)->max_iters = m;
    return SUN_NLS_SUCCESS;
}

static int nls_iters(SUNNonlinearSolver S, long *v)
{
    *v = ((pl_nls *)S->content)->iters;
    return SUN_NLS_SUCCESS;
}

static int nls_cur_iter(SUNNonlinearSolver S, int *v)
{
    *v = ((pl_nls *)S->content)->cur_iter;
    return SUN_NLS_SUCCESS;
}

static int nls_conv_fails(SUNNonlinearSolver S, long *v)
{
    *v = ((pl_nls *)S->content)->conv_fails;
    return SUN_NLS_SUCCESS;
}

SUNNonlinearSolver pl_sim_nls_new(pl_sim_ctx *c)
{
    SUNNonlinearSolver S = SUNNonlinSolNewEmpty(c->sunctx);
    if (!S) return NULL;
    pl_nls *n = pl_calloc(1, sizeof *n);
    S->content = n;
    S->ops->free = nls_free;
    if (!n || !(n->delta = N_VClone(c->x))) {
        nls_free(S);
        return NULL;
    }
    n->c = c;
    n->max_iters = 3;
    n->rate = 1.0;
    n->factor_seen = -1;
    S->ops->gettype = nls_type;
    S->ops->solve = nls_solve;
    S->ops->setsysfn = nls_set_sys;
    S->ops->setctestfn = nls_set_ctest;
    S->ops->setmaxiters = nls_set_max_iters;
    S->ops->getnumiters = nls_iters;
    S->ops->getcuriter = nls_cur_iter;
    S->ops->getnumconvfails = nls_conv_fails;
    return S;
}
