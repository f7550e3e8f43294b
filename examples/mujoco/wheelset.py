"""Any wheel set in MuJoCo, built from slipmpc's robot description (MODEL.md §6, §8).

The input is the document ``slipmpc robot FILE`` writes as ``robot.json`` (also
``slipmpc.Scenario.layout``): mass, yaw inertia, contacts with positions ``(a, b)`` from the
centre of mass, radii, headings and spin DOFs, casters, spin DOFs with their inertias, motors,
brakes and the floor. The paper's two-wheeler keeps its own builder (``robot.py``, unchanged);
this one follows the same recipe for any layout.

The model
---------
* The chassis moves in the plane on three joints (slide x, slide y, hinge z) whose origin is the
  centre of mass, so slipmpc's state ``[x, y, theta, vx, vy, omega, w_1 … w_D]`` is read off
  qpos/qvel directly. Its inertial element is placed so that the whole robot's centre of mass is
  that origin and its yaw inertia, with every light part below, is slipmpc's ``I``.
* Every contact hangs from the chassis at ``(a_i, b_i)`` on a light vertical slide (a "hub", mass
  ``LIGHT_FRACTION m``), loaded by a constant downward force: its static normal load ``N_i``;
  gravity is off. A sliding contact's normal force is inflated in MuJoCo's soft-contact model,
  which would throw a massive wheel into the air; the light slide keeps the mean normal force at
  ``N_i`` (MODEL.md §6). The loads are this module's own statics (:func:`static_loads`: the
  minimum-norm solution of the three equilibrium equations, MODEL.md §8), computed from the
  positions, not copied from the description, so a test can hold them against slipmpc's.
* A wheel spins on a hinge about its axle (the wheel body turned by its heading ``beta``; axis
  ``-y`` of the wheel frame, so that the contact point's slip has slipmpc's sign
  ``R(beta)^T [vx - omega b, vy + omega a] + [r w, 0]``), with the spin inertia of its DOF shared
  equally among the DOF's wheels, as a sphere of radius ``r`` (one contact point under the axle)
  in an explicit floor pair with ``condim = 3``.
* The wheels of one spin DOF (a side's chained wheels of a skid-steer) are coupled by stiff joint
  equalities (``<equality><joint polycoef="0 1 0 0 0">``: equal angles, hence equal rates), and
  one motor per DOF drives a fixed tendon over its wheels' hinges with coefficients ``1/n``: its
  control is the DOF's torque (split equally), its length rate the DOF's rate.
* A caster is a frictionless sphere (``condim = 1``) on its hub: load, no tangential force.
* Solver and friction as ``robot.py``: elliptic cones, ``impratio = 100``, 10 noslip iterations,
  Newton, stiff contacts (``solref`` time constant ``2 dt``) and deadbeat friction damping; each
  wheel pair's coefficient switched per step between the floor's ``mu_static`` (slip below a
  threshold) and ``mu_dynamic``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

#: Mass of each light part (hub, wheel) as a fraction of the robot's mass.
LIGHT_FRACTION = 1e-2
#: Inertia of a hub relative to the largest spin inertia.
LIGHT_INERTIA = 1e-3
#: Drawn radius of a caster relative to the smallest wheel radius (its size is not a model fact).
CASTER_RADIUS = 0.5


def static_loads(layout: dict) -> np.ndarray:
    """Each contact's static normal load (N): the minimum-norm solution of ``sum N_i = m g``,
    ``sum N_i a_i = 0``, ``sum N_i b_i = 0`` (MODEL.md §8; exact statics for three non-collinear
    contacts or fewer)."""
    p = np.array([c["position"] for c in layout["contacts"]], dtype=float)
    A = np.vstack([np.ones(len(p)), p[:, 0], p[:, 1]])
    rhs = np.array([layout["mass"] * layout["floor"]["gravity"], 0.0, 0.0])
    return np.linalg.pinv(A) @ rhs


def _dof_wheels(layout: dict) -> dict[str, list[int]]:
    """The contact indices of each spin DOF's wheels."""
    out: dict[str, list[int]] = {d["name"]: [] for d in layout["dofs"]}
    for i, c in enumerate(layout["contacts"]):
        if c["kind"] == "wheel":
            out[c["dof"]].append(i)
    return out


