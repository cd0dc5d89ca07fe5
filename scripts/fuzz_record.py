#!/usr/bin/env python3
"""Appends one fuzzing run to results/fuzz/runs.csv from libFuzzer's log (scripts/run-fuzzer.sh calls it
when ISS_FUZZ_RECORD=1; the campaign's record, results/fuzz/README.md, sums these rows).

    scripts/fuzz_record.py LOG TARGET SECONDS [--out results/fuzz/runs.csv] [--note TEXT]

Columns: date, target, seconds asked, executions, executions per second, coverage (libFuzzer's cov:
edges, ft: features), corpus (units / size) at the end, findings (sanitizer or crash reports), note.
A run stopped before its end has no final stats: its last status line counts."""
import argparse
import csv
import datetime
import io
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from output_file import OutputFileError, write_output_file  # noqa: E402

COLS = ["date", "target", "seconds", "executions", "exec_per_s", "cov", "ft", "corpus_units", "corpus_size",
        "findings", "note"]


def parse(log):
    with open(log, errors="replace") as f:
        text = f.read()
    status = re.findall(r"^#(\d+)\s+\w+\s+cov: (\d+) ft: (\d+) corp: (\d+)/(\S+)", text, re.M)
    if not status:
        raise SystemExit("fuzz_record.py: %s: no libFuzzer status line" % log)
    n, cov, ft, units, size = status[-1]
    execs = re.search(r"stat::number_of_executed_units:\s*(\d+)", text)
    rate = re.search(r"stat::average_exec_per_sec:\s*(\d+)", text)
    # Every crash, timeout, leak or sanitizer report ends with the input written as an artifact.
    findings = len(re.findall(r"Test unit written to", text))
    return {"executions": execs.group(1) if execs else n, "exec_per_s": rate.group(1) if rate else "",
            "cov": cov, "ft": ft, "corpus_units": units, "corpus_size": size, "findings": findings}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("target")
    ap.add_argument("seconds")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                  "results", "fuzz", "runs.csv"))
    ap.add_argument("--note", default="")
    a = ap.parse_args()
    row = dict(parse(a.log), date=datetime.date.today().isoformat(), target=a.target, seconds=a.seconds, note=a.note)
    rows = []
    if os.path.exists(a.out):
        with open(a.out, newline="") as f:
            rows = list(csv.DictReader(f))
    rows.append(row)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    try:
        write_output_file(a.out, buf.getvalue())
    except OutputFileError as e:
        print("fuzz_record.py: %s" % e, file=sys.stderr)
        return e.exit_code
    print("fuzz_record.py: %s: %s executions, cov %s, ft %s, corpus %s units" % (
        a.target, row["executions"], row["cov"], row["ft"], row["corpus_units"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
