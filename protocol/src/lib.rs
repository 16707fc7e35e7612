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
//!   receivers use to log undecodable frames once per key.
//!
//! What this crate does not own: what the messages mean to each service (that is
//! `coordinator`, `agents` and `sim`) and the transport (the binary's Zenoh layer).

pub mod codec;
pub mod keys;
pub mod messages;
mod names;

pub use codec::{decode, encode, DecodeError, DropCounter, Message, MessageKind, PROTOCOL_VERSION};
pub use names::{CoordinatorName, DefenderId, KeyError, Site, MAX_NAME_LEN};
