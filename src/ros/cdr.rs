//! CDR, the serialization of ROS 2 messages (OMG XCDR1 as rmw writes it):
//! a 4-byte encapsulation header (`00 01` little-endian, `00 00`
//! big-endian, two option bytes), then each primitive aligned to its own
//! size (at most 8) counted from after the header; strings are a `u32`
//! length including the NUL, sequences a `u32` count, fixed arrays none.
//!
//! [`Reader`] checks every length against the bytes left, so a corrupt
//! message is an error naming the field, never a panic or a huge allocation.
use crate::error::{Error, Result};

/// Reads a CDR (XCDR1) message, each length checked against the bytes left.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    little: bool,
    /// The message type, for errors.
    what: &'static str,
}

impl<'a> Reader<'a> {
    /// A reader over one serialized message of type `what`.
    pub fn new(data: &'a [u8], what: &'static str) -> Result<Self> {
        let little = match data {
            [0, 1, _, _, ..] => true,
            [0, 0, _, _, ..] => false,
            [a, b, _, _, ..] => {
                return Err(bad(what, format!("encapsulation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)")))
            }
            _ => return Err(bad(what, format!("{} bytes: shorter than the CDR header", data.len()))),
        };
        Ok(Reader { buf: &data[4..], pos: 0, little, what })
    }

    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len()).ok_or_else(|| {
            bad(
                self.what,
                format!("{field}: {n} bytes needed at offset {}, {} left", self.pos, self.buf.len() - self.pos),
            )
        })?;
        let out = &self.buf[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn align(&mut self, n: usize, field: &str) -> Result<()> {
        let pad = (n - self.pos % n) % n;
        self.take(pad, field).map(|_| ())
    }

    fn fixed<const N: usize>(&mut self, field: &str) -> Result<[u8; N]> {
        self.align(N, field)?;
        let b: [u8; N] = self.take(N, field)?.try_into().expect("take returns N bytes");
        Ok(b)
    }

    /// A `uint8`.
    pub fn u8(&mut self, field: &str) -> Result<u8> {
        Ok(self.take(1, field)?[0])
    }
    /// A `bool` (one byte, 0 or 1).
    pub fn bool(&mut self, field: &str) -> Result<bool> {
        Ok(self.u8(field)? != 0)
    }
    /// A `uint32`.
    pub fn u32(&mut self, field: &str) -> Result<u32> {
        let b = self.fixed::<4>(field)?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }
    /// An `int32`.
    pub fn i32(&mut self, field: &str) -> Result<i32> {
        Ok(self.u32(field)? as i32)
    }
    /// A `float32`.
    pub fn f32(&mut self, field: &str) -> Result<f32> {
        Ok(f32::from_bits(self.u32(field)?))
    }
    /// A `float64`.
    pub fn f64(&mut self, field: &str) -> Result<f64> {
        let b = self.fixed::<8>(field)?;
        Ok(f64::from_bits(if self.little { u64::from_le_bytes(b) } else { u64::from_be_bytes(b) }))
    }
    /// A fixed array of `float64`.
    pub fn f64s<const N: usize>(&mut self, field: &str) -> Result<[f64; N]> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(field)?;
        }
        Ok(out)
    }

    /// A `u32` count, checked against the bytes left for `size`-byte elements.
    pub fn count(&mut self, size: usize, field: &str) -> Result<usize> {
        let n = self.u32(field)? as usize;
        let left = self.buf.len() - self.pos;
        if n.checked_mul(size).is_none_or(|b| b > left) {
            return Err(bad(self.what, format!("{field}: {n} elements claimed, {left} bytes left")));
        }
        Ok(n)
    }

    /// A `string` (length with its NUL, then the bytes).
    pub fn string(&mut self, field: &str) -> Result<String> {
        let n = self.count(1, field)?;
        let raw = self.take(n, field)?;
        let raw = raw.strip_suffix(&[0]).unwrap_or(raw);
        std::str::from_utf8(raw).map(str::to_owned).map_err(|_| bad(self.what, format!("{field} is not UTF-8")))
    }

    /// A `uint8[]`, borrowed.
    pub fn bytes(&mut self, field: &str) -> Result<&'a [u8]> {
        let n = self.count(1, field)?;
        self.take(n, field)
    }

    /// Skips a `float64[]`.
    pub fn skip_f64s(&mut self, field: &str) -> Result<()> {
        let n = self.count(8, field)?;
        for _ in 0..n {
            self.f64(field)?;
        }
        Ok(())
    }
}

fn bad(what: &str, message: String) -> Error {
    Error::format(format!("CDR {what}"), message)
}

/// Little-endian CDR, the encoding rmw writes on every common platform.
pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Self::new()
    }
}

impl Writer {
    /// An empty little-endian message (encapsulation header written).
    pub fn new() -> Self {
        Writer { buf: vec![0, 1, 0, 0] }
    }

    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }

    /// A `uint8`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.u32(v as u32);
    }
    /// A `float32`.
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `string`.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// A `uint8[]` sequence.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
    }
    /// A `float32[]` sequence.
    pub fn f32s(&mut self, v: &[f32]) {
        self.u32(v.len() as u32);
        for &x in v {
            self.f32(x);
        }
    }
    /// The message's bytes.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut w = Writer::new();
        w.u8(7);
        w.f64(1.5);
        w.string("ab");
        let bytes = w.finish();
        assert_eq!(bytes.len(), 4 + 8 + 8 + 4 + 3);
        let mut r = Reader::new(&bytes, "test").unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), 1.5);
        assert_eq!(r.string("c").unwrap(), "ab");
        assert!(r.u32("d").is_err());
    }

    #[test]
    fn big_endian_reads_and_lengths_are_bounded() {
        let bytes = [0u8, 0, 0, 0, 0, 0, 0, 2, 0xff, 0xff, 0xff, 0xff];
        let mut r = Reader::new(&bytes, "test").unwrap();
        assert_eq!(r.u32("n").unwrap(), 2);
        let e = r.bytes("data").unwrap_err().to_string();
        assert!(e.contains("data: 4294967295 elements claimed"), "{e}");
        assert!(Reader::new(&[1, 2, 3, 4], "test").is_err());
    }
}
