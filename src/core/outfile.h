/* Output files written atomically: a temporary file in the same folder, renamed into place on
 * success and removed on failure, so a failed run never leaves a truncated file. The public
 * pl_outfile (piezolink.h) wraps pl_atomic_file, which the library keeps on the stack. */
#ifndef PL_OUTFILE_H
#define PL_OUTFILE_H

#include "internal.h"
#include <stdio.h>

typedef struct pl_atomic_file {
    FILE *fp;
    int direct;       /* 1: written in place (standard output, a device or a pipe): no rename */
    char path[4096];  /* as given (for messages) */
    char target[4096]; /* what the rename replaces: path, or the file a symbolic link names */
    char tmp[4160];
} pl_atomic_file;

/* How an output path is written: */
enum {
    PL_OUTPUT_ATOMIC = 0, /* a temporary beside target (path, or the file a symbolic link at path
                             names: the link stays), renamed onto it */
    PL_OUTPUT_DIRECT = 1, /* in place: an existing device or pipe, or anything under /dev, /proc */
    PL_OUTPUT_FOLDER = 2  /* an existing folder */
};
/* The kind of path; target (len bytes) receives the rename target of PL_OUTPUT_ATOMIC. -1 (errno
 * set) when a symbolic link cannot be resolved or target is too short. */
int pl_output_kind(const char *path, char *target, size_t len);

/* Creates the temporary file named by tmpl (ending in XXXXXX) like mkstemp, but with the
 * permissions of an ordinary new file (0666 less the umask) instead of mkstemp's 0600, so the
 * renamed result reads like any other output. Returns the descriptor or -1 (errno set). */
int pl_temp_file(char *tmpl);
/* The same for a folder (0777 less the umask; mkdtemp's is 0700). Returns 0 or -1. */
int pl_temp_dir(char *tmpl);

/* Opens a temporary beside `path`; "-" (standard output) and an existing path that is not a
 * regular file (/dev/null, /dev/full, a pipe) are written directly. */
pl_status pl_atomic_open(pl_atomic_file *f, const char *path, pl_error *err);
/* Flushes, closes and renames into place; PL_E_IO "PATH: write failed: REASON" if any write,
 * the flush, the close or the rename failed (the temporary is then removed). */
pl_status pl_atomic_commit(pl_atomic_file *f, pl_error *err);
/* Closes and removes the temporary. */
void pl_atomic_abort(pl_atomic_file *f);

#endif
