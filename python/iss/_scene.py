"""Scenes (iss-scene/1): editable fields in Python, validated by the C++ reader on every use."""
from __future__ import annotations

import copy
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

from . import _iss
from ._errors import SceneError

Point = Tuple[float, float, float]


def _point(v: Sequence[float]) -> Point:
    x, y, z = (float(c) for c in v)
    return (x, y, z)


@dataclass
class Material:
    """The strip's material and rectangular section (SI units)."""

    E: float = 8.0e9
    """Young's modulus, Pa."""
    nu: float = 0.3
    """Poisson's ratio."""
    width: float = 0.150
    """b, m: along m1, the panel's width."""
    thickness: float = 0.006
    """t, m: along m2, the panel normal."""
    torsion: str = "thin-strip"
    """Torsion constant: ``"thin-strip"`` (b t^3 / 3) or ``"saint-venant"``."""

    def to_dict(self) -> Dict[str, Any]:
        return {"E": self.E, "nu": self.nu, "width": self.width, "thickness": self.thickness, "torsion": self.torsion}


@dataclass
class Strand:
    """One strip: its supports, length, material, edge count and end twists."""

    id: str
    start: Point
    """Support x-bar_0, m."""
    end: Point
    """Support x-bar_n, m."""
    length: float
    """Rest length l_init, m; longer than the span |end - start|."""
    material: Material = field(default_factory=Material)
    edges: int = 21
    twist_start_deg: float = 0.0
    twist_end_deg: float = 0.0
    clamp: str = "end-edge"
    """How stages II and III hold the strand at its supports: ``"end-edge"`` (the paper's rule) or
    ``"support"`` (tangent and director prescribed at the support point, docs/accuracy.md)."""

    def __post_init__(self):
        self.start = _point(self.start)
        self.end = _point(self.end)

    def to_dict(self) -> Dict[str, Any]:
        return {"id": self.id, "start": list(_point(self.start)), "end": list(_point(self.end)),
                "length": self.length, "edges": self.edges, "twist_start_deg": self.twist_start_deg,
                "twist_end_deg": self.twist_end_deg, "clamp": self.clamp, "material": self.material.to_dict()}


@dataclass
class Crossing:
    """Strands stacked at a handle point, top to bottom, ``offset`` m apart."""

    handle: Point
    order: List[str]
    """Strand ids, top to bottom."""
    offset: float = 0.2
    crossing_point: str = "nearest-vertex"
    """Where the overlap sits on each strand: ``"nearest-vertex"`` (the paper's rule) or
    ``"interpolated"`` (the material point nearest the handle, docs/accuracy.md)."""

    def __post_init__(self):
        self.handle = _point(self.handle)
        if isinstance(self.order, str):
            self.order = self.order.split(">")
        self.order = [str(s) for s in self.order]

    def to_dict(self) -> Dict[str, Any]:
        return {"handle": list(_point(self.handle)), "order": ">".join(self.order), "offset": self.offset,
                "crossing_point": self.crossing_point}


class Scene:
    """A scene: strands and crossings, every field editable.

    Edits are validated by the C++ scene reader when the scene is used (``iss.solve``,
    ``iss.check``, ``scene.validate()``), with the same messages as ``iss solve``: an
    ``iss.SceneError`` naming the scene's source and the JSON path of the field, as it appears in
    ``scene.to_dict()`` (``strands[1].length``).
    """

    def __init__(self, name: str, strands: List[Strand], crossings: Optional[List[Crossing]] = None,
                 source: str = "<scene>"):
        self.name = name
        self.strands = list(strands)
        self.crossings = list(crossings or [])
        self.source = source

    # ---- construction ----------------------------------------------------------------------------
    @classmethod
    def load(cls, path: "str | os.PathLike[str]") -> "Scene":
        """Reads and validates an iss-scene/1 file; raises iss.SceneError naming the file and field."""
        path = os.fspath(path)
        return cls._from_native(_iss.read_scene_file(path))

    @classmethod
    def from_dict(cls, d: Dict[str, Any], source: str = "<dict>") -> "Scene":
        """A scene from an iss-scene/1 document (as ``json.load`` gives it, ``defaults`` allowed)."""
        try:
            text = json.dumps(d, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise SceneError(source, "$", f"not a JSON document: {e}") from None
        return cls._from_native(_iss.parse_scene(text, source))

    @classmethod
    def _from_native(cls, native: "_iss.NativeScene") -> "Scene":
        d = json.loads(native.to_json())
        strands = [Strand(id=s["id"], start=s["start"], end=s["end"], length=s["length"],
                          material=Material(**s["material"]), edges=s["edges"],
                          twist_start_deg=s["twist_start_deg"], twist_end_deg=s["twist_end_deg"], clamp=s["clamp"])
                   for s in d["strands"]]
        crossings = [Crossing(handle=c["handle"], order=c["order"], offset=c["offset"], crossing_point=c["crossing_point"])
                     for c in d["crossings"]]
        scene = cls(d["name"], strands, crossings, source=native.source)
        scene._native_cache = (scene._key(), native)
        return scene

    # ---- views -----------------------------------------------------------------------------------
    def to_dict(self) -> Dict[str, Any]:
        """The scene as an iss-scene/1 document, every field explicit (no ``defaults``)."""
        return {"format": "iss-scene/1", "name": self.name, "strands": [s.to_dict() for s in self.strands],
                "crossings": [c.to_dict() for c in self.crossings]}

    def strand(self, id: str) -> Strand:
        """The strand with this id (KeyError when there is none)."""
        for s in self.strands:
            if s.id == id:
                return s
        raise KeyError(id)

    def copy(self) -> "Scene":
        """An independent copy (edit it without touching this one)."""
        return copy.deepcopy(self)

    def validate(self) -> None:
        """Raises iss.SceneError if the current fields do not make a valid scene."""
        self._native()

    def _key(self) -> str:
        return json.dumps(self.to_dict(), allow_nan=True)

    def _native(self) -> "_iss.NativeScene":
        """The C++ scene of the current fields (re-validated after any edit)."""
        key = self._key()
        cached = getattr(self, "_native_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        try:
            text = json.dumps(self.to_dict(), allow_nan=False)
        except ValueError:
            raise SceneError(self.source, _nonfinite_path(self.to_dict()) or "$", "not a finite number") from None
        native = _iss.parse_scene(text, self.source)
        self._native_cache = (key, native)
        return native

    def __deepcopy__(self, memo):
        return Scene(self.name, copy.deepcopy(self.strands, memo), copy.deepcopy(self.crossings, memo), self.source)

    def __repr__(self) -> str:
        return f"Scene({self.name!r}, {len(self.strands)} strands, {len(self.crossings)} crossings)"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self.to_dict() == other.to_dict()


def _nonfinite_path(value, path: str = "") -> Optional[str]:
    """The JSON path (as the C++ reader writes them: strands[0].length) of the first NaN or infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        return path or "$"
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, v in items:
        sub = f"{path}[{key}]" if isinstance(key, int) else (f"{path}.{key}" if path else key)
        found = _nonfinite_path(v, sub)
        if found:
            return found
    return None
