//! Counting a cubic lattice's nodes and springs without building it: what
//! admission estimates a job by (`job::estimate`), with the builder's own
//! sites and inside test.

use super::*;

/// Rows counted one by one at most; a larger grid is bounded by its site count.
const MAX_ROWS: usize = 1 << 22;

/// Nodes and springs of the lattice `build` makes, counted row by row along x
/// without building it: exact for every shape (a row of a box, sphere or
/// cylinder holds an interval of sites, found by bisection with the builder's
/// own inside test), or an upper bound for a grid of more than 2^22 rows. The
/// count stops once it passes `cap` nodes (then it is a lower bound, above
/// the cap). Refuses spacings that give no whole cell or more than
/// [`MAX_SITES_PER_AXIS`] sites along an axis.
pub fn count(shape: &Shape, p: &CubicParams, cap: f64) -> Result<Counts> {
    let sites = Sites::for_shape(shape, p.spacing)?;
    let [nx, ny, nz] = sites.n;
    let offs = offsets(p.s14);
    let corner = p.corner as usize;
    let grid = ((nx + corner) * (ny + corner) * (nz + corner)) as f64;
    if matches!(shape, Shape::Box { .. }) {
        // every site is inside: closed forms
        let n = [nx as f64, ny as f64, nz as f64];
        let nodes = (0..3).map(|d| n[d] + corner as f64).product();
        let springs = offs
            .iter()
            .map(|(o, _)| {
                (0..3)
                    .map(|d| match (p.corner, o[d]) {
                        (false, x) => (n[d] - x.unsigned_abs() as f64).max(0.0),
                        (true, 0) => n[d] + 1.0,
                        (true, _) => n[d],
                    })
                    .product::<f64>()
            })
            .sum();
        return Ok(Counts {
            nodes,
            springs,
            grid,
            exact: true,
        });
    }
    if matches!(shape, Shape::Mesh(_)) {
        return Ok(count_mesh(shape, p, &sites, &offs, grid, cap));
    }
    if ny * nz > MAX_ROWS {
        let per_node = offs.len() as f64;
        return Ok(Counts {
            nodes: grid,
            springs: grid * per_node,
            grid,
            exact: false,
        });
    }
    // x is centred (sphere, cylinder): a row's inside sites are an interval
    // around the middle site
    let m = (nx / 2) as i64;
    let inside = |i: i64, j: usize, k: usize| shape.contains(&sites.pos(i as usize, j, k));
    let mut rows: Vec<Option<(i64, i64)>> = Vec::with_capacity(ny * nz);
    let mut upper = 0.0;
    for k in 0..nz {
        if upper > cap {
            // the sites inside so far are past the cap (corner nodes are at
            // least as many as the cells)
            let nodes = upper;
            return Ok(Counts {
                nodes,
                springs: nodes,
                grid,
                exact: false,
            });
        }
        for j in 0..ny {
            rows.push(if inside(m, j, k) {
                let reach = |dir: i64| {
                    // largest t in [0, m] with m + dir t inside
                    let (mut good, mut bad) = (0i64, m + 1);
                    while bad - good > 1 {
                        let mid = (good + bad) / 2;
                        if inside(m + dir * mid, j, k) {
                            good = mid;
                        } else {
                            bad = mid;
                        }
                    }
                    good
                };
                let (a, b) = (m - reach(-1), m + reach(1));
                upper += (b - a + 1) as f64;
                Some((a, b))
            } else {
                None
            });
        }
    }
    let row = |j: i64, k: i64| -> Option<(i64, i64)> {
        if j < 0 || k < 0 || j >= ny as i64 || k >= nz as i64 {
            None
        } else {
            rows[k as usize * ny + j as usize]
        }
    };
    let len = |lo: i64, hi: i64| (hi - lo + 1).max(0) as f64;
    // past `cap` counting stops: the counts so far, not exact
    let partial = |nodes, springs| Counts {
        nodes,
        springs,
        grid,
        exact: false,
    };
    let mut nodes = 0.0;
    let mut springs = 0.0;
    if !p.corner {
        for k in 0..nz as i64 {
            if nodes > cap {
                return Ok(partial(nodes, springs));
            }
            for j in 0..ny as i64 {
                let Some((a, b)) = row(j, k) else { continue };
                nodes += len(a, b);
                for (o, _) in &offs {
                    if let Some((c, d)) = row(j + o[1], k + o[2]) {
                        springs += len(a.max(c - o[0]), b.min(d - o[0]));
                    }
                }
            }
        }
    } else {
        // corner row (j, k) touches the cell rows j-1..=j, k-1..=k; a cell row
        // [a, b] touches corners [a, b + 1]
        let union = |cj: &[i64], ck: &[i64], widen: i64| -> Option<(i64, i64)> {
            let mut out: Option<(i64, i64)> = None;
            for &j in cj {
                for &k in ck {
                    if let Some((a, b)) = row(j, k) {
                        let (lo, hi) = out.unwrap_or((a, b + widen));
                        out = Some((lo.min(a), hi.max(b + widen)));
                    }
                }
            }
            out
        };
        for k in 0..=nz as i64 {
            if nodes > cap {
                return Ok(partial(nodes, springs));
            }
            for j in 0..=ny as i64 {
                let Some((a, b)) = union(&[j - 1, j], &[k - 1, k], 1) else {
                    continue;
                };
                nodes += len(a, b);
                for (o, _) in &offs {
                    // cells that can hold the segment (see build_corner)
                    let along = |p: i64, od: i64| -> Vec<i64> {
                        if od != 0 {
                            vec![p.min(p + od)]
                        } else {
                            vec![p - 1, p]
                        }
                    };
                    let widen = if o[0] != 0 { 0 } else { 1 };
                    if let Some((a, b)) = union(&along(j, o[1]), &along(k, o[2]), widen) {
                        springs += len(a, b);
                    }
                }
            }
        }
    }
    Ok(Counts {
        nodes,
        springs,
        grid,
        exact: true,
    })
}

/// Nodes of a mesh's lattice, row by row (exact until past `cap`); springs
/// bounded by the offsets per node.
fn count_mesh(
    shape: &Shape,
    p: &CubicParams,
    sites: &Sites,
    offs: &[([i64; 3], f64)],
    grid: f64,
    cap: f64,
) -> Counts {
    let [nx, ny, nz] = sites.n;
    let per_node = offs.len() as f64;
    if ny * nz > MAX_ROWS {
        return Counts {
            nodes: grid,
            springs: grid * per_node,
            grid,
            exact: false,
        };
    }
    let mut nodes = 0.0;
    if p.corner {
        let cell = cells_inside(shape, sites);
        let (cx, cy) = (nx + 1, ny + 1);
        let mut corner = vec![false; cx * cy * (nz + 1)];
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    if cell[(k * ny + j) * nx + i] {
                        for b in 0..8 {
                            corner[((k + (b >> 2)) * cy + j + ((b >> 1) & 1)) * cx + i + (b & 1)] =
                                true;
                        }
                    }
                }
            }
        }
        nodes = corner.iter().filter(|&&c| c).count() as f64;
    } else {
        let mut row = vec![false; nx];
        'rows: for k in 0..nz {
            for j in 0..ny {
                sites.row(shape, j, k, &mut row);
                nodes += row.iter().filter(|&&c| c).count() as f64;
                if nodes > cap {
                    break 'rows;
                }
            }
        }
    }
    Counts {
        nodes,
        springs: nodes * per_node,
        grid,
        exact: false,
    }
}
