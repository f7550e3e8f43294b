//! The stateful plant: the robot advanced exactly over piecewise-constant input phases.

use super::events::{illinois, slip_directions, Crossing, Deltas, StepFrame, Witness, WitnessSet};
use super::field::{q, robot_state, Field, NA};
use super::integrator::{Dopri5, IntegratorStats, StepFailure, Tolerances};
use super::modes::{candidates, select, Selection};
use super::{Event, FrictionPatch, Phase, PwmIntegration, Sample, Settings, SimError};
use crate::model::contact::{cone_margin, project_onto_rolling};
use crate::model::{kinetic_energy, ContactForces, Mode, Modes, Params, Vec2, NX, STATE_NAMES};

/// Running integrals over the whole run, integrated with the state.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Quadratures {
    /// Work of the wheel torques `∫ u1 w1 + u2 w2 dt` (motor and brake) (J).
    pub work_torque: f64,
    /// Work of the contact forces `∫ F1·v_r1 + F2·v_r2 dt` (≤ 0: sliding friction), including the
    /// plastic friction impulses of the sticks (the kinetic energy the projections onto `v_r = 0`
    /// remove, `O(δ²)` each) (J).
    pub work_friction: f64,
    /// Motor effort `[∫ u1² dt, ∫ u2² dt]` over the phases with the brake off [N² m² s].
    pub motor_effort: [f64; 2],
    /// `∫ |v_r1|² + |v_r2|² dt` [m² s⁻¹].
    pub slip: f64,
    /// Work of the motors `∫ u·w dt` over the phases with the brake off (J).
    pub motor_work: f64,
}

/// The robot's reference point crossed the boundary of the friction patch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PatchCrossing {
    /// Time of the crossing (s).
    pub t: f64,
    /// `true` on entering the patch, `false` on leaving it.
    pub entered: bool,
}

/// The event-driven plant.
///
/// ```
/// use slipmpc::model::Params;
/// use slipmpc::sim::{Phase, Plant, Settings};
/// let mut plant = Plant::new(Params::default(), [0.0, 4.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0], Settings::default())?;
/// plant.advance(&Phase::motor(1.0, [0.0, 0.0]))?;
/// assert!((plant.events()[0].t - 4.0 / 29.4).abs() < 1e-11);
/// assert!(plant.energy_residual().abs() < 1e-8);
/// # Ok::<(), slipmpc::sim::SimError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Plant {
    /// The parameters in force now (`base` scaled by the friction patch while on it).
    params: Params,
    /// The parameters off the patch.
    base: Params,
    /// The friction patch, if any, and whether the robot is on it.
    patch: Option<FrictionPatch>,
    on_patch: bool,
    patch_crossings: Vec<PatchCrossing>,
    settings: Settings,
    /// Unit of each state component (the robot's units), for the absolute tolerances.
    state_unit: [f64; NX],
    t: f64,
    /// Augmented state `[z, quadratures]`.
    y: [f64; NA],
    modes: Modes,
    hints: [Vec2<f64>; 2],
    /// The input currently applied (the last phase).
    input: Phase,
    ke0: f64,
    external_energy: f64,
    /// Kinetic-energy change of the projections onto `v_r = 0` at the sticks since time 0 (≤ 0; kept
    /// out of the integrated state so that booking it does not touch the step-size control).
    stick_work: f64,
    events: Vec<Event>,
    samples: Vec<Sample>,
    integ: Dopri5<NA>,
    next_sample: u64,
    /// Ring buffer of the times of the last witness-triggered restarts (Zeno guard).
    recent: Vec<f64>,
    recent_pos: usize,
    restarts: u64,
    /// Inside a pulsed fast-PWM phase: mode changes are counted, not logged (see
    /// [`Plant::pulse_mode_changes`]), and events write no rows.
    pulsing: bool,
    /// Mode changes inside the pulses of pulsed fast-PWM phases so far.
    pulse_mode_changes: u64,
}

