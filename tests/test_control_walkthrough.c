/* docs/control.md's "From export to a simulated LQG design in five commands": the five lines of
 * its code block, read from the page and run as written in a fresh folder; every file appears,
 * the LQG loop ends the slew at 1 rad with the vibration gone. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HEADING "## From export to a simulated LQG design in five commands"

/* The lines of the first ```sh block after the heading (at most max, each malloc'd). */
static int commands(char **cmd, int max)
{
    char *doc = pl_test_read_file(PL_SOURCE_DIR "/docs/control.md", NULL);
    assert_non_null(doc);
    char *h = strstr(doc, HEADING);
    assert_non_null(h);
    char *block = strstr(h, "```sh\n");
    assert_non_null(block);
    block += 6;
    char *end = strstr(block, "```");
    assert_non_null(end);
    *end = '\0';
    int n = 0;
    for (char *save = NULL, *line = strtok_r(block, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        assert_int_equal(strncmp(line, "piezolink ", 10), 0);
        assert_true(n < max);
        cmd[n++] = strdup(line + 10);
    }
    free(doc);
    return n;
}

static void five_commands_run_as_documented(void **state)
{
    (void)state;
    char *cmd[8];
    int n = commands(cmd, 8);
    assert_int_equal(n, 5);
    char dir[256], err[8192], out[65536];
    pl_test_tmpdir(dir, sizeof dir);
    for (int i = 0; i < n; i++) {
        int rc = pl_test_cli_env(dir, "OPENBLAS_NUM_THREADS=1", cmd[i], out, sizeof out, err, sizeof err);
        if (rc) fail_msg("step %d (%s): exit %d: %s", i + 1, cmd[i], rc, err);
    }
    static const char *const files[] = {"model.mat", "K.mat", "L.mat", "C.mat", "run.csv"};
    for (int i = 0; i < 5; i++) {
        char path[600];
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        if (!pl_test_file_exists(path)) fail_msg("step %d wrote no %s", i + 1, files[i]);
    }
    /* the closed loop: theta near 1 rad at the end (the page says within 0.004), the tip at rest */
    char path[600];
    snprintf(path, sizeof path, "%s/run.csv", dir);
    char *rows = pl_test_read_file(path, NULL);
    assert_non_null(rows);
    assert_int_equal(strncmp(rows, "t_s,theta_rad,omega_rad_s,tip_m,", 32), 0);
    double t = 0, theta = 0, tip_late = 0;
    for (char *save = NULL, *line = strtok_r(strchr(rows, '\n'), "\n", &save); line;
         line = strtok_r(NULL, "\n", &save)) {
        char *p = line;
        t = strtod(p, &p);
        theta = strtod(p + 1, &p);
        strtod(p + 1, &p); /* omega */
        double tip = strtod(p + 1, &p);
        if (t >= 5.0 && fabs(tip) > tip_late) tip_late = fabs(tip);
    }
    assert_rel(t, 6.0, 1e-12);
    assert_true(fabs(theta - 1.0) < 4e-3);
    assert_true(fabs(theta - 1.0) > 1e-4); /* the slow regulator the page describes */
    assert_true(tip_late < 2e-4);
    free(rows);
    for (int i = 0; i < n; i++) free(cmd[i]);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(five_commands_run_as_documented)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
