//! Reading msm's npz export: the arrays' headers first (the counts against
//! the limits), then the data.

use std::io::Read;
use std::path::Path;

use super::read::check_counts;
use super::*;
use crate::error::{Error, Result};
use crate::geometry::Vec3;

/// One `.npy` array of an npz: its dtype (`<f8`, `<u4`, ...), read once,
/// and shape.
struct Npy {
    descr: String,
    dtype: Dtype,
    shape: Vec<u64>,
}

/// The dtypes msm reads, little-endian.
#[derive(Clone, Copy)]
enum Dtype {
    F8,
    F4,
    U4,
    I4,
    U8,
    I8,
}

type Zip = zip::ZipArchive<std::io::BufReader<std::fs::File>>;

/// The array `name` (None when it is not there and not `required`): its
/// header, `check`ed, then its values handed to `each` one by one (the
/// value's bytes) as they are inflated, so that nothing the size of the
/// array is held besides what `each` keeps. At most `max_bytes` of data.
fn entry(
    zip: &mut Zip,
    name: &str,
    required: bool,
    max_bytes: u64,
    bad: &dyn Fn(String) -> Error,
    check: &dyn Fn(&Npy) -> Result<()>,
    each: &mut dyn FnMut(&Npy, &[u8]) -> Result<()>,
) -> Result<Option<Npy>> {
    let mut e = match zip.by_name(&format!("{name}.npy")) {
        Ok(e) => e,
        Err(_) if !required => return Ok(None),
        Err(_) => return Err(bad(format!("the npz has no `{name}` array"))),
    };
    let (descr, shape, fortran) = npy_header(&mut e, name, bad)?;
    if fortran && shape.len() > 1 {
        return Err(bad(format!(
            "`{name}` is in Fortran order: save it C-ordered"
        )));
    }
    let (width, dtype) = match descr.as_str() {
        "<f8" => (8, Dtype::F8),
        "<u8" => (8, Dtype::U8),
        "<i8" => (8, Dtype::I8),
        "<u4" => (4, Dtype::U4),
        "<i4" => (4, Dtype::I4),
        "<f4" => (4, Dtype::F4),
        other => {
            return Err(bad(format!(
                "`{name}` has dtype {other:?}: msm reads <f8, <f4, <u4, <i4, <u8, <i8"
            )))
        }
    };
    let count = shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d));
    let bytes = count
        .and_then(|c| c.checked_mul(width))
        .filter(|&b| b <= max_bytes)
        .ok_or_else(|| bad(format!("`{name}` of shape {shape:?} is too large")))?;
    let a = Npy {
        descr,
        dtype,
        shape,
    };
    check(&a)?;
    // blocks of whole values (64 KiB holds whole 4- and 8-byte values)
    let mut buf = vec![0u8; 1 << 16];
    let mut left = bytes;
    while left > 0 {
        let k = (buf.len() as u64).min(left) as usize;
        e.read_exact(&mut buf[..k]).map_err(|err| {
            if err.kind() == std::io::ErrorKind::UnexpectedEof {
                bad(format!("`{name}` ends before its {bytes} bytes"))
            } else {
                bad(format!("`{name}`: {err}"))
            }
        })?;
        for c in buf[..k].chunks_exact(width as usize) {
            each(&a, c)?;
        }
        left -= k as u64;
    }
    Ok(Some(a))
}

