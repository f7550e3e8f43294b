// The run page: an animated top view of the robot, plots with a cursor, the summary.
const P = DATA.page, S = DATA.summary || {}, TR = P.trajectory, G = P.geometry;
const N = TR.t.length, T0 = TR.t[0], T1 = TR.t[N - 1];
const TDOM = T1 > T0 ? [T0, T1] : [T0, T0 + 1]; // the plots' time axis (one sample: 1 s wide)
const L = G.half_track, R = G.wheel_radius;
// The contacts (summary.json's layout): wheels with position (a, b) from the CoM, radius, heading
// and spin DOF; casters. The wheels' modes are the columns mode1, mode2, … in contact order.
const WHEELS = G.contacts.filter((c) => !c.caster), CASTERS = G.contacts.filter((c) => c.caster);
const ROLL = "#2a9d8f", SLIDE = "#e4572e", BRAKE = "#222", SLIP = "#7b2cbf";
const app = document.getElementById("app");

// Index of the last sample at or before t, and the fraction towards the next one.
function locate(ts, t) {
  let lo = 0, hi = ts.length - 1;
  if (t <= ts[0]) return [0, 0];
  if (t >= ts[hi]) return [hi, 0];
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
  const d = ts[lo + 1] - ts[lo];
  return [lo, d > 0 ? (t - ts[lo]) / d : 0];
}
const lerp = (a, i, f) => (f > 0 ? a[i] + f * (a[i + 1] - a[i]) : a[i]);

function stateAt(t) {
  const [i, f] = locate(TR.t, t), s = { i };
  for (const k of ["x", "y", "theta", "vx", "vy", "omega", "w1", "w2"]) s[k] = lerp(TR[k], i, f);
  s.mode1 = TR.mode1[i]; s.mode2 = TR.mode2[i]; s.brake = TR.brake[i];
  s.u1 = TR.u1[i]; s.u2 = TR.u2[i];
  return s;
}
// Slip velocities of the wheels, body frame (MODEL.md §8: R(β)ᵀ[vx − ω b, vy + ω a] + [r w, 0],
// here rotated back to the body frame; the paper's wheels at (0, ∓L): [vx ± L ω + r w, vy]).
const slipOf = (s) => WHEELS.map((c) => {
  const [a, b] = c.position, w = s["w" + (c.dof + 1)];
  return [s.vx - s.omega * b + Math.cos(c.heading) * c.radius * w, s.vy + s.omega * a + Math.sin(c.heading) * c.radius * w];
});
const slipSpeed = (i, w) => {
  const s = { vx: TR.vx[i], vy: TR.vy[i], omega: TR.omega[i], w1: TR.w1[i], w2: TR.w2[i] };
  const v = slipOf(s)[w];
  return Math.hypot(v[0], v[1]);
};
const slip1 = TR.t.map((_, i) => slipSpeed(i, 0)), slip2 = TR.t.map((_, i) => slipSpeed(i, 1));
const plans = P.plans || [];
function planAt(t) {
  let k = -1;
  for (let i = 0; i < plans.length && plans[i].t <= t; i++) k = i;
  return k;
}
const steps = Array.isArray(S.steps) ? S.steps : [];
const stepAt = (t) => { let k = -1; for (let i = 0; i < steps.length && steps[i].t <= t + 1e-9; i++) k = i; return k; };

// --- layout -------------------------------------------------------------------------------
const head = htmlEl("header", {}, app);
htmlEl("h1", {}, head, P.title);
// Tracking runs are judged by their tracking figures, the others by reaching the target.
const TK = S.tracking;
const verdict = TK
  ? [`tracking: RMS lateral error ${fmt(TK.rms_lateral_error)} m`,
    TK.in_band_fraction !== undefined ? `${fmt(100 * TK.in_band_fraction)} % in band` : "",
    TK.sliding_time !== undefined ? `sliding ${fmt(TK.sliding_time)} s` : ""]
  : [S.success === undefined ? "" : S.success ? "reached the target" : "did NOT reach the target",
    // Success is judged in the robot's units (summary.json's final_error_units); SI beside it.
    S.final_error_units !== undefined
      ? `final error ${fmt(S.final_error_units)} in robot units (tolerance ${fmt(S.tolerance)}; SI ${fmt(S.final_error)})`
      : S.final_error !== undefined ? `final error ${fmt(S.final_error)}` : "",
    S.prediction_error && Number.isFinite(S.prediction_error.median)
      ? `one-step prediction error ${fmt(S.prediction_error.median)} median, ${fmt(S.prediction_error.max)} max`
      : ""];
