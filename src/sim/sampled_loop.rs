//! The sampled loop of Fig. 7: at the control rate the plant's state goes through
//! the sensor block, the supervisor judges the readings, the controller (the path
//! follower, or the virtual-fixture set) computes steering rates (or the supervisor
//! holds them), and the plant (servos, human, rigid bodies, or the ideal plant)
//! runs one control period under them. Faults are applied where they happen:
//! servos, sensors, the human's force, the clock.

use super::{Command, CommandError, Event, RunError, Sensed, Sink, StepRow, System, Tracking};
use crate::cobot::Forward;
use crate::control::{
    ControlEvent, ControlEvents, ControlOutput, Controller, Mode, SteeringCommand, Supervisor,
    Verdict,
};
use crate::faults::{FaultKind, FaultSchedule};
use crate::operator::{ForceOperator, OperatorState};
use crate::path::Path;
use crate::plant::BoxedPlant;
use crate::rng::SplitMix;
use crate::sensors::SensorModel;
use nalgebra::SVector;
use std::sync::Arc;

/// Everything between the plant and the controller's law.
pub struct Machine<const N: usize, const C: usize> {
    pub sensors: SensorModel<N, C>,
    /// Standard deviation of the human's force wavering, N.
    pub operator_noise: f64,
    pub faults: FaultSchedule,
    pub supervisor: Supervisor<N, C>,
    /// When the fixture set is switched off or on, `(at, on)` in time order.
    pub switches: Vec<(f64, bool)>,
}

/// The diagram of Fig. 7 as a [`System`]: operator, plant, sensors, supervisor,
/// controller, actuators.
pub struct SampledLoop<const N: usize, const C: usize> {
    controller: Box<dyn Controller<N, C> + Send>,
    /// The planned path the rows measure against (free mode's reference).
    path: Arc<dyn Path<N>>,
    plant: BoxedPlant<N, C>,
    /// The human's force; `None` on the ideal plant, which the person moves at the
    /// speed of its own profile.
    operator: Option<ForceOperator<N>>,
    machine: Machine<N, C>,
    travelled: f64,
    skidding: [bool; C],
    touching: f64,
    on_stop: bool,
    off_deck: bool,
    wavering: SplitMix,
    fault_on: Vec<bool>,
    /// Which servos a fault holds this step (they take no command of a user's).
    servo_faulted: [bool; C],
    /// What the sensors read at the last update and the model's forward
    /// transformation of it (`None` before the first).
    reading: Option<(crate::control::Sensors<N, C>, Forward<N>)>,
    /// The supervisor's last sent rate before this step's command: a user's
    /// command is limited from it as the controller's was.
    previous_rate: SVector<f64, C>,
    /// The plant takes a speed, not a force (the ideal plant).
    takes_speed: bool,
    /// What `output` decided for the step: the limited command, whether the law
    /// ran, and the force spike to add.
    command: SteeringCommand<C>,
    ran: bool,
    spike: [f64; 3],
    /// What the person remembers, and the wrench `output` decided for the step
    /// (the person's, with the faults' spike and the wavering).
    person: Option<OperatorState>,
    wrench: SVector<f64, N>,
    /// What the person felt at the step `output` saw, and the wavering it drew
    /// for the step: where a user's hand force is applied, as the operator's.
    view: Option<crate::operator::OperatorView<N>>,
    noise: SVector<f64, N>,
    /// The next of the machine's fixture switches to apply.
    next_switch: usize,
    /// The energy stored at the start, J, and the largest energy the run has
    /// handled so far (the person's work, what was gained, the energy the cobot
    /// and what it carries hold): the scale of its energy balance.
    stored_at_start: f64,
    energy_scale: f64,
    /// The plant's speed at the step `output` saw, task units/s, and its velocity.
    moving: f64,
    velocity: SVector<f64, N>,
    /// The task coordinate of the body's heading, where it has one, and the
    /// direction the plant allows (signed with the motion).
    heading: Option<usize>,
    direction: SVector<f64, N>,
    /// The control period, s.
    dt: f64,
}

