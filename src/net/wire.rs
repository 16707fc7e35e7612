//! Sending: every message goes out through the protocol's one `encode`, as an express
//! (unbatched) put. Messages whose loss would stall their loop (leases, acknowledgements,
//! commands, plans) block rather than drop under congestion ([`put`]); streams where only the
//! newest matters (intruder samples, poses, the run clock) drop ([`put_latest`]), so that one
//! hung subscriber cannot hold the router's queue, and every other subscriber, behind it.

use anyhow::anyhow;
use protocol::{encode, Message};
use zenoh::qos::CongestionControl;
use zenoh::Session;

use super::session::one_line;

/// Publishes `msg` on `key`, blocking under congestion.
pub async fn put<M: Message>(session: &Session, key: &str, msg: &M) -> anyhow::Result<()> {
    put_with(session, key, msg, CongestionControl::Block).await
}

/// Publishes `msg` on `key`, dropping it under congestion: for streams where the next sample
/// supersedes this one.
pub async fn put_latest<M: Message>(session: &Session, key: &str, msg: &M) -> anyhow::Result<()> {
    put_with(session, key, msg, CongestionControl::Drop).await
}

async fn put_with<M: Message>(
    session: &Session,
    key: &str,
    msg: &M,
    cc: CongestionControl,
) -> anyhow::Result<()> {
    session
        .put(key, encode(msg))
        .express(true)
        .congestion_control(cc)
        .await
        .map_err(|err| anyhow!("cannot publish on {key}: {}", one_line(&err.to_string())))
}

/// The current wall-clock time in nanoseconds since the UNIX epoch, for sample timestamps.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos().min(u128::from(u64::MAX)) as u64)
        .unwrap_or(0)
}

/// The age in seconds of a sample stamped `stamp_ns` (0 when the clocks disagree the other way).
pub fn age_of(stamp_ns: u64) -> f64 {
    unix_now_ns().saturating_sub(stamp_ns) as f64 * 1e-9
}
