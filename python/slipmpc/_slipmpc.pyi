"""Type stubs of the native module ``slipmpc._slipmpc`` (PyO3)."""

from __future__ import annotations

import os
from typing import Any, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: ``(duration [s], brake_on, (u1, u2) [N m])``: one piecewise-constant input of the plant, or
#: ``(duration [s], False, (u1, u2) [N m], duty, frequency [Hz])``: fast PWM (``[mpc] realization =
#: "fast_pwm"``), the drive on for the share ``duty`` of every period ``1/frequency``, the brake for
#: the rest; the plant integrates it as ``[plant] fast_pwm`` says (``"averaged"``: the mean torque
#: ``duty u + (1 - duty) u_brake(w)``; ``"pulsed"``: every pulse). Code that unpacks three items
#: keeps working for the other realisations.
Phase = Union[
    Tuple[float, bool, Tuple[float, float]],
    Tuple[float, bool, Tuple[float, float], float, float],
]
#: A state: a float64 array or a sequence of ``nx`` numbers named by ``Scenario.state_names``
#: (the paper's robot: ``[x, y, theta, vx, vy, omega, w1, w2]``).
StateLike = Union[npt.NDArray[np.float64], Sequence[float]]
PathLike = Union[str, os.PathLike[str]]

class Scenario:
    """A validated scenario (robot, task, cost, plant, closed loop, disturbances)."""

    @staticmethod
    def load(path: PathLike) -> Scenario:
        """Reads and validates a TOML scenario file. Raises OSError / ValueError."""
    @staticmethod
    def from_toml(text: str, path: str = "scenario.toml") -> Scenario:
        """Parses and validates scenario text; ``path`` names it in errors (and gives the name)."""
    @staticmethod
    def from_dict(table: dict[str, Any], path: str = "scenario.toml") -> Scenario:
        """Validates a nested dict shaped like the file (e.g. from ``tomllib.load``)."""
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def robot(self) -> dict[str, float]:
        """``[robot]``: the controller's model (SI)."""
    @property
    def plant(self) -> dict[str, float]:
        """The real robot: ``[robot]`` overridden by ``[plant]`` (SI)."""
    @property
    def task(self) -> dict[str, Any]:
        """initial_state, target, free, horizon, intervals, tolerance."""
    @property
    def cost(self) -> dict[str, Any]:
        """``[cost]`` with the defaults resolved for the robot (SI)."""
    @property
    def mpc(self) -> dict[str, Any]:
        """``[mpc]``: realization, warm_start, guard_ratio, adapt_friction, friction_margin."""
    @property
    def disturbance(self) -> dict[str, Any]: ...
    @property
    def step(self) -> float:
        """The control interval ``h = T / N`` (s)."""
    def terminal_error(self, state: StateLike) -> float:
        """``|z - z_f|`` over the task's non-free components (SI)."""
    def terminal_error_units(self, state: StateLike) -> float:
        """``|(z - z_f)/s|`` in the robot's units: what ``tolerance`` bounds (``success``)."""
    def to_dict(self) -> dict[str, Any]: ...
    @property
    def state_names(self) -> list[str]:
        """The robot's ``nx`` state names (the paper's: ``x y theta vx vy omega w1 w2``; a wheel
        set: ``w_<dof>`` for its spin rates)."""
    @property
    def control_names(self) -> list[str]:
        """The robot's ``nu`` control names (the paper's: ``alpha u1 u2``; a wheel set:
        ``alpha_<brake>`` then ``u_<motor>``)."""
    @property
    def wheel_names(self) -> list[str]:
        """The wheel contacts' names, in the robot's contact order (the paper's: ``1``, ``2``)."""
    @property
    def contact_names(self) -> list[str]:
        """Every contact's name (wheels and casters), in the robot's order."""
    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def layout(self) -> dict[str, Any]:
        """The plant's robot as ``slipmpc robot`` writes ``robot.json`` (mass, yaw inertia, CoM,
        contacts with positions, radii, headings and static loads, spin DOFs, motors, brakes,
        floor)."""

