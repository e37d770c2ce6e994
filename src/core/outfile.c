/* Atomic output files (see outfile.h). */
#define _POSIX_C_SOURCE 200809L
#include "outfile.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int pl_temp_file(char *tmpl)
{
    char save[4352];
    size_t n = strlen(tmpl);
    if (n >= sizeof save) {
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy(save, tmpl, n + 1);
    for (int attempt = 0; attempt < 100; attempt++) {
        memcpy(tmpl, save, n + 1);
        int fd = mkstemp(tmpl); /* a unique name ... */
        if (fd < 0) break;
        close(fd);
        unlink(tmpl); /* ... recreated exclusively with the umask's permissions */
        fd = open(tmpl, O_WRONLY | O_CREAT | O_EXCL, 0666);
        if (fd >= 0 || errno != EEXIST) return fd;
    }
    return -1;
}

int pl_temp_dir(char *tmpl)
{
    if (!mkdtemp(tmpl)) return -1;
    mode_t mask = 0;
    struct stat st;
    /* the umask is not readable without changing it: take it from a fresh probe file */
    char probe[4200];
    snprintf(probe, sizeof probe, "%s/.permXXXXXX", tmpl);
    int fd = pl_temp_file(probe);
    if (fd >= 0) {
        if (fstat(fd, &st) == 0) mask = (mode_t)(~st.st_mode & 0666);
        close(fd);
        unlink(probe);
    }
    return chmod(tmpl, (mode_t)(0777 & ~mask)) == 0 ? 0 : -1;
}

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
    int fd = pl_temp_file(f->tmp);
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
