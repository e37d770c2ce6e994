/* piezolink sweep across MPI ranks (built when CMake finds MPI): rank 0 hands out the sets by a
 * dynamic queue, one chunk of as many sets as the asking rank has threads at a time, gathers the
 * rows and writes them in input order (the same bytes as a serial run); ranks 1..K-1 run their
 * chunks on their own threads. MPI is started only when the launcher's environment says there
 * are several ranks, so a piezolink started without mpirun never initializes it. A rank that
 * dies (or a stop: SIGINT, SIGTERM) is reported by rank 0 with the sets it held. Compiled only
 * when CMake finds MPI (PL_HAVE_MPI).
 * Open MPI's mpirun tears a job down (a rank died, or mpirun was stopped) by sending the ranks
 * left SIGCONT, then after odls_base_sigkill_timeout (1 s) SIGTERM and SIGKILL a few ms apart:
 * rank 0 waiting for SIGTERM would lose its report whenever it is not scheduled in those ms, so
 * it takes SIGCONT as the stop and is done within the second. (mpirun sends the ranks SIGCONT
 * only then, unless run with orte_forward_job_control, when a resumed job stops the same way.) */
#define _POSIX_C_SOURCE 200809L
#include "sweep.h"

#include <mpi.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { TAG_READY = 1, TAG_WORK = 2, TAG_ROWS = 3 };

