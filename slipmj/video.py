"""Offscreen MuJoCo video: ``mujoco.Renderer`` through EGL (or OSMesa, GLFW), H.264 via PyAV.

The pipeline needs only a model and a per-physics-step callback: :class:`FrameRecorder` is
called as ``recorder(model, data)`` after every physics step and keeps the state whenever the
simulated time reaches the next frame time; it renders those states when the run is done.
Frame k shows simulated time ``k / (fps * slowmo)`` (real time for slowmo = 1; slowmo = 4
plays four times slower), one frame for each such time before the end of the run: a run of
T seconds makes ``ceil(T * slowmo * fps)`` frames, a video ``T * slowmo`` seconds long (to
within a frame).

The picture (:func:`gait_overlay`, :func:`gait_labels`, :class:`FollowCamera`): a side view that
follows the body and frames it (ground to head fills about two thirds of the frame height),
each leg coloured by its phase, the swinging legs' virtual pendulums drawn in front of the body,
a legend and a phase label sized to the frame, 4x multisampling and fog over the distant floor
(no shimmering checker at the horizon).

The GL backend is chosen when the renderer is made, not at import (:mod:`slipmj.gl`): the
one asked for (``gl=``, ``--gl``) or the user's ``MUJOCO_GL``, else GLFW with a display, EGL
without one (OSMesa if EGL fails); no environment variable is set. Where no GL context can be
made the error says which backends exist, and the video file is never created (frames go to a
temporary file renamed at the end).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from slipmj.gl import (  # noqa: F401  (GL_BACKENDS: re-exported for the CLI)
    GL_BACKENDS,
    GL_HELP,
    RenderError,
    mujoco_renderer,
    requested_backend,
)
from slipmj.outputs import atomic_output
from slipmj.params import ParameterError
from slipmj.recording.scene import PHASE_COLORS

DEFAULT_SIZE = (1280, 720)  # px, width x height
DEFAULT_FPS = 30  # smooth enough for a gait (a stance lasts ~6 frames); half the rendering of 60
CODEC = "libx264"

def select_gl(backend: str | None = None) -> str | None:
    """The GL backend a render will use first: ``backend``, else ``$MUJOCO_GL``, else None
    (automatic: see :mod:`slipmj.gl`); RenderError for an unknown name. Sets nothing."""
    return requested_backend(backend)


def _gl_failure(err: BaseException) -> RenderError:
    if isinstance(err, RenderError):
        return err
    return RenderError(f"cannot render offscreen ({type(err).__name__}: {err}); {GL_HELP}")


def import_mujoco(backend: str | None = None):
    """mujoco, with ``backend`` checked first and a broken GL backend turned into a
    RenderError (with MUJOCO_GL=osmesa and no libOSMesa, even ``import mujoco`` fails)."""
    select_gl(backend)
    try:
        import mujoco
    except Exception as err:  # PyOpenGL raises assorted errors here
        raise _gl_failure(err) from None
    from slipmj.mujoco_log import quiet

    quiet(mujoco)  # no MUJOCO_LOG.TXT in the working directory
    return mujoco


def check_video_options(*, width: int, height: int, fps: float, slowmo: float) -> None:
    """Validate frame size (even, as H.264 4:2:0 needs), fps and slow-motion factor."""
    for name, value in (("width", width), ("height", height)):
        if not isinstance(value, int) or isinstance(value, bool) or not 16 <= value <= 8192 \
                or value % 2:
            raise ParameterError(f"video {name} must be an even number of pixels in "
                                 f"[16, 8192], got {value!r}")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 1000):
        raise ParameterError(f"fps must be in [1, 1000] frames/s, got {fps!r}")
    if not (isinstance(slowmo, (int, float)) and math.isfinite(slowmo) and 0 < slowmo <= 1000):
        raise ParameterError(f"slow-motion factor must be in (0, 1000], got {slowmo!r}")


# BT.709 (HD): the RGB frames are converted to limited-range Y'CbCr with the BT.709 matrix and
# the stream is tagged so (primaries, transfer, matrix, range), as browsers and players expect.
BT709 = 1          # the ISO/IEC 23091-4 code of BT.709 for primaries, transfer and matrix
LIMITED_RANGE = 1  # AVCOL_RANGE_MPEG: Y' in 16-235


class VideoWriter:
    """An H.264 MP4 being written with PyAV; a context manager.

    ``write(frame)`` takes (height, width, 3) uint8 RGB arrays. The file appears under its name
    only when closed after a normal exit; otherwise nothing is left behind. The MP4 is "fast
    start" (its index, the moov box, is moved before the media data when it is finished), so
    a browser plays it while it downloads, and carries BT.709 colour tags.
    """

    def __init__(self, path: str | Path, *, width: int, height: int, fps: float,
                 force: bool = False, crf: int = 20) -> None:
        check_video_options(width=width, height=height, fps=fps, slowmo=1.0)
        self.path = Path(path)
        self.width, self.height, self.fps = width, height, fps
        self._force = force
        self._crf = crf
        self._output = None
        self._container = None
        self._stream = None
        self.frames = 0

    def __enter__(self) -> VideoWriter:
        import fractions

        import av

        self._output = atomic_output(self.path, force=self._force)
        tmp = self._output.__enter__()
        try:
            self._container = av.open(str(tmp), mode="w", format="mp4",
                                      options={"movflags": "+faststart"})
            rate = fractions.Fraction(self.fps).limit_denominator(1001)
            self._stream = self._container.add_stream(
                CODEC, rate=rate, options={"crf": str(self._crf), "preset": "veryfast"})
            self._stream.width, self._stream.height = self.width, self.height
            self._stream.pix_fmt = "yuv420p"
            codec = self._stream.codec_context
            codec.color_primaries = codec.color_trc = codec.colorspace = BT709
            codec.color_range = LIMITED_RANGE
        except BaseException as err:
            self._abort(err)
            raise
        return self

    def write(self, frame: np.ndarray) -> None:
        import av

        if frame.shape != (self.height, self.width, 3):
            raise ValueError(f"frame must be ({self.height}, {self.width}, 3), "
                             f"got {frame.shape}")
        rgb = av.VideoFrame.from_ndarray(frame, format="rgb24")
        yuv = rgb.reformat(format="yuv420p", dst_colorspace="itu709", dst_color_range="MPEG",
                           dst_color_primaries=BT709, dst_color_trc=BT709)
        for packet in self._stream.encode(yuv):
            self._container.mux(packet)
        self.frames += 1

    def _abort(self, err: BaseException) -> None:
        if self._container is not None:
            try:
                self._container.close()
            except Exception:  # already failing; the temp file goes anyway
                pass
        self._container = None
        output, self._output = self._output, None
        if output is not None:
            output.__exit__(type(err), err, None)

    def close(self) -> None:
        """Flush the encoder, finish the MP4 and move it into place."""
        if self._container is None:
            return
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()
        except BaseException as err:
            self._abort(err)
            raise
        self._container = None
        output, self._output = self._output, None
        output.__exit__(None, None, None)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc is not None:
            self._abort(exc)
        else:
            self.close()


# An overlay adds visual-only geoms to the scene of each frame: (scene, model, data, t) with t
# the frame's simulated time in s.
Overlay = Callable[[Any, Any, Any, float], None]


def add_connector(scene, *, start: np.ndarray, end: np.ndarray, radius: float,
                  rgba: tuple[float, float, float, float]) -> None:
    """Append a capsule between two world points (m) to ``scene`` (visual only)."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    mujoco.mjv_initGeom(geom, capsule, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    mujoco.mjv_connector(geom, capsule, radius, np.asarray(start, float),
                         np.asarray(end, float))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


