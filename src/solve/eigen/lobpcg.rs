//! LOBPCG (Knyazev 2001) for the lowest pairs of K u = lambda M u, M
//! diagonal, preconditioned by the multigrid V-cycle of K (of K + shift M
//! when the supports leave rigid-body modes, which make K singular).
//!
//! Written here, not taken from a crate: the Rust crates that have LOBPCG
//! (linfa-linalg) work on dense ndarray operators without a generalized
//! diagonal M or a preconditioner of our own multigrid.
//!
//! The basis [X, W, P] is kept M-orthonormal block by block, so that K is
//! applied once per iteration to the new directions W only: K X and K P are
//! carried along as the same combinations of stored products as X and P
//! (the implicit products of Hetmaniuk and Lehoucq 2006 and Duersch, Shao,
//! Yang and Gu 2018). Each iteration:
//! - residuals R = K X - M X Lambda; the wanted columns whose residual meets
//!   the tolerance are soft-locked: they stay in the basis, but get no new
//!   search direction (no V-cycle);
//! - W = T R for the others (T the V-cycle), M-orthogonalised against X and
//!   P (twice: classical Gram-Schmidt twice is enough, Giraud et al. 2005),
//!   then M-orthonormalised by SVQB (Stathopoulos and Wu 2002: the Gram
//!   matrix's eigendecomposition, directions below round-off dropped, again
//!   when it was ill-conditioned); K W is the one sparse product;
//! - Rayleigh-Ritz on the M-orthonormal [X, W, P]: the Ritz coefficients C
//!   give X = S C and K X = (K S) C;
//! - P spans the part of span{X_old, X_new} M-orthogonal to X_new, taken in
//!   the Ritz problem's coordinates (the complement of C within [E_X, C]),
//!   so it is M-orthonormal and M-orthogonal to X without a product with M
//!   or K on the long vectors.
//!
//! The carried K X drifts from K applied to X by round-off; when every
//! wanted pair looks converged, K X is recomputed and the residuals checked
//! again, so a reported pair's residual is its true one. The block holds the
//! pairs asked for plus guard vectors, which converge the wanted ones faster
//! and are never reported. The starting block is a fixed ChaCha8 stream: the
//! same problem gives the same pairs.

use std::borrow::Cow;
use std::time::Instant;

use faer::{Mat, Side};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::tall::{gram, sub_assign, times};
use super::{EigenReport, Eigenpairs, Problem};
use crate::control::{Control, Progress};
use crate::error::{Error, Result};
use crate::solve::amg::block::mul_block;
use crate::solve::amg::Amg;
use crate::solve::cg::Preconditioner;
use crate::solve::csr::{norm, Csr};
use crate::solve::operator::Operator;

/// The seed of the starting block.
const SEED: u64 = 0x006d_6f64_6573;

/// The relative shift of K + shift M that the preconditioner of a free body
/// factors, times max K_ii / m_i (about a quarter of lambda_max).
const SHIFT: f64 = 1e-3;

/// A column's relative residual cannot fall below about eps lambda_max /
/// lambda (K u is the small difference of large terms; lambda_max here
/// Gershgorin's bound): a column within this multiple of that floor counts
/// as converged whatever the tolerance. The residuals of the lowest pairs of
/// a 10^4-node bar stalled at 1.5 times the floor.
const FLOOR: f64 = 10.0;

/// K X is recomputed from X at least this often (iterations), besides at
/// every claimed convergence.
const REFRESH: usize = 20;

/// The diagonal preconditioner of a matrix of no network.
struct Jacobi(Vec<f64>);

impl Preconditioner for Jacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        for ((z, r), d) in z.iter_mut().zip(r).zip(&self.0) {
            *z = r * d;
        }
    }
}

/// Block size: the pairs asked for and guard vectors.
pub fn block_size(p: &Problem) -> usize {
    p.count + (p.count / 4).max(4)
}

/// K + shift M (a copy of K with the diagonal raised).
fn shifted(k: &Csr, mass: &[f64], shift: f64) -> Csr {
    let mut s = k.clone();
    for r in 0..s.nrows {
        let (lo, hi) = (s.row_ptr[r], s.row_ptr[r + 1]);
        for p in lo..hi {
            if s.col[p] as usize == r {
                s.val[p] += shift * mass[r];
            }
        }
    }
    s
}

/// The columns of `s` row by row (entry (i, c) at i k + c), the layout of
/// the block products.
fn to_rows(s: &Mat<f64>) -> Vec<f64> {
    let k = s.ncols();
    let mut b = vec![0.0; s.nrows() * k];
    for c in 0..k {
        for (i, v) in s.col_as_slice(c).iter().enumerate() {
            b[i * k + c] = *v;
        }
    }
    b
}

