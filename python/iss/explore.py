"""iss-explore: a local page that shows a scene's equilibrium and re-solves it as the design changes.

    python -m iss.explore studies/scenes/case-study-v1.json [--port 8080] [--host 127.0.0.1]

The page is viser's (PyPI), which ships its own client: nothing is fetched at run time. Every change
(a handle dragged or typed, an overlap order, the offset, a strand's twists, length or span, the edge
count, the back-end) re-solves the scene warm-started from the last converged shape, through a stage
cache (docs/model.md, "The stage cache"): a stage whose inputs did not change is reused, so a handle
move or an order change solves stage III only, a twist change stages II and III, a length change
the strand in all three. Every shape on screen carries its verdict; a change whose solve does not
converge is drawn apart, in red, and never replaces the last converged shape (docs/explorer.md).
"""
from __future__ import annotations

import argparse
import io
import itertools
import json
import math
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

import iss

FIELDS = ("strand", "curvature", "twist rate", "bending energy density")
STRAND_COLOURS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
                  (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
FAILED_COLOUR = (220, 30, 30)


# ---- Geometry of what is drawn ---------------------------------------------------------------------

def vertex_directors(directors: np.ndarray) -> np.ndarray:
    """Per vertex, the mean of the adjacent edges' m1 (ends: their edge's), unit: the ribbon's width
    direction at the vertex."""
    d = np.vstack([directors[:1], directors[:-1] + directors[1:], directors[-1:]])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def ribbon_mesh(vertices: np.ndarray, directors: np.ndarray, width: float) -> Tuple[np.ndarray, np.ndarray]:
    """The strand at its true width: two mesh vertices per centreline vertex, x +- (b/2) m1, and two
    triangles per edge."""
    m = vertex_directors(directors)
    left, right = vertices - 0.5 * width * m, vertices + 0.5 * width * m
    pts = np.empty((2 * len(vertices), 3))
    pts[0::2], pts[1::2] = left, right
    n = len(vertices) - 1
    k = np.arange(n)
    faces = np.concatenate([np.stack([2 * k, 2 * k + 1, 2 * k + 2], 1), np.stack([2 * k + 1, 2 * k + 3, 2 * k + 2], 1)])
    return pts, faces.astype(np.uint32)


def vertex_fields(vertices: np.ndarray, directors: np.ndarray, stiffness: Sequence[float],
                  rest_edge_length: float) -> Dict[str, np.ndarray]:
    """Per centreline vertex, the model's quantities (docs/model.md, "Curvature, twist, stiffness" and
    "Energies"): curvature |kb| / e-bar (1/m), twist rate tau / e-bar (rad/m), and bending energy
    density (J/m): the vertex's bending energy 1/(2 lv) sum_j (B1 (kb . m2^j)^2 + B2 (kb . m1^j)^2) over
    its Voronoi length lv = 2 e-bar, so that density x lv summed over the vertices is the strand's
    bending energy. The end vertices, which carry none, repeat their neighbour's value."""
    e = np.diff(vertices, axis=0)
    ebar = float(rest_edge_length)
    kb = 2 * np.cross(e[:-1], e[1:]) / (ebar ** 2 + np.einsum("ij,ij->i", e[:-1], e[1:]))[:, None]
    t = e / np.linalg.norm(e, axis=1)[:, None]
    m1 = directors
    m2 = np.cross(t, m1)
    B1, B2 = stiffness[0], stiffness[1]
    lv = 2 * ebar
    bend = np.zeros(len(kb))
    for j in (slice(0, -1), slice(1, None)):  # edge i-1 and edge i of vertex i
        bend += B1 * np.einsum("ij,ij->i", kb, m2[j]) ** 2 + B2 * np.einsum("ij,ij->i", kb, m1[j]) ** 2
    bend /= 2 * lv
    # Twist: the angle from m1 of edge i-1, transported onto edge i by the smallest rotation taking
    # t^{i-1} to t^i, to m1^i.
    a, b, u = t[:-1], t[1:], m1[:-1]
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=1)
    cos = np.einsum("ij,ij->i", a, b)
    k = axis / np.where(sin > 1e-15, sin, 1.0)[:, None]  # no turn: any axis, the rotation is the identity
    u = u * cos[:, None] + np.cross(k, u) * sin[:, None] + k * (np.einsum("ij,ij->i", k, u) * (1 - cos))[:, None]
    twist = np.arctan2(np.einsum("ij,ij->i", np.cross(u, m1[1:]), b), np.einsum("ij,ij->i", u, m1[1:]))
    inner = {"curvature": np.linalg.norm(kb, axis=1) / ebar, "twist rate": twist / ebar,
             "bending energy density": bend / lv}
    return {k: np.concatenate([v[:1], v, v[-1:]]) for k, v in inner.items()}


