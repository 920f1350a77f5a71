//! The simulated person who reacts (docs/theory.md section 12): the hand holds the handle
//! through the arm's impedance, pulling it toward an intended hand trajectory.
//!
//! - The intent is a chain of minimum-jerk reaches (Flash and Hogan, 1985), each
//!   `x0 + (xf - x0)(10 tau^3 - 15 tau^4 + 6 tau^5)`. A reach that starts before
//!   the previous one ends is superposed on it (Flash and Henis, 1991): the hand
//!   passes by the via point without stopping, and still ends on the last target.
//! - The arm's impedance, `F = K (x_d - x) + B (x_d' - x')`, with the stiffness
//!   growing with the force, `K = K0 + alpha |F|` (Tee, Burdet et al., 2004; the
//!   fixed point is solved exactly), the force capped at what the person gives, and
//!   the hand's mass moving with the handle. A reaction delay `tau_r` makes the
//!   person act on the handle's state `tau_r` ago.
//!
//! The law is pure ([`Human::wrench`]); what it remembers (the intent resolved
//! from where the handle started, the delay line, the last velocity) is a
//! [`HumanState`] passed in, as the path follower's state is.

use crate::math::wrap_pi as wrap_angle;

/// When a reach ends: after a duration, or at a peak speed (a minimum-jerk reach
/// of length `d` peaks at `1.875 d / D`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Timing {
    Duration(f64),
    PeakSpeed(f64),
}

/// One target of the intent: where the hand goes, how fast, and when it sets off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// The handle point, m, and optionally the heading, rad (Scooter); without one
    /// the heading held is the previous one.
    pub to: [f64; 2],
    pub heading: Option<f64>,
    pub timing: Timing,
    /// Seconds from the end of the previous reach (from t = 0 for the first) to the
    /// start of this one; negative overlaps them.
    pub after: f64,
}

/// The person: intent and arm.
#[derive(Clone, Debug, PartialEq)]
pub struct Human {
    pub targets: Vec<Target>,
    /// Arm stiffness at no force, N/m, and its growth with the force, 1/m.
    pub stiffness: f64,
    pub stiffness_growth: f64,
    /// Arm damping, N s/m.
    pub damping: f64,
    /// The grip's resistance to turning the handle, N m/rad and N m s/rad.
    pub heading_stiffness: f64,
    pub heading_damping: f64,
    /// The hand's (and forearm's) mass moving with the handle, kg.
    pub hand_mass: f64,
    /// The largest force the person gives, N.
    pub max_force: f64,
    /// Reaction delay, s.
    pub delay: f64,
    /// How close the handle must come to a target to have reached it, m.
    pub reach_tolerance: f64,
}

/// A resolved reach: start time, duration, and the displacement it adds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    pub start: f64,
    pub duration: f64,
    pub delta: [f64; 3],
    /// The target it ends on (x, y, heading).
    pub to: [f64; 3],
}

/// The intended hand trajectory: superposed minimum-jerk reaches from `origin`.
#[derive(Clone, Debug, PartialEq)]
pub struct Intent {
    pub origin: [f64; 3],
    pub reaches: Vec<Reach>,
}

/// The minimum-jerk shape `s(tau)` and its first two derivatives in `tau`.
#[inline]
pub fn min_jerk(tau: f64) -> (f64, f64, f64) {
    if tau <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if tau >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    let t2 = tau * tau;
    let t3 = t2 * tau;
    (
        t3 * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - tau) * (1.0 - tau),
        60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
    )
}

impl Intent {
    /// Resolves the targets from where the handle starts (`origin`: x, y, heading).
    pub fn new(origin: [f64; 3], targets: &[Target]) -> Intent {
        let mut reaches = Vec::with_capacity(targets.len());
        let (mut from, mut end) = (origin, 0.0);
        for t in targets {
            let to = [t.to[0], t.to[1], t.heading.unwrap_or(from[2])];
            let delta = [
                to[0] - from[0],
                to[1] - from[1],
                wrap_angle(to[2] - from[2]),
            ];
            let length = (delta[0] * delta[0] + delta[1] * delta[1]).sqrt();
            let duration = match t.timing {
                Timing::Duration(d) => d,
                // A reach of no length at a speed is a pause of no time.
                Timing::PeakSpeed(v) => (1.875 * length / v).max(1e-9),
            };
            let start = (end + t.after).max(0.0);
            reaches.push(Reach {
                start,
                duration,
                delta,
                to: [to[0], to[1], from[2] + delta[2]],
            });
            from = [to[0], to[1], from[2] + delta[2]];
            end = start + duration;
        }
        Intent { origin, reaches }
    }