/// A block stored row by row back into columns.
fn from_rows(b: &[f64], n: usize, k: usize) -> Mat<f64> {
    let mut s = Mat::<f64>::zeros(n, k);
    for c in 0..k {
        for (i, v) in s.col_as_slice_mut(c).iter_mut().enumerate() {
            *v = b[i * k + c];
        }
    }
    s
}

/// K applied to the columns, K read once for all of them.
fn apply_cols(k: &Csr, s: &Mat<f64>) -> Mat<f64> {
    let (n, m) = (s.nrows(), s.ncols());
    if m == 0 {
        return Mat::zeros(n, 0);
    }
    let mut y = vec![0.0; n * m];
    mul_block(k, &to_rows(s), m, &mut y);
    from_rows(&y, n, m)
}

/// The columns of the blocks side by side.
fn hcat(blocks: &[&Mat<f64>]) -> Mat<f64> {
    let n = blocks.first().map_or(0, |b| b.nrows());
    let m: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = Mat::<f64>::zeros(n, m);
    let mut at = 0;
    for b in blocks {
        for j in 0..b.ncols() {
            out.col_as_slice_mut(at).copy_from_slice(b.col_as_slice(j));
            at += 1;
        }
    }
    out
}

/// Rows `rows` of a small matrix.
fn rows_of(c: &Mat<f64>, rows: std::ops::Range<usize>) -> Mat<f64> {
    Mat::from_fn(rows.len(), c.ncols(), |i, j| c[(rows.start + i, j)])
}

/// The symmetric eigendecomposition of the symmetric part of `g`.
fn sym_eigen(g: &Mat<f64>, what: &str) -> Result<(Vec<f64>, Mat<f64>)> {
    let k = g.nrows();
    let gs = Mat::from_fn(k, k, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
    let evd = gs
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::failed("eigen", format!("{what} failed: {e:?}")))?;
    let (v, l) = (evd.U(), evd.S().column_vector());
    Ok(((0..k).map(|i| l[i]).collect(), v.to_owned()))
}

/// The transform T (columns x kept) that M-orthonormalises the columns of
/// `s` (SVQB), dropping the directions whose Gram eigenvalue is below
/// round-off; None when nothing is left. `s T` is the new basis.
fn svqb_transform(s: &Mat<f64>, mass: &[f64]) -> Result<Option<(Mat<f64>, bool)>> {
    let g = gram(s, s, Some(mass));
    let k = g.nrows();
    let d: Vec<f64> = (0..k).map(|i| 1.0 / g[(i, i)].max(1e-300).sqrt()).collect();
    let gs = Mat::from_fn(k, k, |i, j| d[i] * g[(i, j)] * d[j]);
    let (l, v) = sym_eigen(&gs, "SVQB")?;
    let lmax = l.iter().copied().fold(0.0, f64::max);
    let keep: Vec<usize> = (0..k).filter(|&i| l[i] > 1e-14 * lmax).collect();
    if keep.is_empty() || lmax.is_nan() || lmax <= 0.0 {
        return Ok(None);
    }
    let t = Mat::from_fn(k, keep.len(), |i, c| {
        d[i] * v[(i, keep[c])] / l[keep[c]].sqrt()
    });
    let lmin = keep.iter().map(|&i| l[i]).fold(f64::INFINITY, f64::min);
    // well conditioned: one pass is orthonormal to round-off
    Ok(Some((t, lmin > 1e-6 * lmax)))
}

/// M-orthonormalise the columns of `s` by SVQB (up to three passes); None
/// when every direction is below round-off.
fn svqb(s: &Mat<f64>, mass: &[f64]) -> Result<Option<Mat<f64>>> {
    let mut s = s.clone();
    for _pass in 0..3 {
        let Some((t, good)) = svqb_transform(&s, mass)? else {
            return Ok(None);
        };
        s = times(&s, &t);
        if good {
            break;
        }
    }
    Ok(Some(s))
}

/// Remove from `w` its M-components along the M-orthonormal columns of each
/// block (twice).
fn project_out(w: &mut Mat<f64>, blocks: &[&Mat<f64>], mass: &[f64]) {
    for _pass in 0..2 {
        for b in blocks {
            if b.ncols() == 0 {
                continue;
            }
            let c = gram(b, w, Some(mass));
            sub_assign(w, &times(b, &c));
        }
    }
}

/// The figures of one iteration for the trace (seconds).
#[derive(Default)]
struct Times {
    precondition: f64,
    orthogonalise: f64,
    k: f64,
    ritz: f64,
}

