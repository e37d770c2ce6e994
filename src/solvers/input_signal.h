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

#endif
