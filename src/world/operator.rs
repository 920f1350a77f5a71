//! The operator section: the person's speed profile (kinematic plant) or force
//! (physics plant).

use super::check::Check;
use super::schema::{FrameSpec, HumanSpec, Interpolation, OperatorSpec, WorldFile};
use crate::operator::{
    ForceOperator, Frame, Human, Profile, ProfileError, SpeedOperator, Target, Timing,
};

/// The fastest a person pushes a cobot, task units per second: far above any
/// bundled world (0.5 to 2.5), far below speeds at which the loop's step makes no
/// sense.
const MAX_SPEED: f64 = 100.0;

/// The speed operator of the kinematic plant (`None` for a force operator, with
/// the problem reported).
pub(super) fn speed_operator(c: &mut Check, spec: &OperatorSpec) -> Option<SpeedOperator> {
    let op = speed_operator_unchecked(c, spec)?;
    let fastest = op.profile.max_abs();
    if fastest > MAX_SPEED {
        let key = if op.profile.knots().len() == 1 {
            "operator.speed"
        } else {
            "operator.profile"
        };
        c.err(
            key,
            format!("a speed of {fastest:e} is faster than a person pushes (at most {MAX_SPEED} task units per second)"),
        );
        return None;
    }
    Some(op)
}

fn speed_operator_unchecked(c: &mut Check, spec: &OperatorSpec) -> Option<SpeedOperator> {
    match spec {
        OperatorSpec::Speed { speed, profile, .. } => {
            match (speed, profile) {
                (Some(v), None) => c.finite("operator.speed", *v).then(|| SpeedOperator {
                    profile: Profile::constant(*v),
                }),
                (None, Some(p)) => match Profile::new(p.iter().map(|k| (k[0], k[1])).collect()) {
                    Ok(profile) => Some(SpeedOperator { profile }),
                    Err(ProfileError::Empty) => {
                        c.err("operator.profile", "the speed profile has no knots".into());
                        None
                    }
                    Err(ProfileError::NotFinite(i)) => {
                        c.err(
                            &format!("operator.profile.{i}"),
                            "must be finite numbers [t, speed]".into(),
                        );
                        None
                    }
                    Err(ProfileError::Unsorted(i)) => {
                        c.err(
                            &format!("operator.profile.{i}"),
                            format!(
                                "knot times must increase (knot {i} is not after knot {})",
                                i - 1
                            ),
                        );
                        None
                    }
                },
                (Some(_), Some(_)) => {
                    c.err(
                        "operator.speed",
                        "give either speed or profile, not both".into(),
                    );
                    None
                }
                (None, None) => {
                    c.err("operator", "the speed operator needs `speed` (constant) or `profile` ([[t, speed], ...])".into());
                    None
                }
            }
        }
        _ => {
            c.err("operator.kind", "the kinematic plant is driven by a speed operator; force operators (script, replay, goal, human) need the physics plant".into());
            None
        }
    }
}

/// The force operator of the physics plant; a replayed log is read relative to `base`.
pub(super) fn force_operator<const N: usize>(
    c: &mut Check,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
) -> Option<ForceOperator<N>> {
    let keys_from = |c: &mut Check, keys: &[Vec<f64>]| -> Option<Vec<(f64, [f64; 3])>> {
        let mut out: Vec<(f64, [f64; 3])> = Vec::with_capacity(keys.len());
        for (i, k) in keys.iter().enumerate() {
            let key = format!("operator.keys.{i}");
            if k.len() < 3 || k.len() > 4 {
                c.err(
                    &key,
                    format!(
                        "a key is [t, fx, fy] or [t, fx, fy, tz] (got {} numbers)",
                        k.len()
                    ),
                );
                return None;
            }
            if k.iter().any(|v| !v.is_finite()) {
                c.err(&key, "must be finite numbers".into());
                return None;
            }
            if let Some(last) = out.last() {
                if k[0] <= last.0 {
                    c.err(
                        &key,
                        format!("key times must increase ({} is not after {})", k[0], last.0),
                    );
                    return None;
                }
            }
            out.push((k[0], [k[1], k[2], k.get(3).copied().unwrap_or(0.0)]));
        }
        if out.is_empty() {
            c.err("operator.keys", "the script has no keys".into());
            return None;
        }
        Some(out)
    };
    match &spec.operator {
        OperatorSpec::Speed { gain, .. } => {
            let op = speed_operator(c, &spec.operator)?;
            let gain = gain.unwrap_or(200.0);
            c.positive("operator.gain", gain)
                .then_some(ForceOperator::Speed {
                    profile: op.profile,
                    gain,
                })
        }
        OperatorSpec::Script {
            keys,
            frame,
            interpolation,
        } => {
            let keys = keys_from(c, keys)?;
            Some(ForceOperator::Script {
                keys,
                frame: if *frame == FrameSpec::Body {
                    Frame::Body
                } else {
                    Frame::World
                },
                hold: *interpolation == Interpolation::Step,
            })
        }
        OperatorSpec::Replay { file } => {
            let shown = base
                .map(|b| b.join(file).display().to_string())
                .unwrap_or_else(|| file.clone());
            let text = match super::bundled::read(base, file) {
                Ok(t) => t,
                Err(e) => {
                    c.err(
                        "operator.file",
                        format!("cannot read the force log {shown}: {e}"),
                    );
                    return None;
                }
            };
            match crate::operator::force::read_force_log(&text) {
                Ok(keys) => Some(ForceOperator::Script {
                    keys,
                    frame: Frame::World,
                    hold: false,
                }),
                Err(e) => {
                    c.err("operator.file", format!("{shown}: {e}"));
                    None
                }
            }
        }
        OperatorSpec::Goal {
            goal,
            stiffness,
            damping,
        } => {
            let ok = c.finite("operator.goal.0", goal[0])
                & c.finite("operator.goal.1", goal[1])
                & c.positive("operator.stiffness", *stiffness);
            if !c.non_negative("operator.damping", "damping", *damping) {
                return None;
            }
            ok.then_some(ForceOperator::Goal {
                goal: *goal,
                stiffness: *stiffness,
                damping: *damping,
            })
        }
        // Every task of three or more coordinates ends in its heading.
        OperatorSpec::Human(h) => human(c, h, N >= 3).map(|h| ForceOperator::Human(Box::new(h))),
    }
}

