//! Facet reflectance per channel: a constant, Schlick's approximation, or an exact conductor.
//!
//! Conductor (pbrt-v4 `FrComplex`), η = n + ik, cos θi = wi·m:
//! sin²θt = sin²θi / η², cos θt = √(1 − sin²θt) (complex, principal branch),
//! r∥ = (η cos θi − cos θt)/(η cos θi + cos θt), r⊥ = (cos θi − η cos θt)/(cos θi + η cos θt),
//! F = (|r∥|² + |r⊥|²)/2 (unpolarised light).

use serde::Serialize;

/// The facet reflectance model, one value per channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "fresnel", rename_all = "lowercase")]
pub enum Fresnel {
    /// A constant reflectance per channel.
    None {
        /// Reflectance in [0, 1], one per channel.
        reflectance: Vec<f64>,
    },
    /// Schlick's approximation with normal-incidence reflectance `f0` per channel.
    Schlick {
        /// Reflectance at normal incidence in [0, 1], one per channel.
        f0: Vec<f64>,
    },
    /// A conductor with complex index of refraction n + ik per channel.
    Conductor {
        /// The canonical preset name `eta` and `k` came from, if any.
        #[serde(skip_serializing_if = "Option::is_none")]
        preset: Option<String>,
        /// Real part n > 0, one per channel.
        eta: Vec<f64>,
        /// Extinction coefficient k >= 0, one per channel.
        k: Vec<f64>,
    },
}

/// A minimal complex number for the conductor formulas.
#[derive(Debug, Clone, Copy, PartialEq)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn scale(self, s: f64) -> C {
        C::new(self.re * s, self.im * s)
    }
    fn norm2(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
    fn div(self, o: C) -> C {
        let d = o.norm2();
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    /// Principal square root (non-negative real part).
    fn sqrt(self) -> C {
        let r = self.norm2().sqrt();
        let re = ((r + self.re) / 2.0).max(0.0).sqrt();
        let im = ((r - self.re) / 2.0).max(0.0).sqrt();
        C::new(re, if self.im < 0.0 { -im } else { im })
    }
}

/// Unpolarised Fresnel reflectance of a conductor with index `eta + i k` at `cos_i` ∈ [0, 1].
///
/// At exactly grazing incidence (cos θi = 0) every interface reflects everything; that limit is
/// returned directly, since for η = 1, k = 0 the formula is 0/0 there. The result is clamped to
/// [0, 1] (rounding can exceed 1 by an ulp for η < 1 near grazing).
pub fn conductor(cos_i: f64, eta: f64, k: f64) -> f64 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    if cos_i == 0.0 {
        return 1.0;
    }
    let e = C::new(eta, k);
    let sin2_i = 1.0 - cos_i * cos_i;
    let sin2_t = C::new(sin2_i, 0.0).div(e.mul(e));
    let cos_t = C::new(1.0, 0.0).sub(sin2_t).sqrt();
    let ci = C::new(cos_i, 0.0);
    let r_par = e.scale(cos_i).sub(cos_t).div(e.scale(cos_i).add(cos_t));
    let r_perp = ci.sub(e.mul(cos_t)).div(ci.add(e.mul(cos_t)));
    let f = (r_par.norm2() + r_perp.norm2()) / 2.0;
    if f.is_nan() { 1.0 } else { f.clamp(0.0, 1.0) }
}

/// Schlick's approximation F0 + (1 − F0)(1 − cos θ)⁵.
pub fn schlick(cos_i: f64, f0: f64) -> f64 {
    let m = (1.0 - cos_i.clamp(0.0, 1.0)).powi(5);
    f0 + (1.0 - f0) * m
}

impl Fresnel {
    /// Multiplies `w[c]` by the reflectance of channel `c` at `cos_i` = wi·m.
    #[inline]
    pub fn apply(&self, cos_i: f64, w: &mut [f64]) {
        match self {
            Fresnel::None { reflectance } => {
                for (wc, r) in w.iter_mut().zip(reflectance) {
                    *wc *= r;
                }
            }
            Fresnel::Schlick { f0 } => {
                for (wc, &f) in w.iter_mut().zip(f0) {
                    *wc *= schlick(cos_i, f);
                }
            }
            Fresnel::Conductor { eta, k, .. } => {
                for ((wc, &n), &kk) in w.iter_mut().zip(eta).zip(k) {
                    *wc *= conductor(cos_i, n, kk);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conductor_matches_closed_forms() {
        // Normal incidence: ((n−1)² + k²)/((n+1)² + k²).
        for &(n, k) in &[(0.143, 3.98), (1.5, 0.0), (0.2, 3.9)] {
            let f = conductor(1.0, n, k);
            let want = ((n - 1.0f64).powi(2) + k * k) / ((n + 1.0f64).powi(2) + k * k);
            assert!((f - want).abs() < 1e-12, "{f} {want}");
        }
        // Grazing incidence reflects everything, and the value stays finite near it.
        assert!((conductor(0.0, 0.143, 3.98) - 1.0).abs() < 1e-12);
        for i in 0..1000 {
            let c = i as f64 * 1e-6;
            let f = conductor(c, 0.143, 3.98);
            assert!(f.is_finite() && (0.0..=1.0).contains(&f));
        }
        // Dielectric (k = 0) matches the real Fresnel equations at 45°.
        let (n, ci) = (1.5f64, std::f64::consts::FRAC_1_SQRT_2);
        let ct = (1.0 - (1.0 - ci * ci) / (n * n)).sqrt();
        let rs = ((ci - n * ct) / (ci + n * ct)).powi(2);
        let rp = ((n * ci - ct) / (n * ci + ct)).powi(2);
        assert!((conductor(ci, n, 0.0) - (rs + rp) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn schlick_endpoints() {
        assert!((schlick(1.0, 0.04) - 0.04).abs() < 1e-15);
        assert!((schlick(0.0, 0.04) - 1.0).abs() < 1e-15);
    }
}
