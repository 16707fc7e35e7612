//! The language the perimeter processes speak to each other over Zenoh, and nothing else:
//! no networking, no zenoh dependency, so it builds and tests in seconds.
//!
//! # Layout
//! - [`keys`]: every key expression, one documented function per key, grouped by who
//!   publishes; the validated names ([`Site`], [`DefenderId`], [`CoordinatorName`]) that go
//!   into them.
//! - [`messages`]: the message types, grouped by who sends them, each with a `validate()`
//!   that refuses numbers a receiver must not act on.
//! - [`codec`]: the one [`encode`]/[`decode`] pair (header with [`PROTOCOL_VERSION`] and
//!   [`MessageKind`], postcard body), the typed [`DecodeError`], and the [`DropCounter`]
//!   receivers use to log undecodable frames once per key; the JSON forms of intruder
//!   samples, poses and commands for outside programs ([`codec::json`]), and
//!   [`decode_payload`], which decodes a payload by its Zenoh encoding (either form);
//!   [`decode_any`], a frame of any kind as a [`Msg`].
//! - [`qos`]: how each kind travels ([`MessageKind::qos`]): its priority lane and batching;
//!   no kind ever blocks its publisher under congestion.
//! - [`now`]: [`Now`], the time every state machine handles an event at.
//! - [`site`]: [`site::SiteState`], the one picture of the site its messages give, with the
//!   one epoch rule that decides which lease, plan and alarms are in force.
//!
//! What this crate does not own: what the messages mean to each service (that is
//! `coordinator`, `agents` and the sim bridge) and the transport (the binary's Zenoh shell).

pub mod codec;
#[cfg(test)]
mod fixtures;
pub mod keys;
pub mod messages;
mod names;
pub mod now;
pub mod qos;
pub mod site;

pub use codec::{
    decode, decode_any, decode_payload, encode, DecodeError, DropCounter, Encoding, Message, MessageKind,
    Msg, Received, PROTOCOL_VERSION,
};
pub use names::{CoordinatorName, DefenderId, IntruderId, KeyError, Site, FIRST_INTRUDER, MAX_NAME_LEN};
pub use now::Now;
