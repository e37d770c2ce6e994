/* piezolink eig: eigenvalues of the FEM stiffness K (full, eq. 95) and of the Schur complement
 * K_red = K^M - K^CT K^E^-1 K^C (reduced, eq. 96), beside the paper's Tables 2 and 3. */
#include "cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { OPT_H12 = CLI_OPT_FIRST_FREE };
#define MAX_H12 64
#define NOT_EIG "eig always shows both FEM models, and K does not depend on the modes or the magnetic field"

static const cli_option options[] = {
    {.shared = CLI_OPT_CONFIG},
    {.shared = CLI_OPT_SET},
    {.shared = CLI_OPT_ELEMENTS, .deflt = "1",
     .help = "finite elements of both FEM models, at most 666 (a dense eigenproblem; 1 is the paper's case)"},
    {.name = "h12", .id = OPT_H12, .metavar = "LIST", .deflt = "1e9,1e10,1e11,1e12", .unit = "V/m",
     .help = "comma-separated couplings h12, at most " CLI_STR(MAX_H12)},
    {.shared = CLI_OPT_JSON},
    {.shared = CLI_OPT_PLOT, .help = "also draw the stability map (see Plot)"},
    {.shared = CLI_OPT_HELP},
    {.shared = CLI_OPT_MODEL, .refuse = NOT_EIG},
    {.shared = CLI_OPT_MODES, .refuse = NOT_EIG},
    {.shared = CLI_OPT_MAGNETIC, .refuse = NOT_EIG},
    {0},
};

static const cli_spec spec = {
    .name = "eig",
    .synopsis = "[OPTIONS]",
    .about = "Eigenvalues of the stiffness K of the full FEM (eq. 95, with the electrical DOFs) and of\n"
             "K_red = K^M - K^CT K^E^-1 K^C of the reduced FEM (eq. 96), in the paper's coordinates,\n"
             "for each coupling h12 of LIST. The zero eigenvalue of the hub rotation theta is marked\n"
             "as the rigid-body mode; the open loop is stable when every other eigenvalue is positive.\n"
             "With one element (the default: the paper's case, unlike the 16 elements of the other\n"
             "commands) and the parameters of Table 1 the values of Tables 2 and 3 are printed beside\n"
             "them.\n",
    .notes = "Plot: --plot FILE.png|.svg|.pdf draws the lowest nonzero eigenvalue of K and K_red against\n"
             "h12, the critical h12 marked, over the range of LIST (from h12_crit/100 to 1.25 h12_crit\n"
             "without --h12), with FILE.csv and FILE.gp (its data and script) beside it.\n"
             "Exit status: 0 ok, 1 a numerical failure or gnuplot missing or failing, 2 bad input or\n"
             "an output that cannot be written.\n",
    .default_model = PL_MODEL_FEM,
    .default_elements = 1,
    .options = options,
};

typedef struct eig_args {
    double h12[MAX_H12];
    int nh;
} eig_args;

static int eig_option(void *user, int id, const char *arg)
{
    eig_args *a = user;
    (void)id; /* --h12 is the only one */
    return cli_parse_list("--h12", arg, -1e30, 1e30, a->h12, MAX_H12, &a->nh);
}

/* Tables 2 and 3: the nonzero eigenvalues, ascending, with the unit of the last printed digit. */
typedef struct paper_row {
    double h12;
    double full[4], full_ulp[4];
    double red[2], red_ulp[2];
} paper_row;

static const paper_row paper[4] = {
    {1e9, {1.7669, 34.0678, 0.8e8, 2.4e8}, {1e-4, 1e-4, 1e7, 1e7}, {1.7669, 34.0678}, {1e-4, 1e-4}},
    {1e10, {1.7408, 33.5658, 0.8e8, 2.4e8}, {1e-4, 1e-4, 1e7, 1e7}, {1.7408, 33.5658}, {1e-4, 1e-4}},
    {1e11, {-16.631, -0.8625, 0.8e8, 2.4e8}, {1e-3, 1e-4, 1e7, 1e7}, {-16.631, -0.8625}, {1e-3, 1e-4}},
    {1e12, {-5035.97, -261.119, 0.8e8, 2.4e8}, {1e-2, 1e-3, 1e7, 1e7}, {-5036.29, -261.119}, {1e-2, 1e-3}},
};

