"""``slipmj simulate``: run one gait and print its steps and periodicity (or the JSON)."""

from __future__ import annotations

import argparse
import json
import math

from slipmj.api import ENGINES, simulate
from slipmj.cli.common import add_gait_options, settings_from_args
from slipmj.result import SimResult


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("simulate", help="run one gait on either engine",
                       description="Run one gait from a touchdown start state.")
    add_gait_options(p)
    p.add_argument("--engine", choices=ENGINES, default="analytic")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")
    return p


def run(args: argparse.Namespace) -> int:
    init, params, settings = settings_from_args(args)
    result = simulate(init, engine=args.engine, params=params, settings=settings)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(summary_text(result))
    return 0


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else format(value, spec)


def summary_text(result: SimResult, *, max_rows: int = 12) -> str:
    """A readable table of the run: the first and last steps and the periodicity."""
    i = result.init
    lines = [
        f"slipmj {result.engine} run: Vx={i.speed:g} m/s, vy0={i.vy0:g} m/s, "
        f"alpha0={i.attack_deg:g} deg, phi0={i.phi0:g} rad, lp0={i.lp0:g} m",
        f"outcome: {result.outcome} after {result.n_steps} of {result.settings.steps} steps "
        f"(t = {result.end_t:.4f} s); energy drift {result.energy_drift:.2e} (relative)",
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
        lines.append(
            f"periodicity: {p.n}-step periodic; Vx_bar = {p.vx_mean:.4f} m/s, "
            f"y_a_bar = {p.ya_mean:.4f} m, l_p_bar = {p.lp_mean:.4f} m, E = {p.energy:.2f} J"
            f"{corr}")
    else:
        stable = "K-step stable" if p.k_step_stable else "not K-step stable"
        lines.append(f"periodicity: no period up to N = {p.max_period} ({stable})")
    lines.append(f"  (window m = {p.window}, eps_v = {p.eps_v:g} m/s, eps_y = {p.eps_y:g} m)")
    return "\n".join(lines)
