/* Natural frequencies and mode shapes of the linearized system at rest, K x = lambda M0 x, for
 * any pl_system (AMM, reduced FEM, full FEM), and the eigenvalues of K alone.
 *
 * Method. The rigid rotation of the free hub is deflated exactly: the potential energy does not
 * depend on theta, so K e_theta = 0 in the paper's coordinates and x = e_theta / sqrt(M_tt) is
 * the mode of lambda = 0 (checked numerically before it is used). The other modes come from
 *  - small models without electrical coordinates (ndof <= PL_MODES_DENSE_MAX): the dense
 *    generalized problem (pl_system_dense, LAPACKE_dsygvd);
 *  - larger models, and the full FEM (whose electrical eigenvalues, about 1e20 rad^2/s^2, would
 *    swamp the mechanical ones in a dense solve): shift-invert block subspace iteration on the
 *    structured band factor of K - sigma M0 (pl_sys_factor), O(ndof) per iteration.
 * Every eigenpair is then refined by inverse iteration with the structured factor shifted to
 * the eigenvalue, and its Rayleigh quotient is summed in long double (docs/models.md: dense
 * eigenvalues carry a noise floor of about 1e-16 N^4 relative).
 * Refined dense starts are M-orthonormalized once at the end (Cholesky QR), iterated ones by
 * Gram-Schmidt in every step.
 *
 * Modes are ordered by |lambda|. In stability case 2 (EI* < 0) the elastic lambda are negative:
 * such a mode is reported with omega_rad_s = -sqrt(-lambda), its divergence rate (1/s), not a
 * frequency. Work is done in solver coordinates z (system.h); shapes are returned in q.
 */
#include "system.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

#define PL_MODES_DENSE_MAX 400
#define PL_STIFFNESS_DENSE_MAX 2000
#define PL_MODES_CLOSE 1e-6 /* relative eigenvalue gap of dense starts that need Gram-Schmidt */

typedef struct modes_ctx {
    const pl_system *s;
    int nz;
    double *w1, *w2; /* nz each */
} modes_ctx;

static int is_alg(const pl_system *s, int i) { return s->alg && s->alg[i]; }

static void zero_alg(const pl_system *s, double *z)
{
    if (s->alg)
        for (int i = 0; i < s->nz; i++)
            if (s->alg[i]) z[i] = 0.0;
}

/* out = M0 x on dynamic coordinates (0 on condensed ones). */
static void mass_z(const modes_ctx *c, const double *x, double *out)
{
    memcpy(c->w1, x, sizeof(double) * (size_t)c->nz);
    zero_alg(c->s, c->w1);
    pl_band_gemv(&c->s->M0, c->w1, out);
    zero_alg(c->s, out);
}

/* x^T A x summed in long double over the band. */
static double band_quad(const pl_band *b, const double *x)
{
    int n = b->n, k = b->k;
    long double sum = 0.0L;
    for (int j = 0; j < n; j++) {
        int i0 = j - k < 0 ? 0 : j - k, i1 = j + k >= n ? n - 1 : j + k;
        long double cj = 0.0L;
        for (int i = i0; i <= i1; i++) cj += (long double)PL_BAND_AT(b, i, j) * x[i];
        sum += cj * x[j];
    }
    return (double)sum;
}

/* Rayleigh quotient of the condensed problem: the electrical entries of the reduced FEM are set
 * from the dynamic ones, then z^T K z = x^T K_red x. */
static double rayleigh(const modes_ctx *c, double *x)
{
    zero_alg(c->s, x);
    double mm = band_quad(&c->s->M0, x);
    pl_sys_condense(c->s, x, NULL, c->w2);
    double kk = band_quad(&c->s->K, x);
    zero_alg(c->s, x);
    return kk / mm;
}

static double mdot(const modes_ctx *c, const double *x, const double *y)
{
    mass_z(c, y, c->w2);
    long double sum = 0.0L;
    for (int i = 0; i < c->nz; i++) sum += (long double)x[i] * c->w2[i];
    return (double)sum;
}

