//! Every message type survives encode -> decode unchanged, for random values including the
//! edge floats (zeros of both signs, subnormals, extremes), and re-encodes to the same bytes.

mod common;

use common::*;
use proptest::prelude::*;
use protocol::{decode, encode, Message};

fn round_trip<M: Message + PartialEq + std::fmt::Debug>(msg: &M) -> Result<(), TestCaseError> {
    let frame = encode(msg);
    let back: M = decode(&frame).map_err(|e| TestCaseError::fail(format!("{e} for {msg:?}")))?;
    prop_assert_eq!(&back, msg);
    // Bytes too, so that -0.0 and 0.0 (equal as numbers) are told apart.
    prop_assert_eq!(encode(&back), frame);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn intruder_sample(msg in intruder_samples()) { round_trip(&msg)?; }

    #[test]
    fn pose(msg in poses()) { round_trip(&msg)?; }

    #[test]
    fn announce(msg in announces()) { round_trip(&msg)?; }

    #[test]
    fn lease(msg in leases()) { round_trip(&msg)?; }

    #[test]
    fn lease_ack(msg in lease_acks()) { round_trip(&msg)?; }

    #[test]
    fn command(msg in commands()) { round_trip(&msg)?; }

    #[test]
    fn agent_state(msg in agent_states()) { round_trip(&msg)?; }

    #[test]
    fn plan_announcement(msg in plans()) { round_trip(&msg)?; }

    #[test]
    fn alarms(msg in alarm_sets()) { round_trip(&msg)?; }

    #[test]
    fn status_report(msg in status_reports()) { round_trip(&msg)?; }

    #[test]
    fn sim_clock(msg in sim_clocks()) { round_trip(&msg)?; }

    #[test]
    fn sim_report(msg in sim_reports()) { round_trip(&msg)?; }

    #[test]
    fn lateness(msg in latenesses()) { round_trip(&msg)?; }

    #[test]
    fn world(msg in worlds()) { round_trip(&msg)?; }
    #[test]
    fn agent_alarms(msg in agent_alarm_sets()) { round_trip(&msg)?; }
    #[test]
    fn forgotten(msg in forgottens()) { round_trip(&msg)?; }
}