/// The divergence threshold of the energy balance: a run stops as diverged when
/// the energy the cobot and what it carries gained exceeds the person's work by
/// more than this share of the largest energy the run has handled, plus
/// [`DIVERGENCE_FLOOR`] J (docs/physics.md, "Invariants"). It is a thousand times
/// the accuracy the invariants hold the bundled worlds to.
pub const DIVERGENCE_SHARE: f64 = 1e-3;
pub const DIVERGENCE_FLOOR: f64 = 1e-6;
/// ... plus this share of the stored energy itself: a height's energy is only
/// known to its position's rounding (a 1e6 kg load a metre below its cart holds
/// 1e7 J, and a picometre of it is 1e-5 J).
pub const DIVERGENCE_ROUNDING: f64 = 1e-9;

impl<const N: usize, const C: usize> SampledLoop<N, C> {
    /// The person's work less the energy the cobot and what it carries or
    /// pushes gained since the start (docs/theory.md section 12).
    fn passivity_margin(&self, r: &crate::plant::PlantReport<N, C>) -> f64 {
        r.human_work - (r.stored_energy - self.stored_at_start)
    }

    pub fn new(
        controller: Box<dyn Controller<N, C> + Send>,
        path: Arc<dyn Path<N>>,
        mut plant: BoxedPlant<N, C>,
        operator: Option<ForceOperator<N>>,
        machine: Machine<N, C>,
        dt: f64,
    ) -> Self {
        let takes_speed = plant.set_speed(None);
        let wavering = SplitMix::stream(machine.sensors.seed(), 2);
        let fault_on = vec![false; machine.faults.faults.len()];
        let steering = plant.sensors(0.0).steering;
        let person = operator.as_ref().map(|op| op.start(&plant.view(0.0), dt));
        let stored_at_start = plant.report().stored_energy;
        SampledLoop {
            controller,
            path,
            plant,
            operator,
            machine,
            travelled: 0.0,
            skidding: [false; C],
            touching: 0.0,
            on_stop: false,
            off_deck: false,
            wavering,
            fault_on,
            servo_faulted: [false; C],
            reading: None,
            previous_rate: SVector::zeros(),
            takes_speed,
            command: SteeringCommand::hold(&steering),
            ran: false,
            spike: [0.0; 3],
            person,
            wrench: SVector::zeros(),
            view: None,
            noise: SVector::zeros(),
            next_switch: 0,
            stored_at_start,
            energy_scale: 0.0,
            moving: 0.0,
            velocity: SVector::zeros(),
            heading: None,
            direction: SVector::zeros(),
            dt,
        }
    }

    /// A force spike is `(fx, fy, tz)`: its torque goes to the heading, where the
    /// task has one (a SCARA arm's third coordinate is its height, not a turn).
    fn add_spike(&self, wrench: &mut SVector<f64, N>, heading: Option<usize>) {
        wrench[0] += self.spike[0];
        wrench[1] += self.spike[1];
        if let Some(h) = heading {
            wrench[h] += self.spike[2];
        }
    }

    /// Applies the faults active at `t` where they happen; returns whether the
    /// controller skips this update.
    fn inject_faults(&mut self, t: f64, sink: &mut dyn Sink<N, C>) -> Result<bool, RunError> {
        let mut skip = false;
        self.spike = [0.0; 3];
        self.machine.sensors.fault = None;
        for i in 0..C {
            self.plant.set_servo_fault(i, None);
        }
        self.servo_faulted = [false; C];
        for (j, f) in self.machine.faults.faults.iter().enumerate() {
            let on = f.active(t);
            if on != self.fault_on[j] {
                let what = f.describe();
                sink.event(&if on {
                    Event::FaultInjected { time: t, what }
                } else {
                    Event::FaultEnded { time: t, what }
                })?;
                self.fault_on[j] = on;
            }
            if !on {
                continue;
            }
            match f.kind {
                FaultKind::Servo { cvt, fault } => {
                    self.plant.set_servo_fault(cvt, Some(fault));
                    if let Some(f) = self.servo_faulted.get_mut(cvt) {
                        *f = true;
                    }
                }
                FaultKind::Sensor(s) => self.machine.sensors.fault = Some(s),
                FaultKind::ForceSpike(v) => self.spike = v,
                FaultKind::SkipUpdate => skip = true,
            }
        }
        Ok(skip)
    }

