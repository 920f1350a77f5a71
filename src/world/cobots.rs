//! The cobots' geometry from the `plant` (true) and `model` (the controller's
//! belief) sections.

use super::check::Check;
use super::schema::*;
use crate::cobot::{Jib, Scooter};
use nalgebra::Vector2;

pub(super) fn jib(c: &mut Check, section: &str, rho: Option<f64>, pivot: Option<[f64; 2]>) -> Jib {
    let rho = rho.unwrap_or(1.0);
    c.positive(&format!("{section}.rho"), rho);
    let p = pivot.unwrap_or([0.0, 0.0]);
    c.finite(&format!("{section}.pivot.0"), p[0]);
    c.finite(&format!("{section}.pivot.1"), p[1]);
    Jib {
        rho,
        pivot: Vector2::new(p[0], p[1]),
    }
}

pub(super) fn scooter(c: &mut Check, spec: &WorldFile) -> Scooter {
    let mut s = Scooter::default();
    if let Some(w) = &spec.plant.wheels {
        if w.len() != 3 {
            c.err(
                "plant.wheels",
                format!("Scooter has exactly 3 wheels (got {})", w.len()),
            );
            return s;
        }
        for (i, wheel) in w.iter().enumerate() {
            c.finite(&format!("plant.wheels.{i}.x"), wheel.x);
            c.finite(&format!("plant.wheels.{i}.y"), wheel.y);
            s.wheels[i] = Vector2::new(wheel.x, wheel.y);
        }
    }
    check_wheels(c, "plant.wheels", &s);
    s
}

pub(super) fn scooter_model(c: &mut Check, spec: &WorldFile, plant: &Scooter) -> Scooter {
    let mut s = plant.clone();
    if let Some(w) = &spec.model.wheels {
        // Entries set the model's wheels by index; the rest are the plant's.
        if w.len() > 3 {
            c.err(
                "model.wheels",
                format!("Scooter has exactly 3 wheels (got {})", w.len()),
            );
            return s;
        }
        for (i, wheel) in w.iter().enumerate() {
            if let Some(x) = wheel.x {
                c.finite(&format!("model.wheels.{i}.x"), x);
                s.wheels[i].x = x;
            }
            if let Some(y) = wheel.y {
                c.finite(&format!("model.wheels.{i}.y"), y);
                s.wheels[i].y = y;
            }
        }
        check_wheels(c, "model.wheels", &s);
    }
    s
}

/// Wheels that coincide or stand on one line leave the chassis free to turn about
/// that line's normal: the forward transformation loses rank.
fn check_wheels(c: &mut Check, key: &str, s: &Scooter) {
    let w = &s.wheels;
    for i in 0..3 {
        for j in (i + 1)..3 {
            if (w[i] - w[j]).norm() < 1e-3 {
                c.err(
                    &format!("{key}.{j}"),
                    format!("wheels {i} and {j} coincide (closer than 1 mm)"),
                );
                return;
            }
        }
    }
    let area2 = (w[1] - w[0]).perp(&(w[2] - w[0]));
    let size = (w[1] - w[0]).norm().max((w[2] - w[0]).norm());
    if area2.abs() < 1e-3 * size * size {
        c.err(key, "the three wheels stand on one line: the chassis could not be steered about every centre of rotation".into());
    }
}
