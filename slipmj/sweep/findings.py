"""The paper's findings (docs/MODEL.md, "What the paper reports") measured on a sweep, and
REPRODUCTION.md written from those numbers.

:func:`measure` reduces a sweep to plain numbers (JSON-ready); :func:`findings` states, for each
of the six findings, the paper's claim, what was measured, the test applied and the verdict;
:func:`reproduction_markdown` renders them. The verdict tests are fixed here, in code, before
looking at any particular sweep; nothing in the model is tuned to make them pass.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slipmj.analysis import decay_factor, fixed_point, hopping_orbit, pearson, recurrence
from slipmj.api import simulate
from slipmj.figures import (
    HOP_STEPS,
    choose_fig3_gaits,
    choose_hopping_gaits,
    of_kind,
    periodic_gaits,
    read_gaits_table,
    rerun,
    settings_of,
    start_of,
    stride_leg_angle,
)
from slipmj.strategies import Pendulum
from slipmj.sweep.grid import AXES
from slipmj.sweep.store import read_manifest

STRIDE_SAMPLE = 200  # 1-step running gaits re-run to measure the Fig. 3 leg-angle features
RUNNING_SPEED = 0.5  # m/s; slower running gaits are left out of Fig. 3 and re-run for longer
SETTLE_FACTOR = 10   # slow running gaits are re-run for SETTLE_FACTOR * K steps


def _stats(values: np.ndarray) -> dict[str, float] | None:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return None
    q = np.percentile(values, [0, 5, 50, 95, 100])
    return dict(zip(("min", "p5", "median", "p95", "max"), (float(v) for v in q), strict=True))


def _fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    r2 = 1.0 - float(np.sum(resid**2) / np.sum((y - y.mean()) ** 2))
    return {"slope": float(slope), "intercept": float(intercept), "r2": r2,
            "max_abs_residual": float(np.max(np.abs(resid)))}


def measure(directory: str | Path, *, stride_sample: int = STRIDE_SAMPLE) -> dict[str, Any]:
    """All numbers REPRODUCTION.md quotes, from the sweep in ``directory``."""
    manifest = read_manifest(directory)
    table = read_gaits_table(directory)
    every = periodic_gaits(table)
    gaits = of_kind(every, "running")  # the paper's findings are about running
    params, settings = settings_of(table)
    n = gaits["n"]
    one, multi = n == 1, n > 1
    out: dict[str, Any] = {
        "sweep": {"points": table.num_rows, "grid": manifest["grid"], "model": manifest["model"],
                  "run": manifest["run"], "slipmj_version": manifest["slipmj_version"],
                  "fingerprint": manifest["fingerprint"], "code": manifest.get("code"),
                  "outcomes": dict(Counter(table.column("outcome").to_pylist()).most_common()),
                  "kinds": dict(Counter(table.column("kind").to_pylist()).most_common()),
                  "periods": _by_period(every["n"]),
                  "running_periods": _by_period(n)},
    }
    groups = {"all": n > 0, "n1": one, "n_gt1": multi}
    out["groups"] = {
        name: {"count": int(sel.sum()), "vx_mean": _stats(gaits["vx_mean"][sel]),
               "ya_mean": _stats(gaits["ya_mean"][sel]), "lp_mean": _stats(gaits["lp_mean"][sel]),
               "energy": _stats(gaits["energy"][sel]),
               "corr_energy_lp": pearson(gaits["energy"][sel], gaits["lp_mean"][sel]),
               "corr_vx_lp": pearson(gaits["vx_mean"][sel], gaits["lp_mean"][sel]),
               "corr_ya_lp": pearson(gaits["ya_mean"][sel], gaits["lp_mean"][sel])}
        for name, sel in groups.items() if sel.any()}
    band = one & (gaits["vx_mean"] >= 1.2) & (gaits["vx_mean"] <= 1.6)
    out["n1_speed_band"] = {"count": int(band.sum()), "lp_mean": _stats(gaits["lp_mean"][band])}
    if (n > 0).sum() > 2:
        out["ya_lp_fit"] = _fit(gaits["lp_mean"][n > 0], gaits["ya_mean"][n > 0])
    gt2 = n > 2
    out["corr_n_gt2"] = {"count": int(gt2.sum()), "stats": _stats(gaits["corr_vx_lp"][gt2]),
                         "below_minus_0.9": int(np.sum(gaits["corr_vx_lp"][gt2] < -0.9))}
    out["stride"] = _stride_numbers(gaits, params=params, settings=settings,
                                    sample=stride_sample)
    out["hopping"] = _hopping_numbers(of_kind(every, "hopping"), params=params,
                                      settings=settings)
    out["slow_running"] = _slow_running_numbers(gaits, params=params, settings=settings)
    out["backward_hops"] = _backward_hops(table, params=params, settings=settings)
    out["appendix_a"] = _appendix_a_numbers()
    return out


def _by_period(n: np.ndarray) -> dict[int, int]:
    return {int(k): int(v) for k, v in sorted(Counter(n.tolist()).items())}


def _hopping_numbers(hop, *, params, settings) -> dict[str, Any]:
    """The gaits hopping in place: their closed-form orbit, their approach to it re-run for
    HOP_STEPS steps, and the Floquet multipliers of those in the hopping figure."""
    count = len(hop["n"])
    out: dict[str, Any] = {"count": count, "eps_v": settings.eps_v, "eps_y": settings.eps_y}
    if not count:
        return out
    orbits = [hopping_orbit(start_of(hop, r), params) for r in range(count)]
    runs = rerun(hop, range(count), params=params, settings=settings, steps=HOP_STEPS,
                 sample_dt=None)
    decay, placement = [], []
    for run in runs:
        vx = run.column("apex_vx")
        decay.append(decay_factor(vx))
        placement.append(_placement_ratio(run, params.rest_length))
    last = [run.steps[-2] for run in runs]  # the last step with its next touchdown
    out.update({
        "periods": _by_period(hop["n"]),
        "vx_mean": _stats(hop["vx_mean"]), "ya_mean": _stats(hop["ya_mean"]),
        "lp_mean": _stats(hop["lp_mean"]), "energy": _stats(hop["energy"]),
        # the sweep's means against the closed-form hop of each start's energy
        "ya_minus_closed_form": float(np.max(np.abs(
            hop["ya_mean"] - [o.apex_y for o in orbits]))),
        "lp_minus_closed_form": float(np.max(np.abs(hop["lp_mean"] - [o.lp for o in orbits]))),
        "rerun_steps": HOP_STEPS,
        "rerun_kinds": dict(Counter(r.periodicity.kind for r in runs).most_common()),
        "rerun_final_vx_max": float(max(abs(r.column("apex_vx")[-1]) for r in runs)),
        "rerun_stance_minus_closed_form": float(max(
            abs(s.stance_duration - o.stance) for s, o in zip(last, orbits, strict=True))),
        "rerun_flight_minus_closed_form": float(max(
            abs(s.flight_duration - o.flight) for s, o in zip(last, orbits, strict=True))),
        "decay_factor": _stats([np.nan if d is None else d for d in decay]),
        "decay_measured": sum(d is not None for d in decay),
        "corr_decay_lp": pearson(np.array([np.nan if d is None else d for d in decay]),
                                 hop["lp_mean"]),
        "placement_ratio": _stats([np.nan if x is None else x for x in placement]),
        "corr_decay_placement": pearson(
            np.array([np.nan if d is None else d for d in decay]),
            np.array([np.nan if x is None else x for x in placement])),
    })
    rows = choose_hopping_gaits(hop)  # the gaits of the hopping figure
    out["examples"] = [
        {"point": int(hop["point"][r]), "apex_y": orbits[r].apex_y, "lp": orbits[r].lp,
         "stance": orbits[r].stance, "flight": orbits[r].flight, "decay_factor": decay[r]}
        for r in rows]
    out["floquet"] = _floquet(hop, rows, [orbits[r] for r in rows], params=params)
    out["pushed"] = _pushed_hop(hop, rows[0], decay[rows[0]], params=params, settings=settings)
    return out


PUSH = 1e-6  # m/s, the forward speed given to an exact hop to watch it die out


def _pushed_hop(hop, row: int, sweep_decay: float | None, *, params, settings
                ) -> dict[str, Any]:
    """The closed-form hop of one gait started at its apex, exactly (vx = 0) and pushed
    forward by PUSH: the first ends ``backward`` by the model's rule, the second shows the
    hop's own decay factor, to compare with the sweep run's approach (``sweep_decay``)."""
    init = start_of(hop, row)
    orbit = hopping_orbit(init, params)
    strategy = Pendulum().resolved(init)  # the rule the sweep ran the gait with
    exact = simulate(orbit.apex_state(params), strategy, params=params, settings=settings)
    pushed = simulate(orbit.apex_state(params, PUSH), strategy, steps=HOP_STEPS,
                      params=params, settings=settings)
    return {"point": int(hop["point"][row]), "exact_outcome": exact.outcome, "push": PUSH,
            "pushed_kind": pushed.periodicity.kind,
            "pushed_final_vx": float(pushed.column("apex_vx")[-1]),
            "pushed_decay": decay_factor(pushed.column("apex_vx"), high=PUSH),
            "sweep_decay": sweep_decay}


def _backward_hops(table, *, params, settings) -> dict[str, Any]:
    """Runs ended ``backward`` after at least m steps, re-run: how many had slowed to
    |Vx| < eps_v, i.e. were settling into the hop when Vx reached 0 (by rounding, or by
    overshooting) and the backward rule ended them."""
    cols = {c: table.column(c).to_numpy(zero_copy_only=False)
            for c in ("point", "outcome", "steps", *AXES)}
    rows = np.nonzero((cols["outcome"] == "backward")
                      & (cols["steps"] >= settings.window_size))[0]
    found = []
    for run, r in zip(rerun(cols, [int(r) for r in rows], params=params, settings=settings,
                            sample_dt=None), rows, strict=True):
        vx = run.column("apex_vx")
        vx = vx[np.isfinite(vx)]
        if len(vx) and abs(vx[-1]) < settings.eps_v:
            found.append(int(cols["point"][r]))
    return {"checked": len(rows), "min_steps": settings.window_size, "count": len(found),
            "points": found[:10]}


def _placement_ratio(run, rest_length: float) -> float | None:
    """How far the foot lands ahead of the CoM over how far a symmetric stance would need it
    (the neutral point, Vx T_stance / 2): the median over the steps whose previous apex speed
    lies in (1e-9, 1e-4) m/s, None if there are none. Above 1 the stance brakes."""
    ratios = []
    for prev, step in itertools.pairwise(run.steps):
        vx = prev.apex_vx
        if vx is not None and 1e-9 < vx < 1e-4 and step.stance_duration is not None:
            ahead = -rest_length * np.sin(step.td_phi)
            ratios.append(ahead / (0.5 * vx * step.stance_duration))
    return float(np.median(ratios)) if ratios else None


NEWTON_PUSH = 1e-3  # m/s, the forward speed of Newton's start on a hop (from 1e-4 it did not
# converge on the report's gaits: the chart's Vx, set by the energy, is singular at Vx = 0)


def _floquet(hop, rows: list[int], hops: list, *, params) -> dict[str, Any]:
    """The 1-step orbit and multipliers ``slipmj.stability.find_periodic`` finds from each
    hopping gait's closed-form hop (``hops``, of the gaits in ``rows``), pushed forward by
    NEWTON_PUSH, under the gait's rule."""
    try:
        from slipmj.stability import find_periodic
    except ImportError:
        return {"available": False}
    orbits = []
    for r, closed_form in zip(rows, hops, strict=True):
        init = start_of(hop, r)
        orbit = find_periodic(closed_form.apex_state(params, NEWTON_PUSH),
                              Pendulum().resolved(init), n=1, params=params).to_dict()
        orbit.pop("state", None)
        orbits.append({"point": int(hop["point"][r]), **orbit})
    return {"available": True, "push": NEWTON_PUSH, "orbits": orbits}


