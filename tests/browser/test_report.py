"""The interactive report in a real headless browser (Debian's chromium over the DevTools pipe).

Run from the repository root after `cargo build --release`:

    python3 -m unittest discover -s tests/browser -v

(`.ci/run` does.) Skipped, with a message, when no chromium is installed. SLIPMPC_BIN overrides
the binary (default target/release/slipmpc). The load time is measured and printed, never
asserted (timings are measurements, not tests).
"""

import csv
import json
import math
import re
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(__file__))
from cdp import Browser, find_chromium  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BIN = os.environ.get("SLIPMPC_BIN", os.path.join(ROOT, "target", "release", "slipmpc"))
CHROMIUM = find_chromium()
NASTY = "</script><script>window.pwned = 1</script><!-- & \u2028"


def slipmpc(*args):
    r = subprocess.run([BIN, *args], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"slipmpc {' '.join(args)} failed: {r.stderr}")
    return r.stdout


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def interp(rows, t, key):
    """Column `key` at time t, linear between the samples around t (independent of the page)."""
    ts = [float(r["t"]) for r in rows]
    if t <= ts[0]:
        return float(rows[0][key])
    if t >= ts[-1]:
        return float(rows[-1][key])
    i = max(k for k in range(len(ts)) if ts[k] <= t)
    f = (t - ts[i]) / (ts[i + 1] - ts[i])
    return float(rows[i][key]) + f * (float(rows[i + 1][key]) - float(rows[i][key]))


def pose_at(rows, t):
    return interp(rows, t, "x"), interp(rows, t, "y"), interp(rows, t, "theta")


SET_TIME = """(() => {{
  const s = document.getElementById("slider");
  s.value = {t!r};
  s.dispatchEvent(new Event("input", {{ bubbles: true }}));
  return Number(document.body.dataset.t);
}})()"""

# The robot's origin and heading on screen, and the world-to-screen map, from the DOM.
READ_ROBOT = """(() => {
  const r = document.getElementById("robot").getScreenCTM();
  const w = document.getElementById("world").getScreenCTM();
  return { robot: [r.a, r.b, r.c, r.d, r.e, r.f], world: [w.a, w.b, w.c, w.d, w.e, w.f] };
})()"""


def to_screen(m, x, y):
    a, b, c, d, e, f = m
    return a * x + c * y + e, b * x + d * y + f


NEEDS_CHROMIUM = unittest.skipIf(
    CHROMIUM is None, "chromium not found: install Debian's `chromium` "
    "(apt-get install chromium chromium-driver) to run the browser tests")


def workdir(prefix):
    """A new temporary folder, after checking that the binary exists."""
    if not os.access(BIN, os.X_OK):
        raise AssertionError(f"{BIN} not found: run `cargo build --release` first")
    return tempfile.mkdtemp(prefix=prefix)


