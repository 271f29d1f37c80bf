"""Four swing-leg rules on the same body, matched in energy and speed, under the standard
perturbations (``slipmj compare`` writes COMPARISON.md from :func:`compare`).

Rules: the paper's pendulum with eq. 5 and without it (l_p constant: the paper's own
baseline, its claim), and as an extension the fixed angle of attack (Seyfarth et al. 2002) and
swing-leg retraction (Seyfarth, Geyer & Herr 2003).

**Matched orbits.** At each speed v of MATCHED_SPEEDS every rule is asked for 1-step periodic
orbits at the energy of an apex APEX_HEIGHT m high at v (E = M g y + M v^2 / 2) whose apex
speed is v within SPEED_MATCH (1 %): the rule's parameter is tuned to hit it, stable or not.
- fixed angle: the attack angle alpha; every root of y_1(alpha) - APEX_HEIGHT, the one-step
  apex map from the apex (APEX_HEIGHT, v), bracketed on ATTACK_GRID and refined (brentq);
- retraction: alpha_r tuned the same way at each retraction speed of OMEGA_GRID;
- pendulum with and without eq. 5: l_p0 tuned (brentq on the orbit's apex speed) for each
  vy_ref of VY_REF_GRID, the orbit found by Newton (``find_periodic``) from an apex at
  (APEX_HEIGHT, v) carrying the legs' state of a touchdown start's first apex (starts at every
  attack of PENDULUM_ATTACK); at each tuned l_p0 the seeded search ``search_orbits`` then lists
  every orbit its seeds reach at that energy, and each one at the target speed is matched.
Each orbit's Floquet multipliers come from the orbit search (its spectral radius; stable if
< 1). "No orbit" at a speed is said only when none, stable or unstable, was found; "unstable
only" is a different answer.

**Most robust setting.** Among a rule's stable matched orbits at a speed, the one with the
highest footfall survival over SELECT_HEIGHTS on SELECT_SEEDS selection seeds (seeds
SELECT_SEED0 on, disjoint from the measured seeds, so the choice does not favour them).

**Measures** (headline speeds HEADLINE_SPEEDS; every run starts on the orbit's apex, runs
``settle`` flat steps, then the perturbation, ``recover`` more steps; survived = completed all):
- footfalls: touchdown levels uniform in [-h, h] (``Terrain.random_footfalls``), the classic
  SLIP ground-height perturbation; survival over h with 95 % Wilson intervals, SEEDS seeds
  per point (analytic) and ``mujoco_seeds`` at three heights (MuJoCo), the same seeds for every
  rule and both engines; run on Dask (slipmj.sweep's cluster) so a cluster can take it;
- blocks (the riser terrain): blocks 0.5 m long at levels uniform in [-h, h]; its own measure,
  with trips (a foot meeting a riser) counted apart from falls;
- pushes: the largest change of forward speed at an apex survived, forward and backward (m/s);
- paired tests: the exact McNemar test for every pair of rules at every (speed, terrain, h),
  on the same seeds.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from slipmj import robustness as rb
from slipmj.params import GaitInit, ModelParams, ParameterError, RunSettings
from slipmj.starts import ApexStart
from slipmj.strategies import FixedAttack, Pendulum, Retraction
from slipmj.terrain import Terrain

RULES = ("pendulum", "pendulum-fixed-lp", "fixed-attack", "retraction")
LABELS = {"fixed-attack": "fixed angle of attack", "retraction": "swing-leg retraction",
          "pendulum": "pendulum with eq. 5", "pendulum-fixed-lp": "pendulum without eq. 5"}
HEADLINE_SPEEDS = (1.4, 5.0)  # m/s: a human running speed of the paper's range, and 5 m/s
MATCHED_SPEEDS = tuple(round(1.0 + 0.5 * k, 1) for k in range(11))  # 1 .. 6 m/s
APEX_HEIGHT = 1.0       # m: the matched energy is that of an apex this high at the speed
SPEED_MATCH = 0.01      # relative: an orbit's apex speed within 1 % of the target
ATTACK_GRID = tuple(np.round(np.arange(45.0, 89.51, 0.5), 2))   # deg (fixed angle, alpha_r)
OMEGA_GRID = (25.0, 50.0, 100.0, 200.0, 400.0)                 # deg/s, retraction speeds
VY_REF_GRID = (0.6, 0.8, 1.0)                                   # m/s, eq. 5's vy_ref
LP_GRID = tuple(np.round(np.arange(0.04, 0.601, 0.04), 3))      # m, l_p0
PENDULUM_ATTACK = (66.0, 72.0, 78.0, 84.0)  # deg: touchdown starts whose first apex lends its
#   legs' state (above 72 deg none reaches an apex at 4 m/s and faster, below 72 at 6 m/s)
PENDULUM_PHI0 = 0.3             # rad
SETTLE = 2
RECOVER = 30            # steps after the perturbation (>= m + N = 30); K = 32 in all
FOOTFALL_HEIGHTS = (0.01, 0.02, 0.04, 0.06, 0.08, 0.12, 0.16)  # m
BLOCK_HEIGHTS = (0.005, 0.01, 0.02, 0.03, 0.05)                # m
SEEDS = 200             # per point, analytic engine
MUJOCO_SEEDS = 100      # per point, MuJoCo
MUJOCO_POINTS = 3       # heights per speed in MuJoCo
SELECT_HEIGHTS = (0.02, 0.06)
SELECT_SEEDS = 40
SELECT_SEED0 = 100_000
ALPHA = 0.05            # significance level of the paired tests
SINGLE_LEVEL_STEP = 0.0025  # m, the failure anatomy's scan of one persistent ground change
SINGLE_LEVEL_MAX = 0.2      # m, and its end

Mapper = Callable[[Callable[[Any], Any], Iterable[Any]], list[Any]]


@dataclasses.dataclass(frozen=True)
class Size:
    """How much ``slipmj compare`` runs (``--quick`` gives a small configuration for CI)."""

    matched_speeds: tuple[float, ...] = MATCHED_SPEEDS
    headline_speeds: tuple[float, ...] = HEADLINE_SPEEDS
    seeds: int = SEEDS
    mujoco_seeds: int = MUJOCO_SEEDS
    footfall_heights: tuple[float, ...] = FOOTFALL_HEIGHTS
    block_heights: tuple[float, ...] = BLOCK_HEIGHTS
    select_seeds: int = SELECT_SEEDS

    def __post_init__(self) -> None:
        for name in ("matched_speeds", "headline_speeds"):
            for v in getattr(self, name):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                        not math.isfinite(v) or not 0.5 <= v <= 10.0:
                    raise ParameterError(f"{name} must be speeds in [0.5, 10] m/s, got {v!r}")
        for name in ("seeds", "mujoco_seeds", "select_seeds"):
            value = getattr(self, name)
            low = 0 if name == "mujoco_seeds" else 1
            if isinstance(value, bool) or not isinstance(value, int) or \
                    not low <= value <= 100_000:
                raise ParameterError(f"{name} must be an integer in [{low}, 100000], got "
                                     f"{value!r}")
        rb.check_heights(self.footfall_heights)
        rb.check_heights(self.block_heights)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


QUICK = Size(matched_speeds=(1.5, 5.0), headline_speeds=(5.0,), seeds=20, mujoco_seeds=2,
             footfall_heights=(0.02, 0.08), block_heights=(0.01,), select_seeds=5)


def matched_energy(speed: float, params: ModelParams) -> float:
    """E of an apex APEX_HEIGHT m high at ``speed``, J."""
    return params.mass * (params.gravity * APEX_HEIGHT + 0.5 * speed * speed)


# ---- matched orbits --------------------------------------------------------------------------

def _orbit_record(rule: str, speed: float, strategy: Any, start: Any, parameter: dict[str, Any],
                  params: ModelParams) -> dict[str, Any] | None:
    """The 1-step orbit near ``start`` under ``strategy`` (find_periodic) as a record, if it
    converged at the target speed (within SPEED_MATCH)."""
    from slipmj.stability import find_periodic

    return _record_of(rule, speed, strategy, parameter,
                      find_periodic(start, strategy, n=1, params=params, settle=0))


def _record_of(rule: str, speed: float, strategy: Any, parameter: dict[str, Any],
               orbit: Any) -> dict[str, Any] | None:
    """``orbit`` as a matched-orbit record; None unless it is a converged 1-step orbit at the
    target speed (within SPEED_MATCH)."""
    if not orbit.converged or orbit.n != 1 or orbit.state is None or \
            abs(orbit.apex_vx - speed) > SPEED_MATCH * speed:
        return None
    return {"rule": rule, "speed": speed, "parameter": parameter,
            "strategy": strategy.to_dict(), "apex_y": orbit.apex_y, "apex_vx": orbit.apex_vx,
            "energy": orbit.energy, "spectral_radius": orbit.spectral_radius,
            "stable": bool(orbit.stable), "state": orbit.state.to_dict(),
            "_orbit": orbit}


def _roots(f: Callable[[float], float | None], grid: Sequence[float]) -> list[float]:
    """Every sign change of f between neighbours on grid (both ends defined), refined."""
    from scipy.optimize import brentq

    values = [f(float(x)) for x in grid]
    roots = []
    for (a, fa), (b, fb) in itertools.pairwise(zip(grid, values, strict=True)):
        if fa is None or fb is None or fa * fb > 0.0 or fa == fb:
            continue
        try:
            roots.append(brentq(lambda x: f(x) if f(x) is not None else math.nan,
                                float(a), float(b), xtol=1e-10))
        except ValueError:  # NaN inside the bracket: the map is undefined there
            continue
    return roots


def _one_d_orbits(rule: str, speed: float, params: ModelParams,
                  settings: RunSettings) -> list[dict[str, Any]]:
    from slipmj.analytic import apex_map

    start = ApexStart(height=APEX_HEIGHT, speed=speed)
    families = [(lambda a: FixedAttack(attack_deg=a), {})] if rule == "fixed-attack" else \
        [(lambda a, w=w: Retraction(alpha_r_deg=a, omega_deg_s=w), {"omega_deg_s": w})
         for w in OMEGA_GRID]
    name = "attack_deg" if rule == "fixed-attack" else "alpha_r_deg"
    out = []
    for make, fixed in families:
        def lift(a: float, make=make) -> float | None:
            outcome, state = apex_map(start, make(a), n=1, params=params, settings=settings)
            return state.y - APEX_HEIGHT if outcome == "completed" else None

        for a in _roots(lift, ATTACK_GRID):
            rec = _orbit_record(rule, speed, make(a), start, {**fixed, name: a}, params)
            if rec is not None:
                out.append(rec)
    return out


def _pendulum_orbits(rule: str, speed: float, params: ModelParams,
                     settings: RunSettings) -> list[dict[str, Any]]:
    """l_p0 tuned so that the orbit at the matched energy runs at ``speed`` (module doc)."""
    from scipy.optimize import brentq

    from slipmj.stability import find_periodic, first_apex, search_orbits

    adapt = rule == "pendulum"
    out: list[dict[str, Any]] = []
    for vy_ref, attack in itertools.product(VY_REF_GRID, PENDULUM_ATTACK):
        def start_for(lp0: float, vy_ref=vy_ref, attack=attack):
            init = GaitInit(speed=speed, vy0=vy_ref, attack_deg=attack, phi0=PENDULUM_PHI0,
                            lp0=lp0)
            strategy = Pendulum(adapt=adapt, lp0=lp0, vy_ref=vy_ref if adapt else None)
            strategy = strategy.resolved(init)
            from slipmj.analytic import apex_map

            apex = first_apex(init, strategy, params=params, apex_map=apex_map, settle=1)
            if apex is None:
                return None, strategy
            return dataclasses.replace(apex, x=0.0, y=APEX_HEIGHT, vx=speed, vy=0.0,
                                       lp=lp0), strategy

        def excess(lp0: float) -> float | None:
            st, strategy = start_for(lp0)
            if st is None:
                return None
            orbit = find_periodic(st, strategy, n=1, params=params, settle=0)
            if not orbit.converged or orbit.n != 1:
                return None
            return orbit.apex_vx - speed

        values = [excess(float(lp)) for lp in LP_GRID]
        for (a, fa), (b, fb) in itertools.pairwise(zip(LP_GRID, values, strict=True)):
            if fa is None or fb is None or fa * fb > 0.0:
                continue
            try:
                lp = brentq(lambda x: excess(x) if excess(x) is not None else math.nan,
                            float(a), float(b), xtol=1e-8)
            except ValueError:
                continue
            st, strategy = start_for(lp)
            if st is None:
                continue
            # every orbit the seeded search finds at this l_p0 and energy, not only the one
            # Newton from this start reaches; those at the target speed are matched
            parameter = {"lp0": lp, "vy_ref": vy_ref if adapt else None,
                         "start_attack_deg": attack}
            for orbit in search_orbits(st, strategy, n=1, params=params, settle=0).orbits:
                rec = _record_of(rule, speed, strategy, parameter, orbit)
                if rec is not None:
                    out.append(rec)
    return out


def _same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """The same orbit. 1-D rules: strategy parameters within 1e-6 and apex height within 1e-6 m.
    Pendulum rules: the apex state within 1e-6 (height, speed, both legs' angles and rates, l_p
    on the orbit): eq. 5 depends on l_p0 and vy_ref only through l_p0 / sqrt(vy_ref), so
    several (l_p0, vy_ref) of the grids are one control law and one orbit."""
    if a["rule"].startswith("pendulum"):
        sa, sb = a["state"], b["state"]
        values = [(sa[k], sb[k]) for k in ("y", "vx", "lp")]
        values += list(zip(sa["phi"] + sa["phidot"], sb["phi"] + sb["phidot"], strict=True))
        return all(abs(x - y) <= 1e-6 for x, y in values)
    sa, sb = a["strategy"], b["strategy"]
    if sa.keys() != sb.keys() or abs(a["apex_y"] - b["apex_y"]) > 1e-6:
        return False
    for k in sa:
        x, y = sa[k], sb[k]
        if isinstance(x, float) and isinstance(y, float):
            if abs(x - y) > 1e-6:
                return False
        elif x != y:
            return False
    return True


def pendulum_starts(rule: str, speed: float, params: ModelParams | None = None) -> dict[str, int]:
    """How many of the pendulum search's starts (vy_ref x start attack x l_p0) reach the first
    apex that lends its legs' state: where none does, nothing was searched at that speed."""
    from slipmj.analytic import apex_map
    from slipmj.stability import first_apex

    params = params or ModelParams()
    adapt = rule == "pendulum"
    total = reached = 0
    for vy_ref, attack, lp0 in itertools.product(VY_REF_GRID, PENDULUM_ATTACK, LP_GRID):
        init = GaitInit(speed=speed, vy0=vy_ref, attack_deg=attack, phi0=PENDULUM_PHI0,
                        lp0=float(lp0))
        strategy = Pendulum(adapt=adapt, lp0=float(lp0),
                            vy_ref=vy_ref if adapt else None).resolved(init)
        total += 1
        reached += first_apex(init, strategy, params=params, apex_map=apex_map,
                              settle=1) is not None
    return {"starts": total, "reached_apex": reached}