def _is_the_hop(orbit: dict[str, Any], example: dict[str, Any], hopping: dict[str, Any]
                ) -> bool:
    """Whether the 1-step orbit Newton found is the gait's hop and not another orbit: equal
    as the Fig. 2 test counts apexes equal (Vx within eps_v of 0, apex height within eps_y of
    the hop's)."""
    return (abs(orbit["apex_vx"]) < hopping["eps_v"]
            and abs(orbit["apex_y"] - example["apex_y"]) < hopping["eps_y"])


def _slow_running_numbers(gaits, *, params, settings) -> dict[str, Any]:
    """Running gaits slower than RUNNING_SPEED re-run for SETTLE_FACTOR * K steps: how many
    were still on their way to the hop at K steps, and how slow a gait stays running."""
    rows = np.nonzero(gaits["vx_mean"] < RUNNING_SPEED)[0]
    steps = SETTLE_FACTOR * settings.steps
    runs = rerun(gaits, [int(r) for r in rows], params=params, settings=settings,
                 steps=steps, sample_dt=None)
    kinds = [r.periodicity.kind for r in runs]
    before = gaits["vx_mean"][rows]
    after = np.array([np.nan if r.periodicity.vx_mean is None else r.periodicity.vx_mean
                      for r in runs])
    hopping = np.array([k == "hopping" for k in kinds], dtype=bool)
    running = np.array([k == "running" for k in kinds], dtype=bool)
    # settled: the apex speed moved less than eps_v over the last K of the steps
    drift = np.array([abs(r.column("apex_vx")[-1] - r.column("apex_vx")[-1 - settings.steps])
                      if k == "running" else np.nan for r, k in zip(runs, kinds, strict=True)])
    settled = running & (drift < settings.eps_v)
    return {"below": RUNNING_SPEED, "count": len(rows), "steps": steps,
            "kinds": dict(Counter(kinds).most_common()),
            "hopping_vx_at_k": _stats(before[hopping]),
            "running_settled": int(settled.sum()),
            "running_settling": int(np.sum(running & ~settled)),
            "settling_vx": _stats(after[running & ~settled]),
            "slowest_settled": float(after[settled].min()) if settled.any() else None}


