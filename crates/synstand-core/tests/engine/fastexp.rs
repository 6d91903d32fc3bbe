//! The branch-free exponential of the inner loops against libm (src/fastexp.rs).

use synstand_core::fastexp::{exp, X_MAX, X_MIN};

/// Distance in units in the last place between two positive finite doubles.
fn ulps(a: f64, b: f64) -> u64 {
    a.to_bits().abs_diff(b.to_bits())
}

#[test]
fn within_two_ulp_of_libm_over_the_whole_range() {
    let mut worst = (0u64, 0.0f64);
    let n = 2_000_000;
    for i in 0..=n {
        let x = X_MIN + (X_MAX - X_MIN) * i as f64 / n as f64;
        let d = ulps(exp(x), x.exp());
        if d > worst.0 {
            worst = (d, x);
        }
    }
    assert!(worst.0 <= 2, "{} ulp at x = {}", worst.0, worst.1);
}

#[test]
fn within_two_ulp_where_the_muscle_law_uses_it() {
    // f_l: −x² ∈ [−1, 0]; f_v: −2ṽ ∈ [−20, 20]; F_PE: 10(l̃ − 1) ∈ [0, 5]; resistance: [−40, 10].
    let mut worst = 0;
    for i in 0..=1_000_000 {
        let x = -40.0 + 60.0 * i as f64 / 1e6;
        worst = worst.max(ulps(exp(x), x.exp()));
    }
    assert!(worst <= 2, "{worst} ulp");
}

#[test]
fn exact_at_zero_and_right_at_known_constants() {
    assert_eq!(exp(0.0), 1.0);
    assert_eq!(exp(-0.0), 1.0);
    assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
    assert!(ulps(exp(std::f64::consts::LN_2), 2.0) <= 1);
    assert!(ulps(exp(std::f64::consts::LN_10), 10.0) <= 1);
}

#[test]
fn monotone_and_clamped_outside_the_range() {
    let mut prev = 0.0;
    for i in 0..=100_000 {
        let x = -5.0 + 10.0 * i as f64 / 1e5;
        let e = exp(x);
        assert!(e >= prev, "not monotone at {x}");
        prev = e;
    }
    assert_eq!(exp(-1e6), exp(X_MIN));
    assert_eq!(exp(1e6), exp(X_MAX));
    assert!(exp(X_MIN) > 0.0 && exp(X_MIN) < 1e-307);
    assert!(exp(X_MAX).is_finite());
}