impl Plant {
    /// A plant at state `z0` at time 0, its modes selected by the mode map (wheels with slip up to
    /// `settings.stick_tol` are projected onto rolling first). The input is zero motor torque until the
    /// first [`Plant::advance`].
    pub fn new(params: Params, z0: [f64; NX], settings: Settings) -> Result<Self, SimError> {
        params.validate()?;
        settings.validate()?;
        for (i, v) in z0.iter().enumerate() {
            if !v.is_finite() {
                return Err(SimError::InvalidState {
                    name: STATE_NAMES[i],
                    value: *v,
                });
            }
        }
        let mut y = [0.0; NA];
        y[..NX].copy_from_slice(&z0);
        let units = crate::model::Units::of(&params);
        let state_unit = units.state();
        let settings = settings.for_robot(&units);
        let tol = Tolerances {
            rtol: settings.rtol,
            atol: settings.atol,
            max_step: settings.max_step,
        };
        let zeno_len = settings.zeno_max_events + 1;
        let mut plant = Self {
            params,
            base: params,
            patch: None,
            on_patch: false,
            patch_crossings: Vec::new(),
            settings,
            state_unit,
            t: 0.0,
            y,
            modes: [Mode::Sliding; 2],
            hints: [[0.0; 2]; 2],
            input: Phase::motor(0.0, [0.0; 2]),
            ke0: 0.0,
            external_energy: 0.0,
            stick_work: 0.0,
            events: Vec::new(),
            samples: Vec::new(),
            integ: Dopri5::new(tol),
            next_sample: 0,
            recent: vec![f64::NEG_INFINITY; zeno_len],
            recent_pos: 0,
            restarts: 0,
            pulsing: false,
            pulse_mode_changes: 0,
        };
        let sel = plant.select_memoryless();
        plant.modes = sel.0;
        plant.hints = sel.1;
        // The initial projection is part of the initial state, not work.
        plant.stick_work = 0.0;
        plant.ke0 = plant.kinetic_energy();
        Ok(plant)
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Current state `[x, y, θ, vx, vy, ω, w1, w2]`.
    pub fn state(&self) -> [f64; NX] {
        robot_state(&self.y)
    }

    /// Current contact modes.
    pub fn modes(&self) -> Modes {
        self.modes
    }

    /// Current physical parameters (with the friction patch's scaling while on it).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The friction patch, if any.
    pub fn friction_patch(&self) -> Option<&FrictionPatch> {
        self.patch.as_ref()
    }

    /// Whether the robot is on the friction patch now.
    pub fn on_patch(&self) -> bool {
        self.on_patch
    }

    /// The crossings of the friction patch's boundary so far, in time order.
    pub fn patch_crossings(&self) -> &[PatchCrossing] {
        &self.patch_crossings
    }

    /// Installs (or with `None` removes) a friction patch ([`FrictionPatch`]): from now on the
    /// friction coefficients depend on the robot's position, and every crossing of the patch's
    /// boundary is an event (localised exactly like a mode change; the parameters switch there and
    /// the modes are reselected). The modes are reselected for the current position at once.
    pub fn set_friction_patch(&mut self, patch: Option<FrictionPatch>) -> Result<(), SimError> {
        if let Some(p) = &patch {
            p.validate()?;
            p.apply(&self.base).validate()?;
        }
        self.patch = patch;
        let z = self.state();
        self.on_patch = patch.is_some_and(|p| p.contains(z[0], z[1]));
        self.params = self.effective_params();
        self.reselect_memoryless();
        Ok(())
    }

    /// The base parameters scaled by the patch while on it.
    fn effective_params(&self) -> Params {
        match (&self.patch, self.on_patch) {
            (Some(p), true) => p.apply(&self.base),
            _ => self.base,
        }
    }

    /// The patch witness, signed so that the next crossing makes it rise through zero: negative
    /// while the robot is on the side it is recorded on (`−∞`, never firing, without a patch).
    fn patch_value(&self, y: &[f64; NA]) -> f64 {
        match &self.patch {
            Some(p) => {
                let g = p.witness(y[0], y[1]);
                if self.on_patch {
                    g
                } else {
                    -g
                }
            }
            None => f64::NEG_INFINITY,
        }
    }

    /// Crosses the patch boundary at the current time: switches the parameters, reselects the
    /// modes and logs the crossing.
    fn cross_patch(&mut self) -> Result<(), SimError> {
        self.check_zeno()?;
        self.on_patch = !self.on_patch;
        self.params = self.effective_params();
        self.patch_crossings.push(PatchCrossing {
            t: self.t,
            entered: self.on_patch,
        });
        self.reselect_memoryless();
        self.push_sample_now();
        Ok(())
    }

    /// The settings in force: those given, in this robot's units ([`Settings::for_robot`]).
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The input applied last.
    pub fn input(&self) -> Phase {
        self.input
    }

    /// Contact-mode changes inside the pulses of pulsed fast-PWM phases
    /// ([`PwmIntegration::Pulsed`]): a stiff brake can make a wheel slip in every brake pulse and
    /// stick again in the drive pulse. They are counted here; [`Plant::events`] logs a pulsed
    /// phase's modes at its period boundaries only (a change from one boundary to the next, at
    /// the boundary), so the event log stays one of mode changes at the resolution of the period.
    pub fn pulse_mode_changes(&self) -> u64 {
        self.pulse_mode_changes
    }

    /// The mode changes so far, in time order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The trajectory samples so far: every `sample_interval` on the global grid, one row at every
    /// event (after it), one at the start of every phase and one at the end of the run so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Removes and returns the samples recorded so far (to bound memory in long runs).
    pub fn take_samples(&mut self) -> Vec<Sample> {
        std::mem::take(&mut self.samples)
    }

    /// Running quadratures since time 0.
    pub fn quadratures(&self) -> Quadratures {
        Quadratures {
            work_torque: self.y[q::WORK_TORQUE],
            work_friction: self.y[q::WORK_FRICTION] + self.stick_work,
            motor_effort: [self.y[q::EFFORT1], self.y[q::EFFORT2]],
            slip: self.y[q::SLIP],
            motor_work: self.y[q::MOTOR_WORK],
        }
    }

    /// Kinetic energy of the current state under the current parameters (J).
    pub fn kinetic_energy(&self) -> f64 {
        kinetic_energy(&self.params, &self.state())
    }

    /// Kinetic energy at time 0 (J).
    pub fn initial_kinetic_energy(&self) -> f64 {
        self.ke0
    }

    /// Kinetic-energy jumps imposed from outside (velocity changes, parameter changes) so far (J).
    pub fn external_energy(&self) -> f64 {
        self.external_energy
    }

    /// Energy balance `ΔKE − (W_torque + W_friction) − external jumps`; zero for an exact plant.
    pub fn energy_residual(&self) -> f64 {
        let qd = self.quadratures();
        self.kinetic_energy()
            - self.ke0
            - (qd.work_torque + qd.work_friction)
            - self.external_energy
    }

    /// Contact forces at the current state, in the current modes, under the current input.
    pub fn contact_forces(&self) -> ContactForces<f64> {
        self.field().forces(&self.state())
    }

    /// Work counters of the integrator, and the number of witness-triggered restarts.
    pub fn stats(&self) -> (IntegratorStats, u64) {
        (self.integ.stats(), self.restarts)
    }

    /// Replaces the physical parameters (model mismatch) and reselects the modes. With a friction
    /// patch installed these are the parameters off the patch (on it, its scale applies to them).
    /// The kinetic-energy change this causes is booked as external energy.
    pub fn set_params(&mut self, params: Params) -> Result<(), SimError> {
        params.validate()?;
        if let Some(p) = &self.patch {
            p.apply(&params).validate()?;
        }
        let before = self.kinetic_energy();
        self.base = params;
        self.params = self.effective_params();
        self.external_energy += self.kinetic_energy() - before;
        self.reselect_memoryless();
        Ok(())
    }

    /// Adds `dnu` to the generalised velocity `[vx, vy, ω, w1, w2]` (an impulsive disturbance) and
    /// reselects the modes. The kinetic-energy change is booked as external energy.
    pub fn apply_velocity_change(&mut self, dnu: [f64; 5]) -> Result<(), SimError> {
        if !dnu.iter().all(|v| v.is_finite()) {
            return Err(SimError::InvalidInput(format!(
                "velocity change {dnu:?} is not finite"
            )));
        }
        let before = self.kinetic_energy();
        for (k, d) in dnu.iter().enumerate() {
            self.y[3 + k] += d;
        }
        self.external_energy += self.kinetic_energy() - before;
        self.reselect_memoryless();
        Ok(())
    }

    /// Advances over a sequence of phases.
    pub fn run(&mut self, phases: &[Phase]) -> Result<(), SimError> {
        phases.iter().try_for_each(|ph| self.advance(ph))
    }

    /// The vector field at the current state (slip directions of the current state).
    fn field(&self) -> Field<'_> {
        Field {
            params: &self.params,
            modes: self.modes,
            hints: self.hints,
            brake_on: self.input.brake_on,
            duty: self.input.duty(),
            torque: self.input.torque,
            dirs: slip_directions(&self.params, &self.state()),
        }
    }

