//! The registry of a run's columns: each column's name, unit, meaning, which runs
//! have it and where its cells come from. The CSV's header and its rows, and the
//! table in docs/columns.md, are all read from [`COLUMNS`], so a header and its
//! rows cannot disagree and the docs cannot fall behind (a test holds the table
//! to this list).

use crate::sim::StepRow;

/// Which runs have a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Presence {
    /// Every run.
    Always,
    /// Runs on the physics plant.
    Physics,
    /// Physics runs among real obstacles.
    Obstacles,
    /// Physics runs of a mechanism with end stops or joint limits.
    Stops,
    /// Physics runs with a payload of this kind.
    Payload(PayloadColumn),
    /// Physics runs with a person who reacts (`operator.kind = "human"`).
    Human,
}

/// How many cells a column takes, and how they are named.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// One cell, named as the column.
    Once,
    /// One a task coordinate: the name with `<coordinate>` replaced by each.
    Coordinate,
    /// One a task coordinate, a force along a position (`f` + coordinate) or a
    /// torque about the vertical along the heading `theta` (`tz`).
    Wrench,
    /// One a CVT: the name with `<i>` replaced by each CVT's index.
    Cvt,
}

/// A suspended load's or a box payload's column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PayloadColumn {
    /// `payload_swing`: the rope's angle from the vertical.
    Swing,
    /// `payload_slide`: how far the box slid on the deck.
    Slide,
}

/// One column of the run's CSV.
#[derive(Clone, Copy, Debug)]
pub struct Column {
    /// The name, or for a repeated column its pattern (`ref_<coordinate>`, `phi_<i>`).
    pub name: &'static str,
    pub repeat: Repeat,
    /// The unit, in words (`m`, `rad/s`, `task units`, `-` for a count or code).
    pub unit: &'static str,
    pub meaning: &'static str,
    pub presence: Presence,
    /// The recording's time-series entity that plots it (`plots/error`), if one
    /// does, and in which runs: the recording's series are read from it, and a
    /// test holds the default layout's views to it.
    pub plot: Option<(&'static str, Shown)>,
    field: Field,
}

/// Where a column's cells come from in a [`StepRow`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Field {
    Step,
    Time,
    S,
    Sp,
    Dsp,
    Config,
    Reference,
    ErrorNorm,
    Error,
    Distance,
    PlanarDistance,
    Steering,
    SteeringRate,
    MeasuredSteeringRate,
    Speed,
    Alignment,
    Disagreement,
    Mode,
    Fixture,
    Penetration,
    Slip,
    Force,
    Skid,
    Wrench,
    KineticEnergy,
    Contacts,
    ContactForce,
    Clearance,
    StopForce,
    PayloadSwing,
    PayloadSlide,
    HandX,
    HandY,
    IntentX,
    IntentY,
    PathError,
    HumanPower,
    HumanWork,
    PassivityMargin,
}

impl Field {
    /// Cell `k` of this field in a row (`k` indexes a coordinate or a CVT).
    #[inline]
    fn value<const N: usize, const C: usize>(self, r: &StepRow<N, C>, k: usize) -> f64 {
        let p = &r.plant;
        match self {
            Field::Step => r.step as f64,
            Field::Time => r.time,
            Field::S => r.s,
            Field::Sp => r.sp,
            Field::Dsp => r.dsp,
            Field::Config => r.config[k],
            Field::Reference => r.reference[k],
            Field::ErrorNorm => r.error.norm(),
            Field::Error => r.error[k],
            Field::Distance => r.distance,
            Field::PlanarDistance => r.planar_distance,
            Field::Steering => r.steering[k],
            Field::SteeringRate => r.steering_rate[k],
            Field::MeasuredSteeringRate => p.steering_rate[k],
            Field::Speed => r.speed,
            Field::Alignment => r.alignment,
            Field::Disagreement => p.disagreement,
            Field::Mode => r.mode.code(),
            Field::Fixture => r.mode.fixture(),
            Field::Penetration => r.penetration,
            Field::Slip => p.slip[k],
            Field::Force => p.force[k],
            Field::Skid => p.skid[k],
            Field::Wrench => p.wrench[k],
            Field::KineticEnergy => p.kinetic_energy,
            Field::Contacts => p.contacts,
            Field::ContactForce => p.contact_force,
            Field::Clearance => p.clearance,
            Field::StopForce => p.stop_force,
            Field::PayloadSwing => p.payload_swing,
            Field::PayloadSlide => p.payload_slide,
            Field::HandX => r.hand.point[0],
            Field::HandY => r.hand.point[1],
            Field::IntentX => r.hand.intent[0],
            Field::IntentY => r.hand.intent[1],
            Field::PathError => r.hand.path_error,
            Field::HumanPower => r.hand.power,
            Field::HumanWork => r.energy_in,
            Field::PassivityMargin => r.passivity_margin,
        }
    }
}