def _stride_numbers(gaits, *, params, settings, sample: int) -> dict[str, Any]:
    running = np.nonzero((gaits["n"] == 1) & (gaits["vx_mean"] >= RUNNING_SPEED))[0]
    rng = np.random.default_rng(0)
    rows = rng.choice(running, size=min(sample, len(running)), replace=False) \
        if len(running) else np.array([], dtype=int)
    takeoff, peak, retraction, has_retraction, peak_after_to = [], [], [], 0, 0
    for run in rerun(gaits, [int(r) for r in rows], params=params, settings=settings):
        s = stride_leg_angle(run)
        takeoff.append(s.takeoff_percent)
        peak.append(s.protraction_percent)
        peak_after_to += s.protraction_percent > s.takeoff_percent
        if s.retraction_percent is not None:
            has_retraction += 1
            retraction.append(100.0 - s.retraction_percent)
    fig3 = []
    for run in rerun(gaits, choose_fig3_gaits(gaits), params=params, settings=settings):
        s = stride_leg_angle(run)
        fig3.append({"vx_mean": run.periodicity.vx_mean, "takeoff_percent": s.takeoff_percent,
                     "protraction_percent": s.protraction_percent,
                     "retraction_last_percent": None if s.retraction_percent is None
                     else 100.0 - s.retraction_percent,
                     "phi_min_deg": float(s.phi_deg.min()),
                     "phi_max_deg": float(s.phi_deg.max())})
    return {"gaits": len(rows), "min_speed": RUNNING_SPEED, "takeoff_percent": _stats(takeoff),
            "protraction_percent": _stats(peak), "peak_after_takeoff": int(peak_after_to),
            "with_retraction": has_retraction, "retraction_last_percent": _stats(retraction),
            "fig3": fig3}


def _appendix_a_numbers() -> dict[str, Any]:
    """Where eq. 12 has a real fixed point, whether 400 iterations reach it, and how far it is
    from v0, for v1/v0 in (0, 3)."""
    ratios = [round(float(r), 2) for r in np.arange(0.05, 3.0001, 0.05)]
    limits = {r: fixed_point(1.0, r) for r in ratios}
    exists = [r for r, a in limits.items() if a is not None]
    converged = [r for r in exists
                 if abs(recurrence(1.0, r, 400)[-1] - limits[r]) < 1e-9]
    return {"v1_over_v0_with_fixed_point_min": min(exists) if exists else None,
            "ratios_tried": [min(ratios), max(ratios), len(ratios)],
            "with_fixed_point": len(exists), "converged_in_400": len(converged),
            "limit_at": {str(r): limits[r] for r in (0.75, 1.3, 1.5, 1.7, 1.75, 2.0, 2.5)
                         if r in limits}}


# ---- findings and their verdicts ---------------------------------------------------------

@dataclass(frozen=True)
class Finding:
    """One of docs/MODEL.md's findings: the paper's words, our numbers, the test and the verdict."""

    title: str
    paper: str
    measured: tuple[str, ...]
    test: str
    verdict: str  # "agrees", "partly agrees", "disagrees", "not measured"
    differs: tuple[str, ...] = ()  # what fails the test, in words


def _r(stats: Mapping[str, float] | None, key: str, spec: str = ".3f") -> str:
    return "-" if not stats else format(stats[key], spec)


