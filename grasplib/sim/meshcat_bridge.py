"""The PyBullet → meshcat bridge: draw a simulation in a browser, record it as an animation, export it as HTML.

Every body's visual shapes (``getVisualShapeData``: meshes, boxes, cylinders, capsules, spheres, colours) become
meshcat geometry under ``/meshcat/<prefix>/<body>/<link>/<shape>``; each link node is posed at the link's centre of
mass frame, which PyBullet reports directly for bases and links alike, and each shape node holds the shape's fixed
offset from it (PyBullet gives visual frames relative to the URDF link frame, collision frames relative to the
centre of mass; both are converted). ``detail="collision"`` draws the collision meshes instead of the visual ones —
a few hundred kB for the Panda instead of 9 MB, which keeps exported HTML files small.

* :func:`show` draws (and re-draws: it clears its own path first) the bodies of a client in a visualizer;
  :func:`update` moves them to the client's current state.
* :func:`record` returns a :class:`Recording` that samples the bodies' poses into a ``meshcat.animation.Animation``
  (use its :meth:`Recording.observer` as a trial's observer); :func:`export_html` writes a visualizer or a recording
  as one self-contained HTML file (``Visualizer.static_html()``: the viewer's JavaScript and every drawing command
  embedded), playable offline.
* :func:`camera_frustum`, :func:`grasp_marker` and :func:`rectangle_marker` draw the camera, the chosen gripper
  pose and the grasping rectangle.
* :func:`frame_scene` points the viewer's camera at the table's centre from as near as keeps the drawn bodies (the
  table, the robot and the objects) in view, :func:`set_camera` from any eye; :func:`show` frames the scene it
  draws, so a live viewer and an exported replay both open on it instead of meshcat's default view from 3 m.

A live viewer is ``meshcat.Visualizer()`` (its server listens on 127.0.0.1); :func:`offline_visualizer` gives a
visualizer with no server at all (an in-process window keeping the scene tree exactly as the server does), for
recording and export in tests and notebooks. :func:`close` shuts a live server down.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import math
import os
import re
import signal
import subprocess
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as g
import numpy as np
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

from .. import paths
from ..files import atomic_write
from ._pybullet import p
from .robot import EyeToHandCamera, pose_matrix

_WHITE = (1.0, 1.0, 1.0, 1.0)
_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


# -- an in-process window -----------------------------------------------------------------------------------------


class OfflineWindow:
    """A stand-in for ``meshcat.visualizer.ViewerWindow`` with no server: it keeps the scene tree with the same
    semantics as ``meshcat.servers.zmqserver`` (set_object resets properties, delete removes a subtree …) and
    returns the same static HTML from :meth:`get_scene`."""

    def __init__(self):
        self.tree = SceneTree()
        self.web_url = ""
        self.server_proc = None
        self._ids: dict[str, str] = {}

    def _renumber(self, x):
        """meshcat names geometries and materials by time-based ``uuid1``; renumber them in order of first use so
        that the same scene exports the same bytes (a committed replay must not change on a re-run)."""
        if isinstance(x, dict):
            return {k: self._renumber(v) for k, v in x.items()}
        if isinstance(x, list):
            return [self._renumber(v) for v in x]
        if isinstance(x, str) and _UUID.fullmatch(x):
            return self._ids.setdefault(x, str(uuid.UUID(int=len(self._ids) + 1)))
        return x

    def send(self, command) -> None:
        data = self._renumber(command.lower())
        packed = umsgpack.packb(data)
        path = [x for x in data["path"].split("/") if x]
        kind = data["type"]
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object, node.properties = packed, []
        elif kind == "set_property":
            # the viewer applies a node's properties in order, so only the last value of each one counts: keep
            # that one (the server keeps them all), and re-framing the camera does not pile up commands
            node = find_node(self.tree, path)
            node.properties = [q for q in node.properties if umsgpack.unpackb(q)["property"] != data["property"]]
            node.properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"meshcat command {kind!r} is not supported offline")

    def get_scene(self) -> str:
        """The static HTML of the scene (what the meshcat server answers to ``get_scene``)."""
        from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

        commands = []
        for node in walk(self.tree):
            if node.object is not None:
                commands.append(create_command(node.object))
            commands += [create_command(q) for q in node.properties]
            if node.transform is not None:
                commands.append(create_command(node.transform))
            if node.animation is not None:
                commands.append(create_command(node.animation))
        js = Path(VIEWER_ROOT, "main.min.js").read_text()
        return ("<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>MeshCat</title></head>\n<body>\n"
                '<div id="meshcat-pane"></div>\n<script>\n' + js + "\n</script>\n<script>\n"
                'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
                + "".join(commands)
                + "\n</script>\n<style>body {margin: 0; } #meshcat-pane {width: 100vw; height: 100vh; "
                "overflow: hidden;}</style>\n</body>\n</html>\n")


def offline_visualizer() -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` on an :class:`OfflineWindow` (no server, no network)."""
    return meshcat.Visualizer(window=OfflineWindow())