const fn column(
    name: &'static str,
    repeat: Repeat,
    unit: &'static str,
    presence: Presence,
    field: Field,
    meaning: &'static str,
) -> Column {
    Column {
        name,
        repeat,
        unit,
        meaning,
        presence,
        plot: None,
        field,
    }
}

/// In which runs a column that has a plot is plotted: where it can change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shown {
    /// Every run that has the column.
    Always,
    /// Runs with virtual fixtures (a wall's penetration).
    Fixtures,
    /// Runs with fixtures or faults (the mode: fixtures switch it, the
    /// supervisor holds).
    Switching,
    /// Runs with faults (the CVTs' disagreement the supervisor watches).
    Faults,
}

impl Column {
    /// The same column, plotted under `entity` in every run that has it.
    const fn plotted(self, entity: &'static str) -> Column {
        self.plotted_in(entity, Shown::Always)
    }

    /// The same column, plotted under `entity` in the runs `shown` says.
    const fn plotted_in(self, entity: &'static str, shown: Shown) -> Column {
        Column {
            plot: Some((entity, shown)),
            ..self
        }
    }
}

use Presence::{Always, Human, Obstacles, Physics};
use Repeat::{Coordinate, Cvt, Once};

/// Every column a run's CSV can have, in the order they are written.
pub const COLUMNS: &[Column] = &[
    column("step", Once, "-", Always, Field::Step, "the integration step (an integer)"),
    column("t", Once, "s", Always, Field::Time, "simulated time"),
    column("s", Once, "task units", Always, Field::S, "pathlength travelled, `integral of abs(s_dot) dt`"),
    column("sp", Once, "task units", Always, Field::Sp, "the reference pathlength `s_p` on the planned path (with fixtures, the active wall's or guide's; 0 in free mode)").plotted("plots/path"),
    column("dsp", Once, "-", Always, Field::Dsp, "the reference's rate `s_p' = ds_p/ds` (0 in free mode)").plotted("plots/path"),
    column("<coordinate>", Coordinate, "m or rad", Always, Field::Config, "the task coordinates `R` (`x`, `y`; `theta` for Scooter and a planar arm with its heading; `z` for a SCARA arm)"),
    column("ref_<coordinate>", Coordinate, "m or rad", Always, Field::Reference, "the reference point `R_p(s_p)` (in free mode the closest point of `path`)"),
    column("err_norm", Once, "task units", Always, Field::ErrorNorm, "`abs(dR)`, `dR = R - R_p(s_p)`").plotted("plots/error"),
    column("err_<coordinate>", Coordinate, "m or rad", Always, Field::Error, "the components of `dR`").plotted("plots/error"),
    column("distance", Once, "task units", Always, Field::Distance, "from `R` to the closest point of the planned path"),
    column("planar_distance", Once, "m", Always, Field::PlanarDistance, "the same in the floor plane (at Scooter's chassis reference point)"),
    column("phi_<i>", Cvt, "rad", Always, Field::Steering, "each CVT's steering angle").plotted("plots/steering/phi"),
    column("phi_rate_<i>", Cvt, "rad/s", Always, Field::SteeringRate, "each CVT's commanded steering rate").plotted("plots/steering/rate"),
    column("phi_rate_measured_<i>", Cvt, "rad/s", Always, Field::MeasuredSteeringRate, "each servo's steering rate at the end of the step").plotted("plots/steering/rate_measured"),
    column("speed", Once, "task units/s", Always, Field::Speed, "signed speed along the allowed direction `T` (kinematic plant: the operator's, negative while rolling backwards; physics plant: `T` turns with the motion at a reversal, so it is positive but for the residue of a stop)").plotted("plots/path"),
    column("alignment", Once, "-", Always, Field::Alignment, "`T . T_p` (in free mode the cosine between the motion and the free body's acceleration)"),
    column("disagreement", Once, "-", Always, Field::Disagreement, "the CVTs' disagreement on one allowed motion: the smallest singular value of their rows (docs/theory.md section 5)").plotted_in("plots/disagreement", Shown::Faults),
    column("mode", Once, "-", Always, Field::Mode, "0 following the path, 1 the supervisor holding the steering, 2 free mode, 3 on a wall, 4 on a guide").plotted_in("plots/mode", Shown::Switching),
    column("fixture", Once, "-", Always, Field::Fixture, "the active wall's or guide's index, -1 for none").plotted_in("plots/mode", Shown::Switching),
    column("penetration", Once, "m", Always, Field::Penetration, "how deep the true configuration is inside a forbidden region (0 outside)").plotted_in("plots/penetration", Shown::Fixtures),
    column("slip_<i>", Cvt, "m/s", Physics, Field::Slip, "each CVT's lateral slip speed at its contact, at the pose the row reports").plotted("plots/slip"),
    column("force_<i>", Cvt, "N", Physics, Field::Force, "each CVT's constraint force").plotted("plots/force"),
    column("skid_<i>", Cvt, "-", Physics, Field::Skid, "1 while the CVT's friction limit holds it (it skids), else 0"),
    column("f<coordinate>", Repeat::Wrench, "N or N m", Physics, Field::Wrench, "the person's generalised force: `fx`, `fy` (`fz` for a SCARA arm), and `tz` about the vertical for a task with a heading"),
    column("kinetic_energy", Once, "J", Physics, Field::KineticEnergy, "the cobot's kinetic energy").plotted("plots/kinetic_energy"),
    column("contact", Once, "-", Obstacles, Field::Contacts, "obstacles touching the cobot"),
    column("contact_force", Once, "N", Obstacles, Field::ContactForce, "their total normal force on the cobot").plotted("plots/contact/force"),
    column("clearance", Once, "m", Obstacles, Field::Clearance, "the least distance between the cobot's shapes and any obstacle").plotted("plots/contact/clearance"),
    column("stop_force", Once, "N", Presence::Stops, Field::StopForce, "the force the end stops or joint limits carry (the jib's cart at the pivot or at the boom's end); 0 off them"),
    column("payload_swing", Once, "rad", Presence::Payload(PayloadColumn::Swing), Field::PayloadSwing, "a suspended load's rope angle from the vertical").plotted("plots/payload"),
    column("payload_slide", Once, "m", Presence::Payload(PayloadColumn::Slide), Field::PayloadSlide, "how far a box payload is from where it started on the deck (chassis frame; off the deck it goes on counting)").plotted("plots/payload"),
    column("hand_x", Once, "m", Human, Field::HandX, "the handle, where the person's hand holds it"),
    column("hand_y", Once, "m", Human, Field::HandY, "the same, y"),
    column("intent_x", Once, "m", Human, Field::IntentX, "where the hand means to be (the minimum-jerk intent)"),
    column("intent_y", Once, "m", Human, Field::IntentY, "the same, y"),
    column("path_error", Once, "m", Human, Field::PathError, "from the handle to the intended path"),
    column("human_power", Once, "W", Human, Field::HumanPower, "the person's force times the handle's velocity"),
    column("human_work", Once, "J", Human, Field::HumanWork, "the person's work on the cobot since the start"),
    column("passivity_margin", Once, "J", Human, Field::PassivityMargin, "that work less the energy the cobot and what it carries or pushes gained (docs/theory.md section 12)"),
];

