/* `piezolink reproduce`: every file of the report, a well-formed index.html
 * that references only files that exist, valid non-blank PNGs of the requested size, summary.json
 * equal to what the individual commands print, the paper's Tables 2-3 against closed forms, the
 * missing-gnuplot error and the unwritable output folder. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <cjson/cJSON.h>
#include <ctype.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char g_tmp[256], g_dir[400];
static char g_stderr[16384];
static int g_rc;

static char *report_file(const char *name)
{
    static char path[800];
    snprintf(path, sizeof path, "%s/%s", g_dir, name);
    return path;
}

/* Runs the CLI with an environment prefix (e.g. "PATH=/x"), stderr into errbuf. */
static int run_env(const char *env, const char *args, char *errbuf, size_t len)
{
    return pl_test_cli_env(NULL, env, args, NULL, 0, errbuf, len);
}

static int setup(void **state)
{
    (void)state;
    pl_test_tmpdir(g_tmp, sizeof g_tmp);
    snprintf(g_dir, sizeof g_dir, "%s/report", g_tmp);
    char args[600];
    snprintf(args, sizeof args, "reproduce --quick -o '%s'", g_dir);
    g_rc = run_env("OPENBLAS_NUM_THREADS=1", args, g_stderr, sizeof g_stderr);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    pl_test_rmdir(g_tmp);
    return 0;
}

static const char *const figures[] = {"fig4", "fig4_zoom", "fig5", "fig5_zoom", "fig6", "fig7", "fig8",
                                      "fig9", "fig6_control", "fig7_control", "fig8_control", "fig9_control",
                                      "convergence", "stability", "modeshapes", "patch_tip", "patch_freq", "spinup", "slew",
                                      "closed_loop_tip", "closed_loop_theta", "closed_loop_torque", "closed_loop_voltage"};
enum { NFIG = sizeof figures / sizeof figures[0] };

static void every_file_written(void **state)
{
    (void)state;
    if (g_rc != 0) fprintf(stderr, "%s", g_stderr);
    assert_int_equal(g_rc, 0);
    static const char *const files[] = {"index.html", "summary.json", "table1.csv", "tables23.csv",
                                        "fig45_peaks.csv", "frequencies.csv", "parameters.ini"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        struct stat st;
        assert_int_equal(stat(report_file(files[i]), &st), 0);
        assert_true(st.st_size > 0);
    }
    for (int i = 0; i < NFIG; i++) {
        static const char *const ext[] = {".png", ".csv", ".gp"};
        for (int k = 0; k < 3; k++) {
            char name[64];
            snprintf(name, sizeof name, "%s%s", figures[i], ext[k]);
            if (!pl_test_file_exists(report_file(name))) fail_msg("missing %s", name);
        }
    }
    /* No temporaries left behind. */
    DIR *d = opendir(g_dir);
    assert_non_null(d);
    for (struct dirent *e; (e = readdir(d));) assert_null(strstr(e->d_name, ".tmp"));
    closedir(d);
    /* Progress: one line per artefact with its time, then where the report is. */
    int lines = 0;
    for (const char *c = g_stderr; (c = strstr(c, "reproduce: ")); c++) lines++;
    assert_true(lines >= 14);
    assert_non_null(strstr(g_stderr, "fig4.png"));
    assert_non_null(strstr(g_stderr, " s\n"));
    assert_non_null(strstr(g_stderr, "report written to"));
    assert_non_null(strstr(g_stderr, "index.html"));
}

