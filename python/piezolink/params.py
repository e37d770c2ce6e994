"""The robot's physical parameters (pl_params): the paper's Table 1 by default, parameter files
(pl_config_load, pl_config_write), "section.key=value" overrides (pl_config_set) and the derived
per-unit-length quantities (pl_params_derive). SI units throughout."""
import collections
import ctypes
import os

from . import _lib
from .errors import InvalidInput, check

# The parameter file's section.key of each field (docs/config.md).
CONFIG_KEYS = {
    "hub.inertia": "hub_inertia", "hub.radius": "hub_radius", "beam.length": "length", "beam.thickness": "a",
    "beam.width": "b", "beam.density": "rho1", "beam.c11": "c11_beam",
    "piezo.upper_thickness": "c1", "piezo.lower_thickness": "c2", "piezo.density": "rho2",
    "piezo.c11": "c11_piezo", "piezo.mu33": "mu33", "piezo.beta22": "beta22", "piezo.h12": "h12",
    "payload.mass": "tip_mass",
}

Derived = collections.namedtuple("Derived", _lib.DERIVED_FIELDS + ("stability_case",))
Derived.__doc__ = """Per-unit-length quantities of the paper's nomenclature (pl_derived): rho_L
(kg/m), c_L (N m^2), h_L (V), beta_L (m^3/F), mu_L (H m), EI_eff = c_L - h_L^2/beta_L (N m^2),
h12_critical (V/m), J_total (rigid-body inertia, kg m^2) and stability_case (1 harmonic,
2 divergent, 3 trivial; eqs. 47-49)."""


def _field(name, doc):
    def get(self):
        return getattr(self._p, name)

    def put(self, value):
        old = getattr(self._p, name)
        setattr(self._p, name, float(value))
        try:
            self.validate()
        except Exception:
            setattr(self._p, name, old)
            raise

    return property(get, put, doc=doc)


def _err():
    return _lib.Error()


