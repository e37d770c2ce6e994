/* The piezolink executable: exit statuses, one-line errors
 * on stderr with nothing on stdout, params --json against Table 1, -c and --set, simulate's
 * --method genalpha and --rho-inf. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define BUF 65536
static char out[BUF], err[BUF];

/* stderr holds exactly one line, naming `what` */
static void assert_one_line(const char *text, const char *what)
{
    size_t n = strlen(text);
    int ok = n > 1 && text[n - 1] == '\n' && strchr(text, '\n') == text + n - 1 &&
             !strncmp(text, "piezolink: ", 11) && (!what || strstr(text, what));
    if (!ok) print_error("stderr is not one line naming '%s':\n%s\n", what ? what : "", text);
    assert_true(ok);
}

/* Exit status 2, one line on stderr naming `what`, nothing on stdout. */
static void assert_usage_error(const char *args, const char *what)
{
    int rc = pl_test_cli(args, out, BUF, err, BUF);
    if (rc != 2) print_error("piezolink %s: exit %d, stderr: %s\n", args, rc, err);
    assert_int_equal(rc, 2);
    assert_string_equal(out, "");
    assert_one_line(err, what);
}

static void version_and_help(void **state)
{
    (void)state;
    char expect[64];
    assert_int_equal(pl_test_cli("--version", out, BUF, err, BUF), 0);
    snprintf(expect, sizeof expect, "piezolink %s\n", pl_version());
    assert_string_equal(out, expect);
    assert_string_equal(err, "");
    assert_int_equal(pl_test_cli("--help", out, BUF, err, BUF), 0);
    assert_non_null(strstr(out, "usage: piezolink COMMAND"));
    assert_non_null(strstr(out, "params"));
    assert_int_equal(pl_test_cli("params --help", out, BUF, err, BUF), 0);
    assert_non_null(strstr(out, "usage: piezolink params"));
    assert_non_null(strstr(out, "--set"));
    assert_string_equal(err, "");
}

static void usage_errors(void **state)
{
    (void)state;
    assert_usage_error("frobnicate", "frobnicate");
    assert_usage_error("params -c /nonexistent/robot.ini", "/nonexistent/robot.ini: cannot read");
    assert_usage_error("params --set beam.length=abc", "--set beam.length=abc: not a number");
    assert_usage_error("params --set beam.thickness=0", "--set beam.thickness=0: zero");
    assert_usage_error("params --set piezo.h12=nan", "--set piezo.h12=nan");
    assert_usage_error("params --set beam.nope=1", "unknown key");

    /* a bad file: FILE:LINE: key = value */
    char dir[256], path[300], args[400], what[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/bad.ini", dir);
    assert_int_equal(pl_test_write_file(path, "[beam]\nlength = 1\nthickness = -0.008\n"), 0);
    snprintf(args, sizeof args, "params -c %s", path);
    snprintf(what, sizeof what, "%s:3: beam.thickness = -0.008: negative", path);
    assert_usage_error(args, what);
    snprintf(args, sizeof args, "params --json -c %s", path);
    assert_usage_error(args, what);
    pl_test_rmdir(dir);

    /* an unknown option: one line too, not the whole help text */
    assert_usage_error("params --no-such-option", "--no-such-option");
}

static double json_num(const cJSON *obj, const char *a, const char *b)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(obj, a);
    if (b) x = cJSON_GetObjectItemCaseSensitive(x, b);
    if (!cJSON_IsNumber(x)) {
        print_error("%s.%s is not a number\n", a, b ? b : "");
        fail();
    }
    return x->valuedouble;
}

static void params_json(void **state)
{
    (void)state;
    assert_int_equal(pl_test_cli("params --json", out, BUF, err, BUF), 0);
    assert_string_equal(err, "");
    cJSON *doc = cJSON_Parse(out);
    assert_non_null(doc);
    const cJSON *d = cJSON_GetObjectItemCaseSensitive(doc, "derived");
    assert_non_null(d);
    /* Table 1: rho_L = (c1 + c2) b rho2 + a b rho1, beta_L = b (c1 + c2) beta22, ... */
    assert_rel(json_num(d, "rho_L", NULL), 0.1, 1e-12);
    assert_rel(json_num(d, "c_L", NULL), 2.24, 1e-12);
    assert_rel(json_num(d, "h_L", NULL), 400.0, 1e-12);
    assert_rel(json_num(d, "beta_L", NULL), 4.8e8, 1e-12);
    assert_rel(json_num(d, "mu_L", NULL), 1.44e-10, 1e-12);
    double crit = json_num(d, "h12_critical", NULL);
    /* 8.1975e10 to 5 digits (the truncation), and the closed form
     * sqrt(c_L beta_L) / (b (c1 - c2) (c1 + c2 + a) / 2) */
    assert_int_equal((long)floor(crit / 1e6), 81975);
    assert_rel(crit, sqrt(2.24 * 4.8e8) / 4e-7, 1e-12);
    assert_int_equal((int)json_num(d, "stability_case", NULL), 1);
    const cJSON *par = cJSON_GetObjectItemCaseSensitive(doc, "parameters");
    assert_true(json_num(par, "beam", "length") == 1.0);
    assert_true(json_num(par, "hub", "inertia") == 0.05);
    assert_true(json_num(par, "piezo", "h12") == 1e9);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(par, "patches")), 4);
    cJSON_Delete(doc);
}

