//! synstand-core: the sit-to-stand neuro-musculoskeletal model of the paper (docs/model.md) in pure Rust.
//!
//! Stages, as in the paper's block diagram (Fig. 1): [`skeletal`] (eq. 1), [`passive`]
//! (eq. 2), [`chair`], [`muscle`] (eqs. 3–8), [`synergy`] (eqs. 9–12, 16), [`postural`]
//! (eqs. 13–14), [`impedance`] (our addition), assembled by [`forward`] and integrated by
//! [`integrator`] (RK4); [`inverse`] is the other direction; [`outcome`] classifies a run.

// The fdlibm/SLEEF kernel coefficients are kept digit for digit as published (same doubles).
#![allow(clippy::excessive_precision)]
// `!(x > 0.0)` is meant: it also rejects NaN, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod chair;
pub mod error;
pub(crate) mod fastexp;
pub(crate) mod fasttrig;
pub mod foot;
pub mod forward;
pub mod impedance;
pub mod integrator;
pub mod intrinsic;
pub mod inverse;
pub mod limits;
pub mod load;
pub mod model;
pub mod muscle;
pub mod outcome;
pub mod passive;
pub mod perturbation;
pub mod postural;
pub mod reference;
pub mod sim;
pub mod skeletal;
pub mod stance;
pub mod sweep;
pub mod synergy;

pub use error::{ModelError, Result};
pub use forward::Engine;
pub use model::Model;
pub use outcome::{Label, Outcome, Strategy};
pub use sim::{simulate, SimResult, Trajectory};

/// Engine version, part of every sweep point's run id.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Whether this CPU has AVX2 (checked once). The AVX2 code paths give bitwise the results of
/// the portable ones (see `forward::derivative`).
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2() -> bool {
    use std::sync::OnceLock;
    static AVX2: OnceLock<bool> = OnceLock::new();
    *AVX2.get_or_init(|| std::is_x86_feature_detected!("avx2"))
}

/// The instruction sets the run loop and the derivative are built for, chosen at run time
/// (`Isa::best`). Every build performs the same correctly rounded operations in the same order
/// (no FMA: Rust never contracts a product and a sum), only in wider vectors, so each gives
/// bitwise the portable build's results (tested for every build the CPU has).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// Baseline x86-64 (SSE2) or whatever the target has by default.
    Portable,
    /// AVX2 (256-bit vectors).
    Avx2,
    /// AVX-512 F, VL, DQ and BW (512-bit vectors; AVX2 included).
    Avx512,
}

impl Isa {
    /// The widest build this CPU runs.
    pub fn best() -> Isa {
        if Isa::Avx512.is_available() {
            Isa::Avx512
        } else if Isa::Avx2.is_available() {
            Isa::Avx2
        } else {
            Isa::Portable
        }
    }

    /// Every build this CPU runs, narrowest first.
    pub fn available() -> Vec<Isa> {
        [Isa::Portable, Isa::Avx2, Isa::Avx512].into_iter().filter(|isa| isa.is_available()).collect()
    }

    /// Whether this CPU runs the build (the CPU's features are read once).
    pub fn is_available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => has_avx2(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                use std::sync::OnceLock;
                static AVX512: OnceLock<bool> = OnceLock::new();
                *AVX512.get_or_init(|| {
                    has_avx2()
                        && std::is_x86_feature_detected!("avx512f")
                        && std::is_x86_feature_detected!("avx512vl")
                        && std::is_x86_feature_detected!("avx512dq")
                        && std::is_x86_feature_detected!("avx512bw")
                })
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// This build where the CPU runs it, else the portable one (what `simulate_on` and
    /// `derivative_on` run).
    pub fn or_portable(self) -> Isa {
        if self.is_available() {
            self
        } else {
            Isa::Portable
        }
    }

    /// The build's name, as benchmarks print it.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}