    /// The stick offsets δ of the settings.
    fn deltas(&self) -> Deltas {
        Deltas {
            one_d: self.settings.stick_delta,
            two_d: self.settings.stick_delta_2d,
        }
    }

    /// Mode map with candidates by slip speed: up to `stick_tol`, and a sliding wheel inside its
    /// δ-ball (see `events`, "Sticking inside the δ-ball"). Projects the candidates. Returns modes
    /// and hints.
    fn select_memoryless(&mut self) -> (Modes, [Vec2<f64>; 2]) {
        let z = self.state();
        let mut cand = candidates(&self.params, &z, self.settings.stick_tol);
        let ball = StepFrame::at(&self.field(), &z, self.deltas()).ball;
        for i in 0..2 {
            cand[i] |= ball[i];
        }
        let sel = self.select_booked(cand, [None; 2]);
        (sel.modes, sel.hints)
    }

    /// The mode map at the current state with these candidates and forced wheels; the candidates'
    /// projection onto `v_r = 0` is applied to the state and its kinetic-energy change booked as
    /// the work of the stick impulses.
    fn select_booked(&mut self, cand: [bool; 2], forced: [Option<Vec2<f64>>; 2]) -> Selection {
        let before = self.kinetic_energy();
        let mut z = self.state();
        let field = self.field();
        let sel = select(&self.params, &mut z, |z| field.torques(z), cand, forced);
        self.y[..NX].copy_from_slice(&z);
        self.stick_work += self.kinetic_energy() - before;
        sel
    }

