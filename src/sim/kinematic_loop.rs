//! The paper's simulation: the kinematic plant and the controller integrated
//! together by classical RK4, the control law evaluated at every stage (a
//! continuous-time controller), so the closed loop is the paper's `y'' = v`
//! up to the integrator's error.

use super::{Command, CommandError, Event, RunError, Sensed, Sink, StepRow, System, Tracking};
use crate::cobot::{Architecture, Forward, Kinematics};
use crate::control::{Direction, FollowerState, PathFollower, Sensors};
use crate::operator::SpeedOperator;
use crate::plant::KinematicPlant;
use nalgebra::SVector;

/// The continuous state of plant and controller together.
#[derive(Clone, Copy)]
struct X<const N: usize, const C: usize> {
    r: SVector<f64, N>,
    phi: SVector<f64, C>,
    s: f64,
    sp: f64,
    dsp: f64,
    tc: SVector<f64, N>,
}

impl<const N: usize, const C: usize> X<N, C> {
    #[inline]
    fn axpy(&self, h: f64, d: &X<N, C>) -> X<N, C> {
        X {
            r: self.r + d.r * h,
            phi: self.phi + d.phi * h,
            s: self.s + d.s * h,
            sp: self.sp + d.sp * h,
            dsp: self.dsp + d.dsp * h,
            tc: self.tc + d.tc * h,
        }
    }
}

/// What one evaluation of the loop gives besides the derivative.
#[derive(Clone, Copy)]
struct Eval<const N: usize, const C: usize> {
    dx: X<N, C>,
    speed: f64,
    reference: SVector<f64, N>,
    error: SVector<f64, N>,
    alignment: f64,
    singular_cvt: bool,
    /// At a step's first stage only: what an observation and a command need.
    seen: Option<Seen<N, C>>,
}

/// What the sensors read at a step, its forward transformation, the law's `kN`
/// and the reference point (kept for the observation and a user's command; the
/// other RK4 stages do not write it).
#[derive(Clone, Copy)]
struct Seen<const N: usize, const C: usize> {
    sensors: Sensors<N, C>,
    fwd: Forward<N>,
    kn: SVector<f64, N>,
    reference: crate::path::PathPoint<N>,
}