def add_sphere(scene, *, center: np.ndarray, radius: float,
               rgba: tuple[float, float, float, float]) -> None:
    """Append a sphere at ``center`` (world, m) to ``scene`` (visual only)."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, radius),
                        np.asarray(center, float), np.eye(3).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


_FACING_CAMERA = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # z to -y


def add_disc(scene, *, center: np.ndarray, radius: float,
             rgba: tuple[float, float, float, float], emission: float = 0.0) -> None:
    """Append a flat disc at ``center`` facing the side camera (normal along -y); emission 1
    draws it in its colour whatever the light."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CYLINDER,
                        np.array([radius, 0.002, 0.0]), np.asarray(center, float),
                        _FACING_CAMERA.ravel(), np.asarray(rgba, dtype=np.float32))
    geom.emission, geom.specular = emission, 0.0
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


@dataclass(frozen=True)
class FollowCamera:
    """A side-on camera that follows ``body`` along x and keeps the ground still.

    It looks at (x of the body, 0, ``height``) from ``distance`` m away along -y (so x runs left
    to right, as in the paper's figures), ``elevation`` deg (negative: from above). The
    defaults frame the 1 m runner: ground to head is about two thirds of the frame height with
    MuJoCo's 45 deg field of view.
    """

    body: str = "torso"
    distance: float = 2.1    # m
    elevation: float = -6.0  # deg
    height: float = 0.55     # m, the height looked at
    azimuth: float = 90.0    # deg, 90: looking along +y


