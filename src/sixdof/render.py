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

# The probes run in a subprocess: PyOpenGL binds its platform when first imported, so a process
# that tried EGL cannot fall back to OSMesa. The EGL probe makes the context pyrender's EGL
# platform makes (pyrender.platforms.egl: the device of $EGL_DEVICE_ID, an OpenGL 4.1 core
# context, current without a surface) through PyOpenGL alone: importing pyrender costs 2.8 s of
# a render job, the probe without it 0.8 s. OSMesa, the rare fallback, is probed through pyrender.
_PROBES = {
    "egl": """
import ctypes, os
os.environ["PYOPENGL_PLATFORM"] = "egl"
os.environ.pop("DISPLAY", None)
from OpenGL import EGL as e, arrays
def fn(name, res, *args):
    addr = e.eglGetProcAddress(name)
    if not addr:
        return None
    f = ctypes.CFUNCTYPE(res)(addr)
    f.argtypes = args
    return f
query, platform_display = fn("eglQueryDevicesEXT", e.EGLBoolean), fn("eglGetPlatformDisplayEXT", e.EGLDisplay)
if query is None:
    dpy = e.eglGetDisplay(e.EGL_DEFAULT_DISPLAY)
else:
    from OpenGL._opaque import opaque_pointer_cls
    n = e.EGLint()
    assert query(0, None, ctypes.pointer(n)) and n.value > 0
    devices = (opaque_pointer_cls("EGLDeviceEXT") * n.value)()
    assert query(n.value, devices, ctypes.pointer(n))
    dpy = platform_display(0x313F, devices[int(os.environ.get("EGL_DEVICE_ID", "0"))], None)
major, minor, count = ctypes.c_long(), ctypes.c_long(), ctypes.c_long()
assert e.eglInitialize(dpy, major, minor)
configs = (e.EGLConfig * 1)()
assert e.eglChooseConfig(dpy, arrays.GLintArray.asArray([
    e.EGL_SURFACE_TYPE, e.EGL_PBUFFER_BIT, e.EGL_BLUE_SIZE, 8, e.EGL_RED_SIZE, 8, e.EGL_GREEN_SIZE, 8,
    e.EGL_DEPTH_SIZE, 24, e.EGL_COLOR_BUFFER_TYPE, e.EGL_RGB_BUFFER, e.EGL_RENDERABLE_TYPE, e.EGL_OPENGL_BIT,
    e.EGL_CONFORMANT, e.EGL_OPENGL_BIT, e.EGL_NONE]), configs, 1, count) and count.value > 0
assert e.eglBindAPI(e.EGL_OPENGL_API)
ctx = e.eglCreateContext(dpy, configs[0], e.EGL_NO_CONTEXT, arrays.GLintArray.asArray([
    e.EGL_CONTEXT_MAJOR_VERSION, 4, e.EGL_CONTEXT_MINOR_VERSION, 1,
    e.EGL_CONTEXT_OPENGL_PROFILE_MASK, e.EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, e.EGL_NONE]))
assert ctx and e.eglMakeCurrent(dpy, e.EGL_NO_SURFACE, e.EGL_NO_SURFACE, ctx)
e.eglDestroyContext(dpy, ctx)
e.eglTerminate(dpy)
""",
    "osmesa": """
import os
os.environ["PYOPENGL_PLATFORM"] = "osmesa"
import pyrender
r = pyrender.OffscreenRenderer(8, 8)
r.delete()
""",
}