/// The header of an `.npy` entry: (descr, shape, header bytes).
fn npy_header(
    r: &mut impl Read,
    name: &str,
    bad: &dyn Fn(String) -> Error,
) -> Result<(String, Vec<u64>, bool)> {
    let mut magic = [0u8; 8];
    r.read_exact(&mut magic)
        .map_err(|e| bad(format!("`{name}` is not an .npy array: {e}")))?;
    if &magic[..6] != b"\x93NUMPY" {
        return Err(bad(format!("`{name}` is not an .npy array")));
    }
    let len = if magic[6] == 1 {
        let mut l = [0u8; 2];
        r.read_exact(&mut l)
            .map_err(|e| bad(format!("`{name}`: {e}")))?;
        u16::from_le_bytes(l) as usize
    } else {
        let mut l = [0u8; 4];
        r.read_exact(&mut l)
            .map_err(|e| bad(format!("`{name}`: {e}")))?;
        u32::from_le_bytes(l) as usize
    };
    if len > 1 << 16 {
        return Err(bad(format!("`{name}`: an .npy header of {len} bytes")));
    }
    let mut h = vec![0u8; len];
    r.read_exact(&mut h)
        .map_err(|e| bad(format!("`{name}`: {e}")))?;
    let h = String::from_utf8_lossy(&h).to_string();
    let field = |key: &str| -> Option<String> {
        let at = h.find(&format!("'{key}'"))? + key.len() + 2;
        let rest = h[at..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest.to_string())
    };
    let descr = field("descr")
        .and_then(|r| {
            r.strip_prefix('\'')
                .and_then(|r| r.split('\'').next())
                .map(str::to_string)
        })
        .ok_or_else(|| bad(format!("`{name}`: the .npy header has no descr")))?;
    let fortran = field("fortran_order").is_some_and(|r| r.starts_with("True"));
    let shape = field("shape")
        .and_then(|r| {
            let inner = r.strip_prefix('(')?.split(')').next()?.to_string();
            inner
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(|s| s.parse::<u64>().ok())
                .collect::<Option<Vec<u64>>>()
        })
        .ok_or_else(|| bad(format!("`{name}`: the .npy header has no shape")))?;
    Ok((descr, shape, fortran))
}