htmlEl("p", { class: "sub" }, head, verdict.concat([`${fmt(T1 - T0)} s, ${N} samples`]).filter((x) => x).join(" · "));
const controls = htmlEl("div", { class: "controls" }, app);
const playBtn = htmlEl("button", { id: "play", type: "button" }, controls, "▶ play");
const speedSel = htmlEl("select", { id: "speed", title: "playback speed" }, controls);
for (const v of [0.1, 0.25, 0.5, 1, 2, 4]) htmlEl("option", { value: v }, speedSel, v + "×").selected = v === 1;
const slider = htmlEl("input", { id: "slider", type: "range", min: T0, max: T1, step: "any", value: T0 }, controls);
const timeOut = htmlEl("output", { id: "time" }, controls);
const grid = htmlEl("div", { class: "grid2" }, app);
const left = htmlEl("div", { class: "view" }, grid);
const right = htmlEl("div", { class: "plots" }, grid);

// --- the top view -------------------------------------------------------------------------
const TW = 0.3 * L; // wheel width (drawn; not a model parameter)
const reach = Math.max(...G.contacts.map((c) => Math.hypot(Math.abs(c.position[0]) + c.radius, Math.abs(c.position[1]) + TW))) * 1.15;
const xs = [TR.x], ys = [TR.y];
if (P.reference) { xs.push(P.reference.x); ys.push(P.reference.y); }
for (const p of plans) { xs.push(p.x); ys.push(p.y); }
const [bx0, bx1] = extent(xs, 0), [by0, by1] = extent(ys, 0);
const wx = [bx0 - reach, bx1 + reach], wy = [by0 - reach, by1 + reach];
const VW = 520, pad = 28;
const scale0 = (VW - 2 * pad) / (wx[1] - wx[0]);
const VH = Math.round(Math.min(640, Math.max(320, (wy[1] - wy[0]) * scale0 + 2 * pad)));
const SC = Math.min((VW - 2 * pad) / (wx[1] - wx[0]), (VH - 2 * pad) / (wy[1] - wy[0]));
const TX = pad + ((VW - 2 * pad) - SC * (wx[1] - wx[0])) / 2 - SC * wx[0];
const TY = VH - pad - ((VH - 2 * pad) - SC * (wy[1] - wy[0])) / 2 + SC * wy[0];
const px = (x) => TX + SC * x, py = (y) => TY - SC * y;

const topView = svgEl("svg", { id: "topview", width: VW, height: VH, viewBox: `0 0 ${VW} ${VH}` }, left);
const defs = svgEl("defs", {}, topView);
for (const [id, c] of [["arrow", "#333"], ["arrow-slip", SLIP]]) {
  // Marker sizes are in world units (the referencing lines are in the world group): 9 px.
  const m = svgEl("marker", { id, viewBox: "0 0 10 10", refX: 9, refY: 5, markerWidth: 9 / SC, markerHeight: 9 / SC, orient: "auto-start-reverse", markerUnits: "userSpaceOnUse" }, defs);
  svgEl("path", { d: "M0,0 L10,5 L0,10 z", fill: c }, m);
}
// Grid over the whole view, labels in screen coordinates.
const gridG = svgEl("g", { class: "axes" }, topView);
const vx = [-TX / SC, (VW - TX) / SC], vy = [(TY - VH) / SC, TY / SC];
for (const v of ticks(vx[0], vx[1], 6)) {
  svgEl("line", { x1: px(v), x2: px(v), y1: 0, y2: VH, class: v === 0 ? "axis0" : "grid" }, gridG);
  svgEl("text", { x: px(v), y: VH - 6, "text-anchor": "middle" }, gridG).textContent = fmt(v);
}
for (const v of ticks(vy[0], vy[1], 6)) {
  svgEl("line", { x1: 0, x2: VW, y1: py(v), y2: py(v), class: v === 0 ? "axis0" : "grid" }, gridG);
  svgEl("text", { x: 4, y: py(v) - 3 }, gridG).textContent = fmt(v);
}
svgEl("text", { x: VW - 6, y: 14, "text-anchor": "end", class: "label" }, topView).textContent = "x, y (m); 1 m = " + fmt(SC) + " px";

