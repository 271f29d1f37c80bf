"""The MuJoCo embodiment of the paper's model: the MJCF in ``models/``, a swing-leg controller
built on :mod:`slipmj.control`, and a runner whose results match the analytic engine's.

``run(start, params, settings, *, strategy=None, terrain=None, sample_dt=None, callback=None,
model=None) -> SimResult`` is what ``slipmj.simulate(..., engine="mujoco")`` calls (``model``: a
modified copy of ``build_model(params)`` for perturbation studies); ``MujocoRun`` is the same run
stepped by the caller (the dm_control suite does); ``build_model(params)`` and
``model_xml(params)`` give the compiled model and its MJCF; ``start_data(init, params)`` a model
and data at the start state. A MuJoCo warning ends a run with the outcome
``simulator_warning`` (the warning in ``result.message``).

Layers: :mod:`.model` (the MJCF with ModelParams written in, element ids looked up once by
name), :mod:`.readouts` (model quantities from the simulated state), :mod:`.controller` (the
swing-leg control law, eq. 1/4/5, contact gating), :mod:`.stepping` (the compiled physics loop:
``mj_step``, servo ctrl and guards per step), :mod:`.runner` (events, resets, the result).

Element names (models/README.md has the full list): body ``torso`` with slide joints ``x``
(forward) and ``z`` (up: the paper's y) and the camera ``track`` (follows the body); per leg
i in {0, 1}: body ``leg_i`` on hinge ``hip_i``, body ``foot_i`` on the spring slide ``spring_i``
(its coordinate is the compression, 0 at rest length), collision geom ``foot_i`` (a 0.1 mm sphere;
its centre is the model's point foot), visual geoms ``thigh_i``, ``shank_i``, ``foot_i_visual``,
site and touch sensor ``foot_i``, position actuator ``hip_i`` (actuator group i). The floor geom
is ``floor``; a fixed camera ``side``.
"""

from slipmj.interrupts import signals_held

# Ctrl-C waits for MuJoCo's import (a quarter of a second): an interrupt inside its extension's
# initialisation surfaces as an ImportError. (The probe subprocess its windowing library starts
# is exec'd, so it does not inherit the held mask: a terminal's Ctrl-C meanwhile can still
# make it print a traceback; ignoring Ctrl-C here instead could lose it.)
with signals_held():
    import mujoco as _mujoco

from slipmj.mujoco_engine.model import build_model, model_spec, model_xml
from slipmj.mujoco_engine.runner import (
    MujocoRun,
    MujocoWarningError,
    check_warnings,
    run,
    start_data,
)
from slipmj.mujoco_log import quiet as _quiet

_quiet(_mujoco)  # warnings become outcomes, not lines on screen and in ./MUJOCO_LOG.TXT

__all__ = ["MujocoRun", "MujocoWarningError", "build_model", "check_warnings", "model_spec",
           "model_xml", "run", "start_data"]
