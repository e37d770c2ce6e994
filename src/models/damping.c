/* The damping of a build (none by default, as in the paper): stiffness-proportional
 * D = beta K (beta in s; for the reduced FEM the condensation makes it beta K_red, see
 * pl_sys_force) and modal damping with ratio zeta on the first n_modes elastic modes.
 *
 * Modal damping in the paper's coordinates is D_q = M Phi diag(2 zeta omega_i) Phi^T M with the
 * M-normalized elastic mode shapes Phi (pl_modes). With r = T z and the forces f_z = T^T f_r,
 * D_z = T^T D_q T = M0_z Phi_z diag(c) Phi_z^T M0_z where Phi_z = T^-1 Phi are the shapes in
 * solver coordinates (pl_sys_q_to_z), so U = M0_z Phi_z and c_i = 2 zeta omega_i (1/s). In the
 * modal coordinate eta_i this gives eta'' + 2 zeta omega_i eta' + omega_i^2 eta = 0: the mode
 * decays as exp(-zeta omega_i t). The rigid rotation (omega = 0) is never damped; electrical
 * modes of the full FEM are skipped. The modes are those of the undamped system just built. */
#include "models.h"

#include <math.h>
#include <string.h>

pl_status pl_model_damp(pl_system *s, const pl_damping *d, pl_error *err)
{
    double beta = d->beta, zeta = d->zeta;
    int n_modes = d->n_modes;
    double *U = NULL, *c = NULL;
    int nr = 0;
    if (zeta > 0.0) {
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
        double *phz = pl_dalloc(nz, err);
        if (!U || !c || !phz) {
            pl_free(U);
            pl_free(c);
            pl_free(phz);
            pl_mode_result_free(&mr);
            return pl_fail(err, PL_E_NOMEM, "out of memory for the modal damping (%d modes)", n_modes);
        }
        for (int i = 1; i < mr.count && nr < n_modes; i++) {
            if (mr.is_electrical[i]) continue;
            if (!(mr.omega_rad_s[i] > 0.0)) {
                pl_free(U);
                pl_free(c);
                pl_free(phz);
                pl_mode_result_free(&mr);
                return pl_fail(err, PL_E_INVALID,
                               "damping: mode %d is divergent (omega = %g rad/s, stability case 2): "
                               "modal damping needs a stable open loop",
                               i, mr.omega_rad_s[i]);
            }
            pl_sys_q_to_z(s, &mr.shapes[(size_t)i * (size_t)s->nq], phz);
            double *ur = &U[(size_t)nr * nz];
            pl_band_gemv(&s->M0, phz, ur);
            if (s->alg)
                for (size_t k = 0; k < nz; k++)
                    if (s->alg[k]) ur[k] = 0.0;
            c[nr] = 2.0 * zeta * mr.omega_rad_s[i];
            nr++;
        }
        pl_free(phz);
        pl_mode_result_free(&mr);
    }
    s->U = U;
    s->c = c;
    s->nr = nr;
    s->beta_K = beta;
    return PL_OK;
}