const world = svgEl("g", { id: "world", transform: `matrix(${SC} 0 0 ${-SC} ${TX} ${TY})` }, topView);
const pts = (X, Y, n) => { let s = ""; for (let i = 0; i < n; i++) s += `${X[i]},${Y[i]} `; return s; };
const NS = { "vector-effect": "non-scaling-stroke", fill: "none" };
svgEl("polyline", Object.assign({ id: "fullpath", points: pts(TR.x, TR.y, N), class: "fullpath" }, NS), world);
if (P.reference) {
  const rf = P.reference;
  svgEl("polyline", Object.assign({ id: "reference", points: pts(rf.x, rf.y, rf.t.length), class: "reference" }, NS), world);
}
const planLine = svgEl("polyline", Object.assign({ id: "plan", class: "plan", points: "" }, NS), world);
const trail = svgEl("polyline", Object.assign({ id: "trail", class: "trail", points: "" }, NS), world);
svgEl("circle", { cx: TR.x[0], cy: TR.y[0], r: 5 / SC, class: "start" }, world);
svgEl("circle", { cx: TR.x[N - 1], cy: TR.y[N - 1], r: 5 / SC, class: "end" }, world);
const refPoint = P.reference ? svgEl("circle", { id: "refpoint", r: 5 / SC, class: "refpoint" }, world) : null;

const robot = svgEl("g", { id: "robot" }, world);
// Each wheel a rectangle 2r long at its position, turned by its heading; each caster a circle.
const at = (c) => `translate(${c.position[0]} ${c.position[1]}) rotate(${(c.heading * 180) / Math.PI})`;
const wheels = WHEELS.map((c, w) =>
  svgEl("rect", { id: `wheel${w + 1}`, x: -c.radius, y: -TW / 2, width: 2 * c.radius, height: TW, rx: TW / 3, class: "wheel", transform: at(c), "data-contact": c.name }, robot));
// The body spans the wheels' sides (the paper's robot: 1.6 L by 2 L − TW about the axle).
const bs = WHEELS.map((c) => c.position[1]), as = G.contacts.map((c) => c.position[0]);
const bLo = Math.min(...bs), bHi = Math.max(...bs), margin = Math.min(0.8 * L, Math.max(...WHEELS.map((c) => c.radius)));
svgEl("rect", { x: Math.min(...as) - margin, y: bLo + TW / 2, width: Math.max(...as) - Math.min(...as) + 2 * margin, height: bHi - bLo - TW, rx: 0.15 * L, class: "body" }, robot);
if (WHEELS.every((c) => c.position[0] === 0)) svgEl("line", Object.assign({ x1: 0, y1: bLo, x2: 0, y2: bHi, class: "axle" }, NS), robot);
const casters = CASTERS.map((c, k) =>
  svgEl("circle", { id: `caster${k + 1}`, cx: c.position[0], cy: c.position[1], r: TW / 2, class: "caster", "data-contact": c.name }, robot));
svgEl("line", Object.assign({ id: "heading", x1: 0, y1: 0, x2: Math.max(R, L) * 1.3, y2: 0, class: "heading", "marker-end": "url(#arrow)" }, NS), robot);
const pads = WHEELS.map((c) =>
  svgEl("rect", { x: -TW * 0.7, y: -TW * 0.7, width: TW * 1.4, height: TW * 1.4, class: "pad", transform: at(c) }, robot));