    /// Switches the fixture set as the schedule says it is at `t`.
    fn apply_switches(&mut self, t: f64, sink: &mut dyn Sink<N, C>) -> Result<(), RunError> {
        while let Some(&(at, on)) = self.machine.switches.get(self.next_switch) {
            if at > t {
                break;
            }
            self.next_switch += 1;
            if self.controller.set_fixtures(on) {
                sink.event(&Event::Fixtures { time: t, on })?;
            }
        }
        Ok(())
    }

    /// The supervisor's verdict and the controller's update on the sensed state.
    fn decide(
        &mut self,
        t: f64,
        truth: &crate::control::Sensors<N, C>,
        sink: &mut dyn Sink<N, C>,
        dt: f64,
    ) -> Result<(SteeringCommand<C>, Option<ControlOutput<C>>), RunError> {
        let sensors = self.machine.sensors.read(truth);
        // One forward transformation per step, for the supervisor and the controller.
        let fwd = self.controller.forward(&sensors);
        self.reading = Some((sensors, fwd));
        // Holding: frozen when the readings cannot be trusted, else steering the CVTs
        // into agreement about the current direction (no curvature).
        let held = SteeringCommand::hold(&truth.steering);
        let hold = |machine: &Machine<N, C>, controller: &dyn Controller<N, C>| match machine
            .supervisor
            .reason()
        {
            Some(r) if r.may_align() => controller.align(&sensors, &fwd),
            _ => held,
        };
        match self
            .machine
            .supervisor
            .check(&sensors, fwd.disagreement, dt)
        {
            Verdict::Hold(reason) => {
                sink.event(&Event::Hold {
                    time: t,
                    reason: reason.to_string(),
                })?;
                Ok((hold(&self.machine, self.controller.as_ref()), None))
            }
            Verdict::Holding => Ok((hold(&self.machine, self.controller.as_ref()), None)),
            v @ (Verdict::Follow | Verdict::Resume) => {
                if v == Verdict::Resume {
                    self.controller.reacquire(&sensors, &fwd);
                    sink.event(&Event::Resume { time: t })?;
                }
                let mut events = ControlEvents::default();
                let result = self.controller.update(&sensors, &fwd, dt, &mut events);
                let s = self.travelled;
                for e in events.iter() {
                    sink.event(&match *e {
                        ControlEvent::Reversal => Event::Reversal { time: t, s },
                        ControlEvent::CvtSingular => Event::CvtSingular { time: t, s },
                        ControlEvent::Switch { from, to, why } => Event::Switch {
                            time: t,
                            from: from.to_string(),
                            to: to.to_string(),
                            why: why.to_string(),
                            release_delay: match why {
                                crate::control::Why::Released { after, .. } => Some(after),
                                _ => None,
                            },
                        },
                    })?;
                }
                let o = result.map_err(|error| RunError::Control { time: t, error })?;
                Ok((o.command, Some(o)))
            }
        }
    }
}

impl<const N: usize, const C: usize> System<N, C> for SampledLoop<N, C> {
    fn config(&self) -> SVector<f64, N> {
        self.plant.sensors(0.0).config
    }

