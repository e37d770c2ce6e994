/* The parameter-study engine of `piezolink sweep` (docs/sweep.md): the parameter sets (a grid
 * of --vary ranges or the rows of a CSV), the analyses run on each set and their metrics, and
 * the threaded run that writes one row per set in input order. It sits in the CLI layer
 * because it reuses the CLI's grammar (the --set keys, signal and controller specs). */
#ifndef PL_CLI_SWEEP_H
#define PL_CLI_SWEEP_H

#include "cli.h"

#include <pthread.h>

#define SWEEP_MAX_KEYS 32
#define SWEEP_KEY_LEN 32          /* "patch.32.length" and the like are shorter */
#define SWEEP_MAX_COUNT 1000000L  /* values of one --vary range */
#define SWEEP_MAX_SETS 10000000L  /* parameter sets of a sweep (the grid's product, CSV rows) */

/* The parameter sets: nsets rows of nkeys values, row-major (v[i * nkeys + k]). For a grid,
 * count[k] is the number of values of key k (the first key varies slowest); 0 for CSV input. */
typedef struct sweep_sets {
    int nkeys;
    long nsets;
    char key[SWEEP_MAX_KEYS][SWEEP_KEY_LEN];
    long count[SWEEP_MAX_KEYS];
    double *axis[SWEEP_MAX_KEYS]; /* a grid's values of key k (count[k]); NULL for CSV input */
    double *v;
} sweep_sets;

void sweep_sets_free(sweep_sets *s);
/* v with the fewest of 15, 16 or 17 significant digits that read back to it exactly; buf. */
const char *sweep_number(double v, char buf[40]);

/* Whether KEY is a parameter a sweep may vary: the numeric --set keys (hub.inertia, ...,
 * payload.mass) and patch.N.start, patch.N.end, patch.N.length for N = 1..32. Prints
 * "WHERE: unknown key 'KEY' (allowed: ...)" and returns 2 when not; 0 when it is. */
int sweep_key_check(const char *where, const char *key);

/* One --vary value "KEY=START:STOP[:lin|log]:COUNT": COUNT values from START to STOP, both ends
 * exact, equally spaced (lin, the default) or in geometric progression (log: START and STOP of
 * one sign, nonzero); COUNT = 1 needs START = STOP. *values is malloc'd (COUNT values). Prints
 * one line naming the option, the part and what is allowed, and returns 2 on bad input. */
int sweep_vary_parse(const char *arg, char key[SWEEP_KEY_LEN], double **values, long *count);

/* Adds a --vary range to the grid (the product: earlier keys vary slower). Takes the values
 * (freed here on failure). Prints and returns 2 for a repeated key, too many keys or a product
 * above SWEEP_MAX_SETS. */
int sweep_grid_add(sweep_sets *s, const char *key, double *values, long count);
/* Expands the grid's product into s->v. Returns 0, or 1 after printing on out of memory. */
int sweep_grid_expand(sweep_sets *s);

/* The sets from CSV text: a header line of keys (one per column), then one line of numbers per
 * set; blank lines and lines starting with '#' are skipped, a final '\r' is ignored. `name`
 * names the input in the errors: "NAME:LINE: why (allowed: ...)". Returns 0 or 2. */
int sweep_csv_parse(const char *text, size_t len, const char *name, sweep_sets *s);
/* Reads FILE and parses it (2 when it cannot be read). */
int sweep_csv_load(const char *path, sweep_sets *s);

/* Set i applied over base: the patch keys first (patch.N.start, .end, then .length = end -
 * start, written together so that a patch may move anywhere), then the other keys in column
 * order through pl_config_set, then pl_params_validate. The error names the set's values. */
pl_status sweep_apply(const pl_params *base, const sweep_sets *s, long i, pl_params *out, pl_error *e);
/* Checks the patch keys against the base parameters (patch N must exist): prints and returns 2. */
int sweep_check_patches(const sweep_sets *s, const pl_params *base);

/* ---- Analyses and metrics (sweep_eval.c) ----------------------------------------------------- */

#define SWEEP_MAX_INPUTS (PL_MAX_PATCHES + 2)
#define SWEEP_MAX_METRICS 256

