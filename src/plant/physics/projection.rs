//! Imposing the CVT constraints on a task velocity: the impulse that cancels each
//! row's lateral velocity, bounded by friction, softened by creep.

use crate::math::sym_pinv;
use nalgebra::{SMatrix, SVector, Vector3};

/// Friction and creep of one CVT's contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Coulomb friction coefficient (lateral).
    pub mu: f64,
    /// Normal load, N.
    pub normal: f64,
    /// Creep: lateral slip speed per unit lateral force, (m/s)/N. Zero is rigid.
    pub creep: f64,
}

#[derive(Clone, Copy, Debug)]
pub struct Projection<const C: usize> {
    /// Constraint impulses over the step, N s.
    pub impulse: SVector<f64, C>,
    /// Lateral velocity left at each row after the projection (slip), m/s.
    pub slip: SVector<f64, C>,
    /// Rows whose impulse reached the friction bound.
    pub skid: [bool; C],
    /// The stops' friction impulses along their tangents, N s.
    pub friction: [f64; MAX_STOPS],
    /// The energy ledger of a [`constrained_step`]: the applied forces' work over
    /// the step, and what the constraints took (creep, skids, contacts), J.
    pub work: f64,
    pub dissipated: f64,
    /// The part of `work` the person's force did (`constrained_step`'s `human`).
    pub human_work: f64,
}

/// The CVT rows of one step as the solve sees them: the rows `A`, the inverse
/// mass matrix they are weighed with, the step `h`, and each row's friction and
/// creep.
#[derive(Clone, Copy)]
pub struct CvtRows<'a, const N: usize, const C: usize> {
    pub a: &'a SMatrix<f64, C, N>,
    pub minv: &'a SMatrix<f64, N, N>,
    pub h: f64,
    pub contacts: &'a [Contact; C],
}

/// The impulses a Gauss-Seidel solve updates in place: one per CVT row, and per
/// stop its normal and its friction impulse.
struct Impulses<'a, const C: usize> {
    cvt: &'a mut SVector<f64, C>,
    stop: &'a mut [f64],
    friction: &'a mut [f64],
}

/// Projects `v` (the velocity the free body would have at the end of the step)
/// onto the constraints `A v = -creep * f`, with `|f_i| <= mu_i N_i`: first the
/// exact minimum-kinetic-energy projection (a pseudo-inverse, since consistent
/// redundant CVTs give a rank-deficient A); when that needs more than friction
/// allows, projected Gauss-Seidel with the bounds (the wheels skid).
pub fn project<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    v: &mut SVector<f64, N>,
) -> Projection<C> {
    let CvtRows {
        a,
        minv,
        h,
        contacts,
    } = *cvts;
    let mut k = a * minv * a.transpose();
    for i in 0..C {
        k[(i, i)] += contacts[i].creep / h;
    }
    // With creep the matrix is positive definite (Cholesky, some 14 ns for three
    // rows); rigid redundant rows make it singular: the pseudo-inverse then.
    let rhs = -(a * *v);
    let mut lambda = match k.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => sym_pinv(&k) * rhs,
    };
    let mut skid = [false; C];
    if (0..C).any(|i| lambda[i].abs() > friction_bound(&contacts[i], h)) {
        // Projected Gauss-Seidel from zero impulse, rows bounded by friction.
        lambda = SVector::zeros();
        skid = gauss_seidel(
            cvts,
            &[],
            v,
            Impulses {
                cvt: &mut lambda,
                stop: &mut [],
                friction: &mut [],
            },
            &mut [],
        );
    } else {
        *v += minv * a.transpose() * lambda;
    }
    let slip = a * *v;
    Projection {
        impulse: lambda,
        slip,
        skid,
        friction: [0.0; MAX_STOPS],
        work: 0.0,
        dissipated: 0.0,
        human_work: 0.0,
    }
}

