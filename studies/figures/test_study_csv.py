"""study_csv.py reads the header rows documented in docs/studies.md, and refuses other tables (run by
CTest with the system python3; no third-party packages)."""
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import study_csv  # noqa: E402


def documented_header(table):
    """The header row of `table` (runs.csv, histories.csv) as docs/studies.md writes it."""
    with open(os.path.join(HERE, "..", "..", "docs", "studies.md")) as f:
        for line in f:
            if line.startswith(table + ": "):
                return tuple(line[len(table) + 2:].strip().split(","))
    raise AssertionError(f"docs/studies.md gives no header row for {table}")


class Contract(unittest.TestCase):
    def test_columns_are_the_documented_ones(self):
        self.assertEqual(study_csv.RUNS_COLUMNS, documented_header("runs.csv"))
        self.assertEqual(study_csv.HISTORIES_COLUMNS, documented_header("histories.csv"))

    def test_committed_runs_tables_read(self):
        results = os.path.join(HERE, "..", "..", "results")
        found = 0
        for study in sorted(os.listdir(results)):
            summary = os.path.join(results, study, "summary.md")
            if not os.path.exists(summary):
                continue
            with open(summary) as f:
                if not f.readline().startswith("# Study `"):  # a study's output, not another table
                    continue
                rows = study_csv.read_runs(os.path.join(results, study))
                self.assertTrue(rows, study)
                found += 1
        self.assertGreater(found, 0)

    def test_an_older_table_reads_without_its_newer_columns(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "runs.csv"), "w") as f:
                old = study_csv.RUNS_COLUMNS[:study_csv.OLDEST_RUNS_COLUMNS]
                f.write(",".join(old) + "\n" + ",".join(str(k) for k in range(len(old))) + "\n")
            rows = study_csv.read_runs(d)
            self.assertEqual(rows[0]["run"], "0")
            self.assertNotIn("stationarity", rows[0])

    def test_another_header_is_refused_with_the_file_name(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "runs.csv")
            with open(path, "w") as f:
                f.write(",".join(c for c in study_csv.RUNS_COLUMNS if c != "energy_error") + "\n")
            with self.assertRaises(study_csv.StudyTableError) as e:
                study_csv.read_runs(d)
            self.assertIn(path, str(e.exception))
            self.assertIn("energy_error", str(e.exception))


class DistinctProblems(unittest.TestCase):
    def row(self, scene, stage, label, reused=""):
        return {"scene": scene, "stage": stage, "label": label, "tolerance": "1e-10", "edges": "21",
                "overlap": "vector", "perturbation": "0", "seed": "1", "reused_from": reused}

    def test_a_problem_with_a_reused_row_is_left_out_whole(self):
        runs = [self.row("v1", "elastica", "a"), self.row("v1", "elastica", "b"),
                self.row("v2", "elastica", "a", "v1__a"), self.row("v2", "elastica", "b"),
                self.row("v2", "interlaced", "a"), self.row("v2", "interlaced", "b")]
        kept = study_csv.distinct_problems(runs)
        self.assertEqual([(r["scene"], r["stage"], r["label"]) for r in kept],
                         [("v1", "elastica", "a"), ("v1", "elastica", "b"), ("v2", "interlaced", "a"),
                          ("v2", "interlaced", "b")])

    def test_an_older_table_without_the_column_keeps_every_row(self):
        runs = [self.row("v1", "elastica", "a")]
        del runs[0]["reused_from"]
        self.assertEqual(study_csv.distinct_problems(runs), runs)


if __name__ == "__main__":
    unittest.main()
