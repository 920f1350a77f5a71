//! The path-following controller of docs/theory.md section 6 (paper section III):
//! feedback linearisation with dynamic extension on the reference pathlength.

use super::{ControlError, Direction, Gains, Sensors, SteeringCommand};
use crate::cobot::{Architecture, Forward, Kinematics};
use crate::math::wrap_half_pi;
use crate::path::{Path, PathPoint};
use nalgebra::{SMatrix, SVector};
use std::sync::Arc;

/// The follower's state. `sp` and `dsp` are the dynamic extension (the reference
/// point and its rate per unit pathlength `s_p'`); `tc` is the commanded tangent
/// the heading loop steers to; `heading` remembers the last direction of motion so
/// that the sign of `T` stays continuous and a reversal is noticed.
#[derive(Clone, Copy, Debug)]
pub struct FollowerState<const N: usize> {
    pub sp: f64,
    pub dsp: f64,
    pub tc: SVector<f64, N>,
    pub heading: SVector<f64, N>,
    /// The last law's `T . T_p`: its sign changes only through a reversal, so a
    /// change between two steps is a crossing of the singularity `T . T_p = 0`.
    pub alignment: f64,
}

impl<const N: usize> FollowerState<N> {
    /// Refuses an alignment whose sign differs from the last one's: between the two
    /// steps the direction of motion passed perpendicular to the path, where the
    /// law is singular, however large `|T . T_p|` is on either side.
    #[inline]
    pub fn cross_check(&mut self, alignment: f64) -> Result<(), ControlError> {
        if self.alignment * alignment < 0.0 {
            return Err(ControlError::Crossed {
                from: self.alignment,
                to: alignment,
                s: self.sp,
            });
        }
        self.alignment = alignment;
        Ok(())
    }

    /// Derivative of the continuous part per unit pathlength, given the law's output.
    #[inline]
    pub fn rate_per_length(&self, law: &LawOutput<N>) -> (f64, f64, SVector<f64, N>) {
        // T_c' = kN, projected so that T_c stays a unit vector.
        let kn_c = law.kn - self.tc * self.tc.dot(&law.kn);
        (self.dsp, law.spp, kn_c)
    }

    /// The dynamic extension over a pathlength step `ds` travelled under `law`,
    /// exact for constant `s_p''`.
    #[inline]
    pub fn advance(&mut self, law: &LawOutput<N>, ds: f64) {
        let (dsp, spp, dtc) = self.rate_per_length(law);
        self.sp += dsp * ds + 0.5 * spp * ds * ds;
        self.dsp += spp * ds;
        self.tc = (self.tc + dtc * ds).normalize();
    }
}

/// One evaluation of the control law (39).
#[derive(Clone, Copy, Debug)]
pub struct LawOutput<const N: usize> {
    /// Direction of motion `T` the law used (from the forward transformation).
    pub tangent: SVector<f64, N>,
    pub reference: PathPoint<N>,
    /// `dR = R - R_p(s_p)`.
    pub error: SVector<f64, N>,
    /// `dR' = T - s_p' T_p`.
    pub error_rate: SVector<f64, N>,
    /// Commanded curvature `kN = (I - T T^T) U` (37).
    pub kn: SVector<f64, N>,
    /// `s_p'' = T^T U` (36).
    pub spp: f64,
    /// `T . T_p`; `det M = -T . T_p`.
    pub alignment: f64,
    /// Wheels' disagreement: the forward transformation's smallest singular value.
    pub disagreement: f64,
}

