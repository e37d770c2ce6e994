/* piezolink sweep: the sets of a grid (order, exact ends, log spacing) and of a CSV, patch keys,
 * the metrics against independent references (the exact PDE's frequencies, the simulate and
 * modes commands on the same parameters), failing sets, the formats, Ctrl-C, and bad input:
 * one line naming the key, the value and what is allowed, exit 2, no output file. */
#define _GNU_SOURCE /* M_PI, usleep */
#include "support.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#define BIG (1 << 20)

static char out[BIG], err[8192];

static int run(const char *args)
{
    out[0] = err[0] = '\0';
    return pl_test_cli(args, out, sizeof out, err, sizeof err);
}

/* Field `col` (0-based) of CSV line `line` (0 = header) of text, into buf. */
static const char *field(const char *text, int line, int col, char *buf, size_t len)
{
    const char *p = text;
    for (int l = 0; l < line && p; l++) {
        p = strchr(p, '\n');
        if (p) p++;
    }
    assert_non_null(p);
    for (int c = 0; c < col; c++) {
        p = strpbrk(p, ",\n");
        assert_true(p && *p == ',');
        p++;
    }
    size_t n = strcspn(p, ",\n");
    assert_true(n < len);
    memcpy(buf, p, n);
    buf[n] = '\0';
    return buf;
}

static double num(const char *text, int line, int col)
{
    char b[64];
    return atof(field(text, line, col, b, sizeof b));
}

static int lines(const char *s)
{
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n;
}

/* The grid: first --vary slowest, both ends exact, log spacing 10^(a + (b - a) i/(n - 1)). */
static void grid_order_and_values(void **state)
{
    (void)state;
    int rc = run("sweep --model pde --vary piezo.h12=1e7:1e9:log:3 --vary payload.mass=0:0.1:3 --frequencies 1 -j 2");
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    assert_int_equal(lines(out), 10);
    char b[64];
    assert_string_equal(field(out, 0, 0, b, sizeof b), "set");
    assert_string_equal(field(out, 0, 1, b, sizeof b), "piezo.h12");
    assert_string_equal(field(out, 0, 3, b, sizeof b), "f1_hz");
    double h[3] = {1e7, 1e8, 1e9}, m[3] = {0.0, 0.05, 0.1};
    for (int i = 0; i < 9; i++) {
        assert_int_equal((int)num(out, i + 1, 0), i + 1);
        assert_rel(num(out, i + 1, 1), h[i / 3], 1e-15);
        assert_rel_floor(num(out, i + 1, 2), m[i % 3], 1e-15, 1e-300);
        assert_string_equal(field(out, i + 1, 4, b, sizeof b), "ok");
    }
    assert_string_equal(field(out, 1, 1, b, sizeof b), "10000000");
    assert_string_equal(field(out, 9, 2, b, sizeof b), "0.1"); /* the end exact, shortest digits */
}

/* --frequencies on the FEM against the exact PDE (pl_pde_frequencies) of the same parameters. */
static void frequencies_against_pde(void **state)
{
    (void)state;
    int rc = run("sweep --model fem --elements 32 --vary payload.mass=0:0.2:3 --vary beam.length=1:1.2:2 "
                 "--frequencies 2");
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    assert_int_equal(lines(out), 7);
    for (int i = 0; i < 6; i++) {
        pl_params p;
        pl_params_default(&p);
        p.tip_mass = num(out, i + 1, 1);
        p.length = num(out, i + 1, 2);
        double w[3];
        assert_int_equal(pl_pde_frequencies(&p, 3, w, NULL), PL_OK);
        assert_rel(num(out, i + 1, 3), w[1] / (2 * M_PI), 1e-4);
        assert_rel(num(out, i + 1, 4), w[2] / (2 * M_PI), 1e-3);
    }
}

