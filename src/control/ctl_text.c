/* Text helpers of the controller constructors: safe quoting in messages, strict numbers, whole
 * files. */
#define _POSIX_C_SOURCE 200809L /* strnlen */
#include "control_io.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *pl_ctl_quote_n(const char *text, size_t len, char buf[PL_CTL_QUOTE])
{
    size_t n = 0;
    for (size_t i = 0; i < len && n < 60; i++) {
        unsigned char ch = (unsigned char)text[i];
        buf[n++] = ch >= 32 && ch < 127 ? (char)ch : '?';
    }
    if (len > 60) {
        memcpy(buf + n, "...", 3);
        n += 3;
    }
    buf[n] = '\0';
    return buf;
}

const char *pl_ctl_quote(const char *text, char buf[PL_CTL_QUOTE])
{
    if (!text) text = "(null)";
    size_t len = strnlen(text, 61);
    return pl_ctl_quote_n(text, len, buf);
}

int pl_ctl_blank(const char *text, size_t len)
{
    for (size_t i = 0; i < len; i++)
        if (!(text[i] == ' ' || text[i] == '\t' || text[i] == '\r' || text[i] == '\n')) return 0;
    return 1;
}

#define PL_CTL_MAX_FILE ((size_t)1 << 30)

pl_status pl_ctl_read_file(const char *path, char **text, size_t *len, pl_error *err)
{
    char q[PL_CTL_QUOTE];
    *text = NULL;
    *len = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return pl_fail(err, PL_E_IO, "%s: cannot read: %s", pl_ctl_quote(path, q), strerror(errno));
    size_t cap = 4096, n = 0;
    char *buf = pl_malloc(cap + 1);
    pl_status st = buf ? PL_OK : pl_fail(err, PL_E_NOMEM, "%s: out of memory", pl_ctl_quote(path, q));
    while (st == PL_OK) {
        if (n == cap) {
            if (cap >= PL_CTL_MAX_FILE) {
                st = pl_fail(err, PL_E_INVALID,
                             "%s: larger than 1 GiB (allowed: a controller file up to 1 GiB)",
                             pl_ctl_quote(path, q));
                break;
            }
            char *nb = pl_malloc(2 * cap + 1);
            if (!nb) {
                st = pl_fail(err, PL_E_NOMEM, "%s: out of memory", pl_ctl_quote(path, q));
                break;
            }
            memcpy(nb, buf, n);
            pl_free(buf);
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            if (ferror(f))
                st = pl_fail(err, PL_E_IO, "%s: cannot read: %s", pl_ctl_quote(path, q), strerror(errno));
            break;
        }
    }
    fclose(f);
    if (st) {
        pl_free(buf);
        return st;
    }
    buf[n] = '\0';
    *text = buf;
    *len = n;
    return PL_OK;
}
