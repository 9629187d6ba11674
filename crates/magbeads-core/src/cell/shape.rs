//! The resting shape of a red blood cell: the Evans–Fung biconcave disc (as used by Fedosov et
//! al. 2010), z(r) = ±D0·√(1 − 4r²/D0²)·(a0 + a1·r²/D0² + a2·r⁴/D0⁴) for 0 ≤ r ≤ D0/2, with the
//! disc plane z = 0 and its axis along z.

/// The Evans–Fung surface of revolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvansFung {
    /// Diameter D0, m.
    pub diameter_m: f64,
    /// Coefficients a0, a1, a2 (dimensionless).
    pub a: [f64; 3],
}

impl Default for EvansFung {
    /// D0 = 7.82 µm, a0 = 0.0518, a1 = 2.0026, a2 = −4.491.
    fn default() -> Self {
        EvansFung {
            diameter_m: 7.82e-6,
            a: [0.0518, 2.0026, -4.491],
        }
    }
}

impl EvansFung {
    /// Rim radius D0/2, m.
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter_m
    }

    /// Half-thickness z(r) ≥ 0 of the upper face at distance `r` (m) from the axis, m.
    pub fn half_thickness(&self, r: f64) -> f64 {
        let d = self.diameter_m;
        let x = (r / d) * (r / d);
        let root = (1.0 - 4.0 * x).max(0.0).sqrt();
        d * root * (self.a[0] + self.a[1] * x + self.a[2] * x * x)
    }

    /// The upper half-profile as a curve of the parameter t ∈ [0, π/2]: (r, z) = (R sin t,
    /// z(R sin t)), smooth up to the rim (where dz/dr diverges but dz/dt does not).
    pub fn profile(&self, t: f64) -> (f64, f64) {
        let r = self.radius() * t.sin();
        (r, self.half_thickness(r))
    }
}

/// The resting shape of a cell: the red cell's biconcave disc or a sphere (a white or a tumour
/// cell, [`super::Mesh::sphere`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CellShape {
    /// The Evans–Fung disc.
    EvansFung(EvansFung),
    /// A sphere of diameter `diameter_m` (m).
    Sphere {
        /// Diameter, m.
        diameter_m: f64,
    },
}

impl Default for CellShape {
    /// The red cell's disc of [`EvansFung::default`].
    fn default() -> Self {
        CellShape::EvansFung(EvansFung::default())
    }
}

impl CellShape {
    /// Largest diameter, m (the disc's rim diameter, the sphere's diameter).
    pub fn diameter_m(&self) -> f64 {
        match self {
            CellShape::EvansFung(s) => s.diameter_m,
            CellShape::Sphere { diameter_m } => *diameter_m,
        }
    }

    /// Half the largest diameter, m.
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter_m()
    }

    /// Largest extent along the axis, m: the disc's greatest thickness, the sphere's diameter.
    pub fn thickness_m(&self) -> f64 {
        match self {
            CellShape::EvansFung(s) => {
                let r = s.radius();
                2.0 * (0..=200)
                    .map(|k| s.half_thickness(r * k as f64 / 200.0))
                    .fold(0.0, f64::max)
            }
            CellShape::Sphere { diameter_m } => *diameter_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_disc_is_thin_and_the_sphere_as_tall_as_it_is_wide() {
        let disc = CellShape::default();
        assert_eq!(disc.diameter_m(), 7.82e-6);
        // Evans–Fung: greatest thickness about 2.6 µm near r = 0.7 R (PHYSICS.md §6.1: 2–2.5 µm
        // is quoted for the rim; the formula's maximum lies a little above).
        let t = disc.thickness_m();
        assert!((2.0e-6..2.8e-6).contains(&t), "{t:e}");
        let ball = CellShape::Sphere { diameter_m: 12e-6 };
        assert_eq!((ball.radius(), ball.thickness_m()), (6e-6, 12e-6));
    }
}