    /// The intended pose and velocity at `t`.
    #[inline]
    pub fn at(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let (mut x, mut v) = (self.origin, [0.0; 3]);
        for r in &self.reaches {
            if t <= r.start {
                break;
            }
            let (s, ds, _) = min_jerk((t - r.start) / r.duration);
            for i in 0..3 {
                x[i] += r.delta[i] * s;
                v[i] += r.delta[i] * ds / r.duration;
            }
        }
        (x, v)
    }

    /// When the last reach ends, s.
    pub fn end(&self) -> f64 {
        self.reaches
            .iter()
            .map(|r| r.start + r.duration)
            .fold(0.0, f64::max)
    }

    /// The intended hand path in the plane, sampled every `step` seconds to the end
    /// of the last reach (repeated points dropped).
    pub fn trace(&self, step: f64) -> Vec<[f64; 2]> {
        let n = (self.end() / step).ceil() as usize;
        let mut out: Vec<[f64; 2]> = Vec::with_capacity(n + 2);
        for k in 0..=n + 1 {
            let (x, _) = self.at((k as f64 * step).min(self.end()));
            let p = [x[0], x[1]];
            if out
                .last()
                .is_none_or(|q| (q[0] - p[0]).hypot(q[1] - p[1]) > 1e-9)
            {
                out.push(p);
            }
        }
        out
    }
}

/// What the person remembers between steps.
#[derive(Clone, Debug)]
pub struct HumanState {
    pub intent: Intent,
    /// The intended path as a polyline, and the segment nearest the handle last step.
    trace: Vec<[f64; 2]>,
    hint: usize,
    /// The delay line: the handle's (x, y, heading, vx, vy, heading rate) at each of
    /// the last `delay_steps + 1` steps, oldest at `head`.
    history: Vec<[f64; 6]>,
    head: usize,
    /// The handle's velocity at the last step, for the hand's inertia.
    last_velocity: Option<[f64; 2]>,
    /// Which targets the handle has come within the tolerance of, how many, and
    /// whether the last one is among them (the task done).
    touched: Vec<bool>,
    pub reached: usize,
    pub arrived: bool,
}

/// What the person feels of the handle: where it is and how it moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handle {
    pub point: [f64; 2],
    pub velocity: [f64; 2],
    /// Heading (rad) and its rate (rad/s); 0 for a handle that does not turn.
    pub heading: f64,
    pub turn: f64,
}

/// One step of the person: the force and torque at the handle, and what the rows
/// show of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pull {
    pub force: [f64; 2],
    pub torque: f64,
    pub intent: [f64; 2],
    /// Distance from the handle to the intended path, m.
    pub path_error: f64,
}

/// How often the intended path is sampled for the path error, s of intent.
const TRACE_STEP: f64 = 0.01;
/// How many trace segments either side of the last nearest one are searched.
const TRACE_WINDOW: usize = 100;

impl Human {
    /// The state at the start: the intent from where the handle is (`handle`,
    /// `heading`), the delay line full of the resting start.
    pub fn start(&self, handle: [f64; 2], heading: f64, dt: f64) -> HumanState {
        let intent = Intent::new([handle[0], handle[1], heading], &self.targets);
        let trace = intent.trace(TRACE_STEP);
        let steps = (self.delay / dt).round() as usize;
        HumanState {
            intent,
            trace,
            hint: 0,
            history: vec![[handle[0], handle[1], heading, 0.0, 0.0, 0.0]; steps + 1],
            head: 0,
            last_velocity: None,
            touched: vec![false; self.targets.len()],
            reached: 0,
            arrived: false,
        }
    }

