/* The limits of the designs, refused with one line: pl_balred below the exactly kept (marginal)
 * part, with and without a stable part; `design` on the undamped 16-element FEM (exit 1, the
 * message says to add damping, and the damping it names designs it). */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <stdio.h>
#include <string.h>

/* x = [theta, theta', y, y']: a double integrator and an oscillator of 2 rad/s with damping c. */
static void plant(double c, double A[16], double B[4], double C[4])
{
    const double a[16] = {0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, -4, 0, 0, 1, -c};
    const double b[4] = {0, 1, 0, 1}, cc[4] = {1, 0, 1, 0};
    memcpy(A, a, sizeof a);
    memcpy(B, b, sizeof b);
    memcpy(C, cc, sizeof cc);
}

static void balred_below_the_marginal_part(void **state)
{
    (void)state;
    double A[16], B[4], C[4], Ar[16], Br[4], Cr[4], hsv[4], bound = -1;
    pl_error e = {0};
    for (int damped = 0; damped < 2; damped++) {
        plant(damped ? 0.2 : 0.0, A, B, C);
        int nu = damped ? 2 : 4; /* marginal states: the double integrator, and undamped the oscillator */
        for (int order = 0; order < nu; order++) {
            int nr = -7, ns = -7;
            pl_status st =
                pl_balred(4, 1, 1, A, B, C, NULL, 0.0, 0.0, order, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, &bound, &e);
            assert_int_equal(st, PL_E_INVALID);
            char want[120];
            snprintf(want, sizeof want, "order = %d is below the %d states of the unstable and marginal part", order,
                     nu);
            if (!strstr(e.message, want)) fail_msg("got '%s', want '%s'", e.message, want);
            snprintf(want, sizeof want, "(allowed: order >= %d)", nu);
            assert_non_null(strstr(e.message, want));
            assert_null(strchr(e.message, '\n'));
            assert_int_equal(nr, -7); /* outputs untouched */
            assert_int_equal(ns, -7);
        }
    }
    /* at the marginal order itself: the damped model reduces to the double integrator, bound 2 sum hsv */
    plant(0.2, A, B, C);
    int nr = 0, ns = 0;
    assert_int_equal(pl_balred(4, 1, 1, A, B, C, NULL, 0.0, 0.0, 2, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, &bound, &e),
                     PL_OK);
    assert_int_equal(nr, 2);
    assert_int_equal(ns, 2);
    assert_rel(bound, 2.0 * (hsv[0] + hsv[1]), 1e-14);
}

static int one_line(const char *s)
{
    const char *nl = strchr(s, '\n');
    return nl && nl[1] == '\0';
}

static void undamped_fem16_says_add_damping(void **state)
{
    (void)state;
    char dir[256], err[4096];
    pl_test_tmpdir(dir, sizeof dir);
    const char *lqr = "design lqr --model fem --elements 16 --weight theta=1 --weight tip=1e4 --input-weight tau=1 "
                      "-o K.mat";
    assert_int_equal(pl_test_cli_env(dir, NULL, lqr, NULL, 0, err, sizeof err), 1);
    if (!one_line(err) || !strstr(err, "design lqr: lqr: ")) fail_msg("got: %s", err);
    assert_non_null(strstr(err, "; the model is undamped: give it damping (--damping-beta 1e-5, or --damping-zeta "
                                "with --damping-modes)"));
    assert_int_equal(pl_test_count_entries(dir), 0);
    /* the damping the message names designs it */
    char args[400], out[65536];
    snprintf(args, sizeof args, "%s --damping-beta 1e-5", lqr);
    int rc = pl_test_cli_env(dir, NULL, args, out, sizeof out, err, sizeof err);
    if (rc) fail_msg("%s: %s", args, err);
    assert_int_equal(pl_test_count_entries(dir), 1);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(balred_below_the_marginal_part),
        cmocka_unit_test(undamped_fem16_says_add_damping),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
