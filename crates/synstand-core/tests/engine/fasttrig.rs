//! The branch-free sin/cos of the chain's kinematics against libm (src/fasttrig.rs).

use synstand_core::fasttrig::sin_cos;

fn ulps(a: f64, b: f64) -> u64 {
    if a == b {
        return 0; // also +0 vs −0
    }
    assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "sign differs: {a} vs {b}");
    a.to_bits().abs_diff(b.to_bits())
}

#[test]
fn within_one_ulp_on_the_kernel_interval() {
    let n = 1_000_000;
    let q = std::f64::consts::FRAC_PI_4;
    let (mut ws, mut wc) = (0, 0);
    for i in 0..=n {
        let x = -q + 2.0 * q * i as f64 / n as f64;
        let (s, c) = sin_cos(x);
        ws = ws.max(ulps(s, x.sin()));
        wc = wc.max(ulps(c, x.cos()));
    }
    assert!(ws <= 1 && wc <= 1, "sin {ws} ulp, cos {wc} ulp");
}

#[test]
fn small_absolute_error_over_many_turns() {
    let n = 2_000_000;
    let mut worst: f64 = 0.0;
    for i in 0..=n {
        let x = -100.0 + 200.0 * i as f64 / n as f64;
        let (s, c) = sin_cos(x);
        worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
    }
    assert!(worst <= 2.3e-16, "worst absolute error {worst:e}");
}

#[test]
fn exact_values_and_quadrant_signs() {
    assert_eq!(sin_cos(0.0), (0.0, 1.0));
    let (s, c) = sin_cos(-0.0);
    assert!(s == 0.0 && c == 1.0); // the sign of a zero sine is not kept (no use here)
    use std::f64::consts::PI;
    for k in -8..=8 {
        let x = 0.3 + k as f64 * PI / 2.0;
        let (s, c) = sin_cos(x);
        assert!((s - x.sin()).abs() < 1e-15 && (c - x.cos()).abs() < 1e-15, "quadrant {k}");
        assert!((s * s + c * c - 1.0).abs() < 4e-16);
    }
}

#[test]
fn four_lane_version_is_bitwise_the_scalar_one() {
    // sin_cos4 runs explicit AVX2 where the CPU has it: the same operations in the same order.
    use synstand_core::fasttrig::sin_cos4;
    for i in 0..200_000 {
        let base = -60.0 + 120.0 * i as f64 / 2e5;
        let x = [base, base * 0.37 + 0.1, -base * 1.3, base.mul_add(1e-3, 1.5707963267948966)];
        let (s4, c4) = sin_cos4(x);
        for l in 0..4 {
            let (s, c) = sin_cos(x[l]);
            assert_eq!((s4[l].to_bits(), c4[l].to_bits()), (s.to_bits(), c.to_bits()), "x = {}", x[l]);
        }
    }
}
