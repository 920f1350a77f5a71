//! The sampled loop of Fig. 7 on a physics plant: at the control rate the plant's
//! state goes through the sensor block, the supervisor judges the readings, the
//! controller (the path follower, or the virtual-fixture set) computes steering
//! rates (or the supervisor holds them), and the plant (servos, human, rigid
//! bodies) runs one control period under them. Faults are applied where they
//! happen: servos, sensors, the human's force, the clock.

use super::{Event, RunError, SimSettings, Sink, StepRow};
use crate::control::{
    ControlError, ControlEvent, ControlEvents, Controller, Mode, SteeringCommand, Supervisor,
    Verdict,
};
use crate::faults::{FaultKind, FaultSchedule};
use crate::operator::ForceOperator;
use crate::path::Path;
use crate::plant::physics::PhysicsPlant;
use crate::sensors::SensorModel;
use std::sync::atomic::{AtomicBool, Ordering};

/// Everything between the plant and the controller's law.
pub struct Machine<'a, const N: usize, const C: usize> {
    pub sensors: SensorModel<N, C>,
    /// Standard deviation of the human's force wavering, N.
    pub operator_noise: f64,
    pub faults: &'a FaultSchedule,
    pub supervisor: Supervisor<N, C>,
}

/// Runs `controller` on `plant`; `path` is the planned path the rows and metrics
/// measure the distance to.
#[allow(clippy::too_many_arguments)]
pub fn run_sampled<const N: usize, const C: usize>(
    controller: &mut dyn Controller<N, C>,
    path: &dyn Path<N>,
    plant: &mut dyn PhysicsPlant<N, C>,
    operator: &ForceOperator<N>,
    mut machine: Machine<'_, N, C>,
    settings: &SimSettings,
    sink: &mut dyn Sink<N, C>,
    stop: Option<&AtomicBool>,
) -> Result<(), RunError> {
    let dt = settings.dt;
    let steps = (settings.duration / dt).round() as u64;
    let mut travelled = 0.0;
    let hint = controller.reference().map(|r| r.sp);
    let mut closest = path.closest(&plant.sensors(0.0).config, hint);
    let mut skidding = [false; C];
    let mut wavering = crate::rng::SplitMix::stream(machine.sensors.seed(), 2);
    let mut fault_on = vec![false; machine.faults.faults.len()];
    sink.event(&Event::Start { time: 0.0 })?;
    for k in 0..=steps {
        let t = k as f64 * dt;
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Err(RunError::Interrupted { time: t });
        }
        // Faults where they happen.
        let mut skip = false;
        let mut spike = [0.0; 3];
        machine.sensors.fault = None;
        for i in 0..C {
            plant.set_servo_fault(i, None);
        }
        for (j, f) in machine.faults.faults.iter().enumerate() {
            let on = f.active(t);
            if on != fault_on[j] {
                let what = f.describe();
                sink.event(&if on {
                    Event::FaultInjected { time: t, what }
                } else {
                    Event::FaultEnded { time: t, what }
                })?;
                fault_on[j] = on;
            }
            if !on {
                continue;
            }
            match f.kind {
                FaultKind::Servo { cvt, fault } => plant.set_servo_fault(cvt, Some(fault)),
                FaultKind::Sensor(s) => machine.sensors.fault = Some(s),
                FaultKind::ForceSpike(v) => spike = v,
                FaultKind::SkipUpdate => skip = true,
            }
        }
        let truth = plant.sensors(t);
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
        let sensors = machine.sensors.read(&truth);
        let held = SteeringCommand::hold(&truth.steering);
        let mut output = None;
        let wanted = if skip {
            // A missed update: the servos keep the last command.
            SteeringCommand {
                rate: machine.supervisor.last_rate(),
                angle: truth.steering,
            }
        } else {
            // One forward transformation per step, for the supervisor and the controller.
            let fwd = controller.forward(&sensors);
            // Holding: frozen when the readings cannot be trusted, else steering the CVTs
            // into agreement about the current direction (no curvature).
            let hold =
                |machine: &Machine<'_, N, C>, controller: &dyn Controller<N, C>| match machine
                    .supervisor
                    .reason()
                {
                    Some(r) if r.may_align() => controller.align(&sensors, &fwd),
                    _ => held,
                };
            match machine.supervisor.check(&sensors, fwd.disagreement, dt) {
                Verdict::Hold(reason) => {
                    sink.event(&Event::Hold {
                        time: t,
                        reason: reason.to_string(),
                    })?;
                    hold(&machine, controller)
                }
                Verdict::Holding => hold(&machine, controller),
                v @ (Verdict::Follow | Verdict::Resume) => {
                    if v == Verdict::Resume {
                        controller.reacquire(&sensors, &fwd);
                        sink.event(&Event::Resume { time: t })?;
                    }
                    let mut events = ControlEvents::default();
                    let result = controller.update(&sensors, &fwd, dt, &mut events);
                    for e in events.iter() {
                        sink.event(&match *e {
                            ControlEvent::Reversal => Event::Reversal {
                                time: t,
                                s: travelled,
                            },
                            ControlEvent::CvtSingular => Event::CvtSingular {
                                time: t,
                                s: travelled,
                            },
                            ControlEvent::Switch { from, to, why } => Event::Switch {
                                time: t,
                                from: from.to_string(),
                                to: to.to_string(),
                                why: why.to_string(),
                            },
                        })?;
                    }
                    match result {
                        Ok(o) => {
                            output = Some(o);
                            o.command
                        }
                        Err(error) => {
                            let s = match error {
                                ControlError::Perpendicular { s, .. } => s,
                                _ => f64::NAN,
                            };
                            sink.event(&Event::Singularity {
                                time: t,
                                s,
                                message: error.to_string(),
                            })?;
                            return Err(RunError::Control { time: t, error });
                        }
                    }
                }
            }
        };
        let cmd = machine.supervisor.limit(&wanted);
        // Metrics and logs are of the plant's true state, not of what the sensors say.
        let (near, distance, planar_distance) = super::track_closest(path, &truth.config, closest);
        closest = near;
        let report = *plant.report();
        for i in 0..C {
            let now = report.skid[i] > 0.0;
            if now != skidding[i] {
                sink.event(&if now {
                    Event::Skid { time: t, cvt: i }
                } else {
                    Event::Grip { time: t, cvt: i }
                })?;
                skidding[i] = now;
            }
        }
        // The controller's reference, or (free mode) the closest point of the path.
        let reference = controller.reference();
        let (sp, dsp, reference) = match reference {
            Some(r) => (r.sp, r.dsp, r.point),
            None => (0.0, 0.0, path.eval(closest)),
        };
        // While holding (or skipping) the law did not run: report the plant's own
        // alignment with the path, which stays finite whatever the sensors say.
        let (s_dot, alignment) = match &output {
            Some(o) => (o.speed, o.alignment),
            None => (
                truth.velocity.norm(),
                plant.view(t).direction.dot(&reference.tangent),
            ),
        };
        if k % settings.log_every == 0 || k == steps {
            let mode = if machine.supervisor.holding() {
                Mode::Hold
            } else {
                controller.mode()
            };
            sink.row(&StepRow {
                step: k,
                time: t,
                s: travelled,
                sp,
                dsp,
                config: truth.config,
                reference: reference.point,
                error: truth.config - reference.point,
                distance,
                planar_distance,
                steering: truth.steering,
                steering_rate: cmd.rate,
                speed: s_dot,
                alignment,
                plant: report,
                mode: mode.code(),
                fixture: mode.fixture(),
                penetration: controller.penetration(&truth.config),
            })?;
        }
        if k == steps {
            break;
        }
        if output.is_some() {
            controller.advance(dt);
        }
        travelled += truth.velocity.norm() * dt;
        let mut wrench = operator.wrench(&plant.view(t));
        for (i, v) in wrench.iter_mut().enumerate() {
            if machine.operator_noise > 0.0 {
                *v += machine.operator_noise * wavering.normal();
            }
            if i < 3 {
                *v += spike[i];
            }
        }
        plant.step(&wrench, &cmd.rate, dt);
    }
    sink.event(&Event::End {
        time: steps as f64 * dt,
    })?;
    Ok(())
}
