//! The `modes` scene's JSON parameters (`scenes[i]` with `"kind": "modes"`)
//! and their resolution into [`crate::scenes::modes::ModesParams`]. Its
//! supports are the `load` scene's (`load.rs`), holding components at zero
//! only: an imposed displacement has no meaning for a free vibration.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::network::Counts;
use crate::scenes::load::{Support, SupportKind};
use crate::scenes::modes::{ModesParams, MAX_COUNT};

use super::load::{supports_params, SupportSpec};

/// Scene `modes`: the lowest free vibrations against beam theory
/// (physics.md 4.7).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModesSpec {
    /// Elastic modes to compute (the lowest), default 10; at most the free
    /// degrees of freedom less the rigid-body modes the supports leave. The
    /// rigid-body modes of a body not fully held are reported apart.
    #[serde(default = "default_count")]
    #[schema(default = 10, minimum = 1, maximum = 200)]
    pub count: usize,
    /// The held regions, as the `load` scene's (`fix` only); default: the
    /// first node layer at x-min clamped (the cantilever's); `[]`: a free
    /// body.
    #[serde(default)]
    pub supports: Option<Vec<SupportSpec>>,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

fn default_count() -> usize {
    10
}

/// The supports of a scene that holds components at zero only (`modes`,
/// `dynamic`): None for the default clamp; a `displacement` is refused on its
/// path with `why`.
pub(crate) fn fixed_supports(
    list: Option<&[SupportSpec]>,
    at: &str,
    why: &str,
) -> Result<Option<Vec<Support>>> {
    let Some(list) = list else { return Ok(None) };
    let s = supports_params(list, at)?;
    if let Some(x) = s
        .iter()
        .find(|s| matches!(s.kind, SupportKind::Displacement(_)))
    {
        return Err(Error::invalid(format!("{}.displacement", x.at), why));
    }
    Ok(Some(s))
}

impl ModesSpec {
    /// The scene's parameters; `at` is the scene's path (`scenes[2]`).
    pub fn params(&self, at: &str) -> Result<ModesParams> {
        if self.count == 0 || self.count > MAX_COUNT {
            return Err(Error::invalid(
                format!("{at}.count"),
                format!("must be 1 to {MAX_COUNT}, got {}", self.count),
            ));
        }
        let supports = fixed_supports(
            self.supports.as_deref(),
            at,
            "a modes support holds components at zero: give fix (a displacement has no meaning for a free vibration)",
        )?;
        Ok(ModesParams {
            at: at.to_string(),
            count: self.count,
            supports,
        })
    }
}

/// The refusals the shape alone decides: a support region outside the
/// object.
pub fn check_on(params: &ModesParams, shape: &Shape) -> Result<()> {
    for s in params.supports.iter().flatten() {
        s.region.check_on(shape, &format!("{}.region", s.at))?;
    }
    Ok(())
}

/// The refusal the network's counts decide before it is built: more modes
/// than the degrees of freedom of all its nodes (`nodes` exact, or an upper
/// bound: a random network's target count before its floppy nodes are
/// pruned). The exact free dofs, less the supports' and the rigid-body
/// modes, need the built network: the scene checks those when it runs.
pub fn check_count(params: &ModesParams, dim: usize, nodes: &Counts) -> Result<()> {
    let dofs = dim as f64 * nodes.nodes;
    if params.count as f64 > dofs {
        return Err(Error::invalid(
            format!("{}.count", params.at),
            format!(
                "{} modes asked, but the network has {}{} nodes, {} degrees of freedom before the supports hold theirs: ask for fewer (the exact free degrees of freedom, less the supports' and the rigid-body modes, are checked when the network is built)",
                params.count,
                if nodes.exact { "" } else { "at most " },
                nodes.nodes,
                dofs
            ),
        ));
    }
    Ok(())
}
