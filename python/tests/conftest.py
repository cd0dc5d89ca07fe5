"""Shared fixtures: the repository's scenes and the iss command of the build the package came from."""
import os
import pathlib
import shutil

import pytest

import iss

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = ROOT / "studies" / "scenes"


def scene_path(name: str) -> pathlib.Path:
    return SCENES / f"{name}.json"


@pytest.fixture(scope="session")
def iss_binary() -> str:
    """build/iss (or $ISS_BINARY). The test command (scripts/run-tests.sh) sets ISS_REQUIRE_CLI=1,
    so there a missing binary fails instead of skipping."""
    path = os.environ.get("ISS_BINARY") or str(ROOT / "build" / "iss")
    if not os.access(path, os.X_OK):
        if os.environ.get("ISS_REQUIRE_CLI") == "1":
            pytest.fail(f"the iss command is not at {path} (ISS_REQUIRE_CLI=1)")
        pytest.skip(f"the iss command is not built at {path}")
    return path


@pytest.fixture(scope="session")
def case_study() -> iss.Scene:
    return iss.Scene.load(scene_path("case-study-v1"))


@pytest.fixture(scope="session")
def case_study_result(case_study) -> iss.Result:
    return iss.solve(case_study)
