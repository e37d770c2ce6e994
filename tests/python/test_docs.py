"""docs/python.md: every ```python block runs, in order, in one namespace (in a temporary
folder), so the page's examples stay true."""
import os
import re

import pytest

from conftest import SOURCE_DIR

DOC = os.path.join(SOURCE_DIR, "docs", "python.md")


def blocks():
    text = open(DOC).read()
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def test_the_page_has_examples_of_the_whole_api():
    code = "\n".join(blocks())
    for name in ("Params.default", ".set(", "from_file", "to_file", "derived", "pl.build", ".modes(",
                 ".freqresp(", "poles", ".matrices(", ".state_space(", "to_scipy", ".export(",
                 ".simulate(", "controller=", "sample_time", "Controller.", ".stepper(", ".advance(",
                 "pl.lqr", "pl.balred", "InvalidInput", "StopFlag", "static_deflection", "deflection"):
        assert name in code, name


def test_the_examples_run(pl, tmp_path, monkeypatch, capsys):
    pytest.importorskip("scipy")  # the page's design and state-space examples use it
    monkeypatch.chdir(tmp_path)
    ns = {}
    for i, code in enumerate(blocks()):
        try:
            exec(compile(code, "%s block %d" % (DOC, i + 1), "exec"), ns)
        except Exception as e:  # name the block in the failure
            pytest.fail("docs/python.md block %d failed: %r" % (i + 1, e))
    out = capsys.readouterr().out
    assert "unknown key" in out and "cannot read" in out
