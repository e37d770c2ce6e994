"""The C library through ctypes: finding and loading libpiezolink.so, the mirrors of the structs
of include/piezolink.h (field by field, in the header's order) and the prototypes of the
functions. Everything else in the package goes through the names defined here."""
import ctypes
import ctypes.util
import os
import sysconfig

from ._version import __version__

c_double_p = ctypes.POINTER(ctypes.c_double)
c_int_p = ctypes.POINTER(ctypes.c_int)

PL_ERROR_LEN = 512
PL_MAX_PATCHES = 32
PL_NAME_LEN = 16

# pl_status
PL_OK, PL_E_INVALID, PL_E_NOMEM, PL_E_IO, PL_E_NUMERIC, PL_E_SOLVER, PL_E_INTERRUPTED, \
    PL_E_EXTERNAL = range(8)
# pl_model_kind, pl_magnetic_field, pl_sim_method, pl_export_format, pl_reference_kind
MODEL_KINDS = {"amm": 0, "fem": 1, "fem-full": 2, "pde": 3}
MAGNETIC = {"element": 0, "root": 1}
METHODS = {"bdf": 0, "adams": 1, "esdirk": 2, "exact": 3, "genalpha": 4}
EXPORT_FORMATS = {"mat": 0, "json": 1, "csv": 2}


class Error(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("message", ctypes.c_char * PL_ERROR_LEN)]


class Patch(ctypes.Structure):
    _fields_ = [("x_start", ctypes.c_double), ("x_end", ctypes.c_double), ("role", ctypes.c_int)]


PARAM_FIELDS = ("hub_inertia", "hub_radius", "a", "c1", "c2", "b", "rho1", "rho2", "tip_mass", "length",
                "c11_beam", "c11_piezo", "mu33", "beta22", "h12")


class ParamsStruct(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in PARAM_FIELDS] + [
        ("n_patches", ctypes.c_int), ("patch", Patch * PL_MAX_PATCHES)]


DERIVED_FIELDS = ("rho_L", "c_L", "h_L", "beta_L", "mu_L", "EI_eff", "h12_critical", "J_total")


class DerivedStruct(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in DERIVED_FIELDS] + [
        ("stability_case", ctypes.c_int)]


DAMPING_MAX_LIST = 64  # PL_DAMPING_MAX_LIST


class Damping(ctypes.Structure):
    _fields_ = [("beta", ctypes.c_double), ("zeta", ctypes.c_double), ("n_modes", ctypes.c_int),
                ("alpha", ctypes.c_double), ("loss_factor", ctypes.c_double),
                ("n_zeta_list", ctypes.c_int), ("zeta_list", ctypes.c_double * DAMPING_MAX_LIST)]


class ModelOptions(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("size", ctypes.c_int), ("magnetic", ctypes.c_int),
                ("damping", Damping), ("stiffening", ctypes.c_int), ("spin_rate", ctypes.c_double)]


class ModeResult(ctypes.Structure):
    _fields_ = [("count", ctypes.c_int), ("omega_rad_s", c_double_p), ("freq_hz", c_double_p),
                ("is_electrical", c_int_p), ("shapes", c_double_p)]


# int (*pl_control_fn)(double t, const double *q, const double *qdot, const double *y,
#                      double *u, void *user); the arrays as addresses (c_void_p gives ints)
CONTROL_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p,
                              ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)


class SimRow(ctypes.Structure):
    # the pointers as addresses: the sink copies them with memmove
    _fields_ = [("t", ctypes.c_double), ("q", ctypes.c_void_p), ("qdot", ctypes.c_void_p),
                ("y", ctypes.c_void_p), ("u", ctypes.c_void_p), ("energy", ctypes.c_double),
                ("tip_rate", ctypes.c_double), ("field", ctypes.c_void_p),
                ("xc", ctypes.c_void_p), ("n_xc", ctypes.c_int)]


SIM_SINK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(SimRow), ctypes.c_void_p)

