//! Complex numbers for filter design: zeros, poles and frequency responses
//! are `num_complex::Complex64`. This module adds what the design needs
//! beyond it, principal branches as in NumPy:
//!
//! - [`ComplexExt::principal_sqrt`]: the square root by the real-arithmetic
//!   formula of C's `csqrt`. num-complex 0.4 goes through the polar form
//!   (atan2, cos, sin), which returns exact squares inexactly and gives
//!   `sqrt(−1 + 1e−20·i)` a real part of 6e−17 instead of 5e−21; the
//!   design's band transformations take exactly such roots.
//! - [`ComplexExt::is_real`] (NumPy's `isreal`), [`ComplexExt::real`] and
//!   [`product`].

/// A complex number `re + i·im`.
pub type Complex = num_complex::Complex64;

/// What filter design needs of a complex number beyond num-complex.
pub trait ComplexExt {
    /// `re + 0·i`.
    fn real(re: f64) -> Complex;
    /// Exactly real (imaginary part zero), NumPy's `isreal`.
    fn is_real(&self) -> bool;
    /// The modulus |z|.
    fn abs(self) -> f64;
    /// Principal square root (branch cut on the negative real axis, the
    /// sign of a zero imaginary part choosing the side, as C's `csqrt`).
    fn principal_sqrt(self) -> Complex;
}

impl ComplexExt for Complex {
    fn real(re: f64) -> Complex {
        Complex::new(re, 0.0)
    }

    fn is_real(&self) -> bool {
        self.im == 0.0
    }

    fn abs(self) -> f64 {
        self.norm()
    }

    fn principal_sqrt(self) -> Complex {
        if self.re == 0.0 && self.im == 0.0 {
            return Complex::new(0.0, self.im);
        }
        let r = self.norm();
        if self.re >= 0.0 {
            let t = (0.5 * (r + self.re)).sqrt();
            Complex::new(t, self.im / (2.0 * t))
        } else {
            let t = (0.5 * (r - self.re)).sqrt();
            Complex::new(self.im.abs() / (2.0 * t), t.copysign(self.im))
        }
    }
}

/// The product of `values`, NumPy's `prod` (left to right).
pub fn product(values: &[Complex]) -> Complex {
    values.iter().fold(Complex::ONE, |acc, &v| acc * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_is_principal_and_squares_back() {
        for &(re, im) in &[
            (4.0, 0.0),
            (-4.0, 0.0),
            (-4.0, -0.0),
            (3.0, 4.0),
            (-3.0, 4.0),
            (-3.0, -4.0),
            (1e-300, -2.0),
        ] {
            let z = Complex::new(re, im);
            let r = z.principal_sqrt();
            assert!(r.re >= 0.0, "{z:?} -> {r:?}");
            let back = r * r;
            assert!((back - z).abs() <= 1e-15 * z.abs().max(1.0), "{z:?}");
        }
        assert_eq!(
            Complex::new(-4.0, 0.0).principal_sqrt(),
            Complex::new(0.0, 2.0)
        );
        assert_eq!(
            Complex::new(-4.0, -0.0).principal_sqrt(),
            Complex::new(0.0, -2.0)
        );
        // Near the negative real axis the root is exact where the polar
        // form is not: √(−1 + 1e−20·i) = 5e−21 + i.
        let r = Complex::new(-1.0, 1e-20).principal_sqrt();
        assert!((r.re - 5e-21).abs() < 1e-36 && r.im == 1.0, "{r:?}");
    }

    #[test]
    fn division_inverts_multiplication() {
        let a = Complex::new(1.5, -2.0);
        let b = Complex::new(-0.25, 3.0);
        let q = (a * b) / b;
        assert!((q - a).abs() < 1e-15);
        let q = (a * b) / a;
        assert!((q - b).abs() < 1e-15);
    }
}
