//! Types: data types, property values, object paths and what is known
//! about each object.

use std::collections::BTreeMap;

/// A tdsDataType.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DataType {
    Void,
    Num(Num),
    Extended,
    String,
    Bool,
    Timestamp,
    FixedPoint,
    ComplexF32,
    ComplexF64,
    DaqmxRaw,
}

/// The numeric tdsDataTypes, which become channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Num {
    I8,
    I16,
    I32,
    I64,
    U8,
    U16,
    U32,
    U64,
    F32,
    F64,
}

impl Num {
    pub(super) fn size(self) -> usize {
        match self {
            Num::I8 | Num::U8 => 1,
            Num::I16 | Num::U16 => 2,
            Num::I32 | Num::U32 | Num::F32 => 4,
            Num::I64 | Num::U64 | Num::F64 => 8,
        }
    }

    /// The value in `b` (exactly `size()` bytes) as f64.
    pub(super) fn decode(self, big: bool, b: &[u8]) -> f64 {
        macro_rules! get {
            ($t:ty) => {{
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(b);
                if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }
            }};
        }
        match self {
            Num::I8 => f64::from(get!(i8)),
            Num::I16 => f64::from(get!(i16)),
            Num::I32 => f64::from(get!(i32)),
            // Rounds to nearest beyond ±2^53, as documented.
            Num::I64 => get!(i64) as f64,
            Num::U8 => f64::from(get!(u8)),
            Num::U16 => f64::from(get!(u16)),
            Num::U32 => f64::from(get!(u32)),
            Num::U64 => get!(u64) as f64,
            Num::F32 => f64::from(get!(f32)),
            Num::F64 => get!(f64),
        }
    }
}

impl DataType {
    pub(super) fn from_code(code: u32) -> Option<DataType> {
        Some(match code {
            0 => DataType::Void,
            1 => DataType::Num(Num::I8),
            2 => DataType::Num(Num::I16),
            3 => DataType::Num(Num::I32),
            4 => DataType::Num(Num::I64),
            5 => DataType::Num(Num::U8),
            6 => DataType::Num(Num::U16),
            7 => DataType::Num(Num::U32),
            8 => DataType::Num(Num::U64),
            9 | 0x19 => DataType::Num(Num::F32),
            10 | 0x1A => DataType::Num(Num::F64),
            11 | 0x1B => DataType::Extended,
            0x20 => DataType::String,
            0x21 => DataType::Bool,
            0x44 => DataType::Timestamp,
            0x4F => DataType::FixedPoint,
            0x08_000C => DataType::ComplexF32,
            0x10_000D => DataType::ComplexF64,
            0xFFFF_FFFF => DataType::DaqmxRaw,
            _ => return None,
        })
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            DataType::Void => "void",
            DataType::Num(n) => match n {
                Num::I8 => "i8",
                Num::I16 => "i16",
                Num::I32 => "i32",
                Num::I64 => "i64",
                Num::U8 => "u8",
                Num::U16 => "u16",
                Num::U32 => "u32",
                Num::U64 => "u64",
                Num::F32 => "f32",
                Num::F64 => "f64",
            },
            DataType::Extended => "extended-precision float",
            DataType::String => "string",
            DataType::Bool => "boolean",
            DataType::Timestamp => "timestamp",
            DataType::FixedPoint => "fixed-point",
            DataType::ComplexF32 => "complex f32",
            DataType::ComplexF64 => "complex f64",
            DataType::DaqmxRaw => "DAQmx raw data",
        }
    }

    /// Bytes per value, for the types of fixed size.
    pub(super) fn size(self) -> Option<u64> {
        match self {
            DataType::Num(n) => Some(n.size() as u64),
            DataType::Bool => Some(1),
            DataType::ComplexF32 => Some(8),
            DataType::Timestamp | DataType::ComplexF64 => Some(16),
            _ => None,
        }
    }
}

/// A property value.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Property {
    Int(i64),
    UInt(u64),
    F32(f32),
    F64(f64),
    Complex(f64, f64),
    Text(String),
    Bool(bool),
    /// Seconds since 1904-01-01 00:00:00 UTC and 2⁻⁶⁴ fractions of a second.
    Time(i64, u64),
}

impl Property {
    pub(super) fn text(&self) -> String {
        match self {
            Property::Int(v) => v.to_string(),
            Property::UInt(v) => v.to_string(),
            Property::F32(v) => format!("{v:?}"),
            Property::F64(v) => format!("{v:?}"),
            Property::Complex(re, im) => format!("({re:?}, {im:?})"),
            Property::Text(s) => s.clone(),
            Property::Bool(b) => b.to_string(),
            Property::Time(seconds, fractions) => timestamp_text(*seconds, *fractions),
        }
    }

    pub(super) fn number(&self) -> Option<f64> {
        match *self {
            Property::Int(v) => Some(v as f64),
            Property::UInt(v) => Some(v as f64),
            Property::F32(v) => Some(f64::from(v)),
            Property::F64(v) => Some(v),
            _ => None,
        }
    }
}