    /// Reselects the modes memorylessly and logs the changes.
    fn reselect_memoryless(&mut self) {
        let (modes, hints) = self.select_memoryless();
        self.set_modes(modes, hints);
    }

    fn set_modes(&mut self, modes: Modes, hints: [Vec2<f64>; 2]) {
        for i in 0..2 {
            if modes[i] != self.modes[i] && self.pulsing {
                self.pulse_mode_changes += 1;
            } else if modes[i] != self.modes[i] {
                self.events.push(Event {
                    t: self.t,
                    wheel: i + 1,
                    from: self.modes[i],
                    to: modes[i],
                });
            }
        }
        self.modes = modes;
        self.hints = hints;
        self.integ.restart(0.0);
    }

    fn sample_row(&self, t: f64, y: &[f64; NA]) -> Sample {
        let mut z = robot_state(y);
        project_onto_rolling(&self.params, &mut z, self.modes);
        Sample {
            t,
            z,
            modes: self.modes,
            torque: self.field().torques(&z),
            brake_on: self.input.brake_on,
        }
    }

    /// Records a row at the current time unless the last row already shows this time, modes and input.
    fn push_sample_now(&mut self) {
        if self.settings.record_samples && !self.pulsing {
            let s = self.sample_row(self.t, &self.y);
            if let Some(last) = self.samples.last() {
                let same_input =
                    last.brake_on == s.brake_on && (s.brake_on || last.torque == s.torque);
                if last.t == s.t && last.modes == s.modes && same_input {
                    return;
                }
            }
            // A grid row can land a rounding error past a phase boundary (k·dt against a sum of
            // durations); the boundary row is exact, so such rows give way and times never decrease.
            while self.samples.last().is_some_and(|l| l.t > s.t) {
                self.samples.pop();
            }
            self.samples.push(s);
        }
    }

