/* The piezolink command-line tool: argument parsing and printing only, no numerics.
 * Exit status: 0 ok, 1 runtime failure, 2 bad usage or input (or an output that cannot be
 * written). */
#ifndef PL_CLI_H
#define PL_CLI_H

#include "piezolink.h"
#include <cjson/cJSON.h>
#include <stdio.h>

enum { CLI_OK = 0, CLI_RUNTIME = 1, CLI_USAGE = 2 };
/* Returned after --help or --dry-run printed what was asked: the command returns it at once
 * (like an error), and main turns it into exit status 0. */
enum { CLI_DONE = 3 };

/* A macro's value as a string literal (for help texts). */
#define CLI_STR2(x) #x
#define CLI_STR(x) CLI_STR2(x)

/* The default sizes of every command: AMM modes and FEM elements. */
#define CLI_DEFAULT_MODES 10
#define CLI_DEFAULT_ELEMENTS 16

/* Prints "piezolink: MESSAGE" on stderr; returns code. */
int cli_fail(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Prints the library's error and returns its exit status (2 for bad input, 1 otherwise). */
int cli_report(const pl_error *e);
int cli_status_code(pl_status s);

/* ---- The option grammar (options.c) ------------------------------------------------------ */

/* Models an option applies to, as a bit mask of pl_model_kind; 0 means every model. */
#define CLI_M(kind) (1u << (kind))
#define CLI_AMM CLI_M(PL_MODEL_AMM)
#define CLI_FEM CLI_M(PL_MODEL_FEM)
#define CLI_FULL CLI_M(PL_MODEL_FEM_FULL)
#define CLI_PDE CLI_M(PL_MODEL_PDE)
#define CLI_FINITE (CLI_AMM | CLI_FEM | CLI_FULL)
#define CLI_ALL_MODELS (CLI_FINITE | CLI_PDE)

/* Ids of the shared options, defined once in options.c; a command's own options start at
 * CLI_OPT_FIRST_FREE. */
enum {
    CLI_OPT_HELP = 1000, CLI_OPT_CONFIG, CLI_OPT_SET, CLI_OPT_MODEL, CLI_OPT_MODES, CLI_OPT_ELEMENTS,
    CLI_OPT_MAGNETIC, CLI_OPT_DBETA, CLI_OPT_DZETA, CLI_OPT_DMODES, CLI_OPT_OUTPUT, CLI_OPT_JSON,
    CLI_OPT_PLOT, CLI_OPT_DRY_RUN, CLI_OPT_STIFFENING, CLI_OPT_SPIN_RATE, CLI_OPT_DALPHA,
    CLI_OPT_DLOSS, CLI_OPT_FIRST_FREE = 1100
};
/* The rows of the parameters and the model, first in a command's table: -c, --set, --model,
 * --modes, --elements, --magnetic. */
#define CLI_MODEL_ROWS                                                                             \
    {.shared = CLI_OPT_CONFIG}, {.shared = CLI_OPT_SET}, {.shared = CLI_OPT_MODEL},                \
        {.shared = CLI_OPT_MODES}, {.shared = CLI_OPT_ELEMENTS}, {.shared = CLI_OPT_MAGNETIC}
/* -o and --json of a command that prints a table, or writes it as CSV or JSON (poles, zeros). */
#define CLI_TABLE_OUTPUT_ROWS                                                                      \
    {.shared = CLI_OPT_OUTPUT, .help = "write CSV to FILE (JSON when FILE ends in .json; - for stdout)"}, \
        {.shared = CLI_OPT_JSON, .help = "JSON instead of the table (on stdout, or to -o FILE.json)"}
/* The damping rows of a command's table (one meaning in every command, docs/models.md). */
#define CLI_DAMPING_ROWS                                                                           \
    {.shared = CLI_OPT_DALPHA}, {.shared = CLI_OPT_DBETA}, {.shared = CLI_OPT_DZETA},              \
        {.shared = CLI_OPT_DMODES}, {.shared = CLI_OPT_DLOSS}

/* One row of a command's option table. A row naming only `shared` takes the shared option of
 * that id as defined in options.c; its other non-NULL (non-zero) fields override the shared
 * definition for this command (the help line of -o, the default of --elements). */
typedef struct cli_option {
    int shared;          /* a CLI_OPT_* id, or 0 for the command's own option */
    const char *name;    /* long name without "--" (NULL: short only) */
    char short_name;     /* 0: none */
    int id;              /* what the command's handler receives */
    const char *metavar; /* NULL: a flag without a value */
    const char *deflt;   /* the default as --help prints it */
    const char *unit;    /* SI unit of the value and the default; NULL: none */
    const char *help;    /* one phrase */
    unsigned models;     /* models it applies to (CLI_AMM, ...); 0: every model */
    const char *needs;   /* long name of an option that must be given with it, or NULL */
    const char *refuse;  /* not an option of this command: refused with this reason, not listed */
} cli_option;

#define CLI_MAX_OPTIONS 48

typedef struct cli_spec {
    const char *name;     /* the command */
    const char *synopsis; /* after "usage: piezolink NAME " */
    const char *about;    /* paragraph(s) before the options, lines ending in '\n' */
    const char *notes;    /* after the options (grammar of values, columns, exit status), or NULL */
    unsigned models;      /* the --model values it accepts (0: it has no --model) */
    const char *models_why; /* why the other models are refused */
    pl_model_kind default_model;
    int default_elements; /* 0: CLI_DEFAULT_ELEMENTS */
    const cli_option *options; /* ended by a row of zeros */
} cli_spec;

#define CLI_MAX_SETS 256
typedef struct cli_setup {
    const cli_spec *spec;
    const char *config;
    const char *sets[CLI_MAX_SETS];
    int n_sets;
    pl_model_options model; /* with the damping, stiffening and spin-rate options (the [model]
                             * section of -c FILE is applied by cli_setup_system) */
    const char *out;  /* -o, NULL when not given */
    const char *plot; /* --plot, NULL when not given */
    int json;
    int dry_run; /* --dry-run: cli_setup_system prints the size and memory, returns CLI_DONE */
    /* the command's table with the shared rows resolved, and which rows were given */
    cli_option opt[CLI_MAX_OPTIONS];
    int n_opt;
    unsigned char given[CLI_MAX_OPTIONS];
} cli_setup;

/* A command's own options: returns 0, or an exit status after printing the error. */
typedef int (*cli_option_fn)(void *user, int id, const char *arg);

/* Parses argv by the command's table: shared options into c, the command's own through fn.
 * Prints one line and returns 2 for an unknown option (with a suggestion), a missing value, an
 * option refused for the chosen model, a missing companion option (needs) or an extra argument;
 * --help prints the help and returns CLI_DONE. Then sets the default size of the chosen model. */
int cli_parse(const cli_spec *spec, cli_setup *c, int argc, char **argv, cli_option_fn fn, void *user);
/* Whether the option of this id was given. */
int cli_given(const cli_setup *c, int id);
/* One line "piezolink: CMD: MESSAGE" for a refused combination; returns 2. */
int cli_usage(const cli_setup *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* The help text generated from the table. */
void cli_help(const cli_spec *spec, FILE *out);
/* Edit distance (optimal string alignment: insertions, deletions, substitutions, adjacent
 * transpositions) between a and the first bn bytes of b. */
int cli_edit_distance(const char *a, const char *b, size_t bn);

/* ---- Parameters, systems and the library calls (common.c) --------------------------------- */

/* Build options of a model of this kind and size, everything else at its default. */
void cli_model_options(pl_model_options *o, pl_model_kind kind, int size);
/* Export options at their defaults (MAT5, the default dense limit, the state space too). */
void cli_export_options(pl_export_options *o);
/* Builds the parameters: defaults, then the file, then the overrides. Prints errors; returns an
 * exit status (0 ok). Prints the stability warning for cases 2 and 3. */
int cli_setup_params(const cli_setup *c, pl_params *p);
/* The build options: c->model with the [model] section of -c FILE under the options given
 * (--stiffening turns the stiffening on whatever the file says). Prints errors; returns an exit
 * status. */
int cli_model_build_options(const cli_setup *c, pl_model_options *o);
/* Builds the system of the chosen model with its build options (cli_model_build_options). With
 * --dry-run it builds nothing: it
 * prints "model M, N = SIZE modes|elements, ndof X, estimated memory Y MB" on stdout and returns
 * CLI_DONE (a model refused as too large is an error naming the memory it would need). */
int cli_setup_system(const cli_setup *c, const pl_params *p, pl_system **out);

/* pl_outfile_open and pl_outfile_commit (atomic files; "-", devices and pipes written in place)
 * that print the library's error, naming the file and the reason, and return an exit status. */
int cli_outfile_open(const char *path, pl_outfile **f);
int cli_outfile_commit(pl_outfile *f);
/* Flushes standard output; a write error is reported with its reason (exit status 2). */
int cli_stdout_done(void);
/* "PATH: write failed: REASON" for an error errnum on path (0: an I/O error); returns 2. */
int cli_write_failed(const char *path, int errnum);

/* --plot FILE: the extension must be .png, .svg or .pdf (else prints and returns 2). */
int cli_check_plot_path(const char *path);
/* -o PATH whose extension names one of the formats csv, json, mat other than fmt: one line
 * "-o PATH: a .EXT name for WHAT (allowed: ALLOWED)", returns 2; 0 when it agrees, has another
 * extension or is "-". */
int cli_check_extension(const cli_setup *c, const char *path, const char *fmt, const char *what,
                        const char *allowed);
/* The path to give the library for --plot: the figure writes FILE.EXT with its data FILE.csv
 * and script FILE.gp; when -o names one of these, the figure's files become FILE.plot.EXT,
 * FILE.plot.csv and FILE.plot.gp (a note on stderr says so). Returns 0, or 2 after printing
 * when the name is too long. */
int cli_plot_target(const cli_setup *c, char *buf, size_t len);

/* Strict number parsing: the whole string, finite, inside [lo, hi]. Print the error and return
 * nonzero on failure, naming `key`. */
int cli_parse_int(const char *key, const char *value, long lo, long hi, int *out);
int cli_parse_double(const char *key, const char *value, double lo, double hi, double *out);
/* An integrator name of --method (esdirk, bdf, adams, exact, genalpha); else a usage error. */
int cli_parse_method(const char *value, pl_sim_method *out);
/* Comma-separated list of doubles (at most max). */
int cli_parse_list(const char *key, const char *value, double lo, double hi, double *out, int max, int *n);

const char *cli_model_name(pl_model_kind k);
/* "linearized at rest", or "linearized about the spin theta' = OMEGA rad/s, stiffening on|off"
 * for a system built with a spin rate; s may be NULL (the PDE: at rest). Returns buf. */
const char *cli_linearization(const pl_system *s, char *buf, size_t len);
/* With a spin rate or the stiffening: "spin_rate_rad_s" and "stiffening" (true/false) in obj. */
void cli_json_add_build(cJSON *obj, const pl_system *s);

/* JSON helpers: numbers with %.17g (NaN and Inf as null). */
cJSON *cli_json_number(double v);
void cli_json_add_number(cJSON *obj, const char *name, double v);
/* Prints and frees the document; returns an exit status. */
int cli_json_emit(cJSON *doc);

/* One entry per sub-command. */
typedef struct cli_command {
    const char *name;
    const char *summary;
    int (*run)(int argc, char **argv);
} cli_command;

int cmd_params(int argc, char **argv);
int cmd_simulate(int argc, char **argv);
int cmd_modes(int argc, char **argv);
int cmd_eig(int argc, char **argv);
int cmd_bode(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_design(int argc, char **argv);
int cmd_reduce(int argc, char **argv);
int cmd_reproduce(int argc, char **argv);
int cmd_sweep(int argc, char **argv);
int cmd_poles(int argc, char **argv);
int cmd_zeros(int argc, char **argv);

#endif
