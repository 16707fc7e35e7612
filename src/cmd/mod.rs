//! One module per subcommand.

pub mod agent;
pub mod coordinator;
pub mod demo;
pub mod plan;
pub mod router;
pub mod sim;
pub mod simulate;
pub mod status;
pub mod sweep;
