//! A byte reader for the two ROS serializations: ROS 2's CDR (XCDR1) and ROS 1's.
//!
//! - **CDR** (ROS 2): a 4-byte encapsulation header (`00 01` little-endian, `00 00` big-endian,
//!   then two option bytes), then the fields. Each primitive of size n (1, 2, 4 or 8 bytes) is
//!   aligned to a multiple of n counted from the byte after the header. Strings are a `uint32`
//!   length that counts a terminating NUL, then the bytes and the NUL; sequences are a `uint32`
//!   count, then the elements; fixed arrays have no count.
//! - **ROS 1**: little-endian, no header and no alignment; strings are a `uint32` length (no NUL)
//!   then the bytes; sequences as in CDR.
//!
//! Every read checks the bytes left, so a short or corrupt message gives a [`DecodeError`] and
//! never a panic; a sequence count is checked against the bytes left before anything is
//! allocated.

use std::fmt;

/// Why a message could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError(pub String);

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Which serialization a message uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// ROS 2 CDR with its encapsulation header.
    Cdr,
    /// ROS 1 serialization.
    Ros1,
}

/// A cursor over one serialized message.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    /// Where alignment is counted from (after the CDR header).
    base: usize,
    align: bool,
    big_endian: bool,
}

impl<'a> Reader<'a> {
    /// A reader over `data` in the given encoding.
    ///
    /// # Errors
    /// A CDR message shorter than its header, or with an encapsulation other than plain CDR.
    pub fn new(data: &'a [u8], encoding: Encoding) -> Result<Self, DecodeError> {
        match encoding {
            Encoding::Ros1 => Ok(Self {
                buf: data,
                pos: 0,
                base: 0,
                align: false,
                big_endian: false,
            }),
            Encoding::Cdr => {
                let Some(head) = data.get(..4) else {
                    return Err(DecodeError(format!(
                        "{} bytes: shorter than the 4-byte CDR header",
                        data.len()
                    )));
                };
                let big_endian = match (head[0], head[1]) {
                    (0, 1) => false,
                    (0, 0) => true,
                    (a, b) => {
                        return Err(DecodeError(format!(
                            "CDR encapsulation {a:02x} {b:02x} is not plain CDR \
                             (00 00 or 00 01)"
                        )));
                    }
                };
                Ok(Self {
                    buf: data,
                    pos: 4,
                    base: 4,
                    align: true,
                    big_endian,
                })
            }
        }
    }

