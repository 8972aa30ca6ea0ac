//! Plain serialization of the `unitree_hg` messages in two layouts: XCDR1 (the DDS wire format:
//! each primitive aligned to its size counted from the start of the body, structs not padded)
//! and the C struct layout the CRC covers (natural alignment, structs aligned and padded to
//! their largest member, padding bytes zero). Writer and reader never panic: running past the
//! buffer sets a flag that `finish` turns into a [`WireError`].

/// Which byte layout a [`Writer`] / [`Reader`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// XCDR1 body, little endian (after the 4-byte encapsulation header).
    Cdr,
    /// The C struct in memory (x86-64 / aarch64 natural alignment), little endian.
    C,
}

/// The 4-byte encapsulation header of an XCDR1 little-endian payload (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A message that does not fit or does not parse.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("message needs more than the {have} bytes of its buffer")]
    Overflow { have: usize },
    #[error("message of {have} bytes is truncated (needs {need})")]
    Truncated { have: usize, need: usize },
    #[error("message of {have} bytes has {extra} trailing bytes")]
    Trailing { have: usize, extra: usize },
    #[error("encapsulation {found:#06x} is not CDR_LE (0x0001) or CDR_BE (0x0000, refused)")]
    Encapsulation { found: u16 },
}

/// Serializes primitives into a caller-owned buffer.
pub struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
    layout: Layout,
    overflow: bool,
}

impl<'a> Writer<'a> {
    pub fn new(buf: &'a mut [u8], layout: Layout) -> Self {
        Self {
            buf,
            pos: 0,
            layout,
            overflow: false,
        }
    }

    fn put(&mut self, bytes: &[u8]) {
        match self.buf.get_mut(self.pos..self.pos + bytes.len()) {
            Some(dst) => dst.copy_from_slice(bytes),
            None => self.overflow = true,
        }
        self.pos += bytes.len();
    }

    fn align(&mut self, a: usize) {
        while !self.pos.is_multiple_of(a) {
            self.put(&[0]);
        }
    }

    /// Start of a struct whose largest member has alignment `a` (C layout only).
    pub fn begin(&mut self, a: usize) {
        if self.layout == Layout::C {
            self.align(a);
        }
    }

    /// End of such a struct: C pads it to a multiple of `a`.
    pub fn end(&mut self, a: usize) {
        self.begin(a);
    }

    pub fn u8(&mut self, v: u8) {
        self.put(&[v]);
    }

    pub fn i16(&mut self, v: i16) {
        self.align(2);
        self.put(&v.to_le_bytes());
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.put(&v.to_le_bytes());
    }

    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.put(&v.to_le_bytes());
    }

    /// Bytes written, or the overflow.
    pub fn finish(self) -> Result<usize, WireError> {
        if self.overflow {
            Err(WireError::Overflow {
                have: self.buf.len(),
            })
        } else {
            Ok(self.pos)
        }
    }
}

/// Parses primitives from a byte slice (missing bytes read as 0 and are reported by `finish`).
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    layout: Layout,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8], layout: Layout) -> Self {
        Self {
            buf,
            pos: 0,
            layout,
        }
    }

    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        if let Some(src) = self.buf.get(self.pos..self.pos + N) {
            out.copy_from_slice(src);
        }
        self.pos += N;
        out
    }

    fn align(&mut self, a: usize) {
        self.pos = self.pos.next_multiple_of(a);
    }

    pub fn begin(&mut self, a: usize) {
        if self.layout == Layout::C {
            self.align(a);
        }
    }

    pub fn end(&mut self, a: usize) {
        self.begin(a);
    }

    pub fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }

    pub fn i16(&mut self) -> i16 {
        self.align(2);
        i16::from_le_bytes(self.take())
    }

    pub fn u32(&mut self) -> u32 {
        self.align(4);
        u32::from_le_bytes(self.take())
    }

    pub fn f32(&mut self) -> f32 {
        self.align(4);
        f32::from_le_bytes(self.take())
    }

    /// The whole slice must have been read: not less, not more.
    pub fn finish(self) -> Result<(), WireError> {
        let have = self.buf.len();
        if self.pos > have {
            Err(WireError::Truncated {
                have,
                need: self.pos,
            })
        } else if self.pos < have {
            Err(WireError::Trailing {
                have,
                extra: have - self.pos,
            })
        } else {
            Ok(())
        }
    }
}

/// A message or member that has both layouts.
pub trait Wire: Sized {
    /// Largest member alignment (the C struct's alignment).
    const ALIGN: usize;
    fn put(&self, w: &mut Writer<'_>);
    fn get(r: &mut Reader<'_>) -> Self;
}

/// Serializes `m` into `buf` in `layout`; the bytes written.
pub fn encode<M: Wire>(m: &M, buf: &mut [u8], layout: Layout) -> Result<usize, WireError> {
    let mut w = Writer::new(buf, layout);
    m.put(&mut w);
    w.finish()
}

/// Parses a whole `buf` in `layout`.
pub fn decode<M: Wire>(buf: &[u8], layout: Layout) -> Result<M, WireError> {
    let mut r = Reader::new(buf, layout);
    let m = M::get(&mut r);
    r.finish().map(|()| m)
}

/// Checks an encapsulation header: XCDR1 little endian only (what the robot and Cyclone send);
/// returns the body.
pub fn cdr_body(payload: &[u8]) -> Result<&[u8], WireError> {
    let (head, body) = payload.split_at_checked(4).ok_or(WireError::Truncated {
        have: payload.len(),
        need: 4,
    })?;
    let found = u16::from_be_bytes([head[0], head[1]]);
    if found != 0x0001 {
        return Err(WireError::Encapsulation { found });
    }
    Ok(body)
}
