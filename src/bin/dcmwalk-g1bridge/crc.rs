//! Unitree's message CRC: CRC-32, polynomial 0x04C11DB7, initial 0xFFFFFFFF, no final XOR, MSB
//! first, over the message's C layout read as little-endian 32-bit words, without the final
//! `crc` word (`msg.rs`). Table driven (one byte of the word, from its most significant, per
//! step); `crc32_words_bitwise` is the definition, kept for the tests.

/// The generator polynomial (MSB-first form).
pub const POLY: u32 = 0x04C1_1DB7;

const fn table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u32) << 24;
        let mut k = 0;
        while k < 8 {
            c = if c & 0x8000_0000 != 0 {
                (c << 1) ^ POLY
            } else {
                c << 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

static TABLE: [u32; 256] = table();

/// The CRC of `bytes` read as little-endian 32-bit words (a trailing partial word is ignored:
/// the messages are whole words).
pub fn crc32_le_words(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for w in bytes.chunks_exact(4) {
        // The word's bits MSB first = its big-endian bytes in order.
        for &b in [w[3], w[2], w[1], w[0]].iter() {
            crc = (crc << 8) ^ TABLE[((crc >> 24) as u8 ^ b) as usize];
        }
    }
    crc
}

/// The definition, one bit at a time (Unitree's SDK formulation: shift, then add the data bit).
#[cfg(test)]
pub fn crc32_words_bitwise(words: &[u32]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &data in words {
        for bit in (0..32).rev() {
            crc = if crc & 0x8000_0000 != 0 {
                (crc << 1) ^ POLY
            } else {
                crc << 1
            };
            if data >> bit & 1 != 0 {
                crc ^= POLY;
            }
        }
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_equals_the_bitwise_definition() {
        let bytes: Vec<u8> = (0..1000u32).map(|i| (i * 37 + 11) as u8).collect();
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(crc32_le_words(&bytes), crc32_words_bitwise(&words));
    }

    #[test]
    fn mpeg2_check_value() {
        // CRC-32/MPEG-2 of the bytes "12345678" (an independent bytewise computation gives
        // 0x49E3C2FB): the words are those bytes read big-endian.
        let w = [u32::from_be_bytes(*b"1234"), u32::from_be_bytes(*b"5678")];
        let le: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(crc32_le_words(&le), 0x49E3_C2FB);
        assert_eq!(crc32_words_bitwise(&w), 0x49E3_C2FB);
    }
}
