//! Text output without `core::fmt` (whose code carries panic paths that
//! would defeat `panic-never`): hex words, decimals, fixed-point numbers.

use heapless::Vec;

/// An output line under construction; bytes past the capacity are dropped.
pub struct Text<const N: usize> {
    bytes: Vec<u8, N>,
}

impl<const N: usize> Default for Text<N> {
    fn default() -> Self {
        Text { bytes: Vec::new() }
    }
}

impl<const N: usize> Text<N> {
    /// An empty line.
    pub fn new() -> Self {
        Self::default()
    }

    /// The bytes so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Append raw text.
    pub fn str(&mut self, s: &str) -> &mut Self {
        for &b in s.as_bytes() {
            let _ = self.bytes.push(b);
        }
        self
    }

    /// Append `v` as 8 lowercase hex digits.
    pub fn hex32(&mut self, v: u32) -> &mut Self {
        for shift in (0..8).rev() {
            let d = ((v >> (shift * 4)) & 0xf) as u8;
            let _ = self
                .bytes
                .push(if d < 10 { b'0' + d } else { b'a' + d - 10 });
        }
        self
    }

    /// Append an unsigned decimal.
    pub fn u32(&mut self, mut v: u32) -> &mut Self {
        let mut digits = [0u8; 10];
        let mut n = 0;
        loop {
            if let Some(d) = digits.get_mut(n) {
                *d = b'0' + (v % 10) as u8;
            }
            n += 1;
            v /= 10;
            if v == 0 || n >= digits.len() {
                break;
            }
        }
        for k in (0..n).rev() {
            if let Some(&d) = digits.get(k) {
                let _ = self.bytes.push(d);
            }
        }
        self
    }

    /// Append `x` with 3 decimals (for human-readable demo output).
    pub fn fixed3(&mut self, x: f32) -> &mut Self {
        if x.is_nan() {
            return self.str("NaN");
        }
        if x < 0.0 {
            self.str("-");
        } else {
            self.str("+");
        }
        let scaled = libm::roundf(libm::fabsf(x) * 1000.0);
        let milli = if scaled < 4.0e9 {
            scaled as u32
        } else {
            u32::MAX
        };
        self.u32(milli / 1000).str(".");
        let frac = milli % 1000;
        if frac < 100 {
            self.str("0");
        }
        if frac < 10 {
            self.str("0");
        }
        self.u32(frac)
    }

    /// Append a newline.
    pub fn newline(&mut self) -> &mut Self {
        self.str("\n")
    }
}

/// Parse 1..=8 hex digits.
pub fn parse_hex32(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 8 {
        return None;
    }
    let mut v = 0u32;
    for &c in s {
        let d = match c {
            b'0'..=b'9' => c - b'0',
            b'a'..=b'f' => c - b'a' + 10,
            b'A'..=b'F' => c - b'A' + 10,
            _ => return None,
        };
        v = (v << 4) | u32::from(d);
    }
    Some(v)
}

/// Parse a small unsigned decimal.
pub fn parse_u32(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 9 {
        return None;
    }
    let mut v = 0u32;
    for &c in s {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v * 10 + u32::from(c - b'0');
    }
    Some(v)
}
