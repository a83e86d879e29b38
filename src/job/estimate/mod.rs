//! What a job will allocate, estimated from its resolved plan before any work:
//! the network (exact counts for the lattices, the target count and a bound on
//! the springs for random networks), the site or RSA grid the generator
//! indexes, the shared solve, each scene's own arrays (the drying fracture
//! solver and its per-spring arrays, homogenize's periodic cell and its
//! stiffness, sample points) and the artifact files; what a linear solve
//! allocates is `solve.rs`'s model. Every figure is an f64; a figure that
//! overflows comes out infinite or NaN and the limits refuse it.

use crate::artifacts::Format;
use crate::error::{Error, Result};
use crate::job::plan::{NetworkPlan, Plan, ScenePlan};
use crate::network::random::{springs_bound, springs_expected};
use crate::network::{cubic, triangular, Counts};
use crate::scenes::homogenize::Cell;
use crate::solve::Method;

mod solve;
use solve::{effective_method, exact_bytes, fine_entries, operator_bytes, ASSEMBLED_HIERARCHY};
pub use solve::{solve_bytes, Storage};

/// Estimated size of a job, each figure with the field it is charged to.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Estimate {
    /// Nodes of the network (or of a homogenize cell, if larger).
    pub nodes: f64,
    pub nodes_field: String,
    /// Central springs of the network (or of a homogenize cell, if larger).
    pub springs: f64,
    pub springs_field: String,
    /// Peak memory of the job (bytes).
    pub memory_bytes: f64,
    pub memory_field: String,
    /// Bytes of the artifact files, when they are written.
    pub artifact_bytes: f64,
    pub artifact_field: String,
    /// The network's own counts (exact for lattices, bounds for random
    /// networks).
    pub network: Counts,
}

/// Bytes per node and per spring of the network's arrays (positions, masses,
/// surface flags, the spring arrays) with the pair list, the adjacency and the
/// per-node scratch of generation and statistics.
const NODE_BYTES: f64 = 33.0 + 64.0;
const SPRING_BYTES: f64 = 24.0 + 24.0;

/// What every job's process holds: the binary's resident pages, the
/// runtime and the thread pool (`msm run` of the 256-node bar of the
/// examples peaks at 12 MiB).
const PROCESS_BYTES: f64 = 12.0 * 1048576.0;

/// The fracture solver's per-spring state (eigenstrain loads, thresholds,
/// strains, flags, the low-rank correction's columns of the removed springs)
/// and one break record and its row of the broken-spring CSV (the result
/// holds only the counts).
const DRYING_SPRING_BYTES: f64 = 96.0;
const BREAK_BYTES: f64 = 64.0 + 100.0;
/// One drying step in the log, its JSON and its profile row.
const STEP_BYTES: f64 = 400.0;
/// One point_force sample (strain, stress, Kelvin's, its JSON).
const SAMPLE_BYTES: f64 = 1000.0;
/// One cantilever profile point and its JSON and CSV row.
const PROFILE_BYTES: f64 = 200.0;

/// Sizes of the job's network, before building it; lattice counts stop past
/// `cap` nodes.
pub fn network_counts(plan: &Plan, cap: f64) -> Result<Counts> {
    let shape = &plan.shape;
    let c = match &plan.network {
        NetworkPlan::Cubic(p) => cubic::count(shape, p, cap)?,
        NetworkPlan::Random { params, .. } => params.count(shape),
        NetworkPlan::Triangular(p) => triangular::count(shape, p, cap)?,
        NetworkPlan::Given(g) => Counts {
            nodes: g.nodes as f64,
            springs: g.springs as f64,
            grid: 0.0,
            exact: true,
        },
    };
    let lattice = !matches!(
        plan.network,
        NetworkPlan::Random { .. } | NetworkPlan::Given(_)
    );
    if lattice && c.springs < 1.0 {
        return Err(Error::invalid(
            "network.spacing",
            format!(
                "the lattice would hold {} node(s) and no spring: the spacing is too large for the object",
                c.nodes
            ),
        ));
    }
    Ok(c)
}

