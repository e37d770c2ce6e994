/* libFuzzer harness: controller specs and the readers of controller files. The first line
 * chooses: "csv", "json" or "lti" feed the rest of the input, as a file's bytes, to the gain CSV
 * reader, the JSON reader with the gain's variables, or the JSON reader with the LTI's (then the
 * constructor checks them against a 2-mode AMM); any other first line is a spec given to
 * pl_controller_parse (except the file specs: the fuzzer never opens paths) and to
 * pl_reference_parse, a reference then set on a pd controller.
 * Contract checked: failure leaves *out NULL with a one-line message naming the file or
 * starting with the spec; success gives a block whose sizes fit the model, whose matrices are
 * finite, whose driven inputs exist and are distinct, and whose state names are usable. */
#include "fuzz_common.h"
#include "control_io.h"

#include <math.h>

static const pl_system *ctl_system(void)
{
    static pl_system *sys; /* built once, read-only after: shared by every input */
    if (!sys) {
        pl_params p;
        pl_params_default(&p);
        pl_model_options o;
        pl_model_options_default(&o);
        o.kind = PL_MODEL_AMM;
        o.size = 2;
        pl_error e;
        if (pl_system_build(&p, &o, &sys, &e) != PL_OK) abort();
    }
    return sys;
}

static void ctl_finite(const char *H, const char *what, const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) fuzz_fail(H, "non-finite entry", what);
}

static void ctl_check_block(const char *H, const pl_system *s, const pl_controller *c)
{
    int nq = pl_system_ndof(s), nu = pl_system_ninputs(s);
    if (c->nq != nq || c->nu != nu) fuzz_fail(H, "block built for another model", NULL);
    if (c->nm < 0 || c->nc < 0 || c->nd < 0 || c->nd > nu) fuzz_fail(H, "bad sizes", NULL);
    if (c->full_state != (c->Sx == NULL)) fuzz_fail(H, "Sx does not match full_state", NULL);
    if (c->full_state && c->nm != 2 * nq) fuzz_fail(H, "full state of the wrong size", NULL);
    if (!(c->Ts >= 0.0 && isfinite(c->Ts))) fuzz_fail(H, "bad sample time", NULL);
    size_t nm = (size_t)c->nm, nc = (size_t)c->nc, nd = (size_t)c->nd;
    if (c->Sx) ctl_finite(H, "Sx", c->Sx, nm * 2 * (size_t)nq);
    if (c->R)
        for (size_t i = 0; i < 2 * nm; i++)
            if (c->R[i] != 0.0 && c->R[i] != 1.0) fuzz_fail(H, "R is not made of 0 and 1", NULL);
    if ((nc > 0) != (c->Ac != NULL)) fuzz_fail(H, "Ac does not match nc", NULL);
    if (nc > 0) {
        ctl_finite(H, "Ac", c->Ac, nc * nc);
        ctl_finite(H, "Bc", c->Bc, nc * nm);
        ctl_finite(H, "Cc", c->Cc, nd * nc);
    }
    ctl_finite(H, "Dc", c->Dc, nd * nm);
    for (size_t j = 0; j < nd; j++) {
        if (c->in[j] < 0 || c->in[j] >= nu) fuzz_fail(H, "driven input out of range", NULL);
        for (size_t i = 0; i < j; i++)
            if (c->in[i] == c->in[j]) fuzz_fail(H, "an input driven twice", NULL);
    }
    if (pl_controller_nstates(c) != c->nc) fuzz_fail(H, "nstates differs from nc", NULL);
    for (int i = 0; i < c->nc; i++) {
        const char *n = pl_controller_state_name(c, i);
        size_t len = strnlen(n, PL_NAME_LEN);
        if (len == 0 || len >= PL_NAME_LEN || strpbrk(n, ",\n\r\" ")) fuzz_fail(H, "unusable state name", n);
    }
    if (pl_controller_state_name(c, c->nc)[0] != '\0') fuzz_fail(H, "a name beyond the states", NULL);
}

static void ctl_check_failure(const char *H, pl_status st, const pl_error *e, const pl_controller *c,
                              const char *prefix)
{
    fuzz_check_error(H, st, e);
    if (c) fuzz_fail(H, "failure left *out set", e->message);
    if (st != PL_E_INVALID && st != PL_E_NOMEM) fuzz_fail(H, "unexpected status", e->message);
    if (st == PL_E_INVALID && prefix && strncmp(e->message, prefix, strlen(prefix)) != 0)
        fuzz_fail(H, "message does not start with the spec or the file", e->message);
}

