/* Frequency responses spread over threads (pl_freqresp_threads, pl_freqresp_output_threads,
 * pl_freqresp_mimo_threads, pl_freqresp_mimo_output_threads):
 * the same values, bit for bit, as the serial pl_freqresp for any thread count, the same
 * singular flags and the same errors (under ThreadSanitizer with make check TSAN=1). */
#include "support.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NF 97

static void freqs(double *f, int n)
{
    for (int i = 0; i < n; i++) f[i] = pow(10.0, -1.0 + 5.0 * i / (n - 1));
}

static void same_bits(const double *a, const double *b, int n)
{
    for (int i = 0; i < n; i++)
        if (memcmp(&a[i], &b[i], sizeof(double)) != 0) fail_msg("value %d: %.17g != %.17g", i, a[i], b[i]);
}

static void test_threads_equal_serial(void **state)
{
    (void)state;
    pl_model_kind kinds[3] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL, PL_MODEL_AMM};
    double f[NF], re0[NF], im0[NF], re[NF], im[NF];
    int s0[NF], s1[NF];
    freqs(f, NF);
    for (int c = 0; c < 3; c++) {
        pl_system *s = pl_test_build(NULL, kinds[c], c == 2 ? 6 : 24);
        if (c == 1) s = pl_test_damped(s, 1e-5, 0.0, 0);
        pl_error e = {0};
        assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_TIP, f, NF, re0, im0, s0, &e), PL_OK);
        int thr[5] = {1, 2, 3, 8, 200};
        for (int t = 0; t < 5; t++) {
            memset(re, 0, sizeof re);
            assert_int_equal(pl_freqresp_threads(s, PL_IN_TORQUE, PL_OUT_TIP, f, NF, thr[t], re, im, s1, &e), PL_OK);
            same_bits(re, re0, NF);
            same_bits(im, im0, NF);
            for (int i = 0; i < NF; i++) assert_int_equal(s1[i], s0[i]);
        }
        pl_output *o = NULL;
        assert_int_equal(pl_output_parse(s, "tip", &o, &e), PL_OK);
        assert_int_equal(pl_freqresp_output(s, PL_IN_TORQUE, o, f, NF, re0, im0, s0, &e), PL_OK);
        assert_int_equal(pl_freqresp_output_threads(s, PL_IN_TORQUE, o, f, NF, 4, re, im, s1, &e), PL_OK);
        same_bits(re, re0, NF);
        same_bits(im, im0, NF);
        pl_output_free(o);
        pl_system_free(s);
    }
}

/* Errors: a bad frequency named by its index in the whole array; the first exact resonance of an
 * undamped system (no flag array) as the serial call names it; too many threads. */
static void test_threads_errors(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    double f[NF], re[NF], im[NF];
    freqs(f, NF);
    f[70] = -1.0;
    pl_error e = {0};
    assert_int_equal(pl_freqresp_threads(s, 0, PL_OUT_TIP, f, NF, 4, re, im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "frequency 70 = -1"));
    assert_int_equal(pl_freqresp_threads(s, 0, PL_OUT_TIP, f, NF, 257, re, im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "threads = 257"));
    /* a frequency grid through two exact zeros of sigma: the modes' own frequencies */
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 3, 0, &mr, &e), PL_OK);
    freqs(f, NF);
    f[30] = mr.freq_hz[2];
    f[80] = mr.freq_hz[1];
    pl_error e1 = {0}, e4 = {0};
    pl_status s1 = pl_freqresp(s, 0, PL_OUT_TIP, f, NF, re, im, NULL, &e1);
    pl_status s4 = pl_freqresp_threads(s, 0, PL_OUT_TIP, f, NF, 4, re, im, NULL, &e4);
    assert_int_equal(s1, PL_E_NUMERIC);
    assert_int_equal(s4, s1);
    assert_string_equal(e4.message, e1.message);
    pl_mode_result_free(&mr);
    pl_system_free(s);
}

