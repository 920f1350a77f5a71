//! The machine between plant and controller: sensors (offsets, noise, delay), the
//! supervisor's limits, and the fault schedule.

use super::check::Check;
use super::schema::*;

pub(super) fn supervisor<const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
) -> crate::control::Supervisor<N, C> {
    let sv = &spec.controller.supervisor;
    let key = |k: &str| format!("controller.supervisor.{k}");
    c.positive(&key("disagreement_limit"), sv.disagreement_limit);
    c.positive(&key("follow_limit"), sv.follow_limit);
    c.positive(&key("jump_limit"), sv.jump_limit);
    for (k, v) in [
        ("confirm_time", sv.confirm_time),
        ("clear_time", sv.clear_time),
    ] {
        c.non_negative(&key(k), "a time in seconds", v);
    }
    let dt = spec.sim.dt.max(1e-12);
    let steps = |t: f64| {
        if t.is_finite() {
            (t / dt).round().clamp(0.0, 1e9) as u32
        } else {
            0
        }
    };
    let servo = spec.plant.servo.unwrap_or_default();
    let mut s = crate::control::Supervisor::new(servo, spec.sim.dt);
    s.disagreement_limit = sv.disagreement_limit;
    s.follow_limit = sv.follow_limit;
    s.jump_limit = sv.jump_limit;
    s.confirm_steps = steps(sv.confirm_time).max(1);
    s.clear_steps = steps(sv.clear_time).max(1);
    s
}

pub(super) fn fault_schedule(
    c: &mut Check,
    spec: &WorldFile,
    physics: bool,
    task: usize,
    cvts: usize,
) -> crate::faults::FaultSchedule {
    use crate::actuators::ServoFault;
    use crate::faults::{Fault, FaultKind};
    use crate::sensors::{Channel, SensorFault};
    let mut out = crate::faults::FaultSchedule::default();
    for (i, f) in spec.faults.iter().enumerate() {
        let key = |k: &str| format!("faults.{i}.{k}");
        if !physics && f.kind == FaultKindSpec::ForceSpike {
            c.err(
                &key("kind"),
                "a force spike needs the physics plant (the ideal plant moves at the person's speed, whatever the force)".into(),
            );
            continue;
        }
        let timing = c.finite(&key("start"), f.start) & c.positive(&key("duration"), f.duration);
        if f.start < 0.0 {
            c.err(&key("start"), format!("must be >= 0 (got {})", f.start));
        } else if f.start >= spec.sim.duration {
            c.err(
                &key("start"),
                format!(
                    "the fault would start at {} s, after the run ends (sim.duration = {} s)",
                    f.start, spec.sim.duration
                ),
            );
        }
        // A field of another kind of fault is a mistake, not something to ignore.
        let name = f.kind.name();
        for (field, given, applies) in [
            (
                "cvt",
                f.cvt.is_some(),
                matches!(f.kind, FaultKindSpec::ServoStuck | FaultKindSpec::ServoSlow),
            ),
            (
                "factor",
                f.factor.is_some(),
                f.kind == FaultKindSpec::ServoSlow,
            ),
            (
                "sensor",
                f.sensor.is_some(),
                matches!(
                    f.kind,
                    FaultKindSpec::SensorDropout
                        | FaultKindSpec::SensorNan
                        | FaultKindSpec::SensorSpike
                ),
            ),
            (
                "magnitude",
                f.magnitude.is_some(),
                f.kind == FaultKindSpec::SensorSpike,
            ),
            (
                "force",
                f.force.is_some(),
                f.kind == FaultKindSpec::ForceSpike,
            ),
        ] {
            if given && !applies {
                c.err(
                    &key(field),
                    format!("does not apply to a {name} fault; remove it"),
                );
            }
        }
        let cvt = f.cvt.unwrap_or(0);
        let channel = |c: &mut Check| match f.sensor {
            Some(ChannelSpec::Config) => Some(Channel::Config),
            Some(ChannelSpec::Steering) => Some(Channel::Steering),
            Some(ChannelSpec::Force) => Some(Channel::Force),
            None => {
                c.err(
                    &key("sensor"),
                    "a sensor fault names its sensor: \"config\", \"steering\" or \"force\"".into(),
                );
                None
            }
        };
        let kind = match f.kind {
            FaultKindSpec::ServoStuck | FaultKindSpec::ServoSlow => {
                if cvt >= cvts {
                    c.err(
                        &key("cvt"),
                        format!(
                            "this cobot has {cvts} CVT(s), numbered from 0 (got {})",
                            cvt
                        ),
                    );
                    continue;
                }
                let fault = if f.kind == FaultKindSpec::ServoStuck {
                    ServoFault::Stuck
                } else {
                    match f.factor {
                        Some(x) if x.is_finite() && x > 0.0 && x < 1.0 => ServoFault::Slow(x),
                        other => {
                            c.err(
                                &key("factor"),
                                format!(
                                    "servo_slow needs a factor between 0 and 1 (got {other:?})"
                                ),
                            );
                            continue;
                        }
                    }
                };
                FaultKind::Servo { cvt, fault }
            }
            FaultKindSpec::SensorDropout => match channel(c) {
                Some(ch) => FaultKind::Sensor(SensorFault::Dropout(ch)),
                None => continue,
            },
            FaultKindSpec::SensorNan => match channel(c) {
                Some(ch) => FaultKind::Sensor(SensorFault::NotANumber(ch)),
                None => continue,
            },
            FaultKindSpec::SensorSpike => match (channel(c), f.magnitude) {
                (Some(ch), Some(m)) if m.is_finite() => {
                    FaultKind::Sensor(SensorFault::Spike(ch, m))
                }
                (Some(_), other) => {
                    c.err(
                        &key("magnitude"),
                        format!("sensor_spike needs a finite magnitude (got {other:?})"),
                    );
                    continue;
                }
                (None, _) => continue,
            },
            FaultKindSpec::ForceSpike => match &f.force {
                Some(v)
                    if (2..=task.min(3)).contains(&v.len()) && v.iter().all(|x| x.is_finite()) =>
                {
                    FaultKind::ForceSpike([v[0], v[1], v.get(2).copied().unwrap_or(0.0)])
                }
                other => {
                    let form = if task == 2 {
                        "[fx, fy] (N; this cobot's task has no rotation, so no torque)"
                    } else {
                        "[fx, fy] or [fx, fy, tz] (N, N m)"
                    };
                    c.err(
                        &key("force"),
                        format!("force_spike needs force = {form} (got {other:?})"),
                    );
                    continue;
                }
            },
            FaultKindSpec::SkipUpdate => FaultKind::SkipUpdate,
        };
        if timing {
            out.faults.push(Fault {
                kind,
                start: f.start,
                duration: f.duration,
            });
        }
    }
    out
}

