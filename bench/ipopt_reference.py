#!/usr/bin/env python3
"""CasADi + IPOPT reference implementation of the embedded OCP of MODEL.md §3, timed.

Builds exactly the NLP that slipmpc's smooth transcription solves (src/ocp/smooth.rs):

* variables, in slipmpc's order, x = [u_0, z_1, u_1, z_2, ..., u_{N-1}, z_N] with u_j = (alpha_j, u1_j,
  u2_j), alpha in [0, 1], u1, u2 in [-30, 30]; z_0 is the measured state (a parameter);
* midpoint defects c_j = (z_{j+1} - z_j)/h - f(z_mid, u_j), z_mid = (z_j + z_{j+1})/2, with the smooth
  friction law F_i = -mu_d N v_ri / sqrt(|v_ri|^2 + eps^2), eps = 1e-3, and the embedded torque
  tau_i = alpha u_i + (1 - alpha) u_brake(w_i,mid), u_brake(w) = -K_b clip(w, -u_max/K_b, u_max/K_b);
* cost J = c0 sum_{non-free} (z_N - z_f)^2 + sum_j h alpha_j (c1 u1_j^2 + c2 u2_j^2)
  + c3 sum_j h (S(z_j) + S(z_{j+1}))/2 (trapezoid, including the constant S(z_0) term);
* the paper's scheme: penalty stages c4 = 1, 10, 100, 1e3, 1e4 minimising J + c4 sum_j h |c_j|^2
  (bounds only), each warm-starting the next from the previous primal-dual solution, then the hard
  stage with c_j = 0 as equality constraints, started from the last penalty solution and the
  multipliers it implies (lambda = 2 c4 h c).

Timings (wall clock of the solver calls; building the CasADi functions is setup and not timed):

* cold: the whole scheme of task 1 (N = 80) and task 2 (N = 50, x free) from the zero guess;
* warm: the hard stage of task 1 shifted by one interval (N = 79 on [0.1, 8], z_0 = the planned z_1),
  from the shifted primal-dual solution, like one warm MPC step.

Prints one JSON document on stdout (diagnostics on stderr). Needs `pip install casadi`; optional,
outside CI. `slipmpc bench --ipopt` runs it and compares with its own figures.

Usage: python3 bench/ipopt_reference.py [--repeat K] [--warm-repeat K]
"""

import argparse
import json
import math
import statistics
import sys
import time

try:
    import casadi as ca
except ImportError:  # pragma: no cover - reported to the caller
    print(json.dumps({"error": "casadi is not importable (pip install casadi)"}))
    sys.exit(2)

# --- MODEL.md §1: the paper's robot -------------------------------------------------------------
BODY_MASS, WHEEL_MASS = 1.0, 0.5
L, R = 1.0, 4.0
BODY_INERTIA, WHEEL_INERTIA = 0.5, 4.0
MU_D, GRAVITY = 0.6, 9.8
U_MAX, K_B = 30.0, 10.0
M = BODY_MASS + 2.0 * WHEEL_MASS  # 2
I_YAW = BODY_INERTIA + 2.0 * WHEEL_INERTIA  # 8.5
NORMAL = (0.5 * BODY_MASS + WHEEL_MASS) * GRAVITY  # 9.8 per wheel
SLIDING = MU_D * NORMAL  # 5.88
W_SAT = U_MAX / K_B  # 3

# --- MODEL.md §3: cost weights and numerics ------------------------------------------------------
C0, C1, C2, C3 = 1e4, 0.3, 0.3, 1.0
EPS = 1e-3
SCHEDULE = [1.0, 10.0, 100.0, 1e3, 1e4]
NX, NU = 8, 3

TASK1 = dict(
    name="task1",
    intervals=80,
    horizon=8.0,
    z0=[0.0, 4.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0],
    target=[0.0] * 8,
    free=[False] * 8,
)
TASK2 = dict(
    name="task2",
    intervals=50,
    horizon=8.0,
    z0=[0.0, 1.0, 1.0, 0.0, 0.0, 0.0, -1.0, -2.0],
    target=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.25, -0.25],
    free=[True] + [False] * 7,
)


