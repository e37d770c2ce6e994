/* The report's closed-loop chapter (`reproduce --quick`): its files and page, closed_loop.csv
 * equal to summary.json, every case rerun through `simulate` with the controller it names and
 * measured again here (settling time, residual tip vibration, peaks), the LQR gain against
 * `design lqr` with the same weights, the closed-loop poles recomputed by dgeev from `export`'s
 * matrices and the controller files, and the physics: strain-rate feedback reduces the residual
 * vibration, every loop is stable and ends at 1 rad. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <cjson/cJSON.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char g_tmp[256], g_dir[400], g_err[16384];
static int g_rc;
static cJSON *g_doc;      /* summary.json */
static const cJSON *g_cl; /* its closed_loop */
static char *g_out;
enum { OUT_LEN = 1 << 22 };

static char *file_in(const char *name)
{
    static char path[800];
    snprintf(path, sizeof path, "%s/%s", g_dir, name);
    return path;
}

static int setup(void **state)
{
    (void)state;
    pl_test_tmpdir(g_tmp, sizeof g_tmp);
    snprintf(g_dir, sizeof g_dir, "%s/report", g_tmp);
    char args[600];
    snprintf(args, sizeof args, "reproduce --quick -o '%s'", g_dir);
    g_rc = pl_test_cli_env(NULL, "OPENBLAS_NUM_THREADS=1", args, NULL, 0, g_err, sizeof g_err);
    char *text = pl_test_read_file(file_in("summary.json"), NULL);
    g_doc = text ? cJSON_Parse(text) : NULL;
    free(text);
    g_cl = cJSON_GetObjectItemCaseSensitive(g_doc, "closed_loop");
    g_out = malloc(OUT_LEN);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    cJSON_Delete(g_doc);
    free(g_out);
    pl_test_rmdir(g_tmp);
    return 0;
}

static double num(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsNumber(v)) return NAN; /* null: not settled or no poles */
    return v->valuedouble;
}

static const cJSON *case_obj(int i)
{
    const cJSON *c = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(g_cl, "cases"), i);
    assert_non_null(c);
    return c;
}

static const char *const keys[4] = {"pd", "pd_strain_rate", "lqr", "lqg"};

static void ran(void)
{
    if (g_rc != 0) fprintf(stderr, "%s", g_err);
    assert_int_equal(g_rc, 0);
    assert_non_null(g_cl);
}

static void chapter_files_and_page(void **state)
{
    (void)state;
    ran();
    static const char *const files[] = {"closed_loop.csv", "closed_loop_lqr.json", "closed_loop_lqg.json"};
    for (int i = 0; i < 3; i++) assert_true(pl_test_file_exists(file_in(files[i])));
    static const char *const figs[] = {"closed_loop_tip", "closed_loop_theta", "closed_loop_torque",
                                       "closed_loop_voltage"};
    char *html = pl_test_read_file(file_in("index.html"), NULL);
    assert_non_null(html);
    assert_non_null(strstr(html, "<h2 id=\"control\">"));
    assert_non_null(strstr(html, "href=\"#control\""));
    assert_non_null(strstr(html, "project's own results, not the paper's"));
    for (int i = 0; i < 4; i++) {
        char name[80], img[120];
        snprintf(name, sizeof name, "%s.png", figs[i]);
        assert_png_size(file_in(name), 1000, 700);
        snprintf(name, sizeof name, "%s.csv", figs[i]);
        assert_true(pl_test_file_exists(file_in(name)));
        snprintf(img, sizeof img, "<img src=\"%s.png\"", figs[i]);
        assert_non_null(strstr(html, img));
    }
    /* the page's table shows the numbers of summary.json */
    for (int i = 0; i < 4; i++) {
        char cell[200];
        const cJSON *c = case_obj(i);
        snprintf(cell, sizeof cell, "<td>%.6g</td><td>%.6g</td><td>%.6g</td>", num(c, "residual_tip_m"),
                 num(c, "peak_voltage_V"), num(c, "peak_torque_Nm"));
        if (!strstr(html, cell)) fail_msg("index.html lacks %s", cell);
    }
    free(html);
}