/// Offsets (the sensors' true calibration error and the controller's belief,
/// which defaults to the truth), noise and delay.
pub(super) fn sensor_spec<const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    physics: bool,
) -> crate::sensors::SensorSpec<C> {
    let mut s = crate::sensors::SensorSpec::<C>::ideal();
    match spec.cobot {
        CobotKind::Scooter => {
            if let Some(ws) = &spec.plant.wheels {
                for (i, w) in ws.iter().enumerate().take(C) {
                    c.finite(
                        &format!("plant.wheels.{i}.steering_offset"),
                        w.steering_offset,
                    );
                    s.steering_offset[i] = w.steering_offset;
                }
            }
            s.model_offset = s.steering_offset;
            if let Some(ws) = &spec.model.wheels {
                for (i, w) in ws.iter().enumerate().take(C) {
                    if let Some(o) = w.steering_offset {
                        c.finite(&format!("model.wheels.{i}.steering_offset"), o);
                        s.model_offset[i] = o;
                    }
                }
            }
        }
        CobotKind::Jib => {
            let o = spec.plant.cvt_offset.unwrap_or(0.0);
            c.finite("plant.cvt_offset", o);
            s.steering_offset[0] = o;
            s.model_offset[0] = spec.model.cvt_offset.unwrap_or(o);
            c.finite("model.cvt_offset", s.model_offset[0]);
        }
        CobotKind::Unicycle | CobotKind::Serial => {}
    }
    let n = &spec.noise;
    for (key, v) in [
        ("noise.config", n.config),
        ("noise.steering", n.steering),
        ("noise.force", n.force),
        ("noise.operator", n.operator),
    ] {
        let forced = matches!(key, "noise.force" | "noise.operator");
        if c.non_negative(key, "a standard deviation", v) && v > 0.0 && forced && !physics {
            c.err(key, "force noise needs the physics plant (the ideal plant is moved at the person's speed and has no force to sense)".into());
        }
    }
    s.config_noise = n.config.max(0.0);
    s.steering_noise = n.steering.max(0.0);
    s.force_noise = n.force.max(0.0);
    s.delay = spec.sim.delay.get() as usize;
    s.seed = spec.sim.seed;
    s
}
