//! Placing a mesh: scaled by `scale` about the origin, rotated by
//! `rotate[0]` degrees about x, then `rotate[1]` about y, then `rotate[2]`
//! about z (right-handed, about the fixed axes), then translated.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub scale: f64,
    /// Degrees about x, y, z, in that order.
    pub rotate: Vec3,
    pub translate: Vec3,
}

impl Default for Transform {
    fn default() -> Transform {
        Transform {
            scale: 1.0,
            rotate: [0.0; 3],
            translate: [0.0; 3],
        }
    }
}

impl Transform {
    pub fn is_identity(&self) -> bool {
        *self == Transform::default()
    }

    pub fn apply(&self, p: &Vec3) -> Vec3 {
        let mut q = p.map(|c| c * self.scale);
        for (axis, deg) in self.rotate.iter().enumerate() {
            if *deg == 0.0 {
                continue;
            }
            let (s, c) = deg.to_radians().sin_cos();
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            let (a, b) = (q[i], q[j]);
            q[i] = c * a - s * b;
            q[j] = s * a + c * b;
        }
        std::array::from_fn(|d| q[d] + self.translate[d])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_then_x_y_z_rotations_then_translation() {
        let t = Transform {
            scale: 2.0,
            rotate: [90.0, 0.0, 90.0],
            translate: [1.0, 0.0, 0.0],
        };
        // (0, 1, 0) -> (0, 2, 0) -> about x: (0, 0, 2) -> about z: (0, 0, 2) -> + (1, 0, 0)
        let p = t.apply(&[0.0, 1.0, 0.0]);
        assert!(
            (p[0] - 1.0).abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 2.0).abs() < 1e-12,
            "{p:?}"
        );
        // (1, 0, 0) -> (2, 0, 0) -> about x: same -> about z: (0, 2, 0) -> (1, 2, 0)
        let p = t.apply(&[1.0, 0.0, 0.0]);
        assert!(
            (p[0] - 1.0).abs() < 1e-12 && (p[1] - 2.0).abs() < 1e-12 && p[2].abs() < 1e-12,
            "{p:?}"
        );
        assert!(Transform::default().is_identity());
    }
}
