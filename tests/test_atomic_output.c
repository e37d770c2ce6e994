/* Output files: written to a temporary file in the same folder and renamed
 * into place, so a refused, failed or killed run never leaves a truncated file where a good one
 * stood, and leaves no temporary behind when it fails cleanly. The simulation's streaming CSV
 * is the documented exception: a failed integration keeps its completed rows (a failed write
 * removes the file). */
#define _POSIX_C_SOURCE 200809L
#include "support.h"
#include "outfile.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static const char GOOD[] = "a good file from an earlier run\n";

static void read_text(const char *path, char *buf, size_t len)
{
    buf[0] = '\0';
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    size_t n = fread(buf, 1, len - 1, f);
    buf[n] = '\0';
    fclose(f);
}

/* Runs the CLI under /bin/sh with a shell prefix (ulimit, trap); returns the exit status, or
 * 128 + signal if it was killed. */
static int run_shell(const char *prefix, const char *args, char *err, size_t err_len)
{
    char dir[256], cmd[4096], ep[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(ep, sizeof ep, "%s/err", dir);
    snprintf(cmd, sizeof cmd, "%s exec %s %s >/dev/null 2>%s </dev/null", prefix, PL_CLI, args, ep);
    int rc = system(cmd);
    err[0] = '\0';
    FILE *f = fopen(ep, "rb");
    if (f) {
        size_t n = fread(err, 1, err_len - 1, f);
        err[n] = '\0';
        fclose(f);
    }
    pl_test_rmdir(dir);
    if (WIFEXITED(rc)) return WEXITSTATUS(rc);
    return WIFSIGNALED(rc) ? 128 + WTERMSIG(rc) : -1;
}

static void outfile_abort_and_commit(void **state)
{
    (void)state;
    char dir[256], path[320], buf[256];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/out.csv", dir);
    assert_int_equal(pl_test_write_file(path, GOOD), 0);
    pl_outfile *f = NULL;
    pl_error e = {0};
    assert_int_equal(pl_outfile_open(path, &f, &e), PL_OK);
    fputs("half a fi", pl_outfile_stream(f));
    assert_int_equal(pl_test_count_entries(dir), 2); /* the temporary sits beside the target */
    pl_outfile_abort(f);
    read_text(path, buf, sizeof buf);
    assert_string_equal(buf, GOOD);
    assert_int_equal(pl_test_count_entries(dir), 1);
    /* a commit replaces the file in one step */
    assert_int_equal(pl_outfile_open(path, &f, &e), PL_OK);
    fputs("new\n", pl_outfile_stream(f));
    assert_int_equal(pl_outfile_commit(f, &e), PL_OK);
    read_text(path, buf, sizeof buf);
    assert_string_equal(buf, "new\n");
    assert_int_equal(pl_test_count_entries(dir), 1);
    /* a folder that does not exist: an I/O error naming the path, nothing created */
    char bad[400];
    snprintf(bad, sizeof bad, "%s/missing/out.csv", dir);
    assert_int_equal(pl_outfile_open(bad, &f, &e), PL_E_IO);
    assert_non_null(strstr(e.message, bad));
    pl_test_rmdir(dir);
}

/* Renamed outputs have an ordinary file's permissions (0666 less the umask), not mkstemp's 0600. */
static void outputs_have_ordinary_permissions(void **state)
{
    (void)state;
    char dir[256], path[400], folder[400];
    pl_test_tmpdir(dir, sizeof dir);
    mode_t old = umask(022);
    snprintf(path, sizeof path, "%s/a.csv", dir);
    pl_outfile *f = NULL;
    pl_error e = {0};
    assert_int_equal(pl_outfile_open(path, &f, &e), PL_OK);
    fputs("x\n", pl_outfile_stream(f));
    assert_int_equal(pl_outfile_commit(f, &e), PL_OK);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0644);
    snprintf(folder, sizeof folder, "%s/dXXXXXX", dir);
    assert_int_equal(pl_temp_dir(folder), 0);
    assert_int_equal(stat(folder, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0755);
    umask(077);
    snprintf(path, sizeof path, "%s/b.csv", dir);
    assert_int_equal(pl_outfile_open(path, &f, &e), PL_OK);
    assert_int_equal(pl_outfile_commit(f, &e), PL_OK);
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0600);
    umask(old);
    pl_test_rmdir(dir);
}

