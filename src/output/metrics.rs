//! Run metrics (docs/metrics.md), accumulated step by step without storing the run.

use crate::control::Mode;
use crate::sim::{Event, Sink, StepRow};
use serde::Serialize;

#[derive(Clone, Copy, Debug)]
pub struct MetricsConfig {
    /// `|dR|` below which the run counts as settled, task units.
    pub settle_tolerance: f64,
    /// The servos' rate limit, rad/s, to report the steering rate used against it.
    pub steering_rate_limit: Option<f64>,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            settle_tolerance: 1e-3,
            steering_rate_limit: None,
        }
    }
}

/// Streaming accumulator. "Settled" is decided at the end: the settling pathlength is
/// the first `s` after which `|dR|` stays below the tolerance, so the accumulator keeps
/// the steady-state statistics since the last time the error was above it.
#[derive(Clone, Debug)]
pub struct Metrics {
    cfg: MetricsConfig,
    pub steps: u64,
    pub last: Option<(f64, f64, f64)>, // (t, s, |dR|)
    /// The distance to the planned path at the last step.
    pub last_distance: f64,
    settle_s: Option<f64>,
    ss_count: u64,
    ss_sum_err2: f64,
    ss_max_err: f64,
    ss_sum_dist2: f64,
    ss_max_dist: f64,
    ss_sum_planar2: f64,
    ss_max_planar: f64,
    max_disagreement: f64,
    max_abs_rate: f64,
    max_slip: f64,
    sum_slip2: f64,
    slip_samples: u64,
    max_force: f64,
    max_stop_force: f64,
    skid_steps: u64,
    last_kinetic_energy: f64,
    hold_steps: u64,
    /// Steps in free mode, on a wall, on a guide.
    fixture_steps: [u64; 3],
    max_penetration: f64,
    max_contact_force: f64,
    min_clearance: f64,
    max_payload_swing: f64,
    max_payload_slide: f64,
    energy_work: f64,
    energy_dissipated: f64,
    ledger_energy: f64,
    last_dt: f64,
    min_margin: f64,
    energy_in: f64,
    release_delays: (usize, f64, f64),
    person: Option<PersonAccumulator>,
    pub events: Vec<EventCount>,
}

/// The person's effort so far (a person who reacts).
#[derive(Clone, Debug, Default)]
struct PersonAccumulator {
    last_time: f64,
    positive_work: f64,
    force_integral: f64,
    peak_force: f64,
    cross_impulse: f64,
    moving_time: f64,
    steps: u64,
    sum_intent2: f64,
    max_intent: f64,
    sum_path2: f64,
    max_path: f64,
    reach_times: Vec<f64>,
    targets: usize,
    arrived: Option<f64>,
    /// The last row's force and force across the motion (0 at rest), held since.
    held: (f64, Option<f64>),
}

/// What the run cost the person (docs/metrics.md).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Person {
    /// The person's net work on the cobot, and its positive part, J.
    pub work: f64,
    pub positive_work: f64,
    /// `integral |F| dt` (N s) and the largest force (N).
    pub force_integral: f64,
    pub peak_force: f64,
    /// The force across the handle's motion: its integral (N s) and its mean over
    /// the time the handle moves (N). What a fixture makes the person fight.
    pub cross_impulse: f64,
    pub mean_cross_force: f64,
    /// The handle against the intent: rms and largest distance to where the hand
    /// meant to be at that time, and to the intended path (m).
    pub rms_intent_error: f64,
    pub max_intent_error: f64,
    pub rms_path_error: f64,
    pub max_path_error: f64,
    /// When targets were reached (within the tolerance), s, in the order they
    /// were; and when the last target was (the task time), if it was.
    pub reach_times: Vec<f64>,
    pub targets: usize,
    pub task_time: Option<f64>,
}