/* The parameters are Table 1's apart from h12 (the patches do not enter K, unless one is an
 * open-circuit sensor, whose charge constraint stiffens it). */
static int table1(const pl_params *p)
{
    pl_params t;
    pl_params_default(&t);
    for (int k = 0; k < p->n_patches; k++)
        if (p->patch[k].role == PL_PATCH_SENSOR) return 0;
    return p->hub_inertia == t.hub_inertia && p->a == t.a && p->c1 == t.c1 && p->c2 == t.c2 &&
           p->b == t.b && p->rho1 == t.rho1 && p->rho2 == t.rho2 && p->tip_mass == t.tip_mass &&
           p->length == t.length && p->c11_beam == t.c11_beam && p->c11_piezo == t.c11_piezo &&
           p->mu33 == t.mu33 && p->beta22 == t.beta22;
}

typedef struct eig_set {
    double *v;
    int n, rigid;
    const char *status; /* "stable", "unstable", "marginal" */
    const double *paper, *ulp; /* n - 1 values for the nonzero eigenvalues, or NULL */
} eig_set;

static int compute(const pl_params *p, pl_model_kind kind, int N, eig_set *e)
{
    pl_model_options o;
    cli_model_options(&o, kind, N);
    pl_system *s = NULL;
    pl_error err = {0};
    memset(e, 0, sizeof *e);
    if (pl_system_build(p, &o, &s, &err)) return cli_report(&err);
    pl_status st = pl_stiffness_eigenvalues(s, &e->v, &e->n, &err);
    pl_system_free(s);
    if (st) return cli_report(&err);
    double big = 0.0;
    for (int i = 0; i < e->n; i++) {
        if (fabs(e->v[i]) < fabs(e->v[e->rigid])) e->rigid = i;
        big = fmax(big, fabs(e->v[i]));
    }
    double tol = 1e-12 * big;
    int neg = 0, zero = 0;
    for (int i = 0; i < e->n; i++) {
        if (i == e->rigid) continue;
        if (e->v[i] < -tol) neg = 1;
        else if (e->v[i] <= tol) zero = 1;
    }
    e->status = neg ? "unstable" : zero ? "marginal" : "stable";
    return CLI_OK;
}

/* Paper value beside eigenvalue i (NAN for the rigid mode or no paper values). */
static double paper_at(const eig_set *e, int i, double *ulp)
{
    if (!e->paper || i == e->rigid) return NAN;
    int k = i < e->rigid ? i : i - 1;
    *ulp = e->ulp[k];
    return e->paper[k];
}

static int agrees(double v, double pv, double ulp) { return fabs(v - pv) < ulp; }

static void print_set(const char *title, const eig_set *e)
{
    printf("  %s: %d eigenvalues%s\n", title, e->n, e->paper ? "      paper        rel. diff" : "");
    for (int i = 0; i < e->n; i++) {
        double ulp = 0, pv = paper_at(e, i, &ulp);
        if (i == e->rigid) printf("    %-18.10g rigid-body mode (theta)\n", e->v[i]);
        else if (isnan(pv)) printf("    %.10g\n", e->v[i]);
        else
            printf("    %-18.10g %-12g %-10.2e %s\n", e->v[i], pv, (e->v[i] - pv) / fabs(pv),
                   agrees(e->v[i], pv, ulp) ? "agrees with the printed digits" : "DIFFERS (see docs/errata.md)");
    }
    printf("  open loop: %s (%s)\n", e->status,
           !strcmp(e->status, "stable") ? "all nonzero eigenvalues > 0"
           : !strcmp(e->status, "unstable") ? "a negative eigenvalue"
                                            : "a zero elastic eigenvalue");
}

static cJSON *json_set(const eig_set *e)
{
    cJSON *o = cJSON_CreateObject(), *v = cJSON_AddArrayToObject(o, "eigenvalues");
    for (int i = 0; i < e->n; i++) cJSON_AddItemToArray(v, cli_json_number(e->v[i]));
    cJSON_AddNumberToObject(o, "rigid_index", e->rigid);
    cJSON_AddBoolToObject(o, "stable", !strcmp(e->status, "stable"));
    cJSON_AddStringToObject(o, "status", e->status);
    if (e->paper) {
        cJSON *pa = cJSON_AddArrayToObject(o, "paper"), *ag = cJSON_AddArrayToObject(o, "paper_agrees");
        for (int i = 0; i < e->n; i++) {
            double ulp = 0, pv = paper_at(e, i, &ulp);
            cJSON_AddItemToArray(pa, cli_json_number(pv));
            cJSON_AddItemToArray(ag, isnan(pv) ? cJSON_CreateNull() : cJSON_CreateBool(agrees(e->v[i], pv, ulp)));
        }
    }
    return o;
}

