//! Structure-aware mutation of URDF text: the document is scanned into
//! tags and attributes (no XML crate: a damaged document must still be
//! scannable), then 1 to 4 of these are applied: a number of an attribute
//! (`xyz`, `mass`, `effort`, `ixx`, ...) set to an extreme or a non-number,
//! a name attribute (`link`, `parent`, `joint`) pointed at another name of
//! the document, a joint `type` changed, an attribute dropped, an element
//! dropped, duplicated or replaced by another element of the same tag, an
//! element nested deeply; and, with probability 0.15, byte damage.

use crate::bytes;
use crate::rng::Rng;

/// Attribute values at the edges of what a URDF number could be.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "1e300",
    "-1e300",
    "1e400",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "",
    "abc",
    "1 2",
    "1 2 3 4",
    "0 0 0 0 0 0 0",
    "123456789012345678901234567890",
    "0x10",
    "1e16",
];

/// Joint types: URDF's, and some that are not.
const JOINT_TYPES: &[&str] = &[
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
    "",
    "REVOLUTE",
];

#[derive(Clone, Copy, PartialEq, Eq)]
enum TagKind {
    Open,
    Close,
    Empty,
}

#[derive(Clone, Copy)]
struct Tag {
    start: usize,
    end: usize,
    kind: TagKind,
}

struct Attr {
    /// The whole ` name="value"`, from the space before the name.
    start: usize,
    name: std::ops::Range<usize>,
    value: std::ops::Range<usize>,
}

