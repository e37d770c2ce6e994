#define _POSIX_C_SOURCE 200809L
#include "support.h"
#include "system.h"

#include <dirent.h>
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

pl_system *pl_test_build_at(const pl_params *p, pl_model_kind kind, int size, const char *file, int line)
{
    pl_params defaults;
    if (!p) {
        pl_params_default(&defaults);
        p = &defaults;
    }
    pl_model_options o = {.kind = kind, .size = size, .magnetic = PL_MAGNETIC_ELEMENT};
    pl_system *s = NULL;
    pl_error e = {0};
    pl_status st = pl_system_build(p, &o, &s, &e);
    if (st != PL_OK) print_error("build: %s\n", e.message);
    _assert_int_equal(st, PL_OK, file, line);
    return s;
}

pl_system *pl_test_damped_at(pl_system *s, double beta, double zeta, int n_modes, const char *file, int line)
{
    pl_params p = *pl_system_params(s);
    pl_model_options o = s->opt;
    o.damping = (pl_damping){.beta = beta, .zeta = zeta, .n_modes = n_modes};
    pl_system_free(s);
    pl_system *out = NULL;
    pl_error e = {0};
    pl_status st = pl_system_build(&p, &o, &out, &e);
    if (st != PL_OK) print_error("damped build: %s\n", e.message);
    _assert_int_equal(st, PL_OK, file, line);
    return out;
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

int pl_test_cli_env(const char *dir, const char *env, const char *args, char *out, size_t out_len, char *errbuf,
                    size_t err_len)
{
    char tmp[256], cmd[8192], o[300], e[300], cd[700] = "", envcmd[1200] = "";
    pl_test_tmpdir(tmp, sizeof tmp);
    if (!tmp[0]) { /* no capture directory: report it, never write to /out and /err */
        snprintf(errbuf ? errbuf : o, errbuf ? err_len : sizeof o, "test support: mkdtemp failed");
        if (out && out_len) out[0] = '\0';
        return -1;
    }
    snprintf(o, sizeof o, "%s/out", tmp);
    snprintf(e, sizeof e, "%s/err", tmp);
    if (dir) snprintf(cd, sizeof cd, "cd '%s' && ", dir);
    if (env && *env) snprintf(envcmd, sizeof envcmd, "/usr/bin/env %s ", env);
    snprintf(cmd, sizeof cmd, "%s%s%s %s >'%s' 2>'%s' </dev/null", cd, envcmd, PL_CLI, args, o, e);
    int rc = system(cmd);
    slurp(o, out, out_len);
    slurp(e, errbuf, err_len);
    pl_test_rmdir(tmp);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

int pl_test_cli(const char *args, char *out, size_t out_len, char *errbuf, size_t err_len)
{
    return pl_test_cli_env(NULL, NULL, args, out, out_len, errbuf, err_len);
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

char *pl_test_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) buf[n] = '\0';
    if (len) *len = (size_t)n;
    return buf;
}

int pl_test_count_entries(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return -1;
    int n = 0;
    for (struct dirent *e; (e = readdir(d));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) n++;
    closedir(d);
    return n;
}

/* The cmocka checks report the caller's file and line. The width and height are the IHDR's
 * big-endian bytes 16-23. */
void pl_test_assert_cli_refused(const char *args, const char *want, const char *const *files, const char *file,
                                int line)
{
    char err[8192];
    int rc = pl_test_cli(args, NULL, 0, err, sizeof err), lines = 0;
    for (const char *c = err; *c; c++) lines += *c == '\n';
    if (rc != 2 || !strstr(err, want) || lines != 1)
        print_error("piezolink %s\n  exit %d, stderr: %s  want: %s\n", args, rc, err, want);
    _assert_int_equal(rc, 2, file, line);
    _assert_true(strstr(err, want) != NULL, "stderr holds the message", file, line);
    _assert_int_equal(lines, 1, file, line);
    for (int i = 0; files && files[i]; i++) {
        if (pl_test_file_exists(files[i])) print_error("left behind: %s\n", files[i]);
        _assert_true(!pl_test_file_exists(files[i]), "no file left", file, line);
    }
}

void pl_test_assert_png_size(const char *path, unsigned w, unsigned h, const char *file, int line)
{
    size_t n = 0;
    unsigned char *b = (unsigned char *)pl_test_read_file(path, &n);
    _assert_true(cast_ptr_to_largest_integral_type(b), "b", file, line);
    _assert_true(n > 33, "n > 33", file, line);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    _assert_memory_equal(b, sig, 8, file, line);
    _assert_memory_equal(b + 12, "IHDR", 4, file, line);
    unsigned pw = (unsigned)b[16] << 24 | (unsigned)b[17] << 16 | (unsigned)b[18] << 8 | b[19];
    unsigned ph = (unsigned)b[20] << 24 | (unsigned)b[21] << 16 | (unsigned)b[22] << 8 | b[23];
    free(b);
    _assert_int_equal(pw, w, file, line);
    _assert_int_equal(ph, h, file, line);
}

int pl_test_png_colours(const char *path)
{
    char cmd[1200], out[64] = "";
    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 -c \"import sys\ntry:\n from PIL import Image\nexcept ImportError:\n print(-1); sys.exit()\n"
             "print(len(Image.open(sys.argv[1]).convert('RGB').getcolors(1 << 24)))\" '%s' 2>/dev/null",
             path);
    FILE *p = popen(cmd, "r");
    if (!p) return -1;
    if (!fgets(out, sizeof out, p)) out[0] = '\0';
    pclose(p);
    return out[0] ? atoi(out) : -1;
}

double pl_test_rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return ((*s >> 8) & 0xffff) / 32768.0 - 1.0;
}

void pl_test_fill_sym_band(struct pl_band *a, double *dense, double shift, unsigned *seed)
{
    int n = a->n, k = a->k;
    memset(dense, 0, sizeof(double) * (size_t)n * (size_t)n);
    for (int j = 0; j < n; j++)
        for (int i = j; i <= j + k && i < n; i++) {
            double v = pl_test_rnd(seed) + (i == j ? shift : 0.0);
            PL_BAND_AT(a, i, j) = v;
            dense[(size_t)i + (size_t)n * (size_t)j] = dense[(size_t)j + (size_t)n * (size_t)i] = v;
        }
}