    /// The person's pull at `t` on the handle `at`, over the coming `period`.
    pub fn pull(&self, s: &mut HumanState, t: f64, at: &Handle, period: f64) -> Pull {
        let Handle {
            point,
            velocity,
            heading,
            turn,
        } = *at;
        // The delay line: write now, read the oldest (the state `delay` ago).
        let n = s.history.len();
        s.history[s.head] = [point[0], point[1], heading, velocity[0], velocity[1], turn];
        s.head = (s.head + 1) % n;
        let seen = s.history[s.head % n];
        let (xd, vd) = s.intent.at(t);
        let e = [xd[0] - seen[0], xd[1] - seen[1]];
        let g = [
            self.stiffness * e[0] + self.damping * (vd[0] - seen[3]),
            self.stiffness * e[1] + self.damping * (vd[1] - seen[4]),
        ];
        let mut f = stiffening(g, e, self.stiffness_growth, self.max_force);
        // The hand's mass rides with the handle: its inertia is the person's to
        // carry (the last period's acceleration; the lag is dissipative).
        if let Some(last) = s.last_velocity {
            for i in 0..2 {
                f[i] -= self.hand_mass * (velocity[i] - last[i]) / period;
            }
        }
        s.last_velocity = Some(velocity);
        let norm = f[0].hypot(f[1]);
        if norm > self.max_force {
            f = [f[0] * self.max_force / norm, f[1] * self.max_force / norm];
        }
        let torque = self.heading_stiffness * wrap_angle(xd[2] - seen[2])
            + self.heading_damping * (vd[2] - seen[5]);
        // A via point the reaches blend past may never be touched; the last target
        // ends the task.
        let last = s.touched.len() - 1;
        for (i, r) in s.intent.reaches.iter().enumerate() {
            if !s.touched[i]
                && (r.to[0] - point[0]).hypot(r.to[1] - point[1]) <= self.reach_tolerance
            {
                s.touched[i] = true;
                s.reached += 1;
                s.arrived |= i == last;
            }
        }
        Pull {
            force: f,
            torque,
            intent: [xd[0], xd[1]],
            path_error: s.path_error(point),
        }
    }
}

impl HumanState {
    /// Distance from `p` to the intended path, searched near the last nearest segment.
    fn path_error(&mut self, p: [f64; 2]) -> f64 {
        let tr = &self.trace;
        if tr.len() < 2 {
            return (p[0] - tr[0][0]).hypot(p[1] - tr[0][1]);
        }
        let lo = self.hint.saturating_sub(TRACE_WINDOW);
        let hi = (self.hint + TRACE_WINDOW).min(tr.len() - 1);
        let (mut best, mut at) = (f64::INFINITY, self.hint);
        for i in lo..hi {
            let d = segment_distance(p, tr[i], tr[i + 1]);
            if d < best {
                (best, at) = (d, i);
            }
        }
        self.hint = at;
        best
    }
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let w = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - w * dx).hypot(p[1] - a[1] - w * dy)
}