/// A TDMS timestamp as UTC text, nanoseconds rounded down.
fn timestamp_text(seconds: i64, fractions: u64) -> String {
    // 1904-01-01 is 24 107 days before 1970-01-01.
    let days = seconds.div_euclid(86_400) - 24_107;
    let in_day = seconds.rem_euclid(86_400);
    let (y, m, d) = civil_from_days(days);
    let nanos = ((u128::from(fractions) * 1_000_000_000) >> 64) as u64;
    let fraction = if nanos == 0 {
        String::new()
    } else {
        format!(".{nanos:09}")
    };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}{fraction}Z",
        in_day / 3600,
        in_day / 60 % 60,
        in_day % 60
    )
}

/// The proleptic Gregorian date of a day counted from 1970-01-01 (Howard
/// Hinnant, "chrono-Compatible Low-Level Date Algorithms", `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// Where an object sits in the hierarchy.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Kind {
    File,
    Group(String),
    Channel(String, String),
}

/// Splits `/`, `/'group'` or `/'group'/'channel'` (with `''` for `'`).
pub(super) fn parse_path(path: &str) -> Option<Kind> {
    if path == "/" {
        return Some(Kind::File);
    }
    let mut names = Vec::new();
    let mut chars = path.chars().peekable();
    while chars.peek().is_some() {
        if chars.next() != Some('/') || chars.next() != Some('\'') {
            return None;
        }
        let mut name = String::new();
        loop {
            match chars.next()? {
                '\'' if chars.peek() == Some(&'\'') => {
                    chars.next();
                    name.push('\'');
                }
                '\'' => break,
                c => name.push(c),
            }
        }
        names.push(name);
    }
    let mut names = names.into_iter();
    match (names.next(), names.next(), names.next()) {
        (Some(g), None, None) => Some(Kind::Group(g)),
        (Some(g), Some(c), None) => Some(Kind::Channel(g, c)),
        _ => None,
    }
}

/// Raw data index: what one chunk holds of an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct RawIndex {
    pub(super) ty: DataType,
    pub(super) count: u64,
    /// Bytes of one chunk's values of this object.
    pub(super) bytes: u64,
}

/// What the file says about one object, gathered over all segments.
#[derive(Debug)]
pub(super) struct Object {
    pub(super) path: String,
    pub(super) kind: Kind,
    pub(super) properties: BTreeMap<String, Property>,
    /// The index last given, for `0x00000000` ("same as previous").
    pub(super) last_index: Option<RawIndex>,
    /// The type of its raw data, once it had any.
    pub(super) data_type: Option<DataType>,
    pub(super) values: Vec<f64>,
}

/// How reading one segment ended.
pub(super) enum Outcome {
    /// Read whole.
    Complete,
    /// The last segment, cut short: its whole values were read.
    Partial(String),
    /// The file ends inside this segment's lead-in or metadata: nothing of
    /// it was read.
    Lost(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_become_utc_dates() {
        // Unix times from Python's datetime, shifted by the 2 082 844 800 s
        // between 1904 and 1970.
        let shift = 2_082_844_800;
        assert_eq!(timestamp_text(shift, 0), "1970-01-01T00:00:00Z");
        assert_eq!(
            timestamp_text(shift + 951_782_400, 0),
            "2000-02-29T00:00:00Z"
        );
        assert_eq!(
            timestamp_text(shift + 4_107_628_799, 0),
            "2100-03-01T23:59:59Z"
        );
        assert_eq!(
            timestamp_text(shift - 11_670_912_000, 0),
            "1600-03-01T00:00:00Z"
        );
        assert_eq!(
            timestamp_text(0, u64::MAX),
            "1904-01-01T00:00:00.999999999Z"
        );
        assert_eq!(
            timestamp_text(-86_400, 1 << 63),
            "1903-12-31T00:00:00.500000000Z"
        );
        // Extremes do not overflow.
        assert!(timestamp_text(i64::MIN, 0).ends_with('Z'));
        assert!(timestamp_text(i64::MAX, u64::MAX).ends_with('Z'));
    }

    #[test]
    fn object_paths_split_with_quote_escaping() {
        assert_eq!(parse_path("/"), Some(Kind::File));
        assert_eq!(
            parse_path("/'Dr. T''s Events'"),
            Some(Kind::Group("Dr. T's Events".into()))
        );
        assert_eq!(
            parse_path("/'Dr. T''s Events'/'Time'"),
            Some(Kind::Channel("Dr. T's Events".into(), "Time".into()))
        );
        assert_eq!(
            parse_path("/''/''''"),
            Some(Kind::Channel("".into(), "'".into()))
        );
        for bad in ["", "//", "/'a", "/'a'b", "/a", "/'a'/'b'/'c'", "'a'"] {
            assert_eq!(parse_path(bad), None, "{bad}");
        }
    }
}
