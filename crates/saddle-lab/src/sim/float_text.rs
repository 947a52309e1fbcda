//! `f64` as text, byte for byte what `format!("{v}")` writes, at a fraction of its cost.
//!
//! Logs are written at every logged sample (about 80 numbers a row), and Rust's `Display`
//! for floats (shortest round-trip digits by Grisu with a Dragon fallback, through the
//! formatting machinery) was the largest single cost of a baseline flight. Ryu finds the
//! same digits, the shortest string that reads back to the same value and, among those,
//! the one nearest to it; this module lays them out the way `Display` does: positional,
//! never an exponent, no trailing `.0`, `-0` for negative zero, `NaN`, `inf`, `-inf`.

use std::io::{self, Write};

/// Writes `v` exactly as `write!(out, "{v}")` would.
pub fn write_f64(out: &mut impl Write, v: f64) -> io::Result<()> {
    if v.is_nan() {
        return out.write_all(b"NaN");
    }
    if v.is_infinite() {
        return out.write_all(if v > 0.0 { b"inf" } else { b"-inf" });
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(v).as_bytes();
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    // Ryu writes `d.ddd`, `0.000ddd` or `d.ddde±x`: collect the significant digits and the
    // decimal exponent of the first one.
    let (mantissa, exp10) = match text.iter().position(|&c| c == b'e') {
        Some(i) => (&text[..i], parse_exponent(&text[i + 1..])),
        None => (text, 0),
    };
    let mut digits = [0u8; 24];
    let mut nd = 0;
    let mut point = None;
    let mut leading = true;
    let mut skipped = 0i32;
    for &c in mantissa {
        if c == b'.' {
            point = Some(nd as i32 + skipped);
            continue;
        }
        if leading && c == b'0' {
            skipped += 1;
            continue;
        }
        leading = false;
        digits[nd] = c;
        nd += 1;
    }
    while nd > 0 && digits[nd - 1] == b'0' {
        nd -= 1;
    }
    // Position of the decimal point relative to the first significant digit.
    let int_len = point.unwrap_or(mantissa.len() as i32) - skipped + exp10;
    // Ties: when `v` lies exactly halfway between two shortest candidates, Ryu rounds to
    // the even last digit and `Display` to the larger magnitude. The even candidate `D` was
    // chosen from a tie exactly when `|v|` equals `D` followed by a 5.
    if nd > 0 && (digits[nd - 1] - b'0') % 2 == 0 {
        let t = digits[..nd]
            .iter()
            .fold(0u64, |acc, &d| acc * 10 + u64::from(d - b'0'))
            * 10
            + 5;
        if is_exactly(v.abs(), t, int_len - nd as i32 - 1) {
            digits[nd - 1] += 1;
        }
    }
    // Laid out in one buffer and written once: the longest, f64::MAX, is 309 digits.
    let mut line = [b'0'; 344];
    let mut at = 0;
    if negative {
        line[0] = b'-';
        at = 1;
    }
    if nd == 0 {
        return out.write_all(&line[..at + 1]);
    }
    let digits = &digits[..nd];
    if int_len <= 0 {
        // `0.` and -int_len zeros (the buffer's fill), then the digits.
        line[at + 1] = b'.';
        at += 2 + (-int_len) as usize;
        line[at..at + nd].copy_from_slice(digits);
        at += nd;
    } else if int_len as usize >= nd {
        // The digits, then zeros up to the point.
        line[at..at + nd].copy_from_slice(digits);
        at += int_len as usize;
    } else {
        let (int, frac) = digits.split_at(int_len as usize);
        line[at..at + int.len()].copy_from_slice(int);
        at += int.len();
        line[at] = b'.';
        line[at + 1..at + 1 + frac.len()].copy_from_slice(frac);
        at += 1 + frac.len();
    }
    out.write_all(&line[..at])
}

/// True when the finite, positive `v` equals `t · 10^s` exactly (`t < 10^18`).
///
/// Both sides are written as an odd integer times a power of two: `v = m 2^q` from its bits,
/// and `t 10^s = t' 5^s 2^(a+s)` with `t = t' 2^a`. For `s < 0` the decimal is dyadic only
/// when `5^-s` divides `t'`; for `s > 22`, `t' 5^s` exceeds any 53-bit odd part.
fn is_exactly(v: f64, t: u64, s: i32) -> bool {
    let bits = v.to_bits();
    let (exp, frac) = ((bits >> 52) as i32, bits & ((1u64 << 52) - 1));
    let (m, q) = if exp == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp - 1075)
    };
    if m == 0 || t == 0 {
        return false;
    }
    let (m, q) = (m >> m.trailing_zeros(), q + m.trailing_zeros() as i32);
    let (t, a) = (t >> t.trailing_zeros(), t.trailing_zeros() as i32);
    let (odd, two) = if s >= 0 {
        if s > 22 {
            return false;
        }
        (u128::from(t) * 5u128.pow(s as u32), a + s)
    } else {
        let k = -s;
        if k > 27 {
            return false;
        }
        let p = 5u128.pow(k as u32);
        if u128::from(t) % p != 0 {
            return false;
        }
        (u128::from(t) / p, a + s)
    };
    odd == u128::from(m) && two == q
}

fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, text),
    };
    sign * digits
        .iter()
        .fold(0i32, |acc, &d| acc * 10 + i32::from(d - b'0'))
}

#[cfg(test)]
mod tests {
    use super::write_f64;
    use proptest::prelude::*;

    fn text(v: f64) -> String {
        let mut out = Vec::new();
        write_f64(&mut out, v).unwrap();
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn edge_values_match_display() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -2.5,
            0.1,
            1e-5,
            1e-7,
            123456789.0,
            1e15,
            1e16,
            1e17,
            1.5e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            7.069363706051633e-10,
            24.0,
            -24.000000000000004,
            // Exactly halfway between two shortest candidates (2^50 < v < 2^51, spacing
            // 1/4): `Display` rounds the tie up, Ryu to even.
            1635228112372595.0 + 0.25,
            -1635228112372595.0 - 0.25,
            1635228112372595.0 + 0.75,
            // Halfway at the units place (2^53 < v, spacing 2).
            9007199254740995.0,
        ] {
            assert_eq!(text(v), format!("{v}"), "{v:e}");
        }
    }

    proptest! {
        /// Every bit pattern: the same bytes as `Display`.
        #[test]
        fn any_bits_match_display(bits: u64) {
            let v = f64::from_bits(bits);
            prop_assert_eq!(text(v), format!("{v}"));
        }

        /// Values of the sizes a log holds.
        #[test]
        fn log_sized_values_match_display(m in -1.0f64..1.0, e in -12i32..6) {
            let v = m * 10f64.powi(e);
            prop_assert_eq!(text(v), format!("{v}"));
        }
    }
}