/// Nodes, springs and memory of a homogenize cell.
fn cell_size(cell: &Cell) -> (f64, f64, f64) {
    let (n, m, grid) = match *cell {
        Cell::Cubic { cells, s14, .. } => {
            let n = (cells as f64).powi(3);
            (n, n * if s14 { 7.0 } else { 9.0 }, 0.0)
        }
        Cell::Triangular { cells, angular, .. } => {
            // an angle (two bond vectors and ids) costs about two springs
            let n = (cells * crate::network::periodic::triangular_rows(cells)) as f64;
            (n, n * if angular { 15.0 } else { 3.0 }, 0.0)
        }
        Cell::Random {
            dim,
            side,
            nodes,
            min_distance,
            max_distance,
            ..
        } => {
            let dens = nodes / side.powi(dim as i32);
            let m = springs_bound(dim, nodes, dens, min_distance, max_distance);
            // grid of cells of side >= maxL, 24 bytes of Vec each
            (
                nodes,
                m,
                (side / max_distance).floor().max(1.0).powi(dim as i32),
            )
        }
    };
    // springs: ids, constants, vectors, directions, lengths, affine strains
    // (76 B) and the 36 stiffness contributions of 16 B assembled per spring;
    // nodes: positions and four 3-vectors; the CSR matrix
    let memory = m * (76.0 + 36.0 * 16.0)
        + n * (24.0 + 4.0 * 24.0)
        + 9.0 * (n + 2.0 * m) * 12.0
        + 24.0 * grid;
    (n, m, memory)
}