_SIM_HEAD = [("t_end", ctypes.c_double), ("dt_out", ctypes.c_double), ("rtol", ctypes.c_double),
             ("atol", ctypes.c_double), ("rate_scale", ctypes.c_double),
             ("max_order", ctypes.c_int), ("method", ctypes.c_int), ("linear", ctypes.c_int),
             ("inputs", ctypes.c_void_p), ("controller", CONTROL_FN),
             ("controller_user", ctypes.c_void_p)]
_SIM_TAIL = [("q0", c_double_p), ("qdot0", c_double_p), ("field_points", ctypes.c_int),
             ("max_tip", ctypes.c_double), ("max_steps", ctypes.c_long),
             ("stop", ctypes.POINTER(ctypes.c_int))]
# The stepping API's options add a linear controller block, its sampling and the input limits
# between controller_user and q0.
_SIM_STEPPING = [("ctrl", ctypes.c_void_p), ("sample_time", ctypes.c_double),
                 ("delay", ctypes.c_int), ("u_min", c_double_p), ("u_max", c_double_p)]


class SimOptionsCallback(ctypes.Structure):
    """pl_sim_options of a library without the stepping API."""
    _fields_ = _SIM_HEAD + _SIM_TAIL


class SimOptionsStepping(ctypes.Structure):
    """pl_sim_options of a library with the stepping API (pl_sim_create)."""
    _fields_ = _SIM_HEAD + _SIM_STEPPING + _SIM_TAIL + [("hub_motion", ctypes.c_void_p),
                                                        ("rho_inf", ctypes.c_double)]


STATS_FIELDS_LONG = ("steps", "rhs_evals", "jac_evals", "lin_solves", "nonlin_iters",
                     "err_test_fails")
STATS_FIELDS_DOUBLE = ("t_reached", "peak_tip", "peak_tip_time", "first_extremum_tip",
                       "first_extremum_time", "final_theta", "energy_initial", "energy_final",
                       "wall_seconds")


class SimStats(ctypes.Structure):
    _fields_ = [(n, ctypes.c_long) for n in STATS_FIELDS_LONG] + [
        (n, ctypes.c_double) for n in STATS_FIELDS_DOUBLE]


class ExportOptions(ctypes.Structure):
    _fields_ = [("format", ctypes.c_int), ("max_dense_states", ctypes.c_int),
                ("second_order_only", ctypes.c_int), ("outputs", ctypes.c_void_p),
                ("n_outputs", ctypes.c_int), ("modal_order", ctypes.c_int),
                ("sample_time", ctypes.c_double)]


class Reference(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("angle", ctypes.c_double), ("t0", ctypes.c_double),
                ("duration", ctypes.c_double)]


# ---- finding the library ------------------------------------------------------------------

_NAMES = ("libpiezolink.so", "libpiezolink.so." + ".".join(__version__.split(".")[:2]))


def _candidates():
    """Paths to try, in order: $PIEZOLINK_LIB (the file, or a folder holding it), the lib
    folders of the prefix the package is installed in (PREFIX/lib/python3*/dist-packages/
    piezolink -> PREFIX/lib, PREFIX/lib/<multiarch>, PREFIX/lib64), a build/ folder beside the
    package's source tree, then what ctypes.util.find_library finds."""
    env = os.environ.get("PIEZOLINK_LIB")
    if env:
        if os.path.isdir(env):
            return [os.path.join(env, n) for n in _NAMES], env
        return [env], env
    here = os.path.dirname(os.path.abspath(__file__))
    prefix_lib = os.path.dirname(os.path.dirname(os.path.dirname(here)))
    folders = [prefix_lib]
    multiarch = sysconfig.get_config_var("MULTIARCH")
    if multiarch:
        folders.append(os.path.join(prefix_lib, multiarch))
    folders.append(os.path.join(os.path.dirname(prefix_lib), "lib64"))
    folders.append(os.path.join(os.path.dirname(os.path.dirname(here)), "build"))
    paths = [os.path.join(d, n) for d in folders for n in _NAMES]
    found = ctypes.util.find_library("piezolink")
    if found:
        paths.append(found)
    return paths, None


