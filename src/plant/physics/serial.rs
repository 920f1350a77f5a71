//! A serial arm as a mechanism: one link per joint, a bar from the joint to the
//! next, its pose and twist from the chain's walk at the joints `q = L(R)` and
//! `F^-1`; each tetrahedral CVT's coupling a friction-limited velocity constraint.
//! The generic plant assembles the arm's dynamics from rapier's mass properties;
//! no arm has its mass matrix written by hand (the reduced model is in the tests).
//! Gravity does not act along a SCARA arm's vertical slide: it is taken as
//! counterbalanced, as such arms are.

use super::mechanism::{LinkFrame, LinkMass, Mechanism, Settings};
use super::{Contact, Stop};
use crate::actuators::ServoSpec;
use crate::cobot::serial::MIN_JOINT_CONDITIONING;
use crate::cobot::{JointSpace, SerialArm};
use crate::plant::{KinematicPlant, Physical, PlantError};
use nalgebra::{SMatrix, SVector, Vector3};
use rapier3d_f64::prelude::*;

/// One link's bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmLink {
    /// kg.
    pub mass: f64,
    /// The bar's width and height, m.
    pub width: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ArmPhysicsSpec {
    /// One per joint, from the base out.
    pub links: Vec<ArmLink>,
    /// Every CVT's friction, roller preload (N) and creep.
    pub cvt: Contact,
    pub servo: ServoSpec,
    pub substeps: u32,
    pub gravity: f64,
    /// Real obstacles the links can hit.
    pub obstacles: Vec<super::Obstacle>,
    /// Per joint, its limits `[min, max]` (rad or m; `None` for none).
    pub limits: Vec<[Option<f64>; 2]>,
}

/// How near its limit (rad or m) a joint's row joins the solve.
const LIMIT_REACH: f64 = 0.05;

impl<const N: usize, const C: usize> SerialArm<N, C> {
    /// Link `i`'s frame from a walk `w` of the chain at the joints and the joint
    /// Jacobian `dq` there: its twist `(v_x, v_y, v_z, omega)` per joint rate,
    /// mapped to task rates, split into the floor-plane twist and the lift.
    fn frame_of(
        &self,
        w: &crate::cobot::chain::Walk<f64, N>,
        dq: &SMatrix<f64, N, N>,
        i: usize,
    ) -> LinkFrame<N> {
        let mut t = SMatrix::<f64, 4, N>::zeros();
        for k in 0..=i {
            let twist = self.chain.joint_twist(w, k, &w.link_origin[i]);
            for (row, v) in twist.iter().enumerate() {
                t[(row, k)] = *v;
            }
        }
        let t = t * dq;
        LinkFrame {
            pose: [w.link_origin[i][0], w.link_origin[i][1], w.link_angle[i]],
            jacobian: SMatrix::<f64, 3, N>::from_fn(|row, col| t[([0, 1, 3][row], col)]),
            lift: t.row(2).transpose(),
        }
    }

    /// Link `i`'s twist rate and lift rate at `r` moving at `v`, from
    /// [`Mechanism::link_motions`] (the frames before it come with it: one
    /// walk gives them all).
    fn motion_of(&self, i: usize, r: &SVector<f64, N>, v: &SVector<f64, N>) -> (Vector3<f64>, f64) {
        let mut out = (Vector3::zeros(), 0.0);
        self.link_motions(r, v, i + 1, &mut |k, _, b, l| {
            if k == i {
                out = (b, l);
            }
        });
        out
    }

    /// Link `i`'s frame at the task configuration `r`.
    fn frame_at(&self, i: usize, r: &SVector<f64, N>) -> LinkFrame<N> {
        let (w, dq, _) = self.joint_solution(r);
        self.frame_of(&w, &dq, i)
    }
}

impl<const N: usize, const C: usize> Mechanism<N, C> for SerialArm<N, C> {
    type Spec = ArmPhysicsSpec;

    fn links(&self, spec: &ArmPhysicsSpec) -> Result<Vec<ColliderBuilder>, PlantError> {
        if spec.links.len() != N {
            return Err(PlantError::cobot(format!(
                "{N} joints need {N} links (got {})",
                spec.links.len()
            )));
        }
        let mut out = Vec::with_capacity(N);
        for (k, (joint, link)) in self.chain.joints.iter().zip(&spec.links).enumerate() {
            if !(link.mass > 0.0 && link.width > 0.0) {
                return Err(PlantError::cobot(format!(
                    "link {k} needs a positive mass and width"
                )));
            }
            let l = joint.link;
            let h = 0.5 * link.width;
            let half = (0.5 * l.norm()).max(h);
            // The bar from the joint to the next, along the link.
            let angle = l.y.atan2(l.x);
            let pose = Pose::new(
                Vector::new(0.5 * l.x, 0.5 * l.y, 0.5 * l.z),
                Vector::new(0.0, 0.0, angle),
            );
            out.push(
                ColliderBuilder::cuboid(half, h, h)
                    .position(pose)
                    .mass(link.mass),
            );
        }
        Ok(out)
    }

    fn link_pose(&self, i: usize, r: &SVector<f64, N>) -> [f64; 3] {
        let (w, _, _) = self.joint_solution(r);
        [w.link_origin[i][0], w.link_origin[i][1], w.link_angle[i]]
    }

    fn link_jacobian(&self, i: usize, r: &SVector<f64, N>) -> SMatrix<f64, 3, N> {
        self.frame_at(i, r).jacobian
    }

    fn link_lift(&self, i: usize, r: &SVector<f64, N>) -> SVector<f64, N> {
        self.frame_at(i, r).lift
    }

