"""Controller: the Python closed loop (Controller + Plant) is `slipmpc run`, and bad inputs raise."""

import re
import json
import subprocess

import numpy as np
import pytest

import slipmpc
from conftest import scenario_path

PAPER_PATH = scenario_path("paper-point.toml")
PAPER = slipmpc.Scenario.load(PAPER_PATH)


def python_loop(scenario):
    ctrl = slipmpc.Controller(scenario)
    plant = slipmpc.Plant(scenario)
    commands = []
    for _ in range(ctrl.steps):
        cmd = ctrl.step(plant.time, plant.state)
        plant.apply(cmd.phases)
        commands.append(cmd)
    return ctrl, plant, commands


def summary_of(scenario, plant, commands):
    """The physical part of summary.json, computed from the Python loop."""
    z = plant.state
    err = scenario.terminal_error(z)
    q = plant.quadratures
    c = scenario.cost
    first = []
    for wheel in (1, 2):
        t = [e["t"] for e in plant.events if e["wheel"] == wheel and e["to"] == "rolling"]
        first.append(t[0] if t else None)
    return {
        "final_state": list(z),
        "final_error": err,
        "first_rolling_time": first,
        "motor_energy": sum(q["motor_effort"]),
        "closed_loop_cost": c["terminal"] * err * err + c["motor"][0] * q["motor_effort"][0]
        + c["motor"][1] * q["motor_effort"][1] + c["slip"] * q["slip"],
        "events": plant.events,
        "energy_residual": plant.energy_residual,
        "steps": [{"k": m.k, "t": m.t, "alpha": m.alpha, "torque": list(m.torque),
                   "iterations": m.iterations, "status": m.status, "cold": m.cold,
                   "fallback": m.fallback, "objective": m.objective} for m in commands],
    }


