/* Input signals (issue: simulation, item 2): every form, its breaks, and every malformed form. */
#include "support.h"

#include "input_signal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define TWO_PI 6.283185307179586

static pl_signal *parse_ok(const char *spec)
{
    pl_signal *s = NULL;
    pl_error e = {0};
    pl_status st = pl_signal_parse(spec, &s, &e);
    if (st != PL_OK) print_error("%s: %s\n", spec, e.message);
    assert_int_equal(st, PL_OK);
    assert_non_null(s);
    return s;
}

/* Parsing fails with status st and a message containing every fragment given. */
static void parse_bad(const char *spec, pl_status want, const char *frag1, const char *frag2)
{
    pl_signal *s = NULL;
    pl_error e = {0};
    pl_status st = pl_signal_parse(spec, &s, &e);
    if (st != want || (frag1 && !strstr(e.message, frag1)) || (frag2 && !strstr(e.message, frag2)))
        print_error("spec '%s': status %d, message '%s'\n", spec, (int)st, e.message);
    assert_int_equal(st, want);
    assert_null(s);
    if (frag1) assert_non_null(strstr(e.message, frag1));
    if (frag2) assert_non_null(strstr(e.message, frag2));
}

static void pulse(void **state)
{
    (void)state;
    pl_signal *s = parse_ok("pulse:0.1,0.1");
    assert_true(pl_signal_eval(s, 0.0) == 0.1);
    assert_true(pl_signal_eval(s, 0.0999) == 0.1);
    assert_true(pl_signal_eval(s, 0.1) == 0.0); /* right-continuous: off at its end */
    assert_true(pl_signal_eval(s, 1.0) == 0.0);
    assert_true(pl_signal_eval(s, -0.01) == 0.0);
    /* inside the segment before the break the piece is the pulse, even at the break itself */
    assert_true(pl_signal_eval_piece(s, 0.1, 0.05) == 0.1);
    assert_true(pl_signal_eval_piece(s, 0.1, 0.5) == 0.0);
    double b[4];
    assert_int_equal(pl_signal_breaks(s, 0.0, 2.0, b, 4), 1);
    assert_true(b[0] == 0.1);
    assert_int_equal(pl_signal_breaks(s, 0.2, 2.0, b, 4), 0);
    assert_int_equal(pl_signal_breaks(s, 0.0, 0.05, b, 4), 0);
    pl_signal_free(s);
}

static void step(void **state)
{
    (void)state;
    pl_signal *s = parse_ok("step:2");
    assert_true(pl_signal_eval(s, 0.0) == 2.0);
    assert_true(pl_signal_eval(s, 5.0) == 2.0);
    assert_int_equal(pl_signal_breaks(s, 0.0, 2.0, NULL, 0), 0); /* starts with the run */
    pl_signal_free(s);
    s = parse_ok("step:-1.5,0.25");
    assert_true(pl_signal_eval(s, 0.2499) == 0.0);
    assert_true(pl_signal_eval(s, 0.25) == -1.5);
    double b[2];
    assert_int_equal(pl_signal_breaks(s, 0.0, 2.0, b, 2), 1);
    assert_true(b[0] == 0.25);
    pl_signal_free(s);
}

static void sine(void **state)
{
    (void)state;
    pl_signal *s = parse_ok("sine:2,5");
    for (double t = 0.0; t < 1.0; t += 0.0137) assert_rel_floor(pl_signal_eval(s, t), 2.0 * sin(TWO_PI * 5.0 * t), 1e-14, 1e-14);
    assert_int_equal(pl_signal_breaks(s, 0.0, 2.0, NULL, 0), 0);
    pl_signal_free(s);
    s = parse_ok("sine:1,0.5,1.5707963267948966");
    assert_rel(pl_signal_eval(s, 0.0), 1.0, 1e-15);  /* sin(pi/2) */
    assert_rel(pl_signal_eval(s, 1.0), -1.0, 1e-14); /* sin(pi + pi/2) */
    assert_rel(pl_signal_eval(s, 2.0), 1.0, 1e-14);  /* a full period later */
    pl_signal_free(s);
}

