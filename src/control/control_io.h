/* Private interface of the controller constructors (src/control): the block's allocation, the
 * measurement rows of plant signals, and controller files read into named variables (.mat,
 * .json, .csv), then checked against a model. The text readers take memory so that the fuzz
 * harness (tests/fuzz/fuzz_controller.c) drives them without files. */
#ifndef PL_CONTROL_IO_H
#define PL_CONTROL_IO_H

#include "controller.h"
#include "system.h"

#define PL_CTL_NAME 24 /* longest signal name + 1 (a coordinate name has at most 15 characters, + "_dot") */

/* ---- the block (controller.c) ------------------------------------------------------------ */

/* A zeroed controller for s: nm measurements, nc states, nd driven inputs; Sx (nm x 2nq) unless
 * full_state, R (nm x 2) always (pl_ctl_finish drops it when unused), Ac Bc Cc when nc > 0, Dc
 * and in with at least one element, nc state names. NULL (err set) when out of memory. */
pl_controller *pl_ctl_new(const pl_system *s, int nm, int nc, int nd, int full_state,
                          pl_error *err);
/* Fills R: theta_ref enters the measurements that are exactly theta (row e_theta of Sx, or the
 * theta entry of a full state), theta_ref' those that are exactly theta'; frees R when there
 * is none. Sets ref = ref0. */
void pl_ctl_finish(pl_controller *c);

/* ---- plant signals (signals.c) ----------------------------------------------------------- */

/* Output k of s as a row on q (nq values): y_k = row . q, as pl_system_outputs. */
void pl_ctl_output_row(const pl_system *s, int k, double *row);
/* The slope difference w'(x_end) - w'(x_start) across patch k (0-based) as a row on q (nq
 * values), rad per unit of q. */
pl_status pl_ctl_patch_slope_row(const pl_system *s, int k, double *row, pl_error *err);
/* The row on x = [q; q'] (2 nq values) of the plant signal `name`: an output, an output + "_dot"
 * (its rate), a coordinate or a coordinate + "_dot". Returns 1 when found, 0 otherwise. */
int pl_ctl_signal_row(const pl_system *s, const char *name, double *row);
/* The row on x of a measured signal: a name of pl_ctl_signal_row, or a named output of the
 * state alone (pl_output_parse: voltage:K of a sensor patch, strain@X, hub_rate, tip_abs,
 * charge:K, ...). PL_E_INVALID with pl_output_parse's message for an unknown name, and for an
 * output that depends on q'' or on u (tip_acc, voltage:K of a both patch), which a measurement
 * of the controller cannot take (an algebraic loop). */
pl_status pl_ctl_measurement_row(const pl_system *s, const char *name, double *row, pl_error *err);
/* Index of the plant input called `name`, -1 if none. */
int pl_ctl_input_index(const pl_system *s, const char *name);
/* The name of state j of x = [q; q'] (as piezolink export's state_names) in buf; returns buf. */
const char *pl_ctl_state_name(const pl_system *s, int j, char buf[PL_CTL_NAME]);

/* ---- builders shared by the specs, the files and the in-memory constructors -------------- */

/* u = -K (x - x_ref), K nu x 2nq column-major; `label` starts the messages ("K", a file). */
pl_status pl_ctl_state_feedback(const pl_system *s, const char *label, const double *K,
                                pl_controller **out, pl_error *err);
pl_status pl_ctl_lti(const pl_system *s, const char *label, int nc, int nm, int nd,
                     const double *Ac, const double *Bc, const double *Cc, const double *Dc,
                     double Ts, const char *const *inputs, const char *const *outputs,
                     const char *const *state_names, pl_controller **out, pl_error *err);

/* ---- text helpers (ctl_text.c) ----------------------------------------------------------- */

#define PL_CTL_QUOTE 72
/* text cut to 60 characters ("..." after), control and non-ASCII bytes as '?': safe inside a
 * one-line message. Returns buf. */
const char *pl_ctl_quote(const char *text, char buf[PL_CTL_QUOTE]);
/* The same for len bytes that need not end with a NUL. */
const char *pl_ctl_quote_n(const char *text, size_t len, char buf[PL_CTL_QUOTE]);
/* The whole file (at most 1 GiB) in a buffer that ends with a NUL (not counted in *len);
 * PL_E_IO when it cannot be read. The caller frees *text with pl_free. */
pl_status pl_ctl_read_file(const char *path, char **text, size_t *len, pl_error *err);
/* 1 when the bytes are only blanks (spaces, tabs, line ends). */
int pl_ctl_blank(const char *text, size_t len);

/* ---- named variables of a controller file (ctl_vars.c) ----------------------------------- */

typedef enum pl_ctl_kind {
    PL_CTL_EMPTY = 0,  /* [] or a 0 x n array: an empty matrix or an empty list of names */
    PL_CTL_MATRIX = 1, /* rows x cols doubles, column-major */
    PL_CTL_NAMES = 2   /* rows names */
} pl_ctl_kind;

typedef struct pl_ctl_var {
    char name[PL_CTL_NAME];
    pl_ctl_kind kind;
    int rows, cols;
    double *v;
    char (*str)[PL_CTL_NAME];
} pl_ctl_var;

#define PL_CTL_MAX_VARS 8
typedef struct pl_ctl_vars {
    int n;
    pl_ctl_var var[PL_CTL_MAX_VARS];
} pl_ctl_vars;

/* The variables a file may hold (NULL-terminated). */
extern const char *const pl_ctl_gain_names[];
extern const char *const pl_ctl_lti_names[];

void pl_ctl_vars_free(pl_ctl_vars *v);
const pl_ctl_var *pl_ctl_vars_find(const pl_ctl_vars *v, const char *name);
/* A new variable (zeroed) named `name`, or NULL (err set) when the file holds it twice. */
pl_ctl_var *pl_ctl_vars_add(pl_ctl_vars *v, const char *file, const char *name, pl_error *err);
/* allowed as "a, b, c" for messages. */
const char *pl_ctl_names_list(const char *const *allowed, char *buf, size_t len);

/* Readers: `file` names the source in messages ("FILE: why", "FILE:LINE: why"). */
pl_status pl_ctl_json_text(const char *file, const char *text, size_t len,
                           const char *const *allowed, pl_ctl_vars *out, pl_error *err);
/* A gain as CSV: "input,<state names>" then "<input name>,<gains>" rows, or rows of numbers. */
pl_status pl_ctl_gain_csv_text(const char *file, const char *text, size_t len, pl_ctl_vars *out,
                               pl_error *err);
pl_status pl_ctl_mat_file(const char *path, const char *const *allowed, pl_ctl_vars *out,
                          pl_error *err);

/* The controllers of the files' variables, checked against s. */
pl_status pl_ctl_gain_from_vars(const pl_system *s, const char *file, const pl_ctl_vars *v,
                                pl_controller **out, pl_error *err);
pl_status pl_ctl_lti_from_vars(const pl_system *s, const char *file, const pl_ctl_vars *v,
                               pl_controller **out, pl_error *err);

#endif
