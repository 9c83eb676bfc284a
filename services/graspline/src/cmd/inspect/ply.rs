//! The box's points as an ASCII PLY, coloured by the role the estimator gave each.
//!
//! ASCII, not binary: a few thousand points per frame, and a file a person can open in a text
//! editor or grep is worth the size here. Besides x, y, z (camera optical frame, metres) and
//! the colour, each vertex carries its role as a `uchar role` property (the codes are in the
//! header's comments), so a viewer can filter by it.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use graspline_perception::{PointRole, TracedPoint};

use super::draw::Rgb;

/// Every role with its code (the position) and colour, as written in the header.
pub const ROLES: [(PointRole, &str, Rgb); 6] = [
    (PointRole::SupportPlane, "support_plane", [60, 110, 255]),
    (PointRole::Body, "body_chuck", [230, 40, 40]),
    (PointRole::Grip, "grip_handle", [40, 200, 60]),
    (PointRole::Battery, "battery", [240, 200, 0]),
    (PointRole::Drill, "drill_part_unknown", [220, 80, 220]),
    (PointRole::Other, "other", [128, 128, 128]),
];

fn code(role: PointRole) -> usize {
    ROLES
        .iter()
        .position(|(r, _, _)| *r == role)
        .expect("ROLES lists every role")
}

/// The role's name as `summary.json` counts it.
pub fn role_name(role: PointRole) -> &'static str {
    ROLES[code(role)].1
}

/// Writes `points` to `path`; `comment` goes into the header (one line).
pub fn write(path: &Path, points: &[TracedPoint], comment: &str) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let mut body = || -> std::io::Result<()> {
        writeln!(w, "ply")?;
        writeln!(w, "format ascii 1.0")?;
        writeln!(w, "comment {}", comment.replace('\n', " "))?;
        writeln!(
            w,
            "comment camera optical frame (x right, y down, z forward), metres"
        )?;
        for (i, (_, name, [r, g, b])) in ROLES.iter().enumerate() {
            writeln!(w, "comment role {i} {name} colour {r} {g} {b}")?;
        }
        writeln!(w, "element vertex {}", points.len())?;
        for p in ["x", "y", "z"] {
            writeln!(w, "property float {p}")?;
        }
        for p in ["red", "green", "blue", "role"] {
            writeln!(w, "property uchar {p}")?;
        }
        writeln!(w, "end_header")?;
        for p in points {
            let c = code(p.role);
            let [r, g, b] = ROLES[c].2;
            let q = p.position_m;
            // 0.1 mm: far below the depth camera's noise.
            writeln!(w, "{:.4} {:.4} {:.4} {r} {g} {b} {c}", q.x, q.y, q.z)?;
        }
        w.flush()
    };
    body().with_context(|| format!("writing {}", path.display()))
}