/// A one-sided constraint `row . v >= rhs` (an obstacle's contact: the point may
/// leave the surface, not go into it faster than `-rhs`), its impulse `>= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop<const N: usize> {
    pub row: SVector<f64, N>,
    pub rhs: f64,
    /// The row of the contact point's velocity along the surface, and the Coulomb
    /// friction that bounds its impulse by `mu` times the normal one.
    pub tangent: SVector<f64, N>,
    pub mu: f64,
    /// Whether the cobot is one side (otherwise a moving obstacle against a fixed one).
    pub on_cobot: bool,
    /// The sides that are obstacles that move (one against the cobot or a fixed
    /// obstacle, two against each other): the contact holds
    /// `row . v - sum_k side_k.row . u_k >= rhs`.
    pub sides: [Option<Side>; 2],
}

/// A moving obstacle's side of a contact: which [`Mover`], and the rows of the
/// contact's normal and tangent velocities per its twist (signed as the contact
/// subtracts them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Side {
    pub mover: usize,
    pub row: Vector3<f64>,
    pub tangent: Vector3<f64>,
}

impl<const N: usize> Stop<N> {
    /// A contact the cobot is not part of, nothing moving: the placeholder of a
    /// stops array.
    pub const NONE: Stop<N> = Stop {
        row: SVector::<f64, N>::from_array_storage(nalgebra::ArrayStorage([[0.0; N]; 1])),
        rhs: 0.0,
        tangent: SVector::<f64, N>::from_array_storage(nalgebra::ArrayStorage([[0.0; N]; 1])),
        mu: 0.0,
        on_cobot: false,
        sides: [None, None],
    };

    /// The contact's normal velocity (the cobot's side less the moving obstacles').
    fn normal_velocity(&self, v: &SVector<f64, N>, movers: &[Mover]) -> f64 {
        self.row.dot(v)
            - self
                .sides
                .iter()
                .flatten()
                .map(|s| s.row.dot(&movers[s.mover].velocity))
                .sum::<f64>()
    }

    /// The contact's sliding velocity along its tangent.
    fn tangent_velocity(&self, v: &SVector<f64, N>, movers: &[Mover]) -> f64 {
        self.tangent.dot(v)
            - self
                .sides
                .iter()
                .flatten()
                .map(|s| s.tangent.dot(&movers[s.mover].velocity))
                .sum::<f64>()
    }

    /// Applies an impulse `d` along the normal (or, `along`, the tangent) to the
    /// moving sides.
    fn push_sides(&self, movers: &mut [Mover], d: f64, along: bool) {
        for s in self.sides.iter().flatten() {
            let m = &mut movers[s.mover];
            let row = if along { s.tangent } else { s.row };
            m.velocity -= row.component_mul(&m.inverse_mass) * d;
        }
    }
}

/// An obstacle that moves, as the solve sees it: its inverse mass `(1/m, 1/m,
/// 1/I)`, its twist `(v_x, v_y, omega)` at its centre of mass, and the floor's
/// Coulomb friction on it over the step: at most `floor` N s against its sliding
/// and `spin` N m s against its turning (solved with its contacts, so that a push
/// below the floor's grip leaves it at rest).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mover {
    pub inverse_mass: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub floor: f64,
    pub spin: f64,
    /// The floor's impulse so far in this step's solve, and whether a solve took it.
    pub floor_impulse: Vector3<f64>,
    pub solved: bool,
}

impl Mover {
    /// One Gauss-Seidel update of the floor's friction: the impulse that stops the
    /// mover, within the friction's bounds. Returns the largest change.
    pub fn floor_friction(&mut self) -> f64 {
        self.solved = true;
        let (m, i) = (1.0 / self.inverse_mass.x, 1.0 / self.inverse_mass.z);
        let old = self.floor_impulse;
        let mut new = old
            - Vector3::new(
                m * self.velocity.x,
                m * self.velocity.y,
                i * self.velocity.z,
            );
        let sliding = new.x.hypot(new.y);
        if sliding > self.floor {
            new.x *= self.floor / sliding;
            new.y *= self.floor / sliding;
        }
        new.z = new.z.clamp(-self.spin, self.spin);
        self.velocity += (new - old).component_mul(&self.inverse_mass);
        self.floor_impulse = new;
        (new - old).amax()
    }
}