class Plant:
    """The exact event-driven hybrid plant of a scenario (its ``plant`` robot)."""

    def __init__(self, scenario: Scenario, state: StateLike | None = None) -> None:
        """ValueError for a robot the plant does not support yet (a wheel list or a URDF)."""
    @property
    def state_names(self) -> list[str]: ...
    @property
    def wheel_names(self) -> list[str]: ...
    def apply(self, phases: Sequence[Phase]) -> None:
        """Applies the phases in order (GIL released). ValueError / TypeError on bad phases."""
    @property
    def state(self) -> npt.NDArray[np.float64]:
        """``[x, y, theta, vx, vy, omega, w1, w2]``."""
    @property
    def time(self) -> float: ...
    @property
    def modes(self) -> tuple[str, str]:
        """``"rolling"`` or ``"sliding"`` per wheel."""
    @property
    def events(self) -> list[dict[str, Any]]:
        """Mode changes ``{t, wheel, from, to}`` as in ``summary.json``."""
    @property
    def quadratures(self) -> dict[str, Any]:
        """work_torque, work_friction, motor_effort, slip, motor_work since time 0."""
    @property
    def energy_residual(self) -> float: ...
    def trajectory(self) -> dict[str, npt.NDArray[Any]]:
        """Samples as arrays: t (n,), state (n, 8), torque (n, 2), brake_on (n,), rolling (n, 2)."""

class Command:
    """What one ``Controller.step`` decided."""

    @property
    def k(self) -> int:
        """Step index since construction or ``reset()``."""
    @property
    def t(self) -> float:
        """The time given to ``step`` (s)."""
    @property
    def alpha(self) -> float:
        """The relaxed alpha in [0, 1] (1: motors, 0: brake), before realisation."""
    @property
    def torque(self) -> npt.NDArray[np.float64]:
        """Motor torques ``[u1, u2]`` (N m)."""
    @property
    def phases(self) -> list[Phase]:
        """The interval's input for ``Plant.apply`` (PWM: motors for alpha h, then the brake)."""
    @property
    def plan(self) -> dict[str, npt.NDArray[np.float64]]:
        """``states`` (M + 1, 8) from the measured state, ``controls`` (M, 3) of (alpha, u1, u2)."""
    @property
    def status(self) -> str:
        """Solver status of the plan used, e.g. ``"converged"``."""
    @property
    def iterations(self) -> int: ...
    @property
    def solve_ms(self) -> float:
        """Wall time of this step's solves (ms)."""
    @property
    def step_ms(self) -> float:
        """Wall time of the Rust ``Controller.step`` (solves and bookkeeping), without the binding (ms)."""
    @property
    def objective(self) -> float:
        """Predicted cost of the plan in use."""
    @property
    def cold(self) -> bool: ...
    @property
    def fallback(self) -> bool: ...
    @property
    def friction(self) -> dict[str, Any] | None:
        """The friction estimate planned with (``[mpc] adapt_friction = true``)."""

class Controller:
    """The shrinking-horizon hybrid MPC of a scenario, as ``slipmpc run`` builds it."""

    def __init__(self, scenario: Scenario) -> None:
        """ValueError for a robot the optimiser does not support yet (a wheel list or a URDF)."""
    @property
    def state_names(self) -> list[str]: ...
    @property
    def control_names(self) -> list[str]: ...
    @property
    def wheel_names(self) -> list[str]: ...
    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    def step(self, t: float, state: StateLike) -> Command:
        """Plans from ``state`` measured at ``t`` (GIL released); RuntimeError after the last step."""
    def reset(self) -> None:
        """Forgets the run (step counter, plans, friction estimate)."""
    @property
    def steps(self) -> int | None:
        """The shrinking horizon's N (None for a receding horizon)."""
    @property
    def step_length(self) -> float:
        """The control interval h (s)."""

def solve(scenario: Scenario, out: PathLike | None = None) -> dict[str, Any]:
    """The open-loop solve (``slipmpc solve``); returns ``solution.json`` as a dict."""

def run(scenario: Scenario, out: PathLike | None = None, plots: bool = True) -> dict[str, Any]:
    """The closed loop on the exact plant (``slipmpc run``); returns ``summary.json`` as a dict."""