def _dedupe(orbits: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per orbit (found from several starts)."""
    kept: list[dict[str, Any]] = []
    for o in orbits:
        if not any(_same(o, k) for k in kept):
            kept.append(o)
    return kept


def matched_orbits(rule: str, speed: float, *, params: ModelParams | None = None,
                   settings: RunSettings | None = None) -> list[dict[str, Any]]:
    """Every 1-step orbit of ``rule`` found at ``speed``'s matched energy and speed (module
    doc), stable or not; each a record with its parameter, apex, energy and spectral radius."""
    params = params or ModelParams()
    settings = settings or RunSettings()
    if rule not in RULES:
        raise ParameterError(f"rule must be one of {', '.join(RULES)}, got {rule!r}")
    find = _one_d_orbits if rule in ("fixed-attack", "retraction") else _pendulum_orbits
    return _dedupe(find(rule, speed, params, settings))


# ---- measuring runs --------------------------------------------------------------------------

def setup_of(orbit: dict[str, Any], engine: str = "analytic",
             params: ModelParams | None = None) -> rb.Setup:
    """A robustness Setup that starts on the orbit's apex (orbit_steps 0)."""
    o = orbit["_orbit"]
    strategy = _strategy_from(orbit)
    return rb.Setup(start=o.state, strategy=strategy, engine=engine,
                    params=params or ModelParams(), settle=SETTLE, recover=RECOVER,
                    orbit_steps=0)


