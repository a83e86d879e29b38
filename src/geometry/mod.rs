//! The objects a network fills (physics.md section 4 uses boxes, spheres and
//! cylinders; 2D uses rectangles and disks) and the few geometric queries the
//! generators need: inside test, volume, bounding box and distance to the surface.
//!
//! Frames: a box spans [0, size]; a sphere and a disk are centred at the origin; a
//! cylinder has its axis along z, its bottom face at z = 0 and its top at z = height.
//! A mesh (`mesh/`) is where its file puts it, moved by its transform.

pub mod mesh;

/// A 3D point; 2D networks use z = 0.
pub type Vec3 = [f64; 3];

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    Box {
        size: Vec3,
    },
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        height: f64,
    },
    Rectangle {
        size: [f64; 2],
    },
    Disk {
        radius: f64,
    },
    /// A closed triangle mesh (the user's own object).
    Mesh(Box<mesh::MeshShape>),
}

impl Shape {
    /// 2 or 3.
    pub fn dim(&self) -> usize {
        match self {
            Shape::Rectangle { .. } | Shape::Disk { .. } => 2,
            _ => 3,
        }
    }

    /// Volume (3D) or area (2D).
    pub fn measure(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Shape::Box { size } => size[0] * size[1] * size[2],
            Shape::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            Shape::Cylinder { radius, height } => PI * radius * radius * height,
            Shape::Rectangle { size } => size[0] * size[1],
            Shape::Disk { radius } => PI * radius * radius,
            Shape::Mesh(ref m) => m.mesh().volume(),
        }
    }

    /// Axis-aligned bounding box (min, max); z is [0, 0] in 2D.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            Shape::Box { size } => ([0.0; 3], size),
            Shape::Sphere { radius: r } => ([-r; 3], [r; 3]),
            Shape::Cylinder { radius: r, height } => ([-r, -r, 0.0], [r, r, height]),
            Shape::Rectangle { size } => ([0.0; 3], [size[0], size[1], 0.0]),
            Shape::Disk { radius: r } => ([-r, -r, 0.0], [r, r, 0.0]),
            Shape::Mesh(ref m) => m.mesh().bounds(),
        }
    }

    /// Signed distance to the surface: negative inside, positive outside (exact for
    /// spheres and disks, exact inside and a lower bound outside for boxes and
    /// cylinders, which is all the generators need).
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        fn box_sd(d: &[f64]) -> f64 {
            // d[i] = |p_i - c_i| - half_i
            let outside: f64 = d.iter().map(|v| v.max(0.0).powi(2)).sum::<f64>().sqrt();
            let inside = d.iter().cloned().fold(f64::NEG_INFINITY, f64::max).min(0.0);
            outside + inside
        }
        match *self {
            Shape::Box { size } => {
                let d: [f64; 3] =
                    std::array::from_fn(|i| (p[i] - size[i] / 2.0).abs() - size[i] / 2.0);
                box_sd(&d)
            }
            Shape::Rectangle { size } => {
                let d: [f64; 2] =
                    std::array::from_fn(|i| (p[i] - size[i] / 2.0).abs() - size[i] / 2.0);
                box_sd(&d)
            }
            Shape::Sphere { radius } => norm(p) - radius,
            Shape::Disk { radius } => (p[0] * p[0] + p[1] * p[1]).sqrt() - radius,
            Shape::Cylinder { radius, height } => {
                let dr = (p[0] * p[0] + p[1] * p[1]).sqrt() - radius;
                let dz = (p[2] - height / 2.0).abs() - height / 2.0;
                box_sd(&[dr, dz])
            }
            Shape::Mesh(ref m) => m.mesh().signed_distance(p),
        }
    }

    /// Distance from a point inside to each of the shape's faces (a box's six
    /// planes, a cylinder's mantle and two caps, a sphere's one surface): the
    /// surface correction sums what each face takes away.
    pub fn face_distances(&self, p: &Vec3) -> Vec<f64> {
        match *self {
            Shape::Box { size } => (0..3).flat_map(|i| [p[i], size[i] - p[i]]).collect(),
            Shape::Rectangle { size } => (0..2).flat_map(|i| [p[i], size[i] - p[i]]).collect(),
            Shape::Sphere { radius } => vec![radius - norm(p)],
            Shape::Disk { radius } => vec![radius - (p[0] * p[0] + p[1] * p[1]).sqrt()],
            Shape::Cylinder { radius, height } => vec![
                radius - (p[0] * p[0] + p[1] * p[1]).sqrt(),
                p[2],
                height - p[2],
            ],
            // one face: the whole surface
            Shape::Mesh(ref m) => vec![-m.mesh().signed_distance(p)],
        }
    }

    /// The kind's name, as the job format spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Box { .. } => "box",
            Shape::Sphere { .. } => "sphere",
            Shape::Cylinder { .. } => "cylinder",
            Shape::Rectangle { .. } => "rectangle",
            Shape::Disk { .. } => "disk",
            Shape::Mesh(_) => "mesh",
        }
    }

    /// The mesh of a mesh shape.
    pub fn mesh(&self) -> Option<&mesh::Mesh> {
        match self {
            Shape::Mesh(m) => Some(m.mesh()),
            _ => None,
        }
    }

    /// Load what the shape needs from disk (a mesh of a stored plan); a
    /// no-op for the built-in shapes.
    pub fn load(&self) -> crate::error::Result<()> {
        if let Shape::Mesh(m) = self {
            m.load()?;
        }
        Ok(())
    }

    /// Which of the sites `x0 + i a` (i < `inside.len()`) on the line
    /// through (y, z) along x are inside: one query per row for a mesh.
    pub fn row(&self, y: f64, z: f64, x0: f64, a: f64, inside: &mut [bool]) {
        match self {
            Shape::Mesh(m) => m.mesh().row(y, z, x0, a, inside),
            _ => {
                for (i, slot) in inside.iter_mut().enumerate() {
                    *slot = self.contains(&[x0 + i as f64 * a, y, z]);
                }
            }
        }
    }

    /// Inside or on the surface, with a relative tolerance for points generated on it.
    pub fn contains(&self, p: &Vec3) -> bool {
        if let Shape::Mesh(m) = self {
            return m.mesh().contains(p);
        }
        let (lo, hi) = self.bounds();
        let scale = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
        self.signed_distance(p) <= 1e-9 * scale
    }
}

pub fn norm(p: &Vec3) -> f64 {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

pub fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_and_measures() {
        let b = Shape::Box {
            size: [4.0, 1.0, 1.0],
        };
        assert_eq!(b.measure(), 4.0);
        assert!((b.signed_distance(&[2.0, 0.5, 0.5]) + 0.5).abs() < 1e-15);
        assert!((b.signed_distance(&[5.0, 0.5, 0.5]) - 1.0).abs() < 1e-15);
        let c = Shape::Cylinder {
            radius: 2.0,
            height: 1.0,
        };
        assert!((c.signed_distance(&[0.0, 0.0, 0.9]) + 0.1).abs() < 1e-12);
        assert!(c.contains(&[1.9, 0.0, 0.5]));
        assert!(!c.contains(&[2.1, 0.0, 0.5]));
        let s = Shape::Sphere { radius: 1.0 };
        assert!((s.signed_distance(&[0.0, 0.0, 3.0]) - 2.0).abs() < 1e-15);
    }
}