def slip_velocities(z):
    """[v_r1, v_r2], v_r1 = [vx + L w + r w1, vy], v_r2 = [vx - L w + r w2, vy] (src/model/dynamics.rs)."""
    vx, vy, om, w1, w2 = z[3], z[4], z[5], z[6], z[7]
    return [vx + L * om + R * w1, vy], [vx - L * om + R * w2, vy]


def slip_cost(z):
    """S(z) = |v_r1|^2 + |v_r2|^2."""
    a, b = slip_velocities(z)
    return a[0] ** 2 + a[1] ** 2 + b[0] ** 2 + b[1] ** 2


def brake_torque(w):
    """-K_b w saturated at +-u_max (Eq. 8), as a clip: -K_b clip(w, -3, 3)."""
    return -K_B * ca.fmin(ca.fmax(w, -W_SAT), W_SAT)


def smooth_friction(v):
    s = -SLIDING / ca.sqrt(v[0] ** 2 + v[1] ** 2 + EPS**2)
    return [v[0] * s, v[1] * s]


def vector_field(z, u):
    """Eq. 1 with the smooth friction law and the embedded torque (model::smooth_dynamics)."""
    alpha, u1, u2 = u[0], u[1], u[2]
    theta, vx, vy, om, w1, w2 = z[2], z[3], z[4], z[5], z[6], z[7]
    tau1 = alpha * u1 + (1.0 - alpha) * brake_torque(w1)
    tau2 = alpha * u2 + (1.0 - alpha) * brake_torque(w2)
    v1, v2 = slip_velocities(z)
    f1, f2 = smooth_friction(v1), smooth_friction(v2)
    s, c = ca.sin(theta), ca.cos(theta)
    return ca.vertcat(
        vx * c - vy * s,
        vx * s + vy * c,
        om,
        om * vy + (f1[0] + f2[0]) / M,
        -om * vx + (f1[1] + f2[1]) / M,
        (f1[0] - f2[0]) * L / I_YAW,
        (tau1 + f1[0] * R) / WHEEL_INERTIA,
        (tau2 + f2[0] * R) / WHEEL_INERTIA,
    )