/// What a run's CSV holds: its task coordinates and CVTs, and which of the
/// optional groups of [`COLUMNS`] it has.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    pub coordinates: Vec<&'static str>,
    pub cvts: usize,
    /// Add the physics plant's columns.
    pub physics: bool,
    /// Add the columns of real obstacles (contact, force, clearance).
    pub obstacles: bool,
    /// Add the column of end stops and joint limits.
    pub stops: bool,
    /// Add the payload's column.
    pub payload: Option<PayloadColumn>,
    /// Add the columns of a person who reacts (hand, intent, power, passivity).
    pub human: bool,
}

impl Columns {
    /// Whether this run has a column: every optional group is the physics plant's.
    pub fn has(&self, c: &Column) -> bool {
        match c.presence {
            Always => true,
            Physics => self.physics,
            Obstacles => self.physics && self.obstacles,
            Presence::Stops => self.physics && self.stops,
            Presence::Payload(p) => self.physics && self.payload == Some(p),
            Human => self.physics && self.human,
        }
    }

    /// The columns this run has.
    pub fn present(&self) -> impl Iterator<Item = &'static Column> + '_ {
        COLUMNS.iter().filter(|c| self.has(c))
    }

    /// Every cell's name, in order.
    pub fn names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(64);
        for c in self.present() {
            self.cells_of(c, &mut names);
        }
        names
    }

    /// A column's cells' names, appended to `out`.
    fn cells_of(&self, c: &Column, out: &mut Vec<String>) {
        match c.repeat {
            Once => out.push(c.name.to_string()),
            Coordinate => out.extend(
                self.coordinates
                    .iter()
                    .map(|x| c.name.replace("<coordinate>", x)),
            ),
            Repeat::Wrench => out.extend(self.coordinates.iter().map(|&x| match x {
                "theta" => "tz".to_string(),
                x => format!("f{x}"),
            })),
            Cvt => out.extend((0..self.cvts).map(|i| c.name.replace("<i>", &i.to_string()))),
        }
    }

    /// The recording's plots in a run with (or without) fixtures and faults:
    /// each entity it plots, with its series' names (the columns' cells) and its
    /// columns, in the order they first appear.
    pub fn plots(&self, fixtures: bool, faults: bool) -> Vec<Plot> {
        let mut plots: Vec<Plot> = Vec::new();
        for c in self.present() {
            let Some((entity, shown)) = c.plot else {
                continue;
            };
            let here = match shown {
                Shown::Always => true,
                Shown::Fixtures => fixtures,
                Shown::Switching => fixtures || faults,
                Shown::Faults => faults,
            };
            if !here {
                continue;
            }
            let i = match plots.iter().position(|p| p.entity == entity) {
                Some(i) => i,
                None => {
                    plots.push(Plot {
                        entity,
                        names: Vec::new(),
                        columns: Vec::new(),
                    });
                    plots.len() - 1
                }
            };
            self.cells_of(c, &mut plots[i].names);
            plots[i].columns.push(c);
        }
        plots
    }

    /// Appends a row's cells in the order of [`Columns::names`]. The row's own
    /// sizes are the coordinates and CVTs: a run's `Columns` are built from them.
    #[inline]
    pub fn push_values<const N: usize, const C: usize>(
        &self,
        r: &StepRow<N, C>,
        out: &mut Vec<f64>,
    ) {
        debug_assert_eq!((self.coordinates.len(), self.cvts), (N, C));
        for c in self.present() {
            c.push_values(r, out);
        }
    }
}

