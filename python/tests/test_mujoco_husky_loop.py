"""The four-wheel skid-steer closes its loop in MuJoCo (issue 24): slipmpc's controller planning
with the Husky's wheel set (scenarios/husky-point.toml) drives the MuJoCo Husky built from the same
robot (examples/mujoco/wheelset.py) to the point task's tolerance."""

import sys

import pytest

from conftest import ROOT, scenario_path

mujoco = pytest.importorskip("mujoco")
sys.path.insert(0, str(ROOT / "examples" / "mujoco"))
from closed_loop import load, run_mujoco  # noqa: E402


def test_husky_reaches_the_point_task_in_mujoco():
    s = load(scenario_path("husky-point.toml"))
    mj = run_mujoco(s)
    assert mj["final_error_units"] <= s.task["tolerance"]
    # It turned the whole heading (theta 1 -> 0) and stopped.
    assert abs(mj["final_heading"]) < 0.05
    assert mj["final_speed"] < 0.05


def test_a_controller_of_the_same_robot_file_is_the_same_loop():
    # run_mujoco_with maps the controller's spin DOFs onto the plant's by side; planning with the
    # scenario's own robot (read from its zoo file) must give run_mujoco's trajectory exactly.
    from closed_loop import controller_scenario, dof_order, run_mujoco_with

    path = scenario_path("husky-point.toml")
    s = load(path)
    same = controller_scenario(path, ROOT / "scenarios/robots/wheelset/husky.toml")
    assert dof_order(s, same) == [0, 1]
    a, b = run_mujoco(s, 0.5), run_mujoco_with(s, same, 0.5)
    assert a["final_state"] == b["final_state"]


def test_a_two_wheelers_wheel_1_drives_the_right_side():
    # The paper's wheel 1 sits at (0, -L): the Husky's right side (its wheels at negative b).
    from closed_loop import controller_scenario, dof_order

    path = scenario_path("husky-point.toml")
    s = load(path)
    two = controller_scenario(path, ROOT / "scenarios/robots/husky.toml")
    right = [d["name"] for d in s.layout["dofs"]].index("right")
    assert dof_order(s, two)[0] == right and sorted(dof_order(s, two)) == [0, 1]