def _strategy_from(orbit: dict[str, Any]) -> Any:
    s = dict(orbit["strategy"])
    name = s.pop("name")
    return {"fixed-attack": FixedAttack, "fixed_attack": FixedAttack,
            "retraction": Retraction, "pendulum": Pendulum}[name](**s)


def _jobs(setup: rb.Setup, kind: str, heights: Sequence[float], seeds: Iterable[int],
          edge_x: float | None) -> list[tuple]:
    return [(setup, kind, h, s, edge_x) for h in heights for s in seeds]


def _survived(outcomes: Sequence[str]) -> list[bool]:
    return [o == "completed" for o in outcomes]


def _record(speed: float, rule: str, terrain: str, h: float, engine: str,
            outcomes: Sequence[str]) -> dict[str, Any]:
    ok = _survived(outcomes)
    counts: dict[str, int] = {}
    for o in outcomes:
        counts[o] = counts.get(o, 0) + 1
    lo, hi = rb.wilson_interval(sum(ok), len(ok))
    return {"speed": speed, "rule": rule, "terrain": terrain, "h": h, "engine": engine,
            "seeds": len(ok), "survived": sum(ok), "ci95": [lo, hi],
            "outcomes": dict(sorted(counts.items())), "per_seed": [int(x) for x in ok]}


