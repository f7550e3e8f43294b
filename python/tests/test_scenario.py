"""Scenario: loading, readable fields, and errors that match the CLI's word for word."""

import subprocess
try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib  # type: ignore[no-redef]

import numpy as np
import pytest

import slipmpc
from conftest import scenario_path

PAPER = scenario_path("paper-point.toml")


def test_fields_are_the_files_values():
    s = slipmpc.Scenario.load(PAPER)
    assert s.name == "paper-point"
    assert s.task["initial_state"] == [0.0, 4.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0]
    assert s.task["intervals"] == 80 and s.task["horizon"] == 8.0
    assert s.step == pytest.approx(0.1, abs=1e-15)
    assert s.robot["wheel_radius"] == 4.0 and s.plant == s.robot
    assert s.cost["terminal"] == 1e4 and s.cost["motor"] == [0.3, 0.3]
    assert s.mpc["realization"] == "pwm" and s.mpc["adapt_friction"] is False
    assert s.to_dict()["task"] == s.task


def test_cost_defaults_are_resolved_in_robot_units():
    # Pioneer: no [cost] keys, so the paper's weights in the robot's units (time unit
    # tau = sqrt(L/g) relative to the paper's robot): c3 = 1 / (tau v^2) with v = L/tau.
    s = slipmpc.Scenario.load(scenario_path("robots/pioneer-3dx.toml"))
    L, g = s.robot["half_track"], s.robot["gravity"]
    tau = (L / g) ** 0.5 / (1.0 / 9.8) ** 0.5
    v = L / tau
    assert s.cost["slip"] == pytest.approx(1.0 / (tau * v * v), rel=1e-12)


def test_terminal_error_is_the_euclidean_distance():
    s = slipmpc.Scenario.load(PAPER)
    z = np.array([3.0, 4.0, 0, 0, 0, 0, 0, 0])
    assert s.terminal_error(z) == 5.0


def test_from_dict_equals_the_file_and_applies_edits():
    table = tomllib.loads(PAPER.read_text())
    assert slipmpc.Scenario.from_dict(table, str(PAPER)).to_dict() == slipmpc.Scenario.load(PAPER).to_dict()
    table["mpc"] = {"adapt_friction": True}
    assert slipmpc.Scenario.from_dict(table).mpc["adapt_friction"] is True


BAD = [
    ("horizon = 8.0", "horizon = -1.0", "`task.horizon` = -1.0"),
    ("intervals = 80 ", "intervals = 0 ", "`task.intervals` = 0"),
    ("mu_dynamic = 0.6", "mu_dynamic = 0.9", "`robot.mu_static` = 0.7"),
    ("free = []", 'free = ["z"]', "`task.free` = \"z\""),
    ("slip = 1.0", "slip = -3.0", "`cost.slip` = -3.0"),
    ("slip = 1.0", "slipp = 1.0", "unknown field `slipp`"),
]


@pytest.mark.parametrize("old,new,needle", BAD)
def test_invalid_values_raise_value_error_with_the_clis_message(tmp_path, cli, old, new, needle):
    text = PAPER.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ValueError) as raised:
        slipmpc.Scenario.load(path)
    message = str(raised.value)
    assert needle in message
    proc = subprocess.run([cli, "solve", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True)
    assert proc.returncode != 0
    assert proc.stderr.strip() == f"error: {message}".strip()
    with pytest.raises(ValueError) as from_text:
        slipmpc.Scenario.from_toml(path.read_text(), str(path))
    assert str(from_text.value) == message


def test_unreadable_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError, match="cannot read scenario file"):
        slipmpc.Scenario.load(tmp_path / "missing.toml")


@pytest.mark.parametrize("bad", [None, 3, "text", ["a"]])
def test_wrong_types_raise(bad):
    with pytest.raises((TypeError, ValueError)):
        slipmpc.Scenario.from_toml(bad)  # type: ignore[arg-type]
    with pytest.raises((TypeError, ValueError)):
        slipmpc.Scenario.from_dict({"task": bad})


def test_from_dict_rejects_nan_and_none():
    table = tomllib.loads(PAPER.read_text())
    table["task"]["horizon"] = float("nan")
    with pytest.raises(ValueError, match="task.horizon"):
        slipmpc.Scenario.from_dict(table)
    table["task"]["horizon"] = None
    with pytest.raises(ValueError, match="task.horizon"):
        slipmpc.Scenario.from_dict(table)


def test_terminal_error_in_robot_units_is_the_success_measure():
    # The paper's robot: every unit is 1, so both errors agree; a TurtleBot3 Burger: each
    # component is divided by its unit (length L = 0.08 m for x, y; 1/tau for the wheel rates).
    paper = slipmpc.Scenario.load(scenario_path("paper-point.toml"))
    z = [0.01, -0.02, 0.03, 0.0, 0.0, 0.0, 0.1, -0.1]
    assert paper.terminal_error_units(z) == pytest.approx(paper.terminal_error(z), abs=1e-15)
    burger = slipmpc.Scenario.load(scenario_path("robots/turtlebot3-burger.toml"))
    tau = (0.08 / 9.8) ** 0.5 / (1.0 / 9.8) ** 0.5
    want = ((0.01 / 0.08) ** 2 + (0.02 / 0.08) ** 2 + 0.03 ** 2 + 2 * (0.1 * tau) ** 2) ** 0.5
    assert burger.terminal_error_units(z) == pytest.approx(want, rel=1e-9)