/* ------------------------------------------------------------------------------------------ */
/* index.html                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static int is_void(const char *tag)
{
    static const char *const v[] = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta",
                                    "source", "track", "wbr"};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        if (!strcmp(tag, v[i])) return 1;
    return 0;
}

/* Every non-void element closed, in order. Returns NULL if balanced, else a description. */
static const char *tag_balance(const char *html, char *why, size_t len)
{
    char stack[256][32];
    int depth = 0;
    for (const char *c = html; (c = strchr(c, '<'));) {
        if (!strncmp(c, "<!--", 4)) {
            const char *e = strstr(c, "-->");
            if (!e) return "unterminated comment";
            c = e + 3;
            continue;
        }
        if (c[1] == '!') { /* DOCTYPE */
            c = strchr(c, '>');
            if (!c) return "unterminated doctype";
            continue;
        }
        int closing = c[1] == '/';
        const char *n = c + 1 + closing;
        char tag[32];
        int k = 0;
        while (isalnum((unsigned char)*n) && k < 31) tag[k++] = (char)tolower((unsigned char)*n++);
        tag[k] = '\0';
        if (!k) {
            snprintf(why, len, "stray '<' at offset %ld", (long)(c - html));
            return why;
        }
        const char *end = strchr(n, '>');
        if (!end) return "unterminated tag";
        int self = end[-1] == '/';
        if (!strcmp(tag, "style") && !closing) { /* raw text up to </style> */
            const char *e = strstr(end, "</style>");
            if (!e) return "unterminated style";
            c = e + 8;
            continue;
        }
        if (closing) {
            if (depth == 0 || strcmp(stack[depth - 1], tag)) {
                snprintf(why, len, "</%s> closes <%s> at offset %ld", tag, depth ? stack[depth - 1] : "(none)",
                         (long)(c - html));
                return why;
            }
            depth--;
        } else if (!self && !is_void(tag)) {
            if (depth == 256) return "nesting too deep";
            snprintf(stack[depth++], 32, "%s", tag);
        }
        c = end + 1;
    }
    if (depth) {
        snprintf(why, len, "<%s> never closed", stack[depth - 1]);
        return why;
    }
    return NULL;
}

/* Every src="..." and href="..." that is not an in-page anchor names a file beside the page. */
static int check_references(const char *html, int *images)
{
    int n = 0;
    *images = 0;
    static const char *const attrs[] = {"src=\"", "href=\""};
    for (int a = 0; a < 2; a++)
        for (const char *c = html; (c = strstr(c, attrs[a]));) {
            c += strlen(attrs[a]);
            const char *e = strchr(c, '"');
            assert_non_null(e);
            char ref[256];
            snprintf(ref, sizeof ref, "%.*s", (int)(e - c), c);
            c = e;
            if (ref[0] == '#') continue;
            assert_null(strchr(ref, ':')); /* no URL scheme: nothing from the network */
            assert_null(strchr(ref, '/'));  /* beside the page */
            if (!pl_test_file_exists(report_file(ref))) fail_msg("index.html references missing %s", ref);
            if (a == 0) (*images)++;
            n++;
        }
    return n;
}

static void index_html_well_formed(void **state)
{
    (void)state;
    char *html = pl_test_read_file(report_file("index.html"), NULL);
    assert_non_null(html);
    char why[200];
    const char *bad = tag_balance(html, why, sizeof why);
    if (bad) fail_msg("index.html: %s", bad);
    /* The checker itself catches an unclosed and a crossed tag. */
    assert_non_null(tag_balance("<p><b>x</p>", why, sizeof why));
    assert_non_null(tag_balance("<div><p>x</p>", why, sizeof why));
    assert_null(tag_balance("<p>a<br/><img src=\"x\"></p>", why, sizeof why));
    int images = 0;
    int refs = check_references(html, &images);
    assert_true(refs > 30);
    assert_int_equal(images, NFIG); /* every figure shown */
    assert_null(strstr(html, "http://"));
    assert_null(strstr(html, "https://"));
    assert_non_null(strstr(html, pl_version()));
    assert_non_null(strstr(html, "Table 2"));
    assert_non_null(strstr(html, "Table 3"));
    assert_non_null(strstr(html, "-261.119")); /* the printed slip, explained */
    assert_non_null(strstr(html, "Errata"));
    assert_non_null(strstr(html, "the built-in Table 1 robot"));
    free(html);
}

/* ------------------------------------------------------------------------------------------ */
/* PNGs                                                                                        */
/* ------------------------------------------------------------------------------------------ */

