//! The nearest-rank quantiles of a set of samples: the one summary the
//! lab's verdicts and reports use (the controller's own figures come as
//! the wire's `Percentiles`, from its histograms).

use serde_json::{json, Value};

/// Quantiles of a set of values (nearest rank); all 0 for no values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Quantiles {
    pub n: usize,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

impl Quantiles {
    pub fn of(values: &[f64]) -> Quantiles {
        if values.is_empty() {
            return Quantiles::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Quantiles {
            n: v.len(),
            p50: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            max: v[v.len() - 1],
        }
    }

    pub fn to_json(self) -> Value {
        json!({"n": self.n, "p50": self.p50, "p90": self.p90, "p99": self.p99, "max": self.max})
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_of_a_hundred_and_one_values() {
        let v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        let q = Quantiles::of(&v);
        assert_eq!(
            (q.n, q.p50, q.p90, q.p99, q.max),
            (101, 50.0, 90.0, 99.0, 100.0)
        );
        assert_eq!(Quantiles::of(&[]), Quantiles::default());
    }
}