/// The person who reacts, every field checked by key.
fn human(c: &mut Check, h: &HumanSpec, turns: bool) -> Option<Human> {
    let mut ok = c.positive("operator.stiffness", h.stiffness)
        & c.positive("operator.max_force", h.max_force)
        & c.positive("operator.reach_tolerance", h.reach_tolerance);
    for (key, what, v) in [
        (
            "operator.stiffness_growth",
            "stiffness growth",
            h.stiffness_growth,
        ),
        ("operator.damping", "damping", h.damping),
        (
            "operator.heading_stiffness",
            "heading stiffness",
            h.heading_stiffness,
        ),
        (
            "operator.heading_damping",
            "heading damping",
            h.heading_damping,
        ),
        ("operator.hand_mass", "hand mass", h.hand_mass),
        ("operator.delay", "delay", h.delay),
    ] {
        ok &= c.non_negative(key, what, v);
    }
    if ok && h.delay > MAX_DELAY {
        c.err(
            "operator.delay",
            format!(
                "a reaction delay of {} s is longer than a person's (at most {MAX_DELAY} s)",
                h.delay
            ),
        );
        ok = false;
    }
    if h.targets.is_empty() {
        c.err(
            "operator.targets",
            "the person needs at least one target ([[operator.targets]] with `to`)".into(),
        );
        return None;
    }
    let mut targets = Vec::with_capacity(h.targets.len());
    let mut previous = None;
    for (i, t) in h.targets.iter().enumerate() {
        let key = |k: &str| format!("operator.targets.{i}.{k}");
        if !(t.to.len() == 2 || t.to.len() == 3) || t.to.iter().any(|v| !v.is_finite()) {
            c.err(
                &key("to"),
                format!(
                    "a target is [x, y] or [x, y, heading] in finite numbers (got {:?})",
                    t.to
                ),
            );
            ok = false;
            continue;
        }
        if t.to.len() == 3 && !turns {
            c.err(
                &key("to"),
                format!(
                    "a target is [x, y] here: this cobot's task has no heading to aim (got {:?})",
                    t.to
                ),
            );
            ok = false;
            continue;
        }
        let timing = match (t.duration, t.speed) {
            (Some(d), None) => {
                if !c.positive(&key("duration"), d) {
                    ok = false;
                    continue;
                }
                Timing::Duration(d)
            }
            (None, Some(v)) => {
                if !c.positive(&key("speed"), v) {
                    ok = false;
                    continue;
                }
                if v > MAX_SPEED {
                    c.err(&key("speed"), format!("a peak speed of {v} m/s is faster than a person moves a handle (at most {MAX_SPEED})"));
                    ok = false;
                    continue;
                }
                Timing::PeakSpeed(v)
            }
            (Some(_), Some(_)) => {
                c.err(
                    &key("speed"),
                    "give either duration or speed, not both".into(),
                );
                ok = false;
                continue;
            }
            (None, None) => {
                c.err(
                    &format!("operator.targets.{i}"),
                    "a target needs `duration` (s) or a peak `speed` (m/s)".into(),
                );
                ok = false;
                continue;
            }
        };
        if !c.finite(&key("after"), t.after) {
            ok = false;
            continue;
        }
        // An overlap reaches back at most to the start of the previous reach.
        if let (Some(Timing::Duration(d)), true) = (previous, t.after < 0.0) {
            if -t.after > d {
                c.err(
                    &key("after"),
                    format!(
                        "an overlap of {} s is longer than the previous reach ({d} s)",
                        -t.after
                    ),
                );
                ok = false;
            }
        }
        if i == 0 && t.after < 0.0 {
            c.err(
                &key("after"),
                "the first reach cannot start before t = 0".into(),
            );
            ok = false;
        }
        previous = Some(timing);
        targets.push(Target {
            to: [t.to[0], t.to[1]],
            heading: t.to.get(2).copied(),
            timing,
            after: t.after,
        });
    }
    ok.then_some(Human {
        targets,
        stiffness: h.stiffness,
        stiffness_growth: h.stiffness_growth,
        damping: h.damping,
        heading_stiffness: h.heading_stiffness,
        heading_damping: h.heading_damping,
        hand_mass: h.hand_mass,
        max_force: h.max_force,
        delay: h.delay,
        reach_tolerance: h.reach_tolerance,
    })
}

/// The longest reaction delay a world may give, s: voluntary corrections come
/// within about 0.2 s; a second is far past any person.
const MAX_DELAY: f64 = 1.0;
