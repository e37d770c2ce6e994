/* piezolink params: the parameters and every derived quantity. */
#include "cli.h"

#include <string.h>

#define NO_MODEL "the parameters do not depend on a model"

static const cli_option options[] = {
    {.shared = CLI_OPT_CONFIG},
    {.shared = CLI_OPT_SET},
    {.shared = CLI_OPT_JSON},
    {.shared = CLI_OPT_HELP},
    {.shared = CLI_OPT_MODEL, .refuse = NO_MODEL},
    {.shared = CLI_OPT_MODES, .refuse = NO_MODEL},
    {.shared = CLI_OPT_ELEMENTS, .refuse = NO_MODEL},
    {.shared = CLI_OPT_MAGNETIC, .refuse = NO_MODEL},
    {0},
};

static const cli_spec spec = {
    .name = "params",
    .synopsis = "[OPTIONS]",
    .about = "Prints the physical parameters (Table 1 by default) and the derived per-length\n"
             "quantities: rho_L, c_L, h_L, beta_L, mu_L, EI* = c_L - h_L^2/beta_L, the critical h12\n"
             "and the stability case of eqs. 47-49.\n",
    .notes = "Exit status: 0 ok, 2 bad input (a bad file or --set value: one line naming the key, the\n"
             "value and what is allowed) or an output that cannot be written.\n",
    .options = options,
};

int cmd_params(int argc, char **argv)
{
    cli_setup c;
    int rc = cli_parse(&spec, &c, argc, argv, NULL, NULL);
    if (rc) return rc;
    pl_params p;
    rc = cli_setup_params(&c, &p);
    if (rc) return rc;
    pl_derived d;
    pl_params_derive(&p, &d);

    struct { const char *section, *key, *unit; double v; } rows[] = {
        {"hub", "inertia", "kg m^2", p.hub_inertia}, {"hub", "radius", "m", p.hub_radius},
        {"beam", "length", "m", p.length},         {"beam", "thickness", "m", p.a},
        {"beam", "width", "m", p.b},               {"beam", "density", "kg/m^3", p.rho1},
        {"beam", "c11", "N/m^2", p.c11_beam},      {"piezo", "upper_thickness", "m", p.c1},
        {"piezo", "lower_thickness", "m", p.c2},   {"piezo", "density", "kg/m^3", p.rho2},
        {"piezo", "c11", "N/m^2", p.c11_piezo},    {"piezo", "mu33", "H/m", p.mu33},
        {"piezo", "beta22", "m/F", p.beta22},      {"piezo", "h12", "V/m", p.h12},
        {"payload", "mass", "kg", p.tip_mass},
    };
    struct { const char *name, *unit; double v; } der[] = {
        {"rho_L", "kg/m", d.rho_L},           {"c_L", "N m^2", d.c_L},
        {"h_L", "V", d.h_L},                  {"beta_L", "m^3/F", d.beta_L},
        {"mu_L", "H m", d.mu_L},              {"EI_eff", "N m^2", d.EI_eff},
        {"h12_critical", "V/m", d.h12_critical}, {"J_total", "kg m^2", d.J_total},
    };
    const int nr = (int)(sizeof rows / sizeof rows[0]), nd = (int)(sizeof der / sizeof der[0]);
    static const char *case_text[] = {"", "1 (c_L beta_L > h_L^2: harmonic, stable open loop)",
                                      "2 (c_L beta_L < h_L^2: the open loop diverges)",
                                      "3 (c_L beta_L = h_L^2: trivial elastic motion)"};
    if (c.json) {
        cJSON *doc = cJSON_CreateObject(), *par = cJSON_AddObjectToObject(doc, "parameters");
        for (int i = 0; i < nr; i++) {
            cJSON *sec = cJSON_GetObjectItemCaseSensitive(par, rows[i].section);
            if (!sec) sec = cJSON_AddObjectToObject(par, rows[i].section);
            cli_json_add_number(sec, rows[i].key, rows[i].v);
        }
        cJSON *patches = cJSON_AddArrayToObject(par, "patches");
        for (int k = 0; k < p.n_patches; k++) {
            cJSON *pt = cJSON_CreateObject();
            cli_json_add_number(pt, "start", p.patch[k].x_start);
            cli_json_add_number(pt, "end", p.patch[k].x_end);
            cJSON_AddItemToArray(patches, pt);
        }
        cJSON *dv = cJSON_AddObjectToObject(doc, "derived");
        for (int i = 0; i < nd; i++) cli_json_add_number(dv, der[i].name, der[i].v);
        cJSON_AddNumberToObject(dv, "stability_case", d.stability_case);
        return cli_json_emit(doc);
    }
    printf("# parameters (SI units)\n");
    for (int i = 0; i < nr; i++)
        printf("%-8s %-16s %-16.10g %s\n", rows[i].section, rows[i].key, rows[i].v, rows[i].unit);
    for (int k = 0; k < p.n_patches; k++)
        printf("patch.%-2d start %-.10g end %-.10g m\n", k + 1, p.patch[k].x_start, p.patch[k].x_end);
    printf("# derived per unit length\n");
    for (int i = 0; i < nd; i++) printf("%-25s %-16.10g %s\n", der[i].name, der[i].v, der[i].unit);
    printf("%-25s %s\n", "stability_case",
           d.beta_L == 0.0 ? "1 (a bare beam: no piezo layers, no coupling; stable open loop)"
                           : case_text[d.stability_case]);
    return cli_stdout_done();
}
