//! One entry per input that comes from outside. Each takes arbitrary bytes,
//! must never panic, and checks what a successful decode promises; a broken
//! promise panics with the reason (the runner saves the input).
use inchworm_kinematics::bounds::{
    BASE_NAME_BYTES, CAPTURE_ANGLE_RAD, CAPTURE_POSITION_M, JOINT_VELOCITY_RAD_S,
};
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, JointVector, World};
use inchworm_protocol::{Command, Feedback, Setpoint, SetpointVerdict, MAX_WALK_BASES, NAME_BYTES};

/// A fuzz target: a name (the corpus folder) and the entry.
pub struct Target {
    pub name: &'static str,
    pub run: fn(&[u8]),
    /// A valid input, the first corpus entry when the corpus folder is empty.
    pub seed: fn() -> Vec<u8>,
}

pub const TARGETS: [Target; 5] = [
    Target {
        name: "world",
        run: world_toml,
        seed: world_seed,
    },
    Target {
        name: "arm",
        run: arm_toml,
        seed: arm_seed,
    },
    Target {
        name: "command",
        run: command,
        seed: command_seed,
    },
    Target {
        name: "setpoint",
        run: setpoint,
        seed: setpoint_seed,
    },
    Target {
        name: "feedback",
        run: feedback,
        seed: feedback_seed,
    },
];

fn world_seed() -> Vec<u8> {
    include_bytes!("../../config/worlds/default.toml").to_vec()
}
fn arm_seed() -> Vec<u8> {
    include_bytes!("../../config/arms/default.toml").to_vec()
}
fn command_seed() -> Vec<u8> {
    to_bytes(&Command::walk(&["floor", "wall", "ceiling"]).expect("short names"))
}
fn setpoint_seed() -> Vec<u8> {
    to_bytes(&Setpoint::new(
        1,
        2,
        [0.1; 7],
        [0.0; 7],
        [0.0; 7],
        [true, false],
    ))
}
fn feedback_seed() -> Vec<u8> {
    to_bytes(&Feedback::empty())
}

/// The bytes of a payload as they lie in shared memory.
pub fn to_bytes<T: AnyBits>(value: &T) -> Vec<u8> {
    let mut out = vec![0u8; std::mem::size_of::<T>()];
    // SAFETY: `out` holds size_of::<T>() bytes; padding bytes, if any, are
    // copied as they are (zero in the values built here, which start zeroed).
    unsafe {
        std::ptr::copy_nonoverlapping(
            (value as *const T).cast::<u8>(),
            out.as_mut_ptr(),
            out.len(),
        )
    };
    out
}

/// A world file: refused with an error, or a world every part may trust.
pub fn world_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(world) = World::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    assert!(!world.bases.is_empty(), "a world without bases loaded");
    for (i, b) in world.bases.iter().enumerate() {
        assert!(
            !b.name.is_empty() && b.name.len() <= BASE_NAME_BYTES,
            "base name {:?} loaded",
            b.name
        );
        assert!(
            world.bases[..i].iter().all(|o| o.name != b.name),
            "duplicate base name {:?} loaded",
            b.name
        );
        assert!(b.position.iter().all(|v| v.is_finite()), "{b:?}");
        assert!((b.axis.norm() - 1.0).abs() < 1e-9, "axis not unit: {b:?}");
    }
    let e = world.envelope;
    assert!(e.position_tolerance > 0.0 && e.position_tolerance <= CAPTURE_POSITION_M);
    assert!(e.angle_tolerance > 0.0 && e.angle_tolerance <= CAPTURE_ANGLE_RAD);
    assert!(world.home.iter().all(|v| v.is_finite()));
    assert!(world.start_roll.is_finite());
}

/// An arm file: refused, or a model whose forward kinematics is finite.
pub fn arm_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = ArmModel::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    for l in &model.limits {
        assert!(l.min <= l.max, "{l:?}");
        assert!(
            l.max_velocity > 0.0 && l.max_velocity <= JOINT_VELOCITY_RAD_S,
            "{l:?}"
        );
        assert!(l.max_acceleration > 0.0, "{l:?}");
    }
    let q = JointVector::from_fn(|i, _| 0.5 * (model.limits[i].min + model.limits[i].max));
    for end in [ArmEnd::End0, ArmEnd::End1] {
        let pose = Chain::new(&model, end).fk(&q);
        assert!(
            pose.translation.vector.iter().all(|v| v.is_finite()),
            "fk not finite for {model:?}"
        );
    }
}

/// A command request as the daemon's server receives it.
pub fn command(data: &[u8]) {
    let cmd: Command = from_bytes(data);
    let names = cmd.base_names();
    assert!(names.len() <= MAX_WALK_BASES);
    for n in names {
        assert!(n.as_str().len() <= NAME_BYTES);
    }
    if cmd.validate().is_ok() {
        assert!(cmd.kind().is_some(), "a command of unknown kind validated");
        assert!(names.iter().all(|n| !n.is_empty()));
    }
}

/// A setpoint as a backend receives it: the protocol's check and the backend
/// boundary's one decoding agree.
pub fn setpoint(data: &[u8]) {
    let sp: Setpoint = from_bytes(data);
    let checked = sp.validate();
    let model = ArmModel::preset("default").expect("preset");
    let verdict = match inchworm_backend::decode_setpoint(&sp, &model.limits, 0) {
        Ok(_) => SetpointVerdict::Applied,
        Err(refusal) => refusal.verdict(),
    };
    if verdict == SetpointVerdict::Applied {
        assert!(
            checked.is_ok(),
            "armsim applies a setpoint the protocol refuses: {checked:?}"
        );
        for (q, l) in sp.q.iter().zip(model.limits.iter()) {
            let slack = inchworm_backend::LIMIT_SLACK_RAD;
            assert!(
                (l.min - slack..=l.max + slack).contains(q),
                "applied outside the limits: {q}"
            );
        }
    }
}

/// A feedback as the daemon's loop receives it.
pub fn feedback(data: &[u8]) {
    let fb: Feedback = from_bytes(data);
    let _ = fb.fault_detail.as_str();
    if fb.validate().is_ok() {
        assert!(fb.verdict().is_ok() && fb.fault().is_ok());
        assert!(fb.q.iter().chain(fb.qd.iter()).all(|v| v.is_finite()));
        for end in 0..2 {
            assert!(fb.latched[end] <= 1 && fb.magnet_on[end] <= 1);
        }
    }
}

/// Payloads every bit pattern of which is a valid value (integers, floats
/// and byte arrays only): what shared memory may hand a reader.
pub trait AnyBits: Copy {}
impl AnyBits for Command {}
impl AnyBits for Setpoint {}
impl AnyBits for Feedback {}

/// The payload made of `data`'s first bytes (zero padded), as a peer could write it.
fn from_bytes<T: AnyBits>(data: &[u8]) -> T {
    let mut buf = vec![0u8; std::mem::size_of::<T>()];
    let n = buf.len().min(data.len());
    buf[..n].copy_from_slice(&data[..n]);
    // SAFETY: `T` is `AnyBits` (repr(C) of integers, floats and byte arrays, so any
    // bytes are a valid value) and `buf` holds exactly size_of::<T>() bytes.
    unsafe { std::ptr::read_unaligned(buf.as_ptr().cast::<T>()) }
}
