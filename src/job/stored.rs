//! The stored form of an admitted plan: `{"version": PLAN_VERSION, "plan":
//! {...}}` as JSON. The service keeps it with each job, so that the plan
//! admitted at POST is what runs, on any instance and after any restart,
//! with no second admission. A stored plan of another version is refused
//! with an error that says so; it is never read as this version's.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::job::plan::Plan;

/// The version of [`Plan`]'s stored form: raised whenever a change to the plan
/// or anything in it changes its JSON.
pub const PLAN_VERSION: u32 = 1;

#[derive(Serialize)]
struct Stored<'a> {
    version: u32,
    plan: &'a Plan,
}

#[derive(Deserialize)]
struct Version {
    version: Option<u64>,
}

#[derive(Deserialize)]
struct Read {
    plan: Plan,
}

impl Plan {
    /// The plan as JSON, with its version.
    pub fn to_stored(&self) -> String {
        serde_json::to_string(&Stored {
            version: PLAN_VERSION,
            plan: self,
        })
        .expect("a plan is plain data")
    }

    /// Read a plan stored by [`Plan::to_stored`]: refused when it is not
    /// JSON, has no version or another one, or does not hold a plan.
    pub fn from_stored(text: &str) -> Result<Plan> {
        let unreadable = |e: serde_json::Error| {
            Error::failed("plan", format!("the stored plan is unreadable: {e}"))
        };
        let Version { version } = serde_json::from_str(text).map_err(unreadable)?;
        match version {
            Some(v) if v == u64::from(PLAN_VERSION) => {}
            Some(v) => {
                return Err(Error::failed(
                    "plan",
                    format!(
                        "the stored plan has version {v}, and this msm reads version {PLAN_VERSION} only: the job was admitted by another version of msm"
                    ),
                ))
            }
            None => {
                return Err(Error::failed(
                    "plan",
                    "the stored plan has no version: it was not written by Plan::to_stored",
                ))
            }
        }
        let Read { plan } = serde_json::from_str(text).map_err(unreadable)?;
        Ok(plan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::Limits;

    /// Every example job, admitted.
    fn examples() -> Vec<(String, Plan)> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("api/examples");
        let mut out = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_file() {
                let text = std::fs::read_to_string(&path).unwrap();
                // a mesh example's file is relative to it (msm run)
                let sources = crate::job::sources::Sources::local(&dir);
                let plan = crate::job::plan::admit_in(&text, &Limits::default(), None, &sources)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                out.push((path.display().to_string(), plan));
            }
        }
        out
    }

    #[test]
    fn every_example_plan_reads_back_equal() {
        let all = examples();
        assert!(all.len() >= 10, "only {} examples", all.len());
        for (name, plan) in all {
            let text = plan.to_stored();
            let back = Plan::from_stored(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(back, plan, "{name}");
            // and writes the same text again: nothing is lost or reordered
            assert_eq!(back.to_stored(), text, "{name}");
            // an ensemble's members too
            if let Some(&seed) = plan.seeds.first() {
                let member = plan.for_seed(seed);
                assert_eq!(Plan::from_stored(&member.to_stored()).unwrap(), member);
            }
        }
    }

    #[test]
    fn another_version_or_no_plan_is_refused_saying_why() {
        let (_, plan) = examples().remove(0);
        let mut v: serde_json::Value = serde_json::from_str(&plan.to_stored()).unwrap();
        assert_eq!(v["version"], PLAN_VERSION);
        v["version"] = (PLAN_VERSION + 1).into();
        let e = Plan::from_stored(&v.to_string()).unwrap_err();
        assert_eq!(e.code(), "failed");
        assert!(
            e.message()
                .contains(&format!("version {}", PLAN_VERSION + 1)),
            "{e}"
        );
        v.as_object_mut().unwrap().remove("version");
        let e = Plan::from_stored(&v.to_string()).unwrap_err();
        assert!(e.message().contains("no version"), "{e}");
        let e = Plan::from_stored(r#"{"version": 1, "plan": {"shape": 3}}"#).unwrap_err();
        assert!(e.message().contains("unreadable"), "{e}");
        let e = Plan::from_stored("not json").unwrap_err();
        assert!(e.message().contains("unreadable"), "{e}");
    }
}