static void pngs_valid_and_not_blank(void **state)
{
    (void)state;
    for (int i = 0; i < NFIG; i++) {
        char name[64];
        snprintf(name, sizeof name, "%s.png", figures[i]);
        int bode = !strncmp(name, "fig", 3) && name[3] >= '6' && name[3] <= '9';
        assert_png_size(report_file(name), 1000, bode ? 800 : 700);
        int colours = pl_test_png_colours(report_file(name));
        if (colours < 0) {
            fprintf(stderr, "note: python3-pil missing: %s checked for signature and size only\n", name);
            continue;
        }
        if (colours <= 8) fail_msg("%s: only %d colours (blank?)", name, colours);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* summary.json against the individual commands                                                */
/* ------------------------------------------------------------------------------------------ */

static cJSON *summary(void)
{
    char *text = pl_test_read_file(report_file("summary.json"), NULL);
    assert_non_null(text);
    cJSON *j = cJSON_Parse(text);
    free(text);
    assert_non_null(j);
    return j;
}

static cJSON *cli_json(const char *args)
{
    static char out[1 << 18];
    char err[4096];
    int rc = pl_test_cli(args, out, sizeof out, err, sizeof err);
    if (rc != 0) fail_msg("piezolink %s: exit %d: %s", args, rc, err);
    cJSON *j = cJSON_Parse(out);
    if (!j) fail_msg("piezolink %s: output is not JSON", args);
    return j;
}

static double num(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsNumber(v)) fail_msg("JSON: no number '%s'", key);
    return v->valuedouble;
}

static void tables_match_eig(void **state)
{
    (void)state;
    cJSON *s = summary();
    cJSON *eig = cli_json("eig --elements 1 --h12 1e9,1e10,1e11,1e12 --json");
    cJSON *cases = cJSON_GetObjectItemCaseSensitive(eig, "cases");
    assert_int_equal(cJSON_GetArraySize(cases), 4);
    for (int t = 0; t < 2; t++) {
        cJSON *tab = cJSON_GetObjectItemCaseSensitive(s, t ? "table3" : "table2");
        assert_int_equal(cJSON_GetArraySize(tab), 4);
        for (int i = 0; i < 4; i++) {
            cJSON *row = cJSON_GetArrayItem(tab, i), *c = cJSON_GetArrayItem(cases, i);
            assert_rel(num(row, "h12"), num(c, "h12"), 0);
            cJSON *m = cJSON_GetObjectItemCaseSensitive(c, t ? "reduced" : "full");
            cJSON *ev = cJSON_GetObjectItemCaseSensitive(m, "eigenvalues");
            int rigid = (int)num(m, "rigid_index");
            cJSON *mine = cJSON_GetObjectItemCaseSensitive(row, "eigenvalues");
            /* the report lists the eigenvalues without the rigid rotation's zero */
            assert_int_equal(cJSON_GetArraySize(mine), cJSON_GetArraySize(ev) - 1);
            for (int k = 0, q = 0; k < cJSON_GetArraySize(ev); k++) {
                if (k == rigid) continue;
                assert_rel(cJSON_GetArrayItem(mine, q)->valuedouble, cJSON_GetArrayItem(ev, k)->valuedouble, 1e-15);
                q++;
            }
        }
    }
    /* Independent references: the printed Table 3 digits and the closed form of the one-element
     * Schur complement, EI* (8 -/+ sqrt 52) with EI* = c_L - h_L^2/beta_L (L = 1 m). */
    cJSON *t3 = cJSON_GetObjectItemCaseSensitive(s, "table3");
    const double printed[3][2] = {{1.7669, 34.0678}, {1.7408, 33.5658}, {-16.631, -0.8625}};
    const double digit[3][2] = {{1e-4, 1e-4}, {1e-4, 1e-4}, {1e-3, 1e-4}};
    for (int i = 0; i < 4; i++) {
        cJSON *ev = cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(t3, i), "eigenvalues");
        double h12 = pow(10.0, 9 + i), hL = 0.5 * h12 * 0.01 * 0.004 * 0.02, ei = 2.24 - hL * hL / 4.8e8;
        double lo = ei * (8 - sqrt(52.0)), hi = ei * (8 + sqrt(52.0));
        double a = fmin(lo, hi), b = fmax(lo, hi);
        assert_rel(cJSON_GetArrayItem(ev, 0)->valuedouble, a, 1e-12);
        assert_rel(cJSON_GetArrayItem(ev, 1)->valuedouble, b, 1e-12);
        if (i < 3)
            for (int k = 0; k < 2; k++)
                assert_true(fabs(cJSON_GetArrayItem(ev, k)->valuedouble - printed[i][k]) <= 0.5 * digit[i][k]);
    }
    /* h12 = 1e12: -5036.29 as printed, and -261.198... where the paper printed -261.119. */
    cJSON *ev = cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(t3, 3), "eigenvalues");
    assert_true(fabs(cJSON_GetArrayItem(ev, 0)->valuedouble + 5036.29) <= 0.005);
    assert_true(fabs(cJSON_GetArrayItem(ev, 1)->valuedouble + 261.1987) <= 5e-5);
    cJSON_Delete(eig);
    cJSON_Delete(s);
}