#[derive(Clone, Debug)]
pub struct PathFollower<A, const N: usize, const C: usize> {
    /// The controller's (nominal) model of the cobot.
    pub model: A,
    pub path: Arc<dyn Path<N>>,
    pub gains: Gains<N>,
    /// Heading loop gain, 1/s: steers each CVT toward the heading of `J_i T_c`.
    pub heading_gain: f64,
    /// `|T . T_p|` below which the law reports a singularity.
    pub min_alignment: f64,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> PathFollower<A, N, C> {
    /// The initial state: `s_p(0)` given or the closest point, `s_p'(0) = T(0) . T_p`.
    pub fn initial_state(
        &self,
        config: &SVector<f64, N>,
        tangent: &SVector<f64, N>,
        sp0: Option<f64>,
    ) -> FollowerState<N> {
        let sp = sp0.unwrap_or_else(|| self.path.closest(config, None));
        let tp = self.path.eval(sp).tangent;
        FollowerState {
            sp,
            dsp: tangent.dot(&tp),
            tc: *tangent,
            heading: *tangent,
            alignment: tangent.dot(&tp),
        }
    }

    /// Takes up the path again after a hold: the reference point to the closest
    /// point near the last one, `s_p' = T . T_p`, the commanded tangent to `T`.
    pub fn reacquire(
        &self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        state: &mut FollowerState<N>,
    ) {
        let t = Self::sensed_tangent(fwd, state);
        state.sp = self.path.closest(&sensors.config, Some(state.sp));
        state.dsp = t.dot(&self.path.eval(state.sp).tangent);
        state.alignment = state.dsp;
        state.tc = t;
        state.heading = t;
    }

    /// The model's forward transformation of the measured steering: computed once
    /// per control step and shared by every method below.
    #[inline]
    pub fn forward(&self, sensors: &Sensors<N, C>) -> Forward<N> {
        self.model.forward(&sensors.config, &sensors.steering)
    }

    /// The sensed direction of motion: the forward transformation's direction,
    /// signed to continue the remembered heading.
    #[inline]
    pub fn sensed_tangent(fwd: &Forward<N>, state: &FollowerState<N>) -> SVector<f64, N> {
        continuing(&fwd.direction, &state.heading)
    }

    /// The discrete part of the update, at the start of a control step: flips the
    /// state when the operator reverses the rolling direction (docs/theory.md section 6).
    /// Returns true on a reversal.
    pub fn observe(
        &self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        state: &mut FollowerState<N>,
    ) -> bool {
        let t = Self::sensed_tangent(fwd, state);
        // Below the rest speed the cobot is standing (a push that stops it leaves a
        // residue of micrometres per second either way): the heading holds.
        let reversed =
            runs_against(&t, &sensors.velocity) && -t.dot(&sensors.velocity) >= REST_SPEED;
        let t = if reversed { -t } else { t };
        if reversed {
            // T flips with the motion; so do s_p' and T_c, which keeps dR' = T - s_p' T_p
            // expressed in the new pathlength.
            state.dsp = -state.dsp;
            state.tc = -state.tc;
            state.alignment = -state.alignment;
        }
        state.heading = t;
        reversed
    }

    /// The control law (39) at the sensed state.
    #[inline]
    pub fn law(
        &self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        state: &FollowerState<N>,
    ) -> Result<LawOutput<N>, ControlError> {
        let t = Self::sensed_tangent(fwd, state);
        let disagreement = fwd.disagreement;
        let reference = self.path.eval(state.sp);
        let tp = reference.tangent;
        let alignment = t.dot(&tp);
        if !alignment.is_finite() || !sensors.config.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NonFinite);
        }
        let conditioning = self.model.joint_conditioning(&sensors.config);
        if !(conditioning >= crate::cobot::serial::MIN_JOINT_CONDITIONING) {
            return Err(ControlError::JointSingular {
                conditioning,
                s: state.sp,
            });
        }
        if alignment.abs() < self.min_alignment {
            return Err(ControlError::Perpendicular {
                alignment,
                s: state.sp,
            });
        }
        let error = sensors.config - reference.point;
        let error_rate = t - tp * state.dsp;
        let v = -(self.gains.kp * error) - self.gains.kd * error_rate;
        let b = -reference.curvature * (state.dsp * state.dsp);
        // Sherman-Morrison: M^-1 = I - (T + T_p) T^T / (T . T_p).
        let w = v - b;
        let u = w - (t + tp) * (t.dot(&w) / alignment);
        let spp = t.dot(&u);
        let kn = u - t * spp;
        Ok(LawOutput {
            tangent: t,
            reference,
            error,
            error_rate,
            kn,
            spp,
            alignment,
            disagreement,
        })
    }

    /// Steering commands that realise the law's curvature at the sensed speed
    /// `s_dot`: the feed-forward rates of (18), (22)/(26), plus the heading loop
    /// toward `J_i T_c` that keeps redundant CVTs consistent.
    #[inline]
    pub fn steer(
        &self,
        sensors: &Sensors<N, C>,
        law: &LawOutput<N>,
        state: &FollowerState<N>,
        s_dot: f64,
    ) -> (SteeringCommand<C>, bool) {
        steer_with(
            &self.model,
            self.heading_gain,
            sensors,
            &law.tangent,
            &Direction {
                tangent: state.tc,
                curvature: law.kn,
            },
            s_dot,
        )
    }

    /// The passive hold's steering: no curvature, every CVT brought into
    /// agreement about the current direction of motion (the least squares
    /// one), so that the cobot rolls straight on without scrubbing. [`align`]
    /// steers along it.
    pub fn align(
        &self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        state: &FollowerState<N>,
    ) -> SteeringCommand<C> {
        align(
            &self.model,
            self.heading_gain,
            sensors,
            fwd,
            &Self::sensed_tangent(fwd, state),
        )
    }

    /// The inverse of M (closed form), exposed for tests.
    pub fn m_inverse(t: &SVector<f64, N>, tp: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        SMatrix::<f64, N, N>::identity() - (t + tp) * t.transpose() / t.dot(tp)
    }

    /// `M = I - T T^T - T_p T^T` (38).
    pub fn m_matrix(t: &SVector<f64, N>, tp: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        SMatrix::<f64, N, N>::identity() - t * t.transpose() - tp * t.transpose()
    }
}

