/* Parameter files and --set overrides (issue: foundation, item 3): examples/table1.ini is
 * Table 1 exactly, write/load round trips, and every error message names FILE:LINE, the key
 * and the value, and leaves the parameters untouched. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Field-by-field equality (bitwise on the doubles: a round trip must be exact). */
static void assert_params_equal(const pl_params *a, const pl_params *b)
{
    const double *x[] = {&a->hub_inertia, &a->a, &a->c1, &a->c2, &a->b, &a->rho1, &a->rho2,
                         &a->tip_mass, &a->length, &a->c11_beam, &a->c11_piezo, &a->mu33,
                         &a->beta22, &a->h12};
    const double *y[] = {&b->hub_inertia, &b->a, &b->c1, &b->c2, &b->b, &b->rho1, &b->rho2,
                         &b->tip_mass, &b->length, &b->c11_beam, &b->c11_piezo, &b->mu33,
                         &b->beta22, &b->h12};
    for (size_t i = 0; i < sizeof x / sizeof x[0]; i++) {
        if (*x[i] != *y[i]) print_error("field %zu: %.17g != %.17g\n", i, *x[i], *y[i]);
        assert_true(*x[i] == *y[i]);
    }
    assert_int_equal(a->n_patches, b->n_patches);
    for (int k = 0; k < a->n_patches; k++) {
        assert_true(a->patch[k].x_start == b->patch[k].x_start);
        assert_true(a->patch[k].x_end == b->patch[k].x_end);
        assert_int_equal(a->patch[k].role, b->patch[k].role);
    }
}

/* Parameters that differ from Table 1 in every field. */
static void params_other(pl_params *p)
{
    pl_params_default(p);
    p->hub_inertia = 0.5;
    p->a = 0.01;
    p->c1 = 0.002;
    p->c2 = 0.001;
    p->b = 0.03;
    p->rho1 = 2700;
    p->rho2 = 7600;
    p->tip_mass = 0.2;
    p->length = 2.0;
    p->c11_beam = 7e10;
    p->c11_piezo = 6e10;
    p->mu33 = 1e-6;
    p->beta22 = 1e8;
    p->h12 = -2e8;
    p->n_patches = 2;
    p->patch[0].x_start = 0.1;
    p->patch[0].x_end = 0.7;
    p->patch[1].x_start = 1.2;
    p->patch[1].x_end = 1.9;
    p->patch[1].role = PL_PATCH_SENSOR;
}

static void table1_file_is_default(void **state)
{
    (void)state;
    pl_params p, def;
    params_other(&p); /* every value must come from the file */
    pl_params_default(&def);
    pl_error e = {0};
    assert_int_equal(pl_config_load(PL_SOURCE_DIR "/examples/table1.ini", &p, &e), PL_OK);
    assert_params_equal(&p, &def);
    pl_derived d;
    pl_params_derive(&p, &d);
    assert_rel(d.rho_L, 0.1, 1e-12);
    assert_rel(d.c_L, 2.24, 1e-12);
    assert_rel(d.h_L, 400.0, 1e-12);
}