/// Speed of the handle below which the force across its motion is not counted,
/// m/s (the direction of a resting handle means nothing).
const MOVING: f64 = 0.01;

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub steps: u64,
    pub simulated_time: f64,
    pub pathlength: f64,
    pub wall_time: f64,
    pub real_time_factor: f64,
    pub final_error: f64,
    /// The distance from `R` to the planned path at the last step.
    pub final_distance: f64,
    /// First pathlength after which `|dR|` stays below the tolerance; `None` if never.
    pub settling_pathlength: Option<f64>,
    pub settle_tolerance: f64,
    /// Largest and rms `|dR|` after settling.
    pub max_error_after_settling: Option<f64>,
    pub rms_error_after_settling: Option<f64>,
    /// Largest and rms distance to the planned path after settling.
    pub max_distance_after_settling: Option<f64>,
    pub rms_distance_after_settling: Option<f64>,
    /// The same in the floor plane (metres at Scooter's chassis reference point).
    pub max_planar_distance_after_settling: Option<f64>,
    pub rms_planar_distance_after_settling: Option<f64>,
    pub max_disagreement: f64,
    pub max_steering_rate: f64,
    /// `max_steering_rate` over the servos' rate limit (physics plant): above 1 the
    /// servos saturated.
    pub steering_rate_used: Option<f64>,
    pub reversals: usize,
    /// Physics plant: largest and rms lateral slip speed over all CVTs, m/s.
    pub max_slip: f64,
    pub rms_slip: f64,
    /// Largest constraint force, N.
    pub max_constraint_force: f64,
    /// Physics plant: the largest force an end stop or a joint limit carried, N.
    pub max_stop_force: f64,
    /// Times a CVT started to skid, and steps with any CVT skidding.
    pub skids: usize,
    pub skid_steps: u64,
    pub final_kinetic_energy: f64,
    /// Faults injected, faults detected (holds), and the time spent holding, s.
    pub faults_injected: usize,
    pub holds: usize,
    pub hold_time: f64,
    /// Virtual fixtures: switches between modes, and the deepest the cobot went
    /// into a forbidden region, m.
    pub switches: usize,
    pub max_penetration: f64,
    /// Virtual fixtures: the time spent in free mode, on a wall and on a guide, s.
    pub fixture_time: [f64; 3],
    /// Virtual fixtures: walls released, and the mean and largest delay from the
    /// sensed pull turning back into the allowed side to the release, s.
    pub wall_releases: usize,
    pub mean_release_delay: Option<f64>,
    pub max_release_delay: Option<f64>,
    /// Real obstacles: times the cobot came into contact with one, the largest
    /// total contact force (N), and the least clearance to any (m; none without
    /// obstacles).
    pub contacts: usize,
    pub max_contact_force: f64,
    pub min_clearance: Option<f64>,
    /// A payload's largest swing from the vertical (rad) and slide on the deck (m).
    pub max_payload_swing: f64,
    pub max_payload_slide: f64,
    /// Physics plant, the energy ledger: the work done on the cobot (by the human
    /// and a payload's pull), what creep, skids and contacts took (J), and what is
    /// left unaccounted, `(work - kinetic energy - dissipated) / work` (none before
    /// any work is done).
    pub energy_work: f64,
    pub energy_dissipated: f64,
    pub energy_residual: Option<f64>,
    /// Passivity (docs/theory.md section 12): the person's work on the cobot (J), and the
    /// least, over the run, of that work less the energy the cobot and what it
    /// carries or pushes gained (J; below zero, the cobot would have pushed the
    /// person).
    pub human_work: f64,
    pub min_passivity_margin: f64,
    /// What the run cost a person who reacts.
    pub person: Option<Person>,
    /// One entry per kind of event, in the order each first happened.
    pub events: Vec<EventCount>,
}

impl Metrics {
    pub fn new(cfg: MetricsConfig) -> Self {
        Metrics {
            cfg,
            steps: 0,
            last: None,
            last_distance: f64::NAN,
            settle_s: None,
            ss_count: 0,
            ss_sum_err2: 0.0,
            ss_max_err: 0.0,
            ss_sum_dist2: 0.0,
            ss_max_dist: 0.0,
            ss_sum_planar2: 0.0,
            ss_max_planar: 0.0,
            max_disagreement: 0.0,
            max_abs_rate: 0.0,
            max_slip: 0.0,
            sum_slip2: 0.0,
            slip_samples: 0,
            max_force: 0.0,
            max_stop_force: 0.0,
            skid_steps: 0,
            last_kinetic_energy: 0.0,
            hold_steps: 0,
            fixture_steps: [0; 3],
            max_penetration: 0.0,
            max_contact_force: 0.0,
            min_clearance: f64::INFINITY,
            max_payload_swing: 0.0,
            max_payload_slide: 0.0,
            energy_work: 0.0,
            energy_dissipated: 0.0,
            ledger_energy: 0.0,
            last_dt: 0.0,
            min_margin: 0.0,
            energy_in: 0.0,
            release_delays: (0, 0.0, 0.0),
            person: None,
            events: Vec::new(),
        }
    }

