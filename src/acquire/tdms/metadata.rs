//! Metadata: the object list, raw data indexes and properties.

use std::collections::BTreeMap;
use std::io::{Read, Seek};

use super::reader::Reader;
use super::types::{parse_path, DataType, Kind, Num, Object, Property, RawIndex};
use super::{
    INDEX_DAQMX_DIGITAL_LINE, INDEX_DAQMX_FORMAT_CHANGING, INDEX_NO_DATA, INDEX_SAME_AS_PREVIOUS,
    MIN_OBJECT_LEN, MIN_PROPERTY_LEN, TOC_NEW_OBJ_LIST,
};
use crate::acquire::recording::AcquireError;

impl<R: Read + Seek> Reader<'_, '_, R> {
    /// `N` bytes of metadata, if they lie before its end.
    fn meta<const N: usize>(&mut self, what: &str) -> Result<[u8; N], AcquireError> {
        let left = self.meta_end.saturating_sub(self.pos);
        if N as u64 > left {
            return Err(self.err(
                self.pos,
                format!(
                    "{what} needs {N} bytes, but the metadata ends {left} bytes later \
                     (at the raw-data offset, byte {})",
                    self.meta_end
                ),
            ));
        }
        let mut b = [0u8; N];
        self.read(&mut b)?;
        Ok(b)
    }

    fn meta_u32(&mut self, what: &str) -> Result<u32, AcquireError> {
        let b = self.meta::<4>(what)?;
        Ok(self.u32_of(&b))
    }

    fn meta_u64(&mut self, what: &str) -> Result<u64, AcquireError> {
        let b = self.meta::<8>(what)?;
        Ok(self.u64_of(&b))
    }

    fn meta_string(&mut self, what: &str) -> Result<String, AcquireError> {
        let at = self.pos;
        let len = u64::from(self.meta_u32(what)?);
        let left = self.meta_end - self.pos;
        if len > left {
            return Err(self.err(
                at,
                format!("{what} claims {len} bytes, but only {left} bytes of the metadata remain"),
            ));
        }
        let mut b = vec![0u8; len as usize];
        self.read(&mut b)?;
        Ok(match String::from_utf8(b) {
            Ok(s) => s,
            Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
        })
    }

    /// Checks that `count` items of at least `min_len` bytes each fit in
    /// the rest of the metadata, so that a corrupt count cannot make the
    /// reader loop or allocate for nothing.
    fn fits(&self, at: u64, count: u32, min_len: u64, what: &str) -> Result<(), AcquireError> {
        let left = self.meta_end - self.pos;
        if u64::from(count) * min_len > left {
            return Err(self.err(
                at,
                format!(
                    "{count} {what} of at least {min_len} bytes each cannot fit in the \
                     {left} bytes left of the metadata"
                ),
            ));
        }
        Ok(())
    }

    /// Reads the metadata of the current segment and updates the object
    /// list.
    pub(super) fn metadata(&mut self, toc: u32) -> Result<(), AcquireError> {
        if toc & TOC_NEW_OBJ_LIST != 0 {
            self.list.clear();
            self.in_list.clear();
        }
        let at = self.pos;
        let count = self.meta_u32("the object count")?;
        self.fits(at, count, MIN_OBJECT_LEN, "objects")?;
        for _ in 0..count {
            let path_at = self.pos;
            let path = self.meta_string("an object path")?;
            let Some(kind) = parse_path(&path) else {
                return Err(self.err(
                    path_at,
                    format!("object path `{path}` is not `/`, `/'group'` or `/'group'/'channel'`"),
                ));
            };
            let id = match self.by_path.get(&path) {
                Some(&id) => id,
                None => {
                    self.by_path.insert(path.clone(), self.objects.len());
                    self.objects.push(Object {
                        path,
                        kind,
                        properties: BTreeMap::new(),
                        last_index: None,
                        data_type: None,
                        values: Vec::new(),
                    });
                    self.objects.len() - 1
                }
            };
            let index = self.raw_index(id)?;
            match self.in_list.get(&id) {
                Some(&k) => self.list[k].1 = index,
                None => {
                    self.in_list.insert(id, self.list.len());
                    self.list.push((id, index));
                }
            }
            let at = self.pos;
            let n = self.meta_u32("a property count")?;
            self.fits(at, n, MIN_PROPERTY_LEN, "properties")?;
            for _ in 0..n {
                let name = self.meta_string("a property name")?;
                let value = self.property(id, &name)?;
                self.objects[id].properties.insert(name, value);
            }
        }
        Ok(())
    }

    /// Reads the raw data index of object `id`: its index in this segment,
    /// or `None` if it has no data here.
    fn raw_index(&mut self, id: usize) -> Result<Option<RawIndex>, AcquireError> {
        let at = self.pos;
        let header = self.meta_u32("a raw data index")?;
        let index = match header {
            INDEX_NO_DATA => return Ok(None),
            INDEX_SAME_AS_PREVIOUS => match self.objects[id].last_index {
                Some(index) => index,
                None => {
                    return Err(self.err(
                        at,
                        format!(
                            "the raw data index of `{}` is \"same as before\", but no earlier \
                             segment gave one",
                            self.objects[id].path
                        ),
                    ))
                }
            },
            INDEX_DAQMX_FORMAT_CHANGING | INDEX_DAQMX_DIGITAL_LINE => {
                return Err(self.daqmx(at, id));
            }
            _ => {
                let index = self.new_raw_index(id)?;
                self.objects[id].last_index = Some(index);
                index
            }
        };
        self.check_raw_data(id, at, index)?;
        Ok(Some(index))
    }