def _die_with_parent() -> None:
    """In the child, before exec: ask Linux to SIGTERM it when its parent dies (a killed Jupyter kernel runs no
    atexit handler, so meshcat's own clean-up never comes)."""
    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def live_viewer() -> meshcat.Visualizer:
    """A live ``meshcat.Visualizer`` whose server listens on 127.0.0.1 and dies with this process, even when the
    process is killed (as nbval and JupyterLab stop kernels); :func:`close` stops it earlier."""
    from meshcat.servers.zmqserver import match_web_url, match_zmq_url

    proc = subprocess.Popen([sys.executable, "-u", "-m", "meshcat.servers.zmqserver"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, start_new_session=True,
                            preexec_fn=_die_with_parent if sys.platform == "linux" else None)
    line = ""
    while "zmq_url" not in line:  # the server prints its zmq url, then its web url
        line = proc.stdout.readline().decode()
        if not line and proc.poll() is not None:
            raise RuntimeError(f"the meshcat server exited at start with code {proc.returncode}")
    zmq_url = match_zmq_url(line.strip())
    match_web_url(proc.stdout.readline().decode().strip())
    atexit.register(_stop, proc)
    vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis.window.server_proc = proc
    return vis


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def close(vis: meshcat.Visualizer) -> None:
    """Shut down the server a ``meshcat.Visualizer()`` started (nothing to do for an offline one)."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None:
        _stop(proc)


# -- geometry -----------------------------------------------------------------------------------------------------


def _colour(rgba) -> int:
    r, gr, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba[:3])
    return (r << 16) | (gr << 8) | b


def _material(rgba) -> g.MeshLambertMaterial:
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return g.MeshLambertMaterial(color=_colour(rgba), opacity=opacity, transparent=opacity < 1.0)


def _cluster(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering simplification: merge vertices in the same ``cell`` (m) grid cell, drop degenerate and
    duplicate faces. ``cell <= 0`` returns the mesh unchanged."""
    if cell <= 0:
        return vertices, faces
    keys = np.floor(vertices / cell).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    merged = np.zeros((len(counts), 3))
    np.add.at(merged, inverse, vertices)
    merged /= counts[:, None]
    f = inverse[faces]
    ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = np.unique(f[ok], axis=0)
    return merged, f


@functools.lru_cache(maxsize=256)
def _mesh_parts(filename: str, scale: tuple[float, float, float], cell: float) -> tuple:
    """A mesh file's parts as ``((vertices float32 (V, 3), faces uint32 (F, 3), rgba or None), …)``, scaled and
    simplified; the rgba is the part's material diffuse colour when the file has several materials."""
    import trimesh

    loaded = trimesh.load(filename, process=False)
    meshes = list(loaded.geometry.values()) if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = []
    for m in meshes:
        if len(m.faces) == 0:
            continue
        v, f = _cluster(np.asarray(m.vertices, float) * np.asarray(scale), np.asarray(m.faces), cell)
        if len(f) == 0:
            continue
        mat = getattr(getattr(m, "visual", None), "material", None)
        diffuse = getattr(mat, "diffuse", None) if len(meshes) > 1 else None
        rgba = tuple(float(c) / 255 for c in diffuse) if diffuse is not None else None
        parts.append((v.astype(np.float32), f.astype(np.uint32), rgba))
    return tuple(parts)


def _com_frame(client, body: int, link: int) -> tuple[np.ndarray, np.ndarray]:
    """``(world_T_com, link_T_com)`` ``4×4`` of a link (``-1`` the base)."""
    if link == -1:
        pos, orn = client.getBasePositionAndOrientation(body)
        info = client.getDynamicsInfo(body, -1)
        return pose_matrix(pos, orn), pose_matrix(info[3], info[4])
    ls = client.getLinkState(body, link, computeForwardKinematics=True)
    return pose_matrix(ls[0], ls[1]), pose_matrix(ls[2], ls[3])


def body_shapes(client, body: int, detail: str = "visual", cell: float = 0.002) -> list[tuple]:
    """The drawable shapes of a body: ``[(link, geometry, material, com_T_shape 4×4), …]``.

    ``detail="visual"`` the visual shapes (meshes simplified on a ``cell`` m grid), ``"collision"`` the collision
    meshes coloured like the link's visual shape in place of visual meshes (a link without a collision mesh keeps
    its visual one). Planes become a thin 10 m box.
    """
    if detail not in ("visual", "collision"):
        raise ValueError(f"detail must be 'visual' or 'collision', got {detail!r}")
    visual = client.getVisualShapeData(body)
    colour_of = {}
    out = []
    links = sorted({v[1] for v in visual})
    # a URDF's cylinder is a mesh without a file to Bullet (its convex hull): its link keeps its visual cylinder
    collision_meshes = {link: [c for c in client.getCollisionShapeData(body, link)
                               if c[2] == p.GEOM_MESH and os.path.isfile(_name(c[4]))]
                        for link in links} if detail == "collision" else {}
    for v in visual:
        link, geom, dims, fname, pos, orn, rgba = v[1], v[2], v[3], v[4], v[5], v[6], v[7]
        colour_of.setdefault(link, rgba)
        if detail == "collision" and geom == p.GEOM_MESH and collision_meshes[link]:
            continue  # drawn from the collision data below
        _, link_T_com = _com_frame(client, body, link)
        T = np.linalg.inv(link_T_com) @ pose_matrix(pos, orn)
        out += _shape(link, geom, dims, fname.decode() if isinstance(fname, bytes) else fname, T, rgba, cell)
    if detail == "collision":
        for link in links:
            for c in collision_meshes[link]:
                T = pose_matrix(c[5], c[6])
                out += _shape(link, c[2], c[3], _name(c[4]), T, colour_of.get(link, _WHITE), 0.0)
    return out


def _name(fname) -> str:
    return fname.decode() if isinstance(fname, bytes) else fname


def _shape(link, geom, dims, fname, T, rgba, cell) -> list[tuple]:
    mat = _material(rgba)
    if geom == p.GEOM_BOX:
        return [(link, g.Box([float(d) for d in dims[:3]]), mat, T)]
    if geom == p.GEOM_SPHERE:
        return [(link, g.Sphere(float(dims[0])), mat, T)]
    if geom in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):
        # PyBullet: dims = (length, radius); three.js cylinders stand along +y, PyBullet's along +z
        Rx = np.eye(4)
        Rx[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
        shapes = [(link, g.Cylinder(float(dims[0]), float(dims[1])), mat, T @ Rx)]
        if geom == p.GEOM_CAPSULE:
            for s in (-1, 1):
                E = np.eye(4)
                E[2, 3] = s * float(dims[0]) / 2
                shapes.append((link, g.Sphere(float(dims[1])), mat, T @ E))
        return shapes
    if geom == p.GEOM_PLANE:
        E = np.eye(4)
        E[2, 3] = -0.0005
        return [(link, g.Box([10.0, 10.0, 0.001]), _material((0.93, 0.93, 0.93, 1.0)), T @ E)]
    if geom == p.GEOM_MESH:
        if not fname or not os.path.isfile(fname):
            raise FileNotFoundError(f"mesh {fname!r} of link {link} not found: cannot draw it")
        parts = _mesh_parts(fname, tuple(float(d) for d in dims[:3]), float(cell))
        white = tuple(float(c) for c in rgba) == _WHITE
        return [(link, g.TriangularMeshGeometry(v, f), _material(part_rgba if (white and part_rgba) else rgba), T)
                for v, f, part_rgba in parts]
    raise ValueError(f"unsupported PyBullet geometry type {geom} on link {link}")


def _body_key(client, body: int) -> str:
    name = client.getBodyInfo(body)[1].decode() or "body"
    return f"body{body:02d}_{name}"


def _link_key(link: int) -> str:
    return f"link{link + 1:02d}"


def _bodies(client, bodies) -> list[int]:
    return sorted(client.getBodyUniqueId(i) for i in range(client.getNumBodies())) if bodies is None else list(bodies)


def show(vis: meshcat.Visualizer, client, bodies: list[int] | None = None, detail: str = "visual",
         prefix: str = "pybullet", frame: bool = True) -> dict:
    """Draw ``bodies`` (default: all) of ``client`` under ``vis[prefix]`` at their current poses, and (``frame``)
    point the viewer's camera at them with :func:`frame_scene`.

    The path is cleared first, so re-running a cell redraws instead of piling up. Returns the drawn paths
    ``{body id: path}``.
    """
    root = vis[prefix]
    root.delete()
    drawn = {}
    for b in _bodies(client, bodies):
        key = _body_key(client, b)
        counts: dict[int, int] = {}
        for link, geom, mat, T in body_shapes(client, b, detail):
            k = counts.get(link, 0)
            counts[link] = k + 1
            node = root[key][_link_key(link)][f"shape{k:02d}"]
            node.set_object(geom, mat)
            node.set_transform(T)
        drawn[b] = f"/meshcat/{prefix}/{key}"
    update(vis, client, list(drawn), prefix)
    if frame and drawn:
        frame_scene(vis, client, list(drawn))
    return drawn


def update(vis, client, bodies: list[int] | None = None, prefix: str = "pybullet") -> None:
    """Pose every link node of ``bodies`` at the client's current state. ``vis`` is a visualizer or an animation
    frame (``animation.at_frame(vis, k)``); bodies no longer in the client are skipped (counted as removed)."""
    alive = set(_bodies(client, None))
    root = vis[prefix]
    for b in _bodies(client, bodies):
        if b not in alive:
            continue
        key = _body_key(client, b)
        links = [-1] + list(range(client.getNumJoints(b)))
        for link in links:
            world_T_com, _ = _com_frame(client, b, link)
            root[key][_link_key(link)].set_transform(world_T_com)


# -- the viewer's camera ------------------------------------------------------------------------------------------

CAMERA_PATH = "/Cameras/default"  # meshcat's camera rig, kept at the world origin
CAMERA_OBJECT = CAMERA_PATH + "/rotated/<object>"  # the camera itself, in the rig's y-up ("rotated") frame


@dataclass(frozen=True)
class CameraFraming:
    """How :func:`frame_scene` places the viewer's camera: along ``direction`` from the world origin (world axes,
    towards the eye; the default looks from in front of the robot, to its left and above), at the nearest
    distance from which every corner of the scene's bounding box lies inside ``margin`` of the view. The view is
    meshcat's camera: a ``fov`` (degrees, vertical) perspective camera on a pane at least ``aspect`` wide for
    its height. Bodies larger than ``ignore_larger_than`` (m) along an axis — the 10 m floor plane — do not count
    as the scene."""

    direction: tuple[float, float, float] = (1.0, 0.8, 0.75)
    margin: float = 0.92
    fov: float = 75.0
    aspect: float = 4 / 3
    ignore_larger_than: float = 5.0


def set_camera(vis: meshcat.Visualizer, eye) -> None:
    """Put the viewer's camera at ``eye`` (3,), world metres, looking at the world origin — the table's centre
    in :mod:`grasplib.sim.world`.

    meshcat's orbit controls turn the camera about the origin of ``/Cameras/default`` while three.js points it at
    the world origin, so the two agree only with that rig at the origin: it is put there, and the camera at
    ``eye`` in the rig's y-up frame (world ``(x, y, z)`` is ``(x, z, -y)`` there). Both are ordinary drawing
    commands, so a live viewer, a browser connecting later and an exported HTML replay all open on this view; the
    mouse turns and zooms it from there as usual.
    """
    eye = np.asarray(eye, float).reshape(3)
    if not np.linalg.norm(eye) > 0:
        raise ValueError(f"the camera's eye {eye.tolist()} is the point it looks at, the world origin")
    vis[CAMERA_PATH].set_transform(np.eye(4))
    vis[CAMERA_OBJECT].set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])


