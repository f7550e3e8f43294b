//! # slipmpc
//!
//! Hybrid model predictive control of a differential-drive robot whose wheels roll or slide under
//! Coulomb friction, with a regenerative brake switched on or off (Wei, Žefran, Uthaichana, DeCarlo,
//! "Hybrid Model Predictive Control for Stabilization of Wheeled Mobile Robots Subject to Wheel
//! Slippage").
//!
//! Layout (dependencies point down the list):
//! * [`model`]: the robot, its contact modes and brake, as pure functions generic over the scalar;
//! * [`sim`]: the exact event-driven plant;
//! * [`solver`]: a general NLP solver (knows nothing of robots);
//! * [`ocp`]: the embedded optimal control problem and its collocation transcription;
//! * [`mpc`]: the shrinking-horizon loop;
//! * [`scenario`]: TOML scenario files, validated;
//! * [`report`]: CSV, JSON and figures from records;
//! * [`compare`]: embedding against combinatorial search (sum-up rounding, enumeration, B&B);
//! * [`sweep`]: Monte Carlo sweeps; [`bench`](mod@bench): speed measurements;
//! * [`jobs`]: the library side of each command of the `slipmpc` binary.

// Index loops over small fixed-size vectors and matrices read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod compare;
pub mod jobs;
pub mod model;
pub mod mpc;
pub mod ocp;
pub mod report;
pub mod scenario;
pub mod sim;
pub mod solver;
pub mod sweep;
