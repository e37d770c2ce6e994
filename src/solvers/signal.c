/* Input signals u(t) for the time simulation: pulse, step, sine, linear chirp, piecewise-linear
 * table, zero. Strict parsing: every value must be a whole, finite number inside its range. */
#include "input_signal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum { SIG_ZERO, SIG_PULSE, SIG_STEP, SIG_SINE, SIG_CHIRP, SIG_TABLE } sig_kind;

struct pl_signal {
    sig_kind kind;
    double amp;     /* amplitude, in the unit of the input (N m, V, N) */
    double p[3];    /* pulse: duration s; step: t0 s; sine: f Hz, phase rad; chirp: f0, f1 Hz, T s */
    int n;          /* table rows */
    double *t, *v;  /* table times (s, strictly increasing) and values */
};

#define ALLOWED_ALL                                                                             \
    "0, pulse:AMP,DURATION, step:AMP[,T0], sine:AMP,FREQ_HZ[,PHASE_rad], chirp:AMP,F0,F1,DURATION, " \
    "table:FILE.csv"

static const struct {
    const char *prefix;
    sig_kind kind;
    int min_args, max_args;
    const char *names[4];
    const char *allowed;
} forms[] = {
    {"pulse:", SIG_PULSE, 2, 2, {"AMP", "DURATION"}, "pulse:AMP,DURATION with DURATION > 0"},
    {"step:", SIG_STEP, 1, 2, {"AMP", "T0"}, "step:AMP[,T0] with T0 >= 0"},
    {"sine:", SIG_SINE, 2, 3, {"AMP", "FREQ_HZ", "PHASE_rad"},
     "sine:AMP,FREQ_HZ[,PHASE_rad] with FREQ_HZ >= 0"},
    {"chirp:", SIG_CHIRP, 4, 4, {"AMP", "F0", "F1", "DURATION"},
     "chirp:AMP,F0,F1,DURATION with F0, F1 >= 0 Hz and DURATION > 0"},
};

static pl_signal *sig_new(sig_kind kind)
{
    pl_signal *s = pl_calloc(1, sizeof *s);
    if (s) s->kind = kind;
    return s;
}

void pl_signal_free(pl_signal *sig)
{
    if (!sig) return;
    pl_free(sig->t);
    pl_free(sig->v);
    pl_free(sig);
}

static pl_status parse_form(const char *spec, int f, pl_signal **out, pl_error *err)
{
    const char *args = spec + strlen(forms[f].prefix);
    double val[4] = {0.0, 0.0, 0.0, 0.0};
    int count = 0;
    const char *p = args;
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if (count >= forms[f].max_args)
            return pl_fail(err, PL_E_INVALID, "%s: too many values (allowed: %s)", spec,
                           forms[f].allowed);
        if (!pl_parse_number(p, len, &val[count]))
            return pl_fail(err, PL_E_INVALID, "%s: %s is not a number (allowed: %s)", spec,
                           forms[f].names[count], forms[f].allowed);
        count++;
        if (!comma) break;
        p = comma + 1;
    }
    if (count < forms[f].min_args)
        return pl_fail(err, PL_E_INVALID, "%s: %s is missing (allowed: %s)", spec,
                       forms[f].names[count], forms[f].allowed);
    pl_signal *s = sig_new(forms[f].kind);
    if (!s) return pl_fail(err, PL_E_NOMEM, "out of memory for the signal %s", spec);
    s->amp = val[0];
    const char *bad = NULL, *why = NULL;
    switch (s->kind) {
    case SIG_PULSE:
        s->p[0] = val[1];
        if (!(val[1] > 0.0)) bad = "DURATION", why = "must be > 0";
        break;
    case SIG_STEP:
        s->p[0] = count > 1 ? val[1] : 0.0;
        if (!(s->p[0] >= 0.0)) bad = "T0", why = "must be >= 0";
        break;
    case SIG_SINE:
        s->p[0] = val[1];
        s->p[1] = count > 2 ? val[2] : 0.0;
        if (!(val[1] >= 0.0)) bad = "FREQ_HZ", why = "must be >= 0";
        break;
    case SIG_CHIRP:
        s->p[0] = val[1];
        s->p[1] = val[2];
        s->p[2] = val[3];
        if (!(val[1] >= 0.0)) bad = "F0", why = "must be >= 0";
        else if (!(val[2] >= 0.0)) bad = "F1", why = "must be >= 0";
        else if (!(val[3] > 0.0)) bad = "DURATION", why = "must be > 0";
        break;
    default:
        break;
    }
    if (bad) {
        pl_signal_free(s);
        return pl_fail(err, PL_E_INVALID, "%s: %s %s (allowed: %s)", spec, bad, why,
                       forms[f].allowed);
    }
    *out = s;
    return PL_OK;
}