/* A set is applied as --set applies it: the sweep's row equals the commands' own output. */
static void metrics_equal_commands(void **state)
{
    (void)state;
    int rc = run("sweep --model fem --elements 8 --vary payload.mass=0.02:0.04:2 --simulate --t-end 0.3 "
                 "--torque pulse:0.2,0.05 --frequencies 1 -j 1");
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    char *sweep = strdup(out);
    rc = run("simulate --model fem --elements 8 --set payload.mass=0.04 --t-end 0.3 --torque pulse:0.2,0.05 --json");
    assert_int_equal(rc, 0);
    const char *pk = strstr(out, "\"peak_tip_m\":");
    const char *fe = strstr(out, "\"first_extremum_tip_m\":");
    const char *th = strstr(out, "\"final_theta_rad\":");
    assert_true(pk && fe && th);
    assert_true(num(sweep, 2, 3) == atof(pk + 13));
    assert_true(num(sweep, 2, 5) == atof(fe + 23));
    assert_true(num(sweep, 2, 8) == atof(th + 18));
    rc = run("modes --model fem --elements 8 --set payload.mass=0.04 --count 2 --json");
    assert_int_equal(rc, 0);
    const char *f2 = strstr(out, "\"index\":\t2");
    if (!f2) f2 = strstr(out, "\"index\": 2");
    assert_non_null(f2);
    const char *fh = strstr(f2, "\"freq_hz\":");
    assert_non_null(fh);
    assert_true(fabs(num(sweep, 2, 2) - atof(fh + 10)) <= 1e-12 * atof(fh + 10));
    free(sweep);
}

/* --method exact and genalpha (with --rho-inf) in a sweep: each row's metrics are those of
 * `simulate` with the same method on that set. */
static void methods_equal_simulate(void **state)
{
    (void)state;
    static const char *const m[][2] = {{"--linear --method exact", "--linear --method exact"},
                                       {"--method genalpha --rho-inf 0.5", "--method genalpha --rho-inf 0.5"}};
    for (int k = 0; k < 2; k++) {
        char args[400];
        snprintf(args, sizeof args, "sweep --model fem --elements 8 --vary payload.mass=0.02:0.04:2 --simulate --t-end 0.3 "
                 "--torque pulse:0.2,0.05 %s -j 1", m[k][0]);
        int rc = run(args);
        if (rc) print_error("%s", err);
        assert_int_equal(rc, 0);
        char *sweep = strdup(out);
        snprintf(args, sizeof args, "simulate --model fem --elements 8 --set payload.mass=0.04 --t-end 0.3 "
                 "--torque pulse:0.2,0.05 %s --json", m[k][1]);
        assert_int_equal(run(args), 0);
        const char *pk = strstr(out, "\"peak_tip_m\":"), *th = strstr(out, "\"final_theta_rad\":");
        assert_true(pk && th);
        assert_true(num(sweep, 2, 2) == atof(pk + 13));
        assert_true(num(sweep, 2, 7) == atof(th + 18));
        free(sweep);
    }
    assert_int_equal(run("sweep --model fem --elements 8 --vary payload.mass=0:1:2 --simulate --method genalpha "
                         "--linear --t-end 0.1 -j 1"), 0);
    assert_int_not_equal(run("sweep --model fem --elements 8 --vary payload.mass=0:1:2 --simulate --method exact"), 0);
    assert_non_null(strstr(err, "--method exact: integrates the linearized model only (allowed with --linear)"));
    assert_int_not_equal(run("sweep --model fem --elements 8 --vary payload.mass=0:1:2 --simulate --rho-inf 0.5"), 0);
    assert_non_null(strstr(err, "--rho-inf: applies to --method genalpha only"));
    assert_int_not_equal(run("sweep --model fem --elements 8 --vary payload.mass=0:1:2 --simulate --method rk4"), 0);
    assert_non_null(strstr(err, "--method = rk4: unknown (allowed: esdirk, bdf, adams, exact, genalpha)"));
}

/* Patch keys: start and length move the patch as a whole (the end is start + length), over -c
 * and --set; the bode poles of an undamped model are +-j omega of its modes. */
