//! One module per subcommand (`bridge` is `perimeter sim`, the sim bridge).

pub mod agent;
pub mod bridge;
pub mod coordinator;
pub mod demo;
pub mod forget;
pub mod plan;
pub mod record;
pub mod recording;
pub mod replay;
pub mod report;
pub mod router;
pub mod simulate;
pub mod status;
pub mod sweep;
pub mod view;