/// The force `F = g + alpha |F| e` of an arm whose stiffness grows with its force
/// (`g = K0 e + B e'`): `|F|` is the positive root of
/// `(1 - alpha^2 |e|^2) f^2 - 2 alpha (g . e) f - |g|^2 = 0`. Past `alpha |e| = 1`
/// the stiffness has no bound: the person gives all they can, `max_force`.
pub fn stiffening(g: [f64; 2], e: [f64; 2], alpha: f64, max_force: f64) -> [f64; 2] {
    if alpha == 0.0 {
        return g;
    }
    let ge = g[0] * e[0] + g[1] * e[1];
    let gg = g[0] * g[0] + g[1] * g[1];
    let a = 1.0 - alpha * alpha * (e[0] * e[0] + e[1] * e[1]);
    let f = if a > 0.0 {
        (alpha * ge + (alpha * alpha * ge * ge + a * gg).sqrt()) / a
    } else {
        f64::INFINITY
    };
    if f.is_finite() {
        return [g[0] + alpha * f * e[0], g[1] + alpha * f * e[1]];
    }
    // The direction the runaway stiffness pulls: along the error.
    let d = [g[0] + e[0] * max_force, g[1] + e[1] * max_force];
    let n = d[0].hypot(d[1]).max(f64::MIN_POSITIVE);
    [d[0] * max_force / n, d[1] * max_force / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reach(to: [f64; 2], d: f64, after: f64) -> Target {
        Target {
            to,
            heading: None,
            timing: Timing::Duration(d),
            after,
        }
    }

    #[test]
    fn min_jerk_peaks_at_1_875_and_its_derivatives_are_the_finite_differences() {
        let i = Intent::new([0.0; 3], &[reach([0.8, 0.0], 2.0, 0.0)]);
        let (_, v) = i.at(1.0);
        assert!((v[0] - 1.875 * 0.8 / 2.0).abs() < 1e-14, "{}", v[0]);
        let mut compared = 0;
        for k in 1..200 {
            let tau = k as f64 / 200.0;
            let h = 1e-6;
            let (s0, ds, dds) = min_jerk(tau);
            let (sp, dsp, _) = min_jerk(tau + h);
            let (sm, dsm, _) = min_jerk(tau - h);
            assert!((ds - (sp - sm) / (2.0 * h)).abs() < 1e-8, "tau {tau}");
            assert!((dds - (dsp - dsm) / (2.0 * h)).abs() < 1e-7, "tau {tau}");
            assert!((0.0..=1.0).contains(&s0));
            compared += 1;
        }
        assert_eq!(compared, 199);
        // The ends: at rest on the target, no step in the acceleration.
        assert_eq!(min_jerk(1.0), (1.0, 0.0, 0.0));
        assert!(min_jerk(1e-9).2.abs() < 1e-6);
    }

    #[test]
    fn overlapped_reaches_pass_by_the_via_point_and_end_on_the_target() {
        let targets = [reach([1.0, 0.0], 1.0, 0.5), reach([1.0, 1.0], 1.0, -0.4)];
        let i = Intent::new([0.0, 0.0, 0.3], &targets);
        assert_eq!(i.reaches[0].start, 0.5);
        assert!((i.reaches[1].start - 1.1).abs() < 1e-15);
        assert!((i.end() - 2.1).abs() < 1e-15);
        let (x, v) = i.at(2.1);
        assert_eq!((x[0], x[1], x[2]), (1.0, 1.0, 0.3));
        assert_eq!(v, [0.0; 3]);
        // Never at rest between them.
        let slowest = (120..=200)
            .map(|k| {
                let (_, v) = i.at(k as f64 / 100.0);
                v[0].hypot(v[1])
            })
            .fold(f64::INFINITY, f64::min);
        assert!(slowest > 0.1, "{slowest}");
        // The via point is missed: the trace passes inside the corner.
        let closest = i
            .trace(0.001)
            .iter()
            .map(|p| (p[0] - 1.0).hypot(p[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(closest > 0.01 && closest < 0.2, "{closest}");
    }

    #[test]
    fn a_peak_speed_sets_the_duration() {
        let t = Target {
            to: [3.0, 4.0],
            heading: Some(1.0),
            timing: Timing::PeakSpeed(0.5),
            after: 0.0,
        };
        let i = Intent::new([0.0; 3], &[t]);
        assert!((i.reaches[0].duration - 1.875 * 5.0 / 0.5).abs() < 1e-12);
        let (_, v) = i.at(i.reaches[0].duration / 2.0);
        assert!((v[0].hypot(v[1]) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_stiffening_force_is_the_fixed_point() {
        let mut compared = 0;
        for (g, e, alpha) in [
            ([10.0, -3.0], [0.02, 0.01], 5.0),
            ([-40.0, 12.0], [-0.1, 0.05], 3.0),
            ([1.0, 0.0], [-0.01, 0.0], 20.0),
        ] {
            let f = stiffening(g, e, alpha, 1e9);
            let n = f[0].hypot(f[1]);
            let back = [g[0] + alpha * n * e[0], g[1] + alpha * n * e[1]];
            assert!((back[0] - f[0]).abs() < 1e-12 && (back[1] - f[1]).abs() < 1e-12);
            compared += 1;
        }
        assert_eq!(compared, 3);
        // Past alpha |e| = 1 the person gives all they can.
        let f = stiffening([10.0, 0.0], [0.5, 0.0], 4.0, 150.0);
        assert!((f[0] - 150.0).abs() < 1e-9 && f[1].abs() < 1e-12);
    }

    #[test]
    fn the_delay_line_shows_the_handle_as_it_was() {
        let h = Human {
            targets: vec![reach([0.0, 0.0], 1.0, 0.0)],
            stiffness: 100.0,
            stiffness_growth: 0.0,
            damping: 0.0,
            heading_stiffness: 0.0,
            heading_damping: 0.0,
            hand_mass: 0.0,
            max_force: 1e9,
            delay: 0.003,
            reach_tolerance: 0.01,
        };
        let mut s = h.start([0.0, 0.0], 0.0, 0.001);
        let mut forces = Vec::new();
        for k in 0..6 {
            let x = 0.01 * k as f64;
            let at = Handle {
                point: [x, 0.0],
                velocity: [0.0; 2],
                heading: 0.0,
                turn: 0.0,
            };
            forces.push(h.pull(&mut s, 0.0, &at, 0.001).force[0]);
        }
        // The pull toward the origin answers the position three steps before.
        let want = [0.0, 0.0, 0.0, 0.0, -1.0, -2.0];
        for (f, w) in forces.iter().zip(want) {
            assert!((f - w).abs() < 1e-12, "{forces:?}");
        }
    }
}