    /// Records grid samples in `(t0, t1]` from the integrator's dense output.
    fn push_grid_samples(&mut self, t1: f64) {
        if !self.settings.record_samples {
            return;
        }
        let dt = self.settings.sample_interval;
        let slack = 1e-12 * t1.abs().max(1.0);
        let mut y = [0.0; NA];
        loop {
            let ts = self.next_sample as f64 * dt;
            if ts > t1 + slack {
                break;
            }
            let after_last = self.samples.last().is_none_or(|s| ts > s.t + slack);
            if after_last && ts >= self.integ.step_start() - slack {
                self.integ.interpolate(ts.min(t1), &mut y);
                let row = self.sample_row(ts, &y);
                self.samples.push(row);
            }
            self.next_sample += 1;
        }
    }

    fn check_zeno(&mut self) -> Result<(), SimError> {
        self.restarts += 1;
        let n = self.recent.len();
        self.recent[self.recent_pos] = self.t;
        self.recent_pos = (self.recent_pos + 1) % n;
        // The oldest entry is the one about to be overwritten next.
        let oldest = self.recent[self.recent_pos];
        if self.t - oldest <= self.settings.zeno_window {
            return Err(SimError::Zeno {
                t: self.t,
                count: n,
                window: self.settings.zeno_window,
            });
        }
        Ok(())
    }

    /// Applies `phase` for `phase.duration` seconds: reselects the modes for the new input, then
    /// integrates event by event to the end of the phase. A fast-PWM phase is integrated as
    /// [`Settings::fast_pwm`] says ([`PwmIntegration`]).
    pub fn advance(&mut self, phase: &Phase) -> Result<(), SimError> {
        check_phase(phase)?;
        let umax = self.params.torque_limit;
        let torque = phase.torque.map(|u| u.clamp(-umax, umax));
        let pulsed = self.settings.fast_pwm == PwmIntegration::Pulsed;
        match phase.pwm {
            Some(pwm) if pulsed && pwm.duty > 0.0 && pwm.duty < 1.0 => {
                self.push_phase_start(phase, torque);
                let periods = (phase.duration * pwm.frequency).round().max(1.0);
                let period = phase.duration / periods;
                let brake = Phase::brake(0.5 * (1.0 - pwm.duty) * period);
                let drive = Phase::motor(pwm.duty * period, torque);
                let t_end = self.t + phase.duration;
                let mut boundary = self.modes;
                for k in 0..periods as u64 {
                    self.pulsing = true;
                    let r = self.pulse_period(
                        &brake,
                        &drive,
                        (k + 1 == periods as u64).then_some(t_end),
                    );
                    self.pulsing = false;
                    r?;
                    self.log_period_modes(&mut boundary);
                }
                self.t = t_end;
                self.input = Phase { torque, ..*phase };
                self.push_sample_now();
                Ok(())
            }
            _ => {
                self.input = Phase { torque, ..*phase };
                self.reselect_memoryless();
                self.push_sample_now();
                let input = self.input;
                self.integrate(&input)?;
                self.push_sample_now();
                Ok(())
            }
        }
    }

