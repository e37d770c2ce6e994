/* The parameter sets of `piezolink sweep`: the --vary grammar and the grid's product, the CSV
 * of sets, the keys a sweep may vary, and a set applied over the base parameters. */
#define _POSIX_C_SOURCE 200809L
#include "sweep.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The numeric keys of --set (pl_config_set) and the patch keys of a sweep. */
static const char *const sweep_scalar_keys[] = {
    "hub.inertia", "hub.radius", "beam.length", "beam.thickness", "beam.width", "beam.density",
    "beam.c11", "piezo.upper_thickness", "piezo.lower_thickness", "piezo.density", "piezo.c11",
    "piezo.mu33", "piezo.beta22", "piezo.h12", "payload.mass"};
#define SWEEP_N_SCALAR ((int)(sizeof sweep_scalar_keys / sizeof sweep_scalar_keys[0]))
#define SWEEP_KEYS_ALLOWED "hub.inertia, hub.radius, beam.length|thickness|width|density|c11, " \
    "piezo.upper_thickness|lower_thickness|density|c11|mu33|beta22|h12, payload.mass, " \
    "patch.N.start|end|length with N = 1 to " CLI_STR(PL_MAX_PATCHES)

enum { SWEEP_PATCH_START = 0, SWEEP_PATCH_END = 1, SWEEP_PATCH_LENGTH = 2 };

/* patch.N.start|end|length: returns the field and sets *n (1-based), or -1. */
static int sweep_patch_key(const char *key, int *n)
{
    if (strncmp(key, "patch.", 6) != 0) return -1;
    const char *p = key + 6;
    if (*p < '1' || *p > '9') return -1;
    int v = 0;
    while (*p >= '0' && *p <= '9' && v <= PL_MAX_PATCHES) v = 10 * v + (*p++ - '0');
    if (v > PL_MAX_PATCHES || *p != '.') return -1;
    *n = v;
    p++;
    return !strcmp(p, "start") ? SWEEP_PATCH_START : !strcmp(p, "end") ? SWEEP_PATCH_END : !strcmp(p, "length") ? SWEEP_PATCH_LENGTH : -1;
}

int sweep_key_check(const char *where, const char *key)
{
    int n;
    for (int k = 0; k < SWEEP_N_SCALAR; k++)
        if (!strcmp(key, sweep_scalar_keys[k])) return CLI_OK;
    if (sweep_patch_key(key, &n) >= 0) return CLI_OK;
    return cli_fail(CLI_USAGE, "%s: unknown key '%s' (allowed: %s)", where, key, SWEEP_KEYS_ALLOWED);
}

/* The whole token s[0..n) as a finite number. */
static int sweep_token(const char *s, size_t n, double *out)
{
    char buf[64];
    while (n && (*s == ' ' || *s == '\t')) s++, n--;
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t')) n--;
    if (n == 0 || n >= sizeof buf) return 1;
    memcpy(buf, s, n);
    buf[n] = '\0';
    for (size_t i = 0; i < n; i++) /* no hex floats, nan or inf spelled out */
        if (!strchr("0123456789+-.eE", buf[i])) return 1;
    char *end = NULL;
    errno = 0;
    double v = strtod(buf, &end);
    if (*end || errno == ERANGE || !isfinite(v)) return 1;
    *out = v;
    return 0;
}

const char *sweep_number(double v, char buf[40])
{
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(buf, 40, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) break;
    }
    return buf;
}

void sweep_sets_free(sweep_sets *s)
{
    free(s->v);
    s->v = NULL;
    for (int k = 0; k < SWEEP_MAX_KEYS; k++) {
        free(s->axis[k]);
        s->axis[k] = NULL;
    }
}

