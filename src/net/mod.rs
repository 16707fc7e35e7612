//! The thin Zenoh shell: opening Zenoh sessions from the command line's flags, decoding what
//! arrives into service events ([`inbox`]), encoding what leaves ([`wire`]), and shutdown
//! signals.
//!
//! The services' logic lives in the library crates as pure state machines; code here only
//! moves bytes between Zenoh and those machines.

pub mod inbox;
pub mod open_warnings;
pub mod query;
pub mod session;
pub mod shutdown;
pub mod threads;
pub mod wire;

pub use inbox::Inbox;
pub use session::NetArgs;