/* M-orthogonalizes x against the m M-orthonormal columns of V (classical Gram-Schmidt, twice:
 * one product with M0 per pass) and normalizes it; returns the norm before normalization. */
static double m_orthonormalize(const modes_ctx *c, double *x, const double *V, int m)
{
    size_t nz = (size_t)c->nz;
    for (int pass = 0; pass < 2 && m > 0; pass++) {
        mass_z(c, x, c->w2);
        for (int j = 0; j < m; j++) {
            const double *v = &V[(size_t)j * nz];
            long double a = 0.0L;
            for (size_t i = 0; i < nz; i++) a += (long double)v[i] * c->w2[i];
            for (size_t i = 0; i < nz; i++) x[i] -= (double)a * v[i];
        }
    }
    double nrm = sqrt(fmax(mdot(c, x, x), 0.0));
    if (nrm > 0.0)
        for (size_t i = 0; i < nz; i++) x[i] /= nrm;
    return nrm;
}

/* Factors K - sigma M0, moving sigma slightly if it hits an eigenvalue exactly. */
static pl_status factor_shift(const pl_system *s, pl_bandlu *lu, double sigma, double scale,
                              double *used, pl_error *err)
{
    pl_status st = PL_OK;
    double rel = 0.0;
    for (int attempt = 0; attempt < 6; attempt++) {
        *used = sigma + rel * (fabs(sigma) + scale);
        st = pl_sys_factor(s, lu, -*used, 0.0, 1.0, 0.0, NULL, NULL);
        if (st == PL_OK) return PL_OK;
        if (st == PL_E_NOMEM) return pl_fail(err, st, "modes: out of memory for the band factor");
        rel = rel == 0.0 ? 1e-9 : 10.0 * rel;
    }
    return pl_fail(err, PL_E_NUMERIC, "modes: K - sigma M0 is singular at sigma = %.17g", sigma);
}

/* Solves S x = b for the factored S = K - shift M0 of pl_sys_factor (condensed rows: K), with
 * two steps of iterative refinement whose residuals are summed in long double from the stored
 * band entries: the plain LU solve loses about 1e-16 N^4 (relative) on the smooth low modes of
 * an N-element FEM, the refined one keeps the accuracy of the stored matrices. r: nz work. */
static void solve_refined(const pl_system *s, const pl_bandlu *lu, double shift, const double *b,
                          double *x, double *r)
{
    int nz = s->nz, k = s->k;
    memcpy(x, b, sizeof(double) * (size_t)nz);
    pl_bandlu_solve(lu, x, 1);
    for (int step = 0; step < 2; step++) {
        for (int i = 0; i < nz; i++) {
            long double acc = b[i];
            int j0 = i - k < 0 ? 0 : i - k, j1 = i + k >= nz ? nz - 1 : i + k;
            for (int j = j0; j <= j1; j++) {
                long double a = PL_BAND_AT(&s->K, i, j);
                if (!is_alg(s, i) && !is_alg(s, j)) a -= (long double)shift * PL_BAND_AT(&s->M0, i, j);
                acc -= a * x[j];
            }
            r[i] = (double)acc;
        }
        pl_bandlu_solve(lu, r, 1);
        for (int i = 0; i < nz; i++) x[i] += r[i];
    }
}

/* The hub is free when K e_theta vanishes in the paper's coordinates: 1 free (rigid mode in
 * `rigid`), 0 clamped, -1 out of memory. */
