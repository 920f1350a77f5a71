//! Hyper-dual numbers `a + b e1 + c e2 + d e1 e2` (`e1^2 = e2^2 = 0`): one
//! evaluation seeded with `e1 = u`, `e2 = v` carries the directional
//! derivatives `Df u`, `Df v` and the mixed second derivative `u^T D^2 f v`
//! (Fike and Alonso, 2011), exact to rounding; the serial chain's walk
//! computes its second-derivative term in them.

use std::ops::{Add, Mul, Neg, Sub};

/// `re + e1 d1 + e2 d2 + e1 e2 d12`, exact to rounding in all four parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HyperDual {
    pub re: f64,
    pub d1: f64,
    pub d2: f64,
    pub d12: f64,
}

impl HyperDual {
    pub const fn constant(re: f64) -> Self {
        HyperDual {
            re,
            d1: 0.0,
            d2: 0.0,
            d12: 0.0,
        }
    }

    /// `g(self)` for a scalar function with `g(a), g'(a), g''(a)` given.
    #[inline]
    fn chain(self, g: f64, dg: f64, ddg: f64) -> Self {
        HyperDual {
            re: g,
            d1: dg * self.d1,
            d2: dg * self.d2,
            d12: dg * self.d12 + ddg * self.d1 * self.d2,
        }
    }

    #[inline]
    pub fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c, -s)
    }

    #[inline]
    pub fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s, -c)
    }

    /// `atan2(self, x)`: the angle of the point `(x, self)`. Along `e`:
    /// `(x y_e - y x_e) / r^2`; the mixed part differentiates that quotient once
    /// more along `e2`.
    #[inline]
    pub fn atan2(self, x: HyperDual) -> Self {
        let y = self;
        let r2 = x * x + y * y;
        let inv = 1.0 / r2.re;
        let top1 = x.re * y.d1 - y.re * x.d1;
        let top2 = x.re * y.d2 - y.re * x.d2;
        let dtop1 = x.d2 * y.d1 + x.re * y.d12 - y.d2 * x.d1 - y.re * x.d12;
        HyperDual {
            re: y.re.atan2(x.re),
            d1: top1 * inv,
            d2: top2 * inv,
            d12: dtop1 * inv - top1 * r2.d2 * inv * inv,
        }
    }
}

impl Add for HyperDual {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        HyperDual {
            re: self.re + o.re,
            d1: self.d1 + o.d1,
            d2: self.d2 + o.d2,
            d12: self.d12 + o.d12,
        }
    }
}

impl Sub for HyperDual {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}

impl Neg for HyperDual {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        HyperDual {
            re: -self.re,
            d1: -self.d1,
            d2: -self.d2,
            d12: -self.d12,
        }
    }
}

impl Mul for HyperDual {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        HyperDual {
            re: self.re * o.re,
            d1: self.re * o.d1 + self.d1 * o.re,
            d2: self.re * o.d2 + self.d2 * o.re,
            d12: self.re * o.d12 + self.d1 * o.d2 + self.d2 * o.d1 + self.d12 * o.re,
        }
    }
}

impl Mul<f64> for HyperDual {
    type Output = Self;
    #[inline]
    fn mul(self, k: f64) -> Self {
        HyperDual {
            re: self.re * k,
            d1: self.d1 * k,
            d2: self.d2 * k,
            d12: self.d12 * k,
        }
    }
}

/// What the chain's walk computes in: plain numbers for the pose and the
/// geometric Jacobian, hyper-dual numbers for the second-derivative term.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Mul<f64, Output = Self>
{
    fn constant(x: f64) -> Self;
    fn sin_cos(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline]
    fn constant(x: f64) -> Self {
        x
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
}

impl Real for HyperDual {
    #[inline]
    fn constant(x: f64) -> Self {
        HyperDual::constant(x)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::tests::lcg;

    /// Each operation's parts against central differences of a composite
    /// `g(t) = atan2(y sin x + 2, x cos y - y) * x` along `(x, y) = a + t u`
    /// (`d1`, with `e2` along `w`: `d2`, and the mixed `d12`), at 500 points.
    #[test]
    fn hyper_dual_parts_match_central_differences() {
        let g = |x: HyperDual, y: HyperDual| {
            ((y * x.sin() + HyperDual::constant(2.0)).atan2(x * y.cos() - y)) * x
        };
        let plain = |x: f64, y: f64| ((y * x.sin() + 2.0).atan2(x * y.cos() - y)) * x;
        let mut seed = 5;
        let mut compared = 0;
        for _ in 0..500 {
            let (a, b) = (1.5 * lcg(&mut seed), 1.5 * lcg(&mut seed));
            let (u, v) = (lcg(&mut seed), lcg(&mut seed));
            let (p, r) = (lcg(&mut seed), lcg(&mut seed));
            let x = HyperDual {
                re: a,
                d1: u,
                d2: p,
                d12: 0.0,
            };
            let y = HyperDual {
                re: b,
                d1: v,
                d2: r,
                d12: 0.0,
            };
            let out = g(x, y);
            let at = |s: f64, t: f64| plain(a + s * u + t * p, b + s * v + t * r);
            let h = 1e-5;
            let d1 = (at(h, 0.0) - at(-h, 0.0)) / (2.0 * h);
            let d2 = (at(0.0, h) - at(0.0, -h)) / (2.0 * h);
            let k = 1e-4;
            let d12 = (at(k, k) - at(k, -k) - at(-k, k) + at(-k, -k)) / (4.0 * k * k);
            assert!((out.re - at(0.0, 0.0)).abs() < 1e-14);
            assert!(
                (out.d1 - d1).abs() < 1e-7 * (1.0 + d1.abs()),
                "{out:?} {d1}"
            );
            assert!(
                (out.d2 - d2).abs() < 1e-7 * (1.0 + d2.abs()),
                "{out:?} {d2}"
            );
            assert!(
                (out.d12 - d12).abs() < 1e-5 * (1.0 + d12.abs()),
                "{out:?} {d12}"
            );
            compared += 1;
        }
        assert_eq!(compared, 500);
    }
}
