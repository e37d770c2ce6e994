/* The report's patch study (report_study.c, in `piezolink reproduce --quick`): the static tip
 * deflection under 1 V on one patch against the closed form of a uniform bending moment over the
 * patch span of a beam clamped at the hub, w(L) = (M/EI*) l (L - x_a - l/2) (one constant M/EI*
 * for every position and length), and the natural frequencies against pl_modes of the robot's
 * own reduced FEM (a shorted patch is an electrode only: they do not move). */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The n numbers of the JSON array after `"key": [` (nested arrays flattened) into v. */
static int numbers_after(const char *text, const char *key, double *v, int max)
{
    const char *p = strstr(text, key);
    assert_non_null(p);
    p = strchr(p, '[');
    assert_non_null(p);
    int n = 0, depth = 0;
    for (; *p; p++) {
        if (*p == '[') depth++;
        else if (*p == ']' && --depth == 0) break;
        else if (*p == '-' || (*p >= '0' && *p <= '9')) {
            char *end;
            double x = strtod(p, &end);
            assert_true(n < max);
            v[n++] = x;
            p = end - 1;
        }
    }
    return n;
}

static void patch_study(void **state)
{
    (void)state;
    char dir[256], args[600], out[4096], err[8192];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(args, sizeof args, "reproduce --quick -o %s/r", dir);
    int rc = pl_test_cli(args, out, sizeof out, err, sizeof err);
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    char path[400];
    snprintf(path, sizeof path, "%s/r/patch_tip.png", dir);
    assert_png_size(path, 1000, 700);
    snprintf(path, sizeof path, "%s/r/patch_freq.png", dir);
    assert_png_size(path, 1000, 700);
    snprintf(path, sizeof path, "%s/r/summary.json", dir);
    char *json = pl_test_read_file(path, NULL);
    assert_non_null(json);
    const char *study = strstr(json, "\"patch_study\"");
    assert_non_null(study);
    double len[3], x[18], tip[18], f1[18], f2[18];
    assert_int_equal(numbers_after(study, "\"lengths_m\"", len, 3), 3);
    assert_int_equal(numbers_after(study, "\"start_m\"", x, 18), 18);
    assert_int_equal(numbers_after(study, "\"tip_m\"", tip, 18), 18);
    assert_int_equal(numbers_after(study, "\"f1_hz\"", f1, 18), 18);
    assert_int_equal(numbers_after(study, "\"f2_hz\"", f2, 18), 18);
    const double L = 1.0; /* Table 1 */
    double k = tip[0] / (len[0] * (L - x[0] - len[0] / 2));
    assert_true(k < 0.0);
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 16);
    pl_mode_result m = {0};
    assert_int_equal(pl_modes(s, 3, 0, &m, NULL), PL_OK);
    for (int i = 0; i < 18; i++) {
        double l = len[i / 6];
        assert_rel(tip[i], k * l * (L - x[i] - l / 2), 1e-7);
        assert_rel(f1[i], m.freq_hz[1], 1e-12);
        assert_rel(f2[i], m.freq_hz[2], 1e-12);
    }
    assert_rel(x[17], L - len[2], 1e-15); /* the last patch ends at the tip */
    pl_mode_result_free(&m);
    pl_system_free(s);
    free(json);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(patch_study),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
