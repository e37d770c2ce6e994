/* Parameter files and --set overrides (docs/config.md): INI sections [hub] [beam] [piezo]
 * [payload] [patches] [patch.N] (the parameters) and [model] (build options), read with inih.
 *
 * Debian's libinih is built without INI_HANDLER_LINENO, so the handler is not told the line.
 * We therefore feed inih through ini_parse_stream with our own line reader: it counts lines
 * (the handler is always called for the line read last), rejects lines longer than inih's
 * buffer instead of letting inih split them, and checks what inih accepts silently or reports
 * without detail (section headers, indented continuation lines, lines without '='). inih still
 * does the key/value splitting, whitespace stripping and comment removal. */
#define _POSIX_C_SOURCE 200809L
#include "internal.h"
#include "outfile.h"

#include <ini.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum section { SEC_HUB, SEC_BEAM, SEC_PIEZO, SEC_PAYLOAD, SEC_PATCHES, SEC_MODEL, SEC_DAMPING, SEC_PATCH, SEC_COUNT };
static const char *const section_names[] = {"hub", "beam", "piezo", "payload", "patches", "model", "damping", "patch"};
#define SECTIONS_ALLOWED "[hub], [beam], [piezo], [payload], [patches], [model], [damping], [patch.1] to [patch.32]"

/* Lower bound of a scalar key: >= 0, > 0, or any finite number. */
enum bound { GE0, GT0, ANY };

typedef struct key_def {
    enum section sec;
    const char *name;
    size_t offset; /* into pl_params */
    enum bound bound;
    const char *unit;
} key_def;

static const key_def keys[] = {
    {SEC_HUB, "inertia", offsetof(pl_params, hub_inertia), GE0, "kg m^2"},
    {SEC_HUB, "radius", offsetof(pl_params, hub_radius), GE0, "m"},
    {SEC_BEAM, "length", offsetof(pl_params, length), GT0, "m"},
    {SEC_BEAM, "thickness", offsetof(pl_params, a), GT0, "m"},
    {SEC_BEAM, "width", offsetof(pl_params, b), GT0, "m"},
    {SEC_BEAM, "density", offsetof(pl_params, rho1), GT0, "kg/m^3"},
    {SEC_BEAM, "c11", offsetof(pl_params, c11_beam), GT0, "N/m^2"},
    {SEC_PIEZO, "upper_thickness", offsetof(pl_params, c1), GE0, "m"},
    {SEC_PIEZO, "lower_thickness", offsetof(pl_params, c2), GE0, "m"},
    {SEC_PIEZO, "density", offsetof(pl_params, rho2), GE0, "kg/m^3"},
    {SEC_PIEZO, "c11", offsetof(pl_params, c11_piezo), GE0, "N/m^2"},
    {SEC_PIEZO, "mu33", offsetof(pl_params, mu33), GE0, "H/m"},
    {SEC_PIEZO, "beta22", offsetof(pl_params, beta22), GT0, "m/F"},
    {SEC_PIEZO, "h12", offsetof(pl_params, h12), ANY, "V/m"},
    {SEC_PAYLOAD, "mass", offsetof(pl_params, tip_mass), GE0, "kg"},
};
#define N_KEYS ((int)(sizeof keys / sizeof keys[0]))
#define K_LENGTH 2
#define K_C1 7
#define K_C2 8

static const char *const keys_allowed[SEC_COUNT] = {
    "inertia, radius", "length, thickness, width, density, c11",
    "upper_thickness, lower_thickness, density, c11, mu33, beta22, h12", "mass", "count",
    "stiffening", "alpha, beta, zeta, modes, loss_factor", "start, end, role"};

/* [damping]: the build's damping (pl_damping), keys in the order of damping_keys. */
enum { DK_ALPHA, DK_BETA, DK_ZETA, DK_MODES, DK_LOSS, DK_COUNT };
static const char *const damping_keys[DK_COUNT] = {"alpha", "beta", "zeta", "modes", "loss_factor"};

/* Relative slack on patch end <= L, as pl_params_validate allows. */
#define END_SLACK (1 + 1e-12)
#define VALUE_MAX 208

/* Where a value came from: a file line or a --set argument. */
typedef struct where {
    const char *path; /* file, or NULL for --set */
    int line;
    const char *set;  /* the whole --set argument */
} where;

/* "FILE:LINE: what: why" or "--set ARG: why"; `what` is "key = value" or "[section]". */
static pl_status failw(pl_error *err, const where *w, const char *what, const char *fmt, ...)
    PL_PRINTF(4, 5);
