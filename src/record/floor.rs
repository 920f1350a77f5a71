//! The floor plan: the cobot posed in the floor plane (its body from the
//! architecture), the handle force, the fixtures' and obstacles' outlines and the
//! paths, as 2D entities under `floor`, in metres. The viewer's 2D view draws y
//! downward; `floor` carries a flip of y, so the plan reads y up.

use super::rerun::{self, TimeColumn};
use super::{Body, RerunSink};
use crate::sim::StepRow;

/// The floor view's rows, buffered like the series.
#[derive(Default)]
pub(super) struct FloorRows {
    steps: Vec<i64>,
    times: Vec<f64>,
    translations: Vec<[f32; 3]>,
    angles: Vec<f32>,
    wheel_origins: Vec<[f32; 2]>,
    wheel_vectors: Vec<[f32; 2]>,
    /// The links drawn as a strip: the jib's boom from the pivot to the cart, an
    /// arm's from the base through each joint to the end effector.
    links: Vec<Vec<[f32; 2]>>,
    force_origins: Vec<[f32; 2]>,
    force_vectors: Vec<[f32; 2]>,
    /// A payload's centre, and the line from the cobot's point to it (a rope).
    payloads: Vec<[f32; 2]>,
    ropes: Vec<[[f32; 2]; 2]>,
    /// The strongest contact with an obstacle at each row (none or one).
    contacts: Vec<[f32; 2]>,
    contact_counts: Vec<usize>,
    /// The obstacles that move: each row's rigid motion from where they started.
    moved: Vec<crate::plant::Moved>,
    /// Where a person who reacts means the hand to be.
    intents: Vec<[f32; 2]>,
}

impl<const N: usize, const C: usize> RerunSink<N, C> {
    /// Draws the real obstacles on the floor, once, in grey.
    pub fn draw_obstacles(&self, outlines: &[Vec<[f64; 2]>]) -> rerun::RecordingStreamResult<()> {
        for (i, o) in outlines.iter().enumerate() {
            let strip: Vec<[f32; 2]> = o.iter().map(|q| [q[0] as f32, q[1] as f32]).collect();
            self.rec.log_static(
                format!("floor/obstacles/{i}"),
                &rerun::LineStrips2D::new([strip])
                    .with_colors([rerun::Color::from_rgb(150, 150, 150)]),
            )?;
        }
        self.rec.log_static(
            "floor/contacts",
            &rerun::Points2D::update_fields()
                .with_colors([rerun::Color::from_rgb(230, 40, 40)])
                .with_radii([0.02]),
        )?;
        Ok(())
    }

    /// Draws the virtual fixtures on the floor, once: walls in red, guides in green.
    pub fn draw_fixtures(
        &self,
        walls: &[Vec<[f64; 2]>],
        guides: &[Vec<[f64; 2]>],
    ) -> rerun::RecordingStreamResult<()> {
        let strip = |p: &Vec<[f64; 2]>| {
            p.iter()
                .map(|q| [q[0] as f32, q[1] as f32])
                .collect::<Vec<[f32; 2]>>()
        };
        for (i, w) in walls.iter().enumerate() {
            self.rec.log_static(
                format!("floor/fixtures/walls/{i}"),
                &rerun::LineStrips2D::new([strip(w)])
                    .with_colors([rerun::Color::from_rgb(220, 60, 60)]),
            )?;
        }
        for (i, g) in guides.iter().enumerate() {
            self.rec.log_static(
                format!("floor/fixtures/guides/{i}"),
                &rerun::LineStrips2D::new([strip(g)])
                    .with_colors([rerun::Color::from_rgb(60, 180, 90)]),
            )?;
        }
        Ok(())
    }

    /// Buffers the floor view of one row: Scooter's chassis pose and wheel headings,
    /// the jib's boom and cart, or an arm's links, and the handle force.
    pub(super) fn floor(&mut self, row: &StepRow<N, C>) {
        let c = &row.config;
        let f = &mut self.floor_rows;
        f.steps.push(row.step as i64);
        f.times.push(row.time);
        let at = [c[0] as f32, c[1] as f32, 0.0];
        match &self.body {
            Body::Chassis { outline } => {
                let th = self.frame.angle(c);
                f.translations.push(at);
                f.angles.push(th as f32);
                let (s, co) = th.sin_cos();
                for (i, w) in outline.iter().enumerate() {
                    let phi = row.steering[i.min(C - 1)];
                    f.wheel_origins.push([
                        (c[0] + co * w[0] - s * w[1]) as f32,
                        (c[1] + s * w[0] + co * w[1]) as f32,
                    ]);
                    f.wheel_vectors
                        .push([(0.08 * phi.cos()) as f32, (0.08 * phi.sin()) as f32]);
                }
            }
            Body::Boom { pivot } => {
                f.links
                    .push(vec![[pivot[0] as f32, pivot[1] as f32], [at[0], at[1]]]);
                f.translations.push(at);
            }
            Body::Chain => {
                if let Some(points) = &self.chain {
                    points(c, &mut self.chain_buffer);
                    f.links.push(
                        self.chain_buffer
                            .iter()
                            .map(|p| [p[0] as f32, p[1] as f32])
                            .collect(),
                    );
                }
                f.translations.push(at);
            }
            Body::Point => f.translations.push(at),
        }
        f.moved.push(row.plant.moved);
        match row.plant.contact_point {
            Some(p) => {
                f.contacts.push([p[0] as f32, p[1] as f32]);
                f.contact_counts.push(1);
            }
            None => f.contact_counts.push(0),
        }
        if let Some(p) = row.plant.payload_position {
            let p = [p[0] as f32, p[1] as f32];
            f.payloads.push(p);
            f.ropes.push([[at[0], at[1]], p]);
        }
        if self.person {
            let i = row.hand.intent;
            f.intents.push([i[0] as f32, i[1] as f32]);
        }
        let w = &row.plant.wrench;
        f.force_origins.push([at[0], at[1]]);
        f.force_vectors
            .push([(0.01 * w[0]) as f32, (0.01 * w[1]) as f32]);
    }

