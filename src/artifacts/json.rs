//! The JSON artifact (`.json`, for networks up to
//! [`super::format::JSON_MAX_NODES`] nodes): positions, springs,
//! displacements and constraints (and angular springs when the network has
//! them) and node masses, streamed to the file: its size in memory
//! does not grow with the network.

use std::io::Write;

use serde_json::json;

use super::Fields;
use crate::network::Network;

/// A sequence serialised straight from an iterator (no intermediate values).
struct Seq<F>(F);

impl<I, F> serde::Serialize for Seq<F>
where
    F: Fn() -> I,
    I: Iterator,
    I::Item: serde::Serialize,
{
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_seq((self.0)())
    }
}

#[derive(serde::Serialize)]
struct Table<R> {
    columns: &'static [&'static str],
    rows: R,
}

/// The JSON artifact, streamed to the file: its size in memory does not grow
/// with the network. Keys in alphabetical order, as a JSON map prints them.
#[derive(serde::Serialize)]
struct JsonDoc<A, B, C, D, E, G, H> {
    #[serde(skip_serializing_if = "Option::is_none")]
    angles: Option<Table<G>>,
    constrained: Table<A>,
    dimension: usize,
    displacements: B,
    masses: H,
    positions: C,
    removed_springs: D,
    springs: Table<E>,
    units: serde_json::Value,
}

pub fn write(mut w: impl Write, net: &Network, f: &Fields) -> std::io::Result<()> {
    let d = net.dim;
    let sp = &net.springs;
    let an = &net.angles;
    let doc = JsonDoc {
        angles: (!an.is_empty()).then_some(Table {
            columns: &["center", "a", "b", "beta", "rest_angle"],
            rows: Seq(|| {
                (0..an.len()).map(|t| (an.center[t], an.a[t], an.b[t], an.beta[t], an.rest[t]))
            }),
        }),
        constrained: Table {
            columns: &["node", "component"],
            rows: Seq(|| {
                f.fixed
                    .iter()
                    .enumerate()
                    .filter(|(_, &x)| x)
                    .map(|(dof, _)| [dof / d, dof % d])
            }),
        },
        dimension: d,
        displacements: Seq(|| f.displacement.chunks(d)),
        masses: &net.mass,
        positions: Seq(|| net.pos.iter().map(|p| &p[..d])),
        removed_springs: Seq(|| (0..f.removed.len()).filter(|&s| f.removed[s])),
        springs: Table {
            columns: &["i", "j", "k", "rest_length"],
            rows: Seq(|| (0..sp.len()).map(|s| (sp.i[s], sp.j[s], sp.k[s], sp.rest[s]))),
        },
        units: json!({"length": "a0", "spring_constant": "k0", "force": "k0 a0", "angle": "rad", "mass": "m0", "angular_constant": "k0 a0^2 per rad^2, energy (beta/2)(theta - rest_angle)^2"}),
    };
    serde_json::to_writer(&mut w, &doc)?;
    w.flush()
}