def anatomy_height(records: list[dict[str, Any]]) -> float:
    """Where a rule's failures are looked at: the lowest footfall h at which fewer than half
    of its runs survive (the highest h measured if none)."""
    failing = [r["h"] for r in records if r["survived"] < r["seeds"] / 2]
    return min(failing) if failing else max(r["h"] for r in records)


def failure_anatomy(setup: rb.Setup, h: float, seeds: Iterable[int]) -> dict[str, Any]:
    """How the runs on footfall terrain at ``h`` end (analytic engine, the measured seeds): per
    outcome the count, the median number of steps completed, and the last takeoff's
    vertical speed and pendulum length relative to the orbit's (l_p: pendulum rules
    only); and the largest single persistent ground change survived, down and up (one footfall
    level for every touchdown after the settling steps, scanned in SINGLE_LEVEL_STEP m), which
    tells a run ended by accumulated perturbations from one ended by a single footfall."""
    flat = setup.run()
    orbit_vy, orbit_lp = flat.steps[0].to_vy, flat.steps[0].lp
    ends: dict[str, list[tuple[float, float, float]]] = {}
    for seed in seeds:
        r = setup.run(rb.footfall_terrain(setup, h, seed))
        done = [st for st in r.steps if st.to_vy is not None]
        last = done[-1] if done else None
        vy = math.nan if last is None else last.to_vy / orbit_vy
        lp = math.nan if last is None or last.lp is None or orbit_lp is None else \
            last.lp / orbit_lp
        ends.setdefault(r.outcome, []).append((r.n_steps, vy, lp))

    def median(values) -> float | None:
        values = [v for v in values if math.isfinite(v)]
        return float(np.median(values)) if values else None

    outcomes = {name: {"count": len(v), "median_steps": median(x[0] for x in v),
                       "last_takeoff_vy_rel": median(x[1] for x in v),
                       "last_takeoff_lp_rel": median(x[2] for x in v)}
                for name, v in sorted(ends.items())}

    def single(sign: float) -> float:
        survived = 0.0
        for k in range(1, round(SINGLE_LEVEL_MAX / SINGLE_LEVEL_STEP) + 1):
            dh = k * SINGLE_LEVEL_STEP
            levels = [0.0] * setup.settle + [sign * dh]
            if setup.run(Terrain.footfalls(levels)).outcome != "completed":
                break
            survived = dh
        return survived

    return {"h": h, "seeds": sum(len(v) for v in ends.values()), "orbit_vy_to": orbit_vy,
            "orbit_lp": orbit_lp, "outcomes": outcomes,
            "single_level_down": single(-1.0), "single_level_up": single(1.0),
            "single_level_step": SINGLE_LEVEL_STEP, "single_level_max": SINGLE_LEVEL_MAX}


