/* Private plotting helpers shared by plot.c and the report (report.c). */
#ifndef PL_PLOT_H
#define PL_PLOT_H

#include "internal.h"

/* Output format chosen by the file extension. */
typedef enum pl_plot_format { PL_PLOT_PNG = 0, PL_PLOT_SVG = 1, PL_PLOT_PDF = 2 } pl_plot_format;

/* Parses the extension of path (.png, .svg, .pdf, case-insensitive). */
pl_status pl_plot_format_of(const char *path, pl_plot_format *fmt, pl_error *err);

/* Runs `gnuplot SCRIPT` (program: NULL means "gnuplot" on PATH) with the working folder `dir`,
 * with the gnuplot variable outfile set to `outfile` (a name relative to dir). No shell.
 * PL_E_EXTERNAL when the program is missing (*missing = 1) or fails (its first error line in
 * the message). */
pl_status pl_plot_run_gnuplot(const char *program, const char *dir, const char *script,
                              const char *outfile, int *missing, pl_error *err);

/* Fills buf with "NAME" + new extension, where NAME is path without its extension. */
int pl_plot_sibling(const char *path, const char *ext, char *buf, size_t len);

#endif
