"""slipmpc's controller driving a robot simulated by MuJoCo, side by side with slipmpc's own plant.

    python examples/mujoco/closed_loop.py scenarios/paper-point.toml [--seconds S] [--out DIR] [--mjcf]
        [--controller-robot ROBOT.toml]

Any scenario: the paper's two-wheel ``[robot]`` keys get `robot.py`'s model, a wheel list or a URDF
(``[[robot.wheel]]``, ``urdf = …``) the model `wheelset.py` builds from the scenario's robot
(``slipmpc.Scenario.layout``, the document ``slipmpc robot`` writes). ``--mjcf`` only writes the
MuJoCo model (``model.xml``) and prints its mass and static loads. A wheel set's controller plans
with the wheel set (``slipmpc.Controller`` takes any layout), e.g. the Husky as the four-wheel
skid-steer it is (``scenarios/husky-point.toml``).

``--controller-robot ROBOT.toml``: the controller plans with that file's ``[robot]`` table instead
(the task, cost and settings stay the scenario's), on the MuJoCo robot built from the scenario's
robot, e.g. the zoo's two-wheel-equivalent Husky (``scenarios/robots/husky.toml``) driving the
four-wheel MuJoCo Husky: the comparison of issue 24. A two-wheel controller's wheel 1 (at ``-L``)
is the plant's spin DOF whose wheels lie at negative ``b`` (the right side), wheel 2 the other;
its states and torques are permuted accordingly (plants and controllers of equal DOF count only).
Only the MuJoCo loop runs then (slipmpc's own plant of the other model is another engineer's
``run`` comparison).

Both loops use the same `slipmpc.Controller` (built from the scenario with ``[mpc] adapt_friction =
true`` for the paper's keys: MuJoCo's contact model is not slipmpc's, so the controller learns the
friction it meets; off for a wheel set, whose skid-steer turns the estimator misreads, see `load`)
at the scenario's rate ``h = T/N``:

* **MuJoCo**: the robot of `robot.py` (physics at >= 1 kHz, the largest step <= 1 ms dividing h);
  the controller sees the state estimate from qpos/qvel; the command's phases become actuator
  torques (the brake law during brake phases);
* **ours**: the exact event-driven `slipmpc.Plant`.

Reported for each: final error ``|z(T) - z_f|``, time until both wheels grip, motor energy
``∫ u1² + u2² dt`` (motor phases), the per-step solve time (median, max), the wall time and the
friction (mu_d, mu_s) the last step planned with. Writes
``results.json``, ``paths.csv`` and, when matplotlib is installed, ``paths.png`` to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import pathlib
import sys
import time

import numpy as np

import slipmpc

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from robot import MujocoRobot, mjcf as two_wheel_mjcf, physics_step  # noqa: E402
from wheelset import WheelSetRobot, mjcf as wheel_set_mjcf  # noqa: E402

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib  # type: ignore[no-redef]


#: The measured slip speed's resolution the friction estimator is told about (as a velocity noise
#: sigma), in the robot's velocity unit sqrt(g L). MuJoCo's soft contacts let a rolling wheel creep
#: (penetration, first-order time stepping): measured up to 5e-6 of the unit for the paper's robot
#: and 8e-5 for the Pioneer and the Jackal. An estimator that trusts every digit reads that creep
#: as sliding at a force below mu_s N, i.e. as a far lower mu_d (0.13 instead of 0.6 with 1e-5
#: here). The estimator's slip threshold is 5 sigma sqrt(2 + L^2 + r^2), about 7e-4 of the unit
#: for the small robots; a sliding wheel slips at 1e-2 and more.
SLIP_RESOLUTION = 1e-4


def load(path, adapt_friction: bool | None = None) -> slipmpc.Scenario:
    """The scenario file with ``[mpc] adapt_friction`` set and the measured body velocities'
    resolution declared as ``[disturbance] noise`` (which sets the friction estimator's slip
    threshold; the loops here add no noise).

    ``adapt_friction`` defaults to on for the paper's two-wheel keys and off for a wheel set: the
    controller's friction estimator reads an interval with the two-wheeler's contact model, and
    on the Husky's skid-steer turn (four wheels sliding sideways) it estimated mu_d = 1.06 for
    the floor's 0.6, on MuJoCo and on slipmpc's own plant alike, which wrecks both loops
    (final error 10 robot units against 0.006 with the declared friction)."""
    table = tomllib.loads(pathlib.Path(path).read_text())
    if adapt_friction is None:
        probe = slipmpc.Scenario.from_dict(table, str(path))
        adapt_friction = is_two_wheeler(probe)
    table.setdefault("mpc", {})["adapt_friction"] = adapt_friction
    scenario = slipmpc.Scenario.from_dict(table, str(path))
    lay = scenario.layout
    sigma = SLIP_RESOLUTION * math.sqrt(lay["floor"]["gravity"] * half_track(lay))
    table.setdefault("disturbance", {})["noise"] = [0, 0, 0, sigma, sigma, 0] + [0] * (scenario.nx - 6)
    return slipmpc.Scenario.from_dict(table, str(path))


def half_track(layout: dict) -> float:
    """Half the wheels' lateral extent (m): the paper's robot's L."""
    bs = [c["position"][1] for c in layout["contacts"] if c["kind"] == "wheel"]
    return 0.5 * (max(bs) - min(bs))


