//! Errors of the kinematics crate, one enum per area, named fields.
use thiserror::Error;

/// What is wrong with a TOML source file, arm or world: it cannot be read, it
/// does not parse, a field has a value that is refused, or a value is outside
/// the physical bounds. Every variant names the file (`source_name`).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FileError {
    #[error("{source_name}: cannot read: {reason}")]
    Read { source_name: String, reason: String },
    #[error("{source_name}: {reason}")]
    Parse { source_name: String, reason: String },
    #[error("{source_name}: field `{field}` has invalid value {value}: {reason}")]
    InvalidField {
        source_name: String,
        field: String,
        value: String,
        reason: String,
    },
    #[error("{source_name}: {bound}")]
    OutOfBounds {
        source_name: String,
        bound: crate::bounds::OutOfBounds,
    },
}

impl FileError {
    /// `field` of the file `source_name` has the refused `value`, for `reason`.
    pub fn invalid(source_name: &str, field: String, value: String, reason: &str) -> FileError {
        FileError::InvalidField {
            source_name: source_name.to_string(),
            field,
            value,
            reason: reason.to_string(),
        }
    }

    /// The TOML parser's refusal, on one line.
    pub(crate) fn parse(source_name: &str, error: &toml::de::Error) -> FileError {
        FileError::Parse {
            source_name: source_name.to_string(),
            reason: error.to_string().trim_end().replace('\n', " "),
        }
    }

    pub(crate) fn out_of_bounds(source_name: &str, bound: crate::bounds::OutOfBounds) -> FileError {
        FileError::OutOfBounds {
            source_name: source_name.to_string(),
            bound,
        }
    }
}

/// The preset `name_or_path` names, else the TOML file at that path read
/// and parsed by `parse`; `unknown(name_or_path)` when it is neither.
pub(crate) fn load_named<T, E: From<FileError>>(
    name_or_path: &str,
    preset: impl FnOnce(&str) -> Option<T>,
    parse: impl FnOnce(&str, &str) -> Result<T, E>,
    unknown: impl FnOnce(String) -> E,
) -> Result<T, E> {
    if let Some(found) = preset(name_or_path) {
        return Ok(found);
    }
    if !std::path::Path::new(name_or_path).exists() {
        return Err(unknown(name_or_path.to_string()));
    }
    let text = std::fs::read_to_string(name_or_path).map_err(|e| FileError::Read {
        source_name: name_or_path.to_string(),
        reason: e.to_string(),
    })?;
    parse(&text, name_or_path)
}

/// The name a file gives itself, or else its file stem.
pub(crate) fn name_or_stem(name: Option<String>, source_name: &str) -> String {
    name.unwrap_or_else(|| {
        std::path::Path::new(source_name)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| source_name.to_string())
    })
}

/// Why an arm model cannot be loaded.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("unknown arm `{name}`: not a preset (default, seed) and not a readable file")]
    UnknownArm { name: String },
}

/// Why a world of docking bases cannot be loaded.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum WorldError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("unknown world `{name}`: not a preset (default, module) and not a readable file")]
    UnknownWorld { name: String },
}

#[derive(Debug, Error, Clone, Copy, PartialEq)]
pub enum IkError {
    /// The planar part: the wrist point, seen in the plane of the parallel joints, is
    /// not at a distance from the first of them that the two links between can span.
    #[error("target out of reach: in the plane of the parallel joints the wrist point is {distance:.6} m from the first of them; the two links between span {min_reach:.6} to {max_reach:.6} m")]
    OutOfReach {
        distance: f64,
        min_reach: f64,
        max_reach: f64,
    },
    /// The wrist point is nearer the axis of the first free joint than the arm's
    /// offsets along the parallel axes let it come.
    #[error("target out of reach: the wrist point is {distance:.4} m from the axis of the first free joint; this arm cannot bring it nearer than {min_distance:.4} m")]
    WristNearAxis { distance: f64, min_distance: f64 },
    #[error("target out of reach: the far end would be {d} m from the base end, the arm reaches at most {reach:.4} m (its links end to end)", d = crate::bounds::number(*.distance))]
    BeyondReach { distance: f64, reach: f64 },
    #[error("target is singular: {kind}")]
    Singular { kind: &'static str },
    #[error("every branch is outside the joint limits (first: joint {joint} = {value:.4} rad, limits {min:.4}..{max:.4})")]
    OutsideLimits {
        joint: usize,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error(
        "nearest branch moves joint {joint} by {step:.5} rad in one tick, limit {max_step:.5} rad"
    )]
    StepTooLarge {
        joint: usize,
        step: f64,
        max_step: f64,
    },
    #[error("the wrist orientation is out of reach: cosine {cosine:.6} of the wrist angle")]
    WristOutOfReach { cosine: f64 },
    #[error("closed-form IK is not available for this model: {reason}")]
    UnsupportedModel { reason: &'static str },
    #[error("target is not finite")]
    NotFinite,
    #[error("numeric solver did not converge: position residual {position_residual:.3e} m, rotation residual {rotation_residual:.3e} rad after {iterations} iterations")]
    NoConvergence {
        iterations: usize,
        position_residual: f64,
        rotation_residual: f64,
    },
}
