/* Input signals u(t) (signal.c; not named signal.h, which would shadow <signal.h>): private interface for the integrator and the fuzz harnesses. */
#ifndef PL_SIGNAL_H
#define PL_SIGNAL_H

#include "internal.h"

/* The value of the piece of the signal that is active at time `mid`, evaluated at t. Inside an
 * integration segment between two breaks (pl_signal_breaks) every signal is smooth; evaluating
 * with mid = the segment's midpoint gives the segment's own piece even at its end points, so the
 * integrator never sees the jump (a pulse evaluated at its end time from the left). */
double pl_signal_eval_piece(const pl_signal *sig, double t, double mid);

/* Parses a CSV table (two columns t_s,value; an optional header line; blank lines and lines
 * starting with '#' ignored) from text of len bytes. `name` is used in the "NAME:LINE: why"
 * messages. Used by pl_signal_parse for table:FILE and by the fuzz harness. */
pl_status pl_signal_table_from_text(const char *name, const char *text, size_t len,
                                    pl_signal **out, pl_error *err);

/* The local form of the piece of sig active at `mid`, about t0, for the exact linear simulation
 * (sim_exact.c): PL_SIGFORM_LINEAR: u(t0 + tau) = c[0] + c[1] tau (zero, pulse, step, table;
 * NULL: 0); PL_SIGFORM_SINE: u(t0 + tau) = c[0] sin(c[1] tau + c[2]) (c[1] in rad/s);
 * PL_SIGFORM_SMOOTH (an active chirp): c[0] = u(t0), c[1] = u'(t0), and c[2] >= max |u''''| / |AMP| (1/s^4). */
typedef enum { PL_SIGFORM_LINEAR, PL_SIGFORM_SINE, PL_SIGFORM_SMOOTH } pl_sigform;
pl_sigform pl_signal_form(const pl_signal *sig, double t0, double mid, double c[3]);

#endif
