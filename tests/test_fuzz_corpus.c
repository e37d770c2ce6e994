/* The libFuzzer harnesses of tests/fuzz/, run briefly inside `make check`:
 * every seed of tests/fuzz/corpus/<harness>/ and a fixed set of deterministic mutations of it
 * (bit flips, byte changes, insertions, deletions, splices of two seeds) go through the same
 * contract checks as under libFuzzer; a broken contract aborts the harness and fails the test.
 * The CLI's number parsers (cli/common.c) are compiled in for fuzz_cli_numbers, its NAME=VALUE
 * parser (cli/assign.c) for fuzz_cli_assign, the sweep's parsers (cli/sweep_sets.c) for fuzz_sweep.
 * Longer, coverage-guided runs: make fuzz FUZZ_SECONDS=N. */
#define _GNU_SOURCE
#include "support.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LLVMFuzzerTestOneInput fuzz_config_one
#include "fuzz/fuzz_config.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_set_one
#include "fuzz/fuzz_set.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_signal_one
#include "fuzz/fuzz_signal.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_table_one
#include "fuzz/fuzz_table.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_controller_one
#include "fuzz/fuzz_controller.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_output_one
#include "fuzz/fuzz_output.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_hub_motion_one
#include "fuzz/fuzz_hub_motion.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_cli_numbers_one
#include "fuzz/fuzz_cli_numbers.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_cli_assign_one
#include "fuzz/fuzz_cli_assign.c"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_sweep_one
#include "fuzz/fuzz_sweep.c"
#undef LLVMFuzzerTestOneInput
/* the CLI's parsers are not in the library: compile them in */
#include "../cli/common.c"
#include "../cli/assign.c"
#include "../cli/sweep_sets.c"

typedef int (*harness_fn)(const uint8_t *data, size_t size);

#define MAX_SEEDS 256
#define MUTATIONS 300 /* per seed */

typedef struct corpus {
    int n;
    uint8_t *data[MAX_SEEDS];
    size_t size[MAX_SEEDS];
    char name[MAX_SEEDS][512];
} corpus;

static void corpus_load(corpus *c, const char *harness)
{
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/tests/fuzz/corpus/%s", PL_SOURCE_DIR, harness);
    memset(c, 0, sizeof *c);
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *ent;
    while ((ent = readdir(d)) && c->n < MAX_SEEDS) {
        if (ent->d_name[0] == '.') continue;
        char path[2048];
        snprintf(path, sizeof path, "%s/%s", dir, ent->d_name);
        FILE *f = fopen(path, "rb");
        assert_non_null(f);
        uint8_t *buf = malloc(FUZZ_MAX_INPUT);
        assert_non_null(buf);
        size_t n = fread(buf, 1, FUZZ_MAX_INPUT, f);
        fclose(f);
        c->data[c->n] = buf;
        c->size[c->n] = n;
        snprintf(c->name[c->n], sizeof c->name[c->n], "%s/%s", harness, ent->d_name);
        c->n++;
    }
    closedir(d);
    assert_true(c->n >= 5); /* every harness has a real seed corpus */
}

static void corpus_free(corpus *c)
{
    for (int i = 0; i < c->n; i++) free(c->data[i]);
}

static uint64_t rng_next(uint64_t *s) /* xorshift64*: the same mutations on every run */
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}

/* Bytes that matter to the parsers, so that mutations reach their branches. */
static const char interesting[] = "0123456789.,:=;#[]\n\r\t -+eE\0\xEF";

