/* Atomic output files (see outfile.h), and the public pl_outfile around them. */
#define _XOPEN_SOURCE 700 /* POSIX 2008 with realpath */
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

int pl_output_kind(const char *path, char *target, size_t len)
{
    struct stat sb;
    if (strncmp(path, "/dev/", 5) == 0 || strncmp(path, "/proc/", 6) == 0) return PL_OUTPUT_DIRECT;
    if (stat(path, &sb) == 0) {
        if (S_ISDIR(sb.st_mode)) return PL_OUTPUT_FOLDER;
        if (!S_ISREG(sb.st_mode)) return PL_OUTPUT_DIRECT;
    }
    if (lstat(path, &sb) == 0 && S_ISLNK(sb.st_mode)) {
        char *real = realpath(path, NULL); /* an existing file (stat succeeded above) */
        if (!real) {
            if (errno != ENOENT) return -1;
            /* a dangling link: its (relative) target is created; keep the link itself */
            if (strlen(path) >= len) return errno = ENAMETOOLONG, -1;
            strcpy(target, path);
            return PL_OUTPUT_ATOMIC;
        }
        size_t n = strlen(real);
        if (n >= len) {
            free(real);
            return errno = ENAMETOOLONG, -1;
        }
        memcpy(target, real, n + 1);
        free(real);
        return PL_OUTPUT_ATOMIC;
    }
    if (strlen(path) >= len) return errno = ENAMETOOLONG, -1;
    strcpy(target, path);
    return PL_OUTPUT_ATOMIC;
}

pl_status pl_atomic_open(pl_atomic_file *f, const char *path, pl_error *err)
{
    memset(f, 0, sizeof *f);
    if (!path || !*path) return pl_fail(err, PL_E_INVALID, "output path is empty (allowed: a file path or -)");
    if (strcmp(path, "-") == 0) {
        f->fp = stdout;
        f->direct = 1;
        strcpy(f->path, "-");
        return PL_OK;
    }
    if (strlen(path) >= sizeof f->path)
        return pl_fail(err, PL_E_INVALID, "output path is too long (allowed: < %zu characters)", sizeof f->path);
    strcpy(f->path, path);
    int kind = pl_output_kind(path, f->target, sizeof f->target);
    if (kind < 0) return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    if (kind == PL_OUTPUT_FOLDER) return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(EISDIR));
    if (kind == PL_OUTPUT_DIRECT) { /* a device or a pipe is not replaced by a rename: written to */
        f->fp = fopen(path, "w");
        if (!f->fp) return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
        f->direct = 1;
        return PL_OK;
    }
    snprintf(f->tmp, sizeof f->tmp, "%s.tmpXXXXXX", f->target);
    int fd = pl_temp_file(f->tmp);
    if (fd < 0)
        return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(errno));
    f->fp = fdopen(fd, "w");
    if (!f->fp) {
        int e = errno;
        close(fd);
        unlink(f->tmp);
        return pl_fail(err, PL_E_IO, "%s: cannot write: %s", path, strerror(e));
    }
    return PL_OK;
}

/* Flushes (and closes unless it is stdout) fp; returns 0 or the errno of the first failure. A
 * write that failed earlier (ferror) is reported with the errno it left, EIO if none. */
static int finish_stream(FILE *fp, int close_it)
{
    int e = 0;
    if (ferror(fp)) e = errno ? errno : EIO;
    errno = 0;
    if (fflush(fp) != 0 && !e) e = errno ? errno : EIO;
    if (ferror(fp) && !e) e = EIO;
    if (close_it) {
        errno = 0;
        if (fclose(fp) != 0 && !e) e = errno ? errno : EIO;
    }
    return e;
}

pl_status pl_atomic_commit(pl_atomic_file *f, pl_error *err)
{
    if (!f->fp) return pl_fail(err, PL_E_IO, "%s: not open", f->path);
    FILE *fp = f->fp;
    f->fp = NULL;
    if (fp == stdout) {
        int e = finish_stream(fp, 0);
        return e ? pl_fail(err, PL_E_IO, "standard output: write failed: %s", strerror(e)) : PL_OK;
    }
    int e = finish_stream(fp, 1);
    if (!e && !f->direct && rename(f->tmp, f->target) != 0) e = errno;
    if (e) {
        if (!f->direct) unlink(f->tmp);
        return pl_fail(err, PL_E_IO, "%s: write failed: %s", f->path, strerror(e));
    }
    return PL_OK;
}

void pl_atomic_abort(pl_atomic_file *f)
{
    if (!f->fp) return;
    if (f->fp != stdout) {
        fclose(f->fp);
        if (!f->direct) unlink(f->tmp);
    }
    f->fp = NULL;
}

/* ---- the public handle -------------------------------------------------------------------- */

struct pl_outfile {
    pl_atomic_file f;
};

pl_status pl_outfile_open(const char *path, pl_outfile **out, pl_error *err)
{
    if (!out) return pl_fail(err, PL_E_INVALID, "pl_outfile_open: out is NULL");
    *out = NULL;
    pl_outfile *f = pl_malloc(sizeof *f);
    if (!f) return pl_fail(err, PL_E_NOMEM, "out of memory opening %s", path ? path : "an output file");
    pl_status st = pl_atomic_open(&f->f, path, err);
    if (st) {
        pl_free(f);
        return st;
    }
    *out = f;
    return PL_OK;
}

FILE *pl_outfile_stream(pl_outfile *f) { return f ? f->f.fp : NULL; }

pl_status pl_outfile_commit(pl_outfile *f, pl_error *err)
{
    if (!f) return pl_fail(err, PL_E_INVALID, "pl_outfile_commit: no file (NULL)");
    pl_status st = pl_atomic_commit(&f->f, err);
    pl_free(f);
    return st;
}

void pl_outfile_abort(pl_outfile *f)
{
    if (!f) return;
    pl_atomic_abort(&f->f);
    pl_free(f);
}