def _select(orbits: list[dict[str, Any]], mapper: Mapper, size: Size) -> dict[str, Any] | None:
    """The stable orbit with the highest footfall survival on the selection seeds."""
    stable = [o for o in orbits if o["stable"]]
    if not stable:
        return None
    if len(stable) == 1:
        stable[0]["selection_survival"] = None
        return stable[0]
    seeds = range(SELECT_SEED0, SELECT_SEED0 + size.select_seeds)
    jobs, owners = [], []
    for k, o in enumerate(stable):
        js = _jobs(setup_of(o), "footfalls", SELECT_HEIGHTS, seeds, None)
        jobs += js
        owners += [k] * len(js)
    outcomes = mapper(rb.perturbed_run, jobs)
    score = [0] * len(stable)
    for k, out in zip(owners, outcomes, strict=True):
        score[k] += out == "completed"
    for k, o in enumerate(stable):
        o["selection_survival"] = score[k] / (len(SELECT_HEIGHTS) * size.select_seeds)
    return max(stable, key=lambda o: (o["selection_survival"], -o["spectral_radius"]))


def _mujoco_heights(records: list[dict[str, Any]], heights: Sequence[float]) -> list[float]:
    """Three heights per speed where the analytic footfall survival, pooled over the rules,
    is nearest 75 %, 50 % and 25 % (distinct; fewer if there are fewer heights)."""
    pooled = []
    for h in heights:
        rs = [r for r in records if r["h"] == h]
        pooled.append(sum(r["survived"] for r in rs) / max(1, sum(r["seeds"] for r in rs)))
    chosen: list[float] = []
    for target in (0.75, 0.5, 0.25):
        order = sorted(range(len(heights)), key=lambda j: abs(pooled[j] - target))
        for j in order:
            if heights[j] not in chosen:
                chosen.append(heights[j])
                break
        if len(chosen) == min(MUJOCO_POINTS, len(heights)):
            break
    return sorted(chosen)