    /// One period of a pulsed fast PWM: brake, drive, brake; the last period ends at `end`.
    fn pulse_period(
        &mut self,
        brake: &Phase,
        drive: &Phase,
        end: Option<f64>,
    ) -> Result<(), SimError> {
        self.integrate(brake)?;
        self.integrate(drive)?;
        let tail = end.map_or(brake.duration, |t| (t - self.t).max(0.0));
        self.integrate(&Phase::brake(tail))
    }

    /// Logs the change of each wheel's mode since the previous period boundary (`boundary`, then
    /// updated) as an event at the current time, with its row.
    fn log_period_modes(&mut self, boundary: &mut Modes) {
        if *boundary == self.modes {
            return;
        }
        for i in 0..2 {
            if boundary[i] != self.modes[i] {
                self.events.push(Event {
                    t: self.t,
                    wheel: i + 1,
                    from: boundary[i],
                    to: self.modes[i],
                });
            }
        }
        *boundary = self.modes;
        self.push_sample_now();
    }

    /// The row at the start of a pulsed fast-PWM phase: the phase's input recorded as a whole
    /// (its mean torque), before the pulses take over.
    fn push_phase_start(&mut self, phase: &Phase, torque: [f64; 2]) {
        self.input = Phase { torque, ..*phase };
        self.push_sample_now();
    }

