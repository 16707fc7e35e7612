//! The offline simulator: intruder motion, defender kinematics, the interception oracle.
pub mod motion;
pub mod oracle;
pub mod stats;
pub mod world;

pub mod plots;
pub mod report;
pub mod run;
#[cfg(test)]
mod testing;
pub mod trace;