static void table_equals_summary(void **state)
{
    (void)state;
    ran();
    char *csv = pl_test_read_file(file_in("closed_loop.csv"), NULL);
    assert_non_null(csv);
    char *save = NULL, *line = strtok_r(csv, "\n", &save);
    assert_string_equal(line, "case,controller,settling_time_s,residual_tip_m,peak_voltage_V,peak_torque_Nm,"
                              "final_theta_rad,max_pole_re");
    static const char *const cols[] = {"settling_time_s", "residual_tip_m",  "peak_voltage_V",
                                       "peak_torque_Nm",  "final_theta_rad", "max_pole_re"};
    int rows = 0;
    for (line = strtok_r(NULL, "\n", &save); line; line = strtok_r(NULL, "\n", &save), rows++) {
        const cJSON *c = case_obj(rows);
        /* case,"controller spec",six numbers: the spec (quoted, with commas) is what lies between */
        char *first = strchr(line, ','), *last = line + strlen(line);
        assert_non_null(first);
        *first = '\0';
        assert_string_equal(line, keys[rows]);
        assert_string_equal(cJSON_GetObjectItemCaseSensitive(c, "case")->valuestring, keys[rows]);
        double v[6];
        for (int k = 5; k >= 0; k--) {
            char *comma = last - 1;
            while (comma > first && *comma != ',') comma--;
            assert_true(comma > first);
            v[k] = strtod(comma + 1, NULL);
            *comma = '\0';
            last = comma;
        }
        char quoted[300];
        snprintf(quoted, sizeof quoted, "\"%s\"", cJSON_GetObjectItemCaseSensitive(c, "controller")->valuestring);
        assert_string_equal(first + 1, quoted);
        for (int k = 0; k < 6; k++) {
            double w = num(c, cols[k]);
            if (isnan(w)) assert_true(isnan(v[k]));
            else assert_true(v[k] == w);
        }
    }
    assert_int_equal(rows, 4);
    free(csv);
}

/* The model options of the chapter, as command-line options. */
static void model_args(char *buf, size_t len)
{
    int n = snprintf(buf, len, "--model amm --modes %d --damping-zeta %.17g --damping-modes %d",
                     (int)num(g_cl, "modes"), num(g_cl, "damping_zeta"), (int)num(g_cl, "modes"));
    for (int k = 1; k <= 4; k++) n += snprintf(buf + n, len - (size_t)n, " --set patch.%d.role=both", k);
}

typedef struct measured {
    double settle, residual, peak_v, peak_tau, final_theta;
} measured;

