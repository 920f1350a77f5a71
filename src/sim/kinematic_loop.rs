//! The paper's simulation: the kinematic plant and the controller integrated
//! together by classical RK4, the control law evaluated at every stage (a
//! continuous-time controller), so the closed loop is the paper's `y'' = v`
//! up to the integrator's error.

use super::{Event, RunError, SimSettings, Sink, StepRow};
use crate::cobot::Architecture;
use crate::control::{FollowerState, PathFollower, Sensors};
use crate::operator::SpeedOperator;
use crate::plant::KinematicPlant;
use nalgebra::SVector;
use std::sync::atomic::{AtomicBool, Ordering};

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
}

pub struct KinematicLoop<'a, A, const N: usize, const C: usize> {
    pub follower: &'a PathFollower<A, N, C>,
    pub calibration: &'a crate::sensors::SensorSpec<C>,
    pub plant: KinematicPlant<A, N, C>,
    pub operator: &'a SpeedOperator,
    pub state: FollowerState<N>,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> KinematicLoop<'_, A, N, C> {
    fn x(&self) -> X<N, C> {
        X {
            r: self.plant.config,
            phi: self.plant.steering,
            s: self.plant.travelled,
            sp: self.state.sp,
            dsp: self.state.dsp,
            tc: self.state.tc,
        }
    }

    fn sensors(&self, t: f64, x: &X<N, C>) -> Sensors<N, C> {
        let dir = self.plant.allowed_direction(&x.r, &x.phi);
        Sensors {
            time: t,
            config: x.r,
            velocity: dir * self.operator.speed(t),
            steering: x.phi,
            force: SVector::zeros(),
        }
    }

    #[inline]
    fn eval(&self, t: f64, x: &X<N, C>) -> Result<Eval<N, C>, RunError> {
        let sensors = crate::sensors::SensorModel::calibrate(self.calibration, &self.sensors(t, x));
        let st = FollowerState {
            sp: x.sp,
            dsp: x.dsp,
            tc: x.tc,
            heading: self.state.heading,
        };
        let fwd = self.follower.forward(&sensors);
        let law = self
            .follower
            .law(&sensors, &fwd, &st)
            .map_err(|error| RunError::Control { time: t, error })?;
        let s_dot = law.tangent.dot(&sensors.velocity);
        let (cmd, singular_cvt) = self.follower.steer(&sensors, &law, &st, s_dot);
        let (dsp, spp, dtc) = st.rate_per_length(&law);
        let dx = X {
            r: sensors.velocity,
            phi: cmd.rate,
            s: s_dot.abs(),
            sp: dsp * s_dot,
            dsp: spp * s_dot,
            tc: dtc * s_dot,
        };
        Ok(Eval {
            dx,
            speed: self.operator.speed(t),
            reference: law.reference.point,
            error: law.error,
            alignment: law.alignment,
            singular_cvt,
        })
    }

    fn row(
        &self,
        step: u64,
        t: f64,
        e: &Eval<N, C>,
        distance: f64,
        planar_distance: f64,
    ) -> StepRow<N, C> {
        StepRow {
            step,
            time: t,
            s: self.plant.travelled,
            sp: self.state.sp,
            dsp: self.state.dsp,
            config: self.plant.config,
            reference: e.reference,
            error: e.error,
            distance,
            planar_distance,
            steering: self.plant.steering,
            steering_rate: e.dx.phi,
            speed: e.speed,
            alignment: e.alignment,
            // Ideal servos: the measured rate is the command.
            plant: crate::plant::physics::PlantReport {
                disagreement: self.plant.disagreement,
                steering_rate: e.dx.phi,
                ..Default::default()
            },
            mode: 0.0,
            fixture: -1.0,
            penetration: 0.0,
        }
    }
}

#[allow(clippy::too_many_arguments)]
/// Runs the kinematic loop for `settings.duration`, logging to `sink`. A run that
/// stops on a singularity logs it as an event before returning the error.
pub fn run_kinematic<A: Architecture<N, C>, const N: usize, const C: usize>(
    follower: &PathFollower<A, N, C>,
    plant: KinematicPlant<A, N, C>,
    operator: &SpeedOperator,
    calibration: &crate::sensors::SensorSpec<C>,
    state: FollowerState<N>,
    settings: &SimSettings,
    sink: &mut dyn Sink<N, C>,
    stop: Option<&AtomicBool>,
) -> Result<(KinematicPlant<A, N, C>, FollowerState<N>), RunError> {
    let mut lp = KinematicLoop {
        follower,
        calibration,
        plant,
        operator,
        state,
    };
    let result = lp.run(settings, sink, stop);
    if let Err(RunError::Control { time, error }) = &result {
        let s = match error {
            crate::control::ControlError::Perpendicular { s, .. } => *s,
            _ => f64::NAN,
        };
        sink.event(&Event::Singularity {
            time: *time,
            s,
            message: error.to_string(),
        })?;
    }
    result.map(|_| (lp.plant, lp.state))
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> KinematicLoop<'_, A, N, C> {
    fn run(
        &mut self,
        settings: &SimSettings,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
    ) -> Result<(), RunError> {
        let dt = settings.dt;
        let steps = (settings.duration / dt).round() as u64;
        let mut closest = self
            .follower
            .path
            .closest(&self.plant.config, Some(self.state.sp));
        sink.event(&Event::Start { time: 0.0 })?;
        let mut was_singular = false;
        for k in 0..=steps {
            let t = k as f64 * dt;
            if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                return Err(RunError::Interrupted { time: t });
            }
            let x = self.x();
            let k1 = self.eval(t, &x)?;
            let (near, distance, planar) =
                super::track_closest(&*self.follower.path, &self.plant.config, closest);
            closest = near;
            if k % settings.log_every == 0 || k == steps {
                sink.row(&self.row(k, t, &k1, distance, planar))?;
            }
            if k1.singular_cvt && !was_singular {
                sink.event(&Event::CvtSingular {
                    time: t,
                    s: self.plant.travelled,
                })?;
            }
            was_singular = k1.singular_cvt;
            if k == steps {
                break;
            }
            let k2 = self.eval(t + dt / 2.0, &x.axpy(dt / 2.0, &k1.dx))?;
            let k3 = self.eval(t + dt / 2.0, &x.axpy(dt / 2.0, &k2.dx))?;
            let k4 = self.eval(t + dt, &x.axpy(dt, &k3.dx))?;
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
            self.plant.config = n.r;
            self.plant.steering = n.phi;
            self.plant.travelled = n.s;
            self.plant.settle();
            self.state.sp = n.sp;
            self.state.dsp = n.dsp;
            self.state.tc = n.tc.normalize();
            let sensors = crate::sensors::SensorModel::calibrate(
                self.calibration,
                &self.sensors(t + dt, &self.x()),
            );
            if self
                .follower
                .observe(&sensors, &self.follower.forward(&sensors), &mut self.state)
            {
                sink.event(&Event::Reversal {
                    time: t + dt,
                    s: self.plant.travelled,
                })?;
            }
        }
        sink.event(&Event::End {
            time: steps as f64 * dt,
        })?;
        Ok(())
    }
}