// Slip arrows: the largest slip speed of the run is drawn one wheel diameter long.
const slipMax = Math.max(1e-9, ...slip1, ...slip2), K = (2 * R) / slipMax;
const slipArrows = WHEELS.map((c, w) =>
  svgEl("line", Object.assign({ id: `slip${w + 1}`, x1: c.position[0], y1: c.position[1], class: "slip", "marker-end": "url(#arrow-slip)" }, NS), robot));

const legend = htmlEl("div", { class: "legend" }, left);
const chip = (c, text, cls) => { const s = htmlEl("span", { class: "chip " + (cls || "") }, legend); s.style.background = c; htmlEl("span", {}, legend, text); };
chip(ROLL, "rolling wheel"); chip(SLIDE, "sliding wheel"); chip(BRAKE, "brake on");
htmlEl("span", { class: "key slip" }, legend, `slip velocity (${fmt(slipMax)} m/s drawn ${fmt(2 * R)} m)`);
htmlEl("span", { class: "key trail" }, legend, "path so far");
if (plans.length) htmlEl("span", { class: "key plan" }, legend, "plan in force");
if (P.reference) htmlEl("span", { class: "key reference" }, legend, "reference");
htmlEl("p", { class: "note" }, left, "Wheels to scale (2r long, at their positions and headings)" + (CASTERS.length ? ", casters as circles" : "") + "; body, wheel width and casters' size drawn schematically.");
const stateOut = htmlEl("pre", { id: "state" }, left);

