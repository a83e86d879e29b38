//! What a `dynamic` scene measures from its records: the energy balance,
//! a probe's frequency against the beam theories and the network's modes,
//! the pulse's arrival speed against the bar, P and S speeds, and which
//! theory applies.

use super::*;

pub(super) fn energy_record(e: &[dynamics::Energies]) -> EnergyRecord {
    let e0 = e.first().copied().unwrap_or_default();
    let scale = e
        .iter()
        .map(|x| x.total().max(x.work.abs()).max(x.dissipated.abs()))
        .fold(e0.total(), f64::max)
        .max(f64::MIN_POSITIVE);
    let balance: Vec<f64> = e
        .iter()
        .map(|x| (x.total() + x.dissipated - x.work - e0.total()) / scale)
        .collect();
    EnergyRecord {
        kinetic: e.iter().map(|x| x.kinetic).collect(),
        elastic: e.iter().map(|x| x.elastic).collect(),
        dissipated: e.iter().map(|x| x.dissipated).collect(),
        work: e.iter().map(|x| x.work).collect(),
        max_balance_error: balance.iter().fold(0.0, |m, b| m.max(b.abs())),
        balance_error: balance,
        scale,
        conserved_drift: e
            .iter()
            .map(|x| (x.conserved - e0.conserved).abs() / scale)
            .fold(0.0, f64::max),
    }
}

/// A probe's dominant frequency and its comparisons.
pub(super) fn frequency_of(
    u: &[Vec3],
    sample_dt: f64,
    b: Option<&Beam>,
    modes: &[f64],
    integrator: Integrator,
    dt: f64,
) -> Option<Frequency> {
    let variance = |c: usize| {
        let m = u.iter().map(|x| x[c]).sum::<f64>() / u.len().max(1) as f64;
        u.iter().map(|x| (x[c] - m).powi(2)).sum::<f64>()
    };
    let c = (0..3).max_by(|&a, &b| variance(a).total_cmp(&variance(b)))?;
    let signal: Vec<f64> = u.iter().map(|x| x[c]).collect();
    let peak = signal::peak(&signal, sample_dt)?;
    let f = peak.frequency;
    let kind = ["axial", "bending_y", "bending_z"][c];
    let th = b.and_then(|b| {
        (1..=6)
            .filter_map(|order| theory_of(b, kind, order).map(|t| (order, t.0)))
            .min_by(|x, y| (x.1 - f).abs().total_cmp(&(y.1 - f).abs()))
    });
    let mode = modes
        .iter()
        .copied()
        .min_by(|x, y| (x - f).abs().total_cmp(&(y - f).abs()));
    let two_pi = 2.0 * std::f64::consts::PI;
    let shift = mode.and_then(|m| {
        let w = two_pi * m;
        let wt = match integrator {
            Integrator::Verlet => waves::verlet_frequency(w, dt)?,
            Integrator::Newmark => waves::newmark_frequency(w, dt),
        };
        Some(rel(wt, w))
    });
    Some(Frequency {
        measured: f,
        component: ["x", "y", "z"][c].into(),
        method: "peak of the Hann-windowed Fourier transform of the mean-removed displacement, refined by golden-section search".into(),
        cycles: peak.cycles,
        resolution: peak.resolution,
        theory_mode: th.map(|(o, _)| format!("{kind} {o}").into()),
        theory: th.map(|t| t.1),
        error: th.map(|t| rel(f, t.1)),
        network_mode: mode,
        error_vs_network_mode: mode.map(|m| rel(f, m)),
        integrator_shift: shift,
    })
}

