"""The compiled functions the engines call for a rule: the built-ins' shared set, or a set
specialised for a rule of the user's.

The built-in rules run through :mod:`.dispatch` (a branch per code). For a rule of the user's
nothing in slipmj is edited: the engines' compiled functions are rebuilt with the rule's
kernels bound where they call the dispatch (and, for a rule with its own motion, a
``swing.evaluate_segment`` that tries that kind first): the same Python code, compiled against
other globals, so the rule runs as fast as a built-in. Each such engine is cached on disk in a
directory of its own, stamped by the rule's file and everything the engines read
(:mod:`slipmj.compiled_cache`), so it compiles once and again only after an edit.
"""

from __future__ import annotations

import hashlib
import importlib
import types
from dataclasses import dataclass, field
from typing import Any

from numba import njit
from numba.core.registry import CPUDispatcher

from slipmj import compiled_cache, swing
from slipmj.strategies import dispatch

# Entry points resolved on first use, by the module that holds them: MuJoCo's compiled loop
# (importing MuJoCo costs a quarter of a second, and a probe subprocess of its windowing
# library, that an analytic run or a sweep need not pay) and the analytic batch's loop (a rule
# of the user's compiles it only when it runs a batch).
_LAZY_ROOTS = {**dict.fromkeys(("advance", "physics_step", "predict_flight", "servo_ctrl"),
                               "slipmj.mujoco_engine.stepping"),
               **dict.fromkeys(("run_range", "new_lanes"), "slipmj.analytic.batch")}


@dataclass(frozen=True)
class Compiled:
    """The compiled entry points of both engines for one set of rules. MuJoCo's (``advance``,
    ``physics_step``, ``predict_flight``, ``servo_ctrl``) and the analytic batch's
    (``run_range``) are attributes too, made when first read."""

    run_hybrid: Any        # analytic engine: slipmj.analytic.engine.run_hybrid
    end_legs: Any
    evaluate_segment: Any  # slipmj.swing.evaluate_segment
    start_segment: Any     # (code, sp, mp, hs, leg, is_front) -> seg
    takeoff_segments: Any  # (code, sp, mp, hs, front, hind) -> lp
    apex_segments: Any
    decides_at_apex: bool
    rebind: Any = field(default=None, repr=False, compare=False)  # for the lazy roots

    def __getattr__(self, name: str) -> Any:  # (only for names not set yet)
        if name not in _LAZY_ROOTS:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        value = getattr(importlib.import_module(_LAZY_ROOTS[name]), name)
        if self.rebind is not None:
            value = self.rebind(value)
        object.__setattr__(self, name, value)
        return value


def _roots():
    from slipmj.analytic import engine

    return {"run_hybrid": engine.run_hybrid, "end_legs": engine.end_legs,
            "evaluate_segment": swing.evaluate_segment}


_BUILTIN: Compiled | None = None
_USER: dict[type, Compiled] = {}


def builtin() -> Compiled:
    global _BUILTIN
    if _BUILTIN is None:
        _BUILTIN = Compiled(**_roots(), start_segment=dispatch.start_segment,
                            takeoff_segments=dispatch.takeoff_segments,
                            apex_segments=dispatch.apex_segments, decides_at_apex=False)
    return _BUILTIN


def for_strategy(strategy: Any) -> Compiled:
    """The compiled set a strategy (instance or class) runs with."""
    cls = strategy if isinstance(strategy, type) else type(strategy)
    kernels = getattr(cls, "_kernels", None)
    if kernels is None:
        return builtin()
    if cls not in _USER:
        _USER[cls] = _specialise(cls, kernels)
    return _USER[cls]


# ---- a rule of the user's -------------------------------------------------------------------

@njit(cache=True)
def _user_start(code, sp, mp, hs, leg, is_front):
    return USER_START(sp, mp, hs, leg, is_front)


@njit(cache=True)
def _user_takeoff(code, sp, mp, hs, front, hind):
    return USER_TAKEOFF(sp, mp, hs, front, hind)


@njit(cache=True)
def _user_apex(code, sp, mp, hs, front, hind):
    return USER_APEX(sp, mp, hs, front, hind)


@njit(cache=True)
def _yes(code):
    return True


