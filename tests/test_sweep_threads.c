/* piezolink sweep on threads: the output is byte-identical for -j 1, 2 and 3 (a 10 x 10 grid of
 * five frequencies on the reduced FEM with 16 elements; nonlinear simulations with a controller
 * and a failing set; a CSV of sets as JSON Lines). Run under ThreadSanitizer by make check TSAN=1. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Runs `args -j J -o DIR/jJ.EXT` for J = 1, 2, 3 and compares the files byte for byte; returns
 * the number of lines. */
static int same_bytes(const char *args, const char *ext)
{
    char dir[256];
    pl_test_tmpdir(dir, sizeof dir);
    assert_true(dir[0] != '\0');
    char *text[3];
    size_t len[3];
    for (int j = 1; j <= 3; j++) {
        char path[400], cmd[1600], err[4096];
        snprintf(path, sizeof path, "%s/j%d.%s", dir, j, ext);
        snprintf(cmd, sizeof cmd, "%s -j %d -o %s", args, j, path);
        int rc = pl_test_cli(cmd, NULL, 0, err, sizeof err);
        if (rc) print_error("piezolink %s: exit %d: %s\n", cmd, rc, err);
        assert_int_equal(rc, 0);
        text[j - 1] = pl_test_read_file(path, &len[j - 1]);
        assert_non_null(text[j - 1]);
    }
    for (int j = 1; j < 3; j++) {
        if (len[j] != len[0] || memcmp(text[j], text[0], len[0]) != 0)
            print_error("piezolink %s: -j %d differs from -j 1\n", args, j + 1);
        assert_int_equal(len[j], len[0]);
        assert_memory_equal(text[j], text[0], len[0]);
    }
    int lines = 0;
    for (size_t i = 0; i < len[0]; i++) lines += text[0][i] == '\n';
    for (int j = 0; j < 3; j++) free(text[j]);
    pl_test_rmdir(dir);
    return lines;
}

static void grid_of_frequencies(void **state)
{
    (void)state;
    int n = same_bytes("sweep --model fem --elements 16 --vary piezo.h12=1e7:1e9:log:10 "
                       "--vary payload.mass=0:0.1:10 --frequencies 5", "csv");
    assert_int_equal(n, 101);
}

static void simulations_with_a_failing_set(void **state)
{
    (void)state;
    /* the last two sets' patch 1 would overlap patch 2: their rows say so, the others run */
    int n = same_bytes("sweep --model amm --modes 4 --vary patch.1.end=0.1:0.4:4 --simulate --t-end 0.2 "
                       "--controller pd:2,0.5,0 --torque 0", "csv");
    assert_int_equal(n, 5);
}

static void csv_sets_as_json_lines(void **state)
{
    (void)state;
    char dir[256], csv[400], args[800];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(csv, sizeof csv, "%s/sets.csv", dir);
    assert_int_equal(pl_test_write_file(csv, "beam.length,payload.mass\n1,0\n1.1,0.02\n0.9,0.05\n1.2,0.1\n1,0.2\n"), 0);
    snprintf(args, sizeof args, "sweep --from-csv %s --model fem --elements 8 --frequencies 2 --bode torque:theta "
                                "--count 1", csv);
    int n = same_bytes(args, "jsonl");
    assert_int_equal(n, 5);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(grid_of_frequencies),
        cmocka_unit_test(simulations_with_a_failing_set),
        cmocka_unit_test(csv_sets_as_json_lines),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