pub use crate::math::continuing;

/// The speed (task units per second) below which a motion against the heading is
/// the residue of a stop, not a reversal.
pub const REST_SPEED: f64 = 1e-5;

/// Whether the sensed motion runs against the direction `t`: the operator reversed.
#[inline]
pub fn runs_against<const N: usize>(t: &SVector<f64, N>, velocity: &SVector<f64, N>) -> bool {
    let along = t.dot(velocity);
    along < -1e-9 * (1.0 + velocity.norm()) && along < 0.0
}

/// The steering that realises `direction` from the sensed state: the feed-forward
/// rates of the curvature transformation for `direction.curvature` at the sensed
/// direction of motion `t` and speed `s_dot`, plus the heading loop toward the
/// angles the tangent transformation gives for `direction.tangent`. The second
/// value tells whether a CVT is at its steering singularity.
#[inline]
pub fn steer_with<A: Architecture<N, C>, const N: usize, const C: usize>(
    model: &A,
    heading_gain: f64,
    sensors: &Sensors<N, C>,
    t: &SVector<f64, N>,
    direction: &Direction<N>,
    s_dot: f64,
) -> (SteeringCommand<C>, bool) {
    let jacobians = model.coupling_jacobians(&sensors.config);
    let rates = model.steering_rates_with(
        &jacobians,
        &sensors.config,
        t,
        &direction.curvature,
        &sensors.steering,
    );
    let angle = model.steering_for_with(&jacobians, &direction.tangent, &sensors.steering);
    let mut rate = rates.per_length * s_dot;
    for i in 0..C {
        rate[i] += heading_gain * wrap_half_pi(angle[i] - sensors.steering[i]);
    }
    (SteeringCommand { rate, angle }, rates.singular)
}

/// [`steer_with`] for a direction chosen outside the controller (a user's
/// fixture): the sensed direction of motion is signed to continue
/// `direction.tangent`, and the speed is the sensed velocity along it.
pub fn steer_along<A: Architecture<N, C>, const N: usize, const C: usize>(
    model: &A,
    heading_gain: f64,
    sensors: &Sensors<N, C>,
    fwd: &Forward<N>,
    direction: &Direction<N>,
) -> SteeringCommand<C> {
    let t = continuing(&fwd.direction, &direction.tangent);
    let s_dot = t.dot(&sensors.velocity);
    steer_with(model, heading_gain, sensors, &t, direction, s_dot).0
}

/// The passive hold's steering: along the direction `t` with no curvature,
/// every CVT toward its angle for `t` by the heading loop, its rate led by
/// how that angle changes as the cobot moves along `t` (for a body that turns
/// as it goes the angles move even on a straight line in task space; the
/// heading loop alone would trail them by their rate over its gain, and the
/// CVTs would disagree by that for as long as the hold lasts).
pub fn align<A: Architecture<N, C>, const N: usize, const C: usize>(
    model: &A,
    heading_gain: f64,
    sensors: &Sensors<N, C>,
    fwd: &Forward<N>,
    t: &SVector<f64, N>,
) -> SteeringCommand<C> {
    let straight = Direction {
        tangent: *t,
        curvature: SVector::zeros(),
    };
    steer_along(model, heading_gain, sensors, fwd, &straight)
}