/* Through a symbolic link the file it names is replaced, and the link stays. */
static void outfile_symlink(void **state)
{
    (void)state;
    char dir[256], real[320], link[320], buf[256];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(real, sizeof real, "%s/real.csv", dir);
    snprintf(link, sizeof link, "%s/link.csv", dir);
    assert_int_equal(pl_test_write_file(real, GOOD), 0);
    assert_int_equal(symlink("real.csv", link), 0);
    pl_outfile *f = NULL;
    pl_error e = {0};
    assert_int_equal(pl_outfile_open(link, &f, &e), PL_OK);
    fputs("new\n", pl_outfile_stream(f));
    assert_int_equal(pl_outfile_commit(f, &e), PL_OK);
    struct stat st;
    assert_int_equal(lstat(link, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    read_text(real, buf, sizeof buf);
    assert_string_equal(buf, "new\n");
    assert_int_equal(pl_test_count_entries(dir), 2);
    pl_test_rmdir(dir);
}

/* A device is written in place, never replaced by a rename; a full one (/dev/full: ENOSPC at
 * the flush) fails with PL_E_IO naming the file and the reason. */
static void outfile_devices(void **state)
{
    (void)state;
    pl_outfile *f = NULL;
    pl_error e = {0};
    struct stat st;
    assert_int_equal(pl_outfile_open("/dev/null", &f, &e), PL_OK);
    fputs("x\n", pl_outfile_stream(f));
    assert_int_equal(pl_outfile_commit(f, &e), PL_OK);
    assert_int_equal(stat("/dev/null", &st), 0);
    assert_true(S_ISCHR(st.st_mode));
    if (stat("/dev/full", &st) != 0) return;
    assert_int_equal(pl_outfile_open("/dev/full", &f, &e), PL_OK);
    fputs("x\n", pl_outfile_stream(f));
    assert_int_equal(pl_outfile_commit(f, &e), PL_E_IO);
    assert_non_null(strstr(e.message, "/dev/full"));
    assert_non_null(strstr(e.message, strerror(ENOSPC)));
    /* the library's own writers go the same way */
    pl_params p;
    pl_params_default(&p);
    assert_int_equal(pl_config_write("/dev/full", &p, &e), PL_E_IO);
    assert_non_null(strstr(e.message, strerror(ENOSPC)));
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 2);
    pl_export_options eo;
    pl_export_options_default(&eo);
    for (int k = 0; k < 2; k++) {
        eo.format = k ? PL_EXPORT_MAT : PL_EXPORT_JSON;
        assert_int_equal(pl_export(s, &eo, "/dev/full", &e), PL_E_IO);
        assert_non_null(strstr(e.message, "/dev/full"));
        assert_non_null(strstr(e.message, strerror(ENOSPC)));
    }
    pl_system_free(s);
    assert_int_equal(stat("/dev/full", &st), 0);
    assert_true(S_ISCHR(st.st_mode));
    pl_outfile_abort(NULL);
    assert_int_equal(pl_outfile_commit(NULL, &e), PL_E_INVALID);
}

static void export_refused_leaves_nothing(void **state)
{
    (void)state;
    char dir[256], path[320], args[800], out[4096], err[4096], buf[256];
    pl_test_tmpdir(dir, sizeof dir);
    const char *formats[3] = {"json", "mat", "csv"};
    for (int k = 0; k < 3; k++) {
        /* over an existing good file: refused (dense A of 2 x 2401 states above --max-dense 100) */
        snprintf(path, sizeof path, "%s/model.%s", dir, formats[k]);
        if (k < 2) assert_int_equal(pl_test_write_file(path, GOOD), 0);
        snprintf(args, sizeof args, "export --model fem --elements 1200 --format %s --max-dense 100 -o %s",
                 formats[k], path);
        int rc = pl_test_cli(args, out, sizeof out, err, sizeof err);
        assert_int_not_equal(rc, 0);
        assert_non_null(strstr(err, "100")); /* the limit it broke */
        if (k < 2) {
            read_text(path, buf, sizeof buf);
            assert_string_equal(buf, GOOD); /* untouched */
        } else {
            assert_false(pl_test_file_exists(path)); /* no half-written folder */
        }
        assert_int_equal(pl_test_count_entries(dir), k < 2 ? k + 1 : 2); /* no temporary left */
    }
    /* the library call itself */
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 60);
    pl_error e = {0};
    snprintf(path, sizeof path, "%s/lib.json", dir);
    pl_export_options eo = {.format = PL_EXPORT_JSON, .max_dense_states = 10, .second_order_only = 0};
    assert_int_not_equal(pl_export(s, &eo, path, &e), PL_OK);
    assert_false(pl_test_file_exists(path));
    pl_system_free(s);
    assert_int_equal(pl_test_count_entries(dir), 2);
    pl_test_rmdir(dir);
}