/* Appends (t, v) to the table, doubling its capacity as needed. */
static int table_push(pl_signal *s, int *cap, double t, double v)
{
    if (s->n == *cap) {
        int nc = *cap ? 2 * *cap : 16;
        double *nt = pl_calloc((size_t)nc, sizeof(double)), *nv = pl_calloc((size_t)nc, sizeof(double));
        if (!nt || !nv) {
            pl_free(nt);
            pl_free(nv);
            return 0;
        }
        if (s->n) {
            memcpy(nt, s->t, sizeof(double) * (size_t)s->n);
            memcpy(nv, s->v, sizeof(double) * (size_t)s->n);
        }
        pl_free(s->t);
        pl_free(s->v);
        s->t = nt;
        s->v = nv;
        *cap = nc;
    }
    s->t[s->n] = t;
    s->v[s->n] = v;
    s->n++;
    return 1;
}

static size_t trim_len(const char *p, size_t len)
{
    while (len > 0 && (p[len - 1] == ' ' || p[len - 1] == '\t' || p[len - 1] == '\r')) len--;
    return len;
}

pl_status pl_signal_table_from_text(const char *name, const char *text, size_t len,
                                    pl_signal **out, pl_error *err)
{
    *out = NULL;
    pl_signal *s = sig_new(SIG_TABLE);
    if (!s) return pl_fail(err, PL_E_NOMEM, "%s: out of memory for the table", name);
    int cap = 0, line = 0, content = 0;
    pl_status st = PL_OK;
    size_t pos = 0;
    while (pos < len && st == PL_OK) {
        const char *ln = text + pos;
        const char *nl = memchr(ln, '\n', len - pos);
        size_t ll = nl ? (size_t)(nl - ln) : len - pos;
        pos += ll + (nl ? 1 : 0);
        line++;
        size_t lead = 0;
        while (lead < ll && (ln[lead] == ' ' || ln[lead] == '\t')) lead++;
        ln += lead;
        ll = trim_len(ln, ll - lead);
        if (ll == 0 || ln[0] == '#') continue;
        content++;
        const char *comma = memchr(ln, ',', ll);
        double t = 0.0, v = 0.0;
        size_t l1 = trim_len(ln, comma ? (size_t)(comma - ln) : ll);
        int first_ok = pl_parse_number(ln, l1, &t);
        int ok = first_ok && comma && !memchr(comma + 1, ',', ll - (size_t)(comma - ln) - 1);
        if (ok) {
            const char *f2 = comma + 1;
            size_t l2 = ll - (size_t)(f2 - ln);
            while (l2 > 0 && (*f2 == ' ' || *f2 == '\t')) f2++, l2--;
            ok = pl_parse_number(f2, l2, &v);
        }
        if (!ok) {
            if (content == 1 && !first_ok) continue; /* the header line, e.g. "t_s,tau_Nm" */
            int shown = ll > 40 ? 40 : (int)ll;
            st = pl_fail(err, PL_E_INVALID,
                         "%s:%d: '%.*s%s': not a row t_s,value (allowed: two finite numbers "
                         "separated by a comma)",
                         name, line, shown, ln, ll > 40 ? "..." : "");
            break;
        }
        if (s->n > 0 && !(t > s->t[s->n - 1])) {
            st = pl_fail(err, PL_E_INVALID,
                         "%s:%d: t = %.17g: not after the previous time %.17g (allowed: strictly "
                         "increasing times)",
                         name, line, t, s->t[s->n - 1]);
            break;
        }
        if (!table_push(s, &cap, t, v))
            st = pl_fail(err, PL_E_NOMEM, "%s:%d: out of memory for the table", name, line);
    }
    if (st == PL_OK && s->n == 0)
        st = pl_fail(err, PL_E_INVALID, "%s: no data rows (allowed: rows t_s,value)", name);
    if (st) {
        pl_signal_free(s);
        return st;
    }
    *out = s;
    return PL_OK;
}