    pub fn summary(&self, wall_time: f64) -> Summary {
        let (t, s, e) = self.last.unwrap_or((0.0, 0.0, f64::NAN));
        let settled = self.settle_s.is_some() && self.ss_count > 0;
        let n = self.ss_count.max(1) as f64;
        Summary {
            steps: self.steps,
            simulated_time: t,
            pathlength: s,
            wall_time,
            real_time_factor: if wall_time > 0.0 {
                t / wall_time
            } else {
                f64::INFINITY
            },
            final_error: e,
            final_distance: self.last_distance,
            settling_pathlength: self.settle_s.filter(|_| settled),
            settle_tolerance: self.cfg.settle_tolerance,
            max_error_after_settling: settled.then_some(self.ss_max_err),
            rms_error_after_settling: settled.then(|| (self.ss_sum_err2 / n).sqrt()),
            max_distance_after_settling: settled.then_some(self.ss_max_dist),
            rms_distance_after_settling: settled.then(|| (self.ss_sum_dist2 / n).sqrt()),
            max_planar_distance_after_settling: settled.then_some(self.ss_max_planar),
            rms_planar_distance_after_settling: settled.then(|| (self.ss_sum_planar2 / n).sqrt()),
            max_disagreement: self.max_disagreement,
            max_steering_rate: self.max_abs_rate,
            steering_rate_used: self.cfg.steering_rate_limit.map(|l| self.max_abs_rate / l),
            reversals: self.count("reversal"),
            max_slip: self.max_slip,
            rms_slip: if self.slip_samples > 0 {
                (self.sum_slip2 / self.slip_samples as f64).sqrt()
            } else {
                0.0
            },
            max_constraint_force: self.max_force,
            max_stop_force: self.max_stop_force,
            skids: self.count("skid"),
            skid_steps: self.skid_steps,
            final_kinetic_energy: self.last_kinetic_energy,
            faults_injected: self.count("fault_injected"),
            holds: self.count("hold"),
            hold_time: self.hold_steps as f64 * self.last_dt,
            switches: self.count("switch"),
            max_penetration: self.max_penetration,
            fixture_time: self.fixture_steps.map(|n| n as f64 * self.last_dt),
            wall_releases: self.release_delays.0,
            mean_release_delay: (self.release_delays.0 > 0)
                .then(|| self.release_delays.1 / self.release_delays.0 as f64),
            max_release_delay: (self.release_delays.0 > 0).then_some(self.release_delays.2),
            contacts: self.count("contact"),
            max_contact_force: self.max_contact_force,
            min_clearance: self.min_clearance.is_finite().then_some(self.min_clearance),
            max_payload_swing: self.max_payload_swing,
            max_payload_slide: self.max_payload_slide,
            energy_work: self.energy_work,
            energy_dissipated: self.energy_dissipated,
            energy_residual: (self.energy_work.abs() > 1e-12).then(|| {
                (self.energy_work - self.ledger_energy - self.energy_dissipated) / self.energy_work
            }),
            human_work: self.energy_in,
            min_passivity_margin: self.min_margin,
            person: self.person.as_ref().map(|p| {
                let n = p.steps.max(1) as f64;
                let task_time = p.arrived;
                Person {
                    work: self.energy_in,
                    positive_work: p.positive_work,
                    force_integral: p.force_integral,
                    peak_force: p.peak_force,
                    cross_impulse: p.cross_impulse,
                    mean_cross_force: if p.moving_time > 0.0 {
                        p.cross_impulse / p.moving_time
                    } else {
                        0.0
                    },
                    rms_intent_error: (p.sum_intent2 / n).sqrt(),
                    max_intent_error: p.max_intent,
                    rms_path_error: (p.sum_path2 / n).sqrt(),
                    max_path_error: p.max_path,
                    reach_times: p.reach_times.clone(),
                    targets: p.targets,
                    task_time,
                }
            }),
            events: self.events.clone(),
        }
    }

    /// How many events of a kind the run had.
    fn count(&self, kind: &str) -> usize {
        self.events
            .iter()
            .find(|c| c.kind == kind)
            .map_or(0, |c| c.count)
    }
}

/// The events of one kind in a run: how many, the first and last times, and the
/// first one in words. The full list goes to every sink (the recording's event log).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EventCount {
    pub kind: &'static str,
    pub count: usize,
    pub first: f64,
    pub last: f64,
    pub first_event: String,
}

impl<const N: usize, const C: usize> Sink<N, C> for Metrics {
    /// Metrics come from every step, whatever is logged.
    fn row(&mut self, _r: &StepRow<N, C>) -> std::io::Result<()> {
        Ok(())
    }