/// The estimate of a plan; counting stops past `max_nodes` (the job is then
/// refused anyway).
// `!(a <= b)` on purpose: a NaN figure counts as the larger
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn estimate(plan: &Plan, max_nodes: u64) -> Result<Estimate> {
    let c = network_counts(plan, max_nodes as f64)?;
    let (n, m) = (c.nodes, c.springs);
    let grid_bytes = match &plan.network {
        // site ids (u32) and cell flags
        NetworkPlan::Cubic(_) => 5.0 * c.grid,
        // per RSA cell in 3D: its point (24 bytes), about 1.5 candidates of 4
        // bytes (8 on grids too large for 4-byte keys) with their batch fates
        // of 2, the lists rebuilt beside them after a batch and the survivors:
        // 56 bytes, calibrated on the 10^6-node set A box (465 MiB measured,
        // 517 MiB charged); in 2D an occupant and a candidate u32; and the
        // placed points of the margin
        NetworkPlan::Random { .. } if plan.shape.dim() == 3 => {
            let per_cell = if c.grid * 64.0 < 2f64.powi(31) {
                56.0
            } else {
                68.0
            };
            per_cell * c.grid + 24.0 * n
        }
        NetworkPlan::Random { .. } => 8.0 * c.grid + 24.0 * n,
        // angular springs: 2 per spring of 28 bytes
        NetworkPlan::Triangular(t) => 8.0 * c.grid + if t.angular > 0.0 { 56.0 * m } else { 0.0 },
        // the data as read (inline in the plan, or a file's arrays) beside
        // the network: about the network's size again, and its angles
        NetworkPlan::Given(g) => n * NODE_BYTES + m * SPRING_BYTES + 56.0 * g.angles as f64,
    };
    let mut e = Estimate {
        nodes: n,
        nodes_field: "network".into(),
        springs: m,
        springs_field: "network".into(),
        memory_field: "network".into(),
        network: c,
        ..Estimate::default()
    };
    // memory follows the springs a network typically has; the springs limit
    // checks the bound
    let m_mem = match &plan.network {
        NetworkPlan::Random { params, .. } => springs_expected(
            plan.shape.dim(),
            n,
            n / plan.shape.measure(),
            params.min_distance,
            params.max_distance,
        ),
        _ => m,
    };
    let net_bytes = n * NODE_BYTES + m_mem * SPRING_BYTES;
    // a 3D random network's RSA grid lives only while the nodes are placed
    // (before the springs and any solve): it is charged as its own phase;
    // so is a given network's data as read, while the network is built
    // from it
    let (network_bytes, generation_bytes) = match &plan.network {
        NetworkPlan::Random { .. } if plan.shape.dim() == 3 => (net_bytes, grid_bytes),
        NetworkPlan::Given(_) => (net_bytes, net_bytes + grid_bytes),
        _ => (net_bytes + grid_bytes, 0.0),
    };
    // a random network's RSA grid grows as (extent / minL)^3: when it is the
    // bigger part (or not finite), the field to change is min_distance
    let network_field = match &plan.network {
        NetworkPlan::Random { .. } if generation_bytes == 0.0 && !(grid_bytes <= net_bytes) => {
            "network.min_distance"
        }
        _ => "network",
    };
    // scenes sharing the cached solve keep it to the end of the job
    let cached = plan.scenes.iter().any(|s| {
        matches!(
            s,
            ScenePlan::Uniaxial(_)
                | ScenePlan::Cantilever(_)
                | ScenePlan::PointForce(_)
                | ScenePlan::Load(_)
        )
    });
    let dim = plan.shape.dim();
    // an angle couples three nodes, about two springs' worth of entries
    let couplings = m_mem
        + match &plan.network {
            NetworkPlan::Triangular(t) if t.angular > 0.0 => 2.0 * m,
            NetworkPlan::Given(g) => 2.0 * g.angles as f64,
            _ => 0.0,
        };
    // multigrid runs matrix-free on springs alone; a nonlinear cantilever
    // assembles its tangent beside it (charged as the assembled solve)
    let angular = matches!(&plan.network, NetworkPlan::Triangular(t) if t.angular > 0.0)
        || matches!(&plan.network, NetworkPlan::Given(g) if g.angles > 0);
    let nonlinear = plan.scenes.iter().any(|s| {
        matches!(s, ScenePlan::Cantilever(c) if c.nonlinear)
            || matches!(s, ScenePlan::Load(l) if l.nonlinear)
    });
    let storage = if angular || nonlinear {
        Storage::Assembled
    } else {
        Storage::MatrixFree {
            per_spring: matches!(
                &plan.network,
                NetworkPlan::Random { .. } | NetworkPlan::Given(_)
            ),
        }
    };
    let shared = if cached {
        solve_bytes(dim, n, couplings, plan.solver.method, storage)
    } else {
        0.0
    };
    // a direct factor that outweighs the rest is the method's doing
    let direct_dominates = matches!(effective_method(dim, n, plan.solver.method), Method::Direct)
        && solve_bytes(dim, n, couplings, plan.solver.method, storage)
            > 2.0 * solve_bytes(dim, n, couplings, Method::Multigrid, storage);
    // a nonlinear solve keeps a few more vectors than the linear one
    let newton = n * 3.0 * 8.0 * 8.0;
    let mut peak_scene = 0.0f64;
    let mut peak_field = String::from("network");
    for (i, s) in plan.scenes.iter().enumerate() {
        let at = format!("scenes[{i}]");
        let memory = match s {
            ScenePlan::Moduli => 0.0,
            ScenePlan::Uniaxial(_) => n * 24.0,
            // the internal forces, the node stress, the tensions; the
            // estimate's coarser networks hold an eighth of the nodes and
            // springs (and their own solve) or less
            ScenePlan::Load(l) => {
                let nonlinear = if l.nonlinear { newton } else { 0.0 };
                let coarse = match l.estimate {
                    crate::scenes::load::Estimate::Off => 0.0,
                    _ => {
                        net_bytes / 8.0
                            + solve_bytes(
                                dim,
                                n / 8.0,
                                couplings / 8.0,
                                plan.solver.method,
                                storage,
                            )
                    }
                };
                n * (24.0 + 48.0 + 24.0) + m * 16.0 + nonlinear + coarse
            }
            ScenePlan::Cantilever(cs) => {
                let samples = cs.samples.unwrap_or(16).max(1) as f64;
                let nonlinear = if cs.nonlinear { newton } else { 0.0 };
                samples * PROFILE_BYTES + nonlinear
            }
            ScenePlan::PointForce(p) => p.samples as f64 * SAMPLE_BYTES + n * 8.0,
            // its own assembled stiffness; dense: the matrix and its
            // eigenvectors; LOBPCG: the multigrid of K and about 15 blocks
            // of the block size (X, K X, R, W, P and the basis [X W P] with
            // K applied to it), and the modes' full vectors (fitted: peaks
            // of 800 to 933 MiB over 8 runs of the same 80 000-node bar:
            // the peak varies from run to run)
            ScenePlan::Modes(md) => {
                let dofs = dim as f64 * n;
                let pairs = (md.count + 6) as f64;
                let block = pairs + (pairs / 4.0).max(4.0);
                let k = solve_bytes(dim, n, couplings, Method::Cg, Storage::Assembled);
                // the multigrid is of that K: its hierarchy alone
                let solver = if dofs <= crate::solve::eigen::DENSE_LIMIT as f64 {
                    2.0 * dofs * dofs * 8.0
                } else {
                    fine_entries(dim, n, couplings) * ASSEMBLED_HIERARCHY
                        + dofs * block * 15.0 * 8.0
                };
                k + solver + dofs * pairs * 8.0
            }
            // verlet on springs alone: the matrix-free operator; newmark or
            // angular springs: the assembled stiffness, newmark's effective
            // matrix and its solver; 10 vectors of the dofs (the state,
            // the forces, accelerations and masses, the dof map; the
            // limit's Lanczos before them: an impulse on a 6.4 x 10^5-node
            // bar peaks 11% below this), the records, and the network's
            // own modes when small enough to be solved for the comparison
            ScenePlan::Dynamic(dy) => {
                let dofs = dim as f64 * n;
                let k = match (dy.integrator, storage) {
                    // the matrix-free operator, and the exact springs'
                    (
                        crate::solve::dynamics::Integrator::Verlet,
                        Storage::MatrixFree { per_spring },
                    ) => {
                        operator_bytes(n, dofs, m, per_spring)
                            + if dy.nonlinear {
                                exact_bytes(n, m, per_spring)
                            } else {
                                0.0
                            }
                    }
                    (crate::solve::dynamics::Integrator::Verlet, Storage::Assembled) => {
                        solve_bytes(dim, n, couplings, Method::Cg, Storage::Assembled)
                    }
                    (crate::solve::dynamics::Integrator::Newmark, _) => {
                        solve_bytes(dim, n, couplings, Method::Cg, Storage::Assembled)
                            + solve_bytes(dim, n, couplings, plan.solver.method, Storage::Assembled)
                    }
                };
                let records = crate::scenes::dynamic::MAX_RECORDS as f64;
                let history = records * (dy.probes.len() as f64 * 48.0 + 48.0);
                let modes = if dofs <= crate::scenes::dynamic::MODES_LIMIT as f64 {
                    let pairs = 14.0;
                    solve_bytes(dim, n, couplings, Method::Cg, Storage::Assembled)
                        + if dofs <= crate::solve::eigen::DENSE_LIMIT as f64 {
                            2.0 * dofs * dofs * 8.0
                        } else {
                            fine_entries(dim, n, couplings) * ASSEMBLED_HIERARCHY
                                + dofs * pairs * 16.0 * 8.0
                        }
                } else {
                    0.0
                };
                // a release's static solve (the nonlinear one on its
                // assembled tangent, with a few more vectors), beside the
                // scene's dof map, masses and start and the solve's full
                // solution: 6 vectors of the dofs
                let release = if dy.release.is_empty() {
                    0.0
                } else if dy.nonlinear {
                    solve_bytes(dim, n, couplings, plan.solver.method, Storage::Assembled)
                        + newton
                        + 6.0 * dofs * 8.0
                } else {
                    solve_bytes(dim, n, couplings, plan.solver.method, storage) + 6.0 * dofs * 8.0
                };
                // beside the operator, one after the other: the modes'
                // solve, the release's and the integration
                k + modes.max(release).max(10.0 * dofs * 8.0) + history
            }
            ScenePlan::Drying(d) => {
                let breaks = (d.max_breaks as f64).min(m);
                let steps = d.steps as f64;
                solve_bytes(dim, n, couplings, plan.solver.method, Storage::Assembled)
                    + m * DRYING_SPRING_BYTES
                    + breaks * BREAK_BYTES
                    + steps * STEP_BYTES
            }
            ScenePlan::Homogenize(cell) => {
                let field = match cell {
                    Cell::Cubic { .. } | Cell::Triangular { .. } => format!("{at}.cells"),
                    Cell::Random { .. } => format!("{at}.size"),
                };
                charge_cell(&mut e, cell, field, &mut peak_scene, &mut peak_field)
            }
        };
        if !(memory <= peak_scene) {
            peak_scene = memory;
            peak_field = if matches!(s, ScenePlan::Drying(_)) && direct_dominates {
                "solver.method".into()
            } else {
                at
            };
        }
    }
    // the homogenized calibration's periodic cells, one at a time
    if let Some(cell) = plan.calibration_cells.first() {
        let field = "material.calibration".to_string();
        charge_cell(&mut e, cell, field, &mut peak_scene, &mut peak_field);
    }
    let rest = network_bytes + shared + peak_scene;
    // `!(a <= b)` on purpose: a NaN figure counts as the larger
    let generation_peaks = !rest.is_nan() && !(generation_bytes <= rest);
    e.memory_bytes = PROCESS_BYTES
        + if generation_peaks {
            generation_bytes
        } else {
            rest
        };
    e.memory_field = if generation_peaks {
        match &plan.network {
            NetworkPlan::Given(_) => "network".into(),
            _ => "network.min_distance".into(),
        }
    } else if peak_scene > network_bytes + shared {
        peak_field
    } else if cached && direct_dominates {
        "solver.method".into()
    } else {
        network_field.into()
    };
    Ok(e)
}

