/* Output files written atomically: a temporary file in the same folder, renamed into place on
 * success and removed on failure, so a failed run never leaves a truncated file. */
#ifndef PL_OUTFILE_H
#define PL_OUTFILE_H

#include "internal.h"
#include <stdio.h>

typedef struct pl_outfile {
    FILE *fp;
    char path[4096];
    char tmp[4160];
} pl_outfile;

/* Creates the temporary file named by tmpl (ending in XXXXXX) like mkstemp, but with the
 * permissions of an ordinary new file (0666 less the umask) instead of mkstemp's 0600, so the
 * renamed result reads like any other output. Returns the descriptor or -1 (errno set). */
int pl_temp_file(char *tmpl);
/* The same for a folder (0777 less the umask; mkdtemp's is 0700). Returns 0 or -1. */
int pl_temp_dir(char *tmpl);

/* Opens a temporary beside `path` ("-" means stdout, written directly). */
pl_status pl_outfile_open(pl_outfile *f, const char *path, pl_error *err);
/* Flushes, closes and renames into place; PL_E_IO if any write failed. */
pl_status pl_outfile_commit(pl_outfile *f, pl_error *err);
/* Closes and removes the temporary. */
void pl_outfile_abort(pl_outfile *f);

#endif
