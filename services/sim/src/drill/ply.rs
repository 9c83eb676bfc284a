//! Minimal reader for binary little-endian PLY meshes with vertex colours, the layout of
//! `data/drills/*/drill.ply` (float x,y,z[,nx,ny,nz] + uchar red,green,blue; faces as
//! `list uchar int`). Other scalar vertex properties are skipped; anything else is an error
//! rather than a guess.

use std::path::Path;

use nalgebra::Point3;

use super::DrillLoadError;
use crate::mesh::Mesh;

/// Colour for PLY files without vertex colours.
const DEFAULT_RGB: [u8; 3] = [160, 160, 160];

#[derive(Clone, Copy, PartialEq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// Reads an integer-typed value (list counts and indices); `None` for negatives/floats.
    fn read_index(self, b: &[u8]) -> Option<u32> {
        match self {
            Self::U8 => Some(b[0] as u32),
            Self::U16 => Some(u16::from_le_bytes([b[0], b[1]]) as u32),
            Self::U32 => Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::I8 => u32::try_from(b[0] as i8).ok(),
            Self::I16 => u32::try_from(i16::from_le_bytes([b[0], b[1]])).ok(),
            Self::I32 => u32::try_from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])).ok(),
            Self::F32 | Self::F64 => None,
        }
    }
}

enum Prop {
    Scalar(Ty, String),
    List(Ty, Ty),
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

/// Loads a binary little-endian PLY triangle (or polygon, fan-triangulated) mesh.
pub fn load_ply(path: &Path) -> Result<Mesh, DrillLoadError> {
    let bytes = std::fs::read(path).map_err(|source| DrillLoadError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse(&bytes).map_err(|reason| DrillLoadError::Ply {
        path: path.to_owned(),
        reason,
    })
}

fn parse_header(bytes: &[u8]) -> Result<(Vec<Element>, usize), String> {
    const END: &[u8] = b"end_header";
    let pos = bytes
        .windows(END.len())
        .take(64 * 1024)
        .position(|w| w == END)
        .ok_or("no end_header in the first 64 KiB")?;
    let body_start = bytes[pos..]
        .iter()
        .position(|&c| c == b'\n')
        .map(|i| pos + i + 1)
        .ok_or("header not terminated by a newline")?;
    let text = std::str::from_utf8(&bytes[..pos]).map_err(|_| "header is not UTF-8")?;
    let mut lines = text.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err("not a PLY file (no `ply` magic)".into());
    }
    let mut elements: Vec<Element> = Vec::new();
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", "binary_little_endian", _] => {}
            ["format", f, ..] => {
                return Err(format!(
                    "unsupported format `{f}` (only binary_little_endian)"
                ));
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count
                    .parse()
                    .map_err(|_| format!("bad element count `{count}`"))?,
                props: Vec::new(),
            }),
            ["property", "list", c, i, _] => {
                let (c, i) = (Ty::parse(c), Ty::parse(i));
                let (Some(c), Some(i)) = (c, i) else {
                    return Err(format!("bad list property `{line}`"));
                };
                elements
                    .last_mut()
                    .ok_or("property before any element")?
                    .props
                    .push(Prop::List(c, i));
            }
            ["property", ty, name] => {
                let ty =
                    Ty::parse(ty).ok_or_else(|| format!("unknown property type in `{line}`"))?;
                elements
                    .last_mut()
                    .ok_or("property before any element")?
                    .props
                    .push(Prop::Scalar(ty, name.to_string()));
            }
            _ => return Err(format!("unsupported header line `{line}`")),
        }
    }
    Ok((elements, body_start))
}

