//! The measure (volume, or area in 2D) of the nodes' convex hull: the
//! object's size when no shape is given.

use crate::geometry::Vec3;

/// Volume (3D) or area (2D) of the nodes' convex hull; None when the nodes
/// span no volume (all coplanar, or collinear in 2D) or the hull fails.
pub fn hull_measure(dim: usize, pos: &[Vec3]) -> Option<f64> {
    let v = if dim == 2 {
        hull_area(pos)
    } else {
        let points: Vec<parry3d_f64::math::Point<f64>> = pos
            .iter()
            .map(|p| parry3d_f64::math::Point::new(p[0], p[1], p[2]))
            .collect();
        // quickhull on degenerate input may panic inside parry: a refusal,
        // never a panic of the job
        let hull =
            std::panic::catch_unwind(|| parry3d_f64::transformation::try_convex_hull(&points).ok())
                .ok()
                .flatten()?;
        let (v, t) = hull;
        let c = v
            .iter()
            .fold([0.0; 3], |c, p| [c[0] + p.x, c[1] + p.y, c[2] + p.z]);
        let c = c.map(|x| x / v.len().max(1) as f64);
        t.iter()
            .map(|tri| {
                let [a, b, d] = tri.map(|i| {
                    let p = v[i as usize];
                    [p.x - c[0], p.y - c[1], p.z - c[2]]
                });
                (a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0])
                    + a[2] * (b[0] * d[1] - b[1] * d[0]))
                    / 6.0
            })
            .sum::<f64>()
            .abs()
    };
    (v.is_finite() && v > 0.0).then_some(v)
}

/// Area of the 2D convex hull (Andrew's monotone chain).
fn hull_area(pos: &[Vec3]) -> f64 {
    let mut p: Vec<[f64; 2]> = pos.iter().map(|q| [q[0], q[1]]).collect();
    p.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    p.dedup();
    if p.len() < 3 {
        return 0.0;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let k = hull.len();
    (0..k)
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % k]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}