@NEEDS_CHROMIUM
class RunReport(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = workdir("slipmpc-report-")
        cls.task1 = os.path.join(cls.tmp, "task1")
        slipmpc("run", "scenarios/paper-point.toml", "--out", cls.task1, "--quiet", "--html")
        cls.rows = read_csv(os.path.join(cls.task1, "trajectory.csv"))
        cls.fixture = cls.make_fixture()

    @classmethod
    def make_fixture(cls):
        """Task 1's outputs plus plans, a reference and a hostile scenario name."""
        d = os.path.join(cls.tmp, "fixture")
        shutil.copytree(cls.task1, d)
        os.remove(os.path.join(d, "report.html"))
        rows = cls.rows
        with open(os.path.join(d, "plans.csv"), "w") as f:
            f.write("k,t,j,x,y,theta\n")
            # Step k starts at 0.1 k and predicts 4 nodes: the trajectory 0.1 j later, shifted by
            # (0.5 k, 0.2 j) so that each step's plan is distinct.
            for k in range(80):
                for j in range(4):
                    x, y, th = pose_at(rows, 0.1 * (k + j))
                    f.write(f"{k},{0.1 * k},{j},{x + 0.05 * k},{y + 0.2 * j},{th}\n")
        with open(os.path.join(d, "reference.csv"), "w") as f:
            f.write("t,x,y,theta\n")
            for i in range(81):
                f.write(f"{0.1 * i},{-0.5 * i / 8},{4 - 0.5 * i},-1.5\n")
        path = os.path.join(d, "summary.json")
        with open(path) as f:
            summary = json.load(f)
        summary["scenario"] = NASTY
        summary["tracking"] = {"rms_lateral_error": 0.01, "in_band_fraction": 0.9}
        with open(path, "w") as f:
            json.dump(summary, f)
        slipmpc("report", d)
        return d

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def open(self, browser, d):
        url = "file://" + os.path.join(d, "report.html")
        wall = browser.open(url)
        return url, wall

    def set_time(self, b, t):
        shown = b.eval(SET_TIME.format(t=t))
        self.assertAlmostEqual(shown, t, places=9)

    def test_task1_loads_offline_without_errors_and_is_small(self):
        page = os.path.join(self.task1, "report.html")
        size = os.path.getsize(page)
        self.assertLessEqual(size, 2 * 1024 * 1024)
        with Browser(CHROMIUM) as b:
            url, wall = self.open(b, self.task1)
            b.pump(0.3)
            nav = b.eval("JSON.stringify(performance.getEntriesByType('navigation')[0].toJSON())")
            ready = float(b.eval("document.body.dataset.ready"))
            self.assertEqual(b.problems(), [])
            self.assertEqual(b.requests(), [url], "the page made a network request")
            nav = json.loads(nav)
            print(f"\ntask 1 report: {size} bytes; load event {nav['loadEventEnd']:.0f} ms, "
                  f"drawn {ready:.0f} ms after navigation start (wall to load event {wall * 1e3:.0f} ms)",
                  file=sys.stderr)

    def test_slider_puts_the_robot_at_the_trajectory_pose(self):
        with Browser(CHROMIUM) as b:
            self.open(b, self.task1)
            t_end = float(self.rows[-1]["t"])
            for t in [0.0, 0.05, 0.1024, 0.37, 1.234, 3.0, 5.5555, 7.99, t_end]:
                self.set_time(b, t)
                m = b.eval(READ_ROBOT)
                x, y, th = pose_at(self.rows, t)
                ex, ey = to_screen(m["world"], x, y)
                a, bb, _, _, e, f = m["robot"]
                self.assertLessEqual(math.hypot(e - ex, f - ey), 1.0, f"robot misplaced at t = {t}")
                # The screen's y points down: the drawn heading is atan2(-b, a).
                dth = math.atan2(-bb, a) - th
                self.assertLess(abs(math.atan2(math.sin(dth), math.cos(dth))), 1e-3, f"heading at t = {t}")
            self.assertEqual(b.problems(), [])

    def test_wheels_show_the_contact_mode_and_the_slip_arrows_the_slip(self):
        with Browser(CHROMIUM) as b:
            self.open(b, self.task1)
            for t in [0.05, 2.0]:
                self.set_time(b, t)
                i = max(k for k, r in enumerate(self.rows) if float(r["t"]) <= t)
                fills = b.eval("[1, 2].map((w) => document.getElementById('wheel' + w).getAttribute('fill'))")
                for w in (1, 2):
                    rolling = self.rows[i][f"mode{w}"] == "rolling"
                    self.assertEqual(fills[w - 1], "#2a9d8f" if rolling else "#e4572e", f"wheel {w} at {t}")
            # At t = 0.05 s both wheels slide: each arrow starts at its contact (0, ∓L) and points
            # along the slip velocity v_r = [vx ± L ω + r w, vy] (body frame), one scale for both.
            self.set_time(b, 0.05)
            arrows = b.eval("[1, 2].map((w) => { const l = document.getElementById('slip' + w); "
                            "return [l.x1.baseVal.value, l.y1.baseVal.value, l.x2.baseVal.value, l.y2.baseVal.value]; })")
            with open(os.path.join(self.task1, "summary.json")) as f:
                plant = json.load(f)["plant"]
            L, R = plant["half_track"], plant["wheel_radius"]
            s = {k: interp(self.rows, 0.05, k) for k in ("vx", "vy", "omega", "w1", "w2")}
            scales = []
            for w, (x1, y1, x2, y2) in enumerate(arrows):
                side = 1 if w == 0 else -1
                self.assertAlmostEqual(x1, 0.0)
                self.assertAlmostEqual(y1, -side * L)
                v = (s["vx"] + side * L * s["omega"] + R * s[f"w{w + 1}"], s["vy"])
                a = (x2 - x1, y2 - y1)
                self.assertGreater(math.hypot(*v), 0.1, "the fixture's wheels slide at 0.05 s")
                cos = (a[0] * v[0] + a[1] * v[1]) / (math.hypot(*a) * math.hypot(*v))
                self.assertGreater(cos, 1 - 1e-6)
                scales.append(math.hypot(*a) / math.hypot(*v))
            self.assertLess(abs(scales[0] / scales[1] - 1), 1e-6)  # SVG lengths are single precision

    def test_the_layout_draws_each_wheel_at_its_pose_and_the_casters(self):
        # Task 1's outputs with a hand-made layout (schema 2): wheel 2 turned by 0.3 rad and moved
        # forward, a caster behind the axle. Each wheel is drawn at (a, b) with its heading, the
        # caster as a circle, and wheel 2's slip arrow starts at its contact and points along
        # MODEL.md §8's slip (body frame: [vx - ω b + cos β r w, vy + ω a + sin β r w]).
        d = os.path.join(self.tmp, "layout")
        shutil.copytree(self.task1, d)
        path = os.path.join(d, "summary.json")
        with open(path) as f:
            summary = json.load(f)
        lay = summary["layout"]
        lay["contacts"][1]["position"] = [0.5, lay["contacts"][1]["position"][1]]
        lay["contacts"][1]["heading"] = 0.3
        lay["contacts"].append({"name": "ball", "kind": "caster", "position": [-1.5, 0.0], "radius": None,
                                "heading": None, "dof": None, "load": 0.0, "load_share": 0.0})
        with open(path, "w") as f:
            json.dump(summary, f)
        slipmpc("report", d)
        with Browser(CHROMIUM) as b:
            self.open(b, d)
            self.set_time(b, 0.05)
            got = b.eval("""(() => {
              const w = (id) => { const e = document.getElementById(id); return [e.getAttribute('transform'), e.width.baseVal.value]; };
              const c = document.getElementById('caster1'), l = document.getElementById('slip2');
              return { w1: w('wheel1'), w2: w('wheel2'), caster: [c.cx.baseVal.value, c.cy.baseVal.value],
                       slip: [l.x1.baseVal.value, l.y1.baseVal.value, l.x2.baseVal.value, l.y2.baseVal.value] };
            })()""")
            self.assertEqual(b.problems(), [])
        L, R = summary["plant"]["half_track"], summary["plant"]["wheel_radius"]
        pose = lambda t: [float(v) for v in re.findall(r"-?[0-9.]+(?:e-?[0-9]+)?", t)]
        self.assertEqual(pose(got["w1"][0]), [0.0, -L, 0.0])
        x, y, deg = pose(got["w2"][0])
        self.assertEqual([x, y], [0.5, L])
        self.assertAlmostEqual(deg, math.degrees(0.3), places=9)
        self.assertAlmostEqual(got["w2"][1], 2 * R, places=5)
        self.assertEqual(got["caster"], [-1.5, 0.0])
        x1, y1, x2, y2 = got["slip"]
        self.assertAlmostEqual(x1, 0.5, places=6)
        self.assertAlmostEqual(y1, L, places=6)
        s = {k: interp(self.rows, 0.05, k) for k in ("vx", "vy", "omega", "w2")}
        v = (s["vx"] - s["omega"] * L + math.cos(0.3) * R * s["w2"], s["vy"] + s["omega"] * 0.5 + math.sin(0.3) * R * s["w2"])
        cos = ((x2 - x1) * v[0] + (y2 - y1) * v[1]) / (math.hypot(x2 - x1, y2 - y1) * math.hypot(*v))
        self.assertGreater(cos, 1 - 1e-6)

    def test_play_advances_time_and_pause_stops_it(self):
        with Browser(CHROMIUM) as b:
            self.open(b, self.task1)
            self.set_time(b, 1.0)
            b.eval("document.getElementById('play').click()")
            b.pump(0.8)
            t_playing = float(b.eval("document.body.dataset.t"))
            self.assertGreater(t_playing, 1.0, "play did not advance time")
            b.eval("document.getElementById('play').click()")
            t_paused = float(b.eval("document.body.dataset.t"))
            b.pump(0.4)
            self.assertEqual(float(b.eval("document.body.dataset.t")), t_paused)
            self.assertAlmostEqual(float(b.eval("document.getElementById('slider').value")), t_paused)
            self.assertEqual(b.problems(), [])

    def test_plan_in_force_reference_and_hostile_name(self):
        plans = read_csv(os.path.join(self.fixture, "plans.csv"))
        with Browser(CHROMIUM) as b:
            url, _ = self.open(b, self.fixture)
            self.assertEqual(b.problems(), [])
            self.assertEqual(b.requests(), [url])
            # The scenario name is text, never markup.
            self.assertIsNone(b.eval("window.pwned"))
            self.assertEqual(b.eval("document.querySelector('h1').textContent"), NASTY)
            self.assertEqual(b.eval("document.scripts.length"), 2)
            self.assertIn("tracking.rms_lateral_error", b.eval("document.getElementById('summary').textContent"))
            for t in [0.0, 0.05, 0.1, 3.333, 7.95]:
                self.set_time(b, t)
                k = max(int(p["k"]) for p in plans if float(p["t"]) <= t + 1e-12)
                want = [(float(p["x"]), float(p["y"])) for p in plans if int(p["k"]) == k]
                got = b.eval("(() => { const p = document.getElementById('plan'); const w = document.getElementById('world').getScreenCTM();"
                             " return { k: p.dataset.k, pts: Array.from(p.points).map((q) => [q.x, q.y]), world: [w.a, w.b, w.c, w.d, w.e, w.f] }; })()")
                self.assertEqual(int(got["k"]), k, f"plan in force at t = {t}")
                self.assertEqual(len(got["pts"]), len(want))
                for (gx, gy), (wx, wy) in zip(got["pts"], want):
                    sx, sy = to_screen(got["world"], gx, gy)
                    ex, ey = to_screen(got["world"], wx, wy)
                    self.assertLessEqual(math.hypot(sx - ex, sy - ey), 1.0)
                # The reference marker at the reference's pose at t.
                c = b.eval("(() => { const c = document.getElementById('refpoint'); return [c.cx.baseVal.value, c.cy.baseVal.value]; })()")
                self.assertAlmostEqual(c[0], -0.5 * (t / 0.1) / 8, places=6)
                self.assertAlmostEqual(c[1], 4 - 0.5 * (t / 0.1), places=6)
            self.assertTrue(b.eval("!!document.getElementById('plot-tracking')"))


    def test_adaptive_run_shows_the_friction_estimate_and_one_sample_draws(self):
        adaptive = os.path.join(self.tmp, "adaptive")
        slipmpc("run", "scenarios/paper-point-slippery-adaptive.toml", "--out", adaptive,
                "--quiet", "--no-plots", "--html")
        single = os.path.join(self.tmp, "single")
        os.makedirs(single)
        shutil.copy(os.path.join(self.task1, "summary.json"), single)
        with open(os.path.join(self.task1, "trajectory.csv")) as f:
            head = f.readline() + f.readline()
        with open(os.path.join(single, "trajectory.csv"), "w") as f:
            f.write(head)
        slipmpc("report", single)
        with Browser(CHROMIUM) as b:
            self.open(b, adaptive)
            self.assertTrue(b.eval("!!document.getElementById('plot-friction')"))
            with open(os.path.join(adaptive, "summary.json")) as f:
                estimates = json.load(f)["friction_estimate"]
            self.assertGreater(len(estimates), 0)
            self.assertEqual(b.problems(), [])
        with Browser(CHROMIUM) as b:
            self.open(b, single)
            self.set_time(b, 0.0)
            m = b.eval(READ_ROBOT)
            ex, ey = to_screen(m["world"], *pose_at(self.rows, 0.0)[:2])
            self.assertLessEqual(math.hypot(m["robot"][4] - ex, m["robot"][5] - ey), 1.0)
            self.assertEqual(b.problems(), [])


@NEEDS_CHROMIUM
class TableReport(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = workdir("slipmpc-zoo-")
        slipmpc("run", "scenarios/paper-line.toml", "--out", os.path.join(cls.tmp, "runs", "line"),
                "--quiet", "--no-plots")
        rows = [
            {"robot": "paper", "floor": "dry", "task": "line", "converged": True, "final_error": 0.009,
             "first_roll": 0.2, "fallbacks": 0, "solve_ms_median": 1.5, "solve_ms_max": 40.0,
             "cold_ms": 30.0, "out": "runs/line"},
            {"robot": "paper", "floor": "ice", "task": "point", "converged": False, "final_error": 0.4,
             "first_roll": None, "fallbacks": 3, "solve_ms_median": 2.5, "solve_ms_max": 90.0,
             "cold_ms": 50.0, "out": None},
            {"robot": "big </script>", "floor": "wet", "task": "point", "converged": True,
             "final_error": 0.001, "first_roll": 1.0, "fallbacks": 1, "solve_ms_median": 0.5,
             "solve_ms_max": 20.0, "cold_ms": 10.0, "out": "runs/missing"},
        ]
        with open(os.path.join(cls.tmp, "zoo.json"), "w") as f:
            json.dump({"name": "test zoo", "rows": rows}, f)
        cls.out = slipmpc("report", cls.tmp)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_sortable_table_scatter_and_links(self):
        self.assertIn("1 run reports linked", self.out)
        self.assertTrue(os.path.exists(os.path.join(self.tmp, "runs", "line", "report.html")))
        with Browser(CHROMIUM) as b:
            url = "file://" + os.path.join(self.tmp, "report.html")
            b.open(url)
            self.assertEqual(b.problems(), [])
            self.assertEqual(b.requests(), [url])
            col = "Array.from(document.querySelectorAll('#runs tbody tr')).map((tr) => tr.dataset.row)"
            self.assertEqual(b.eval(col), ["0", "1", "2"])
            b.eval("document.querySelector('th[data-col=final_error]').click()")
            self.assertEqual(b.eval(col), ["2", "0", "1"])
            b.eval("document.querySelector('th[data-col=final_error]').click()")
            self.assertEqual(b.eval(col), ["1", "0", "2"])
            # first_roll has a null: it sorts last both ways.
            b.eval("document.querySelector('th[data-col=first_roll]').click()")
            self.assertEqual(b.eval(col)[-1], "1")
            links = b.eval("Array.from(document.querySelectorAll('#runs a')).map((a) => a.getAttribute('href'))")
            self.assertEqual(links, ["runs/line/report.html"])
            # Both default scatters: every row has numeric solve_ms_median and final_error.
            self.assertEqual(b.eval("document.querySelectorAll('.scatter')[0].querySelectorAll('circle.point').length"), 3)
            # The linked report opens and draws.
            b.eval("document.querySelector('#runs a').click()")
            b.wait_event("Page.loadEventFired")
            b.pump(0.3)
            self.assertTrue(b.eval("location.href").endswith("runs/line/report.html"))
            self.assertTrue(b.eval("!!document.getElementById('robot')"))
            self.assertEqual(b.problems(), [])


if __name__ == "__main__":
    unittest.main()