def findings(m: Mapping[str, Any]) -> list[Finding]:
    """The six findings of docs/MODEL.md with verdicts from the measured numbers ``m``."""
    g = m["groups"]
    one, multi = g.get("n1"), g.get("n_gt1")
    out = []

    # 1. 1-step running between ~1.2 and 1.6 m/s over a large range of l_p; 1-step only at
    #    lower l_p and lower apex height.
    band = m["n1_speed_band"]
    if one:
        wide = band["count"] > 0 and band["lp_mean"]["max"] - band["lp_mean"]["min"] >= 0.05
        lower = bool(multi) and one["lp_mean"]["max"] < multi["lp_mean"]["max"] and \
            one["ya_mean"]["max"] < multi["ya_mean"]["max"]
        # "only at lower l_p": the bulk of the 1-step gaits, not just their upper end
        lower_median = bool(multi) and \
            one["lp_mean"]["median"] < multi["lp_mean"]["median"] - 0.01
        multi_lp = multi["lp_mean"] if multi else None
        multi_ya = multi["ya_mean"] if multi else None
        verdict = "agrees" if wide and lower and lower_median else \
            "partly agrees" if wide or lower else "disagrees"
        measured = (
            f"{one['count']} 1-step running gaits (hopping in place left out); Vx_bar from "
            f"{_r(one['vx_mean'], 'min', '.2g')} to "
            f"{_r(one['vx_mean'], 'max', '.2f')} m/s (5-95 %: {_r(one['vx_mean'], 'p5', '.2f')}"
            f"-{_r(one['vx_mean'], 'p95', '.2f')} m/s).",
            f"{band['count']} of them run at 1.2-1.6 m/s, with l_p_bar from "
            f"{_r(band['lp_mean'], 'min')} to {_r(band['lp_mean'], 'max')} m; the other "
            f"{one['count'] - band['count']} run slower or faster (the paper does not say "
            "1-step gaits exist only in that band).",
            f"l_p_bar: 1-step up to {_r(one['lp_mean'], 'max')} m (median "
            f"{_r(one['lp_mean'], 'median')}), n > 1 up to {_r(multi_lp, 'max')} m (median "
            f"{_r(multi_lp, 'median')}); y_a_bar: 1-step up to {_r(one['ya_mean'], 'max')} m, "
            f"n > 1 up to {_r(multi_ya, 'max')} m.",
        )
        differs = []
        if not wide:
            differs.append("the 1-step gaits at 1.2-1.6 m/s do not span 0.05 m of l_p_bar")
        if not lower:
            differs.append("the 1-step gaits reach as high an l_p_bar or y_a_bar as the n > 1 "
                           "gaits")
        if lower and not lower_median:
            differs.append(
                "only the upper end of the 1-step gaits is lower: over most of the l_p_bar "
                f"range 1-step and n > 1 gaits coexist (medians {one['lp_mean']['median']:.3f} "
                f"and {multi_lp['median']:.3f} m), so 1-step gaits are not confined to the "
                "lower pendulum lengths")
    else:
        verdict, measured, differs = "disagrees", ("no 1-step gait found",), []
    out.append(Finding(
        "1-step gaits: speed range, pendulum lengths, apex heights (Figs. 6, 7)",
        "1-step periodic running between about 1.2 and 1.6 m/s over a large range of pendulum "
        "lengths; 1-step gaits only at lower mean l_p and lower apex height.",
        measured,
        "agrees if 1-step gaits at 1.2-1.6 m/s span >= 0.05 m of l_p_bar, the 1-step gaits' "
        "largest l_p_bar and y_a_bar are below those of n > 1 and their median l_p_bar is "
        "more than 0.01 m below that of n > 1; partly if only some of this holds.",
        verdict, tuple(differs)))

    # 2. Apex height rises roughly linearly with mean pendulum length.
    fit = m.get("ya_lp_fit")
    if fit:
        verdict = "agrees" if fit["slope"] > 0 and fit["r2"] >= 0.9 else "disagrees"
        measured = (f"over all {g['all']['count']} periodic running gaits: y_a_bar = "
                    f"{fit['intercept']:.4f} m + {fit['slope']:.4f} l_p_bar, R^2 = "
                    f"{fit['r2']:.4f}, largest residual {1000 * fit['max_abs_residual']:.1f} mm.",)
    else:
        verdict, measured = "not measured", ("fewer than 3 periodic gaits",)
    out.append(Finding("Apex height against pendulum length (Fig. 7)",
                       "Apex height rises roughly linearly with mean pendulum length.",
                       measured, "agrees if a straight-line fit has positive slope and "
                       "R^2 >= 0.9.", verdict))

    # 3. Shorter pendulums give higher energy and faster, lower gaits.
    def corr_line(name: str, grp: Mapping[str, Any] | None) -> str:
        if not grp:
            return f"{name}: none"
        c = {k: grp[k] for k in ("corr_energy_lp", "corr_vx_lp", "corr_ya_lp")}
        text = ", ".join(f"{k.split('_')[1]}: {'-' if v is None else format(v, '+.2f')}"
                         for k, v in c.items())
        return f"{name} ({grp['count']}): Pearson correlation with l_p_bar of {text}"
    verdicts = []
    differs = []
    for label, grp in (("the 1-step gaits", one), ("all running gaits", g.get("all"))):
        if grp and None not in (grp["corr_energy_lp"], grp["corr_vx_lp"], grp["corr_ya_lp"]):
            checks = (grp["corr_energy_lp"] < -0.3, grp["corr_vx_lp"] < -0.3,
                      grp["corr_ya_lp"] > 0.3)
            verdicts.append(checks)
            names = ("energy falls", "speed falls", "apex height rises")
            failed = [n for n, ok in zip(names, checks, strict=True) if not ok]
            if failed:
                differs.append(
                    f"for {label}, the trend '{' and '.join(failed)} with l_p' is weak "
                    f"or absent (corr(E, l_p) = {grp['corr_energy_lp']:+.2f}, corr(Vx, l_p) = "
                    f"{grp['corr_vx_lp']:+.2f})" + _multi_trend(multi))
    if verdicts:
        verdict = "agrees" if all(all(v) for v in verdicts) else \
            "partly agrees" if any(any(v) for v in verdicts) else "disagrees"
    else:
        verdict = "not measured"
    out.append(Finding(
        "Energy, speed and apex height against pendulum length (Figs. 6-8)",
        "Shorter pendulums give higher energy and faster, lower gaits (especially 1-step).",
        (corr_line("1-step gaits", one), corr_line("all running gaits", g.get("all")),
         f"E: 1-step {_r(one and one['energy'], 'min', '.0f')}-"
         f"{_r(one and one['energy'], 'max', '.0f')} J, all "
         f"{_r(g.get('all') and g['all']['energy'], 'min', '.0f')}-"
         f"{_r(g.get('all') and g['all']['energy'], 'max', '.0f')} J."),
        "agrees if, for the 1-step gaits and for all running gaits, corr(E, l_p) < -0.3, "
        "corr(Vx, l_p) < -0.3 and corr(y_a, l_p) > 0.3; partly if only some hold.",
        verdict, tuple(differs)))

    # 4. No 2-step gait; for n > 2 corr(Vx, l_p) close to -1.
    periods = m["sweep"]["running_periods"]
    n2 = periods.get(2, periods.get("2", 0))
    c = m["corr_n_gt2"]
    if c["count"]:
        near = c["stats"]["median"] < -0.9 and c["below_minus_0.9"] >= 0.9 * c["count"]
        verdict = "agrees" if n2 == 0 and near else "partly agrees" if n2 == 0 or near \
            else "disagrees"
        measured = (f"{n2} 2-step gaits.",
                    f"{c['count']} gaits with n > 2: corr(Vx, l_p) from {c['stats']['min']:.3f}"
                    f" to {c['stats']['max']:.3f}, median {c['stats']['median']:.3f}; "
                    f"{c['below_minus_0.9']} of {c['count']} below -0.9.")
    else:
        verdict = "partly agrees" if n2 == 0 else "disagrees"
        measured = (f"{n2} 2-step gaits; no gait with n > 2 to correlate.",)
    out.append(Finding("No 2-step gaits; corr(Vx, l_p) near -1 for n > 2 (Fig. 9)",
                       "No 2-step periodic gait was found; for n > 2 the correlation of Vx and "
                       "l_p is close to -1.", measured,
                       "agrees if there is no 2-step gait and, for n > 2, the median "
                       "correlation is below -0.9 with >= 90 % of gaits below -0.9.", verdict))

    # 5. Leg angle over a stride.
    s = m["stride"]
    if s["gaits"]:
        to = s["takeoff_percent"]
        ret = s["retraction_last_percent"]
        shape = s["peak_after_takeoff"] == s["gaits"] and s["with_retraction"] == s["gaits"]
        to_ok = to["min"] >= 31.0 - 2.0 and to["max"] <= 37.0 + 2.0
        ret_ok = ret is not None and 5.0 <= ret["median"] <= 15.0
        verdict = "agrees" if shape and to_ok and ret_ok else \
            "partly agrees" if shape or to_ok else "disagrees"
        fig3 = "; ".join(f"Vx {f['vx_mean']:.2f} m/s: TO {f['takeoff_percent']:.1f} %, "
                         f"retraction in the last {f['retraction_last_percent']:.1f} %"
                         for f in s["fig3"] if f["retraction_last_percent"] is not None)
        measured = (
            f"{s['gaits']} 1-step gaits with Vx_bar >= {s['min_speed']} m/s, re-run and sampled "
            f"every 1 ms: takeoff at {to['min']:.1f}-{to['max']:.1f} % of the stride "
            f"(median {to['median']:.1f} %).",
            f"the angle peaks after takeoff in {s['peak_after_takeoff']} of them (at "
            f"{_r(s['protraction_percent'], 'median', '.1f')} % median), then falls "
            f"(protraction); it turns to rising again before touchdown (retraction) in "
            f"{s['with_retraction']}, over the last "
            f"{_r(ret, 'min', '.1f')}-{_r(ret, 'max', '.1f')} % of the stride "
            f"(median {_r(ret, 'median', '.1f')} %).",
            f"Fig. 3 gaits: {fig3}." if fig3 else "Fig. 3: no gait",
        )
    else:
        verdict, measured = "not measured", ("no 1-step running gait to re-run",)
    out.append(Finding(
        "Leg angle over a stride (Fig. 3)",
        "The angle rises through stance and early flight, falls (protraction), and rises "
        "again in the last ~10 % before touchdown (swing-leg retraction); takeoff at 31-37 % of "
        "the stride.", measured,
        "agrees if every re-run gait peaks after takeoff and shows retraction, takeoff lies "
        "in 29-39 % (31-37 % +- 2) and the median retraction phase is 5-15 % of the stride.",
        verdict))

    # 6. Several patterns with different periods.
    periods = {int(k): v for k, v in m["sweep"]["running_periods"].items() if int(k) > 0}
    found = ", ".join(f"n = {k}: {v}" for k, v in periods.items()) or "none"
    verdict = "agrees" if 1 in periods and len(periods) >= 3 else \
        "partly agrees" if len(periods) >= 2 else "disagrees"
    out.append(Finding("Gaits with different periods (Fig. 5)",
                       "Several patterns with different periods, e.g. 1-step and 3-step.",
                       (f"periodic running gaits by period: {found}.",),
                       "agrees if 1-step gaits and at least two other periods are found.",
                       verdict))
    return out