/* The input-by-output matrices: the same bits as the serial pl_freqresp_mimo(_output) for any
 * thread count, undamped (real kernel) and with modal damping (complex, Woodbury). */
static void test_mimo_threads_equal_serial(void **state)
{
    (void)state;
    int inputs[3] = {PL_IN_TORQUE, 1, PL_IN_TORQUE}, outputs[2] = {PL_OUT_TIP, PL_OUT_THETA};
    size_t m = (size_t)NF * 3 * 2;
    double f[NF], *re0 = malloc(sizeof(double) * m), *im0 = malloc(sizeof(double) * m),
                  *re = malloc(sizeof(double) * m), *im = malloc(sizeof(double) * m);
    int s0[NF], s1[NF];
    assert_non_null(im);
    freqs(f, NF);
    for (int c = 0; c < 2; c++) {
        pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 20);
        if (c == 1) s = pl_test_damped(s, 0.0, 0.01, 3);
        pl_error e = {0};
        assert_int_equal(pl_freqresp_mimo(s, inputs, 3, outputs, 2, f, NF, re0, im0, s0, &e), PL_OK);
        int thr[4] = {1, 2, 5, NF + 3}; /* more threads than frequencies: one each */
        for (int t = 0; t < 4; t++) {
            memset(re, 0, sizeof(double) * m);
            assert_int_equal(pl_freqresp_mimo_threads(s, inputs, 3, outputs, 2, f, NF, thr[t],
                                                      re, im, s1, &e),
                             PL_OK);
            same_bits(re, re0, (int)m);
            same_bits(im, im0, (int)m);
            for (int i = 0; i < NF; i++) assert_int_equal(s1[i], s0[i]);
        }
        pl_output *o[2] = {NULL, NULL};
        assert_int_equal(pl_output_parse(s, "tip_acc", &o[0], &e), PL_OK);
        assert_int_equal(pl_output_parse(s, "strain", &o[1], &e), PL_OK);
        assert_int_equal(pl_freqresp_mimo_output(s, inputs, 3, (const pl_output *const *)o, 2, f, NF, re0, im0, s0, &e),
                         PL_OK);
        assert_int_equal(pl_freqresp_mimo_output_threads(s, inputs, 3, (const pl_output *const *)o, 2, f, NF, 3, re,
                                                         im, s1, &e),
                         PL_OK);
        same_bits(re, re0, (int)m);
        same_bits(im, im0, (int)m);
        pl_output_free(o[0]);
        pl_output_free(o[1]);
        pl_system_free(s);
    }
    /* an undamped system through exact resonances, no flag array: the serial error, and bad
     * arguments reported as the serial call reports them */
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    pl_mode_result mr;
    pl_error e = {0}, e1 = {0}, e4 = {0};
    assert_int_equal(pl_modes(s, 3, 0, &mr, &e), PL_OK);
    f[30] = mr.freq_hz[2];
    f[80] = mr.freq_hz[1];
    pl_status st1 = pl_freqresp_mimo(s, inputs, 3, outputs, 2, f, NF, re, im, NULL, &e1);
    pl_status st4 = pl_freqresp_mimo_threads(s, inputs, 3, outputs, 2, f, NF, 4, re, im, NULL, &e4);
    assert_int_equal(st1, PL_E_NUMERIC);
    assert_int_equal(st4, st1);
    assert_string_equal(e4.message, e1.message);
    st1 = pl_freqresp_mimo(s, inputs, 0, outputs, 2, f, NF, re, im, NULL, &e1);
    st4 = pl_freqresp_mimo_threads(s, inputs, 0, outputs, 2, f, NF, 4, re, im, NULL, &e4);
    assert_int_equal(st1, PL_E_INVALID);
    assert_int_equal(st4, st1);
    assert_string_equal(e4.message, e1.message);
    pl_mode_result_free(&mr);
    pl_system_free(s);
    free(re0), free(im0), free(re), free(im);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mimo_threads_equal_serial),
        cmocka_unit_test(test_threads_equal_serial),
        cmocka_unit_test(test_threads_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
