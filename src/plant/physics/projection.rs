//! Imposing the CVT constraints on a task velocity: the impulse that cancels each
//! row's lateral velocity, bounded by friction, softened by creep.

use crate::math::sym_pinv;
use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2, Vector3};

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
    /// Whether the impulses act along the rows themselves (a skid's solve).
    pub symmetric: bool,
    /// The stops' friction impulses along their tangents, N s.
    pub friction: [f64; SOLVE_STOPS],
    /// A rope's tension impulse over the step, N s (zero without one, or slack).
    pub rope: f64,
    /// A deck's friction impulse on the body riding it over the step, `(x, y,
    /// turn)`, N s and N m s (zero without one).
    pub deck: Vector3<f64>,
    /// Whether the body riding a deck stuck to it over the step.
    pub gripped: bool,
    /// The energy ledger of a [`constrained_step`]: the applied forces' work over
    /// the step, and what the constraints took (creep, skids, contacts), J.
    pub work: f64,
    pub dissipated: f64,
    /// The part of `work` the person's force did (`constrained_step`'s `human`).
    pub human_work: f64,
}

/// The CVT rows of one step as the solve sees them: the rows `a` the velocity
/// must satisfy, the rows `b` their impulses act along (`b = a` is the
/// minimum-kinetic-energy projection; docs/theory.md section 13 says why the
/// step takes them apart), the inverse mass matrix, the step `h`, and each
/// row's friction and creep.
#[derive(Clone, Copy)]
pub struct CvtRows<'a, const N: usize, const C: usize> {
    pub a: &'a SMatrix<f64, C, N>,
    pub b: &'a SMatrix<f64, C, N>,
    pub minv: &'a SMatrix<f64, N, N>,
    pub h: f64,
    pub contacts: &'a [Contact; C],
}

impl<'a, const N: usize, const C: usize> CvtRows<'a, N, C> {
    /// The same rows with the impulses along `a` itself: `W = A M^-1 A^T` is
    /// then symmetric, and a bounded solve from zero impulse only takes energy
    /// out (docs/theory.md section 15).
    fn symmetric(&self) -> Self {
        CvtRows { b: self.a, ..*self }
    }
}

/// The impulses a Gauss-Seidel solve updates in place: one per CVT row, per
/// stop its normal and its friction impulse, and a deck's friction on the body
/// riding it.
struct Impulses<'a, const C: usize> {
    cvt: &'a mut SVector<f64, C>,
    stop: &'a mut [f64],
    friction: &'a mut [f64],
    deck: &'a mut Vector3<f64>,
}

/// A body riding on a part of the cobot (a box on Scooter's deck), held there by
/// Coulomb friction: a row triple of the step's solve between mover `mover`
/// (its twist `(v_x, v_y, omega)` at its centre of mass) and the cobot, whose
/// deck moves at `rows * v` under the body's centre (the same twist
/// coordinates), taken at the step's midpoint. The friction impulse `f` on the
/// body drives the relative twist `u - rows * v` to zero within `|(f_x, f_y)|
/// <= slide` and `|f_turn| <= spin`: the body sticks while the deck's grip
/// holds it and slides, losing energy, where it cannot (docs/theory.md section
/// 14). On the cobot it acts as `-push^T f`: sticking, along the mean of the
/// last step's rows and these (as the CVTs' and a rope's impulses act, so that
/// the grip stays workless to second order); sliding, along `rows` itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deck<const N: usize> {
    pub mover: usize,
    pub rows: SMatrix<f64, 3, N>,
    pub push: SMatrix<f64, 3, N>,
    /// The friction's bounds over the step: sliding (N s) and turning (N m s).
    pub slide: f64,
    pub spin: f64,
}