int cmd_eig(int argc, char **argv)
{
    eig_args a = {{1e9, 1e10, 1e11, 1e12}, 4};
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, eig_option, &a);
    if (rc) return rc;
    const char *plot = c.plot;
    const double *h12 = a.h12;
    int nh = a.nh, h12_given = cli_given(&c, OPT_H12);
    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    int N = c.model.size, paper_case = N == 1 && table1(&p);
    pl_derived d;
    pl_params_derive(&p, &d);

    cJSON *doc = NULL, *cases = NULL;
    if (c.json) {
        doc = cJSON_CreateObject();
        cJSON_AddNumberToObject(doc, "elements", N);
        cJSON_AddBoolToObject(doc, "paper_case", paper_case);
        cli_json_add_number(doc, "h12_critical", d.h12_critical);
        cases = cJSON_AddArrayToObject(doc, "cases");
    } else {
        printf("# eigenvalues of K (full FEM, eq. 95) and K_red = K^M - K^CT K^E^-1 K^C (reduced FEM, eq. 96)\n"
               "# %d element%s, paper's coordinates; critical h12 = %.6g V/m%s\n",
               N, N == 1 ? "" : "s", d.h12_critical, paper_case ? "; beside: Tables 2 and 3" : "");
    }
    for (int k = 0; k < nh; k++) {
        pl_params q = p;
        q.h12 = h12[k];
        pl_error err = {0};
        if (pl_params_validate(&q, &err)) {
            cJSON_Delete(doc);
            return cli_report(&err);
        }
        const paper_row *row = NULL;
        for (int j = 0; j < 4 && paper_case; j++)
            if (paper[j].h12 == h12[k]) row = &paper[j];
        eig_set full, red;
        if ((rc = compute(&q, PL_MODEL_FEM_FULL, N, &full)) != 0) {
            cJSON_Delete(doc);
            return rc;
        }
        if ((rc = compute(&q, PL_MODEL_FEM, N, &red)) != 0) {
            pl_free(full.v);
            cJSON_Delete(doc);
            return rc;
        }
        if (row) {
            full.paper = row->full;
            full.ulp = row->full_ulp;
            red.paper = row->red;
            red.ulp = row->red_ulp;
        }
        if (c.json) {
            cJSON *cs = cJSON_CreateObject();
            cli_json_add_number(cs, "h12", h12[k]);
            cJSON_AddItemToObject(cs, "full", json_set(&full));
            cJSON_AddItemToObject(cs, "reduced", json_set(&red));
            cJSON_AddItemToArray(cases, cs);
        } else {
            printf("\nh12 = %g V/m\n", h12[k]);
            print_set("full K", &full);
            print_set("reduced K_red", &red);
        }
        pl_free(full.v);
        pl_free(red.v);
    }
    if (plot) { /* the stability map (plot.c) */
        double lo = d.h12_critical / 100.0, hi = 1.25 * d.h12_critical;
        if (h12_given || !isfinite(d.h12_critical)) {
            lo = INFINITY;
            hi = 0.0;
            for (int k = 0; k < nh; k++)
                if (h12[k] > 0.0) {
                    lo = fmin(lo, h12[k]);
                    hi = fmax(hi, h12[k]);
                }
            if (!(hi > lo)) lo = 1e8, hi = 1e12;
        }
        pl_error err = {0};
        char target[4096];
        if ((rc = cli_plot_target(&c, target, sizeof target)) != 0 ||
            (rc = pl_plot_stability_map(&p, N, lo, hi, 81, NULL, target, &err) ? cli_report(&err) : CLI_OK) != 0) {
            cJSON_Delete(doc);
            return rc;
        }
    }
    if (c.json) return cli_json_emit(doc);
    return cli_stdout_done();
}
