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

#endif