def _multi_trend(multi: Mapping[str, Any] | None) -> str:
    c = multi and multi["corr_energy_lp"]
    if c is None or c < 0:
        return ""
    return (f"; for the n > 1 gaits alone, E rises with l_p (corr {c:+.2f}): the most energetic "
            "periodic gaits are multi-step gaits with long pendulums")


def reproduction_markdown(m: Mapping[str, Any], *, figures: str = "reproduction/figures",
                          timing: Mapping[str, Any] | None = None,
                          grid: str = "the committed grid `grids/paper.toml`") -> str:
    """REPRODUCTION.md from the measured numbers (``figures``: where the PNGs are; ``grid``:
    which grid file the sweep came from, as the page should name it)."""
    sw = m["sweep"]
    grid_name = grid
    grid = sw["grid"]
    axes = ", ".join(
        f"{a} {v['low']:g}-{v['high']:g}" if isinstance(v, Mapping) else
        f"{a} {{{', '.join(f'{x:g}' for x in v)}}}" for a, v in grid["axes"].items())
    sample = grid.get("sample")
    method = {"sobol": "scrambled Sobol", "random": "uniform random"}[sample["method"]] \
        if sample else ""
    how = (f"{sample['count']} points of a {method} sample (seed "
           f"{sample['seed']})" if sample else f"the full product, {grid['size']} points")
    run = sw["run"]
    lines = [
        "# Reproduction of the paper's findings",
        "",
        f"Generated by `slipmj reproduce` from {grid_name}; do not edit "
        "by hand (rerun the command). Paper: Mohammadi Nejad Rashty, Sharbafi & Seyfarth, *SLIP "
        "with swing leg augmentation as a model for running*; the findings are those listed at "
        "the end of docs/MODEL.md. The model is never tuned to match the paper: where the numbers "
        "differ, this page says so.",
        "",
        "## The search",
        "",
        f"- Grid: {how} of the box {axes} (speeds m/s, angles deg or rad, lengths m).",
        f"- Every point: K = {run['steps']} steps on the analytic engine (DOP853, rtol "
        f"{run['rtol']:g}, atol {run['atol']:g}); periodicity by Fig. 2 with N = "
        f"{run['max_period']}, m = {run['window'] or 2 * run['max_period']}, eps_v = "
        f"{run['eps_v']:g} m/s, eps_y = {run['eps_y']:g} m. Model (Table I): "
        + ", ".join(f"{k} {v:g}" for k, v in sw["model"].items()) + ".",
        f"- Outcomes of the {sw['points']} runs: "
        + ", ".join(f"{k} {v}" for k, v in sw["outcomes"].items()) + ".",
        "- Periodic gaits: " + ", ".join(f"n = {k}: {v}" for k, v in sw["periods"].items()
                                         if int(k) > 0) + ".",
        "- Gait kinds (`slipmj.analysis.gait_kind`): "
        + ", ".join(f"{k} {v}" for k, v in sw.get("kinds", {}).items())
        + " (hopping: in place, |Vx_bar| < eps_v; see Hopping in place below).",
        f"- slipmj {sw['slipmj_version']}, engine source hash `{sw.get('code')}` "
        "(`slipmj.sweep.runner.code_digest()`: if it differs from yours, rerun), sweep "
        f"fingerprint `{sw['fingerprint'][:16]}`.",
    ]
    if timing:
        lines.append(f"- Sweep time: {timing['seconds']:.0f} s on {timing['workers']} workers "
                     f"({timing['machine']}), {timing['points_per_second']:.0f} points/s.")
    lines += ["", "## Findings", ""]
    found = findings(m)
    lines.append("| # | finding | verdict |")
    lines.append("|---|---|---|")
    for i, f in enumerate(found, 1):
        lines.append(f"| {i} | {f.title} | **{f.verdict}** |")
    for i, f in enumerate(found, 1):
        lines += ["", f"### {i}. {f.title}: {f.verdict}", "", f"- Paper: {f.paper}"]
        lines += [f"- Measured: {x}" for x in f.measured]
        lines.append(f"- Test: {f.test}")
        lines += [f"- Where it differs: {x}." for x in f.differs]
    lines += _hopping_section(m)
    lines += ["", "## Beyond the six findings", ""]
    lines += _extra_notes(m)
    lines += ["", "## Figures", ""]
    for name, caption in (
        ("fig3_leg_angle", "Fig. 3, leg angle over a stride"),
        ("fig5_com_paths", "Fig. 5, CoM paths by period"),
        ("fig6_speed", "Fig. 6, Vx_bar against l_p_bar"),
        ("fig7_apex_height", "Fig. 7, y_a_bar against l_p_bar"),
        ("fig8_energy", "Fig. 8, E against l_p_bar"),
        ("fig9_correlation", "Fig. 9, corr(Vx, l_p) for n > 1"),
        ("appendix_a_recurrence", "Appendix A, the eq. 12 recurrence and the sqrt(3) bound"),
        *((("hopping_in_place", "hopping in place, the approach to the hop"),)
          if m.get("hopping", {}).get("count") else ()),
    ):
        lines.append(f"- {caption}: [{name}.png]({figures}/{name}.png) "
                     f"([PDF]({figures}/{name}.pdf))")
    lines += ["", "To reproduce (1-3 minutes on 2 cores, depending on other load):", "", "```bash",
              "slipmj reproduce", "```", ""]
    return "\n".join(lines)


