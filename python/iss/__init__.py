"""iss: form-finding of interlaced space structures (Nabaei, Baverel & Weinand 2014).

    import iss
    scene = iss.Scene.load("studies/scenes/case-study-v1.json")
    result = iss.solve(scene)                       # newton, all three stages
    print(result.stage("interlaced").energy)        # J
    result.save("r.json")                           # the iss-result/1 file `iss solve --out` writes

The numbers come from the same C++ code as the ``iss`` command (docs/python.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

from . import _iss
from ._errors import SceneError
from ._result import STAGES, CheckReport, Result, Stage, StageCheck, StageForces, StrandForces, StrandShape, check
from ._scene import Crossing, Material, Scene, Strand

__all__ = ["StageCache", "Scene", "Strand", "Crossing", "Material", "SceneError", "solve", "Result", "Stage", "StrandShape",
           "check", "CheckReport", "StageCheck", "StageForces", "StrandForces", "solvers", "SolverInfo", "STAGES"]
__version__ = "0.1.0"


class StageCache:
    """What ``iss.solve`` has solved, by a content hash of each stage's inputs (docs/model.md, "The
    stage cache"): a solve given the cache reuses every stage, strand and overlap component whose
    inputs are unchanged and solves only the rest. Not for solves in several threads at once."""

    def __init__(self):
        self._native = _iss.NativeStageCache()

    def __len__(self) -> int:
        return self._native.size()

    def clear(self) -> None:
        self._native.clear()

    @property
    def counts(self) -> dict:
        """Hits and misses so far, of whole stages and of subproblems."""
        return self._native.counts()


def solve(scene: Scene, solver: str = "newton", stages: Optional[List[str]] = None, start: Optional[Result] = None,
          cache: Optional[StageCache] = None, label: str = "", **options) -> Result:
    """Finds the scene's shape, as ``iss solve SCENE --solver SOLVER`` does, with its defaults.

    ``stages``: a prefix of ``["elastica", "twisted", "interlaced"]`` (None: all three).
    ``start``: an earlier Result of a scene with the same strands, to warm-start every stage from
    its shape (resampled to this scene's edge counts).
    ``cache``: a StageCache: the stages (strands, components) it holds with the same inputs are
    reused rather than solved, and what this solve solves is stored there under ``label``, which
    the stages that reuse it report as ``reused_from``.
    ``options``: the CLI's options by name without dashes: ``tol``, ``constraint_tol``,
    ``max_iter``, ``time_limit`` (s per stage), ``lbfgs_history``, ``feasibility_tol``,
    ``stationarity_tol``, ``threads`` (newton only), ``frame`` (auto, bishop, reference, edges), ``overlap`` (vector, paper),
    ``elastica`` (planar, full), ``perturb``, ``seed``, ``nested``, ``verbose``; any other name is a
    back-end option (``--option KEY=VALUE``).

    The GIL is released while solving: solves of different scenes run in parallel in threads.
    """
    if stages is None:
        last = STAGES[-1]
    else:
        stages = list(stages)
        if not stages or stages != list(STAGES[:len(stages)]):
            raise ValueError(f"stages: {stages!r} is not a prefix of {list(STAGES)} (each stage starts from the one before)")
        last = stages[-1]
    if start is not None and not isinstance(start, Result):
        raise TypeError("start: expected an iss.Result")
    if cache is not None and not isinstance(cache, StageCache):
        raise TypeError("cache: expected an iss.StageCache")
    native = _iss.solve(scene._native(), solver, last, options, None if start is None else start._native,
                        None if cache is None else cache._native, label)
    return Result(native, scene.copy())


@dataclass(frozen=True)
class SolverInfo:
    name: str
    description: str
    needs_hessian: bool
    available: bool
    """False: a back-end of the project this build leaves out."""


def solvers() -> List[SolverInfo]:
    """Every back-end (``iss solvers``): those of this build, then those it leaves out."""
    return [SolverInfo(*t) for t in _iss.solvers()]
