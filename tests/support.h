/* Shared test helpers: cmocka plus relative-error checks and running the CLI. */
#ifndef PL_TEST_SUPPORT_H
#define PL_TEST_SUPPORT_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "piezolink.h"

/* Fails the test unless |a - b| <= tol * max(|b|, floor). */
#define assert_rel(a, b, tol) pl_test_assert_rel((a), (b), (tol), 0.0, #a, __FILE__, __LINE__)
#define assert_rel_floor(a, b, tol, floor) pl_test_assert_rel((a), (b), (tol), (floor), #a, __FILE__, __LINE__)
void pl_test_assert_rel(double a, double b, double tol, double floor, const char *what,
                        const char *file, int line);

/* Builds the system of the parameters p (NULL: the Table 1 defaults) as model kind of the given
 * size, magnetic field integrated element-wise; fails the test at the caller's line, printing the
 * library's message, when the build does not return PL_OK. */
#define pl_test_build(p, kind, size) pl_test_build_at((p), (kind), (size), __FILE__, __LINE__)
pl_system *pl_test_build_at(const pl_params *p, pl_model_kind kind, int size, const char *file, int line);
/* The same system built again with damping D = beta K plus zeta on the first n_modes elastic
 * modes (the damping is a build option): frees s, returns the new system (a failed build fails
 * the test). */
#define pl_test_damped(s, beta, zeta, n_modes) pl_test_damped_at((s), (beta), (zeta), (n_modes), __FILE__, __LINE__)
pl_system *pl_test_damped_at(pl_system *s, double beta, double zeta, int n_modes, const char *file, int line);

/* Runs the piezolink CLI with the shell command line `args` (appended to its path); stdout and
 * stderr are captured into the given buffers (may be NULL). Returns the exit status. */
int pl_test_cli(const char *args, char *out, size_t out_len, char *errbuf, size_t err_len);
/* The same, run in the folder dir (NULL: this one) through /usr/bin/env with the environment
 * assignments env (NULL or "": none), e.g. "PATH=/x OPENBLAS_NUM_THREADS=1". */
int pl_test_cli_env(const char *dir, const char *env, const char *args, char *out, size_t out_len, char *errbuf,
                    size_t err_len);

/* A fresh temporary folder (removed by pl_test_rmdir). */
void pl_test_tmpdir(char *path, size_t len);
void pl_test_rmdir(const char *path);
int pl_test_file_exists(const char *path);
/* Writes text into a file; returns 0 on success. */
int pl_test_write_file(const char *path, const char *text);
/* The whole file as a NUL-terminated malloc'd buffer (free it), its size in *len (may be NULL);
 * NULL when it cannot be read. */
char *pl_test_read_file(const char *path, size_t *len);
/* Entries in a folder other than . and ..; -1 when it cannot be opened. */
int pl_test_count_entries(const char *dir);

/* Bad input refused: runs piezolink `args` and fails the test unless it exits with 2, writes one
 * line on stderr holding `want`, and leaves none of the files (a NULL-terminated list, or NULL)
 * behind; the command and its stderr are printed when not. */
#define assert_cli_refused(args, want, files) pl_test_assert_cli_refused((args), (want), (files), __FILE__, __LINE__)
void pl_test_assert_cli_refused(const char *args, const char *want, const char *const *files, const char *file,
                                int line);

/* A pseudo-random value in [-1, 1) from the state *s (a linear congruential step): the random
 * matrices of the band tests, the same on every platform. */
double pl_test_rnd(unsigned *s);
/* A random symmetric band matrix (its lower triangle written: PL_BAND_AT of the upper reads it
 * back), shifted by `shift` on the diagonal, and its dense copy dense[i + n j]. */
struct pl_band;
void pl_test_fill_sym_band(struct pl_band *a, double *dense, double shift, unsigned *seed);

/* Fails the test unless path is a PNG (signature, IHDR) of width w and height h pixels. */
#define assert_png_size(path, w, h) pl_test_assert_png_size((path), (w), (h), __FILE__, __LINE__)
void pl_test_assert_png_size(const char *path, unsigned w, unsigned h, const char *file, int line);
/* Distinct colours in a PNG, decoded by Debian's python3-pil; -1 when that is not installed. */
int pl_test_png_colours(const char *path);

#endif