static int rigid_hub(const modes_ctx *c, double *rigid)
{
    const pl_system *s = c->s;
    int nz = s->nz;
    double *q = c->w1, *z = rigid, *f = c->w2;
    memset(q, 0, sizeof(double) * (size_t)s->nq);
    q[0] = 1.0;
    pl_sys_q_to_z(s, q, z); /* T^-1 e_theta */
    double kmax = 0.0, zmax = 0.0;
    for (int j = 0; j < nz; j++) {
        zmax = fmax(zmax, fabs(z[j]));
        for (int i = j - s->k < 0 ? 0 : j - s->k; i <= j + s->k && i < nz; i++)
            kmax = fmax(kmax, fabs(PL_BAND_AT(&s->K, i, j)));
    }
    double *zz = pl_dalloc((size_t)nz * 2, NULL);
    if (!zz) return -1; /* out of memory: the caller fails, never guesses a clamped hub */
    memcpy(zz, z, sizeof(double) * (size_t)nz);
    pl_sys_condense(s, zz, NULL, zz + nz);
    pl_sys_force(s, zz, NULL, NULL, f, zz + nz); /* -K z */
    double fmaxv = 0.0;
    for (int i = 0; i < nz; i++) fmaxv = fmax(fmaxv, fabs(f[i]));
    pl_free(zz);
    int free_hub = fmaxv <= 1e-8 * kmax * zmax * (2.0 * s->k + 1.0);
    if (free_hub) {
        double nrm = sqrt(mdot(c, z, z));
        for (int i = 0; i < nz; i++) z[i] /= nrm;
    }
    return free_hub;
}

/* Scale of the elastic eigenvalues, 1/s^2, for shifts (|EI*| / (rho_L L^4)). */
static double lambda_scale(const pl_system *s)
{
    double L = s->params.length, ei = fabs(s->d.EI_eff);
    if (!(ei > 0.0)) ei = s->d.c_L;
    return ei / (s->d.rho_L * L * L * L * L);
}

/* Dense start: all eigenpairs of (K, M0) in q, ordered by |lambda|; entries skip .. skip+want-1
 * are returned in z (skip = 1 passes over the deflated rigid mode). */
static pl_status dense_start(const modes_ctx *c, int want, int skip, double *lam, double *X,
                             pl_error *err)
{
    const pl_system *s = c->s;
    int n = s->nq;
    double *M = pl_dalloc((size_t)n * n * 2 + (size_t)n, err);
    if (!M) return PL_E_NOMEM;
    double *K = M + (size_t)n * n, *w = K + (size_t)n * n;
    pl_status st = pl_system_dense(s, n, M, NULL, K, NULL, NULL, err);
    if (st) {
        pl_free(M);
        return st;
    }
    lapack_int info = LAPACKE_dsygvd(LAPACK_COL_MAJOR, 1, 'V', 'U', n, K, n, M, n, w);
    if (info != 0) {
        pl_free(M);
        return pl_fail(err, PL_E_NUMERIC, "modes: LAPACKE_dsygvd failed (info %d)", (int)info);
    }
    /* order by |lambda|; skip the smallest when the rigid mode is deflated */
    int *idx = pl_calloc((size_t)n, sizeof(int));
    if (!idx) {
        pl_free(M);
        return pl_fail(err, PL_E_NOMEM, "modes: out of memory");
    }
    for (int i = 0; i < n; i++) idx[i] = i;
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && fabs(w[idx[j]]) < fabs(w[idx[j - 1]]); j--) {
            int t = idx[j];
            idx[j] = idx[j - 1];
            idx[j - 1] = t;
        }
    for (int j = 0; j < want; j++) {
        int src = idx[j + skip];
        lam[j] = w[src];
        pl_sys_q_to_z(s, &K[(size_t)src * n], &X[(size_t)j * c->nz]);
    }
    pl_free(idx);
    pl_free(M);
    return PL_OK;
}

/* Shift-invert block subspace iteration for the `want` eigenpairs nearest sigma, M0-orthogonal
 * to the first `nlock` columns of V (the rigid mode). With Y M0-orthonormal and
 * Z = (K - sigma M0)^-1 M0 Y, the Ritz values come from H = Y^T M0 Z (eigenvalues
 * mu = 1/(lambda - sigma)): only backward-stable solves enter, not the ill-conditioned K. */
