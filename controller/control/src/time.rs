//! Time as a type: [`Nanos`], a whole number of nanoseconds.
//!
//! One type serves both an instant on `CLOCK_MONOTONIC` (ns since the
//! clock's origin) and a duration, as copper-rs's `CuTime` and `CuDuration`
//! do: an instant minus an instant is a duration, an instant plus a
//! duration an instant. The point is that a time cannot be taken for a count
//! or for seconds by mistake: every conversion is a named method.
//!
//! Inside it is the `u64` the wire carries, so the arithmetic is `u64`'s
//! own, bit for bit: `+`, `-`, `*` and `/` behave as on `u64` (they do not
//! saturate: an overflow panics where overflow checks are on, as `u64`'s
//! does), and the `saturating_*` and `checked_sub` methods are `u64`'s
//! methods of those names. The conversions from `f64` saturate, as Rust's
//! `as` casts do: below zero and NaN give zero, beyond `u64::MAX` gives
//! [`Nanos::MAX`], and a fraction of a nanosecond is dropped (or rounded,
//! where the name says so).

use std::fmt;
use std::ops::{Add, AddAssign, Div, Mul, Sub};
use std::time::Duration;

/// Nanoseconds: an instant on the monotonic clock, or a duration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct Nanos(u64);

impl Nanos {
    pub const ZERO: Nanos = Nanos(0);
    pub const MAX: Nanos = Nanos(u64::MAX);

    pub const fn from_nanos(ns: u64) -> Nanos {
        Nanos(ns)
    }

    /// `us` microseconds (overflows as `u64`'s `*` does).
    pub const fn from_micros(us: u64) -> Nanos {
        Nanos(us * 1_000)
    }

    /// `ms` milliseconds (overflows as `u64`'s `*` does).
    pub const fn from_millis(ms: u64) -> Nanos {
        Nanos(ms * 1_000_000)
    }

    /// `s` seconds (overflows as `u64`'s `*` does).
    pub const fn from_secs(s: u64) -> Nanos {
        Nanos(s * 1_000_000_000)
    }

    /// `s` seconds, the fraction of a nanosecond dropped; saturating:
    /// negative and NaN give zero, more than [`Nanos::MAX`] gives that.
    pub fn from_secs_f64(s: f64) -> Nanos {
        Nanos((s * 1e9) as u64)
    }

    /// `us` microseconds, saturating as [`Nanos::from_secs_f64`].
    pub fn from_micros_f64(us: f64) -> Nanos {
        Nanos((us * 1e3) as u64)
    }

    /// The period of a rate of `hz`: 1 s / `hz`, the fraction of a
    /// nanosecond dropped; saturating as [`Nanos::from_secs_f64`] (0 Hz
    /// gives [`Nanos::MAX`]).
    pub fn from_hz(hz: f64) -> Nanos {
        Nanos((1e9 / hz) as u64)
    }

    /// The period of a rate of `hz`, rounded to the nearest nanosecond;
    /// saturating as [`Nanos::from_hz`].
    pub fn from_hz_rounded(hz: f64) -> Nanos {
        Nanos((1e9 / hz).round() as u64)
    }

    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// Seconds (nanoseconds times 1e-9).
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// Milliseconds, through seconds: exactly `as_secs_f64() * 1e3`.
    pub fn as_millis_f64(self) -> f64 {
        self.as_secs_f64() * 1e3
    }

    /// Microseconds (nanoseconds divided by 1000).
    pub fn as_micros_f64(self) -> f64 {
        self.0 as f64 / 1000.0
    }

    /// The rate whose period this is, Hz: 1 s divided by it.
    pub fn as_hz(self) -> f64 {
        1e9 / self.0 as f64
    }

    pub const fn saturating_add(self, rhs: Nanos) -> Nanos {
        Nanos(self.0.saturating_add(rhs.0))
    }

    /// `self - rhs`, zero where `rhs` is later.
    pub const fn saturating_sub(self, rhs: Nanos) -> Nanos {
        Nanos(self.0.saturating_sub(rhs.0))
    }

    /// `self - rhs`, `None` where `rhs` is later.
    pub const fn checked_sub(self, rhs: Nanos) -> Option<Nanos> {
        match self.0.checked_sub(rhs.0) {
            Some(ns) => Some(Nanos(ns)),
            None => None,
        }
    }

    /// `n` times this, [`Nanos::MAX`] where that overflows.
    pub const fn saturating_mul(self, n: u64) -> Nanos {
        Nanos(self.0.saturating_mul(n))
    }
}

impl Add for Nanos {
    type Output = Nanos;
    fn add(self, rhs: Nanos) -> Nanos {
        Nanos(self.0 + rhs.0)
    }
}

impl AddAssign for Nanos {
    fn add_assign(&mut self, rhs: Nanos) {
        self.0 += rhs.0;
    }
}

impl Sub for Nanos {
    type Output = Nanos;
    fn sub(self, rhs: Nanos) -> Nanos {
        Nanos(self.0 - rhs.0)
    }
}

impl Mul<u64> for Nanos {
    type Output = Nanos;
    fn mul(self, n: u64) -> Nanos {
        Nanos(self.0 * n)
    }
}

/// A part of a duration: `period / 4`.
impl Div<u64> for Nanos {
    type Output = Nanos;
    fn div(self, n: u64) -> Nanos {
        Nanos(self.0 / n)
    }
}