/* The chapter's measures, from simulate's rows. */
static measured measure_rows(const char *path)
{
    char *text = pl_test_read_file(path, NULL);
    assert_non_null(text);
    char *save = NULL, *line = strtok_r(text, "\n", &save);
    int col_t = -1, col_th = -1, col_tip = -1, col_tau = -1, col_v[4] = {-1, -1, -1, -1}, k = 0;
    char *f = NULL;
    for (char *h = strtok_r(line, ",", &f); h; h = strtok_r(NULL, ",", &f), k++) {
        if (!strcmp(h, "t_s")) col_t = k;
        if (!strcmp(h, "theta_rad")) col_th = k;
        if (!strcmp(h, "tip_m")) col_tip = k;
        if (!strcmp(h, "tau_Nm")) col_tau = k;
        for (int j = 0; j < 4; j++) {
            char name[16];
            snprintf(name, sizeof name, "V%d_V", j + 1);
            if (!strcmp(h, name)) col_v[j] = k;
        }
    }
    assert_true(col_t >= 0 && col_th >= 0 && col_tip >= 0 && col_tau >= 0 && col_v[3] >= 0);
    double angle = 1.0, slew = 1.0, tol_th = num(g_cl, "settle_theta_rad"), tol_tip = num(g_cl, "settle_tip_m");
    measured m = {0};
    double t_after_bad = 0.0;
    int bad_last = 0;
    for (line = strtok_r(NULL, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        double v[32];
        int n = 0;
        for (char *p = line; n < 32; n++) {
            v[n] = strtod(p, &p);
            if (*p != ',') {
                n++;
                break;
            }
            p++;
        }
        double t = v[col_t], th = v[col_th], tip = v[col_tip];
        int bad = fabs(th - angle) > tol_th || fabs(tip) > tol_tip;
        if (bad_last && !bad) t_after_bad = t;
        bad_last = bad;
        if (t >= slew && fabs(tip) > m.residual) m.residual = fabs(tip);
        if (fabs(v[col_tau]) > m.peak_tau) m.peak_tau = fabs(v[col_tau]);
        for (int j = 0; j < 4; j++)
            if (fabs(v[col_v[j]]) > m.peak_v) m.peak_v = fabs(v[col_v[j]]);
        m.final_theta = th;
    }
    m.settle = bad_last ? NAN : t_after_bad;
    free(text);
    return m;
}

static void cases_rerun_by_simulate(void **state)
{
    (void)state;
    ran();
    char model[400], args[2000], rows[600];
    model_args(model, sizeof model);
    for (int i = 0; i < 4; i++) {
        const cJSON *c = case_obj(i);
        const char *spec = cJSON_GetObjectItemCaseSensitive(c, "controller")->valuestring;
        char ctl[600];
        const char *colon = strchr(spec, ':');
        if (i >= 2) snprintf(ctl, sizeof ctl, "%.*s%s/%s", (int)(colon - spec + 1), spec, g_dir, colon + 1);
        else snprintf(ctl, sizeof ctl, "%s", spec);
        snprintf(rows, sizeof rows, "%s/rows_%d.csv", g_tmp, i);
        snprintf(args, sizeof args,
                 "simulate %s --torque 0 --controller '%s' --reference %s --t-end %.17g "
                 "--dt-out %.17g --rtol %.17g --atol %.17g -o '%s'",
                 model, ctl, cJSON_GetObjectItemCaseSensitive(g_cl, "reference")->valuestring, num(g_cl, "t_end"),
                 num(g_cl, "dt_out"), num(g_cl, "rtol"), num(g_cl, "atol"), rows);
        int rc = pl_test_cli(args, NULL, 0, g_err, sizeof g_err);
        if (rc) fail_msg("%s: %s", args, g_err);
        measured m = measure_rows(rows);
        /* the rows carry 15 digits */
        assert_rel_floor(m.residual, num(c, "residual_tip_m"), 1e-12, 1e-15);
        assert_rel_floor(m.peak_v, num(c, "peak_voltage_V"), 1e-12, 1e-12);
        assert_rel(m.peak_tau, num(c, "peak_torque_Nm"), 1e-12);
        assert_rel(m.final_theta, num(c, "final_theta_rad"), 1e-12);
        assert_rel(m.settle, num(c, "settling_time_s"), 1e-12);
    }
}

/* A matrix of a JSON array of rows, column-major (malloc'd). */
static double *json_matrix(const cJSON *rows, int *nr, int *nc)
{
    *nr = cJSON_GetArraySize(rows);
    *nc = cJSON_GetArraySize(cJSON_GetArrayItem(rows, 0));
    double *M = calloc((size_t)*nr * (size_t)*nc, sizeof *M);
    for (int i = 0; i < *nr; i++)
        for (int j = 0; j < *nc; j++)
            M[i + (size_t)*nr * (size_t)j] = cJSON_GetArrayItem(cJSON_GetArrayItem(rows, i), j)->valuedouble;
    return M;
}

static cJSON *read_json(const char *path)
{
    char *text = pl_test_read_file(path, NULL);
    assert_non_null(text);
    cJSON *d = cJSON_Parse(text);
    free(text);
    assert_non_null(d);
    return d;
}

static double max_re_eig(double *M, int n)
{
    double *wr = calloc((size_t)n, sizeof *wr), *wi = calloc((size_t)n, sizeof *wi);
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, M, n, wr, wi, NULL, 1, NULL, 1), 0);
    double v = -INFINITY;
    for (int i = 0; i < n; i++) v = wr[i] > v ? wr[i] : v;
    free(wr);
    free(wi);
    return v;
}

