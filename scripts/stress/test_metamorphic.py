#!/usr/bin/env python3
"""End-to-end check of the metamorphic suite on its first base, the case study's variant 1 (one
equilibrium per stage, so every twin must agree): generates it and its five twins, solves them with
newton and ipopt-exact through `iss study`, and requires scripts/stress/metamorphic.py to find every
twin agreeing with its base and the two back-ends agreeing with each other. Run by CTest:

    scripts/stress/test_metamorphic.py BUILD/iss
"""
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
ISS = None


class MetamorphicCaseStudy(unittest.TestCase):
    def test_case_study_twins_agree(self):
        d = tempfile.mkdtemp(prefix="iss-metamorphic-")
        try:
            suite = os.path.join(d, "suite")
            subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "make-metamorphic-scenes.py"), "--bases", "1",
                            "--peer-bases", "0", "--out", suite], check=True, capture_output=True)
            names = sorted(os.listdir(os.path.join(suite, "scenes")))
            self.assertEqual(names, ["b0000-mirror.json", "b0000-permute.json", "b0000-reverse.json",
                                     "b0000-rotate.json", "b0000-units.json", "b0000.json"])
            r = subprocess.run([ISS, "study", os.path.join(suite, "metamorphic.json"), "--out-root", d],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            out = os.path.join(d, "report")
            r = subprocess.run([sys.executable, os.path.join(HERE, "metamorphic.py"), "--manifest",
                                os.path.join(suite, "manifest.json"), "--out", out,
                                os.path.join(d, "stress-metamorphic")], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(os.path.join(out, "metamorphic.md")) as f:
                text = f.read()
            # 5 twins x 2 back-ends x 3 stages, every one converged and agreeing.
            twins = text[text.index("### Twins against their base"):text.index("### Every disagreement")]
            rows = [l for l in twins.splitlines() if l.startswith("| newton |") or l.startswith("| ipopt-exact |")]
            self.assertEqual(len(rows), 10, text)
            for row in rows:
                cells = [c.strip() for c in row.strip("|").split("|")]
                self.assertEqual(cells[3:], ["3", "3", "3", "**0**", "0", "0"], row)
            self.assertIn("they agree on 18 and **disagree on 0**", text)
            self.assertIn("| newton | 6 | 6 | 6 | 6 | 6 |", text)  # every run converged on every stage
            with open(os.path.join(out, "metamorphic-findings.csv"), newline="") as f:
                self.assertEqual(list(csv.DictReader(f)), [])
        finally:
            shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: test_metamorphic.py BUILD/iss")
    ISS = sys.argv.pop(1)
    unittest.main()