FOLLOW = "follow"  # camera name for a FollowCamera with its defaults
# The virtual pendulums: dark dashes and bob (the key shows the same), drawn TOWARD_CAMERA m in
# front of the body's plane so the legs never hide them. The body sphere (slip_biped.xml: radius
# 0.06 m) is smaller than the paper's pendulums (l_p 0.1-0.25 m), so each pendulum reaches out
# of it, and its bob, dark on the coloured swing leg, is not taken for a joint.
PENDULUM_VIDEO_COLOR = (0.12, 0.12, 0.12, 1.0)
TOWARD_CAMERA = 0.2  # m
BOB_RADIUS = 0.03    # m
BOB_CENTRE_COLOR = (1.0, 1.0, 1.0, 1.0)
LEG_RADIUS = 0.022   # m, the phase-coloured legs drawn over the model's own
FOOT_GEOM = "foot_{}_visual"


def gait_overlay(traj, model):
    """Overlay for the slip_biped model: each leg and its foot coloured by its phase (stance,
    swinging front, swinging hind; the palette of the Foxglove scene) and, for swinging legs,
    the virtual pendulum as in the paper's Fig. 1: a dashed line from the hip at the pendulum
    angle, l_p long, with a bob, drawn in front of the body so it is not hidden by it. Phases,
    l_p and the pendulum angle come from the run's trajectory sample nearest the frame;
    positions from the rendered state itself."""
    import mujoco

    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    feet = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"foot_{i}") for i in (0, 1)]
    foot_geoms = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FOOT_GEOM.format(i)): i
                  for i in (0, 1)}
    geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
    times = traj.t.tolist()
    toward_camera = np.array([0.0, -TOWARD_CAMERA, 0.0])

    def overlay(scene, model, data, t: float) -> None:
        i = _nearest(times, t)
        stance, front = int(traj.stance_leg[i]), int(traj.front_leg[i])
        phases = [_phase(leg, stance, front) for leg in (0, 1)]
        for k in range(scene.ngeom):  # the feet in their leg's colour
            geom = scene.geoms[k]
            if geom.objtype == geom_type and geom.objid in foot_geoms:
                geom.rgba[:] = PHASE_COLORS[phases[foot_geoms[geom.objid]]]
        hip = data.xpos[torso].copy()
        lp = float(traj.lp[i])
        for leg, phase in enumerate(phases):
            add_connector(scene, start=hip, end=data.site_xpos[feet[leg]], radius=LEG_RADIUS,
                          rgba=PHASE_COLORS[phase])
            if phase == "stance" or not math.isfinite(lp):
                continue
            ref = traj.phi_ref[i, leg] if traj.phi_ref is not None else math.nan
            phi = float(ref if math.isfinite(ref) else traj.phi[i, leg])
            direction = np.array([-math.sin(phi), 0.0, -math.cos(phi)])
            pivot = hip + toward_camera
            for k in range(0, 7, 2):  # four dashes
                add_connector(scene, start=pivot + direction * lp * k / 7,
                              end=pivot + direction * lp * (k + 1) / 7, radius=0.009,
                              rgba=PENDULUM_VIDEO_COLOR)
            bob = pivot + direction * lp  # a ring (dark disc, light centre): a marker, no joint
            add_disc(scene, center=bob, radius=BOB_RADIUS, rgba=PENDULUM_VIDEO_COLOR)
            add_disc(scene, center=bob - [0.0, 0.01, 0.0], radius=0.5 * BOB_RADIUS,
                     rgba=BOB_CENTRE_COLOR, emission=1.0)
        add_sphere(scene, center=hip + toward_camera, radius=0.014, rgba=PENDULUM_VIDEO_COLOR)

    return overlay


