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

/* Opens a temporary beside `path` ("-" means stdout, written directly). */
pl_status pl_outfile_open(pl_outfile *f, const char *path, pl_error *err);
/* Flushes, closes and renames into place; PL_E_IO if any write failed. */
pl_status pl_outfile_commit(pl_outfile *f, pl_error *err);
/* Closes and removes the temporary. */
void pl_outfile_abort(pl_outfile *f);

#endif