static void frequencies_match_modes(void **state)
{
    (void)state;
    cJSON *s = summary();
    cJSON *fr = cJSON_GetObjectItemCaseSensitive(s, "frequencies_hz");
    cJSON *models = cJSON_GetObjectItemCaseSensitive(fr, "models");
    assert_true(cJSON_GetArraySize(models) >= 5);
    int checked = 0;
    for (int m = -1; m < cJSON_GetArraySize(models); m++) {
        char args[200];
        cJSON *hz;
        if (m < 0) {
            hz = cJSON_GetObjectItemCaseSensitive(fr, "pde");
            snprintf(args, sizeof args, "modes --model pde --count %d --json", cJSON_GetArraySize(hz));
        } else {
            cJSON *e = cJSON_GetArrayItem(models, m);
            const char *model = cJSON_GetObjectItemCaseSensitive(e, "model")->valuestring;
            hz = cJSON_GetObjectItemCaseSensitive(e, "hz");
            snprintf(args, sizeof args, "modes --model %s --%s %d --count %d --json", model,
                     strcmp(model, "amm") ? "elements" : "modes", (int)num(e, "size"), cJSON_GetArraySize(hz));
        }
        cJSON *j = cli_json(args);
        cJSON *list = cJSON_GetObjectItemCaseSensitive(j, "frequencies");
        assert_int_equal(cJSON_GetArraySize(list), cJSON_GetArraySize(hz));
        for (int k = 0; k < cJSON_GetArraySize(hz); k++)
            assert_rel_floor(cJSON_GetArrayItem(hz, k)->valuedouble, num(cJSON_GetArrayItem(list, k), "freq_hz"), 1e-14,
                             1e-12);
        cJSON_Delete(j);
        checked++;
    }
    assert_true(checked >= 6);
    /* Independent: the AMM and FEM converge to the exact PDE (second frequency, 3.3855 Hz). */
    double pde1 = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(fr, "pde"), 1)->valuedouble;
    assert_rel(pde1, 3.3855125624877, 1e-9);
    cJSON *conv = cJSON_GetObjectItemCaseSensitive(s, "convergence");
    double rate = num(conv, "fem_rate_mode1");
    assert_true(rate > 14.0 && rate < 18.0); /* cubic Hermite: h^4, 16 per halving */
    cJSON_Delete(s);
}

