"""The MJCF model: structure, names, masses, and parameters written from ModelParams."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from slipmj.mujoco_engine import build_model, model_xml
from slipmj.mujoco_engine.model import (
    SCENE_XML,
    SERVO_FREQUENCY,
    ModelIds,
    foot_radius,
    hip_inertia,
    leg_mass,
    rest_length,
)
from slipmj.mujoco_engine.readouts import foot_position
from slipmj.params import ModelParams

OBJECTS = {  # kind -> (count attribute, accessor)
    "body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite",
    "actuator": "nu", "sensor": "nsensor", "camera": "ncam", "light": "nlight",
}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model(ModelParams())


def test_every_element_is_named_once(model):
    for kind, count in OBJECTS.items():
        first = 1 if kind == "body" else 0  # body 0 is the world
        names = [getattr(model, kind)(i).name for i in range(first, getattr(model, count))]
        assert all(names), f"unnamed {kind}: {names}"
        assert len(set(names)) == len(names), f"duplicate {kind} names: {names}"


def test_contract_names_and_structure(model):
    for leg in (0, 1):
        assert model.joint(f"hip_{leg}").type == mujoco.mjtJoint.mjJNT_HINGE
        assert model.joint(f"spring_{leg}").type == mujoco.mjtJoint.mjJNT_SLIDE
        assert model.geom(f"foot_{leg}").type == mujoco.mjtGeom.mjGEOM_SPHERE
        assert model.actuator(f"hip_{leg}").trnid[0] == model.joint(f"hip_{leg}").id
        np.testing.assert_array_equal(model.joint(f"hip_{leg}").axis, [0, 1, 0])
    for name, axis in (("x", [1, 0, 0]), ("z", [0, 0, 1])):
        assert model.joint(name).type == mujoco.mjtJoint.mjJNT_SLIDE
        np.testing.assert_array_equal(model.joint(name).axis, axis)
    assert model.nq == model.nv == 6  # planar body, no rotation; two hips, two springs
    track = model.camera("track")
    assert track.mode == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    assert track.bodyid == model.body("torso").id
    floor = model.geom("floor")
    assert floor.type == mujoco.mjtGeom.mjGEOM_PLANE
    tex = model.mat_texid[floor.matid[0]]
    assert (tex >= 0).any(), "the floor needs a texture so the video shows motion"


def test_scene_includes_the_robot_file():
    assert 'include file="slip_biped.xml"' in SCENE_XML.read_text()


@pytest.mark.parametrize("mass", [1.0, 80.0, 500.0])
def test_each_leg_weighs_at_most_a_thousandth_of_the_body(mass):
    m = build_model(ModelParams(mass=mass))
    assert m.body("torso").mass[0] == mass
    for leg in (0, 1):
        assert 0 < leg_mass(m, leg) <= 1e-3 * mass


def test_parameters_are_written_from_model_params():
    p = ModelParams(mass=70.0, gravity=9.0, stiffness=12_345.0, rest_length=0.9)
    m = build_model(p)
    base = build_model(ModelParams())
    assert m.body("torso").mass[0] == 70.0
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, -9.0])
    assert rest_length(m) == pytest.approx(0.9)
    for leg in (0, 1):
        spring = m.joint(f"spring_{leg}")
        assert spring.stiffness[0] == 12_345.0
        assert base.joint(f"spring_{leg}").stiffness[0] == 20_000.0
        assert spring.qpos_spring[0] == 0.0  # rest at zero compression...
        assert spring.range[0] == 0.0        # ...which is also the stop against extension
        assert spring.limited[0]
    # The floor sits one foot radius below z = 0: a foot centre at 0 touches it.
    assert m.geom("floor").pos[2] == pytest.approx(-foot_radius(m))


def test_servo_gains_follow_the_leg_inertia(model):
    kp = model.actuator("hip_0").gainprm[0]
    assert kp == pytest.approx(hip_inertia(model) * SERVO_FREQUENCY**2)
    assert model.actuator("hip_0").biasprm[1] == -kp


def test_model_xml_recompiles_to_the_same_parameters():
    p = ModelParams(stiffness=15_000.0, rest_length=1.1)
    m = mujoco.MjModel.from_xml_string(model_xml(p))
    ref = build_model(p)
    np.testing.assert_array_equal(m.jnt_stiffness, ref.jnt_stiffness)
    np.testing.assert_array_equal(m.body_mass, ref.body_mass)
    # MJCF text keeps 6 significant digits: derived values like the gains round-trip to 1e-6.
    np.testing.assert_allclose(m.actuator_gainprm, ref.actuator_gainprm, rtol=1e-5)
    assert rest_length(m) == pytest.approx(1.1)


@pytest.mark.parametrize("phi, compression", [(0.3, 0.0), (-0.25, 0.1), (0.0, 0.05)])
def test_readout_foot_position_matches_mujoco_kinematics(model, phi, compression):
    """The hinge sign is the paper's: +phi puts the foot behind; the readout is exact."""
    ids = ModelIds.of(model)
    data = mujoco.MjData(model)
    data.qpos[ids.qpos_x], data.qpos[ids.qpos_z] = 0.4, 0.95
    data.qpos[ids.qpos_hip[1]] = phi
    data.qpos[ids.qpos_spring[1]] = compression
    mujoco.mj_kinematics(model, data)
    centre = data.geom_xpos[ids.foot_geom[1]]
    x, z = foot_position(data.qpos.tolist(), ids, 1, rest_length(model))
    assert (x, z) == pytest.approx((centre[0], centre[2]), abs=1e-12)
    assert math.copysign(1, 0.4 - x) == math.copysign(1, phi) or phi == 0.0