/// The minimum of `(f - g)^T W (f - g) / 2` over the disc `|f| <= bound`, `W`
/// symmetric positive definite: `g` where it lies inside, else the point of the
/// circle where `W (f - g) + mu f = 0`, `f = (W + mu I)^-1 W g`, with the `mu
/// >= 0` that puts it there (`|f|` falls as `mu` grows, from `|g|` at 0 to below
/// `bound` at `|W g| / bound`), found by bisection.
fn onto_disc(w: &Matrix2<f64>, g: Vector2<f64>, bound: f64) -> Vector2<f64> {
    // Not a number: left as it is, for the solve to report.
    if !(g.norm() > bound) {
        return g;
    }
    if !(bound > 0.0) {
        return Vector2::zeros();
    }
    let wg = w * g;
    let at = |mu: f64| {
        let m = w + Matrix2::identity() * mu;
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        Vector2::new(
            m[(1, 1)] * wg.x - m[(0, 1)] * wg.y,
            m[(0, 0)] * wg.y - m[(1, 0)] * wg.x,
        ) / det
    };
    let (mut lo, mut hi) = (0.0, wg.norm() / bound);
    // Sixty halvings bring the bracket to the last bit of `hi`.
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if at(mid).norm() > bound {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let f = at(hi);
    let n = f.norm();
    if n > 0.0 {
        f * (bound / n).min(1.0)
    } else {
        f
    }
}

impl<const N: usize> Deck<N> {
    /// One Gauss-Seidel sweep of the deck's rows on the cobot's velocity `vel`
    /// (inverse mass `minv`) and the rider's, along `rows` both ways: the two
    /// sliding rows together, at the exact minimum of the kinetic energy over
    /// the sliding disc (so that the friction opposes the slip whichever way the
    /// axes point), then the turning row within its bound. Every update only
    /// takes energy out (docs/theory.md section 15). Returns the largest change.
    fn sweep(
        &self,
        minv: &SMatrix<f64, N, N>,
        vel: &mut SVector<f64, N>,
        movers: &mut [Mover],
        f: &mut Vector3<f64>,
    ) -> f64 {
        let w = movers[self.mover].inverse_mass;
        let cobot = self.rows * minv * self.rows.transpose();
        let block = Matrix2::new(
            w.x + cobot[(0, 0)],
            cobot[(0, 1)],
            cobot[(1, 0)],
            w.y + cobot[(1, 1)],
        );
        let rel = |vel: &SVector<f64, N>, movers: &[Mover]| {
            movers[self.mover].velocity - self.rows * *vel
        };
        let r = rel(vel, movers);
        let mut change = 0.0f64;
        let old = Vector2::new(f.x, f.y);
        if let Some(inv) = block.try_inverse() {
            let free = old - inv * Vector2::new(r.x, r.y);
            let d = onto_disc(&block, free, self.slide) - old;
            if d != Vector2::zeros() {
                let d3 = Vector3::new(d.x, d.y, 0.0);
                movers[self.mover].velocity += d3.component_mul(&w);
                *vel -= minv * self.rows.transpose() * d3;
                (f.x, f.y) = (old.x + d.x, old.y + d.y);
                change = d.amax();
            }
        }
        let diag = w.z + cobot[(2, 2)];
        if diag > 0.0 {
            let r = rel(vel, movers);
            let new = (f.z - r.z / diag).clamp(-self.spin, self.spin);
            let d = new - f.z;
            if d != 0.0 {
                movers[self.mover].velocity.z += w.z * d;
                *vel -= minv * self.rows.row(2).transpose() * d;
                f.z = new;
                change = change.max(d.abs());
            }
        }
        change
    }
}

/// Imposes the constraints `A v = -creep * f` on `v` (the velocity the free body
/// would have at the end of the step) with impulses `f` along the rows `B`,
/// `|f_i| <= mu_i N_i h`: first the exact solve (a pseudo-inverse where
/// consistent redundant CVTs make it rank-deficient); when that needs more than
/// friction allows, projected Gauss-Seidel from zero impulse with the bounds and
/// the impulses along `A` itself, so that the skid only takes energy out.
pub fn project<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    v: &mut SVector<f64, N>,
) -> Projection<C> {
    let CvtRows {
        a,
        b,
        minv,
        h,
        contacts,
    } = *cvts;
    let mut k = a * minv * b.transpose();
    for i in 0..C {
        k[(i, i)] += contacts[i].creep / h;
    }
    // With creep the matrix is positive definite (Cholesky, some 14 ns for three
    // rows); rigid redundant rows make it singular: the pseudo-inverse then.
    let rhs = -(a * *v);
    // `K` is symmetric when `b = a`; otherwise the least-squares solution
    // through `K^T K`, symmetric again.
    let (k, rhs) = if a == b {
        (k, rhs)
    } else {
        (k.transpose() * k, k.transpose() * rhs)
    };
    let mut lambda = match k.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => sym_pinv(&k) * rhs,
    };
    let mut skid = [false; C];
    let mut symmetric = a == b;
    if (0..C).any(|i| lambda[i].abs() > friction_bound(&contacts[i], h)) {
        lambda = SVector::zeros();
        symmetric = true;
        skid = gauss_seidel(
            &cvts.symmetric(),
            &[],
            None,
            v,
            Impulses {
                cvt: &mut lambda,
                stop: &mut [],
                friction: &mut [],
                deck: &mut Vector3::zeros(),
            },
            &mut [],
        );
    } else {
        *v += minv * b.transpose() * lambda;
    }
    let slip = a * *v;
    Projection {
        impulse: lambda,
        slip,
        skid,
        symmetric,
        friction: [0.0; SOLVE_STOPS],
        rope: 0.0,
        deck: Vector3::zeros(),
        gripped: false,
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
    /// Whether the cobot, or a load it carries, is one side (otherwise a moving
    /// obstacle against another): what the run reports as the cobot's contacts.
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

    /// An end stop or joint limit `gap` away along `row` (negative: passed), for a
    /// step `h`: the gap may close within the step, and a stop passed is pushed
    /// back at a fifth of the gap a step, as an obstacle's contact is.
    pub fn limit(row: SVector<f64, N>, gap: f64, h: f64) -> Self {
        Stop {
            row,
            rhs: if gap >= 0.0 { -gap / h } else { -0.2 * gap / h },
            ..Stop::NONE
        }
    }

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
    /// The floor's impulse so far in this step's solve.
    pub floor_impulse: Vector3<f64>,
}

