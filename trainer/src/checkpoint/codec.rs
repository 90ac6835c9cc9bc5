//! Little-endian, length-prefixed encoding of the checkpoint payload.
//!
//! Hand-written rather than serde-derived so a 1 GB replay buffer is written as raw f32
//! runs, and so every decoding failure is a typed [`DecodeError`] naming the field.

/// Why a payload could not be decoded.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// The payload ended while reading `field`.
    UnexpectedEnd {
        /// What was being read.
        field: &'static str,
    },
    /// A value is impossible (bad enum tag, inconsistent lengths, invalid UTF-8, …).
    Invalid {
        /// What was being read.
        field: &'static str,
        /// What was wrong.
        reason: String,
    },
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DecodeError::UnexpectedEnd { field } => write!(f, "payload ends inside `{field}`"),
            DecodeError::Invalid { field, reason } => write!(f, "invalid `{field}`: {reason}"),
        }
    }
}

impl std::error::Error for DecodeError {}

/// Appends values to a byte vector.
#[derive(Debug, Default)]
pub struct Writer {
    /// The bytes written so far.
    pub bytes: Vec<u8>,
}

impl Writer {
    /// A `u8`.
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    /// A `u64`.
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// A `u128`.
    pub fn u128(&mut self, v: u128) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// An `f32`.
    pub fn f32(&mut self, v: f32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// A length-prefixed byte string.
    pub fn bytes(&mut self, v: &[u8]) {
        self.u64(v.len() as u64);
        self.bytes.extend_from_slice(v);
    }
    /// A length-prefixed UTF-8 string.
    pub fn str(&mut self, v: &str) {
        self.bytes(v.as_bytes());
    }
    /// A length-prefixed `f32` run.
    pub fn f32s(&mut self, v: &[f32]) {
        self.u64(v.len() as u64);
        self.bytes.reserve(v.len() * 4);
        for x in v {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// A length-prefixed `u32` run.
    pub fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// A length-prefixed `bool` run (one byte each).
    pub fn bools(&mut self, v: &[bool]) {
        self.u64(v.len() as u64);
        self.bytes.extend(v.iter().map(|&b| u8::from(b)));
    }
}

/// Reads values back in the order they were written.
#[derive(Debug)]
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    /// Reads from `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { rest: bytes }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.rest.len()
    }

    fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], DecodeError> {
        if n > self.rest.len() {
            return Err(DecodeError::UnexpectedEnd { field });
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], DecodeError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N, field)?);
        Ok(out)
    }

    /// A `u8`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        Ok(self.array::<1>(field)?[0])
    }
    /// A `u64`.
    pub fn u64(&mut self, field: &'static str) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.array(field)?))
    }
    /// A `u128`.
    pub fn u128(&mut self, field: &'static str) -> Result<u128, DecodeError> {
        Ok(u128::from_le_bytes(self.array(field)?))
    }
    /// An `f32`.
    pub fn f32(&mut self, field: &'static str) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.array(field)?))
    }

    /// A length prefix for items of `item_bytes` bytes, checked against what is left so a
    /// corrupt length cannot trigger a huge allocation.
    fn len(&mut self, item_bytes: usize, field: &'static str) -> Result<usize, DecodeError> {
        let n = self.u64(field)?;
        let fits = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(item_bytes))
            .is_some_and(|b| b <= self.rest.len());
        if fits {
            Ok(n as usize)
        } else {
            Err(DecodeError::UnexpectedEnd { field })
        }
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let n = self.len(1, field)?;
        self.take(n, field)
    }
    /// A length-prefixed UTF-8 string.
    pub fn string(&mut self, field: &'static str) -> Result<String, DecodeError> {
        let b = self.bytes(field)?;
        String::from_utf8(b.to_vec()).map_err(|e| DecodeError::Invalid {
            field,
            reason: e.to_string(),
        })
    }
    /// A length-prefixed `f32` run.
    pub fn f32s(&mut self, field: &'static str) -> Result<Vec<f32>, DecodeError> {
        let n = self.len(4, field)?;
        let b = self.take(n * 4, field)?;
        Ok(b.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    /// A length-prefixed `u32` run.
    pub fn u32s(&mut self, field: &'static str) -> Result<Vec<u32>, DecodeError> {
        let n = self.len(4, field)?;
        let b = self.take(n * 4, field)?;
        Ok(b.chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    /// A length-prefixed `bool` run.
    pub fn bools(&mut self, field: &'static str) -> Result<Vec<bool>, DecodeError> {
        let b = self.bytes(field)?;
        b.iter()
            .map(|&x| match x {
                0 => Ok(false),
                1 => Ok(true),
                other => Err(DecodeError::Invalid {
                    field,
                    reason: format!("bool byte {other}"),
                }),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let mut w = Writer::default();
        w.u64(7);
        w.f32s(&[1.5, -2.0]);
        w.str("hi");
        w.bools(&[true, false]);
        w.u128(u128::MAX - 3);
        let mut r = Reader::new(&w.bytes);
        assert_eq!(r.u64("a").unwrap(), 7);
        assert_eq!(r.f32s("b").unwrap(), [1.5, -2.0]);
        assert_eq!(r.string("c").unwrap(), "hi");
        assert_eq!(r.bools("d").unwrap(), [true, false]);
        assert_eq!(r.u128("e").unwrap(), u128::MAX - 3);
        assert_eq!(r.remaining(), 0);
        for cut in 0..w.bytes.len() {
            let mut r = Reader::new(&w.bytes[..cut]);
            let ok = r.u64("a").is_ok()
                && r.f32s("b").is_ok()
                && r.string("c").is_ok()
                && r.bools("d").is_ok()
                && r.u128("e").is_ok();
            assert!(!ok, "cut at {cut} decoded");
        }
    }
}