static void ctl_file(const char *H, const pl_system *s, int kind, const char *body, size_t len)
{
    static const char *file = "fuzz.in";
    pl_ctl_vars v;
    pl_error e = {0};
    pl_status st = kind == 0 ? pl_ctl_gain_csv_text(file, body, len, &v, &e)
                             : pl_ctl_json_text(file, body, len,
                                                kind == 1 ? pl_ctl_gain_names : pl_ctl_lti_names, &v, &e);
    if (st) {
        ctl_check_failure(H, st, &e, NULL, "fuzz.in");
        if (v.n != 0) fuzz_fail(H, "failure left variables", e.message);
        return;
    }
    for (int i = 0; i < v.n; i++) {
        const pl_ctl_var *x = &v.var[i];
        if (x->kind == PL_CTL_MATRIX) ctl_finite(H, x->name, x->v, (size_t)x->rows * (size_t)x->cols);
        if (x->kind == PL_CTL_NAMES)
            for (int k = 0; k < x->rows; k++)
                if (strnlen(x->str[k], PL_CTL_NAME) >= PL_CTL_NAME)
                    fuzz_fail(H, "unterminated name", x->name);
    }
    pl_controller *c = (pl_controller *)&c;
    e = (pl_error){0};
    st = kind == 2 ? pl_ctl_lti_from_vars(s, file, &v, &c, &e) : pl_ctl_gain_from_vars(s, file, &v, &c, &e);
    if (st)
        ctl_check_failure(H, st, &e, c, "fuzz.in");
    else {
        ctl_check_block(H, s, c);
        pl_controller_free(c);
    }
    pl_ctl_vars_free(&v);
}

static void ctl_spec(const char *H, const pl_system *s, const char *spec)
{
    char q[PL_CTL_QUOTE];
    const char *quoted = *spec ? pl_ctl_quote(spec, q) : NULL;
    if (strncmp(spec, "state-feedback:", 15) && strncmp(spec, "lti:", 4)) {
        pl_controller *c = (pl_controller *)&c;
        pl_error e = {0};
        pl_status st = pl_controller_parse(s, spec, &c, &e);
        if (st)
            ctl_check_failure(H, st, &e, c, quoted);
        else {
            ctl_check_block(H, s, c);
            pl_controller_free(c);
        }
    }
    pl_reference r = {PL_REF_STEP, 3.0, 1.0, 0.0}, keep = r;
    pl_error e = {0};
    pl_status st = pl_reference_parse(spec, &r, &e);
    if (st) {
        ctl_check_failure(H, st, &e, NULL, quoted);
        if (r.kind != keep.kind || r.angle != keep.angle || r.t0 != keep.t0 || r.duration != keep.duration)
            fuzz_fail(H, "failed reference parse changed *out", e.message);
        return;
    }
    if (r.kind != PL_REF_NONE && r.kind != PL_REF_STEP && r.kind != PL_REF_CYCLOID)
        fuzz_fail(H, "unknown kind", spec);
    if (!isfinite(r.angle) || !(r.t0 >= 0.0) || !isfinite(r.t0)) fuzz_fail(H, "bad angle or t0", spec);
    if (r.kind == PL_REF_CYCLOID && !(r.duration > 0.0 && isfinite(r.duration)))
        fuzz_fail(H, "bad duration", spec);
    /* a pd controller takes a maneuver that ends at its THETA_REF */
    char pd[96];
    snprintf(pd, sizeof pd, "pd:1,1,%.17g", r.angle);
    pl_controller *c = NULL;
    if (pl_controller_parse(s, pd, &c, &e) != PL_OK)
        fuzz_fail(H, "pd with the reference's angle refused", e.message);
    if (pl_controller_set_reference(c, &r, &e) != PL_OK)
        fuzz_fail(H, "a parsed reference refused", e.message);
    if (r.kind != PL_REF_NONE && (c->ref.kind != r.kind || c->ref.angle != r.angle || c->ref.t0 != r.t0))
        fuzz_fail(H, "reference not set", spec);
    pl_controller_free(c);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *H = "fuzz_controller";
    const pl_system *s = ctl_system();
    char *text = fuzz_cstring(data, size);
    size_t len = size > FUZZ_MAX_INPUT ? FUZZ_MAX_INPUT : size;
    char *nl = memchr(text, '\n', len);
    const char *body = nl ? nl + 1 : text + len;
    size_t body_len = (size_t)(text + len - body);
    if (nl) *nl = '\0';
    if (!strcmp(text, "csv"))
        ctl_file(H, s, 0, body, body_len);
    else if (!strcmp(text, "json"))
        ctl_file(H, s, 1, body, body_len);
    else if (!strcmp(text, "lti"))
        ctl_file(H, s, 2, body, body_len);
    else
        ctl_spec(H, s, text);
    free(text);
    return 0;
}
