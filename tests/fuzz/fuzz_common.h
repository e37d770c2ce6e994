/* Shared helpers of the libFuzzer harnesses (tests/fuzz/fuzz_*.c).
 *
 * Every harness defines LLVMFuzzerTestOneInput and checks the contract of its parser beyond
 * "does not crash": on failure the output stays NULL / unchanged and the message is one
 * non-empty line; on success the result is usable. A broken contract calls fuzz_fail, which
 * aborts (libFuzzer saves the input as a crash). The same files are compiled into
 * tests/test_fuzz_corpus.c, which replays the seed corpus in `make check`. */
#ifndef PL_FUZZ_COMMON_H
#define PL_FUZZ_COMMON_H

#include "piezolink.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Largest input a harness looks at (longer inputs are cut): parsers are line/field based, and
 * long inputs only slow the fuzzer down. */
#define FUZZ_MAX_INPUT 65536

/* Set by the corpus replay (tests/test_fuzz_corpus.c) to name the input being run. */
static const char *fuzz_input_label;

static inline void fuzz_fail(const char *harness, const char *what, const char *detail)
{
    fprintf(stderr, "%s: contract broken: %s [%s]%s%s\n", harness, what, detail ? detail : "",
            fuzz_input_label ? " on input " : "", fuzz_input_label ? fuzz_input_label : "");
    abort();
}

/* An error must carry its status and a one-line, non-empty message. */
static inline void fuzz_check_error(const char *harness, pl_status st, const pl_error *e)
{
    if (st == PL_OK) return;
    if (e->status != st) fuzz_fail(harness, "err.status differs from the returned status", e->message);
    size_t n = strnlen(e->message, PL_ERROR_LEN);
    if (n == 0) fuzz_fail(harness, "empty error message", NULL);
    if (n >= PL_ERROR_LEN) fuzz_fail(harness, "unterminated error message", NULL);
    if (memchr(e->message, '\n', n)) fuzz_fail(harness, "error message spans several lines", e->message);
}

/* A NUL-terminated copy of the input (at most FUZZ_MAX_INPUT bytes); the caller frees it. */
static inline char *fuzz_cstring(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_INPUT) size = FUZZ_MAX_INPUT;
    char *s = malloc(size + 1);
    if (!s) abort();
    if (size) memcpy(s, data, size);
    s[size] = '\0';
    return s;
}

/* Two parameter sets with the same values in every field that counts (patches beyond
 * n_patches are ignored). Exact comparison: %.17g round trips and "unchanged" are exact. */
static inline int fuzz_params_equal(const pl_params *a, const pl_params *b)
{
    if (a->hub_inertia != b->hub_inertia || a->hub_radius != b->hub_radius || a->a != b->a || a->c1 != b->c1 || a->c2 != b->c2 ||
        a->b != b->b || a->rho1 != b->rho1 || a->rho2 != b->rho2 || a->tip_mass != b->tip_mass ||
        a->length != b->length || a->c11_beam != b->c11_beam || a->c11_piezo != b->c11_piezo ||
        a->mu33 != b->mu33 || a->beta22 != b->beta22 || a->h12 != b->h12 ||
        a->n_patches != b->n_patches)
        return 0;
    for (int k = 0; k < a->n_patches && k < PL_MAX_PATCHES; k++)
        if (a->patch[k].x_start != b->patch[k].x_start || a->patch[k].x_end != b->patch[k].x_end)
            return 0;
    return 1;
}

#endif
