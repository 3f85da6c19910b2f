//! Mean and standard deviation of returns, the one formula behind `trainer fit`'s evals.csv,
//! `trainer eval` and the sweep's table and curves:
//!
//! ```text
//! mean = (1/n) sum_i x_i
//! std  = sqrt((1/n) sum_i (x_i - mean)^2)    the population std (ddof = 0, numpy's default)
//! ```

/// Mean and population standard deviation (ddof = 0) of `values`, summed in order; NaN for none
/// (0 / 0: a caller that wants another value for no values says so).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, variance.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_std_divides_by_n() {
        assert_eq!(mean_std(&[1.0, 3.0]), (2.0, 1.0));
        assert_eq!(mean_std(&[-4.0]), (-4.0, 0.0));
        let (mean, std) = mean_std(&[]);
        assert!(mean.is_nan() && std.is_nan());
    }
}
