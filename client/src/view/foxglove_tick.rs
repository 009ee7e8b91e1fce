//! The daemon's `Status` as the [`Tick`] the recording's channel encoder takes
//! (`inchworm_recording::channels::TickEncoder`), so that the live feed sends
//! the messages `run.mcap` holds, encoded by the same code. The status carries
//! no world pose: DH frame 0 is placed from the support end's base and roll
//! (`root_from_support`, as the live page does), at the measured joints, which
//! the `/tf` chain also uses, so that the chain ends on the support base.
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, JointVector, World};
use inchworm_protocol::{DaemonFault, PhaseCode, Status};
use inchworm_recording::Tick;
use inchworm_walk_page::root_from_support;

/// Why a status gives no tick.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TickError {
    #[error("the status names no base for support end {support_end}: nothing to place")]
    NoSupportBase { support_end: u8 },
}

/// `s` as a tick read at `wall_ns` (CLOCK_MONOTONIC).
pub fn tick_of(
    s: &Status,
    model: &ArmModel,
    world: &World,
    wall_ns: u64,
) -> Result<Tick, TickError> {
    let support = if s.support_end == 0 {
        ArmEnd::End0
    } else {
        ArmEnd::End1
    };
    let no_base = TickError::NoSupportBase {
        support_end: s.support_end,
    };
    let base = usize::try_from(s.latched_base[support.index()]).map_err(|_| no_base.clone())?;
    let frame0 = root_from_support(model, world, support, base, s.support_roll, &s.q_measured)
        .ok_or(no_base)?;
    let frame7 = frame0 * Chain::new(model, ArmEnd::End0).fk(&JointVector::from(s.q_measured));
    let (end_position, end0_orientation) = Tick::end_fields(&frame0, &frame7);
    let rate = if s.rate_hz > 0.0 { s.rate_hz } else { 1000.0 };
    Ok(Tick {
        tick: s.tick,
        wall_ns,
        t_s: s.tick as f64 / rate,
        // A validated status (`DaemonLink` validates each) decodes.
        phase: s.phase().unwrap_or(PhaseCode::Idle),
        support_end: s.support_end,
        q_set: s.q,
        q_measured: s.q_measured,
        qd_measured: None,
        effort: None,
        end_position,
        end0_orientation,
        magnet_on: s.magnet_on.map(|m| m != 0),
        latched: s.latched.map(|l| l != 0),
        fault: s.fault().unwrap_or(DaemonFault::None),
        // Neither is in the status.
        coil_current_ma: None,
        hold_pull_m: None,
    })
}
