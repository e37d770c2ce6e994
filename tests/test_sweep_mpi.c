/* piezolink sweep under mpirun (3 ranks on this machine, oversubscribed): the same bytes as the
 * serial run, one copy of the rows on standard output (rank 0 writes; a binary without MPI would
 * print one copy per rank). Skipped, with a message, when mpirun is not installed or piezolink
 * was built without MPI. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#define GRID "sweep --model fem --elements 16 --vary piezo.h12=1e7:1e9:log:10 --vary payload.mass=0:0.1:10 " \
             "--frequencies 5"
/* Open MPI keeps allocations of MPI_Init to the end of the process (its components are
 * dlopen'ed, so LeakSanitizer cannot be told which): the ranks run without leak detection, while
 * the serial sweep beside them keeps it. */
#define MPIRUN "mpirun --allow-run-as-root --oversubscribe -x ASAN_OPTIONS=detect_leaks=0 -np 3 "

static int have_mpirun(void) { return system("command -v mpirun >/dev/null 2>&1") == 0; }
/* Whether the piezolink under test links MPI (CMake found it). */
static int cli_has_mpi(void) { return system("ldd " PL_CLI " | grep -q libmpi") == 0; }

/* Runs the shell command; its exit status. */
static int sh(const char *cmd)
{
    int rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static void same_bytes_as_serial(void **state)
{
    (void)state;
    if (!have_mpirun()) {
        print_message("mpirun not found (Debian openmpi-bin): the MPI sweep is not tested\n");
        skip();
    }
    if (!cli_has_mpi()) {
        print_message("piezolink was built without MPI (libopenmpi-dev missing): the MPI sweep is not tested\n");
        skip();
    }
    char dir[256], cmd[2000];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(cmd, sizeof cmd, "%s " GRID " -j 1 -o %s/serial.csv", PL_CLI, dir);
    assert_int_equal(sh(cmd), 0);
    for (int j = 1; j <= 2; j++) {
        snprintf(cmd, sizeof cmd, MPIRUN "%s " GRID " -j %d -o %s/mpi%d.csv 2>%s/err", PL_CLI, j, dir, j, dir);
        int rc = sh(cmd);
        if (rc) {
            snprintf(cmd, sizeof cmd, "cat %s/err >&2", dir);
            (void)sh(cmd);
        }
        assert_int_equal(rc, 0);
        snprintf(cmd, sizeof cmd, "cmp %s/serial.csv %s/mpi%d.csv", dir, dir, j);
        assert_int_equal(sh(cmd), 0);
    }
    /* rank 0 alone writes: one header and 100 rows on standard output */
    snprintf(cmd, sizeof cmd, MPIRUN "%s " GRID " -j 1 > %s/stdout.csv 2>/dev/null", PL_CLI, dir);
    assert_int_equal(sh(cmd), 0);
    snprintf(cmd, sizeof cmd, "cmp %s/serial.csv %s/stdout.csv", dir, dir);
    assert_int_equal(sh(cmd), 0);
    size_t len = 0;
    snprintf(cmd, sizeof cmd, "%s/stdout.csv", dir);
    char *t = pl_test_read_file(cmd, &len);
    assert_non_null(t);
    int lines = 0;
    for (size_t i = 0; i < len; i++) lines += t[i] == '\n';
    assert_int_equal(lines, 101);
    free(t);
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(same_bytes_as_serial),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