impl Mover {
    /// One Gauss-Seidel update of the floor's friction: the impulse that stops the
    /// mover, within the friction's bounds. Returns the largest change.
    pub fn floor_friction(&mut self) -> f64 {
        // No floor under it (a hanging load): nothing to solve.
        if self.floor == 0.0 && self.spin == 0.0 {
            return 0.0;
        }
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

/// The most contact points and stops a step takes (the rest are dropped: a face
/// on a face is two points in the floor plane, a corner in a corner four).
pub const MAX_STOPS: usize = 16;

/// The one-sided rows one solve takes: the stops, and a slack rope's row.
const SOLVE_STOPS: usize = MAX_STOPS + 1;

/// The free bodies one solve moves: the obstacles that move, and a hanging load.
const MOVERS: usize = super::MAX_MOVERS + 1;

/// The movers' state at a solve's start, to begin it again from.
struct Held {
    movers: [Mover; MOVERS],
    count: usize,
}

impl Held {
    fn of(movers: &[Mover]) -> Self {
        let mut held = Held {
            movers: [Mover::default(); MOVERS],
            count: movers.len().min(MOVERS),
        };
        held.movers[..held.count].copy_from_slice(&movers[..held.count]);
        held
    }

    fn restore(&self, movers: &mut [Mover]) {
        movers[..self.count].copy_from_slice(&self.movers[..self.count]);
    }
}

/// [`project`] together with one-sided `stops`: the CVT rows and the contacts in one
/// projected Gauss-Seidel solve, from the CVTs' own solution, so that a contact
/// and the no-slip constraint act at once (an obstacle stops the cobot only along
/// its allowed motion; the wheels take the rest), a rider's `deck` among them.
/// Returns the stops' impulses.
pub fn project_with_stops<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    stops: &[Stop<N>],
    deck: Option<&Deck<N>>,
    v: &mut SVector<f64, N>,
    stop_impulse: &mut [f64],
    movers: &mut [Mover],
) -> Projection<C> {
    let v_free = *v;
    let held = Held::of(movers);
    let mut p = project(cvts, v);
    // The floor's friction on each moving obstacle first, as the joint sweep's
    // start: whether a contact holds is judged on the velocities the floor
    // leaves. (Judged before it, a contact that seemed to open was closed by
    // the floor's braking after the solve, and the next step hit it: a contact
    // that made and broke every other step.)
    for m in movers.iter_mut() {
        m.floor_friction();
    }
    let n = stops.len().min(SOLVE_STOPS).min(stop_impulse.len());
    stop_impulse.fill(0.0);
    if deck.is_none()
        && (n == 0
            || stops[..n]
                .iter()
                .all(|s| s.normal_velocity(v, movers) >= s.rhs))
    {
        return p;
    }
    let mut lambda = p.impulse;
    let sym = cvts.symmetric();
    loop {
        p.skid = gauss_seidel(
            if p.symmetric { &sym } else { cvts },
            &stops[..n],
            deck,
            v,
            Impulses {
                cvt: &mut lambda,
                stop: &mut stop_impulse[..n],
                friction: &mut p.friction[..n],
                deck: &mut p.deck,
            },
            movers,
        );
        if p.symmetric || !p.skid.iter().any(|s| *s) {
            break;
        }
        // A contact drove a CVT to its friction limit: the skid's solve is the
        // symmetric one, from zero, whose every iterate takes energy out.
        *v = v_free;
        held.restore(movers);
        for m in movers.iter_mut() {
            m.floor_friction();
        }
        lambda = SVector::zeros();
        stop_impulse.fill(0.0);
        p.friction = [0.0; SOLVE_STOPS];
        p.deck = Vector3::zeros();
        p.symmetric = true;
    }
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
    deck: Option<&Deck<N>>,
    vel: &mut SVector<f64, N>,
    impulses: Impulses<'_, C>,
    movers: &mut [Mover],
) -> [bool; C] {
    let CvtRows {
        a,
        b,
        minv,
        h,
        contacts,
    } = *cvts;
    let Impulses {
        cvt: lambda,
        stop: stop_impulse,
        friction,
        deck: deck_impulse,
    } = impulses;

    let bound: [f64; C] = std::array::from_fn(|i| friction_bound(&contacts[i], h));
    let diag: [f64; C] = std::array::from_fn(|i| {
        (a.row(i) * minv * b.row(i).transpose())[0] + contacts[i].creep / h
    });
    let (mut stop_diag, mut tangent_diag) = ([0.0; SOLVE_STOPS], [0.0; SOLVE_STOPS]);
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
                *vel += minv * b.row(i).transpose() * d;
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
        if let Some(d) = deck {
            change = change.max(d.sweep(minv, vel, movers, deck_impulse));
        }
        for m in movers.iter_mut() {
            change = change.max(m.floor_friction());
        }
        if change <= 1e-14 * (1.0 + lambda.amax().max(deck_impulse.amax())) {
            break;
        }
    }
    std::array::from_fn(|i| (lambda[i].abs() - bound[i]).abs() <= 1e-12 * bound[i].max(1e-300))
}

/// Sweeps of the Gauss-Seidel solve at most (it stops when an impulse changes by
/// less than 1e-14 of the largest).
const GAUSS_SEIDEL_ITERATIONS: usize = 1000;

/// One constrained velocity update's inputs: the CVT rows the velocity must
/// satisfy and the rows their impulses act along ([`CvtRows`]), the stops, the
/// mass matrix `mass` at the step's node, the generalised force `force` (applied
/// forces plus velocity terms) of which `applied` is the applied part and
/// `human` the person's share, and the step.
pub struct StepInputs<'a, const N: usize, const C: usize> {
    pub rows: &'a SMatrix<f64, C, N>,
    pub impulse_rows: &'a SMatrix<f64, C, N>,
    pub mass: &'a SMatrix<f64, N, N>,
    pub force: &'a SVector<f64, N>,
    pub applied: &'a SVector<f64, N>,
    pub human: &'a SVector<f64, N>,
    pub h: f64,
    /// How long the forces act in this step: `h`, or `h / 2` for a first step
    /// that starts from a state's own velocity (a node) rather than a step's.
    pub kick: f64,
    pub contacts: &'a [Contact; C],
    pub stops: &'a [Stop<N>],
    /// A load hanging from the cobot on a rope, solved with it.
    pub rope: Option<&'a RopeRow<N>>,
    /// A body riding on the cobot, solved with it.
    pub deck: Option<&'a Deck<N>>,
}