@dataclass
class Budget:
    """How the robot's mass and yaw inertia are shared between the chassis and the light parts."""

    m_light: float
    i_light: float
    m_chassis: float
    com_chassis: np.ndarray
    i_chassis: float
    spin: list  # per contact: the wheel's share of its DOF's spin inertia (0 for casters)


def budget(layout: dict) -> Budget:
    """The chassis' mass, CoM and yaw inertia that make the whole model's mass ``m``, CoM at the
    origin and yaw inertia ``I`` with the hubs and wheels at their positions."""
    m, yaw = layout["mass"], layout["yaw_inertia"]
    contacts = layout["contacts"]
    dof_inertia = {d["name"]: d["inertia"] for d in layout["dofs"]}
    wheels_of = _dof_wheels(layout)
    spin = [dof_inertia[c["dof"]] / len(wheels_of[c["dof"]]) if c["kind"] == "wheel" else 0.0 for c in contacts]
    m_light = LIGHT_FRACTION * m
    i_light = LIGHT_INERTIA * max(max(spin), 1e-12)
    parts = []  # (mass, position, own yaw inertia) of every light part
    for c, s in zip(contacts, spin):
        parts.append((m_light, np.array(c["position"], float), i_light))  # the hub
        if c["kind"] == "wheel":
            parts.append((m_light, np.array(c["position"], float), 0.5 * s))  # a disc: s/2 about z
    m_parts = sum(p[0] for p in parts)
    m_chassis = m - m_parts
    if m_chassis <= 0:
        raise ValueError(f"{layout['name']}: robot too light for {len(parts)} light parts")
    com = -sum(p[0] * p[1] for p in parts) / m_chassis
    i_parts = sum(p[0] * float(p[1] @ p[1]) + p[2] for p in parts)
    i_chassis = yaw - i_parts - m_chassis * float(com @ com)
    if i_chassis <= 0:
        raise ValueError(f"{layout['name']}: yaw inertia {yaw} too small for the light parts")
    return Budget(m_light, i_light, m_chassis, com, i_chassis, spin)


