//! A fixed workload for instruction-count profiling (issue 15 item 3): 3 s runs of the default
//! model or of the passive skeleton, without recording, e.g.
//!   cargo build --release --example profile_run -p synstand-core
//!   valgrind --tool=callgrind --toggle-collect='synstand_core::sim::simulate' target/release/examples/profile_run default 1
//! (the exact name: a glob such as '*simulate*' also matches `simulate_avx2` and the RK4 closure, and
//! each match toggles collection, so the stance stage's window inside `simulate_avx2` went
//! uncounted: 37.6 M instead of 59.4 M for the default on engine 0.12).
//! Arguments: `default` | `passive` | a model variant (the model), the number of runs (1), and
//! `hash` to print the SHA-256 of the run's recorded trajectory besides its outcome (one more
//! run, recorded, outside the profiled loop), so that two builds can be compared bit for bit.
use sha2::{Digest, Sha256};
use std::hint::black_box;
use synstand_core::sim::simulate;
use synstand_core::{Engine, Model};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("default");
    let runs: usize = args.get(2).map(|s| s.parse().expect("runs: an integer")).unwrap_or(1);
    let model = match which {
        "default" => Model::default(),
        "passive" => Model::default().passive_chain().expect("the passive chain of the default"),
        v => Model::variant(v).expect("a model variant"),
    };
    let e = Engine::new(model);
    let mut last = None;
    for _ in 0..runs {
        last = Some(simulate(black_box(&e), Some(3.0), false));
    }
    let o = last.expect("at least one run").outcome;
    println!("{which}: {:?}, {runs} run(s); outcome {:?}", o.label, o);
    if args.get(3).map(String::as_str) == Some("hash") {
        let tr = simulate(&e, Some(3.0), true).trajectory.expect("recorded");
        let mut h = Sha256::new();
        for col in tr.columns() {
            h.update((col.len() as u64).to_le_bytes());
            for x in col {
                h.update(x.to_bits().to_le_bytes());
            }
        }
        let digest: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        println!("trajectory sha256 {digest}");
    }
}
