/* The frequency-response kernel's work counts (internal: for tests and benchmarks). */
#ifndef PL_FREQ_H
#define PL_FREQ_H

#include "system.h"

/* solves: right-hand sides solved (one per input and point, more where a pair is solved again
 * on the z band); steps: refinement steps (correction solves); exact: residuals computed in
 * double-double (one per solve, plus one per step whose correction was too large for the
 * update in double). */
typedef struct pl_freq_counts {
    long solves, steps, exact;
} pl_freq_counts;

/* pl_freqresp, with the counts of the whole call in *counts (may be NULL). */
pl_status pl_freqresp_counted(const pl_system *s, int input, int output, const double *f_hz, int n,
                              double *re, double *im, int *singular, pl_freq_counts *counts, pl_error *err);

/* pl_freqresp_counted with the residual kernel of undamped systems chosen (freq_kernel.h):
 * kernel 0 as detected, 1 Dekker's product, 2 the fma build (PL_E_INVALID where there is none).
 * The two give the same bits; this is how the tests compare them. */
pl_status pl_freqresp_kernel(const pl_system *s, int input, int output, const double *f_hz, int n, int kernel,
                             double *re, double *im, int *singular, pl_freq_counts *counts, pl_error *err);

#endif
