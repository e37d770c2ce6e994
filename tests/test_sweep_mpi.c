/* piezolink sweep under mpirun (3 ranks on this machine, oversubscribed): the same bytes as the
 * serial run, one copy of the rows on standard output (rank 0 writes; a binary without MPI would
 * print one copy per rank), and a worker rank killed for real (SIGKILL) is reported by rank 0
 * with the sets it held, the job fails and the output holds nothing but complete rows in order.
 * Skipped, with a message, when mpirun is not installed or piezolink was built without MPI. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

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

/* Whether the NUL-separated environment of process pid holds both entries. */
static int environ_has(const char *pid, const char *a, const char *b)
{
    char path[300], buf[65536];
    snprintf(path, sizeof path, "/proc/%s/environ", pid);
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    int ha = 0, hb = 0;
    for (size_t i = 0; i < n; i += strlen(buf + i) + 1) {
        ha |= !strcmp(buf + i, a);
        hb |= !strcmp(buf + i, b);
    }
    return ha && hb;
}

/* The pid of the process of rank `rank` of the job tagged `tag` (0: not running yet). */
static pid_t find_rank(const char *tag, int rank)
{
    char want[64];
    snprintf(want, sizeof want, "OMPI_COMM_WORLD_RANK=%d", rank);
    DIR *d = opendir("/proc");
    pid_t found = 0;
    for (struct dirent *e; d && !found && (e = readdir(d));)
        if (e->d_name[0] >= '1' && e->d_name[0] <= '9' && environ_has(e->d_name, tag, want))
            found = (pid_t)atol(e->d_name);
    if (d) closedir(d);
    return found;
}

/* Whether the folder holds the output's temporary. */
static int temp_in(const char *dir)
{
    DIR *d = opendir(dir);
    int found = 0;
    for (struct dirent *e; d && !found && (e = readdir(d));) found = !strncmp(e->d_name, "rows.csv.tmp", 12);
    if (d) closedir(d);
    return found;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (long)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* Rank 2 is SIGKILLed while it runs its chunk of nonlinear simulations: rank 0 names it and the
 * sets it held, mpirun fails, and the output (if rank 0 committed it before the job ended) is
 * the header and complete rows of sets 1, 2, ... in order, none of them a set rank 2 held. */
static void killed_rank_reported(void **state)
{
    (void)state;
    if (!have_mpirun()) {
        print_message("mpirun not found (Debian openmpi-bin): the death of a rank is not tested\n");
        skip();
    }
    if (!cli_has_mpi()) {
        print_message("piezolink was built without MPI (libopenmpi-dev missing): the death of a rank is not tested\n");
        skip();
    }
    char dir[256], cmd[2000], tag[300], path[400];
    pl_test_tmpdir(dir, sizeof dir);
    /* the job is found by this tag in its ranks' environments (mpirun -x passes it on) */
    snprintf(tag, sizeof tag, "PL_TEST_KILL_TAG=%s", dir);
    snprintf(cmd, sizeof cmd, "exec " MPIRUN "-x PL_TEST_KILL_TAG %s sweep --model fem --elements 8 "
             "--vary payload.mass=0:0.1:40 --simulate --t-end 1 -j 1 -o %s/rows.csv 2>%s/err", PL_CLI, dir, dir);
    pid_t job = fork();
    assert_true(job >= 0);
    if (job == 0) {
        setenv("PL_TEST_KILL_TAG", dir, 1);
        setenv("OPENBLAS_NUM_THREADS", "1", 1);
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    /* rank 0 opens the output's temporary (rows.csv.tmpXXXXXX) once MPI is up, then hands out
     * the first chunks at once: a second later rank 2 holds one (a set takes ~0.2 s of CPU) */
    pid_t victim = 0;
    for (int i = 0; i < 600 && !(victim && temp_in(dir)); i++) { /* up to a minute to start */
        sleep_s(0.1);
        if (!victim) victim = find_rank(tag, 2);
    }
    if (!victim || !temp_in(dir)) kill(job, SIGKILL);
    assert_true(victim > 0);
    assert_true(temp_in(dir));
    sleep_s(1.0);
    assert_int_equal(kill(victim, SIGKILL), 0);
    int wst = 0;
    assert_int_equal(waitpid(job, &wst, 0), job);
    assert_true(WIFEXITED(wst));
    assert_int_not_equal(WEXITSTATUS(wst), 0);
    snprintf(path, sizeof path, "%s/err", dir);
    char *err = pl_test_read_file(path, NULL);
    assert_non_null(err);
    const char *line = strstr(err, "piezolink: sweep: rank 2 stopped or died holding set");
    if (!line) print_error("stderr of mpirun:\n%s", err);
    assert_non_null(line);
    long first = 0, last = 0;
    if (sscanf(line, "piezolink: sweep: rank 2 stopped or died holding sets %ld to %ld", &first, &last) != 2) {
        assert_int_equal(sscanf(line, "piezolink: sweep: rank 2 stopped or died holding set %ld", &first), 1);
        last = first;
    }
    assert_true(first >= 1 && first <= last && last <= 40);
    assert_non_null(strstr(err, "sets written to"));
    free(err);
    /* no temporary left beside the output; the output, if any, complete rows in order */
    DIR *d = opendir(dir);
    assert_non_null(d);
    for (struct dirent *e; (e = readdir(d));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..") && strcmp(e->d_name, "err") &&
            strcmp(e->d_name, "rows.csv"))
            fail_msg("left in the output folder: %s", e->d_name);
    closedir(d);
    snprintf(path, sizeof path, "%s/rows.csv", dir);
    size_t len = 0;
    char *rows = pl_test_read_file(path, &len);
    if (rows) {
        assert_true(len > 0 && rows[len - 1] == '\n');
        assert_true(!strncmp(rows, "set,payload.mass,peak_tip_m,", 28));
        long n = 0;
        for (const char *p = strchr(rows, '\n') + 1; *p; p = strchr(p, '\n') + 1) {
            assert_int_equal(atol(p), ++n);
            assert_non_null(strstr(p, ",ok,")); /* a complete row */
            assert_true(n < first); /* the sets rank 2 held are not written */
        }
        free(rows);
    }
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(same_bytes_as_serial),
        cmocka_unit_test(killed_rank_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
