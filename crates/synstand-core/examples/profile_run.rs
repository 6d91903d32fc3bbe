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
//! `SYNSTAND_ISA=portable|avx2|avx512` runs that build of the loop instead of the widest the CPU
//! has (lib.rs `Isa`); `builds` as the third argument times every build the CPU runs against
//! the others instead, interleaved run by run (median per build; the builds' bits are tested
//! equal in tests/engine/integrator.rs).
use sha2::{Digest, Sha256};
use std::hint::black_box;
use synstand_core::sim::simulate_on;
use synstand_core::{Engine, Isa, Model};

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
    let isa = match std::env::var("SYNSTAND_ISA").as_deref() {
        Ok("portable") => Isa::Portable,
        Ok("avx2") => Isa::Avx2,
        Ok("avx512") => Isa::Avx512,
        Ok(other) => {
            eprintln!("SYNSTAND_ISA = {other:?}: allowed are portable, avx2, avx512");
            std::process::exit(2);
        }
        Err(_) => Isa::best(),
    };
    if !isa.is_available() {
        eprintln!("SYNSTAND_ISA = {}: this CPU does not run that build", isa.name());
        std::process::exit(2);
    }
    if args.get(3).map(String::as_str) == Some("builds") {
        time_builds(&e, which, runs);
        return;
    }
    let mut last = None;
    for _ in 0..runs {
        last = Some(simulate_on(isa, black_box(&e), Some(3.0), false));
    }
    let o = last.expect("at least one run").outcome;
    println!("{which} ({} build): {:?}, {runs} run(s); outcome {:?}", isa.name(), o.label, o);
    if args.get(3).map(String::as_str) == Some("hash") {
        let tr = simulate_on(isa, &e, Some(3.0), true).trajectory.expect("recorded");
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

/// Median wall time per 3 s run of each build, the builds interleaved run by run.
fn time_builds(e: &Engine, which: &str, runs: usize) {
    let isas = Isa::available();
    let mut ms: Vec<Vec<f64>> = vec![Vec::with_capacity(runs); isas.len()];
    for _ in 0..runs {
        for (k, isa) in isas.iter().enumerate() {
            let t0 = std::time::Instant::now();
            black_box(simulate_on(*isa, black_box(e), Some(3.0), false));
            ms[k].push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let medians: Vec<f64> = ms.iter_mut().map(median).collect();
    let widest = *medians.last().unwrap_or(&f64::NAN);
    for (isa, m) in isas.iter().zip(&medians) {
        println!("{which}: {} build {m:.3} ms per 3 s run (median of {runs}), {:.3}× the widest", isa.name(), m / widest);
    }
}