static void chirp(void **state)
{
    (void)state;
    /* linear chirp 1 -> 11 Hz over 2 s: phase 2 pi (t + 2.5 t^2), instantaneous f = 1 + 5 t */
    pl_signal *s = parse_ok("chirp:3,1,11,2");
    for (double t = 0.0; t < 2.0; t += 0.0371)
        assert_rel_floor(pl_signal_eval(s, t), 3.0 * sin(TWO_PI * (t + 2.5 * t * t)), 1e-12, 1e-12);
    /* zero crossings between 0 and 2 s: the phase grows by 2 pi (2 + 2.5 * 4) = 12 cycles */
    int crossings = 0;
    double prev = pl_signal_eval(s, 1e-9);
    for (int i = 1; i <= 200000; i++) {
        double v = pl_signal_eval(s, 2.0 * i / 200000.0 - 1e-9);
        if ((v > 0) != (prev > 0)) crossings++;
        prev = v;
    }
    assert_int_equal(crossings, 23); /* 2 per cycle, the last one at t = 2 excluded */
    assert_true(pl_signal_eval(s, 2.0) == 0.0);
    assert_true(pl_signal_eval(s, 3.0) == 0.0);
    double b[2];
    assert_int_equal(pl_signal_breaks(s, 0.0, 5.0, b, 2), 1);
    assert_true(b[0] == 2.0);
    pl_signal_free(s);
}

static void zero(void **state)
{
    (void)state;
    pl_signal *s = parse_ok("0");
    assert_true(pl_signal_eval(s, 0.3) == 0.0);
    assert_int_equal(pl_signal_breaks(s, 0.0, 2.0, NULL, 0), 0);
    pl_signal_free(s);
    assert_true(pl_signal_eval(NULL, 1.0) == 0.0);
}