def _load():
    paths, env = _candidates()
    reasons = []
    for path in paths:
        if env is None and os.path.sep in path and not os.path.exists(path):
            continue
        try:
            return ctypes.CDLL(path), path
        except OSError as e:
            reasons.append(str(e))
    if env is not None:
        raise ImportError("piezolink: PIEZOLINK_LIB = %s: cannot load the library: %s"
                          % (env, "; ".join(reasons) or "no libpiezolink.so there"))
    raise ImportError("piezolink: libpiezolink.so not found (set PIEZOLINK_LIB to the library "
                      "file or its folder, or install it: make install)" +
                      (": " + "; ".join(reasons) if reasons else ""))


lib, path = _load()


def _proto(name, restype, *argtypes):
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = argtypes
    return f


_v = ctypes.c_void_p
_d = ctypes.c_double
_i = ctypes.c_int
_s = ctypes.c_char_p
_err = ctypes.POINTER(Error)
_params = ctypes.POINTER(ParamsStruct)

_proto("pl_version", _s)
_proto("pl_status_name", _s, _i)
version = lib.pl_version().decode()
if version != __version__:
    raise ImportError("piezolink: the library %s is version %s, the Python package %s: install "
                      "them together (make install), or point PIEZOLINK_LIB at the matching "
                      "library" % (path, version, __version__))

_proto("pl_params_default", None, _params)
_proto("pl_params_validate", _i, _params, _err)
_proto("pl_params_derive", None, _params, ctypes.POINTER(DerivedStruct))
_proto("pl_config_load", _i, _s, _params, _err)
_proto("pl_config_set", _i, _params, _s, _err)
_proto("pl_config_write", _i, _s, _params, _err)

_mopts = ctypes.POINTER(ModelOptions)
_proto("pl_model_options_default", None, _mopts)
_proto("pl_config_load_model", _i, _s, _mopts, _err)
_proto("pl_system_options", _mopts, _v)
_proto("pl_system_estimate", _i, _params, _mopts, c_double_p, _err)
_proto("pl_system_build", _i, _params, _mopts, ctypes.POINTER(_v), _err)
_proto("pl_system_free", None, _v)
for _n in ("kind", "size", "ndof", "ninputs", "noutputs", "input_tipforce"):
    _proto("pl_system_" + _n, _i, _v)
_proto("pl_system_dof_name", _s, _v, _i, ctypes.c_char_p)
_proto("pl_system_dof_unit", _s, _v, _i)
_proto("pl_system_dof_is_electrical", _i, _v, _i)
for _n in ("input_name", "input_unit", "output_name", "output_unit"):
    _proto("pl_system_" + _n, _s, _v, _i)
_proto("pl_system_params", _params, _v)
_proto("pl_system_dense", _i, _v, _i, _v, _v, _v, _v, _v, _err)
_proto("pl_system_state_space", _i, _v, _i, _v, _v, _v, _v, _err)
_proto("pl_system_mass_apply", _i, _v, _v, _v, _err)
_proto("pl_system_stiffness_apply", _i, _v, _v, _v, _err)
_proto("pl_system_outputs", None, _v, _v, _v)
_proto("pl_system_deflection", _i, _v, _v, _d, c_double_p, c_double_p, _err)
_proto("pl_system_energy", _i, _v, _v, _v, _v, c_double_p, c_double_p, _err)
_proto("pl_amm_roots", _i, _d, _i, _v, _err)

_proto("pl_modes", _i, _v, _i, _i, ctypes.POINTER(ModeResult), _err)
_proto("pl_mode_result_free", None, ctypes.POINTER(ModeResult))
_proto("pl_stiffness_eigenvalues", _i, _v, ctypes.POINTER(c_double_p), c_int_p, _err)
_proto("pl_free", None, _v)
_proto("pl_pde_frequencies", _i, _params, _i, _v, _err)
_proto("pl_pde_freqresp", _i, _params, _i, _i, _i, _v, _i, _v, _v, _v, _err)
_proto("pl_freqresp", _i, _v, _i, _i, _v, _i, _v, _v, _v, _err)