    /// Integrates `phase` (already checked and saturated) from the current state, event by event:
    /// no rows at its start and end (the caller's), grid rows and event rows inside.
    fn integrate(&mut self, phase: &Phase) -> Result<(), SimError> {
        if self.input != *phase {
            self.input = *phase;
            self.reselect_memoryless();
        }
        let t_end = self.t + phase.duration;
        let delta = self.deltas();
        let kinks = self.settings.brake_breakpoints;
        let mut witnesses = WitnessSet::new(&self.field(), &self.y, delta, kinks, &[]);
        let mut steps = 0u64;
        // The patch witness at the step start (0: disarmed, just after a crossing).
        let mut patch_prev = self.patch_value(&self.y);
        let mut y1 = [0.0; NA];
        let mut ytmp = [0.0; NA];
        while self.t < t_end {
            let stats0 = self.integ.stats();
            let params = self.params;
            let field = Field {
                params: &params,
                dirs: witnesses.frame.dirs,
                ..self.field()
            };
            let mut rhs = |_t: f64, y: &[f64; NA], dy: &mut [f64; NA]| field.eval(y, dy);
            let t0 = self.t;
            let y0 = self.y;
            self.integ.set_atol(&self.atol_for(&y0));
            let mut t1 = self
                .integ
                .step(&mut rhs, t0, &y0, t_end, &mut y1)
                .map_err(|e| step_error(t0, e))?;
            let cur = witnesses.values(&field, &y1);
            let integ = &self.integ;
            let cross = witnesses.crossings(
                &field,
                &cur,
                t0,
                t1,
                self.settings.event_time_tol,
                |t, out| integ.interpolate(t, out),
            );
            let first = cross
                .iter()
                .flatten()
                .map(|c| c.t)
                .fold(f64::INFINITY, f64::min);
            // The friction patch's boundary, localised on the same dense output. A crossing in the
            // first step after the previous one (witness disarmed) is taken at the step end: the
            // robot grazed the boundary within one step.
            let patch_cur = self.patch_value(&y1);
            let mut patch_t = None;
            if patch_prev < 0.0 && patch_cur >= 0.0 {
                let (patch, sign) = (self.patch, if self.on_patch { 1.0 } else { -1.0 });
                let g = |t: f64| {
                    let mut y = [0.0; NA];
                    integ.interpolate(t, &mut y);
                    patch.map_or(-1.0, |p| sign * p.witness(y[0], y[1]))
                };
                let tol = self.settings.event_time_tol;
                patch_t = Some(illinois(g, t0, t1, patch_prev, patch_cur, tol));
            } else if patch_prev == 0.0 && patch_cur > 0.0 {
                patch_t = Some(t1);
            }
            // A patch crossing strictly before every mode event is handled alone; otherwise the
            // mode events come first and the patch witness is looked at again from there.
            let patch_first = patch_t.filter(|&tp| tp < first);
            let mut fired: [Option<Crossing>; 4] = [None; 4];
            if let Some(tp) = patch_first {
                if tp < t1 {
                    self.integ
                        .step_to(&mut rhs, t0, &y0, tp - t0, &mut ytmp)
                        .map_err(|e| step_error(t0, e))?;
                    y1 = ytmp;
                    t1 = tp;
                }
            } else if first.is_finite() {
                let window = 2.0 * self.settings.event_time_tol;
                for k in 0..4 {
                    fired[k] = cross[k].filter(|c| c.t <= first + window);
                }
                if first < t1 {
                    self.integ
                        .step_to(&mut rhs, t0, &y0, first - t0, &mut ytmp)
                        .map_err(|e| step_error(t0, e))?;
                    y1 = ytmp;
                    t1 = first;
                }
            }
            let st = self.integ.stats();
            steps += (st.accepted + st.rejected) - (stats0.accepted + stats0.rejected);
            let mut z = robot_state(&y1);
            project_onto_rolling(&params, &mut z, self.modes);
            y1[..NX].copy_from_slice(&z);
            if !y1.iter().all(|v| v.is_finite()) {
                return Err(SimError::NonFinite { t: t1 });
            }
            self.push_grid_samples(t1);
            self.t = t1;
            self.y = y1;
            if patch_first.is_some() {
                self.cross_patch()?;
                witnesses = WitnessSet::new(&self.field(), &self.y, delta, kinks, &[]);
                patch_prev = 0.0;
            } else {
                if !fired.iter().any(Option::is_some) {
                    // The next step; a wheel its grown δ-ball finds in the stick set sticks here.
                    fired = witnesses.rebase(&field, &self.y, &cur, t1);
                }
                if fired.iter().any(Option::is_some) {
                    let disarm = self.handle_event(&fired, witnesses.frame.ball)?;
                    witnesses = WitnessSet::new(&self.field(), &self.y, delta, kinks, &disarm);
                }
                patch_prev = self.patch_value(&self.y);
            }
            if patch_prev > 0.0 {
                // Past the boundary already (a crossing that tied with a mode event): cross here.
                self.cross_patch()?;
                witnesses = WitnessSet::new(&self.field(), &self.y, delta, kinks, &[]);
                patch_prev = 0.0;
            }
            if steps >= self.settings.max_steps && self.t < t_end {
                return Err(SimError::TooManySteps {
                    t: self.t,
                    max: self.settings.max_steps,
                });
            }
        }
        self.t = t_end;
        Ok(())
    }

    /// Absolute tolerances for a step from `y`: the velocities `[vx, vy, ω, w1, w2]` are measured against
    /// the largest of them (a velocity that starts at zero, like `vy` at a slip onset, is judged on the
    /// scale of the motion, not on `atol` alone), the pose and the quadratures componentwise.
    ///
    /// Both are measured in the robot's units (`state_unit`): the velocities against the largest of
    /// them in those units, each absolute tolerance times its component's unit.
    fn atol_for(&self, y: &[f64; NA]) -> [f64; NA] {
        let s = &self.settings;
        let u = &self.state_unit;
        let nu_max = (3..NX).fold(0.0f64, |m, i| m.max((y[i] / u[i]).abs()));
        let mut atol = [s.atol; NA];
        for i in 0..3 {
            atol[i] = s.atol * u[i];
        }
        for i in 3..NX {
            atol[i] = (s.atol + s.rtol * nu_max) * u[i];
        }
        atol
    }

