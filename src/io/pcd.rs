//! PCD 0.7 (Point Cloud Library): `ascii`, `binary` and `binary_compressed`
//! (LZF, each field stored for all points before the next), with x, y, z
//! among any other fields in any order. Every size in the header is checked
//! against the file before anything is allocated.
use super::{lzf, read_file};
use crate::cloud::Cloud;
use crate::error::{Error, Result};
use std::path::Path;

/// Beyond this, a header is refused rather than trusted.
const MAX_POINTS: usize = crate::cloud::MAX_PIXELS;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
/// A PCD file's DATA encoding.
pub enum Encoding {
    /// Text, one point a line.
    Ascii,
    /// Raw little-endian records.
    Binary,
    /// LZF-compressed fields (PCL's `binary_compressed`).
    BinaryCompressed,
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    size: usize,
    kind: u8,
    count: usize,
}

#[derive(Debug)]
struct Header {
    fields: Vec<Field>,
    width: usize,
    height: usize,
    encoding: Encoding,
    /// Bytes of the header, up to and including the DATA line.
    len: usize,
}

/// Reads x, y, z of a PCD file in any encoding and field layout.
pub fn read(path: &Path) -> Result<Cloud> {
    read_with_fields(path).map(|(cloud, _)| cloud)
}

/// [`read`], with the names of the file's fields (a `ring` says LiDAR).
pub fn read_with_fields(path: &Path) -> Result<(Cloud, Vec<String>)> {
    parse_with_fields(&read_file(path)?).map_err(|e| match e {
        Error::Format { what, message } => Error::format(format!("{}: {what}", path.display()), message),
        e => e,
    })
}

/// Parses a whole PCD file held in memory.
pub fn parse(bytes: &[u8]) -> Result<Cloud> {
    parse_with_fields(bytes).map(|(cloud, _)| cloud)
}

fn parse_with_fields(bytes: &[u8]) -> Result<(Cloud, Vec<String>)> {
    let header = parse_header(bytes)?;
    let fields: Vec<String> = header.fields.iter().map(|f| f.name.clone()).collect();
    let n = header.width * header.height;
    let body = &bytes[header.len..];
    let xyz = ["x", "y", "z"].map(|name| header.fields.iter().position(|f| f.name == name));
    let [Some(ix), Some(iy), Some(iz)] = xyz else {
        return Err(bad(format!("FIELDS must include x, y and z (found: {})", names(&header.fields))));
    };
    for &i in &[ix, iy, iz] {
        let f = &header.fields[i];
        if f.kind != b'F' || !(f.size == 4 || f.size == 8) {
            return Err(bad(format!(
                "field {} must be a float (TYPE F, SIZE 4 or 8), found TYPE {} SIZE {}",
                f.name, f.kind as char, f.size
            )));
        }
    }
    let [x, y, z] = match header.encoding {
        Encoding::Ascii => read_ascii(&header, body, n, [ix, iy, iz])?,
        Encoding::Binary => read_binary(&header, body, n, [ix, iy, iz])?,
        Encoding::BinaryCompressed => read_compressed(&header, body, n, [ix, iy, iz])?,
    };
    if n == 0 {
        return Ok((Cloud::empty(), fields));
    }
    let cloud = Cloud::new(header.width as u32, header.height as u32, x, y, z)?;
    Ok((if header.height == 1 { cloud.into_unorganized() } else { cloud }, fields))
}

fn bad(message: impl Into<String>) -> Error {
    Error::format("PCD", message)
}

fn names(fields: &[Field]) -> String {
    fields.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(" ")
}