class Ocp:
    """The transcription of one task with N intervals; z_0 and c4 are parameters."""

    def __init__(self, task, intervals=None, horizon=None, penalty_tol=1e-4, last_max_iter=30):
        self.task = task
        self.n = intervals or task["intervals"]
        self.horizon = horizon or task["horizon"]
        n = self.n
        h = self.horizon / n
        self.h = h
        stride = NU + NX
        x = ca.SX.sym("x", stride * n)
        z0 = ca.SX.sym("z0", NX)
        c4 = ca.SX.sym("c4")
        nodes = [z0] + [x[stride * j + NU : stride * (j + 1)] for j in range(n)]
        controls = [x[stride * j : stride * j + NU] for j in range(n)]
        defects = []
        motor = 0
        slip = 0
        for j in range(n):
            zj, zn, u = nodes[j], nodes[j + 1], controls[j]
            zmid = 0.5 * (zj + zn)
            defects.append((zn - zj) / h - vector_field(zmid, u))
            motor += h * u[0] * (C1 * u[1] ** 2 + C2 * u[2] ** 2)
        for j in range(n + 1):
            w = 0.5 * h if j in (0, n) else h
            slip += w * slip_cost(nodes[j])
        slip = C3 * slip
        terminal = 0
        for i in range(NX):
            if not task["free"][i]:
                terminal += (nodes[n][i] - task["target"][i]) ** 2
        terminal = C0 * terminal
        g = ca.vertcat(*defects)
        cost = terminal + motor + slip
        self.g_fun = ca.Function("g", [x, z0], [g])
        self.cost_fun = ca.Function("J", [x, z0], [cost])
        lbx, ubx = [], []
        for _ in range(n):
            lbx += [0.0, -U_MAX, -U_MAX] + [-math.inf] * NX
            ubx += [1.0, U_MAX, U_MAX] + [math.inf] * NX
        self.lbx, self.ubx = lbx, ubx
        self.nx = stride * n
        self.ng = NX * n
        base = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
        }
        # Penalty stages: bounds only, c4 a parameter; loose like slipmpc's (tolerance 1e-4 on the
        # overall, dual and complementarity errors, 200 iterations, the last (c4 = 1e4, ill-conditioned)
        # stage capped at 30 iterations: it only warm-starts the hard stage).
        pen = {
            **base,
            "ipopt.tol": penalty_tol,
            "ipopt.dual_inf_tol": penalty_tol,
            "ipopt.compl_inf_tol": penalty_tol,
            "ipopt.max_iter": 200,
        }
        pen_nlp = {"x": x, "p": ca.vertcat(z0, c4), "f": cost + c4 * h * ca.sumsqr(g)}
        self.penalty = ca.nlpsol("penalty", "ipopt", pen_nlp, pen)
        self.penalty_warm = ca.nlpsol(
            "penalty_warm", "ipopt", pen_nlp, {**pen, **warm_options(1e-1)}
        )
        self.penalty_last = ca.nlpsol(
            "penalty_last",
            "ipopt",
            pen_nlp,
            {**pen, **warm_options(1e-1), "ipopt.max_iter": last_max_iter},
        )
        # Hard stage: IPOPT's default tolerance 1e-8 plus slipmpc's absolute ones (constraint violation
        # 1e-9, dual infeasibility and complementarity 1e-6).
        hard = {
            **base,
            "ipopt.tol": 1e-8,
            "ipopt.constr_viol_tol": 1e-9,
            "ipopt.dual_inf_tol": 1e-6,
            "ipopt.compl_inf_tol": 1e-6,
            "ipopt.max_iter": 500,
        }
        self.hard = ca.nlpsol(
            "hard", "ipopt", {"x": x, "p": z0, "f": cost, "g": g}, {**hard, **warm_options(1e-1)}
        )
        # The MPC warm step: small initial barrier parameter, as slipmpc's warm plan (mu_0 = 1e-4).
        self.hard_mpc = ca.nlpsol(
            "hard_mpc", "ipopt", {"x": x, "p": z0, "f": cost, "g": g}, {**hard, **warm_options(1e-4)}
        )

    def scheme(self, z0):
        """The full scheme from the zero guess; returns (solution dict, per-stage report, seconds)."""
        stages = []
        t0 = time.perf_counter()
        xk = [0.0] * self.nx
        lam_x = [0.0] * self.nx
        for k, c4 in enumerate(SCHEDULE):
            if k == 0:
                solver = self.penalty
            elif k + 1 == len(SCHEDULE):
                solver = self.penalty_last
            else:
                solver = self.penalty_warm
            s = time.perf_counter()
            sol = solver(
                x0=xk, lam_x0=lam_x, lbx=self.lbx, ubx=self.ubx, p=list(z0) + [c4]
            )
            dt = time.perf_counter() - s
            st = solver.stats()
            stages.append(
                dict(c4=c4, iterations=st["iter_count"], status=st["return_status"], ms=dt * 1e3)
            )
            xk = sol["x"]
            lam_x = sol["lam_x"]
        # Implied multipliers of the last penalty stage: lambda = 2 c4 h c(x).
        lam_g = 2.0 * SCHEDULE[-1] * self.h * self.g_fun(xk, z0)
        s = time.perf_counter()
        sol = self.hard(
            x0=xk, lam_x0=lam_x, lam_g0=lam_g, lbx=self.lbx, ubx=self.ubx, lbg=0, ubg=0, p=z0
        )
        dt = time.perf_counter() - s
        st = self.hard.stats()
        stages.append(
            dict(c4="hard", iterations=st["iter_count"], status=st["return_status"], ms=dt * 1e3)
        )
        total = time.perf_counter() - t0
        return sol, stages, total, st["success"]

    def warm_hard(self, z0, x0, lam_g0, lam_x0):
        s = time.perf_counter()
        sol = self.hard_mpc(
            x0=x0, lam_x0=lam_x0, lam_g0=lam_g0, lbx=self.lbx, ubx=self.ubx, lbg=0, ubg=0, p=z0
        )
        dt = time.perf_counter() - s
        st = self.hard_mpc.stats()
        return sol, st["iter_count"], dt, st["success"]

    def max_defect(self, x, z0):
        return float(ca.mmax(ca.fabs(self.g_fun(x, z0))))


