/* Private helpers shared by the library's modules: errors, memory, small numerics. */
#ifndef PL_INTERNAL_H
#define PL_INTERNAL_H

#include "piezolink.h"
#include <stddef.h>

#if defined(__GNUC__)
#define PL_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define PL_PRINTF(a, b)
#endif

/* Sets err (if not NULL) to status and a formatted one-line message; returns status. */
pl_status pl_fail(pl_error *err, pl_status status, const char *fmt, ...) PL_PRINTF(3, 4);
/* Clears err to PL_OK. */
void pl_error_clear(pl_error *err);

/* All library memory goes through these (pl_set_allocator). */
void *pl_malloc(size_t size);
void *pl_calloc(size_t count, size_t size); /* zeroed; checks count*size overflow */
/* pl_free is public. */

/* Allocates count doubles (zeroed); on failure sets err and returns NULL. */
double *pl_dalloc(size_t count, pl_error *err);

/* 1 when tok[0..len) is a whole finite number (no blanks, nothing after it; at most 63
 * characters), stored in *out; 0 otherwise. */
int pl_parse_number(const char *tok, size_t len, double *out);

#define PL_PI 3.14159265358979323846

/* Gauss-Legendre nodes and weights on [-1, 1] for n points (n <= 64). */
void pl_gauss_legendre(int n, double *x, double *w);

#endif