static pl_status read_table(const char *path, pl_signal **out, pl_error *err)
{
    if (!*path)
        return pl_fail(err, PL_E_INVALID, "table:: FILE is missing (allowed: table:FILE.csv)");
    FILE *f = fopen(path, "rb");
    if (!f) return pl_fail(err, PL_E_IO, "%s: cannot read: %s", path, strerror(errno));
    size_t cap = 4096, len = 0;
    char *buf = pl_malloc(cap);
    pl_status st = buf ? PL_OK : pl_fail(err, PL_E_NOMEM, "%s: out of memory", path);
    while (st == PL_OK) {
        if (len == cap) {
            char *nb = cap < ((size_t)1 << 40) ? pl_malloc(2 * cap) : NULL;
            if (!nb) {
                st = pl_fail(err, PL_E_NOMEM, "%s: out of memory", path);
                break;
            }
            memcpy(nb, buf, len);
            pl_free(buf);
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (got == 0) {
            if (ferror(f)) st = pl_fail(err, PL_E_IO, "%s: read failed", path);
            break;
        }
    }
    fclose(f);
    if (st == PL_OK) st = pl_signal_table_from_text(path, buf, len, out, err);
    pl_free(buf);
    return st;
}

pl_status pl_signal_parse(const char *spec, pl_signal **out, pl_error *err)
{
    *out = NULL;
    if (!spec) return pl_fail(err, PL_E_INVALID, "signal is missing (allowed: " ALLOWED_ALL ")");
    if (!strcmp(spec, "0")) {
        *out = sig_new(SIG_ZERO);
        return *out ? PL_OK : pl_fail(err, PL_E_NOMEM, "out of memory for a signal");
    }
    if (!strncmp(spec, "table:", 6)) return read_table(spec + 6, out, err);
    for (int f = 0; f < (int)(sizeof forms / sizeof forms[0]); f++)
        if (!strncmp(spec, forms[f].prefix, strlen(forms[f].prefix)))
            return parse_form(spec, f, out, err);
    return pl_fail(err, PL_E_INVALID, "%s: unknown signal (allowed: " ALLOWED_ALL ")", spec);
}

/* Index of the table interval [t_i, t_i+1] that contains x (-1 before, n-1 after). */
static int table_interval(const pl_signal *s, double x)
{
    if (x < s->t[0]) return -1;
    if (x >= s->t[s->n - 1]) return s->n - 1;
    int lo = 0, hi = s->n - 1; /* t[lo] <= x < t[hi] */
    while (hi - lo > 1) {
        int m = lo + (hi - lo) / 2;
        if (s->t[m] <= x) lo = m;
        else hi = m;
    }
    return lo;
}

double pl_signal_eval_piece(const pl_signal *sig, double t, double mid)
{
    if (!sig) return 0.0;
    switch (sig->kind) {
    case SIG_ZERO: return 0.0;
    case SIG_PULSE: return (mid >= 0.0 && mid < sig->p[0]) ? sig->amp : 0.0;
    case SIG_STEP: return mid >= sig->p[0] ? sig->amp : 0.0;
    case SIG_SINE: return mid >= 0.0 ? sig->amp * sin(2.0 * PL_PI * sig->p[0] * t + sig->p[1]) : 0.0;
    case SIG_CHIRP: {
        /* linear chirp: instantaneous frequency f0 + (f1 - f0) t / T, Hz, for 0 <= t < T */
        if (!(mid >= 0.0 && mid < sig->p[2])) return 0.0;
        double ph = 2.0 * PL_PI * (sig->p[0] * t + 0.5 * (sig->p[1] - sig->p[0]) * t * t / sig->p[2]);
        return sig->amp * sin(ph);
    }
    case SIG_TABLE: {
        int i = table_interval(sig, mid);
        if (i < 0) return sig->v[0];
        if (i >= sig->n - 1) return sig->v[sig->n - 1];
        /* (1 - a) v_i + a v_i+1: exact at the knots, no overflow of v_i+1 - v_i */
        double a = (t - sig->t[i]) / (sig->t[i + 1] - sig->t[i]);
        return (1.0 - a) * sig->v[i] + a * sig->v[i + 1];
    }
    }
    return 0.0;
}

double pl_signal_eval(const pl_signal *sig, double t) { return pl_signal_eval_piece(sig, t, t); }

int pl_signal_breaks(const pl_signal *sig, double t0, double t1, double *times, int max)
{
    if (!sig) return 0;
    int n = 0;
#define PL_ADD_BREAK(x)                                           \
    do {                                                          \
        double b_ = (x);                                          \
        if (b_ > t0 && b_ < t1) {                                 \
            if (times && n < max) times[n] = b_;                  \
            n++;                                                  \
        }                                                         \
    } while (0)
    switch (sig->kind) {
    case SIG_PULSE: PL_ADD_BREAK(sig->p[0]); break;
    case SIG_STEP: PL_ADD_BREAK(sig->p[0]); break;
    case SIG_CHIRP: PL_ADD_BREAK(sig->p[2]); break;
    case SIG_TABLE:
        for (int i = 0; i < sig->n; i++) PL_ADD_BREAK(sig->t[i]);
        break;
    default: break;
    }
#undef PL_ADD_BREAK
    return n;
}

pl_sigform pl_signal_form(const pl_signal *sig, double t0, double mid, double c[3])
{
    c[0] = c[1] = c[2] = 0.0;
    if (!sig) return PL_SIGFORM_LINEAR;
    switch (sig->kind) {
    case SIG_SINE:
        if (!(mid >= 0.0)) return PL_SIGFORM_LINEAR;
        c[0] = sig->amp;
        c[1] = 2.0 * PL_PI * sig->p[0];
        c[2] = c[1] * t0 + sig->p[1];
        return PL_SIGFORM_SINE;
    case SIG_CHIRP: {
        if (!(mid >= 0.0 && mid < sig->p[2])) return PL_SIGFORM_LINEAR;
        double w0 = 2.0 * PL_PI * sig->p[0], k = 2.0 * PL_PI * (sig->p[1] - sig->p[0]) / sig->p[2];
        double ph = w0 * t0 + 0.5 * k * t0 * t0, w = w0 + k * t0;
        double wm = 2.0 * PL_PI * fmax(sig->p[0], sig->p[1]), ka = fabs(k);
        c[0] = sig->amp * sin(ph);
        c[1] = sig->amp * cos(ph) * w;
        /* (sin phi)'''' with phi'' = k, phi''' = 0: phi'^4 + 6 phi'^2 k + 3 k^2 bounds it */
        c[2] = (wm * wm * wm * wm + 6.0 * wm * wm * ka + 3.0 * ka * ka);
        return PL_SIGFORM_SMOOTH;
    }
    case SIG_TABLE: {
        int i = table_interval(sig, mid);
        if (i < 0) c[0] = sig->v[0];
        else if (i >= sig->n - 1) c[0] = sig->v[sig->n - 1];
        else {
            double dt = sig->t[i + 1] - sig->t[i], a = (t0 - sig->t[i]) / dt;
            c[0] = (1.0 - a) * sig->v[i] + a * sig->v[i + 1];
            c[1] = sig->v[i + 1] / dt - sig->v[i] / dt;
        }
        return PL_SIGFORM_LINEAR;
    }
    default:
        c[0] = pl_signal_eval_piece(sig, t0, mid); /* zero, pulse, step: constant on the piece */
        return PL_SIGFORM_LINEAR;
    }
}