/// The paper's loop as a [`System`]: the ideal plant, the calibrated sensors and
/// the path follower, one continuous state.
pub struct KinematicLoop<A, const N: usize, const C: usize> {
    pub follower: PathFollower<A, N, C>,
    pub calibration: crate::sensors::SensorSpec<C>,
    pub plant: KinematicPlant<A, N, C>,
    pub operator: SpeedOperator,
    pub state: FollowerState<N>,
    /// The first RK4 stage, evaluated by `output` (what the step observes),
    /// reused by `advance`.
    k1: Option<Eval<N, C>>,
    /// A user's command, held over every RK4 stage of the coming step: steering
    /// rates, and the person's speed.
    held_rates: Option<SVector<f64, C>>,
    held_speed: Option<f64>,
    was_singular: bool,
    /// The controller's model is the plant's cobot and the sensors read the angles
    /// unchanged, so the controller's forward transformation of a reading is the
    /// plant's at the same state: computed once, used by both. Checked at the
    /// start, never assumed.
    shared_forward: bool,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> KinematicLoop<A, N, C> {
    pub fn new(
        follower: PathFollower<A, N, C>,
        calibration: crate::sensors::SensorSpec<C>,
        plant: KinematicPlant<A, N, C>,
        operator: SpeedOperator,
        state: FollowerState<N>,
    ) -> Self {
        let shared_forward = follower.model == *plant.arch()
            && calibration.steering_offset.iter().all(|&o| o == 0.0)
            && calibration.model_offset.iter().all(|&o| o == 0.0);
        KinematicLoop {
            follower,
            calibration,
            plant,
            operator,
            state,
            k1: None,
            held_rates: None,
            held_speed: None,
            was_singular: false,
            shared_forward,
        }
    }

    /// Whether plant and controller share one forward transformation per state.
    pub fn shares_forward(&self) -> bool {
        self.shared_forward
    }

    /// Computes the controller's forward transformation apart from the plant's even
    /// where they are equal: the reference the sharing is checked against.
    pub fn without_shared_forward(mut self) -> Self {
        self.shared_forward = false;
        self
    }

    /// The person's speed at `t`: held by a user's command, else the profile's.
    #[inline]
    fn speed(&self, t: f64) -> f64 {
        self.held_speed.unwrap_or_else(|| self.operator.speed(t))
    }

    fn x(&self) -> X<N, C> {
        X {
            r: *self.plant.config(),
            phi: *self.plant.steering(),
            s: self.plant.travelled(),
            sp: self.state.sp,
            dsp: self.state.dsp,
            tc: self.state.tc,
        }
    }

    /// The plant's forward transformation at `x` (`here` when `x` is the plant's
    /// current state), the calibrated sensors, and the controller's forward
    /// transformation of them.
    #[inline]
    fn sense(&self, t: f64, x: &X<N, C>, here: Option<&Forward<N>>) -> (Sensors<N, C>, Forward<N>) {
        let plant_fwd = match here {
            Some(f) => *f,
            None => self.plant.arch().forward(&x.r, &x.phi),
        };
        let truth = Sensors {
            time: t,
            config: x.r,
            velocity: self.plant.signed(plant_fwd.direction) * self.speed(t),
            steering: x.phi,
            force: SVector::zeros(),
        };
        let sensors = crate::sensors::SensorModel::calibrate(&self.calibration, &truth);
        let fwd = if self.shared_forward {
            plant_fwd
        } else {
            self.follower.forward(&sensors)
        };
        (sensors, fwd)
    }

    /// One evaluation of the loop; `here` is the plant's forward transformation
    /// when `x` is its current state (a step's first stage), which also keeps
    /// what the step observes.
    #[inline]
    fn eval(&self, t: f64, x: &X<N, C>, here: Option<&Forward<N>>) -> Result<Eval<N, C>, RunError> {
        let (sensors, fwd) = self.sense(t, x, here);
        let st = FollowerState {
            sp: x.sp,
            dsp: x.dsp,
            tc: x.tc,
            heading: self.state.heading,
            alignment: self.state.alignment,
        };
        let law = self
            .follower
            .law(&sensors, &fwd, &st)
            .map_err(|error| RunError::Control { time: t, error })?;
        let s_dot = law.tangent.dot(&sensors.velocity);
        let (cmd, singular_cvt) = self.follower.steer(&sensors, &law, &st, s_dot);
        let (dsp, spp, dtc) = st.rate_per_length(&law);
        let dx = X {
            r: sensors.velocity,
            phi: self.held_rates.unwrap_or(cmd.rate),
            s: s_dot.abs(),
            sp: dsp * s_dot,
            dsp: spp * s_dot,
            tc: dtc * s_dot,
        };
        Ok(Eval {
            dx,
            speed: self.speed(t),
            reference: law.reference.point,
            error: law.error,
            alignment: law.alignment,
            singular_cvt,
            seen: here.map(|_| Seen {
                sensors,
                fwd,
                kn: law.kn,
                reference: law.reference,
            }),
        })
    }

    fn row(&self, step: u64, t: f64, e: &Eval<N, C>, tracking: &Tracking) -> StepRow<N, C> {
        StepRow {
            step,
            time: t,
            s: self.plant.travelled(),
            sp: self.state.sp,
            dsp: self.state.dsp,
            config: *self.plant.config(),
            reference: e.reference,
            error: e.error,
            distance: tracking.distance,
            planar_distance: tracking.planar_distance,
            steering: *self.plant.steering(),
            steering_rate: e.dx.phi,
            speed: e.speed,
            alignment: e.alignment,
            // Ideal servos: the measured rate is the command.
            plant: crate::plant::PlantReport {
                disagreement: self.plant.disagreement(),
                steering_rate: e.dx.phi,
                ..Default::default()
            },
            // No fixtures, no person's hand, no energy ledger on the ideal plant.
            ..StepRow::zero()
        }
    }
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> System<N, C>
    for KinematicLoop<A, N, C>
{
    fn config(&self) -> SVector<f64, N> {
        *self.plant.config()
    }

    fn output(
        &mut self,
        k: u64,
        t: f64,
        tracking: &Tracking,
        sink: &mut dyn Sink<N, C>,
        row: &mut StepRow<N, C>,
    ) -> Result<(), RunError> {
        let k1 = self.eval(t, &self.x(), Some(self.plant.forward()))?;
        self.state
            .cross_check(k1.alignment)
            .map_err(|error| RunError::Control { time: t, error })?;
        // A command that is not finite never reaches a row (nor the CSV).
        if !k1.dx.phi.iter().all(|v| v.is_finite()) {
            return Err(RunError::NonFinite {
                time: t,
                what: "steering command",
            });
        }
        if k1.singular_cvt && !self.was_singular {
            sink.event(&Event::CvtSingular {
                time: t,
                s: self.plant.travelled(),
            })?;
        }
        self.was_singular = k1.singular_cvt;
        self.k1 = Some(k1);
        *row = self.row(k, t, &k1, tracking);
        Ok(())
    }

    fn command(
        &mut self,
        cmd: &Command<N, C>,
        row: &mut StepRow<N, C>,
    ) -> Result<(), CommandError> {
        let Some((mut k1, seen)) = self.k1.and_then(|k| k.seen.map(|s| (k, s))) else {
            return Err(CommandError::NoReading);
        };
        if let Some(speed) = cmd.speed {
            // The first stage saw the profile's speed: evaluated again under this
            // one, so that the row, a direction and the step all see it.
            self.held_speed = Some(speed);
            match self.eval(seen.sensors.time, &self.x(), Some(self.plant.forward())) {
                // As `output` refuses it: a rate that is not finite reaches no row.
                Ok(e) if e.dx.phi.iter().all(|v| v.is_finite()) => k1 = e,
                Ok(_) => {
                    self.held_speed = None;
                    return Err(CommandError::Unsteerable {
                        field: "speed",
                        why: "the law's steering rate at this speed is not finite".to_string(),
                    });
                }
                Err(e) => {
                    self.held_speed = None;
                    return Err(CommandError::Unsteerable {
                        field: "speed",
                        why: e.to_string(),
                    });
                }
            }
        }
        // The direction is steered from what the (re-evaluated) stage saw.
        let seen = k1.seen.unwrap_or(seen);
        let rates = match (cmd.steering_rates, &cmd.direction) {
            (Some(rate), _) => rate,
            (None, Some(d)) => {
                crate::control::steer_along(
                    &self.follower.model,
                    self.follower.heading_gain,
                    &seen.sensors,
                    &seen.fwd,
                    d,
                )
                .rate
            }
            (None, None) => k1.dx.phi,
        };
        if cmd.steering_rates.is_some() || cmd.direction.is_some() {
            self.held_rates = Some(rates);
            k1.dx.phi = rates;
        }
        self.k1 = Some(k1);
        row.speed = k1.speed;
        row.steering_rate = rates;
        row.plant.steering_rate = rates;
        Ok(())
    }

    fn takes_speed(&self) -> bool {
        true
    }

    fn sensed(&self) -> Sensed<N, C> {
        let seen = self.k1.and_then(|k| k.seen);
        Sensed {
            sensors: seen.map(|s| s.sensors),
            reference: seen.map(|s| crate::control::Reference {
                sp: self.state.sp,
                dsp: self.state.dsp,
                point: s.reference,
            }),
            direction: seen.map(|s| Direction {
                tangent: self.state.tc,
                curvature: s.kn,
            }),
            mode: crate::control::Mode::Path,
        }
    }

    fn advance(&mut self, t: f64, dt: f64, sink: &mut dyn Sink<N, C>) -> Result<(), RunError> {
        let x = self.x();
        let k1 = match self.k1.take() {
            Some(k1) => k1,
            None => self.eval(t, &x, Some(self.plant.forward()))?,
        };
        let k2 = self.eval(t + dt / 2.0, &x.axpy(dt / 2.0, &k1.dx), None)?;
        let k3 = self.eval(t + dt / 2.0, &x.axpy(dt / 2.0, &k2.dx), None)?;
        let k4 = self.eval(t + dt, &x.axpy(dt, &k3.dx), None)?;
        let mut n = x.axpy(dt / 6.0, &k1.dx);
        n = n.axpy(dt / 3.0, &k2.dx);
        n = n.axpy(dt / 3.0, &k3.dx);
        n = n.axpy(dt / 6.0, &k4.dx);
        if !(n.r.iter().chain(n.phi.iter()).all(|v| v.is_finite())
            && n.sp.is_finite()
            && n.dsp.is_finite())
        {
            return Err(RunError::NonFinite {
                time: t + dt,
                what: "state",
            });
        }
        self.plant
            .move_to(n.r, n.phi, n.s)
            .map_err(|error| RunError::Plant {
                time: t + dt,
                error,
            })?;
        self.state.sp = n.sp;
        self.state.dsp = n.dsp;
        self.state.tc = n.tc.normalize();
        self.held_rates = None;
        self.held_speed = None;
        let (sensors, fwd) = self.sense(t + dt, &self.x(), Some(self.plant.forward()));
        if self.follower.observe(&sensors, &fwd, &mut self.state) {
            sink.event(&Event::Reversal {
                time: t + dt,
                s: self.plant.travelled(),
            })?;
        }
        Ok(())
    }
}
