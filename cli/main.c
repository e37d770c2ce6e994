/* piezolink: sub-command dispatch. */
#include "cli.h"

#include <string.h>

static const cli_command commands[] = {
    {"params", "print the parameters and every derived quantity", cmd_params},
    {"simulate", "nonlinear time response (Figs. 4 and 5), CSV", cmd_simulate},
    {"modes", "natural frequencies of the linearized model (AMM, FEM, exact PDE)", cmd_modes},
    {"eig", "eigenvalues of the FEM stiffness K and K_red (Tables 2 and 3)", cmd_eig},
    {"bode", "frequency response of the linearized model (CSV, JSON)", cmd_bode},
    {"poles", "poles of the linearized model: natural frequencies, damped poles (table, CSV, JSON)", cmd_poles},
    {"zeros", "transmission zeros of one input/output channel (table, CSV, JSON)", cmd_zeros},
    {"export", "write M, D, K, B, C and the state space A, B, C, D (.mat, JSON, CSV)", cmd_export},
    {"design", "LQR gain, Kalman filter or LQG controller for simulate --controller", cmd_design},
    {"reduce", "balanced truncation of the state space, the rigid mode kept exactly", cmd_reduce},
    {"sweep", "a parameter study: one row of metrics per parameter set, on every core", cmd_sweep},
    {"reproduce", "regenerate the paper: tables, figures and an HTML report (the main job)", cmd_reproduce},
};
static const int n_commands = (int)(sizeof commands / sizeof commands[0]);

static void usage(FILE *out)
{
    fprintf(out, "usage: piezolink COMMAND [OPTIONS]   (piezolink COMMAND --help for its options)\n\n"
                 "Models and simulates a smart materials robot: a flexible link on a motor hub covered\n"
                 "by piezoelectric layers (Ge, Lee and Gong). Commands:\n");
    for (int i = 0; i < n_commands; i++) fprintf(out, "  %-10s %s\n", commands[i].name, commands[i].summary);
    fprintf(out, "\n  --help      this text\n  --version   print the version\n\n"
                 "The shared options mean the same in every command that takes them: -c FILE and\n"
                 "--set SECTION.KEY=VALUE (the parameters), --model, --modes N (AMM, default %d),\n"
                 "--elements N (FEM, default %d), --magnetic, --damping-beta, --damping-zeta,\n"
                 "--damping-modes, -o FILE, --json, --plot FILE and --dry-run.\n"
                 "Exit status: 0 ok, 1 runtime failure, 2 bad usage or input (one line on stderr).\n",
            CLI_DEFAULT_MODES, CLI_DEFAULT_ELEMENTS);
}

int main(int argc, char **argv)
{
    if (argc < 2) return cli_fail(CLI_USAGE, "no command given (try piezolink --help)");
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return cli_stdout_done();
    }
    if (!strcmp(argv[1], "--version")) {
        printf("piezolink %s\n", pl_version());
        return cli_stdout_done();
    }
    for (int i = 0; i < n_commands; i++)
        if (!strcmp(argv[1], commands[i].name)) {
            int rc = commands[i].run(argc - 1, argv + 1);
            return rc == CLI_DONE ? CLI_OK : rc; /* --help or --dry-run printed what was asked */
        }
    const char *near = NULL;
    int best = 3; /* at most 2 edits */
    for (int i = 0; i < n_commands; i++) {
        int d = cli_edit_distance(commands[i].name, argv[1], strlen(argv[1]));
        if (d < best) best = d, near = commands[i].name;
    }
    if (near) return cli_fail(CLI_USAGE, "unknown command '%s' (did you mean %s?)", argv[1], near);
    return cli_fail(CLI_USAGE, "unknown command '%s' (try piezolink --help)", argv[1]);
}