    fn step(&mut self, r: &StepRow<N, C>) -> std::io::Result<()> {
        let e = r.error.norm();
        if let Some((t, _, _)) = self.last {
            // The time one step stands for.
            if r.step > self.steps {
                self.last_dt = r.time - t;
            }
        }
        match r.mode {
            Mode::Hold => self.hold_steps += 1,
            Mode::Free => self.fixture_steps[0] += 1,
            Mode::Wall(_) => self.fixture_steps[1] += 1,
            Mode::Guide(_) => self.fixture_steps[2] += 1,
            Mode::Path => {}
        }
        self.max_penetration = self.max_penetration.max(r.penetration);
        self.steps = r.step;
        self.last = Some((r.time, r.s, e));
        self.last_distance = r.distance;
        if e >= self.cfg.settle_tolerance || !e.is_finite() {
            self.settle_s = None;
            self.ss_count = 0;
            self.ss_sum_err2 = 0.0;
            self.ss_max_err = 0.0;
            self.ss_sum_dist2 = 0.0;
            self.ss_max_dist = 0.0;
            self.ss_sum_planar2 = 0.0;
            self.ss_max_planar = 0.0;
        } else {
            if self.settle_s.is_none() {
                self.settle_s = Some(r.s);
            }
            self.ss_count += 1;
            self.ss_sum_err2 += e * e;
            self.ss_max_err = self.ss_max_err.max(e);
            self.ss_sum_dist2 += r.distance * r.distance;
            self.ss_max_dist = self.ss_max_dist.max(r.distance);
            self.ss_sum_planar2 += r.planar_distance * r.planar_distance;
            self.ss_max_planar = self.ss_max_planar.max(r.planar_distance);
        }
        self.max_disagreement = self.max_disagreement.max(r.plant.disagreement);
        self.max_abs_rate = self.max_abs_rate.max(r.steering_rate.amax());
        let p = &r.plant;
        self.max_slip = self.max_slip.max(p.slip.amax());
        self.sum_slip2 += p.slip.norm_squared();
        self.slip_samples += C as u64;
        self.max_force = self.max_force.max(p.force.amax());
        self.max_stop_force = self.max_stop_force.max(p.stop_force);
        if p.skid.amax() > 0.0 {
            self.skid_steps += 1;
        }
        self.last_kinetic_energy = p.kinetic_energy;
        self.max_contact_force = self.max_contact_force.max(p.contact_force);
        self.min_clearance = self.min_clearance.min(p.clearance);
        self.max_payload_swing = self.max_payload_swing.max(p.payload_swing);
        self.max_payload_slide = self.max_payload_slide.max(p.payload_slide);
        (self.energy_work, self.energy_dissipated) = (p.work, p.dissipated);
        self.ledger_energy = p.ledger_energy;
        self.min_margin = self.min_margin.min(r.passivity_margin);
        let gained = r.energy_in - self.energy_in;
        self.energy_in = r.energy_in;
        let h = &r.hand;
        if h.intent[0].is_finite() {
            let a = self.person.get_or_insert_with(|| PersonAccumulator {
                last_time: r.time,
                ..Default::default()
            });
            // The force of the last row was held until this one.
            let dt = r.time - a.last_time;
            a.last_time = r.time;
            a.positive_work += gained.max(0.0);
            a.force_integral += a.held.0 * dt;
            if let Some(across) = a.held.1 {
                a.cross_impulse += across * dt;
                a.moving_time += dt;
            }
            let f = h.force[0].hypot(h.force[1]);
            a.peak_force = a.peak_force.max(f);
            let speed = h.velocity[0].hypot(h.velocity[1]);
            let across = (speed > MOVING)
                .then(|| ((h.force[0] * h.velocity[1] - h.force[1] * h.velocity[0]) / speed).abs());
            a.held = (f, across);
            let e = (h.point[0] - h.intent[0]).hypot(h.point[1] - h.intent[1]);
            a.steps += 1;
            a.sum_intent2 += e * e;
            a.max_intent = a.max_intent.max(e);
            a.sum_path2 += h.path_error * h.path_error;
            a.max_path = a.max_path.max(h.path_error);
            while a.reach_times.len() < h.reached {
                a.reach_times.push(r.time);
            }
            a.targets = h.targets;
            if h.arrived && a.arrived.is_none() {
                a.arrived = Some(r.time);
            }
        }
        Ok(())
    }

    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        if let Event::Switch {
            release_delay: Some(d),
            ..
        } = event
        {
            let r = &mut self.release_delays;
            *r = (r.0 + 1, r.1 + d, r.2.max(*d));
        }
        let kind = event.kind();
        match self.events.iter_mut().find(|c| c.kind == kind) {
            Some(c) => {
                c.count += 1;
                c.last = event.time();
            }
            None => self.events.push(EventCount {
                kind,
                count: 1,
                first: event.time(),
                last: event.time(),
                first_event: event.to_string(),
            }),
        }
        Ok(())
    }
}