def mjcf(layout: dict, dt: float) -> str:
    """MJCF text of the robot ``layout`` (``robot.json``'s dict, SI units)."""
    b = budget(layout)
    contacts = layout["contacts"]
    loads = static_loads(layout)
    r_min = min(c["radius"] for c in contacts if c["kind"] == "wheel")
    mu = layout["floor"]["mu_dynamic"]
    bodies, pairs = [], []
    for i, (c, s) in enumerate(zip(contacts, b.spin)):
        a, bb = c["position"]
        if c["kind"] == "wheel":
            r = c["radius"]
            inner = f"""
        <body name="wheel{i}" euler="0 0 {c['heading']}">
          <joint name="spin{i}" type="hinge" axis="0 -1 0" damping="0"/>
          <inertial pos="0 0 0" mass="{b.m_light}" diaginertia="{0.5 * s} {s} {0.5 * s}"/>
          <geom name="tyre{i}" type="sphere" size="{r}" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
        </body>"""
            pairs.append(
                f'<pair name="contact{i}" geom1="floor" geom2="tyre{i}" condim="3" '
                f'friction="{mu} {mu} 0 0 0" solref="{2 * dt} 1" solreffriction="-1 {-1.0 / dt}"/>'
            )
        else:
            r = CASTER_RADIUS * r_min
            inner = f"""
        <geom name="tyre{i}" type="sphere" size="{r}" contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>"""
            pairs.append(f'<pair name="contact{i}" geom1="floor" geom2="tyre{i}" condim="1" solref="{2 * dt} 1"/>')
        bodies.append(f"""
      <body name="hub{i}" pos="{a} {bb} {r}">
        <joint name="lift{i}" type="slide" axis="0 0 1" damping="0"/>
        <inertial pos="0 0 0" mass="{b.m_light}" diaginertia="{b.i_light} {b.i_light} {b.i_light}"/>{inner}
      </body>""")
    tendons, equalities, actuators = [], [], []
    for d, (name, wheels) in enumerate(_dof_wheels(layout).items()):
        coef = 1.0 / len(wheels)
        joints = "".join(f'<joint joint="spin{i}" coef="{coef}"/>' for i in wheels)
        tendons.append(f'<fixed name="dof{d}">{joints}</fixed>')
        for i in wheels[1:]:
            equalities.append(f'<joint joint1="spin{i}" joint2="spin{wheels[0]}" polycoef="0 1 0 0 0" solref="{2 * dt} 1"/>')
        u_max = max(m["torque_limit"] for m in layout["motors"] if m["dof"] == name)
        actuators.append(f'<motor name="motor{d}" tendon="dof{d}" ctrllimited="true" ctrlrange="{-u_max} {u_max}"/>')
    nl = "\n    "
    return f"""<mujoco model="slipmpc-{layout['name']}">
  <compiler angle="radian"/>
  <option timestep="{dt}" gravity="0 0 0" cone="elliptic" impratio="100"
          noslip_iterations="10" solver="Newton" iterations="100" tolerance="1e-12"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="0"/>
    <body name="chassis" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="{b.com_chassis[0]} {b.com_chassis[1]} 0" mass="{b.m_chassis}" diaginertia="{b.i_chassis} {b.i_chassis} {b.i_chassis}"/>{''.join(bodies)}
    </body>
  </worldbody>
  <contact>
    {nl.join(pairs)}
  </contact>
  <tendon>
    {nl.join(tendons)}
  </tendon>
  <equality>
    {nl.join(equalities)}
  </equality>
  <actuator>
    {nl.join(actuators)}
  </actuator>
</mujoco>
""".replace("<equality>\n    \n  </equality>\n", "")


@dataclass
class Totals:
    """Running measures of a MuJoCo run."""

    #: ``∫ sum u_d² dt`` over the motor phases (N² m² s).
    motor_energy: float = 0.0
    #: First time each wheel grips (slip below the threshold), or None.
    first_grip: list = field(default_factory=list)