static pl_status subspace(const modes_ctx *c, int want, double sigma, double scale,
                          const double *V, int nlock, double *lam, double *X, pl_error *err)
{
    const pl_system *s = c->s;
    size_t nz = (size_t)c->nz;
    int nfree = s->nq - nlock;
    int p = want + (want > 8 ? want : 8);
    if (p > nfree) p = nfree;
    double *Y = pl_dalloc(nz * (size_t)p * 2 + (size_t)p * p + 3 * (size_t)p + 2 * nz, err);
    if (!Y) return PL_E_NOMEM;
    double *Z = Y + nz * p, *H = Z + nz * p, *mu = H + (size_t)p * p;
    double *old = mu + p, *tmp = old + 2 * (size_t)p, *res = tmp + nz, shift = sigma;
    pl_bandlu lu = {0};
    pl_status st = factor_shift(s, &lu, sigma, scale, &shift, err);
    if (st) {
        pl_free(Y);
        return st;
    }
    /* deterministic start: a cheap linear congruential sequence (no global state) */
    unsigned long long seed = 0x9E3779B97F4A7C15ULL;
    for (size_t i = 0; i < nz * (size_t)p; i++) {
        seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
        Y[i] = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
    }
    int lost = 0;
    for (int j = 0; j < p; j++) {
        double *y = &Y[(size_t)j * nz];
        zero_alg(s, y);
        m_orthonormalize(c, y, V, nlock);
        if (m_orthonormalize(c, y, Y, j) == 0.0) lost = 1;
    }
    for (int j = 0; j < p; j++) old[j] = NAN;
    int converged = 0;
    double best_change = INFINITY;
    for (int it = 0; it < 500 && !converged && !st && !lost; it++) {
        for (int j = 0; j < p; j++) { /* Z = (K - sigma M)^-1 M Y */
            double *z = &Z[(size_t)j * nz];
            mass_z(c, &Y[(size_t)j * nz], tmp);
            solve_refined(s, &lu, shift, tmp, z, res);
            zero_alg(s, z);
        }
        for (int j = 0; j < p; j++) { /* H = Y^T M Z, symmetrized */
            mass_z(c, &Z[(size_t)j * nz], tmp);
            for (int i = 0; i < p; i++) {
                long double a = 0.0L;
                const double *yi = &Y[(size_t)i * nz];
                for (size_t r = 0; r < nz; r++) a += (long double)yi[r] * tmp[r];
                H[(size_t)j * p + i] = (double)a;
            }
        }
        for (int j = 0; j < p; j++)
            for (int i = 0; i < j; i++)
                H[(size_t)j * p + i] = H[(size_t)i * p + j] =
                    0.5 * (H[(size_t)j * p + i] + H[(size_t)i * p + j]);
        lapack_int info = LAPACKE_dsyev(LAPACK_COL_MAJOR, 'V', 'U', p, H, p, mu);
        if (info != 0) {
            st = pl_fail(err, PL_E_NUMERIC, "modes: LAPACKE_dsyev failed (info %d)", (int)info);
            break;
        }
        /* Y = Z W with the columns of W by decreasing |mu| (nearest the shift first) */
        for (int j = 0; j < p; j++) {
            int best = -1;
            for (int i = 0; i < p; i++) {
                if (isnan(mu[i])) continue;
                if (best < 0 || fabs(mu[i]) > fabs(mu[best])) best = i;
            }
            double *y = &Y[(size_t)j * nz];
            memset(y, 0, sizeof(double) * nz);
            for (int i = 0; i < p; i++) {
                double a = H[(size_t)best * p + i];
                const double *zi = &Z[(size_t)i * nz];
                for (size_t r = 0; r < nz; r++) y[r] += a * zi[r];
            }
            tmp[j] = shift + 1.0 / mu[best]; /* Ritz value lambda */
            mu[best] = NAN;
        }
        /* converged when the wanted Ritz values settle to 1e-9, or when their change stops
         * falling (round-off of the solves, about 1e-16 N^4 relative for an N-element FEM,
         * has been reached; the refinement below goes further) */
        double change = 0.0;
        for (int j = 0; j < p; j++) {
            if (j < want) change = fmax(change, fabs(tmp[j] - old[j]) / fabs(tmp[j] - sigma));
            old[j] = tmp[j];
        }
        if (it == 0 || !(change == change)) change = INFINITY;
        converged = change <= 1e-10 || (it >= 10 && change >= 0.5 * best_change);
        if (change < best_change) best_change = change;
        for (int j = 0; j < p && !lost; j++) {
            double *y = &Y[(size_t)j * nz];
            m_orthonormalize(c, y, V, nlock);
            if (m_orthonormalize(c, y, Y, j) == 0.0) lost = 1;
        }
        if (p == nfree) converged = 1; /* the whole space: Rayleigh-Ritz is exact */
    }
    pl_bandlu_free(&lu);
    if (!st && lost) st = pl_fail(err, PL_E_NUMERIC, "modes: subspace iteration lost rank");
    if (!st && !converged)
        st = pl_fail(err, PL_E_NUMERIC, "modes: subspace iteration did not converge in 500 steps");
    if (!st)
        for (int j = 0; j < want; j++) {
            lam[j] = old[j];
            memcpy(&X[(size_t)j * nz], &Y[(size_t)j * nz], sizeof(double) * nz);
        }
    pl_free(Y);
    return st;
}

