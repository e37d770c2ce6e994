/* Helpers of the frequency-domain commands (bode, poles, zeros): the input names, the lists of
 * poles and zeros as a text table, CSV or JSON, and the formats -o and --json choose. */
#ifndef PL_FREQ_CLI_H
#define PL_FREQ_CLI_H

#include "cli.h"

/* Input index as pl_system numbers them (torque, patches 1..p, tip force) from its command-line
 * name torque, patch:K or tipforce; prints the error and returns 2 on bad input. */
int cli_freq_input(const char *v, const pl_params *p, int *out);

/* A list of complex roots (rad/s): poles (with their mode and kind) or zeros. */
typedef struct cli_roots {
    const char *what;  /* "poles" or "zeros": the JSON array and the first column */
    char title[400];   /* the text table's first line (after "# ") */
    int n;
    const double *re, *im;
    const int *mode;   /* 0-based mode of each root, or NULL */
    const char *const *kind; /* a word per root */
    cJSON *meta;       /* the JSON document the list is added to (consumed) */
} cli_roots;

/* The format of -o and --json: JSON with --json or -o FILE.json, else CSV with -o, else the text
 * table. Refuses -o FILE.EXT naming another format (prints, returns 2). */
typedef enum { CLI_ROOTS_TEXT, CLI_ROOTS_CSV, CLI_ROOTS_JSON } cli_roots_format;
int cli_roots_format_of(const cli_setup *c, cli_roots_format *f);
/* Writes the list in that format (stdout, or -o atomically); frees r->meta. Columns:
 * index, [mode,] kind, freq_Hz = |s| / 2 pi, omega_rad_s = |s|, zeta = -re / |s| (nan at s = 0),
 * re_rad_s, im_rad_s. Returns an exit status. */
int cli_roots_emit(const cli_setup *c, cli_roots_format f, cli_roots *r);

/* "rigid", "elastic" or "electrical" (pl_pole_kind); the word for a zero at s: "origin",
 * "imaginary", "real" or "complex". */
const char *cli_pole_kind(int kind);
const char *cli_zero_kind(double re, double im);

/* A JSON document {"model", "modes"|"elements", "ndof", and the build (cli_json_add_build)}. */
cJSON *cli_roots_meta(const cli_setup *c, const pl_system *s);

/* "model M (N modes|elements, X coordinates), LINEARIZATION" into buf; returns buf. */
const char *cli_model_line(const cli_setup *c, const pl_system *s, char *buf, size_t len);

#endif