fn tags(doc: &[u8]) -> Vec<Tag> {
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(off) = doc[i..].iter().position(|&b| b == b'<') {
        let start = i + off;
        if doc[start..].starts_with(b"<!--") {
            match find(&doc[start..], b"-->") {
                Some(e) => i = start + e + 3,
                None => break,
            }
            continue;
        }
        let Some(len) = doc[start..].iter().position(|&b| b == b'>') else {
            break;
        };
        let end = start + len + 1;
        let body = &doc[start..end];
        if !body.starts_with(b"<?") && !body.starts_with(b"<!") {
            let kind = if body.starts_with(b"</") {
                TagKind::Close
            } else if body.ends_with(b"/>") {
                TagKind::Empty
            } else {
                TagKind::Open
            };
            out.push(Tag { start, end, kind });
        }
        i = end;
    }
    out
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn tag_name(doc: &[u8], t: Tag) -> &[u8] {
    let s = &doc[t.start + 1..t.end];
    let s = s.strip_prefix(b"/").unwrap_or(s);
    let n = s
        .iter()
        .position(|b| b.is_ascii_whitespace() || *b == b'>' || *b == b'/')
        .unwrap_or(s.len());
    &s[..n]
}

fn attrs(doc: &[u8], tags: &[Tag]) -> Vec<Attr> {
    let mut out = Vec::new();
    for t in tags.iter().filter(|t| t.kind != TagKind::Close) {
        let mut i = t.start;
        while let Some(eq) = doc[i..t.end].iter().position(|&b| b == b'=') {
            let eq = i + eq;
            if doc.get(eq + 1) != Some(&b'"') {
                i = eq + 1;
                continue;
            }
            let mut ns = eq;
            while ns > t.start && !doc[ns - 1].is_ascii_whitespace() {
                ns -= 1;
            }
            let vs = eq + 2;
            let Some(ve) = doc[vs..t.end].iter().position(|&b| b == b'"') else {
                break;
            };
            let ve = vs + ve;
            out.push(Attr {
                start: ns.saturating_sub(1).max(t.start),
                name: ns..eq,
                value: vs..ve,
            });
            i = ve + 1;
        }
    }
    out
}

/// The byte range of the element opened by `tags[k]` (the tag alone when
/// it is empty, or when the document is too damaged to find its end).
fn element(tags: &[Tag], k: usize) -> std::ops::Range<usize> {
    let t = tags[k];
    if t.kind != TagKind::Open {
        return t.start..t.end;
    }
    let mut depth = 0i64;
    for u in &tags[k..] {
        match u.kind {
            TagKind::Open => depth += 1,
            TagKind::Close => depth -= 1,
            TagKind::Empty => {}
        }
        if depth == 0 {
            return t.start..u.end;
        }
    }
    t.start..t.end
}

/// A mutant of the URDF `seed`.
pub(crate) fn mutate(rng: &mut Rng, seed: &str) -> Vec<u8> {
    let mut doc = seed.as_bytes().to_vec();
    for _ in 0..1 + rng.below(4) {
        once(rng, &mut doc);
    }
    if rng.chance(0.15) {
        bytes::damage(rng, &mut doc, seed.as_bytes());
    }
    doc
}

fn once(rng: &mut Rng, doc: &mut Vec<u8>) {
    let tags = tags(doc);
    let opening: Vec<usize> = (0..tags.len())
        .filter(|&k| tags[k].kind != TagKind::Close)
        .collect();
    let attrs = attrs(doc, &tags);
    if opening.is_empty() || attrs.is_empty() {
        doc.extend_from_slice(b"<robot name=\"x\"/>");
        return;
    }
    match rng.below(8) {
        0 | 1 => {
            // A number, or one component of a vector, of a numeric attribute.
            let numeric: Vec<&Attr> = attrs
                .iter()
                .filter(|a| {
                    let v = &doc[a.value.clone()];
                    !v.is_empty()
                        && std::str::from_utf8(v)
                            .is_ok_and(|s| s.split_whitespace().all(|x| x.parse::<f64>().is_ok()))
                })
                .collect();
            let Some(a) = (!numeric.is_empty()).then(|| *rng.pick(&numeric)) else {
                return;
            };
            let old = String::from_utf8_lossy(&doc[a.value.clone()]).to_string();
            let mut parts: Vec<String> = old.split_whitespace().map(str::to_string).collect();
            let new = if rng.chance(0.7) && !parts.is_empty() {
                let i = rng.below(parts.len());
                parts[i] = rng.pick(NUMBERS).to_string();
                parts.join(" ")
            } else {
                rng.pick(NUMBERS).to_string()
            };
            doc.splice(a.value.clone(), new.into_bytes());
        }
        2 => {
            // A name pointed at another value of an attribute of the same name.
            let a = rng.pick(&attrs);
            let name = doc[a.name.clone()].to_vec();
            let same: Vec<&Attr> = attrs
                .iter()
                .filter(|b| doc[b.name.clone()] == name[..])
                .collect();
            let new = match rng.below(4) {
                0 => Vec::new(),
                1 => [&doc[a.value.clone()], b"_x"].concat(),
                _ => doc[rng.pick(&same).value.clone()].to_vec(),
            };
            doc.splice(a.value.clone(), new);
        }
        3 => {
            let types: Vec<&Attr> = attrs
                .iter()
                .filter(|a| &doc[a.name.clone()] == b"type")
                .collect();
            if let Some(a) = (!types.is_empty()).then(|| *rng.pick(&types)) {
                let t = rng.pick(JOINT_TYPES).as_bytes().to_vec();
                doc.splice(a.value.clone(), t);
            }
        }
        4 => {
            let a = rng.pick(&attrs);
            doc.drain(a.start..a.value.end + 1);
        }
        5 => {
            let r = element(&tags, *rng.pick(&opening));
            doc.drain(r);
        }
        6 => {
            let r = element(&tags, *rng.pick(&opening));
            let copy = doc[r.clone()].to_vec();
            doc.splice(r.end..r.end, copy);
        }
        _ => {
            let k = *rng.pick(&opening);
            let name = tag_name(doc, tags[k]).to_vec();
            if rng.chance(0.2) {
                let r = element(&tags, k);
                let depth = 100 + rng.below(3000);
                let inner = doc[r.clone()].to_vec();
                let wrapped = [b"<link>".repeat(depth), inner, b"</link>".repeat(depth)].concat();
                doc.splice(r, wrapped);
                return;
            }
            let same: Vec<usize> = opening
                .iter()
                .copied()
                .filter(|&j| tag_name(doc, tags[j]) == &name[..])
                .collect();
            let donor = element(&tags, *rng.pick(&same));
            let copy = doc[donor].to_vec();
            doc.splice(element(&tags, k), copy);
        }
    }
}
