/* The hub reference maneuver rho(t) = [theta_ref(t), theta_ref'(t)] of the linear controller
 * block (controller.h): none, a step, or a rest-to-rest cycloid. */
#include "controller.h"

#include <math.h>

void pl_reference_eval(const pl_reference *r, double t, double rho[2])
{
    rho[0] = rho[1] = 0.0;
    if (!r) return;
    switch (r->kind) {
    case PL_REF_STEP:
        if (t >= r->t0) rho[0] = r->angle;
        break;
    case PL_REF_CYCLOID: {
        /* s in [0, 1]: theta_ref = angle (s - sin(2 pi s)/(2 pi)), whose rate
         * angle/duration (1 - cos(2 pi s)) vanishes with its slope at both ends */
        double s = (t - r->t0) / r->duration;
        if (s <= 0.0) break;
        if (s >= 1.0) {
            rho[0] = r->angle;
            break;
        }
        rho[0] = r->angle * (s - sin(2.0 * PL_PI * s) / (2.0 * PL_PI));
        rho[1] = r->angle / r->duration * (1.0 - cos(2.0 * PL_PI * s));
        break;
    }
    case PL_REF_NONE:
    default: break;
    }
}
