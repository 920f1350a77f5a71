//! The sampled loop of Fig. 7 on a physics plant: at the control rate, sensors
//! are read, the controller computes steering rates, and the plant (servos,
//! human, rigid bodies) runs one control period under them.

use super::{Event, RunError, SimSettings, Sink, StepRow};
use crate::cobot::Architecture;
use crate::control::{FollowerState, PathFollower};
use crate::operator::ForceOperator;
use crate::plant::physics::PhysicsPlant;
use std::sync::atomic::{AtomicBool, Ordering};

#[allow(clippy::too_many_arguments)]
pub fn run_sampled<A: Architecture<N, C>, const N: usize, const C: usize>(
    follower: &PathFollower<A, N, C>,
    plant: &mut dyn PhysicsPlant<N, C>,
    operator: &ForceOperator<N>,
    mut sensor_model: crate::sensors::SensorModel<N, C>,
    operator_noise: f64,
    mut state: FollowerState<N>,
    settings: &SimSettings,
    sink: &mut dyn Sink<N, C>,
    stop: Option<&AtomicBool>,
) -> Result<FollowerState<N>, RunError> {
    let dt = settings.dt;
    let steps = (settings.duration / dt).round() as u64;
    let mut travelled = 0.0;
    let mut closest = follower.path.closest(&plant.sensors(0.0).config, Some(state.sp));
    let mut skidding = [false; C];
    let mut wavering = crate::rng::SplitMix::stream(sensor_model.seed(), 2);
    sink.event(&Event::Start { time: 0.0 })?;
    for k in 0..=steps {
        let t = k as f64 * dt;
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Err(RunError::Interrupted { time: t });
        }
        let truth = plant.sensors(t);
        if !(truth.config.iter().chain(truth.velocity.iter()).chain(truth.steering.iter()).all(|v| v.is_finite())) {
            return Err(RunError::NonFinite { time: t, what: "plant state" });
        }
        let sensors = sensor_model.read(&truth);
        if !(sensors.config.iter().chain(sensors.velocity.iter()).chain(sensors.steering.iter()).all(|v| v.is_finite())) {
            return Err(RunError::NonFinite { time: t, what: "plant state" });
        }
        if follower.observe(&sensors, &mut state) {
            sink.event(&Event::Reversal { time: t, s: travelled })?;
        }
        let law = match follower.law(&sensors, &state) {
            Ok(l) => l,
            Err(error) => {
                let s = match error {
                    crate::control::ControlError::Perpendicular { s, .. } => s,
                    _ => f64::NAN,
                };
                sink.event(&Event::Singularity { time: t, s, message: error.to_string() })?;
                return Err(RunError::Control { time: t, error });
            }
        };
        let s_dot = law.tangent.dot(&sensors.velocity);
        let (cmd, singular) = follower.steer(&sensors, &law, &state, s_dot);
        if singular {
            sink.event(&Event::CvtSingular { time: t, s: travelled })?;
        }
        // Metrics and logs are of the plant's true state, not of what the sensors say.
        let (near, distance, planar_distance) = super::track_closest(&*follower.path, &truth.config, closest);
        closest = near;
        let report = *plant.report();
        for i in 0..C {
            let now = report.skid[i] > 0.0;
            if now != skidding[i] {
                sink.event(&if now { Event::Skid { time: t, cvt: i } } else { Event::Grip { time: t, cvt: i } })?;
                skidding[i] = now;
            }
        }
        if k % settings.log_every == 0 || k == steps {
            sink.row(&StepRow {
                step: k,
                time: t,
                s: travelled,
                sp: state.sp,
                dsp: state.dsp,
                config: truth.config,
                reference: law.reference.point,
                error: truth.config - law.reference.point,
                distance,
                planar_distance,
                steering: truth.steering,
                steering_rate: cmd.rate,
                measured_rate: report.steering_rate,
                speed: s_dot,
                alignment: law.alignment,
                disagreement: report.disagreement,
                slip: report.slip,
                constraint_force: report.force,
                skid: report.skid,
                wrench: report.wrench,
                kinetic_energy: report.kinetic_energy,
            })?;
        }
        if k == steps {
            break;
        }
        // The dynamic extension over the control period, exact for constant s_p''.
        let ds = s_dot * dt;
        let (dsp, spp, dtc) = state.rate_per_length(&law);
        state.sp += dsp * ds + 0.5 * spp * ds * ds;
        state.dsp += spp * ds;
        state.tc = (state.tc + dtc * ds).normalize();
        travelled += ds.abs();
        let mut wrench = operator.wrench(&plant.view(t));
        if operator_noise > 0.0 {
            for v in wrench.iter_mut() {
                *v += operator_noise * wavering.normal();
            }
        }
        plant.step(&wrench, &cmd.rate, dt);
    }
    sink.event(&Event::End { time: steps as f64 * dt })?;
    Ok(state)
}
