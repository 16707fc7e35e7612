//! One module per subcommand (`bridge` is `perimeter sim`, the sim bridge).

pub mod agent;
pub mod bridge;
pub mod coordinator;
pub mod demo;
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

/// Refuses a scenario with several intruders (`[[intruder.extra]]`) or layers
/// (`intruder.simultaneous > 1`) in a command that handles one intruder only (the latency
/// sweep): `what` is the command, named in the one-line error. (The planner, the simulators,
/// the runtime and the demo take several, docs/multi-intruder.md.)
pub fn one_intruder_only(scenario: &planner::Scenario, what: &str) -> anyhow::Result<()> {
    if scenario.simultaneous > 1 {
        anyhow::bail!(
            "intruder.simultaneous = {}: {what} guards against one intruder only (`simulate`, `sim`, the runtime and `sweep --intruders` take several; docs/multi-intruder.md)",
            scenario.simultaneous
        );
    }
    if let Some(extra) = scenario.extra.first() {
        anyhow::bail!(
            "intruder.extra ({} and {} more): {what} runs one intruder only (docs/multi-intruder.md)",
            extra.id,
            scenario.extra.len() - 1
        );
    }
    Ok(())
}