static pl_status failw(pl_error *err, const where *w, const char *what, const char *fmt, ...)
{
    char why[PL_ERROR_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    if (!w->path) return pl_fail(err, PL_E_INVALID, "--set %s: %s", w->set, why);
    return pl_fail(err, PL_E_INVALID, "%s:%d: %s: %s", w->path, w->line, what, why);
}

/* A section name: "hub" ... or "patch.N" with N = 1..32 (no sign, no leading zero).
 * Returns 0, or 1 for an unknown name, 2 for a patch number out of range. */
static int parse_section(const char *s, size_t len, enum section *sec, int *n)
{
    *n = 0;
    for (int i = 0; i < SEC_PATCH; i++)
        if (strlen(section_names[i]) == len && !strncmp(s, section_names[i], len)) {
            *sec = (enum section)i;
            return 0;
        }
    if (len < 7 || strncmp(s, "patch.", 6)) return 1;
    long v = 0;
    for (size_t i = 6; i < len; i++) {
        if (!isdigit((unsigned char)s[i]) || (i == 6 && s[i] == '0') || i > 12) return 1;
        v = 10 * v + (s[i] - '0');
    }
    if (v < 1 || v > PL_MAX_PATCHES) return 2;
    *sec = SEC_PATCH;
    *n = (int)v;
    return 0;
}

static const char *bound_text(enum bound b)
{
    return b == GT0 ? "a finite number > 0" : b == GE0 ? "a finite number >= 0" : "a finite number";
}

/* Whole-string strtod: finite, inside the bound. On failure writes the reason and returns 1. */
static int parse_value(const char *value, enum bound b, const char *unit, double *out,
                       char *why, size_t len)
{
    const char *allowed = bound_text(b);
    if (!*value) {
        snprintf(why, len, "empty value (allowed: %s, in %s)", allowed, unit);
        return 1;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(value, &end);
    if (end == value) {
        snprintf(why, len, "not a number (allowed: %s, in %s)", allowed, unit);
        return 1;
    }
    if (*end) {
        snprintf(why, len, "not a number: trailing '%s' (allowed: %s, in %s; no units or other text)",
                 end, allowed, unit);
        return 1;
    }
    if (errno == ERANGE) { /* overflow to +-HUGE_VAL or underflow below the denormals */
        snprintf(why, len, "outside the range of a double (allowed: %s, in %s)", allowed, unit);
        return 1;
    }
    if (isnan(v) || isinf(v)) {
        snprintf(why, len, "%s (allowed: %s, in %s)", isnan(v) ? "NaN is not allowed" : "not finite",
                 allowed, unit);
        return 1;
    }
    if ((b == GT0 && v <= 0.0) || (b == GE0 && v < 0.0)) {
        snprintf(why, len, "%s (allowed: %s, in %s)", v == 0.0 ? "zero" : "negative", allowed, unit);
        return 1;
    }
    *out = v;
    return 0;
}

/* Whole-string integer in [0, hi]. */
static int parse_count(const char *value, int hi, int *out, char *why, size_t len)
{
    char *end = NULL;
    errno = 0;
    long v = *value ? strtol(value, &end, 10) : 0;
    if (!*value || *end || errno == ERANGE || !isdigit((unsigned char)value[0])) {
        snprintf(why, len, "%s (allowed: an integer from 0 to %d)", *value ? "not an integer" : "empty value", hi);
        return 1;
    }
    if (v > hi) {
        snprintf(why, len, "out of range (allowed: an integer from 0 to %d)", hi);
        return 1;
    }
    *out = (int)v;
    return 0;
}

#define ROLES_ALLOWED "actuator, sensor, both"

/* A patch role by name. */
static int parse_role(const char *value, pl_patch_role *out, char *why, size_t len)
{
    static const pl_patch_role roles[] = {PL_PATCH_ACTUATOR, PL_PATCH_SENSOR, PL_PATCH_BOTH};
    for (size_t i = 0; i < sizeof roles / sizeof roles[0]; i++)
        if (!strcmp(value, pl_patch_role_name(roles[i]))) {
            *out = roles[i];
            return 0;
        }
    snprintf(why, len, "%s (allowed: " ROLES_ALLOWED ")", *value ? "unknown role" : "empty value");
    return 1;
}

static int find_key(enum section sec, const char *name)
{
    for (int i = 0; i < N_KEYS; i++)
        if (keys[i].sec == sec && !strcmp(keys[i].name, name)) return i;
    return -1;
}

static double *field(pl_params *p, int k) { return (double *)((char *)p + keys[k].offset); }
static double get_field(const pl_params *p, int k)
{
    return *(const double *)((const char *)p + keys[k].offset);
}

/* The first problem of a patch list: 0 none; 1 start >= end; 2 beyond L; 3 overlap with *j. */
static int patch_problem(const pl_patch *pt, int n, double L, int *k, int *j)
{
    for (*k = 0; *k < n; (*k)++) {
        if (pt[*k].x_start >= pt[*k].x_end) return 1;
        if (pt[*k].x_end > L * END_SLACK) return 2;
        for (*j = 0; *j < *k; (*j)++)
            if (pt[*k].x_start < pt[*j].x_end && pt[*j].x_start < pt[*k].x_end) return 3;
    }
    return 0;
}

/* The largest patch end, m (0 without patches). */
static double max_end(const pl_params *q)
{
    double m = 0.0;
    for (int k = 0; k < q->n_patches; k++)
        if (q->patch[k].x_end > m) m = q->patch[k].x_end;
    return m;
}

/* ------------------------------------------------------------------------------------------ */
/* Files                                                                                        */
/* ------------------------------------------------------------------------------------------ */

typedef struct file_patch {
    int header_line; /* 0: not in the file */
    int has[2];      /* start, end given */
    int line[2];
    double v[2];
    char text[2][VALUE_MAX];
    int role_line;   /* 0: no role given (actuator) */
    pl_patch_role role;
} file_patch;

typedef struct load_ctx {
    const char *path;
    FILE *fp;
    int line;
    int read_errno;
    int failed;
    pl_error *err;
    pl_params q;                     /* staged values */
    int key_line[N_KEYS];            /* line of each scalar key, 0 if not given */
    char key_text[N_KEYS][VALUE_MAX];
    int section_line[SEC_PATCH];     /* line of each fixed section header, 0 if absent */
    file_patch patch[PL_MAX_PATCHES + 1]; /* by the file's number N */
    int count_line, count;
    char count_text[VALUE_MAX];
    int stiffening_line, stiffening; /* [model] stiffening: line (0 if absent), 1 on, 0 off */
    int damping_line[DK_COUNT];      /* [damping] keys: line (0 if absent) */
    pl_damping damping;              /* their values */
} load_ctx;

static int is_blank(int c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

/* End of the part of s before an inline comment (';' after whitespace, as inih reads it) or
 * before the first of `stop` characters. */
static const char *scan(const char *s, const char *stop)
{
    int was_space = 0;
    for (; *s; s++) {
        if (strchr(stop, *s)) return s;
        if (was_space && *s == ';') return s;
        was_space = is_blank((unsigned char)*s);
    }
    return s;
}

static void copy_text(char *dst, const char *src)
{
    snprintf(dst, VALUE_MAX, "%s", src);
}

/* Checks one raw line before inih sees it. Returns 0 or a status (error already set). */
static pl_status check_line(load_ctx *c, const char *s)
{
    where w = {c->path, c->line, NULL};
    if (c->line == 1 && !strncmp(s, "\xEF\xBB\xBF", 3)) s += 3; /* UTF-8 BOM (inih skips it) */
    const char *t = s;
    while (*t && is_blank((unsigned char)*t)) t++;
    if (!*t || *t == ';' || *t == '#') return PL_OK; /* blank line or full-line comment */
    char shown[VALUE_MAX];
    size_t shown_len = strcspn(t, "\r\n");
    snprintf(shown, sizeof shown, "%.*s", (int)(shown_len < 120 ? shown_len : 120), t);
    if (t != s)
        return failw(c->err, &w, shown,
                     "indented line (allowed: [section] and key = value at the start of the line; "
                     "inih would read an indented line as the continuation of the previous value)");
    if (*t == '[') {
        const char *e = scan(t + 1, "]");
        if (*e != ']')
            return failw(c->err, &w, shown, "section header without ']' (allowed: [section])");
        const char *r = e + 1;
        while (*r && is_blank((unsigned char)*r)) r++;
        if (*r && *r != ';')
            return failw(c->err, &w, shown,
                         "text after the section header (allowed: [section], then a ' ;' comment)");
        size_t len = (size_t)(e - (t + 1));
        char name[VALUE_MAX];
        snprintf(name, sizeof name, "[%.*s]", (int)(len < 120 ? len : 120), t + 1);
        enum section sec;
        int n;
        int bad = parse_section(t + 1, len, &sec, &n);
        if (bad == 1) return failw(c->err, &w, name, "unknown section (allowed: " SECTIONS_ALLOWED ")");
        if (bad == 2)
            return failw(c->err, &w, name, "patch number out of range (allowed: [patch.1] to [patch.%d])",
                         PL_MAX_PATCHES);
        int *seen = sec == SEC_PATCH ? &c->patch[n].header_line : &c->section_line[sec];
        if (*seen)
            return failw(c->err, &w, name, "duplicate section, first at line %d (allowed: each section once)",
                         *seen);
        *seen = c->line;
        return PL_OK;
    }
    const char *e = scan(t, "=:");
    if (*e != '=' && *e != ':')
        return failw(c->err, &w, shown, "not a key = value line (allowed: [section], key = value, "
                                        "or a comment line starting with ; or #)");
    return PL_OK;
}

/* One [damping] value into *d: alpha (1/s), beta (s), loss_factor (1) and zeta (a ratio, or a
 * comma-separated list of ratios, one per elastic mode) as numbers >= 0, modes a whole number
 * >= 0. On failure writes the reason and returns 1. */
static int parse_damping(pl_damping *d, int k, const char *value, char *why, size_t len)
{
    static const char *const units[DK_COUNT] = {"1/s", "s", "a ratio", "", "a ratio"};
    if (k == DK_MODES) {
        double v = 0.0;
        if (parse_value(value, GE0, "modes", &v, why, len)) return 1;
        if (v != floor(v) || v > 1e6) {
            snprintf(why, len, "not a whole number of modes (allowed: 0 to 1000000)");
            return 1;
        }
        d->n_modes = (int)v;
        return 0;
    }
    if (k != DK_ZETA || !strchr(value, ','))
        return parse_value(value, GE0, units[k], k == DK_ALPHA ? &d->alpha : k == DK_BETA ? &d->beta
                                                 : k == DK_ZETA  ? &d->zeta
                                                                 : &d->loss_factor,
                           why, len);
    int n = 0;
    char item[VALUE_MAX];
    for (const char *p = value;; n++) {
        const char *comma = strchr(p, ',');
        size_t l = comma ? (size_t)(comma - p) : strlen(p);
        if (n == PL_DAMPING_MAX_LIST) {
            snprintf(why, len, "more than %d ratios (allowed: at most %d, one per elastic mode)",
                     PL_DAMPING_MAX_LIST, PL_DAMPING_MAX_LIST);
            return 1;
        }
        while (l && is_blank((unsigned char)*p)) p++, l--;
        while (l && is_blank((unsigned char)p[l - 1])) l--;
        snprintf(item, sizeof item, "%.*s", (int)(l < sizeof item - 1 ? l : sizeof item - 1), p);
        char sub[PL_ERROR_LEN];
        if (parse_value(item, GE0, "a ratio", &d->zeta_list[n], sub, sizeof sub)) {
            snprintf(why, len, "ratio %d of the list: %.400s", n + 1, sub);
            return 1;
        }
        if (!comma) break;
        p = comma + 1;
    }
    d->n_zeta_list = n + 1;
    return 0;
}

/* inih's line reader: one line per call, counted; stops parsing (NULL) after an error. */
static char *read_line(char *str, int num, void *stream)
{
    load_ctx *c = stream;
    if (c->failed) return NULL;
    if (num < 4) {
        c->failed = 1;
        pl_fail(c->err, PL_E_INVALID, "%s: inih line buffer of %d bytes is too small", c->path, num);
        return NULL;
    }
    size_t total = 0, n = 0;
    int ch = EOF;
    while ((ch = getc(c->fp)) != EOF) {
        if (n < (size_t)num - 1) str[n++] = (char)ch;
        total++;
        if (ch == '\n') break;
    }
    if (ch == EOF && ferror(c->fp)) {
        c->read_errno = errno ? errno : EIO;
        return NULL;
    }
    if (total == 0) return NULL;
    str[n] = '\0';
    c->line++;
    size_t content = n;
    while (content > 0 && (str[content - 1] == '\n' || str[content - 1] == '\r')) content--;
    /* inih needs room for the line, "\r\n" and the terminator */
    if (total > (size_t)num - 1 || content > (size_t)num - 3) {
        where w = {c->path, c->line, NULL};
        char shown[64];
        snprintf(shown, sizeof shown, "%.40s...", str);
        failw(c->err, &w, shown, "line too long (allowed: at most %d characters per line)", num - 3);
        c->failed = 1;
        return NULL;
    }
    if (check_line(c, str)) {
        c->failed = 1;
        return NULL;
    }
    return str;
}

/* inih's handler: one key = value of the current line. Returns 1 to go on, 0 on error. */
static int on_value(void *user, const char *section, const char *name, const char *value)
{
    load_ctx *c = user;
    if (c->failed) return 0;
    where w = {c->path, c->line, NULL};
    char what[2 * VALUE_MAX + 80], why[PL_ERROR_LEN];
    if (!value) value = "";
    snprintf(what, sizeof what, "%s.%s = %s", section, name, value);
    enum section sec;
    int n;
    if (!*section || parse_section(section, strlen(section), &sec, &n)) {
        snprintf(what, sizeof what, "%s = %s", name, value);
        failw(c->err, &w, what, "key outside a known section (allowed: keys inside " SECTIONS_ALLOWED ")");
        c->failed = 1;
        return 0;
    }
    int bad = 0;
    if (sec == SEC_PATCH && !strcmp(name, "role")) {
        file_patch *fp = &c->patch[n];
        if (fp->role_line) {
            bad = 1;
            failw(c->err, &w, what, "duplicate key, first at line %d (allowed: each key once)", fp->role_line);
        } else if (parse_role(value, &fp->role, why, sizeof why)) {
            bad = 1;
            failw(c->err, &w, what, "%s", why);
        } else {
            fp->role_line = c->line;
        }
    } else if (sec == SEC_PATCH) {
        int which = !strcmp(name, "start") ? 0 : !strcmp(name, "end") ? 1 : -1;
        file_patch *fp = &c->patch[n];
        if (which < 0) {
            bad = 1;
            failw(c->err, &w, what, "unknown key (allowed: %s)", keys_allowed[sec]);
        } else if (fp->has[which]) {
            bad = 1;
            failw(c->err, &w, what, "duplicate key, first at line %d (allowed: each key once)",
                  fp->line[which]);
        } else if (parse_value(value, GE0, "m from the hub", &fp->v[which], why, sizeof why)) {
            bad = 1;
            failw(c->err, &w, what, "%s", why);
        } else {
            fp->has[which] = 1;
            fp->line[which] = c->line;
            copy_text(fp->text[which], value);
        }
    } else if (sec == SEC_MODEL) {
        if (strcmp(name, "stiffening")) {
            bad = 1;
            failw(c->err, &w, what, "unknown key (allowed: %s)", keys_allowed[sec]);
        } else if (c->stiffening_line) {
            bad = 1;
            failw(c->err, &w, what, "duplicate key, first at line %d (allowed: each key once)",
                  c->stiffening_line);
        } else if (strcmp(value, "on") && strcmp(value, "off")) {
            bad = 1;
            failw(c->err, &w, what, "not on or off (allowed: on, off; the geometric stiffening of "
                  "the rotating link)");
        } else {
            c->stiffening_line = c->line;
            c->stiffening = !strcmp(value, "on");
        }
    } else if (sec == SEC_DAMPING) {
        int k = 0;
        while (k < DK_COUNT && strcmp(name, damping_keys[k])) k++;
        if (k == DK_COUNT) {
            bad = 1;
            failw(c->err, &w, what, "unknown key (allowed: %s)", keys_allowed[sec]);
        } else if (c->damping_line[k]) {
            bad = 1;
            failw(c->err, &w, what, "duplicate key, first at line %d (allowed: each key once)", c->damping_line[k]);
        } else if (parse_damping(&c->damping, k, value, why, sizeof why)) {
            bad = 1;
            failw(c->err, &w, what, "%s", why);
        } else {
            c->damping_line[k] = c->line;
        }
    } else if (sec == SEC_PATCHES) {
        if (strcmp(name, "count")) {
            bad = 1;
            failw(c->err, &w, what, "unknown key (allowed: count)");
        } else if (c->count_line) {
            bad = 1;
            failw(c->err, &w, what, "duplicate key, first at line %d (allowed: each key once)", c->count_line);
        } else if (parse_count(value, PL_MAX_PATCHES, &c->count, why, sizeof why)) {
            bad = 1;
            failw(c->err, &w, what, "%s", why);
        } else {
            c->count_line = c->line;
            copy_text(c->count_text, value);
        }
    } else {
        int k = find_key(sec, name);
        double v;
        if (k < 0) {
            bad = 1;
            failw(c->err, &w, what, "unknown key (allowed: %s)", keys_allowed[sec]);
        } else if (c->key_line[k]) {
            bad = 1;
            failw(c->err, &w, what, "duplicate key, first at line %d (allowed: each key once)", c->key_line[k]);
        } else if (parse_value(value, keys[k].bound, keys[k].unit, &v, why, sizeof why)) {
            bad = 1;
            failw(c->err, &w, what, "%s", why);
        } else {
            *field(&c->q, k) = v;
            c->key_line[k] = c->line;
            copy_text(c->key_text[k], value);
        }
    }
    if (bad) c->failed = 1;
    return !bad;
}

/* Checks that need the whole file: patches, the piezo layers, the beam length. */
static pl_status check_file(load_ctx *c)
{
    char what[2 * VALUE_MAX + 80];
    int numbers[PL_MAX_PATCHES], n = 0;
    for (int i = 1; i <= PL_MAX_PATCHES; i++) {
        file_patch *fp = &c->patch[i];
        if (!fp->header_line) continue;
        for (int which = 0; which < 2; which++)
            if (!fp->has[which]) {
                where w = {c->path, fp->header_line, NULL};
                snprintf(what, sizeof what, "[patch.%d]", i);
                return failw(c->err, &w, what, "no %s (allowed: each [patch.N] sets start and end, in m)",
                             which ? "end" : "start");
            }
        numbers[n++] = i;
    }
    double L = c->q.length;
    if (c->count_line && c->count != n) {
        where w = {c->path, c->count_line, NULL};
        snprintf(what, sizeof what, "patches.count = %s", c->count_text);
        return failw(c->err, &w, what, "the file defines %d [patch.N] section%s (allowed: the number "
                     "of [patch.N] sections in the file)", n, n == 1 ? "" : "s");
    }
    if (n > 0 || c->count_line) {
        /* the file's patches, in the order of N, replace the earlier ones */
        c->q.n_patches = n;
        for (int k = 0; k < n; k++) {
            c->q.patch[k].x_start = c->patch[numbers[k]].v[0];
            c->q.patch[k].x_end = c->patch[numbers[k]].v[1];
            c->q.patch[k].role = c->patch[numbers[k]].role; /* actuator unless given */
        }
        int k, j;
        int problem = patch_problem(c->q.patch, n, L, &k, &j);
        if (problem) {
            file_patch *fp = &c->patch[numbers[k]];
            int which = problem == 3 ? 0 : 1;
            where w = {c->path, fp->line[which], NULL};
            snprintf(what, sizeof what, "patch.%d.%s = %s", numbers[k], which ? "end" : "start",
                     fp->text[which]);
            if (problem == 1)
                return failw(c->err, &w, what, "not after start = %s (allowed: start < end)", fp->text[0]);
            if (problem == 2)
                return failw(c->err, &w, what, "beyond the tip of the beam (allowed: 0 <= start < end <= "
                             "beam.length = %.15g m)", L);
            return failw(c->err, &w, what, "[patch.%d] = [%s, %s] overlaps [patch.%d] = [%s, %s] "
                         "(allowed: patches that do not overlap)", numbers[k], fp->text[0], fp->text[1],
                         numbers[j], c->patch[numbers[j]].text[0], c->patch[numbers[j]].text[1]);
        }
    } else if (c->key_line[K_LENGTH]) {
        int k, j;
        if (patch_problem(c->q.patch, c->q.n_patches, L, &k, &j) == 2) {
            where w = {c->path, c->key_line[K_LENGTH], NULL};
            snprintf(what, sizeof what, "beam.length = %s", c->key_text[K_LENGTH]);
            return failw(c->err, &w, what, "patch %d = [%.15g, %.15g] m would lie beyond the tip "
                         "(allowed: beam.length >= %.15g m, or define the patches with [patch.N])",
                         k + 1, c->q.patch[k].x_start, c->q.patch[k].x_end, max_end(&c->q));
        }
    }
    if (c->q.c1 + c->q.c2 <= 0.0 && c->q.n_patches > 0 && (c->key_line[K_C1] || c->key_line[K_C2])) {
        int k = c->key_line[K_C1] > c->key_line[K_C2] ? K_C1 : K_C2;
        where w = {c->path, c->key_line[k], NULL};
        snprintf(what, sizeof what, "piezo.%s = %s", keys[k].name, c->key_text[k]);
        return failw(c->err, &w, what, "no piezo layer left for the %d patches (allowed: "
                     "upper_thickness + lower_thickness > 0 m, or [patches] count = 0 for a bare "
                     "beam)", c->q.n_patches);
    }
    pl_error e = {0};
    if (pl_params_validate(&c->q, &e)) return pl_fail(c->err, e.status, "%s: %s", c->path, e.message);
    return PL_OK;
}

/* Reads the file into c (staged over c->q); with `whole`, also the checks of check_file. */
static pl_status load_file(load_ctx *c, const char *path, int whole, pl_error *err)
{
    c->path = path;
    c->err = err;
    c->fp = fopen(path, "r");
    if (!c->fp) return pl_fail(err, PL_E_IO, "%s: cannot read: %s", path, strerror(errno));
    int rc = ini_parse_stream(read_line, c, on_value, c);
    pl_status st = PL_OK;
    if (c->read_errno)
        st = pl_fail(err, PL_E_IO, "%s: cannot read: %s", path, strerror(c->read_errno));
    else if (c->failed)
        st = PL_E_INVALID;
    else if (rc == -2)
        st = pl_fail(err, PL_E_NOMEM, "%s: out of memory reading the parameter file", path);
    else if (rc != 0)
        st = pl_fail(err, PL_E_INVALID, "%s:%d: syntax error (allowed: [section], key = value, or a "
                     "comment line starting with ; or #)", path, rc);
    else if (whole)
        st = check_file(c);
    fclose(c->fp);
    return st;
}

pl_status pl_config_load(const char *path, pl_params *p, pl_error *err)
{
    if (!path || !p) return pl_fail(err, PL_E_INVALID, "pl_config_load: no file or no parameters");
    load_ctx *c = pl_calloc(1, sizeof *c);
    if (!c) return pl_fail(err, PL_E_NOMEM, "%s: out of memory reading the parameter file", path);
    c->q = *p;
    pl_status st = load_file(c, path, 1, err);
    if (st == PL_OK) *p = c->q;
    pl_free(c);
    return st;
}

/* The [damping] keys the file gave (line[k] != 0) over *o; a zeta list replaces a single zeta
 * and the other way round. */
static void apply_damping(const pl_damping *f, const int line[DK_COUNT], pl_damping *o)
{
    if (line[DK_ALPHA]) o->alpha = f->alpha;
    if (line[DK_BETA]) o->beta = f->beta;
    if (line[DK_MODES]) o->n_modes = f->n_modes;
    if (line[DK_LOSS]) o->loss_factor = f->loss_factor;
    if (line[DK_ZETA]) {
        o->zeta = f->n_zeta_list ? 0.0 : f->zeta;
        o->n_zeta_list = f->n_zeta_list;
        memcpy(o->zeta_list, f->zeta_list, sizeof o->zeta_list);
    }
}

pl_status pl_config_load_model(const char *path, pl_model_options *o, pl_error *err)
{
    if (!path || !o) return pl_fail(err, PL_E_INVALID, "pl_config_load_model: no file or no options");
    load_ctx *c = pl_calloc(1, sizeof *c);
    if (!c) return pl_fail(err, PL_E_NOMEM, "%s: out of memory reading the parameter file", path);
    pl_params_default(&c->q);
    pl_status st = load_file(c, path, 0, err);
    if (st == PL_OK && c->stiffening_line) o->stiffening = c->stiffening;
    if (st == PL_OK) apply_damping(&c->damping, c->damping_line, &o->damping);
    pl_free(c);
    return st;
}

/* ------------------------------------------------------------------------------------------ */
/* --set section.key=value                                                                      */
/* ------------------------------------------------------------------------------------------ */

static void trim(const char **s, size_t *len)
{
    while (*len && is_blank((unsigned char)**s)) (*s)++, (*len)--;
    while (*len && is_blank((unsigned char)(*s)[*len - 1])) (*len)--;
}

pl_status pl_config_set(pl_params *p, const char *assignment, pl_error *err)
{
    if (!p || !assignment) return pl_fail(err, PL_E_INVALID, "pl_config_set: no assignment");
    where w = {NULL, 0, assignment};
    const char *eq = strchr(assignment, '=');
    if (!eq) return failw(err, &w, NULL, "no '=' (allowed: section.key=value, e.g. beam.length=1.2)");
    const char *lhs = assignment, *rhs = eq + 1;
    size_t lhs_len = (size_t)(eq - assignment), rhs_len = strlen(rhs);
    trim(&lhs, &lhs_len);
    trim(&rhs, &rhs_len);
    char value[VALUE_MAX * 2], why[PL_ERROR_LEN];
    if (rhs_len >= sizeof value) return failw(err, &w, NULL, "value too long (allowed: a number or a patch role)");
    memcpy(value, rhs, rhs_len);
    value[rhs_len] = '\0';
    const char *dot = NULL;
    for (size_t i = 0; i < lhs_len; i++)
        if (lhs[i] == '.') dot = lhs + i;
    if (!dot) return failw(err, &w, NULL, "no section (allowed: section.key=value, e.g. beam.length=1.2)");
    size_t sec_len = (size_t)(dot - lhs), key_len = lhs_len - sec_len - 1;
    char key[64];
    if (key_len >= sizeof key) key_len = sizeof key - 1;
    memcpy(key, dot + 1, key_len);
    key[key_len] = '\0';
    enum section sec;
    int n;
    int bad = parse_section(lhs, sec_len, &sec, &n);
    if (bad) return failw(err, &w, NULL, "unknown section '%.*s' (allowed: hub, beam, piezo, payload, "
                          "patches, patch.1 to patch.%d)", (int)(sec_len < 60 ? sec_len : 60), lhs, PL_MAX_PATCHES);
    if (sec == SEC_MODEL || sec == SEC_DAMPING)
        return failw(err, &w, NULL, "a build option, not a parameter (allowed: the command's "
                     "option, e.g. --stiffening or --damping-beta, or [%s] in a parameter file)",
                     section_names[sec]);
    pl_params q = *p;
    if (sec == SEC_PATCHES) {
        int count;
        if (strcmp(key, "count"))
            return failw(err, &w, NULL, "unknown key (allowed: count)");
        if (parse_count(value, q.n_patches, &count, why, sizeof why)) {
            /* the count keeps the first patches; more cannot be made from nothing */
            return failw(err, &w, NULL, "%s; --set keeps the first patches, define new ones in a "
                         "parameter file", why);
        }
        q.n_patches = count;
    } else if (sec == SEC_PATCH) {
        int which = !strcmp(key, "start") ? 0 : !strcmp(key, "end") ? 1 : !strcmp(key, "role") ? 2
                    : !strcmp(key, "length") ? 3 : -1;
        if (which < 0) return failw(err, &w, NULL, "unknown key (allowed: start, end, role, length)");
        if (n > q.n_patches)
            return failw(err, &w, NULL, "no patch %d (allowed: patch.1 to patch.%d, the current "
                         "patches; define new ones in a parameter file)", n, q.n_patches);
        pl_patch *pt = &q.patch[n - 1];
        double v;
        if (which == 2) {
            if (parse_role(value, &pt->role, why, sizeof why)) return failw(err, &w, NULL, "%s", why);
        } else if (which == 3) { /* length: the end moves, x_end = x_start + length */
            if (parse_value(value, GT0, "m", &v, why, sizeof why)) return failw(err, &w, NULL, "%s", why);
            pt->x_end = pt->x_start + v;
        } else {
            if (parse_value(value, GE0, "m from the hub", &v, why, sizeof why))
                return failw(err, &w, NULL, "%s", why);
            if (which) pt->x_end = v;
            else pt->x_start = v;
        }
        if (pt->x_start >= pt->x_end)
            return failw(err, &w, NULL, "patch %d would be [%.15g, %.15g] (allowed: start < end)", n,
                         pt->x_start, pt->x_end);
        if (pt->x_end > q.length * END_SLACK)
            return failw(err, &w, NULL, "beyond the tip of the beam (allowed: 0 <= start < end <= "
                         "beam.length = %.15g m)", q.length);
        for (int j = 0; j < q.n_patches; j++)
            if (j != n - 1 && pt->x_start < q.patch[j].x_end && q.patch[j].x_start < pt->x_end)
                return failw(err, &w, NULL, "patch %d = [%.15g, %.15g] would overlap patch %d = "
                             "[%.15g, %.15g] (allowed: patches that do not overlap)", n, pt->x_start,
                             pt->x_end, j + 1, q.patch[j].x_start, q.patch[j].x_end);
    } else {
        int k = find_key(sec, key);
        if (k < 0)
            return failw(err, &w, NULL, "unknown key (allowed: %s)",
                         keys_allowed[sec]);
        double v;
        if (parse_value(value, keys[k].bound, keys[k].unit, &v, why, sizeof why))
            return failw(err, &w, NULL, "%s", why);
        *field(&q, k) = v;
        int pk, pj;
        if (k == K_LENGTH && patch_problem(q.patch, q.n_patches, v, &pk, &pj) == 2)
            return failw(err, &w, NULL, "patch %d = [%.15g, %.15g] m would lie beyond the tip "
                         "(allowed: beam.length >= %.15g m with the current patches)", pk + 1,
                         q.patch[pk].x_start, q.patch[pk].x_end, max_end(&q));
        if ((k == K_C1 || k == K_C2) && q.c1 + q.c2 <= 0.0 && q.n_patches > 0)
            return failw(err, &w, NULL, "no piezo layer left for the %d patches (allowed: "
                         "upper_thickness + lower_thickness > 0 m; for a bare beam set "
                         "patches.count=0 first)", q.n_patches);
    }
    pl_error e = {0};
    if (pl_params_validate(&q, &e)) return failw(err, &w, NULL, "%s", e.message);
    *p = q;
    return PL_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Writing                                                                                      */
/* ------------------------------------------------------------------------------------------ */

pl_status pl_config_write(const char *path, const pl_params *p, pl_error *err)
{
    if (!path || !p) return pl_fail(err, PL_E_INVALID, "pl_config_write: no file or no parameters");
    pl_status st = pl_params_validate(p, err);
    if (st) return st;
    pl_atomic_file f;
    st = pl_atomic_open(&f, path, err);
    if (st) return st;
    FILE *o = f.fp;
    fprintf(o, "; piezolink %s parameter file (SI units; README, Parameter files)\n", pl_version());
    int prev = -1;
    for (int k = 0; k < N_KEYS; k++) {
        if ((int)keys[k].sec != prev) {
            fprintf(o, "%s[%s]\n", prev < 0 ? "" : "\n", section_names[keys[k].sec]);
            prev = (int)keys[k].sec;
        }
        fprintf(o, "%s = %.17g ; %s\n", keys[k].name, get_field(p, k), keys[k].unit);
    }
    fprintf(o, "\n[patches]\ncount = %d\n", p->n_patches);
    for (int k = 0; k < p->n_patches; k++) {
        fprintf(o, "\n[patch.%d]\nstart = %.17g ; m\nend = %.17g ; m\n", k + 1, p->patch[k].x_start,
                p->patch[k].x_end);
        if (p->patch[k].role != PL_PATCH_ACTUATOR) /* the default is left implicit */
            fprintf(o, "role = %s\n", pl_patch_role_name(p->patch[k].role));
    }
    return pl_atomic_commit(&f, err);
}