static void table(void **state)
{
    (void)state;
    char dir[256], path[300], spec[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/u.csv", dir);
    assert_int_equal(pl_test_write_file(path, "t_s,tau_Nm\n0,0\n0.1,1\n\n# ramp down\n0.3,-1\r\n0.5 , 2\n"), 0);
    snprintf(spec, sizeof spec, "table:%s", path);
    pl_signal *s = parse_ok(spec);
    assert_rel(pl_signal_eval(s, 0.05), 0.5, 1e-15);
    assert_rel_floor(pl_signal_eval(s, 0.2), 0.0, 1e-12, 1.0);
    assert_rel(pl_signal_eval(s, 0.25), -0.5, 1e-12);
    assert_rel(pl_signal_eval(s, 0.4), 0.5, 1e-12);
    assert_true(pl_signal_eval(s, 0.5) == 2.0);
    assert_true(pl_signal_eval(s, 7.0) == 2.0); /* constant after the last row */
    assert_true(pl_signal_eval(s, -1.0) == 0.0); /* the first value before the first row */
    double b[8];
    assert_int_equal(pl_signal_breaks(s, 0.0, 2.0, b, 8), 3); /* 0.1, 0.3, 0.5 (not t0 = 0) */
    assert_true(b[0] == 0.1 && b[1] == 0.3 && b[2] == 0.5);
    /* the piece of the segment (0.1, 0.3) extends linearly to its ends */
    assert_rel(pl_signal_eval_piece(s, 0.3, 0.2), -1.0, 1e-12);
    pl_signal_free(s);

    /* a table without header, one row: constant */
    assert_int_equal(pl_test_write_file(path, "0.5,3\n"), 0);
    s = parse_ok(spec);
    assert_true(pl_signal_eval(s, 0.0) == 3.0 && pl_signal_eval(s, 9.0) == 3.0);
    pl_signal_free(s);

    /* malformed tables: FILE:LINE: why */
    char want[400];
    assert_int_equal(pl_test_write_file(path, "t,v\n0,1\n0.2,2\n0.2,3\n"), 0);
    snprintf(want, sizeof want, "%s:4:", path);
    parse_bad(spec, PL_E_INVALID, want, "strictly increasing");
    assert_int_equal(pl_test_write_file(path, "t,v\n0,1\n0.1,abc\n"), 0);
    snprintf(want, sizeof want, "%s:3:", path);
    parse_bad(spec, PL_E_INVALID, want, "not a row t_s,value");
    assert_int_equal(pl_test_write_file(path, "0,1\n0.1,2,3\n"), 0);
    snprintf(want, sizeof want, "%s:2:", path);
    parse_bad(spec, PL_E_INVALID, want, NULL);
    assert_int_equal(pl_test_write_file(path, "0,1\nx,y\n"), 0); /* a header only on line 1 */
    parse_bad(spec, PL_E_INVALID, want, NULL);
    assert_int_equal(pl_test_write_file(path, "0,nan\n"), 0);
    snprintf(want, sizeof want, "%s:1:", path);
    parse_bad(spec, PL_E_INVALID, want, NULL);
    assert_int_equal(pl_test_write_file(path, "t_s,value\n# nothing\n"), 0);
    parse_bad(spec, PL_E_INVALID, "no data rows", NULL);
    snprintf(spec, sizeof spec, "table:%s/missing.csv", dir);
    parse_bad(spec, PL_E_IO, "missing.csv: cannot read", NULL);
    parse_bad("table:", PL_E_INVALID, "FILE is missing", NULL);
    pl_test_rmdir(dir);

    /* the in-memory reader (fuzz entry point) with embedded NUL bytes */
    pl_error e = {0};
    const char text[] = "0,1\n0.\0" "5,2\n";
    assert_int_equal(pl_signal_table_from_text("mem", text, sizeof text - 1, &s, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "mem:2:"));
}

static void malformed(void **state)
{
    (void)state;
    const char *pulse_allowed = "(allowed: pulse:AMP,DURATION with DURATION > 0)";
    parse_bad("pulse:abc", PL_E_INVALID, "pulse:abc: AMP is not a number", pulse_allowed);
    parse_bad("pulse:1", PL_E_INVALID, "pulse:1: DURATION is missing", pulse_allowed);
    parse_bad("pulse:1,0", PL_E_INVALID, "DURATION must be > 0", pulse_allowed);
    parse_bad("pulse:1,-2", PL_E_INVALID, "DURATION must be > 0", NULL);
    parse_bad("pulse:1,2,3", PL_E_INVALID, "too many values", pulse_allowed);
    parse_bad("pulse:1,nan", PL_E_INVALID, "DURATION is not a number", NULL);
    parse_bad("pulse:1,inf", PL_E_INVALID, "DURATION is not a number", NULL);
    parse_bad("pulse:1,0.1x", PL_E_INVALID, "DURATION is not a number", NULL);
    parse_bad("pulse: 1,0.1", PL_E_INVALID, "AMP is not a number", NULL);
    parse_bad("pulse:1,,0.1", PL_E_INVALID, "DURATION is not a number", NULL);
    parse_bad("pulse:", PL_E_INVALID, "AMP is not a number", NULL);
    parse_bad("pulse:1e999,1", PL_E_INVALID, "AMP is not a number", NULL);
    parse_bad("step:", PL_E_INVALID, "AMP is not a number", "step:AMP[,T0]");
    parse_bad("step:1,-1", PL_E_INVALID, "T0 must be >= 0", NULL);
    parse_bad("step:1,2,3", PL_E_INVALID, "too many values", NULL);
    parse_bad("sine:1", PL_E_INVALID, "FREQ_HZ is missing", "sine:AMP,FREQ_HZ[,PHASE_rad]");
    parse_bad("sine:1,-5", PL_E_INVALID, "FREQ_HZ must be >= 0", NULL);
    parse_bad("sine:1,5,x", PL_E_INVALID, "PHASE_rad is not a number", NULL);
    parse_bad("chirp:1,2,3", PL_E_INVALID, "DURATION is missing", "chirp:AMP,F0,F1,DURATION");
    parse_bad("chirp:1,2,3,0", PL_E_INVALID, "DURATION must be > 0", NULL);
    parse_bad("chirp:1,-2,3,1", PL_E_INVALID, "F0 must be >= 0", NULL);
    parse_bad("chirp:1,2,-3,1", PL_E_INVALID, "F1 must be >= 0", NULL);
    parse_bad("bogus:1", PL_E_INVALID, "bogus:1: unknown signal", "allowed: 0, pulse:AMP,DURATION");
    parse_bad("", PL_E_INVALID, "unknown signal", NULL);
    parse_bad("PULSE:1,1", PL_E_INVALID, "unknown signal", NULL);
    parse_bad("00", PL_E_INVALID, "unknown signal", NULL);
    parse_bad(NULL, PL_E_INVALID, "missing", NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(pulse), cmocka_unit_test(step),  cmocka_unit_test(sine),
        cmocka_unit_test(chirp), cmocka_unit_test(zero),  cmocka_unit_test(table),
        cmocka_unit_test(malformed),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
