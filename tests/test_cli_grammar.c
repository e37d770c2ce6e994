/* The CLI's one option grammar, command by command: a mistyped, incomplete or misplaced option is
 * one line on stderr naming it (with the nearest option of the command's table), exit 2 and
 * nothing written; options that do not apply to the chosen model are refused the same way; an
 * output extension that names another format is refused; every --help lists every option of its
 * table with its default in one layout; every command has the same default sizes; and write
 * errors (/dev/full, a missing or unwritable folder) name the file and the reason. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char g_tmp[256];
static char g_out[1 << 17], g_err[8192];

/* Runs the CLI in the folder g_tmp (so that anything written would show there). */
static int run(const char *args)
{
    return pl_test_cli_env(g_tmp, "OPENBLAS_NUM_THREADS=1", args, g_out, sizeof g_out, g_err, sizeof g_err);
}

/* Exit 2, nothing on stdout, exactly the line `line` on stderr, nothing written. */
static void assert_refused(const char *args, const char *line)
{
    int rc = run(args);
    char expect[1024];
    snprintf(expect, sizeof expect, "piezolink: %s\n", line);
    if (rc != 2 || strcmp(g_err, expect) != 0)
        print_error("piezolink %s: exit %d\n  stderr: %s  expected: %s", args, rc, g_err, expect);
    assert_int_equal(rc, 2);
    assert_string_equal(g_err, expect);
    assert_string_equal(g_out, "");
    assert_int_equal(pl_test_count_entries(g_tmp), 0);
}