/// The most contact points a step takes (the rest are dropped: a flat face of a
/// convex obstacle has at most four).
pub const MAX_STOPS: usize = 8;

/// [`project`] together with one-sided `stops`: the CVT rows and the contacts in one
/// projected Gauss-Seidel solve, from the CVTs' own solution, so that a contact
/// and the no-slip constraint act at once (an obstacle stops the cobot only along
/// its allowed motion; the wheels take the rest). Returns the stops' impulses.
pub fn project_with_stops<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    stops: &[Stop<N>],
    v: &mut SVector<f64, N>,
    stop_impulse: &mut [f64; MAX_STOPS],
    movers: &mut [Mover],
) -> Projection<C> {
    let mut p = project(cvts, v);
    let n = stops.len().min(MAX_STOPS);
    *stop_impulse = [0.0; MAX_STOPS];
    if n == 0
        || stops[..n]
            .iter()
            .all(|s| s.normal_velocity(v, movers) >= s.rhs)
    {
        return p;
    }
    let mut lambda = p.impulse;
    p.skid = gauss_seidel(
        cvts,
        &stops[..n],
        v,
        Impulses {
            cvt: &mut lambda,
            stop: &mut stop_impulse[..n],
            friction: &mut p.friction[..n],
        },
        movers,
    );
    p.impulse = lambda;
    p.slip = cvts.a * *v;
    p
}

/// The largest impulse a CVT's contact holds over a step `h`.
fn friction_bound(c: &Contact, h: f64) -> f64 {
    c.mu * c.normal * h
}

/// Projected Gauss-Seidel on `vel` from the impulses given: the CVT rows bounded by
/// friction and softened by creep, and the one-sided `stops` (impulse `>= 0`).
/// Returns which rows reached the friction bound.
fn gauss_seidel<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    stops: &[Stop<N>],
    vel: &mut SVector<f64, N>,
    impulses: Impulses<'_, C>,
    movers: &mut [Mover],
) -> [bool; C] {
    let CvtRows {
        a,
        minv,
        h,
        contacts,
    } = *cvts;
    let Impulses {
        cvt: lambda,
        stop: stop_impulse,
        friction,
    } = impulses;
    let bound: [f64; C] = std::array::from_fn(|i| friction_bound(&contacts[i], h));
    let diag: [f64; C] = std::array::from_fn(|i| {
        (a.row(i) * minv * a.row(i).transpose())[0] + contacts[i].creep / h
    });
    let (mut stop_diag, mut tangent_diag) = ([0.0; MAX_STOPS], [0.0; MAX_STOPS]);
    for (j, s) in stops.iter().enumerate() {
        stop_diag[j] = s.row.dot(&(minv * s.row));
        tangent_diag[j] = s.tangent.dot(&(minv * s.tangent));
        for side in s.sides.iter().flatten() {
            let w = movers[side.mover].inverse_mass;
            stop_diag[j] += side.row.component_mul(&w).dot(&side.row);
            tangent_diag[j] += side.tangent.component_mul(&w).dot(&side.tangent);
        }
    }
    for _ in 0..GAUSS_SEIDEL_ITERATIONS {
        let mut change = 0.0f64;
        for i in 0..C {
            if diag[i] <= 0.0 {
                continue;
            }
            let row = a.row(i);
            let lat = (row * *vel)[0] + contacts[i].creep / h * lambda[i];
            let new = (lambda[i] - lat / diag[i]).clamp(-bound[i], bound[i]);
            let d = new - lambda[i];
            if d != 0.0 {
                *vel += minv * row.transpose() * d;
                lambda[i] = new;
                change = change.max(d.abs());
            }
        }
        for (j, s) in stops.iter().enumerate() {
            if stop_diag[j] <= 0.0 {
                continue;
            }
            let normal = s.normal_velocity(vel, movers);
            let new = (stop_impulse[j] - (normal - s.rhs) / stop_diag[j]).max(0.0);
            let d = new - stop_impulse[j];
            if d != 0.0 {
                *vel += minv * s.row * d;
                s.push_sides(movers, d, false);
                stop_impulse[j] = new;
                change = change.max(d.abs());
            }
            // Friction: the sliding velocity to zero, within the cone of this normal impulse.
            if s.mu > 0.0 && tangent_diag[j] > 0.0 {
                let bound = s.mu * stop_impulse[j];
                let sliding = s.tangent_velocity(vel, movers);
                let new = (friction[j] - sliding / tangent_diag[j]).clamp(-bound, bound);
                let d = new - friction[j];
                if d != 0.0 {
                    *vel += minv * s.tangent * d;
                    s.push_sides(movers, d, true);
                    friction[j] = new;
                    change = change.max(d.abs());
                }
            }
        }
        for m in movers.iter_mut() {
            change = change.max(m.floor_friction());
        }
        if change <= 1e-14 * (1.0 + lambda.amax()) {
            break;
        }
    }
    std::array::from_fn(|i| (lambda[i].abs() - bound[i]).abs() <= 1e-12 * bound[i].max(1e-300))
}