def warm_options(mu_init):
    return {
        "ipopt.warm_start_init_point": "yes",
        "ipopt.mu_init": mu_init,
        "ipopt.warm_start_bound_push": 1e-6,
        "ipopt.warm_start_bound_frac": 1e-6,
        "ipopt.warm_start_slack_bound_push": 1e-6,
        "ipopt.warm_start_slack_bound_frac": 1e-6,
        "ipopt.warm_start_mult_bound_push": 1e-6,
    }


def summary(values):
    return dict(
        median=statistics.median(values), min=min(values), max=max(values), samples=len(values)
    )


def cold_case(task, repeat, args):
    ocp = Ocp(task, penalty_tol=args.penalty_tol, last_max_iter=args.last_max_iter)
    times, last = [], None
    for _ in range(repeat):
        sol, stages, total, ok = ocp.scheme(task["z0"])
        times.append(total * 1e3)
        last = (sol, stages, ok)
    sol, stages, ok = last
    x = sol["x"]
    return ocp, sol, dict(
        name=task["name"],
        intervals=ocp.n,
        objective=float(ocp.cost_fun(x, task["z0"])),
        max_defect=ocp.max_defect(x, task["z0"]),
        converged=bool(ok),
        iterations=sum(s["iterations"] for s in stages),
        stages=stages,
        ms=summary(times),
    )


def warm_case(ocp1, sol1, repeat):
    """Task 1 shifted by one interval, from the shifted primal-dual solution."""
    stride = NU + NX
    x = [float(v) for v in ca.vertsplit(sol1["x"])]
    lam_g = [float(v) for v in ca.vertsplit(sol1["lam_g"])]
    lam_x = [float(v) for v in ca.vertsplit(sol1["lam_x"])]
    z1 = x[NU:stride]
    n = ocp1.n - 1
    ocp = Ocp(TASK1, intervals=n, horizon=ocp1.horizon - ocp1.h)
    x0, lg0, lx0 = x[stride:], lam_g[NX:], lam_x[stride:]
    times, iters, last = [], None, None
    for _ in range(repeat):
        sol, it, dt, ok = ocp.warm_hard(z1, x0, lg0, lx0)
        times.append(dt * 1e3)
        iters, last = it, (sol, ok)
    sol, ok = last
    return dict(
        name="warm_shifted_task1",
        intervals=n,
        objective=float(ocp.cost_fun(sol["x"], z1)),
        max_defect=ocp.max_defect(sol["x"], z1),
        converged=bool(ok),
        iterations=iters,
        ms=summary(times),
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5, help="repetitions of each cold scheme (default 5)")
    ap.add_argument("--warm-repeat", type=int, default=20, help="repetitions of the warm step (default 20)")
    ap.add_argument("--penalty-tol", type=float, default=1e-4,
                    help="tolerance of the penalty stages (default 1e-4, slipmpc's)")
    ap.add_argument("--last-max-iter", type=int, default=30,
                    help="iteration limit of the c4 = 1e4 stage (default 30, slipmpc's)")
    args = ap.parse_args()
    if args.repeat < 1 or args.warm_repeat < 1:
        ap.error("repetitions must be at least 1")
    print(f"casadi {ca.__version__}: building and solving ...", file=sys.stderr)
    ocp1, sol1, cold1 = cold_case(TASK1, args.repeat, args)
    print(f"task1: J = {cold1['objective']:.6f}, {cold1['iterations']} iterations, "
          f"median {cold1['ms']['median']:.1f} ms", file=sys.stderr)
    _, _, cold2 = cold_case(TASK2, args.repeat, args)
    print(f"task2: J = {cold2['objective']:.6f}, {cold2['iterations']} iterations, "
          f"median {cold2['ms']['median']:.1f} ms", file=sys.stderr)
    warm = warm_case(ocp1, sol1, args.warm_repeat)
    print(f"warm step: {warm['iterations']} iterations, median {warm['ms']['median']:.2f} ms",
          file=sys.stderr)
    doc = dict(
        tool="casadi+ipopt",
        casadi=ca.__version__,
        linear_solver="mumps",
        repeat=args.repeat,
        warm_repeat=args.warm_repeat,
        penalty_tol=args.penalty_tol,
        last_max_iter=args.last_max_iter,
        cold=[cold1, cold2],
        warm=warm,
    )
    json.dump(doc, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