/// A rope from a point of the cobot to a point load, as one row of the step's
/// solve: the load is mover `load` (its twist is its velocity `(v_x, v_y,
/// v_z)`, its inverse mass `1/m` on each), and the rope's length may not grow,
/// `load_row . u - row . v <= rhs`, its tension impulse `>= 0`. The velocity
/// satisfies the rows at the step's midpoint (`row`, `load_row`); the tension acts
/// along the node's (`push`, `load_push`: the mean of the last step's and this
/// one's), so that a taut rope stays workless to second order, as the CVTs' rows
/// do (docs/theory.md section 13). A taut rope is solved exactly with the CVTs,
/// the load eliminated (any mass ratio); a rope that goes slack, or a load that
/// strikes an obstacle, takes the bounded solve with the stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RopeRow<const N: usize> {
    pub load: usize,
    pub mass: f64,
    pub row: SVector<f64, N>,
    pub load_row: Vector3<f64>,
    pub push: SVector<f64, N>,
    pub load_push: Vector3<f64>,
    /// The rate of lengthening that takes the rope back to its length by the
    /// step's end (m/s; zero when it is exactly taut).
    pub rhs: f64,
}

impl<const N: usize> RopeRow<N> {
    /// The rope's rows with its tension along the midpoint rows themselves.
    fn symmetric(&self) -> Self {
        RopeRow {
            push: self.row,
            load_push: self.load_row,
            ..*self
        }
    }

    /// The rope as a stop of the bounded solve (along its own rows).
    fn stop(&self) -> Stop<N> {
        Stop {
            row: self.row,
            rhs: -self.rhs,
            sides: [
                Some(Side {
                    mover: self.load,
                    row: self.load_row,
                    tangent: Vector3::zeros(),
                }),
                None,
            ],
            ..Stop::NONE
        }
    }

    /// How fast the rope lengthens beyond `rhs` at cobot velocity `v` and load
    /// velocity `u` (positive: it would stretch).
    fn stretch(&self, v: &SVector<f64, N>, u: &Vector3<f64>) -> f64 {
        self.load_row.dot(u) - self.row.dot(v) - self.rhs
    }
}

/// The CVTs, the stops and a rope in one solve, from the free velocities `v`
/// and `movers` (the load's among them). A taut rope first: the load's velocity
/// follows from the cobot's through the rope's row, `u = u_free - load_push
/// lambda / m` with `lambda = k stretch(v, u_free)`, `k = m / (load_row .
/// load_push)`, so the cobot sees the mass matrix `M + k push row^T` and the
/// free velocity that gives, and the CVTs' exact solve (or their bounded one
/// with the stops) runs on that: a direct solve, whatever the load's mass
/// against the cobot's (Gauss-Seidel across a heavy load and a light carrier
/// would crawl). A step that skids takes the rope along its own rows, whose
/// mass matrix is symmetric. A tension that would push means the rope is
/// slack: the step without it, unless the load would then pass the rope's
/// length; and a load that touches an obstacle needs its own rows: then the
/// rope is a stop of the bounded solve. Returns the projection, with
/// `rope` the tension's impulse, and the cobot's row it acted along.
fn solve_with_rope<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    mass: &SMatrix<f64, N, N>,
    rope: &RopeRow<N>,
    stops: &[Stop<N>],
    v: &mut SVector<f64, N>,
    stop_impulse: &mut [f64],
    movers: &mut [Mover],
) -> Result<(Projection<C>, SVector<f64, N>), crate::plant::StepError> {
    let v_free = *v;
    let u_free = movers[rope.load].velocity;
    let held = Held::of(movers);
    let touches_load = stops
        .iter()
        .any(|s| s.sides.iter().flatten().any(|side| side.mover == rope.load));
    if !touches_load {
        // Rows taken apart only together with the CVTs' (the first step from
        // rest takes each at its own midpoint).
        let mut r = if cvts.a == cvts.b {
            rope.symmetric()
        } else {
            *rope
        };
        loop {
            let k = r.mass / r.load_row.dot(&r.load_push);
            let m_eff = mass + r.push * r.row.transpose() * k;
            let Some(minv) = m_eff.try_inverse() else {
                // Rows taken apart can make it singular; along the rope's own
                // row it is positive definite.
                if r != r.symmetric() {
                    r = r.symmetric();
                    continue;
                }
                return Err(crate::plant::StepError::SingularMass {
                    load: true,
                    matrix: m_eff.to_string(),
                });
            };
            let mut w = minv * (mass * v_free + r.push * (k * (r.load_row.dot(&u_free) - r.rhs)));
            let eliminated = CvtRows {
                minv: &minv,
                ..*cvts
            };
            let mut p = project_with_stops(&eliminated, stops, None, &mut w, stop_impulse, movers);
            let lambda = k * r.stretch(&w, &u_free);
            if lambda < 0.0 {
                held.restore(movers);
                break;
            }
            if p.symmetric && r != r.symmetric() {
                // A skid: its bounded solve only takes energy out when every
                // row's impulse is along the row itself, the rope's too.
                held.restore(movers);
                r = r.symmetric();
                continue;
            }
            *v = w;
            movers[rope.load].velocity = u_free - r.load_push * (lambda / r.mass);
            p.rope = lambda;
            return Ok((p, r.push));
        }
        // Slack: the load falls free, unless that would stretch the rope.
        *v = v_free;
        let p = project_with_stops(cvts, stops, None, v, stop_impulse, movers);
        if rope.stretch(v, &movers[rope.load].velocity) <= 0.0 {
            return Ok((p, rope.row));
        }
        held.restore(movers);
        *v = v_free;
    }
    // The load touches an obstacle: the rope is a stop of the bounded solve.
    let mut all = [Stop::NONE; SOLVE_STOPS];
    let n = stops.len().min(MAX_STOPS);
    all[0] = rope.stop();
    all[1..=n].copy_from_slice(&stops[..n]);
    let mut impulses = [0.0; SOLVE_STOPS];
    let mut p = project_with_stops(cvts, &all[..=n], None, v, &mut impulses, movers);
    p.rope = impulses[0];
    stop_impulse[..n].copy_from_slice(&impulses[1..=n]);
    let mut friction = [0.0; SOLVE_STOPS];
    friction[..n].copy_from_slice(&p.friction[1..=n]);
    p.friction = friction;
    Ok((p, rope.row))
}