fn parse_header(bytes: &[u8]) -> Result<Header> {
    let (mut names, mut sizes, mut kinds, mut counts) = (None, None, None, None);
    let (mut width, mut height, mut points) = (None, None, None);
    let mut pos = 0;
    loop {
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map(|e| pos + e + 1);
        let Some(end) = end else {
            return Err(bad("header ends before its DATA line"));
        };
        let line = std::str::from_utf8(&bytes[pos..end]).map_err(|_| bad("header is not text"))?;
        pos = end;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut words = line.split_whitespace();
        let key = words.next().unwrap_or_default().to_ascii_uppercase();
        let rest: Vec<&str> = words.collect();
        let number = |what: &str| -> Result<usize> {
            match rest.as_slice() {
                [v] => v.parse().map_err(|_| bad(format!("{what} {v:?} is not a count"))),
                _ => Err(bad(format!("{what} needs one value, found {:?}", rest.join(" ")))),
            }
        };
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" => names = Some(rest.iter().map(|s| s.to_string()).collect::<Vec<_>>()),
            "SIZE" => sizes = Some(list(&rest, "SIZE")?),
            "TYPE" => {
                kinds = Some(
                    rest.iter()
                        .map(|t| match t.as_bytes() {
                            [k @ (b'F' | b'I' | b'U')] => Ok(*k),
                            _ => Err(bad(format!("TYPE {t:?} is not F, I or U"))),
                        })
                        .collect::<Result<Vec<_>>>()?,
                )
            }
            "COUNT" => counts = Some(list(&rest, "COUNT")?),
            "WIDTH" => width = Some(number("WIDTH")?),
            "HEIGHT" => height = Some(number("HEIGHT")?),
            "POINTS" => points = Some(number("POINTS")?),
            "DATA" => {
                let encoding = match rest.as_slice() {
                    ["ascii"] => Encoding::Ascii,
                    ["binary"] => Encoding::Binary,
                    ["binary_compressed"] => Encoding::BinaryCompressed,
                    _ => {
                        return Err(bad(format!("DATA {:?} is not ascii, binary or binary_compressed", rest.join(" "))))
                    }
                };
                let names = names.ok_or_else(|| bad("no FIELDS line"))?;
                let sizes = sizes.ok_or_else(|| bad("no SIZE line"))?;
                let kinds = kinds.ok_or_else(|| bad("no TYPE line"))?;
                let counts = counts.unwrap_or_else(|| vec![1; names.len()]);
                if sizes.len() != names.len() || kinds.len() != names.len() || counts.len() != names.len() {
                    return Err(bad(format!(
                        "{} FIELDS but {} SIZE, {} TYPE and {} COUNT values",
                        names.len(),
                        sizes.len(),
                        kinds.len(),
                        counts.len()
                    )));
                }
                let mut fields = Vec::new();
                for (((name, size), kind), count) in names.into_iter().zip(sizes).zip(kinds).zip(counts) {
                    if ![1, 2, 4, 8].contains(&size) || count == 0 || count > 1 << 16 {
                        return Err(bad(format!("field {name}: SIZE {size} COUNT {count} is not supported")));
                    }
                    fields.push(Field { name, size, kind, count });
                }
                let width = width.ok_or_else(|| bad("no WIDTH line"))?;
                let height = height.ok_or_else(|| bad("no HEIGHT line"))?;
                // WIDTH 0 HEIGHT 1: an empty, unorganized cloud (no obstacles).
                let empty = width == 0 && height <= 1;
                let n = width.checked_mul(height).filter(|&n| (n > 0 || empty) && n <= MAX_POINTS);
                let Some(n) = n else {
                    return Err(bad(format!(
                        "WIDTH {width} × HEIGHT {height} is empty or larger than {MAX_POINTS} points"
                    )));
                };
                if let Some(p) = points.filter(|&p| p != n) {
                    return Err(bad(format!("POINTS {p} differs from WIDTH × HEIGHT = {n}")));
                }
                return Ok(Header { fields, width, height, encoding, len: pos });
            }
            other => return Err(bad(format!("unknown header line {other:?}"))),
        }
    }
}

fn list(values: &[&str], what: &str) -> Result<Vec<usize>> {
    values.iter().map(|v| v.parse().map_err(|_| bad(format!("{what} value {v:?} is not a count")))).collect()
}

fn point_step(fields: &[Field]) -> usize {
    fields.iter().map(|f| f.size * f.count).sum()
}

fn float_at(bytes: &[u8], size: usize) -> f32 {
    match size {
        4 => f32::from_le_bytes(bytes[..4].try_into().unwrap()),
        _ => f64::from_le_bytes(bytes[..8].try_into().unwrap()) as f32,
    }
}

type Xyz = [Vec<f32>; 3];

fn read_ascii(h: &Header, body: &[u8], n: usize, idx: [usize; 3]) -> Result<Xyz> {
    let text = std::str::from_utf8(body).map_err(|_| bad("ascii data is not text"))?;
    // The column of each field's first value.
    let starts: Vec<usize> = h
        .fields
        .iter()
        .scan(0, |s, f| {
            let c = *s;
            *s += f.count;
            Some(c)
        })
        .collect();
    let columns: usize = h.fields.iter().map(|f| f.count).sum();
    let mut xyz: Xyz = Default::default();
    for v in xyz.iter_mut() {
        v.reserve(n.min(body.len() / 2 + 1));
    }
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let check_rest = |rest: &mut dyn Iterator<Item = &str>| match rest.next() {
        Some(_) => Err(bad(format!("ascii data has more than the {n} points the header announces"))),
        None => Ok(()),
    };
    for i in 0..n {
        let line = lines.next().ok_or_else(|| bad(format!("ascii data has {i} points, the header announces {n}")))?;
        let values: Vec<&str> = line.split_whitespace().collect();
        if values.len() != columns {
            return Err(bad(format!("ascii point {i} has {} values, expected {columns}", values.len())));
        }
        for (axis, &f) in idx.iter().enumerate() {
            let s = values[starts[f]];
            let v: f32 = s.parse().map_err(|_| bad(format!("ascii point {i}: {s:?} is not a number")))?;
            xyz[axis].push(v);
        }
    }
    check_rest(&mut lines)?;
    Ok(xyz)
}

fn offsets(h: &Header) -> Vec<usize> {
    h.fields
        .iter()
        .scan(0, |s, f| {
            let o = *s;
            *s += f.size * f.count;
            Some(o)
        })
        .collect()
}

