/* The piezolink command-line tool: argument parsing and printing only, no numerics.
 * Exit status: 0 ok, 1 runtime failure, 2 bad usage or input. */
#ifndef PL_CLI_H
#define PL_CLI_H

#include "piezolink.h"
#include <cjson/cJSON.h>
#include <getopt.h>
#include <stdio.h>

enum { CLI_OK = 0, CLI_RUNTIME = 1, CLI_USAGE = 2 };
/* Returned by cli_setup_system after --dry-run printed the estimate: the command returns it
 * at once (like an error), and main turns it into exit status 0. */
enum { CLI_DONE = 3 };

/* Prints "piezolink: MESSAGE" on stderr; returns code. */
int cli_fail(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Prints the library's error and returns its exit status (2 for bad input, 1 otherwise). */
int cli_report(const pl_error *e);
int cli_status_code(pl_status s);

/* Options every model command takes: -c FILE, --set S.K=V, --model, --modes, --elements,
 * --magnetic. Long option ids: */
enum {
    CLI_OPT_SET = 1000, CLI_OPT_MODEL, CLI_OPT_MODES, CLI_OPT_ELEMENTS, CLI_OPT_MAGNETIC,
    CLI_OPT_JSON, CLI_OPT_DRY_RUN, CLI_OPT_FIRST_FREE = 1100
};
#define CLI_COMMON_LONG_OPTIONS \
    {"config", required_argument, 0, 'c'}, {"set", required_argument, 0, CLI_OPT_SET}, \
    {"model", required_argument, 0, CLI_OPT_MODEL}, {"modes", required_argument, 0, CLI_OPT_MODES}, \
    {"elements", required_argument, 0, CLI_OPT_ELEMENTS}, \
    {"magnetic", required_argument, 0, CLI_OPT_MAGNETIC}, {"json", no_argument, 0, CLI_OPT_JSON}, \
    {"dry-run", no_argument, 0, CLI_OPT_DRY_RUN}, \
    {"help", no_argument, 0, 'h'}

#define CLI_MAX_SETS 256
typedef struct cli_setup {
    const char *config;
    const char *sets[CLI_MAX_SETS];
    int n_sets;
    pl_model_options model;
    int modes_given, elements_given;
    int json;
    int dry_run; /* --dry-run: cli_setup_system prints the size and memory, returns CLI_DONE */
} cli_setup;

void cli_setup_init(cli_setup *c, pl_model_kind default_kind, int default_size);
/* Handles a common option; returns 1 if handled, 0 if not common, -1 (after printing) on error. */
int cli_setup_option(cli_setup *c, int opt, const char *arg);
/* Builds the parameters: defaults, then the file, then the overrides. Prints errors; returns an
 * exit status (0 ok). Prints the stability warning for cases 2 and 3. */
int cli_setup_params(const cli_setup *c, pl_params *p);
/* Builds the system of the chosen model. With --dry-run it builds nothing: it prints
 * "model M, N = SIZE modes|elements, ndof X, estimated memory Y MB" on stdout and returns
 * CLI_DONE (a model refused as too large is an error naming the memory it would need). */
int cli_setup_system(const cli_setup *c, const pl_params *p, pl_system **out);

/* --plot FILE: the extension must be .png, .svg or .pdf (else prints and returns 2); and -o OUT
 * must not be one of the files it writes (FILE.png, FILE.csv, FILE.gp). 0 when fine. */
int cli_check_plot_path(const char *path);
int cli_check_plot_clash(const char *plot, const char *out);

/* One line for an option getopt_long rejected (opterr is 0: main sets it); returns 2. */
int cli_bad_option(const char *cmd, int argc, char **argv);

/* Strict number parsing: the whole string, finite, inside [lo, hi]. Print the error and return
 * nonzero on failure, naming `key`. */
int cli_parse_int(const char *key, const char *value, long lo, long hi, int *out);
int cli_parse_double(const char *key, const char *value, double lo, double hi, double *out);
/* Comma-separated list of doubles (at most max). */
int cli_parse_list(const char *key, const char *value, double lo, double hi, double *out, int max, int *n);

const char *cli_model_name(pl_model_kind k);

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
int cmd_reproduce(int argc, char **argv);

#endif