def colour_ramp(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """RGB uint8 from dark blue (lo) through teal to yellow (hi)."""
    s = np.clip((values - lo) / (hi - lo if hi > lo else 1.0), 0, 1)[:, None]
    stops = np.array([[48, 18, 120], [33, 145, 140], [253, 231, 37]], float)
    rgb = np.where(s < 0.5, stops[0] + (stops[1] - stops[0]) * (2 * s), stops[1] + (stops[2] - stops[1]) * (2 * s - 1))
    return rgb.astype(np.uint8)


# ---- The state being explored ------------------------------------------------------------------------

@dataclass
class Shape:
    """One solve's outcome, as shown: its number, its result, and what the page says of it."""
    number: int
    result: "iss.Result"
    scene: "iss.Scene"
    solver: str
    seconds: float              # wall time of the solve call (solve + verdict), s
    smallest_eigenvalue: float  # of the reduced Hessian at the last stage (unit-free); NaN: not computed
    stability_assessed: bool = False

    @property
    def converged(self) -> bool:
        return self.result.converged


def smallest_eigenvalue(result: "iss.Result") -> float:
    last = result.stages[-1].name
    try:
        return float(result.stability(last, k=1)[0])
    except (ValueError, RuntimeError):
        return float("nan")


class Session:
    """A scene, the last converged shape and the last shape, and the stage cache that makes a change
    cost only what it touches. Not thread-safe: the explorer calls it from one worker thread."""

    def __init__(self, scene: "iss.Scene", solver: str = "newton"):
        self.scene = scene
        self.solver = solver
        self.cache = iss.StageCache()
        self.good: Optional[Shape] = None
        self.last: Optional[Shape] = None
        self._count = 0

    def solve(self, scene: "iss.Scene", solver: str, stability: bool = True, **options) -> Shape:
        """Solves `scene` warm-started from the last converged shape (reusing every cached stage) and
        records it; the last converged shape changes only when this one converged. `options` are
        iss.solve's (the CLI's defaults otherwise). Without `stability` the eigenvalue is left to
        assess_stability (the explorer shows the shape first: the eigenvalue costs more than the solve)."""
        t0 = time.perf_counter()
        start = self.good.result if self.good is not None else None
        result = iss.solve(scene, solver=solver, start=start, cache=self.cache, label=f"shape {self._count + 1}",
                           **options)
        seconds = time.perf_counter() - t0
        self._count += 1
        shape = Shape(self._count, result, scene.copy(), solver, seconds, float("nan"))
        if stability:
            self.assess_stability(shape)
        self.last = shape
        if shape.converged:
            self.good = shape
        return shape

    @staticmethod
    def assess_stability(shape: Shape) -> None:
        shape.smallest_eigenvalue = smallest_eigenvalue(shape.result)
        shape.stability_assessed = True


def status_markdown(shape: Shape, shown: Shape, error: Optional[str] = None) -> str:
    """The verdict of `shape` (the latest solve), and which shape is drawn (`shown`)."""
    if error:
        head = f"**Change refused:** {error}  \nShowing shape {shown.number} (converged)."
    elif shape.converged:
        head = f"**shape {shape.number}: converged**, energy {shape.result.stages[-1].energy:.9g} J ({shape.solver})"
    else:
        head = (f"**shape {shape.number}: NOT CONVERGED** ({shape.result.stages[-1].status}), drawn in red; "
                f"the ribbons are shape {shown.number}, the last converged one.")
    rows = ["| stage | verdict | E (J) | viol. | stat. | KKT | it. | ms | solved |",
            "|---|---|---|---|---|---|---|---|---|"]
    for st in shape.result.stages:
        reused = getattr(st, "reused_from", "")
        part = getattr(st, "reused_subproblems", 0)
        solved = f"reused ({reused})" if reused else (f"{st.subproblems - part} of {st.subproblems}" if part else "yes")
        rows.append(f"| {st.name} | {st.status} | {st.energy:.6g} | {st.max_violation:.0e} | {st.stationarity:.0e} | "
                    f"{st.kkt_residual:.0e} | {st.iterations} | {1e3 * st.wall_time_s:.1f} | {solved} |")
    ev = shape.smallest_eigenvalue
    if not shape.stability_assessed:
        stab = "computing ..."
    elif math.isnan(ev):
        stab = "not available"
    else:
        stab = f"{ev:.3g} ({'stable' if ev > 0 else 'UNSTABLE: a saddle'})"
    return "\n".join([head, "", *rows, "", "(viol.: largest violation, m or rad; stat.: the verdict's stationarity "
                      "measure; it.: iterations)  ",
                      f"Smallest reduced-Hessian eigenvalue (unit-free): {stab}  ",
                      f"Solve and verdict: {1e3 * shape.seconds:.1f} ms"])


# ---- The page ----------------------------------------------------------------------------------------

class Explorer:
    """The viser page over a Session: scene drawing, controls, a solve worker that always takes the
    latest change (drags come faster than solves), and the buttons that save and export."""

    def __init__(self, scene_path: str, host: str = "127.0.0.1", port: int = 8080, solver: str = "newton"):
        import viser  # the page's only dependency (iss[explore])

        self.scene_path = scene_path
        self.session = Session(iss.Scene.load(scene_path), solver)
        self.editing = self.session.scene.copy()  # what the controls change; solved as a snapshot
        self.server = viser.ViserServer(host=host, port=port, label="iss-explore")
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large")
        self.server.initial_camera.position = (5.0, -6.0, 4.0)
        self.server.initial_camera.look_at = (0.0, 0.0, 1.0)
        self._lock = threading.Lock()
        self._pending = threading.Event()
        self._idle = threading.Event()
        self._stop = False
        self._syncing = False
        # Observers (the latency benchmark): a shape drawn, and its eigenvalue shown.
        self.on_shape: List[Callable[[Shape], None]] = []
        self.on_stability: List[Callable[[Shape], None]] = []
        self.field = "strand"
        self._nodes: Dict[str, tuple] = {}  # scene node name -> (signature, handle), updated in place
        self._build_gui()
        self._publish(self.session.solve(self.editing.copy(), solver))
        self._worker = threading.Thread(target=self._work, daemon=True)
        self._worker.start()

    # -- controls --
    def _build_gui(self) -> None:
        gui = self.server.gui
        sc = self.editing
        self.status = gui.add_markdown("solving ...")
        with gui.add_folder("Crossings"):
            self.handle_inputs, self.order_inputs, self.gizmos = [], [], []
            for c, cr in enumerate(sc.crossings):
                h = gui.add_vector3(f"handle {c + 1}", tuple(float(v) for v in cr.handle), step=0.01)
                orders = [" > ".join(p) for p in itertools.permutations(cr.order)]
                o = gui.add_dropdown(f"order {c + 1}", orders, initial_value=" > ".join(cr.order))
                g = self.server.scene.add_transform_controls(f"/handles/{c}", scale=0.4, disable_rotations=True,
                                                             position=tuple(float(v) for v in cr.handle))
                h.on_update(lambda ev, c=c: self._handle_typed(c))
                o.on_update(lambda ev, c=c: self._order_changed(c))
                g.on_update(lambda ev, c=c: self._handle_dragged(c))
                self.handle_inputs.append(h), self.order_inputs.append(o), self.gizmos.append(g)
            self.offset_input = gui.add_number("offset d (m)", float(sc.crossings[0].offset) if sc.crossings else 0.2,
                                               min=0.001, step=0.005)
            self.offset_input.on_update(lambda ev: self._edit(self._set_offset))
        with gui.add_folder("Strands"):
            ids = [s.id for s in sc.strands]
            self.strand_pick = gui.add_dropdown("strand", ids, initial_value=ids[0])
            s0 = sc.strands[0]
            self.twist_start = gui.add_slider("start twist (deg)", -360, 360, 1, float(s0.twist_start_deg))
            self.twist_end = gui.add_slider("end twist (deg)", -360, 360, 1, float(s0.twist_end_deg))
            self.length_input = gui.add_number("length (m)", float(s0.length), min=0.01, step=0.01)
            self.span_input = gui.add_number("span (m)", float(np.linalg.norm(np.subtract(s0.end, s0.start))),
                                             min=0.01, step=0.01)
            self.edges_input = gui.add_number("edges (every strand)", int(s0.edges), min=4, max=2000, step=1)
            self.strand_pick.on_update(lambda ev: self._show_strand())
            for w in (self.twist_start, self.twist_end, self.length_input, self.span_input):
                w.on_update(lambda ev: self._edit(self._set_strand))
            self.edges_input.on_update(lambda ev: self._edit(self._set_edges))
        with gui.add_folder("Solve and show"):
            names = [s.name for s in iss.solvers() if s.available]
            self.solver_pick = gui.add_dropdown("back-end", names, initial_value=self.session.solver)
            self.solver_pick.on_update(lambda ev: self._edit(lambda: None))
            self.field_pick = gui.add_dropdown("colour by", FIELDS, initial_value="strand")
            self.field_pick.on_update(lambda ev: self._recolour())
            self.legend = gui.add_markdown("")
        with gui.add_folder("Save and export"):
            for label, fn in (("save scene", self._save_scene), ("save result", self._save_result),
                              ("export GLB", lambda c: self._export(c, "glb")),
                              ("export 3dm", lambda c: self._export(c, "3dm")),
                              ("export OBJ", lambda c: self._export(c, "obj")), ("screenshot", self._screenshot)):
                b = gui.add_button(label)
                b.on_click(lambda ev, fn=fn: fn(ev.client))
            self.message = gui.add_markdown("")

    def _edit(self, change: Callable[[], None]) -> None:
        if self._syncing:
            return
        with self._lock:
            change()
        self._pending.set()

    def _handle_typed(self, c: int) -> None:
        if self._syncing:
            return
        value = tuple(float(v) for v in self.handle_inputs[c].value)
        self._syncing = True
        self.gizmos[c].position = value
        self._syncing = False
        self.set_handle(c, value)

    def _handle_dragged(self, c: int) -> None:
        if self._syncing:
            return
        value = tuple(float(v) for v in self.gizmos[c].position)
        self._syncing = True
        self.handle_inputs[c].value = value
        self._syncing = False
        self.set_handle(c, value)

    def set_handle(self, c: int, position: Sequence[float]) -> None:
        """Moves handle c (what the gizmo and the handle's inputs do) and asks for a solve."""
        def change():
            self.editing.crossings[c].handle = tuple(float(v) for v in position)
        self._edit(change)

    def _order_changed(self, c: int) -> None:
        def change():
            self.editing.crossings[c].order = [s.strip() for s in self.order_inputs[c].value.split(">")]
        self._edit(change)

    def _set_offset(self) -> None:
        for cr in self.editing.crossings:
            cr.offset = float(self.offset_input.value)

    def _current_strand(self):
        return self.editing.strand(self.strand_pick.value)

    def _show_strand(self) -> None:
        s = self._current_strand()
        self._syncing = True
        self.twist_start.value, self.twist_end.value = float(s.twist_start_deg), float(s.twist_end_deg)
        self.length_input.value = float(s.length)
        self.span_input.value = float(np.linalg.norm(np.subtract(s.end, s.start)))
        self._syncing = False

    def _set_strand(self) -> None:
        s = self._current_strand()
        s.twist_start_deg, s.twist_end_deg = float(self.twist_start.value), float(self.twist_end.value)
        s.length = float(self.length_input.value)
        a, b = np.asarray(s.start, float), np.asarray(s.end, float)
        mid, chord = 0.5 * (a + b), (b - a) / np.linalg.norm(b - a)
        half = 0.5 * float(self.span_input.value)
        if abs(2 * half - np.linalg.norm(b - a)) > 1e-12:  # the supports move symmetrically along the chord
            s.start = tuple(float(v) for v in mid - half * chord)
            s.end = tuple(float(v) for v in mid + half * chord)

    def _set_edges(self) -> None:
        for s in self.editing.strands:
            s.edges = int(self.edges_input.value)

    # -- solving --
    def _work(self) -> None:
        while not self._stop:
            if not self._pending.wait(timeout=0.2):
                continue
            self._idle.clear()
            self._pending.clear()
            with self._lock:
                scene = self.editing.copy()
            try:
                shape = self.session.solve(scene, self.solver_pick.value, stability=False)
            except ValueError as e:  # iss.SceneError: the change is refused, the shape stays
                self.status.content = status_markdown(self.session.last, self.session.good, error=str(e))
            else:
                self._publish(shape)
                # The eigenvalue next, unless a newer change already waits (its shape replaces this one).
                if not self._pending.is_set():
                    self.session.assess_stability(shape)
                    self._show_status(shape)
                    self.server.flush()
                    for fn in self.on_stability:
                        fn(shape)
            if not self._pending.is_set():
                self._idle.set()

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Blocks until every requested change has been solved and shown."""
        time.sleep(0.01)
        return self._idle.wait(timeout)

    # -- drawing --
    def _publish(self, shape: Shape) -> None:
        good = self.session.good
        with self.server.atomic():
            if good is not None:
                self._draw_shape(good, "/shape", failed=False)
            if shape.converged:
                self._hide("/failed")
            else:
                self._draw_shape(shape, "/failed", failed=True)
            self._show_status(shape)
        self.server.flush()
        for fn in self.on_shape:
            fn(shape)

    def _show_status(self, shape: Shape) -> None:
        good = self.session.good
        self.status.content = status_markdown(shape, good if good is not None else shape)

    def _node(self, name: str, signature, make: Callable[[], object], update: Callable[[object], None]) -> None:
        """Draws node `name`: updates the one drawn before in place when its `signature` (kind and
        array shapes) is the same, which costs a tenth of making it anew; else replaces it."""
        old = self._nodes.get(name)
        if old is not None and old[0] == signature:
            update(old[1])
            old[1].visible = True
            return
        if old is not None:
            old[1].remove()
        self._nodes[name] = (signature, make())

    def _hide(self, prefix: str) -> None:
        for name, (_, node) in self._nodes.items():
            if name.startswith(prefix):
                node.visible = False

    def _draw_shape(self, shape: Shape, prefix: str, failed: bool) -> None:
        scene = self.server.scene
        stage = shape.result.stages[-1]
        widths = {s.id: s.material.width for s in shape.scene.strands}
        colour_by_field = self.field != "strand" and not failed
        fields = {st.id: vertex_fields(st.vertices, st.directors, st.stiffness, st.rest_edge_length)
                  for st in stage.strands} if colour_by_field else {}
        lo = hi = 0.0
        if colour_by_field:
            allv = np.concatenate([f[self.field] for f in fields.values()])
            lo, hi = float(np.min(allv)), float(np.max(allv))
            self.legend.content = f"{self.field}: {lo:.3g} (blue) to {hi:.3g} (yellow)"
        elif not failed:
            self.legend.content = ""
        for k, st in enumerate(stage.strands):
            pts, faces = ribbon_mesh(st.vertices, st.directors, widths[st.id])
            name = f"{prefix}/ribbon/{st.id}"
            colour = FAILED_COLOUR if failed else STRAND_COLOURS[k % len(STRAND_COLOURS)]
            if not colour_by_field:
                def update(node, pts=pts, colour=colour):
                    node.vertices, node.color = pts, colour
                self._node(name, ("mesh", pts.shape), lambda pts=pts, faces=faces, colour=colour: scene.add_mesh_simple(
                    name, pts, faces, color=colour, side="double", opacity=0.45 if failed else None), update)
            else:  # per-vertex colours travel in a GLB: made anew each time
                import trimesh
                colours = np.repeat(colour_ramp(fields[st.id][self.field], lo, hi), 2, axis=0)
                mesh = trimesh.Trimesh(pts, faces, vertex_colors=colours, process=False)
                self._node(name, ("glb", id(mesh)), lambda mesh=mesh, name=name: scene.add_mesh_trimesh(name, mesh),
                           lambda node: None)
        if failed:
            return
        supports = np.array([p for s in shape.scene.strands for p in (s.start, s.end)], float)
        self._node(f"{prefix}/supports", ("points", supports.shape),
                   lambda: scene.add_point_cloud(f"{prefix}/supports", supports, colors=(40, 40, 40), point_size=0.08,
                                                 point_shape="square"),
                   lambda node: setattr(node, "points", supports))
        # The crossing offsets: a segment from each overlap's top vertex to its bottom vertex.
        ids = {st.id: st for st in stage.strands}
        segs = np.array([[ids[o["top"]].vertices[o["top_vertex"]], ids[o["bottom"]].vertices[o["bottom_vertex"]]]
                         for o in stage.overlaps], float).reshape(-1, 2, 3)
        if len(segs):
            self._node(f"{prefix}/offsets", ("segments", segs.shape),
                       lambda: scene.add_line_segments(f"{prefix}/offsets", segs, colors=(200, 0, 0), line_width=3.0),
                       lambda node: setattr(node, "points", segs))
        else:
            self._hide(f"{prefix}/offsets")

    def _recolour(self) -> None:
        self.field = self.field_pick.value
        if self.session.good is not None:
            with self.server.atomic():
                self._draw_shape(self.session.good, "/shape", failed=False)

    # -- save and export --
    def _download(self, client, name: str, data: bytes) -> None:
        client.send_file_download(name, data)
        self.message.content = f"sent `{name}` ({len(data)} bytes)"

    def _save_scene(self, client) -> None:
        with self._lock:
            d = self.editing.to_dict()
        self._download(client, f"{d.get('name', 'scene')}.json", (json.dumps(d, indent=1) + "\n").encode())

    def _require_good(self) -> Optional[Shape]:
        if self.session.good is None:
            self.message.content = "no converged shape to save yet"
        return self.session.good

    def _save_result(self, client) -> None:
        good = self._require_good()
        if good:
            with tempfile.TemporaryDirectory() as d:
                path = os.path.join(d, "result.json")
                good.result.save(path)
                with open(path, "rb") as f:
                    self._download(client, f"{good.scene.name}-shape-{good.number}.json", f.read())

    def _export(self, client, fmt: str) -> None:
        good = self._require_good()
        if not good:
            return
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, f"shape.{fmt}")
            try:
                good.result.export(path)  # the format from the extension (.glb: binary glTF)
            except (ImportError, ValueError, OSError, RuntimeError) as e:  # 3dm without rhino3dm
                self.message.content = f"export {fmt} failed: {e}"
                return
            with open(path, "rb") as f:
                self._download(client, f"{good.scene.name}-shape-{good.number}.{fmt}", f.read())

    def _screenshot(self, client) -> None:
        import imageio.v3 as iio
        image = client.get_render(height=720, width=1280)
        self._download(client, "iss-explore.png", iio.imwrite("<bytes>", image, extension=".png"))

    def close(self) -> None:
        self._stop = True
        self._worker.join(timeout=5)
        self.server.stop()


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="iss-explore", description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", help="an iss-scene/1 file")
    ap.add_argument("--port", type=int, default=8080)
    ap.add_argument("--host", default="127.0.0.1", help="address to serve on (default: this machine only)")
    ap.add_argument("--solver", default="newton", help="the back-end to start with")
    args = ap.parse_args(argv)
    try:
        explorer = Explorer(args.scene, host=args.host, port=args.port, solver=args.solver)
    except ValueError as e:  # iss.SceneError names the file and field
        print(f"iss-explore: {e}", file=sys.stderr)
        return 2
    print(f"iss-explore: http://{args.host}:{args.port}/ (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        explorer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
