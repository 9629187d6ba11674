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