/* The number of ranks from the launcher's environment (Open MPI, PMIx, Hydra); 0: none. */
static long launcher_size(void)
{
    static const char *const vars[] = {"OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "PMI_SIZE"};
    for (int i = 0; i < 3; i++) {
        const char *v = getenv(vars[i]);
        if (v && *v) return strtol(v, NULL, 10);
    }
    return 0;
}

static volatile sig_atomic_t g_term;
static void on_term(int sig)
{
    (void)sig;
    g_term = 1;
}

/* Ranks 1..K-1: ask for work (the thread count), run each chunk, send its rows. */
static int worker_rank(const sweep_sets *s, const pl_params *base, const sweep_analysis *a,
                       const sweep_run_options *o)
{
    int threads = o->threads;
    MPI_Send(&threads, 1, MPI_INT, 0, TAG_READY, MPI_COMM_WORLD);
    char **rows = malloc((size_t)(threads > 0 ? threads : 1) * sizeof(char *));
    for (;;) {
        long w[2];
        MPI_Recv(w, 2, MPI_LONG, 0, TAG_WORK, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (w[1] <= 0) break;
        int bad = !rows || sweep_rows(s, base, a, threads, o->format, o->stop, w[0], w[1], rows);
        /* the rows finished in order, as one text; a header of the first set and their number */
        size_t len = 0;
        long n = 0;
        while (!bad && n < w[1] && rows[n]) len += strlen(rows[n++]);
        char *msg = malloc(2 * sizeof(long) + len);
        if (!msg) n = 0, len = 0, msg = malloc(2 * sizeof(long));
        if (!msg) MPI_Abort(MPI_COMM_WORLD, 1);
        long hdr[2] = {w[0], n};
        memcpy(msg, hdr, sizeof hdr);
        for (long i = 0, at = 0; i < n; i++) {
            size_t l = strlen(rows[i]);
            memcpy(msg + sizeof hdr + at, rows[i], l);
            at += (long)l;
        }
        MPI_Send(msg, (int)(sizeof hdr + len), MPI_CHAR, 0, TAG_ROWS, MPI_COMM_WORLD);
        free(msg);
        for (long i = 0; i < w[1] && rows; i++) free(rows[i]);
        if (n < w[1]) break; /* stopped or out of memory: rank 0 reports the rest */
    }
    free(rows);
    return CLI_OK;
}

/* Rank 0: the queue and the ordered output. */
static int root_rank(const sweep_sets *s, const sweep_analysis *a, const sweep_run_options *o, int size)
{
    char **rows = calloc((size_t)s->nsets, sizeof(char *));
    long(*held)[2] = calloc((size_t)size, sizeof *held);
    if (!rows || !held) {
        free(rows);
        free(held);
        return cli_fail(CLI_RUNTIME, "out of memory for %ld rows", s->nsets);
    }
    pl_outfile *f = NULL;
    int rc = cli_outfile_open(o->out ? o->out : "-", &f);
    char *head = rc ? NULL : sweep_header(s, a, o->format);
    if (rc || !head) {
        if (f) pl_outfile_abort(f);
        free(rows);
        free(held);
        MPI_Abort(MPI_COMM_WORLD, rc ? rc : 1);
        return rc ? rc : 1;
    }
    FILE *fp = pl_outfile_stream(f);
    fputs(head, fp);
    free(head);
    struct sigaction sa, old_int, old_term, old_cont;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_term;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, &old_term);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGCONT, &sa, &old_cont); /* mpirun's teardown begins with it (see above) */
    int *chunk = calloc((size_t)size, sizeof(int));
    long next = 0, written = 0;
    int active = size - 1, failed = 0;
    while (active > 0 && chunk) {
        int flag = 0;
        MPI_Status st;
        if (MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st) != MPI_SUCCESS) {
            failed = 1;
            break;
        }
        if (!flag) {
            if (g_term || *o->stop) break;
            struct timespec ts = {0, 1000000L};
            nanosleep(&ts, NULL);
            continue;
        }
        int src = st.MPI_SOURCE, n = 0;
        MPI_Get_count(&st, MPI_CHAR, &n);
        char *msg = malloc((size_t)n + 1);
        if (!msg || MPI_Recv(msg, n, MPI_CHAR, src, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE) != MPI_SUCCESS) {
            free(msg);
            failed = 1;
            break;
        }
        int more = 1;
        if (st.MPI_TAG == TAG_READY) {
            memcpy(&chunk[src], msg, sizeof(int));
        } else if (st.MPI_TAG == TAG_ROWS && (size_t)n >= 2 * sizeof(long)) {
            long hdr[2];
            memcpy(hdr, msg, sizeof hdr);
            msg[n] = '\0';
            char *p = msg + sizeof hdr;
            for (long i = 0; i < hdr[1]; i++) {
                char *nl = strchr(p, '\n');
                size_t l = nl ? (size_t)(nl - p) + 1 : strlen(p);
                rows[hdr[0] + i] = malloc(l + 1);
                if (rows[hdr[0] + i]) memcpy(rows[hdr[0] + i], p, l), rows[hdr[0] + i][l] = '\0';
                p += l;
            }
            held[src][0] += hdr[1];
            held[src][1] -= hdr[1];
            more = held[src][1] == 0; /* a short answer: that rank stopped */
        }
        free(msg);
        while (written < s->nsets && rows[written]) {
            fputs(rows[written], fp);
            free(rows[written]);
            rows[written++] = NULL;
        }
        if (!more) {
            active--;
            continue;
        }
        long w[2] = {next, 0};
        if (!g_term && !*o->stop && next < s->nsets) {
            long c = chunk[src] > 0 ? chunk[src] : 1;
            w[1] = c < s->nsets - next ? c : s->nsets - next;
        }
        held[src][0] = w[0];
        held[src][1] = w[1];
        next += w[1];
        MPI_Send(w, 2, MPI_LONG, src, TAG_WORK, MPI_COMM_WORLD);
        if (w[1] == 0) active--;
    }
    int incomplete = written < s->nsets;
    for (int r = 1; r < size && incomplete; r++) {
        if (held[r][1] <= 0) continue;
        if (held[r][1] == 1)
            cli_fail(CLI_RUNTIME, "sweep: rank %d %s holding set %ld", r, failed ? "failed" : "stopped or died",
                     held[r][0] + 1);
        else
            cli_fail(CLI_RUNTIME, "sweep: rank %d %s holding sets %ld to %ld", r,
                     failed ? "failed" : "stopped or died", held[r][0] + 1, held[r][0] + held[r][1]);
    }
    sigaction(SIGTERM, &old_term, NULL);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGCONT, &old_cont, NULL);
    for (long i = 0; i < s->nsets; i++) free(rows[i]);
    free(rows);
    free(held);
    free(chunk);
    rc = cli_outfile_commit(f);
    if (rc) return rc;
    if (incomplete)
        cli_fail(130, "sweep: stopped: %ld of %ld sets written%s%s", written, s->nsets, o->out ? " to " : "",
                 o->out ? o->out : "");
    return incomplete ? (failed ? CLI_RUNTIME : 130) : CLI_OK;
}

int sweep_mpi(const sweep_sets *s, const pl_params *base, const sweep_analysis *a, const sweep_run_options *o,
              int *used)
{
    *used = 0;
    if (launcher_size() < 2) return CLI_OK;
    int provided = 0, rank = 0, size = 1;
    if (MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        return cli_fail(CLI_RUNTIME, "sweep: MPI_Init_thread failed");
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    *used = 1;
    int rc = rank == 0 ? root_rank(s, a, o, size) : worker_rank(s, base, a, o);
    /* a stop or a failure ends every rank (some may still be running a chunk): the output of
     * rank 0 is committed by then */
    if (rc == CLI_OK) MPI_Finalize();
    else MPI_Abort(MPI_COMM_WORLD, rc);
    return rc;
}
