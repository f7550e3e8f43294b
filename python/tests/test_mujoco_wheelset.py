"""The MuJoCo model of any wheel set (examples/mujoco/wheelset.py), built from slipmpc's robot
description: mass, CoM, inertias and static loads against slipmpc's; the paper's stick anchor
(MODEL.md §2) through the general builder; a four-wheel skid-steer turning in place against
MODEL.md §8's anchor."""

import copy
import math
import sys

import numpy as np
import pytest

import mujoco
import slipmpc
from conftest import ROOT, scenario_path
from test_sizes import wheel_set_scenario

sys.path.insert(0, str(ROOT / "examples" / "mujoco"))
from robot import MujocoRobot  # noqa: E402
from wheelset import WheelSetRobot, static_loads  # noqa: E402

ZOO = ["husky", "jackal", "turtlebot3-burger", "turtlebot3-waffle", "pioneer-3dx", "wildthumper-6wd"]


def layout_of(name):
    return wheel_set_scenario(ROOT / f"scenarios/robots/wheelset/{name}.toml").layout


@pytest.mark.parametrize("name", ZOO)
def test_mass_com_inertias_and_static_loads_are_slipmpcs(name):
    lay = layout_of(name)
    robot = WheelSetRobot(lay, 1e-3)
    robot.reset(np.zeros(6 + len(lay["dofs"])))
    weight = lay["mass"] * lay["floor"]["gravity"]
    assert robot.mass == pytest.approx(lay["mass"], rel=1e-12)
    # The state's origin is the CoM (slipmpc's body frame).
    np.testing.assert_allclose(robot.com(), [0.0, 0.0], atol=1e-12)
    M = np.zeros((robot.model.nv, robot.model.nv))
    mujoco.mj_fullM(robot.model, robot.data, M)
    v = robot._v
    assert M[v["x"], v["x"]] == pytest.approx(lay["mass"], rel=1e-12)
    assert M[v["yaw"], v["yaw"]] == pytest.approx(lay["yaw_inertia"], rel=1e-9)
    for d in lay["dofs"]:  # each wheel carries its share of its DOF's spin inertia
        for w in d["wheels"]:
            i = next(k for k, c in enumerate(lay["contacts"]) if c["name"] == w)
            assert M[robot._spin_v[i], robot._spin_v[i]] == pytest.approx(d["inertia"] / len(d["wheels"]), rel=1e-9)
    # The builder's statics (its own minimum-norm solve) are slipmpc's loads (a different code,
    # the same equations: agreement to rounding), and MuJoCo's contact normal forces at rest are
    # the hubs' loads: the hubs are in equilibrium once settled, the remaining error is the
    # solver's tolerance (1e-12) scaled by the contact's force, far below 1e-9 of the weight.
    want = np.array([c["load"] for c in lay["contacts"]])
    np.testing.assert_allclose(static_loads(lay), want, rtol=0, atol=1e-12 * weight)
    for _ in range(20):
        robot.step_torques(np.zeros(robot.n_dof))
    np.testing.assert_allclose(robot.normal_forces(), want, rtol=0, atol=1e-9 * weight)


def test_the_paper_robot_built_as_a_wheel_set_sticks_at_the_analytic_time():
    # MODEL.md §2/§6 through the general builder: from rest with w1 = w2 = 1 and no torque both
    # wheels stick at 4/29.4 s with vx = -0.8, w = 0.2 (robot.py's test of the same anchor).
    s = slipmpc.Scenario.load(scenario_path("paper-point.toml"))
    robot = WheelSetRobot(s.layout, 1e-3)
    robot.reset(s.task["initial_state"])
    ref = MujocoRobot(s.plant, 1e-3)
    M, R = np.zeros((robot.model.nv,) * 2), np.zeros((ref.model.nv,) * 2)
    mujoco.mj_fullM(robot.model, robot.data, M)
    ref.reset(s.task["initial_state"])
    mujoco.mj_fullM(ref.model, ref.data, R)
    assert M[robot._v["yaw"], robot._v["yaw"]] == pytest.approx(R[ref._qvel["yaw"], ref._qvel["yaw"]], rel=1e-9)
    robot.apply([(1.0, False, (0.0, 0.0))])
    for t in robot.totals.first_grip:
        assert t == pytest.approx(4.0 / 29.4, abs=1.5e-3)
    z = robot.state()
    assert z[3] == pytest.approx(-0.8, abs=2e-3) and z[6] == pytest.approx(0.2, abs=2e-3)


