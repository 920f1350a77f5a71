//! The supervisor: the controller's fault detection and its passive response.
//! It watches the readings for what a sound machine cannot produce (non-finite or
//! stale values, CVTs that disagree, a servo that does not follow its command),
//! and then holds the steering: still, where the readings of the motion cannot
//! be used, or brought into agreement on the motion (kept off the walls)
//! where they can; being passive, the cobot cannot push the person. It resumes once the readings have been
//! sound for a while, and it limits every change of the commanded steering rate to
//! what the servos can follow in one step, so switching never jumps.

use super::{Sensors, SteeringCommand};
use nalgebra::SVector;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reason {
    NonFinite,
    /// Only the handle force's reading is not a number: the motion's readings
    /// are sound.
    ForceNonFinite,
    Stale,
    /// The configuration reading jumped further than the sensed velocity allows.
    Jump(f64),
    Disagreement(f64),
    ServoNotFollowing(usize),
}

impl Reason {
    /// Whether the hold may still steer the CVTs back into agreement about the
    /// current direction of motion (the readings themselves are usable).
    pub fn may_align(&self) -> bool {
        matches!(
            self,
            Reason::Disagreement(_) | Reason::ServoNotFollowing(_) | Reason::ForceNonFinite
        )
    }
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reason::NonFinite => write!(f, "a sensed value is not finite"),
            Reason::ForceNonFinite => write!(f, "the sensed handle force is not finite"),
            Reason::Stale => write!(
                f,
                "the configuration reading is stale (unchanged while moving)"
            ),
            Reason::Jump(d) => write!(f, "the configuration reading jumped by {d:.3e} in one step"),
            Reason::Disagreement(d) => {
                write!(f, "the CVTs disagree on one allowed motion ({d:.2e})")
            }
            Reason::ServoNotFollowing(i) => write!(f, "servo {i} does not follow its command"),
        }
    }
}

#[derive(Clone, Debug)]
pub struct Supervisor<const N: usize, const C: usize> {
    /// Largest disagreement (smallest singular value of the constraint rows) accepted.
    pub disagreement_limit: f64,
    /// Largest drift, rad, between a servo's motion and its commands (leaky, 50 ms).
    pub follow_limit: f64,
    /// A one-step jump of the configuration reading beyond what the velocity
    /// explains, task units, that holds at once.
    pub jump_limit: f64,
    /// Sound steps needed before resuming.
    pub clear_steps: u32,
    /// Consecutive suspect steps needed before holding (non-finite values hold at
    /// once): a debounce, so that sensor noise alone does not stop the cobot.
    pub confirm_steps: u32,
    suspect: u32,
    /// Largest change of a commanded rate in one step, rad/s (servo acceleration x dt).
    pub max_rate_change: f64,
    /// Largest commanded rate, rad/s (the servos' rate limit): a servo asked for more
    /// would lag its command, which the follow check would take for a fault.
    pub max_rate: f64,
    holding: Option<Reason>,
    clean: u32,
    follow: SVector<f64, C>,
    /// A sound servo driven by the same commands: what each servo should have done.
    expected: [crate::actuators::Servo; C],
    prev: Option<Sensors<N, C>>,
    last_rate: SVector<f64, C>,
}

/// What the supervisor decided this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    Follow,
    /// Just started holding, for this reason.
    Hold(Reason),
    Holding,
    /// Sound again: the path follower should re-acquire the path.
    Resume,
}

impl<const N: usize, const C: usize> Supervisor<N, C> {
    /// A supervisor for servos of `servo`'s specification.
    pub fn new(servo: crate::actuators::ServoSpec, dt: f64) -> Self {
        let max_rate_change = servo.accel_limit * dt;
        Supervisor {
            expected: [crate::actuators::Servo::new(servo, 0.0); C],
            disagreement_limit: 2e-3,
            follow_limit: 0.02,
            jump_limit: 0.05,
            clear_steps: 100,
            confirm_steps: 20,
            suspect: 0,
            max_rate_change,
            max_rate: servo.rate_limit,
            holding: None,
            clean: 0,
            follow: SVector::zeros(),
            prev: None,
            last_rate: SVector::zeros(),
        }
    }

    pub fn holding(&self) -> bool {
        self.holding.is_some()
    }

    /// Why the steering is held, if it is: the fault of the last suspect
    /// reading (the hold's response follows it).
    pub fn reason(&self) -> Option<Reason> {
        self.holding
    }

