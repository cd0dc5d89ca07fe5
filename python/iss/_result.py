"""Results: the stages of a solve, as NumPy arrays; iss-result/1 files; the check."""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Dict, List, Optional

import numpy as np

from . import _iss
from ._scene import Scene

STAGES = ("elastica", "twisted", "interlaced")


@dataclass(frozen=True)
class StrandShape:
    """One strand's shape at the end of a stage."""

    id: str
    vertices: np.ndarray
    """(n+1, 3) float64, m."""
    directors: np.ndarray
    """(n, 3) float64: m1 of each edge, the panel's width direction, unit, perpendicular to the edge."""
    rest_edge_length: float
    """e-bar, m."""
    stiffness: tuple
    """(B1, B2, GJ), N m^2: bending within the panel plane (about m2), out of it (about m1), torsion."""
    bending_energy: float
    twisting_energy: float

    @property
    def energy(self) -> float:
        """Bending plus twisting energy, J."""
        return self.bending_energy + self.twisting_energy


@dataclass(frozen=True)
class Stage:
    """One stage's result; ``status`` is the workbench's verdict (``"converged"`` or how it failed)."""

    name: str
    """``"elastica"``, ``"twisted"`` or ``"interlaced"``."""
    status: str
    energy: float
    """Total elastic energy, J."""
    bending_energy: float
    twisting_energy: float
    max_violation: float
    """Largest constraint violation, m or rad."""
    kkt_residual: float
    """The relative KKT residual at the returned point (reported; the verdict uses ``stationarity``)."""
    stationarity: float
    """The verdict's stationarity measure (docs/verdict.md): converged needs it within 1e-10."""
    stationarity_floor: float
    stable: bool
    """Whether the reduced Hessian is positive definite there (the verdict's second-order flag)."""
    iterations: int
    subproblems: int
    largest_subproblem_iterations: int
    """The most iterations any one subproblem (a strand, a connected group of strands) took."""
    wall_time_s: float
    solver_exit: str
    solver_message: str
    evaluations: Dict[str, int]
    history: Dict[str, np.ndarray]
    """Per iteration: ``iteration``, ``energy``, ``max_violation``, ``time_s``, ``evaluations``,
    ``kkt_residual`` (NaN where the back-end has no such measure), one float64 array each."""
    strands: List[StrandShape]
    overlaps: List[Dict[str, Any]]
    reused_from: str = ""
    """Empty when this solve solved the stage; else the ``label`` of the solve it was taken from,
    whole, through the ``cache`` given to ``iss.solve`` (its iterations and times are that solve's)."""
    reused_subproblems: int = 0
    """Subproblems (strands, overlap components) taken from the cache instead of solved."""

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def strand(self, id: str) -> StrandShape:
        for s in self.strands:
            if s.id == id:
                return s
        raise KeyError(id)


def _stage_from_dict(d: Dict[str, Any]) -> Stage:
    strands = [StrandShape(**s) for s in d.pop("strands")]
    return Stage(strands=strands, **d)


