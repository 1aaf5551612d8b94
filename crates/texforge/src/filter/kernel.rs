//! Continuous reconstruction / low-pass kernels, in units of destination
//! texels, and their integrals over an interval (a source texel's footprint).

use std::fmt;

/// A separable filter kernel K(x), x in destination texels, even in x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    /// 1 on |x| < 1/2: each output averages exactly its footprint.
    Box,
    /// 1 - |x| on |x| < 1 (bilinear).
    Tent,
    /// Windowed sinc: sinc(pi x s) * I0(a sqrt(1 - (x/w)^2)) / I0(a) on |x| < w.
    Kaiser { width: f64, alpha: f64, stretch: f64 },
    /// sinc(x) sinc(x/3) on |x| < 3.
    Lanczos3,
    /// Mitchell-Netravali cubic, B = C = 1/3, on |x| < 2.
    Mitchell,
}

/// NVIDIA Texture Tools' defaults: width 3, alpha 4, stretch 1.
pub const KAISER_DEFAULT: Kernel = Kernel::Kaiser { width: 3.0, alpha: 4.0, stretch: 1.0 };

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Kernel::Box => write!(f, "box"),
            Kernel::Tent => write!(f, "tent"),
            Kernel::Kaiser { width, alpha, stretch } => write!(f, "kaiser(w={width}, a={alpha}, s={stretch})"),
            Kernel::Lanczos3 => write!(f, "lanczos3"),
            Kernel::Mitchell => write!(f, "mitchell"),
        }
    }
}

/// Modified Bessel function of the first kind, order 0 (power series; it
/// converges fast for the alphas a Kaiser window uses).
pub fn bessel_i0(x: f64) -> f64 {
    let q = x * x / 4.0;
    let (mut sum, mut term, mut k) = (1.0, 1.0, 1.0);
    loop {
        term *= q / (k * k);
        sum += term;
        if term < sum * 1e-17 {
            return sum;
        }
        k += 1.0;
    }
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-9 { 1.0 - x * x / 6.0 } else { x.sin() / x }
}

/// 8-point Gauss-Legendre nodes and weights on [-1, 1].
const GL_NODES: [f64; 4] =
    [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
const GL_WEIGHTS: [f64; 4] =
    [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];

impl Kernel {
    /// Check the parameters.
    ///
    /// # Errors
    /// [`crate::Error::Parameter`] naming the parameter out of range.
    pub fn check(&self) -> crate::Result<()> {
        use crate::Error;
        if let Kernel::Kaiser { width, alpha, stretch } = *self {
            if !(width.is_finite() && width > 0.0 && width <= 64.0) {
                return Err(Error::parameter("kaiser_width", "in (0, 64]", width));
            }
            if !(alpha.is_finite() && (0.0..=100.0).contains(&alpha)) {
                return Err(Error::parameter("kaiser_alpha", "in [0, 100]", alpha));
            }
            if !(stretch.is_finite() && stretch > 0.0 && stretch <= 16.0) {
                return Err(Error::parameter("kaiser_stretch", "in (0, 16]", stretch));
            }
        }
        Ok(())
    }

    /// Half-width of the support: K(x) = 0 for |x| >= support.
    #[must_use]
    pub fn support(&self) -> f64 {
        match *self {
            Kernel::Box => 0.5,
            Kernel::Tent => 1.0,
            Kernel::Kaiser { width, .. } => width,
            Kernel::Lanczos3 => 3.0,
            Kernel::Mitchell => 2.0,
        }
    }

    /// K(x).
    #[must_use]
    pub fn eval(&self, x: f64) -> f64 {
        let ax = x.abs();
        match *self {
            Kernel::Box => {
                if ax < 0.5 {
                    1.0
                } else if ax == 0.5 {
                    0.5
                } else {
                    0.0
                }
            }
            Kernel::Tent => (1.0 - ax).max(0.0),
            Kernel::Kaiser { width, alpha, stretch } => {
                let t = x / width;
                if t * t >= 1.0 {
                    return 0.0;
                }
                sinc(std::f64::consts::PI * x * stretch) * bessel_i0(alpha * (1.0 - t * t).sqrt()) / bessel_i0(alpha)
            }
            Kernel::Lanczos3 => {
                if ax >= 3.0 {
                    0.0
                } else {
                    let px = std::f64::consts::PI * x;
                    sinc(px) * sinc(px / 3.0)
                }
            }
            Kernel::Mitchell => {
                const B: f64 = 1.0 / 3.0;
                const C: f64 = 1.0 / 3.0;
                if ax < 1.0 {
                    ((12.0 - 9.0 * B - 6.0 * C) * ax * ax * ax
                        + (-18.0 + 12.0 * B + 6.0 * C) * ax * ax
                        + (6.0 - 2.0 * B))
                        / 6.0
                } else if ax < 2.0 {
                    ((-B - 6.0 * C) * ax * ax * ax
                        + (6.0 * B + 30.0 * C) * ax * ax
                        + (-12.0 * B - 48.0 * C) * ax
                        + (8.0 * B + 24.0 * C))
                        / 6.0
                } else {
                    0.0
                }
            }
        }
    }

    /// The integral of K over [a, b] (a <= b). Box and tent in closed form;
    /// the others by 8-point Gauss-Legendre on each piece between the
    /// kernel's breakpoints (integers, and +-support), which is exact for the
    /// Mitchell cubics and accurate to ~1e-14 for the smooth windowed sincs
    /// over the (at most one destination texel long) footprints used here.
    #[must_use]
    pub fn integrate(&self, a: f64, b: f64) -> f64 {
        let s = self.support();
        let (a, b) = (a.max(-s), b.min(s));
        if a >= b {
            return 0.0;
        }
        match self {
            Kernel::Box => b - a,
            Kernel::Tent => {
                // antiderivative of 1 - |x| on [-1, 1]: x - x|x|/2
                let f = |x: f64| x - x * x.abs() / 2.0;
                f(b) - f(a)
            }
            _ => {
                let mut total = 0.0;
                let mut lo = a;
                while lo < b {
                    let hi = (lo.floor() + 1.0).min(b);
                    let (m, h) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
                    let mut acc = 0.0;
                    for (n, w) in GL_NODES.iter().zip(GL_WEIGHTS) {
                        acc += w * (self.eval(m - h * n) + self.eval(m + h * n));
                    }
                    total += acc * h;
                    lo = hi;
                }
                total
            }
        }
    }
}