// --- plots ----------------------------------------------------------------------------------
const plots = [];
function timePlot(o, draw) {
  const p = new Plot(right, Object.assign({ x: TDOM, width: 520, height: 150 }, o));
  draw(p);
  p.cursor();
  p.svg.addEventListener("pointerdown", (e) => { seek(p, e); p.svg.setPointerCapture(e.pointerId); });
  p.svg.addEventListener("pointermove", (e) => { if (e.buttons) seek(p, e); });
  plots.push(p);
  return p;
}
function seek(p, e) {
  const r = p.svg.getBoundingClientRect();
  pause();
  setTime(Math.min(T1, Math.max(T0, p.invx((e.clientX - r.left) * p.w / r.width))));
}
timePlot({ id: "plot-velocity", title: "velocity", ylabel: "m/s, rad/s", y: extent([TR.vx, TR.vy, TR.omega]) }, (p) => {
  p.line(TR.t, TR.vx, { colour: COLOURS[0], label: "vx" });
  p.line(TR.t, TR.vy, { colour: COLOURS[1], label: "vy" });
  p.line(TR.t, TR.omega, { colour: COLOURS[2], label: "ω" });
});
timePlot({ id: "plot-slip", title: "slip speed |v_r| at the contacts", ylabel: "m/s", y: extent([slip1, slip2, [0]]) }, (p) => {
  p.line(TR.t, slip1, { colour: COLOURS[0], label: "wheel 1" });
  p.line(TR.t, slip2, { colour: COLOURS[1], label: "wheel 2", dash: "5 3" });
});
timePlot({ id: "plot-modes", title: "contact modes and brake", y: [0, 3], height: 110,
  yticks: [[2.5, "wheel 1"], [1.5, "wheel 2"], [0.5, "brake"]] }, (p) => {
  const lane = (flags, y0, on, off) => {
    for (let i = 0; i < N; i++) {
      let j = i; while (j + 1 < N && flags[j + 1] === flags[i]) j++;
      const x1 = p.sx(TR.t[i]), x2 = p.sx(TR.t[Math.min(j + 1, N - 1)]);
      const c = flags[i] ? on : off;
      if (c) svgEl("rect", { x: x1, y: p.sy(y0 + 0.85), width: Math.max(x2 - x1, 0.5), height: p.sy(y0 + 0.15) - p.sy(y0 + 0.85), fill: c }, p.layer);
      i = j;
    }
  };
  lane(TR.mode1, 2, ROLL, SLIDE); lane(TR.mode2, 1, ROLL, SLIDE); lane(TR.brake, 0, BRAKE, null);
});
timePlot({ id: "plot-torque", title: "torques applied (brake law shaded)", ylabel: "N m", y: extent([TR.u1, TR.u2]) }, (p) => {
  p.spans(TR.t, TR.brake, BRAKE);
  p.line(TR.t, TR.u1, { colour: COLOURS[0], label: "u1", step: true });
  p.line(TR.t, TR.u2, { colour: COLOURS[1], label: "u2", step: true, dash: "5 3" });
});
if (Array.isArray(S.friction_estimate) && S.friction_estimate.length) {
  const F = S.friction_estimate, ft = F.map((r) => r.t).concat([T1]);
  const col = (k) => F.map((r) => r[k]).concat([F[F.length - 1][k]]);
  const mu = col("mu_dynamic"), sd = col("mu_dynamic_std").map((v) => (v === null ? 0 : v));
  const lo = col("mu_static_low"), hi = col("mu_static_high");
  const plant = S.plant || {};
  const yv = [mu, lo, hi.filter((v) => v !== null)];
  if (plant.mu_dynamic !== undefined) yv.push([plant.mu_dynamic, plant.mu_static]);
  timePlot({ id: "plot-friction", title: "friction estimate", ylabel: "μ", y: extent(yv) }, (p) => {
    p.band(ft, mu.map((m, i) => m - sd[i]), mu.map((m, i) => m + sd[i]), COLOURS[0]);
    p.line(ft, mu, { colour: COLOURS[0], label: "μ_d est.", step: true });
    p.line(ft, lo, { colour: COLOURS[2], label: "μ_s ≥", step: true, dash: "4 2" });
    p.line(ft, hi, { colour: COLOURS[3], label: "μ_s ≤", step: true, dash: "4 2" });
    if (plant.mu_dynamic !== undefined) {
      p.line([T0, T1], [plant.mu_dynamic, plant.mu_dynamic], { colour: "#555", label: "plant μ_d, μ_s", dash: "1 3" });
      p.line([T0, T1], [plant.mu_static, plant.mu_static], { colour: "#555", dash: "1 3" });
    }
  });
}
if (P.reference) {
  const rf = P.reference, lat = [], hd = [];
  for (let i = 0; i < N; i++) {
    const [j, f] = locate(rf.t, TR.t[i]);
    const xr = lerp(rf.x, j, f), yr = lerp(rf.y, j, f), th = lerp(rf.theta, j, f);
    lat.push(-(TR.x[i] - xr) * Math.sin(th) + (TR.y[i] - yr) * Math.cos(th));
    hd.push(Math.atan2(Math.sin(TR.theta[i] - th), Math.cos(TR.theta[i] - th)));
  }
  timePlot({ id: "plot-tracking", title: "tracking error", ylabel: "m, rad", y: extent([lat, hd]) }, (p) => {
    p.line(TR.t, lat, { colour: COLOURS[0], label: "lateral" });
    p.line(TR.t, hd, { colour: COLOURS[1], label: "heading" });
  });
}

// --- tables ---------------------------------------------------------------------------------
const tables = htmlEl("section", { class: "tables" }, app);
const sumBox = htmlEl("div", {}, tables);
htmlEl("h2", {}, sumBox, "Summary");
keyValueTable(sumBox, flatten(S, "", ["steps", "events", "patch_crossings", "friction_estimate", "plant"], []), "summary");
if (S.plant) {
  const pb = htmlEl("div", {}, tables);
  htmlEl("h2", {}, pb, "Plant");
  keyValueTable(pb, flatten(S.plant, "", [], []), "plant");
}
if (P.events.length) {
  const eb = htmlEl("div", {}, tables);
  htmlEl("h2", {}, eb, "Mode changes");
  const et = htmlEl("table", { class: "events" }, eb);
  const hr = htmlEl("tr", {}, et);
  for (const h of ["t (s)", "wheel", "from", "to"]) htmlEl("th", {}, hr, h);
  for (const e of P.events) {
    const tr = htmlEl("tr", { class: "clickable" }, et);
    for (const v of [fmt(e.t), fmt(e.wheel), e.from, e.to]) htmlEl("td", {}, tr, v);
    tr.addEventListener("click", () => { pause(); setTime(e.t); });
  }
}

