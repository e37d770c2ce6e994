/* The --plot option shared by simulate, bode, modes and eig: its file name checks. */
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

/* -o must not be one of the files --plot writes (FILE.png, FILE.csv, FILE.gp): the figure's data
 * would replace the command's output. Compared by resolved name and, for existing files, by inode. */
int cli_check_plot_clash(const char *plot, const char *out)
{
    if (!plot || !out || !strcmp(out, "-")) return 0;
    size_t stem = (size_t)(strrchr(plot, '.') - plot);
    struct stat so, sp;
    int have_out = stat(out, &so) == 0;
    char cout[PATH_MAX + 4096], cname[PATH_MAX + 4096];
    canonical_path(out, cout, sizeof cout);
    static const char *const ext[] = {NULL, ".csv", ".gp"};
    for (int i = 0; i < 3; i++) {
        char name[4096];
        if (ext[i]) snprintf(name, sizeof name, "%.*s%s", (int)stem, plot, ext[i]);
        else snprintf(name, sizeof name, "%s", plot);
        canonical_path(name, cname, sizeof cname);
        if (!strcmp(cname, cout) || (have_out && stat(name, &sp) == 0 && sp.st_dev == so.st_dev && sp.st_ino == so.st_ino))
            return cli_fail(CLI_USAGE, "-o %s: --plot = %s writes %s (its %s); choose another name for one of them", out,
                            plot, name, i == 0 ? "image" : i == 1 ? "data" : "script");
    }
    return 0;
}