typedef struct sweep_analysis {
    pl_model_options model; /* kind, size, damping and the rest: every set is built with them */
    int frequencies;        /* --frequencies K: the first K elastic frequencies (0: off) */
    /* --bode IN:OUT: poles, zeros and the peak of |G| on [fmin, fmax] */
    int bode, bode_input, bode_output, bode_count;
    double fmin, fmax;
    char bode_spec[64];
    /* --simulate: the nonlinear run and its summary */
    int simulate;
    pl_sim_options sim;
    const pl_signal *torque, *tipforce;         /* parsed once, shared (immutable) */
    const pl_signal *voltage[PL_MAX_PATCHES + 1]; /* by patch number, 1-based */
    const char *ctrl_spec, *ref_spec;
    double sample_time, settle_band;
    volatile int *stop; /* set by SIGINT: an interrupted simulation is not a finished set */
    /* the metric columns (names without the set's keys) */
    int nmetrics;
    char metric[SWEEP_MAX_METRICS][SWEEP_KEY_LEN];
} sweep_analysis;

/* Fills a->metric from the analyses chosen. */
void sweep_metric_names(sweep_analysis *a);
/* Runs the analyses on the parameters p: metrics (a->nmetrics values, NaN where there is none)
 * and the status; e holds the message of a failure. Thread-safe: nothing is shared but a. */
pl_status sweep_eval(const sweep_analysis *a, const pl_params *p, double *metrics, pl_error *e);

/* ---- Rows and the threaded run (sweep_run.c) -------------------------------------------------- */

typedef enum sweep_format { SWEEP_CSV = 0, SWEEP_JSONL = 1 } sweep_format;

/* The CSV header "set,KEYS...,METRICS...,status,message" (JSON Lines: none). malloc'd. */
char *sweep_header(const sweep_sets *s, const sweep_analysis *a, sweep_format f);
/* Row of set i (0-based; "set" is i + 1): malloc'd, ending in '\n'. Numbers %.17g; a NaN is an
 * empty CSV field or a JSON null; the message is quoted as CSV or JSON needs. */
char *sweep_row(const sweep_sets *s, long i, const sweep_analysis *a, const double *metrics,
                pl_status st, const char *message, sweep_format f);

typedef struct sweep_run_options {
    int threads;
    sweep_format format;
    const char *out;     /* -o: "-" or NULL for stdout */
    int progress;        /* a progress line on stderr */
    volatile int *stop;  /* SIGINT: stop handing out sets */
    /* every finished metrics row, for --plot (nsets x nmetrics; NULL: not kept) */
    double *keep;
    unsigned char *keep_ok;
} sweep_run_options;

/* Runs every set on o->threads threads and writes the header and the rows in input order,
 * atomically. Returns 0; 130 when stopped (the rows of the sets finished in order are written);
 * 1 or 2 after printing when the output failed. *n_done: the rows written. */
int sweep_run(const sweep_sets *s, const pl_params *base, const sweep_analysis *a,
              const sweep_run_options *o, long *n_done);

/* The rows of the sets [first, first + count) on `threads` threads into rows[0..count) (malloc'd;
 * NULL for a set stopped by *stop before its end). Returns 0, or 1 when memory or threads ran out. */
int sweep_rows(const sweep_sets *s, const pl_params *base, const sweep_analysis *a, int threads, sweep_format f,
               volatile int *stop, long first, long count, char **rows);

/* ---- --plot (sweep_plot.c) ------------------------------------------------------------------ */

/* The figure: metric index, the key of the x axis, the key whose values make the curves (-1:
 * one curve), the key of the y axis of a heat map (-1: curves). */
typedef struct sweep_plot {
    int metric, x, by, y;
} sweep_plot;
/* Resolves --plot-metric (NULL: the first metric), --plot-x (NULL: the first key) and --plot-by
 * (NULL: the next key, if any) or --plot-y (a heat map; NULL: curves) before the sweep; every
 * other key must be constant, the curves at most 16, and a heat map's sets the full grid of
 * its two keys (each pair of values once, 2 values or more of each). Prints and returns 2 when
 * not. */
int sweep_plot_check(const sweep_sets *s, const sweep_analysis *a, const char *metric, const char *x,
                     const char *by, const char *y, sweep_plot *p);
/* Draws the metric of the first n sets (those with status ok) with gnuplot: returns an exit status. */
int sweep_plot_draw(const cli_setup *c, const sweep_sets *s, const sweep_analysis *a, const sweep_plot *p,
                    const double *keep, const unsigned char *ok, long n);

#ifdef PL_HAVE_MPI
/* Under mpirun (the launcher's environment names more than one rank): the sets spread over the
 * ranks by a dynamic queue (sweep_mpi.c). *used is 0 when not launched by mpirun with several
 * ranks (nothing done: run serially); otherwise the exit status of the rank is returned. */
int sweep_mpi(const sweep_sets *s, const pl_params *base, const sweep_analysis *a, const sweep_run_options *o,
              int *used);
#endif

#endif
