"""The controller and the plant on a wheel set (the Husky as the four-wheel skid-steer it is):
the controller's plan has the robot's sizes and names and reaches the point task on slipmpc's
plant; the Python plant is the Rust plant (`slipmpc simulate`'s trajectory, to 1e-12)."""

import csv
import subprocess

import numpy as np
import pytest

import slipmpc
from conftest import scenario_path

HUSKY_POINT = scenario_path("husky-point.toml")
HUSKY_SIMULATE = scenario_path("husky-simulate.toml")


def test_husky_controller_plans_with_the_robots_sizes_and_names():
    s = slipmpc.Scenario.load(HUSKY_POINT)
    assert s.layout["source"]["kind"] == "wheel_list"
    c = slipmpc.Controller(s)
    assert c.state_names == ["x", "y", "theta", "vx", "vy", "omega", "w_left", "w_right"]
    assert c.control_names == s.control_names and len(c.control_names) == c.nu == 3
    assert c.wheel_names == [w["name"] for w in s.layout["contacts"] if w["kind"] == "wheel"]
    z0 = s.task["initial_state"]
    cmd = c.step(0.0, z0)
    plan = cmd.plan
    n = s.task["intervals"]
    assert plan["states"].shape == (n + 1, c.nx) and plan["controls"].shape == (n, c.nu)
    # The plan starts at the measured state and ends at the target within the tolerance.
    np.testing.assert_allclose(plan["states"][0], z0, atol=1e-9)
    assert s.terminal_error_units(plan["states"][-1]) <= s.task["tolerance"]
    # Its controls respect the bounds: duties in [0, 1], torques within the limit.
    nb = len(s.layout["brakes"])
    assert ((plan["controls"][:, :nb] >= -1e-9) & (plan["controls"][:, :nb] <= 1 + 1e-9)).all()
    assert (np.abs(plan["controls"][:, nb:]) <= s.plant["torque_limit"] * (1 + 1e-9)).all()
    # The first phases span one step.
    assert sum(ph[0] for ph in cmd.phases) == pytest.approx(s.step, rel=1e-12)


def test_husky_closes_its_loop_on_our_plant():
    s = slipmpc.Scenario.load(HUSKY_POINT)
    plant, c = slipmpc.Plant(s), slipmpc.Controller(s)
    for _ in range(s.task["intervals"]):
        plant.apply(c.step(plant.time, plant.state).phases)
    assert plant.time == pytest.approx(s.task["horizon"], rel=1e-12)
    assert s.terminal_error_units(plant.state) <= s.task["tolerance"]
    assert abs(plant.energy_residual) < 1e-6


def test_wheel_set_plant_is_the_rust_plant(cli, tmp_path):
    # Opposite side torques from rest turn the Husky (read from its URDF) in place, in mixed
    # modes; the CLI's `simulate` writes the Rust plant's samples with every digit. 30 N m per side
    # is 15 per wheel, above the r mu_s N a / sqrt(a^2 + c^2) ~ 10.7 N m that static friction
    # holds (MODEL.md section 8 with mu_s = 0.7; 20 N m per side stays stuck).
    s = slipmpc.Scenario.load(HUSKY_SIMULATE)
    subprocess.run([cli, "simulate", str(HUSKY_SIMULATE), "--torque=-30,30", "--duration", "1",
                    "--out", str(tmp_path), "--quiet"], check=True)
    with open(tmp_path / "simulation.csv") as f:
        rows = list(csv.DictReader(f))
    plant = slipmpc.Plant(s)
    plant.apply([(1.0, False, (-30.0, 30.0))])
    traj = plant.trajectory()
    assert len(traj["t"]) == len(rows) > 100
    t = np.array([float(r["t"]) for r in rows])
    z = np.array([[float(r[name]) for name in s.state_names] for r in rows])
    np.testing.assert_allclose(traj["t"], t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj["state"], z, rtol=0, atol=1e-12)
    # It turns: the sides spin opposite ways (slip = v + r w: a negative rate drives forward) and the
    # body yaws clockwise, left side forward.
    assert plant.state[5] < -0.1 and plant.state[6] < 0 < plant.state[7]
    assert len(plant.events) > 0
    assert abs(plant.energy_residual) < 1e-6
