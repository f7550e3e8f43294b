"""A differential-drive robot in MuJoCo, built from a slipmpc scenario's robot (MODEL.md §6).

The model
---------
* The chassis moves in the plane on three joints (slide x, slide y, hinge z about the axle's centre,
  which is the centre of mass as in slipmpc's model). These joints are the frictionless support:
  no caster, no roll, no pitch. The chassis carries the translating mass ``m = m_b + 2 m_w`` (less
  the light parts below) and the yaw inertia ``I = I_b + 2 I_w`` of slipmpc's Eq. 1 (less the
  light parts' share).
* Each wheel hangs from the chassis on a light vertical slide (a "hub"), loaded by a constant
  downward force equal to its share of the weight, ``N = (m_b/2 + m_w) g``; gravity is off. A
  sliding contact's normal force is inflated in MuJoCo's soft-contact model, which would throw a
  massive wheel into the air; the light slide keeps the mean normal force at ``N``.
* The wheel spins on a hinge about the axle (axis ``-y`` so that the spin rate has slipmpc's sign:
  the contact point's slip is ``vx ± L omega + r w``), with spin inertia ``I_w + G² I_rotor``,
  driven by a torque actuator. Its contact geometry is a sphere of radius ``r`` (one contact point
  under the axle), in an explicit floor–wheel pair with ``condim = 3``.
* Solver: elliptic cones, ``impratio = 100``, 10 noslip iterations, the Newton solver; stiff
  contacts (``solref`` time constant ``2 dt``) and deadbeat friction damping (``b = 1/dt``).
* Friction: MuJoCo has one coefficient per contact. The pair's coefficient is switched before every
  physics step: ``mu_s`` while the wheel's slip speed is below a small threshold (it grips),
  ``mu_d`` otherwise (it slides).
* The brake: during a brake phase the actuator applies the brake law ``-K_b clip(w, ±u_max/K_b)``
  of the current spin rate, at every physics step.

The input of one control interval is slipmpc's list of phases ``(duration, brake_on, (u1, u2))``,
or ``(duration, False, (u1, u2), duty, frequency)`` for fast PWM (``realization = "fast_pwm"``).
Phase boundaries need not fall on the physics grid: each physics step applies the time-weighted
mean of the torques of the phases it overlaps, so a PWM duty cycle is realised exactly on average.
A 1 kHz physics step cannot resolve a 20 kHz switching: a fast-PWM phase applies, at every physics
step, its mean torque ``duty u + (1 - duty) u_brake(w)`` with the brake law of the current spin
rate, which MODEL.md §7 shows is the mean current (and torque) of an H-bridge in slow decay; the
switching only adds a ripple far above the physics rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

#: Mass of each light vertical part (hub, wheel) as a fraction of the robot's mass.
LIGHT_FRACTION = 1e-2
#: Inertia of a hub relative to the wheel's spin inertia.
LIGHT_INERTIA = 1e-3


def physics_step(h: float, dt_max: float = 1e-3) -> float:
    """The largest physics step <= ``dt_max`` that divides the control interval ``h``."""
    return h / math.ceil(h / dt_max - 1e-9)


def mjcf(robot: dict, dt: float) -> str:
    """MJCF text of the robot ``robot`` (a scenario's ``plant`` or ``robot`` dict, SI units)."""
    m_b, m_w = robot["body_mass"], robot["wheel_mass"]
    L, r = robot["half_track"], robot["wheel_radius"]
    spin = robot["wheel_inertia"] + robot.get("gear_ratio", 1.0) ** 2 * robot.get("rotor_inertia", 0.0)
    m_total = m_b + 2.0 * m_w
    yaw = robot["body_inertia"] + 2.0 * robot["wheel_inertia"]
    m_light = LIGHT_FRACTION * m_total
    i_light = LIGHT_INERTIA * spin
    # Each side carries a hub and a wheel of mass m_light at y = ±L; the wheel is a thin disc
    # (inertia spin/2 about its diameters), so it adds spin/2 to the yaw inertia.
    m_chassis = m_total - 4.0 * m_light
    i_chassis = yaw - 4.0 * m_light * L * L - 2.0 * (i_light + 0.5 * spin)
    if m_chassis <= 0 or i_chassis <= 0:
        raise ValueError("robot too light for the light vertical parts")
    u_max = robot["torque_limit"]

    def wheel(k: int, y: float) -> str:
        return f"""
      <body name="hub{k}" pos="0 {y} 0">
        <joint name="lift{k}" type="slide" axis="0 0 1" damping="0"/>
        <inertial pos="0 0 0" mass="{m_light}" diaginertia="{i_light} {i_light} {i_light}"/>
        <body name="wheel{k}">
          <joint name="spin{k}" type="hinge" axis="0 -1 0" damping="0"/>
          <inertial pos="0 0 0" mass="{m_light}" diaginertia="{0.5 * spin} {spin} {0.5 * spin}"/>
          <geom name="tyre{k}" type="sphere" size="{r}" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>"""

    pair = f'condim="3" friction="{robot["mu_dynamic"]} {robot["mu_dynamic"]} 0 0 0" ' \
           f'solref="{2 * dt} 1" solreffriction="{-1.0} {-1.0 / dt}"'
    return f"""<mujoco model="slipmpc-diff-drive">
  <option timestep="{dt}" gravity="0 0 0" cone="elliptic" impratio="100"
          noslip_iterations="10" solver="Newton" iterations="100" tolerance="1e-12"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="0"/>
    <body name="chassis" pos="0 0 {r}">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{m_chassis}" diaginertia="{i_chassis} {i_chassis} {i_chassis}"/>
      {wheel(1, -L)}
      {wheel(2, L)}
    </body>
  </worldbody>
  <contact>
    <pair name="contact1" geom1="floor" geom2="tyre1" {pair}/>
    <pair name="contact2" geom1="floor" geom2="tyre2" {pair}/>
  </contact>
  <actuator>
    <motor name="motor1" joint="spin1" ctrllimited="true" ctrlrange="{-u_max} {u_max}"/>
    <motor name="motor2" joint="spin2" ctrllimited="true" ctrlrange="{-u_max} {u_max}"/>
  </actuator>
</mujoco>
"""


@dataclass
class Totals:
    """Running measures of a MuJoCo run."""

    #: ``∫ u1² + u2² dt`` over the motor phases (N² m² s).
    motor_energy: float = 0.0
    #: First time each wheel grips (slip below the threshold), or None.
    first_grip: list = field(default_factory=lambda: [None, None])


class MujocoRobot:
    """The robot of ``robot`` (dict) simulated by MuJoCo, with slipmpc's state and input conventions.

    ``slip_threshold``: slip speed (m/s) below which a wheel grips (``mu_s``); default
    ``1e-3 sqrt(g L)``, i.e. 1e-3 in the robot's own velocity unit.
    """

    def __init__(self, robot: dict, dt: float, slip_threshold: float | None = None):
        self.robot = dict(robot)
        self.dt = dt
        self.model = mujoco.MjModel.from_xml_string(mjcf(robot, dt))
        self.data = mujoco.MjData(self.model)
        self.slip_threshold = (
            slip_threshold
            if slip_threshold is not None
            else 1e-3 * math.sqrt(robot["gravity"] * robot["half_track"])
        )
        jid = lambda name: self.model.joint(name).id
        self._qpos = {n: self.model.jnt_qposadr[jid(n)] for n in ("x", "y", "yaw", "lift1", "lift2", "spin1", "spin2")}
        self._qvel = {n: self.model.jnt_dofadr[jid(n)] for n in ("x", "y", "yaw", "lift1", "lift2", "spin1", "spin2")}
        self._hubs = [self.model.body("hub1").id, self.model.body("hub2").id]
        self._pairs = [self.model.pair("contact1").id, self.model.pair("contact2").id]
        self.normal_load = (0.5 * robot["body_mass"] + robot["wheel_mass"]) * robot["gravity"]
        self.totals = Totals()

    # -- state ------------------------------------------------------------------------------------

    def reset(self, state) -> None:
        """Puts the robot at slipmpc state ``[x, y, theta, vx, vy, omega, w1, w2]``, wheels on the
        floor with the static penetration of their load."""
        z = np.asarray(state, dtype=float)
        d, q, v = self.data, self._qpos, self._qvel
        mujoco.mj_resetData(self.model, d)
        # Velocities in the contact frame of `state()` (heading theta - omega dt).
        c, s = math.cos(z[2] - z[5] * self.dt), math.sin(z[2] - z[5] * self.dt)
        d.qpos[q["x"]], d.qpos[q["y"]], d.qpos[q["yaw"]] = z[0], z[1], z[2]
        d.qvel[v["x"]] = c * z[3] - s * z[4]
        d.qvel[v["y"]] = s * z[3] + c * z[4]
        d.qvel[v["yaw"]] = z[5]
        d.qvel[v["spin1"]], d.qvel[v["spin2"]] = z[6], z[7]
        for k in (0, 1):
            d.xfrc_applied[self._hubs[k]] = [0, 0, -self.normal_load, 0, 0, 0]
        self._settle()
        self.totals = Totals()
        d.time = 0.0

    def _settle(self) -> None:
        """Lets the hubs sink to their static penetration with the plane motion frozen."""
        d, q, v = self.data, self._qpos, self._qvel
        saved_qpos, saved_qvel = d.qpos.copy(), d.qvel.copy()
        for _ in range(200):
            d.qvel[:] = 0.0
            mujoco.mj_step(self.model, d)
            lift = [d.qpos[q["lift1"]], d.qpos[q["lift2"]]]
            d.qpos[:] = saved_qpos
            d.qpos[q["lift1"]], d.qpos[q["lift2"]] = lift
        d.qvel[:] = saved_qvel
        d.qvel[v["lift1"]] = d.qvel[v["lift2"]] = 0.0
        mujoco.mj_forward(self.model, d)

    def state(self) -> np.ndarray:
        """The state estimate ``[x, y, theta, vx, vy, omega, w1, w2]`` from qpos/qvel: the pose, the
        body-frame velocity of the axle's centre, the yaw rate, the wheels' spin rates."""
        d, q, v = self.data, self._qpos, self._qvel
        th = d.qpos[q["yaw"]]
        # The velocity in the frame in which the last step enforced the contacts: semi-implicit
        # Euler solved them at the step's start, heading th - omega dt (in the current frame a
        # rolling wheel would show the spurious lateral slip vx omega dt).
        th_contact = th - d.qvel[v["yaw"]] * self.model.opt.timestep
        c, s = math.cos(th_contact), math.sin(th_contact)
        gx, gy = d.qvel[v["x"]], d.qvel[v["y"]]
        return np.array([
            d.qpos[q["x"]], d.qpos[q["y"]], th,
            c * gx + s * gy, -s * gx + c * gy, d.qvel[v["yaw"]],
            d.qvel[v["spin1"]], d.qvel[v["spin2"]],
        ])

    def slip_speeds(self, z=None) -> np.ndarray:
        """``|v_r1|, |v_r2|``: the contact points' slip speeds of state ``z`` (slipmpc's Eq. 2)."""
        z = self.state() if z is None else z
        L, r = self.robot["half_track"], self.robot["wheel_radius"]
        s1 = math.hypot(z[3] + L * z[5] + r * z[6], z[4])
        s2 = math.hypot(z[3] - L * z[5] + r * z[7], z[4])
        return np.array([s1, s2])

    def normal_forces(self) -> np.ndarray:
        """The wheels' contact normal forces now (N)."""
        out = np.zeros(2)
        f = np.zeros(6)
        for i in range(self.data.ncon):
            con = self.data.contact[i]
            for k, name in enumerate(("tyre1", "tyre2")):
                if con.geom2 == self.model.geom(name).id or con.geom1 == self.model.geom(name).id:
                    mujoco.mj_contactForce(self.model, self.data, i, f)
                    out[k] += f[0]
        return out

    # -- input ------------------------------------------------------------------------------------

    def brake_torque(self, w: float) -> float:
        """slipmpc's brake law ``-K_b clip(w, ±u_max/K_b)``."""
        u_max, kb = self.robot["torque_limit"], self.robot["brake_gain"]
        return -kb * min(max(w, -u_max / kb), u_max / kb)

    def apply(self, phases) -> None:
        """Applies one interval's phases at the physics rate: ``(duration, brake_on, (u1, u2))``, or
        ``(duration, False, (u1, u2), duty, frequency)`` (fast PWM: its mean torque)."""
        total = sum(p[0] for p in phases)
        n = max(1, round(total / self.dt))
        bounds = np.cumsum([0.0] + [p[0] for p in phases])
        u_max = self.robot["torque_limit"]
        for j in range(n):
            a, b = j * self.dt, (j + 1) * self.dt
            z = self.state()
            u = np.zeros(2)
            motor_sq = 0.0
            for phase, lo, hi in zip(phases, bounds[:-1], bounds[1:]):
                brake_on, torque = phase[1], phase[2]
                # The share of the phase the motor drives: 1, 0 (brake) or a fast PWM's duty.
                duty = 0.0 if brake_on else (float(phase[3]) if len(phase) == 5 else 1.0)
                frac = max(0.0, min(b, hi) - max(a, lo)) / self.dt
                if frac <= 0.0:
                    continue
                brake = np.array([self.brake_torque(z[6]), self.brake_torque(z[7])])
                tq = np.clip(np.asarray(torque, dtype=float), -u_max, u_max)
                u += frac * (duty * tq + (1.0 - duty) * brake)
                motor_sq += frac * duty * float(tq @ tq)
            self._set_friction(z)
            self.data.ctrl[:] = u
            mujoco.mj_step(self.model, self.data)
            self.totals.motor_energy += motor_sq * self.dt
            self._record_grip()

    def _set_friction(self, z) -> None:
        """``mu_s`` for a gripping wheel, ``mu_d`` for a sliding one (MODEL.md §6)."""
        slip = self.slip_speeds(z)
        for k in (0, 1):
            mu = self.robot["mu_static"] if slip[k] < self.slip_threshold else self.robot["mu_dynamic"]
            self.model.pair_friction[self._pairs[k], 0:2] = mu

    def _record_grip(self) -> None:
        slip = self.slip_speeds()
        for k in (0, 1):
            if self.totals.first_grip[k] is None and slip[k] < self.slip_threshold:
                self.totals.first_grip[k] = self.data.time

    @property
    def time(self) -> float:
        return self.data.time