// --- time -----------------------------------------------------------------------------------
let now = T0, playing = false, last = null;
function setTime(t) {
  now = Math.min(T1, Math.max(T0, t));
  const s = stateAt(now), deg = (s.theta * 180) / Math.PI;
  robot.setAttribute("transform", `translate(${s.x} ${s.y}) rotate(${deg})`);
  const v = slipOf(s);
  WHEELS.forEach((c, w) => {
    const m = (TR["mode" + (w + 1)] || [])[s.i];
    wheels[w].setAttribute("fill", m === undefined ? "#9e9e9e" : m ? ROLL : SLIDE);
    wheels[w].setAttribute("class", "wheel" + (s.brake ? " braking" : ""));
    const sp = Math.hypot(v[w][0], v[w][1]);
    slipArrows[w].setAttribute("x2", c.position[0] + K * v[w][0]);
    slipArrows[w].setAttribute("y2", c.position[1] + K * v[w][1]);
    slipArrows[w].style.display = sp * K * SC > 3 ? "" : "none";
  });
  pads.forEach((p) => (p.style.display = s.brake ? "" : "none"));
  trail.setAttribute("points", pts(TR.x, TR.y, s.i + 1) + `${s.x},${s.y}`);
  const k = planAt(now);
  if (k >= 0) {
    planLine.setAttribute("points", pts(plans[k].x, plans[k].y, plans[k].x.length));
    planLine.dataset.k = plans[k].k;
  } else planLine.setAttribute("points", "");
  if (refPoint) {
    const rf = P.reference, [j, f] = locate(rf.t, now);
    refPoint.setAttribute("cx", lerp(rf.x, j, f)); refPoint.setAttribute("cy", lerp(rf.y, j, f));
  }
  for (const p of plots) p.setCursor(now);
  slider.value = now;
  timeOut.textContent = `t = ${now.toFixed(3)} s`;
  const st = stepAt(now), step = st >= 0 ? steps[st] : null;
  const mode = (m) => (m ? "rolling" : "sliding");
  stateOut.textContent =
    `x ${s.x.toFixed(3)} m   y ${s.y.toFixed(3)} m   θ ${s.theta.toFixed(3)} rad\n` +
    `vx ${s.vx.toFixed(3)}  vy ${s.vy.toFixed(3)}  ω ${s.omega.toFixed(3)}  w ${s.w1.toFixed(3)}, ${s.w2.toFixed(3)}\n` +
    `wheel 1 ${mode(s.mode1)}, wheel 2 ${mode(s.mode2)}, brake ${s.brake ? "ON" : "off"}, u ${fmt(s.u1)}, ${fmt(s.u2)} N m` +
    (step ? `\nstep ${step.k}: ${step.status}, ${step.iterations} it, ${fmt(step.solve_ms)} ms, α ${fmt(step.alpha)}` +
      (step.fallback ? ", FALLBACK" : "") + (step.cold ? ", cold" : "") : "");
  document.body.dataset.t = now;
}
function frame(ts) {
  if (!playing) return;
  if (last !== null) {
    setTime(now + ((ts - last) / 1000) * Number(speedSel.value));
    if (now >= T1) { pause(); return; }
  }
  last = ts;
  requestAnimationFrame(frame);
}
function play() {
  if (now >= T1) setTime(T0);
  playing = true; last = null; playBtn.textContent = "❚❚ pause";
  requestAnimationFrame(frame);
}
function pause() { playing = false; playBtn.textContent = "▶ play"; }
playBtn.addEventListener("click", () => (playing ? pause() : play()));
slider.addEventListener("input", () => { pause(); setTime(Number(slider.value)); });
document.addEventListener("keydown", (e) => {
  if (e.key === " " && e.target === document.body) { e.preventDefault(); playing ? pause() : play(); }
});
setTime(T0);
document.body.dataset.ready = performance.now();
