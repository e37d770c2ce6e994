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

/* Runs the piezolink CLI with the shell command line `args` (appended to its path); stdout and
 * stderr are captured into the given buffers (may be NULL). Returns the exit status. */
int pl_test_cli(const char *args, char *out, size_t out_len, char *errbuf, size_t err_len);

/* A fresh temporary folder (removed by pl_test_rmdir). */
void pl_test_tmpdir(char *path, size_t len);
void pl_test_rmdir(const char *path);
int pl_test_file_exists(const char *path);
/* Writes text into a file; returns 0 on success. */
int pl_test_write_file(const char *path, const char *text);

#endif
