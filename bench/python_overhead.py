"""What a solve costs from Python against the same solve from the CLI (docs/python.md, "Overhead").

    .venv/bin/python bench/python_overhead.py --out results/python-overhead/overhead.md [--repeats 15] [--scene S]

Interleaved repeats, one of each kind per round, so that both see the same machine load; medians and
their ratios, measured in this one run:
  cli        `build/iss solve SCENE --out FILE`, the whole process (start, read, solve, write);
  python     `python -c "import iss; iss.Scene.load(..); iss.solve(..).save(..)"`, the whole process;
  in-process `iss.Scene.load` + `iss.solve` + `result.save` inside this interpreter.
"""
import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import iss

ROOT = pathlib.Path(__file__).resolve().parents[1]

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--repeats", type=int, default=15)
ap.add_argument("--scene", default=str(ROOT / "studies/scenes/case-study-v1.json"))
ap.add_argument("--iss", default=str(ROOT / "build/iss"))
ap.add_argument("--out", help="also write the table here (the project's writer)")
a = ap.parse_args()

times = {"cli": [], "python": [], "in-process": []}
with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "r.json")
    script = (f"import iss; iss.solve(iss.Scene.load({a.scene!r})).save({out!r})")
    for _ in range(a.repeats):
        t = time.perf_counter()
        subprocess.run([a.iss, "solve", a.scene, "--out", out], check=True, stdout=subprocess.DEVNULL)
        times["cli"].append(time.perf_counter() - t)
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", script], check=True)
        times["python"].append(time.perf_counter() - t)
        t = time.perf_counter()
        iss.solve(iss.Scene.load(a.scene)).save(out)
        times["in-process"].append(time.perf_counter() - t)

load = os.getloadavg()
med = {k: statistics.median(v) for k, v in times.items()}
lines = [f"# Python against the CLI: {pathlib.Path(a.scene).name}, newton, {a.repeats} interleaved repeats", "",
         "Made by `.venv/bin/python bench/python_overhead.py --out results/python-overhead/overhead.md`, "
         f"on {os.cpu_count()} cores with a load average of {load[0]:.1f} at the end (other jobs share them; the "
         "ratios come from interleaved repeats, so each kind saw the same load).", "",
         "| how | median (s) | min (s) | max (s) | ratio to cli |", "|---|---|---|---|---|"]
for k, v in times.items():
    lines.append(f"| {k} | {med[k]:.4f} | {min(v):.4f} | {max(v):.4f} | {med[k] / med['cli']:.3f} |")
lines += ["", "`python` includes the interpreter's start and the imports of numpy and iss (with the back-ends' "
          "shared libraries), paid once per session; `in-process` is what each further solve costs from Python."]
text = "\n".join(lines) + "\n"
print(text, end="")
if a.out:
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    iss._iss.write_output_file(a.out, text.encode())