def scene_bounds(client, bodies: list[int] | None = None,
                 ignore_larger_than: float = CameraFraming.ignore_larger_than) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` (3,) world metres: the box around PyBullet's AABBs of every link of ``bodies`` (default: all),
    leaving out bodies larger than ``ignore_larger_than`` m along an axis (a ground plane)."""
    los, his = [], []
    for b in _bodies(client, bodies):
        boxes = [np.array(client.getAABB(b, link)) for link in range(-1, client.getNumJoints(b))]
        lo, hi = np.min([x[0] for x in boxes], axis=0), np.max([x[1] for x in boxes], axis=0)
        if np.all(hi - lo <= ignore_larger_than):
            los.append(lo)
            his.append(hi)
    if not los:
        raise ValueError(f"no body of at most {ignore_larger_than} m to frame among {_bodies(client, bodies)}")
    return np.min(los, axis=0), np.max(his, axis=0)


def view_basis(direction) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(u, right, up)`` unit (3,): ``u`` from the origin towards an eye along ``direction``, and the image's
    right and up axes of a camera there looking at the origin with world ``+z`` up."""
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    right = np.cross(-u, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        raise ValueError(f"the view direction {np.asarray(direction).tolist()} is vertical: no image up axis")
    right /= np.linalg.norm(right)
    return u, right, np.cross(right, -u)


def frame_scene(vis: meshcat.Visualizer, client, bodies: list[int] | None = None,
                framing: CameraFraming = CameraFraming()) -> np.ndarray:
    """Point the viewer's camera at the world origin (the table's centre) from ``framing.direction``, as near as
    keeps the box of :func:`scene_bounds` — the table, the robot at its edge, the objects — inside the view.
    Returns the eye (3,), world metres."""
    lo, hi = scene_bounds(client, bodies, framing.ignore_larger_than)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    u, right, up = view_basis(framing.direction)
    t = math.tan(math.radians(framing.fov) / 2) * framing.margin
    # a corner p is in view from d·u when its offsets across the view fit in the cone at its depth d − p·u
    across = np.maximum(np.abs(corners @ up) / t, np.abs(corners @ right) / (t * framing.aspect))
    distance = float(np.max(corners @ u + across))
    eye = max(distance, 0.1) * u
    set_camera(vis, eye)
    return eye


# -- recording ----------------------------------------------------------------------------------------------------


class Recording:
    """Samples the poses of a client's bodies into a meshcat animation at ``fps`` frames per simulated second.

    ``vis`` (default: an :func:`offline_visualizer`) receives the scene when the recording starts; call
    :meth:`capture` with the simulated time, or pass :meth:`observer` to :func:`grasplib.sim.trials.run_robot_trial`.
    ``frames`` counts the captured frames. Bodies are drawn at the first capture, so a recording made through the
    trial observer contains the objects, the robot and the table.
    """

    def __init__(self, client=None, fps: float = 10.0, detail: str = "collision", vis=None,
                 prefix: str = "pybullet"):
        self.client, self.fps, self.detail, self.prefix = client, float(fps), detail, prefix
        self.vis = offline_visualizer() if vis is None else vis
        self.animation = Animation(default_framerate=int(round(fps)))
        self.frames = 0
        self.bodies: list[int] = []
        self.paths: dict[int, str] = {}
        self._next_t = 0.0
        self.stages: list[tuple[str, float]] = []

    def start(self, client) -> None:
        self.client = client
        self.bodies = _bodies(client, None)
        self.paths = show(self.vis, client, self.bodies, self.detail, self.prefix)

    def capture(self, t: float | None = None, force: bool = False) -> bool:
        """Add a frame if ``t`` (simulated seconds) reached the next sample time (always with ``force`` or
        ``t=None``). Returns whether a frame was added."""
        if self.client is None:
            raise RuntimeError("the recording has no client: pass one or call start(client)")
        if not self.paths:
            self.start(self.client)
        if t is not None and not force and t + 1e-9 < self._next_t:
            return False
        with self.animation.at_frame(self.vis, self.frames) as frame:
            update(frame, self.client, self.bodies, self.prefix)
        self.frames += 1
        self._next_t = (t if t is not None else self._next_t) + 1.0 / self.fps
        return True

    def observer(self, scene, stage: str, t: float) -> None:
        """A trial observer: starts on the scene's client, samples frames, and notes stage changes."""
        if self.client is None:
            self.client = scene.world.client
        if not self.stages or self.stages[-1][0] != stage:
            self.stages.append((stage, round(t, 3)))
            self.capture(t, force=True)
        else:
            self.capture(t)

    def finish(self, repetitions: int = 0) -> None:
        """Attach the animation to the visualizer (``repetitions=0`` loops forever)."""
        self.vis.set_animation(self.animation, play=True, repetitions=repetitions)


def record(client=None, fps: float = 10.0, detail: str = "collision", vis=None) -> Recording:
    """A :class:`Recording` of ``client`` (or of the first trial it observes when ``client`` is ``None``)."""
    return Recording(client, fps, detail, vis)


def export_html(obj, path: Path | str | None = None, name: str = "trial") -> Path:
    """Write a visualizer's scene, or a :class:`Recording` with its animation, as one self-contained HTML file
    (``Visualizer.static_html()``) — default ``<name>.html`` in :func:`grasplib.paths.figures` (``figures/`` unless
    ``$GRASPLIB_FIGURES`` says otherwise). Returns the path written."""
    if isinstance(obj, Recording):
        obj.finish()
        vis = obj.vis
    elif isinstance(obj, meshcat.Visualizer):
        vis = obj
    else:
        raise TypeError(f"export_html takes a meshcat.Visualizer or a Recording, got {type(obj).__name__}")
    out = Path(path) if path is not None else paths.figures() / f"{name}.html"
    return atomic_write(out, vis.static_html())


# -- markers ------------------------------------------------------------------------------------------------------


def _lines(vis, points: np.ndarray, colour: int, linewidth: float = 2.0) -> None:
    """Line segments between consecutive point pairs ``(2K, 3)``."""
    geom = g.PointsGeometry(np.asarray(points, np.float32).T)
    vis.set_object(g.LineSegments(geom, g.LineBasicMaterial(color=colour, linewidth=linewidth)))


def camera_frustum(vis, camera: EyeToHandCamera, depth: float = 0.3, believed: bool = False) -> None:
    """The camera's field of view as a wire pyramid ``depth`` m deep (true pose, or the believed one)."""
    K = camera.K
    corners_px = np.array([[-0.5, -0.5], [K.width - 0.5, -0.5], [K.width - 0.5, K.height - 0.5],
                           [-0.5, K.height - 0.5]])
    cam_pts = np.column_stack([(corners_px[:, 0] - K.cx) / K.fx * depth, (corners_px[:, 1] - K.cy) / K.fy * depth,
                               np.full(4, depth)])
    world = camera.to_world(cam_pts, believed=believed)
    eye = camera.to_world(np.zeros(3), believed=believed)
    segs = []
    for i in range(4):
        segs += [eye, world[i], world[i], world[(i + 1) % 4]]
    vis.delete()
    _lines(vis, np.array(segs), 0x202020)
    T = camera.T_world_cam_believed if believed else camera.T_world_cam
    vis["axes"].set_object(g.triad(0.05))
    vis["axes"].set_transform(T)


def grasp_marker(vis, T_tcp: np.ndarray, width: float, jaw: float = 0.02, pregrasp: float = 0.10) -> None:
    """The chosen gripper pose: two finger plates ``width`` apart along the TCP's ``+y`` (closing), ``jaw`` m
    along its ``x``, and the approach line from the pregrasp ``pregrasp`` m back along ``+z``."""
    vis.delete()
    for s, name in ((-1, "plate_a"), (1, "plate_b")):
        E = np.eye(4)
        E[1, 3] = s * width / 2
        E[2, 3] = -0.02
        vis[name].set_object(g.Box([jaw, 0.004, 0.04]), g.MeshLambertMaterial(color=0x1F3FFF, opacity=0.8,
                                                                             transparent=True))
        vis[name].set_transform(T_tcp @ E)
    start = T_tcp[:3, 3] - T_tcp[:3, 2] * pregrasp
    _lines(vis["approach"], np.array([start, T_tcp[:3, 3]]), 0x20A020, 3.0)


def rectangle_marker(vis, corners: np.ndarray, depth: float, camera: EyeToHandCamera) -> None:
    """A grasping rectangle ``(4, 2)`` (pixels) drawn in 3-D at ``depth`` m along the optical axis, in Jiang's
    colours: opening edges ``v0→v1``, ``v2→v3`` red, plate edges blue (true camera pose)."""
    K = camera.K
    c = np.asarray(corners, float).reshape(4, 2)
    pts = camera.to_world(np.column_stack([(c[:, 0] - K.cx) / K.fx * depth, (c[:, 1] - K.cy) / K.fy * depth,
                                           np.full(4, depth)]), believed=False)
    vis.delete()
    _lines(vis["opening"], np.array([pts[0], pts[1], pts[2], pts[3]]), 0xFF2020, 3.0)
    _lines(vis["plates"], np.array([pts[1], pts[2], pts[3], pts[0]]), 0x1F3FFF, 3.0)