    fn output(
        &mut self,
        k: u64,
        t: f64,
        tracking: &Tracking,
        sink: &mut dyn Sink<N, C>,
        row: &mut StepRow<N, C>,
    ) -> Result<(), RunError> {
        let dt = self.dt;
        let skip = self.inject_faults(t, sink)?;
        self.apply_switches(t, sink)?;
        let truth = self.plant.sensors(t);
        if !(truth
            .config
            .iter()
            .chain(truth.velocity.iter())
            .chain(truth.steering.iter())
            .all(|v| v.is_finite()))
        {
            return Err(RunError::NonFinite {
                time: t,
                what: "plant state",
            });
        }
        let (wanted, output) = if skip {
            // A missed update: the servos keep the last command.
            let last = SteeringCommand {
                rate: self.machine.supervisor.last_rate(),
                angle: truth.steering,
            };
            (last, None)
        } else {
            self.decide(t, &truth, sink, dt)?
        };
        self.previous_rate = self.machine.supervisor.last_rate();
        let cmd = self.machine.supervisor.limit(&wanted);
        if !cmd.rate.iter().all(|r| r.is_finite()) {
            return Err(RunError::NonFinite {
                time: t,
                what: "steering command",
            });
        }
        self.command = cmd;
        self.ran = output.is_some();
        let report = *self.plant.report();
        for i in 0..C {
            let now = report.skid[i] > 0.0;
            if now != self.skidding[i] {
                sink.event(&if now {
                    Event::Skid { time: t, cvt: i }
                } else {
                    Event::Grip { time: t, cvt: i }
                })?;
                self.skidding[i] = now;
            }
        }
        // Another obstacle touched, or the last one left.
        if report.contacts > self.touching {
            sink.event(&Event::Contact {
                time: t,
                obstacles: report.contacts as usize,
            })?;
        } else if report.contacts == 0.0 && self.touching > 0.0 {
            sink.event(&Event::Release { time: t })?;
        }
        self.touching = report.contacts;
        // The mechanism came onto an end stop (or a joint limit).
        if report.stop_force > 0.0 && !self.on_stop {
            sink.event(&Event::Stop {
                time: t,
                force: report.stop_force,
            })?;
        }
        self.on_stop = report.stop_force > 0.0;
        if report.payload_off && !self.off_deck {
            sink.event(&Event::OffDeck {
                time: t,
                slide: report.payload_slide,
            })?;
        }
        self.off_deck = report.payload_off;
        // Metrics and logs are of the plant's true state, not of what the sensors say:
        // the controller's reference, or (free mode) the closest point of the path.
        let (sp, dsp, reference) = match self.controller.reference() {
            Some(r) => (r.sp, r.dsp, r.point),
            None => (0.0, 0.0, self.path.eval(tracking.closest)),
        };
        // What the person feels now: for the rows, the person's force and the
        // pathlength the coming period adds (the plant does not move before then).
        let view = self.plant.view(t);
        self.moving = view.velocity.norm();
        self.velocity = view.velocity;
        self.heading = view.frame.heading;
        self.direction = view.direction;
        // While holding (or skipping) the law did not run: report the plant's own
        // alignment with the path, which stays finite whatever the sensors say.
        let (speed, alignment) = match &output {
            Some(o) => (o.speed, o.alignment),
            None => (
                truth.velocity.norm(),
                view.direction.dot(&reference.tangent),
            ),
        };
        // The person's force for the coming period, decided on the state now.
        let mut wrench = match (&self.operator, self.person.as_mut()) {
            (Some(op), Some(state)) => op.wrench(state, &view, dt),
            _ => SVector::zeros(),
        };
        self.noise = SVector::zeros();
        if self.machine.operator_noise > 0.0 {
            for v in self.noise.iter_mut() {
                *v = self.machine.operator_noise * self.wavering.normal();
            }
            wrench += self.noise;
        }
        self.view = Some(view);
        self.add_spike(&mut wrench, view.frame.heading);
        self.wrench = wrench;
        let mut hand = self.person.as_ref().map(|p| p.hand).unwrap_or_default();
        hand.force = [wrench[0], wrench[1]];
        hand.power = wrench.dot(&view.velocity);
        let mode = if self.machine.supervisor.holding() {
            Mode::Hold
        } else {
            self.controller.mode()
        };
        *row = StepRow {
            step: k,
            time: t,
            s: self.travelled,
            sp,
            dsp,
            config: truth.config,
            reference: reference.point,
            error: truth.config - reference.point,
            distance: tracking.distance,
            planar_distance: tracking.planar_distance,
            steering: truth.steering,
            steering_rate: cmd.rate,
            speed,
            alignment,
            plant: report,
            mode,
            penetration: self.controller.penetration(&truth.config),
            hand,
            energy_in: report.human_work,
            passivity_margin: self.passivity_margin(&report),
        };
        Ok(())
    }

