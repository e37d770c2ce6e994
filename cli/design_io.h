/* Shared by `piezolink design` and `piezolink reduce`: the linearized plant with its signal and
 * input names, NAME=VALUE option values, the controller and model files (.mat, .json, .csv
 * chosen by the extension) and the printing of poles. */
#ifndef PL_CLI_DESIGN_IO_H
#define PL_CLI_DESIGN_IO_H

#include "cli.h"

#define CLI_SIGNAL_LEN 24 /* a coordinate name (at most 15 characters) + "_dot" + NUL */

/* The state space of the model linearized at rest (pl_system_state_space), x = [q; q']. */
typedef struct cli_plant {
    const pl_system *s;
    int nq, n, m, p;            /* coordinates, states (2 nq), inputs, outputs */
    double *A, *B, *C, *D;      /* column-major, n x n, n x m, p x n, p x m */
    char (*state)[CLI_SIGNAL_LEN]; /* n state names, as export's state_names */
} cli_plant;

/* Prints the error and returns an exit status on failure (the dense limit of export). */
int cli_plant_load(const pl_system *s, cli_plant *pl);
void cli_plant_free(cli_plant *pl);
/* The full FEM with its electrical coordinates d condensed (the design plant of `design` and
 * `reduce`): their modes lie above 1e9 Hz, where ||A||_1 reaches 1e21 and no dense rank test or
 * Riccati solver keeps precision for the mechanical poles. Setting d'' = 0 in their rows of
 * q'' = A21 q + A22 q' + B2 u gives d = -E^-1 (A21_dm q_m + B2_d u), E = A21_dd, and d' its rate
 * -E^-1 A21_dm q_m' (u' dropped): x = T xr + S u over the mechanical states xr = [q_m; q_m'], with
 * Ar = P A T, Br = P (A S + B), Cr = C T, Dr = D + C S (P picks xr from x). That is the reduced FEM
 * of the same mesh (eq. 96), to rounding. cond gets the condensed plant (names: the kept states),
 * keep[r] the index in x of its state r, T (n x nr) and S (n x m) the map back (the caller frees
 * the three); a model without electrical coordinates gets T = I, S = 0. */
int cli_plant_condense(const cli_plant *full, cli_plant *cond, int **keep, double **T, double **S);

/* The row on x (n values) of the signal `name`: an output (its row of C), an output + "_dot" (its
 * rate: the row of C on the q' part), or a state name (a unit row). 0 when found; otherwise prints
 * "OPTION ARG: 'NAME' is not an output or a state of the model (allowed: ...)" and returns 2. */
int cli_plant_signal(const cli_setup *c, const cli_plant *pl, const char *option, const char *arg,
                     const char *name, double *row);
/* The index of input `name`; prints the error and returns -1 when there is none. */
int cli_plant_input(const cli_setup *c, const cli_plant *pl, const char *option, const char *arg,
                    const char *name);

/* "NAME=VALUE" with VALUE a finite number > 0: name (at most len - 1 bytes) and value. Prints
 * "OPTION ARG: why (allowed: ...)" and returns 2 on failure, leaving the outputs alone. */
int cli_parse_assignment(const char *option, const char *arg, const char *what, char *name, size_t len,
                         double *value);

/* ---- files ------------------------------------------------------------------------------- */

typedef enum cli_file_format { CLI_FILE_MAT = 1, CLI_FILE_JSON = 2, CLI_FILE_CSV = 4 } cli_file_format;

/* The format named by the extension of -o PATH, among `allowed` (a mask): prints one line and
 * returns 2 for "-", a missing or unknown extension or one not allowed for `what`. */
int cli_file_format_of(const cli_setup *c, const char *path, unsigned allowed, const char *what,
                       cli_file_format *fmt);

typedef enum cli_var_kind { CLI_VAR_MATRIX, CLI_VAR_NAMES, CLI_VAR_SCALAR, CLI_VAR_TEXT } cli_var_kind;
/* One variable of a file: a rows x cols column-major matrix, a list of rows names, a number or
 * a text. */
typedef struct cli_var {
    const char *name;
    cli_var_kind kind;
    int rows, cols;
    const double *v;            /* matrix data, or the scalar's value (one number) */
    const char *const *names;   /* rows names */
    const char *text;
} cli_var;

/* Writes the variables into the open output file f (path names it in messages):
 *   MAT5: each a double matrix, a cell array of char row vectors, a 1 x 1 double, a char row;
 *   JSON: one object; export_layout 0: a matrix as an array of rows ([[..], ..]), as the
 *   controller files (pl_controller_parse); 1: export's layout, "format" first, the matrices
 *   under "matrices" as {rows, cols, storage, data}, names, numbers and texts at the top.
 * Prints the error and returns an exit status (2) on failure; f is left for the caller to commit
 * or abort. */
int cli_write_vars(pl_outfile *f, const char *path, cli_file_format fmt, int export_layout,
                   const cli_var *vars, int nvars);

/* ---- poles ------------------------------------------------------------------------------- */

/* One line per pole (sorted as given): the pole (s, or z with Ts > 0 and its equivalent
 * s = ln(z)/Ts), |s| in rad/s and Hz and the damping ratio -Re s/|s|. */
void cli_print_poles(FILE *out, int n, const double *re, const double *im, double Ts);
cJSON *cli_json_poles(int n, const double *re, const double *im, double Ts);

/* The library's error after "piezolink: CMD: ", with the name of the state x[k] it mentions
 * ("state x[0]" reads "state x[0] = theta"); returns its exit status. */
int cli_report_design(const cli_setup *c, const cli_plant *pl, const pl_error *e);

#endif