def is_two_wheeler(scenario: slipmpc.Scenario) -> bool:
    """The paper's two-wheel [robot] keys (robot.py's model) rather than a wheel set."""
    return scenario.layout["source"]["kind"] == "two_wheel"


def mujoco_robot(scenario: slipmpc.Scenario, dt: float):
    """The MuJoCo robot of the scenario's plant: robot.py's for the paper's keys, wheelset.py's
    for any other layout."""
    if is_two_wheeler(scenario):
        return MujocoRobot(scenario.plant, dt)
    return WheelSetRobot(scenario.layout, dt)


def mjcf_text(scenario: slipmpc.Scenario, dt: float) -> str:
    """The MJCF of the scenario's plant (see `mujoco_robot`)."""
    if is_two_wheeler(scenario):
        return two_wheel_mjcf(scenario.plant, dt)
    return wheel_set_mjcf(scenario.layout, dt)


def _steps(scenario: slipmpc.Scenario, seconds: float | None) -> int:
    n = scenario.task["intervals"]
    return n if seconds is None else min(n, max(1, round(seconds / scenario.step)))


def _summary(scenario, z, grip, motor_energy, solve_ms, wall, path, cmd, fallbacks=0) -> dict:
    both = None if None in grip else max(grip)
    return {
        "steps": len(solve_ms),
        "fallbacks": fallbacks,
        "planned_friction": None if cmd.friction is None else cmd.friction["planned"],
        "final_state": [float(v) for v in z],
        "final_error": scenario.terminal_error(z),
        # The success measure: the same error in the robot's units (tolerance bounds it).
        "final_error_units": scenario.terminal_error_units(z),
        "final_heading": float(z[2]),
        "final_speed": float(math.hypot(z[3], z[4])),
        "first_grip": grip,
        "both_grip": both,
        "motor_energy": motor_energy,
        "solve_ms_median": float(np.median(solve_ms)),
        "solve_ms_max": float(np.max(solve_ms)),
        "wall_s": wall,
        "path": path,
    }


def run_mujoco(scenario: slipmpc.Scenario, seconds: float | None = None) -> dict:
    """The closed loop on MuJoCo for the whole horizon (or its first ``seconds``)."""
    h = scenario.step
    robot = mujoco_robot(scenario, physics_step(h))
    robot.reset(scenario.task["initial_state"])
    ctrl = slipmpc.Controller(scenario)
    solve_ms, path, fallbacks = [], [(0.0, *robot.state()[:3])], 0
    start = time.perf_counter()
    for k in range(_steps(scenario, seconds)):
        cmd = ctrl.step(k * h, robot.state())
        solve_ms.append(cmd.solve_ms)
        fallbacks += bool(cmd.fallback)
        robot.apply(cmd.phases)
        path.append((robot.time, *robot.state()[:3]))
    wall = time.perf_counter() - start
    return _summary(scenario, robot.state(), list(robot.totals.first_grip),
                    robot.totals.motor_energy, solve_ms, wall, path, cmd, fallbacks)


def controller_scenario(scenario_path, robot_path, adapt_friction: bool | None = None) -> slipmpc.Scenario:
    """The scenario file with its ``[robot]`` (and ``[plant]``) replaced by ``robot_path``'s
    ``[robot]``: the controller's model for `run_mujoco_with` (declared noise as `load`)."""
    table = tomllib.loads(pathlib.Path(scenario_path).read_text())
    table["robot"] = tomllib.loads(pathlib.Path(robot_path).read_text())["robot"]
    table.pop("plant", None)
    if adapt_friction is None:  # as `load` decides for the plant's robot
        adapt_friction = is_two_wheeler(slipmpc.Scenario.load(scenario_path))
    table.setdefault("mpc", {})["adapt_friction"] = adapt_friction
    s = slipmpc.Scenario.from_dict(table, str(scenario_path))
    sigma = SLIP_RESOLUTION * math.sqrt(s.layout["floor"]["gravity"] * half_track(s.layout))
    table.setdefault("disturbance", {})["noise"] = [0, 0, 0, sigma, sigma, 0] + [0] * (s.nx - 6)
    return slipmpc.Scenario.from_dict(table, str(scenario_path))