def _nearest(times: list[float], t: float) -> int:
    i = min(bisect.bisect_left(times, t), len(times) - 1)
    return i - 1 if i > 0 and t - times[i - 1] < times[i] - t else i


def _phase(leg: int, stance: int, front: int) -> str:
    return "stance" if leg == stance else "swing_front" if leg == front else "swing_hind"


# ---- labels drawn onto the frames ---------------------------------------------------------

def _sprite(draw: Callable[[Any], None], height_px: int) -> np.ndarray:
    """An RGBA float image (h, w, 4) of what ``draw(figure)`` puts on a transparent figure,
    cropped to its visible part; text is sized in pixels of ``height_px``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(40 * height_px / 100, 8 * height_px / 100), dpi=100)
    fig.patch.set_alpha(0.0)
    canvas = FigureCanvasAgg(fig)
    draw(fig)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba(), dtype=np.float32) / 255.0
    ys, xs = np.nonzero(rgba[..., 3] > 0)
    if not len(ys):
        return np.zeros((1, 1, 4), np.float32)
    return rgba[ys.min():ys.max() + 1, xs.min():xs.max() + 1]


def _box(px: float) -> dict[str, Any]:
    return {"boxstyle": f"round,pad={0.35}", "facecolor": (1, 1, 1), "alpha": 0.82,
            "edgecolor": "none"}


def text_sprite(text: str, px: float) -> np.ndarray:
    """``text`` at ``px`` pixels high, dark on a light rounded box (RGBA sprite)."""
    return _sprite(lambda fig: fig.text(0.01, 0.5, text, fontsize=px * 0.72, va="center",
                                        color=(0.1, 0.1, 0.1), bbox=_box(px)), int(px))


CLOCK_CHARS = "0123456789.-ts= "


def glyph_sprites(chars: str, px: float) -> dict[str, np.ndarray]:
    """Each of ``chars`` at ``px`` pixels high in a monospace font, as RGBA sprites all cut to
    one box (same size, same baseline): text that changes every frame (the simulated time) is
    put together from them instead of drawn anew by matplotlib for each frame."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    images = {}
    for c in chars:
        fig = Figure(figsize=(2 * px / 100, 2 * px / 100), dpi=100)
        fig.patch.set_alpha(0.0)
        canvas = FigureCanvasAgg(fig)
        fig.text(0.25, 0.3, c, fontsize=px * 0.72, family="DejaVu Sans Mono",
                 color=(0.1, 0.1, 0.1))
        canvas.draw()
        images[c] = np.asarray(canvas.buffer_rgba(), dtype=np.float32) / 255.0
    ys, xs = np.nonzero(np.maximum.reduce([im[..., 3] for im in images.values()]) > 0)
    return {c: im[ys.min():ys.max() + 1, xs.min():xs.max() + 1] for c, im in images.items()}


def text_from_glyphs(text: str, glyphs: dict[str, np.ndarray], pad: int) -> np.ndarray:
    """``text`` set from :func:`glyph_sprites` on a light box with ``pad`` px around it."""
    h, w = next(iter(glyphs.values())).shape[:2]
    out = np.zeros((h + 2 * pad, w * len(text) + 2 * pad, 4), np.float32)
    out[...] = (1.0, 1.0, 1.0, 0.82)
    for k, c in enumerate(text):
        g = glyphs[c]
        region = out[pad:pad + h, pad + k * w:pad + (k + 1) * w]
        alpha = g[..., 3:4]
        region[..., :3] = region[..., :3] * (1 - alpha) + g[..., :3] * alpha
        region[..., 3:4] = np.maximum(region[..., 3:4], alpha)
    return out


