"""python/iss/_iss.pyi is what nanobind's stubgen makes of the built module (regenerate it with the
command in docs/python.md when the module changes)."""
import pathlib
import subprocess
import sys

from conftest import ROOT


def test_stub_is_current(tmp_path):
    out = tmp_path / "_iss.pyi"
    subprocess.run([sys.executable, "-m", "nanobind.stubgen", "-q", "-m", "iss._iss", "-o", str(out)], check=True)
    assert out.read_text() == (ROOT / "python" / "iss" / "_iss.pyi").read_text(), \
        "python/iss/_iss.pyi is stale: .venv/bin/python -m nanobind.stubgen -m iss._iss -o python/iss/_iss.pyi"
