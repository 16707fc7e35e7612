//! Any frame of the protocol, decoded by the kind its header names: for the processes that
//! hear every key at once (the recorder, `report`, `replay`, the view) and fold the site's
//! messages into one picture ([`crate::site::SiteState`]).

use super::{decode, DecodeError, MessageKind, HEADER_LEN};
use crate::messages::{
    AgentAlarms, AgentState, Alarms, Announce, Command, Forgotten, IntruderSample, Lateness, Lease, LeaseAck,
    PlanAnnouncement, Pose, SimClock, SimReportMsg, StatusReport, World,
};

/// A decoded frame of any kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Msg {
    IntruderSample(IntruderSample),
    Pose(Pose),
    Announce(Announce),
    Lease(Lease),
    LeaseAck(LeaseAck),
    Command(Command),
    AgentState(AgentState),
    Plan(PlanAnnouncement),
    Alarms(Alarms),
    Status(StatusReport),
    Clock(SimClock),
    Report(SimReportMsg),
    Lateness(Lateness),
    World(World),
    AgentAlarms(AgentAlarms),
    Forgotten(Forgotten),
}

/// The message in `frame`, whatever its kind (its header says which), through protocol's one
/// `decode`.
pub fn decode_any(frame: &[u8]) -> Result<Msg, DecodeError> {
    let byte = frame.get(HEADER_LEN - 1).copied().ok_or(DecodeError::Truncated(frame.len()))?;
    let Some(kind) = MessageKind::from_byte(byte) else {
        // Decoding as any type names the unknown kind in its error.
        return decode::<SimClock>(frame).map(Msg::Clock);
    };
    Ok(match kind {
        MessageKind::IntruderSample => Msg::IntruderSample(decode(frame)?),
        MessageKind::Pose => Msg::Pose(decode(frame)?),
        MessageKind::Announce => Msg::Announce(decode(frame)?),
        MessageKind::Lease => Msg::Lease(decode(frame)?),
        MessageKind::LeaseAck => Msg::LeaseAck(decode(frame)?),
        MessageKind::Command => Msg::Command(decode(frame)?),
        MessageKind::AgentState => Msg::AgentState(decode(frame)?),
        MessageKind::PlanAnnouncement => Msg::Plan(decode(frame)?),
        MessageKind::Alarms => Msg::Alarms(decode(frame)?),
        MessageKind::StatusReport => Msg::Status(decode(frame)?),
        MessageKind::SimClock => Msg::Clock(decode(frame)?),
        MessageKind::SimReport => Msg::Report(decode(frame)?),
        MessageKind::Lateness => Msg::Lateness(decode(frame)?),
        MessageKind::World => Msg::World(decode(frame)?),
        MessageKind::AgentAlarms => Msg::AgentAlarms(decode(frame)?),
        MessageKind::Forgotten => Msg::Forgotten(decode(frame)?),
    })
}

impl Msg {
    /// The kind of the message.
    pub fn kind(&self) -> MessageKind {
        match self {
            Msg::IntruderSample(_) => MessageKind::IntruderSample,
            Msg::Pose(_) => MessageKind::Pose,
            Msg::Announce(_) => MessageKind::Announce,
            Msg::Lease(_) => MessageKind::Lease,
            Msg::LeaseAck(_) => MessageKind::LeaseAck,
            Msg::Command(_) => MessageKind::Command,
            Msg::AgentState(_) => MessageKind::AgentState,
            Msg::Plan(_) => MessageKind::PlanAnnouncement,
            Msg::Alarms(_) => MessageKind::Alarms,
            Msg::Status(_) => MessageKind::StatusReport,
            Msg::Clock(_) => MessageKind::SimClock,
            Msg::Report(_) => MessageKind::SimReport,
            Msg::Lateness(_) => MessageKind::Lateness,
            Msg::World(_) => MessageKind::World,
            Msg::AgentAlarms(_) => MessageKind::AgentAlarms,
            Msg::Forgotten(_) => MessageKind::Forgotten,
        }
    }

    /// The publisher's wall-clock stamp, ns since the UNIX epoch, where the message has one.
    pub fn stamp_ns(&self) -> Option<u64> {
        match self {
            Msg::World(w) => Some(w.sample.stamp_ns),
            Msg::IntruderSample(s) => Some(s.stamp_ns),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encode;

    #[test]
    fn any_frame_decodes_as_its_own_kind_and_garbage_does_not() {
        let clock = SimClock { tick: 3, time: 0.003, done: false };
        assert_eq!(decode_any(&encode(&clock)), Ok(Msg::Clock(clock)));
        let [low, high] = crate::PROTOCOL_VERSION.to_le_bytes();
        assert_eq!(decode_any(&[low, high]), Err(DecodeError::Truncated(2)));
        assert!(matches!(decode_any(&[low, high, 200, 1]), Err(DecodeError::Kind { found: 200, .. })));
    }
}
