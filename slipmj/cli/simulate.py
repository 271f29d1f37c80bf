"""``slipmj simulate``: run one gait and print its steps and periodicity (or the JSON)."""

from __future__ import annotations

import argparse
import json
import math
import sys

from slipmj.api import ENGINES, simulate
from slipmj.cli.common import (
    ANALYTIC_ONLY,
    add_gait_options,
    add_strategy_options,
    add_terrain_options,
    settings_from_args,
    strategy_from_args,
    terrain_from_args,
)
from slipmj.describe import start_text, strategy_text
from slipmj.result import SimResult


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("simulate", help="run one gait on either engine",
                       description="Run one gait from a touchdown start state.")
    add_gait_options(p)
    add_strategy_options(p)
    add_terrain_options(p)
    p.add_argument("--engine", choices=ENGINES, default="analytic")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")
    add_output_options(p)
    return p


def add_output_options(p: argparse.ArgumentParser, *, paths: bool = True) -> None:
    """--log/--video (if ``paths``), their settings, and --force (issue 4)."""
    from slipmj.recording import DEFAULT_SCENE_DT, DEFAULT_STATE_DT
    from slipmj.video import DEFAULT_FPS, DEFAULT_SIZE, GL_BACKENDS, QUALITIES

    out = p.add_argument_group("logs and videos")
    if paths:
        out.add_argument("--log", metavar="RUN.mcap",
                         help="write an MCAP log (opens in Foxglove; `slipmj inspect` reads it)")
        out.add_argument("--video", metavar="RUN.mp4",
                         help="render an H.264 video offscreen (needs --engine mujoco)")
    out.add_argument("--log-dt", default=str(DEFAULT_STATE_DT), metavar="S|step",
                     help=f"state logging interval in s of simulated time (default "
                          f"{DEFAULT_STATE_DT:g}), or 'step' for every physics step (mujoco)")
    out.add_argument("--scene-dt", type=float, default=DEFAULT_SCENE_DT, metavar="S",
                     help=f"3D scene interval in the log, s (default {DEFAULT_SCENE_DT:g})")
    out.add_argument("--size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}", metavar="WxH",
                     help="video frame size in pixels (default %(default)s)")
    out.add_argument("--fps", type=float, default=DEFAULT_FPS,
                     help="video frames per second (default %(default)s)")
    out.add_argument("--slowmo", type=float, default=1.0, metavar="FACTOR",
                     help="slow-motion factor: 1 = real time (default), 4 = four times slower")
    out.add_argument("--video-duration", type=float, default=0.0, metavar="S",
                     help="film only the first S seconds of simulated time (0 = the whole "
                          "run; default %(default)g)")
    out.add_argument("--gl", choices=GL_BACKENDS, default=None,
                     help="OpenGL backend for offscreen rendering (default: $MUJOCO_GL, else "
                          "egl)")
    out.add_argument("--quality", choices=QUALITIES, default="auto",
                     help="video quality: high (shadows, multisampling), fast (neither), or auto "
                          "(fast on a software renderer; default)")
    out.add_argument("--force", action="store_true", help="overwrite existing output files")


def output_settings(args: argparse.Namespace):
    """(log_dt, VideoOptions) from the options of add_output_options."""
    from slipmj.headless import EVERY_STEP, VideoOptions
    from slipmj.params import ParameterError

    log_dt: float | str = args.log_dt
    if log_dt != EVERY_STEP:
        try:
            log_dt = float(log_dt)
        except ValueError:
            raise ParameterError(f"--log-dt must be > 0 s or 'step', got {args.log_dt!r}") \
                from None
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise ParameterError(f"--size must be WIDTHxHEIGHT in pixels (e.g. 1280x720), got "
                             f"{args.size!r}") from None
    return log_dt, VideoOptions(width=width, height=height, fps=args.fps, slowmo=args.slowmo,
                                gl=args.gl, quality=args.quality,
                                duration=args.video_duration or None)


def run(args: argparse.Namespace) -> int:
    init, params, settings = settings_from_args(
        args, command=f"simulate --engine {args.engine}" if args.engine != "analytic"
        else "simulate", unused_keys=ANALYTIC_ONLY if args.engine == "mujoco" else (),
        terrain=True)
    strategy = strategy_from_args(args)
    terrain = terrain_from_args(args)
    if args.log is not None or args.video is not None:
        from slipmj.headless import run_with_outputs

        log_dt, video_options = output_settings(args)
        done = run_with_outputs(init, engine=args.engine, params=params, settings=settings,
                                strategy=strategy, terrain=terrain,
                                log=args.log, log_dt=log_dt, scene_dt=args.scene_dt,
                                video=args.video, video_options=video_options,
                                force=args.force)
        result = done.result
    else:
        result = simulate(init, strategy, engine=args.engine, params=params, settings=settings,
                          terrain=terrain)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(summary_text(result))
    if args.log is not None or args.video is not None:
        print(outputs_text(done), file=sys.stderr if args.json else sys.stdout)
    return 0