static void write_load_round_trip(void **state)
{
    (void)state;
    char dir[256], path[300];
    pl_test_tmpdir(dir, sizeof dir);
    assert_true(dir[0] != '\0');
    snprintf(path, sizeof path, "%s/p.ini", dir);
    pl_error e = {0};
    pl_params p, q;
    params_other(&p);
    p.hub_inertia = 0.1 + 0.2; /* values with no short decimal form */
    p.a = 1.0 / 3.0;
    p.h12 = -4.0 * atan(1.0) * 1e9;
    p.n_patches = 3;
    p.patch[2].x_start = 1.9;
    p.patch[2].x_end = 2.0;
    p.patch[2].role = PL_PATCH_BOTH;
    assert_int_equal(pl_config_write(path, &p, &e), PL_OK);
    pl_params_default(&q);
    assert_int_equal(pl_config_load(path, &q, &e), PL_OK);
    assert_params_equal(&q, &p);
    /* the role is written only where it is not the default */
    char *text = pl_test_read_file(path, NULL);
    assert_non_null(text);
    const char *at = strstr(text, "[patch.2]\nstart = 1.2 ; m\nend = 1.8999999999999999 ; m\nrole = sensor\n");
    if (!at) print_error("%s", text);
    assert_non_null(at);
    assert_non_null(strstr(text, "role = both\n"));
    assert_null(strstr(text, "role = actuator"));
    free(text);

    /* zero patches must round trip too (over the default four) */
    p.n_patches = 0;
    assert_int_equal(pl_config_write(path, &p, &e), PL_OK);
    pl_params_default(&q);
    assert_int_equal(pl_config_load(path, &q, &e), PL_OK);
    assert_int_equal(q.n_patches, 0);
    assert_params_equal(&q, &p);

    /* the default too, and the file is written whole (no temporary left) */
    pl_params_default(&p);
    assert_int_equal(pl_config_write(path, &p, &e), PL_OK);
    params_other(&q);
    assert_int_equal(pl_config_load(path, &q, &e), PL_OK);
    assert_params_equal(&q, &p);
    char cmd[400];
    snprintf(cmd, sizeof cmd, "test $(ls '%s' | wc -l) -eq 1", dir);
    assert_int_equal(system(cmd), 0);

    /* invalid parameters are not written; an unwritable place is an I/O error */
    p.length = -1;
    assert_int_equal(pl_config_write(path, &p, &e), PL_E_INVALID);
    pl_params_default(&p);
    snprintf(path, sizeof path, "%s/missing/p.ini", dir);
    assert_int_equal(pl_config_write(path, &p, &e), PL_E_IO);
    assert_non_null(strstr(e.message, path));
    pl_test_rmdir(dir);
}

