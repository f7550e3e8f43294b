//! Sum-up rounding (Sager): a binary switching signal whose running integral follows a relaxed one.
//!
//! # The rule
//!
//! On a grid of intervals with widths `h_0, …, h_{N−1} > 0` and a relaxed signal `α_j ∈ [0, 1]`
//! (piecewise constant), sum-up rounding chooses, interval by interval,
//!
//! ```text
//! β_k = 1  iff  Σ_{j≤k} α_j h_j − Σ_{j<k} β_j h_j  ≥  h_k / 2,      β_k = 0 otherwise,
//! ```
//!
//! i.e. it switches the binary signal on whenever the integral of the relaxed signal has run at
//! least half an interval ahead of the integral of the binary one.
//!
//! # The bound
//!
//! Write `d_k = Σ_{j≤k} (α_j − β_j) h_j` (with `d_{−1} = 0`) and `H = max_j h_j`. Then
//!
//! ```text
//! max_k |d_k|  ≤  H / 2.
//! ```
//!
//! Proof by induction on `k`. Suppose `|d_{k−1}| ≤ H/2` and let `e_k = d_{k−1} + α_k h_k`, the
//! quantity the rule compares, so `d_k = e_k − β_k h_k` and `e_k ∈ [−H/2, H/2 + h_k]`.
//! If `β_k = 1`, then `e_k ≥ h_k/2`, so `d_k ≥ −h_k/2 ≥ −H/2`, and `d_k ≤ H/2 + h_k − h_k = H/2`.
//! If `β_k = 0`, then `d_k = e_k < h_k/2 ≤ H/2` and `d_k = d_{k−1} + α_k h_k ≥ d_{k−1} ≥ −H/2`.
//!
//! The bound is tight: for a constant `α = 1/2` on a uniform grid, `|d_0| = h/2`. It is the
//! one-control case of Sager, Bock and Diehl, "The integer approximation error in mixed-integer
//! optimal control", Math. Program. 133 (2012); with it, the solution of the relaxed problem can
//! be approached by switched solutions as the grid is refined (the embedding's claim). In floating
//! point the computed deviation exceeds `H/2` by at most a few rounding errors of the running sums
//! (see [`deviation_slack`]).