class Params:
    """Physical parameters of the robot. Params.default() is Table 1 of the paper; attributes
    read and write the fields (an assignment is checked with pl_params_validate and undone if
    refused); set("beam.length", 0.8) applies a parameter-file key."""

    hub_inertia = _field("hub_inertia", "I_h, hub moment of inertia, kg m^2 (hub.inertia)")
    hub_radius = _field("hub_radius", "r, distance of the beam root from the hub axis, m (hub.radius)")
    a = _field("a", "beam (core) thickness, m (beam.thickness)")
    c1 = _field("c1", "upper piezo layer thickness, m (piezo.upper_thickness)")
    c2 = _field("c2", "lower piezo layer thickness, m (piezo.lower_thickness)")
    b = _field("b", "width of beam and layers, m (beam.width)")
    rho1 = _field("rho1", "beam density, kg/m^3 (beam.density)")
    rho2 = _field("rho2", "piezo density, kg/m^3 (piezo.density)")
    tip_mass = _field("tip_mass", "m_3, point payload at x = L, kg (payload.mass)")
    length = _field("length", "L, link length, m (beam.length)")
    c11_beam = _field("c11_beam", "c11^M, beam elastic stiffness, N/m^2 (beam.c11)")
    c11_piezo = _field("c11_piezo", "c11^S, piezo elastic stiffness, N/m^2 (piezo.c11)")
    mu33 = _field("mu33", "magnetic permeability, H/m (piezo.mu33)")
    beta22 = _field("beta22", "dielectric impermeability, m/F (piezo.beta22)")
    h12 = _field("h12", "piezoelectric coupling, V/m (piezo.h12)")

    def __init__(self, struct=None):
        """Table 1 (as Params.default()), or a copy of a _lib.ParamsStruct."""
        self._p = _lib.ParamsStruct()
        if struct is None:
            _lib.lib.pl_params_default(ctypes.byref(self._p))
        else:
            ctypes.pointer(self._p)[0] = struct

    @classmethod
    def default(cls):
        """The paper's Table 1 with its four equal actuator patches."""
        return cls()

    @classmethod
    def from_file(cls, path, base=None):
        """Reads the parameter file PATH (INI, docs/config.md) over `base` (default Table 1).
        A bad line raises InvalidInput "FILE:LINE: key = value: why (allowed: ...)"; an
        unreadable file piezolink.IOError."""
        p = cls() if base is None else base.copy()
        e = _err()
        check(_lib.lib.pl_config_load(os.fsencode(path), ctypes.byref(p._p), ctypes.byref(e)), e)
        return p

    def to_file(self, path):
        """Writes the parameters as a file that from_file reads back bit for bit (%.17g),
        atomically ("-" is standard output)."""
        e = _err()
        check(_lib.lib.pl_config_write(os.fsencode(path), ctypes.byref(self._p), ctypes.byref(e)), e)

    def set(self, key, value=None):
        """Applies one override, set("beam.length", 0.8) or set("beam.length=0.8") (the keys
        of the parameter file; patch.N.start/end; patches.count=K keeps the first K). Returns
        self. Refused overrides raise InvalidInput and leave the parameters unchanged."""
        if value is None:
            assignment = str(key)
        else:
            v = repr(float(value)) if not isinstance(value, (int, str)) else str(value)
            assignment = "%s=%s" % (key, v)
        e = _err()
        check(_lib.lib.pl_config_set(ctypes.byref(self._p), assignment.encode(), ctypes.byref(e)), e)
        return self

    def get(self, key):
        """The value of a parameter-file key ("beam.length", "patch.2.end", "patches.count")."""
        if key in CONFIG_KEYS:
            return getattr(self._p, CONFIG_KEYS[key])
        if key == "patches.count":
            return self._p.n_patches
        parts = key.split(".")
        if len(parts) == 3 and parts[0] == "patch" and parts[2] in ("start", "end"):
            k = int(parts[1])
            if 1 <= k <= self._p.n_patches:
                return self.patches[k - 1][0 if parts[2] == "start" else 1]
        raise KeyError(key)

    @property
    def patches(self):
        """Actuator patches as (x_start, x_end) pairs, m; assign a list of pairs to replace
        them (at most 32, inside [0, L], disjoint)."""
        return [(self._p.patch[i].x_start, self._p.patch[i].x_end)
                for i in range(self._p.n_patches)]

    @patches.setter
    def patches(self, pairs):
        pairs = [(float(a), float(b)) for a, b in pairs]
        if len(pairs) > _lib.PL_MAX_PATCHES:
            raise InvalidInput("patches = %d: too many (allowed: 0 to %d)"
                               % (len(pairs), _lib.PL_MAX_PATCHES))
        old = self.copy()
        self._p.n_patches = len(pairs)
        for i, (xa, xb) in enumerate(pairs):
            self._p.patch[i].x_start, self._p.patch[i].x_end = xa, xb
        try:
            self.validate()
        except Exception:
            ctypes.pointer(self._p)[0] = old._p
            raise

    def validate(self):
        """Checks every field (pl_params_validate); raises InvalidInput naming the first bad one."""
        e = _err()
        check(_lib.lib.pl_params_validate(ctypes.byref(self._p), ctypes.byref(e)), e)
        return self

    def derived(self):
        """The per-unit-length quantities and the stability case (a Derived tuple)."""
        d = _lib.DerivedStruct()
        _lib.lib.pl_params_derive(ctypes.byref(self._p), ctypes.byref(d))
        return Derived(*[getattr(d, n) for n in Derived._fields])

    def copy(self):
        return Params(self._p)

    def as_dict(self):
        """{section.key: value} of every scalar parameter, plus "patches": the pairs."""
        d = {k: getattr(self._p, f) for k, f in CONFIG_KEYS.items()}
        d["patches"] = self.patches
        return d

    def __eq__(self, other):
        return isinstance(other, Params) and self.as_dict() == other.as_dict()

    def __repr__(self):
        items = ", ".join("%s=%r" % (f, getattr(self._p, f)) for f in _lib.PARAM_FIELDS)
        return "Params(%s, patches=%r)" % (items, self.patches)