    /// One joint solve and one walk of the chain for every link.
    fn link_frames(
        &self,
        r: &SVector<f64, N>,
        n: usize,
        each: &mut impl FnMut(usize, &LinkFrame<N>),
    ) {
        let (w, dq, _) = self.joint_solution(r);
        for i in 0..n {
            each(i, &self.frame_of(&w, &dq, i));
        }
    }

    /// Each link's twist rate `B_i_dot v` and lift rate, exactly, from the
    /// joint solve at `r` and one hyper-dual walk (docs/theory.md section 11).
    /// Along `R(t) = r + v t` the joints move at `q_dot = F^-1 v` and, since
    /// `R_ddot = 0`, accelerate at `q_ddot = -F^-1 (q_dot^T (d^2 f) q_dot)`; a
    /// link's pose `p_i(q)` then accelerates at `q_dot^T (d^2 p_i) q_dot + T_i
    /// q_ddot`, where `T_i F^-1 = B_i`. The walk seeded with `q_dot` gives both
    /// second derivatives in its `d12` parts, so `B_i_dot v = d12(p_i) - B_i
    /// d12(f)`: no joint solve either side of `r`, and no step to round.
    fn link_motions(
        &self,
        r: &SVector<f64, N>,
        v: &SVector<f64, N>,
        n: usize,
        each: &mut impl FnMut(usize, &LinkFrame<N>, Vector3<f64>, f64),
    ) {
        let (w, dq, q) = self.joint_solution(r);
        let (second, tip) = self.chain.second_walk::<N>(&q, &(dq * v));
        for i in 0..n {
            let f = self.frame_of(&w, &dq, i);
            let o = &second.link_origin[i];
            let own = Vector3::new(o[0].d12, o[1].d12, second.link_angle[i].d12);
            each(i, &f, own - f.jacobian * tip, o[2].d12 - f.lift.dot(&tip));
        }
    }

    /// Link `i`'s alone, as [`Mechanism::link_motions`] gives it.
    fn link_bias(&self, i: usize, r: &SVector<f64, N>, v: &SVector<f64, N>) -> Vector3<f64> {
        self.motion_of(i, r, v).0
    }

    /// Link `i`'s alone, as [`Mechanism::link_motions`] gives it.
    fn lift_bias(&self, i: usize, r: &SVector<f64, N>, v: &SVector<f64, N>) -> f64 {
        self.motion_of(i, r, v).1
    }

    fn cvt_contacts(
        &self,
        spec: &ArmPhysicsSpec,
        _links: &[LinkMass],
    ) -> Result<[Contact; C], PlantError> {
        Ok([spec.cvt; C])
    }

    fn handle(&self, _spec: &ArmPhysicsSpec, r: &SVector<f64, N>) -> [f64; 2] {
        [r[0], r[1]]
    }

    /// The arm must start where the controller may steer it; during a run it
    /// stops only where `F` is singular to 1e-6, so that the controller, which
    /// refuses below 1e-3, reports the singularity first.
    fn check(
        &self,
        _spec: &ArmPhysicsSpec,
        r: &SVector<f64, N>,
        at_start: bool,
    ) -> Result<(), crate::plant::StepError> {
        let c = self.conditioning(r);
        let least = if at_start {
            MIN_JOINT_CONDITIONING
        } else {
            MIN_JOINT_CONDITIONING * 1e-3
        };
        if c >= least {
            return Ok(());
        }
        Err(if c == 0.0 {
            crate::plant::StepError::OutOfReach {
                config: r.as_slice().to_vec(),
                at_start,
            }
        } else {
            crate::plant::StepError::Stretched {
                conditioning: c,
                least,
                at_start,
            }
        })
    }

    /// A joint within [`LIMIT_REACH`] of a limit is a one-sided row on the task
    /// velocity, `+-(dq_k/dR) R_dot >= rhs` ([`Stop::limit`]), as the jib's end
    /// stops are: it carries what would take the joint past the limit.
    fn limits(
        &self,
        spec: &ArmPhysicsSpec,
        r: &SVector<f64, N>,
        h: f64,
        out: &mut [Stop<N>],
    ) -> usize {
        if spec.limits.iter().all(|l| l == &[None, None]) {
            return 0;
        }
        let q = self.joints(r);
        let dq = self.joint_jacobian(r);
        let mut n = 0;
        for (k, [min, max]) in spec.limits.iter().enumerate().take(N) {
            for (gap, sign) in [(min.map(|m| q[k] - m), 1.0), (max.map(|m| m - q[k]), -1.0)] {
                let Some(gap) = gap.filter(|g| *g <= LIMIT_REACH) else {
                    continue;
                };
                if n >= out.len() {
                    return n;
                }
                out[n] = Stop::limit(dq.row(k).transpose() * sign, gap, h);
                n += 1;
            }
        }
        n
    }

    fn settings(spec: &ArmPhysicsSpec) -> Settings {
        Settings {
            servo: spec.servo,
            substeps: spec.substeps,
            gravity: spec.gravity,
        }
    }

    fn obstacles(spec: &ArmPhysicsSpec) -> &[super::Obstacle] {
        &spec.obstacles
    }
}

impl<const N: usize, const C: usize> Physical<N, C> for SerialArm<N, C> {
    type Spec = ArmPhysicsSpec;
    fn physics_plant(
        &self,
        spec: &ArmPhysicsSpec,
        initial: &KinematicPlant<Self, N, C>,
    ) -> Result<crate::plant::BoxedPlant<N, C>, crate::plant::PlantError> {
        super::mechanism::physics_plant(self, spec, initial)
    }
    fn obstacles(spec: &ArmPhysicsSpec) -> &[super::Obstacle] {
        <Self as Mechanism<N, C>>::obstacles(spec)
    }
    fn has_stops(spec: &ArmPhysicsSpec) -> bool {
        spec.limits.iter().any(|l| l != &[None, None])
    }
}