static void patches_and_bode(void **state)
{
    (void)state;
    int rc = run("sweep --set patches.count=1 --vary patch.1.start=0:0.6:3 --vary patch.1.length=0.1:0.3:2 "
                 "--bode patch:1:tip --count 2 --frequencies 2 --model fem --elements 10");
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    assert_int_equal(lines(out), 7);
    for (int i = 1; i <= 6; i++) {
        char b[64];
        assert_string_equal(field(out, i, 15, b, sizeof b), "ok");
        assert_rel(num(out, i, 6), 2 * M_PI * num(out, i, 3), 1e-9); /* pole1 im = omega_1 */
        assert_rel(num(out, i, 8), 2 * M_PI * num(out, i, 4), 1e-9);
    }
    /* the same patch [0.6, 0.9] through --set end then start, and end, start then length (the same
     * arithmetic as the sweep's: bit for bit) */
    char *sw = strdup(out);
    rc = run("sweep --set patches.count=1 --set patch.1.end=0.9 --set patch.1.start=0.6 --vary payload.mass=0:0:1 "
             "--bode patch.1:tip --count 2 --frequencies 2 --model fem --elements 10");
    assert_int_equal(rc, 0);
    for (int c = 3; c <= 14; c++) /* the end 0.9 against 0.6 + 0.3 */
        assert_rel_floor(num(sw, 6, c), num(out, 1, c - 1), 1e-9, 1e-6);
    rc = run("sweep --set patches.count=1 --set patch.1.end=1 --set patch.1.start=0.6 --set patch.1.length=0.3 "
             "--vary payload.mass=0:0:1 "
             "--bode patch.1:tip --count 2 --frequencies 2 --model fem --elements 10");
    assert_int_equal(rc, 0);
    for (int c = 3; c <= 14; c++) assert_true(num(sw, 6, c) == num(out, 1, c - 1));
    free(sw);
}

/* --bode's input is spelled as bode --input spells it (patch:K, canonical), or patch.K as the
 * sweep keys spell patches: the same rows, byte for byte; another patch gives other rows. */
static void bode_input_spellings(void **state)
{
    (void)state;
    const char *base = "sweep --vary payload.mass=0:0.1:2 --model fem --elements 6 --count 2 -j 1 --bode ";
    char args[400];
    snprintf(args, sizeof args, "%spatch:2:strain", base);
    assert_int_equal(run(args), 0);
    char *canonical = strdup(out);
    snprintf(args, sizeof args, "%spatch.2:strain", base);
    assert_int_equal(run(args), 0);
    assert_string_equal(out, canonical);
    snprintf(args, sizeof args, "%spatch:3:strain", base);
    assert_int_equal(run(args), 0);
    assert_string_not_equal(out, canonical);
    free(canonical);
}

/* A failing set gives its row (status and message) and the sweep goes on; JSON Lines. */
static void failing_set_and_jsonl(void **state)
{
    (void)state;
    char dir[256], csv[400], args[1200];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(csv, sizeof csv, "%s/sets.csv", dir);
    assert_int_equal(pl_test_write_file(csv, "# payload and the first patch's end\npayload.mass, patch.1.end\r\n"
                                             "0.01,0.25\n\n-1,0.25\n0.02,2.5\n0.03,0.2\n"), 0);
    snprintf(args, sizeof args, "sweep --from-csv %s --frequencies 1 -o %s/r.jsonl -j 3", csv, dir);
    int rc = run(args);
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    snprintf(args, sizeof args, "%s/r.jsonl", dir);
    char *t = pl_test_read_file(args, NULL);
    assert_non_null(t);
    assert_int_equal(lines(t), 4);
    assert_non_null(strstr(t, "{\"set\":1,\"payload.mass\":0.01,\"patch.1.end\":0.25,\"f1_hz\":"));
    const char *r2 = strstr(t, "{\"set\":2,\"payload.mass\":-1,\"patch.1.end\":0.25,\"f1_hz\":null,"
                               "\"status\":\"invalid input\",\"message\":\"--set payload.mass=-1:");
    assert_non_null(r2);
    const char *r3 = strstr(t, "{\"set\":3,");
    assert_non_null(r3);
    assert_non_null(strstr(r3, "\"status\":\"invalid input\""));
    assert_non_null(strstr(r3, "2.5"));
    const char *r4 = strstr(t, "{\"set\":4,");
    assert_non_null(r4);
    assert_non_null(strstr(r4, "\"status\":\"ok\""));
    free(t);
    pl_test_rmdir(dir);
}

/* Bad input: one line on stderr naming the option, the key or value, and what is allowed; exit
 * 2; no output file. */