static void file_syntax_accepted(void **state)
{
    (void)state;
    char dir[256], path[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/c.ini", dir);
    /* BOM, CRLF, '#' and ';' comment lines, " ;" inline comments, "key: value", gaps in N */
    assert_int_equal(pl_test_write_file(path, "\xEF\xBB\xBF# robot\r\n[beam]\r\nlength = 2 ; m\r\n"
                                              "; full-line comment\n   # indented comment\n"
                                              "width: 0.02\n[patch.7]\nstart=1.5\nend=2\n"
                                              "[patch.3]\nstart = 0\nrole = sensor ; open circuit\n"
                                              "end = 0.5 ; root patch\n"
                                              "[piezo]\nh12 = -1e9\n"),
                     0);
    pl_params p, expect;
    pl_params_default(&p);
    expect = p;
    expect.length = 2;
    expect.b = 0.02;
    expect.h12 = -1e9;
    expect.n_patches = 2; /* in increasing N: patch.3 then patch.7 */
    expect.patch[0].x_start = 0;
    expect.patch[0].x_end = 0.5;
    expect.patch[0].role = PL_PATCH_SENSOR;
    expect.patch[1].x_start = 1.5;
    expect.patch[1].x_end = 2;
    expect.patch[1].role = PL_PATCH_ACTUATOR; /* a file's patch without a role */
    pl_error e = {0};
    assert_int_equal(pl_config_load(path, &p, &e), PL_OK);
    assert_params_equal(&p, &expect);

    /* an empty file changes nothing; a longer beam keeps the default patches */
    assert_int_equal(pl_test_write_file(path, ""), 0);
    params_other(&p);
    expect = p;
    assert_int_equal(pl_config_load(path, &p, &e), PL_OK);
    assert_params_equal(&p, &expect);
    pl_test_rmdir(dir);
}

/* One rejected file: status, "PATH:LINE:", the words that must appear, *p untouched. */
typedef struct bad_file {
    const char *name;
    const char *text;
    int line;
    const char *must[3]; /* substrings the message must contain (key, value, reason) */
} bad_file;

static const bad_file bad_files[] = {
    {"unknown section", "[hub]\ninertia = 0.1\n[beem]\nlength = 1\n", 3, {"[beem]", "unknown section", NULL}},
    {"unknown key", "[beam]\nlength = 2\nlenght = 3\n", 3, {"beam.lenght", "= 3", "unknown key"}},
    {"duplicate key", "[beam]\nlength = 2\nwidth = 0.02\nlength = 3\n", 4,
     {"beam.length = 3", "duplicate key", "line 2"}},
    {"duplicate section", "[beam]\nlength = 2\n[hub]\ninertia = 1\n[beam]\nwidth = 0.02\n", 5,
     {"[beam]", "duplicate section", "line 1"}},
    {"non-number", "[piezo]\n\nh12 = abc\n", 3, {"piezo.h12", "abc", "not a number"}},
    {"NaN", "[hub]\ninertia = nan\n", 2, {"hub.inertia", "nan", "NaN"}},
    {"Inf", "[piezo]\nh12 = -Infinity\n", 2, {"piezo.h12", "-Infinity", "not finite"}},
    {"overflow", "[beam]\nc11 = 1e999\n", 2, {"beam.c11", "1e999", "range of a double"}},
    {"zero size", "[beam]\nthickness = 0\n", 2, {"beam.thickness", "= 0", "zero"}},
    {"negative size", "[beam]\nwidth = -0.01\n", 2, {"beam.width", "-0.01", "negative"}},
    {"negative mass", "[payload]\nmass = -1\n", 2, {"payload.mass", "-1", "negative"}},
    {"patch outside", "[patch.1]\nstart = 0.5\nend = 1.5\n", 3, {"patch.1.end", "1.5", "beyond the tip"}},
    {"patch outside (L later)", "[patch.1]\nstart = 0\nend = 0.8\n[beam]\nlength = 0.5\n", 3,
     {"patch.1.end", "0.8", "beam.length = 0.5"}},
    {"patch negative", "[patch.1]\nstart = -0.1\nend = 0.5\n", 2, {"patch.1.start", "-0.1", "negative"}},
    {"patch reversed", "[patch.2]\nstart = 0.6\nend = 0.4\n", 3, {"patch.2.end", "0.4", "start = 0.6"}},
    {"patch overlap", "[patch.1]\nstart = 0\nend = 0.5\n\n[patch.3]\nstart = 0.4\nend = 0.9\n", 6,
     {"patch.3.start = 0.4", "overlaps [patch.1]", "(allowed: patches that do not overlap)"}},
    {"patch without end", "[beam]\nlength = 1\n[patch.2]\nstart = 0.1\n", 3, {"[patch.2]", "no end", NULL}},
    {"patch role", "[patch.1]\nstart = 0\nend = 0.5\nrole = sensr\n", 4,
     {"patch.1.role = sensr", "unknown role", "actuator, sensor, both"}},
    {"patch role empty", "[patch.1]\nstart = 0\nrole =\nend = 0.5\n", 3, {"patch.1.role", "empty value", NULL}},
    {"patch role twice", "[patch.1]\nrole = sensor\nstart = 0\nend = 0.5\nrole = both\n", 5,
     {"patch.1.role = both", "duplicate key", "line 2"}},
    {"patch role case", "[patch.1]\nstart = 0\nend = 0.5\nrole = Sensor\n", 4, {"Sensor", "unknown role", NULL}},
    {"patch number", "[patch.33]\nstart = 0\nend = 0.1\n", 1, {"[patch.33]", "out of range", NULL}},
    {"patch zero", "[patch.0]\n", 1, {"[patch.0]", "unknown section", NULL}},
    {"patch count", "[patches]\ncount = 3\n[patch.1]\nstart = 0\nend = 0.1\n", 2,
     {"patches.count = 3", "defines 1 [patch.N]", NULL}},
    {"patches beyond a shorter beam", "[hub]\ninertia = 1\n[beam]\nlength = 0.6\n", 4,
     {"beam.length = 0.6", "beyond the tip", ">= 1 m"}},
    {"no piezo layer", "[piezo]\nupper_thickness = 0\nlower_thickness = 0\n", 3,
     {"piezo.lower_thickness = 0", "no piezo layer", NULL}},
    {"trailing junk", "[beam]\nlength = 1.0m\n", 2, {"beam.length", "1.0m", "trailing 'm'"}},
    {"'#' is no inline comment", "[beam]\nlength = 1 # m\n", 2, {"beam.length", "1 # m", "trailing"}},
    {"';' needs a space", "[beam]\nlength = 1;m\n", 2, {"beam.length", "1;m", "trailing"}},
    {"empty value", "[beam]\n\nlength =\n", 3, {"beam.length", "empty value", NULL}},
    {"key outside a section", "length = 1\n", 1, {"length = 1", "outside", NULL}},
    {"no '='", "[beam]\nlength 1\n", 2, {"length 1", "not a key = value line", NULL}},
    {"unterminated header", "[beam\nlength = 1\n", 1, {"[beam", "without ']'", NULL}},
    {"text after header", "[beam] x\n", 1, {"[beam] x", "text after", NULL}},
    {"continuation line", "[beam]\nlength = 1\n  2\n", 3, {"2", "indented line", NULL}},
};

static void file_errors(void **state)
{
    (void)state;
    char dir[256], path[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/bad.ini", dir);
    for (size_t i = 0; i < sizeof bad_files / sizeof bad_files[0]; i++) {
        const bad_file *b = &bad_files[i];
        assert_int_equal(pl_test_write_file(path, b->text), 0);
        pl_params p, before;
        pl_params_default(&p);
        p.hub_inertia = 0.125; /* a value the file does not give back */
        before = p;
        pl_error e = {0};
        pl_status st = pl_config_load(path, &p, &e);
        char where[340];
        snprintf(where, sizeof where, "%s:%d: ", path, b->line);
        int ok = st == PL_E_INVALID && strncmp(e.message, where, strlen(where)) == 0 &&
                 strstr(e.message, "(allowed: ") != NULL && strchr(e.message, '\n') == NULL;
        for (int k = 0; k < 3 && b->must[k]; k++) ok = ok && strstr(e.message, b->must[k]) != NULL;
        if (!ok) print_error("%s: status %d, message '%s'\n", b->name, (int)st, e.message);
        assert_true(ok);
        assert_params_equal(&p, &before);
    }
    pl_test_rmdir(dir);
}

static void file_line_too_long(void **state)
{
    (void)state;
    char dir[256], path[300], text[1200];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/long.ini", dir);
    /* a number of 600 characters: inih's 200-byte buffer would split it into two lines */
    int n = snprintf(text, sizeof text, "[beam]\nwidth = 0.02\nlength = 1.");
    for (int i = 0; i < 600; i++) text[n++] = '0';
    strcpy(text + n, "\nthickness = 0.01\n");
    assert_int_equal(pl_test_write_file(path, text), 0);
    pl_params p, before;
    pl_params_default(&p);
    before = p;
    pl_error e = {0};
    assert_int_equal(pl_config_load(path, &p, &e), PL_E_INVALID);
    char where[340];
    snprintf(where, sizeof where, "%s:3: length = 1.000", path);
    assert_memory_equal(e.message, where, strlen(where));
    assert_non_null(strstr(e.message, "line too long (allowed: at most 197 characters"));
    assert_params_equal(&p, &before);
    /* 197 characters (with CRLF) are fine: a comment line padded to the limit */
    memset(text, 0, sizeof text);
    strcpy(text, "; ");
    for (int i = 2; i < 197; i++) text[i] = 'x';
    strcat(text, "\r\n[beam]\nlength = 2\n");
    assert_int_equal(pl_test_write_file(path, text), 0);
    assert_int_equal(pl_config_load(path, &p, &e), PL_OK);
    assert_true(p.length == 2.0);
    pl_test_rmdir(dir);
}

static void file_unreadable(void **state)
{
    (void)state;
    char dir[256], path[300];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/none.ini", dir);
    pl_params p, before;
    pl_params_default(&p);
    before = p;
    pl_error e = {0};
    assert_int_equal(pl_config_load(path, &p, &e), PL_E_IO);
    char expect[700];
    snprintf(expect, sizeof expect, "%s: cannot read: %s", path, strerror(ENOENT));
    assert_string_equal(e.message, expect);
    /* a folder opens but cannot be read */
    assert_int_equal(pl_config_load(dir, &p, &e), PL_E_IO);
    snprintf(expect, sizeof expect, "%s: cannot read: %s", dir, strerror(EISDIR));
    assert_string_equal(e.message, expect);
    assert_params_equal(&p, &before);
    pl_test_rmdir(dir);
}

static void set_overrides(void **state)
{
    (void)state;
    pl_params p, expect;
    pl_error e = {0};
    pl_params_default(&p);
    expect = p;
    assert_int_equal(pl_config_set(&p, "beam.length=2", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, " piezo.h12 = 1e11 ", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "payload.mass=0.05", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.4.end=1.75", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.4.start=1.5", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.3.length=0.125", &e), PL_OK); /* end = start + length */
    assert_int_equal(pl_config_set(&p, "hub.inertia=0", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.2.role=sensor", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.3.role = both", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.3.role=actuator", &e), PL_OK);
    assert_int_equal(pl_config_set(&p, "patch.1.role=both", &e), PL_OK);
    expect.length = 2;
    expect.h12 = 1e11;
    expect.tip_mass = 0.05;
    expect.patch[3].x_start = 1.5;
    expect.patch[3].x_end = 1.75;
    expect.patch[2].x_end = 0.625;
    expect.hub_inertia = 0;
    expect.patch[0].role = PL_PATCH_BOTH;
    expect.patch[1].role = PL_PATCH_SENSOR;
    assert_params_equal(&p, &expect);
    /* patches.count keeps the first patches */
    assert_int_equal(pl_config_set(&p, "patches.count=1", &e), PL_OK);
    expect.n_patches = 1;
    assert_params_equal(&p, &expect);
    /* a later --set wins over an earlier one and over a file */
    assert_int_equal(pl_config_set(&p, "beam.length=3", &e), PL_OK);
    assert_true(p.length == 3.0);
    assert_int_equal(pl_config_load(PL_SOURCE_DIR "/examples/table1.ini", &p, &e), PL_OK);
    assert_true(p.length == 1.0);
    assert_int_equal(pl_config_set(&p, "beam.length=1.25", &e), PL_OK);
    assert_true(p.length == 1.25);
}

static void set_errors(void **state)
{
    (void)state;
    static const struct { const char *arg, *why; } bad[] = {
        {"beam.length", "no '='"},
        {"length=2", "no section"},
        {"beem.length=2", "unknown section"},
        {"beam.lenght=2", "unknown key"},
        {"beam.length=abc", "not a number"},
        {"beam.length=2m", "trailing 'm'"},
        {"beam.length=", "empty value"},
        {"beam.length=nan", "NaN"},
        {"piezo.h12=inf", "not finite"},
        {"beam.thickness=0", "zero"},
        {"beam.width=-1", "negative"},
        {"beam.length=0.5", "beyond the tip"},
        {"patch.5.start=0.1", "no patch 5"},
        {"patch.33.start=0.1", "unknown section"},
        {"patch.1.middle=0.1", "unknown key"},
        {"patch.1.end=1.5", "beyond the tip"},
        {"patch.2.end=0.2", "start < end"},
        {"patch.2.end=0.6", "overlap patch 3"},
        {"patches.count=5", "out of range"},
        {"patch.1.role=sensr", "unknown role"},
        {"patch.1.role=", "empty value"},
        {"patch.5.role=sensor", "no patch 5"},
        {"patch.1.roles=sensor", "unknown key (allowed: start, end, role, length)"},
        {"patch.1.length=0", "(allowed: a finite number > 0, in m)"},
        {"patch.1.length=0.3", "overlap patch 2"},
        {"patch.4.length=0.5", "beyond the tip"},
        {"patches.count=two", "not an integer"},
        {"piezo.upper_thickness=0", NULL}, /* accepted: c2 > 0 remains */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        pl_params p, before;
        pl_params_default(&p);
        before = p;
        pl_error e = {0};
        pl_status st = pl_config_set(&p, bad[i].arg, &e);
        if (!bad[i].why) {
            assert_int_equal(st, PL_OK);
            assert_int_equal(pl_config_set(&p, "piezo.lower_thickness=0", &e), PL_E_INVALID);
            assert_non_null(strstr(e.message, "no piezo layer"));
            continue;
        }
        char prefix[100];
        snprintf(prefix, sizeof prefix, "--set %s: ", bad[i].arg);
        int ok = st == PL_E_INVALID && !strncmp(e.message, prefix, strlen(prefix)) &&
                 strstr(e.message, bad[i].why) && strstr(e.message, "(allowed: ");
        if (!ok) print_error("%s: status %d, message '%s'\n", bad[i].arg, (int)st, e.message);
        assert_true(ok);
        assert_params_equal(&p, &before);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(table1_file_is_default), cmocka_unit_test(write_load_round_trip),
        cmocka_unit_test(file_syntax_accepted),   cmocka_unit_test(file_errors),
        cmocka_unit_test(file_line_too_long),     cmocka_unit_test(file_unreadable),
        cmocka_unit_test(set_overrides),          cmocka_unit_test(set_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