/// msm's `.npz` artifact (`api/artifacts.md`): `positions` (n, d),
/// `springs` (m, 2), `spring_constants`, `rest_lengths`, optional `masses`,
/// `angles` (p, 3: vertex, a, b), `angle_constants`, `rest_angles`. The
/// counts in the headers meet the limits before any array is read.
pub fn read_npz(path: &Path, field: &str, max_nodes: u64, max_springs: u64) -> Result<GivenData> {
    let bad = |m: String| Error::invalid(field, m);
    let file = std::fs::File::open(path).map_err(|e| {
        bad(format!(
            "cannot open the network file {}: {e}",
            path.display()
        ))
    })?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file))
        .map_err(|e| bad(format!("the network file is not a readable npz (zip): {e}")))?;
    // the headers first: counts against the limits before the data
    let mut shapes = std::collections::HashMap::new();
    for name in ["positions", "springs"] {
        let mut e = zip
            .by_name(&format!("{name}.npy"))
            .map_err(|_| bad(format!("the npz has no `{name}` array")))?;
        let (_, shape, _) = npy_header(&mut e, name, &bad)?;
        shapes.insert(name, shape);
    }
    let n = shapes["positions"].first().copied().unwrap_or(0);
    let m = shapes["springs"].first().copied().unwrap_or(0);
    check_counts(field, n, m, max_nodes, max_springs)?;
    let max_bytes = max_springs
        .max(max_nodes)
        .saturating_add(1)
        .saturating_mul(16 * 8);
    let float = |a: &Npy, c: &[u8]| -> f64 {
        match a.dtype {
            Dtype::F8 => f64::from_le_bytes(c.try_into().expect("8 bytes")),
            Dtype::F4 => f32::from_le_bytes(c.try_into().expect("4 bytes")) as f64,
            Dtype::U4 => u32::from_le_bytes(c.try_into().expect("4 bytes")) as f64,
            Dtype::I4 => i32::from_le_bytes(c.try_into().expect("4 bytes")) as f64,
            Dtype::U8 => u64::from_le_bytes(c.try_into().expect("8 bytes")) as f64,
            Dtype::I8 => i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64,
        }
    };
    // a node id: the value at flat index `x` of array `name`
    let id = |a: &Npy, c: &[u8], name: &str, x: u64| -> Result<u64> {
        let v: i128 = match a.dtype {
            Dtype::U4 => u32::from_le_bytes(c.try_into().expect("4 bytes")) as i128,
            Dtype::I4 => i32::from_le_bytes(c.try_into().expect("4 bytes")) as i128,
            Dtype::U8 => u64::from_le_bytes(c.try_into().expect("8 bytes")) as i128,
            Dtype::I8 => i64::from_le_bytes(c.try_into().expect("8 bytes")) as i128,
            Dtype::F8 | Dtype::F4 => {
                return Err(bad(format!(
                    "`{name}` has dtype {}: node ids are integers",
                    a.descr
                )))
            }
        };
        u64::try_from(v).map_err(|_| {
            bad(format!(
                "`{name}` holds a negative node id at flat index {x}"
            ))
        })
    };
    let mut pos: Vec<Vec3> = Vec::new();
    let (mut p, mut k) = ([0.0; 3], 0usize);
    let positions = entry(
        &mut zip,
        "positions",
        true,
        max_bytes,
        &bad,
        &|a| {
            let d = a.shape.get(1).copied().unwrap_or(0) as usize;
            if a.shape.len() != 2 || !(d == 2 || d == 3) {
                return Err(bad(format!(
                    "`positions` has shape {:?}: (nodes, 2 or 3)",
                    a.shape
                )));
            }
            Ok(())
        },
        &mut |a, c| {
            if pos.capacity() == 0 {
                pos.reserve_exact(a.shape[0] as usize);
            }
            p[k] = float(a, c);
            k += 1;
            if k as u64 == a.shape[1] {
                pos.push(p);
                (p, k) = ([0.0; 3], 0);
            }
            Ok(())
        },
    )?
    .expect("required");
    let d = positions.shape[1] as usize;
    let mut springs: Vec<[u64; 2]> = Vec::new();
    let (mut ends, mut x) = ([0u64; 2], 0u64);
    entry(
        &mut zip,
        "springs",
        true,
        max_bytes,
        &bad,
        &|a| {
            if a.shape.len() != 2 || a.shape[1] != 2 {
                return Err(bad(format!(
                    "`springs` has shape {:?}: (springs, 2)",
                    a.shape
                )));
            }
            Ok(())
        },
        &mut |a, c| {
            if springs.capacity() == 0 {
                springs.reserve_exact(a.shape[0] as usize);
            }
            ends[(x % 2) as usize] = id(a, c, "springs", x)?;
            x += 1;
            if x % 2 == 0 {
                springs.push(ends);
            }
            Ok(())
        },
    )?;
    let vector = |zip: &mut Zip, name: &str, want: usize| -> Result<Option<Vec<f64>>> {
        let mut v: Vec<f64> = Vec::new();
        let got = entry(
            zip,
            name,
            false,
            max_bytes,
            &bad,
            &|a| {
                if a.shape.len() != 1 || a.shape[0] as usize != want {
                    return Err(bad(format!("`{name}` has shape {:?}: ({want},)", a.shape)));
                }
                Ok(())
            },
            &mut |a, c| {
                if v.capacity() == 0 {
                    v.reserve_exact(want);
                }
                v.push(float(a, c));
                Ok(())
            },
        )?;
        Ok(got.map(|_| v))
    };
    let m = springs.len();
    let spring_constants = vector(&mut zip, "spring_constants", m)?;
    let rest_lengths = vector(&mut zip, "rest_lengths", m)?;
    let masses = vector(&mut zip, "masses", pos.len())?;
    let mut angles: Vec<[u64; 3]> = Vec::new();
    let (mut t, mut x) = ([0u64; 3], 0u64);
    let got = entry(
        &mut zip,
        "angles",
        false,
        max_bytes,
        &bad,
        &|a| {
            if a.shape.len() != 2 || a.shape[1] != 3 {
                return Err(bad(format!(
                    "`angles` has shape {:?}: (angles, 3)",
                    a.shape
                )));
            }
            Ok(())
        },
        &mut |a, c| {
            if angles.capacity() == 0 {
                angles.reserve_exact(a.shape[0] as usize);
            }
            t[(x % 3) as usize] = id(a, c, "angles", x)?;
            x += 1;
            if x % 3 == 0 {
                // stored (vertex, a, b); kept as [a, vertex, b]
                angles.push([t[1], t[0], t[2]]);
            }
            Ok(())
        },
    )?;
    let (angle_constants, rest_angles) = match got {
        None => (None, None),
        Some(_) => {
            let p = angles.len();
            (
                vector(&mut zip, "angle_constants", p)?,
                vector(&mut zip, "rest_angles", p)?,
            )
        }
    };
    Ok(GivenData {
        dim: d,
        pos,
        springs,
        spring_constants,
        rest_lengths,
        masses,
        angles,
        angle_constants,
        rest_angles,
        tets: Vec::new(),
        ..GivenData::default()
    })
}