/* M-orthonormalizes the m columns of W in order, as Gram-Schmidt would (Cholesky QR:
 * G = W^T M0 W = R^T R, W R^-1): for columns already M-orthonormal to about 1e-10, G is the
 * identity to that level and one pass leaves them orthonormal to rounding. */
static pl_status cholesky_qr(const modes_ctx *c, double *W, int m, pl_error *err)
{
    size_t nz = (size_t)c->nz;
    double *MW = pl_dalloc(nz * (size_t)m + (size_t)m * (size_t)m, err);
    if (!MW) return PL_E_NOMEM;
    double *G = MW + nz * (size_t)m;
    for (int j = 0; j < m; j++) mass_z(c, &W[(size_t)j * nz], &MW[(size_t)j * nz]);
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, m, m, (int)nz, 1.0, W, (int)nz, MW, (int)nz, 0.0, G, m);
    lapack_int info = LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', m, G, m);
    if (info == 0)
        cblas_dtrsm(CblasColMajor, CblasRight, CblasUpper, CblasNoTrans, CblasNonUnit, (int)nz, m, 1.0, G, m, W,
                    (int)nz);
    pl_free(MW);
    return info == 0 ? PL_OK : pl_fail(err, PL_E_NUMERIC, "modes: the refined modes lost M-orthogonality");
}

/* Inverse iteration at the shift lam[j] for each pair, M-orthogonal to the locked modes and to
 * the pairs refined before it. V holds nlock locked columns followed by room for `want`.
 * dense: the starts come from the dense solve, accurate enough that inverse iteration at their
 * Rayleigh quotient converges to their own pair without Gram-Schmidt against the others (which
 * costs O(want^2 nz) in every step); the pairs are M-orthonormalized once at the end instead,
 * in order (Cholesky QR), which moves each by about 1e-10 and its Rayleigh quotient by the
 * square of that. */
static pl_status refine(const modes_ctx *c, int want, double scale, double *V, int nlock,
                        double *lam, const double *X, int dense, pl_error *err)
{
    const pl_system *s = c->s;
    size_t nz = (size_t)c->nz;
    /* a close pair (relative gap below PL_MODES_CLOSE) could converge to one vector: then every
     * pair is M-orthogonalized against the earlier ones in every step, as for iterated starts */
    for (int j = 1; dense && j < want; j++)
        if (fabs(lam[j] - lam[j - 1]) <= PL_MODES_CLOSE * (fabs(lam[j]) + scale)) dense = 0;
    pl_bandlu lu = {0};
    double *y = pl_dalloc(nz * 3, err);
    if (!y) return PL_E_NOMEM;
    double *b = y + nz, *res = b + nz, shift = 0.0;
    for (int j = 0; j < want; j++) {
        double *v = &V[(size_t)(nlock + j) * nz];
        memcpy(v, &X[(size_t)j * nz], sizeof(double) * nz);
        int north = dense ? nlock : nlock + j; /* the columns of V to be M-orthogonal to */
        m_orthonormalize(c, v, V, north);
        double l = rayleigh(c, v);
        pl_status st = factor_shift(s, &lu, l, scale, &shift, err);
        if (st) {
            pl_bandlu_free(&lu);
            pl_free(y);
            return st;
        }
        for (int it = 0; it < 3; it++) {
            mass_z(c, v, b);
            solve_refined(s, &lu, shift, b, y, res);
            zero_alg(s, y);
            if (m_orthonormalize(c, y, V, north) == 0.0) break;
            memcpy(v, y, sizeof(double) * nz);
            double ln = rayleigh(c, v);
            int done = fabs(ln - l) <= 1e-15 * (fabs(ln) + scale);
            l = ln;
            if (done) break;
        }
        lam[j] = l;
    }
    pl_bandlu_free(&lu);
    pl_free(y);
    if (!dense || want < 2) return PL_OK;
    double *W = &V[(size_t)nlock * nz];
    return cholesky_qr(c, W, want, err); /* stays M-orthogonal to the locked columns */
}

