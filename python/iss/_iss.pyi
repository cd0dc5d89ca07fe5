"""
Native half of the iss package: scenes, the stage pipeline, result files (use `import iss`).
"""

from collections.abc import Mapping


class NativeScene:
    """A validated iss-scene/1 scene (iss::Scene)."""

    @property
    def name(self) -> str: ...

    @property
    def source(self) -> str: ...

    def to_json(self) -> str:
        """The scene as iss-scene/1 JSON text, every field explicit."""

def parse_scene(text: str, source: str) -> NativeScene:
    """
    Parses and validates iss-scene/1 text; raises iss.SceneError naming `source` and the JSON path.
    """

def read_scene_file(path: str) -> NativeScene:
    """Reads and validates an iss-scene/1 file."""

class NativeResult:
    """A pipeline result (iss::PipelineResult)."""

    @property
    def scene(self) -> str: ...

    @property
    def solver(self) -> str: ...

    def stage_count(self) -> int: ...

    def stage(self, arg: int, /) -> dict: ...

    def all_converged(self) -> bool: ...

class NativeStageCache:
    """Stage results by a content hash of their inputs (iss::StageCache)."""

    def __init__(self) -> None: ...

    def size(self) -> int: ...

    def clear(self) -> None: ...

    def counts(self) -> dict: ...

def solve(scene: NativeScene, solver: str, last_stage: str, options: Mapping[str, object], start: NativeResult | None, cache: NativeStageCache | None, label: str) -> NativeResult:
    """Runs the pipeline (the GIL is released while it runs)."""

def save_result(result: NativeResult, path: str) -> None: ...

def load_result(path: str) -> NativeResult:
    """
    Reads an iss-result/1 file; raises ValueError naming the file and JSON path of a bad field.
    """

def check(scene: NativeScene, result: NativeResult) -> dict: ...

def curvatures(scene: NativeScene, result: NativeResult) -> list: ...

def internal_forces(scene: NativeScene, result: NativeResult, stage: int) -> dict: ...

def stage_moments(result: NativeResult, stage: int) -> list: ...

def check_output_target(path: str) -> None:
    """
    Raises OSError when `path` could not be written by write_output_file (docs/output-files.md).
    """

def write_output_file(path: str, content: bytes) -> None:
    """
    Writes `content` whole or not at all, by the project's one writer (docs/output-files.md).
    """

def solvers() -> list: ...