    pub(super) fn flush_floor(&mut self) -> rerun::RecordingStreamResult<()> {
        let f = std::mem::take(&mut self.floor_rows);
        if f.steps.is_empty() {
            return Ok(());
        }
        let n = f.steps.len();
        let index = || {
            [
                TimeColumn::new_sequence("step", f.steps.iter().copied()),
                TimeColumn::new_duration_secs("sim_time", f.times.iter().copied()),
            ]
        };
        let rec = &self.rec;
        match &self.body {
            Body::Chassis { .. } => {
                let rotations = f.angles.iter().map(|a| {
                    rerun::RotationAxisAngle::new([0.0, 0.0, 1.0], rerun::Angle::from_radians(*a))
                });
                rec.send_columns(
                    "floor/chassis",
                    index(),
                    rerun::Transform3D::update_fields()
                        .with_many_translation(f.translations.iter().copied())
                        .with_many_rotation_axis_angle(rotations)
                        .columns_of_unit_batches()?,
                )?;
                let per = f.wheel_origins.len() / n;
                rec.send_columns(
                    "floor/wheels",
                    index(),
                    rerun::Arrows2D::update_fields()
                        .with_vectors(f.wheel_vectors.iter().copied())
                        .with_origins(f.wheel_origins.iter().copied())
                        .columns(std::iter::repeat_n(per, n))?,
                )?;
            }
            Body::Boom { .. } | Body::Chain | Body::Point => {
                // The links (the boom, or the arm's strip), then the end effector.
                let (links, point) = match &self.body {
                    Body::Boom { .. } => (Some("floor/boom"), "floor/cart"),
                    Body::Chain => (Some("floor/arm"), "floor/cobot"),
                    _ => (None, "floor/cobot"),
                };
                if let Some(entity) = links {
                    rec.send_columns(
                        entity,
                        index(),
                        rerun::LineStrips2D::update_fields()
                            .with_strips(f.links.iter().cloned())
                            .columns_of_unit_batches()?,
                    )?;
                }
                rec.send_columns(
                    point,
                    index(),
                    rerun::Points2D::update_fields()
                        .with_positions(f.translations.iter().map(|t| [t[0], t[1]]))
                        .columns_of_unit_batches()?,
                )?;
            }
        }
        // An obstacle that moves: its outline (static, where it started) carried by
        // the rigid motion that takes it to where it is.
        for k in 0..crate::plant::physics::MAX_MOVERS {
            let Some(Some((i, _))) = f.moved.first().map(|m| m[k]) else {
                continue;
            };
            let motion: Vec<[f64; 3]> = f.moved.iter().filter_map(|m| m[k].map(|x| x.1)).collect();
            if motion.len() != n {
                continue;
            }
            let rotations = motion.iter().map(|m| {
                rerun::RotationAxisAngle::new(
                    [0.0, 0.0, 1.0],
                    rerun::Angle::from_radians(m[2] as f32),
                )
            });
            rec.send_columns(
                format!("floor/obstacles/{i}"),
                index(),
                rerun::Transform3D::update_fields()
                    .with_many_translation(motion.iter().map(|m| [m[0] as f32, m[1] as f32, 0.0]))
                    .with_many_rotation_axis_angle(rotations)
                    .columns_of_unit_batches()?,
            )?;
        }
        if !f.contacts.is_empty() {
            rec.send_columns(
                "floor/contacts",
                index(),
                rerun::Points2D::update_fields()
                    .with_positions(f.contacts.iter().copied())
                    .columns(f.contact_counts.iter().copied())?,
            )?;
        }
        if f.payloads.len() == n {
            rec.send_columns(
                "floor/payload",
                index(),
                rerun::Points2D::update_fields()
                    .with_positions(f.payloads.iter().copied())
                    .columns_of_unit_batches()?,
            )?;
            if matches!(self.body, Body::Boom { .. }) {
                rec.send_columns(
                    "floor/payload/rope",
                    index(),
                    rerun::LineStrips2D::update_fields()
                        .with_strips(f.ropes.iter().copied())
                        .columns_of_unit_batches()?,
                )?;
            }
        }
        if f.intents.len() == n {
            rec.send_columns(
                "floor/intent",
                index(),
                rerun::Points2D::update_fields()
                    .with_positions(f.intents.iter().copied())
                    .columns_of_unit_batches()?,
            )?;
        }
        if self.physics {
            rec.send_columns(
                "floor/handle_force",
                index(),
                rerun::Arrows2D::update_fields()
                    .with_vectors(f.force_vectors.iter().copied())
                    .with_origins(f.force_origins.iter().copied())
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }
}