pl_status pl_modes(const pl_system *s, int count, int with_shapes, pl_mode_result *out,
                   pl_error *err)
{
    memset(out, 0, sizeof *out);
    int n = s->nq;
    if (count < 1 || count > n)
        return pl_fail(err, PL_E_INVALID, "modes: count = %d: out of range (allowed: 1 to %d, the "
                                          "number of coordinates)", count, n);
    size_t nz = (size_t)s->nz;
    modes_ctx c = {s, s->nz, NULL, NULL};
    int has_elec = 0;
    for (size_t i = 0; i < nz; i++)
        if (s->dof_elec[i] && !is_alg(s, (int)i)) has_elec = 1;
    /* V: rigid mode + count refined vectors; X: start vectors; lam; work */
    double *V = pl_dalloc(nz * (size_t)(2 * count + 3) + (size_t)count, err);
    if (!V) return PL_E_NOMEM;
    double *X = V + nz * (size_t)(count + 1), *lam = X + nz * (size_t)count;
    c.w1 = lam + count;
    c.w2 = c.w1 + nz;
    int deflate = rigid_hub(&c, V);
    if (deflate < 0) {
        pl_free(V);
        return pl_fail(err, PL_E_NOMEM, "modes: out of memory testing for the rigid mode");
    }
    int want = count - deflate;
    double scale = lambda_scale(s);
    /* stable case: all lambda >= 0, shift below; unstable: lambda <= 0 (mechanical), above */
    double sigma = s->d.EI_eff >= 0.0 ? -scale : scale;
    pl_status st = PL_OK;
    if (want > 0 && !has_elec) {
        if (n <= PL_MODES_DENSE_MAX) st = dense_start(&c, want, deflate, lam, X, err);
        else st = subspace(&c, want, sigma, scale, V, deflate, lam, X, err);
    } else if (want > 0) {
        /* Full FEM: the mechanical modes (as many as mechanical coordinates) by shift-invert;
         * the electrical ones, 1e9 times stiffer, are accurate in a dense solve. */
        int n_mech = 0;
        for (int i = 0; i < n; i++) n_mech += !s->dof_elec[s->qz[i]];
        int want_lo = want < n_mech - deflate ? want : n_mech - deflate, want_hi = want - want_lo;
        if (want_lo > 0) st = subspace(&c, want_lo, sigma, scale, V, deflate, lam, X, err);
        if (!st && want_hi > 0) {
            if (n > PL_MODES_DENSE_MAX)
                st = pl_fail(err, PL_E_INVALID,
                             "modes: count = %d reaches the electrical modes, available up to %d "
                             "coordinates (this model has %d): ask for at most %d modes",
                             count, PL_MODES_DENSE_MAX, n, n_mech);
            else
                st = dense_start(&c, want_hi, deflate + want_lo, lam + want_lo,
                                 X + nz * (size_t)want_lo, err);
        }
    }
    if (!st && want > 0)
        st = refine(&c, want, scale, V, deflate, lam, X, !has_elec && n <= PL_MODES_DENSE_MAX, err);
    if (st) {
        pl_free(V);
        return st;
    }
    /* order: rigid mode first, then by |lambda| (refinement may swap near-equal pairs) */
    double *L = X; /* reuse: count values */
    L[0] = 0.0;
    for (int j = 0; j < want; j++) L[j + deflate] = lam[j];
    if (!deflate) L[0] = lam[0];
    out->omega_rad_s = pl_dalloc((size_t)count * 2, err);
    out->is_electrical = pl_calloc((size_t)count, sizeof(int));
    out->shapes = with_shapes ? pl_dalloc((size_t)n * (size_t)count, err) : NULL;
    if (!out->omega_rad_s || !out->is_electrical || (with_shapes && !out->shapes)) {
        pl_mode_result_free(out);
        pl_free(V);
        return pl_fail(err, PL_E_NOMEM, "modes: out of memory for %d modes", count);
    }
    out->freq_hz = out->omega_rad_s + count;
    out->count = count;
    int *ord = pl_calloc((size_t)count, sizeof(int));
    if (!ord) {
        pl_mode_result_free(out);
        pl_free(V);
        return pl_fail(err, PL_E_NOMEM, "modes: out of memory");
    }
    for (int j = 0; j < count; j++) ord[j] = j;
    for (int i = 1 + deflate; i < count; i++)
        for (int j = i; j > deflate && fabs(L[ord[j]]) < fabs(L[ord[j - 1]]); j--) {
            int t = ord[j];
            ord[j] = ord[j - 1];
            ord[j - 1] = t;
        }
    for (int j = 0; j < count; j++) {
        double l = L[ord[j]], *v = &V[(size_t)ord[j] * nz];
        out->omega_rad_s[j] = l >= 0.0 ? sqrt(l) : -sqrt(-l);
        out->freq_hz[j] = out->omega_rad_s[j] / (2.0 * PL_PI);
        if (has_elec) { /* share of the M0-energy in the electrical coordinates */
            memcpy(c.w1 + 0, v, sizeof(double) * nz);
            double *e = c.w1;
            for (size_t i = 0; i < nz; i++)
                if (!s->dof_elec[i]) e[i] = 0.0;
            pl_band_gemv(&s->M0, e, c.w2);
            double ee = 0.0;
            for (size_t i = 0; i < nz; i++) ee += e[i] * c.w2[i];
            out->is_electrical[j] = ee > 0.5;
        }
        if (with_shapes) pl_sys_z_to_q(s, v, &out->shapes[(size_t)j * n]);
    }
    pl_free(ord);
    pl_free(V);
    return PL_OK;
}