int sweep_vary_parse(const char *arg, char key[SWEEP_KEY_LEN], double **values, long *count)
{
    static const char *const form = "allowed: KEY=START:STOP[:lin|log]:COUNT";
    *values = NULL;
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg) return cli_fail(CLI_USAGE, "--vary %s: no KEY= (%s)", arg, form);
    size_t kl = (size_t)(eq - arg);
    if (kl >= SWEEP_KEY_LEN)
        return cli_fail(CLI_USAGE, "--vary %s: unknown key '%.*s' (allowed: %s)", arg, (int)kl, arg, SWEEP_KEYS_ALLOWED);
    char k[SWEEP_KEY_LEN];
    memcpy(k, arg, kl);
    k[kl] = '\0';
    if (sweep_key_check("--vary", k)) return CLI_USAGE;
    const char *f[5];
    size_t fl[5];
    int nf = 0;
    for (const char *p = eq + 1;; nf++) {
        const char *c = strchr(p, ':');
        if (nf == 4) return cli_fail(CLI_USAGE, "--vary %s: too many ':' fields (%s)", arg, form);
        f[nf] = p;
        fl[nf] = c ? (size_t)(c - p) : strlen(p);
        if (!c) {
            nf++;
            break;
        }
        p = c + 1;
    }
    if (nf < 3) return cli_fail(CLI_USAGE, "--vary %s: %d ':' field%s (%s)", arg, nf, nf == 1 ? "" : "s", form);
    int log = 0;
    if (nf == 4) {
        if (fl[2] == 3 && !strncmp(f[2], "log", 3)) log = 1;
        else if (!(fl[2] == 3 && !strncmp(f[2], "lin", 3)))
            return cli_fail(CLI_USAGE, "--vary %s: spacing '%.*s' (allowed: lin, log)", arg, (int)fl[2], f[2]);
    }
    double a, b, cnt;
    if (sweep_token(f[0], fl[0], &a))
        return cli_fail(CLI_USAGE, "--vary %s: START = '%.*s' is not a finite number (%s)", arg, (int)fl[0], f[0], form);
    if (sweep_token(f[1], fl[1], &b))
        return cli_fail(CLI_USAGE, "--vary %s: STOP = '%.*s' is not a finite number (%s)", arg, (int)fl[1], f[1], form);
    const char *cf = f[nf - 1];
    size_t cl = fl[nf - 1];
    if (sweep_token(cf, cl, &cnt) || cnt != floor(cnt) || cnt < 1 || cnt > (double)SWEEP_MAX_COUNT)
        return cli_fail(CLI_USAGE, "--vary %s: COUNT = '%.*s' (allowed: a whole number from 1 to %ld)", arg, (int)cl,
                        cf, SWEEP_MAX_COUNT);
    long n = (long)cnt;
    if (n == 1 && a != b)
        return cli_fail(CLI_USAGE, "--vary %s: COUNT = 1 with START != STOP (allowed: START = STOP for one value)", arg);
    if (log && (a == 0.0 || b == 0.0 || (a < 0) != (b < 0)))
        return cli_fail(CLI_USAGE, "--vary %s: log spacing from %.17g to %.17g (allowed: START and STOP nonzero, of "
                        "one sign)", arg, a, b);
    double *v = malloc((size_t)n * sizeof(double));
    if (!v) return cli_fail(CLI_RUNTIME, "--vary %s: out of memory for %ld values", arg, n);
    for (long i = 0; i < n; i++) {
        double t = n > 1 ? (double)i / (double)(n - 1) : 0.0;
        v[i] = log ? a * pow(b / a, t) : a + (b - a) * t;
    }
    v[0] = a; /* both ends exact */
    v[n - 1] = b;
    for (long i = 0; i < n; i++)
        if (!isfinite(v[i])) {
            free(v);
            return cli_fail(CLI_USAGE, "--vary %s: value %ld is not finite (allowed: a range of finite numbers)", arg,
                            i + 1);
        }
    memcpy(key, k, kl + 1);
    *values = v;
    *count = n;
    return CLI_OK;
}

int sweep_grid_add(sweep_sets *s, const char *key, double *values, long count)
{
    for (int k = 0; k < s->nkeys; k++)
        if (!strcmp(s->key[k], key)) {
            free(values);
            return cli_fail(CLI_USAGE, "--vary %s: the key is varied twice (allowed: each key once)", key);
        }
    if (s->nkeys >= SWEEP_MAX_KEYS) {
        free(values);
        return cli_fail(CLI_USAGE, "--vary %s: more than %d keys (allowed: at most %d --vary)", key, SWEEP_MAX_KEYS,
                        SWEEP_MAX_KEYS);
    }
    long total = s->nkeys ? s->nsets : 1;
    if (total > SWEEP_MAX_SETS / count) {
        free(values);
        return cli_fail(CLI_USAGE, "--vary %s: the grid would hold more than %ld sets (allowed: a product of the "
                        "counts up to %ld)", key, SWEEP_MAX_SETS, SWEEP_MAX_SETS);
    }
    s->axis[s->nkeys] = values;
    s->count[s->nkeys] = count;
    snprintf(s->key[s->nkeys], SWEEP_KEY_LEN, "%s", key);
    s->nkeys++;
    s->nsets = total * count;
    return CLI_OK;
}

