//! Byte-level damage, mixed into the structural mutants: truncation, bit
//! flips, inserted tokens, deleted and repeated ranges, a chunk of another
//! seed.

use crate::rng::Rng;

/// Bytes that end, open or escape something in JSON and XML.
const TOKENS: &[&[u8]] = &[
    b",", b"]", b"}", b"[", b"{", b"\"", b"\\", b":", b"<", b">", b"/>", b"</", b"&", b"&#0;",
    b"\xff", b"\xc3", b"\0", b"\n", b"-", b"e", b".", b"9",
];

/// 1 to 3 byte-level changes to `out`; `donor` gives chunks to paste in.
pub(crate) fn damage(rng: &mut Rng, out: &mut Vec<u8>, donor: &[u8]) {
    for _ in 0..1 + rng.below(3) {
        let n = out.len();
        match rng.below(6) {
            0 => out.truncate(rng.below(n + 1)),
            1 if n > 0 => {
                let i = rng.below(n);
                out[i] ^= 1 << rng.below(8);
            }
            2 => {
                let i = rng.below(n + 1);
                let t = rng.pick(TOKENS);
                out.splice(i..i, t.iter().copied());
            }
            3 if n > 0 => {
                let a = rng.below(n);
                let b = (a + 1 + rng.below(16)).min(n);
                out.drain(a..b);
            }
            4 if n > 0 => {
                let a = rng.below(n);
                let b = (a + 1 + rng.below(64)).min(n);
                let chunk = out[a..b].to_vec();
                out.splice(b..b, chunk);
            }
            _ if !donor.is_empty() => {
                let a = rng.below(donor.len());
                let b = (a + 1 + rng.below(64)).min(donor.len());
                let i = rng.below(n + 1);
                out.splice(i..i, donor[a..b].iter().copied());
            }
            _ => {}
        }
    }
}
