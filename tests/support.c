#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

void pl_test_assert_rel(double a, double b, double tol, double floor, const char *what,
                        const char *file, int line)
{
    double scale = fabs(b) > floor ? fabs(b) : floor;
    if (!(fabs(a - b) <= tol * scale)) {
        print_error("%s = %.17g, expected %.17g (rel. error %.3g > %.3g)\n", what, a, b,
                    fabs(a - b) / (scale > 0 ? scale : 1.0), tol);
        _fail(file, line);
    }
}

static void slurp(const char *path, char *buf, size_t len)
{
    if (!buf || len == 0) return;
    buf[0] = '\0';
    FILE *f = fopen(path, "rb");
    if (!f) return;
    size_t n = fread(buf, 1, len - 1, f);
    buf[n] = '\0';
    fclose(f);
}

int pl_test_cli(const char *args, char *out, size_t out_len, char *errbuf, size_t err_len)
{
    char dir[256], cmd[8192], o[300], e[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(o, sizeof o, "%s/out", dir);
    snprintf(e, sizeof e, "%s/err", dir);
    snprintf(cmd, sizeof cmd, "%s %s >%s 2>%s </dev/null", PL_CLI, args, o, e);
    int rc = system(cmd);
    slurp(o, out, out_len);
    slurp(e, errbuf, err_len);
    pl_test_rmdir(dir);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

void pl_test_tmpdir(char *path, size_t len)
{
    const char *base = getenv("TMPDIR");
    snprintf(path, len, "%s/pltestXXXXXX", base && *base ? base : "/tmp");
    if (!mkdtemp(path)) path[0] = '\0';
}

void pl_test_rmdir(const char *path)
{
    if (!path[0]) return;
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", path);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", path);
}

int pl_test_file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

int pl_test_write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f) return -1;
    int bad = fputs(text, f) < 0;
    bad |= fclose(f) != 0;
    return bad ? -1 : 0;
}
