//! Cube grids cut into tetrahedra, for the tests and the calibration bench
//! (benches/tets.rs): the regular tet meshes whose Born tensors have closed
//! forms (docs/physics.md 3.8).

pub type Mesh = (Vec<[f64; 3]>, Vec<[usize; 4]>);

/// The nodes of n[0] x n[1] x n[2] cubes of side h from the origin, x
/// fastest.
fn grid(n: [usize; 3], h: f64) -> Vec<[f64; 3]> {
    let mut nodes = Vec::new();
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                nodes.push([i as f64 * h, j as f64 * h, k as f64 * h]);
            }
        }
    }
    nodes
}

fn id(n: [usize; 3], c: [usize; 3]) -> usize {
    c[0] + (n[0] + 1) * (c[1] + (n[1] + 1) * c[2])
}

/// Six Kuhn tetrahedra per cube: the paths from a corner along the axes
/// in each order to the opposite corner.
pub fn kuhn(n: [usize; 3], h: f64) -> Mesh {
    let nodes = grid(n, h);
    let mut tets = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                for p in [
                    [0, 1, 2],
                    [0, 2, 1],
                    [1, 0, 2],
                    [1, 2, 0],
                    [2, 0, 1],
                    [2, 1, 0],
                ] {
                    let mut c = [i, j, k];
                    let mut t = [id(n, c); 4];
                    for (s, &a) in p.iter().enumerate() {
                        c[a] += 1;
                        t[s + 1] = id(n, c);
                    }
                    tets.push(t);
                }
            }
        }
    }
    (nodes, tets)
}

/// Five tetrahedra per cube: the central one on four alternate corners and
/// the four corner ones; the cubes of odd i + j + k mirrored (x flipped),
/// so that neighbours cut their shared face along the same diagonal.
pub fn five(n: [usize; 3], h: f64) -> Mesh {
    let nodes = grid(n, h);
    let mut tets = Vec::new();
    const CELLS: [[usize; 4]; 5] = [
        [1, 2, 4, 7],
        [0, 1, 2, 4],
        [3, 1, 2, 7],
        [5, 1, 4, 7],
        [6, 2, 4, 7],
    ];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let odd = (i + j + k) % 2 == 1;
                let corner = |v: usize| {
                    let x = (v & 1) ^ usize::from(odd);
                    id(n, [i + x, j + (v >> 1 & 1), k + (v >> 2 & 1)])
                };
                for t in CELLS {
                    tets.push(t.map(corner));
                }
            }
        }
    }
    (nodes, tets)
}