/// One entity of the recording's plots and the columns it plots.
#[derive(Clone, Debug)]
pub struct Plot {
    pub entity: &'static str,
    /// One a series: the columns' cells, in order.
    pub names: Vec<String>,
    pub columns: Vec<&'static Column>,
}

impl Column {
    /// Appends a row's cells of this column.
    #[inline]
    pub fn push_values<const N: usize, const C: usize>(
        &self,
        r: &StepRow<N, C>,
        out: &mut Vec<f64>,
    ) {
        match self.repeat {
            Once => out.push(self.field.value(r, 0)),
            Coordinate | Repeat::Wrench => out.extend((0..N).map(|k| self.field.value(r, k))),
            Cvt => out.extend((0..C).map(|k| self.field.value(r, k))),
        }
    }
}

/// The Markdown table of docs/columns.md: every column with its unit, meaning
/// and which runs have it.
pub fn markdown_table() -> String {
    let mut t =
        String::from("| column | unit | present | plotted | meaning |\n|---|---|---|---|---|\n");
    for c in COLUMNS {
        let present = match c.presence {
            Always => "always",
            Physics => "physics plant",
            Obstacles => "physics plant, real obstacles",
            Presence::Stops => "physics plant, end stops or joint limits",
            Presence::Payload(PayloadColumn::Swing) => "physics plant, a suspended load",
            Presence::Payload(PayloadColumn::Slide) => "physics plant, a box payload",
            Human => "physics plant, a person who reacts",
        };
        let per = match c.repeat {
            Once | Repeat::Wrench | Coordinate => "",
            Cvt => " (one a CVT)",
        };
        let plotted = match c.plot {
            None => String::new(),
            Some((e, shown)) => {
                let when = match shown {
                    Shown::Always => "",
                    Shown::Fixtures => ", with fixtures",
                    Shown::Switching => ", with fixtures or faults",
                    Shown::Faults => ", with faults",
                };
                format!("`{e}`{when}")
            }
        };
        t.push_str(&format!(
            "| `{}`{per} | {} | {present} | {plotted} | {} |\n",
            c.name, c.unit, c.meaning
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field is read by exactly one column.
    #[test]
    fn each_field_has_one_column() {
        for (i, a) in COLUMNS.iter().enumerate() {
            for b in &COLUMNS[i + 1..] {
                assert_ne!(a.field, b.field, "{} and {}", a.name, b.name);
                assert_ne!(a.name, b.name);
            }
        }
        assert_eq!(COLUMNS.len(), Field::PassivityMargin as usize + 1);
    }

    #[test]
    fn a_four_coordinate_arm_names_one_wrench_cell_a_coordinate() {
        let c = Columns {
            coordinates: vec!["x", "y", "z", "theta"],
            cvts: 3,
            physics: true,
            obstacles: false,
            stops: false,
            payload: None,
            human: false,
        };
        let names = c.names();
        let at = names.iter().position(|n| n == "fx").unwrap();
        assert_eq!(
            names[at..at + 5],
            ["fx", "fy", "fz", "tz", "kinetic_energy"]
        );
        let row = StepRow::<4, 3> {
            step: 7,
            plant: crate::plant::PlantReport {
                wrench: nalgebra::SVector::from([1.0, 2.0, 3.0, 4.0]),
                ..Default::default()
            },
            ..StepRow::zero()
        };
        let mut v = Vec::new();
        c.push_values(&row, &mut v);
        assert_eq!(v.len(), names.len());
        assert_eq!(v[0], 7.0);
        assert_eq!(v[at..at + 4], [1.0, 2.0, 3.0, 4.0]);
    }

    /// docs/columns.md shows this registry's table between its markers
    /// (`COBOT_BLESS=1` rewrites it there).
    #[test]
    fn the_docs_table_is_the_registry() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/columns.md");
        let doc = std::fs::read_to_string(path).unwrap();
        let (start, end) = (
            "<!-- columns: generated from cobot::output::columns::COLUMNS -->\n",
            "<!-- end of columns -->",
        );
        let a = doc.find(start).expect("the start marker") + start.len();
        let b = doc.find(end).expect("the end marker");
        let table = markdown_table();
        if std::env::var_os("COBOT_BLESS").is_some() {
            std::fs::write(path, format!("{}{table}{}", &doc[..a], &doc[b..])).unwrap();
            return;
        }
        assert_eq!(
            doc[a..b],
            table,
            "docs/columns.md is not the registry's table"
        );
    }
}