/// Charge a periodic cell (a homogenize scene's, or the calibration's) to
/// `field`: its nodes and springs where they are the most, and its memory as
/// the peak when it is the largest; returns its memory.
// `!(a <= b)` on purpose: a NaN figure counts as the larger
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn charge_cell(
    e: &mut Estimate,
    cell: &Cell,
    field: String,
    peak: &mut f64,
    peak_field: &mut String,
) -> f64 {
    let (n, m, memory) = cell_size(cell);
    if !(n <= e.nodes) {
        e.nodes = n;
        e.nodes_field = field.clone();
    }
    if !(m <= e.springs) {
        e.springs = m;
        e.springs_field = field.clone();
    }
    if !(memory <= *peak) {
        *peak = memory;
        *peak_field = field;
    }
    memory
}

/// At most how many bytes the plan's artifact files take (from the network's
/// counts in `plan.estimate`), and the field that asks for the most.
pub fn artifact_bytes(plan: &Plan) -> (f64, String) {
    let c = &plan.estimate.network;
    // a triangular lattice has at most two angles per spring (six per node)
    let angles = match &plan.network {
        NetworkPlan::Triangular(t) if t.angular > 0.0 => 2.0 * c.springs,
        NetworkPlan::Given(g) => g.angles as f64,
        _ => 0.0,
    };
    let (n, m) = (
        c.nodes,
        crate::artifacts::format::bound_springs(c.springs, angles),
    );
    let d = plan.shape.dim() as f64;
    let (mut total, mut most, mut field) = (0.0, 0.0, String::from("scenes"));
    // a cantilever's profile has a point per lattice layer along x by default
    let layers = match &plan.network {
        NetworkPlan::Cubic(p) => {
            let (lo, hi) = plan.shape.bounds();
            (hi[0] - lo[0]) / p.spacing + 2.0
        }
        _ => 16.0,
    };
    for (s, a) in plan.scenes.iter().zip(&plan.artifacts) {
        // the summaries: profile rows; drying: broken-spring rows, the top
        // view (nodes and cuts) and the step rows
        let summary = match s {
            ScenePlan::Cantilever(cs) => cs.samples.map_or(layers, |s| s as f64).max(2.0) * 100.0,
            ScenePlan::PointForce(p) => 200.0 + p.samples as f64 * 130.0,
            ScenePlan::Drying(d) => {
                (d.max_breaks as f64).min(m) * 250.0 + n * 100.0 + d.steps as f64 * 80.0
            }
            _ => 0.0,
        };
        // a load scene's VTK XML adds the node stress (6 x f64), a modes
        // scene a shape per mode (3 x f64)
        let vtk_extra = match s {
            ScenePlan::Load(_) => n * 48.0,
            ScenePlan::Modes(md) => n * 24.0 * md.count as f64,
            _ => 0.0,
        };
        // a dynamic scene's stored frames: a VTU each and the .pvd, or one
        // npz of f32 (frames of a duration counted at the most kept)
        let frames = match s {
            ScenePlan::Dynamic(dy) if dy.store_frames => {
                use crate::scenes::dynamic::{frames, Length};
                let every = dy.frame_every.unwrap_or(1);
                match dy.length {
                    Length::Steps(steps) => frames::count(steps, every),
                    Length::Duration(_) => frames::MAX_STORED_FRAMES,
                }
                .min(frames::MAX_STORED_FRAMES) as f64
            }
            _ => 0.0,
        };
        let bytes: f64 = a
            .formats
            .iter()
            .map(|f| match f {
                Format::Summary => summary,
                Format::Vtu => {
                    f.max_bytes(n, m, d) + vtk_extra + frames * (f.max_bytes(n, m, d) + 200.0)
                }
                Format::Vtp => f.max_bytes(n, m, d) + vtk_extra,
                Format::Npz => f.max_bytes(n, m, d) + frames * (n * d * 4.0 + 16.0) + 1024.0,
                // a dynamic scene's deck: the start's data file (the network,
                // velocities, the loads' forces) and the script (its groups)
                Format::Lammps | Format::LammpsGz if matches!(s, ScenePlan::Dynamic(_)) => {
                    let loads = match s {
                        ScenePlan::Dynamic(dy) => dy.loads.len() as f64,
                        _ => 0.0,
                    };
                    2.0 * f.max_bytes(n, m, d) + n * (80.0 + 75.0 * loads) + n * 12.0 + 4096.0
                }
                // a modes scene's view holds its shapes as frames
                Format::View => {
                    let frames = match s {
                        ScenePlan::Modes(md) => md.count as f64,
                        _ => 0.0,
                    };
                    let most = 2.0 * crate::artifacts::view::MAX_SPRINGS as f64;
                    let nodes = if m <= most / 2.0 { n } else { n.min(most) };
                    // a mesh shape's surface: 12 bytes a triangle, and
                    // at most 3 vertices of 12 each
                    let surface = match &plan.shape {
                        crate::geometry::Shape::Mesh(ms)
                            if ms.summary.triangles
                                <= crate::artifacts::view::MAX_SURFACE_TRIANGLES =>
                        {
                            48.0 * ms.summary.triangles as f64
                        }
                        _ => 0.0,
                    };
                    f.max_bytes(n, m, d)
                        + crate::artifacts::format::view_frames_bytes(nodes, frames)
                        + surface
                }
                f => f.max_bytes(n, m, d),
            })
            .sum();
        total += bytes;
        // `!(a <= b)` on purpose: a NaN figure counts as the larger
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(bytes <= most) {
            most = bytes;
            field = if a.field.is_empty() {
                "artifacts".into()
            } else {
                a.field.clone()
            };
        }
    }
    (total, field)
}