pub fn lowest(p: &Problem, tol: f64, max_iterations: usize, ctl: &Control) -> Result<Eigenpairs> {
    let k = p.stiffness;
    let n = k.nrows;
    let mass = &p.mass;
    let nx = block_size(p).min(n / 3);
    let wanted = p.count;
    if nx < wanted {
        return Err(Error::failed(
            "eigen",
            format!("LOBPCG needs 3 x {wanted} unknowns at least, and has {n}"),
        ));
    }
    // the preconditioner: multigrid of K, or of K + shift M for a free body
    ctl.stage("setup", 0.0);
    let t_setup = Instant::now();
    let diag = k.diagonal();
    let scale = diag
        .iter()
        .zip(mass)
        .map(|(d, m)| d / m)
        .fold(0.0, f64::max);
    let shifted = (p.rigid > 0).then(|| shifted(k, mass, SHIFT * scale));
    let pre_matrix = shifted.as_ref().unwrap_or(k);
    let amg = match p.network {
        Some((net, dofs)) => Some(Amg::new(
            net,
            dofs,
            pre_matrix,
            pre_matrix as &dyn Operator,
            ctl,
        )?),
        None => None,
    };
    let jacobi = Jacobi(pre_matrix.diagonal().iter().map(|d| 1.0 / d).collect());
    // Gershgorin's bound of lambda_max of M^-1 K, for the round-off floor
    let lambda_max = (0..n)
        .map(|r| k.row(r).1.iter().map(|v| v.abs()).sum::<f64>() / mass[r])
        .fold(0.0, f64::max);
    ctl.stage("setup", 1.0);
    tracing::debug!(target: "msm::eigen", "setup {:.3} s, n {n}, block {nx}", t_setup.elapsed().as_secs_f64());

    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let x0 = Mat::from_fn(n, nx, |_, _| rng.random::<f64>() - 0.5);
    let mut x =
        svqb(&x0, mass)?.ok_or_else(|| Error::failed("eigen", "the LOBPCG start collapsed"))?;
    let mut kx = apply_cols(k, &x);
    let (l, v) = sym_eigen(&gram(&x, &kx, None), "Rayleigh-Ritz")?;
    let c = Mat::from_fn(x.ncols(), x.ncols(), |i, j| v[(i, j)]);
    x = times(&x, &c);
    kx = times(&kx, &c);
    let mut lambda = l;
    let nx = x.ncols();
    // P and K P (None before the first step)
    let mut pd: Option<(Mat<f64>, Mat<f64>)> = None;
    let mut iterations = 0;
    let mut since_refresh = 0;
    let mut fresh = true;
    let mut res = vec![f64::INFINITY; nx];
    let mut limit = vec![tol; nx];
    loop {
        // residuals and their scales
        let lambda_ref = lambda
            .get(p.rigid)
            .copied()
            .unwrap_or(lambda[nx - 1])
            .abs()
            .max(f64::MIN_POSITIVE);
        let mut r = Mat::<f64>::zeros(n, nx);
        for j in 0..nx {
            let (xc, kc) = (x.col_as_slice(j), kx.col_as_slice(j));
            let rc = r.col_as_slice_mut(j);
            for i in 0..n {
                rc[i] = kc[i] - lambda[j] * mass[i] * xc[i];
            }
            let mx: Vec<f64> = (0..n).map(|i| mass[i] * xc[i]).collect();
            let s = norm(kc).max(lambda_ref * norm(&mx));
            res[j] = norm(r.col_as_slice(j)) / s;
            let floor = FLOOR * f64::EPSILON * lambda_max / lambda[j].abs().max(lambda_ref);
            limit[j] = tol.max(floor);
        }
        let converged = (0..wanted).filter(|&j| res[j] <= limit[j]).count();
        ctl.progress(Progress {
            stage: "eigen",
            fraction: converged as f64 / wanted as f64,
            iteration: Some(iterations),
            residual: res[..wanted]
                .iter()
                .copied()
                .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b)))),
            detail: &[],
        });
        if converged == wanted || since_refresh >= REFRESH {
            if !fresh {
                // the carried K X against K applied to X
                kx = apply_cols(k, &x);
                fresh = true;
                since_refresh = 0;
                continue;
            }
            if converged == wanted {
                break;
            }
        }
        if iterations >= max_iterations {
            return Err(Error::failed(
                "eigen",
                format!(
                    "LOBPCG did not converge in {max_iterations} iterations: {converged} of {wanted} pairs within {tol:e}, the largest residual {:e}",
                    res[..wanted].iter().copied().fold(0.0, f64::max)
                ),
            ));
        }
        ctl.check()?;
        iterations += 1;
        since_refresh += 1;
        fresh = false;
        let mut took = Times::default();
        // soft locking: converged wanted columns get no new direction
        let active: Vec<usize> = (0..nx)
            .filter(|&j| j >= wanted || res[j] > limit[j])
            .collect();
        let t = Instant::now();
        let na = active.len();
        let mut w = match &amg {
            // the V-cycles of the active residuals together
            Some(m) => {
                let ra = Mat::from_fn(n, na, |i, c| r[(i, active[c])]);
                let mut z = vec![0.0; n * na];
                m.cycle_block(pre_matrix, &to_rows(&ra), na, &mut z);
                from_rows(&z, n, na)
            }
            None => {
                let mut w = Mat::<f64>::zeros(n, na);
                for (c, &j) in active.iter().enumerate() {
                    jacobi.apply(r.col_as_slice(j), w.col_as_slice_mut(c));
                }
                w
            }
        };
        took.precondition = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let empty = Mat::<f64>::zeros(n, 0);
        let p_block = pd.as_ref().map_or(&empty, |(p, _)| p);
        project_out(&mut w, &[&x, p_block], mass);
        let w = svqb(&w, mass)?;
        took.orthogonalise = t.elapsed().as_secs_f64();
        let Some(w) = w else {
            // every new direction is round-off: the block cannot improve
            return Err(Error::failed(
                "eigen",
                format!(
                    "LOBPCG stalled after {iterations} iterations: {converged} of {wanted} pairs within {tol:e}, the largest residual {:e}",
                    res[..wanted].iter().copied().fold(0.0, f64::max)
                ),
            ));
        };
        let t = Instant::now();
        let kw = apply_cols(k, &w);
        took.k = t.elapsed().as_secs_f64();
        // Rayleigh-Ritz on the M-orthonormal [X, W, P]
        let t = Instant::now();
        let (s, ks) = match &pd {
            Some((pp, kp)) => (hcat(&[&x, &w, pp]), hcat(&[&kx, &kw, kp])),
            None => (hcat(&[&x, &w]), hcat(&[&kx, &kw])),
        };
        let m = s.ncols();
        let (l, v) = sym_eigen(&gram(&s, &ks, None), "Rayleigh-Ritz")?;
        let c = Mat::from_fn(m, nx, |i, j| v[(i, j)]);
        // P: the complement of C within span{E_X, C} in the Ritz problem's
        // coordinates (E_X the old X's), for the active columns
        let cx = rows_of(&c, 0..nx);
        let ea = Mat::from_fn(m, active.len(), |i, a| {
            let e = f64::from(i == active[a]);
            e - (0..nx).map(|q| c[(i, q)] * cx[(active[a], q)]).sum::<f64>()
        });
        let g: Mat<f64> = ea.transpose() * &ea;
        let (gl, gv) = sym_eigen(&g, "the LOBPCG step")?;
        let gmax = gl.iter().copied().fold(0.0, f64::max);
        let keep: Vec<usize> = (0..gl.len())
            .filter(|&i| gl[i] > 1e-20 * gmax.max(1e-300) && gl[i] > 0.0)
            .collect();
        let z = ea
            * Mat::from_fn(active.len(), keep.len(), |i, q| {
                gv[(i, keep[q])] / gl[keep[q]].sqrt()
            });
        // one more orthogonalisation against C in the small space
        let z = &z - &c * (c.transpose() * &z);
        let zt = svqb_transform(&z, &vec![1.0; m])?;
        x = times(&s, &c);
        kx = times(&ks, &c);
        pd = zt.map(|(t, _)| {
            let z = &z * &t;
            (times(&s, &z), times(&ks, &z))
        });
        lambda = l[..nx].to_vec();
        took.ritz = t.elapsed().as_secs_f64();
        tracing::debug!(
            target: "msm::eigen",
            "it {iterations} active {} basis {m} pre {:.3} orth {:.3} k {:.3} ritz {:.3} res {:?}",
            active.len(),
            took.precondition,
            took.orthogonalise,
            took.k,
            took.ritz,
            res.iter().map(|r| format!("{r:.1e}")).collect::<Vec<_>>()
        );
    }
    let vectors = (0..wanted).map(|j| x.col_as_slice(j).to_vec()).collect();
    Ok(Eigenpairs {
        values: lambda[..wanted].to_vec(),
        vectors,
        report: EigenReport {
            method: Cow::Borrowed("lobpcg"),
            unknowns: n,
            iterations,
            block_size: Some(nx),
            tolerance: tol,
            preconditioner: Some(Cow::Borrowed(if amg.is_some() {
                "multigrid"
            } else {
                "jacobi"
            })),
            seconds: 0.0,
        },
    })
}