    /// Handles the witnesses that fired at the current time; `ball` are the sliding wheels that were
    /// inside their δ-ball at the step start (a stick witness of one of them is their common hold
    /// margin: all of them are rolling candidates). Returns the witnesses to disarm.
    fn handle_event(
        &mut self,
        fired: &[Option<Crossing>; 4],
        ball: [bool; 2],
    ) -> Result<Vec<Witness>, SimError> {
        self.check_zeno()?;
        let mut disarm = Vec::new();
        let mut mode_event = false;
        let mut forced: [Option<Vec2<f64>>; 2] = [None; 2];
        let mut stuck = [false; 2];
        let z0 = self.state();
        let hold = self.field().forces(&z0).forces;
        for c in fired.iter().flatten() {
            match c.witness {
                Witness::Cone(i) => {
                    // RR: release the wheel whose equal-split force is further outside its cone.
                    let i = if self.modes == [Mode::Rolling; 2] {
                        let excess = hold.map(|f| cone_margin(&self.params, f));
                        usize::from(excess[1] > excess[0])
                    } else {
                        i
                    };
                    forced[i] = Some(hold[i]);
                    mode_event = true;
                }
                Witness::Stick(i) => {
                    stuck[i] = true;
                    if ball[i] {
                        stuck = [0, 1].map(|k| stuck[k] || ball[k]);
                    }
                    mode_event = true;
                }
                Witness::BrakeKink(_) => disarm.push(c.witness),
            }
        }
        if mode_event {
            // Both sliding (2-D slips): a wheel whose slip is within 10 δ₂ of zero when the other one
            // sticks is tried as rolling too. Otherwise the pair can end up sliding at a slip below δ₂
            // where the coupled friction directions chatter (the first wheel released at zero slip,
            // the second one never crossing δ₂ from above).
            let tol = if self.modes == [Mode::Sliding; 2] {
                self.settings
                    .stick_tol
                    .max(10.0 * self.settings.stick_delta_2d)
            } else {
                self.settings.stick_tol
            };
            let mut cand = candidates(&self.params, &z0, tol);
            for i in 0..2 {
                cand[i] |= stuck[i];
            }
            let sel = self.select_booked(cand, forced);
            self.set_modes(sel.modes, sel.hints);
        } else {
            self.integ.restart(0.0);
        }
        self.push_sample_now();
        Ok(disarm)
    }
}

/// Checks a phase: a finite duration ≥ 0, finite torques, a fast PWM's duty in `[0, 1]` and a
/// positive finite frequency.
fn check_phase(phase: &Phase) -> Result<(), SimError> {
    if !(phase.duration.is_finite() && phase.duration >= 0.0) {
        return Err(SimError::InvalidInput(format!(
            "phase duration {} must be finite and ≥ 0",
            phase.duration
        )));
    }
    if !phase.torque.iter().all(|u| u.is_finite()) {
        return Err(SimError::InvalidInput(format!(
            "torque {:?} is not finite",
            phase.torque
        )));
    }
    if let Some(p) = phase.pwm {
        if !(p.duty.is_finite() && (0.0..=1.0).contains(&p.duty)) {
            return Err(SimError::InvalidInput(format!(
                "fast PWM duty {} must lie in [0, 1]",
                p.duty
            )));
        }
        if !(p.frequency.is_finite() && p.frequency > 0.0) {
            return Err(SimError::InvalidInput(format!(
                "fast PWM frequency {} Hz must be positive and finite",
                p.frequency
            )));
        }
        if phase.brake_on {
            return Err(SimError::InvalidInput(
                "a fast PWM phase has brake_on = false (the duty says how long it brakes)".into(),
            ));
        }
    }
    Ok(())
}

fn step_error(t: f64, e: StepFailure) -> SimError {
    match e {
        StepFailure::Underflow { h } => SimError::StepUnderflow { t, h },
        StepFailure::NonFinite => SimError::NonFinite { t },
    }
}
