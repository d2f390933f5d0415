//! Real-time scheduling of the loop thread: Linux `SCHED_FIFO` at a chosen
//! priority, so that no ordinary thread (Zenoh, tokio, the drain thread, other
//! processes) preempts a cycle. Needs `CAP_SYS_NICE` (root, or an `rtprio`
//! limit in `/etc/security/limits.conf`); without it the loop runs under the
//! normal scheduler and the service says so.

use std::fmt;

/// How the loop thread is scheduled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Scheduling {
    /// The operating system's normal scheduler (no priority was asked for).
    Normal,
    /// `SCHED_FIFO` at this priority.
    Fifo(u8),
    /// `SCHED_FIFO` was asked for and refused: the loop runs under the
    /// normal scheduler.
    Refused {
        /// The priority asked for.
        priority: u8,
        /// Why the system refused.
        reason: String,
    },
}

impl Scheduling {
    /// Schedules the calling thread as asked and says what it got.
    pub(crate) fn apply(priority: Option<u8>) -> Scheduling {
        match priority {
            None => Scheduling::Normal,
            Some(p) => match set_fifo(p) {
                Ok(()) => Scheduling::Fifo(p),
                Err(e) => Scheduling::Refused {
                    priority: p,
                    reason: e.to_string(),
                },
            },
        }
    }
}

impl fmt::Display for Scheduling {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scheduling::Normal => write!(f, "normal scheduler"),
            Scheduling::Fifo(p) => write!(f, "SCHED_FIFO priority {p}"),
            Scheduling::Refused { priority, reason } => write!(
                f,
                "normal scheduler (SCHED_FIFO priority {priority} refused: {reason})"
            ),
        }
    }
}

/// Puts the calling thread under `SCHED_FIFO` at `priority`.
#[cfg(target_os = "linux")]
fn set_fifo(priority: u8) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    // SAFETY: `pthread_self` is always a valid handle of the calling thread
    // and `param` is a valid, initialised `sched_param` that outlives the call.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::from_raw_os_error(rc))
    }
}

/// Real-time scheduling is implemented for Linux only.
#[cfg(not(target_os = "linux"))]
fn set_fifo(_priority: u8) -> std::io::Result<()> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "SCHED_FIFO is only available on Linux",
    ))
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The calling thread's policy and priority.
    fn current() -> (i32, i32) {
        let mut policy = 0;
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: valid thread handle, and both out-pointers are valid for writes.
        let rc =
            unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
        assert_eq!(rc, 0);
        (policy, param.sched_priority)
    }

    #[test]
    fn no_priority_leaves_the_normal_scheduler() {
        let got = std::thread::spawn(|| (Scheduling::apply(None), current()))
            .join()
            .unwrap();
        assert_eq!(got.0, Scheduling::Normal);
        assert_eq!(got.1.0, libc::SCHED_OTHER);
    }

    #[test]
    fn a_granted_priority_is_the_threads_policy_and_a_refusal_says_why() {
        let (scheduling, (policy, priority)) =
            std::thread::spawn(|| (Scheduling::apply(Some(7)), current()))
                .join()
                .unwrap();
        match scheduling {
            Scheduling::Fifo(7) => assert_eq!((policy, priority), (libc::SCHED_FIFO, 7)),
            Scheduling::Refused {
                priority: 7,
                reason,
            } => {
                assert!(!reason.is_empty());
                assert_eq!(policy, libc::SCHED_OTHER);
            }
            other => panic!("asked for FIFO 7, got {other:?}"),
        }
    }
}
