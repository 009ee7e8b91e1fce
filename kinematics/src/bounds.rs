//! The physical and practical bounds on what an arm or world file may say.
//! Each limit is stated once here, with its reason, and each check is one
//! small function that the loaders call; a refusal names the field, the value
//! and the bound.
use crate::{ArmModel, World};
use thiserror::Error;

/// Longest base name (bytes of UTF-8): the wire carries names in 32 bytes
/// (`inchworm_protocol::NAME_BYTES`; armd asserts at compile time that the two agree), and
/// a name is never cut, so a longer one could never be named in a goal.
pub const BASE_NAME_BYTES: usize = 32;
/// Longest link dimension (|a| and |d| of a DH row): a station arm's links are
/// metres at most; 10 m is beyond any arm that walks between bases.
pub const LINK_LENGTH_M: f64 = 10.0;
/// Fastest joint speed: 10 rad/s is beyond any space-rated or industrial
/// joint drive (those of an inchworm arm turn well under 1 rad/s).
pub const JOINT_VELOCITY_RAD_S: f64 = 10.0;
/// Highest joint acceleration.
pub const JOINT_ACCELERATION_RAD_S2: f64 = 100.0;
/// Widest joint range on either side of zero: two full turns (cables).
pub const JOINT_RANGE_RAD: f64 = 4.0 * std::f64::consts::PI;
/// Largest capture envelope distance: an electromagnet does not pull an end in
/// from further than a few centimetres.
pub const CAPTURE_POSITION_M: f64 = 0.05;
/// Largest capture envelope angle (about 29 degrees).
pub const CAPTURE_ANGLE_RAD: f64 = 0.5;
/// Farthest a base may be from the world origin: a station is at most 1 km across.
pub const BASE_DISTANCE_M: f64 = 1000.0;
/// Two bases must be further apart than this many capture distances, or their
/// capture envelopes overlap and a latch could not tell which base it is on.
pub const BASE_SEPARATION_ENVELOPES: f64 = 2.0;

/// A value outside its bound; `field` is the file's own field path.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("field `{field}` = {value} is outside the bound {bound}")]
pub struct OutOfBounds {
    pub field: String,
    pub value: String,
    pub bound: String,
}

/// A number as a person reads it: `1e300`, not three hundred digits.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn out(field: String, value: impl ToString, bound: impl ToString) -> OutOfBounds {
    OutOfBounds {
        field,
        value: value.to_string(),
        bound: bound.to_string(),
    }
}

/// A base name: non-empty (checked by the loader) and at most [`BASE_NAME_BYTES`].
pub fn check_base_name(field: String, name: &str) -> Result<(), OutOfBounds> {
    if name.len() > BASE_NAME_BYTES {
        return Err(out(
            field,
            format!("{name:?} ({} bytes)", name.len()),
            format!("of at most {BASE_NAME_BYTES} bytes (names are never cut)"),
        ));
    }
    Ok(())
}

/// A DH length (`a` or `d`) in metres.
pub fn check_link_length(field: String, metres: f64) -> Result<(), OutOfBounds> {
    if metres.abs() > LINK_LENGTH_M {
        return Err(out(
            field,
            format!("{} m", number(metres)),
            format!("|value| <= {LINK_LENGTH_M} m"),
        ));
    }
    Ok(())
}

/// A joint range end (`min` or `max`) in radians.
pub fn check_joint_range(field: String, rad: f64) -> Result<(), OutOfBounds> {
    if rad.abs() > JOINT_RANGE_RAD {
        return Err(out(
            field,
            format!("{} rad", number(rad)),
            format!("|value| <= {JOINT_RANGE_RAD:.4} rad (two turns)"),
        ));
    }
    Ok(())
}

/// A joint speed limit; must be positive (checked by the loader) and at most the bound.
pub fn check_joint_velocity(field: String, rad_s: f64) -> Result<(), OutOfBounds> {
    if rad_s > JOINT_VELOCITY_RAD_S {
        return Err(out(
            field,
            format!("{} rad/s", number(rad_s)),
            format!("<= {JOINT_VELOCITY_RAD_S} rad/s"),
        ));
    }
    Ok(())
}

/// A joint acceleration limit.
pub fn check_joint_acceleration(field: String, rad_s2: f64) -> Result<(), OutOfBounds> {
    if rad_s2 > JOINT_ACCELERATION_RAD_S2 {
        return Err(out(
            field,
            format!("{} rad/s^2", number(rad_s2)),
            format!("<= {JOINT_ACCELERATION_RAD_S2} rad/s^2"),
        ));
    }
    Ok(())
}

/// The capture envelope's distance.
pub fn check_capture_position(field: String, metres: f64) -> Result<(), OutOfBounds> {
    if metres > CAPTURE_POSITION_M {
        return Err(out(
            field,
            format!("{} m", number(metres)),
            format!("<= {CAPTURE_POSITION_M} m"),
        ));
    }
    Ok(())
}

/// The capture envelope's angle.
pub fn check_capture_angle(field: String, rad: f64) -> Result<(), OutOfBounds> {
    if rad > CAPTURE_ANGLE_RAD {
        return Err(out(
            field,
            format!("{} rad", number(rad)),
            format!("<= {CAPTURE_ANGLE_RAD} rad"),
        ));
    }
    Ok(())
}

/// A base position's distance from the origin.
pub fn check_base_position(field: String, position: [f64; 3]) -> Result<(), OutOfBounds> {
    let distance = position.iter().map(|v| v * v).sum::<f64>().sqrt();
    if distance > BASE_DISTANCE_M {
        return Err(out(
            field,
            format!("{position:?} ({} m from the origin)", number(distance)),
            format!("<= {BASE_DISTANCE_M} m from the origin"),
        ));
    }
    Ok(())
}

/// Two bases' separation against the capture distance.
pub fn check_base_separation(
    field: String,
    other: &str,
    distance: f64,
    capture_m: f64,
) -> Result<(), OutOfBounds> {
    let least = BASE_SEPARATION_ENVELOPES * capture_m;
    if distance <= least {
        return Err(out(
            field,
            format!("{distance:.4} m from base `{other}`"),
            format!(
                "> {least:.4} m apart ({BASE_SEPARATION_ENVELOPES} x envelope.position_tolerance: closer capture envelopes overlap)"
            ),
        ));
    }
    Ok(())
}

/// A world's home pose against an arm's joint limits: the world and the arm meet
/// only in armd, armsim and armctl, which call this right after loading both.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("world `{world}`: home joint {joint} = {value} rad is outside arm `{arm}`'s limits {min}..{max} rad")]
pub struct HomeOutsideLimits {
    pub world: String,
    pub arm: String,
    pub joint: usize,
    pub value: f64,
    pub min: f64,
    pub max: f64,
}

pub fn check_home(world: &World, arm: &ArmModel) -> Result<(), HomeOutsideLimits> {
    for (i, (value, limits)) in world.home.iter().zip(arm.limits.iter()).enumerate() {
        if !(limits.min..=limits.max).contains(value) {
            return Err(HomeOutsideLimits {
                world: world.name.clone(),
                arm: arm.name.clone(),
                joint: i + 1,
                value: *value,
                min: limits.min,
                max: limits.max,
            });
        }
    }
    Ok(())
}
