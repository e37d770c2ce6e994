"""Params against `piezolink params --json` (bit for bit), files written and read back, overrides
and the derived quantities."""
import math

import pytest

from conftest import cli_json

SECTIONS = {"hub": {"inertia": "hub.inertia", "radius": "hub.radius"},
            "beam": {k: "beam." + k for k in ("length", "thickness", "width", "density", "c11")},
            "piezo": {k: "piezo." + k for k in ("upper_thickness", "lower_thickness", "density",
                                               "c11", "mu33", "beta22", "h12")},
            "payload": {"mass": "payload.mass"}}


def flat(doc):
    out = {}
    for sec, keys in SECTIONS.items():
        for k, key in keys.items():
            out[key] = doc["parameters"][sec][k]
    out["patches"] = [(p["start"], p["end"]) for p in doc["parameters"]["patches"]]
    return out


def test_default_is_the_programs_table1(pl, cli):
    assert pl.Params.default().as_dict() == flat(cli_json("params", "--json"))


def test_set_equals_the_programs_set(pl, cli, tmp_path):
    p = pl.Params.default().set("beam.length", 1.2).set("payload.mass=0.05")
    p.set("patch.2.end", 0.4).set("piezo.h12", 2.5e9)
    doc = cli_json("params", "--json", "--set", "beam.length=1.2", "--set", "payload.mass=0.05",
                   "--set", "patch.2.end=0.4", "--set", "piezo.h12=2.5e9")
    assert p.as_dict() == flat(doc)
    assert p.get("beam.length") == 1.2 and p.length == 1.2
    assert p.get("patch.2.end") == 0.4 and p.get("patches.count") == 4


def test_derived_equals_the_program(pl, cli):
    doc = cli_json("params", "--json", "--set", "payload.mass=0.1")
    d = pl.Params.default().set("payload.mass", 0.1).derived()
    ref = doc["derived"]
    for name in ("rho_L", "c_L", "h_L", "beta_L", "mu_L", "EI_eff", "h12_critical", "J_total"):
        assert getattr(d, name) == ref[name], name
    assert d.stability_case == ref["stability_case"]


def test_file_round_trip_bit_for_bit(pl, cli, tmp_path):
    p = pl.Params.default()
    p.hub_inertia = 0.1 / 3.0
    p.patches = [(0.0, 1.0 / 3.0), (0.5, 0.9)]
    path = tmp_path / "arm.ini"
    p.to_file(path)
    q = pl.Params.from_file(path)
    assert q == p and q.hub_inertia == 0.1 / 3.0
    assert q.as_dict() == flat(cli_json("params", "--json", "-c", path))


def test_from_file_over_a_base(pl, tmp_path):
    path = tmp_path / "m.ini"
    path.write_text("[payload]\nmass = 0.2\n")
    base = pl.Params.default().set("beam.length", 1.5)
    p = pl.Params.from_file(path, base=base)
    assert (p.length, p.tip_mass) == (1.5, 0.2)
    assert base.tip_mass == 0.0


def test_attributes_are_checked_and_undone(pl):
    p = pl.Params.default()
    with pytest.raises(pl.InvalidInput, match=r"beam.length = -1: out of range"):
        p.length = -1.0
    assert p.length == 1.0
    with pytest.raises(pl.InvalidInput, match=r"h12"):
        p.h12 = math.nan
    assert p.h12 == 1e9
    with pytest.raises(pl.InvalidInput, match=r"overlaps"):
        p.patches = [(0.0, 0.5), (0.4, 0.8)]
    assert len(p.patches) == 4
    assert "kg m^2" in type(p).hub_inertia.__doc__


def test_copy_is_independent(pl):
    p = pl.Params.default()
    q = p.copy()
    q.tip_mass = 0.3
    assert p.tip_mass == 0.0 and q != p
