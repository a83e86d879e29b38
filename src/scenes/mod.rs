//! Scenes: the measurements a job asks for, one file each. A scene takes the built,
//! calibrated network and returns a serialisable result that carries its own error
//! against theory.

pub mod cantilever;
pub mod common;
pub mod drying;
pub mod dynamic;
pub mod homogenize;
pub mod load;
pub mod modes;
pub mod moduli;
pub mod point_force;
pub mod uniaxial;
pub mod validity;

use serde::{Deserialize, Serialize};

/// The result of one scene; serialised with its `kind`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SceneResult {
    Moduli(moduli::ModuliResult),
    Uniaxial(uniaxial::UniaxialResult),
    Cantilever(cantilever::CantileverResult),
    Homogenize(homogenize::HomogenizeResult),
    PointForce(point_force::PointForceResult),
    Drying(Box<drying::DryingResult>),
    Load(Box<load::LoadResult>),
    Modes(Box<modes::ModesResult>),
    Dynamic(Box<dynamic::DynamicResult>),
}
