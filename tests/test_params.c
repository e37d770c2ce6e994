/* Parameters: Table 1 and its derived quantities (issue: foundation, item 2). */
#include "support.h"

#include <math.h>
#include <string.h>

static void table1_derived(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_error e = {0};
    assert_int_equal(pl_params_validate(&p, &e), PL_OK);
    pl_derived d;
    pl_params_derive(&p, &d);
    assert_rel(d.rho_L, 0.1, 1e-12);
    assert_rel(d.c_L, 2.24, 1e-12);
    assert_rel(d.h_L, 400.0, 1e-12);
    assert_rel(d.beta_L, 4.8e8, 1e-12);
    assert_rel(d.mu_L, 1.44e-10, 1e-12);
    assert_rel(d.EI_eff, 2.24 - 400.0 * 400.0 / 4.8e8, 1e-12);
    assert_rel(d.h12_critical, 8.1975e10, 5e-5);
    /* critical coupling: c_L beta_L = h_L^2 exactly there */
    assert_rel(d.h12_critical * 4e-7 * d.h12_critical * 4e-7, d.c_L * d.beta_L, 1e-12);
    assert_rel(d.J_total, 0.05 + 0.1 / 3.0, 1e-12);
    assert_int_equal(d.stability_case, 1);
}

static void stability_cases(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    double crit = d.h12_critical;
    p.h12 = 1e11;
    pl_params_derive(&p, &d);
    assert_int_equal(d.stability_case, 2);
    assert_true(d.EI_eff < 0);
    p.h12 = crit;
    pl_params_derive(&p, &d);
    assert_int_equal(d.stability_case, 3);
    p.c1 = p.c2; /* symmetric layers: no coupling at all */
    pl_params_derive(&p, &d);
    assert_true(isinf(d.h12_critical));
    assert_true(d.h_L == 0.0);
}

static void validation_rejects(void **state)
{
    (void)state;
    pl_params p;
    pl_error e = {0};
    pl_params_default(&p);
    p.length = -1.0;
    assert_int_equal(pl_params_validate(&p, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "beam.length"));
    pl_params_default(&p);
    p.b = NAN;
    assert_int_equal(pl_params_validate(&p, &e), PL_E_INVALID);
    pl_params_default(&p);
    p.patch[1].x_start = 0.2; /* overlaps patch 1 = [0, 0.25] */
    assert_int_equal(pl_params_validate(&p, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "overlaps"));
    pl_params_default(&p);
    p.patch[3].x_end = 1.5;
    assert_int_equal(pl_params_validate(&p, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "patch.4"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(table1_derived),
        cmocka_unit_test(stability_cases),
        cmocka_unit_test(validation_rejects),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