def centred_husky():
    """The zoo Husky's wheels (wheelbase 0.512 m, track 0.5708 m, MODEL.md §8) about a centred CoM:
    equal loads, the anchor's assumptions."""
    lay = copy.deepcopy(layout_of("husky"))
    a, c = 0.512 / 2, 0.5708 / 2
    for k in lay["contacts"]:
        x, y = k["position"]
        k["position"] = [math.copysign(a, x), math.copysign(c, y)]
    return lay, a, c


def test_a_skid_steer_turning_in_place_needs_the_anchors_torque():
    # MODEL.md §8: turning in place, every wheel slides along its radius from the centre and
    # needs the torque r mu_d N a / sqrt(a^2 + c^2) (9.169 N m here), whatever the rate; the
    # side rim speeds are ±chi c omega, chi = 1 + (a/c)^2. Each side is driven by a speed loop
    # (torque K (W - w), opposite sides, K dt / I_s = 0.45 for a stable explicit loop) for 3 s;
    # the last second is averaged.
    lay, a, c = centred_husky()
    dt, K, W = 1e-3, 40.0, 1.5
    robot = WheelSetRobot(lay, dt)
    r, mu = lay["contacts"][0]["radius"], lay["floor"]["mu_dynamic"]
    N = lay["mass"] * lay["floor"]["gravity"] / 4
    tau = r * mu * N * a / math.hypot(a, c)
    chi = 1 + (a / c) ** 2
    robot.reset([0, 0, 0, 0, 0, 0, W, -W])
    rows = []
    for j in range(4000):
        z = robot.state()
        u = np.array([K * (W - z[6]), K * (-W - z[7])])
        robot.step_torques(u)
        if j >= 3000:
            rows.append(np.concatenate([robot.state(), u]))
    rows = np.array(rows)
    # In place: no translation; turning (the torque exceeds the breakaway of the sliding wheels).
    assert np.abs(rows[:, 3:5]).max() < 1e-9
    assert rows[:, 5].mean() > 0.1
    # The torque per wheel (half its side's) is the anchor's. MuJoCo's elliptic cone gives a
    # sliding contact exactly mu N (ratio measured 0.6000); what remains is the averaging of the
    # contact's step-to-step chatter below (measured 5e-5); tolerance 1e-3.
    for side, sign in ((8, 1.0), (9, -1.0)):
        assert sign * rows[:, side].mean() / 2 == pytest.approx(tau, rel=1e-3)
    # The rate: r w / (c omega) = chi holds only to 12 % here (measured 0.295 rad/s against
    # 0.334 from the mean wheel rate). The light hubs' contacts alternate between 0 and 2 N from
    # one physics step to the next while the wheels slide (MuJoCo's soft contact inflates a sliding
    # contact's normal force, MODEL.md §6), and the Husky's light wheels (I_s / 2 = 0.044 kg m² against
    # r mu 2N dt = 0.027 N m s per step) follow with a 0.13 rad/s rate chatter, so the mean wheel
    # rate is not the rate of a steady slip. Bound: 15 %.
    predicted = r * rows[:, 6].mean() / (chi * c)
    assert rows[:, 5].mean() == pytest.approx(predicted, rel=0.15)
    assert -rows[:, 7].mean() == pytest.approx(rows[:, 6].mean(), rel=1e-9)


def test_closed_loop_takes_a_wheel_set_scenario(tmp_path):
    # examples/mujoco/closed_loop.py on a skid-steer: --mjcf writes a model MuJoCo loads with the
    # robot's mass (the closed loop itself: test_mujoco_husky_loop.py).
    from closed_loop import main

    paper = scenario_path("paper-point.toml").read_text().splitlines(keepends=True)
    task = "".join(paper[paper.index(next(l for l in paper if l.startswith("[task]"))):])
    task = task[: task.index("[cost]")]
    path = tmp_path / "husky-point.toml"
    path.write_text((ROOT / "scenarios/robots/wheelset/husky.toml").read_text() + "\n" + task)
    out = tmp_path / "out"
    assert main([str(path), "--mjcf", "--out", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    lay = layout_of("husky")
    assert model.body_subtreemass[model.body("chassis").id] == pytest.approx(lay["mass"], rel=1e-12)
    assert model.nu == len(lay["dofs"]) and model.ntendon == len(lay["dofs"])