    /// Whether this is a ROS 1 message (whose `Header` has a `seq` and whose times are unsigned).
    pub fn is_ros1(&self) -> bool {
        !self.align
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], DecodeError> {
        let end = self.pos.checked_add(n).filter(|e| *e <= self.buf.len());
        let Some(end) = end else {
            return Err(DecodeError(format!(
                "the message ends at byte {} while reading {what} at byte {} ({n} bytes needed)",
                self.buf.len(),
                self.pos
            )));
        };
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn fixed<const N: usize>(&mut self, what: &str) -> Result<[u8; N], DecodeError> {
        if self.align && N > 1 {
            let off = (self.pos - self.base) % N;
            if off != 0 {
                self.take(N - off, "alignment padding")?;
            }
        }
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if self.big_endian {
            a.reverse();
        }
        Ok(a)
    }

    /// A `uint8` (or `int8`, `char`, `byte`).
    ///
    /// # Errors
    /// When the message ends.
    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.fixed::<1>("a uint8")?[0])
    }

    /// A `bool`.
    ///
    /// # Errors
    /// When the message ends.
    pub fn bool(&mut self) -> Result<bool, DecodeError> {
        Ok(self.u8()? != 0)
    }

    /// A `uint32`.
    ///
    /// # Errors
    /// When the message ends.
    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.fixed::<4>("a uint32")?))
    }

    /// An `int32`.
    ///
    /// # Errors
    /// When the message ends.
    pub fn i32(&mut self) -> Result<i32, DecodeError> {
        Ok(i32::from_le_bytes(self.fixed::<4>("an int32")?))
    }

    /// A `uint64`.
    ///
    /// # Errors
    /// When the message ends.
    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.fixed::<8>("a uint64")?))
    }

    /// A `float32`.
    ///
    /// # Errors
    /// When the message ends.
    pub fn f32(&mut self) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.fixed::<4>("a float32")?))
    }

    /// A `float64`.
    ///
    /// # Errors
    /// When the message ends.
    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.fixed::<8>("a float64")?))
    }

    /// `n` `float64`s of a fixed array, skipped.
    ///
    /// # Errors
    /// When the message ends.
    pub fn skip_f64s(&mut self, n: usize) -> Result<(), DecodeError> {
        for _ in 0..n {
            self.f64()?;
        }
        Ok(())
    }

    /// A `string` (lossy UTF-8).
    ///
    /// # Errors
    /// When the message ends before the string does.
    pub fn string(&mut self) -> Result<String, DecodeError> {
        let len = self.u32()? as usize;
        let bytes = self.take(len, "a string")?;
        let bytes = if self.align {
            // CDR counts the terminating NUL.
            bytes.strip_suffix(&[0]).unwrap_or(bytes)
        } else {
            bytes
        };
        Ok(String::from_utf8_lossy(bytes).into_owned())
    }

    /// A sequence's element count, checked against the bytes left (each element takes at least
    /// `min_size` bytes).
    ///
    /// # Errors
    /// When the message ends, or the count cannot fit in the bytes left.
    pub fn seq_len(&mut self, min_size: usize) -> Result<usize, DecodeError> {
        let n = self.u32()? as usize;
        let left = self.buf.len() - self.pos;
        if n.saturating_mul(min_size.max(1)) > left {
            return Err(DecodeError(format!(
                "a sequence of {n} elements at byte {} cannot fit in the {left} bytes left",
                self.pos
            )));
        }
        Ok(n)
    }

    /// A `time` (ROS 2 `builtin_interfaces/Time`: `int32 sec, uint32 nanosec`; ROS 1: `uint32
    /// secs, uint32 nsecs`) as nanoseconds since the Unix epoch.
    ///
    /// # Errors
    /// When the message ends.
    pub fn time_ns(&mut self) -> Result<i64, DecodeError> {
        let sec = if self.is_ros1() {
            i64::from(self.u32()?)
        } else {
            i64::from(self.i32()?)
        };
        let nsec = i64::from(self.u32()?);
        Ok(sec * 1_000_000_000 + nsec)
    }

    /// A `duration` (two 32-bit fields), skipped.
    ///
    /// # Errors
    /// When the message ends.
    pub fn skip_duration(&mut self) -> Result<(), DecodeError> {
        self.u32()?;
        self.u32()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_aligns_after_the_header() {
        // header, u8 = 7, 7 bytes of padding, f64 = 1.5, string "ab"
        let mut b = vec![0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        b.extend_from_slice(&1.5f64.to_le_bytes());
        b.extend_from_slice(&3u32.to_le_bytes());
        b.extend_from_slice(b"ab\0");
        let mut r = Reader::new(&b, Encoding::Cdr).unwrap();
        assert_eq!(r.u8().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.string().unwrap(), "ab");
        assert!(r.u8().unwrap_err().0.contains("ends at byte"));
    }

    #[test]
    fn ros1_has_no_alignment_and_big_endian_cdr_works() {
        let mut b = vec![7u8];
        b.extend_from_slice(&2.5f64.to_le_bytes());
        let mut r = Reader::new(&b, Encoding::Ros1).unwrap();
        assert_eq!((r.u8().unwrap(), r.f64().unwrap()), (7, 2.5));
        let mut b = vec![0, 0, 0, 0];
        b.extend_from_slice(&5u32.to_be_bytes());
        let mut r = Reader::new(&b, Encoding::Cdr).unwrap();
        assert_eq!(r.u32().unwrap(), 5);
        assert!(Reader::new(&[0, 1], Encoding::Cdr).is_err());
        assert!(Reader::new(&[0, 7, 0, 0], Encoding::Cdr).is_err());
    }

    #[test]
    fn huge_sequence_counts_are_refused() {
        let mut b = vec![0, 1, 0, 0];
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        let mut r = Reader::new(&b, Encoding::Cdr).unwrap();
        assert!(r.seq_len(8).unwrap_err().0.contains("cannot fit"));
    }
}