void pl_mode_result_free(pl_mode_result *r)
{
    if (!r) return;
    pl_free(r->omega_rad_s);
    pl_free(r->is_electrical);
    pl_free(r->shapes);
    memset(r, 0, sizeof *r);
}

pl_status pl_stiffness_eigenvalues(const pl_system *s, double **values, int *n, pl_error *err)
{
    *values = NULL;
    *n = 0;
    int m = s->nq;
    if (m > PL_STIFFNESS_DENSE_MAX)
        return pl_fail(err, PL_E_INVALID,
                       "stiffness eigenvalues: %d coordinates refused (limit %d, a dense "
                       "eigenproblem): use fewer elements",
                       m, PL_STIFFNESS_DENSE_MAX);
    double *K = pl_dalloc((size_t)m * m, err), *w = pl_dalloc((size_t)m, err);
    if (!K || !w) {
        pl_free(K);
        pl_free(w);
        return PL_E_NOMEM;
    }
    pl_status st = pl_system_dense(s, m, NULL, NULL, K, NULL, NULL, err);
    if (!st) {
        lapack_int info = LAPACKE_dsyev(LAPACK_COL_MAJOR, 'N', 'U', m, K, m, w);
        if (info != 0) st = pl_fail(err, PL_E_NUMERIC, "stiffness eigenvalues: LAPACKE_dsyev failed (info %d)", (int)info);
    }
    pl_free(K);
    if (st) {
        pl_free(w);
        return st;
    }
    *values = w;
    *n = m;
    return PL_OK;
}
