//! How large a message may be: the Zenoh transport's maximum, and each
//! key's maximum payload, checked before a byte of it is parsed.

use strata_schemas::{WireError, code};

/// Largest message the Zenoh sessions of [`crate::zenoh_config`] accept
/// (`transport/link/rx/max_message_size`, 4 MiB instead of Zenoh's 1 GiB):
/// above every payload maximum below, with room for the largest replies
/// (a Jacobian of 64 rows by 128 DoFs is about 0.4 MB of JSON).
pub const MAX_MESSAGE_SIZE: usize = 4 << 20;

/// Largest payload of `primitives/<p>/goal` and `primitives/<p>/gains`:
/// 64 KiB (a posture goal for 128 joints is about 3 KB).
pub const MAX_GOAL_PAYLOAD: usize = 64 << 10;

/// Largest payload of `obstacles`: 64 KiB (at most
/// [`strata_control::MAX_OBSTACLES`] shapes).
pub const MAX_OBSTACLES_PAYLOAD: usize = 64 << 10;

/// Largest payload of `state` (the robot protocol): 64 KiB (`q`, `v`,
/// contact forces and DoF names of a robot of [`crate::realtime::MAX_NV`]
/// coordinates are about 20 KB).
pub const MAX_STATE_PAYLOAD: usize = 64 << 10;

/// Largest payload of an `actions` query: 256 KiB (up to
/// [`strata_schemas::MAX_ACTION_GOALS`] goals).
pub const MAX_ACTION_PAYLOAD: usize = 256 << 10;

/// Largest payload of a `behaviour` query: 1 MiB.
pub const MAX_BEHAVIOUR_PAYLOAD: usize = 1 << 20;

/// Refuses a payload of `len` bytes on a key whose maximum is `max`, with
/// `too_large` naming both.
pub(crate) fn check_size(len: usize, max: usize) -> Result<(), WireError> {
    if len > max {
        return Err(WireError::new(
            code::TOO_LARGE,
            "",
            format!("the payload is {len} bytes; this key takes at most {max}"),
        ));
    }
    Ok(())
}
