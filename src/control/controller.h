/* A linear feedback controller as one block (PD, strain-rate feedback, state feedback, LTI):
 *
 *   measurements    m = Sx x - R rho(t)                 (nm values; x = [q; q'], 2 nq values)
 *   states          xc' = Ac xc + Bc m                  (continuous, Ts == 0)
 *                   xc[k+1] = Ac xc[k] + Bc m[k]        (discrete, sample time Ts > 0)
 *   output          u[in[j]] += (Cc xc + Dc m)_j        (nd driven plant inputs)
 *
 * rho(t) = [theta_ref(t), theta_ref'(t)] is the reference maneuver of the hub (zero without one).
 * Everything here is constant after creation: the evolving xc lives in the simulation state.
 */
#ifndef PL_CONTROLLER_H
#define PL_CONTROLLER_H

#include "internal.h"

/* Hub reference maneuver (pl_reference, public in piezolink.h): none, a step of `angle` (rad) at
 * t0 (s; angle for t >= t0, and t0 = -INFINITY for a constant reference), or a rest-to-rest
 * cycloid from 0 to `angle` over [t0, t0 + duration]. */
/* rho[0] = theta_ref(t) (rad), rho[1] = theta_ref'(t) (rad/s); the step has rho[1] = 0. */
void pl_reference_eval(const pl_reference *r, double t, double rho[2]);

struct pl_controller {
    int nq;          /* plant coordinates q it was built for (pl_system_ndof) */
    int nm, nc, nd;  /* measurements, controller states, driven inputs */
    int full_state;  /* 1: m = x - R rho (nm = 2 nq) and Sx is NULL */
    double *Sx;      /* nm x 2nq, column-major: measurement rows acting on x = [q; q'] */
    double *R;       /* nm x 2, column-major: how rho enters m (NULL: no reference) */
    double *Ac, *Bc; /* nc x nc, nc x nm, column-major (NULL when nc == 0) */
    double *Cc, *Dc; /* nd x nc, nd x nm, column-major (Cc NULL when nc == 0) */
    int *in;         /* nd: the plant input index (0 .. ninputs-1) driven by output row j */
    double Ts;       /* 0: continuous; > 0: discrete controller with this sample time, s */
    pl_reference ref;
    char (*state_name)[PL_NAME_LEN]; /* nc names of the controller states (for the CSV) */
    /* Constructors' bookkeeping (not needed to run the controller): */
    int nu;             /* plant inputs it was built for (pl_system_ninputs) */
    pl_reference ref0;  /* the controller's own reference, restored by pl_controller_set_reference(NULL) */
    int ref_final;      /* 1 (pd specs): a maneuver must end at ref0.angle, the spec's THETA_REF */
};

#endif