/// Input that sum-up rounding rejects.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurError {
    /// The slices do not have the same length.
    #[error("lengths differ: {relaxed} relaxed values, {widths} widths, {output} outputs")]
    Lengths {
        /// Length of the relaxed signal.
        relaxed: usize,
        /// Length of the widths.
        widths: usize,
        /// Length of the output (or binary) slice.
        output: usize,
    },
    /// A relaxed value lies outside `[0, 1]` or is NaN.
    #[error("relaxed value α[{index}] = {value} is not in [0, 1]")]
    NotRelaxed {
        /// Its index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A grid width is not finite and positive.
    #[error("width h[{index}] = {value} is not a finite positive number")]
    Width {
        /// Its index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value of a binary signal is neither 0 nor 1.
    #[error("binary value β[{index}] = {value} is neither 0 nor 1")]
    NotBinary {
        /// Its index.
        index: usize,
        /// The value.
        value: f64,
    },
}

fn check(relaxed: &[f64], widths: &[f64], output: usize) -> Result<(), SurError> {
    if relaxed.len() != widths.len() || relaxed.len() != output {
        return Err(SurError::Lengths {
            relaxed: relaxed.len(),
            widths: widths.len(),
            output,
        });
    }
    if let Some((index, &value)) = relaxed
        .iter()
        .enumerate()
        .find(|(_, a)| !(0.0..=1.0).contains(*a))
    {
        return Err(SurError::NotRelaxed { index, value });
    }
    if let Some((index, &value)) = widths
        .iter()
        .enumerate()
        .find(|(_, h)| !(h.is_finite() && **h > 0.0))
    {
        return Err(SurError::Width { index, value });
    }
    Ok(())
}

/// Sum-up rounding of `relaxed` (values in `[0, 1]`) on the grid `widths` into `binary`
/// (values `0.0` or `1.0`), by the rule of the [module docs](self). Does not allocate.
///
/// An empty grid is valid (nothing to round). On error `binary` is left untouched.
pub fn sum_up_rounding(
    relaxed: &[f64],
    widths: &[f64],
    binary: &mut [f64],
) -> Result<(), SurError> {
    check(relaxed, widths, binary.len())?;
    // `ahead` = Σ_{j<k} (α_j − β_j) h_j, the running deviation before interval k.
    let mut ahead = 0.0;
    for ((&a, &h), b) in relaxed.iter().zip(widths).zip(binary.iter_mut()) {
        let e = ahead + a * h;
        *b = if e >= 0.5 * h { 1.0 } else { 0.0 };
        ahead = e - *b * h;
    }
    Ok(())
}

/// The running integral deviation `max_k |Σ_{j≤k} (α_j − β_j) h_j|` of a binary signal from a
/// relaxed one (0 on an empty grid). Does not allocate.
pub fn integral_deviation(
    relaxed: &[f64],
    widths: &[f64],
    binary: &[f64],
) -> Result<f64, SurError> {
    check(relaxed, widths, binary.len())?;
    if let Some((index, &value)) = binary
        .iter()
        .enumerate()
        .find(|(_, b)| **b != 0.0 && **b != 1.0)
    {
        return Err(SurError::NotBinary { index, value });
    }
    let mut d = 0.0_f64;
    let mut worst = 0.0_f64;
    for ((&a, &h), &b) in relaxed.iter().zip(widths).zip(binary) {
        d += (a - b) * h;
        worst = worst.max(d.abs());
    }
    Ok(worst)
}

/// The guaranteed bound `max_j h_j / 2` of [`integral_deviation`] after [`sum_up_rounding`]
/// (0 on an empty grid; non-finite widths are not checked here).
pub fn deviation_bound(widths: &[f64]) -> f64 {
    0.5 * widths.iter().fold(0.0_f64, |m, &h| m.max(h))
}

/// An upper bound on the floating-point error of the running sums of [`sum_up_rounding`] and
/// [`integral_deviation`]: `4 N ε Σ_j h_j` with `ε` the machine epsilon. A computed deviation may
/// exceed [`deviation_bound`] by at most this much.
pub fn deviation_slack(widths: &[f64]) -> f64 {
    4.0 * widths.len() as f64 * f64::EPSILON * widths.iter().map(|h| h.abs()).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_is_rounded_alternately() {
        let a = [0.5; 6];
        let h = [1.0; 6];
        let mut b = [0.0; 6];
        sum_up_rounding(&a, &h, &mut b).unwrap();
        assert_eq!(b, [1.0, 0.0, 1.0, 0.0, 1.0, 0.0]);
        assert_eq!(integral_deviation(&a, &h, &b).unwrap(), 0.5);
        assert_eq!(deviation_bound(&h), 0.5);
    }

    #[test]
    fn binary_input_is_kept() {
        let a = [1.0, 0.0, 0.0, 1.0];
        let h = [0.3, 0.1, 0.2, 0.4];
        let mut b = [0.5; 4];
        sum_up_rounding(&a, &h, &mut b).unwrap();
        assert_eq!(b, a);
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut b = [0.0; 2];
        assert!(matches!(
            sum_up_rounding(&[0.1], &[1.0, 1.0], &mut b),
            Err(SurError::Lengths { .. })
        ));
        assert!(matches!(
            sum_up_rounding(&[0.1, f64::NAN], &[1.0, 1.0], &mut b),
            Err(SurError::NotRelaxed { index: 1, .. })
        ));
        assert!(matches!(
            sum_up_rounding(&[0.1, 1.2], &[1.0, 1.0], &mut b),
            Err(SurError::NotRelaxed { index: 1, .. })
        ));
        assert!(matches!(
            sum_up_rounding(&[0.1, 0.2], &[1.0, 0.0], &mut b),
            Err(SurError::Width { index: 1, .. })
        ));
        assert!(matches!(
            integral_deviation(&[0.1, 0.2], &[1.0, 1.0], &[0.0, 0.5]),
            Err(SurError::NotBinary { index: 1, .. })
        ));
        assert_eq!(b, [0.0; 2]);
        sum_up_rounding(&[], &[], &mut []).unwrap();
    }
}
