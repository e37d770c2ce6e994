/* Status names, error messages and the allocator hook. */
#include "internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PL_STR_(x) #x
#define PL_STR(x) PL_STR_(x)
#ifndef PL_VERSION_STRING
#define PL_VERSION_STRING PL_STR(PL_VERSION_MAJOR) "." PL_STR(PL_VERSION_MINOR) "." PL_STR(PL_VERSION_PATCH)
#endif

const char *pl_version(void) { return PL_VERSION_STRING; }

const char *pl_status_name(pl_status s)
{
    switch (s) {
    case PL_OK: return "ok";
    case PL_E_INVALID: return "invalid input";
    case PL_E_NOMEM: return "out of memory";
    case PL_E_IO: return "input/output error";
    case PL_E_NUMERIC: return "numerical failure";
    case PL_E_SOLVER: return "integrator failure";
    case PL_E_INTERRUPTED: return "interrupted";
    case PL_E_EXTERNAL: return "external program failure";
    }
    return "unknown status";
}

pl_status pl_fail(pl_error *err, pl_status status, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
        err->status = status;
    }
    return status;
}

void pl_error_clear(pl_error *err)
{
    if (err) {
        err->status = PL_OK;
        err->message[0] = '\0';
    }
}

/* The allocator hook: process-wide by design (see pl_set_allocator). */
static pl_alloc_fn g_alloc;
static pl_free_fn g_free;
static void *g_alloc_user;

void pl_set_allocator(pl_alloc_fn alloc_fn, pl_free_fn free_fn, void *user)
{
    g_alloc = alloc_fn;
    g_free = free_fn;
    g_alloc_user = user;
}

void *pl_malloc(size_t size)
{
    if (size == 0) size = 1;
    return g_alloc ? g_alloc(size, g_alloc_user) : malloc(size);
}

void *pl_calloc(size_t count, size_t size)
{
    if (size != 0 && count > (size_t)-1 / size) return NULL;
    size_t bytes = count * size;
    void *p = pl_malloc(bytes);
    if (p && bytes > 0) memset(p, 0, bytes);
    return p;
}

void pl_free(void *p)
{
    if (!p) return;
    if (g_free) g_free(p, g_alloc_user);
    else free(p);
}

double *pl_dalloc(size_t count, pl_error *err)
{
    double *p = pl_calloc(count ? count : 1, sizeof(double));
    if (!p) pl_fail(err, PL_E_NOMEM, "out of memory allocating %zu values (%.3g MB)", count,
                    (double)count * 8.0 / 1e6);
    return p;
}
