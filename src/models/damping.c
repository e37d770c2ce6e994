/* The damping of a build (none by default, as in the paper), docs/models.md "Damping":
 * Rayleigh D = alpha M0 + beta K (alpha in 1/s, beta in s; for the reduced FEM the condensation
 * makes it beta K_red, see pl_sys_force) plus a modal term on the first n elastic modes, mode i
 * with the ratio zeta_i = zeta (or the list's zeta_i) + eta/2 kappa_i (eta the piezo layers'
 * loss factor, kappa_i the fraction of the mode's strain energy in the layers' c11^S).
 *
 * Modal damping in the paper's coordinates is D_q = M Phi diag(2 zeta_i omega_i) Phi^T M with
 * the M-normalized elastic mode shapes Phi (pl_modes). With r = T z and the forces f_z = T^T f_r,
 * D_z = T^T D_q T = M0_z Phi_z diag(c) Phi_z^T M0_z where Phi_z = T^-1 Phi are the shapes in
 * solver coordinates (pl_sys_q_to_z), so U = M0_z Phi_z and c_i = 2 zeta_i omega_i (1/s). In the
 * modal coordinate eta_i this gives eta'' + 2 zeta_i omega_i eta' + omega_i^2 eta = 0: the mode
 * decays as exp(-zeta_i omega_i t). The rigid rotation (omega = 0) gets no modal term; electrical
 * modes of the full FEM are skipped. The modes are those of the undamped system just built.
 *
 * kappa_i: K is affine in c11^S (the layers' bending and axial stiffness; the condensed
 * electrical part does not depend on it), so the layers' strain energy of the mode is
 * phi^T K(2 c11^S) phi - phi^T K phi, from a twin build with c11^S doubled, over phi^T K phi. */
#include "models.h"

#include <math.h>
#include <string.h>

/* The strain-energy fractions kappa (n values) of the shapes (nq x n, in q) of s. */
static pl_status piezo_fractions(const pl_system *s, const double *shapes, const int *which, int n,
                                 double *kappa, pl_error *err)
{
    pl_params p2 = s->params;
    p2.c11_piezo *= 2.0;
    pl_model_options o2 = s->opt;
    memset(&o2.damping, 0, sizeof o2.damping);
    pl_system *t = NULL;
    pl_status st = pl_system_build(&p2, &o2, &t, err);
    if (st) return st;
    size_t nz = (size_t)s->nz;
    double *z = pl_dalloc(3 * nz, err);
    if (!z) {
        pl_system_free(t);
        return PL_E_NOMEM;
    }
    double *z2 = z + nz, *work = z2 + nz;
    for (int i = 0; i < n; i++) {
        pl_sys_q_to_z(s, &shapes[(size_t)which[i] * (size_t)s->nq], z);
        memcpy(z2, z, sizeof(double) * nz);
        pl_sys_condense(s, z, NULL, work);
        pl_sys_condense(t, z2, NULL, work);
        double e1 = pl_band_dot(&s->K, z, z), e2 = pl_band_dot(&t->K, z2, z2);
        kappa[i] = e1 > 0.0 ? fmax(0.0, (e2 - e1) / e1) : 0.0;
    }
    pl_free(z);
    pl_system_free(t);
    return PL_OK;
}

pl_status pl_model_damp(pl_system *s, const pl_damping *d, pl_error *err)
{
    int n_modes = d->n_zeta_list > 0 ? d->n_zeta_list : d->n_modes;
    int modal = n_modes > 0 && (d->zeta > 0.0 || d->loss_factor > 0.0 || d->n_zeta_list > 0);
    double *U = NULL, *c = NULL;
    int nr = 0;
    if (modal) {
        size_t nz = (size_t)s->nz;
        /* the rigid mode, n_modes elastic ones, and room for electrical modes among them */
        int want = n_modes + 1, got = 0;
        pl_mode_result mr;
        pl_status st;
        for (;;) {
            st = pl_modes(s, want, 1, &mr, err);
            if (st) return st;
            got = 0;
            for (int i = 1; i < mr.count; i++)
                if (!mr.is_electrical[i]) got++;
            if (got >= n_modes || want >= s->nq) break;
            pl_mode_result_free(&mr);
            want = want + (n_modes - got) > s->nq ? s->nq : want + (n_modes - got);
        }
        if (got < n_modes || !(mr.omega_rad_s[0] == 0.0)) {
            pl_mode_result_free(&mr);
            return pl_fail(err, PL_E_NUMERIC,
                           "damping: expected the rigid mode and %d elastic modes, found %d", n_modes, got);
        }
        U = pl_dalloc(nz * (size_t)n_modes, err);
        c = pl_dalloc((size_t)n_modes, err);
        double *phz = pl_dalloc(nz + (size_t)n_modes, err), *kappa = phz ? phz + nz : NULL;
        int *which = pl_calloc((size_t)n_modes, sizeof(int));
        if (!U || !c || !phz || !which) {
            st = pl_fail(err, PL_E_NOMEM, "out of memory for the modal damping (%d modes)", n_modes);
            goto fail;
        }
        int m = 0;
        for (int i = 1; i < mr.count && m < n_modes; i++) {
            if (mr.is_electrical[i]) continue;
            if (!(mr.omega_rad_s[i] > 0.0)) {
                st = pl_fail(err, PL_E_INVALID,
                             "damping: mode %d is divergent (omega = %g rad/s, stability case 2): "
                             "modal damping needs a stable open loop",
                             i, mr.omega_rad_s[i]);
                goto fail;
            }
            kappa[m] = 0.0;
            which[m++] = i;
        }
        if (d->loss_factor > 0.0 && (st = piezo_fractions(s, mr.shapes, which, n_modes, kappa, err)))
            goto fail;
        for (int k = 0; k < n_modes; k++) {
            int i = which[k];
            double zeta = (d->n_zeta_list > 0 ? d->zeta_list[k] : d->zeta) + 0.5 * d->loss_factor * kappa[k];
            if (!(zeta > 0.0)) continue; /* an undamped mode of the list adds nothing */
            pl_sys_q_to_z(s, &mr.shapes[(size_t)i * (size_t)s->nq], phz);
            double *ur = &U[(size_t)nr * nz];
            pl_band_gemv(&s->M0, phz, ur);
            if (s->alg)
                for (size_t j = 0; j < nz; j++)
                    if (s->alg[j]) ur[j] = 0.0;
            c[nr] = 2.0 * zeta * mr.omega_rad_s[i];
            nr++;
        }
        pl_free(phz);
        pl_free(which);
        pl_mode_result_free(&mr);
        if (nr == 0) { /* a list of zeros: no modal term */
            pl_free(U);
            pl_free(c);
            U = c = NULL;
        }
        goto done;
    fail:
        pl_free(U);
        pl_free(c);
        pl_free(phz);
        pl_free(which);
        pl_mode_result_free(&mr);
        return st;
    }
done:
    s->U = U;
    s->c = c;
    s->nr = nr;
    s->beta_K = d->beta;
    s->alpha_M = d->alpha;
    return PL_OK;
}
