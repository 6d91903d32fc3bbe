//! Integration tests of the core (issue 2, item 8), one module per topic, built as a single
//! test binary (one link of the release profile instead of one per file).
//!
//! energy: passive-chain energy conservation and RK4 convergence; round_trip: forward ↔
//! inverse; statics: seated and standing equilibrium; skeletal: eq. (1) vs an independent
//! Lagrangian; muscle_law: eqs. (3)–(8); chair: Φ; postural_delay: eqs. (13)–(14) timing;
//! elements: synergies, resistance, impedance; integrator: RK4, floor reaction, determinism;
//! outcome_labels: the success criteria; model_files: loading and validation; intrinsic:
//! short-range stiffness; stance: the predictive stance stage.

mod common;

mod chair;
mod elements;
mod energy;
mod fingerprint;
mod foot;
mod hostile;
mod integrator;
mod intrinsic;
mod model_files;
mod muscle_law;
mod outcome_labels;
mod paths;
mod postural_delay;
mod round_trip;
mod skeletal;
mod stance;
mod statics;