int sweep_grid_expand(sweep_sets *s)
{
    free(s->v);
    s->v = malloc((size_t)s->nsets * (size_t)s->nkeys * sizeof(double));
    if (!s->v) return cli_fail(CLI_RUNTIME, "out of memory for %ld parameter sets", s->nsets);
    for (long i = 0; i < s->nsets; i++) {
        long r = i; /* the last key varies fastest */
        for (int k = s->nkeys - 1; k >= 0; k--) {
            s->v[i * s->nkeys + k] = s->axis[k][r % s->count[k]];
            r /= s->count[k];
        }
    }
    return CLI_OK;
}

/* ---- CSV of sets ----------------------------------------------------------------------------- */

#define SWEEP_CSV_FORM "allowed: a header line of keys, then one line of numbers per set"

int sweep_csv_parse(const char *text, size_t len, const char *name, sweep_sets *s)
{
    memset(s, 0, sizeof *s);
    long cap = 0, line = 0;
    int have_header = 0;
    for (size_t pos = 0; pos < len;) {
        const char *l = text + pos;
        const char *nl = memchr(l, '\n', len - pos);
        size_t n = nl ? (size_t)(nl - l) : len - pos;
        pos += n + 1;
        line++;
        if (n && l[n - 1] == '\r') n--;
        size_t b = 0;
        while (b < n && (l[b] == ' ' || l[b] == '\t')) b++;
        if (b == n || l[b] == '#') continue;
        if (memchr(l, '\0', n)) {
            sweep_sets_free(s);
            return cli_fail(CLI_USAGE, "%s:%ld: a NUL byte (allowed: text)", name, line);
        }
        int field = 0;
        if (have_header && s->nsets >= SWEEP_MAX_SETS) {
            sweep_sets_free(s);
            return cli_fail(CLI_USAGE, "%s:%ld: more than %ld sets (allowed: at most %ld rows)", name, line,
                            SWEEP_MAX_SETS, SWEEP_MAX_SETS);
        }
        if (have_header && s->nsets == cap) {
            long nc = cap ? 2 * cap : 64;
            double *v = realloc(s->v, (size_t)nc * (size_t)s->nkeys * sizeof(double));
            if (!v) {
                sweep_sets_free(s);
                return cli_fail(CLI_RUNTIME, "%s: out of memory for %ld sets", name, nc);
            }
            s->v = v;
            cap = nc;
        }
        for (size_t f = 0;; field++) {
            const char *c = memchr(l + f, ',', n - f);
            size_t e = c ? (size_t)(c - l) : n, fb = f, fe = e;
            while (fb < fe && (l[fb] == ' ' || l[fb] == '\t')) fb++;
            while (fe > fb && (l[fe - 1] == ' ' || l[fe - 1] == '\t')) fe--;
            if (!have_header) {
                char where[300];
                snprintf(where, sizeof where, "%s:%ld", name, line);
                if (field >= SWEEP_MAX_KEYS) {
                    sweep_sets_free(s);
                    return cli_fail(CLI_USAGE, "%s: more than %d columns (allowed: at most %d keys)", where,
                                    SWEEP_MAX_KEYS, SWEEP_MAX_KEYS);
                }
                char k[SWEEP_KEY_LEN];
                size_t kl = fe - fb;
                if (kl == 0 || kl >= SWEEP_KEY_LEN) {
                    sweep_sets_free(s);
                    return cli_fail(CLI_USAGE, "%s: column %d: unknown key '%.*s' (allowed: %s)", where, field + 1,
                                    (int)(kl > 40 ? 40 : kl), l + fb, SWEEP_KEYS_ALLOWED);
                }
                memcpy(k, l + fb, kl);
                k[kl] = '\0';
                if (sweep_key_check(where, k)) {
                    sweep_sets_free(s);
                    return CLI_USAGE;
                }
                for (int j = 0; j < field; j++)
                    if (!strcmp(s->key[j], k)) {
                        sweep_sets_free(s);
                        return cli_fail(CLI_USAGE, "%s: key '%s' in columns %d and %d (allowed: each key once)",
                                        where, k, j + 1, field + 1);
                    }
                memcpy(s->key[field], k, kl + 1);
                s->nkeys = field + 1;
            } else if (field < s->nkeys) {
                double v;
                if (sweep_token(l + fb, fe - fb, &v)) {
                    int w = (int)(fe - fb > 40 ? 40 : fe - fb);
                    cli_fail(CLI_USAGE, "%s:%ld: %s = '%.*s': not a finite number (allowed: a finite number)", name,
                             line, s->key[field], w, l + fb);
                    sweep_sets_free(s);
                    return CLI_USAGE;
                }
                s->v[s->nsets * s->nkeys + field] = v;
            }
            if (!c) break;
            f = e + 1;
        }
        if (!have_header) {
            have_header = 1;
            continue;
        }
        if (field + 1 != s->nkeys) {
            cli_fail(CLI_USAGE, "%s:%ld: %d value%s for %d key%s (allowed: one value per column of the header)",
                     name, line, field + 1, field ? "s" : "", s->nkeys, s->nkeys == 1 ? "" : "s");
            sweep_sets_free(s);
            return CLI_USAGE;
        }
        s->nsets++;
    }
    if (!have_header) return cli_fail(CLI_USAGE, "%s: no header line (%s)", name, SWEEP_CSV_FORM);
    if (s->nsets == 0) {
        sweep_sets_free(s);
        return cli_fail(CLI_USAGE, "%s: no parameter sets after the header (%s)", name, SWEEP_CSV_FORM);
    }
    return CLI_OK;
}