/// The front's speed of the first pulse, from two probes or more.
pub(super) fn wave_speed(
    p: &DynamicParams,
    shape: &Shape,
    times: &[f64],
    probes: &[ProbeRecord],
    (bar, pc, sc): (f64, f64, f64),
) -> Option<WaveSpeed> {
    let (load, duration) = p.loads.iter().find_map(|(l, h)| match h {
        History::Pulse { duration } => Some((l, *duration)),
        History::Step => None,
    })?;
    let dir = match load {
        Load::Force { force, .. } => *force,
        Load::Gravity { acceleration, .. } => *acceleration,
        Load::Pressure { .. } => return None,
    };
    let norm = dir.iter().map(|x| x * x).sum::<f64>().sqrt();
    if probes.len() < 2 || norm == 0.0 {
        return None;
    }
    let e = dir.map(|x| x / norm);
    let mut arrivals: Vec<(f64, usize)> = probes
        .iter()
        .enumerate()
        .filter_map(|(k, pr)| {
            let s: Vec<f64> = pr
                .velocity
                .iter()
                .map(|v| v[0] * e[0] + v[1] * e[1] + v[2] * e[2])
                .collect();
            signal::arrival(times, &s).map(|t| (t, k))
        })
        .collect();
    if arrivals.len() < 2 {
        return None;
    }
    arrivals.sort_by(|a, b| a.0.total_cmp(&b.0));
    let first = probes[arrivals[0].1].position;
    let lastp = probes[arrivals[arrivals.len() - 1].1].position;
    let line: Vec3 = [0, 1, 2].map(|c| lastp[c] - first[c]);
    let len = line.iter().map(|x| x * x).sum::<f64>().sqrt();
    if len == 0.0 {
        return None;
    }
    let dhat = line.map(|x| x / len);
    let distances: Vec<f64> = arrivals
        .iter()
        .map(|&(_, k)| {
            (0..3)
                .map(|c| (probes[k].position[c] - first[c]) * dhat[c])
                .sum()
        })
        .collect();
    let ts: Vec<f64> = arrivals.iter().map(|a| a.0).collect();
    let (slope, _) = fit_line(&ts, &distances)?;
    let cos = (0..3).map(|c| e[c] * dhat[c]).sum::<f64>().abs();
    let polarisation = if cos >= 0.9 {
        "longitudinal"
    } else if cos <= 0.3 {
        "transverse"
    } else {
        "oblique"
    };
    // the section across the line: the largest extent of the other axes
    let (lo, hi) = shape.bounds();
    let along = (0..shape.dim())
        .max_by(|&a, &b| dhat[a].abs().total_cmp(&dhat[b].abs()))
        .unwrap_or(0);
    let section = (0..shape.dim())
        .filter(|&c| c != along)
        .map(|c| hi[c] - lo[c])
        .fold(0.0, f64::max);
    let pulse_length = bar * duration;
    let applies = match polarisation {
        "longitudinal" if pulse_length >= 5.0 * section => "bar",
        "longitudinal" if pc * duration <= 0.5 * section => "p_wave",
        "transverse" if sc * duration <= 0.5 * section => "s_wave",
        _ => "none",
    };
    let error = match applies {
        "bar" => Some(rel(slope, bar)),
        "p_wave" => Some(rel(slope, pc)),
        "s_wave" => Some(rel(slope, sc)),
        _ => None,
    };
    Some(WaveSpeed {
        polarisation: polarisation.into(),
        distances,
        arrivals: ts,
        measured: slope,
        bar_speed: bar,
        p_speed: pc,
        s_speed: sc,
        error_vs_bar: rel(slope, bar),
        error_vs_p: rel(slope, pc),
        error_vs_s: rel(slope, sc),
        applies: applies.into(),
        error,
        pulse_length,
        section,
    })
}

pub(super) fn validity_of(
    b: Option<&Beam>,
    wave: Option<&WaveSpeed>,
) -> (Cow<'static, str>, Vec<Validity>) {
    let mut text = String::from(
        "frequencies: each probe's dominant one against the bar theories of the modes scene (a box along x clamped at x-min or free; the component read names the type: x axial, y and z bending; the order is the nearest in frequency) and against the network's own nearest mode, which differs from the measured one by the integrator's shift at this dt (verlet (2/dt) asin(omega dt/2), newmark (2/dt) atan(omega dt/2)) and the record's resolution",
    );
    let mut validity = Vec::new();
    match b {
        Some(b) => {
            let h = b.sides[0].max(b.sides[1]);
            validity.push(Validity::bounded(
                &["probes[].frequency.error"],
                format!("the bar theories need the span long against the section: L/h >= {SLENDER_TIMOSHENKO}"),
                "L/h",
                b.bar.length / h,
                Some(SLENDER_TIMOSHENKO),
                None,
            ));
        }
        None => validity.push(Validity::of_kind(
            &["probes[].frequency.error"],
            "a box along x clamped at x-min or free",
            "shape and supports",
            false,
        )),
    }
    if let Some(w) = wave {
        text.push_str("; wave speed: the front's (half the peak speed along the pulse's force at each probe, a line fit of distance against arrival) against sqrt(E/rho) for a pulse at least 5 sections long (a bar wave), sqrt((lambda+2mu)/rho) or sqrt(mu/rho) for one at most half a section long (bulk P and S waves, before the lateral surfaces' reflections reach the probes)");
        validity.push(Validity::of_kind(
            &["wave.error"],
            "a longitudinal pulse at least 5 sections long (bar), or a pulse at most half a section long (P or S)",
            "pulse length against section",
            w.applies != "none",
        ));
    }
    (text.into(), validity)
}
