//! The offline simulator: intruder motion, defender kinematics, the interception oracle.
pub mod motion;
pub mod oracle;
pub mod stats;
pub mod world;

#[cfg(test)]
mod testing;