int sweep_csv_load(const char *path, sweep_sets *s)
{
    FILE *f = fopen(path, "rb");
    if (!f) return cli_fail(CLI_USAGE, "--from-csv %s: cannot read: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    for (size_t r; buf && (r = fread(buf + n, 1, cap - n, f)) > 0;) {
        n += r;
        if (n == cap) {
            char *nb = realloc(buf, cap * 2);
            if (!nb) free(buf);
            buf = nb;
            cap *= 2;
        }
    }
    int bad = ferror(f);
    int err = errno;
    fclose(f);
    if (!buf) return cli_fail(CLI_RUNTIME, "--from-csv %s: out of memory", path);
    if (bad) {
        free(buf);
        return cli_fail(CLI_USAGE, "--from-csv %s: cannot read: %s", path, strerror(err));
    }
    int rc = sweep_csv_parse(buf, n, path, s);
    free(buf);
    return rc;
}

/* ---- A set over the base parameters ------------------------------------------------------- */

int sweep_check_patches(const sweep_sets *s, const pl_params *base)
{
    for (int k = 0; k < s->nkeys; k++) {
        int n;
        if (sweep_patch_key(s->key[k], &n) >= 0 && n > base->n_patches)
            return cli_fail(CLI_USAGE, "sweep: key '%s': no patch %d (allowed: patch.1 to patch.%d, the patches of "
                            "-c and --set)", s->key[k], n, base->n_patches);
    }
    return CLI_OK;
}

pl_status sweep_apply(const pl_params *base, const sweep_sets *s, long i, pl_params *out, pl_error *e)
{
    pl_params q = *base;
    const double *v = s->v + i * s->nkeys;
    double len[PL_MAX_PATCHES + 1];
    unsigned char has_len[PL_MAX_PATCHES + 1] = {0};
    for (int k = 0; k < s->nkeys; k++) {
        int n, which = sweep_patch_key(s->key[k], &n);
        if (which < 0) continue;
        if (n > q.n_patches) {
            char b[40];
            snprintf(e->message, sizeof e->message, "%s = %s: no patch %d (allowed: patch.1 to patch.%d)",
                     s->key[k], sweep_number(v[k], b), n, q.n_patches);
            return e->status = PL_E_INVALID;
        }
        if (which == SWEEP_PATCH_START) q.patch[n - 1].x_start = v[k];
        else if (which == SWEEP_PATCH_END) q.patch[n - 1].x_end = v[k];
        else has_len[n] = 1, len[n] = v[k];
    }
    for (int n = 1; n <= q.n_patches; n++)
        if (has_len[n]) {
            if (!(len[n] > 0.0)) {
                char b[40];
                snprintf(e->message, sizeof e->message, "patch.%d.length = %s: out of range (allowed: > 0 m)", n,
                         sweep_number(len[n], b));
                return e->status = PL_E_INVALID;
            }
            q.patch[n - 1].x_end = q.patch[n - 1].x_start + len[n];
        }
    for (int k = 0; k < s->nkeys; k++) {
        int n;
        if (sweep_patch_key(s->key[k], &n) >= 0) continue;
        char a[SWEEP_KEY_LEN + 40], b[40];
        snprintf(a, sizeof a, "%s=%s", s->key[k], sweep_number(v[k], b));
        if (pl_config_set(&q, a, e)) return e->status;
    }
    pl_error ve = {0};
    if (pl_params_validate(&q, &ve)) {
        snprintf(e->message, sizeof e->message, "%.*s", PL_ERROR_LEN - 1, ve.message);
        return e->status = ve.status;
    }
    *out = q;
    return PL_OK;
}