def close(a, b, tol=1e-12):
    if isinstance(a, dict):
        assert a.keys() <= b.keys()
        return all(close(a[k], b[k], tol) for k in a)
    if isinstance(a, list):
        assert len(a) == len(b)
        return all(close(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, (int, float)):
        assert abs(a - b) <= tol * max(1.0, abs(b)), (a, b)
        return True
    assert a == b, (a, b)
    return True


def test_python_loop_is_slipmpc_run(tmp_path, cli):
    _, plant, commands = python_loop(PAPER)
    ours = summary_of(PAPER, plant, commands)
    subprocess.run([cli, "run", str(PAPER_PATH), "--out", str(tmp_path), "--no-plots", "--quiet"],
                   check=True, capture_output=True)
    theirs = json.loads((tmp_path / "summary.json").read_text())
    assert close(ours, theirs)
    # And the binding's own run agrees (the same Rust loop).
    assert close(ours, slipmpc.run(PAPER))
    # The README's pinned figures of task 1.
    assert ours["final_error"] == pytest.approx(0.00372, abs=5e-6)


def test_command_fields():
    ctrl = slipmpc.Controller(PAPER)
    assert ctrl.steps == 80 and ctrl.step_length == pytest.approx(0.1, abs=1e-15)
    z0 = np.array(PAPER.task["initial_state"])
    cmd = ctrl.step(0.0, z0)
    assert cmd.k == 0 and cmd.t == 0.0 and cmd.status == "converged" and cmd.cold
    assert 0.0 <= cmd.alpha <= 1.0 and cmd.iterations > 0 and 0 < cmd.solve_ms <= cmd.step_ms
    torque = cmd.torque
    assert torque.dtype == np.float64 and torque.shape == (2,)
    assert np.all(np.abs(torque) <= 30.0 + 1e-9)
    plan = cmd.plan
    assert plan["states"].shape == (81, 8) and plan["controls"].shape == (80, 3)
    np.testing.assert_array_equal(plan["states"][0], z0)
    # The first control is the command's; its phases realise it by PWM over h.
    np.testing.assert_allclose(plan["controls"][0], [cmd.alpha, *torque], atol=1e-12)
    assert sum(p[0] for p in cmd.phases) == pytest.approx(0.1, abs=1e-14)
    on = [p for p in cmd.phases if not p[1]]
    if on:
        assert on[0][0] == pytest.approx(cmd.alpha * 0.1, abs=1e-14)
        assert on[0][2] == pytest.approx(tuple(torque))
    # The open-loop optimum of task 1 (MODEL.md §3) is the first plan's cost.
    assert cmd.objective == pytest.approx(89.146828, abs=5e-5)
    assert cmd.friction is None


def test_reset_starts_over_and_the_horizon_ends():
    ctrl = slipmpc.Controller(PAPER)
    z0 = PAPER.task["initial_state"]
    first = ctrl.step(0.0, z0)
    ctrl.reset()
    again = ctrl.step(0.0, z0)
    assert again.k == 0 and again.alpha == first.alpha
    np.testing.assert_array_equal(again.torque, first.torque)
    short = slipmpc.Scenario.from_toml(PAPER_PATH.read_text().replace("intervals = 80 ", "intervals = 2 "))
    ctrl = slipmpc.Controller(short)
    ctrl.step(0.0, z0)
    ctrl.step(4.0, z0)
    with pytest.raises(RuntimeError, match="ended after 2 steps"):
        ctrl.step(8.0, z0)
    ctrl.reset()
    assert ctrl.step(0.0, z0).k == 0


@pytest.mark.parametrize("state,error", [
    (np.zeros(7), ValueError),
    (np.zeros(9), ValueError),
    ([0, 4, 1, 0, float("nan"), 0, 1, 1], ValueError),
    (np.array([0, 4, 1, 0, 0, np.inf, 1, 1.0]), ValueError),
    ("01234567", TypeError),
    (None, TypeError),
    (np.zeros((8, 1)), TypeError),
])
def test_bad_states_raise_and_leave_the_controller_usable(state, error):
    ctrl = slipmpc.Controller(PAPER)
    with pytest.raises(error):
        ctrl.step(0.0, state)
    assert ctrl.step(0.0, PAPER.task["initial_state"]).k == 0


@pytest.mark.parametrize("t,error", [(float("nan"), ValueError), (float("inf"), ValueError),
                                     ("0", TypeError), (None, TypeError)])
def test_bad_times_raise(t, error):
    with pytest.raises(error):
        slipmpc.Controller(PAPER).step(t, PAPER.task["initial_state"])


def test_wrong_constructor_argument_raises():
    with pytest.raises(TypeError):
        slipmpc.Controller("scenarios/paper-point.toml")  # type: ignore[arg-type]


def test_adaptive_command_reports_its_friction_estimate():
    adaptive = slipmpc.Scenario.load(scenario_path("paper-point-adaptive.toml"))
    ctrl = slipmpc.Controller(adaptive)
    f = ctrl.step(0.0, adaptive.task["initial_state"]).friction
    assert set(f) >= {"mu_dynamic", "mu_static_low", "planned"}
    assert f["planned"] == [0.6, 0.7]  # the prior ([robot]) before any observation


def rti_scenario(tmp_path):
    # The paper's file has an [mpc] table (brake_model): the key goes into it.
    text = re.sub(r"^\[mpc\].*$", lambda m: m.group(0) + '\nscheme = "rti"', PAPER_PATH.read_text(),
                  count=1, flags=re.M)
    path = tmp_path / "paper-point-rti.toml"
    path.write_text(text)
    return slipmpc.Scenario.load(path)


def test_rti_step_is_feedback_then_prepare(tmp_path):
    scenario = rti_scenario(tmp_path)
    by_step, by_hand = slipmpc.Controller(scenario), slipmpc.Controller(scenario)
    plant = slipmpc.Plant(scenario)
    steps = by_step.steps
    for k in range(steps):
        a = by_step.step(plant.time, plant.state)
        b = by_hand.feedback(plant.time, plant.state)
        prepared = by_hand.prepare()
        assert (a.alpha, list(a.torque), a.feedback) == (b.alpha, list(b.torque), b.feedback)
        # Step 0 is a converged step; every later one a feedback; the last has nothing to prepare.
        assert a.feedback == (k > 0)
        assert (prepared is None) == (k == steps - 1)
        plant.apply(a.phases)
    assert scenario.terminal_error(plant.state) < scenario.task["tolerance"]
