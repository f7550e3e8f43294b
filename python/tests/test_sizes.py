"""Sizes and names come from the robot: states, controls, wheels and contacts, for the paper's
robot and for a wheel set; wrong lengths are errors naming the expected length and the names."""

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib  # type: ignore[no-redef]

import numpy as np
import pytest

import slipmpc
from conftest import ROOT, scenario_path

PAPER = scenario_path("paper-point.toml")
HUSKY = ROOT / "scenarios/robots/wheelset/husky.toml"


def wheel_set_scenario(robot_file=HUSKY) -> slipmpc.Scenario:
    """The paper's point task on a zoo wheel set (a robot file's [robot] table)."""
    table = tomllib.loads(PAPER.read_text())
    robot = tomllib.loads(robot_file.read_text())
    table["robot"] = robot["robot"]
    table["name"] = robot.get("name", "wheel-set")
    table.pop("cost", None)
    table.pop("plant", None)
    return slipmpc.Scenario.from_dict(table, str(robot_file))


def test_the_paper_robot_keeps_its_names():
    s = slipmpc.Scenario.load(PAPER)
    assert s.state_names == ["x", "y", "theta", "vx", "vy", "omega", "w1", "w2"]
    assert s.control_names == ["alpha", "u1", "u2"]
    assert s.wheel_names == ["1", "2"] and s.contact_names == ["1", "2"]
    assert (s.nx, s.nu) == (8, 3)
    c = slipmpc.Controller(s)
    assert (c.state_names, c.control_names, c.wheel_names) == (s.state_names, s.control_names, s.wheel_names)
    assert (c.nx, c.nu) == (s.nx, s.nu)
    cmd = c.step(0.0, s.task["initial_state"])
    plan = cmd.plan
    assert plan["states"].shape[1] == c.nx and plan["controls"].shape[1] == c.nu
    assert plan["states"].shape[0] == plan["controls"].shape[0] + 1
    p = slipmpc.Plant(s)
    assert p.state_names == s.state_names and p.wheel_names == s.wheel_names
    # The layout is the plant's robot: two wheels at (0, -+L), each carrying half the weight.
    lay = s.layout
    L, m_g = s.plant["half_track"], lay["mass"] * lay["floor"]["gravity"]
    assert [c["position"] for c in lay["contacts"]] == [[0.0, -L], [0.0, L]]
    assert sum(c["load"] for c in lay["contacts"]) == pytest.approx(m_g, rel=1e-12)


def test_a_wheel_set_tells_its_sizes_and_names():
    s = wheel_set_scenario()
    lay = s.layout
    wheels = [c["name"] for c in lay["contacts"] if c["kind"] == "wheel"]
    assert len(wheels) == 4 and s.wheel_names == wheels
    assert s.contact_names == [c["name"] for c in lay["contacts"]]
    assert s.state_names == ["x", "y", "theta", "vx", "vy", "omega"] + [f"w_{d['name']}" for d in lay["dofs"]]
    assert s.control_names == [f"alpha_{b['name']}" for b in lay["brakes"]] + [f"u_{m['name']}" for m in lay["motors"]]
    assert (s.nx, s.nu) == (len(s.state_names), len(s.control_names)) == (8, 3)
    # Statics: the loads carry the weight.
    assert sum(c["load"] for c in lay["contacts"]) == pytest.approx(lay["mass"] * lay["floor"]["gravity"], rel=1e-12)
    # The controller and the plant take the layout, with its names.
    c, p = slipmpc.Controller(s), slipmpc.Plant(s)
    assert (c.state_names, c.control_names, c.wheel_names) == (s.state_names, s.control_names, s.wheel_names)
    assert (p.state_names, p.wheel_names) == (s.state_names, s.wheel_names)


@pytest.mark.parametrize("n", [7, 9])
def test_wrong_state_lengths_name_the_expected_length_and_the_names(n):
    for s in (slipmpc.Scenario.load(PAPER), wheel_set_scenario()):
        with pytest.raises(ValueError) as e:
            s.terminal_error(np.zeros(n))
        msg = str(e.value)
        assert f"must have {s.nx} components ({' '.join(s.state_names)}), got {n}" in msg
        with pytest.raises(ValueError, match=" ".join(s.state_names)):
            s.terminal_error([0.0] * n)


def test_wrong_torque_lengths_name_the_motors():
    s = slipmpc.Scenario.load(PAPER)
    p = slipmpc.Plant(s)
    with pytest.raises(ValueError, match=r"torque must have 2 components \(motors 1, 2\), got 3"):
        p.apply([(0.1, False, (1.0, 2.0, 3.0))])
