//! Classical 4th-order Runge–Kutta with a fixed step (docs/model.md §5: RK4, Δt = 1 ms).

/// One RK4 step of dx/dt = f(t, x). `f` returns None when the state is not valid; the
/// first stage's evaluation is the one at (t, x), which callers record.
#[inline(always)]
pub fn rk4_step<S, F>(t: f64, x: &S, h: f64, mut f: F) -> Option<S>
where
    S: Copy + std::ops::Add<Output = S> + std::ops::Mul<f64, Output = S>,
    F: FnMut(usize, f64, &S) -> Option<S>,
{
    let k1 = f(0, t, x)?;
    let k2 = f(1, t + 0.5 * h, &(*x + k1 * (0.5 * h)))?;
    let k3 = f(2, t + 0.5 * h, &(*x + k2 * (0.5 * h)))?;
    let k4 = f(3, t + h, &(*x + k3 * h))?;
    Some(*x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
}
