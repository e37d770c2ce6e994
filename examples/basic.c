/* The piezolink C API in a few lines: the paper's robot (Table 1), its assumed-modes model,
 * the first natural frequencies and one point of the torque-to-tip frequency response.
 * Build against the installed library:  cc basic.c $(pkg-config --cflags --libs piezolink) */
#include <piezolink.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

int main(void)
{
    /* the library loaded is the one the header describes */
    char version[32];
    snprintf(version, sizeof version, "%d.%d.%d", PL_VERSION_MAJOR, PL_VERSION_MINOR, PL_VERSION_PATCH);
    if (strcmp(version, pl_version()) != 0) {
        fprintf(stderr, "basic: header %s, library %s\n", version, pl_version());
        return 1;
    }
    pl_params p;
    pl_params_default(&p); /* Table 1 */
    pl_error err = {0};
    pl_model_options model;
    pl_model_options_default(&model); /* reduced FEM, 16 elements, undamped */
    model.kind = PL_MODEL_AMM;
    model.size = 8; /* modes */
    pl_system *sys = NULL;
    if (pl_system_build(&p, &model, &sys, &err) != PL_OK) {
        fprintf(stderr, "basic: %s\n", err.message);
        return 1;
    }
    pl_mode_result modes;
    if (pl_modes(sys, 4, 0, &modes, &err) != PL_OK) {
        fprintf(stderr, "basic: %s\n", err.message);
        pl_system_free(sys);
        return 1;
    }
    for (int i = 0; i < modes.count; i++) printf("mode %d: %.6f Hz\n", i, modes.freq_hz[i]);
    double f = 1.0, re, im; /* Hz */
    pl_status st = pl_freqresp(sys, PL_IN_TORQUE, PL_OUT_TIP, &f, 1, &re, &im, NULL, &err);
    if (st == PL_OK) printf("torque -> tip at %g Hz: %.6g m/(N m)\n", f, hypot(re, im));
    else fprintf(stderr, "basic: %s\n", err.message);
    /* the first elastic mode of the hub-beam system is 3.386 Hz (the exact linearized PDE) */
    int ok = st == PL_OK && modes.count == 4 && fabs(modes.freq_hz[1] - 3.386) < 5e-3;
    pl_mode_result_free(&modes);
    pl_system_free(sys);
    return ok ? 0 : 1;
}
