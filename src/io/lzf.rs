//! LZF, the block compression of PCD `binary_compressed`. The decoder
//! checks every length and back-reference against its buffers, so garbage
//! input gives an error, never a panic or an overrun.
use crate::error::{Error, Result};

/// The most bytes one input byte can become: a three-byte back-reference
/// copies at most 264 bytes.
pub const MAX_RATIO: usize = 88;

/// Decompresses `input` into exactly `expected` bytes. A claim beyond what
/// `input` can hold ([`MAX_RATIO`]) is refused before anything is
/// allocated, and the allocation itself fails with an error, not an abort.
pub fn decompress(input: &[u8], expected: usize) -> Result<Vec<u8>> {
    let bad = |m: String| Error::format("LZF", m);
    if expected > input.len().saturating_mul(MAX_RATIO) {
        return Err(bad(format!(
            "{expected} bytes announced from {} compressed bytes: more than LZF's {MAX_RATIO}:1",
            input.len()
        )));
    }
    let mut out = Vec::new();
    out.try_reserve_exact(expected).map_err(|_| bad(format!("cannot allocate {expected} bytes: out of memory")))?;
    let mut i = 0;
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            let run = ctrl + 1;
            let lit = input
                .get(i..i + run)
                .ok_or_else(|| bad(format!("literal run of {run} bytes past the end of the input")))?;
            if out.len() + run > expected {
                return Err(bad(format!("output exceeds the {expected} bytes the header announces")));
            }
            out.extend_from_slice(lit);
            i += run;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(i).ok_or_else(|| bad("truncated back-reference".into()))? as usize;
                i += 1;
            }
            let low = *input.get(i).ok_or_else(|| bad("truncated back-reference".into()))? as usize;
            i += 1;
            let offset = ((ctrl & 0x1f) << 8) + low + 1;
            let len = len + 2;
            if offset > out.len() {
                return Err(bad(format!("back-reference {offset} bytes behind position {}", out.len())));
            }
            if out.len() + len > expected {
                return Err(bad(format!("output exceeds the {expected} bytes the header announces")));
            }
            let from = out.len() - offset;
            for k in 0..len {
                out.push(out[from + k]); // overlapping copies repeat bytes, as LZF intends
            }
        }
    }
    if out.len() != expected {
        return Err(bad(format!("decompressed to {} bytes, the header announces {expected}", out.len())));
    }
    Ok(out)
}

/// A valid LZF stream of literal runs only: no compression, but readable by
/// every LZF decoder (PCL's included). Used for writing `binary_compressed`.
pub fn store(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() + input.len() / 32 + 1);
    for chunk in input.chunks(32) {
        out.push((chunk.len() - 1) as u8);
        out.extend_from_slice(chunk);
    }
    out
}