static void peaks_match_simulate(void **state)
{
    (void)state;
    cJSON *s = summary();
    cJSON *sim = cJSON_GetObjectItemCaseSensitive(s, "simulation");
    char opts[300];
    snprintf(opts, sizeof opts, "--torque %s --t-end %.17g --dt-out %.17g --rtol %.17g --atol %.17g",
             cJSON_GetObjectItemCaseSensitive(sim, "torque")->valuestring, num(sim, "t_end"), num(sim, "dt_out"),
             num(sim, "rtol"), num(sim, "atol"));
    int checked = 0;
    for (int f = 0; f < 2; f++) {
        cJSON *list = cJSON_GetObjectItemCaseSensitive(s, f ? "fig5" : "fig4");
        assert_int_equal(cJSON_GetArraySize(list), f ? 6 : 4);
        for (int i = 0; i < cJSON_GetArraySize(list); i++) {
            cJSON *e = cJSON_GetArrayItem(list, i);
            const char *model = cJSON_GetObjectItemCaseSensitive(e, "model")->valuestring;
            char args[1200];
            snprintf(args, sizeof args, "simulate --model %s --%s %d %s --summary --json -o '%s/sim.csv'", model,
                     strcmp(model, "amm") ? "elements" : "modes", (int)num(e, "size"), opts, g_tmp);
            cJSON *j = cli_json(args);
            static const char *const keys[] = {"peak_tip_m", "peak_tip_time_s", "first_extremum_tip_m",
                                               "first_extremum_time_s"};
            for (int k = 0; k < 4; k++) assert_rel(num(e, keys[k]), num(j, keys[k]), 1e-12);
            /* The paper's scenario: the first swing is about 8.7 mm, near t = 0.124 s. */
            double first = fabs(num(e, "first_extremum_tip_m"));
            assert_true(first > 5e-3 && first < 12e-3);
            assert_true(fabs(num(e, "first_extremum_time_s") - 0.124) < 0.01);
            cJSON_Delete(j);
            checked++;
        }
    }
    assert_int_equal(checked, 10);
    cJSON_Delete(s);
}

/* The fast-motion chapter: Kane's spin-up peak as simulate --hub-motion gives it, near the
 * large-deformation references' -0.575 m; the conventional runs stopped by their divergence. */
static void motion_matches_simulate(void **state)
{
    (void)state;
    cJSON *s = summary();
    cJSON *m = cJSON_GetObjectItemCaseSensitive(s, "spinup_peak_tip_m");
    assert_non_null(m);
    char args[1200];
    snprintf(args, sizeof args, "simulate -c " PL_SOURCE_DIR "/examples/kane1987.ini --model fem --elements 10 "
             "--stiffening --hub-motion spinup:6,15 --t-end 20 --dt-out 0.05 --rtol %.17g --summary --json",
             num(m, "rtol"));
    cJSON *j = cli_json(args);
    assert_rel(num(m, "fem"), num(j, "peak_tip_m"), 1e-9);
    assert_rel(num(m, "fem"), -0.575, 0.01);
    assert_rel(num(m, "amm"), num(m, "fem"), 1e-3);
    double div = num(m, "fem_conventional_diverged_at_s");
    assert_true(div > 5.0 && div < 15.0);
    cJSON_Delete(j);
    cJSON_Delete(s);
    char *csv = pl_test_read_file(report_file("motion_peaks.csv"), NULL);
    assert_non_null(csv);
    assert_non_null(strstr(csv, "spinup,\"spinup:6,15\",fem,10,off,diverged,"));
    assert_non_null(strstr(csv, "slew,\"cycloid:25,3\",fem,8,off,diverged,"));
    assert_non_null(strstr(csv, "slew,\"cycloid:25,3\",fem,8,on,ok,"));
    free(csv);
}

/* ------------------------------------------------------------------------------------------ */
/* Failures                                                                                    */
/* ------------------------------------------------------------------------------------------ */