@njit(cache=True)
def _evaluate_with_motion(seg, t):
    if seg[0] == swing.SEG_CUSTOM:
        return USER_MOTION(seg, t)
    return swing.evaluate_segment(seg, t)


@njit(cache=True)
def _angle_with_motion(seg, t):
    if seg[0] == swing.SEG_CUSTOM:
        phi, rate, _ = USER_MOTION(seg, t)
        return phi, rate
    return swing.segment_angle(seg, t)


@njit(cache=True)
def _max_rate_with_motion(seg):
    if seg[0] == swing.SEG_CUSTOM:
        return USER_MOTION_RATE(seg)
    return swing.segment_max_rate(seg)


# Placeholders the wrappers above call, bound to the rule's kernels when specialised.
USER_START = USER_TAKEOFF = USER_APEX = USER_MOTION = USER_MOTION_RATE = None


def _specialise(cls: type, kernels: Any) -> Compiled:
    files = tuple(sorted({kernels.file}))
    subdir = "rule-" + hashlib.sha256(f"{kernels.file}:{cls.__module__}:{cls.__qualname__}".encode()
                                      ).hexdigest()[:16]
    binding = _Binding(subdir, files)
    start = binding.wrap(_user_start, USER_START=kernels.start)
    takeoff = binding.wrap(_user_takeoff, USER_TAKEOFF=kernels.takeoff)
    replace: dict[Any, Any] = {dispatch.start_segment: start, dispatch.takeoff_segments: takeoff}
    apex = dispatch.apex_segments
    if kernels.apex is not None:
        apex = binding.wrap(_user_apex, USER_APEX=kernels.apex)
        replace[dispatch.apex_segments] = apex
        replace[dispatch.decides_at_apex] = _yes
    if kernels.motion is not None:  # the rule's own kind first, then slipmj.swing's
        replace[swing.evaluate_segment] = binding.wrap(_evaluate_with_motion,
                                                       USER_MOTION=kernels.motion)
        replace[swing.segment_angle] = binding.wrap(_angle_with_motion,
                                                    USER_MOTION=kernels.motion)
        replace[swing.segment_max_rate] = binding.wrap(_max_rate_with_motion,
                                                       USER_MOTION_RATE=kernels.motion_rate)
    binding.replace = replace
    roots = {name: binding.rebind(f) for name, f in _roots().items()}
    return Compiled(**roots, start_segment=binding.rebind(start),
                    takeoff_segments=binding.rebind(takeoff),
                    apex_segments=binding.rebind(apex), decides_at_apex=kernels.apex is not None,
                    rebind=binding.rebind)


class _Binding:
    """Rebuilds compiled functions with some of the compiled functions they call replaced."""

    def __init__(self, subdir: str, files: tuple[str, ...]) -> None:
        self.subdir, self.files = subdir, files
        self.replace: dict[Any, Any] = {}
        self.memo: dict[Any, Any] = {}

    def _compile(self, py_func, globals_: dict[str, Any]):
        f = types.FunctionType(py_func.__code__, globals_, py_func.__name__,
                               py_func.__defaults__, py_func.__closure__)
        f.__qualname__, f.__doc__ = py_func.__qualname__, py_func.__doc__
        f.__kwdefaults__ = py_func.__kwdefaults__
        setattr(f, compiled_cache.VARIANT_ATTR, (self.subdir, self.files))
        return njit(cache=True)(f)

    def wrap(self, disp, **bound: Any):
        py = disp.py_func
        return self._compile(py, {**py.__globals__, **bound})

    def rebind(self, disp):
        """``disp`` with every compiled function it calls (by a global name, transitively)
        replaced as ``self.replace`` says; ``disp`` itself when nothing it calls changes."""
        if disp in self.memo:
            return self.memo[disp]
        if disp in self.replace:
            self.memo[disp] = disp  # (guards a cycle)
            out = self.rebind(self.replace[disp])
            self.memo[disp] = out
            return out
        self.memo[disp] = disp
        py = disp.py_func
        changed = {}
        for name in _global_names(py.__code__):
            value = py.__globals__.get(name)
            if isinstance(value, CPUDispatcher):
                new = self.rebind(value)
                if new is not value:
                    changed[name] = new
        if not changed:
            return disp
        out = self._compile(py, {**py.__globals__, **changed})
        self.memo[disp] = out
        return out


def _global_names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names
