//! Numbers as LabVIEW writes them, with a decimal point or comma.

use super::NUMBER_BUF;

/// Parses a trimmed numeric field without allocating. `None` if the field
/// is not a number (or not UTF-8).
///
/// Plain decimals, which is what LabVIEW writes in data rows
/// (`-0.052530`), take [`parse_plain_decimal`]; anything else (exponents,
/// `NaN`, `Inf`, long mantissas) goes to `str::parse`, after swapping a
/// decimal comma for a point in a stack buffer.
pub(super) fn parse_number(field: &[u8], decimal_comma: bool) -> Option<f64> {
    let mark = if decimal_comma { b',' } else { b'.' };
    parse_plain_decimal(field, mark).or_else(|| parse_general(field, decimal_comma))
}

/// 10^k for k = 0..=22, all exact in an `f64`.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `[-]digits[<mark>digits]` by Clinger's fast path (W. D. Clinger, "How to
/// read floating point numbers accurately", PLDI 1990): when the digits
/// without the mark form an integer w ≤ 2^53 and there are k ≤ 22 digits
/// after the mark, w and 10^k are exact doubles, so the one IEEE division
/// w / 10^k is the correctly rounded value, the same as `str::parse`
/// returns. `None` for any other form, which the caller parses in full.
fn parse_plain_decimal(field: &[u8], mark: u8) -> Option<f64> {
    let (negative, digits) = match field.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, field),
    };
    // Digits beyond 19 may wrap `w`; such fields are rejected below.
    let mut w: u64 = 0;
    let mut i = 0;
    while let Some(&b) = digits.get(i).filter(|b| b.is_ascii_digit()) {
        w = w.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
        i += 1;
    }
    let mut count = i;
    let mut k = 0;
    if digits.get(i) == Some(&mark) {
        i += 1;
        let start = i;
        while let Some(&b) = digits.get(i).filter(|b| b.is_ascii_digit()) {
            w = w.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
            i += 1;
        }
        k = i - start;
        count += k;
    }
    // 19 digits always fit a u64.
    if i != digits.len() || count == 0 || count > 19 || w > 1 << 53 || k >= POWERS_OF_TEN.len() {
        return None;
    }
    let v = w as f64 / POWERS_OF_TEN[k];
    Some(if negative { -v } else { v })
}

/// A decimal number from bytes: Eisel–Lemire (`fast-float2`, no UTF-8
/// pass), else `str::parse` for any form it does not take. Both round
/// correctly, so a number either reads gives the same value.
fn parse_bytes(field: &[u8]) -> Option<f64> {
    fast_float2::parse(field)
        .ok()
        .or_else(|| std::str::from_utf8(field).ok()?.parse().ok())
}

/// `str::parse`, after swapping a decimal comma for a point (in a stack
/// buffer unless the field is unusually long).
fn parse_general(field: &[u8], decimal_comma: bool) -> Option<f64> {
    if !decimal_comma {
        return parse_bytes(field);
    }
    let swap = |b: &u8| if *b == b',' { b'.' } else { *b };
    if field.len() <= NUMBER_BUF {
        let mut buf = [0u8; NUMBER_BUF];
        for (d, s) in buf.iter_mut().zip(field) {
            *d = swap(s);
        }
        parse_bytes(&buf[..field.len()])
    } else {
        String::from_utf8(field.iter().map(swap).collect())
            .ok()?
            .parse()
            .ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_reads_as_str_parse_reads_it() {
        // Forms beyond plain decimals: each must give `str::parse`'s value
        // (or its refusal), bit for bit, whichever parser takes it.
        for text in [
            "1e5",
            "+1",
            ".5",
            "1.",
            "-0",
            "inf",
            "-inf",
            "Inf",
            "NaN",
            "nan",
            "infinity",
            "1e400",
            "1e-400",
            "5e-324",
            "2.4974441138323034",
            "12345678901234567890.5",
            "0x10",
            "1e",
            "e5",
            "--1",
            "1,5",
            "",
            "+",
            ".",
            "1e+5",
            "1E-5",
            " 1",
            "١",
        ] {
            let expected: Option<f64> = text.parse().ok();
            let got = parse_number(text.as_bytes(), false);
            assert_eq!(
                got.map(|v| v.to_bits()).filter(|_| !got.unwrap().is_nan()),
                expected
                    .map(|v| v.to_bits())
                    .filter(|_| !expected.unwrap().is_nan()),
                "`{text}`"
            );
            assert_eq!(
                got.is_some_and(f64::is_nan),
                expected.is_some_and(f64::is_nan),
                "`{text}`"
            );
        }
    }

    #[test]
    fn fast_decimal_path_agrees_with_str_parse_bit_for_bit() {
        // The oracle is `str::parse` (correctly rounded). Random digit
        // strings of every length around the fast path's limits (19 digits,
        // 2^53, 22 decimals), with and without sign, and both marks.
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % m
        };
        let mut fast = 0;
        for _ in 0..200_000 {
            let int_digits = next(12) as usize;
            let frac_digits = next(25) as usize;
            let mut text = String::new();
            if next(2) == 0 {
                text.push('-');
            }
            for _ in 0..int_digits {
                text.push(char::from(b'0' + next(10) as u8));
            }
            if frac_digits > 0 || next(4) == 0 {
                text.push('.');
            }
            for _ in 0..frac_digits {
                text.push(char::from(b'0' + next(10) as u8));
            }
            let expected: Option<f64> = text.parse().ok();
            let got = parse_number(text.as_bytes(), false);
            assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits), "{text}");
            let comma = text.replace('.', ",");
            let got = parse_number(comma.as_bytes(), true);
            assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits), "{comma}");
            fast += usize::from(parse_plain_decimal(text.as_bytes(), b'.').is_some());
        }
        // Both paths were exercised.
        assert!((50_000..150_000).contains(&fast), "{fast}");
        // Exactly 2^53 and one above it (9007199254740993 is not a double).
        for text in [
            "9007199254740992",
            "9007199254740993",
            "-0.000000",
            "0.0000000000000000000001",
        ] {
            let expected: f64 = text.parse().unwrap();
            assert_eq!(
                parse_number(text.as_bytes(), false).map(f64::to_bits),
                Some(expected.to_bits())
            );
        }
        for bad in ["", "-", ".", "1.2.3", "1,5", "--1", "1-", "0x10", " 1"] {
            assert_eq!(parse_number(bad.as_bytes(), false), None, "{bad}");
        }
    }
}