    fn command(
        &mut self,
        cmd: &Command<N, C>,
        row: &mut StepRow<N, C>,
    ) -> Result<(), CommandError> {
        // Everything is checked before anything changes: a refused command leaves
        // the step as the world's own controller and person made it.
        let steers = cmd.steering_rates.is_some() || cmd.direction.is_some();
        if steers {
            if let Some(cvt) = (0..C).find(|&i| self.servo_faulted[i]) {
                return Err(CommandError::ServoFaulted { cvt });
            }
        }
        let wanted = match (cmd.steering_rates, &cmd.direction) {
            (Some(rate), _) => Some(rate),
            (None, Some(d)) => match &self.reading {
                Some((sensors, fwd)) => Some(self.controller.steer_along(sensors, fwd, d).rate),
                None => return Err(CommandError::NoReading),
            },
            (None, None) => None,
        };
        if let Some(rate) = wanted {
            // The servos take it within the same limits as the controller's command.
            let sent = self.machine.supervisor.limit_from(
                &self.previous_rate,
                &SteeringCommand {
                    rate,
                    angle: self.command.angle,
                },
            );
            self.command = sent;
            row.steering_rate = sent.rate;
        }
        let pushed = match (cmd.force, cmd.hand) {
            (Some(force), _) => Some(force),
            // A hand's force goes where the operator's does, wavering and all.
            (None, Some(hand)) => match &self.view {
                Some(v) => {
                    let mut q = crate::operator::at_handle(v, hand[0], hand[1], 0.0);
                    if self.machine.operator_noise > 0.0 {
                        q += self.noise;
                    }
                    Some(q)
                }
                None => return Err(CommandError::NoReading),
            },
            (None, None) => None,
        };
        if let Some(force) = pushed {
            let mut wrench = force;
            self.add_spike(&mut wrench, self.heading);
            self.wrench = wrench;
            row.hand.force = [wrench[0], wrench[1]];
            row.hand.power = wrench.dot(&self.velocity);
        }
        if let Some(speed) = cmd.speed {
            // The ideal plant moves along the direction it allows at this speed:
            // the pathlength the period adds is the new speed's.
            self.plant.set_speed(Some(speed));
            self.velocity = self.direction * speed;
            self.moving = self.velocity.norm();
            row.speed = speed;
        }
        Ok(())
    }

    fn takes_speed(&self) -> bool {
        self.takes_speed
    }

    fn fixtures_on(&self) -> Option<bool> {
        self.controller.fixtures_on()
    }

    fn schedule_fixtures(&mut self, at: f64, on: bool) -> bool {
        if !self.controller.has_fixtures() {
            return false;
        }
        let switches = &mut self.machine.switches;
        let i = self.next_switch + switches[self.next_switch..].partition_point(|s| s.0 <= at);
        switches.insert(i, (at, on));
        true
    }

    fn sensed(&self) -> Sensed<N, C> {
        Sensed {
            sensors: self.reading.map(|(s, _)| s),
            reference: self.controller.reference(),
            direction: self.controller.direction(),
            mode: if self.machine.supervisor.holding() {
                Mode::Hold
            } else {
                self.controller.mode()
            },
        }
    }

    fn advance(&mut self, t: f64, dt: f64, _sink: &mut dyn Sink<N, C>) -> Result<(), RunError> {
        if self.ran {
            self.controller.advance(dt);
        }
        self.travelled += self.moving * dt;
        let stepped = self.plant.step(&self.wrench, &self.command.rate, dt);
        self.plant.set_speed(None);
        stepped.map_err(|error| RunError::Plant {
            time: t + dt,
            error,
        })?;
        // A passive cobot gives back no more than the person put in: past the step's
        // accuracy by far, the run has diverged (a solve that made energy).
        let r = self.plant.report();
        let gained = r.stored_energy - self.stored_at_start;
        let margin = self.passivity_margin(r);
        // The scale is the most energy in play: the person's work, what was gained,
        // and what moves (a cobot already rolling, a load that swings from the
        // start). Not the stored energy itself: a height's zero is arbitrary (a
        // load hanging a metre below the cart would make the check blind in
        // proportion to its weight).
        self.energy_scale = self
            .energy_scale
            .max(r.human_work.abs())
            .max(gained.abs())
            .max(r.kinetic_energy + r.payload_kinetic_energy);
        let bound = DIVERGENCE_SHARE * self.energy_scale
            + DIVERGENCE_FLOOR
            + DIVERGENCE_ROUNDING * r.stored_energy.abs();
        if margin < -bound {
            return Err(RunError::EnergyDiverged {
                time: t + dt,
                gained,
                work: r.human_work,
            });
        }
        Ok(())
    }
}