fn parse(bytes: &[u8]) -> Result<Mesh, String> {
    let (elements, mut at) = parse_header(bytes)?;
    let truncated = || "file truncated".to_string();
    let mut mesh = Mesh::default();
    let mut have_vertices = false;
    for el in &elements {
        match el.name.as_str() {
            "vertex" => {
                let mut stride = 0;
                let (mut xyz, mut rgb) = ([None; 3], [None; 3]);
                let mut ignored = None;
                for p in &el.props {
                    let Prop::Scalar(ty, name) = p else {
                        return Err("list property on vertices".into());
                    };
                    let slot = match name.as_str() {
                        "x" | "y" | "z" if *ty != Ty::F32 => {
                            return Err(format!("vertex {name} must be float"));
                        }
                        "red" | "green" | "blue" if *ty != Ty::U8 => {
                            return Err(format!("vertex {name} must be uchar"));
                        }
                        "x" => &mut xyz[0],
                        "y" => &mut xyz[1],
                        "z" => &mut xyz[2],
                        "red" => &mut rgb[0],
                        "green" => &mut rgb[1],
                        "blue" => &mut rgb[2],
                        _ => &mut ignored,
                    };
                    *slot = Some(stride);
                    stride += ty.size();
                }
                let [Some(ox), Some(oy), Some(oz)] = xyz else {
                    return Err("vertex lacks x, y or z".into());
                };
                let len = el.count.checked_mul(stride).ok_or_else(truncated)?;
                let data = bytes
                    .get(at..at.checked_add(len).ok_or_else(truncated)?)
                    .ok_or_else(truncated)?;
                let f =
                    |v: &[u8], o: usize| f32::from_le_bytes([v[o], v[o + 1], v[o + 2], v[o + 3]]);
                for v in data.chunks_exact(stride) {
                    mesh.positions
                        .push(Point3::new(f(v, ox), f(v, oy), f(v, oz)));
                    mesh.colors.push(match rgb {
                        [Some(r), Some(g), Some(b)] => [v[r], v[g], v[b]],
                        _ => DEFAULT_RGB,
                    });
                }
                at += len;
                have_vertices = true;
            }
            "face" => {
                let [Prop::List(count_ty, index_ty)] = el.props.as_slice() else {
                    return Err("face element must have exactly one list property".into());
                };
                if !have_vertices {
                    return Err("faces before vertices".into());
                }
                // Every face takes at least its count byte(s): bound the allocation by the file.
                if el.count > bytes.len().saturating_sub(at) / count_ty.size() {
                    return Err(truncated());
                }
                mesh.triangles.reserve(el.count);
                let nv = mesh.positions.len() as u64;
                let mut poly = Vec::new();
                for _ in 0..el.count {
                    let c = bytes.get(at..at + count_ty.size()).ok_or_else(truncated)?;
                    let n = count_ty.read_index(c).ok_or("bad face vertex count")? as usize;
                    at += count_ty.size();
                    let isz = index_ty.size();
                    let data = bytes.get(at..at + n * isz).ok_or_else(truncated)?;
                    poly.clear();
                    for b in data.chunks_exact(isz) {
                        let i = index_ty.read_index(b).ok_or("bad vertex index")?;
                        if i as u64 >= nv {
                            return Err(format!("vertex index {i} out of range ({nv} vertices)"));
                        }
                        poly.push(i);
                    }
                    at += n * isz;
                    for k in 1..n.saturating_sub(1) {
                        mesh.triangles.push([poly[0], poly[k], poly[k + 1]]);
                    }
                }
                // Nothing after the faces is needed.
                return Ok(mesh);
            }
            other => {
                let mut stride = 0;
                for p in &el.props {
                    match p {
                        Prop::Scalar(ty, _) => stride += ty.size(),
                        Prop::List(..) => {
                            return Err(format!("cannot skip list element `{other}`"));
                        }
                    }
                }
                at = el
                    .count
                    .checked_mul(stride)
                    .and_then(|l| at.checked_add(l))
                    .ok_or_else(truncated)?;
            }
        }
    }
    Err("no face element".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ply(header_extra: &str, body: &[u8]) -> Vec<u8> {
        let mut v = format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
             element face 1\nproperty list uchar int vertex_indices\n{header_extra}end_header\n"
        )
        .into_bytes();
        v.extend_from_slice(body);
        v
    }

    fn body(indices: [i32; 3]) -> Vec<u8> {
        let mut b = Vec::new();
        for (k, p) in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
            .iter()
            .enumerate()
        {
            p.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
            b.extend_from_slice(&[k as u8, 10, 20]);
        }
        b.push(3);
        indices
            .iter()
            .for_each(|i| b.extend_from_slice(&i.to_le_bytes()));
        b
    }

    #[test]
    fn reads_tiny_mesh() {
        let m = parse(&ply("", &body([0, 1, 2]))).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.positions[1], Point3::new(1.0, 0.0, 0.0));
        assert_eq!(m.colors[2], [2, 10, 20]);
    }

    #[test]
    fn rejects_bad_input_without_panicking() {
        let good = ply("", &body([0, 1, 2]));
        for n in 0..good.len() {
            assert!(parse(&good[..n]).is_err(), "prefix {n} accepted");
        }
        assert!(
            parse(&ply("", &body([0, 1, 3])))
                .unwrap_err()
                .contains("out of range")
        );
        assert!(parse(&ply("", &body([0, -1, 2]))).is_err());
        assert!(parse(b"ply\nformat ascii 1.0\nelement vertex 0\nend_header\n").is_err());
        assert!(
            parse(
                b"ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nend_header\n"
            )
            .is_err()
        );
    }
}