static void set_and_file(void **state)
{
    (void)state;
    static char def[BUF];
    assert_int_equal(pl_test_cli("params", def, BUF, err, BUF), 0);
    assert_string_equal(err, "");
    assert_non_null(strstr(def, "rho_L"));
    assert_int_equal(pl_test_cli("params -c " PL_SOURCE_DIR "/examples/table1.ini", out, BUF, err, BUF), 0);
    assert_string_equal(out, def);
    assert_string_equal(err, "");
    assert_int_equal(pl_test_cli("params --json", def, BUF, err, BUF), 0);
    assert_int_equal(pl_test_cli("params --json --config " PL_SOURCE_DIR "/examples/table1.ini", out, BUF, err, BUF), 0);
    assert_string_equal(out, def);

    /* stability case 2: accepted, with the warning that the open loop diverges */
    assert_int_equal(pl_test_cli("params --set piezo.h12=1e11", out, BUF, err, BUF), 0);
    assert_one_line(err, "warning");
    assert_non_null(strstr(err, "diverges"));
    assert_non_null(strstr(out, "stability_case"));
    assert_int_equal(pl_test_cli("params --json --set piezo.h12=1e11", out, BUF, err, BUF), 0);
    cJSON *doc = cJSON_Parse(out);
    assert_non_null(doc);
    assert_true(json_num(cJSON_GetObjectItemCaseSensitive(doc, "parameters"), "piezo", "h12") == 1e11);
    const cJSON *d = cJSON_GetObjectItemCaseSensitive(doc, "derived");
    assert_int_equal((int)json_num(d, "stability_case", NULL), 2);
    assert_true(json_num(d, "EI_eff", NULL) < 0);
    double crit = json_num(d, "h12_critical", NULL);
    cJSON_Delete(doc);

    /* stability case 3 at the critical coupling: accepted, the motion is trivial */
    char args[200];
    snprintf(args, sizeof args, "params --set piezo.h12=%.17g", crit);
    assert_int_equal(pl_test_cli(args, out, BUF, err, BUF), 0);
    assert_one_line(err, "warning");
    assert_non_null(strstr(err, "case 3"));

    /* repeated --set: each applies, the later wins, and they override -c */
    assert_int_equal(pl_test_cli("params --json -c " PL_SOURCE_DIR "/examples/table1.ini "
                                 "--set beam.length=3 --set payload.mass=0.5 --set beam.length=2",
                                 out, BUF, err, BUF), 0);
    doc = cJSON_Parse(out);
    assert_non_null(doc);
    const cJSON *par = cJSON_GetObjectItemCaseSensitive(doc, "parameters");
    assert_true(json_num(par, "beam", "length") == 2.0);
    assert_true(json_num(par, "payload", "mass") == 0.5);
    d = cJSON_GetObjectItemCaseSensitive(doc, "derived");
    assert_rel(json_num(d, "J_total", NULL), 0.05 + 0.1 * 8.0 / 3.0 + 0.5 * 4.0, 1e-12);
    cJSON_Delete(doc);
}

/* simulate --method genalpha --rho-inf R: bad values are usage errors without an output file;
 * a valid run against esdirk (the peak of the paper's pulse within 1e-3). */
static void simulate_genalpha(void **state)
{
    (void)state;
    char dir[256], args[600], path[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/ga.csv", dir);
    const char *bad[4][2] = {{"--method genalpha --rho-inf 1.5", "--rho-inf = 1.5: out of range (allowed: 0 to 1)"},
                             {"--method genalpha --rho-inf -0.1", "--rho-inf = -0.1: out of range"},
                             {"--method genalpha --rho-inf x", "--rho-inf = x: not a number"},
                             {"--method esdirk --rho-inf 0.5", "--rho-inf: applies to --method genalpha only"}};
    for (int i = 0; i < 4; i++) {
        snprintf(args, sizeof args, "simulate %s --t-end 0.01 -o %s", bad[i][0], path);
        assert_usage_error(args, bad[i][1]);
        assert_false(pl_test_file_exists(path));
    }
    assert_usage_error("simulate --method gen-alpha", "allowed: esdirk, bdf, adams, exact, genalpha");
    double peak[2];
    for (int m = 0; m < 2; m++) {
        snprintf(args, sizeof args, "simulate --method %s --t-end 0.3 --json -o %s", m ? "esdirk" : "genalpha --rho-inf 0",
                 path);
        assert_int_equal(pl_test_cli(args, out, BUF, err, BUF), 0);
        assert_true(pl_test_file_exists(path));
        cJSON *doc = cJSON_Parse(out);
        assert_non_null(doc);
        peak[m] = json_num(doc, "peak_tip_m", NULL);
        cJSON_Delete(doc);
    }
    assert_rel(peak[0], peak[1], 1e-3);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(version_and_help),
        cmocka_unit_test(usage_errors),
        cmocka_unit_test(params_json),
        cmocka_unit_test(set_and_file),
        cmocka_unit_test(simulate_genalpha),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
