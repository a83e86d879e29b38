//! One error type for the whole library. The service maps each variant to an HTTP
//! status and a JSON body `{"error": {"code", "field", "constraint", "message"}}`; the CLI maps it to an
//! exit code (2 for an invalid job, 1 otherwise).

use std::fmt;

mod storage;
pub use storage::Storage;

/// Everything that can go wrong with a job.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// The job breaks a rule of its JSON Schema (`api/job.schema.json`): a
    /// wrong type, an unknown or missing field, a number out of its range.
    /// `field` is the dotted path of the offending field (`network.spacing`).
    Schema { field: String, message: String },
    /// The job follows its schema but asks for something invalid or impossible:
    /// a rule tying several fields together (a 3D network in a 2D shape, a
    /// Poisson ratio central springs cannot reach).
    Invalid { field: String, message: String },
    /// The job is valid but larger than the configured limits. `estimate` is the
    /// figure that made it too big, `limit` the configured bound.
    TooBig {
        field: String,
        message: String,
        estimate: f64,
        limit: f64,
    },
    /// The input was not JSON (or not UTF-8, or nested too deep).
    Malformed { field: String, message: String },
    /// The job was canceled through its cancel flag.
    Canceled,
    /// The computation itself failed (singular system, no convergence...).
    Failed { stage: String, message: String },
    /// The disk refused a write (`storage.rs`): no space left, or a directory
    /// that cannot be written; `stage` as for `Failed`.
    Storage {
        storage: Storage,
        stage: String,
        message: String,
    },
}

impl Error {
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// An I/O error at `stage`, described by `message`: the disk's
    /// ([`Error::Storage`]) when its errno says so, else `Failed`.
    pub fn io(stage: impl Into<String>, message: impl Into<String>, e: &std::io::Error) -> Self {
        let (stage, message) = (stage.into(), message.into());
        match Storage::of(e) {
            Some(storage) => Error::Storage {
                storage,
                stage,
                message,
            },
            None => Error::Failed { stage, message },
        }
    }

    /// How the disk refused a write, if this is the disk's error.
    pub fn storage(&self) -> Option<Storage> {
        match self {
            Error::Storage { storage, .. } => Some(*storage),
            _ => None,
        }
    }

    pub fn schema(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Schema {
            field: field.into(),
            message: message.into(),
        }
    }

    pub fn failed(stage: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Failed {
            stage: stage.into(),
            message: message.into(),
        }
    }

    /// The field an error refers to, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::Invalid { field, .. }
            | Error::Schema { field, .. }
            | Error::TooBig { field, .. }
            | Error::Malformed { field, .. } => Some(field),
            _ => None,
        }
    }

    /// Stable machine-readable code of the error kind.
    pub fn code(&self) -> &'static str {
        match self {
            Error::Invalid { .. } | Error::Schema { .. } => "invalid_job",
            Error::TooBig { .. } => "job_too_big",
            Error::Malformed { .. } => "malformed_job",
            Error::Canceled => "canceled",
            Error::Failed { .. } => "failed",
            Error::Storage { storage, .. } => storage.code(),
        }
    }

    /// True when the job itself is at fault (the caller should fix the input).
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            Error::Invalid { .. }
                | Error::Schema { .. }
                | Error::TooBig { .. }
                | Error::Malformed { .. }
        )
    }

    /// Which kind of rule an input error broke: `schema` (a rule the job's JSON
    /// Schema states, so a schema-valid job never gets it), `semantic` (a rule
    /// tying fields together), `limit` (the server's size limits); none for
    /// other errors.
    pub fn constraint(&self) -> Option<&'static str> {
        match self {
            Error::Schema { .. } => Some("schema"),
            Error::Invalid { .. } => Some("semantic"),
            Error::TooBig { .. } => Some("limit"),
            _ => None,
        }
    }

    /// JSON body of the error, `{"error": {"code", "field", "message", ...}}`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut e = serde_json::json!({"code": self.code(), "message": self.message()});
        if let Some(f) = self.field() {
            e["field"] = f.into();
        }
        if let Some(c) = self.constraint() {
            e["constraint"] = c.into();
        }
        match self {
            Error::TooBig {
                estimate, limit, ..
            } => {
                e["estimate"] = (*estimate).into();
                e["limit"] = (*limit).into();
            }
            Error::Failed { stage, .. } | Error::Storage { stage, .. } => {
                e["stage"] = stage.as_str().into()
            }
            _ => {}
        }
        serde_json::json!({ "error": e })
    }

    /// A scene's own field, named bare by the scene (`base_depth`), gets the
    /// scene's path `at` (`scenes[2].base_depth`); fields of the job
    /// (`shape.kind`) and other errors stay as they are.
    pub fn within(self, at: &str) -> Error {
        match self {
            Error::Invalid { field, message } if !field.contains(['.', '[']) => Error::Invalid {
                field: format!("{at}.{field}"),
                message,
            },
            other => other,
        }
    }

    pub fn message(&self) -> String {
        match self {
            Error::Invalid { message, .. }
            | Error::Schema { message, .. }
            | Error::TooBig { message, .. }
            | Error::Malformed { message, .. }
            | Error::Failed { message, .. }
            | Error::Storage { message, .. } => message.clone(),
            Error::Canceled => "the job was canceled".into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.field() {
            Some(field) => write!(f, "{}: {}", field, self.message()),
            None => match self {
                Error::Failed { stage, message } | Error::Storage { stage, message, .. } => {
                    write!(f, "{stage} failed: {message}")
                }
                _ => write!(f, "{}", self.message()),
            },
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
