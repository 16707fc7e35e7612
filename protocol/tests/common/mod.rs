//! What the integration tests share: one fixed sample of every message type and the dispatch
//! that decodes a frame as a given kind ([`samples`]), and proptest strategies for every
//! message type ([`strategies`]).

#![allow(dead_code, unused_imports)] // each test file uses its own part of this module, and of its re-exports

pub mod samples;
pub mod strategies;

pub use samples::*;
pub use strategies::*;