static void designs_stable_and_equal_to_design_lqr(void **state)
{
    (void)state;
    ran();
    char model[400], args[1600];
    model_args(model, sizeof model);
    /* the plant, as export writes it */
    snprintf(args, sizeof args,
             "export %s --output voltage:1 --output voltage:2 --output voltage:3 --output voltage:4 --format json -o "
             "'%s/plant.json'",
             model, g_tmp);
    assert_int_equal(pl_test_cli(args, NULL, 0, g_err, sizeof g_err), 0);
    char path[600];
    snprintf(path, sizeof path, "%s/plant.json", g_tmp);
    cJSON *plant = read_json(path);
    const cJSON *mats = cJSON_GetObjectItemCaseSensitive(plant, "matrices");
    int n, n2, m;
    double *A =
        json_matrix(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(mats, "A"), "data"), &n, &n2);
    double *B =
        json_matrix(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(mats, "B"), "data"), &n2, &m);
    assert_int_equal(n, 10);
    assert_int_equal(m, 6);
    int p, n3; /* the outputs theta, tip, strain, voltage:1 .. voltage:4 */
    double *C =
        json_matrix(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(mats, "C"), "data"), &p, &n3);
    assert_int_equal(p, 7);
    /* LQR: A - B K */
    cJSON *kd = read_json(file_in("closed_loop_lqr.json"));
    int kr, kc;
    double *K = json_matrix(cJSON_GetObjectItemCaseSensitive(kd, "K"), &kr, &kc);
    assert_int_equal(kr, m);
    assert_int_equal(kc, n);
    double *M = calloc((size_t)n * (size_t)n, sizeof *M);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double s = A[i + (size_t)n * (size_t)j];
            for (int k = 0; k < m; k++) s -= B[i + (size_t)n * (size_t)k] * K[k + (size_t)m * (size_t)j];
            M[i + (size_t)n * (size_t)j] = s;
        }
    double lqr_re = max_re_eig(M, n);
    assert_true(lqr_re < 0.0);
    assert_rel(lqr_re, num(case_obj(2), "max_pole_re"), 1e-6);
    /* the same weights through design lqr */
    snprintf(args, sizeof args,
             "design lqr %s --weight theta=%.17g --weight tip=%.17g --input-weight tau=%.17g --input-weight V1=%.17g "
             "--input-weight V2=%.17g --input-weight V3=%.17g --input-weight V4=%.17g -o '%s/K.json'",
             model, num(cJSON_GetObjectItemCaseSensitive(g_cl, "weights"), "theta"),
             num(cJSON_GetObjectItemCaseSensitive(g_cl, "weights"), "tip"),
             num(cJSON_GetObjectItemCaseSensitive(g_cl, "input_weights"), "tau"),
             num(cJSON_GetObjectItemCaseSensitive(g_cl, "input_weights"), "V"),
             num(cJSON_GetObjectItemCaseSensitive(g_cl, "input_weights"), "V"),
             num(cJSON_GetObjectItemCaseSensitive(g_cl, "input_weights"), "V"),
             num(cJSON_GetObjectItemCaseSensitive(g_cl, "input_weights"), "V"), g_tmp);
    assert_int_equal(pl_test_cli(args, g_out, OUT_LEN, g_err, sizeof g_err), 0);
    snprintf(path, sizeof path, "%s/K.json", g_tmp);
    cJSON *cd = read_json(path);
    int r2, c2;
    double *K2 = json_matrix(cJSON_GetObjectItemCaseSensitive(cd, "K"), &r2, &c2);
    double d2 = 0.0, k2 = 0.0;
    for (int i = 0; i < m * n; i++) d2 += (K[i] - K2[i]) * (K[i] - K2[i]), k2 += K2[i] * K2[i];
    assert_true(sqrt(d2 / k2) < 1e-12);
    /* LQG: plant and controller, xc' = Ac xc + Bc y, (tau, V1..V4) = Cc xc, y = (theta, voltage:1..4)
     * the export's rows of C */
    cJSON *gd = read_json(file_in("closed_loop_lqg.json"));
    int ar, ac, br, bc, cr, cc;
    double *Ac = json_matrix(cJSON_GetObjectItemCaseSensitive(gd, "Ac"), &ar, &ac);
    double *Bc = json_matrix(cJSON_GetObjectItemCaseSensitive(gd, "Bc"), &br, &bc);
    double *Cc = json_matrix(cJSON_GetObjectItemCaseSensitive(gd, "Cc"), &cr, &cc);
    assert_int_equal(ar, n);
    assert_int_equal(bc, 5);
    assert_int_equal(cr, 5);
    const cJSON *ins = cJSON_GetObjectItemCaseSensitive(gd, "inputs");
    static const char *const want[] = {"theta", "voltage:1", "voltage:2", "voltage:3", "voltage:4"};
    assert_int_equal(cJSON_GetArraySize(ins), 5);
    for (int k = 0; k < 5; k++) assert_string_equal(cJSON_GetArrayItem(ins, k)->valuestring, want[k]);
    int N = 2 * n;
    double *L = calloc((size_t)N * (size_t)N, sizeof *L);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            L[i + (size_t)N * (size_t)j] = A[i + (size_t)n * (size_t)j];
            L[n + i + (size_t)N * (size_t)(n + j)] = Ac[i + (size_t)n * (size_t)j];
            double s = 0.0;
            for (int k = 0; k < cr; k++) s += B[i + (size_t)n * (size_t)k] * Cc[k + (size_t)cr * (size_t)j];
            L[i + (size_t)N * (size_t)(n + j)] = s;
            double y = 0.0; /* Bc C_m on x */
            for (int k = 0; k < bc; k++) y += Bc[i + (size_t)n * (size_t)k] * C[(k ? 2 + k : 0) + (size_t)p * (size_t)j];
            L[n + i + (size_t)N * (size_t)j] = y;
        }
    double lqg_re = max_re_eig(L, N);
    assert_true(lqg_re < 0.0);
    assert_rel(lqg_re, num(case_obj(3), "max_pole_re"), 1e-6);
    free(L), free(Ac), free(Bc), free(Cc), free(K2), free(M), free(K), free(A), free(B), free(C);
    cJSON_Delete(gd), cJSON_Delete(cd), cJSON_Delete(kd), cJSON_Delete(plant);
}

static void physics(void **state)
{
    (void)state;
    ran();
    /* the patches take energy out: less residual vibration than the PD alone */
    assert_true(num(case_obj(1), "residual_tip_m") < num(case_obj(0), "residual_tip_m"));
    assert_true(num(case_obj(0), "peak_voltage_V") == 0.0);
    for (int i = 0; i < 4; i++) {
        assert_true(fabs(num(case_obj(i), "final_theta_rad") - 1.0) < 1e-4);
        assert_true(isfinite(num(case_obj(i), "settling_time_s")));
        assert_true(num(case_obj(i), "settling_time_s") > 1.0); /* not before the slew ends */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(chapter_files_and_page),
        cmocka_unit_test(table_equals_summary),
        cmocka_unit_test(cases_rerun_by_simulate),
        cmocka_unit_test(designs_stable_and_equal_to_design_lqr),
        cmocka_unit_test(physics),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
