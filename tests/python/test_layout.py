"""The ctypes mirrors of the header's structs, field by field: a small C program compiled with
the system compiler against include/piezolink.h prints sizeof and every offsetof, which must
equal ctypes' (skipped without a C compiler)."""
import os
import shutil
import subprocess

import pytest

from conftest import SOURCE_DIR, have_cc


def include_dirs(pl):
    env = os.environ.get("PIEZOLINK_INCLUDE")
    if env:
        return env.split(os.pathsep)
    # the source tree's header and the build tree's generated piezolink_version.h
    return [os.path.join(SOURCE_DIR, "include"), os.path.join(os.path.dirname(pl.library_path), "include")]


def mirrors(pl):
    L = pl._lib
    out = [(L.Error, "pl_error"), (L.Patch, "pl_patch"), (L.ParamsStruct, "pl_params"),
           (L.DerivedStruct, "pl_derived"), (L.Damping, "pl_damping"),
           (L.ModelOptions, "pl_model_options"), (L.ModeResult, "pl_mode_result"),
           (L.SimRow, "pl_sim_row"), (L.SimOptions, "pl_sim_options"), (L.SimStats, "pl_sim_stats"),
           (L.ExportOptions, "pl_export_options"), (L.Reference, "pl_reference")]
    if L.HAVE_POLES:
        from piezolink._poles import PoleResult
        out.append((PoleResult, "pl_pole_result"))
    return out


@pytest.mark.skipif(not have_cc(), reason="no C compiler (cc)")
def test_struct_layouts_equal_the_header(pl, tmp_path):
    cc = shutil.which(os.environ.get("CC", "cc"))
    lines = ["#include <stddef.h>", "#include <stdio.h>", "#include \"piezolink.h\"", "int main(void) {"]
    expected = []
    for cls, cname in mirrors(pl):
        lines.append('printf("%%s %%zu\\n", "%s", sizeof(%s));' % (cname, cname))
        expected.append("%s %d" % (cname, pl._lib.ctypes.sizeof(cls)))
        for f in cls._fields_:
            name = f[0]
            lines.append('printf("%%s.%%s %%zu\\n", "%s", "%s", offsetof(%s, %s));' % (cname, name, cname, name))
            expected.append("%s.%s %d" % (cname, name, getattr(cls, name).offset))
    lines += ["return 0;", "}"]
    src = tmp_path / "layout.c"
    src.write_text("\n".join(lines) + "\n")
    exe = tmp_path / "layout"
    args = [cc, "-std=c17", "-o", str(exe), str(src)] + ["-I" + d for d in include_dirs(pl)]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, "the mirrors name fields the header lacks:\n" + r.stderr
    got = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")[:-1]
    assert got == expected


def test_stepping_api_follows_the_header(pl):
    """The package enables the stepping API exactly when the header (and so the library) has it."""
    header = open(os.path.join(include_dirs(pl)[0], "piezolink.h")).read()
    assert ("pl_sim_create(" in header) == pl.HAVE_STEPPING
    assert ("pl_poles(" in header) == pl._lib.HAVE_POLES