/// The CVTs, the stops and a rider's deck in one solve, from the free
/// velocities `v` and `movers` (the rider's among them). The rider sticking
/// first: its twist follows the cobot's, `u = rows * v`, and the grip's
/// impulse `f = M_u (u - u_free)` acts on the cobot as `-push^T f`, so the
/// cobot sees the mass matrix `M + push^T M_u rows` and the free velocity that
/// gives, and the CVTs' exact solve (or their bounded one with the stops) runs
/// on that: a direct solve, whatever the rider's mass against the cobot's. The
/// rider's own contacts must stay open in it. A step whose CVTs skid keeps the
/// rider eliminated, its grip along the rows themselves (the bounded solve is
/// then symmetric). Where the friction that needs is beyond the deck's grip,
/// or a contact of the rider's closes, the deck's rows go into the bounded
/// solve with the stops, along their own rows, where the rider slides.
/// Returns the projection and the rows the grip's reaction acted along on
/// the cobot.
fn solve_with_deck<const N: usize, const C: usize>(
    cvts: &CvtRows<'_, N, C>,
    mass: &SMatrix<f64, N, N>,
    deck: &Deck<N>,
    stops: &[Stop<N>],
    v: &mut SVector<f64, N>,
    stop_impulse: &mut [f64],
    movers: &mut [Mover],
) -> (Projection<C>, SMatrix<f64, 3, N>) {
    let rider_in = |s: &Stop<N>| {
        s.sides
            .iter()
            .flatten()
            .any(|side| side.mover == deck.mover)
    };
    // The stops without the rider's, which its own velocity, following the
    // cobot's, must leave open.
    let n = stops.len().min(SOLVE_STOPS);
    let mut others = [Stop::NONE; SOLVE_STOPS];
    for (o, s) in others.iter_mut().zip(&stops[..n]) {
        if !rider_in(s) {
            *o = *s;
        }
    }
    let v_free = *v;
    let held = Held::of(movers);
    let rider = movers[deck.mover];
    let m_u = Matrix3::from_diagonal(&rider.inverse_mass.map(|w| 1.0 / w));
    // Rows taken apart only together with the CVTs' (the first step from rest
    // takes each at its own midpoint).
    let mut push = if cvts.a == cvts.b {
        deck.rows
    } else {
        deck.push
    };
    loop {
        let m_eff = mass + push.transpose() * m_u * deck.rows;
        let Some(minv) = m_eff.try_inverse() else {
            // Rows taken apart can make it singular; along the rows
            // themselves it is positive definite.
            if push != deck.rows {
                push = deck.rows;
                continue;
            }
            break;
        };
        let mut w = minv * (mass * v_free + push.transpose() * (m_u * rider.velocity));
        let eliminated = CvtRows {
            minv: &minv,
            ..*cvts
        };
        let mut p = project_with_stops(
            &eliminated,
            &others[..n],
            None,
            &mut w,
            stop_impulse,
            movers,
        );
        if p.symmetric && push != deck.rows {
            // A skid: its bounded solve only takes energy out when every row's
            // impulse is along the row itself, the grip's too.
            held.restore(movers);
            push = deck.rows;
            continue;
        }
        let u = deck.rows * w;
        let f = m_u * (u - rider.velocity);
        movers[deck.mover].velocity = u;
        let open = stops[..n]
            .iter()
            .filter(|s| rider_in(s))
            .all(|s| s.normal_velocity(&w, movers) >= s.rhs);
        if open && f.x.hypot(f.y) <= deck.slide && f.z.abs() <= deck.spin {
            *v = w;
            p.deck = f;
            p.gripped = true;
            return (p, push);
        }
        held.restore(movers);
        break;
    }
    *v = v_free;
    (
        project_with_stops(cvts, stops, Some(deck), v, stop_impulse, movers),
        deck.rows,
    )
}

