//! Finiteness checks for the hot path.
//!
//! `iter().all(f64::is_finite)` exits early and does not vectorise, and a floating-point sum
//! (`Σ v·0`) is one serial chain of adds, because the compiler may not reassociate it. Testing
//! the exponent bits with an integer `or` is associative: it vectorises and has no branch.

/// Exponent bits of an `f64`: all set exactly for ±inf and NaN.
const EXP_MASK: u64 = 0x7ff0_0000_0000_0000;

/// Whether every entry of `v` is finite (neither NaN nor ±inf).
#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    let mut bad = 0u64;
    for x in v {
        bad |= u64::from(x.to_bits() & EXP_MASK == EXP_MASK);
    }
    bad == 0
}

#[cfg(test)]
mod tests {
    use super::all_finite;

    #[test]
    fn detects_every_non_finite_value() {
        assert!(all_finite(&[]));
        assert!(all_finite(&[
            0.0,
            -0.0,
            1.0,
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            5e-324
        ]));
        for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut v = vec![1.0; 37];
            for i in [0, 17, 36] {
                v[i] = bad;
                assert!(!all_finite(&v), "{bad} at {i}");
                v[i] = 1.0;
            }
        }
    }
}
