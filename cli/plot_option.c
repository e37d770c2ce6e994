/* The --plot option shared by simulate, bode, modes and eig: the extension, and the figure's
 * file names beside -o. */
#define _DEFAULT_SOURCE
#include "cli.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

/* --plot FILE: the extension chooses the format. */
int cli_check_plot_path(const char *path)
{
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    if (dot && (!slash || dot > slash) &&
        (!strcasecmp(dot, ".png") || !strcasecmp(dot, ".svg") || !strcasecmp(dot, ".pdf")))
        return 0;
    return cli_fail(CLI_USAGE, "--plot = %s: unknown format (allowed: FILE.png, FILE.svg, FILE.pdf)", path);
}

int cli_check_extension(const cli_setup *c, const char *path, const char *fmt, const char *what, const char *allowed)
{
    static const char *const known[] = {"csv", "json", "mat"};
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    if (!strcmp(path, "-") || !dot || (slash && dot < slash)) return CLI_OK;
    for (int i = 0; i < 3; i++)
        if (!strcasecmp(dot + 1, known[i]) && strcasecmp(dot + 1, fmt) != 0)
            return cli_usage(c, "-o %s: a .%s name for %s (allowed: %s)", path, known[i], what, allowed);
    return CLI_OK;
}

/* path with its folder resolved (realpath), so that "./a.csv" and "a.csv" compare equal; the
 * name as given when the folder does not exist. */
static void canonical_path(const char *path, char *buf, size_t len)
{
    const char *slash = strrchr(path, '/');
    char dir[4096], real[PATH_MAX];
    if (!slash) snprintf(dir, sizeof dir, ".");
    else snprintf(dir, sizeof dir, "%.*s", slash == path ? 1 : (int)(slash - path), path);
    if (realpath(dir, real)) snprintf(buf, len, "%s/%s", real, slash ? slash + 1 : path);
    else snprintf(buf, len, "%s", path);
}

/* Whether out is the file name (compared by resolved name and, for existing files, by inode). */
static int same_file(const char *name, const char *out, const char *cout)
{
    char cname[PATH_MAX + 4096];
    struct stat so, sp;
    canonical_path(name, cname, sizeof cname);
    return !strcmp(cname, cout) ||
           (stat(out, &so) == 0 && stat(name, &sp) == 0 && sp.st_dev == so.st_dev && sp.st_ino == so.st_ino);
}

/* The figure FILE.EXT writes FILE.EXT, FILE.csv and FILE.gp (plot.c); when -o is one of them
 * the figure's stem takes ".plot", so that the command's output and the figure's data both
 * stand. */
int cli_plot_target(const cli_setup *c, char *buf, size_t len)
{
    const char *plot = c->plot, *out = c->out;
    if ((size_t)snprintf(buf, len, "%s", plot) >= len) return cli_fail(CLI_USAGE, "--plot = %s: name too long", plot);
    if (!out || !strcmp(out, "-")) return CLI_OK;
    char cout[PATH_MAX + 4096];
    canonical_path(out, cout, sizeof cout);
    for (int round = 0; round < 3; round++) {
        size_t stem = (size_t)(strrchr(buf, '.') - buf);
        char name[3][4096];
        snprintf(name[0], sizeof name[0], "%s", buf);
        snprintf(name[1], sizeof name[1], "%.*s.csv", (int)stem, buf);
        snprintf(name[2], sizeof name[2], "%.*s.gp", (int)stem, buf);
        int clash = 0;
        for (int i = 0; i < 3; i++) clash |= same_file(name[i], out, cout);
        if (!clash) {
            if (round > 0)
                fprintf(stderr, "piezolink: note: -o %s is a file of --plot = %s: the figure is %s (data %s, "
                                "script %s)\n", out, plot, name[0], name[1], name[2]);
            return CLI_OK;
        }
        char next[4096];
        if ((size_t)snprintf(next, sizeof next, "%.*s.plot%s", (int)stem, buf, buf + stem) >= len)
            return cli_fail(CLI_USAGE, "--plot = %s: name too long", plot);
        snprintf(buf, len, "%s", next);
    }
    return cli_fail(CLI_USAGE, "-o %s: --plot = %s: no free name for the figure's files", out, plot);
}