class Result:
    """What ``iss.solve`` returns (or ``Result.load`` reads): ``stages`` in order.

    ``scene`` is the scene it was solved from (``None`` for a loaded file without one; pass it to
    ``Result.load`` for what needs it: ``check``, ``stability``, ``internal_forces``).
    """

    def __init__(self, native: "_iss.NativeResult", scene: Optional[Scene]):
        self._native = native
        self.scene = scene
        self._stages: Optional[List[Stage]] = None

    @property
    def solver(self) -> str:
        return self._native.solver

    @property
    def stages(self) -> List[Stage]:
        if self._stages is None:
            self._stages = [_stage_from_dict(self._native.stage(k)) for k in range(self._native.stage_count())]
        return self._stages

    def stage(self, name: str) -> Stage:
        """The stage of this name (KeyError when the solve stopped before it)."""
        for s in self.stages:
            if s.name == name:
                return s
        raise KeyError(f"no stage {name!r} in this result (stages: {', '.join(s.name for s in self.stages)})")

    @property
    def converged(self) -> bool:
        """Every stage converged by the workbench's verdict."""
        return self._native.all_converged()

    def save(self, path: "str | os.PathLike[str]") -> None:
        """Writes the iss-result/1 file ``iss solve --out`` writes, whole or not at all
        (docs/output-files.md: a device, FIFO or directory is refused with OSError)."""
        _iss.save_result(self._native, os.fspath(path))

    @classmethod
    def load(cls, path: "str | os.PathLike[str]", scene: Optional[Scene] = None) -> "Result":
        """Reads an iss-result/1 file (ValueError naming the file and field when malformed)."""
        native = _iss.load_result(os.fspath(path))
        if scene is not None and scene.name != native.scene:
            raise ValueError(f"{os.fspath(path)}: the result is for scene {native.scene!r}, not {scene.name!r}")
        return cls(native, scene)

    def _stage_index(self, stage: str) -> int:
        for k, s in enumerate(self.stages):
            if s.name == stage:
                return k
        raise KeyError(f"no stage {stage!r} in this result (stages: {', '.join(s.name for s in self.stages)})")

    def stability(self, stage: str = "interlaced", k: int = 6) -> np.ndarray:
        """The ``k`` smallest eigenvalues (ascending) of the Hessian of the Lagrangian on the null
        space of the constraints' Jacobian at the stage's shape, in the problem's unit-free scales
        (``iss check --curvature``; ``tests/test_stability.cpp``). All positive: a strict local
        minimum, a shape the structure can hold; a negative one: a saddle."""
        index = self._stage_index(stage)
        if k < 1:
            raise ValueError("k: expected a positive count")
        curv = _iss.curvatures(self._scene("stability")._native(), self._native)
        return np.array(curv[index]["eigenvalues"][:k])

    def internal_forces(self, stage: str = "interlaced") -> "StageForces":
        """Per strand: bending moments about m1 and m2, twisting moment (N m, at the interior
        vertices 1 ... n-1) and axial force (N, per edge, positive in tension, from the multipliers
        of the edge-length constraints), docs/python.md."""
        index = self._stage_index(stage)
        d = _iss.internal_forces(self._scene("internal_forces")._native(), self._native, index)
        return StageForces(stage=stage, strands=[StrandForces(**s) for s in d["strands"]],
                           multiplier_residual=d["multiplier_residual"])

    def export(self, path: "str | os.PathLike[str]", format: Optional[str] = None, stage: str = "interlaced") -> None:
        """Writes the stage's shape as ``obj``, ``gltf`` (binary .glb), ``3dm`` (Rhino, needs
        rhino3dm) or ``csv`` (``format`` None: from the file's extension), whole or not at all
        (docs/output-files.md). The ribbons are at the strands' true widths, in metres."""
        from . import export as _export
        _export.export(self, path, format=format, stage=stage)

    def _scene(self, what: str) -> Scene:
        if self.scene is None:
            raise ValueError(f"{what} needs the scene: Result.load(path, scene=iss.Scene.load(...))")
        return self.scene

    def __repr__(self) -> str:
        parts = ", ".join(f"{s.name} {s.status} {s.energy:.6g} J" for s in self.stages)
        return f"Result({self.solver}: {parts})"


@dataclass(frozen=True)
class StrandForces:
    """Internal forces of one strand (docs/python.md, "Internal forces")."""

    id: str
    curvature_m1: np.ndarray
    """(n-1,) at vertices 1 ... n-1: the curvature binormal's component on m1 over e-bar, 1/m."""
    curvature_m2: np.ndarray
    """(n-1,): its component on m2, 1/m."""
    twist_rate: np.ndarray
    """(n-1,): the discrete twist over e-bar, rad/m."""
    moment_m1: np.ndarray
    """(n-1,): bending moment about m1 (the width axis; out of the panel plane), B2 curvature_m1, N m."""
    moment_m2: np.ndarray
    """(n-1,): bending moment about m2 (the panel normal; in the panel plane), B1 curvature_m2, N m."""
    twisting_moment: np.ndarray
    """(n-1,): GJ twist_rate, N m."""
    axial_force: np.ndarray
    """(n,) per edge, N, positive in tension: the edge-length constraint's multiplier plus the bending
    energy's sensitivity to the edge's length (docs/python.md); NaN on the edges the stage clamps
    (0 and n-1 in stages II and III)."""


@dataclass(frozen=True)
class StageForces:
    stage: str
    strands: List[StrandForces]
    multiplier_residual: float
    """max|g + A^T lambda| / max(1, max|g|) at the multipliers: how well they balance the energy."""

    def strand(self, id: str) -> StrandForces:
        for s in self.strands:
            if s.id == id:
                return s
        raise KeyError(id)


@dataclass(frozen=True)
class StageCheck:
    """One stage as ``iss check`` recomputes it from vertices and directors alone."""

    name: str
    energy: float
    max_violation: float
    kkt_residual: float
    stationarity: float
    feasible: bool
    stationary: bool
    converged: bool
    line: str


@dataclass(frozen=True)
class CheckReport:
    """``ok``: the result is consistent with its scene (no ``mismatches``)."""

    ok: bool
    mismatches: List[str]
    stages: List[StageCheck]

    def __bool__(self) -> bool:
        return self.ok


def check(scene: Scene, result: Result) -> CheckReport:
    """What ``iss check SCENE RESULT`` does: recomputes every energy, violation and verdict of the
    result's file from its vertices and directors, against the scene."""
    d = _iss.check(scene._native(), result._native)
    return CheckReport(ok=d["ok"], mismatches=list(d["mismatches"]), stages=[StageCheck(**s) for s in d["stages"]])