class WheelSetRobot:
    """The robot ``layout`` (``robot.json``'s dict) simulated by MuJoCo with slipmpc's state and
    input conventions: state ``[x, y, theta, vx, vy, omega, w_1 … w_D]``, one torque per spin DOF.

    ``slip_threshold``: slip speed (m/s) below which a wheel grips (``mu_s``); default
    ``1e-3 sqrt(g L)`` with ``L`` half the wheels' lateral extent.
    """

    def __init__(self, layout: dict, dt: float, slip_threshold: float | None = None):
        self.layout = layout
        self.dt = dt
        self.model = mujoco.MjModel.from_xml_string(mjcf(layout, dt))
        self.data = mujoco.MjData(self.model)
        self.contacts = layout["contacts"]
        self.wheels = [i for i, c in enumerate(self.contacts) if c["kind"] == "wheel"]
        self.dof_index = {d["name"]: k for k, d in enumerate(layout["dofs"])}
        self.n_dof = len(layout["dofs"])
        bs = [self.contacts[i]["position"][1] for i in self.wheels]
        half = 0.5 * (max(bs) - min(bs)) or max(self.contacts[i]["radius"] for i in self.wheels)
        g = layout["floor"]["gravity"]
        self.slip_threshold = slip_threshold if slip_threshold is not None else 1e-3 * math.sqrt(g * half)
        m = self.model
        self._q = {n: m.jnt_qposadr[m.joint(n).id] for n in ("x", "y", "yaw")}
        self._v = {n: m.jnt_dofadr[m.joint(n).id] for n in ("x", "y", "yaw")}
        self._lift_q = [m.jnt_qposadr[m.joint(f"lift{i}").id] for i in range(len(self.contacts))]
        self._lift_v = [m.jnt_dofadr[m.joint(f"lift{i}").id] for i in range(len(self.contacts))]
        self._spin_v = {i: m.jnt_dofadr[m.joint(f"spin{i}").id] for i in self.wheels}
        self._hubs = [m.body(f"hub{i}").id for i in range(len(self.contacts))]
        self._pairs = {i: m.pair(f"contact{i}").id for i in self.wheels}
        self._geoms = [m.geom(f"tyre{i}").id for i in range(len(self.contacts))]
        self.loads = static_loads(layout)
        self.totals = Totals(first_grip=[None] * len(self.wheels))

    # -- state ------------------------------------------------------------------------------------

    def reset(self, state) -> None:
        """Puts the robot at slipmpc state ``state``, contacts on the floor with the static
        penetration of their loads."""
        z = np.asarray(state, dtype=float)
        d = self.data
        mujoco.mj_resetData(self.model, d)
        c, s = math.cos(z[2] - z[5] * self.dt), math.sin(z[2] - z[5] * self.dt)
        d.qpos[self._q["x"]], d.qpos[self._q["y"]], d.qpos[self._q["yaw"]] = z[0], z[1], z[2]
        d.qvel[self._v["x"]] = c * z[3] - s * z[4]
        d.qvel[self._v["y"]] = s * z[3] + c * z[4]
        d.qvel[self._v["yaw"]] = z[5]
        for i in self.wheels:
            d.qvel[self._spin_v[i]] = z[6 + self.dof_index[self.contacts[i]["dof"]]]
        for k, n in enumerate(self.loads):
            d.xfrc_applied[self._hubs[k]] = [0, 0, -n, 0, 0, 0]
        self._settle()
        self.totals = Totals(first_grip=[None] * len(self.wheels))
        d.time = 0.0

    def _settle(self) -> None:
        """Lets the hubs sink to their static penetration with everything else frozen."""
        d = self.data
        saved_qpos, saved_qvel = d.qpos.copy(), d.qvel.copy()
        for _ in range(300):
            d.qvel[:] = 0.0
            mujoco.mj_step(self.model, d)
            lift = d.qpos[self._lift_q].copy()
            d.qpos[:] = saved_qpos
            d.qpos[self._lift_q] = lift
        d.qvel[:] = saved_qvel
        d.qvel[self._lift_v] = 0.0
        mujoco.mj_forward(self.model, d)

    def state(self) -> np.ndarray:
        """``[x, y, theta, vx, vy, omega, w_1 … w_D]``: the pose, the body-frame velocity of the
        CoM (in the frame the last step enforced the contacts in, as ``robot.py``), the yaw rate,
        each DOF's spin rate (the mean of its wheels')."""
        d = self.data
        th = d.qpos[self._q["yaw"]]
        th_c = th - d.qvel[self._v["yaw"]] * self.model.opt.timestep
        c, s = math.cos(th_c), math.sin(th_c)
        gx, gy = d.qvel[self._v["x"]], d.qvel[self._v["y"]]
        w = np.zeros(self.n_dof)
        n = np.zeros(self.n_dof)
        for i in self.wheels:
            k = self.dof_index[self.contacts[i]["dof"]]
            w[k] += d.qvel[self._spin_v[i]]
            n[k] += 1
        return np.concatenate([
            [d.qpos[self._q["x"]], d.qpos[self._q["y"]], th,
             c * gx + s * gy, -s * gx + c * gy, d.qvel[self._v["yaw"]]],
            w / np.maximum(n, 1),
        ])

    def slips(self, z=None) -> np.ndarray:
        """Each wheel's slip velocity in its wheel frame (MODEL.md §8), rows in wheel order."""
        z = self.state() if z is None else z
        out = np.zeros((len(self.wheels), 2))
        for k, i in enumerate(self.wheels):
            c = self.contacts[i]
            a, b = c["position"]
            u = np.array([z[3] - z[5] * b, z[4] + z[5] * a])
            cb, sb = math.cos(c["heading"]), math.sin(c["heading"])
            out[k] = [cb * u[0] + sb * u[1] + c["radius"] * z[6 + self.dof_index[c["dof"]]], -sb * u[0] + cb * u[1]]
        return out

    def normal_forces(self) -> np.ndarray:
        """Every contact's normal force now (N), in contact order."""
        out = np.zeros(len(self.contacts))
        f = np.zeros(6)
        for j in range(self.data.ncon):
            con = self.data.contact[j]
            for k, g in enumerate(self._geoms):
                if g in (con.geom1, con.geom2):
                    mujoco.mj_contactForce(self.model, self.data, j, f)
                    out[k] += f[0]
        return out

    def com(self) -> np.ndarray:
        """The whole model's centre of mass in the world (x, y)."""
        return self.data.subtree_com[self.model.body("chassis").id][:2].copy()

    @property
    def mass(self) -> float:
        return float(self.model.body_subtreemass[self.model.body("chassis").id])

    # -- input ------------------------------------------------------------------------------------

    def brake_torque(self, dof: int, w: float) -> float:
        """slipmpc's brake law ``-K_b clip(w, ±u_max/K_b)`` of the brake channel over ``dof``."""
        name = self.layout["dofs"][dof]["name"]
        brake = next(b for b in self.layout["brakes"] if name in b["dofs"])
        kb, u_max = brake["gain"], brake["torque_limit"]
        return -kb * min(max(w, -u_max / kb), u_max / kb)

    def step_torques(self, torque) -> None:
        """One physics step with DOF torques ``torque`` (N m), friction switched per wheel."""
        z = self.state()
        slip = np.hypot(*self.slips(z).T)
        floor = self.layout["floor"]
        for k, i in enumerate(self.wheels):
            mu = floor["mu_static"] if slip[k] < self.slip_threshold else floor["mu_dynamic"]
            self.model.pair_friction[self._pairs[i], 0:2] = mu
        self.data.ctrl[:] = torque
        mujoco.mj_step(self.model, self.data)
        slip = np.hypot(*self.slips().T)
        for k in range(len(self.wheels)):
            if self.totals.first_grip[k] is None and slip[k] < self.slip_threshold:
                self.totals.first_grip[k] = self.data.time

    def apply(self, phases) -> None:
        """Applies one interval's phases ``(duration, brake_on, torques)`` (one torque per DOF) at
        the physics rate, as ``robot.py`` does (time-weighted mean per physics step; fast PWM
        ``(…, duty, frequency)`` as its mean torque)."""
        total = sum(p[0] for p in phases)
        n = max(1, round(total / self.dt))
        bounds = np.cumsum([0.0] + [p[0] for p in phases])
        limits = np.array([max(m["torque_limit"] for m in self.layout["motors"] if m["dof"] == d["name"])
                           for d in self.layout["dofs"]])
        for j in range(n):
            a, b = j * self.dt, (j + 1) * self.dt
            z = self.state()
            u = np.zeros(self.n_dof)
            motor_sq = 0.0
            for phase, lo, hi in zip(phases, bounds[:-1], bounds[1:]):
                duty = 0.0 if phase[1] else (float(phase[3]) if len(phase) == 5 else 1.0)
                frac = max(0.0, min(b, hi) - max(a, lo)) / self.dt
                if frac <= 0.0:
                    continue
                brake = np.array([self.brake_torque(k, z[6 + k]) for k in range(self.n_dof)])
                tq = np.clip(np.asarray(phase[2], dtype=float), -limits, limits)
                u += frac * (duty * tq + (1.0 - duty) * brake)
                motor_sq += frac * duty * float(tq @ tq)
            self.step_torques(u)
            self.totals.motor_energy += motor_sq * self.dt

    @property
    def time(self) -> float:
        return self.data.time
