"""Benchmark: offscreen render speed of the MuJoCo gait video (frames per second).

Runs the paper's 1-step gait in MuJoCo for a few steps, plain and with the video, in this one
process, and reports for each frame size and quality: frames rendered and encoded (H.264) per
second of wall time, that speed over the video's frame rate (above 1 renders faster than real
time), and the whole video run's time over the plain run's (the baseline, measured here too).
The GL backend is MUJOCO_GL (default egl); the renderer string says what drew the frames
(e.g. a GPU, or Mesa llvmpipe in software).

    MUJOCO_GL=egl .venv/bin/python scripts/bench_render.py [--steps 4] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from slipmj.video import select_gl

select_gl()  # before mujoco is imported

from slipmj import GaitInit, RunSettings, simulate  # noqa: E402
from slipmj.headless import VideoOptions, run_with_outputs  # noqa: E402

GAIT = GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)
CASES = (((1280, 720), "fast"), ((1280, 720), "high"), ((640, 360), "fast"),
         ((160, 120), "fast"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4, help="steps per run (default 4)")
    parser.add_argument("--fps", type=float, default=60.0)
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = parser.parse_args()
    settings = RunSettings(steps=args.steps)
    simulate(GAIT, engine="mujoco", settings=RunSettings(steps=1))  # warm up
    t0 = time.perf_counter()
    plain = simulate(GAIT, engine="mujoco", settings=settings)
    plain_s = time.perf_counter() - t0
    print(f"plain MuJoCo run, {args.steps} steps ({plain.end_t:.2f} s simulated): "
          f"{plain_s:.2f} s wall")
    folder = Path(tempfile.mkdtemp(prefix="bench_render_"))
    rows = []
    for (width, height), quality in CASES:
        opts = VideoOptions(width=width, height=height, fps=args.fps, quality=quality)
        t0 = time.perf_counter()
        done = run_with_outputs(GAIT, engine="mujoco", settings=settings,
                                video=folder / f"{width}x{height}_{quality}.mp4",
                                video_options=opts, force=True, progress=False)
        total = time.perf_counter() - t0
        row = {"size": f"{width}x{height}", "quality": done.quality, "frames": done.frames,
               "render_fps": done.render_fps, "realtime_factor": done.render_fps / args.fps,
               "run_with_video_s": total, "ratio_to_plain_run": total / plain_s,
               "gl_renderer": done.gl_renderer}
        rows.append(row)
        print(f"{row['size']:>9} {quality:<4}: {done.frames} frames at {done.render_fps:6.1f} "
              f"frames/s ({row['realtime_factor']:.2f}x real time at {args.fps:g} fps); run "
              f"with video {total:.2f} s = {row['ratio_to_plain_run']:.1f}x the plain run "
              f"[{done.gl_renderer}]")
    if args.json:
        Path(args.json).write_text(json.dumps({"plain_run_s": plain_s, "cases": rows},
                                              indent=2))


if __name__ == "__main__":
    main()
