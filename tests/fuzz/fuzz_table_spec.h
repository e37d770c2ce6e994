/* The input of the spec harnesses (fuzz_signal.c, fuzz_hub_motion.c): a spec on the first line,
 * and for a "table:" spec the table file's content in the rest, served from a memfd through
 * /proc/self/fd/N so that the fuzzer never opens arbitrary paths. Needs _GNU_SOURCE. */
#ifndef PL_FUZZ_TABLE_SPEC_H
#define PL_FUZZ_TABLE_SPEC_H

#include "fuzz_common.h"

#include <sys/mman.h>
#include <unistd.h>

typedef struct fuzz_table_file {
    int fd;            /* -1 until the first input */
    char spec[64];     /* "table:/proc/self/fd/N" */
} fuzz_table_file;

/* Cuts text (size bytes of input, NUL-terminated by fuzz_cstring) at its first line end and
 * returns the spec to parse: the first line, or for "table:" the memfd's spec with the rest of
 * the input written to it (*table = 1). name names the memfd. */
static inline const char *fuzz_table_spec(fuzz_table_file *f, const char *name, char *text, size_t size,
                                          int *table)
{
    if (f->fd < 0) {
        f->fd = memfd_create(name, 0);
        if (f->fd < 0) abort();
        snprintf(f->spec, sizeof f->spec, "table:/proc/self/fd/%d", f->fd);
    }
    size_t len = size > FUZZ_MAX_INPUT ? FUZZ_MAX_INPUT : size;
    char *nl = memchr(text, '\n', len);
    const char *body = nl ? nl + 1 : text + len;
    size_t body_len = (size_t)(text + len - body);
    if (nl) *nl = '\0';
    *table = !strncmp(text, "table:", 6);
    if (!*table) return text;
    if (ftruncate(f->fd, 0) != 0) abort();
    if (body_len && pwrite(f->fd, body, body_len, 0) != (ssize_t)body_len) abort();
    return f->spec;
}

/* The failure contract of the spec parsers: *out (out_set: whether it is non-NULL) cleared, the
 * status PL_E_INVALID or PL_E_NOMEM, and the message starting with the spec (its first `quoted`
 * characters: longer specs are cut in messages) or, for a table, with the table's file name
 * (or naming it anywhere when table_anywhere). */
static inline void fuzz_spec_failure(const char *H, const fuzz_table_file *f, const char *spec, int table,
                                     int out_set, pl_status st, const pl_error *e, size_t quoted, int table_anywhere)
{
    if (out_set) fuzz_fail(H, "failure left *out set", e->message);
    if (st != PL_E_INVALID && st != PL_E_NOMEM) fuzz_fail(H, "unexpected status", e->message);
    const char *prefix = table ? f->spec + 6 : spec;
    size_t cmp = strlen(prefix) < quoted ? strlen(prefix) : quoted;
    if (table && table_anywhere) {
        if (!strstr(e->message, prefix)) fuzz_fail(H, "message does not name the file", e->message);
    } else if (*prefix && strncmp(e->message, prefix, cmp) != 0) {
        fuzz_fail(H, "message does not start with the spec", e->message);
    }
}

#endif
