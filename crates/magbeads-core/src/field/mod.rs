//! Stage 1 — the applied field: uniformly charged rectangular sheets, cuboid magnets built from
//! them, and a uniform bias. Every source gives B (T) and its gradient ∂B_k/∂x_l (T/m) in closed form.

mod sheet;
mod source;

pub use sheet::{Axis, ChargeSheet};
pub use source::{cuboid_sheets, Magnet};

use glam::{DMat3, DVec3};

/// Flux density and its gradient at one point.
///
/// `grad` holds ∂B/∂x_l in column l (T/m), so `grad * m` is the gradient force (m·∇)B in newtons
/// for a moment m in A·m².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldSample {
    /// Flux density B in tesla.
    pub b: DVec3,
    /// Jacobian with column l = ∂B/∂x_l, in T/m.
    pub grad: DMat3,
}

impl FieldSample {
    /// A zero field with zero gradient.
    pub const ZERO: FieldSample = FieldSample {
        b: DVec3::ZERO,
        grad: DMat3::ZERO,
    };

    /// Whether B and every gradient component are finite.
    pub fn is_finite(&self) -> bool {
        self.b.is_finite() && self.grad.is_finite()
    }

    /// Gradient force (m·∇)B on a moment `m` (A·m²), in newtons.
    pub fn gradient_force(&self, m: DVec3) -> DVec3 {
        self.grad * m
    }
}

impl std::ops::Add for FieldSample {
    type Output = FieldSample;
    fn add(self, o: FieldSample) -> FieldSample {
        FieldSample {
            b: self.b + o.b,
            grad: self.grad + o.grad,
        }
    }
}

impl std::ops::AddAssign for FieldSample {
    fn add_assign(&mut self, o: FieldSample) {
        *self = *self + o;
    }
}

/// Why a field could not be evaluated at a point.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// The point lies on an edge or corner of a sheet, where the tangential field diverges
    /// logarithmically: there is no finite value to give.
    #[error("the point ({x:e}, {y:e}, {z:e}) m lies on an edge of charge sheet {sheet}: the field diverges there")]
    OnEdge {
        /// Index of the sheet in the magnet.
        sheet: usize,
        /// Point, m.
        x: f64,
        /// Point, m.
        y: f64,
        /// Point, m.
        z: f64,
    },
    /// The sheet's closed form overflows double precision at the point (far beyond the sheet).
    #[error("the field of charge sheet {sheet} at ({x:e}, {y:e}, {z:e}) m is not finite in double precision: the point is too far from the magnet")]
    NotFinite {
        /// Index of the sheet in the magnet.
        sheet: usize,
        /// Point, m.
        x: f64,
        /// Point, m.
        y: f64,
        /// Point, m.
        z: f64,
    },
    /// The point lies on a sheet's surface, where the normal field jumps by σ and is undefined.
    #[error("the point ({x:e}, {y:e}, {z:e}) m lies on charge sheet {sheet}: the normal field jumps by the pole density there")]
    OnSheet {
        /// Index of the sheet in the magnet.
        sheet: usize,
        /// Point, m.
        x: f64,
        /// Point, m.
        y: f64,
        /// Point, m.
        z: f64,
    },
}
