"""The examples of examples/ run (the handle sweep on 3 positions), and write what they say."""
import subprocess
import sys

from conftest import ROOT

EXAMPLES = ROOT / "examples"


def run(*args):
    return subprocess.run([sys.executable, *map(str, args)], check=True, capture_output=True, text=True).stdout


def test_case_study_example(tmp_path):
    out = run(EXAMPLES / "case_study.py", "--out", tmp_path / "r.json")
    assert "interlaced" in out and "converged" in out and (tmp_path / "r.json").stat().st_size > 0


def test_handle_sweep_example(tmp_path):
    # The plot needs matplotlib, which the test command does not install (scripts/run-examples.sh
    # draws it); the sweep, its warm starts and its stability numbers run here.
    out = run(EXAMPLES / "handle_sweep.py", "--steps", "3")
    assert out.count("converged") == 3
    smallest = [float(line.split("smallest eigenvalue ")[1].split(",")[0]) for line in out.splitlines()]
    assert all(v > 0 for v in smallest)


def test_export_rhino_example(tmp_path):
    import rhino3dm
    out = tmp_path / "weave.3dm"
    run(EXAMPLES / "export_rhino.py", "--out", out)
    m = rhino3dm.File3dm.Read(str(out))
    assert len(m.Layers) == 3 and len(m.Objects) == 6
    assert (tmp_path / "weave.glb").read_bytes()[:4] == b"glTF"
