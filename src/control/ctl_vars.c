/* The named variables of a controller file (a matrix or a list of names each), as the .mat,
 * .json and .csv readers deliver them. */
#include "control_io.h"

#include <stdio.h>
#include <string.h>

const char *const pl_ctl_gain_names[] = {"K", "state_names", "input_names", NULL};
const char *const pl_ctl_lti_names[] = {"Ac",     "Bc",      "Cc",          "Dc", "Ts",
                                        "inputs", "outputs", "state_names", NULL};

void pl_ctl_vars_free(pl_ctl_vars *v)
{
    for (int i = 0; i < v->n; i++) {
        pl_free(v->var[i].v);
        pl_free(v->var[i].str);
    }
    memset(v, 0, sizeof *v);
}

const pl_ctl_var *pl_ctl_vars_find(const pl_ctl_vars *v, const char *name)
{
    for (int i = 0; i < v->n; i++)
        if (!strcmp(v->var[i].name, name)) return &v->var[i];
    return NULL;
}

pl_ctl_var *pl_ctl_vars_add(pl_ctl_vars *v, const char *file, const char *name, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    if (pl_ctl_vars_find(v, name)) {
        pl_fail(err, PL_E_INVALID, "%s: %s is given twice (allowed: each variable once)",
                pl_ctl_quote(file, q), name);
        return NULL;
    }
    if (v->n >= PL_CTL_MAX_VARS || strlen(name) >= PL_CTL_NAME) {
        pl_fail(err, PL_E_INVALID, "%s: too many variables", pl_ctl_quote(file, q));
        return NULL;
    }
    pl_ctl_var *x = &v->var[v->n++];
    memset(x, 0, sizeof *x);
    snprintf(x->name, sizeof x->name, "%s", name);
    return x;
}

const char *pl_ctl_names_list(const char *const *allowed, char *buf, size_t len)
{
    size_t n = 0;
    buf[0] = '\0';
    for (int i = 0; allowed[i] && n < len; i++) {
        int w = snprintf(buf + n, len - n, "%s%s", i ? ", " : "", allowed[i]);
        if (w < 0) break;
        n += (size_t)w;
    }
    return buf;
}