/// One constrained velocity update of a plant with generalised velocity `v`
/// ([`StepInputs`]): the free update `v += M^-1 force kick`, then the CVTs and
/// stops in one solve, and the step's energy ledger: the applied forces' work and
/// what the impulses took, both at the step's mean velocity. The kinetic energy
/// is never adjusted to the ledger; the plant measures it from its mass matrix,
/// so the residual is the step's own accuracy (docs/theory.md section 13). A
/// singular mass matrix is an error (a body without mass or inertia), never a
/// silent zero.
pub fn constrained_step<const N: usize, const C: usize>(
    inputs: &StepInputs<'_, N, C>,
    v: &mut SVector<f64, N>,
    stop_impulse: &mut [f64; MAX_STOPS],
    movers: &mut [Mover],
) -> Result<Projection<C>, crate::plant::StepError> {
    let StepInputs {
        rows: a,
        impulse_rows: b,
        mass: m,
        force: q,
        applied,
        human,
        h,
        kick,
        contacts,
        stops,
        rope,
        deck,
    } = *inputs;
    let minv = m
        .try_inverse()
        .ok_or_else(|| crate::plant::StepError::SingularMass {
            load: false,
            matrix: m.to_string(),
        })?;
    let v_before = *v;
    *v += minv * q * kick;
    let cvts = CvtRows {
        a,
        b,
        minv: &minv,
        h,
        contacts,
    };
    // A rider's twist before the solve: no force acts on it in the floor plane
    // but the solve's, so its kinetic energy changes by what the solve did.
    let rider = deck.map(|d| (movers[d.mover].velocity, movers[d.mover].inverse_mass));
    let mut deck_push = SMatrix::<f64, 3, N>::zeros();
    // A cobot carries one payload: a rope's or a deck's.
    let (mut p, pulled) = match (rope, deck) {
        (Some(r), _) => solve_with_rope(&cvts, m, r, stops, v, stop_impulse, movers)?,
        (None, Some(d)) => {
            let (p, pushed) = solve_with_deck(&cvts, m, d, stops, v, stop_impulse, movers);
            deck_push = pushed;
            (p, SVector::zeros())
        }
        (None, None) => (
            project_with_stops(&cvts, stops, None, v, stop_impulse, movers),
            SVector::zeros(),
        ),
    };
    let mean = 0.5 * (v_before + *v);
    p.work = kick * applied.dot(&mean);
    p.human_work = kick * human.dot(&mean);
    // A rope's tension on the cobot is work done on it by the load, as the
    // person's force is; the load's own energy is measured from its motion.
    p.work += p.rope * pulled.dot(&mean);
    // What the constraints took is the work of their impulses at the step's mean
    // velocity (for a constant mass matrix the kinetic energy changes by each
    // impulse times the mean of the velocities before and after). Nothing sets
    // the energy: the ledger's residual is the step's own accuracy.
    let mut impulse = if p.symmetric { a } else { b }.transpose() * p.impulse;
    for ((s, normal), along) in stops.iter().zip(stop_impulse.iter()).zip(p.friction.iter()) {
        impulse += s.row * *normal + s.tangent * *along;
    }
    p.dissipated = -impulse.dot(&mean);
    // A rider is part of what the cobot carries: the deck's reaction on the
    // cobot is one of its constraints, and the impulses on the rider (the deck's,
    // an obstacle's) take what its kinetic energy lost. Its mass matrix in twist
    // coordinates at its centre is constant, so that is its impulse times its
    // mean twist, exactly.
    if let (Some(d), Some((before, w))) = (deck, rider) {
        p.dissipated += p.deck.dot(&(deck_push * mean));
        let after = movers[d.mover].velocity;
        let kinetic = |u: &Vector3<f64>| 0.5 * u.dot(&u.component_div(&w));
        p.dissipated -= kinetic(&after) - kinetic(&before);
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    /// The disc's minimum against a brute search of the circle: for random
    /// positive definite `W` and points outside the disc, `onto_disc` lies on
    /// the circle, meets the optimality condition `W (f - g) = -mu f`, `mu >=
    /// 0`, and no point of 100 000 round the circle is lower; inside, `g`
    /// itself; a zero bound, zero.
    #[test]
    fn onto_disc_is_the_least_energy_point_of_the_disc() {
        let mut rng = crate::rng::SplitMix::new(11);
        for _ in 0..200 {
            let a = Matrix2::new(rng.normal(), rng.normal(), rng.normal(), rng.normal());
            let w = a * a.transpose() + Matrix2::identity() * 0.01;
            let g = Vector2::new(rng.normal(), rng.normal()) * 3.0;
            let bound = 0.1 + rng.unit();
            let f = onto_disc(&w, g, bound);
            let energy = |f: &Vector2<f64>| 0.5 * (f - g).dot(&(w * (f - g)));
            if g.norm() <= bound {
                assert_eq!(f, g);
                continue;
            }
            assert!(
                (f.norm() - bound).abs() < 1e-12 * bound,
                "|f| {} of {bound}",
                f.norm()
            );
            let r = w * (f - g);
            // Along -f: no part across it, and a non-negative multiplier.
            assert!(
                r.perp(&f).abs() < 1e-9 * r.norm().max(1.0),
                "{r} against {f}"
            );
            assert!(r.dot(&f) <= 1e-12, "multiplier {}", -r.dot(&f));
            let least = (0..100_000)
                .map(|k| {
                    let t = k as f64 * std::f64::consts::TAU / 100_000.0;
                    energy(&(Vector2::new(t.cos(), t.sin()) * bound))
                })
                .fold(f64::INFINITY, f64::min);
            assert!(energy(&f) <= least + 1e-12 * least.max(1.0));
        }
        assert_eq!(
            onto_disc(&Matrix2::identity(), Vector2::new(1.0, 1.0), 0.0),
            Vector2::zeros()
        );
    }

    fn rigid(mu: f64) -> [Contact; 3] {
        [Contact {
            mu,
            normal: 50.0,
            creep: 0.0,
        }; 3]
    }

    /// Scooter-like rows: three wheels at the corners of a triangle, steered at
    /// `phi`, as rows of `(v_x, v_y, omega)` at the centre.
    fn wheel_rows(phi: [f64; 3]) -> SMatrix<f64, 3, 3> {
        let at = [(0.3, 0.0), (-0.15, 0.26), (-0.15, -0.26)];
        SMatrix::<f64, 3, 3>::from_fn(|i, j| {
            let (x, y) = at[i];
            // The wheel's lateral direction n = (-sin, cos); its point moves at
            // (v_x - omega y, v_y + omega x).
            let (s, c) = phi[i].sin_cos();
            [-s, c, s * y + c * x][j]
        })
    }

    /// One 1 ms step from `v` under the applied force `q` (all of it the
    /// person's), the CVT rows `(a, b)`, without stops.
    fn step_of<const N: usize, const C: usize>(
        (a, b): &(SMatrix<f64, C, N>, SMatrix<f64, C, N>),
        m: &SMatrix<f64, N, N>,
        q: &SVector<f64, N>,
        contacts: &[Contact; C],
        rope: Option<&RopeRow<N>>,
        v: &mut SVector<f64, N>,
        movers: &mut [Mover],
    ) -> Projection<C> {
        let inputs = StepInputs {
            rows: a,
            impulse_rows: b,
            mass: m,
            force: q,
            applied: q,
            human: q,
            h: 1e-3,
            kick: 1e-3,
            contacts,
            stops: &[],
            rope,
            deck: None,
        };
        constrained_step(&inputs, v, &mut [0.0; MAX_STOPS], movers).unwrap()
    }

    /// The step keeps its momentum balance: `M (v+ - v-)` is the applied
    /// impulse plus the constraints' impulses along the rows they act on, and
    /// nothing rescales the velocity afterwards (the energy is what that gives).
    #[test]
    fn a_step_changes_the_momentum_by_the_impulses_it_reports_and_nothing_else() {
        let m = Matrix3::from_diagonal(&Vector3::new(20.0, 20.0, 0.6));
        let mut rng = crate::rng::SplitMix::new(7);
        for _ in 0..200 {
            let phi = [0.0; 3].map(|_: f64| 0.6 * rng.normal());
            let turn = 0.02 * rng.normal();
            let a = wheel_rows(phi.map(|p| p + turn));
            let b = (wheel_rows(phi) + a) * 0.5;
            let q = Vector3::new(30.0 * rng.normal(), 30.0 * rng.normal(), rng.normal());
            let contacts = [Contact {
                mu: 0.8,
                normal: 60.0,
                creep: 1e-4,
            }; 3];
            let v0 = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let mut v = v0;
            let p = step_of(&(a, b), &m, &q, &contacts, None, &mut v, &mut []);
            let along = if p.symmetric { a } else { b };
            let balance = m * (v - v0) - (q * 1e-3 + along.transpose() * p.impulse);
            assert!(balance.amax() < 1e-12, "{balance}");
            // The rows hold to the creep's slip, `A v = -creep f`, or skid.
            for (i, c) in contacts.iter().enumerate() {
                let want = -c.creep * p.impulse[i] / 1e-3;
                assert!(
                    p.skid[i] || (p.slip[i] - want).abs() < 1e-9,
                    "{} vs {want}",
                    p.slip[i]
                );
            }
            // The ledger: the kinetic energy changes by the work less what was taken.
            let de = 0.5 * v.dot(&(m * v)) - 0.5 * v0.dot(&(m * v0));
            assert!((de - (p.work - p.dissipated)).abs() < 1e-12 * (1.0 + de.abs()));
        }
    }

    /// A cart on one CVT row with a load on a rope, over random masses (the load
    /// 1e-3 to 1e4 times the cart's), velocities and rope directions: the step
    /// changes the cart's momentum by the applied impulse, the CVT's and the
    /// rope's tension along the row it acts on, and the load's by the tension
    /// alone; the tension never pushes; a taut rope keeps its length's rate at
    /// what was asked, a slack one does not stretch.
    #[test]
    fn a_rope_step_balances_momentum_on_both_ends_and_never_pushes() {
        let mut rng = crate::rng::SplitMix::new(13);
        let (mut taut, mut slack) = (0, 0);
        for _ in 0..400 {
            let cart = 5.0 + 20.0 * rng.unit();
            let m = nalgebra::Matrix2::from_diagonal(&nalgebra::Vector2::new(cart, 1.5 * cart));
            let load = cart * 10f64.powf(-3.0 + 7.0 * rng.unit());
            let phi = rng.normal();
            let a = SMatrix::<f64, 1, 2>::new(-phi.sin(), phi.cos());
            let b = SMatrix::<f64, 1, 2>::new(-(phi + 0.01).sin(), (phi + 0.01).cos());
            // The rope near the vertical, its last direction a little apart.
            let tilt = |rng: &mut crate::rng::SplitMix| {
                Vector3::new(0.2 * rng.normal(), 0.2 * rng.normal(), -1.0).normalize()
            };
            let (n, n_last) = (tilt(&mut rng), tilt(&mut rng));
            let n_b = (n + n_last * 0.02 + n * 0.98) * 0.5;
            let row = nalgebra::Vector2::new(n.x, n.y);
            let push = nalgebra::Vector2::new(n_b.x, n_b.y);
            let rope = RopeRow {
                load: 0,
                mass: load,
                row,
                load_row: n,
                push,
                load_push: n_b,
                rhs: 1e-3 * rng.normal(),
            };
            let mu = if rng.unit() < 0.2 { 0.01 } else { 10.0 };
            let contacts = [Contact {
                mu,
                normal: 9.81 * cart,
                creep: 1e-4,
            }];
            let q = nalgebra::Vector2::new(20.0 * rng.normal(), 20.0 * rng.normal());
            let v0 = nalgebra::Vector2::new(rng.normal(), rng.normal());
            let u_free = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let mut movers = [Mover {
                inverse_mass: Vector3::repeat(1.0 / load),
                velocity: u_free,
                ..Mover::default()
            }];
            let mut v = v0;
            let p = step_of(&(a, b), &m, &q, &contacts, Some(&rope), &mut v, &mut movers);
            let u = movers[0].velocity;
            // A skid's solve takes every row along itself, the rope's too.
            let (cvt_row, rope_push, load_push) = if p.symmetric {
                (a, row, n)
            } else {
                (b, push, n_b)
            };
            let scale = cart * (1.0 + v0.amax()) + load * (1.0 + u_free.amax());
            let cart_balance =
                m * (v - v0) - (q * 1e-3 + cvt_row.transpose() * p.impulse + rope_push * p.rope);
            assert!(cart_balance.amax() < 1e-11 * scale, "{cart_balance}");
            let load_balance = (u - u_free) * load + load_push * p.rope;
            assert!(load_balance.amax() < 1e-11 * scale, "{load_balance}");
            assert!(p.rope >= 0.0, "the rope pushed: {}", p.rope);
            let stretch = n.dot(&u) - row.dot(&v) - rope.rhs;
            if p.rope > 0.0 {
                assert!(
                    stretch.abs() < 1e-9 * (1.0 + u.amax() + v.amax()),
                    "taut, off by {stretch}"
                );
                taut += 1;
            } else {
                assert!(stretch <= 1e-12, "slack, stretching at {stretch}");
                slack += 1;
            }
        }
        assert!(taut > 50 && slack > 50, "{taut} taut, {slack} slack");
    }

    /// CVTs coupled through the body (`W = A M^-1 A^T` off-diagonal) at their
    /// friction limits only take energy out: the bounded solve from zero impulse
    /// lowers the kinetic energy the free step gave, and its result is the
    /// friction law (a row below its bound grips; one at its bound slips against
    /// its impulse).
    #[test]
    fn coupled_rows_at_their_friction_limits_only_take_energy_out() {
        let m = Matrix3::from_diagonal(&Vector3::new(20.0, 20.0, 0.6));
        let minv = m.try_inverse().unwrap();
        let mut rng = crate::rng::SplitMix::new(11);
        let mut skidded = 0;
        for _ in 0..500 {
            let phi = [0.0; 3].map(|_: f64| 1.5 * rng.normal());
            let a = wheel_rows(phi);
            let b = wheel_rows(phi.map(|p| p + 0.01));
            let contacts = [0.0; 3].map(|_: f64| Contact {
                mu: 0.8,
                normal: 5.0 + 50.0 * rng.unit(),
                creep: 0.0,
            });
            let v_free = Vector3::new(2.0 * rng.normal(), 2.0 * rng.normal(), 3.0 * rng.normal());
            let mut v = v_free;
            let p = project(
                &CvtRows {
                    a: &a,
                    b: &b,
                    minv: &minv,
                    h: 1e-3,
                    contacts: &contacts,
                },
                &mut v,
            );
            if !p.skid.iter().any(|s| *s) {
                continue;
            }
            skidded += 1;
            assert!(p.symmetric);
            let ke = |v: &Vector3<f64>| 0.5 * v.dot(&(m * v));
            assert!(
                ke(&v) <= ke(&v_free) * (1.0 + 1e-12),
                "{} > {}",
                ke(&v),
                ke(&v_free)
            );
            for (i, c) in contacts.iter().enumerate() {
                let bound = c.mu * c.normal * 1e-3;
                let slip = (a * v)[i];
                if p.skid[i] {
                    assert!(
                        p.impulse[i] * slip <= 1e-12,
                        "row {i} skids with its impulse"
                    );
                } else {
                    assert!(p.impulse[i].abs() < bound);
                    assert!(slip.abs() < 1e-9 * (1.0 + v.amax()), "row {i} slips {slip}");
                }
            }
        }
        assert!(skidded > 100, "{skidded}");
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
                b: &a,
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
                b: &a,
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
                b: &no_cvt,
                minv: &minv,
                h: 1e-3,
                contacts: &free,
            };
            let p = project_with_stops(&cvts, &[stop], None, &mut v, &mut normal, &mut []);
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
                b: &a,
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
