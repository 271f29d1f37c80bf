"""Offscreen video: MP4s decoded back with PyAV, the missing-GL error, no half-written files.

Rendering runs in subprocesses: MuJoCo fixes its GL backend when first imported, and the test
session may already have imported it with another backend. The inline model is a ball rolling
over a checker floor, followed by a tracking camera, so consecutive frames must differ.
Rendering tests skip (and say why) only where no GL context can be made.
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from slipmj.params import ParameterError
from slipmj.video import VideoWriter, check_video_options

RENDER = textwrap.dedent('''
    import json, sys
    from slipmj.video import FrameRecorder, add_sphere, import_mujoco
    mujoco = import_mujoco()
    XML = """
    <mujoco model="ball">
      <option timestep="0.002" gravity="0 0 0"/>
      <asset>
        <texture name="grid" type="2d" builtin="checker" rgb1=".9 .9 .9" rgb2=".2 .2 .2"
                 width="64" height="64"/>
        <material name="grid" texture="grid" texrepeat="8 8"/>
      </asset>
      <worldbody>
        <light name="sun" pos="0 0 5" directional="true"/>
        <geom name="floor" type="plane" size="20 20 .1" material="grid"/>
        <body name="ball" pos="0 0 0.2">
          <freejoint name="root"/>
          <geom name="ball" type="sphere" size="0.2" rgba="0.2 0.4 1 1"/>
          <camera name="track" mode="trackcom" pos="0 -3 1" xyaxes="1 0 0 0 0.3 1"/>
        </body>
      </worldbody>
    </mujoco>"""

    def red_ball(scene, model, data, t):
        add_sphere(scene, center=data.xpos[1], radius=0.25, rgba=(1, 0, 0, 1))

    out = []
    for job in json.loads(sys.argv[1]):
        model = mujoco.MjModel.from_xml_string(XML)
        data = mujoco.MjData(model)
        data.qvel[0] = 2.0
        with FrameRecorder(job["path"], model=model, width=job["width"],
                           height=job["height"], fps=job["fps"], slowmo=job["slowmo"],
                           camera="track", overlay=red_ball if job["overlay"] else None,
                           quality=job.get("quality", "auto"), progress=False) as recorder:
            while data.time < job["duration"] - 1e-9:
                mujoco.mj_step(model, data)
                recorder(model, data)
            recorder.finish(data.time)
        out.append({"frames": recorder.frames, "end_t": data.time,
                    "renderer": recorder.gl_renderer, "quality": recorder.quality,
                    "multisamples": recorder.multisamples})
    print(json.dumps(out))
''')


def _python(code: str, *args: str, env: dict | None = None):
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=240, env={**os.environ, **(env or {})})


@pytest.fixture(scope="module")
def gl_available():
    """Skip rendering tests where no EGL context can be made, saying so."""
    probe = _python("from slipmj.video import import_mujoco\n"
                    "m = import_mujoco()\n"
                    "r = m.Renderer(m.MjModel.from_xml_string('<mujoco/>'), 16, 16)\n"
                    "r.render()\n", env={"MUJOCO_GL": "egl"})
    if probe.returncode != 0:
        pytest.skip("no OpenGL context can be made with MUJOCO_GL=egl here: "
                    + probe.stderr.strip().splitlines()[-1])


def _decode(path):
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        codec = stream.codec_context.name
        rate = stream.average_rate
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
    return codec, rate, frames


@pytest.fixture(scope="module")
def rendered(gl_available, tmp_path_factory):
    folder = tmp_path_factory.mktemp("video")
    jobs = [
        dict(name="real_time", width=160, height=120, fps=30, slowmo=1.0, duration=1.0,
             overlay=False),
        dict(name="slow_motion", width=96, height=64, fps=24, slowmo=2.0, duration=0.5,
             overlay=False),
        dict(name="overlay", width=160, height=120, fps=30, slowmo=1.0, duration=0.1,
             overlay=True),
        dict(name="high", width=64, height=48, fps=30, slowmo=1.0, duration=0.1,
             overlay=False, quality="high"),
        dict(name="fast", width=64, height=48, fps=30, slowmo=1.0, duration=0.1,
             overlay=False, quality="fast"),
    ]
    for job in jobs:
        job["path"] = str(folder / f"{job['name']}.mp4")
    done = _python(RENDER, json.dumps(jobs), env={"MUJOCO_GL": "egl"})
    assert done.returncode == 0, done.stderr
    reports = json.loads(done.stdout.strip().splitlines()[-1])
    return {job["name"]: (job, report) for job, report in zip(jobs, reports, strict=True)}


@pytest.mark.parametrize("name", ["real_time", "slow_motion"])
def test_mp4_decodes_with_duration_times_fps_frames(rendered, name):
    job, report = rendered[name]
    codec, rate, frames = _decode(job["path"])
    assert codec == "h264"
    assert float(rate) == job["fps"]
    # frame k shows t = k / (fps * slowmo): duration x slowmo x fps frames, the video lasts
    # exactly as long as the run (times the slow-motion factor)
    expected = round(job["duration"] * job["slowmo"] * job["fps"])
    assert len(frames) == report["frames"] == expected
    assert frames[0].shape == (job["height"], job["width"], 3)
    for frame in frames:
        assert frame.std() > 10  # not blank: floor checker, ball, sky
    # not frozen: the tracking camera moves over the checker floor every frame
    diffs = [np.abs(a.astype(int) - b).mean() for a, b in itertools.pairwise(frames)]
    assert min(diffs) > 0.5


def test_quality_sets_the_contexts_multisampling(rendered):
    # "high" anti-aliases, "fast" does not (on a software renderer a 4x multisample buffer
    # makes every frame ~2.5x as slow); "auto" is "fast" on software GL, in a context made
    # without samples, "high" with them on a GPU
    assert rendered["high"][1]["multisamples"] == 4
    assert rendered["fast"][1]["multisamples"] == 0
    auto = rendered["real_time"][1]
    software = any(w in auto["renderer"].lower() for w in ("llvmpipe", "softpipe", "swrast"))
    assert auto["quality"] == ("fast" if software else "high")
    assert auto["multisamples"] == (0 if software else 4)


def test_overlay_geoms_are_drawn(rendered):
    job, _ = rendered["overlay"]
    _, _, frames = _decode(job["path"])
    _, _, plain = _decode(rendered["real_time"][0]["path"])

    def red(f):
        return int(np.sum((f[..., 0] > 180) & (f[..., 1] < 90) & (f[..., 2] < 90)))
    assert red(frames[0]) > 50   # the overlay's red sphere covers the blue ball
    assert red(plain[0]) < 20


# Two ways no GL context can be made: OSMesa without libOSMesa, and EGL asked for a device
# that does not exist (this one can be staged on any machine).
NO_GL = [
    pytest.param({"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}, "MUJOCO_GL=osmesa",
                 id="osmesa"),
    pytest.param({"MUJOCO_GL": "egl", "MUJOCO_EGL_DEVICE_ID": "999"}, "MUJOCO_GL=egl",
                 id="egl-no-such-device"),
]


@pytest.mark.parametrize(("env", "named"), NO_GL)
def test_missing_gl_is_a_clear_error_and_leaves_no_file(tmp_path, env, named):
    code = textwrap.dedent(f'''
        import sys
        from slipmj.video import FrameRecorder, RenderError
        try:
            with FrameRecorder({str(tmp_path / "x.mp4")!r}, width=64, height=48) as r:
                import mujoco
                m = mujoco.MjModel.from_xml_string("<mujoco/>")
                r(m, mujoco.MjData(m))
                r.finish(1.0)
        except RenderError as err:
            print(err)
            sys.exit(3)
    ''')
    done = _python(code, env=env)
    if done.returncode == 0:
        pytest.skip(f"{named} works on this machine, so no GL failure can be staged with it")
    assert done.returncode == 3, done.stderr
    message = done.stdout
    assert named in message
    for backend in ("egl", "osmesa", "glfw"):
        assert backend in message
    assert list(tmp_path.iterdir()) == []


def test_invalid_backend_is_named(tmp_path):
    done = _python("from slipmj.video import select_gl\nselect_gl('vulkan')")
    assert "MUJOCO_GL must be one of egl, osmesa, glfw, got 'vulkan'" in done.stderr


def test_failed_encode_leaves_no_file(tmp_path):
    target = tmp_path / "broken.mp4"
    frame = np.zeros((48, 64, 3), dtype=np.uint8)
    with pytest.raises(ValueError), VideoWriter(target, width=64, height=48, fps=30) as video:
        video.write(frame)
        video.write(np.zeros((10, 10, 3), dtype=np.uint8))  # wrong size: raises
    assert list(tmp_path.iterdir()) == []


def test_video_writer_round_trip_without_gl(tmp_path):
    target = tmp_path / "ramp.mp4"
    with VideoWriter(target, width=64, height=48, fps=25) as video:
        for k in range(25):
            video.write(np.full((48, 64, 3), 8 * k, dtype=np.uint8))
    codec, rate, frames = _decode(target)
    assert (codec, float(rate), len(frames)) == ("h264", 25.0, 25)
    assert [round(float(f.mean()) / 8) for f in frames] == list(range(25))


@pytest.mark.parametrize(("options", "message"), [
    (dict(width=161, height=120, fps=30, slowmo=1), "width must be an even number"),
    (dict(width=160, height=0, fps=30, slowmo=1), "height must be an even number"),
    (dict(width=160, height=120, fps=0, slowmo=1), "fps must be in [1, 1000]"),
    (dict(width=160, height=120, fps=30, slowmo=-2), "slow-motion factor must be in"),
])
def test_bad_video_options_name_the_option(options, message):
    with pytest.raises(ParameterError, match=message.replace("[", r"\[")):
        check_video_options(**options)


GAIT_VIDEO = textwrap.dedent('''
    import json, sys
    from slipmj import GaitInit, RunSettings
    from slipmj.headless import VideoOptions, run_with_outputs
    width, height, path = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    done = run_with_outputs(
        GaitInit(speed=1.2, vy0=0.8, attack_deg=82, phi0=0.2, lp0=0.15), engine="mujoco",
        settings=RunSettings(steps=2), video=path, progress=False,
        video_options=VideoOptions(width=width, height=height, fps=5, duration=0.8))
    r = done.result.trajectory
    print(json.dumps({"frames": done.frames}))
''')


@pytest.mark.parametrize("size", [(640, 360), pytest.param((1280, 720), marks=pytest.mark.slow)],
                         ids=["640x360", "1280x720"])
def test_gait_video_frames_the_body_and_shows_pendulums_and_phase(gl_available, tmp_path,
                                                                  size):
    """The runner fills a good part of the frame; the legs' phase colours, the dark virtual
    pendulums over the body and the labels are there at both sizes (frames were also looked
    at when the picture was designed)."""
    from slipmj.recording.scene import PHASE_COLORS
    from slipmj.video import PENDULUM_VIDEO_COLOR

    width, height = size
    path = tmp_path / "gait.mp4"
    done = _python(GAIT_VIDEO, str(width), str(height), str(path), env={"MUJOCO_GL": "egl"})
    assert done.returncode == 0, done.stderr
    _, _, frames = _decode(path)
    assert len(frames) == 4
    top = height // 5  # below the labels
    for frame in frames:
        scene = frame[top:].astype(int)
        near = {name: np.all(np.abs(scene - np.array(rgba[:3]) * 255) < 40, axis=-1)
                for name, rgba in PHASE_COLORS.items()}
        legs = np.logical_or.reduce(list(near.values()))
        rows = np.nonzero(legs.sum(axis=1) >= 2)[0]
        # legs from hip to foot span well over a third of the frame height
        assert rows.max() - rows.min() > 0.35 * height, rows
        assert near["stance"].sum() + near["swing_front"].sum() > 0.002 * width * height
        dark = np.all(np.abs(scene - np.array(PENDULUM_VIDEO_COLOR[:3]) * 255) < 30, axis=-1)
        columns = np.nonzero(legs.any(axis=0))[0]
        beside = dark[:, max(0, columns.min() - width // 20):columns.max() + width // 20]
        assert beside.sum() > 1e-4 * width * height  # a pendulum over the body
        # the legend and phase label sit on light boxes in the top corners
        assert frame[: top, : width // 4].mean() > 150 and frame[: top, -width // 4:].mean() > 150
    # t = 0.4 s is in flight (stance 0-0.26 s, next touchdown 0.42 s): nothing, feet included,
    # may show the stance colour then (the feet used to stay orange)
    flight = frames[2][top:].astype(int)
    orange = np.all(np.abs(flight - np.array(PHASE_COLORS["stance"][:3]) * 255) < 40, axis=-1)
    assert orange.sum() < 2e-5 * width * height, orange.sum()
