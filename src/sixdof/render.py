"""Headless rendering of meshes at given poses and intrinsics (pyrender, EGL or OSMesa).

One :class:`Renderer` per process (:func:`get_renderer`): an OpenGL context, a scene whose meshes
are uploaded once, and one framebuffer that is resized on demand. Creating a second EGL renderer
while one is alive can fail, so the module keeps the single instance.

Outputs, for an image of (H, W):

* ``rgb``   uint8 (H, W, 3), lit by one directional light plus ambient;
* ``depth`` float32 (H, W), z in the OpenCV camera frame, metres, 0 where nothing is drawn;
* ``mask``  uint8 (H, W): 0 background, ``i + 1`` for the i-th object of the call.

Projection follows :mod:`sixdof.camera` (OpenCV pixel centres at integer coordinates). pyrender's
``IntrinsicsCamera`` puts the principal point on pixel *edges* (OpenGL window coordinates), so the
camera is built with ``cx + 1/2, cy + 1/2``. Lens distortion is not rendered: callers render the
pinhole image and warp it (:func:`sixdof.camera` keeps the distortion model). Back faces are culled
in every pass (pyrender's segmentation pass always culls), so colour, depth and mask agree; through
a hole in a scanned mesh one sees what lies behind the object.
"""
from __future__ import annotations

import atexit
import os
import subprocess
import sys
from dataclasses import dataclass

import numpy as np

from .camera import Intrinsics
from .geometry import opencv_to_opengl

_PLATFORMS = ("egl", "osmesa")
_RENDERER = None

_PROBE = (
    "import os, sys; os.environ['PYOPENGL_PLATFORM'] = sys.argv[1]\n"
    "import pyrender; r = pyrender.OffscreenRenderer(8, 8); r.delete()\n"
)


def select_platform() -> str:
    """Choose the OpenGL platform before OpenGL is imported: ``$PYOPENGL_PLATFORM`` when set,
    else EGL if a context can be made (probed in a subprocess, since PyOpenGL binds its platform
    at import), else OSMesa. The choice is exported so that child processes inherit it."""
    chosen = os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    for platform in _PLATFORMS:
        try:
            ok = subprocess.run([sys.executable, "-c", _PROBE, platform], capture_output=True,
                                timeout=120).returncode == 0
        except subprocess.TimeoutExpired:
            ok = False
        if ok:
            os.environ["PYOPENGL_PLATFORM"] = platform
            return platform
    raise RuntimeError("no headless OpenGL: neither EGL nor OSMesa could create a context "
                       "(install Debian's libegl1 libgl1-mesa-dri libosmesa6)")


@dataclass
class Light:
    """A directional light along ``direction_cam`` (OpenCV camera frame, pointing from the light
    towards the scene) plus an ambient term."""

    direction_cam: tuple = (0.0, 0.3, 1.0)
    intensity: float = 3.0
    color: tuple = (1.0, 1.0, 1.0)
    ambient: float = 0.35


@dataclass
class RenderResult:
    rgb: np.ndarray | None     # None when rendered with rgb=False
    depth: np.ndarray | None   # None when rendered with depth=False
    mask: np.ndarray | None
    intrinsics: Intrinsics


def _look_along(direction_cv) -> np.ndarray:
    """OpenGL-frame pose of a pyrender light shining along ``direction_cv`` (OpenCV camera frame).
    pyrender lights shine along their node's -z axis."""
    d = np.asarray(direction_cv, dtype=np.float64)
    d = np.array([d[0], -d[1], -d[2]]) / np.linalg.norm(d)  # to the OpenGL camera frame
    z = -d
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    return T


