//! Real-time settings for the loop thread: SCHED_FIFO, mlockall, a prefaulted
//! stack, CPU affinity. Each is applied when permitted and reported when not;
//! the daemon runs either way.
use serde::Serialize;

/// What to ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RtRequest {
    /// SCHED_FIFO priority (1..=99); `None` keeps the default scheduler.
    pub fifo_priority: Option<i32>,
    /// Lock all current and future memory (mlockall).
    pub lock_memory: bool,
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// Touch this many bytes of stack up front so page faults happen now.
    pub prefault_stack_bytes: usize,
}

impl Default for RtRequest {
    fn default() -> Self {
        RtRequest {
            fifo_priority: Some(80),
            lock_memory: true,
            cpu: None,
            prefault_stack_bytes: 256 * 1024,
        }
    }
}

/// The outcome of one setting.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum RtOutcome {
    Applied,
    NotRequested,
    Refused { reason: String },
}

impl RtOutcome {
    fn from_rc(rc: i32) -> RtOutcome {
        if rc == 0 {
            RtOutcome::Applied
        } else {
            RtOutcome::Refused {
                reason: std::io::Error::from_raw_os_error(rc).to_string(),
            }
        }
    }
    fn from_errno(ok: bool) -> RtOutcome {
        if ok {
            RtOutcome::Applied
        } else {
            RtOutcome::Refused {
                reason: std::io::Error::last_os_error().to_string(),
            }
        }
    }
    fn describe(&self) -> String {
        match self {
            RtOutcome::Applied => "yes".to_string(),
            RtOutcome::NotRequested => "not requested".to_string(),
            RtOutcome::Refused { reason } => format!("refused ({reason})"),
        }
    }
}

/// What the loop thread got.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RtReport {
    pub fifo: RtOutcome,
    pub fifo_priority: Option<i32>,
    pub memory_locked: RtOutcome,
    pub affinity: RtOutcome,
    pub cpu: Option<usize>,
    pub stack_prefaulted_bytes: usize,
}

impl RtReport {
    /// One line for people.
    pub fn line(&self) -> String {
        format!(
            "real-time: SCHED_FIFO{} {}; mlockall {}; cpu{} {}; stack prefaulted {} KiB",
            self.fifo_priority
                .map(|p| format!("({p})"))
                .unwrap_or_default(),
            self.fifo.describe(),
            self.memory_locked.describe(),
            self.cpu.map(|c| format!(" {c}")).unwrap_or_default(),
            self.affinity.describe(),
            self.stack_prefaulted_bytes / 1024
        )
    }
}

/// Applies `request` to the calling thread.
/// A CPU the loop cannot be pinned to.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--cpu {cpu} is not a CPU this process may run on: allowed {allowed:?}")]
pub struct CpuNotAllowed {
    pub cpu: usize,
    pub allowed: Vec<usize>,
}

/// The CPUs this process may run on (its affinity mask).
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: the cpu_set_t is ours and zeroed; CPU_ISSET stays below CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        if libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// Checks `--cpu` where it enters: the CPU must be in this process's affinity mask.
pub fn check_cpu(cpu: usize) -> Result<(), CpuNotAllowed> {
    let allowed = allowed_cpus();
    if allowed.contains(&cpu) {
        Ok(())
    } else {
        Err(CpuNotAllowed { cpu, allowed })
    }
}

pub fn apply(request: &RtRequest) -> RtReport {
    let memory_locked = if request.lock_memory {
        // SAFETY: plain syscall with constant flags.
        RtOutcome::from_errno(unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0)
    } else {
        RtOutcome::NotRequested
    };
    let stack_prefaulted_bytes = prefault_stack(request.prefault_stack_bytes);
    let affinity = match request.cpu {
        Some(cpu) if cpu >= libc::CPU_SETSIZE as usize => RtOutcome::Refused {
            reason: format!("CPU {cpu} is beyond the CPU set size {}", libc::CPU_SETSIZE),
        },
        Some(cpu) => {
            // SAFETY: the cpu_set_t is ours and zeroed before use; cpu < CPU_SETSIZE.
            unsafe {
                let mut set: libc::cpu_set_t = core::mem::zeroed();
                libc::CPU_SET(cpu, &mut set);
                RtOutcome::from_errno(
                    libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0,
                )
            }
        }
        None => RtOutcome::NotRequested,
    };
    let fifo = match request.fifo_priority {
        Some(priority) => {
            let param = libc::sched_param {
                sched_priority: priority,
            };
            // SAFETY: pthread_self is always valid; param lives across the call.
            RtOutcome::from_rc(unsafe {
                libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param)
            })
        }
        None => RtOutcome::NotRequested,
    };
    RtReport {
        fifo,
        fifo_priority: request.fifo_priority,
        memory_locked,
        affinity,
        cpu: request.cpu,
        stack_prefaulted_bytes,
    }
}