_proto("pl_signal_parse", _i, _s, ctypes.POINTER(_v), _err)
_proto("pl_signal_free", None, _v)
_proto("pl_signal_eval", _d, _v, _d)
_proto("pl_signal_breaks", _i, _v, _d, _d, _v, _i)

HAVE_STEPPING = hasattr(lib, "pl_sim_create")
SimOptions = SimOptionsStepping if HAVE_STEPPING else SimOptionsCallback
_sopts = ctypes.POINTER(SimOptions)
_proto("pl_sim_options_default", None, _sopts)
_proto("pl_simulate", _i, _v, _sopts, SIM_SINK, _v, ctypes.POINTER(SimStats), _err)
_proto("pl_sim_static_deflection", _i, _v, _v, _v, _err)
if HAVE_STEPPING:
    _proto("pl_sim_create", _i, _v, _sopts, ctypes.POINTER(_v), _err)
    _proto("pl_sim_free", None, _v)
    _proto("pl_sim_reset", _i, _v, _d, _v, _v, _err)
    _proto("pl_sim_set_held_inputs", _i, _v, _v, _err)
    _proto("pl_sim_advance", _i, _v, _d, _err)
    _proto("pl_sim_time", _d, _v)
    for _n in ("q", "qdot", "outputs", "inputs", "controller_states"):
        _proto("pl_sim_" + _n, c_double_p, _v)
    _proto("pl_sim_ncontroller_states", _i, _v)
    _proto("pl_sim_energy", None, _v, c_double_p, c_double_p)
    _proto("pl_sim_get_stats", None, _v, ctypes.POINTER(SimStats))

_eopts = ctypes.POINTER(ExportOptions)
_proto("pl_export_options_default", None, _eopts)
_proto("pl_export", _i, _v, _eopts, _s, _err)

_proto("pl_reference_parse", _i, _s, ctypes.POINTER(Reference), _err)
_proto("pl_controller_parse", _i, _v, _s, ctypes.POINTER(_v), _err)
_proto("pl_controller_state_feedback", _i, _v, _v, ctypes.POINTER(_v), _err)
_proto("pl_controller_lti", _i, _v, _i, _i, _i, _v, _v, _v, _v, _d,
       ctypes.POINTER(_s), ctypes.POINTER(_s), ctypes.POINTER(_s), ctypes.POINTER(_v), _err)
_proto("pl_controller_set_reference", _i, _v, ctypes.POINTER(Reference), _err)
_proto("pl_controller_nstates", _i, _v)
_proto("pl_controller_state_name", _s, _v, _i)
_proto("pl_controller_free", None, _v)

_proto("pl_lqr", _i, _i, _i, _v, _v, _v, _v, _v, _d, _v, _v, _v, _v, _err)
_proto("pl_kalman", _i, _i, _i, _i, _v, _v, _v, _v, _v, _v, _d, _v, _v, _v, _v, _err)
_proto("pl_lqg", _i, _i, _i, _i, _v, _v, _v, _v, _v, _v, _d, _v, _v, _v, _v, _v, _v, _err)
_proto("pl_balred", _i, _i, _i, _i, _v, _v, _v, _v, _d, _d, _i, _d, c_int_p, c_int_p, _v, _v,
       _v, _v, _v, c_double_p, _err)

HAVE_POLES = hasattr(lib, "pl_poles")
HAVE_FREQRESP_MIMO = hasattr(lib, "pl_freqresp_mimo")
if HAVE_FREQRESP_MIMO:
    _proto("pl_freqresp_mimo", _i, _v, _v, _i, _v, _i, _v, _i, _v, _v, _v, _err)