static void bode_write_failure_midway(void **state)
{
    (void)state;
    char dir[256], path[320], args[800], err[4096], buf[256];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/bode.csv", dir);
    assert_int_equal(pl_test_write_file(path, GOOD), 0);
    /* 20000 points (about 2 MB of CSV) under a 64-block file size limit: writes fail with
     * EFBIG part way (SIGXFSZ ignored), the commit sees the error and removes the temporary */
    snprintf(args, sizeof args, "bode --model fem --elements 6 --input torque --output tip --points 20000 -o %s",
             path);
    int rc = run_shell("trap '' XFSZ; ulimit -f 64;", args, err, sizeof err);
    assert_int_equal(rc, 2); /* PL_E_IO: a write error */
    assert_non_null(strstr(err, path));
    read_text(path, buf, sizeof buf);
    assert_string_equal(buf, GOOD);
    assert_int_equal(pl_test_count_entries(dir), 1);
    /* killed part way (SIGXFSZ's default action): the good file still stands whole */
    rc = run_shell("ulimit -f 64;", args, err, sizeof err);
    assert_int_equal(rc, 128 + 25); /* SIGXFSZ */
    read_text(path, buf, sizeof buf);
    assert_string_equal(buf, GOOD);
    /* and without a limit the same command replaces it */
    rc = run_shell("", args, err, sizeof err);
    assert_int_equal(rc, 0);
    read_text(path, buf, sizeof buf);
    assert_non_null(strstr(buf, "f_Hz,mag_dB,phase_deg,re,im\n"));
    pl_test_rmdir(dir);
}

static void simulate_failure_keeps_complete_rows(void **state)
{
    (void)state;
    char dir[256], path[320], args[800], out[256], err[4096];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/sim.csv", dir);
    /* h12 at 1.05 times critical (stability case 2): the tip passes 10 L and the run stops */
    snprintf(args, sizeof args, "simulate --model fem --elements 6 --set piezo.h12=8.6e10 --t-end 20 -o %s",
             path);
    int rc = pl_test_cli(args, out, sizeof out, err, sizeof err);
    assert_int_equal(rc, 1);
    const char *at = strstr(err, "t = ");
    assert_non_null(at);
    double t_fail = strtod(at + 4, NULL);
    assert_true(t_fail > 0.0 && t_fail < 20.0);
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    char *text = malloc(64 << 20);
    assert_non_null(text);
    size_t n = fread(text, 1, (64 << 20) - 1, f);
    fclose(f);
    text[n] = '\0';
    assert_true(n > 0 && text[n - 1] == '\n'); /* no half row at the end */
    /* every row after the header is complete: as many fields as the header, increasing
     * times, the last one at or before the failure */
    char *save = NULL, *line = strtok_r(text, "\n", &save);
    assert_non_null(strstr(line, "t_s,"));
    int fields = 1;
    for (char *c = line; *c; c++) fields += *c == ',';
    double prev = -1.0;
    long rows = 0;
    while ((line = strtok_r(NULL, "\n", &save))) {
        int k = 1;
        for (char *c = line; *c; c++) k += *c == ',';
        assert_int_equal(k, fields);
        double t = strtod(line, NULL);
        assert_true(t > prev);
        prev = t;
        rows++;
    }
    assert_true(rows >= 2);
    assert_true(prev <= t_fail + 1e-12);
    free(text);
    pl_test_rmdir(dir);
}

/* A write error while the rows stream (a file size limit: EFBIG): the message names the file
 * and the reason, exit 2, and the partial file is removed. */
static void simulate_write_failure_leaves_nothing(void **state)
{
    (void)state;
    char dir[256], path[320], args[800], err[4096];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/sim.csv", dir);
    /* 2001 rows of about 200 bytes under a 64-block limit */
    snprintf(args, sizeof args, "simulate --modes 2 -o %s", path);
    int rc = run_shell("trap '' XFSZ; ulimit -f 64;", args, err, sizeof err);
    char expect[512];
    snprintf(expect, sizeof expect, "piezolink: %s: write failed: File too large\n", path);
    assert_int_equal(rc, 2);
    assert_string_equal(err, expect);
    assert_false(pl_test_file_exists(path));
    assert_int_equal(pl_test_count_entries(dir), 0);
    /* bode's atomic file: the reason too, and no temporary */
    snprintf(path, sizeof path, "%s/bode.csv", dir);
    snprintf(args, sizeof args, "bode --model fem --elements 6 --input torque --output tip --points 20000 -o %s", path);
    rc = run_shell("trap '' XFSZ; ulimit -f 64;", args, err, sizeof err);
    snprintf(expect, sizeof expect, "piezolink: %s: write failed: File too large\n", path);
    assert_int_equal(rc, 2);
    assert_string_equal(err, expect);
    assert_int_equal(pl_test_count_entries(dir), 0);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(outfile_abort_and_commit),
        cmocka_unit_test(outfile_devices),
        cmocka_unit_test(outfile_symlink),
        cmocka_unit_test(outputs_have_ordinary_permissions),
        cmocka_unit_test(export_refused_leaves_nothing),
        cmocka_unit_test(bode_write_failure_midway),
        cmocka_unit_test(simulate_failure_keeps_complete_rows),
        cmocka_unit_test(simulate_write_failure_leaves_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