    /// Looks at this step's readings; `disagreement` from the forward transformation.
    pub fn check(&mut self, s: &Sensors<N, C>, disagreement: f64, dt: f64) -> Verdict {
        let mut fault = None;
        let motion = s
            .config
            .iter()
            .chain(s.velocity.iter())
            .chain(s.steering.iter())
            .all(|v| v.is_finite());
        let finite = motion && s.force.iter().all(|v| v.is_finite());
        if !motion || !disagreement.is_finite() {
            fault = Some(Reason::NonFinite);
        } else if !finite {
            fault = Some(Reason::ForceNonFinite);
        } else if let Some(p) = &self.prev {
            // Time since the last reading the supervisor saw (updates may be skipped).
            let elapsed = (s.time - p.time).max(dt);
            let jump = (s.config - p.config - s.velocity * elapsed).norm();
            if p.config == s.config && s.velocity.norm() > 1e-6 {
                fault = Some(Reason::Stale);
            } else if jump > self.jump_limit {
                fault = Some(Reason::Jump(jump));
            }
            if fault.is_none() {
                for i in 0..C {
                    let moved = s.steering[i] - p.steering[i];
                    // Compared with a sound servo's response (its lag and acceleration
                    // limit), not with the command itself, so that a fast but healthy
                    // manoeuvre is not taken for a fault.
                    let e = &mut self.expected[i];
                    let before = e.angle;
                    e.step(self.last_rate[i], elapsed);
                    self.follow[i] = 0.98 * self.follow[i] + (moved - (e.angle - before));
                    if self.follow[i].abs() > self.follow_limit {
                        fault = Some(Reason::ServoNotFollowing(i));
                        break;
                    }
                }
            }
        }
        if fault.is_none() && disagreement > self.disagreement_limit {
            fault = Some(Reason::Disagreement(disagreement));
        }
        // The motion's readings are what the next step is checked against
        // (a handle force that is not a number leaves them sound).
        if motion {
            self.prev = Some(*s);
        }
        // Debounce everything but non-finite readings and jumps.
        let fault = match fault {
            Some(Reason::NonFinite | Reason::ForceNonFinite | Reason::Jump(_)) => fault,
            Some(r) => {
                self.suspect += 1;
                (self.suspect >= self.confirm_steps || self.holding.is_some()).then_some(r)
            }
            None => {
                self.suspect = 0;
                None
            }
        };
        match (fault, self.holding) {
            (Some(r), None) => {
                self.holding = Some(r);
                self.clean = 0;
                Verdict::Hold(r)
            }
            (Some(r), Some(_)) => {
                // The response follows what is wrong now: a hold begun on a
                // reading that was not a number goes on aligning the CVTs
                // (and keeping off the walls) once the readings are numbers
                // again but the CVTs still disagree.
                self.holding = Some(r);
                self.clean = 0;
                Verdict::Holding
            }
            (None, Some(_)) => {
                self.clean += 1;
                if self.clean >= self.clear_steps {
                    self.holding = None;
                    self.follow = SVector::zeros();
                    Verdict::Resume
                } else {
                    Verdict::Holding
                }
            }
            (None, None) => Verdict::Follow,
        }
    }

    /// The command actually sent: the wanted one (or a hold), its rate changes
    /// limited to what the servos can follow in one step and its rates to their limit.
    pub fn limit(&mut self, wanted: &SteeringCommand<C>) -> SteeringCommand<C> {
        let mut out = *wanted;
        for i in 0..C {
            let d = (wanted.rate[i] - self.last_rate[i])
                .clamp(-self.max_rate_change, self.max_rate_change);
            out.rate[i] = (self.last_rate[i] + d).clamp(-self.max_rate, self.max_rate);
        }
        self.last_rate = out.rate;
        out
    }

    /// [`Supervisor::limit`] as if `previous` had been the last command sent: a
    /// command that replaces one already limited this step (a user's) is limited
    /// from the same rate.
    pub fn limit_from(
        &mut self,
        previous: &SVector<f64, C>,
        wanted: &SteeringCommand<C>,
    ) -> SteeringCommand<C> {
        self.last_rate = *previous;
        self.limit(wanted)
    }

    /// Records a command sent without the supervisor's say (a skipped update keeps it).
    pub fn last_rate(&self) -> SVector<f64, C> {
        self.last_rate
    }
}
