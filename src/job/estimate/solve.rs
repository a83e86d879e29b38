//! What a linear solve allocates, per method and storage: the model the job's
//! estimate charges for the shared solve and for each scene's own solves,
//! fitted on the peaks that `cargo bench --bench paper -- --memory` measures
//! (docs/benchmarks.md).

use crate::solve::{Method, DIRECT_LIMIT};

/// How a linear solve holds its free-dof stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// Assembled CSR (the direct and CG solvers, angular springs, the
    /// drying solver, a nonlinear solve's tangent).
    Assembled,
    /// Matrix-free under multigrid (`solve/matrix_free.rs`); `per_spring`:
    /// one (k, n) table entry per spring (random networks; a lattice shares
    /// a few).
    MatrixFree { per_spring: bool },
}

/// Peak bytes of a linear solve of a network with `nodes` nodes and `springs`
/// couplings in `dim` dimensions, per method (`auto` as the solver chooses it),
/// calibrated on the peaks measured by `cargo bench --bench paper -- --memory`
/// (docs/benchmarks.md): ten vectors, and
/// - assembled: the free-dof stiffness (d^2 (N + 2M) entries of 12 bytes,
///   the spring offsets), and
///   - direct: the Cholesky factor, whose fill with the nested-dissection
///     ordering grew as n^(4/3) in 3D (267 n^(4/3) bytes fits 2.7e3 to 9e4
///     unknowns) and as n log2 n in 2D (6.3 n log2 n entries from 4.6e4
///     to 1.8e5 unknowns of a triangular sheet; 72 n log2 n bytes charged);
///   - cg: the 3x3 block-Jacobi inverse;
///   - multigrid: the f32 hierarchy with shared row patterns, the set-up's
///     transients and the cycle's vectors, 14.8 bytes per fine entry;
/// - matrix-free multigrid: the operator (`operator_bytes`), and the f32
///   hierarchy with the set-up's transients
///   (the fine rows are computed as read, never stored): 4.6 bytes per
///   fine entry for cubic lattices (3 x 3 x 3 block aggregates), 7.5 for
///   3D random and given networks (greedy aggregates, denser levels), 10 in
///   2D, plus `MATRIX_FREE_BASE` (fitted: with the rest of the job, 6-20%
///   above the peaks measured from 10^5 to 8 x 10^6 nodes,
///   docs/benchmarks.md).
pub fn solve_bytes(dim: usize, nodes: f64, springs: f64, method: Method, storage: Storage) -> f64 {
    let d = dim as f64;
    let rows = d * nodes;
    let nnz = fine_entries(dim, nodes, springs);
    let matrix = nnz * 12.0 + rows * 8.0 + springs * 8.0 + nodes * 12.0;
    let vectors = 10.0 * rows * 8.0;
    let direct = if dim == 3 {
        267.0 * rows.powf(4.0 / 3.0)
    } else {
        72.0 * rows * rows.max(2.0).log2()
    };
    let multigrid = match storage {
        Storage::Assembled => matrix + nnz * ASSEMBLED_HIERARCHY,
        Storage::MatrixFree { per_spring } => {
            MATRIX_FREE_BASE
                + operator_bytes(nodes, rows, springs, per_spring)
                + nnz
                    * match (dim, per_spring) {
                        (3, false) => 4.6,
                        (3, true) => 7.5,
                        // 2D: greedy aggregates of 3 modes, fewer entries
                        // per row for the same vectors and pieces
                        _ => 10.0,
                    }
        }
    };
    let own = match method {
        Method::Direct => matrix + direct,
        Method::Cg => matrix + nodes * d * d * 8.0,
        Method::Multigrid => multigrid,
        Method::Auto if rows <= DIRECT_LIMIT as f64 => matrix + direct,
        // the solver decides on the free dofs, fewer than d N by the fixed
        // and pruned ones: near its limit either method may run
        Method::Auto if rows <= AUTO_BAND * DIRECT_LIMIT as f64 => (matrix + direct).max(multigrid),
        Method::Auto => multigrid,
    };
    vectors + own
}

/// Entries of the free-dof stiffness of `nodes` nodes and `springs`
/// couplings: a d x d block per node and two per coupling.
pub(super) fn fine_entries(dim: usize, nodes: f64, springs: f64) -> f64 {
    (dim * dim) as f64 * (nodes + 2.0 * springs)
}

/// Bytes per fine entry of the multigrid of an assembled stiffness: its f32
/// hierarchy with shared row patterns, the set-up's transients and the
/// cycle's vectors (`solve_bytes`).
pub(super) const ASSEMBLED_HIERARCHY: f64 = 14.8;

/// Bytes of the matrix-free operator (`solve/matrix_free/`): the row maps,
/// 13 bytes a node and 4 a row, and the spring ends. A lattice's nodes share
/// a few patterns of ends, 4 bytes a node (`patterns`); a random or given
/// network's (`per_spring`) keep a neighbour and a code per spring end, 16
/// bytes a spring, and a (k, n) table entry per spring, 32.
pub(super) fn operator_bytes(nodes: f64, rows: f64, springs: f64, per_spring: bool) -> f64 {
    nodes * 13.0
        + rows * 4.0
        + if per_spring {
            springs * (16.0 + 32.0)
        } else {
            nodes * 4.0
        }
}

/// Bytes of the geometrically exact springs' ends beside the operator
/// (`solve/matrix_free/exact.rs`): a lattice's patterns, 4 bytes a node; else
/// a row and a code per spring end, 16 bytes a spring, and a (k, r0, rest,
/// pre) entry per spring, 48.
pub(super) fn exact_bytes(nodes: f64, springs: f64, per_spring: bool) -> f64 {
    if per_spring {
        springs * (16.0 + 48.0)
    } else {
        nodes * 4.0
    }
}

/// What a matrix-free multigrid solve holds whatever its size, beyond
/// the job's `PROCESS_BYTES`: the threads' set-up scratch, the dense coarsest factor
/// (up to 800 unknowns), the allocator's arenas.
const MATRIX_FREE_BASE: f64 = 12.0 * 1048576.0;

/// `auto` below `AUTO_BAND` times the solver's direct limit in d N may run
/// direct: the solver counts the free dofs, fewer by the fixed and pruned
/// ones (a clamped face or gripped ends: a few percent).
const AUTO_BAND: f64 = 1.1;

/// The method whose memory a linear solve of `nodes` nodes is charged:
/// `auto` as the solver may choose it (direct up to `DIRECT_LIMIT` free
/// unknowns).
pub(super) fn effective_method(dim: usize, nodes: f64, method: Method) -> Method {
    match method {
        Method::Auto if dim as f64 * nodes <= AUTO_BAND * DIRECT_LIMIT as f64 => Method::Direct,
        Method::Auto => Method::Multigrid,
        m => m,
    }
}