static size_t mutate(uint64_t *rng, const corpus *c, int seed, uint8_t *out, size_t cap)
{
    size_t n = c->size[seed] < cap ? c->size[seed] : cap;
    memcpy(out, c->data[seed], n);
    int steps = 1 + (int)(rng_next(rng) % 4);
    for (int k = 0; k < steps; k++) {
        uint64_t r = rng_next(rng);
        size_t at = n ? (size_t)(r >> 8) % n : 0;
        switch (r % 6) {
        case 0: /* flip a bit */
            if (n) out[at] ^= (uint8_t)(1u << ((r >> 40) % 8));
            break;
        case 1: /* replace a byte by an interesting one */
            if (n) out[at] = (uint8_t)interesting[(r >> 40) % (sizeof interesting - 1)];
            break;
        case 2: /* insert an interesting byte */
            if (n < cap) {
                memmove(out + at + 1, out + at, n - at);
                out[at] = (uint8_t)interesting[(r >> 40) % (sizeof interesting - 1)];
                n++;
            }
            break;
        case 3: { /* delete a run */
            size_t len = 1 + (size_t)((r >> 40) % 8);
            if (at + len > n) len = n - at;
            memmove(out + at, out + at + len, n - at - len);
            n -= len;
            break;
        }
        case 4: { /* duplicate a run (long lines, repeated keys) */
            size_t len = 1 + (size_t)((r >> 40) % 64);
            if (at + len > n) len = n - at;
            if (n + len <= cap) {
                memmove(out + at + len, out + at, n - at);
                n += len;
            }
            break;
        }
        default: { /* splice: the head of this input, the tail of another seed */
            int other = (int)((r >> 40) % (uint64_t)c->n);
            size_t from = c->size[other] ? (size_t)(r >> 16) % c->size[other] : 0;
            size_t len = c->size[other] - from;
            if (at + len > cap) len = cap - at;
            memcpy(out + at, c->data[other] + from, len);
            n = at + len;
            break;
        }
        }
    }
    return n;
}

static void run_harness(const char *name, harness_fn fn)
{
    corpus c;
    corpus_load(&c, name);
    for (int i = 0; i < c.n; i++) {
        fuzz_input_label = c.name[i];
        assert_int_equal(fn(c.data[i], c.size[i]), 0);
    }
    uint8_t *buf = malloc(FUZZ_MAX_INPUT);
    assert_non_null(buf);
    uint64_t rng = 0x9E3779B97F4A7C15ull;
    long runs = 0;
    char label[600];
    for (int i = 0; i < c.n; i++)
        for (int m = 0; m < MUTATIONS; m++) {
            snprintf(label, sizeof label, "%s, mutation %d", c.name[i], m);
            fuzz_input_label = label;
            size_t n = mutate(&rng, &c, i, buf, 4096);
            assert_int_equal(fn(buf, n), 0);
            runs++;
        }
    fuzz_input_label = NULL;
    assert_int_equal(runs, (long)c.n * MUTATIONS);
    free(buf);
    corpus_free(&c);
}

static void config_corpus(void **state) { (void)state; run_harness("fuzz_config", fuzz_config_one); }
static void set_corpus(void **state) { (void)state; run_harness("fuzz_set", fuzz_set_one); }
static void signal_corpus(void **state) { (void)state; run_harness("fuzz_signal", fuzz_signal_one); }
static void table_corpus(void **state) { (void)state; run_harness("fuzz_table", fuzz_table_one); }
static void controller_corpus(void **state) { (void)state; run_harness("fuzz_controller", fuzz_controller_one); }
static void output_corpus(void **state) { (void)state; run_harness("fuzz_output", fuzz_output_one); }
static void hub_motion_corpus(void **state) { (void)state; run_harness("fuzz_hub_motion", fuzz_hub_motion_one); }
static void cli_numbers_corpus(void **state)
{
    (void)state;
    run_harness("fuzz_cli_numbers", fuzz_cli_numbers_one);
}

static void cli_assign_corpus(void **state)
{
    (void)state;
    run_harness("fuzz_cli_assign", fuzz_cli_assign_one);
}

static void sweep_corpus(void **state)
{
    (void)state;
    run_harness("fuzz_sweep", fuzz_sweep_one);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(config_corpus),
        cmocka_unit_test(set_corpus),
        cmocka_unit_test(hub_motion_corpus),
        cmocka_unit_test(signal_corpus),
        cmocka_unit_test(table_corpus),
        cmocka_unit_test(controller_corpus),
        cmocka_unit_test(output_corpus),
        cmocka_unit_test(cli_numbers_corpus),
        cmocka_unit_test(cli_assign_corpus),
        cmocka_unit_test(sweep_corpus),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
