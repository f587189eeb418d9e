//! A numeric axis: its range, widened to round values, and its ticks and tick labels.

/// A numeric axis: its range, tick values and tick labels.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Axis {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) ticks: Vec<f64>,
    pub(super) labels: Vec<String>,
}

pub(super) fn nice_step(span: f64) -> f64 {
    let raw = span / 6.0;
    if !(raw.is_finite() && raw > 0.0) {
        return f64::NAN;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm <= 1.0 + 1e-9 {
        1.0
    } else if norm <= 2.0 + 1e-9 {
        2.0
    } else if norm <= 2.5 + 1e-9 {
        2.5
    } else if norm <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

pub(super) fn decimals(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let s = step * 10f64.powi(d as i32);
            (s - s.round()).abs() < 1e-6 * s.abs().max(1.0)
        })
        .unwrap_or(12)
}

impl Axis {
    pub(super) fn new(values: impl Iterator<Item = f64>, fixed: Option<(f64, f64)>) -> Self {
        let (lo, hi) = match fixed {
            Some((a, b)) if a.is_finite() && b.is_finite() && a < b => (a, b),
            _ => Self::auto_range(values),
        };
        let step = nice_step(hi - lo);
        let mut ticks = Vec::new();
        if step.is_finite() && step > 0.0 {
            let k0 = (lo / step - 1e-9).ceil();
            let k1 = (hi / step + 1e-9).floor();
            if k1 >= k0 && k1 - k0 <= 50.0 {
                let mut k = k0;
                while k <= k1 {
                    let v = k * step;
                    ticks.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
                    k += 1.0;
                }
            }
        }
        if ticks.is_empty() {
            ticks = vec![lo, hi];
        }
        let max_abs = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let labels = if max_abs >= 1e6 || (step.is_finite() && step < 1e-4) || !step.is_finite() {
            ticks.iter().map(|v| format!("{v:.2e}")).collect()
        } else {
            let d = decimals(step);
            ticks.iter().map(|v| format!("{v:.d$}")).collect()
        };
        Self {
            lo,
            hi,
            ticks,
            labels,
        }
    }

    pub(super) fn auto_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut min = f64::INFINITY;
        let mut max = f64::NEG_INFINITY;
        for v in values.filter(|v| v.is_finite()) {
            min = min.min(v);
            max = max.max(v);
        }
        if min > max {
            return (0.0, 1.0);
        }
        if min == max {
            let pad = if min == 0.0 { 1.0 } else { min.abs() * 0.1 };
            min -= pad;
            max += pad;
        }
        let step = nice_step(max - min);
        if step.is_finite() && step > 0.0 {
            let lo = (min / step).floor() * step;
            let hi = (max / step).ceil() * step;
            if lo.is_finite() && hi.is_finite() && lo < hi {
                return (lo, hi);
            }
        }
        (min, max)
    }

    /// Position of `v` as a fraction of the range (finite, clamped far out).
    pub(super) fn fraction(&self, v: f64) -> f64 {
        // Halving first keeps the differences finite for any finite inputs.
        let t = (v * 0.5 - self.lo * 0.5) / (self.hi * 0.5 - self.lo * 0.5);
        if t.is_nan() { 0.0 } else { t.clamp(-1e5, 1e5) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_ticks_are_round() {
        let x = Axis::new([200.0, 3000.0].into_iter(), None);
        assert_eq!((x.lo, x.hi), (0.0, 3000.0));
        assert_eq!(
            x.labels,
            ["0", "500", "1000", "1500", "2000", "2500", "3000"]
        );
        let y = Axis::new([1.05, 2.9].into_iter(), None);
        assert_eq!((y.lo, y.hi), (1.0, 3.0));
        assert_eq!(y.labels, ["1.0", "1.5", "2.0", "2.5", "3.0"]);
        let p = Axis::new(std::iter::empty(), Some((0.0, 100.0)));
        assert_eq!(p.labels, ["0", "20", "40", "60", "80", "100"]);
        let n = Axis::new([3.0, 870.0].into_iter(), None);
        assert_eq!((n.lo, n.hi), (0.0, 1000.0));
        let e = Axis::new(std::iter::empty(), None);
        assert_eq!((e.lo, e.hi), (0.0, 1.0));
        let c = Axis::new([5.0, 5.0].into_iter(), None);
        assert!(c.lo < 5.0 && c.hi > 5.0);
    }
}