def _extra_notes(m: Mapping[str, Any]) -> list[str]:
    notes = []
    alls = m["groups"].get("all")
    if alls:
        notes.append(
            f"- Apex heights: the paper's Section III gives 1-1.25 m; the running gaits found "
            f"here have y_a_bar {alls['ya_mean']['min']:.3f}-{alls['ya_mean']['max']:.3f} m, "
            "so the upper part of that range is not reached in this box.")
    a = m["appendix_a"]
    lim = a["limit_at"]
    if a["v1_over_v0_with_fixed_point_min"] is not None:
        lo, hi, count = a["ratios_tried"]
        notes.append(
            f"- Appendix A (eq. 12 with v0 = 1, v1/v0 = {lo:g}-{hi:g}, {count} values): a real "
            f"fixed point exists only for v1/v0 >= {a['v1_over_v0_with_fixed_point_min']:.2f} "
            "(below, the right-hand side eventually turns negative: the model falls); 400 "
            f"iterations reach it (to 1e-9) in {a['converged_in_400']} of those "
            f"{a['with_fixed_point']} cases"
            + (", including every v1 beyond sqrt(3) v0 tried. So the sqrt(3) condition is what "
               "the proof's root bracket (eq. 14-15) needs, not a limit of convergence of eq. 12."
               if a["converged_in_400"] == a["with_fixed_point"] else ".")
            + " The limit lies between v0 and v0 + delta, as the paper "
            "says, but that interval is wide: the limit is not close to v0 ("
            + ", ".join(f"v1 = {r} v0 -> {v:.3f} v0" for r, v in lim.items() if v is not None)
            + ").")
    return notes