static void bad_input(void **state)
{
    (void)state;
    char dir[256];
    pl_test_tmpdir(dir, sizeof dir);
    static const struct {
        const char *args, *csv, *want;
    } cases[] = {
        {"--vary foo.bar=0:1:3", NULL, "unknown key 'foo.bar' (allowed: hub.inertia"},
        {"--vary piezo.h12=nan:1:3", NULL, "START = 'nan' is not a finite number"},
        {"--vary piezo.h12=1:inf:3", NULL, "STOP = 'inf' is not a finite number"},
        {"--vary piezo.h12=1:2:0", NULL, "COUNT = '0' (allowed: a whole number from 1 to 1000000)"},
        {"--vary piezo.h12=1:2:1e12", NULL, "COUNT = '1e12'"},
        {"--vary piezo.h12=1:2:2.5", NULL, "COUNT = '2.5'"},
        {"--vary piezo.h12=1:2:cubic:4", NULL, "spacing 'cubic' (allowed: lin, log)"},
        {"--vary piezo.h12=0:2:log:4", NULL, "log spacing from 0 to 2 (allowed: START and STOP nonzero, of one sign)"},
        {"--vary piezo.h12=1:2", NULL, "2 ':' fields (allowed: KEY=START:STOP[:lin|log]:COUNT)"},
        {"--vary piezo.h12=1:2:3:4:5", NULL, "too many ':' fields"},
        {"--vary piezo.h12=1:1:1 --vary piezo.h12=2:2:1", NULL, "the key is varied twice"},
        {"--vary piezo.h12=1:2:1", NULL, "COUNT = 1 with START != STOP"},
        {"--vary payload.mass=0:1:100000 --vary beam.length=1:2:100000", NULL, "more than 10000000 sets"},
        {"--vary patch.9.start=0:1:2", NULL, "key 'patch.9.start': no patch 9 (allowed: patch.1 to patch.4"},
        {"--vary patch.33.start=0:1:2", NULL, "unknown key 'patch.33.start'"},
        {"", "", "no header line (allowed: a header line of keys, then one line of numbers per set)"},
        {"", "# only a comment\n\n", "no header line"},
        {"", "payload.mass\n", "no parameter sets after the header"},
        {"", "payload.mass,beam.length\n0.1,1\n0.2\n", ":3: 1 value for 2 keys (allowed: one value per column"},
        {"", "payload.mass,beam.length\n0.1,1,7\n", ":2: 3 values for 2 keys"},
        {"", "payload.mass\nNaN\n", ":2: payload.mass = 'NaN': not a finite number"},
        {"", "payload.mass\n1e999\n", "payload.mass = '1e999': not a finite number"},
        {"", "payload.mass,bogus\n1,2\n", ":1: unknown key 'bogus'"},
        {"", "payload.mass,payload.mass\n1,2\n", "key 'payload.mass' in columns 1 and 2 (allowed: each key once)"},
        {"", "payload.mass,,beam.length\n1,2,3\n", "column 2: unknown key ''"},
        {"--vary payload.mass=0:1:2 --bode torque:voltage", NULL, "output 'voltage' (allowed: theta, tip, strain)"},
        {"--vary payload.mass=0:1:2 --bode patch.7:tip", NULL, "input 'patch.7' (allowed: torque, patch:1 to patch:4"},
        {"--vary payload.mass=0:1:2 --bode patch:7:tip", NULL, "input 'patch:7' (allowed: torque, patch:1 to patch:4"},
        {"--vary payload.mass=0:1:2 --bode patch:0:tip", NULL, "input 'patch:0' (allowed: torque, patch:1 to patch:4"},
        {"--vary payload.mass=0:1:2 --bode patch:1", NULL,
         "--bode = patch:1: no output after the input (allowed: IN:OUT, e.g. patch:1:tip)"},
        {"--vary payload.mass=0:1:2 --bode patch:1:charge:1", NULL, "output 'charge:1' (allowed: theta, tip, strain)"},
        {"--vary payload.mass=0:1:2 --set patch.1.role=sensor --bode patch:1:tip", NULL,
         "patch 1 is an open-circuit sensor (role = sensor), not an input"},
        {"--vary payload.mass=0:1:2 --format xml", NULL, "--format = xml: unknown (allowed: csv, jsonl)"},
        {"--vary payload.mass=0:1:2", NULL, "no analysis (allowed: --frequencies K, --bode IN:OUT, --simulate)"},
        {"--frequencies 2", NULL, "no parameter sets (allowed: --vary KEY=RANGE or --from-csv FILE)"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[1400], csv[400], o[400];
        snprintf(o, sizeof o, "%s/out%zu.csv", dir, i);
        if (cases[i].csv) {
            snprintf(csv, sizeof csv, "%s/in%zu.csv", dir, i);
            assert_int_equal(pl_test_write_file(csv, cases[i].csv), 0);
            snprintf(args, sizeof args, "sweep --from-csv %s --frequencies 1 -o %s", csv, o);
        } else {
            int bare = strstr(cases[i].args, "--bode") || strstr(cases[i].args, "--frequencies") ||
                       strstr(cases[i].want, "no analysis");
            snprintf(args, sizeof args, "sweep %s %s -o %s", cases[i].args, bare ? "" : "--frequencies 1", o);
        }
        const char *files[] = {o, NULL};
        assert_cli_refused(args, cases[i].want, files);
    }
    pl_test_rmdir(dir);
}

/* --plot: a curve per value of the second key, the data beside the figure. */
static void plot_curves(void **state)
{
    (void)state;
    char dir[256], args[1200], path[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(args, sizeof args, "sweep --model pde --vary payload.mass=0:0.1:5 --vary piezo.h12=1e7:1e9:log:3 "
             "--frequencies 2 --plot %s/f.png --plot-metric f2_hz -o %s/rows.csv", dir, dir);
    int rc = run(args);
    if (rc) print_error("%s", err);
    assert_int_equal(rc, 0);
    snprintf(path, sizeof path, "%s/f.png", dir);
    assert_png_size(path, 1000, 700);
    snprintf(path, sizeof path, "%s/f.csv", dir);
    char *t = pl_test_read_file(path, NULL);
    assert_non_null(t);
    assert_int_equal(lines(t), 6); /* a header and the 5 masses; a column per h12 */
    char *rows = NULL;
    snprintf(path, sizeof path, "%s/rows.csv", dir);
    rows = pl_test_read_file(path, NULL);
    assert_non_null(rows);
    /* the last mass at h12 = 1e9 (set 15) is the last point of the third curve */
    assert_true(num(t, 5, 0) == num(rows, 15, 1));
    assert_rel(num(t, 5, 3), num(rows, 15, 4), 1e-11); /* the figure's data: 12 digits */
    free(t);
    free(rows);
    snprintf(args, sizeof args, "sweep --vary payload.mass=0:0.1:5 --frequencies 1 --plot %s/g.png --plot-x beam.length",
             dir);
    assert_int_equal(run(args), 2);
    assert_non_null(strstr(err, "--plot-x = beam.length: not a key of this sweep (allowed: payload.mass)"));
    pl_test_rmdir(dir);
}

/* Ctrl-C: exit 130, the file holds the header and the rows of the sets finished in order. */
static void interrupted(void **state)
{
    (void)state;
    char dir[256], path[400];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/r.csv", dir);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        int fd = open("/dev/null", O_WRONLY);
        dup2(fd, 2);
        execl(PL_CLI, PL_CLI, "sweep", "--model", "amm", "--modes", "4", "--vary", "payload.mass=0:0.1:400",
              "--simulate", "--t-end", "2", "-j", "2", "-o", path, (char *)NULL);
        _exit(127);
    }
    /* wait until the sweep has started (its temporary file exists), then interrupt it */
    for (int k = 0; k < 200; k++) {
        char cmd[600];
        snprintf(cmd, sizeof cmd, "ls %s | grep -q .", dir);
        if (system(cmd) == 0) break;
        usleep(20000);
    }
    usleep(300000);
    kill(pid, SIGINT);
    int status = 0;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 130);
    char *t = pl_test_read_file(path, NULL);
    assert_non_null(t);
    assert_true(strncmp(t, "set,payload.mass,peak_tip_m", 27) == 0);
    int n = lines(t) - 1;
    assert_true(n < 400);
    for (int i = 1; i <= n; i++) assert_int_equal((int)num(t, i, 0), i); /* in order, no gap */
    assert_true(t[strlen(t) - 1] == '\n');
    free(t);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(grid_order_and_values),
        cmocka_unit_test(frequencies_against_pde),
        cmocka_unit_test(metrics_equal_commands),
        cmocka_unit_test(methods_equal_simulate),
        cmocka_unit_test(patches_and_bode),
        cmocka_unit_test(bode_input_spellings),
        cmocka_unit_test(failing_set_and_jsonl),
        cmocka_unit_test(bad_input),
        cmocka_unit_test(plot_curves),
        cmocka_unit_test(interrupted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
