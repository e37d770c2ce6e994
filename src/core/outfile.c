/* Atomic output files (see outfile.h). */
#define _POSIX_C_SOURCE 200809L
#include "outfile.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

pl_status pl_outfile_open(pl_outfile *f, const char *path, pl_error *err)
{
    memset(f, 0, sizeof *f);
    if (!path || !*path) return pl_fail(err, PL_E_INVALID, "output path is empty (allowed: a file path or -)");
    if (strcmp(path, "-") == 0) {
        f->fp = stdout;
        strcpy(f->path, "-");
        return PL_OK;
    }
    if (strlen(path) >= sizeof f->path)
        return pl_fail(err, PL_E_INVALID, "output path is too long (allowed: < %zu characters)", sizeof f->path);
    strcpy(f->path, path);
    snprintf(f->tmp, sizeof f->tmp, "%s.tmpXXXXXX", path);
    int fd = mkstemp(f->tmp);
    if (fd < 0)
        return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    f->fp = fdopen(fd, "w");
    if (!f->fp) {
        close(fd);
        unlink(f->tmp);
        return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    }
    return PL_OK;
}

pl_status pl_outfile_commit(pl_outfile *f, pl_error *err)
{
    if (!f->fp) return pl_fail(err, PL_E_IO, "%s: not open", f->path);
    if (f->fp == stdout) {
        int bad = fflush(stdout) != 0 || ferror(stdout);
        f->fp = NULL;
        return bad ? pl_fail(err, PL_E_IO, "standard output: write failed") : PL_OK;
    }
    int bad = fflush(f->fp) != 0 || ferror(f->fp);
    bad |= fclose(f->fp) != 0;
    f->fp = NULL;
    if (bad || rename(f->tmp, f->path) != 0) {
        int e = errno;
        unlink(f->tmp);
        return pl_fail(err, PL_E_IO, "%s: write failed: %s", f->path, strerror(e));
    }
    return PL_OK;
}

void pl_outfile_abort(pl_outfile *f)
{
    if (!f->fp) return;
    if (f->fp != stdout) {
        fclose(f->fp);
        unlink(f->tmp);
    }
    f->fp = NULL;
}
