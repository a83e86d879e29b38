//! Dense eigenpairs of a small system: A = M^-1/2 K M^-1/2 (M diagonal)
//! through faer's self-adjoint eigendecomposition, u = M^-1/2 y.

use std::borrow::Cow;

use faer::{Mat, Side};

use super::{EigenReport, Eigenpairs, Problem};
use crate::control::Control;
use crate::error::{Error, Result};

pub fn lowest(p: &Problem, ctl: &Control) -> Result<Eigenpairs> {
    let k = p.stiffness;
    let n = k.nrows;
    let s: Vec<f64> = p.mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let mut a = Mat::<f64>::zeros(n, n);
    for r in 0..n {
        let (cols, vals) = k.row(r);
        for (&c, &v) in cols.iter().zip(vals) {
            let c = c as usize;
            a[(r, c)] = s[r] * v * s[c];
        }
    }
    ctl.check()?;
    ctl.stage("eigen", 0.1);
    let evd = a.self_adjoint_eigen(Side::Lower).map_err(|e| {
        Error::failed(
            "eigen",
            format!("the dense eigendecomposition failed: {e:?}"),
        )
    })?;
    ctl.stage("eigen", 1.0);
    let (u, d) = (evd.U(), evd.S());
    let d = d.column_vector();
    let values: Vec<f64> = (0..p.count).map(|j| d[j]).collect();
    let vectors: Vec<Vec<f64>> = (0..p.count)
        .map(|j| (0..n).map(|i| s[i] * u[(i, j)]).collect())
        .collect();
    Ok(Eigenpairs {
        values,
        vectors,
        report: EigenReport {
            method: Cow::Borrowed("dense"),
            unknowns: n,
            iterations: 0,
            block_size: None,
            tolerance: 0.0,
            preconditioner: None,
            seconds: 0.0,
        },
    })
}