static void missing_gnuplot(void **state)
{
    (void)state;
    char dir[600], env[700], args[700], err[16384];
    snprintf(dir, sizeof dir, "%s/nognuplot", g_tmp);
    snprintf(env, sizeof env, "PATH='%s/emptybin' OPENBLAS_NUM_THREADS=1", g_tmp);
    snprintf(args, sizeof args, "reproduce --quick -o '%s'", dir);
    int rc = run_env(env, args, err, sizeof err);
    assert_int_equal(rc, 1);
    assert_non_null(strstr(err, "gnuplot not found on PATH: install gnuplot-nox (scripts/install-deps)"));
    assert_non_null(strstr(err, "were kept"));
    char path[800];
    for (int i = 0; i < NFIG; i++) {
        snprintf(path, sizeof path, "%s/%s.csv", dir, figures[i]);
        assert_true(pl_test_file_exists(path));
        snprintf(path, sizeof path, "%s/%s.gp", dir, figures[i]);
        assert_true(pl_test_file_exists(path));
        snprintf(path, sizeof path, "%s/%s.png", dir, figures[i]);
        assert_false(pl_test_file_exists(path));
    }
    /* The page is still written, says so, and points at no missing image. */
    snprintf(path, sizeof path, "%s/index.html", dir);
    char *html = pl_test_read_file(path, NULL);
    assert_non_null(html);
    assert_non_null(strstr(html, "Figure not drawn"));
    assert_null(strstr(html, "<img"));
    free(html);
    /* The kept script draws the figure once gnuplot is there. */
    char cmd[1000];
    snprintf(cmd, sizeof cmd, "cd '%s' && gnuplot fig4.gp", dir);
    assert_int_equal(system(cmd), 0);
    snprintf(path, sizeof path, "%s/fig4.png", dir);
    assert_true(pl_test_file_exists(path));
}

static void unwritable_folder(void **state)
{
    (void)state;
    char base[256], file[400], args[800], err[4096];
    pl_test_tmpdir(base, sizeof base);
    /* A folder that cannot be created (its parent is a file). */
    snprintf(file, sizeof file, "%s/plain-file", base);
    assert_int_equal(pl_test_write_file(file, "x"), 0);
    snprintf(args, sizeof args, "reproduce --quick -o '%s/report'", file);
    int rc = run_env("OPENBLAS_NUM_THREADS=1", args, err, sizeof err);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(err, "output folder"));
    assert_non_null(strstr(err, "cannot create it"));
    assert_int_equal(pl_test_count_entries(base), 1); /* nothing created */
    /* An existing folder that cannot be written (procfs refuses new files, also to root). */
    rc = run_env("OPENBLAS_NUM_THREADS=1", "reproduce --quick -o /proc/self", err, sizeof err);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(err, "output folder /proc/self: not writable"));
    /* Without root, a read-only folder is refused and stays empty. */
    if (geteuid() != 0) {
        char ro[400];
        snprintf(ro, sizeof ro, "%s/readonly", base);
        assert_int_equal(mkdir(ro, 0555), 0);
        snprintf(args, sizeof args, "reproduce --quick -o '%s'", ro);
        rc = run_env("OPENBLAS_NUM_THREADS=1", args, err, sizeof err);
        assert_int_equal(rc, 2);
        assert_non_null(strstr(err, "not writable"));
        assert_int_equal(pl_test_count_entries(ro), 0);
        chmod(ro, 0755);
    }
    /* A file where the folder should be. */
    snprintf(args, sizeof args, "reproduce --quick -o '%s'", file);
    rc = run_env("OPENBLAS_NUM_THREADS=1", args, err, sizeof err);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(err, "is not a folder"));
    pl_test_rmdir(base);
}

static void bad_usage(void **state)
{
    (void)state;
    char err[4096];
    assert_int_equal(pl_test_cli("reproduce --modes 4", NULL, 0, err, sizeof err), 2);
    assert_int_equal(pl_test_cli("reproduce extra", NULL, 0, err, sizeof err), 2);
    assert_non_null(strstr(err, "unexpected argument 'extra'"));
    assert_int_equal(pl_test_cli("reproduce --set beam.length=-1 -o /nonexistent/x", NULL, 0, err, sizeof err), 2);
    assert_non_null(strstr(err, "beam.length"));
    assert_int_equal(pl_test_cli("reproduce --help", NULL, 0, err, sizeof err), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_file_written),
        cmocka_unit_test(index_html_well_formed),
        cmocka_unit_test(pngs_valid_and_not_blank),
        cmocka_unit_test(tables_match_eig),
        cmocka_unit_test(frequencies_match_modes),
        cmocka_unit_test(peaks_match_simulate),
        cmocka_unit_test(motion_matches_simulate),
        cmocka_unit_test(missing_gnuplot),
        cmocka_unit_test(unwritable_folder),
        cmocka_unit_test(bad_usage),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
