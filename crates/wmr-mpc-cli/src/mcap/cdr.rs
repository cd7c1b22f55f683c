//! The CDR serializer of the ROS 2 messages: plain CDR (XCDR version 1),
//! little-endian, as ROS 2's rmw implementations put on the wire and rosbag2
//! stores.
//!
//! A message is a 4-byte encapsulation header `00 01 00 00` (representation
//! identifier `CDR_LE`, options zero) followed by the fields in declaration
//! order, nested messages inlined:
//! - a primitive of size `s` (1, 2, 4 or 8 bytes) starts at an offset that is
//!   a multiple of `s`, counted from the end of the header (zero bytes pad);
//! - a `string` is a `uint32` length that counts the terminating NUL, the
//!   UTF-8 bytes, then the NUL;
//! - a sequence `T[]` is a `uint32` element count, then the elements;
//!   a fixed array `T[n]` is the `n` elements alone.
//!
//! The buffer is kept between messages, so that encoding a message allocates
//! only when it is larger than every message before it.

/// The encapsulation header: `CDR_LE` (plain CDR, little-endian), options 0.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writes one CDR message into a reusable buffer.
#[derive(Debug, Default)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    /// An empty writer.
    pub fn new() -> Self {
        CdrWriter::default()
    }

    /// Starts a new message: clears the buffer and writes the header.
    pub fn begin(&mut self) -> &mut Self {
        self.buf.clear();
        self.buf.extend_from_slice(&HEADER);
        self
    }

    /// The message so far, header included.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    /// Pads with zeros to a multiple of `size` from the end of the header.
    fn align(&mut self, size: usize) {
        let offset = self.buf.len() - HEADER.len();
        let pad = (size - offset % size) % size;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// `uint8` (also `byte`, `char`).
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// `bool`: one byte, 0 or 1.
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    /// `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `string`: length with the NUL, bytes, NUL.
    pub fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// The element count that starts a sequence `T[]`.
    pub fn len(&mut self, n: usize) {
        // No message of a run comes near 2^32 elements (paths are capped).
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// `float64[]`: count, then the values.
    pub fn f64_seq(&mut self, values: &[f64]) {
        self.len(values.len());
        self.f64_array(values);
    }

    /// `float64[n]`: the values alone.
    pub fn f64_array(&mut self, values: &[f64]) {
        for &v in values {
            self.f64(v);
        }
    }

    /// Bytes as they are: the elements of a `uint8[]` whose count was written.
    pub fn raw(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// `string[]`: count, then the strings.
    pub fn string_seq(&mut self, strings: &[&str]) {
        self.len(strings.len());
        for s in strings {
            self.string(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(f: impl FnOnce(&mut CdrWriter)) -> Vec<u8> {
        let mut w = CdrWriter::new();
        f(w.begin());
        w.bytes().to_vec()
    }

    #[test]
    fn header_only() {
        assert_eq!(message(|_| {}), vec![0, 1, 0, 0]);
    }

    /// `std_msgs/Header { stamp: { sec: 1, nanosec: 2 }, frame_id: "odom" }`
    /// then a `float64`: the string ends at payload offset 4 + 4 + 4 + 5 =
    /// 17, so the double is padded to 24. Bytes derived by hand from the
    /// rules in the module docs.
    #[test]
    fn header_string_then_double_is_padded_to_eight() {
        let bytes = message(|w| {
            w.i32(1); // stamp.sec       offset 0..4
            w.u32(2); // stamp.nanosec   offset 4..8
            w.string("odom"); // length 5 at 8..12, "odom\0" at 12..17
            w.f64(1.5); // pad 17..24, value at 24..32
        });
        let mut expected = vec![0, 1, 0, 0];
        expected.extend([1, 0, 0, 0]);
        expected.extend([2, 0, 0, 0]);
        expected.extend([5, 0, 0, 0]);
        expected.extend(b"odom\0");
        expected.extend([0; 7]);
        // 1.5 = 0x3FF8_0000_0000_0000, little-endian.
        expected.extend([0, 0, 0, 0, 0, 0, 0xF8, 0x3F]);
        assert_eq!(bytes, expected);
        assert_eq!(bytes.len(), 4 + 32);
    }

    /// Alignment counts from the end of the encapsulation header, not from
    /// the start of the buffer: a `uint8` then a `uint32` pads 3 bytes.
    #[test]
    fn alignment_is_relative_to_the_payload() {
        let bytes = message(|w| {
            w.u8(7);
            w.u32(0x0403_0201);
            w.bool(true);
            w.i32(-2); // two's complement 0xFFFF_FFFE
        });
        assert_eq!(
            bytes,
            vec![0, 1, 0, 0, 7, 0, 0, 0, 1, 2, 3, 4, 1, 0, 0, 0, 0xFE, 0xFF, 0xFF, 0xFF]
        );
    }

    /// Sequences carry a count, fixed arrays none; an empty string is the
    /// length 1 and the NUL.
    #[test]
    fn sequences_arrays_and_empty_strings() {
        let bytes = message(|w| {
            w.string(""); // 0..4 length 1, 4 NUL
            w.f64_seq(&[2.0]); // pad 5..8, count at 8..12, pad 12..16, value 16..24
            w.f64_array(&[-2.0]); // 24..32
            w.string_seq(&["a"]); // count 32..36, length 36..40, "a\0" 40..42
            w.len(2); // pad 42..44, count 44..48
            w.raw(&[9, 8]); // bytes 48..50, no padding
        });
        let mut e = vec![0, 1, 0, 0];
        e.extend([1, 0, 0, 0, 0]);
        e.extend([0; 3]);
        e.extend([1, 0, 0, 0]);
        e.extend([0; 4]);
        e.extend(2.0f64.to_le_bytes());
        e.extend((-2.0f64).to_le_bytes());
        e.extend([1, 0, 0, 0, 2, 0, 0, 0, b'a', 0]);
        e.extend([0, 0, 2, 0, 0, 0, 9, 8]);
        assert_eq!(bytes, e);
    }

    #[test]
    fn begin_starts_over() {
        let mut w = CdrWriter::new();
        w.begin().f64(1.0);
        w.begin().u8(3);
        assert_eq!(w.bytes(), &[0, 1, 0, 0, 3]);
    }
}