fn read_binary(h: &Header, body: &[u8], n: usize, idx: [usize; 3]) -> Result<Xyz> {
    let step = point_step(&h.fields);
    let need = n.checked_mul(step).ok_or_else(|| bad("data size overflows"))?;
    if body.len() != need {
        return Err(bad(format!(
            "binary data has {} bytes, {n} points of {step} bytes are {need}{}",
            body.len(),
            if body.len() > need { ": data after the last point" } else { "" }
        )));
    }
    let off = offsets(h);
    Ok(idx.map(|f| {
        let size = h.fields[f].size;
        (0..n).map(|i| float_at(&body[i * step + off[f]..], size)).collect()
    }))
}

fn read_compressed(h: &Header, body: &[u8], n: usize, idx: [usize; 3]) -> Result<Xyz> {
    let word = |at: usize| -> Result<usize> {
        let b = body.get(at..at + 4).ok_or_else(|| bad("binary_compressed data ends inside its size words"))?;
        Ok(u32::from_le_bytes(b.try_into().unwrap()) as usize)
    };
    let (packed, unpacked) = (word(0)?, word(4)?);
    let need = n.checked_mul(point_step(&h.fields)).ok_or_else(|| bad("data size overflows"))?;
    if unpacked != need {
        return Err(bad(format!("binary_compressed announces {unpacked} bytes, {n} points need {need}")));
    }
    let data = body.get(8..8 + packed).ok_or_else(|| {
        bad(format!(
            "binary_compressed announces {packed} compressed bytes, the file has {}",
            body.len().saturating_sub(8)
        ))
    })?;
    // Bytes after the compressed block are not points: PCL's writer leaves
    // such padding (the shared milk_cartoon.pcd has 3901 bytes of it), so
    // they are ignored here, unlike data after the last point of ascii and
    // binary files.
    let raw = lzf::decompress(data, unpacked)?;
    // Field f's block starts after all points of the fields before it.
    let starts: Vec<usize> = offsets(h).into_iter().map(|o| o * n).collect();
    Ok(idx.map(|f| {
        let stride = h.fields[f].size * h.fields[f].count;
        (0..n).map(|i| float_at(&raw[starts[f] + i * stride..], h.fields[f].size)).collect()
    }))
}

/// Writes x, y, z as a PCD 0.7 file (`HEIGHT 1` when `height` is 1).
pub fn write(path: &Path, width: u32, height: u32, xyz: [&[f32]; 3], encoding: Encoding) -> Result<()> {
    write_viewpoint(path, width, height, xyz, encoding, &IDENTITY_VIEWPOINT)
}

/// `VIEWPOINT tx ty tz qw qx qy qz` of points in the sensor's own frame.
pub const IDENTITY_VIEWPOINT: [f64; 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

/// [`write`] with the sensor's pose in the points' frame (the rotation of
/// level-frame points, say) recorded as the PCD `VIEWPOINT`.
pub fn write_viewpoint(
    path: &Path,
    width: u32,
    height: u32,
    xyz: [&[f32]; 3],
    encoding: Encoding,
    viewpoint: &[f64; 7],
) -> Result<()> {
    super::atomic::write(path, &to_bytes_viewpoint(width, height, xyz, encoding, viewpoint))
}

/// A PCD file of the given points, with PCL's default viewpoint.
pub fn to_bytes(width: u32, height: u32, xyz: [&[f32]; 3], encoding: Encoding) -> Vec<u8> {
    to_bytes_viewpoint(width, height, xyz, encoding, &IDENTITY_VIEWPOINT)
}

/// A PCD file of the given points, with a VIEWPOINT line.
pub fn to_bytes_viewpoint(
    width: u32,
    height: u32,
    xyz: [&[f32]; 3],
    encoding: Encoding,
    viewpoint: &[f64; 7],
) -> Vec<u8> {
    let n = xyz[0].len();
    let data = match encoding {
        Encoding::Ascii => "ascii",
        Encoding::Binary => "binary",
        Encoding::BinaryCompressed => "binary_compressed",
    };
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n\
         WIDTH {width}\nHEIGHT {height}\nVIEWPOINT {}\nPOINTS {n}\nDATA {data}\n",
        viewpoint.map(|v| v.to_string()).join(" ")
    )
    .into_bytes();
    match encoding {
        Encoding::Ascii => {
            for ((x, y), z) in xyz[0].iter().zip(xyz[1]).zip(xyz[2]) {
                out.extend(format!("{x} {y} {z}\n").bytes());
            }
        }
        Encoding::Binary => {
            for i in 0..n {
                for a in xyz {
                    out.extend(a[i].to_le_bytes());
                }
            }
        }
        Encoding::BinaryCompressed => {
            let raw: Vec<u8> = xyz.iter().flat_map(|a| a.iter().flat_map(|v| v.to_le_bytes())).collect();
            let packed = lzf::store(&raw);
            out.extend((packed.len() as u32).to_le_bytes());
            out.extend((raw.len() as u32).to_le_bytes());
            out.extend(packed);
        }
    }
    out
}