static int setup(void **state)
{
    (void)state;
    pl_test_tmpdir(g_tmp, sizeof g_tmp);
    return g_tmp[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pl_test_rmdir(g_tmp);
    return 0;
}

/* A mistyped option in every command: its name and the nearest option of the table. */
static void mistyped_options(void **state)
{
    (void)state;
    assert_refused("params --jsn", "params: unknown option '--jsn' (did you mean --json?)");
    assert_refused("simulate --dampign-beta 1e-4", "simulate: unknown option '--dampign-beta' (did you mean --damping-beta?)");
    assert_refused("simulate --dampign-beta=1e-4", "simulate: unknown option '--dampign-beta' (did you mean --damping-beta?)");
    assert_refused("modes --cont 3", "modes: unknown option '--cont' (did you mean --count?)");
    assert_refused("eig --h21 1e9", "eig: unknown option '--h21' (did you mean --h12?)");
    assert_refused("bode --input torque --output tip --fmaxx 10", "bode: unknown option '--fmaxx' (did you mean --fmax?)");
    assert_refused("export --formt mat -o x.mat", "export: unknown option '--formt' (did you mean --format?)");
    assert_refused("reproduce --quik", "reproduce: unknown option '--quik' (did you mean --quick?)");
    /* a suggestion only from the command's own table, and only when close */
    assert_refused("params --no-such-option", "params: unknown option '--no-such-option'");
    assert_refused("eig --modle fem", "eig: unknown option '--modle'"); /* eig has no --model */
    assert_refused("modes --modle fem", "modes: unknown option '--modle' (did you mean --model?)");
    /* short options, and a long one typed with one dash */
    assert_refused("simulate -x", "simulate: unknown option '-x'");
    assert_refused("modes -json", "modes: unknown option '-j' (did you mean --json?)");
    /* an abbreviation that fits several options */
    assert_refused("simulate --d 1", "simulate: option '--d' is ambiguous (--dt-out, --damping-alpha, --damping-beta, "
                                      "--damping-zeta, --damping-modes, --damping-loss-factor, --delay, --dry-run)");
    /* a value for a flag, an extra argument, an unknown command */
    assert_refused("simulate --summary=1", "simulate: option '--summary' takes no value");
    assert_refused("eig --json=yes", "eig: option '--json' takes no value");
    assert_refused("modes extra", "modes: unexpected argument 'extra'");
    assert_refused("simulat --t-end 1", "unknown command 'simulat' (did you mean simulate?)");
}

/* An option at the end of the line without its value: named as typed, with its metavariable. */
static void missing_values(void **state)
{
    (void)state;
    assert_refused("params -c", "params: option '-c' needs a value (FILE)");
    assert_refused("params --config", "params: option '--config' needs a value (FILE)");
    assert_refused("simulate --t-end", "simulate: option '--t-end' needs a value (SECONDS)");
    assert_refused("simulate -o", "simulate: option '-o' needs a value (FILE)");
    assert_refused("modes --count", "modes: option '--count' needs a value (K)");
    assert_refused("eig --h12", "eig: option '--h12' needs a value (LIST)");
    assert_refused("bode --input", "bode: option '--input' needs a value (torque|patch:K|tipforce)");
    assert_refused("export --format", "export: option '--format' needs a value (mat|json|csv)");
    assert_refused("reproduce -o", "reproduce: option '-o' needs a value (DIR)");
    /* a malformed value: the key, the value and what is allowed */
    assert_refused("simulate --t-end soon", "--t-end = soon: not a number (allowed: 1e-12 to 1e+09)");
}

/* Options that make no sense for the chosen model, or without their companion, or in a command
 * that does not take them. */
static void model_refusals(void **state)
{
    (void)state;
    assert_refused("simulate --magnetic root", "simulate: option '--magnetic' is not for --model amm (only fem-full)");
    assert_refused("simulate --model fem --magnetic root",
                   "simulate: option '--magnetic' is not for --model fem (only fem-full)");
    assert_refused("modes --model fem --magnetic element", "modes: option '--magnetic' is not for --model fem (only fem-full)");
    assert_refused("bode --model amm --magnetic root --input torque --output tip",
                   "bode: option '--magnetic' is not for --model amm (only fem-full)");
    assert_refused("export --magnetic root --format mat -o x.mat",
                   "export: option '--magnetic' is not for --model amm (only fem-full)");
    assert_refused("simulate --damping-modes 3",
                   "simulate: option '--damping-modes' needs --damping-zeta ZETA or --damping-loss-factor ETA");
    assert_refused("simulate --damping-loss-factor 0.1",
                   "simulate: option '--damping-loss-factor' needs --damping-modes N (or a --damping-zeta list)");
    assert_refused("simulate --damping-zeta 0.01,x", "--damping-zeta = x: not a number (allowed: 0 to 1e+06)");
    assert_refused("simulate --delay", "simulate: option '--delay' needs --sample-time SECONDS");
    assert_refused("simulate --sample-time 0.001", "simulate: option '--sample-time' needs --controller SPEC");
    assert_refused("simulate --method exact --linear --hub-motion cycloid:1,1",
                   "--method exact and --hub-motion: the prescribed motion makes the stiffness time-varying "
                   "(allowed: --method esdirk, bdf or adams)");
    assert_refused("simulate --method exact --linear --model fem-full --torque 0 --controller pd:2,0.5,0.5",
                   "--method exact: a continuous controller on the full FEM is not exact (its electrical modes "
                   "spoil the exponential; allowed: --sample-time, or --model fem)");
    assert_refused("simulate --damping-zeta 0.02",
                   "simulate: option '--damping-zeta' needs --damping-modes N (or a list of ratios Z1,Z2,...)");
    assert_refused("bode --input torque --output tip --damping-modes 2",
                   "bode: option '--damping-modes' needs --damping-zeta ZETA or --damping-loss-factor ETA");
    assert_refused("modes --model fem --modes 4", "modes: option '--modes' is not for --model fem (only amm)");
    assert_refused("simulate --model fem-full --modes 4", "simulate: option '--modes' is not for --model fem-full (only amm)");
    assert_refused("export --elements 4 --format json -o x.json",
                   "export: option '--elements' is not for --model amm (only fem, fem-full)");
    assert_refused("modes --model pde --elements 4", "modes: option '--elements' is not for --model pde (only fem, fem-full)");
    assert_refused("modes --model pde --dry-run", "modes: option '--dry-run' is not for --model pde (only amm, fem, fem-full)");
    assert_refused("bode --model pde --input torque --output tip --damping-beta 1e-4",
                   "bode: option '--damping-beta' is not for --model pde (only amm, fem, fem-full)");
    assert_refused("bode --input torque --output tip --with-mu", "bode: option '--with-mu' is not for --model amm (only pde)");
    assert_refused("simulate --model pde", "--model = pde: the exact PDE is frequency-domain only (allowed: amm, fem, fem-full)");
    assert_refused("export --model pde --format mat -o x.mat",
                   "--model = pde: the exact PDE has no matrices (allowed: amm, fem, fem-full)");
    assert_refused("params --model fem", "params: option '--model' does not apply (the parameters do not depend on a model)");
    assert_refused("eig --magnetic root", "eig: option '--magnetic' does not apply (eig always shows both FEM models, and K "
                                          "does not depend on the modes or the magnetic field)");
    assert_refused("export --json --format json -o x.json", "export: option '--json' does not apply (use --format json)");
    assert_refused("reproduce --elements 4",
                   "reproduce: option '--elements' does not apply (reproduce runs every model of the paper at its own sizes)");
    assert_refused("params --dry-run", "params: unknown option '--dry-run'");
}

/* -o whose extension names another format than the one written. */
static void extension_against_format(void **state)
{
    (void)state;
    assert_refused("export --format mat -o x.json", "export: -o x.json: a .json name for --format mat (allowed: FILE.mat)");
    assert_refused("export --format json -o x.MAT",
                   "export: -o x.MAT: a .mat name for --format json (allowed: FILE.json, or - for stdout)");
    assert_refused("export --format csv -o x.mat",
                   "export: -o x.mat: a .mat name for --format csv (allowed: a folder name without .json or .mat)");
    assert_refused("bode --input torque --output tip -o g.json",
                   "bode: -o g.json: a .json name for the CSV output (allowed: FILE.csv, or --json for JSON)");
    assert_refused("bode --input torque --output tip --json -o g.csv",
                   "bode: -o g.csv: a .csv name for the JSON output of --json (allowed: FILE.json, or no --json for CSV)");
    /* agreeing or other extensions are written */
    char path[400];
    assert_int_equal(run("export --modes 2 --format json -o m.json"), 0);
    assert_int_equal(run("export --modes 2 --format mat -o m.txt"), 0);
    assert_int_equal(run("bode --modes 2 --input torque --output tip --points 3 --json -o g.json"), 0);
    snprintf(path, sizeof path, "%s/m.txt", g_tmp);
    char *mat = pl_test_read_file(path, NULL);
    assert_non_null(mat);
    assert_memory_equal(mat + 124, "\x00\x01" "IM", 4); /* MAT5: version 0x0100, "MI" little-endian */
    free(mat);
    assert_int_equal(pl_test_count_entries(g_tmp), 3);
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -f '%s'/*", g_tmp);
    assert_int_equal(system(cmd), 0);
}

/* The layout of --help: the option rows between "Options:" and the next blank line. Fills
 * names[] with every spelling ("-c", "--config"), metas[] with the metavariable ("" for a
 * flag) and texts[] with the description; returns the number of rows. */
enum { MAXROWS = 64 };
typedef struct help_rows {
    char names[MAXROWS][2][40];
    char metas[MAXROWS][48];
    char texts[MAXROWS][512];
    int n;
} help_rows;

static void parse_help(const char *help, help_rows *h)
{
    memset(h, 0, sizeof *h);
    const char *p = strstr(help, "\nOptions:\n");
    assert_non_null(p);
    p += strlen("\nOptions:\n");
    while (*p && *p != '\n') {
        const char *eol = strchr(p, '\n');
        assert_non_null(eol);
        int len = (int)(eol - p);
        if (len > 28 && !strncmp(p, "                            ", 28)) { /* a continuation */
            assert_true(h->n > 0);
            strncat(h->texts[h->n - 1], " ", sizeof h->texts[0] - strlen(h->texts[h->n - 1]) - 1);
            strncat(h->texts[h->n - 1], p + 28, (size_t)(len - 28));
        } else {
            assert_true(h->n < MAXROWS);
            assert_true(!strncmp(p, "  -", 3) || !strncmp(p, "      --", 8)); /* "  -c, --config" or "      --set" */
            /* a left part of 27 characters or more has the line to itself */
            int split = len >= 28 && p[26] == ' ' && p[27] == ' ';
            char left[200];
            snprintf(left, sizeof left, "%.*s", split ? 28 : len, p);
            char a[64] = "", b[64] = "", m[64] = "";
            if (sscanf(left, " -%63[a-z], %63s %63s", a, b, m) >= 2 && strlen(a) == 1) {
                snprintf(h->names[h->n][0], 40, "-%.38s", a);
                snprintf(h->names[h->n][1], 40, "%.39s", b);
            } else {
                int k = sscanf(left, " %63s %63s", b, m);
                assert_true(k >= 1);
                snprintf(h->names[h->n][0], 40, "%.39s", b);
            }
            snprintf(h->metas[h->n], sizeof h->metas[0], "%.*s", (int)sizeof h->metas[0] - 1, m);
            if (split) snprintf(h->texts[h->n], sizeof h->texts[0], "%.*s", len - 28, p + 28);
            h->n++;
        }
        p = eol + 1;
    }
}

static const char *row_text(const help_rows *h, const char *name)
{
    for (int i = 0; i < h->n; i++)
        if (!strcmp(h->names[i][0], name) || !strcmp(h->names[i][1], name)) return h->texts[i];
    return NULL;
}

/* poles, zeros and bode's grid, range and repeated signals: bad input is one line naming the
 * option, the value and what is allowed, exit 2, nothing written. */
static void frequency_commands_refuse(void **state)
{
    (void)state;
    assert_refused("poles --model pde", "--model = pde: no poles of the PDE here (its natural frequencies: piezolink "
                                        "modes --model pde) (allowed: amm, fem, fem-full)");
    assert_refused("poles --count 0", "--count = 0: out of range (allowed: 1 to 1000000)");
    assert_refused("poles --count 3 --fmax 10",
                   "poles: --count and --fmax: give one of them (a number of modes, or a frequency)");
    assert_refused("poles --fmax -1", "--fmax = -1: out of range (allowed: 0 to 1e+18)");
    assert_refused("poles -o p.mat", "poles: -o p.mat: a .mat name for the CSV output (allowed: FILE.csv or FILE.json)");
    assert_refused("poles --json -o p.csv",
                   "poles: -o p.csv: a .csv name for the JSON output (allowed: FILE.json, or no --json for CSV)");
    assert_refused("poles --damping-zeta 0.1", "poles: option '--damping-zeta' needs --damping-modes N (or a list of ratios Z1,Z2,...)");
    assert_refused("poles --modes 2 --magnetic root", "poles: option '--magnetic' is not for --model amm (only fem-full)");
    assert_refused("poles --cuont 2", "poles: unknown option '--cuont' (did you mean --count?)");
    assert_refused("zeros --output theta", "zeros: --input is required (allowed: torque, patch:K, tipforce)");
    assert_refused("zeros --input torque", "zeros: --output is required (allowed: theta, tip, strain, strain@X, "
                                           "hub_rate, tip_abs, tip_acc, charge:K, voltage:K)");
    assert_refused("zeros --modes 2 --input torque --output nope",
                   "--output 'nope': unknown (allowed: theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, "
                   "charge:K, voltage:K)");
    assert_refused("zeros --modes 2 --input patch:9 --output theta", "--input patch = 9: out of range (allowed: 1 to 4)");
    assert_refused("zeros --modes 2 --input force --output theta",
                   "--input = force: unknown (allowed: torque, patch:K with K = 1..4, tipforce)");
    assert_refused("zeros --model pde --input torque --output theta",
                   "--model = pde: the zeros come from the model's matrices (the PDE's antiresonances: bode --model pde "
                   "--summary) (allowed: amm, fem, fem-full)");
    assert_refused("zeros --modes 2 --input torque --output theta -o z.mat",
                   "zeros: -o z.mat: a .mat name for the CSV output (allowed: FILE.csv or FILE.json)");
    assert_refused("zeros --modes 2 --set patch.1.role=sensor --input patch:1 --output tip",
                   "--input = patch:1: patch 1 is an open-circuit sensor (role = sensor), not an input (allowed: "
                   "torque, tipforce, patch:K of an actuator or both patch)");
    assert_refused("bode --input torque --output tip --grid cubic", "--grid = cubic: unknown (allowed: log, linear, refined)");
    assert_refused("bode --input torque --output tip --grid refined --points 1",
                   "--points = 1: the refined grid needs 2 or more");
    assert_refused("bode --input torque --output tip --fmin 10 --fmax 1", "--fmax = 1: must exceed --fmin = 10");
    assert_refused("bode --input torque --output tip --fmin 0",
                   "--fmin = 0: out of range for the log grid (allowed: 1e-12 to 1e+18, or 0 with --grid linear)");
    assert_refused("bode --modes 2 --input torque --output tip --output nope",
                   "--output 'nope': unknown (allowed: theta, tip, strain, strain@X, hub_rate, tip_abs, tip_acc, "
                   "charge:K, voltage:K)");
    char args[1024] = "bode --input torque --output tip";
    for (int i = 0; i < 17; i++) strcat(args, " --output tip");
    assert_refused(args, "--output = tip: given more than 16 times");
    /* a model too large for the dense zeros: the dimension and the limit */
    assert_refused("zeros --model fem --elements 2000 --input torque --output theta",
                   "zeros: 4001 coordinates refused for the dense eigenproblem (limit 1000): use a smaller model");
}

/* Every option of each command's table is listed (the tables as this test states them), with
 * its default (or "required"), and nothing else; each listed value option asks for its
 * metavariable when the value is missing, each flag is accepted. The shared rows read the same
 * in every command. */
static void help_lists_every_option(void **state)
{
    (void)state;
#define SHARED_MODEL "-c", "--set", "--model", "--modes", "--elements", "--magnetic"
#define DAMPING "--damping-alpha", "--damping-beta", "--damping-zeta", "--damping-modes", "--damping-loss-factor"
#define ROTATION "--stiffening", "--spin-rate"
    static const struct {
        const char *cmd;
        const char *opts[48];
    } tables[] = {
        {"params", {"-c", "--set", "--json", "--help"}},
        {"simulate", {SHARED_MODEL, "--torque", "--hub-motion", "--voltage", "--tipforce", "--t-end", "--dt-out", "--rtol", "--atol",
                      "--rate-scale", "--method", "--rho-inf", "--max-order", "--linear", "--theta0", "--omega0", "--mode-init",
                      "--tip-static", DAMPING, "--stiffening", "--controller", "--reference", "--sample-time", "--delay",
                      "--saturate", "--output", "--field-points", "--summary", "-o", "--json", "--plot",
                      "--dry-run", "--help"}},
        {"modes", {SHARED_MODEL, "--count", "--json", "--plot", ROTATION, "--dry-run", "--help"}},
        {"eig", {"-c", "--set", "--elements", "--h12", "--json", "--plot", "--help"}},
        {"bode", {SHARED_MODEL, "--input", "--output", "--fmin", "--fmax", "--points", "--grid", "--jobs", DAMPING, ROTATION,
                  "--with-mu", "-o", "--json", "--summary", "--plot", "--dry-run", "--help"}},
        {"poles", {SHARED_MODEL, "--count", "--fmax", "--dense", DAMPING, ROTATION, "-o", "--json", "--dry-run", "--help"}},
        {"zeros", {SHARED_MODEL, "--input", "--output", "--fmax", DAMPING, ROTATION, "-o", "--json", "--dry-run", "--help"}},
        {"export", {SHARED_MODEL, "--format", "-o", "--max-dense", "--second-order", "--output", "--modal", "--sample-time",
                    DAMPING, ROTATION,
                    "--dry-run", "--help"}},
        {"reproduce", {"-c", "--set", "-o", "--quick", DAMPING, "--help"}},
    };
    static help_rows h, first;
    char args[300];
    for (size_t t = 0; t < sizeof tables / sizeof *tables; t++) {
        snprintf(args, sizeof args, "%s --help", tables[t].cmd);
        assert_int_equal(run(args), 0);
        assert_string_equal(g_err, "");
        char usage[64];
        snprintf(usage, sizeof usage, "usage: piezolink %s ", tables[t].cmd);
        assert_memory_equal(g_out, usage, strlen(usage));
        assert_non_null(strstr(g_out, "Exit status: 0 ok")); /* the exit codes, in every command */
        parse_help(g_out, &h);
        int expected = 0;
        for (int k = 0; tables[t].opts[k]; k++, expected++) {
            const char *text = row_text(&h, tables[t].opts[k]);
            if (!text) print_error("%s --help does not list %s\n", tables[t].cmd, tables[t].opts[k]);
            assert_non_null(text);
            assert_true(strstr(text, " (default: ") || strstr(text, " (required"));
        }
        assert_int_equal(h.n, expected);
        for (int i = 0; i < h.n; i++) {
            const char *name = h.names[i][1][0] ? h.names[i][1] : h.names[i][0];
            if (!strcmp(name, "--help")) continue;
            if (h.metas[i][0]) { /* the value is missing: the option and its metavariable */
                snprintf(args, sizeof args, "%s %s", tables[t].cmd, name);
                char line[300];
                snprintf(line, sizeof line, "%s: option '%s' needs a value (%s)", tables[t].cmd, name, h.metas[i]);
                assert_refused(args, line);
            } else { /* a flag: accepted before --help */
                snprintf(args, sizeof args, "%s %s --help", tables[t].cmd, name);
                assert_int_equal(run(args), 0);
                assert_memory_equal(g_out, usage, strlen(usage));
            }
        }
        /* the shared options read the same everywhere */
        if (t == 0) first = h;
        assert_string_equal(row_text(&h, "--set"), row_text(&first, "--set"));
        assert_string_equal(row_text(&h, "--config"), row_text(&first, "--config"));
    }
    /* the documented default sizes and the value grammar of simulate */
    assert_non_null(strstr(row_text(&h, "-o"), "(default: report)")); /* the last command parsed: reproduce */
    assert_int_equal(run("simulate --help"), 0);
    parse_help(g_out, &h);
    assert_string_equal(row_text(&h, "--modes"), "assumed modes of the AMM, 1 to 100 (default: 10; amm only)");
    assert_non_null(strstr(row_text(&h, "--elements"), "(default: 16; fem, fem-full only)"));
    assert_string_equal(row_text(&h, "--t-end"), "end time, from t = 0 (default: 2 s)");
    assert_non_null(strstr(row_text(&h, "--torque"), "(default: pulse:0.1,0.1; unit: N m)"));
    assert_non_null(strstr(g_out, "earlier versions of simulate used 4 modes and 8 elements"));
    assert_non_null(strstr(g_out, "SPEC: 0 | pulse:AMP,DURATION | step:AMP[,T0]"));
    assert_non_null(strstr(g_out, "Output: CSV t_s,theta_rad,omega_rad_s,tip_m,"));
}

/* The same default model and sizes in every model command: AMM 10 modes, FEM 16 elements. */
static void default_sizes(void **state)
{
    (void)state;
    static const char *const cmds[] = {"simulate", "modes", "bode --input torque --output tip",
                                       "export --format json -o x.json"};
    char args[300];
    for (size_t i = 0; i < sizeof cmds / sizeof *cmds; i++) {
        snprintf(args, sizeof args, "%s --dry-run", cmds[i]);
        assert_int_equal(run(args), 0);
        assert_memory_equal(g_out, "model amm, N = 10 modes, ndof 11,", 33);
        snprintf(args, sizeof args, "%s --model fem --dry-run", cmds[i]);
        assert_int_equal(run(args), 0);
        assert_memory_equal(g_out, "model fem, N = 16 elements, ndof 33,", 36);
        snprintf(args, sizeof args, "%s --model fem-full --dry-run", cmds[i]);
        assert_int_equal(run(args), 0);
        assert_memory_equal(g_out, "model fem-full, N = 16 elements, ndof 50,", 41);
    }
    assert_int_equal(pl_test_count_entries(g_tmp), 0); /* --dry-run writes nothing */
}

/* Runs the CLI with stdout going to `out` (a shell redirection target); stderr into g_err.
 * Returns the exit status. */
static int run_redirected(const char *args, const char *out)
{
    char cmd[2048], ep[400];
    snprintf(ep, sizeof ep, "%s/.err", g_tmp);
    snprintf(cmd, sizeof cmd, "cd '%s' && OPENBLAS_NUM_THREADS=1 %s %s >%s 2>'%s' </dev/null", g_tmp, PL_CLI, args, out, ep);
    int rc = system(cmd);
    g_err[0] = '\0';
    FILE *f = fopen(ep, "rb");
    if (f) {
        size_t n = fread(g_err, 1, sizeof g_err - 1, f);
        g_err[n] = '\0';
        fclose(f);
    }
    unlink(ep);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static void assert_dev_full_intact(void)
{
    struct stat st;
    assert_int_equal(stat("/dev/full", &st), 0);
    assert_true(S_ISCHR(st.st_mode)); /* written to, never renamed over */
}

/* /dev/full as standard output and as -o: one line naming it with the reason, exit 2. */
static void dev_full(void **state)
{
    (void)state;
    if (access("/dev/full", W_OK) != 0) {
        fprintf(stderr, "note: no writable /dev/full, test skipped\n");
        return;
    }
    static const char *const to_stdout[] = {
        "params", "params --json", "simulate --t-end 0.01", "simulate --t-end 0.01 --summary", "modes", "eig --json",
        "bode --modes 2 --input torque --output tip --points 5", "bode --modes 2 --input torque --output tip --summary",
        "export --modes 2 --format json -o -", "modes --dry-run", "bode --help", "--help", "--version",
    };
    for (size_t i = 0; i < sizeof to_stdout / sizeof *to_stdout; i++) {
        int rc = run_redirected(to_stdout[i], "/dev/full");
        if (rc != 2) print_error("piezolink %s >/dev/full: exit %d: %s\n", to_stdout[i], rc, g_err);
        assert_int_equal(rc, 2);
        assert_string_equal(g_err, "piezolink: standard output: write failed: No space left on device\n");
    }
    static const char *const to_file[] = {
        "simulate --t-end 0.01 -o /dev/full",
        "bode --modes 2 --input torque --output tip --points 5 -o /dev/full",
        "bode --modes 2 --input torque --output tip --points 5 --json -o /dev/full",
        "export --modes 2 --format json -o /dev/full",
        "export --modes 2 --format mat -o /dev/full",
    };
    for (size_t i = 0; i < sizeof to_file / sizeof *to_file; i++) {
        int rc = run_redirected(to_file[i], "/dev/null");
        if (rc != 2) print_error("piezolink %s: exit %d: %s\n", to_file[i], rc, g_err);
        assert_int_equal(rc, 2);
        assert_string_equal(g_err, "piezolink: /dev/full: write failed: No space left on device\n");
        assert_dev_full_intact();
    }
    /* through a symbolic link: still written in place, the link kept */
    char link[400];
    snprintf(link, sizeof link, "%s/full.csv", g_tmp);
    assert_int_equal(symlink("/dev/full", link), 0);
    assert_int_equal(run_redirected("bode --modes 2 --input torque --output tip --points 5 -o full.csv", "/dev/null"), 2);
    assert_string_equal(g_err, "piezolink: full.csv: write failed: No space left on device\n");
    struct stat st;
    assert_int_equal(lstat(link, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_dev_full_intact();
    unlink(link);
    assert_int_equal(pl_test_count_entries(g_tmp), 0); /* no temporary left */
}

/* A folder that does not exist, a regular file used as a folder, and (when not root) a folder
 * without write permission: the path and the reason, exit 2, nothing created. */
static void unwritable_folders(void **state)
{
    (void)state;
    char file[400];
    snprintf(file, sizeof file, "%s/plain", g_tmp);
    assert_int_equal(pl_test_write_file(file, "x\n"), 0);
    static const char *const cmds[] = {
        "simulate --t-end 0.01 -o %s",
        "bode --modes 2 --input torque --output tip --points 5 -o %s",
        "export --modes 2 --format json -o %s",
        "export --modes 2 --format csv -o %s",
    };
    static const struct { const char *path, *reason; } where[] = {
        {"missing/out.csv", "No such file or directory"},
        {"plain/out.csv", "Not a directory"},
        {"locked/out.csv", "Permission denied"},
    };
    char locked[400];
    snprintf(locked, sizeof locked, "%s/locked", g_tmp);
    assert_int_equal(mkdir(locked, 0500), 0);
    int root = geteuid() == 0;
    for (size_t w = 0; w < sizeof where / sizeof *where; w++) {
        if (w == 2 && root) continue; /* root writes anywhere */
        for (size_t i = 0; i < sizeof cmds / sizeof *cmds; i++) {
            char args[600], path[64];
            snprintf(path, sizeof path, "%s", where[w].path);
            if (!strstr(cmds[i], "simulate") && !strstr(cmds[i], "bode")) path[strlen(path) - 4] = '\0'; /* no .csv */
            snprintf(args, sizeof args, cmds[i], path);
            int rc = run(args);
            /* "piezolink: PATH: cannot write: REASON" (a csv folder: "cannot create the folder") */
            char head[300], tail[300];
            snprintf(head, sizeof head, "piezolink: %s: cannot ", path);
            snprintf(tail, sizeof tail, ": %s\n", where[w].reason);
            size_t n = strlen(g_err), nt = strlen(tail);
            int ok = rc == 2 && !strncmp(g_err, head, strlen(head)) && n > nt && !strcmp(g_err + n - nt, tail);
            if (!ok) print_error("piezolink %s: exit %d: %s", args, rc, g_err);
            assert_true(ok);
            assert_ptr_equal(strchr(g_err, '\n'), g_err + strlen(g_err) - 1);
            assert_int_equal(pl_test_count_entries(locked), 0);
            assert_int_equal(pl_test_count_entries(g_tmp), 2); /* plain and locked */
        }
    }
    chmod(locked, 0700);
    rmdir(locked);
    unlink(file);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(mistyped_options),         cmocka_unit_test(missing_values),
        cmocka_unit_test(model_refusals),           cmocka_unit_test(extension_against_format),
        cmocka_unit_test(help_lists_every_option),
        cmocka_unit_test(frequency_commands_refuse),  cmocka_unit_test(default_sizes),
        cmocka_unit_test(dev_full),                 cmocka_unit_test(unwritable_folders),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