class Renderer:
    """Offscreen renderer holding uploaded meshes by key. Use :func:`get_renderer`."""

    def __init__(self, width: int = 640, height: int = 480, znear_m: float = 0.01, zfar_m: float = 20.0):
        self.platform = select_platform()
        import pyrender  # after the platform is fixed

        self._pr = pyrender
        self.znear_m, self.zfar_m = znear_m, zfar_m
        self.scene = pyrender.Scene(bg_color=(0.0, 0.0, 0.0, 0.0), ambient_light=(0.3, 0.3, 0.3))
        self._cam_node = None
        self._light_node = self.scene.add(pyrender.DirectionalLight(intensity=3.0))
        self._nodes: dict[str, object] = {}
        self._renderer = pyrender.OffscreenRenderer(int(width), int(height))

    # ---------------------------------------------------------------------------- meshes
    def add_mesh(self, key: str, mesh, smooth: bool = True) -> None:
        """Upload a trimesh mesh once under ``key`` (re-adding a key replaces it)."""
        if key in self._nodes:
            self.scene.remove_node(self._nodes.pop(key))
        pm = self._pr.Mesh.from_trimesh(mesh, smooth=smooth)
        node = self.scene.add(pm, name=key)
        pm.is_visible = False
        self._nodes[key] = node

    def has_mesh(self, key: str) -> bool:
        return key in self._nodes

    # ---------------------------------------------------------------------------- render
    def render(self, objects, intr: Intrinsics, light: Light | None = None, rgb: bool = True,
               depth: bool = True) -> RenderResult:
        """Render ``objects``, a list of ``(key, T_obj_to_cam)`` (OpenCV frame, metres).
        ``rgb=False`` skips the colour pass, ``depth=False`` the depth and mask pass."""
        if not (rgb or depth):
            raise ValueError("nothing to render: rgb and depth both off")
        pr = self._pr
        keys = [k for k, _ in objects]
        if len(set(keys)) != len(keys):
            raise ValueError(f"each mesh key may appear once per render, got {keys}")
        for k in keys:
            if k not in self._nodes:
                raise KeyError(f"mesh {k!r} was not added to the renderer")
        for k, node in self._nodes.items():
            node.mesh.is_visible = False
        for k, T in objects:
            node = self._nodes[k]
            node.mesh.is_visible = True
            self.scene.set_pose(node, opencv_to_opengl(T))
        if self._cam_node is None:
            cam = pr.IntrinsicsCamera(1.0, 1.0, 0.0, 0.0, znear=self.znear_m, zfar=self.zfar_m)
            self._cam_node = self.scene.add(cam, pose=np.eye(4))
        cam = self._cam_node.camera
        cam.fx, cam.fy, cam.cx, cam.cy = intr.fx, intr.fy, intr.cx + 0.5, intr.cy + 0.5
        light = light or Light()
        self._light_node.light.intensity = light.intensity
        self._light_node.light.color = np.asarray(light.color, dtype=np.float64)
        self.scene.set_pose(self._light_node, _look_along(light.direction_cam))
        self.scene.ambient_light = np.full(3, light.ambient)

        r = self._renderer
        # Resizing reallocates the (multisampled) framebuffer, which costs more than drawing a
        # few extra pixels: an image that fits the current viewport and covers at least a quarter
        # of it is drawn into the top-left corner and cropped (pixel coordinates are unchanged).
        W, H = r.viewport_width, r.viewport_height
        if not (intr.width <= W and intr.height <= H and 4 * intr.width * intr.height >= W * H):
            r.viewport_width, r.viewport_height = W, H = intr.width, intr.height
        # Depth and mask come from pyrender's segmentation pass, which rasterises without
        # multisampling: the resolve of a 4x MSAA depth buffer returns one sub-pixel sample and
        # would put the depth up to half a pixel off. Colour keeps the anti-aliased pass.
        z = mask = color = None
        if depth:
            seg_map = {self._nodes[k]: (i + 1,) * 3 for i, k in enumerate(keys)}
            seg, z = r.render(self.scene, flags=pr.RenderFlags.SEG, seg_node_map=seg_map)
            z = np.ascontiguousarray(z[:intr.height, :intr.width], dtype=np.float32)
            mask = np.ascontiguousarray(seg[:intr.height, :intr.width, 0]).astype(np.uint8)
            mask[z <= 0] = 0
        if rgb:
            color, _ = r.render(self.scene)
            color = np.ascontiguousarray(color[:intr.height, :intr.width, :3])
        return RenderResult(color, z, mask, intr)

    def render_crop(self, objects, intr: Intrinsics, window, out_size: int, light: Light | None = None,
                    rgb: bool = True, depth: bool = True) -> RenderResult:
        """Render only the square ``window = (u0, v0, side_px)`` of the image of ``intr`` (top-left
        pixel edge and side in full-image pixels), resampled to ``out_size`` x ``out_size``."""
        u0, v0, side = window
        return self.render(objects, intr.cropped(u0, v0, side, out_size), light=light, rgb=rgb, depth=depth)

    def close(self) -> None:
        self._renderer.delete()


def get_renderer() -> Renderer:
    """The process's renderer (created on first use)."""
    global _RENDERER
    if _RENDERER is None:
        _RENDERER = Renderer()
        atexit.register(_close_renderer)
    return _RENDERER


def _close_renderer() -> None:
    """Release the context before interpreter shutdown (PyOpenGL cannot clean up after it)."""
    global _RENDERER
    if _RENDERER is not None:
        _RENDERER.close()
        _RENDERER = None