def _hopping_section(m: Mapping[str, Any]) -> list[str]:
    """REPRODUCTION.md's section on the gaits that hop in place."""
    h = m.get("hopping")
    if not h or not h["count"]:
        return []
    sw = m["sweep"]
    periodic = sum(v for k, v in sw["periods"].items() if int(k) > 0)
    by_n = ", ".join(f"n = {k}: {v}" for k, v in h["periods"].items())
    ya, lp, dec, pl = h["ya_mean"], h["lp_mean"], h["decay_factor"], h["placement_ratio"]
    lines = [
        "", "## Hopping in place", "",
        f"- {h['count']} of the {periodic} periodic gaits hop in place: kind `hopping`, periodic "
        f"with |Vx_bar| < eps_v = {h['eps_v']:g} m/s ({by_n}; Vx_bar "
        f"{_r(h['vx_mean'], 'min', '.1e')}-{_r(h['vx_mean'], 'max', '.1e')} m/s). The Fig. 2 "
        "test counts apex speeds within eps_v as equal, so at its resolution these gaits do "
        "not move. They are not running: they are left out of the six findings and of Figs. 3 "
        "and 5-9 (which say how many they leave out); the sweep's Parquet marks every row's "
        "`kind`.",
        f"- Their orbit is the hop that the start's energy E allows, in closed form "
        "(`slipmj.analysis.hopping_orbit`): Vx = 0, both legs vertical and still, apex "
        "y_a = E / (M g), takeoff at y = l0 with vy_TO = sqrt(2 g (y_a - l0)), l_p = l_p0 "
        "sqrt(vy_TO / vy0) (eq. 5), stance (pi + 2 atan(g / (w vy_TO))) / w with w = "
        "sqrt(k / M), flight 2 vy_TO / g. The sweep's y_a_bar and l_p_bar agree with it to "
        f"{h['ya_minus_closed_form']:.1e} m and {h['lp_minus_closed_form']:.1e} m. Re-run for "
        f"{h['rerun_steps']} steps, they are "
        + ", ".join(f"{k} {v}" for k, v in h["rerun_kinds"].items())
        + f", apex speeds below {h['rerun_final_vx_max']:.1e} m/s, stance and flight within "
        f"{h['rerun_stance_minus_closed_form']:.1e} s and "
        f"{h['rerun_flight_minus_closed_form']:.1e} s of the closed form. Apex heights "
        f"{ya['min']:.4f}-{ya['max']:.4f} m, l_p {lp['min']:.3f}-{lp['max']:.3f} m.",
        "- Why the paper's rule admits it. With no forward speed and the landing leg vertical, "
        "stance is a vertical bounce; the leg takes off vertical at rest length, so eq. 4 makes "
        "it a pendulum at rest at the bottom of its swing (phi = 0, phi' = 0), and a pendulum "
        "at rest stays there whatever length eq. 5 gives it: the next foot lands vertically "
        "below the CoM again. Eq. 5 only rescales l_p from the vertical takeoff speed; nothing "
        "in the rule refers to forward speed, so it cannot tell a hop from a run, and every "
        "energy above M g l0 has this orbit.",
    ]
    if dec:
        corr = h["corr_decay_lp"]
        lines.append(
            f"- Is it stable? Along its forward-speed mode, yes, for these gaits: re-run from "
            f"the sweep start, the apex speed shrinks by a constant factor per step once it is "
            f"small (fit of ln Vx(i) over 1e-10 < Vx < 1e-3 m/s, {h['decay_measured']} of "
            f"{h['count']} gaits): {dec['min']:.3f}-{dec['max']:.3f}, median "
            f"{dec['median']:.3f}, the multiplier of that mode as the runs see it"
            + ("" if corr is None else f"; its correlation with l_p_bar is {corr:+.2f}")
            + ". Mechanism: a small forward speed v makes the leg that takes off swing "
            "(eq. 4: phi' is proportional to v), and the pendulum lands the next foot ahead of "
            "the CoM"
            + (f" {pl['min']:.2f}-{pl['max']:.2f} times (median {pl['median']:.2f}; per gait, "
               "the median over its steps at 1e-9 < Vx < 1e-4 m/s) as far as the neutral "
               "point v T_stance / 2 at which a stance leaves the speed unchanged"
               if pl else "")
            + ", so the stances brake: a Raibert hopper whose speed target is zero, since "
            "eq. 5 sets none"
            + (f". The further beyond the neutral point, the faster the decay (correlation of "
               f"the two {h['corr_decay_placement']:+.3f}), and the factor tends to 1 as the "
               "foot tends to the neutral point" if h.get("corr_decay_placement") is not None
               else "")
            + ". These are the gaits that reached the hop, so attracting ones by selection; "
            "the slow running gaits below suggest that where the factor reaches 1 the hop stops "
            "attracting and slow running takes over (a pitchfork in Vx), which the multipliers "
            "along the family of hops would show.")
    pu, bh = h.get("pushed"), m.get("backward_hops")
    if pu:
        lines.append(
            f"- The exact hop sits on the edge of the model's rules: started at its apex with "
            f"Vx = 0 (point {pu['point']}'s hop) it ends `{pu['exact_outcome']}` at once, since "
            f"Vx <= 0 at an apex ends a run (the `backward` outcome); pushed forward by "
            f"{pu['push']:g} m/s it is `{pu['pushed_kind']}`, the push dying out by "
            + ("-" if pu["pushed_decay"] is None else f"{pu['pushed_decay']:.4f}")
            + " a step"
            + ("" if pu["sweep_decay"] is None else
               f" (the sweep run's approach: {pu['sweep_decay']:.4f})")
            + f", to {pu['pushed_final_vx']:.1e} m/s after {h['rerun_steps']} steps. The "
            "sweep's hopping gaits keep a Vx of order 1e-14 m/s, above zero by rounding."
            + (f" {bh['count']} of the {bh['checked']} runs that ended `backward` after at "
               f"least m = {bh['min_steps']} steps had slowed to |Vx| < eps_v: hops that the "
               "backward rule ended when rounding or an overshoot took Vx to zero or below "
               f"(points {', '.join(str(x) for x in bh['points'])}"
               f"{', ...' if bh['count'] > len(bh['points']) else ''})." if bh and bh["count"]
               else "")
            + " So the apex return map is defined only on the Vx > 0 side of the hop: its "
            "Jacobian there needs one-sided differences in Vx, or the model's mirror symmetry "
            "(x -> -x), and a chart that is smooth at Vx = 0.")
    ex = h.get("examples") or []
    fl = h.get("floquet") or {}
    orbits = {o["point"]: o for o in fl.get("orbits", [])}
    if ex:
        push = fl.get("push")
        start = "" if push is None else f" from the hop pushed by {push:g} m/s"
        lines += ["", "| point | y_a (m) | l_p (m) | stance (s) | flight (s) | decay per step "
                  f"| find_periodic{start}: multipliers (largest first) |",
                  "|---|---|---|---|---|---|---|"]
        elsewhere, gaps = 0, []
        for e in ex:
            o = orbits.get(e["point"])
            if o is None:
                floq = "-"
            elif not o["converged"]:
                floq = f"not converged (residual {o['residual']:.1e})" \
                    if o["residual"] is not None else "not converged"
            else:
                floq = ", ".join(_complex_text(re, im) for re, im in o["multipliers"]) + \
                    f" (radius {o['spectral_radius']:.3f})"
                if not _is_the_hop(o, e, h):
                    elsewhere += 1
                    kind = "running" if abs(o["apex_vx"]) >= h["eps_v"] else "in place"
                    floq = (f"another orbit: {kind}, Vx {o['apex_vx']:.3f} m/s, y_a "
                            f"{o['apex_y']:.4f} m, {'stable' if o['stable'] else 'unstable'}; "
                            + floq)
                elif e["decay_factor"] is not None:
                    gaps.append(abs(o["multipliers"][0][0] - e["decay_factor"]))
            d = "-" if e["decay_factor"] is None else f"{e['decay_factor']:.4f}"
            lines.append(f"| {e['point']} | {e['apex_y']:.5f} | {e['lp']:.4f} | "
                         f"{e['stance']:.4f} | {e['flight']:.4f} | {d} | {floq} |")
        if gaps:
            lines += ["", f"Two independent measures of the forward-speed mode agree: where "
                      f"Newton converged on the hop ({len(gaps)} of {len(ex)} gaits), its "
                      "largest multiplier (finite differences of the apex map at the orbit) "
                      "is the decay factor the sweep run showed on its way in (a fit of "
                      f"ln Vx over many steps) within {max(gaps):.1e}.", ""]
        if elsewhere:
            lines += ["", f"For {elsewhere} of these gaits Newton (`find_periodic`) converged to "
                      "another 1-step orbit (its multipliers are that orbit's, not the "
                      "hop's).", ""]
        if not fl.get("available"):
            lines += ["", "Floquet multipliers: `slipmj.stability.find_periodic` is not part of "
                      "this slipmj yet; once it is, `slipmj reproduce` fills the last column "
                      "from the sweep's start of each gait."]
    s = m.get("slow_running")
    if s and s["count"]:
        hop = s["kinds"].get("hopping", 0)
        hv = s["hopping_vx_at_k"]
        sv = s["settling_vx"]
        lines.append(
            f"- Not every gait bound for the hop is counted: the {s['count']} running gaits "
            f"slower than {s['below']:g} m/s, re-run for {s['steps']} steps, end "
            + ", ".join(f"{k} {v}" for k, v in s["kinds"].items()) + "."
            + (f" The {hop} now hopping had Vx_bar {hv['min']:.2g}-{hv['max']:.2g} m/s at "
               f"K = {m['sweep']['run']['steps']}: still slowing down, by less than eps_v a "
               "step, which the Fig. 2 test accepts as periodic." if hop and hv else "")
            + (f" In all, {h['count'] + hop} of the sweep's periodic gaits hop in place "
               f"after {s['steps']} steps." if hop else "")
            + f" Of those still running, {s['running_settled']} have settled (apex speed "
            f"steady to eps_v over the last K steps)"
            + (f", the slowest at {s['slowest_settled']:.3f} m/s"
               if s["slowest_settled"] is not None else "")
            + (f"; {s['running_settling']} are still changing (now "
               f"{sv['min']:.3f}-{sv['max']:.3f} m/s)" if s["running_settling"] and sv else "")
            + ". A speed threshold above eps_v would therefore also catch real, slow running "
            "gaits: K-step runs cannot tell a gait that is still slowing down towards the hop "
            "from one settling at a few cm/s.")
    return lines


def _complex_text(re: float, im: float) -> str:
    return f"{re:.4f}" if abs(im) < 1e-12 else f"{re:.4f}{im:+.4f}i"