def dof_order(plant: slipmpc.Scenario, controller: slipmpc.Scenario) -> list[int]:
    """For each of the controller's spin DOFs, the plant's DOF it drives: the DOFs of both robots
    sorted by their wheels' mean lateral position ``b`` (a two-wheeler's wheel 1 is at ``-L``)."""
    def by_side(layout: dict) -> list[int]:
        names = [d["name"] for d in layout["dofs"]]
        mean_b = [np.mean([c["position"][1] for c in layout["contacts"]
                           if c["kind"] == "wheel" and c["dof"] == n]) for n in names]
        return list(np.argsort(mean_b))
    p, c = by_side(plant.layout), by_side(controller.layout)
    if len(p) != len(c):
        raise ValueError(f"the controller's robot has {len(c)} spin DOFs, the plant's {len(p)}")
    order = [0] * len(c)
    for pk, ck in zip(p, c):
        order[ck] = int(pk)
    return order


def run_mujoco_with(scenario: slipmpc.Scenario, controller: slipmpc.Scenario,
                    seconds: float | None = None) -> dict:
    """The MuJoCo robot of ``scenario`` driven by the controller of ``controller`` (another robot
    model of the same task): states and torques mapped by `dof_order`."""
    h = scenario.step
    robot = mujoco_robot(scenario, physics_step(h))
    robot.reset(scenario.task["initial_state"])
    ctrl = slipmpc.Controller(controller)
    order = dof_order(scenario, controller)
    to_ctrl = lambda z: np.concatenate([z[:6], [z[6 + k] for k in order]])
    solve_ms, path, fallbacks = [], [(0.0, *robot.state()[:3])], 0
    start = time.perf_counter()
    for k in range(_steps(scenario, seconds)):
        cmd = ctrl.step(k * h, to_ctrl(robot.state()))
        solve_ms.append(cmd.solve_ms)
        fallbacks += bool(cmd.fallback)
        phases = []
        for ph in cmd.phases:
            tq = [0.0] * len(order)
            for ck, pk in enumerate(order):
                tq[pk] = ph[2][ck]
            phases.append((ph[0], ph[1], tuple(tq), *ph[3:]))
        robot.apply(phases)
        path.append((robot.time, *robot.state()[:3]))
    wall = time.perf_counter() - start
    return _summary(scenario, robot.state(), list(robot.totals.first_grip),
                    robot.totals.motor_energy, solve_ms, wall, path, cmd, fallbacks)


def run_ours(scenario: slipmpc.Scenario, seconds: float | None = None) -> dict:
    """The same loop on slipmpc's exact plant."""
    plant = slipmpc.Plant(scenario)
    ctrl = slipmpc.Controller(scenario)
    solve_ms, fallbacks = [], 0
    start = time.perf_counter()
    for _ in range(_steps(scenario, seconds)):
        cmd = ctrl.step(plant.time, plant.state)
        solve_ms.append(cmd.solve_ms)
        fallbacks += bool(cmd.fallback)
        plant.apply(cmd.phases)
    wall = time.perf_counter() - start
    grip = []
    for wheel in scenario.wheel_names:
        rolls = [e["t"] for e in plant.events if e["contact"] == wheel and e["to"] == "rolling"]
        grip.append(rolls[0] if rolls else None)
    traj = plant.trajectory()
    path = [(float(t), *map(float, z[:3])) for t, z in zip(traj["t"], traj["state"])]
    return _summary(scenario, plant.state, grip, sum(plant.quadratures["motor_effort"]),
                    solve_ms, wall, path, cmd, fallbacks)


def table(name: str, mj: dict, ours: dict, tolerance: float) -> str:
    fmt = lambda v, f: "never" if v is None else format(v, f)
    rows = [
        ("final error", "final_error", ".5f"),
        ("  in robot units", "final_error_units", ".5f"),
        ("final heading (rad)", "final_heading", ".4f"),
        ("final speed (m/s)", "final_speed", ".4f"),
        ("steps", "steps", "d"),
        ("fallbacks", "fallbacks", "d"),
        ("both wheels grip (s)", "both_grip", ".3f"),
        ("motor energy", "motor_energy", ".4g"),
        ("solve ms median", "solve_ms_median", ".2f"),
        ("solve ms max", "solve_ms_max", ".1f"),
        ("wall (s)", "wall_s", ".2f"),
    ]
    out = [f"{name} (tolerance {tolerance} in robot units)", f"{'':24}{'MuJoCo':>12}{'slipmpc plant':>16}"]
    out += [f"{label:24}{fmt(mj[key], f):>12}{fmt(ours[key], f):>16}" for label, key, f in rows]
    mu = lambda run: "-" if run["planned_friction"] is None else format(run["planned_friction"][0], ".3f")
    out.append(f"{'planned mu_d (last)':24}{mu(mj):>12}{mu(ours):>16}")
    return "\n".join(out)


