//! Mean and standard deviation of returns, the one formula behind `trainer fit`'s evals.csv,
//! `trainer eval` and the sweep's table and curves; and the confidence intervals of the sweep's
//! table (Student's t over seeds):
//!
//! ```text
//! mean = (1/n) sum_i x_i
//! std  = sqrt((1/n) sum_i (x_i - mean)^2)    the population std (ddof = 0, numpy's default)
//! s^2  = (1/(n-1)) sum_i (x_i - mean)^2      the sample variance (ddof = 1)
//! mean:        mean ± t(0.975, n - 1) s / sqrt(n)
//! difference:  (mean_a - mean_b) ± t(0.975, ν) sqrt(v_a + v_b),  v = s^2 / n,
//!              ν = (v_a + v_b)^2 / (v_a^2 / (n_a - 1) + v_b^2 / (n_b - 1))   (Welch)
//! t(p, ν):     F(t) = p for Student's t with ν degrees of freedom,
//!              F(t) = 1 - I_{ν / (ν + t^2)}(ν/2, 1/2) / 2 for t >= 0 (I: the regularised
//!              incomplete beta function, by its continued fraction; t by bisection)
//! ```

/// Mean and population standard deviation (ddof = 0) of `values`, summed in order; NaN for none
/// (0 / 0: a caller that wants another value for no values says so).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, variance.sqrt())
}

/// A 95% confidence interval: its centre and half-width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The estimate (a mean, or a difference of means).
    pub centre: f64,
    /// Half the interval's width.
    pub half_width: f64,
}

/// The 95% t-interval of the mean of `values`; None for fewer than two.
pub fn mean_interval(values: &[f64]) -> Option<Interval> {
    let (n, mean, variance) = sample(values)?;
    let half_width = student_t_quantile(0.975, n - 1.0) * (variance / n).sqrt();
    Some(Interval {
        centre: mean,
        half_width,
    })
}

/// Welch's 95% t-interval of mean(a) - mean(b); None unless both have two values or more.
pub fn difference_interval(a: &[f64], b: &[f64]) -> Option<Interval> {
    let ((na, ma, sa), (nb, mb, sb)) = (sample(a)?, sample(b)?);
    let (va, vb) = (sa / na, sb / nb);
    let centre = ma - mb;
    if va + vb == 0.0 {
        let half_width = 0.0;
        return Some(Interval { centre, half_width });
    }
    let df = (va + vb).powi(2) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    let half_width = student_t_quantile(0.975, df) * (va + vb).sqrt();
    Some(Interval { centre, half_width })
}

/// n, the mean and the sample variance (ddof = 1) of `values`; None for fewer than two.
fn sample(values: &[f64]) -> Option<(f64, f64, f64)> {
    if values.len() < 2 {
        return None;
    }
    let (mean, std) = mean_std(values);
    let n = values.len() as f64;
    Some((n, mean, std * std * n / (n - 1.0)))
}

/// The p-quantile (0.5 < p < 1) of Student's t with `df` > 0 degrees of freedom.
pub fn student_t_quantile(p: f64, df: f64) -> f64 {
    let cdf = |t: f64| 1.0 - 0.5 * incomplete_beta(df / 2.0, 0.5, df / (df + t * t));
    let mut high = 1.0;
    while cdf(high) < p {
        high *= 2.0;
    }
    let mut low = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (low + high);
        match cdf(mid) < p {
            true => low = mid,
            false => high = mid,
        }
    }
    0.5 * (low + high)
}

/// The regularised incomplete beta function I_x(a, b), 0 <= x <= 1.
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 || x >= 1.0 {
        return x.clamp(0.0, 1.0);
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    // the continued fraction converges fast on this side of the mode; use the symmetry otherwise
    match x < (a + 1.0) / (a + b + 2.0) {
        true => front * beta_fraction(a, b, x) / a,
        false => 1.0 - front * beta_fraction(b, a, 1.0 - x) / b,
    }
}

/// The continued fraction of I_x(a, b) (modified Lentz's method).
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    let tiny = |v: f64| if v.abs() < 1e-300 { 1e-300 } else { v };
    let (mut c, mut d) = (1.0, 1.0 / tiny(1.0 - (a + b) * x / (a + 1.0)));
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        let odd = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
        for coefficient in [even, odd] {
            d = 1.0 / tiny(1.0 + coefficient * d);
            c = tiny(1.0 + coefficient / c);
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, nine coefficients: about 15 significant digits).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection: Γ(x) Γ(1 - x) = π / sin(π x)
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let sum = COEFFICIENTS[1..]
        .iter()
        .enumerate()
        .fold(COEFFICIENTS[0], |sum, (i, c)| {
            sum + c / (x + i as f64 + 1.0)
        });
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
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

    #[test]
    fn t_quantiles_match_the_published_table() {
        // Student's t, two-sided 95% (one-sided 0.975), from any statistics table
        for (df, t) in [
            (1.0, 12.706_204_736),
            (2.0, 4.302_652_730),
            (3.0, 3.182_446_305),
            (4.0, 2.776_445_105),
            (10.0, 2.228_138_852),
            (30.0, 2.042_272_456),
            (1e6, 1.959_966_3),
        ] {
            let ours = student_t_quantile(0.975, df);
            assert!((ours - t).abs() < 1e-6 * t, "df {df}: {ours} against {t}");
        }
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn intervals_use_the_sample_std_and_welch_degrees_of_freedom() {
        // [1, 2, 3]: mean 2, s = 1, half-width t(0.975, 2) / sqrt(3)
        let mean = mean_interval(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(mean.centre, 2.0);
        assert!((mean.half_width - 4.302_652_730 / 3f64.sqrt()).abs() < 1e-8);
        assert_eq!(mean_interval(&[5.0]), None, "one value has no interval");
        // equal variances and sizes: v_a = v_b = 1/3, ν = 4 (the pooled test's n_a + n_b - 2)
        let difference = difference_interval(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(difference.centre, 3.0);
        let expected = 2.776_445_105 * (2.0f64 / 3.0).sqrt();
        assert!((difference.half_width - expected).abs() < 1e-8);
        // unequal variances: ν between the smaller n - 1 and n_a + n_b - 2
        let welch = difference_interval(&[0.0, 10.0, 20.0], &[1.0, 1.1, 0.9]).unwrap();
        let (low, high) = (
            student_t_quantile(0.975, 4.0) * ((100.0f64 + 0.01) / 3.0).sqrt(),
            student_t_quantile(0.975, 2.0) * ((100.0f64 + 0.01) / 3.0).sqrt(),
        );
        assert!(
            low < welch.half_width && welch.half_width < high,
            "{welch:?}"
        );
        let constant = difference_interval(&[2.0, 2.0], &[1.0, 1.0]).unwrap();
        assert_eq!(
            constant,
            Interval {
                centre: 1.0,
                half_width: 0.0
            }
        );
    }
}
