"""Plant: the analytic anchors of MODEL.md §2 through the binding, and bad inputs."""

import re
import math

import numpy as np
import pytest

import slipmpc
from conftest import scenario_path

PAPER = slipmpc.Scenario.load(scenario_path("paper-point.toml"))


def test_stick_time_is_analytic():
    # From rest with w1 = w2 = 1 and zero torque both wheels slide with friction mu_d N = 5.88 N
    # each: vx' = -5.88, r w' = -5.88 r^2 / I_w = -23.52, so the slip 4 + ... reaches zero at
    # t = 4 / 29.4 s, with vx = -0.8 and w = 0.2.
    plant = slipmpc.Plant(PAPER)
    plant.apply([(1.0, False, (0.0, 0.0))])
    events = plant.events
    assert [e["wheel"] for e in events] == [1, 2]
    for e in events:
        assert e["from"] == "sliding" and e["to"] == "rolling"
        assert e["t"] == pytest.approx(4.0 / 29.4, abs=1e-10)
    z = plant.state
    assert z.dtype == np.float64 and z.shape == (8,)
    assert z[3] == pytest.approx(-0.8, abs=1e-9) and z[6] == pytest.approx(0.2, abs=1e-9)
    # Then it rolls straight on at -0.8 m/s along its heading (theta = 1).
    s = -2.94 * (4 / 29.4) ** 2 - 0.8 * (1 - 4 / 29.4)
    assert z[0] == pytest.approx(s * math.cos(1.0), abs=1e-9)
    assert z[1] == pytest.approx(4.0 + s * math.sin(1.0), abs=1e-9)
    assert plant.time == 1.0 and plant.modes == ("rolling", "rolling")
    # Energy: the friction's work is the kinetic energy lost.
    q = plant.quadratures
    ke0, ke1 = 0.5 * 2 * 4.0, 0.5 * 2 * 0.8**2 + 0.5 * 8.5 * 0 + 2 * 0.5 * 4.0 * 0.2**2
    assert q["work_friction"] == pytest.approx(ke1 - ke0, abs=1e-9)
    assert abs(plant.energy_residual) < 1e-9


def test_brake_phase_applies_the_brake_law():
    # Rolling straight, brake on: u = -K_b w for |w| <= 3; the motor effort stays zero.
    plant = slipmpc.Plant(PAPER, state=[0, 0, 0, -0.8, 0, 0, 0.2, 0.2])
    assert plant.modes == ("rolling", "rolling")
    plant.apply([(0.5, True, (30.0, 30.0))])
    traj = plant.trajectory()
    assert traj["brake_on"].all()
    np.testing.assert_allclose(traj["torque"], -10.0 * traj["state"][:, 6:8], atol=1e-12)
    assert plant.quadratures["motor_effort"] == [0.0, 0.0]


def test_phases_accumulate_like_the_cli_simulate(tmp_path):
    a, b = slipmpc.Plant(PAPER), slipmpc.Plant(PAPER)
    a.apply([(0.05, False, (3.0, -2.0)), (0.05, True, (0.0, 0.0))])
    b.apply([(0.05, False, (3.0, -2.0))])
    b.apply([(0.05, True, (0.0, 0.0))])
    np.testing.assert_array_equal(a.state, b.state)


BAD_PHASES = [
    ([(-0.1, False, (0.0, 0.0))], ValueError),
    ([(float("nan"), False, (0.0, 0.0))], ValueError),
    ([(0.1, False, (float("inf"), 0.0))], ValueError),
    ([(0.1, False, (1.0,))], ValueError),
    ([(0.1, False)], ValueError),
    ([(0.1, "yes", (0.0, 0.0))], TypeError),
    ([("0.1", False, (0.0, 0.0))], TypeError),
    ((0.1, False, (0.0, 0.0)), TypeError),
    ([0.1], TypeError),
    (None, TypeError),
]


@pytest.mark.parametrize("phases,error", BAD_PHASES)
def test_bad_phases_raise_and_change_nothing(phases, error):
    plant = slipmpc.Plant(PAPER)
    before = plant.state.copy()
    with pytest.raises(error):
        plant.apply(phases)
    np.testing.assert_array_equal(plant.state, before)
    assert plant.time == 0.0


@pytest.mark.parametrize("state,error", [
    (np.zeros(7), ValueError),
    (np.zeros(9), ValueError),
    ([0, 0, 0, 0, float("nan"), 0, 0, 0], ValueError),
    (np.full(8, np.inf), ValueError),
    ("01234567", TypeError),
    ({"x": 0}, TypeError),
    (np.zeros((2, 8)), TypeError),
])
def test_bad_states_raise(state, error):
    with pytest.raises(error):
        slipmpc.Plant(PAPER, state=state)


def test_states_of_other_dtypes_and_layouts_are_accepted():
    z = np.array([0.0, 4.0, 1.0, 0, 0, 0, 1.0, 1.0])
    for view in (z.astype(np.float32), z.tolist(), tuple(z), np.repeat(z, 2)[::2]):
        np.testing.assert_allclose(slipmpc.Plant(PAPER, state=view).state, z, rtol=1e-7)


def test_fast_pwm_phase_is_the_mean_torque_and_the_controller_emits_it():
    # A fast-PWM phase (duration, False, torque, duty, frequency) on the averaged plant: from a
    # wheel spin with the brake unsaturated (|w| < u_max / K_b = 3) the mean torque is
    # duty * u + (1 - duty) * (-K_b w); at duty 1 it is the motor phase, at duty 0 the brake phase.
    z0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0]
    for duty, plain in [(1.0, (0.2, False, (3.0, -2.0))), (0.0, (0.2, True, (0.0, 0.0)))]:
        a, b = slipmpc.Plant(PAPER, z0), slipmpc.Plant(PAPER, z0)
        a.apply([(0.2, False, (3.0, -2.0), duty, 20000.0)])
        b.apply([plain])
        assert np.array_equal(a.state, b.state)
    half = slipmpc.Plant(PAPER, z0)
    half.apply([(0.2, False, (3.0, -2.0), 0.5, 20000.0)])
    assert abs(half.energy_residual) < 1e-9
    # Bad duties and frequencies raise.
    for bad in [(0.1, False, (0.0, 0.0), 1.5, 2e4), (0.1, False, (0.0, 0.0), 0.5, 0.0),
                (0.1, True, (0.0, 0.0), 0.5, 2e4)]:
        with pytest.raises(ValueError):
            half.apply([bad])
    # The controller's fast-PWM command is one such phase over the interval.
    text = re.sub(r"^\[mpc\].*$", lambda m: m.group(0) + '\nrealization = "fast_pwm"',
                  open(scenario_path("paper-point.toml")).read(), count=1, flags=re.M)
    s = slipmpc.Scenario.from_toml(text, "fast.toml")
    cmd = slipmpc.Controller(s).step(0.0, s.task["initial_state"])
    ph = cmd.phases
    assert sum(p[0] for p in ph) == pytest.approx(0.1)
    if 0.0 < cmd.alpha < 1.0:
        assert len(ph) == 1 and len(ph[0]) == 5
        assert ph[0][3] == pytest.approx(cmd.alpha) and ph[0][4] == 20000.0