    /// A raw data index given in full for object `id`: its data type (one
    /// that can be read), its dimension (1) and its number of values and
    /// bytes.
    fn new_raw_index(&mut self, id: usize) -> Result<RawIndex, AcquireError> {
        let ty_at = self.pos;
        let code = self.meta_u32("a raw data type")?;
        let Some(ty) = DataType::from_code(code) else {
            return Err(self.err(
                ty_at,
                format!(
                    "unknown data type code 0x{code:X} for `{}`",
                    self.objects[id].path
                ),
            ));
        };
        if ty == DataType::DaqmxRaw {
            return Err(self.daqmx(ty_at, id));
        }
        let dim_at = self.pos;
        let dimension = self.meta_u32("an array dimension")?;
        if dimension != 1 {
            return Err(self.err(
                dim_at,
                format!(
                    "array dimension {dimension} for `{}`; TDMS allows only 1",
                    self.objects[id].path
                ),
            ));
        }
        let count = self.meta_u64("a number of values")?;
        let bytes = match ty {
            DataType::String => self.meta_u64("a total size of strings")?,
            DataType::Void if count == 0 => 0,
            _ => match ty.size() {
                Some(size) => count.checked_mul(size).ok_or_else(|| {
                    self.err(
                        dim_at + 4,
                        format!("{count} values of {} do not fit in a file", ty.name()),
                    )
                })?,
                None => {
                    return Err(self.err(
                        ty_at,
                        format!(
                            "`{}` holds {} data, which cannot be read",
                            self.objects[id].path,
                            ty.name()
                        ),
                    ))
                }
            },
        };
        Ok(RawIndex { ty, count, bytes })
    }

    /// Refuses raw data (its index at `at`) on an object `id` that is not
    /// a channel, and a channel's change of data type; a channel's first
    /// data give it its type.
    fn check_raw_data(&mut self, id: usize, at: u64, index: RawIndex) -> Result<(), AcquireError> {
        let object = &self.objects[id];
        if !matches!(object.kind, Kind::Channel(..)) {
            return Err(self.err(
                at,
                format!("`{}` has raw data, but only channels can", object.path),
            ));
        }
        if index.ty != DataType::Void {
            match object.data_type {
                Some(ty) if ty != index.ty => {
                    return Err(self.err(
                        at,
                        format!(
                            "`{}` changes its data type from {} to {}",
                            object.path,
                            ty.name(),
                            index.ty.name()
                        ),
                    ))
                }
                Some(_) => {}
                None => self.objects[id].data_type = Some(index.ty),
            }
        }
        Ok(())
    }

    fn daqmx(&self, at: u64, id: usize) -> AcquireError {
        self.err(
            at,
            format!(
                "`{}` holds DAQmx raw data, which is not supported; convert the file \
                 to plain TDMS first (LabVIEW, DIAdem or npTDMS can)",
                self.objects[id].path
            ),
        )
    }

    /// Reads the type code and value of property `name` of object `id`.
    fn property(&mut self, id: usize, name: &str) -> Result<Property, AcquireError> {
        let at = self.pos;
        let code = self.meta_u32("a property type")?;
        let unreadable = |r: &Self, what: &str| {
            r.err(
                at,
                format!(
                    "property `{name}` of `{}` is of type {what}, which cannot be read",
                    r.objects[id].path
                ),
            )
        };
        let Some(ty) = DataType::from_code(code) else {
            return Err(unreadable(self, &format!("0x{code:X} (unknown)")));
        };
        let what = "a property value";
        Ok(match ty {
            DataType::Num(n) => {
                macro_rules! get {
                    ($t:ty, $len:literal) => {{
                        let b = self.meta::<$len>(what)?;
                        if self.big {
                            <$t>::from_be_bytes(b)
                        } else {
                            <$t>::from_le_bytes(b)
                        }
                    }};
                }
                match n {
                    Num::I8 => Property::Int(get!(i8, 1).into()),
                    Num::I16 => Property::Int(get!(i16, 2).into()),
                    Num::I32 => Property::Int(get!(i32, 4).into()),
                    Num::I64 => Property::Int(get!(i64, 8)),
                    Num::U8 => Property::UInt(get!(u8, 1).into()),
                    Num::U16 => Property::UInt(get!(u16, 2).into()),
                    Num::U32 => Property::UInt(get!(u32, 4).into()),
                    Num::U64 => Property::UInt(get!(u64, 8)),
                    Num::F32 => Property::F32(get!(f32, 4)),
                    Num::F64 => Property::F64(get!(f64, 8)),
                }
            }
            DataType::String => Property::Text(self.meta_string(what)?),
            DataType::Bool => Property::Bool(self.meta::<1>(what)?[0] != 0),
            DataType::Timestamp => {
                // One 128-bit fixed-point number: the fractions are the low
                // half, so they come first in a little-endian segment.
                let first = self.meta_u64(what)?;
                let second = self.meta_u64(what)?;
                let (seconds, fractions) = if self.big {
                    (first, second)
                } else {
                    (second, first)
                };
                Property::Time(seconds as i64, fractions)
            }
            DataType::ComplexF32 => {
                let re = f32::from_bits(self.meta_u32(what)?);
                let im = f32::from_bits(self.meta_u32(what)?);
                Property::Complex(re.into(), im.into())
            }
            DataType::ComplexF64 => {
                let re = f64::from_bits(self.meta_u64(what)?);
                let im = f64::from_bits(self.meta_u64(what)?);
                Property::Complex(re, im)
            }
            DataType::Void | DataType::Extended | DataType::FixedPoint | DataType::DaqmxRaw => {
                return Err(unreadable(self, ty.name()))
            }
        })
    }
}