def select_platform() -> str:
    """Choose the OpenGL platform before OpenGL is imported: ``$PYOPENGL_PLATFORM`` when set,
    else EGL if a context can be made (probed in a subprocess, since PyOpenGL binds its platform
    at import), else OSMesa. The choice is exported so that child processes inherit it."""
    chosen = os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    for platform in _PLATFORMS:
        try:
            ok = subprocess.run([sys.executable, "-c", _PROBES[platform]], capture_output=True,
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

    def __init__(self, width: int = 640, height: int = 480, znear_m: float = 0.01, zfar_m: float = 20.0,
                 msaa: bool = True):
        self.platform = select_platform()
        import pyrender  # after the platform is fixed

        if not msaa:
            _disable_msaa()
        _deterministic_draw_order()
        self.msaa = msaa

        self._pr = pyrender
        self.znear_m, self.zfar_m = znear_m, zfar_m
        self.scene = pyrender.Scene(bg_color=(0.0, 0.0, 0.0, 0.0), ambient_light=(0.3, 0.3, 0.3))
        self._cam_node = None
        self._light_node = self.scene.add(pyrender.DirectionalLight(intensity=3.0))
        self._nodes: dict[str, object] = {}
        self._sources: dict[str, tuple] = {}    # key -> (trimesh, smooth), for the instanced copy
        self._srgb: dict[str, bool] = {}        # key -> albedo is an sRGB texture (albedo_is_srgb)
        self._hulls: dict[str, np.ndarray] = {}  # key -> convex-hull vertices, object frame (m)
        self._instanced: dict[str, dict] = {}   # key -> instanced copy of the mesh (render_tiles)
        self._park = np.eye(4)
        self._park[2, 3] = 1e3                  # a pose behind the OpenGL camera: culled
        self._renderer = pyrender.OffscreenRenderer(int(width), int(height))

    # ---------------------------------------------------------------------------- meshes
    def add_mesh(self, key: str, mesh, smooth: bool = True) -> None:
        """Upload a trimesh mesh once under ``key`` (re-adding a key replaces it). ``mesh`` may be
        a list of meshes drawn as one body, each keeping its own material and texture (a
        textured room: one texture per wall, repeated UVs kept)."""
        if key in self._nodes:
            self.scene.remove_node(self._nodes.pop(key))
            inst = self._instanced.pop(key, None)
            if inst is not None:
                self.scene.remove_node(inst["node"])
        pm = _pyrender_mesh(self._pr, mesh, smooth)
        self._srgb[key] = all(m.metadata.get("albedo_srgb", m.visual.kind == "texture")
                              for m in (mesh if isinstance(mesh, (list, tuple)) else [mesh]))
        if isinstance(mesh, (list, tuple)):
            import trimesh

            mesh = trimesh.Trimesh(np.concatenate([m.vertices for m in mesh]), process=False)
        node = self.scene.add(pm, name=key)
        pm.is_visible = False
        self._nodes[key] = node
        self._sources[key] = (mesh, smooth)
        v = np.asarray(mesh.vertices)
        self._hulls[key] = np.asarray(mesh.convex_hull.vertices) if len(v) > 3 else v

    def has_mesh(self, key: str) -> bool:
        return key in self._nodes

    def albedo_is_srgb(self, key: str) -> bool:
        """Whether the unlit colour of ``key`` (:meth:`render_tiles`) is sRGB-encoded (a texture,
        which the lit shader linearises, or a mesh whose ``metadata["albedo_srgb"]`` says so:
        :func:`sixdof.meshes.crop_mesh`) or linear (vertex colours, which the lit shader takes as
        they are); :func:`sixdof.synth.shade` needs to know."""
        return self._srgb[key]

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
        for node in self._nodes.values():
            node.mesh.is_visible = False
        for k, T in objects:
            node = self._nodes[k]
            node.mesh.is_visible = True
            self.scene.set_pose(node, opencv_to_opengl(T))
        self._set_camera(intr)
        light = light or Light()
        self._light_node.light.intensity = light.intensity
        self._light_node.light.color = np.asarray(light.color, dtype=np.float64)
        self.scene.set_pose(self._light_node, _look_along(light.direction_cam))
        self.scene.ambient_light = np.full(3, light.ambient)

        r = self._fit_viewport(intr)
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

    def _set_camera(self, intr: Intrinsics) -> None:
        if self._cam_node is None:
            cam = self._pr.IntrinsicsCamera(1.0, 1.0, 0.0, 0.0, znear=self.znear_m, zfar=self.zfar_m)
            self._cam_node = self.scene.add(cam, pose=np.eye(4))
        cam = self._cam_node.camera
        cam.fx, cam.fy, cam.cx, cam.cy = intr.fx, intr.fy, intr.cx + 0.5, intr.cy + 0.5

    def _fit_viewport(self, intr: Intrinsics):
        """The offscreen renderer, its viewport exactly the size of ``intr``. An image drawn into
        the corner of a larger viewport differs from the same image drawn alone (pyrender's
        projection is normalised by the viewport: measured, 1e-5 m of depth and one albedo level),
        so a viewport kept from an earlier call would make every render, and through the trackers'
        feedback loop every score, depend on what the process drew before. Resizing the
        single-sample buffers of crop renders cost 0.08 ms a call (2.5 ms per 4-tile tracker
        render, 3 % of it)."""
        r = self._renderer
        if (r.viewport_width, r.viewport_height) != (intr.width, intr.height):
            r.viewport_width, r.viewport_height = intr.width, intr.height
        return r

    def render_tiles(self, key: str, poses, crops, guard_px: int | None = None, rgb: bool = True):
        """Many small crops of one mesh in a single pass (a tile atlas), for training pairs and
        render-and-compare trackers, where the cost of a render call dwarfs its few pixels.

        ``poses`` (N, 4, 4) object-to-camera (OpenCV, metres); ``crops`` N pinhole
        :class:`Intrinsics` of one common size S x S (e.g. from :meth:`Intrinsics.cropped`).
        Tile i sits at pixel offset :math:`(o_x, o_y)` of an atlas camera of focal :math:`f_a`
        and principal point 0; its points are moved in camera space by the linear map
        :math:`A_i = [[s_x, 0, a], [0, s_y, b], [0, 0, 1]]` with :math:`s_x = f_{x,i} / f_a`,
        :math:`a = (c_{x,i} + o_x) / f_a` (likewise for y), so that the atlas projection
        :math:`f_a (s_x X + a Z) / Z = f_{x,i} X / Z + c_{x,i} + o_x` is exactly tile i's crop
        projection, shifted, while the z-depth is unchanged. All tiles are one instanced draw.
        Tiles are ``2 guard_px`` apart; by default the guard is the largest distance by which an
        object projects beyond its crop (from its convex hull, capped at S), so that no tile can
        spill onto a neighbour; a tile beyond the cap is drawn alone, and a tile drawn alone needs
        no guard (its atlas is its crop).

        Returns ``(albedo (N, S, S, 3) uint8 or None, depth (N, S, S) float32 m, mask (N, S, S)
        bool)``. The colour is the unlit base colour (texture or vertex colours), for shading
        with per-tile lights (:func:`sixdof.synth.shade`)."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        n = len(poses)
        if len(crops) != n or n == 0:
            raise ValueError(f"render_tiles needs one crop per pose, got {len(crops)} crops for {n} poses")
        S = crops[0].width
        if any(c.width != S or c.height != S for c in crops):
            raise ValueError("render_tiles needs square crops of one common size")
        if key not in self._nodes:
            raise KeyError(f"mesh {key!r} was not added to the renderer")
        albedo = np.zeros((n, S, S, 3), np.uint8) if rgb else None
        depth = np.zeros((n, S, S), np.float32)
        mask = np.zeros((n, S, S), bool)
        hull = self._hulls[key]
        over = np.array([self._overshoot_px(poses[i], hull, crops[i]) for i in range(n)])
        if guard_px is None:  # wide enough for every tile that spills less than a tile side
            fits = over <= S - 1
            guard = int(np.ceil(over[fits].max()) + 1) if fits.any() else 1
        else:
            guard = int(guard_px)
        alone = over > guard - 1
        self.tile_stats = {"tiles": n, "alone": int(alone.sum()), "guard_px": guard}
        groups = [np.nonzero(~alone)[0]] + [np.array([i]) for i in np.nonzero(alone)[0]]
        for idx in groups:
            if len(idx) == 0:
                continue
            cols = int(np.ceil(np.sqrt(len(idx))))
            rows = int(np.ceil(len(idx) / cols))
            g = guard if len(idx) > 1 else 0  # a tile alone has no neighbour to spill onto
            G = S + 2 * g
            fa = float(np.median([crops[i].fx for i in idx]))
            atlas = Intrinsics(fa, fa, -0.5, -0.5, cols * G, rows * G)  # _set_camera adds the half pixel
            mats, offs = [], []
            for j, i in enumerate(idx):
                c = crops[i]
                ox, oy = (j % cols) * G + g, (j // cols) * G + g
                A = np.eye(4)
                A[0, 0], A[1, 1] = c.fx / fa, c.fy / fa
                A[0, 2], A[1, 2] = (c.cx + ox + 0.5) / fa, (c.cy + oy + 0.5) / fa
                mats.append(opencv_to_opengl(A @ poses[i]))
                offs.append((ox, oy))
            z, seg, color = self._draw_instanced(key, np.stack(mats), atlas, rgb)
            for j, i in enumerate(idx):
                ox, oy = offs[j]
                sl = (slice(oy, oy + S), slice(ox, ox + S))
                depth[i], mask[i] = z[sl], seg[sl] > 0
                if rgb:
                    albedo[i] = color[sl]
        return albedo, depth, mask

    @staticmethod
    def _overshoot_px(T, hull, crop: Intrinsics) -> float:
        """How far (pixels) the object, given by its convex-hull vertices ``hull``, projects beyond
        the crop; u = x / z is linear-fractional, so its extremes over the object lie on the hull.
        Infinite when part of the object is behind the camera."""
        p = hull @ T[:3, :3].T + T[:3, 3]
        if np.any(p[:, 2] <= 1e-3):
            return float("inf")
        u = crop.fx * p[:, 0] / p[:, 2] + crop.cx
        v = crop.fy * p[:, 1] / p[:, 2] + crop.cy
        top = crop.width - 0.5
        return float(max(-0.5 - u.min(), -0.5 - v.min(), u.max() - top, v.max() - top, 0.0))

    def _draw_instanced(self, key: str, mats_gl, intr: Intrinsics, rgb: bool):
        """Depth, mask and unlit colour of ``key`` drawn once per 4x4 (OpenGL) matrix of ``mats_gl``
        (instanced rendering: one draw call, instance matrices streamed into the mesh's buffer)."""
        from OpenGL.GL import GL_ARRAY_BUFFER, glBindBuffer, glBufferSubData

        pr = self._pr
        n = len(mats_gl)
        inst = self._instanced.get(key)
        if inst is None or inst["capacity"] < n:
            if inst is not None:
                self.scene.remove_node(inst["node"])
            cap = max(64, 1 << int(np.ceil(np.log2(n))))
            mesh, smooth = self._sources[key]
            pm = _pyrender_mesh(pr, mesh, smooth, poses=np.repeat(self._park[None], cap, 0))
            inst = {"node": self.scene.add(pm, name=f"{key}__instanced"), "mesh": pm, "capacity": cap}
            self._instanced[key] = inst
        data = np.repeat(self._park[None], inst["capacity"], 0)
        data[:n] = mats_gl
        for node in self._nodes.values():
            node.mesh.is_visible = False
        inst["mesh"].is_visible = True
        self._set_camera(intr)
        r = self._fit_viewport(intr)
        r._platform.make_current()
        flat = np.ascontiguousarray(np.transpose(data, (0, 2, 1)).reshape(-1).astype(np.float32))
        for prim in inst["mesh"].primitives:
            # pyrender uploads the instance matrices into the primitive's second buffer and draws
            # len(poses) instances: the first upload allocates the whole capacity (parked poses
            # are culled); later calls overwrite the matrices and draw only n instances
            if prim._in_context():
                glBindBuffer(GL_ARRAY_BUFFER, prim._buffers[1])
                glBufferSubData(GL_ARRAY_BUFFER, 0, flat.nbytes, flat)
                prim._poses = data[:n]
            else:
                prim._poses = data
        try:
            # One mesh, so the mask is where depth was drawn. Without multisampling one flat pass
            # gives colour and exact depth, and a depth-only pass the same depth; with it, the
            # depth comes from the (single-sample) segmentation pass, as in :meth:`render`, with
            # or without colour: a multisampled depth-only pass reads back one sample, off the
            # pixel's centre, so its silhouette edges differ from the colour render's.
            color = None
            if self.msaa:
                _, z = r.render(self.scene, flags=pr.RenderFlags.SEG, seg_node_map={inst["node"]: (1, 1, 1)})
                if rgb:
                    color, _ = r.render(self.scene, flags=pr.RenderFlags.FLAT)
            elif not rgb:
                z = r.render(self.scene, flags=pr.RenderFlags.DEPTH_ONLY)
            else:
                color, z = r.render(self.scene, flags=pr.RenderFlags.FLAT)
            z = np.ascontiguousarray(z[:intr.height, :intr.width], dtype=np.float32)
            seg = (z > 0).astype(np.uint8)
            if color is not None:
                color = np.ascontiguousarray(color[:intr.height, :intr.width, :3])
        finally:
            inst["mesh"].is_visible = False
        return z, seg, color

    def close(self) -> None:
        self._renderer.delete()


# Every surface is one material: a rough dielectric whose albedo is its texture or vertex colours
# (pyrender's metallic-roughness model with metallic 0, base colour factor 1). pyrender's own
# defaults would make a textured mesh a rough metal with a 0.4 base factor, and a vertex-coloured
# one 20 % metallic. sixdof.synth.shade reproduces this model on the unlit tiles.
MATERIAL_ROUGHNESS = 0.8


def _pyrender_mesh(pr, mesh, smooth: bool, poses=None):
    """``pyrender.Mesh`` of a trimesh mesh (or a list of them), every primitive given the
    project's material (:data:`MATERIAL_ROUGHNESS`, metallic 0, base colour factor 1)."""
    pm = pr.Mesh.from_trimesh(mesh, smooth=smooth, poses=poses)
    for prim in pm.primitives:
        m = prim.material
        m.metallicFactor, m.roughnessFactor = 0.0, MATERIAL_ROUGHNESS
        m.baseColorFactor = np.ones(4)
    return pm


def get_renderer(msaa: bool = True, raster_threads: int | None = None) -> Renderer:
    """The process's renderer (created on first use). ``msaa=False`` (training pairs, trackers:
    small crops where the 4x multisampled colour pass costs more than the draw) holds for the
    whole process; asking for the other setting later is an error.

    ``raster_threads`` sets the rasteriser threads of Mesa's CPU driver (llvmpipe's
    ``LP_NUM_THREADS``; 0 rasterises in the calling thread) when the renderer is created, unless the
    environment already sets it; GPU drivers ignore it. A tracker draws one 48 px crop at a time
    while another job holds the other core: there is nothing to split across threads."""
    global _RENDERER
    if _RENDERER is None:
        if raster_threads is not None:
            os.environ.setdefault("LP_NUM_THREADS", str(int(raster_threads)))
        _RENDERER = Renderer(msaa=msaa)
        atexit.register(_close_renderer)
    elif _RENDERER.msaa != msaa:
        raise RuntimeError(f"this process's renderer was created with msaa={_RENDERER.msaa}")
    return _RENDERER


def current_renderer() -> Renderer | None:
    """The process's renderer if one was made, else None (nothing is created)."""
    return _RENDERER


def crop_renderer() -> Renderer:
    """The process's renderer for small crops: the one already made, else one without MSAA that
    rasterises in the calling thread (a tracking process draws one small crop at a time, as the
    pair generator does)."""
    return _RENDERER if _RENDERER is not None else get_renderer(msaa=False, raster_threads=0)


def _disable_msaa() -> None:
    """Make pyrender allocate its 'multisampled' colour and depth buffers with one sample: its
    colour pass then costs half as much on a CPU rasteriser (no resolve of 4 samples). pyrender has
    no option for it, so its module's binding of the allocation call is wrapped."""
    import pyrender.renderer as prr

    alloc = prr.glRenderbufferStorageMultisample
    if getattr(alloc, "_sixdof_single_sample", False):
        return

    def single_sample(target, samples, fmt, width, height):
        return alloc(target, 0, fmt, width, height)

    single_sample._sixdof_single_sample = True
    prr.glRenderbufferStorageMultisample = single_sample


def _deterministic_draw_order() -> None:
    """Make pyrender draw its meshes in an order that depends on the scene alone. pyrender sorts
    the opaque (then the transparent) mesh nodes far to near by their origin's distance to the
    camera, a stable sort over a ``set`` of nodes, so meshes at the same distance (the room, the
    table, the turntable: all at the world origin) are drawn in the set's order, which follows
    the nodes' memory addresses; where two surfaces tie in depth the last one drawn wins the
    pixel. A process that simulated other sessions before (``sixdof.simulate.run_sessions_job``)
    thus changed one pixel in every colour frame of lego's ``occlusion_h_45`` (by up to 8 levels).
    Ties are broken by the node's name (the mesh key) instead; idempotent."""
    import pyrender.renderer as prr

    if getattr(prr.Renderer._sorted_mesh_nodes, "_sixdof", False):
        return

    def _sorted_mesh_nodes(self, scene):
        cam = scene.get_pose(scene.main_camera_node)[:3, 3]

        def order(n):
            return -np.linalg.norm(scene.get_pose(n)[:3, 3] - cam), n.name or ""

        nodes = list(scene.mesh_nodes)
        return (sorted((n for n in nodes if not n.mesh.is_transparent), key=order)
                + sorted((n for n in nodes if n.mesh.is_transparent), key=order))

    _sorted_mesh_nodes._sixdof = True
    prr.Renderer._sorted_mesh_nodes = _sorted_mesh_nodes


def _close_renderer() -> None:
    """Release the context before interpreter shutdown (PyOpenGL cannot clean up after it)."""
    global _RENDERER
    if _RENDERER is not None:
        _RENDERER.close()
        _RENDERER = None
