/* Determinism: the same inputs on the same build give bit-identical CSV and
 * JSON. The CLI runs a simulation and a Bode sweep twice each (ctest sets
 * OPENBLAS_NUM_THREADS=1) and the outputs are compared byte for byte; the only field allowed
 * to differ is the wall-clock time "wall_s" of simulate --json. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BIG (4 << 20)

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    char *buf = malloc(BIG);
    assert_non_null(buf);
    *len = fread(buf, 1, BIG - 1, f);
    buf[*len] = '\0';
    fclose(f);
    assert_true(*len < BIG - 1); /* the whole file */
    return buf;
}

/* Removes the line holding "key" (wall-clock times) in place. */
static void drop_line(char *text, const char *key)
{
    char *at = strstr(text, key);
    if (!at) return;
    char *start = at;
    while (start > text && start[-1] != '\n') start--;
    char *end = strchr(at, '\n');
    end = end ? end + 1 : at + strlen(at);
    memmove(start, end, strlen(end) + 1);
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n;
}

/* Runs `args` twice, each writing to DIR/runK.EXT (the string "OUT" in args is replaced by the
 * path; without "OUT" stdout is compared), and compares the outputs byte for byte. Returns the
 * number of lines. */
static int twice(const char *args, const char *ext, const char *volatile_key)
{
    char dir[256];
    pl_test_tmpdir(dir, sizeof dir);
    assert_true(dir[0] != '\0');
    char *text[2];
    size_t len[2];
    for (int k = 0; k < 2; k++) {
        char path[400], cmd[1200], err[4096];
        snprintf(path, sizeof path, "%s/run%d.%s", dir, k, ext);
        const char *o = strstr(args, "OUT");
        if (o) {
            snprintf(cmd, sizeof cmd, "%.*s%s%s", (int)(o - args), args, path, o + 3);
            int rc = pl_test_cli(cmd, NULL, 0, err, sizeof err);
            if (rc) print_error("piezolink %s: exit %d: %s\n", cmd, rc, err);
            assert_int_equal(rc, 0);
            text[k] = slurp(path, &len[k]);
        } else {
            text[k] = malloc(BIG);
            assert_non_null(text[k]);
            int rc = pl_test_cli(args, text[k], BIG, err, sizeof err);
            if (rc) print_error("piezolink %s: exit %d: %s\n", args, rc, err);
            assert_int_equal(rc, 0);
            len[k] = strlen(text[k]);
        }
        if (volatile_key) drop_line(text[k], volatile_key), len[k] = strlen(text[k]);
    }
    assert_true(len[0] > 100); /* a real output, not an empty file */
    if (len[0] != len[1] || memcmp(text[0], text[1], len[0]) != 0) {
        size_t i = 0;
        while (i < len[0] && i < len[1] && text[0][i] == text[1][i]) i++;
        print_error("piezolink %s: runs differ at byte %zu of %zu/%zu\n", args, i, len[0], len[1]);
    }
    assert_int_equal(len[0], len[1]);
    assert_memory_equal(text[0], text[1], len[0]);
    int lines = count_lines(text[0]);
    free(text[0]);
    free(text[1]);
    pl_test_rmdir(dir);
    return lines;
}

static void simulate_csv_twice(void **state)
{
    (void)state;
    /* nonlinear FEM with a torque pulse and a voltage on patch 2: 0.3 s at 1 ms, header + 301 rows */
    int lines = twice("simulate --model fem --elements 6 --torque pulse:0.1,0.1 --voltage 2=sine:50,5 "
                      "--t-end 0.3 --field-points 5 -o OUT", "csv", NULL);
    assert_int_equal(lines, 302);
    lines = twice("simulate --model amm --modes 4 --t-end 0.3 -o OUT", "csv", NULL);
    assert_int_equal(lines, 302);
    /* the full FEM (electrical coordinates) through standard output */
    lines = twice("simulate --model fem-full --elements 4 --t-end 0.1 --dt-out 0.01", "csv", NULL);
    assert_int_equal(lines, 12);
}

static void simulate_json_twice(void **state)
{
    (void)state;
    twice("simulate --model fem --elements 6 --t-end 0.3 --json", "json", "\"wall_s\"");
}

static void bode_twice(void **state)
{
    (void)state;
    int lines = twice("bode --model fem --elements 8 --input torque --output tip --points 300 -o OUT", "csv",
                      NULL);
    assert_int_equal(lines, 301);
    twice("bode --model fem-full --elements 6 --input patch:1 --output strain --points 200 "
          "--damping-beta 1e-4 --json", "json", NULL);
    twice("bode --model amm --modes 6 --input tipforce --output theta --points 200 -o OUT", "csv", NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(simulate_csv_twice),
        cmocka_unit_test(simulate_json_twice),
        cmocka_unit_test(bode_twice),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
