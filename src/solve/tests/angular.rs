//! Angular springs: energy, forces and tangent, and the methods agreeing on them.

use super::*;

fn kirkwood_sheet() -> (Network, Vec<f64>) {
    let net = sheet([4.0, 2.0], 0.8);
    let u: Vec<f64> = (0..2 * net.nodes())
        .map(|i| 0.02 * ((i as f64 * 0.7).sin() + 0.3 * (i as f64 * 1.3).cos()))
        .collect();
    (net, u)
}

#[test]
fn angular_springs_assemble_their_energy_forces_and_exact_tangent() {
    let (net, u) = kirkwood_sheet();
    let n2 = 2 * net.nodes();
    let bc = BoundaryConditions::new(&net);
    let dofs = assemble::DofMap::new(&bc);
    let mut k = assemble::Stiffness::pattern(&net, &dofs);
    // the exact tangent is the derivative of the gradient
    k.fill(&net, &dofs, Some(&u), false);
    let mut g0 = vec![0.0; n2];
    let e0 = assemble::energy_and_gradient(&net, &u, &mut g0, None);
    let h = 1e-6;
    let mut col = vec![0.0; n2];
    for probe in [0usize, 7, 33, n2 / 2, n2 - 1] {
        let (mut up, mut um) = (u.clone(), u.clone());
        up[probe] += h;
        um[probe] -= h;
        let (mut gp, mut gm) = (vec![0.0; n2], vec![0.0; n2]);
        let ep = assemble::energy_and_gradient(&net, &up, &mut gp, None);
        let em = assemble::energy_and_gradient(&net, &um, &mut gm, None);
        // the gradient is the energy's derivative
        let fd = (ep - em) / (2.0 * h);
        assert!(
            (fd - g0[probe]).abs() < 1e-6 * (1.0 + e0),
            "{fd} vs {}",
            g0[probe]
        );
        let mut e = vec![0.0; n2];
        e[probe] = 1.0;
        k.matrix.mul_vec(&e, &mut col);
        for r in 0..n2 {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            assert!(
                (fd - col[r]).abs() < 1e-5,
                "K[{r}][{probe}] {} vs {fd}",
                col[r]
            );
        }
    }
    // the linear stiffness is the tangent at rest, and K u its linear forces
    k.fill(&net, &dofs, None, false);
    let mut ku = vec![0.0; n2];
    k.matrix.mul_vec(&u, &mut ku);
    let mut lin = vec![0.0; n2];
    assemble::linear_forces(&net, &u, &mut lin);
    assert!(rel_diff(&ku, &lin) < 1e-12);
    // rigid motions store no energy and the matrix kills them (3 in 2D)
    for mode in bc::rigid_modes(&net, None) {
        let mut km = vec![0.0; n2];
        k.matrix.mul_vec(&mode, &mut km);
        assert!(km.iter().map(|x| x.abs()).fold(0.0, f64::max) < 1e-10);
    }
}

#[test]
fn methods_agree_on_a_sheet_with_angular_springs() {
    let (net, _) = kirkwood_sheet();
    let mut bc = BoundaryConditions::new(&net);
    for v in 0..net.nodes() {
        let x = net.pos[v][0];
        if x < 0.3 {
            bc.fix(v as u32);
        } else if x > 3.7 {
            bc.add_force(v as u32, &[0.0, -0.01, 0.0]);
        }
    }
    let (ud, rd) = solve_with(&net, &bc, Method::Direct);
    assert!(rd.relative_residual < 1e-12);
    for method in [Method::Cg, Method::Multigrid] {
        let (u, r) = solve_with(&net, &bc, method);
        assert!(
            rel_diff(&u, &ud) < 1e-7,
            "{method:?}: {}",
            rel_diff(&u, &ud)
        );
        assert!(r.relative_residual < 1e-9);
    }
    // without its angles the same sheet is softer in bending
    let mut central = net.clone();
    central.angles = Angles::default();
    let (uc, _) = solve_with(&central, &bc, Method::Direct);
    let tip = |u: &[f64]| u.iter().skip(1).step_by(2).cloned().fold(0.0, f64::min);
    assert!(tip(&uc) < tip(&ud), "{} vs {}", tip(&uc), tip(&ud));
}

#[test]
fn angle_terms_land_on_the_free_rows_when_a_node_keeps_one_component() {
    // grips like uniaxial's: one component prescribed at vertices of angles
    let (net, u) = kirkwood_sheet();
    let mut bc = BoundaryConditions::new(&net);
    for v in 0..net.nodes() {
        if net.pos[v][0] < 0.3 || v % 7 == 0 {
            bc.prescribe(v as u32, 0, 0.0);
        }
        if v % 11 == 0 {
            bc.prescribe(v as u32, 1, 0.0);
        }
    }
    let dofs = assemble::DofMap::new(&bc);
    let mut k = assemble::Stiffness::pattern(&net, &dofs);
    k.fill(&net, &dofs, None, false);
    // u zero on the prescribed dofs: K_ff u_f equals the free rows of the
    // full network's linear forces
    let full = dofs.full(&dofs.gather(&u), &vec![0.0; u.len()]);
    let mut all = vec![0.0; u.len()];
    assemble::linear_forces(&net, &full, &mut all);
    let mut ku = vec![0.0; dofs.len()];
    k.matrix.mul_vec(&dofs.gather(&full), &mut ku);
    assert!(rel_diff(&ku, &dofs.gather(&all)) < 1e-12);
    // and the tangent at u likewise against finite differences of the gradient
    let mut t = assemble::Stiffness::pattern(&net, &dofs);
    t.fill(&net, &dofs, Some(&full), false);
    let n2 = u.len();
    let probe = dofs.dof[dofs.len() / 3] as usize;
    let h = 1e-6;
    let (mut up, mut um) = (full.clone(), full.clone());
    up[probe] += h;
    um[probe] -= h;
    let (mut gp, mut gm) = (vec![0.0; n2], vec![0.0; n2]);
    assemble::energy_and_gradient(&net, &up, &mut gp, None);
    assemble::energy_and_gradient(&net, &um, &mut gm, None);
    let mut e = vec![0.0; n2];
    e[probe] = 1.0;
    let mut col = vec![0.0; dofs.len()];
    t.matrix.mul_vec(&dofs.gather(&e), &mut col);
    for (f, &d) in dofs.dof.iter().enumerate() {
        let fd = (gp[d as usize] - gm[d as usize]) / (2.0 * h);
        assert!((fd - col[f]).abs() < 1e-5, "row {d}: {} vs {fd}", col[f]);
    }
}
