//! Shared helpers of the integration tests.

#[allow(dead_code)]
pub mod pets;
#[allow(dead_code)]
pub mod postures;
#[allow(dead_code)]
pub mod sim3d;