def outputs_text(done) -> str:
    """Where the log and video went (and the render speed)."""
    lines = []
    if done.log is not None:
        lines.append(f"log: {done.log} (open in Foxglove; summary: slipmj inspect {done.log})")
    if done.video is not None:
        speed = f", {done.render_fps:.1f} frames/s" if done.render_fps else ""
        lines.append(f"video: {done.video} ({done.frames} frames, {done.quality} quality on "
                     f"{done.gl_renderer or 'unknown GL'}{speed})")
    return "\n".join(lines)


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else format(value, spec)


def summary_text(result: SimResult, *, max_rows: int = 12) -> str:
    """A readable table of the run: the first and last steps and the periodicity."""
    m = result.params
    lines = [
        f"slipmj {result.engine} run from {start_text(result.init)}",
        f"model: M = {m.mass:g} kg, g = {m.gravity:g} m/s^2, k = {m.stiffness:g} N/m, "
        f"l0 = {m.rest_length:g} m",
        *([f"strategy: {strategy_text(result.strategy)}"] if result.strategy else []),
        *([f"terrain: {result.terrain.to_dict()}"]
          if result.terrain is not None and not result.terrain.is_flat else []),
        f"outcome: {result.outcome} after {result.n_steps} of {result.settings.steps} steps "
        f"(t = {result.end_t:.4f} s); energy drift {result.energy_drift:.2e} (relative)",
        *([f"  {result.message}"] if result.message else []),
        "",
        f"{'step':>5} {'leg':>3} {'td_t':>9} {'td_phi':>8} {'stance':>7} {'to_vy':>7} "
        f"{'lp':>7} {'apex_vx':>8} {'apex_y':>8} {'flight':>7}",
    ]
    steps = result.steps
    shown = steps if len(steps) <= max_rows else (*steps[: max_rows // 2], None,
                                                  *steps[-max_rows // 2:])
    for s in shown:
        if s is None:
            lines.append(f"{'...':>5}")
            continue
        lines.append(
            f"{s.index:>5} {s.leg:>3} {s.td_t:>9.4f} {s.td_phi:>8.4f} "
            f"{_fmt(s.stance_duration, '7.4f'):>7} {_fmt(s.to_vy, '7.4f'):>7} "
            f"{_fmt(s.lp, '7.4f'):>7} {_fmt(s.apex_vx, '8.4f'):>8} {_fmt(s.apex_y, '8.4f'):>8} "
            f"{_fmt(s.flight_duration, '7.4f'):>7}")
    p = result.periodicity
    lines.append("")
    if p.n:
        corr = "" if p.corr_vx_lp is None else f", corr(Vx, l_p) = {p.corr_vx_lp:.4f}"
        kind, vx = (("hopping in place", f"{p.vx_mean:.2e}") if p.kind == "hopping"
                    else (p.kind, f"{p.vx_mean:.4f}"))
        lines.append(
            f"periodicity: {p.n}-step periodic, {kind}; Vx_bar = {vx} m/s, "
            f"y_a_bar = {p.ya_mean:.4f} m, l_p_bar = {p.lp_mean:.4f} m, E = {p.energy:.2f} J"
            f"{corr}")
    elif p.k_step_stable and not p.classified:
        k = len(result.steps)
        lines.append(
            f"periodicity: not classified: K < window + n (K = {k}, window m = {p.window}: "
            f"testing a period n needs m + n steps; run at least {p.window + 1} steps or pass "
            f"a smaller --window)")
    else:
        stable = "K-step stable" if p.k_step_stable else "not K-step stable"
        tested = min(p.max_period, len(result.steps) - p.window)
        if tested >= p.max_period or not p.k_step_stable:
            lines.append(f"periodicity: no period up to N = {p.max_period} ({stable})")
        else:
            lines.append(f"periodicity: no period up to n = {tested} ({stable}); K < window + "
                         f"N: {len(result.steps)} steps test periods only up to {tested} of "
                         f"N = {p.max_period}")
    lines.append(f"  (window m = {p.window}, eps_v = {p.eps_v:g} m/s, eps_y = {p.eps_y:g} m)")
    return "\n".join(lines)