/// Sweeps of the Gauss-Seidel solve at most (it stops when an impulse changes by
/// less than 1e-14 of the largest).
const GAUSS_SEIDEL_ITERATIONS: usize = 1000;

/// One constrained velocity update's inputs: the CVT rows and the stops, the
/// mass matrix `mass` at the step's node (the kick and the projection's metric),
/// the matrices the kinetic energy before and after is measured with, the
/// generalised force `force` (applied forces plus velocity terms) of which
/// `applied` is the applied part and `human` the person's share, and the step.
pub struct StepInputs<'a, const N: usize, const C: usize> {
    pub rows: &'a SMatrix<f64, C, N>,
    pub mass: &'a SMatrix<f64, N, N>,
    pub energy: (&'a SMatrix<f64, N, N>, &'a SMatrix<f64, N, N>),
    pub force: &'a SVector<f64, N>,
    pub applied: &'a SVector<f64, N>,
    pub human: &'a SVector<f64, N>,
    pub h: f64,
    /// How long the forces act in this step: `h`, or `h / 2` for a first step
    /// that starts from a state's own velocity (a node) rather than a step's.
    pub kick: f64,
    pub contacts: &'a [Contact; C],
    pub stops: &'a [Stop<N>],
}

/// One constrained velocity update of a plant with generalised velocity `v`, mass
/// matrix `mass` and generalised force `force` over a step `h` ([`StepInputs`]): the free update, the
/// constraint projection, and, while every row grips, the energy balance of
/// workless constraints restored (docs/theory.md section 10): projecting the end-of-step
/// velocity removes the energy of its turned part, an O(h) loss per unit time; the
/// kinetic energy is set to the human's work along the allowed motion, less what
/// creep dissipates. `m` is the mass matrix at the step's node (the kick and the
/// projection's metric); `energy` holds the ones the velocities before and after
/// are measured with, at the midpoints of the steps they belong to (they differ
/// from `m` when the inertia depends on the configuration, as the jib's does).
/// `kick` is how long the forces act in this step: `h`, or `h / 2` for a first step
/// that starts from a state's own velocity (a node) rather than a step's. A
/// singular `m` is an error (a body without mass or inertia), never a silent zero.
pub fn constrained_step<const N: usize, const C: usize>(
    inputs: &StepInputs<'_, N, C>,
    v: &mut SVector<f64, N>,
    stop_impulse: &mut [f64; MAX_STOPS],
    movers: &mut [Mover],
) -> Result<Projection<C>, String> {
    let StepInputs {
        rows: a,
        mass: m,
        energy,
        force: q,
        applied,
        human,
        h,
        kick,
        contacts,
        stops,
    } = *inputs;
    let minv = m
        .try_inverse()
        .ok_or_else(|| format!("the mass matrix is singular: {m}"))?;
    let (v_before, ke_before) = (*v, 0.5 * v.dot(&(energy.0 * *v)));
    *v += minv * q * kick;
    let cvts = CvtRows {
        a,
        minv: &minv,
        h,
        contacts,
    };
    let mut p = project_with_stops(&cvts, stops, v, stop_impulse, movers);
    let mean = 0.5 * (v_before + *v);
    p.work = kick * applied.dot(&mean);
    p.human_work = kick * human.dot(&mean);
    // A contact with an obstacle dissipates: only workless constraints keep the balance.
    if !p.skid.iter().any(|s| *s) && stop_impulse.iter().all(|l| *l == 0.0) {
        let creep_loss: f64 = (0..C).map(|i| (p.impulse[i] * p.slip[i]).abs()).sum();
        let target = ke_before + p.work - creep_loss;
        let ke_after = 0.5 * v.dot(&(energy.1 * *v));
        if ke_after > 1e-12 && target > 0.0 {
            *v *= (target / ke_after).sqrt();
            p.dissipated = creep_loss;
            return Ok(p);
        }
    }
    // Otherwise what the constraints took is the work of their impulses at the step's
    // mean velocity (exact for a constant mass matrix: the kinetic energy changes by
    // each impulse times the mean of the velocities before and after).
    let mut impulse = a.transpose() * p.impulse;
    for ((s, normal), along) in stops.iter().zip(stop_impulse.iter()).zip(p.friction.iter()) {
        impulse += s.row * *normal + s.tangent * *along;
    }
    p.dissipated = -impulse.dot(&mean);
    // Friction and contacts only take energy. Measured with the step's metrics
    // (the node's for the impulse, the midpoints' for the energies), a skid's
    // first step can come out a little ahead of the work done: the velocity is
    // held to the work, so the cobot never gives back more than the person put
    // in (tests/suite/human.rs, random people).
    let ke_after = 0.5 * v.dot(&(energy.1 * *v));
    let ceiling = ke_before + p.work;
    if ke_after > ceiling && ke_after > 1e-12 {
        *v *= (ceiling.max(0.0) / ke_after).sqrt();
        p.dissipated = ceiling - 0.5 * v.dot(&(energy.1 * *v));
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    fn rigid(mu: f64) -> [Contact; 3] {
        [Contact {
            mu,
            normal: 50.0,
            creep: 0.0,
        }; 3]
    }

    #[test]
    fn consistent_rows_leave_the_allowed_direction_with_the_reduced_speed() {
        // Three rows with the common null vector t: the result is t (t^T M v)/(t^T M t).
        let t = Vector3::new(0.3, -0.5, 0.8).normalize();
        let mut a = SMatrix::<f64, 3, 3>::zeros();
        let basis = [
            Vector3::new(1.0, 0.2, -0.1),
            Vector3::new(-0.4, 1.0, 0.3),
            Vector3::new(0.5, 0.5, 0.1),
        ];
        for (i, b) in basis.iter().enumerate() {
            let r = b - t * t.dot(b);
            a.row_mut(i).copy_from(&r.transpose());
        }
        let m = Matrix3::from_diagonal(&Vector3::new(20.0, 20.0, 0.6));
        let minv = m.try_inverse().unwrap();
        let v0 = Vector3::new(0.7, 0.1, -0.4);
        let mut v = v0;
        let p = project(
            &CvtRows {
                a: &a,
                minv: &minv,
                h: 1e-3,
                contacts: &rigid(1e9),
            },
            &mut v,
        );
        let want = t * (t.dot(&(m * v0)) / t.dot(&(m * t)));
        assert!((v - want).norm() < 1e-12, "{v} vs {want}");
        assert!(p.slip.amax() < 1e-12 && !p.skid.iter().any(|s| *s));
    }

    #[test]
    fn friction_bounds_the_impulse_and_the_row_slips() {
        let a = SMatrix::<f64, 1, 2>::new(0.0, 1.0);
        let minv = SMatrix::<f64, 2, 2>::identity() / 10.0;
        let mut v = nalgebra::Vector2::new(1.0, 2.0);
        let c = [Contact {
            mu: 0.5,
            normal: 100.0,
            creep: 0.0,
        }];
        let p = project(
            &CvtRows {
                a: &a,
                minv: &minv,
                h: 1e-3,
                contacts: &c,
            },
            &mut v,
        );
        // The largest impulse is mu N h = 0.05 N s: it removes 0.005 m/s of the 2 m/s.
        assert!(p.skid[0]);
        assert!((p.impulse[0] + 0.05).abs() < 1e-12);
        assert!((v.y - (2.0 - 0.005)).abs() < 1e-12 && v.x == 1.0);
    }

    #[test]
    fn a_stop_with_friction_takes_at_most_mu_times_its_normal_impulse_along_the_surface() {
        // A unit mass sliding at (1, -1) onto the surface y >= 0: the normal impulse
        // stops its y motion (1 N s); friction takes min(mu * 1, 1) of its x speed.
        let no_cvt = SMatrix::<f64, 1, 2>::zeros();
        let minv = SMatrix::<f64, 2, 2>::identity();
        let free = [Contact {
            mu: 0.0,
            normal: 0.0,
            creep: 0.0,
        }];
        let mut compared = 0;
        for (mu, want_x) in [(0.0, 1.0), (0.3, 0.7), (2.0, 0.0)] {
            let stop = Stop {
                row: nalgebra::Vector2::new(0.0, 1.0),
                rhs: 0.0,
                tangent: nalgebra::Vector2::new(1.0, 0.0),
                mu,
                on_cobot: true,
                ..Stop::NONE
            };
            let mut v = nalgebra::Vector2::new(1.0, -1.0);
            let mut normal = [0.0; MAX_STOPS];
            let cvts = CvtRows {
                a: &no_cvt,
                minv: &minv,
                h: 1e-3,
                contacts: &free,
            };
            let p = project_with_stops(&cvts, &[stop], &mut v, &mut normal, &mut []);
            assert!(
                (normal[0] - 1.0).abs() < 1e-12,
                "normal impulse {}",
                normal[0]
            );
            assert!(
                v.y.abs() < 1e-12 && (v.x - want_x).abs() < 1e-12,
                "mu {mu}: {v}"
            );
            assert!(
                (p.friction[0] + (1.0 - want_x)).abs() < 1e-12,
                "{:?}",
                p.friction
            );
            compared += 1;
        }
        assert_eq!(compared, 3);
    }

    #[test]
    fn creep_leaves_a_slip_proportional_to_the_force() {
        let a = SMatrix::<f64, 1, 2>::new(0.0, 1.0);
        let minv = SMatrix::<f64, 2, 2>::identity() / 10.0;
        let mut v = nalgebra::Vector2::new(1.0, 0.2);
        let c = [Contact {
            mu: 10.0,
            normal: 100.0,
            creep: 1e-3,
        }];
        let h = 1e-3;
        let p = project(
            &CvtRows {
                a: &a,
                minv: &minv,
                h,
                contacts: &c,
            },
            &mut v,
        );
        let force = p.impulse[0] / h;
        assert!(
            (p.slip[0] + 1e-3 * force).abs() < 1e-12,
            "slip {} force {force}",
            p.slip[0]
        );
    }
}