def paired_tests(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The exact McNemar test for every pair of rules on the same seeds, per (speed, terrain,
    h, engine)."""
    out = []
    keyf = lambda r: (r["speed"], r["terrain"], r["h"], r["engine"])  # noqa: E731
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(keyf(r), []).append(r)
    for key, rs in sorted(groups.items()):
        for a, b in itertools.combinations(sorted(rs, key=lambda r: RULES.index(r["rule"])), 2):
            if len(a["per_seed"]) != len(b["per_seed"]):
                continue
            t = rb.mcnemar_exact([bool(x) for x in a["per_seed"]],
                                 [bool(x) for x in b["per_seed"]])
            out.append({"speed": key[0], "terrain": key[1], "h": key[2], "engine": key[3],
                        "first": a["rule"], "second": b["rule"], "seeds": a["seeds"],
                        "first_survived": a["survived"], "second_survived": b["survived"],
                        **t, "significant": t["p_value"] < ALPHA})
    return out


def compare(*, size: Size = Size(), mujoco: bool = True, workers: int | None = 2,
            scheduler: str | None = None, params: ModelParams | None = None,
            log: Callable[[str], None] = print, mapper: Mapper | None = None) -> dict[str, Any]:
    """Everything COMPARISON.md reports (module doc), as JSON-ready numbers. The runs go to
    ``workers`` local processes (None: one per core), to the Dask cluster at ``scheduler``, or
    through ``mapper`` (e.g. ``lambda f, xs: list(map(f, xs))``) where one is given."""
    import contextlib

    from slipmj.sweep.executors import LocalWorkers
    from slipmj.sweep.runner import check_cluster_options, dask_client

    params = params or ModelParams()
    settings = RunSettings()
    t0 = time.perf_counter()
    load0 = _load()
    out: dict[str, Any] = {"rules": list(RULES), "labels": LABELS, "size": size.to_dict(),
                           "apex_height": APEX_HEIGHT, "speed_match": SPEED_MATCH,
                           "settle": SETTLE, "recover": RECOVER,
                           "grids": {"attack_deg": list(ATTACK_GRID),
                                     "omega_deg_s": list(OMEGA_GRID),
                                     "vy_ref": list(VY_REF_GRID), "lp0": list(LP_GRID),
                                     "pendulum_attack_deg": list(PENDULUM_ATTACK)},
                           "interval": "Wilson score, 95 %", "paired_test": "exact McNemar",
                           "matched": [], "cases": [], "survival": [], "pushes": []}
    if mapper is None and scheduler is None:  # local worker processes, one pool per map
        check_cluster_options(scheduler=None, workers=workers)
        mapper = LocalWorkers(workers).map
    cluster = contextlib.nullcontext() if mapper is not None else \
        dask_client(scheduler=scheduler, workers=workers)
    with cluster as client:
        if mapper is None:
            def mapper(f, items):
                items = list(items)
                return client.gather(client.map(f, items, pure=False)) if items else []

        # matched orbits at every speed; the most robust stable one per rule
        chosen: dict[tuple[float, str], dict[str, Any]] = {}
        speeds = sorted(set(size.matched_speeds) | set(size.headline_speeds))
        for speed in speeds:
            for rule in RULES:
                t = time.perf_counter()
                orbits = matched_orbits(rule, speed, params=params, settings=settings)
                best = _select(orbits, mapper, size)
                log(f"{speed:g} m/s, {LABELS[rule]}: {len(orbits)} matched orbit(s), "
                    f"{sum(o['stable'] for o in orbits)} stable "
                    f"({time.perf_counter() - t:.0f} s)")
                out["matched"].append({
                    "speed": speed, "rule": rule, "energy": matched_energy(speed, params),
                    "orbits": [_public(o) for o in orbits],
                    "most_robust": None if best is None else _public(best),
                    **({"search_starts": pendulum_starts(rule, speed, params)}
                       if rule.startswith("pendulum") else {})})
                if best is not None:
                    chosen[(speed, rule)] = best
        out["matched_seconds"] = time.perf_counter() - t0

        # the headline measures on the analytic engine
        t1 = time.perf_counter()
        seeds = range(size.seeds)
        for speed in size.headline_speeds:
            for rule in RULES:
                best = chosen.get((speed, rule))
                if best is None:
                    continue
                setup = setup_of(best, params=params)
                edge = rb.flat_gait(setup).edge_x
                case = {"speed": speed, "rule": rule, "orbit": _public(best), "edge_x": edge}
                for kind, heights in (("footfalls", size.footfall_heights),
                                      ("blocks", size.block_heights)):
                    outcomes = mapper(rb.perturbed_run, _jobs(setup, kind, heights, seeds, edge))
                    for j, h in enumerate(heights):
                        part = outcomes[j * size.seeds:(j + 1) * size.seeds]
                        out["survival"].append(_record(speed, rule, kind, h, "analytic", part))
                for d in ("forward", "backward"):
                    p = rb.largest_push(setup, d)
                    out["pushes"].append({"speed": speed, "rule": rule, "engine": "analytic",
                                          **p.to_dict()})
                case["anatomy"] = failure_anatomy(setup, anatomy_height(
                    [r for r in out["survival"] if r["speed"] == speed and r["rule"] == rule
                     and r["terrain"] == "footfalls"]), seeds)
                out["cases"].append(case)
                log(f"{speed:g} m/s, {LABELS[rule]}: analytic measures done")
        out["analytic_seconds"] = time.perf_counter() - t0

        # MuJoCo: footfalls at three heights per speed, the first mujoco_seeds seeds
        if mujoco and size.mujoco_seeds > 0:
            t2 = time.perf_counter()
            mseeds = range(size.mujoco_seeds)
            for speed in size.headline_speeds:
                recs = [r for r in out["survival"] if r["speed"] == speed and
                        r["terrain"] == "footfalls" and r["engine"] == "analytic"]
                heights = _mujoco_heights(recs, size.footfall_heights)
                jobs, keys = [], []
                for rule in RULES:
                    best = chosen.get((speed, rule))
                    if best is None:
                        continue
                    setup = setup_of(best, engine="mujoco", params=params)
                    for h in heights:
                        jobs += _jobs(setup, "footfalls", (h,), mseeds, None)
                        keys.append((rule, h))
                log(f"{speed:g} m/s: {len(jobs)} MuJoCo runs")
                outcomes = mapper(rb.perturbed_run, jobs)
                n = size.mujoco_seeds
                for k, (rule, h) in enumerate(keys):
                    part = outcomes[k * n:(k + 1) * n]
                    out["survival"].append(_record(speed, rule, "footfalls", h, "mujoco", part))
                    ana = next(r for r in out["survival"] if r["speed"] == speed and
                               r["rule"] == rule and r["terrain"] == "footfalls" and
                               r["h"] == h and r["engine"] == "analytic")
                    same = ana["per_seed"][:n]
                    out["survival"].append({**_record(speed, rule, "footfalls", h,
                                                      "analytic-same-seeds",
                                                      ["completed" if x else "failed"
                                                       for x in same]),
                                            "outcomes": None})
            out["flat_offsets"] = []
            for (speed, rule), best in sorted(chosen.items()):
                if speed not in size.headline_speeds:
                    continue
                offset = flat_offset(best, params)
                out["flat_offsets"].append({"speed": speed, "rule": rule, **offset})
                shifted = from_mujoco_apex(best, offset, params)
                for m in [r for r in out["survival"] if r["engine"] == "mujoco" and
                          r["speed"] == speed and r["rule"] == rule]:
                    part = mapper(rb.perturbed_run, _jobs(shifted, "footfalls", (m["h"],),
                                                          mseeds, None))
                    out["survival"].append(_record(speed, rule, "footfalls", m["h"],
                                                   "analytic-from-mujoco-apex", part))
            out["mujoco_seconds"] = time.perf_counter() - t2
    out["paired"] = paired_tests([r for r in out["survival"]
                                  if r["engine"] in ("analytic", "mujoco")])
    out["agreement"] = engine_agreement(out["survival"])
    out["seconds"] = time.perf_counter() - t0
    out["measure_seconds"] = time.perf_counter() - t1
    out["load"] = f"1-minute load average {load0} at the start, {_load()} at the end"
    return out


def _load() -> str:
    import os

    try:
        return f"{os.getloadavg()[0]:.1f}"
    except OSError:
        return "unknown"


def engine_agreement(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per MuJoCo point: its interval beside the analytic engine's on the same seeds, whether
    they overlap, and the seeds on which the two engines disagree."""
    out = []
    for m in (r for r in records if r["engine"] == "mujoco"):
        a = next((r for r in records if r["engine"] == "analytic-same-seeds" and
                  all(r[k] == m[k] for k in ("speed", "rule", "terrain", "h"))), None)
        if a is None:
            continue
        both = list(zip(a["per_seed"], m["per_seed"], strict=True))
        out.append({k: m[k] for k in ("speed", "rule", "terrain", "h", "seeds")} | {
            "analytic_survived": a["survived"], "mujoco_survived": m["survived"],
            "analytic_ci95": a["ci95"], "mujoco_ci95": m["ci95"],
            "overlap": a["ci95"][0] <= m["ci95"][1] and m["ci95"][0] <= a["ci95"][1],
            "only_analytic": sum(1 for x, y in both if x and not y),
            "only_mujoco": sum(1 for x, y in both if y and not x),
            "mcnemar_p": rb.mcnemar_exact([bool(x) for x, _ in both],
                                          [bool(y) for _, y in both])["p_value"]})
        shifted = next((r for r in records if r["engine"] == "analytic-from-mujoco-apex" and
                        all(r[k] == m[k] for k in ("speed", "rule", "terrain", "h"))), None)
        if shifted is not None:
            out[-1] |= {"from_mujoco_apex_survived": shifted["survived"],
                        "from_mujoco_apex_same_seeds": sum(
                            1 for x, y in zip(shifted["per_seed"], m["per_seed"], strict=True)
                            if bool(x) == bool(y)),
                        "analytic_same_seeds": sum(1 for x, y in both if bool(x) == bool(y))}
    return out


def flat_offset(orbit: dict[str, Any], params: ModelParams | None = None) -> dict[str, Any]:
    """MuJoCo against the analytic engine on flat ground from the orbit's apex, the same K steps
    as a measuring run: the apex height (absolute, mm) and apex speed (mm/s) differences at the
    first and the last step, the apex energy difference at the last (J), and MuJoCo's last apex
    (``mujoco_apex``: y, vx). A per-step difference e settles, on an orbit of spectral radius
    rho, towards about e / (1 - rho); what grows past that is a drift of MuJoCo's energy."""
    runs = {engine: setup_of(orbit, engine, params).run() for engine in ("analytic", "mujoco")}
    a, m = runs["analytic"], runs["mujoco"]
    n = min(a.n_steps, m.n_steps)

    def diff(k: int, field: str) -> float:
        return 1e3 * (getattr(m.steps[k], field) - getattr(a.steps[k], field))

    def apex_energy(step) -> float:  # J; vy = 0 at the apex
        p = a.params
        return p.mass * (p.gravity * step.apex_y_abs + 0.5 * step.apex_vx ** 2)

    return {"steps": n, "mujoco_outcome": m.outcome,
            "apex_y_first_mm": diff(0, "apex_y_abs"), "apex_y_last_mm": diff(n - 1, "apex_y_abs"),
            "apex_vx_first_mm_s": diff(0, "apex_vx"), "apex_vx_last_mm_s": diff(n - 1, "apex_vx"),
            "energy_last_J": apex_energy(m.steps[n - 1]) - apex_energy(a.steps[n - 1]),
            "spectral_radius": orbit["spectral_radius"],
            "mujoco_apex": [m.steps[n - 1].apex_y_abs, m.steps[n - 1].apex_vx]}


def from_mujoco_apex(orbit: dict[str, Any], offset: dict[str, Any],
                     params: ModelParams | None = None) -> rb.Setup:
    """The analytic engine started where MuJoCo's flat gait settles (its last apex height and
    speed, :func:`flat_offset`), the legs' state the orbit's: if the engines' survival differs
    because their orbits do, the analytic engine from there survives as MuJoCo does."""
    y, vx = offset["mujoco_apex"]
    shifted = dataclasses.replace(orbit["_orbit"].state, y=y, vx=vx)
    return dataclasses.replace(setup_of(orbit, params=params), start=shifted)


def _public(orbit: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in orbit.items() if not k.startswith("_")}


__all__ = ["APEX_HEIGHT", "HEADLINE_SPEEDS", "LABELS", "MATCHED_SPEEDS", "QUICK", "RULES",
           "Size", "compare", "engine_agreement", "matched_energy", "matched_orbits",
           "paired_tests", "setup_of"]