def legend_sprite(px: float) -> np.ndarray:
    """The colour key: the three leg phases and the virtual pendulum."""
    from matplotlib.lines import Line2D

    names = {"stance": "stance leg", "swing_front": "swinging leg, lands next",
             "swing_hind": "swinging leg"}
    handles = [Line2D([], [], color=PHASE_COLORS[k][:3], lw=px * 0.3, label=v)
               for k, v in names.items()]
    handles.append(Line2D([0, 1], [0, 0], color=PENDULUM_VIDEO_COLOR[:3], lw=px * 0.12,
                          ls=(0, (2, 1.5)), marker="o", markevery=[1], markersize=px * 0.55,
                          markerfacecolor=BOB_CENTRE_COLOR[:3], markeredgewidth=px * 0.14,
                          label="virtual pendulum (l_p) and bob"))

    def draw(fig):
        fig.legend(handles=handles, loc="upper left", fontsize=px * 0.72, frameon=True,
                   framealpha=0.82, edgecolor="none", handlelength=1.6, borderpad=0.4,
                   labelspacing=0.3)

    return _sprite(draw, int(px))


def blit(frame: np.ndarray, sprite: np.ndarray, x: int, y: int) -> None:
    """Alpha-blend an RGBA float sprite onto a (h, w, 3) uint8 frame at (x, y), clipped."""
    h = min(sprite.shape[0], frame.shape[0] - y)
    w = min(sprite.shape[1], frame.shape[1] - x)
    if h <= 0 or w <= 0:
        return
    part = sprite[:h, :w]
    alpha = part[..., 3:4]
    region = frame[y:y + h, x:x + w].astype(np.float32)
    frame[y:y + h, x:x + w] = (region * (1 - alpha) + part[..., :3] * 255 * alpha + 0.5
                               ).astype(np.uint8)


LABEL_MIN_HEIGHT = 240  # px


def gait_labels(result, *, width: int, height: int) -> Callable[[np.ndarray, float], None]:
    """Labels for the frames of ``result``'s video: the colour key (top left), the phase of the
    frame (top right: step i, stance of leg n or flight, and l_p) and below it the simulated
    time, sized to the frame height so they read at 640x360 as at 1280x720 (none below
    LABEL_MIN_HEIGHT px, where they would cover the runner). Each distinct phase label is
    drawn once; the time is set from pre-drawn glyphs."""
    if height < LABEL_MIN_HEIGHT:
        return lambda frame, t: None
    traj = result.trajectory
    times = traj.t.tolist()
    td = [s.td_t for s in result.steps]
    px = max(9.0, height / 28)
    margin = max(4, round(height / 60))
    legend = legend_sprite(px)
    glyphs = glyph_sprites(CLOCK_CHARS, px)
    pad = max(2, round(px * 0.3))
    cache: dict[str, np.ndarray] = {}

    def annotate(frame: np.ndarray, t: float) -> None:
        i = _nearest(times, t)
        stance = int(traj.stance_leg[i])
        step = max(1, bisect.bisect_right(td, t + 1e-12))
        lp = float(traj.lp[i])
        text = (f"step {step}: " + (f"stance, leg {stance}" if stance >= 0 else "flight")
                + (f"   l_p = {lp:.3f} m" if math.isfinite(lp) else ""))
        if text not in cache:
            cache[text] = text_sprite(text, px)
        label = cache[text]
        clock = text_from_glyphs(f"t = {t:.3f} s", glyphs, pad)
        blit(frame, legend, margin, margin)
        blit(frame, label, max(margin, width - label.shape[1] - margin), margin)
        blit(frame, clock, max(margin, width - clock.shape[1] - margin),
             2 * margin + label.shape[0])

    return annotate


def _gl_renderer_name() -> str:
    """GL_RENDERER of the current context ("unknown" if it cannot be asked)."""
    try:
        from OpenGL import GL

        return GL.glGetString(GL.GL_RENDERER).decode(errors="replace")
    except Exception:  # only a label: rendering itself works
        return "unknown"


QUALITIES = ("auto", "high", "fast")
# Offscreen multisampling (anti-aliasing) by quality. "fast" takes none: on llvmpipe a 4x
# multisample buffer made a 1280x720 frame 2.6x as slow (140 against 54 ms) for silhouettes
# a pixel smoother, while the textured floor (filtered, and faded by the fog) looks the same.
MULTISAMPLES = {"high": 4, "fast": 0}
FOG_START, FOG_END = 1.5, 5.0  # x the model's extent (2 m): fog from 3 m to 10 m away
FOG_RGBA = (0.62, 0.72, 0.82, 1.0)
_SOFTWARE_GL = ("llvmpipe", "softpipe", "swrast", "software")