/// What a thread that must not compete with the loop got ([`below_loop`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BelowLoopReport {
    /// SCHED_OTHER, whatever the thread inherited.
    pub scheduler: RtOutcome,
    /// Every CPU the process may use but the loop's (`NotRequested` when the loop is not
    /// pinned; refused when the loop's CPU is the only one).
    pub affinity: RtOutcome,
}

impl BelowLoopReport {
    /// One line for people.
    pub fn line(&self) -> String {
        format!(
            "SCHED_OTHER {}; off the loop's CPU {}",
            self.scheduler.describe(),
            self.affinity.describe()
        )
    }
}

/// Puts the calling thread below the loop: the default scheduler (SCHED_OTHER, priority
/// 0), and off `loop_cpu` when the loop is pinned there.
pub fn below_loop(loop_cpu: Option<usize>) -> BelowLoopReport {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pthread_self is always valid; param lives across the call.
    let scheduler = RtOutcome::from_rc(unsafe {
        libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param)
    });
    let affinity = match loop_cpu {
        None => RtOutcome::NotRequested,
        Some(cpu) => {
            let others: Vec<usize> = allowed_cpus().into_iter().filter(|&c| c != cpu).collect();
            if others.is_empty() {
                RtOutcome::Refused {
                    reason: format!("CPU {cpu} is the only one this process may run on"),
                }
            } else {
                // SAFETY: the cpu_set_t is ours and zeroed; every c came from CPU_ISSET,
                // so it is below CPU_SETSIZE.
                unsafe {
                    let mut set: libc::cpu_set_t = core::mem::zeroed();
                    for c in others {
                        libc::CPU_SET(c, &mut set);
                    }
                    RtOutcome::from_errno(
                        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set)
                            == 0,
                    )
                }
            }
        }
    };
    BelowLoopReport {
        scheduler,
        affinity,
    }
}

/// Touches `bytes` of stack (rounded down to 16 KiB chunks), one frame per chunk.
#[inline(never)]
fn prefault_stack(bytes: usize) -> usize {
    const CHUNK: usize = 16 * 1024;
    if bytes < CHUNK {
        return 0;
    }
    let mut buf = [0u8; CHUNK];
    for i in (0..CHUNK).step_by(4096) {
        buf[i] = 1;
    }
    std::hint::black_box(&mut buf);
    CHUNK + prefault_stack(bytes - CHUNK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_not_asked_for_are_reported_as_such() {
        let r = apply(&RtRequest {
            fifo_priority: None,
            lock_memory: false,
            cpu: None,
            prefault_stack_bytes: 64 * 1024,
        });
        assert_eq!(r.fifo, RtOutcome::NotRequested);
        assert_eq!(r.memory_locked, RtOutcome::NotRequested);
        assert_eq!(r.affinity, RtOutcome::NotRequested);
        assert_eq!(r.stack_prefaulted_bytes, 64 * 1024);
        assert!(r.line().contains("not requested"));
    }

    #[test]
    fn pinning_to_a_cpu_that_does_not_exist_is_refused_not_fatal() {
        let r = apply(&RtRequest {
            fifo_priority: None,
            lock_memory: false,
            cpu: Some(1000),
            prefault_stack_bytes: 0,
        });
        assert!(matches!(r.affinity, RtOutcome::Refused { .. }), "{r:?}");
    }

    #[test]
    fn a_thread_below_the_loop_runs_on_the_default_scheduler_off_the_loops_cpu() {
        let allowed = allowed_cpus();
        let loop_cpu = allowed[0];
        let (report, policy, now) = std::thread::spawn(move || {
            let report = below_loop(Some(loop_cpu));
            // SAFETY: plain queries of the calling thread.
            let policy = unsafe { libc::sched_getscheduler(0) };
            (report, policy, allowed_cpus())
        })
        .join()
        .unwrap();
        assert_eq!(report.scheduler, RtOutcome::Applied);
        assert_eq!(policy, libc::SCHED_OTHER);
        if allowed.len() > 1 {
            assert_eq!(report.affinity, RtOutcome::Applied);
            assert!(!now.contains(&loop_cpu), "{now:?}");
            assert_eq!(now.len(), allowed.len() - 1);
        } else {
            assert!(
                matches!(report.affinity, RtOutcome::Refused { .. }),
                "{report:?}"
            );
        }
        assert_eq!(below_loop(None).affinity, RtOutcome::NotRequested);
    }

    #[test]
    fn a_cpu_beyond_the_cpu_set_is_refused_not_a_panic() {
        let r = apply(&RtRequest {
            fifo_priority: None,
            lock_memory: false,
            cpu: Some(1 << 20),
            prefault_stack_bytes: 0,
        });
        assert!(matches!(r.affinity, RtOutcome::Refused { .. }), "{r:?}");
        let e = check_cpu(1 << 20).unwrap_err();
        assert!(!e.allowed.is_empty());
        assert!(
            e.to_string().starts_with("--cpu 1048576 is not a CPU"),
            "{e}"
        );
        check_cpu(e.allowed[0]).unwrap();
    }
}