/// How many whole `rhs` fit in `self` (a count of periods).
impl Div for Nanos {
    type Output = u64;
    fn div(self, rhs: Nanos) -> u64 {
        self.0 / rhs.0
    }
}

impl From<Nanos> for Duration {
    fn from(t: Nanos) -> Duration {
        Duration::from_nanos(t.0)
    }
}

/// The exact count with its unit: `1500000 ns`.
impl fmt::Display for Nanos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ns", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_are_nanoseconds() {
        assert_eq!(Nanos::from_micros(3).as_nanos(), 3_000);
        assert_eq!(Nanos::from_millis(3).as_nanos(), 3_000_000);
        assert_eq!(Nanos::from_secs(3).as_nanos(), 3_000_000_000);
        assert_eq!(Nanos::ZERO.as_nanos(), 0);
        assert_eq!(Nanos::MAX.as_nanos(), u64::MAX);
        assert_eq!(Nanos::default(), Nanos::ZERO);
        assert_eq!(Nanos::from_millis(1).as_secs_f64(), 1_000_000.0 * 1e-9);
        assert_eq!(Nanos::from_nanos(1_500).as_micros_f64(), 1.5);
        assert_eq!(
            Nanos::from_nanos(2_001_000_000).as_millis_f64(),
            2_001_000_000.0 * 1e-9 * 1e3
        );
        assert_eq!(Nanos::from_millis(1).as_hz(), 1000.0);
    }

    #[test]
    fn arithmetic_is_u64_arithmetic() {
        let (a, b) = (Nanos::from_nanos(1_000), Nanos::from_nanos(300));
        assert_eq!(a + b, Nanos::from_nanos(1_300));
        assert_eq!(a - b, Nanos::from_nanos(700));
        assert_eq!(a * 3, Nanos::from_nanos(3_000));
        assert_eq!(a / 4, Nanos::from_nanos(250));
        assert_eq!(a / b, 3, "whole periods");
        let mut c = a;
        c += b;
        assert_eq!(c, Nanos::from_nanos(1_300));
        assert!(b < a && a.max(b) == a);
    }

    #[test]
    fn the_saturating_and_checked_forms_stop_at_the_ends() {
        let (a, b) = (Nanos::from_nanos(1_000), Nanos::from_nanos(300));
        assert_eq!(b.saturating_sub(a), Nanos::ZERO);
        assert_eq!(a.saturating_sub(b), Nanos::from_nanos(700));
        assert_eq!(b.checked_sub(a), None);
        assert_eq!(a.checked_sub(b), Some(Nanos::from_nanos(700)));
        assert_eq!(Nanos::MAX.saturating_add(a), Nanos::MAX);
        assert_eq!(a.saturating_add(b), Nanos::from_nanos(1_300));
        assert_eq!(a.saturating_mul(u64::MAX), Nanos::MAX);
        assert_eq!(a.saturating_mul(7), Nanos::from_nanos(7_000));
    }

    #[test]
    fn conversions_from_f64_saturate_and_take_nan_as_zero() {
        assert_eq!(Nanos::from_secs_f64(1.5), Nanos::from_millis(1_500));
        assert_eq!(
            Nanos::from_secs_f64(2.5e-9),
            Nanos::from_nanos(2),
            "dropped"
        );
        assert_eq!(Nanos::from_secs_f64(-1.0), Nanos::ZERO);
        assert_eq!(Nanos::from_secs_f64(f64::NAN), Nanos::ZERO);
        assert_eq!(Nanos::from_secs_f64(1e20), Nanos::MAX);
        assert_eq!(Nanos::from_secs_f64(f64::INFINITY), Nanos::MAX);
        assert_eq!(Nanos::from_micros_f64(50.0), Nanos::from_micros(50));
        assert_eq!(Nanos::from_micros_f64(f64::NAN), Nanos::ZERO);
        assert_eq!(Nanos::from_micros_f64(-3.0), Nanos::ZERO);
    }

    #[test]
    fn a_rate_gives_its_period() {
        assert_eq!(Nanos::from_hz(1000.0), Nanos::from_millis(1));
        assert_eq!(Nanos::from_hz(3.0), Nanos::from_nanos(333_333_333));
        assert_eq!(Nanos::from_hz(1.5e9), Nanos::ZERO, "dropped");
        assert_eq!(Nanos::from_hz_rounded(1.5e9), Nanos::from_nanos(1));
        assert_eq!(Nanos::from_hz_rounded(3.0), Nanos::from_nanos(333_333_333));
        assert_eq!(Nanos::from_hz_rounded(1.5), Nanos::from_nanos(666_666_667));
        assert_eq!(Nanos::from_hz(0.0), Nanos::MAX);
        assert_eq!(Nanos::from_hz(f64::NAN), Nanos::ZERO);
        assert_eq!(Nanos::from_hz_rounded(f64::NAN), Nanos::ZERO);
    }

    #[test]
    fn it_becomes_a_std_duration() {
        let d: Duration = Nanos::from_nanos(2_500_000_001).into();
        assert_eq!((d.as_secs(), d.subsec_nanos()), (2, 500_000_001));
    }

    #[test]
    fn it_displays_as_whole_nanoseconds() {
        assert_eq!(Nanos::from_micros(1_500).to_string(), "1500000 ns");
        assert_eq!(Nanos::ZERO.to_string(), "0 ns");
        assert_eq!(Nanos::MAX.to_string(), "18446744073709551615 ns");
    }
}
