//! Simulated time on the control grid `t_k = k dt` (docs/model.md §9).
//!
//! `k as f64 * dt` is not the number a reader expects: step 2365 at
//! `dt = 0.01` s is `23.650000000000002`, because 0.01 has no exact binary
//! form. A [`Clock`] writes `dt` as the decimal fraction it was given,
//! `dt = p / 10^d` with whole `p` (0.01 = 1 / 100), and returns
//! `t_k = (k p) / 10^d`: one correctly rounded division of two exact
//! integers, so `t_k` is the double nearest the decimal time (23.65) and
//! prints without noise. Where that form does not exist or would lose
//! exactness (`k p > 2^53`, or `dt` with more than 15 decimals), it falls
//! back to `k dt`.

/// Times of the control steps of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    dt: f64,
    /// `dt = numerator / denominator`, both exact integers in `f64`, when
    /// `dt` is a short decimal.
    decimal: Option<(u64, f64)>,
}

/// `2^53`: every whole number up to it is exact in `f64`.
const EXACT_INTEGERS: u64 = 1 << 53;

impl Clock {
    /// The clock of control step `dt` (s, > 0 and finite).
    pub fn new(dt: f64) -> Clock {
        Clock { dt, decimal: decimal_fraction(dt) }
    }

    /// The control step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `t_k` (s): the time of step `k`.
    pub fn time(&self, k: usize) -> f64 {
        if let Some((p, q)) = self.decimal
            && let Some(n) = (k as u64).checked_mul(p).filter(|n| *n <= EXACT_INTEGERS)
        {
            return n as f64 / q;
        }
        k as f64 * self.dt
    }

    /// The time between steps `from` and `to` (s), `t_to - t_from`, for
    /// `from <= to`: a whole number of steps, without noise.
    pub fn span(&self, from: usize, to: usize) -> f64 {
        self.time(to.saturating_sub(from))
    }
}

/// `dt` as `(p, 10^d)` with `dt` the shortest decimal that reads back as
/// it (ryu), `d <= 15`, and `p < 2^53`.
fn decimal_fraction(dt: f64) -> Option<(u64, f64)> {
    if !(dt.is_finite() && dt > 0.0) {
        return None;
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(dt);
    let (mantissa, exponent) = match text.split_once('e') {
        Some((m, e)) => (m, e.parse::<i32>().ok()?),
        None => (text, 0),
    };
    let (whole, fraction) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let fraction = fraction.trim_end_matches('0');
    let decimals = i32::try_from(fraction.len()).ok()? - exponent;
    let digits: u64 = format!("{whole}{fraction}").parse().ok()?;
    let (p, d) = if decimals >= 0 {
        (digits, decimals)
    } else {
        (digits.checked_mul(10u64.checked_pow(u32::try_from(-decimals).ok()?)?)?, 0)
    };
    if d > 15 || p == 0 || p > EXACT_INTEGERS {
        return None;
    }
    Some((p, 10f64.powi(d)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_steps_print_as_decimals() {
        let c = Clock::new(0.01);
        assert_eq!(2365.0 * 0.01, 23.650000000000002);
        assert_eq!(c.time(2365).to_string(), "23.65");
        assert_eq!(c.time(6000), 60.0);
        assert_eq!(c.time(0), 0.0);
        assert_eq!(c.span(10, 35).to_string(), "0.25");
        assert_eq!(Clock::new(0.05).time(7).to_string(), "0.35");
        assert_eq!(Clock::new(2.5e-4).time(3).to_string(), "0.00075");
        assert_eq!(Clock::new(0.1).time(3).to_string(), "0.3");
        assert_eq!(Clock::new(20.0).time(3), 60.0);
    }

    #[test]
    fn the_nearest_double_to_the_decimal_time() {
        // Every step of a long run equals the correctly rounded k / 100.
        let c = Clock::new(0.01);
        for k in (0..2_000_000).step_by(997) {
            let exact: f64 = format!("{}.{:02}", k / 100, k % 100).parse().unwrap();
            assert_eq!(c.time(k), exact, "step {k}");
        }
    }

    #[test]
    fn steps_without_a_short_decimal_fall_back_to_k_dt() {
        let third = 1.0 / 3.0;
        assert_eq!(Clock::new(third).time(3), 3.0 * third);
        // Past 2^53 / p the product would not be exact.
        let c = Clock::new(0.01);
        let k = usize::try_from(EXACT_INTEGERS).unwrap();
        assert_eq!(c.time(k), k as f64 * 0.01);
    }
}