def comparison(scenario, controller, mj: dict) -> str:
    """The MuJoCo loop of another controller model, as text."""
    fmt = lambda v, f: "never" if v is None else format(v, f)
    rows = [("final error", "final_error", ".5f"), ("  in robot units", "final_error_units", ".5f"),
            ("final heading (rad)", "final_heading", ".4f"), ("final speed (m/s)", "final_speed", ".4f"),
            ("steps", "steps", "d"), ("fallbacks", "fallbacks", "d"),
            ("motor energy", "motor_energy", ".4g"), ("solve ms median", "solve_ms_median", ".2f"),
            ("wall (s)", "wall_s", ".2f")]
    out = [f"{scenario.name} in MuJoCo, planned with {controller.layout['source']['kind']} robot "
           f"({len(controller.wheel_names)} wheels), tolerance {scenario.task['tolerance']} in robot units"]
    out += [f"{label:24}{fmt(mj[key], f):>12}" for label, key, f in rows]
    return "\n".join(out)


def write_outputs(out: pathlib.Path, scenario, mj: dict, ours: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    strip = lambda d: {k: v for k, v in d.items() if k != "path"}
    (out / "results.json").write_text(json.dumps(
        {"scenario": scenario.name, "tolerance": scenario.task["tolerance"],
         "mujoco": strip(mj), "slipmpc": strip(ours)}, indent=2))
    with open(out / "paths.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["plant", "t", "x", "y", "theta"])
        for name, run in (("mujoco", mj), ("slipmpc", ours)):
            w.writerows([name, *row] for row in run["path"])
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    for name, run, style in (("MuJoCo", mj, "-"), ("slipmpc plant", ours, "--")):
        p = np.array(run["path"])
        ax.plot(p[:, 1], p[:, 2], style, label=f"{name}: error {run['final_error']:.4f}")
    z0, zf = scenario.task["initial_state"], scenario.task["target"]
    ax.plot(z0[0], z0[1], "ko", label="start")
    ax.plot(zf[0], zf[1], "k*", markersize=12, label="target")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{scenario.name}: MuJoCo vs slipmpc's plant")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "paths.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", type=pathlib.Path)
    ap.add_argument("--seconds", type=float, default=None, help="simulate only this long")
    ap.add_argument("--out", type=pathlib.Path, default=None,
                    help="output folder [default: out/mujoco/<scenario name>]")
    ap.add_argument("--controller-robot", type=pathlib.Path, default=None,
                    help="plan with this robot file's [robot] (e.g. scenarios/robots/husky.toml) on the "
                         "MuJoCo robot of the scenario's; only the MuJoCo loop runs")
    ap.add_argument("--mjcf", action="store_true",
                    help="only write the MuJoCo model (model.xml) and print its mass and static loads")
    args = ap.parse_args(argv)
    scenario = load(args.scenario)
    out = args.out or pathlib.Path("out") / "mujoco" / scenario.name
    if args.mjcf:
        out.mkdir(parents=True, exist_ok=True)
        (out / "model.xml").write_text(mjcf_text(scenario, physics_step(scenario.step)))
        robot = mujoco_robot(scenario, physics_step(scenario.step))
        robot.reset(scenario.task["initial_state"])
        loads = ", ".join(f"{c['name']} {c['load']:.4f} N" for c in scenario.layout["contacts"])
        print(f"{scenario.name}: mass {scenario.layout['mass']:.6g} kg; static loads {loads}")
        print(f"wrote {out}/model.xml")
        return 0
    if args.controller_robot is not None:
        ctrl = controller_scenario(args.scenario, args.controller_robot)
        mj = run_mujoco_with(scenario, ctrl, args.seconds)
        print(comparison(scenario, ctrl, mj))
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(
            {"scenario": scenario.name, "controller_robot": str(args.controller_robot),
             "tolerance": scenario.task["tolerance"],
             "mujoco": {k: v for k, v in mj.items() if k != "path"}}, indent=2))
        print(f"wrote {out}/results.json")
        return 0
    mj, ours = run_mujoco(scenario, args.seconds), run_ours(scenario, args.seconds)
    print(table(scenario.name, mj, ours, scenario.task["tolerance"]))
    write_outputs(out, scenario, mj, ours)
    print(f"wrote {out}/{{results.json, paths.csv, paths.png}}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
