"""The two tables a study writes, runs.csv and histories.csv (`iss study`, studies/src/study.cpp), read
in one place. Their header rows are a contract written down in docs/studies.md ("Columns of runs.csv
and histories.csv"); the writer and this reader are each tested against it (tests/test_study.cpp,
studies/figures/test_study_csv.py), so a renamed or moved column fails a test, not a figure."""
import csv
import os

RUNS_COLUMNS = (
    "run", "scene", "solver", "label", "options", "tolerance", "edges", "overlap", "perturbation", "seed", "stage",
    "status", "solver_exit", "iterations", "evals_energy", "evals_gradient", "evals_constraints", "evals_jacobian",
    "evals_hessian", "repeats", "wall_time_s", "wall_time_min_s", "wall_time_max_s", "energy", "energy_error",
    "reference_run", "max_violation", "kkt_residual", "solver_message", "largest_subproblem_iterations",
    "stationarity", "stationarity_floor", "edge_iterations", "reused_from",
)
# Tables written before a column existed end before it: the oldest runs.csv this reader takes stops
# after largest_subproblem_iterations (the stationarity columns came later); its rows lack the rest.
OLDEST_RUNS_COLUMNS = 30
HISTORIES_COLUMNS = (
    "run", "scene", "label", "tolerance", "edges", "overlap", "perturbation", "seed", "stage", "iteration", "energy",
    "energy_error", "max_violation", "time_s", "evaluations",
)


class StudyTableError(Exception):
    """A runs.csv or histories.csv that is not what `iss study` writes; the message names the file."""


def read_table(path, columns, oldest=None):
    """Rows of one table as dicts keyed by its column names (all values strings). The header must be
    `columns`, or its first `oldest` or more of them (an older table)."""
    oldest = len(columns) if oldest is None else oldest
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise StudyTableError(f"{path}: empty file, expected the header row of docs/studies.md")
        if not oldest <= len(header) <= len(columns) or tuple(header) != columns[:len(header)]:
            missing = [c for c in columns if c not in header]
            extra = [c for c in header if c not in columns]
            raise StudyTableError(f"{path}: header differs from docs/studies.md (missing: {', '.join(missing) or '-'}; "
                                  f"unexpected: {', '.join(extra) or '-'}; or in another order)")
        rows = []
        for line, row in enumerate(reader, start=2):
            if len(row) != len(header):
                raise StudyTableError(f"{path}: line {line}: {len(row)} fields, expected {len(header)}")
            rows.append(dict(zip(header, row)))
        return rows


def read_runs(study_dir):
    return read_table(os.path.join(study_dir, "runs.csv"), RUNS_COLUMNS, OLDEST_RUNS_COLUMNS)


def distinct_problems(runs):
    """The rows of the problems that every row of solved itself: a problem (scene, stage, tolerance,
    edges, overlap, start) of which some row was taken from another run (`reused_from`) was timed
    there, so timing tables leave it out and count each distinct problem once. Tables written before
    the column existed reuse nothing."""
    key = lambda r: (r["scene"], r["stage"], r["tolerance"], r["edges"], r["overlap"], r["perturbation"], r["seed"])
    reused = {key(r) for r in runs if r.get("reused_from")}
    return [r for r in runs if key(r) not in reused]


def read_histories(study_dir):
    return read_table(os.path.join(study_dir, "histories.csv"), HISTORIES_COLUMNS)