class FrameRecorder:
    """Records a MuJoCo run from its per-physics-step callback and renders it to MP4.

    Use as a context manager. ``recorder(model, data)`` after every physics step keeps the
    state (qpos) whenever ``data.time`` reaches the next frame time (to within half a step):
    frame k shows simulated time ``k / (fps * slowmo)``. ``finish(end_t)`` renders the kept
    states, up to but excluding ``end_t``, with ``camera`` (name or id; -1 the free camera)
    (name or id; -1 the free camera; ``"follow"`` or a :class:`FollowCamera`: a side view
    following the body) and ``overlay``, then ``annotate(frame, t)`` (labels drawn on the RGB
    frame in place), encodes them, and moves the MP4 into place. Rendering after the run (from
    the exact states of the frame times) lets the overlay use what the run returns (phases,
    pendulums) and keeps GL work out of the physics loop; the GL context is made on entry (the
    model given here, or that of the first call), so a missing GL fails before a long run.

    quality: "high" renders shadows and anti-aliases (4x multisampling), "fast" does neither
    (several times faster on a software renderer); "auto" is "fast" on software GL (Mesa
    llvmpipe), else "high". Both fade the far floor into fog, so the checker does not shimmer.
    duration: film only the first ``duration`` s of simulated time (None: the whole run).
    """

    def __init__(self, path: str | Path, *, model=None, width: int = DEFAULT_SIZE[0],
                 height: int = DEFAULT_SIZE[1], fps: float = DEFAULT_FPS,
                 slowmo: float = 1.0, camera: str | int | FollowCamera = -1,
                 overlay: Overlay | None = None, quality: str = "auto",
                 duration: float | None = None, force: bool = False,
                 progress: bool | None = None,
                 annotate: Callable[[np.ndarray, float], None] | None = None,
                 gl: str | None = None) -> None:
        check_video_options(width=width, height=height, fps=fps, slowmo=slowmo)
        select_gl(gl)  # a known name (None: $MUJOCO_GL or automatic, see slipmj.gl)
        self.gl = gl
        self.gl_backend = ""  # the backend that rendered, once known
        if duration is not None and not (isinstance(duration, (int, float))
                                         and math.isfinite(duration) and duration > 0):
            raise ParameterError(f"video duration must be > 0 s of simulated time (or None "
                                 f"for the whole run), got {duration!r}")
        self.duration = duration
        if quality not in QUALITIES:
            raise ParameterError(f"video quality must be one of {', '.join(QUALITIES)}, "
                                 f"got {quality!r}")
        self.path = Path(path)
        self.width, self.height, self.fps, self.slowmo = width, height, fps, slowmo
        self.camera = FollowCamera() if camera == FOLLOW else camera
        self.overlay = overlay
        self.annotate = annotate
        self.quality = quality
        self.gl_renderer = ""      # the OpenGL renderer string, once known
        self.multisamples = 0      # the GL context's multisampling, once made
        self.render_seconds = 0.0  # wall time spent rendering and encoding
        self._model = model
        self._force = force
        self._progress = progress
        self._mujoco = None
        self._renderer = None
        self._video: VideoWriter | None = None
        self._states: list[tuple[float, np.ndarray]] = []  # (frame time, qpos)
        self._next_frame = 0

    @property
    def frame_dt(self) -> float:
        """Simulated time between frames, s."""
        return 1.0 / (self.fps * self.slowmo)

    @property
    def model(self):
        """The model being rendered (None until the first call if none was given)."""
        return self._model

    @property
    def frames(self) -> int:
        """Frames recorded so far (finish() drops one that is not before the end)."""
        return len(self._states)

    def __enter__(self) -> FrameRecorder:
        self._mujoco = import_mujoco(self.gl)
        if self._model is not None:
            self._open_renderer(self._model)
        try:
            self._video = VideoWriter(self.path, width=self.width, height=self.height,
                                      fps=self.fps, force=self._force).__enter__()
        except BaseException:
            self._close_renderer()
            raise
        return self

    def _open_renderer(self, model) -> None:
        vis = model.vis
        vis.global_.offwidth = max(vis.global_.offwidth, self.width)  # the buffer must fit
        vis.global_.offheight = max(vis.global_.offheight, self.height)
        # fog from FOG_START to FOG_END (in units of the model's extent), sky-coloured
        vis.map.fogstart, vis.map.fogend = FOG_START, FOG_END
        vis.rgba.fog[:] = FOG_RGBA
        try:
            vis.quality.offsamples = MULTISAMPLES["high" if self.quality == "auto" else
                                                  self.quality]
            self._renderer, self.gl_backend = mujoco_renderer(model, self.height, self.width,
                                                              self.gl)
            self.gl_renderer = _gl_renderer_name()
            if self.quality == "auto":
                software = any(w in self.gl_renderer.lower() for w in _SOFTWARE_GL)
                self.quality = "fast" if software else "high"
                if software:  # the samples are fixed when a context is made: make it again
                    self._close_renderer()
                    vis.quality.offsamples = MULTISAMPLES["fast"]
                    self._renderer, self.gl_backend = mujoco_renderer(
                        model, self.height, self.width, self.gl)
            context = getattr(self._renderer, "_mjr_context", None)  # (mujoco.Renderer's)
            self.multisamples = int(getattr(context, "offSamples", vis.quality.offsamples))
        except Exception as err:  # GL context creation fails in many ways
            self._close_renderer()
            raise _gl_failure(err) from None
        self._model = model

    def __call__(self, model, data) -> None:
        next_t = self._next_frame * self.frame_dt
        if data.time < next_t - 0.5 * model.opt.timestep:
            return
        if self.duration is not None and next_t >= self.duration - 1e-9:
            return
        if self._model is None:
            self._open_renderer(model)
        self._states.append((next_t, data.qpos.copy()))
        # one frame per frame time; skip times that a long physics step jumped over
        self._next_frame = max(self._next_frame + 1,
                               math.floor(data.time / self.frame_dt + 0.5) + 1)

    def finish(self, end_t: float) -> Path:
        """Render and encode the frames before ``end_t`` (s); move the MP4 into place."""
        import time

        from tqdm import tqdm

        mujoco = self._mujoco
        states = [(t, q) for t, q in self._states if t < end_t - 1e-9]
        started = time.perf_counter()
        if states:
            data = mujoco.MjData(self._model)
            flags = mujoco.mjtRndFlag
            camera, follow = self._camera()
            for t, qpos in tqdm(states, unit="frame", desc=f"render {self.path.name}",
                                disable=None if self._progress is None else not self._progress,
                                leave=False):
                data.qpos[:] = qpos
                data.time = t
                mujoco.mj_forward(self._model, data)
                if follow is not None:
                    camera.lookat[:] = (data.xpos[follow][0], 0.0, self.camera.height)
                self._renderer.update_scene(data, camera=camera)
                self._renderer.scene.flags[flags.mjRND_FOG] = 1
                if self.quality == "fast":
                    self._renderer.scene.flags[flags.mjRND_SHADOW] = 0
                if self.overlay is not None:
                    self.overlay(self._renderer.scene, self._model, data, t)
                frame = self._renderer.render()
                if self.annotate is not None:
                    frame = np.array(frame)  # the renderer's buffer is reused
                    self.annotate(frame, t)
                self._video.write(frame)
        self._states = states
        self._close_renderer()
        video, self._video = self._video, None
        video.close()
        self.render_seconds = time.perf_counter() - started
        return self.path

    def _camera(self):
        """What update_scene takes, and the body a FollowCamera follows (None otherwise)."""
        if not isinstance(self.camera, FollowCamera):
            return self.camera, None
        mujoco = self._mujoco
        body = mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_BODY, self.camera.body)
        if body < 0:
            raise ParameterError(f"the follow camera's body {self.camera.body!r} is not in "
                                 "the model")
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.distance = self.camera.distance
        camera.azimuth, camera.elevation = self.camera.azimuth, self.camera.elevation
        return camera, body

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close(self, exc: BaseException | None = None) -> None:
        """Release the GL context; a video not yet finished is discarded (no file is left)."""
        self._close_renderer()
        if self._video is not None:
            video, self._video = self._video, None
            if exc is None:
                exc = RuntimeError("the recorder was closed without finish(end_t)")
            video.__exit__(type(exc), exc, None)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close(exc)
