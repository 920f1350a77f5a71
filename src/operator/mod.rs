//! The operator block: the simulated human. On the kinematic plant the human sets
//! the speed along the allowed direction; on the physics plant the human gives a
//! force: scripted, replayed, a spring pull, or a person who reacts ([`human`]).

/// A piecewise-linear function of time through `(t, value)` knots, constant
/// beyond the first and last knot.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    knots: Vec<(f64, f64)>,
}

#[derive(Debug, PartialEq)]
pub enum ProfileError {
    Empty,
    NotFinite(usize),
    Unsorted(usize),
}

impl Profile {
    pub fn new(knots: Vec<(f64, f64)>) -> Result<Self, ProfileError> {
        if knots.is_empty() {
            return Err(ProfileError::Empty);
        }
        for (i, &(t, v)) in knots.iter().enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(ProfileError::NotFinite(i));
            }
            if i > 0 && t <= knots[i - 1].0 {
                return Err(ProfileError::Unsorted(i));
            }
        }
        Ok(Profile { knots })
    }

    pub fn constant(v: f64) -> Self {
        Profile {
            knots: vec![(0.0, v)],
        }
    }

    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        let k = &self.knots;
        if t <= k[0].0 {
            return k[0].1;
        }
        let last = k[k.len() - 1];
        if t >= last.0 {
            return last.1;
        }
        let i = k.partition_point(|&(ti, _)| ti <= t);
        let (t0, v0) = k[i - 1];
        let (t1, v1) = k[i];
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }

    pub fn knots(&self) -> &[(f64, f64)] {
        &self.knots
    }

    /// Largest absolute value over the profile.
    pub fn max_abs(&self) -> f64 {
        self.knots.iter().map(|k| k.1.abs()).fold(0.0, f64::max)
    }
}

/// The kinematic operator: a signed speed along the allowed direction, m/s (task
/// units per second). Negative speeds roll the cobot backwards.
#[derive(Clone, Debug)]
pub struct SpeedOperator {
    pub profile: Profile,
}

impl SpeedOperator {
    #[inline]
    pub fn speed(&self, t: f64) -> f64 {
        self.profile.at(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_interpolates_and_holds() {
        let p = Profile::new(vec![(0.0, 0.5), (4.0, 2.5), (8.0, 0.5)]).unwrap();
        assert_eq!(p.at(-1.0), 0.5);
        assert!((p.at(2.0) - 1.5).abs() < 1e-15);
        assert!((p.at(6.0) - 1.5).abs() < 1e-15);
        assert_eq!(p.at(9.0), 0.5);
        assert_eq!(
            Profile::new(vec![(1.0, 0.0), (1.0, 1.0)]).unwrap_err(),
            ProfileError::Unsorted(1)
        );
    }
}

pub mod force;
pub mod human;
pub use force::{at_handle, ForceOperator, Frame, Hand, OperatorState, OperatorView};
pub use human::{Human, Intent, Target, Timing};
